//! The integrator's sampling arithmetic on eight lanes: each function here is its scalar twin in
//! [`crate::sampling`], [`crate::rng`] or [`crate::world`] lane by lane, in the same order of
//! operations, so that every lane rounds as the scalar code does.

use super::simd::{F8, U8, V8};
use crate::rng::{M0, M1, W0, W1};
use crate::world::{FLOAT_SCALE, INT_SCALE, ORIGIN};
use isotrace_geom::cpu::Avx2;
use std::f32::consts::FRAC_PI_4;

/// [`crate::world::offset_origin`] lane-wise.
#[inline(always)]
pub(super) fn offset_origin(avx: Avx2, p: V8, n: V8) -> V8 {
    V8 { x: offset_coordinate(avx, p.x, n.x), y: offset_coordinate(avx, p.y, n.y), z: offset_coordinate(avx, p.z, n.z) }
}

/// One coordinate of [`offset_origin`].
#[inline(always)]
fn offset_coordinate(avx: Avx2, p: F8, n: F8) -> F8 {
    let near = p.abs().lt(F8::splat(avx, ORIGIN));
    // (n is a coordinate of a unit normal, so 256 n is well inside i32, where the conversion
    // truncates as `as i32` does)
    let of = (INT_SCALE * n).to_i32_bits();
    let negative = p.lt(F8::splat(avx, 0.0));
    let bits = U8::select(negative, p.to_bits().wrapping_sub(of), p.to_bits().wrapping_add(of));
    near.select(p + FLOAT_SCALE * n, F8::from_bits(bits))
}

/// [`crate::sampling::power_heuristic`] lane-wise.
#[inline(always)]
pub(super) fn power_heuristic(avx: Avx2, a: F8, b: F8) -> F8 {
    let r = b / a;
    let w = r.is_nan().select(F8::splat(avx, 0.5), 1.0 / (1.0 + r * r));
    (a.is_nan() | a.le(F8::splat(avx, 0.0))).select(F8::splat(avx, 0.0), w)
}

/// [`crate::sampling::sin_cos_quarter`] lane-wise.
#[inline(always)]
fn sin_cos_quarter(x: F8) -> (F8, F8) {
    let x2 = x * x;
    let sin = x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0)))));
    let cos =
        1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40_320.0 + x2 * (-1.0 / 3_628_800.0)))));
    (sin, cos)
}

/// [`crate::sampling::cosine_hemisphere`] lane-wise: the direction about `+z`.
#[inline(always)]
pub(super) fn cosine_hemisphere(avx: Avx2, u: F8, v: F8) -> V8 {
    let (px, py) = (2.0 * u - 1.0, 2.0 * v - 1.0);
    let zero = F8::splat(avx, 0.0);
    let origin = px.eq(zero) & py.eq(zero);
    let wide = px.abs().gt(py.abs());
    let (s, c) = sin_cos_quarter(FRAC_PI_4 * wide.select(py / px, px / py));
    let dx = origin.select(zero, wide.select(px * c, py * s));
    let dy = origin.select(zero, wide.select(px * s, py * c));
    V8 { x: dx, y: dy, z: (1.0 - (dx * dx + dy * dy)).max_const(0.0).sqrt() }
}

/// [`crate::sampling::basis`] lane-wise.
#[inline(always)]
pub(super) fn basis(n: V8) -> (V8, V8) {
    let sign = n.z.sign_one();
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (V8 { x: 1.0 + sign * n.x * n.x * a, y: sign * b, z: -sign * n.x }, V8 { x: b, y: sign + n.y * n.y * a, z: -n.y })
}

/// [`crate::rng::SampleRng::uniform4x2`] of eight lanes: Philox4x32-10 of the counters
/// `(sample, bounce, slot, 0)`, slots 0 and 1, under the keys `(pixel, seed)`, as eight
/// floats (slot 0's four, then slot 1's).
#[inline(always)]
pub(super) fn uniforms(avx: Avx2, sample: U8, bounce: U8, pixel: U8, seed: u32) -> [F8; 8] {
    let zero = U8::splat(avx, 0);
    let mut c = [[sample, bounce, zero, zero], [sample, bounce, U8::splat(avx, 1), zero]];
    let (mut k0, mut k1) = (pixel, U8::splat(avx, seed));
    for round in 0..10 {
        if round > 0 {
            k0 = k0.wrapping_add(U8::splat(avx, W0));
            k1 = k1.wrapping_add(U8::splat(avx, W1));
        }
        for b in &mut c {
            let (hi0, lo0) = b[0].mul_hi_lo(M0);
            let (hi1, lo1) = b[2].mul_hi_lo(M1);
            *b = [hi1.xor(b[1]).xor(k0), lo1, hi0.xor(b[3]).xor(k1), lo0];
        }
    }
    let ([a0, a1, a2, a3], [b0, b1, b2, b3]) = (c[0], c[1]);
    [
        a0.unit_float(),
        a1.unit_float(),
        a2.unit_float(),
        a3.unit_float(),
        b0.unit_float(),
        b1.unit_float(),
        b2.unit_float(),
        b3.unit_float(),
    ]
}
