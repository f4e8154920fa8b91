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

use crate::decider::{HOT, interior_point, triangulate_case};
use crate::grid::{SAMPLE_BYTES, TRIANGLE_BYTES, VERTEX_BYTES, bookkeeping_bytes};
use crate::refine::refine_root;
use crate::table::InteriorVertex;
use crate::{GridSpec, MeshOptions, PolygonizeError, Refinement, VolumeNormals, VolumeOptions, estimate_memory};
use glam::{DVec3, Vec3};
use isotrace_field::Field;
use isotrace_geom::Aabb;
use isotrace_mesh::Mesh;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// Lattice points per side of the square tiles of a z-slice that sampling tests against the
/// field's bounds.
const TILE: usize = 16;

/// A progress callback: `(done, total)` work units, called from worker threads.
pub type Progress<'a> = Option<&'a (dyn Fn(u64, u64) + Sync)>;

/// One cell's triangulation as the inner loops want it.
#[derive(Clone, Copy)]
pub(crate) struct CellCase {
    /// The 12-bit mask of the crossed edges.
    pub(crate) crossed: u16,
    /// The triangles, as vertex indices facing outward: 0..12 the crossed edges' vertices, 12 and
    /// up the cell's interior vertices.
    pub(crate) triangles: &'static [[u8; 3]],
    /// The interior vertices (triangle index `12 + k`), each a weighted mean of the cell's edge
    /// vertices ([`place_interior`]).
    pub(crate) interior: &'static [InteriorVertex],
}

/// The triangulation of one cell, given the mask of its inside corners (bit `c` set when corner
/// `c` has φ ≤ 0) and, lazily, its eight φ values in corner order: the one place where every
/// polygonizer on the marching cubes lattice (dense fields and volumes, octree, continuation)
/// turns a cell into triangles, so that they all agree. Cases without an ambiguous face or a
/// possible tunnel are a table lookup by the mask alone; the others read `values` and are decided
/// by [`crate::decider`] (asymptotic decider on faces, the trilinear interior test), exactly as
/// [`crate::cell_triangles`] decides them.
#[inline(always)]
pub(crate) fn cell_case(mask: usize, values: impl FnOnce() -> [f32; 8]) -> CellCase {
    let hot = &HOT[mask];
    if hot.decide {
        cell_case_decided(mask, &values())
    } else {
        CellCase { crossed: hot.crossed, triangles: &hot.triangles[..hot.count as usize], interior: &[] }
    }
}

#[inline(never)]
fn cell_case_decided(mask: usize, phi: &[f32; 8]) -> CellCase {
    let c = triangulate_case(mask as u8, phi);
    CellCase { crossed: c.crossed, triangles: c.triangles, interior: c.interior }
}

/// The position of an interior vertex, the weighted mean of its cell's edge vertices `id(e)`, and
/// with `normals` its unit normal: `gradient_normal` at that position when the source has a field
/// (its gradient), else the weighted mean of the edge normals (`None` where that vanishes). The one
/// rule of the dense and the sparse meshers.
#[inline]
pub(crate) fn place_interior(
    w: &InteriorVertex,
    positions: &[Vec3],
    normals: &[Vec3],
    id: impl Fn(usize) -> u32,
    with_normal: bool,
    gradient_normal: impl Fn(Vec3) -> Option<Vec3>,
) -> (Vec3, Option<Vec3>) {
    let p = Vec3::from_array(interior_point(w, |e| positions[id(e) as usize].to_array()));
    let n = if with_normal {
        // the field's own gradient where there is one (the mean of the edge normals can point
        // anywhere inside a tunnel); the mean of the edge normals for volumes
        gradient_normal(p)
            .or_else(|| Vec3::from_array(interior_point(w, |e| normals[id(e) as usize].to_array())).try_normalize())
    } else {
        Some(Vec3::ZERO)
    };
    (p, n)
}

/// Where the lattice values come from and how a crossed edge becomes a vertex.
pub(crate) trait Source: Sync {
    /// φ at flat lattice index `idx` (x fastest); finite.
    fn phi(&self, idx: usize) -> f32;
    /// The position and, if `normal`, the outward unit normal (zero when unavailable) of the
    /// vertex at fraction `t` along the edge from lattice point `p` in the +`axis` direction.
    fn vertex(&self, p: [usize; 3], axis: usize, t: f64, normal: bool) -> (Vec3, Vec3);
    /// The world direction of the lattice's +`axis`.
    fn axis_direction(&self, axis: usize) -> Vec3;
    /// The outward unit normal at an interior vertex at `p`, when the source knows its field's
    /// gradient there (`None`: use the mean of the cell's edge normals).
    #[inline]
    fn interior_normal(&self, _p: Vec3) -> Option<Vec3> {
        None
    }
    /// Whether the cell whose lowest lattice point is `cell` is meshed (a mask can switch cells
    /// off; a switched-off cell makes no triangles).
    #[inline]
    fn cell_enabled(&self, _cell: [usize; 3]) -> bool {
        true
    }
}

