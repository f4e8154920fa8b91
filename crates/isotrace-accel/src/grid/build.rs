//! Building the grid: resolution from the scene box and `λ`, then the two-pass compressed sparse
//! row fill (count the references of every cell, prefix sums, fill).

use super::{GridOptions, UniformGrid};
use crate::bvh::round_outward;
use crate::error::{BuildError, check_inputs};
use glam::DVec3;
use isotrace_geom::{Aabb, Point3};
use rayon::prelude::*;

/// A refinement predicate of [`UniformGrid::build_refined`]: keep `primitive` in `cell`?
type Keep<'a> = &'a (dyn Fn(u32, &Aabb) -> bool + Sync);

/// An axis thinner than this fraction of the widest one is flat: one cell across.
const FLAT: f64 = 1e-9;

/// The largest resolution on one axis (so cell coordinates and their products stay small).
const MAX_AXIS: f64 = (1u32 << 20) as f64;

/// The cell slack relative to the grid's coordinates, `2⁻³²`: far above the `f64` rounding of the walk
/// (a few `2⁻⁵³`) for origins up to about 10⁶ grid diameters away, far below anything an `f32` ray resolves.
const SLACK_RELATIVE: f64 = 1.0 / 4_294_967_296.0;

impl GridOptions {
    fn check(&self) -> Result<(), BuildError> {
        if !(self.density.is_finite() && self.density > 0.0) {
            return Err(BuildError::InvalidOptions("grid density must be finite and positive"));
        }
        if self.max_cells == 0 || self.max_cells > u32::MAX as usize - 1 {
            return Err(BuildError::InvalidOptions("max_cells must be between 1 and 2^32 - 2"));
        }
        if self.max_references == 0 {
            return Err(BuildError::InvalidOptions("max_references must be at least 1"));
        }
        if self.cell_size.is_some_and(|side| !(side.is_finite() && side > 0.0)) {
            return Err(BuildError::InvalidOptions("grid cell size must be finite and positive"));
        }
        Ok(())
    }
}

/// About `density · n` cells of roughly cubic shape over a box of size `extent` (or cubes of side
/// `cell_size` when given), at most `max_cells`.
fn resolution_for(extent: DVec3, n: usize, density: f64, max_cells: usize, cell_size: Option<f64>) -> [u32; 3] {
    let widest = extent.max_element();
    if widest <= 0.0 {
        return [1, 1, 1];
    }
    let solid: Vec<usize> = (0..3).filter(|&a| extent[a] > widest * FLAT).collect();
    let k = solid.len() as f64;
    let measure: f64 = solid.iter().map(|&a| extent[a]).product();
    let target = (density * n as f64).clamp(1.0, max_cells as f64);
    let side = cell_size.unwrap_or_else(|| (measure / target).powf(1.0 / k));
    let mut r = [1.0f64; 3];
    for &a in &solid {
        r[a] = (extent[a] / side).ceil().clamp(1.0, MAX_AXIS);
    }
    // the ceilings may overshoot the cap: scale down, then trim the largest axis until it fits
    let total: f64 = r.iter().product();
    if total > max_cells as f64 {
        let scale = (max_cells as f64 / total).powf(1.0 / k);
        for &a in &solid {
            r[a] = (r[a] * scale).floor().max(1.0);
        }
    }
    while r.iter().product::<f64>() > max_cells as f64 {
        let a = (0..3).max_by(|&i, &j| r[i].total_cmp(&r[j])).unwrap_or(0);
        r[a] = (r[a] - 1.0).max(1.0);
    }
    [r[0] as u32, r[1] as u32, r[2] as u32]
}

impl UniformGrid {
    /// Builds a grid over primitives given by their `bounds` (centroids are checked, then unused).
    ///
    /// # Errors
    /// [`BuildError`] for mismatched lengths, non-finite or inverted boxes, non-finite centroids, more
    /// than `2³² − 2` primitives, unusable options, or more primitives than `max_references`.
    pub fn build(bounds: &[Aabb], centroids: &[Point3], options: GridOptions) -> Result<Self, BuildError> {
        Self::build_with(bounds, centroids, options, None)
    }

