//! Python meshes: numpy views of an indexed triangle mesh, checks and saving; and `polygonize`.

use crate::arrays::{Int, array_shape, check_memory, finite_f32_rows};
use crate::errors::{error, mesh_read_error, polygonize_error};
use crate::fields::field_of;
use crate::scene::Scene;
use isotrace_field::Field;
use isotrace_geom::Aabb;
use isotrace_polygonize::{GridSpec, MeshOptions, Method, Octree, PolygonizeError, Polygonizer, human_bytes};
use numpy::ndarray::ArrayView2;
use numpy::{PyArray2, PyUntypedArray};
use pyo3::exceptions::{PyImportError, PyOSError, PyTypeError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyDict;
use std::sync::{Arc, Mutex};

/// An indexed triangle mesh. `vertices` (V, 3) float32, `faces` (F, 3) uint32 and `normals`
/// (V, 3) float32 are read-only numpy arrays over the mesh's own memory (no copy), made on first
/// access and the same object after.
#[pyclass(module = "isotrace._isotrace", frozen)]
pub struct Mesh {
    /// Shared with the [`MeshMemory`] bases of the arrays, which keep it alive (the arrays cannot
    /// refer to this object itself: it holds them, and numpy arrays take no part in the cycle
    /// collector, so the cycle would never be freed).
    pub(crate) inner: Arc<isotrace_mesh::Mesh>,
    vertices: PyOnceLock<Py<PyArray2<f32>>>,
    faces: PyOnceLock<Py<PyArray2<u32>>>,
    normals: PyOnceLock<Py<PyArray2<f32>>>,
}

impl Mesh {
    /// Wraps a mesh; its arrays are made on first access.
    pub(crate) fn new(inner: isotrace_mesh::Mesh) -> Self {
        Self {
            inner: Arc::new(inner),
            vertices: PyOnceLock::new(),
            faces: PyOnceLock::new(),
            normals: PyOnceLock::new(),
        }
    }
}

/// The base object of a [`Mesh`]'s numpy arrays: it keeps the mesh's memory alive for as long as
/// any of its arrays lives.
#[pyclass(module = "isotrace._isotrace", frozen)]
struct MeshMemory {
    _mesh: Arc<isotrace_mesh::Mesh>,
}

/// The rows of `rows` as an (n, 3) view of their components: `T` is three `E` laid out one after
/// another with no padding (checked below), as glam's `Vec3` (`#[repr(C)]` x, y, z) and `[u32; 3]` are.
fn rows_view<T, E>(rows: &[T]) -> ArrayView2<'_, E> {
    assert!(
        std::mem::size_of::<T>() == 3 * std::mem::size_of::<E>()
            && std::mem::align_of::<T>() == std::mem::align_of::<E>()
    );
    // SAFETY: `T` is three `E` with nothing between them (the sizes and alignments agree, and
    // the types used here are `#[repr(C)]` structs or arrays of `E`), so `rows` is `3 · len`
    // contiguous, initialized `E`, borrowed for as long as `rows` is.
    let flat = unsafe { std::slice::from_raw_parts(rows.as_ptr().cast::<E>(), 3 * rows.len()) };
    ArrayView2::from_shape((rows.len(), 3), flat).expect("n × 3")
}

/// A read-only (n, 3) numpy array over the rows that `rows` picks out of `mesh`, without copying
/// them: the memory stays the mesh's, kept alive by the array's base (a [`MeshMemory`]).
fn borrowed_rows<'py, T, E: numpy::Element>(
    py: Python<'py>,
    mesh: &Arc<isotrace_mesh::Mesh>,
    rows: impl Fn(&isotrace_mesh::Mesh) -> &[T],
) -> PyResult<Py<PyArray2<E>>> {
    let view = rows_view::<T, E>(rows(mesh));
    let owner = Bound::new(py, MeshMemory { _mesh: Arc::clone(mesh) })?;
    // SAFETY: the rows belong to the mesh behind the `Arc`, which nothing changes or moves once it
    // is shared (`Mesh` is frozen and hands out no mutable access), and the array holds `owner`,
    // which holds the `Arc`, so the memory outlives the array. The array is made read-only at
    // once, and numpy refuses to make it writeable again (its base exposes no writeable buffer).
    let a = unsafe { PyArray2::borrow_from_array(&view, owner.into_any()) };
    let kwargs = PyDict::new(py);
    kwargs.set_item("write", false)?;
    a.call_method("setflags", (), Some(&kwargs))?;
    Ok(a.unbind())
}

