//! Skeletal primitives: a point (a ball) or a line segment (a capsule-shaped blob), each carrying
//! a kernel, a support radius and a strength (negative strengths carve). The field of a primitive at
//! p is `strength · kernel(d²(p, skeleton), radius)`, d the distance to the skeleton (Bloomenthal and
//! Wyvill's skeletal implicit surfaces, 1990).

use crate::Kernel;
use isotrace_geom::{Aabb, Point3, Vector3};

/// The smallest support radius a primitive may have: its square, 1e-300, is still a normal `f64`
/// (the smallest is about 2.2e-308), and so is the reciprocal of that square. Below it the squared
/// distance over the squared radius is 0 / 0 at the skeleton and the field there came out 0, not
/// the strength.
const MIN_RADIUS: f64 = 1e-150;

/// The largest support radius (and segment length): its square, 1e300, is finite, as are the
/// squared distances within the support. Above it they overflow to infinity, whose ratio is NaN,
/// and the field came out 0 inside the support.
const MAX_RADIUS: f64 = 1e150;

/// The skeleton of a primitive: the set its field measures distance to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Skeleton {
    /// A single point: a ball.
    Point(Point3),
    /// The segment between two points: a capsule.
    Segment(Point3, Point3),
}

impl Skeleton {
    /// The point of the skeleton closest to `p`.
    #[inline]
    pub fn closest_point(&self, p: Point3) -> Point3 {
        match *self {
            Skeleton::Point(c) => c,
            Skeleton::Segment(a, b) => {
                let ab = b - a;
                let len2 = ab.length_squared();
                if len2 == 0.0 {
                    return a;
                }
                let t = ((p - a).dot(ab) / len2).clamp(0.0, 1.0);
                a + ab * t
            }
        }
    }

    /// The squared distance from `p` to the skeleton.
    #[inline]
    pub fn distance_squared(&self, p: Point3) -> f64 {
        (p - self.closest_point(p)).length_squared()
    }

    /// The skeleton's own bounding box.
    pub fn bounds(&self) -> Aabb {
        match *self {
            Skeleton::Point(c) => Aabb::new(c, c),
            Skeleton::Segment(a, b) => Aabb::new(a.min(b), a.max(b)),
        }
    }

    /// (min, max) of the squared distance from the skeleton to points of `b`: exact for a point;
    /// for a segment the max is exact (distance to a convex set is convex, so it peaks at a corner)
    /// and the min is the Lipschitz bound `d(center) − half diagonal`, clamped at 0. Where the
    /// arithmetic overflows (a segment whose squared length is past `f64::MAX`, so its closest
    /// points are NaN), the range is all of `[0, ∞]`, which is always sound.
    pub fn distance_squared_range(&self, b: &Aabb) -> (f64, f64) {
        match *self {
            Skeleton::Point(c) => (b.distance_squared_to(c), b.max_distance_squared_to(c)),
            Skeleton::Segment(..) => {
                // a NaN corner distance makes the max NaN (f64::max would drop it)
                let max = b
                    .corners()
                    .iter()
                    .map(|&k| self.distance_squared(k))
                    .fold(0.0, |m: f64, d| if d.is_nan() { f64::NAN } else { m.max(d) });
                let near = (self.distance_squared(b.center()).sqrt() - 0.5 * b.diagonal()).max(0.0);
                // The segment's own box gives a second, sometimes tighter, lower bound.
                let box_gap = self.bounds().intersection(b);
                let lower = if box_gap.is_empty() {
                    let gap = (self.bounds().min - b.max).max(b.min - self.bounds().max).max(Vector3::ZERO);
                    gap.length_squared()
                } else {
                    0.0
                };
                let min = (near * near).max(lower);
                if min <= max { (min, max) } else { (0.0, f64::INFINITY) }
            }
        }
    }
}

/// A skeletal primitive with its force function.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Primitive {
    /// What the field measures distance to.
    pub skeleton: Skeleton,
    /// The force function.
    pub kernel: Kernel,
    /// The support radius R: the field is zero farther than R from the skeleton.
    pub radius: f64,
    /// The strength a multiplying the kernel (negative to carve).
    pub strength: f64,
}

