//! Bounding spheres: exact minimal fits (Welzl), fast fits (Ritter), union and ray test.
//!
//! [`BoundingSphere::fit`] computes the minimal enclosing sphere by Welzl's randomized incremental
//! algorithm ("Smallest enclosing disks (balls and ellipsoids)", 1991) in its iterative move-to-front
//! form: points are shuffled (by a fixed seed, so fits are deterministic), and a point outside the
//! current sphere restarts the fit over the earlier points with that point fixed on the boundary, up to
//! four boundary points; expected time is linear. [`BoundingSphere::fit_fast`] is Ritter's "An
//! Efficient Bounding Sphere" (Graphics Gems, 1990): two passes, a sphere at most about 5% to 20% larger.
//!
//! Invariants:
//! - `radius >= 0` and finite for a fit to finite points.
//! - A fit holds every input point exactly: after either algorithm the radius is raised to the largest
//!   computed distance from the center, so rounding can only make the sphere larger, never miss a point.
//! - Degenerate boundary sets (collinear triples, coplanar quadruples) fall back to the smallest sphere
//!   holding that set, found by brute force over its pairs and triples.
//!
//! ```
//! use isotrace_geom::{BoundingSphere, Point3};
//! let points = [Point3::new(-1.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0), Point3::new(0.0, 0.5, 0.0)];
//! let exact = BoundingSphere::fit(&points).unwrap();
//! assert!((exact.radius - 1.0).abs() < 1e-12 && exact.center.length() < 1e-12);
//! let fast = BoundingSphere::fit_fast(&points).unwrap();
//! assert!(fast.radius >= exact.radius);
//! ```

use crate::{Point3, Ray, Triangle};
use glam::DVec3;

/// A sphere given by its center and radius (closed ball).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundingSphere {
    /// The center.
    pub center: Point3,
    /// The radius, `>= 0`.
    pub radius: f64,
}

impl BoundingSphere {
    /// The ball of this center and radius.
    pub const fn new(center: Point3, radius: f64) -> Self {
        Self { center, radius }
    }

    /// True when `p` lies in the closed ball.
    pub fn contains(&self, p: Point3) -> bool {
        (p - self.center).length_squared() <= self.radius * self.radius
    }

    /// True when `other` lies inside this ball.
    pub fn contains_sphere(&self, other: &BoundingSphere) -> bool {
        (other.center - self.center).length() + other.radius <= self.radius
    }

    /// The minimal enclosing sphere of `points` (Welzl); `None` for no points.
    pub fn fit(points: &[Point3]) -> Option<Self> {
        if points.is_empty() {
            return None;
        }
        let mut shuffled = points.to_vec();
        shuffle(&mut shuffled);
        let scale = shuffled.iter().fold(0.0f64, |m, p| m.max(p.abs().max_element()));
        let tolerance = 1e-12 * scale;
        let outside = |s: &BoundingSphere, p: Point3| (p - s.center).length() > s.radius + tolerance;
        let p = &shuffled;
        let mut sphere = BoundingSphere::new(p[0], 0.0);
        for i in 1..p.len() {
            if !outside(&sphere, p[i]) {
                continue;
            }
            sphere = BoundingSphere::new(p[i], 0.0);
            for j in 0..i {
                if !outside(&sphere, p[j]) {
                    continue;
                }
                sphere = sphere_through(&[p[i], p[j]]);
                for k in 0..j {
                    if !outside(&sphere, p[k]) {
                        continue;
                    }
                    sphere = sphere_through(&[p[i], p[j], p[k]]);
                    for l in 0..k {
                        if outside(&sphere, p[l]) {
                            sphere = sphere_through(&[p[i], p[j], p[k], p[l]]);
                        }
                    }
                }
            }
        }
        Some(sphere.grown_to_hold(points))
    }

