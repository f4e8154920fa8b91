//! `marching_cubes`: the compiled path of `isotrace.marching_cubes` (python/isotrace/_volume.py),
//! the drop-in for scikit-image's `measure.marching_cubes`: its default method, "lewiner", meshing
//! a numpy volume in Rust on all cores without the GIL. The Python layer runs "lorensen" itself.

use crate::arrays::{REAL_KINDS, check_kind, check_memory, element_count};
use crate::errors::{error, polygonize_error};
use glam::Vec3;
use isotrace_polygonize::{Facing, VolumeOptions, marching_cubes_volume};
use numpy::ndarray::{Array1, Array2};
use numpy::{PyArray1, PyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The four arrays scikit-image returns: verts, faces, normals, values.
type Meshed<'py> = (Bound<'py, PyAny>, Bound<'py, PyArray2<i32>>, Bound<'py, PyArray2<f32>>, Bound<'py, PyArray1<f32>>);

/// `numpy.ascontiguousarray(obj, dtype=dtype)`: no copy when it already is.
fn contiguous<'py>(obj: &Bound<'py, PyAny>, dtype: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = obj.py().import("numpy")?;
    let kwargs = PyDict::new(obj.py());
    kwargs.set_item("dtype", dtype)?;
    np.call_method("ascontiguousarray", (obj,), Some(&kwargs))
}

fn spacing_of(obj: &Bound<'_, PyAny>) -> PyResult<[f32; 3]> {
    let bad = || error("`spacing` must consist of three floats");
    let v: Vec<f64> =
        obj.extract().or_else(|_| obj.call_method0("tolist").and_then(|l| l.extract())).map_err(|_| bad())?;
    let s: [f64; 3] = v.try_into().map_err(|_| bad())?;
    // (scikit-image multiplies NaN and infinite spacings in, and returns vertices that are not finite)
    if !s.iter().all(|x| x.is_finite()) {
        return Err(error(format!("`spacing` must be three finite numbers, got {s:?}")));
    }
    Ok(s.map(|x| x as f32))
}

/// Whether `array` is float32 in C order (read in place, no copy).
fn is_c_f32(array: &Bound<'_, PyAny>) -> PyResult<bool> {
    Ok(array.extract::<PyReadonlyArray3<'_, f32>>().is_ok_and(|a| a.is_c_contiguous()))
}

fn step_of(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    let step: f64 = obj.extract().map_err(|_| error("step_size must be an integer of at least one"))?;
    if step.is_nan() || step < 1.0 {
        return Err(error(format!("step_size must be at least one, got {step}")));
    }
    // like int(step_size)
    Ok(step.min(usize::MAX as f64).floor() as usize)
}

fn rows<'py, T: numpy::Element>(py: Python<'py>, flat: Vec<T>) -> Bound<'py, PyArray2<T>> {
    let n = flat.len() / 3;
    PyArray2::from_owned_array(py, Array2::from_shape_vec((n, 3), flat).expect("n × 3"))
}

/// Marching cubes of a 3-D volume, a drop-in for `skimage.measure.marching_cubes`: the same
/// arguments, return arrays and conventions. Returns (verts, faces, normals, values): verts
/// (V, 3) in index order (i, j, k) times `spacing` (float32, or as numpy promotes float32 times
/// the spacing given, as in scikit-image); faces (F, 3) int32; normals (V, 3)
/// float32 pointing toward decreasing values; values (V,) float32, the largest range of the data
/// in the cells around each vertex. The object is where volume > level.
#[pyfunction]
#[pyo3(signature = (volume, level = None, *, spacing = None, gradient_direction = "descent", step_size = None,
                    allow_degenerate = true, method = "lewiner", mask = None),
       text_signature = "(volume, level=None, *, spacing=(1.0, 1.0, 1.0), gradient_direction='descent', step_size=1, \
                         allow_degenerate=True, method='lewiner', mask=None)")]
