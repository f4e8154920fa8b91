//! `isotrace animate`: mesh every frame of an animated scene, write the meshes as
//! `DIR/frame_0000.ply`, ... (each atomically, as [`isotrace_mesh::Mesh::save`] does), and
//! optionally an animated preview of them, shaded by the software rasterizer with one fixed camera.

use crate::preview::{PreviewEncoder, PreviewFormat};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use isotrace_geom::Aabb;
use isotrace_geom::atomic_file::AtomicFile;
use isotrace_polygonize::{GridSpec, MeshOptions, Method};
use isotrace_raster::{Camera, Lighting, Rasterizer};
use isotrace_scene::{MAX_FRAMES, MAX_RESOLUTION, Scene};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The deepest octree `--depth` accepts: 2^11 = 2048 = [`MAX_RESOLUTION`] cells a side.
const MAX_DEPTH: u32 = 11;
/// The preview camera's vertical field of view, in degrees.
const PREVIEW_FOV_DEGREES: f32 = 35.0;
/// Samples along each axis of a preview pixel (antialiasing).
const PREVIEW_SUPERSAMPLING: u32 = 2;
/// Octree depth of the per-frame surface boxes the preview camera frames.
const FRAMING_DEPTH: u32 = 5;

/// Arguments of `isotrace animate`.
#[derive(Args, Debug)]
pub struct AnimateArgs {
    /// An animated scene file (TOML) or built-in scene name, e.g. `orbiting-metaballs`.
    pub scene: String,
    /// The folder to write the frames into (created when missing): DIR/frame_0000.ply, ...
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// The number of frames (default: the scene's `[animation] frames`).
    #[arg(short = 'n', long, value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_FRAMES)))]
    pub frames: Option<u32>,
    /// Cells along the longest axis of the bounds (default: the scene's `[mesh] resolution`).
    #[arg(short, long, conflicts_with = "depth",
          value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_RESOLUTION)))]
    pub resolution: Option<u32>,
    /// Octree depth D: 2^D finest cells along the longest axis. Meshed by marching cubes at
    /// resolution 2^D, which has the same cells.
    #[arg(short, long, value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_DEPTH)))]
    pub depth: Option<u32>,
    /// The frames' mesh format.
    #[arg(long, default_value = "ply", value_parser = ["ply", "obj", "stl"])]
    pub format: String,
    /// Also write an animated preview of the shaded meshes: FILE.gif (GIF) or FILE.png (APNG).
    #[arg(long, value_name = "FILE")]
    pub preview: Option<PathBuf>,
    /// The preview's size in pixels.
    #[arg(long, default_value = "320x240", value_parser = parse_size, value_name = "WxH")]
    pub preview_size: (u32, u32),
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Parses `WxH`, e.g. `320x240`.
fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected WIDTHxHEIGHT in pixels, e.g. 320x240, got {text:?}");
    let (w, h) = text.split_once(['x', 'X', '×']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
    let max = u32::from(u16::MAX).min(isotrace_raster::MAX_SIZE);
    if !(1..=max).contains(&w) || !(1..=max).contains(&h) {
        return Err(format!("the preview must be 1 to {max} pixels on each side, got {w}x{h}"));
    }
    Ok((w, h))
}

/// `frame_0000.ply`: frame numbers padded to 4 digits, or more when there are more frames.
fn frame_name(frame: u32, frames: u32, extension: &str) -> String {
    let digits = (frames.saturating_sub(1).checked_ilog10().unwrap_or(0) + 1).max(4) as usize;
    format!("frame_{frame:0digits$}.{extension}")
}

/// The box the preview camera frames: the surface's boxes over every frame, inside the grid.
fn framing_box(scene: &Scene, frames: u32, grid: &Aabb) -> Aabb {
    let mut field = scene.field.clone();
    let mut union = Aabb::EMPTY;
    for frame in 0..frames {
        scene.update_field(scene.frame_time(frame, frames), &mut field);
        if let Some(b) = field.surface_bounds(FRAMING_DEPTH) {
            union = union.union(&b.intersection(grid));
        }
    }
    if union.is_empty() { *grid } else { union }
}

/// What the frames had in common, for the summary.
#[derive(Default)]
struct Tally {
    triangles: Vec<usize>,
    not_watertight: Vec<u32>,
}

