//! Marching cubes of sampled volumes with every option of scikit-image's
//! `measure.marching_cubes` ([`marching_cubes_volume_ext`]), so that `isotrace.marching_cubes` can
//! stand in for it: an iso level defaulting to the middle of the data's range, sub-sampling by a
//! step, a mask of the cells to mesh, removal of degenerate triangles, a choice of which way the
//! triangles face, per-vertex values, and scikit-image's normals.
//!
//! The surface is the one of the marching cubes core ([`crate::marching_cubes()`]: Lorensen and
//! Cline 1987 in the Flying Edges form of Schroeder, Maynard and Geveci 2015, with the case table
//! of [`crate::table`]); scikit-image's default method follows Lewiner, Lopes, Vieira and Tavares
//! 2003 ("Efficient implementation of Marching Cubes' cases with topological guarantees"), whose
//! asymptotic decider and interior tests are close to ours ([`crate::decider`]) but split some
//! ambiguous cells differently and place tunnel vertices elsewhere (cell centres, where ours are
//! weighted means of the edge vertices). Where no cell is ambiguous the two give the same
//! triangles; on white noise the counts differ by 0.5 to 1.6 % (the Python tests measure it).
//!
//! What scikit-image's documentation and behaviour define, and this module reproduces:
//! - **Coordinates**: a vertex is at `origin + (i, j, k) · spacing` in the array's index order.
//! - **Inside**: with [`VolumeOptions::at_level_inside`] false, a sample equal to the level is
//!   outside (the object is `value > level`), as in scikit-image.
//! - **Step**: `step = s` meshes the samples `volume[::s, ::s, ::s]` with `spacing · s`.
//! - **Mask**: cell `(i, j, k)` (its lowest sample at `(i, j, k)`) is meshed when the mask is true
//!   at its highest sample, `(i + 1, j + 1, k + 1)` (with a step, `(i + s, j + s, k + s)`).
//!   Vertices that no meshed cell uses are dropped.
//! - **Values**: a vertex's value is the largest range (max − min of its eight samples) among the
//!   meshed cells around its edge.
//! - **Normals** ([`VolumeNormals::Skimage`]): every triangle adds, at each of its vertices, the
//!   gradient of its own cell interpolated along the vertex's edge, `(1 − t) g(a) + t g(b)`, in index
//!   units (the spacing does not enter), each corner's gradient taken by differences between the
//!   cell's own samples; the sum, negated (toward decreasing values) and normalized, is the normal.
//!   scikit-image reads the gradient of a corner `(x, 1, z)` of a cell (cell-local, in index
//!   order) at the corner `(x, 1, 1 − z)`; that is reproduced as well, since the point is to give
//!   the same normals. A vertex where our table and Lewiner's triangulate a cell differently
//!   weighs that cell's gradient differently, so its normal differs slightly.
//! - **Degenerate triangles**: a sample exactly at the level puts the vertices of its edges on
//!   it; [`VolumeOptions::drop_degenerate`] merges those vertices and removes the triangles that
//!   collapse, which keeps the mesh closed.

use crate::grid::{bookkeeping_bytes, mesh_allowance};
use crate::marching_cubes::{
    Extract, INTERIOR_CODE, Reporter, Row, Source, VolumeSource, cell_case, extract_with_edges, try_zeroed,
};
use crate::{DEFAULT_MAX_BYTES, PolygonizeError};
use glam::{DVec3, Vec3};
use isotrace_mesh::Mesh;
use rayon::prelude::*;
use std::borrow::Cow;
use std::collections::HashMap;

/// Which way the triangles face: where their right-hand (counter-clockwise) normals point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Facing {
    /// Toward decreasing values: outward for a density that is high inside (scikit-image's
    /// `gradient_direction="ascent"`).
    #[default]
    Decreasing,
    /// Toward increasing values (scikit-image's default, `gradient_direction="descent"`).
    Increasing,
}

/// How the vertex normals of a volume mesh are computed. Every kind points toward decreasing values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum VolumeNormals {
    /// No normals (the mesh's `normals` is empty).
    None,
    /// The gradient by central differences (one-sided at the faces), in world units, interpolated
    /// along the edge.
    #[default]
    Gradient,
    /// scikit-image's normals (see the [module documentation](self)), in index units.
    Skimage,
}

/// The options of [`marching_cubes_volume_ext`]; build them with struct update syntax from
/// [`VolumeOptions::default`] or [`VolumeOptions::skimage`].
#[derive(Clone, Debug, PartialEq)]
pub struct VolumeOptions<'a> {
    /// The iso level; `None` means the middle of the data's range, (min + max) / 2. It is kept in
    /// f64 (the samples are f32), as scikit-image does: vertices interpolate
    /// `t = (level − a) / (b − a)` in f64.
    pub level: Option<f64>,
    /// The distance between samples along each array axis (default 1).
    pub spacing: [f32; 3],
    /// The position of sample (0, 0, 0) (default 0).
    pub origin: [f32; 3],
    /// Mesh every `step`-th sample along each axis (default 1: all of them).
    pub step: usize,
    /// One flag per sample, in the volume's order: the cell whose highest sample it is is meshed
    /// only where it is true (default: every cell).
    pub mask: Option<&'a [bool]>,
    /// Whether a sample exactly at the level is inside the object (default true: the object is
    /// `value ≥ level`; scikit-image's is `value > level`).
    pub at_level_inside: bool,
    /// Which way the triangles face (default [`Facing::Decreasing`]).
    pub facing: Facing,
    /// The vertex normals (default [`VolumeNormals::Gradient`]).
    pub normals: VolumeNormals,
    /// Compute per-vertex values ([`VolumeMesh::values`]; default false).
    pub values: bool,
    /// Merge the vertices that a sample exactly at the level makes coincide and remove the
    /// triangles that collapse (default false).
    pub drop_degenerate: bool,
    /// Refuse volumes whose mesh would need more memory than this (default [`DEFAULT_MAX_BYTES`]).
    pub max_bytes: u64,
}

