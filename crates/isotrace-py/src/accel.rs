//! `Accel`: queries against a triangle mesh from numpy arrays, on all cores without the GIL: closest
//! hits with barycentrics, occlusion, nearest surface points, broad-phase pairs (within the mesh or
//! with another), frustum culling (`Frustum`). The structure is chosen by name
//! (`isotrace_accel::StructureKind`); the mesh queries are `isotrace_accel::MeshAccel`'s.

use crate::arrays;
use crate::errors::error;
use crate::mesh::faces_of;
use glam::Vec3;
use isotrace_accel::bvh::Quality;
use isotrace_accel::{Accelerator, HitColumns, MeshAccel, MeshNearest, Ray, StructureKind};
use isotrace_geom::{Frustum as GeomFrustum, Plane, Point3};
use numpy::PyArray2;
use numpy::ndarray::Array1;
use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

/// The largest coordinate `Accel.nearest` takes: its square, 1e300, leaves room for the sum of
/// three squared differences to a float32 mesh.
const MAX_NEAREST_COORDINATE: f64 = 1e150;

/// A triangle mesh indexed for ray queries.
#[pyclass(frozen, module = "isotrace")]
pub struct Accel {
    inner: MeshAccel,
}

/// The results of `Accel.intersect`, one entry per ray.
#[pyclass(frozen, module = "isotrace")]
pub struct Hits {
    /// The ray parameter of the nearest hit (inf where nothing is hit).
    #[pyo3(get)]
    t: Py<PyArray1<f32>>,
    /// The index of the triangle hit (-1 where nothing is hit).
    #[pyo3(get)]
    prim: Py<PyArray1<i64>>,
    /// The barycentric coordinate of the hit point toward the triangle's second vertex (0 where missed).
    #[pyo3(get)]
    u: Py<PyArray1<f32>>,
    /// The barycentric coordinate toward the triangle's third vertex (0 where missed).
    #[pyo3(get)]
    v: Py<PyArray1<f32>>,
}

#[pymethods]
impl Hits {
    fn __len__(&self, py: Python<'_>) -> usize {
        self.t.bind(py).len()
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let prim = self.prim.bind(py).readonly();
        let hit = prim.as_slice().map(|p| p.iter().filter(|&&p| p >= 0).count()).unwrap_or(0);
        format!("Hits({} rays, {hit} hit)", prim.len())
    }
}

/// A per-ray number: one for every ray, or one each.
enum PerRay {
    All(f32),
    Each(Vec<f32>),
}

impl PerRay {
    #[inline]
    fn at(&self, i: usize) -> f32 {
        match self {
            PerRay::All(x) => *x,
            PerRay::Each(v) => v[i],
        }
    }
}

/// A per-ray number: a scalar for every ray, or an array of one per ray.
fn per_ray(obj: &Bound<'_, PyAny>, n: usize, name: &str) -> PyResult<PerRay> {
    if let Ok(x) = obj.extract::<f64>() {
        return Ok(PerRay::All(x as f32));
    }
    let wanted = || error(format!("{name} must be a number or a 1-D array of one per ray"));
    arrays::check_kind(obj, name, arrays::REAL_KINDS, "a number or a 1-D array of real numbers")?;
    // the length is checked before numpy converts: a broadcast array may be far longer than its memory
    if let Some((shape, _)) = arrays::array_shape(obj) {
        match shape[..] {
            [len] if len != n => return Err(error(format!("{name} has {len} entries for {n} rays"))),
            [_] => {}
            _ => return Err(wanted()),
        }
    }
    let np = obj.py().import("numpy")?;
    let a = np.call_method1("ascontiguousarray", (obj, "float32")).map_err(|_| wanted())?;
    let a: PyReadonlyArray1<'_, f32> = a.extract().map_err(|_| wanted())?;
    if a.len() != n {
        return Err(error(format!("{name} has {} entries for {n} rays", a.len())));
    }
    Ok(PerRay::Each(a.as_slice().map_err(|e| error(e.to_string()))?.to_vec()))
}

/// Rows of an (N, 3) array as f32 vectors: a C-contiguous float32 array (the rays' own precision)
/// is read in place, anything else converted once.
enum Rows<'py> {
    InPlace(PyReadonlyArray2<'py, f32>),
    Converted(Vec<Vec3>),
}

