//! Python classes for fields: `Blobby` (a mutable sum of skeletal primitives) and `Field` (an
//! immutable node of the constructive-geometry tree: shapes, Booleans, smooth blends, transforms).

use crate::arrays;
use crate::errors::error;
use glam::{DQuat, DVec3, EulerRot};
use isotrace_field::{Blobby as RustBlobby, Field as RustField, Kernel, Primitive, Shape};
use isotrace_geom::Aabb;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

fn kernel_from(name: &str, blobbiness: f64) -> PyResult<Kernel> {
    match Kernel::from_name(name) {
        Some(Kernel::Blinn { .. }) => Ok(Kernel::Blinn { blobbiness }),
        Some(k) => Ok(k),
        None => Err(error(format!("unknown kernel {name:?}; expected one of: {}", Kernel::NAMES.join(", ")))),
    }
}

// Blobby's text signature (what Python's inspect and the stubs see) spells the default out.
const _: () = assert!(isotrace_field::kernel::DEFAULT_BLOBBINESS == 8.0, "update Blobby's text_signature");

fn bounds_tuple(b: Aabb) -> arrays::BoundsTuple {
    (b.min.into(), b.max.into())
}

/// A blobby field: the sum F of skeletal primitives' force fields; the solid is F ≥ threshold.
#[pyclass(module = "isotrace._isotrace")]
#[derive(Clone)]
pub struct Blobby {
    pub(crate) inner: RustBlobby,
    kernel: Kernel,
}

#[pymethods]
impl Blobby {
    #[new]
    #[pyo3(signature = (kernel = "soft", threshold = 0.5, blobbiness = isotrace_field::kernel::DEFAULT_BLOBBINESS),
           text_signature = "(kernel='soft', threshold=0.5, blobbiness=8.0)")]
    fn new(kernel: &str, threshold: f64, blobbiness: f64) -> PyResult<Self> {
        let kernel = kernel_from(kernel, blobbiness)?;
        let inner = RustBlobby::new(threshold);
        if let Err(e) = inner.validate() {
            return Err(error(e));
        }
        if let Kernel::Blinn { blobbiness } = kernel
            && !(blobbiness.is_finite() && blobbiness > 0.0)
        {
            return Err(error(format!("blobbiness must be a positive finite number, got {blobbiness}")));
        }
        Ok(Self { inner, kernel })
    }

    /// Adds a ball (a point primitive) and returns its index.
    #[pyo3(signature = (center, radius = 1.0, strength = 1.0, kernel = None))]
    fn add_ball(
        &mut self,
        center: &Bound<'_, PyAny>,
        radius: f64,
        strength: f64,
        kernel: Option<&str>,
    ) -> PyResult<usize> {
        let kernel = self.kernel_or_default(kernel)?;
        let p = Primitive::ball(arrays::vec3(center, "center")?, radius, strength, kernel);
        self.push(p)
    }

    /// Adds a line segment (a skeletal capsule) and returns its index.
    #[pyo3(signature = (start, end, radius = 1.0, strength = 1.0, kernel = None))]
    fn add_segment(
        &mut self,
        start: &Bound<'_, PyAny>,
        end: &Bound<'_, PyAny>,
        radius: f64,
        strength: f64,
        kernel: Option<&str>,
    ) -> PyResult<usize> {
        let kernel = self.kernel_or_default(kernel)?;
        let p = Primitive::segment(arrays::vec3(start, "start")?, arrays::vec3(end, "end")?, radius, strength, kernel);
        self.push(p)
    }

    /// The sum F at each of the (N, 3) points: an (N,) array, float32 for float32 points.
    fn values<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let pts = arrays::points(points, "points")?;
        let mut out = vec![0.0; pts.points.len()];
        py.detach(|| self.inner.sums(&pts.points, &mut out));
        Ok(arrays::scalars(py, out, pts.single_precision))
    }

    /// The gradient ∇F at each of the (N, 3) points: an (N, 3) array.
    fn gradients<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let pts = arrays::points(points, "points")?;
        let mut out = vec![DVec3::ZERO; pts.points.len()];
        py.detach(|| self.inner.gradients(&pts.points, &mut out));
        arrays::vectors(py, out, pts.single_precision)
    }

    /// The threshold τ: the surface is F = τ.
    #[getter]
    fn threshold(&self) -> f64 {
        self.inner.threshold()
    }

    /// The default kernel of primitives added without one.
    #[getter]
    fn kernel(&self) -> &'static str {
        self.kernel.name()
    }

    /// The box outside which F = 0, as ((x0, y0, z0), (x1, y1, z1)), or None with no primitive.
    fn bounds(&self) -> Option<arrays::BoundsTuple> {
        let b = self.inner.support_bounds();
        (!b.is_empty()).then(|| bounds_tuple(b))
    }

    /// This field as a constructive-geometry node (φ = threshold − F).
    fn to_field(&self) -> Field {
        Field::leaf(RustField::Blobby(self.inner.clone()))
    }

    fn __len__(&self) -> usize {
        self.inner.primitives().len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Blobby(kernel={:?}, threshold={}, primitives={})",
            self.kernel.name(),
            self.inner.threshold(),
            self.inner.primitives().len()
        )
    }
}