impl Default for VolumeOptions<'_> {
    fn default() -> Self {
        Self {
            level: None,
            spacing: [1.0; 3],
            origin: [0.0; 3],
            step: 1,
            mask: None,
            at_level_inside: true,
            facing: Facing::Decreasing,
            normals: VolumeNormals::Gradient,
            values: false,
            drop_degenerate: false,
            max_bytes: DEFAULT_MAX_BYTES,
        }
    }
}

impl VolumeOptions<'_> {
    /// scikit-image's conventions: the object is `value > level`, triangles face increasing values
    /// (its `gradient_direction="descent"`), its normals, and per-vertex values.
    pub fn skimage() -> Self {
        Self {
            at_level_inside: false,
            facing: Facing::Increasing,
            normals: VolumeNormals::Skimage,
            values: true,
            ..Self::default()
        }
    }
}

/// A volume's mesh and what comes with it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VolumeMesh {
    /// The mesh: positions in world units, triangles facing as asked, unit normals.
    pub mesh: Mesh,
    /// Per vertex, the largest range of the samples of a meshed cell around it (empty unless
    /// [`VolumeOptions::values`]).
    pub values: Vec<f32>,
    /// The level used.
    pub level: f64,
}

/// The smallest and largest value of a volume, or the flat index of its first NaN.
fn value_range(values: &[f32]) -> Result<(f32, f32), usize> {
    const CHUNK: usize = 1 << 16;
    let (lo, hi, nan) = values
        .par_chunks(CHUNK)
        .map(|s| {
            // written to vectorize: min/max ignore NaN, which is looked for separately
            let (mut lo, mut hi, mut nan) = (f32::INFINITY, f32::NEG_INFINITY, false);
            for &v in s {
                lo = lo.min(v);
                hi = hi.max(v);
                nan |= v.is_nan();
            }
            (lo, hi, nan)
        })
        .reduce(|| (f32::INFINITY, f32::NEG_INFINITY, false), |a, b| (a.0.min(b.0), a.1.max(b.1), a.2 | b.2));
    if nan {
        return Err(values.par_iter().position_first(|v| v.is_nan()).expect("a NaN was seen"));
    }
    Ok((lo, hi))
}

/// Every `step`-th sample of a C-order volume along each axis.
fn subsample<T: Copy + Send + Sync + Default>(values: &[T], dims: [usize; 3], step: usize) -> Vec<T> {
    let sub = dims.map(|d| (d - 1) / step + 1);
    let mut out = vec![T::default(); sub.iter().product()];
    out.par_chunks_mut(sub[1] * sub[2]).enumerate().for_each(|(i, plane)| {
        for j in 0..sub[1] {
            let src = (i * step * dims[1] + j * step) * dims[2];
            for (k, v) in plane[j * sub[2]..(j + 1) * sub[2]].iter_mut().enumerate() {
                *v = values[src + k * step];
            }
        }
    });
    out
}

/// The volume as the marching cubes core sees it: φ = level − value (made positive where a sample
/// at the level counts as outside), cells switched off by the mask.
struct Sampled<'a> {
    vol: VolumeSource<'a>,
    level: f64,
    /// The smallest f32 that is inside: φ = `inside_from` − value is ≤ 0 exactly for the samples
    /// inside (f32 subtraction keeps the sign), so the hot loops compare in f32. `None` when that
    /// f32 would be infinite (a level at the top of f32's range), where φ is taken in f64.
    inside_from: Option<f32>,
    mask: Option<&'a [bool]>,
    strict: bool,
}

/// The smallest f32 above `level` (`strict`) or at least `level`, if finite.
fn smallest_f32_inside(level: f64, strict: bool) -> Option<f32> {
    let f = level as f32;
    let from = if (f as f64) > level || (!strict && f as f64 == level) { f } else { f.next_up() };
    from.is_finite().then_some(from)
}

impl Sampled<'_> {
    /// The flat index of array sample (i, j, k).
    #[inline]
    fn flat(&self, ijk: [usize; 3]) -> usize {
        (ijk[0] * self.vol.dims[1] + ijk[1]) * self.vol.dims[2] + ijk[2]
    }

    /// The fraction along the edge from flat sample `a` to flat sample `b` where the surface
    /// crosses: exactly 0 or 1 where an end is at the level.
    #[inline]
    fn crossing(&self, a: usize, b: usize) -> f64 {
        self.crossing_values(self.vol.values[a], self.vol.values[b])
    }

    /// [`Sampled::crossing`] of the edge between samples of these values.
    #[inline]
    fn crossing_values(&self, va: f32, vb: f32) -> f64 {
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

impl Sampled<'_> {
    /// Whether a sample of this value is inside (φ ≤ 0).
    #[inline]
    fn inside_value(&self, v: f32) -> bool {
        match self.inside_from {
            Some(from) => v >= from,
            None if self.strict => v as f64 > self.level,
            None => v as f64 >= self.level,
        }
    }
}