    /// A fast, not minimal, enclosing sphere of `points` (Ritter); `None` for no points.
    pub fn fit_fast(points: &[Point3]) -> Option<Self> {
        let first = *points.first()?;
        let farthest_from = |q: Point3| {
            points.iter().copied().fold(
                q,
                |best, p| {
                    if p.distance_squared(q) > best.distance_squared(q) { p } else { best }
                },
            )
        };
        let y = farthest_from(first);
        let z = farthest_from(y);
        let mut sphere = BoundingSphere::new((y + z) * 0.5, 0.5 * y.distance(z));
        for &p in points {
            let d = p.distance(sphere.center);
            if d > sphere.radius {
                // Grow just enough to hold p, keeping the far side of the old sphere.
                let radius = 0.5 * (sphere.radius + d);
                sphere.center += (p - sphere.center) * ((radius - sphere.radius) / d);
                sphere.radius = radius;
            }
        }
        Some(sphere.grown_to_hold(points))
    }

    /// The minimal sphere holding every vertex of `triangles`; `None` for no triangles.
    pub fn fit_triangles(triangles: &[Triangle]) -> Option<Self> {
        Self::fit(&triangle_vertices(triangles))
    }

    /// The smallest sphere holding both spheres.
    pub fn union(&self, other: &BoundingSphere) -> BoundingSphere {
        let offset = other.center - self.center;
        let distance = offset.length();
        if distance + other.radius <= self.radius {
            return *self;
        }
        if distance + self.radius <= other.radius {
            return *other;
        }
        let radius = 0.5 * (distance + self.radius + other.radius);
        // distance > 0 here: equal centers would have returned above.
        let center = self.center + offset * ((radius - self.radius) / distance);
        // Rounding of the center can cost an ulp or two of coverage: add them back.
        let radius =
            radius.max(center.distance(self.center) + self.radius).max(center.distance(other.center) + other.radius);
        BoundingSphere::new(center, radius)
    }

    /// The range `[t_enter, t_exit]` of ray parameters inside the ball, clipped to `[tmin, tmax]`;
    /// `None` on a miss or for an invalid ray. Computed in `f64` with the discriminant in the form of
    /// Haines et al., "Precision Improvements for Ray/Sphere Intersection" (Ray Tracing Gems, 2019).
    pub fn ray_interval(&self, ray: &Ray) -> Option<(f64, f64)> {
        if !ray.is_valid() {
            return None;
        }
        let (t0, t1) =
            ball_roots(ray.origin.as_dvec3() - self.center, ray.direction.as_dvec3(), self.radius * self.radius)?;
        let (enter, exit) = (t0.max(f64::from(ray.tmin)), t1.min(f64::from(ray.tmax)));
        (enter <= exit).then_some((enter, exit))
    }

    /// The point of the ball farthest along `direction` (its support mapping).
    pub fn support(&self, direction: DVec3) -> Point3 {
        self.center + direction.normalize_or_zero() * self.radius
    }

    /// This sphere with its radius raised to the largest distance to any of `points`.
    fn grown_to_hold(mut self, points: &[Point3]) -> Self {
        for &p in points {
            self.radius = self.radius.max(p.distance(self.center));
        }
        self
    }
}

/// Every vertex of `triangles`, in `f64`.
pub(crate) fn triangle_vertices(triangles: &[Triangle]) -> Vec<Point3> {
    triangles.iter().flat_map(|t| [t.a, t.b, t.c]).map(|p| p.as_dvec3()).collect()
}

/// A fixed-seed Fisher–Yates shuffle (splitmix64), so that fits are reproducible.
fn shuffle(points: &mut [Point3]) {
    let mut state = 0x853C_49E6_748F_EA9Bu64;
    for i in (1..points.len()).rev() {
        let z = crate::random::splitmix64(&mut state);
        points.swap(i, (z % (i as u64 + 1)) as usize);
    }
}

/// The smallest sphere with all of `points` (2 to 4) on its boundary; for a degenerate set, the
/// smallest sphere holding it.
pub(crate) fn sphere_through(points: &[Point3]) -> BoundingSphere {
    match *points {
        [a, b] => BoundingSphere::new((a + b) * 0.5, 0.5 * a.distance(b)),
        [a, b, c] => circumcircle(a, b, c).unwrap_or_else(|| smallest_holding(points)),
        [a, b, c, d] => circumsphere(a, b, c, d).unwrap_or_else(|| smallest_holding(points)),
        _ => smallest_holding(points),
    }
}

