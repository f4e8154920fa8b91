use super::PathLanes;
use crate::render::{Counters, Film, RenderSettings, render_samples_with};
use crate::shape::{Cuboid, Rectangle, Sphere};
use crate::{Camera, FovAxis, Integrator, Material, Object, Shape, World};
use glam::{Affine3A, Mat3, Quat, Vec3};
use isotrace_geom::cpu::Avx2;
use std::sync::atomic::Ordering;

fn diffuse(r: f32, g: f32, b: f32) -> Material {
    Material::Diffuse { reflectance: Vec3::new(r, g, b) }
}

fn rectangle(center: Vec3, rotation: Quat, half: (f32, f32), material: Material, emission: Option<Vec3>) -> Object {
    let m = Mat3::from_quat(rotation) * Mat3::from_diagonal(Vec3::new(half.0, half.1, 1.0));
    Object {
        shape: Shape::Rectangle(Rectangle::new(Affine3A::from_mat3_translation(m, center)).unwrap()),
        material,
        emission,
    }
}

fn cube(center: Vec3, rotation: Quat, half: Vec3, material: Material) -> Object {
    let m = Mat3::from_quat(rotation) * Mat3::from_diagonal(half);
    Object {
        shape: Shape::Cuboid(Cuboid::new(Affine3A::from_mat3_translation(m, center)).unwrap()),
        material,
        emission: None,
    }
}

fn camera() -> Camera {
    Camera::look_at(Vec3::new(0.0, 0.0, 3.9), Vec3::ZERO, Vec3::Y, 39.3, FovAxis::X).unwrap()
}

/// A box of five walls lit by a small rectangle under its ceiling, with two turned cubes.
fn box_scene() -> World {
    use std::f32::consts::FRAC_PI_2;
    let white = diffuse(0.73, 0.72, 0.71);
    let objects = vec![
        rectangle(Vec3::new(0.0, -1.0, 0.0), Quat::from_rotation_x(-FRAC_PI_2), (1.0, 1.0), white, None),
        rectangle(Vec3::new(0.0, 1.0, 0.0), Quat::from_rotation_x(FRAC_PI_2), (1.0, 1.0), white, None),
        rectangle(Vec3::new(0.0, 0.0, -1.0), Quat::IDENTITY, (1.0, 1.0), white, None),
        rectangle(
            Vec3::new(-1.0, 0.0, 0.0),
            Quat::from_rotation_y(FRAC_PI_2),
            (1.0, 1.0),
            diffuse(0.63, 0.06, 0.05),
            None,
        ),
        rectangle(
            Vec3::new(1.0, 0.0, 0.0),
            Quat::from_rotation_y(-FRAC_PI_2),
            (1.0, 1.0),
            diffuse(0.14, 0.45, 0.09),
            None,
        ),
        rectangle(
            Vec3::new(0.0, 0.99, 0.0),
            Quat::from_rotation_x(FRAC_PI_2),
            (0.23, 0.19),
            diffuse(0.0, 0.0, 0.0),
            Some(Vec3::new(18.4, 15.6, 8.0)),
        ),
        cube(Vec3::new(0.33, -0.7, 0.37), Quat::from_rotation_y(-0.3), Vec3::new(0.3, 0.3, 0.3), white),
        cube(Vec3::new(-0.33, -0.4, -0.28), Quat::from_rotation_y(0.33), Vec3::new(0.3, 0.6, 0.3), white),
    ];
    World::new(objects, camera()).unwrap()
}

/// Two lights of different sizes and tilts (one of them seen from behind by part of the
/// scene), a rectangle that has an emission of zero (not a light, but weighed as one), and five
/// cubes in two groups, some of them overlapping.
fn two_light_scene() -> World {
    let objects = vec![
        rectangle(
            Vec3::new(0.0, -1.0, 0.0),
            Quat::from_rotation_x(-1.5),
            (1.2, 1.2),
            diffuse(0.5, 0.6, 0.7),
            Some(Vec3::ZERO),
        ),
        rectangle(
            Vec3::new(-0.5, 0.9, 0.2),
            Quat::from_rotation_x(1.2) * Quat::from_rotation_y(0.4),
            (0.3, 0.2),
            diffuse(0.2, 0.2, 0.2),
            Some(Vec3::new(9.0, 6.0, 3.0)),
        ),
        rectangle(
            Vec3::new(0.8, 0.2, -0.6),
            Quat::from_rotation_y(-0.9),
            (0.15, 0.4),
            diffuse(0.9, 0.9, 0.9),
            Some(Vec3::new(2.0, 5.0, 12.0)),
        ),
        cube(Vec3::new(0.3, -0.6, 0.3), Quat::from_rotation_y(-0.3), Vec3::new(0.25, 0.3, 0.2), diffuse(0.8, 0.8, 0.8)),
        cube(
            Vec3::new(-0.35, -0.5, -0.3),
            Quat::from_rotation_z(0.4) * Quat::from_rotation_y(0.3),
            Vec3::new(0.2, 0.4, 0.3),
            diffuse(0.7, 0.3, 0.3),
        ),
        cube(Vec3::new(-0.2, 0.1, 0.4), Quat::from_rotation_x(0.7), Vec3::new(0.1, 0.1, 0.3), diffuse(0.3, 0.7, 0.3)),
        cube(Vec3::new(0.5, 0.4, 0.0), Quat::IDENTITY, Vec3::new(0.15, 0.15, 0.15), diffuse(0.3, 0.3, 0.7)),
        cube(
            Vec3::new(0.45, 0.35, 0.1),
            Quat::from_rotation_z(0.8),
            Vec3::new(0.1, 0.25, 0.1),
            diffuse(0.95, 0.95, 0.2),
        ),
    ];
    World::new(objects, camera()).unwrap()
}