    /// [`UniformGrid::build`], with each primitive listed only in those cells its box overlaps
    /// where `keep(primitive, cell)` is true (`cell` the cell's box enlarged by the slack): the
    /// exact test a primitive's shape allows (a capsule against the cell, a triangle against the
    /// box), so that its cells list fewer primitives. `keep` must be true wherever the primitive
    /// itself meets the cell, or queries miss it. [`crate::Accelerator::validate`] then checks only
    /// that no primitive is listed outside its box; [`crate::Accelerator::refit`] rebuilds without
    /// the predicate.
    ///
    /// # Errors
    /// As [`UniformGrid::build`].
    pub fn build_refined(
        bounds: &[Aabb],
        centroids: &[Point3],
        options: GridOptions,
        keep: impl Fn(u32, &Aabb) -> bool + Sync,
    ) -> Result<Self, BuildError> {
        Self::build_with(bounds, centroids, options, Some(&keep))
    }

    fn build_with(
        bounds: &[Aabb],
        centroids: &[Point3],
        options: GridOptions,
        keep: Option<Keep<'_>>,
    ) -> Result<Self, BuildError> {
        options.check()?;
        check_inputs(bounds, centroids, u32::MAX as usize - 1)?;
        let n = bounds.len();
        if n > options.max_references {
            return Err(BuildError::TooManyPrimitives { count: n, limit: options.max_references });
        }
        let scene_box = bounds.iter().fold(Aabb::EMPTY, |a, b| a.union(b));
        let mut grid = Self {
            options,
            origin: DVec3::ZERO,
            cell_size: DVec3::ONE,
            resolution: [1, 1, 1],
            slack: DVec3::ZERO,
            scene_box,
            box_min: [0.0; 3],
            box_max: [0.0; 3],
            offsets: vec![0],
            references: Vec::new(),
            primitive_count: n,
            inverse_cell: DVec3::ONE,
            refined: keep.is_some(),
        };
        if n == 0 {
            grid.scene_box = Aabb::EMPTY;
            return Ok(grid);
        }
        (grid.box_min, grid.box_max) = round_outward(&scene_box);
        grid.origin = scene_box.min;
        let extent = scene_box.size();
        let magnitude = scene_box.min.abs().max(scene_box.max.abs()).max_element() + extent.max_element();
        let mut resolution = resolution_for(extent, n, options.density, options.max_cells, options.cell_size);
        let reference_cap = options.max_references.min(u32::MAX as usize) as u64;
        let ranges = loop {
            grid.set_resolution(resolution, extent, magnitude);
            let ranges: Vec<([u32; 3], [u32; 3])> =
                bounds.par_iter().with_min_len(1024).map(|b| grid.cell_range(b)).collect();
            let total: u64 =
                ranges.par_iter().map(|&(lo, hi)| (0..3).map(|a| u64::from(hi[a] - lo[a] + 1)).product::<u64>()).sum();
            if total <= reference_cap || resolution == [1, 1, 1] {
                break ranges;
            }
            resolution = resolution.map(|r| r.div_ceil(2));
        };
        match keep {
            None => grid.fill(&ranges),
            Some(keep) => grid.fill_refined(&ranges, keep),
        }
        Ok(grid)
    }

    /// Sets the resolution, cell sizes and slack for a scene box of size `extent`.
    fn set_resolution(&mut self, resolution: [u32; 3], extent: DVec3, magnitude: f64) {
        self.resolution = resolution;
        for a in 0..3 {
            self.cell_size[a] = if extent[a] > 0.0 { extent[a] / f64::from(resolution[a]) } else { 1.0 };
            self.slack[a] = 1e-9 * self.cell_size[a] + SLACK_RELATIVE * magnitude;
        }
        self.inverse_cell = self.cell_size.recip();
    }

