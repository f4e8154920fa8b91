//! Sampling routines: jittered pixel strata under a keyed permutation, cosine-weighted directions
//! (Malley's method on Shirley and Chiu's 1997 concentric map of the square to the disk), uniform
//! points on spheres, the orthonormal basis of a normal (Duff et al. 2017, "Building an
//! orthonormal basis, revisited") and the power heuristic of multiple importance sampling (Veach and
//! Guibas 1995).

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_PI_4, PI};

/// Two unit vectors completing the unit vector `n` to a right-handed orthonormal basis, without a
/// branch on the direction except the sign of `n.z` (Duff et al. 2017).
#[inline]
pub(crate) fn basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// The concentric map of `u` in `[0, 1)²` onto the unit disk (Shirley and Chiu 1997): strata of the
/// square stay compact on the disk.
#[inline]
pub(crate) fn concentric_disk(u: Vec2) -> Vec2 {
    let p = 2.0 * u - Vec2::ONE;
    if p == Vec2::ZERO {
        return Vec2::ZERO;
    }
    // θ = π/4 · y/x, or π/2 − π/4 · x/y (whose cosine and sine are the sine and cosine of π/4 ·
    // x/y): one angle within ±π/4 either way
    if p.x.abs() > p.y.abs() {
        let (sin, cos) = sin_cos_quarter(FRAC_PI_4 * (p.y / p.x));
        p.x * Vec2::new(cos, sin)
    } else {
        let (sin, cos) = sin_cos_quarter(FRAC_PI_4 * (p.x / p.y));
        p.y * Vec2::new(sin, cos)
    }
}

/// The sine and cosine of `x` in `[−π/4, π/4]` by their Taylor series to `x⁹` and `x¹⁰` (the
/// remainders, below `2·10⁻⁹` there, are far under single precision's rounding), inline: no call
/// to the math library, whose calling convention spills every vector register in the caller.
#[inline(always)]
pub(crate) fn sin_cos_quarter(x: f32) -> (f32, f32) {
    let x2 = x * x;
    let sin = x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0)))));
    let cos =
        1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40_320.0 + x2 * (-1.0 / 3_628_800.0)))));
    (sin, cos)
}

/// A cosine-weighted direction about `+z` (density `cos θ / π`), from `u` in `[0, 1)²`.
#[inline]
pub(crate) fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = concentric_disk(u);
    Vec3::new(d.x, d.y, (1.0 - d.length_squared()).max(0.0).sqrt())
}

/// A uniformly distributed unit vector, from `u` in `[0, 1)²`.
#[inline]
pub(crate) fn uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// The power heuristic (exponent 2) weight of a sample drawn with density `a` where another
/// technique would have drawn it with density `b`.
#[inline]
pub(crate) fn power_heuristic(a: f32, b: f32) -> f32 {
    // as 1 / (1 + (b/a)²), which neither overflows nor divides zero by zero
    if a.is_nan() || a <= 0.0 {
        return 0.0;
    }
    let r = b / a;
    if r.is_nan() { 0.5 } else { 1.0 / (1.0 + r * r) }
}

/// A keyed permutation of `0..n` (`n >= 1`) evaluated at `i < n` (the tests' one-call form of
/// [`Permutation`]).
#[cfg(test)]
fn permute(i: u32, n: u32, key: u32) -> u32 {
    Permutation::new(n).apply(i, key)
}

/// A keyed permutation of `0..n` (`n >= 1`): a bijection on the smallest power of two above `n`
/// made of steps that are each bijective there (xor with the key, multiplication by odd numbers,
/// xor with a right shift of itself), walked until it lands below `n`; its size-dependent
/// constants computed once for many draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Permutation {
    n: u32,
    mask: u32,
    half: u32,
}

impl Permutation {
    fn new(n: u32) -> Self {
        let bits = 32 - n.saturating_sub(1).leading_zeros();
        let mask = if bits == 32 { u32::MAX } else { (1 << bits) - 1 };
        Self { n, mask, half: bits.div_ceil(2) }
    }

