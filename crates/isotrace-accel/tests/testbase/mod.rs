//! The generic test base every acceleration structure runs against: random and adversarial scenes
//! of analytic spheres and boxes, adversarial rays, and brute force as ground truth.
//!
//! To add a structure, add its presets to [`all_structures`]; every test in `tests/` picks it up.

// Each test binary uses a different part of the base.
#![allow(dead_code)]

use glam::{DVec3, Vec3};
use isotrace_accel::bih::{Bih, BihOptions, LazyBih};
use isotrace_accel::bsp::{BspOptions, BspTree};
use isotrace_accel::bvh::{BuildOptions, Bvh, Quality, WideBvh};
use isotrace_accel::grid::{GridOptions, UniformGrid};
use isotrace_accel::kdtree::{KdOptions, KdTree};
use isotrace_accel::{
    Accelerator, AnyStructure, Hit, Ray, StructureKind, StructureStats, TraversalStats, may_be_visible,
};
use isotrace_geom::{Aabb, Frustum, Point3};
use std::collections::HashMap;

/// A primitive whose ray intersection the tests compute exactly (in `f64`).
#[derive(Clone, Copy, Debug)]
pub enum Shape {
    /// A sphere.
    Sphere { center: DVec3, radius: f64 },
    /// A solid axis-aligned box (possibly flat on some axis).
    Cuboid(Aabb),
}

impl Shape {
    pub fn bounds(&self) -> Aabb {
        match *self {
            Shape::Sphere { center, radius } => Aabb::around(center, radius),
            Shape::Cuboid(b) => b,
        }
    }

    /// The first parameter in `[ray.tmin, ray.tmax]` where the ray is on or in the shape.
    pub fn intersect(&self, ray: &Ray) -> Option<f32> {
        let o = ray.origin.as_dvec3();
        let d = ray.direction.as_dvec3();
        let t = match *self {
            Shape::Sphere { center, radius } => {
                let oc = o - center;
                let a = d.length_squared();
                if a.is_nan() || a <= 0.0 {
                    return None;
                }
                let b = oc.dot(d);
                let c = oc.length_squared() - radius * radius;
                let disc = b * b - a * c;
                if disc.is_nan() || disc < 0.0 {
                    return None;
                }
                let s = disc.sqrt();
                let (t0, t1) = ((-b - s) / a, (-b + s) / a);
                // The first root inside the interval (entering or, from inside, leaving).
                [t0, t1].into_iter().map(|t| t as f32).find(|&t| t >= ray.tmin && t <= ray.tmax)?
            }
            Shape::Cuboid(b) => {
                let mut near = f64::from(ray.tmin);
                let mut far = f64::from(ray.tmax);
                for axis in 0..3 {
                    if d[axis] == 0.0 {
                        if o[axis] < b.min[axis] || o[axis] > b.max[axis] {
                            return None;
                        }
                        continue;
                    }
                    let t1 = (b.min[axis] - o[axis]) / d[axis];
                    let t2 = (b.max[axis] - o[axis]) / d[axis];
                    near = near.max(t1.min(t2));
                    far = far.min(t1.max(t2));
                }
                if near.is_nan() || far.is_nan() || near > far {
                    return None;
                }
                let t = near as f32;
                if t >= ray.tmin && t <= ray.tmax { t } else { return None }
            }
        };
        Some(t)
    }
}

impl Shape {
    /// The distance from `p` to the solid shape (0 inside).
    pub fn distance(&self, p: DVec3) -> f64 {
        match *self {
            Shape::Sphere { center, radius } => ((p - center).length() - radius).max(0.0),
            Shape::Cuboid(b) => b.distance_squared_to(p).sqrt(),
        }
    }
}

/// The workspace's seeded test generator, so scenes are reproducible from a seed.
pub use isotrace_geom::test_random::SplitMix as Rng;

/// A scene: its shapes, their bounds and centroids.
pub struct Scene {
    pub name: String,
    pub shapes: Vec<Shape>,
    pub bounds: Vec<Aabb>,
    pub centroids: Vec<Point3>,
}

impl Scene {
    pub fn new(name: impl Into<String>, shapes: Vec<Shape>) -> Self {
        let bounds: Vec<Aabb> = shapes.iter().map(Shape::bounds).collect();
        let centroids = bounds.iter().map(Aabb::center).collect();
        Self { name: name.into(), shapes, bounds, centroids }
    }

