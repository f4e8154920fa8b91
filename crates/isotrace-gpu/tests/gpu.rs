//! The GPU renderer against the CPU renderer, on whatever adapter wgpu finds (lavapipe in CI):
//! ray casting hits against the CPU's march, preview and normals images pixel by pixel, the path
//! tracer by statistics (a furnace, the CPU's mean, the Cornell reference), the same image on
//! every run, and errors where the device is lost or a buffer would not fit.
//!
//! Without an adapter every test says so and passes, except under `CI=true`, where it fails:
//! CI must run these on lavapipe (`scripts/test.sh` installs it).

use glam::{Affine3A, Vec3};
use isotrace_field::{Blobby, Field, Kernel, Shape as FieldShape};
use isotrace_geom::{Point3, Ray};
use isotrace_gpu::{Gpu, GpuError};
use isotrace_render::{
    Camera, Cuboid, Film, FovAxis, Implicit, Integrator, Material, Object, Rectangle, RenderSettings, Shape, Sphere,
    TriangleMesh, World,
};
use std::sync::OnceLock;

/// The one device of this test binary (creating one and compiling its pipelines takes seconds on
/// a software GPU), or `None` with a message when there is none.
fn gpu() -> Option<&'static Gpu> {
    static GPU: OnceLock<Option<Gpu>> = OnceLock::new();
    GPU.get_or_init(|| match Gpu::new() {
        Ok(gpu) => {
            eprintln!("GPU tests on {} ({})", gpu.adapter().name, gpu.adapter().backend);
            Some(gpu)
        }
        Err(e) => {
            assert!(std::env::var("CI").as_deref() != Ok("true"), "CI=true and no GPU adapter: {e}");
            eprintln!("SKIPPED: the GPU tests need an adapter: {e}");
            None
        }
    })
    .as_ref()
}

