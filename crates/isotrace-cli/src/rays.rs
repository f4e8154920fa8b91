//! `isotrace rays MESH --structure S`: build an acceleration structure over a mesh file and measure
//! it: build time, memory, and closest-hit and any-hit throughput for primary rays (a pinhole
//! camera looking down −z at the mesh, as the `rays:*` benchmark workloads place it) and incoherent
//! rays (origins in the middle 80% of the mesh's box, directions uniform on the sphere).

use clap::Args;
use glam::Vec3;
use isotrace_accel::bvh::Quality;
use isotrace_accel::{Accelerator, MeshAccel, MeshHit, Ray, StructureKind, TraversalStats};
use isotrace_mesh::Mesh;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `isotrace rays`.
#[derive(Args, Debug)]
pub struct RaysArgs {
    /// The mesh file: .ply, .obj, .stl or .glb (by extension).
    pub file: PathBuf,
    /// The acceleration structure (see `isotrace_accel::StructureKind::NAMES`), or "all" for each in turn.
    #[arg(long, default_value = "bvh")]
    pub structure: String,
    /// The BVH's build quality: fast, medium or high.
    #[arg(long, default_value = "medium")]
    pub quality: String,
    /// Primary rays: a square image this many pixels wide.
    #[arg(long, default_value_t = 1024)]
    pub width: usize,
    /// Incoherent rays: this many.
    #[arg(long, default_value_t = 1 << 20)]
    pub incoherent: usize,
}

/// SplitMix64 in [0, 1), so the incoherent rays are the same every run.
fn uniform(state: &mut u64) -> f32 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
}

/// Times one ray set: closest hits, then any hits; prints one line each.
fn measure(accel: &MeshAccel, name: &str, rays: &[Ray]) {
    let mut hits: Vec<Option<MeshHit>> = vec![None; rays.len()];
    let t = Instant::now();
    accel.intersect_many(rays, &mut hits);
    let closest = t.elapsed().as_secs_f64();
    let mut occluded = vec![false; rays.len()];
    let t = Instant::now();
    accel.occluded_many(rays, &mut occluded);
    let any = t.elapsed().as_secs_f64();
    let (mut stats, mut any_stats) = (TraversalStats::default(), TraversalStats::default());
    // statistics over 10,000 rays spread over the whole set
    let stride = (rays.len() / 10_000).max(1);
    let mut sample = 0usize;
    for ray in rays.iter().step_by(stride) {
        accel.intersect_with_stats(ray, &mut stats);
        accel.occluded_with_stats(ray, &mut any_stats);
        sample += 1;
    }
    let per_ray = |count: u64| count as f64 / sample.max(1) as f64;
    let hit = hits.iter().filter(|h| h.is_some()).count() as f64 / rays.len().max(1) as f64;
    let n = rays.len() as f64;
    println!(
        "  {name:<11} {:>9} rays: closest hit {:>7.2} Mrays/s, any hit {:>7.2} Mrays/s, {:.1}% hit; per ray {:.1} nodes, {:.1} triangles (any hit: {:.1}, {:.1})",
        rays.len(),
        n / closest / 1e6,
        n / any / 1e6,
        100.0 * hit,
        per_ray(stats.nodes_visited),
        per_ray(stats.primitives_tested),
        per_ray(any_stats.nodes_visited),
        per_ray(any_stats.primitives_tested),
    );
}

