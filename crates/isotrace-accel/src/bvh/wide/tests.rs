//! The wide BVH's own tests: the lane tests (scalar against AVX2 and against f64), the sorting
//! network, the collapse and spatial splits.

use super::traverse::{LaneRay, LaneTest};
use super::*;
use crate::bvh::{BuildOptions, Bvh};
use crate::{Accelerator, Ray};
use glam::{Vec3, Vec3A};
#[cfg(target_arch = "x86_64")]
use isotrace_geom::cpu::Avx2;

use isotrace_geom::test_random::SplitMix as Rng;

fn unit(rng: &mut Rng) -> f32 {
    rng.unit_f32()
}

#[test]
fn the_avx2_lane_test_equals_the_scalar_one() {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx2) = Avx2::get() {
        let mut s = Rng(3);
        // coordinates on a coarse lattice so rays start on planes and run along faces
        let coordinate = |s: &mut Rng| (unit(s) * 8.0).floor() * 0.5 - 2.0;
        for case in 0..20_000 {
            let mut node = WideNode::EMPTY;
            for lane in 0..WIDTH - (case % 3) {
                let a = [coordinate(&mut s), coordinate(&mut s), coordinate(&mut s)];
                let b = [coordinate(&mut s), coordinate(&mut s), coordinate(&mut s)];
                let min = [a[0].min(b[0]), a[1].min(b[1]), a[2].min(b[2])];
                let max = [a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2])];
                node.set_lane(lane, min, max, 0, 0);
            }
            let o = Vec3::new(coordinate(&mut s), coordinate(&mut s), coordinate(&mut s));
            let pick = |s: &mut Rng| [-1.0, -0.0, 0.0, 1.0, 0.3, -2.5][(unit(s) * 6.0) as usize];
            let d = Vec3::new(pick(&mut s), pick(&mut s), pick(&mut s));
            // tmin negative too: the general error factors, not the fast path for tmin >= 0
            let tmin = [0.0, 0.5, -1.0, 0.0, -0.0][case % 5];
            let ray = Ray::with_range(o, d, tmin, f32::INFINITY);
            if !ray.is_valid() {
                continue;
            }
            let lanes = LaneRay::new(Vec3A::from(o), Vec3A::from(d).recip(), tmin);
            let tmax = if case % 7 == 0 { 1.5 } else { f32::INFINITY };
            let (mut a, mut b) = ([0f32; WIDTH], [0f32; WIDTH]);
            let scalar = lanes.test_scalar(&node, tmax, &mut a);
            let vector = avx2.test(&lanes, &node, tmax, &mut b);
            assert_eq!(scalar, vector, "case {case}: {ray:?} {node:?}");
            for lane in (0..WIDTH).filter(|l| scalar & (1 << l) != 0) {
                assert_eq!(a[lane], b[lane], "case {case} lane {lane}");
            }
        }
    }
}

