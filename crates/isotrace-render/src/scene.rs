//! A renderable scene: objects (a shape, a material, and an emitted radiance for area lights) and a
//! camera, with the queries the integrators make: the nearest hit, occlusion between two points,
//! and light sampling with its density.
//!
//! A scene of a few objects tests its rectangles eight at a time (a parallelogram test on SIMD
//! lanes), its cubes four at a time (the slab test in each cube's frame) and its other shapes one by
//! one; above [`BVH_THRESHOLD`] objects their boxes go under the 8-wide BVH of `isotrace-accel`. Secondary rays start off the surface by the
//! method of Wächter and Binder (*Ray Tracing Gems*, ch. 6, 2019): the origin moved along the normal
//! by a fixed number of units in the last place of each coordinate (a small absolute step near the
//! world's origin), which no rounding of the hit point can undo and which needs no scene-dependent
//! epsilon.

use crate::RenderError;
use crate::material::Material;
use crate::shape::{Shape, ShapeHit};
use glam::{Vec2, Vec3};
use isotrace_accel::bvh::{Quality, WideBvh};
use isotrace_accel::{Accelerator, Ray};
use isotrace_geom::Aabb;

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

/// The lanes of a [`QuadGroup`]: eight, one AVX2 vector (two SSE ones without AVX2).
const LANES: usize = 8;

/// Eight parallelograms as structure of arrays (an empty lane has a NaN center, which no ray
/// hits), tested in one pass of lane-wise arithmetic that the compiler turns into SIMD.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct QuadGroup {
    pub(crate) center: [[f32; LANES]; 3],
    pub(crate) normal: [[f32; LANES]; 3],
    pub(crate) f1: [[f32; LANES]; 3],
    pub(crate) f2: [[f32; LANES]; 3],
    pub(crate) object: [u32; LANES],
}

impl QuadGroup {
    const EMPTY: QuadGroup = QuadGroup {
        center: [[f32::NAN; LANES]; 3],
        normal: [[0.0; LANES]; 3],
        f1: [[0.0; LANES]; 3],
        f2: [[0.0; LANES]; 3],
        object: [u32::MAX; LANES],
    };

    /// Per lane the ray parameter of the hit in `(tmin, tmax]`, or infinity.
    #[inline(always)]
    fn hits(&self, o: [f32; 3], d: [f32; 3], tmin: f32, tmax: f32) -> [f32; LANES] {
        let mut out = [0.0f32; LANES];
        for (k, slot) in out.iter_mut().enumerate() {
            let (px, py, pz) = (self.center[0][k] - o[0], self.center[1][k] - o[1], self.center[2][k] - o[2]);
            let (nx, ny, nz) = (self.normal[0][k], self.normal[1][k], self.normal[2][k]);
            let denom = d[0] * nx + d[1] * ny + d[2] * nz;
            let t = (px * nx + py * ny + pz * nz) / denom;
            // the hit relative to the center: o + t d − c
            let (qx, qy, qz) = (t * d[0] - px, t * d[1] - py, t * d[2] - pz);
            let a = qx * self.f1[0][k] + qy * self.f1[1][k] + qz * self.f1[2][k];
            let b = qx * self.f2[0][k] + qy * self.f2[1][k] + qz * self.f2[2][k];
            let inside = (t > tmin) & (t <= tmax) & (a.abs() <= 1.0) & (b.abs() <= 1.0);
            *slot = if inside { t } else { f32::INFINITY };
        }
        out
    }

    /// The lanes that hold a parallelogram (they come first).
    pub(crate) fn used(&self) -> usize {
        self.object.iter().take_while(|&&o| o != u32::MAX).count()
    }

    fn normal(&self, lane: usize) -> Vec3 {
        Vec3::new(self.normal[0][lane], self.normal[1][lane], self.normal[2][lane])
    }
}

/// The lanes of a [`BoxGroup`]: four, one SSE vector (small scenes have few cubes).
const BOX_LANES: usize = 4;

/// Four cubes (`[-1, 1]³` under an affine map) as structure of arrays, for the slab test in the
/// cube's own frame (an empty lane has NaN coefficients, which no ray hits).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub(crate) struct BoxGroup {
    /// `to_object`'s linear part, `linear[i][j]` the coefficient of world axis j in object axis i.
    pub(crate) linear: [[[f32; BOX_LANES]; 3]; 3],
    pub(crate) translation: [[f32; BOX_LANES]; 3],
    /// The outward world normal of each `+axis` face (the `−axis` face's is its negation).
    pub(crate) normals: [[Vec3; 3]; BOX_LANES],
    pub(crate) object: [u32; BOX_LANES],
}

