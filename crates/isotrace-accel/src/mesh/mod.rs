//! Ray queries against a triangle mesh: a structure ([`AnyStructure`], by default the BVH) over the triangles' bounds, each triangle tested
//! with the watertight ray-triangle test of Woop, Benthin and Wald 2013 ([`isotrace_geom::Triangle`]),
//! so that no ray slips through an edge or a vertex two triangles share.
//!
//! The ray's shear and permutation are computed once a query ([`ShearedRay`]), not once a triangle.
//! Batches ([`MeshAccel::intersect_range`] and the `_many` forms) on the BVH trace eight rays at a
//! time as a packet when they share an octant ([`crate::bvh::packet`]), with the same answers.
//! A closest-hit query finds the nearest triangle's distance by traversal, then tests that one
//! triangle again for its barycentric coordinates.
//!
//! The BVH of a mesh (at medium and high quality) is built with spatial splits (Stich et al. 2009,
//! [`WideBvh::build_spatial`] with [`Triangle::split_bounds`]): a large triangle is referenced from
//! each part of space it crosses, with the box of its part there. Box queries (pairs, culling) then
//! go through a BVH without splits, made on first use. Any-hit queries (shadow rays) first walk a
//! small BVH of the mesh's largest triangles ([`MeshAccel::occluder_count`]), when a few triangles
//! hold a third of its area (the walls and floor of a building): a ray that hits one of them is
//! done, without the main tree's walk down to the pieces of those triangles. Packets (coherent
//! rays) skip that step.
//!
//! ```
//! use isotrace_accel::{MeshAccel, Ray, bvh::Quality};
//! use glam::Vec3;
//! // one triangle in the plane z = 0
//! let vertices = [Vec3::ZERO, Vec3::X, Vec3::Y];
//! let accel = MeshAccel::new(&vertices, &[[0, 1, 2]], Quality::Medium).unwrap();
//! let hit = accel.intersect(&Ray::new(Vec3::new(0.25, 0.25, 2.0), -Vec3::Z)).unwrap();
//! assert_eq!((hit.primitive, hit.t), (0, 2.0));
//! assert!((hit.u - 0.25).abs() < 1e-6 && (hit.v - 0.25).abs() < 1e-6);
//! assert!(accel.occluded(&Ray::new(Vec3::new(0.25, 0.25, 2.0), -Vec3::Z)));
//! assert!(accel.intersect(&Ray::new(Vec3::new(2.0, 2.0, 2.0), -Vec3::Z)).is_none());
//! ```

use crate::BuildError;
use crate::any::{AnyStructure, StructureKind};
use crate::bvh::{BuildOptions, LaneTest, PAD, ScalarLanes, WideBvh};
use crate::{Accelerator, Ray, StructureStats, TraversalStats};
use glam::Vec3;
#[cfg(target_arch = "x86_64")]
use isotrace_geom::cpu::Avx2;
use isotrace_geom::{Aabb, Frustum, Point3, ShearedRay, Triangle, Triangle4, TriangleHit};
use rayon::prelude::*;
use std::sync::OnceLock;

#[cfg(target_arch = "x86_64")]
mod simd;

/// A ray's hit on a mesh: the distance along the ray, the triangle, and the barycentric
/// coordinates of the hit point, `(1 − u − v)·a + u·b + v·c`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshHit {
    /// The ray parameter of the hit.
    pub t: f32,
    /// The index of the triangle in the faces given to [`MeshAccel::new`].
    pub primitive: u32,
    /// The barycentric coordinate toward the triangle's second vertex.
    pub u: f32,
    /// The barycentric coordinate toward the triangle's third vertex.
    pub v: f32,
}

/// Rays a parallel batch hands to one task.
const BATCH: usize = 256;

/// The point of a mesh nearest to a query point ([`MeshAccel::nearest`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshNearest {
    /// The triangle the nearest point lies on.
    pub primitive: u32,
    /// The distance from the query point.
    pub distance: f64,
    /// The nearest point.
    pub point: Point3,
    /// Its barycentric weight of the triangle's second vertex.
    pub u: f64,
    /// Its barycentric weight of the third vertex.
    pub v: f64,
}