/// SplitMix64 in [0, 1).
fn unit(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

fn point(s: &mut u64, r: f64) -> Point3 {
    Point3::new(unit(s) * 2.0 - 1.0, unit(s) * 2.0 - 1.0, unit(s) * 2.0 - 1.0) * r
}

fn blobs(seed: u64) -> Field {
    let mut s = seed;
    let mut b = Blobby::new(0.5);
    for i in 0..40 {
        let (c, r) = (point(&mut s, 1.5), 0.3 + 0.5 * unit(&mut s));
        let kernel = Kernel::ALL[i % 5];
        if i % 4 == 0 {
            b.add_segment(c, c + point(&mut s, 0.4), r, 1.0, kernel);
        } else {
            b.add_ball(c, r, if i % 7 == 0 { -0.5 } else { 1.0 }, kernel);
        }
    }
    Field::Blobby(b)
}

fn csg() -> Field {
    let rounded = Field::shape(FieldShape::RoundBox { half_extents: Point3::splat(0.8), rounding: 0.1 });
    let hole = Field::shape(FieldShape::Cylinder { radius: 0.4, half_height: 1.0 });
    let ring = Field::shape(FieldShape::Torus { major: 0.9, minor: 0.15 })
        .rotated(isotrace_geom::Rotation::from_rotation_x(0.7))
        .translated(Point3::new(0.0, 0.3, 0.0));
    let capsule = Field::shape(FieldShape::Capsule {
        start: Point3::new(-1.0, -0.8, 0.0),
        end: Point3::new(1.0, -0.8, 0.3),
        radius: 0.2,
    });
    rounded
        .difference(hole, 0.05)
        .union(ring, 0.1)
        .union(capsule, 0.0)
        .intersection(Field::shape(FieldShape::Sphere { radius: 1.3 }).scaled(1.05), 0.0)
}

fn mixed() -> Field {
    blobs(11)
        .union(Field::shape(FieldShape::Box { half_extents: Point3::new(1.5, 0.1, 1.5) }), 0.2)
        .difference(Field::shape(FieldShape::Sphere { radius: 0.6 }).translated(Point3::new(0.5, 0.5, 0.5)), 0.0)
}

#[test]
fn raycast_hits_are_the_cpus_on_blob_csg_and_mixed_fields() {
    let Some(gpu) = gpu() else { return };
    for (name, field) in [("blobs", blobs(5)), ("csg", csg()), ("mixed", mixed())] {
        let implicit = Implicit::new(field).unwrap();
        let mut s = 99u64;
        let rays: Vec<Ray> = (0..4000)
            .map(|_| {
                let o = point(&mut s, 1.0).normalize() * 5.0;
                let target = point(&mut s, 1.2);
                Ray::new(o.as_vec3(), (target - o).as_vec3().normalize())
            })
            .collect();
        let got = gpu.raycast(&implicit, &rays).unwrap();
        let (mut both, mut disagree) = (0, 0);
        for (k, ray) in rays.iter().enumerate() {
            let cpu = implicit.intersect(ray).0;
            let (g, c) = (got.t[k], cpu.map(|h| h.t));
            match c {
                Some(t) if g.is_finite() => {
                    both += 1;
                    // the same crossing: within 1e-4 of the distance
                    assert!((g - t).abs() <= 1e-4 * t, "{name} ray {k}: GPU t {g}, CPU {t}");
                    let n = cpu.unwrap().normal;
                    let dot = n.x * got.normals[k][0] + n.y * got.normals[k][1] + n.z * got.normals[k][2];
                    assert!(dot > 0.99, "{name} ray {k}: normals {:?} vs {n}", got.normals[k]);
                }
                None if !g.is_finite() => {}
                _ => disagree += 1,
            }
        }
        // a hit on one side only: a ray grazing the surface, where single and double precision
        // may see the crossing or not (at most 0.5 %)
        assert!(disagree * 200 <= rays.len(), "{name}: {disagree} of {} rays disagree", rays.len());
        assert!(both > rays.len() / 4, "{name}: only {both} hits");
        eprintln!("{name}: {both} hits agree, {disagree} grazing rays disagree");
    }
}

fn render_gpu(gpu: &Gpu, world: &World, settings: &RenderSettings) -> Vec<f32> {
    let scene = gpu.upload(world).unwrap();
    let mut film = Film::new(settings.width, settings.height).unwrap();
    gpu.render_samples(&scene, settings, &mut film, settings.spp, None).unwrap();
    film.image()
}

#[test]
fn preview_and_normals_images_are_the_cpus_pixel_by_pixel() {
    let Some(gpu) = gpu() else { return };
    for name in ["cornell", "cornell-blobs"] {
        let world = isotrace_scene::load_world(name).unwrap();
        for integrator in [Integrator::Normals, Integrator::Preview] {
            let settings = RenderSettings { width: 32, height: 32, spp: 4, integrator, ..RenderSettings::default() };
            let g = render_gpu(gpu, &world, &settings);
            let c = isotrace_render::render(&world, &settings).unwrap().image();
            let worst = g.iter().zip(&c).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
            // the same rays, the same draws: only single precision's rounding differs
            assert!(worst < 1e-3, "{name} {integrator:?}: a pixel differs by {worst}");
        }
    }
}

/// Every shape and material at once: a diffuse floor under a rectangle light and a sphere light, a
/// mirror ball, a glass ball, a rough metal cube, a blobby field and a mesh tetrahedron.
fn mixed_world() -> World {
    let object = |shape, material, emission| Object { shape, material, emission };
    let diffuse = |c: f32| Material::Diffuse { reflectance: Vec3::splat(c) };
    let floor = Affine3A::from_mat3_translation(
        glam::Mat3::from_rotation_x(-std::f32::consts::FRAC_PI_2) * glam::Mat3::from_diagonal(Vec3::splat(3.0)),
        Vec3::new(0.0, -1.0, 0.0),
    );
    let panel = Affine3A::from_mat3_translation(
        glam::Mat3::from_rotation_x(std::f32::consts::FRAC_PI_2) * glam::Mat3::from_diagonal(Vec3::splat(0.6)),
        Vec3::new(0.0, 2.5, 0.0),
    );
    let cube = Affine3A::from_mat3_translation(
        glam::Mat3::from_rotation_y(0.5) * glam::Mat3::from_diagonal(Vec3::splat(0.35)),
        Vec3::new(1.2, -0.65, -0.4),
    );
    let mut blob = Blobby::new(0.5);
    blob.add_ball(Point3::new(-0.3, -0.5, 0.6), 0.6, 1.0, Kernel::SoftObject);
    blob.add_ball(Point3::new(0.1, -0.5, 0.8), 0.5, 1.0, Kernel::Cubic);
    let tetra = TriangleMesh::new(
        &[
            Vec3::new(-1.6, -1.0, -0.8),
            Vec3::new(-0.8, -1.0, -0.8),
            Vec3::new(-1.2, -1.0, -0.1),
            Vec3::new(-1.2, -0.2, -0.5),
        ],
        &[[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]],
    )
    .unwrap();
    let objects = vec![
        object(Shape::Rectangle(Rectangle::new(floor).unwrap()), diffuse(0.7), None),
        object(Shape::Rectangle(Rectangle::new(panel).unwrap()), diffuse(0.0), Some(Vec3::splat(6.0))),
        object(
            Shape::Sphere(Sphere::new(Vec3::new(-1.5, 1.5, 1.0), 0.25).unwrap()),
            diffuse(0.0),
            Some(Vec3::new(8.0, 6.0, 4.0)),
        ),
        object(
            Shape::Sphere(Sphere::new(Vec3::new(0.2, -0.55, -0.6), 0.45).unwrap()),
            Material::Mirror { reflectance: Vec3::new(0.9, 0.9, 0.8) },
            None,
        ),
        object(
            Shape::Sphere(Sphere::new(Vec3::new(0.9, -0.6, 0.7), 0.4).unwrap()),
            Material::Dielectric { ior: 1.5 },
            None,
        ),
        object(
            Shape::Cuboid(Cuboid::new(cube).unwrap()),
            Material::RoughConductor { reflectance: Vec3::new(0.9, 0.6, 0.3), alpha: 0.2 },
            None,
        ),
        object(Shape::Implicit(std::sync::Arc::new(Implicit::new(Field::Blobby(blob)).unwrap())), diffuse(0.5), None),
        object(
            Shape::Mesh(std::sync::Arc::new(tetra)),
            Material::RoughConductor { reflectance: Vec3::splat(0.8), alpha: 0.5 },
            None,
        ),
    ];
    let camera =
        Camera::look_at(Vec3::new(0.0, 0.8, 4.5), Vec3::new(0.0, -0.4, 0.0), Vec3::Y, 45.0, FovAxis::Smaller).unwrap();
    World::new(objects, camera).unwrap()
}

#[test]
fn every_shape_material_and_light_matches_the_cpu() {
    let Some(gpu) = gpu() else { return };
    let world = mixed_world();
    preview_and_normals_nearly_the_cpus(gpu, &world, 4);
    // the path tracer's image means of four seeds, within five standard errors of the CPU's
    let (mg, mc, se) = seed_means(gpu, &world);
    eprintln!("path: GPU {mg} CPU {mc} ± {se}");
    assert!((mg - mc).abs() < 5.0 * se + 1e-3 * mc, "GPU {mg} CPU {mc} ± {se}");
}

/// The path tracer's image means over four seeds (24², 8 samples) on the GPU and on the CPU, and
/// the standard error of their difference (from the seeds' spread on each side).
fn seed_means(gpu: &Gpu, world: &World) -> (f64, f64, f64) {
    let (mut g, mut c) = (Vec::new(), Vec::new());
    for seed in 0..4 {
        let settings = RenderSettings { width: 24, height: 24, spp: 8, seed, ..RenderSettings::default() };
        let mean = |v: Vec<f32>| v.iter().map(|&x| f64::from(x)).sum::<f64>() / v.len() as f64;
        g.push(mean(render_gpu(gpu, world, &settings)));
        c.push(mean(isotrace_render::render(world, &settings).unwrap().image()));
    }
    let avg = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let var = |v: &[f64]| {
        let m = avg(v);
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)
    };
    (avg(&g), avg(&c), ((var(&g) + var(&c)) / 4.0).sqrt())
}

