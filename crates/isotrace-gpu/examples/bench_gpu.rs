//! `bench_gpu`: the GPU side of the benchmark harness's `gpu:` workloads (`bench/run.py`; the
//! workloads are defined in `bench/README.md`). It times the GPU renderer on whatever adapter
//! wgpu finds (`ISOTRACE_GPU` picks one by a part of its name) and prints one JSON object a
//! command; the harness times the CPU renderer on the same work in the same run.
//!
//! ```sh
//! cargo run --release -p isotrace-gpu --example bench_gpu -- adapter
//! cargo run --release -p isotrace-gpu --example bench_gpu -- render cornell 256 256 64 reps=3
//! cargo run --release -p isotrace-gpu --example bench_gpu -- raycast centers.f64 512 512 hits=hits.f32
//! cargo run --release -p isotrace-gpu --example bench_gpu -- serve   # the harness's way
//! ```
//!
//! - `adapter`: the adapter's report, or `{"error": ..., "no_adapter": true}` where there is none.
//! - `render SCENE WIDTH HEIGHT SPP [max_depth=8] [integrator=path] [reps=3] [image=FILE]
//!   [generic=0]`: the built-in render scene `SCENE` rendered (seed 0) at `WIDTH` × `HEIGHT` with
//!   `SPP` samples a pixel and at most `max_depth` path segments, `reps` times; `image` receives
//!   the image as raw little-endian `f32`, height × width × 3 linear RGB, row 0 at the top (what
//!   `isotrace.render` returns); `generic=1` renders with the generic shader variant instead of
//!   the scene's (what specialization gains).
//! - `raycast CENTERS WIDTH HEIGHT [reps=3] [hits=FILE]`: `trace1001`'s cast: the blobs of
//!   `CENTERS` (raw little-endian `f64`: the common radius, then x, y, z of each centre; the
//!   cubic kernel of strength 1, threshold 0.5) cast with segment tracing from
//!   `workloads.primary_rays(WIDTH, HEIGHT, eye=(0, 0, 3))`, `reps` times; `hits` receives each
//!   ray's hit distance as raw little-endian `f32` (infinite where it missed).
//! - `serve`: prints the `adapter` line, then reads commands from stdin, one a line (the
//!   arguments above, separated by spaces), and answers each with one JSON line, so that the
//!   pipelines are compiled once for every workload of a run.
//!
//! Each timed call is the whole call, as the CPU's `isotrace.render_with_stats` and
//! `isotrace.raycast_with_stats` are timed: the world built (or the field indexed), encoded and
//! uploaded, the work done on the device, the result read back. Before the first timed render of
//! a scene and integrator (and the first raycast), one untimed call compiles the pipeline variant
//! (1 to 40 s on lavapipe the first time, about a second once Mesa has it on disk); its time is
//! `first_call_s`, and `seconds` is the best of the timed calls.

use glam::Vec3;
use isotrace_field::{Blobby, Field, Kernel};
use isotrace_geom::{Point3, Ray};
use isotrace_gpu::{AdapterReport, Gpu};
use isotrace_render::{Counters, Film, Implicit, Integrator, RenderSettings};
use std::io::{BufRead, Write};
use std::sync::atomic::Ordering;
use std::time::Instant;

/// A command's result or its failure, as text.
type Outcome = Result<String, String>;

/// `s` as a JSON string literal.
fn json_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The adapter's report as a JSON object.
fn adapter_json(a: &AdapterReport) -> String {
    format!(
        "{{\"name\":{},\"backend\":{},\"device_type\":{},\"driver\":{}}}",
        json_string(&a.name),
        json_string(&a.backend),
        json_string(&a.device_type),
        json_string(&a.driver)
    )
}

/// `{"error": message}`, marked `no_adapter` when that is why.
fn error_json(message: &str, no_adapter: bool) -> String {
    format!("{{\"error\":{},\"no_adapter\":{no_adapter}}}", json_string(message))
}