/// What [`MeshAccel::new`] refuses.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MeshAccelError {
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {vertex}, but there are only {vertices} vertices")]
    VertexOutOfRange {
        /// The face.
        face: usize,
        /// The vertex index it holds.
        vertex: u32,
        /// The number of vertices.
        vertices: usize,
    },
    /// A vertex has a NaN or infinite coordinate.
    #[error("vertex {vertex} is not finite: {position:?}")]
    NonFiniteVertex {
        /// The vertex.
        vertex: usize,
        /// Its position.
        position: [f32; 3],
    },
    /// The BVH could not be built.
    #[error(transparent)]
    Build(#[from] BuildError),
}

/// A triangle mesh ready for ray queries.
#[derive(Debug)]
pub struct MeshAccel {
    triangles: Vec<Triangle>,
    /// The triangles' boxes, made when first asked for.
    bounds: OnceLock<Vec<Aabb>>,
    /// For a BVH with spatial splits (whose leaf boxes hold parts of triangles): a BVH without
    /// splits for the box queries, made when first asked for.
    box_tree: OnceLock<WideBvh>,
    structure: AnyStructure,
    /// For the 8-wide BVH: its leaves' triangles four to a block, in the order of its (padded)
    /// primitive index array, so a leaf is tested on SIMD lanes without indirection.
    blocks: Vec<Triangle4>,
    /// For the 8-wide BVH: where triangle `i` is in the blocks (`blocks[s / 4]`, lane `s % 4`); the
    /// triangle list is then empty.
    slots: Vec<u32>,
    /// The number of triangles.
    count: usize,
    /// For the 8-wide BVH of a mesh whose area is concentrated in few large triangles: those
    /// triangles under a BVH of their own, which any-hit queries walk first.
    occluders: Option<Occluders>,
}

/// The largest triangles of a mesh under a small wide BVH of their own (its primitive index array
/// holds the triangles' indices in the mesh), with their SIMD blocks.
#[derive(Debug)]
struct Occluders {
    tree: WideBvh,
    blocks: Vec<Triangle4>,
}

/// The share of a mesh's area the occluders must hold.
const OCCLUDER_AREA_SHARE: f64 = 1.0 / 3.0;

/// The most occluders a mesh of `n` triangles gets (more would cost the rays that miss them too
/// much): 1/256 of its triangles, at least 16.
fn occluder_limit(n: usize) -> usize {
    (n / 256).max(16)
}

/// The fewest largest triangles holding [`OCCLUDER_AREA_SHARE`] of the mesh's area, largest first
/// (ties by index), if there are at most [`occluder_limit`] of them; none otherwise.
fn choose_occluders(triangles: &[Triangle]) -> Vec<u32> {
    let areas: Vec<f64> = triangles.iter().map(|t| f64::from((t.b - t.a).cross(t.c - t.a).length())).collect();
    let total: f64 = areas.iter().sum();
    if !(total > 0.0 && total.is_finite()) {
        return Vec::new();
    }
    let larger_first = |a: &u32, b: &u32| areas[*b as usize].total_cmp(&areas[*a as usize]).then(a.cmp(b));
    let limit = occluder_limit(triangles.len());
    let mut order: Vec<u32> = (0..triangles.len() as u32).collect();
    if order.len() > limit {
        order.select_nth_unstable_by(limit, larger_first);
        order.truncate(limit);
    }
    order.sort_unstable_by(larger_first);
    let mut held = 0.0;
    for (k, &p) in order.iter().enumerate() {
        held += areas[p as usize];
        if held >= OCCLUDER_AREA_SHARE * total {
            order.truncate(k + 1);
            return order;
        }
    }
    Vec::new()
}