impl Primitive {
    /// A ball at `center`.
    pub fn ball(center: Point3, radius: f64, strength: f64, kernel: Kernel) -> Self {
        Self { skeleton: Skeleton::Point(center), kernel, radius, strength }
    }

    /// A segment from `start` to `end`.
    pub fn segment(start: Point3, end: Point3, radius: f64, strength: f64, kernel: Kernel) -> Self {
        Self { skeleton: Skeleton::Segment(start, end), kernel, radius, strength }
    }

    /// The box outside which the primitive's field is zero.
    pub fn support_bounds(&self) -> Aabb {
        self.skeleton.bounds().expanded(self.kernel.support_radius(self.radius))
    }

    /// The field at `p`.
    #[inline]
    pub fn value(&self, p: Point3) -> f64 {
        self.strength * self.kernel.value(self.skeleton.distance_squared(p), self.radius)
    }

    /// The field and its gradient at `p`: ∇ = a · 2 k'(s) (p − closest point).
    #[inline]
    pub fn value_and_gradient(&self, p: Point3) -> (f64, Vector3) {
        let q = self.skeleton.closest_point(p);
        let d = p - q;
        let s = d.length_squared();
        let value = self.strength * self.kernel.value(s, self.radius);
        let ds = self.strength * self.kernel.derivative(s, self.radius);
        (value, crate::index::at_offset(d, s, ds))
    }

    /// (min, max) of the field over the box `b`.
    pub fn value_range(&self, b: &Aabb) -> (f64, f64) {
        let (s0, s1) = self.skeleton.distance_squared_range(b);
        let (lo, hi) = self.kernel.value_range_squared(s0, s1, self.radius);
        if self.strength >= 0.0 {
            (self.strength * lo, self.strength * hi)
        } else {
            (self.strength * hi, self.strength * lo)
        }
    }

    /// [`Primitive::value_range`] over the box `b` (the same numbers to the bit), or `None` when
    /// the support provably misses the box (the squared distance from the skeleton to the box is
    /// at least R²), so that the field is exactly 0 there. A primitive whose range is (0, 0) but
    /// whose support may still touch the box gives `Some`: the lists of primitives that
    /// polygonizers hand down an octree with this test hold every primitive that can be nonzero
    /// anywhere in the box.
    #[inline]
    pub fn range_if_reaching(&self, b: &Aabb) -> Option<(f64, f64)> {
        let (s0, s1) = self.skeleton.distance_squared_range(b);
        let r = self.kernel.support_radius(self.radius);
        if s0 >= r * r {
            return None;
        }
        let (lo, hi) = self.kernel.value_range_squared(s0, s1, self.radius);
        Some(if self.strength >= 0.0 {
            (self.strength * lo, self.strength * hi)
        } else {
            (self.strength * hi, self.strength * lo)
        })
    }

    /// A bound on |∇F| over the box `b` (local Lipschitz constant).
    pub fn slope_bound(&self, b: &Aabb) -> f64 {
        let (s0, s1) = self.skeleton.distance_squared_range(b);
        self.strength.abs() * self.kernel.max_slope_between(s0.sqrt(), s1.sqrt(), self.radius)
    }

    /// A bound on |d/ds F(o + s·d)| for `s` in `[s0, s1]` along the unit direction `d` (the
    /// directional Lipschitz constant of segment tracing, Galin et al. 2020): for a ball, the
    /// kernel's largest slope over the segment's exact range of distances from the center, times
    /// the largest |cos| between the segment and the direction to the center on it; for a segment
    /// skeleton, [`Primitive::slope_bound`] over the segment's box.
    pub fn directional_slope_bound(&self, o: Point3, d: Vector3, s0: f64, s1: f64) -> f64 {
        match self.skeleton {
            Skeleton::Point(c) => {
                let along = (c - o).dot(d);
                let foot = o + along * d;
                let h2 = (c - foot).length_squared();
                let (u0, u1) = (s0 - along, s1 - along);
                // nearest: the foot if inside the segment, else the nearer end; farthest: an end
                let nearest2 = h2 + if u0 <= 0.0 && u1 >= 0.0 { 0.0 } else { (u0 * u0).min(u1 * u1) };
                let farthest2 = h2 + (u0 * u0).max(u1 * u1);
                let u = u0.abs().max(u1.abs());
                let cos = if farthest2 > 0.0 { (u / farthest2.sqrt()).min(1.0) } else { 0.0 };
                self.strength.abs()
                    * self.kernel.max_slope_between(nearest2.sqrt(), farthest2.sqrt(), self.radius)
                    * cos
            }
            Skeleton::Segment(..) => {
                let (a, b) = (o + s0 * d, o + s1 * d);
                self.slope_bound(&Aabb::new(a.min(b), a.max(b)))
            }
        }
    }

