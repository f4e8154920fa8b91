//! The assembly of the bricks' meshes into one: every brick's vertices numbered after those of the
//! bricks before it, the references to the edges of the bricks above resolved to their vertices,
//! and each brick's part copied into the output in parallel.

use super::brick::{BrickOut, Ctx, FOREIGN};
use crate::PolygonizeError;
use crate::field_vertex::field_vertex;
use crate::lattice_map::{LatticeMap, point_key};
use crate::normals::fix_normals;
use glam::Vec3;
use isotrace_mesh::Mesh;
use rayon::prelude::*;

/// Where each brick's part of the output starts, and what its foreign edges resolve to.
pub(super) struct Layout {
    /// The first vertex and the first triangle of each brick, each list ending with the total.
    vertex_base: Vec<u64>,
    triangle_base: Vec<u64>,
    /// Per brick, the output vertex of each of its [`BrickOut::foreign`] edges.
    resolved: Vec<Vec<u32>>,
    /// The vertices of edges whose owner did not mesh them, after every brick's.
    extra: Extra,
}

/// Vertices the assembly makes itself (their normals when normals are on, and which of those are
/// provisional).
#[derive(Default)]
struct Extra {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    fallback: Vec<u32>,
}

impl Layout {
    /// Numbers the vertices and triangles of `bricks` (of `brick` cells a side) in order, and
    /// resolves every foreign edge through `index` (refilled here: brick origin to brick); refuses
    /// more vertices than the foreign codes can number.
    pub(super) fn new(
        bricks: &[BrickOut],
        brick: u32,
        index: &mut LatticeMap,
        ctx: &Ctx<'_>,
        threads: usize,
    ) -> Result<Self, PolygonizeError> {
        index.clear();
        for (i, b) in bricks.iter().enumerate() {
            index.get_or_insert(point_key(b.origin.map(|c| c / brick)), i as u32);
        }
        let mut vertex_base = Vec::with_capacity(bricks.len() + 1);
        let mut triangle_base = Vec::with_capacity(bricks.len() + 1);
        let (mut v, mut t) = (0u64, 0u64);
        for b in bricks {
            vertex_base.push(v);
            triangle_base.push(t);
            v += b.positions.len() as u64;
            t += b.triangles.len() as u64;
        }
        vertex_base.push(v);
        triangle_base.push(t);
        if v > u32::MAX as u64 / 2 {
            return Err(PolygonizeError::TooManyVertices { vertices: v });
        }
        let mut resolved = resolve_foreign(bricks, brick, index, &vertex_base, threads);
        let extra = unresolved_vertices(bricks, &mut resolved, v, ctx);
        Ok(Self { vertex_base, triangle_base, resolved, extra })
    }

    /// The vertices of the mesh.
    pub(super) fn vertices(&self) -> u64 {
        self.edge_vertices() + self.extra.positions.len() as u64
    }

    /// The vertices of the bricks' edges.
    fn edge_vertices(&self) -> u64 {
        *self.vertex_base.last().expect("a total")
    }

    /// The triangles of the mesh.
    pub(super) fn triangles(&self) -> u64 {
        *self.triangle_base.last().expect("a total")
    }

    /// Writes the mesh of `bricks` into `mesh` (emptied), each brick's part copied (and its
    /// triangles renumbered) in parallel, straight into the output's memory (no zero fill first: a
    /// fresh output is touched once), and settles the provisional normals.
    pub(super) fn write(self, bricks: &[BrickOut], normals: bool, mesh: &mut Mesh) {
        let Layout { vertex_base, triangle_base, resolved, extra } = self;
        gather(&mut mesh.positions, &vertex_base, |b| &bricks[b].positions, |_, &p| p);
        if normals {
            gather(&mut mesh.normals, &vertex_base, |b| &bricks[b].normals, |_, &n| n);
        }
        gather(
            &mut mesh.triangles,
            &triangle_base,
            |b| &bricks[b].triangles,
            |b, t| {
                let base = vertex_base[b] as u32;
                t.map(|c| if c & FOREIGN == 0 { c + base } else { resolved[b][(c & !FOREIGN) as usize] })
            },
        );
        mesh.positions.extend_from_slice(&extra.positions);
        mesh.normals.extend_from_slice(&extra.normals);
        let mut fallback: Vec<u32> = bricks
            .iter()
            .zip(&vertex_base)
            .flat_map(|(b, &base)| b.fallback.iter().map(move |&v| v + base as u32))
            .collect();
        fallback.extend(extra.fallback);
        if !fallback.is_empty() {
            fix_normals(mesh, &fallback);
        }
    }
}

