//! The dense marching cubes core over any [`Source`] of lattice values: passes 2 to 5 of the
//! [parent module](super).

use crate::PolygonizeError;
use crate::buffers::{prefix_sums, split_lengths, split_vertex_slabs, try_zeroed};
use crate::cell::{cell_case, place_interior, row_masks};
use crate::edge_ids::EdgeIds;
use crate::grid::{bookkeeping_bytes, check_mesh_bytes};
use crate::normals::fix_normals;
use crate::progress::Reporter;
use glam::Vec3;
use isotrace_mesh::Mesh;
use rayon::prelude::*;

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

/// The lattice as the passes read it: the source's values, the inside test (φ ≤ 0) and the strides.
struct Lattice<'a, S> {
    src: &'a S,
    /// Points per axis, and points per z-slice.
    n: [usize; 3],
    slice: usize,
}

impl<S: Source> Lattice<'_, S> {
    #[inline(always)]
    fn inside(&self, idx: usize) -> bool {
        self.src.phi(idx) <= 0.0
    }

    /// φ at the eight corners of the cell whose lowest corner is `base + i`, in corner order.
    #[inline]
    fn corner_values(&self, base: usize, i: usize) -> [f32; 8] {
        let (nx1, slice) = (self.n[0], self.slice);
        std::array::from_fn(|c| self.src.phi(base + i + (c & 1) + nx1 * ((c >> 1) & 1) + slice * (c >> 2)))
    }

    /// The inside bits of the four corners at x = i of the cell row whose first point is `base`,
    /// at the corner-index positions 0, 2, 4, 6.
    #[inline(always)]
    fn column(&self, base: usize, i: usize) -> usize {
        let (nx1, slice) = (self.n[0], self.slice);
        (self.inside(base + i) as usize)
            | (self.inside(base + nx1 + i) as usize) << 2
            | (self.inside(base + slice + i) as usize) << 4
            | (self.inside(base + slice + nx1 + i) as usize) << 6
    }

    /// The four point rows around cell row (j, k): (j, k), (j + 1, k), (j, k + 1), (j + 1, k + 1).
    #[inline(always)]
    fn around(&self, j: usize, k: usize) -> [usize; 4] {
        let ny1 = self.n[1];
        let r0 = j + ny1 * k;
        [r0, r0 + 1, r0 + ny1, r0 + ny1 + 1]
    }

    /// The crossed edges from the points `a..b` of the row starting at flat index `base` to the
    /// points `step` further on (a y- or z-edge), in order of x.
    #[inline(always)]
    fn crossed_between(&self, base: usize, step: usize, (a, b): (usize, usize)) -> impl Iterator<Item = usize> + '_ {
        (a..b).filter(move |&i| self.inside(base + i) != self.inside(base + step + i))
    }
}

/// The first vertex of each point row, each cell row's first triangle and first interior vertex
/// (pass 3), with a total at the end of each.
struct Offsets {
    vertex: Vec<u64>,
    triangle: Vec<u64>,
    interior: Vec<u64>,
}

impl Offsets {
    /// The prefix sums of the rows' edge counts and the cell rows' (triangles, interior vertices).
    fn new(rows: &[Row], cell_rows: &[(u64, u64)]) -> Result<Self, PolygonizeError> {
        let vertex = prefix_sums(rows.iter().map(|c| c.counts.iter().map(|&v| v as u64).sum::<u64>()), rows.len())?;
        let triangle = prefix_sums(cell_rows.iter().map(|c| c.0), cell_rows.len())?;
        let interior = prefix_sums(cell_rows.iter().map(|c| c.1), cell_rows.len())?;
        Ok(Self { vertex, triangle, interior })
    }

    /// Every edge vertex; the interior vertices of ambiguous cells are numbered after them.
    fn edge_vertices(&self) -> u64 {
        *self.vertex.last().expect("a total")
    }

    fn interior_vertices(&self) -> u64 {
        *self.interior.last().expect("a total")
    }

    fn triangles(&self) -> u64 {
        *self.triangle.last().expect("a total")
    }

    /// The lengths of the parts of `sums` that the z-slabs of `rows` rows each cover, `slabs` of them.
    fn slab_lengths(sums: &[u64], rows: usize, slabs: usize) -> impl Iterator<Item = usize> + Clone + '_ {
        (0..slabs).map(move |k| (sums[(k + 1) * rows] - sums[k * rows]) as usize)
    }
}