    /// The first `s` in `[s0, s1]` at which `o + s·d` (`d` a unit direction) is in the
    /// primitive's support, where its field may be nonzero; `None` if the segment misses it. For a
    /// ball, where the ray enters the support's sphere; for a segment skeleton, where it enters
    /// the support's box (no later than the capsule itself).
    pub fn support_entry(&self, o: Point3, d: Vector3, s0: f64, s1: f64) -> Option<f64> {
        let reach = self.kernel.support_radius(self.radius);
        let (enter, exit) = match self.skeleton {
            Skeleton::Point(c) => {
                let along = (c - o).dot(d);
                let h2 = (o + along * d - c).length_squared();
                if h2 > reach * reach {
                    return None;
                }
                let half = (reach * reach - h2).sqrt();
                (along - half, along + half)
            }
            Skeleton::Segment(..) => {
                let b = self.support_bounds();
                let (mut enter, mut exit) = (f64::NEG_INFINITY, f64::INFINITY);
                for axis in 0..3 {
                    if d[axis] == 0.0 {
                        if o[axis] < b.min[axis] || o[axis] > b.max[axis] {
                            return None;
                        }
                        continue;
                    }
                    let (near, far) = ((b.min[axis] - o[axis]) / d[axis], (b.max[axis] - o[axis]) / d[axis]);
                    enter = enter.max(near.min(far));
                    exit = exit.min(near.max(far));
                }
                (enter, exit)
            }
        };
        (enter <= exit && exit >= s0 && enter <= s1).then(|| enter.max(s0))
    }

