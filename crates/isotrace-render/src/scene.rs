//! A renderable scene: objects (a shape, a material, and an emitted radiance for area lights) and a
//! camera, with the queries the integrators make: the nearest hit, occlusion between two points,
//! and light sampling with its density.
//!
//! A scene of a few objects is tested object by object; above [`BVH_THRESHOLD`] objects their
//! boxes go under the 8-wide BVH of `isotrace-accel`. Secondary rays start off the surface by the
//! method of Wächter and Binder (*Ray Tracing Gems*, ch. 6, 2019): the origin moved along the normal
//! by a fixed number of units in the last place of each coordinate (a small absolute step near the
//! world's origin), which no rounding of the hit point can undo and which needs no scene-dependent
//! epsilon.

use crate::RenderError;
use crate::material::Material;
use crate::shape::Shape;
use glam::{Vec2, Vec3};
use isotrace_accel::bvh::{Quality, WideBvh};
use isotrace_accel::{Accelerator, Ray};
use isotrace_geom::Aabb;

/// Above this many objects a scene's objects go under a BVH.
pub const BVH_THRESHOLD: usize = 8;

/// One object of a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Object {
    /// Its shape.
    pub shape: Shape,
    /// Its material.
    pub material: Material,
    /// The radiance it emits from the front of its surface (the side its normal points to), if
    /// it is an area light.
    pub emission: Option<Vec3>,
}

/// A ray's hit on a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceHit {
    /// The ray parameter.
    pub t: f32,
    /// The hit point.
    pub point: Vec3,
    /// The unit geometric normal (the shape's outward side).
    pub normal: Vec3,
    /// The index of the object hit.
    pub object: u32,
}

/// A point sampled on a light, seen from a receiving point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// The point on the light.
    pub point: Vec3,
    /// The light's unit normal there.
    pub normal: Vec3,
    /// The unit direction from the receiver to the point.
    pub direction: Vec3,
    /// The distance from the receiver.
    pub distance: f32,
    /// The radiance arriving from the point (toward the receiver).
    pub radiance: Vec3,
    /// The density of the sample per solid angle at the receiver, the choice of light included.
    pub pdf: f32,
}

/// Objects and a camera.
#[derive(Clone, Debug)]
pub struct Scene {
    objects: Vec<Object>,
    lights: Vec<u32>,
    /// The camera.
    pub camera: crate::Camera,
    bvh: Option<WideBvh>,
}

/// The ray origin a fixed number of float steps off `point` along `normal` (the side to leave to).
#[inline]
pub fn offset_origin(point: Vec3, normal: Vec3) -> Vec3 {
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 256.0;
    let step = |p: f32, n: f32| {
        if p.abs() < ORIGIN {
            return p + FLOAT_SCALE * n;
        }
        let of = (INT_SCALE * n) as i32;
        f32::from_bits((p.to_bits() as i32).wrapping_add(if p < 0.0 { -of } else { of }) as u32)
    };
    Vec3::new(step(point.x, normal.x), step(point.y, normal.y), step(point.z, normal.z))
}

fn check_color(c: Vec3, what: &str, object: usize, upper: Option<f32>) -> Result<(), RenderError> {
    let fine = c.is_finite() && c.min_element() >= 0.0 && upper.is_none_or(|u| c.max_element() <= u);
    if fine {
        Ok(())
    } else {
        let range = if upper.is_some() { "in [0, 1]" } else { "finite and >= 0" };
        Err(RenderError::Material(format!("object {object}: its {what} must be {range} in each channel, got {c}")))
    }
}

impl Scene {
    /// A scene of `objects` seen by `camera`; refuses reflectances outside `[0, 1]`, negative or
    /// non-finite emission, an index of refraction that is not a positive number, and a bad camera.
    pub fn new(objects: Vec<Object>, camera: crate::Camera) -> Result<Scene, RenderError> {
        camera.check()?;
        for (k, o) in objects.iter().enumerate() {
            match o.material {
                Material::Diffuse { reflectance } | Material::Mirror { reflectance } => {
                    check_color(reflectance, "reflectance", k, Some(1.0))?
                }
                Material::Dielectric { ior } => {
                    if !(ior > 0.0 && ior.is_finite()) {
                        return Err(RenderError::Material(format!("object {k}: the index of refraction must be > 0, got {ior}")));
                    }
                }
            }
            if let Some(e) = o.emission {
                check_color(e, "emitted radiance", k, None)?;
            }
        }
        let lights = (0..objects.len() as u32).filter(|&k| objects[k as usize].emission.is_some_and(|e| e != Vec3::ZERO)).collect();
        let bvh = if objects.len() > BVH_THRESHOLD {
            let bounds: Vec<Aabb> = objects.iter().map(|o| o.shape.bounds()).collect();
            let centroids: Vec<_> = bounds.iter().map(|b| b.center()).collect();
            Some(WideBvh::build(&bounds, &centroids, Quality::Medium.into()).map_err(|e| RenderError::Shape(e.to_string()))?)
        } else {
            None
        };
        Ok(Scene { objects, lights, camera, bvh })
    }

    /// The objects.
    pub fn objects(&self) -> &[Object] {
        &self.objects
    }

    /// The indices of the objects that emit light.
    pub fn lights(&self) -> &[u32] {
        &self.lights
    }

