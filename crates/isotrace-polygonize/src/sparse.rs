//! Marching cubes (Lorensen and Cline 1987) over a sparse set of lattice cells: the back end of
//! continuation ([`crate::continuation`]). (The adaptive octree, [`crate::octree`], meshes its
//! leaves brick by brick with dense per-brick tables instead, but by the same per-cell rules.)
//!
//! Given the lattice of a [`GridSpec`] and a list of cells, the mesher
//! 1. evaluates the field once per distinct corner ([`PointCache`], keyed by lattice point: a
//!    direct table for lattices of up to 2²¹ points, a hash map beyond, as the cells are sparse;
//!    evaluated in parallel once the batch is large),
//! 2. turns each cell into triangles through the same per-cell function as the dense driver
//!    (`cell_case`), giving every crossed lattice edge one vertex, found through the sample at the
//!    edge's lower end (three slots per sample, one per axis: no hashing of edges),
//! 3. places each vertex by the same linear interpolation t = φ₀ / (φ₀ − φ₁) of the same f32
//!    samples (refined on the field as the dense driver refines it when asked), with the same
//!    analytic normals, as the dense driver; an ambiguous cell's interior vertices (MC33 tunnels)
//!    are the same weighted means of its edge vertices as the dense driver's (`place_interior`).
//!
//! So on the same cells the mesh is the dense one, vertex for vertex (only the numbering of
//! vertices and the order of triangles differ): every property of the dense mesh (closed where the
//! cells cover the surface, manifold, outward) carries over. A corner is inside when its f32 φ ≤ 0.

use crate::cell::{cell_case, place_interior};
use crate::field_vertex::{field_vertex, to_f32};
use crate::lattice_map::{MAX_COORD, PointIndex};
use crate::normals::fix_normals;
use crate::table::{CORNERS, InteriorVertex};
use crate::{GridSpec, PolygonizeError, Refinement};
use glam::{DVec3, Vec3};
use isotrace_field::Field;
use isotrace_mesh::Mesh;
use rayon::prelude::*;

/// Below this many points a batch is evaluated on the calling thread (a parallel split costs more
/// than it saves).
const PARALLEL_MIN_POINTS: usize = 2048;
/// The largest block the mesher takes, in cells a side.
pub(crate) const MAX_BLOCK: u32 = 4;
/// Points per parallel task.
const CHUNK: usize = 512;

/// Refuses grids whose lattice indices do not fit the packed keys of the sparse methods.
pub(crate) fn check_grid(grid: &GridSpec) -> Result<(), PolygonizeError> {
    grid.validate()?;
    if let Some(&c) = grid.cells.iter().find(|&&c| c > MAX_COORD as usize) {
        return Err(PolygonizeError::BadParameter {
            name: "cells per axis",
            value: c.to_string(),
            expected: "at most 1048575 (2²⁰ − 1) for the octree and continuation",
        });
    }
    Ok(())
}

/// φ at lattice points, each evaluated once: points are first requested (given an index), then
/// evaluated together by [`PointCache::flush`].
#[derive(Debug, Default)]
pub(crate) struct PointCache {
    map: PointIndex,
    values: Vec<f32>,
    /// The points of `values[evaluated..]`, not yet evaluated.
    pending: Vec<[u32; 3]>,
    evaluated: usize,
}

impl PointCache {
    /// Forgets every point and prepares for the lattice of `grid`, keeping the memory.
    pub(crate) fn clear(&mut self, grid: &GridSpec) {
        self.map.reset(grid.samples());
        self.values.clear();
        self.pending.clear();
        self.evaluated = 0;
    }

    /// The number of distinct points requested (the field evaluations, once flushed).
    pub(crate) fn len(&self) -> usize {
        self.values.len()
    }

    /// The bytes held.
    pub(crate) fn bytes(&self) -> usize {
        self.map.bytes() + self.values.capacity() * 4 + self.pending.capacity() * 12
    }

    /// The index of lattice point `p`, queuing it for evaluation when new.
    #[inline]
    pub(crate) fn request(&mut self, p: [u32; 3]) -> u32 {
        let next = self.values.len() as u32;
        let (index, new) = self.map.get_or_insert(p, next);
        if new {
            self.values.push(f32::NAN);
            self.pending.push(p);
        }
        index
    }

