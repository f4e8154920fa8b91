//! Four triangles tested against one ray at once: the watertight test of [`Triangle::intersect`] on
//! four SIMD lanes (glam's `Vec4`, SSE on x86-64), for the leaves of a BVH.
//!
//! [`Triangle4`] holds the vertices in structure-of-arrays form (`a.x` of the four triangles in one
//! vector, ...; 144 bytes). Every lane performs exactly the operations of the scalar test in the same
//! order, so its `t`, `u` and `v` are the scalar test's bit for bit; the edge functions that come out
//! exactly zero are recomputed in `f64` lane by lane, as the scalar test does. Empty lanes hold NaN
//! vertices, which never hit.
//!
//! ```
//! use isotrace_geom::{Ray, ShearedRay, Triangle, Triangle4, Vec3f};
//! let near = Triangle::new(Vec3f::new(-1.0, -1.0, 2.0), Vec3f::new(1.0, -1.0, 2.0), Vec3f::new(0.0, 1.0, 2.0));
//! let far = Triangle::new(Vec3f::new(-1.0, -1.0, 5.0), Vec3f::new(1.0, -1.0, 5.0), Vec3f::new(0.0, 1.0, 5.0));
//! let four = Triangle4::new(&[far, near]);
//! let ray = ShearedRay::new(&Ray::new(Vec3f::ZERO, Vec3f::Z));
//! let (lane, hit) = four.intersect(&ray).unwrap();
//! assert_eq!((lane, hit), (1, near.intersect(&ray).unwrap()));
//! ```

use crate::{ShearedRay, Triangle, TriangleHit};
use glam::{BVec4A, Vec3, Vec4};

/// Up to four triangles in structure-of-arrays form (see the module page).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle4 {
    /// The first vertices' x, y, z, one lane per triangle.
    pub a: [Vec4; 3],
    /// The second vertices'.
    pub b: [Vec4; 3],
    /// The third vertices'.
    pub c: [Vec4; 3],
}

impl Triangle4 {
    /// The first four of `triangles` (fewer leave NaN lanes that never hit).
    pub fn new(triangles: &[Triangle]) -> Self {
        let mut v = [[[f32::NAN; 4]; 3]; 3];
        for (lane, t) in triangles.iter().take(4).enumerate() {
            for (k, p) in [t.a, t.b, t.c].into_iter().enumerate() {
                for axis in 0..3 {
                    v[k][axis][lane] = p[axis];
                }
            }
        }
        let rows = |k: usize| [Vec4::from_array(v[k][0]), Vec4::from_array(v[k][1]), Vec4::from_array(v[k][2])];
        Self { a: rows(0), b: rows(1), c: rows(2) }
    }

    /// Lane `lane`'s triangle (NaN vertices for an empty lane).
    pub fn triangle(&self, lane: usize) -> Triangle {
        let p = |v: &[Vec4; 3]| Vec3::new(v[0][lane], v[1][lane], v[2][lane]);
        Triangle::new(p(&self.a), p(&self.b), p(&self.c))
    }