    /// `n` random spheres and boxes (some flat) in `[-10, 10]³`.
    pub fn random(seed: u64, n: usize) -> Self {
        let mut rng = Rng(seed);
        let shapes = (0..n)
            .map(|_| {
                let center = rng.point(-10.0, 10.0);
                if rng.below(2) == 0 {
                    Shape::Sphere { center, radius: rng.range(0.05, 1.5) }
                } else {
                    let mut half = DVec3::new(rng.range(0.0, 1.5), rng.range(0.0, 1.5), rng.range(0.0, 1.5));
                    if rng.below(8) == 0 {
                        half[rng.below(3)] = 0.0;
                    }
                    Shape::Cuboid(Aabb::new(center - half, center + half))
                }
            })
            .collect();
        Self::new(format!("random(seed {seed}, n {n})"), shapes)
    }

    /// Shapes of different sizes all centered on one point: no SAH split exists.
    pub fn equal_centroids(n: usize) -> Self {
        let c = DVec3::new(1.0, -2.0, 0.5);
        let shapes = (0..n)
            .map(|i| {
                let s = 0.1 + i as f64 * 0.07;
                if i % 2 == 0 {
                    Shape::Sphere { center: c, radius: s }
                } else {
                    Shape::Cuboid(Aabb::new(c - DVec3::new(s, 0.5 * s, 2.0 * s), c + DVec3::new(s, 0.5 * s, 2.0 * s)))
                }
            })
            .collect();
        Self::new(format!("equal centroids (n {n})"), shapes)
    }

    /// A grid of unit boxes touching face to face (shared faces, exact coordinates).
    pub fn touching_boxes(side: usize) -> Self {
        let mut shapes = Vec::new();
        for x in 0..side {
            for y in 0..side {
                for z in 0..side {
                    let min = DVec3::new(x as f64, y as f64, z as f64);
                    if (x + y + z) % 3 != 0 {
                        shapes.push(Shape::Cuboid(Aabb::new(min, min + DVec3::ONE)));
                    }
                }
            }
        }
        Self::new(format!("touching boxes ({side}³ grid)"), shapes)
    }

    /// The scenes every structure is tested on.
    pub fn standard_set() -> Vec<Scene> {
        vec![
            Scene::new("empty", vec![]),
            Scene::random(1, 1),
            Scene::random(2, 2),
            Scene::random(3, 17),
            Scene::random(4, 300),
            Scene::random(5, 2000),
            Scene::equal_centroids(1),
            Scene::equal_centroids(40),
            Scene::touching_boxes(5),
        ]
    }

