//! Quick single-thread timing of blobby evaluation (best of several runs), for comparing changes
//! on a noisy machine: `cargo run --release -p isotrace-field --example eval_timing [balls]`.

use isotrace_field::{Blobby, Kernel};
use isotrace_geom::Point3;
use std::time::Instant;

fn main() {
    let balls: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(32);
    let mut state = 7u64;
    let mut unit = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let radius = 0.45 * (32.0 / balls as f64).cbrt();
    let mut f = Blobby::new(0.5);
    for _ in 0..balls {
        f.add_ball(Point3::new(unit(), unit(), unit()) * 1.2 - 0.6, radius, 1.0, Kernel::SoftObject);
    }
    let points: Vec<Point3> = (0..1 << 20).map(|_| Point3::new(unit(), unit(), unit()) * 2.0 - 1.0).collect();
    let mut points = points;
    if std::env::var("SORTED").is_ok() {
        points.sort_by(|a, b| (a.z, a.y, a.x).partial_cmp(&(b.z, b.y, b.x)).unwrap());
    }
    if std::env::var("COUNT").is_ok() {
        let total: usize = points
            .iter()
            .map(|p| f.primitives().iter().filter(|q| q.skeleton.distance_squared(*p) < q.radius * q.radius).count())
            .sum();
        println!("mean primitives reaching a point: {:.2}", total as f64 / points.len() as f64);
    }
    let mut out = vec![0.0; points.len()];
    f.sum(Point3::ZERO);
    let mut best = f64::INFINITY;
    for _ in 0..9 {
        let t = Instant::now();
        for (o, p) in out.iter_mut().zip(&points) {
            *o = f.sum(*p);
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    let mut base = f64::INFINITY;
    for _ in 0..9 {
        let t = Instant::now();
        for (o, p) in out.iter_mut().zip(&points) {
            let q = 1.0 - p.length_squared();
            *o = if q > 0.0 { q * q * (0.5 - q) } else { 0.0 };
        }
        base = base.min(t.elapsed().as_secs_f64());
    }
    println!("baseline loop: {:.2} M points/s", points.len() as f64 / base / 1e6);
    let checksum: f64 = out.iter().sum();
    println!(
        "{balls} balls: {:.2} M points/s (one thread, best of 9), checksum {checksum:.6}",
        points.len() as f64 / best / 1e6
    );
}
