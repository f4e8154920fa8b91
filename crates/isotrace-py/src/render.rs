//! `isotrace.render`: a built-in render scene traced by the path tracer (or another integrator)
//! into a float32 (H, W, 3) linear RGB array, row 0 at the top; `isotrace.raycast`: rays cast
//! directly against a field's surface. Both on all cores without the GIL.

use isotrace_render::{Counters, Implicit, Integrator, MarchCost, Marching, RenderSettings, render_counted};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use std::sync::atomic::Ordering;

/// The renderable scene of `scene`: a built-in render scene's name, a path to a scene file with a
/// `[render]` section, or a loaded `isotrace.Scene` with one.
fn render_scene_of(scene: &Bound<'_, PyAny>) -> PyResult<isotrace_render::World> {
    let setup = if let Ok(loaded) = scene.cast::<crate::scene::Scene>() {
        let loaded = loaded.borrow();
        loaded.inner.render.clone().ok_or_else(|| {
            PyValueError::new_err(format!(
                "the scene {:?} has no [render] section (a camera and objects)",
                loaded.inner.name
            ))
        })?
    } else {
        let name: String = scene
            .extract()
            .map_err(|_| PyValueError::new_err("scene must be a built-in name, a path or an isotrace.Scene"))?;
        return isotrace_scene::load_world(&name).map_err(|e| PyValueError::new_err(e.to_string()));
    };
    setup.world().map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Renders `scene` (a built-in render scene's name such as "cornell", a scene file's path, or a
/// loaded `isotrace.Scene`, either with a `[render]` section) at `width` × `height` with `spp`
/// jittered samples a pixel and at most `max_depth` path segments (None: no limit).
/// With `stats`, returns `(image, {"samples": ..., "rays": ..., "seconds": ...})`: the pixel
/// samples and rays (camera, bounce and shadow rays) traced and the wall-clock time.
#[pyfunction]
#[pyo3(signature = (scene, width = 256, height = 256, spp = 64, max_depth = Some(8), seed = 0, integrator = "path", stats = false))]
#[allow(clippy::too_many_arguments)]
pub fn render<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    width: u32,
    height: u32,
    spp: u32,
    max_depth: Option<u32>,
    seed: u32,
    integrator: &str,
    stats: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let built = render_scene_of(scene)?;
    let integrator = Integrator::from_name(integrator).ok_or_else(|| {
        PyValueError::new_err(format!("no integrator {integrator:?}; there are: {}", Integrator::NAMES.join(", ")))
    })?;
    let settings = RenderSettings { width, height, spp, max_depth, seed, integrator };
    let counters = Counters::default();
    let start = std::time::Instant::now();
    let film = py
        .detach(|| render_counted(&built, &settings, Some(&counters)))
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
    isotrace_scene::builtins_of(isotrace_scene::BuiltinKind::Render).map(|b| (b.name, b.description)).collect()
}

/// Casts every ray `origins[i] + t · directions[i]` (t in [tmin, tmax]) against the surface of a
/// `Field` or `Blobby` directly (segment tracing: local directional Lipschitz bounds, empty space
/// jumped, a probe and a bracketed refinement; see `isotrace_render::implicit`): returns `(t,
/// normals)`, float64 (N,) distances (inf where missed) and (N, 3) unit outward normals (0 where
/// missed); with `stats`, also a dict of (N,) int64 counts, "evaluations" of the field and march
/// "steps" each ray took. `marching="sphere"` marches with one global Lipschitz constant instead
/// (plain sphere tracing, the baseline).
#[pyfunction]
#[pyo3(signature = (field, origins, directions, tmin = None, tmax = None, stats = false, marching = "segment"))]
#[allow(clippy::too_many_arguments)]
pub fn raycast<'py>(
    py: Python<'py>,
    field: &Bound<'py, PyAny>,
    origins: &Bound<'py, PyAny>,
    directions: &Bound<'py, PyAny>,
    tmin: Option<&Bound<'py, PyAny>>,
    tmax: Option<&Bound<'py, PyAny>>,
    stats: bool,
    marching: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let marching = match marching {
        "segment" => Marching::Segment,
        "sphere" => Marching::Sphere,
        other => {
            return Err(PyValueError::new_err(format!("unknown marching {other:?}: use \"segment\" or \"sphere\"")));
        }
    };
    let field = crate::fields::field_of(field)?;
    let surface =
        py.detach(|| Implicit::new(field)).map_err(|e| PyValueError::new_err(e.to_string()))?.with_marching(marching);
    let zero = 0.0f64.into_pyobject(py)?.into_any();
    let inf = f64::INFINITY.into_pyobject(py)?.into_any();
    let (t, normals, costs) =
        crate::accel::with_rays(origins, directions, tmin.unwrap_or(&zero), tmax.unwrap_or(&inf), |rays| {
            let n = rays.len;
            let (mut t, mut normals, mut costs) =
                (vec![f64::INFINITY; n], vec![0.0f64; 3 * n], vec![MarchCost::default(); n]);
            py.detach(|| {
                const CHUNK: usize = 64;
                t.par_chunks_mut(CHUNK)
                    .zip(normals.par_chunks_mut(3 * CHUNK))
                    .zip(costs.par_chunks_mut(CHUNK))
                    .enumerate()
                    .for_each(|(c, ((t, normals), costs))| {
                        for k in 0..t.len() {
                            let (hit, cost) = surface.intersect(&rays.at(c * CHUNK + k));
                            costs[k] = cost;
                            if let Some(h) = hit {
                                t[k] = h.t;
                                normals[3 * k..3 * k + 3].copy_from_slice(&h.normal.to_array());
                            }
                        }
                    })
            });
            (t, normals, costs)
        })?;
    let n = t.len();
    let t = PyArray1::from_vec(py, t).into_any();
    let normals = PyArray1::from_vec(py, normals).reshape([n, 3])?.into_any();
    if stats {
        let info = PyDict::new(py);
        info.set_item("evaluations", PyArray1::from_vec(py, costs.iter().map(|c| i64::from(c.evaluations)).collect()))?;
        info.set_item("steps", PyArray1::from_vec(py, costs.iter().map(|c| i64::from(c.steps)).collect()))?;
        Ok((t, normals, info).into_pyobject(py)?.into_any())
    } else {
        Ok((t, normals).into_pyobject(py)?.into_any())
    }
}