    /// The f32 φ of a requested and flushed point.
    #[inline(always)]
    pub(crate) fn value(&self, index: u32) -> f32 {
        debug_assert!((index as usize) < self.evaluated);
        self.values[index as usize]
    }

    /// The index of an already requested point.
    #[inline]
    pub(crate) fn index_of(&self, p: [u32; 3]) -> Option<u32> {
        self.map.get(p)
    }

    /// Evaluates every pending point (stored as f32, like the dense driver's samples); refuses NaN.
    pub(crate) fn flush(&mut self, field: &Field, grid: &GridSpec) -> Result<(), PolygonizeError> {
        let start = self.evaluated;
        let out = &mut self.values[start..];
        // the arithmetic of `GridSpec::point`, with the cell size computed once
        let (min, h) = (grid.bounds.min, grid.cell_size());
        let eval = |o: &mut [f32], p: &[[u32; 3]]| {
            for (o, p) in o.iter_mut().zip(p) {
                *o = to_f32(field.value(min + h * DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)));
            }
        };
        if self.pending.len() < PARALLEL_MIN_POINTS || rayon::current_num_threads() == 1 {
            eval(out, &self.pending);
        } else {
            out.par_chunks_mut(CHUNK).zip(self.pending.par_chunks(CHUNK)).for_each(|(o, p)| eval(o, p));
        }
        if let Some(i) = out.iter().position(|v| v.is_nan()) {
            let p = self.pending[i].map(|c| c as usize);
            let position = grid.point(p[0], p[1], p[2]).to_array();
            return Err(PolygonizeError::NonFinite { what: "the field", index: p, position });
        }
        self.evaluated = self.values.len();
        self.pending.clear();
        Ok(())
    }

    /// φ at `p`, evaluating it now if needed.
    pub(crate) fn get(&mut self, field: &Field, grid: &GridSpec, p: [u32; 3]) -> Result<f32, PolygonizeError> {
        let index = self.request(p);
        if !self.pending.is_empty() {
            self.flush(field, grid)?;
        }
        Ok(self.value(index))
    }
}

/// A crossed edge waiting for its vertex: the point indices of its ends, its lower end and axis.
#[derive(Clone, Copy, Debug)]
struct PendingVertex {
    /// An edge vertex's end samples; an interior vertex's index in `SparseMesher::interior`.
    ends: [u32; 2],
    point: [u32; 3],
    /// The edge's axis, or [`INTERIOR`].
    axis: u8,
}

/// The `axis` of a pending interior vertex.
const INTERIOR: u8 = 3;

/// What the mesher counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct MeshCounts {
    /// Cells classified by their corners.
    pub(crate) cells: u64,
    /// Cells whose corners are not all of one sign.
    pub(crate) surface_cells: u64,
}

/// The sparse marching cubes mesher, reusable from mesh to mesh without allocating.
#[derive(Debug, Default)]
pub(crate) struct SparseMesher {
    /// The corner samples (callers may fill it before [`SparseMesher::mesh`]).
    pub(crate) points: PointCache,
    /// Each block's (block + 1)³ point indices, x fastest (`u32::MAX` beyond the grid).
    block_points: Vec<u32>,
    /// The vertex of the edge from sample `i` along `axis` at `3 i + axis` (`u32::MAX`: none yet).
    edge_vertex: Vec<u32>,
    vertices: Vec<PendingVertex>,
    /// The interior vertices of ambiguous cells: vertex index, weights, the cell's edge vertex ids.
    interior: Vec<(u32, &'static InteriorVertex, [u32; 12])>,
    /// Each vertex's position, normal and whether its normal needs the fallback.
    placed: Vec<(Vec3, Vec3, bool)>,
    fallback: Vec<u32>,
}

impl SparseMesher {
    /// Forgets the samples and prepares for the lattice of `grid`, keeping the memory.
    pub(crate) fn clear(&mut self, grid: &GridSpec) {
        self.points.clear(grid);
    }

    /// The bytes held.
    pub(crate) fn bytes(&self) -> usize {
        self.points.bytes()
            + self.block_points.capacity() * 4
            + self.edge_vertex.capacity() * 4
            + self.vertices.capacity() * 24
    }

