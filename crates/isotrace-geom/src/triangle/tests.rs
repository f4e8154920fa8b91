use super::*;
use crate::Triangle4;
use crate::test_random::SplitMix;

/// The octahedron with vertices on the axes at distance `scale`, outward-wound, closed.
fn octahedron(scale: f32, center: Vec3) -> (Vec<Vec3>, Vec<Triangle>) {
    let v = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z].map(|p| p * scale + center);
    let faces = [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
    (v.to_vec(), faces.iter().map(|f| Triangle::new(v[f[0]], v[f[1]], v[f[2]])).collect())
}

/// A cube of `n × n` squares per face, each split into two triangles, with vertices shared exactly.
fn subdivided_cube(n: usize, scale: f32, center: Vec3) -> (Vec<Vec3>, Vec<Triangle>) {
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    let coordinate = |i: usize| (i as f32 / n as f32 * 2.0 - 1.0) * scale;
    for axis in 0..3 {
        for side in [-1.0f32, 1.0] {
            let (ua, va) = ((axis + 1) % 3, (axis + 2) % 3);
            let point = |i: usize, j: usize| {
                let mut p = Vec3::ZERO;
                p[axis] = side * scale;
                p[ua] = coordinate(i);
                p[va] = coordinate(j);
                p + center
            };
            for i in 0..n {
                for j in 0..n {
                    let (p00, p10, p01, p11) = (point(i, j), point(i + 1, j), point(i, j + 1), point(i + 1, j + 1));
                    vertices.extend([p00, p10, p01, p11]);
                    triangles.push(Triangle::new(p00, p10, p11));
                    triangles.push(Triangle::new(p00, p11, p01));
                }
            }
        }
    }
    (vertices, triangles)
}

fn hits(triangles: &[Triangle], ray: &Ray) -> Vec<TriangleHit> {
    let sheared = ShearedRay::new(ray);
    triangles.iter().filter_map(|t| t.intersect(&sheared)).collect()
}

/// Points on every edge of every triangle (vertices, midpoints, random points).
fn edge_targets(triangles: &[Triangle], random: &mut SplitMix) -> Vec<Vec3> {
    let mut targets = Vec::new();
    for t in triangles {
        for (p, q) in [(t.a, t.b), (t.b, t.c), (t.c, t.a)] {
            targets.push(p);
            targets.push((p + q) * 0.5);
            let s = random.unit() as f32;
            targets.push(p + (q - p) * s);
        }
    }
    targets
}

#[test]
fn closed_meshes_are_watertight_through_edges_and_vertices() {
    let mut random = SplitMix(7);
    let meshes = [
        octahedron(1.0, Vec3::ZERO),
        octahedron(3.7, Vec3::new(0.3, -1.1, 2.9)),
        subdivided_cube(3, 1.0, Vec3::ZERO),
        subdivided_cube(4, 2.3, Vec3::new(-5.0, 0.7, 0.1)),
    ];
    let mut rays = 0;
    for (_, triangles) in &meshes {
        let targets = edge_targets(triangles, &mut random);
        let center = triangles.iter().fold(Vec3::ZERO, |s, t| s + t.a) / triangles.len() as f32;
        for target in &targets {
            // From the center and from random points near it, through the edge point.
            for k in 0..4 {
                let origin = if k == 0 { center } else { center + random.point_f32(-0.3, 0.3) };
                let ray = Ray::new(origin, *target - origin);
                assert!(!hits(triangles, &ray).is_empty(), "ray from inside slipped through: {ray:?}");
                rays += 1;
                // The line from outside through the same points must enter and leave.
                let outside = Ray::new(origin - (*target - origin) * 20.0, *target - origin);
                assert!(hits(triangles, &outside).len() >= 2, "ray from outside slipped through: {outside:?}");
            }
        }
        // Random rays from inside.
        for _ in 0..2000 {
            let origin = center + random.point_f32(-0.3, 0.3);
            let ray = Ray::new(origin, random.direction().as_vec3());
            assert!(!hits(triangles, &ray).is_empty());
        }
    }
    assert!(rays > 1000);
}