/// Reads an (F, 3) array of vertex indices below `vertices`: integers of any width and byte
/// order (or Python ints), refusing floats, booleans and anything else that is not an index, and
/// any index that is negative or not below `vertices` (uint64 values past int64 included).
pub(crate) fn faces_of(obj: &Bound<'_, PyAny>, vertices: usize) -> PyResult<Vec<[u32; 3]>> {
    let np = obj.py().import("numpy")?;
    let shape_error = || error("faces must be an (F, 3) array of vertex indices");
    let not_integers = |what: &dyn std::fmt::Display| {
        PyTypeError::new_err(format!(
            "faces must be integer vertex indices, got {what} (convert with faces.astype(int) if the values \
             are whole numbers)"
        ))
    };
    let out_of_range = |f: usize, v: &dyn std::fmt::Display| {
        error(format!("face {f} refers to vertex {v}, but there are {vertices} vertices"))
    };
    let mut a = np.call_method1("asarray", (obj,)).map_err(|_| shape_error())?;
    let (shape, mut kind) = array_shape(&a).ok_or_else(shape_error)?;
    if kind == b'f' && !obj.is_instance_of::<PyUntypedArray>() {
        // a list of Python ints that numpy made float64 (int64 with uint64-sized values): the ints
        a = np.call_method1("array", (obj, "object")).map_err(|_| shape_error())?;
        kind = b'O';
    }
    if shape.len() != 2 {
        return Err(shape_error());
    }
    if shape[1] != 3 {
        return Err(error(format!("faces must have shape (F, 3), got {shape:?}")));
    }
    // the int64 (or uint64) copy, then the uint32 triangles: 24 + 12 bytes a face; Python objects
    // are read as lists of ints first (a list and three ints a face: about 160 bytes)
    let each = if kind == b'O' { 160 } else { 36 };
    check_memory("faces", &format!("reading {} faces", shape[0]), shape[0] as u64, each)?;
    if kind == b'O' {
        // Python objects, one by one: ints of any size (and numpy's integers), nothing else
        let rows: Vec<[Int; 3]> =
            a.call_method0("tolist")?.extract().map_err(|_| not_integers(&"numbers that are not all integers"))?;
        let mut out = Vec::with_capacity(rows.len());
        for (f, row) in rows.iter().enumerate() {
            let mut t = [0u32; 3];
            for (k, v) in row.iter().enumerate() {
                t[k] =
                    u32::try_from(v.0).ok().filter(|&v| (v as usize) < vertices).ok_or_else(|| out_of_range(f, v))?;
            }
            out.push(t);
        }
        return Ok(out);
    }
    // (no faces at all may come in any real dtype: `np.zeros((0, 3))` is float64)
    let empty = shape[0] == 0 && matches!(kind, b'b' | b'f');
    if !(matches!(kind, b'i' | b'u') || empty) {
        return Err(not_integers(&format!("an array of dtype {}", a.getattr("dtype")?)));
    }
    let mut out = Vec::with_capacity(shape[0]);
    // uint64 as itself (its values past 2**63 would wrap in int64), every other integer as int64
    let wide_unsigned = a.getattr("dtype")?.getattr("itemsize")?.extract::<usize>()? == 8 && kind == b'u';
    if wide_unsigned {
        let a: numpy::PyReadonlyArray2<'_, u64> = a.call_method1("astype", ("=u8",))?.extract()?;
        for (f, row) in a.as_array().rows().into_iter().enumerate() {
            let mut t = [0u32; 3];
            for (k, &v) in row.iter().enumerate() {
                if v >= vertices as u64 {
                    return Err(out_of_range(f, &v));
                }
                t[k] = v as u32;
            }
            out.push(t);
        }
    } else {
        let a: numpy::PyReadonlyArray2<'_, i64> = a.call_method1("astype", ("=i8",))?.extract()?;
        for (f, row) in a.as_array().rows().into_iter().enumerate() {
            let mut t = [0u32; 3];
            for (k, &v) in row.iter().enumerate() {
                if v < 0 || v as u64 >= vertices as u64 {
                    return Err(out_of_range(f, &v));
                }
                t[k] = v as u32;
            }
            out.push(t);
        }
    }
    Ok(out)
}

#[pymethods]
impl Mesh {
    /// A mesh of your own arrays: `vertices` (V, 3), `faces` (F, 3) vertex indices, optional
    /// `normals` (V, 3); for instance to check another library's mesh with `is_watertight()`.
    #[new]
    #[pyo3(signature = (vertices, faces, normals = None))]
    fn py_new(
        vertices: &Bound<'_, PyAny>,
        faces: &Bound<'_, PyAny>,
        normals: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let positions = finite_f32_rows(vertices, "vertices", "vertex")?;
        let triangles = faces_of(faces, positions.len())?;
        let normals: Vec<glam::Vec3> = match normals {
            None => Vec::new(),
            Some(n) => {
                let n = finite_f32_rows(n, "normals", "normal")?;
                if n.len() != positions.len() {
                    return Err(error(format!(
                        "normals must have one row per vertex: {} rows for {} vertices",
                        n.len(),
                        positions.len()
                    )));
                }
                n
            }
        };
        Ok(Mesh::new(isotrace_mesh::Mesh { positions, triangles, normals }))
    }

