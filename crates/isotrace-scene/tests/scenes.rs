//! The example scenes of `scenes/` and the built-in scenes: all parse, are non-empty, have finite
//! bounds that contain their surface, and the built-in list matches the folder.

use isotrace_geom::Aabb;
use isotrace_scene::{BuiltinKind, DEFAULT_SCENE, Scene, builtin_scene, builtins_of, load};

/// (name, description) of every built-in scene file.
fn builtin_names() -> Vec<(&'static str, &'static str)> {
    builtins_of(BuiltinKind::Field).map(|b| (b.name, b.description)).collect()
}

fn builtin(name: &str) -> Option<Scene> {
    builtin_scene(name).ok()
}
use std::path::{Path, PathBuf};

fn scene_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("the scenes/ folder exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

/// Non-empty, finite bounds holding the surface with room to spare, and a field that is negative
/// somewhere inside them.
fn check(scene: &Scene, what: &str) {
    let bounds = scene.bounds().unwrap_or_else(|e| panic!("{what}: {e}"));
    assert!(bounds.is_finite() && !bounds.is_empty(), "{what}: bounds {bounds:?}");
    let tight = scene.field.surface_bounds(7).unwrap_or_else(|| panic!("{what}: the surface is empty"));
    let inside = |outer: &Aabb, inner: &Aabb| outer.min.cmplt(inner.min).all() && outer.max.cmpgt(inner.max).all();
    assert!(inside(&bounds, &tight), "{what}: bounds {bounds:?} do not contain the surface {tight:?}");
    // some grid point is inside the solid
    let n = 24;
    let size = bounds.size();
    let any_inside = (0..n * n * n).any(|i| {
        let t = glam::DVec3::new((i % n) as f64, (i / n % n) as f64, (i / (n * n)) as f64) / (n - 1) as f64;
        scene.field.value(bounds.min + size * t) < 0.0
    });
    assert!(any_inside, "{what}: no sample of the bounds is inside the surface");
    assert!(scene.field.validate().is_ok(), "{what}: {:?}", scene.field.validate());
    assert!(!scene.name.is_empty() && !scene.description.is_empty(), "{what}: name and description");
}

#[test]
fn every_scene_file_parses() {
    let files = scene_files();
    assert!(files.len() >= 6, "{files:?}");
    for path in files {
        let scene = load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            Some(scene.name.as_str()),
            path.file_stem().and_then(|s| s.to_str()),
            "{}: name = file name",
            path.display()
        );
        check(&scene, &path.display().to_string());
    }
}

#[test]
fn every_builtin_parses_and_matches_its_file() {
    let names = builtin_names();
    assert!(names.iter().any(|(n, _)| *n == DEFAULT_SCENE));
    for name in ["two-metaballs", "blob-cluster", "csg-part", "capsule-chain"] {
        assert!(names.iter().any(|(n, _)| *n == name), "{name} is built in");
    }
    let files: Vec<String> =
        scene_files().iter().map(|p| p.file_stem().unwrap().to_str().unwrap().to_owned()).collect();
    assert_eq!(names.len(), files.len(), "every file of scenes/ is built in");
    for &(name, description) in &names {
        let scene = builtin(name).unwrap_or_else(|| panic!("builtin {name}"));
        assert_eq!(scene.name, name);
        assert_eq!(scene.description, description, "{name}: the listed description is the file's");
        assert!(files.contains(&name.to_owned()), "{name} has a file in scenes/");
        check(&scene, name);
    }
    assert!(builtin("no-such-scene").is_none());
}

#[test]
fn two_metaballs_are_nishimura_balls_of_radius_3_at_threshold_one_half() {
    use isotrace_field::{Field, Kernel};
    let scene = builtin("two-metaballs").unwrap();
    let Field::Blobby(b) = &scene.field else { panic!("{:?}", scene.field) };
    assert_eq!(b.threshold(), 0.5);
    assert_eq!(b.primitives().len(), 2);
    for p in b.primitives() {
        assert_eq!((p.kernel, p.radius, p.strength), (Kernel::Metaball, 3.0, 1.0));
    }
    // the peanut reaches x ≈ ±2.77 and stays within the given bounds
    let x = scene.field.value(glam::DVec3::new(2.7, 0.0, 0.0));
    assert!(x < 0.0 && scene.field.value(glam::DVec3::new(2.85, 0.0, 0.0)) > 0.0);
}

