//! The marching cubes engine for sampled volumes: Flying Edges (Schroeder, Maynard and Geveci
//! 2015) on bit masks.
//!
//! The volume is read once from memory. Every x-row of samples becomes a bit mask of its inside
//! samples, 64 to a word (eight samples an AVX2 comparison where the CPU has it), finding the
//! data's range and any NaN on the way. What the meshing needs to know about the lattice's signs
//! is then in these masks, 1/32 of the samples' size:
//! - the crossed x-edges of a row are `a ^ (a >> 1)`, the crossed y- and z-edges between two rows
//!   `a ^ b`: counting a row's vertices is three popcounts a word;
//! - the mixed cells of a cell row (neither all inside nor all outside), the only ones that make
//!   triangles, are a few AND/OR of its four point rows' masks, visited by `trailing_zeros`;
//!   a cell's case index is eight bits gathered from those masks.
//!
//! The volume is cut into slabs of [`SLAB_PLANES`] point planes along z, meshed in parallel,
//! each in one sweep that keeps its working set (three planes) in cache: for each plane, it
//! classifies the plane above, counts the plane's crossed edges (which numbers its vertices: a
//! row's x-edge vertices, then its y-, then its z-edge vertices, each by x), and then, row by row,
//! emits the plane's vertices, one per crossed edge, interpolated linearly, and meshes the cell row
//! below them: the cell's case ([`crate::marching_cubes::cell_case`], the triangulation every
//! polygonizer of this crate shares; the samples are read only for the cases the asymptotic
//! decider of [`crate::decider`] must settle), its triangles, the interior vertex of a tunnel,
//! and for scikit-image's attributes the cell's gradient and range added into the vertices of its
//! edges. A slab numbers its vertices locally: its own, the next slab's first plane (which its top
//! cell layer uses, counted the same way), and its interior vertices. Joining the slabs maps the
//! local numbers to global ones (every slab's edge vertices in order, then every interior vertex),
//! adds what a slab's top layer gave the next slab's first plane, and normalizes scikit-image's
//! normals. Nothing is merged by position: each crossed edge has exactly one vertex.
//!
//! The joined buffers come zeroed from the system (no memset) and are handed to numpy as they are
//! by the Python binding.

use crate::PolygonizeError;
use crate::decider::interior_point;
use crate::grid::{TRIANGLE_BYTES, VERTEX_BYTES};
use crate::marching_cubes::{EdgeIds, cell_case, fix_normals, split_lengths, try_zeroed};
use glam::{DVec3, Vec3};
use isotrace_mesh::Mesh;
use rayon::prelude::*;

/// The edge code ([`Want::edges`]) of an interior vertex: this bit, or the flat index of its
/// cell's lowest lattice point.
pub(crate) const INTERIOR_CODE: u64 = 1 << 63;

/// How a sample compares with the level.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Level {
    /// The level, in f64 (vertices interpolate in f64).
    pub level: f64,
    /// The smallest f32 that is inside: a sample `v` is inside exactly when `v >= from` (+∞ when
    /// no finite f32 is, for a level at the top of f32's range).
    pub from: f32,
    /// Whether `from` is finite, so that φ = `from − v` in f32 keeps the sign exactly.
    exact: bool,
    /// A sample at the level is outside (the object is `value > level`).
    pub strict: bool,
}

impl Level {
    /// The comparison for this level; `strict`: a sample equal to it is outside.
    pub(crate) fn new(level: f64, strict: bool) -> Self {
        let f = level as f32;
        let from = if (f as f64) > level || (!strict && f as f64 == level) { f } else { f.next_up() };
        let exact = from.is_finite();
        Self { level, from: if exact { from } else { f32::INFINITY }, exact, strict }
    }

    /// Whether a sample of this value is inside.
    #[inline(always)]
    pub(crate) fn inside(&self, v: f32) -> bool {
        v >= self.from
    }

