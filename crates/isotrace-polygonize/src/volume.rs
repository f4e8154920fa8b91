//! Marching cubes of sampled volumes: see [`marching_cubes_volume`] and [`VolumeOptions`].

mod assemble;
mod classify;
mod compact;
mod engine;
mod slab;
#[cfg(test)]
mod tests;

use crate::grid::{bookkeeping_bytes, mesh_allowance};
use crate::{DEFAULT_MAX_BYTES, PolygonizeError};
use compact::{compact, subsample, value_range};
use engine::{Level, Scan, Volume, Want, mesh_volume};
use isotrace_mesh::Mesh;
use rayon::prelude::*;
use std::borrow::Cow;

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
    /// scikit-image's normals (see [`VolumeOptions`]), in index units.
    Skimage,
}

/// Marching cubes of sampled volumes with every option of scikit-image's
/// `measure.marching_cubes` ([`marching_cubes_volume`]), so that `isotrace.marching_cubes` can
/// stand in for it: an iso level defaulting to the middle of the data's range, sub-sampling by a
/// step, a mask of the cells to mesh, removal of degenerate triangles, a choice of which way the
/// triangles face, per-vertex values, and scikit-image's normals.
///
/// The meshing itself is the engine's (`volume/engine.rs`: (Lorensen and Cline 1987 in the Flying Edges
/// form of Schroeder, Maynard and Geveci 2015, on bit masks of the inside samples, one read of the
/// volume), with the per-cell triangulation every polygonizer of this crate shares (the case
/// table, ambiguities decided as by [`crate::cell_triangles`]); scikit-image's default method follows Lewiner, Lopes, Vieira and Tavares
/// 2003 ("Efficient implementation of Marching Cubes' cases with topological guarantees"), whose
/// asymptotic decider and interior tests are close to ours ([`crate::cell_triangles`]) but split some
/// ambiguous cells differently and place tunnel vertices elsewhere (cell centres, where ours are
/// weighted means of the edge vertices). Where no cell is ambiguous the two give the same
/// triangles; on white noise the counts differ by 0.5 to 1.6 % (the Python tests measure it).
///
/// What scikit-image's documentation and behaviour define, and this module reproduces:
/// - **Coordinates**: a vertex is at `origin + (i, j, k) · spacing` in the array's index order.
/// - **Inside**: with [`VolumeOptions::at_level_inside`] false, a sample equal to the level is
///   outside (the object is `value > level`), as in scikit-image.
/// - **Step**: `step = s` meshes the samples `volume[::s, ::s, ::s]` with `spacing · s`.
/// - **Mask**: cell `(i, j, k)` (its lowest sample at `(i, j, k)`) is meshed when the mask is true
///   at its highest sample, `(i + 1, j + 1, k + 1)` (with a step, `(i + s, j + s, k + s)`).
///   Vertices that no meshed cell uses are dropped.
/// - **Values**: a vertex's value is the largest range (max − min of its eight samples) among the
///   meshed cells around its edge.
/// - **Normals** ([`VolumeNormals::Skimage`]): every triangle adds, at each of its vertices, the
///   gradient of its own cell interpolated along the vertex's edge, `(1 − t) g(a) + t g(b)`, in index
///   units (the spacing does not enter), each corner's gradient taken by differences between the
///   cell's own samples; the sum, negated (toward decreasing values) and normalized, is the normal.
///   scikit-image reads the gradient of a corner `(x, 1, z)` of a cell (cell-local, in index
///   order) at the corner `(x, 1, 1 − z)`; that is reproduced as well, since the point is to give
///   the same normals. A vertex where our table and Lewiner's triangulate a cell differently
///   weighs that cell's gradient differently, so its normal differs slightly.
/// - **Degenerate triangles**: a sample exactly at the level puts the vertices of its edges on
///   it; [`VolumeOptions::drop_degenerate`] merges those vertices and removes the triangles that
///   collapse, which keeps the mesh closed.
///
/// The options of [`marching_cubes_volume`]: start from [`VolumeOptions::default`] (the object is
/// `value ≥ level`, triangles and gradient normals face decreasing values) or
/// [`VolumeOptions::skimage`] (scikit-image's conventions) and change what differs with the `with_`
/// methods; new options will come with defaults.
///
/// ```
/// use isotrace_polygonize::{Facing, VolumeOptions};
/// let options = VolumeOptions::skimage().with_level(0.5).with_step(2).with_facing(Facing::Decreasing);
/// assert_eq!((options.level, options.step), (Some(0.5), 2));
/// ```
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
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
    /// Whether a level outside the data's range is allowed, giving an empty mesh (default false:
    /// refused with [`PolygonizeError::LevelOutsideRange`], as scikit-image refuses it).
    pub allow_level_outside_range: bool,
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
            allow_level_outside_range: false,
        }
    }
}

impl<'a> VolumeOptions<'a> {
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

    /// These options with the iso level `level` (`None`: the middle of the data's range).
    pub fn with_level(mut self, level: impl Into<Option<f64>>) -> Self {
        self.level = level.into();
        self
    }

    /// These options with the distance between samples along each array axis.
    pub fn with_spacing(mut self, spacing: [f32; 3]) -> Self {
        self.spacing = spacing;
        self
    }

