//! Overlap tests between boxes, spheres and cylinders, and the GJK distance they rest on.
//!
//! Every pair of [`Aabb`], [`BoundingSphere`] and [`BoundingCylinder`] has a test, as a method on both
//! types and through the closed enum [`BoundingVolume`]:
//!
//! | pair | method | exactness |
//! |---|---|---|
//! | box–box | interval overlap per axis | exact |
//! | box–sphere | squared distance from the center to the box ≤ r² | exact up to one rounding |
//! | sphere–sphere | squared center distance ≤ (r₁ + r₂)² | exact up to one rounding |
//! | sphere–cylinder | exact point–cylinder distance of the center ≤ r | exact up to rounding |
//! | box–cylinder, cylinder–cylinder | GJK distance on support mappings | to `1e-9` of the scale |
//!
//! GJK (Gilbert, Johnson and Keerthi, "A fast procedure for computing the distance between complex
//! objects in three-dimensional space", IEEE J. Robotics and Automation, 1988) walks a simplex of at
//! most four points of the Minkowski difference `A − B` towards the origin, using only the support
//! mappings (the farthest point in a direction) of `A` and `B`. Here the sub-simplex closest to the
//! origin is found by Voronoi-region tests (Ericson, "Real-Time Collision Detection", §5.1.5 and §9.5)
//! rather than Johnson's original sub-algorithm. Each step gives an upper bound `|v|` and a lower bound
//! `v·w/|v|` on the distance.
//!
//! Tolerance: two volumes "overlap" when they share a point, closed sets, so touching counts. The GJK
//! pairs report overlap when the distance is at most `1e-9 × scale` (`scale` the largest coordinate
//! magnitude of either volume's bounding box, at least 1): shapes closer than that count as touching.
//! They report a separation only when the lower bound exceeds that, so a reported separation is
//! certain; a reported overlap may be a gap below the tolerance.
//!
//! ```
//! use isotrace_geom::{Aabb, BoundingCylinder, BoundingSphere, BoundingVolume, Point3};
//! let cylinder = BoundingCylinder::new(Point3::ZERO, Point3::new(0.0, 0.0, 4.0), 1.0);
//! let touching = Aabb::new(Point3::new(1.0, -1.0, 0.0), Point3::new(2.0, 1.0, 1.0));
//! let apart = Aabb::new(Point3::new(1.01, -1.0, 0.0), Point3::new(2.0, 1.0, 1.0));
//! assert!(cylinder.overlaps_aabb(&touching) && !cylinder.overlaps_aabb(&apart));
//! let sphere = BoundingVolume::Sphere(BoundingSphere::new(Point3::new(0.0, 0.0, 4.5), 1.0));
//! assert!(sphere.overlaps(&BoundingVolume::Cylinder(cylinder)));
//! ```

use crate::{Aabb, BoundingCylinder, BoundingSphere, Point3};
use glam::DVec3;

/// One of the bounding volumes, for code that handles them all (a closed set: match on it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BoundingVolume {
    /// An axis-aligned box.
    Box(Aabb),
    /// A ball.
    Sphere(BoundingSphere),
    /// A capped cylinder.
    Cylinder(BoundingCylinder),
}

/// The relative tolerance of the GJK pairs (see the module page).
const GJK_TOLERANCE: f64 = 1e-9;
/// The most GJK steps; each step adds a support point, and convergence on these shapes takes far fewer.
const GJK_MAX_STEPS: usize = 128;

impl BoundingVolume {
    /// The point of the volume farthest along `direction`.
    pub fn support(&self, direction: DVec3) -> Point3 {
        match self {
            BoundingVolume::Box(b) => DVec3::select(direction.cmpge(DVec3::ZERO), b.max, b.min),
            BoundingVolume::Sphere(s) => s.support(direction),
            BoundingVolume::Cylinder(c) => c.support(direction),
        }
    }

    /// The squared distance from `p` to the solid volume (0 inside).
    pub fn distance_squared_to(&self, p: Point3) -> f64 {
        match self {
            BoundingVolume::Box(b) => b.distance_squared_to(p),
            BoundingVolume::Sphere(s) => (p.distance(s.center) - s.radius).max(0.0).powi(2),
            BoundingVolume::Cylinder(c) => c.distance_squared_to(p),
        }
    }

    /// The axis-aligned bounding box.
    pub fn bounds(&self) -> Aabb {
        match self {
            BoundingVolume::Box(b) => *b,
            BoundingVolume::Sphere(s) => Aabb::around(s.center, s.radius),
            BoundingVolume::Cylinder(c) => c.bounds(),
        }
    }

