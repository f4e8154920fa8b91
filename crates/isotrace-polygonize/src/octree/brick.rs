//! The octree's meshing, one brick at a time: a brick is an octant of [`Ctx::brick`] lattice cells
//! a side (the octree's subtrees at that level), walked down to its leaves and meshed by one task,
//! with no shared state, so that bricks run in parallel and nothing is hashed per sample.
//!
//! Inside a brick every lattice point has a slot in dense tables of (brick + 1)³ entries, reused
//! from brick to brick by a stamp (a slot is live when its stamp is the brick's): the f32 sample
//! and, per axis, the vertex of the lattice edge that starts there. A leaf (an octant of the leaf
//! size that the field's bounds could not discard) is meshed as soon as the walk reaches it:
//! 1. its lattice points not yet sampled in this brick are evaluated together; for a blobby field
//!    over **the primitives that reach the leaf** (the list handed down the walk, a superset of
//!    those reaching each point, in increasing order: [`isotrace_field::Blobby::sums_over`]), so no
//!    index is searched per point and each value is [`Field::value`]'s to the bit;
//! 2. each of its cells is turned into triangles by the dense driver's `cell_case`, each crossed
//!    edge getting one vertex, placed by the dense driver's interpolation of the same f32 samples
//!    and given the same analytic normal (for a blobby field, again over the leaf's primitives).
//!
//! Edges on a brick's upper faces (x, y or z = brick origin + brick, inside the grid) belong to the
//! neighbouring brick above: the brick records a reference to them ([`Foreign`]) instead of a
//! vertex, and publishes the vertices of its own lower faces ([`BrickOut::face`]), so that the
//! assembly (`assemble`) can give every crossed edge exactly one vertex. Lattice points on
//! a face shared by two bricks are sampled by both (the same value: the evaluation is
//! deterministic), which costs a few percent of the samples.

use super::{List, Walk};
use crate::cell::{cell_case, place_interior};
use crate::field_vertex::{field_vertex, to_f32};
use crate::lattice_map::point_key;
use crate::table::CORNERS;
use crate::{PolygonizeError, Refinement};
use glam::{DVec3, Vec3};
use isotrace_field::{Blobby, Field};

/// Set in a triangle corner of [`BrickOut::triangles`] that refers to `foreign[code & !FOREIGN]`
/// rather than to the brick's own vertex `code`.
pub(crate) const FOREIGN: u32 = 1 << 31;

/// No vertex yet.
const NONE: u32 = u32::MAX;

/// The key of the lattice edge from point `p` along `axis`: unique over the lattice.
#[inline]
pub(crate) fn edge_key(p: [u32; 3], axis: usize) -> u64 {
    point_key(p) << 2 | axis as u64
}

/// What every brick of one polygonization shares.
pub(crate) struct Ctx<'a> {
    /// The field.
    pub(crate) field: &'a Field,
    /// The blobby root, when the walk hands primitive lists down (so leaves evaluate over them).
    pub(crate) blobby: Option<&'a Blobby>,
    /// The lattice's lowest point and cell size, as [`crate::GridSpec::point`] computes them.
    pub(crate) min: DVec3,
    pub(crate) h: DVec3,
    /// Cells per axis.
    pub(crate) cells: [u32; 3],
    /// Cells a side of a brick (a power of two, at least the leaf size).
    pub(crate) brick: u32,
    /// Cells a side of a leaf.
    pub(crate) leaf: u32,
    /// Compute normals.
    pub(crate) normals: bool,
    pub(crate) refine: Option<&'a Refinement>,
}