/// Runs `isotrace animate`.
pub fn run(args: &AnimateArgs) -> Result<(), String> {
    let mut scene = crate::scenes::resolve(Some(&args.scene))?;
    let frames = args.frames.unwrap_or(scene.frames());
    if !scene.is_animated() && frames > 1 {
        return Err(format!(
            "{} is not animated (nothing in it has keys or an orbit), so its {frames} frames would all be the same mesh; \
             give it keys (see docs/scene-format.md#animation), or use `isotrace mesh` (or --frames 1)",
            scene.name
        ));
    }
    if let Some(resolution) = args.depth.map(|d| 1 << d).or(args.resolution) {
        scene.mesh.resolution = resolution;
    }
    let bounds = scene.bounds().map_err(|e| e.to_string())?;
    let grid = GridSpec::cubic(bounds, scene.mesh.resolution as usize);
    let preview_format = args.preview.as_deref().map(PreviewFormat::from_path).transpose()?;
    std::fs::create_dir_all(&args.output).map_err(|e| format!("cannot create {}: {e}", args.output.display()))?;
    warn_of_stale_frames(&args.output, frames, &args.format, args.quiet);

    // the preview: a camera fixed for every frame, and the file its encoder streams into
    let mut renderer = None;
    let mut preview_file = match (&args.preview, preview_format) {
        (Some(path), Some(_)) => {
            let (width, height) = args.preview_size;
            let framed = framing_box(&scene, frames, &grid.bounds);
            let aspect = width as f32 / height as f32;
            let camera = Camera::framing(&framed, Camera::DEFAULT_DIRECTION, aspect, PREVIEW_FOV_DEGREES)
                .map_err(|e| e.to_string())?;
            let rasterizer = Rasterizer::new(width, height, PREVIEW_SUPERSAMPLING).map_err(|e| e.to_string())?;
            renderer = Some((camera, rasterizer));
            Some(AtomicFile::create(path).map_err(|e| e.to_string())?)
        }
        _ => None,
    };
    let mut encoder = match (&mut preview_file, preview_format) {
        (Some(file), Some(format)) => {
            Some(PreviewEncoder::new(format, file, args.preview_size, frames, scene.animation.fps)?)
        }
        _ => None,
    };

    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(u64::from(frames)) };
    bar.set_style(
        ProgressStyle::with_template("{spinner} frame {pos}/{len} [{bar:40}] {elapsed_precise} ETA {eta} {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let options = MeshOptions::default();
    let lighting = Lighting::default();
    let start = Instant::now();
    let mut tally = Tally::default();
    let mut field = scene.field.clone();
    for frame in 0..frames {
        scene.update_field(scene.frame_time(frame, frames), &mut field);
        field.prepare();
        let mesh = isotrace_polygonize::polygonize(&field, &grid, Method::MarchingCubes, &options, None)
            .map_err(|e| e.to_string())?;
        let path = args.output.join(frame_name(frame, frames, &args.format));
        mesh.save(&path).map_err(|e| e.to_string())?;
        if !mesh.is_empty() && !mesh.is_watertight() {
            tally.not_watertight.push(frame);
        }
        tally.triangles.push(mesh.triangle_count());
        if let (Some((camera, rasterizer)), Some(encoder)) = (&mut renderer, &mut encoder) {
            let picture = rasterizer.render(&mesh, camera, &lighting).map_err(|e| e.to_string())?;
            encoder.add(&picture)?;
        }
        bar.set_message(format!("{} triangles", mesh.triangle_count()));
        bar.inc(1);
    }
    encoder.map(PreviewEncoder::finish).transpose()?;
    if let Some(file) = preview_file {
        file.commit().map_err(|e| e.to_string())?;
    }
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();
    if !args.quiet {
        print_summary(&scene, args, &grid, &tally, elapsed);
    }
    if !tally.not_watertight.is_empty() {
        eprintln!(
            "warning: {} of {frames} frames are not watertight (frames {:?}): the surface leaves the bounds there",
            tally.not_watertight.len(),
            tally.not_watertight
        );
    }
    Ok(())
}

/// Warns when the folder holds a frame past the last one: a longer earlier run's, not this one's.
fn warn_of_stale_frames(dir: &Path, frames: u32, extension: &str, quiet: bool) {
    let next = dir.join(frame_name(frames, frames, extension));
    if !quiet && next.exists() {
        eprintln!(
            "warning: {} already holds {} (and maybe more) from an earlier, longer run; they are not frames of this one",
            dir.display(),
            next.file_name().unwrap_or_default().to_string_lossy()
        );
    }
}

fn print_summary(scene: &Scene, args: &AnimateArgs, grid: &GridSpec, tally: &Tally, elapsed: f64) {
    let frames = tally.triangles.len();
    let (low, high) = (tally.triangles.iter().min().unwrap_or(&0), tally.triangles.iter().max().unwrap_or(&0));
    let mean = tally.triangles.iter().sum::<usize>() as f64 / frames.max(1) as f64;
    let empty = tally.triangles.iter().filter(|&&t| t == 0).count();
    println!(
        "{}: {frames} frames, {low} to {high} triangles a frame (mean {mean:.0}){}, {}×{}×{} cells, {elapsed:.2} s ({:.0} frames/s); {}",
        scene.name,
        if empty > 0 { format!(", {empty} empty") } else { String::new() },
        grid.cells[0],
        grid.cells[1],
        grid.cells[2],
        frames as f64 / elapsed.max(1e-9),
        if tally.not_watertight.is_empty() { "all watertight" } else { "NOT all watertight" },
    );
    let last = frame_name(frames.saturating_sub(1) as u32, frames as u32, &args.format);
    println!("wrote {} … {last}", args.output.join(frame_name(0, frames as u32, &args.format)).display());
    if let Some(path) = &args.preview {
        let (w, h) = args.preview_size;
        println!("wrote {} ({w}×{h}, {frames} frames at {} fps)", path.display(), scene.animation.fps);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_names() {
        assert_eq!(parse_size("320x240"), Ok((320, 240)));
        assert_eq!(parse_size("64×48"), Ok((64, 48)));
        assert!(parse_size("320").is_err() && parse_size("0x10").is_err() && parse_size("axb").is_err());
        assert_eq!(frame_name(7, 120, "ply"), "frame_0007.ply");
        assert_eq!(frame_name(7, 20_000, "obj"), "frame_00007.obj");
        assert_eq!(frame_name(0, 1, "stl"), "frame_0000.stl");
    }
}
