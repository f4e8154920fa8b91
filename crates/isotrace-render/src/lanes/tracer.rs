//! The path tracer on eight lanes: the scene in the lanes' form ([`PathLanes`]), the state of eight
//! paths, and one segment of all of them at a time.

use super::math::{basis, cosine_hemisphere, offset_origin, power_heuristic, uniforms};
use super::shapes::{box_hit, quad_hit};
use super::simd::{F8, M8, U8, V8};
use crate::camera::FilmCamera;
use crate::integrator::{Integrator, RR_DEPTH};
use crate::material::Material;
use crate::render::pixel_offset;
use crate::rng::SampleRng;
use crate::sampling::Strata;
use crate::shape::Shape;
use crate::world::{BoxGroup, QuadGroup, World};
use glam::{Vec2, Vec3};
use isotrace_geom::cpu::Avx2;
use std::f32::consts::FRAC_1_PI;
use std::ops::Range;

/// The paths traced side by side.
const W: usize = 8;

/// The finished samples that may wait for an earlier sample of their row.
const RING: usize = 1024;

/// Three coordinates of eight lanes, in memory.
type A3 = [[f32; W]; 3];

/// A lane's three coordinates.
#[inline(always)]
fn get(v: &A3, k: usize) -> Vec3 {
    Vec3::new(v[0][k], v[1][k], v[2][k])
}

#[inline(always)]
fn set(v: &mut A3, k: usize, x: Vec3) {
    (v[0][k], v[1][k], v[2][k]) = (x.x, x.y, x.z);
}

/// A light: the rectangle `center + a·e1 + b·e2`, its normal, radiance and area.
#[derive(Clone, Copy, Debug)]
struct Light {
    center: Vec3,
    e1: Vec3,
    e2: Vec3,
    normal: Vec3,
    radiance: Vec3,
    area: f32,
}