/// The seconds as a JSON array.
fn times_json(times: &[f64]) -> String {
    let items: Vec<String> = times.iter().map(|t| format!("{t:.6}")).collect();
    format!("[{}]", items.join(","))
}

/// The `index`th argument parsed as a `T`, or an error naming it.
fn arg<T: std::str::FromStr>(args: &[&str], index: usize, what: &str) -> Result<T, String> {
    let raw = args.get(index).ok_or_else(|| format!("missing {what}"))?;
    raw.parse().map_err(|_| format!("{what} must be a number, got {raw:?}"))
}

/// The `key=value` options after the positional arguments: the value of `key`, if given.
fn option<'a>(args: &[&'a str], key: &str) -> Option<&'a str> {
    args.iter().find_map(|a| a.strip_prefix(key).and_then(|rest| rest.strip_prefix('=')))
}

/// The option `key` parsed as a `T`, `default` when it is not given.
fn option_or<T: std::str::FromStr>(args: &[&str], key: &str, default: T) -> Result<T, String> {
    match option(args, key) {
        None => Ok(default),
        Some(raw) => raw.parse().map_err(|_| format!("{key} must be a number, got {raw:?}")),
    }
}

/// Refuses an argument that is neither one of the `positional` ones nor a known option.
fn known(args: &[&str], positional: usize, keys: &[&str]) -> Result<(), String> {
    for a in &args[positional.min(args.len())..] {
        if !keys.iter().any(|k| a.strip_prefix(k).is_some_and(|rest| rest.starts_with('='))) {
            return Err(format!("unknown option {a:?}; the options are {}", keys.join("=, ") + "="));
        }
    }
    Ok(())
}

/// Writes `values` to `path` as raw little-endian `f32`.
fn write_f32(path: &str, values: impl IntoIterator<Item = f32>) -> Result<(), String> {
    let bytes: Vec<u8> = values.into_iter().flat_map(f32::to_le_bytes).collect();
    std::fs::write(path, bytes).map_err(|e| format!("could not write {path}: {e}"))
}

/// The device with what has been compiled on it so far.
struct Session {
    /// The adapter's device.
    gpu: Gpu,
    /// The (scene, integrator, generic) renders whose pipeline has run once.
    render_warm: std::collections::HashSet<String>,
    /// Whether the raycast pipeline has run once.
    raycast_warm: bool,
}

impl Session {
    /// One render of `scene`: the world built and uploaded, `settings.spp` samples traced, the
    /// film read back; the film and the counts.
    fn render_once(&self, scene: &str, settings: &RenderSettings) -> Result<(Film, Counters), String> {
        let world = isotrace_scene::load_world(scene).map_err(|e| e.to_string())?;
        let on_device = self.gpu.upload(&world).map_err(|e| e.to_string())?;
        let mut film = Film::new(settings.width, settings.height).map_err(|e| e.to_string())?;
        let counters = Counters::default();
        self.gpu
            .render_samples(&on_device, settings, &mut film, settings.spp, Some(&counters))
            .map_err(|e| e.to_string())?;
        Ok((film, counters))
    }

