//! The world a render traces (the renderer's scene, as against a scene file): objects (a shape, a
//! material, and an emitted radiance for area lights) and a camera, with the queries the
//! integrators make: the nearest hit, occlusion between two points, and light sampling with its
//! density.
//!
//! A world of a few objects goes to the small-scene intersector ([`flat`]); above
//! [`BVH_THRESHOLD`] objects their boxes go under the 8-wide BVH of `isotrace-accel`. Secondary rays
//! start off the surface by the method of Wächter and Binder (*Ray Tracing Gems*, ch. 6, 2019): the
//! origin moved along the normal by a fixed number of units in the last place of each coordinate (a
//! small absolute step near the world's origin), which no rounding of the hit point can undo and
//! which needs no scene-dependent epsilon.

use crate::RenderError;
use crate::material::Material;
use crate::shape::{Shape, ShapeHit};
use glam::{Vec2, Vec3};
use isotrace_accel::bvh::{Quality, WideBvh};
use isotrace_accel::{Accelerator, Ray};
use isotrace_geom::Aabb;

mod flat;

pub(crate) use flat::{BoxGroup, QuadGroup};
use flat::{Flat, nearest_lane};

/// Above this many objects a scene's objects go under a BVH.
pub const BVH_THRESHOLD: usize = 8;

/// One object of a scene.
#[derive(Clone, Debug, PartialEq)]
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

/// Objects and a camera: what the integrators trace (a scene file's `[render]` section makes one).
#[derive(Clone, Debug)]
pub struct World {
    objects: Vec<Object>,
    lights: Vec<u32>,
    /// The camera.
    pub camera: crate::Camera,
    bvh: Option<WideBvh>,
    flat: Flat,
}

/// Within this distance of 0 a coordinate of [`offset_origin`] moves by a fixed step.
pub(crate) const ORIGIN: f32 = 1.0 / 32.0;
/// The fixed step near the origin, per unit of the normal.
pub(crate) const FLOAT_SCALE: f32 = 1.0 / 65536.0;
/// The units in the last place of a coordinate away from the origin, per unit of the normal.
pub(crate) const INT_SCALE: f32 = 256.0;

/// The ray origin a fixed number of float steps off `point` along `normal` (the side to leave to).
#[inline(always)]
pub(crate) fn offset_origin(point: Vec3, normal: Vec3) -> Vec3 {
    let step = |p: f32, n: f32| {
        if p.abs() < ORIGIN {
            return p + FLOAT_SCALE * n;
        }
        let of = (INT_SCALE * n) as i32;
        f32::from_bits((p.to_bits() as i32).wrapping_add(if p < 0.0 { -of } else { of }) as u32)
    };
    Vec3::new(step(point.x, normal.x), step(point.y, normal.y), step(point.z, normal.z))
}

/// How many of its largest secondary-ray offset a scene must be across ([`World::new`]).
pub const MIN_SCENE_OFFSETS: f32 = 1000.0;

/// The spacing of `f32` values at magnitude `x` ≥ 0 (infinite beyond `f32`'s range).
fn f32_step(x: f32) -> f32 {
    if x.is_finite() && x < f32::MAX { f32::from_bits(x.to_bits() + 1) - x } else { f32::INFINITY }
}

