//! End-to-end tests of the `isotrace` binary: every command runs, errors are one clear line with
//! a failing exit status, and nothing half-written is left behind.

mod common;

use common::{isotrace, text};
use std::path::{Path, PathBuf};

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    common::scratch("cli", name)
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn help_for_every_command() {
    let dir = scratch("help");
    for command in [
        vec!["--help"],
        vec!["mesh", "--help"],
        vec!["scenes", "--help"],
        vec!["check", "--help"],
        vec!["plot-kernels", "--help"],
    ] {
        let out = isotrace(&command, &dir);
        assert!(out.status.success(), "{command:?}");
        assert!(text(&out.stdout).contains("Usage"), "{command:?}");
    }
}

#[test]
fn mesh_the_default_scene() {
    let dir = scratch("default");
    let out = isotrace(&["mesh", "--resolution", "48"], &dir);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("watertight") && !stdout.contains("NOT"), "{stdout}");
    let ply = std::fs::read(dir.join("blob-cluster.ply")).unwrap();
    assert!(ply.starts_with(b"ply\nformat binary_little_endian 1.0\n"));
    // no temporary file left behind
    let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn mesh_every_format_and_a_scene_file() {
    let dir = scratch("formats");
    let scene = repo().join("scenes/csg-part.toml");
    for ext in ["ply", "obj", "stl"] {
        let output = format!("part.{ext}");
        let out = isotrace(&["mesh", scene.to_str().unwrap(), "-o", &output, "-r", "40", "-q"], &dir);
        assert!(out.status.success(), "{ext}: {}", text(&out.stderr));
        assert!(std::fs::metadata(dir.join(&output)).unwrap().len() > 1000);
    }
    let out = isotrace(&["mesh", "two-metaballs", "-o", "x.xyz"], &dir);
    assert!(!out.status.success());
    assert!(text(&out.stderr).contains("xyz"), "{}", text(&out.stderr));
    assert!(!dir.join("x.xyz").exists());
}

#[test]
fn bad_scenes_give_one_positioned_line() {
    let dir = scratch("bad");
    std::fs::write(dir.join("bad.toml"), "[nodes.a]\ntype = \"sphere\"\nradius = nan\n").unwrap();
    for command in [["check", "bad.toml"], ["mesh", "bad.toml"]] {
        let out = isotrace(&command, &dir);
        assert_eq!(out.status.code(), Some(1));
        let err = text(&out.stderr);
        assert!(err.starts_with("error: bad.toml:3:10: "), "{err}");
        assert!(err.contains("finite"), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    assert!(!dir.join("a.ply").exists());
    let out = isotrace(&["check", "no-such-scene"], &dir);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("built-in"));
    let out = isotrace(&["mesh", "--resolution", "0"], &dir);
    assert_eq!(out.status.code(), Some(2));
    let out = isotrace(&["mesh", "--bounds", "1,1,1,0,0,0"], &dir);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("--bounds"));
}

/// The two scene files that once brought `isotrace check` down: 50,000 nested unions (a stack
/// overflow) and forty unions each using the one before twice (2⁴⁰ copies, an allocation failure).
#[test]
fn the_scenes_that_once_crashed_give_one_positioned_line() {
    let dir = scratch("crash-files");
    let mut deep = String::from("[nodes.ball]\ntype = \"sphere\"\nradius = 1\n");
    for i in 0..50_000 {
        let next = if i == 49_999 { "ball".to_string() } else { format!("u{}", i + 1) };
        deep += &format!("[nodes.u{i}]\ntype = \"union\"\nof = [\"{next}\", \"ball\"]\n");
    }
    std::fs::write(dir.join("deep.toml"), deep).unwrap();
    let mut double = String::from("[nodes.x0]\ntype = \"sphere\"\nradius = 1\n");
    for i in 1..=40 {
        double += &format!("[nodes.x{i}]\ntype = \"union\"\nof = [\"x{}\", \"x{}\"]\n", i - 1, i - 1);
    }
    std::fs::write(dir.join("double.toml"), double).unwrap();
    for (file, expected) in [
        ("deep.toml", "error: deep.toml:147004:1: node \"u49000\" nests 1001 levels deep"),
        ("double.toml", "error: double.toml:40:1: node \"x13\" has 16383 nodes once each node it shares"),
    ] {
        for command in ["check", "mesh"] {
            let out = isotrace(&[command, file], &dir);
            assert_eq!(out.status.code(), Some(1), "{command} {file}");
            let err = text(&out.stderr);
            assert!(err.starts_with(expected), "{command} {file}: {err}");
            assert_eq!(err.lines().count(), 1, "{err}");
        }
    }
}

