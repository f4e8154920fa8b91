//! The render loop and the film: pixels in parallel rows, each pixel's samples in order.
//!
//! A pixel's sample `s` takes its position in the pixel from a jittered stratum
//! ([`crate::sampling::Strata`], computed once a row) and every random number from the counter-based generator
//! keyed by (pixel, seed) and counted by (sample, bounce, slot) ([`crate::rng`]). Each pixel's
//! samples are added to its running sum (in `f64`) in the order of `s`, by one thread, so the image
//! is the same bit for bit for any number of threads, and rendering samples `0..k` and later
//! `k..n` onto the same [`Film`] (a checkpoint and a resume) gives exactly the image of `0..n` at
//! once. The box filter is the pixel itself: each sample is uniform over its pixel, weight 1.
//!
//! A row is traced one path at a time by [`crate::integrator`], or, for a scene of diffuse
//! rectangles and cubes on a CPU with AVX2, eight paths at a time by the lanes of
//! [`crate::lanes`], which give the same samples bit for bit. The one choice between them is
//! [`Avx2::get`]: with the token, rows are traced by code compiled for AVX2 and FMA.

use crate::RenderError;
use crate::integrator::{CAMERA_BOUNCE, Integrator, radiance};
use crate::lanes::PathLanes;
use crate::rng::SampleRng;
use crate::sampling::Strata;
use crate::world::World;
use glam::{Vec2, Vec3};
use isotrace_geom::cpu::Avx2;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// The most pixels a film may have (2¹⁶ × 2¹⁶ is far past it; 2²⁸ pixels is 9 GiB at
/// [`FILM_BYTES_PER_PIXEL`], under the polygonizers' default limit of 16 GiB).
pub const MAX_PIXELS: u64 = 1 << 28;

/// The bytes a render holds for each pixel: the film's running sums (three `f64`) and the image
/// made from them (three `f32`).
pub const FILM_BYTES_PER_PIXEL: u64 = 3 * 8 + 3 * 4;

/// The memory a `width` × `height` render holds ([`FILM_BYTES_PER_PIXEL`] a pixel), saturated.
pub fn film_bytes(width: u64, height: u64) -> u64 {
    width.saturating_mul(height).saturating_mul(FILM_BYTES_PER_PIXEL)
}

/// A byte count for people, in GiB past 1 GiB (`9.0 GiB`), else in MiB (a float: counts past
/// `u64::MAX` are said as they are).
fn gib(bytes: f64) -> String {
    let mib = bytes / (1u64 << 20) as f64;
    if mib >= 1024.0 { format!("{:.1} GiB", mib / 1024.0) } else { format!("{mib:.1} MiB") }
}

/// What to render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderSettings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// The most path segments, the camera's included (Mitsuba's `max_depth`); `None`: no limit
    /// but Russian roulette.
    pub max_depth: Option<u32>,
    /// The seed of the random numbers.
    pub seed: u32,
    /// The integrator.
    pub integrator: Integrator,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self { width: 256, height: 256, spp: 64, max_depth: Some(8), seed: 0, integrator: Integrator::Path }
    }
}

impl RenderSettings {
    /// Refuses an empty image, one too large to hold ([`MAX_PIXELS`]), no samples, and a maximum
    /// depth of 0.
    pub fn check(&self) -> Result<(), RenderError> {
        if self.width == 0 || self.height == 0 {
            return Err(RenderError::Settings(format!(
                "the image must have pixels, got {} × {}",
                self.width, self.height
            )));
        }
        let pixels = u64::from(self.width) * u64::from(self.height);
        if pixels > MAX_PIXELS {
            return Err(RenderError::Settings(format!(
                "{} × {} is {pixels} pixels, which would need about {} for the film, more than the {MAX_PIXELS} \
                 pixels ({}) a film may hold",
                self.width,
                self.height,
                gib(pixels as f64 * FILM_BYTES_PER_PIXEL as f64),
                gib(film_bytes(MAX_PIXELS, 1) as f64)
            )));
        }
        if self.spp == 0 {
            return Err(RenderError::Settings("the sample count per pixel must be at least 1".into()));
        }
        if self.max_depth == Some(0) {
            return Err(RenderError::Settings(
                "the maximum depth must be at least 1 (1: only what emits light)".into(),
            ));
        }
        Ok(())
    }
}

