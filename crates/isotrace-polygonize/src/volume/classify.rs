//! Pass 1 of the volume engine: one row of samples becomes a bit mask of its inside samples, with
//! the row's range and whether it holds a NaN. [`classify_row_scalar`] and its AVX2 twin
//! (`simd.rs`, eight samples a comparison) give the same bits and the same range;
//! [`classify_row`] takes the scalar path unless it is handed the [`Avx2`] token.

#[cfg(target_arch = "x86_64")]
mod simd;

use super::engine::Scan;
use isotrace_geom::cpu::Avx2;

/// Pass 1 on one row: sets bit `x` of `out` when sample `x` is inside (`v >= from`), clears the
/// padding bits, and returns the row's range and whether it holds a NaN; with AVX2 when `simd`
/// holds the token.
#[inline]
pub(super) fn classify_row(simd: Option<Avx2>, row: &[f32], from: f32, out: &mut [u64]) -> Scan {
    #[cfg(target_arch = "x86_64")]
    if let Some(token) = simd {
        return simd::classify_row(token, row, from, out);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = simd;
    classify_row_scalar(row, from, out)
}

/// [`classify_row`] without SIMD intrinsics.
pub(super) fn classify_row_scalar(row: &[f32], from: f32, out: &mut [u64]) -> Scan {
    let mut s = Scan::EMPTY;
    for (w, word) in out.iter_mut().enumerate() {
        let chunk = &row[(64 * w).min(row.len())..(64 * w + 64).min(row.len())];
        let mut bits = 0u64;
        for (b, &v) in chunk.iter().enumerate() {
            bits |= ((v >= from) as u64) << b;
            s.lo = s.lo.min(v);
            s.hi = s.hi.max(v);
            s.nan |= v.is_nan();
        }
        *word = bits;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use isotrace_geom::test_random::SplitMix;

    /// Rows of every length around the word and lane boundaries, with values at the threshold,
    /// infinities and NaN: the AVX2 path (where the CPU has it) gives the scalar path's bits, range
    /// and NaN flag.
    #[test]
    fn the_simd_and_scalar_rows_agree() {
        let mut rng = SplitMix(7);
        let from = 0.25f32;
        let mut compared = 0;
        for len in [1usize, 2, 7, 8, 9, 63, 64, 65, 127, 128, 129, 200, 513] {
            for round in 0..8 {
                let row: Vec<f32> = (0..len)
                    .map(|_| match rng.next_u64() % 16 {
                        0 => from,
                        1 => f32::INFINITY,
                        2 => f32::NEG_INFINITY,
                        3 if round % 2 == 1 => f32::NAN,
                        _ => rng.unit_f32() * 2.0 - 1.0,
                    })
                    .collect();
                let words = len.div_ceil(64);
                let mut scalar = vec![u64::MAX; words];
                let s = classify_row_scalar(&row, from, &mut scalar);
                for (x, &v) in row.iter().enumerate() {
                    assert_eq!((scalar[x / 64] >> (x % 64)) & 1 == 1, v >= from, "len {len}, sample {x}");
                }
                assert_eq!(s.nan, row.iter().any(|v| v.is_nan()));
                let Some(token) = Avx2::get() else { continue };
                let mut wide = vec![u64::MAX; words];
                let v = classify_row(Some(token), &row, from, &mut wide);
                assert_eq!(wide, scalar, "len {len}, round {round}");
                assert_eq!(v.nan, s.nan, "len {len}, round {round}");
                // the range matters only without NaN (a volume with one is refused)
                if !s.nan {
                    assert_eq!((v.lo, v.hi), (s.lo, s.hi), "len {len}, round {round}");
                }
                compared += 1;
            }
        }
        if Avx2::get().is_some() {
            assert_eq!(compared, 13 * 8);
        }
    }
}
