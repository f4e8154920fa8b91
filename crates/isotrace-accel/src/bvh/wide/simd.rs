//! The wide BVH's AVX2 code: the eight-lane box test, the sorting network that orders entered lanes,
//! and the traversal compiled with them. Each function is a safe `#[target_feature]` function that
//! takes the `isotrace_geom::cpu::Avx2` token, so it can be reached only where the CPU was found
//! to have AVX2; the scalar forms are in `traverse.rs`, and the tests compare the two bit for bit.

use super::traverse::{DOWN, LaneRay, LaneTest, UP};
use super::{WIDTH, WideBvh, WideNode};
use crate::Ray;
use crate::structure::{Hit, TraversalStats};
use isotrace_geom::cpu::Avx2;
use std::arch::x86_64::*;

impl LaneTest for Avx2 {
    #[inline(always)]
    fn test(self, ray: &LaneRay, node: &WideNode, tmax: f32, near: &mut [f32; WIDTH]) -> u32 {
        // SAFETY: an `Avx2` exists only where the CPU has AVX2 (`isotrace_geom::cpu`).
        unsafe { test_lanes(self, ray, node, tmax, near) }
    }

    #[inline(always)]
    fn sort(self, near: &[f32; WIDTH], mask: u32) -> Option<[u32; WIDTH]> {
        // SAFETY: as above, the token proves AVX2.
        Some(unsafe { sort_lanes(self, near, mask) })
    }
}

impl WideBvh {
    /// [`WideBvh::traverse_lanes`] compiled for AVX2, so that the vector lane test inlines into it.
    #[target_feature(enable = "avx2")]
    pub(super) fn traverse_avx2<L: FnMut(u32, u32, &Ray) -> Option<(u32, f32)>>(
        &self,
        avx2: Avx2,
        ray: &Ray,
        any: bool,
        stats: &mut TraversalStats,
        leaf: L,
    ) -> Option<Hit> {
        self.traverse_lanes(avx2, *ray, any, stats, leaf)
    }
}

/// [`LaneRay::test_scalar`] on all 8 lanes at once.
#[target_feature(enable = "avx2")]
#[inline]
fn test_lanes(avx2: Avx2, ray: &LaneRay, node: &WideNode, tmax: f32, near: &mut [f32; WIDTH]) -> u32 {
    // `_mm256_max_ps(a, b)` / `_mm256_min_ps(a, b)` return `b` when either is NaN, so with the
    // accumulator as `b` a NaN distance leaves it unchanged: the scalar loop's rule.
    let tmin = _mm256_set1_ps(ray.tmin);
    let mut lo = tmin;
    let mut hi = _mm256_set1_ps(if ray.nonnegative { tmax } else { f32::INFINITY });
    for axis in 0..3 {
        let o = _mm256_set1_ps(ray.origin[axis]);
        // SAFETY: the node is 32-byte aligned and each row is 8 f32 = 32 bytes at a multiple of 32.
        let (bn, bf) = unsafe {
            (
                _mm256_load_ps(node.bounds[ray.near_row[axis]].as_ptr()),
                _mm256_load_ps(node.bounds[ray.far_row[axis]].as_ptr()),
            )
        };
        let tn = _mm256_mul_ps(_mm256_sub_ps(bn, o), _mm256_set1_ps(ray.near_scale[axis]));
        let tf = _mm256_mul_ps(_mm256_sub_ps(bf, o), _mm256_set1_ps(ray.far_scale[axis]));
        lo = _mm256_max_ps(tn, lo);
        hi = _mm256_min_ps(tf, hi);
    }
    let (lo, entered) = if ray.nonnegative {
        (lo, enter(avx2, lo, hi))
    } else {
        widen_and_enter(avx2, lo, hi, tmin, _mm256_set1_ps(tmax))
    };
    // SAFETY: `near` is 8 f32; unaligned store.
    unsafe { _mm256_storeu_ps(near.as_mut_ptr(), lo) };
    _mm256_movemask_ps(entered) as u32
}

