//! End-to-end tests of `isotrace render`: PNG and EXR out, a time-limited run checkpointed and
//! resumed to the image of an uninterrupted one, and bad arguments refused with one line.

mod common;

use common::{isotrace, text};
use std::path::PathBuf;

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    common::scratch("render", name)
}

#[test]
fn renders_the_cornell_box_to_png_and_exr() {
    let dir = scratch("formats");
    for name in ["c.png", "c.exr"] {
        let out = isotrace(
            &["render", "cornell", "-o", name, "--width", "40", "--height", "30", "--spp", "4", "--quiet"],
            &dir,
        );
        assert!(out.status.success(), "{}", text(&out.stderr));
        assert!(text(&out.stdout).contains("4 of 4 samples"), "{}", text(&out.stdout));
        let image = image::open(dir.join(name)).unwrap();
        assert_eq!((image.width(), image.height()), (40, 30));
    }
    let names: Vec<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    assert!(names.iter().all(|n| !n.contains(".tmp-")), "{names:?}");
}

#[test]
fn a_time_limited_render_resumes_to_the_uninterrupted_image() {
    let dir = scratch("resume");
    let common = ["render", "cornell", "--width", "32", "--height", "32", "--spp", "24", "--pass", "2", "--quiet"];
    let run = |extra: &[&str]| {
        let args: Vec<&str> = common.iter().chain(extra).copied().collect();
        let out = isotrace(&args, &dir);
        assert!(out.status.success(), "{}", text(&out.stderr));
        text(&out.stdout)
    };
    run(&["-o", "whole.exr"]);
    // a limit of zero seconds stops after the first pass (two samples), each run on its own thread count
    let first = run(&["-o", "part.exr", "--time-limit", "0", "--checkpoint", "film.ckpt"]);
    assert!(first.contains("2 of 24 samples") && first.contains("time limit"), "{first}");
    let second =
        run(&["-o", "part.exr", "--checkpoint", "film.ckpt", "--resume", "--time-limit", "0", "--threads", "1"]);
    assert!(second.contains("4 of 24 samples"), "{second}");
    let last = run(&["-o", "part.exr", "--checkpoint", "film.ckpt", "--resume", "--threads", "2"]);
    assert!(last.contains("24 of 24 samples"), "{last}");
    let (a, b) = (
        image::open(dir.join("whole.exr")).unwrap().to_rgb32f(),
        image::open(dir.join("part.exr")).unwrap().to_rgb32f(),
    );
    assert_eq!(a.as_raw(), b.as_raw());
    // a checkpoint of another render is refused
    let out = isotrace(
        &[
            "render",
            "cornell",
            "--width",
            "32",
            "--height",
            "32",
            "--spp",
            "24",
            "--seed",
            "1",
            "--checkpoint",
            "film.ckpt",
            "--resume",
            "-o",
            "x.png",
        ],
        &dir,
    );
    assert!(!out.status.success() && text(&out.stderr).contains("another render"), "{}", text(&out.stderr));
}

