//! Ray traversal of the kd-tree: closest hit and any hit; [`crate::Accelerator`] adds batches.
//!
//! The ray is first clipped to the root voxel by the shared slab test ([`crate::slab`]), then walks
//! the tree front to back with a small stack (PBRT's and Havran's scheme): at an interior node the
//! parameter `t_s` where the ray crosses the split plane decides which children its range
//! `[t0, t1]` enters; the near child is visited first and the far one pushed with its range.
//!
//! Robustness:
//! - `t_s` is computed in `f32` with a relative error under `γ₃`, so it is replaced by the interval
//!   `t_s · (1 ∓ 2γ₃)`: the near child gets `[t0, min(t1, t_s⁺)]`, the far one `[max(t0, t_s⁻), t1]`,
//!   and a ray crossing the plane near a range end visits both. Every leaf whose closed voxel the ray
//!   touches is visited.
//! - A ray parallel to the plane (direction component `±0`) never forms `0 · ∞`: it goes to the side
//!   its origin is on, or to both when the origin lies exactly in the plane (rays in a split plane,
//!   grazing rays along cell faces). A direction so small that its reciprocal overflows gives `t_s`
//!   infinite (the crossing is beyond any range) or NaN (origin in the plane: both children).
//! - Closest hit goes on after a leaf with every pushed child whose (conservative) range starts at
//!   or before the best hit, and ends when none is left: a hit found in a leaf may lie beyond the
//!   leaf's exit (the primitive is referenced in several leaves), and a child pushed for a ray lying
//!   in its split plane shares its sibling's range, so comparing the best hit with the current leaf's
//!   exit alone would be wrong there. Where the ranges are ordered this is the usual early exit (the
//!   far children start at their plane crossing, beyond a hit inside the leaf).
//! - The root voxel's entry from the slab test is moved toward the origin by `2γ₃` (the slab test
//!   enlarges the exit only), so no range starts after the exact one.
//! - Invalid rays ([`Ray::is_valid`]) visit nothing and miss.
//!
//! A primitive straddling planes is referenced by several leaves; an 8-entry direct-mapped mailbox
//! on the stack skips testing it again within one ray (the closure's result cannot improve: it was
//! tested against an interval at least as long, and the closure returns its nearest hit in the
//! interval it is given).
//!
//! ```
//! use isotrace_accel::{Accelerator, Ray, TraversalStats, kdtree::{KdOptions, KdTree}};
//! use isotrace_geom::{Aabb, Point3};
//! use glam::Vec3;
//! // A row of boxes and one long box across all of them (referenced by many leaves).
//! let mut bounds: Vec<Aabb> = (0..32).map(|i| Aabb::around(Point3::new(i as f64 * 3.0, 0.0, 0.0), 0.5)).collect();
//! bounds.push(Aabb::new(Point3::new(-1.0, 2.0, -1.0), Point3::new(95.0, 3.0, 1.0)));
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let tree = KdTree::build(&bounds, &centroids, KdOptions::default()).unwrap();
//! let hit_box = |prim: u32, ray: &Ray| {
//!     let (near, _) = bounds[prim as usize].ray_interval(ray)?;
//!     Some(near as f32).filter(|&t| t >= ray.tmin && t <= ray.tmax)
//! };
//! // Straight down onto box 5.
//! let mut stats = TraversalStats::default();
//! let hit = tree.closest_hit_with_stats(&Ray::new(Vec3::new(15.0, 10.0, 0.0), -Vec3::Y), &mut stats, hit_box);
//! assert_eq!(hit.map(|h| h.primitive), Some(32)); // the long box is above box 5
//! assert!(stats.primitives_tested <= 4, "{stats:?}");
//! // Along the top face plane of the row (grazing, in a split plane): hits box 0's face at x = -0.5.
//! let hit = tree.closest_hit(&Ray::new(Vec3::new(-10.0, 0.5, 0.0), Vec3::X), hit_box);
//! assert_eq!(hit.map(|h| (h.primitive, h.t)), Some((0, 9.5)));
//! ```

use super::KdTree;
use crate::Ray;
use crate::slab::{GAMMA3, InlineStack, ray_box_interval};
use crate::structure::{Hit, TraversalStats, offer};
use glam::Vec3A;

/// Entries the traversal stack holds inline: a pending entry is a node where the ray entered both
/// children, so even the deepest default trees (depth `8 + 1.3 log₂ N`) rarely need more; a smaller
/// array is cheaper to initialize per ray than one for [`super::MAX_DEPTH`].
const INLINE: usize = 32;

/// The traversal stack: `(node, t0, t1)` entries, [`INLINE`] of them on the call stack, spilling to
/// the heap beyond (any depth is correct).
type KdStack = InlineStack<(u32, f32, f32), INLINE>;

