// criterion_group! generates undocumented items.
#![allow(missing_docs)]

//! Field evaluation throughput: points per second for the `blob_set(32)` and `blob_set(1024)`
//! soft-object workloads of bench/workloads.py (centers uniform in [-0.6, 0.6]³, R = 0.45 (32/N)^⅓,
//! τ = 0.5), at points uniform in [-1, 1]³, on one thread and on all threads.
//!
//! Run: `cargo bench -p isotrace-field --bench field_eval`. Criterion prints "thrpt" in elements/s:
//! that is points per second.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use isotrace_field::{Blobby, Kernel};
use isotrace_geom::Point3;
use std::hint::black_box;

/// A small deterministic generator (SplitMix64), so every run evaluates the same points.
struct SplitMix(u64);

impl SplitMix {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn blob_set(balls: usize) -> Blobby {
    let mut rng = SplitMix(7);
    let radius = 0.45 * (32.0 / balls as f64).cbrt();
    let mut f = Blobby::new(0.5);
    for _ in 0..balls {
        let c = Point3::new(rng.unit(), rng.unit(), rng.unit()) * 1.2 - 0.6;
        f.add_ball(c, radius, 1.0, Kernel::SoftObject);
    }
    f
}

fn points(count: usize) -> Vec<Point3> {
    let mut rng = SplitMix(1);
    (0..count).map(|_| Point3::new(rng.unit(), rng.unit(), rng.unit()) * 2.0 - 1.0).collect()
}

fn bench(c: &mut Criterion) {
    let pts = points(1 << 18);
    let mut out = vec![0.0; pts.len()];
    let mut group = c.benchmark_group("blobby_sum");
    group.throughput(Throughput::Elements(pts.len() as u64));
    group.sample_size(20);
    for balls in [32, 1024] {
        let field = blob_set(balls);
        field.sum(Point3::ZERO); // build the index outside the timing
        group.bench_with_input(BenchmarkId::new("one_thread", balls), &field, |b, f| {
            b.iter(|| {
                for (o, p) in out.iter_mut().zip(&pts) {
                    *o = f.sum(*p);
                }
                black_box(&out);
            })
        });
        group.bench_with_input(BenchmarkId::new("all_threads", balls), &field, |b, f| {
            b.iter(|| {
                f.sums(&pts, &mut out);
                black_box(&out);
            })
        });
        group.bench_with_input(BenchmarkId::new("one_thread_with_gradient", balls), &field, |b, f| {
            b.iter(|| {
                for (o, p) in out.iter_mut().zip(&pts) {
                    *o = f.sum_and_gradient(*p).0;
                }
                black_box(&out);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