    /// Meshes the blocks of `block`³ lattice cells of `grid` whose lowest cells are `blocks`
    /// (each block once, the blocks disjoint, clipped to the grid; `block` 1 for single cells)
    /// into `out`, replacing its contents. Cells are meshed block by block, x fastest within a
    /// block, and vertices numbered in order of first use. `max_bytes` bounds the memory of the
    /// samples, the bookkeeping and the mesh.
    pub(crate) fn mesh(
        &mut self,
        field: &Field,
        grid: &GridSpec,
        blocks: &[[u32; 3]],
        block: u32,
        normals: bool,
        refine: Option<&Refinement>,
        max_bytes: u64,
        out: &mut Mesh,
    ) -> Result<MeshCounts, PolygonizeError> {
        assert!((1..=MAX_BLOCK).contains(&block), "blocks of 1 to {MAX_BLOCK} cells a side");
        out.positions.clear();
        out.normals.clear();
        out.triangles.clear();
        let too_large = |bytes: u64| PolygonizeError::TooLarge { cells: grid.cells, bytes, limit: max_bytes };
        let cells = grid.cells.map(|c| c as u32);

        // 1. the blocks' lattice points, each distinct one evaluated once
        self.request_block_points(blocks, block, cells);
        if self.bytes() as u64 > max_bytes {
            return Err(too_large(self.bytes() as u64));
        }
        self.points.flush(field, grid)?;

        // 2. triangles, one vertex per crossed edge (numbered in order of first use)
        let counts = self.triangulate(blocks, block, cells, &mut out.triangles);
        if self.vertices.len() as u64 > u32::MAX as u64 {
            return Err(PolygonizeError::TooManyVertices { vertices: self.vertices.len() as u64 });
        }
        let mesh_bytes = self.vertices.len() as u64 * if normals { 24 } else { 12 } + out.triangles.len() as u64 * 12;
        if self.bytes() as u64 + mesh_bytes > max_bytes {
            return Err(too_large(self.bytes() as u64 + mesh_bytes));
        }

        // 3. vertices: the dense driver's interpolation and normals
        self.place_vertices(field, grid, normals, refine, out);
        Ok(counts)
    }

    /// Requests the lattice points of every block, keeping each block's point indices in
    /// `block_points` (`u32::MAX` beyond the grid of `cells` cells).
    fn request_block_points(&mut self, blocks: &[[u32; 3]], block: u32, cells: [u32; 3]) {
        let side = block as usize + 1;
        let per_block = side * side * side;
        self.block_points.clear();
        self.block_points.reserve(blocks.len() * per_block);
        for &o in blocks {
            for z in 0..=block {
                for y in 0..=block {
                    for x in 0..=block {
                        let p = [o[0] + x, o[1] + y, o[2] + z];
                        let inside_grid = p[0] <= cells[0] && p[1] <= cells[1] && p[2] <= cells[2];
                        self.block_points.push(if inside_grid { self.points.request(p) } else { u32::MAX });
                    }
                }
            }
        }
    }

