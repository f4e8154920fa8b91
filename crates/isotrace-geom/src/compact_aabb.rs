//! Compact `f32` boxes for acceleration structure nodes, and their fast ray test.
//!
//! A [`CompactAabb`] is a plain `#[repr(C)]` pair of `[f32; 3]` corners (24 bytes), made from an `f64`
//! [`Aabb`] by rounding every `min` down and every `max` up ([`f32::next_down`] / [`f32::next_up`]
//! when the nearest `f32` falls inside), so that it always holds the `f64` box.
//!
//! Its ray test is the branch-free slab test of Williams et al. (JGT 2005) on a [`PrecomputedRay`],
//! made conservative as in Ize, "Robust BVH Ray Traversal" (JCGT 2(2), 2013): the exit distance of each
//! slab is scaled by `1 + 2γ₃` (γₙ = nε/(1 − nε), ε = 2⁻²⁴) so that rounding never makes a ray miss a
//! box that it grazes. A `0 · ∞` (origin on a slab plane of an axis the ray is parallel to) is NaN and
//! is ignored by [`f32::max`] / [`f32::min`], which treats the ray as inside that closed slab.
//!
//! ```
//! use isotrace_geom::{Aabb, Point3, Ray, Vec3f};
//! let b = Aabb::new(Point3::splat(0.1), Point3::splat(0.3)).to_compact();
//! assert!(f64::from(b.min[0]) <= 0.1 && f64::from(b.max[0]) >= 0.3);
//! let (enter, exit) = b.ray_interval(&Ray::new(Vec3f::ZERO, Vec3f::ONE).precompute()).unwrap();
//! assert!(enter <= 0.1 && exit >= 0.3);
//! ```

use crate::{Aabb, PrecomputedRay};
use glam::DVec3;

/// `1 + 2γ₃` for `f32` (Ize 2013; pbrt's `1 + 2 * gamma(3)`).
const EXIT_SCALE: f32 = {
    let epsilon = f32::EPSILON * 0.5;
    1.0 + 2.0 * (3.0 * epsilon / (1.0 - 3.0 * epsilon))
};

/// An axis-aligned box in `f32`, for compact acceleration structure nodes.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompactAabb {
    /// The lower corner.
    pub min: [f32; 3],
    /// The upper corner.
    pub max: [f32; 3],
}

impl Default for CompactAabb {
    fn default() -> Self {
        Self::EMPTY
    }
}

fn round_down(x: f64) -> f32 {
    let nearest = x as f32;
    if f64::from(nearest) > x { nearest.next_down() } else { nearest }
}

fn round_up(x: f64) -> f32 {
    let nearest = x as f32;
    if f64::from(nearest) < x { nearest.next_up() } else { nearest }
}

impl CompactAabb {
    /// The empty box (`min = +inf`, `max = -inf`), the identity of [`CompactAabb::union`].
    pub const EMPTY: CompactAabb = CompactAabb { min: [f32::INFINITY; 3], max: [f32::NEG_INFINITY; 3] };

    /// The smallest `f32` box holding `aabb` (each bound rounded outward).
    pub fn from_aabb(aabb: &Aabb) -> Self {
        Self { min: aabb.min.to_array().map(round_down), max: aabb.max.to_array().map(round_up) }
    }

    /// The same box in `f64` (exact).
    pub fn to_aabb(&self) -> Aabb {
        Aabb::new(DVec3::from_array(self.min.map(f64::from)), DVec3::from_array(self.max.map(f64::from)))
    }

    /// True when the box holds no point.
    pub fn is_empty(&self) -> bool {
        !(0..3).all(|k| self.min[k] <= self.max[k])
    }

    /// The smallest box holding both.
    pub fn union(&self, other: &CompactAabb) -> CompactAabb {
        CompactAabb {
            min: std::array::from_fn(|k| self.min[k].min(other.min[k])),
            max: std::array::from_fn(|k| self.max[k].max(other.max[k])),
        }
    }