    /// The ground truth closest hit: the smallest `t` over all shapes.
    pub fn brute_closest(&self, ray: &Ray) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        for (i, s) in self.shapes.iter().enumerate() {
            if let Some(t) = s.intersect(ray)
                && best.is_none_or(|b| t < b.t)
            {
                best = Some(Hit { primitive: i as u32, t });
            }
        }
        best
    }

    /// The ground truth of occlusion.
    pub fn brute_any(&self, ray: &Ray) -> bool {
        self.shapes.iter().any(|s| s.intersect(ray).is_some())
    }

    /// Ground truth of broad-phase collision: every pair `a < b` with overlapping boxes, sorted.
    pub fn brute_pairs(&self) -> Vec<(u32, u32)> {
        let mut pairs = Vec::new();
        for a in 0..self.bounds.len() {
            for b in a + 1..self.bounds.len() {
                if self.bounds[a].overlaps(&self.bounds[b]) {
                    pairs.push((a as u32, b as u32));
                }
            }
        }
        pairs
    }

    /// Ground truth of the nearest shape to `p`: its distance.
    pub fn brute_nearest_distance(&self, p: DVec3) -> Option<f64> {
        self.shapes.iter().map(|s| s.distance(p)).min_by(f64::total_cmp)
    }

    /// Random, axis-parallel, inside-box, grazing and finite-interval rays for this scene.
    pub fn rays(&self, seed: u64, count: usize) -> Vec<Ray> {
        let mut rng = Rng(seed);
        let mut rays = Vec::with_capacity(count);
        let axes = [DVec3::X, DVec3::Y, DVec3::Z];
        while rays.len() < count {
            let kind = rng.below(6);
            let b = if self.bounds.is_empty() {
                Aabb::around(DVec3::ZERO, 1.0)
            } else {
                self.bounds[rng.below(self.bounds.len())]
            };
            let (o, d, tmin, tmax) = match kind {
                // Random rays from around the scene.
                0 => (rng.point(-15.0, 15.0), rng.direction(), 0.0, f64::INFINITY),
                // Axis-parallel, sometimes from exactly a box's face plane.
                1 => {
                    let axis = rng.below(3);
                    let mut o = rng.point(-12.0, 12.0);
                    let other = (axis + 1 + rng.below(2)) % 3;
                    if rng.below(2) == 0 {
                        o[other] = if rng.below(2) == 0 { b.min[other] } else { b.max[other] };
                    }
                    let sign = if rng.below(2) == 0 { 1.0 } else { -1.0 };
                    (o, axes[axis] * sign, 0.0, f64::INFINITY)
                }
                // From inside a primitive's box.
                2 => {
                    let o = b.min + (b.max - b.min) * DVec3::new(rng.unit(), rng.unit(), rng.unit());
                    (o, rng.direction(), 0.0, f64::INFINITY)
                }
                // Grazing: in the plane of one of a box's faces, through the face.
                3 => {
                    let axis = rng.below(3);
                    let mut target = b.center();
                    target[axis] = if rng.below(2) == 0 { b.min[axis] } else { b.max[axis] };
                    let mut d = rng.direction();
                    d[axis] = 0.0;
                    if d.length_squared() < 1e-6 {
                        d = axes[(axis + 1) % 3];
                    }
                    let d = d.normalize();
                    (target - d * 20.0, d, 0.0, f64::INFINITY)
                }
                // Along a box edge.
                4 => {
                    let axis = rng.below(3);
                    let mut o = if rng.below(2) == 0 { b.min } else { b.max };
                    o[axis] -= 25.0;
                    (o, axes[axis], 0.0, f64::INFINITY)
                }
                // Finite intervals, including zero-length ones.
                _ => {
                    let tmin = rng.range(0.0, 10.0);
                    let tmax = if rng.below(3) == 0 { tmin } else { tmin + rng.range(0.0, 10.0) };
                    (rng.point(-12.0, 12.0), rng.direction(), tmin, tmax)
                }
            };
            rays.push(Ray::with_range(o.as_vec3(), d.as_vec3(), tmin as f32, tmax as f32));
        }
        rays
    }
}

/// Rays that are invalid (NaN, zero, infinite parts): every structure must miss them without panicking.
pub fn invalid_rays() -> Vec<Ray> {
    let nan = f32::NAN;
    vec![
        Ray::with_range(Vec3::ZERO, Vec3::ZERO, 0.0, f32::INFINITY),
        Ray::with_range(Vec3::ZERO, Vec3::new(nan, 0.0, 1.0), 0.0, f32::INFINITY),
        Ray::with_range(Vec3::splat(nan), Vec3::X, 0.0, f32::INFINITY),
        Ray::with_range(Vec3::ZERO, Vec3::X, nan, f32::INFINITY),
        Ray::with_range(Vec3::ZERO, Vec3::X, 0.0, nan),
        Ray::with_range(Vec3::ZERO, Vec3::X, 2.0, 1.0),
        Ray::with_range(Vec3::ZERO, Vec3::new(f32::INFINITY, 0.0, 0.0), 0.0, 1.0),
        Ray::with_range(Vec3::new(f32::INFINITY, 0.0, 0.0), Vec3::X, 0.0, 1.0),
    ]
}

/// What the test base needs from a structure: [`Accelerator`] made object safe, so presets of all
/// structures sit in one list. Every `Accelerator` is one.
pub trait UnderTest {
    fn closest(&self, ray: &Ray, intersect: &dyn Fn(u32, &Ray) -> Option<f32>) -> Option<Hit>;
    fn closest_stats(
        &self,
        ray: &Ray,
        stats: &mut TraversalStats,
        intersect: &dyn Fn(u32, &Ray) -> Option<f32>,
    ) -> Option<Hit>;
    fn any(&self, ray: &Ray, intersect: &dyn Fn(u32, &Ray) -> Option<f32>) -> Option<Hit>;
    fn closest_batch(
        &self,
        rays: &[Ray],
        out: &mut [Option<Hit>],
        intersect: &(dyn Fn(u32, &Ray) -> Option<f32> + Sync),
    );
    fn any_batch(&self, rays: &[Ray], out: &mut [bool], intersect: &(dyn Fn(u32, &Ray) -> Option<f32> + Sync));
    fn refit(&mut self, bounds: &[Aabb], centroids: &[Point3]) -> Result<(), String>;
    fn overlapping_pairs(&self, bounds: &[Aabb]) -> Vec<(u32, u32)>;
    fn overlapping(&self, bounds: &[Aabb], query: &Aabb) -> Vec<u32>;
    fn cull(&self, bounds: &[Aabb], frustum: &Frustum) -> Vec<u32>;
    fn nearest(&self, point: DVec3, distance: &dyn Fn(u32) -> f64) -> Option<(u32, f64)>;
    fn validate(&self, bounds: &[Aabb]) -> Result<(), String>;
    fn stats(&self) -> StructureStats;
    fn name(&self) -> &'static str;
}