    /// φ of a sample, ≤ 0 exactly when it is inside: what the decider reads.
    #[inline]
    pub(crate) fn phi(&self, v: f32) -> f32 {
        if self.exact {
            return (self.from - v).clamp(-f32::MAX, f32::MAX);
        }
        let d = self.level - v as f64;
        if d == 0.0 {
            return if self.strict { f32::MIN_POSITIVE } else { 0.0 };
        }
        // keep the sign of tiny differences that f32 would round to zero
        let p = (d as f32).clamp(-f32::MAX, f32::MAX);
        if p == 0.0 { f32::MIN_POSITIVE.copysign(d as f32) } else { p }
    }

    /// The fraction along an edge from a sample of value `va` to one of `vb` where the surface
    /// crosses: exactly 0 or 1 where an end is at the level.
    #[inline]
    pub(crate) fn crossing(&self, va: f32, vb: f32) -> f64 {
        let (va, vb) = (va as f64, vb as f64);
        if va == self.level {
            return 0.0;
        }
        if vb == self.level {
            return 1.0;
        }
        ((self.level - va) / (vb - va)).clamp(0.0, 1.0)
    }
}

/// What the engine computes besides positions and triangles.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Want {
    /// Normals by central differences of φ, in world units, interpolated along the edge.
    pub gradient_normals: bool,
    /// scikit-image's normals: the sum over the triangles at a vertex of their cell's gradient
    /// interpolated along its edge (see [`crate::volume`]).
    pub skimage_normals: bool,
    /// Per vertex, the largest range of the samples of an enabled cell around it.
    pub values: bool,
    /// Every vertex's lattice edge, `3 · flat + axis` (an interior vertex: [`INTERIOR_CODE`] |
    /// the flat index of its cell's lowest point).
    pub edges: bool,
    /// Reverse every triangle.
    pub flip: bool,
}

/// A C-order volume as the engine reads it: lattice x is array axis 2 (fastest), y axis 1, z
/// axis 0, so that the lattice's flat index is the array's.
pub(crate) struct Volume<'a> {
    pub values: &'a [f32],
    /// Samples per array axis.
    pub dims: [usize; 3],
    pub spacing: [f64; 3],
    pub origin: [f64; 3],
    /// One flag per sample: a cell is meshed when its highest sample's flag is set.
    pub mask: Option<&'a [bool]>,
}

/// What the engine gives back.
pub(crate) struct Output {
    pub mesh: Mesh,
    /// Per-vertex values (with [`Want::values`]).
    pub values: Vec<f32>,
    /// Per-vertex edge codes (with [`Want::edges`]).
    pub edges: Vec<u64>,
}

/// The range of the data and whether a NaN was seen, from the classification pass.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Scan {
    pub lo: f32,
    pub hi: f32,
    pub nan: bool,
}

impl Default for Scan {
    fn default() -> Self {
        Scan::EMPTY
    }
}

impl Scan {
    const EMPTY: Scan = Scan { lo: f32::INFINITY, hi: f32::NEG_INFINITY, nan: false };

    fn join(self, o: Scan) -> Scan {
        Scan { lo: self.lo.min(o.lo), hi: self.hi.max(o.hi), nan: self.nan | o.nan }
    }
}

/// Pass 1 on one row: sets bit `x` of `out` when sample `x` is inside (`v >= from`), clears the
/// padding bits, and returns the row's range and whether it holds a NaN.
fn classify_row(row: &[f32], from: f32, out: &mut [u64]) -> Scan {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is available, checked just above.
            return unsafe { classify_row_avx2(row, from, out) };
        }
    }
    classify_row_scalar(row, from, out)
}

