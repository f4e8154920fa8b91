//! Uniform grid over primitives known only by their bounds and centroids.
//!
//! - [`build`](UniformGrid::build): the scene box is cut into `rx · ry · rz` equal cells, about
//!   `λ · N` of them (Cleary and Wyvill 1988, "Analysis of an algorithm for fast ray tracing using
//!   uniform space subdivision"; Wald, Ize, Kensler, Knoll and Parker 2006, "Ray tracing animated scenes
//!   using coherent grid traversal", who use `λ` of a few cells per primitive). Each primitive is listed
//!   in every cell its box overlaps, in a compressed sparse row layout: `offsets` (one `u32` per cell
//!   plus one) into one `references` array, filled in two passes (count, then fill). The cell range of
//!   every primitive is computed on all cores (rayon); the two passes are sequential, in primitive
//!   order, so each cell's list is ascending and the build deterministic.
//! - traversal: the ray is clipped to the grid box by the shared robust slab test, then walks the
//!   cells it crosses by the 3D-DDA of Amanatides and Woo 1987 ("A fast voxel traversal algorithm for
//!   ray tracing"), in `f64`. Empty cells cost two loads (`offsets[c] == offsets[c + 1]`); there is
//!   no macro-cell level. A primitive already tested by this ray is skipped by a 32-entry mailbox on
//!   the stack (direct mapped on the primitive id: thread safe, no per-primitive stamps).
//! - closest hit: a hit found in a cell may lie beyond the cell's exit (the primitive reaches into
//!   later cells); the walk stops only once the best `t` is at most the cell's exit.
//!
//! Robustness. Cell boundaries are closed on both sides: a primitive is listed in every cell that its
//! box, enlarged by a tiny slack (`1e-9` of a cell plus a few thousand ulps of the grid's coordinates),
//! overlaps. The walk's rounding (locating the entry point, the crossing parameters of the DDA) moves
//! the ray by far less than that slack, so a cell visited "a little early or late", or the diagonal
//! neighbour visited instead of the true cell when the ray passes an edge or corner, still lists every
//! primitive the true path meets there. Cell indices are clamped into the grid; a ray parallel to an
//! axis (direction `±0` there) never steps on it; a ray on a cell boundary plane sees the primitives of
//! the cells on both sides. The guarantee assumes the ray origin is within about 10⁶ grid diameters
//! of the grid (beyond that, `f32` rays carry more error than any structure can absorb).
//!
//! Memory is bounded: at most [`GridOptions::max_cells`] cells and [`GridOptions::max_references`]
//! references. A resolution above the cell cap is scaled down to it; when the references would pass
//! their cap the resolution is halved until they fit (at one cell every primitive is referenced once).
//!
//! Moving primitives: cells are fixed in space, so [`crate::Accelerator::refit`] rebuilds.
//!
//! ```
//! use isotrace_accel::{Accelerator, Ray, grid::{GridOptions, UniformGrid}};
//! use isotrace_geom::{Aabb, Point3};
//! use glam::Vec3;
//! let bounds: Vec<Aabb> = (0..100).map(|i| Aabb::around(Point3::new(i as f64, 0.0, 0.0), 0.25)).collect();
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let grid = UniformGrid::build(&bounds, &centroids, GridOptions::default()).unwrap();
//! grid.validate(&bounds).unwrap();
//! // the primitives are the boxes themselves (entry distance along x)
//! let ray = Ray::new(Vec3::new(-10.0, 0.0, 0.0), Vec3::X);
//! let hit = grid.closest_hit(&ray, |p, ray| {
//!     let t = (bounds[p as usize].min.x - f64::from(ray.origin.x)) as f32;
//!     (t >= ray.tmin && t <= ray.tmax).then_some(t)
//! });
//! assert_eq!(hit.map(|h| (h.primitive, h.t)), Some((0, 9.75)));
//! ```

mod build;
mod queries;
mod traverse;
mod validate;

use glam::DVec3;
use isotrace_geom::{Aabb, Point3};

/// How a [`UniformGrid`] is sized.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct GridOptions {
    /// Cells per primitive, `λ` (cells ≈ `λ · N`); finite and positive. Wald et al. and Ize et al.
    /// report the best ray times for `λ` of about 3 to 8 on triangle scenes.
    pub density: f64,
    /// The most cells the grid may have (a larger resolution is scaled down to fit); at least 1.
    pub max_cells: usize,
    /// The most primitive references (the resolution is halved until they fit); at least 1.
    pub max_references: usize,
    /// Cubic cells of about this side instead of a count from `density` (the caps still apply);
    /// finite and positive. For indexes whose queries have a natural scale, such as the supports
    /// of a blobby field (cells of half the median support radius).
    pub cell_size: Option<f64>,
}

