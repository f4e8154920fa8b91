//! The adaptive octree polygonizer: see [`Octree`].

use crate::brick::{BrickOut, Ctx, FOREIGN, Scratch, mesh_brick};
use crate::driver::{Polygonizer, begin, mesh_once};
use crate::field_vertex::{field_vertex, to_f32};
use crate::lattice_map::{LatticeMap, point_key};
use crate::normals::fix_normals;
use crate::progress::Progress;
use crate::{GridSpec, MeshOptions, PolygonizeError};
use glam::{DVec3, Vec3};
use isotrace_field::{Blobby, Field, Interval, Kernel, Primitive, Skeleton};
use isotrace_geom::Aabb;
use isotrace_mesh::Mesh;
use rayon::prelude::*;
use std::sync::Mutex;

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

/// Leaves whose parent's list holds at least this many primitives are bounded by Taylor's theorem
/// ([`Walk::leaf_may_cross`]), others by the sum of ranges: where several primitives overlap,
/// their ranges' extremes lie at different corners and the sum is loose, while their gradients
/// partly cancel; one or two are bounded nearly exactly by the sum, more tightly than by Taylor.
const TAYLOR_MIN_PRIMITIVES: usize = 4;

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
/// (every kernel but Blinn's, [`Kernel::gradient_lipschitz_normalized`]) is bounded instead by
/// Taylor's theorem about its center, F(m) ± (Σₐ |∂ₐF(m)| hₐ + ½ L |h|²): also sound, and on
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

/// How octants are bounded.
enum Bounder<'a> {
    /// By [`Field::value_bounds`].
    Field(&'a Field),
    /// A blobby field at the root: [`isotrace_field::Blobby::sum_bounds`]'s sum of each reaching
    /// primitive's exact range, over the primitives that reach the parent octant (a list handed
    /// down the tree, as in Bloomenthal and Wyvill's polygonizers), so that no index is searched
    /// per octant. The lists keep every primitive whose support meets the octant
    /// ([`Primitive::range_if_reaching`]), so a leaf's list also serves to evaluate the field there.
    Blobby { threshold: f64, primitives: &'a [Primitive], reach: &'a [Reach] },
}

/// A primitive as the walk bounds it: a ball's numbers at hand (no skeleton to match, no
/// division), or a segment, bounded by [`Primitive::range_if_reaching`].
#[derive(Clone, Copy, Debug)]
struct Reach {
    /// A ball's center (unused for a segment).
    center: DVec3,
    /// The squared support radius: beyond it the primitive is exactly 0.
    support2: f64,
    /// 1 / R², as the field's evaluation computes it (so that the bound's q = s / R² is rounded
    /// as the samples' is).
    inverse_radius2: f64,
    strength: f64,
    kernel: Kernel,
    ball: bool,
    /// A Lipschitz constant of the primitive's gradient (infinite for a kernel without one).
    gradient_lipschitz: f64,
}

impl Reach {
    fn new(p: &Primitive) -> Self {
        let (center, ball) = match p.skeleton {
            Skeleton::Point(c) => (c, true),
            Skeleton::Segment(a, _) => (a, false),
        };
        let support = p.kernel.support_radius(p.radius);
        Self {
            center,
            support2: support * support,
            inverse_radius2: 1.0 / (p.radius * p.radius),
            strength: p.strength,
            kernel: p.kernel,
            ball,
            gradient_lipschitz: p
                .kernel
                .gradient_lipschitz_normalized()
                .map_or(f64::INFINITY, |l| l * p.strength.abs() / (p.radius * p.radius)),
        }
    }