fn render_both(avx: Avx2, scene: &World, settings: &RenderSettings, passes: &[u32]) -> ((Film, u64), (Film, u64)) {
    let tracer =
        PathLanes::new(avx, scene, settings.integrator, settings.max_depth).expect("the scene is one for the lanes");
    let run = |lanes: Option<&PathLanes>| {
        let mut film = Film::new(settings.width, settings.height).unwrap();
        let counters = Counters::default();
        for &count in passes {
            render_samples_with(scene, settings, &mut film, count, Some(&counters), lanes).unwrap();
        }
        (film, counters.rays.load(Ordering::Relaxed))
    };
    (run(None), run(Some(&tracer)))
}

/// The token, or `None` (said on stderr) where the lanes cannot run: a CPU without AVX2 and FMA,
/// or `ISOTRACE_SIMD=off`.
fn avx2() -> Option<Avx2> {
    let token = Avx2::get();
    if token.is_none() {
        eprintln!("SKIPPED: no AVX2 and FMA here (or ISOTRACE_SIMD=off), so the lanes are not used");
    }
    token
}

#[test]
fn the_lanes_render_the_scalar_integrator_s_image_bit_for_bit() {
    let Some(avx) = avx2() else { return };
    for (name, scene) in [("box", box_scene()), ("two lights", two_light_scene())] {
        for integrator in [Integrator::Path, Integrator::LightOnly, Integrator::BsdfOnly] {
            for (max_depth, seed) in [(Some(8), 0), (Some(1), 1), (Some(2), 2), (Some(3), 3), (None, 4)] {
                let settings = RenderSettings { width: 24, height: 20, spp: 5, max_depth, seed, integrator };
                // two passes, as a checkpoint and a resume render them
                let ((scalar, scalar_rays), (lanes, lane_rays)) = render_both(avx, &scene, &settings, &[3, 2]);
                let what = format!("{name}, {integrator:?}, depth {max_depth:?}, seed {seed}");
                assert_eq!(scalar.samples, lanes.samples);
                assert!(scalar.sums.iter().flatten().any(|&v| v > 0.0), "{what}: a black image tests little");
                for (k, (a, b)) in scalar.sums.iter().zip(&lanes.sums).enumerate() {
                    assert!(
                        a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                        "{what}: pixel {k}: {a:?} vs {b:?}"
                    );
                }
                assert_eq!(scalar_rays, lane_rays, "{what}");
            }
        }
    }
}

#[test]
fn many_samples_of_a_pixel_wait_for_each_other_in_the_ring() {
    // more samples a row than the ring holds, so that lanes finish far ahead of the row's
    // oldest sample
    let Some(avx) = avx2() else { return };
    let scene = box_scene();
    let settings =
        RenderSettings { width: 3, height: 2, spp: 700, max_depth: None, seed: 9, integrator: Integrator::Path };
    let ((scalar, a), (lanes, b)) = render_both(avx, &scene, &settings, &[700]);
    assert_eq!(scalar, lanes);
    assert_eq!(a, b);
}

#[test]
fn other_scenes_and_integrators_are_left_to_the_scalar_integrator() {
    let Some(avx) = avx2() else { return };
    let scene = box_scene();
    assert!(PathLanes::new(avx, &scene, Integrator::Preview, Some(8)).is_none());
    assert!(PathLanes::new(avx, &scene, Integrator::Normals, Some(8)).is_none());
    let mut objects = scene.objects().to_vec();
    objects[2].material = Material::Mirror { reflectance: Vec3::ONE };
    assert!(PathLanes::new(avx, &World::new(objects, camera()).unwrap(), Integrator::Path, Some(8)).is_none());
    let mut objects = scene.objects().to_vec();
    objects[7] = Object {
        shape: Shape::Sphere(Sphere::new(Vec3::ZERO, 0.3).unwrap()),
        material: diffuse(0.5, 0.5, 0.5),
        emission: None,
    };
    assert!(PathLanes::new(avx, &World::new(objects, camera()).unwrap(), Integrator::Path, Some(8)).is_none());
    let mut objects = scene.objects().to_vec();
    objects[6].emission = Some(Vec3::ONE);
    assert!(PathLanes::new(avx, &World::new(objects, camera()).unwrap(), Integrator::Path, Some(8)).is_none());
    assert!(PathLanes::new(avx, &World::new(Vec::new(), camera()).unwrap(), Integrator::Path, Some(8)).is_none());
    assert!(PathLanes::new(avx, &scene, Integrator::Path, Some(8)).is_some());
}
