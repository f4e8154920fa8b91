//! The adaptive octree polygonizer: see [`Octree`]. The subdivision is in `walk`, the meshing of
//! each brick (a subtree that one task walks down and meshes) in `brick`, and the joining of the
//! bricks' meshes in `assemble`.

mod assemble;
pub(crate) mod brick;
mod walk;

use crate::driver::{Polygonizer, begin, mesh_once};
use crate::lattice_map::LatticeMap;
use crate::progress::Progress;
use crate::{GridSpec, MeshOptions, PolygonizeError};
use assemble::Layout;
use brick::{BrickOut, Ctx, Scratch, mesh_brick};
use isotrace_field::Field;
use isotrace_mesh::Mesh;
use rayon::prelude::*;
use std::sync::Mutex;
pub(crate) use walk::{List, Walk};
use walk::{Reach, find_bricks};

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
    /// A lattice point on a face between two bricks ([`Octree::with_brick_size`]) that both
    /// need is evaluated, and counted, twice.
    pub evaluations: u64,
    /// Vertices, each with one gradient evaluation when normals are on.
    pub vertices: u64,
}

/// The default [`Octree::with_leaf_size`]: 2. Smaller leaves sample fewer points but test many
/// more octants against the field's bounds; larger ones test fewer octants but sample more points.
/// With many primitives reaching each leaf the octant tests cost more than the samples they save
/// at leaves of 1, and 2 balances the two; with only a few primitives in all, an octant test is
/// cheap relative to its samples only up to larger leaves (4 can then be faster).
pub const DEFAULT_LEAF_SIZE: u32 = 2;

/// The default [`Octree::with_brick_size`]: 64 cells a side.
pub const DEFAULT_BRICK_SIZE: u32 = 64;

/// Meshes whose brick buffers exceed this many bytes do not keep them for the next mesh.
const KEEP_BYTES: usize = 64 << 20;