    /// The primitive's (min, max) over `b`, or `None` when its support misses `b` (as
    /// [`Primitive::range_if_reaching`]; for a ball, each kernel value is taken at q = s · (1/R²),
    /// the rounding of the samples, and the kernels decrease with q).
    #[inline(always)]
    fn range(&self, b: &Aabb, primitive: &Primitive) -> Option<(f64, f64)> {
        if !self.ball {
            return primitive.range_if_reaching(b);
        }
        let s0 = b.distance_squared_to(self.center);
        if s0 >= self.support2 {
            return None;
        }
        let s1 = b.max_distance_squared_to(self.center);
        let hi = self.kernel.value_normalized(s0 * self.inverse_radius2);
        let lo = self.kernel.value_normalized(s1 * self.inverse_radius2);
        let a = self.strength;
        Some(if a >= 0.0 { (a * lo, a * hi) } else { (a * hi, a * lo) })
    }
}

/// The subdivision's fixed inputs.
pub(crate) struct Walk<'a> {
    bounder: Bounder<'a>,
    /// The lattice's lowest point and cell size (as [`GridSpec::point`] computes them).
    min: DVec3,
    h: DVec3,
    /// Cells per axis.
    cells: [u32; 3],
    /// How much to grow a box before bounding it.
    margin: f64,
    skip_by_bounds: bool,
    /// The blobby root, when every kernel has a Lipschitz gradient: leaves are then tested by a
    /// Taylor bound ([`Walk::leaf_may_cross`]).
    taylor: Option<&'a Blobby>,
}

/// The primitives reaching an octant: `arena[start..end]`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct List {
    pub(crate) start: usize,
    pub(crate) end: usize,
}