impl Default for GridOptions {
    /// `λ = 4`, at most 2²⁴ cells (64 MiB of offsets) and 2²⁸ references (1 GiB).
    fn default() -> Self {
        Self { density: 4.0, max_cells: 1 << 24, max_references: 1 << 28, cell_size: None }
    }
}

impl GridOptions {
    /// A coarse grid, `λ = 0.5`: few cells, many primitives a cell (cheap to build, slower rays).
    pub fn coarse() -> Self {
        Self { density: 0.5, ..Self::default() }
    }

    /// These options with cell density `density`.
    pub fn with_density(self, density: f64) -> Self {
        Self { density, ..self }
    }

    /// These options with at most `max_cells` cells.
    pub fn with_max_cells(self, max_cells: usize) -> Self {
        Self { max_cells, ..self }
    }

    /// These options with cubic cells of about `side` (see [`GridOptions::cell_size`]).
    pub fn with_cell_size(self, side: f64) -> Self {
        Self { cell_size: Some(side), ..self }
    }

    /// These options with at most `max_references` references.
    pub fn with_max_references(self, max_references: usize) -> Self {
        Self { max_references, ..self }
    }
}

/// A built uniform grid (see the module page).
#[derive(Clone, Debug, PartialEq)]
pub struct UniformGrid {
    /// The options it was built with (refit rebuilds with them).
    options: GridOptions,
    /// The lower corner of the grid (the scene box's), in `f64`.
    origin: DVec3,
    /// The size of a cell on each axis (positive; 1 on an axis where the scene is flat).
    cell_size: DVec3,
    /// Cells on each axis.
    resolution: [u32; 3],
    /// What each primitive box is enlarged by before it is put into cells, per axis.
    slack: DVec3,
    /// The scene box (union of the primitive boxes), `f64`.
    scene_box: Aabb,
    /// The scene box rounded outward to `f32`, for the slab clip.
    box_min: [f32; 3],
    /// See `box_min`.
    box_max: [f32; 3],
    /// `offsets[c]..offsets[c + 1]` is cell `c`'s range in `references`; `cells + 1` entries
    /// (a lone 0 when there are no primitives). Cell `c = x + rx · (y + ry · z)`.
    offsets: Vec<u32>,
    /// Primitive indices, cell after cell, ascending within a cell.
    references: Vec<u32>,
    /// The number of primitives built over.
    primitive_count: usize,
    /// `1 / cell_size`, for locating points.
    inverse_cell: DVec3,
    /// Built by [`UniformGrid::build_refined`]: cells list only the primitives the predicate kept.
    refined: bool,
}

impl UniformGrid {
    /// Cells on each axis.
    pub fn resolution(&self) -> [u32; 3] {
        self.resolution
    }

    /// The number of cells (0 for a grid over no primitives).
    pub fn cell_count(&self) -> usize {
        self.offsets.len() - 1
    }

    /// The primitives listed in cell `(x, y, z)` (ascending); empty outside the grid.
    pub fn cell_primitives(&self, x: u32, y: u32, z: u32) -> &[u32] {
        let [rx, ry, rz] = self.resolution;
        if x >= rx || y >= ry || z >= rz || self.primitive_count == 0 {
            return &[];
        }
        let c = self.linear([x, y, z]);
        &self.references[self.offsets[c] as usize..self.offsets[c + 1] as usize]
    }

    /// Every reference, cell after cell (cell `c = x + rx · (y + ry · z)` holds
    /// `references()[cell_span(..)]`): for callers that keep data of their own per reference (a copy
    /// of each listed primitive, laid out for streaming).
    pub fn references(&self) -> &[u32] {
        &self.references
    }

    /// Where cell `(x, y, z)`'s list is in [`UniformGrid::references`]; the spans of the cells of
    /// one x-row are consecutive. Empty outside the grid.
    #[inline]
    pub fn cell_span(&self, cell: [u32; 3]) -> std::ops::Range<usize> {
        let [rx, ry, rz] = self.resolution;
        if cell[0] >= rx || cell[1] >= ry || cell[2] >= rz || self.primitive_count == 0 {
            return 0..0;
        }
        let c = self.linear(cell);
        self.offsets[c] as usize..self.offsets[c + 1] as usize
    }

