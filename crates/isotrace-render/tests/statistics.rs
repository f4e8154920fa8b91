//! Statistical tests of the renderer: a furnace with a known radiance, determinism across thread
//! counts, and a stopped-and-resumed render equal to an uninterrupted one.

use glam::{Affine3A, Mat3, Vec3};
use isotrace_render::{
    Camera, Film, FovAxis, Integrator, Material, Object, Rectangle, RenderSettings, Shape, World, render,
    render_samples,
};
use isotrace_render::{read_checkpoint, write_checkpoint};

/// A closed box [-1, 1]³ of six inward-facing rectangles, each diffuse with albedo `rho` and
/// emitting `le`, seen from inside: every ray meets radiance `le · Σ_{k<D} rho^k` with at most
/// `D` segments, `le / (1 − rho)` without a limit.
fn furnace(rho: f32, le: f32) -> World {
    let mut objects = Vec::new();
    for axis in 0..3 {
        for side in [-1.0f32, 1.0] {
            // a face at `side` on `axis`, normal pointing inward (−side)
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let mut e1 = Vec3::ZERO;
            e1[u] = 1.0;
            let mut e2 = Vec3::ZERO;
            e2[v] = 1.0;
            let mut n = Vec3::ZERO;
            n[axis] = -side;
            if e1.cross(e2).dot(n) < 0.0 {
                std::mem::swap(&mut e1, &mut e2);
            }
            let mut c = Vec3::ZERO;
            c[axis] = side;
            let to_world = Affine3A::from_mat3_translation(Mat3::from_cols(e1, e2, n), c);
            let rect = Rectangle::new(to_world).unwrap();
            assert!((rect.normal() - n).length() < 1e-6);
            objects.push(Object {
                shape: Shape::Rectangle(rect),
                material: Material::Diffuse { reflectance: Vec3::splat(rho) },
                emission: Some(Vec3::splat(le)),
            });
        }
    }
    let camera =
        Camera::look_at(Vec3::new(0.2, -0.1, 0.3), Vec3::new(0.5, 0.4, -1.0), Vec3::Y, 70.0, FovAxis::Smaller).unwrap();
    World::new(objects, camera).unwrap()
}

/// The mean of the image's first channel and its standard error (pixels are independent).
fn mean_and_error(film: &Film) -> (f64, f64) {
    let values: Vec<f64> = film.image().chunks(3).map(|p| f64::from(p[0])).collect();
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let variance = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (variance / n).sqrt())
}

/// The mean of the per-value difference of two independent renders of the same expectation, and
/// its standard error (zero within a few errors when both are unbiased).
fn mean_difference(a: &[f32], b: &[f32]) -> (f64, f64) {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| f64::from(x - y)).collect();
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (mean, sd / n.sqrt())
}

#[test]
fn the_furnace_gives_its_known_radiance_at_every_depth_and_with_every_technique() {
    let (rho, le) = (0.6f32, 0.5f32);
    let scene = furnace(rho, le);
    for integrator in [Integrator::Path, Integrator::LightOnly, Integrator::BsdfOnly] {
        for max_depth in [Some(1), Some(2), Some(4), None] {
            let settings = RenderSettings { width: 24, height: 24, spp: 16, max_depth, seed: 3, integrator };
            let film = render(&scene, &settings).unwrap();
            let (mean, error) = mean_and_error(&film);
            let want = match max_depth {
                Some(d) => (0..d).map(|k| f64::from(le) * f64::from(rho).powi(k as i32)).sum::<f64>(),
                None => f64::from(le) / (1.0 - f64::from(rho)),
            };
            // within 4 standard errors, and the error itself small (no hidden variance blow-up);
            // depth 1 sees only emission, exactly
            let tolerance = 4.0 * error + 1e-6;
            assert!(
                (mean - want).abs() <= tolerance,
                "{integrator:?} depth {max_depth:?}: {mean} vs {want} (± {error})"
            );
            assert!(error < 0.05 * want, "{integrator:?} depth {max_depth:?}: error {error}");
        }
    }
}

