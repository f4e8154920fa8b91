//! The perspective pinhole camera in Mitsuba 3's convention, so that its scenes (the Cornell box of
//! `mitsuba.cornell_box()`) come over with their matrices as they are.
//!
//! Camera space looks along `+z` with `+y` up and `+x` toward the image's left (a right-handed frame
//! seen from behind); `to_world` maps it to the world. The field of view spans the image's width,
//! height, or its smaller or larger side ([`FovAxis`]). A film position `(x, y)` in pixels, with `y`
//! down from the top row, becomes the ray through that point of the image plane.

use crate::RenderError;
use glam::{Affine3A, Vec2, Vec3, Vec3A};
use isotrace_geom::Ray;

/// Which side of the image the field of view spans.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    /// The width.
    X,
    /// The height.
    Y,
    /// The shorter side (Mitsuba's default).
    Smaller,
    /// The longer side.
    Larger,
}

/// A perspective pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Camera space to world space (see the module page for camera space).
    pub to_world: Affine3A,
    /// The field of view in degrees, in `(0, 180)`.
    pub fov_degrees: f32,
    /// The side of the image it spans.
    pub fov_axis: FovAxis,
    /// Surfaces nearer than this to the eye are not seen.
    pub near_clip: f32,
}

impl Camera {
    /// A camera at `eye` looking at `target`, `up` roughly up in the image (Mitsuba's `look_at`).
    pub fn look_at(
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        fov_degrees: f32,
        fov_axis: FovAxis,
    ) -> Result<Camera, RenderError> {
        let dir = (target - eye).normalize_or_zero();
        let left = up.cross(dir).normalize_or_zero();
        if dir == Vec3::ZERO || left == Vec3::ZERO || !eye.is_finite() || !target.is_finite() {
            return Err(RenderError::Camera(format!(
                "look_at needs finite points apart and an up vector not along the view: eye {eye}, target {target}, up {up}"
            )));
        }
        let new_up = dir.cross(left);
        let to_world = Affine3A::from_cols(left.into(), new_up.into(), dir.into(), eye.into());
        let camera = Camera { to_world, fov_degrees, fov_axis, near_clip: 1e-3 };
        camera.check()?;
        Ok(camera)
    }

    /// Refuses a field of view outside `(0, 180)`, a negative or non-finite near clip, and a
    /// `to_world` that is not finite or not invertible.
    pub fn check(&self) -> Result<(), RenderError> {
        if !(self.fov_degrees > 0.0 && self.fov_degrees < 180.0) {
            return Err(RenderError::Camera(format!(
                "the field of view must be in (0, 180) degrees, got {}",
                self.fov_degrees
            )));
        }
        if !(self.near_clip >= 0.0 && self.near_clip.is_finite()) {
            return Err(RenderError::Camera(format!(
                "the near clip must be a finite distance >= 0, got {}",
                self.near_clip
            )));
        }
        let det = self.to_world.matrix3.determinant();
        if !self.to_world.is_finite() || det == 0.0 || !det.is_finite() {
            return Err(RenderError::Camera("the camera's to_world matrix must be finite and invertible".into()));
        }
        Ok(())
    }

    /// The tangent of half the field of view across the image's width, for a `width` × `height` film.
    pub fn tan_half_x(&self, width: u32, height: u32) -> f32 {
        let aspect = width as f32 / height as f32;
        let t = (self.fov_degrees.to_radians() / 2.0).tan();
        let spans_x = match self.fov_axis {
            FovAxis::X => true,
            FovAxis::Y => false,
            FovAxis::Smaller => width <= height,
            FovAxis::Larger => width >= height,
        };
        if spans_x { t } else { t * aspect }
    }

    /// The ray through the film position `film` (pixels, from the top left corner) of a
    /// `width` × `height` film, with a unit direction, starting at the near clip.
    #[inline(always)]
    pub fn ray(&self, film: Vec2, width: u32, height: u32) -> Ray {
        self.film(width, height).ray(film)
    }

    /// The camera for a `width` × `height` film, its field of view's tangents computed once, for
    /// many rays ([`FilmCamera::ray`]).
    #[inline(always)]
    pub fn film(&self, width: u32, height: u32) -> FilmCamera<'_> {
        let tan_x = self.tan_half_x(width, height);
        let tan_y = tan_x * height as f32 / width as f32;
        FilmCamera { camera: self, size: Vec2::new(width as f32, height as f32), tan_x, tan_y }
    }
}

/// A [`Camera`] with a film size: the tangents of its field of view computed once.
#[derive(Clone, Copy, Debug)]
pub struct FilmCamera<'a> {
    camera: &'a Camera,
    size: Vec2,
    tan_x: f32,
    tan_y: f32,
}

impl FilmCamera<'_> {
    /// The ray through the film position `film` (pixels, from the top left corner), with a unit
    /// direction, starting at the near clip.
    #[inline(always)]
    pub fn ray(&self, film: Vec2) -> Ray {
        let s = film / self.size;
        let local = Vec3A::new((1.0 - 2.0 * s.x) * self.tan_x, (1.0 - 2.0 * s.y) * self.tan_y, 1.0);
        let world = self.camera.to_world.transform_vector3a(local);
        let length = world.length();
        let direction = Vec3::from(world / length);
        let origin = Vec3::from(self.camera.to_world.translation);
        // the near clip is a plane at camera-space z = near_clip
        let tmin = self.camera.near_clip * length / local.z;
        Ray::with_range(origin, direction, tmin, f32::INFINITY)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_center_ray_looks_at_the_target_and_left_is_plus_x() {
        let c = Camera::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 40.0, FovAxis::Smaller).unwrap();
        let r = c.ray(Vec2::new(50.0, 50.0), 100, 100);
        assert!((r.direction - -Vec3::Z).length() < 1e-6);
        // the image's left column looks toward world -x here (camera +x is the world's -x)
        let left = c.ray(Vec2::new(0.0, 50.0), 100, 100);
        assert!(left.direction.x < 0.0);
        let top = c.ray(Vec2::new(50.0, 0.0), 100, 100);
        assert!(top.direction.y > 0.0);
        // the field of view spans the width of a square image
        let angle = left.direction.angle_between(c.ray(Vec2::new(100.0, 50.0), 100, 100).direction);
        assert!((angle.to_degrees() - 40.0).abs() < 1e-3);
    }

    #[test]
    fn the_smaller_axis_holds_the_field_of_view() {
        let c = Camera::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 30.0, FovAxis::Smaller).unwrap();
        // a wide image: the height spans 30 degrees
        let (w, h) = (200, 100);
        let angle =
            c.ray(Vec2::new(100.0, 0.0), w, h).direction.angle_between(c.ray(Vec2::new(100.0, 100.0), w, h).direction);
        assert!((angle.to_degrees() - 30.0).abs() < 1e-3);
    }

    #[test]
    fn bad_cameras_are_refused() {
        assert!(Camera::look_at(Vec3::ZERO, Vec3::ZERO, Vec3::Y, 40.0, FovAxis::X).is_err());
        assert!(Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Z, 40.0, FovAxis::X).is_err());
        assert!(Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, 180.0, FovAxis::X).is_err());
        assert!(Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, f32::NAN, FovAxis::X).is_err());
    }
}
