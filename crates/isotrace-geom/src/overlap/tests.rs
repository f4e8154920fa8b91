use super::*;
use crate::test_random::SplitMix;

fn random_volume(random: &mut SplitMix, kind: usize) -> BoundingVolume {
    match kind {
        0 => {
            let (p, q) = (random.point(-2.0, 2.0), random.point(-2.0, 2.0));
            BoundingVolume::Box(Aabb::new(p.min(q), p.max(q)))
        }
        1 => BoundingVolume::Sphere(BoundingSphere::new(random.point(-2.0, 2.0), random.range(0.05, 1.5))),
        _ => BoundingVolume::Cylinder(BoundingCylinder::new(
            random.point(-2.0, 2.0),
            random.point(-2.0, 2.0),
            random.range(0.05, 1.0),
        )),
    }
}

/// Random points of the solid volume, a third of them on its boundary.
fn sample(volume: &BoundingVolume, random: &mut SplitMix, n: usize) -> Vec<Point3> {
    (0..n)
        .map(|i| match volume {
            BoundingVolume::Box(b) => {
                let mut p = b.min + b.size() * random.point(0.0, 1.0);
                if i % 3 == 0 {
                    let k = i % 6 / 2;
                    p[k] = if i % 2 == 0 { b.min[k] } else { b.max[k] };
                }
                p
            }
            BoundingVolume::Sphere(s) => {
                let radius = if i % 3 == 0 { s.radius } else { s.radius * random.unit().cbrt() };
                s.center + random.direction() * radius
            }
            BoundingVolume::Cylinder(c) => {
                let (u, v) = c.axis().any_orthonormal_pair();
                let angle = random.range(0.0, std::f64::consts::TAU);
                let rho = if i % 3 == 0 { c.radius } else { c.radius * random.unit().sqrt() };
                c.start + (c.end - c.start) * random.unit() + (u * angle.cos() + v * angle.sin()) * rho
            }
        })
        .collect()
}

#[test]
fn all_pairs_agree_with_sampling() {
    let mut random = SplitMix(61);
    for a_kind in 0..3 {
        for b_kind in 0..3 {
            let (mut overlapping, mut apart) = (0, 0);
            for _ in 0..400 {
                let a = random_volume(&mut random, a_kind);
                let b = random_volume(&mut random, b_kind);
                let reported = a.overlaps(&b);
                assert_eq!(reported, b.overlaps(&a), "not symmetric: {a:?} {b:?}");
                let samples_a = sample(&a, &mut random, 1500);
                let samples_b = sample(&b, &mut random, 1500);
                let gap_a = samples_a.iter().map(|p| b.distance_squared_to(*p)).fold(f64::INFINITY, f64::min);
                let gap_b = samples_b.iter().map(|p| a.distance_squared_to(*p)).fold(f64::INFINITY, f64::min);
                let sampled_gap = gap_a.min(gap_b).sqrt();
                if sampled_gap == 0.0 {
                    assert!(reported, "a shared point was sampled but no overlap reported: {a:?} {b:?}");
                }
                if reported {
                    // The sampled gap over-estimates the true one by at most the sampling resolution.
                    assert!(sampled_gap < 0.3, "overlap reported with a sampled gap of {sampled_gap}: {a:?} {b:?}");
                    overlapping += 1;
                } else {
                    apart += 1;
                }
            }
            assert!(overlapping > 40 && apart > 40, "{a_kind} {b_kind}: {overlapping} {apart}");
        }
    }
}

#[test]
fn gjk_distance_matches_exact_distances() {
    let mut random = SplitMix(67);
    for _ in 0..2000 {
        let a = BoundingSphere::new(random.point(-3.0, 3.0), random.range(0.1, 1.0));
        let b = BoundingSphere::new(random.point(-3.0, 3.0), random.range(0.1, 1.0));
        let exact = (a.center.distance(b.center) - a.radius - b.radius).max(0.0);
        let (lower, upper) = gjk_distance_bounds(|d| a.support(d), |d| b.support(d), 1e-9, f64::INFINITY);
        assert!(lower <= exact + 1e-9 && upper >= exact - 1e-9, "{lower} {upper} {exact}");
        if exact > 1e-6 {
            assert!(upper - lower <= 1e-6, "{lower} {upper} {exact}");
        }
        // Box–box: the per-axis gaps.
        let (p, q, r, s) =
            (random.point(-2.0, 2.0), random.point(-2.0, 2.0), random.point(-2.0, 2.0), random.point(-2.0, 2.0));
        let (x, y) =
            (BoundingVolume::Box(Aabb::new(p.min(q), p.max(q))), BoundingVolume::Box(Aabb::new(r.min(s), r.max(s))));
        let (bx, by) = (x.bounds(), y.bounds());
        let exact = (bx.min - by.max).max(by.min - bx.max).max(DVec3::ZERO).length();
        let (lower, upper) = gjk_distance_bounds(|d| x.support(d), |d| y.support(d), 1e-9, f64::INFINITY);
        assert!(lower <= exact + 1e-9 && upper >= exact - 1e-9, "{lower} {upper} {exact}");
    }
}

