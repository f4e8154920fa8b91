//! The marching cubes engine for sampled volumes: Flying Edges (Schroeder, Maynard and Geveci
//! 2015) on bit masks.
//!
//! A volume is read once. The first pass turns every x-row of samples into a bit mask of its
//! inside samples, 64 to a word (eight samples an AVX2 comparison where the CPU has it), and
//! finds the data's range and any NaN on the way. Everything the passes after it need to know
//! about the lattice is then in these masks, 1/32 of the volume's size:
//! - the crossed x-edges of a row are `a ^ (a >> 1)`, the crossed y- and z-edges between two rows
//!   `a ^ b`: counting a row's vertices is three popcounts a word;
//! - the mixed cells of a cell row (neither all inside nor all outside), the only ones that make
//!   triangles, are a few AND/OR of its four point rows' masks, visited by `trailing_zeros`;
//!   a cell's case index is eight bits gathered from those masks.
//!
//! The samples themselves are read again only around the surface: the two ends of each crossed
//! edge (its vertex), and the eight corners of a mixed cell whose case needs its values (the
//! asymptotic decider of [`crate::decider`], through [`crate::marching_cubes::cell_case`], the
//! triangulation every polygonizer of this crate shares) or whose attributes are asked for.
//!
//! The passes, each parallel over z:
//! 1. **classify** every row into its mask;
//! 2. **count** each point row's crossed x-, y- and z-edges and each cell row's triangles and
//!    interior vertices; prefix sums then give every row its first vertex, every cell row its
//!    first triangle: nothing is merged afterwards;
//! 3. **vertices and cells**, fused, row by row while the samples are in cache (and the next
//!    row's asked for ahead): the vertices of a point row, one per crossed edge, interpolated
//!    linearly (x-edges, then y, then z, each by x), then the cells of the cell row above it: their
//!    triangles, the interior vertices of ambiguous cells, and for scikit-image's attributes each
//!    cell's gradient and range added into the vertices of its edges. Two cell layers share the
//!    vertices of the point plane between them, so the layers are cut into chunks and the even
//!    chunks run first, then the odd ones: chunks that run together touch disjoint vertices;
//! 4. **normals** (scikit-image's): the sums normalized, with the edge's direction where a sum
//!    vanishes.
//!
//! The output buffers come zeroed from the system (no memset) and are handed to numpy as they
//! are by the Python binding.

use crate::grid::{TRIANGLE_BYTES, VERTEX_BYTES};
use crate::decider::interior_point;
use crate::marching_cubes::{cell_case, fix_normals, split_lengths, try_zeroed};
use crate::PolygonizeError;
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

/// The lattice's bookkeeping after the counting pass.
struct Counted {
    /// Per point row, its first vertex (rows + 1 entries; its x-edge vertices first, then y, then z).
    vertex_base: Vec<u64>,
    /// Per point row, its crossed x-, y- and z-edges.
    counts: Vec<[u32; 3]>,
    /// Per cell row, its first triangle and first interior vertex (cell rows + 1 entries).
    triangle_base: Vec<u64>,
    interior_base: Vec<u64>,
}

/// The engine's view of one run.
struct Engine<'a> {
    vol: &'a Volume<'a>,
    level: Level,
    /// Lattice points per axis (x fastest).
    n: [usize; 3],
    /// Words per row mask.
    words: usize,
    /// The masks, row after row (j fastest, then k).
    bits: Vec<u64>,
    /// The valid x-edge bits of each word (edge i joins points i and i + 1 < nx + 1).
    xvalid: Vec<u64>,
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

