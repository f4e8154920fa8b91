//! kd-tree specific properties: bad input and options, degenerate scenes against brute force, rays
//! in split planes, limits on depth, and that the tree culls.

mod testbase;

use glam::{DVec3, Vec3};
use isotrace_accel::kdtree::{KdOptions, KdTree, MAX_DEPTH};
use isotrace_accel::{Accelerator, BuildError, Ray, TraversalStats};
use isotrace_geom::{Aabb, Point3};
use proptest::prelude::*;
use testbase::{Scene, Shape, check_agreement, check_spatial_queries, invalid_rays};

fn presets() -> [KdOptions; 3] {
    [
        KdOptions::default(),
        KdOptions { max_depth: Some(3), max_leaf_size: 16, ..KdOptions::default() },
        KdOptions { traversal_cost: 1.0, intersection_cost: 80.0, empty_bonus: 0.5, ..KdOptions::default() },
    ]
}

/// Builds every preset on the scene, validates, and checks rays, box queries, culling and nearest.
fn check_scene(scene: &Scene, rays: &[Ray]) {
    for options in presets() {
        let tree =
            KdTree::build(&scene.bounds, &scene.centroids, options).unwrap_or_else(|e| panic!("{}: {e}", scene.name));
        tree.validate(&scene.bounds).unwrap_or_else(|e| panic!("{} {options:?}: {e}", scene.name));
        check_agreement(&tree, scene, rays).unwrap_or_else(|e| panic!("{} {options:?}: {e}", scene.name));
        check_spatial_queries(&tree, scene, 5, 60).unwrap_or_else(|e| panic!("{} {options:?}: {e}", scene.name));
    }
}

#[test]
fn bad_options_and_input_are_errors_not_panics() {
    let good = Aabb::around(Point3::ZERO, 1.0);
    let c = [Point3::ZERO; 2];
    let d = KdOptions::default();
    for bad in [
        KdOptions { traversal_cost: -1.0, ..d },
        KdOptions { traversal_cost: f64::INFINITY, ..d },
        KdOptions { intersection_cost: 0.0, ..d },
        KdOptions { intersection_cost: f64::NAN, ..d },
        KdOptions { empty_bonus: 1.0, ..d },
        KdOptions { empty_bonus: -0.1, ..d },
        KdOptions { empty_bonus: f64::NAN, ..d },
        KdOptions { max_depth: Some(MAX_DEPTH + 1), ..d },
        KdOptions { max_leaf_size: 0, ..d },
    ] {
        assert!(matches!(KdTree::build(&[good, good], &c, bad), Err(BuildError::InvalidOptions(_))), "{bad:?}");
    }
    let nan = Aabb::new(Point3::new(0.0, f64::NAN, 0.0), Point3::ONE);
    let infinite = Aabb::new(Point3::ZERO, Point3::new(f64::INFINITY, 1.0, 1.0));
    let inverted = Aabb::new(Point3::ONE, Point3::ZERO);
    for bad in [nan, infinite, inverted, Aabb::EMPTY] {
        assert!(
            matches!(KdTree::build(&[good, bad], &c, d), Err(BuildError::InvalidBounds { index: 1, .. })),
            "{bad:?}"
        );
    }
    assert!(matches!(
        KdTree::build(&[good, good], &[Point3::ZERO, Point3::splat(f64::NAN)], d),
        Err(BuildError::InvalidCentroid { index: 1, .. })
    ));
    assert!(matches!(KdTree::build(&[good, good], &[Point3::ZERO], d), Err(BuildError::LengthMismatch { .. })));
    // refit checks the same way and leaves the tree as it was
    let mut tree = KdTree::build(&[good, good], &c, d).unwrap();
    let before = tree.clone();
    assert!(tree.refit(&[good, nan], &c).is_err());
    assert!(tree.refit(&[good], &c).is_err());
    assert_eq!(tree, before);
    // a depth limit of 0 is a single leaf
    let tree = KdTree::build(&[good, good], &c, KdOptions { max_depth: Some(0), ..d }).unwrap();
    assert_eq!((tree.stats().nodes, tree.stats().depth), (1, 1));
}

