//! Unit tests of both BIH kinds: build, degenerate input, robust traversal, validation of broken
//! trees, refit, and the lazy BIH under many threads.

use super::lazy::Expansion;
use super::*;
use crate::Hit;
use crate::Ray;
use crate::{Accelerator, BuildError, Invariant};
use glam::{DVec3, Vec3};
use isotrace_geom::test_random::SplitMix as Rng;
use isotrace_geom::{Aabb, Point3};

fn random_boxes(seed: u64, n: usize) -> Vec<Aabb> {
    let mut rng = Rng(seed);
    (0..n)
        .map(|i| {
            let c = rng.point(-10.0, 10.0);
            let mut half = DVec3::new(rng.range(0.0, 0.8), rng.range(0.0, 0.8), rng.range(0.0, 0.8));
            if i % 7 == 0 {
                half[i % 3] = 0.0; // flat
            }
            Aabb::new(c - half, c + half)
        })
        .collect()
}

fn centers(bounds: &[Aabb]) -> Vec<Point3> {
    bounds.iter().map(Aabb::center).collect()
}

/// The primitives are the boxes themselves: the entry parameter (computed in `f64`).
fn box_hit(bounds: &[Aabb]) -> impl Fn(u32, &Ray) -> Option<f32> + Sync + '_ {
    move |p, r| bounds[p as usize].ray_interval(r).map(|(near, _)| near as f32)
}

fn brute(bounds: &[Aabb], ray: &Ray) -> Option<f32> {
    bounds.iter().filter_map(|b| b.ray_interval(ray).map(|(near, _)| near as f32)).min_by(f32::total_cmp)
}

/// Rays from around the scene towards random primitive centers (hitting all over), plus
/// axis-parallel rays from exactly the boxes' face planes, with `±0` components.
fn rays_for(bounds: &[Aabb], seed: u64, count: usize) -> Vec<Ray> {
    let mut rng = Rng(seed);
    (0..count)
        .map(|k| {
            let b = bounds[(rng.unit() * bounds.len() as f64) as usize];
            if k % 4 == 3 {
                let axis = k % 3;
                let mut o = b.center();
                let other = (axis + 1) % 3;
                o[other] = if k % 8 == 3 { b.min[other] } else { b.max[other] };
                o[axis] -= 30.0;
                let mut d = Vec3::ZERO;
                d[axis] = 1.0;
                d[other] = if k % 2 == 0 { -0.0 } else { 0.0 };
                Ray::new(o.as_vec3(), d)
            } else {
                let o = rng.point(-15.0, 15.0);
                Ray::new(o.as_vec3(), (b.center() - o).as_vec3())
            }
        })
        .collect()
}

fn assert_agrees(s: &impl Accelerator, bounds: &[Aabb], rays: &[Ray]) {
    for ray in rays {
        let got = s.closest_hit(ray, box_hit(bounds)).map(|h| h.t);
        assert_eq!(got, brute(bounds, ray), "{} {ray:?}", s.name());
        assert_eq!(s.any_hit(ray, box_hit(bounds)).is_some(), got.is_some(), "{} {ray:?}", s.name());
    }
}

#[test]
fn builds_valid_trees_with_bounded_leaves_and_depth() {
    let bounds = random_boxes(1, 3000);
    let centroids = centers(&bounds);
    for options in [
        BihOptions::default(),
        BihOptions::paper(),
        BihOptions::default().with_max_leaf_size(1),
        BihOptions::default().with_max_depth(6),
        BihOptions::paper().with_max_depth(6),
    ] {
        let bih = Bih::build(&bounds, &centroids, options).unwrap();
        bih.validate(&bounds).unwrap();
        if options.empty_space_cut.is_none() {
            assert!(bih.depth() <= options.max_depth);
        }
        let stats = bih.stats();
        assert_eq!(stats.nodes, 2 * stats.leaves - 1);
        assert_eq!(stats.references, bounds.len());
        if options.max_depth == MAX_DEPTH {
            assert!(bih.nodes.iter().all(|n| n.primitive_count() as usize <= options.max_leaf_size));
            assert!(bih.depth() < 50, "depth {}", bih.depth());
        }
        assert_agrees(&bih, &bounds, &rays_for(&bounds, 2, 2000));
    }
}

