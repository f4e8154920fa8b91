//! Indexed triangle meshes for isotrace: the [`Mesh`] type (f32 positions, u32 triangles, optional
//! per-vertex normals), measures (area, signed volume, bounds), topological checks (boundary,
//! non-manifold and inconsistently oriented edges, watertightness, Euler characteristic, connected
//! components, and per component its genus ([`Component`])), exact-position welding, and readers
//! and writers for PLY, OBJ, STL and glTF binary (.glb). With the `test-support` feature, the mesh
//! checks that other crates' tests share (`check_closed`, `check_closed_outward`).
//!
//! Conventions: triangles are counter-clockwise seen from outside (their right-hand normal points
//! outward), so a closed, outward-oriented mesh has a positive [`Mesh::volume`].
//!
//! ```
//! use isotrace_mesh::Mesh;
//! let cube = Mesh::unit_cube();
//! assert!(cube.is_watertight());
//! assert_eq!(cube.euler_characteristic(), 2);
//! assert!((cube.volume() - 1.0).abs() < 1e-12);
//! assert!((cube.area() - 6.0).abs() < 1e-12);
//! ```

#[cfg(any(test, feature = "test-support"))]
mod check;
mod components;
mod error;
pub mod io;
mod mesh;
mod topology;

#[cfg(any(test, feature = "test-support"))]
pub use check::{check_closed, check_closed_outward};
pub use components::Component;
pub use error::MeshError;
pub use io::Format;
pub use mesh::Mesh;
pub use topology::EdgeReport;
