//! The sampling grid of marching cubes (Lorensen and Cline 1987): a box cut into `cells[0] × cells[1] × cells[2]` cells, sampled at the
//! `(cells + 1)` lattice points per axis ([`GridSpec`]); and the memory a grid needs
//! ([`estimate_memory`]).

use crate::PolygonizeError;
use isotrace_geom::{Aabb, Point3, Vector3};

/// A box and how many cells it is cut into along each axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridSpec {
    /// The box; lattice point (i, j, k) is at `min + (i, j, k) · cell_size`.
    pub bounds: Aabb,
    /// The cells along x, y and z.
    pub cells: [usize; 3],
}

impl GridSpec {
    /// A grid of `cells` over `bounds` (cells need not be cubes).
    pub fn new(bounds: Aabb, cells: [usize; 3]) -> Self {
        Self { bounds, cells }
    }

    /// A grid of cubic cells: `resolution` cells along the box's longest axis and, on the other
    /// axes, as many whole cells as cover the box, the box grown symmetrically to fit them (a
    /// flat axis gets one cell). Bad input (an empty or infinite box, resolution 0) gives a grid
    /// that [`GridSpec::validate`] and the polygonizers refuse, never a panic.
    pub fn cubic(bounds: Aabb, resolution: usize) -> Self {
        let size = bounds.size();
        let longest = size.max_element();
        if resolution == 0 || bounds.is_empty() || !bounds.is_finite() || longest.is_nan() || longest <= 0.0 {
            return Self { bounds, cells: [resolution; 3] };
        }
        let h = longest / resolution as f64;
        let axis = (0..3).max_by(|&a, &b| size[a].total_cmp(&size[b])).expect("three axes");
        let mut cells = [0usize; 3];
        let (mut min, mut max) = (bounds.min, bounds.max);
        for a in 0..3 {
            if a == axis {
                cells[a] = resolution;
                continue;
            }
            // a relative slack keeps 10.000000001 cells from becoming 11
            let n = ((size[a] / h) * (1.0 - 1e-9)).ceil().max(1.0);
            cells[a] = n as usize;
            let (c, half) = (0.5 * (bounds.min[a] + bounds.max[a]), 0.5 * n * h);
            min[a] = c - half;
            max[a] = c + half;
        }
        Self { bounds: Aabb::new(min, max), cells }
    }

    /// The grid of an octree of depth `depth` over `bounds`: 2^depth cubic cells along the box's
    /// longest axis ([`GridSpec::cubic`]), so that the octree's root cube, 2^depth cells a side,
    /// covers it. Depth 5 is the 32-cell grid of the classic animated-blobs demo. Refuses depths
    /// above [`GridSpec::MAX_DEPTH`].
    ///
    /// ```
    /// use isotrace_geom::{Aabb, Point3};
    /// use isotrace_polygonize::GridSpec;
    /// let grid = GridSpec::for_depth(Aabb::around(Point3::ZERO, 3.0), 5)?;
    /// assert_eq!(grid.cells, [32, 32, 32]);
    /// # Ok::<(), isotrace_polygonize::PolygonizeError>(())
    /// ```
    pub fn for_depth(bounds: Aabb, depth: u32) -> Result<Self, PolygonizeError> {
        if depth > Self::MAX_DEPTH {
            return Err(PolygonizeError::BadParameter {
                name: "depth",
                value: depth.to_string(),
                expected: "at most 19 (the octree indexes at most 2²⁰ − 1 cells a side)",
            });
        }
        Ok(Self::cubic(bounds, 1 << depth))
    }

    /// The deepest octree [`GridSpec::for_depth`] accepts.
    pub const MAX_DEPTH: u32 = 19;

    /// The lattice points per axis: `cells + 1`.
    pub fn samples(&self) -> [usize; 3] {
        self.cells.map(|c| c.saturating_add(1))
    }

    /// The number of lattice points (saturating).
    pub fn sample_count(&self) -> u64 {
        self.samples().iter().fold(1u64, |n, &s| n.saturating_mul(s as u64))
    }

    /// The number of cells (saturating).
    pub fn cell_count(&self) -> u64 {
        self.cells.iter().fold(1u64, |n, &s| n.saturating_mul(s as u64))
    }

    /// The edge lengths of one cell.
    pub fn cell_size(&self) -> Vector3 {
        self.bounds.size() / Vector3::new(self.cells[0] as f64, self.cells[1] as f64, self.cells[2] as f64)
    }

    /// The position of lattice point (i, j, k).
    #[inline]
    pub fn point(&self, i: usize, j: usize, k: usize) -> Point3 {
        self.bounds.min + self.cell_size() * Vector3::new(i as f64, j as f64, k as f64)
    }

