//! Python meshes: numpy views of an indexed triangle mesh, checks and saving; and `polygonize`.

use crate::fields::field_of;
use crate::scene::Scene;
use isotrace_geom::Aabb;
use isotrace_polygonize::{GridSpec, MeshOptions};
use numpy::ndarray::Array2;
use numpy::PyArray2;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;

/// An indexed triangle mesh. `vertices` (V, 3) float32, `faces` (F, 3) uint32, `normals` (V, 3)
/// float32 are numpy arrays, copied out on each access.
#[pyclass(module = "isotrace._isotrace", frozen)]
pub struct Mesh {
    pub(crate) inner: isotrace_mesh::Mesh,
}

fn rows<T: Copy + numpy::Element>(py: Python<'_>, flat: Vec<T>) -> Bound<'_, PyArray2<T>> {
    let n = flat.len() / 3;
    PyArray2::from_owned_array(py, Array2::from_shape_vec((n, 3), flat).expect("n × 3"))
}

#[pymethods]
impl Mesh {
    /// Vertex positions, (V, 3) float32.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        rows(py, self.inner.positions.iter().flat_map(|p| p.to_array()).collect())
    }

    /// Triangles as vertex indices, (F, 3) uint32, counter-clockwise seen from outside.
    #[getter]
    fn faces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u32>> {
        rows(py, self.inner.triangles.iter().flatten().copied().collect())
    }

    /// Unit vertex normals pointing outward, (V, 3) float32 (empty when not computed).
    #[getter]
    fn normals<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        rows(py, self.inner.normals.iter().flat_map(|p| p.to_array()).collect())
    }

    /// Writes the mesh; the format follows the extension (.ply, .obj, .stl). Atomic.
    fn save(&self, py: Python<'_>, path: std::path::PathBuf) -> PyResult<()> {
        py.detach(|| self.inner.save(&path)).map_err(|e| PyOSError::new_err(e.to_string()))
    }

    /// True when every edge is shared by exactly two triangles, in opposite directions.
    fn is_watertight(&self) -> bool {
        self.inner.is_watertight()
    }

    /// True when no edge is shared by more than two triangles, no triangle repeats a vertex, and no
    /// vertex joins two sheets that only touch there.
    fn is_manifold(&self) -> bool {
        self.inner.is_manifold()
    }

    /// The total surface area.
    fn area(&self) -> f64 {
        self.inner.area()
    }

    /// The enclosed volume (signed: positive for an outward-oriented closed mesh).
    fn volume(&self) -> f64 {
        self.inner.volume()
    }

    /// V − E + F.
    fn euler_characteristic(&self) -> i64 {
        self.inner.euler_characteristic()
    }

    /// The number of triangles.
    fn __len__(&self) -> usize {
        self.inner.triangles.len()
    }

    fn __repr__(&self) -> String {
        format!("Mesh(vertices={}, faces={})", self.inner.positions.len(), self.inner.triangles.len())
    }
}

fn parse_bounds(obj: &Bound<'_, PyAny>) -> PyResult<Aabb> {
    let (lo, hi): (Bound<'_, PyAny>, Bound<'_, PyAny>) = obj
        .extract()
        .map_err(|_| PyValueError::new_err("bounds must be a pair (lo, hi) of three numbers each"))?;
    let (lo, hi) = (crate::arrays::vec3(&lo, "bounds lo")?, crate::arrays::vec3(&hi, "bounds hi")?);
    if !(lo.is_finite() && hi.is_finite() && lo.cmplt(hi).all()) {
        return Err(PyValueError::new_err(format!(
            "bounds must be finite with lo < hi on every axis, got lo = {lo}, hi = {hi}"
        )));
    }
    Ok(Aabb::new(lo, hi))
}

/// Polygonizes a field (a `Field`, `Blobby` or `Scene`) over `bounds` = (lo, hi) with `resolution`
/// cells along the longest axis. `bounds` defaults to the scene's, or a box around the surface;
/// `resolution` to the scene's, or 128. `method` is "mc" (marching cubes). Releases the GIL.
#[pyfunction]
#[pyo3(signature = (field, bounds = None, resolution = None, method = "mc", normals = true))]
pub fn polygonize(
    py: Python<'_>,
    field: &Bound<'_, PyAny>,
    bounds: Option<&Bound<'_, PyAny>>,
    resolution: Option<u32>,
    method: &str,
    normals: bool,
) -> PyResult<Mesh> {
    if method != "mc" {
        return Err(PyValueError::new_err(format!("unknown method {method:?}; expected \"mc\" (marching cubes)")));
    }
    let scene = field.cast::<Scene>().ok().map(|s| s.get());
    let f = field_of(field)?;
    f.validate().map_err(PyValueError::new_err)?;
    let resolution = resolution.or(scene.map(|s| s.inner.mesh.resolution)).unwrap_or(128);
    if !(1..=isotrace_scene::MAX_RESOLUTION).contains(&resolution) {
        return Err(PyValueError::new_err(format!(
            "resolution must be between 1 and {}, got {resolution}",
            isotrace_scene::MAX_RESOLUTION
        )));
    }
    let region = match (bounds, scene) {
        (Some(b), _) => parse_bounds(b)?,
        (None, Some(s)) => s.inner.bounds().map_err(|e| PyValueError::new_err(e.to_string()))?,
        (None, None) => {
            let b = py.detach(|| {
                f.prepare();
                f.surface_bounds(6)
            });
            let b = b.ok_or_else(|| {
                PyValueError::new_err("the field's solid is empty or unbounded; pass bounds=(lo, hi)")
            })?;
            // leave two cells of outside around the surface so the mesh closes
            b.expanded(2.0 * b.size().max_element() / resolution.max(1) as f64 + 1e-9)
        }
    };
    let grid = GridSpec::cubic(region, resolution as usize);
    let options = MeshOptions { normals, ..MeshOptions::default() };
    let mesh = py.detach(|| {
        f.prepare();
        isotrace_polygonize::marching_cubes(&f, &grid, &options, None)
    });
    mesh.map(|inner| Mesh { inner }).map_err(|e| PyValueError::new_err(e.to_string()))
}