    /// `render SCENE WIDTH HEIGHT SPP [max_depth=8] [integrator=path] [reps=3] [image=FILE] [generic=0]`.
    fn render(&mut self, args: &[&str]) -> Outcome {
        known(args, 4, &["max_depth", "integrator", "reps", "image", "generic"])?;
        let scene = *args.first().ok_or("missing the scene's name")?;
        let name = option(args, "integrator").unwrap_or("path");
        let integrator = Integrator::from_name(name)
            .ok_or_else(|| format!("no integrator {name:?}; there are {}", Integrator::NAMES.join(", ")))?;
        let settings = RenderSettings {
            width: arg(args, 1, "the width")?,
            height: arg(args, 2, "the height")?,
            spp: arg(args, 3, "the samples a pixel")?,
            max_depth: Some(option_or(args, "max_depth", 8)?),
            seed: 0,
            integrator,
        };
        let reps: usize = option_or(args, "reps", 3)?;
        let generic = option_or(args, "generic", 0u32)? != 0;
        self.gpu.set_generic(generic);
        settings.check().map_err(|e| e.to_string())?;
        let mut first_call = 0.0;
        let key = format!("{scene} {name} {generic}");
        if !self.render_warm.contains(&key) {
            let small = RenderSettings { width: 16, height: 16, spp: 1, ..settings };
            let began = Instant::now();
            self.render_once(scene, &small)?;
            first_call = began.elapsed().as_secs_f64();
            self.render_warm.insert(key);
        }
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..reps.max(1) {
            let began = Instant::now();
            let done = self.render_once(scene, &settings)?;
            times.push(began.elapsed().as_secs_f64());
            last = Some(done);
        }
        let (film, counters) = last.ok_or("no render ran")?;
        if let Some(path) = option(args, "image") {
            write_f32(path, film.image())?;
        }
        let best = times.iter().copied().fold(f64::INFINITY, f64::min);
        Ok(format!(
            "{{\"command\":\"render\",\"adapter\":{},\"scene\":{},\"width\":{},\"height\":{},\"spp\":{},\
             \"max_depth\":{},\"integrator\":{},\"samples\":{},\"rays\":{},\"seconds\":{best:.6},\"times\":{},\"first_call_s\":{first_call:.3}}}",
            adapter_json(self.gpu.adapter()),
            json_string(scene),
            settings.width,
            settings.height,
            settings.spp,
            settings.max_depth.unwrap_or(0),
            json_string(name),
            counters.samples.load(Ordering::Relaxed),
            counters.rays.load(Ordering::Relaxed),
            times_json(&times)
        ))
    }

    /// `raycast CENTERS WIDTH HEIGHT [reps=3] [hits=FILE]`.
    fn raycast(&mut self, args: &[&str]) -> Outcome {
        known(args, 3, &["reps", "hits"])?;
        let path = *args.first().ok_or("missing the centres file")?;
        let width: usize = arg(args, 1, "the width")?;
        let height: usize = arg(args, 2, "the height")?;
        let reps: usize = option_or(args, "reps", 3)?;
        let blobby = trace_blobby(path)?;
        let rays = primary_rays(width, height, [0.0, 0.0, 3.0], 0.45);
        // each call indexes the field anew from an unindexed copy, as isotrace.raycast does
        let cast = |rays: &[Ray]| -> Result<isotrace_gpu::GpuHits, String> {
            let implicit = Implicit::new(Field::Blobby(blobby.clone())).map_err(|e| e.to_string())?;
            self.gpu.raycast(&implicit, rays).map_err(|e| e.to_string())
        };
        let mut first_call = 0.0;
        if !self.raycast_warm {
            let began = Instant::now();
            cast(&rays[..rays.len().min(64)])?;
            first_call = began.elapsed().as_secs_f64();
        }
        self.raycast_warm = true;
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..reps.max(1) {
            let began = Instant::now();
            let hits = cast(&rays)?;
            times.push(began.elapsed().as_secs_f64());
            last = Some(hits);
        }
        let hits = last.ok_or("no cast ran")?;
        if let Some(out) = option(args, "hits") {
            write_f32(out, hits.t.iter().map(|&t| t as f32))?;
        }
        let n = rays.len().max(1) as f64;
        let hit = hits.t.iter().filter(|t| t.is_finite()).count() as f64 / n;
        let steps = hits.costs.iter().map(|c| f64::from(c.steps)).sum::<f64>() / n;
        let evaluations = hits.costs.iter().map(|c| f64::from(c.evaluations)).sum::<f64>() / n;
        let best = times.iter().copied().fold(f64::INFINITY, f64::min);
        Ok(format!(
            "{{\"command\":\"raycast\",\"adapter\":{},\"width\":{width},\"height\":{height},\"rays\":{},\"balls\":{},\
             \"seconds\":{best:.6},\"times\":{},\"hit_fraction\":{hit:.6},\"steps_mean\":{steps:.4},\
             \"evaluations_mean\":{evaluations:.4},\"first_call_s\":{first_call:.3}}}",
            adapter_json(self.gpu.adapter()),
            rays.len(),
            blobby.primitives().len(),
            times_json(&times)
        ))
    }