impl<'py> Rows<'py> {
    fn of(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Self> {
        if let Ok(a) = obj.extract::<PyReadonlyArray2<'py, f32>>()
            && a.shape()[1] == 3
            && a.is_c_contiguous()
            && a.as_slice().is_ok()
        {
            return Ok(Rows::InPlace(a));
        }
        Ok(Rows::Converted(arrays::points(obj, name)?.points.iter().map(|p| p.as_vec3()).collect()))
    }

    fn rows(&self) -> &[Vec3] {
        match self {
            // `of` checked that the slice exists
            Rows::InPlace(a) => a.as_slice().map(bytemuck::cast_slice).unwrap_or(&[]),
            Rows::Converted(v) => v,
        }
    }
}

/// The rays of (N, 3) origins and directions (either may be one (3,) row for all) over per-ray
/// ranges, made one at a time where they are traced (no array of rays in between).
pub(crate) struct RaySource<'a> {
    origins: &'a [Vec3],
    directions: &'a [Vec3],
    tmin: PerRay,
    tmax: PerRay,
    pub(crate) len: usize,
}

impl RaySource<'_> {
    /// `(tmin, tmax)` when every ray has its own origin and direction row and all share one range.
    fn uniform_range(&self) -> Option<(f32, f32)> {
        match (&self.tmin, &self.tmax) {
            (PerRay::All(lo), PerRay::All(hi))
                if self.origins.len() == self.len && self.directions.len() == self.len =>
            {
                Some((*lo, *hi))
            }
            _ => None,
        }
    }

    #[inline]
    pub(crate) fn at(&self, i: usize) -> Ray {
        let o = self.origins[if self.origins.len() == 1 { 0 } else { i }];
        let d = self.directions[if self.directions.len() == 1 { 0 } else { i }];
        Ray::with_range(o, d, self.tmin.at(i), self.tmax.at(i))
    }
}

