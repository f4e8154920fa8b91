use super::*;
use crate::test_random::SplitMix;
use glam::Vec3;
use proptest::prelude::*;

fn holds(c: &BoundingCylinder, p: Point3) -> bool {
    c.distance_squared_to(p) <= 1e-20
}

/// Random points of a cylinder (interior and rim).
fn sample_cylinder(c: &BoundingCylinder, random: &mut SplitMix, n: usize) -> Vec<Point3> {
    let axis = c.axis();
    let (u, v) = axis.any_orthonormal_pair();
    (0..n)
        .map(|i| {
            let angle = random.range(0.0, std::f64::consts::TAU);
            let rho = if i % 2 == 0 { c.radius } else { c.radius * random.unit().sqrt() };
            let s = if i % 3 == 0 { if i % 2 == 0 { 0.0 } else { 1.0 } } else { random.unit() };
            c.start + (c.end - c.start) * s + (u * angle.cos() + v * angle.sin()) * rho
        })
        .collect()
}

fn random_cylinder(random: &mut SplitMix) -> BoundingCylinder {
    BoundingCylinder::new(random.point(-2.0, 2.0), random.point(-2.0, 2.0), random.range(0.05, 1.0))
}

#[test]
fn fit_recovers_a_sampled_cylinder() {
    let mut random = SplitMix(51);
    let truth = BoundingCylinder::new(Point3::new(1.0, 2.0, 3.0), Point3::new(-4.0, 0.0, 8.0), 0.7);
    let points = sample_cylinder(&truth, &mut random, 5000);
    let c = BoundingCylinder::fit(&points).unwrap();
    assert!(points.iter().all(|&p| holds(&c, p)));
    assert!(c.axis().dot(truth.axis()).abs() > 0.999);
    assert!((c.radius - 0.7).abs() < 0.05 && (c.length() - truth.length()).abs() < 0.1);
}

#[test]
fn degenerate_fits() {
    assert!(BoundingCylinder::fit(&[]).is_none());
    let one = BoundingCylinder::fit(&[Point3::ONE]).unwrap();
    assert!(holds(&one, Point3::ONE) && one.radius < 1e-9 && one.length() < 1e-9);
    let line: Vec<Point3> = (0..5).map(|i| Point3::new(0.0, i as f64, 0.0)).collect();
    let c = BoundingCylinder::fit(&line).unwrap();
    assert!(c.radius < 1e-9 && (c.length() - 4.0).abs() < 1e-9);
}

#[test]
fn union_holds_both() {
    let mut random = SplitMix(53);
    for _ in 0..300 {
        let (a, b) = (random_cylinder(&mut random), random_cylinder(&mut random));
        let u = a.union(&b);
        for p in sample_cylinder(&a, &mut random, 200).into_iter().chain(sample_cylinder(&b, &mut random, 200)) {
            assert!(holds(&u, p), "{a:?} {b:?} {u:?} {p}");
        }
    }
}

#[test]
fn bounds_are_exact() {
    let mut random = SplitMix(57);
    for _ in 0..200 {
        let c = random_cylinder(&mut random);
        let b = c.bounds();
        let points = sample_cylinder(&c, &mut random, 4000);
        let sampled = Aabb::from_points(points.iter().copied());
        assert!(points.iter().all(|&p| b.expanded(1e-12).contains(p)));
        assert!((b.min - sampled.min).max_element() < 0.05 && (sampled.max - b.max).max_element() < 0.05);
    }
}

#[test]
fn ray_interval_cases_and_sampling() {
    let c = BoundingCylinder::new(Point3::ZERO, Point3::new(0.0, 0.0, 2.0), 1.0);
    // Along the axis, from below, from inside, beside it, across the side.
    let (enter, exit) = c.ray_interval(&Ray::new(Vec3::new(0.0, 0.0, -1.0), Vec3::Z)).unwrap();
    assert!((enter - 1.0).abs() < 1e-12 && (exit - 3.0).abs() < 1e-12);
    let (enter, exit) = c.ray_interval(&Ray::new(Vec3::new(0.0, 0.0, 1.0), Vec3::X)).unwrap();
    assert!(enter == 0.0 && (exit - 1.0).abs() < 1e-12);
    assert!(c.ray_interval(&Ray::new(Vec3::new(1.5, 0.0, -1.0), Vec3::Z)).is_none());
    assert!(c.ray_interval(&Ray::new(Vec3::new(-5.0, 0.0, 3.0), Vec3::X)).is_none());
    for bad in [Vec3::ZERO, Vec3::splat(f32::NAN)] {
        assert!(c.ray_interval(&Ray::new(Vec3::ZERO, bad)).is_none());
    }
    let mut random = SplitMix(59);
    for _ in 0..2000 {
        let c = random_cylinder(&mut random);
        let ray = Ray::new(random.point_f32(-4.0, 4.0), random.direction().as_vec3());
        let interval = c.ray_interval(&ray);
        for i in 0..200 {
            let t = i as f64 * 0.05;
            let p = ray.origin.as_dvec3() + ray.direction.as_dvec3() * t;
            let (axial, radial) = c.local(p);
            let inside = axial > 1e-9 && axial < c.length() - 1e-9 && radial < c.radius - 1e-9;
            let (enter, exit) = interval.unwrap_or((f64::INFINITY, f64::NEG_INFINITY));
            let in_interval = enter <= t + 1e-9 && t <= exit + 1e-9;
            assert!(!inside || in_interval, "{c:?} {ray:?} t {t}");
            let clearly_outside = c.distance_squared_to(p) > 1e-12;
            assert!(!(clearly_outside && enter + 1e-6 < t && t < exit - 1e-6), "{c:?} {ray:?} t {t}");
        }
    }
}

proptest! {
    #[test]
    fn fits_hold_every_point(coordinates in proptest::collection::vec(-100.0f64..100.0, 3..300)) {
        let points: Vec<Point3> = coordinates.chunks_exact(3).map(|c| Point3::new(c[0], c[1], c[2])).collect();
        let c = BoundingCylinder::fit(&points).unwrap();
        for p in &points {
            prop_assert!(c.distance_squared_to(*p) <= 1e-18, "{:?} {}", c, p);
        }
        let triangles: Vec<Triangle> = points.chunks_exact(3)
            .map(|p| Triangle::new(p[0].as_vec3(), p[1].as_vec3(), p[2].as_vec3())).collect();
        if let Some(t) = BoundingCylinder::fit_triangles(&triangles) {
            prop_assert!(triangle_vertices(&triangles).iter().all(|p| t.distance_squared_to(*p) <= 1e-18));
        }
    }
}
