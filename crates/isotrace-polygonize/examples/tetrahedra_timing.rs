//! Times marching tetrahedra (six and five a cube) against marching cubes on one blob field.
//!
//! `cargo run --release -p isotrace-polygonize --example tetrahedra_timing -- [resolution] [balls] [runs]`
//! (defaults 128, 32, 3): `balls` Wyvill soft-object balls with deterministic pseudo-random
//! centers (a small linear congruential generator) and radii, τ = 0.5, over their support box.

use isotrace_field::{Blobby, Field, Kernel};
use isotrace_geom::Point3;
use isotrace_polygonize::{GridSpec, MeshOptions, Method, polygonize};
use std::time::Instant;

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("whole numbers")).collect();
    let resolution = args.first().copied().unwrap_or(128);
    let balls = args.get(1).copied().unwrap_or(32);
    let runs = args.get(2).copied().unwrap_or(3).max(1);

    // Knuth's MMIX multiplier and increment
    let mut state = 2024u64;
    let mut next = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut blobs = Blobby::new(0.5);
    for _ in 0..balls {
        let c = Point3::new(3.0 * next() - 1.5, 3.0 * next() - 1.5, 3.0 * next() - 1.5);
        blobs.add_ball(c, 0.5 + 0.5 * next(), 1.0, Kernel::SoftObject);
    }
    let support = blobs.support_bounds();
    let grid = GridSpec::cubic(support.expanded(support.size().max_element() / resolution as f64), resolution);
    let field = Field::from(blobs);
    field.prepare();
    println!(
        "{balls} soft-object balls, {} × {} × {} cells, {} threads, best of {runs}",
        grid.cells[0],
        grid.cells[1],
        grid.cells[2],
        rayon::current_num_threads()
    );
    for &method in Method::ALL {
        let mut best = f64::INFINITY;
        let mut mesh = None;
        for _ in 0..runs {
            let start = Instant::now();
            let m = polygonize(&field, &grid, method, &MeshOptions::default(), None).expect("meshing");
            best = best.min(start.elapsed().as_secs_f64());
            mesh = Some(m);
        }
        let m = mesh.expect("at least one run");
        println!(
            "{:>4}: {:.3} s, {} vertices, {} triangles, watertight {}",
            method.name(),
            best,
            m.vertex_count(),
            m.triangle_count(),
            m.is_watertight()
        );
    }
}
