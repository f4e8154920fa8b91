//! The perspective pinhole camera: an eye, a point it looks at, an up direction and a vertical field
//! of view; and [`Camera::framing`], which places one so that a box fills the picture.
//!
//! Camera space is right-handed: x to the right, y up, and the camera looks down −z, so a point's
//! depth in front of the camera is −z.

use crate::RasterError;
use glam::Vec3;
use isotrace_geom::Aabb;

/// A perspective pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Where the eye is.
    pub eye: Vec3,
    /// The point at the center of the picture.
    pub target: Vec3,
    /// Which way is up (need not be perpendicular to the view; must not be along it).
    pub up: Vec3,
    /// The vertical field of view, in degrees, in (0, 180).
    pub vertical_fov_degrees: f32,
    /// The distance of the near clipping plane, > 0: nearer surfaces are cut away.
    pub near: f32,
}

/// The share of the picture's half-width and half-height that [`Camera::framing`] fills.
const FRAMING_FILL: f32 = 0.92;

impl Camera {
    /// The direction, from the target toward the eye, that the preview uses: in front (+z), a
    /// little to the right and above, so that depth reads in the shading.
    pub const DEFAULT_DIRECTION: Vec3 = Vec3::new(0.35, 0.4, 1.0);

    /// A camera at `eye` looking at `target`, with a near plane at 1/1000 of their distance.
    pub fn look_at(eye: Vec3, target: Vec3, up: Vec3, vertical_fov_degrees: f32) -> Result<Camera, RasterError> {
        let near = 1e-3 * eye.distance(target);
        let camera = Camera { eye, target, up, vertical_fov_degrees, near };
        camera.basis()?;
        Ok(camera)
    }

    /// A camera looking at the center of `bounds` from `direction` (from the box toward the eye;
    /// any length), with y up (z up when `direction` is nearly vertical), far enough that every
    /// corner of the box lies inside a picture of width / height `aspect`, the nearest corner to the
    /// picture's edge at 92% of the way from the center. The box must be finite and not empty.
    pub fn framing(
        bounds: &Aabb,
        direction: Vec3,
        aspect: f32,
        vertical_fov_degrees: f32,
    ) -> Result<Camera, RasterError> {
        if bounds.is_empty() || !bounds.is_finite() {
            return Err(RasterError::Bounds);
        }
        if !(aspect.is_finite() && aspect > 0.0) {
            return Err(RasterError::Camera(format!("the aspect ratio must be a positive number, got {aspect}")));
        }
        let back = direction.normalize_or_zero();
        if back == Vec3::ZERO || !back.is_finite() {
            return Err(RasterError::Camera(format!("the view direction must be a nonzero vector, got {direction}")));
        }
        check_fov(vertical_fov_degrees)?;
        let up = if back.y.abs() > 0.99 { Vec3::Z } else { Vec3::Y };
        let right = up.cross(back).normalize();
        let true_up = back.cross(right);
        let tan_y = (0.5 * vertical_fov_degrees.to_radians()).tan() * FRAMING_FILL;
        let tan_x = tan_y * aspect;
        let center = bounds.center().as_vec3();
        // corner k at (x, y, z) in camera axes relative to the center is inside the picture when
        // the eye, at distance d, has |x| ≤ tan_x (d − z) and |y| ≤ tan_y (d − z)
        let mut distance = 0.0f32;
        let mut nearest = f32::NEG_INFINITY;
        for corner in bounds.corners() {
            let q = corner.as_vec3() - center;
            let (x, y, z) = (q.dot(right), q.dot(true_up), q.dot(back));
            distance = distance.max(z + x.abs() / tan_x).max(z + y.abs() / tan_y);
            nearest = nearest.max(z);
        }
        // a box that is a single point still needs a camera some way off
        let distance = distance.max(nearest + 1e-3 * bounds.diagonal().max(1e-6) as f32).max(1e-6);
        let eye = center + back * distance;
        let near = 0.5 * (distance - nearest).max(1e-3 * distance);
        let camera = Camera { eye, target: center, up, vertical_fov_degrees, near };
        camera.basis()?;
        Ok(camera)
    }