#[test]
fn renders_a_scene_file_with_a_render_section_and_refuses_a_bad_one_with_its_position() {
    let dir = scratch("file");
    let good = "[nodes.ball]\ntype = \"sphere\"\nradius = 1\n\n[render]\ncamera = { eye = [0, 0, 5], target = [0, 0, 0] }\n\n[[render.objects]]\nshape = \"field\"\n\n[[render.objects]]\nshape = \"sphere\"\ncenter = [0, 4, 4]\nradius = 0.5\nemission = [20, 20, 20]\n";
    std::fs::write(dir.join("ball.toml"), good).unwrap();
    let out = isotrace(
        &["render", "ball.toml", "-o", "ball.png", "--width", "24", "--height", "24", "--spp", "2", "--quiet"],
        &dir,
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let image = image::open(dir.join("ball.png")).unwrap().to_rgb8();
    // the lit ball fills the middle (its upper half faces the light); the corner sees nothing
    let lit: u32 =
        (6..12).flat_map(|y| (8..16).map(move |x| (x, y))).map(|(x, y)| u32::from(image.get_pixel(x, y)[0])).sum();
    assert!(lit > 0 && image.get_pixel(0, 23)[0] == 0, "{lit}");
    let bad = good.replace("radius = 0.5", "radius = -0.5").replace("shape = \"field\"", "shape = \"feild\"");
    std::fs::write(dir.join("bad.toml"), &bad).unwrap();
    let out = isotrace(&["render", "bad.toml", "-o", "bad.png", "--quiet"], &dir);
    let err = text(&out.stderr);
    assert!(!out.status.success() && err.contains("bad.toml:9:") && err.contains("did you mean \"field\""), "{err}");
    assert!(!dir.join("bad.png").exists());
}

#[test]
fn bad_arguments_give_one_line() {
    let dir = scratch("bad");
    for (args, message) in [
        (vec!["render", "nowhere"], "no built-in render scene"),
        (vec!["render", concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/csg-part.toml")], "no [render] section"),
        (vec!["render", "--spp", "0"], "at least 1"),
        (vec!["render", "--max-depth", "0"], "--max-depth"),
        (vec!["render", "--width", "100000", "--height", "100000"], "pixels"),
        (vec!["render", "-o", "out.bmp"], ".png or an .exr"),
        (vec!["render", "--integrator", "magic"], "no integrator"),
    ] {
        let out = isotrace(&args, &dir);
        let err = text(&out.stderr);
        assert!(!out.status.success() && err.contains(message) && err.lines().count() == 1, "{args:?}: {err}");
    }
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
}

/// Whether `isotrace devices` finds an adapter; without one the GPU tests skip with a message,
/// except under `CI=true`, where they fail.
fn has_gpu(dir: &std::path::Path) -> bool {
    let out = isotrace(&["devices"], dir);
    if out.status.success() {
        return true;
    }
    assert!(std::env::var("CI").as_deref() != Ok("true"), "CI=true and no GPU: {}", text(&out.stderr));
    eprintln!("SKIPPED: no GPU adapter: {}", text(&out.stderr));
    false
}

#[test]
fn the_gpu_renders_resumes_to_its_uninterrupted_image_and_refuses_a_cpu_checkpoint() {
    let dir = scratch("gpu");
    if !has_gpu(&dir) {
        return;
    }
    let common = ["render", "cornell-blobs", "--width", "16", "--height", "16", "--spp", "8", "--pass", "4", "--quiet"];
    let run = |extra: &[&str]| {
        let args: Vec<&str> = common.iter().chain(extra).copied().collect();
        isotrace(&args, &dir)
    };
    let ok = |out: std::process::Output| {
        assert!(out.status.success(), "{}", text(&out.stderr));
        text(&out.stdout)
    };
    ok(run(&["--device", "gpu", "-o", "whole.exr"]));
    let first = ok(run(&["--device", "gpu", "-o", "part.exr", "--time-limit", "0", "--checkpoint", "g.ckpt"]));
    assert!(first.contains("4 of 8 samples") && first.contains("time limit"), "{first}");
    // a GPU checkpoint does not continue on the CPU
    let refused = run(&["--device", "cpu", "-o", "cpu.exr", "--checkpoint", "g.ckpt", "--resume"]);
    assert!(!refused.status.success());
    let last = ok(run(&["--device", "gpu", "-o", "part.exr", "--checkpoint", "g.ckpt", "--resume"]));
    assert!(last.contains("8 of 8 samples"), "{last}");
    let (a, b) = (
        image::open(dir.join("whole.exr")).unwrap().to_rgb32f(),
        image::open(dir.join("part.exr")).unwrap().to_rgb32f(),
    );
    assert_eq!(a.as_raw(), b.as_raw());
}

#[test]
fn a_device_that_is_not_one_is_refused() {
    let dir = scratch("device");
    let out = isotrace(&["render", "cornell", "--device", "tpu", "-o", "x.png"], &dir);
    assert!(!out.status.success());
    assert!(text(&out.stderr).contains("--device must be cpu, gpu or auto"), "{}", text(&out.stderr));
}
