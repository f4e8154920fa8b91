//! Nothing lost: the real `isotrace` binary, killed with `SIGKILL` at random moments while it
//! writes a mesh, a rendered image and a render checkpoint over good files, leaves each target
//! either byte for byte the file that was there before or a whole new file (read back with the
//! project's own readers), never a partial file under the target's name; at most the killed
//! process's temporary file `.NAME.tmp-PID-N` lies beside it, and the next run removes it.
//!
//! The moments. A calibration run measures each command's duration and, by polling its directory,
//! the intervals during which its temporary files exist (from creation to rename: the writes).
//! Of the kills of each command (seeded, so the same delays every run), half fall uniformly
//! within the whole run and half uniformly within the write intervals (widened by a millisecond on
//! each side), so that some land while bytes are being written: a writer that wrote its target in
//! place would be caught there with a truncated file. The outputs are a few megabytes, so that a
//! write takes milliseconds, not microseconds.

mod common;

use common::text;
use isotrace_geom::atomic_file::is_temporary_of;
use isotrace_geom::test_random::SplitMix;
use isotrace_mesh::Mesh;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Kills per command.
const KILLS: usize = 30;

/// A command under test and the files it writes.
struct Case {
    name: &'static str,
    /// Arguments that write the new files.
    args: Vec<String>,
    /// Arguments that write the different good files the new ones replace.
    old_args: Vec<String>,
    /// The targets, and for each the check that a file is a whole new one of the command.
    targets: Vec<(&'static str, Check)>,
}

/// Whether `bytes` are a whole file as the command writes it (`new` is the calibration run's
/// file): `Err` says what is wrong.
type Check = fn(bytes: &[u8], new: &[u8], path: &Path) -> Result<(), String>;

/// A mesh is whole when it reads back and is the calibration run's mesh (meshing is deterministic).
fn whole_mesh(bytes: &[u8], new: &[u8], path: &Path) -> Result<(), String> {
    let format = isotrace_mesh::Format::from_path(path).map_err(|e| e.to_string())?;
    let mesh = Mesh::from_bytes(bytes, format, path).map_err(|e| e.to_string())?;
    if mesh.triangle_count() == 0 || bytes != new {
        return Err(format!("a mesh of {} triangles that is not the new one", mesh.triangle_count()));
    }
    Ok(())
}

/// An image is whole when it decodes to the full size and is the calibration run's (renders are
/// deterministic).
fn whole_image(bytes: &[u8], new: &[u8], _: &Path) -> Result<(), String> {
    let image = image::load_from_memory(bytes).map_err(|e| e.to_string())?;
    if (image.width(), image.height()) != (WIDTH, HEIGHT) || bytes != new {
        return Err(format!("a {} × {} image that is not the new one", image.width(), image.height()));
    }
    Ok(())
}

/// A checkpoint is whole when it reads back for this render, after any pass (a kill between
/// passes leaves an earlier pass's checkpoint, also whole).
fn whole_checkpoint(bytes: &[u8], _: &[u8], _: &Path) -> Result<(), String> {
    let dir = checkpoint_copies();
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let copy = dir.join("film.ckpt");
    std::fs::write(&copy, bytes).map_err(|e| e.to_string())?;
    let film = isotrace_render::read_checkpoint(&copy, WIDTH, HEIGHT, RENDER_DESCRIPTION).map_err(|e| e.to_string())?;
    if !(1..=SPP).contains(&film.samples) {
        return Err(format!("a checkpoint of {} samples a pixel", film.samples));
    }
    Ok(())
}

/// Where checkpoints are copied to be read back (`read_checkpoint` reads a path).
fn checkpoint_copies() -> PathBuf {
    std::env::temp_dir().join(format!("isotrace-kill-check-{}", std::process::id()))
}

const WIDTH: u32 = 360;
const HEIGHT: u32 = 300;
const SPP: u32 = 3;
/// What the CLI writes into its checkpoints for the render below (`render.rs`'s `description`).
const RENDER_DESCRIPTION: &str = "scene cornell 360x300 spp 3 max-depth Some(8) seed 0 integrator path";

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

fn cases() -> Vec<Case> {
    let render = |seed: &str| {
        let (w, h, spp) = (WIDTH.to_string(), HEIGHT.to_string(), SPP.to_string());
        strings(&[
            "render",
            "cornell",
            "-o",
            "image.png",
            "--width",
            &w,
            "--height",
            &h,
            "--spp",
            &spp,
            "--pass",
            "1",
            "--checkpoint",
            "film.ckpt",
            "--checkpoint-every",
            "0",
            "--seed",
            seed,
            "--threads",
            "2",
            "--quiet",
        ])
    };
    vec![
        Case {
            name: "mesh",
            args: strings(&["mesh", "blob-cluster", "-r", "150", "-o", "blobs.obj", "--quiet"]),
            old_args: strings(&["mesh", "blob-cluster", "-r", "40", "-o", "blobs.obj", "--quiet"]),
            targets: vec![("blobs.obj", whole_mesh)],
        },
        Case {
            name: "render",
            args: render("0"),
            old_args: render("7"),
            targets: vec![("image.png", whole_image), ("film.ckpt", whole_checkpoint)],
        },
    ]
}

fn spawn(args: &[String], dir: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_isotrace"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts")
}

fn run_to_end(args: &[String], dir: &Path) {
    let out = Command::new(env!("CARGO_BIN_EXE_isotrace")).args(args).current_dir(dir).output().unwrap();
    assert!(out.status.success(), "isotrace {}: {}", args.join(" "), text(&out.stderr));
}

/// The names in `dir`.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// The process id in a temporary file's name `.NAME.tmp-PID-N`.
fn owner(name: &str) -> u32 {
    name.split(".tmp-").last().and_then(|rest| rest.split('-').next()).and_then(|pid| pid.parse().ok()).unwrap()
}

