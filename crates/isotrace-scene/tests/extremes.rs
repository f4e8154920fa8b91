//! Numerical extremes through the scene files: the same scene written at unit scale and with its
//! numbers mapped (positions a million from the origin, radii and lengths times 1e-6 or 1e6,
//! strengths and the threshold times 1e-12) loads to the same surface, with its meshing bounds
//! mapped alike, and renders the unit image, or its world is refused with the numbers named
//! where the renderer's single precision cannot render it (see `isotrace_render::World::new`).

use isotrace_geom::Aabb;
use isotrace_render::{Integrator, RenderSettings, render};
use isotrace_scene::Scene;

/// The scene's text with positions mapped by p ↦ offset + factor · p, lengths times factor and
/// strengths and the threshold times strength.
fn scene_text(offset: [f64; 3], factor: f64, strength: f64) -> String {
    let p = |x: f64, y: f64, z: f64| {
        format!("[{:?}, {:?}, {:?}]", offset[0] + factor * x, offset[1] + factor * y, offset[2] + factor * z)
    };
    let l = |x: f64| format!("{:?}", factor * x);
    let s = |x: f64| format!("{:?}", strength * x);
    format!(
        r#"
[nodes.blobs]
type = "blobby"
kernel = "soft"
threshold = {t}
balls = [
    {{ center = {c1}, radius = {r1}, strength = {s1} }},
    {{ center = {c2}, radius = {r2}, strength = {s1} }},
    {{ center = {c3}, radius = {r3}, strength = {s1} }},
]

[render]
camera = {{ eye = {eye}, target = {target}, fov = 40 }}

[[render.objects]]
shape = "field"
material = {{ type = "diffuse", reflectance = [0.8, 0.3, 0.2] }}

[[render.objects]]
shape = "rectangle"
scale = {floor}
rotate = [-90, 0, 0]
translate = {floor_at}
material = {{ type = "diffuse", reflectance = [0.7, 0.7, 0.7] }}

[[render.objects]]
shape = "rectangle"
scale = {light}
rotate = [90, 0, 0]
translate = {light_at}
material = {{ type = "diffuse", reflectance = [0, 0, 0] }}
emission = [12, 12, 12]
"#,
        t = s(0.5),
        c1 = p(-0.45, 0.05, 0.0),
        c2 = p(0.35, -0.1, 0.12),
        c3 = p(0.0, 0.4, -0.2),
        r1 = l(0.9),
        r2 = l(0.8),
        r3 = l(0.7),
        s1 = s(1.0),
        eye = p(0.0, 1.5, 4.0),
        target = p(0.0, -0.2, 0.0),
        floor = l(4.0),
        floor_at = p(0.0, -0.6, 0.0),
        light = l(1.0),
        light_at = p(0.0, 3.0, 1.0),
    )
}

/// A mapping of the scene's numbers: positions p ↦ offset + factor · p, lengths times factor,
/// strengths times strength.
#[derive(Clone, Copy, Debug)]
struct Numbers {
    offset: [f64; 3],
    factor: f64,
    strength: f64,
}

const UNIT: Numbers = Numbers { offset: [0.0; 3], factor: 1.0, strength: 1.0 };
const FAR: [f64; 3] = [1e6, -1e6, 5e5];

fn load(n: Numbers) -> Scene {
    isotrace_scene::parse(&scene_text(n.offset, n.factor, n.strength), "extreme.toml").unwrap()
}

/// The box `b` of the unit scene, mapped.
fn mapped(b: &Aabb, n: Numbers) -> Aabb {
    let o = glam::DVec3::from_array(n.offset);
    Aabb::new(o + n.factor * b.min, o + n.factor * b.max)
}

#[test]
fn mapped_scene_files_have_the_mapped_surface_and_bounds() {
    let unit = load(UNIT);
    let bounds = unit.bounds().unwrap();
    for n in [
        Numbers { factor: 1e-6, ..UNIT },
        Numbers { factor: 1e6, ..UNIT },
        Numbers { strength: 1e-12, ..UNIT },
        Numbers { offset: FAR, ..UNIT },
    ] {
        let scene = load(n);
        let (got, want) = (scene.bounds().unwrap(), mapped(&bounds, n));
        // the bounds come from interval refinement, which is scale-free: equal to rounding
        let error = (got.min - want.min).abs().max((got.max - want.max).abs()).max_element();
        assert!(error <= 1e-9 * n.factor * bounds.diagonal(), "{n:?}: bounds {got:?} against {want:?}");
        // the same sign everywhere on a lattice through the box
        for i in 0..=20 {
            for j in 0..=20 {
                for k in 0..=20 {
                    let t = glam::DVec3::new(f64::from(i), f64::from(j), f64::from(k)) / 20.0;
                    let p = bounds.min + t * bounds.size();
                    let q = mapped(&Aabb::new(p, p), n).min;
                    let (a, b) = (unit.field.value(p), scene.field.value(q));
                    assert_eq!(a < 0.0, b < 0.0, "{n:?}: φ at {p} is {a}, mapped {b}");
                }
            }
        }
    }
}

#[test]
fn scene_files_render_as_at_unit_scale_or_are_refused() {
    let settings =
        |integrator| RenderSettings { width: 40, height: 32, spp: 4, max_depth: Some(4), seed: 1, integrator };
    let unit = load(UNIT).render.unwrap().world().unwrap();
    for n in [
        Numbers { factor: 1e6, ..UNIT },
        Numbers { strength: 1e-12, ..UNIT },
        Numbers { offset: FAR, factor: 1e5, ..UNIT },
    ] {
        let world = load(n).render.unwrap().world().unwrap();
        let (a, b) = (
            render(&world, &settings(Integrator::Normals)).unwrap(),
            render(&unit, &settings(Integrator::Normals)).unwrap(),
        );
        let (a, b) = (a.image(), b.image());
        let differ = a.iter().zip(&b).filter(|(x, y)| (*x - *y).abs() > 1e-3).count();
        assert!(differ * 100 <= a.len(), "{n:?}: {differ} of {} values differ", a.len());
        let (a, b) =
            (render(&world, &settings(Integrator::Path)).unwrap(), render(&unit, &settings(Integrator::Path)).unwrap());
        let mean = |v: &[f32]| v.iter().map(|&x| f64::from(x)).sum::<f64>() / v.len() as f64;
        let (ma, mb) = (mean(&a.image()), mean(&b.image()));
        assert!(mb > 0.05 && (ma / mb - 1.0).abs() < 0.01, "{n:?}: mean radiance {ma} against {mb}");
    }
    // measured before the refusal: at 1e-6 the image was black, a million units out nearly black
    for n in [
        Numbers { factor: 1e-6, ..UNIT },
        Numbers { offset: FAR, ..UNIT },
        Numbers { offset: FAR, factor: 1e3, ..UNIT },
    ] {
        let e = load(n).render.unwrap().world().unwrap_err().to_string();
        assert!(e.starts_with("precision: the scene is") && e.contains("single precision (f32)"), "{n:?}: {e}");
    }
}
