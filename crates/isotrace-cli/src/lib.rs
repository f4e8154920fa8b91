//! `isotrace`, the command-line interface: mesh scenes, list and check them, plot the kernels,
//! check meshes and measure ray casting on them.
//! The only crate that knows the terminal: library errors are printed here, once, as
//! `error: ...`, and the command ends with status 1 (2 for bad command lines, from clap).
//!
//! The interface is a library, [`run`], so that two front ends share it: the `isotrace` binary
//! of this crate (`src/main.rs`) and the `isotrace` command that the Python wheel installs (the
//! extension module calls [`run`] with the interpreter's `sys.argv`).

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
    /// Plot every force function F(r) on one chart, to compare their shapes.
    PlotKernels(plot::PlotArgs),
    /// Check a mesh file (.ply, .obj, .stl, .glb): watertight, manifold, orientation, genus, area, volume.
    CheckMesh(check_mesh::CheckMeshArgs),
    /// Build an acceleration structure over a mesh file and print its build time, memory and ray throughput.
    Rays(rays::RaysArgs),
    /// Render the per-pixel traversal cost of an acceleration structure over a mesh file (.png).
    Heatmap(heatmap::HeatmapArgs),
    /// Render a built-in scene with the path tracer (or another integrator) to .png or .exr.
    Render(render::RenderArgs),
    /// List the GPU adapters wgpu finds, with their backend and limits (for `render --device gpu`).
    Devices,
}

/// Runs the command line `args` (the program's name first, as `std::env::args_os` gives it) and
/// returns the exit status: 0 on success; 1 when the command failed (its error printed to stderr
/// as `error: ...`, or a mesh check that did not pass); 2 for a command line clap refuses (its
/// message printed). `--help` and `--version` print and return 0. Never exits the process itself,
/// so an embedding program (the Python extension) goes on after it.
pub fn run<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            // help and version go to stdout with status 0, mistakes to stderr with status 2
            let _ = e.print();
            return u8::try_from(e.exit_code()).unwrap_or(2);
        }
    };
    let result = match cli.command {
        Command::Mesh(args) => mesh::run(&args),
        Command::Animate(args) => animate::run(&args),
        Command::Scenes => scenes::list(),
        Command::Check(args) => scenes::check(&args),
        Command::PlotKernels(args) => plot::run(&args),
        Command::Rays(args) => rays::run(&args),
        Command::Heatmap(args) => heatmap::run(&args),
        Command::Render(args) => render::run(&args),
        Command::Devices => render::devices(),
        Command::CheckMesh(args) => match check_mesh::run(&args) {
            Ok(passed) if !passed => return 1,
            other => other.map(|_| ()),
        },
    };
    match result {
        Ok(()) => 0,
        Err(message) => {
            eprintln!("error: {message}");
            1
        }
    }
}

#[cfg(test)]
mod tests {
    use super::run;

    #[test]
    fn run_returns_the_status_instead_of_exiting() {
        // help and version print and succeed; a command line clap refuses is status 2; a command
        // that fails is status 1; and the test process is still here to see all three
        assert_eq!(run(["isotrace", "--version"]), 0);
        assert_eq!(run(["isotrace", "--help"]), 0);
        assert_eq!(run(["isotrace", "no-such-command"]), 2);
        assert_eq!(run(["isotrace", "check", "no-such-scene-or-file"]), 1);
        assert_eq!(run(["isotrace", "scenes"]), 0);
    }
}
