//! Triangles and the watertight ray-triangle test.
//!
//! The test follows Woop, Benthin and Wald, "Watertight Ray/Triangle Intersection" (JCGT 2(1), 2013).
//! Per ray, [`ShearedRay`] picks `kz`, the axis of the largest `|direction|` component, and the two others
//! `kx = kz + 1`, `ky = kx + 1` (mod 3), swapped when `direction[kz] < 0` so that the winding stays the
//! same; it stores the shear `Sx = d[kx]/d[kz]`, `Sy = d[ky]/d[kz]`, `Sz = 1/d[kz]` that maps the ray onto
//! the `+z` axis from the origin. Per triangle, the vertices are translated by the ray origin and sheared
//! into that space, and the 2D edge functions `U, V, W` say on which side of each edge the ray passes.
//! When an edge function is exactly zero it is recomputed in `f64`, where the products of `f32` values are
//! exact, so its sign is the true sign of the `f32` inputs.
//!
//! Invariants (why it is watertight):
//! - A vertex shared by two triangles is transformed by the same operations, so it lands on the same
//!   sheared point in both; the edge function of a shared edge is then the same number with opposite sign
//!   in the two triangles (it is an antisymmetric product of the same values), so a ray can never be
//!   "outside" both.
//! - Hits on an edge or vertex (an edge function of zero) count, for both facings; a ray through a shared
//!   edge may therefore report both triangles, at the same `t`.
//! - A degenerate (zero-area) triangle, an invalid ray ([`Ray::is_valid`]) or a ray in the triangle's
//!   plane never hits, and nothing panics. A direction so small that `1 / d[kz]` overflows `f32` gives
//!   `t` overflowing to `+inf` (a hit only when `tmax` is infinite).
//!
//! Barycentrics: a hit's point is `(1 - u - v) * a + u * b + v * c`.
//!
//! ```
//! use isotrace_geom::{Ray, ShearedRay, Triangle, Vec3f};
//! let triangle = Triangle::new(Vec3f::new(-1.0, -1.0, 2.0), Vec3f::new(1.0, -1.0, 2.0), Vec3f::new(0.0, 1.0, 2.0));
//! let ray = ShearedRay::new(&Ray::new(Vec3f::ZERO, Vec3f::Z));
//! let hit = triangle.intersect(&ray).unwrap();
//! assert_eq!(hit.t, 2.0);
//! assert!((hit.u - 0.25).abs() < 1e-6 && (hit.v - 0.5).abs() < 1e-6);
//! // The same ray from behind the triangle's other face also hits (no back-face culling).
//! let back = ShearedRay::new(&Ray::new(Vec3f::new(0.0, 0.0, 4.0), -Vec3f::Z));
//! assert_eq!(triangle.intersect(&back).unwrap().t, 2.0);
//! ```

use crate::{Aabb, Point3, Ray};
use glam::Vec3;

/// A triangle of `f32` vertices (mesh storage precision).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    /// The first vertex (barycentric weight `1 - u - v`).
    pub a: Vec3,
    /// The second vertex (weight `u`).
    pub b: Vec3,
    /// The third vertex (weight `v`).
    pub c: Vec3,
}

/// Where a ray meets a triangle: the ray parameter and the barycentrics of `b` and `c`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    /// The ray parameter of the hit.
    pub t: f32,
    /// The barycentric weight of vertex `b`.
    pub u: f32,
    /// The barycentric weight of vertex `c`.
    pub v: f32,
}

/// A ray with the per-ray part of the watertight test precomputed: axis permutation and shear.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShearedRay {
    /// The ray's origin (vertices are translated by it before shearing).
    pub origin: Vec3,
    /// The axis of the largest `|direction|` component (the ray runs along it after shearing).
    pub kz: usize,
    /// The first of the two other axes (after the winding swap).
    pub kx: usize,
    /// The second of the two other axes (after the winding swap).
    pub ky: usize,
    /// The shear `(d[kx]/d[kz], d[ky]/d[kz], 1/d[kz])`.
    pub shear: Vec3,
    /// The smallest parameter that counts.
    pub tmin: f32,
    /// The largest parameter that counts.
    pub tmax: f32,
    /// False for an invalid ray, which hits nothing.
    pub valid: bool,
}