/// The accumulated samples of an image: per pixel the sum of its samples' radiance, and how many
/// samples every pixel has.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Per pixel, row-major from the top row, the sum of its samples' RGB radiance.
    pub sums: Vec<[f64; 3]>,
    /// The samples every pixel has so far.
    pub samples: u32,
}

impl Film {
    /// An empty film (checked against [`MAX_PIXELS`]).
    pub fn new(width: u32, height: u32) -> Result<Film, RenderError> {
        RenderSettings { width, height, ..RenderSettings::default() }.check()?;
        let pixels = width as usize * height as usize;
        let mut sums = Vec::new();
        // refused as an error, not an abort, where the memory cannot be had
        sums.try_reserve_exact(pixels).map_err(|_| {
            RenderError::Settings(format!(
                "could not allocate {} for a {width} × {height} film",
                gib(film_bytes(width.into(), height.into()) as f64)
            ))
        })?;
        sums.resize(pixels, [0.0; 3]);
        Ok(Film { width, height, sums, samples: 0 })
    }

    /// The mean radiance per pixel: `height × width × 3` linear RGB, row 0 at the top (zeros
    /// before the first sample).
    pub fn image(&self) -> Vec<f32> {
        let scale = if self.samples == 0 { 0.0 } else { 1.0 / f64::from(self.samples) };
        self.sums.iter().flat_map(|s| s.map(|c| (c * scale) as f32)).collect()
    }
}

/// Running counts of a render, for a progress display: samples and rays traced so far (updated as
/// each row of a pass is done).
#[derive(Debug, Default)]
pub struct Counters {
    /// Pixel samples done.
    pub samples: AtomicU64,
    /// Rays traced (camera, bounce and shadow rays).
    pub rays: AtomicU64,
}

/// Adds samples `film.samples .. film.samples + count` of every pixel of `film`, traced through
/// `scene` with `settings` (whose size must be the film's; its `spp` is the stratification's
/// total), adding each row's samples and rays to `counters` when given.
pub fn render_samples(
    scene: &World,
    settings: &RenderSettings,
    film: &mut Film,
    count: u32,
    counters: Option<&Counters>,
) -> Result<(), RenderError> {
    settings.check()?;
    if (film.width, film.height) != (settings.width, settings.height) {
        return Err(RenderError::Settings(format!(
            "the film is {} × {} but the settings say {} × {}",
            film.width, film.height, settings.width, settings.height
        )));
    }
    let lanes = Avx2::get().and_then(|avx| PathLanes::new(avx, scene, settings.integrator, settings.max_depth));
    render_samples_with(scene, settings, film, count, counters, lanes.as_ref())
}

/// [`render_samples`] with the lane-wise path tracer of [`crate::lanes`] when `lanes` is given
/// (made from `scene` for `settings`' integrator and depth limit).
pub(crate) fn render_samples_with(
    scene: &World,
    settings: &RenderSettings,
    film: &mut Film,
    count: u32,
    counters: Option<&Counters>,
    lanes: Option<&PathLanes>,
) -> Result<(), RenderError> {
    debug_assert!(lanes.is_none_or(|p| p.traces(settings)), "the lanes were made for another integrator or depth");
    let (start, end) = (film.samples, film.samples.saturating_add(count));
    let width = settings.width;
    let avx = Avx2::get();
    film.sums.par_chunks_mut(width as usize).enumerate().for_each(|(y, row)| {
        let rays = render_row(scene, avx, lanes, settings, y as u32, row, start..end);
        if let Some(c) = counters {
            c.samples.fetch_add(u64::from(end - start) * u64::from(width), Ordering::Relaxed);
            c.rays.fetch_add(rays, Ordering::Relaxed);
        }
    });
    film.samples = end;
    Ok(())
}

