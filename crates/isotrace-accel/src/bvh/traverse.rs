//! Ray traversal of the BVH: closest hit and any hit (occlusion); [`crate::Accelerator`] adds batches.
//!
//! Ordered stack traversal: at an interior node the child on the near side of its split plane
//! (the left child when the ray's direction along the split axis is non-negative) is visited
//! first, so closest-hit queries shrink `tmax` early and cull more of the far subtree.
//!
//! The ray-box test is the robust slab test of [`crate::slab`]; invalid rays ([`Ray::is_valid`]:
//! NaN or zero direction, NaN origin, empty interval) visit no node and never hit.
//!
//! The caller intersects primitives: `intersect(primitive, &ray) -> Option<f32>` returns the hit
//! parameter, which must lie in `[ray.tmin, ray.tmax]` of the ray it is given (closest-hit
//! traversal passes the ray with `tmax` shrunk to the best hit so far).
//!
//! ```
//! use isotrace_accel::{Accelerator, Ray, TraversalStats, bvh::{Bvh, Quality}};
//! use isotrace_geom::{Aabb, Point3};
//! use glam::{Vec3, Vec3A};
//! let bounds: Vec<Aabb> = (0..64).map(|i| Aabb::around(Point3::new(i as f64 * 2.0, 0.0, 0.0), 0.5)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let bvh = Bvh::build(&bounds, &centroids, Quality::High.into()).unwrap();
//! // A ray up the y axis through box 10 only; "intersection" = any primitive whose box it meets.
//! let ray = Ray::with_range(Vec3::new(20.0, -5.0, 0.0), Vec3::Y, 0.0, f32::INFINITY);
//! let mut stats = TraversalStats::default();
//! let hit = bvh.closest_hit_with_stats(&ray, &mut stats, |prim, ray| {
//!     let b = &bounds[prim as usize];
//!     let inside_x = (b.min.x..=b.max.x).contains(&f64::from(ray.origin.x));
//!     let t = (b.min.y - f64::from(ray.origin.y)) as f32;
//!     (inside_x && t >= ray.tmin && t <= ray.tmax).then_some(t)
//! });
//! assert_eq!(hit.map(|h| (h.primitive, h.t)), Some((10, 4.5)));
//! assert!(stats.primitives_tested < 8, "the BVH culls: {stats:?}");
//! ```

use super::Bvh;
use crate::Ray;
use crate::slab::{Stack, ray_box};
use crate::structure::{Hit, TraversalStats, offer};
use glam::Vec3A;

impl Bvh {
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
        let (origin, inv) = (Vec3A::from(ray.origin), Vec3A::from(ray.direction.recip()));
        let mut best: Option<Hit> = None;
        let mut tmax = ray.tmax;
        let mut stack = Stack::new();
        // a node is on the stack only if the ray enters its box (at the parameter beside it);
        // children are tested at their parent, the nearer pushed last
        stats.nodes_visited += 1;
        if let Some(t) = ray_box(&self.nodes[0], origin, inv, ray.tmin, tmax) {
            stack.push((0, t));
        }
        while let Some((index, entry)) = stack.pop() {
            if entry > tmax {
                continue;
            }
            let node = &self.nodes[index as usize];
            if node.is_leaf() {
                let first = node.first_primitive() as usize;
                let count = node.primitive_count() as usize;
                for &primitive in &self.primitive_indices[first..first + count] {
                    if offer(primitive, ray, &mut tmax, &mut best, stats, &mut intersect) && any {
                        return best;
                    }
                }
            } else {
                let left = node.left_child();
                stats.nodes_visited += 2;
                let a = ray_box(&self.nodes[left as usize], origin, inv, ray.tmin, tmax);
                let b = ray_box(&self.nodes[left as usize + 1], origin, inv, ray.tmin, tmax);
                match (a, b) {
                    (Some(ta), Some(tb)) => {
                        let (near, far) =
                            if ta <= tb { ((left, ta), (left + 1, tb)) } else { ((left + 1, tb), (left, ta)) };
                        stack.push(far);
                        stack.push(near);
                    }
                    (Some(ta), None) => stack.push((left, ta)),
                    (None, Some(tb)) => stack.push((left + 1, tb)),
                    (None, None) => {}
                }
            }
        }
        best
    }
}