impl Blobby {
    fn kernel_or_default(&self, kernel: Option<&str>) -> PyResult<Kernel> {
        match kernel {
            None => Ok(self.kernel),
            Some(name) => {
                let blobbiness = match self.kernel {
                    Kernel::Blinn { blobbiness } => blobbiness,
                    _ => isotrace_field::kernel::DEFAULT_BLOBBINESS,
                };
                kernel_from(name, blobbiness)
            }
        }
    }

    fn push(&mut self, p: Primitive) -> PyResult<usize> {
        p.validate().map_err(error)?;
        self.inner.push(p);
        Ok(self.inner.primitives().len() - 1)
    }
}

/// A node of the constructive-geometry tree; φ < 0 inside, gradients point outward.
#[pyclass(module = "isotrace._isotrace", frozen)]
#[derive(Clone)]
pub struct Field {
    pub(crate) inner: RustField,
    /// The field's depth and node count (each use counted), kept as it is built so that every
    /// operation checks the limits in constant time.
    depth: usize,
    nodes: u64,
}

impl Field {
    /// A field of any origin (its size measured once).
    pub(crate) fn new(inner: RustField) -> Self {
        let size = inner.size();
        Self { inner, depth: size.depth, nodes: size.nodes }
    }

    /// A leaf.
    fn leaf(inner: RustField) -> Self {
        Self { inner, depth: 1, nodes: 1 }
    }

    /// A Boolean of `self` and `other`, refused past the depth and node limits.
    fn csg(&self, other: &Bound<'_, PyAny>, build: impl FnOnce(RustField, RustField) -> RustField) -> PyResult<Self> {
        let other = sized_field_of(other)?;
        let (depth, nodes) =
            (self.depth.max(other.depth) + 1, self.nodes.saturating_add(other.nodes).saturating_add(1));
        isotrace_field::check_limits(depth, nodes).map_err(error)?;
        Ok(Self { inner: build(self.inner.clone(), other.inner.clone()), depth, nodes })
    }

    /// `self` placed by a transform (merged into a transform at the top: no new level).
    fn placed(&self, place: impl FnOnce(RustField) -> RustField) -> PyResult<Self> {
        let added = usize::from(!matches!(self.inner, RustField::Transformed { .. }));
        let (depth, nodes) = (self.depth + added, self.nodes.saturating_add(added as u64));
        isotrace_field::check_limits(depth, nodes).map_err(error)?;
        Ok(Self { inner: place(self.inner.clone()), depth, nodes })
    }
}

