//! Ray traversal of the wide BVH: one loop ([`WideBvh::traverse_lanes`]) over a stack of lanes, with
//! the lane test as a parameter ([`LaneTest`]): [`ScalarLanes`] here, the AVX2 test in `simd.rs`,
//! taken only with the `isotrace_geom::cpu::Avx2` token. Both give the same lanes and entries, bit for
//! bit (the tests compare them).

use super::{LEAF_BIT, WIDTH, WideBvh, WideNode};
use crate::Ray;
use crate::slab::{GAMMA3, InlineStack, ray_box_interval};
use crate::structure::{Hit, TraversalStats, offer};
use glam::Vec3A;
#[cfg(target_arch = "x86_64")]
use isotrace_geom::cpu::Avx2;

/// How a traversal tests a node's eight lanes and orders the entered ones: [`ScalarLanes`]
/// everywhere, or the `Avx2` token on x86-64 CPUs that have it (its implementation is in `simd.rs`).
pub(crate) trait LaneTest: Copy {
    /// The lanes `ray` enters within `[tmin, tmax]` as a bit mask, their entry distances in `near`.
    fn test(self, ray: &LaneRay, node: &WideNode, tmax: f32, near: &mut [f32; WIDTH]) -> u32;
    /// The lanes of `mask` (three or more) nearest first, as keys whose low three bits are the
    /// lane, or `None` where the traversal's own insertion sort is the better choice.
    fn sort(self, near: &[f32; WIDTH], mask: u32) -> Option<[u32; WIDTH]>;
}

/// The lane test as a loop over the lanes, on every CPU.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ScalarLanes;

impl LaneTest for ScalarLanes {
    #[inline(always)]
    fn test(self, ray: &LaneRay, node: &WideNode, tmax: f32, near: &mut [f32; WIDTH]) -> u32 {
        ray.test_scalar(node, tmax, near)
    }

    #[inline(always)]
    fn sort(self, _near: &[f32; WIDTH], _mask: u32) -> Option<[u32; WIDTH]> {
        None
    }
}

impl WideBvh {
    /// The shared traversal of the caller's per-primitive closure (with `any`, stops at the first hit).
    pub(super) fn traverse<F: FnMut(u32, &Ray) -> Option<f32>>(
        &self,
        ray: &Ray,
        any: bool,
        stats: &mut TraversalStats,
        mut intersect: F,
    ) -> Option<Hit> {
        let primitives = &self.primitive_indices;
        let mut tested = TraversalStats::default();
        let hit = self.traverse_leaves(ray, any, stats, |first, count, shrunk| {
            let (mut best, mut tmax) = (None, shrunk.tmax);
            for &primitive in &primitives[first as usize..(first + count) as usize] {
                if offer(primitive, shrunk, &mut tmax, &mut best, &mut tested, &mut intersect) && any {
                    break;
                }
            }
            best.map(|h: Hit| (h.primitive, h.t))
        });
        stats.add(&tested);
        hit
    }

    /// Traversal with a callback per leaf instead of per primitive: `leaf(first, count, &ray)` is given
    /// the leaf's range of the primitive index array and the ray with `tmax` shrunk to the best hit so
    /// far, and returns the best hit in the leaf as `(id, t)` with `t` in the ray's range (the id is
    /// reported back as the hit's `primitive`). Leaf-level code can test a whole leaf at once (four
    /// triangles on SIMD lanes, from blocks laid out by [`WideBvh::pad_leaves`]). Counts nodes only.
    pub fn traverse_leaves<L: FnMut(u32, u32, &Ray) -> Option<(u32, f32)>>(
        &self,
        ray: &Ray,
        any: bool,
        stats: &mut TraversalStats,
        leaf: L,
    ) -> Option<Hit> {
        if self.nodes.is_empty() || !ray.is_valid() {
            return None;
        }
        #[cfg(target_arch = "x86_64")]
        if let Some(avx2) = Avx2::get() {
            // SAFETY: the token proves the CPU has AVX2.
            return unsafe { self.traverse_avx2(avx2, ray, any, stats, leaf) };
        }
        self.traverse_lanes(ScalarLanes, *ray, any, stats, leaf)
    }