/// [`classify_row`] without SIMD intrinsics.
fn classify_row_scalar(row: &[f32], from: f32, out: &mut [u64]) -> Scan {
    let mut s = Scan::EMPTY;
    for (w, word) in out.iter_mut().enumerate() {
        let chunk = &row[(64 * w).min(row.len())..(64 * w + 64).min(row.len())];
        let mut bits = 0u64;
        for (b, &v) in chunk.iter().enumerate() {
            bits |= ((v >= from) as u64) << b;
            s.lo = s.lo.min(v);
            s.hi = s.hi.max(v);
            s.nan |= v.is_nan();
        }
        *word = bits;
    }
    s
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn classify_row_avx2(row: &[f32], from: f32, out: &mut [u64]) -> Scan {
    use std::arch::x86_64::*;
    let full = row.len() / 64;
    let threshold = _mm256_set1_ps(from);
    let (mut lo, mut hi) = (_mm256_set1_ps(f32::INFINITY), _mm256_set1_ps(f32::NEG_INFINITY));
    let mut nan = _mm256_setzero_ps();
    for (w, word) in out[..full].iter_mut().enumerate() {
        let mut bits = 0u64;
        for q in 0..8 {
            // SAFETY: 64 · w + 8 · q + 8 ≤ 64 · full ≤ row.len()
            let v = unsafe { _mm256_loadu_ps(row.as_ptr().add(64 * w + 8 * q)) };
            let inside = _mm256_cmp_ps::<_CMP_GE_OQ>(v, threshold);
            bits |= (_mm256_movemask_ps(inside) as u32 as u64) << (8 * q);
            lo = _mm256_min_ps(lo, v);
            hi = _mm256_max_ps(hi, v);
            nan = _mm256_or_ps(nan, _mm256_cmp_ps::<_CMP_UNORD_Q>(v, v));
        }
        *word = bits;
    }
    let (mut l, mut h) = ([0f32; 8], [0f32; 8]);
    // SAFETY: eight f32 each
    unsafe {
        _mm256_storeu_ps(l.as_mut_ptr(), lo);
        _mm256_storeu_ps(h.as_mut_ptr(), hi);
    }
    let mut s = Scan {
        lo: l.iter().copied().fold(f32::INFINITY, f32::min),
        hi: h.iter().copied().fold(f32::NEG_INFINITY, f32::max),
        nan: _mm256_movemask_ps(nan) != 0,
    };
    if full < out.len() {
        s = s.join(classify_row_scalar(&row[64 * full..], from, &mut out[full..]));
    }
    s
}

/// Bit `i` of the result is bit `i + 1` of the mask `m` (word `w` of it).
#[inline(always)]
fn shr1(m: &[u64], w: usize) -> u64 {
    (m[w] >> 1) | m.get(w + 1).map_or(0, |n| n << 63)
}

/// The row masks of a run of point planes.
struct Masks {
    /// The first plane held.
    first: usize,
    /// Words per row, rows per plane.
    words: usize,
    ny1: usize,
    bits: Vec<u64>,
}

impl Masks {
    /// The mask of point row `r` (global: j + ny1 · k).
    #[inline(always)]
    fn row(&self, r: usize) -> &[u64] {
        let local = r - self.first * self.ny1;
        &self.bits[local * self.words..(local + 1) * self.words]
    }
}

/// The fixed facts of one run.
struct Engine<'a> {
    vol: &'a Volume<'a>,
    level: Level,
    want: Want,
    /// Lattice points per axis (x fastest).
    n: [usize; 3],
    /// Words per row mask.
    words: usize,
    /// The valid x-edge bits of each word (edge i joins points i and i + 1 < nx + 1).
    xvalid: Vec<u64>,
    /// The flat offsets of a cell's eight corners from its lowest point, in corner order.
    offsets: [usize; 8],
}

/// The two corners (in corner order) of each of a cell's 12 edges; edge `4 · axis + du + 2 · dv`
/// runs along `axis` from the corner at offsets `du`, `dv` along the other two axes in order.
const EDGE_CORNERS: [[usize; 2]; 12] = {
    let mut out = [[0usize; 2]; 12];
    let mut e = 0;
    while e < 12 {
        let (axis, du, dv) = (e / 4, e & 1, (e >> 1) & 1);
        let (u, v) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let lo = (du << u) | (dv << v);
        out[e] = [lo, lo | (1 << axis)];
        e += 1;
    }
    out
};

/// A slab's local vertex ids: plain for its own edge vertices, these bits for the edge vertices
/// of the next slab's first plane (numbered as that slab numbers them) and for its interior
/// vertices; [`assemble`] maps them to global ids.
const FOREIGN: u32 = 1 << 30;
const INTERIOR: u32 = 1 << 31;
const ID_FLAGS: u32 = FOREIGN | INTERIOR;

