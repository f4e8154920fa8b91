//! Structural validation of both BIH kinds, as public API.
//!
//! [`Bih::validate`] checks, and reports the first violation of:
//! - node 0 is the root; an interior node's axis is 0, 1 or 2 and its children `left, left + 1`
//!   exist and come after it; every node is reached exactly once from the root;
//! - leaves are non-empty and their ranges lie inside the primitive index array;
//! - every primitive `0..n` appears exactly once in the primitive index array, and in exactly one leaf;
//! - every leaf's primitives' boxes (`f64`, compared exactly) lie inside the scene box and the clip
//!   planes on the path to the leaf (below the left max in a left subtree, above the right min in
//!   a right one): the region traversal clips rays to.
//!
//! [`LazyBih::validate`] checks the same of the part built so far, counting an unexpanded node's
//! pending primitives as its own (every primitive in exactly one leaf or pending node, inside the
//! planes on its path); it expands nothing.
//!
//! ```
//! use isotrace_accel::bih::{Bih, BihOptions, ValidationError};
//! use isotrace_geom::{Aabb, Point3};
//! let bounds: Vec<Aabb> = (0..20).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.5)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let mut bih = Bih::build(&bounds, &centroids, BihOptions::default()).unwrap();
//! assert_eq!(bih.validate(&bounds), Ok(()));
//! bih.nodes[0].clip[0] -= 1.0; // the left child's primitives now poke out of its plane
//! assert!(matches!(bih.validate(&bounds), Err(ValidationError::PrimitiveOutsideClip { .. })));
//! ```

use super::Bih;
use super::lazy::{Expansion, LazyBih, LazyNode};
use super::tree::Tree;
use isotrace_geom::Aabb;

/// The first broken invariant `validate` found.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ValidationError {
    /// The structure indexes a different number of primitives from the bounds given.
    #[error("the BIH indexes {indexed} primitives but {given} bounds were given")]
    PrimitiveCountMismatch {
        /// Primitives indexed.
        indexed: usize,
        /// Length of the bounds slice.
        given: usize,
    },
    /// No nodes but some primitives, or nodes but no primitives.
    #[error("{nodes} nodes for {primitives} primitives")]
    EmptyMismatch {
        /// Number of nodes.
        nodes: usize,
        /// Number of primitives.
        primitives: usize,
    },
    /// An interior node's children are out of range or not after it.
    #[error("node {node} has children {left} and {left}+1, out of range or not after it ({nodes} nodes)")]
    BadChild {
        /// The parent.
        node: usize,
        /// Its left child index.
        left: usize,
        /// Number of nodes.
        nodes: usize,
    },
    /// An interior node's axis is 3.
    #[error("node {node} has split axis {axis}")]
    BadAxis {
        /// The node.
        node: usize,
        /// Its axis.
        axis: usize,
    },
    /// A node is the child of two nodes.
    #[error("node {node} is reached twice")]
    NodeShared {
        /// The node.
        node: usize,
    },
    /// A node is not reachable from the root.
    #[error("node {node} is not reachable from the root")]
    NodeUnreachable {
        /// The node.
        node: usize,
    },
    /// A leaf is empty or its range is outside the primitive index array.
    #[error("leaf {node} has range {first}..{first}+{count}, empty or beyond the {len} primitive entries")]
    BadLeafRange {
        /// The leaf.
        node: usize,
        /// Its first entry.
        first: usize,
        /// Its count.
        count: usize,
        /// Length of the primitive index array.
        len: usize,
    },
    /// A primitive index is out of range.
    #[error("primitive index entry {entry} is {primitive}, beyond {count} primitives")]
    PrimitiveOutOfRange {
        /// Position in the primitive index array (lazy BIH: in the node's list).
        entry: usize,
        /// The index stored there.
        primitive: u32,
        /// Number of primitives.
        count: usize,
    },
    /// A primitive appears more than once (so some other primitive is missing).
    #[error("primitive {primitive} appears more than once")]
    PrimitiveRepeated {
        /// The primitive.
        primitive: u32,
    },
    /// A primitive index entry is covered by no leaf or by two (lazy BIH: a primitive in no node).
    #[error("primitive entry {entry} is covered by {leaves} leaves, not exactly one")]
    EntryCoverage {
        /// Position in the primitive index array (lazy BIH: the primitive).
        entry: usize,
        /// How many leaves cover it.
        leaves: usize,
    },
    /// A leaf's primitive's box pokes out of the scene box or a clip plane on the path to the leaf.
    #[error("primitive {primitive} in leaf {node} pokes out of the clip planes on its path or the scene box")]
    PrimitiveOutsideClip {
        /// The leaf (lazy BIH: the node's number in depth-first order).
        node: usize,
        /// The primitive.
        primitive: u32,
    },
}

/// The region a node's primitives must lie in: the scene box cut by the planes on its path.
#[derive(Clone, Copy)]
pub(super) struct PathBox {
    min: [f32; 3],
    max: [f32; 3],
}

impl PathBox {
    fn scene(min: [f32; 3], max: [f32; 3]) -> Self {
        Self { min, max }
    }

    /// The left and right children's regions under clip planes `clip` on `axis`.
    fn split(&self, axis: usize, clip: [f32; 2]) -> (Self, Self) {
        let (mut left, mut right) = (*self, *self);
        left.max[axis] = left.max[axis].min(clip[0]);
        right.min[axis] = right.min[axis].max(clip[1]);
        // a NaN plane must fail the containment test, not vanish in `min`/`max`
        if clip[0].is_nan() {
            left.max[axis] = f32::NAN;
        }
        if clip[1].is_nan() {
            right.min[axis] = f32::NAN;
        }
        (left, right)
    }

