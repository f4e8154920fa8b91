//! Integrators: what one camera ray brings back.
//!
//! - [`Integrator::Path`]: unidirectional path tracing (Kajiya 1986) with next-event estimation
//!   (a light sampled at every diffuse vertex) and multiple importance sampling of the light and
//!   BSDF techniques by the power heuristic (Veach and Guibas 1995), and Russian roulette from the
//!   second segment on (after the first bounce; Mitsuba waits for five) with Mitsuba 3's survival
//!   probability (the throughput's largest channel times η², at most 0.95). Starting it early costs
//!   some variance and saves more time: on the Cornell box at 64 samples (mean of seeds 0-3), from
//!   the third segment RMSE 0.0166 at 1.29 s, from the second 0.0171 at 1.17 s: variance × time
//!   4% lower (Mitsuba's own RMSE there is 0.0205). Depth is counted as Mitsuba counts it:
//!   `max_depth = 1` shows only what emits,
//!   2 adds direct light, and `D` allows paths of `D` segments, the camera's included (so at most
//!   `D − 1` bounces).
//! - [`Integrator::LightOnly`] and [`Integrator::BsdfOnly`]: the same estimator with only one of the
//!   two techniques, weights 1: unbiased too, and the test that MIS is right is that all three agree.
//! - [`Integrator::Preview`]: direct light with hard shadows from one light sample, plus what the
//!   camera sees emitted; specular surfaces followed up to the depth limit. The look of real-time
//!   lighting at a fraction of a path's cost.
//! - [`Integrator::Normals`]: the first hit's normal mapped to `0.5 + 0.5 n` (deterministic).

use crate::rng::SampleRng;
use crate::sampling::power_heuristic;
use crate::world::{World, offset_origin};
use glam::{Vec2, Vec3};
use isotrace_accel::Ray;

/// How camera rays are turned into radiance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Path tracing with next-event estimation and MIS.
    #[default]
    Path,
    /// Path tracing with light sampling only (emission found by BSDF sampling ignored, except
    /// after specular bounces and from the camera).
    LightOnly,
    /// Path tracing with BSDF sampling only.
    BsdfOnly,
    /// Direct light and shadows.
    Preview,
    /// The first hit's normal as a color.
    Normals,
}