impl Walk<'_> {
    /// The box of the octant of `size` cells at `origin`, clipped to the grid, grown by the margin.
    #[inline(always)]
    fn octant_box(&self, origin: [u32; 3], size: u32) -> Aabb {
        let point = |p: [u32; 3]| self.min + self.h * DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        let hi = [0, 1, 2].map(|a| (origin[a] + size).min(self.cells[a]));
        Aabb::new(point(origin), point(hi)).expanded(self.margin)
    }

    /// Whether the leaves below an octant whose list is `parent` are tested by
    /// [`Walk::leaf_may_cross`] (and keep the parent's list).
    #[inline]
    pub(crate) fn tests_leaves_by_taylor(&self, parent: List) -> bool {
        self.skip_by_bounds && self.taylor.is_some() && parent.end - parent.start >= TAYLOR_MIN_PRIMITIVES
    }

    /// Whether the leaf of `size` cells at `origin` may hold the surface, for a blobby root
    /// whose primitives' gradients are Lipschitz: with m the box's center, h its half extents and
    /// L the sum of the gradient Lipschitz constants of `parent`'s primitives (a superset of
    /// those reaching the leaf), F lies within F(m) ± (Σₐ |∂ₐF(m)| hₐ + ½ L |h|²) over the box
    /// (Taylor's theorem with a Lipschitz gradient), widened by a rounding allowance. On boxes of
    /// a few cells this is much tighter than the sum of the primitives' ranges (whose extremes
    /// lie at different corners), so fewer leaves are sampled. The leaf keeps `parent` as its list.
    #[inline]
    pub(crate) fn leaf_may_cross(&self, origin: [u32; 3], size: u32, parent: List, arena: &[u32]) -> bool {
        let (Some(blobby), Bounder::Blobby { threshold, reach, .. }) = (self.taylor, &self.bounder) else {
            return true;
        };
        let b = self.octant_box(origin, size);
        let (m, h) = (b.center(), 0.5 * (b.max - b.min));
        let ids = &arena[parent.start..parent.end];
        let (f, g) = blobby.sum_and_gradient_over(ids, m);
        let (mut lipschitz, mut scale) = (0.0, 1.0);
        for &id in ids {
            let r = &reach[id as usize];
            lipschitz += r.gradient_lipschitz;
            scale += r.strength.abs();
        }
        let linear = g.x.abs() * h.x + g.y.abs() * h.y + g.z.abs() * h.z;
        let rest = 0.5 * lipschitz * h.length_squared();
        // the rounding of F(m), of the samples and of this sum, generously
        let slack = 1e-12 * (scale + linear + rest);
        let reach = linear + rest + slack;
        let bounds = Interval::new(threshold - (f + reach), threshold - (f - reach));
        !(to_f32(bounds.lo) > 0.0 || to_f32(bounds.hi) <= 0.0)
    }

    /// Whether octants are tested at all (1) or not (0), for the count of tests.
    #[inline]
    pub(crate) fn tests(&self) -> bool {
        self.skip_by_bounds
    }

    /// Whether the octant of `size` cells at `origin` may hold the surface (or is not tested);
    /// for a blobby field, appends the primitives of `parent` that reach it to `arena`.
    #[inline]
    pub(crate) fn may_cross(&self, origin: [u32; 3], size: u32, parent: List, arena: &mut Vec<u32>) -> bool {
        if !self.skip_by_bounds {
            return true;
        }
        let b = self.octant_box(origin, size);
        let bounds = match self.bounder {
            Bounder::Field(field) => field.value_bounds(&b),
            Bounder::Blobby { threshold, primitives, reach } => {
                let (mut lo, mut hi) = (0.0, 0.0);
                for i in parent.start..parent.end {
                    let id = arena[i];
                    if let Some((l, h)) = reach[id as usize].range(&b, &primitives[id as usize]) {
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
}

/// The walk above the bricks: collects the bricks (octants of `brick` cells) that may hold the
/// surface, in Morton order, with the primitives reaching each; returns the octants tested.
struct TopWalk<'a, 'w> {
    walk: &'a Walk<'w>,
    brick: u32,
    nodes: &'a mut Vec<([u32; 3], List)>,
    lists: &'a mut Vec<u32>,
}

impl TopWalk<'_, '_> {
    fn descend(&mut self, origin: [u32; 3], size: u32, parent: List, arena: &mut Vec<u32>) -> u64 {
        if origin.iter().zip(&self.walk.cells).any(|(o, n)| o >= n) {
            return 0;
        }
        let tested = self.walk.tests() as u64;
        let start = arena.len();
        if !self.walk.may_cross(origin, size, parent, arena) {
            arena.truncate(start);
            return tested;
        }
        let list = List { start, end: arena.len() };
        if size <= self.brick {
            let first = self.lists.len();
            self.lists.extend_from_slice(&arena[list.start..list.end]);
            self.nodes.push((origin, List { start: first, end: self.lists.len() }));
            arena.truncate(start);
            return tested;
        }
        let half = size / 2;
        let mut below = 0;
        for c in 0..8 {
            let child = [
                origin[0] + half * (c & 1) as u32,
                origin[1] + half * ((c >> 1) & 1) as u32,
                origin[2] + half * (c >> 2) as u32,
            ];
            below += self.descend(child, half, list, arena);
        }
        arena.truncate(start);
        tested + below
    }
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

/// Fills `out` with the concatenation of the parts `part(0)`, `part(1)`, ... (`starts[b]` the
/// first index of part `b`, `starts` ending with the total), each item `x` of part `b` written as
/// `map(b, x)`. In parallel over the output (each thread finding the parts its range covers) when
/// there are several threads and enough items, written once into the output's memory either way
/// (no zero fill first: a fresh output is touched once, by the thread that writes it).
fn gather<'a, S: Sync + 'a, T: Send>(
    out: &mut Vec<T>,
    starts: &[u64],
    part: impl Fn(usize) -> &'a [S] + Sync,
    map: impl Fn(usize, &S) -> T + Sync,
) {
    let total = starts.last().map_or(0, |&n| n as usize);
    let parts = starts.len().saturating_sub(1);
    if rayon::current_num_threads() == 1 || total < 1 << 16 {
        out.clear();
        out.reserve(total);
        for b in 0..parts {
            out.extend(part(b).iter().map(|x| map(b, x)));
        }
        return;
    }
    (0..total)
        .into_par_iter()
        .with_min_len(1 << 14)
        .map_init(
            || 0usize,
            |b, g| {
                let g64 = g as u64;
                if !(starts[*b] <= g64 && g64 < starts[*b + 1]) {
                    // the part holding g: the last whose start is at most g (empty parts skipped)
                    *b = starts.partition_point(|&s| s <= g64) - 1;
                }
                map(*b, &part(*b)[g - starts[*b] as usize])
            },
        )
        .collect_into_vec(out);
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
        mesh.positions.clear();
        mesh.normals.clear();
        mesh.triangles.clear();
        self.stats = OctreeStats::default();
        let cells = grid.cells.map(|c| c as u32);
        let root = cells.iter().copied().max().unwrap_or(1).next_power_of_two();
        let leaf = self.leaf_size.min(root);
        let brick = self.brick_size.max(leaf).min(root);
        let threads = rayon::current_num_threads().max(1);
        let scratch_bytes = Scratch::bytes_for(brick).saturating_mul(threads as u64);
        if scratch_bytes > options.max_bytes {
            return Err(PolygonizeError::TooLarge {
                cells: grid.cells,
                bytes: scratch_bytes,
                limit: options.max_bytes,
            });
        }
        self.arena.clear();
        let (bounder, blobby) = match field {
            Field::Blobby(b) => {
                self.arena.extend(0..b.primitives().len() as u32);
                self.reach.clear();
                self.reach.extend(b.primitives().iter().map(Reach::new));
                let bounder =
                    Bounder::Blobby { threshold: b.threshold(), primitives: b.primitives(), reach: &self.reach };
                (bounder, options.skip_by_bounds.then_some(b))
            }
            other => (Bounder::Field(other), None),
        };
        let walk = Walk {
            bounder,
            min: grid.bounds.min,
            h: grid.cell_size(),
            cells,
            margin: 1e-3 * grid.cell_size().min_element(),
            skip_by_bounds: options.skip_by_bounds,
            taylor: blobby.filter(|_| self.reach.iter().all(|r| r.gradient_lipschitz.is_finite())),
        };
        let ctx = Ctx {
            field,
            blobby,
            min: grid.bounds.min,
            h: grid.cell_size(),
            cells,
            brick,
            leaf,
            normals: options.normals,
            refine: options.refine.as_ref(),
        };

        // 1. the walk down to the bricks
        self.brick_nodes.clear();
        self.brick_lists.clear();
        let root_list = List { start: 0, end: self.arena.len() };
        let top_tested = TopWalk { walk: &walk, brick, nodes: &mut self.brick_nodes, lists: &mut self.brick_lists }
            .descend([0; 3], root, root_list, &mut self.arena);

        // 2. each brick walked down to its leaves and meshed, in parallel
        let nb = self.brick_nodes.len();
        if self.bricks.len() < nb {
            self.bricks.resize_with(nb, BrickOut::default);
        }
        if self.scratch.len() < threads {
            self.scratch.resize_with(threads, Mutex::default);
        }
        {
            let (lists, scratch) = (&self.brick_lists, &self.scratch);
            for_each_pair(&self.brick_nodes, &mut self.bricks[..nb], |&(origin, list), out| {
                let ids = &lists[list.start..list.end];
                let slot = rayon::current_thread_index().unwrap_or(0) % scratch.len();
                match scratch[slot].try_lock() {
                    Ok(mut s) => mesh_brick(&walk, &ctx, origin, ids, &mut s, out),
                    Err(_) => mesh_brick(&walk, &ctx, origin, ids, &mut Scratch::default(), out),
                }
            });
        }
        reporter.add(1);
        let bricks = &mut self.bricks[..nb];
        if let Some(e) = bricks.iter_mut().find_map(|b| b.error.take()) {
            return Err(e);
        }

        // 3. the assembly: every brick's vertices numbered after those of the bricks before it,
        // references to the vertices of the bricks above resolved
        self.brick_index.clear();
        for (i, b) in bricks.iter().enumerate() {
            self.brick_index.get_or_insert(point_key(b.origin.map(|c| c / brick)), i as u32);
        }
        let mut vertex_base = Vec::with_capacity(nb + 1);
        let mut triangle_base = Vec::with_capacity(nb + 1);
        let (mut v, mut t) = (0u64, 0u64);
        for b in bricks.iter() {
            vertex_base.push(v);
            triangle_base.push(t);
            v += b.positions.len() as u64;
            t += b.triangles.len() as u64;
        }
        vertex_base.push(v);
        triangle_base.push(t);
        let (edge_vertices, triangles) = (v, t);
        if edge_vertices > u32::MAX as u64 / 2 {
            return Err(PolygonizeError::TooManyVertices { vertices: edge_vertices });
        }
        let index = &self.brick_index;
        let resolve = |b: &BrickOut| -> Vec<u32> {
            b.foreign
                .iter()
                .map(|f| {
                    index
                        .get(point_key(f.owner.map(|c| c / brick)))
                        .and_then(|o| {
                            let face = &bricks[o as usize].face;
                            let i = face.binary_search_by_key(&f.key, |&(k, _)| k).ok()?;
                            Some((vertex_base[o as usize] + face[i].1 as u64) as u32)
                        })
                        .unwrap_or(u32::MAX)
                })
                .collect()
        };
        let mut resolved: Vec<Vec<u32>> = if nb > 1 && threads > 1 {
            bricks.par_iter().map(resolve).collect()
        } else {
            bricks.iter().map(resolve).collect()
        };
        // edges whose owner did not mesh them (never with sound bounds: the cells on both sides of
        // a crossed edge are mixed, so no bound discards them): a vertex of their own, once each
        let mut extra_positions = Vec::new();
        let mut extra_normals = Vec::new();
        let mut extra_fallback = Vec::new();
        {
            let mut extra = LatticeMap::default();
            for (b, r) in bricks.iter().zip(resolved.iter_mut()) {
                for (f, g) in b.foreign.iter().zip(r.iter_mut()) {
                    if *g != u32::MAX {
                        continue;
                    }
                    let next = (edge_vertices + extra_positions.len() as u64) as u32;
                    let (id, new) = extra.get_or_insert(f.key, next);
                    if new {
                        let (fa, fb) = (f.ends[0] as f64, f.ends[1] as f64);
                        let p = f.point.map(|c| c as usize);
                        let axis = f.axis as usize;
                        let (position, normal) = field_vertex(
                            field,
                            ctx.min,
                            ctx.h,
                            p,
                            axis,
                            fa / (fa - fb),
                            ctx.normals,
                            ctx.refine,
                            fa <= 0.0,
                        );
                        extra_positions.push(position);
                        if ctx.normals {
                            if normal == Vec3::ZERO {
                                let d = Vec3::AXES[axis];
                                extra_normals.push(if fa <= 0.0 { d } else { -d });
                                extra_fallback.push(id);
                            } else {
                                extra_normals.push(normal);
                            }
                        }
                    }
                    *g = id;
                }
            }
        }
        let vertices = edge_vertices + extra_positions.len() as u64;
        let held: u64 = bricks.iter().map(|b| b.bytes() as u64).sum::<u64>() + scratch_bytes;
        let mesh_bytes = vertices * if ctx.normals { 24 } else { 12 } + triangles * 12;
        if held + mesh_bytes > options.max_bytes {
            return Err(PolygonizeError::TooLarge {
                cells: grid.cells,
                bytes: held + mesh_bytes,
                limit: options.max_bytes,
            });
        }

        // 4. the output, each brick's part copied (and its triangles renumbered) in parallel,
        // straight into the output's memory (no zero fill first: a fresh output is touched once)
        gather(&mut mesh.positions, &vertex_base, |b| &bricks[b].positions, |_, &p| p);
        if ctx.normals {
            gather(&mut mesh.normals, &vertex_base, |b| &bricks[b].normals, |_, &n| n);
        }
        gather(
            &mut mesh.triangles,
            &triangle_base,
            |b| &bricks[b].triangles,
            |b, t| {
                let base = vertex_base[b] as u32;
                t.map(|c| if c & FOREIGN == 0 { c + base } else { resolved[b][(c & !FOREIGN) as usize] })
            },
        );
        mesh.positions.extend_from_slice(&extra_positions);
        mesh.normals.extend_from_slice(&extra_normals);
        let mut fallback: Vec<u32> = bricks
            .iter()
            .zip(&vertex_base)
            .flat_map(|(b, &base)| b.fallback.iter().map(move |&v| v + base as u32))
            .collect();
        fallback.extend(extra_fallback);
        if !fallback.is_empty() {
            fix_normals(mesh, &fallback);
        }
        reporter.finish();

        let mut stats = OctreeStats { cells_visited: top_tested, vertices, ..OctreeStats::default() };
        for b in bricks.iter() {
            let c = &b.counts;
            stats.cells_visited += c.octants;
            stats.leaves += c.leaves;
            stats.cells_meshed += c.cells;
            stats.surface_cells += c.surface_cells;
            stats.evaluations += c.evaluations;
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use isotrace_geom::Point3;
    use isotrace_geom::test_random::SplitMix;

    /// The Taylor test of leaves never discards a leaf with a sign change: on random blobby fields
    /// (balls and segments, both signs, every kernel with a Lipschitz gradient) and random leaves
    /// of 1, 2 and 4 cells, whenever the test says "no surface", the field sampled densely in the
    /// leaf's box has one sign (in f32, as the mesher classifies it), and agrees with the bounds.
    #[test]
    fn the_taylor_leaf_test_is_sound() {
        let mut rng = SplitMix(0x9e37_79b9_7f4a_7c15);
        let kernels = [Kernel::Metaball, Kernel::SoftObject, Kernel::Murakami, Kernel::Cubic];
        let (mut discarded, mut kept) = (0, 0);
        for round in 0..60 {
            let mut blobs = Blobby::new(0.2 + 0.6 * rng.unit());
            for _ in 0..1 + (rng.unit() * 8.0) as usize {
                let c = Point3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5);
                let radius = 0.2 + 0.6 * rng.unit();
                let strength = if rng.unit() < 0.25 { -0.5 } else { 0.5 + rng.unit() };
                let kernel = kernels[(rng.unit() * 4.0) as usize];
                if rng.unit() < 0.3 {
                    let d = Point3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5) * 0.6;
                    blobs.add_segment(c, c + d, radius, strength, kernel);
                } else {
                    blobs.add_ball(c, radius, strength, kernel);
                }
            }
            let field = Field::from(blobs);
            let Field::Blobby(b) = &field else { unreachable!() };
            let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.0), 8 + (rng.unit() * 40.0) as usize);
            let reach: Vec<Reach> = b.primitives().iter().map(Reach::new).collect();
            let cells = grid.cells.map(|c| c as u32);
            let walk = Walk {
                bounder: Bounder::Blobby { threshold: b.threshold(), primitives: b.primitives(), reach: &reach },
                min: grid.bounds.min,
                h: grid.cell_size(),
                cells,
                margin: 1e-3 * grid.cell_size().min_element(),
                skip_by_bounds: true,
                taylor: Some(b),
            };
            let arena: Vec<u32> = (0..b.primitives().len() as u32).collect();
            let all = List { start: 0, end: arena.len() };
            for _ in 0..1500 {
                let size = [1u32, 2, 4][(rng.unit() * 3.0) as usize];
                let origin = cells.map(|c| (rng.unit() * c as f64) as u32);
                let crosses = walk.leaf_may_cross(origin, size, all, &arena);
                if crosses {
                    kept += 1;
                    continue;
                }
                discarded += 1;
                let b = walk.octant_box(origin, size);
                let sign = |p: Point3| to_f32(field.value(p)) <= 0.0;
                let first = sign(b.min);
                for _ in 0..100 {
                    let p = b.min + (b.max - b.min) * Point3::new(rng.unit(), rng.unit(), rng.unit());
                    assert_eq!(sign(p), first, "round {round}: a sign change in a discarded leaf at {p}");
                }
                for p in b.corners() {
                    assert_eq!(sign(p), first, "round {round}: a sign change at a corner {p}");
                }
            }
        }
        assert!(discarded > 10_000 && kept > 10_000, "{discarded} discarded, {kept} kept");
    }
}
