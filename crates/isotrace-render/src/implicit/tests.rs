use super::*;
use isotrace_field::{Blobby, Kernel, Shape, Transform};
use isotrace_geom::test_random::SplitMix;

/// The reference: φ sampled at `n` points along the clipped ray, the first change of sign
/// bisected (in f64).
fn dense(field: &Field, bounds: &Aabb, ray: &Ray, n: usize) -> Option<f64> {
    let (a, b) = bounds.ray_interval(ray)?;
    let (o, d) = (ray.origin.as_dvec3(), ray.direction.as_dvec3());
    let at = |t: f64| field.value(o + t * d);
    let inside = at(a) < 0.0;
    let mut prev = a;
    for k in 1..=n {
        let t = a + (b - a) * k as f64 / n as f64;
        if (at(t) < 0.0) != inside {
            let (mut lo, mut hi) = (prev, t);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if (at(mid) < 0.0) == inside { lo = mid } else { hi = mid }
            }
            return Some(0.5 * (lo + hi));
        }
        prev = t;
    }
    None
}

fn random_blobs(rng: &mut SplitMix, count: usize) -> Field {
    let mut blobby = Blobby::new(0.5);
    for _ in 0..count {
        let c = Point3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        let kernel = [Kernel::SoftObject, Kernel::Metaball, Kernel::Cubic][(rng.unit() * 3.0) as usize % 3];
        blobby.add_ball(c, rng.range(0.3, 0.8), 1.0, kernel);
    }
    Field::Blobby(blobby)
}

/// Both marchings find the same hits as the reference (the shared test base of the ray
/// casters).
#[test]
fn hits_agree_with_dense_sampling_on_random_blob_scenes() {
    for marching in [Marching::Segment, Marching::Sphere] {
        agree_with_dense_sampling(marching);
    }
}

fn agree_with_dense_sampling(marching: Marching) {
    let mut rng = SplitMix(5);
    let (mut hits, mut rays) = (0, 0);
    for scene in 0..12 {
        let field = random_blobs(&mut rng, 3 + scene);
        let surface = Implicit::new(field.clone()).unwrap().with_marching(marching);
        let bounds = surface.bounds();
        for _ in 0..150 {
            let o = Vec3::new(rng.range(-3.0, 3.0) as f32, rng.range(-3.0, 3.0) as f32, rng.range(-3.0, 3.0) as f32);
            let target =
                Vec3::new(rng.range(-1.2, 1.2) as f32, rng.range(-1.2, 1.2) as f32, rng.range(-1.2, 1.2) as f32);
            let ray = Ray::new(o, target - o);
            let want = dense(&field, &bounds, &ray, 20_000);
            let (got, _) = surface.intersect(&ray);
            rays += 1;
            match (want, got) {
                (None, None) => {}
                (Some(w), Some(g)) => {
                    assert!((w - g.t).abs() <= 1e-5 * w.abs().max(1.0), "{marching:?}, scene {scene}: {w} vs {}", g.t);
                    let p = ray.origin.as_dvec3() + g.t * ray.direction.as_dvec3();
                    assert!(field.value(p).abs() < 1e-6, "φ = {} at the hit", field.value(p));
                    hits += 1;
                }
                (w, g) => panic!("{marching:?}, scene {scene}, ray {ray:?}: dense sampling {w:?}, marching {g:?}"),
            }
        }
    }
    assert!(hits > rays / 4, "{hits} of {rays}");
}

#[test]
fn grazing_rays_are_neither_missed_nor_invented() {
    // a sphere SDF of radius 1: a ray at distance h from the center hits iff h < 1
    let surface = Implicit::new(Field::shape(Shape::Sphere { radius: 1.0 })).unwrap();
    for &h in &[0.0, 0.5, 0.99, 0.9999, 0.999_999, 1.000_001, 1.0001, 1.01, 1.5] {
        for k in 0..8 {
            let angle = k as f64 * 0.7;
            let side = Vector3::new(angle.cos(), angle.sin(), 0.0);
            let o = (side * h + Vector3::new(0.0, 0.0, 4.0)).as_vec3();
            let ray = Ray::new(o, -Vec3::Z);
            let (hit, cost) = surface.intersect(&ray);
            let steps = cost.steps;
            let expected = h < 1.0;
            assert_eq!(hit.is_some(), expected, "h = {h}, k = {k}");
            if let Some(hit) = hit {
                let want = 4.0 - (1.0 - h * h).sqrt();
                // the f32 origin rounds h, which moves a grazing hit along the ray by about
                // δh / √(1 − h²)
                let slack = 1e-6 + 1e-7 / (1.0 - h * h).max(1e-12).sqrt();
                assert!((hit.t - want).abs() < slack, "h {h}: {} vs {want}", hit.t);
                assert!((hit.normal.length() - 1.0).abs() < 1e-9);
            }
            // a ray within the tolerance of the surface walks it a tolerance at a time
            assert!(steps < 10_000, "h = {h}: {steps} steps");
            if (h - 1.0f64).abs() > 0.01 {
                assert!(steps < 200, "h = {h}: {steps} steps");
            }
        }
    }
}