/// A scene in the form the lanes trace, with the integrator's settings; it holds the [`Avx2`]
/// token, so having one proves the CPU can run the lanes.
#[derive(Debug)]
pub(crate) struct PathLanes<'a> {
    avx: Avx2,
    /// The scene's groups of rectangles and of cubes, each with the lanes it uses.
    quads: Vec<(&'a QuadGroup, usize)>,
    boxes: Vec<(&'a BoxGroup, usize)>,
    /// Per object (as tables to gather from): reflectance, emitted radiance (0 where none),
    /// whether it has an emission, its area.
    reflectance: [Vec<f32>; 3],
    emission: [Vec<f32>; 3],
    emits: Vec<f32>,
    area: Vec<f32>,
    lights: Vec<Light>,
    use_light: bool,
    use_bsdf: bool,
    max_depth: u32,
    /// The integrator and depth limit it traces for.
    made_for: (Integrator, Option<u32>),
}

/// The state of eight paths, one a lane.
#[derive(Clone, Copy, Debug)]
struct Paths {
    origin: A3,
    direction: A3,
    tmin: [f32; W],
    tmax: [f32; W],
    throughput: A3,
    result: A3,
    /// The previous vertex and the BSDF density of the direction taken from it (`has_from`
    /// false: the camera).
    from: A3,
    from_pdf: [f32; W],
    has_from: [bool; W],
    depth: [u32; W],
    rays: [u32; W],
    pixel: [u32; W],
    sample: [u32; W],
    /// The sample's place in the row's order.
    index: [u64; W],
    live: [bool; W],
}

/// The nearest hits of eight rays: the parameter, the object (`u32::MAX`: none) and its normal.
struct Hits {
    t: F8,
    object: U8,
    normal: V8,
}

impl<'a> PathLanes<'a> {
    /// The lane-wise form of `scene` for `integrator` (the token: the CPU has AVX2 and FMA), when
    /// the scene is made only of diffuse rectangles and cubes (too few for a BVH), every emitter
    /// is a rectangle, and the integrator is a path tracer; `None` otherwise.
    pub(crate) fn new(avx: Avx2, scene: &'a World, integrator: Integrator, max_depth: Option<u32>) -> Option<Self> {
        let (use_light, use_bsdf) = match integrator {
            Integrator::Path => (true, true),
            Integrator::LightOnly => (true, false),
            Integrator::BsdfOnly => (false, true),
            Integrator::Preview | Integrator::Normals => return None,
        };
        let (quads, boxes) = scene.flat_groups()?;
        let quads = quads.iter().map(|g| (g, g.used())).collect();
        let boxes = boxes.iter().map(|g| (g, g.used())).collect();
        let objects = scene.objects();
        // (a lane that misses reads object 0)
        if objects.is_empty() {
            return None;
        }
        let (mut reflectance, mut emission) = (<[Vec<f32>; 3]>::default(), <[Vec<f32>; 3]>::default());
        let (mut emits, mut area) = (Vec::new(), Vec::new());
        for o in objects {
            let Material::Diffuse { reflectance: r } = o.material else { return None };
            if o.emission.is_some() && !matches!(o.shape, Shape::Rectangle(_)) {
                return None;
            }
            let e = o.emission.unwrap_or(Vec3::ZERO);
            for c in 0..3 {
                reflectance[c].push(r[c]);
                emission[c].push(e[c]);
            }
            emits.push(if o.emission.is_some() { 1.0 } else { 0.0 });
            area.push(o.shape.area()?);
        }
        let mut lights = Vec::new();
        for &k in scene.lights() {
            let o = &objects[k as usize];
            let Shape::Rectangle(r) = &o.shape else { return None };
            let (center, e1, e2) = r.frame();
            lights.push(Light { center, e1, e2, normal: r.normal(), radiance: o.emission?, area: o.shape.area()? });
        }
        Some(PathLanes {
            avx,
            quads,
            boxes,
            reflectance,
            emission,
            emits,
            area,
            lights,
            use_light,
            use_bsdf,
            // (the lanes compare depths as i32: a limit past 2³¹ segments is no limit, as
            // Russian roulette ends every path long before)
            max_depth: max_depth.unwrap_or(u32::MAX).min(i32::MAX as u32),
            made_for: (integrator, max_depth),
        })
    }

    /// Whether these lanes trace `settings`' integrator and depth limit.
    pub(crate) fn traces(&self, settings: &crate::RenderSettings) -> bool {
        self.made_for == (settings.integrator, settings.max_depth)
    }

    /// Adds the samples `samples` of every pixel of row `y` to `row` as
    /// [`crate::render::render_samples`] does; returns the rays traced.
    ///
    /// Compiled for AVX2 and FMA, so that the lane arithmetic inlines into it; the token it
    /// holds is what lets the render loop call it.
    #[target_feature(enable = "avx2,fma")]
    pub(crate) fn render_row(
        &self,
        camera: &FilmCamera,
        strata: &Strata,
        seed: u32,
        (y, width): (u32, u32),
        row: &mut [[f64; 3]],
        samples: Range<u32>,
    ) -> u64 {
        let count = u64::from(samples.end - samples.start);
        let total = row.len() as u64 * count;
        let mut ring = [[0.0f32; 3]; RING];
        let mut done = [false; RING];
        let (mut next, mut flushed, mut rays) = (0u64, 0u64, 0u64);
        let mut lanes = Paths {
            origin: [[0.0; W]; 3],
            direction: [[1.0; W]; 3],
            tmin: [0.0; W],
            tmax: [f32::INFINITY; W],
            throughput: [[0.0; W]; 3],
            result: [[0.0; W]; 3],
            from: [[0.0; W]; 3],
            from_pdf: [0.0; W],
            has_from: [false; W],
            depth: [1; W],
            rays: [0; W],
            pixel: [0; W],
            sample: [0; W],
            index: [0; W],
            live: [false; W],
        };
        loop {
            for k in 0..W {
                if !lanes.live[k] && next < total && next < flushed + RING as u64 {
                    let x = (next / count) as u32;
                    let s = samples.start + (next % count) as u32;
                    let pixel = y * width + x;
                    let rng = SampleRng::new(seed, pixel, s);
                    let offset = pixel_offset(strata, &rng, seed, pixel, s);
                    let ray = camera.ray(Vec2::new(x as f32, y as f32) + offset);
                    set(&mut lanes.origin, k, ray.origin);
                    set(&mut lanes.direction, k, ray.direction);
                    lanes.tmin[k] = ray.tmin;
                    lanes.tmax[k] = ray.tmax;
                    set(&mut lanes.throughput, k, Vec3::ONE);
                    set(&mut lanes.result, k, Vec3::ZERO);
                    lanes.has_from[k] = false;
                    lanes.depth[k] = 1;
                    lanes.rays[k] = 0;
                    lanes.pixel[k] = pixel;
                    lanes.sample[k] = s;
                    lanes.index[k] = next;
                    lanes.live[k] = true;
                    next += 1;
                }
            }
            if !lanes.live.contains(&true) {
                break;
            }
            let ended = self.step(&mut lanes, seed);
            for k in 0..W {
                if ended >> k & 1 == 1 {
                    let slot = (lanes.index[k] % RING as u64) as usize;
                    ring[slot] = get(&lanes.result, k).to_array();
                    done[slot] = true;
                    rays += u64::from(lanes.rays[k]);
                }
            }
            while flushed < next && done[(flushed % RING as u64) as usize] {
                let slot = (flushed % RING as u64) as usize;
                done[slot] = false;
                let l = Vec3::from(ring[slot]);
                // a NaN or infinite sample is dropped rather than spoiling the pixel
                let l = if l.is_finite() { l } else { Vec3::ZERO };
                let sum = &mut row[(flushed / count) as usize];
                for c in 0..3 {
                    sum[c] += f64::from(l[c]);
                }
                flushed += 1;
            }
        }
        rays
    }

    /// One segment of every live path: its nearest hit, the emission found there, next-event
    /// estimation, the BSDF sample and Russian roulette, as [`crate::integrator`]'s loop does
    /// them. Returns the lanes whose path ended, lane `k` in bit `k`.
    #[inline(always)]
    fn step(&self, lanes: &mut Paths, seed: u32) -> u32 {
        let avx = self.avx;
        let started = M8::load(avx, &lanes.live);
        let (origin, direction) = (V8::load(avx, &lanes.origin), V8::load(avx, &lanes.direction));
        let hits = self.intersect(origin, direction, F8::load(avx, &lanes.tmin), F8::load(avx, &lanes.tmax));
        let hit = !hits.object.eq(U8::splat(avx, u32::MAX));
        let mut rays = U8::load(avx, &lanes.rays).wrapping_add(started.ones());
        // the objects' data (a lane that missed reads object 0 and ends)
        let object = U8::select(hit, hits.object, U8::splat(avx, 0));
        let reflectance = V8::gather(avx, &self.reflectance, object);
        let n = hits.normal;
        let point = origin + direction.scale(hits.t);
        let wo = -direction;
        let cos_o = n.dot(wo);
        let front = cos_o.gt(F8::splat(avx, 0.0));
        let mut throughput = V8::load(avx, &lanes.throughput);
        let mut result = V8::load(avx, &lanes.result);
        let depth = U8::load(avx, &lanes.depth);
        let lights = self.lights.len();
        // emission found by the ray, weighted against light sampling
        let emits = started & hit & front & F8::gather(avx, &self.emits, object).gt(F8::splat(avx, 0.0));
        if emits.any() {
            let has_from = M8::load(avx, &lanes.has_from);
            let weight = if !self.use_light {
                F8::splat(avx, 1.0)
            } else if !self.use_bsdf {
                has_from.select(F8::splat(avx, 0.0), F8::splat(avx, 1.0))
            } else {
                // the density of light sampling from the previous vertex (World::light_pdf)
                let to = point - V8::load(avx, &lanes.from);
                let distance2 = to.dot(to);
                let cos_light = -n.dot(to.over(distance2.sqrt()));
                let area = F8::gather(avx, &self.area, object);
                let pdf = cos_light
                    .le(F8::splat(avx, 0.0))
                    .select(F8::splat(avx, 0.0), distance2 / (cos_light * area * lights as f32));
                has_from.select(power_heuristic(avx, F8::load(avx, &lanes.from_pdf), pdf), F8::splat(avx, 1.0))
            };
            let emitted = V8::gather(avx, &self.emission, object);
            result = V8::select(emits, result + (throughput * emitted).scale(weight), result);
        }
        let mut live = started & hit & depth.lt_small(U8::splat(avx, self.max_depth));
        let u = uniforms(avx, U8::load(avx, &lanes.sample), depth, U8::load(avx, &lanes.pixel), seed);
        // next-event estimation: a point on a light (World::sample_light)
        if self.use_light && lights > 0 {
            let light = self.pick_lights(u[0]);
            let lp = light.center + light.e1.scale(2.0 * u[1] - 1.0) + light.e2.scale(2.0 * u[2] - 1.0);
            let to = lp - point;
            let distance2 = to.dot(to);
            let distance = distance2.sqrt();
            let wi = to.over(distance);
            let cos_light = -light.normal.dot(wi);
            let sampled = cos_light.gt(F8::splat(avx, 0.0)) & distance.gt(F8::splat(avx, 0.0));
            let pdf = distance2 / (cos_light * light.area * lights as f32);
            // the diffuse BSDF's value and density
            let ci = n.dot(wi);
            let facing = front & ci.gt(F8::splat(avx, 0.0));
            let f = V8::select(facing, reflectance.scale(FRAC_1_PI * ci), V8::splat(avx, Vec3::ZERO));
            let nee = live & front & sampled & f.non_zero();
            if nee.any() {
                rays = rays.wrapping_add(nee.ones());
                let weight = if self.use_bsdf {
                    power_heuristic(avx, pdf, facing.select(FRAC_1_PI * ci, F8::splat(avx, 0.0)))
                } else {
                    F8::splat(avx, 1.0)
                };
                let a = offset_origin(avx, point, n);
                let b = offset_origin(avx, lp, light.normal);
                let clear = nee.and_not(self.occluded(a, b - a, 1.0 - 1e-4, nee));
                let contribution = (throughput * f * light.radiance).scale(weight / pdf);
                result = V8::select(clear, result + contribution, result);
            }
        }
        // the diffuse BSDF's sample (Material::sample)
        let local = cosine_hemisphere(avx, u[4], u[5]);
        let (t, b) = basis(n);
        let wi = t.scale(local.x) + b.scale(local.y) + n.scale(local.z);
        let pdf = FRAC_1_PI * local.z;
        live = live.and_not(cos_o.le(F8::splat(avx, 0.0))) & pdf.gt(F8::splat(avx, 0.0));
        let moved = live;
        throughput = throughput * reflectance;
        let side = V8::select(wi.dot(n).ge(F8::splat(avx, 0.0)), n, -n);
        let next_depth = depth.wrapping_add(U8::splat(avx, 1));
        // Russian roulette (η is 1: diffuse surfaces only)
        let roulette = next_depth.gt_small(U8::splat(avx, RR_DEPTH));
        let q = throughput.max_element().min_const(0.95);
        let dies = u[7].ge(q) | q.is_nan();
        live = live.and_not(roulette & dies);
        throughput = V8::select(roulette, throughput.over(q), throughput);
        live = live & throughput.non_zero();
        // the lanes that go on take the new ray (the others keep theirs: they end or wait)
        V8::select(moved, throughput, V8::load(avx, &lanes.throughput)).store(&mut lanes.throughput);
        V8::select(moved, point, V8::load(avx, &lanes.from)).store(&mut lanes.from);
        moved.select(pdf, F8::load(avx, &lanes.from_pdf)).store(&mut lanes.from_pdf);
        V8::select(moved, offset_origin(avx, point, side), origin).store(&mut lanes.origin);
        V8::select(moved, wi, direction).store(&mut lanes.direction);
        moved.select(F8::splat(avx, 0.0), F8::load(avx, &lanes.tmin)).store(&mut lanes.tmin);
        moved.select(F8::splat(avx, f32::INFINITY), F8::load(avx, &lanes.tmax)).store(&mut lanes.tmax);
        U8::select(moved, next_depth, depth).store(&mut lanes.depth);
        result.store(&mut lanes.result);
        rays.store(&mut lanes.rays);
        let (moved, live) = (moved.to_array(), live.to_array());
        for (has, moved) in lanes.has_from.iter_mut().zip(moved) {
            *has |= moved;
        }
        lanes.live = live;
        started.bits() & !M8::load(avx, &live).bits()
    }

    /// Each lane's light (chosen by `pick` as [`World::sample_light`] chooses), as lanes.
    #[inline(always)]
    fn pick_lights(&self, pick: F8) -> LightLanes {
        let avx = self.avx;
        let count = self.lights.len();
        if count == 1 {
            let l = &self.lights[0];
            return LightLanes {
                center: V8::splat(avx, l.center),
                e1: V8::splat(avx, l.e1),
                e2: V8::splat(avx, l.e2),
                normal: V8::splat(avx, l.normal),
                radiance: V8::splat(avx, l.radiance),
                area: F8::splat(avx, l.area),
            };
        }
        let mut u = [0.0f32; W];
        pick.store(&mut u);
        let (mut center, mut e1, mut e2, mut normal, mut radiance) =
            ([[0.0; W]; 3], [[0.0; W]; 3], [[0.0; W]; 3], [[0.0; W]; 3], [[0.0; W]; 3]);
        let mut area = [0.0f32; W];
        for k in 0..W {
            let l = &self.lights[((u[k] * count as f32) as usize).min(count - 1)];
            set(&mut center, k, l.center);
            set(&mut e1, k, l.e1);
            set(&mut e2, k, l.e2);
            set(&mut normal, k, l.normal);
            set(&mut radiance, k, l.radiance);
            area[k] = l.area;
        }
        LightLanes {
            center: V8::load(avx, &center),
            e1: V8::load(avx, &e1),
            e2: V8::load(avx, &e2),
            normal: V8::load(avx, &normal),
            radiance: V8::load(avx, &radiance),
            area: F8::load(avx, &area),
        }
    }

    /// The nearest hits of eight rays within `(tmin, tmax]`, as [`World::intersect`] finds them: the
    /// rectangles' groups in order, then the cubes', a later group's hit at the same distance
    /// winning, and within a group the first lane.
    #[inline(always)]
    fn intersect(&self, o: V8, d: V8, tmin: F8, tmax: F8) -> Hits {
        let avx = self.avx;
        let inf = F8::splat(avx, f32::INFINITY);
        let mut hits = Hits { t: tmax, object: U8::splat(avx, u32::MAX), normal: V8::splat(avx, Vec3::ZERO) };
        for &(g, used) in &self.quads {
            let mut best = Hits { t: inf, object: U8::splat(avx, 0), normal: V8::splat(avx, Vec3::ZERO) };
            for j in 0..used {
                let t = quad_hit(avx, g, j, o, d, tmin, hits.t);
                let nearer = t.lt(best.t);
                best.t = nearer.select(t, best.t);
                best.object = U8::select(nearer, U8::splat(avx, g.object[j]), best.object);
                best.normal = V8::select(nearer, V8::splat_lane(avx, &g.normal, j), best.normal);
            }
            let found = best.t.lt(inf);
            hits = Hits {
                t: found.select(best.t, hits.t),
                object: U8::select(found, best.object, hits.object),
                normal: V8::select(found, best.normal, hits.normal),
            };
        }
        for &(g, used) in &self.boxes {
            let mut best = Hits { t: inf, object: U8::splat(avx, 0), normal: V8::splat(avx, Vec3::ZERO) };
            for j in 0..used {
                let (t, normal) = box_hit(avx, g, j, o, d, tmin, hits.t);
                let nearer = t.lt(best.t);
                best.t = nearer.select(t, best.t);
                best.object = U8::select(nearer, U8::splat(avx, g.object[j]), best.object);
                best.normal = V8::select(nearer, normal, best.normal);
            }
            let found = best.t.lt(inf);
            hits = Hits {
                t: found.select(best.t, hits.t),
                object: U8::select(found, best.object, hits.object),
                normal: V8::select(found, best.normal, hits.normal),
            };
        }
        hits
    }

    /// Where anything lies on the ray within `(0, tmax]`, for the lanes of `wanted` (the
    /// others may answer anything).
    #[inline(always)]
    fn occluded(&self, o: V8, d: V8, tmax: f32, wanted: M8) -> M8 {
        let avx = self.avx;
        let (zero, tmax, inf) = (F8::splat(avx, 0.0), F8::splat(avx, tmax), F8::splat(avx, f32::INFINITY));
        let mut blocked = M8::splat(avx, false);
        for &(g, used) in &self.boxes {
            for j in 0..used {
                blocked = blocked | box_hit(avx, g, j, o, d, zero, tmax).0.lt(inf);
            }
        }
        // (the walls are tested only where a cube did not block)
        if wanted.and_not(blocked).any() {
            for &(g, used) in &self.quads {
                for j in 0..used {
                    blocked = blocked | quad_hit(avx, g, j, o, d, zero, tmax).lt(inf);
                }
            }
        }
        blocked
    }
}

/// The lights of eight lanes.
struct LightLanes {
    center: V8,
    e1: V8,
    e2: V8,
    normal: V8,
    radiance: V8,
    area: F8,
}
