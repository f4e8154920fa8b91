//! End-to-end tests of `isotrace rays`: a mesh written by `isotrace mesh` is measured (exit 0, the
//! report's lines); unknown structures, bad qualities and meshes without triangles are refused
//! with one error line (exit 1). `isotrace heatmap` writes a PNG of the traversal cost.

mod common;

use common::isotrace;
use std::path::PathBuf;

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    common::scratch("rays", name)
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

    let out = isotrace(&["rays", "blobs.ply", "--structure", "octree"], &dir);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown structure"));
    // every structure in one run: one report line each
    let out = isotrace(&["rays", "blobs.ply", "--structure", "all", "--width", "16", "--incoherent", "500"], &dir);
    let report = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{report}{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(report.matches("built in").count(), isotrace_accel::StructureKind::NAMES.len(), "{report}");
    let out = isotrace(&["rays", "blobs.ply", "--quality", "best"], &dir);
    assert_eq!(out.status.code(), Some(1));
    std::fs::write(dir.join("empty.obj"), "v 0 0 0\nv 1 0 0\n").unwrap();
    let out = isotrace(&["rays", "empty.obj"], &dir);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("error: ") && err.contains("no triangles"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_heatmap_is_written_whole_and_bad_requests_leave_nothing() {
    let dir = scratch("heatmap");
    let out = isotrace(&["mesh", "two-metaballs", "-o", "blobs.ply", "-r", "24", "-q"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for structure in isotrace_accel::StructureKind::NAMES {
        let out = isotrace(
            &["heatmap", "blobs.ply", "-o", "cost.png", "--structure", structure, "--width", "40", "--height", "30"],
            &dir,
        );
        assert!(out.status.success(), "{structure}: {}", String::from_utf8_lossy(&out.stderr));
        let picture = image::open(dir.join("cost.png")).unwrap().to_rgb8();
        assert_eq!(picture.dimensions(), (40, 30));
        // the mesh costs more than the empty background around it
        let corner = picture.get_pixel(0, 0).0;
        let center = picture.get_pixel(20, 15).0;
        let luma = |c: [u8; 3]| u32::from(c[0]) + u32::from(c[1]) + u32::from(c[2]);
        assert!(luma(center) > luma(corner), "{structure}: center {center:?} corner {corner:?}");
    }
    // a camera of one's own: the mesh is in front of it
    let out = isotrace(
        &[
            "heatmap",
            "blobs.ply",
            "-o",
            "inside.png",
            "--eye=0,0,6",
            "--target=0,0,0",
            "--fov",
            "50",
            "--width",
            "20",
            "--height",
            "20",
        ],
        &dir,
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(image::open(dir.join("inside.png")).unwrap().to_rgb8().dimensions(), (20, 20));
    for bad in [
        vec!["--metric", "time"],
        vec!["--width", "0"],
        vec!["--structure", "octree"],
        vec!["--eye=0,0,6"],
        vec!["--eye=0,0,6", "--target=0,0,6"],
        vec!["--eye=0,0,6", "--target=0,0,0", "--fov", "180"],
        vec!["--eye=0,nan,6", "--target=0,0,0"],
    ] {
        let mut args = vec!["heatmap", "blobs.ply", "-o", "bad.png"];
        args.extend(bad.iter());
        let out = isotrace(&args, &dir);
        // 1 for a refused request, 2 for arguments clap itself rejects; an error line either way
        assert!(matches!(out.status.code(), Some(1 | 2)), "{bad:?}: {:?}", out.status);
        assert!(String::from_utf8_lossy(&out.stderr).contains("error"), "{bad:?}");
    }
    let out = isotrace(&["heatmap", "blobs.ply", "-o", "cost.jpg"], &dir);
    assert_eq!(out.status.code(), Some(1));
    let left: Vec<_> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(left.iter().all(|n| !n.starts_with('.') && n != "bad.png"), "{left:?}");
    assert!(left.contains(&"inside.png".to_owned()));
    let _ = std::fs::remove_dir_all(&dir);
}