    /// Appends the triangles of the blocks' cells to `triangles`, giving each crossed edge one
    /// pending vertex (and each ambiguous cell its interior ones), in order of first use.
    fn triangulate(
        &mut self,
        blocks: &[[u32; 3]],
        block: u32,
        cells: [u32; 3],
        triangles: &mut Vec<[u32; 3]>,
    ) -> MeshCounts {
        let side = block as usize + 1;
        let per_block = side * side * side;
        self.edge_vertex.clear();
        self.edge_vertex.resize(3 * self.points.len(), u32::MAX);
        self.vertices.clear();
        self.interior.clear();
        let mut counts = MeshCounts::default();
        // corner k of a block's cell, as an offset in the block's points
        let corner_offset: [usize; 8] = std::array::from_fn(|k| {
            let d = CORNERS[k].map(usize::from);
            d[0] + side * (d[1] + side * d[2])
        });
        for (o, local) in blocks.iter().zip(self.block_points.chunks_exact(per_block)) {
            // the inside flags of the block's points (beyond the grid: outside, and never read)
            let mut inside = [0u8; (MAX_BLOCK as usize + 1).pow(3)];
            let mut count = 0usize;
            for (flag, &i) in inside.iter_mut().zip(local) {
                *flag = (i != u32::MAX && self.points.value(i) <= 0.0) as u8;
                count += *flag as usize;
            }
            let in_grid = |x: u32, y: u32, z: u32| o[0] + x < cells[0] && o[1] + y < cells[1] && o[2] + z < cells[2];
            if count == 0 || count == per_block {
                // one sign throughout: no cell of the block holds the surface
                counts.cells += (0..block)
                    .flat_map(|z| (0..block).flat_map(move |y| (0..block).map(move |x| (x, y, z))))
                    .filter(|&(x, y, z)| in_grid(x, y, z))
                    .count() as u64;
                continue;
            }
            for z in 0..block {
                for y in 0..block {
                    for x in 0..block {
                        if !in_grid(x, y, z) {
                            continue;
                        }
                        counts.cells += 1;
                        let base = x as usize + side * (y as usize + side * z as usize);
                        let mask = (0..8).fold(0usize, |m, k| m | (inside[base + corner_offset[k]] as usize) << k);
                        if mask == 0 || mask == 255 {
                            continue;
                        }
                        let cell = [o[0] + x, o[1] + y, o[2] + z];
                        let corners = corner_offset.map(|k| local[base + k]);
                        let values = corners.map(|i| self.points.value(i));
                        counts.surface_cells += 1;
                        let case = cell_case(mask, || values);
                        let mut id = [0u32; 16];
                        for edge in case.crossed_edges() {
                            let ([a, b], axis) = (edge.ends, edge.axis);
                            // the edge's vertex, found through its lower end's sample: no hashing
                            let slot = &mut self.edge_vertex[corners[a] as usize * 3 + axis];
                            if *slot == u32::MAX {
                                *slot = self.vertices.len() as u32;
                                self.vertices.push(PendingVertex {
                                    ends: [corners[a], corners[b]],
                                    point: edge.point(cell),
                                    axis: axis as u8,
                                });
                            }
                            id[edge.edge] = *slot;
                        }
                        for (n, w) in case.interior.iter().enumerate() {
                            let v = self.vertices.len() as u32;
                            id[12 + n] = v;
                            let edges: [u32; 12] = std::array::from_fn(|e| id[e]);
                            self.vertices.push(PendingVertex {
                                ends: [self.interior.len() as u32, 0],
                                point: cell,
                                axis: INTERIOR,
                            });
                            self.interior.push((v, w, edges));
                        }
                        for t in case.triangles {
                            triangles.push(t.map(|e| id[e as usize]));
                        }
                    }
                }
            }
        }
        counts
    }