    /// Checks the numbers: finite coordinates, a radius from 1e-150 to 1e150 (a segment at most 1e150
    /// long), a finite strength (zero is allowed: it contributes nothing).
    pub fn validate(&self) -> Result<(), String> {
        match self.skeleton {
            Skeleton::Point(c) if !c.is_finite() => {
                return Err(format!("center must be three finite numbers, got {:?}", c.to_array()));
            }
            Skeleton::Segment(a, b) if !(a.is_finite() && b.is_finite()) => {
                return Err(format!(
                    "start and end must be three finite numbers each, got {:?} and {:?}",
                    a.to_array(),
                    b.to_array()
                ));
            }
            _ => {}
        }
        if !(MIN_RADIUS..=MAX_RADIUS).contains(&self.radius) {
            return Err(format!(
                "radius must be a positive finite number from {MIN_RADIUS:e} to {MAX_RADIUS:e} (the kernels divide \
                 squared distances by its square), got {}",
                self.radius
            ));
        }
        if let Skeleton::Segment(a, b) = self.skeleton
            // (finite ends, checked above: the length is a number, infinite where it overflows)
            && (b - a).length() > MAX_RADIUS
        {
            return Err(format!(
                "the segment from start to end must be at most {MAX_RADIUS:e} long (its squared length divides), got {}",
                (b - a).length()
            ));
        }
        if !self.strength.is_finite() {
            return Err(format!("strength must be a finite number, got {}", self.strength));
        }
        // (a subnormal blobbiness has too few digits for b·q: the kernel would not fall off)
        if let Kernel::Blinn { blobbiness } = self.kernel
            && !(blobbiness.is_finite() && blobbiness >= f64::MIN_POSITIVE)
        {
            return Err(format!("blobbiness must be a positive finite number of at least 2.2e-308, got {blobbiness}"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radii_whose_squares_leave_the_normal_floats_are_refused() {
        let ball = |radius| Primitive::ball(Point3::ZERO, radius, 1.0, Kernel::SoftObject);
        // within the range the field is the strength at the center and ½ at half the radius
        for radius in [MIN_RADIUS, 1e-3, 1.0, 1e3, MAX_RADIUS] {
            let p = ball(radius);
            assert!(p.validate().is_ok(), "{radius}");
            assert_eq!(p.value(Point3::ZERO), 1.0, "{radius}");
            assert!((p.value(Point3::new(0.5 * radius, 0.0, 0.0)) - 0.5).abs() < 1e-12, "{radius}");
            let (_, g) = p.value_and_gradient(Point3::new(0.5 * radius, 0.0, 0.0));
            assert!(g.is_finite() && g.x < 0.0, "{radius}: {g}");
        }
        // beyond it the squares underflow or overflow (0 / 0 or inf / inf): refused, naming the radius
        for radius in [5e-324, 1e-200, 1e-151, 1.1e150, 1e200, f64::MAX, f64::INFINITY, f64::NAN, 0.0, -1.0] {
            let e = ball(radius).validate().unwrap_err();
            assert!(e.starts_with("radius must be a positive finite number"), "{radius}: {e}");
        }
        let long = Primitive::segment(Point3::splat(-1e150), Point3::splat(1e150), 1.0, 1.0, Kernel::Cubic);
        assert!(long.validate().unwrap_err().contains("segment from start to end"));
        let nan = Primitive::segment(Point3::ZERO, Point3::new(f64::NAN, 0.0, 0.0), 1.0, 1.0, Kernel::Cubic);
        assert!(nan.validate().unwrap_err().starts_with("start and end must be three finite numbers"));
        let nan = Primitive::ball(Point3::new(0.0, f64::INFINITY, 0.0), 1.0, 1.0, Kernel::Cubic);
        assert!(nan.validate().unwrap_err().starts_with("center must be three finite numbers"));
    }

    #[test]
    fn the_gradient_on_the_skeleton_is_zero_whatever_the_strength() {
        // strength · k'(0) / R² past f64's range times the zero offset was NaN
        for (strength, radius) in [(1e308, 1.0), (-1e308, 1.0), (10.0, MIN_RADIUS), (1.0, 1.0)] {
            for kernel in Kernel::ALL {
                let p = Primitive::ball(Point3::new(1.0, 2.0, 3.0), radius, strength, kernel);
                let (v, g) = p.value_and_gradient(Point3::new(1.0, 2.0, 3.0));
                assert_eq!((v, g), (strength, Vector3::ZERO), "{kernel:?} {strength} {radius}");
                let mut b = crate::Blobby::new(0.5);
                b.push(p);
                assert_eq!(b.sum_and_gradient(Point3::new(1.0, 2.0, 3.0)), (strength, Vector3::ZERO));
            }
        }
        // and off the skeleton it is what it was
        let p = Primitive::ball(Point3::ZERO, 1.0, 1.0, Kernel::SoftObject);
        let (_, g) = p.value_and_gradient(Point3::new(0.5, 0.0, 0.0));
        assert_eq!(g, Vector3::new(2.0 * 0.5 * Kernel::SoftObject.derivative(0.25, 1.0), 0.0, 0.0));
    }

    /// Found by the `animation` fuzz target (fuzz/): a segment from z = 1e300 to z = 0 has a
    /// squared length past `f64::MAX`, its closest points are NaN, and the squared-distance range
    /// over a box came out inverted, so `slope_bound` panicked in `f64::clamp` and `value_range`
    /// gave an interval with lo > hi.
    #[test]
    fn an_overflowing_segment_gives_sound_ranges_not_a_panic() {
        let p = Primitive::segment(
            Point3::new(-0.8125, 0.9999999999999999, 1e300),
            Point3::new(7.875, -6.95336410374897e-310, 0.0),
            7.9375,
            1.0,
            Kernel::SoftObject,
        );
        let b = Aabb::new(Point3::splat(-0.5), Point3::splat(0.5));
        let (s0, s1) = p.skeleton.distance_squared_range(&b);
        assert!(s0 <= s1, "[{s0}, {s1}]");
        let (lo, hi) = p.value_range(&b);
        assert!(lo <= hi, "[{lo}, {hi}]");
        for q in [b.min, b.max, b.center()] {
            let v = p.value(q);
            assert!(v.is_nan() || (lo..=hi).contains(&v), "{v} outside [{lo}, {hi}]");
        }
        assert!(p.slope_bound(&b) >= 0.0);
    }
}