impl<T: Accelerator> UnderTest for T {
    fn closest(&self, ray: &Ray, intersect: &dyn Fn(u32, &Ray) -> Option<f32>) -> Option<Hit> {
        self.closest_hit(ray, intersect)
    }
    fn closest_stats(
        &self,
        ray: &Ray,
        stats: &mut TraversalStats,
        intersect: &dyn Fn(u32, &Ray) -> Option<f32>,
    ) -> Option<Hit> {
        self.closest_hit_with_stats(ray, stats, intersect)
    }
    fn any(&self, ray: &Ray, intersect: &dyn Fn(u32, &Ray) -> Option<f32>) -> Option<Hit> {
        self.any_hit(ray, intersect)
    }
    fn closest_batch(
        &self,
        rays: &[Ray],
        out: &mut [Option<Hit>],
        intersect: &(dyn Fn(u32, &Ray) -> Option<f32> + Sync),
    ) {
        self.closest_hits(rays, out, intersect)
    }
    fn any_batch(&self, rays: &[Ray], out: &mut [bool], intersect: &(dyn Fn(u32, &Ray) -> Option<f32> + Sync)) {
        self.any_hits(rays, out, intersect)
    }
    fn refit(&mut self, bounds: &[Aabb], centroids: &[Point3]) -> Result<(), String> {
        Accelerator::refit(self, bounds, centroids).map_err(|e| e.to_string())
    }
    fn overlapping_pairs(&self, bounds: &[Aabb]) -> Vec<(u32, u32)> {
        let mut pairs = Vec::new();
        Accelerator::overlapping_pairs(self, bounds, &mut pairs);
        pairs
    }
    fn overlapping(&self, bounds: &[Aabb], query: &Aabb) -> Vec<u32> {
        let mut found = Vec::new();
        self.for_each_overlapping(bounds, query, |p| found.push(p));
        found
    }
    fn cull(&self, bounds: &[Aabb], frustum: &Frustum) -> Vec<u32> {
        let mut visible = Vec::new();
        Accelerator::cull(self, bounds, frustum, &mut visible);
        visible
    }
    fn nearest(&self, point: DVec3, distance: &dyn Fn(u32) -> f64) -> Option<(u32, f64)> {
        Accelerator::nearest(self, point, f64::INFINITY, distance).map(|n| (n.primitive, n.distance))
    }
    fn validate(&self, bounds: &[Aabb]) -> Result<(), String> {
        Accelerator::validate(self, bounds).map_err(|e| e.to_string())
    }
    fn stats(&self) -> StructureStats {
        Accelerator::stats(self)
    }
    fn name(&self) -> &'static str {
        Accelerator::name(self)
    }
}

/// A named way to build a structure from bounds and centroids.
pub type Builder = Box<dyn Fn(&[Aabb], &[Point3]) -> Result<Box<dyn UnderTest>, String>>;

/// A built structure, boxed for the list, or its error as text.
fn boxed<T: UnderTest + 'static, E: std::fmt::Display>(built: Result<T, E>) -> Result<Box<dyn UnderTest>, String> {
    built.map(|s| Box::new(s) as Box<dyn UnderTest>).map_err(|e| e.to_string())
}

