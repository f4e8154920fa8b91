//! The one interface every acceleration structure implements ([`Accelerator`]), the records its
//! queries return, and the helpers every traversal shares.

use crate::Ray;
use crate::error::{BuildError, ValidationError};
use isotrace_geom::{Aabb, Frustum, Point3, Visibility};
use rayon::prelude::*;

/// A hit found by traversal: which primitive, and at which ray parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// The primitive (an index into the arrays the structure was built from).
    pub primitive: u32,
    /// The ray parameter of the hit.
    pub t: f32,
}

/// Work done by one query (or summed over several with [`TraversalStats::add`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraversalStats {
    /// Nodes (or grid cells) whose bounds were tested against the ray.
    pub nodes_visited: u64,
    /// Calls of the caller's primitive intersection closure.
    pub primitives_tested: u64,
}

impl TraversalStats {
    /// Adds another query's counts to these.
    pub fn add(&mut self, other: &TraversalStats) {
        self.nodes_visited += other.nodes_visited;
        self.primitives_tested += other.primitives_tested;
    }
}

/// The nearest primitive found by [`Accelerator::nearest`] and its distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest {
    /// The primitive.
    pub primitive: u32,
    /// Its distance, as the caller's closure gave it.
    pub distance: f64,
}

/// Size and shape of a built structure, for reports (`isotrace rays`) and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StructureStats {
    /// Nodes (tree structures) or cells (grids).
    pub nodes: usize,
    /// Leaves (trees) or non-empty cells (grids).
    pub leaves: usize,
    /// The depth of a tree (1 for a lone leaf, 0 when empty); 1 for a grid.
    pub depth: usize,
    /// Primitive references stored in leaves: `primitive_count` when every primitive is in one
    /// leaf (BVH), more when primitives straddling a split are referenced on both sides.
    pub references: usize,
    /// Heap bytes held by the structure.
    pub bytes: usize,
}

/// The interface of every acceleration structure.
///
/// A structure is built from primitive bounds and centroids only, and never sees the primitives:
/// ray queries call back into the caller's `intersect(primitive, &ray) -> Option<f32>`, spatial
/// queries into a distance closure or the caller's bounds. The same structures therefore index
/// triangles, analytic shapes and blob primitives.
///
/// What a structure provides (required methods): its ray traversal (closest or any hit) with [`TraversalStats`],
/// the primitives whose boxes meet a query box, the nearest primitive to a point, refit to new bounds,
/// `validate()` and [`StructureStats`]. What the trait derives from those (provided methods): queries
/// without statistics, batches on all cores (rayon), broad-phase pairs within one set or between two,
/// and frustum culling. A structure overrides a provided method when it has a faster way (the BVH
/// finds its pairs by traversing itself).
///
/// The closure contract: `intersect(primitive, &ray)` returns the hit parameter of `primitive`, which
/// must lie in `[ray.tmin, ray.tmax]` of the ray it is given (closest-hit queries pass the ray with
/// `tmax` shrunk to the best hit so far). Structures that put a primitive in several cells (kd-tree,
/// grid, BSP) may call it more than once per ray unless they mailbox; it must be a pure function.
///
/// ```
/// use isotrace_accel::{Accelerator, Ray, bvh::{Bvh, Quality}};
/// use isotrace_geom::{Aabb, Point3};
/// use glam::Vec3;
/// let bounds: Vec<Aabb> = (0..8).map(|i| Aabb::around(Point3::new(3.0 * i as f64, 0.0, 0.0), 0.5)).collect();
/// let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
/// let bvh = Bvh::build(&bounds, &centroids, Quality::Medium.into()).unwrap();
/// // generic code sees only the trait
/// fn first_box_hit(s: &impl Accelerator, bounds: &[Aabb], ray: &Ray) -> Option<u32> {
///     let hit = s.closest_hit(ray, |prim, ray| {
///         let (near, _) = bounds[prim as usize].ray_interval(ray)?;
///         Some(near as f32).filter(|&t| t >= ray.tmin && t <= ray.tmax)
///     });
///     hit.map(|h| h.primitive)
/// }
/// let ray = Ray::new(Vec3::new(-5.0, 0.0, 0.0), Vec3::X);
/// assert_eq!(first_box_hit(&bvh, &bounds, &ray), Some(0));
/// let mut near_box = Vec::new();
/// bvh.for_each_overlapping(&bounds, &Aabb::around(Point3::new(6.2, 0.0, 0.0), 1.0), |p| near_box.push(p));
/// assert_eq!(near_box, vec![2]);
/// ```
pub trait Accelerator: Send + Sync {
    /// The structure's short name, as [`crate::StructureKind`] parses it: `"bvh"` (8-wide), `"bvh2"`
    /// (binary), `"kdtree"`, `"bih"`, `"bsp"`, `"grid"`.
    fn name(&self) -> &'static str;

    /// The number of primitives the structure was built over.
    fn primitive_count(&self) -> usize;