    /// The span in [`UniformGrid::references`] of the cell holding the point `p`: the primitives
    /// whose boxes may contain it (every one whose box does; a refined grid, only those its predicate
    /// kept for that cell). Empty for a point outside the grid box or a NaN point. A point on a cell
    /// boundary may be given either cell; both list every primitive whose box reaches the boundary.
    #[inline]
    pub fn span_at(&self, p: Point3) -> std::ops::Range<usize> {
        let b = &self.scene_box;
        // written so that NaN fails
        if !(p.x >= b.min.x && p.y >= b.min.y && p.z >= b.min.z && p.x <= b.max.x && p.y <= b.max.y && p.z <= b.max.z) {
            return 0..0;
        }
        let g = (p - self.origin) * self.inverse_cell;
        let [rx, ry, rz] = self.resolution;
        // `as` truncates toward zero, the floor of these non-negative values
        let cell = [(g.x as u32).min(rx - 1), (g.y as u32).min(ry - 1), (g.z as u32).min(rz - 1)];
        let c = self.linear(cell);
        self.offsets[c] as usize..self.offsets[c + 1] as usize
    }

    /// The inclusive range of cells a query box overlaps, or `None` when it misses the grid (or is
    /// empty): with [`UniformGrid::cell_span`], every primitive listed where the box reaches.
    pub fn cells_overlapping(&self, query: &Aabb) -> Option<([u32; 3], [u32; 3])> {
        self.query_range(query)
    }

    /// Every primitive listed in the cells `lo..=hi` (inclusive, as [`UniformGrid::cells_overlapping`]
    /// gives them), each once, ascending, into `out` (cleared first): a row of cells is one slice.
    pub fn listed_in(&self, lo: [u32; 3], hi: [u32; 3], out: &mut Vec<u32>) {
        out.clear();
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let row = self.cell_span([lo[0], y, z]).start..self.cell_span([hi[0], y, z]).end;
                out.extend_from_slice(&self.references[row]);
            }
        }
        out.sort_unstable();
        out.dedup();
    }

    /// True for a grid made by [`UniformGrid::build_refined`].
    pub fn is_refined(&self) -> bool {
        self.refined
    }

    /// The lower corner of the grid (the scene box's): cell `(x, y, z)` starts at
    /// `origin + (x, y, z) · cell_size`.
    pub fn origin(&self) -> DVec3 {
        self.origin
    }

    /// The size of a cell on each axis.
    pub fn cell_size(&self) -> DVec3 {
        self.cell_size
    }

    /// The box the grid covers (the union of the primitive boxes): points outside it are in no cell.
    pub fn scene_box(&self) -> Aabb {
        self.scene_box
    }

    /// The compressed row starts: cell `c = x + rx · (y + ry · z)` lists
    /// `references()[offsets()[c] .. offsets()[c + 1]]` (for callers that copy the grid elsewhere,
    /// a GPU buffer).
    pub fn offsets(&self) -> &[u32] {
        &self.offsets
    }

    /// The box of cell `(x, y, z)` in `f64` (without slack).
    pub fn cell_box(&self, cell: [u32; 3]) -> Aabb {
        let min = self.origin + DVec3::new(cell[0] as f64, cell[1] as f64, cell[2] as f64) * self.cell_size;
        Aabb::new(min, min + self.cell_size)
    }

    /// The linear index of a cell.
    #[inline]
    fn linear(&self, cell: [u32; 3]) -> usize {
        let [rx, ry, _] = self.resolution;
        cell[0] as usize + rx as usize * (cell[1] as usize + ry as usize * cell[2] as usize)
    }

    /// The cell coordinate holding `x` on `axis`, clamped into the grid. Monotone in `x`.
    #[inline]
    fn locate(&self, x: f64, axis: usize) -> u32 {
        let cell = ((x - self.origin[axis]) / self.cell_size[axis]).floor();
        // NaN cannot occur (finite inputs); `as` saturates negative values to 0
        (cell.max(0.0) as u32).min(self.resolution[axis] - 1)
    }

    /// The inclusive cell range `[lo, hi]` a primitive box is listed in (the box enlarged by the slack).
    fn cell_range(&self, b: &Aabb) -> ([u32; 3], [u32; 3]) {
        let mut lo = [0; 3];
        let mut hi = [0; 3];
        for axis in 0..3 {
            lo[axis] = self.locate(b.min[axis] - self.slack[axis], axis);
            hi[axis] = self.locate(b.max[axis] + self.slack[axis], axis);
        }
        (lo, hi)
    }

    /// The inclusive cell range a query box overlaps (no slack), or `None` when it misses the grid.
    fn query_range(&self, q: &Aabb) -> Option<([u32; 3], [u32; 3])> {
        if q.is_empty() || !q.overlaps(&self.scene_box.expanded(self.slack.max_element())) {
            return None;
        }
        let mut lo = [0; 3];
        let mut hi = [0; 3];
        for axis in 0..3 {
            lo[axis] = self.locate(q.min[axis], axis);
            hi[axis] = self.locate(q.max[axis], axis);
        }
        Some((lo, hi))
    }
}
