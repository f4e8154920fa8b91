use super::*;
use crate::test_random::SplitMix;
use glam::Vec3;
use proptest::prelude::*;

fn holds_all(s: &BoundingSphere, points: &[Point3]) -> bool {
    points.iter().all(|p| p.distance(s.center) <= s.radius * (1.0 + 1e-12) + 1e-12)
}

#[test]
fn welzl_matches_brute_force_on_tiny_sets() {
    let mut random = SplitMix(17);
    for n in 1..=7 {
        for _ in 0..300 {
            let points: Vec<Point3> = (0..n).map(|_| random.point(-1.0, 1.0)).collect();
            let exact = BoundingSphere::fit(&points).unwrap();
            let brute = smallest_holding(&points);
            assert!(holds_all(&exact, &points));
            assert!((exact.radius - brute.radius).abs() <= 1e-9, "n {n}: {} vs {}", exact.radius, brute.radius);
        }
    }
}

#[test]
fn degenerate_sets() {
    // All equal, collinear, coplanar.
    let same = [Point3::ONE; 5];
    assert_eq!(BoundingSphere::fit(&same).unwrap(), BoundingSphere::new(Point3::ONE, 0.0));
    let line: Vec<Point3> = (0..10).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
    let s = BoundingSphere::fit(&line).unwrap();
    assert!((s.radius - 4.5).abs() < 1e-12 && (s.center.x - 4.5).abs() < 1e-12);
    let square: Vec<Point3> = (0..4).map(|i| Point3::new((i & 1) as f64, (i >> 1) as f64, 0.0)).collect();
    let s = BoundingSphere::fit(&square).unwrap();
    assert!((s.radius - 0.5f64.sqrt()).abs() < 1e-12);
    assert!(BoundingSphere::fit(&[]).is_none() && BoundingSphere::fit_fast(&[]).is_none());
}

#[test]
fn union_holds_both_and_is_tight() {
    let mut random = SplitMix(23);
    for _ in 0..2000 {
        let a = BoundingSphere::new(random.point(-2.0, 2.0), random.range(0.0, 2.0));
        let b = BoundingSphere::new(random.point(-2.0, 2.0), random.range(0.0, 2.0));
        let u = a.union(&b);
        assert!(u.contains_sphere(&a) && u.contains_sphere(&b));
        let lower = 0.5 * (a.center.distance(b.center) + a.radius + b.radius);
        assert!(u.radius <= lower.max(a.radius).max(b.radius) * (1.0 + 1e-12));
    }
    let big = BoundingSphere::new(Point3::ZERO, 3.0);
    let small = BoundingSphere::new(Point3::X, 1.0);
    assert_eq!(big.union(&small), big);
    assert_eq!(small.union(&big), big);
}

#[test]
fn ray_interval_cases() {
    let s = BoundingSphere::new(Point3::new(0.0, 0.0, 5.0), 1.0);
    let (enter, exit) = s.ray_interval(&Ray::new(Vec3::ZERO, Vec3::Z)).unwrap();
    assert!((enter - 4.0).abs() < 1e-12 && (exit - 6.0).abs() < 1e-12);
    // From inside: enters at tmin.
    let (enter, exit) = s.ray_interval(&Ray::new(Vec3::new(0.0, 0.0, 5.0), Vec3::X * 2.0)).unwrap();
    assert!(enter == 0.0 && (exit - 0.5).abs() < 1e-12);
    assert!(s.ray_interval(&Ray::new(Vec3::ZERO, -Vec3::Z)).is_none());
    assert!(s.ray_interval(&Ray::new(Vec3::new(0.0, 1.5, 0.0), Vec3::Z)).is_none());
    for bad in [Vec3::ZERO, Vec3::splat(f32::NAN)] {
        assert!(s.ray_interval(&Ray::new(Vec3::ZERO, bad)).is_none());
    }
    // Far away, small sphere: the precise discriminant still finds it.
    let far = BoundingSphere::new(Point3::new(0.0, 0.0, 1e6), 1e-2);
    assert!(far.ray_interval(&Ray::new(Vec3::ZERO, Vec3::Z)).is_some());
}

#[test]
fn ray_interval_agrees_with_sampling() {
    let mut random = SplitMix(29);
    for _ in 0..2000 {
        let s = BoundingSphere::new(random.point(-2.0, 2.0), random.range(0.1, 1.5));
        let ray = Ray::new(random.point_f32(-4.0, 4.0), random.direction().as_vec3());
        let interval = s.ray_interval(&ray);
        for i in 0..200 {
            let t = i as f64 * 0.05;
            let p = ray.origin.as_dvec3() + ray.direction.as_dvec3() * t;
            let inside = p.distance(s.center) < s.radius - 1e-9;
            if inside {
                let (enter, exit) = interval.expect("a sampled point inside, but a miss");
                assert!(enter <= t + 1e-9 && t <= exit + 1e-9);
            }
        }
    }
}

proptest! {
    #[test]
    fn fits_hold_every_point_and_welzl_is_no_larger(
        coordinates in proptest::collection::vec(-100.0f64..100.0, 3..300)
    ) {
        let points: Vec<Point3> = coordinates.chunks_exact(3).map(|c| Point3::new(c[0], c[1], c[2])).collect();
        let exact = BoundingSphere::fit(&points).unwrap();
        let fast = BoundingSphere::fit_fast(&points).unwrap();
        prop_assert!(holds_all(&exact, &points) && holds_all(&fast, &points));
        prop_assert!(exact.radius <= fast.radius * (1.0 + 1e-9));
        let triangles: Vec<Triangle> = points.chunks_exact(3)
            .map(|p| Triangle::new(p[0].as_vec3(), p[1].as_vec3(), p[2].as_vec3())).collect();
        if let Some(t) = BoundingSphere::fit_triangles(&triangles) {
            prop_assert!(holds_all(&t, &triangle_vertices(&triangles)));
        }
    }
}
