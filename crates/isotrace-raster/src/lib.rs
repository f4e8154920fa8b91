//! A small software rasterizer for shaded previews of meshes: the frames of `isotrace animate`'s
//! preview, and a quick look at any mesh without a GPU or a ray tracer.
//!
//! The pipeline is the classic one. Vertices go into the space of a perspective pinhole
//! [`Camera`]; triangles are clipped against the near plane (Sutherland and Hodgman 1974),
//! projected, and scan-converted with edge functions over a bounding box (Pineda, "A parallel
//! algorithm for polygon rasterization", SIGGRAPH 1988), keeping the nearest surface per sample in
//! a z-buffer of 1/depth (Catmull 1974), which is affine in screen space. Per-vertex normals are
//! interpolated perspective-correctly (Heckbert and Moreton 1991) and shaded per sample (Phong
//! 1975) by [`Lighting`]: ambient, a Lambertian key light fixed to the camera, and a headlight.
//! Samples are averaged over `supersampling²` per pixel.
//!
//! Invariants: rendering is deterministic (one thread, a fixed order, no randomness), so the same
//! mesh, camera and lighting always give the same bytes; triangles are two-sided (a back face
//! seen through a hole is lit as if it faced the camera); and a [`Picture`] has at most 256
//! colours, all on one ramp from black to the albedo, so a GIF holds it without dithering.
//!
//! ```
//! use isotrace_geom::{Aabb, Point3};
//! use isotrace_mesh::Mesh;
//! use isotrace_raster::{Camera, Lighting, Rasterizer};
//! let cube = Mesh::unit_cube();
//! let bounds = Aabb::new(Point3::ZERO, Point3::ONE);
//! let camera = Camera::framing(&bounds, Camera::DEFAULT_DIRECTION, 4.0 / 3.0, 35.0)?;
//! let picture = Rasterizer::new(64, 48, 2)?.render(&cube, &camera, &Lighting::default())?;
//! assert_eq!((picture.width, picture.height), (64, 48));
//! assert!(picture.intensity[24 * 64 + 32] > 0); // the cube fills the middle
//! assert_eq!(picture.intensity[0], 0); // the corner is background
//! # Ok::<(), isotrace_raster::RasterError>(())
//! ```

mod camera;
mod error;
mod picture;
mod raster;

pub use camera::Camera;
pub use error::RasterError;
pub use picture::{Lighting, Picture};
pub use raster::{MAX_SIZE, MAX_SUPERSAMPLING, Rasterizer};

#[cfg(test)]
mod tests;