/// Reads origins, directions and ranges, and calls `f` with the rays.
pub(crate) fn with_rays<R>(
    origins: &Bound<'_, PyAny>,
    directions: &Bound<'_, PyAny>,
    tmin: &Bound<'_, PyAny>,
    tmax: &Bound<'_, PyAny>,
    f: impl FnOnce(&RaySource<'_>) -> R,
) -> PyResult<R> {
    let (o, d) = (Rows::of(origins, "origins")?, Rows::of(directions, "directions")?);
    let (origins, directions) = (o.rows(), d.rows());
    let len = match (origins.len(), directions.len()) {
        (a, b) if a == b => a,
        (1, b) => b,
        (a, 1) => a,
        (a, b) => return Err(error(format!("{a} origins but {b} directions"))),
    };
    let (tmin, tmax) = (per_ray(tmin, len, "tmin")?, per_ray(tmax, len, "tmax")?);
    Ok(f(&RaySource { origins, directions, tmin, tmax, len }))
}

#[pymethods]
impl Accel {
    /// Indexes the triangles `faces` ((F, 3) integer indices) of `vertices` ((V, 3) float32 or
    /// float64) with `structure` (a name of `isotrace_accel::StructureKind::NAMES`; the BVH at
    /// `quality` "fast", "medium" or "high"; spatial splits at the last two).
    #[new]
    #[pyo3(signature = (vertices, faces, structure = "bvh", quality = "medium"))]
    fn new(
        py: Python<'_>,
        vertices: &Bound<'_, PyAny>,
        faces: &Bound<'_, PyAny>,
        structure: &str,
        quality: &str,
    ) -> PyResult<Self> {
        let quality = match quality {
            "fast" => Quality::Fast,
            "medium" => Quality::Medium,
            "high" => Quality::High,
            other => {
                return Err(error(format!("quality must be \"fast\", \"medium\" or \"high\", got {other:?}")));
            }
        };
        let kind = structure.parse::<StructureKind>().map_err(|e| error(e.to_string()))?.with_quality(quality);
        // float32 (V, 3) vertices and int32 / uint32 (F, 3) faces in C order are read in place;
        // anything else is converted once
        let f32_vertices =
            vertices.extract::<PyReadonlyArray2<'_, f32>>().ok().filter(|a| a.shape()[1] == 3 && a.is_c_contiguous());
        let converted: Vec<Vec3>;
        let positions: &[Vec3] = match &f32_vertices {
            Some(a) => bytemuck::cast_slice(a.as_slice().map_err(|e| error(e.to_string()))?),
            None => {
                converted = arrays::finite_f32_rows(vertices, "vertices", "vertex")?;
                &converted
            }
        };
        // (read in place, they are checked here, with the message of the converted ones)
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(error(format!("vertices: vertex {i} is not finite: {:?}", positions[i].as_dvec3().to_array())));
        }
        let u32_faces =
            faces.extract::<PyReadonlyArray2<'_, u32>>().ok().filter(|a| a.shape()[1] == 3 && a.is_c_contiguous());
        let i32_faces =
            faces.extract::<PyReadonlyArray2<'_, i32>>().ok().filter(|a| a.shape()[1] == 3 && a.is_c_contiguous());
        let converted_faces: Vec<[u32; 3]>;
        let triangles: &[[u32; 3]] = if let Some(a) = &u32_faces {
            bytemuck::cast_slice(a.as_slice().map_err(|e| error(e.to_string()))?)
        } else if let Some(a) = i32_faces.as_ref().filter(|a| a.as_slice().is_ok_and(|s| s.iter().all(|&i| i >= 0))) {
            // non-negative int32 has the bits of the same uint32
            bytemuck::cast_slice(a.as_slice().map_err(|e| error(e.to_string()))?)
        } else {
            converted_faces = faces_of(faces, positions.len())?;
            &converted_faces
        };
        let inner = py.detach(|| MeshAccel::new(positions, triangles, kind)).map_err(|e| error(e.to_string()))?;
        Ok(Self { inner })
    }

    /// The number of triangles.
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// The nearest hit of every ray `origins[i] + t · directions[i]`, t in [tmin, tmax] (numbers
    /// or one per ray): a `Hits` with arrays t (inf where missed), prim (-1 where missed), u, v.
    #[pyo3(signature = (origins, directions, tmin = None, tmax = None))]
    fn intersect(
        &self,
        py: Python<'_>,
        origins: &Bound<'_, PyAny>,
        directions: &Bound<'_, PyAny>,
        tmin: Option<&Bound<'_, PyAny>>,
        tmax: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Hits> {
        let zero = 0.0f64.into_pyobject(py)?.into_any();
        let inf = f64::INFINITY.into_pyobject(py)?.into_any();
        let inner = &self.inner;
        let (t, prim, u, v) = with_rays(origins, directions, tmin.unwrap_or(&zero), tmax.unwrap_or(&inf), |rays| {
            let n = rays.len;
            // zeroed by the OS as the parallel writers first touch their pages, not by one thread here
            let (mut t, mut prim, mut u, mut v) = (
                bytemuck::zeroed_vec::<f32>(n),
                bytemuck::zeroed_vec::<i64>(n),
                bytemuck::zeroed_vec::<f32>(n),
                bytemuck::zeroed_vec::<f32>(n),
            );
            let columns = HitColumns { t: &mut t, primitive: &mut prim, u: &mut u, v: &mut v };
            py.detach(|| match rays.uniform_range() {
                // the common case: a ray a row, one range for all (no per-ray choices)
                Some((lo, hi)) => {
                    inner.intersect_each(|i| Ray::with_range(rays.origins[i], rays.directions[i], lo, hi), columns)
                }
                None => inner.intersect_each(|i| rays.at(i), columns),
            })
            .map(|()| (t, prim, u, v))
            .map_err(|e| error(e.to_string()))
        })??;
        let arr = |x: Vec<f32>| PyArray1::from_owned_array(py, Array1::from_vec(x)).unbind();
        Ok(Hits {
            t: arr(t),
            prim: PyArray1::from_owned_array(py, Array1::from_vec(prim)).unbind(),
            u: arr(u),
            v: arr(v),
        })
    }

    /// Whether each ray hits anything with t in [tmin, tmax] (shadow rays): a bool array. The range
    /// is given as for `intersect`: tmin, then tmax (defaults 0 and inf; numbers or one per ray).
    #[pyo3(signature = (origins, directions, tmin = None, tmax = None))]
    fn occluded<'py>(
        &self,
        py: Python<'py>,
        origins: &Bound<'py, PyAny>,
        directions: &Bound<'py, PyAny>,
        tmin: Option<&Bound<'py, PyAny>>,
        tmax: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let zero = 0.0f64.into_pyobject(py)?.into_any();
        let inf = f64::INFINITY.into_pyobject(py)?.into_any();
        let inner = &self.inner;
        let out = with_rays(origins, directions, tmin.unwrap_or(&zero), tmax.unwrap_or(&inf), |rays| {
            let mut out = vec![false; rays.len];
            py.detach(|| match rays.uniform_range() {
                Some((lo, hi)) => {
                    inner.occluded_each(|i| Ray::with_range(rays.origins[i], rays.directions[i], lo, hi), &mut out)
                }
                None => inner.occluded_each(|i| rays.at(i), &mut out),
            });
            out
        })?;
        Ok(PyArray1::from_owned_array(py, Array1::from_vec(out)))
    }

    /// The structure's name.
    #[getter]
    fn structure(&self) -> &'static str {
        self.inner.structure().name()
    }

    /// Heap bytes held: the structure and the triangles (and their boxes once a box query has made them).
    #[getter]
    fn nbytes(&self) -> usize {
        self.inner.bytes()
    }

    /// The nearest surface point to each of `points` ((N, 3)): a `Nearest` with distance, prim,
    /// point, u, v.
    fn nearest(&self, py: Python<'_>, points: &Bound<'_, PyAny>) -> PyResult<Nearest> {
        let points: Vec<Point3> = arrays::points(points, "points")?.points;
        if let Some(i) = points.iter().position(|p| !p.is_finite()) {
            return Err(error(format!("points[{i}] is not finite: {:?}", points[i].to_array())));
        }
        // the structures' squared distances overflow past about 1.3e154 (their branch and bound then
        // pruned everything and found no triangle); the mesh's float32 coordinates are below 3.4e38
        if let Some(i) = points.iter().position(|p| p.abs().max_element() > MAX_NEAREST_COORDINATE) {
            return Err(error(format!(
                "points[{i}] = {:?} is too far out: nearest needs coordinates within ±{MAX_NEAREST_COORDINATE:e} \
                 (squared distances overflow beyond)",
                points[i].to_array()
            )));
        }
        let mut out: Vec<Option<MeshNearest>> = vec![None; points.len()];
        py.detach(|| self.inner.nearest_many(&points, &mut out));
        let n = out.len();
        let distance: Vec<f64> = out.iter().map(|h| h.map_or(f64::INFINITY, |h| h.distance)).collect();
        let prim: Vec<i64> = out.iter().map(|h| h.map_or(-1, |h| h.primitive as i64)).collect();
        let point: Vec<f64> = out.iter().flat_map(|h| h.map_or([f64::NAN; 3], |h| h.point.to_array())).collect();
        let u: Vec<f64> = out.iter().map(|h| h.map_or(0.0, |h| h.u)).collect();
        let v: Vec<f64> = out.iter().map(|h| h.map_or(0.0, |h| h.v)).collect();
        let arr = |x: Vec<f64>| PyArray1::from_owned_array(py, Array1::from_vec(x)).unbind();
        let point = Array2::from_shape_vec((n, 3), point).map_err(|e| error(e.to_string()))?;
        Ok(Nearest {
            distance: arr(distance),
            prim: PyArray1::from_owned_array(py, Array1::from_vec(prim)).unbind(),
            point: PyArray2::from_owned_array(py, point).unbind(),
            u: arr(u),
            v: arr(v),
        })
    }

    /// Broad phase of collision: (K, 2) int64 pairs of triangles whose boxes overlap, within this
    /// mesh (`a < b`) or, with `other`, between this mesh's triangle `a` and `other`'s `b`; sorted.
    #[pyo3(signature = (other = None))]
    fn overlapping_pairs<'py>(
        &self,
        py: Python<'py>,
        other: Option<PyRef<'py, Accel>>,
    ) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let pairs = match other {
            None => py.detach(|| self.inner.overlapping_pairs()),
            Some(other) => {
                let other = &other.inner;
                py.detach(|| self.inner.overlapping_pairs_with(other))
            }
        };
        let flat: Vec<i64> = pairs.iter().flat_map(|&(a, b)| [a as i64, b as i64]).collect();
        let pairs = Array2::from_shape_vec((pairs.len(), 2), flat).map_err(|e| error(e.to_string()))?;
        Ok(PyArray2::from_owned_array(py, pairs))
    }

    /// The triangles at least partly inside `frustum` (conservatively, by their boxes): a sorted
    /// (K,) int64 array of indices.
    fn cull<'py>(&self, py: Python<'py>, frustum: PyRef<'py, Frustum>) -> Bound<'py, PyArray1<i64>> {
        let f = frustum.inner;
        let visible = py.detach(|| self.inner.cull(&f));
        PyArray1::from_owned_array(py, Array1::from_vec(visible.into_iter().map(i64::from).collect()))
    }

    fn __repr__(&self) -> String {
        format!(
            "Accel({} triangles, {}: {} nodes)",
            self.inner.len(),
            self.inner.structure().name(),
            self.inner.stats().nodes
        )
    }
}

