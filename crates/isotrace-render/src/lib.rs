//! Rendering: cameras, samplers, materials, area lights, a preview ray caster and a Monte Carlo
//! path tracer, over scenes of analytic shapes (and, through `isotrace-accel`, many of them).
//!
//! - [`rng`]: Philox4x32-10, the counter-based generator every random number comes from, keyed by
//!   (pixel, seed) and counted by (sample, bounce, slot): images are the same for any thread count.
//! - [`sampling`]: jittered pixel strata, cosine-weighted directions, the power heuristic.
//! - [`camera`]: the perspective camera in Mitsuba 3's convention.
//! - [`shape`], [`implicit`], [`trimesh`], [`material`], [`scene`]: rectangles, cubes and spheres,
//!   implicit surfaces ray cast directly, triangle meshes through the BVH; diffuse, mirror, rough
//!   metal and glass;
//!   area lights on any shape; nearest hits, shadow rays and light sampling.
//! - [`integrator`]: path tracing with next-event estimation, MIS and Russian roulette (and its two
//!   single-technique halves), a direct-light preview, normals.
//! - `packet`: the path tracer eight paths at a time on SIMD lanes, for scenes of diffuse
//!   rectangles and cubes (the Cornell box's kind), with the scalar integrator's images bit for bit.
//! - [`render`](mod@render), [`output`]: the film, the parallel render loop, PNG / EXR and checkpoints.
//!
//! ```
//! use glam::Vec3;
//! use isotrace_render::{Camera, FovAxis, Material, Object, RenderSettings, Scene, Shape, Sphere, render};
//! let camera = Camera::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y, 40.0, FovAxis::Smaller)?;
//! let ball = Object {
//!     shape: Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0)?),
//!     material: Material::Diffuse { reflectance: Vec3::splat(0.5) },
//!     emission: None,
//! };
//! let light = Object {
//!     shape: Shape::Sphere(Sphere::new(Vec3::new(0.0, 3.0, 3.0), 0.5)?),
//!     material: Material::Diffuse { reflectance: Vec3::ZERO },
//!     emission: Some(Vec3::splat(10.0)),
//! };
//! let scene = Scene::new(vec![ball, light], camera)?;
//! let film = render(&scene, &RenderSettings { width: 32, height: 32, spp: 4, ..RenderSettings::default() })?;
//! let image = film.image();
//! assert!(image[(16 * 32 + 16) * 3] > 0.0); // the lit ball fills the middle
//! assert_eq!(image[0], 0.0); // nothing in the corner
//! # Ok::<(), isotrace_render::RenderError>(())
//! ```

pub mod camera;
mod error;
pub mod implicit;
pub mod integrator;
pub mod material;
pub mod output;
mod packet;
pub mod render;
pub mod rng;
pub mod sampling;
pub mod scene;
pub mod shape;
pub mod trimesh;

pub use camera::{Camera, FilmCamera, FovAxis};
pub use error::RenderError;
pub use implicit::{Implicit, ImplicitHit, MarchCost, Marching};
pub use integrator::Integrator;
pub use material::Material;
pub use render::{Counters, Film, RenderSettings, render, render_counted, render_samples};
pub use scene::{Object, Scene};
pub use shape::{Cuboid, Quad, Rectangle, Shape, Sphere};
pub use trimesh::TriangleMesh;