/// Counts work units and reports them.
pub(crate) struct Reporter<'a> {
    callback: Progress<'a>,
    done: AtomicU64,
    total: u64,
}

impl<'a> Reporter<'a> {
    pub(crate) fn new(callback: Progress<'a>, total: u64) -> Self {
        Self { callback, done: AtomicU64::new(0), total }
    }

    pub(crate) fn add(&self, units: u64) {
        if let Some(f) = self.callback {
            let done = self.done.fetch_add(units, Ordering::Relaxed) + units;
            f(done.min(self.total), self.total);
        }
    }

    pub(crate) fn finish(&self) {
        if let Some(f) = self.callback {
            f(self.total, self.total);
        }
    }
}

/// What the core needs besides the source.
pub(crate) struct Extract<'a> {
    /// Lattice points per axis.
    pub n: [usize; 3],
    /// Compute normals.
    pub normals: bool,
    /// The memory limit, and the bytes already held (the samples).
    pub max_bytes: u64,
    pub held_bytes: u64,
    pub progress: &'a Reporter<'a>,
}

/// What the passes know about one row of lattice points (fixed j, k).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Row {
    /// Crossed x-, y- and z-edges starting on the row (y: toward j + 1, z: toward k + 1).
    counts: [u32; 3],
    /// The crossed x-edges lie in `xl..xr` (`xl = nx`, `xr = 0` when there are none), so points
    /// `0..=xl` share the state of point 0 and points `xr..=nx` that of point nx (Flying Edges'
    /// trimming).
    pub(crate) xl: u32,
    pub(crate) xr: u32,
    /// Whether point 0 and point nx are inside.
    pub(crate) left: bool,
    pub(crate) right: bool,
}

impl Row {
    /// Scans the x-edges of a row of `nx + 1` points.
    #[inline]
    pub(crate) fn scan(nx: usize, inside: impl Fn(usize) -> bool) -> Row {
        let mut row = Row { xl: nx as u32, xr: 0, left: inside(0), ..Row::default() };
        let mut prev = row.left;
        for i in 0..nx {
            let next = inside(i + 1);
            if prev != next {
                row.counts[0] += 1;
                row.xl = row.xl.min(i as u32);
                row.xr = i as u32 + 1;
            }
            prev = next;
        }
        row.right = prev;
        row
    }

    fn is_uniform(&self) -> bool {
        self.counts[0] == 0
    }
}

/// The points `a..b` of two rows where a y- or z-edge between them can cross: outside it both
/// rows are constant, and equal.
fn pair_span(p: &Row, q: &Row, nx1: usize) -> (usize, usize) {
    if p.is_uniform() && q.is_uniform() {
        return if p.left != q.left { (0, nx1) } else { (0, 0) };
    }
    let lo = p.xl.min(q.xl) as usize;
    let hi = p.xr.max(q.xr) as usize;
    let a = if p.left != q.left { 0 } else { lo + 1 };
    let b = if p.right != q.right { nx1 } else { hi };
    (a, b.max(a))
}

/// The cells `a..b` of the cell row between four point rows that can be mixed.
fn cell_span(r: [&Row; 4], nx: usize) -> (usize, usize) {
    let left = r.iter().all(|x| x.left == r[0].left);
    let right = r.iter().all(|x| x.right == r[0].right);
    let a = if left { r.iter().map(|x| x.xl).min().expect("four") as usize } else { 0 };
    let b = if right { r.iter().map(|x| x.xr).max().expect("four") as usize } else { nx };
    (a, b.max(a))
}

/// Splits `s` into consecutive pieces of the given lengths.
pub(crate) fn split_lengths<T>(mut s: &mut [T], lengths: impl Iterator<Item = usize>) -> Vec<&mut [T]> {
    let mut out = Vec::new();
    for len in lengths {
        let (head, tail) = std::mem::take(&mut s).split_at_mut(len);
        out.push(head);
        s = tail;
    }
    out
}

pub(crate) fn try_zeroed<T: Clone + Default>(len: usize, what: &'static str) -> Result<Vec<T>, PolygonizeError> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| PolygonizeError::OutOfMemory {
        what,
        bytes: (len as u64).saturating_mul(std::mem::size_of::<T>() as u64),
    })?;
    v.resize(len, T::default());
    Ok(v)
}