#[test]
fn empty_input_gives_an_empty_tree_that_misses() {
    let tree = KdTree::build(&[], &[], KdOptions::default()).unwrap();
    tree.validate(&[]).unwrap();
    assert_eq!(tree.stats().nodes, 0);
    assert!(tree.closest_hit(&Ray::new(Vec3::ZERO, Vec3::X), |_, _| Some(1.0)).is_none());
    assert!(tree.nearest(Point3::ZERO, f64::INFINITY, |_| 0.0).is_none());
    let mut found = 0;
    tree.for_each_overlapping(&[], &Aabb::EVERYTHING, |_| found += 1);
    assert_eq!(found, 0);
}

#[test]
fn all_boxes_equal() {
    let shapes: Vec<Shape> = (0..50)
        .map(|i| {
            if i % 2 == 0 {
                Shape::Cuboid(Aabb::around(DVec3::splat(1.5), 1.0))
            } else {
                Shape::Sphere { center: DVec3::splat(1.5), radius: 1.0 }
            }
        })
        .collect();
    let scene = Scene::new("50 equal boxes", shapes);
    let mut rays = scene.rays(3, 800);
    rays.extend(invalid_rays());
    check_scene(&scene, &rays);
    // no split helps: one leaf, each primitive referenced once
    let tree = KdTree::build(&scene.bounds, &scene.centroids, KdOptions::default()).unwrap();
    assert_eq!(tree.stats().references, 50, "{:?}", tree.stats());
}

#[test]
fn flat_boxes_lying_exactly_in_split_planes() {
    // floors of flat boxes at z = 0, 2 and 4 (a kd-tree splits there), with cubes standing on them
    // and hanging from them (touching the planes from either side)
    let mut shapes = Vec::new();
    for level in 0..3 {
        let z = 2.0 * level as f64;
        for i in 0..6 {
            for j in 0..6 {
                let (x, y) = (i as f64, j as f64);
                shapes.push(Shape::Cuboid(Aabb::new(DVec3::new(x, y, z), DVec3::new(x + 1.0, y + 1.0, z))));
                if (i + j + level) % 3 == 0 {
                    shapes.push(Shape::Cuboid(Aabb::new(
                        DVec3::new(x + 0.25, y + 0.25, z),
                        DVec3::new(x + 0.75, y + 0.75, z + 0.5),
                    )));
                }
                if (i * j + level) % 4 == 1 {
                    shapes.push(Shape::Cuboid(Aabb::new(DVec3::new(x, y, z - 0.5), DVec3::new(x + 1.0, y + 0.5, z))));
                }
            }
        }
    }
    let scene = Scene::new("flat floors in split planes", shapes);
    let mut rays = scene.rays(11, 2000);
    // rays lying in the floor planes and in the x/y grid planes, both signs of zero
    for k in 0..200 {
        let z = 2.0 * (k % 3) as f32;
        let t = k as f32 * 0.037;
        rays.push(Ray::new(Vec3::new(-3.0, t, z), Vec3::new(1.0, 0.0, 0.0)));
        rays.push(Ray::new(Vec3::new(9.0, (k % 7) as f32, z), Vec3::new(-1.0, 0.3, -0.0)));
        rays.push(Ray::new(Vec3::new((k % 7) as f32, -2.0, t - 1.0), Vec3::new(0.0, 1.0, 0.2)));
        rays.push(Ray::new(Vec3::new((k % 7) as f32, (k % 5) as f32, 8.0), Vec3::new(-0.0, 0.0, -1.0)));
        // starting in a plane, leaving it
        rays.push(Ray::new(Vec3::new(t, 3.0, z), Vec3::new(0.2, -0.5, 1.0)));
    }
    check_scene(&scene, &rays);
    // the floors are split planes of the default tree
    let tree = KdTree::build(&scene.bounds, &scene.centroids, KdOptions::default()).unwrap();
    let splits_in_floors =
        tree.nodes().iter().filter(|n| !n.is_leaf() && n.axis() == 2 && [0.0, 2.0, 4.0].contains(&n.split())).count();
    assert!(splits_in_floors > 0, "no split in a floor plane");
}

