//! The adaptive octree: marching cubes that skips empty space adaptively and meshes at one level.
//!
//! Following the octree polygonizers surveyed by Bloomenthal ("Polygonization of implicit
//! surfaces", 1988; Bloomenthal et al., *Introduction to Implicit Surfaces*, 1997, ch. 4) and
//! the interval subdivision of Snyder ("Interval analysis for computer graphics", 1992), the root
//! cube (the smallest power-of-two block of lattice cells covering the grid, clipped to the grid)
//! is split recursively into octants; an octant is **discarded when [`Field::value_bounds`] over
//! its box (grown by a thousandth of a cell, against rounding) proves it all inside or all
//! outside**. Bounds, not corner signs: a blob or a thin sheet that misses every corner of a coarse
//! octant is still inside its bounds, so it is never lost (corner signs would drop it). For a
//! blobby field the bound is the same sum of each primitive's exact range, over a list of the
//! primitives reaching the parent octant that is handed down the tree (so no index is searched per
//! octant). Subdivision stops at leaves of 2 × 2 × 2 lattice cells by default (1 or 4 with
//! [`Octree::with_leaf_size`]); the cells of the surviving leaves go to the sparse marching cubes
//! mesher, with the dense driver's per-cell triangulation and interpolation, which classifies each
//! cell by its corners exactly as the dense driver does.
//!
//! **Meshes at one level; skips empty space adaptively.** Every cell meshed is one lattice cell of
//! the grid, so there are no cells of different sizes to crack apart: the mesh is watertight and
//! manifold by construction, and it is *the same mesh as dense [`marching_cubes`](crate::marching_cubes())
//! on the same grid* (the same vertices and triangles; only their numbering differs), because a
//! discarded octant's lattice points all have one sign and its cells hold no triangle either way.
//! What adapts is the work: the field is sampled only at the lattice points of surviving leaves.
//!
//! Depth D means 2^D cells along the grid's longest axis ([`GridSpec::for_depth`]); any grid
//! works (the root block is clipped to it). Subtrees are processed in parallel with rayon above
//! a minimum size; the output does not depend on the number of threads. An [`Octree`] keeps its
//! buffers from mesh to mesh, for animation.
//!
//! ```
//! use isotrace_field::{Blobby, Field, Kernel};
//! use isotrace_geom::{Aabb, Point3};
//! use isotrace_polygonize::{GridSpec, MeshOptions, Octree};
//! let mut blobs = Blobby::new(0.5);
//! blobs.add_ball(Point3::new(-0.5, 0.0, 0.0), 1.0, 1.0, Kernel::Metaball);
//! blobs.add_ball(Point3::new(0.5, 0.0, 0.0), 1.0, 1.0, Kernel::Metaball);
//! let grid = GridSpec::for_depth(Aabb::around(Point3::ZERO, 1.6), 5)?;
//! let mut octree = Octree::new();
//! let mesh = octree.polygonize(&Field::from(blobs), &grid, &MeshOptions::default())?;
//! assert!(mesh.is_watertight() && mesh.volume() > 0.0);
//! let stats = octree.stats();
//! assert!(stats.evaluations < grid.sample_count() / 4); // far fewer samples than dense
//! # Ok::<(), isotrace_polygonize::PolygonizeError>(())
//! ```

use crate::marching_cubes::{Progress, Reporter, to_f32};
use crate::sparse::{SparseMesher, check_grid};
use crate::{GridSpec, MeshOptions, PolygonizeError};
use glam::DVec3;
use isotrace_field::{Field, Interval, Primitive};
use isotrace_geom::Aabb;
use isotrace_mesh::Mesh;

/// Octants of at least this many lattice cells a side are split among rayon tasks (when there
/// is more than one thread); smaller ones are walked on the calling thread.
const PARALLEL_MIN_SIZE: u32 = 32;

/// What one octree polygonization did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OctreeStats {
    /// Octree cells whose field bounds were tested (every cell visited, leaves included).
    pub cells_visited: u64,
    /// Leaves that survived the bounds test: octants of [`Octree::with_leaf_size`] cells a side.
    pub leaves: u64,
    /// The lattice cells of the leaves (clipped to the grid), each classified by its corners.
    pub cells_meshed: u64,
    /// Cells whose corners are not all of one sign (those that hold triangles).
    pub surface_cells: u64,
    /// Field evaluations at lattice points (dense marching cubes makes `grid.sample_count()`).
    pub evaluations: u64,
    /// Vertices, each with one gradient evaluation when normals are on.
    pub vertices: u64,
}

/// An octree polygonizer that keeps its buffers from one mesh to the next (for animation: once
/// the buffers have grown, meshing a frame allocates nothing but the output, and
/// [`Octree::polygonize_into`] reuses that too).
#[derive(Debug)]
pub struct Octree {
    leaf_size: u32,
    leaves: Vec<[u32; 3]>,
    /// The lists of primitives reaching the octants on the path being walked.
    arena: Vec<u32>,
    mesher: SparseMesher,
    stats: OctreeStats,
}

