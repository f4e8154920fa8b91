//! `isotrace.render`: a built-in render scene traced by the path tracer (or another integrator)
//! into a float32 (H, W, 3) linear RGB array, row 0 at the top, on all cores without the GIL.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use isotrace_render::{Integrator, RenderSettings};

/// Renders `scene` (a built-in render scene's name, such as "cornell") at `width` × `height` with
/// `spp` jittered samples a pixel and at most `max_depth` path segments (None: no limit).
#[pyfunction]
#[pyo3(signature = (scene, width = 256, height = 256, spp = 64, max_depth = Some(8), seed = 0, integrator = "path"))]
#[allow(clippy::too_many_arguments)]
pub fn render<'py>(
    py: Python<'py>,
    scene: &str,
    width: u32,
    height: u32,
    spp: u32,
    max_depth: Option<u32>,
    seed: u32,
    integrator: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let built = isotrace_scene::render_scene(scene)
        .ok_or_else(|| {
            let names: Vec<&str> = isotrace_scene::RENDER_SCENES.iter().map(|(n, _)| *n).collect();
            PyValueError::new_err(format!("no built-in render scene {scene:?}; there are: {}", names.join(", ")))
        })?
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let integrator = Integrator::from_name(integrator).ok_or_else(|| {
        PyValueError::new_err(format!("no integrator {integrator:?}; there are: {}", Integrator::NAMES.join(", ")))
    })?;
    let settings = RenderSettings { width, height, spp, max_depth, seed, integrator };
    let film = py.detach(|| isotrace_render::render(&built, &settings)).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let image = PyArray1::from_vec(py, film.image());
    Ok(image.reshape([height as usize, width as usize, 3])?.into_any())
}

/// The built-in render scenes as (name, description) pairs.
#[pyfunction]
pub fn render_scenes() -> Vec<(&'static str, &'static str)> {
    isotrace_scene::RENDER_SCENES.to_vec()
}
