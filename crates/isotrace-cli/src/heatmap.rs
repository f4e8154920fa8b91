//! `isotrace heatmap MESH -o cost.png --structure S`: the per-pixel traversal cost of the primary
//! rays of `isotrace rays` (the same camera, or one given by `--eye`, `--target`, `--fov`), as a picture. Each pixel's closest-hit query counts
//! the nodes (grid cells for the grid) it tested and the triangles it intersected; the chosen
//! `--metric` is mapped through a black–blue–red–yellow–white ramp (its stops are this file's own
//! choice), scaled to the 99.5th percentile so a few very expensive pixels do not darken the rest.
//! The PNG is written under a temporary name, synced and renamed into place
//! ([`isotrace_geom::atomic_file`]).

use crate::rays::{kinds, primary_rays};
use clap::Args;
use glam::Vec3;
use isotrace_accel::{Accelerator, MeshAccel, Ray, TraversalStats};
use isotrace_mesh::Mesh;
use rayon::prelude::*;
use std::path::PathBuf;

/// Arguments of `isotrace heatmap`.
#[derive(Args, Debug)]
pub struct HeatmapArgs {
    /// The mesh file: .ply, .obj, .stl or .glb (by extension).
    pub file: PathBuf,
    /// The output picture (.png).
    #[arg(short, long)]
    pub output: PathBuf,
    /// The acceleration structure (see `isotrace rays --help`).
    #[arg(long, default_value = "bvh")]
    pub structure: String,
    /// The BVH's build quality: fast, medium or high.
    #[arg(long, default_value = "medium")]
    pub quality: String,
    /// What a pixel shows: nodes (nodes or cells visited), triangles (triangles tested) or total (both).
    #[arg(long, default_value = "total")]
    pub metric: String,
    /// Picture width in pixels.
    #[arg(long, default_value_t = 512)]
    pub width: u32,
    /// Picture height in pixels.
    #[arg(long, default_value_t = 512)]
    pub height: u32,
    /// The camera's position "x,y,z" (default: the benchmark camera of `isotrace rays`, outside the
    /// mesh looking down −z).
    #[arg(long, value_parser = parse_point, requires = "target")]
    pub eye: Option<Vec3>,
    /// The point the camera looks at "x,y,z" (with --eye).
    #[arg(long, value_parser = parse_point, requires = "eye")]
    pub target: Option<Vec3>,
    /// The vertical field of view in degrees (with --eye).
    #[arg(long, default_value_t = 60.0)]
    pub fov: f32,
}

/// A point written "x,y,z".
fn parse_point(s: &str) -> Result<Vec3, String> {
    let parts: Vec<f32> =
        s.split(',').map(|p| p.trim().parse::<f32>()).collect::<Result<_, _>>().map_err(|e| format!("{s:?}: {e}"))?;
    match parts[..] {
        [x, y, z] if x.is_finite() && y.is_finite() && z.is_finite() => Ok(Vec3::new(x, y, z)),
        _ => Err(format!("{s:?}: expected three finite numbers x,y,z")),
    }
}

/// The rays of a pinhole camera at `eye` looking at `target` (y up unless looking along y),
/// `fov` degrees vertically, row 0 at the top.
fn look_at_rays(eye: Vec3, target: Vec3, fov: f32, width: usize, height: usize) -> Result<Vec<Ray>, String> {
    let forward = (target - eye).try_normalize().ok_or("--eye and --target must differ")?;
    if !(fov > 0.0 && fov < 180.0) {
        return Err(format!("--fov must be between 0 and 180 degrees, got {fov}"));
    }
    let up_hint = if forward.y.abs() > 0.99 { Vec3::Z } else { Vec3::Y };
    let right = forward.cross(up_hint).normalize();
    let up = right.cross(forward);
    let half = (fov.to_radians() / 2.0).tan();
    let aspect = width as f32 / height as f32;
    Ok((0..width * height)
        .map(|i| {
            let (x, y) = ((i % width) as f32 + 0.5, (i / width) as f32 + 0.5);
            let (sx, sy) = ((x / width as f32 * 2.0 - 1.0) * half * aspect, (1.0 - y / height as f32 * 2.0) * half);
            Ray::new(eye, (forward + right * sx + up * sy).normalize())
        })
        .collect())
}