/// The marching cubes core over any [`Source`]; `rows` holds every point row's x-edge scan
/// ([`Row::scan`]), in order (j fastest, then k).
pub(crate) fn extract<S: Source>(src: &S, mut rows: Vec<Row>, x: &Extract<'_>) -> Result<Mesh, PolygonizeError> {
    let [nx1, ny1, nz1] = x.n;
    let (nx, ny, nz) = (nx1 - 1, ny1 - 1, nz1 - 1);
    let slice = nx1 * ny1;
    let inside = |idx: usize| src.phi(idx) <= 0.0;
    // φ at the eight corners of the cell whose lowest corner is `base + i`, in corner order
    let corner_values = |base: usize, i: usize| {
        std::array::from_fn(|c| src.phi(base + i + (c & 1) + nx1 * ((c >> 1) & 1) + slice * (c >> 2)))
    };
    debug_assert_eq!(rows.len(), ny1 * nz1);

    // 2. counting the y- and z-edges, within the trimmed spans
    {
        let scanned = rows.clone();
        rows.par_chunks_mut(ny1).enumerate().for_each(|(k, slab)| {
            for (j, row) in slab.iter_mut().enumerate() {
                let r = j + ny1 * k;
                let base = nx1 * r;
                if j < ny {
                    let (a, b) = pair_span(&scanned[r], &scanned[r + 1], nx1);
                    row.counts[1] = (a..b).filter(|&i| inside(base + i) != inside(base + nx1 + i)).count() as u32;
                }
                if k < nz {
                    let (a, b) = pair_span(&scanned[r], &scanned[r + ny1], nx1);
                    row.counts[2] = (a..b).filter(|&i| inside(base + i) != inside(base + slice + i)).count() as u32;
                }
            }
        });
    }
    let column = |base: usize, i: usize| -> usize {
        // the inside bits of the four corners at x = i of the cell row whose first point is `base`,
        // at the corner-index positions 0, 2, 4, 6
        (inside(base + i) as usize)
            | (inside(base + nx1 + i) as usize) << 2
            | (inside(base + slice + i) as usize) << 4
            | (inside(base + slice + nx1 + i) as usize) << 6
    };
    let around = |j: usize, k: usize| {
        let r0 = j + ny1 * k;
        [r0, r0 + 1, r0 + ny1, r0 + ny1 + 1]
    };
    // per cell row: triangles, interior vertices
    let mut cell_rows: Vec<(u64, u64)> = try_zeroed(ny * nz, "row counts")?;
    cell_rows.par_chunks_mut(ny).enumerate().for_each(|(k, slab)| {
        for (j, out) in slab.iter_mut().enumerate() {
            let r = around(j, k);
            let (a, b) = cell_span(r.map(|r| &rows[r]), nx);
            if a >= b {
                continue;
            }
            let base = nx1 * r[0];
            let mut left = column(base, a);
            let (mut count, mut interior) = (0u64, 0u64);
            for i in a..b {
                let right = column(base, i + 1);
                if src.cell_enabled([i, j, k]) {
                    let case = cell_case(left | (right << 1), || corner_values(base, i));
                    count += case.triangles.len() as u64;
                    interior += case.interior.len() as u64;
                }
                left = right;
            }
            *out = (count, interior);
        }
    });

    // 3. prefix sums
    let mut vertex_base: Vec<u64> = try_zeroed(rows.len() + 1, "row offsets")?;
    for (r, c) in rows.iter().enumerate() {
        vertex_base[r + 1] = vertex_base[r] + c.counts.iter().map(|&v| v as u64).sum::<u64>();
    }
    // the interior vertices of ambiguous cells come after every edge vertex
    let edge_vertices = vertex_base[rows.len()];
    let mut triangle_base: Vec<u64> = try_zeroed(cell_rows.len() + 1, "row offsets")?;
    let mut interior_base: Vec<u64> = try_zeroed(cell_rows.len() + 1, "row offsets")?;
    for (r, &(t, v)) in cell_rows.iter().enumerate() {
        triangle_base[r + 1] = triangle_base[r] + t;
        interior_base[r + 1] = interior_base[r] + v;
    }
    drop(cell_rows);
    let interior_vertices = interior_base[ny * nz];
    let vertices = edge_vertices + interior_vertices;
    let triangles = triangle_base[ny * nz];
    if vertices > u32::MAX as u64 {
        return Err(PolygonizeError::TooManyVertices { vertices });
    }
    let vertex_bytes = if x.normals { VERTEX_BYTES } else { VERTEX_BYTES / 2 };
    let needed = x
        .held_bytes
        .saturating_add(bookkeeping_bytes(x.n))
        .saturating_add(vertices.saturating_mul(vertex_bytes))
        .saturating_add(triangles.saturating_mul(TRIANGLE_BYTES));
    if needed > x.max_bytes {
        return Err(PolygonizeError::TooLarge { cells: [nx, ny, nz], bytes: needed, limit: x.max_bytes });
    }

    // 4. vertices, by z-slabs of point rows
    let mut positions: Vec<Vec3> = try_zeroed(vertices as usize, "vertex positions")?;
    let mut normals: Vec<Vec3> = if x.normals { try_zeroed(vertices as usize, "vertex normals")? } else { Vec::new() };
    let slab_vertices = (0..nz1).map(|k| (vertex_base[(k + 1) * ny1] - vertex_base[k * ny1]) as usize);
    let ev = edge_vertices as usize;
    let (edge_positions, interior_positions) = positions.split_at_mut(ev);
    let (edge_normals, interior_normals) = normals.split_at_mut(if x.normals { ev } else { 0 });
    let pos_slabs = split_lengths(edge_positions, slab_vertices.clone());
    let nrm_slabs: Vec<&mut [Vec3]> = if x.normals {
        split_lengths(edge_normals, slab_vertices.clone())
    } else {
        (0..nz1).map(|_| &mut [][..]).collect()
    };
    let mut fallback: Vec<u32> = pos_slabs
        .into_par_iter()
        .zip(nrm_slabs)
        .enumerate()
        .map(|(k, (pos, nrm))| {
            let first = vertex_base[k * ny1];
            let mut fallback = Vec::new();
            let mut o = 0usize;
            let mut emit = |p: [usize; 3], axis: usize, a: usize, b: usize| {
                let (fa, fb) = (src.phi(a) as f64, src.phi(b) as f64);
                let t = fa / (fa - fb);
                let (position, normal) = src.vertex(p, axis, t, x.normals);
                pos[o] = position;
                if x.normals {
                    if normal == Vec3::ZERO {
                        // provisional: along the edge, from its inside end to its outside end
                        let d = src.axis_direction(axis);
                        nrm[o] = if fa <= 0.0 { d } else { -d };
                        fallback.push((first + o as u64) as u32);
                    } else {
                        nrm[o] = normal;
                    }
                }
                o += 1;
            };
            for j in 0..ny1 {
                let r = j + ny1 * k;
                let row = &rows[r];
                let base = nx1 * r;
                if row.counts[0] > 0 {
                    for i in row.xl as usize..row.xr as usize {
                        if inside(base + i) != inside(base + i + 1) {
                            emit([i, j, k], 0, base + i, base + i + 1);
                        }
                    }
                }
                if row.counts[1] > 0 {
                    let (a, b) = pair_span(row, &rows[r + 1], nx1);
                    for i in a..b {
                        if inside(base + i) != inside(base + nx1 + i) {
                            emit([i, j, k], 1, base + i, base + nx1 + i);
                        }
                    }
                }
                if row.counts[2] > 0 {
                    let (a, b) = pair_span(row, &rows[r + ny1], nx1);
                    for i in a..b {
                        if inside(base + i) != inside(base + slice + i) {
                            emit([i, j, k], 2, base + i, base + slice + i);
                        }
                    }
                }
            }
            debug_assert_eq!(o, pos.len());
            x.progress.add(ny1 as u64);
            fallback
        })
        .flatten()
        .collect();

    // 5. triangles, and the interior vertices of ambiguous cells, by z-slabs of cell rows
    let (edge_positions, edge_normals) = (&*edge_positions, &*edge_normals);
    let mut tris: Vec<[u32; 3]> = try_zeroed(triangles as usize, "triangles")?;
    let slab_triangles = (0..nz).map(|k| (triangle_base[(k + 1) * ny] - triangle_base[k * ny]) as usize);
    let tri_slabs = split_lengths(&mut tris, slab_triangles);
    let slab_interior = (0..nz).map(|k| (interior_base[(k + 1) * ny] - interior_base[k * ny]) as usize);
    let int_pos_slabs = split_lengths(interior_positions, slab_interior.clone());
    let int_nrm_slabs: Vec<&mut [Vec3]> = if x.normals {
        split_lengths(interior_normals, slab_interior.clone())
    } else {
        (0..nz).map(|_| &mut [][..]).collect()
    };
    let interior_fallback: Vec<u32> = tri_slabs
        .into_par_iter()
        .zip(int_pos_slabs)
        .zip(int_nrm_slabs)
        .enumerate()
        .map(|(k, ((out, int_pos), int_nrm))| {
            let mut o = 0usize;
            let mut v = 0usize;
            let mut fallback = Vec::new();
            let first_interior = edge_vertices + interior_base[k * ny];
            for j in 0..ny {
                // the four point rows around the cell row: (j, k), (j + 1, k), (j, k + 1), (j + 1, k + 1)
                let r = around(j, k);
                let (a, b) = cell_span(r.map(|r| &rows[r]), nx);
                if a >= b {
                    continue;
                }
                let base = nx1 * r[0];
                let vb = |row: usize, axis: usize| -> u32 {
                    (vertex_base[row] + rows[row].counts[..axis].iter().map(|&c| c as u64).sum::<u64>()) as u32
                };
                let mut ids = EdgeIds::new(|q, axis| vb(r[q], axis));
                let mut left = column(base, a);
                for i in a..b {
                    let right = column(base, i + 1);
                    let mask = left | (right << 1);
                    left = right;
                    if mask == 0 || mask == 255 {
                        continue;
                    }
                    let case = cell_case(mask, || corner_values(base, i));
                    let enabled = src.cell_enabled([i, j, k]);
                    // edge vertex ids 0..12, then the cell's interior vertices
                    let mut id = ids.next(case.crossed);
                    if enabled {
                        for (n, w) in case.interior.iter().enumerate() {
                            id[12 + n] = (first_interior + v as u64) as u32;
                            let (p, nrm) = place_interior(
                                w,
                                edge_positions,
                                edge_normals,
                                |e| id[e],
                                x.normals,
                                |q| src.interior_normal(q),
                            );
                            int_pos[v] = p;
                            if x.normals {
                                int_nrm[v] = nrm.unwrap_or_else(|| {
                                    fallback.push(id[12 + n]);
                                    Vec3::X
                                });
                            }
                            v += 1;
                        }
                        for t in case.triangles {
                            out[o] = t.map(|e| id[e as usize]);
                            o += 1;
                        }
                    }
                }
                debug_assert!(ids.x_passed().iter().zip(r).all(|(&c, row)| c == rows[row].counts[0]));
            }
            debug_assert_eq!(o, out.len());
            debug_assert_eq!(v, int_pos.len());
            x.progress.add(ny as u64);
            fallback
        })
        .flatten()
        .collect();
    fallback.extend(interior_fallback);

    let mut mesh = Mesh { positions, triangles: tris, normals };
    if !fallback.is_empty() {
        fix_normals(&mut mesh, &fallback);
    }
    x.progress.finish();
    Ok(mesh)
}

