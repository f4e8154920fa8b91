//! Scene files for isotrace: a small TOML format that describes an implicit surface (blobby sums
//! of skeletal primitives, signed-distance shapes, and Booleans of them with smooth blends, each
//! placed by a similarity transform) together with defaults for meshing it.
//!
//! [`parse`] and [`load`] turn a file into a [`Scene`] whose [`Scene::field`] is an
//! [`isotrace_field::Field`]. Every mistake, from a TOML syntax error to a reference cycle between
//! nodes or a negative radius, is a [`SceneError`] that names the file, the line and the column of
//! the offending key or value, what is wrong and what was expected, e.g.
//! `scenes/bad.toml:12:10: unknown key "radus" in ball 1 of node "blobs"; expected one of: center, radius, ...`.
//! Unknown keys are errors, never ignored.
//!
//! [`builtins`] is the registry of the built-in scenes: the scene files of the repository's
//! `scenes/` folder, embedded in the library, and the worlds to render ([`builtin_world`],
//! [`load_world`]), by name. A scene file's `[render]` section is a [`RenderSetup`].
//! The format is documented key by key in `docs/scene-format.md`.
//!
//! ```
//! use isotrace_field::Field;
//! use isotrace_geom::Point3;
//! let scene = isotrace_scene::parse(
//!     r#"
//! [scene]
//! name = "drilled"
//! root = "part"
//!
//! [nodes.plate]
//! type = "box"
//! size = [2, 0.5, 2]          # full edge lengths
//!
//! [nodes.hole]
//! type = "cylinder"
//! radius = 0.3
//! height = 1
//!
//! [nodes.part]
//! type = "difference"
//! of = ["plate", "hole"]
//! "#,
//!     "drilled.toml",
//! )
//! .unwrap();
//! assert_eq!(scene.name, "drilled");
//! assert!(matches!(scene.field, Field::Csg { .. }));
//! assert!(scene.field.value(Point3::new(0.8, 0.0, 0.0)) < 0.0); // in the plate
//! assert!(scene.field.value(Point3::ZERO) > 0.0); // in the hole
//!
//! let err = isotrace_scene::parse("[nodes.b]\ntype = \"sphere\"\nradius = nan\n", "b.toml").unwrap_err();
//! assert_eq!(err.to_string(), "b.toml:3:10: radius must be a finite number, got nan");
//! ```

mod animation;
mod builtin;
mod error;
mod graph;
mod motion;
mod nodes;
mod reader;
mod render_file;
mod scene;

#[doc(inline)]
pub use builtin::{
    Builtin, BuiltinKind, DEFAULT_SCENE, builtin_scene, builtin_world, builtins, builtins_of, find_builtin, load_world,
};
#[doc(inline)]
pub use error::SceneError;
#[doc(inline)]
pub use nodes::DEFAULT_THRESHOLD;
#[doc(inline)]
pub use render_file::RenderSetup;
#[doc(inline)]
pub use scene::{
    AnimationSettings, DEFAULT_FPS, DEFAULT_FRAMES, DEFAULT_RESOLUTION, MAX_FPS, MAX_FRAMES, MAX_RESOLUTION,
    MIN_RESOLUTION, MeshSettings, Scene, load, parse,
};
