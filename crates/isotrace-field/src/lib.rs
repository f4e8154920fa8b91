//! Implicit fields for isotrace: force-function kernels, skeletal primitives, blobby sums with a
//! spatial index over their supports, signed-distance shapes, constructive solid geometry with
//! smooth blends, similarity transforms, and sound value bounds over boxes.
//!
//! Convention: a [`Field`] node's value φ is negative inside the solid and positive outside; a
//! [`Blobby`] sum F with threshold τ enters the tree as φ = τ − F (inside is F ≥ τ), so normals,
//! along ∇φ = −∇F, point outward.
//!
//! ```
//! use isotrace_field::{Blobby, Field, Kernel, Shape};
//! use isotrace_geom::{Point3, Vector3};
//! let mut blobs = Blobby::new(0.5);
//! blobs.add_ball(Point3::new(-0.4, 0.0, 0.0), 1.0, 1.0, Kernel::SoftObject);
//! blobs.add_ball(Point3::new(0.4, 0.0, 0.0), 1.0, 1.0, Kernel::SoftObject);
//! let field = Field::from(blobs).union(Field::shape(Shape::Sphere { radius: 0.3 }).translated(Vector3::Y), 0.1);
//! assert!(field.value(Point3::ZERO) < 0.0);
//! ```

mod blobby;
mod field;
mod index;
mod interval;
pub mod kernel;
mod primitive;
mod shape;
mod support;

pub use blobby::Blobby;
pub use field::{CsgOp, DEBUG_DEPTH, Field, FieldSize, MAX_DEPTH, MAX_NODES, Transform, check_limits};
pub use interval::Interval;
pub use kernel::Kernel;
pub use primitive::{Primitive, Skeleton};
pub use shape::Shape;
pub use support::SupportIndex;

#[cfg(test)]
mod tests;