    /// True when the two closed volumes share a point (see the module page for tolerances).
    pub fn overlaps(&self, other: &BoundingVolume) -> bool {
        use BoundingVolume::{Box, Cylinder, Sphere};
        match (self, other) {
            (Box(a), Box(b)) => a.overlaps(b),
            (Box(b), Sphere(s)) | (Sphere(s), Box(b)) => b.distance_squared_to(s.center) <= s.radius * s.radius,
            (Sphere(a), Sphere(b)) => {
                let r = a.radius + b.radius;
                a.center.distance_squared(b.center) <= r * r
            }
            (Sphere(s), Cylinder(c)) | (Cylinder(c), Sphere(s)) => {
                c.distance_squared_to(s.center) <= s.radius * s.radius
            }
            (Box(b), Cylinder(_)) | (Cylinder(_), Box(b)) if b.is_empty() => false,
            _ => {
                let both = self.bounds().union(&other.bounds());
                let scale = both.min.abs().max(both.max.abs()).max_element().max(1.0);
                let tolerance = GJK_TOLERANCE * scale;
                // Only a lower bound above the tolerance proves a gap; anything else counts as touching.
                let (lower, _) = gjk_distance_bounds(|d| self.support(d), |d| other.support(d), tolerance, tolerance);
                lower <= tolerance
            }
        }
    }
}

impl Aabb {
    /// True when the box and the ball share a point.
    pub fn overlaps_sphere(&self, sphere: &BoundingSphere) -> bool {
        BoundingVolume::Box(*self).overlaps(&BoundingVolume::Sphere(*sphere))
    }

    /// True when the box and the cylinder share a point (GJK; see the module page).
    pub fn overlaps_cylinder(&self, cylinder: &BoundingCylinder) -> bool {
        BoundingVolume::Box(*self).overlaps(&BoundingVolume::Cylinder(*cylinder))
    }
}

impl BoundingSphere {
    /// True when the ball and the box share a point.
    pub fn overlaps_aabb(&self, aabb: &Aabb) -> bool {
        aabb.overlaps_sphere(self)
    }

    /// True when the two balls share a point.
    pub fn overlaps_sphere(&self, other: &BoundingSphere) -> bool {
        BoundingVolume::Sphere(*self).overlaps(&BoundingVolume::Sphere(*other))
    }

    /// True when the ball and the cylinder share a point.
    pub fn overlaps_cylinder(&self, cylinder: &BoundingCylinder) -> bool {
        BoundingVolume::Sphere(*self).overlaps(&BoundingVolume::Cylinder(*cylinder))
    }
}

impl BoundingCylinder {
    /// True when the cylinder and the box share a point (GJK; see the module page).
    pub fn overlaps_aabb(&self, aabb: &Aabb) -> bool {
        aabb.overlaps_cylinder(self)
    }

    /// True when the cylinder and the ball share a point.
    pub fn overlaps_sphere(&self, sphere: &BoundingSphere) -> bool {
        sphere.overlaps_cylinder(self)
    }

    /// True when the two cylinders share a point (GJK; see the module page).
    pub fn overlaps_cylinder(&self, other: &BoundingCylinder) -> bool {
        BoundingVolume::Cylinder(*self).overlaps(&BoundingVolume::Cylinder(*other))
    }
}

/// Lower and upper bounds on the distance between the convex sets with support mappings `support_a`
/// and `support_b`, by GJK. Both are 0 when the sets overlap (the upper bound is then below
/// `tolerance / 1000`). It stops once the bounds are within `tolerance / 1000` of each other, once the
/// lower bound exceeds `stop_above` (pass `f64::INFINITY` for the distance itself, `tolerance` for a
/// yes/no overlap test), or after a fixed number of steps.
pub fn gjk_distance_bounds(
    support_a: impl Fn(DVec3) -> Point3,
    support_b: impl Fn(DVec3) -> Point3,
    tolerance: f64,
    stop_above: f64,
) -> (f64, f64) {
    // The support of A − B along d is support_a(d) − support_b(−d).
    let support = |d: DVec3| support_a(d) - support_b(-d);
    let mut simplex = Simplex::of(&[support(DVec3::X)]);
    let mut v = simplex.points[0];
    let mut lower = 0.0f64;
    for _ in 0..GJK_MAX_STEPS {
        let distance = v.length();
        if distance <= tolerance * 1e-3 {
            return (0.0, distance);
        }
        let w = support(-v);
        // Every point x of A − B has v·x >= v·w, so the distance is at least v·w / |v|.
        lower = lower.max(v.dot(w) / distance);
        if lower > stop_above || distance - lower <= tolerance * 1e-3 {
            return (lower, distance);
        }
        if simplex.as_slice().contains(&w) {
            return (lower, distance);
        }
        simplex.push(w);
        let (closest, kept) = closest_on_simplex(simplex.as_slice());
        simplex = kept;
        v = closest;
    }
    (lower, v.length())
}