    /// The fewest steps of `f32` (the precision of mesh positions) a cell must span at the grid's
    /// coordinates: a stored position is rounded by at most half a step, so a vertex then moves by
    /// at most 1/32 of a cell, no more than marching cubes' own interpolation error wherever the
    /// surface is curved at the scale of a cell. With fewer, vertices of neighbouring lattice edges
    /// collapse onto one `f32` value and the mesh, still closed, is wrong: a unit-size scene a
    /// million units from the origin, meshed in cells of 0.1 (under two steps of 1/16), had a
    /// fifth of its triangles degenerate and its area 6% off. A box around the origin holds at
    /// most 2²⁰ such cells a side (the octree's [`GridSpec::MAX_DEPTH`] of 19 fits in it), a
    /// box from the origin to L, 2¹⁹.
    pub const MIN_F32_STEPS_PER_CELL: f64 = 16.0;

    /// Checks that the box is finite and not flat, that every axis has cells, and that `f32` mesh
    /// positions resolve the cells at the box's coordinates
    /// ([`GridSpec::MIN_F32_STEPS_PER_CELL`]; [`PolygonizeError::BeyondF32`] says what to do).
    pub fn validate(&self) -> Result<(), PolygonizeError> {
        if self.cells.contains(&0) {
            return Err(PolygonizeError::NoCells { cells: self.cells });
        }
        let b = &self.bounds;
        if !b.is_finite() || !b.min.cmplt(b.max).all() || !self.cell_size().is_finite() {
            return Err(PolygonizeError::EmptyBounds);
        }
        let magnitude = b.min.abs().max(b.max.abs()).max_element();
        let step = f32_step(magnitude);
        let cell = self.cell_size().min_element();
        if cell < Self::MIN_F32_STEPS_PER_CELL * step {
            return Err(PolygonizeError::BeyondF32 {
                cell,
                magnitude,
                step,
                min_cell: Self::MIN_F32_STEPS_PER_CELL * step,
            });
        }
        Ok(())
    }
}

/// The spacing of `f32` values at magnitude `x` ≥ 0 (its unit in the last place; infinite beyond
/// `f32`'s range).
fn f32_step(x: f64) -> f64 {
    let v = x as f32;
    if !v.is_finite() || v >= f32::MAX {
        return f64::INFINITY;
    }
    f64::from(f32::from_bits(v.to_bits() + 1)) - f64::from(v)
}

/// Bytes per stored sample (samples are kept as f32).
pub(crate) const SAMPLE_BYTES: u64 = 4;
/// Bytes per mesh vertex with its normal.
pub(crate) const VERTEX_BYTES: u64 = 24;
/// Bytes per triangle.
pub(crate) const TRIANGLE_BYTES: u64 = 12;

/// The bookkeeping for a lattice of `n` points per axis: per-row counts and offsets.
pub(crate) fn bookkeeping_bytes(n: [usize; 3]) -> u64 {
    let rows = (n[1] as u64).saturating_mul(n[2] as u64);
    // two copies of the 24-byte row record, a vertex offset, a triangle offset and a cell-row count
    rows.saturating_mul(2 * 24 + 3 * 8)
}

/// Refuses a mesh of `vertices` (with normals when `normals`) and `triangles` when, on top of the
/// `held` bytes already in use, it would need more than `max_bytes`.
pub(crate) fn check_mesh_bytes(
    cells: [usize; 3],
    held: u64,
    vertices: u64,
    triangles: u64,
    normals: bool,
    max_bytes: u64,
) -> Result<(), PolygonizeError> {
    let vertex_bytes = if normals { VERTEX_BYTES } else { VERTEX_BYTES / 2 };
    let needed = held
        .saturating_add(vertices.saturating_mul(vertex_bytes))
        .saturating_add(triangles.saturating_mul(TRIANGLE_BYTES));
    if needed > max_bytes {
        return Err(PolygonizeError::TooLarge { cells, bytes: needed, limit: max_bytes });
    }
    Ok(())
}

/// A guess of the mesh of a surface about as large as the grid's box: 2 vertices (and 4
/// triangles) per cell of each axis-aligned cross-section.
pub(crate) fn mesh_allowance(cells: [usize; 3]) -> u64 {
    let [x, y, z] = cells.map(|c| c as u64);
    let section = x.saturating_mul(y).saturating_add(y.saturating_mul(z)).saturating_add(z.saturating_mul(x));
    let vertices = section.saturating_mul(2);
    vertices.saturating_mul(VERTEX_BYTES).saturating_add(vertices.saturating_mul(2).saturating_mul(TRIANGLE_BYTES))
}

