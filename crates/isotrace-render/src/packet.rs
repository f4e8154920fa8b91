//! Eight paths at a time: the path tracer of [`crate::integrator`] on AVX2 lanes, one path a lane,
//! for scenes of diffuse rectangles and cubes lit by rectangles (the Cornell box's kind).
//!
//! A path tracer's rays scatter at the first bounce, so packets of neighbouring rays (Wald et al.
//! 2001) share little; this fills the SIMD lanes the other way, one independent path per lane, and
//! refills a lane with the next sample of the row as soon as its path ends ("path regeneration",
//! Novák, Havran and Dachsbacher 2010), so that the lanes stay busy while paths end at different
//! depths. Each segment of the eight paths is one pass of 8-wide arithmetic: the rays against each
//! rectangle and each cube of the scene, Philox of eight keys, light sampling, the shadow rays,
//! the BSDF and Russian roulette.
//!
//! Each lane runs the scalar integrator's arithmetic in the scalar integrator's order (IEEE
//! operations that round as the scalar ones do, no fused multiply-adds), so a sample's radiance is
//! the one [`crate::integrator::radiance`] gives, bit for bit. A finished sample's radiance waits
//! in a ring until the samples before it in its row are in, and is then added to its pixel's sum
//! in sample order: the image is the scalar renderer's, bit for bit, for any number of threads. The
//! tests check that on scenes of several lights, rectangles and cubes.
//!
//! The lanes are AVX2 registers ([`simd`]); [`Packets::new`] answers `None` on a CPU without AVX2
//! and FMA, and for every other kind of scene, which the scalar integrator renders.

#[cfg(target_arch = "x86_64")]
mod simd;

#[cfg(target_arch = "x86_64")]
pub(crate) use lanes::Packets;

/// Where there are no AVX2 lanes the scalar integrator renders everything.
#[cfg(not(target_arch = "x86_64"))]
#[derive(Debug)]
pub(crate) struct Packets;

#[cfg(not(target_arch = "x86_64"))]
impl Packets {
    /// Always `None`: no lanes here.
    pub(crate) fn new(_: &crate::Scene, _: crate::Integrator, _: Option<u32>) -> Option<Self> {
        None
    }

    /// Never asked: there are none.
    pub(crate) fn traces(&self, _: &crate::RenderSettings) -> bool {
        true
    }
}

#[cfg(target_arch = "x86_64")]
mod lanes {
    use super::simd::{F8, M8, U8, V8};
    use crate::camera::FilmCamera;
    use crate::integrator::{CAMERA_BOUNCE, Integrator, RR_DEPTH};
    use crate::material::Material;
    use crate::rng::{M0, M1, SampleRng, W0, W1};
    use crate::sampling::Strata;
    use crate::scene::{BoxGroup, FLOAT_SCALE, INT_SCALE, ORIGIN, QuadGroup, Scene};
    use crate::shape::Shape;
    use glam::{Vec2, Vec3};
    use std::f32::consts::{FRAC_1_PI, FRAC_PI_4};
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

    /// A scene in the form the lanes trace, with the integrator's settings.
    #[derive(Debug)]
    pub(crate) struct Packets<'a> {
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
    struct Lanes {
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

    /// [`crate::scene::offset_origin`] lane-wise.
    #[inline(always)]
    fn offset_origin(p: V8, n: V8) -> V8 {
        V8 { x: offset_coordinate(p.x, n.x), y: offset_coordinate(p.y, n.y), z: offset_coordinate(p.z, n.z) }
    }

    /// One coordinate of [`offset_origin`].
    #[inline(always)]
    fn offset_coordinate(p: F8, n: F8) -> F8 {
        let near = p.abs().lt(F8::splat(ORIGIN));
        // (n is a coordinate of a unit normal, so 256 n is well inside i32, where the conversion
        // truncates as `as i32` does)
        let of = (INT_SCALE * n).to_i32_bits();
        let negative = p.lt(F8::splat(0.0));
        let bits = U8::select(negative, p.to_bits().wrapping_sub(of), p.to_bits().wrapping_add(of));
        near.select(p + FLOAT_SCALE * n, F8::from_bits(bits))
    }

