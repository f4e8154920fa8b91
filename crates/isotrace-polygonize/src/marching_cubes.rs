//! Marching cubes (Lorensen and Cline 1987) in the Flying Edges style (Schroeder, Maynard and
//! Geveci 2015): one vertex per crossed lattice edge, a counting pass and prefix sums that size the
//! output and give every edge its vertex index, and independent z-slabs processed in parallel;
//! no hash map and no vertex-merging pass.
//!
//! The passes, over a lattice of `nx × ny × nz` points (x fastest in memory):
//! 1. **Sample** the field at every lattice point (parallel over z-slices), stored as f32 φ. A
//!    slice is cut into 16 × 16 tiles; a tile whose [`Field::value_bounds`] over its box grown by
//!    one cell prove it all outside (or all inside) is filled with a placeholder of that sign
//!    instead: no lattice edge from its points can cross, so only their sign is ever read and the
//!    mesh is exactly the same ([`MeshOptions::skip_by_bounds`]). Each row's x-edges are scanned
//!    for crossings while the row is in cache.
//! 2. **Count**, for every x-row `(j, k)` of points, the crossed x-, y- and z-edges that start on
//!    it, and for every row of cells the triangles and interior vertices its cells produce
//!    (parallel over slabs). Most cases need nothing but their corner mask; a case with an
//!    ambiguous face or a possible tunnel reads the cell's 8 values and is decided by
//!    [`crate::decider`] (the asymptotic decider on faces, the trilinear interior test), exactly
//!    as [`crate::cell_triangles`] decides it.
//! 3. **Prefix sums** over rows give each row's first vertex (its x-edge vertices first, then its
//!    y-edge, then its z-edge vertices, each in order of x), each cell row's first triangle and
//!    first interior vertex (interior vertices, rare, come after all edge vertices).
//! 4. **Emit vertices** (parallel over z-slabs): linear interpolation t = φ₀ / (φ₀ − φ₁) along the
//!    edge, refined on the field when [`MeshOptions::refine`] asks ([`crate::Refinement`]);
//!    normals from the field's analytic gradient.
//! 5. **Emit triangles** (parallel over z-slabs): a sweep along each cell row keeps, for the four
//!    point rows around it, running counts of crossed edges, which turn every edge of the current
//!    cell into its vertex index in O(1). Decided cells also place their interior vertices (fixed
//!    weighted means of their edge vertices, normals likewise).
//!
//! A corner is inside when φ ≤ 0 (so an exact 0 counts as inside everywhere, consistently, and
//! cannot open a hole). Triangles face outward, toward φ > 0; see [`crate::table`].
//! The mesh is closed wherever the surface stays inside the grid; where it meets the grid's
//! boundary it is open there.

mod extract;

pub(crate) use extract::Row;
use extract::{Extract, Source, extract};

use crate::buffers::try_zeroed;
use crate::field_vertex::{field_vertex, to_f32};
use crate::grid::SAMPLE_BYTES;
use crate::progress::{Progress, Reporter};
use crate::{GridSpec, MeshOptions, PolygonizeError, Refinement, estimate_memory};
use glam::{DVec3, Vec3};
use isotrace_field::Field;
use isotrace_geom::Aabb;
use isotrace_mesh::Mesh;
use rayon::prelude::*;

/// Lattice points per side of the square tiles of a z-slice that sampling tests against the
/// field's bounds.
const TILE: usize = 16;

struct FieldSource<'a> {
    field: &'a Field,
    grid: &'a GridSpec,
    h: DVec3,
    values: &'a [f32],
    refine: Option<Refinement>,
}

impl Source for FieldSource<'_> {
    #[inline]
    fn phi(&self, idx: usize) -> f32 {
        self.values[idx]
    }

    fn vertex(&self, p: [usize; 3], axis: usize, t: f64, normal: bool) -> (Vec3, Vec3) {
        let inside_at_0 = match &self.refine {
            None => false,
            Some(_) => {
                let [nx1, ny1, _] = self.grid.samples();
                self.values[p[0] + nx1 * (p[1] + ny1 * p[2])] <= 0.0
            }
        };
        field_vertex(self.field, self.grid.bounds.min, self.h, p, axis, t, normal, self.refine.as_ref(), inside_at_0)
    }

    fn interior_normal(&self, p: Vec3) -> Option<Vec3> {
        self.field.gradient(p.as_dvec3()).try_normalize().map(|g| g.as_vec3())
    }

    fn axis_direction(&self, axis: usize) -> Vec3 {
        Vec3::AXES[axis]
    }
}