#[test]
fn one_huge_box_among_small_ones() {
    let mut scene = Scene::random(17, 400);
    scene.shapes.push(Shape::Cuboid(Aabb::around(DVec3::new(3.0, -2.0, 1.0), 1e6)));
    scene.shapes.push(Shape::Sphere { center: DVec3::new(1e6, 0.0, 0.0), radius: 5e5 });
    let scene = Scene::new("a box a million times larger", scene.shapes);
    let mut rays = scene.rays(23, 1500);
    rays.extend(invalid_rays());
    check_scene(&scene, &rays);
}

#[test]
fn coordinates_beyond_f32_range_and_tiny_directions() {
    // a box whose f32 rounding is infinite, and boxes far below f32's precision around 1
    let shapes = vec![
        Shape::Cuboid(Aabb::new(DVec3::new(-1.0, -1.0, -1.0), DVec3::new(1e39, 1.0, 1.0))),
        Shape::Cuboid(Aabb::new(DVec3::splat(0.1), DVec3::splat(1.0 / 3.0))),
        Shape::Cuboid(Aabb::new(DVec3::new(2.0, 2.0, 2.0), DVec3::new(2.0 + 1e-9, 3.0, 3.0))),
        Shape::Sphere { center: DVec3::new(-5.0, 0.0, 0.0), radius: 0.5 },
    ];
    let scene = Scene::new("beyond f32", shapes);
    let mut rays = scene.rays(5, 400);
    for k in 0..50 {
        let tiny = f32::from_bits(1 + k); // subnormal: its reciprocal overflows
        rays.push(Ray::new(Vec3::new(-9.0, 0.0, 0.0), Vec3::new(1.0, tiny, -tiny)));
        rays.push(Ray::new(Vec3::new(2.0, 2.5, 2.5), Vec3::new(tiny, 0.0, 1.0)));
    }
    check_scene(&scene, &rays);
}

#[test]
fn depth_is_limited_and_the_tree_culls() {
    let scene = Scene::random(31, 5000);
    for options in presets() {
        let tree = KdTree::build(&scene.bounds, &scene.centroids, options).unwrap();
        let stats = tree.stats();
        assert!(stats.depth <= options.depth_limit(5000) + 1, "{options:?}: {stats:?}");
        assert!(stats.references >= 5000 && stats.leaves * 2 == stats.nodes + 1, "{stats:?}");
        assert!(stats.bytes >= stats.nodes * 8 + stats.references * 4);
    }
    let tree = KdTree::build(&scene.bounds, &scene.centroids, KdOptions::default()).unwrap();
    let rays = scene.rays(5, 2000);
    let mut hits = vec![None; rays.len()];
    let stats = tree.closest_hits_with_stats(&rays, &mut hits, |p, r| scene.shapes[p as usize].intersect(r));
    let per_ray = stats.primitives_tested as f64 / rays.len() as f64;
    assert!(per_ray < 60.0, "{per_ray} primitives tested per ray of 5000: {stats:?}");
    // any hit never works harder than closest hit
    for ray in rays.iter().take(300) {
        let (mut closest, mut any) = (TraversalStats::default(), TraversalStats::default());
        let intersect = |p: u32, r: &Ray| scene.shapes[p as usize].intersect(r);
        tree.closest_hit_with_stats(ray, &mut closest, intersect);
        tree.any_hit_with_stats(ray, &mut any, intersect);
        assert!(any.primitives_tested <= closest.primitives_tested);
    }
}

