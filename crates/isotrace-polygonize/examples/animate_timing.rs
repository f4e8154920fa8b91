//! Times the `animate` workload (two metaballs meshed frame after frame, see bench/workloads.py)
//! with the adaptive octree, on one thread.
//!
//! `cargo run --release -p isotrace-polygonize --example animate_timing -- [rounds] [depth] [leaf]`
//! (defaults 20, 5, [`isotrace_polygonize::DEFAULT_LEAF_SIZE`]): two Nishimura metaballs (strength 1, R = 3, threshold 0.5) orbiting, centers
//! ±(1.5 cos θ, 0.75 sin θ, 0), θ = 2πk/120 for k = 0..119, octree depth 5 over [−3, 3]³. Each
//! frame replaces the primitives (so the field's index is rebuilt, as in an animation) and meshes
//! with one reused [`Octree`] and output mesh, all inside a one-thread rayon pool. Prints the best
//! round's frames per second, triangles per frame (and dense marching cubes' counts, which must
//! be the same), and the octree's statistics.

use isotrace_field::{Blobby, Field, Kernel, Primitive};
use isotrace_geom::{Aabb, Point3};
use isotrace_mesh::Mesh;
use isotrace_polygonize::{GridSpec, MeshOptions, Octree, OctreeStats, Polygonizer, marching_cubes};
use std::time::Instant;

const FRAMES: usize = 120;

/// The calling thread's time on a CPU, in seconds, from Linux's `/proc/thread-self/schedstat`
/// (this machine is shared: wall time also counts the time other processes held the core).
fn thread_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    Some(text.split_whitespace().next()?.parse::<f64>().ok()? * 1e-9)
}

fn primitives(frame: usize) -> Vec<Primitive> {
    let theta = 2.0 * std::f64::consts::PI * frame as f64 / FRAMES as f64;
    let c = Point3::new(1.5 * theta.cos(), 0.75 * theta.sin(), 0.0);
    [c, -c].into_iter().map(|c| Primitive::ball(c, 3.0, 1.0, Kernel::Metaball)).collect()
}

fn main() {
    let args: Vec<u32> = std::env::args().skip(1).map(|a| a.parse().expect("whole numbers")).collect();
    let rounds = args.first().copied().unwrap_or(20).max(1);
    let depth = args.get(1).copied().unwrap_or(5);
    let leaf_size = args.get(2).copied().unwrap_or(isotrace_polygonize::DEFAULT_LEAF_SIZE);
    let grid = GridSpec::for_depth(Aabb::around(Point3::ZERO, 3.0), depth).expect("a valid depth");
    let options = MeshOptions::default();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a one-thread pool");

    pool.install(|| {
        let mut field = Field::from(Blobby::new(0.5));
        let set_frame = |field: &mut Field, frame: usize| {
            if let Field::Blobby(b) = field {
                b.set_primitives(primitives(frame));
            }
        };
        let mut octree = Octree::new().with_leaf_size(leaf_size);
        let mut mesh = Mesh::default();
        let mut triangles = vec![0usize; FRAMES];
        let mut totals = OctreeStats::default();
        let mut best = f64::INFINITY;
        let mut best_cpu = f64::INFINITY;
        for round in 0..rounds {
            let start = Instant::now();
            let cpu_start = thread_cpu_seconds();
            for (frame, count) in triangles.iter_mut().enumerate() {
                set_frame(&mut field, frame);
                let stats = octree.polygonize_into(&field, &grid, &options, None, &mut mesh).expect("meshing");
                *count = mesh.triangle_count();
                if round == 0 {
                    totals.cells_visited += stats.cells_visited;
                    totals.leaves += stats.leaves;
                    totals.cells_meshed += stats.cells_meshed;
                    totals.surface_cells += stats.surface_cells;
                    totals.evaluations += stats.evaluations;
                    totals.vertices += stats.vertices;
                }
            }
            best = best.min(start.elapsed().as_secs_f64());
            if let (Some(a), Some(b)) = (cpu_start, thread_cpu_seconds()) {
                best_cpu = best_cpu.min(b - a);
            }
        }

        // dense marching cubes on the same frames: the same triangle counts, and its time
        let mut dense_triangles = vec![0usize; FRAMES];
        let start = Instant::now();
        for (frame, count) in dense_triangles.iter_mut().enumerate() {
            set_frame(&mut field, frame);
            *count = marching_cubes(&field, &grid, &options, None).expect("meshing").triangle_count();
        }
        let dense = start.elapsed().as_secs_f64();
        let watertight = {
            set_frame(&mut field, 7);
            octree.polygonize(&field, &grid, &options).expect("meshing").is_watertight()
        };

        let per_frame = best / FRAMES as f64;
        let f = FRAMES as u64;
        println!("animate: {FRAMES} frames, octree depth {depth} ({} cells a side), leaves of {leaf_size} cells a side, 1 thread, best of {rounds} rounds", grid.cells[0]);
        println!("octree: {:.1} frames/s ({:.3} ms a frame)", 1.0 / per_frame, 1e3 * per_frame);
        if best_cpu.is_finite() {
            let cpu = best_cpu / FRAMES as f64;
            println!("octree, time on the CPU only: {:.1} frames/s ({:.3} ms a frame)", 1.0 / cpu, 1e3 * cpu);
        }
        println!(
            "triangles a frame: {} to {} (dense marching cubes: {} to {}; {})",
            triangles.iter().min().expect("frames"),
            triangles.iter().max().expect("frames"),
            dense_triangles.iter().min().expect("frames"),
            dense_triangles.iter().max().expect("frames"),
            if triangles == dense_triangles { "the same in every frame" } else { "DIFFERENT" }
        );
        println!(
            "per frame: {} octants tested, {} leaves ({} cells), {} surface cells, {} field evaluations (dense: {}), {} vertices; watertight: {watertight}",
            totals.cells_visited / f,
            totals.leaves / f,
            totals.cells_meshed / f,
            totals.surface_cells / f,
            totals.evaluations / f,
            grid.sample_count(),
            totals.vertices / f
        );
        println!("dense marching cubes, same frames, 1 thread: {:.1} frames/s", FRAMES as f64 / dense);
    });
}
