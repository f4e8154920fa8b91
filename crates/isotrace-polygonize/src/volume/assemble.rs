//! Joining the volume engine's slabs into one mesh (see the [engine](super::engine)).

use super::engine::{Engine, FOREIGN, ID_FLAGS, INTERIOR, Output, Want};
use super::slab::Slab;
use crate::PolygonizeError;
use crate::buffers::{split_lengths, zeroed};
use crate::grid::{TRIANGLE_BYTES, VERTEX_BYTES};
use crate::normals::fix_normals;
use glam::Vec3;
use isotrace_mesh::Mesh;
use rayon::prelude::*;

/// Joins the slabs into one mesh: global vertex ids (every slab's edge vertices in slab order,
/// then every slab's interior vertices), the top layers' sums added into the next slab's first
/// plane, scikit-image's normals normalized.
pub(super) fn assemble(eng: &Engine<'_>, mut slabs: Vec<Slab>, max_bytes: u64) -> Result<Output, PolygonizeError> {
    let want = eng.want;
    add_top_layers(&mut slabs);
    let offsets = Offsets::new(&slabs);
    let (vertices, triangles) = (offsets.vertices(), offsets.triangles());
    if vertices > u32::MAX as u64 {
        return Err(PolygonizeError::TooManyVertices { vertices });
    }
    let normals = want.gradient_normals || want.skimage_normals;
    let per_vertex =
        if normals { VERTEX_BYTES } else { VERTEX_BYTES / 2 } + 4 * want.values as u64 + 8 * want.edges as u64;
    // the slabs' buffers and the joined mesh are held together while it is joined
    let needed =
        vertices.saturating_mul(2 * per_vertex).saturating_add((triangles as u64).saturating_mul(2 * TRIANGLE_BYTES));
    if needed > max_bytes {
        let [nx1, ny1, nz1] = eng.n;
        return Err(PolygonizeError::TooLarge { cells: [nz1 - 1, ny1 - 1, nx1 - 1], bytes: needed, limit: max_bytes });
    }
    let vn = vertices as usize;
    let mut positions: Vec<Vec3> = zeroed(vn, "vertex positions")?;
    let mut nrm: Vec<Vec3> = if normals { zeroed(vn, "vertex normals")? } else { Vec::new() };
    let mut values: Vec<f32> = if want.values { zeroed(vn, "vertex values")? } else { Vec::new() };
    let mut edges: Vec<u64> = if want.edges { zeroed(vn, "vertex edges")? } else { Vec::new() };
    let mut tris: Vec<[u32; 3]> = zeroed(triangles, "triangles")?;
    let buffers = Buffers { positions: &mut positions, normals: &mut nrm, values: &mut values, edges: &mut edges };
    let dests = destinations(&slabs, &offsets, buffers, &mut tris, want);
    let bad: Vec<u32> = slabs
        .into_par_iter()
        .zip(dests)
        .enumerate()
        .map(|(s, (slab, d))| {
            let ids = offsets.ids(s);
            let global = |v: u32| ids.global(v);
            d.fill(&slab, want, global);
            slab.bad_normals.iter().map(|&v| global(v)).collect::<Vec<u32>>()
        })
        .flatten()
        .collect();
    let mut mesh = Mesh { positions, triangles: tris, normals: nrm };
    if !bad.is_empty() && want.gradient_normals {
        fix_normals(&mut mesh, &bad);
    }
    Ok(Output { mesh, values, edges })
}

/// Adds the top cell layer of each slab (its sums for the vertices of the next slab's first
/// plane) into the next slab.
fn add_top_layers(slabs: &mut [Slab]) {
    for s in 1..slabs.len() {
        let (done, rest) = slabs.split_at_mut(s);
        let (from, to) = (&mut done[s - 1], &mut rest[0]);
        for (n, add) in to.normals.iter_mut().zip(from.foreign_normals.drain(..)) {
            *n += add;
        }
        for (v, add) in to.values.iter_mut().zip(from.foreign_values.drain(..)) {
            *v = v.max(add);
        }
    }
}