/// The slab test's last step on eight lanes for a ray with `tmin < 0` (see [`LaneRay`] for
/// `tmin >= 0`, where the factors are folded into the inverse direction): the exit `hi` raised and
/// the entry `lo` lowered by the error factors (1 ± 2γ₃, by sign; see [`crate::slab`]), clamped to
/// `[tmin, tmax]`; returns the entries and the lanes entered (`lo <= hi`, `lo` finite).
/// `_mm256_min_ps(x, tmax)` with `x` first: a NaN (never produced here) would give `tmax`, as
/// `f32::min` does.
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn widen_and_enter(avx2: Avx2, lo: __m256, hi: __m256, tmin: __m256, tmax: __m256) -> (__m256, __m256) {
    let (up, down) = (_mm256_set1_ps(UP), _mm256_set1_ps(DOWN));
    let hi_scale = _mm256_blendv_ps(down, up, _mm256_cmp_ps::<_CMP_GE_OQ>(hi, _mm256_setzero_ps()));
    let lo_scale = _mm256_blendv_ps(up, down, _mm256_cmp_ps::<_CMP_GE_OQ>(lo, _mm256_setzero_ps()));
    let (lo, hi) = (_mm256_max_ps(_mm256_mul_ps(lo, lo_scale), tmin), _mm256_min_ps(_mm256_mul_ps(hi, hi_scale), tmax));
    (lo, enter(avx2, lo, hi))
}

/// The lanes entered: `lo <= hi` with a finite entry (an axis-parallel ray outside a slab has
/// `lo = +inf` when `tmax` is infinite).
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn enter(_avx2: Avx2, lo: __m256, hi: __m256) -> __m256 {
    let entered = _mm256_cmp_ps::<_CMP_LE_OQ>(lo, hi);
    let finite = _mm256_cmp_ps::<_CMP_NEQ_OQ>(lo, _mm256_set1_ps(f32::INFINITY));
    _mm256_and_ps(entered, finite)
}

/// The eight lanes of the bit mask `mask` as a vector mask: all ones in lane `k` where bit `k` is set.
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn lane_mask(_avx2: Avx2, mask: u32) -> __m256i {
    let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(mask as i32), bits), bits)
}

/// The lanes of `mask` ordered by their entries in `near`, nearest first, as keys whose low three
/// bits are the lane (the rest of the bits `mask` leaves out come after them): Batcher's odd-even
/// merge sort for eight, 19 comparators in six layers, on one vector without a branch. The keys are
/// the entries' bit patterns, which order as the values for entries `>= 0` (the usual `tmin >= 0`);
/// negative entries (a negative `tmin`) order after them, which costs time, never a hit.
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn sort_lanes(avx2: Avx2, near: &[f32; WIDTH], mask: u32) -> [u32; WIDTH] {
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let hit = lane_mask(avx2, mask);
    // SAFETY: `near` is 8 f32; unaligned load.
    let near = unsafe { _mm256_loadu_ps(near.as_ptr()) };
    let keys = _mm256_or_si256(_mm256_andnot_si256(_mm256_set1_epi32(7), _mm256_castps_si256(near)), lanes);
    let mut v = _mm256_blendv_epi8(_mm256_set1_epi32(-1), keys, hit);
    // each layer: the partner of every lane, and the lanes that keep the smaller key
    macro_rules! layer {
        ($p0:expr, $p1:expr, $p2:expr, $p3:expr, $p4:expr, $p5:expr, $p6:expr, $p7:expr; $low:expr) => {{
            let partner = _mm256_permutevar8x32_epi32(v, _mm256_setr_epi32($p0, $p1, $p2, $p3, $p4, $p5, $p6, $p7));
            let (lo, hi) = (_mm256_min_epu32(v, partner), _mm256_max_epu32(v, partner));
            let low = lane_mask(avx2, $low);
            v = _mm256_blendv_epi8(hi, lo, low);
        }};
    }
    layer!(1, 0, 3, 2, 5, 4, 7, 6; 0b0101_0101); // (0,1) (2,3) (4,5) (6,7)
    layer!(2, 3, 0, 1, 6, 7, 4, 5; 0b0011_0011); // (0,2) (1,3) (4,6) (5,7)
    layer!(0, 2, 1, 3, 4, 6, 5, 7; 0b0010_0011 | 0b0001_0001); // (1,2) (5,6); 0, 3, 4, 7 alone
    layer!(4, 5, 6, 7, 0, 1, 2, 3; 0b0000_1111); // (0,4) (1,5) (2,6) (3,7)
    layer!(0, 1, 4, 5, 2, 3, 6, 7; 0b0000_1111 | 0b1100_0011); // (2,4) (3,5); 0, 1, 6, 7 alone
    layer!(0, 2, 1, 4, 3, 6, 5, 7; 0b0010_1011 | 0b1000_0001); // (1,2) (3,4) (5,6); 0, 7 alone
    let mut out = [0u32; WIDTH];
    // SAFETY: `out` is 8 u32; unaligned store.
    unsafe { _mm256_storeu_si256(out.as_mut_ptr().cast(), v) };
    out
}