/// The output vertex of every foreign edge of every brick: the vertex its owner published on its
/// lower face, or `u32::MAX` where the owner did not mesh it.
fn resolve_foreign(
    bricks: &[BrickOut],
    brick: u32,
    index: &LatticeMap,
    vertex_base: &[u64],
    threads: usize,
) -> Vec<Vec<u32>> {
    let resolve = |b: &BrickOut| -> Vec<u32> {
        b.foreign
            .iter()
            .map(|f| {
                index
                    .get(point_key(f.owner.map(|c| c / brick)))
                    .and_then(|o| {
                        let face = &bricks[o as usize].face;
                        let i = face.binary_search_by_key(&f.key, |&(k, _)| k).ok()?;
                        Some((vertex_base[o as usize] + face[i].1 as u64) as u32)
                    })
                    .unwrap_or(u32::MAX)
            })
            .collect()
    };
    if bricks.len() > 1 && threads > 1 {
        bricks.par_iter().map(resolve).collect()
    } else {
        bricks.iter().map(resolve).collect()
    }
}

/// Gives the foreign edges whose owner did not mesh them (never with sound bounds: the cells on
/// both sides of a crossed edge are mixed, so no bound discards them) a vertex of their own, once
/// each, numbered from `first`, and records it in `resolved`.
fn unresolved_vertices(bricks: &[BrickOut], resolved: &mut [Vec<u32>], first: u64, ctx: &Ctx<'_>) -> Extra {
    let mut extra = Extra::default();
    let mut seen = LatticeMap::default();
    for (b, r) in bricks.iter().zip(resolved.iter_mut()) {
        for (f, g) in b.foreign.iter().zip(r.iter_mut()) {
            if *g != u32::MAX {
                continue;
            }
            let next = (first + extra.positions.len() as u64) as u32;
            let (id, new) = seen.get_or_insert(f.key, next);
            if new {
                let (fa, fb) = (f.ends[0] as f64, f.ends[1] as f64);
                let p = f.point.map(|c| c as usize);
                let axis = f.axis as usize;
                let (position, normal) = field_vertex(
                    ctx.field,
                    ctx.min,
                    ctx.h,
                    p,
                    axis,
                    fa / (fa - fb),
                    ctx.normals,
                    ctx.refine,
                    fa <= 0.0,
                );
                extra.positions.push(position);
                if ctx.normals {
                    if normal == Vec3::ZERO {
                        let d = Vec3::AXES[axis];
                        extra.normals.push(if fa <= 0.0 { d } else { -d });
                        extra.fallback.push(id);
                    } else {
                        extra.normals.push(normal);
                    }
                }
            }
            *g = id;
        }
    }
    extra
}

/// Fills `out` with the concatenation of the parts `part(0)`, `part(1)`, ... (`starts[b]` the
/// first index of part `b`, `starts` ending with the total), each item `x` of part `b` written as
/// `map(b, x)`. In parallel over the output (each thread finding the parts its range covers) when
/// there are several threads and enough items, written once into the output's memory either way
/// (no zero fill first: a fresh output is touched once, by the thread that writes it).
fn gather<'a, S: Sync + 'a, T: Send>(
    out: &mut Vec<T>,
    starts: &[u64],
    part: impl Fn(usize) -> &'a [S] + Sync,
    map: impl Fn(usize, &S) -> T + Sync,
) {
    let total = starts.last().map_or(0, |&n| n as usize);
    let parts = starts.len().saturating_sub(1);
    if rayon::current_num_threads() == 1 || total < 1 << 16 {
        out.clear();
        out.reserve(total);
        for b in 0..parts {
            out.extend(part(b).iter().map(|x| map(b, x)));
        }
        return;
    }
    (0..total)
        .into_par_iter()
        .with_min_len(1 << 14)
        .map_init(
            || 0usize,
            |b, g| {
                let g64 = g as u64;
                if !(starts[*b] <= g64 && g64 < starts[*b + 1]) {
                    // the part holding g: the last whose start is at most g (empty parts skipped)
                    *b = starts.partition_point(|&s| s <= g64) - 1;
                }
                map(*b, &part(*b)[g - starts[*b] as usize])
            },
        )
        .collect_into_vec(out);
}
