//! `isotrace.render`: a built-in render scene traced by the path tracer (or another integrator)
//! into a float32 (H, W, 3) linear RGB array, row 0 at the top; `isotrace.raycast`: rays cast
//! directly against a field's surface. Both on all cores without the GIL, or on the GPU
//! (`device="gpu"`, through `isotrace-gpu`; see [`crate::gpu`]).

use crate::arrays::Int;
use crate::errors::error;
use crate::gpu::{Device, exclusive, gpu_error};
use isotrace_geom::Ray;
use isotrace_gpu::{Gpu, GpuError};
use isotrace_polygonize::human_bytes;
use isotrace_render::{
    Counters, Film, Implicit, ImplicitHits, Integrator, MarchCost, Marching, RenderSettings, World, film_bytes,
    render_counted,
};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyMemoryError;
use pyo3::prelude::*;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// The renderable scene of `scene`: a built-in render scene's name, a path to a scene file with a
/// `[render]` section, or a loaded `isotrace.Scene` with one.
fn render_scene_of(scene: &Bound<'_, PyAny>) -> PyResult<isotrace_render::World> {
    let setup = if let Ok(loaded) = scene.cast::<crate::scene::Scene>() {
        let loaded = loaded.borrow();
        loaded.inner.render.clone().ok_or_else(|| {
            error(format!("the scene {:?} has no [render] section (a camera and objects)", loaded.inner.name))
        })?
    } else {
        let name: String =
            scene.extract().map_err(|_| error("scene must be a built-in name, a path or an isotrace.Scene"))?;
        return isotrace_scene::load_world(&name).map_err(crate::errors::scene_error);
    };
    setup.world().map_err(|e| error(e.to_string()))
}

/// What `render_with_stats` returns: the image and what making it took.
#[pyclass(frozen, module = "isotrace")]
pub struct RenderResult {
    /// float32 (H, W, 3) linear RGB, row 0 at the top (what `render` returns).
    #[pyo3(get)]
    image: Py<PyAny>,
    /// The pixel samples traced (width · height · spp).
    #[pyo3(get)]
    samples: u64,
    /// The rays traced: camera, bounce and shadow rays.
    #[pyo3(get)]
    rays: u64,
    /// The wall-clock time of the render, in seconds (the GIL released; not counting the opening
    /// of the GPU by the first call that uses it).
    #[pyo3(get)]
    seconds: f64,
}

#[pymethods]
impl RenderResult {
    fn __repr__(&self) -> String {
        format!("RenderResult(samples={}, rays={}, seconds={:.3})", self.samples, self.rays, self.seconds)
    }
}

/// The samples of a pixel one `Gpu::render_samples` call adds: the device sums a call's samples in
/// `f32` before they join the film's `f64` sums, so short calls keep that sum short; the same
/// chunks every run give the same image.
const GPU_SAMPLES_PER_CALL: u32 = 16;

/// `world` rendered with `settings` on `gpu`, in calls of [`GPU_SAMPLES_PER_CALL`] samples.
fn render_on_gpu(
    gpu: &Gpu,
    world: &World,
    settings: &RenderSettings,
    counters: Option<&Counters>,
) -> Result<Film, GpuError> {
    let scene = gpu.upload(world)?;
    let mut film = Film::new(settings.width, settings.height)?;
    while film.samples < settings.spp {
        let count = GPU_SAMPLES_PER_CALL.min(settings.spp - film.samples);
        gpu.render_samples(&scene, settings, &mut film, count, counters)?;
    }
    Ok(film)
}