/// The results of `Accel.nearest`, one entry per query point.
#[pyclass(frozen, module = "isotrace")]
pub struct Nearest {
    /// The distance to the nearest surface point (inf for an empty mesh).
    #[pyo3(get)]
    distance: Py<PyArray1<f64>>,
    /// The triangle it lies on (-1 for an empty mesh).
    #[pyo3(get)]
    prim: Py<PyArray1<i64>>,
    /// (N, 3) the nearest points (NaN for an empty mesh).
    #[pyo3(get)]
    point: Py<PyArray2<f64>>,
    /// Barycentric weight of the triangle's second vertex.
    #[pyo3(get)]
    u: Py<PyArray1<f64>>,
    /// Barycentric weight of the triangle's third vertex.
    #[pyo3(get)]
    v: Py<PyArray1<f64>>,
}

#[pymethods]
impl Nearest {
    fn __len__(&self, py: Python<'_>) -> usize {
        self.distance.bind(py).len()
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!("Nearest({} points)", self.distance.bind(py).len())
    }
}

/// A view frustum: six planes, inside where `normal · p + offset >= 0` for all.
#[pyclass(frozen, module = "isotrace")]
pub struct Frustum {
    inner: GeomFrustum,
}

#[pymethods]
impl Frustum {
    /// The frustum of six planes: a (6, 4) array of rows (nx, ny, nz, offset), normals pointing
    /// inward (normalized here).
    #[new]
    fn new(planes: &Bound<'_, PyAny>) -> PyResult<Self> {
        let wrong_shape = |shape: &[usize]| error(format!("planes must have shape (6, 4), got {shape:?}"));
        arrays::check_kind(planes, "planes", arrays::REAL_KINDS, "a (6, 4) array of real numbers")?;
        if let Some((shape, _)) = arrays::array_shape(planes)
            && shape != [6, 4]
        {
            return Err(wrong_shape(&shape));
        }
        let np = planes.py().import("numpy")?;
        let planes = np
            .call_method1("asarray", (planes, "float64"))
            .map_err(|_| PyTypeError::new_err("planes must be a (6, 4) array of numbers"))?;
        let shape = arrays::array_shape(&planes).map(|(shape, _)| shape).unwrap_or_default();
        let planes: PyReadonlyArray2<'_, f64> = planes.extract().map_err(|_| wrong_shape(&shape))?;
        let a = planes.as_array();
        if a.shape() != [6, 4] {
            return Err(wrong_shape(a.shape()));
        }
        let mut out = Vec::with_capacity(6);
        for (i, row) in a.rows().into_iter().enumerate() {
            let plane = Plane::new(glam::DVec3::new(row[0], row[1], row[2]), row[3])
                .ok_or_else(|| error(format!("plane {i} has a zero or non-finite normal or a NaN offset")))?;
            out.push(plane);
        }
        let planes: [Plane; 6] = out.try_into().map_err(|_| error("six planes expected"))?;
        Ok(Self { inner: GeomFrustum::from_planes(planes) })
    }

