//! Numerical extremes of ray casting: implicit surfaces cast directly ([`Implicit`]) at unit scale
//! and mapped far from the origin (1e6), shrunk (radii of 1e-6), grown (1e6) and with strengths
//! of 1e-12, hit where the unit scene is hit once mapped back; and worlds that the renderer's
//! single precision cannot render right, refused ([`World::new`]) with the numbers named, while
//! those it can render give the unit scene's image.
//!
//! Tolerances. The march evaluates φ in `f64` and stops within its tolerance, 1e-6 of the
//! surface's box diagonal (relative, so the same at every scale), of a sign change, then places
//! the root by the secant inside that bracket: mapped back, both hits lie within that tolerance of
//! the true root. A ray's origin is `f32`: the unit origins are multiples of 1/16 and the offsets
//! whole millions, so that at 1e6 (where `f32` steps by 1/16) and at factors 1e6 they map
//! exactly; at 1e-6 the origin is rounded by 2⁻²⁴ of its size, and the comparison starts the unit
//! ray at the rounded origin mapped back.

use glam::{Affine3A, Vec3};
use isotrace_field::{Blobby, Field, Kernel, Primitive, Shape, Skeleton};
use isotrace_geom::{Point3, Ray, Vector3};
use isotrace_render::{
    Camera, FovAxis, Implicit, Integrator, Material, Object, Rectangle, RenderError, RenderSettings, Sphere, World,
    render,
};
use std::sync::Arc;

/// p ↦ offset + factor · p.
#[derive(Clone, Copy, Debug)]
struct Map {
    offset: Vector3,
    factor: f64,
}

impl Map {
    const UNIT: Map = Map { offset: Vector3::ZERO, factor: 1.0 };

    fn scaled(factor: f64) -> Self {
        Map { offset: Vector3::ZERO, factor }
    }

    fn apply(&self, p: Point3) -> Point3 {
        self.offset + self.factor * p
    }

    fn back(&self, p: Point3) -> Point3 {
        (p - self.offset) / self.factor
    }
}

/// Three soft-object balls and a segment in one blob, and a ball apart (as in the polygonizer's
/// extremes test), every position and radius mapped and the strengths and threshold times
/// `strength`.
fn blobs(map: Map, strength: f64) -> Field {
    let k = Kernel::SoftObject;
    let unit = [
        Primitive::ball(Point3::new(-0.45, 0.05, 0.0), 0.9, 1.0, k),
        Primitive::ball(Point3::new(0.35, -0.1, 0.12), 0.8, 1.0, k),
        Primitive::ball(Point3::new(0.0, 0.4, -0.2), 0.7, 0.9, k),
        Primitive::segment(Point3::new(-0.5, -0.45, 0.0), Point3::new(0.55, -0.5, 0.1), 0.5, 1.1, k),
        Primitive::ball(Point3::new(1.45, 0.7, 0.6), 0.6, 1.0, k),
    ];
    let primitives = unit
        .into_iter()
        .map(|p| {
            let skeleton = match p.skeleton {
                Skeleton::Point(c) => Skeleton::Point(map.apply(c)),
                Skeleton::Segment(a, b) => Skeleton::Segment(map.apply(a), map.apply(b)),
            };
            Primitive { skeleton, radius: p.radius * map.factor, strength: p.strength * strength, ..p }
        })
        .collect();
    Field::from(Blobby::from_primitives(0.5 * strength, primitives))
}

/// A rounded plate with a smooth-blended sphere and a capsule carved out.
fn shapes() -> Field {
    let plate = Field::shape(Shape::RoundBox { half_extents: Vector3::new(1.0, 0.35, 0.8), rounding: 0.1 });
    let boss = Field::shape(Shape::Sphere { radius: 0.5 }).translated(Vector3::new(0.2, 0.4, 0.1));
    let slot = Field::shape(Shape::Capsule {
        start: Point3::new(-0.6, 0.0, -0.3),
        end: Point3::new(0.5, 0.0, 0.35),
        radius: 0.18,
    });
    plate.union(boss, 0.15).difference(slot, 0.0)
}

/// Rays from a 24 × 20 lattice of origins (multiples of 1/16) on the plane z = 3, all along one
/// slanted direction, at unit scale.
fn unit_rays() -> Vec<(Point3, Vec3)> {
    let direction = Vec3::new(0.15, -0.1, -1.0).normalize();
    let mut rays = Vec::new();
    for j in 0..20 {
        for i in 0..24 {
            let o = Point3::new(-2.0 + f64::from(i) * 3.0 / 16.0, -1.5 + f64::from(j) * 2.0 / 16.0, 3.0);
            rays.push((o, direction));
        }
    }
    rays
}

