//! `isotrace`, the command-line interface: mesh scenes, list and check them, plot the kernels,
//! check meshes and measure ray casting on them.
//! The only crate that knows the terminal: library errors are printed here, once, as
//! `error: ...`, and the process exits with status 1 (2 for bad command lines, from clap).

mod animate;
mod check_mesh;
mod heatmap;
mod mesh;
mod plot;
mod preview;
mod rays;
mod render;
mod scenes;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Implicit surfaces: blobby fields, skeletal primitives and CSG, polygonized to watertight meshes.
#[derive(Parser, Debug)]
#[command(name = "isotrace", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Mesh a scene's surface (marching cubes or another --method) and write it (.ply, .obj, .stl or .glb).
    Mesh(mesh::MeshArgs),
    /// Mesh every frame of an animated scene, and write an animated preview (.gif or .png).
    Animate(animate::AnimateArgs),
    /// List the built-in scenes.
    Scenes,
    /// Validate a scene file (or a built-in name) and summarize it.
    Check(scenes::CheckArgs),
    /// Plot every force function F(r) on one chart (the lecture's "comparison of force functions").
    PlotKernels(plot::PlotArgs),
    /// Check a mesh file (.ply, .obj, .stl, .glb): watertight, manifold, orientation, genus, area, volume.
    CheckMesh(check_mesh::CheckMeshArgs),
    /// Build an acceleration structure over a mesh file and print its build time, memory and ray throughput.
    Rays(rays::RaysArgs),
    /// Render the per-pixel traversal cost of an acceleration structure over a mesh file (.png).
    Heatmap(heatmap::HeatmapArgs),
    /// Render a built-in scene with the path tracer (or another integrator) to .png or .exr.
    Render(render::RenderArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Mesh(args) => mesh::run(&args),
        Command::Animate(args) => animate::run(&args),
        Command::Scenes => scenes::list(),
        Command::Check(args) => scenes::check(&args),
        Command::PlotKernels(args) => plot::run(&args),
        Command::Rays(args) => rays::run(&args),
        Command::Heatmap(args) => heatmap::run(&args),
        Command::Render(args) => render::run(&args),
        Command::CheckMesh(args) => match check_mesh::run(&args) {
            Ok(passed) if !passed => return ExitCode::FAILURE,
            other => other.map(|_| ()),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
