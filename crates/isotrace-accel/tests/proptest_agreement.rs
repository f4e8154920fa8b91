//! proptest: every structure agrees with brute force on arbitrary small scenes and rays.

mod testbase;

use glam::{DVec3, Vec3};
use isotrace_accel::Ray;
use isotrace_geom::Aabb;
use proptest::prelude::*;
use testbase::{Scene, Shape, all_structures, check_agreement, check_spatial_queries};

fn coordinate() -> impl Strategy<Value = f64> {
    // Integers and halves often, so faces coincide and rays graze; any value otherwise.
    prop_oneof![(-8i32..8).prop_map(|i| f64::from(i) * 0.5), -8.0f64..8.0]
}

fn point() -> impl Strategy<Value = DVec3> {
    (coordinate(), coordinate(), coordinate()).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

fn shape() -> impl Strategy<Value = Shape> {
    let half = (0.0f64..2.0, 0.0f64..2.0, 0.0f64..2.0).prop_map(|(x, y, z)| DVec3::new(x, y, z));
    prop_oneof![
        (point(), 0.01f64..2.0).prop_map(|(center, radius)| Shape::Sphere { center, radius }),
        (point(), half).prop_map(|(c, h)| Shape::Cuboid(Aabb::new(c - h, c + h))),
    ]
}

fn ray() -> impl Strategy<Value = Ray> {
    let origin = (coordinate(), coordinate(), coordinate());
    // Components from {-1, 0, 1} often (axis-parallel and diagonal rays), any otherwise.
    let component = prop_oneof![(-1i32..=1).prop_map(|i| i as f32), -1.0f32..1.0];
    let direction = (component.clone(), component.clone(), component);
    let interval =
        prop_oneof![Just((0.0f32, f32::INFINITY)), (0.0f32..5.0, 0.0f32..10.0).prop_map(|(a, b)| (a, a + b))];
    (origin, direction, interval).prop_map(|((x, y, z), (dx, dy, dz), (tmin, tmax))| {
        Ray::with_range(DVec3::new(x, y, z).as_vec3(), Vec3::new(dx, dy, dz), tmin, tmax)
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn every_structure_agrees_with_brute_force(shapes in prop::collection::vec(shape(), 0..60), rays in prop::collection::vec(ray(), 1..40)) {
        let scene = Scene::new("proptest", shapes);
        for (name, build) in all_structures() {
            let structure = build(&scene.bounds, &scene.centroids).map_err(|e| TestCaseError::fail(format!("{name}: {e}")))?;
            structure.validate(&scene.bounds).map_err(|e| TestCaseError::fail(format!("{name}: {e}")))?;
            check_agreement(structure.as_ref(), &scene, &rays).map_err(|e| TestCaseError::fail(format!("{name}: {e}")))?;
            check_spatial_queries(structure.as_ref(), &scene, 1, 10).map_err(|e| TestCaseError::fail(format!("{name}: {e}")))?;
        }
    }
}
