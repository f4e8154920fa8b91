//! Taking numpy arrays and numbers in and handing arrays out: points as (N, 3) float32 or float64
//! arrays, read in place when C-contiguous (no copy), converted otherwise; integer arguments kept
//! whole so that a range check can say what it got; results as owned numpy arrays.
//!
//! Every copy an argument makes is sized before it is made: a call refuses, with an
//! `isotrace.Error` naming the argument and the memory it would need, to copy more than
//! [`MAX_BYTES`]. An array that holds little memory can have an enormous shape
//! (`numpy.broadcast_to` repeats one row with zero strides), so the shape, not the memory the
//! caller holds, decides.

use crate::errors::error;
use glam::DVec3;
use isotrace_polygonize::human_bytes;
use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2, PyArrayDescrMethods, PyReadonlyArray2, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyOverflowError, PyTypeError};
use pyo3::prelude::*;

/// A box as Python sees it: ((x0, y0, z0), (x1, y1, z1)).
pub(crate) type BoundsTuple = ((f64, f64, f64), (f64, f64, f64));

/// The most memory one call may set aside for the copies of its array arguments and for its
/// results, in bytes: the polygonizers' default limit ([`isotrace_polygonize::DEFAULT_MAX_BYTES`],
/// 16 GiB), so that every size a caller gives meets the same limit.
pub(crate) const MAX_BYTES: u64 = isotrace_polygonize::DEFAULT_MAX_BYTES;

/// Refuses `count` items of `each` bytes (what `what` needs) when they come to more than
/// [`MAX_BYTES`], with the estimate in the message, which names the argument `name`.
pub(crate) fn check_memory(name: &str, what: &str, count: u64, each: u64) -> PyResult<()> {
    let bytes = count.saturating_mul(each);
    if bytes > MAX_BYTES {
        return Err(error(format!(
            "{name}: {what} would need about {}, more than the {} a call may allocate",
            human_bytes(bytes),
            human_bytes(MAX_BYTES)
        )));
    }
    Ok(())
}

/// The shape and dtype kind (numpy's one-letter `dtype.kind`) of `obj` when it is a numpy array.
pub(crate) fn array_shape(obj: &Bound<'_, PyAny>) -> Option<(Vec<usize>, u8)> {
    let a = obj.cast::<PyUntypedArray>().ok()?;
    Some((a.shape().to_vec(), a.dtype().kind()))
}

/// The number of elements of `shape`, saturated.
pub(crate) fn element_count(shape: &[usize]) -> u64 {
    shape.iter().fold(1u64, |n, &s| n.saturating_mul(s as u64))
}

/// Refuses a numpy array whose elements are not real numbers (complex values would lose their
/// imaginary part, strings would be parsed, dates would become counts): `kinds` are the dtype
/// kinds accepted, `wanted` says what the argument must be.
pub(crate) fn check_kind(obj: &Bound<'_, PyAny>, name: &str, kinds: &[u8], wanted: &str) -> PyResult<()> {
    if let Ok(a) = obj.cast::<PyUntypedArray>()
        && !kinds.contains(&a.dtype().kind())
    {
        return Err(PyTypeError::new_err(format!("{name} must be {wanted}, got an array of dtype {}", a.dtype())));
    }
    Ok(())
}

/// The dtype kinds read as real numbers: booleans, integers, unsigned integers, floats, and
/// objects (converted one by one, so that an object that is not a number is refused).
pub(crate) const REAL_KINDS: &[u8] = b"biufO";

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

/// Refuses to copy `rows` points of `name` as float64 (24 bytes each) beyond [`MAX_BYTES`].
fn check_rows(rows: usize, name: &str) -> PyResult<()> {
    check_memory(name, &format!("reading {rows} points as float64"), rows as u64, 24)
}