/// Where each slab's vertices and triangles go in the joined mesh: the first edge vertex, the
/// first interior vertex and the first triangle of each slab, each list ending with the total.
struct Offsets {
    edge: Vec<u64>,
    interior: Vec<u64>,
    triangle: Vec<usize>,
}

impl Offsets {
    fn new(slabs: &[Slab]) -> Self {
        let running = |first: u64, len: fn(&Slab) -> usize| -> Vec<u64> {
            std::iter::once(first)
                .chain(slabs.iter().scan(first, move |acc, s| {
                    *acc += len(s) as u64;
                    Some(*acc)
                }))
                .collect()
        };
        let edge = running(0, |s| s.positions.len());
        let interior = running(*edge.last().expect("one slab at least"), |s| s.int_positions.len());
        let triangle = running(0, |s| s.triangles.len()).into_iter().map(|t| t as usize).collect();
        Self { edge, interior, triangle }
    }

    /// Every vertex: the edge vertices, then the interior ones.
    fn vertices(&self) -> u64 {
        *self.interior.last().expect("one slab at least")
    }

    fn edge_vertices(&self) -> usize {
        *self.edge.last().expect("one slab at least") as usize
    }

    fn triangles(&self) -> usize {
        *self.triangle.last().expect("one slab at least")
    }

    /// The numbering of slab `s`'s local vertex ids.
    fn ids(&self, s: usize) -> SlabIds {
        SlabIds { own: self.edge[s], next: self.edge[(s + 1).min(self.edge.len() - 1)], interior: self.interior[s] }
    }
}

/// One slab's local vertex ids made global: the first global id of its own edge vertices, of the
/// next slab's (its foreign ids) and of its interior vertices.
#[derive(Clone, Copy)]
struct SlabIds {
    own: u64,
    next: u64,
    interior: u64,
}

impl SlabIds {
    /// The global id of local id `v`.
    #[inline]
    fn global(self, v: u32) -> u32 {
        let local = (v & !ID_FLAGS) as u64;
        (if v & INTERIOR != 0 {
            self.interior + local
        } else if v & FOREIGN != 0 {
            self.next + local
        } else {
            self.own + local
        }) as u32
    }
}

/// The joined mesh's per-vertex buffers (those not wanted empty).
struct Buffers<'d> {
    positions: &'d mut [Vec3],
    normals: &'d mut [Vec3],
    values: &'d mut [f32],
    edges: &'d mut [u64],
}

/// One slab's pieces of the joined mesh: of each per-vertex buffer, its edge and its interior
/// vertices (`None` when not wanted), and its triangles.
struct Dest<'d> {
    pos: (Option<&'d mut [Vec3]>, Option<&'d mut [Vec3]>),
    nrm: (Option<&'d mut [Vec3]>, Option<&'d mut [Vec3]>),
    val: (Option<&'d mut [f32]>, Option<&'d mut [f32]>),
    code: (Option<&'d mut [u64]>, Option<&'d mut [u64]>),
    tris: &'d mut [[u32; 3]],
}