/// More objects than the linear scan takes (isotrace_gpu::variant::LINEAR_SCAN_OBJECTS): a floor,
/// a light and 24 balls of all four materials, so that rays traverse the top-level BVH.
fn many_balls_world() -> World {
    let object = |shape, material, emission| Object { shape, material, emission };
    let floor = Affine3A::from_mat3_translation(
        glam::Mat3::from_rotation_x(-std::f32::consts::FRAC_PI_2) * glam::Mat3::from_diagonal(Vec3::splat(4.0)),
        Vec3::new(0.0, -1.0, 0.0),
    );
    let panel = Affine3A::from_mat3_translation(
        glam::Mat3::from_rotation_x(std::f32::consts::FRAC_PI_2) * glam::Mat3::from_diagonal(Vec3::splat(1.0)),
        Vec3::new(0.0, 3.0, 0.5),
    );
    let mut objects = vec![
        object(
            Shape::Rectangle(Rectangle::new(floor).unwrap()),
            Material::Diffuse { reflectance: Vec3::splat(0.7) },
            None,
        ),
        object(
            Shape::Rectangle(Rectangle::new(panel).unwrap()),
            Material::Diffuse { reflectance: Vec3::ZERO },
            Some(Vec3::splat(5.0)),
        ),
    ];
    let materials = [
        Material::Diffuse { reflectance: Vec3::new(0.7, 0.3, 0.2) },
        Material::Mirror { reflectance: Vec3::splat(0.9) },
        Material::RoughConductor { reflectance: Vec3::new(0.9, 0.7, 0.4), alpha: 0.3 },
        Material::Dielectric { ior: 1.5 },
    ];
    for i in 0..6 {
        for j in 0..4 {
            let center = Vec3::new(-2.0 + 0.8 * i as f32, -0.7, -1.5 + 0.9 * j as f32);
            let material = materials[(i + 2 * j) % 4];
            objects.push(object(Shape::Sphere(Sphere::new(center, 0.3).unwrap()), material, None));
        }
    }
    let camera =
        Camera::look_at(Vec3::new(0.0, 1.5, 5.0), Vec3::new(0.0, -0.5, 0.0), Vec3::Y, 45.0, FovAxis::Smaller).unwrap();
    World::new(objects, camera).unwrap()
}