    #[inline(always)]
    fn apply(&self, i: u32, key: u32) -> u32 {
        debug_assert!(i < self.n);
        if self.n <= 1 {
            return 0;
        }
        let (mask, half) = (self.mask, self.half);
        let mut x = i;
        loop {
            x ^= key & mask;
            x = x.wrapping_mul(0x9E37_79B1) & mask;
            x ^= x >> half;
            x = x.wrapping_mul((0x85EB_CA77 ^ key) | 1) & mask;
            x ^= x >> 1;
            x = x.wrapping_mul(0xC2B2_AE3D) & mask;
            x ^= x >> half;
            if x < self.n {
                return x;
            }
        }
    }
}

/// The constants of the pixel strata of `spp` samples a pixel, for another implementation of the
/// same sampling (the GPU's): `[columns, rows, cells, mask, half]`: a grid of `columns × rows`
/// strata, the first `cells` of them used, and the keyed permutation's bit mask and half its bits.
pub fn strata_layout(spp: u32) -> [u32; 5] {
    let s = Strata::new(spp);
    [s.columns, s.size.y as u32, s.permutation.n, s.permutation.mask, s.permutation.half]
}

/// The position in the pixel of sample `sample` of `spp` (the tests' one-call form of [`Strata`]).
#[cfg(test)]
fn pixel_stratum(sample: u32, spp: u32, key: u32, jitter: Vec2) -> Vec2 {
    Strata::new(spp).position(sample, key, jitter)
}

/// The pixel strata of one sample count: the position in the pixel of sample `sample` of `spp`
/// (in `[0, 1)²` from a jitter) is in one cell of a grid of `⌈√spp⌉` columns and enough rows, the
/// cells chosen by a permutation keyed by the pixel, so that every sample is uniform over the
/// pixel (an unbiased box filter) and a square `spp` fills every cell once (jittered sampling).
/// Its constants are computed once for many samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Strata {
    columns: u32,
    size: Vec2,
    permutation: Permutation,
}

impl Strata {
    /// The strata of `spp` samples a pixel.
    pub(crate) fn new(spp: u32) -> Self {
        let root = spp.isqrt();
        let mut columns = (root + u32::from(root * root < spp)).max(1);
        let mut rows = spp.div_ceil(columns).max(1);
        if columns.checked_mul(rows).is_none() {
            // past 65535² samples ⌈√spp⌉² is 2³², one more than a u32 counts; 65535 columns of
            // 65537 rows are exactly u32::MAX cells, enough for every count a u32 holds
            columns = root;
            rows = spp.div_ceil(columns);
        }
        Self { columns, size: Vec2::new(columns as f32, rows as f32), permutation: Permutation::new(columns * rows) }
    }