/// `t` raised (toward `+∞`) by the relative amount `eps`, whatever its sign: an upper bound of a
/// value computed as `t` with a relative error under `eps` (infinities stay).
#[inline(always)]
fn raise(t: f32, eps: f32) -> f32 {
    t * if t >= 0.0 { 1.0 + eps } else { 1.0 - eps }
}

/// `t` lowered (toward `−∞`) by the relative amount `eps`: a lower bound, as [`raise`] is an upper one.
#[inline(always)]
fn lower(t: f32, eps: f32) -> f32 {
    t * if t >= 0.0 { 1.0 - eps } else { 1.0 + eps }
}

impl KdTree {
    /// The shared traversal: with `any`, stops at the first hit.
    pub(super) fn traverse(
        &self,
        ray: &Ray,
        any: bool,
        stats: &mut TraversalStats,
        mut intersect: impl FnMut(u32, &Ray) -> Option<f32>,
    ) -> Option<Hit> {
        if self.nodes.is_empty() || !ray.is_valid() {
            return None;
        }
        let origin = Vec3A::from(ray.origin);
        let direction = Vec3A::from(ray.direction);
        let inv = Vec3A::from(ray.direction.recip());
        let (t0, mut t1) = ray_box_interval(self.root_min, self.root_max, origin, inv, ray.tmin, ray.tmax)?;
        // the slab test enlarges the exit only; the entry is made conservative here too
        let mut t0 = lower(t0, 2.0 * GAMMA3).max(ray.tmin);
        // as arrays for the per-node axis (glam indexes its vectors with a `match`, a branch on it)
        let (origin, direction, inv) = (origin.to_array(), direction.to_array(), inv.to_array());
        let mut best: Option<Hit> = None;
        let mut tmax = ray.tmax;
        let mut stack = KdStack::new();
        let mut mailbox = [u32::MAX; 8];
        let mut index = 0u32;
        loop {
            let node = self.nodes[index as usize];
            stats.nodes_visited += 1;
            if !node.is_leaf() {
                let axis = node.axis();
                let split = node.split();
                let (o, d) = (origin[axis], direction[axis]);
                let (below, above) = (index + 1, node.above_child());
                if d == 0.0 {
                    // parallel to the plane: the side of the origin, both when in the plane
                    if o < split {
                        index = below;
                    } else if o > split {
                        index = above;
                    } else {
                        stack.push((above, t0, t1));
                        index = below;
                    }
                    continue;
                }
                let ts = (split - o) * inv[axis];
                if ts.is_nan() {
                    // origin in the plane, reciprocal overflowed: both, whole range
                    stack.push((above, t0, t1));
                    index = below;
                    continue;
                }
                let (lo, hi) = (lower(ts, 2.0 * GAMMA3), raise(ts, 2.0 * GAMMA3));
                let (near, far) = if d > 0.0 { (below, above) } else { (above, below) };
                let enter_near = t0 <= hi;
                let enter_far = lo <= t1.min(tmax);
                if enter_near {
                    if enter_far {
                        stack.push((far, t0.max(lo), t1));
                    }
                    index = near;
                    t1 = t1.min(hi);
                    continue;
                }
                if enter_far {
                    index = far;
                    t0 = t0.max(lo);
                    continue;
                }
            } else {
                let first = node.first_reference() as usize;
                let count = node.reference_count() as usize;
                for &primitive in &self.references[first..first + count] {
                    let slot = &mut mailbox[primitive as usize & 7];
                    if *slot == primitive {
                        continue;
                    }
                    *slot = primitive;
                    if offer(primitive, ray, &mut tmax, &mut best, stats, &mut intersect) && any {
                        return best;
                    }
                }
            }
            // next pushed child whose range starts before the best hit
            loop {
                let Some((next, a, b)) = stack.pop() else {
                    return best;
                };
                if a <= tmax {
                    (index, t0, t1) = (next, a, b);
                    break;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stack_spills_past_its_inline_entries_and_stays_last_in_first_out() {
        let mut stack = KdStack::new();
        for i in 0..3 * INLINE as u32 {
            stack.push((i, i as f32, -(i as f32)));
        }
        for i in (0..3 * INLINE as u32).rev() {
            assert_eq!(stack.pop(), Some((i, i as f32, -(i as f32))));
        }
        assert_eq!(stack.pop(), None);
    }

    #[test]
    fn raising_and_lowering_bound_values_of_either_sign() {
        for t in [1.0f32, -1.0, 1e-30, -3e20] {
            assert!(raise(t, 1e-6) > t && lower(t, 1e-6) < t, "{t}");
        }
        assert_eq!((raise(f32::INFINITY, 1e-6), lower(f32::NEG_INFINITY, 1e-6)), (f32::INFINITY, f32::NEG_INFINITY));
        assert_eq!((raise(0.0, 1e-6), lower(0.0, 1e-6)), (0.0, 0.0));
    }
}