#[test]
fn the_lane_test_never_misses_a_box_the_ray_meets() {
    // Against the slab test in f64 (where the f32 differences are exact and the quotients
    // nearly so): every box whose exact interval within [tmin, tmax] is not empty is entered,
    // at an entry no later than the exact one. Boxes grazed (an interval of one point), rays on
    // face planes and along faces, both tmin signs, random and lattice coordinates.
    let mut s = Rng(29);
    let coordinate = |s: &mut Rng, lattice: bool| {
        if lattice { (unit(s) * 8.0).floor() * 0.5 - 2.0 } else { unit(s) * 8.0 - 4.0 }
    };
    let mut entered_cases = 0;
    for case in 0..40_000 {
        let lattice = case % 2 == 0;
        let mut node = WideNode::EMPTY;
        for lane in 0..WIDTH {
            let a = [0; 3].map(|_| coordinate(&mut s, lattice));
            let b = [0; 3].map(|_| coordinate(&mut s, lattice));
            node.set_lane(lane, [0, 1, 2].map(|k| a[k].min(b[k])), [0, 1, 2].map(|k| a[k].max(b[k])), 0, 0);
        }
        let o = Vec3::new(coordinate(&mut s, lattice), coordinate(&mut s, lattice), coordinate(&mut s, lattice));
        let d = if case % 3 == 0 {
            // aimed at a corner or an edge midpoint of lane 0's box: grazing rays
            let b = node.lane_box(0);
            let target = if case % 2 == 0 {
                b.min
            } else {
                (b.min + b.max) * 0.5 * glam::DVec3::new(1.0, 1.0, 0.0) + b.max * glam::DVec3::Z
            };
            (target.as_vec3() - o).normalize_or(Vec3::X)
        } else {
            let pick = |s: &mut Rng| [-1.0, -0.0, 0.0, 1.0, 0.3, -2.5, 0.7][(unit(s) * 7.0) as usize];
            Vec3::new(pick(&mut s), pick(&mut s), pick(&mut s))
        };
        let tmin = [0.0, 0.25, -1.0][case % 3];
        let tmax = if case % 5 == 0 { 2.0 } else { f32::INFINITY };
        let ray = Ray::with_range(o, d, tmin, tmax);
        if !ray.is_valid() {
            continue;
        }
        let lanes = LaneRay::new(Vec3A::from(o), Vec3A::from(d).recip(), tmin);
        let mut near = [0f32; WIDTH];
        let mask = lanes.test_scalar(&node, tmax, &mut near);
        #[cfg(target_arch = "x86_64")]
        if let Some(avx2) = Avx2::get() {
            let mut vector_near = [0f32; WIDTH];
            assert_eq!(avx2.test(&lanes, &node, tmax, &mut vector_near), mask);
        }
        for (lane, &entry) in near.iter().enumerate() {
            // the exact interval: an axis the ray is parallel to constrains by the origin's side
            let b = node.lane_box(lane);
            let (mut lo, mut hi) = (f64::from(tmin), f64::from(tmax));
            for k in 0..3 {
                let (ok, dk) = (f64::from(o[k]), f64::from(d[k]));
                if dk == 0.0 {
                    if ok < b.min[k] || ok > b.max[k] {
                        (lo, hi) = (1.0, 0.0);
                    }
                    continue;
                }
                let (t1, t2) = ((b.min[k] - ok) / dk, (b.max[k] - ok) / dk);
                lo = lo.max(t1.min(t2));
                hi = hi.min(t1.max(t2));
            }
            // (a relative slack for the f64 quotients' own rounding)
            let slack = 1e-12 * lo.abs().max(hi.abs()).max(1.0);
            if lo <= hi - slack {
                entered_cases += 1;
                assert!(mask & (1 << lane) != 0, "case {case} lane {lane}: {ray:?} misses {b:?} ({lo}, {hi})");
                assert!(f64::from(entry) <= lo + slack, "case {case} lane {lane}: entry {entry} after {lo}");
            } else if lo <= hi + slack && mask & (1 << lane) == 0 {
                // grazing: an interval of (about) one point must be entered too
                panic!("case {case} lane {lane}: {ray:?} grazes {b:?} at {lo} but is not entered");
            }
        }
    }
    assert!(entered_cases > 10_000, "{entered_cases}");
}

#[test]
fn the_lane_sorting_network_orders_the_hit_lanes_by_entry() {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx2) = Avx2::get() {
        let mut s = Rng(9);
        for case in 0..20_000 {
            let mask = (unit(&mut s) * 256.0) as u32 & 0xff;
            // entries with ties, zeros and infinities among them
            let near: [f32; WIDTH] = std::array::from_fn(|_| match (unit(&mut s) * 10.0) as u32 {
                0 => 0.0,
                1 => 1.5,
                2 => f32::INFINITY,
                _ => unit(&mut s) * 100.0,
            });
            let sorted = avx2.sort(&near, mask).expect("the AVX2 test sorts");
            let n = mask.count_ones() as usize;
            let lanes: Vec<usize> = sorted[..n].iter().map(|&k| (k & 7) as usize).collect();
            let mut want: Vec<usize> = (0..WIDTH).filter(|l| mask & (1 << l) != 0).collect();
            want.sort_by_key(|&l| near[l].to_bits() & !7);
            let mut got = lanes.clone();
            got.sort_unstable();
            assert_eq!(
                got,
                {
                    let mut w = want.clone();
                    w.sort_unstable();
                    w
                },
                "case {case}: every hit lane once"
            );
            for w in lanes.windows(2) {
                assert!(near[w[0]].to_bits() & !7 <= near[w[1]].to_bits() & !7, "case {case}: {near:?} {lanes:?}");
            }
        }
    }
}