    /// Places the pending vertices into `out` (positions, and normals when `normals`), edge
    /// vertices by the dense driver's interpolation of the samples and interior ones as the weighted
    /// means of their cells' edge vertices, settling the provisional normals.
    fn place_vertices(
        &mut self,
        field: &Field,
        grid: &GridSpec,
        normals: bool,
        refine: Option<&Refinement>,
        out: &mut Mesh,
    ) {
        let h = grid.cell_size();
        let n = self.vertices.len();
        let points = &self.points;
        let place = |v: &PendingVertex| {
            if v.axis == INTERIOR {
                // placed below, from its cell's edge vertices
                return (Vec3::ZERO, Vec3::ZERO, false);
            }
            let (fa, fb) = (points.value(v.ends[0]) as f64, points.value(v.ends[1]) as f64);
            let t = fa / (fa - fb);
            let p = v.point.map(|c| c as usize);
            let (position, normal) =
                field_vertex(field, grid.bounds.min, h, p, v.axis as usize, t, normals, refine, fa <= 0.0);
            // where the gradient vanishes: provisionally along the edge, from its inside end out
            let fallback = (normals && normal == Vec3::ZERO).then(|| {
                let d = Vec3::AXES[v.axis as usize];
                if fa <= 0.0 { d } else { -d }
            });
            (position, fallback.unwrap_or(normal), fallback.is_some())
        };
        self.fallback.clear();
        out.positions.reserve(n);
        if normals {
            out.normals.reserve(n);
        }
        let mut keep = |i: usize, (position, normal, failed): (Vec3, Vec3, bool)| {
            out.positions.push(position);
            if normals {
                out.normals.push(normal);
            }
            if failed {
                self.fallback.push(i as u32);
            }
        };
        if n < PARALLEL_MIN_POINTS / 2 || rayon::current_num_threads() == 1 {
            for (i, v) in self.vertices.iter().enumerate() {
                keep(i, place(v));
            }
        } else {
            self.vertices.par_iter().with_min_len(CHUNK).map(place).collect_into_vec(&mut self.placed);
            for (i, &placed) in self.placed.iter().enumerate() {
                keep(i, placed);
            }
        }
        // interior vertices: the dense driver's weighted means of the (provisional) edge vertices
        for &(v, w, edges) in &self.interior {
            let (position, normal) = place_interior(
                w,
                &out.positions,
                &out.normals,
                |e| edges[e],
                normals,
                |q| field.gradient(q.as_dvec3()).try_normalize().map(|g| g.as_vec3()),
            );
            out.positions[v as usize] = position;
            if normals {
                out.normals[v as usize] = normal.unwrap_or_else(|| {
                    self.fallback.push(v);
                    Vec3::X
                });
            }
        }
        if !self.fallback.is_empty() {
            fix_normals(out, &self.fallback);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use isotrace_field::{Blobby, Kernel};
    use isotrace_geom::{Aabb, Point3};
    use isotrace_mesh::check_closed_outward;

    fn field() -> Field {
        let mut blobs = Blobby::new(0.5);
        blobs.add_ball(Point3::new(0.1, 0.0, -0.1), 1.0, 1.0, Kernel::SoftObject);
        blobs.add_segment(Point3::new(-0.4, 0.3, 0.0), Point3::new(0.5, -0.2, 0.2), 0.5, 1.0, Kernel::Cubic);
        Field::from(blobs)
    }

    /// Every cell of a 7 × 5 × 6 grid, as single cells and as blocks of 2 and 4 (clipped at the
    /// grid's far faces): the same triangles at the same positions, in the same count of samples.
    #[test]
    fn blocks_of_any_size_mesh_like_single_cells() {
        let field = field();
        let grid = GridSpec::new(Aabb::around(Point3::ZERO, 0.8), [7, 5, 6]);
        let mut reference: Option<(Vec<[[u32; 3]; 3]>, usize)> = None;
        for block in [1u32, 2, 4] {
            let blocks: Vec<[u32; 3]> = (0..6)
                .step_by(block as usize)
                .flat_map(|k| {
                    (0..5)
                        .step_by(block as usize)
                        .flat_map(move |j| (0..7).step_by(block as usize).map(move |i| [i, j, k]))
                })
                .collect();
            let mut mesher = SparseMesher::default();
            mesher.clear(&grid);
            let mut mesh = Mesh::default();
            let counts = mesher.mesh(&field, &grid, &blocks, block, true, None, u64::MAX, &mut mesh).unwrap();
            assert_eq!(counts.cells, 7 * 5 * 6, "block {block}");
            assert_eq!(mesher.points.len(), 8 * 6 * 7, "block {block}");
            check_closed_outward(&mesh).unwrap_or_else(|e| panic!("block {block}: {e}"));
            let mut triangles: Vec<[[u32; 3]; 3]> = mesh
                .triangles
                .iter()
                .map(|t| {
                    let c = t.map(|v| mesh.positions[v as usize].to_array().map(f32::to_bits));
                    let first = (0..3).min_by_key(|&i| c[i]).unwrap();
                    [c[first], c[(first + 1) % 3], c[(first + 2) % 3]]
                })
                .collect();
            triangles.sort_unstable();
            match &reference {
                None => reference = Some((triangles, mesh.vertex_count())),
                Some((t, v)) => assert!(*t == triangles && *v == mesh.vertex_count(), "block {block}"),
            }
        }
    }

    #[test]
    fn the_cache_evaluates_each_point_once_and_reports_nan() {
        let field = field();
        let grid = GridSpec::new(Aabb::around(Point3::ZERO, 1.0), [4, 4, 4]);
        let mut cache = PointCache::default();
        cache.clear(&grid);
        let a = cache.request([1, 2, 3]);
        assert_eq!(cache.request([1, 2, 3]), a);
        cache.request([0, 0, 0]);
        cache.flush(&field, &grid).unwrap();
        assert_eq!(cache.len(), 2);
        assert_eq!(cache.value(a), to_f32(field.value(grid.point(1, 2, 3))));
        assert_eq!(cache.get(&field, &grid, [1, 2, 3]).unwrap(), cache.value(a));
        assert_eq!(cache.index_of([4, 4, 4]), None);
        let nan = Field::shape(isotrace_field::Shape::Sphere { radius: f64::NAN });
        cache.clear(&grid);
        let e = cache.get(&nan, &grid, [4, 0, 2]).unwrap_err();
        assert_eq!(e, PolygonizeError::NonFinite { what: "the field", index: [4, 0, 2], position: [1.0, -1.0, 0.0] });
    }
}