/// Adds the samples `samples` of every pixel of row `y` to `row`; returns the rays traced. With the
/// token, compiled for AVX2 and FMA (Rust never fuses a multiply and an add by itself, so both
/// compile to the same arithmetic and the same image).
fn render_row(
    scene: &World,
    avx: Option<Avx2>,
    lanes: Option<&PathLanes>,
    settings: &RenderSettings,
    y: u32,
    row: &mut [[f64; 3]],
    samples: std::ops::Range<u32>,
) -> u64 {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx) = avx {
        // SAFETY: the token proves that the CPU has AVX2 and FMA, all `render_row_avx2` needs.
        return unsafe { render_row_avx2(avx, scene, lanes, settings, y, row, samples) };
    }
    // (lanes are made only from the token)
    let _ = (avx, lanes);
    render_row_with(scene, settings, y, row, samples)
}

/// [`render_row_with`] compiled for AVX2 and FMA, or the lane-wise path tracer when `lanes` is
/// given.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn render_row_avx2(
    _: Avx2,
    scene: &World,
    lanes: Option<&PathLanes>,
    settings: &RenderSettings,
    y: u32,
    row: &mut [[f64; 3]],
    samples: std::ops::Range<u32>,
) -> u64 {
    if let Some(p) = lanes {
        let camera = scene.camera.film(settings.width, settings.height);
        return p.render_row(&camera, &Strata::new(settings.spp), settings.seed, (y, settings.width), row, samples);
    }
    render_row_with(scene, settings, y, row, samples)
}

/// Where in pixel `pixel` its sample `sample` (drawing from `rng`, the sample's generator under
/// `seed`) looks: jittered in its stratum by the sample's first two draws, the strata permuted by a
/// key of the pixel and the seed. Both the scalar loop and the lanes place their samples here.
#[inline(always)]
pub(crate) fn pixel_offset(strata: &Strata, rng: &SampleRng, seed: u32, pixel: u32, sample: u32) -> Vec2 {
    let [jx, jy, _, _] = rng.uniform4(CAMERA_BOUNCE, 0);
    strata.position(sample, pixel ^ seed.rotate_left(16), Vec2::new(jx, jy))
}

#[inline(always)]
fn render_row_with(
    scene: &World,
    settings: &RenderSettings,
    y: u32,
    row: &mut [[f64; 3]],
    samples: std::ops::Range<u32>,
) -> u64 {
    let (width, height) = (settings.width, settings.height);
    let camera = scene.camera.film(width, height);
    let strata = Strata::new(settings.spp);
    let mut rays = 0u64;
    for (x, sum) in row.iter_mut().enumerate() {
        let pixel = y * width + x as u32;
        for s in samples.clone() {
            let rng = SampleRng::new(settings.seed, pixel, s);
            let offset = pixel_offset(&strata, &rng, settings.seed, pixel, s);
            let ray = camera.ray(Vec2::new(x as f32, y as f32) + offset);
            let (l, traced) = radiance(scene, ray, &rng, settings.max_depth, settings.integrator);
            rays += u64::from(traced);
            // a NaN or infinite sample is dropped rather than spoiling the pixel
            let l = if l.is_finite() { l } else { Vec3::ZERO };
            for c in 0..3 {
                sum[c] += f64::from(l[c]);
            }
        }
    }
    rays
}

/// Renders the whole image at once: a film with `settings.spp` samples a pixel.
pub fn render(scene: &World, settings: &RenderSettings) -> Result<Film, RenderError> {
    render_counted(scene, settings, None)
}

/// [`render`], adding each row's samples and rays to `counters` when given.
pub fn render_counted(
    scene: &World,
    settings: &RenderSettings,
    counters: Option<&Counters>,
) -> Result<Film, RenderError> {
    settings.check()?;
    let mut film = Film::new(settings.width, settings.height)?;
    render_samples(scene, settings, &mut film, settings.spp, counters)?;
    Ok(film)
}

#[cfg(test)]
mod tests;
