//! A small deterministic random source for tests (splitmix64), since `rand` is not a dependency:
//! every test scene is the same on every run and machine. Other crates' tests use it through the
//! `test-support` feature.

use glam::{DVec3, Vec3};

/// Splitmix64 (Steele, Lea and Flood 2014): a fast, well-mixed 64-bit generator.
pub struct SplitMix(pub u64);

impl SplitMix {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        crate::random::splitmix64(&mut self.0)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[0, 1)` as `f32`, 24 bits.
    pub fn unit_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u32 << 24) as f32
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in the cube `[lo, hi)³`.
    pub fn point(&mut self, lo: f64, hi: f64) -> DVec3 {
        DVec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }

    /// Uniform in the cube `[lo, hi)³`, in `f32`.
    pub fn point_f32(&mut self, lo: f64, hi: f64) -> Vec3 {
        self.point(lo, hi).as_vec3()
    }

    /// Uniform in `0..n` (`n > 0`; modulo bias is negligible for the small `n` tests use).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// Uniform in the cube `[lo, hi)³`, computed in `f32` from [`SplitMix::unit_f32`] (where
    /// [`SplitMix::point_f32`] computes in `f64` and rounds).
    pub fn vec_f32(&mut self, lo: f32, hi: f32) -> Vec3 {
        let mut axis = || lo + (hi - lo) * self.unit_f32();
        Vec3::new(axis(), axis(), axis())
    }

    /// A uniformly distributed unit vector in `f32`: points of [`SplitMix::vec_f32`]`(-1, 1)` in the
    /// unit ball (and not too near its centre), normalized.
    pub fn direction_f32(&mut self) -> Vec3 {
        loop {
            let v = self.vec_f32(-1.0, 1.0);
            if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }

    /// A uniformly distributed unit vector.
    pub fn direction(&mut self) -> DVec3 {
        loop {
            let p = self.point(-1.0, 1.0);
            let l = p.length_squared();
            if l > 1e-6 && l <= 1.0 {
                return p / l.sqrt();
            }
        }
    }
}