impl BoxGroup {
    const EMPTY: BoxGroup = BoxGroup {
        linear: [[[f32::NAN; BOX_LANES]; 3]; 3],
        translation: [[f32::NAN; BOX_LANES]; 3],
        normals: [[Vec3::ZERO; 3]; BOX_LANES],
        object: [u32::MAX; BOX_LANES],
    };

    /// Lane `k`'s slab intervals: per object axis the ray parameters of the near and far planes
    /// (an axis the ray runs along inside its slab constrains nothing), and the direction in the
    /// cube's frame.
    #[inline(always)]
    fn slabs(&self, k: usize, o: [f32; 3], d: [f32; 3]) -> ([f32; 3], [f32; 3], [f32; 3]) {
        let (mut near, mut far, mut local) = ([0.0f32; 3], [0.0f32; 3], [0.0f32; 3]);
        for i in 0..3 {
            let m = &self.linear[i];
            let lo = m[0][k] * o[0] + m[1][k] * o[1] + m[2][k] * o[2] + self.translation[i][k];
            let ld = m[0][k] * d[0] + m[1][k] * d[1] + m[2][k] * d[2];
            let inv = 1.0 / ld;
            let (a, b) = ((-1.0 - lo) * inv, (1.0 - lo) * inv);
            // (NaN: the ray runs in the slab's plane)
            let clean = !a.is_nan() && !b.is_nan();
            near[i] = if !clean {
                f32::NEG_INFINITY
            } else if a < b {
                a
            } else {
                b
            };
            far[i] = if !clean {
                f32::INFINITY
            } else if a < b {
                b
            } else {
                a
            };
            local[i] = ld;
        }
        (near, far, local)
    }

    /// Per lane the ray parameter of the hit in `(tmin, tmax]` (where the ray enters, or leaves
    /// when it starts inside), or infinity.
    #[inline(always)]
    fn hits(&self, o: [f32; 3], d: [f32; 3], tmin: f32, tmax: f32) -> [f32; BOX_LANES] {
        let mut out = [0.0f32; BOX_LANES];
        for (k, slot) in out.iter_mut().enumerate() {
            let (near, far, _) = self.slabs(k, o, d);
            let (tn, tf) = entry_exit(near, far);
            let t = if tn > tmin { tn } else { tf };
            *slot = if tn <= tf && t > tmin && t <= tmax { t } else { f32::INFINITY };
        }
        out
    }

    /// [`BoxGroup::hits`] with each lane's face: `2 · axis + 1` for the `+axis` face, `2 · axis`
    /// for the `−axis` one (the face of the plane that gave the hit: against the direction where
    /// the ray enters, along it where it leaves), found lane-wise with the hits.
    #[inline(always)]
    fn hits_and_faces(&self, o: [f32; 3], d: [f32; 3], tmin: f32, tmax: f32) -> ([f32; BOX_LANES], [u32; BOX_LANES]) {
        let (mut out, mut faces) = ([0.0f32; BOX_LANES], [0u32; BOX_LANES]);
        for k in 0..BOX_LANES {
            let (near, far, local) = self.slabs(k, o, d);
            let (tn, tf) = entry_exit(near, far);
            let entering = tn > tmin;
            let (planes, t) = if entering { (near, tn) } else { (far, tf) };
            out[k] = if tn <= tf && t > tmin && t <= tmax { t } else { f32::INFINITY };
            let (on_x, on_y) = (planes[0] == t, planes[1] == t);
            let axis = if on_x {
                0
            } else if on_y {
                1
            } else {
                2
            };
            let along = if on_x {
                local[0]
            } else if on_y {
                local[1]
            } else {
                local[2]
            };
            let plus = if entering { along < 0.0 } else { along > 0.0 };
            faces[k] = 2 * axis + u32::from(plus);
        }
        (out, faces)
    }

    /// The lanes that hold a cube (they come first).
    pub(crate) fn used(&self) -> usize {
        self.object.iter().take_while(|&&o| o != u32::MAX).count()
    }

    /// The outward unit normal of lane `k`'s face `face` (as [`BoxGroup::hits_and_faces`] names it).
    #[inline(always)]
    fn normal(&self, k: usize, face: u32) -> Vec3 {
        let n = self.normals[k][(face / 2) as usize];
        if face % 2 == 1 { n } else { -n }
    }
}

/// The last entry and the first exit of three slab intervals.
#[inline(always)]
fn entry_exit(near: [f32; 3], far: [f32; 3]) -> (f32, f32) {
    let max = |a: f32, b: f32| if a > b { a } else { b };
    let min = |a: f32, b: f32| if a < b { a } else { b };
    (max(max(near[0], near[1]), near[2]), min(min(far[0], far[1]), far[2]))
}