/// The adaptive octree: marching cubes that skips empty space adaptively and meshes at one level.
///
/// Following the octree polygonizers surveyed by Bloomenthal ("Polygonization of implicit
/// surfaces", 1988; Bloomenthal et al., *Introduction to Implicit Surfaces*, 1997, ch. 4) and
/// the interval subdivision of Snyder ("Interval analysis for computer graphics", 1992), the root
/// cube (the smallest power-of-two block of lattice cells covering the grid, clipped to the grid)
/// is split recursively into octants; an octant is **discarded when [`Field::value_bounds`] over
/// its box (grown by a thousandth of a cell, against rounding) proves it all inside or all
/// outside**. Bounds, not corner signs: a blob or a thin sheet that misses every corner of a coarse
/// octant is still inside its bounds, so it is never lost (corner signs would drop it). For a
/// blobby field the bound is the same sum of each primitive's exact range, over a list of the
/// primitives reaching the parent octant that is handed down the tree (so no index is searched per
/// octant). A leaf-sized octant of a blobby field whose kernels all have Lipschitz gradients
/// (every kernel but Blinn's,
/// [`Kernel::gradient_lipschitz_normalized`](isotrace_field::Kernel::gradient_lipschitz_normalized))
/// is bounded instead by Taylor's theorem about its center, F(m) ± (Σₐ |∂ₐF(m)| hₐ + ½ L |h|²): also sound, and on
/// boxes of a few cells tighter than the sum of ranges where several primitives overlap (fewer
/// leaves are sampled).
/// Subdivision stops at leaves of 2 × 2 × 2 lattice cells by default (1 or 4 with
/// [`Octree::with_leaf_size`]); each surviving leaf is meshed as soon as the walk reaches it, with
/// the dense driver's per-cell triangulation and interpolation, classifying each cell by its corners
/// exactly as the dense driver does. A leaf of a blobby field is sampled over the primitives of its
/// list (which keeps every primitive whose support meets the octant, so the values are the dense
/// driver's to the bit), again with no index searched per point.
///
/// **Bricks.** The tree is cut at octants of 64 cells a side ([`Octree::with_brick_size`]); each
/// brick is walked down and meshed by one rayon task with dense per-point tables of its own (no
/// hash map anywhere), and the bricks' meshes are then joined: an edge on a face between two bricks
/// is given its vertex by the brick above, which the brick below refers to (see `brick.rs`), and
/// the bricks' vertices and triangles are copied into the output in parallel.
///
/// **Meshes at one level; skips empty space adaptively.** Every cell meshed is one lattice cell of
/// the grid, so there are no cells of different sizes to crack apart: the mesh is watertight and
/// manifold by construction, and it is *the same mesh as dense [`marching_cubes`](crate::marching_cubes())
/// on the same grid* (the same vertices and triangles; only their numbering differs), because a
/// discarded octant's lattice points all have one sign and its cells hold no triangle either way.
/// What adapts is the work: the field is sampled only at the lattice points of surviving leaves.
///
/// Depth D means 2^D cells along the grid's longest axis ([`GridSpec::for_depth`]); any grid
/// works (the root block is clipped to it). The output does not depend on the number of threads
/// (bricks are numbered in the walk's order). An [`Octree`] keeps its buffers from mesh to mesh,
/// for animation (up to 64 MiB of them: a larger mesh's are freed).
///
/// ```
/// use isotrace_field::{Blobby, Field, Kernel};
/// use isotrace_geom::{Aabb, Point3};
/// use isotrace_polygonize::{GridSpec, MeshOptions, Octree, Polygonizer};
/// let mut blobs = Blobby::new(0.5);
/// blobs.add_ball(Point3::new(-0.5, 0.0, 0.0), 1.0, 1.0, Kernel::Metaball);
/// blobs.add_ball(Point3::new(0.5, 0.0, 0.0), 1.0, 1.0, Kernel::Metaball);
/// let grid = GridSpec::for_depth(Aabb::around(Point3::ZERO, 1.6), 5)?;
/// let mut octree = Octree::new();
/// let mesh = octree.polygonize(&Field::from(blobs), &grid, &MeshOptions::default())?;
/// assert!(mesh.is_watertight() && mesh.volume() > 0.0);
/// let stats = octree.stats();
/// assert!(stats.evaluations < grid.sample_count() / 4); // far fewer samples than dense
/// # Ok::<(), isotrace_polygonize::PolygonizeError>(())
/// ```
///
/// An octree polygonizer that keeps its buffers from one mesh to the next (for animation: once
/// the buffers have grown, meshing a frame allocates nothing but the output, and
/// [`Octree::polygonize_into`] reuses that too).
#[derive(Debug)]
pub struct Octree {
    leaf_size: u32,
    brick_size: u32,
    /// The lists of primitives reaching the octants on the path being walked above the bricks.
    arena: Vec<u32>,
    /// The bricks found (origin, their primitives in `brick_lists`).
    brick_nodes: Vec<([u32; 3], List)>,
    brick_lists: Vec<u32>,
    bricks: Vec<BrickOut>,
    /// One working memory per thread.
    scratch: Vec<Mutex<Scratch>>,
    brick_index: LatticeMap,
    /// The primitives as the walk bounds them.
    reach: Vec<Reach>,
    stats: OctreeStats,
}