#[test]
fn bad_input_and_options_are_errors() {
    let good = Aabb::around(Point3::ZERO, 1.0);
    let nan = Aabb::new(Point3::new(0.0, f64::NAN, 0.0), Point3::ONE);
    let inverted = Aabb::new(Point3::ONE, Point3::ZERO);
    let options = BihOptions::default();
    for bad in [nan, inverted] {
        assert!(matches!(
            Bih::build(&[good, bad], &[Point3::ZERO; 2], options),
            Err(BuildError::InvalidBounds { index: 1, .. })
        ));
        assert!(matches!(
            LazyBih::build(&[good, bad], &[Point3::ZERO; 2], options),
            Err(BuildError::InvalidBounds { index: 1, .. })
        ));
    }
    assert!(matches!(
        Bih::build(&[good], &[Point3::splat(f64::INFINITY)], options),
        Err(BuildError::InvalidCentroid { .. })
    ));
    assert!(matches!(Bih::build(&[good, good], &[Point3::ZERO], options), Err(BuildError::LengthMismatch { .. })));
    for broken in [
        options.with_max_leaf_size(0),
        options.with_max_depth(0),
        options.with_max_depth(MAX_DEPTH + 1),
        options.with_empty_space_cut(Some(0.0)),
        options.with_empty_space_cut(Some(f64::NAN)),
        options.with_empty_space_cut(Some(1.5)),
    ] {
        assert!(matches!(Bih::build(&[good], &[Point3::ZERO], broken), Err(BuildError::InvalidOptions(_))));
        assert!(matches!(LazyBih::build(&[good], &[Point3::ZERO], broken), Err(BuildError::InvalidOptions(_))));
    }
    // refit checks too and leaves the tree unchanged
    let mut bih = Bih::build(&[good, good], &[Point3::ZERO; 2], options).unwrap();
    let before = bih.clone();
    assert!(bih.refit(&[good, nan]).is_err());
    assert!(bih.refit(&[good]).is_err());
    assert_eq!(bih, before);
}

#[test]
fn lazy_nodes_stay_small() {
    assert!(size_of::<super::lazy::LazyNode>() <= 48, "{}", size_of::<super::lazy::LazyNode>());
}

#[test]
fn empty_scene_misses_everything() {
    let bih = Bih::build(&[], &[], BihOptions::default()).unwrap();
    let lazy = LazyBih::build(&[], &[], BihOptions::default()).unwrap();
    let ray = Ray::new(Vec3::ZERO, Vec3::X);
    assert_eq!(bih.closest_hit(&ray, |_, _| Some(0.0)), None);
    assert_eq!(lazy.closest_hit(&ray, |_, _| Some(0.0)), None);
    assert_eq!(bih.nearest(Point3::ZERO, f64::INFINITY, |_| 0.0), None);
    bih.validate(&[]).unwrap();
    lazy.validate(&[]).unwrap();
    assert_eq!(bih.stats().depth, 0);
}