impl Engine<'_> {
    #[inline(always)]
    fn row_bits(&self, r: usize) -> &[u64] {
        &self.bits[r * self.words..(r + 1) * self.words]
    }

    /// The flat offsets of the eight corners of a cell from its lowest point, in corner order.
    #[inline(always)]
    fn corner_offsets(&self) -> [usize; 8] {
        let [nx1, ny1, _] = self.n;
        std::array::from_fn(|c| (c & 1) + nx1 * ((c >> 1) & 1) + nx1 * ny1 * (c >> 2))
    }

    /// Whether the cell whose lowest point has flat index `flat` is meshed.
    #[inline(always)]
    fn enabled(&self, flat: usize) -> bool {
        let [nx1, ny1, _] = self.n;
        self.vol.mask.is_none_or(|m| m[flat + 1 + nx1 + nx1 * ny1])
    }

    /// Calls `f(axis, x, a, b)` for every crossed edge starting on point row `r` = (j, k), in
    /// vertex order: its x-edges, then its y-edges, then its z-edges, each by x; `a` and `b` are
    /// the flat indices of the edge's ends.
    #[inline]
    fn for_each_edge(&self, r: usize, counts: [u32; 3], mut f: impl FnMut(usize, usize, usize, usize)) {
        let [nx1, ny1, _] = self.n;
        let a = self.row_bits(r);
        let base = nx1 * r;
        let strides = [1, nx1, nx1 * ny1];
        for axis in 0..3 {
            if counts[axis] == 0 {
                continue;
            }
            for w in 0..self.words {
                let mut m = match axis {
                    0 => (a[w] ^ shr1(a, w)) & self.xvalid[w],
                    1 => a[w] ^ self.bits[(r + 1) * self.words + w],
                    _ => a[w] ^ self.bits[(r + ny1) * self.words + w],
                };
                while m != 0 {
                    let x = 64 * w + m.trailing_zeros() as usize;
                    m &= m - 1;
                    f(axis, x, base + x, base + x + strides[axis]);
                }
            }
        }
    }

    /// Calls `f(x, case)` for every mixed cell of cell row (j, k) (the cells between point rows
    /// `r`, `r + 1`, `r + ny1`, `r + ny1 + 1`), by x; `case` has bit `c` set when corner `c` is inside.
    #[inline]
    fn for_each_mixed_cell(&self, r: usize, mut f: impl FnMut(usize, usize)) {
        let ny1 = self.n[1];
        let rows = [r, r + 1, r + ny1, r + ny1 + 1].map(|q| self.row_bits(q));
        for w in 0..self.words {
            let and = rows[0][w] & rows[1][w] & rows[2][w] & rows[3][w];
            let or = rows[0][w] | rows[1][w] | rows[2][w] | rows[3][w];
            let (and1, or1) = (
                shr1(rows[0], w) & shr1(rows[1], w) & shr1(rows[2], w) & shr1(rows[3], w),
                shr1(rows[0], w) | shr1(rows[1], w) | shr1(rows[2], w) | shr1(rows[3], w),
            );
            // neither all eight corners inside nor all outside
            let mut mixed = !(and & and1) & (or | or1) & self.xvalid[w];
            if mixed == 0 {
                continue;
            }
            let lo = rows.map(|q| q[w]);
            let hi = rows.map(|q| shr1(q, w));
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

    /// The first and one past the last mixed cell of cell row `r` (see
    /// [`Engine::for_each_mixed_cell`]), if any.
    fn mixed_span(&self, r: usize) -> Option<(usize, usize)> {
        let ny1 = self.n[1];
        let rows = [r, r + 1, r + ny1, r + ny1 + 1].map(|q| self.row_bits(q));
        // a point column where the four rows differ, or a change along x, is near a mixed cell
        let differs = |w: usize| {
            let (and, or) = (rows.iter().fold(!0, |m, q| m & q[w]), rows.iter().fold(0, |m, q| m | q[w]));
            ((and ^ or) | (rows[0][w] ^ shr1(rows[0], w))) & self.xvalid[w]
        };
        let first = (0..self.words).find_map(|w| {
            let m = differs(w);
            (m != 0).then(|| 64 * w + m.trailing_zeros() as usize)
        })?;
        let last = (0..self.words).rev().find_map(|w| {
            let m = differs(w);
            (m != 0).then(|| 64 * w + 63 - m.leading_zeros() as usize)
        })?;
        Some((first.saturating_sub(1), last + 2))
    }

    /// Asks the CPU to bring samples `a..b` of point row `r` into the cache (a hint: nothing
    /// happens where the CPU has no such instruction).
    #[inline]
    fn prefetch_row(&self, r: usize, a: usize, b: usize) {
        let nx1 = self.n[0];
        let row = &self.vol.values[nx1 * r..nx1 * (r + 1)];
        let b = b.min(nx1);
        let mut x = a.min(b);
        while x < b {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: a prefetch only hints the cache and never faults; the address is in the row
            unsafe {
                std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(row.as_ptr().add(x).cast());
            }
            x += 16; // one cache line of f32
        }
    }

    /// φ at the eight corners of the cell whose lowest point is `flat`.
    #[inline]
    fn corner_phi(&self, flat: usize, offsets: &[usize; 8]) -> [f32; 8] {
        std::array::from_fn(|c| self.level.phi(self.vol.values[flat + offsets[c]]))
    }

    /// Pass 2: the counts and their prefix sums.
    fn count(&self) -> Result<Counted, PolygonizeError> {
        let [nx1, ny1, nz1] = self.n;
        let (ny, nz) = (ny1 - 1, nz1 - 1);
        let mut counts: Vec<[u32; 3]> = try_zeroed(ny1 * nz1, "row counts")?;
        let mut cell_rows: Vec<(u32, u32)> = try_zeroed(ny * nz, "row counts")?;
        let offsets = self.corner_offsets();
        counts.par_chunks_mut(ny1).zip(cell_rows.par_chunks_mut(ny).chain(rayon::iter::once(&mut [][..]))).enumerate().for_each(
            |(k, (points, cells))| {
                for (j, c) in points.iter_mut().enumerate() {
                    let r = j + ny1 * k;
                    let a = self.row_bits(r);
                    c[0] = (0..a.len()).map(|w| ((a[w] ^ shr1(a, w)) & self.xvalid[w]).count_ones()).sum();
                    if j < ny {
                        let b = self.row_bits(r + 1);
                        c[1] = a.iter().zip(b).map(|(x, y)| (x ^ y).count_ones()).sum();
                    }
                    if k < nz {
                        let b = self.row_bits(r + ny1);
                        c[2] = a.iter().zip(b).map(|(x, y)| (x ^ y).count_ones()).sum();
                    }
                }
                for (j, out) in cells.iter_mut().enumerate() {
                    let r = j + ny1 * k;
                    let base = nx1 * r;
                    let (mut t, mut v) = (0u32, 0u32);
                    self.for_each_mixed_cell(r, |x, case| {
                        if self.enabled(base + x) {
                            let c = cell_case(case, || self.corner_phi(base + x, &offsets));
                            t += c.triangles.len() as u32;
                            v += c.interior.len() as u32;
                        }
                    });
                    *out = (t, v);
                }
            },
        );
        let mut vertex_base: Vec<u64> = try_zeroed(counts.len() + 1, "row offsets")?;
        for (r, c) in counts.iter().enumerate() {
            vertex_base[r + 1] = vertex_base[r] + c.iter().map(|&v| v as u64).sum::<u64>();
        }
        let mut triangle_base: Vec<u64> = try_zeroed(cell_rows.len() + 1, "row offsets")?;
        let mut interior_base: Vec<u64> = try_zeroed(cell_rows.len() + 1, "row offsets")?;
        for (r, &(t, v)) in cell_rows.iter().enumerate() {
            triangle_base[r + 1] = triangle_base[r] + t as u64;
            interior_base[r + 1] = interior_base[r] + v as u64;
        }
        Ok(Counted { vertex_base, counts, triangle_base, interior_base })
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
}

/// Splits `s` into the disjoint, increasing windows `ranges` (start, end), dropping the gaps.
fn windows_mut<'s, T>(mut s: &'s mut [T], ranges: &[(usize, usize)]) -> Vec<&'s mut [T]> {
    let mut out = Vec::with_capacity(ranges.len());
    let mut at = 0;
    for &(a, b) in ranges {
        let (_, tail) = std::mem::take(&mut s).split_at_mut(a - at);
        let (window, tail) = tail.split_at_mut(b - a);
        out.push(window);
        s = tail;
        at = b;
    }
    out
}

