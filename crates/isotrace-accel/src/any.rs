//! A structure chosen at run time: [`StructureKind`] names one (parsed from `"bvh"`, `"kdtree"`, ...),
//! [`AnyStructure`] holds whichever was built and forwards every [`Accelerator`] query to it.
//!
//! The Python `Accel(structure=...)` and the CLI's `--structure` go through this type. Dispatch is
//! one `match` per query, outside the traversal loop, so each arm runs the structure's own
//! monomorphized traversal with the caller's closure inlined.
//!
//! ```
//! use isotrace_accel::{Accelerator, AnyStructure, StructureKind};
//! use isotrace_geom::{Aabb, Point3};
//! let bounds: Vec<Aabb> = (0..10).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.4)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! for name in StructureKind::NAMES {
//!     let kind: StructureKind = name.parse().unwrap();
//!     let s = AnyStructure::build(kind, &bounds, &centroids).unwrap();
//!     s.validate(&bounds).unwrap();
//!     assert_eq!(s.primitive_count(), 10);
//! }
//! assert!("octree".parse::<StructureKind>().is_err());
//! ```

use crate::Ray;
use crate::bih::{Bih, BihOptions, LazyBih};
use crate::bsp::{BspOptions, BspTree};
use crate::bvh::{Bvh, Quality, WideBvh};
use crate::error::{BuildError, ValidationError};
use crate::grid::{GridOptions, UniformGrid};
use crate::kdtree::{KdOptions, KdTree};
use crate::structure::{Accelerator, Hit, Nearest, StructureStats, TraversalStats};
use isotrace_geom::{Aabb, Frustum, Point3};

/// Which structure to build, with its preset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StructureKind {
    /// The BVH, binary SAH build collapsed to 8-wide nodes for traversal ([`WideBvh`]).
    Bvh(Quality),
    /// The binary BVH with its 32-byte nodes, traversed as built ([`Bvh`]).
    Bvh2(Quality),
    /// The kd-tree ([`KdTree`]).
    KdTree,
    /// The bounding interval hierarchy ([`Bih`]).
    Bih,
    /// The bounding interval hierarchy built lazily as rays reach its nodes ([`LazyBih`]).
    LazyBih,
    /// The binary space partition ([`BspTree`]): on triangle planes for meshes
    /// ([`AnyStructure::build_for_triangles`]), axis-aligned planes from boxes otherwise.
    Bsp,
    /// The uniform grid ([`UniformGrid`]).
    Grid,
}

impl StructureKind {
    /// The names [`str::parse`] accepts.
    pub const NAMES: [&'static str; 7] = ["bvh", "bvh2", "kdtree", "bih", "lazy-bih", "bsp", "grid"];

    /// The structure's name (one of [`StructureKind::NAMES`]).
    pub fn name(&self) -> &'static str {
        match self {
            StructureKind::Bvh(_) => "bvh",
            StructureKind::Bvh2(_) => "bvh2",
            StructureKind::KdTree => "kdtree",
            StructureKind::Bih => "bih",
            StructureKind::LazyBih => "lazy-bih",
            StructureKind::Bsp => "bsp",
            StructureKind::Grid => "grid",
        }
    }

    /// This kind with the BVH build quality `quality` (other structures have no quality presets and
    /// are returned unchanged).
    pub fn with_quality(self, quality: Quality) -> Self {
        match self {
            StructureKind::Bvh(_) => StructureKind::Bvh(quality),
            StructureKind::Bvh2(_) => StructureKind::Bvh2(quality),
            other => other,
        }
    }
}

impl Default for StructureKind {
    fn default() -> Self {
        StructureKind::Bvh(Quality::Medium)
    }
}

impl From<Quality> for StructureKind {
    fn from(quality: Quality) -> Self {
        StructureKind::Bvh(quality)
    }
}

/// The error of parsing an unknown structure name.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown structure {0:?}; expected one of {names}", names = StructureKind::NAMES.join(", "))]
pub struct UnknownStructure(pub String);

impl std::str::FromStr for StructureKind {
    type Err = UnknownStructure;

    fn from_str(s: &str) -> Result<Self, UnknownStructure> {
        match s {
            "bvh" => Ok(StructureKind::Bvh(Quality::Medium)),
            "bvh2" => Ok(StructureKind::Bvh2(Quality::Medium)),
            "kdtree" => Ok(StructureKind::KdTree),
            "bih" => Ok(StructureKind::Bih),
            "lazy-bih" => Ok(StructureKind::LazyBih),
            "bsp" => Ok(StructureKind::Bsp),
            "grid" => Ok(StructureKind::Grid),
            other => Err(UnknownStructure(other.to_owned())),
        }
    }
}