/// Every structure and preset under test: each name of `StructureKind::NAMES` as the run-time
/// choice builds it (so a new structure in that enum is tested without a line here), then the
/// presets that name does not cover.
pub fn all_structures() -> Vec<(String, Builder)> {
    let mut all: Vec<(String, Builder)> = StructureKind::NAMES
        .iter()
        .map(|&name| {
            let kind: StructureKind = name.parse().expect("every listed name parses");
            (
                name.to_owned(),
                Box::new(move |b: &[Aabb], c: &[Point3]| boxed(AnyStructure::build(kind, b, c))) as Builder,
            )
        })
        .collect();
    let presets: [(&str, Builder); 11] = [
        ("bvh2 fast", Box::new(|b, c| boxed(Bvh::build(b, c, Quality::Fast.into())))),
        ("bvh2 high", Box::new(|b, c| boxed(Bvh::build(b, c, Quality::High.into())))),
        ("bvh fast", Box::new(|b, c| boxed(WideBvh::build(b, c, Quality::Fast.into())))),
        ("bvh high", Box::new(|b, c| boxed(WideBvh::build(b, c, Quality::High.into())))),
        (
            "bvh padded",
            Box::new(|b, c| {
                let mut wide = WideBvh::build(b, c, BuildOptions::from(Quality::Medium)).map_err(|e| e.to_string())?;
                wide.pad_leaves(4);
                Ok(Box::new(wide) as Box<dyn UnderTest>)
            }),
        ),
        ("bih paper", Box::new(|b, c| boxed(Bih::build(b, c, BihOptions::paper())))),
        ("bih small leaves", Box::new(|b, c| boxed(Bih::build(b, c, BihOptions::default().with_max_leaf_size(1))))),
        ("lazy bih paper", Box::new(|b, c| boxed(LazyBih::build(b, c, BihOptions::paper())))),
        (
            "kdtree shallow",
            Box::new(|b, c| {
                boxed(KdTree::build(b, c, KdOptions { max_depth: Some(4), max_leaf_size: 16, ..KdOptions::default() }))
            }),
        ),
        ("grid coarse", Box::new(|b, c| boxed(UniformGrid::build(b, c, GridOptions::coarse())))),
        (
            "bsp big leaves",
            Box::new(|b, c| boxed(BspTree::build(b, c, BspOptions::default().with_leaf_size(8).with_candidates(4)))),
        ),
    ];
    all.extend(presets.into_iter().map(|(n, f)| (n.to_owned(), f)));
    all
}

/// Checks one structure against brute force on `rays`: same hit (or an equally close one), `t`
/// within 1e-5 relative, the same occlusion answer; invalid rays miss.
pub fn check_agreement(structure: &dyn UnderTest, scene: &Scene, rays: &[Ray]) -> Result<(), String> {
    let intersect = |prim: u32, ray: &Ray| scene.shapes[prim as usize].intersect(ray);
    for (k, ray) in rays.iter().enumerate() {
        let got = structure.closest(ray, &intersect);
        let occluded = structure.any(ray, &intersect);
        if !ray.is_valid() {
            if got.is_some() || occluded.is_some() {
                return Err(format!("invalid ray {k} {ray:?} hit {got:?} / {occluded:?}"));
            }
            continue;
        }
        let want = scene.brute_closest(ray);
        match (want, got) {
            (None, None) => {}
            (Some(w), Some(g)) => {
                let tolerance = 1e-5 * w.t.abs().max(1.0);
                if (w.t - g.t).abs() > tolerance {
                    return Err(format!("ray {k} {ray:?}: brute force {w:?}, structure {g:?}"));
                }
                // A different primitive is fine only when it is hit equally close (a tie).
                if w.primitive != g.primitive {
                    let t = scene.shapes[g.primitive as usize].intersect(ray);
                    if t.is_none_or(|t| (t - w.t).abs() > tolerance) {
                        return Err(format!("ray {k} {ray:?}: brute force {w:?}, structure {g:?} (t {t:?})"));
                    }
                }
            }
            (w, g) => return Err(format!("ray {k} {ray:?}: brute force {w:?}, structure {g:?}")),
        }
        if occluded.is_some() != want.is_some() {
            return Err(format!("ray {k} {ray:?}: any hit {occluded:?}, brute force {want:?}"));
        }
        if let Some(h) = occluded
            && scene.shapes[h.primitive as usize].intersect(ray).is_none()
        {
            return Err(format!("ray {k} {ray:?}: any hit reports {h:?}, which the ray misses"));
        }
    }
    // Batches agree with single queries.
    let mut batch = vec![None; rays.len()];
    structure.closest_batch(rays, &mut batch, &intersect);
    let mut batch_any = vec![false; rays.len()];
    structure.any_batch(rays, &mut batch_any, &intersect);
    for (k, ray) in rays.iter().enumerate() {
        let single = structure.closest(ray, &intersect);
        if batch[k] != single || batch_any[k] != structure.any(ray, &intersect).is_some() {
            return Err(format!(
                "ray {k} {ray:?}: batch {:?} / {} differs from single {single:?}",
                batch[k], batch_any[k]
            ));
        }
    }
    Ok(())
}

