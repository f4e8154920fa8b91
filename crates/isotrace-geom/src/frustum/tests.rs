use super::*;
use crate::test_random::SplitMix;

struct Camera {
    eye: Point3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    half_height: f64,
    aspect: f64,
    near: f64,
    far: f64,
}

fn random_camera(random: &mut SplitMix) -> (Camera, Frustum) {
    let eye = random.point(-5.0, 5.0);
    let forward = random.direction();
    let up_hint = random.direction();
    let fov = random.range(0.2, 2.5);
    let aspect = random.range(0.5, 2.5);
    let near = random.range(0.0, 1.0);
    let far = near + random.range(0.5, 20.0);
    let frustum = Frustum::perspective(eye, forward * 3.0, up_hint, fov, aspect, near, far).unwrap();
    let right = forward.cross(up_hint).normalize();
    let camera =
        Camera { eye, forward, right, up: right.cross(forward), half_height: (0.5 * fov).tan(), aspect, near, far };
    (camera, frustum)
}

/// A uniformly random point of the frustum's camera-space description (independent of its planes).
fn point_inside(c: &Camera, random: &mut SplitMix) -> Point3 {
    let depth = random.range(c.near, c.far);
    let x = random.range(-1.0, 1.0) * c.half_height * c.aspect * depth;
    let y = random.range(-1.0, 1.0) * c.half_height * depth;
    c.eye + c.forward * depth + c.right * x + c.up * y
}

/// Whether `p` is in the frustum by its camera-space description.
fn inside_by_description(c: &Camera, p: Point3) -> bool {
    let d = p - c.eye;
    let depth = d.dot(c.forward);
    let tolerance = 1e-9;
    depth >= c.near - tolerance
        && depth <= c.far + tolerance
        && d.dot(c.right).abs() <= c.half_height * c.aspect * depth + tolerance
        && d.dot(c.up).abs() <= c.half_height * depth + tolerance
}

#[test]
fn planes_match_the_camera_description() {
    let mut random = SplitMix(81);
    for _ in 0..200 {
        let (camera, frustum) = random_camera(&mut random);
        for _ in 0..100 {
            let p = camera.eye + random.direction() * random.range(0.0, 30.0);
            let by_planes = frustum.contains(p);
            let near_boundary = frustum.planes.iter().any(|plane| plane.signed_distance(p).abs() < 1e-9);
            if !near_boundary {
                assert_eq!(by_planes, inside_by_description(&camera, p), "{p}");
            }
            assert!(frustum.contains(point_inside(&camera, &mut random)));
        }
    }
}

#[test]
fn never_culls_a_volume_holding_a_point_inside() {
    let mut random = SplitMix(83);
    for _ in 0..300 {
        let (camera, frustum) = random_camera(&mut random);
        for _ in 0..100 {
            let p = point_inside(&camera, &mut random);
            let (low, high) = (random.point(0.0, 3.0), random.point(0.0, 3.0));
            let aabb = Aabb::new(p - low, p + high);
            assert_ne!(frustum.classify_aabb(&aabb), Visibility::Outside, "{aabb:?}");
            let radius = random.range(0.01, 3.0);
            let sphere = BoundingSphere::new(p + random.direction() * radius * random.unit(), radius);
            assert_ne!(frustum.classify_sphere(&sphere), Visibility::Outside, "{sphere:?}");
        }
    }
}

#[test]
fn outside_and_inside_are_certain() {
    let mut random = SplitMix(87);
    let (mut outside, mut inside) = (0, 0);
    for _ in 0..200 {
        let (camera, frustum) = random_camera(&mut random);
        for _ in 0..100 {
            let center = camera.eye + random.direction() * random.range(0.0, 25.0);
            let aabb = Aabb::around(center, random.range(0.01, 2.0));
            let sphere = BoundingSphere::new(center, random.range(0.01, 2.0));
            let aabb_class = frustum.classify_aabb(&aabb);
            let sphere_class = frustum.classify_sphere(&sphere);
            for _ in 0..50 {
                let q = aabb.min + aabb.size() * random.point(0.0, 1.0);
                let r = sphere.center + random.direction() * sphere.radius * random.unit().cbrt();
                if aabb_class == Visibility::Outside {
                    assert!(!frustum.contains(q));
                }
                if aabb_class == Visibility::Inside {
                    assert!(frustum.contains(q));
                }
                if sphere_class == Visibility::Outside {
                    assert!(!frustum.contains(r));
                }
                if sphere_class == Visibility::Inside {
                    assert!(frustum.contains(r));
                }
            }
            outside += usize::from(aabb_class == Visibility::Outside);
            inside += usize::from(aabb_class == Visibility::Inside);
        }
    }
    assert!(outside > 1000 && inside > 100, "{outside} {inside}");
}