#[test]
fn supports_lie_in_their_volumes_even_along_the_axis() {
    let mut random = SplitMix(71);
    for _ in 0..2000 {
        let volume = random_volume(&mut random, 2);
        let BoundingVolume::Cylinder(c) = volume else { unreachable!() };
        // Directions along the axis up to rounding, and random ones.
        for d in [c.axis(), -c.axis(), c.axis() * 0.03 + DVec3::splat(1e-17), random.direction()] {
            let s = volume.support(d);
            assert!(volume.distance_squared_to(s) < 1e-20, "{c:?} {d} {s}");
        }
    }
}

#[test]
fn near_contact_is_decided_at_the_tolerance() {
    // Parallel cylinders side by side, crossed cylinders, and a cylinder against a box face.
    for gap in [-1e-3, -1e-7, 1e-7, 1e-3] {
        let a = BoundingCylinder::new(Point3::ZERO, Point3::new(0.0, 0.0, 3.0), 1.0);
        let b = BoundingCylinder::new(Point3::new(1.5 + gap, 0.0, 0.5), Point3::new(1.5 + gap, 0.0, 2.0), 0.5);
        assert_eq!(a.overlaps_cylinder(&b), gap < 0.0, "parallel, gap {gap}");
        let crossed = BoundingCylinder::new(Point3::new(1.5 + gap, -2.0, 1.0), Point3::new(1.5 + gap, 2.0, 1.0), 0.5);
        assert_eq!(a.overlaps_cylinder(&crossed), gap < 0.0, "crossed, gap {gap}");
        let face = Aabb::new(Point3::new(1.0 + gap, -0.5, 1.0), Point3::new(2.0, 0.5, 2.0));
        assert_eq!(a.overlaps_aabb(&face), gap < 0.0, "box face, gap {gap}");
        let cap = Aabb::new(Point3::new(-0.5, -0.5, 3.0 + gap), Point3::new(0.5, 0.5, 4.0));
        assert_eq!(a.overlaps_aabb(&cap), gap < 0.0, "box on cap, gap {gap}");
        let corner = Aabb::new(Point3::splat(std::f64::consts::FRAC_1_SQRT_2 + gap).with_z(1.0), Point3::splat(3.0));
        assert_eq!(a.overlaps_aabb(&corner), gap < 0.0, "box corner, gap {gap}");
        let sphere = BoundingSphere::new(Point3::new(0.0, 0.0, 3.5 + gap), 0.5);
        assert_eq!(a.overlaps_sphere(&sphere), gap < 0.0, "sphere on cap, gap {gap}");
    }
    // Identical and nested volumes overlap; an empty box overlaps nothing.
    let c = BoundingCylinder::new(Point3::ZERO, Point3::Z, 1.0);
    assert!(c.overlaps_cylinder(&c) && c.overlaps_aabb(&Aabb::around(Point3::new(0.0, 0.0, 0.5), 0.1)));
    assert!(!c.overlaps_aabb(&Aabb::EMPTY) && !Aabb::EMPTY.overlaps_sphere(&BoundingSphere::new(Point3::ZERO, 1.0)));
    // Degenerate cylinders (a disk, a segment) still work.
    let disk = BoundingCylinder::new(Point3::ZERO, Point3::ZERO, 1.0);
    let segment = BoundingCylinder::new(Point3::new(-1.0, 0.5, 0.0), Point3::new(1.0, 0.5, 0.0), 0.0);
    assert!(disk.overlaps_cylinder(&segment));
    assert!(!disk.overlaps_cylinder(&BoundingCylinder::new(
        Point3::new(0.0, 0.0, 0.1),
        Point3::new(0.0, 0.0, 1.0),
        0.0
    )));
}
