use super::*;

/// Where sample `sample` of pixel `pixel` lies within its stratum, in `[0, 1)²` of the stratum,
/// and which stratum it is in, for `spp` samples a pixel under `seed`.
fn in_stratum(spp: u32, seed: u32, pixel: u32, sample: u32) -> (Vec2, (u32, u32)) {
    let strata = Strata::new(spp);
    let rng = SampleRng::new(seed, pixel, sample);
    let p = pixel_offset(&strata, &rng, seed, pixel, sample);
    assert!(p.cmpge(Vec2::ZERO).all() && p.cmplt(Vec2::ONE).all(), "{p} is outside the pixel");
    let columns = (spp as f32).sqrt().ceil();
    let rows = (spp as f32 / columns).ceil();
    let cell = p * Vec2::new(columns, rows);
    (cell.fract(), (cell.x as u32, cell.y as u32))
}

/// Pearson's χ² of counts against equal expectations.
fn chi_square(counts: &[u64]) -> f64 {
    let total: u64 = counts.iter().sum();
    let expected = total as f64 / counts.len() as f64;
    counts.iter().map(|&c| (c as f64 - expected).powi(2) / expected).sum()
}

#[test]
fn pixel_samples_are_jittered_uniformly_within_their_strata() {
    // Over many seeds every sample of a pixel falls somewhere uniform within its stratum: the
    // position within the stratum, binned into 5 × 5 sub-cells, passes a χ² test, and its mean and
    // variance per axis are those of U(0, 1) (1/2 and 1/12). Samples at their strata's centres
    // (or any fixed point) put everything in one sub-cell.
    const SUB: usize = 5;
    for (spp, pixel) in [(4, 0), (6, 1234), (9, 77_777), (16, 5)] {
        let mut counts = [0u64; SUB * SUB];
        let (mut sum, mut sum2, mut n) = (Vec2::ZERO.as_dvec2(), Vec2::ZERO.as_dvec2(), 0.0f64);
        for seed in 0..2_000u32 {
            let mut cells = Vec::new();
            for sample in 0..spp {
                let (q, cell) = in_stratum(spp, seed, pixel, sample);
                cells.push(cell);
                let b = ((q * SUB as f32).as_uvec2().min(glam::UVec2::splat(SUB as u32 - 1))).as_usizevec2();
                counts[b.y * SUB + b.x] += 1;
                let q = q.as_dvec2();
                sum += q;
                sum2 += q * q;
                n += 1.0;
            }
            // jittered, not merely random: a pixel's samples are in different strata
            cells.sort_unstable();
            cells.dedup();
            assert_eq!(cells.len(), spp as usize, "spp {spp}, seed {seed}: two samples share a stratum");
        }
        // 24 degrees of freedom: P(χ² > 70) is about 2·10⁻⁶
        let chi2 = chi_square(&counts);
        assert!(chi2 < 70.0, "spp {spp}: χ² = {chi2:.1} over the sub-cells {counts:?}");
        let mean = sum / n;
        let variance = sum2 / n - mean * mean;
        // the standard errors are about 0.29 / √n and 0.075 / √n (n ≥ 8000)
        for axis in 0..2 {
            assert!((mean[axis] - 0.5).abs() < 0.02, "spp {spp}: mean {mean}");
            assert!((variance[axis] - 1.0 / 12.0).abs() < 0.006, "spp {spp}: variance {variance}");
        }
    }
}

#[test]
fn a_film_too_large_is_refused_with_its_memory() {
    let settings = |width, height| RenderSettings { width, height, ..RenderSettings::default() };
    // 2^28 pixels is the most: 9 GiB at 36 bytes a pixel
    assert!(settings(1 << 14, 1 << 14).check().is_ok());
    let e = settings(1 << 14, (1 << 14) + 1).check().unwrap_err().to_string();
    assert!(e.contains("9.0 GiB for the film") && e.contains("268435456 pixels (9.0 GiB)"), "{e}");
    let e = settings(u32::MAX, u32::MAX).check().unwrap_err().to_string();
    // (2^32 - 1)² · 36 bytes is past u64::MAX: film_bytes saturates, the message says it as it is
    assert!(e.contains("618475290336.0 GiB for the film"), "{e}");
    assert_eq!(film_bytes(u64::from(u32::MAX), u64::from(u32::MAX)), u64::MAX);
    assert_eq!(film_bytes(256, 256), 256 * 256 * FILM_BYTES_PER_PIXEL);
    // and a film is made only within the limit
    assert!(Film::new(1 << 15, 1 << 14).is_err());
    assert_eq!(Film::new(3, 2).unwrap().sums.len(), 6);
}
