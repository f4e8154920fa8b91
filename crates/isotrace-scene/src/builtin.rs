//! The built-in scenes, one registry for every front end (the CLI's `scenes`, `mesh` and `render`
//! commands, the Python functions `builtin_scene`, `builtin_scenes` and `render_scenes`): the scene
//! files of the repository's `scenes/` folder, embedded in the library and parsed on demand, and
//! the worlds to render, built from the renderer's Cornell box and from those scene files.
//!
//! A name means one scene of each [`BuiltinKind`]: `two-metaballs` is a scene file to mesh and
//! also the world its `[render]` section describes.

use crate::{Scene, SceneError, parse};
use isotrace_render::{Material, Object, RenderError, Shape, World};

/// The name of the scene `isotrace` uses when none is given.
pub const DEFAULT_SCENE: &str = "blob-cluster";

/// What a built-in scene is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BuiltinKind {
    /// A scene file of `scenes/`: a field to mesh (see [`Builtin::scene`]).
    Field,
    /// A world to render (see [`Builtin::world`]).
    Render,
}

impl BuiltinKind {
    /// What a scene of this kind is called in messages.
    fn noun(self) -> &'static str {
        match self {
            BuiltinKind::Field => "scene",
            BuiltinKind::Render => "render scene",
        }
    }
}

/// One built-in scene: its name, a one-line description and what it is.
#[derive(Clone, Copy, Debug)]
pub struct Builtin {
    /// The name it is looked up by.
    pub name: &'static str,
    /// One line on what it shows (for a scene file, also its `[scene] description`).
    pub description: &'static str,
    /// A scene file or a world.
    pub kind: BuiltinKind,
    make: Make,
}

/// How a built-in scene is made.
#[derive(Clone, Copy, Debug)]
enum Make {
    /// Parsed from this TOML text (a world: its `[render]` section).
    Toml(&'static str),
    /// Built by this function.
    World(fn() -> Result<World, RenderError>),
}

const TWO_METABALLS: &str = include_str!("../../../scenes/two-metaballs.toml");

/// Every built-in scene: the scene files, then the worlds.
static BUILTINS: [Builtin; 10] = [
    field(
        "two-metaballs",
        "two Nishimura metaballs (strength 1, R = 3, threshold 0.5) at x = ±1.5, merged into a peanut",
        TWO_METABALLS,
    ),
    field(
        "blob-cluster",
        "an organic cluster of soft-object balls and segments, with a dent carved by a negative ball",
        include_str!("../../../scenes/blob-cluster.toml"),
    ),
    field(
        "csg-part",
        "a mechanical part: a rounded plate with drilled holes, a smooth-blended boss and a torus ring",
        include_str!("../../../scenes/csg-part.toml"),
    ),
    field(
        "capsule-chain",
        "a zigzag chain of blobby segments, one kernel per link: blinn, metaball, soft, murakami, cubic",
        include_str!("../../../scenes/capsule-chain.toml"),
    ),
    field(
        "smooth-blend",
        "smooth union, intersection and difference of spheres and boxes side by side, with blend radii",
        include_str!("../../../scenes/smooth-blend.toml"),
    ),
    field(
        "transforms",
        "rotated, scaled and translated copies of one shared torus-and-capsule node",
        include_str!("../../../scenes/transforms.toml"),
    ),
    field(
        "orbiting-metaballs",
        "an animation: two Nishimura metaballs (R = 3, threshold 0.5) orbiting, 120 frames at 32³ cells",
        include_str!("../../../scenes/orbiting-metaballs.toml"),
    ),
    Builtin {
        name: "cornell",
        description: "Mitsuba 3's cornell_box(): red and green walls, two white boxes, a small area light at the ceiling",
        kind: BuiltinKind::Render,
        make: Make::World(isotrace_render::cornell),
    },
    Builtin {
        name: "cornell-blobs",
        description: "the Cornell box holding the blob-cluster and csg-part scenes, ray cast directly (not meshed)",
        kind: BuiltinKind::Render,
        make: Make::World(cornell_blobs),
    },
    Builtin {
        name: "two-metaballs",
        description: "the two Nishimura metaballs, ray cast directly, on a floor under a square light",
        kind: BuiltinKind::Render,
        make: Make::Toml(TWO_METABALLS),
    },
];

/// A built-in scene file.
const fn field(name: &'static str, description: &'static str, toml: &'static str) -> Builtin {
    Builtin { name, description, kind: BuiltinKind::Field, make: Make::Toml(toml) }
}

/// Every built-in scene: the scene files, then the worlds to render.
pub fn builtins() -> &'static [Builtin] {
    &BUILTINS
}

