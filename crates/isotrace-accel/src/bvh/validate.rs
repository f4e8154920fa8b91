//! Structural validation of a BVH, as public API: tests and callers that build or edit node arrays
//! themselves (deserialized, refitted, produced on a GPU) can check them.
//!
//! [`Bvh`]'s [`validate`](crate::Accelerator::validate) checks, and reports the first violation of:
//! - node 0 is the root; an interior node's children `left, left + 1` exist and come after it;
//!   every node is reached exactly once from the root (a tree, no sharing, no orphans);
//! - every child box lies inside its parent's box;
//! - leaves are non-empty and their ranges lie inside the primitive index array;
//! - every primitive `0..n` appears exactly once in the primitive index array, and in exactly one leaf;
//! - every leaf box holds the `f64` boxes of its primitives (compared exactly).
//!
//! ```
//! use isotrace_accel::{Accelerator, Invariant, bvh::{Bvh, Quality}};
//! use isotrace_geom::{Aabb, Point3};
//! let bounds: Vec<Aabb> = (0..20).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.5)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let bvh = Bvh::build(&bounds, &centroids, Quality::Medium.into()).unwrap();
//! assert_eq!(bvh.validate(&bounds), Ok(()));
//! // checked against a moved primitive: its leaf's box no longer holds it
//! let mut moved = bounds.clone();
//! moved[3] = Aabb::around(Point3::new(3.0, 5.0, 0.0), 0.5);
//! let error = bvh.validate(&moved).unwrap_err();
//! assert!(matches!(error.problem, Invariant::PrimitiveOutsideNode { primitive: 3, .. }));
//! assert_eq!(error.structure, "bvh2");
//! assert!(error.to_string().starts_with("bvh2: node "));
//! ```

use super::Bvh;
use crate::error::{Invariant, check_index_permutation};
use isotrace_geom::Aabb;

impl Bvh {
    /// Checks every invariant listed on the module page against `bounds` (the primitives' current
    /// boxes), returning the first violation.
    pub(super) fn check(&self, bounds: &[Aabb]) -> Result<(), Invariant> {
        check_index_permutation(&self.primitive_indices, self.nodes.len(), bounds.len())?;
        let count = self.primitive_indices.len();

        let mut reached = vec![false; self.nodes.len()];
        let mut covered = vec![0usize; count];
        if let Some(r) = reached.first_mut() {
            *r = true;
        }
        // Children come after parents (checked below), so a forward pass visits parents first.
        for (i, node) in self.nodes.iter().enumerate() {
            if !reached[i] {
                return Err(Invariant::NodeUnreachable { node: i });
            }
            if node.is_leaf() {
                let first = node.first_primitive() as usize;
                let leaf_count = node.primitive_count() as usize;
                if leaf_count == 0 || first + leaf_count > count {
                    return Err(Invariant::BadLeafRange { node: i, first, count: leaf_count, len: count });
                }
                for c in &mut covered[first..first + leaf_count] {
                    *c += 1;
                }
                for &primitive in &self.primitive_indices[first..first + leaf_count] {
                    if !node.contains_box(&bounds[primitive as usize]) {
                        return Err(Invariant::PrimitiveOutsideNode { node: i, primitive });
                    }
                }
            } else {
                let left = node.left_child() as usize;
                if left <= i || left + 1 >= self.nodes.len() {
                    return Err(Invariant::BadChild { node: i, child: left, nodes: self.nodes.len() });
                }
                for child in [left, left + 1] {
                    if reached[child] {
                        return Err(Invariant::NodeShared { node: child });
                    }
                    reached[child] = true;
                    if !node.contains_node(&self.nodes[child]) {
                        return Err(Invariant::ChildOutsideParent { parent: i, child });
                    }
                }
            }
        }
        if let Some((entry, &leaves)) = covered.iter().enumerate().find(|&(_, &c)| c != 1) {
            return Err(Invariant::EntryCoverage { entry, leaves });
        }
        Ok(())
    }
}
