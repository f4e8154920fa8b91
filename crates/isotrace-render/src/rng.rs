//! Counter-based random numbers: Philox4x32-10 (Salmon, Moraes, Dror and Shaw 2011, "Parallel random
//! numbers: as easy as 1, 2, 3").
//!
//! A counter-based generator is a keyed bijection: the numbers of a draw depend only on its key and
//! its counter, never on what was drawn before. The renderer keys each draw by (pixel, seed) and
//! counts (sample, bounce, slot), so a pixel's samples are the same whichever thread renders them,
//! in whatever order, and a render stopped after some samples continues with exactly the numbers an
//! uninterrupted one would have used.
//!
//! Philox4x32 maps a 128-bit counter and a 64-bit key through ten rounds, each two 32 × 32 → 64-bit
//! multiplications whose high and low halves are mixed with the other words and the key, the key
//! bumped by the Weyl constants between rounds; it passes BigCrush with a margin of three rounds.

/// The Philox4x32 round multipliers.
pub(crate) const M0: u32 = 0xD251_1F53;
pub(crate) const M1: u32 = 0xCD9E_8D57;
/// The Weyl sequence constants the key is bumped by each round (the golden ratio and √3 − 1).
pub(crate) const W0: u32 = 0x9E37_79B9;
pub(crate) const W1: u32 = 0xBB67_AE85;

/// The high and low halves of `a · b`.
#[inline(always)]
fn mulhilo(a: u32, b: u32) -> (u32, u32) {
    let p = u64::from(a) * u64::from(b);
    ((p >> 32) as u32, p as u32)
}

/// Philox4x32-10 of `counter` under `key`: four independent uniformly distributed 32-bit words.
#[inline(always)]
pub(crate) fn philox4x32(counter: [u32; 4], key: [u32; 2]) -> [u32; 4] {
    let (mut c, mut k) = (counter, key);
    for round in 0..10 {
        if round > 0 {
            k = [k[0].wrapping_add(W0), k[1].wrapping_add(W1)];
        }
        let (hi0, lo0) = mulhilo(M0, c[0]);
        let (hi1, lo1) = mulhilo(M1, c[2]);
        c = [hi1 ^ c[1] ^ k[0], lo1, hi0 ^ c[3] ^ k[1], lo0];
    }
    c
}

/// Philox4x32-10 of two counters under one key at once: the same words as two calls of
/// [`philox4x32`], computed side by side so that each round's four multiplications can go to one
/// SIMD multiply (and the two blocks' chains overlap).
#[inline(always)]
pub(crate) fn philox4x32x2(a: [u32; 4], b: [u32; 4], key: [u32; 2]) -> ([u32; 4], [u32; 4]) {
    let (mut c, mut k) = ([a, b], key);
    for round in 0..10 {
        if round > 0 {
            k = [k[0].wrapping_add(W0), k[1].wrapping_add(W1)];
        }
        let mut next = [[0u32; 4]; 2];
        for (n, c) in next.iter_mut().zip(&c) {
            let (hi0, lo0) = mulhilo(M0, c[0]);
            let (hi1, lo1) = mulhilo(M1, c[2]);
            *n = [hi1 ^ c[1] ^ k[0], lo1, hi0 ^ c[3] ^ k[1], lo0];
        }
        c = next;
    }
    (c[0], c[1])
}