/// A calibration run: its duration and the intervals (seconds from the start) during which a
/// temporary file of a target existed, polled every 100 µs.
fn calibrate(case: &Case, dir: &Path) -> (f64, Vec<(f64, f64)>) {
    let start = Instant::now();
    let mut child = spawn(&case.args, dir);
    let done = AtomicBool::new(false);
    let targets: Vec<PathBuf> = case.targets.iter().map(|(t, _)| dir.join(t)).collect();
    let windows = std::thread::scope(|scope| {
        let poller = scope.spawn(|| {
            let (mut windows, mut open) = (Vec::new(), None::<f64>);
            while !done.load(Ordering::Relaxed) {
                let now = start.elapsed().as_secs_f64();
                let writing = std::fs::read_dir(dir)
                    .map(|entries| {
                        entries.flatten().any(|e| targets.iter().any(|t| is_temporary_of(t, &e.file_name())))
                    })
                    .unwrap_or(false);
                match (writing, open) {
                    (true, None) => open = Some(now),
                    (false, Some(from)) => {
                        windows.push((from, now));
                        open = None;
                    }
                    _ => {}
                }
                std::thread::sleep(Duration::from_micros(100));
            }
            windows
        });
        let status = child.wait().unwrap();
        done.store(true, Ordering::Relaxed);
        assert!(status.success(), "the calibration run of {} failed", case.name);
        poller.join().unwrap()
    });
    (start.elapsed().as_secs_f64(), windows)
}

#[test]
fn killed_writers_leave_the_old_file_or_the_whole_new_one() {
    let started = Instant::now();
    let mut random = SplitMix(0x5eed_c0de);
    for case in cases() {
        let dir = common::scratch("kill", case.name);
        // the good files the kills must not damage, and the new files of a whole run
        run_to_end(&case.old_args, &dir);
        let old: Vec<Vec<u8>> = case.targets.iter().map(|(t, _)| std::fs::read(dir.join(t)).unwrap()).collect();
        let (duration, windows) = calibrate(&case, &dir);
        let new: Vec<Vec<u8>> = case.targets.iter().map(|(t, _)| std::fs::read(dir.join(t)).unwrap()).collect();
        for ((target, check), new) in case.targets.iter().zip(&new) {
            check(new, new, &dir.join(target))
                .unwrap_or_else(|e| panic!("{}: the calibration run's {target}: {e}", case.name));
        }
        assert!(old != new, "{}: the old and the new files must differ for the test to tell them apart", case.name);
        assert!(!windows.is_empty(), "{}: no write was seen in {duration:.3} s", case.name);
        let writing: f64 = windows.iter().map(|(a, b)| b - a).sum();

        let (mut kept_old, mut became_new, mut strays, mut finished) = (0, 0, 0, 0);
        let mut killed = Vec::new();
        for kill in 0..KILLS {
            let delay = if kill % 2 == 0 {
                random.unit() * duration
            } else {
                let (from, to) = windows[random.below(windows.len())];
                (from - 1e-3).max(0.0) + random.unit() * (to - from + 2e-3)
            };
            for ((target, _), old) in case.targets.iter().zip(&old) {
                std::fs::write(dir.join(target), old).unwrap();
            }
            let mut child = spawn(&case.args, &dir);
            killed.push(child.id());
            std::thread::sleep(Duration::from_secs_f64(delay));
            if child.try_wait().unwrap().is_some() {
                finished += 1;
            }
            child.kill().unwrap();
            child.wait().unwrap();
            let what = format!("{} killed after {:.1} ms (kill {kill})", case.name, delay * 1e3);
            for ((target, check), (old, new)) in case.targets.iter().zip(old.iter().zip(&new)) {
                let path = dir.join(target);
                let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{what}: {target} is gone: {e}"));
                if bytes == *old {
                    kept_old += 1;
                } else if let Err(e) = check(&bytes, new, &path) {
                    panic!(
                        "{what}: {target} holds {} bytes that are neither the old file nor a whole new one: {e}",
                        bytes.len()
                    );
                } else {
                    became_new += 1;
                }
            }
            // nothing but the targets, and temporaries of killed processes (the next run to write a
            // target removes them; a run killed before it wrote has not)
            for name in names(&dir) {
                if case.targets.iter().any(|(t, _)| *t == name) {
                    continue;
                }
                let ours = case.targets.iter().any(|(t, _)| is_temporary_of(Path::new(t), std::ffi::OsStr::new(&name)));
                assert!(ours, "{what}: a stray file {name}");
                assert!(killed.contains(&owner(&name)), "{what}: {name} is no killed process's");
                strays += usize::from(owner(&name) == *killed.last().unwrap());
            }
        }
        eprintln!(
            "{}: a run takes {:.0} ms, {:.1} ms of it writing; {KILLS} kills: {kept_old} targets kept the old file, \
             {became_new} held the whole new one, {strays} temporaries left mid-write, {finished} runs had ended",
            case.name,
            duration * 1e3,
            writing * 1e3
        );
        assert!(strays > 0, "{}: no kill landed while a file was being written", case.name);
        // a whole run removes the temporaries the killed ones left
        run_to_end(&case.args, &dir);
        let left: Vec<String> = names(&dir).into_iter().filter(|n| n.contains(".tmp-")).collect();
        let alive = |name: &String| Path::new("/proc").join(owner(name).to_string()).exists();
        assert!(left.iter().all(alive), "{}: stale temporaries left after a whole run: {left:?}", case.name);
        std::fs::remove_dir_all(&dir).unwrap();
    }
    let _ = std::fs::remove_dir_all(checkpoint_copies());
    eprintln!("the kill test took {:.1} s", started.elapsed().as_secs_f64());
}
