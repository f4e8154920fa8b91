//! Joining the volume engine's slabs into one mesh (see the [engine](super::engine)).

use super::engine::{Engine, FOREIGN, ID_FLAGS, INTERIOR, Output};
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
    // the top cell layer of each slab added into the next slab's first-plane vertices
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
    let edge_offset: Vec<u64> = std::iter::once(0)
        .chain(slabs.iter().scan(0u64, |acc, s| {
            *acc += s.positions.len() as u64;
            Some(*acc)
        }))
        .collect();
    let edge_total = *edge_offset.last().expect("one slab at least");
    let int_offset: Vec<u64> = std::iter::once(edge_total)
        .chain(slabs.iter().scan(edge_total, |acc, s| {
            *acc += s.int_positions.len() as u64;
            Some(*acc)
        }))
        .collect();
    let vertices = *int_offset.last().expect("one slab at least");
    let tri_offset: Vec<usize> = std::iter::once(0)
        .chain(slabs.iter().scan(0usize, |acc, s| {
            *acc += s.triangles.len();
            Some(*acc)
        }))
        .collect();
    let triangles = *tri_offset.last().expect("one slab at least");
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
    let ev = edge_total as usize;
    let edge_lengths: Vec<usize> = slabs.iter().map(|s| s.positions.len()).collect();
    let int_lengths: Vec<usize> = slabs.iter().map(|s| s.int_positions.len()).collect();
    let k = slabs.len();
    let (pos_e, pos_i) = split_two(&mut positions, true, ev, &edge_lengths, &int_lengths, k);
    let (nrm_e, nrm_i) = split_two(&mut nrm, normals, ev, &edge_lengths, &int_lengths, k);
    let (val_e, val_i) = split_two(&mut values, want.values, ev, &edge_lengths, &int_lengths, k);
    let (code_e, code_i) = split_two(&mut edges, want.edges, ev, &edge_lengths, &int_lengths, k);
    let tri_pieces = split_lengths(&mut tris, slabs.iter().map(|s| s.triangles.len()));
    struct Dest<'d> {
        pos: (Option<&'d mut [Vec3]>, Option<&'d mut [Vec3]>),
        nrm: (Option<&'d mut [Vec3]>, Option<&'d mut [Vec3]>),
        val: (Option<&'d mut [f32]>, Option<&'d mut [f32]>),
        code: (Option<&'d mut [u64]>, Option<&'d mut [u64]>),
        tris: &'d mut [[u32; 3]],
    }
    let mut dests: Vec<Dest<'_>> = Vec::with_capacity(slabs.len());
    let mut iters = (
        pos_e.into_iter().zip(pos_i),
        nrm_e.into_iter().zip(nrm_i),
        val_e.into_iter().zip(val_i),
        code_e.into_iter().zip(code_i),
        tri_pieces.into_iter(),
    );
    for _ in 0..slabs.len() {
        dests.push(Dest {
            pos: iters.0.next().expect("one a slab"),
            nrm: iters.1.next().expect("one a slab"),
            val: iters.2.next().expect("one a slab"),
            code: iters.3.next().expect("one a slab"),
            tris: iters.4.next().expect("one a slab"),
        });
    }
    let count = slabs.len();
    let bad: Vec<u32> = slabs
        .into_par_iter()
        .zip(dests)
        .enumerate()
        .map(|(s, (slab, mut d))| {
            // local id → global id
            let (own, next, interior) = (edge_offset[s], edge_offset[(s + 1).min(count)], int_offset[s]);
            let global = |v: u32| -> u32 {
                let local = (v & !ID_FLAGS) as u64;
                (if v & INTERIOR != 0 {
                    interior + local
                } else if v & FOREIGN != 0 {
                    next + local
                } else {
                    own + local
                }) as u32
            };
            if let Some(p) = d.pos.0.as_deref_mut() {
                p.copy_from_slice(&slab.positions);
            }
            if let Some(p) = d.pos.1.as_deref_mut() {
                p.copy_from_slice(&slab.int_positions);
            }
            if let Some(out) = d.nrm.0.as_deref_mut() {
                if want.skimage_normals {
                    for ((o, &sum), &f) in out.iter_mut().zip(&slab.normals).zip(&slab.fallback) {
                        *o = (-sum).try_normalize().unwrap_or_else(|| {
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
            if let Some(out) = d.nrm.1.as_deref_mut() {
                out.copy_from_slice(&slab.int_normals);
            }
            if let Some(out) = d.val.0.as_deref_mut() {
                out.copy_from_slice(&slab.values);
            }
            if let Some(out) = d.val.1.as_deref_mut() {
                out.copy_from_slice(&slab.int_values);
            }
            if let Some(out) = d.code.0.as_deref_mut() {
                out.copy_from_slice(&slab.codes);
            }
            if let Some(out) = d.code.1.as_deref_mut() {
                out.copy_from_slice(&slab.int_codes);
            }
            for (o, t) in d.tris.iter_mut().zip(&slab.triangles) {
                *o = t.map(global);
            }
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
