//! Times marching cubes of a sampled volume, the `volume512` workload's kind of data.
//!
//! `cargo run --release -p isotrace-polygonize --example volume_timing -- [n] [runs]` (defaults
//! 512, 10): 32 Wyvill soft-object balls of radius 0.45 with deterministic pseudo-random centers
//! in [−0.6, 0.6]³, summed on an n³ grid over [−1, 1]³ (float32, C order), meshed at level 0.5
//! with scikit-image's options ([`VolumeOptions::skimage`]: its normals and per-vertex values).
//! Prints the best run's wall and CPU seconds and the mesh's size. With `RAW=path` the volume is
//! read from that file instead (n³ little-endian float32 in C order, as numpy's
//! `metaball_volume(n).tofile(path)` of bench/workloads.py writes it).

use isotrace_polygonize::{VolumeOptions, marching_cubes_volume};
use rayon::prelude::*;
use std::time::Instant;

/// SplitMix64, so every run meshes the same volume.
fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// The CPU time of every thread of this process so far, in seconds, from Linux's
/// `/proc/self/task/*/schedstat` (this machine is shared: wall time also counts the time other
/// processes held the cores). `None` elsewhere.
fn process_cpu_seconds() -> Option<f64> {
    let mut total = 0.0;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let text = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        total += text.split_whitespace().next()?.parse::<f64>().ok()? * 1e-9;
    }
    Some(total)
}

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("whole numbers")).collect();
    let n = args.first().copied().unwrap_or(512);
    let runs = args.get(1).copied().unwrap_or(10).max(1);
    let mut state = 7u64;
    let centers: Vec<[f32; 3]> =
        (0..32).map(|_| std::array::from_fn(|_| (-0.6 + 1.2 * splitmix(&mut state)) as f32)).collect();
    let radius = 0.45f32;
    let axis: Vec<f32> = (0..n).map(|i| -1.0 + 2.0 * i as f32 / (n - 1) as f32).collect();
    let mut volume = vec![0f32; n * n * n];
    if let Some(path) = std::env::var_os("RAW") {
        let bytes = std::fs::read(&path).expect("a readable RAW file");
        assert_eq!(bytes.len(), 4 * n * n * n, "RAW must hold n³ float32");
        volume = bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    }
    let generate = std::env::var_os("RAW").is_none();
    volume.par_chunks_mut(n * n).enumerate().filter(|_| generate).for_each(|(i, plane)| {
        for (j, row) in plane.chunks_mut(n).enumerate() {
            for (k, v) in row.iter_mut().enumerate() {
                let p = [axis[i], axis[j], axis[k]];
                *v = centers
                    .iter()
                    .map(|c| {
                        let q = (0..3).map(|d| (p[d] - c[d]).powi(2)).sum::<f32>() / (radius * radius);
                        if q < 1.0 {
                            1.0 - (4.0 / 9.0) * q.powi(3) + (17.0 / 9.0) * q * q - (22.0 / 9.0) * q
                        } else {
                            0.0
                        }
                    })
                    .sum();
            }
        }
    });
    let options = VolumeOptions::skimage().with_level(0.5);
    let (mut best, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
    let mut size = (0, 0);
    for _ in 0..runs {
        let (t, cpu) = (Instant::now(), process_cpu_seconds());
        let out = marching_cubes_volume(&volume, [n; 3], &options).expect("a valid volume");
        best = best.min(t.elapsed().as_secs_f64());
        if let (Some(a), Some(b)) = (cpu, process_cpu_seconds()) {
            best_cpu = best_cpu.min(b - a);
        }
        size = (out.mesh.vertex_count(), out.mesh.triangle_count());
    }
    println!(
        "{n}³ volume ({} Mvoxels), {} threads: best of {runs} {best:.4} s ({:.0} Mvoxels/s; CPU {best_cpu:.4} s), {} vertices, {} triangles",
        n * n * n / 1_000_000,
        rayon::current_num_threads(),
        (n * n * n) as f64 / best / 1e6,
        size.0,
        size.1
    );
}