/// `len` zeros, from zeroed memory (fresh pages from the system, no memset), or an error naming `what`.
fn zeroed<T: bytemuck::Zeroable + Copy>(len: usize, what: &'static str) -> Result<Vec<T>, PolygonizeError> {
    let bytes = (len as u64).saturating_mul(std::mem::size_of::<T>() as u64);
    if bytes > isize::MAX as u64 {
        return Err(PolygonizeError::OutOfMemory { what, bytes });
    }
    Ok(bytemuck::allocation::zeroed_vec(len))
}

/// `s` split into pieces of the given lengths when `on`, else `count` times `None`.
fn pieces_if<T>(on: bool, s: &mut [T], lengths: impl Iterator<Item = usize>, count: usize) -> Vec<Option<&mut [T]>> {
    if on { split_lengths(s, lengths).into_iter().map(Some).collect() } else { (0..count).map(|_| None).collect() }
}

/// Cell layers a chunk of the cells pass.
const CHUNK_LAYERS: usize = 4;

/// Meshes the volume: see the [module documentation](self). `held_bytes` is what the caller
/// already holds (for the memory limit); `check` sees the classification pass's range and NaN
/// flag before anything else is done, and may refuse the volume.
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
    let (nx, ny, nz) = (nx1 - 1, ny1 - 1, nz1 - 1);
    let words = nx1.div_ceil(64);
    let slice = nx1 * ny1;

    // 1. classify
    let mut bits: Vec<u64> = try_zeroed(ny1 * nz1 * words, "row masks")?;
    let scan = bits
        .par_chunks_mut(ny1 * words)
        .zip(vol.values.par_chunks(slice))
        .map(|(masks, plane)| {
            masks
                .chunks_mut(words)
                .zip(plane.chunks(nx1))
                .fold(Scan::EMPTY, |s, (m, row)| s.join(classify_row(row, level.from, m)))
        })
        .reduce(|| Scan::EMPTY, Scan::join);
    check(scan)?;
    let xvalid: Vec<u64> = (0..words)
        .map(|w| {
            let valid = nx.saturating_sub(64 * w).min(64);
            if valid == 64 { u64::MAX } else { (1u64 << valid) - 1 }
        })
        .collect();
    let eng = Engine { vol, level, n, words, bits, xvalid };

    // 2. count
    let Counted { vertex_base, counts, triangle_base, interior_base } = eng.count()?;
    let edge_vertices = vertex_base[counts.len()];
    let interior_vertices = interior_base[ny * nz];
    let vertices = edge_vertices + interior_vertices;
    let triangles = triangle_base[ny * nz];
    if vertices > u32::MAX as u64 {
        return Err(PolygonizeError::TooManyVertices { vertices });
    }
    let normals = want.gradient_normals || want.skimage_normals;
    let per_vertex = if normals { VERTEX_BYTES } else { VERTEX_BYTES / 2 } + 4 * want.values as u64 + 8 * want.edges as u64;
    let bookkeeping = (eng.bits.len() * 8 + counts.len() * (12 + 8) + triangle_base.len() * 16) as u64;
    let needed = held_bytes
        .saturating_add(bookkeeping)
        .saturating_add(vertices.saturating_mul(per_vertex))
        .saturating_add(triangles.saturating_mul(TRIANGLE_BYTES));
    if needed > max_bytes {
        return Err(PolygonizeError::TooLarge { cells: [nz, ny, nx], bytes: needed, limit: max_bytes });
    }

    // 3. vertices and cells, fused: a chunk of layers emits the vertices of its own point planes
    // and meshes its cells, row by row while the samples are in cache; chunks that share a point
    // plane (add into its vertices) run in different phases, even chunks first
    let (vn, tn) = (vertices as usize, triangles as usize);
    let ev = edge_vertices as usize;
    let mut positions: Vec<Vec3> = zeroed(vn, "vertex positions")?;
    let mut nrm: Vec<Vec3> = if normals { zeroed(vn, "vertex normals")? } else { Vec::new() };
    // the values are maxima over the cells around a vertex, from 0 (a range is never negative)
    let mut values: Vec<f32> = if want.values { zeroed(vn, "vertex values")? } else { Vec::new() };
    let mut edges: Vec<u64> = if want.edges { zeroed(vn, "vertex edges")? } else { Vec::new() };
    let mut tris: Vec<[u32; 3]> = zeroed(tn, "triangles")?;
    let chunks = nz.div_ceil(CHUNK_LAYERS);
    // chunk c: cell layers k0..k1, point planes k0..p1 (the last chunk also has plane nz)
    let layers = |c: usize| (c * CHUNK_LAYERS, ((c + 1) * CHUNK_LAYERS).min(nz));
    let planes = |c: usize| (c * CHUNK_LAYERS, if c + 1 == chunks { nz1 } else { (c + 1) * CHUNK_LAYERS });
    let lengths = |base: &[u64], per: usize, range: &dyn Fn(usize) -> (usize, usize)| -> Vec<usize> {
        (0..chunks)
            .map(|c| {
                let (a, b) = range(c);
                (base[b * per] - base[a * per]) as usize
            })
            .collect()
    };
    let own = lengths(&vertex_base, ny1, &planes);
    let interior = lengths(&interior_base, ny, &layers);
    let (edge_pos, int_pos) = positions.split_at_mut(ev);
    let (edge_nrm, int_nrm) = nrm.split_at_mut(if normals { ev } else { 0 });
    let (edge_codes, int_codes) = edges.split_at_mut(if want.edges { ev } else { 0 });
    let (edge_vals, int_vals) = values.split_at_mut(if want.values { ev } else { 0 });
    let mut pos_chunks = pieces_if(true, edge_pos, own.iter().copied(), chunks);
    let mut code_chunks = pieces_if(want.edges, edge_codes, own.iter().copied(), chunks);
    let mut tri_chunks = pieces_if(true, &mut tris, lengths(&triangle_base, ny, &layers).into_iter(), chunks);
    let mut int_pos_chunks = pieces_if(true, int_pos, interior.iter().copied(), chunks);
    let mut int_nrm_chunks = pieces_if(normals, int_nrm, interior.iter().copied(), chunks);
    let mut int_val_chunks = pieces_if(want.values, int_vals, interior.iter().copied(), chunks);
    let mut int_code_chunks = pieces_if(want.edges, int_codes, interior.iter().copied(), chunks);
    // the edge normals: emitted by their plane's chunk (gradient), or sums the cells add into
    // (scikit-image's)
    let (mut own_nrm_chunks, mut edge_nrm_acc) = if want.skimage_normals {
        ((0..chunks).map(|_| None).collect(), Some(edge_nrm))
    } else {
        (pieces_if(want.gradient_normals, edge_nrm, own.iter().copied(), chunks), None)
    };
    let mut edge_val_acc: Option<&mut [f32]> = want.values.then_some(edge_vals);
    // the vertices a chunk's cells touch: those of point planes k0..=k1
    let window = |c: usize| {
        let (k0, k1) = layers(c);
        (vertex_base[k0 * ny1] as usize, vertex_base[(k1 + 1) * ny1] as usize)
    };
    let pass = CellPass {
        eng: &eng,
        want,
        edge_vertices,
        counts: &counts,
        vertex_base: &vertex_base,
        interior_base: &interior_base,
    };
    let mut fallback = Vec::new();
    for phase in 0..2 {
        let cs: Vec<usize> = (phase..chunks).step_by(2).collect();
        let ranges: Vec<(usize, usize)> = cs.iter().map(|&c| window(c)).collect();
        let mut nrm_windows: Vec<Option<&mut [Vec3]>> = match edge_nrm_acc.as_deref_mut() {
            Some(s) => windows_mut(s, &ranges).into_iter().map(Some).collect(),
            None => cs.iter().map(|_| None).collect(),
        };
        let mut val_windows: Vec<Option<&mut [f32]>> = match edge_val_acc.as_deref_mut() {
            Some(s) => windows_mut(s, &ranges).into_iter().map(Some).collect(),
            None => cs.iter().map(|_| None).collect(),
        };
        let tasks: Vec<ChunkTask<'_>> = cs
            .iter()
            .enumerate()
            .map(|(w, &c)| ChunkTask {
                layers: layers(c),
                planes: planes(c),
                pos: pos_chunks[c].take().expect("each chunk once"),
                nrm: own_nrm_chunks[c].take(),
                codes: code_chunks[c].take(),
                window: ranges[w].0,
                acc_nrm: nrm_windows[w].take(),
                acc_val: val_windows[w].take(),
                tris: tri_chunks[c].take().expect("each chunk once"),
                int_pos: int_pos_chunks[c].take().expect("each chunk once"),
                int_nrm: int_nrm_chunks[c].take(),
                int_val: int_val_chunks[c].take(),
                int_code: int_code_chunks[c].take(),
            })
            .collect();
        let more: Vec<u32> = tasks.into_par_iter().map(|t| pass.run(t)).flatten().collect();
        fallback.extend(more);
    }

    // 4. scikit-image's normals: the sums, normalized
    if let Some(sums) = edge_nrm_acc {
        let slabs = (0..nz1).map(|k| (vertex_base[(k + 1) * ny1] - vertex_base[k * ny1]) as usize);
        split_lengths(sums, slabs).into_par_iter().enumerate().for_each(|(k, out)| {
            let mut o = 0usize;
            for j in 0..ny1 {
                let r = j + ny1 * k;
                eng.for_each_edge(r, counts[r], |axis, _, a, b| {
                    out[o] = (-out[o]).try_normalize().unwrap_or_else(|| {
                        // no gradient: along the edge, toward its lower value
                        let mut e = Vec3::ZERO;
                        e[2 - axis] = if vol.values[a] > vol.values[b] { 1.0 } else { -1.0 };
                        e
                    });
                    o += 1;
                });
            }
        });
    }

    let mut mesh = Mesh { positions, triangles: tris, normals: nrm };
    if !fallback.is_empty() && want.gradient_normals {
        fix_normals(&mut mesh, &fallback);
    }
    Ok(Output { mesh, values, edges })
}