    /// [`UniformGrid::fill`] listing a primitive only in the cells of its range where `keep` holds:
    /// the cells each primitive keeps found on all cores, then counted and written in primitive
    /// order (ascending lists, deterministic).
    fn fill_refined(&mut self, ranges: &[([u32; 3], [u32; 3])], keep: Keep<'_>) {
        let cells: usize = self.resolution.iter().map(|&r| r as usize).product();
        let kept: Vec<Vec<u32>> = ranges
            .par_iter()
            .enumerate()
            .with_min_len(16)
            .map(|(primitive, &(lo, hi))| {
                let mut list = Vec::new();
                for z in lo[2]..=hi[2] {
                    for y in lo[1]..=hi[1] {
                        for x in lo[0]..=hi[0] {
                            let cell = self.cell_box([x, y, z]);
                            let cell = Aabb::new(cell.min - self.slack, cell.max + self.slack);
                            if keep(primitive as u32, &cell) {
                                list.push(self.linear([x, y, z]) as u32);
                            }
                        }
                    }
                }
                list
            })
            .collect();
        let mut offsets = vec![0u32; cells + 1];
        for &c in kept.iter().flatten() {
            offsets[c as usize + 1] += 1;
        }
        for c in 0..cells {
            offsets[c + 1] += offsets[c];
        }
        let mut cursor = offsets[..cells].to_vec();
        let mut references = vec![0u32; offsets[cells] as usize];
        for (primitive, list) in kept.iter().enumerate() {
            for &c in list {
                let slot = &mut cursor[c as usize];
                references[*slot as usize] = primitive as u32;
                *slot += 1;
            }
        }
        self.offsets = offsets;
        self.references = references;
    }

