//! BVH-specific build properties: errors on bad input, degenerate input, leaf sizes, culling.

mod testbase;

use glam::Vec3;
use isotrace_accel::bvh::{BuildOptions, Bvh, Quality};
use isotrace_accel::{Accelerator, BuildError, Ray, TraversalStats};
use isotrace_geom::{Aabb, Point3};
use testbase::Scene;

const PRESETS: [Quality; 3] = [Quality::Fast, Quality::Medium, Quality::High];

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let good = Aabb::around(Point3::ZERO, 1.0);
    let nan = Aabb::new(Point3::new(0.0, f64::NAN, 0.0), Point3::ONE);
    let infinite = Aabb::new(Point3::ZERO, Point3::new(f64::INFINITY, 1.0, 1.0));
    let inverted = Aabb::new(Point3::ONE, Point3::ZERO);
    let options = BuildOptions::default();
    for (bad, index) in [(nan, 1), (infinite, 1), (inverted, 1), (Aabb::EMPTY, 1)] {
        let result = Bvh::build(&[good, bad], &[Point3::ZERO; 2], options);
        assert!(matches!(result, Err(BuildError::InvalidBounds { index: i, .. }) if i == index), "{bad:?}: {result:?}");
    }
    let result = Bvh::build(&[good, good], &[Point3::ZERO, Point3::splat(f64::NAN)], options);
    assert!(matches!(result, Err(BuildError::InvalidCentroid { index: 1, .. })), "{result:?}");
    let result = Bvh::build(&[good, good], &[Point3::ZERO], options);
    assert!(matches!(result, Err(BuildError::LengthMismatch { bounds: 2, centroids: 1 })), "{result:?}");
    for broken in [options.with_bins(1), options.with_max_leaf_size(0), options.with_traversal_cost(f64::NAN)] {
        assert!(matches!(Bvh::build(&[good], &[Point3::ZERO], broken), Err(BuildError::InvalidOptions(_))));
    }
    // Refit checks its input the same way, and leaves the BVH as it was.
    let mut bvh = Bvh::build(&[good, good], &[Point3::ZERO; 2], options).unwrap();
    let before = bvh.clone();
    assert!(bvh.refit(&[good, nan]).is_err());
    assert!(bvh.refit(&[good]).is_err());
    assert_eq!(bvh, before);
}

#[test]
fn empty_input_gives_an_empty_bvh_that_misses() {
    let bvh = Bvh::build(&[], &[], Quality::Medium.into()).unwrap();
    assert!(bvh.is_empty());
    assert_eq!(bvh.depth(), 0);
    bvh.validate(&[]).unwrap();
    let ray = Ray::with_range(Vec3::ZERO, Vec3::X, 0.0, f32::INFINITY);
    let mut stats = TraversalStats::default();
    assert_eq!(bvh.closest_hit_with_stats(&ray, &mut stats, |_, _| Some(1.0)), None);
    assert_eq!(stats, TraversalStats::default());
    let mut clone = bvh.clone();
    clone.refit(&[]).unwrap();
}

#[test]
fn leaves_respect_the_preset_and_degenerate_input_stays_shallow() {
    for scene in [Scene::random(21, 3000), Scene::equal_centroids(1000)] {
        for quality in PRESETS {
            let options = BuildOptions::from(quality);
            let bvh = Bvh::build(&scene.bounds, &scene.centroids, options).unwrap();
            bvh.validate(&scene.bounds).unwrap();
            assert!(bvh.nodes().iter().all(|n| (n.primitive_count() as usize) <= options.max_leaf_size), "{quality:?}");
            // A median split at every level bounds the depth; SAH trees on random scenes are not much deeper.
            let bound = 3 * (scene.shapes.len() as f64).log2().ceil() as usize;
            assert!(bvh.depth() <= bound, "{quality:?} on {}: depth {} > {bound}", scene.name, bvh.depth());
        }
    }
}

#[test]
fn node_boxes_are_conservative_for_coordinates_f32_cannot_hold() {
    // 0.1 and 1/3 are not f32 numbers: the f32 box must still contain the f64 one.
    let bounds = [
        Aabb::new(Point3::splat(0.1), Point3::splat(1.0 / 3.0)),
        Aabb::new(Point3::splat(-1e-30), Point3::splat(1e30)),
    ];
    let centroids: Vec<Point3> = bounds.iter().map(Aabb::center).collect();
    let bvh = Bvh::build(&bounds, &centroids, Quality::Medium.into()).unwrap();
    bvh.validate(&bounds).unwrap();
    for node in bvh.nodes() {
        assert!(node.min_corner().is_finite() && node.max_corner().is_finite());
    }
}