    /// [`crate::sampling::power_heuristic`] lane-wise.
    #[inline(always)]
    fn power_heuristic(a: F8, b: F8) -> F8 {
        let r = b / a;
        let w = r.is_nan().select(F8::splat(0.5), 1.0 / (1.0 + r * r));
        (a.is_nan() | a.le(F8::splat(0.0))).select(F8::splat(0.0), w)
    }

    /// [`crate::sampling::sin_cos_quarter`] lane-wise.
    #[inline(always)]
    fn sin_cos_quarter(x: F8) -> (F8, F8) {
        let x2 = x * x;
        let sin = x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0)))));
        let cos = 1.0
            + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40_320.0 + x2 * (-1.0 / 3_628_800.0)))));
        (sin, cos)
    }

    /// [`crate::sampling::cosine_hemisphere`] lane-wise: the direction about `+z`.
    #[inline(always)]
    fn cosine_hemisphere(u: F8, v: F8) -> V8 {
        let (px, py) = (2.0 * u - 1.0, 2.0 * v - 1.0);
        let zero = F8::splat(0.0);
        let origin = px.eq(zero) & py.eq(zero);
        let wide = px.abs().gt(py.abs());
        let (s, c) = sin_cos_quarter(FRAC_PI_4 * wide.select(py / px, px / py));
        let dx = origin.select(zero, wide.select(px * c, py * s));
        let dy = origin.select(zero, wide.select(px * s, py * c));
        V8 { x: dx, y: dy, z: (1.0 - (dx * dx + dy * dy)).max_const(0.0).sqrt() }
    }

    /// [`crate::sampling::basis`] lane-wise.
    #[inline(always)]
    fn basis(n: V8) -> (V8, V8) {
        let sign = n.z.sign_one();
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        (
            V8 { x: 1.0 + sign * n.x * n.x * a, y: sign * b, z: -sign * n.x },
            V8 { x: b, y: sign + n.y * n.y * a, z: -n.y },
        )
    }

    impl<'a> Packets<'a> {
        /// The lane-wise form of `scene` for `integrator`, when the CPU has AVX2 and FMA, the
        /// scene is made only of diffuse rectangles and cubes (too few for a BVH), every emitter
        /// is a rectangle, and the integrator is a path tracer; `None` otherwise.
        pub(crate) fn new(scene: &'a Scene, integrator: Integrator, max_depth: Option<u32>) -> Option<Self> {
            if !(std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")) {
                return None;
            }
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
            Some(Packets {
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
        /// # Safety
        /// The CPU must have AVX2 and FMA ([`Packets::new`] checked that), and the caller should
        /// be compiled for them, so that the lane arithmetic inlines into it.
        #[inline(always)]
        pub(crate) unsafe fn render_row(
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
            let mut lanes = Lanes {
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
                        let [jx, jy, _, _] = rng.uniform4(CAMERA_BOUNCE, 0);
                        let offset = strata.position(s, pixel ^ seed.rotate_left(16), Vec2::new(jx, jy));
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
        fn step(&self, lanes: &mut Lanes, seed: u32) -> u32 {
            let started = M8::load(&lanes.live);
            let (origin, direction) = (V8::load(&lanes.origin), V8::load(&lanes.direction));
            let hits = self.intersect(origin, direction, F8::load(&lanes.tmin), F8::load(&lanes.tmax));
            let hit = !hits.object.eq(U8::splat(u32::MAX));
            let mut rays = U8::load(&lanes.rays).wrapping_add(started.ones());
            // the objects' data (a lane that missed reads object 0 and ends)
            let object = U8::select(hit, hits.object, U8::splat(0));
            let reflectance = V8::gather(&self.reflectance, object);
            let n = hits.normal;
            let point = origin + direction.scale(hits.t);
            let wo = -direction;
            let cos_o = n.dot(wo);
            let front = cos_o.gt(F8::splat(0.0));
            let mut throughput = V8::load(&lanes.throughput);
            let mut result = V8::load(&lanes.result);
            let depth = U8::load(&lanes.depth);
            let lights = self.lights.len();
            // emission found by the ray, weighted against light sampling
            let emits = started & hit & front & F8::gather(&self.emits, object).gt(F8::splat(0.0));
            if emits.any() {
                let has_from = M8::load(&lanes.has_from);
                let weight = if !self.use_light {
                    F8::splat(1.0)
                } else if !self.use_bsdf {
                    has_from.select(F8::splat(0.0), F8::splat(1.0))
                } else {
                    // the density of light sampling from the previous vertex (Scene::light_pdf)
                    let to = point - V8::load(&lanes.from);
                    let distance2 = to.dot(to);
                    let cos_light = -n.dot(to.over(distance2.sqrt()));
                    let area = F8::gather(&self.area, object);
                    let pdf = cos_light
                        .le(F8::splat(0.0))
                        .select(F8::splat(0.0), distance2 / (cos_light * area * lights as f32));
                    has_from.select(power_heuristic(F8::load(&lanes.from_pdf), pdf), F8::splat(1.0))
                };
                let emitted = V8::gather(&self.emission, object);
                result = V8::select(emits, result + (throughput * emitted).scale(weight), result);
            }
            let mut live = started & hit & depth.lt_small(U8::splat(self.max_depth));
            let u = self.uniforms(U8::load(&lanes.sample), depth, U8::load(&lanes.pixel), seed);
            // next-event estimation: a point on a light (Scene::sample_light)
            if self.use_light && lights > 0 {
                let light = self.pick_lights(u[0]);
                let lp = light.center + light.e1.scale(2.0 * u[1] - 1.0) + light.e2.scale(2.0 * u[2] - 1.0);
                let to = lp - point;
                let distance2 = to.dot(to);
                let distance = distance2.sqrt();
                let wi = to.over(distance);
                let cos_light = -light.normal.dot(wi);
                let sampled = cos_light.gt(F8::splat(0.0)) & distance.gt(F8::splat(0.0));
                let pdf = distance2 / (cos_light * light.area * lights as f32);
                // the diffuse BSDF's value and density
                let ci = n.dot(wi);
                let facing = front & ci.gt(F8::splat(0.0));
                let f = V8::select(facing, reflectance.scale(FRAC_1_PI * ci), V8::splat(Vec3::ZERO));
                let nee = live & front & sampled & f.non_zero();
                if nee.any() {
                    rays = rays.wrapping_add(nee.ones());
                    let weight = if self.use_bsdf {
                        power_heuristic(pdf, facing.select(FRAC_1_PI * ci, F8::splat(0.0)))
                    } else {
                        F8::splat(1.0)
                    };
                    let a = offset_origin(point, n);
                    let b = offset_origin(lp, light.normal);
                    let clear = nee.and_not(self.occluded(a, b - a, 1.0 - 1e-4, nee));
                    let contribution = (throughput * f * light.radiance).scale(weight / pdf);
                    result = V8::select(clear, result + contribution, result);
                }
            }
            // the diffuse BSDF's sample (Material::sample)
            let local = cosine_hemisphere(u[4], u[5]);
            let (t, b) = basis(n);
            let wi = t.scale(local.x) + b.scale(local.y) + n.scale(local.z);
            let pdf = FRAC_1_PI * local.z;
            live = live.and_not(cos_o.le(F8::splat(0.0))) & pdf.gt(F8::splat(0.0));
            let moved = live;
            throughput = throughput * reflectance;
            let side = V8::select(wi.dot(n).ge(F8::splat(0.0)), n, -n);
            let next_depth = depth.wrapping_add(U8::splat(1));
            // Russian roulette (η is 1: diffuse surfaces only)
            let roulette = next_depth.gt_small(U8::splat(RR_DEPTH));
            let q = throughput.max_element().min_const(0.95);
            let dies = u[7].ge(q) | q.is_nan();
            live = live.and_not(roulette & dies);
            throughput = V8::select(roulette, throughput.over(q), throughput);
            live = live & throughput.non_zero();
            // the lanes that go on take the new ray (the others keep theirs: they end or wait)
            V8::select(moved, throughput, V8::load(&lanes.throughput)).store(&mut lanes.throughput);
            V8::select(moved, point, V8::load(&lanes.from)).store(&mut lanes.from);
            moved.select(pdf, F8::load(&lanes.from_pdf)).store(&mut lanes.from_pdf);
            V8::select(moved, offset_origin(point, side), origin).store(&mut lanes.origin);
            V8::select(moved, wi, direction).store(&mut lanes.direction);
            moved.select(F8::splat(0.0), F8::load(&lanes.tmin)).store(&mut lanes.tmin);
            moved.select(F8::splat(f32::INFINITY), F8::load(&lanes.tmax)).store(&mut lanes.tmax);
            U8::select(moved, next_depth, depth).store(&mut lanes.depth);
            result.store(&mut lanes.result);
            rays.store(&mut lanes.rays);
            let (moved, live) = (moved.to_array(), live.to_array());
            for (has, moved) in lanes.has_from.iter_mut().zip(moved) {
                *has |= moved;
            }
            lanes.live = live;
            started.bits() & !M8::load(&live).bits()
        }

        /// Each lane's light (chosen by `pick` as [`Scene::sample_light`] chooses), as lanes.
        #[inline(always)]
        fn pick_lights(&self, pick: F8) -> LightLanes {
            let count = self.lights.len();
            if count == 1 {
                let l = &self.lights[0];
                return LightLanes {
                    center: V8::splat(l.center),
                    e1: V8::splat(l.e1),
                    e2: V8::splat(l.e2),
                    normal: V8::splat(l.normal),
                    radiance: V8::splat(l.radiance),
                    area: F8::splat(l.area),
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
                center: V8::load(&center),
                e1: V8::load(&e1),
                e2: V8::load(&e2),
                normal: V8::load(&normal),
                radiance: V8::load(&radiance),
                area: F8::load(&area),
            }
        }

        /// The nearest hits of eight rays within `(tmin, tmax]`, as [`Scene::intersect`] finds them: the
        /// rectangles' groups in order, then the cubes', a later group's hit at the same distance
        /// winning, and within a group the first lane.
        #[inline(always)]
        fn intersect(&self, o: V8, d: V8, tmin: F8, tmax: F8) -> Hits {
            let inf = F8::splat(f32::INFINITY);
            let mut hits = Hits { t: tmax, object: U8::splat(u32::MAX), normal: V8::splat(Vec3::ZERO) };
            for &(g, used) in &self.quads {
                let mut best = Hits { t: inf, object: U8::splat(0), normal: V8::splat(Vec3::ZERO) };
                for j in 0..used {
                    let t = quad_hit(g, j, o, d, tmin, hits.t);
                    let nearer = t.lt(best.t);
                    best.t = nearer.select(t, best.t);
                    best.object = U8::select(nearer, U8::splat(g.object[j]), best.object);
                    best.normal = V8::select(nearer, V8::splat_lane(&g.normal, j), best.normal);
                }
                let found = best.t.lt(inf);
                hits = Hits {
                    t: found.select(best.t, hits.t),
                    object: U8::select(found, best.object, hits.object),
                    normal: V8::select(found, best.normal, hits.normal),
                };
            }
            for &(g, used) in &self.boxes {
                let mut best = Hits { t: inf, object: U8::splat(0), normal: V8::splat(Vec3::ZERO) };
                for j in 0..used {
                    let (t, normal) = box_hit(g, j, o, d, tmin, hits.t);
                    let nearer = t.lt(best.t);
                    best.t = nearer.select(t, best.t);
                    best.object = U8::select(nearer, U8::splat(g.object[j]), best.object);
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
            let (zero, tmax, inf) = (F8::splat(0.0), F8::splat(tmax), F8::splat(f32::INFINITY));
            let mut blocked = M8::splat(false);
            for &(g, used) in &self.boxes {
                for j in 0..used {
                    blocked = blocked | box_hit(g, j, o, d, zero, tmax).0.lt(inf);
                }
            }
            // (the walls are tested only where a cube did not block)
            if wanted.and_not(blocked).any() {
                for &(g, used) in &self.quads {
                    for j in 0..used {
                        blocked = blocked | quad_hit(g, j, o, d, zero, tmax).lt(inf);
                    }
                }
            }
            blocked
        }

        /// [`crate::rng::SampleRng::uniform4x2`] of eight lanes: Philox4x32-10 of the counters
        /// `(sample, bounce, slot, 0)`, slots 0 and 1, under the keys `(pixel, seed)`, as eight
        /// floats (slot 0's four, then slot 1's).
        #[inline(always)]
        fn uniforms(&self, sample: U8, bounce: U8, pixel: U8, seed: u32) -> [F8; 8] {
            let zero = U8::splat(0);
            let mut c = [[sample, bounce, zero, zero], [sample, bounce, U8::splat(1), zero]];
            let (mut k0, mut k1) = (pixel, U8::splat(seed));
            for round in 0..10 {
                if round > 0 {
                    k0 = k0.wrapping_add(U8::splat(W0));
                    k1 = k1.wrapping_add(U8::splat(W1));
                }
                for b in &mut c {
                    let (hi0, lo0) = b[0].mul_hi_lo(M0);
                    let (hi1, lo1) = b[2].mul_hi_lo(M1);
                    *b = [hi1.xor(b[1]).xor(k0), lo1, hi0.xor(b[3]).xor(k1), lo0];
                }
            }
            let ([a0, a1, a2, a3], [b0, b1, b2, b3]) = (c[0], c[1]);
            [
                a0.unit_float(),
                a1.unit_float(),
                a2.unit_float(),
                a3.unit_float(),
                b0.unit_float(),
                b1.unit_float(),
                b2.unit_float(),
                b3.unit_float(),
            ]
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

    /// The hit of parallelogram `j` for eight rays, as [`QuadGroup`]'s lane `j` answers one ray.
    #[inline(always)]
    fn quad_hit(g: &QuadGroup, j: usize, o: V8, d: V8, tmin: F8, tmax: F8) -> F8 {
        let (center, normal) = (V8::splat_lane(&g.center, j), V8::splat_lane(&g.normal, j));
        let (f1, f2) = (V8::splat_lane(&g.f1, j), V8::splat_lane(&g.f2, j));
        let p = center - o;
        let denom = d.dot(normal);
        let t = p.dot(normal) / denom;
        // the hit relative to the center: o + t d − c
        let q = d.scale(t) - p;
        let (a, b) = (q.dot(f1), q.dot(f2));
        let one = F8::splat(1.0);
        let inside = t.gt(tmin) & t.le(tmax) & a.abs().le(one) & b.abs().le(one);
        inside.select(t, F8::splat(f32::INFINITY))
    }

    /// The hit of cube `j` for eight rays, as [`BoxGroup`]'s lane `j` answers one ray (its
    /// `hits_and_faces`), with the face's outward normal.
    #[inline(always)]
    fn box_hit(g: &BoxGroup, j: usize, o: V8, d: V8, tmin: F8, tmax: F8) -> (F8, V8) {
        let (mut near, mut far, mut local) = ([F8::splat(0.0); 3], [F8::splat(0.0); 3], [F8::splat(0.0); 3]);
        for i in 0..3 {
            let m = &g.linear[i];
            let lo =
                F8::splat(m[0][j]) * o.x + F8::splat(m[1][j]) * o.y + F8::splat(m[2][j]) * o.z + g.translation[i][j];
            let ld = F8::splat(m[0][j]) * d.x + F8::splat(m[1][j]) * d.y + F8::splat(m[2][j]) * d.z;
            let inv = 1.0 / ld;
            let (a, b) = ((-1.0 - lo) * inv, (1.0 - lo) * inv);
            // (NaN: the ray runs in the slab's plane)
            let dirty = a.is_nan() | b.is_nan();
            let a_first = a.lt(b);
            near[i] = dirty.select(F8::splat(f32::NEG_INFINITY), a_first.select(a, b));
            far[i] = dirty.select(F8::splat(f32::INFINITY), a_first.select(b, a));
            local[i] = ld;
        }
        let (tn, tf) = (near[0].if_greater(near[1]).if_greater(near[2]), far[0].if_less(far[1]).if_less(far[2]));
        let entering = tn.gt(tmin);
        let t = entering.select(tn, tf);
        let hit = (tn.le(tf) & t.gt(tmin) & t.le(tmax)).select(t, F8::splat(f32::INFINITY));
        let planes = [entering.select(near[0], far[0]), entering.select(near[1], far[1])];
        let (on_x, on_y) = (planes[0].eq(t), planes[1].eq(t));
        let along = on_x.select(local[0], on_y.select(local[1], local[2]));
        // the face: against the direction where the ray enters, along it where it leaves
        let zero = F8::splat(0.0);
        let plus = (entering & along.lt(zero)) | entering.not_then(along.gt(zero));
        let axes = g.normals[j];
        let n = V8::select(on_x, V8::splat(axes[0]), V8::select(on_y, V8::splat(axes[1]), V8::splat(axes[2])));
        (hit, V8::select(plus, n, -n))
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::Packets;
    use crate::render::{Counters, Film, RenderSettings, render_samples_with};
    use crate::shape::{Cuboid, Rectangle, Sphere};
    use crate::{Camera, FovAxis, Integrator, Material, Object, Scene, Shape};
    use glam::{Affine3A, Mat3, Quat, Vec3};
    use std::sync::atomic::Ordering;

    fn diffuse(r: f32, g: f32, b: f32) -> Material {
        Material::Diffuse { reflectance: Vec3::new(r, g, b) }
    }

    fn rectangle(center: Vec3, rotation: Quat, half: (f32, f32), material: Material, emission: Option<Vec3>) -> Object {
        let m = Mat3::from_quat(rotation) * Mat3::from_diagonal(Vec3::new(half.0, half.1, 1.0));
        Object {
            shape: Shape::Rectangle(Rectangle::new(Affine3A::from_mat3_translation(m, center)).unwrap()),
            material,
            emission,
        }
    }

    fn cube(center: Vec3, rotation: Quat, half: Vec3, material: Material) -> Object {
        let m = Mat3::from_quat(rotation) * Mat3::from_diagonal(half);
        Object {
            shape: Shape::Cuboid(Cuboid::new(Affine3A::from_mat3_translation(m, center)).unwrap()),
            material,
            emission: None,
        }
    }

    fn camera() -> Camera {
        Camera::look_at(Vec3::new(0.0, 0.0, 3.9), Vec3::ZERO, Vec3::Y, 39.3, FovAxis::X).unwrap()
    }

    /// A box of five walls lit by a small rectangle under its ceiling, with two turned cubes.
    fn box_scene() -> Scene {
        use std::f32::consts::FRAC_PI_2;
        let white = diffuse(0.73, 0.72, 0.71);
        let objects = vec![
            rectangle(Vec3::new(0.0, -1.0, 0.0), Quat::from_rotation_x(-FRAC_PI_2), (1.0, 1.0), white, None),
            rectangle(Vec3::new(0.0, 1.0, 0.0), Quat::from_rotation_x(FRAC_PI_2), (1.0, 1.0), white, None),
            rectangle(Vec3::new(0.0, 0.0, -1.0), Quat::IDENTITY, (1.0, 1.0), white, None),
            rectangle(
                Vec3::new(-1.0, 0.0, 0.0),
                Quat::from_rotation_y(FRAC_PI_2),
                (1.0, 1.0),
                diffuse(0.63, 0.06, 0.05),
                None,
            ),
            rectangle(
                Vec3::new(1.0, 0.0, 0.0),
                Quat::from_rotation_y(-FRAC_PI_2),
                (1.0, 1.0),
                diffuse(0.14, 0.45, 0.09),
                None,
            ),
            rectangle(
                Vec3::new(0.0, 0.99, 0.0),
                Quat::from_rotation_x(FRAC_PI_2),
                (0.23, 0.19),
                diffuse(0.0, 0.0, 0.0),
                Some(Vec3::new(18.4, 15.6, 8.0)),
            ),
            cube(Vec3::new(0.33, -0.7, 0.37), Quat::from_rotation_y(-0.3), Vec3::new(0.3, 0.3, 0.3), white),
            cube(Vec3::new(-0.33, -0.4, -0.28), Quat::from_rotation_y(0.33), Vec3::new(0.3, 0.6, 0.3), white),
        ];
        Scene::new(objects, camera()).unwrap()
    }

    /// Two lights of different sizes and tilts (one of them seen from behind by part of the
    /// scene), a rectangle that has an emission of zero (not a light, but weighed as one), and five
    /// cubes in two groups, some of them overlapping.
    fn two_light_scene() -> Scene {
        let objects = vec![
            rectangle(
                Vec3::new(0.0, -1.0, 0.0),
                Quat::from_rotation_x(-1.5),
                (1.2, 1.2),
                diffuse(0.5, 0.6, 0.7),
                Some(Vec3::ZERO),
            ),
            rectangle(
                Vec3::new(-0.5, 0.9, 0.2),
                Quat::from_rotation_x(1.2) * Quat::from_rotation_y(0.4),
                (0.3, 0.2),
                diffuse(0.2, 0.2, 0.2),
                Some(Vec3::new(9.0, 6.0, 3.0)),
            ),
            rectangle(
                Vec3::new(0.8, 0.2, -0.6),
                Quat::from_rotation_y(-0.9),
                (0.15, 0.4),
                diffuse(0.9, 0.9, 0.9),
                Some(Vec3::new(2.0, 5.0, 12.0)),
            ),
            cube(
                Vec3::new(0.3, -0.6, 0.3),
                Quat::from_rotation_y(-0.3),
                Vec3::new(0.25, 0.3, 0.2),
                diffuse(0.8, 0.8, 0.8),
            ),
            cube(
                Vec3::new(-0.35, -0.5, -0.3),
                Quat::from_rotation_z(0.4) * Quat::from_rotation_y(0.3),
                Vec3::new(0.2, 0.4, 0.3),
                diffuse(0.7, 0.3, 0.3),
            ),
            cube(
                Vec3::new(-0.2, 0.1, 0.4),
                Quat::from_rotation_x(0.7),
                Vec3::new(0.1, 0.1, 0.3),
                diffuse(0.3, 0.7, 0.3),
            ),
            cube(Vec3::new(0.5, 0.4, 0.0), Quat::IDENTITY, Vec3::new(0.15, 0.15, 0.15), diffuse(0.3, 0.3, 0.7)),
            cube(
                Vec3::new(0.45, 0.35, 0.1),
                Quat::from_rotation_z(0.8),
                Vec3::new(0.1, 0.25, 0.1),
                diffuse(0.95, 0.95, 0.2),
            ),
        ];
        Scene::new(objects, camera()).unwrap()
    }

    fn render_both(scene: &Scene, settings: &RenderSettings, passes: &[u32]) -> ((Film, u64), (Film, u64)) {
        let packets =
            Packets::new(scene, settings.integrator, settings.max_depth).expect("the scene is one for the lanes");
        let run = |lanes: Option<&Packets>| {
            let mut film = Film::new(settings.width, settings.height).unwrap();
            let counters = Counters::default();
            for &count in passes {
                render_samples_with(scene, settings, &mut film, count, Some(&counters), lanes).unwrap();
            }
            (film, counters.rays.load(Ordering::Relaxed))
        };
        (run(None), run(Some(&packets)))
    }

    fn avx2() -> bool {
        let yes = std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
        if !yes {
            eprintln!("SKIPPED: this CPU has no AVX2 and FMA, so the lanes are not used here");
        }
        yes
    }

    #[test]
    fn the_lanes_render_the_scalar_integrator_s_image_bit_for_bit() {
        if !avx2() {
            return;
        }
        for (name, scene) in [("box", box_scene()), ("two lights", two_light_scene())] {
            for integrator in [Integrator::Path, Integrator::LightOnly, Integrator::BsdfOnly] {
                for (max_depth, seed) in [(Some(8), 0), (Some(1), 1), (Some(2), 2), (Some(3), 3), (None, 4)] {
                    let settings = RenderSettings { width: 24, height: 20, spp: 5, max_depth, seed, integrator };
                    // two passes, as a checkpoint and a resume render them
                    let ((scalar, scalar_rays), (lanes, lane_rays)) = render_both(&scene, &settings, &[3, 2]);
                    let what = format!("{name}, {integrator:?}, depth {max_depth:?}, seed {seed}");
                    assert_eq!(scalar.samples, lanes.samples);
                    assert!(scalar.sums.iter().flatten().any(|&v| v > 0.0), "{what}: a black image tests little");
                    for (k, (a, b)) in scalar.sums.iter().zip(&lanes.sums).enumerate() {
                        assert!(
                            a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                            "{what}: pixel {k}: {a:?} vs {b:?}"
                        );
                    }
                    assert_eq!(scalar_rays, lane_rays, "{what}");
                }
            }
        }
    }

    #[test]
    fn many_samples_of_a_pixel_wait_for_each_other_in_the_ring() {
        // more samples a row than the ring holds, so that lanes finish far ahead of the row's
        // oldest sample
        if !avx2() {
            return;
        }
        let scene = box_scene();
        let settings =
            RenderSettings { width: 3, height: 2, spp: 700, max_depth: None, seed: 9, integrator: Integrator::Path };
        let ((scalar, a), (lanes, b)) = render_both(&scene, &settings, &[700]);
        assert_eq!(scalar, lanes);
        assert_eq!(a, b);
    }

    #[test]
    fn other_scenes_and_integrators_are_left_to_the_scalar_integrator() {
        let scene = box_scene();
        assert!(Packets::new(&scene, Integrator::Preview, Some(8)).is_none());
        assert!(Packets::new(&scene, Integrator::Normals, Some(8)).is_none());
        let mut objects = scene.objects().to_vec();
        objects[2].material = Material::Mirror { reflectance: Vec3::ONE };
        assert!(Packets::new(&Scene::new(objects, camera()).unwrap(), Integrator::Path, Some(8)).is_none());
        let mut objects = scene.objects().to_vec();
        objects[7] = Object {
            shape: Shape::Sphere(Sphere::new(Vec3::ZERO, 0.3).unwrap()),
            material: diffuse(0.5, 0.5, 0.5),
            emission: None,
        };
        assert!(Packets::new(&Scene::new(objects, camera()).unwrap(), Integrator::Path, Some(8)).is_none());
        let mut objects = scene.objects().to_vec();
        objects[6].emission = Some(Vec3::ONE);
        assert!(Packets::new(&Scene::new(objects, camera()).unwrap(), Integrator::Path, Some(8)).is_none());
        assert!(Packets::new(&Scene::new(Vec::new(), camera()).unwrap(), Integrator::Path, Some(8)).is_none());
        if avx2() {
            assert!(Packets::new(&scene, Integrator::Path, Some(8)).is_some());
        }
    }
}
