//! The built-in scenes for rendering: [`cornell`], Mitsuba 3's `cornell_box()` exactly (its
//! geometry, materials, light and camera, from the dictionary Mitsuba 3.9.1 returns; the film's
//! filter is a box, as the reference images use).
//!
//! Mitsuba's `rectangle` is `[-1, 1]²` in `z = 0` with normal `+z` and its `cube` `[-1, 1]³`, each
//! under a row-major object-to-world matrix; its camera looks along `+z` of its own frame with a
//! field of view of 39.3077° across the smaller image side. Those conventions are the renderer's
//! ([`isotrace_render::camera`], [`isotrace_render::shape`]), so the matrices are copied as they are.

use glam::{Affine3A, Mat3, Vec3};
use isotrace_render::{Camera, Cuboid, FovAxis, Material, Object, Rectangle, RenderError, Scene, Shape};

/// (name, description) of the built-in render scenes.
pub const RENDER_SCENES: [(&str, &str); 3] = [
    ("cornell", "Mitsuba 3's cornell_box(): red and green walls, two white boxes, a small area light at the ceiling"),
    ("cornell-blobs", "the Cornell box holding the blob-cluster and csg-part scenes, ray cast directly (not meshed)"),
    ("two-metaballs", "the lecture's two Nishimura metaballs, ray cast directly, on a floor under a square light"),
];

/// A row-major 3 × 4 object-to-world matrix as an affine map.
pub fn affine_from_rows(rows: [[f32; 4]; 3]) -> Affine3A {
    let m = Mat3::from_cols(
        Vec3::new(rows[0][0], rows[1][0], rows[2][0]),
        Vec3::new(rows[0][1], rows[1][1], rows[2][1]),
        Vec3::new(rows[0][2], rows[1][2], rows[2][2]),
    );
    Affine3A::from_mat3_translation(m, Vec3::new(rows[0][3], rows[1][3], rows[2][3]))
}

/// The reflectances of Mitsuba's Cornell box.
pub const CORNELL_WHITE: [f32; 3] = [0.885809, 0.698859, 0.666422];
/// See [`CORNELL_WHITE`].
pub const CORNELL_GREEN: [f32; 3] = [0.105421, 0.37798, 0.076425];
/// See [`CORNELL_WHITE`].
pub const CORNELL_RED: [f32; 3] = [0.570068, 0.0430135, 0.0443706];
/// The light's radiance.
pub const CORNELL_LIGHT: [f32; 3] = [18.387, 13.9873, 6.75357];

/// Mitsuba's Cornell box: (name, kind, row-major to_world, material) of each shape, the light first.
#[allow(clippy::type_complexity)]
pub const CORNELL_SHAPES: [(&str, &str, [[f32; 4]; 3], [f32; 3]); 8] = [
    ("light", "rectangle", [[0.23, 0.0, 0.0, 0.0], [0.0, -0.0, -0.19, 0.99], [0.0, 0.19, -0.0, 0.01]], CORNELL_WHITE),
    ("floor", "rectangle", [[0.9999999, 0.0, 0.0, 0.0], [0.0, -0.0, 1.0, -1.0], [0.0, -1.0, -0.0, 0.0]], CORNELL_WHITE),
    (
        "ceiling",
        "rectangle",
        [[0.9999999, 0.0, 0.0, 0.0], [0.0, -0.0, -1.0, 1.0], [0.0, 1.0, -0.0, 0.0]],
        CORNELL_WHITE,
    ),
    ("back", "rectangle", [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0]], CORNELL_WHITE),
    (
        "green-wall",
        "rectangle",
        [[-0.0, 0.0, -1.0, 1.0], [0.0, 0.9999999, 0.0, 0.0], [1.0, 0.0, -0.0, 0.0]],
        CORNELL_GREEN,
    ),
    (
        "red-wall",
        "rectangle",
        [[-0.0, 0.0, 1.0, -1.0], [0.0, 0.9999999, 0.0, 0.0], [-1.0, 0.0, -0.0, 0.0]],
        CORNELL_RED,
    ),
    (
        "small-box",
        "cube",
        [[0.2868914, 0.0, -0.0877115, 0.335], [0.0, 0.3, 0.0, -0.7], [0.0877115, 0.0, 0.2868914, 0.38]],
        CORNELL_WHITE,
    ),
    (
        "large-box",
        "cube",
        [[0.2849098, 0.0, 0.0939491, -0.33], [0.0, 0.61, 0.0, -0.4], [-0.0939491, 0.0, 0.2849098, -0.28]],
        CORNELL_WHITE,
    ),
];