/// The colour of `x` in `[0, 1]` on the ramp black, blue, red, yellow, white (linear between stops).
pub fn ramp(x: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 5] =
        [[0.0, 0.0, 0.0], [0.15, 0.1, 0.75], [0.85, 0.1, 0.25], [1.0, 0.8, 0.1], [1.0, 1.0, 1.0]];
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) } * (STOPS.len() - 1) as f32;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let c = |k: usize| ((STOPS[i][k] * (1.0 - f) + STOPS[i + 1][k] * f) * 255.0).round() as u8;
    [c(0), c(1), c(2)]
}

/// Runs `isotrace heatmap`.
pub fn run(args: &HeatmapArgs) -> Result<(), String> {
    if !args.output.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
        return Err(format!("{}: heatmap writes PNG; give an output ending in .png", args.output.display()));
    }
    if args.width == 0 || args.height == 0 || u64::from(args.width) * u64::from(args.height) > 1 << 26 {
        return Err(format!(
            "--width and --height must be at least 1 and at most 2^26 pixels in all, got {} x {}",
            args.width, args.height
        ));
    }
    let metric = match args.metric.as_str() {
        "nodes" => |s: &TraversalStats| s.nodes_visited,
        "triangles" => |s: &TraversalStats| s.primitives_tested,
        "total" => |s: &TraversalStats| s.nodes_visited + s.primitives_tested,
        other => return Err(format!("--metric must be nodes, triangles or total, got {other:?}")),
    };
    let structure = args.structure.as_str();
    if structure == "all" {
        return Err("--structure all: heatmap draws one structure; name it".to_owned());
    }
    let kind = kinds(structure, &args.quality)?[0];
    let mesh = Mesh::load(&args.file).map_err(|e| e.to_string())?;
    if mesh.triangles.is_empty() {
        return Err(format!("{}: the mesh has no triangles", args.file.display()));
    }
    let accel =
        MeshAccel::new(&mesh.positions, &mesh.triangles, kind).map_err(|e| format!("{}: {e}", args.file.display()))?;
    let rays = match (args.eye, args.target) {
        (Some(eye), Some(target)) => look_at_rays(eye, target, args.fov, args.width as usize, args.height as usize)?,
        _ => primary_rays(&mesh.positions, args.width as usize, args.height as usize),
    };
    let costs: Vec<u64> = rays
        .par_iter()
        .map(|ray| {
            let mut stats = TraversalStats::default();
            accel.intersect_with_stats(ray, &mut stats);
            metric(&stats)
        })
        .collect();
    let mut sorted = costs.clone();
    sorted.sort_unstable();
    let scale = sorted[((sorted.len() - 1) as f64 * 0.995) as usize].max(1) as f32;
    let mean = costs.iter().sum::<u64>() as f64 / costs.len() as f64;
    let pixels: Vec<u8> = costs.iter().flat_map(|&c| ramp(c as f32 / scale)).collect();
    let image = image::RgbImage::from_raw(args.width, args.height, pixels)
        .ok_or("the picture's size does not match its pixels")?;
    isotrace_geom::atomic_file::write_atomically(&args.output, |out| {
        image.write_to(out, image::ImageFormat::Png).map_err(std::io::Error::other)
    })
    .map_err(|e| e.to_string())?;
    println!(
        "wrote {}: {} {} per pixel on average, {} at most; white = {} or more",
        args.output.display(),
        accel.structure().name(),
        format_args!("{mean:.1} {}", args.metric),
        sorted.last().copied().unwrap_or(0),
        scale
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::ramp;

    #[test]
    fn the_ramp_runs_from_black_to_white_through_its_stops() {
        assert_eq!(ramp(0.0), [0, 0, 0]);
        assert_eq!(ramp(1.0), [255, 255, 255]);
        assert_eq!(ramp(2.0), [255, 255, 255]);
        assert_eq!(ramp(f32::NAN), [0, 0, 0]);
        // brightness never falls along the ramp
        let luma = |c: [u8; 3]| 0.2126 * f32::from(c[0]) + 0.7152 * f32::from(c[1]) + 0.0722 * f32::from(c[2]);
        let mut last = -1.0;
        for i in 0..=100 {
            let l = luma(ramp(i as f32 / 100.0));
            assert!(l >= last - 1.0, "{i}: {l} < {last}");
            last = l;
        }
    }
}