/// The built-in scenes of one kind, in the registry's order.
pub fn builtins_of(kind: BuiltinKind) -> impl Iterator<Item = &'static Builtin> {
    BUILTINS.iter().filter(move |b| b.kind == kind)
}

/// The built-in scene of `kind` called `name`; for an unknown name, an error that lists the names
/// of that kind.
pub fn find_builtin(kind: BuiltinKind, name: &str) -> Result<&'static Builtin, SceneError> {
    builtins_of(kind).find(|b| b.name == name).ok_or_else(|| {
        let names: Vec<&str> = builtins_of(kind).map(|b| b.name).collect();
        let noun = kind.noun();
        SceneError::unpositioned(
            name,
            format!("no built-in {noun} of this name; the built-in {noun}s are: {}", names.join(", ")),
        )
    })
}

/// The built-in scene file `name`, parsed (see [`builtins_of`] for the names).
pub fn builtin_scene(name: &str) -> Result<Scene, SceneError> {
    find_builtin(BuiltinKind::Field, name)?.scene()
}

/// The built-in world to render called `name` (see [`builtins_of`] for the names).
pub fn builtin_world(name: &str) -> Result<World, SceneError> {
    find_builtin(BuiltinKind::Render, name)?.world()
}

impl Builtin {
    /// The TOML text of a scene file (`None` for a world built in code).
    pub fn source(&self) -> Option<&'static str> {
        match self.make {
            Make::Toml(text) => Some(text),
            Make::World(_) => None,
        }
    }

    /// The scene file, parsed; an error for a world built in code, which has none.
    pub fn scene(&self) -> Result<Scene, SceneError> {
        match self.make {
            Make::Toml(text) => parse(text, &format!("builtin:{}", self.name)),
            Make::World(_) => Err(SceneError::unpositioned(self.name, "a world built in code has no scene file")),
        }
    }

    /// The world to render: the scene file's `[render]` section, or the world built in code.
    pub fn world(&self) -> Result<World, SceneError> {
        let unpositioned = |e: RenderError| SceneError::unpositioned(self.name, e.to_string());
        match self.make {
            Make::World(make) => make().map_err(unpositioned),
            Make::Toml(_) => {
                let setup = self.scene()?.render.ok_or_else(|| {
                    SceneError::unpositioned(self.name, "the scene has no [render] section (a camera and objects)")
                })?;
                setup.world().map_err(unpositioned)
            }
        }
    }
}

/// The world `name` stands for: a built-in world, else a scene file with a `[render]` section.
/// Errors name the file or the scene and say what is wrong.
pub fn load_world(name: &str) -> Result<World, SceneError> {
    if let Ok(built) = find_builtin(BuiltinKind::Render, name) {
        return built.world();
    }
    let path = std::path::Path::new(name);
    if !path.exists() {
        let names: Vec<&str> = builtins_of(BuiltinKind::Render).map(|b| b.name).collect();
        return Err(SceneError::unpositioned(
            name,
            format!(
                "no built-in render scene of this name and no such file (the built-in ones are: {})",
                names.join(", ")
            ),
        ));
    }
    let setup = crate::load(path)?.render.ok_or_else(|| {
        SceneError::unpositioned(
            name,
            "the scene has no [render] section (a camera and objects; see docs/scene-format.md#rendering)",
        )
    })?;
    setup.world().map_err(|e| SceneError::unpositioned(name, e.to_string()))
}