impl Occluders {
    /// The occluders of `triangles` (see [`choose_occluders`]), or `None` when the mesh has none.
    fn new(triangles: &[Triangle]) -> Result<Option<Self>, BuildError> {
        let chosen = choose_occluders(triangles);
        if chosen.is_empty() {
            return Ok(None);
        }
        let bounds: Vec<Aabb> = chosen.iter().map(|&p| triangles[p as usize].bounds()).collect();
        let centroids: Vec<Point3> = bounds.iter().map(Aabb::center).collect();
        let mut tree = WideBvh::build(&bounds, &centroids, BuildOptions::default().with_leaf_block(2))?;
        tree.pad_leaves(4);
        let blocks = tree
            .primitive_indices
            .chunks(4)
            .map(|slots| {
                let four: Vec<Triangle> =
                    slots.iter().take_while(|&&p| p != PAD).map(|&p| triangles[chosen[p as usize] as usize]).collect();
                Triangle4::new(&four)
            })
            .collect();
        for p in tree.primitive_indices.iter_mut().filter(|p| **p != PAD) {
            *p = chosen[*p as usize];
        }
        Ok(Some(Self { tree, blocks }))
    }

    /// Heap bytes.
    fn bytes(&self) -> usize {
        self.tree.stats().bytes + self.blocks.capacity() * size_of::<Triangle4>()
    }
}

impl MeshAccel {
    /// Builds the structure `kind` (a [`crate::bvh::Quality`] for the BVH at that quality) over the
    /// triangles `faces` (indices into `vertices`).
    /// Degenerate (zero-area) triangles are kept; they are never hit. Refuses indices out of range
    /// and vertices that are not finite.
    pub fn new(vertices: &[Vec3], faces: &[[u32; 3]], kind: impl Into<StructureKind>) -> Result<Self, MeshAccelError> {
        if let Some((vertex, p)) = vertices.iter().enumerate().find(|(_, p)| !p.is_finite()) {
            return Err(MeshAccelError::NonFiniteVertex { vertex, position: p.to_array() });
        }
        let mut triangles = Vec::with_capacity(faces.len());
        for (face, f) in faces.iter().enumerate() {
            if let Some(&vertex) = f.iter().find(|&&v| v as usize >= vertices.len()) {
                return Err(MeshAccelError::VertexOutOfRange { face, vertex, vertices: vertices.len() });
            }
            triangles.push(Triangle::new(vertices[f[0] as usize], vertices[f[1] as usize], vertices[f[2] as usize]));
        }
        let bounds: Vec<_> = triangles.par_iter().map(Triangle::bounds).collect();
        let centroids: Vec<Point3> = bounds.par_iter().map(|b| b.center()).collect();
        let kind = kind.into();
        let mut structure = match kind {
            StructureKind::Bsp => {
                let corners: Vec<[Point3; 3]> =
                    triangles.iter().map(|t| [t.a.as_dvec3(), t.b.as_dvec3(), t.c.as_dvec3()]).collect();
                AnyStructure::build_for_triangles(kind, &corners, &bounds, &centroids)?
            }
            // leaves are tested four triangles at a time; the build counts leaf costs in pairs of
            // triangles, between one by one (which leaves blocks of four half empty) and blocks of
            // four (which makes leaves too large for primary rays), for less memory at the same
            // speed; spatial splits cut the references of large triangles (floors, walls) at the
            // planes where they cross (see the quality presets for when they pay)
            StructureKind::Bvh(q) => {
                let clip = |p: u32, axis: usize, position: f64, part: &Aabb| {
                    triangles[p as usize].split_bounds(axis, position, part)
                };
                AnyStructure::Bvh(WideBvh::build_spatial(&bounds, BuildOptions::from(q).with_leaf_block(2), &clip)?)
            }
            _ => AnyStructure::build(kind, &bounds, &centroids)?,
        };
        let mut blocks = Vec::new();
        let mut slots = Vec::new();
        let mut occluders = None;
        let count = triangles.len();
        if let AnyStructure::Bvh(wide) = &mut structure {
            occluders = Occluders::new(&triangles)?;
            wide.pad_leaves(4);
            blocks = wide
                .primitive_indices
                .par_chunks(4)
                .map(|slots| {
                    let four: Vec<Triangle> =
                        slots.iter().take_while(|&&p| p != PAD).map(|&p| triangles[p as usize]).collect();
                    Triangle4::new(&four)
                })
                .collect();
            // the blocks hold every triangle: keep only where each one is
            slots = vec![0u32; count];
            for (slot, &p) in wide.primitive_indices.iter().enumerate() {
                if p != PAD {
                    slots[p as usize] = slot as u32;
                }
            }
            triangles = Vec::new();
        }
        // the boxes are made again when a box query first needs them (most uses only trace rays)
        drop(bounds);
        Ok(Self {
            triangles,
            count,
            bounds: OnceLock::new(),
            box_tree: OnceLock::new(),
            structure,
            blocks,
            slots,
            occluders,
        })
    }