/// Casts the unit rays at `unit` and, mapped, at `mapped`, and asserts the same rays hit, at the
/// same points (mapped back) within the march's tolerance, with the same normals.
fn assert_same_hits(unit: &Field, mapped: &Field, map: Map, what: &str) {
    let (unit_surface, mapped_surface) = (Implicit::new(unit.clone()).unwrap(), Implicit::new(mapped.clone()).unwrap());
    // the march's tolerance (1e-6 of the unit box's diagonal) on each side, doubled
    let tolerance = 4.0 * 1e-6 * unit_surface.bounds().diagonal();
    let (mut hits, mut worst) = (0, 0.0f64);
    for (k, (o, d)) in unit_rays().into_iter().enumerate() {
        let origin = map.apply(o).as_vec3();
        let mapped_ray = Ray::new(origin, d);
        // the unit ray from the mapped origin as rounded to f32, mapped back
        let unit_ray = Ray::new(map.back(origin.as_dvec3()).as_vec3(), d);
        let (got, _) = mapped_surface.intersect(&mapped_ray);
        let (want, _) = unit_surface.intersect(&unit_ray);
        match (got, want) {
            (None, None) => {}
            (Some(g), Some(w)) => {
                hits += 1;
                let at = |ray: &Ray, t: f64| ray.origin.as_dvec3() + t * ray.direction.as_dvec3();
                let distance = (map.back(at(&mapped_ray, g.t)) - at(&unit_ray, w.t)).length();
                worst = worst.max(distance);
                assert!(
                    (g.normal - w.normal).length() < 1e-4,
                    "{what}: ray {k}: normal {} against {}",
                    g.normal,
                    w.normal
                );
            }
            (g, w) => panic!("{what}: ray {k} hits {:?} mapped but {:?} at unit scale", g.map(|h| h.t), w.map(|h| h.t)),
        }
    }
    assert!(hits > 80, "{what}: only {hits} rays hit");
    assert!(worst <= tolerance, "{what}: a hit lies {worst} from the unit scene's (tolerance {tolerance})");
}

const FAR: Vector3 = Vector3::new(1e6, -1e6, 2e6);

#[test]
fn implicit_blobs_are_hit_alike_at_every_scale_and_strength() {
    let unit = blobs(Map::UNIT, 1.0);
    for (what, field, map) in [
        ("radii × 1e-6", blobs(Map::scaled(1e-6), 1.0), Map::scaled(1e-6)),
        ("radii × 1e6", blobs(Map::scaled(1e6), 1.0), Map::scaled(1e6)),
        ("strength × 1e-12", blobs(Map::UNIT, 1e-12), Map::UNIT),
        ("at 1e6", blobs(Map { offset: FAR, factor: 1.0 }, 1.0), Map { offset: FAR, factor: 1.0 }),
    ] {
        assert_same_hits(&unit, &field, map, what);
    }
}

#[test]
fn transformed_fields_are_hit_alike_at_every_scale() {
    for (name, unit) in [("blobs", blobs(Map::UNIT, 1.0)), ("shapes", shapes())] {
        for factor in [1e-6, 1e6] {
            let what = format!("{name} scaled by {factor:e}");
            assert_same_hits(&unit, &unit.clone().scaled(factor), Map::scaled(factor), &what);
        }
        let far = Map { offset: FAR, factor: 1.0 };
        assert_same_hits(&unit, &unit.clone().translated(FAR), far, &format!("{name} translated to 1e6"));
    }
}

/// A world at unit scale, mapped: the blobs cast directly, a sphere, a floor and a light, seen
/// from a camera in front.
fn world(map: Map) -> Result<World, RenderError> {
    let f = map.factor as f32;
    let at = |x: f64, y: f64, z: f64| map.apply(Point3::new(x, y, z)).as_vec3();
    let rectangle = |scale: f32, rotate: f32, center: Vec3| {
        let rotation = glam::Quat::from_rotation_x(rotate.to_radians());
        Rectangle::new(Affine3A::from_scale_rotation_translation(Vec3::splat(scale * f), rotation, center))
    };
    let diffuse = |r: f32| Material::Diffuse { reflectance: Vec3::splat(r) };
    let implicit = Implicit::new(blobs(map, 1.0))?;
    let objects = vec![
        Object { shape: isotrace_render::Shape::Implicit(Arc::new(implicit)), material: diffuse(0.7), emission: None },
        Object {
            shape: isotrace_render::Shape::Sphere(Sphere::new(at(-1.2, -0.2, 0.8), 0.4 * f)?),
            material: diffuse(0.5),
            emission: None,
        },
        Object {
            shape: isotrace_render::Shape::Rectangle(rectangle(4.0, -90.0, at(0.0, -0.9, 0.0))?),
            material: diffuse(0.8),
            emission: None,
        },
        Object {
            shape: isotrace_render::Shape::Rectangle(rectangle(1.0, 90.0, at(0.0, 3.0, 1.0))?),
            material: diffuse(0.0),
            emission: Some(Vec3::splat(10.0)),
        },
    ];
    let camera = Camera::look_at(at(0.0, 1.2, 4.5), at(0.0, -0.2, 0.0), Vec3::Y, 40.0, FovAxis::Smaller)?;
    World::new(objects, camera)
}

