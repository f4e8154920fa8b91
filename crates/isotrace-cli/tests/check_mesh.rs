//! End-to-end tests of `isotrace check-mesh`: meshes written by `isotrace mesh` in every format
//! pass (exit 0) with the right topology; a mesh with a hole, a non-manifold one and an
//! inconsistently oriented one fail (exit 1); unreadable files give one error line (exit 1).

mod common;

use common::{isotrace, text};
use std::path::PathBuf;

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    common::scratch("check-mesh", name)
}

/// The value printed after `key` in a check-mesh report.
fn field<'a>(report: &'a str, key: &str) -> &'a str {
    let line =
        report.lines().find(|l| l.trim_start().starts_with(key)).unwrap_or_else(|| panic!("no {key:?} in {report}"));
    line.trim_start()[key.len()..].trim()
}

/// The unit cube as OBJ text, with some of its 12 triangles changed by `edit`.
fn cube_obj(edit: impl FnOnce(&mut Vec<[u32; 3]>)) -> String {
    let mut triangles = vec![
        [0, 2, 3],
        [0, 3, 1],
        [4, 5, 7],
        [4, 7, 6],
        [0, 1, 5],
        [0, 5, 4],
        [2, 6, 7],
        [2, 7, 3],
        [0, 4, 6],
        [0, 6, 2],
        [1, 3, 7],
        [1, 7, 5],
    ];
    edit(&mut triangles);
    let mut s = String::new();
    for i in 0..8 {
        s += &format!("v {} {} {}\n", i & 1, (i >> 1) & 1, (i >> 2) & 1);
    }
    for t in triangles {
        s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

#[test]
fn meshed_scenes_pass_in_every_format() {
    let dir = scratch("formats");
    for ext in ["glb", "ply", "obj", "stl"] {
        let file = format!("two.{ext}");
        let out = isotrace(&["mesh", "two-metaballs", "-o", &file, "-r", "40", "-q"], &dir);
        assert!(out.status.success(), "{ext}: {}", text(&out.stderr));
        let out = isotrace(&["check-mesh", &file], &dir);
        let report = text(&out.stdout);
        assert_eq!(out.status.code(), Some(0), "{ext}: {report}{}", text(&out.stderr));
        assert_eq!(field(&report, "watertight"), "yes", "{report}");
        assert_eq!(field(&report, "manifold"), "yes", "{report}");
        assert!(field(&report, "orientation").starts_with("outward"), "{report}");
        assert_eq!(field(&report, "boundary edges"), "0");
        assert_eq!(field(&report, "components"), "1");
        assert_eq!(field(&report, "Euler characteristic"), "2");
        assert!(field(&report, "genus").starts_with("0 "), "{report}");
        assert!(field(&report, "volume").parse::<f64>().unwrap() > 0.0);
        assert!(report.contains("result: ok"), "{report}");
        if ext == "stl" {
            assert!(field(&report, "vertices").contains("before welding"), "{report}");
        }
    }
}

#[test]
fn a_torus_has_genus_one() {
    let dir = scratch("torus");
    std::fs::write(
        dir.join("ring.toml"),
        "[mesh]\nresolution = 48\n\n[nodes.ring]\ntype = \"torus\"\nmajor_radius = 1.0\nminor_radius = 0.3\n",
    )
    .unwrap();
    let out = isotrace(&["mesh", "ring.toml", "-o", "ring.glb", "-q"], &dir);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let out = isotrace(&["check-mesh", "ring.glb"], &dir);
    let report = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{report}");
    assert_eq!(field(&report, "Euler characteristic"), "0", "{report}");
    assert!(field(&report, "genus").starts_with("1 "), "{report}");
}

#[test]
fn a_mesh_with_a_hole_fails() {
    let dir = scratch("hole");
    let holed = cube_obj(|t| {
        t.remove(4);
    });
    std::fs::write(dir.join("holed.obj"), holed).unwrap();
    let out = isotrace(&["check-mesh", "holed.obj"], &dir);
    let report = text(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{report}");
    assert_eq!(field(&report, "boundary edges"), "3", "{report}");
    assert_eq!(field(&report, "watertight"), "no");
    assert_eq!(field(&report, "manifold"), "yes", "a surface with boundary is still a manifold");
    assert!(field(&report, "genus").starts_with("undefined"), "{report}");
    assert!(report.contains("result: FAILED (not watertight)"), "{report}");
    assert!(out.stderr.is_empty(), "{}", text(&out.stderr));
}

#[test]
fn flipped_fins_and_inward_meshes() {
    let dir = scratch("flipped");
    std::fs::write(dir.join("flipped.obj"), cube_obj(|t| t[7].swap(0, 1))).unwrap();
    let out = isotrace(&["check-mesh", "flipped.obj"], &dir);
    let report = text(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{report}");
    assert_eq!(field(&report, "inconsistent edges"), "3");
    assert!(field(&report, "orientation").starts_with("inconsistent"), "{report}");
    // a fin: a third triangle on one edge
    std::fs::write(dir.join("fin.obj"), cube_obj(|t| t.push([4, 5, 2]))).unwrap();
    let out = isotrace(&["check-mesh", "fin.obj"], &dir);
    let report = text(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{report}");
    assert_eq!(field(&report, "non-manifold edges"), "1", "{report}");
    assert_eq!(field(&report, "manifold"), "no");
    // turned inside out: closed and consistent, so it passes, but the orientation says inward
    std::fs::write(dir.join("inward.obj"), cube_obj(|t| t.iter_mut().for_each(|t| t.swap(1, 2)))).unwrap();
    let out = isotrace(&["check-mesh", "inward.obj"], &dir);
    let report = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{report}");
    assert!(field(&report, "orientation").starts_with("inward"), "{report}");
    assert_eq!(field(&report, "volume"), "-1.000000");
    // two cubes: two components listed one by one
    let mut two = cube_obj(|_| {});
    for i in 0..8 {
        two += &format!("v {} {} {}\n", 3 + (i & 1), (i >> 1) & 1, (i >> 2) & 1);
    }
    for line in cube_obj(|_| {}).lines().filter(|l| l.starts_with("f ")) {
        let idx: Vec<u32> = line[2..].split(' ').map(|x| x.parse::<u32>().unwrap() + 8).collect();
        two += &format!("f {} {} {}\n", idx[0], idx[1], idx[2]);
    }
    std::fs::write(dir.join("two.obj"), two).unwrap();
    let report = text(&isotrace(&["check-mesh", "two.obj"], &dir).stdout);
    assert_eq!(field(&report, "components"), "2");
    assert_eq!(field(&report, "Euler characteristic"), "4");
    assert!(field(&report, "genus").starts_with("0 "), "{report}");
    assert!(report.contains("component 1"), "{report}");
}

#[test]
fn unreadable_files_give_one_error_line() {
    let dir = scratch("unreadable");
    std::fs::write(dir.join("garbage.ply"), "this is not a ply file\n").unwrap();
    std::fs::write(dir.join("garbage.glb"), "glTF but not really").unwrap();
    std::fs::write(dir.join("mesh.xyz"), "1 2 3\n").unwrap();
    for (file, needle) in [
        ("missing.obj", "missing.obj"),
        ("garbage.ply", "garbage.ply"),
        ("garbage.glb", "garbage.glb"),
        ("mesh.xyz", "xyz"),
    ] {
        let out = isotrace(&["check-mesh", file], &dir);
        assert_eq!(out.status.code(), Some(1), "{file}");
        let err = text(&out.stderr);
        assert!(err.starts_with("error: ") && err.contains(needle), "{file}: {err}");
        assert_eq!(err.lines().count(), 1, "{file}: {err}");
        assert!(out.stdout.is_empty(), "{file}");
    }
    let out = isotrace(&["check-mesh", "--help"], &dir);
    assert!(text(&out.stdout).contains("Exit status: 0 when the mesh is watertight"), "{}", text(&out.stdout));
}