/// The vertex ids of the 12 edges of each cell along a cell row, for drivers that number a point
/// row's vertices x-edges first, then y-, then z-edges, each by x: the first id of each kind on the
/// four point rows around the cell row, and running counts of the crossed edges already passed.
/// Cells must be visited by increasing x; cells with no crossed edge may be skipped (they pass none).
pub(crate) struct EdgeIds {
    /// The first x-edge vertex of point rows (j, k), (j + 1, k), (j, k + 1), (j + 1, k + 1).
    x: [u32; 4],
    /// The first y-edge vertex of rows (j, k) and (j, k + 1); the first z-edge vertex of rows
    /// (j, k) and (j + 1, k).
    y: [u32; 2],
    z: [u32; 2],
    /// Crossed edges passed so far on each of those.
    cx: [u32; 4],
    cy: [u32; 2],
    cz: [u32; 2],
}

impl EdgeIds {
    /// The numbering of a cell row whose four point rows start their x-, y- and z-edge vertices at
    /// `first(row, axis)` (row 0..4 as in [`EdgeIds::x`]).
    #[inline]
    pub(crate) fn new(first: impl Fn(usize, usize) -> u32) -> Self {
        Self {
            x: std::array::from_fn(|q| first(q, 0)),
            y: [first(0, 1), first(2, 1)],
            z: [first(0, 2), first(1, 2)],
            cx: [0; 4],
            cy: [0; 2],
            cz: [0; 2],
        }
    }