/// Pass 1: samples `field` at every lattice point of `grid` (parallel over z-slices cut into
/// tiles, skipping tiles proven one-signed when `options.skip_by_bounds`), scanning each row's
/// x-edges while it is in cache; refuses NaN. Returns the samples (x fastest) and the row scans.
/// Reports `(ny+1)(nz+1)` progress units.
pub(crate) fn sample_field(
    field: &Field,
    grid: &GridSpec,
    options: &MeshOptions,
    reporter: &Reporter<'_>,
) -> Result<(Vec<f32>, Vec<Row>), PolygonizeError> {
    let [nx1, ny1, nz1] = grid.samples();
    let mut values: Vec<f32> = try_zeroed(nx1 * ny1 * nz1, "the field samples")?;
    let mut rows: Vec<Row> = try_zeroed(ny1 * nz1, "row counts")?;
    let h = grid.cell_size();
    let point = |i: usize, j: usize, k: usize| grid.bounds.min + h * DVec3::new(i as f64, j as f64, k as f64);
    let [nx, ny, nz] = grid.cells;
    values.par_chunks_mut(nx1 * ny1).zip(rows.par_chunks_mut(ny1)).enumerate().for_each(|(k, (plane, infos))| {
        for y0 in (0..ny1).step_by(TILE) {
            let y1 = (y0 + TILE).min(ny1);
            for x0 in (0..nx1).step_by(TILE) {
                let x1 = (x0 + TILE).min(nx1);
                // a tile whose bounds, grown by a cell, are of one sign needs no samples: no edge
                // from its points crosses, so only their sign is ever read
                let fill = options.skip_by_bounds.then(|| {
                    let b = Aabb::new(
                        point(x0.saturating_sub(1), y0.saturating_sub(1), k.saturating_sub(1)),
                        point(x1.min(nx), y1.min(ny), (k + 1).min(nz)),
                    );
                    let bounds = field.value_bounds(&b);
                    if bounds.lo > 0.0 {
                        Some(f32::MAX)
                    } else if bounds.hi <= 0.0 {
                        Some(-f32::MAX)
                    } else {
                        None
                    }
                });
                for j in y0..y1 {
                    let row = &mut plane[j * nx1 + x0..j * nx1 + x1];
                    match fill.flatten() {
                        Some(v) => row.fill(v),
                        None => {
                            for (i, v) in (x0..x1).zip(row) {
                                *v = to_f32(field.value(point(i, j, k)));
                            }
                        }
                    }
                }
            }
        }
        for (j, info) in infos.iter_mut().enumerate() {
            let row = &plane[j * nx1..(j + 1) * nx1];
            *info = Row::scan(nx1 - 1, |i| row[i] <= 0.0);
        }
        reporter.add(ny1 as u64);
    });
    if let Some(idx) = first_nan(&values) {
        let index = [idx % nx1, (idx / nx1) % ny1, idx / (nx1 * ny1)];
        let p = grid.point(index[0], index[1], index[2]);
        return Err(PolygonizeError::NonFinite { what: "the field", index, position: p.to_array() });
    }
    Ok((values, rows))
}

/// Meshes the surface φ = 0 of `field` over `grid` with marching cubes: one vertex per crossed
/// lattice edge, triangles facing outward (toward φ > 0), unit normals from the field's gradient
/// when `options.normals`. The mesh is watertight and consistently oriented wherever the surface
/// stays strictly inside the grid's box.
///
/// `progress(done, total)` is called from worker threads as work completes; the units are
/// lattice rows: (ny+1)(nz+1) sampled, then as many emitted, then ny·nz rows of cells.
///
/// Ambiguous faces and cell interiors follow the trilinear interpolant of the samples
/// ([`crate::cell_triangles`]). With `options.refine`, every edge vertex is moved onto the field's
/// surface along its edge, to the refinement's tolerance ([`crate::Refinement`]); the triangles
/// stay the same (interior vertices follow their cell's refined edge vertices).
///
/// Refuses an invalid grid, an invalid refinement, a grid whose memory ([`estimate_memory`], then
/// the exact count) exceeds `options.max_bytes`, and a field that is NaN at a lattice point
/// (naming the point).
///
/// The index of the first NaN in `values`: the first chunk that holds one (each chunk scanned in
/// one branch-free pass, which vectorizes), then its place in that chunk.
fn first_nan(values: &[f32]) -> Option<usize> {
    const CHUNK: usize = 1 << 14;
    let chunk = values.par_chunks(CHUNK).position_first(|c| c.iter().fold(false, |seen, v| seen | v.is_nan()))?;
    let start = chunk * CHUNK;
    values[start..].iter().position(|v| v.is_nan()).map(|i| start + i)
}