    /// The nearest hit with `t` in `(tmin, tmax]`.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        let (object, hit) = match &self.bvh {
            Some(bvh) => {
                let h = bvh.closest_hit(ray, |k, r| self.objects[k as usize].shape.intersect(r).map(|h| h.t))?;
                let shrunk = Ray { tmax: h.t, ..*ray };
                (h.primitive, self.objects[h.primitive as usize].shape.intersect(&shrunk)?)
            }
            None => {
                let mut best = None;
                let mut r = *ray;
                for (k, o) in self.objects.iter().enumerate() {
                    if let Some(h) = o.shape.intersect(&r) {
                        r.tmax = h.t;
                        best = Some((k as u32, h));
                    }
                }
                best?
            }
        };
        Some(SurfaceHit { t: hit.t, point: ray.origin + hit.t * ray.direction, normal: hit.normal, object })
    }

    /// Whether anything lies on the ray within `(tmin, tmax]`.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        match &self.bvh {
            Some(bvh) => bvh.any_hit(ray, |k, r| self.objects[k as usize].shape.intersect(r).map(|h| h.t)).is_some(),
            None => self.objects.iter().any(|o| o.shape.intersect(ray).is_some()),
        }
    }

    /// Whether the segment between two surface points (each with the normal of the side it is
    /// seen from) is clear of everything else.
    #[inline]
    pub fn visible(&self, from: Vec3, from_normal: Vec3, to: Vec3, to_normal: Vec3) -> bool {
        let (a, b) = (offset_origin(from, from_normal), offset_origin(to, to_normal));
        !self.occluded(&Ray::with_range(a, b - a, 0.0, 1.0 - 1e-4))
    }

    /// A point on a light seen from `from`: a light chosen uniformly by `u[0]`, a point on it
    /// uniformly by area from `u[1..4]`; `None` when the point faces away.
    #[inline]
    pub fn sample_light(&self, from: Vec3, u: [f32; 4]) -> Option<LightSample> {
        let count = self.lights.len();
        if count == 0 {
            return None;
        }
        let k = ((u[0] * count as f32) as usize).min(count - 1);
        let object = &self.objects[self.lights[k] as usize];
        let p = object.shape.sample(Vec2::new(u[1], u[2]), u[3]);
        let to = p.point - from;
        let distance2 = to.length_squared();
        let distance = distance2.sqrt();
        let direction = to / distance;
        let cos_light = -p.normal.dot(direction);
        if !(cos_light > 0.0 && distance > 0.0) {
            return None;
        }
        let pdf = distance2 / (cos_light * object.shape.area() * count as f32);
        Some(LightSample { point: p.point, normal: p.normal, direction, distance, radiance: object.emission?, pdf })
    }

    /// The density per solid angle with which [`Scene::sample_light`] from `from` picks the point
    /// `hit` on the light `hit.object` (0 if it faces away or does not emit).
    #[inline]
    pub fn light_pdf(&self, from: Vec3, hit: &SurfaceHit) -> f32 {
        let object = &self.objects[hit.object as usize];
        if object.emission.is_none() {
            return 0.0;
        }
        let to = hit.point - from;
        let distance2 = to.length_squared();
        let cos_light = -hit.normal.dot(to / distance2.sqrt());
        if cos_light <= 0.0 {
            return 0.0;
        }
        distance2 / (cos_light * object.shape.area() * self.lights.len() as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::Sphere;

    #[test]
    fn offset_origins_leave_the_surface_at_any_scale() {
        for scale in [1e-3f32, 1.0, 1e3, 1e5] {
            let p = Vec3::new(0.7, -0.3, 0.2) * scale;
            let n = Vec3::new(0.0, 1.0, 0.0);
            let q = offset_origin(p, n);
            assert!(q.y > p.y && q.x == p.x && q.z == p.z, "{scale}");
            // a few float steps, not a fixed distance
            assert!(q.y - p.y < 1e-3 * scale.max(1.0));
        }
    }

    #[test]
    fn many_objects_go_under_a_bvh_and_answer_as_one_by_one() {
        let camera = crate::Camera::look_at(Vec3::new(0.0, 0.0, 10.0), Vec3::ZERO, Vec3::Y, 40.0, crate::FovAxis::X).unwrap();
        let white = Material::Diffuse { reflectance: Vec3::splat(0.5) };
        let objects: Vec<Object> = (0..30)
            .map(|i| Object {
                shape: Shape::Sphere(Sphere::new(Vec3::new((i % 6) as f32 - 2.5, (i / 6) as f32 - 2.0, 0.0), 0.4).unwrap()),
                material: white,
                emission: None,
            })
            .collect();
        let with = Scene::new(objects.clone(), camera).unwrap();
        assert!(with.bvh.is_some());
        let without = Scene { bvh: None, ..with.clone() };
        for i in 0..400 {
            let x = (i % 20) as f32 * 0.35 - 3.5;
            let y = (i / 20) as f32 * 0.3 - 3.0;
            let ray = Ray::new(Vec3::new(x, y, 10.0), Vec3::new(0.01 * x, 0.0, -1.0));
            assert_eq!(with.intersect(&ray), without.intersect(&ray), "{i}");
            assert_eq!(with.occluded(&ray), without.occluded(&ray));
        }
    }

    #[test]
    fn bad_materials_are_refused_with_the_object_named() {
        let camera = crate::Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, 40.0, crate::FovAxis::X).unwrap();
        let sphere = Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0).unwrap());
        let bad = Object { shape: sphere, material: Material::Diffuse { reflectance: Vec3::new(1.2, 0.0, 0.0) }, emission: None };
        let ok = Object { material: Material::Diffuse { reflectance: Vec3::splat(0.5) }, ..bad };
        let err = Scene::new(vec![ok, bad], camera).unwrap_err().to_string();
        assert!(err.contains("object 1") && err.contains("reflectance"), "{err}");
        let nan = Object { emission: Some(Vec3::new(f32::NAN, 0.0, 0.0)), ..ok };
        assert!(Scene::new(vec![nan], camera).is_err());
        let glass = Object { material: Material::Dielectric { ior: -1.0 }, ..ok };
        assert!(Scene::new(vec![glass], camera).is_err());
    }
}
