//! A uniform grid over the primitives' supports, so that a field evaluation visits only the
//! primitives whose support may contain the point (the "spatial index over supports" of DESIGN.md).
//!
//! Cells are cubes of half the median support radius; each cell lists, in compressed
//! sparse rows, every primitive whose support box meets it (segments are pruned further by the
//! distance from the cell to the segment). A point outside the grid has no primitive.
//!
//! Each cell's list holds a [`Packed`] copy of its primitives (skeleton, reciprocal radius,
//! strength, kernel), contiguous in memory, so that an evaluation streams through one array with
//! no indirection and no division.

use crate::{Kernel, Primitive, Skeleton};
use glam::DVec3;
use isotrace_geom::{Aabb, Point3, Vector3};

/// A primitive laid out for evaluation: a ball is a segment of zero length.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Packed {
    start: DVec3,
    axis: DVec3,
    /// 1 / |axis|², or 0 for a ball (so that t = 0 and the closest point is `start`).
    inverse_axis_length2: f64,
    radius2: f64,
    inverse_radius2: f64,
    strength: f64,
    kernel: Kernel,
}

impl Packed {
    fn new(p: &Primitive) -> Self {
        let (start, end) = match p.skeleton {
            Skeleton::Point(c) => (c, c),
            Skeleton::Segment(a, b) => (a, b),
        };
        let axis = end - start;
        let len2 = axis.length_squared();
        Self {
            start,
            axis,
            inverse_axis_length2: if len2 > 0.0 { 1.0 / len2 } else { 0.0 },
            radius2: p.radius * p.radius,
            inverse_radius2: 1.0 / (p.radius * p.radius),
            strength: p.strength,
            kernel: p.kernel,
        }
    }

    /// p minus its closest point on the skeleton.
    #[inline(always)]
    fn offset(&self, p: Point3) -> Vector3 {
        let d = p - self.start;
        // balls skip the projection (a well-predicted branch: scenes are mostly one kind)
        if self.inverse_axis_length2 == 0.0 {
            return d;
        }
        let t = (d.dot(self.axis) * self.inverse_axis_length2).clamp(0.0, 1.0);
        d - self.axis * t
    }

    /// The primitive's field at p.
    #[inline(always)]
    pub(crate) fn value(&self, p: Point3) -> f64 {
        let s = self.offset(p).length_squared();
        if s >= self.radius2 {
            return 0.0;
        }
        self.strength * self.kernel.value_normalized(s * self.inverse_radius2)
    }

    /// The primitive's gradient at p: [`Packed::value_and_gradient`]'s, without the value.
    #[inline(always)]
    pub(crate) fn gradient(&self, p: Point3) -> Vector3 {
        let d = self.offset(p);
        let s = d.length_squared();
        if s >= self.radius2 {
            return Vector3::ZERO;
        }
        let slope = self.strength * self.kernel.derivative_normalized(s * self.inverse_radius2) * self.inverse_radius2;
        d * (2.0 * slope)
    }

    /// The primitive's field and gradient at p.
    #[inline(always)]
    pub(crate) fn value_and_gradient(&self, p: Point3) -> (f64, Vector3) {
        let d = self.offset(p);
        let s = d.length_squared();
        if s >= self.radius2 {
            return (0.0, Vector3::ZERO);
        }
        let q = s * self.inverse_radius2;
        let value = self.strength * self.kernel.value_normalized(q);
        let slope = self.strength * self.kernel.derivative_normalized(q) * self.inverse_radius2;
        (value, d * (2.0 * slope))
    }
}

/// Most cells the grid may have, whatever the primitives: 4M cells is 16 MiB of row starts.
const MAX_CELLS: f64 = 4.0e6;

/// The support grid: cell `(i, j, k)` holds `items[starts[c]..starts[c + 1]]`.
#[derive(Clone, Debug, Default)]
pub(crate) struct SupportGrid {
    origin: Point3,
    inverse_cell: f64,
    cell: f64,
    dims: [usize; 3],
    starts: Vec<u32>,
    items: Vec<u32>,
    packed: Vec<Packed>,
    /// Every primitive packed once, by id (for sums over a caller's list of primitives).
    by_id: Vec<Packed>,
}

impl SupportGrid {
    /// Builds the grid over `primitives`.
    pub(crate) fn build(primitives: &[Primitive]) -> Self {
        if primitives.is_empty() {
            return Self::default();
        }
        let bounds = primitives.iter().fold(Aabb::EMPTY, |b, p| b.union(&p.support_bounds()));
        let mut radii: Vec<f64> = primitives.iter().map(|p| p.radius).collect();
        radii.sort_by(f64::total_cmp);
        // Cells half the median radius: a point then meets about 3× the primitives that reach it
        // (1× would need infinitely small cells; the median radius gave 6× and ran 1.6× slower).
        let mut cell = 0.5 * radii[radii.len() / 2];
        let size = bounds.size();
        let cells_for = |c: f64| (size / c).ceil().max(glam::DVec3::ONE).element_product();
        // Grow the cells until the grid and its lists fit the budget.
        while cells_for(cell) > MAX_CELLS.min(64.0 * primitives.len() as f64 + 4096.0) {
            cell *= 1.25;
        }
        let dims = [0, 1, 2].map(|a| ((size[a] / cell).ceil() as usize).max(1));
        let mut grid = SupportGrid {
            origin: bounds.min,
            inverse_cell: 1.0 / cell,
            cell,
            dims,
            starts: vec![0; dims[0] * dims[1] * dims[2] + 1],
            items: Vec::new(),
            packed: Vec::new(),
            by_id: primitives.iter().map(Packed::new).collect(),
        };
        // Two passes: count, prefix-sum, fill.
        for pass in 0..2 {
            let mut cursor: Vec<u32> = if pass == 1 { grid.starts.clone() } else { Vec::new() };
            for (id, p) in primitives.iter().enumerate() {
                let support = p.support_bounds();
                let (lo, hi) = grid.cell_range(&support);
                for k in lo[2]..=hi[2] {
                    for j in lo[1]..=hi[1] {
                        for i in lo[0]..=hi[0] {
                            let c = grid.cell_bounds(i, j, k);
                            if p.skeleton.distance_squared_range(&c).0 >= p.radius * p.radius {
                                continue;
                            }
                            let flat = grid.flat(i, j, k);
                            if pass == 0 {
                                grid.starts[flat + 1] += 1;
                            } else {
                                grid.items[cursor[flat] as usize] = id as u32;
                                cursor[flat] += 1;
                            }
                        }
                    }
                }
            }
            if pass == 0 {
                for c in 1..grid.starts.len() {
                    grid.starts[c] += grid.starts[c - 1];
                }
                grid.items = vec![0; *grid.starts.last().unwrap() as usize];
            }
        }
        grid.packed = grid.items.iter().map(|&id| Packed::new(&primitives[id as usize])).collect();
        grid
    }

