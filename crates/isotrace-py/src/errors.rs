//! The exceptions the binding raises: `isotrace.Error` (a `ValueError`) and its subclasses, defined
//! in Python (`python/isotrace/_errors.py`, so that they have constructors, attributes and
//! pickling) and imported here; and the conversions of the core crates' errors into them.

use isotrace_polygonize::PolygonizeError as CorePolygonizeError;
use pyo3::exceptions::PyMemoryError;
use pyo3::prelude::*;

pyo3::import_exception!(isotrace._errors, Error);
pyo3::import_exception!(isotrace._errors, SceneError);
pyo3::import_exception!(isotrace._errors, MeshReadError);
pyo3::import_exception!(isotrace._errors, PolygonizeError);
pyo3::import_exception!(isotrace._errors, GpuError);

/// An `isotrace.Error` with this message: bad input that no more specific class describes.
pub(crate) fn error(message: impl Into<String>) -> PyErr {
    Error::new_err(message.into())
}

/// An `isotrace.SceneError` carrying the file, line and column (None where the error has none).
pub(crate) fn scene_error(e: isotrace_scene::SceneError) -> PyErr {
    let position = |n: usize| (n > 0).then_some(n);
    SceneError::new_err((e.message, e.file, position(e.line), position(e.column)))
}

/// An `isotrace.MeshReadError` for a mesh file that could not be read.
pub(crate) fn mesh_read_error(e: isotrace_mesh::MeshError, path: &std::path::Path) -> PyErr {
    MeshReadError::new_err((e.to_string(), path.to_string_lossy().into_owned()))
}

/// An `isotrace.PolygonizeError`, or a `MemoryError` where the mesh would not fit in memory.
pub(crate) fn polygonize_error(e: CorePolygonizeError) -> PyErr {
    match e {
        CorePolygonizeError::OutOfMemory { .. } => PyMemoryError::new_err(e.to_string()),
        _ => PolygonizeError::new_err(e.to_string()),
    }
}