/// Renders with the settings of `render` on `device`, counting samples and rays when `counters` is
/// given; also returns the time spent opening the GPU (zero but for the first call to use it).
#[allow(clippy::too_many_arguments)]
fn render_image<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    width: Int,
    height: Int,
    spp: Int,
    max_depth: Option<Int>,
    seed: Int,
    integrator: &str,
    device: &str,
    counters: Option<&Counters>,
) -> PyResult<(Bound<'py, PyAny>, Duration)> {
    let u32_max = u64::from(u32::MAX);
    let none = |_| String::new();
    // a film of width × height, when both are positive: what it would need
    let film = |w: i128, h: i128| match (u64::try_from(w), u64::try_from(h)) {
        (Ok(w), Ok(h)) if w > 0 && h > 0 && film_bytes(w, h) < u64::MAX => {
            format!(" (a {w} × {h} film would need about {})", human_bytes(film_bytes(w, h)))
        }
        _ => String::new(),
    };
    let width = width.within("width", 1, u32_max, |w| film(w, height.0))? as u32;
    let height = height.within("height", 1, u32_max, |h| film(i128::from(width), h))? as u32;
    let spp = spp.within("spp", 1, u32_max, none)? as u32;
    let max_depth = match max_depth {
        Some(d) => Some(d.within("max_depth", 1, u32_max, none)? as u32),
        None => None,
    };
    let seed = seed.within("seed", 0, u32_max, none)? as u32;
    let integrator = Integrator::from_name(integrator)
        .ok_or_else(|| error(format!("no integrator {integrator:?}; there are: {}", Integrator::NAMES.join(", "))))?;
    let device = Device::from_name(device)?;
    let settings = RenderSettings { width, height, spp, max_depth, seed, integrator };
    // the film's size is refused here, before the scene is built
    settings.check().map_err(|e| error(e.to_string()))?;
    let built = render_scene_of(scene)?;
    let opening = Instant::now();
    let gpu = crate::gpu::select(py, device)?;
    let opening = opening.elapsed();
    let film = match gpu {
        None => py.detach(|| render_counted(&built, &settings, counters)).map_err(|e| error(e.to_string()))?,
        Some(gpu) => py.detach(|| exclusive(|| render_on_gpu(gpu, &built, &settings, counters))).map_err(gpu_error)?,
    };
    let image = PyArray1::from_vec(py, film.image()).reshape([height as usize, width as usize, 3])?.into_any();
    Ok((image, opening))
}

/// Renders `scene` (a built-in render scene's name such as "cornell", a scene file's path, or a
/// loaded `isotrace.Scene`, either with a `[render]` section) at `width` × `height` with `spp`
/// jittered samples a pixel and at most `max_depth` path segments (None: no limit): a float32
/// (H, W, 3) array, on the CPU's cores (`device="cpu"`), the GPU (`"gpu"`) or the GPU where one
/// opens, else the CPU (`"auto"`). `render_with_stats` also says how many samples and rays it took.
#[pyfunction]
#[pyo3(signature = (scene, width = Int(256), height = Int(256), spp = Int(64), max_depth = Some(Int(8)), seed = Int(0), integrator = "path", device = "cpu"),
       text_signature = "(scene, width=256, height=256, spp=64, max_depth=8, seed=0, integrator='path', device='cpu')")]
#[allow(clippy::too_many_arguments)]
pub fn render<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    width: Int,
    height: Int,
    spp: Int,
    max_depth: Option<Int>,
    seed: Int,
    integrator: &str,
    device: &str,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(render_image(py, scene, width, height, spp, max_depth, seed, integrator, device, None)?.0)
}

/// `render` with its counts: a `RenderResult` with the image, the pixel samples and rays
/// (camera, bounce and shadow rays) traced, and the wall-clock seconds (less the opening of the
/// GPU, where this call was the first to use it).
#[pyfunction]
#[pyo3(signature = (scene, width = Int(256), height = Int(256), spp = Int(64), max_depth = Some(Int(8)), seed = Int(0), integrator = "path", device = "cpu"),
       text_signature = "(scene, width=256, height=256, spp=64, max_depth=8, seed=0, integrator='path', device='cpu')")]
#[allow(clippy::too_many_arguments)]
pub fn render_with_stats<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    width: Int,
    height: Int,
    spp: Int,
    max_depth: Option<Int>,
    seed: Int,
    integrator: &str,
    device: &str,
) -> PyResult<RenderResult> {
    let counters = Counters::default();
    let start = Instant::now();
    let (image, opening) =
        render_image(py, scene, width, height, spp, max_depth, seed, integrator, device, Some(&counters))?;
    let seconds = start.elapsed().saturating_sub(opening).as_secs_f64();
    Ok(RenderResult {
        image: image.unbind(),
        samples: counters.samples.load(Ordering::Relaxed),
        rays: counters.rays.load(Ordering::Relaxed),
        seconds,
    })
}