impl ShearedRay {
    /// Computes the permutation and shear of `ray`. Without a branch on the direction (the axis and
    /// the winding swap are selects, the three quotients one vector division), since incoherent rays
    /// would mispredict them; the quotients are the same IEEE divisions as one by one.
    #[inline(always)]
    pub fn new(ray: &Ray) -> Self {
        let a = ray.direction.abs();
        // (as an array: glam indexes a `Vec3` with a `match`, a branch on the axis)
        let d = ray.direction.to_array();
        // the largest |d| component, the lowest axis among equal ones
        let x_wins = a.x >= a.y && a.x >= a.z;
        let kz = usize::from(!x_wins) * (1 + usize::from(a.y < a.z));
        const NEXT: [usize; 3] = [1, 2, 0];
        const AFTER: [usize; 3] = [2, 0, 1];
        let (next, after) = (NEXT[kz], AFTER[kz]);
        // Swapping kx and ky when the ray runs towards -kz keeps the triangles' winding.
        let dz = d[kz];
        let swap = dz < 0.0;
        let kx = if swap { after } else { next };
        let ky = if swap { next } else { after };
        let valid = ray.is_valid();
        let quotients = glam::Vec4::new(d[kx], d[ky], 1.0, 0.0) / glam::Vec4::splat(dz);
        let shear = if valid { quotients.truncate() } else { Vec3::ZERO };
        Self { origin: ray.origin, kz, kx, ky, shear, tmin: ray.tmin, tmax: ray.tmax, valid }
    }
}

impl Triangle {
    /// The triangle with these vertices.
    pub const fn new(a: Vec3, b: Vec3, c: Vec3) -> Self {
        Self { a, b, c }
    }

    /// The (unnormalized) normal `(b - a) × (c - a)`, whose length is twice the area.
    pub fn normal(&self) -> Vec3 {
        (self.b - self.a).cross(self.c - self.a)
    }

    /// The area, computed in `f64`.
    pub fn area(&self) -> f64 {
        let (a, b, c) = (self.a.as_dvec3(), self.b.as_dvec3(), self.c.as_dvec3());
        0.5 * (b - a).cross(c - a).length()
    }

    /// The bounding box of the vertices (exact: `f32` values are `f64` values).
    pub fn bounds(&self) -> Aabb {
        Aabb::from_points([self.a.as_dvec3(), self.b.as_dvec3(), self.c.as_dvec3()])
    }