    /// Vertex positions, (V, 3) float32, read-only (the same array on every access, a view of
    /// the mesh's own memory: no copy; copy it to change it).
    #[getter]
    fn vertices<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let this = slf.get();
        let a = this.vertices.get_or_try_init(slf.py(), || borrowed_rows(slf.py(), &this.inner, |m| &m.positions))?;
        Ok(a.bind(slf.py()).clone())
    }

    /// Triangles as vertex indices, (F, 3) uint32, counter-clockwise seen from outside; read-only,
    /// a view of the mesh's memory.
    #[getter]
    fn faces<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<u32>>> {
        let this = slf.get();
        let a = this.faces.get_or_try_init(slf.py(), || borrowed_rows(slf.py(), &this.inner, |m| &m.triangles))?;
        Ok(a.bind(slf.py()).clone())
    }

    /// Unit vertex normals pointing outward, (V, 3) float32 (empty when not computed); read-only,
    /// a view of the mesh's memory.
    #[getter]
    fn normals<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let this = slf.get();
        let a = this.normals.get_or_try_init(slf.py(), || borrowed_rows(slf.py(), &this.inner, |m| &m.normals))?;
        Ok(a.bind(slf.py()).clone())
    }

    /// Reads a mesh file; the format follows the extension (.ply, .obj, .stl, .glb). STL gives one
    /// vertex per triangle corner. Raises `isotrace.MeshReadError` (a ValueError) naming the
    /// file when it cannot be read, has an unknown format, is malformed or is not a valid mesh.
    #[staticmethod]
    fn load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Self> {
        let loaded = py.detach(|| isotrace_mesh::Mesh::load(&path));
        loaded.map(Mesh::new).map_err(|e| mesh_read_error(e, &path))
    }

    /// Writes the mesh; the format follows the extension (.ply, .obj, .stl, .glb). Atomic.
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

    /// V − E + F (2 for a sphere, 0 for a torus).
    fn euler_characteristic(&self) -> i64 {
        self.inner.euler_characteristic()
    }

    /// The number of connected pieces (triangles sharing a vertex are connected).
    fn components(&self) -> usize {
        self.inner.connected_components()
    }

    /// The genus of the closed surface, summed over its pieces: (2 · components − χ) / 2 (0 for
    /// spheres, 1 for a torus). Raises ValueError for a mesh that is not watertight.
    fn genus(&self) -> PyResult<i64> {
        if !self.inner.is_watertight() {
            return Err(error(
                "genus is defined for a closed surface; this mesh is not watertight (see is_watertight())",
            ));
        }
        let twice = 2 * self.inner.connected_components() as i64 - self.inner.euler_characteristic();
        Ok(twice / 2)
    }

    /// This mesh as a `trimesh.Trimesh` (vertices, faces and vertex normals, `process=False` so
    /// nothing is merged or reordered). Raises ImportError when trimesh is not installed.
    fn to_trimesh<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let trimesh = py
            .import("trimesh")
            .map_err(|_| PyImportError::new_err("Mesh.to_trimesh() needs the trimesh package: pip install trimesh"))?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("vertices", Self::vertices(slf)?)?;
        kwargs.set_item("faces", Self::faces(slf)?)?;
        if !slf.get().inner.normals.is_empty() {
            kwargs.set_item("vertex_normals", Self::normals(slf)?)?;
        }
        kwargs.set_item("process", false)?;
        trimesh.getattr("Trimesh")?.call((), Some(&kwargs))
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
    let (lo, hi): (Bound<'_, PyAny>, Bound<'_, PyAny>) =
        obj.extract().map_err(|_| error("bounds must be a pair (lo, hi) of three numbers each"))?;
    let (lo, hi) = (crate::arrays::vec3(&lo, "bounds lo")?, crate::arrays::vec3(&hi, "bounds hi")?);
    if !(lo.is_finite() && hi.is_finite() && lo.cmplt(hi).all()) {
        return Err(error(format!("bounds must be finite with lo < hi on every axis, got lo = {lo}, hi = {hi}")));
    }
    Ok(Aabb::new(lo, hi))
}

/// An octree kept from one `polygonize(method="octree")` to the next on small grids, so that an
/// animation meshed frame by frame from Python reuses its buffers as the Rust API's callers do.
static OCTREE: Mutex<Option<Octree>> = Mutex::new(None);

/// Grids of at most this many cells a side mesh with the kept [`OCTREE`] (its tables then stay
/// small: under 1 MiB a thread); larger ones, whose meshing dwarfs setting up, with a fresh one.
const KEPT_OCTREE_MAX_CELLS: usize = 64;