    fn flat(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.dims[1] + j) * self.dims[0] + i
    }

    fn cell_bounds(&self, i: usize, j: usize, k: usize) -> Aabb {
        let lo = self.origin + glam::DVec3::new(i as f64, j as f64, k as f64) * self.cell;
        Aabb::new(lo, lo + glam::DVec3::splat(self.cell))
    }

    /// The inclusive range of cells that meet the box (clamped to the grid).
    fn cell_range(&self, b: &Aabb) -> ([usize; 3], [usize; 3]) {
        let lo = (b.min - self.origin) * self.inverse_cell;
        let hi = (b.max - self.origin) * self.inverse_cell;
        // `as usize` truncates toward zero and saturates (negative and NaN give 0), which is the
        // floor wherever the clamp leaves the value, without a call to libm's floor
        let clamp = |v: f64, a: usize| (v as usize).min(self.dims[a] - 1);
        ([clamp(lo.x, 0), clamp(lo.y, 1), clamp(lo.z, 2)], [clamp(hi.x, 0), clamp(hi.y, 1), clamp(hi.z, 2)])
    }

    /// Primitive `id`, packed for evaluation.
    #[inline(always)]
    pub(crate) fn packed(&self, id: u32) -> &Packed {
        &self.by_id[id as usize]
    }

    /// The primitives whose support may contain `p`.
    #[inline]
    pub(crate) fn candidates(&self, p: Point3) -> &[Packed] {
        if self.items.is_empty() {
            return &[];
        }
        let g = (p - self.origin) * self.inverse_cell;
        if !(g.x >= 0.0 && g.y >= 0.0 && g.z >= 0.0) {
            return &[];
        }
        let (i, j, k) = (g.x as usize, g.y as usize, g.z as usize);
        if i >= self.dims[0] || j >= self.dims[1] || k >= self.dims[2] {
            return &[];
        }
        let c = self.flat(i, j, k);
        &self.packed[self.starts[c] as usize..self.starts[c + 1] as usize]
    }

    /// Calls `f` with every primitive whose support may meet the box `b`, each once, in
    /// increasing order. A box within one cell (the common case for the small boxes of
    /// polygonizers) reads that cell's list as it is; a larger box collects, sorts and dedups the
    /// lists in a per-thread buffer, so that neither allocates once warm.
    #[inline]
    pub(crate) fn for_each_candidate_in(&self, b: &Aabb, mut f: impl FnMut(u32)) {
        thread_local! {
            static SCRATCH: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        if self.items.is_empty() || b.is_empty() {
            return;
        }
        let (lo, hi) = self.cell_range(b);
        if lo == hi {
            if !self.bounds().overlaps(b) {
                return;
            }
            let c = self.flat(lo[0], lo[1], lo[2]);
            for &id in &self.items[self.starts[c] as usize..self.starts[c + 1] as usize] {
                f(id);
            }
            return;
        }
        SCRATCH.with(|scratch| match scratch.try_borrow_mut() {
            Ok(mut ids) => {
                self.candidates_in(b, &mut ids);
                ids.iter().for_each(|&id| f(id));
            }
            // re-entered from `f` itself: fall back to a buffer of its own
            Err(_) => {
                let mut ids = Vec::new();
                self.candidates_in(b, &mut ids);
                ids.iter().for_each(|&id| f(id));
            }
        });
    }

    /// The box the grid covers.
    fn bounds(&self) -> Aabb {
        let size = glam::DVec3::new(self.dims[0] as f64, self.dims[1] as f64, self.dims[2] as f64) * self.cell;
        Aabb::new(self.origin, self.origin + size)
    }

    /// Every primitive whose support may meet the box `b`, each once, in increasing order.
    pub(crate) fn candidates_in(&self, b: &Aabb, out: &mut Vec<u32>) {
        out.clear();
        if self.items.is_empty() || b.is_empty() {
            return;
        }
        let grid = Aabb::new(self.origin, self.origin + glam::DVec3::new(self.dims[0] as f64, self.dims[1] as f64, self.dims[2] as f64) * self.cell);
        if !grid.overlaps(b) {
            return;
        }
        let (lo, hi) = self.cell_range(b);
        for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                let row = self.flat(lo[0], j, k);
                let end = self.flat(hi[0], j, k) + 1;
                out.extend_from_slice(&self.items[self.starts[row] as usize..self.starts[end] as usize]);
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}