#[test]
fn the_image_is_the_same_for_any_thread_count() {
    let scene = furnace(0.5, 1.0);
    let settings =
        RenderSettings { width: 20, height: 12, spp: 5, max_depth: Some(6), seed: 9, integrator: Integrator::Path };
    let films: Vec<Film> = [1, 2, 3]
        .iter()
        .map(|&threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| render(&scene, &settings).unwrap())
        })
        .collect();
    assert_eq!(films[0], films[1]);
    assert_eq!(films[0], films[2]);
    // and another seed gives another image
    let other = render(&scene, &RenderSettings { seed: 10, ..settings }).unwrap();
    assert_ne!(films[0], other);
}

#[test]
fn a_stopped_and_resumed_render_ends_with_the_uninterrupted_image() {
    let scene = furnace(0.7, 1.0);
    let settings =
        RenderSettings { width: 16, height: 16, spp: 9, max_depth: None, seed: 1, integrator: Integrator::Path };
    let whole = render(&scene, &settings).unwrap();
    // four samples, a checkpoint to disk, then a fresh process's view of it: the rest
    let dir = std::env::temp_dir().join(format!("isotrace-resume-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("film.ckpt");
    let mut film = Film::new(16, 16).unwrap();
    render_samples(&scene, &settings, &mut film, 4, None).unwrap();
    write_checkpoint(&path, &film, "furnace").unwrap();
    drop(film);
    let mut resumed = read_checkpoint(&path, 16, 16, "furnace").unwrap();
    assert_eq!(resumed.samples, 4);
    render_samples(&scene, &settings, &mut resumed, 2, None).unwrap();
    render_samples(&scene, &settings, &mut resumed, 3, None).unwrap();
    assert_eq!(resumed, whole);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_settings_are_refused() {
    let scene = furnace(0.5, 1.0);
    let base = RenderSettings::default();
    for bad in [
        RenderSettings { width: 0, ..base },
        RenderSettings { spp: 0, ..base },
        RenderSettings { max_depth: Some(0), ..base },
        RenderSettings { width: 1 << 16, height: 1 << 16, ..base },
    ] {
        assert!(render(&scene, &bad).is_err(), "{bad:?}");
    }
    let mut small = Film::new(4, 4).unwrap();
    assert!(render_samples(&scene, &RenderSettings { width: 5, height: 4, ..base }, &mut small, 1, None).is_err());
}

#[test]
fn a_mesh_light_and_a_mesh_object_render_as_the_shapes_they_replace() {
    use isotrace_render::{Cuboid, TriangleMesh};
    use std::sync::Arc;
    // the Cornell-like setup: a floor, a box on it, a square light above
    let floor = Rectangle::new(Affine3A::from_mat3_translation(
        Mat3::from_cols(Vec3::X * 2.0, -Vec3::Z * 2.0, Vec3::Y),
        Vec3::ZERO,
    ))
    .unwrap();
    let light_rows = Affine3A::from_mat3_translation(
        Mat3::from_cols(Vec3::X * 0.5, Vec3::Z * 0.5, -Vec3::Y),
        Vec3::new(0.0, 2.0, 0.0),
    );
    let light = Rectangle::new(light_rows).unwrap();
    let box_map = Affine3A::from_mat3_translation(
        Mat3::from_rotation_y(0.4) * Mat3::from_diagonal(Vec3::new(0.4, 0.3, 0.4)),
        Vec3::new(0.3, 0.3, 0.0),
    );
    let white = Material::Diffuse { reflectance: Vec3::splat(0.7) };
    // the same light and box as triangle meshes
    let corner = |a: f32, b: f32| light_rows.transform_point3(Vec3::new(a, b, 0.0));
    let light_mesh = TriangleMesh::new(
        &[corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)],
        &[[0, 1, 2], [0, 2, 3]],
    )
    .unwrap();
    assert!((light_mesh.area().unwrap() - 1.0).abs() < 1e-5);
    let cube_points: Vec<Vec3> = (0..8)
        .map(|i| {
            box_map
                .transform_point3(Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32) * 2.0 - 1.0)
        })
        .collect();
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let cube_faces: Vec<[u32; 3]> = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    let box_mesh = TriangleMesh::new(&cube_points, &cube_faces).unwrap();
    let camera =
        Camera::look_at(Vec3::new(0.0, 1.5, 4.0), Vec3::new(0.0, 0.4, 0.0), Vec3::Y, 45.0, FovAxis::Smaller).unwrap();
    let analytic = World::new(
        vec![
            Object { shape: Shape::Rectangle(floor), material: white, emission: None },
            Object { shape: Shape::Rectangle(light), material: white, emission: Some(Vec3::splat(8.0)) },
            Object { shape: Shape::Cuboid(Cuboid::new(box_map).unwrap()), material: white, emission: None },
        ],
        camera,
    )
    .unwrap();
    let meshed = World::new(
        vec![
            Object { shape: Shape::Rectangle(floor), material: white, emission: None },
            Object { shape: Shape::Mesh(Arc::new(light_mesh)), material: white, emission: Some(Vec3::splat(8.0)) },
            Object { shape: Shape::Mesh(Arc::new(box_mesh)), material: white, emission: None },
        ],
        camera,
    )
    .unwrap();
    let settings =
        RenderSettings { width: 40, height: 40, spp: 32, max_depth: Some(5), seed: 2, integrator: Integrator::Path };
    let (a, b) = (
        render(&analytic, &settings).unwrap().image(),
        render(&meshed, &RenderSettings { seed: 3, ..settings }).unwrap().image(),
    );
    let (mean, error) = mean_difference(&a, &b);
    assert!((mean / error).abs() < 4.0, "mean difference {mean} ± {error}");
    // and the images are lit: the floor is bright under the light
    assert!(a.iter().sum::<f32>() > 0.05 * a.len() as f32);
    // the normals integrator is deterministic: the same hits and normals wherever the surfaces agree
    let normals =
        |s: &World| render(s, &RenderSettings { integrator: Integrator::Normals, spp: 1, ..settings }).unwrap().image();
    let (na, nb) = (normals(&analytic), normals(&meshed));
    let same = na
        .chunks(3)
        .zip(nb.chunks(3))
        .filter(|(p, q)| p.iter().zip(q.iter()).all(|(x, y)| (x - y).abs() < 1e-3))
        .count();
    assert!(same as f64 > 0.97 * (40.0 * 40.0), "{same} of 1600 pixels see the same normal");
}

#[test]
fn a_sphere_light_and_a_rough_metal_agree_across_the_three_estimators() {
    use isotrace_render::Sphere;
    // a floor and a ball under a spherical light: light-only, BSDF-only and MIS must agree
    let floor = Rectangle::new(Affine3A::from_mat3_translation(
        Mat3::from_cols(Vec3::X * 3.0, -Vec3::Z * 3.0, Vec3::Y),
        Vec3::ZERO,
    ))
    .unwrap();
    let white = Material::Diffuse { reflectance: Vec3::splat(0.7) };
    let objects = vec![
        Object { shape: Shape::Rectangle(floor), material: white, emission: None },
        // a rough metal ball: glossy reflection through next-event estimation and MIS too
        Object {
            shape: Shape::Sphere(Sphere::new(Vec3::new(0.0, 0.6, 0.0), 0.6).unwrap()),
            material: Material::RoughConductor { reflectance: Vec3::new(0.9, 0.7, 0.4), alpha: 0.25 },
            emission: None,
        },
        Object {
            shape: Shape::Sphere(Sphere::new(Vec3::new(0.8, 2.5, 0.5), 0.4).unwrap()),
            material: white,
            emission: Some(Vec3::splat(6.0)),
        },
    ];
    let camera =
        Camera::look_at(Vec3::new(0.0, 1.8, 4.5), Vec3::new(0.0, 0.5, 0.0), Vec3::Y, 45.0, FovAxis::Smaller).unwrap();
    let scene = World::new(objects, camera).unwrap();
    let base =
        RenderSettings { width: 32, height: 32, spp: 64, max_depth: Some(3), seed: 1, integrator: Integrator::Path };
    let mis = render(&scene, &base).unwrap().image();
    for (k, integrator) in [Integrator::LightOnly, Integrator::BsdfOnly].into_iter().enumerate() {
        let other = render(&scene, &RenderSettings { integrator, seed: 2 + k as u32, ..base }).unwrap().image();
        let (mean, error) = mean_difference(&mis, &other);
        assert!((mean / error).abs() < 4.0, "{integrator:?}: mean difference {mean} ± {error}");
    }
    assert!(mis.iter().sum::<f32>() > 0.02 * mis.len() as f32);
}
