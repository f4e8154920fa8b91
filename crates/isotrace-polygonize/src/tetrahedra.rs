//! Marching tetrahedra (Doi and Koide 1991; the six-tetrahedron split as in Bloomenthal's
//! polygonizer, Graphics Gems IV, 1994): every lattice cube is cut into tetrahedra and each
//! tetrahedron is meshed by one of its 16 sign cases. A tetrahedron's case has no ambiguity
//! (at most one triangle or one quad), so no decider is needed, and the surface is exactly the
//! zero set of the piecewise-linear interpolant of the samples over the tetrahedral mesh.
//!
//! Two decompositions ([`Decomposition`]):
//! - **Six** (`mt6`): each cube is cut into 6 tetrahedra around its main diagonal from corner
//!   (0, 0, 0) to (1, 1, 1), `{0, e_a, e_a + e_b, 1}` for the 6 orders of the axes, the same in
//!   every cube. Every face is cut along its diagonal in the direction (0, 1, 1), (1, 0, 1) or
//!   (1, 1, 0) (never the other one), so neighbours agree.
//! - **Five** (`mt5`): each cube is cut into a central tetrahedron on four pairwise-diagonal
//!   corners and four corner tetrahedra. The central one takes the corners whose lattice
//!   coordinates have an even sum `i + j + k`, so it alternates with the parity of the cube:
//!   every face diagonal joins the two even lattice points of its square, from both sides.
//!
//! The edges of the tetrahedral mesh are the lattice edges, the face diagonals and (six only)
//! the body diagonals. Each is owned by the lattice point at the componentwise minimum of its
//! ends (the lower corner of its segment, square or cube) and one of 7 *slots* (x, y, z, xy, xz,
//! yz, xyz), so an edge's key is its two lattice endpoints, and every crossed edge gets exactly
//! one vertex, shared by every tetrahedron that uses it. The driver follows the marching cubes
//! one ([`crate::marching_cubes()`], in the Flying Edges style): the field is sampled once
//! (tiles proven one-signed by the field's bounds are skipped); per row of points the crossed
//! edges of each slot are counted, prefix sums give each row's first vertex; vertices are
//! emitted by z-slabs in parallel; and a sweep along each row of cells turns each cube edge into
//! its vertex index by running counts, so no hash map and no merging pass are needed.
//!
//! As everywhere in this crate, a lattice point is inside when φ ≤ 0, vertices sit at
//! t = φ₀ / (φ₀ − φ₁) along their edge, triangles face φ > 0 (outward) and normals come from
//! the field's analytic gradient. The mesh is closed wherever the surface stays inside the grid.
//!
//! ```
//! use isotrace_field::{Field, Shape};
//! use isotrace_geom::{Aabb, Point3};
//! use isotrace_polygonize::{marching_tetrahedra, Decomposition, GridSpec, MeshOptions};
//! let sphere = Field::shape(Shape::Sphere { radius: 1.0 });
//! let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.2), 16);
//! for d in [Decomposition::Six, Decomposition::Five] {
//!     let mesh = marching_tetrahedra(&sphere, &grid, d, &MeshOptions::default(), None)?;
//!     assert!(mesh.is_watertight() && mesh.is_manifold());
//!     assert_eq!(mesh.euler_characteristic(), 2);
//!     assert!((mesh.volume() - 4.0 / 3.0 * std::f64::consts::PI).abs() < 0.1);
//! }
//! # Ok::<(), isotrace_polygonize::PolygonizeError>(())
//! ```

use crate::buffers::{prefix_sums, split_lengths, split_vertex_slabs, try_zeroed};
use crate::cell::row_masks;
use crate::grid::{SAMPLE_BYTES, check_mesh_bytes, mesh_allowance};
use crate::marching_cubes::{Row, sample_field};
use crate::normals::fix_normals;
use crate::progress::{Progress, Reporter};
use crate::{GridSpec, MeshOptions, PolygonizeError};
use glam::{DVec3, Vec3};
use isotrace_field::Field;
use isotrace_mesh::Mesh;
use rayon::prelude::*;
use std::sync::LazyLock;