/// At most four points of the Minkowski difference, without a heap allocation per GJK step.
#[derive(Clone, Copy)]
struct Simplex {
    points: [DVec3; 4],
    len: usize,
}

impl Simplex {
    fn of(points: &[DVec3]) -> Self {
        let mut simplex = Simplex { points: [DVec3::ZERO; 4], len: 0 };
        for &p in points {
            simplex.push(p);
        }
        simplex
    }

    fn push(&mut self, p: DVec3) {
        self.points[self.len] = p;
        self.len += 1;
    }

    fn as_slice(&self) -> &[DVec3] {
        &self.points[..self.len]
    }
}

/// The point of the simplex (1 to 4 points) closest to the origin, and the smallest sub-simplex
/// holding it.
fn closest_on_simplex(points: &[DVec3]) -> (DVec3, Simplex) {
    match *points {
        [a] => (a, Simplex::of(&[a])),
        [a, b] => {
            let (p, w) = closest_on_segment(a, b);
            (p, keep(&[a, b], &w))
        }
        [a, b, c] => {
            let (p, w) = closest_on_triangle(a, b, c);
            (p, keep(&[a, b, c], &w))
        }
        [a, b, c, d] => closest_on_tetrahedron(a, b, c, d),
        _ => unreachable!("GJK simplices have 1 to 4 points"),
    }
}

/// The points whose barycentric weight is not zero.
fn keep(points: &[DVec3], weights: &[f64]) -> Simplex {
    let mut kept = Simplex::of(&[]);
    for (p, w) in points.iter().zip(weights) {
        if *w > 0.0 {
            kept.push(*p);
        }
    }
    kept
}

fn closest_on_segment(a: DVec3, b: DVec3) -> (DVec3, [f64; 2]) {
    let ab = b - a;
    let length2 = ab.length_squared();
    if length2 == 0.0 {
        return (a, [1.0, 0.0]);
    }
    let t = (-a.dot(ab) / length2).clamp(0.0, 1.0);
    (a + ab * t, [1.0 - t, t])
}

/// Ericson's closest point on a triangle (§5.1.5), for the origin; barycentric weights beside it.
fn closest_on_triangle(a: DVec3, b: DVec3, c: DVec3) -> (DVec3, [f64; 3]) {
    let (ab, ac) = (b - a, c - a);
    let (d1, d2) = (-ab.dot(a), -ac.dot(a));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let (d3, d4) = (-ab.dot(b), -ac.dot(b));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, [1.0 - v, v, 0.0]);
    }
    let (d5, d6) = (-ab.dot(c), -ac.dot(c));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, [0.0, 1.0 - w, w]);
    }
    let sum = va + vb + vc;
    if !(sum > 0.0 && sum.is_finite()) {
        // A degenerate (flat) triangle: its closest point is on one of its edges.
        let edges = [(a, b, [0, 1]), (b, c, [1, 2]), (a, c, [0, 2])];
        let mut best = (a, [1.0, 0.0, 0.0]);
        for (p, q, index) in edges {
            let (x, w) = closest_on_segment(p, q);
            if x.length_squared() < best.0.length_squared() {
                let mut weights = [0.0; 3];
                weights[index[0]] = w[0];
                weights[index[1]] = w[1];
                best = (x, weights);
            }
        }
        return best;
    }
    let (v, w) = (vb / sum, vc / sum);
    (a + ab * v + ac * w, [1.0 - v - w, v, w])
}

/// The closest point of a tetrahedron to the origin: the origin itself when inside, else the best of
/// the faces the origin lies outside of (all faces for a flat tetrahedron).
fn closest_on_tetrahedron(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> (DVec3, Simplex) {
    let faces = [(a, b, c, d), (a, c, d, b), (a, d, b, c), (b, d, c, a)];
    let volume = (b - a).dot((c - a).cross(d - a));
    let flat = volume.abs() <= 1e-14 * (b - a).length() * (c - a).length() * (d - a).length();
    let mut best: Option<(DVec3, Simplex)> = None;
    for (p, q, r, opposite) in faces {
        let normal = (q - p).cross(r - p);
        // The origin is outside this face when it is on the other side from the opposite vertex.
        let outside = normal.dot(-p) * normal.dot(opposite - p) < 0.0;
        if flat || outside {
            let (x, w) = closest_on_triangle(p, q, r);
            if best.as_ref().is_none_or(|(y, _)| x.length_squared() < y.length_squared()) {
                best = Some((x, keep(&[p, q, r], &w)));
            }
        }
    }
    best.unwrap_or((DVec3::ZERO, Simplex::of(&[a, b, c, d])))
}

#[cfg(test)]
mod tests;
