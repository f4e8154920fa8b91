//! `isotrace mesh`: polygonize a scene (with marching cubes, or any method of
//! [`isotrace_polygonize::Method`] by name) and write the mesh atomically.

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use isotrace_geom::{Aabb, Point3};
use isotrace_polygonize::{GridSpec, MeshOptions, Method};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `isotrace mesh`.
#[derive(Args, Debug)]
pub struct MeshArgs {
    /// A scene file (TOML) or a built-in scene name; the default is the built-in `blob-cluster`.
    pub scene: Option<String>,
    /// The output mesh; the format follows the extension: .ply (binary), .obj, .stl (binary), .glb.
    /// Default: `<scene name>.ply`.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Cells along the longest axis of the bounds (default: the scene's, else 128).
    #[arg(short, long, value_parser = clap::value_parser!(u32).range(1..=isotrace_scene::MAX_RESOLUTION as i64))]
    pub resolution: Option<u32>,
    /// Subdivision depth D: resolution 2^D (the octree's levels); instead of --resolution.
    #[arg(short, long, conflicts_with = "resolution",
          value_parser = clap::value_parser!(u32).range(0..=isotrace_scene::MAX_RESOLUTION.ilog2() as i64))]
    pub depth: Option<u32>,
    /// The region to mesh as six numbers x0,y0,z0,x1,y1,z1 (default: the scene's, else a box
    /// around the surface).
    #[arg(long, value_parser = parse_six, allow_hyphen_values = true, value_name = "x0,y0,z0,x1,y1,z1")]
    pub bounds: Option<[f64; 6]>,
    /// The polygonization method by name: mc (marching cubes), or any other the build has
    /// (mt6, mt5, octree, continuation); an unknown name lists the known ones.
    #[arg(short, long, default_value = "mc", value_parser = parse_method)]
    pub method: Method,
    /// Skip the per-vertex normals.
    #[arg(long)]
    pub no_normals: bool,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Parses a method name ([`Method::from_name`]).
fn parse_method(name: &str) -> Result<Method, String> {
    Method::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        format!("unknown method {name:?}; the methods are: {}", names.join(", "))
    })
}

/// Parses `x0,y0,z0,x1,y1,z1`.
fn parse_six(text: &str) -> Result<[f64; 6], String> {
    let numbers: Vec<f64> = text
        .split(',')
        .map(|t| t.trim().parse::<f64>().map_err(|_| format!("{:?} is not a number", t.trim())))
        .collect::<Result<_, _>>()?;
    numbers.try_into().map_err(|v: Vec<f64>| format!("expected six numbers x0,y0,z0,x1,y1,z1, got {}", v.len()))
}

/// Runs `isotrace mesh`.
pub fn run(args: &MeshArgs) -> Result<(), String> {
    let mut scene = crate::scenes::resolve(args.scene.as_deref())?;
    if let Some(r) = args.resolution.or(args.depth.map(|d| 1 << d)) {
        scene.mesh.resolution = r;
    }
    if let Some(b) = &args.bounds {
        let (lo, hi) = (Point3::new(b[0], b[1], b[2]), Point3::new(b[3], b[4], b[5]));
        if !(lo.is_finite() && hi.is_finite() && lo.cmplt(hi).all()) {
            return Err(format!("--bounds must be finite with x0 < x1, y0 < y1, z0 < z1; got {lo} .. {hi}"));
        }
        scene.mesh.bounds = Some(Aabb::new(lo, hi));
    }
    let bounds = scene.bounds().map_err(|e| e.to_string())?;
    let grid = GridSpec::cubic(bounds, scene.mesh.resolution as usize);
    let output = args.output.clone().unwrap_or_else(|| PathBuf::from(format!("{}.ply", scene.name)));

    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(0) };
    bar.set_style(
        ProgressStyle::with_template("{spinner} meshing [{bar:40}] {percent:>3}% {elapsed_precise} ETA {eta}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let start = Instant::now();
    let progress = |done: u64, total: u64| {
        bar.set_length(total);
        bar.set_position(done);
    };
    let options = MeshOptions { normals: !args.no_normals, ..MeshOptions::default() };
    scene.field.prepare();
    let mesh = isotrace_polygonize::polygonize(&scene.field, &grid, args.method, &options, Some(&progress))
        .map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    let meshed = start.elapsed();
    if mesh.triangle_count() == 0 {
        return Err(format!(
            "the surface of {} does not cross the {}×{}×{} grid: no triangles, nothing written \
             (check the bounds, or raise the resolution if the solid is thinner than a cell)",
            scene.name, grid.cells[0], grid.cells[1], grid.cells[2]
        ));
    }
    mesh.save(&output).map_err(|e| e.to_string())?;
    if !args.quiet {
        let report = mesh.edge_report();
        println!(
            "{} ({}): {} triangles, {} vertices, {}×{}×{} cells, {:.3} s; {}; wrote {}",
            scene.name,
            args.method.name(),
            mesh.triangle_count(),
            mesh.vertex_count(),
            grid.cells[0],
            grid.cells[1],
            grid.cells[2],
            meshed.as_secs_f64(),
            if mesh.is_watertight() { "watertight".to_string() } else { format!("NOT watertight ({report:?})") },
            output.display()
        );
    }
    Ok(())
}