#[test]
fn blob_cluster_has_a_dent() {
    use isotrace_field::{Blobby, Field};
    let scene = builtin("blob-cluster").unwrap();
    let Field::Blobby(b) = &scene.field else { panic!("{:?}", scene.field) };
    assert!(b.primitives().len() >= 12);
    let positive: Vec<_> = b.primitives().iter().copied().filter(|p| p.strength > 0.0).collect();
    assert_eq!(positive.len() + 1, b.primitives().len(), "exactly one negative ball");
    let undented = Field::from(Blobby::from_primitives(b.threshold(), positive));
    // along the dent's axis the surface moves inward by at least 0.15
    let p = glam::DVec3::new(0.3, 0.3, 0.72);
    assert!(undented.value(p) < 0.0 && scene.field.value(p) > 0.0);
}

#[test]
fn csg_part_has_holes_and_a_boss() {
    let part = builtin("csg-part").unwrap().field;
    let at = |x: f64, y: f64, z: f64| part.value(glam::DVec3::new(x, y, z));
    assert!(at(1.5, 0.0, 1.0) > 0.0 && at(-1.5, 0.0, -1.0) > 0.0, "corner holes");
    assert!(at(1.85, 0.0, 1.0) < 0.0, "plate next to a hole");
    assert!(at(0.0, 0.0, 0.0) > 0.0 && at(0.0, 1.0, 0.0) > 0.0, "the bore");
    assert!(at(0.5, 1.0, 0.0) < 0.0, "the boss");
}

#[test]
fn orbiting_metaballs_is_a_looping_two_ball_orbit() {
    use isotrace_field::{Field, Kernel, Skeleton};
    let scene = builtin("orbiting-metaballs").unwrap();
    assert!(scene.is_animated() && scene.loops());
    assert_eq!((scene.frames(), scene.animation.fps), (120, 30.0));
    assert_eq!(scene.mesh.resolution, 32);
    assert_eq!(scene.bounds().unwrap(), Aabb::new(glam::DVec3::splat(-3.0), glam::DVec3::splat(3.0)));
    for frame in 0..120 {
        let t = scene.frame_time(frame, 120);
        assert_eq!(t, f64::from(frame) / 120.0);
        let field = scene.field_at(t);
        let Field::Blobby(b) = &field else { panic!() };
        assert_eq!(b.threshold(), 0.5);
        let theta = std::f64::consts::TAU * t;
        let c = glam::DVec3::new(1.5 * theta.cos(), 0.75 * theta.sin(), 0.0);
        let centers: Vec<_> = b
            .primitives()
            .iter()
            .map(|p| {
                assert_eq!((p.kernel, p.radius, p.strength), (Kernel::Metaball, 3.0, 1.0));
                let Skeleton::Point(center) = p.skeleton else { panic!() };
                center
            })
            .collect();
        assert!((centers[0] - c).length() < 1e-12 && (centers[1] + c).length() < 1e-12, "frame {frame}: {centers:?}");
    }
}

#[test]
fn still_scenes_are_not_animated() {
    for &(name, _) in builtin_names().iter().filter(|(n, _)| *n != "orbiting-metaballs") {
        let scene = builtin(name).unwrap();
        assert!(!scene.is_animated(), "{name}");
        assert_eq!(scene.frames(), 1, "{name}");
        assert_eq!(scene.field_at(0.5), scene.field, "{name}");
    }
}

#[test]
fn the_animation_example_of_the_format_docs_moves() {
    let docs =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/scene-format.md")).unwrap();
    let section = &docs[docs.find("## Animation").expect("an Animation section")..];
    let start = section.find("```toml\n").unwrap() + "```toml\n".len();
    let example = &section[start..start + section[start..].find("```").unwrap()];
    let scene = isotrace_scene::parse(example, "example.toml").unwrap_or_else(|e| panic!("{e}"));
    assert!(scene.is_animated() && !scene.loops(), "the last ball fades out, so it does not loop");
    assert_ne!(scene.field_at(0.25), scene.field_at(0.75));
    let bounds = scene.bounds().unwrap();
    assert!(bounds.is_finite() && !bounds.is_empty(), "{bounds:?}");
}