/// How each lattice cube is cut into tetrahedra for [`marching_tetrahedra`]. Both tile space
/// consistently: every cube face is cut along the same diagonal from both sides.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Decomposition {
    /// Six tetrahedra around the main diagonal from corner (0, 0, 0) to (1, 1, 1), the same in
    /// every cube (`mt6`).
    Six,
    /// Five tetrahedra: a central one on four pairwise-diagonal corners, those whose lattice
    /// coordinates have an even sum `i + j + k`, so it alternates from cube to cube, and four
    /// corner ones (`mt5`).
    Five,
}

/// The number of edge slots a lattice point owns: x, y, z, xy, xz, yz, xyz.
const SLOTS: usize = 7;

/// The axes each slot's edge advances along, as a corner mask (bit a = axis a).
const SLOT_MASK: [u8; SLOTS] = [1, 2, 4, 3, 5, 6, 7];

/// The slot of an edge between corners whose bits differ by `mask`.
fn slot_of_mask(mask: u8) -> usize {
    SLOT_MASK.iter().position(|&m| m == mask).expect("a nonzero mask of three bits")
}

/// The corners (as offsets from the owner, in corner bits) that the edge of `slot` joins, for an
/// owner point of parity `odd` (`i + j + k` odd).
#[inline]
fn slot_ends(decomposition: Decomposition, slot: usize, odd: bool) -> [u8; 2] {
    let m = SLOT_MASK[slot];
    if decomposition == Decomposition::Five && odd && m.count_ones() == 2 {
        // the square's even points are its two corners off the owner: owner + e_a and owner + e_b
        let a = m & m.wrapping_neg();
        [a, m ^ a]
    } else {
        [0, m]
    }
}

/// The slots a decomposition uses (five has no body diagonals).
fn slot_count(decomposition: Decomposition) -> usize {
    match decomposition {
        Decomposition::Six => SLOTS,
        Decomposition::Five => SLOTS - 1,
    }
}

/// The edges of a tetrahedron as pairs of its vertices (0..4).
const TET_EDGES: [[usize; 2]; 6] = [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]];

/// The position of cube corner `c`.
fn corner(c: u8) -> DVec3 {
    DVec3::new((c & 1) as f64, ((c >> 1) & 1) as f64, ((c >> 2) & 1) as f64)
}

/// The 16 sign cases of a positively oriented tetrahedron (bit `v` set: vertex `v` inside), as
/// triangles over its edges ([`TET_EDGES`]) whose right-hand normals face the outside vertices.
///
/// One inside or one outside vertex gives one triangle on the three edges around it; two and
/// two give a quad on the four crossed edges, cut into two triangles. The orientation is found
/// on a reference tetrahedron with vertices at edge midpoints; it holds for any positively
/// oriented tetrahedron and any vertex positions on the crossed edges, because the surface
/// within a tetrahedron is the planar zero set of the linear interpolant.
pub(crate) fn tetrahedron_cases() -> [Vec<[u8; 3]>; 16] {
    let v = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
    std::array::from_fn(|case| {
        let inside = |u: usize| (case >> u) & 1 == 1;
        let crossed: Vec<usize> = (0..6).filter(|&e| inside(TET_EDGES[e][0]) != inside(TET_EDGES[e][1])).collect();
        if crossed.is_empty() {
            return Vec::new();
        }
        // a loop: consecutive crossed edges share a vertex of the tetrahedron
        let mut order = vec![crossed[0]];
        while order.len() < crossed.len() {
            let last = TET_EDGES[*order.last().expect("nonempty")];
            let next = crossed
                .iter()
                .copied()
                .find(|e| !order.contains(e) && TET_EDGES[*e].iter().any(|u| last.contains(u)))
                .expect("the crossed edges of a tetrahedron form a loop");
            order.push(next);
        }
        let mid = |e: usize| 0.5 * (v[TET_EDGES[e][0]] + v[TET_EDGES[e][1]]);
        let mean = |want: bool| {
            let pts: Vec<DVec3> = (0..4).filter(|&u| inside(u) == want).map(|u| v[u]).collect();
            pts.iter().sum::<DVec3>() / pts.len() as f64
        };
        let toward_outside = mean(false) - mean(true);
        let normal: DVec3 = (0..order.len()).map(|k| mid(order[k]).cross(mid(order[(k + 1) % order.len()]))).sum();
        if normal.dot(toward_outside) < 0.0 {
            order.reverse();
        }
        (1..order.len() - 1).map(|k| [order[0], order[k], order[k + 1]].map(|e| e as u8)).collect()
    })
}