/// Anything that is a field: a `Field`, a `Blobby` or a loaded `Scene`.
pub(crate) fn field_of(obj: &Bound<'_, PyAny>) -> PyResult<RustField> {
    sized_field_of(obj).map(|f| f.inner)
}

/// [`field_of`] with its size.
fn sized_field_of(obj: &Bound<'_, PyAny>) -> PyResult<Field> {
    if let Ok(f) = obj.cast::<Field>() {
        return Ok(f.get().clone());
    }
    if let Ok(b) = obj.cast::<Blobby>() {
        return Ok(Field::leaf(RustField::Blobby(b.borrow().inner.clone())));
    }
    if let Ok(s) = obj.cast::<crate::scene::Scene>() {
        return Ok(Field::new(s.get().inner.field.clone()));
    }
    Err(PyTypeError::new_err(format!("expected an isotrace Field, Blobby or Scene, got {}", obj.get_type().name()?)))
}

fn shape(s: Shape) -> PyResult<Field> {
    s.validate().map_err(error)?;
    Ok(Field::leaf(RustField::Shape(s)))
}

fn smooth(k: f64) -> PyResult<f64> {
    if k.is_finite() && k >= 0.0 { Ok(k) } else { Err(error(format!("smooth must be a finite number ≥ 0, got {k}"))) }
}

#[pymethods]
impl Field {
    /// The ball of this radius around the origin.
    #[staticmethod]
    fn sphere(radius: f64) -> PyResult<Self> {
        shape(Shape::Sphere { radius })
    }

    /// The box of these edge lengths centered at the origin.
    #[staticmethod]
    #[pyo3(name = "box")]
    fn box_(size: &Bound<'_, PyAny>) -> PyResult<Self> {
        shape(Shape::Box { half_extents: arrays::vec3(size, "size")? * 0.5 })
    }

    /// The box of these edge lengths with edges rounded by `rounding`.
    #[staticmethod]
    fn round_box(size: &Bound<'_, PyAny>, rounding: f64) -> PyResult<Self> {
        shape(Shape::RoundBox { half_extents: arrays::vec3(size, "size")? * 0.5, rounding })
    }

    /// The torus around the y axis.
    #[staticmethod]
    fn torus(major_radius: f64, minor_radius: f64) -> PyResult<Self> {
        shape(Shape::Torus { major: major_radius, minor: minor_radius })
    }

    /// The capped cylinder along the y axis, centered at the origin.
    #[staticmethod]
    fn cylinder(radius: f64, height: f64) -> PyResult<Self> {
        shape(Shape::Cylinder { radius, half_height: 0.5 * height })
    }

    /// The points within `radius` of the segment from `start` to `end`.
    #[staticmethod]
    fn capsule(start: &Bound<'_, PyAny>, end: &Bound<'_, PyAny>, radius: f64) -> PyResult<Self> {
        shape(Shape::Capsule { start: arrays::vec3(start, "start")?, end: arrays::vec3(end, "end")?, radius })
    }

    /// The half-space normal · p ≤ offset.
    #[staticmethod]
    #[pyo3(signature = (normal, offset = 0.0))]
    fn plane(normal: &Bound<'_, PyAny>, offset: f64) -> PyResult<Self> {
        let n = arrays::vec3(normal, "normal")?;
        if !(n.is_finite() && n.length() > 0.0) {
            return Err(error("normal must be a nonzero finite vector"));
        }
        shape(Shape::Plane { normal: n.normalize(), offset })
    }

    /// A blobby field as a node (the same as `blobby.to_field()`).
    #[staticmethod]
    fn blobby(blobby: &Blobby) -> Self {
        blobby.to_field()
    }

    /// self ∪ other, blended over `smooth`.
    #[pyo3(signature = (other, smooth = 0.0))]
    fn union(&self, other: &Bound<'_, PyAny>, smooth: f64) -> PyResult<Self> {
        let k = self::smooth(smooth)?;
        self.csg(other, |a, b| a.union(b, k))
    }