impl Ctx<'_> {
    /// The position of lattice point `p`.
    #[inline(always)]
    fn point(&self, p: [u32; 3]) -> DVec3 {
        self.min + self.h * DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
    }

    /// The vertex on the edge from `p` along `axis` whose end samples are `fa` (at `p`) and `fb`:
    /// the dense driver's [`field_vertex`], to the bit; for a blobby root without refinement, its
    /// gradient is summed over `ids` (primitives reaching a box that holds the edge). Returns the
    /// position, the normal (provisional, along the edge, where the gradient vanishes) and whether
    /// it is provisional.
    #[inline]
    fn vertex(&self, ids: &[u32], p: [u32; 3], axis: usize, fa: f32, fb: f32) -> (Vec3, Vec3, bool) {
        let (fa, fb) = (fa as f64, fb as f64);
        let t = fa / (fa - fb);
        let (position, normal) = match (self.blobby, self.refine) {
            (Some(b), None) => {
                let mut q = self.point(p);
                q[axis] += t * self.h[axis];
                let n = if self.normals {
                    let g = -b.gradient_over(ids, q);
                    g.try_normalize().map_or(Vec3::ZERO, |g| g.as_vec3())
                } else {
                    Vec3::ZERO
                };
                (q.as_vec3(), n)
            }
            _ => field_vertex(
                self.field,
                self.min,
                self.h,
                p.map(|c| c as usize),
                axis,
                t,
                self.normals,
                self.refine,
                fa <= 0.0,
            ),
        };
        if self.normals && normal == Vec3::ZERO {
            let d = Vec3::AXES[axis];
            (position, if fa <= 0.0 { d } else { -d }, true)
        } else {
            (position, normal, false)
        }
    }
}

/// A crossed edge on a brick's upper face, whose vertex the brick above owns.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Foreign {
    /// [`edge_key`] of the edge.
    pub(crate) key: u64,
    /// The owning brick's origin.
    pub(crate) owner: [u32; 3],
    /// The edge's lower lattice point and axis.
    pub(crate) point: [u32; 3],
    pub(crate) axis: u8,
    /// The samples at its ends.
    pub(crate) ends: [f32; 2],
}

/// What a brick counted.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct BrickCounts {
    /// Octants whose bounds were tested below the brick.
    pub(crate) octants: u64,
    pub(crate) leaves: u64,
    pub(crate) cells: u64,
    pub(crate) surface_cells: u64,
    pub(crate) evaluations: u64,
}

/// One brick's mesh, before assembly: its own vertices, and triangles whose corners are its own
/// vertex indices or [`FOREIGN`] references.
#[derive(Debug, Default)]
pub(crate) struct BrickOut {
    /// The brick's lowest lattice point.
    pub(crate) origin: [u32; 3],
    pub(crate) positions: Vec<Vec3>,
    /// Empty without normals.
    pub(crate) normals: Vec<Vec3>,
    pub(crate) triangles: Vec<[u32; 3]>,
    pub(crate) foreign: Vec<Foreign>,
    /// The brick's vertices on its lower faces (inside the grid), by [`edge_key`], sorted: what
    /// the bricks below refer to.
    pub(crate) face: Vec<(u64, u32)>,
    /// Own vertices whose normal is provisional.
    pub(crate) fallback: Vec<u32>,
    pub(crate) counts: BrickCounts,
    pub(crate) error: Option<PolygonizeError>,
}

impl BrickOut {
    /// The bytes held.
    pub(crate) fn bytes(&self) -> usize {
        (self.positions.capacity() + self.normals.capacity()) * 12
            + self.triangles.capacity() * 12
            + self.foreign.capacity() * std::mem::size_of::<Foreign>()
            + self.face.capacity() * 16
            + self.fallback.capacity() * 4
    }

    fn clear(&mut self, origin: [u32; 3]) {
        self.origin = origin;
        self.positions.clear();
        self.normals.clear();
        self.triangles.clear();
        self.foreign.clear();
        self.face.clear();
        self.fallback.clear();
        self.counts = BrickCounts::default();
        self.error = None;
    }

    /// Frees the memory (after a large mesh, so that a reused octree does not keep it).
    pub(crate) fn release(&mut self) {
        *self = BrickOut::default();
    }
}

