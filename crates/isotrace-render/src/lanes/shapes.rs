//! The two shapes the lanes trace, eight rays at a time: parallelograms (rectangles) and cubes, each
//! the lane-wise form of the small-scene intersector's test of one group lane
//! ([`crate::world`]'s `QuadGroup` and `BoxGroup`), with the same arithmetic in the same order.

use super::simd::{F8, V8};
use crate::world::{BoxGroup, QuadGroup};
use isotrace_geom::cpu::Avx2;

/// The hit of parallelogram `j` for eight rays, as [`QuadGroup`]'s lane `j` answers one ray.
#[inline(always)]
pub(super) fn quad_hit(avx: Avx2, g: &QuadGroup, j: usize, o: V8, d: V8, tmin: F8, tmax: F8) -> F8 {
    let (center, normal) = (V8::splat_lane(avx, &g.center, j), V8::splat_lane(avx, &g.normal, j));
    let (f1, f2) = (V8::splat_lane(avx, &g.f1, j), V8::splat_lane(avx, &g.f2, j));
    let p = center - o;
    let denom = d.dot(normal);
    let t = p.dot(normal) / denom;
    // the hit relative to the center: o + t d − c
    let q = d.scale(t) - p;
    let (a, b) = (q.dot(f1), q.dot(f2));
    let one = F8::splat(avx, 1.0);
    let inside = t.gt(tmin) & t.le(tmax) & a.abs().le(one) & b.abs().le(one);
    inside.select(t, F8::splat(avx, f32::INFINITY))
}

/// The hit of cube `j` for eight rays, as [`BoxGroup`]'s lane `j` answers one ray (its
/// `hits_and_faces`), with the face's outward normal.
#[inline(always)]
pub(super) fn box_hit(avx: Avx2, g: &BoxGroup, j: usize, o: V8, d: V8, tmin: F8, tmax: F8) -> (F8, V8) {
    let (mut near, mut far, mut local) = ([F8::splat(avx, 0.0); 3], [F8::splat(avx, 0.0); 3], [F8::splat(avx, 0.0); 3]);
    for i in 0..3 {
        let m = &g.linear[i];
        let lo = F8::splat(avx, m[0][j]) * o.x
            + F8::splat(avx, m[1][j]) * o.y
            + F8::splat(avx, m[2][j]) * o.z
            + g.translation[i][j];
        let ld = F8::splat(avx, m[0][j]) * d.x + F8::splat(avx, m[1][j]) * d.y + F8::splat(avx, m[2][j]) * d.z;
        let inv = 1.0 / ld;
        let (a, b) = ((-1.0 - lo) * inv, (1.0 - lo) * inv);
        // (NaN: the ray runs in the slab's plane)
        let dirty = a.is_nan() | b.is_nan();
        let a_first = a.lt(b);
        near[i] = dirty.select(F8::splat(avx, f32::NEG_INFINITY), a_first.select(a, b));
        far[i] = dirty.select(F8::splat(avx, f32::INFINITY), a_first.select(b, a));
        local[i] = ld;
    }
    let (tn, tf) = (near[0].if_greater(near[1]).if_greater(near[2]), far[0].if_less(far[1]).if_less(far[2]));
    let entering = tn.gt(tmin);
    let t = entering.select(tn, tf);
    let hit = (tn.le(tf) & t.gt(tmin) & t.le(tmax)).select(t, F8::splat(avx, f32::INFINITY));
    let planes = [entering.select(near[0], far[0]), entering.select(near[1], far[1])];
    let (on_x, on_y) = (planes[0].eq(t), planes[1].eq(t));
    let along = on_x.select(local[0], on_y.select(local[1], local[2]));
    // the face: against the direction where the ray enters, along it where it leaves
    let zero = F8::splat(avx, 0.0);
    let plus = (entering & along.lt(zero)) | entering.not_then(along.gt(zero));
    let axes = g.normals[j];
    let n =
        V8::select(on_x, V8::splat(avx, axes[0]), V8::select(on_y, V8::splat(avx, axes[1]), V8::splat(avx, axes[2])));
    (hit, V8::select(plus, n, -n))
}
