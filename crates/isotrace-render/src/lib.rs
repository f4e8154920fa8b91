//! Rendering: cameras, samplers, materials, area lights, a preview ray caster and a Monte Carlo
//! path tracer, over scenes of analytic shapes (and, through `isotrace-accel`, many of them).
//!
//! - Every random number comes from Philox4x32-10 (Salmon et al. 2011), a counter-based generator
//!   keyed by (pixel, seed) and counted by (sample, bounce, slot): images are the same for any
//!   thread count. Pixel samples are jittered in strata of the pixel.
//! - [`Camera`]: the perspective camera in Mitsuba 3's convention.
//! - [`Shape`] ([`Rectangle`], [`Cuboid`], [`Sphere`], [`Implicit`] surfaces ray cast directly,
//!   [`TriangleMesh`]es through the BVH), [`Material`] (diffuse, mirror, rough metal and glass),
//!   [`Object`] and [`World`]: the objects and camera a render traces, with area lights on any
//!   shape, nearest hits, shadow rays and light sampling.
//! - [`Integrator`]: path tracing with next-event estimation, MIS and Russian roulette (and its two
//!   single-technique halves), a direct-light preview, normals. For worlds of diffuse rectangles and
//!   cubes (the Cornell box's kind) on a CPU with AVX2, the path tracer runs eight paths at a time on
//!   SIMD lanes, with the scalar integrator's images bit for bit.
//! - [`render`], [`render_samples`], [`Film`]: the parallel render loop and its film;
//!   [`write_image`], [`write_checkpoint`], [`read_checkpoint`]: PNG / EXR and checkpoints
//!   ([`parse_checkpoint`] and [`parse_npy_rgb`] read from bytes).
//! - [`cornell`]: Mitsuba 3's Cornell box.
//!
//! ```
//! use glam::Vec3;
//! use isotrace_render::{Camera, FovAxis, Material, Object, RenderSettings, Shape, Sphere, World, render};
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
//! let scene = World::new(vec![ball, light], camera)?;
//! let film = render(&scene, &RenderSettings { width: 32, height: 32, spp: 4, ..RenderSettings::default() })?;
//! let image = film.image();
//! assert!(image[(16 * 32 + 16) * 3] > 0.0); // the lit ball fills the middle
//! assert_eq!(image[0], 0.0); // nothing in the corner
//! # Ok::<(), isotrace_render::RenderError>(())
//! ```

mod camera;
mod error;
mod implicit;
mod integrator;
mod lanes;
mod material;
mod output;
mod render;
mod rng;
mod sampling;
mod scenes;
mod shape;
mod trimesh;
mod world;

#[doc(inline)]
pub use camera::{Camera, FilmCamera, FovAxis};
#[doc(inline)]
pub use error::RenderError;
#[doc(inline)]
pub use implicit::{Implicit, ImplicitHit, ImplicitHits, MAX_STEPS, MarchCost, Marching};
#[doc(inline)]
pub use integrator::Integrator;
#[doc(inline)]
pub use material::{BsdfSample, Material};
#[doc(inline)]
pub use output::{
    parse_checkpoint, parse_npy_rgb, read_checkpoint, read_npy_rgb, srgb_encode, to_srgb8, write_checkpoint,
    write_checkpoint_to, write_image,
};
#[doc(inline)]
pub use render::{
    Counters, FILM_BYTES_PER_PIXEL, Film, MAX_PIXELS, RenderSettings, film_bytes, render, render_counted,
    render_samples,
};
#[doc(inline)]
pub use sampling::strata_layout;
#[doc(inline)]
pub use scenes::{
    CORNELL_CAMERA, CORNELL_FOV, CORNELL_GREEN, CORNELL_LIGHT, CORNELL_RED, CORNELL_SHAPES, CORNELL_WHITE,
    affine_from_rows, cornell, cornell_room,
};
#[doc(inline)]
pub use shape::{Cuboid, Quad, Rectangle, Shape, ShapeHit, Sphere, SurfacePoint};
#[doc(inline)]
pub use trimesh::TriangleMesh;
#[doc(inline)]
pub use world::{BVH_THRESHOLD, LightSample, MIN_SCENE_OFFSETS, Object, SurfaceHit, World};
