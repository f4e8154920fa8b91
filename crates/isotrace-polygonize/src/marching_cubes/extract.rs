//! The dense marching cubes core over any [`Source`] of lattice values: passes 2 to 5 of the
//! [parent module](super).

use crate::PolygonizeError;
use crate::buffers::{split_lengths, try_zeroed};
use crate::cell::{cell_case, place_interior};
use crate::edge_ids::EdgeIds;
use crate::grid::{TRIANGLE_BYTES, VERTEX_BYTES, bookkeeping_bytes};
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