/// An edge of the tetrahedral mesh inside one cube.
#[derive(Clone, Copy, Debug)]
struct CubeEdge {
    /// Its two corners.
    ends: [u8; 2],
    /// The corner that owns it (the componentwise minimum of its ends).
    owner: u8,
    /// Its slot.
    slot: u8,
    /// For an owner with x = 1: the edge of the same slot owned by the corner at x = 0 of the same
    /// row (its crossing is what separates the two owners' running counts).
    partner: u8,
}

/// Most triangles a cube can produce: two per tetrahedron.
const MAX_TRIANGLES: usize = 12;

/// One cube's decomposition and its 256 cases.
struct Cube {
    /// The tetrahedra, each positively oriented.
    #[cfg_attr(not(test), allow(dead_code, reason = "the tests check the tetrahedra themselves"))]
    tetrahedra: Vec<[u8; 4]>,
    edges: Vec<CubeEdge>,
    /// Per inside mask of the 8 corners: the crossed edges (bit e: `edges[e]`).
    crossed: Vec<u32>,
    /// Per inside mask: the triangles, as indices into `edges`.
    triangles: Vec<([[u8; 3]; MAX_TRIANGLES], u8)>,
}

impl Cube {
    /// The cube of `tetrahedra` (orders fixed here to be positive); `odd` is the cube's parity.
    fn new(mut tetrahedra: Vec<[u8; 4]>, decomposition: Decomposition, odd: bool) -> Cube {
        for t in &mut tetrahedra {
            let [a, b, c, d] = t.map(corner);
            if (b - a).dot((c - a).cross(d - a)) < 0.0 {
                t.swap(2, 3);
            }
        }
        let mut edges: Vec<CubeEdge> = Vec::new();
        let mut index = [[u8::MAX; 8]; 8];
        for t in &tetrahedra {
            for [u, w] in TET_EDGES {
                let (c0, c1) = (t[u].min(t[w]), t[u].max(t[w]));
                if index[c0 as usize][c1 as usize] == u8::MAX {
                    index[c0 as usize][c1 as usize] = edges.len() as u8;
                    index[c1 as usize][c0 as usize] = edges.len() as u8;
                    edges.push(CubeEdge {
                        ends: [c0, c1],
                        owner: c0 & c1,
                        slot: slot_of_mask(c0 ^ c1) as u8,
                        partner: u8::MAX,
                    });
                }
            }
        }
        for e in 0..edges.len() {
            let edge = edges[e];
            // the edge's ends, seen from its owner, are the ones the vertex pass interpolates
            let owner_odd = odd ^ (edge.owner.count_ones() % 2 == 1);
            let mut ends = slot_ends(decomposition, edge.slot as usize, owner_odd).map(|c| c | edge.owner);
            ends.sort_unstable();
            assert_eq!(ends, edge.ends, "a cube edge disagrees with its slot");
            if edge.owner & 1 == 1 {
                let partner = edges
                    .iter()
                    .position(|f| f.owner == edge.owner ^ 1 && f.slot == edge.slot)
                    .expect("every face has a diagonal and every edge a parallel one");
                edges[e].partner = partner as u8;
            }
        }
        let cases = tetrahedron_cases();
        let mut crossed = vec![0u32; 256];
        let mut triangles = vec![([[0u8; 3]; MAX_TRIANGLES], 0u8); 256];
        for mask in 0..256usize {
            let inside = |c: u8| (mask >> c) & 1 == 1;
            for (e, edge) in edges.iter().enumerate() {
                if inside(edge.ends[0]) != inside(edge.ends[1]) {
                    crossed[mask] |= 1 << e;
                }
            }
            let (list, count) = &mut triangles[mask];
            for t in &tetrahedra {
                let case = (0..4).filter(|&v| inside(t[v])).fold(0, |c, v| c | 1 << v);
                for tri in &cases[case] {
                    list[*count as usize] = tri.map(|te| {
                        let [u, w] = TET_EDGES[te as usize];
                        index[t[u] as usize][t[w] as usize]
                    });
                    *count += 1;
                }
            }
        }
        Cube { tetrahedra, edges, crossed, triangles }
    }
}