    fn holds(&self, b: &Aabb) -> bool {
        (0..3).all(|a| f64::from(self.min[a]) <= b.min[a] && b.max[a] <= f64::from(self.max[a]))
    }
}

impl Bih {
    /// Checks every invariant on the module page against `bounds`, returning the first violation.
    pub fn validate(&self, bounds: &[Aabb]) -> Result<(), ValidationError> {
        let count = self.primitive_indices.len();
        if count != bounds.len() {
            return Err(ValidationError::PrimitiveCountMismatch { indexed: count, given: bounds.len() });
        }
        if self.nodes.is_empty() != (count == 0) {
            return Err(ValidationError::EmptyMismatch { nodes: self.nodes.len(), primitives: count });
        }
        let mut seen = vec![false; count];
        for (entry, &primitive) in self.primitive_indices.iter().enumerate() {
            let slot = seen.get_mut(primitive as usize).ok_or(ValidationError::PrimitiveOutOfRange {
                entry,
                primitive,
                count,
            })?;
            if *slot {
                return Err(ValidationError::PrimitiveRepeated { primitive });
            }
            *slot = true;
        }
        let mut region: Vec<Option<PathBox>> = vec![None; self.nodes.len()];
        if let Some(r) = region.first_mut() {
            *r = Some(PathBox::scene(self.scene_min, self.scene_max));
        }
        let mut covered = vec![0usize; count];
        // children come after parents (checked), so a forward pass sees each parent first
        for (i, node) in self.nodes.iter().enumerate() {
            let path = region[i].ok_or(ValidationError::NodeUnreachable { node: i })?;
            if node.is_leaf() {
                let first = node.first_primitive() as usize;
                let leaf_count = node.primitive_count() as usize;
                if first + leaf_count > count {
                    return Err(ValidationError::BadLeafRange { node: i, first, count: leaf_count, len: count });
                }
                for c in &mut covered[first..first + leaf_count] {
                    *c += 1;
                }
                for &primitive in &self.primitive_indices[first..first + leaf_count] {
                    if !path.holds(&bounds[primitive as usize]) {
                        return Err(ValidationError::PrimitiveOutsideClip { node: i, primitive });
                    }
                }
            } else {
                let axis = node.axis();
                if axis > 2 {
                    return Err(ValidationError::BadAxis { node: i, axis });
                }
                let left = node.left_child() as usize;
                if left <= i || left + 1 >= self.nodes.len() {
                    return Err(ValidationError::BadChild { node: i, left, nodes: self.nodes.len() });
                }
                let (left_box, right_box) = path.split(axis, node.clip);
                for (child, child_box) in [(left, left_box), (left + 1, right_box)] {
                    if region[child].is_some() {
                        return Err(ValidationError::NodeShared { node: child });
                    }
                    region[child] = Some(child_box);
                }
            }
        }
        if let Some((entry, &leaves)) = covered.iter().enumerate().find(|&(_, &c)| c != 1) {
            return Err(ValidationError::EntryCoverage { entry, leaves });
        }
        Ok(())
    }
}

impl LazyBih {
    /// Checks the invariants of the module page on the part built so far (expands nothing).
    pub fn validate(&self, bounds: &[Aabb]) -> Result<(), ValidationError> {
        let count = self.primitive_count();
        if count != bounds.len() {
            return Err(ValidationError::PrimitiveCountMismatch { indexed: count, given: bounds.len() });
        }
        let Some(root) = self.root_node() else {
            return if count == 0 {
                Ok(())
            } else {
                Err(ValidationError::EmptyMismatch { nodes: 0, primitives: count })
            };
        };
        let (scene_min, scene_max) = self.scene();
        let mut seen = vec![false; count];
        let mut stack: Vec<(&LazyNode, PathBox)> = vec![(root, PathBox::scene(scene_min, scene_max))];
        let mut number = 0;
        while let Some((node, path)) = stack.pop() {
            let check = |primitives: &[u32], seen: &mut [bool]| -> Result<(), ValidationError> {
                for (entry, &primitive) in primitives.iter().enumerate() {
                    let slot = seen.get_mut(primitive as usize).ok_or(ValidationError::PrimitiveOutOfRange {
                        entry,
                        primitive,
                        count,
                    })?;
                    if *slot {
                        return Err(ValidationError::PrimitiveRepeated { primitive });
                    }
                    *slot = true;
                    if !path.holds(&bounds[primitive as usize]) {
                        return Err(ValidationError::PrimitiveOutsideClip { node: number, primitive });
                    }
                }
                Ok(())
            };
            match node.peek() {
                Ok(Expansion::Leaf(primitives)) => check(primitives, &mut seen)?,
                Ok(Expansion::Interior { axis, clip, children, .. }) => {
                    let axis = usize::from(*axis);
                    if axis > 2 {
                        return Err(ValidationError::BadAxis { node: number, axis });
                    }
                    let (left_box, right_box) = path.split(axis, *clip);
                    stack.push((&children[1], right_box));
                    stack.push((&children[0], left_box));
                }
                Err(pending) => check(&pending, &mut seen)?,
            }
            number += 1;
        }
        if let Some(entry) = seen.iter().position(|&s| !s) {
            return Err(ValidationError::EntryCoverage { entry, leaves: 0 });
        }
        Ok(())
    }
}
