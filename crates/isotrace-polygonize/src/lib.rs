//! Polygonization of implicit fields and sampled volumes into indexed triangle meshes.
//!
//! Today: [marching cubes](marching_cubes()) (Lorensen and Cline 1987) with a case table generated
//! in code and a Flying Edges style parallel driver (Schroeder, Maynard and Geveci
//! 2015): one vertex per crossed lattice edge, no hash map, no merging pass; the adaptive
//! [octree](octree()) that skips space by the field's bounds and meshes at one level; and
//! [continuation](continuation()) from the primitives (Bloomenthal 1988). The last two mesh a
//! sparse set of lattice cells with the dense driver's case table and interpolation, so all three
//! give the same mesh where they mesh the same cells. Meshes are watertight
//! and consistently oriented (triangles and normals face φ > 0, outward) wherever the surface stays
//! strictly inside the grid. Also [marching tetrahedra](marching_tetrahedra()) with six or five
//! (alternating) tetrahedra a cube, on the same driver.
//!
//! Ambiguities are resolved by one rule, the topology of the trilinear interpolant of each cell
//! ([`cell_triangles`]): faces by the asymptotic decider (Nielson and Hamann 1991), interiors by MC33's
//! tunnels (Chernyaev 1995) under a plane-sweep interior test. [`cell_triangles`] gives any
//! polygonizer exactly the triangles the dense driver makes for a cell. Edge vertices can be
//! refined onto the true field ([`Refinement`], [`MeshOptions::with_refinement`]).
//!
//! # Two marching cubes engines
//!
//! The crate meshes two kinds of input, and has an engine for each. A [`Field`] can be asked for
//! its value anywhere, so the *field engine* ([`marching_cubes()`], and the octree, continuation
//! and tetrahedra that share its lattice and cell rules) samples it only where it must: it skips
//! tiles (the octree, whole octants) that the field's interval bounds prove all inside or all
//! outside, continuation samples only along the surface, normals come from the field's analytic
//! gradient, and vertices can be refined on the field. A sampled volume is nothing but its samples:
//! the *volume engine* ([`marching_cubes_volume`]) reads a dense array (a numpy array from Python,
//! a scan, a simulation's output) once, as bit masks of its inside samples, and with
//! [`VolumeOptions`] follows scikit-image's conventions (vertices in index order times the
//! spacing, the level, step, mask, gradient direction, its normals and per-vertex values); it is
//! what the Python `isotrace.marching_cubes` drop-in calls. Mesh a field (primitives, shapes, a
//! scene) with the field engine, and data that comes as samples with the volume engine; both
//! triangulate each cell by the same rule ([`cell_triangles`]).
//!
//! ```
//! use isotrace_field::{Blobby, Field, Kernel};
//! use isotrace_geom::Point3;
//! use isotrace_polygonize::{marching_cubes, GridSpec, MeshOptions};
//! let mut blobs = Blobby::new(0.5);
//! blobs.add_ball(Point3::new(-0.3, 0.0, 0.0), 1.0, 1.0, Kernel::SoftObject);
//! blobs.add_ball(Point3::new(0.3, 0.0, 0.0), 1.0, 1.0, Kernel::SoftObject);
//! let grid = GridSpec::cubic(blobs.support_bounds().expanded(0.1), 32);
//! let mesh = marching_cubes(&Field::from(blobs), &grid, &MeshOptions::default(), None)?;
//! assert!(mesh.is_watertight() && mesh.volume() > 0.0);
//! # Ok::<(), isotrace_polygonize::PolygonizeError>(())
//! ```

mod buffers;
mod cell;
mod continuation;
mod decider;
mod driver;
mod edge_ids;
mod error;
mod field_vertex;
mod grid;
mod lattice_map;
mod marching_cubes;
mod normals;
mod octree;
mod progress;
mod refine;
mod sparse;
mod table;
mod tetrahedra;
mod triangulate;
mod volume;

#[doc(inline)]
pub use continuation::{Continuation, ContinuationStats, continuation, seed_points};
#[doc(inline)]
pub use decider::{CellTriangulation, cell_triangles};
pub use driver::Polygonizer;
pub use error::{PolygonizeError, human_bytes};
pub use grid::{GridSpec, estimate_memory};
pub use marching_cubes::marching_cubes;
#[doc(inline)]
pub use octree::{DEFAULT_BRICK_SIZE, DEFAULT_LEAF_SIZE, Octree, OctreeStats, octree};
pub use progress::Progress;
#[doc(inline)]
pub use table::{CORNERS, EDGES, InteriorVertex};
pub use tetrahedra::{Decomposition, estimate_tetrahedra_memory, marching_tetrahedra};
pub use volume::{Facing, VolumeMesh, VolumeNormals, VolumeOptions, marching_cubes_volume};

use isotrace_field::Field;
use isotrace_mesh::Mesh;

/// The default memory limit of [`MeshOptions::max_bytes`]: 16 GiB.
pub const DEFAULT_MAX_BYTES: u64 = 16 << 30;

/// How to mesh. Build it with `MeshOptions { normals: false, ..MeshOptions::default() }` or the
/// `with_` methods; new fields will come with defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshOptions {
    /// Compute per-vertex unit normals (default true).
    pub normals: bool,
    /// Refuse grids that would need more memory than this, in bytes (default [`DEFAULT_MAX_BYTES`]).
    pub max_bytes: u64,
    /// Skip sampling tiles of the grid whose field bounds ([`Field::value_bounds`]) prove them
    /// inside or outside (default true). The mesh is the same either way when the bounds are
    /// sound; turning this off is for checking that they are.
    pub skip_by_bounds: bool,
    /// Refine every edge vertex on the true field, from the linear interpolation toward the
    /// root of φ along its edge (default `None`: linear interpolation only). Field-based meshing
    /// only: a sampled volume has no field between its samples, and the volume functions ignore
    /// this.
    pub refine: Option<Refinement>,
}