#[test]
fn degenerate_inputs_build_shallow_valid_trees() {
    // equal centroids: no plane separates them; the median fallback keeps the depth logarithmic
    let c = Point3::new(1.0, -2.0, 0.5);
    let equal: Vec<Aabb> = (0..1000).map(|i| Aabb::around(c, 0.01 + i as f64 * 0.001)).collect();
    // one huge box among tiny ones
    let mut huge = random_boxes(3, 500).into_iter().map(|b| Aabb::around(b.center(), 0.01)).collect::<Vec<_>>();
    huge.push(Aabb::around(Point3::new(3.0, 0.0, 0.0), 1e4));
    // flat boxes: all in one plane z = 2, and thin slivers
    let flat: Vec<Aabb> = (0..400)
        .map(|i| {
            let x = (i % 20) as f64;
            let y = (i / 20) as f64;
            Aabb::new(Point3::new(x, y, 2.0), Point3::new(x + 1.0, y + if i % 3 == 0 { 0.0 } else { 1.0 }, 2.0))
        })
        .collect();
    // nearly equal centroids a few ulps apart, far from the origin
    let ulps: Vec<Aabb> = (0..300).map(|i| Aabb::around(Point3::splat(1e12 + i as f64 * 1e-4), 1.0)).collect();
    for (bounds, options) in [equal, huge, flat, ulps]
        .into_iter()
        .flat_map(|b| [(b.clone(), BihOptions::default()), (b, BihOptions::paper())])
    {
        let centroids = centers(&bounds);
        let bih = Bih::build(&bounds, &centroids, options).unwrap();
        bih.validate(&bounds).unwrap();
        // cuts add at most six nodes a level
        let cuts = if options.empty_space_cut.is_some() { 7 } else { 1 };
        assert!(bih.depth() <= cuts * (2 + (bounds.len() as f64).log2().ceil() as usize * 2), "depth {}", bih.depth());
        let mut rays = rays_for(&bounds, 4, 600);
        // straight down onto and inside the flat plane
        rays.push(Ray::new(Vec3::new(5.5, 5.5, 10.0), Vec3::NEG_Z));
        rays.push(Ray::new(Vec3::new(-1.0, 3.0, 2.0), Vec3::new(1.0, 0.0, -0.0)));
        assert_agrees(&bih, &bounds, &rays);
        let lazy = LazyBih::build(&bounds, &centroids, options).unwrap();
        assert_agrees(&lazy, &bounds, &rays);
        assert_eq!(lazy.to_bih(), bih);
    }
}

#[test]
fn axis_parallel_grazing_and_inside_rays() {
    // a row of unit boxes touching face to face, and a gap
    let bounds: Vec<Aabb> = [0.0, 1.0, 2.0, 5.0, 6.0]
        .iter()
        .map(|&x| Aabb::new(Point3::new(x, 0.0, 0.0), Point3::new(x + 1.0, 1.0, 1.0)))
        .collect();
    let bih = Bih::build(&bounds, &centers(&bounds), BihOptions::default().with_max_leaf_size(1)).unwrap();
    let cases = [
        // along the top face plane, both signs of zero
        (Ray::new(Vec3::new(-3.0, 1.0, 0.5), Vec3::new(1.0, 0.0, 0.0)), Some(3.0)),
        (Ray::new(Vec3::new(-3.0, 1.0, 0.5), Vec3::new(1.0, -0.0, -0.0)), Some(3.0)),
        // along an edge, from the other side
        (Ray::new(Vec3::new(10.0, 1.0, 1.0), Vec3::new(-1.0, 0.0, 0.0)), Some(3.0)),
        // in the gap plane x = 3 (no box there) straight down: misses; at x = 5 (a face): hits
        (Ray::new(Vec3::new(4.0, 5.0, 0.5), Vec3::NEG_Y), None),
        (Ray::new(Vec3::new(5.0, 5.0, 0.5), Vec3::new(-0.0, -1.0, 0.0)), Some(4.0)),
        // exactly on the shared face x = 1 of boxes 0 and 1
        (Ray::new(Vec3::new(1.0, 5.0, 0.5), Vec3::NEG_Y), Some(4.0)),
        // from inside box 1, out through the others
        (Ray::new(Vec3::new(1.5, 0.5, 0.5), Vec3::new(1.0, 0.1, 0.0)), Some(0.0)),
        // grazing diagonally through the shared edge (1, 1) in the plane z = 0.5
        (Ray::new(Vec3::new(0.0, 2.0, 0.5), Vec3::new(1.0, -1.0, 0.0)), Some(1.0)),
        // a zero-length interval on a face
        (Ray::with_range(Vec3::new(-1.0, 0.5, 0.5), Vec3::X, 6.0, 6.0), Some(6.0)),
    ];
    for (ray, want) in cases {
        assert_eq!(brute(&bounds, &ray), want, "brute force on {ray:?}");
        assert_eq!(bih.closest_hit(&ray, box_hit(&bounds)).map(|h| h.t), want, "{ray:?}");
    }
    // invalid rays miss without calling the closure
    for ray in [
        Ray::new(Vec3::ZERO, Vec3::ZERO),
        Ray::new(Vec3::splat(f32::NAN), Vec3::X),
        Ray::with_range(Vec3::ZERO, Vec3::X, 2.0, 1.0),
    ] {
        assert_eq!(bih.closest_hit(&ray, |_, _| panic!("intersected for an invalid ray")), None);
    }
}