    /// The ids of the next cell's edges (0..12, in the table's edge order; the rest zero, for the
    /// cell's interior vertices) given its crossed-edge mask, and moves past it.
    #[inline]
    pub(crate) fn next(&mut self, crossed: u16) -> [u32; 16] {
        let cr = crossed as u32;
        let bit = |e: u32| (cr >> e) & 1;
        let mut id = [0u32; 16];
        for (e, ((slot, &first), passed)) in id.iter_mut().zip(&self.x).zip(&mut self.cx).enumerate() {
            *slot = first + *passed;
            *passed += bit(e as u32);
        }
        id[4] = self.y[0] + self.cy[0];
        id[5] = id[4] + bit(4);
        id[6] = self.y[1] + self.cy[1];
        id[7] = id[6] + bit(6);
        id[8] = self.z[0] + self.cz[0];
        id[9] = id[8] + bit(8);
        id[10] = self.z[1] + self.cz[1];
        id[11] = id[10] + bit(10);
        self.cy[0] += bit(4);
        self.cy[1] += bit(6);
        self.cz[0] += bit(8);
        self.cz[1] += bit(10);
        id
    }

    /// The crossed x-edges passed on each of the four point rows (all of them, after the row).
    pub(crate) fn x_passed(&self) -> [u32; 4] {
        self.cx
    }
}

/// Gives the vertices whose source normal failed the area-weighted average of their triangles'
/// normals, keeping the provisional edge direction where that is zero too.
pub(crate) fn fix_normals(mesh: &mut Mesh, which: &[u32]) {
    let mut slot = vec![u32::MAX; mesh.positions.len()];
    for (s, &v) in which.iter().enumerate() {
        slot[v as usize] = s as u32;
    }
    let mut sum = vec![DVec3::ZERO; which.len()];
    for t in &mesh.triangles {
        if t.iter().all(|&v| slot[v as usize] == u32::MAX) {
            continue;
        }
        let [a, b, c] = t.map(|v| mesh.positions[v as usize].as_dvec3());
        let n = (b - a).cross(c - a);
        for &v in t {
            if slot[v as usize] != u32::MAX {
                sum[slot[v as usize] as usize] += n;
            }
        }
    }
    for (s, &v) in which.iter().enumerate() {
        if let Some(n) = sum[s].try_normalize() {
            mesh.normals[v as usize] = n.as_vec3();
        }
    }
}

