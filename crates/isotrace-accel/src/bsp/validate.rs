//! Structural validation of a BSP tree, as public API.
//!
//! Checks, and reports the first violation of:
//! - the primitive count matches; no nodes exactly when no primitives; every child comes after its
//!   parent and every node but the root is reached exactly once; reference ranges lie in the array;
//!   every reference names an existing primitive and every primitive is referenced somewhere;
//! - every node's box holds the boxes of the primitives stored at it and its children's boxes;
//! - placement: pushing every primitive down from the root by the same conservative classification the
//!   build uses (box against axis-aligned plane, or triangle vertices against the plane and its band)
//!   reaches exactly the leaves and coplanar sets that list it. So every primitive is in every leaf
//!   region its box (or triangle) can touch, and only there.
//!
//! ```
//! use isotrace_accel::{Accelerator, bsp::{BspOptions, BspTree}};
//! use isotrace_geom::{Aabb, Point3};
//! let bounds: Vec<Aabb> = (0..40).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.7)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let bsp = BspTree::build(&bounds, &centroids, BspOptions::default()).unwrap();
//! assert_eq!(bsp.validate(&bounds), Ok(()));
//! let mut moved = bounds.clone();
//! moved[5] = Aabb::around(Point3::new(30.0, 0.0, 0.0), 0.7);
//! assert!(bsp.validate(&moved).is_err());
//! ```

use super::build::classify_box;
use super::triangles::{MAX_AT_NODE, classify_triangle, merge, triangle_box};
use super::{BspTree, LEAF};
use crate::error::{Invariant, ValidationError};
use glam::DVec3;
use isotrace_geom::Aabb;

impl BspTree {
    /// Links, ranges, references and boxes (against `boxes`, one per primitive).
    fn validate_structure(&self, boxes: &[Aabb]) -> Result<(), Invariant> {
        let primitives = self.primitive_count;
        if boxes.len() != primitives {
            return Err(Invariant::PrimitiveCountMismatch { indexed: primitives, given: boxes.len() });
        }
        if self.nodes.is_empty() != (primitives == 0) || self.boxes.len() != self.nodes.len() {
            return Err(Invariant::EmptyMismatch { nodes: self.nodes.len(), primitives });
        }
        let mut reached = vec![false; self.nodes.len()];
        if let Some(r) = reached.first_mut() {
            *r = true;
        }
        let mut referenced = vec![false; primitives];
        let holds =
            |outer: &Aabb, inner: &Aabb| (0..3).all(|a| outer.min[a] <= inner.min[a] && inner.max[a] <= outer.max[a]);
        for (i, node) in self.nodes.iter().enumerate() {
            if !reached[i] {
                return Err(Invariant::NodeUnreachable { node: i });
            }
            let (first, count) = (node.first as usize, node.count as usize);
            if first + count > self.references.len() {
                return Err(Invariant::BadLeafRange { node: i, first, count, len: self.references.len() });
            }
            for &primitive in self.node_primitives(node) {
                let Some(seen) = referenced.get_mut(primitive as usize) else {
                    return Err(Invariant::ReferenceOutOfRange { node: i, primitive, count: primitives });
                };
                *seen = true;
                if !holds(&self.node_box(i), &boxes[primitive as usize]) {
                    return Err(Invariant::PrimitiveOutsideNode { node: i, primitive });
                }
            }
            if node.front != LEAF {
                for child in [node.front as usize, node.back as usize] {
                    if child <= i || child >= self.nodes.len() {
                        return Err(Invariant::BadChild { node: i, child, nodes: self.nodes.len() });
                    }
                    if reached[child] {
                        return Err(Invariant::NodeShared { node: child });
                    }
                    reached[child] = true;
                    if !holds(&self.node_box(i), &self.node_box(child)) && !self.node_box(child).is_empty() {
                        return Err(Invariant::ChildOutsideParent { parent: i, child });
                    }
                }
            }
        }
        if let Some(p) = referenced.iter().position(|&r| !r) {
            return Err(Invariant::Unreferenced { primitive: p as u32 });
        }
        Ok(())
    }