    /// Pass one counts each cell's references, pass two writes them (in primitive order, so each
    /// cell's list is ascending).
    fn fill(&mut self, ranges: &[([u32; 3], [u32; 3])]) {
        let cells: usize = self.resolution.iter().map(|&r| r as usize).product();
        let [rx, ry, _] = self.resolution.map(|r| r as usize);
        let mut offsets = vec![0u32; cells + 1];
        for &(lo, hi) in ranges {
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    let row = rx * (y as usize + ry * z as usize);
                    for x in lo[0]..=hi[0] {
                        offsets[row + x as usize + 1] += 1;
                    }
                }
            }
        }
        for c in 0..cells {
            offsets[c + 1] += offsets[c];
        }
        let mut cursor = offsets[..cells].to_vec();
        let mut references = vec![0u32; offsets[cells] as usize];
        for (primitive, &(lo, hi)) in ranges.iter().enumerate() {
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    let row = rx * (y as usize + ry * z as usize);
                    for x in lo[0]..=hi[0] {
                        let slot = &mut cursor[row + x as usize];
                        references[*slot as usize] = primitive as u32;
                        *slot += 1;
                    }
                }
            }
        }
        self.offsets = offsets;
        self.references = references;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolution_follows_density_and_caps() {
        let r = resolution_for(DVec3::new(10.0, 10.0, 10.0), 1000, 1.0, 1 << 24, None);
        assert_eq!(r, [10, 10, 10]);
        // flat scenes get one cell across their flat axis
        let r = resolution_for(DVec3::new(10.0, 0.0, 10.0), 100, 1.0, 1 << 24, None);
        assert_eq!(r, [10, 1, 10]);
        // a point scene is one cell
        assert_eq!(resolution_for(DVec3::ZERO, 100, 4.0, 1 << 24, None), [1, 1, 1]);
        // the cap holds
        let r = resolution_for(DVec3::new(1.0, 2.0, 3.0), 1 << 30, 8.0, 1000, None);
        assert!(r.iter().map(|&x| x as usize).product::<usize>() <= 1000, "{r:?}");
        let r = resolution_for(DVec3::new(1e9, 1.0, 1.0), 10, 8.0, 1 << 24, None);
        assert!(r.iter().all(|&x| x >= 1) && f64::from(r[0]) <= MAX_AXIS, "{r:?}");
        // a given cell size: cubes of about that side, still under the cap
        assert_eq!(resolution_for(DVec3::new(10.0, 5.0, 1.0), 7, 4.0, 1 << 24, Some(0.5)), [20, 10, 2]);
        let r = resolution_for(DVec3::new(10.0, 10.0, 10.0), 7, 4.0, 1000, Some(0.01));
        assert!(r.iter().map(|&x| x as usize).product::<usize>() <= 1000, "{r:?}");
    }

    #[test]
    fn bad_options_and_inputs_are_refused() {
        let b = [Aabb::around(DVec3::ZERO, 1.0)];
        let c = [DVec3::ZERO];
        for o in [
            GridOptions::default().with_density(0.0),
            GridOptions::default().with_density(f64::NAN),
            GridOptions::default().with_max_cells(0),
            GridOptions::default().with_cell_size(0.0),
            GridOptions::default().with_cell_size(f64::INFINITY),
        ] {
            assert!(matches!(UniformGrid::build(&b, &c, o), Err(BuildError::InvalidOptions(_))));
        }
        let bad = [Aabb::new(DVec3::ONE, DVec3::ZERO)];
        assert!(matches!(UniformGrid::build(&bad, &c, GridOptions::default()), Err(BuildError::InvalidBounds { .. })));
        assert!(matches!(UniformGrid::build(&b, &[], GridOptions::default()), Err(BuildError::LengthMismatch { .. })));
        let two = [b[0], b[0]];
        let o = GridOptions::default().with_max_references(1);
        assert!(matches!(UniformGrid::build(&two, &[c[0], c[0]], o), Err(BuildError::TooManyPrimitives { .. })));
    }

    #[test]
    fn a_refined_grid_keeps_what_its_predicate_keeps_and_finds_points() {
        // balls whose boxes are listed only in the cells the ball itself meets
        let mut rng = isotrace_geom::test_random::SplitMix(7);
        let mut unit = || rng.unit();
        let balls: Vec<(Point3, f64)> =
            (0..300).map(|_| (DVec3::new(unit(), unit(), unit()) * 4.0, 0.05 + 0.4 * unit())).collect();
        let bounds: Vec<Aabb> = balls.iter().map(|&(c, r)| Aabb::around(c, r)).collect();
        let centroids: Vec<Point3> = balls.iter().map(|b| b.0).collect();
        let options = GridOptions::default().with_cell_size(0.1).with_max_cells(200_000);
        let meets = |p: u32, cell: &Aabb| cell.distance_squared_to(balls[p as usize].0) < balls[p as usize].1.powi(2);
        let refined = UniformGrid::build_refined(&bounds, &centroids, options, meets).unwrap();
        let plain = UniformGrid::build(&bounds, &centroids, options).unwrap();
        assert!(refined.is_refined() && !plain.is_refined());
        assert_eq!(refined.resolution(), plain.resolution());
        // cells of about 0.1 (the scene is about 4.8 across)
        assert!(refined.resolution().iter().all(|&r| (40..=50).contains(&r)), "{:?}", refined.resolution());
        refined.check(&bounds).unwrap();
        plain.check(&bounds).unwrap();
        assert!(refined.references().len() < plain.references().len());
        for _ in 0..20_000 {
            let p = DVec3::new(unit(), unit(), unit()) * 5.0 - DVec3::splat(0.5);
            let listed = &refined.references()[refined.span_at(p)];
            let plain_listed = &plain.references()[plain.span_at(p)];
            for (id, &(c, r)) in balls.iter().enumerate() {
                if (p - c).length_squared() < r * r {
                    assert!(listed.contains(&(id as u32)), "ball {id} holds {p} but its cell does not list it");
                }
            }
            assert!(listed.iter().all(|id| plain_listed.contains(id)));
        }
        // a box query over the cell spans agrees with brute force on the boxes
        let q = Aabb::new(DVec3::new(1.0, 1.0, 1.0), DVec3::new(1.7, 1.3, 2.0));
        let (lo, hi) = plain.cells_overlapping(&q).unwrap();
        let mut found: Vec<u32> = Vec::new();
        plain.listed_in(lo, hi, &mut found);
        assert!(found.windows(2).all(|w| w[0] < w[1]));
        for (id, b) in bounds.iter().enumerate() {
            if b.overlaps(&q) {
                assert!(found.contains(&(id as u32)), "box {id}");
            }
        }
        assert!(plain.cells_overlapping(&Aabb::around(DVec3::splat(100.0), 1.0)).is_none());
        assert!(plain.span_at(DVec3::splat(f64::NAN)).is_empty() && plain.span_at(DVec3::splat(-3.0)).is_empty());
    }

    #[test]
    fn reference_cap_coarsens_the_grid() {
        // big overlapping boxes: at full resolution each would be in every cell
        let bounds: Vec<Aabb> = (0..50).map(|i| Aabb::around(DVec3::splat(i as f64 * 0.01), 5.0)).collect();
        let centroids: Vec<Point3> = bounds.iter().map(Aabb::center).collect();
        let grid = UniformGrid::build(&bounds, &centroids, GridOptions::default().with_max_references(400)).unwrap();
        assert!(grid.references.len() <= 400, "{}", grid.references.len());
        grid.check(&bounds).unwrap();
    }
}