/// Refuses a world of `objects` seen from `eye` that single precision cannot render right (see
/// [`World::new`]).
fn check_precision(objects: &[Object], eye: Vec3) -> Result<(), RenderError> {
    let bounds = objects.iter().fold(Aabb::EMPTY, |b, o| b.union(&o.shape.bounds()));
    if bounds.is_empty() || !bounds.is_finite() {
        return Ok(());
    }
    // primary rays start at the eye: their f32 rounding there moves them as much at the scene
    let magnitude = bounds.min.abs().max(bounds.max.abs()).max_element().max(eye.abs().max_element().into()) as f32;
    let step = f32_step(magnitude);
    let offset = FLOAT_SCALE.max(INT_SCALE * step);
    let size = bounds.diagonal() as f32;
    if size >= MIN_SCENE_OFFSETS * offset {
        return Ok(());
    }
    let fix = if INT_SCALE * step > FLOAT_SCALE {
        "move the scene nearer the origin (or make it larger)"
    } else {
        "scale the scene up"
    };
    Err(RenderError::Precision(format!(
        "the scene is {size:e} across and reaches {magnitude:e} from the origin (its objects or the camera), \
         where single precision (f32) \
         steps by {step:e}; the renderer moves each secondary ray off its surface by up to {offset:e} \
         ({INT_SCALE} such steps, or {FLOAT_SCALE:e} near the origin), and a scene must be at least \
         {MIN_SCENE_OFFSETS} offsets across ({:e}) for that to be invisible: {fix}",
        MIN_SCENE_OFFSETS * offset
    )))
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

impl World {
    /// A scene of `objects` seen by `camera`; refuses reflectances outside `[0, 1]`, negative or
    /// non-finite emission, an index of refraction that is not a positive number, and a bad camera.
    ///
    /// Also refuses ([`RenderError::Precision`]) a scene that the renderer's single precision
    /// would render wrong without a sign: one smaller across (the diagonal of its objects' box)
    /// than [`MIN_SCENE_OFFSETS`] times the largest offset of a secondary ray off its surface
    /// (256 `f32` steps at the largest coordinate of that box or of the camera's eye, or 1/65536
    /// near the origin; see the module page). A unit-size scene a million units from the origin (where 256 steps are 16
    /// units) rendered nearly black; a scene 10⁻⁶ across, all black (its secondary rays, and
    /// the camera's near clip of 10⁻³, passed over it). The smallest scene near the origin is
    /// thus 0.015 across; at 10⁶ from it, 16,000.
    pub fn new(objects: Vec<Object>, camera: crate::Camera) -> Result<World, RenderError> {
        camera.check()?;
        check_precision(&objects, Vec3::from(camera.to_world.translation))?;
        for (k, o) in objects.iter().enumerate() {
            match o.material {
                Material::Diffuse { reflectance } | Material::Mirror { reflectance } => {
                    check_color(reflectance, "reflectance", k, Some(1.0))?
                }
                Material::RoughConductor { reflectance, alpha } => {
                    check_color(reflectance, "reflectance", k, Some(1.0))?;
                    if !(alpha > 0.0 && alpha <= 1.0) {
                        return Err(RenderError::Material(format!(
                            "object {k}: the roughness must be in (0, 1], got {alpha}"
                        )));
                    }
                }
                Material::Dielectric { ior } => {
                    if !(ior > 0.0 && ior.is_finite()) {
                        return Err(RenderError::Material(format!(
                            "object {k}: the index of refraction must be > 0, got {ior}"
                        )));
                    }
                }
            }
            if let Some(e) = o.emission {
                check_color(e, "emitted radiance", k, None)?;
                if e != Vec3::ZERO && o.shape.area().is_none() {
                    return Err(RenderError::Material(format!(
                        "object {k}: an implicit surface (or a mesh without area) cannot be an area light: it cannot be sampled by area"
                    )));
                }
            }
        }
        let lights = (0..objects.len() as u32)
            .filter(|&k| objects[k as usize].emission.is_some_and(|e| e != Vec3::ZERO))
            .collect();
        let bvh = if objects.len() > BVH_THRESHOLD {
            let bounds: Vec<Aabb> = objects.iter().map(|o| o.shape.bounds()).collect();
            let centroids: Vec<_> = bounds.iter().map(|b| b.center()).collect();
            Some(
                WideBvh::build(&bounds, &centroids, Quality::Medium.into())
                    .map_err(|e| RenderError::Shape(e.to_string()))?,
            )
        } else {
            None
        };
        let flat = if bvh.is_none() { Flat::new(&objects) } else { Flat::default() };
        Ok(World { objects, lights, camera, bvh, flat })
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
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        let (object, hit) = match &self.bvh {
            Some(bvh) => {
                // the nearest hit so far with its normal, so that the winner is not tested again
                // (an implicit surface would be marched twice)
                let mut nearest: Option<(u32, ShapeHit)> = None;
                let h = bvh.closest_hit(ray, |k, r| {
                    let hit = self.objects[k as usize].shape.intersect(r)?;
                    if nearest.is_none_or(|(_, n)| hit.t < n.t) {
                        nearest = Some((k, hit));
                    }
                    Some(hit.t)
                })?;
                match nearest {
                    Some((k, hit)) if k == h.primitive && hit.t == h.t => (k, hit),
                    // (the traversal kept another hit at the same distance)
                    _ => (h.primitive, self.objects[h.primitive as usize].shape.intersect(&Ray { tmax: h.t, ..*ray })?),
                }
            }
            None => {
                let mut best: Option<(u32, ShapeHit)> = None;
                let mut tmax = ray.tmax;
                let (o, d) = (ray.origin.to_array(), ray.direction.to_array());
                for g in &self.flat.groups {
                    if let Some((lane, t)) = nearest_lane(&g.hits(o, d, ray.tmin, tmax)) {
                        tmax = t;
                        best = Some((g.object[lane], ShapeHit { t, normal: g.normal(lane) }));
                    }
                }
                for g in &self.flat.boxes {
                    let (t, faces) = g.hits_and_faces(o, d, ray.tmin, tmax);
                    if let Some((lane, nearest)) = nearest_lane(&t) {
                        tmax = nearest;
                        best = Some((g.object[lane], ShapeHit { t: nearest, normal: g.normal(lane, faces[lane]) }));
                    }
                }
                let mut r = Ray { tmax, ..*ray };
                for &k in &self.flat.others {
                    if let Some(h) = self.objects[k as usize].shape.intersect(&r) {
                        r.tmax = h.t;
                        best = Some((k, h));
                    }
                }
                best?
            }
        };
        Some(SurfaceHit { t: hit.t, point: ray.origin + hit.t * ray.direction, normal: hit.normal, object })
    }

    /// Whether anything lies on the ray within `(tmin, tmax]`.
    #[inline(always)]
    pub fn occluded(&self, ray: &Ray) -> bool {
        match &self.bvh {
            Some(bvh) => bvh
                .any_hit(ray, |k, r| {
                    let shape = &self.objects[k as usize].shape;
                    // (an any-hit query needs a distance in range, not the nearest one)
                    match shape {
                        Shape::Mesh(_) => shape.occludes(r).then_some(r.tmin.max(0.0).min(r.tmax)),
                        _ => shape.intersect(r).map(|h| h.t),
                    }
                })
                .is_some(),
            None => {
                // (plain loops: the iterator adaptors' closures were not inlined into the caller,
                // so they ran without its AVX2 and FMA)
                let (o, d) = (ray.origin.to_array(), ray.direction.to_array());
                for g in &self.flat.boxes {
                    let t = g.hits(o, d, ray.tmin, ray.tmax);
                    if t.iter().fold(f32::INFINITY, |a, &b| a.min(b)) < f32::INFINITY {
                        return true;
                    }
                }
                for g in &self.flat.groups {
                    let t = g.hits(o, d, ray.tmin, ray.tmax);
                    if t.iter().fold(f32::INFINITY, |a, &b| a.min(b)) < f32::INFINITY {
                        return true;
                    }
                }
                for &k in &self.flat.others {
                    if self.objects[k as usize].shape.occludes(ray) {
                        return true;
                    }
                }
                false
            }
        }
    }

    /// Whether the segment between two surface points (each with the normal of the side it is
    /// seen from) is clear of everything else.
    #[inline(always)]
    pub fn visible(&self, from: Vec3, from_normal: Vec3, to: Vec3, to_normal: Vec3) -> bool {
        let (a, b) = (offset_origin(from, from_normal), offset_origin(to, to_normal));
        !self.occluded(&Ray::with_range(a, b - a, 0.0, 1.0 - 1e-4))
    }

    /// A point on a light seen from `from`: a light chosen uniformly by `u[0]`, a point on it from
    /// `u[1..4]`: uniformly by area, except on a sphere seen from outside, where the direction is
    /// uniform over the cone the sphere subtends (every sample then lands on its visible side);
    /// `None` when the point faces away.
    #[inline(always)]
    pub fn sample_light(&self, from: Vec3, u: [f32; 4]) -> Option<LightSample> {
        let count = self.lights.len();
        if count == 0 {
            return None;
        }
        let k = if count == 1 { 0 } else { ((u[0] * count as f32) as usize).min(count - 1) };
        let object = &self.objects[self.lights[k] as usize];
        if let Shape::Sphere(sphere) = &object.shape
            && let Some(cone) = SphereCone::seen_from(sphere, from)
        {
            let (point, normal) = cone.sample(sphere, Vec2::new(u[1], u[2]));
            let to = point - from;
            let distance = to.length();
            let direction = to / distance;
            return Some(LightSample {
                point,
                normal,
                direction,
                distance,
                radiance: object.emission?,
                pdf: cone.pdf() / count as f32,
            });
        }
        let p = object.shape.sample(Vec2::new(u[1], u[2]), u[3])?;
        let to = p.point - from;
        let distance2 = to.length_squared();
        let distance = distance2.sqrt();
        let direction = to / distance;
        let cos_light = -p.normal.dot(direction);
        if !(cos_light > 0.0 && distance > 0.0) {
            return None;
        }
        let pdf = distance2 / (cos_light * object.shape.area()? * count as f32);
        Some(LightSample { point: p.point, normal: p.normal, direction, distance, radiance: object.emission?, pdf })
    }

    /// The density per solid angle with which [`World::sample_light`] from `from` picks the point
    /// `hit` on the light `hit.object` (0 if it faces away or does not emit).
    #[inline(always)]
    pub fn light_pdf(&self, from: Vec3, hit: &SurfaceHit) -> f32 {
        let object = &self.objects[hit.object as usize];
        let (Some(_), Some(area)) = (object.emission, object.shape.area()) else { return 0.0 };
        if let Shape::Sphere(sphere) = &object.shape
            && let Some(cone) = SphereCone::seen_from(sphere, from)
        {
            return cone.pdf() / self.lights.len() as f32;
        }
        let to = hit.point - from;
        let distance2 = to.length_squared();
        let cos_light = -hit.normal.dot(to / distance2.sqrt());
        if cos_light <= 0.0 {
            return 0.0;
        }
        distance2 / (cos_light * area * self.lights.len() as f32)
    }

    /// The rectangles and cubes of a scene of nothing else and too few objects for a BVH, in the
    /// groups the small-scene intersector tests (for [`crate::lanes`]).
    pub(crate) fn flat_groups(&self) -> Option<(&[QuadGroup], &[BoxGroup])> {
        (self.bvh.is_none() && self.flat.others.is_empty()).then_some((&self.flat.groups, &self.flat.boxes))
    }
}

/// The cone of directions in which a sphere is seen from a point outside it (PBRT's sphere
/// sampling, Pharr, Jakob and Humphreys, 4th ed., §6.2.4): uniform over the cone, density
/// `1 / (2π (1 − cos θ_max))`.
struct SphereCone {
    from: Vec3,
    axis: Vec3,
    distance: f32,
    cos_max: f32,
}

impl SphereCone {
    /// The cone from `from`, if it is outside the sphere (by a margin, so that the cone is not
    /// degenerate).
    #[inline(always)]
    fn seen_from(sphere: &crate::shape::Sphere, from: Vec3) -> Option<Self> {
        let to = sphere.center - from;
        let d2 = to.length_squared();
        let r2 = sphere.radius * sphere.radius;
        if d2 <= r2 * 1.0001 {
            return None;
        }
        let distance = d2.sqrt();
        let sin2_max = r2 / d2;
        let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
        (cos_max < 1.0).then_some(Self { from, axis: to / distance, distance, cos_max })
    }

    #[inline(always)]
    fn pdf(&self) -> f32 {
        1.0 / (2.0 * std::f32::consts::PI * (1.0 - self.cos_max))
    }

    /// A direction uniform in the cone and where it meets the sphere first, with the normal there.
    #[inline(always)]
    fn sample(&self, sphere: &crate::shape::Sphere, u: Vec2) -> (Vec3, Vec3) {
        let cos_theta = 1.0 - u.x * (1.0 - self.cos_max);
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        let phi = 2.0 * std::f32::consts::PI * u.y;
        let (t, b) = crate::sampling::basis(self.axis);
        let w = (t * (sin_theta * phi.cos()) + b * (sin_theta * phi.sin()) + self.axis * cos_theta).normalize();
        // the nearer intersection of the ray from `from` along `w` (it exists up to rounding at
        // the cone's rim, where it is the tangent point)
        let along = self.distance * cos_theta;
        let perp2 = (self.distance * self.distance - along * along).max(0.0);
        let half = (sphere.radius * sphere.radius - perp2).max(0.0).sqrt();
        let point = self.from + w * (along - half);
        let normal = (point - sphere.center).normalize();
        (point, normal)
    }
}

#[cfg(test)]
mod tests;