impl Integrator {
    /// The names the CLI and Python take.
    pub const NAMES: [&'static str; 5] = ["path", "light-only", "bsdf-only", "preview", "normals"];

    /// The integrator of a name of [`Integrator::NAMES`].
    pub fn from_name(name: &str) -> Option<Integrator> {
        Some(match name {
            "path" => Integrator::Path,
            "light-only" => Integrator::LightOnly,
            "bsdf-only" => Integrator::BsdfOnly,
            "preview" => Integrator::Preview,
            "normals" => Integrator::Normals,
            _ => return None,
        })
    }

    /// Whether a pixel's value is the same for every sample (no randomness past the pixel jitter).
    pub fn is_deterministic(self) -> bool {
        self == Integrator::Normals
    }
}

/// The bounce index of the draws for the pixel position (paths draw from bounce 1 on).
pub(crate) const CAMERA_BOUNCE: u32 = 0;

/// Russian roulette decides whether rays of more segments than this are traced.
pub(crate) const RR_DEPTH: u32 = 1;

/// Specular bounces the preview integrator follows before Russian roulette may end a chain (it
/// has no other end when `max_depth` is `None`).
const PREVIEW_RR_DEPTH: u32 = 64;

/// The radiance along `ray` by `integrator`, with at most `max_depth` segments (`None`: no limit
/// but Russian roulette), and the number of rays traced for it (nearest-hit and shadow rays).
#[inline(always)]
pub(crate) fn radiance(
    scene: &World,
    ray: Ray,
    rng: &SampleRng,
    max_depth: Option<u32>,
    integrator: Integrator,
) -> (Vec3, u32) {
    match integrator {
        Integrator::Normals => (scene.intersect(&ray).map_or(Vec3::ZERO, |h| 0.5 + 0.5 * h.normal), 1),
        Integrator::Preview => preview(scene, ray, rng, max_depth),
        _ => path(scene, ray, rng, max_depth, integrator),
    }
}

#[inline(always)]
fn path(scene: &World, mut ray: Ray, rng: &SampleRng, max_depth: Option<u32>, integrator: Integrator) -> (Vec3, u32) {
    let mut rays = 0u32;
    let (use_light, use_bsdf) = match integrator {
        Integrator::LightOnly => (true, false),
        Integrator::BsdfOnly => (false, true),
        _ => (true, true),
    };
    let mut result = Vec3::ZERO;
    let mut throughput = Vec3::ONE;
    let mut eta = 1.0f32;
    // the previous vertex and the BSDF density of the direction taken from it (None: the camera
    // or a specular bounce, whose emission is always counted in full)
    let mut previous: Option<(Vec3, f32)> = None;
    let mut depth = 1u32;
    loop {
        rays += 1;
        let Some(hit) = scene.intersect(&ray) else { break };
        let object = &scene.objects()[hit.object as usize];
        let wo = -ray.direction;
        let front = hit.normal.dot(wo) > 0.0;
        if let Some(emitted) = object.emission
            && front
        {
            let weight = match previous {
                None => 1.0,
                Some(_) if !use_light => 1.0,
                Some(_) if !use_bsdf => 0.0,
                Some((from, pdf)) => power_heuristic(pdf, scene.light_pdf(from, &hit)),
            };
            result += throughput * emitted * weight;
        }
        if max_depth.is_some_and(|d| depth >= d) {
            break;
        }
        let material = object.material;
        let ([pick_light, lu, lv, lface], [bu, bv, pick, survive]) = rng.uniform4x2(depth);
        // next-event estimation at non-specular vertices
        if use_light
            && !material.is_specular()
            && front
            && let Some(light) = scene.sample_light(hit.point, [pick_light, lu, lv, lface])
        {
            let f = material.eval(wo, light.direction, hit.normal);
            if f != Vec3::ZERO && {
                rays += 1;
                scene.visible(hit.point, hit.normal, light.point, light.normal)
            } {
                let weight = if use_bsdf {
                    power_heuristic(light.pdf, material.pdf(wo, light.direction, hit.normal))
                } else {
                    1.0
                };
                result += throughput * f * light.radiance * (weight / light.pdf);
            }
        }
        let Some(sample) = material.sample(wo, hit.normal, Vec2::new(bu, bv), pick) else { break };
        throughput *= sample.weight;
        eta *= sample.eta;
        previous = if sample.specular { None } else { Some((hit.point, sample.pdf)) };
        // leave on the side the new direction goes to
        let side = if sample.wi.dot(hit.normal) >= 0.0 { hit.normal } else { -hit.normal };
        ray = Ray::new(offset_origin(hit.point, side), sample.wi);
        depth += 1;
        if depth > RR_DEPTH {
            let q = (throughput.max_element() * eta * eta).min(0.95);
            // (a NaN q ends the path too)
            if survive >= q || q.is_nan() {
                break;
            }
            throughput /= q;
        }
        if throughput == Vec3::ZERO {
            break;
        }
    }
    (result, rays)
}

#[inline(always)]
fn preview(scene: &World, mut ray: Ray, rng: &SampleRng, max_depth: Option<u32>) -> (Vec3, u32) {
    let mut throughput = Vec3::ONE;
    let mut total = Vec3::ZERO;
    let mut depth = 1u32;
    let mut rays = 0u32;
    loop {
        rays += 1;
        let Some(hit) = scene.intersect(&ray) else { return (total, rays) };
        let object = &scene.objects()[hit.object as usize];
        let wo = -ray.direction;
        let front = hit.normal.dot(wo) > 0.0;
        if let Some(e) = object.emission
            && front
        {
            total += throughput * e;
        }
        match object.material {
            material if !material.is_specular() => {
                let [pick, u, v, face] = rng.uniform4(depth, 0);
                if front && let Some(light) = scene.sample_light(hit.point, [pick, u, v, face]) {
                    rays += 1;
                    if scene.visible(hit.point, hit.normal, light.point, light.normal) {
                        total +=
                            throughput * material.eval(wo, light.direction, hit.normal) * light.radiance / light.pdf;
                    }
                }
                return (total, rays);
            }
            material => {
                if max_depth.is_some_and(|d| depth >= d) {
                    return (total, rays);
                }
                let [u, v, pick, survive] = rng.uniform4(depth, 1);
                let Some(s) = material.sample(wo, hit.normal, Vec2::new(u, v), pick) else { return (total, rays) };
                throughput *= s.weight;
                // Without a depth limit, a chain of mirrors could go on for as long as its
                // throughput lasts (forever, in a closed box of perfect mirrors): past
                // PREVIEW_RR_DEPTH bounces, Russian roulette ends it, unbiased, after ~20 more
                // bounces on average. Ordinary scenes never get that deep, so their previews stay
                // deterministic.
                if depth >= PREVIEW_RR_DEPTH {
                    let q = throughput.max_element().min(0.95);
                    if survive >= q || q.is_nan() {
                        return (total, rays);
                    }
                    throughput /= q;
                }
                if throughput == Vec3::ZERO {
                    return (total, rays);
                }
                let side = if s.wi.dot(hit.normal) >= 0.0 { hit.normal } else { -hit.normal };
                ray = Ray::new(offset_origin(hit.point, side), s.wi);
                depth += 1;
            }
        }
    }
}
