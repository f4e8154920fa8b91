//! Taking numpy arrays in and handing them out: points as (N, 3) float32 or float64 arrays, read in
//! place when C-contiguous (no copy), converted otherwise; results as owned numpy arrays.

use crate::errors::error;
use glam::DVec3;
use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

/// A box as Python sees it: ((x0, y0, z0), (x1, y1, z1)).
pub(crate) type BoundsTuple = ((f64, f64, f64), (f64, f64, f64));

/// Points read from Python, in the field's f64, and whether they came as float32.
pub(crate) struct Points {
    pub(crate) points: Vec<DVec3>,
    pub(crate) single_precision: bool,
}

fn check_shape(shape: &[usize], name: &str) -> PyResult<()> {
    if shape.len() != 2 || shape[1] != 3 {
        return Err(error(format!("{name} must have shape (N, 3), got {shape:?}")));
    }
    Ok(())
}

/// Reads an (N, 3) array of points (float32, float64 or anything numpy can turn into float64).
pub(crate) fn points(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Points> {
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f64>>() {
        check_shape(a.shape(), name)?;
        // `as_slice` also accepts Fortran order, whose flat layout is not rows: C order only
        let points = match a.as_slice().ok().filter(|_| a.is_c_contiguous()).ok_or(()) {
            Ok(flat) => flat.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect(),
            Err(_) => a.as_array().rows().into_iter().map(|r| DVec3::new(r[0], r[1], r[2])).collect(),
        };
        return Ok(Points { points, single_precision: false });
    }
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f32>>() {
        check_shape(a.shape(), name)?;
        let points = match a.as_slice().ok().filter(|_| a.is_c_contiguous()).ok_or(()) {
            Ok(flat) => flat.chunks_exact(3).map(|c| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)).collect(),
            Err(_) => {
                a.as_array().rows().into_iter().map(|r| DVec3::new(r[0] as f64, r[1] as f64, r[2] as f64)).collect()
            }
        };
        return Ok(Points { points, single_precision: true });
    }
    // Lists, integer arrays, 1-D single points...: let numpy convert, then insist on (N, 3).
    let np = obj.py().import("numpy")?;
    let converted = np
        .call_method1("asarray", (obj, "float64"))
        .map_err(|_| PyTypeError::new_err(format!("{name} must be an (N, 3) array of numbers")))?;
    let converted = if converted.getattr("ndim")?.extract::<usize>()? == 1 {
        converted.call_method1("reshape", (1, -1))?
    } else {
        converted
    };
    let a = converted
        .extract::<PyReadonlyArray2<'_, f64>>()
        .map_err(|_| error(format!("{name} must be an (N, 3) array of numbers")))?;
    check_shape(a.shape(), name)?;
    let points = a.as_array().rows().into_iter().map(|r| DVec3::new(r[0], r[1], r[2])).collect();
    Ok(Points { points, single_precision: false })
}

/// A (N,) array in the precision the points came in.
pub(crate) fn scalars<'py>(py: Python<'py>, values: Vec<f64>, single: bool) -> Bound<'py, PyAny> {
    if single {
        PyArray1::from_vec(py, values.into_iter().map(|v| v as f32).collect()).into_any()
    } else {
        PyArray1::from_vec(py, values).into_any()
    }
}

/// A (N, 3) array in the precision the points came in.
pub(crate) fn vectors<'py>(py: Python<'py>, values: Vec<DVec3>, single: bool) -> PyResult<Bound<'py, PyAny>> {
    let n = values.len();
    if single {
        let flat: Vec<f32> = values.iter().flat_map(|v| [v.x as f32, v.y as f32, v.z as f32]).collect();
        Ok(PyArray2::from_owned_array(py, Array2::from_shape_vec((n, 3), flat).expect("n × 3")).into_any())
    } else {
        let flat: Vec<f64> = values.iter().flat_map(|v| v.to_array()).collect();
        Ok(PyArray2::from_owned_array(py, Array2::from_shape_vec((n, 3), flat).expect("n × 3")).into_any())
    }
}

/// Reads a 3-vector argument.
pub(crate) fn vec3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<DVec3> {
    let v: Vec<f64> = obj
        .extract()
        .or_else(|_| obj.call_method0("tolist").and_then(|l| l.extract()))
        .map_err(|_| PyTypeError::new_err(format!("{name} must be three numbers")))?;
    if v.len() != 3 {
        return Err(error(format!("{name} must be three numbers, got {}", v.len())));
    }
    Ok(DVec3::new(v[0], v[1], v[2]))
}