    /// The frustum of a perspective camera at `eye` looking along `forward`, `up` roughly up,
    /// `fov` degrees between the bottom and top planes, `aspect` = width / height, clip distances
    /// `near` < `far` (far may be inf).
    #[staticmethod]
    #[pyo3(signature = (eye, forward, up = (0.0, 1.0, 0.0), fov = 60.0, aspect = 1.0, near = 0.0, far = f64::INFINITY),
           text_signature = "(eye, forward, up=(0.0, 1.0, 0.0), fov=60.0, aspect=1.0, near=0.0, far=float('inf'))")]
    fn perspective(
        eye: [f64; 3],
        forward: [f64; 3],
        up: (f64, f64, f64),
        fov: f64,
        aspect: f64,
        near: f64,
        far: f64,
    ) -> PyResult<Self> {
        let v = |a: [f64; 3]| glam::DVec3::from_array(a);
        GeomFrustum::perspective(v(eye), v(forward), v([up.0, up.1, up.2]), fov.to_radians(), aspect, near, far)
            .map(|inner| Self { inner })
            .ok_or_else(|| {
                error(
                    "degenerate frustum: forward and up must be non-zero and not parallel, 0 < fov < 180, aspect > 0, 0 <= near < far",
                )
            })
    }

    /// (6, 4) the planes as rows (nx, ny, nz, offset).
    #[getter]
    fn planes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let flat: Vec<f64> =
            self.inner.planes.iter().flat_map(|p| [p.normal.x, p.normal.y, p.normal.z, p.offset]).collect();
        PyArray2::from_owned_array(py, Array2::from_shape_vec((6, 4), flat).expect("6 x 4"))
    }

    /// (N,) bool: whether each of `points` ((N, 3)) is inside.
    fn contains<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let points = arrays::points(points, "points")?.points;
        Ok(PyArray1::from_owned_array(py, Array1::from_vec(points.iter().map(|&p| self.inner.contains(p)).collect())))
    }

    fn __repr__(&self) -> String {
        "Frustum(6 planes)".to_owned()
    }
}