impl Default for Octree {
    fn default() -> Self {
        Self {
            leaf_size: DEFAULT_LEAF_SIZE,
            leaves: Vec::new(),
            arena: Vec::new(),
            mesher: SparseMesher::default(),
            stats: OctreeStats::default(),
        }
    }
}

/// The default [`Octree::with_leaf_size`]: 2, which measured fastest on the `animate` workload
/// (0.50 ms a frame, against 0.70 ms with leaves of 1 and 0.59 ms with leaves of 4): leaves of 1
/// test four times as many octants (5,196 against 1,286 a frame) to save a third of the samples
/// (3,614 against 5,611), and a test costs about two samples.
pub const DEFAULT_LEAF_SIZE: u32 = 2;

/// How octants are bounded.
enum Bounder<'a> {
    /// By [`Field::value_bounds`].
    Field(&'a Field),
    /// A blobby field at the root: [`isotrace_field::Blobby::sum_bounds`]'s sum of each reaching primitive's exact
    /// range, over the primitives that reach the parent octant (a list handed down the tree, as
    /// in Bloomenthal and Wyvill's polygonizers), so that no index is searched per octant.
    Blobby { threshold: f64, primitives: &'a [Primitive] },
}

/// The subdivision's fixed inputs.
struct Walk<'a> {
    bounder: Bounder<'a>,
    /// The lattice's lowest point and cell size (as [`GridSpec::point`] computes them).
    min: DVec3,
    h: DVec3,
    /// Cells per axis.
    cells: [u32; 3],
    /// How much to grow a box before bounding it.
    margin: f64,
    skip_by_bounds: bool,
    parallel: bool,
    /// Octants of this size are leaves.
    leaf_size: u32,
}

/// The primitives reaching an octant: `arena[start..end]`.
#[derive(Clone, Copy)]
struct List {
    start: usize,
    end: usize,
}

impl Walk<'_> {
    /// Whether the octant of `size` cells at `origin` may hold the surface (or is not tested);
    /// for a blobby field, appends the primitives of `parent` that reach it to `arena`.
    #[inline]
    fn may_cross(&self, origin: [u32; 3], size: u32, parent: List, arena: &mut Vec<u32>) -> bool {
        if !self.skip_by_bounds {
            return true;
        }
        let point = |p: [u32; 3]| self.min + self.h * DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        let hi = [0, 1, 2].map(|a| (origin[a] + size).min(self.cells[a]));
        let b = Aabb::new(point(origin), point(hi)).expanded(self.margin);
        let bounds = match self.bounder {
            Bounder::Field(field) => field.value_bounds(&b),
            Bounder::Blobby { threshold, primitives } => {
                let (mut lo, mut hi) = (0.0, 0.0);
                for i in parent.start..parent.end {
                    let id = arena[i];
                    let (l, h) = primitives[id as usize].value_range(&b);
                    if l != 0.0 || h != 0.0 {
                        lo += l;
                        hi += h;
                        arena.push(id);
                    }
                }
                Interval::new(lo, hi).subtracted_from(threshold)
            }
        };
        // in the f32 in which corners are classified (inside: φ ≤ 0), like the mesher; NaN bounds
        // prove nothing, and the samples will report the NaN
        !(to_f32(bounds.lo) > 0.0 || to_f32(bounds.hi) <= 0.0)
    }

    /// Appends the surviving leaves of an octant to `leaves`, in Morton order; returns the
    /// number of octants tested. `parent` lists the primitives reaching the parent octant.
    fn descend(
        &self,
        origin: [u32; 3],
        size: u32,
        parent: List,
        arena: &mut Vec<u32>,
        leaves: &mut Vec<[u32; 3]>,
    ) -> u64 {
        if origin.iter().zip(&self.cells).any(|(o, n)| o >= n) {
            return 0;
        }
        let tested = self.skip_by_bounds as u64;
        let start = arena.len();
        if !self.may_cross(origin, size, parent, arena) {
            arena.truncate(start);
            return tested;
        }
        let list = List { start, end: arena.len() };
        if size <= self.leaf_size {
            leaves.push(origin);
            arena.truncate(start);
            return tested;
        }
        let half = size / 2;
        let child = |c: usize| {
            [
                origin[0] + half * (c & 1) as u32,
                origin[1] + half * ((c >> 1) & 1) as u32,
                origin[2] + half * (c >> 2) as u32,
            ]
        };
        let below = if self.parallel && size >= PARALLEL_MIN_SIZE {
            let ids = &arena[list.start..list.end];
            let (a, b) = rayon::join(
                || self.descend_children(child, half, ids, 0..4),
                || self.descend_children(child, half, ids, 4..8),
            );
            leaves.extend(a.1.into_iter().chain(b.1));
            a.0 + b.0
        } else {
            (0..8).map(|c| self.descend(child(c), half, list, arena, leaves)).sum::<u64>()
        };
        arena.truncate(start);
        tested + below
    }

    /// Children `range` of an octant, on a task of their own.
    fn descend_children(
        &self,
        child: impl Fn(usize) -> [u32; 3] + Sync,
        half: u32,
        ids: &[u32],
        range: std::ops::Range<usize>,
    ) -> (u64, Vec<[u32; 3]>) {
        let mut arena = ids.to_vec();
        let list = List { start: 0, end: ids.len() };
        let mut leaves = Vec::new();
        let tested = range.map(|c| self.descend(child(c), half, list, &mut arena, &mut leaves)).sum();
        (tested, leaves)
    }
}

