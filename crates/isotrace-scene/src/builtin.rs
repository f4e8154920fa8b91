//! The built-in scenes: the TOML files of the repository's `scenes/` folder, embedded in the
//! binary and parsed on demand.

use crate::{Scene, parse};

/// The name of the scene `isotrace` uses when none is given.
pub const DEFAULT_SCENE: &str = "blob-cluster";

/// (name, description, TOML text) of every built-in scene.
const SCENES: [(&str, &str, &str); 7] = [
    (
        "two-metaballs",
        "two Nishimura metaballs (strength 1, R = 3, threshold 0.5) at x = ±1.5, merged into a peanut",
        include_str!("../../../scenes/two-metaballs.toml"),
    ),
    (
        "blob-cluster",
        "an organic cluster of soft-object balls and segments, with a dent carved by a negative ball",
        include_str!("../../../scenes/blob-cluster.toml"),
    ),
    (
        "csg-part",
        "a mechanical part: a rounded plate with drilled holes, a smooth-blended boss and a torus ring",
        include_str!("../../../scenes/csg-part.toml"),
    ),
    (
        "capsule-chain",
        "a zigzag chain of blobby segments, one kernel per link: blinn, metaball, soft, murakami, cubic",
        include_str!("../../../scenes/capsule-chain.toml"),
    ),
    (
        "smooth-blend",
        "smooth union, intersection and difference of spheres and boxes side by side, with blend radii",
        include_str!("../../../scenes/smooth-blend.toml"),
    ),
    (
        "transforms",
        "rotated, scaled and translated copies of one shared torus-and-capsule node",
        include_str!("../../../scenes/transforms.toml"),
    ),
    (
        "orbiting-metaballs",
        "the lecture's animation: two Nishimura metaballs (R = 3, threshold 0.5) orbiting, 120 frames at 32³ cells",
        include_str!("../../../scenes/orbiting-metaballs.toml"),
    ),
];

/// (name, one-line description) of every built-in scene, in the order of [`SCENES`].
static NAMES: [(&str, &str); SCENES.len()] = {
    let mut names = [("", ""); SCENES.len()];
    let mut i = 0;
    while i < SCENES.len() {
        names[i] = (SCENES[i].0, SCENES[i].1);
        i += 1;
    }
    names
};

/// The names and one-line descriptions of the built-in scenes (each description is also the
/// scene's `[scene] description`).
pub fn builtin_names() -> &'static [(&'static str, &'static str)] {
    &NAMES
}

/// The TOML text of a built-in scene.
pub fn builtin_source(name: &str) -> Option<&'static str> {
    SCENES.iter().find(|s| s.0 == name).map(|s| s.2)
}

/// The built-in scene `name`, parsed, or `None` for an unknown name (see [`builtin_names`]).
pub fn builtin(name: &str) -> Option<Scene> {
    let text = builtin_source(name)?;
    // The tests parse every built-in scene, so this cannot fail in a released build.
    Some(
        parse(text, &format!("builtin:{name}")).unwrap_or_else(|e| panic!("built-in scene {name} does not parse: {e}")),
    )
}