/// The bytes [`crate::marching_cubes`] needs for this grid: the f32 samples, per-row bookkeeping,
/// and an allowance for the mesh of a surface about as large as the box (the limit is checked
/// again with the exact mesh size once the crossings are counted).
pub fn estimate_memory(grid: &GridSpec) -> u64 {
    grid.sample_count()
        .saturating_mul(SAMPLE_BYTES)
        .saturating_add(bookkeeping_bytes(grid.samples()))
        .saturating_add(mesh_allowance(grid.cells))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_cells_grow_the_short_axes_symmetrically() {
        let b = Aabb::new(Point3::new(0.0, 0.0, 0.0), Point3::new(4.0, 1.1, 2.0));
        let g = GridSpec::cubic(b, 8);
        assert_eq!(g.cells, [8, 3, 4]);
        let h = g.cell_size();
        assert!((h - Vector3::splat(0.5)).abs().max_element() < 1e-12, "{h}");
        assert!((g.bounds.min.y - (0.55 - 0.75)).abs() < 1e-12);
        assert!((g.bounds.max.y - (0.55 + 0.75)).abs() < 1e-12);
        assert_eq!(g.bounds.min.x, 0.0);
        assert_eq!(g.bounds.max.x, 4.0);
        assert!(g.bounds.min.cmple(b.min).all() && g.bounds.max.cmpge(b.max).all());
    }

    #[test]
    fn cubic_handles_exact_multiples_and_flat_boxes() {
        let g = GridSpec::cubic(Aabb::new(Point3::ZERO, Point3::new(3.0, 0.3, 0.0)), 10);
        assert_eq!(g.cells, [10, 1, 1]);
        g.validate().unwrap();
        let g = GridSpec::cubic(Aabb::new(Point3::ZERO, Point3::new(0.7, 0.7, 0.7)), 7);
        assert_eq!(g.cells, [7, 7, 7]);
    }

    #[test]
    fn bad_grids_are_refused_not_panicked_on() {
        assert_eq!(GridSpec::cubic(Aabb::EMPTY, 10).validate(), Err(PolygonizeError::EmptyBounds));
        assert_eq!(GridSpec::cubic(Aabb::EVERYTHING, 10).validate(), Err(PolygonizeError::EmptyBounds));
        let p = Point3::new(f64::NAN, 0.0, 0.0);
        assert_eq!(GridSpec::cubic(Aabb::new(p, Point3::ONE), 10).validate(), Err(PolygonizeError::EmptyBounds));
        assert_eq!(GridSpec::cubic(Aabb::around(Point3::ZERO, 0.0), 10).validate(), Err(PolygonizeError::EmptyBounds));
        assert!(matches!(
            GridSpec::cubic(Aabb::around(Point3::ZERO, 1.0), 0).validate(),
            Err(PolygonizeError::NoCells { .. })
        ));
    }

    #[test]
    fn f32_steps_are_the_spacing_of_f32_values() {
        assert_eq!(f32_step(1.0), f64::from(f32::EPSILON));
        assert_eq!(f32_step(1e6), 0.0625);
        assert_eq!(f32_step(0.0), f64::from(f32::from_bits(1)));
        assert_eq!(f32_step(1e39), f64::INFINITY);
    }

    #[test]
    fn cells_too_fine_for_f32_positions_are_refused_naming_the_numbers() {
        let near = GridSpec::cubic(Aabb::around(Point3::ZERO, 2.0), 2048);
        near.validate().unwrap();
        let far = GridSpec::cubic(Aabb::around(Point3::splat(1e6), 2.0), 40);
        let e = far.validate().unwrap_err();
        assert!(
            matches!(e, PolygonizeError::BeyondF32 { step, min_cell, .. } if step == 0.0625 && min_cell == 1.0),
            "{e:?}"
        );
        let text = e.to_string();
        assert!(text.contains("0.1") && text.contains("1000002") && text.contains("0.0625"), "{text}");
        // 1-unit cells (16 steps of 1/16) are fine there
        GridSpec::cubic(Aabb::around(Point3::splat(1e6), 20.0), 40).validate().unwrap();
        assert!(GridSpec::cubic(Aabb::around(Point3::splat(1e6), 19.9), 40).validate().is_err());
        // the deepest octree fits around the origin
        GridSpec::for_depth(Aabb::around(Point3::ZERO, 3.0), GridSpec::MAX_DEPTH).unwrap().validate().unwrap();
    }

    #[test]
    fn memory_grows_with_the_cube_of_the_resolution() {
        let b = Aabb::around(Point3::ZERO, 1.0);
        let small = estimate_memory(&GridSpec::cubic(b, 100));
        let large = estimate_memory(&GridSpec::cubic(b, 200));
        assert!(small > 101u64.pow(3) * 4);
        assert!(large > 5 * small && large < 8 * small, "{small} {large}");
        assert_eq!(estimate_memory(&GridSpec::new(b, [usize::MAX; 3])), u64::MAX);
    }
}