/// The cube configurations: six; five with an even cube; five with an odd cube.
static CUBES: LazyLock<[Cube; 3]> = LazyLock::new(|| {
    let six = (0..3)
        .flat_map(|a| (0..3).filter(move |&b| b != a).map(move |b| [0, 1 << a, (1 << a) | (1 << b), 7]))
        .collect();
    let five = |odd: bool| {
        let central = |c: u8| (c.count_ones() % 2 == 1) == odd;
        let mut tets = vec![<[u8; 4]>::try_from((0..8).filter(|&c| central(c)).collect::<Vec<u8>>()).expect("four")];
        tets.extend((0..8).filter(|&c| !central(c)).map(|c| [c, c ^ 1, c ^ 2, c ^ 4]));
        Cube::new(tets, Decomposition::Five, odd)
    };
    [Cube::new(six, Decomposition::Six, false), five(false), five(true)]
});

/// The configuration of the cube with lower corner (i, j, k).
#[inline]
fn cube_of(decomposition: Decomposition, i: usize, j: usize, k: usize) -> usize {
    match decomposition {
        Decomposition::Six => 0,
        Decomposition::Five => 1 + ((i + j + k) & 1),
    }
}

/// The owners `a..b` (of `limit`) in a run of rows where an edge spanning these rows and at most
/// one step in x can cross: outside it, every row is constant and, across rows, equal.
fn span(rows: &[&Row], limit: usize) -> (usize, usize) {
    let first = rows[0];
    let a = if rows.iter().all(|r| r.left == first.left) {
        rows.iter().map(|r| r.xl as usize).min().expect("rows")
    } else {
        0
    };
    let b = if rows.iter().all(|r| r.right == first.right) {
        rows.iter().map(|r| r.xr as usize).max().expect("rows")
    } else {
        limit
    };
    let b = b.min(limit);
    (a.min(b), b)
}

/// A lattice and how to turn its crossed edges into vertices.
pub(crate) struct Lattice<'a> {
    /// φ at every lattice point, x fastest; finite.
    pub values: &'a [f32],
    /// Lattice points per axis.
    pub n: [usize; 3],
    /// The world position of lattice point (i, j, k).
    pub point: &'a (dyn Fn([usize; 3]) -> DVec3 + Sync),
    /// The field's gradient at a world position, when normals are wanted.
    pub gradient: Option<&'a (dyn Fn(DVec3) -> DVec3 + Sync)>,
    /// The memory limit, and the bytes already held (the samples).
    pub max_bytes: u64,
    pub held_bytes: u64,
}

