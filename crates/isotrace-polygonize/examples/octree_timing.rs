//! Times the adaptive octree on the `blobs1024@1024` workload (1024 soft-object blobs on a 1024³
//! lattice, see bench/workloads.py) or any blob set.
//!
//! `cargo run --release -p isotrace-polygonize --example octree_timing -- CENTERS [resolution] [runs] [leaf] [brick]`
//! (defaults 1023, 3, and the octree's default leaf and brick sizes). `CENTERS` is a text file: the common support radius on the first line, then
//! one ball center `x y z` a line, as written by
//!
//! ```text
//! .venv/bin/python -c "import sys; sys.path.insert(0, 'bench'); import workloads as W
//! c, r = W.blob_set(1024); print(float(r)); [print(*map(float, p)) for p in c]" > blobs1024.txt
//! ```
//!
//! Wyvill soft-object balls of strength 1, τ = 0.5, meshed over [−1, 1]³ at `resolution` cells a
//! side (n³ samples for n = resolution + 1, as `bench/run.py` does), with normals, on every thread.
//! Prints each run's wall time and the process's CPU time (this machine is shared: the CPU time
//! does not count the time other processes held the cores), the best run's time, the mesh's size, whether it is watertight, and the octree's
//! statistics.

use isotrace_field::{Blobby, Field, Kernel};
use isotrace_geom::{Aabb, Point3};
use isotrace_mesh::Mesh;
use isotrace_polygonize::{GridSpec, MeshOptions, Octree, Polygonizer};
use std::time::Instant;

/// The process's user and system time so far, in seconds, from Linux's `/proc/self/stat`.
fn process_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/stat").ok()?;
    // the fields after the command name (which is in parentheses and may hold spaces)
    let fields: Vec<&str> = text.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args.first().expect("usage: octree_timing CENTERS [resolution] [runs]");
    let resolution: usize = args.get(1).map_or(1023, |a| a.parse().expect("a whole number"));
    let runs: usize = args.get(2).map_or(3, |a| a.parse().expect("a whole number")).max(1);
    let leaf: u32 = args.get(3).map_or(isotrace_polygonize::DEFAULT_LEAF_SIZE, |a| a.parse().expect("a whole number"));
    let brick: u32 =
        args.get(4).map_or(isotrace_polygonize::DEFAULT_BRICK_SIZE, |a| a.parse().expect("a whole number"));
    let text = std::fs::read_to_string(path).expect("a readable centers file");
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let radius: f64 = lines.next().expect("the radius line").trim().parse().expect("a radius");
    let mut blobs = Blobby::new(0.5);
    for line in lines {
        let c: Vec<f64> = line.split_whitespace().map(|v| v.parse().expect("a coordinate")).collect();
        blobs.add_ball(Point3::new(c[0], c[1], c[2]), radius, 1.0, Kernel::SoftObject);
    }
    let balls = blobs.primitives().len();
    let field = Field::from(blobs);
    let grid = GridSpec::cubic(Aabb::around(Point3::ZERO, 1.0), resolution);
    let options = MeshOptions::default();
    println!(
        "{balls} soft-object balls (R = {radius:.4}), grid {:?} cells, {} threads",
        grid.cells,
        rayon::current_num_threads()
    );
    let mut octree = Octree::new().with_leaf_size(leaf).with_brick_size(brick);
    let mut mesh = Mesh::default();
    let mut best = f64::INFINITY;
    for _ in 0..runs {
        let (start, cpu) = (Instant::now(), process_cpu_seconds());
        octree.polygonize_into(&field, &grid, &options, None, &mut mesh).expect("meshing");
        let t = start.elapsed().as_secs_f64();
        match (cpu, process_cpu_seconds()) {
            (Some(a), Some(b)) => println!("  run: {t:.3} s ({:.2} s of CPU)", b - a),
            _ => println!("  run: {t:.3} s"),
        }
        best = best.min(t);
    }
    let s = octree.stats();
    println!(
        "octree (leaves of {leaf}, bricks of {brick}): best of {runs}: {best:.3} s; {} vertices, {} triangles, {}",
        mesh.vertex_count(),
        mesh.triangle_count(),
        if mesh.is_watertight() { "watertight" } else { "NOT watertight" }
    );
    println!(
        "{} octants tested, {} leaves ({} cells), {} surface cells, {} field evaluations (dense: {})",
        s.cells_visited,
        s.leaves,
        s.cells_meshed,
        s.surface_cells,
        s.evaluations,
        grid.sample_count()
    );
}