#[test]
fn worlds_single_precision_cannot_render_are_refused_naming_the_numbers() {
    // mapped: a unit-size world a million units out rendered nearly black (secondary rays left
    // their surfaces 16 units off), one shrunk to 1e-6 all black
    for (map, fix) in [
        (Map { offset: FAR, factor: 1.0 }, "nearer the origin"),
        (Map { offset: FAR, factor: 1e3 }, "nearer the origin"),
        (Map::scaled(1e-6), "scale the scene up"),
        (Map::scaled(1e-3), "scale the scene up"),
    ] {
        let e = world(map).unwrap_err();
        let text = e.to_string();
        assert!(matches!(e, RenderError::Precision(_)), "{map:?}: {text}");
        assert!(text.contains("single precision") && text.contains(fix) && text.contains("across"), "{text}");
    }
    let e = world(Map { offset: FAR, factor: 1.0 }).unwrap_err().to_string();
    assert!(e.contains("1.25e-1") && e.contains("3.2e1"), "the f32 step and the offset at 2e6: {e}");
}

#[test]
fn worlds_it_can_render_give_the_unit_image() {
    let settings =
        |integrator| RenderSettings { width: 40, height: 32, spp: 4, max_depth: Some(4), seed: 3, integrator };
    let unit = world(Map::UNIT).unwrap();
    for map in [Map::scaled(1e6), Map { offset: FAR, factor: 1e5 }, Map::scaled(0.05)] {
        let mapped = world(map).unwrap();
        // the normals integrator is deterministic: the same image but where a pixel's jittered
        // sample grazes an edge
        let (a, b) = (
            render(&mapped, &settings(Integrator::Normals)).unwrap(),
            render(&unit, &settings(Integrator::Normals)).unwrap(),
        );
        let (a, b) = (a.image(), b.image());
        let differ = a.iter().zip(&b).filter(|(x, y)| (*x - *y).abs() > 1e-3).count();
        assert!(differ * 100 <= a.len(), "{map:?}: {differ} of {} values differ", a.len());
        // the path tracer's image agrees in the mean, to well within its noise at 4 samples
        let (a, b) = (
            render(&mapped, &settings(Integrator::Path)).unwrap(),
            render(&unit, &settings(Integrator::Path)).unwrap(),
        );
        let mean = |v: &[f32]| v.iter().map(|&x| f64::from(x)).sum::<f64>() / v.len() as f64;
        let (ma, mb) = (mean(&a.image()), mean(&b.image()));
        assert!(mb > 0.05 && (ma / mb - 1.0).abs() < 0.01, "{map:?}: mean radiance {ma} against {mb}");
    }
}

#[test]
fn preview_without_a_depth_limit_ends_inside_a_closed_mirror() {
    // the camera inside a perfect mirror sphere: every ray bounces forever unless something ends
    // it (before, only floating-point leakage did, after ~10⁸ rays for a 2 × 2 image)
    let mirror = Object {
        shape: isotrace_render::Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0).unwrap()),
        material: Material::Mirror { reflectance: Vec3::ONE },
        emission: Some(Vec3::splat(0.1)),
    };
    let camera = Camera::look_at(Vec3::new(0.0, 0.0, 0.5), Vec3::ZERO, Vec3::Y, 40.0, FovAxis::Smaller).unwrap();
    let world = World::new(vec![mirror], camera).unwrap();
    let settings =
        RenderSettings { width: 4, height: 4, spp: 4, max_depth: None, seed: 1, integrator: Integrator::Preview };
    let counters = isotrace_render::Counters::default();
    let film = isotrace_render::render_counted(&world, &settings, Some(&counters)).unwrap();
    let rays = counters.rays.load(std::sync::atomic::Ordering::Relaxed);
    // 64 bounces, then Russian roulette: ~85 rays a sample on average
    assert!(rays < 64 * 200, "{rays} rays");
    assert!(film.image().iter().all(|p| p.is_finite()));
}