impl Lattice<'_> {
    #[inline]
    fn inside(&self, idx: usize) -> bool {
        self.values[idx] <= 0.0
    }

    /// The flat offset of cube corner `c` from a lattice point.
    #[inline]
    fn offset(&self, c: u8) -> usize {
        let [nx1, ny1, _] = self.n;
        (c & 1) as usize + nx1 * ((c >> 1) & 1) as usize + nx1 * ny1 * ((c >> 2) & 1) as usize
    }

    /// Calls `f(i, ends, a, b)` for every crossed edge of `slot` owned by a point of row (j, k),
    /// in order of i, with the edge's corner offsets and flat indices.
    #[inline]
    fn for_each_crossed(
        &self,
        d: Decomposition,
        rows: &[Row],
        j: usize,
        k: usize,
        slot: usize,
        mut f: impl FnMut(usize, [u8; 2], usize, usize),
    ) {
        let [nx1, ny1, nz1] = self.n;
        let m = SLOT_MASK[slot] as usize;
        let (mx, my, mz) = (m & 1, (m >> 1) & 1, (m >> 2) & 1);
        if j + my >= ny1 || k + mz >= nz1 {
            return;
        }
        let r = j + ny1 * k;
        // the rows the edge's square or cube spans: (j, k), then (j + 1, k) and (j, k + 1) as it
        // advances in y and z
        let all = [&rows[r], &rows[r + my], &rows[r + mz * ny1], &rows[r + my + mz * ny1]];
        let (a, b) = span(&all, nx1 - mx);
        let base = nx1 * r;
        for i in a..b {
            let ends = slot_ends(d, slot, (i + j + k) & 1 == 1);
            let (p, q) = (base + i + self.offset(ends[0]), base + i + self.offset(ends[1]));
            if self.inside(p) != self.inside(q) {
                f(i, ends, p, q);
            }
        }
    }

    /// The inside bits of the four corners at x = i of the cell row whose first point is `base`,
    /// at the corner-index positions 0, 2, 4, 6.
    #[inline]
    fn column(&self, base: usize, i: usize) -> usize {
        let (nx1, slice) = (self.n[0], self.n[0] * self.n[1]);
        (self.inside(base + i) as usize)
            | (self.inside(base + nx1 + i) as usize) << 2
            | (self.inside(base + slice + i) as usize) << 4
            | (self.inside(base + slice + nx1 + i) as usize) << 6
    }
}

/// The marching tetrahedra core: counts, prefix sums, vertices and triangles over a sampled
/// lattice whose rows were scanned by [`Row::scan`].
pub(crate) fn extract(
    lattice: &Lattice<'_>,
    d: Decomposition,
    rows: &[Row],
    progress: &Reporter<'_>,
) -> Result<Mesh, PolygonizeError> {
    let [nx1, ny1, nz1] = lattice.n;
    let (nx, ny, nz) = (nx1 - 1, ny1 - 1, nz1 - 1);
    // counting: the crossed edges of each slot of each point row, and each cell row's triangles
    let counts = count_edges(lattice, d, rows)?;
    let cell_rows = count_cells(lattice, d, rows)?;
    // prefix sums
    let vertex_base = prefix_sums(counts.iter().map(|c| c.iter().map(|&v| v as u64).sum::<u64>()), counts.len())?;
    let triangle_base = prefix_sums(cell_rows.iter().copied(), cell_rows.len())?;
    drop(cell_rows);
    let vertices = vertex_base[counts.len()];
    let triangles = triangle_base[ny * nz];
    if vertices > u32::MAX as u64 {
        return Err(PolygonizeError::TooManyVertices { vertices });
    }
    let normals_wanted = lattice.gradient.is_some();
    let held = lattice.held_bytes.saturating_add(bookkeeping_bytes(lattice.n));
    check_mesh_bytes([nx, ny, nz], held, vertices, triangles, normals_wanted, lattice.max_bytes)?;

    // vertices, by z-slabs of point rows: per row, slot by slot, in order of x
    let mut positions: Vec<Vec3> = try_zeroed(vertices as usize, "vertex positions")?;
    let mut normals: Vec<Vec3> =
        if normals_wanted { try_zeroed(vertices as usize, "vertex normals")? } else { Vec::new() };
    let fallback = emit_vertices(lattice, d, rows, &vertex_base, &mut positions, &mut normals, progress);
    // triangles, by z-slabs of cell rows
    let mut tris: Vec<[u32; 3]> = try_zeroed(triangles as usize, "triangles")?;
    let numbering = Numbering { counts: &counts, vertex_base: &vertex_base, triangle_base: &triangle_base };
    emit_triangles(lattice, d, rows, numbering, &mut tris, progress);

    let mut mesh = Mesh { positions, triangles: tris, normals };
    if !fallback.is_empty() {
        fix_normals(&mut mesh, &fallback);
    }
    progress.finish();
    Ok(mesh)
}

