//! A uniform grid over the primitives' supports, so that a field evaluation visits only the
//! primitives whose support may contain the point (the "spatial index over supports" of DESIGN.md).
//!
//! Cells are cubes about the size of a typical support radius; each cell lists, in compressed
//! sparse rows, every primitive whose support box meets it (segments are pruned further by the
//! distance from the cell to the segment). A point outside the grid has no primitive.

use crate::Primitive;
use isotrace_geom::{Aabb, Point3};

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
        // A cell the size of the median radius: a ball then covers at most 3³ cells.
        let mut cell = radii[radii.len() / 2];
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
        let lo = ((b.min - self.origin) * self.inverse_cell).floor();
        let hi = ((b.max - self.origin) * self.inverse_cell).floor();
        let clamp = |v: f64, a: usize| (v.max(0.0) as usize).min(self.dims[a] - 1);
        ([clamp(lo.x, 0), clamp(lo.y, 1), clamp(lo.z, 2)], [clamp(hi.x, 0), clamp(hi.y, 1), clamp(hi.z, 2)])
    }

    /// The primitives whose support may contain `p`.
    #[inline]
    pub(crate) fn candidates(&self, p: Point3) -> &[u32] {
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
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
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