/// The marching cubes core over any [`Source`]; `rows` holds every point row's x-edge scan
/// ([`Row::scan`]), in order (j fastest, then k).
pub(crate) fn extract<S: Source>(src: &S, mut rows: Vec<Row>, x: &Extract<'_>) -> Result<Mesh, PolygonizeError> {
    let lattice = Lattice { src, n: x.n, slice: x.n[0] * x.n[1] };
    debug_assert_eq!(rows.len(), x.n[1] * x.n[2]);
    // 2. counting
    count_pair_edges(&lattice, &mut rows);
    let cell_rows = count_cells(&lattice, &rows)?;
    // 3. prefix sums
    let offsets = Offsets::new(&rows, &cell_rows)?;
    drop(cell_rows);
    let vertices = offsets.edge_vertices() + offsets.interior_vertices();
    let triangles = offsets.triangles();
    if vertices > u32::MAX as u64 {
        return Err(PolygonizeError::TooManyVertices { vertices });
    }
    let cells = x.n.map(|n| n - 1);
    let bookkeeping = x.held_bytes.saturating_add(bookkeeping_bytes(x.n));
    check_mesh_bytes(cells, bookkeeping, vertices, triangles, x.normals, x.max_bytes)?;

    let mut positions: Vec<Vec3> = try_zeroed(vertices as usize, "vertex positions")?;
    let mut normals: Vec<Vec3> = if x.normals { try_zeroed(vertices as usize, "vertex normals")? } else { Vec::new() };
    let ev = offsets.edge_vertices() as usize;
    let (edge_positions, interior_positions) = positions.split_at_mut(ev);
    let (edge_normals, interior_normals) = normals.split_at_mut(if x.normals { ev } else { 0 });
    // 4. vertices
    let mut fallback = emit_edge_vertices(&lattice, &rows, &offsets, x, edge_positions, edge_normals);
    // 5. triangles, and the interior vertices of ambiguous cells
    let (edge_positions, edge_normals) = (&*edge_positions, &*edge_normals);
    let mut tris: Vec<[u32; 3]> = try_zeroed(triangles as usize, "triangles")?;
    let interior = Interior { positions: interior_positions, normals: interior_normals, edge_positions, edge_normals };
    fallback.extend(emit_triangles(&lattice, &rows, &offsets, x, &mut tris, interior));

    let mut mesh = Mesh { positions, triangles: tris, normals };
    if !fallback.is_empty() {
        fix_normals(&mut mesh, &fallback);
    }
    x.progress.finish();
    Ok(mesh)
}

/// Pass 2a: the crossed y- and z-edges of every point row, within the spans that the rows' x-edge
/// scans leave possible.
fn count_pair_edges<S: Source>(lattice: &Lattice<'_, S>, rows: &mut [Row]) {
    let [nx1, ny1, nz1] = lattice.n;
    let (ny, nz) = (ny1 - 1, nz1 - 1);
    let scanned = rows.to_vec();
    rows.par_chunks_mut(ny1).enumerate().for_each(|(k, slab)| {
        for (j, row) in slab.iter_mut().enumerate() {
            let r = j + ny1 * k;
            let base = nx1 * r;
            if j < ny {
                let span = pair_span(&scanned[r], &scanned[r + 1], nx1);
                row.counts[1] = lattice.crossed_between(base, nx1, span).count() as u32;
            }
            if k < nz {
                let span = pair_span(&scanned[r], &scanned[r + ny1], nx1);
                row.counts[2] = lattice.crossed_between(base, lattice.slice, span).count() as u32;
            }
        }
    });
}

/// Pass 2b: the triangles and interior vertices of every cell row's cells.
fn count_cells<S: Source>(lattice: &Lattice<'_, S>, rows: &[Row]) -> Result<Vec<(u64, u64)>, PolygonizeError> {
    let [nx1, ny1, nz1] = lattice.n;
    let (nx, ny, nz) = (nx1 - 1, ny1 - 1, nz1 - 1);
    let mut cell_rows: Vec<(u64, u64)> = try_zeroed(ny * nz, "row counts")?;
    cell_rows.par_chunks_mut(ny).enumerate().for_each(|(k, slab)| {
        for (j, out) in slab.iter_mut().enumerate() {
            let r = lattice.around(j, k);
            let (a, b) = cell_span(r.map(|r| &rows[r]), nx);
            if a >= b {
                continue;
            }
            let base = nx1 * r[0];
            let (mut count, mut interior) = (0u64, 0u64);
            for (i, mask) in row_masks(a, b, |i| lattice.column(base, i)) {
                if lattice.src.cell_enabled([i, j, k]) {
                    let case = cell_case(mask, || lattice.corner_values(base, i));
                    count += case.triangles.len() as u64;
                    interior += case.interior.len() as u64;
                }
            }
            *out = (count, interior);
        }
    });
    Ok(cell_rows)
}

