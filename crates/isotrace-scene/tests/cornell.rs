//! The built-in Cornell box against Mitsuba 3: the same scene as `mitsuba.cornell_box()` (from the
//! dictionary in the team's shared test data beside the checkout), and renders whose RMSE against Mitsuba's 8192-sample reference
//! is no worse than Mitsuba's own at 64 samples and falls as 1/√spp; the MIS, light-only and
//! BSDF-only estimators agree.

use isotrace_render::{CORNELL_CAMERA, CORNELL_FOV, CORNELL_LIGHT, CORNELL_SHAPES, cornell};
use isotrace_render::{Film, Integrator, RenderSettings, render};
use std::path::PathBuf;

fn shared(name: &str) -> Option<PathBuf> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data").join(name);
    if path.exists() {
        Some(path)
    } else if std::env::var("CI").is_ok_and(|v| v == "true") {
        // CI has the shared data beside the clone: its absence there is a broken setup, not a skip
        panic!("{} is absent, and CI=true: the shared test data must sit beside the checkout", path.display());
    } else {
        eprintln!("SKIPPED: {} is absent (the shared test data sits beside the checkout)", path.display());
        None
    }
}

fn rows(value: &serde_json::Value) -> [[f32; 4]; 3] {
    let m = &value["to_world"]["matrix_row_major"];
    std::array::from_fn(|r| std::array::from_fn(|c| m[r][c].as_f64().unwrap() as f32))
}

#[test]
fn the_built_in_cornell_box_is_mitsubas() {
    let Some(path) = shared("mitsuba_cornell_box.json") else { return };
    let dict: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let close = |a: [[f32; 4]; 3], b: [[f32; 4]; 3]| {
        a.iter().flatten().zip(b.iter().flatten()).all(|(x, y)| (x - y).abs() < 1e-6)
    };
    let color = |v: &serde_json::Value| -> [f32; 3] { std::array::from_fn(|k| v["value"][k].as_f64().unwrap() as f32) };
    for (name, kind, matrix, reflectance) in CORNELL_SHAPES {
        let shape = &dict[name];
        assert_eq!(shape["type"], kind, "{name}");
        assert!(close(rows(shape), matrix), "{name}");
        let bsdf = &dict[shape["bsdf"]["id"].as_str().unwrap()];
        assert_eq!(color(&bsdf["reflectance"]), reflectance, "{name}");
    }
    assert_eq!(color(&dict["light"]["emitter"]["radiance"]), CORNELL_LIGHT);
    let sensor = &dict["sensor"];
    assert!(close(rows(sensor), CORNELL_CAMERA));
    assert_eq!(sensor["fov"].as_f64().unwrap() as f32, CORNELL_FOV);
    assert_eq!(sensor["fov_axis"], "smaller");
    assert_eq!(sensor["film"]["rfilter"]["type"], "box");
    assert_eq!(dict["integrator"]["max_depth"], 8);
    // every shape of the dictionary is here
    let shapes =
        dict.as_object().unwrap().values().filter(|v| matches!(v["type"].as_str(), Some("rectangle" | "cube"))).count();
    assert_eq!(shapes, CORNELL_SHAPES.len());
}

/// A float32 (256, 256, 3) .npy file's values (read by the renderer's reader, as the CLI's
/// `--reference` reads it).
fn read_reference(path: &std::path::Path) -> Vec<f32> {
    let (h, w, values) = isotrace_render::read_npy_rgb(path).unwrap();
    assert_eq!((h, w), (256, 256));
    values
}