    /// Triangle `prim`: from the triangle list, or (for the BVH, which keeps none) from its block.
    #[inline]
    fn triangle(&self, prim: u32) -> Triangle {
        match self.triangles.get(prim as usize) {
            Some(t) => *t,
            None => {
                let slot = self.slots[prim as usize] as usize;
                self.blocks[slot / 4].triangle(slot % 4)
            }
        }
    }

    /// The number of triangles.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether there are no triangles (every ray misses).
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The structure (for its statistics, `validate` or the queries of [`Accelerator`]).
    pub fn structure(&self) -> &AnyStructure {
        &self.structure
    }

    /// The triangles' boxes the structure was built over (what its box queries and `validate` take);
    /// made again on first use, in parallel, since ray queries never need them.
    pub fn bounds(&self) -> &[Aabb] {
        self.boxes()
    }

    fn boxes(&self) -> &[Aabb] {
        self.bounds.get_or_init(|| (0..self.count as u32).into_par_iter().map(|p| self.triangle(p).bounds()).collect())
    }

    /// For a BVH with spatial splits, the BVH without splits that box queries use (built on first
    /// use); `None` for every other structure, whose own box queries are complete.
    fn box_structure(&self) -> Option<&WideBvh> {
        match &self.structure {
            AnyStructure::Bvh(wide) if wide.split => Some(self.box_tree.get_or_init(|| {
                let bounds = self.boxes();
                let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
                // the boxes were accepted by the first build, so this one cannot fail
                WideBvh::build(bounds, &centroids, BuildOptions::default()).unwrap_or_default()
            })),
            _ => None,
        }
    }

    /// The number of large triangles any-hit queries test first, under a BVH of their own (0 for
    /// structures other than the BVH and for meshes whose area is spread over many triangles): the
    /// fewest largest triangles holding a third of the mesh's area, when they are at most 1/256 of
    /// the triangles (or 16).
    pub fn occluder_count(&self) -> usize {
        self.occluders.as_ref().map_or(0, |o| o.tree.reference_count())
    }

    /// The structure's size and shape.
    pub fn stats(&self) -> StructureStats {
        self.structure.stats()
    }

    /// Heap bytes: the structure's, the triangles' (in the SIMD blocks for the BVH), and their boxes'
    /// once a box query has made them.
    pub fn bytes(&self) -> usize {
        self.structure.stats().bytes
            + self.triangles.capacity() * size_of::<Triangle>()
            + self.slots.capacity() * size_of::<u32>()
            + self.blocks.capacity() * size_of::<Triangle4>()
            + self.bounds.get().map_or(0, |b| b.capacity() * size_of::<Aabb>())
            + self.box_tree.get().map_or(0, |t| t.stats().bytes)
            + self.occluders.as_ref().map_or(0, Occluders::bytes)
    }

    /// The nearest hit of `ray` within its `[tmin, tmax]`, if any.
    pub fn intersect(&self, ray: &Ray) -> Option<MeshHit> {
        self.intersect_with_stats(ray, &mut TraversalStats::default())
    }