/// Runs `isotrace rays`.
pub fn run(args: &RaysArgs) -> Result<(), String> {
    let kinds = kinds(&args.structure, &args.quality)?;
    let mesh = Mesh::load(&args.file).map_err(|e| e.to_string())?;
    if mesh.triangles.is_empty() {
        return Err(format!("{}: the mesh has no triangles", args.file.display()));
    }
    println!("{}: {} triangles", args.file.display(), mesh.triangles.len());
    let primary = primary_rays(&mesh.positions, args.width.max(1), args.width.max(1));
    let incoherent = incoherent_rays(&mesh.positions, args.incoherent);
    for kind in kinds {
        let t = Instant::now();
        let accel = MeshAccel::new(&mesh.positions, &mesh.triangles, kind)
            .map_err(|e| format!("{}: {e}", args.file.display()))?;
        let build = t.elapsed().as_secs_f64();
        let stats = accel.stats();
        let preset = if matches!(kind, StructureKind::Bvh(_) | StructureKind::Bvh2(_)) {
            format!(" ({})", args.quality)
        } else {
            String::new()
        };
        println!(
            "  {}{preset}: built in {:.3} s, {} nodes, {} leaves, depth {}, {} references, {:.1} MB (structure and triangles)",
            accel.structure().name(),
            build,
            stats.nodes,
            stats.leaves,
            stats.depth,
            stats.references,
            accel.bytes() as f64 / 1e6
        );
        measure(&accel, "primary", &primary);
        measure(&accel, "incoherent", &incoherent);
    }
    Ok(())
}

/// The structures to measure: one by name, or every one for `all`; the BVH at `quality`.
pub fn kinds(structure: &str, quality: &str) -> Result<Vec<StructureKind>, String> {
    let quality = match quality {
        "fast" => Quality::Fast,
        "medium" => Quality::Medium,
        "high" => Quality::High,
        other => return Err(format!("--quality must be fast, medium or high, got {other:?}")),
    };
    let names: Vec<&str> = if structure == "all" { StructureKind::NAMES.to_vec() } else { vec![structure] };
    names
        .iter()
        .map(|name| {
            name.parse::<StructureKind>()
                .map(|k| k.with_quality(quality))
                .map_err(|e| format!("--structure: {e} (or all)"))
        })
        .collect()
}

/// The benchmark's primary rays: a pinhole camera 1.5 mesh sizes up +z from the mesh's box center,
/// looking down −z with a half field of view of tan 0.45, `width` × `height` pixels, row 0 at the top.
pub fn primary_rays(positions: &[Vec3], width: usize, height: usize) -> Vec<Ray> {
    let (lo, hi) = positions.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), &p| (a.min(p), b.max(p)));
    let (center, size) = ((lo + hi) / 2.0, (hi - lo).max_element());
    let eye = center + Vec3::new(0.0, 0.0, 1.5 * size);
    let aspect = width as f32 / height as f32;
    (0..width * height)
        .map(|i| {
            let (x, y) = ((i % width) as f32 + 0.5, (i / width) as f32 + 0.5);
            let d =
                Vec3::new((x / width as f32 * 2.0 - 1.0) * 0.45 * aspect, (1.0 - y / height as f32 * 2.0) * 0.45, -1.0);
            Ray::new(eye, d.normalize())
        })
        .collect()
}

/// The benchmark's incoherent rays: `count` origins uniform in the middle 80% of the mesh's box,
/// directions uniform on the sphere, the same every run.
pub fn incoherent_rays(positions: &[Vec3], count: usize) -> Vec<Ray> {
    let (lo, hi) = positions.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), &p| (a.min(p), b.max(p)));
    let mut state = 1u64;
    let (mid, half) = ((lo + hi) / 2.0, (hi - lo) / 2.0 * 0.8);
    (0..count)
        .map(|_| {
            let o = mid
                + half
                    * Vec3::new(
                        2.0 * uniform(&mut state) - 1.0,
                        2.0 * uniform(&mut state) - 1.0,
                        2.0 * uniform(&mut state) - 1.0,
                    );
            // uniform on the sphere: z uniform in [-1, 1], the angle uniform
            let z = 2.0 * uniform(&mut state) - 1.0;
            let phi = std::f32::consts::TAU * uniform(&mut state);
            let r = (1.0 - z * z).max(0.0).sqrt();
            Ray::new(o, Vec3::new(r * phi.cos(), r * phi.sin(), z))
        })
        .collect()
}