impl Default for Octree {
    fn default() -> Self {
        Self {
            leaf_size: DEFAULT_LEAF_SIZE,
            brick_size: DEFAULT_BRICK_SIZE,
            arena: Vec::new(),
            brick_nodes: Vec::new(),
            brick_lists: Vec::new(),
            bricks: Vec::new(),
            scratch: Vec::new(),
            brick_index: LatticeMap::default(),
            reach: Vec::new(),
            stats: OctreeStats::default(),
        }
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

    /// This octree with bricks of `cells` lattice cells a side (a power of two from 4 to 256;
    /// default [`DEFAULT_BRICK_SIZE`]; at least the leaf size): the subtrees that one task walks
    /// and meshes on its own, with dense per-point tables of (`cells` + 1)³ entries. The mesh is
    /// the same for every brick size; only the work differs (smaller bricks sample the points on
    /// their shared faces twice, larger ones need larger tables). Other sizes are refused when
    /// meshing.
    pub fn with_brick_size(mut self, cells: u32) -> Self {
        self.brick_size = cells;
        self
    }
}

/// The sizes of one run, in lattice cells a side.
struct Sizes {
    /// The grid's cells per axis.
    cells: [u32; 3],
    /// The root block: the smallest power of two covering the grid.
    root: u32,
    leaf: u32,
    brick: u32,
}

impl Octree {
    /// Refuses leaf and brick sizes the octree does not take, and (when nothing is skipped by
    /// bounds, so that every cell is a leaf) a grid whose bookkeeping alone exceeds the limit.
    fn check_sizes(&self, grid: &GridSpec, options: &MeshOptions) -> Result<(), PolygonizeError> {
        if !matches!(self.leaf_size, 1 | 2 | 4) {
            return Err(PolygonizeError::BadParameter {
                name: "octree leaf size",
                value: self.leaf_size.to_string(),
                expected: "1, 2 or 4 cells a side",
            });
        }
        if !(self.brick_size.is_power_of_two() && (4..=256).contains(&self.brick_size)) {
            return Err(PolygonizeError::BadParameter {
                name: "octree brick size",
                value: self.brick_size.to_string(),
                expected: "a power of two from 4 to 256 cells a side",
            });
        }
        if !options.skip_by_bounds {
            // every cell is a leaf: its index, its corners and about a sample each
            let bytes = grid.cell_count().saturating_mul(12 + 32 + 24);
            if bytes > options.max_bytes {
                return Err(PolygonizeError::TooLarge { cells: grid.cells, bytes, limit: options.max_bytes });
            }
        }
        Ok(())
    }

    /// The run's sizes: leaves and bricks clipped to the root block.
    fn sizes(&self, grid: &GridSpec) -> Sizes {
        let cells = grid.cells.map(|c| c as u32);
        let root = cells.iter().copied().max().unwrap_or(1).next_power_of_two();
        let leaf = self.leaf_size.min(root);
        let brick = self.brick_size.max(leaf).min(root);
        Sizes { cells, root, leaf, brick }
    }
}

/// Walks each brick of `nodes` (origins, and lists in `lists`) down to its leaves and meshes it, in
/// parallel, into `bricks` (grown to the bricks' number), with one working memory per thread from
/// `scratch` (grown to `threads`).
fn mesh_bricks(
    walk: &Walk<'_>,
    ctx: &Ctx<'_>,
    nodes: &[([u32; 3], List)],
    lists: &[u32],
    bricks: &mut Vec<BrickOut>,
    scratch: &mut Vec<Mutex<Scratch>>,
    threads: usize,
) {
    if bricks.len() < nodes.len() {
        bricks.resize_with(nodes.len(), BrickOut::default);
    }
    if scratch.len() < threads {
        scratch.resize_with(threads, Mutex::default);
    }
    let scratch = &*scratch;
    for_each_pair(nodes, &mut bricks[..nodes.len()], |&(origin, list), out| {
        let ids = &lists[list.start..list.end];
        let slot = rayon::current_thread_index().unwrap_or(0) % scratch.len();
        match scratch[slot].try_lock() {
            Ok(mut s) => mesh_brick(walk, ctx, origin, ids, &mut s, out),
            Err(_) => mesh_brick(walk, ctx, origin, ids, &mut Scratch::default(), out),
        }
    });
}

/// The statistics of a run whose walk above the bricks tested `top_tested` octants.
fn collect_stats(bricks: &[BrickOut], top_tested: u64, vertices: u64) -> OctreeStats {
    let mut stats = OctreeStats { cells_visited: top_tested, vertices, ..OctreeStats::default() };
    for b in bricks {
        let c = &b.counts;
        stats.cells_visited += c.octants;
        stats.leaves += c.leaves;
        stats.cells_meshed += c.cells;
        stats.surface_cells += c.surface_cells;
        stats.evaluations += c.evaluations;
    }
    stats
}

/// Runs `f` on each (item, output) pair, in parallel when there is more than one thread and
/// more than one item.
fn for_each_pair<A: Sync, B: Send>(items: &[A], outs: &mut [B], f: impl Fn(&A, &mut B) + Sync) {
    if items.len() <= 1 || rayon::current_num_threads() == 1 {
        items.iter().zip(outs.iter_mut()).for_each(|(a, b)| f(a, b));
    } else {
        items.par_iter().zip(outs.par_iter_mut()).with_max_len(1).for_each(|(a, b)| f(a, b));
    }
}

impl Polygonizer for Octree {
    type Stats = OctreeStats;