impl Engine<'_> {
    /// Whether the cell whose lowest point has flat index `flat` is meshed.
    #[inline(always)]
    fn enabled(&self, flat: usize) -> bool {
        let [nx1, ny1, _] = self.n;
        self.vol.mask.is_none_or(|m| m[flat + 1 + nx1 + nx1 * ny1])
    }

    /// Classifies point plane `k` into `out` (its rows' masks).
    fn classify_plane(&self, k: usize, out: &mut [u64]) -> Scan {
        let [nx1, ny1, _] = self.n;
        let plane = &self.vol.values[k * nx1 * ny1..(k + 1) * nx1 * ny1];
        out.chunks_mut(self.words)
            .zip(plane.chunks(nx1))
            .fold(Scan::EMPTY, |s, (m, row)| s.join(classify_row(row, self.level.from, m)))
    }

    /// The crossed x-, y- and z-edges starting on point row `r` = (j, k).
    fn row_counts(&self, m: &Masks, r: usize, j: usize, k: usize) -> [u32; 3] {
        let [_, ny1, nz1] = self.n;
        let a = m.row(r);
        let mut c = [0u32; 3];
        c[0] = (0..a.len()).map(|w| ((a[w] ^ shr1(a, w)) & self.xvalid[w]).count_ones()).sum();
        if j + 1 < ny1 {
            c[1] = a.iter().zip(m.row(r + 1)).map(|(x, y)| (x ^ y).count_ones()).sum();
        }
        if k + 1 < nz1 {
            c[2] = a.iter().zip(m.row(r + ny1)).map(|(x, y)| (x ^ y).count_ones()).sum();
        }
        c
    }

    /// Calls `f(axis, x, a, b)` for every crossed edge starting on point row `r` = (j, k), in
    /// vertex order: its x-edges, then its y-edges, then its z-edges, each by x; `a` and `b` are
    /// the flat indices of the edge's ends.
    #[inline]
    fn for_each_edge(&self, m: &Masks, r: usize, counts: [u32; 3], mut f: impl FnMut(usize, usize, usize, usize)) {
        let [nx1, ny1, _] = self.n;
        let a = m.row(r);
        let base = nx1 * r;
        let strides = [1, nx1, nx1 * ny1];
        for axis in 0..3 {
            if counts[axis] == 0 {
                continue;
            }
            let other = match axis {
                0 => a,
                1 => m.row(r + 1),
                _ => m.row(r + ny1),
            };
            for w in 0..self.words {
                let mut bits = if axis == 0 { (a[w] ^ shr1(a, w)) & self.xvalid[w] } else { a[w] ^ other[w] };
                while bits != 0 {
                    let x = 64 * w + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    f(axis, x, base + x, base + x + strides[axis]);
                }
            }
        }
    }

    /// Calls `f(x, case)` for every mixed cell (neither all inside nor all outside) of the cell
    /// row between point rows `r`, `r + 1`, `r + ny1`, `r + ny1 + 1`, by x; `case` has bit `c`
    /// set when corner `c` is inside.
    #[inline]
    fn for_each_mixed_cell(&self, m: &Masks, r: usize, mut f: impl FnMut(usize, usize)) {
        let ny1 = self.n[1];
        let rows = [r, r + 1, r + ny1, r + ny1 + 1].map(|q| m.row(q));
        for w in 0..self.words {
            let lo = rows.map(|q| q[w]);
            let hi = rows.map(|q| shr1(q, w));
            let (and, or) = (lo[0] & lo[1] & lo[2] & lo[3], lo[0] | lo[1] | lo[2] | lo[3]);
            let (and1, or1) = (hi[0] & hi[1] & hi[2] & hi[3], hi[0] | hi[1] | hi[2] | hi[3]);
            let mut mixed = !(and & and1) & (or | or1) & self.xvalid[w];
            while mixed != 0 {
                let b = mixed.trailing_zeros();
                mixed &= mixed - 1;
                let mut case = 0usize;
                for q in 0..4 {
                    case |= (((lo[q] >> b) & 1) as usize) << (2 * q);
                    case |= (((hi[q] >> b) & 1) as usize) << (2 * q + 1);
                }
                f(64 * w + b as usize, case);
            }
        }
    }

    /// φ at the eight corners of the cell whose lowest point is `flat`.
    #[inline]
    fn corner_phi(&self, flat: usize) -> [f32; 8] {
        std::array::from_fn(|c| self.level.phi(self.vol.values[flat + self.offsets[c]]))
    }

    /// The position of the vertex at fraction `t` along the edge from lattice point (x, y, z)
    /// (array index (z, y, x)) along lattice `axis`.
    #[inline]
    fn position(&self, [x, y, z]: [usize; 3], axis: usize, t: f64) -> Vec3 {
        let (o, s) = (self.vol.origin, self.vol.spacing);
        let mut q = [o[0] + z as f64 * s[0], o[1] + y as f64 * s[1], o[2] + x as f64 * s[2]];
        // (index + t) · spacing, so that the far end of one edge (t = 1) and the near end of the
        // next (t = 0) land on exactly the same point
        let d = 2 - axis;
        q[d] = o[d] + ([z, y, x][d] as f64 + t) * s[d];
        DVec3::from_array(q).as_vec3()
    }

    /// ∇φ at flat sample `p` by central differences (one-sided at the faces), in world units.
    fn gradient(&self, p: usize) -> DVec3 {
        let [nx1, ny1, _] = self.n;
        let ijk = [p / (nx1 * ny1), (p / nx1) % ny1, p % nx1];
        let strides = [nx1 * ny1, nx1, 1];
        let dims = self.vol.dims;
        let phi = |f: usize| self.level.phi(self.vol.values[f]) as f64;
        DVec3::from_array(std::array::from_fn(|d| {
            let lo = if ijk[d] > 0 { p - strides[d] } else { p };
            let hi = if ijk[d] + 1 < dims[d] { p + strides[d] } else { p };
            let span = ((hi - lo) / strides[d]) as f64 * self.vol.spacing[d];
            (phi(hi) - phi(lo)) / span
        }))
    }

    /// The gradient normal of the vertex at fraction `t` on the edge from flat sample `a` to `b`
    /// along lattice `axis`; where the gradient vanishes, the error holds the provisional
    /// direction along the edge, toward its outside end.
    #[inline]
    fn gradient_normal(&self, a: usize, b: usize, axis: usize, t: f64) -> Result<Vec3, Vec3> {
        self.gradient(a).lerp(self.gradient(b), t).try_normalize().map(|g| g.as_vec3()).ok_or_else(|| {
            let mut e = Vec3::ZERO;
            e[2 - axis] = if self.level.inside(self.vol.values[a]) { 1.0 } else { -1.0 };
            e
        })
    }
}

