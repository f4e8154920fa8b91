//! Bounding interval hierarchy (Wächter and Keller 2006, "Instant ray tracing: the bounding
//! interval hierarchy"), eager ([`Bih`]) or built on demand as rays arrive ([`LazyBih`]).
//!
//! A BIH is a binary tree over primitives in which every interior node stores one axis and two
//! parallel planes, the largest coordinate of its left child's primitives and the smallest of its
//! right child's; every primitive lives in exactly one leaf (as in a BVH), so nothing is
//! referenced twice and the nodes are 16 bytes ([`BihNode`]).
//! - [`build`](Bih::build): the paper's global heuristic, split in the middle of the candidate
//!   space's longest axis, in-place centroid partition, O(n log n) ([`BihOptions`]: leaf size, depth,
//!   and empty-space cuts, our addition that bounds leaves more tightly: on by default, off in
//!   [`BihOptions::paper`]).
//! - ray queries of [`crate::Accelerator`]: front-to-back traversal with `(node, tmin, tmax)` on a
//!   stack, clipped to the scene box, robust for grazing, axis-parallel and inside rays.
//! - box queries, nearest (branch and bound on the boxes the planes cut), refit, validate, stats.
//! - [`LazyBih`]: the paper's lazy construction, thread safe without a global lock; the same tree
//!   and exactly the same hits as [`Bih`]. Its [`Accelerator::name`](crate::Accelerator::name) is
//!   `"lazy-bih"` (the eager one's `"bih"`).
//!
//! Invariants (checked by `validate`): node 0 is the root, children `left, left + 1` come after
//! their parent, every node has one parent; every primitive is in exactly one leaf (leaves may be
//! empty only as the far side of an empty-space cut, behind an infinite plane); every
//! leaf's primitives' boxes lie inside the scene box and the clip planes on the path to the leaf.
//!
//! ```
//! use isotrace_accel::{Accelerator, Ray, bih::{Bih, BihOptions, LazyBih}};
//! use isotrace_geom::{Aabb, Point3};
//! use glam::Vec3;
//! let bounds: Vec<Aabb> = (0..64).map(|i| Aabb::around(Point3::new(i as f64 * 2.0, 0.0, 0.0), 0.5)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let bih = Bih::build(&bounds, &centroids, BihOptions::default()).unwrap();
//! bih.validate(&bounds).unwrap();
//! // down the x axis from beyond the last box: the first box met is 63
//! let ray = Ray::new(Vec3::new(200.0, 0.0, 0.0), Vec3::NEG_X);
//! let intersect = |p: u32, r: &Ray| bounds[p as usize].ray_interval(r).map(|(near, _)| near as f32);
//! let hit = bih.closest_hit(&ray, intersect).unwrap();
//! assert_eq!((hit.primitive, hit.t), (63, 73.5));
//! let lazy = LazyBih::build(&bounds, &centroids, BihOptions::default()).unwrap();
//! assert_eq!(lazy.closest_hit(&ray, intersect), Some(hit));
//! ```

mod accel;
mod box_queries;
mod build;
mod lazy;
mod node;
mod refit;
mod traverse;
mod tree;
mod validate;

#[cfg(test)]
mod tests;

#[doc(inline)]
pub use build::{BihOptions, MAX_DEPTH};
#[doc(inline)]
pub use lazy::{LazyBih, LazyStats};
#[doc(inline)]
pub use node::BihNode;

/// A built BIH: nodes (root at 0), the primitive index array its leaves point into, and the
/// scene box rays are clipped to.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bih {
    /// The nodes, root first; empty for a BIH over no primitives.
    pub(crate) nodes: Vec<BihNode>,
    /// Primitive indices, reordered by the build so each leaf's primitives are contiguous.
    pub(crate) primitive_indices: Vec<u32>,
    /// The lower corner of the box of all primitives, rounded down to `f32`.
    pub(crate) scene_min: [f32; 3],
    /// The upper corner, rounded up.
    pub(crate) scene_max: [f32; 3],
}

impl Bih {
    /// The nodes, root first; empty for a BIH over no primitives.
    pub fn nodes(&self) -> &[BihNode] {
        &self.nodes
    }

    /// The number of primitives the BIH was built over.
    pub fn primitive_count(&self) -> usize {
        self.primitive_indices.len()
    }

    /// True for a BIH over no primitives (every query misses).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The depth of the tree: 0 when empty, 1 for a lone leaf.
    pub fn depth(&self) -> usize {
        let mut depth = vec![0usize; self.nodes.len()];
        let mut deepest = 0;
        if let Some(d) = depth.first_mut() {
            *d = 1;
            deepest = 1;
        }
        // children come after their parent, so one forward pass sees every parent first
        for (i, node) in self.nodes.iter().enumerate() {
            if !node.is_leaf() {
                let left = node.left_child() as usize;
                let child_depth = depth[i] + 1;
                for child in [left, left + 1] {
                    if let Some(d) = depth.get_mut(child) {
                        *d = child_depth;
                        deepest = deepest.max(child_depth);
                    }
                }
            }
        }
        deepest
    }
}