/// The sphere whose great circle passes through `a`, `b`, `c`; `None` when they are (nearly) collinear.
fn circumcircle(a: Point3, b: Point3, c: Point3) -> Option<BoundingSphere> {
    let (ab, ac) = (b - a, c - a);
    let n = ab.cross(ac);
    let n2 = n.length_squared();
    if n2 <= 1e-24 * ab.length_squared() * ac.length_squared() {
        return None;
    }
    let offset = (n.cross(ab) * ac.length_squared() + ac.cross(n) * ab.length_squared()) / (2.0 * n2);
    Some(BoundingSphere::new(a + offset, offset.length()))
}

/// The sphere through four points; `None` when they are (nearly) coplanar.
fn circumsphere(a: Point3, b: Point3, c: Point3, d: Point3) -> Option<BoundingSphere> {
    let (ab, ac, ad) = (b - a, c - a, d - a);
    let det = ab.dot(ac.cross(ad));
    if det.abs() <= 1e-12 * ab.length() * ac.length() * ad.length() {
        return None;
    }
    let offset =
        (ac.cross(ad) * ab.length_squared() + ad.cross(ab) * ac.length_squared() + ab.cross(ac) * ad.length_squared())
            / (2.0 * det);
    Some(BoundingSphere::new(a + offset, offset.length()))
}

/// The smallest sphere holding a handful of points, by trying every pair and non-degenerate triple
/// (and quadruple) as its boundary: the brute-force minimum, for degenerate cases and tests.
pub(crate) fn smallest_holding(points: &[Point3]) -> BoundingSphere {
    let n = points.len();
    let scale = points.iter().fold(0.0f64, |m, p| m.max(p.abs().max_element()));
    let holds_all =
        |s: &BoundingSphere| points.iter().all(|p| p.distance(s.center) <= s.radius + 1e-9 * scale.max(1e-300));
    let mut best =
        BoundingSphere::new(points.first().copied().unwrap_or(DVec3::ZERO), if n <= 1 { 0.0 } else { f64::INFINITY });
    let mut consider = |s: BoundingSphere| {
        if s.radius < best.radius && holds_all(&s) {
            best = s;
        }
    };
    for i in 0..n {
        for j in i + 1..n {
            consider(sphere_through(&[points[i], points[j]]));
            for k in j + 1..n {
                if let Some(s) = circumcircle(points[i], points[j], points[k]) {
                    consider(s);
                }
                for l in k + 1..n {
                    if let Some(s) = circumsphere(points[i], points[j], points[k], points[l]) {
                        consider(s);
                    }
                }
            }
        }
    }
    if best.radius.is_infinite() {
        // Every point equal (pairs give radius 0 and always hold), so this is unreachable for n >= 2;
        // kept so that the function never returns an infinite sphere.
        best = BoundingSphere::new(points[0], 0.0);
    }
    best.grown_to_hold(points)
}

#[cfg(test)]
mod tests;

/// The parameters `t0 <= t1` where `|f + t d|² = r2` (a ray from offset `f` to a ball's center
/// along `d`), `None` when it misses; `d` must not be zero. The discriminant in the form of Haines
/// et al., "Precision Improvements for Ray/Sphere Intersection" (Ray Tracing Gems, 2019):
/// a·(r² − |f − (b/a) d|²) loses less to cancellation than b² − a(|f|² − r²). Shared by the sphere
/// and the cylinder's side (in the plane across its axis).
pub(crate) fn ball_roots(f: DVec3, d: DVec3, r2: f64) -> Option<(f64, f64)> {
    let a = d.length_squared();
    let b = f.dot(d);
    let discriminant = a * (r2 - (f - d * (b / a)).length_squared());
    if discriminant < 0.0 {
        return None;
    }
    let q = -(b + discriminant.sqrt().copysign(b));
    let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (q / a, (f.length_squared() - r2) / q) };
    Some(if t0 <= t1 { (t0, t1) } else { (t1, t0) })
}