    /// The structure's ray traversal: the closest hit of `ray` within its interval, or with `any`
    /// the first hit found (not necessarily the closest), adding the work done to `stats`.
    fn traverse_with_stats<F: FnMut(u32, &Ray) -> Option<f32>>(
        &self,
        ray: &Ray,
        any: bool,
        stats: &mut TraversalStats,
        intersect: F,
    ) -> Option<Hit>;

    /// Calls `f` once for every primitive whose box in `bounds` (the boxes the structure was built
    /// or last refitted with) overlaps `query` (closed boxes: touching counts).
    fn for_each_overlapping<F: FnMut(u32)>(&self, bounds: &[Aabb], query: &Aabb, f: F);

    /// The primitive nearest to `point` closer than `max_distance`, by `distance(primitive)` (which
    /// must be at least the distance from `point` to the primitive's box, as any exact distance is;
    /// NaN distances are ignored). `None` when empty, `point` is not finite or nothing is closer.
    fn nearest<F: FnMut(u32) -> f64>(&self, point: Point3, max_distance: f64, distance: F) -> Option<Nearest>;

    /// Brings the structure up to date with moved primitives (one box and centroid per primitive,
    /// as at build time). Hierarchies of boxes keep their topology and recompute boxes; structures
    /// whose cells are fixed in space rebuild. On error the structure is left unchanged.
    fn refit(&mut self, bounds: &[Aabb], centroids: &[Point3]) -> Result<(), BuildError>;

    /// Checks every structural invariant against the primitives' `bounds`; reports the first broken,
    /// naming the structure.
    fn validate(&self, bounds: &[Aabb]) -> Result<(), ValidationError>;

    /// Node count, depth, references and bytes.
    fn stats(&self) -> StructureStats;

    /// The closest hit of `ray` within its interval, adding the work done to `stats`.
    fn closest_hit_with_stats<F: FnMut(u32, &Ray) -> Option<f32>>(
        &self,
        ray: &Ray,
        stats: &mut TraversalStats,
        intersect: F,
    ) -> Option<Hit> {
        self.traverse_with_stats(ray, false, stats, intersect)
    }

    /// Some hit of `ray` (the first found, not necessarily the closest), adding the work to `stats`.
    fn any_hit_with_stats<F: FnMut(u32, &Ray) -> Option<f32>>(
        &self,
        ray: &Ray,
        stats: &mut TraversalStats,
        intersect: F,
    ) -> Option<Hit> {
        self.traverse_with_stats(ray, true, stats, intersect)
    }

    /// The closest hit of `ray` (see the trait's page for the closure's contract).
    fn closest_hit<F: FnMut(u32, &Ray) -> Option<f32>>(&self, ray: &Ray, intersect: F) -> Option<Hit> {
        self.closest_hit_with_stats(ray, &mut TraversalStats::default(), intersect)
    }

    /// Some hit of `ray`: for occlusion tests.
    fn any_hit<F: FnMut(u32, &Ray) -> Option<f32>>(&self, ray: &Ray, intersect: F) -> Option<Hit> {
        self.any_hit_with_stats(ray, &mut TraversalStats::default(), intersect)
    }

    /// The closest hit of every ray, into `hits` (same length), on all cores.
    ///
    /// # Panics
    /// When `rays.len() != hits.len()`.
    fn closest_hits<F: Fn(u32, &Ray) -> Option<f32> + Sync>(
        &self,
        rays: &[Ray],
        hits: &mut [Option<Hit>],
        intersect: F,
    ) {
        assert_eq!(rays.len(), hits.len(), "one output slot per ray");
        rays.par_iter()
            .zip(hits.par_iter_mut())
            .with_min_len(64)
            .for_each(|(ray, hit)| *hit = self.closest_hit(ray, &intersect));
    }

    /// Whether each ray hits anything, into `occluded` (same length), on all cores.
    ///
    /// # Panics
    /// When `rays.len() != occluded.len()`.
    fn any_hits<F: Fn(u32, &Ray) -> Option<f32> + Sync>(&self, rays: &[Ray], occluded: &mut [bool], intersect: F) {
        assert_eq!(rays.len(), occluded.len(), "one output slot per ray");
        rays.par_iter()
            .zip(occluded.par_iter_mut())
            .with_min_len(64)
            .for_each(|(ray, out)| *out = self.any_hit(ray, &intersect).is_some());
    }

    /// [`Accelerator::closest_hits`], returning the work done summed over all rays.
    ///
    /// # Panics
    /// When `rays.len() != hits.len()`.
    fn closest_hits_with_stats<F: Fn(u32, &Ray) -> Option<f32> + Sync>(
        &self,
        rays: &[Ray],
        hits: &mut [Option<Hit>],
        intersect: F,
    ) -> TraversalStats {
        assert_eq!(rays.len(), hits.len(), "one output slot per ray");
        rays.par_iter()
            .zip(hits.par_iter_mut())
            .with_min_len(64)
            .map(|(ray, hit)| {
                let mut stats = TraversalStats::default();
                *hit = self.closest_hit_with_stats(ray, &mut stats, &intersect);
                stats
            })
            .reduce(TraversalStats::default, |mut a, b| {
                a.add(&b);
                a
            })
    }