/// Checks broad-phase pairs and nearest queries against brute force.
pub fn check_spatial_queries(structure: &dyn UnderTest, scene: &Scene, seed: u64, points: usize) -> Result<(), String> {
    let pairs = structure.overlapping_pairs(&scene.bounds);
    let want = scene.brute_pairs();
    if pairs != want {
        let missing: Vec<_> = want.iter().filter(|p| !pairs.contains(p)).take(5).collect();
        let extra: Vec<_> = pairs.iter().filter(|p| !want.contains(p)).take(5).collect();
        return Err(format!("{} pairs, brute force {}; missing {missing:?}, extra {extra:?}", pairs.len(), want.len()));
    }
    let mut rng = Rng(seed);
    // Box queries: every primitive whose box meets the query, each once.
    for _ in 0..points.min(50) {
        let query = Aabb::around(rng.point(-12.0, 12.0), rng.range(0.0, 4.0));
        let mut got = structure.overlapping(&scene.bounds, &query);
        let reported = got.len();
        got.sort_unstable();
        got.dedup();
        let want: Vec<u32> =
            (0..scene.bounds.len() as u32).filter(|&p| scene.bounds[p as usize].overlaps(&query)).collect();
        if got != want || reported != want.len() {
            return Err(format!(
                "box query {query:?}: {reported} reported, {} distinct, brute force {}",
                got.len(),
                want.len()
            ));
        }
    }
    // Frustum culling: never drops a box the frustum holds a point of; never keeps one it is sure is out.
    for _ in 0..points.min(30) {
        let eye = rng.point(-15.0, 15.0);
        let far = if rng.below(4) == 0 { f64::INFINITY } else { rng.range(1.0, 30.0) };
        let Some(frustum) = Frustum::perspective(
            eye,
            rng.direction(),
            rng.direction(),
            rng.range(0.2, 2.5),
            rng.range(0.5, 2.0),
            rng.range(0.0, 1.0),
            far,
        ) else {
            continue;
        };
        let visible = structure.cull(&scene.bounds, &frustum);
        let hull = frustum.bounding_box();
        let want: Vec<u32> = (0..scene.bounds.len() as u32)
            .filter(|&p| may_be_visible(&frustum, hull.as_ref(), &scene.bounds[p as usize]))
            .collect();
        if visible != want {
            return Err(format!("culling: {} visible, brute force {}", visible.len(), want.len()));
        }
    }
    for k in 0..points {
        let p = if k % 3 == 0 && !scene.bounds.is_empty() {
            scene.bounds[rng.below(scene.bounds.len())].center()
        } else {
            rng.point(-14.0, 14.0)
        };
        let got = structure.nearest(p, &|prim| scene.shapes[prim as usize].distance(p));
        let want = scene.brute_nearest_distance(p);
        match (got, want) {
            (None, None) => {}
            (Some((prim, d)), Some(w)) if d == w && scene.shapes[prim as usize].distance(p) == d => {}
            _ => return Err(format!("nearest to {p:?}: structure {got:?}, brute force distance {want:?}")),
        }
    }
    Ok(())
}

/// A closed, consistently oriented sphere: an octahedron subdivided `levels` times, its vertices
/// pushed onto the sphere of `radius` about `center`; shared vertices are shared indices.
pub fn sphere_mesh(levels: u32, center: Vec3, radius: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut vertices = vec![Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
    let mut faces: Vec<[u32; 3]> =
        vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
    for _ in 0..levels {
        let mut middle: HashMap<(u32, u32), u32> = HashMap::new();
        let mut mid = |a: u32, b: u32, vertices: &mut Vec<Vec3>| {
            *middle.entry((a.min(b), a.max(b))).or_insert_with(|| {
                vertices.push(((vertices[a as usize] + vertices[b as usize]) / 2.0).normalize());
                vertices.len() as u32 - 1
            })
        };
        let mut next = Vec::with_capacity(faces.len() * 4);
        for [a, b, c] in faces {
            let (ab, bc, ca) = (mid(a, b, &mut vertices), mid(b, c, &mut vertices), mid(c, a, &mut vertices));
            next.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
        }
        faces = next;
    }
    (vertices.into_iter().map(|v| center + radius * v).collect(), faces)
}