fn rmse(a: &[f32], b: &[f32]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| f64::from(x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

#[test]
fn cornell_matches_mitsubas_reference_and_converges() {
    let Some(path) = shared("cornell_ref_256_box_8192spp.npy") else { return };
    let reference = read_reference(&path);
    let scene = cornell().unwrap();
    let error = |spp: u32| {
        let settings =
            RenderSettings { width: 256, height: 256, spp, max_depth: Some(8), seed: 0, integrator: Integrator::Path };
        rmse(&render(&scene, &settings).unwrap().image(), &reference)
    };
    let (e16, e64) = (error(16), error(64));
    eprintln!("RMSE against Mitsuba's reference: {e16:.4} at 16 spp, {e64:.4} at 64 spp");
    // Mitsuba's own at 64 spp is about 0.02 to 0.025
    assert!(e64 <= 0.021, "RMSE {e64} at 64 spp");
    // 1/√spp: a factor 2 from 16 to 64 samples (a bias would flatten it)
    assert!(e16 / e64 > 1.8, "RMSE {e16} -> {e64}");
}

#[test]
fn mis_light_only_and_bsdf_only_agree_on_the_cornell_box() {
    let scene = cornell().unwrap();
    let film = |integrator| -> Film {
        render(&scene, &RenderSettings { width: 48, height: 48, spp: 64, max_depth: Some(8), seed: 5, integrator })
            .unwrap()
    };
    let (mis, light, bsdf) = (film(Integrator::Path), film(Integrator::LightOnly), film(Integrator::BsdfOnly));
    // per channel, the mean over the image of the per-pixel difference is zero within its error
    for (name, other) in [("light-only", &light), ("bsdf-only", &bsdf)] {
        let (a, b) = (mis.image(), other.image());
        for c in 0..3 {
            let d: Vec<f64> = a.chunks(3).zip(b.chunks(3)).map(|(p, q)| f64::from(p[c] - q[c])).collect();
            let n = d.len() as f64;
            let mean = d.iter().sum::<f64>() / n;
            let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            let z = mean / (sd / n.sqrt());
            assert!(z.abs() < 4.0, "MIS vs {name}, channel {c}: z = {z}");
        }
    }
    // and MIS is the least noisy of the three (against a 4× longer MIS render)
    let reference = render(
        &scene,
        &RenderSettings { width: 48, height: 48, spp: 256, max_depth: Some(8), seed: 6, integrator: Integrator::Path },
    )
    .unwrap()
    .image();
    let (e_mis, e_light, e_bsdf) =
        (rmse(&mis.image(), &reference), rmse(&light.image(), &reference), rmse(&bsdf.image(), &reference));
    assert!(e_mis < e_bsdf && e_mis <= e_light * 1.05, "RMSE: MIS {e_mis}, light {e_light}, bsdf {e_bsdf}");
}

#[test]
fn the_blob_scenes_render_their_fields_directly() {
    use isotrace_render::Shape;
    for (name, fields) in [("cornell-blobs", 2), ("two-metaballs", 1)] {
        let scene = isotrace_scene::builtin_world(name).unwrap();
        assert_eq!(scene.objects().iter().filter(|o| matches!(o.shape, Shape::Implicit(_))).count(), fields, "{name}");
        let settings =
            RenderSettings { width: 32, height: 32, spp: 2, max_depth: Some(4), seed: 0, integrator: Integrator::Path };
        let image = render(&scene, &settings).unwrap().image();
        assert!(image.iter().all(|v| v.is_finite() && *v >= 0.0), "{name}");
        // the normals image shows the fields where they are: some pixel of each field's colour
        let normals = render(&scene, &RenderSettings { integrator: Integrator::Normals, ..settings }).unwrap().image();
        assert!(normals.iter().any(|&v| v > 0.0), "{name}");
    }
    // the blue blobs are left of the middle in the Cornell box, at the bottom (under the warm light
    // the white walls reflect more red than blue, the blobs more blue than red)
    let scene = isotrace_scene::builtin_world("cornell-blobs").unwrap();
    let image = render(
        &scene,
        &RenderSettings { width: 64, height: 64, spp: 8, max_depth: Some(3), seed: 0, integrator: Integrator::Path },
    )
    .unwrap()
    .image();
    let at = |x: usize, y: usize| &image[(y * 64 + x) * 3..(y * 64 + x) * 3 + 3];
    let blue = (40..56).flat_map(|y| (16..30).map(move |x| (x, y))).filter(|&(x, y)| at(x, y)[2] > at(x, y)[0]).count();
    assert!(blue > 20, "{blue} bluish pixels where the blobs are");
}
