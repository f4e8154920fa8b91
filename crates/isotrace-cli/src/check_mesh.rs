//! `isotrace check-mesh FILE`: load a mesh file (.ply, .obj, .stl, .glb; STL triangle soups are
//! welded by exact position first) and report its topology and measures: counts, boundary,
//! non-manifold and inconsistently oriented edges, degenerate triangles, watertightness,
//! manifoldness, orientation by the sign of the enclosed volume, connected components, Euler
//! characteristic and genus per closed component, area, volume and bounds.

use clap::Args;
use isotrace_mesh::{Format, Mesh};
use std::path::PathBuf;

/// Arguments of `isotrace check-mesh`.
#[derive(Args, Debug)]
#[command(after_help = "Exit status: 0 when the mesh is watertight, manifold and consistently oriented \
    (and has triangles); 1 when it is not, or when the file cannot be read (with a one-line error).")]
pub struct CheckMeshArgs {
    /// The mesh file: .ply, .obj, .stl or .glb (by extension).
    pub file: PathBuf,
    /// List at most this many components one by one.
    #[arg(long, default_value_t = 10)]
    pub max_components: usize,
}

fn yes_no(b: bool) -> &'static str {
    if b { "yes" } else { "no" }
}

/// Runs `isotrace check-mesh`: prints the report and returns whether the mesh passes.
pub fn run(args: &CheckMeshArgs) -> Result<bool, String> {
    let format = Format::from_path(&args.file).map_err(|e| e.to_string())?;
    let mut mesh = Mesh::load(&args.file).map_err(|e| e.to_string())?;
    let read_vertices = mesh.vertex_count();
    if format == Format::Stl {
        mesh = mesh.welded();
    }
    let report = mesh.edge_report();
    let watertight = report.is_watertight();
    let manifold = mesh.is_manifold();
    let consistent = report.inconsistent == 0;
    let volume = mesh.volume();
    let zero_area = (0..mesh.triangle_count())
        .filter(|&t| mesh.triangles[t].iter().all(|&i| (i as usize) < mesh.vertex_count()))
        .filter(|&t| {
            let [a, b, c] = mesh.triangle_corners(t);
            (b - a).cross(c - a).length_squared() == 0.0
        })
        .count();
    let orientation = if !consistent {
        "inconsistent (some edges are traversed the same way by both their triangles)".to_string()
    } else if report.boundary > 0 {
        format!(
            "consistent, but the mesh is open, so the signed volume ({volume:.6}) does not tell inside from outside"
        )
    } else if volume > 0.0 {
        "outward (positive signed volume)".to_string()
    } else if volume < 0.0 {
        "inward (negative signed volume)".to_string()
    } else {
        "undetermined (zero signed volume)".to_string()
    };
    let components = mesh.components();

    println!("{}", args.file.display());
    println!("  format                  {}", format.name());
    if format == Format::Stl {
        println!("  vertices                {} ({read_vertices} before welding)", mesh.vertex_count());
    } else {
        println!("  vertices                {}", mesh.vertex_count());
    }
    println!("  triangles               {}", mesh.triangle_count());
    println!("  edges                   {}", report.edges);
    println!("  boundary edges          {}", report.boundary);
    println!("  non-manifold edges      {}", report.non_manifold);
    println!("  inconsistent edges      {}", report.inconsistent);
    println!("  non-manifold vertices   {}", mesh.non_manifold_vertices());
    println!("  degenerate triangles    {} (repeated vertex), {zero_area} of zero area", report.degenerate_triangles);
    println!("  watertight              {}", yes_no(watertight));
    println!("  manifold                {}", yes_no(manifold));
    println!("  orientation             {orientation}");
    println!("  components              {}", components.len());
    println!("  Euler characteristic    {}", mesh.euler_characteristic());
    let closed: Vec<_> = components.iter().filter(|c| c.is_closed()).collect();
    if !components.is_empty() && closed.len() == components.len() {
        let genera: Option<Vec<u64>> = components.iter().map(|c| c.genus()).collect();
        match genera {
            Some(g) => {
                println!("  genus                   {} (g = (2 − χ)/2 per closed component)", g.iter().sum::<u64>())
            }
            None => println!(
                "  genus                   undefined (a component's χ is not that of a closed orientable surface)"
            ),
        }
    } else {
        println!(
            "  genus                   undefined ({} of {} components are open)",
            components.len() - closed.len(),
            components.len()
        );
    }
    println!("  area                    {:.6}", mesh.area());
    println!("  volume                  {volume:.6}");
    let b = mesh.bounds();
    if b.is_empty() {
        println!("  bounds                  empty");
    } else {
        println!(
            "  bounds                  [{:.6}, {:.6}, {:.6}] .. [{:.6}, {:.6}, {:.6}]",
            b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z
        );
    }
    if components.len() > 1 {
        for (i, c) in components.iter().enumerate().take(args.max_components) {
            let genus = c.genus().map_or("open".to_string(), |g| format!("genus {g}"));
            println!(
                "  component {i:<4} {} triangles, χ = {}, {genus}, area {:.6}, volume {:.6}",
                c.triangles, c.euler_characteristic, c.area, c.volume
            );
        }
        if components.len() > args.max_components {
            println!("  ... and {} more components", components.len() - args.max_components);
        }
    }
    let ok = watertight && manifold && consistent && !mesh.is_empty();
    if ok {
        println!("result: ok (watertight, manifold, consistently oriented)");
    } else {
        let mut why = Vec::new();
        if mesh.is_empty() {
            why.push("no triangles");
        }
        if !watertight {
            why.push("not watertight");
        }
        if !manifold {
            why.push("not manifold");
        }
        if !consistent {
            why.push("inconsistently oriented");
        }
        println!("result: FAILED ({})", why.join(", "));
    }
    Ok(ok)
}
