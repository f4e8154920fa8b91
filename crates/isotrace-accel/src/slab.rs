//! The robust ray-box slab test every structure shares, and a small traversal stack.
//!
//! The slab test is in `f32` (Kay and Kajiya 1986; the branch-free form of Williams et al. 2005),
//! made robust as follows:
//! - the far distance is enlarged by `1 + 2·γ₃` (Ize 2013, "Robust BVH ray traversal"), covering the
//!   rounding of the subtraction, the multiplication and the reciprocal, so grazing rays are not lost;
//!   the near distance is lowered by the same factor, so an entry distance rounded up never makes a
//!   closest-hit traversal skip a node holding a slightly nearer hit;
//! - boxes are rounded outward from `f64` at build time (by the structures);
//! - an axis-parallel ray whose origin lies exactly on a slab plane gives `0 · ∞ = NaN` there; that
//!   axis then constrains nothing (the ray runs inside the closed slab).

use crate::bvh::BvhNode;
use glam::Vec3A;

/// `γ₃ = 3u / (1 − 3u)` with `u = 2⁻²⁴` (the unit roundoff of `f32`), PBRT's error bound for three
/// rounded operations.
pub(crate) const GAMMA3: f32 = 3.0 * (f32::EPSILON * 0.5) / (1.0 - 3.0 * (f32::EPSILON * 0.5));

/// The parameter where the ray from `origin` with inverse direction `inv` enters `node`'s box
/// within `[tmin, tmax]`, or `None` on a miss. An axis the ray is parallel to, with the origin on
/// one of its slab planes (`0 · ∞ = NaN`), does not restrict: the closed slab holds the ray. The far
/// distance is enlarged by `1 + 2γ₃` so that rounding never loses a box the ray touches.
#[inline(always)]
pub(crate) fn ray_box(node: &BvhNode, origin: Vec3A, inv: Vec3A, tmin: f32, tmax: f32) -> Option<f32> {
    ray_box_interval(node.min, node.max, origin, inv, tmin, tmax).map(|(near, _)| near)
}

/// The parameter range `[near, far]` of the ray inside the box `min..max`, clipped to `[tmin, tmax]`,
/// conservatively (see [`ray_box`]): `None` on a miss.
#[inline(always)]
pub(crate) fn ray_box_interval(
    min: [f32; 3],
    max: [f32; 3],
    origin: Vec3A,
    inv: Vec3A,
    tmin: f32,
    tmax: f32,
) -> Option<(f32, f32)> {
    // all three slabs at once (SIMD lanes)
    let t1 = (Vec3A::from_array(min) - origin) * inv;
    let t2 = (Vec3A::from_array(max) - origin) * inv;
    let free = t1.is_nan_mask() | t2.is_nan_mask();
    let lo = Vec3A::select(free, Vec3A::NEG_INFINITY, t1.min(t2));
    let hi = Vec3A::select(free, Vec3A::INFINITY, t1.max(t2));
    let near = lo.max_element();
    let far = hi.min_element();
    // the entry lowered toward -inf by the same factor, so that an entry rounded up never makes a
    // traversal skip a node holding a hit just before its best so far
    let near = (near * if near >= 0.0 { 1.0 - 2.0 * GAMMA3 } else { 1.0 + 2.0 * GAMMA3 }).max(tmin);
    // enlarged away from zero whatever its sign (tmin may be negative); a product, so that
    // `-inf` stays `-inf`; monotone, so enlarging the smallest is enlarging each
    let far = (far * if far >= 0.0 { 1.0 + 2.0 * GAMMA3 } else { 1.0 - 2.0 * GAMMA3 }).min(tmax);
    // `near = +inf` happens for an axis-parallel ray outside a slab when `tmax` is infinite
    (near <= far && near != f32::INFINITY).then_some((near, far))
}

/// The usual traversal stack: (node, entry distance) pairs, 64 inline.
pub(crate) type Stack = InlineStack<(u32, f32), 64>;

/// A traversal stack of `N` entries (any `Copy` type) that lives on the call stack for ordinary depths and spills to
/// the heap for the rare deeper tree (entries are whatever a structure keeps per pending node).
pub(crate) struct InlineStack<T: Copy, const N: usize> {
    /// Entries `..len` are initialized.
    inline: [std::mem::MaybeUninit<T>; N],
    len: usize,
    spill: Vec<T>,
}

impl<T: Copy, const N: usize> InlineStack<T, N> {
    /// An empty stack (its inline storage left uninitialized: no per-query zeroing).
    #[inline]
    pub(crate) fn new() -> Self {
        Self { inline: [const { std::mem::MaybeUninit::uninit() }; N], len: 0, spill: Vec::new() }
    }

    #[inline]
    pub(crate) fn push(&mut self, entry: T) {
        if self.len < N {
            self.inline[self.len] = std::mem::MaybeUninit::new(entry);
            self.len += 1;
        } else {
            self.spill.push(entry);
        }
    }

    #[inline]
    pub(crate) fn pop(&mut self) -> Option<T> {
        if let Some(entry) = self.spill.pop() {
            return Some(entry);
        }
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        // SAFETY: entries below the old `len` were written by `push`.
        Some(unsafe { self.inline[self.len].assume_init() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Ray;
    use glam::Vec3;

    fn node(min: [f32; 3], max: [f32; 3]) -> BvhNode {
        BvhNode::leaf(min, max, 0, 1)
    }

    #[test]
    fn slab_test_edge_cases() {
        let unit = node([0.0; 3], [1.0; 3]);
        let ray =
            |o: [f32; 3], d: [f32; 3]| Ray::with_range(Vec3::from_array(o), Vec3::from_array(d), 0.0, f32::INFINITY);
        // entries come back lowered by at most 2γ₃ relative: compare them to the exact value
        let boxed = |node: &BvhNode, r: Ray, tmax: f32| {
            ray_box(node, r.origin.into(), r.direction.recip().into(), r.tmin, tmax).map(|t| {
                let exact = (t * (1.0 + 4.0 * GAMMA3)).round();
                assert!(t <= exact && exact - t <= 4.0 * GAMMA3 * exact.abs(), "{t} is not just below {exact}");
                exact
            })
        };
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
