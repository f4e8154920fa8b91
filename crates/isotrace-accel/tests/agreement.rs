//! Every structure and preset against brute force on the standard scenes and rays.

mod testbase;

use glam::DVec3;
use isotrace_geom::Aabb;
use testbase::{Rng, Scene, Shape, all_structures, check_agreement, check_spatial_queries, invalid_rays};

#[test]
fn every_structure_agrees_with_brute_force_on_the_standard_scenes() {
    for scene in Scene::standard_set() {
        let mut rays = scene.rays(7, 1500);
        rays.extend(invalid_rays());
        // The test means something only if many rays hit.
        let hits = rays.iter().filter(|r| r.is_valid() && scene.brute_closest(r).is_some()).count();
        assert!(
            scene.shapes.len() < 17 || hits * 5 > rays.len(),
            "{}: only {hits} of {} rays hit",
            scene.name,
            rays.len()
        );
        for (name, build) in all_structures() {
            let structure =
                build(&scene.bounds, &scene.centroids).unwrap_or_else(|e| panic!("{name} on {}: {e}", scene.name));
            structure.validate(&scene.bounds).unwrap_or_else(|e| panic!("{name} on {}: {e}", scene.name));
            check_agreement(structure.as_ref(), &scene, &rays)
                .unwrap_or_else(|e| panic!("{name} on {}: {e}", scene.name));
        }
    }
}

#[test]
fn refit_after_motion_validates_and_agrees_with_brute_force() {
    for (name, build) in all_structures() {
        let mut scene = Scene::random(11, 500);
        let mut structure = build(&scene.bounds, &scene.centroids).unwrap();
        let mut rng = Rng(99);
        for step in 0..3 {
            // Move and resize every primitive a little; some a lot.
            for shape in &mut scene.shapes {
                let jump = if rng.below(20) == 0 { 8.0 } else { 0.5 };
                let offset = rng.point(-jump, jump);
                *shape = match *shape {
                    Shape::Sphere { center, radius } => {
                        Shape::Sphere { center: center + offset, radius: radius * rng.range(0.5, 1.5) }
                    }
                    Shape::Cuboid(b) => {
                        Shape::Cuboid(Aabb::new(b.min + offset, b.max + offset + DVec3::splat(rng.range(0.0, 0.3))))
                    }
                };
            }
            scene.bounds = scene.shapes.iter().map(Shape::bounds).collect();
            assert!(
                structure.validate(&scene.bounds).is_err() || step > 0,
                "{name}: moved bounds should break the old boxes"
            );
            scene.centroids = scene.bounds.iter().map(Aabb::center).collect();
            structure.refit(&scene.bounds, &scene.centroids).unwrap_or_else(|e| panic!("{name} step {step}: {e}"));
            structure.validate(&scene.bounds).unwrap_or_else(|e| panic!("{name} step {step}: {e}"));
            let rays = scene.rays(100 + step, 1000);
            check_agreement(structure.as_ref(), &scene, &rays).unwrap_or_else(|e| panic!("{name} step {step}: {e}"));
            check_spatial_queries(structure.as_ref(), &scene, step, 100)
                .unwrap_or_else(|e| panic!("{name} step {step}: {e}"));
        }
    }
}

#[test]
fn every_structure_agrees_with_brute_force_on_pairs_and_nearest() {
    for scene in Scene::standard_set() {
        for (name, build) in all_structures() {
            let structure = build(&scene.bounds, &scene.centroids).unwrap();
            check_spatial_queries(structure.as_ref(), &scene, 3, 300)
                .unwrap_or_else(|e| panic!("{name} on {}: {e}", scene.name));
        }
    }
}
