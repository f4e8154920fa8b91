//! The Python binding of isotrace, `isotrace._isotrace`: the only crate that knows Python. The
//! package `isotrace` (python/isotrace) re-exports it with type stubs and docstrings.
//!
//! Arrays come in as numpy (float32 or float64, read in place when C-contiguous) and go out as
//! owned numpy arrays; every long call releases the GIL and runs on all cores (or, for `render`
//! and `raycast` with `device="gpu"`, on the process's one GPU device: see `gpu`).

mod accel;
mod arrays;
mod cli;
mod errors;
mod fields;
mod gpu;
mod mesh;
mod render;
mod scene;
mod volume;

use pyo3::prelude::*;

/// The compiled core of isotrace.
#[pymodule]
fn _isotrace(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<accel::Accel>()?;
    m.add_class::<accel::Hits>()?;
    m.add_class::<accel::Nearest>()?;
    m.add_class::<accel::Frustum>()?;
    m.add_class::<fields::Blobby>()?;
    m.add_class::<fields::Field>()?;
    m.add_class::<mesh::Mesh>()?;
    m.add_class::<scene::Scene>()?;
    m.add_function(wrap_pyfunction!(mesh::polygonize, m)?)?;
    m.add_function(wrap_pyfunction!(volume::marching_cubes, m)?)?;
    m.add_function(wrap_pyfunction!(scene::load_scene, m)?)?;
    m.add_function(wrap_pyfunction!(scene::parse_scene, m)?)?;
    m.add_function(wrap_pyfunction!(scene::builtin_scene, m)?)?;
    m.add_function(wrap_pyfunction!(scene::builtin_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(render::render, m)?)?;
    m.add_function(wrap_pyfunction!(render::render_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(render::raycast, m)?)?;
    m.add_function(wrap_pyfunction!(render::render_with_stats, m)?)?;
    m.add_function(wrap_pyfunction!(render::raycast_with_stats, m)?)?;
    m.add_function(wrap_pyfunction!(gpu::devices, m)?)?;
    m.add_class::<render::RenderResult>()?;
    m.add_class::<render::RaycastResult>()?;
    m.add_function(wrap_pyfunction!(cli::run_cli, m)?)?;
    m.add("KERNELS", isotrace_field::Kernel::NAMES.to_vec())?;
    m.add("MAX_BYTES", arrays::MAX_BYTES)?;
    m.add("STRUCTURES", isotrace_accel::StructureKind::NAMES.to_vec())?;
    m.add("METHODS", isotrace_polygonize::Method::ALL.iter().map(|m| m.name()).collect::<Vec<_>>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
