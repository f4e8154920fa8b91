//! Signed-distance shapes in their own frame (place them with [`crate::Field::transformed`]):
//! negative inside, positive outside, exact Euclidean distances, hence 1-Lipschitz (Hart 1996).
//!
//! Sphere and box are centered at the origin; the torus and the cylinder have the y axis as axis;
//! the capsule is the set within `radius` of a segment; the plane is `normal · p = offset` with the
//! solid on the side opposite the normal.

use glam::{DVec2, DVec3};
use isotrace_geom::{Aabb, Point3, Vector3};

/// A signed-distance primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// The ball of this radius around the origin.
    Sphere {
        /// The radius.
        radius: f64,
    },
    /// The box [−h, h].
    Box {
        /// Half the edge lengths h.
        half_extents: Vector3,
    },
    /// The box [−h, h] with its edges and corners rounded by `rounding` (≤ every half extent).
    RoundBox {
        /// Half the edge lengths h of the whole box.
        half_extents: Vector3,
        /// The rounding radius.
        rounding: f64,
    },
    /// The torus around the y axis: a tube of radius `minor` around the circle of radius `major`
    /// in the xz plane.
    Torus {
        /// The radius of the center circle.
        major: f64,
        /// The radius of the tube.
        minor: f64,
    },
    /// The capped cylinder along the y axis, |y| ≤ half_height, x² + z² ≤ radius².
    Cylinder {
        /// The radius.
        radius: f64,
        /// Half the height.
        half_height: f64,
    },
    /// The points within `radius` of the segment from `start` to `end`.
    Capsule {
        /// One end of the segment.
        start: Point3,
        /// The other end.
        end: Point3,
        /// The radius.
        radius: f64,
    },
    /// The half-space `normal · p ≤ offset` (normal of unit length).
    Plane {
        /// The outward unit normal.
        normal: Vector3,
        /// The plane's signed distance from the origin along the normal.
        offset: f64,
    },
}

/// The signed distance of a 2D box of half size `h` and its gradient.
#[inline(always)]
fn box2(p: DVec2, h: DVec2) -> (f64, DVec2) {
    let q = p.abs() - h;
    let outside = q.max(DVec2::ZERO);
    let len = outside.length();
    let inside = q.x.max(q.y).min(0.0);
    let grad = if len > 0.0 {
        outside / len * p.signum()
    } else if q.x > q.y {
        DVec2::new(p.x.signum(), 0.0)
    } else {
        DVec2::new(0.0, p.y.signum())
    };
    (len + inside, grad)
}

/// The signed distance of a 3D box of half size `h` and its gradient.
#[inline(always)]
fn box3(p: DVec3, h: DVec3) -> (f64, DVec3) {
    let q = p.abs() - h;
    let outside = q.max(DVec3::ZERO);
    let len = outside.length();
    let m = q.max_element();
    let grad = if len > 0.0 {
        outside / len * p.signum()
    } else if q.x == m {
        DVec3::new(p.x.signum(), 0.0, 0.0)
    } else if q.y == m {
        DVec3::new(0.0, p.y.signum(), 0.0)
    } else {
        DVec3::new(0.0, 0.0, p.z.signum())
    };
    (len + m.min(0.0), grad)
}

/// `v / |v|`, or `fallback` for a zero vector.
#[inline(always)]
fn unit_or(v: DVec3, fallback: DVec3) -> DVec3 {
    let l = v.length();
    if l > 0.0 { v / l } else { fallback }
}

impl Shape {
    /// The signed distance at `p` (the gradient's arithmetic, inlined and unused, is dropped by the
    /// compiler).
    #[inline]
    pub fn value(&self, p: Point3) -> f64 {
        self.value_and_gradient(p).0
    }