    /// The camera's right, up and back (toward the eye) unit vectors, after checking it.
    pub(crate) fn basis(&self) -> Result<[Vec3; 3], RasterError> {
        let finite = self.eye.is_finite() && self.target.is_finite() && self.up.is_finite();
        if !finite {
            return Err(RasterError::Camera("eye, target and up must be finite".into()));
        }
        check_fov(self.vertical_fov_degrees)?;
        if !(self.near.is_finite() && self.near > 0.0) {
            return Err(RasterError::Camera(format!(
                "the near plane must be at a positive distance, got {}",
                self.near
            )));
        }
        let back = (self.eye - self.target).normalize_or_zero();
        if back == Vec3::ZERO {
            return Err(RasterError::Camera("the eye is on the target".into()));
        }
        let right = self.up.cross(back).normalize_or_zero();
        if right == Vec3::ZERO {
            return Err(RasterError::Camera("up must not point along the view".into()));
        }
        Ok([right, back.cross(right), back])
    }

    /// Where `p` lands in a picture of `width` × `height` pixels: (x, y) in pixels from the top-left
    /// corner (pixel (i, j) covers [i, i + 1) × [j, j + 1)) and the depth in front of the eye;
    /// `None` for points at or behind the eye, or for a bad camera.
    pub fn project(&self, p: Vec3, width: u32, height: u32) -> Option<(f32, f32, f32)> {
        let [right, up, back] = self.basis().ok()?;
        let q = p - self.eye;
        let depth = -q.dot(back);
        if depth <= 0.0 {
            return None;
        }
        let focal = self.focal_length(height as f32);
        Some((
            0.5 * width as f32 + focal * q.dot(right) / depth,
            0.5 * height as f32 - focal * q.dot(up) / depth,
            depth,
        ))
    }

    /// The distance, in pixels, from the eye to a picture `height` pixels high.
    pub(crate) fn focal_length(&self, height: f32) -> f32 {
        0.5 * height / (0.5 * self.vertical_fov_degrees.to_radians()).tan()
    }
}

fn check_fov(degrees: f32) -> Result<(), RasterError> {
    if degrees > 0.0 && degrees < 180.0 {
        Ok(())
    } else {
        Err(RasterError::Camera(format!("the vertical field of view must be in (0°, 180°), got {degrees}°")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use isotrace_geom::Point3;

    #[test]
    fn framing_puts_every_corner_inside_and_one_near_the_edge() {
        let bounds = Aabb::new(Point3::new(-2.8, -1.9, -1.3), Point3::new(2.8, 1.9, 1.3));
        let (width, height) = (320, 240);
        let camera = Camera::framing(&bounds, Camera::DEFAULT_DIRECTION, 320.0 / 240.0, 35.0).unwrap();
        let mut closest_to_edge = f32::INFINITY;
        for corner in bounds.corners() {
            let (x, y, depth) = camera.project(corner.as_vec3(), width, height).unwrap();
            assert!(depth > camera.near);
            assert!((0.0..=320.0).contains(&x) && (0.0..=240.0).contains(&y), "{corner} at {x}, {y}");
            closest_to_edge = closest_to_edge.min(x).min(320.0 - x).min(y).min(240.0 - y);
        }
        // 92% fill leaves 4% of a side between the nearest corner and the edge
        assert!(closest_to_edge < 0.05 * 320.0 && closest_to_edge > 0.0, "{closest_to_edge}");
        // the target is in the middle
        let (x, y, _) = camera.project(camera.target, width, height).unwrap();
        assert!((x - 160.0).abs() < 1e-3 && (y - 120.0).abs() < 1e-3);
    }

    #[test]
    fn bad_cameras_are_errors() {
        let unit = Aabb::new(Point3::ZERO, Point3::ONE);
        assert!(matches!(Camera::framing(&Aabb::EMPTY, Vec3::Z, 1.0, 35.0), Err(RasterError::Bounds)));
        assert!(matches!(Camera::framing(&unit, Vec3::ZERO, 1.0, 35.0), Err(RasterError::Camera(_))));
        assert!(matches!(Camera::framing(&unit, Vec3::Z, 0.0, 35.0), Err(RasterError::Camera(_))));
        assert!(matches!(Camera::framing(&unit, Vec3::Z, 1.0, 180.0), Err(RasterError::Camera(_))));
        assert!(Camera::look_at(Vec3::ONE, Vec3::ONE, Vec3::Y, 35.0).is_err());
        assert!(Camera::look_at(Vec3::Y, Vec3::ZERO, Vec3::Y, 35.0).is_err());
        assert!(Camera::look_at(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::ZERO, Vec3::Y, 35.0).is_err());
        // looking straight down uses z as up
        let top = Camera::framing(&unit, Vec3::Y, 1.0, 35.0).unwrap();
        assert!(top.project(Vec3::splat(0.5), 10, 10).is_some());
        // a box that is one point still gets a camera
        assert!(Camera::framing(&Aabb::new(Point3::ONE, Point3::ONE), Vec3::Z, 1.0, 35.0).is_ok());
    }
}