#[test]
fn agrees_with_f64_reference_away_from_edges() {
    let mut random = SplitMix(11);
    let mut compared = 0;
    for _ in 0..20000 {
        let triangle =
            Triangle::new(random.point_f32(-2.0, 2.0), random.point_f32(-2.0, 2.0), random.point_f32(-2.0, 2.0));
        let origin = random.point_f32(-4.0, 4.0);
        // Half the rays aim at a random point of the plane near the triangle, so that many hit.
        let direction = if random.unit() < 0.5 {
            let (u, v) = (random.range(-0.2, 1.2) as f32, random.range(-0.2, 1.2) as f32);
            (triangle.point_at(u, v) - origin) * random.range(0.1, 3.0) as f32
        } else {
            random.direction().as_vec3() * random.range(0.1, 3.0) as f32
        };
        let ray = Ray::new(origin, direction);
        let reference = ray_triangle_reference(&ray, &triangle);
        let hit = triangle.intersect(&ShearedRay::new(&ray));
        // Skip rays within a small margin of an edge (or nearly in the plane), where rounding decides.
        if let Some((_, u, v)) = reference
            && u.min(v).min(1.0 - u - v) < 1e-4
        {
            continue;
        }
        let normal = triangle.normal().as_dvec3().normalize();
        if normal.dot(ray.direction.as_dvec3().normalize()).abs() < 1e-3 || triangle.area() < 1e-3 {
            continue;
        }
        if reference.is_none() {
            // A reference miss near an edge: check the closest barycentric margin of the plane point.
            if let Some(h) = hit {
                let margin = h.u.min(h.v).min(1.0 - h.u - h.v);
                assert!(margin < 1e-4, "hit {h:?} where the reference misses");
            }
            continue;
        }
        let (t, u, v) = reference.unwrap();
        let h = hit.expect("reference hits away from edges");
        assert!((f64::from(h.t) - t).abs() <= 1e-5 * t.abs().max(1.0), "t {} vs {t}", h.t);
        assert!((f64::from(h.u) - u).abs() < 1e-4 && (f64::from(h.v) - v).abs() < 1e-4);
        compared += 1;
    }
    assert!(compared > 2000, "{compared}");
}

#[test]
fn degenerate_inputs_do_not_panic_and_miss() {
    let triangle = Triangle::new(Vec3::new(-1.0, -1.0, 1.0), Vec3::new(1.0, -1.0, 1.0), Vec3::new(0.0, 1.0, 1.0));
    for direction in [Vec3::ZERO, Vec3::splat(f32::NAN), Vec3::new(0.0, 0.0, f32::INFINITY)] {
        assert_eq!(triangle.intersect(&ShearedRay::new(&Ray::new(Vec3::ZERO, direction))), None);
    }
    assert_eq!(triangle.intersect(&ShearedRay::new(&Ray::new(Vec3::splat(f32::NAN), Vec3::Z))), None);
    // Zero-area triangles: a point and a segment.
    let point = Triangle::new(Vec3::Z, Vec3::Z, Vec3::Z);
    let segment = Triangle::new(Vec3::new(-1.0, 0.0, 1.0), Vec3::Z, Vec3::new(1.0, 0.0, 1.0));
    for t in [point, segment] {
        assert_eq!(t.intersect(&ShearedRay::new(&Ray::new(Vec3::ZERO, Vec3::Z))), None);
        assert_eq!(t.area(), 0.0);
    }
    // A direction so small that its reciprocal overflows, or that t does: no hit (its t cannot be
    // given; the kd-tree and the grid once reported t = inf as a hit, the other structures a miss).
    // Just inside f32's range, the hit is there.
    let far = Triangle::new(Vec3::new(-1.0, -1.0, 1e4), Vec3::new(1.0, -1.0, 1e4), Vec3::new(0.0, 1.0, 1e4));
    for (t, z) in [(&triangle, 1e-40), (&triangle, 1e-45), (&far, 1e-36)] {
        let ray = ShearedRay::new(&Ray::new(Vec3::ZERO, Vec3::new(0.0, 0.0, z)));
        assert_eq!(t.intersect(&ray), None, "{z}");
        assert_eq!(Triangle4::new(&[*t; 4]).intersect(&ray), None, "{z}");
    }
    let near = ShearedRay::new(&Ray::new(Vec3::ZERO, Vec3::new(0.0, 0.0, 1e-30)));
    let hit = far.intersect(&near).expect("t = 1e34 is in range");
    assert!((hit.t - 1e34).abs() < 1e28, "{hit:?}");
    assert_eq!(Triangle4::new(&[far; 4]).intersect(&near), Some((0, hit)));
    // A ray in the triangle's plane misses.
    let in_plane = Ray::new(Vec3::new(-5.0, 0.0, 1.0), Vec3::X);
    assert_eq!(triangle.intersect(&ShearedRay::new(&in_plane)), None);
    // Range limits: behind the origin or beyond tmax is a miss; exactly at tmax is a hit.
    assert_eq!(triangle.intersect(&ShearedRay::new(&Ray::new(Vec3::splat(0.0).with_z(2.0), Vec3::Z))), None);
    assert_eq!(triangle.intersect(&ShearedRay::new(&Ray::with_range(Vec3::ZERO, Vec3::Z, 0.0, 0.5))), None);
    assert!(triangle.intersect(&ShearedRay::new(&Ray::with_range(Vec3::ZERO, Vec3::Z, 0.0, 1.0))).is_some());
}