#[test]
fn tiny_direction_components_do_not_lose_hits() {
    let bounds = random_boxes(5, 800);
    let bih = Bih::build(&bounds, &centers(&bounds), BihOptions::default()).unwrap();
    let mut rng = Rng(6);
    let rays: Vec<Ray> = (0..500)
        .map(|k| {
            let mut d =
                Vec3::new(rng.range(-1.0, 1.0) as f32, rng.range(-1.0, 1.0) as f32, rng.range(-1.0, 1.0) as f32);
            // a subnormal component whose reciprocal overflows
            d[k % 3] = if k % 2 == 0 { 1e-45 } else { -1e-40 };
            Ray::new(rng.point(-12.0, 12.0).as_vec3(), d)
        })
        .collect();
    assert_agrees(&bih, &bounds, &rays);
}

#[test]
fn validate_catches_broken_trees() {
    let bounds = random_boxes(7, 200);
    let bih = Bih::build(&bounds, &centers(&bounds), BihOptions::default()).unwrap();
    bih.validate(&bounds).unwrap();
    let interior = bih.nodes.iter().position(|n| !n.is_leaf()).unwrap();
    let leaf = bih.nodes.iter().position(|n| n.is_leaf() && n.primitive_count() > 0).unwrap();
    type Edit = Box<dyn Fn(&mut Bih)>;
    let breaks: Vec<(&str, Edit)> = vec![
        ("clip plane inside", Box::new(move |b: &mut Bih| b.nodes[interior].clip[0] -= 0.5)),
        ("right plane inside", Box::new(move |b: &mut Bih| b.nodes[interior].clip[1] += 0.5)),
        ("NaN plane", Box::new(move |b: &mut Bih| b.nodes[interior].clip[1] = f32::NAN)),
        ("scene box", Box::new(|b: &mut Bih| b.scene_max[1] -= 1.0)),
        ("child out of range", Box::new(move |b: &mut Bih| b.nodes[interior].index = 10_000)),
        ("child before parent", Box::new(|b: &mut Bih| b.nodes[0].index = 0)),
        ("axis 3", Box::new(move |b: &mut Bih| b.nodes[interior].count_or_axis |= 3)),
        ("leaf beyond", Box::new(move |b: &mut Bih| b.nodes[leaf].index = 199)),
        ("leaf emptied", Box::new(move |b: &mut Bih| b.nodes[leaf].count_or_axis = 0)),
        ("repeated primitive", Box::new(|b: &mut Bih| b.primitive_indices[0] = b.primitive_indices[1])),
        ("primitive out of range", Box::new(|b: &mut Bih| b.primitive_indices[0] = 200)),
        ("lost entry", Box::new(|b: &mut Bih| b.primitive_indices.pop().map(drop).unwrap_or(()))),
        ("orphan", Box::new(|b: &mut Bih| b.nodes.push(BihNode::leaf(0, 1)))),
    ];
    for (what, edit) in breaks {
        let mut broken = bih.clone();
        edit(&mut broken);
        assert!(broken.validate(&bounds).is_err(), "{what} not caught");
    }
    // moved bounds break the planes
    let mut moved = bounds.clone();
    moved[17] = Aabb::around(Point3::new(50.0, 0.0, 0.0), 1.0);
    assert!(bih.validate(&moved).is_err());

    // the lazy tree: a primitive removed from a pending list, a plane moved
    let lazy = LazyBih::build(&bounds, &centers(&bounds), BihOptions::default()).unwrap();
    lazy.validate(&bounds).unwrap();
    lazy.root_node().unwrap().pending.lock().unwrap().as_mut().unwrap().primitives.pop();
    assert!(matches!(lazy.validate(&bounds).unwrap_err().problem, Invariant::Unreferenced { .. }));
    let mut lazy = LazyBih::build(&bounds, &centers(&bounds), BihOptions::default()).unwrap();
    lazy.expand_all();
    if let Some(Expansion::Interior { clip, .. }) = lazy.root.as_mut().unwrap().expansion.get_mut() {
        clip[0] = f32::NEG_INFINITY;
    }
    let error = lazy.validate(&bounds).unwrap_err();
    assert!(matches!(error.problem, Invariant::PrimitiveOutsideClip { .. }));
    assert_eq!(error.structure, "lazy-bih");
}