#[test]
fn references_stay_bounded_on_a_lattice_of_long_bars() {
    // bars across the whole scene along each axis: every split duplicates many of them
    let mut bounds = Vec::new();
    for i in 0..40 {
        for j in 0..40 {
            let (a, b) = (f64::from(i), f64::from(j));
            bounds.push(Aabb::new(Point3::new(0.0, a, b), Point3::new(40.0, a + 0.1, b + 0.1)));
            bounds.push(Aabb::new(Point3::new(a, 0.0, b), Point3::new(a + 0.1, 40.0, b + 0.1)));
            bounds.push(Aabb::new(Point3::new(a, b, 0.0), Point3::new(a + 0.1, b + 0.1, 40.0)));
        }
    }
    let centroids: Vec<Point3> = bounds.iter().map(Aabb::center).collect();
    let n = bounds.len();
    let eager = KdOptions { traversal_cost: 0.0, max_depth: Some(MAX_DEPTH), ..KdOptions::default() };
    let tree = KdTree::build(&bounds, &centroids, eager).unwrap();
    tree.validate(&bounds).unwrap();
    let stats = tree.stats();
    // at most 15 extra references per primitive plus 2^16, and the cap is what bounded it
    let cap = 16 * n + (1 << 16);
    assert!(stats.references <= cap && stats.references > cap * 9 / 10, "{stats:?}");
}

#[test]
fn the_node_array_is_a_flat_pod_buffer_of_8_byte_nodes() {
    let scene = Scene::random(41, 300);
    let tree = KdTree::build(&scene.bounds, &scene.centroids, KdOptions::default()).unwrap();
    let bytes: &[u8] = bytemuck::cast_slice(tree.nodes());
    assert_eq!(bytes.len(), tree.nodes().len() * 8);
    assert_eq!(tree.name(), "kdtree");
    assert_eq!(tree.options(), KdOptions::default());
}

/// Boxes with corners on a half-integer grid, often flat: every face lies in a candidate plane and
/// many coincide, so splits land exactly on faces shared by many boxes.
fn grid_box() -> impl Strategy<Value = Shape> {
    let c = || -4i32..4;
    let flat = prop_oneof![Just(None), (0usize..3).prop_map(Some)];
    ((c(), c(), c()), (0i32..4, 0i32..4, 0i32..4), flat).prop_map(|((x, y, z), (w, h, d), flat)| {
        let min = DVec3::new(f64::from(x), f64::from(y), f64::from(z)) * 0.5;
        let mut max = min + DVec3::new(f64::from(w), f64::from(h), f64::from(d)) * 0.5;
        if let Some(axis) = flat {
            max[axis] = min[axis];
        }
        Shape::Cuboid(Aabb::new(min, max))
    })
}

/// Rays from grid points (in the boxes' face planes) along directions with zero components of
/// either sign.
fn grid_ray() -> impl Strategy<Value = Ray> {
    let o = || (-10i32..10).prop_map(|i| i as f32 * 0.5);
    let d = || prop_oneof![Just(0.0f32), Just(-0.0f32), Just(1.0f32), Just(-1.0f32), -1.0f32..1.0];
    ((o(), o(), o()), (d(), d(), d()))
        .prop_map(|((x, y, z), (a, b, c))| Ray::new(Vec3::new(x, y, z), Vec3::new(a, b, c)))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 150, ..ProptestConfig::default() })]

    #[test]
    fn grid_scenes_with_rays_in_their_planes_agree_with_brute_force(
        shapes in prop::collection::vec(grid_box(), 1..50),
        rays in prop::collection::vec(grid_ray(), 1..60),
    ) {
        let scene = Scene::new("grid", shapes);
        for options in presets() {
            let tree = KdTree::build(&scene.bounds, &scene.centroids, options).map_err(|e| TestCaseError::fail(e.to_string()))?;
            tree.validate(&scene.bounds).map_err(|e| TestCaseError::fail(e.to_string()))?;
            check_agreement(&tree, &scene, &rays).map_err(|e| TestCaseError::fail(format!("{options:?}: {e}")))?;
            check_spatial_queries(&tree, &scene, 2, 5).map_err(|e| TestCaseError::fail(format!("{options:?}: {e}")))?;
        }
    }
}