impl Source for Sampled<'_> {
    #[inline]
    fn phi(&self, idx: usize) -> f32 {
        if let Some(from) = self.inside_from {
            return (from - self.vol.values[idx]).clamp(-f32::MAX, f32::MAX);
        }
        let d = self.level - self.vol.values[idx] as f64;
        if d == 0.0 {
            return if self.strict { f32::MIN_POSITIVE } else { 0.0 };
        }
        // keep the sign of tiny differences that f32 would round to zero
        let p = (d as f32).clamp(-f32::MAX, f32::MAX);
        if p == 0.0 { f32::MIN_POSITIVE.copysign(d as f32) } else { p }
    }

    fn vertex(&self, p: [usize; 3], axis: usize, _t: f64, normal: bool) -> (Vec3, Vec3) {
        // lattice (a, b, c), a fastest, is the array's (k, j, i)
        let ijk0 = [p[2], p[1], p[0]];
        let d = 2 - axis;
        let mut ijk1 = ijk0;
        ijk1[d] += 1;
        let t = self.crossing(self.flat(ijk0), self.flat(ijk1));
        // (index + t) · spacing: the far end of one edge (t = 1) and the near end of the next
        // (t = 0) land on exactly the same point
        let mut q = [0.0; 3];
        for w in 0..3 {
            let x = ijk0[w] as f64 + if w == d { t } else { 0.0 };
            q[w] = self.vol.origin[w] + x * self.vol.spacing[w];
        }
        let n = if normal {
            let g = self.vol.gradient(ijk0).lerp(self.vol.gradient(ijk1), t);
            g.try_normalize().map_or(Vec3::ZERO, |g| g.as_vec3())
        } else {
            Vec3::ZERO
        };
        (DVec3::from_array(q).as_vec3(), n)
    }

    fn axis_direction(&self, axis: usize) -> Vec3 {
        Vec3::AXES[2 - axis]
    }

    #[inline]
    fn cell_enabled(&self, cell: [usize; 3]) -> bool {
        match self.mask {
            None => true,
            // the cell's highest sample, array (i + 1, j + 1, k + 1)
            Some(m) => m[self.flat([cell[2] + 1, cell[1] + 1, cell[0] + 1])],
        }
    }
}

/// Per vertex, what the cells around its edge give: scikit-image's normal and value.
fn cell_attributes(src: &Sampled<'_>, edges: &[u64], normals: bool, values: bool) -> (Vec<Vec3>, Vec<f32>) {
    let dims = src.vol.dims;
    let n = [dims[2], dims[1], dims[0]];
    // the flat stride of each lattice axis (lattice axis a is array axis 2 − a)
    let stride = [1isize, dims[2] as isize, (dims[1] * dims[2]) as isize];
    let samples = src.vol.values;
    // φ at lattice point (x, y, z), as the mesh's triangulation read it
    let phi_at = |x: usize, y: usize, z: usize| src.phi(x + n[0] * (y + n[1] * z));
    let per_vertex = |&code: &u64| -> (Vec3, f32) {
        if code & INTERIOR_CODE != 0 {
            // an interior vertex of an ambiguous cell: the cell's range, and the mean over its
            // corners of scikit-image's corner gradients (differences of the cell's samples)
            let flat = (code & !INTERIOR_CODE) as usize;
            let p = [flat % n[0], (flat / n[0]) % n[1], flat / (n[0] * n[1])];
            let at = |l: [usize; 3]| samples[p[0] + l[0] + n[0] * (p[1] + l[1] + n[1] * (p[2] + l[2]))];
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            let mut g = DVec3::ZERO;
            for c in 0..8 {
                let l = [c & 1, (c >> 1) & 1, c >> 2];
                let v = at(l) as f64;
                lo = lo.min(v as f32);
                hi = hi.max(v as f32);
                // lattice axis a is array axis 2 − a
                for (a, &la) in l.iter().enumerate() {
                    g[2 - a] += if la == 1 { v } else { -v };
                }
            }
            let normal = if normals { (-g).try_normalize().map_or(Vec3::X, |n| n.as_vec3()) } else { Vec3::ZERO };
            return (normal, if values { hi - lo } else { f32::NEG_INFINITY });
        }
        // the lattice's flat index is the array's C-order index
        let (flat, axis) = ((code / 3) as usize, (code % 3) as usize);
        let p = [flat % n[0], (flat / n[0]) % n[1], flat / (n[0] * n[1])];
        let (u, v) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        // the samples around the edge, read once: nb[1 + du][1 + dv][de] at offsets du, dv ∈ {−1, 0, 1}
        // along lattice axes u, v and de ∈ {0, 1} along the edge
        let has = |w: usize, d: isize| if d < 0 { p[w] > 0 } else { d == 0 || p[w] + 1 < n[w] };
        let mut nb = [[[0f32; 2]; 3]; 3];
        for (a, plane) in nb.iter_mut().enumerate() {
            let du = a as isize - 1;
            if !has(u, du) {
                continue;
            }
            for (b, pair) in plane.iter_mut().enumerate() {
                let dv = b as isize - 1;
                if !has(v, dv) {
                    continue;
                }
                let at = flat as isize + du * stride[u] + dv * stride[v];
                pair[0] = samples[at as usize];
                pair[1] = samples[(at + stride[axis]) as usize];
            }
        }
        let (va, vb) = (nb[1][1][0], nb[1][1][1]);
        let t = src.crossing_values(va, vb);
        let mut sum = DVec3::ZERO;
        let mut range = f32::NEG_INFINITY;
        for (du, dv) in [(0usize, 0usize), (1, 0), (0, 1), (1, 1)] {
            if p[u] < du || p[v] < dv || p[u] - du + 1 >= n[u] || p[v] - dv + 1 >= n[v] {
                continue;
            }
            let mut cell = p;
            cell[u] -= du;
            cell[v] -= dv;
            if !src.cell_enabled(cell) {
                continue;
            }
            // the cell's samples in array order: s[x][y][z] at array offsets (x, y, z) from its lowest
            // sample; lattice coordinate l on axis w sits at nb offset l − du (w = u), l − dv (w = v)
            let mut s = [[[0f32; 2]; 2]; 2];
            let mut case = 0usize;
            for (x, plane) in s.iter_mut().enumerate() {
                for (y, pair) in plane.iter_mut().enumerate() {
                    for (z, out) in pair.iter_mut().enumerate() {
                        let l = [z, y, x]; // lattice coordinates in the cell
                        let val = nb[l[u] + 1 - du][l[v] + 1 - dv][l[axis]];
                        *out = val;
                        if src.inside_value(val) {
                            case |= 1 << (z | y << 1 | x << 2); // table corner: lattice bits
                        }
                    }
                }
            }
            if values {
                let flat_s = s.as_flattened().as_flattened();
                let hi = flat_s.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                let lo = flat_s.iter().copied().fold(f32::INFINITY, f32::min);
                range = range.max(hi - lo);
            }
            if !normals {
                continue;
            }
            // how many of the cell's triangles (as the mesh decided them) use this edge
            let edge = (4 * axis + du + 2 * dv) as u8;
            let decided = cell_case(case, || {
                std::array::from_fn(|c| phi_at(cell[0] + (c & 1), cell[1] + ((c >> 1) & 1), cell[2] + (c >> 2)))
            });
            let count = decided.triangles.iter().filter(|t| t.contains(&edge)).count();
            if count == 0 {
                continue;
            }
            // the edge's ends in cell-local array order
            let mut lo = [0usize; 3];
            lo[2 - u] = du;
            lo[2 - v] = dv;
            let mut hi = lo;
            hi[2 - axis] = 1;
            let g = |c: [usize; 3]| {
                // scikit-image reads corner (x, 1, z)'s gradient at (x, 1, 1 − z)
                let [x, y, mut z] = c;
                if y == 1 {
                    z = 1 - z;
                }
                DVec3::new(
                    (s[1][y][z] - s[0][y][z]) as f64,
                    (s[x][1][z] - s[x][0][z]) as f64,
                    (s[x][y][1] - s[x][y][0]) as f64,
                )
            };
            sum += count as f64 * ((1.0 - t) * g(lo) + t * g(hi));
        }
        let normal = if normals {
            (-sum).try_normalize().map_or_else(
                || {
                    // no gradient: along the edge, toward its lower value
                    let mut e = Vec3::ZERO;
                    e[2 - axis] = if va > vb { 1.0 } else { -1.0 };
                    e
                },
                |n| n.as_vec3(),
            )
        } else {
            Vec3::ZERO
        };
        (normal, range)
    };
    let both: Vec<(Vec3, f32)> = edges.par_iter().map(per_vertex).collect();
    let normals = if normals { both.iter().map(|b| b.0).collect() } else { Vec::new() };
    let values = if values { both.iter().map(|b| b.1).collect() } else { Vec::new() };
    (normals, values)
}