#[test]
fn empty_region_is_an_error_not_an_empty_file() {
    let dir = scratch("empty");
    let out = isotrace(&["mesh", "two-metaballs", "--bounds", "10,10,10,11,11,11", "-r", "8"], &dir);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("no triangles"), "{}", text(&out.stderr));
    assert!(!dir.join("two-metaballs.ply").exists());
}

#[test]
fn scenes_and_check() {
    let dir = scratch("scenes");
    let out = isotrace(&["scenes"], &dir);
    let listing = text(&out.stdout);
    for name in ["two-metaballs", "blob-cluster", "csg-part"] {
        assert!(listing.contains(name), "{listing}");
    }
    let out = isotrace(&["check", "csg-part"], &dir);
    assert!(out.status.success());
    assert!(text(&out.stdout).contains("bounds"));
}

#[test]
fn plot_kernels_writes_a_png() {
    let dir = scratch("plot");
    let out = isotrace(&["plot-kernels", "-o", "k.png", "--width", "400", "--height", "300"], &dir);
    if !out.status.success() && text(&out.stderr).contains("no TrueType font") {
        eprintln!("SKIPPED plot_kernels_writes_a_png: no TrueType font on this machine");
        return;
    }
    assert!(out.status.success(), "{}", text(&out.stderr));
    let png = std::fs::read(dir.join("k.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"));
    let out = isotrace(&["plot-kernels", "-o", "k.jpg"], &dir);
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn mesh_with_every_method_by_name() {
    let dir = scratch("methods");
    for method in isotrace_polygonize::Method::ALL {
        let name = method.name();
        let output = format!("{name}.ply");
        let out = isotrace(&["mesh", "two-metaballs", "--method", name, "--depth", "5", "-o", &output], &dir);
        assert!(out.status.success(), "{name}: {}", text(&out.stderr));
        let stdout = text(&out.stdout);
        assert!(
            stdout.contains(&format!("({name})")) && stdout.contains("watertight") && !stdout.contains("NOT"),
            "{stdout}"
        );
        assert!(std::fs::metadata(dir.join(&output)).unwrap().len() > 1000);
    }
    let out = isotrace(&["mesh", "two-metaballs", "--method", "marching-squares"], &dir);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    for method in isotrace_polygonize::Method::ALL {
        assert!(err.contains(method.name()), "{err}");
    }
}

#[test]
fn depth_is_a_power_of_two_resolution_and_excludes_it() {
    let dir = scratch("depth");
    let a = isotrace(&["mesh", "two-metaballs", "--depth", "5", "-o", "a.ply", "-q"], &dir);
    let b = isotrace(&["mesh", "two-metaballs", "--resolution", "32", "-o", "b.ply", "-q"], &dir);
    assert!(a.status.success() && b.status.success(), "{}", text(&a.stderr));
    assert_eq!(std::fs::read(dir.join("a.ply")).unwrap(), std::fs::read(dir.join("b.ply")).unwrap());
    let out = isotrace(&["mesh", "two-metaballs", "--depth", "5", "--resolution", "32"], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("cannot be used with"), "{}", text(&out.stderr));
    let out = isotrace(&["mesh", "two-metaballs", "--depth", "12"], &dir);
    assert_eq!(out.status.code(), Some(2));
}

/// The README's Rust quick start is `examples/readme.rs` (which the build compiles), line for line.
#[test]
fn the_readme_rust_example_is_the_compiled_example() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("../../README.md")).unwrap();
    let start = readme.find("```rust\n").expect("the README has a Rust example") + "```rust\n".len();
    let block = &readme[start..start + readme[start..].find("```").unwrap()];
    let example = std::fs::read_to_string(root.join("examples/readme.rs")).unwrap();
    let code: String = example.lines().filter(|l| !l.starts_with("//!")).map(|l| format!("{l}\n")).collect();
    assert_eq!(code, block, "README.md's Rust example and crates/isotrace-cli/examples/readme.rs differ");
}
