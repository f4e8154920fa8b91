//! Times marching cubes on a soft-object blob field.
//!
//! `cargo run --release -p isotrace-polygonize --example blobs_timing -- [resolution] [balls] [runs]`
//! (defaults 256, 32, 3): `balls` Wyvill soft-object balls with deterministic pseudo-random centers
//! and radii, τ = 0.5, meshed over their support box at `resolution` cells along its longest axis.

use isotrace_field::{Blobby, Field, Kernel};
use isotrace_geom::Point3;
use isotrace_polygonize::{Continuation, GridSpec, MeshOptions, Octree, Polygonizer, marching_cubes};
use std::time::Instant;

/// A small deterministic generator (SplitMix64), so every run meshes the same scene.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("whole numbers")).collect();
    let resolution = args.first().copied().unwrap_or(256);
    let balls = args.get(1).copied().unwrap_or(32);
    let runs = args.get(2).copied().unwrap_or(3).max(1);

    let mut rng = Rng(2024);
    let mut blobs = Blobby::new(0.5);
    for _ in 0..balls {
        let c = Point3::new(rng.range(-1.5, 1.5), rng.range(-1.5, 1.5), rng.range(-1.5, 1.5));
        blobs.add_ball(c, rng.range(0.5, 1.0), 1.0, Kernel::SoftObject);
    }
    let support = blobs.support_bounds();
    let grid = GridSpec::cubic(support.expanded(support.size().max_element() / resolution as f64), resolution);
    let field = Field::from(blobs);
    field.prepare();
    println!(
        "{balls} soft-object balls, grid {} × {} × {} cells ({} samples), {} threads",
        grid.cells[0],
        grid.cells[1],
        grid.cells[2],
        grid.sample_count(),
        rayon::current_num_threads()
    );

    // the sampling alone, through the field's own batch evaluation, for comparison
    let n = grid.samples();
    let points: Vec<Point3> = (0..n[2])
        .flat_map(|k| (0..n[1]).flat_map(move |j| (0..n[0]).map(move |i| (i, j, k))))
        .map(|(i, j, k)| grid.point(i, j, k))
        .collect();
    let mut values = vec![0.0; points.len()];
    let start = Instant::now();
    field.values(&points, &mut values);
    println!("sampling alone (Field::values): {:.3} s", start.elapsed().as_secs_f64());
    drop((points, values));

    for options in [
        MeshOptions::default(),
        MeshOptions::default().with_normals(false),
        MeshOptions::default().with_skip_by_bounds(false),
    ] {
        let mut best = f64::INFINITY;
        let mut mesh = None;
        for _ in 0..runs {
            let start = Instant::now();
            let m = marching_cubes(&field, &grid, &options, None).expect("meshing");
            best = best.min(start.elapsed().as_secs_f64());
            mesh = Some(m);
        }
        let m = mesh.expect("at least one run");
        println!(
            "marching_cubes (normals: {}, skip by bounds: {}): best of {runs}: {best:.3} s; {} vertices, {} triangles, {}, χ = {}, {} components",
            options.normals,
            options.skip_by_bounds,
            m.vertex_count(),
            m.triangle_count(),
            if m.is_watertight() { "watertight" } else { "NOT watertight" },
            m.euler_characteristic(),
            m.connected_components()
        );
    }

    // the sparse methods on the same grid: the same mesh, from fewer samples
    let options = MeshOptions::default();
    let mut octree = Octree::new();
    let mut continuation = Continuation::new();
    for name in ["octree", "continuation"] {
        let mut best = f64::INFINITY;
        let mut triangles = 0;
        for _ in 0..runs {
            let start = Instant::now();
            let m = if name == "octree" {
                octree.polygonize(&field, &grid, &options)
            } else {
                continuation.polygonize(&field, &grid, &options)
            }
            .expect("meshing");
            best = best.min(start.elapsed().as_secs_f64());
            triangles = m.triangle_count();
        }
        let evaluations = if name == "octree" { octree.stats().evaluations } else { continuation.stats().evaluations };
        println!("{name}: best of {runs}: {best:.3} s; {triangles} triangles, {evaluations} field evaluations");
    }
}
