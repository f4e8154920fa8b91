//! Mitsuba 3's Cornell box, the renderer's built-in world: its constants, and the room without its
//! two boxes for worlds that put other things in it. (The registry of every built-in scene, by
//! name, is `isotrace_scene`'s: it adds the worlds made from scene files.)

use crate::{Camera, Cuboid, FovAxis, Material, Object, Rectangle, RenderError, Shape, World};
use glam::{Affine3A, Mat3, Vec3};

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

/// Mitsuba 3's `cornell_box()` exactly: its geometry, materials, light and camera, from the
/// dictionary Mitsuba 3.9.1 returns (its film's filter is a box, as the reference images use).
///
/// Mitsuba's `rectangle` is `[-1, 1]²` in `z = 0` with normal `+z` and its `cube` `[-1, 1]³`, each
/// under a row-major object-to-world matrix; its camera looks along `+z` of its own frame with a
/// field of view of 39.3077° across the smaller image side. Those are this crate's conventions
/// ([`Camera`], [`Rectangle`], [`Cuboid`]), so [`CORNELL_SHAPES`] and [`CORNELL_CAMERA`] hold the
/// matrices as Mitsuba gives them.
pub fn cornell() -> Result<World, RenderError> {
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
    World::new(objects, camera)
}

/// The Cornell box's walls, light and camera without its two boxes.
pub fn cornell_room() -> Result<(Vec<Object>, Camera), RenderError> {
    let scene = cornell()?;
    let objects = scene.objects().iter().filter(|o| !matches!(o.shape, Shape::Cuboid(_))).cloned().collect();
    Ok((objects, scene.camera))
}
