//! Geometry shared by every isotrace layer: the math types (re-exported from [glam]), the
//! axis-aligned bounding box [`Aabb`] that fields, polygonizers and acceleration structures use, and
//! the geometry of ray casting, collision and culling:
//!
//! - [`Ray`] (`f32`) and its slab-test form [`PrecomputedRay`]; [`CompactAabb`], an `f32` box rounded
//!   outward for compact BVH nodes, with a conservative `f32` ray test;
//! - [`Triangle`] and the watertight ray-triangle test of Woop, Benthin and Wald ([`ShearedRay`]);
//! - bounding volumes [`BoundingSphere`] (Welzl and Ritter fits) and [`BoundingCylinder`] (principal
//!   axis fit), each with fits to points and triangles, union and a ray interval test;
//! - overlap tests between any two of box, sphere and cylinder ([`BoundingVolume`], GJK);
//! - [`Frustum`] culling of boxes and spheres;
//! - [`atomic_file`], the one way every writer of the workspace puts a file in place (a temporary
//!   file beside it, synced and renamed over it), so that no crash or kill leaves half a file;
//! - [`cpu::Avx2`], the token that the eight-lane (AVX2) paths of every crate take, made only after
//!   the CPU was asked, once.
//!
//! Fields are evaluated in `f64` (so that value bounds and gradients can be tested tightly);
//! meshes store `f32` positions. The aliases below say which is which.
//!
//! ```
//! use isotrace_geom::{Aabb, Point3};
//! let b = Aabb::new(Point3::splat(-1.0), Point3::splat(1.0));
//! assert_eq!(b.distance_squared_to(Point3::new(3.0, 0.0, 0.0)), 4.0);
//! assert!(b.contains(Point3::ZERO));
//! ```

mod aabb;
pub mod atomic_file;
mod compact_aabb;
pub mod cpu;
mod cylinder;
mod eigen;
mod frustum;
mod overlap;
mod random;
mod ray;
mod sphere;
#[cfg(any(test, feature = "test-support"))]
pub mod test_meshes;
#[cfg(any(test, feature = "test-support"))]
pub mod test_random;
mod triangle;
mod triangle4;

pub use aabb::Aabb;
pub use compact_aabb::CompactAabb;
pub use cylinder::BoundingCylinder;
pub use frustum::{Frustum, Plane, Visibility};
pub use glam;
pub use overlap::{BoundingVolume, gjk_distance_bounds};
pub use ray::{PrecomputedRay, Ray};
pub use sphere::BoundingSphere;
pub use triangle::{ShearedRay, Triangle, TriangleHit, ray_triangle_reference};
pub use triangle4::Triangle4;

/// A point in space, in `f64` (field evaluation precision).
pub type Point3 = glam::DVec3;
/// A direction or displacement, in `f64`.
pub type Vector3 = glam::DVec3;
/// A rotation, in `f64`.
pub type Rotation = glam::DQuat;
/// A mesh position or normal, in `f32` (mesh storage precision).
pub type Vec3f = glam::Vec3;