    /// self ∩ other, blended over `smooth`.
    #[pyo3(signature = (other, smooth = 0.0))]
    fn intersection(&self, other: &Bound<'_, PyAny>, smooth: f64) -> PyResult<Self> {
        let k = self::smooth(smooth)?;
        self.csg(other, |a, b| a.intersection(b, k))
    }

    /// self − other, blended over `smooth`.
    #[pyo3(signature = (other, smooth = 0.0))]
    fn difference(&self, other: &Bound<'_, PyAny>, smooth: f64) -> PyResult<Self> {
        let k = self::smooth(smooth)?;
        self.csg(other, |a, b| a.difference(b, k))
    }

    fn __or__(&self, other: &Bound<'_, PyAny>) -> PyResult<Self> {
        self.union(other, 0.0)
    }

    fn __and__(&self, other: &Bound<'_, PyAny>) -> PyResult<Self> {
        self.intersection(other, 0.0)
    }

    fn __sub__(&self, other: &Bound<'_, PyAny>) -> PyResult<Self> {
        self.difference(other, 0.0)
    }

    /// This node moved by `offset`.
    fn translate(&self, offset: &Bound<'_, PyAny>) -> PyResult<Self> {
        let t = arrays::vec3(offset, "offset")?;
        if !t.is_finite() {
            return Err(error("offset must be finite"));
        }
        self.placed(|f| f.translated(t))
    }

    /// This node rotated about the origin by these angles in degrees, about x, then y, then z.
    fn rotate(&self, degrees: &Bound<'_, PyAny>) -> PyResult<Self> {
        let d = arrays::vec3(degrees, "degrees")?;
        if !d.is_finite() {
            return Err(error("degrees must be finite"));
        }
        let q = DQuat::from_euler(EulerRot::ZYX, d.z.to_radians(), d.y.to_radians(), d.x.to_radians());
        self.placed(|f| f.rotated(q))
    }

    /// This node scaled about the origin by `factor` > 0 (uniform: distances stay distances).
    fn scale(&self, factor: f64) -> PyResult<Self> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(error(format!("scale must be a positive finite number, got {factor}")));
        }
        self.placed(|f| f.scaled(factor))
    }

    /// φ at each of the (N, 3) points (negative inside).
    fn values<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let pts = arrays::points(points, "points")?;
        let mut out = vec![0.0; pts.points.len()];
        py.detach(|| {
            self.inner.prepare();
            self.inner.values(&pts.points, &mut out)
        });
        Ok(arrays::scalars(py, out, pts.single_precision))
    }

    /// ∇φ at each of the (N, 3) points (pointing outward).
    fn gradients<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let pts = arrays::points(points, "points")?;
        let mut out = vec![DVec3::ZERO; pts.points.len()];
        py.detach(|| {
            self.inner.prepare();
            self.inner.gradients(&pts.points, &mut out)
        });
        arrays::vectors(py, out, pts.single_precision)
    }

    /// A sound interval (lo, hi) of φ over the box [lo, hi].
    fn value_bounds(&self, lo: &Bound<'_, PyAny>, hi: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let b = Aabb::new(arrays::vec3(lo, "lo")?, arrays::vec3(hi, "hi")?);
        let i = self.inner.value_bounds(&b);
        Ok((i.lo, i.hi))
    }

    /// A tight box around the solid, or None when it is unbounded or empty.
    fn bounds(&self) -> Option<arrays::BoundsTuple> {
        self.inner.surface_bounds(6).map(bounds_tuple)
    }

    fn __repr__(&self) -> String {
        let kind = match &self.inner {
            RustField::Shape(s) => format!("{s:?}"),
            RustField::Blobby(b) => format!("Blobby({} primitives)", b.primitives().len()),
            RustField::Csg { op, smoothness, .. } => format!("{op:?}(smooth={smoothness})"),
            RustField::Transformed { .. } => "Transformed".to_string(),
        };
        format!("Field({kind})")
    }
}
