//! End-to-end tests of `isotrace animate`: the built-in orbiting metaballs (two balls, 120 frames
//! on a 32³ grid) give watertight frames of the expected size, the previews decode to one picture
//! per frame, and mistakes are one clear line that leaves nothing behind.

mod common;

use common::{isotrace, text};
use image::AnimationDecoder;
use isotrace_mesh::Mesh;
use std::path::{Path, PathBuf};

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    common::scratch("animate", name)
}

fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

#[test]
fn orbiting_metaballs_frames_are_watertight_and_of_the_scene_size() {
    let dir = scratch("orbit");
    let out = isotrace(&["animate", "orbiting-metaballs", "-o", "frames"], &dir);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("120 frames") && stdout.contains("32×32×32 cells") && stdout.contains("all watertight"));
    let files = names(&dir.join("frames"));
    assert_eq!(files.len(), 120, "{files:?}");
    assert_eq!((files[0].as_str(), files[119].as_str()), ("frame_0000.ply", "frame_0119.ply"));
    for (frame, name) in files.iter().enumerate() {
        let mesh = Mesh::load(dir.join("frames").join(name)).unwrap();
        let triangles = mesh.triangle_count();
        assert!((3200..=3600).contains(&triangles), "frame {frame}: {triangles} triangles");
        isotrace_mesh::check_closed(&mesh).unwrap_or_else(|e| panic!("frame {frame}: {e}"));
        assert_eq!(mesh.connected_components(), 1, "frame {frame}: the two balls always touch");
        assert!(mesh.volume() > 0.0 && mesh.has_normals(), "frame {frame}");
    }
}

/// (frames, width, height) of a GIF or APNG, decoded with the image crate.
fn decode(path: &Path) -> (usize, u32, u32) {
    let reader = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let frames: Vec<image::Frame> = if path.extension().is_some_and(|e| e == "gif") {
        image::codecs::gif::GifDecoder::new(reader).unwrap().into_frames().collect_frames().unwrap()
    } else {
        image::codecs::png::PngDecoder::new(reader).unwrap().apng().unwrap().into_frames().collect_frames().unwrap()
    };
    let first = frames[0].buffer();
    (frames.len(), first.width(), first.height())
}

#[test]
fn previews_have_one_picture_per_frame() {
    let dir = scratch("preview");
    for (preview, format) in [("orbit.gif", "obj"), ("orbit.png", "stl")] {
        let args = ["animate", "orbiting-metaballs", "-o", "out", "-n", "6", "-d", "4", "--format", format];
        let out = isotrace(&[&args[..], &["--preview", preview, "--preview-size", "48x36", "-q"]].concat(), &dir);
        assert!(out.status.success(), "{}", text(&out.stderr));
        assert!(text(&out.stdout).is_empty(), "quiet");
        assert_eq!(decode(&dir.join(preview)), (6, 48, 36), "{preview}");
        let expected: Vec<String> = (0..6).map(|k| format!("frame_{k:04}.{format}")).collect();
        let files: Vec<String> = names(&dir.join("out")).into_iter().filter(|n| n.ends_with(format)).collect();
        assert_eq!(files, expected);
    }
    // no temporary file is left behind
    assert_eq!(names(&dir), ["orbit.gif", "orbit.png", "out"]);
    // each frame of the GIF shows the metaballs in the middle and background in the corners
    let reader = std::io::BufReader::new(std::fs::File::open(dir.join("orbit.gif")).unwrap());
    for frame in image::codecs::gif::GifDecoder::new(reader).unwrap().into_frames() {
        let picture = frame.unwrap().into_buffer();
        assert_eq!(picture.get_pixel(0, 0).0, [0, 0, 0, 255]);
        assert!(picture.get_pixel(24, 18).0[0] > 60, "{:?}", picture.get_pixel(24, 18));
    }
}

#[test]
fn a_still_scene_is_refused_unless_one_frame_is_asked_for() {
    let dir = scratch("still");
    let out = isotrace(&["animate", "two-metaballs", "-o", "f", "-n", "5"], &dir);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.starts_with("error: two-metaballs is not animated") && err.contains("--frames 1"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!dir.join("f").exists());
    let out = isotrace(&["animate", "two-metaballs", "-o", "f", "-n", "1", "-r", "16", "-q"], &dir);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(names(&dir.join("f")), ["frame_0000.ply"]);
}

#[test]
fn bad_arguments_are_clear_errors() {
    let dir = scratch("bad");
    let out = isotrace(&["animate", "--help"], &dir);
    assert!(out.status.success() && text(&out.stdout).contains("--preview-size"));
    let out = isotrace(&["animate", "orbiting-metaballs", "-o", "f", "--preview", "p.jpg"], &dir);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains(".gif (animated GIF) or .png"), "{}", text(&out.stderr));
    assert!(!dir.join("f").exists());
    for args in [
        vec!["animate", "orbiting-metaballs", "-o", "f", "-r", "16", "-d", "4"],
        vec!["animate", "orbiting-metaballs", "-o", "f", "--preview-size", "0x10"],
        vec!["animate", "orbiting-metaballs", "-o", "f", "-n", "0"],
        vec!["animate", "orbiting-metaballs", "-o", "f", "-d", "12"],
        vec!["animate", "orbiting-metaballs"],
    ] {
        assert_eq!(isotrace(&args, &dir).status.code(), Some(2), "{args:?}");
    }
    std::fs::write(dir.join("bad.toml"), "[nodes.s]\ntype = \"sphere\"\nradius = { keys = [[0, 1], [1, 2]] }\n")
        .unwrap();
    let out = isotrace(&["animate", "bad.toml", "-o", "f"], &dir);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).starts_with("error: bad.toml:3:10: radius cannot be animated"), "{}", text(&out.stderr));
}

#[test]
fn frames_cut_by_the_bounds_are_reported_and_empty_frames_written() {
    let dir = scratch("cut");
    let scene = "[mesh]\nresolution = 16\nbounds = [[-2, -2, -2], [2, 2, 2]]\n\
                 [nodes.b]\ntype = \"blobby\"\n\
                 balls = [{ radius = 2, center = { keys = [[0, [0, 0, 0]], [1, [6, 0, 0]]] } }]\n";
    std::fs::write(dir.join("leaving.toml"), scene).unwrap();
    let out = isotrace(&["animate", "leaving.toml", "-o", "f", "-n", "5"], &dir);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert!(
        stdout.contains("5 frames") && stdout.contains("empty") && stdout.contains("NOT all watertight"),
        "{stdout}"
    );
    assert!(stderr.starts_with("warning: ") && stderr.contains("not watertight"), "{stderr}");
    let last = Mesh::load(dir.join("f/frame_0004.ply")).unwrap();
    assert!(last.is_empty(), "the ball has left the box");
    assert!(Mesh::load(dir.join("f/frame_0000.ply")).unwrap().is_watertight());
}