#[test]
fn a_scene_of_many_objects_traverses_the_bvh_and_matches_the_cpu() {
    let Some(gpu) = gpu() else { return };
    let world = many_balls_world();
    assert!(world.objects().len() as u32 > isotrace_gpu::variant::LINEAR_SCAN_OBJECTS);
    preview_and_normals_nearly_the_cpus(gpu, &world, 2);
}

/// The preview and normals images of `world` (32², `spp` samples) on the GPU and the CPU: the same
/// rays and draws, so nearly every value equal (within 10⁻³ relative). A value may differ where
/// single precision rounds a hit on a glass or mirror ball's rim differently: at most 1% do. A
/// third of the CPU's values at least are lit (the scene is in view).
fn preview_and_normals_nearly_the_cpus(gpu: &Gpu, world: &World, spp: u32) {
    for integrator in [Integrator::Normals, Integrator::Preview] {
        let settings = RenderSettings { width: 32, height: 32, spp, integrator, ..RenderSettings::default() };
        let g = render_gpu(gpu, world, &settings);
        let c = isotrace_render::render(world, &settings).unwrap().image();
        let off = g.iter().zip(&c).filter(|(a, b)| (*a - *b).abs() > 1e-3 * (1.0 + b.abs())).count();
        let lit = c.iter().filter(|&&v| v > 0.05).count();
        eprintln!("{integrator:?}: {off} of {} values differ, {lit} lit", g.len());
        assert!(lit * 3 > c.len(), "{integrator:?}: only {lit} of {} values are lit", c.len());
        assert!(off * 100 <= g.len(), "{integrator:?}: {off} of {} values differ", g.len());
    }
}

#[test]
fn the_same_device_renders_the_same_image_every_run() {
    let Some(gpu) = gpu() else { return };
    let world = isotrace_scene::load_world("cornell-blobs").unwrap();
    let settings = RenderSettings { width: 24, height: 24, spp: 4, ..RenderSettings::default() };
    assert_eq!(render_gpu(gpu, &world, &settings), render_gpu(gpu, &world, &settings));
}

/// A closed box of inward-facing diffuse emitters of radiance 1 and reflectance ½, the camera
/// inside: radiance 1 / (1 − ½) = 2 in every direction.
fn furnace() -> World {
    let v: Vec<Vec3> =
        (0..8).map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32) * 2.0 - 1.0).collect();
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    // the outward winding of each quad, reversed
    let faces: Vec<[u32; 3]> = quads.iter().flat_map(|q| [[q[0], q[2], q[1]], [q[0], q[3], q[2]]]).collect();
    let walls = Object {
        shape: Shape::Mesh(std::sync::Arc::new(TriangleMesh::new(&v, &faces).unwrap())),
        material: Material::Diffuse { reflectance: Vec3::splat(0.5) },
        emission: Some(Vec3::ONE),
    };
    let camera =
        Camera::look_at(Vec3::new(0.1, 0.2, -0.3), Vec3::new(0.5, 0.0, 1.0), Vec3::Y, 60.0, FovAxis::Smaller).unwrap();
    World::new(vec![walls], camera).unwrap()
}