    /// The boxes of the parts of the triangle inside `part` on either side of the plane
    /// `x[axis] = position`: `(below, above)`, each the box of the triangle's vertices on that side
    /// and the points where its edges cross the plane, cut down to `part` (an empty box, see
    /// [`Aabb::EMPTY`], where nothing of the triangle in `part` is on that side). The split of a
    /// reference in a spatial-split BVH build (Stich, Friedrich and Dietrich 2009).
    ///
    /// Conservative: every point of the triangle inside `part` lies in one of the boxes (the crossing
    /// points are computed in `f64` and their box widened by a few units in the last place of the
    /// coordinates, which covers the rounding of the interpolation).
    ///
    /// ```
    /// use isotrace_geom::{Aabb, Point3, Triangle};
    /// use glam::Vec3;
    /// let t = Triangle::new(Vec3::ZERO, Vec3::new(4.0, 0.0, 0.0), Vec3::new(0.0, 4.0, 0.0));
    /// let (below, above) = t.split_bounds(0, 1.0, &t.bounds());
    /// assert_eq!((below.max.x, below.max.y), (1.0, 4.0));
    /// assert!(above.min.x == 1.0 && above.max.y >= 3.0 && above.max.y < 3.0 + 1e-9);
    /// // a plane beyond the triangle leaves nothing above it
    /// assert!(t.split_bounds(0, 5.0, &t.bounds()).1.is_empty());
    /// ```
    pub fn split_bounds(&self, axis: usize, position: f64, part: &Aabb) -> (Aabb, Aabb) {
        let v = [self.a.as_dvec3(), self.b.as_dvec3(), self.c.as_dvec3()];
        let (mut below, mut above) = (Aabb::EMPTY, Aabb::EMPTY);
        for i in 0..3 {
            let (p, q) = (v[i], v[(i + 1) % 3]);
            let (pa, qa) = (p.to_array()[axis], q.to_array()[axis]);
            if pa <= position {
                below = below.including(p);
            }
            if pa >= position {
                above = above.including(p);
            }
            if (pa < position && qa > position) || (pa > position && qa < position) {
                let t = (position - pa) / (qa - pa);
                let mut x = (p + (q - p) * t).to_array();
                // |error| of p + (q - p) t is below 3 ulp of max(|p|, |q|) per coordinate
                let mut margin = (p.abs().max(q.abs()) * (4.0 * f64::EPSILON)).to_array();
                x[axis] = position;
                margin[axis] = 0.0;
                let (x, margin) = (Point3::from_array(x), Point3::from_array(margin));
                let crossing = Aabb::new(x - margin, x + margin);
                below = below.union(&crossing);
                above = above.union(&crossing);
            }
        }
        let cut = |b: Aabb| {
            let b = b.intersection(part);
            if b.is_empty() { Aabb::EMPTY } else { b }
        };
        (cut(below), cut(above))
    }

    /// The point with barycentrics `(1 - u - v, u, v)`.
    pub fn point_at(&self, u: f32, v: f32) -> Vec3 {
        self.a * (1.0 - u - v) + self.b * u + self.c * v
    }

