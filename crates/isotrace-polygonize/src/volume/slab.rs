//! One slab of point planes of the volume engine, meshed in one sweep (see the
//! [engine](super::engine)): classify, count, emit the vertices, mesh the cell rows.

use super::engine::{EDGE_CORNERS, Engine, FOREIGN, ID_FLAGS, INTERIOR, INTERIOR_CODE, Masks, Scan, Want};
use crate::PolygonizeError;
use crate::buffers::try_zeroed;
use crate::cell::cell_case;
use crate::decider::interior_point;
use crate::edge_ids::EdgeIds;
use crate::grid::TRIANGLE_BYTES;
use glam::{DVec3, Vec3};

/// What one slab of point planes produces, numbered locally.
#[derive(Default)]
pub(super) struct Slab {
    /// Its own edge vertices (those of its point planes), in row order.
    pub(super) positions: Vec<Vec3>,
    /// Gradient normals; or scikit-image's sums, with `fallback` per vertex (its edge's axis,
    /// and 4 when the edge's first sample is the larger) for a sum that vanishes.
    pub(super) normals: Vec<Vec3>,
    pub(super) fallback: Vec<u8>,
    pub(super) values: Vec<f32>,
    pub(super) codes: Vec<u64>,
    /// Its interior vertices.
    pub(super) int_positions: Vec<Vec3>,
    pub(super) int_normals: Vec<Vec3>,
    pub(super) int_values: Vec<f32>,
    pub(super) int_codes: Vec<u64>,
    pub(super) triangles: Vec<[u32; 3]>,
    /// What its top cell layer adds into the next slab's first-plane vertices.
    pub(super) foreign_normals: Vec<Vec3>,
    pub(super) foreign_values: Vec<f32>,
    /// Local ids of the vertices whose gradient normal vanished.
    pub(super) bad_normals: Vec<u32>,
    pub(super) scan: Scan,
}

/// Point planes a slab.
pub(super) const SLAB_PLANES: usize = 16;

/// Meshes point planes `k0..k1` (their vertices) and cell layers `k0..k1` (those below
/// `nz`): classifies planes `k0..=k1` (and `k1 + 1`, to count plane `k1`'s z-edges), then plane by
/// plane counts its rows, emits its vertices and meshes the cell layer below it, row by row, while
/// the samples are in cache.
pub(super) fn mesh_slab(
    eng: &Engine<'_>,
    k0: usize,
    k1: usize,
    used: &std::sync::atomic::AtomicU64,
    max_bytes: u64,
) -> Result<Slab, PolygonizeError> {
    let [_, ny1, nz1] = eng.n;
    let (ny, nz) = (ny1 - 1, nz1 - 1);
    let want = eng.want;
    let values = eng.vol.values;
    let level = eng.level;
    let plane_words = ny1 * eng.words;
    // the planes classified: k0 ..= k1 + 1 (within the lattice)
    let last = (k1 + 1).min(nz);
    let mut masks =
        Masks { first: k0, words: eng.words, ny1, bits: try_zeroed((last + 1 - k0) * plane_words, "row masks")? };
    let mut out = Slab { scan: Scan::EMPTY, ..Slab::default() };
    // per row of planes k0..=k1: its counts and first local vertex id (plane k1 numbered from 0
    // and flagged: the next slab's)
    let rows = (k1 + 1 - k0).min(nz1 - k0) * ny1;
    let mut counts: Vec<[u32; 3]> = try_zeroed(rows, "row counts")?;
    let mut base: Vec<u32> = try_zeroed(rows, "row offsets")?;
    let classify = |masks: &mut Masks, k: usize| {
        let at = (k - k0) * plane_words;
        eng.classify_plane(k, &mut masks.bits[at..at + plane_words])
    };
    let mut scan = classify(&mut masks, k0);
    if k0 < last {
        scan = scan.join(classify(&mut masks, k0 + 1));
    }
    let mut next_id = 0u32;
    let bytes_per_vertex = 12
        + 12 * (want.gradient_normals || want.skimage_normals) as u64
        + 4 * want.values as u64
        + 8 * want.edges as u64;
    for k in k0..=k1.min(nz) {
        // plane k + 1's masks, for plane k's z-edges (and the cells between them)
        if k < last && k > k0 {
            scan = scan.join(classify(&mut masks, k + 1));
        }
        // count plane k's rows; the top plane's vertices are the next slab's (but the last slab's own)
        let foreign = k == k1 && k1 < nz;
        if foreign {
            next_id = 0;
        }
        let rows_of_k = ny1 * (k - k0)..ny1 * (k + 1 - k0);
        let added =
            count_plane(eng, &masks, k, foreign, &mut next_id, &mut counts[rows_of_k.clone()], &mut base[rows_of_k]);
        if foreign {
            out.foreign_normals = if want.skimage_normals { vec![Vec3::ZERO; added as usize] } else { Vec::new() };
            out.foreign_values = if want.values { vec![0.0; added as usize] } else { Vec::new() };
        } else {
            // every slab's vertices (and about two triangles each) count against the limit as they
            // come, twice: the slabs' buffers and the joined mesh are held together at the end
            let bytes = 2 * added as u64 * (bytes_per_vertex + 2 * TRIANGLE_BYTES);
            let total = used.fetch_add(bytes, std::sync::atomic::Ordering::Relaxed) + bytes;
            if total > max_bytes {
                let [nx1, ny1, nz1] = eng.n;
                return Err(PolygonizeError::TooLarge {
                    cells: [nz1 - 1, ny1 - 1, nx1 - 1],
                    bytes: total,
                    limit: max_bytes,
                });
            }
            if next_id as u64 >= FOREIGN as u64 {
                return Err(PolygonizeError::TooManyVertices { vertices: next_id as u64 });
            }
            out.make_room(added as usize, want);
        }
        // the vertices of point row (j, k), emitted before the cells that use them
        let emit = |out: &mut Slab, j: usize| {
            let r = j + ny1 * k;
            eng.for_each_edge(&masks, r, counts[r - ny1 * k0], |axis, x, a, b| {
                let (va, vb) = (values[a], values[b]);
                let t = level.crossing(va, vb);
                out.positions.push(eng.position([x, j, k], axis, t));
                if want.gradient_normals {
                    let n = eng.gradient_normal(a, b, axis, t).unwrap_or_else(|e| {
                        out.bad_normals.push(out.positions.len() as u32 - 1);
                        e
                    });
                    out.normals.push(n);
                } else if want.skimage_normals {
                    out.fallback.push(axis as u8 | if va > vb { 4 } else { 0 });
                }
                if want.edges {
                    out.codes.push(3 * a as u64 + axis as u64);
                }
            });
        };
        if !foreign {
            emit(&mut out, 0);
        }
        for j in 0..ny1 {
            if !foreign && j + 1 < ny1 {
                emit(&mut out, j + 1);
            }
            // the cells of cell row (j, k − 1), between planes k − 1 and k
            if k > k0 && j < ny {
                mesh_cell_row(eng, &masks, &counts, &base, k0, j, k - 1, &mut out);
            }
        }
        if foreign {
            break;
        }
    }
    out.scan = scan;
    Ok(out)
}