/// The buffers cut into each slab's [`Dest`].
fn destinations<'d>(
    slabs: &[Slab],
    offsets: &Offsets,
    b: Buffers<'d>,
    tris: &'d mut [[u32; 3]],
    want: Want,
) -> Vec<Dest<'d>> {
    let ev = offsets.edge_vertices();
    let edge_lengths: Vec<usize> = slabs.iter().map(|s| s.positions.len()).collect();
    let int_lengths: Vec<usize> = slabs.iter().map(|s| s.int_positions.len()).collect();
    let k = slabs.len();
    let normals = want.gradient_normals || want.skimage_normals;
    let (pos_e, pos_i) = split_two(b.positions, true, ev, &edge_lengths, &int_lengths, k);
    let (nrm_e, nrm_i) = split_two(b.normals, normals, ev, &edge_lengths, &int_lengths, k);
    let (val_e, val_i) = split_two(b.values, want.values, ev, &edge_lengths, &int_lengths, k);
    let (code_e, code_i) = split_two(b.edges, want.edges, ev, &edge_lengths, &int_lengths, k);
    let tri_pieces = split_lengths(tris, slabs.iter().map(|s| s.triangles.len()));
    let mut iters = (
        pos_e.into_iter().zip(pos_i),
        nrm_e.into_iter().zip(nrm_i),
        val_e.into_iter().zip(val_i),
        code_e.into_iter().zip(code_i),
        tri_pieces.into_iter(),
    );
    (0..k)
        .map(|_| Dest {
            pos: iters.0.next().expect("one a slab"),
            nrm: iters.1.next().expect("one a slab"),
            val: iters.2.next().expect("one a slab"),
            code: iters.3.next().expect("one a slab"),
            tris: iters.4.next().expect("one a slab"),
        })
        .collect()
}

impl Dest<'_> {
    /// Copies `slab` into its pieces, its triangles renumbered by `global`, scikit-image's normal
    /// sums normalized.
    fn fill(mut self, slab: &Slab, want: Want, global: impl Fn(u32) -> u32) {
        copy_into(self.pos.0.as_deref_mut(), &slab.positions);
        copy_into(self.pos.1.as_deref_mut(), &slab.int_positions);
        if let Some(out) = self.nrm.0.as_deref_mut() {
            if want.skimage_normals {
                for ((o, &sum), &f) in out.iter_mut().zip(&slab.normals).zip(&slab.fallback) {
                    // (a finite sum whose square overflows f32 is normalized in f64)
                    *o = (-sum)
                        .try_normalize()
                        .or_else(|| (-sum).as_dvec3().try_normalize().map(|n| n.as_vec3()))
                        .unwrap_or_else(|| {
                            // no gradient: along the edge, toward its lower value
                            let mut e = Vec3::ZERO;
                            e[2 - (f & 3) as usize] = if f & 4 != 0 { 1.0 } else { -1.0 };
                            e
                        });
                }
            } else {
                out.copy_from_slice(&slab.normals);
            }
        }
        copy_into(self.nrm.1.as_deref_mut(), &slab.int_normals);
        copy_into(self.val.0.as_deref_mut(), &slab.values);
        copy_into(self.val.1.as_deref_mut(), &slab.int_values);
        copy_into(self.code.0.as_deref_mut(), &slab.codes);
        copy_into(self.code.1.as_deref_mut(), &slab.int_codes);
        for (o, t) in self.tris.iter_mut().zip(&slab.triangles) {
            *o = t.map(&global);
        }
    }
}

/// `from` copied into `to`, when there is a `to`.
fn copy_into<T: Copy>(to: Option<&mut [T]>, from: &[T]) {
    if let Some(to) = to {
        to.copy_from_slice(from);
    }
}

/// Per slab, its piece of the edge vertices (the first `ev`) and of the interior vertices of
/// `v`, when `on`.
type Pieces<'a, T> = (Vec<Option<&'a mut [T]>>, Vec<Option<&'a mut [T]>>);
fn split_two<'a, T>(
    v: &'a mut [T],
    on: bool,
    ev: usize,
    edge: &[usize],
    interior: &[usize],
    count: usize,
) -> Pieces<'a, T> {
    let (e, i) = v.split_at_mut(if on { ev } else { 0 });
    (pieces_if(on, e, edge.iter().copied(), count), pieces_if(on, i, interior.iter().copied(), count))
}

/// `s` split into pieces of the given lengths when `on`, else `count` times `None`.
fn pieces_if<T>(on: bool, s: &mut [T], lengths: impl Iterator<Item = usize>, count: usize) -> Vec<Option<&mut [T]>> {
    if on { split_lengths(s, lengths).into_iter().map(Some).collect() } else { (0..count).map(|_| None).collect() }
}