/// Merges the vertices that sit on one sample (their edge's end is at the level), removes the
/// triangles that repeat a vertex, then drops the vertices no triangle uses. Merged vertices keep
/// the largest value and the average normal.
fn compact(out: &mut VolumeMesh, edges: &[u64], src: &Sampled<'_>, merge: bool) {
    let n_vertices = out.mesh.positions.len();
    let mut target: Vec<u32> = (0..n_vertices as u32).collect();
    if merge {
        let level = src.level;
        let dims = src.vol.dims;
        let strides = [1usize, dims[2], dims[1] * dims[2]]; // lattice axis → flat stride
        let mut at_sample: HashMap<usize, u32> = HashMap::new();
        for (v, &code) in edges.iter().enumerate() {
            if code & INTERIOR_CODE != 0 {
                continue;
            }
            let (a, axis) = ((code / 3) as usize, (code % 3) as usize);
            let b = a + strides[axis];
            let sample = if src.vol.values[a] as f64 == level {
                a
            } else if src.vol.values[b] as f64 == level {
                b
            } else {
                continue;
            };
            target[v] = *at_sample.entry(sample).or_insert(v as u32);
        }
    }
    let mesh = &mut out.mesh;
    mesh.triangles = mesh
        .triangles
        .iter()
        .map(|t| t.map(|v| target[v as usize]))
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    // gather merged attributes on the kept vertex
    if merge {
        let has_normals = !mesh.normals.is_empty();
        let mut sums: HashMap<u32, Vec3> = HashMap::new();
        for (v, &t) in target.iter().enumerate() {
            let t = t as usize;
            if t != v {
                if !out.values.is_empty() {
                    out.values[t] = out.values[t].max(out.values[v]);
                }
                if has_normals {
                    *sums.entry(t as u32).or_insert(mesh.normals[t]) += mesh.normals[v];
                }
            }
        }
        for (t, s) in sums {
            if let Some(n) = s.try_normalize() {
                mesh.normals[t as usize] = n;
            }
        }
    }
    let mut used = vec![false; n_vertices];
    for t in &mesh.triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    let mut index = vec![u32::MAX; n_vertices];
    let mut next = 0u32;
    for v in 0..n_vertices {
        if used[v] {
            index[v] = next;
            next += 1;
        }
    }
    if next as usize == n_vertices {
        return;
    }
    let keep = |v: &usize| used[*v];
    mesh.positions = (0..n_vertices).filter(keep).map(|v| mesh.positions[v]).collect();
    if !mesh.normals.is_empty() {
        mesh.normals = (0..n_vertices).filter(keep).map(|v| mesh.normals[v]).collect();
    }
    if !out.values.is_empty() {
        out.values = (0..n_vertices).filter(keep).map(|v| out.values[v]).collect();
    }
    for t in &mut mesh.triangles {
        *t = t.map(|v| index[v as usize]);
    }
}