#[test]
fn the_path_tracer_keeps_the_furnace_at_its_exact_radiance() {
    let Some(gpu) = gpu() else { return };
    let settings = RenderSettings { width: 16, height: 16, spp: 16, max_depth: None, ..RenderSettings::default() };
    let image = render_gpu(gpu, &furnace(), &settings);
    let n = image.len() as f64;
    let mean = image.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
    let var = image.iter().map(|&x| (f64::from(x) - mean).powi(2)).sum::<f64>() / (n - 1.0);
    // the mean of 768 values, each a 16-sample estimate of 2: within 5 standard errors
    let se = (var / n).sqrt();
    assert!((mean - 2.0).abs() < 5.0 * se + 1e-3, "furnace mean {mean} ± {se}");
}

#[test]
fn path_traced_means_are_the_cpus_within_their_error() {
    let Some(gpu) = gpu() else { return };
    for name in ["cornell", "cornell-blobs"] {
        let world = isotrace_scene::load_world(name).unwrap();
        // the image means of four independent seeds on each side: their difference within five
        // standard errors of the difference of two means
        let (mg, mc, se) = seed_means(gpu, &world);
        assert!((mg - mc).abs() < 5.0 * se + 1e-4 * mc, "{name}: GPU {mg} CPU {mc} ± {se}");
    }
}

#[test]
fn the_cornell_box_is_no_farther_from_the_reference_than_the_cpus() {
    let Some(gpu) = gpu() else { return };
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/cornell_ref_256_box_8192spp.npy");
    if !path.exists() {
        assert!(std::env::var("CI").as_deref() != Ok("true"), "CI=true and {} is missing", path.display());
        eprintln!("SKIPPED: {} is missing", path.display());
        return;
    }
    let (h, w, reference) = isotrace_render::read_npy_rgb(&path).unwrap();
    let world = isotrace_render::cornell().unwrap();
    let settings = RenderSettings { width: w as u32, height: h as u32, spp: 2, ..RenderSettings::default() };
    let rmse = |image: &[f32]| {
        (image.iter().zip(&reference).map(|(a, b)| f64::from(a - b).powi(2)).sum::<f64>() / reference.len() as f64)
            .sqrt()
    };
    let g = rmse(&render_gpu(gpu, &world, &settings));
    let c = rmse(&isotrace_render::render(&world, &settings).unwrap().image());
    eprintln!("Cornell RMSE at 2 spp: GPU {g:.5}, CPU {c:.5}");
    assert!(g <= 1.02 * c, "GPU RMSE {g} against the CPU's {c}");
}

#[test]
fn a_film_past_the_adapters_limits_is_an_error() {
    let Some(gpu) = gpu() else { return };
    let world = isotrace_render::cornell().unwrap();
    let scene = gpu.upload(&world).unwrap();
    let limit = gpu.adapter().max_storage_buffer_binding_size;
    // a square film whose accumulation buffer (16 bytes a pixel) passes the binding limit
    let side = ((limit / 16) as f64).sqrt() as u32 + 2;
    let settings = RenderSettings { width: side, height: side, spp: 1, ..RenderSettings::default() };
    let mut film = Film { width: side, height: side, sums: Vec::new(), samples: 0 };
    let err = gpu.render_samples(&scene, &settings, &mut film, 1, None).unwrap_err();
    assert!(matches!(err, GpuError::TooLarge(_)), "{err}");
}

#[test]
fn a_lost_device_is_an_error_not_a_panic() {
    if gpu().is_none() {
        return;
    }
    let gpu = Gpu::new().unwrap();
    gpu.destroy();
    let implicit = Implicit::new(blobs(3)).unwrap();
    let err = gpu.raycast(&implicit, &[Ray::new(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z)]).unwrap_err();
    assert!(matches!(err, GpuError::DeviceLost(_) | GpuError::Validation(_)), "{err}");
    eprintln!("after destroy: {err}");
}

#[test]
fn no_such_adapter_names_the_fix() {
    let err = Gpu::with_adapter(Some("no adapter is called this")).unwrap_err();
    let message = err.to_string();
    assert!(message.contains("mesa-vulkan-drivers") && message.contains("isotrace devices"), "{message}");
}
