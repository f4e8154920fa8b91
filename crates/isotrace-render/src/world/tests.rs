use super::*;
use crate::shape::Sphere;

#[test]
fn offset_origins_leave_the_surface_at_any_scale() {
    for scale in [1e-3f32, 1.0, 1e3, 1e5] {
        let p = Vec3::new(0.7, -0.3, 0.2) * scale;
        let n = Vec3::new(0.0, 1.0, 0.0);
        let q = offset_origin(p, n);
        assert!(q.y > p.y && q.x == p.x && q.z == p.z, "{scale}");
        // a few float steps, not a fixed distance
        assert!(q.y - p.y < 1e-3 * scale.max(1.0));
    }
}

#[test]
fn many_objects_go_under_a_bvh_and_answer_as_one_by_one() {
    let camera =
        crate::Camera::look_at(Vec3::new(0.0, 0.0, 10.0), Vec3::ZERO, Vec3::Y, 40.0, crate::FovAxis::X).unwrap();
    let white = Material::Diffuse { reflectance: Vec3::splat(0.5) };
    let objects: Vec<Object> = (0..30)
        .map(|i| Object {
            shape: Shape::Sphere(Sphere::new(Vec3::new((i % 6) as f32 - 2.5, (i / 6) as f32 - 2.0, 0.0), 0.4).unwrap()),
            material: white,
            emission: None,
        })
        .collect();
    let with = World::new(objects.clone(), camera).unwrap();
    assert!(with.bvh.is_some());
    let without = World { bvh: None, flat: Flat::new(&objects), ..with.clone() };
    for i in 0..400 {
        let x = (i % 20) as f32 * 0.35 - 3.5;
        let y = (i / 20) as f32 * 0.3 - 3.0;
        let ray = Ray::new(Vec3::new(x, y, 10.0), Vec3::new(0.01 * x, 0.0, -1.0));
        assert_eq!(with.intersect(&ray), without.intersect(&ray), "{i}");
        assert_eq!(with.occluded(&ray), without.occluded(&ray));
    }
}

#[test]
fn the_flat_intersector_agrees_with_each_shape_s_own_test() {
    // cubes four to a lane-wise slab test, rectangles eight to a parallelogram test: the answers
    // must be each shape's own
    use crate::shape::{Cuboid, Rectangle};
    use glam::{Affine3A, Mat3};
    let camera =
        crate::Camera::look_at(Vec3::new(0.0, 0.0, 10.0), Vec3::ZERO, Vec3::Y, 40.0, crate::FovAxis::X).unwrap();
    let white = Material::Diffuse { reflectance: Vec3::splat(0.5) };
    let shapes = vec![
        Shape::Cuboid(
            Cuboid::new(Affine3A::from_mat3_translation(
                Mat3::from_rotation_y(0.3) * Mat3::from_diagonal(Vec3::new(0.3, 0.6, 0.3)),
                Vec3::new(-0.3, -0.4, -0.3),
            ))
            .unwrap(),
        ),
        Shape::Cuboid(
            Cuboid::new(Affine3A::from_mat3_translation(
                Mat3::from_rotation_x(-0.5)
                    * Mat3::from_rotation_z(0.2)
                    * Mat3::from_diagonal(Vec3::new(0.2, 0.3, 0.4)),
                Vec3::new(0.4, 0.3, 0.2),
            ))
            .unwrap(),
        ),
        Shape::Rectangle(Rectangle::new(Affine3A::from_translation(Vec3::new(0.0, 0.0, -1.0))).unwrap()),
        Shape::Rectangle(
            Rectangle::new(Affine3A::from_mat3_translation(Mat3::from_rotation_x(1.3), Vec3::new(0.0, -1.0, 0.0)))
                .unwrap(),
        ),
        Shape::Sphere(Sphere::new(Vec3::new(0.5, -0.5, 0.5), 0.25).unwrap()),
    ];
    let objects: Vec<Object> =
        shapes.into_iter().map(|shape| Object { shape, material: white, emission: None }).collect();
    let scene = World::new(objects.clone(), camera).unwrap();
    assert!(scene.bvh.is_none() && scene.flat.groups.len() == 1 && scene.flat.boxes.len() == 1);
    let mut rng = isotrace_geom::test_random::SplitMix(17);
    let mut uniform = || rng.unit_f32() * 2.0 - 1.0;
    let (mut hits, mut cube_hits) = (0, 0);
    for _ in 0..20_000 {
        let o = Vec3::new(uniform(), uniform(), uniform()) * 1.5;
        let d = Vec3::new(uniform(), uniform(), uniform());
        let ray = Ray::new(o, d);
        let mut want: Option<(u32, crate::shape::ShapeHit)> = None;
        let mut r = ray;
        for (k, obj) in objects.iter().enumerate() {
            if let Some(h) = obj.shape.intersect(&r) {
                r.tmax = h.t;
                want = Some((k as u32, h));
            }
        }
        let got = scene.intersect(&ray);
        match (want, got) {
            (None, None) => {}
            (Some((k, h)), Some(g)) => {
                assert!((g.t - h.t).abs() <= 1e-4 * h.t.max(1.0), "{ray:?}: {} vs {}", g.t, h.t);
                // the same object and normal, except where two surfaces are at the same distance
                if (g.t - h.t).abs() < 1e-6 && g.object == k {
                    assert!((g.normal - h.normal).length() < 1e-4, "{ray:?}");
                }
                hits += 1;
                cube_hits += usize::from(k < 2);
            }
            (w, g) => panic!("{ray:?}: shapes {w:?}, flat {g:?}"),
        }
        assert_eq!(scene.occluded(&ray), want.is_some());
    }
    assert!(hits > 5000 && cube_hits > 1000, "{hits} {cube_hits}");
}

#[test]
fn bad_materials_are_refused_with_the_object_named() {
    let camera = crate::Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, 40.0, crate::FovAxis::X).unwrap();
    let sphere = Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0).unwrap());
    let bad =
        Object { shape: sphere, material: Material::Diffuse { reflectance: Vec3::new(1.2, 0.0, 0.0) }, emission: None };
    let ok = Object { material: Material::Diffuse { reflectance: Vec3::splat(0.5) }, ..bad.clone() };
    let err = World::new(vec![ok.clone(), bad], camera).unwrap_err().to_string();
    assert!(err.contains("object 1") && err.contains("reflectance"), "{err}");
    let nan = Object { emission: Some(Vec3::new(f32::NAN, 0.0, 0.0)), ..ok.clone() };
    assert!(World::new(vec![nan], camera).is_err());
    let field = isotrace_field::Field::shape(isotrace_field::Shape::Sphere { radius: 1.0 });
    let glowing = Object {
        shape: Shape::Implicit(std::sync::Arc::new(crate::Implicit::new(field).unwrap())),
        emission: Some(Vec3::ONE),
        ..ok.clone()
    };
    assert!(World::new(vec![glowing], camera).unwrap_err().to_string().contains("area light"));
    let glass = Object { material: Material::Dielectric { ior: -1.0 }, ..ok };
    assert!(World::new(vec![glass], camera).is_err());
}
