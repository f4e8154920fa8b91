//! Ray traversal: closest hit and any hit (occlusion), single rays and parallel batches.
//!
//! Ordered stack traversal: at an interior node the child on the near side of its split plane
//! (the left child when the ray's direction along the split axis is non-negative) is visited
//! first, so closest-hit queries shrink `tmax` early and cull more of the far subtree.
//!
//! The ray-box test is the slab test in `f32`, made robust as follows:
//! - the far distance is enlarged by `1 + 2·γ₃` (Ize 2013, "Robust BVH ray traversal"), covering the
//!   rounding of the subtraction, the multiplication and the reciprocal, so grazing rays are not lost;
//! - node boxes are rounded outward from `f64` at build time;
//! - an axis-parallel ray whose origin lies exactly on a slab plane gives `0 · ∞ = NaN` there; that
//!   axis then constrains nothing (the ray runs inside the closed slab);
//! - invalid rays ([`Ray::is_valid`]: NaN or zero direction, NaN origin, empty interval) visit no
//!   node and never hit.
//!
//! The caller intersects primitives: `intersect(primitive, &ray) -> Option<f32>` returns the hit
//! parameter, which must lie in `[ray.tmin, ray.tmax]` of the ray it is given (closest-hit
//! traversal passes the ray with `tmax` shrunk to the best hit so far).
//!
//! ```
//! use isotrace_accel::{Ray, bvh::{Bvh, Quality, TraversalStats}};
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
use super::node::BvhNode;
use crate::Ray;
use glam::Vec3A;
use rayon::prelude::*;

/// A hit found by traversal: which primitive, and at which ray parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// The primitive (an index into the arrays the BVH was built from).
    pub primitive: u32,
    /// The ray parameter of the hit.
    pub t: f32,
}

/// Work done by one query (or summed over several with [`TraversalStats::add`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraversalStats {
    /// Nodes whose box was tested against the ray.
    pub nodes_visited: u64,
    /// Calls of the caller's primitive intersection closure.
    pub primitives_tested: u64,
}

impl TraversalStats {
    /// Adds another query's counts to these.
    pub fn add(&mut self, other: &TraversalStats) {
        self.nodes_visited += other.nodes_visited;
        self.primitives_tested += other.primitives_tested;
    }
}

/// `γ₃ = 3u / (1 − 3u)` with `u = 2⁻²⁴` (the unit roundoff of `f32`), PBRT's error bound for three
/// rounded operations.
const GAMMA3: f32 = 3.0 * (f32::EPSILON * 0.5) / (1.0 - 3.0 * (f32::EPSILON * 0.5));

/// The parameter where the ray from `origin` with inverse direction `inv` enters `node`'s box
/// within `[tmin, tmax]`, or `None` on a miss. An axis the ray is parallel to, with the origin on
/// one of its slab planes (`0 · ∞ = NaN`), does not restrict: the closed slab holds the ray. The far
/// distance is enlarged by `1 + 2γ₃` so that rounding never loses a box the ray touches.
#[inline(always)]
fn ray_box(node: &BvhNode, origin: Vec3A, inv: Vec3A, tmin: f32, tmax: f32) -> Option<f32> {
    // all three slabs at once (SIMD lanes)
    let t1 = (Vec3A::from_array(node.min) - origin) * inv;
    let t2 = (Vec3A::from_array(node.max) - origin) * inv;
    let free = t1.is_nan_mask() | t2.is_nan_mask();
    let lo = Vec3A::select(free, Vec3A::NEG_INFINITY, t1.min(t2));
    let hi = Vec3A::select(free, Vec3A::INFINITY, t1.max(t2));
    let near = lo.max_element().max(tmin);
    let far = hi.min_element();
    // enlarged away from zero whatever its sign (tmin may be negative); a product, so that
    // `-inf` stays `-inf`; monotone, so enlarging the smallest is enlarging each
    let far = (far * if far >= 0.0 { 1.0 + 2.0 * GAMMA3 } else { 1.0 - 2.0 * GAMMA3 }).min(tmax);
    // `near = +inf` happens for an axis-parallel ray outside a slab when `tmax` is infinite
    (near <= far && near != f32::INFINITY).then_some(near)
}

