//! `isotrace render [SCENE] -o out.png --width W --height H --spp N --max-depth D --seed S --threads T`:
//! renders a built-in scene with the path tracer (or another `--integrator`) to PNG (tone-mapped
//! sRGB) or EXR (linear), with a progress bar showing rays/s and the time left.
//!
//! The samples go in passes of a few a pixel. After each pass the run stops once `--time-limit`
//! has passed (writing the image of the samples so far, and the checkpoint), and writes the accumulated film to
//! `--checkpoint` every `--checkpoint-every` seconds; `--resume` continues from that file, and
//! ends with the same image, bit for bit, as an uninterrupted run (see `isotrace_render::render`).
//! `--reference ref.npy` prints the RMSE of the result against a float32 (H, W, 3) numpy array.
//!
//! `--device gpu` renders on the GPU (`isotrace-gpu`: the same streams and strata, in single
//! precision), `auto` on the GPU when an adapter opens and on the CPU otherwise. On the GPU each
//! pass is summed on the device and then added to the film, so a run resumed from a checkpoint
//! gives the uninterrupted run's image when its `--pass` is the same; a checkpoint records the
//! device, and one device's checkpoint is not resumed on the other.

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use isotrace_render::{
    Counters, Film, Integrator, RenderSettings, read_checkpoint, read_npy_rgb, render_samples, write_checkpoint,
    write_image,
};
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// Arguments of `isotrace render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// A built-in render scene (`isotrace scenes` lists them) or a scene file with a `[render]` section.
    #[arg(default_value = "cornell-blobs")]
    pub scene: String,
    /// The output image: .png (8-bit sRGB) or .exr (linear float).
    #[arg(short, long, default_value = "render.png")]
    pub output: PathBuf,
    /// Image width in pixels.
    #[arg(long, default_value_t = 256)]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 256)]
    pub height: u32,
    /// Samples per pixel (jittered strata of the pixel).
    #[arg(long, default_value_t = 64)]
    pub spp: u32,
    /// The most path segments, the camera's counted (Mitsuba's max_depth); -1 for no limit.
    #[arg(long, default_value_t = 8, allow_negative_numbers = true)]
    pub max_depth: i64,
    /// The seed of the random numbers.
    #[arg(long, default_value_t = 0)]
    pub seed: u32,
    /// Worker threads (default: every core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// path, light-only, bsdf-only, preview or normals.
    #[arg(long, default_value = "path")]
    pub integrator: String,
    /// Stop after this many seconds (at the end of a pass, after at least one) and write what is done.
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Write the accumulated film here between passes (for --resume).
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    #[arg(long, default_value_t = 60.0)]
    pub checkpoint_every: f64,
    /// Continue from --checkpoint.
    #[arg(long, requires = "checkpoint")]
    pub resume: bool,
    /// Samples a pixel per pass (checkpoints and the time limit act between passes).
    #[arg(long, default_value_t = 4)]
    pub pass: u32,
    /// Print the RMSE against this float32 (H, W, 3) .npy image.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// cpu, gpu (wgpu: Vulkan, Metal or DX12; `isotrace devices` lists the adapters) or auto (the
    /// GPU when one opens, else the CPU).
    #[arg(long, default_value = "cpu")]
    pub device: String,
}

/// Where the samples are traced.
enum Device {
    Cpu(rayon::ThreadPool),
    Gpu(Box<(isotrace_gpu::Gpu, isotrace_gpu::GpuScene)>),
}

/// Runs `isotrace devices`.
pub fn devices() -> Result<(), String> {
    let adapters = isotrace_gpu::adapters();
    if adapters.is_empty() {
        return Err(isotrace_gpu::GpuError::NoAdapter(String::new()).to_string());
    }
    for (k, a) in adapters.iter().enumerate() {
        println!("{k}: {} ({}, {})", a.name, a.backend, a.device_type);
        println!("   driver: {}", a.driver);
        println!(
            "   limits: storage binding {} MiB, buffer {} MiB, {} workgroups a dimension, {} invocations a workgroup",
            a.max_storage_buffer_binding_size >> 20,
            a.max_buffer_size >> 20,
            a.max_compute_workgroups_per_dimension,
            a.max_compute_invocations_per_workgroup
        );
    }
    Ok(())
}