    /// [`MeshAccel::intersect`], counting the nodes visited and triangles tested into `stats`.
    pub fn intersect_with_stats(&self, ray: &Ray, stats: &mut TraversalStats) -> Option<MeshHit> {
        if let AnyStructure::Bvh(wide) = &self.structure {
            return self.wide_hit(wide, ray, false, stats);
        }
        let mut sheared = ShearedRay::new(ray);
        let hit = self.structure.closest_hit_with_stats(ray, stats, |prim, shrunk| {
            sheared.tmax = shrunk.tmax;
            self.triangles[prim as usize].intersect(&sheared).map(|h| h.t)
        })?;
        // the winning triangle once more, over the full range, for its barycentrics
        let full = ShearedRay::new(ray);
        let h = self.triangle(hit.primitive).intersect(&full)?;
        Some(MeshHit { t: hit.t, primitive: hit.primitive, u: h.u, v: h.v })
    }

    /// Whether anything is hit within the ray's `[tmin, tmax]` (a shadow ray).
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.occluded_with_stats(ray, &mut TraversalStats::default())
    }

    /// [`MeshAccel::occluded`], counting the nodes visited and triangles tested into `stats`.
    pub fn occluded_with_stats(&self, ray: &Ray, stats: &mut TraversalStats) -> bool {
        if let AnyStructure::Bvh(wide) = &self.structure {
            return self.wide_hit(wide, ray, true, stats).is_some();
        }
        let sheared = ShearedRay::new(ray);
        self.structure
            .any_hit_with_stats(ray, stats, |prim, _| self.triangles[prim as usize].intersect(&sheared).map(|h| h.t))
            .is_some()
    }

    /// The wide BVH's traversal with each leaf's triangles tested four at a time from `blocks`
    /// (the lane test chosen for the CPU once per call).
    fn wide_hit(&self, wide: &WideBvh, ray: &Ray, any: bool, stats: &mut TraversalStats) -> Option<MeshHit> {
        #[cfg(target_arch = "x86_64")]
        if let Some(avx2) = Avx2::get() {
            // SAFETY: the token proves the CPU has AVX2.
            return unsafe { self.wide_hit_avx2(avx2, wide, ray, any, stats) };
        }
        self.wide_hit_with(ScalarLanes, wide, *ray, any, stats)
    }

    /// The wide BVH query itself. The ray's shear is made at the first leaf reached (rays that miss
    /// every box never need it), and the barycentrics come from the block test that found the hit
    /// (bit for bit the scalar test's). `lane_test` is the wide BVH's lane test: [`ScalarLanes`] or
    /// the AVX2 token.
    #[inline(always)]
    pub(crate) fn wide_hit_with<T: LaneTest>(
        &self,
        lane_test: T,
        wide: &WideBvh,
        ray: Ray,
        any: bool,
        stats: &mut TraversalStats,
    ) -> Option<MeshHit> {
        // one body for each query, so that the closest-hit one carries no code of the any-hit one
        if any {
            self.wide_hit_for::<T, true>(lane_test, wide, ray, stats)
        } else {
            self.wide_hit_for::<T, false>(lane_test, wide, ray, stats)
        }
    }

    /// [`MeshAccel::wide_hit_with`] for one kind of query (`ANY`: some hit; else the closest).
    #[inline(always)]
    fn wide_hit_for<T: LaneTest, const ANY: bool>(
        &self,
        lane_test: T,
        wide: &WideBvh,
        ray: Ray,
        stats: &mut TraversalStats,
    ) -> Option<MeshHit> {
        let any = ANY;
        if wide.nodes.is_empty() {
            return None;
        }
        // (the traversal refuses invalid rays itself)
        let mut sheared: Option<ShearedRay> = None;
        let mut tested = 0u64;
        let mut uv = (0.0, 0.0);
        // a shadow ray: the largest triangles first, whose hit ends it
        if ANY && let Some(occluders) = &self.occluders {
            let hit = occluders.tree.traverse_lanes(lane_test, ray, true, stats, |first, count, shrunk| {
                tested += u64::from(count);
                let sheared = sheared.get_or_insert_with(|| ShearedRay::new(shrunk));
                sheared.tmax = shrunk.tmax;
                let block = first as usize / 4;
                for (k, four) in occluders.blocks[block..block + (count as usize).div_ceil(4)].iter().enumerate() {
                    if let Some((lane, h)) = four.intersect(sheared)
                        && h.t >= ray.tmin
                        && h.t <= sheared.tmax
                    {
                        uv = (h.u, h.v);
                        return Some((first + 4 * k as u32 + lane as u32, h.t));
                    }
                }
                None
            });
            if let Some(h) = hit {
                stats.primitives_tested += tested;
                return Some(MeshHit {
                    t: h.t,
                    primitive: occluders.tree.primitive_indices[h.primitive as usize],
                    u: uv.0,
                    v: uv.1,
                });
            }
        }
        let hit = wide.traverse_lanes(lane_test, ray, any, stats, |first, count, shrunk| {
            tested += u64::from(count);
            let sheared = sheared.get_or_insert_with(|| ShearedRay::new(shrunk));
            sheared.tmax = shrunk.tmax;
            let (entry, h) = self.leaf_hit(first, count, sheared, ray.tmin, any)?;
            uv = (h.u, h.v);
            Some((entry, h.t))
        });
        stats.primitives_tested += tested;
        hit.map(|h| MeshHit { t: h.t, primitive: wide.primitive_indices[h.primitive as usize], u: uv.0, v: uv.1 })
    }

    /// The nearest hit of `sheared` within `[tmin, sheared.tmax]` among the triangles of the leaf
    /// at primitive index entry `first` (`count` entries, in blocks of four), with its entry; with
    /// `any`, the first found. Lowers `sheared.tmax` to each hit kept.
    #[inline(always)]
    fn leaf_hit(
        &self,
        first: u32,
        count: u32,
        sheared: &mut ShearedRay,
        tmin: f32,
        any: bool,
    ) -> Option<(u32, TriangleHit)> {
        let block = first as usize / 4;
        let mut best = None;
        for (k, four) in self.blocks[block..block + (count as usize).div_ceil(4)].iter().enumerate() {
            // the traversal's own range check, here, so that the barycentrics kept are the hit's
            // (the scaled range test can let t round just past tmax)
            if let Some((lane, h)) = four.intersect(sheared)
                && h.t >= tmin
                && h.t <= sheared.tmax
            {
                sheared.tmax = h.t;
                best = Some((first + 4 * k as u32 + lane as u32, h));
                if any {
                    break;
                }
            }
        }
        best
    }

    /// The closest hits of the rays `ray_at(i)` for `i` in `range`, each handed to `sink(i, hit)`, on
    /// this thread: the building block of the parallel batches, with the CPU's lane test chosen once
    /// for the whole range (so the per-ray work inlines into one loop).
    pub fn intersect_range(
        &self,
        range: std::ops::Range<usize>,
        ray_at: impl Fn(usize) -> Ray,
        sink: impl FnMut(usize, Option<MeshHit>),
    ) {
        self.query_range(range, false, ray_at, sink)
    }

    /// [`MeshAccel::intersect_range`] for occlusion: `sink(i, occluded)`.
    pub fn occluded_range(
        &self,
        range: std::ops::Range<usize>,
        ray_at: impl Fn(usize) -> Ray,
        mut sink: impl FnMut(usize, bool),
    ) {
        if matches!(self.structure, AnyStructure::Bvh(_)) {
            self.query_range(range, true, ray_at, |i, h| sink(i, h.is_some()))
        } else {
            range.for_each(|i| sink(i, self.occluded(&ray_at(i))));
        }
    }

    fn query_range(
        &self,
        range: std::ops::Range<usize>,
        any: bool,
        ray_at: impl Fn(usize) -> Ray,
        mut sink: impl FnMut(usize, Option<MeshHit>),
    ) {
        match &self.structure {
            AnyStructure::Bvh(wide) => {
                #[cfg(target_arch = "x86_64")]
                if let Some(avx2) = Avx2::get() {
                    // SAFETY: the token proves the CPU has AVX2.
                    unsafe { self.wide_range_avx2(avx2, wide, range, any, &ray_at, &mut sink) };
                    return;
                }
                for i in range {
                    sink(i, self.wide_hit_with(ScalarLanes, wide, ray_at(i), any, &mut TraversalStats::default()));
                }
            }
            // other structures answer closest hits here (occlusion goes through `occluded`)
            _ => range.for_each(|i| sink(i, self.intersect(&ray_at(i)))),
        }
    }

    /// The point of the mesh nearest to `point` (`None` for an empty mesh or a non-finite point):
    /// branch and bound over the structure with exact point-triangle distances.
    pub fn nearest(&self, point: Point3) -> Option<MeshNearest> {
        let found = self.structure.nearest(point, f64::INFINITY, |prim| {
            let (q, _, _) = self.triangle(prim).closest_point(point);
            (q - point).length()
        })?;
        let (q, u, v) = self.triangle(found.primitive).closest_point(point);
        Some(MeshNearest { primitive: found.primitive, distance: found.distance, point: q, u, v })
    }

    /// [`MeshAccel::nearest`] for every point, on all cores, into `out` (the same length).
    ///
    /// # Panics
    /// When `out` and `points` differ in length.
    pub fn nearest_many(&self, points: &[Point3], out: &mut [Option<MeshNearest>]) {
        assert_eq!(points.len(), out.len(), "one output slot per point");
        out.par_iter_mut().zip(points).with_min_len(16).for_each(|(o, &p)| *o = self.nearest(p));
    }

    /// Every pair of triangles `(a, b)`, `a < b`, whose boxes overlap (touching counts), sorted: the
    /// broad phase of self-collision (triangles sharing a vertex are among them).
    pub fn overlapping_pairs(&self) -> Vec<(u32, u32)> {
        let mut pairs = Vec::new();
        match self.box_structure() {
            Some(tree) => tree.overlapping_pairs(self.boxes(), &mut pairs),
            None => self.structure.overlapping_pairs(self.boxes(), &mut pairs),
        }
        pairs
    }

    /// Every pair `(a, b)` of this mesh's triangle `a` and `other`'s triangle `b` whose boxes
    /// overlap, sorted: the broad phase of collision between two meshes.
    pub fn overlapping_pairs_with(&self, other: &MeshAccel) -> Vec<(u32, u32)> {
        let mut pairs = Vec::new();
        match other.box_structure() {
            Some(tree) => self.structure.overlapping_pairs_with(self.boxes(), tree, other.boxes(), &mut pairs),
            None => self.structure.overlapping_pairs_with(self.boxes(), &other.structure, other.boxes(), &mut pairs),
        }
        pairs
    }

    /// The triangles whose boxes may be seen in `frustum` (see [`Accelerator::cull`]), sorted.
    pub fn cull(&self, frustum: &Frustum) -> Vec<u32> {
        let mut visible = Vec::new();
        match self.box_structure() {
            Some(tree) => tree.cull(self.boxes(), frustum, &mut visible),
            None => self.structure.cull(self.boxes(), frustum, &mut visible),
        }
        visible
    }

    /// [`MeshAccel::intersect`] for every ray, on all cores, into `out` (the same length).
    ///
    /// # Panics
    /// When `out` and `rays` differ in length.
    pub fn intersect_many(&self, rays: &[Ray], out: &mut [Option<MeshHit>]) {
        assert_eq!(rays.len(), out.len(), "one output slot per ray");
        out.par_chunks_mut(BATCH).enumerate().for_each(|(c, chunk)| {
            let start = c * BATCH;
            self.intersect_range(start..start + chunk.len(), |i| rays[i], |i, h| chunk[i - start] = h);
        });
    }

    /// [`MeshAccel::occluded`] for every ray, on all cores, into `out` (the same length).
    ///
    /// # Panics
    /// When `out` and `rays` differ in length.
    pub fn occluded_many(&self, rays: &[Ray], out: &mut [bool]) {
        assert_eq!(rays.len(), out.len(), "one output slot per ray");
        out.par_chunks_mut(BATCH).enumerate().for_each(|(c, chunk)| {
            let start = c * BATCH;
            self.occluded_range(start..start + chunk.len(), |i| rays[i], |i, o| chunk[i - start] = o);
        });
    }
}