/// Meshes the isosurface of a sampled volume with the options of scikit-image's
/// `measure.marching_cubes` (see the [module documentation](self) for what each means).
///
/// `values` is the volume in C order (numpy C-contiguous): `values[(i · dims[1] + j) · dims[2] + k]`,
/// k fastest. Refuses (with a [`PolygonizeError`]) dimensions that do not fit the values or have
/// an axis under 2 samples, a volume holding NaN (naming the first NaN's index in memory order),
/// a level outside the data's range, a step of 0, a mask of another size, and spacing or origin
/// that are not finite (spacing must be positive). A volume whose step leaves fewer than 2 samples
/// on an axis gives an empty mesh.
///
/// ```
/// use isotrace_polygonize::{marching_cubes_volume_ext, VolumeOptions};
/// // a ball of radius 5 in a 16³ distance volume
/// let n = 16;
/// let d: Vec<f32> = (0..n * n * n)
///     .map(|f| {
///         let (i, j, k) = (f / (n * n), (f / n) % n, f % n);
///         let r2 = [i, j, k].iter().map(|&x| (x as f32 - 7.5).powi(2)).sum::<f32>();
///         r2.sqrt()
///     })
///     .collect();
/// let out = marching_cubes_volume_ext(&d, [n, n, n], &VolumeOptions { level: Some(5.0), ..VolumeOptions::skimage() })?;
/// assert!(out.mesh.is_watertight());
/// assert_eq!(out.values.len(), out.mesh.vertex_count());
/// # Ok::<(), isotrace_polygonize::PolygonizeError>(())
/// ```
pub fn marching_cubes_volume_ext(
    values: &[f32],
    dims: [usize; 3],
    options: &VolumeOptions<'_>,
) -> Result<VolumeMesh, PolygonizeError> {
    let len = values.len();
    if dims.iter().any(|&d| d < 2) {
        return Err(PolygonizeError::BadDims { dims, len, reason: "every axis needs at least 2 samples" });
    }
    if dims.iter().try_fold(1usize, |n, &d| n.checked_mul(d)) != Some(len) {
        return Err(PolygonizeError::BadDims { dims, len, reason: "their product is not the number of values" });
    }
    let (spacing, origin) = (options.spacing, options.origin);
    if !spacing.iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(PolygonizeError::BadParameter {
            name: "spacing",
            value: format!("{spacing:?}"),
            expected: "three positive finite numbers",
        });
    }
    if !origin.iter().all(|o| o.is_finite()) {
        return Err(PolygonizeError::BadParameter { name: "origin", value: format!("{origin:?}"), expected: "three finite numbers" });
    }
    let step = options.step;
    if step == 0 {
        return Err(PolygonizeError::BadParameter { name: "step", value: "0".into(), expected: "at least 1" });
    }
    if let Some(m) = options.mask
        && m.len() != len
    {
        return Err(PolygonizeError::BadParameter {
            name: "mask",
            value: format!("{} flags for {len} samples", m.len()),
            expected: "one flag per sample of the volume (the same shape)",
        });
    }
    if let Some(level) = options.level
        && !level.is_finite()
    {
        return Err(PolygonizeError::BadParameter { name: "level", value: level.to_string(), expected: "a finite number" });
    }
    let nan_at = |idx: usize| {
        let index = [idx / (dims[1] * dims[2]), (idx / dims[2]) % dims[1], idx % dims[2]];
        let position = [0, 1, 2].map(|d| origin[d] as f64 + index[d] as f64 * spacing[d] as f64);
        PolygonizeError::NonFinite { what: "the volume", index, position }
    };
    let within = |level: f64, (min, max): (f32, f32)| {
        if level < min as f64 || level > max as f64 {
            return Err(PolygonizeError::LevelOutsideRange { level, min: min as f64, max: max as f64 });
        }
        Ok(())
    };
    // with a level and every sample meshed, the range (and NaN) is found in the rows' scan, in the
    // same pass over memory; otherwise first
    let fused = step == 1 && options.level.is_some();
    let range = if fused { None } else { Some(value_range(values).map_err(nan_at)?) };
    let level = match (options.level, range) {
        (Some(level), _) => level,
        (None, Some((min, max))) => (min as f64 + max as f64) / 2.0,
        (None, None) => unreachable!("no level means the range was found first"),
    };
    if !level.is_finite() {
        return Err(PolygonizeError::BadParameter {
            name: "level",
            value: level.to_string(),
            expected: "a finite number (the volume's range is not finite: give a level)",
        });
    }
    if let Some(range) = range {
        within(level, range)?;
    }

    let sub = dims.map(|d| (d - 1) / step + 1);
    if sub.iter().any(|&d| d < 2) {
        return Ok(VolumeMesh { level, ..VolumeMesh::default() });
    }
    let cells = sub.map(|d| d - 1);
    let n = [sub[2], sub[1], sub[0]];
    let estimate = bookkeeping_bytes(n).saturating_add(mesh_allowance(cells));
    if estimate > options.max_bytes {
        return Err(PolygonizeError::TooLarge { cells, bytes: estimate, limit: options.max_bytes });
    }
    let (samples, mask): (Cow<'_, [f32]>, Option<Cow<'_, [bool]>>) = if step == 1 {
        (Cow::Borrowed(values), options.mask.map(Cow::Borrowed))
    } else {
        (Cow::Owned(subsample(values, dims, step)), options.mask.map(|m| Cow::Owned(subsample(m, dims, step))))
    };
    let src = Sampled {
        vol: VolumeSource {
            values: &samples,
            dims: sub,
            level: level as f32,
            spacing: spacing.map(|s| s as f64 * step as f64),
            origin: origin.map(f64::from),
        },
        level,
        inside_from: smallest_f32_inside(level, !options.at_level_inside),
        mask: mask.as_deref(),
        strict: !options.at_level_inside,
    };
    let reporter = Reporter::new(None, 0);
    let mut rows: Vec<Row> = try_zeroed(n[1] * n[2], "row counts")?;
    let scan = |(r, row): (usize, &mut Row)| *row = Row::scan(n[0] - 1, |i| src.phi(n[0] * r + i) <= 0.0);
    if fused {
        let (lo, hi, nan) = rows
            .par_iter_mut()
            .enumerate()
            .map(|(r, row)| {
                let (mut lo, mut hi, mut nan) = (f32::INFINITY, f32::NEG_INFINITY, false);
                for &v in &values[n[0] * r..n[0] * (r + 1)] {
                    lo = lo.min(v);
                    hi = hi.max(v);
                    nan |= v.is_nan();
                }
                scan((r, row));
                (lo, hi, nan)
            })
            .reduce(|| (f32::INFINITY, f32::NEG_INFINITY, false), |a, b| (a.0.min(b.0), a.1.max(b.1), a.2 | b.2));
        if nan {
            return Err(nan_at(values.par_iter().position_first(|v| v.is_nan()).expect("a NaN was seen")));
        }
        within(level, (lo, hi))?;
    } else {
        rows.par_iter_mut().enumerate().for_each(scan);
    }
    let held = if step == 1 { 0 } else { (samples.len() * 4) as u64 };
    let (mut mesh, edges) = extract_with_edges(
        &src,
        rows,
        &Extract {
            n,
            normals: options.normals == VolumeNormals::Gradient,
            flip: options.facing == Facing::Decreasing,
            max_bytes: options.max_bytes,
            held_bytes: held,
            progress: &reporter,
        },
    )?;
    let skimage_normals = options.normals == VolumeNormals::Skimage;
    let mut vertex_values = Vec::new();
    if skimage_normals || options.values {
        let (normals, vals) = cell_attributes(&src, &edges, skimage_normals, options.values);
        if skimage_normals {
            mesh.normals = normals;
        }
        vertex_values = vals;
    }
    let mut out = VolumeMesh { mesh, values: vertex_values, level };
    if options.drop_degenerate || options.mask.is_some() {
        compact(&mut out, &edges, &src, options.drop_degenerate);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::marching_cubes_volume;

    /// A C-order volume from a function of the array index.
    fn volume(dims: [usize; 3], mut f: impl FnMut(f32, f32, f32) -> f32) -> Vec<f32> {
        let mut v = Vec::with_capacity(dims.iter().product());
        for i in 0..dims[0] {
            for j in 0..dims[1] {
                for k in 0..dims[2] {
                    v.push(f(i as f32, j as f32, k as f32));
                }
            }
        }
        v
    }

    fn ball(dims: [usize; 3], c: [f32; 3]) -> Vec<f32> {
        volume(dims, |i, j, k| ((i - c[0]).powi(2) + (j - c[1]).powi(2) + (k - c[2]).powi(2)).sqrt())
    }

    #[test]
    fn defaults_give_the_same_mesh_as_marching_cubes_volume() {
        let dims = [12, 13, 14];
        let v = ball(dims, [5.5, 6.2, 6.9]);
        let a = marching_cubes_volume(&v, dims, 4.0, [1.0, 2.0, 0.5], [1.0, 0.0, -1.0]).unwrap();
        let opts = VolumeOptions { level: Some(4.0), spacing: [1.0, 2.0, 0.5], origin: [1.0, 0.0, -1.0], ..VolumeOptions::default() };
        let b = marching_cubes_volume_ext(&v, dims, &opts).unwrap();
        assert_eq!(a.triangles, b.mesh.triangles);
        assert_eq!(a.positions.len(), b.mesh.positions.len());
        for (p, q) in a.positions.iter().zip(&b.mesh.positions) {
            assert!((*p - *q).abs().max_element() < 1e-5, "{p} {q}");
        }
        for (p, q) in a.normals.iter().zip(&b.mesh.normals) {
            assert!(p.dot(*q) > 0.9999, "{p} {q}");
        }
        assert!(b.values.is_empty());
    }

    /// The f32 threshold classifies every f32 exactly as the f64 level does.
    #[test]
    fn the_f32_threshold_agrees_with_the_f64_level() {
        for level in [0.45f64, 0.5, -3.25, 1e-40, 0.0, 1e30, f32::MAX as f64 * 0.999] {
            for strict in [false, true] {
                let from = smallest_f32_inside(level, strict).unwrap();
                let near = [from.next_down().next_down(), from.next_down(), from, from.next_up(), level as f32];
                for v in near {
                    let inside = if strict { v as f64 > level } else { v as f64 >= level };
                    assert_eq!(from - v <= 0.0, inside, "level {level}, strict {strict}, v {v}");
                }
            }
        }
        assert_eq!(smallest_f32_inside(f32::MAX as f64, true), None);
        let v = [0.0f32, f32::INFINITY, 1.0, f32::MAX];
        let src = Sampled {
            vol: VolumeSource { values: &v, dims: [1, 1, 4], level: 0.0, spacing: [1.0; 3], origin: [0.0; 3] },
            level: f32::MAX as f64,
            inside_from: None,
            mask: None,
            strict: true,
        };
        let inside: Vec<bool> = (0..4).map(|i| src.phi(i) <= 0.0).collect();
        assert_eq!(inside, [false, true, false, false]);
    }

    #[test]
    fn facing_increasing_reverses_every_triangle() {
        let dims = [10, 10, 10];
        let v = ball(dims, [4.5, 4.4, 4.6]);
        let dec = marching_cubes_volume_ext(&v, dims, &VolumeOptions { level: Some(3.0), ..VolumeOptions::default() }).unwrap();
        let inc = marching_cubes_volume_ext(
            &v,
            dims,
            &VolumeOptions { level: Some(3.0), facing: Facing::Increasing, ..VolumeOptions::default() },
        )
        .unwrap();
        // the distance grows outward: facing decreasing values means facing in (negative volume)
        assert!(dec.mesh.volume() < 0.0 && inc.mesh.volume() > 0.0);
        let reversed: Vec<[u32; 3]> = dec.mesh.triangles.iter().map(|t| [t[0], t[2], t[1]]).collect();
        assert_eq!(reversed, inc.mesh.triangles);
        assert_eq!(dec.mesh.normals, inc.mesh.normals);
    }

    #[test]
    fn level_defaults_to_the_middle_and_is_checked_against_the_range() {
        let dims = [6, 6, 6];
        let v = volume(dims, |i, _, _| 2.0 + i);
        let out = marching_cubes_volume_ext(&v, dims, &VolumeOptions::default()).unwrap();
        assert_eq!(out.level, 4.5);
        assert!(out.mesh.positions.iter().all(|p| (p.x - 2.5).abs() < 1e-6));
        let e = marching_cubes_volume_ext(&v, dims, &VolumeOptions { level: Some(8.0), ..VolumeOptions::default() }).unwrap_err();
        assert_eq!(e, PolygonizeError::LevelOutsideRange { level: 8.0, min: 2.0, max: 7.0 });
        assert!(e.to_string().contains("outside [2, 7]"), "{e}");
        // the ends of the range are allowed (and give nothing to mesh at the top)
        let top = marching_cubes_volume_ext(&v, dims, &VolumeOptions { level: Some(7.0), ..VolumeOptions::skimage() }).unwrap();
        assert!(top.mesh.is_empty());
    }

    #[test]
    fn bad_input_is_refused() {
        let dims = [3, 3, 3];
        let mut v = vec![0.0f32; 27];
        v[(2 * 3 + 1) * 3] = 1.0;
        let ok = VolumeOptions::default();
        let mask = [true; 26];
        let cases = [
            VolumeOptions { step: 0, ..ok.clone() },
            VolumeOptions { mask: Some(&mask), ..ok.clone() },
            VolumeOptions { level: Some(f64::NAN), ..ok.clone() },
            VolumeOptions { spacing: [1.0, -1.0, 1.0], ..ok.clone() },
            VolumeOptions { origin: [f32::INFINITY, 0.0, 0.0], ..ok.clone() },
        ];
        for o in &cases {
            assert!(matches!(marching_cubes_volume_ext(&v, dims, o), Err(PolygonizeError::BadParameter { .. })), "{o:?}");
        }
        v[(3 + 2) * 3 + 1] = f32::NAN; // [1, 2, 1]
        v[(2 * 3 + 2) * 3 + 2] = f32::NAN;
        // found first (no level) or in the rows' scan (a level): the same first NaN
        for level in [None, Some(0.5)] {
            let e = marching_cubes_volume_ext(&v, dims, &VolumeOptions { level, ..ok.clone() }).unwrap_err();
            assert!(matches!(e, PolygonizeError::NonFinite { index: [1, 2, 1], .. }), "{e}");
        }
        assert!(matches!(marching_cubes_volume_ext(&v[..18], [2, 3, 3], &ok), Err(PolygonizeError::NonFinite { .. })));
        assert!(matches!(marching_cubes_volume_ext(&v, [1, 3, 9], &ok), Err(PolygonizeError::BadDims { .. })));
    }

    /// A sample exactly at the level: scikit-image's rule leaves it outside, ours puts it inside.
    #[test]
    fn a_sample_at_the_level_is_outside_when_strict() {
        let dims = [3, 3, 3];
        let mut v = vec![0.0f32; 27];
        v[13] = 0.5;
        let at = |strict: bool| VolumeOptions { level: Some(0.5), at_level_inside: !strict, ..VolumeOptions::default() };
        assert!(marching_cubes_volume_ext(&v, dims, &at(true)).unwrap().mesh.is_empty());
        let inside = marching_cubes_volume_ext(&v, dims, &at(false)).unwrap();
        assert_eq!(inside.mesh.vertex_count(), 6);
        assert!(inside.mesh.positions.iter().all(|p| *p == Vec3::ONE), "all on the sample");
        // a ring of ones around it at the level: every vertex on the centre, 8 degenerate triangles
        let mut w = vec![1.0f32; 27];
        w[13] = 0.5;
        let strict = marching_cubes_volume_ext(&w, dims, &at(true)).unwrap();
        assert_eq!(strict.mesh.triangle_count(), 8);
        let dropped = marching_cubes_volume_ext(&w, dims, &VolumeOptions { drop_degenerate: true, ..at(true) }).unwrap();
        assert!(dropped.mesh.is_empty());
    }

    /// Ties everywhere (an integer volume meshed at one of its values): dropping the degenerate
    /// triangles merges the coincident vertices, and what remains is still closed.
    #[test]
    fn dropping_degenerate_triangles_keeps_the_mesh_closed() {
        let dims = [10, 10, 10];
        let mut state = 12345u32;
        let v = volume(dims, |i, j, k| {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
            let border = [i, j, k].iter().any(|&x| x == 0.0 || x == 9.0);
            if border { 0.0 } else { ((state >> 16) % 3) as f32 }
        });
        let opts = VolumeOptions { level: Some(1.0), ..VolumeOptions::skimage() };
        let all = marching_cubes_volume_ext(&v, dims, &opts).unwrap();
        let kept = marching_cubes_volume_ext(&v, dims, &VolumeOptions { drop_degenerate: true, ..opts }).unwrap();
        let degenerate = all
            .mesh
            .triangles
            .iter()
            .filter(|t| {
                let p = t.map(|i| all.mesh.positions[i as usize]);
                p[0] == p[1] || p[1] == p[2] || p[0] == p[2]
            })
            .count();
        assert!(degenerate > 50, "{degenerate}");
        assert_eq!(kept.mesh.triangle_count(), all.mesh.triangle_count() - degenerate);
        let r = kept.mesh.edge_report();
        assert_eq!(r.boundary + r.inconsistent, 0, "{r:?}");
        assert_eq!(kept.values.len(), kept.mesh.vertex_count());
        assert_eq!(kept.mesh.normals.len(), kept.mesh.vertex_count());
        for t in &kept.mesh.triangles {
            let p = t.map(|i| kept.mesh.positions[i as usize]);
            assert!(p[0] != p[1] && p[1] != p[2] && p[0] != p[2]);
        }
    }

    #[test]
    fn a_step_meshes_the_subsampled_volume() {
        let dims = [17, 14, 15];
        let v = ball(dims, [8.2, 6.6, 7.1]);
        for step in [2, 3] {
            let sub_dims = dims.map(|d| (d - 1) / step + 1);
            let sub = subsample(&v, dims, step);
            assert_eq!(sub.len(), sub_dims.iter().product::<usize>());
            let s = step as f32;
            let a = marching_cubes_volume_ext(&v, dims, &VolumeOptions { level: Some(5.0), step, spacing: [1.0, 2.0, 1.0], ..VolumeOptions::skimage() })
                .unwrap();
            let b = marching_cubes_volume_ext(
                &sub,
                sub_dims,
                &VolumeOptions { level: Some(5.0), spacing: [s, 2.0 * s, s], ..VolumeOptions::skimage() },
            )
            .unwrap();
            assert!(!a.mesh.is_empty());
            assert_eq!(a, b);
        }
        // a step that leaves one sample on an axis: nothing to mesh
        let none = marching_cubes_volume_ext(&v, dims, &VolumeOptions { level: Some(5.0), step: 20, ..VolumeOptions::default() }).unwrap();
        assert!(none.mesh.is_empty());
    }

    #[test]
    fn the_mask_switches_cells_off_by_their_highest_sample() {
        let dims = [8, 8, 8];
        let v = ball(dims, [3.5, 3.6, 3.4]);
        let opts = VolumeOptions { level: Some(2.5), ..VolumeOptions::skimage() };
        let full = marching_cubes_volume_ext(&v, dims, &opts).unwrap();
        let on = vec![true; 512];
        assert_eq!(marching_cubes_volume_ext(&v, dims, &VolumeOptions { mask: Some(&on), ..opts.clone() }).unwrap(), full);
        // only the cells with i ≥ 3 (highest sample i + 1 ≥ 4)
        let half: Vec<bool> = (0..512).map(|f| f / 64 >= 4).collect();
        let cut = marching_cubes_volume_ext(&v, dims, &VolumeOptions { mask: Some(&half), ..opts.clone() }).unwrap();
        assert!(cut.mesh.triangle_count() > 0 && cut.mesh.triangle_count() < full.mesh.triangle_count());
        assert!(cut.mesh.positions.iter().all(|p| p.x >= 3.0), "vertices of switched-off cells are dropped");
        let used: std::collections::HashSet<u32> = cut.mesh.triangles.iter().flatten().copied().collect();
        assert_eq!(used.len(), cut.mesh.vertex_count());
        assert_eq!(cut.values.len(), cut.mesh.vertex_count());
        // an open surface: its boundary runs along the cut
        let r = cut.mesh.edge_report();
        assert!(r.boundary > 0 && r.inconsistent == 0 && r.non_manifold == 0, "{r:?}");
        let off = vec![false; 512];
        assert!(marching_cubes_volume_ext(&v, dims, &VolumeOptions { mask: Some(&off), ..opts }).unwrap().mesh.is_empty());
    }

    /// On a linear volume every cell difference is the gradient: scikit-image's normals are exactly
    /// −∇value (in index units, whatever the spacing), and every value is the cells' range.
    #[test]
    fn skimage_normals_and_values_of_a_linear_volume() {
        let dims = [7, 8, 9];
        let g = [0.3f32, -0.5, 0.8];
        let v = volume(dims, |i, j, k| g[0] * i + g[1] * j + g[2] * k);
        let opts = VolumeOptions { level: Some(2.05), spacing: [2.0, 1.0, 0.5], ..VolumeOptions::skimage() };
        let out = marching_cubes_volume_ext(&v, dims, &opts).unwrap();
        let want = -Vec3::from_array(g).normalize();
        assert!(out.mesh.vertex_count() > 20);
        for n in &out.mesh.normals {
            assert!((*n - want).length() < 1e-5, "{n} vs {want}");
        }
        let range = g.iter().map(|x| x.abs()).sum::<f32>();
        for &x in &out.values {
            assert!((x - range).abs() < 1e-5, "{x} vs {range}");
        }
        // descent: triangles face increasing values
        for t in 0..out.mesh.triangle_count() {
            let n = out.mesh.face_normal(t);
            let spaced = Vec3::new(g[0] / 2.0, g[1], g[2] / 0.5);
            assert!(n.dot(spaced) > 0.0);
        }
    }

    #[test]
    fn skimage_conventions_keep_a_ball_closed_and_outward() {
        let dims = [20, 21, 22];
        let v = volume(dims, |i, j, k| 10.0 - ((i - 9.3).powi(2) + (j - 10.1).powi(2) + (k - 10.7).powi(2)).sqrt());
        // a density (high inside): descent faces toward increasing values, into the ball
        let out = marching_cubes_volume_ext(&v, dims, &VolumeOptions { level: Some(3.0), ..VolumeOptions::skimage() }).unwrap();
        assert!(out.mesh.is_watertight() && out.mesh.is_manifold());
        assert!(out.mesh.volume() < 0.0);
        let c = Vec3::new(9.3, 10.1, 10.7);
        for (p, n) in out.mesh.positions.iter().zip(&out.mesh.normals) {
            assert!(n.dot((*p - c).normalize()) > 0.97, "normals point outward, toward lower density");
        }
    }
}
