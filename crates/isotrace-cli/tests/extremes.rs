//! Scene files with extreme numbers through the command line: a unit-size scene translated a
//! million units from the origin is refused by `isotrace mesh` (its `f32` mesh positions could not
//! resolve the cells) and by `isotrace render` (single precision could not render it), each with
//! one line naming the numbers; the same scene scaled by 1000 there meshes to the unit scene's
//! mesh, mapped.

mod common;

use common::{isotrace, text};
use glam::DVec3;
use isotrace_mesh::Mesh;

/// The scene with its blobby node scaled by `scale` and translated by `translate`.
fn scene(scale: f64, translate: [f64; 3]) -> String {
    format!(
        r#"[mesh]
resolution = 40

[nodes.blobs]
type = "blobby"
kernel = "soft"
threshold = 0.5
scale = {scale:?}
translate = [{:?}, {:?}, {:?}]
balls = [
    {{ center = [-0.45, 0.05, 0], radius = 0.9, strength = 1 }},
    {{ center = [0.35, -0.1, 0.12], radius = 0.8, strength = 1 }},
    {{ center = [1.45, 0.7, 0.6], radius = 0.6, strength = 1 }},
]

[render]
camera = {{ eye = [{:?}, {:?}, {:?}], target = [{:?}, {:?}, {:?}], fov = 40 }}

[[render.objects]]
shape = "field"
"#,
        translate[0],
        translate[1],
        translate[2],
        translate[0],
        translate[1] + 1.5 * scale,
        translate[2] + 4.0 * scale,
        translate[0],
        translate[1],
        translate[2],
    )
}

const FAR: [f64; 3] = [1e6, -1e6, 5e5];

#[test]
fn a_unit_scene_a_million_units_out_is_refused_with_the_numbers() {
    let dir = common::scratch("extremes", "refused");
    std::fs::write(dir.join("far.toml"), scene(1.0, FAR)).unwrap();
    let out = isotrace(&["mesh", "far.toml", "-o", "far.ply", "--quiet"], &dir);
    let e = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{e}");
    assert!(e.starts_with("error: the grid's cells") && e.lines().count() == 1, "{e}");
    assert!(e.contains("f32") && e.contains("0.0625") && e.contains("nearer the origin"), "{e}");
    assert!(!dir.join("far.ply").exists());
    let out = isotrace(&["render", "far.toml", "-o", "far.png", "--width", "8", "--height", "8", "--quiet"], &dir);
    let e = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{e}");
    assert!(e.contains("precision: the scene is") && e.contains("nearer the origin"), "{e}");
    assert!(!dir.join("far.png").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_scene_scaled_to_fit_f32_a_million_units_out_meshes_as_at_unit_scale() {
    let dir = common::scratch("extremes", "meshed");
    std::fs::write(dir.join("unit.toml"), scene(1.0, [0.0; 3])).unwrap();
    std::fs::write(dir.join("far.toml"), scene(1e3, FAR)).unwrap();
    for name in ["unit", "far"] {
        let out = isotrace(&["mesh", &format!("{name}.toml"), "-o", &format!("{name}.ply"), "--quiet"], &dir);
        assert!(out.status.success(), "{name}: {}", text(&out.stderr));
        let out = isotrace(&["check-mesh", &format!("{name}.ply")], &dir);
        assert!(out.status.success(), "{name}: {}", text(&out.stdout));
    }
    let (unit, far) = (Mesh::load(dir.join("unit.ply")).unwrap(), Mesh::load(dir.join("far.ply")).unwrap());
    assert!(unit.triangle_count() > 500);
    assert_eq!(far.triangles, unit.triangles);
    // each position is rounded to f32 (half a step: 1/32 at 1e6, 1/1000 of that mapped back), and
    // the meshing boxes agree to rounding (the bounds are refined by scale-free interval tests)
    let offset = DVec3::from_array(FAR);
    let worst = far
        .positions
        .iter()
        .zip(&unit.positions)
        .map(|(a, b)| ((a.as_dvec3() - offset) / 1e3 - b.as_dvec3()).abs().max_element())
        .fold(0.0, f64::max);
    assert!(worst < 1e-4, "a vertex lies {worst} from the unit mesh's");
    std::fs::remove_dir_all(&dir).unwrap();
}
