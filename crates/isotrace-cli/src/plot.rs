//! `isotrace plot-kernels`: every force function F(r) (R = 1, strength 1) on one chart, so that
//! their shapes (where each falls to half, how smoothly each reaches zero at the radius) can be
//! compared at a glance; drawn with plotters and written atomically as PNG
//! ([`isotrace_geom::atomic_file`]).

use clap::Args;
use isotrace_field::Kernel;
use isotrace_geom::atomic_file::write_atomically;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::{Path, PathBuf};

/// Arguments of `isotrace plot-kernels`.
#[derive(Args, Debug)]
pub struct PlotArgs {
    /// The output image (PNG).
    #[arg(short, long, default_value = "kernels.png")]
    pub output: PathBuf,
    /// Image width in pixels.
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u32).range(200..=8000))]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 640, value_parser = clap::value_parser!(u32).range(150..=8000))]
    pub height: u32,
    /// A TrueType font for the labels (default: DejaVu Sans or the first .ttf under /usr/share/fonts).
    #[arg(long)]
    pub font: Option<PathBuf>,
}

/// Places a TrueType font is commonly found on Linux, macOS and Windows.
const FONT_CANDIDATES: [&str; 5] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/Library/Fonts/Arial.ttf",
    "C:\\Windows\\Fonts\\arial.ttf",
];

fn find_ttf(dir: &Path, depth: u32) -> Option<PathBuf> {
    let mut entries: Vec<_> = std::fs::read_dir(dir).ok()?.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in &entries {
        if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("ttf")) {
            return Some(p.clone());
        }
    }
    if depth == 0 {
        return None;
    }
    entries.iter().filter(|p| p.is_dir()).find_map(|p| find_ttf(p, depth - 1))
}

fn load_font(explicit: Option<&Path>) -> Result<(), String> {
    let path = match explicit {
        Some(p) => p.to_path_buf(),
        None => FONT_CANDIDATES
            .iter()
            .map(PathBuf::from)
            .find(|p| p.exists())
            .or_else(|| find_ttf(Path::new("/usr/share/fonts"), 3))
            .ok_or("no TrueType font found for the labels; pass --font FILE.ttf (on Debian: apt-get install fonts-dejavu-core)")?,
    };
    let bytes = std::fs::read(&path).map_err(|e| format!("cannot read font {}: {e}", path.display()))?;
    // plotters keeps registered fonts for the life of the process
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
        .map_err(|_| format!("{} is not a usable TrueType font", path.display()))
}

/// The curves: the default kernels, and Blinn's with a gentler blobbiness for comparison.
fn curves() -> Vec<(String, Kernel)> {
    let mut v: Vec<(String, Kernel)> = Kernel::ALL
        .iter()
        .map(|k| match k {
            Kernel::Blinn { blobbiness } => (format!("Blinn blobby (b = {blobbiness})"), *k),
            _ => (k.title().to_string(), *k),
        })
        .collect();
    v.insert(1, ("Blinn blobby (b = 3)".into(), Kernel::Blinn { blobbiness: 3.0 }));
    v
}

/// Runs `isotrace plot-kernels`.
pub fn run(args: &PlotArgs) -> Result<(), String> {
    if !args.output.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
        return Err(format!("{}: plot-kernels writes PNG; give an output ending in .png", args.output.display()));
    }
    load_font(args.font.as_deref())?;
    let mut pixels = vec![0u8; args.width as usize * args.height as usize * 3];
    draw(&mut pixels, args.width, args.height).map_err(|e| format!("cannot draw {}: {e}", args.output.display()))?;
    write_atomically(&args.output, |out| {
        image::write_buffer_with_format(
            out,
            &pixels,
            args.width,
            args.height,
            image::ExtendedColorType::Rgb8,
            image::ImageFormat::Png,
        )
        .map_err(std::io::Error::other)
    })
    .map_err(|e| e.to_string())?;
    println!("wrote {}", args.output.display());
    Ok(())
}

/// Draws the chart into `pixels` (RGB, `width` × `height`).
fn draw(pixels: &mut [u8], width: u32, height: u32) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::with_buffer(pixels, (width, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption("Comparison of force functions (R = 1, strength 1)", ("sans-serif", 26))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..1.1f64, -0.02..1.05f64)?;
    chart
        .configure_mesh()
        .x_desc("distance r from the skeleton")
        .y_desc("field F(r)")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    let palette = [
        RGBColor(214, 39, 40),
        RGBColor(255, 127, 14),
        RGBColor(31, 119, 180),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
    ];
    let steps = 600;
    for (i, (label, kernel)) in curves().into_iter().enumerate() {
        let color = palette[i % palette.len()];
        let points = (0..=steps).map(|s| {
            let r = 1.1 * s as f64 / steps as f64;
            (r, kernel.value(r * r, 1.0))
        });
        chart
            .draw_series(LineSeries::new(points, color.stroke_width(3)))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3)));
    }
    // the usual threshold, where the soft object's surface sits at r = R/2
    chart
        .draw_series(LineSeries::new([(0.0, 0.5), (1.1, 0.5)], BLACK.mix(0.35).stroke_width(1)))?
        .label("threshold τ = 0.5")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK.mix(0.35)));
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 16))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK.mix(0.3))
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    root.present()?;
    Ok(())
}