/// What every chunk of the fused pass reads.
struct CellPass<'a> {
    eng: &'a Engine<'a>,
    want: Want,
    edge_vertices: u64,
    counts: &'a [[u32; 3]],
    vertex_base: &'a [u64],
    interior_base: &'a [u64],
}

/// One chunk of the fused pass and the parts of the output it writes.
struct ChunkTask<'a> {
    /// Its cell layers `k0..k1`.
    layers: (usize, usize),
    /// The point planes whose vertices it emits.
    planes: (usize, usize),
    /// Those vertices' positions, gradient normals and edge codes.
    pos: &'a mut [Vec3],
    nrm: Option<&'a mut [Vec3]>,
    codes: Option<&'a mut [u64]>,
    /// The first vertex of `acc_nrm` and `acc_val`.
    window: usize,
    /// The edge vertices of the chunk's cells, to add scikit-image's normals and values into.
    acc_nrm: Option<&'a mut [Vec3]>,
    acc_val: Option<&'a mut [f32]>,
    tris: &'a mut [[u32; 3]],
    int_pos: &'a mut [Vec3],
    int_nrm: Option<&'a mut [Vec3]>,
    int_val: Option<&'a mut [f32]>,
    int_code: Option<&'a mut [u64]>,
}

impl CellPass<'_> {
    /// The gradient normal of the vertex at fraction `t` on the edge from flat sample `a` to `b`
    /// along lattice `axis`; `None` where the gradient vanishes (then the provisional direction
    /// along the edge, toward its outside end, is returned as the error).
    #[inline]
    fn gradient_normal(&self, a: usize, b: usize, axis: usize, t: f64) -> Result<Vec3, Vec3> {
        let eng = self.eng;
        eng.gradient(a).lerp(eng.gradient(b), t).try_normalize().map(|g| g.as_vec3()).ok_or_else(|| {
            let mut e = Vec3::ZERO;
            e[2 - axis] = if eng.level.inside(eng.vol.values[a]) { 1.0 } else { -1.0 };
            e
        })
    }

    /// Runs one chunk; returns the vertices whose normal needs fixing.
    fn run(&self, mut task: ChunkTask<'_>) -> Vec<u32> {
        let eng = self.eng;
        let [nx1, ny1, _] = eng.n;
        let ny = ny1 - 1;
        let values = eng.vol.values;
        let offsets = eng.corner_offsets();
        let level = eng.level;
        let mut fallback = Vec::new();
        let (mut o, mut v, mut p) = (0usize, 0usize, 0usize);
        let (k0, k1) = task.layers;
        let first_own = self.vertex_base[task.planes.0 * ny1];
        let first_interior = self.edge_vertices + self.interior_base[k0 * ny];
        for k in task.planes.0..task.planes.1 {
            for j in 0..ny1 {
                let r0 = j + ny1 * k;
                // the vertices of point row (j, k)
                eng.for_each_edge(r0, self.counts[r0], |axis, x, a, b| {
                    let t = level.crossing(values[a], values[b]);
                    task.pos[p] = eng.position([x, j, k], axis, t);
                    if let Some(nrm) = task.nrm.as_deref_mut() {
                        nrm[p] = self.gradient_normal(a, b, axis, t).unwrap_or_else(|e| {
                            fallback.push((first_own + p as u64) as u32);
                            e
                        });
                    }
                    if let Some(codes) = task.codes.as_deref_mut() {
                        codes[p] = 3 * a as u64 + axis as u64;
                    }
                    p += 1;
                });
                if j == ny || k >= k1 {
                    continue;
                }
                // the cells of cell row (j, k)
                let r = [r0, r0 + 1, r0 + ny1, r0 + ny1 + 1];
                let base = nx1 * r0;
                let vb = |row: usize, axis: usize| -> u32 {
                    (self.vertex_base[row] + self.counts[row][..axis].iter().map(|&c| c as u64).sum::<u64>()) as u32
                };
                let xb = r.map(|q| vb(q, 0));
                let (yb0, yb2) = (vb(r[0], 1), vb(r[2], 1));
                let (zb0, zb1) = (vb(r[0], 2), vb(r[1], 2));
                // the one row of samples the next cell row reads first, ahead of time, where its
                // cells are likely mixed (near this row's)
                if j + 2 < ny1
                    && let Some((a, b)) = eng.mixed_span(r0)
                {
                    eng.prefetch_row(r0 + ny1 + 2, a, b);
                }
                // running counts of crossed edges before x: crossed edges lie only in mixed cells
                let mut cx = [0u32; 4];
                let (mut cy0, mut cy2, mut cz0, mut cz1) = (0u32, 0u32, 0u32, 0u32);
                eng.for_each_mixed_cell(r0, |i, mask| {
                    let flat = base + i;
                    let case = cell_case(mask, || eng.corner_phi(flat, &offsets));
                    let cr = case.crossed as u32;
                    let bit = |e: u32| (cr >> e) & 1;
                    // edge vertex ids 0..12, then the cell's interior vertices
                    let mut id = [0u32; 16];
                    for e in 0..4 {
                        id[e] = xb[e] + cx[e];
                    }
                    id[4] = yb0 + cy0;
                    id[5] = id[4] + bit(4);
                    id[6] = yb2 + cy2;
                    id[7] = id[6] + bit(6);
                    id[8] = zb0 + cz0;
                    id[9] = id[8] + bit(8);
                    id[10] = zb1 + cz1;
                    id[11] = id[10] + bit(10);
                    for (e, c) in cx.iter_mut().enumerate() {
                        *c += bit(e as u32);
                    }
                    cy0 += bit(4);
                    cy2 += bit(6);
                    cz0 += bit(8);
                    cz1 += bit(10);
                    if !eng.enabled(flat) {
                        return;
                    }
                    // the cell's samples, in corner order
                    let s: [f32; 8] = std::array::from_fn(|c| values[flat + offsets[c]]);
                    let range = if self.want.values {
                        let hi = s.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                        let lo = s.iter().copied().fold(f32::INFINITY, f32::min);
                        hi - lo
                    } else {
                        0.0
                    };
                    for (n, w) in case.interior.iter().enumerate() {
                        id[12 + n] = (first_interior + v as u64) as u32;
                        // the cell's edge vertices as they are emitted (the same arithmetic, so
                        // the same bits), wherever their plane's chunk is
                        let edge = |e: usize| {
                            let [lo, hi] = EDGE_CORNERS[e];
                            let (a, b) = (flat + offsets[lo], flat + offsets[hi]);
                            let t = level.crossing(s[lo], s[hi]);
                            let at = [i + (lo & 1), j + ((lo >> 1) & 1), k + (lo >> 2)];
                            (a, b, e / 4, t, at)
                        };
                        let point = interior_point(w, |e| {
                            let (_, _, axis, t, at) = edge(e);
                            eng.position(at, axis, t).to_array()
                        });
                        task.int_pos[v] = Vec3::from_array(point);
                        if let Some(int_nrm) = task.int_nrm.as_deref_mut() {
                            int_nrm[v] = if self.want.skimage_normals {
                                // the mean over the cell's corners of scikit-image's corner gradients
                                let mut g = DVec3::ZERO;
                                for (c, &sc) in s.iter().enumerate() {
                                    for a in 0..3 {
                                        // lattice axis a is array axis 2 − a
                                        g[2 - a] += if (c >> a) & 1 == 1 { sc as f64 } else { -(sc as f64) };
                                    }
                                }
                                (-g).try_normalize().map_or(Vec3::X, |n| n.as_vec3())
                            } else {
                                // the weighted mean of the edge vertices' normals
                                let mean = interior_point(w, |e| {
                                    let (a, b, axis, t, _) = edge(e);
                                    self.gradient_normal(a, b, axis, t).unwrap_or_else(|e| e).to_array()
                                });
                                Vec3::from_array(mean).try_normalize().unwrap_or_else(|| {
                                    fallback.push(id[12 + n]);
                                    Vec3::X
                                })
                            };
                        }
                        if let Some(int_val) = task.int_val.as_deref_mut() {
                            int_val[v] = range;
                        }
                        if let Some(int_code) = task.int_code.as_deref_mut() {
                            int_code[v] = INTERIOR_CODE | flat as u64;
                        }
                        v += 1;
                    }
                    for t in case.triangles {
                        let [a, b, c] = t.map(|e| id[e as usize]);
                        task.tris[o] = if self.want.flip { [a, c, b] } else { [a, b, c] };
                        o += 1;
                    }
                    if let Some(acc) = task.acc_val.as_deref_mut() {
                        let mut m = cr;
                        while m != 0 {
                            let e = m.trailing_zeros() as usize;
                            m &= m - 1;
                            let slot = &mut acc[id[e] as usize - task.window];
                            *slot = slot.max(range);
                        }
                    }
                    if let Some(acc) = task.acc_nrm.as_deref_mut() {
                        // scikit-image's corner gradients, by differences of the cell's samples
                        // (array order); it reads corner (x, 1, z)'s at (x, 1, 1 − z)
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
                            acc[id[e] as usize - task.window] += uses[e] as f32 * ((1.0 - tt) * g[lo] + tt * g[hi]);
                        }
                    }
                });
                debug_assert!(cx.iter().zip(r).all(|(&c, row)| c == self.counts[row][0]));
            }
        }
        debug_assert_eq!(p, task.pos.len());
        debug_assert_eq!(o, task.tris.len());
        debug_assert_eq!(v, task.int_pos.len());
        fallback
    }
}