/// The built-in render scenes as (name, description) pairs.
#[pyfunction]
pub fn render_scenes() -> Vec<(&'static str, &'static str)> {
    isotrace_scene::builtins_of(isotrace_scene::BuiltinKind::Render).map(|b| (b.name, b.description)).collect()
}

/// What `raycast_with_stats` returns: the hits and what each ray cost.
#[pyclass(frozen, module = "isotrace")]
pub struct RaycastResult {
    /// float64 (N,) ray parameters of the hits, inf where missed.
    #[pyo3(get)]
    t: Py<PyAny>,
    /// float64 (N, 3) unit outward normals at the hits, 0 where missed.
    #[pyo3(get)]
    normals: Py<PyAny>,
    /// int64 (N,) evaluations of the field each ray took (march steps, the probe, the refinement).
    #[pyo3(get)]
    evaluations: Py<PyAny>,
    /// int64 (N,) march steps each ray took.
    #[pyo3(get)]
    steps: Py<PyAny>,
}

#[pymethods]
impl RaycastResult {
    fn __len__(&self, py: Python<'_>) -> PyResult<usize> {
        self.t.bind(py).len()
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!("RaycastResult({} rays)", self.t.bind(py).len()?))
    }
}

/// The rays' hits on the surface of `field`: `(t, normals, costs)`.
type Cast = (Vec<f64>, Vec<f64>, Vec<MarchCost>);

/// The hits of `rays` on `surface`, cast on `gpu`. Rays that can hit nothing ([`Ray::is_valid`]:
/// NaN, infinite or zero components, an empty range) stay on the host as misses that cost
/// nothing, as the CPU reports them; the others go to the device.
fn cast_on_gpu(gpu: &Gpu, surface: &Implicit, rays: &crate::accel::RaySource<'_>) -> PyResult<ImplicitHits> {
    let no_memory = |what: &str| PyMemoryError::new_err(format!("could not allocate {what} for {} rays", rays.len));
    let mut valid: Vec<Ray> = Vec::new();
    valid.try_reserve_exact(rays.len).map_err(|_| no_memory("the rays"))?;
    valid.extend((0..rays.len).map(|i| rays.at(i)).filter(Ray::is_valid));
    let cast = exclusive(|| gpu.raycast(surface, &valid)).map_err(gpu_error)?;
    if valid.len() == rays.len {
        return Ok(cast);
    }
    // scatter the valid rays' hits back among the misses
    let mut hits = ImplicitHits::default();
    hits.t.try_reserve_exact(rays.len).map_err(|_| no_memory("the hits"))?;
    hits.normals.try_reserve_exact(rays.len).map_err(|_| no_memory("the normals"))?;
    hits.costs.try_reserve_exact(rays.len).map_err(|_| no_memory("the costs"))?;
    let mut next = 0;
    for i in 0..rays.len {
        if rays.at(i).is_valid() {
            hits.t.push(cast.t[next]);
            hits.normals.push(cast.normals[next]);
            hits.costs.push(cast.costs[next]);
            next += 1;
        } else {
            hits.t.push(f64::INFINITY);
            hits.normals.push([0.0; 3]);
            hits.costs.push(MarchCost::default());
        }
    }
    Ok(hits)
}