    /// The range `[t_enter, t_exit]` of the ray inside the box, clipped to the ray's range, or `None`.
    /// Conservative: it may report a hit for a ray that misses by a rounding error, never the reverse.
    pub fn ray_interval(&self, ray: &PrecomputedRay) -> Option<(f32, f32)> {
        if !ray.valid {
            return None;
        }
        let bounds = [self.min, self.max];
        let mut enter = ray.tmin;
        let mut exit = ray.tmax;
        for (axis, &sign) in ray.sign.iter().enumerate() {
            let o = ray.origin[axis];
            let inverse = ray.inverse_direction[axis];
            let near = (bounds[sign][axis] - o) * inverse;
            let far = (bounds[1 - sign][axis] - o) * inverse * EXIT_SCALE;
            // f32::max and f32::min return the non-NaN operand: a NaN slab does not constrain.
            enter = enter.max(near);
            exit = exit.min(far);
        }
        (enter <= exit).then_some((enter, exit))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Ray;
    use crate::test_random::SplitMix;
    use glam::Vec3;

    #[test]
    fn rounding_is_outward() {
        let mut random = SplitMix(3);
        for _ in 0..1000 {
            let (p, q) = (random.point(-1e3, 1e3), random.point(-1e3, 1e3));
            let b = Aabb::new(p.min(q), p.max(q));
            let c = b.to_compact().to_aabb();
            assert!(c.min.cmple(b.min).all() && c.max.cmpge(b.max).all());
            assert!((c.min - b.min).max_element() < 1e-3 && (c.max - b.max).max_element() < 1e-3);
        }
        let huge = Aabb::new(DVec3::splat(-1e300), DVec3::splat(1e300)).to_compact();
        assert_eq!(huge.min[0], f32::NEG_INFINITY);
        assert_eq!(huge.max[0], f32::INFINITY);
        assert!(CompactAabb::EMPTY.is_empty() && Aabb::EMPTY.to_compact().is_empty());
    }

    #[test]
    fn f32_path_is_conservative_against_f64_path() {
        let mut random = SplitMix(5);
        for _ in 0..20000 {
            let (p, q) = (random.point(-2.0, 2.0), random.point(-2.0, 2.0));
            let b = Aabb::new(p.min(q), p.max(q));
            let mut direction = random.direction().as_vec3();
            // Make some rays axis-parallel, including with negative zeros.
            if random.unit() < 0.3 {
                direction.x = if random.unit() < 0.5 { 0.0 } else { -0.0 };
            }
            let origin = random.point_f32(-3.0, 3.0);
            let ray = Ray::new(origin, direction);
            let exact = b.ray_interval(&ray);
            let fast = b.to_compact().ray_interval(&ray.precompute());
            if let Some((enter, exit)) = exact {
                let (fe, fx) = fast.expect("the f32 test must not miss what the f64 test hits");
                assert!(f64::from(fe) <= enter + 1e-5 && f64::from(fx) >= exit - 1e-5);
            }
        }
    }

    #[test]
    fn axis_parallel_on_the_face_and_invalid() {
        let b = Aabb::around(DVec3::ZERO, 1.0).to_compact();
        let on_face = Ray::new(Vec3::new(-5.0, 1.0, 1.0), Vec3::X).precompute();
        let (enter, exit) = b.ray_interval(&on_face).unwrap();
        assert!((enter - 4.0).abs() < 1e-5 && (exit - 6.0).abs() < 1e-5);
        assert_eq!(b.ray_interval(&Ray::new(Vec3::new(-5.0, 1.5, 0.0), Vec3::X).precompute()), None);
        let (enter, _) = b.ray_interval(&Ray::new(Vec3::ZERO, -Vec3::Y).precompute()).unwrap();
        assert_eq!(enter, 0.0);
        for bad in [Vec3::ZERO, Vec3::splat(f32::NAN)] {
            assert_eq!(b.ray_interval(&Ray::new(Vec3::ZERO, bad).precompute()), None);
        }
        assert_eq!(CompactAabb::EMPTY.ray_interval(&Ray::new(Vec3::ZERO, Vec3::X).precompute()), None);
    }
}
