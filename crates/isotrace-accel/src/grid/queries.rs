//! The grid behind the [`Accelerator`] interface: ray queries by the DDA walk, box queries over the
//! cells the query box covers (each primitive reported once: from the lowest cell of the overlap of its
//! cell range with the query's), nearest by growing shells of cells around the query point.

use super::UniformGrid;
use crate::Ray;
use crate::error::{BuildError, ValidationError};
use crate::structure::{Accelerator, Hit, Nearest, StructureStats, TraversalStats};
use isotrace_geom::{Aabb, Point3};

impl UniformGrid {
    /// Calls `visit(cell, linear index)` for every cell of the inclusive range `lo..=hi`.
    fn for_each_cell(&self, lo: [u32; 3], hi: [u32; 3], mut visit: impl FnMut([u32; 3], usize)) {
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let row = self.linear([0, y, z]);
                for x in lo[0]..=hi[0] {
                    visit([x, y, z], row + x as usize);
                }
            }
        }
    }

    /// The primitives of the cell with linear index `c`.
    #[inline]
    fn cell_slice(&self, c: usize) -> &[u32] {
        &self.references[self.offsets[c] as usize..self.offsets[c + 1] as usize]
    }

    /// A lower bound on the distance from `p` to every cell whose Chebyshev cell distance from
    /// `center` is at least `k` (`None` when no such cell exists).
    fn shell_lower_bound(&self, p: Point3, center: [u32; 3], k: u32) -> Option<f64> {
        let mut bound: Option<f64> = None;
        for a in 0..3 {
            let c = i64::from(center[a]);
            let k = i64::from(k);
            // cells at index <= c - k on this axis lie below the plane origin + (c - k + 1) * size
            if c - k >= 0 {
                let plane = self.origin[a] + (c - k + 1) as f64 * self.cell_size[a];
                let d = (p[a] - plane).max(0.0);
                bound = Some(bound.map_or(d, |b: f64| b.min(d)));
            }
            if c + k < i64::from(self.resolution[a]) {
                let plane = self.origin[a] + (c + k) as f64 * self.cell_size[a];
                let d = (plane - p[a]).max(0.0);
                bound = Some(bound.map_or(d, |b: f64| b.min(d)));
            }
        }
        // the planes are computed in f64 like the cell boxes; lowered by the slack for their rounding
        bound.map(|b| (b - self.slack.max_element()).max(0.0))
    }

    pub(super) fn nearest_impl(
        &self,
        point: Point3,
        max_distance: f64,
        mut distance: impl FnMut(u32) -> f64,
    ) -> Option<Nearest> {
        if self.primitive_count == 0 || !point.is_finite() || max_distance.is_nan() {
            return None;
        }
        let center = [0, 1, 2].map(|a| self.locate(point[a], a));
        let mut best: Option<Nearest> = None;
        let mut bound = max_distance;
        let mut mailbox = [u32::MAX; 64];
        // everything is in the grid box: nothing can be nearer than it
        let box_distance = self.scene_box.distance_squared_to(point).sqrt() * (1.0 - 1e-12);
        if box_distance >= bound {
            return None;
        }
        let reach = self.resolution.iter().max().copied().unwrap_or(1);
        for k in 0..reach {
            if k > 0 {
                match self.shell_lower_bound(point, center, k) {
                    Some(lower) if lower < bound => {}
                    _ => break,
                }
            }
            let lo = center.map(|c| c.saturating_sub(k));
            let hi = [0, 1, 2].map(|a| (center[a] + k).min(self.resolution[a] - 1));
            self.for_each_cell(lo, hi, |cell, c| {
                let on_shell = (0..3).any(|a| cell[a].abs_diff(center[a]) == k);
                if !on_shell || self.offsets[c] == self.offsets[c + 1] {
                    return;
                }
                let cell_distance =
                    self.cell_box(cell).expanded(self.slack.max_element()).distance_squared_to(point).sqrt();
                if cell_distance * (1.0 - 1e-12) >= bound {
                    return;
                }
                for &primitive in self.cell_slice(c) {
                    let slot = &mut mailbox[primitive as usize % 64];
                    if *slot == primitive {
                        continue;
                    }
                    *slot = primitive;
                    let d = distance(primitive);
                    if d < bound {
                        bound = d;
                        best = Some(Nearest { primitive, distance: d });
                    }
                }
            });
        }
        best
    }
}

impl Accelerator for UniformGrid {
    fn name(&self) -> &'static str {
        "grid"
    }

    fn primitive_count(&self) -> usize {
        self.primitive_count
    }

    fn traverse_with_stats<F: FnMut(u32, &Ray) -> Option<f32>>(
        &self,
        ray: &Ray,
        any: bool,
        stats: &mut TraversalStats,
        intersect: F,
    ) -> Option<Hit> {
        self.traverse(ray, any, stats, intersect)
    }

    fn for_each_overlapping<F: FnMut(u32)>(&self, bounds: &[Aabb], query: &Aabb, mut f: F) {
        if self.primitive_count == 0 {
            return;
        }
        let Some((qlo, qhi)) = self.query_range(query) else { return };
        self.for_each_cell(qlo, qhi, |cell, c| {
            for &primitive in self.cell_slice(c) {
                let b = &bounds[primitive as usize];
                if !b.overlaps(query) {
                    continue;
                }
                // report from the lowest cell the primitive and the query share
                let (plo, _) = self.cell_range(b);
                if (0..3).all(|a| cell[a] == plo[a].max(qlo[a])) {
                    f(primitive);
                }
            }
        });
    }

    fn nearest<F: FnMut(u32) -> f64>(&self, point: Point3, max_distance: f64, distance: F) -> Option<Nearest> {
        self.nearest_impl(point, max_distance, distance)
    }

    /// Rebuilds the grid with the options it was built with (cells are fixed in space).
    fn refit(&mut self, bounds: &[Aabb], centroids: &[Point3]) -> Result<(), BuildError> {
        *self = UniformGrid::build(bounds, centroids, self.options)?;
        Ok(())
    }

    fn validate(&self, bounds: &[Aabb]) -> Result<(), ValidationError> {
        self.check(bounds).map_err(|problem| problem.of(self.name()))
    }

    fn stats(&self) -> StructureStats {
        let cells = self.cell_count();
        StructureStats {
            nodes: cells,
            leaves: (0..cells).filter(|&c| self.offsets[c] != self.offsets[c + 1]).count(),
            depth: usize::from(self.primitive_count > 0),
            references: self.references.len(),
            bytes: self.offsets.capacity() * size_of::<u32>() + self.references.capacity() * size_of::<u32>(),
        }
    }
}