/// The four point rows around cell row (j, k) of a lattice of `ny1` points in y.
#[inline(always)]
fn around(ny1: usize, j: usize, k: usize) -> [usize; 4] {
    let r0 = j + ny1 * k;
    [r0, r0 + 1, r0 + ny1, r0 + ny1 + 1]
}

/// The crossed edges of each slot of each point row.
fn count_edges(lattice: &Lattice<'_>, d: Decomposition, rows: &[Row]) -> Result<Vec<[u32; SLOTS]>, PolygonizeError> {
    let [_, ny1, nz1] = lattice.n;
    let slots = slot_count(d);
    let mut counts: Vec<[u32; SLOTS]> = try_zeroed(ny1 * nz1, "row counts")?;
    counts.par_chunks_mut(ny1).enumerate().for_each(|(k, slab)| {
        for (j, c) in slab.iter_mut().enumerate() {
            for (slot, count) in c.iter_mut().enumerate().take(slots) {
                lattice.for_each_crossed(d, rows, j, k, slot, |_, _, _, _| *count += 1);
            }
        }
    });
    Ok(counts)
}

/// The triangles of each cell row.
fn count_cells(lattice: &Lattice<'_>, d: Decomposition, rows: &[Row]) -> Result<Vec<u64>, PolygonizeError> {
    let [nx1, ny1, nz1] = lattice.n;
    let (nx, ny, nz) = (nx1 - 1, ny1 - 1, nz1 - 1);
    let cubes = &*CUBES;
    let mut cell_rows: Vec<u64> = try_zeroed(ny * nz, "row counts")?;
    cell_rows.par_chunks_mut(ny).enumerate().for_each(|(k, slab)| {
        for (j, out) in slab.iter_mut().enumerate() {
            let r = around(ny1, j, k);
            let (a, b) = span(&r.map(|r| &rows[r]), nx);
            let base = nx1 * r[0];
            for (i, mask) in row_masks(a, b, |i| lattice.column(base, i)) {
                *out += cubes[cube_of(d, i, j, k)].triangles[mask].1 as u64;
            }
        }
    });

    Ok(cell_rows)
}

/// Every crossed edge's vertex, by z-slabs of point rows (per row, slot by slot, in order of x),
/// into `positions` and (when the lattice has a gradient) `normals`; returns the vertices whose
/// normal is provisional.
fn emit_vertices(
    lattice: &Lattice<'_>,
    d: Decomposition,
    rows: &[Row],
    vertex_base: &[u64],
    positions: &mut [Vec3],
    normals: &mut [Vec3],
    progress: &Reporter<'_>,
) -> Vec<u32> {
    let [_, ny1, nz1] = lattice.n;
    let slots = slot_count(d);
    let normals_wanted = lattice.gradient.is_some();
    let slab_vertices = (0..nz1).map(|k| (vertex_base[(k + 1) * ny1] - vertex_base[k * ny1]) as usize);
    split_vertex_slabs(positions, normals, normals_wanted, slab_vertices)
        .into_par_iter()
        .enumerate()
        .map(|(k, (pos, nrm))| {
            let first = vertex_base[k * ny1];
            let mut fallback = Vec::new();
            let mut o = 0usize;
            for j in 0..ny1 {
                for slot in 0..slots {
                    lattice.for_each_crossed(d, rows, j, k, slot, |i, ends, a, b| {
                        let (fa, fb) = (lattice.values[a] as f64, lattice.values[b] as f64);
                        let t = fa / (fa - fb);
                        let lattice_point =
                            |c: u8| [i + (c & 1) as usize, j + ((c >> 1) & 1) as usize, k + ((c >> 2) & 1) as usize];
                        let (p0, p1) =
                            ((lattice.point)(lattice_point(ends[0])), (lattice.point)(lattice_point(ends[1])));
                        let q = p0 + t * (p1 - p0);
                        pos[o] = q.as_vec3();
                        if let Some(gradient) = lattice.gradient {
                            match gradient(q).try_normalize() {
                                Some(n) => nrm[o] = n.as_vec3(),
                                None => {
                                    // provisional: along the edge, from its inside end to its outside end
                                    let along = (p1 - p0).normalize_or_zero().as_vec3();
                                    nrm[o] = if fa <= 0.0 { along } else { -along };
                                    fallback.push((first + o as u64) as u32);
                                }
                            }
                        }
                        o += 1;
                    });
                }
            }
            debug_assert_eq!(o, pos.len());
            progress.add(ny1 as u64);
            fallback
        })
        .flatten()
        .collect()
}

