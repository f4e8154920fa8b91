//! The marching cubes engine for sampled volumes: Flying Edges (Schroeder, Maynard and Geveci
//! 2015) on bit masks.
//!
//! The volume is read once from memory. Every x-row of samples becomes a bit mask of its inside
//! samples, 64 to a word (eight samples an AVX2 comparison where the CPU has it: see `classify.rs`), finding the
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
//! below them: the cell's case ([`crate::cell::cell_case`], the triangulation every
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

use super::assemble::assemble;
use super::classify::classify_row;
use super::slab::{SLAB_PLANES, Slab, mesh_slab};
use crate::PolygonizeError;
use glam::{DVec3, Vec3};
use isotrace_geom::cpu::Avx2;
use isotrace_mesh::Mesh;
use rayon::prelude::*;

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
    /// crosses: exactly 0 or 1 where an end is at the level; at the finite end of an edge from an
    /// infinite sample (whose interpolant is at any finite level there), halfway between two.
    #[inline]
    pub(crate) fn crossing(&self, va: f32, vb: f32) -> f64 {
        let (va, vb) = (va as f64, vb as f64);
        if va == self.level {
            return 0.0;
        }
        if vb == self.level {
            return 1.0;
        }
        let t = (self.level - va) / (vb - va);
        if t.is_nan() {
            // ∞ / ∞: an infinite va (a finite one with an infinite vb gives 0, at va)
            return if vb.is_finite() { 1.0 } else { 0.5 };
        }
        t.clamp(0.0, 1.0)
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
    /// No samples: an empty range, no NaN.
    pub(super) const EMPTY: Scan = Scan { lo: f32::INFINITY, hi: f32::NEG_INFINITY, nan: false };

    /// The range and NaN flag of both.
    pub(super) fn join(self, o: Scan) -> Scan {
        Scan { lo: self.lo.min(o.lo), hi: self.hi.max(o.hi), nan: self.nan | o.nan }
    }
}

/// Bit `i` of the result is bit `i + 1` of the mask `m` (word `w` of it).
#[inline(always)]
fn shr1(m: &[u64], w: usize) -> u64 {
    (m[w] >> 1) | m.get(w + 1).map_or(0, |n| n << 63)
}

/// The row masks of a run of point planes.
pub(super) struct Masks {
    /// The first plane held.
    pub(super) first: usize,
    /// Words per row, rows per plane.
    pub(super) words: usize,
    pub(super) ny1: usize,
    /// The rows' masks, `words` a row, plane after plane from `first`.
    pub(super) bits: Vec<u64>,
}

impl Masks {
    /// The mask of point row `r` (global: j + ny1 · k).
    #[inline(always)]
    pub(super) fn row(&self, r: usize) -> &[u64] {
        let local = r - self.first * self.ny1;
        &self.bits[local * self.words..(local + 1) * self.words]
    }
}

/// The fixed facts of one run.
pub(super) struct Engine<'a> {
    /// The (sub-sampled) volume.
    pub(super) vol: &'a Volume<'a>,
    /// How a sample compares with the level.
    pub(super) level: Level,
    /// What to compute besides positions and triangles.
    pub(super) want: Want,
    /// Lattice points per axis (x fastest).
    pub(super) n: [usize; 3],
    /// Words per row mask.
    pub(super) words: usize,
    /// The valid x-edge bits of each word (edge i joins points i and i + 1 < nx + 1).
    xvalid: Vec<u64>,
    /// The flat offsets of a cell's eight corners from its lowest point, in corner order.
    pub(super) offsets: [usize; 8],
    /// The AVX2 token for the classification, when the CPU has it.
    simd: Option<Avx2>,
}

/// The two corners (in corner order) of each of a cell's 12 edges; edge `4 · axis + du + 2 · dv`
/// runs along `axis` from the corner at offsets `du`, `dv` along the other two axes in order.
pub(super) const EDGE_CORNERS: [[usize; 2]; 12] = {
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
pub(super) const FOREIGN: u32 = 1 << 30;
pub(super) const INTERIOR: u32 = 1 << 31;
pub(super) const ID_FLAGS: u32 = FOREIGN | INTERIOR;

impl Engine<'_> {
    /// Whether the cell whose lowest point has flat index `flat` is meshed.
    #[inline(always)]
    pub(super) fn enabled(&self, flat: usize) -> bool {
        let [nx1, ny1, _] = self.n;
        self.vol.mask.is_none_or(|m| m[flat + 1 + nx1 + nx1 * ny1])
    }

    /// Classifies point plane `k` into `out` (its rows' masks).
    pub(super) fn classify_plane(&self, k: usize, out: &mut [u64]) -> Scan {
        let [nx1, ny1, _] = self.n;
        let plane = &self.vol.values[k * nx1 * ny1..(k + 1) * nx1 * ny1];
        out.chunks_mut(self.words)
            .zip(plane.chunks(nx1))
            .fold(Scan::EMPTY, |s, (m, row)| s.join(classify_row(self.simd, row, self.level.from, m)))
    }

    /// The crossed x-, y- and z-edges starting on point row `r` = (j, k).
    pub(super) fn row_counts(&self, m: &Masks, r: usize, j: usize, k: usize) -> [u32; 3] {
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
    pub(super) fn for_each_edge(
        &self,
        m: &Masks,
        r: usize,
        counts: [u32; 3],
        mut f: impl FnMut(usize, usize, usize, usize),
    ) {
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
    pub(super) fn for_each_mixed_cell(&self, m: &Masks, r: usize, mut f: impl FnMut(usize, usize)) {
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
    pub(super) fn corner_phi(&self, flat: usize) -> [f32; 8] {
        std::array::from_fn(|c| self.level.phi(self.vol.values[flat + self.offsets[c]]))
    }

    /// The position of the vertex at fraction `t` along the edge from lattice point (x, y, z)
    /// (array index (z, y, x)) along lattice `axis`.
    #[inline]
    pub(super) fn position(&self, [x, y, z]: [usize; 3], axis: usize, t: f64) -> Vec3 {
        let (o, s) = (self.vol.origin, self.vol.spacing);
        let mut q = [o[0] + z as f64 * s[0], o[1] + y as f64 * s[1], o[2] + x as f64 * s[2]];
        // (index + t) · spacing, so that the far end of one edge (t = 1) and the near end of the
        // next (t = 0) land on exactly the same point
        let d = 2 - axis;
        q[d] = o[d] + ([z, y, x][d] as f64 + t) * s[d];
        DVec3::from_array(q).as_vec3()
    }

    /// ∇φ at flat sample `p` by central differences (one-sided at the faces), in world units.
    pub(super) fn gradient(&self, p: usize) -> DVec3 {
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
    pub(super) fn gradient_normal(&self, a: usize, b: usize, axis: usize, t: f64) -> Result<Vec3, Vec3> {
        self.gradient(a).lerp(self.gradient(b), t).try_normalize().map(|g| g.as_vec3()).ok_or_else(|| {
            let mut e = Vec3::ZERO;
            e[2 - axis] = if self.level.inside(self.vol.values[a]) { 1.0 } else { -1.0 };
            e
        })
    }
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
    let eng = Engine { vol, level, want, n, words, xvalid, offsets, simd: Avx2::get() };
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