    /// The position of sample `sample` in the pixel keyed by `key`, jittered in its stratum by
    /// `jitter` in `[0, 1)²`.
    #[inline(always)]
    pub(crate) fn position(&self, sample: u32, key: u32, jitter: Vec2) -> Vec2 {
        let strata = self.permutation.n;
        let s = self.permutation.apply(if sample < strata { sample } else { sample % strata }, key);
        let cell = Vec2::new((s % self.columns) as f32, (s / self.columns) as f32);
        ((cell + jitter) / self.size).min(Vec2::splat(1.0 - f32::EPSILON / 2.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quarter_sine_and_cosine_are_single_precision() {
        let mut worst = 0.0f64;
        for k in 0..=100_000 {
            let x = (k as f32 / 100_000.0 * 2.0 - 1.0) * FRAC_PI_4;
            let (s, c) = sin_cos_quarter(x);
            let xd = f64::from(x);
            worst = worst.max((f64::from(s) - xd.sin()).abs()).max((f64::from(c) - xd.cos()).abs());
        }
        assert!(worst < 2.5e-7, "{worst}");
        // the disk's points keep their radius
        for &u in &[Vec2::new(0.9, 0.3), Vec2::new(0.2, 0.95), Vec2::new(0.51, 0.5), Vec2::new(0.0, 0.0)] {
            let p = 2.0 * u - Vec2::ONE;
            let r = p.x.abs().max(p.y.abs());
            assert!((concentric_disk(u).length() - r).abs() < 1e-6, "{u}");
        }
    }

    #[test]
    fn the_basis_is_orthonormal_and_right_handed() {
        for &n in &[
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            -Vec3::Z,
            Vec3::new(1.0, -2.0, 0.5).normalize(),
            Vec3::new(0.0, 0.0, -1.0 + 1e-7).normalize(),
        ] {
            let (t, b) = basis(n);
            assert!((t.length() - 1.0).abs() < 1e-5 && (b.length() - 1.0).abs() < 1e-5);
            assert!(t.dot(n).abs() < 1e-5 && b.dot(n).abs() < 1e-5 && t.dot(b).abs() < 1e-5);
            assert!((t.cross(b) - n).length() < 1e-5, "{n}");
        }
    }

    #[test]
    fn cosine_directions_have_the_cosine_moments() {
        // E[cos θ] = 2/3 and E[cos² θ] = 1/2 under the density cos θ / π
        let n = 256;
        let (mut m1, mut m2) = (0.0f64, 0.0f64);
        for i in 0..n {
            for j in 0..n {
                let d = cosine_hemisphere(Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32));
                assert!((d.length() - 1.0).abs() < 1e-5 && d.z >= 0.0);
                m1 += f64::from(d.z);
                m2 += f64::from(d.z * d.z);
            }
        }
        let count = f64::from(n * n);
        assert!((m1 / count - 2.0 / 3.0).abs() < 1e-3 && (m2 / count - 0.5).abs() < 1e-3);
    }

    #[test]
    fn permutations_are_bijections() {
        for n in [1u32, 2, 3, 7, 8, 9, 63, 64, 65, 100, 1000] {
            for key in [0u32, 1, 0xdead_beef, 12345] {
                let mut seen = vec![false; n as usize];
                for i in 0..n {
                    let p = permute(i, n, key);
                    assert!(!seen[p as usize], "n {n} key {key}");
                    seen[p as usize] = true;
                }
            }
        }
        // keys differ in their permutations
        let a: Vec<u32> = (0..64).map(|i| permute(i, 64, 1)).collect();
        let b: Vec<u32> = (0..64).map(|i| permute(i, 64, 2)).collect();
        assert_ne!(a, b);
    }

    #[test]
    fn a_square_sample_count_fills_every_stratum_once() {
        for spp in [1u32, 4, 16, 64] {
            let n = spp.isqrt();
            let mut seen = vec![0u32; spp as usize];
            for s in 0..spp {
                let p = pixel_stratum(s, spp, 99, Vec2::splat(0.5));
                assert!(p.x < 1.0 && p.y < 1.0 && p.x >= 0.0 && p.y >= 0.0);
                seen[(p.y * n as f32) as usize * n as usize + (p.x * n as f32) as usize] += 1;
            }
            assert!(seen.iter().all(|&c| c == 1), "spp {spp}: {seen:?}");
        }
        // other counts: distinct strata, all inside the pixel
        let points: Vec<Vec2> = (0..10).map(|s| pixel_stratum(s, 10, 3, Vec2::splat(0.5))).collect();
        for (i, p) in points.iter().enumerate() {
            assert!(points[..i].iter().all(|q| q != p));
        }
    }

    #[test]
    fn the_largest_sample_counts_have_strata_inside_the_pixel() {
        // ⌈√spp⌉² overflowed u32 past 65535² samples: no strata, and a remainder by zero
        for spp in [65535u32 * 65535, 65536 * 65535, 65536 * 65535 + 1, u32::MAX - 1, u32::MAX] {
            let strata = Strata::new(spp);
            assert!(u64::from(strata.permutation.n) >= u64::from(spp), "spp {spp}: {} strata", strata.permutation.n);
            for s in [0, 1, spp / 2, spp - 1] {
                let p = strata.position(s, 7, Vec2::new(0.999, 0.999));
                assert!(p.x >= 0.0 && p.x < 1.0 && p.y >= 0.0 && p.y < 1.0, "spp {spp}, sample {s}: {p}");
            }
        }
    }

    #[test]
    fn the_power_heuristic_weights_sum_to_one() {
        for (a, b) in [(1.0f32, 1.0f32), (2.0, 0.5), (0.0, 3.0), (1e20, 1e-20)] {
            assert!((power_heuristic(a, b) + power_heuristic(b, a) - 1.0).abs() < 1e-6, "{a} {b}");
        }
        assert_eq!(power_heuristic(1.0, 0.0), 1.0);
        assert_eq!(power_heuristic(0.0, 0.0), 0.0);
        // a delta density wins outright
        assert_eq!(power_heuristic(f32::INFINITY, 1.0), 1.0);
        assert_eq!(power_heuristic(1.0, f32::INFINITY), 0.0);
    }
}