/// What a brick's table holds for one lattice point (one cache access for all of it).
#[derive(Clone, Copy, Debug, Default)]
struct Slot {
    /// The brick that sampled the point (the slot is stale unless it is the current one).
    stamp: u32,
    /// The f32 sample.
    value: f32,
    /// The vertex (or foreign code) of the edge from the point along each axis, or `NONE`.
    edges: [u32; 3],
}

/// A brick task's working memory: a dense table of lattice points for one brick, reused.
#[derive(Debug, Default)]
pub(crate) struct Scratch {
    /// Lattice points a side of the table.
    side: usize,
    slots: Vec<Slot>,
    current: u32,
    /// The lists of primitives reaching the octants on the path being walked.
    arena: Vec<u32>,
    /// The points of a leaf being evaluated: slots, positions, values.
    batch_slots: Vec<u32>,
    batch_points: Vec<DVec3>,
    batch_values: Vec<f64>,
}

impl Scratch {
    /// The bytes of the tables for bricks of `brick` cells a side.
    pub(crate) fn bytes_for(brick: u32) -> u64 {
        let side = brick as u64 + 1;
        side * side * side * std::mem::size_of::<Slot>() as u64
    }

    /// Readies the tables for a new brick of `side` points a side.
    fn begin(&mut self, side: usize) {
        if self.side != side {
            let n = side * side * side;
            self.side = side;
            self.slots = vec![Slot::default(); n];
            self.current = 0;
        }
        self.current = self.current.wrapping_add(1);
        if self.current == 0 {
            self.slots.fill(Slot::default());
            self.current = 1;
        }
    }
}

/// Walks the brick at `origin` (its octant already tested; `list` the primitives reaching it)
/// down to its leaves and meshes them into `out` (its contents replaced).
pub(crate) fn mesh_brick(
    walk: &Walk<'_>,
    ctx: &Ctx<'_>,
    origin: [u32; 3],
    list: &[u32],
    s: &mut Scratch,
    out: &mut BrickOut,
) {
    out.clear(origin);
    s.begin(ctx.brick as usize + 1);
    let Scratch { side, slots, current, arena, batch_slots, batch_points, batch_values } = s;
    arena.clear();
    arena.extend_from_slice(list);
    let mut m = BrickMesher {
        walk,
        ctx,
        origin,
        side: *side,
        slots,
        current: *current,
        batch_slots,
        batch_points,
        batch_values,
        out,
    };
    m.descend(origin, ctx.brick, List { start: 0, end: arena.len() }, arena);
    m.out.face.sort_unstable_by_key(|&(key, _)| key);
}

struct BrickMesher<'a, 'w> {
    walk: &'a Walk<'w>,
    ctx: &'a Ctx<'w>,
    origin: [u32; 3],
    side: usize,
    slots: &'a mut Vec<Slot>,
    current: u32,
    batch_slots: &'a mut Vec<u32>,
    batch_points: &'a mut Vec<DVec3>,
    batch_values: &'a mut Vec<f64>,
    out: &'a mut BrickOut,
}

impl BrickMesher<'_, '_> {
    /// The table slot of lattice point `p` (inside the brick's points).
    #[inline(always)]
    fn slot(&self, p: [u32; 3]) -> usize {
        let o = self.origin;
        (p[0] - o[0]) as usize + self.side * ((p[1] - o[1]) as usize + self.side * (p[2] - o[2]) as usize)
    }

    /// The octant of `size` cells at `origin`, already tested, `list` its primitives in `arena`.
    fn descend(&mut self, origin: [u32; 3], size: u32, list: List, arena: &mut Vec<u32>) {
        if self.out.error.is_some() {
            return;
        }
        if size <= self.ctx.leaf {
            self.leaf(origin, &arena[list.start..list.end]);
            return;
        }
        let half = size / 2;
        for c in 0..8 {
            let child = [
                origin[0] + half * (c & 1) as u32,
                origin[1] + half * ((c >> 1) & 1) as u32,
                origin[2] + half * (c >> 2) as u32,
            ];
            if child.iter().zip(&self.ctx.cells).any(|(o, n)| o >= n) {
                continue;
            }
            self.out.counts.octants += self.walk.tests() as u64;
            if half <= self.ctx.leaf && self.walk.tests_leaves_by_taylor(list) {
                if self.walk.leaf_may_cross(child, half, list, arena) {
                    self.leaf(child, &arena[list.start..list.end]);
                }
                continue;
            }
            let start = arena.len();
            if self.walk.may_cross(child, half, list, arena) {
                self.descend(child, half, List { start, end: arena.len() }, arena);
            }
            arena.truncate(start);
        }
    }