    /// Runs one command line.
    fn run(&mut self, words: &[&str]) -> Outcome {
        match words.split_first() {
            Some((&"adapter", _)) => Ok(format!("{{\"adapter\":{}}}", adapter_json(self.gpu.adapter()))),
            Some((&"render", rest)) => self.render(rest),
            Some((&"raycast", rest)) => self.raycast(rest),
            Some((other, _)) => Err(format!("unknown command {other:?}: adapter, render, raycast or serve")),
            None => Err("no command: adapter, render, raycast or serve".into()),
        }
    }
}

/// `trace1001`'s field from a centres file: the cubic kernel of strength 1 at each centre with
/// the file's common radius, threshold 0.5 (`isotrace.Blobby(kernel="cubic", threshold=0.5)`).
fn trace_blobby(path: &str) -> Result<Blobby, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("could not read {path}: {e}"))?;
    if bytes.len() < 8 || bytes.len() % 8 != 0 || (bytes.len() / 8 - 1) % 3 != 0 {
        return Err(format!("{path} is not a radius and x, y, z triples of little-endian f64"));
    }
    let values: Vec<f64> =
        bytes.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().expect("chunks of 8"))).collect();
    let mut blobby = Blobby::new(0.5);
    for c in values[1..].chunks_exact(3) {
        blobby.add_ball(Point3::new(c[0], c[1], c[2]), values[0], 1.0, Kernel::Cubic);
    }
    Ok(blobby)
}

/// `workloads.primary_rays`: a pinhole camera at `eye` looking down −z, `tan_half` the tangent
/// of the half field of view on both axes, one unit ray through each pixel centre, row by row
/// (computed in `f64` and rounded to `f32`, as numpy does there).
fn primary_rays(width: usize, height: usize, eye: [f32; 3], tan_half: f64) -> Vec<Ray> {
    let origin = Vec3::from_array(eye);
    let mut rays = Vec::with_capacity(width * height);
    for row in 0..height {
        let y = (row as f64 + 0.5) / height as f64 * 2.0 - 1.0;
        for col in 0..width {
            let x = (col as f64 + 0.5) / width as f64 * 2.0 - 1.0;
            let d = [x * tan_half, y * tan_half, -1.0];
            let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let dir = Vec3::new((d[0] / norm) as f32, (d[1] / norm) as f32, (d[2] / norm) as f32);
            rays.push(Ray::new(origin, dir));
        }
    }
    rays
}

/// Runs the command of the arguments, or serves commands from stdin.
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let words: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut session = match Gpu::new() {
        Ok(gpu) => Session { gpu, render_warm: Default::default(), raycast_warm: false },
        Err(e) => {
            // no adapter is an answer, not a failure: the harness skips its GPU workloads
            let no_adapter = matches!(e, isotrace_gpu::GpuError::NoAdapter(_));
            println!("{}", error_json(&e.to_string(), no_adapter));
            std::process::exit(if no_adapter && matches!(words.first(), Some(&"adapter" | &"serve")) { 0 } else { 1 });
        }
    };
    if words.first() != Some(&"serve") {
        match session.run(&words) {
            Ok(line) => println!("{line}"),
            Err(e) => {
                println!("{}", error_json(&e, false));
                std::process::exit(1);
            }
        }
        return;
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let answer = |out: &mut std::io::StdoutLock<'_>, line: String| {
        // the harness reads a line at a time: flush each
        let _ = writeln!(out, "{line}").and_then(|()| out.flush());
    };
    answer(&mut out, format!("{{\"adapter\":{}}}", adapter_json(session.gpu.adapter())));
    for line in std::io::stdin().lock().lines() {
        let Ok(line) = line else { break };
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.is_empty() {
            continue;
        }
        let reply = session.run(&words).unwrap_or_else(|e| error_json(&e, false));
        answer(&mut out, reply);
    }
}