    /// The signed distance and its gradient (unit length almost everywhere) at `p`.
    #[inline(always)]
    pub fn value_and_gradient(&self, p: Point3) -> (f64, Vector3) {
        match *self {
            Shape::Sphere { radius } => (p.length() - radius, unit_or(p, DVec3::Y)),
            Shape::Box { half_extents } => box3(p, half_extents),
            Shape::RoundBox { half_extents, rounding } => {
                let (d, g) = box3(p, half_extents - DVec3::splat(rounding));
                (d - rounding, g)
            }
            Shape::Torus { major, minor } => {
                let ring = DVec2::new(p.x, p.z);
                let rl = ring.length();
                let q = DVec2::new(rl - major, p.y);
                let ql = q.length();
                let dir = if rl > 0.0 { ring / rl } else { DVec2::X };
                let g = if ql > 0.0 { q / ql } else { DVec2::X };
                (ql - minor, DVec3::new(dir.x * g.x, g.y, dir.y * g.x))
            }
            Shape::Cylinder { radius, half_height } => {
                let ring = DVec2::new(p.x, p.z);
                let rl = ring.length();
                let (d, g) = box2(DVec2::new(rl, p.y), DVec2::new(radius, half_height));
                let dir = if rl > 0.0 { ring / rl } else { DVec2::X };
                (d, DVec3::new(dir.x * g.x, g.y, dir.y * g.x))
            }
            Shape::Capsule { start, end, radius } => {
                let ab = end - start;
                let len2 = ab.length_squared();
                let t = if len2 > 0.0 { ((p - start).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
                let d = p - (start + ab * t);
                (d.length() - radius, unit_or(d, DVec3::Y))
            }
            Shape::Plane { normal, offset } => (normal.dot(p) - offset, normal),
        }
    }

    /// The shape's bounding box (all space for a plane: a half-space is unbounded).
    pub fn bounds(&self) -> Aabb {
        match *self {
            Shape::Sphere { radius } => Aabb::around(DVec3::ZERO, radius),
            Shape::Box { half_extents } | Shape::RoundBox { half_extents, .. } => {
                Aabb::new(-half_extents, half_extents)
            }
            Shape::Torus { major, minor } => {
                let r = major + minor;
                Aabb::new(DVec3::new(-r, -minor, -r), DVec3::new(r, minor, r))
            }
            Shape::Cylinder { radius, half_height } => {
                Aabb::new(DVec3::new(-radius, -half_height, -radius), DVec3::new(radius, half_height, radius))
            }
            Shape::Capsule { start, end, radius } => Aabb::new(start.min(end), start.max(end)).expanded(radius),
            Shape::Plane { .. } => Aabb::EVERYTHING,
        }
    }

    /// Checks the numbers: finite, positive sizes, the rounding within the box, a unit normal. The
    /// messages name the numbers as the scene format and the Python API do: a box's full `size`,
    /// a cylinder's full `height`.
    pub fn validate(&self) -> Result<(), String> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} must be a positive finite number, got {v}"))
            }
        };
        let positive3 = |name: &str, v: DVec3| {
            if v.is_finite() && v.min_element() > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} must be three positive finite numbers, got [{}, {}, {}]", v.x, v.y, v.z))
            }
        };
        match *self {
            Shape::Sphere { radius } => positive("radius", radius),
            Shape::Box { half_extents } => positive3("size", 2.0 * half_extents),
            Shape::RoundBox { half_extents, rounding } => {
                positive3("size", 2.0 * half_extents)?;
                positive("rounding", rounding)?;
                if rounding > half_extents.min_element() {
                    return Err(format!(
                        "rounding {rounding} is larger than half the smallest side ({})",
                        half_extents.min_element()
                    ));
                }
                Ok(())
            }
            Shape::Torus { major, minor } => {
                positive("major_radius", major)?;
                positive("minor_radius", minor)
            }
            Shape::Cylinder { radius, half_height } => {
                positive("radius", radius)?;
                positive("height", 2.0 * half_height)
            }
            Shape::Capsule { start, end, radius } => {
                if !(start.is_finite() && end.is_finite()) {
                    return Err(format!(
                        "start and end must be three finite numbers each, got {:?} and {:?}",
                        start.to_array(),
                        end.to_array()
                    ));
                }
                positive("radius", radius)
            }
            Shape::Plane { normal, offset } => {
                if !(normal.is_finite() && offset.is_finite()) {
                    return Err(format!(
                        "normal and offset must be finite numbers, got {:?} and {offset}",
                        normal.to_array()
                    ));
                }
                if (normal.length() - 1.0).abs() > 1e-9 {
                    return Err("plane normal must have unit length".into());
                }
                Ok(())
            }
        }
    }
}