/// The nearest of the lanes' distances and its lane (the lowest among equals); `None` if all are
/// infinite.
#[inline(always)]
fn nearest_lane<const N: usize>(t: &[f32; N]) -> Option<(usize, f32)> {
    let mut nearest = f32::INFINITY;
    for &x in t {
        nearest = nearest.min(x);
    }
    (nearest < f32::INFINITY).then(|| (t.iter().position(|&x| x == nearest).unwrap_or(0), nearest))
}

/// The small-scene intersector: the parallelograms (rectangles) eight at a time, the cubes four
/// at a time, the other shapes one by one.
#[derive(Clone, Debug, Default)]
struct Flat {
    groups: Vec<QuadGroup>,
    boxes: Vec<BoxGroup>,
    others: Vec<u32>,
}

impl Flat {
    fn new(objects: &[Object]) -> Flat {
        let mut quads = Vec::new();
        let mut cubes = Vec::new();
        let mut others = Vec::new();
        for (k, o) in objects.iter().enumerate() {
            match &o.shape {
                Shape::Rectangle(r) => quads.push((k as u32, r.quad())),
                Shape::Cuboid(c) => cubes.push((k as u32, c)),
                Shape::Sphere(_) | Shape::Implicit(_) | Shape::Mesh(_) => others.push(k as u32),
            }
        }
        let groups = quads
            .chunks(LANES)
            .map(|chunk| {
                let mut g = QuadGroup::EMPTY;
                for (lane, (object, q)) in chunk.iter().enumerate() {
                    for a in 0..3 {
                        g.center[a][lane] = q.center[a];
                        g.normal[a][lane] = q.normal[a];
                        g.f1[a][lane] = q.f1[a];
                        g.f2[a][lane] = q.f2[a];
                    }
                    g.object[lane] = *object;
                }
                g
            })
            .collect();
        let boxes = cubes
            .chunks(BOX_LANES)
            .map(|chunk| {
                let mut g = BoxGroup::EMPTY;
                for (lane, (object, c)) in chunk.iter().enumerate() {
                    let (linear, translation, normals) = c.slab_frame();
                    for i in 0..3 {
                        for (j, &coefficient) in linear[i].iter().enumerate() {
                            g.linear[i][j][lane] = coefficient;
                        }
                        g.translation[i][lane] = translation[i];
                    }
                    g.normals[lane] = normals;
                    g.object[lane] = *object;
                }
                g
            })
            .collect();
        Flat { groups, boxes, others }
    }
}

/// Objects and a camera.
#[derive(Clone, Debug)]
pub struct Scene {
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
pub fn offset_origin(point: Vec3, normal: Vec3) -> Vec3 {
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
        Ok(Scene { objects, lights, camera, bvh, flat })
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

    /// The density per solid angle with which [`Scene::sample_light`] from `from` picks the point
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
    /// groups the small-scene intersector tests (for [`crate::packet`]).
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
        let camera =
            crate::Camera::look_at(Vec3::new(0.0, 0.0, 10.0), Vec3::ZERO, Vec3::Y, 40.0, crate::FovAxis::X).unwrap();
        let white = Material::Diffuse { reflectance: Vec3::splat(0.5) };
        let objects: Vec<Object> = (0..30)
            .map(|i| Object {
                shape: Shape::Sphere(
                    Sphere::new(Vec3::new((i % 6) as f32 - 2.5, (i / 6) as f32 - 2.0, 0.0), 0.4).unwrap(),
                ),
                material: white,
                emission: None,
            })
            .collect();
        let with = Scene::new(objects.clone(), camera).unwrap();
        assert!(with.bvh.is_some());
        let without = Scene { bvh: None, flat: Flat::new(&objects), ..with.clone() };
        for i in 0..400 {
            let x = (i % 20) as f32 * 0.35 - 3.5;
            let y = (i / 20) as f32 * 0.3 - 3.0;
            let ray = Ray::new(Vec3::new(x, y, 10.0), Vec3::new(0.01 * x, 0.0, -1.0));
            assert_eq!(with.intersect(&ray), without.intersect(&ray), "{i}");
            assert_eq!(with.occluded(&ray), without.occluded(&ray));
        }
    }