#[test]
fn refit_keeps_topology_and_stays_exact() {
    let mut bounds = random_boxes(8, 1000);
    let mut bih = Bih::build(&bounds, &centers(&bounds), BihOptions::default()).unwrap();
    let topology: Vec<(u32, u32)> = bih.nodes.iter().map(|n| (n.index, n.count_or_axis)).collect();
    let mut rng = Rng(9);
    for b in &mut bounds {
        let jump = if rng.unit() < 0.05 { 8.0 } else { 0.5 };
        let offset = rng.point(-jump, jump);
        *b = Aabb::new(b.min + offset, b.max + offset + DVec3::splat(rng.range(0.0, 0.3)));
    }
    assert!(bih.validate(&bounds).is_err());
    bih.refit(&bounds).unwrap();
    bih.validate(&bounds).unwrap();
    assert_eq!(topology, bih.nodes.iter().map(|n| (n.index, n.count_or_axis)).collect::<Vec<_>>());
    assert_agrees(&bih, &bounds, &rays_for(&bounds, 10, 1500));
    // the lazy BIH starts over
    let mut lazy =
        LazyBih::build(&random_boxes(8, 1000), &centers(&random_boxes(8, 1000)), BihOptions::default()).unwrap();
    lazy.expand_all();
    Accelerator::refit(&mut lazy, &bounds, &centers(&bounds)).unwrap();
    assert_eq!(lazy.lazy_stats().expanded, 0);
    lazy.validate(&bounds).unwrap();
    assert_agrees(&lazy, &bounds, &rays_for(&bounds, 11, 500));
}

#[test]
fn lazy_bih_under_many_threads_matches_the_eager_bih() {
    let bounds = random_boxes(12, 6000);
    let centroids = centers(&bounds);
    for options in [BihOptions::default(), BihOptions::paper(), BihOptions::default().with_max_leaf_size(1)] {
        let eager = Bih::build(&bounds, &centroids, options).unwrap();
        let rays = rays_for(&bounds, 13, 20_000);
        let want: Vec<Option<Hit>> = rays.iter().map(|r| eager.closest_hit(r, box_hit(&bounds))).collect();
        let want_any: Vec<Option<Hit>> = rays.iter().map(|r| eager.any_hit(r, box_hit(&bounds))).collect();
        let lazy = LazyBih::build(&bounds, &centroids, options).unwrap();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(8).build().unwrap();
        let (got, got_any) = pool.install(|| {
            use rayon::prelude::*;
            // small batches so that threads meet at the same unexpanded nodes
            let got: Vec<Option<Hit>> =
                rays.par_iter().with_max_len(16).map(|r| lazy.closest_hit(r, box_hit(&bounds))).collect();
            let any: Vec<Option<Hit>> =
                rays.par_iter().with_max_len(16).map(|r| lazy.any_hit(r, box_hit(&bounds))).collect();
            (got, any)
        });
        assert_eq!(got, want, "closest hits differ");
        assert_eq!(got_any, want_any, "any hits differ (same tree, same order: the same first hit)");
        lazy.validate(&bounds).unwrap();
        let partial = lazy.lazy_stats();
        assert_eq!(partial.expanded, lazy.expanded_nodes());
        assert_eq!(partial.nodes, partial.expanded + partial.pending);
        lazy.expand_all();
        let full = lazy.lazy_stats();
        assert_eq!(full.pending, 0);
        assert_eq!(full.nodes, eager.nodes.len());
        lazy.validate(&bounds).unwrap();
        assert_eq!(lazy.stats().nodes, eager.stats().nodes);
        assert_eq!(lazy.stats().depth, eager.stats().depth);
        assert_eq!(lazy.to_bih(), eager);
    }
}