/// Casts the rays of `raycast` on `device`: on all cores, or on the GPU; without the GIL.
#[allow(clippy::too_many_arguments)]
fn cast(
    py: Python<'_>,
    field: &Bound<'_, PyAny>,
    origins: &Bound<'_, PyAny>,
    directions: &Bound<'_, PyAny>,
    tmin: Option<&Bound<'_, PyAny>>,
    tmax: Option<&Bound<'_, PyAny>>,
    marching: &str,
    device: &str,
) -> PyResult<Cast> {
    let marching = match marching {
        "segment" => Marching::Segment,
        "sphere" => Marching::Sphere,
        other => {
            return Err(error(format!("unknown marching {other:?}: use \"segment\" or \"sphere\"")));
        }
    };
    let device = Device::from_name(device)?;
    let field = crate::fields::field_of(field)?;
    let surface = py.detach(|| Implicit::new(field)).map_err(|e| error(e.to_string()))?.with_marching(marching);
    let zero = 0.0f64.into_pyobject(py)?.into_any();
    let inf = f64::INFINITY.into_pyobject(py)?.into_any();
    crate::accel::with_rays(origins, directions, tmin.unwrap_or(&zero), tmax.unwrap_or(&inf), |rays| {
        // (the rays are read first, so that bad ones are refused before a GPU is opened)
        let hits = match crate::gpu::select(py, device)? {
            None => py.detach(|| surface.intersect_many(rays.len, |i| rays.at(i))),
            Some(gpu) => py.detach(|| cast_on_gpu(gpu, &surface, rays))?,
        };
        Ok((hits.t, hits.normals.into_iter().flatten().collect(), hits.costs))
    })?
}

/// The `(t, normals)` arrays of a cast.
fn hit_arrays<'py>(
    py: Python<'py>,
    t: Vec<f64>,
    normals: Vec<f64>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let n = t.len();
    Ok((PyArray1::from_vec(py, t).into_any(), PyArray1::from_vec(py, normals).reshape([n, 3])?.into_any()))
}

/// Casts every ray `origins[i] + t · directions[i]` (t in [tmin, tmax]) against the surface of a
/// `Field` or `Blobby` directly (segment tracing: local directional Lipschitz bounds, empty space
/// jumped, a probe and a bracketed refinement; see `isotrace_render::implicit`): returns `(t,
/// normals)`, float64 (N,) distances (inf where missed) and (N, 3) unit outward normals (0 where
/// missed). `marching="sphere"` marches with one global Lipschitz constant instead (plain sphere
/// tracing, the baseline). `device="gpu"` casts on the GPU (the same march in single precision;
/// `"auto"`: the GPU where one opens, else the CPU). `raycast_with_stats` also gives each ray's
/// cost.
#[pyfunction]
#[pyo3(signature = (field, origins, directions, tmin = None, tmax = None, marching = "segment", device = "cpu"))]
pub fn raycast<'py>(
    py: Python<'py>,
    field: &Bound<'py, PyAny>,
    origins: &Bound<'py, PyAny>,
    directions: &Bound<'py, PyAny>,
    tmin: Option<&Bound<'py, PyAny>>,
    tmax: Option<&Bound<'py, PyAny>>,
    marching: &str,
    device: &str,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let (t, normals, _) = cast(py, field, origins, directions, tmin, tmax, marching, device)?;
    hit_arrays(py, t, normals)
}

/// `raycast` with each ray's cost: a `RaycastResult` with `t`, `normals`, and (N,) int64 counts
/// of the field's `evaluations` and the march `steps`.
#[pyfunction]
#[pyo3(signature = (field, origins, directions, tmin = None, tmax = None, marching = "segment", device = "cpu"))]
pub fn raycast_with_stats<'py>(
    py: Python<'py>,
    field: &Bound<'py, PyAny>,
    origins: &Bound<'py, PyAny>,
    directions: &Bound<'py, PyAny>,
    tmin: Option<&Bound<'py, PyAny>>,
    tmax: Option<&Bound<'py, PyAny>>,
    marching: &str,
    device: &str,
) -> PyResult<RaycastResult> {
    let (t, normals, costs) = cast(py, field, origins, directions, tmin, tmax, marching, device)?;
    let (t, normals) = hit_arrays(py, t, normals)?;
    let count = |f: fn(&MarchCost) -> u32| PyArray1::from_vec(py, costs.iter().map(|c| i64::from(f(c))).collect());
    Ok(RaycastResult {
        t: t.unbind(),
        normals: normals.unbind(),
        evaluations: count(|c| c.evaluations).into_any().unbind(),
        steps: count(|c| c.steps).into_any().unbind(),
    })
}