    /// Appends to `pairs` every pair `(a, b)` with `a < b` whose boxes in `bounds` overlap (closed
    /// boxes: touching counts), sorted: the broad phase of collision detection within one set.
    ///
    /// # Panics
    /// When `bounds.len()` differs from the number of primitives.
    fn overlapping_pairs(&self, bounds: &[Aabb], pairs: &mut Vec<(u32, u32)>) {
        assert_eq!(bounds.len(), self.primitive_count(), "one box per primitive");
        let found: Vec<Vec<(u32, u32)>> = (0..bounds.len() as u32)
            .into_par_iter()
            .with_min_len(256)
            .map(|a| {
                let mut mine = Vec::new();
                self.for_each_overlapping(bounds, &bounds[a as usize], |b| {
                    if b > a {
                        mine.push((a, b));
                    }
                });
                mine.sort_unstable();
                mine
            })
            .collect();
        pairs.extend(found.into_iter().flatten());
    }

    /// Appends to `pairs` every pair `(a, b)` where this structure's primitive `a` (boxes `bounds`)
    /// and `other`'s primitive `b` (boxes `other_bounds`) overlap, sorted: the broad phase between
    /// two sets of scene elements.
    ///
    /// # Panics
    /// When a bounds slice differs in length from its structure's primitive count.
    fn overlapping_pairs_with<O: Accelerator>(
        &self,
        bounds: &[Aabb],
        other: &O,
        other_bounds: &[Aabb],
        pairs: &mut Vec<(u32, u32)>,
    ) {
        assert_eq!(bounds.len(), self.primitive_count(), "one box per primitive");
        assert_eq!(other_bounds.len(), other.primitive_count(), "one box per primitive of the other set");
        let found: Vec<Vec<(u32, u32)>> = (0..bounds.len() as u32)
            .into_par_iter()
            .with_min_len(256)
            .map(|a| {
                let mut mine = Vec::new();
                other.for_each_overlapping(other_bounds, &bounds[a as usize], |b| mine.push((a, b)));
                mine.sort_unstable();
                mine
            })
            .collect();
        pairs.extend(found.into_iter().flatten());
    }

    /// Appends to `visible`, sorted, every primitive whose box in `bounds` may be partly inside
    /// `frustum`: by [`may_be_visible`], the box meets the frustum's bounding box and no single plane
    /// separates it (conservative near the frustum's edges; never drops a visible box).
    ///
    /// The provided method queries the frustum's bounding box, then tests each candidate's box
    /// against the planes; the BVH overrides it with a walk that accepts whole subtrees inside.
    fn cull(&self, bounds: &[Aabb], frustum: &Frustum, visible: &mut Vec<u32>) {
        let start = visible.len();
        let hull = frustum.bounding_box();
        match hull {
            Some(hull) => self.for_each_overlapping(bounds, &hull, |p| {
                if frustum.classify_aabb(&bounds[p as usize]) != Visibility::Outside {
                    visible.push(p);
                }
            }),
            // an unbounded frustum (no far plane): every primitive is a candidate
            None => {
                visible.extend((0..bounds.len() as u32).filter(|&p| may_be_visible(frustum, None, &bounds[p as usize])))
            }
        }
        visible[start..].sort_unstable();
    }
}

/// Offers `primitive` to the caller's closure with the ray shrunk to the best hit so far (`tmax`);
/// when it hits within the range, the hit becomes the best (`tmax` shrinks) and this returns true.
/// Every traversal tests its primitives through this, so they all keep the closure's contract alike.
#[inline(always)]
pub(crate) fn offer<F: FnMut(u32, &Ray) -> Option<f32>>(
    primitive: u32,
    ray: &Ray,
    tmax: &mut f32,
    best: &mut Option<Hit>,
    stats: &mut TraversalStats,
    intersect: &mut F,
) -> bool {
    stats.primitives_tested += 1;
    match intersect(primitive, &Ray { tmax: *tmax, ..*ray }) {
        Some(t) if t >= ray.tmin && t <= *tmax => {
            *tmax = t;
            *best = Some(Hit { primitive, t });
            true
        }
        _ => false,
    }
}

/// The culling predicate every structure's [`Accelerator::cull`] applies to a primitive's box: it
/// meets `hull` (the frustum's [`Frustum::bounding_box`], `None` when unbounded) and no plane of the
/// frustum has it wholly behind.
pub fn may_be_visible(frustum: &Frustum, hull: Option<&Aabb>, b: &Aabb) -> bool {
    hull.is_none_or(|h| h.overlaps(b)) && frustum.classify_aabb(b) != Visibility::Outside
}
