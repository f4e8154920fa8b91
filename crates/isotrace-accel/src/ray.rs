//! A minimal `f32` ray for traversal.
//!
//! **Temporary:** this type stands in for the `Ray` that `isotrace-geom` is about to get; when that
//! lands, this module is replaced by a re-export of it (the fields here are the ones traversal needs:
//! origin, direction, its componentwise inverse, and the parametric interval `[tmin, tmax]`).
//!
//! A ray is *valid* when its origin and direction are finite, its direction is not zero, and
//! `tmin <= tmax` with neither NaN. Traversals return no hit for an invalid ray and visit no node,
//! so NaN or zero directions never hit and never panic.
//!
//! ```
//! use isotrace_accel::Ray;
//! use glam::Vec3;
//! let ray = Ray::new(Vec3::ZERO, Vec3::new(0.0, 2.0, 0.0), 0.0, 10.0);
//! assert!(ray.is_valid());
//! assert_eq!(ray.at(1.5), Vec3::new(0.0, 3.0, 0.0));
//! assert!(!Ray::new(Vec3::ZERO, Vec3::ZERO, 0.0, 1.0).is_valid());
//! ```

use glam::Vec3;

/// A ray `origin + t * direction` for `t` in `[tmin, tmax]`, in `f32`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Where the ray starts (at `t = 0`).
    pub origin: Vec3,
    /// The direction (not necessarily unit length; `t` is measured in multiples of it).
    pub direction: Vec3,
    /// `1 / direction` per component (`±inf` where a component is `±0`), for the slab test.
    pub inv_direction: Vec3,
    /// The smallest parameter that counts as a hit.
    pub tmin: f32,
    /// The largest parameter that counts as a hit; closest-hit traversal shrinks it as hits are found.
    pub tmax: f32,
}

impl Ray {
    /// The ray from `origin` along `direction` over `[tmin, tmax]`; computes the inverse direction.
    pub fn new(origin: Vec3, direction: Vec3, tmin: f32, tmax: f32) -> Self {
        Self { origin, direction, inv_direction: direction.recip(), tmin, tmax }
    }

    /// The point at parameter `t`.
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.direction * t
    }

    /// True when traversal may run: finite origin, finite non-zero direction, `tmin <= tmax`.
    pub fn is_valid(&self) -> bool {
        self.origin.is_finite()
            && self.direction.is_finite()
            && self.direction != Vec3::ZERO
            && self.tmin <= self.tmax
            && !self.tmin.is_nan()
    }

    /// The same ray over `[tmin, tmax]`.
    pub fn with_interval(&self, tmin: f32, tmax: f32) -> Self {
        Self { tmin, tmax, ..*self }
    }
}