/// Converts φ to the stored f32: NaN stays NaN (and is refused), infinities and values beyond
/// f32's range become ±f32::MAX.
#[inline]
pub(crate) fn to_f32(v: f64) -> f32 {
    if v.is_nan() { f32::NAN } else { v.clamp(-(f32::MAX as f64), f32::MAX as f64) as f32 }
}

/// The vertex at fraction `t` along the lattice edge from point `p` in the +`axis` direction of
/// the lattice with lowest point `min` and cell size `h` (a grid's `bounds.min` and
/// `cell_size()`, so that the point is [`GridSpec::point`]'s), and, if `normal`, the field's unit
/// gradient there (zero where the gradient vanishes): shared by every polygonizer of fields on
/// the lattice, so that they agree to the bit. With `refine`, `t` is first refined on the field
/// toward the root along the edge ([`refine_root`]), the bracket's sign at t = 0 being
/// `inside_at_0` (the sampled sign of `p`, so the refined vertex stays on its edge's sign change).
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn field_vertex(
    field: &Field,
    min: DVec3,
    h: DVec3,
    p: [usize; 3],
    axis: usize,
    t: f64,
    normal: bool,
    refine: Option<&Refinement>,
    inside_at_0: bool,
) -> (Vec3, Vec3) {
    let start = min + h * DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
    let t = match refine {
        None => t,
        Some(r) => {
            let length = h[axis];
            let eval = |s: f64| {
                let mut q = start;
                q[axis] += s * length;
                let (v, g) = field.value_and_gradient(q);
                (v, g[axis] * length)
            };
            refine_root(eval, t, inside_at_0, length, r)
        }
    };
    let mut q = start;
    q[axis] += t * h[axis];
    let n = if normal {
        let g = field.value_and_gradient(q).1;
        g.try_normalize().map_or(Vec3::ZERO, |g| g.as_vec3())
    } else {
        Vec3::ZERO
    };
    (q.as_vec3(), n)
}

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
    if let Some(idx) = values.par_iter().position_first(|v| v.is_nan()) {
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
/// ([`crate::decider`]). With `options.refine`, every edge vertex is moved onto the field's
/// surface along its edge, to the refinement's tolerance ([`crate::Refinement`]); the triangles
/// stay the same (interior vertices follow their cell's refined edge vertices).
///
/// Refuses an invalid grid, an invalid refinement, a grid whose memory ([`estimate_memory`], then
/// the exact count) exceeds `options.max_bytes`, and a field that is NaN at a lattice point
/// (naming the point).
///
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
    field.prepare();
    let (values, rows) = sample_field(field, grid, options, &reporter)?;
    let src = FieldSource { field, grid, h: grid.cell_size(), values: &values, refine: options.refine };
    let held = (values.len() as u64) * SAMPLE_BYTES;
    extract(
        &src,
        rows,
        &Extract { n, normals: options.normals, max_bytes: options.max_bytes, held_bytes: held, progress: &reporter },
    )
}

/// Meshes the isosurface `value = level` of a sampled volume, like scikit-image's
/// `measure.marching_cubes(volume, level, spacing=spacing)` with `gradient_direction="descent"`.
///
/// The volume is meshed by the engine of [`marching_cubes_volume_ext`] (with its default options
/// and this level; a level outside the data's range gives an empty mesh).
///
/// `values` is the volume in C order (numpy C-contiguous): `values[(i · dims[1] + j) · dims[2] + k]`,
/// k fastest; sample (i, j, k) sits at `origin + (i, j, k) · spacing`. The object is where
/// `value ≥ level`; triangles and normals face the decreasing values (outward for a density that
/// is high inside). Normals come from central differences, interpolated along the edge.
/// Infinite values are allowed (treated as very large); NaN is refused with the index of the
/// first NaN in memory order.
pub fn marching_cubes_volume(
    values: &[f32],
    dims: [usize; 3],
    level: f32,
    spacing: [f32; 3],
    origin: [f32; 3],
) -> Result<Mesh, PolygonizeError> {
    marching_cubes_volume_with(values, dims, level, spacing, origin, &MeshOptions::default())
}