#[test]
fn axis_parallel_rays_in_every_direction() {
    let (_, triangles) = octahedron(1.0, Vec3::ZERO);
    for axis in [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z] {
        // Straight through a vertex from the center.
        let h = hits(&triangles, &Ray::new(Vec3::ZERO, axis));
        assert_eq!(h.len(), 4, "{axis}");
        assert!(h.iter().all(|h| h.t == 1.0));
    }
}

proptest::proptest! {
    /// Octahedra with perturbed vertices (still closed and star-shaped around the center): rays from the
    /// center through every vertex, edge midpoint and random edge point hit at least one triangle.
    #[test]
    fn perturbed_octahedra_are_watertight(
        seed in 0u64..u64::MAX,
        scale in 0.01f32..1000.0,
        offset in proptest::array::uniform3(-1000.0f32..1000.0),
    ) {
        let mut random = SplitMix(seed);
        let center = Vec3::from_array(offset);
        let (_, mut triangles) = octahedron(scale, center);
        // Move each of the six vertices by up to 30% of the scale, consistently in every triangle.
        let vertices = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z].map(|p| p * scale + center);
        let moved = vertices.map(|p| p + random.point_f32(-0.3, 0.3) * scale);
        let replace = |p: Vec3| moved[vertices.iter().position(|v| *v == p).unwrap()];
        for t in &mut triangles {
            *t = Triangle::new(replace(t.a), replace(t.b), replace(t.c));
        }
        for target in edge_targets(&triangles, &mut random) {
            let ray = Ray::new(center, target - center);
            proptest::prop_assert!(!hits(&triangles, &ray).is_empty(), "{:?}", ray);
        }
    }
}

#[test]
fn closest_point_agrees_with_dense_sampling() {
    let mut random = SplitMix(17);
    for case in 0..300 {
        let mut corner = || {
            Vec3::new(random.range(-2.0, 2.0) as f32, random.range(-2.0, 2.0) as f32, random.range(-2.0, 2.0) as f32)
        };
        let (a, b) = (corner(), corner());
        // every 10th triangle degenerate: c on the line through a and b
        let c = if case % 10 == 0 { a + (b - a) * 0.3 } else { corner() };
        let triangle = Triangle::new(a, b, c);
        let p = random.point(-3.0, 3.0);
        let (q, u, v) = triangle.closest_point(p);
        // the returned point is the barycentric combination, inside the triangle
        let by_weights = triangle.a.as_dvec3() * (1.0 - u - v) + triangle.b.as_dvec3() * u + triangle.c.as_dvec3() * v;
        assert!((by_weights - q).length() < 1e-9, "case {case}");
        assert!(u >= -1e-12 && v >= -1e-12 && u + v <= 1.0 + 1e-12, "case {case}: {u} {v}");
        // no sample of the triangle is nearer
        let d = (q - p).length();
        let n = 60;
        for i in 0..=n {
            for j in 0..=n - i {
                let (su, sv) = (i as f64 / n as f64, j as f64 / n as f64);
                let s =
                    triangle.a.as_dvec3() * (1.0 - su - sv) + triangle.b.as_dvec3() * su + triangle.c.as_dvec3() * sv;
                assert!((s - p).length() >= d - 1e-9, "case {case}: sample {s} nearer than {q}");
            }
        }
    }
}