    /// The point of the triangle nearest to `p`, in `f64`, with its barycentrics `(u, v)` (weights of
    /// `b` and `c`): the Voronoi-region method of Ericson, "Real-Time Collision Detection" (2005),
    /// 5.1.5. A degenerate triangle gives the nearest point of its longest edge (or its vertex).
    pub fn closest_point(&self, p: Point3) -> (Point3, f64, f64) {
        let (a, b, c) = (self.a.as_dvec3(), self.b.as_dvec3(), self.c.as_dvec3());
        let (ab, ac, ap) = (b - a, c - a, p - a);
        if ab.cross(ac).length_squared() <= 1e-30 * (ab.length_squared() * ac.length_squared()).max(f64::MIN_POSITIVE) {
            // degenerate: the nearest of the three edges' nearest points
            let on_segment = |s: Point3, e: Point3| {
                let d = e - s;
                let len = d.length_squared();
                let t = if len > 0.0 { ((p - s).dot(d) / len).clamp(0.0, 1.0) } else { 0.0 };
                (s + d * t, t)
            };
            let (p_ab, t_ab) = on_segment(a, b);
            let (p_ac, t_ac) = on_segment(a, c);
            let (p_bc, t_bc) = on_segment(b, c);
            return [(p_ab, t_ab, 0.0), (p_ac, 0.0, t_ac), (p_bc, 1.0 - t_bc, t_bc)]
                .into_iter()
                .min_by(|x, y| (x.0 - p).length_squared().total_cmp(&(y.0 - p).length_squared()))
                .unwrap_or((a, 0.0, 0.0));
        }
        let (d1, d2) = (ab.dot(ap), ac.dot(ap));
        if d1 <= 0.0 && d2 <= 0.0 {
            return (a, 0.0, 0.0);
        }
        let bp = p - b;
        let (d3, d4) = (ab.dot(bp), ac.dot(bp));
        if d3 >= 0.0 && d4 <= d3 {
            return (b, 1.0, 0.0);
        }
        let vc = d1 * d4 - d3 * d2;
        if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            let u = d1 / (d1 - d3);
            return (a + ab * u, u, 0.0);
        }
        let cp = p - c;
        let (d5, d6) = (ab.dot(cp), ac.dot(cp));
        if d6 >= 0.0 && d5 <= d6 {
            return (c, 0.0, 1.0);
        }
        let vb = d5 * d2 - d1 * d6;
        if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            let v = d2 / (d2 - d6);
            return (a + ac * v, 0.0, v);
        }
        let va = d3 * d6 - d5 * d4;
        if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
            let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            return (b + (c - b) * w, 1.0 - w, w);
        }
        let denominator = 1.0 / (va + vb + vc);
        let (u, v) = (vb * denominator, vc * denominator);
        (a + ab * u + ac * v, u, v)
    }

    /// The watertight intersection of `ray` with this triangle, either facing; `None` on a miss.
    pub fn intersect(&self, ray: &ShearedRay) -> Option<TriangleHit> {
        if !ray.valid {
            return None;
        }
        let (kx, ky, kz) = (ray.kx, ray.ky, ray.kz);
        let s = ray.shear;
        // Vertices relative to the origin, then sheared so the ray is the +z axis from 0.
        // (as arrays: glam indexes a `Vec3` with a `match`, a branch per component on a random axis)
        let a = (self.a - ray.origin).to_array();
        let b = (self.b - ray.origin).to_array();
        let c = (self.c - ray.origin).to_array();
        let ax = a[kx] - s.x * a[kz];
        let ay = a[ky] - s.y * a[kz];
        let bx = b[kx] - s.x * b[kz];
        let by = b[ky] - s.y * b[kz];
        let cx = c[kx] - s.x * c[kz];
        let cy = c[ky] - s.y * c[kz];
        // Edge functions: u for edge bc (weight of a), v for ca (weight of b), w for ab (weight of c).
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == 0.0 || v == 0.0 || w == 0.0 {
            // The products of two f32 are exact in f64, so the sign of each difference is exact.
            let (ax, ay, bx, by, cx, cy) = (ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64);
            u = (cx * by - cy * bx) as f32;
            v = (ax * cy - ay * cx) as f32;
            w = (bx * ay - by * ax) as f32;
        }
        // No back-face culling: a miss when the signs are mixed (zeros count as either sign).
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 || det.is_nan() {
            return None;
        }
        let az = s.z * a[kz];
        let bz = s.z * b[kz];
        let cz = s.z * c[kz];
        let t_scaled = u * az + v * bz + w * cz;
        // Compare t_scaled / det with the range without dividing, with det's sign folded in.
        let (t_signed, det_abs) = if det < 0.0 { (-t_scaled, -det) } else { (t_scaled, det) };
        // Written so that a NaN anywhere is a miss.
        if !(t_signed >= ray.tmin * det_abs && t_signed <= ray.tmax * det_abs) {
            return None;
        }
        let reciprocal = 1.0 / det;
        let t = t_scaled * reciprocal;
        // a crossing whose t is past f32's range (a direction so short that t overflows, its shear
        // infinite) is no hit: its t cannot be given, and every structure must agree on it
        if !t.is_finite() {
            return None;
        }
        Some(TriangleHit { t, u: v * reciprocal, v: w * reciprocal })
    }
}

/// The intersection of `ray` with the triangle `(a, b, c)` computed in `f64` by the Möller–Trumbore
/// method: a reference for tests, not watertight. Returns `(t, u, v)` with the same conventions as
/// [`TriangleHit`].
pub fn ray_triangle_reference(ray: &Ray, triangle: &Triangle) -> Option<(f64, f64, f64)> {
    if !ray.is_valid() {
        return None;
    }
    let o = ray.origin.as_dvec3();
    let d = ray.direction.as_dvec3();
    let (a, b, c) = (triangle.a.as_dvec3(), triangle.b.as_dvec3(), triangle.c.as_dvec3());
    let e1 = b - a;
    let e2 = c - a;
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - a;
    let u = s.dot(p) * inv;
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    let t = e2.dot(q) * inv;
    let inside = u >= 0.0 && v >= 0.0 && u + v <= 1.0;
    let in_range = t >= f64::from(ray.tmin) && t <= f64::from(ray.tmax);
    (inside && in_range).then_some((t, u, v))
}

#[cfg(test)]
mod tests;
