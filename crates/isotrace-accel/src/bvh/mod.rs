//! Bounding volume hierarchy over primitives known only by their bounds and centroids.
//!
//! - [`build`](Bvh::build): binned SAH (Wald 2007, "On fast construction of SAH-based bounding volume
//!   hierarchies"), quality chosen by a named [`Quality`] preset or a [`BuildOptions`].
//! - [`node`](BvhNode): 32-byte `#[repr(C)]` Pod nodes, boxes rounded outward to `f32`.
//! - every query of [`crate::Accelerator`]: ordered closest-hit / any-hit traversal (the caller
//!   intersects primitives in a closure), batches, broad-phase pairs by self-traversal, box queries,
//!   frustum culling that takes subtrees inside the frustum whole, nearest by branch and bound.
//! - [`Bvh::refit`]: new bounds, same topology.
//! - [`Bvh::validate`](crate::Accelerator::validate): checks every structural invariant and reports the first one broken.
//!
//! Invariants (checked by `validate`): node 0 is the root; children come after their parent and
//! every node but the root is the child of exactly one node; every child box lies inside its
//! parent's; every primitive appears exactly once in the primitive index array; every leaf box holds
//! its primitives' boxes.

mod build;
mod nearest;
mod node;
mod overlap;
#[cfg(target_arch = "x86_64")]
pub(crate) mod packet;
mod queries;
mod refit;
mod spatial;
mod traverse;
mod validate;
mod wide;

#[doc(inline)]
pub use build::{BuildOptions, Quality};
#[doc(inline)]
pub use node::BvhNode;
pub(crate) use node::{INTERIOR_FLAG, MAX_PRIMITIVES, round_down, round_outward, round_up};
#[cfg(target_arch = "x86_64")]
pub(crate) use wide::lane_mask;
pub(crate) use wide::{LaneTest, ScalarLanes};
pub(crate) use wide::{PAD, WIDTH};
#[doc(inline)]
pub use wide::{WideBvh, WideNode};

/// A built BVH: the node array (root at 0) and the primitive index array its leaves point into.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bvh {
    /// The nodes, root first; empty for a BVH over no primitives.
    pub(crate) nodes: Vec<BvhNode>,
    /// Primitive indices, reordered by the build so each leaf's primitives are contiguous.
    pub(crate) primitive_indices: Vec<u32>,
}

impl Bvh {
    /// The nodes, root first; empty for a BVH over no primitives.
    pub fn nodes(&self) -> &[BvhNode] {
        &self.nodes
    }

    /// The number of primitives the BVH was built over.
    pub fn primitive_count(&self) -> usize {
        self.primitive_indices.len()
    }

    /// True for a BVH over no primitives (every query misses).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The primitive index array the leaves point into ([`BvhNode::first_primitive`] and
    /// [`BvhNode::primitive_count`]), for callers that copy the tree elsewhere (a GPU buffer).
    pub fn primitive_indices(&self) -> &[u32] {
        &self.primitive_indices
    }

    /// The primitives of leaf `node` (empty for an interior node).
    pub fn leaf_primitives(&self, node: &BvhNode) -> &[u32] {
        let first = node.first_primitive() as usize;
        &self.primitive_indices[first..first + node.primitive_count() as usize]
    }

    /// The depth of the tree: 0 when empty, 1 for a lone leaf.
    pub fn depth(&self) -> usize {
        if self.nodes.is_empty() {
            return 0;
        }
        let mut depth = vec![0usize; self.nodes.len()];
        depth[0] = 1;
        let mut deepest = 1;
        // Children come after their parent, so one forward pass sees every parent first.
        for (i, node) in self.nodes.iter().enumerate() {
            if !node.is_leaf() {
                let left = node.left_child() as usize;
                let child_depth = depth[i] + 1;
                for child in [left, left + 1] {
                    if let Some(d) = depth.get_mut(child) {
                        *d = child_depth;
                        deepest = deepest.max(*d);
                    }
                }
            }
        }
        deepest
    }
}