/// The octree's mesh of `field` over `grid`: with the kept octree when the grid is small and no
/// other thread is using it, else with a fresh one. The mesh is the same either way.
fn octree_mesh(field: &Field, grid: &GridSpec, options: &MeshOptions) -> Result<isotrace_mesh::Mesh, PolygonizeError> {
    if grid.cells.iter().all(|&c| c <= KEPT_OCTREE_MAX_CELLS)
        && let Ok(mut kept) = OCTREE.try_lock()
    {
        let mut mesh = isotrace_mesh::Mesh::default();
        kept.get_or_insert_with(Octree::new).polygonize_into(field, grid, options, None, &mut mesh)?;
        return Ok(mesh);
    }
    isotrace_polygonize::octree(field, grid, options, None)
}

/// The method of a name, or a ValueError listing the names.
pub(crate) fn method_of(name: &str) -> PyResult<Method> {
    Method::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        error(format!("unknown method {name:?}; expected one of: {}", names.join(", ")))
    })
}

/// What the samples alone of a cubic lattice of `resolution` cells a side would take (float32
/// samples at its (resolution + 1)³ points: a lower bound of every dense method's memory), for the
/// message that refuses a resolution past [`isotrace_scene::MAX_RESOLUTION`].
fn lattice_estimate(resolution: u128) -> String {
    let points = (resolution + 1).saturating_pow(3);
    let bytes = u64::try_from(points.saturating_mul(4)).unwrap_or(u64::MAX);
    format!("a {resolution}³ lattice would need at least {} for its samples alone", human_bytes(bytes))
}

/// Polygonizes a field (a `Field`, `Blobby` or `Scene`) over `bounds` = (lo, hi) with `resolution`
/// cells along the longest axis, or `depth` D meaning resolution 2**D (give one of the two).
/// `bounds` defaults to the scene's, or a box around the surface; `resolution` to the scene's, or
/// 128. `method` is one of `METHODS` ("mc": marching cubes). Releases the GIL.
#[pyfunction]
#[pyo3(signature = (field, bounds = None, resolution = None, method = "mc", depth = None, normals = true))]
pub fn polygonize(
    py: Python<'_>,
    field: &Bound<'_, PyAny>,
    bounds: Option<&Bound<'_, PyAny>>,
    resolution: Option<Int>,
    method: &str,
    depth: Option<Int>,
    normals: bool,
) -> PyResult<Mesh> {
    let method = method_of(method)?;
    let max_resolution = u64::from(isotrace_scene::MAX_RESOLUTION);
    let max_depth = u64::from(isotrace_scene::MAX_RESOLUTION.ilog2());
    let resolution = match (resolution, depth) {
        (Some(_), Some(_)) => {
            return Err(error("give resolution or depth, not both (depth D means resolution 2**D)"));
        }
        (None, Some(d)) => {
            let d = d.within("depth", 0, max_depth, |d| match u32::try_from(d) {
                Ok(d) if d < 128 => format!(" (resolution 2**{d}: {})", lattice_estimate(1u128 << d)),
                _ => String::new(),
            })?;
            Some(1u32 << d)
        }
        (Some(r), None) => Some(r.within("resolution", 1, max_resolution, |r| match u128::try_from(r) {
            Ok(r) if r > 0 && r < i128::MAX as u128 => format!(" ({})", lattice_estimate(r)),
            _ => String::new(),
        })? as u32),
        (None, None) => None,
    };
    let scene = field.cast::<Scene>().ok().map(|s| s.get());
    let f = field_of(field)?;
    f.validate().map_err(error)?;
    let resolution = resolution.or(scene.map(|s| s.inner.mesh.resolution)).unwrap_or(128);
    let region = match (bounds, scene) {
        (Some(b), _) => parse_bounds(b)?,
        (None, Some(s)) => s.inner.bounds().map_err(crate::errors::scene_error)?,
        (None, None) => {
            let b = py.detach(|| {
                f.prepare();
                f.surface_bounds(6)
            });
            let b = b.ok_or_else(|| error("the field's solid is empty or unbounded; pass bounds=(lo, hi)"))?;
            // leave two cells of outside around the surface so the mesh closes
            b.expanded(2.0 * b.size().max_element() / resolution.max(1) as f64 + 1e-9)
        }
    };
    let grid = GridSpec::cubic(region, resolution as usize);
    let options = MeshOptions { normals, ..MeshOptions::default() };
    let mesh = py.detach(|| {
        f.prepare();
        match method {
            Method::Octree => octree_mesh(&f, &grid, &options),
            _ => isotrace_polygonize::polygonize(&f, &grid, method, &options, None),
        }
    });
    mesh.map(Mesh::new).map_err(polygonize_error)
}