impl Default for MeshOptions {
    fn default() -> Self {
        Self { normals: true, max_bytes: DEFAULT_MAX_BYTES, skip_by_bounds: true, refine: None }
    }
}

/// How edge vertices are refined on the true field ([`MeshOptions::refine`]): from the linear
/// interpolation t = φ₀ / (φ₀ − φ₁), Newton steps on φ along the edge, kept inside the bracket of
/// the sign change (a step that would leave it bisects it instead), until the root is known to
/// within `tolerance`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refinement {
    /// A distance along the edge, in world units: stop when the bracket is shorter, or when a
    /// Newton step moves the vertex by less (Newton's error is then far smaller still), or when
    /// φ is exactly 0. Positive and finite.
    pub tolerance: f64,
    /// At most this many evaluations of φ and ∇φ per vertex (at least 1).
    pub max_iterations: u32,
}

impl Default for Refinement {
    /// A tolerance of 1e-7 (about an f32 step at unit scale, where the positions are stored) and
    /// 32 iterations (bisection alone halves a unit bracket below 1e-9 in 30).
    fn default() -> Self {
        Self { tolerance: 1e-7, max_iterations: 32 }
    }
}

impl Refinement {
    /// A refinement to `tolerance` in at most `max_iterations` steps.
    pub fn new(tolerance: f64, max_iterations: u32) -> Self {
        Self { tolerance, max_iterations }
    }

    /// Refuses a tolerance that is not positive and finite, and zero iterations.
    pub fn validate(&self) -> Result<(), PolygonizeError> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(PolygonizeError::BadParameter {
                name: "refinement tolerance",
                value: self.tolerance.to_string(),
                expected: "a positive finite distance",
            });
        }
        if self.max_iterations == 0 {
            return Err(PolygonizeError::BadParameter {
                name: "refinement max_iterations",
                value: "0".into(),
                expected: "at least 1",
            });
        }
        Ok(())
    }
}

impl MeshOptions {
    /// These options with normals on or off.
    pub fn with_normals(mut self, normals: bool) -> Self {
        self.normals = normals;
        self
    }

    /// These options with skipping by bounds on or off.
    pub fn with_skip_by_bounds(mut self, skip: bool) -> Self {
        self.skip_by_bounds = skip;
        self
    }

    /// These options with vertex refinement (`Some(Refinement)`, or a [`Refinement`]) or without
    /// (`None`).
    pub fn with_refinement(mut self, refine: impl Into<Option<Refinement>>) -> Self {
        self.refine = refine.into();
        self
    }

    /// These options with another memory limit.
    pub fn with_max_bytes(mut self, max_bytes: u64) -> Self {
        self.max_bytes = max_bytes;
        self
    }
}

/// A polygonization method.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Method {
    /// Marching cubes over a uniform grid ([`marching_cubes()`]).
    #[default]
    MarchingCubes,
    /// Marching tetrahedra, 6 tetrahedra a cube around its main diagonal ([`marching_tetrahedra`]).
    Tetrahedra6,
    /// Marching tetrahedra, 5 tetrahedra a cube with alternating parity ([`marching_tetrahedra`]).
    Tetrahedra5,
    /// The adaptive octree ([`octree()`]): the marching cubes mesh of the same grid, sampling
    /// only the cells that the field's bounds cannot prove empty or full. With a depth D, use
    /// [`GridSpec::for_depth`] (2^D cells along the longest axis).
    Octree,
    /// Continuation from the primitives ([`continuation()`]): the marching cubes mesh of the
    /// surface components the seeds reach, sampling only cells on the surface.
    Continuation,
}

impl Method {
    /// Every method (the shared property tests run each).
    pub const ALL: &'static [Method] =
        &[Method::MarchingCubes, Method::Tetrahedra6, Method::Tetrahedra5, Method::Octree, Method::Continuation];

    /// The method's short name, as used by the CLI and Python: `mc`, `mt6`, `mt5`, `octree`,
    /// `continuation`.
    pub fn name(self) -> &'static str {
        match self {
            Method::MarchingCubes => "mc",
            Method::Tetrahedra6 => "mt6",
            Method::Tetrahedra5 => "mt5",
            Method::Octree => "octree",
            Method::Continuation => "continuation",
        }
    }

    /// The method of a short name.
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.iter().copied().find(|m| m.name() == name)
    }
}

/// Meshes `field` over `grid` with `method`. Every method meshes on the lattice of `grid`; for the
/// octree, a depth D (`--depth D` in the CLI, `depth=D` in Python) stands for the grid
/// [`GridSpec::for_depth`]`(bounds, D)` of 2^D cells along the longest axis, and a resolution N
/// works too (the octree's root block is clipped to the grid).
pub fn polygonize(
    field: &Field,
    grid: &GridSpec,
    method: Method,
    options: &MeshOptions,
    progress: Progress<'_>,
) -> Result<Mesh, PolygonizeError> {
    match method {
        Method::MarchingCubes => marching_cubes(field, grid, options, progress),
        Method::Tetrahedra6 => marching_tetrahedra(field, grid, Decomposition::Six, options, progress),
        Method::Tetrahedra5 => marching_tetrahedra(field, grid, Decomposition::Five, options, progress),
        Method::Octree => octree(field, grid, options, progress),
        Method::Continuation => continuation(field, grid, options, progress),
    }
}