    /// The traversal loop, with the lane test `lane_test` ([`ScalarLanes`], or the AVX2 token).
    ///
    /// The ray comes by value, so that a caller making rays in a loop keeps them in registers.
    #[inline(always)]
    pub(crate) fn traverse_lanes<T: LaneTest, L: FnMut(u32, u32, &Ray) -> Option<(u32, f32)>>(
        &self,
        lane_test: T,
        ray: Ray,
        any: bool,
        stats: &mut TraversalStats,
        mut leaf: L,
    ) -> Option<Hit> {
        // the ray's components read one by one into vector registers: `Ray::is_valid` on a ray the
        // caller has just stored piecewise loads y and z as one vector, which stalls store forwarding
        let origin = Vec3A::new(ray.origin.x, ray.origin.y, ray.origin.z);
        let direction = Vec3A::new(ray.direction.x, ray.direction.y, ray.direction.z);
        // `Ray::is_valid`, on the registers
        if !(origin.is_finite() && direction.is_finite() && direction != Vec3A::ZERO && ray.tmin <= ray.tmax) {
            return None;
        }
        let inverse = direction.recip();
        ray_box_interval(self.bounds_min, self.bounds_max, origin, inverse, ray.tmin, ray.tmax)?;
        let lanes = LaneRay::new(origin, inverse, ray.tmin);
        let mut best: Option<Hit> = None;
        let mut tmax = ray.tmax;
        // (child reference, count, entry distance) of the lanes still to visit
        let mut stack: InlineStack<(u32, u32, f32), 96> = InlineStack::new();
        // the entry visited next without a round trip through the stack: the nearest child hit
        let (mut child, mut count, mut entry) = (0u32, 0u32, ray.tmin);
        loop {
            if entry <= tmax {
                if child & LEAF_BIT != 0 {
                    if let Some((primitive, t)) = leaf(child & !LEAF_BIT, count, &Ray { tmax, ..ray })
                        && t >= ray.tmin
                        && t <= tmax
                    {
                        tmax = t;
                        best = Some(Hit { primitive, t });
                        if any {
                            return best;
                        }
                    }
                } else {
                    let node = &self.nodes[child as usize];
                    stats.nodes_visited += 1;
                    let mut near = [0f32; WIDTH];
                    let mask = lane_test.test(&lanes, node, tmax, &mut near);
                    if mask != 0 {
                        let first = mask.trailing_zeros() as usize;
                        let rest = mask & (mask - 1);
                        if rest == 0 {
                            // one lane: straight on
                            (child, count, entry) = (node.child[first], node.count[first], near[first]);
                            continue;
                        }
                        if any {
                            // any hit: the first hit found ends the walk, so no distance order; the
                            // lanes' own order (leaves first, then larger boxes, set by the collapse)
                            // is the order most likely to find one soon: the lowest lane next, the
                            // others pushed so that the lower pop first
                            let mut bits = rest;
                            while bits != 0 {
                                let lane = 31 - bits.leading_zeros() as usize;
                                bits &= !(1 << lane);
                                stack.push((node.child[lane], node.count[lane], near[lane]));
                            }
                            (child, count, entry) = (node.child[first], node.count[first], near[first]);
                            continue;
                        }
                        let second = rest.trailing_zeros() as usize;
                        if rest & (rest - 1) == 0 {
                            // two lanes: the nearer next, the other pushed
                            let (a, b) = if near[second] < near[first] { (second, first) } else { (first, second) };
                            stack.push((node.child[b], node.count[b], near[b]));
                            (child, count, entry) = (node.child[a], node.count[a], near[a]);
                            continue;
                        }
                        if let Some(sorted) = lane_test.sort(&near, mask) {
                            // more, with a vector sort: the lanes near to far by a branchless network
                            let n = mask.count_ones() as usize;
                            for &key in sorted[1..n].iter().rev() {
                                let lane = (key & 7) as usize;
                                stack.push((node.child[lane], node.count[lane], near[lane]));
                            }
                            let lane = (sorted[0] & 7) as usize;
                            (child, count, entry) = (node.child[lane], node.count[lane], near[lane]);
                            continue;
                        }
                        // more: sorted far to near; the nearest visited next, the others pushed so that
                        // the nearer of them are popped first
                        let mut order = [(0f32, 0usize); WIDTH];
                        let mut n = 0;
                        let mut bits = mask;
                        while bits != 0 {
                            let lane = bits.trailing_zeros() as usize;
                            bits &= bits - 1;
                            let t = near[lane];
                            let mut k = n;
                            while k > 0 && order[k - 1].0 <= t {
                                order[k] = order[k - 1];
                                k -= 1;
                            }
                            order[k] = (t, lane);
                            n += 1;
                        }
                        for &(t, lane) in &order[..n - 1] {
                            stack.push((node.child[lane], node.count[lane], t));
                        }
                        let (t, lane) = order[n - 1];
                        (child, count, entry) = (node.child[lane], node.count[lane], t);
                        continue;
                    }
                }
            }
            match stack.pop() {
                Some(next) => (child, count, entry) = next,
                None => return best,
            }
        }
    }
}