/// Where φ crosses 0 going from `center` along +x (bisection; φ < 0 at the center).
fn surface_radius(field: &Field, center: Point3) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if field.value(center + Vector3::new(mid, 0.0, 0.0)) < 0.0 { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

#[test]
fn grazing_rays_on_a_blob_both_marchings() {
    // one ball of a blobby field: its surface is the sphere where the kernel falls to the
    // threshold, at a radius found here by bisection along a radius
    for kernel in [Kernel::Cubic, Kernel::Metaball, Kernel::SoftObject] {
        let mut blobby = Blobby::new(0.5);
        blobby.add_ball(Point3::ZERO, 1.0, 1.0, kernel);
        let field = Field::Blobby(blobby);
        let r = surface_radius(&field, Point3::ZERO);
        for marching in [Marching::Segment, Marching::Sphere] {
            let surface = Implicit::new(field.clone()).unwrap().with_marching(marching);
            for &f in &[0.0, 0.5, 0.99, 0.9999, 1.0001, 1.01, 1.5] {
                let h = f * r;
                let ray = Ray::new(Vec3::new(h as f32, 0.0, 4.0), -Vec3::Z);
                let (hit, cost) = surface.intersect(&ray);
                assert_eq!(hit.is_some(), f < 1.0, "{kernel:?} {marching:?} h = {h}");
                if let Some(hit) = hit {
                    let h = f64::from(h as f32);
                    let want = 4.0 - (r * r - h * h).sqrt();
                    assert!((hit.t - want).abs() < 1e-5, "{kernel:?} {marching:?} h {h}: {} vs {want}", hit.t);
                }
                assert!(cost.evaluations <= cost.steps + 1, "{cost:?}");
            }
        }
    }
}

#[test]
fn rays_through_empty_space_are_not_evaluated() {
    // two balls far apart: a ray between them crosses the field's box but no support
    let mut blobby = Blobby::new(0.5);
    blobby.add_ball(Point3::new(-3.0, 0.0, 0.0), 1.0, 1.0, Kernel::Cubic);
    blobby.add_ball(Point3::new(3.0, 0.0, 0.0), 1.0, 1.0, Kernel::Cubic);
    let field = Field::Blobby(blobby);
    let r = surface_radius(&field, Point3::new(3.0, 0.0, 0.0));
    let surface = Implicit::new(field).unwrap();
    let between = Ray::new(Vec3::new(0.0, 0.0, 4.0), -Vec3::Z);
    assert!(surface.bounds().ray_interval(&between).is_some());
    let (hit, cost) = surface.intersect(&between);
    assert_eq!((hit, cost.evaluations), (None, 0));
    // along the x axis: the empty middle is jumped, both surfaces are found
    // from the middle along x: the empty stretch is jumped and the far ball found
    for (origin, want) in [(0.0, 3.0 - r), (-10.0, 7.0 - r), (-1.0, 4.0 - r)] {
        let (hit, cost) = surface.intersect(&Ray::new(Vec3::new(origin, 0.0, 0.0), Vec3::X));
        let t = hit.map(|h| h.t).unwrap_or(f64::NAN);
        assert!((t - want).abs() < 1e-6 && cost.evaluations < 20, "from {origin}: {t} vs {want}, {cost:?}");
    }
}

#[test]
fn csg_and_transformed_fields_and_rays_from_inside() {
    // a unit box minus a sphere of radius 1.2: from outside along z through the center the
    // ray meets nothing until the corners... aim at a corner region instead
    let part = Field::shape(Shape::Box { half_extents: Vector3::splat(1.0) })
        .difference(Field::shape(Shape::Sphere { radius: 1.2 }), 0.0);
    let surface = Implicit::new(part.clone()).unwrap();
    let ray = Ray::new(Vec3::new(0.95, 0.95, 3.0), -Vec3::Z);
    let (hit, _) = surface.intersect(&ray);
    assert!((hit.unwrap().t - 2.0).abs() < 1e-6);
    let through_middle = Ray::new(Vec3::new(0.0, 0.0, 3.0), -Vec3::Z);
    assert!(surface.intersect(&through_middle).0.is_none());
    // transformed: the same sphere moved and scaled
    let moved = Field::shape(Shape::Sphere { radius: 1.0 }).transformed(Transform {
        translation: Vector3::new(2.0, 0.0, 0.0),
        scale: 0.5,
        ..Transform::default()
    });
    let s = Implicit::new(moved).unwrap();
    let (h, _) = s.intersect(&Ray::new(Vec3::new(2.0, 0.0, 5.0), -Vec3::Z));
    assert!((h.unwrap().t - 4.5).abs() < 1e-6);
    // from inside a sphere: the way out
    let ball = Implicit::new(Field::shape(Shape::Sphere { radius: 1.0 })).unwrap();
    let (out, _) = ball.intersect(&Ray::new(Vec3::ZERO, Vec3::X));
    let out = out.unwrap();
    assert!((out.t - 1.0).abs() < 1e-6 && (out.normal - Vector3::X).length() < 1e-6);
    // NaN and zero-length rays hit nothing
    assert!(ball.intersect(&Ray::new(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::X)).0.is_none());
    assert!(ball.intersect(&Ray::new(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO)).0.is_none());
}

/// The over-relaxed march of distance fields finds what dense sampling finds, on random rays at
/// a smoothly blended part with holes (thin walls, concave corners).
#[test]
fn relaxed_distance_fields_agree_with_dense_sampling() {
    let plate = Field::shape(Shape::RoundBox { half_extents: Vector3::new(1.0, 0.15, 0.8), rounding: 0.05 });
    let hole = |x: f64| {
        Field::shape(Shape::Cylinder { radius: 0.2, half_height: 1.0 })
            .transformed(Transform { translation: Vector3::new(x, 0.0, 0.0), ..Transform::default() })
    };
    let ring = Field::shape(Shape::Torus { major: 0.5, minor: 0.08 })
        .transformed(Transform { translation: Vector3::new(0.0, 0.25, 0.0), ..Transform::default() });
    let field = plate.difference(hole(-0.5), 0.0).difference(hole(0.5), 0.05).union(ring, 0.1);
    let surface = Implicit::new(field.clone()).unwrap();
    assert!(surface.distance_only);
    let bounds = surface.bounds();
    let mut rng = SplitMix(9);
    let mut hits = 0;
    for _ in 0..600 {
        let o = Vec3::new(rng.range(-3.0, 3.0) as f32, rng.range(-3.0, 3.0) as f32, rng.range(-3.0, 3.0) as f32);
        let target = Vec3::new(rng.range(-1.1, 1.1) as f32, rng.range(-0.4, 0.4) as f32, rng.range(-0.9, 0.9) as f32);
        let ray = Ray::new(o, target - o);
        let (got, _) = surface.intersect(&ray);
        match (dense(&field, &bounds, &ray, 20_000), got) {
            (None, None) => {}
            (Some(w), Some(g)) => {
                assert!((w - g.t).abs() <= 1e-5 * w.abs().max(1.0), "{ray:?}: {w} vs {}", g.t);
                hits += 1;
            }
            (w, g) => panic!("{ray:?}: dense sampling {w:?}, marching {g:?}"),
        }
    }
    assert!(hits > 150, "{hits}");
}

#[test]
fn an_unbounded_or_empty_solid_is_refused() {
    let everything =
        Field::shape(Shape::Sphere { radius: 1.0 }).difference(Field::shape(Shape::Sphere { radius: 2.0 }), 0.0);
    assert!(Implicit::new(everything).is_err());
}

#[test]
fn a_batch_gives_each_ray_what_it_gets_alone() {
    let mut rng = SplitMix(41);
    let surface = Implicit::new(random_blobs(&mut rng, 12)).unwrap();
    let rays: Vec<Ray> = (0..1000)
        .map(|_| {
            let origin = rng.point_f32(-3.0, 3.0);
            let toward = rng.point_f32(-0.5, 0.5);
            Ray::new(origin, toward - origin)
        })
        .collect();
    let hits = surface.intersect_many(rays.len(), |i| rays[i]);
    assert_eq!((hits.t.len(), hits.normals.len(), hits.costs.len()), (1000, 1000, 1000));
    let mut hit = 0;
    for (i, ray) in rays.iter().enumerate() {
        let (alone, cost) = surface.intersect(ray);
        assert_eq!(hits.costs[i], cost, "ray {i}");
        match alone {
            Some(h) => {
                hit += 1;
                assert_eq!((hits.t[i], hits.normals[i]), (h.t, h.normal.to_array()), "ray {i}");
            }
            None => assert_eq!((hits.t[i], hits.normals[i]), (f64::INFINITY, [0.0; 3]), "ray {i}"),
        }
    }
    assert!(hit > 100 && hit < 1000, "{hit} of 1000 rays hit: the scene should be neither missed nor filled");
}