/// What numbers the vertices and triangles: each point row's crossed edges per slot, and the
/// prefix sums of the vertices of point rows and of the triangles of cell rows.
struct Numbering<'a> {
    counts: &'a [[u32; SLOTS]],
    vertex_base: &'a [u64],
    triangle_base: &'a [u64],
}

/// The triangles, by z-slabs of cell rows, into `tris`.
fn emit_triangles(
    lattice: &Lattice<'_>,
    d: Decomposition,
    rows: &[Row],
    numbering: Numbering<'_>,
    tris: &mut [[u32; 3]],
    progress: &Reporter<'_>,
) {
    let Numbering { counts, vertex_base, triangle_base } = numbering;
    let [nx1, ny1, nz1] = lattice.n;
    let (nx, ny, nz) = (nx1 - 1, ny1 - 1, nz1 - 1);
    let cubes = &*CUBES;
    let slab_triangles = (0..nz).map(|k| (triangle_base[(k + 1) * ny] - triangle_base[k * ny]) as usize);
    let tri_slabs = split_lengths(tris, slab_triangles);
    tri_slabs.into_par_iter().enumerate().for_each(|(k, out)| {
        let mut o = 0usize;
        for j in 0..ny {
            // the four point rows around the cell row; row q holds the cube corners 2q and 2q + 1
            let r = around(ny1, j, k);
            let (a, b) = span(&r.map(|r| &rows[r]), nx);
            if a >= b {
                continue;
            }
            let mut first = [[0u32; SLOTS]; 4];
            for (q, &row) in r.iter().enumerate() {
                let mut v = vertex_base[row];
                for slot in 0..SLOTS {
                    first[q][slot] = v as u32;
                    v += counts[row][slot] as u64;
                }
            }
            // crossed edges before x = i, per row and slot (none before the span's start: the
            // cells there are uniform, and every edge a cell reads from an owner at x = i lies in
            // the cell at x = i)
            let mut before = [[0u32; SLOTS]; 4];
            let base = nx1 * r[0];
            let mut id = [0u32; 32];
            for (i, mask) in row_masks(a, b, |i| lattice.column(base, i)) {
                if mask == 0 || mask == 255 {
                    continue;
                }
                let cube = &cubes[cube_of(d, i, j, k)];
                let crossed = cube.crossed[mask];
                for (e, edge) in cube.edges.iter().enumerate() {
                    if (crossed >> e) & 1 == 1 {
                        let (q, slot) = ((edge.owner >> 1) as usize, edge.slot as usize);
                        let mut v = first[q][slot] + before[q][slot];
                        if edge.owner & 1 == 1 {
                            v += (crossed >> edge.partner) & 1;
                        }
                        id[e] = v;
                    }
                }
                let (list, count) = &cube.triangles[mask];
                for t in &list[..*count as usize] {
                    out[o] = t.map(|e| id[e as usize]);
                    o += 1;
                }
                for (e, edge) in cube.edges.iter().enumerate() {
                    if edge.owner & 1 == 0 {
                        before[(edge.owner >> 1) as usize][edge.slot as usize] += (crossed >> e) & 1;
                    }
                }
            }
            debug_assert!((0..4).all(|q| before[q][0] == counts[r[q]][0]), "every x-edge of the cell row is counted");
        }
        debug_assert_eq!(o, out.len());
        progress.add(ny as u64);
    });
}