/// A built structure of any kind (not `Clone`: a lazy BIH shares its nodes between threads).
#[derive(Debug)]
pub enum AnyStructure {
    /// [`StructureKind::Bvh`].
    Bvh(WideBvh),
    /// [`StructureKind::Bvh2`].
    Bvh2(Bvh),
    /// [`StructureKind::KdTree`].
    KdTree(KdTree),
    /// [`StructureKind::Bih`].
    Bih(Bih),
    /// [`StructureKind::LazyBih`].
    LazyBih(LazyBih),
    /// [`StructureKind::Bsp`].
    Bsp(BspTree),
    /// [`StructureKind::Grid`].
    Grid(UniformGrid),
}

impl AnyStructure {
    /// Builds the structure `kind` over primitives known by their bounds and centroids.
    pub fn build(kind: StructureKind, bounds: &[Aabb], centroids: &[Point3]) -> Result<Self, BuildError> {
        Ok(match kind {
            StructureKind::Bvh(q) => AnyStructure::Bvh(WideBvh::build(bounds, centroids, q.into())?),
            StructureKind::Bvh2(q) => AnyStructure::Bvh2(Bvh::build(bounds, centroids, q.into())?),
            StructureKind::KdTree => AnyStructure::KdTree(KdTree::build(bounds, centroids, KdOptions::default())?),
            StructureKind::Bih => AnyStructure::Bih(Bih::build(bounds, centroids, BihOptions::default())?),
            StructureKind::LazyBih => AnyStructure::LazyBih(LazyBih::build(bounds, centroids, BihOptions::default())?),
            StructureKind::Bsp => AnyStructure::Bsp(BspTree::build(bounds, centroids, BspOptions::default())?),
            StructureKind::Grid => AnyStructure::Grid(UniformGrid::build(bounds, centroids, GridOptions::default())?),
        })
    }

    /// Builds the structure `kind` over triangles: as [`AnyStructure::build`] from their boxes and
    /// centroids, except the BSP, which partitions on the triangles' own planes.
    pub fn build_for_triangles(
        kind: StructureKind,
        triangles: &[[Point3; 3]],
        bounds: &[Aabb],
        centroids: &[Point3],
    ) -> Result<Self, BuildError> {
        match kind {
            StructureKind::Bsp => {
                Ok(AnyStructure::Bsp(BspTree::build_for_triangles(triangles, BspOptions::default())?))
            }
            other => Self::build(other, bounds, centroids),
        }
    }
}

/// Forwards a call to whichever structure `self` holds.
macro_rules! each {
    ($self:expr, $s:ident => $body:expr) => {
        match $self {
            AnyStructure::Bvh($s) => $body,
            AnyStructure::Bvh2($s) => $body,
            AnyStructure::KdTree($s) => $body,
            AnyStructure::Bih($s) => $body,
            AnyStructure::LazyBih($s) => $body,
            AnyStructure::Bsp($s) => $body,
            AnyStructure::Grid($s) => $body,
        }
    };
}

impl Accelerator for AnyStructure {
    fn name(&self) -> &'static str {
        each!(self, s => s.name())
    }

    fn primitive_count(&self) -> usize {
        each!(self, s => s.primitive_count())
    }

    fn traverse_with_stats<F: FnMut(u32, &Ray) -> Option<f32>>(
        &self,
        ray: &Ray,
        any: bool,
        stats: &mut TraversalStats,
        intersect: F,
    ) -> Option<Hit> {
        each!(self, s => s.traverse_with_stats(ray, any, stats, intersect))
    }

    fn for_each_overlapping<F: FnMut(u32)>(&self, bounds: &[Aabb], query: &Aabb, f: F) {
        each!(self, s => s.for_each_overlapping(bounds, query, f))
    }

    fn nearest<F: FnMut(u32) -> f64>(&self, point: Point3, max_distance: f64, distance: F) -> Option<Nearest> {
        each!(self, s => s.nearest(point, max_distance, distance))
    }

    fn refit(&mut self, bounds: &[Aabb], centroids: &[Point3]) -> Result<(), BuildError> {
        each!(self, s => Accelerator::refit(s, bounds, centroids))
    }

    fn validate(&self, bounds: &[Aabb]) -> Result<(), ValidationError> {
        each!(self, s => s.validate(bounds))
    }

    fn stats(&self) -> StructureStats {
        each!(self, s => s.stats())
    }

    fn overlapping_pairs(&self, bounds: &[Aabb], pairs: &mut Vec<(u32, u32)>) {
        each!(self, s => s.overlapping_pairs(bounds, pairs))
    }

    fn cull(&self, bounds: &[Aabb], frustum: &Frustum, visible: &mut Vec<u32>) {
        each!(self, s => s.cull(bounds, frustum, visible))
    }
}
