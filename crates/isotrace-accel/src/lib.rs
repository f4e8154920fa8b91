//! Acceleration structures for isotrace: builders that see only primitive bounds and centroids,
//! and traversals that call back into the caller for the primitives themselves.
//!
//! Every structure implements one interface, [`Accelerator`]: closest and any hit with
//! statistics, batches on all cores, box queries, broad-phase pairs, frustum culling, nearest
//! primitive, refit and `validate()`. The structures:
//! - [`bvh`]: bounding volume hierarchy (binned SAH build, 32-byte `#[repr(C)]` nodes, refit), and
//!   its 8-wide form for SIMD traversal ([`bvh::WideBvh`]).
//! - [`bih`]: bounding interval hierarchy (Wächter and Keller 2006: two clip planes per 16-byte node,
//!   global-heuristic build), eager or built lazily as rays arrive, thread safe.
//! - [`kdtree`]: kd-tree (Wald–Havran O(N log N) SAH build, 8-byte nodes, front-to-back traversal).
//! - [`bsp`]: binary space partition (auto-partition of triangle meshes on their own planes, or
//!   axis-aligned planes from bounds), interval traversal in `f64` with error bounds.
//! - [`grid`]: uniform grid (about `λ · N` cells, compressed rows of references, 3D-DDA with mailboxing).
//!
//! [`AnyStructure`] holds a structure chosen at run time by [`StructureKind`] (`"bvh"`, ...).
//!
//! [`Group`] is the scene-graph level above: instances of meshes (or of other groups) under
//! transforms, under a top-level BVH.
//!
//! Rays are isotrace-geom's f32 [`Ray`]; the shared robust slab test is in `slab`. [`MeshAccel`] puts
//! a structure over a triangle mesh, with the watertight ray-triangle test.
//!
//! Where each item lives: what every structure shares (the [`Accelerator`] trait and its records,
//! [`AnyStructure`], [`BuildError`], [`ValidationError`], meshes and instances) at the crate root; each
//! structure's own types (the structure, its options, its node type) in its module ([`bvh`], [`bih`],
//! [`kdtree`], [`bsp`], [`grid`]). Each item has exactly one path: the files behind them are private
//! modules, re-exported. Node types are public for reading (each structure's `nodes()`); their fields,
//! layout constants and constructors are the crate's own.
//!
//! ```
//! use isotrace_accel::{Accelerator, Ray, bvh::{Bvh, Quality}};
//! use isotrace_geom::{Aabb, Point3};
//! use glam::Vec3;
//!
//! // Two unit boxes on the x axis; the primitives are the boxes themselves.
//! let bounds = [Aabb::around(Point3::new(0.0, 0.0, 0.0), 0.5), Aabb::around(Point3::new(3.0, 0.0, 0.0), 0.5)];
//! let centroids: Vec<Point3> = bounds.iter().map(|b| b.center()).collect();
//! let bvh = Bvh::build(&bounds, &centroids, Quality::Medium.into()).unwrap();
//! bvh.validate(&bounds).unwrap();
//!
//! let ray = Ray::with_range(Vec3::new(10.0, 0.0, 0.0), Vec3::new(-1.0, 0.0, 0.0), 0.0, f32::INFINITY);
//! // Entry distance into primitive `prim`'s box (x faces only, enough for this ray).
//! let hit = bvh.closest_hit(&ray, |prim, ray| {
//!     let face = bounds[prim as usize].max.x as f32;
//!     let t = ray.origin.x - face;
//!     (t >= ray.tmin && t <= ray.tmax).then_some(t)
//! });
//! assert_eq!(hit.unwrap().primitive, 1);
//! assert_eq!(hit.unwrap().t, 6.5);
//! ```

mod any;
mod batch;
pub mod bih;
pub mod bsp;
pub mod bvh;
mod error;
pub mod grid;
mod instance;
pub mod kdtree;
mod mesh;
mod slab;
mod structure;

#[doc(inline)]
pub use any::{AnyStructure, StructureKind, UnknownStructure};
#[doc(inline)]
pub use batch::{ColumnLengths, HitColumns};
#[doc(inline)]
pub use error::{BuildError, Invariant, ValidationError};
#[doc(inline)]
pub use instance::{Group, GroupError, GroupHit, Traceable, Traced};
#[doc(inline)]
pub use mesh::{MeshAccel, MeshAccelError, MeshHit, MeshNearest};
#[doc(inline)]
pub use structure::{Accelerator, Hit, Nearest, StructureStats, TraversalStats, may_be_visible};

/// The ray every query takes (isotrace-geom's, in `f32`).
pub use isotrace_geom::Ray;