    /// The nearest hit among the four within the ray's `[tmin, tmax]`, with its lane (the lowest lane
    /// among equally near ones); each lane's hit is [`Triangle::intersect`]'s.
    #[inline]
    pub fn intersect(&self, ray: &ShearedRay) -> Option<(usize, TriangleHit)> {
        if !ray.valid {
            return None;
        }
        let (kx, ky, kz) = (ray.kx, ray.ky, ray.kz);
        let s = ray.shear;
        // (as an array: glam indexes a `Vec3` with a `match`, a branch on the axis)
        let o = ray.origin.to_array();
        let rel = |v: &[Vec4; 3], axis: usize| v[axis] - Vec4::splat(o[axis]);
        let (sx, sy) = (Vec4::splat(s.x), Vec4::splat(s.y));
        let (akz, bkz, ckz) = (rel(&self.a, kz), rel(&self.b, kz), rel(&self.c, kz));
        let ax = rel(&self.a, kx) - sx * akz;
        let ay = rel(&self.a, ky) - sy * akz;
        let bx = rel(&self.b, kx) - sx * bkz;
        let by = rel(&self.b, ky) - sy * bkz;
        let cx = rel(&self.c, kx) - sx * ckz;
        let cy = rel(&self.c, ky) - sy * ckz;
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        let zero = Vec4::ZERO;
        let exact_zero = u.cmpeq(zero) | v.cmpeq(zero) | w.cmpeq(zero);
        if exact_zero.any() {
            // the scalar test's f64 recomputation, in the lanes that need it
            let bits = exact_zero.bitmask();
            let (mut uu, mut vv, mut ww) = (u.to_array(), v.to_array(), w.to_array());
            for lane in (0..4).filter(|l| bits & (1 << l) != 0) {
                let (ax, ay, bx, by, cx, cy) = (
                    ax[lane] as f64,
                    ay[lane] as f64,
                    bx[lane] as f64,
                    by[lane] as f64,
                    cx[lane] as f64,
                    cy[lane] as f64,
                );
                uu[lane] = (cx * by - cy * bx) as f32;
                vv[lane] = (ax * cy - ay * cx) as f32;
                ww[lane] = (bx * ay - by * ax) as f32;
            }
            (u, v, w) = (Vec4::from_array(uu), Vec4::from_array(vv), Vec4::from_array(ww));
        }
        let negative = u.cmplt(zero) | v.cmplt(zero) | w.cmplt(zero);
        let positive = u.cmpgt(zero) | v.cmpgt(zero) | w.cmpgt(zero);
        let det = u + v + w;
        // det == 0 or NaN: `cmpne` is true for NaN, so test "det is a non-zero number" as det == det && det != 0
        let usable = det.cmpeq(det) & det.cmpne(zero);
        let sz = Vec4::splat(s.z);
        let t_scaled = u * (sz * akz) + v * (sz * bkz) + w * (sz * ckz);
        let det_negative = det.cmplt(zero);
        let t_signed = Vec4::select(det_negative, -t_scaled, t_scaled);
        let det_abs = Vec4::select(det_negative, -det, det);
        let in_range =
            t_signed.cmpge(Vec4::splat(ray.tmin) * det_abs) & t_signed.cmple(Vec4::splat(ray.tmax) * det_abs);
        let hit: BVec4A = !(negative & positive) & usable & in_range;
        if hit.bitmask() == 0 {
            return None;
        }
        let reciprocal = Vec4::ONE / det;
        let t = t_scaled * reciprocal;
        // (a t past f32's range is no hit, as in the scalar test)
        let mut bits = (hit & t.abs().cmplt(Vec4::INFINITY)).bitmask();
        if bits == 0 {
            return None;
        }
        let t = t.to_array();
        let (hu, hv) = ((v * reciprocal).to_array(), (w * reciprocal).to_array());
        let mut best = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        while bits != 0 {
            let lane = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            if t[lane] < t[best] {
                best = lane;
            }
        }
        Some((best, TriangleHit { t: t[best], u: hu[best], v: hv[best] }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Ray;
    use crate::test_random::SplitMix;

    #[test]
    fn every_lane_is_the_scalar_test_bit_for_bit() {
        let mut random = SplitMix(41);
        // vertices on a coarse lattice often (shared edges, rays through vertices), random otherwise
        let coordinate = |r: &mut SplitMix| {
            if r.range(0.0, 1.0) < 0.5 { (r.range(-3.0, 3.0)).round() as f32 * 0.5 } else { r.range(-2.0, 2.0) as f32 }
        };
        for case in 0..20_000 {
            let count = 1 + case % 4;
            let mut triangles = Vec::new();
            for _ in 0..count {
                let mut p = || Vec3::new(coordinate(&mut random), coordinate(&mut random), coordinate(&mut random));
                let (a, b) = (p(), p());
                // some degenerate: a repeated vertex
                let c = if case % 13 == 0 { a } else { p() };
                triangles.push(Triangle::new(a, b, c));
            }
            let o = Vec3::new(coordinate(&mut random), coordinate(&mut random), coordinate(&mut random)) * 2.0;
            let target = triangles[0].point_at(0.3, 0.3);
            let d = if case % 3 == 0 {
                target - o
            } else {
                Vec3::new(coordinate(&mut random), coordinate(&mut random), coordinate(&mut random))
            };
            let ray = ShearedRay::new(&Ray::with_range(o, d, 0.0, if case % 5 == 0 { 1.5 } else { f32::INFINITY }));
            let four = Triangle4::new(&triangles);
            let scalar: Vec<Option<TriangleHit>> = triangles.iter().map(|t| t.intersect(&ray)).collect();
            let want = scalar.iter().enumerate().filter_map(|(i, h)| h.map(|h| (i, h))).fold(
                None,
                |best: Option<(usize, TriangleHit)>, (i, h)| {
                    if best.is_none_or(|b| h.t < b.1.t) { Some((i, h)) } else { best }
                },
            );
            assert_eq!(four.intersect(&ray), want, "case {case}");
            for (lane, t) in triangles.iter().enumerate() {
                assert_eq!(four.triangle(lane), *t);
            }
        }
        // an empty block never hits
        let empty = Triangle4::new(&[]);
        assert!(empty.intersect(&ShearedRay::new(&Ray::new(Vec3::ZERO, Vec3::Z))).is_none());
    }

    #[test]
    fn rays_through_edges_whose_f32_edge_functions_cancel_hit_one_of_the_two_triangles() {
        // a triangle the rays miss, to fill the other lanes
        let far = Triangle::new(Vec3::splat(50.0), Vec3::new(51.0, 50.0, 50.0), Vec3::new(50.0, 51.0, 50.0));
        for case in crate::test_meshes::edge_cancelling_pyramids() {
            let ray = ShearedRay::new(&case.ray);
            for lane in 0..4 {
                let mut hits = 0;
                for t in &case.triangles {
                    let mut block = [far; 4];
                    block[lane] = Triangle::new(t[0], t[1], t[2]);
                    if let Some((hit_lane, _)) = Triangle4::new(&block).intersect(&ray) {
                        assert_eq!(hit_lane, lane, "{}", case.name);
                        hits += 1;
                    }
                }
                assert_eq!(hits, 2, "{} in lane {lane}", case.name);
            }
        }
    }
}
