//! `isotrace.render`: a built-in render scene traced by the path tracer (or another integrator)
//! into a float32 (H, W, 3) linear RGB array, row 0 at the top, on all cores without the GIL.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use isotrace_render::{Counters, Film, Integrator, RenderSettings, render_samples};
use pyo3::types::PyDict;
use std::sync::atomic::Ordering;

/// Renders `scene` (a built-in render scene's name, such as "cornell") at `width` × `height` with
/// `spp` jittered samples a pixel and at most `max_depth` path segments (None: no limit).
#[pyfunction]
/// With `stats`, returns `(image, {"samples": ..., "rays": ..., "seconds": ...})`: the pixel
/// samples and rays (camera, bounce and shadow rays) traced and the wall-clock time.
#[pyo3(signature = (scene, width = 256, height = 256, spp = 64, max_depth = Some(8), seed = 0, integrator = "path", stats = false))]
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
    stats: bool,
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
    let counters = Counters::default();
    let start = std::time::Instant::now();
    let film = py
        .detach(|| {
            settings.check()?;
            let mut film = Film::new(width, height)?;
            render_samples(&built, &settings, &mut film, spp, Some(&counters)).map(|()| film)
        })
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let seconds = start.elapsed().as_secs_f64();
    let image = PyArray1::from_vec(py, film.image()).reshape([height as usize, width as usize, 3])?.into_any();
    if !stats {
        return Ok(image);
    }
    let info = PyDict::new(py);
    info.set_item("samples", counters.samples.load(Ordering::Relaxed))?;
    info.set_item("rays", counters.rays.load(Ordering::Relaxed))?;
    info.set_item("seconds", seconds)?;
    Ok((image, info).into_pyobject(py)?.into_any())
}

/// The built-in render scenes as (name, description) pairs.
#[pyfunction]
pub fn render_scenes() -> Vec<(&'static str, &'static str)> {
    isotrace_scene::RENDER_SCENES.to_vec()
}