/// The error factors of the slab test, `1 − 2γ₃` and `1 + 2γ₃` (see [`crate::slab`]).
pub(crate) const DOWN: f32 = 1.0 - 2.0 * GAMMA3;
/// See [`DOWN`].
pub(crate) const UP: f32 = 1.0 + 2.0 * GAMMA3;

/// The inverse direction component `inv` the near and the far planes are scaled by, for a ray with
/// `tmin >= 0`: `inv · (1 − 2γ₃)` and `inv · (1 + 2γ₃)`, so that the lane test needs no error step of
/// its own (see [`LaneRay`]); `(inv, inv)` otherwise.
#[inline(always)]
pub(crate) fn plane_scales(inv: f32, nonnegative: bool) -> (f32, f32) {
    if nonnegative { (inv * DOWN, inv * UP) } else { (inv, inv) }
}

/// The ray in the form the lane test takes: origin, per axis the factors of the near and the far
/// planes' distances, the rows of the node's bounds holding the near and the far planes (the max row
/// for a negative direction, `-0.0` included), and whether `tmin >= 0`.
///
/// The distance to a plane is `(b − o) · s`. For `tmin >= 0`, `s` is the inverse direction times
/// `1 − 2γ₃` for near planes and `1 + 2γ₃` for far ones ([`plane_scales`]): each distance then carries
/// four roundings (the subtraction, the reciprocal, the scaling and the product), `(1 + u)⁴ (1 − 2γ₃)
/// < 1 < (1 − u)⁴ (1 + 2γ₃)`, so a near distance `>= 0` is never above the true one and a far
/// distance `>= 0` never below it: the interval `[max(near, tmin), min(far, tmax)]` holds the true
/// one, with no error step after the products (a negative near distance is below `tmin` either way,
/// and a negative far distance, true or computed, rules the box out either way). For `tmin < 0` the
/// factors depend on the sign of the result and come after (`widen_and_enter` in `simd.rs`, and the
/// scalar test's last step).
pub(crate) struct LaneRay {
    pub(super) origin: [f32; 3],
    pub(super) near_scale: [f32; 3],
    pub(super) far_scale: [f32; 3],
    pub(super) near_row: [usize; 3],
    pub(super) far_row: [usize; 3],
    pub(super) tmin: f32,
    pub(super) nonnegative: bool,
}

impl LaneRay {
    #[inline(always)]
    pub(crate) fn new(origin: Vec3A, inverse: Vec3A, tmin: f32) -> Self {
        let inverse = inverse.to_array();
        let nonnegative = tmin >= 0.0;
        let near_is_max = [inverse[0] < 0.0, inverse[1] < 0.0, inverse[2] < 0.0];
        let near_row = [0, 1, 2].map(|axis| if near_is_max[axis] { 3 + axis } else { axis });
        let far_row = [0, 1, 2].map(|axis| if near_is_max[axis] { axis } else { 3 + axis });
        let scales = inverse.map(|inv| plane_scales(inv, nonnegative));
        Self {
            origin: origin.to_array(),
            near_scale: scales.map(|s| s.0),
            far_scale: scales.map(|s| s.1),
            near_row,
            far_row,
            tmin,
            nonnegative,
        }
    }

    /// The lanes the ray enters within `[tmin, tmax]` as a bit mask, their entry distances in `near`.
    pub(crate) fn test_scalar(&self, node: &WideNode, tmax: f32, near: &mut [f32; WIDTH]) -> u32 {
        let mut mask = 0;
        for (lane, entry) in near.iter_mut().enumerate() {
            let (mut lo, mut hi) = (self.tmin, if self.nonnegative { tmax } else { f32::INFINITY });
            for axis in 0..3 {
                let tn = (node.bounds[self.near_row[axis]][lane] - self.origin[axis]) * self.near_scale[axis];
                let tf = (node.bounds[self.far_row[axis]][lane] - self.origin[axis]) * self.far_scale[axis];
                // a NaN (origin on the plane of an axis the ray is parallel to) constrains nothing,
                // as `maxps`/`minps` with the accumulator second do
                if !tn.is_nan() {
                    lo = lo.max(tn);
                }
                if !tf.is_nan() {
                    hi = hi.min(tf);
                }
            }
            if !self.nonnegative {
                hi = (hi * if hi >= 0.0 { UP } else { DOWN }).min(tmax);
                lo = (lo * if lo >= 0.0 { DOWN } else { UP }).max(self.tmin);
            }
            if lo <= hi && lo != f32::INFINITY {
                *entry = lo;
                mask |= 1 << lane;
            }
        }
        mask
    }
}
