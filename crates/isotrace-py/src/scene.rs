//! Python access to scene files and the built-in scenes.

use crate::errors::scene_error;
use crate::fields::Field;
use pyo3::prelude::*;

/// A loaded scene: its field and its meshing defaults.
#[pyclass(module = "isotrace._isotrace", frozen)]
pub struct Scene {
    pub(crate) inner: isotrace_scene::Scene,
}

#[pymethods]
impl Scene {
    /// The scene's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// The scene's one-line description.
    #[getter]
    fn description(&self) -> String {
        self.inner.description.clone()
    }

    /// The scene's surface as a field node.
    #[getter]
    fn field(&self) -> Field {
        Field::new(self.inner.field.clone())
    }

    /// The default meshing resolution (cells along the longest axis).
    #[getter]
    fn resolution(&self) -> u32 {
        self.inner.mesh.resolution
    }

    /// The box to mesh: the scene's own, or a tight box around the surface.
    fn bounds(&self) -> PyResult<crate::arrays::BoundsTuple> {
        let b = self.inner.bounds().map_err(crate::errors::scene_error)?;
        Ok((b.min.into(), b.max.into()))
    }

    fn __repr__(&self) -> String {
        format!("Scene(name={:?})", self.inner.name)
    }
}

/// Loads and validates a TOML scene file; errors raise `isotrace.SceneError` (a ValueError) with
/// `file`, `line` and `column`, its message `file:line:column: message`.
#[pyfunction]
pub fn load_scene(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Scene> {
    let loaded = py.detach(|| isotrace_scene::load(&path));
    loaded.map(|inner| Scene { inner }).map_err(scene_error)
}

/// Parses a scene from TOML text; `file` names it in error messages (`isotrace.SceneError`).
#[pyfunction]
#[pyo3(signature = (source, file = "<string>"))]
pub fn parse_scene(source: &str, file: &str) -> PyResult<Scene> {
    isotrace_scene::parse(source, file).map(|inner| Scene { inner }).map_err(scene_error)
}

/// A built-in scene by name (see `builtin_scenes()`).
#[pyfunction]
pub fn builtin_scene(name: &str) -> PyResult<Scene> {
    isotrace_scene::builtin_scene(name).map(|inner| Scene { inner }).map_err(scene_error)
}

/// The built-in scenes as (name, description) pairs.
#[pyfunction]
pub fn builtin_scenes() -> Vec<(&'static str, &'static str)> {
    isotrace_scene::builtins_of(isotrace_scene::BuiltinKind::Field).map(|b| (b.name, b.description)).collect()
}