/// [`marching_cubes_volume`] with options (normals or not, the memory limit).
pub fn marching_cubes_volume_with(
    values: &[f32],
    dims: [usize; 3],
    level: f32,
    spacing: [f32; 3],
    origin: [f32; 3],
    options: &MeshOptions,
) -> Result<Mesh, PolygonizeError> {
    if !level.is_finite() {
        return Err(PolygonizeError::BadParameter {
            name: "level",
            value: level.to_string(),
            expected: "a finite number",
        });
    }
    let opts = VolumeOptions {
        level: Some(level as f64),
        spacing,
        origin,
        normals: if options.normals { VolumeNormals::Gradient } else { VolumeNormals::None },
        max_bytes: options.max_bytes,
        ..VolumeOptions::default()
    };
    // a level outside the data's range is allowed here: it meshes to nothing
    crate::volume::mesh_checked(values, dims, &opts, false).map(|out| out.mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every one of the 256 cases, alone in a 2 × 2 × 2 lattice (one cell) padded to 4 × 4 × 4 with
    /// outside values, meshes to a closed, outward surface (the padding closes it).
    #[test]
    fn every_case_in_a_padded_block_is_closed_and_outward() {
        for case in 0..=255u32 {
            let dims = [4usize, 4, 4];
            let mut v = vec![-1.0f32; 64]; // volume: value −1 < level 0 is outside
            for c in 0..8 {
                if case >> c & 1 == 1 {
                    let (x, y, z) = (1 + (c & 1), 1 + ((c >> 1) & 1), 1 + ((c >> 2) & 1));
                    v[(x * 4 + y) * 4 + z] = 1.0;
                }
            }
            let mesh = marching_cubes_volume(&v, dims, 0.0, [1.0; 3], [0.0; 3]).unwrap();
            assert_eq!(mesh.is_empty(), case == 0, "case {case}");
            let r = mesh.edge_report();
            assert!(r.is_watertight(), "case {case}: {r:?}");
            assert!(mesh.is_manifold(), "case {case}");
            if case != 0 {
                assert!(mesh.volume() > 0.0, "case {case}: volume {}", mesh.volume());
            }
        }
    }

    /// Every pair of face-adjacent cells, each in any case that agrees on the shared face (16 face
    /// patterns × 16 × 16 other corners, on each axis), padded with outside: closed and manifold.
    /// Mesh edges are only ever shared between cells that share a face, so this covers every way
    /// two cells' triangulations can conflict (for instance by both choosing the same diagonal).
    #[test]
    fn every_pair_of_adjacent_cells_meshes_closed() {
        for axis in 0..3 {
            let mut dims = [4usize, 4, 4];
            dims[axis] = 5;
            for bits in 0..(1u32 << 12) {
                // the 3 × 2 × 2 points of the two cells, numbered with `axis` running 0..3
                let mut v = vec![-1.0f32; dims.iter().product()];
                for p in 0..12 {
                    if bits >> p & 1 == 1 {
                        let (s, u, w) = (p % 3, (p / 3) % 2, p / 6);
                        let ijk = match axis {
                            0 => [1 + s, 1 + u, 1 + w],
                            1 => [1 + u, 1 + s, 1 + w],
                            _ => [1 + u, 1 + w, 1 + s],
                        };
                        v[(ijk[0] * dims[1] + ijk[1]) * dims[2] + ijk[2]] = 1.0;
                    }
                }
                let mesh = marching_cubes_volume(&v, dims, 0.0, [1.0; 3], [0.0; 3]).unwrap();
                let r = mesh.edge_report();
                assert!(r.is_watertight(), "axis {axis}, corners {bits:012b}: {r:?}");
                assert!(mesh.is_manifold(), "axis {axis}, corners {bits:012b}");
            }
        }
    }

    /// A small deterministic generator (xorshift), uniform in [0, 1).
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> f32 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            ((self.0 >> 11) as f64 / (1u64 << 53) as f64) as f32
        }
    }

    /// A volume of `n`³ random values (density: inside where value ≥ 0) inside a layer of outside
    /// values, in C order.
    fn random_volume(rng: &mut Rng, n: usize) -> (Vec<f32>, [usize; 3]) {
        let d = n + 2;
        let mut v = vec![-1.0f32; d * d * d];
        for i in 1..=n {
            for j in 1..=n {
                for k in 1..=n {
                    v[(i * d + j) * d + k] = rng.next() * 2.0 - 1.0;
                }
            }
        }
        (v, [d; 3])
    }

    /// Random volumes are full of ambiguous faces and tunnels: their meshes are closed and
    /// manifold, and every cell has exactly the triangles and interior vertices
    /// [`crate::cell_triangles`] gives it.
    #[test]
    fn random_volumes_mesh_closed_with_the_cell_api_triangles() {
        let mut rng = Rng(2024);
        let (mut tubes, mut interior) = (0, 0);
        for round in 0..24 {
            let (v, dims) = random_volume(&mut rng, 5);
            let mesh = marching_cubes_volume(&v, dims, 0.0, [1.0; 3], [0.0; 3]).unwrap();
            let r = mesh.edge_report();
            assert!(r.is_watertight() && r.inconsistent == 0, "round {round}: {r:?}");
            assert!(mesh.is_manifold(), "round {round}");
            assert!(mesh.volume() > 0.0, "round {round}");
            // the same count cell by cell through the public API (φ = level − value)
            let d = dims[0];
            let (mut triangles, mut vertices) = (0, 0u64);
            for i in 0..d - 1 {
                for j in 0..d - 1 {
                    for k in 0..d - 1 {
                        // lattice corner (x, y, z) is array index (z, y, x) here
                        let phi: [f32; 8] = std::array::from_fn(|c| {
                            let (x, y, z) = (k + (c & 1), j + ((c >> 1) & 1), i + ((c >> 2) & 1));
                            -v[(z * d + y) * d + x]
                        });
                        let cell = crate::cell_triangles(&phi, 0.0).unwrap();
                        triangles += cell.triangles.len();
                        vertices += cell.interior.len() as u64;
                        tubes += cell.tube.is_some() as usize;
                        interior += cell.interior.len();
                    }
                }
            }
            let crossed = (0..v.len())
                .flat_map(|p| {
                    let (i, j, k) = (p / (d * d), (p / d) % d, p % d);
                    [(i + 1 < d).then(|| p + d * d), (j + 1 < d).then(|| p + d), (k + 1 < d).then(|| p + 1)]
                        .into_iter()
                        .flatten()
                        .map(move |q| (p, q))
                })
                .filter(|&(p, q)| (v[p] >= 0.0) != (v[q] >= 0.0))
                .count() as u64;
            assert_eq!(mesh.triangle_count(), triangles, "round {round}");
            assert_eq!(mesh.vertex_count() as u64, crossed + vertices, "round {round}");
        }
        assert!(tubes > 0 && interior > 0, "{tubes} tubes, {interior} interior vertices");
    }

    /// One cell whose tunnel needs interior vertices (MC33 10.1.2): the dense driver places them
    /// where [`crate::CellTriangulation::interior_position`] says and emits the API's triangles.
    #[test]
    fn the_dense_driver_and_the_cell_api_agree_on_a_tunnel() {
        // corners 2, 3 and 4, 5 inside; the faces x = 0 and x = 1 keep them apart (0.1 < 0.25), the
        // plane x = ½ joins them (0.55² > 0.25): the tunnel of two opposite edges
        let phi: [f32; 8] = [0.5, 0.5, -1.0, -0.1, -0.1, -1.0, 0.5, 0.5];
        let cell = crate::cell_triangles(&phi, 0.0).unwrap();
        assert!(cell.tube.is_some() && !cell.interior.is_empty());
        // as a 2 × 2 × 2 volume: lattice corner (x, y, z) at array index (z, y, x), value −φ
        let v: Vec<f32> = (0..8)
            .map(|a| {
                let (i, j, k) = (a >> 2, (a >> 1) & 1, a & 1);
                -phi[k | (j << 1) | (i << 2)]
            })
            .collect();
        let mesh = marching_cubes_volume_with(
            &v,
            [2, 2, 2],
            0.0,
            [1.0; 3],
            [0.0; 3],
            &MeshOptions::default().with_normals(false),
        )
        .unwrap();
        assert_eq!(mesh.triangle_count(), cell.triangles.len());
        // the API's vertices in world coordinates (x and z swap)
        let edge: [[f32; 3]; 12] = std::array::from_fn(|e| {
            let [a, b] = crate::table::EDGES[e].map(usize::from);
            let t = if (cell.crossed >> e) & 1 == 1 { phi[a] / (phi[a] - phi[b]) } else { 0.0 };
            let p: [f32; 3] = std::array::from_fn(|d| {
                let (ca, cb) = (crate::table::CORNERS[a][d] as f32, crate::table::CORNERS[b][d] as f32);
                ca + t * (cb - ca)
            });
            p
        });
        let world = |p: [f32; 3]| Vec3::new(p[2], p[1], p[0]);
        let vertex = |i: u8| {
            if i < 12 { world(edge[i as usize]) } else { world(cell.interior_position(i as usize - 12, &edge)) }
        };
        for t in cell.triangles {
            // the reflection reverses the order
            let expected = [vertex(t[0]), vertex(t[2]), vertex(t[1])];
            let found = mesh.triangles.iter().any(|m| {
                let p = m.map(|i| mesh.positions[i as usize]);
                (0..3).any(|r| (0..3).all(|k| p[(k + r) % 3].distance(expected[k]) < 1e-6))
            });
            assert!(found, "triangle {t:?} at {expected:?}");
        }
    }

    #[test]
    fn split_lengths_cuts_in_order() {
        let mut v = [1, 2, 3, 4, 5, 6];
        let parts = split_lengths(&mut v, [2usize, 0, 3, 1].into_iter());
        assert_eq!(parts.iter().map(|p| p.len()).collect::<Vec<_>>(), vec![2, 0, 3, 1]);
        assert_eq!(parts[2], &[3, 4, 5]);
    }
}