/// Counts the crossed edges of the rows of plane `k` into `counts` and numbers their first vertices
/// from `next_id` into `base` (flagged [`FOREIGN`] when the plane's vertices are the next slab's);
/// returns the plane's vertices.
fn count_plane(
    eng: &Engine<'_>,
    masks: &Masks,
    k: usize,
    foreign: bool,
    next_id: &mut u32,
    counts: &mut [[u32; 3]],
    base: &mut [u32],
) -> u32 {
    let ny1 = eng.n[1];
    let first = *next_id;
    for (j, (count, base)) in counts.iter_mut().zip(base.iter_mut()).enumerate() {
        let c = eng.row_counts(masks, j + ny1 * k, j, k);
        *count = c;
        *base = *next_id | if foreign { FOREIGN } else { 0 };
        *next_id += c[0] + c[1] + c[2];
    }
    *next_id - first
}

impl Slab {
    /// Room for a plane of `added` vertices (and about two triangles each), and the sums the
    /// cells add into, in place.
    fn make_room(&mut self, added: usize, want: Want) {
        let len = self.positions.len();
        self.positions.reserve(added);
        self.triangles.reserve(2 * added);
        if want.gradient_normals {
            self.normals.reserve(added);
        } else if want.skimage_normals {
            self.normals.resize(len + added, Vec3::ZERO);
            self.fallback.reserve(added);
        }
        if want.values {
            self.values.resize(len + added, 0.0);
        }
        if want.edges {
            self.codes.reserve(added);
        }
    }
}