proptest::proptest! {
    /// `split_bounds` is conservative and tight: every sample of the triangle inside the part box lies
    /// in the box of its side of the plane (to the rounding of the sample itself), and each box lies
    /// in the part and on its side; planes through a vertex and parts the triangle misses included.
    #[test]
    fn split_bounds_hold_every_part_of_the_triangle_on_its_side(
        seed in 0u64..u64::MAX,
        axis in 0usize..3,
        scale in 0.01f64..1000.0,
        plane_at in 0usize..5,
    ) {
        let mut random = SplitMix(seed);
        let offset = random.point(-1000.0, 1000.0);
        let mut corner = || (random.point(-1.0, 1.0) * scale + offset).as_vec3();
        let triangle = Triangle::new(corner(), corner(), corner());
        let whole = triangle.bounds();
        let size = whole.size();
        // the part: the whole box, or a random box around part of it (possibly beside the triangle)
        let part = if seed % 3 == 0 {
            whole
        } else {
            let (a, b) = (random.point(-0.2, 1.2), random.point(-0.2, 1.2));
            Aabb::new(whole.min + size * a.min(b), whole.min + size * a.max(b))
        };
        let vertex = [triangle.a, triangle.b, triangle.c][plane_at % 3].as_dvec3().to_array()[axis];
        let position = if plane_at < 3 { vertex } else { whole.min[axis] + size[axis] * random.range(-0.1, 1.1) };
        let (below, above) = triangle.split_bounds(axis, position, &part);
        for (side, b) in [(-1.0, below), (1.0, above)] {
            if b.is_empty() {
                continue;
            }
            proptest::prop_assert!(part.min.cmple(b.min).all() && part.max.cmpge(b.max).all(), "{:?} outside {:?}", b, part);
            let on_its_side = if side < 0.0 { b.max[axis] <= position } else { b.min[axis] >= position };
            proptest::prop_assert!(on_its_side, "{:?} crosses the plane {} on {}", b, position, axis);
        }
        let tolerance = 1e-12 * (scale + offset.abs().max_element());
        let n = 40;
        for i in 0..=n {
            for j in 0..=n - i {
                let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                let p = triangle.a.as_dvec3() * (1.0 - u - v) + triangle.b.as_dvec3() * u + triangle.c.as_dvec3() * v;
                if !part.contains(p) {
                    continue;
                }
                for (on_side, b) in [(p[axis] <= position, below), (p[axis] >= position, above)] {
                    if on_side {
                        proptest::prop_assert!(b.expanded(tolerance).contains(p), "{} not in {:?} (plane {} on {})", p, b, position, axis);
                    }
                }
            }
        }
    }
}

#[test]
fn rays_through_edges_whose_f32_edge_functions_cancel_cross_a_closed_mesh_once_per_crossing() {
    for case in crate::test_meshes::edge_cancelling_pyramids() {
        let ray = ShearedRay::new(&case.ray);
        let hits: Vec<f32> = case
            .triangles
            .iter()
            .filter_map(|t| Triangle::new(t[0], t[1], t[2]).intersect(&ray))
            .map(|h| h.t)
            .collect();
        // in through the base (at exactly one of the two triangles sharing the edge), out at a side
        assert_eq!(hits.len(), 2, "{}: hits at {hits:?}", case.name);
        assert!(hits[0] != hits[1], "{}: hits at {hits:?}", case.name);
    }
}
