//! Structural validation of a BVH, as public API: tests and callers that build or edit node arrays
//! themselves (deserialized, refitted, produced on a GPU) can check them.
//!
//! [`Bvh::validate`] checks, and reports the first violation of:
//! - node 0 is the root; an interior node's children `left, left + 1` exist and come after it;
//!   every node is reached exactly once from the root (a tree, no sharing, no orphans);
//! - every child box lies inside its parent's box;
//! - leaves are non-empty and their ranges lie inside the primitive index array;
//! - every primitive `0..n` appears exactly once in the primitive index array, and in exactly one leaf;
//! - every leaf box holds the `f64` boxes of its primitives (compared exactly).
//!
//! ```
//! use isotrace_accel::bvh::{Bvh, Quality, ValidationError};
//! use isotrace_geom::{Aabb, Point3};
//! let bounds: Vec<Aabb> = (0..20).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.5)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let mut bvh = Bvh::build(&bounds, &centroids, Quality::Medium.into()).unwrap();
//! assert_eq!(bvh.validate(&bounds), Ok(()));
//! bvh.primitive_indices[0] = bvh.primitive_indices[1];
//! assert!(matches!(bvh.validate(&bounds), Err(ValidationError::PrimitiveRepeated { .. })));
//! ```

use super::Bvh;
use isotrace_geom::Aabb;

/// The first broken invariant [`Bvh::validate`] found.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ValidationError {
    /// The primitive index array has a different length from the bounds given.
    #[error("the BVH indexes {indexed} primitives but {given} bounds were given")]
    PrimitiveCountMismatch {
        /// Length of the primitive index array.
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
    /// A child box pokes out of its parent's box.
    #[error("node {child}'s box is not inside its parent {parent}'s box")]
    ChildOutsideParent {
        /// The parent.
        parent: usize,
        /// The child.
        child: usize,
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
        /// Position in the primitive index array.
        entry: usize,
        /// The index stored there.
        primitive: u32,
        /// Number of primitives.
        count: usize,
    },
    /// A primitive appears more than once (so some other primitive is missing).
    #[error("primitive {primitive} appears more than once in the primitive index array")]
    PrimitiveRepeated {
        /// The primitive.
        primitive: u32,
    },
    /// A primitive is referenced by no leaf (or by two leaves).
    #[error("primitive index entry {entry} is covered by {leaves} leaves, not exactly one")]
    EntryCoverage {
        /// Position in the primitive index array.
        entry: usize,
        /// How many leaves cover it.
        leaves: usize,
    },
    /// A leaf's box does not hold one of its primitives' boxes.
    #[error("leaf {node}'s box does not hold primitive {primitive}'s box")]
    PrimitiveOutsideLeaf {
        /// The leaf.
        node: usize,
        /// The primitive.
        primitive: u32,
    },
}

impl Bvh {
    /// Checks every invariant listed on the module page against `bounds` (the primitives' current
    /// boxes), returning the first violation.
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

        let mut reached = vec![false; self.nodes.len()];
        let mut covered = vec![0usize; count];
        if let Some(r) = reached.first_mut() {
            *r = true;
        }
        // Children come after parents (checked below), so a forward pass visits parents first.
        for (i, node) in self.nodes.iter().enumerate() {
            if !reached[i] {
                return Err(ValidationError::NodeUnreachable { node: i });
            }
            if node.is_leaf() {
                let first = node.first_primitive() as usize;
                let leaf_count = node.primitive_count() as usize;
                if leaf_count == 0 || first + leaf_count > count {
                    return Err(ValidationError::BadLeafRange { node: i, first, count: leaf_count, len: count });
                }
                for c in &mut covered[first..first + leaf_count] {
                    *c += 1;
                }
                for &primitive in &self.primitive_indices[first..first + leaf_count] {
                    if !node.contains_box(&bounds[primitive as usize]) {
                        return Err(ValidationError::PrimitiveOutsideLeaf { node: i, primitive });
                    }
                }
            } else {
                let left = node.left_child() as usize;
                if left <= i || left + 1 >= self.nodes.len() {
                    return Err(ValidationError::BadChild { node: i, left, nodes: self.nodes.len() });
                }
                for child in [left, left + 1] {
                    if reached[child] {
                        return Err(ValidationError::NodeShared { node: child });
                    }
                    reached[child] = true;
                    if !node.contains_node(&self.nodes[child]) {
                        return Err(ValidationError::ChildOutsideParent { parent: i, child });
                    }
                }
            }
        }
        if let Some((entry, &leaves)) = covered.iter().enumerate().find(|&(_, &c)| c != 1) {
            return Err(ValidationError::EntryCoverage { entry, leaves });
        }
        Ok(())
    }
}