/// ```
/// use isotrace_field::{Field, Shape};
/// use isotrace_geom::{Aabb, Point3};
/// use isotrace_polygonize::{marching_cubes, GridSpec, MeshOptions};
/// let sphere = Field::shape(Shape::Sphere { radius: 1.0 });
/// let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.2), 24);
/// let mesh = marching_cubes(&sphere, &grid, &MeshOptions::default(), None)?;
/// assert!(mesh.is_watertight());
/// assert!((mesh.volume() - 4.0 / 3.0 * std::f64::consts::PI).abs() < 0.05);
/// # Ok::<(), isotrace_polygonize::PolygonizeError>(())
/// ```
pub fn marching_cubes(
    field: &Field,
    grid: &GridSpec,
    options: &MeshOptions,
    progress: Progress<'_>,
) -> Result<Mesh, PolygonizeError> {
    grid.validate()?;
    if let Some(r) = &options.refine {
        r.validate()?;
    }
    let estimate = estimate_memory(grid);
    if estimate > options.max_bytes {
        return Err(PolygonizeError::TooLarge { cells: grid.cells, bytes: estimate, limit: options.max_bytes });
    }
    let n = grid.samples();
    let [_, ny1, nz1] = n;
    let reporter = Reporter::new(progress, 2 * (ny1 * nz1) as u64 + (grid.cells[1] * grid.cells[2]) as u64);
    crate::driver::prepare_field(field)?;
    let (values, rows) = sample_field(field, grid, options, &reporter)?;
    let src = FieldSource { field, grid, h: grid.cell_size(), values: &values, refine: options.refine };
    let held = (values.len() as u64) * SAMPLE_BYTES;
    extract(
        &src,
        rows,
        &Extract { n, normals: options.normals, max_bytes: options.max_bytes, held_bytes: held, progress: &reporter },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use isotrace_field::Shape;
    use isotrace_geom::{Aabb, Point3};

    #[test]
    fn nan_samples_are_refused_with_the_position() {
        // a field that validation would refuse, sampled directly: the check behind validation
        let nan = Field::shape(Shape::Sphere { radius: f64::NAN });
        let reporter = Reporter::new(None, 1 << 20);
        let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.0), 8);
        let e = sample_field(&nan, &grid, &MeshOptions::default(), &reporter).unwrap_err();
        assert_eq!(e, PolygonizeError::NonFinite { what: "the field", index: [0, 0, 0], position: [-1.0, -1.0, -1.0] });
        assert!(e.to_string().contains("NaN at sample [0, 0, 0] (position (-1, -1, -1))"), "{e}");
        // the position is the lattice point's, in the grid's frame
        let grid = GridSpec::new(Aabb::new(Point3::new(2.0, 3.0, 4.0), Point3::new(3.0, 4.0, 5.0)), [4, 4, 4]);
        let e = sample_field(&nan.translated(DVec3::ONE), &grid, &MeshOptions::default(), &reporter).unwrap_err();
        assert_eq!(e, PolygonizeError::NonFinite { what: "the field", index: [0, 0, 0], position: [2.0, 3.0, 4.0] });
    }

    #[test]
    fn the_first_nan_is_found_across_chunks() {
        let mut values = vec![0.5f32; 3 * (1 << 14) + 7];
        assert_eq!(first_nan(&values), None);
        for at in [3 * (1 << 14) + 6, 2 * (1 << 14), (1 << 14) - 1, 5] {
            values[at] = f32::NAN;
            assert_eq!(first_nan(&values), Some(at));
        }
    }
}