/// What one slab of point planes produces, numbered locally.
#[derive(Default)]
struct Slab {
    /// Its own edge vertices (those of its point planes), in row order.
    positions: Vec<Vec3>,
    /// Gradient normals; or scikit-image's sums, with `fallback` per vertex (its edge's axis,
    /// and 4 when the edge's first sample is the larger) for a sum that vanishes.
    normals: Vec<Vec3>,
    fallback: Vec<u8>,
    values: Vec<f32>,
    codes: Vec<u64>,
    /// Its interior vertices.
    int_positions: Vec<Vec3>,
    int_normals: Vec<Vec3>,
    int_values: Vec<f32>,
    int_codes: Vec<u64>,
    triangles: Vec<[u32; 3]>,
    /// What its top cell layer adds into the next slab's first-plane vertices.
    foreign_normals: Vec<Vec3>,
    foreign_values: Vec<f32>,
    /// Local ids of the vertices whose gradient normal vanished.
    bad_normals: Vec<u32>,
    scan: Scan,
}

/// Point planes a slab.
const SLAB_PLANES: usize = 16;

/// Meshes point planes `k0..k1` (their vertices) and cell layers `k0..k1` (those below
/// `nz`): classifies planes `k0..=k1` (and `k1 + 1`, to count plane `k1`'s z-edges), then plane by
/// plane counts its rows, emits its vertices and meshes the cell layer below it, row by row, while
/// the samples are in cache.
fn mesh_slab(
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
        let added = {
            let first = next_id;
            for j in 0..ny1 {
                let r = j + ny1 * k;
                let c = eng.row_counts(&masks, r, j, k);
                let l = r - ny1 * k0;
                counts[l] = c;
                base[l] = next_id | if foreign { FOREIGN } else { 0 };
                next_id += c[0] + c[1] + c[2];
            }
            next_id - first
        };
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
            // the plane's vertices: room for them, and the sums the cells add into, in place
            let (len, added) = (out.positions.len(), added as usize);
            out.positions.reserve(added);
            out.triangles.reserve(2 * added);
            if want.gradient_normals {
                out.normals.reserve(added);
            } else if want.skimage_normals {
                out.normals.resize(len + added, Vec3::ZERO);
                out.fallback.reserve(added);
            }
            if want.values {
                out.values.resize(len + added, 0.0);
            }
            if want.edges {
                out.codes.reserve(added);
            }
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

/// `len` zeros, from zeroed memory (fresh pages from the system, no memset), or an error naming `what`.
fn zeroed<T: bytemuck::Zeroable + Copy>(len: usize, what: &'static str) -> Result<Vec<T>, PolygonizeError> {
    let bytes = (len as u64).saturating_mul(std::mem::size_of::<T>() as u64);
    if bytes > isize::MAX as u64 {
        return Err(PolygonizeError::OutOfMemory { what, bytes });
    }
    Ok(bytemuck::allocation::zeroed_vec(len))
}

/// Meshes the volume: see the [module documentation](self). `held_bytes` is what the caller
/// already holds (for the memory limit); `check` sees the classification's range and NaN flag
/// and may refuse the volume.
pub(crate) fn mesh_volume(
    vol: &Volume<'_>,
    level: Level,
    want: Want,
    max_bytes: u64,
    held_bytes: u64,
    check: impl FnOnce(Scan) -> Result<(), PolygonizeError>,
) -> Result<Output, PolygonizeError> {
    let dims = vol.dims;
    let n = [dims[2], dims[1], dims[0]];
    let [nx1, ny1, nz1] = n;
    let nx = nx1 - 1;
    let words = nx1.div_ceil(64);
    let xvalid: Vec<u64> = (0..words)
        .map(|w| {
            let valid = nx.saturating_sub(64 * w).min(64);
            if valid == 64 { u64::MAX } else { (1u64 << valid) - 1 }
        })
        .collect();
    let offsets = std::array::from_fn(|c| (c & 1) + nx1 * ((c >> 1) & 1) + nx1 * ny1 * (c >> 2));
    let eng = Engine { vol, level, want, n, words, xvalid, offsets };
    // slabs of SLAB_PLANES point planes; the last one has the top plane too
    let starts: Vec<usize> = (0..nz1 - 1).step_by(SLAB_PLANES).collect();
    let spans: Vec<(usize, usize)> =
        starts.iter().enumerate().map(|(s, &k0)| (k0, starts.get(s + 1).copied().unwrap_or(nz1 - 1))).collect();
    let used = std::sync::atomic::AtomicU64::new(held_bytes);
    let slabs: Vec<Slab> =
        spans.par_iter().map(|&(k0, k1)| mesh_slab(&eng, k0, k1, &used, max_bytes)).collect::<Result<_, _>>()?;
    let scan = slabs.iter().fold(Scan::EMPTY, |s, slab| s.join(slab.scan));
    check(scan)?;
    assemble(&eng, slabs, max_bytes)
}

/// Joins the slabs into one mesh: global vertex ids (every slab's edge vertices in slab order,
/// then every slab's interior vertices), the top layers' sums added into the next slab's first
/// plane, scikit-image's normals normalized.
fn assemble(eng: &Engine<'_>, mut slabs: Vec<Slab>, max_bytes: u64) -> Result<Output, PolygonizeError> {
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