    /// Samples and meshes the leaf at `o`; `ids` are the primitives reaching it.
    fn leaf(&mut self, o: [u32; 3], ids: &[u32]) {
        if self.out.error.is_some() {
            // the first NaN is the one reported
            return;
        }
        let ctx = self.ctx;
        self.out.counts.leaves += 1;
        // cells of the leaf per axis, clipped to the grid
        let n = [0, 1, 2].map(|a| (ctx.cells[a] - o[a]).min(ctx.leaf));
        // 1. the leaf's points not sampled yet in this brick
        self.batch_slots.clear();
        self.batch_points.clear();
        for z in 0..=n[2] {
            for y in 0..=n[1] {
                for x in 0..=n[0] {
                    let p = [o[0] + x, o[1] + y, o[2] + z];
                    let i = self.slot(p);
                    if self.slots[i].stamp != self.current {
                        self.slots[i] = Slot { stamp: self.current, value: 0.0, edges: [NONE; 3] };
                        self.batch_slots.push(i as u32);
                        self.batch_points.push(ctx.point(p));
                    }
                }
            }
        }
        if !self.batch_slots.is_empty() {
            self.out.counts.evaluations += self.batch_slots.len() as u64;
            self.batch_values.resize(self.batch_points.len(), 0.0);
            match ctx.blobby {
                Some(b) => {
                    b.sums_over(ids, self.batch_points, self.batch_values);
                    let tau = b.threshold();
                    for (&i, &f) in self.batch_slots.iter().zip(self.batch_values.iter()) {
                        self.slots[i as usize].value = to_f32(tau - f);
                    }
                }
                None => {
                    for (&i, &p) in self.batch_slots.iter().zip(self.batch_points.iter()) {
                        self.slots[i as usize].value = to_f32(ctx.field.value(p));
                    }
                }
            }
            if let Some(k) = self.batch_slots.iter().position(|&i| self.slots[i as usize].value.is_nan()) {
                let (s, side) = (self.batch_slots[k] as usize, self.side);
                let local = [s % side, (s / side) % side, s / (side * side)];
                self.out.error = Some(PolygonizeError::NonFinite {
                    what: "the field",
                    index: std::array::from_fn(|a| local[a] + self.origin[a] as usize),
                    position: self.batch_points[k].to_array(),
                });
                return;
            }
        }
        // 2. the cells
        let side = self.side;
        let corner_offset: [usize; 8] = std::array::from_fn(|k| {
            let d = CORNERS[k].map(usize::from);
            d[0] + side * (d[1] + side * d[2])
        });
        let base = self.slot(o);
        let cells = (n[0] * n[1] * n[2]) as u64;
        {
            // one sign at every point: no cell of the leaf holds the surface
            let first = self.slots[base].value <= 0.0;
            let mut uniform = true;
            'scan: for z in 0..=n[2] as usize {
                for y in 0..=n[1] as usize {
                    let row = base + side * (y + side * z);
                    for x in 0..=n[0] as usize {
                        if (self.slots[row + x].value <= 0.0) != first {
                            uniform = false;
                            break 'scan;
                        }
                    }
                }
            }
            self.out.counts.cells += cells;
            if uniform {
                return;
            }
        }
        for z in 0..n[2] {
            for y in 0..n[1] {
                for x in 0..n[0] {
                    let at = base + x as usize + side * (y as usize + side * z as usize);
                    let corners = corner_offset.map(|k| at + k);
                    let values = corners.map(|i| self.slots[i].value);
                    let mask = (0..8).fold(0usize, |m, k| m | ((values[k] <= 0.0) as usize) << k);
                    if mask == 0 || mask == 255 {
                        continue;
                    }
                    self.out.counts.surface_cells += 1;
                    self.cell([o[0] + x, o[1] + y, o[2] + z], &corners, &values, mask, ids);
                }
            }
        }
    }

    /// Meshes one mixed cell at lattice point `cell`: `corners` its table slots, `values` its
    /// samples, `mask` its inside corners.
    #[inline]
    fn cell(&mut self, cell: [u32; 3], corners: &[usize; 8], values: &[f32; 8], mask: usize, ids: &[u32]) {
        let ctx = self.ctx;
        let case = cell_case(mask, || *values);
        let mut id = [0u32; 16];
        for edge in case.crossed_edges() {
            let ([a, b], axis) = (edge.ends, edge.axis);
            let slot = self.slots[corners[a]].edges[axis];
            id[edge.edge] = if slot != NONE {
                slot
            } else {
                let v = self.new_edge_vertex(edge.point(cell), axis, values[a], values[b], ids);
                self.slots[corners[a]].edges[axis] = v;
                v
            };
        }
        for (k, w) in case.interior.iter().enumerate() {
            // the cell's edge vertices, those of the brick above recomputed here (the same numbers)
            let mut positions = [Vec3::ZERO; 12];
            let mut normals = [Vec3::ZERO; 12];
            for e in case.crossed_edges().map(|edge| edge.edge) {
                if id[e] & FOREIGN == 0 {
                    positions[e] = self.out.positions[id[e] as usize];
                    if ctx.normals {
                        normals[e] = self.out.normals[id[e] as usize];
                    }
                } else {
                    let f = self.out.foreign[(id[e] & !FOREIGN) as usize];
                    let (p, n, _) = ctx.vertex(ids, f.point, f.axis as usize, f.ends[0], f.ends[1]);
                    positions[e] = p;
                    normals[e] = n;
                }
            }
            let (p, n) = place_interior(
                w,
                &positions,
                &normals,
                |e| e as u32,
                ctx.normals,
                |q| ctx.field.gradient(q.as_dvec3()).try_normalize().map(|g| g.as_vec3()),
            );
            let v = self.out.positions.len() as u32;
            self.out.positions.push(p);
            if ctx.normals {
                self.out.normals.push(n.unwrap_or_else(|| {
                    self.out.fallback.push(v);
                    Vec3::X
                }));
            }
            id[12 + k] = v;
        }
        for t in case.triangles {
            self.out.triangles.push(t.map(|e| id[e as usize]));
        }
    }

    /// The vertex (or foreign code) of a crossed edge seen for the first time in this brick.
    fn new_edge_vertex(&mut self, p: [u32; 3], axis: usize, fa: f32, fb: f32, ids: &[u32]) -> u32 {
        let ctx = self.ctx;
        let (o, b) = (self.origin, ctx.brick);
        let mut owner = o;
        let (mut foreign, mut lower) = (false, false);
        for a in 0..3 {
            if a == axis {
                continue;
            }
            if p[a] == o[a] + b && p[a] < ctx.cells[a] {
                owner[a] += b;
                foreign = true;
            } else if p[a] == o[a] && o[a] > 0 {
                lower = true;
            }
        }
        let key = edge_key(p, axis);
        if foreign {
            let code = FOREIGN | self.out.foreign.len() as u32;
            self.out.foreign.push(Foreign { key, owner, point: p, axis: axis as u8, ends: [fa, fb] });
            return code;
        }
        let (position, normal, provisional) = ctx.vertex(ids, p, axis, fa, fb);
        let v = self.out.positions.len() as u32;
        self.out.positions.push(position);
        if ctx.normals {
            self.out.normals.push(normal);
            if provisional {
                self.out.fallback.push(v);
            }
        }
        if lower {
            self.out.face.push((key, v));
        }
        v
    }
}
