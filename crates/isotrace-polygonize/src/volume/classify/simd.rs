//! The AVX2 twin of [`super::classify_row_scalar`]: eight samples a comparison, the row's tail
//! (under a whole word) by the scalar routine.

use super::classify_row_scalar;
use crate::volume::engine::Scan;
use isotrace_geom::cpu::Avx2;
use std::arch::x86_64::*;

/// [`super::classify_row`] with AVX2.
#[inline]
pub(super) fn classify_row(token: Avx2, row: &[f32], from: f32, out: &mut [u64]) -> Scan {
    // SAFETY: the token proves the CPU supports AVX2 and FMA, all that `classify_row_avx2` enables.
    unsafe { classify_row_avx2(token, row, from, out) }
}

#[target_feature(enable = "avx2,fma")]
fn classify_row_avx2(_token: Avx2, row: &[f32], from: f32, out: &mut [u64]) -> Scan {
    let full = (row.len() / 64).min(out.len());
    let threshold = _mm256_set1_ps(from);
    let (mut lo, mut hi) = (_mm256_set1_ps(f32::INFINITY), _mm256_set1_ps(f32::NEG_INFINITY));
    let mut nan = _mm256_setzero_ps();
    for (w, word) in out[..full].iter_mut().enumerate() {
        let mut bits = 0u64;
        for q in 0..8 {
            let lanes = &row[64 * w + 8 * q..64 * w + 8 * q + 8];
            // SAFETY: `lanes` holds the eight f32 read (64 · w + 8 · q + 8 ≤ 64 · full ≤ row.len())
            let v = unsafe { _mm256_loadu_ps(lanes.as_ptr()) };
            let inside = _mm256_cmp_ps::<_CMP_GE_OQ>(v, threshold);
            bits |= (_mm256_movemask_ps(inside) as u32 as u64) << (8 * q);
            lo = _mm256_min_ps(lo, v);
            hi = _mm256_max_ps(hi, v);
            nan = _mm256_or_ps(nan, _mm256_cmp_ps::<_CMP_UNORD_Q>(v, v));
        }
        *word = bits;
    }
    let (mut l, mut h) = ([0f32; 8], [0f32; 8]);
    // SAFETY: `l` and `h` hold eight f32 each
    unsafe {
        _mm256_storeu_ps(l.as_mut_ptr(), lo);
        _mm256_storeu_ps(h.as_mut_ptr(), hi);
    }
    let mut s = Scan {
        lo: l.iter().copied().fold(f32::INFINITY, f32::min),
        hi: h.iter().copied().fold(f32::NEG_INFINITY, f32::max),
        nan: _mm256_movemask_ps(nan) != 0,
    };
    if full < out.len() {
        s = s.join(classify_row_scalar(&row[64 * full..], from, &mut out[full..]));
    }
    s
}