/// A 32-bit word as a float in `[0, 1)`: its top 24 bits over 2²⁴, so every value is exact and the
/// largest is `1 − 2⁻²⁴`.
#[inline(always)]
pub(crate) fn unit_float(bits: u32) -> f32 {
    (bits >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// The random numbers of one pixel sample: draws keyed by (pixel, seed) and counted by
/// (sample, bounce, slot).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct SampleRng {
    key: [u32; 2],
    sample: u32,
}

impl SampleRng {
    /// The generator of sample `sample` of pixel `pixel` (the row-major index) under `seed`.
    pub(crate) fn new(seed: u32, pixel: u32, sample: u32) -> Self {
        Self { key: [pixel, seed], sample }
    }

    /// Four uniform numbers in `[0, 1)` for draw `slot` at bounce `bounce` of this sample.
    #[inline]
    pub(crate) fn uniform4(&self, bounce: u32, slot: u32) -> [f32; 4] {
        philox4x32([self.sample, bounce, slot, 0], self.key).map(unit_float)
    }

    /// The draws of slots 0 and 1 at bounce `bounce` at once: `(uniform4(bounce, 0),
    /// uniform4(bounce, 1))`, the same numbers.
    #[inline]
    pub(crate) fn uniform4x2(&self, bounce: u32) -> ([f32; 4], [f32; 4]) {
        let (a, b) = philox4x32x2([self.sample, bounce, 0, 0], [self.sample, bounce, 1, 0], self.key);
        (a.map(unit_float), b.map(unit_float))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn philox_matches_the_known_answers_of_its_authors() {
        // the known-answer vectors published with Random123 (kat_vectors, philox4x32 10 rounds)
        assert_eq!(philox4x32([0; 4], [0; 2]), [0x6627_e8d5, 0xe169_c58d, 0xbc57_ac4c, 0x9b00_dbd8]);
        assert_eq!(philox4x32([u32::MAX; 4], [u32::MAX; 2]), [0x408f_276d, 0x41c8_3b0e, 0xa20b_c7c6, 0x6d54_51fd]);
        assert_eq!(
            philox4x32([0x243f_6a88, 0x85a3_08d3, 0x1319_8a2e, 0x0370_7344], [0xa409_3822, 0x299f_31d0]),
            [0xd16c_fe09, 0x94fd_cceb, 0x5001_e420, 0x2412_6ea1]
        );
    }

    #[test]
    fn two_blocks_at_once_are_two_blocks() {
        let mut x = 0x1234_5678u32;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            x
        };
        for _ in 0..1000 {
            let (a, b, key) = ([next(), next(), next(), next()], [next(), next(), next(), next()], [next(), next()]);
            assert_eq!(philox4x32x2(a, b, key), (philox4x32(a, key), philox4x32(b, key)));
        }
        let rng = SampleRng::new(3, 77, 5);
        assert_eq!(rng.uniform4x2(2), (rng.uniform4(2, 0), rng.uniform4(2, 1)));
    }

    #[test]
    fn unit_floats_stay_below_one() {
        assert_eq!(unit_float(0), 0.0);
        assert!(unit_float(u32::MAX) < 1.0);
        assert_eq!(unit_float(u32::MAX), 1.0 - 1.0 / (1u32 << 24) as f32);
    }

    #[test]
    fn draws_look_uniform_and_independent_of_their_neighbours() {
        // a chi-square test over 64 bins, and the correlation of successive draws
        let mut bins = [0u32; 64];
        let (mut sum_xy, mut sum_x, mut n) = (0f64, 0f64, 0f64);
        for pixel in 0..2000u32 {
            for sample in 0..16 {
                let [a, b, c, d] = SampleRng::new(7, pixel, sample).uniform4(0, 0);
                for x in [a, b, c, d] {
                    bins[(x * 64.0) as usize] += 1;
                }
                sum_xy += f64::from(a) * f64::from(b) + f64::from(c) * f64::from(d);
                sum_x += f64::from(a + b + c + d);
                n += 2.0;
            }
        }
        let total: u32 = bins.iter().sum();
        let expected = f64::from(total) / 64.0;
        let chi2: f64 = bins.iter().map(|&b| (f64::from(b) - expected).powi(2) / expected).sum();
        // 63 degrees of freedom: the 99.9% point is about 103
        assert!(chi2 < 103.0, "chi2 = {chi2}");
        let mean = sum_x / (2.0 * n);
        let covariance = sum_xy / n - mean * mean;
        assert!(covariance.abs() < 0.002, "covariance {covariance}");
    }
}