#[test]
fn box_queries_and_nearest_expand_the_lazy_tree_as_needed() {
    let bounds = random_boxes(14, 2000);
    let lazy = LazyBih::build(&bounds, &centers(&bounds), BihOptions::default()).unwrap();
    let query = Aabb::around(Point3::new(2.0, 1.0, -3.0), 1.5);
    let mut got = Vec::new();
    lazy.for_each_overlapping(&bounds, &query, |p| got.push(p));
    got.sort_unstable();
    let want: Vec<u32> = (0..2000).filter(|&p| bounds[p as usize].overlaps(&query)).collect();
    assert_eq!(got, want);
    let p = Point3::new(-4.0, 7.0, 1.0);
    let nearest = lazy.nearest(p, f64::INFINITY, |q| bounds[q as usize].distance_squared_to(p).sqrt()).unwrap();
    let best = bounds.iter().map(|b| b.distance_squared_to(p).sqrt()).min_by(f64::total_cmp).unwrap();
    assert_eq!(nearest.distance, best);
    let stats = lazy.lazy_stats();
    assert!(
        stats.pending > 0 && stats.expanded < stats.nodes,
        "a local query should leave most of the tree unbuilt: {stats:?}"
    );
}

#[test]
fn empty_space_cuts_test_fewer_primitives_and_their_empty_leaves_are_never_entered() {
    // small boxes scattered sparsely: leaves of the paper's build are far larger than their boxes
    let bounds: Vec<Aabb> = random_boxes(15, 3000).iter().map(|b| Aabb::around(b.center() * 5.0, 0.2)).collect();
    let centroids = centers(&bounds);
    let paper = Bih::build(&bounds, &centroids, BihOptions::paper()).unwrap();
    let cut = Bih::build(&bounds, &centroids, BihOptions::default()).unwrap();
    assert!(paper.nodes.iter().all(|n| !n.is_leaf() || n.primitive_count() > 0));
    let empty: Vec<u32> = (0..cut.nodes.len() as u32)
        .filter(|&i| cut.nodes[i as usize].is_leaf() && cut.nodes[i as usize].primitive_count() == 0)
        .collect();
    assert!(!empty.is_empty());
    cut.validate(&bounds).unwrap();
    let rays = rays_for(&bounds, 16, 3000);
    assert_agrees(&cut, &bounds, &rays);
    let work = |bih: &Bih| {
        let mut stats = crate::TraversalStats::default();
        for ray in &rays {
            bih.closest_hit_with_stats(ray, &mut stats, box_hit(&bounds));
        }
        stats.primitives_tested
    };
    let (paper_work, cut_work) = (work(&paper), work(&cut));
    assert!(cut_work * 4 < paper_work * 3, "cuts: {cut_work} primitive tests, paper: {paper_work}");
    // an empty leaf's plane is infinite: a tree whose empty leaves would panic when entered still works
    let mut poisoned = cut.clone();
    for &i in &empty {
        poisoned.nodes[i as usize].index = u32::MAX; // entering would slice out of range
    }
    assert_agrees(&poisoned, &bounds, &rays);
    let mut found = Vec::new();
    poisoned.for_each_overlapping(&bounds, &Aabb::around(Point3::ZERO, 20.0), |p| found.push(p));
    assert!(!found.is_empty());
}