/// Bookkeeping per point row: the marching cubes row scan (24 bytes), the 7 slot counts and a
/// vertex offset; per cell row, a triangle count and offset.
fn bookkeeping_bytes(n: [usize; 3]) -> u64 {
    let rows = (n[1] as u64).saturating_mul(n[2] as u64);
    rows.saturating_mul(24 + 4 * SLOTS as u64 + 8 + 2 * 8)
}

/// The memory [`marching_tetrahedra`] needs for a grid before the surface is counted: the f32
/// samples, the bookkeeping and an allowance for the mesh (tetrahedra make about three times
/// the vertices and triangles of marching cubes; the limit is checked again with the exact
/// counts).
pub fn estimate_tetrahedra_memory(grid: &GridSpec) -> u64 {
    grid.sample_count()
        .saturating_mul(SAMPLE_BYTES)
        .saturating_add(bookkeeping_bytes(grid.samples()))
        .saturating_add(mesh_allowance(grid.cells).saturating_mul(3))
}

/// Meshes the surface φ = 0 of `field` over `grid` by marching tetrahedra with the given
/// decomposition of the cubes: one vertex per crossed edge of the tetrahedral mesh, triangles
/// facing outward (toward φ > 0), unit normals from the field's gradient when
/// `options.normals`. The mesh is watertight, manifold and consistently oriented wherever the
/// surface stays strictly inside the grid's box. It is exactly the zero set of the piecewise-linear
/// interpolant of the samples over the tetrahedra ([`Decomposition`]), so no ambiguity rule is
/// needed; it has about three times the triangles of [`marching_cubes()`](crate::marching_cubes()).
///
/// `progress(done, total)` is called from worker threads; the units are lattice rows:
/// (ny+1)(nz+1) sampled, then as many emitted, then ny·nz rows of cells.
///
/// Refuses an invalid grid, a grid whose memory ([`estimate_tetrahedra_memory`], then the exact
/// count) exceeds `options.max_bytes`, and a field that is NaN at a lattice point.
pub fn marching_tetrahedra(
    field: &Field,
    grid: &GridSpec,
    decomposition: Decomposition,
    options: &MeshOptions,
    progress: Progress<'_>,
) -> Result<Mesh, PolygonizeError> {
    grid.validate()?;
    let estimate = estimate_tetrahedra_memory(grid);
    if estimate > options.max_bytes {
        return Err(PolygonizeError::TooLarge { cells: grid.cells, bytes: estimate, limit: options.max_bytes });
    }
    let n = grid.samples();
    let reporter = Reporter::new(progress, 2 * (n[1] * n[2]) as u64 + (grid.cells[1] * grid.cells[2]) as u64);
    crate::driver::prepare_field(field)?;
    let (values, rows) = sample_field(field, grid, options, &reporter)?;
    let point = |p: [usize; 3]| grid.point(p[0], p[1], p[2]);
    let gradient = |q: DVec3| field.value_and_gradient(q).1;
    let lattice = Lattice {
        values: &values,
        n,
        point: &point,
        gradient: if options.normals { Some(&gradient) } else { None },
        max_bytes: options.max_bytes,
        held_bytes: values.len() as u64 * SAMPLE_BYTES,
    };
    extract(&lattice, decomposition, &rows, &reporter)
}

#[cfg(test)]
mod tests;