pub fn marching_cubes<'py>(
    py: Python<'py>,
    volume: &Bound<'py, PyAny>,
    level: Option<f64>,
    spacing: Option<&Bound<'py, PyAny>>,
    gradient_direction: &str,
    step_size: Option<&Bound<'py, PyAny>>,
    allow_degenerate: bool,
    method: &str,
    mask: Option<&Bound<'py, PyAny>>,
) -> PyResult<Meshed<'py>> {
    let np = py.import("numpy")?;
    let array = np.call_method1("asarray", (volume,))?;
    if array.getattr("ndim")?.extract::<usize>()? != 3 {
        return Err(error(format!(
            "Input volume should be a 3D numpy array, got {} dimensions",
            array.getattr("ndim")?.extract::<usize>()?
        )));
    }
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    if shape.iter().any(|&s| s < 2) {
        return Err(error(format!("Input array must be at least 2x2x2, got shape {shape:?}")));
    }
    check_kind(&array, "volume", REAL_KINDS, "an array of real numbers")?;
    // the float32 copy (none when the volume already is float32 in C order) and the mask's
    let samples = element_count(&shape);
    let copied = if is_c_f32(&array)? { 0 } else { 4 };
    let each = copied + if mask.is_some() { 1 } else { 0 };
    check_memory("volume", &format!("reading {} samples", samples), samples, each)?;
    let facing = match gradient_direction {
        "descent" => Facing::Increasing,
        "ascent" => Facing::Decreasing,
        other => {
            return Err(error(format!(
                "Incorrect input {other:?} in `gradient_direction`: expected \"descent\" or \"ascent\""
            )));
        }
    };
    match method {
        "lewiner" => {}
        "lorensen" => {
            return Err(error(
                "the compiled marching_cubes meshes method \"lewiner\"; isotrace.marching_cubes runs \"lorensen\"",
            ));
        }
        other => {
            return Err(error(format!("method should be either 'lewiner' or 'lorensen', got {other:?}")));
        }
    }
    // Like scikit-image, mesh in index units and multiply by the spacing with numpy afterwards, so
    // that the vertices' dtype follows numpy's promotion the same way (float64 for a tuple of floats).
    let scale = match spacing {
        Some(s) if spacing_of(s)? != [1.0; 3] => Some(np.call_method1("asarray", (s,))?),
        Some(_) | None => None,
    };
    if let Some(s) = &scale {
        // the farthest vertex, the volume's extent times the spacing in the vertices' dtype, must
        // be finite (a finite spacing of 1e308 made infinite vertices)
        let extent =
            np.call_method1("asarray", (shape.iter().map(|&n| (n - 1) as f32).collect::<Vec<f32>>(), "float32"))?;
        let product = {
            let kwargs = PyDict::new(py);
            kwargs.set_item("over", "ignore")?;
            let state = np.call_method("errstate", (), Some(&kwargs))?;
            state.call_method0("__enter__")?;
            let product = np.call_method1("multiply", (extent, s));
            state.call_method1("__exit__", (py.None(), py.None(), py.None()))?;
            product?
        };
        if !np.call_method1("isfinite", (product,))?.call_method0("all")?.extract::<bool>()? {
            return Err(error(format!(
                "`spacing` times the volume's extent, {:?} samples, is not finite: the vertices would be infinite",
                shape.iter().map(|n| n - 1).collect::<Vec<_>>()
            )));
        }
    }
    let step = match step_size {
        Some(s) => step_of(s)?,
        None => 1,
    };
    let level = match level {
        Some(l) if !l.is_finite() => {
            return Err(error(format!("level must be a finite number, got {l}")));
        }
        Some(l) => Some(l),
        None => None,
    };
    // like scikit-image, compute in float32
    let values = contiguous(&array, "float32")
        .map_err(|e| PyTypeError::new_err(format!("volume must be an array of real numbers: {e}")))?;
    let values: PyReadonlyArray3<'_, f32> = values.extract()?;
    let mask = match mask {
        None => None,
        Some(m) => {
            let m = np.call_method1("asarray", (m,))?;
            let mshape: Vec<usize> = m.getattr("shape")?.extract()?;
            if mshape != shape {
                return Err(error(format!("volume and mask must have the same shape, got {shape:?} and {mshape:?}")));
            }
            let m: PyReadonlyArray3<'_, bool> = contiguous(&m, "bool")?.extract()?;
            Some(m)
        }
    };
    let dims = [shape[0], shape[1], shape[2]];
    let flat = values.as_slice().map_err(|e| error(e.to_string()))?;
    let mask_flat = match &mask {
        Some(m) => Some(m.as_slice().map_err(|e| error(e.to_string()))?),
        None => None,
    };
    debug_assert_eq!(values.len(), flat.len());
    let options = VolumeOptions::skimage()
        .with_level(level)
        .with_step(step)
        .with_mask(mask_flat)
        .with_facing(facing)
        .with_drop_degenerate(!allow_degenerate);
    let out = py.detach(|| marching_cubes_volume(flat, dims, &options)).map_err(polygonize_error)?;
    if out.mesh.triangles.is_empty() {
        return Err(PyRuntimeError::new_err("No surface found at the given iso value."));
    }
    if out.mesh.positions.len() > i32::MAX as usize {
        return Err(error("the mesh has more vertices than int32 faces can index"));
    }
    let mesh = out.mesh;
    // the buffers become numpy's as they are: Vec3 and [u32; 3] are three 4-byte numbers each
    let verts = rows(py, bytemuck::allocation::cast_vec::<Vec3, f32>(mesh.positions));
    let verts = match scale {
        Some(s) => np.call_method1("multiply", (verts, s))?,
        None => verts.into_any(),
    };
    // vertex indices fit i32 (checked above)
    let faces = rows(py, bytemuck::allocation::cast_vec::<[u32; 3], i32>(mesh.triangles));
    let normals = rows(py, bytemuck::allocation::cast_vec::<Vec3, f32>(mesh.normals));
    let values = PyArray1::from_owned_array(py, Array1::from_vec(out.values));
    Ok((verts, faces, normals, values))
}