    /// Meshes `field` over the lattice of `grid` (see the [`Octree`] page; the mesh is that of
    /// dense marching cubes on the same grid), reporting progress (units: 1 for the subdivision, 1
    /// for the meshing). Also refuses leaf and brick sizes other than those
    /// [`Octree::with_leaf_size`] and [`Octree::with_brick_size`] allow.
    fn polygonize_into(
        &mut self,
        field: &Field,
        grid: &GridSpec,
        options: &MeshOptions,
        progress: Progress<'_>,
        mesh: &mut Mesh,
    ) -> Result<OctreeStats, PolygonizeError> {
        let reporter = begin(field, grid, options, progress, 2)?;
        self.check_sizes(grid, options)?;
        mesh.positions.clear();
        mesh.normals.clear();
        mesh.triangles.clear();
        self.stats = OctreeStats::default();
        let Sizes { cells, root, leaf, brick } = self.sizes(grid);
        let threads = rayon::current_num_threads().max(1);
        let scratch_bytes = Scratch::bytes_for(brick).saturating_mul(threads as u64);
        if scratch_bytes > options.max_bytes {
            return Err(PolygonizeError::TooLarge {
                cells: grid.cells,
                bytes: scratch_bytes,
                limit: options.max_bytes,
            });
        }
        Walk::prepare(field, &mut self.reach, &mut self.arena);
        let walk = Walk::new(field, grid, options, &self.reach);
        let ctx = Ctx {
            field,
            blobby: walk.blobby(field),
            min: grid.bounds.min,
            h: grid.cell_size(),
            cells,
            brick,
            leaf,
            normals: options.normals,
            refine: options.refine.as_ref(),
        };

        // 1. the walk down to the bricks
        let top_tested = find_bricks(&walk, brick, root, &mut self.arena, &mut self.brick_nodes, &mut self.brick_lists);
        // 2. each brick walked down to its leaves and meshed, in parallel
        mesh_bricks(&walk, &ctx, &self.brick_nodes, &self.brick_lists, &mut self.bricks, &mut self.scratch, threads);
        reporter.add(1);
        let bricks = &mut self.bricks[..self.brick_nodes.len()];
        if let Some(e) = bricks.iter_mut().find_map(|b| b.error.take()) {
            return Err(e);
        }
        // 3. the assembly: every brick's vertices numbered after those of the bricks before it,
        // references to the vertices of the bricks above resolved
        let layout = Layout::new(bricks, brick, &mut self.brick_index, &ctx, threads)?;
        let (vertices, triangles) = (layout.vertices(), layout.triangles());
        let held: u64 = bricks.iter().map(|b| b.bytes() as u64).sum::<u64>() + scratch_bytes;
        let mesh_bytes = vertices * if ctx.normals { 24 } else { 12 } + triangles * 12;
        if held + mesh_bytes > options.max_bytes {
            return Err(PolygonizeError::TooLarge {
                cells: grid.cells,
                bytes: held + mesh_bytes,
                limit: options.max_bytes,
            });
        }
        // 4. the output
        layout.write(bricks, ctx.normals, mesh);
        reporter.finish();

        let stats = collect_stats(bricks, top_tested, vertices);
        if held as usize > KEEP_BYTES {
            self.bricks.iter_mut().for_each(BrickOut::release);
            self.bricks.clear();
        }
        self.stats = stats;
        Ok(stats)
    }

    fn stats(&self) -> OctreeStats {
        self.stats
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
    mesh_once::<Octree>(field, grid, options, progress)
}