/// Meshes the cells of cell row (j, k) of a slab whose first plane is `k0`.
#[allow(clippy::too_many_arguments)]
#[inline]
fn mesh_cell_row(
    eng: &Engine<'_>,
    masks: &Masks,
    counts: &[[u32; 3]],
    base: &[u32],
    k0: usize,
    j: usize,
    k: usize,
    out: &mut Slab,
) {
    let [nx1, ny1, _] = eng.n;
    let want = eng.want;
    let values = eng.vol.values;
    let level = eng.level;
    let offsets = eng.offsets;
    let r0 = j + ny1 * k;
    let r = [r0, r0 + 1, r0 + ny1, r0 + ny1 + 1];
    let flat0 = nx1 * r0;
    let local = |q: usize| q - ny1 * k0;
    let vb = |q: usize, axis: usize| -> u32 { base[local(q)] + counts[local(q)][..axis].iter().sum::<u32>() };
    // crossed edges lie only in mixed cells, so visiting only those keeps the running counts right
    let mut ids = EdgeIds::new(|q, axis| vb(r[q], axis));
    eng.for_each_mixed_cell(masks, r0, |i, mask| {
        let flat = flat0 + i;
        let case = cell_case(mask, || eng.corner_phi(flat));
        let cr = case.crossed as u32;
        // edge vertex ids 0..12, then the cell's interior vertices
        let mut id = ids.next(case.crossed);
        if !eng.enabled(flat) {
            return;
        }
        // the cell's samples, in corner order
        let s: [f32; 8] = std::array::from_fn(|c| values[flat + offsets[c]]);
        let range = if want.values {
            // plain comparisons (one instruction each): the volume holds no NaN, or its mesh is refused
            let hi = s.iter().copied().fold(f32::NEG_INFINITY, |m, x| if x > m { x } else { m });
            let lo = s.iter().copied().fold(f32::INFINITY, |m, x| if x < m { x } else { m });
            hi - lo
        } else {
            0.0
        };
        for (n, w) in case.interior.iter().enumerate() {
            id[12 + n] = INTERIOR | out.int_positions.len() as u32;
            // the cell's edge vertices as they are emitted (the same arithmetic, so the same
            // bits), wherever their plane's slab is
            let edge = |e: usize| {
                let [lo, hi] = EDGE_CORNERS[e];
                let t = level.crossing(s[lo], s[hi]);
                let at = [i + (lo & 1), j + ((lo >> 1) & 1), k + (lo >> 2)];
                (flat + offsets[lo], flat + offsets[hi], e / 4, t, at)
            };
            let point = interior_point(w, |e| {
                let (_, _, axis, t, at) = edge(e);
                eng.position(at, axis, t).to_array()
            });
            out.int_positions.push(Vec3::from_array(point));
            if want.skimage_normals {
                // the mean over the cell's corners of scikit-image's corner gradients
                let mut g = DVec3::ZERO;
                for (c, &sc) in s.iter().enumerate() {
                    for a in 0..3 {
                        // lattice axis a is array axis 2 − a
                        g[2 - a] += if (c >> a) & 1 == 1 { sc as f64 } else { -(sc as f64) };
                    }
                }
                out.int_normals.push((-g).try_normalize().map_or(Vec3::X, |n| n.as_vec3()));
            } else if want.gradient_normals {
                // the weighted mean of the edge vertices' normals
                let mean = interior_point(w, |e| {
                    let (a, b, axis, t, _) = edge(e);
                    eng.gradient_normal(a, b, axis, t).unwrap_or_else(|e| e).to_array()
                });
                out.int_normals.push(Vec3::from_array(mean).try_normalize().unwrap_or_else(|| {
                    out.bad_normals.push(id[12 + n]);
                    Vec3::X
                }));
            }
            if want.values {
                out.int_values.push(range);
            }
            if want.edges {
                out.int_codes.push(INTERIOR_CODE | flat as u64);
            }
        }
        for t in case.triangles {
            let [a, b, c] = t.map(|e| id[e as usize]);
            out.triangles.push(if want.flip { [a, c, b] } else { [a, b, c] });
        }
        if want.values {
            let mut m = cr;
            while m != 0 {
                let e = m.trailing_zeros() as usize;
                m &= m - 1;
                let v = id[e];
                let slot = if v & FOREIGN != 0 {
                    &mut out.foreign_values[(v & !ID_FLAGS) as usize]
                } else {
                    &mut out.values[v as usize]
                };
                *slot = slot.max(range);
            }
        }
        if want.skimage_normals {
            // scikit-image's corner gradients, by differences of the cell's samples (array
            // order); it reads corner (x, 1, z)'s at (x, 1, 1 − z)
            let at = |x: usize, y: usize, z: usize| s[z | y << 1 | x << 2];
            let g: [Vec3; 8] = std::array::from_fn(|c| {
                let (x, y, mut z) = (c >> 2, (c >> 1) & 1, c & 1);
                if y == 1 {
                    z = 1 - z;
                }
                Vec3::new(at(1, y, z) - at(0, y, z), at(x, 1, z) - at(x, 0, z), at(x, y, 1) - at(x, y, 0))
            });
            // each triangle at a vertex adds the cell's gradient along its edge once
            let mut uses = [0u8; 16];
            for t in case.triangles {
                for &e in t {
                    uses[e as usize] += 1;
                }
            }
            let mut m = cr;
            while m != 0 {
                let e = m.trailing_zeros() as usize;
                m &= m - 1;
                if uses[e] == 0 {
                    continue;
                }
                let [lo, hi] = EDGE_CORNERS[e];
                let tt = level.crossing(s[lo], s[hi]) as f32;
                let add = uses[e] as f32 * ((1.0 - tt) * g[lo] + tt * g[hi]);
                let v = id[e];
                if v & FOREIGN != 0 {
                    out.foreign_normals[(v & !ID_FLAGS) as usize] += add;
                } else {
                    out.normals[v as usize] += add;
                }
            }
        }
    });
    debug_assert!(ids.x_passed().iter().zip(r).all(|(&c, row)| c == counts[local(row)][0]));
}