/// A traversal stack that lives on the call stack for ordinary depths and spills to the heap
/// for the rare deeper tree.
struct Stack {
    inline: [(u32, f32); 64],
    len: usize,
    spill: Vec<(u32, f32)>,
}

impl Stack {
    fn new() -> Self {
        Self { inline: [(0, 0.0); 64], len: 0, spill: Vec::new() }
    }

    #[inline]
    fn push(&mut self, node: (u32, f32)) {
        if self.len < self.inline.len() {
            self.inline[self.len] = node;
            self.len += 1;
        } else {
            self.spill.push(node);
        }
    }

    #[inline]
    fn pop(&mut self) -> Option<(u32, f32)> {
        if let Some(node) = self.spill.pop() {
            return Some(node);
        }
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        Some(self.inline[self.len])
    }
}

impl Bvh {
    /// The shared traversal: with `any`, stops at the first hit.
    fn traverse(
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
                    stats.primitives_tested += 1;
                    let shrunk = Ray { tmax, ..*ray };
                    if let Some(t) = intersect(primitive, &shrunk)
                        && t >= ray.tmin
                        && t <= tmax
                    {
                        tmax = t;
                        best = Some(Hit { primitive, t });
                        if any {
                            return best;
                        }
                    }
                }
            } else {
                let left = node.left_child();
                stats.nodes_visited += 2;
                let a = ray_box(&self.nodes[left as usize], origin, inv, ray.tmin, tmax);
                let b = ray_box(&self.nodes[left as usize + 1], origin, inv, ray.tmin, tmax);
                match (a, b) {
                    (Some(ta), Some(tb)) => {
                        let (near, far) = if ta <= tb { ((left, ta), (left + 1, tb)) } else { ((left + 1, tb), (left, ta)) };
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

    /// The closest hit of `ray`, with `intersect(primitive, &ray)` giving each primitive's hit
    /// parameter within the ray's (shrinking) interval.
    pub fn closest_hit(&self, ray: &Ray, intersect: impl FnMut(u32, &Ray) -> Option<f32>) -> Option<Hit> {
        self.traverse(ray, false, &mut TraversalStats::default(), intersect)
    }

    /// [`Bvh::closest_hit`], adding the work done to `stats`.
    pub fn closest_hit_with_stats(
        &self,
        ray: &Ray,
        stats: &mut TraversalStats,
        intersect: impl FnMut(u32, &Ray) -> Option<f32>,
    ) -> Option<Hit> {
        self.traverse(ray, false, stats, intersect)
    }

    /// Some hit of `ray` (the first found, not necessarily the closest): for occlusion tests.
    pub fn any_hit(&self, ray: &Ray, intersect: impl FnMut(u32, &Ray) -> Option<f32>) -> Option<Hit> {
        self.traverse(ray, true, &mut TraversalStats::default(), intersect)
    }

    /// [`Bvh::any_hit`], adding the work done to `stats`.
    pub fn any_hit_with_stats(
        &self,
        ray: &Ray,
        stats: &mut TraversalStats,
        intersect: impl FnMut(u32, &Ray) -> Option<f32>,
    ) -> Option<Hit> {
        self.traverse(ray, true, stats, intersect)
    }

    /// The closest hit of every ray, into `hits` (same length), on all cores.
    ///
    /// # Panics
    /// When `rays.len() != hits.len()`.
    pub fn closest_hits(
        &self,
        rays: &[Ray],
        hits: &mut [Option<Hit>],
        intersect: impl Fn(u32, &Ray) -> Option<f32> + Sync,
    ) {
        assert_eq!(rays.len(), hits.len(), "one output slot per ray");
        rays.par_iter().zip(hits.par_iter_mut()).for_each(|(ray, hit)| *hit = self.closest_hit(ray, &intersect));
    }

    /// Whether each ray hits anything, into `occluded` (same length), on all cores.
    ///
    /// # Panics
    /// When `rays.len() != occluded.len()`.
    pub fn any_hits(&self, rays: &[Ray], occluded: &mut [bool], intersect: impl Fn(u32, &Ray) -> Option<f32> + Sync) {
        assert_eq!(rays.len(), occluded.len(), "one output slot per ray");
        rays.par_iter()
            .zip(occluded.par_iter_mut())
            .for_each(|(ray, out)| *out = self.any_hit(ray, &intersect).is_some());
    }

    /// [`Bvh::closest_hits`], returning the work done summed over all rays.
    ///
    /// # Panics
    /// When `rays.len() != hits.len()`.
    pub fn closest_hits_with_stats(
        &self,
        rays: &[Ray],
        hits: &mut [Option<Hit>],
        intersect: impl Fn(u32, &Ray) -> Option<f32> + Sync,
    ) -> TraversalStats {
        assert_eq!(rays.len(), hits.len(), "one output slot per ray");
        rays.par_iter()
            .zip(hits.par_iter_mut())
            .map(|(ray, hit)| {
                let mut stats = TraversalStats::default();
                *hit = self.closest_hit_with_stats(ray, &mut stats, &intersect);
                stats
            })
            .reduce(TraversalStats::default, |mut a, b| {
                a.add(&b);
                a
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn node(min: [f32; 3], max: [f32; 3]) -> BvhNode {
        BvhNode::leaf(min, max, 0, 1)
    }

    #[test]
    fn slab_test_edge_cases() {
        let unit = node([0.0; 3], [1.0; 3]);
        let ray = |o: [f32; 3], d: [f32; 3]| Ray::with_range(Vec3::from_array(o), Vec3::from_array(d), 0.0, f32::INFINITY);
        let boxed = |node: &BvhNode, r: Ray, tmax: f32| ray_box(node, r.origin.into(), r.direction.recip().into(), r.tmin, tmax);
        // Axis-parallel, origin exactly on a face plane, in the face: hits (closed box).
        assert_eq!(boxed(&unit, ray([0.0, 0.5, -3.0], [0.0, 0.0, 1.0]), f32::INFINITY), Some(3.0));
        // The same with a negative zero component.
        assert_eq!(boxed(&unit, ray([1.0, 0.5, -3.0], [-0.0, 0.0, 1.0]), f32::INFINITY), Some(3.0));
        // Axis-parallel outside the slab with an infinite interval: misses (no `inf <= inf` hit).
        assert_eq!(boxed(&unit, ray([2.0, 0.5, -3.0], [0.0, 0.0, 1.0]), f32::INFINITY), None);
        // Along an edge of the box.
        assert_eq!(boxed(&unit, ray([1.0, 1.0, -3.0], [0.0, 0.0, 1.0]), f32::INFINITY), Some(3.0));
        // From inside: enters at tmin.
        assert_eq!(boxed(&unit, ray([0.5; 3], [1.0, -2.0, 0.3]), f32::INFINITY), Some(0.0));
        // Behind the origin: misses.
        assert_eq!(boxed(&unit, ray([0.5, 0.5, 3.0], [0.0, 0.0, 1.0]), f32::INFINITY), None);
        // A flat box (zero thickness in z), hit head on and in its plane.
        let flat = node([0.0, 0.0, 2.0], [1.0, 1.0, 2.0]);
        assert_eq!(boxed(&flat, ray([0.5, 0.5, 0.0], [0.0, 0.0, 1.0]), f32::INFINITY), Some(2.0));
        assert_eq!(boxed(&flat, ray([-1.0, 0.5, 2.0], [1.0, 0.0, 0.0]), f32::INFINITY), Some(1.0));
        // Beyond the interval.
        assert_eq!(boxed(&unit, ray([0.5, 0.5, -3.0], [0.0, 0.0, 1.0]), 2.5), None);
    }
}
