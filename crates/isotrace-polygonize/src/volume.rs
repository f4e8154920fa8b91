//! Marching cubes of sampled volumes with every option of scikit-image's
//! `measure.marching_cubes` ([`marching_cubes_volume_ext`]), so that `isotrace.marching_cubes` can
//! stand in for it: an iso level defaulting to the middle of the data's range, sub-sampling by a
//! step, a mask of the cells to mesh, removal of degenerate triangles, a choice of which way the
//! triangles face, per-vertex values, and scikit-image's normals.
//!
//! The meshing itself is [`crate::volume_core`]'s (Lorensen and Cline 1987 in the Flying Edges
//! form of Schroeder, Maynard and Geveci 2015, on bit masks of the inside samples, one read of the
//! volume), with the per-cell triangulation every polygonizer of this crate shares (the case
//! table of [`crate::table`], ambiguities by [`crate::decider`]); scikit-image's default method follows Lewiner, Lopes, Vieira and Tavares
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
use crate::volume_core::{INTERIOR_CODE, Level, Scan, Volume, Want, mesh_volume};
use crate::{DEFAULT_MAX_BYTES, PolygonizeError};
use glam::Vec3;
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

/// Merges the vertices that sit on one sample (their edge's end is at the level), removes the
/// triangles that repeat a vertex, then drops the vertices no triangle uses. Merged vertices keep
/// the largest value and the average normal.
fn compact(out: &mut VolumeMesh, edges: &[u64], samples: &[f32], dims: [usize; 3], level: f64, merge: bool) {
    let n_vertices = out.mesh.positions.len();
    let mut target: Vec<u32> = (0..n_vertices as u32).collect();
    if merge {
        let strides = [1usize, dims[2], dims[1] * dims[2]]; // lattice axis → flat stride
        let mut at_sample: HashMap<usize, u32> = HashMap::new();
        for (v, &code) in edges.iter().enumerate() {
            if code & INTERIOR_CODE != 0 {
                continue;
            }
            let (a, axis) = ((code / 3) as usize, (code % 3) as usize);
            let b = a + strides[axis];
            let sample = if samples[a] as f64 == level {
                a
            } else if samples[b] as f64 == level {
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
    mesh_checked(values, dims, options, true)
}

/// [`marching_cubes_volume_ext`]; with `level_in_range` false a level outside the data's range
/// is allowed (and gives an empty mesh).
pub(crate) fn mesh_checked(
    values: &[f32],
    dims: [usize; 3],
    options: &VolumeOptions<'_>,
    level_in_range: bool,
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
        return Err(PolygonizeError::BadParameter {
            name: "origin",
            value: format!("{origin:?}"),
            expected: "three finite numbers",
        });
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
        return Err(PolygonizeError::BadParameter {
            name: "level",
            value: level.to_string(),
            expected: "a finite number",
        });
    }
    let nan_at = |idx: usize| {
        let index = [idx / (dims[1] * dims[2]), (idx / dims[2]) % dims[1], idx % dims[2]];
        let position = [0, 1, 2].map(|d| origin[d] as f64 + index[d] as f64 * spacing[d] as f64);
        PolygonizeError::NonFinite { what: "the volume", index, position }
    };
    let within = |level: f64, (min, max): (f32, f32)| {
        if level_in_range && (level < min as f64 || level > max as f64) {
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
    let held = if step == 1 { 0 } else { (samples.len() * 4) as u64 };
    let vol = Volume {
        values: &samples,
        dims: sub,
        spacing: spacing.map(|s| s as f64 * step as f64),
        origin: origin.map(f64::from),
        mask: mask.as_deref(),
    };
    let want = Want {
        gradient_normals: options.normals == VolumeNormals::Gradient,
        skimage_normals: options.normals == VolumeNormals::Skimage,
        values: options.values,
        edges: options.drop_degenerate,
        flip: options.facing == Facing::Decreasing,
    };
    // with a level and every sample meshed, the range (and NaN) is found in the classification
    // pass, in the same pass over memory
    let check = |scan: Scan| {
        if scan.nan {
            return Err(nan_at(values.par_iter().position_first(|v| v.is_nan()).expect("a NaN was seen")));
        }
        if fused {
            within(level, (scan.lo, scan.hi))?;
        }
        Ok(())
    };
    let core = mesh_volume(&vol, Level::new(level, !options.at_level_inside), want, options.max_bytes, held, check)?;
    let mut out = VolumeMesh { mesh: core.mesh, values: core.values, level };
    if options.drop_degenerate || options.mask.is_some() {
        compact(&mut out, &core.edges, &samples, sub, level, options.drop_degenerate);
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
        let opts = VolumeOptions {
            level: Some(4.0),
            spacing: [1.0, 2.0, 0.5],
            origin: [1.0, 0.0, -1.0],
            ..VolumeOptions::default()
        };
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
                let l = Level::new(level, strict);
                let from = l.from;
                let near = [from.next_down().next_down(), from.next_down(), from, from.next_up(), level as f32];
                for v in near {
                    let inside = if strict { v as f64 > level } else { v as f64 >= level };
                    assert_eq!(l.inside(v), inside, "level {level}, strict {strict}, v {v}");
                    assert_eq!(l.phi(v) <= 0.0, inside, "level {level}, strict {strict}, v {v}");
                }
            }
        }
        // no finite f32 is above f32::MAX: only +inf is inside
        let l = Level::new(f32::MAX as f64, true);
        let inside: Vec<(bool, bool)> =
            [0.0f32, f32::INFINITY, 1.0, f32::MAX].iter().map(|&v| (l.inside(v), l.phi(v) <= 0.0)).collect();
        assert_eq!(inside, [(false, false), (true, true), (false, false), (false, false)]);
    }

    #[test]
    fn facing_increasing_reverses_every_triangle() {
        let dims = [10, 10, 10];
        let v = ball(dims, [4.5, 4.4, 4.6]);
        let dec = marching_cubes_volume_ext(&v, dims, &VolumeOptions { level: Some(3.0), ..VolumeOptions::default() })
            .unwrap();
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
        let e = marching_cubes_volume_ext(&v, dims, &VolumeOptions { level: Some(8.0), ..VolumeOptions::default() })
            .unwrap_err();
        assert_eq!(e, PolygonizeError::LevelOutsideRange { level: 8.0, min: 2.0, max: 7.0 });
        assert!(e.to_string().contains("outside [2, 7]"), "{e}");
        // the ends of the range are allowed (and give nothing to mesh at the top)
        let top = marching_cubes_volume_ext(&v, dims, &VolumeOptions { level: Some(7.0), ..VolumeOptions::skimage() })
            .unwrap();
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
            assert!(
                matches!(marching_cubes_volume_ext(&v, dims, o), Err(PolygonizeError::BadParameter { .. })),
                "{o:?}"
            );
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
        let at =
            |strict: bool| VolumeOptions { level: Some(0.5), at_level_inside: !strict, ..VolumeOptions::default() };
        assert!(marching_cubes_volume_ext(&v, dims, &at(true)).unwrap().mesh.is_empty());
        let inside = marching_cubes_volume_ext(&v, dims, &at(false)).unwrap();
        assert_eq!(inside.mesh.vertex_count(), 6);
        assert!(inside.mesh.positions.iter().all(|p| *p == Vec3::ONE), "all on the sample");
        // a ring of ones around it at the level: every vertex on the centre, 8 degenerate triangles
        let mut w = vec![1.0f32; 27];
        w[13] = 0.5;
        let strict = marching_cubes_volume_ext(&w, dims, &at(true)).unwrap();
        assert_eq!(strict.mesh.triangle_count(), 8);
        let dropped =
            marching_cubes_volume_ext(&w, dims, &VolumeOptions { drop_degenerate: true, ..at(true) }).unwrap();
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
            let a = marching_cubes_volume_ext(
                &v,
                dims,
                &VolumeOptions { level: Some(5.0), step, spacing: [1.0, 2.0, 1.0], ..VolumeOptions::skimage() },
            )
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
        let none = marching_cubes_volume_ext(
            &v,
            dims,
            &VolumeOptions { level: Some(5.0), step: 20, ..VolumeOptions::default() },
        )
        .unwrap();
        assert!(none.mesh.is_empty());
    }

    #[test]
    fn the_mask_switches_cells_off_by_their_highest_sample() {
        let dims = [8, 8, 8];
        let v = ball(dims, [3.5, 3.6, 3.4]);
        let opts = VolumeOptions { level: Some(2.5), ..VolumeOptions::skimage() };
        let full = marching_cubes_volume_ext(&v, dims, &opts).unwrap();
        let on = vec![true; 512];
        assert_eq!(
            marching_cubes_volume_ext(&v, dims, &VolumeOptions { mask: Some(&on), ..opts.clone() }).unwrap(),
            full
        );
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
        assert!(
            marching_cubes_volume_ext(&v, dims, &VolumeOptions { mask: Some(&off), ..opts }).unwrap().mesh.is_empty()
        );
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

    /// A limit that the up-front estimate passes (it assumes a surface about as large as the box)
    /// but the real mesh exceeds (white noise crosses almost every cell) is refused while meshing,
    /// with the bytes it would need.
    #[test]
    fn a_mesh_over_the_memory_limit_is_refused_while_it_is_made() {
        let dims = [40, 40, 40];
        let mut state = 1u32;
        let v = volume(dims, |_, _, _| {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            (state % 1000) as f32 / 1000.0
        });
        let n = [40, 40, 40];
        let allowed = bookkeeping_bytes(n) + mesh_allowance([39, 39, 39]) + 1;
        let opts = VolumeOptions { level: Some(0.5), max_bytes: allowed, ..VolumeOptions::skimage() };
        match marching_cubes_volume_ext(&v, dims, &opts) {
            Err(PolygonizeError::TooLarge { bytes, limit, .. }) => assert!(bytes > limit && limit == allowed),
            other => panic!("expected TooLarge, got {:?}", other.map(|m| m.mesh.triangle_count())),
        }
        // with room, the same volume meshes
        let roomy = VolumeOptions { max_bytes: 1 << 30, ..opts };
        assert!(marching_cubes_volume_ext(&v, dims, &roomy).unwrap().mesh.triangle_count() > 50_000);
    }

    /// The engine cuts the volume into slabs of planes along the first axis, each meshed on its own
    /// and joined (vertices on the planes between slabs are shared, their normals and values are
    /// sums and maxima over both sides). Padding the volume below moves every slab boundary
    /// relative to the surface; the mesh, normals and values must stay the same.
    #[test]
    fn slab_boundaries_change_nothing() {
        let dims = [53, 30, 70];
        let bumpy = |i: f32, j: f32, k: f32| {
            let r = ((i - 26.3).powi(2) + (j - 14.6).powi(2) + (k - 34.2).powi(2)).sqrt();
            // a ball with ripples, so that ambiguous cells and tunnels appear along the way
            9.0 - r + 1.3 * (0.9 * i).sin() * (0.7 * j).cos() + 0.8 * (1.1 * k).sin()
        };
        let v = volume(dims, bumpy);
        let opts = VolumeOptions { level: Some(0.2), ..VolumeOptions::skimage() };
        let base = marching_cubes_volume_ext(&v, dims, &opts).unwrap();
        assert!(base.mesh.is_watertight() && base.mesh.is_manifold());
        for pad in [1usize, 5, 8, 13] {
            let padded_dims = [dims[0] + pad, dims[1], dims[2]];
            let plane = dims[1] * dims[2];
            let mut padded = vec![-100.0f32; pad * plane];
            padded.extend_from_slice(&v);
            let shifted = VolumeOptions { origin: [-(pad as f32), 0.0, 0.0], ..opts.clone() };
            let out = marching_cubes_volume_ext(&padded, padded_dims, &shifted).unwrap();
            assert_eq!(out.mesh.triangle_count(), base.mesh.triangle_count(), "pad {pad}");
            // per vertex position (exact: the same arithmetic), its normal and value
            let key = |p: Vec3| p.to_array().map(f32::to_bits);
            let mut at: HashMap<[u32; 3], (Vec3, f32)> = HashMap::new();
            for ((p, n), x) in base.mesh.positions.iter().zip(&base.mesh.normals).zip(&base.values) {
                at.insert(key(*p), (*n, *x));
            }
            for ((p, n), x) in out.mesh.positions.iter().zip(&out.mesh.normals).zip(&out.values) {
                let (n0, x0) = at.get(&key(*p)).unwrap_or_else(|| panic!("pad {pad}: vertex {p} is new"));
                assert!((*n - *n0).length() < 1e-5, "pad {pad}: normal at {p}: {n} vs {n0}");
                assert_eq!(x, x0, "pad {pad}: value at {p}");
            }
            // the same triangles, as position triples
            let triangles = |m: &Mesh| {
                let mut t: Vec<[[u32; 3]; 3]> = m
                    .triangles
                    .iter()
                    .map(|t| {
                        let c = t.map(|v| key(m.positions[v as usize]));
                        let r = (0..3).min_by_key(|&i| c[i]).expect("three");
                        [c[r], c[(r + 1) % 3], c[(r + 2) % 3]]
                    })
                    .collect();
                t.sort();
                t
            };
            assert!(triangles(&out.mesh) == triangles(&base.mesh), "pad {pad}: the triangles differ");
        }
    }

    #[test]
    fn skimage_conventions_keep_a_ball_closed_and_outward() {
        let dims = [20, 21, 22];
        let v = volume(dims, |i, j, k| 10.0 - ((i - 9.3).powi(2) + (j - 10.1).powi(2) + (k - 10.7).powi(2)).sqrt());
        // a density (high inside): descent faces toward increasing values, into the ball
        let out = marching_cubes_volume_ext(&v, dims, &VolumeOptions { level: Some(3.0), ..VolumeOptions::skimage() })
            .unwrap();
        assert!(out.mesh.is_watertight() && out.mesh.is_manifold());
        assert!(out.mesh.volume() < 0.0);
        let c = Vec3::new(9.3, 10.1, 10.7);
        for (p, n) in out.mesh.positions.iter().zip(&out.mesh.normals) {
            assert!(n.dot((*p - c).normalize()) > 0.97, "normals point outward, toward lower density");
        }
    }
}
