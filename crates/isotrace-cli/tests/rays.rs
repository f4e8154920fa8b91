//! End-to-end tests of `isotrace rays`: a mesh written by `isotrace mesh` is measured (exit 0, the
//! report's lines); structures not built yet, bad qualities and meshes without triangles are
//! refused with one error line (exit 1).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn isotrace(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_isotrace")).args(args).current_dir(dir).output().expect("the binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("isotrace-rays-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_mesh_is_measured_and_bad_requests_are_refused() {
    let dir = scratch("measure");
    let out = isotrace(&["mesh", "two-metaballs", "-o", "blobs.ply", "-r", "32", "-q"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = isotrace(&["rays", "blobs.ply", "--width", "64", "--incoherent", "5000"], &dir);
    let report = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{report}{}", String::from_utf8_lossy(&out.stderr));
    assert!(report.contains("triangles") && report.contains("built in"), "{report}");
    let primary = report.lines().find(|l| l.trim_start().starts_with("primary")).expect("a primary line");
    assert!(primary.contains("4096 rays") && primary.contains("Mrays/s"), "{primary}");
    // the camera looks at the mesh: some primary rays hit it
    let before = &primary[..primary.find("% hit").expect("a hit fraction")];
    let hit: f64 = before.rsplit(' ').next().unwrap().parse().unwrap();
    assert!(hit > 1.0 && hit < 100.0, "{primary}");
    assert!(report.lines().any(|l| l.trim_start().starts_with("incoherent") && l.contains("5000 rays")), "{report}");

    let out = isotrace(&["rays", "blobs.ply", "--structure", "kdtree"], &dir);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not built yet"));
    let out = isotrace(&["rays", "blobs.ply", "--quality", "best"], &dir);
    assert_eq!(out.status.code(), Some(1));
    std::fs::write(dir.join("empty.obj"), "v 0 0 0\nv 1 0 0\n").unwrap();
    let out = isotrace(&["rays", "empty.obj"], &dir);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("error: ") && err.contains("no triangles"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