#[test]
fn collapse_keeps_every_leaf_and_fills_lanes() {
    let bounds: Vec<Aabb> = (0..1000)
        .map(|i| Aabb::around(Point3::new((i % 10) as f64, (i / 10 % 10) as f64, (i / 100) as f64), 0.4))
        .collect();
    let centroids: Vec<Point3> = bounds.iter().map(Aabb::center).collect();
    let binary = Bvh::build(&bounds, &centroids, BuildOptions::default()).unwrap();
    let wide = WideBvh::from_binary(&binary);
    wide.validate(&bounds).unwrap();
    let binary_leaves = binary.nodes.iter().filter(|n| n.is_leaf()).count();
    assert_eq!(wide.stats().leaves, binary_leaves);
    let lanes: usize = wide.nodes.iter().map(|n| n.child.iter().filter(|&&c| c != EMPTY_LANE).count()).sum();
    assert!(lanes as f64 / wide.nodes.len() as f64 > 4.0, "{lanes} lanes in {} nodes", wide.nodes.len());
    // the lane order: leaves first, then interior children by decreasing area, empty lanes last
    for node in &wide.nodes {
        let used: Vec<usize> = (0..WIDTH).filter(|&l| node.child[l] != EMPTY_LANE).collect();
        assert_eq!(used, (0..used.len()).collect::<Vec<_>>(), "empty lanes last");
        let key = |l: usize| {
            let s = node.lane_box(l).size();
            (node.count[l] == 0, s.x * s.y + s.y * s.z + s.z * s.x)
        };
        for w in used.windows(2) {
            let ((interior_a, area_a), (interior_b, area_b)) = (key(w[0]), key(w[1]));
            assert!(!interior_a || interior_b, "lanes {w:?}: a leaf after an interior child");
            assert!(
                interior_a != interior_b || area_a >= area_b * (1.0 - 1e-6),
                "lanes {w:?}: area {area_a} before {area_b}"
            );
        }
    }
    // a broken box is caught
    let mut broken = wide.clone();
    broken.nodes[0].bounds[3][0] = broken.nodes[0].bounds[0][0];
    assert!(broken.validate(&bounds).is_err());
}

/// Box primitives: the parts of a box on either side of a plane, exactly.
fn clip_box(_: u32, axis: usize, position: f64, part: &Aabb) -> (Aabb, Aabb) {
    part.split(axis, position)
}

#[test]
fn a_spatial_split_tree_repeats_references_validates_and_reports_each_primitive_once() {
    // long bars across a field of small boxes: object splits overlap, spatial ones cut the bars
    let mut rng = Rng(5);
    let mut bounds: Vec<Aabb> = (0..400).map(|_| Aabb::around(rng.point(-10.0, 10.0), 0.3)).collect();
    for _ in 0..40 {
        let c = rng.point(-10.0, 10.0);
        let mut bar = Aabb::around(c, 0.2);
        let axis = rng.next_u64() as usize % 3;
        (bar.min[axis], bar.max[axis]) = (-10.0, 10.0);
        bounds.push(bar);
    }
    let wide = WideBvh::build_spatial(&bounds, crate::bvh::Quality::High.into(), &clip_box).unwrap();
    assert!(wide.split && wide.reference_count() > bounds.len(), "{} references", wide.reference_count());
    assert_eq!(WideBvh::primitive_count(&wide), bounds.len());
    wide.validate(&bounds).unwrap();
    // the parts of a box are the whole box: box queries are complete, and report each primitive once
    for _ in 0..200 {
        let query = Aabb::around(rng.point(-11.0, 11.0), rng.range(0.1, 4.0));
        let mut got = Vec::new();
        wide.for_each_overlapping(&bounds, &query, |p| got.push(p));
        let want: Vec<u32> = (0..bounds.len() as u32).filter(|&p| bounds[p as usize].overlaps(&query)).collect();
        assert_eq!(got, want);
    }
    // rays: the nearest box entry, as brute force finds it
    for _ in 0..500 {
        let origin = rng.point(-12.0, 12.0).as_vec3();
        let ray = Ray::new(origin, (rng.point(-1.0, 1.0) + Point3::splat(1e-3)).as_vec3());
        let entry = |p: u32, ray: &Ray| bounds[p as usize].ray_interval(ray).map(|(near, _)| near as f32);
        let want = (0..bounds.len() as u32).filter_map(|p| entry(p, &ray)).min_by(f32::total_cmp);
        assert_eq!(wide.closest_hit(&ray, entry).map(|h| h.t), want, "{ray:?}");
    }
    // broken split trees are caught: a primitive in no leaf, or twice in one
    let leaf = wide
        .nodes
        .iter()
        .flat_map(|n| (0..WIDTH).map(move |l| (n.child[l], n.count[l])))
        .find(|&(c, n)| c != EMPTY_LANE && c & LEAF_BIT != 0 && n >= 2);
    let (child, _) = leaf.expect("a leaf of two");
    let first = (child & !LEAF_BIT) as usize;
    let mut twice = wide.clone();
    twice.primitive_indices[first + 1] = twice.primitive_indices[first];
    assert!(twice.validate(&bounds).is_err());
    let mut lost = wide.clone();
    for p in lost.primitive_indices.iter_mut().filter(|p| **p == 0) {
        *p = 1;
    }
    assert!(lost.validate(&bounds).is_err());
}