/// The field of a built-in scene file, moved so that its box's center of the base sits at
/// `base` and scaled so that its box's largest side is `size`, as an implicit surface.
fn placed(name: &str, base: glam::Vec3, size: f64, turn: f64) -> Result<Shape, RenderError> {
    let scene = builtin_scene(name).map_err(|e| RenderError::Shape(e.to_string()))?;
    // the solid's own tight box (the scene's meshing box has a margin)
    let bounds = scene
        .field
        .surface_bounds(4)
        .ok_or_else(|| RenderError::Shape(format!("{name}: the solid is unbounded or empty")))?;
    let extent = bounds.size();
    let scale = size / extent.max_element();
    let center = bounds.center();
    let rotation = isotrace_geom::Rotation::from_rotation_y(turn);
    // the local box's base center goes to `base`: world = translation + rotation · (scale · local)
    let local_base = isotrace_geom::Vector3::new(center.x, bounds.min.y, center.z);
    let translation = base.as_dvec3() - rotation * (local_base * scale);
    let field = scene.field.transformed(isotrace_field::Transform { translation, rotation, scale });
    Ok(Shape::Implicit(std::sync::Arc::new(isotrace_render::Implicit::new(field)?)))
}

/// The Cornell box holding blobs and a CSG part, ray cast directly.
fn cornell_blobs() -> Result<World, RenderError> {
    use glam::Vec3;
    let (mut objects, camera) = isotrace_render::cornell_room()?;
    objects.push(Object {
        shape: placed("blob-cluster", Vec3::new(-0.35, -1.0, -0.3), 0.95, 0.4)?,
        material: Material::Diffuse { reflectance: Vec3::new(0.2, 0.35, 0.75) },
        emission: None,
    });
    objects.push(Object {
        shape: placed("csg-part", Vec3::new(0.36, -1.0, 0.25), 0.8, -0.5)?,
        material: Material::Diffuse { reflectance: Vec3::new(0.8, 0.62, 0.3) },
        emission: None,
    });
    World::new(objects, camera)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_within_a_kind_and_every_world_builds() {
        for kind in [BuiltinKind::Field, BuiltinKind::Render] {
            let names: Vec<&str> = builtins_of(kind).map(|b| b.name).collect();
            let mut unique = names.clone();
            unique.sort_unstable();
            unique.dedup();
            assert_eq!(unique.len(), names.len(), "{kind:?}: {names:?}");
        }
        assert_eq!(builtins().len(), builtins_of(BuiltinKind::Field).count() + 3);
        for b in builtins_of(BuiltinKind::Render) {
            let world = b.world().unwrap_or_else(|e| panic!("{}: {e}", b.name));
            assert!(!world.lights().is_empty(), "{}", b.name);
        }
        assert!(find_builtin(BuiltinKind::Field, DEFAULT_SCENE).is_ok());
    }

    #[test]
    fn an_unknown_name_is_an_error_that_lists_the_names_of_its_kind() {
        let e = builtin_scene("nope").unwrap_err().to_string();
        assert!(e.starts_with("nope: no built-in scene of this name; the built-in scenes are: two-metaballs,"), "{e}");
        assert!(e.contains("orbiting-metaballs") && !e.contains("cornell"), "{e}");
        let e = builtin_world("nope").unwrap_err().to_string();
        assert_eq!(
            e,
            "nope: no built-in render scene of this name; the built-in render scenes are: cornell, cornell-blobs, two-metaballs"
        );
        let e = load_world("no/such/file.toml").unwrap_err().to_string();
        assert!(e.contains("no built-in render scene of this name and no such file"), "{e}");
        assert!(builtin_world("cornell").is_ok() && builtin_scene("cornell").is_err());
        assert!(find_builtin(BuiltinKind::Render, "cornell").unwrap().scene().is_err());
        assert!(find_builtin(BuiltinKind::Render, "cornell").unwrap().source().is_none());
    }
}