    /// These options with the position of sample (0, 0, 0).
    pub fn with_origin(mut self, origin: [f32; 3]) -> Self {
        self.origin = origin;
        self
    }

    /// These options meshing every `step`-th sample along each axis.
    pub fn with_step(mut self, step: usize) -> Self {
        self.step = step;
        self
    }

    /// These options with a mask of the cells to mesh (`None`: every cell; see
    /// [`VolumeOptions::mask`]).
    pub fn with_mask(mut self, mask: impl Into<Option<&'a [bool]>>) -> Self {
        self.mask = mask.into();
        self
    }

    /// These options with a sample at the level inside the object (`true`) or outside.
    pub fn with_at_level_inside(mut self, inside: bool) -> Self {
        self.at_level_inside = inside;
        self
    }

    /// These options with the triangles facing `facing`.
    pub fn with_facing(mut self, facing: Facing) -> Self {
        self.facing = facing;
        self
    }

    /// These options with the vertex normals `normals`.
    pub fn with_normals(mut self, normals: VolumeNormals) -> Self {
        self.normals = normals;
        self
    }

    /// These options with per-vertex values on or off.
    pub fn with_values(mut self, values: bool) -> Self {
        self.values = values;
        self
    }

    /// These options with degenerate triangles dropped (`true`) or kept.
    pub fn with_drop_degenerate(mut self, drop: bool) -> Self {
        self.drop_degenerate = drop;
        self
    }

    /// These options with another memory limit, in bytes.
    pub fn with_max_bytes(mut self, max_bytes: u64) -> Self {
        self.max_bytes = max_bytes;
        self
    }

    /// These options with a level outside the data's range allowed (an empty mesh) or refused.
    pub fn with_allow_level_outside_range(mut self, allow: bool) -> Self {
        self.allow_level_outside_range = allow;
        self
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

/// Meshes the isosurface of a sampled volume: the one entry point for volumes, with the options of
/// scikit-image's `measure.marching_cubes` (see [`VolumeOptions`] for what each
/// means; [`VolumeOptions::default`] for this crate's conventions, [`VolumeOptions::skimage`] for
/// scikit-image's).
///
/// `values` is the volume in C order (numpy C-contiguous): `values[(i · dims[1] + j) · dims[2] + k]`,
/// k fastest; sample (i, j, k) sits at `origin + (i, j, k) · spacing`. Infinite values are allowed
/// (treated as very large). Refuses (with a [`PolygonizeError`]) dimensions that do not fit the
/// values or have an axis under 2 samples, a volume holding NaN (naming the first NaN's index in
/// memory order), a level that is not finite, a level outside the data's range (unless
/// [`VolumeOptions::allow_level_outside_range`]), a step of 0, a mask of another size, spacing or
/// origin that are not finite (spacing must be positive), and meshes over
/// [`VolumeOptions::max_bytes`]. A volume whose step leaves fewer than 2 samples on an axis gives
/// an empty mesh.
///
/// ```
/// use isotrace_polygonize::{marching_cubes_volume, VolumeOptions};
/// // a ball of radius 5 in a 16³ distance volume
/// let n = 16;
/// let d: Vec<f32> = (0..n * n * n)
///     .map(|f| {
///         let (i, j, k) = (f / (n * n), (f / n) % n, f % n);
///         let r2 = [i, j, k].iter().map(|&x| (x as f32 - 7.5).powi(2)).sum::<f32>();
///         r2.sqrt()
///     })
///     .collect();
/// let out = marching_cubes_volume(&d, [n, n, n], &VolumeOptions::skimage().with_level(5.0))?;
/// assert!(out.mesh.is_watertight());
/// assert_eq!(out.values.len(), out.mesh.vertex_count());
/// # Ok::<(), isotrace_polygonize::PolygonizeError>(())
/// ```
pub fn marching_cubes_volume(
    values: &[f32],
    dims: [usize; 3],
    options: &VolumeOptions<'_>,
) -> Result<VolumeMesh, PolygonizeError> {
    check_options(values, dims, options)?;
    let (spacing, origin, step) = (options.spacing, options.origin, options.step);
    let nan_at = |idx: usize| {
        let index = [idx / (dims[1] * dims[2]), (idx / dims[2]) % dims[1], idx % dims[2]];
        let position = [0, 1, 2].map(|d| origin[d] as f64 + index[d] as f64 * spacing[d] as f64);
        PolygonizeError::NonFinite { what: "the volume", index, position }
    };
    let within = |level: f64, (min, max): (f32, f32)| {
        if !options.allow_level_outside_range && (level < min as f64 || level > max as f64) {
            return Err(PolygonizeError::LevelOutsideRange { level, min: min as f64, max: max as f64 });
        }
        Ok(())
    };
    // with a level and every sample meshed, the range (and NaN) is found in the classification
    // pass, in the same pass over memory; otherwise first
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

/// Refuses the inputs that do not describe a volume and options that make no sense for it (all
/// but the level's range, which needs the data).
fn check_options(values: &[f32], dims: [usize; 3], options: &VolumeOptions<'_>) -> Result<(), PolygonizeError> {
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
    if options.step == 0 {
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
    Ok(())
}