    /// Pushes every primitive down from the root by `classify(node, primitive) -> (coplanar, front,
    /// back)` and compares with what each node lists.
    fn validate_placement(
        &self,
        classify: impl Fn(&super::BspNode, u32) -> (bool, bool, bool),
    ) -> Result<(), Invariant> {
        let compare = |node: usize, listed: &[u32], expected: &[u32]| {
            let mut listed = listed.to_vec();
            listed.sort_unstable();
            if listed == expected {
                return Ok(());
            }
            let primitive = listed
                .iter()
                .find(|p| expected.binary_search(p).is_err())
                .or_else(|| expected.iter().find(|p| listed.binary_search(p).is_err()))
                .copied()
                .unwrap_or(u32::MAX);
            Err(Invariant::Misplaced { node, listed: listed.len(), expected: expected.len(), primitive })
        };
        let mut stack: Vec<(u32, Vec<u32>)> = vec![(0, (0..self.primitive_count as u32).collect())];
        while let Some((index, candidates)) = stack.pop() {
            let node = &self.nodes[index as usize];
            if node.is_leaf() {
                compare(index as usize, self.node_primitives(node), &candidates)?;
                continue;
            }
            let (mut coplanar, mut front, mut back) = (Vec::new(), Vec::new(), Vec::new());
            for p in candidates {
                let (c, f, b) = classify(node, p);
                if c {
                    coplanar.push(p);
                }
                if f {
                    front.push(p);
                }
                if b {
                    back.push(p);
                }
            }
            if node.count == 0 && coplanar.len() > MAX_AT_NODE {
                // a large coplanar set goes to both children
                front = merge(&front, &coplanar);
                back = merge(&back, &coplanar);
            } else {
                compare(index as usize, self.node_primitives(node), &coplanar)?;
            }
            stack.push((node.front, front));
            stack.push((node.back, back));
        }
        Ok(())
    }

    /// Validates a box-built tree against the primitives' `bounds`.
    pub(super) fn validate_boxes(&self, bounds: &[Aabb]) -> Result<(), Invariant> {
        self.validate_structure(bounds)?;
        if self.nodes.is_empty() {
            return Ok(());
        }
        self.validate_placement(|node, p| {
            let b = &bounds[p as usize];
            if node.axis < 3 {
                let axis = node.axis as usize;
                let (f, back) = classify_box(axis, node.point[axis], b);
                (false, f, back)
            } else {
                // a general plane in a box tree (not built, but a tree may be edited): conservative
                let n = DVec3::from_array(node.normal);
                let p0 = DVec3::from_array(node.point);
                let s = b.corners().map(|c| n.dot(c - p0));
                (false, s.iter().any(|&s| s >= 0.0), s.iter().any(|&s| s <= 0.0))
            }
        })
    }

    /// Validates the tree against `triangles` (those it was built over, by the same classification);
    /// only the structural checks when it was built over boxes.
    ///
    /// # Errors
    /// The first broken invariant (see the module page).
    pub fn validate_triangles(&self, triangles: &[[DVec3; 3]]) -> Result<(), ValidationError> {
        self.check_triangles(triangles).map_err(|problem| problem.of("bsp"))
    }

    /// [`BspTree::validate_triangles`], the problem alone.
    pub(super) fn check_triangles(&self, triangles: &[[DVec3; 3]]) -> Result<(), Invariant> {
        let boxes: Vec<Aabb> = triangles.iter().map(triangle_box).collect();
        self.validate_structure(&boxes)?;
        if self.nodes.is_empty() {
            return Ok(());
        }
        self.validate_placement(|node, p| {
            let sides = classify_triangle(
                DVec3::from_array(node.normal),
                DVec3::from_array(node.point),
                node.band,
                &triangles[p as usize],
            );
            (sides.coplanar(), sides.front, sides.back)
        })
    }

    /// For a triangle tree given boxes through the [`crate::Accelerator`] interface: the structure
    /// against those boxes (the triangles' own were checked by `check_triangles`).
    pub(super) fn validate_bounds(&self, bounds: &[Aabb]) -> Result<(), Invariant> {
        self.validate_structure(bounds)
    }
}