#[test]
fn degenerate_descriptions_and_inputs() {
    let (eye, f, up) = (Point3::ZERO, -DVec3::Z, DVec3::Y);
    assert!(Frustum::perspective(eye, DVec3::ZERO, up, 1.0, 1.0, 0.1, 10.0).is_none());
    assert!(Frustum::perspective(eye, f, f, 1.0, 1.0, 0.1, 10.0).is_none());
    assert!(Frustum::perspective(eye, f, up, 0.0, 1.0, 0.1, 10.0).is_none());
    assert!(Frustum::perspective(eye, f, up, std::f64::consts::PI, 1.0, 0.1, 10.0).is_none());
    assert!(Frustum::perspective(eye, f, up, 1.0, 0.0, 0.1, 10.0).is_none());
    assert!(Frustum::perspective(eye, f, up, 1.0, 1.0, 10.0, 1.0).is_none());
    assert!(Frustum::perspective(eye, f, up, 1.0, f64::NAN, 0.1, 10.0).is_none());
    assert!(Plane::new(DVec3::ZERO, 1.0).is_none() && Plane::new(DVec3::X, f64::NAN).is_none());
    // No far plane.
    let open = Frustum::perspective(eye, f, up, 1.0, 1.0, 0.1, f64::INFINITY).unwrap();
    assert!(open.contains(Point3::new(0.0, 0.0, -1e12)));
    let frustum = Frustum::perspective(eye, f, up, 1.0, 1.0, 0.1, 10.0).unwrap();
    assert_eq!(frustum.classify_aabb(&Aabb::EMPTY), Visibility::Outside);
    assert_eq!(frustum.classify_aabb(&Aabb::EVERYTHING), Visibility::Intersecting);
    // From planes: the unit cube [0, 1]³.
    let cube = Frustum::from_planes([
        Plane::new(DVec3::X, 0.0).unwrap(),
        Plane::new(-DVec3::X, 1.0).unwrap(),
        Plane::new(DVec3::Y, 0.0).unwrap(),
        Plane::new(-DVec3::Y, 1.0).unwrap(),
        Plane::new(DVec3::Z * 2.0, 0.0).unwrap(),
        Plane::new(-DVec3::Z * 2.0, 2.0).unwrap(),
    ]);
    assert!(cube.contains(Point3::splat(0.5)) && !cube.contains(Point3::splat(1.5)));
    assert_eq!(cube.classify_sphere(&BoundingSphere::new(Point3::splat(0.5), 0.5)), Visibility::Inside);
    assert_eq!(cube.classify_sphere(&BoundingSphere::new(Point3::splat(0.5), 0.6)), Visibility::Intersecting);
    assert!(!cube.may_see_sphere(&BoundingSphere::new(Point3::splat(3.0), 0.5)));
    assert!(cube.may_see_aabb(&Aabb::around(Point3::ZERO, 0.1)));
}

#[test]
fn bounding_box_holds_the_frustum_and_is_its_corners_box() {
    let mut random = SplitMix(5);
    for _ in 0..200 {
        let (c, frustum) = random_camera(&mut random);
        let hull = frustum.bounding_box().expect("a frustum with a far plane is bounded");
        // the box of the eight corners from the camera description
        let mut want = Aabb::EMPTY;
        for depth in [c.near, c.far] {
            for (sx, sy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
                let x = sx * c.half_height * c.aspect * depth;
                let y = sy * c.half_height * depth;
                want = want.including(c.eye + c.forward * depth + c.right * x + c.up * y);
            }
        }
        let tolerance = 1e-6 * (1.0 + want.diagonal());
        assert!(
            (hull.min - want.min).abs().max_element() < tolerance
                && (hull.max - want.max).abs().max_element() < tolerance
        );
        for _ in 0..50 {
            assert!(hull.contains(point_inside(&c, &mut random)));
        }
    }
    // A cube given by planes is its own box; a slab, an open pyramid or a half-space are unbounded.
    let plane = |n: DVec3, o: f64| Plane::new(n, o).unwrap();
    let cube = Frustum::from_planes([
        plane(DVec3::X, 0.0),
        plane(-DVec3::X, 1.0),
        plane(DVec3::Y, 0.0),
        plane(-DVec3::Y, 1.0),
        plane(DVec3::Z, 0.0),
        plane(-DVec3::Z, 1.0),
    ]);
    let hull = cube.bounding_box().unwrap();
    assert!(
        (hull.min - Point3::ZERO).abs().max_element() < 1e-8 && (hull.max - Point3::ONE).abs().max_element() < 1e-8
    );
    let slab = Frustum::from_planes([
        plane(DVec3::X, 0.0),
        plane(-DVec3::X, 1.0),
        plane(DVec3::Y, 0.0),
        plane(-DVec3::Y, 1.0),
        plane(DVec3::X, 0.0),
        plane(-DVec3::X, 1.0),
    ]);
    assert_eq!(slab.bounding_box(), None);
    let open = Frustum::perspective(Point3::ZERO, -DVec3::Z, DVec3::Y, 1.0, 1.0, 0.1, f64::INFINITY).unwrap();
    assert_eq!(open.bounding_box(), None);
    let half = Frustum::from_planes([plane(DVec3::X, 0.0); 6]);
    assert_eq!(half.bounding_box(), None);
}
