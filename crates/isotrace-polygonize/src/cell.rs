//! One cell of the marching cubes lattice turned into triangles: the single place where every
//! polygonizer on the lattice (dense fields and volumes, octree, continuation) gets a cell's
//! triangulation and places its interior vertices, so that they all give the same mesh.

use crate::decider::{HOT, interior_point, triangulate_case};
use crate::table::{CORNERS, EDGES, InteriorVertex};
use glam::Vec3;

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

/// A crossed edge of a cell: its number in the table's edge order, its two corners (the lower end
/// first) and its axis.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CrossedEdge {
    pub(crate) edge: usize,
    pub(crate) ends: [usize; 2],
    pub(crate) axis: usize,
}

impl CrossedEdge {
    /// The lattice point of the edge's lower end, in the cell whose lowest point is `cell`.
    #[inline(always)]
    pub(crate) fn point(&self, cell: [u32; 3]) -> [u32; 3] {
        let d = CORNERS[self.ends[0]];
        [cell[0] + d[0] as u32, cell[1] + d[1] as u32, cell[2] + d[2] as u32]
    }
}

impl CellCase {
    /// The crossed edges of the cell, in increasing order.
    #[inline(always)]
    pub(crate) fn crossed_edges(&self) -> impl Iterator<Item = CrossedEdge> + use<> {
        let mut crossed = self.crossed;
        std::iter::from_fn(move || {
            if crossed == 0 {
                return None;
            }
            let edge = crossed.trailing_zeros() as usize;
            crossed &= crossed - 1;
            Some(CrossedEdge { edge, ends: EDGES[edge].map(usize::from), axis: edge / 4 })
        })
    }
}

/// The corner masks of the cells `a..b` of a cell row, as (x, mask), from `column(i)`: the inside
/// bits of the row's four corners at x = i, at the corner-index positions 0, 2, 4, 6 (so that a
/// cell's mask is `column(i) | column(i + 1) << 1`). Each column is read once.
#[inline(always)]
pub(crate) fn row_masks(a: usize, b: usize, column: impl Fn(usize) -> usize) -> impl Iterator<Item = (usize, usize)> {
    let mut left = if a < b { column(a) } else { 0 };
    (a..b).map(move |i| {
        let right = column(i + 1);
        let mask = left | (right << 1);
        left = right;
        (i, mask)
    })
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