    #[test]
    fn the_flat_intersector_agrees_with_each_shape_s_own_test() {
        // cubes four to a lane-wise slab test, rectangles eight to a parallelogram test: the answers
        // must be each shape's own
        use crate::shape::{Cuboid, Rectangle};
        use glam::{Affine3A, Mat3};
        let camera =
            crate::Camera::look_at(Vec3::new(0.0, 0.0, 10.0), Vec3::ZERO, Vec3::Y, 40.0, crate::FovAxis::X).unwrap();
        let white = Material::Diffuse { reflectance: Vec3::splat(0.5) };
        let shapes = vec![
            Shape::Cuboid(
                Cuboid::new(Affine3A::from_mat3_translation(
                    Mat3::from_rotation_y(0.3) * Mat3::from_diagonal(Vec3::new(0.3, 0.6, 0.3)),
                    Vec3::new(-0.3, -0.4, -0.3),
                ))
                .unwrap(),
            ),
            Shape::Cuboid(
                Cuboid::new(Affine3A::from_mat3_translation(
                    Mat3::from_rotation_x(-0.5)
                        * Mat3::from_rotation_z(0.2)
                        * Mat3::from_diagonal(Vec3::new(0.2, 0.3, 0.4)),
                    Vec3::new(0.4, 0.3, 0.2),
                ))
                .unwrap(),
            ),
            Shape::Rectangle(Rectangle::new(Affine3A::from_translation(Vec3::new(0.0, 0.0, -1.0))).unwrap()),
            Shape::Rectangle(
                Rectangle::new(Affine3A::from_mat3_translation(Mat3::from_rotation_x(1.3), Vec3::new(0.0, -1.0, 0.0)))
                    .unwrap(),
            ),
            Shape::Sphere(Sphere::new(Vec3::new(0.5, -0.5, 0.5), 0.25).unwrap()),
        ];
        let objects: Vec<Object> =
            shapes.into_iter().map(|shape| Object { shape, material: white, emission: None }).collect();
        let scene = Scene::new(objects.clone(), camera).unwrap();
        assert!(scene.bvh.is_none() && scene.flat.groups.len() == 1 && scene.flat.boxes.len() == 1);
        let mut state = 17u64;
        let mut uniform = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        let (mut hits, mut cube_hits) = (0, 0);
        for _ in 0..20_000 {
            let o = Vec3::new(uniform(), uniform(), uniform()) * 1.5;
            let d = Vec3::new(uniform(), uniform(), uniform());
            let ray = Ray::new(o, d);
            let mut want: Option<(u32, crate::shape::ShapeHit)> = None;
            let mut r = ray;
            for (k, obj) in objects.iter().enumerate() {
                if let Some(h) = obj.shape.intersect(&r) {
                    r.tmax = h.t;
                    want = Some((k as u32, h));
                }
            }
            let got = scene.intersect(&ray);
            match (want, got) {
                (None, None) => {}
                (Some((k, h)), Some(g)) => {
                    assert!((g.t - h.t).abs() <= 1e-4 * h.t.max(1.0), "{ray:?}: {} vs {}", g.t, h.t);
                    // the same object and normal, except where two surfaces are at the same distance
                    if (g.t - h.t).abs() < 1e-6 && g.object == k {
                        assert!((g.normal - h.normal).length() < 1e-4, "{ray:?}");
                    }
                    hits += 1;
                    cube_hits += usize::from(k < 2);
                }
                (w, g) => panic!("{ray:?}: shapes {w:?}, flat {g:?}"),
            }
            assert_eq!(scene.occluded(&ray), want.is_some());
        }
        assert!(hits > 5000 && cube_hits > 1000, "{hits} {cube_hits}");
    }

    #[test]
    fn bad_materials_are_refused_with_the_object_named() {
        let camera = crate::Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, 40.0, crate::FovAxis::X).unwrap();
        let sphere = Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0).unwrap());
        let bad = Object {
            shape: sphere,
            material: Material::Diffuse { reflectance: Vec3::new(1.2, 0.0, 0.0) },
            emission: None,
        };
        let ok = Object { material: Material::Diffuse { reflectance: Vec3::splat(0.5) }, ..bad.clone() };
        let err = Scene::new(vec![ok.clone(), bad], camera).unwrap_err().to_string();
        assert!(err.contains("object 1") && err.contains("reflectance"), "{err}");
        let nan = Object { emission: Some(Vec3::new(f32::NAN, 0.0, 0.0)), ..ok.clone() };
        assert!(Scene::new(vec![nan], camera).is_err());
        let field = isotrace_field::Field::shape(isotrace_field::Shape::Sphere { radius: 1.0 });
        let glowing = Object {
            shape: Shape::Implicit(std::sync::Arc::new(crate::Implicit::new(field).unwrap())),
            emission: Some(Vec3::ONE),
            ..ok.clone()
        };
        assert!(Scene::new(vec![glowing], camera).unwrap_err().to_string().contains("area light"));
        let glass = Object { material: Material::Dielectric { ior: -1.0 }, ..ok };
        assert!(Scene::new(vec![glass], camera).is_err());
    }
}