/// Reads a native float64 or float32 (N, 3) array of points in any layout, or None for anything else.
fn native_points(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<Points>> {
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f64>>() {
        check_shape(a.shape(), name)?;
        check_rows(a.shape()[0], name)?;
        // `as_slice` also accepts Fortran order, whose flat layout is not rows: C order only
        let points = match a.as_slice().ok().filter(|_| a.is_c_contiguous()).ok_or(()) {
            Ok(flat) => flat.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect(),
            Err(_) => a.as_array().rows().into_iter().map(|r| DVec3::new(r[0], r[1], r[2])).collect(),
        };
        return Ok(Some(Points { points, single_precision: false }));
    }
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f32>>() {
        check_shape(a.shape(), name)?;
        check_rows(a.shape()[0], name)?;
        let points = match a.as_slice().ok().filter(|_| a.is_c_contiguous()).ok_or(()) {
            Ok(flat) => flat.chunks_exact(3).map(|c| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)).collect(),
            Err(_) => {
                a.as_array().rows().into_iter().map(|r| DVec3::new(r[0] as f64, r[1] as f64, r[2] as f64)).collect()
            }
        };
        return Ok(Some(Points { points, single_precision: true }));
    }
    Ok(None)
}

/// Reads an (N, 3) array of points (float32, float64 or anything numpy can turn into float64).
pub(crate) fn points(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Points> {
    if let Some(read) = native_points(obj, name)? {
        return Ok(read);
    }
    if let Ok(a) = obj.cast::<PyUntypedArray>()
        && a.dtype().kind() == b'f'
        && a.dtype().itemsize() == 4
    {
        // float32 in the other byte order: read as float32, so that the results are float32 as
        // for native float32 (its copy in native order: 4 bytes a number)
        let values = element_count(a.shape());
        check_memory(name, &format!("converting {values} numbers to native float32"), values, 4)?;
        if let Some(read) = native_points(&a.call_method1("astype", ("=f4",))?, name)? {
            return Ok(read);
        }
    }
    // Lists, integer arrays, big-endian arrays, 1-D single points...: let numpy convert (after
    // checking what the conversion would hold), then insist on (N, 3).
    check_kind(obj, name, REAL_KINDS, "an (N, 3) array of real numbers")?;
    if let Some((shape, _)) = array_shape(obj) {
        // numpy's float64 copy, then ours: 8 bytes a number each
        let values = element_count(&shape);
        check_memory(name, &format!("converting {values} numbers to float64"), values, 16)?;
    }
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

/// Reads an (N, 3) array of coordinates into float32 rows, refusing any that is not finite there
/// (NaN, infinite, or beyond float32's range of about 3.4e38), naming the first by `item` and index.
pub(crate) fn finite_f32_rows(obj: &Bound<'_, PyAny>, name: &str, item: &str) -> PyResult<Vec<glam::Vec3>> {
    let read = points(obj, name)?.points;
    let rows: Vec<glam::Vec3> = read.iter().map(|p| p.as_vec3()).collect();
    if let Some(i) = rows.iter().position(|p| !p.is_finite()) {
        let given = read[i].to_array();
        let why = if read[i].is_finite() { " (beyond float32's range, about 3.4e38)" } else { "" };
        return Err(error(format!("{name}: {item} {i} is not finite{why}: {given:?}")));
    }
    Ok(rows)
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

/// An integer argument as Python gave it: any object with `__index__` (int, bool, numpy's
/// integers), saturated at ±2¹²⁷, so that a negative or enormous size reaches the range check
/// that names the argument instead of failing in the conversion (an `OverflowError` that names
/// nothing). Anything else is a `TypeError` naming the argument, as pyo3 raises for an `int`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Int(pub(crate) i128);

impl<'a, 'py> FromPyObject<'a, 'py> for Int {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        match obj.extract::<i128>() {
            Ok(v) => Ok(Int(v)),
            Err(e) if e.is_instance_of::<PyOverflowError>(obj.py()) => {
                Ok(Int(if obj.lt(0)? { i128::MIN } else { i128::MAX }))
            }
            Err(e) => Err(e),
        }
    }
}

impl std::fmt::Display for Int {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            i128::MAX => f.write_str("an integer of 2**127 or more"),
            i128::MIN => f.write_str("an integer of -2**127 or less"),
            v => write!(f, "{v}"),
        }
    }
}

impl Int {
    /// The value when it lies in `lo..=hi`, else an `isotrace.Error` naming the argument, the
    /// range and, after it, `more` (empty, or what the value would need).
    pub(crate) fn within(self, name: &str, lo: u64, hi: u64, more: impl FnOnce(i128) -> String) -> PyResult<u64> {
        if (i128::from(lo)..=i128::from(hi)).contains(&self.0) {
            return Ok(self.0 as u64);
        }
        Err(error(format!("{name} must be at least {lo} and at most {hi}, got {self}{}", more(self.0))))
    }
}