/// What a checkpoint must match to be continued.
fn description(args: &RenderArgs, settings: &RenderSettings, gpu: bool) -> String {
    let device = if gpu { format!(" device gpu pass {}", args.pass) } else { String::new() };
    format!(
        "scene {} {}x{} spp {} max-depth {:?} seed {} integrator {}{device}",
        args.scene, settings.width, settings.height, settings.spp, settings.max_depth, settings.seed, args.integrator
    )
}

/// Runs `isotrace render`.
pub fn run(args: &RenderArgs) -> Result<(), String> {
    let scene = isotrace_scene::load_world(&args.scene).map_err(|e| e.to_string())?;
    let integrator = Integrator::from_name(&args.integrator)
        .ok_or_else(|| format!("no integrator {:?} (there are: {})", args.integrator, Integrator::NAMES.join(", ")))?;
    let max_depth = match args.max_depth {
        -1 => None,
        d if d >= 1 && d <= i64::from(u32::MAX) => Some(d as u32),
        d => return Err(format!("--max-depth must be at least 1, or -1 for no limit, got {d}")),
    };
    let settings = RenderSettings {
        width: args.width,
        height: args.height,
        spp: args.spp,
        max_depth,
        seed: args.seed,
        integrator,
    };
    settings.check().map_err(|e| e.to_string())?;
    if args.pass == 0 {
        return Err("--pass must be at least 1".into());
    }
    let extension = args.output.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if !matches!(extension.as_deref(), Some("png" | "exr")) {
        return Err(format!("{}: the output must be a .png or an .exr file", args.output.display()));
    }
    let reference = args.reference.as_deref().map(read_npy_rgb).transpose().map_err(|e| e.to_string())?;
    if let Some((h, w, _)) = &reference
        && (*w, *h) != (args.width as usize, args.height as usize)
    {
        return Err(format!("the reference is {w} × {h}, the render {} × {}", args.width, args.height));
    }
    let device = match args.device.as_str() {
        "cpu" => Device::Cpu(
            rayon::ThreadPoolBuilder::new()
                .num_threads(args.threads.unwrap_or(0))
                .build()
                .map_err(|e| e.to_string())?,
        ),
        "gpu" | "auto" => match isotrace_gpu::Gpu::new().and_then(|gpu| {
            let scene = gpu.upload(&scene)?;
            gpu.prepare_render(&scene, &settings)?;
            Ok((gpu, scene))
        }) {
            Ok((gpu, uploaded)) => {
                if !args.quiet {
                    eprintln!("rendering on {} ({})", gpu.adapter().name, gpu.adapter().backend);
                }
                Device::Gpu(Box::new((gpu, uploaded)))
            }
            Err(e) if args.device == "auto" => {
                if !args.quiet {
                    eprintln!("no GPU ({e}); rendering on the CPU");
                }
                Device::Cpu(
                    rayon::ThreadPoolBuilder::new()
                        .num_threads(args.threads.unwrap_or(0))
                        .build()
                        .map_err(|e| e.to_string())?,
                )
            }
            Err(e) => return Err(e.to_string()),
        },
        other => return Err(format!("--device must be cpu, gpu or auto, got {other:?}")),
    };
    let describe = description(args, &settings, matches!(device, Device::Gpu(..)));
    let mut film = match (&args.checkpoint, args.resume) {
        (Some(path), true) => read_checkpoint(path, args.width, args.height, &describe).map_err(|e| e.to_string())?,
        _ => Film::new(args.width, args.height).map_err(|e| e.to_string())?,
    };
    let counters = Counters::default();
    let total = u64::from(settings.spp) * u64::from(settings.width) * u64::from(settings.height);
    let done_before =
        u64::from(film.samples.min(settings.spp)) * u64::from(settings.width) * u64::from(settings.height);
    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(total) };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {percent:>3}% {msg} ETA {eta}")
            .map_err(|e| e.to_string())?
            .progress_chars("█▉▊▋▌▍▎▏ "),
    );
    bar.set_position(done_before);
    let start = Instant::now();
    let mut last_checkpoint = Instant::now();
    let mut stopped_early = false;
    let finished = std::sync::atomic::AtomicBool::new(false);
    std::thread::scope(|scope| -> Result<(), String> {
        let bar_thread = scope.spawn(|| {
            while !finished.load(Ordering::Relaxed) {
                // (woken at the end, so the run does not wait out a period)
                std::thread::park_timeout(Duration::from_millis(200));
                let rays = counters.rays.load(Ordering::Relaxed) as f64;
                let seconds = start.elapsed().as_secs_f64().max(1e-9);
                bar.set_position(done_before + counters.samples.load(Ordering::Relaxed));
                bar.set_message(format!("{:.1} Mrays/s", rays / seconds / 1e6));
            }
        });
        let result = (|| {
            while film.samples < settings.spp {
                let count = args.pass.min(settings.spp - film.samples);
                match &device {
                    Device::Cpu(pool) => pool
                        .install(|| render_samples(&scene, &settings, &mut film, count, Some(&counters)))
                        .map_err(|e| e.to_string())?,
                    Device::Gpu(g) => {
                        g.0.render_samples(&g.1, &settings, &mut film, count, Some(&counters))
                            .map_err(|e| e.to_string())?
                    }
                }
                if let Some(path) = &args.checkpoint
                    && (last_checkpoint.elapsed().as_secs_f64() >= args.checkpoint_every
                        || film.samples == settings.spp)
                {
                    write_checkpoint(path, &film, &describe).map_err(|e| e.to_string())?;
                    last_checkpoint = Instant::now();
                }
                // (checked after a pass, so that every run makes progress)
                if film.samples < settings.spp
                    && args.time_limit.is_some_and(|limit| start.elapsed().as_secs_f64() >= limit)
                {
                    stopped_early = true;
                    break;
                }
            }
            Ok(())
        })();
        finished.store(true, Ordering::Relaxed);
        bar_thread.thread().unpark();
        result
    })?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    if let Some(path) = &args.checkpoint
        && stopped_early
    {
        write_checkpoint(path, &film, &describe).map_err(|e| e.to_string())?;
    }
    write_image(&args.output, &film).map_err(|e| e.to_string())?;
    let samples = counters.samples.load(Ordering::Relaxed) as f64;
    let rays = counters.rays.load(Ordering::Relaxed) as f64;
    println!(
        "{}: {} × {}, {} of {} samples a pixel{} in {seconds:.2} s: {} M samples/s, {} M rays/s",
        args.output.display(),
        settings.width,
        settings.height,
        film.samples,
        settings.spp,
        if stopped_early { " (time limit)" } else { "" },
        three_digits(samples / seconds / 1e6),
        three_digits(rays / seconds / 1e6)
    );
    if let Some((_, _, want)) = reference {
        let got = film.image();
        let mse = got.iter().zip(&want).map(|(a, b)| f64::from(a - b).powi(2)).sum::<f64>() / want.len() as f64;
        println!("RMSE against {}: {:.5}", args.reference.as_ref().expect("given").display(), mse.sqrt());
    }
    Ok(())
}

/// A rate with three significant digits (at least one decimal), so that a software GPU's 0.047 M
/// rays/s does not print as 0.0.
fn three_digits(x: f64) -> String {
    let decimals = if x > 0.0 && x.is_finite() { (2 - x.log10().floor() as i32).clamp(1, 6) } else { 1 };
    format!("{x:.*}", decimals as usize)
}

#[cfg(test)]
mod tests {
    #[test]
    fn rates_keep_three_significant_digits() {
        assert_eq!(super::three_digits(0.04523), "0.0452");
        assert_eq!(super::three_digits(7.341), "7.34");
        assert_eq!(super::three_digits(29.46), "29.5");
        assert_eq!(super::three_digits(1234.5), "1234.5");
        assert_eq!(super::three_digits(0.0), "0.0");
    }
}