impl Octree {
    /// A polygonizer with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// This octree with leaves of `cells` lattice cells a side (1, 2 or 4; default
    /// [`DEFAULT_LEAF_SIZE`]): the field's bounds are tested down to octants of that size, and
    /// every cell of a surviving leaf is meshed by the signs at its corners, as dense marching cubes
    /// does (the mesh is the same for every leaf size; only the work differs). Other sizes are
    /// refused when meshing.
    pub fn with_leaf_size(mut self, cells: u32) -> Self {
        self.leaf_size = cells;
        self
    }

    /// What the last polygonization did.
    pub fn stats(&self) -> OctreeStats {
        self.stats
    }

    /// Meshes `field` over the lattice of `grid` (see the [module](self) page); the mesh is that of
    /// dense marching cubes on the same grid.
    pub fn polygonize(
        &mut self,
        field: &Field,
        grid: &GridSpec,
        options: &MeshOptions,
    ) -> Result<Mesh, PolygonizeError> {
        let mut mesh = Mesh::default();
        self.polygonize_into(field, grid, options, None, &mut mesh)?;
        Ok(mesh)
    }

    /// [`Octree::polygonize`] into `mesh` (its contents replaced, its memory reused), reporting
    /// progress (units: 1 for the subdivision, 1 for the meshing).
    pub fn polygonize_into(
        &mut self,
        field: &Field,
        grid: &GridSpec,
        options: &MeshOptions,
        progress: Progress<'_>,
        mesh: &mut Mesh,
    ) -> Result<OctreeStats, PolygonizeError> {
        check_grid(grid)?;
        if let Some(r) = &options.refine {
            r.validate()?;
        }
        if !matches!(self.leaf_size, 1 | 2 | 4) {
            return Err(PolygonizeError::BadParameter {
                name: "octree leaf size",
                value: self.leaf_size.to_string(),
                expected: "1, 2 or 4 cells a side",
            });
        }
        if !options.skip_by_bounds {
            // every cell is a leaf: its index, its corners and about a sample each
            let bytes = grid.cell_count().saturating_mul(12 + 32 + 24);
            if bytes > options.max_bytes {
                return Err(PolygonizeError::TooLarge { cells: grid.cells, bytes, limit: options.max_bytes });
            }
        }
        self.stats = OctreeStats::default();
        self.mesher.clear(grid);
        let reporter = Reporter::new(progress, 2);
        field.prepare();
        let cells = grid.cells.map(|c| c as u32);
        let root = cells.iter().copied().max().unwrap_or(1).next_power_of_two();
        self.arena.clear();
        let bounder = match field {
            Field::Blobby(b) => {
                self.arena.extend(0..b.primitives().len() as u32);
                Bounder::Blobby { threshold: b.threshold(), primitives: b.primitives() }
            }
            other => Bounder::Field(other),
        };
        let root_list = List { start: 0, end: self.arena.len() };
        let walk = Walk {
            bounder,
            min: grid.bounds.min,
            h: grid.cell_size(),
            cells,
            margin: 1e-3 * grid.cell_size().min_element(),
            skip_by_bounds: options.skip_by_bounds,
            parallel: rayon::current_num_threads() > 1,
            leaf_size: self.leaf_size.min(root),
        };
        self.leaves.clear();
        let cells_visited = walk.descend([0; 3], root, root_list, &mut self.arena, &mut self.leaves);
        reporter.add(1);
        let counts =
            self.mesher.mesh(field, grid, &self.leaves, walk.leaf_size, options.normals, options.refine.as_ref(), options.max_bytes, mesh)?;
        reporter.finish();
        self.stats = OctreeStats {
            cells_visited,
            leaves: self.leaves.len() as u64,
            cells_meshed: counts.cells,
            surface_cells: counts.surface_cells,
            evaluations: self.mesher.points.len() as u64,
            vertices: mesh.positions.len() as u64,
        };
        Ok(self.stats)
    }
}

/// Meshes `field` over the lattice of `grid` with the adaptive octree (see [`Octree`]): the mesh
/// of dense [`marching_cubes`](crate::marching_cubes()), sampling only near the surface.
///
/// Refuses an invalid grid, more than 2²⁰ − 1 cells on an axis, a field that is NaN at a sampled
/// lattice point, and meshes whose memory would exceed `options.max_bytes`.
pub fn octree(
    field: &Field,
    grid: &GridSpec,
    options: &MeshOptions,
    progress: Progress<'_>,
) -> Result<Mesh, PolygonizeError> {
    let mut mesh = Mesh::default();
    Octree::new().polygonize_into(field, grid, options, progress, &mut mesh)?;
    Ok(mesh)
}