/// Pass 4: every crossed edge's vertex, by z-slabs of point rows (each row's x-, then y-, then
/// z-edges, each in order of x); returns the vertices whose normal is provisional.
fn emit_edge_vertices<S: Source>(
    lattice: &Lattice<'_, S>,
    rows: &[Row],
    offsets: &Offsets,
    x: &Extract<'_>,
    positions: &mut [Vec3],
    normals: &mut [Vec3],
) -> Vec<u32> {
    let [nx1, ny1, nz1] = lattice.n;
    let src = lattice.src;
    let slab_vertices = Offsets::slab_lengths(&offsets.vertex, ny1, nz1);
    let slabs = split_vertex_slabs(positions, normals, x.normals, slab_vertices);
    slabs
        .into_par_iter()
        .enumerate()
        .map(|(k, (pos, nrm))| {
            let first = offsets.vertex[k * ny1];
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
                        if lattice.inside(base + i) != lattice.inside(base + i + 1) {
                            emit([i, j, k], 0, base + i, base + i + 1);
                        }
                    }
                }
                if row.counts[1] > 0 {
                    for i in lattice.crossed_between(base, nx1, pair_span(row, &rows[r + 1], nx1)) {
                        emit([i, j, k], 1, base + i, base + nx1 + i);
                    }
                }
                if row.counts[2] > 0 {
                    let slice = lattice.slice;
                    for i in lattice.crossed_between(base, slice, pair_span(row, &rows[r + ny1], nx1)) {
                        emit([i, j, k], 2, base + i, base + slice + i);
                    }
                }
            }
            debug_assert_eq!(o, pos.len());
            x.progress.add(ny1 as u64);
            fallback
        })
        .flatten()
        .collect()
}

/// Where pass 5 writes the interior vertices of ambiguous cells, and the edge vertices it reads.
struct Interior<'a> {
    positions: &'a mut [Vec3],
    normals: &'a mut [Vec3],
    edge_positions: &'a [Vec3],
    edge_normals: &'a [Vec3],
}

/// Pass 5: the triangles, and the interior vertices of ambiguous cells, by z-slabs of cell rows;
/// returns the interior vertices whose normal is provisional.
fn emit_triangles<S: Source>(
    lattice: &Lattice<'_, S>,
    rows: &[Row],
    offsets: &Offsets,
    x: &Extract<'_>,
    tris: &mut [[u32; 3]],
    interior: Interior<'_>,
) -> Vec<u32> {
    let [nx1, ny1, nz1] = lattice.n;
    let (nx, ny, nz) = (nx1 - 1, ny1 - 1, nz1 - 1);
    let src = lattice.src;
    let (edge_positions, edge_normals) = (interior.edge_positions, interior.edge_normals);
    let tri_slabs = split_lengths(tris, Offsets::slab_lengths(&offsets.triangle, ny, nz));
    let slab_interior = Offsets::slab_lengths(&offsets.interior, ny, nz);
    let int_slabs = split_vertex_slabs(interior.positions, interior.normals, x.normals, slab_interior);
    tri_slabs
        .into_par_iter()
        .zip(int_slabs)
        .enumerate()
        .map(|(k, (out, (int_pos, int_nrm)))| {
            let mut o = 0usize;
            let mut v = 0usize;
            let mut fallback = Vec::new();
            let first_interior = offsets.edge_vertices() + offsets.interior[k * ny];
            for j in 0..ny {
                let r = lattice.around(j, k);
                let (a, b) = cell_span(r.map(|r| &rows[r]), nx);
                if a >= b {
                    continue;
                }
                let base = nx1 * r[0];
                let vb = |row: usize, axis: usize| -> u32 {
                    (offsets.vertex[row] + rows[row].counts[..axis].iter().map(|&c| c as u64).sum::<u64>()) as u32
                };
                let mut ids = EdgeIds::new(|q, axis| vb(r[q], axis));
                for (i, mask) in row_masks(a, b, |i| lattice.column(base, i)) {
                    if mask == 0 || mask == 255 {
                        continue;
                    }
                    let case = cell_case(mask, || lattice.corner_values(base, i));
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
        .collect()
}