/// The camera's row-major to_world.
pub const CORNELL_CAMERA: [[f32; 4]; 3] =
    [[-1.0, 0.0, 0.0, 0.0], [0.0, 0.9999999, 0.0, 0.0], [0.0, 0.0, -0.9999999, 3.9]];
/// The camera's field of view across the smaller image side, in degrees.
pub const CORNELL_FOV: f32 = 39.3077;

/// Mitsuba 3's Cornell box (see the module page).
pub fn cornell() -> Result<Scene, RenderError> {
    let mut objects = Vec::new();
    for (name, kind, rows, reflectance) in CORNELL_SHAPES {
        let to_world = affine_from_rows(rows);
        let shape = if kind == "cube" {
            Shape::Cuboid(Cuboid::new(to_world)?)
        } else {
            Shape::Rectangle(Rectangle::new(to_world)?)
        };
        let emission = (name == "light").then_some(Vec3::from(CORNELL_LIGHT));
        objects.push(Object { shape, material: Material::Diffuse { reflectance: Vec3::from(reflectance) }, emission });
    }
    let camera = Camera {
        to_world: affine_from_rows(CORNELL_CAMERA),
        fov_degrees: CORNELL_FOV,
        fov_axis: FovAxis::Smaller,
        near_clip: 1e-3,
    };
    Scene::new(objects, camera)
}

/// The field of a built-in field scene, moved so that its box's center of the base sits at
/// `base` and scaled so that its box's largest side is `size`, as an implicit surface.
fn placed(name: &str, base: Vec3, size: f64, turn: f64) -> Result<Shape, RenderError> {
    let scene = crate::builtin(name).ok_or_else(|| RenderError::Shape(format!("no built-in field scene {name:?}")))?;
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

/// The Cornell box's walls, light and camera without its two boxes.
fn cornell_room() -> Result<(Vec<Object>, Camera), RenderError> {
    let scene = cornell()?;
    let objects = scene.objects().iter().filter(|o| !matches!(o.shape, Shape::Cuboid(_))).cloned().collect();
    Ok((objects, scene.camera))
}

/// The Cornell box holding blobs and a CSG part (see [`RENDER_SCENES`]).
pub fn cornell_blobs() -> Result<Scene, RenderError> {
    let (mut objects, camera) = cornell_room()?;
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
    Scene::new(objects, camera)
}

/// The lecture's two metaballs on a floor under a light: the `[render]` section of the built-in
/// field scene `two-metaballs` (`scenes/two-metaballs.toml`).
pub fn two_metaballs() -> Result<Scene, RenderError> {
    let scene =
        crate::builtin("two-metaballs").ok_or_else(|| RenderError::Shape("no built-in scene two-metaballs".into()))?;
    scene.render.ok_or_else(|| RenderError::Shape("two-metaballs has no [render] section".into()))?.scene()
}

/// The renderable scene `name` stands for: a built-in render scene, else a scene file with a
/// `[render]` section. Errors name the file or the scene and say what is wrong.
pub fn load_render_scene(name: &str) -> Result<Scene, crate::SceneError> {
    let unpositioned = |e: RenderError| crate::SceneError::unpositioned(name, e.to_string());
    if let Some(built) = render_scene(name) {
        return built.map_err(unpositioned);
    }
    let path = std::path::Path::new(name);
    if !path.exists() {
        let names: Vec<&str> = RENDER_SCENES.iter().map(|(n, _)| *n).collect();
        return Err(crate::SceneError::unpositioned(
            name,
            format!(
                "no built-in render scene of this name and no such file (the built-in ones are: {})",
                names.join(", ")
            ),
        ));
    }
    let setup = crate::load(path)?.render.ok_or_else(|| {
        crate::SceneError::unpositioned(
            name,
            "the scene has no [render] section (a camera and objects; see docs/scene-format.md#rendering)",
        )
    })?;
    setup.scene().map_err(unpositioned)
}

/// The built-in render scene of this name.
pub fn render_scene(name: &str) -> Option<Result<Scene, RenderError>> {
    match name {
        "cornell" => Some(cornell()),
        "cornell-blobs" => Some(cornell_blobs()),
        "two-metaballs" => Some(two_metaballs()),
        _ => None,
    }
}