#[test]
fn the_bvh_culls_primitives_on_random_scenes() {
    let scene = Scene::random(31, 5000);
    let bvh = Bvh::build(&scene.bounds, &scene.centroids, Quality::High.into()).unwrap();
    let rays = scene.rays(5, 2000);
    let mut hits = vec![None; rays.len()];
    let stats = bvh.closest_hits_with_stats(&rays, &mut hits, |p, r| scene.shapes[p as usize].intersect(r));
    let per_ray = stats.primitives_tested as f64 / rays.len() as f64;
    assert!(per_ray < 100.0, "{per_ray} primitives tested per ray of 5000: {stats:?}");
    assert!(stats.nodes_visited > 0);
    // Any hit stops early: never more work than closest hit.
    for ray in rays.iter().take(200) {
        let (mut closest, mut any) = (TraversalStats::default(), TraversalStats::default());
        let intersect = |p: u32, r: &Ray| scene.shapes[p as usize].intersect(r);
        bvh.closest_hit_with_stats(ray, &mut closest, intersect);
        bvh.any_hit_with_stats(ray, &mut any, intersect);
        assert!(any.primitives_tested <= closest.primitives_tested.max(1) || closest.primitives_tested == 0);
    }
}

#[test]
fn the_node_array_is_a_flat_pod_buffer() {
    let scene = Scene::random(41, 100);
    let bvh = Bvh::build(&scene.bounds, &scene.centroids, Quality::Medium.into()).unwrap();
    let bytes: &[u8] = bytemuck::cast_slice(bvh.nodes());
    assert_eq!(bytes.len(), bvh.nodes().len() * 32);
    let back: &[isotrace_accel::bvh::BvhNode] = bytemuck::cast_slice(bytes);
    assert_eq!(back, bvh.nodes());
}

#[test]
fn large_builds_split_in_parallel_validate_agree_and_do_not_depend_on_the_thread_count() {
    // above the parallel threshold: the top levels are built by rayon::join
    let scene = Scene::random(77, 40_000);
    let build = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| Bvh::build(&scene.bounds, &scene.centroids, Quality::Medium.into()).unwrap())
    };
    let one = build(1);
    let two = build(2);
    assert_eq!(one, two, "the layout must not depend on the thread count");
    one.validate(&scene.bounds).unwrap();
    let rays = scene.rays(5, 300);
    for ray in &rays {
        let got = one.closest_hit(ray, |p, r| scene.shapes[p as usize].intersect(r));
        let want = scene.brute_closest(ray);
        assert_eq!(got.map(|h| h.t), want.map(|h| h.t), "{ray:?}");
    }
}

/// The x coordinates of a chain that peels one primitive off per level: −2⁷⁰·0.968ᵏ, as f32, until
/// they round to zero, then 16,384 at zero. With boxes so tall that every union has the same half
/// area, every SAH split costs the same and the first boundary (one primitive) wins each time.
fn peeling_xs() -> Vec<f32> {
    let (mut xs, mut d) = (Vec::new(), 2f64.powi(70));
    loop {
        let x = -(d as f32);
        if x == 0.0 {
            break;
        }
        if xs.last() != Some(&x) {
            xs.push(x);
        }
        d *= 0.968;
    }
    xs.extend(std::iter::repeat_n(0.0, 16_384));
    xs
}

/// On one worker with a 256 KiB stack: the builders once recursed once per level there (a
/// `rayon::join` each), and this input is thousands of levels deep.
fn on_a_small_stack<T: Send>(job: impl FnOnce() -> T + Send) -> T {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).stack_size(256 << 10).build().unwrap();
    pool.install(job)
}

#[test]
fn adversarially_deep_trees_build_without_overflowing_the_stack() {
    let xs = peeling_xs();
    assert!(xs.len() > 16_384 + 4000, "{}", xs.len());
    let h = 2f64.powi(126);
    let bounds = vec![Aabb::new(Point3::new(-2f64.powi(70), -h, -h), Point3::new(0.0, h, h)); xs.len()];
    let centroids: Vec<Point3> = xs.iter().map(|&x| Point3::new(x as f64, 0.0, 0.0)).collect();
    let bvh = on_a_small_stack(|| Bvh::build(&bounds, &centroids, BuildOptions::from(Quality::Medium))).unwrap();
    bvh.validate(&bounds).unwrap();
    // triangles through the spatial-split builder (what a mesh file of them reaches)
    let (h, mut vertices, mut faces) = (h as f32, Vec::new(), Vec::new());
    for (i, &x) in xs.iter().enumerate() {
        vertices.extend([Vec3::new(x, -h, -h), Vec3::new(x, h, -h), Vec3::new(x, 0.0, h)]);
        faces.push([3 * i as u32, 3 * i as u32 + 1, 3 * i as u32 + 2]);
    }
    // (that it builds is the test: it aborted the process before; the triangles are too large for
    // f32 ray tests to hit them)
    on_a_small_stack(|| isotrace_accel::MeshAccel::new(&vertices, &faces, Quality::Medium)).unwrap();
}
