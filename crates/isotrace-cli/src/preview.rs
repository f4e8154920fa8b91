//! The animated preview of `isotrace animate`: pictures from the rasterizer encoded as an animated
//! GIF (through the `image` crate; each picture has at most 256 colours, so its palette is exact and
//! nothing is dithered) or as an APNG (through `png`), streamed into a temporary file beside the
//! destination that is synced and renamed over it only once complete
//! ([`isotrace_geom::atomic_file`]), so a failed or killed run leaves no half-written preview behind.

use isotrace_geom::atomic_file::AtomicFile;
use isotrace_raster::Picture;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// The kinds of preview, by the file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PreviewFormat {
    /// `.gif`: an animated GIF that loops forever.
    Gif,
    /// `.png`: an animated PNG that loops forever; viewers without APNG show the first frame.
    Apng,
}

impl PreviewFormat {
    /// The format named by `path`'s extension (any case), or an error naming the choices.
    pub fn from_path(path: &Path) -> Result<PreviewFormat, String> {
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
        match ext.as_str() {
            "gif" => Ok(PreviewFormat::Gif),
            "png" | "apng" => Ok(PreviewFormat::Apng),
            _ => Err(format!(
                "cannot tell the preview format of {}: use .gif (animated GIF) or .png (animated PNG)",
                path.display()
            )),
        }
    }
}

/// An encoder that takes the preview's pictures one by one.
pub enum PreviewEncoder<'w> {
    /// Frames of an animated GIF.
    Gif(image::codecs::gif::GifEncoder<&'w mut BufWriter<File>>, image::Delay),
    /// Frames of an APNG.
    Apng(png::Writer<&'w mut BufWriter<File>>),
}

impl<'w> PreviewEncoder<'w> {
    /// An encoder of `frames` pictures of `width` × `height` at `fps` into `file`.
    pub fn new(
        format: PreviewFormat,
        file: &'w mut AtomicFile,
        (width, height): (u32, u32),
        frames: u32,
        fps: f64,
    ) -> Result<PreviewEncoder<'w>, String> {
        let path = file.path().display().to_string();
        let writer = file.writer();
        match format {
            PreviewFormat::Gif => {
                let mut encoder = image::codecs::gif::GifEncoder::new(writer);
                encoder.set_repeat(image::codecs::gif::Repeat::Infinite).map_err(|e| format!("{path}: {e}"))?;
                // GIF delays are whole hundredths of a second; the image crate rounds milliseconds down to them
                let delay = image::Delay::from_numer_denom_ms(1000, fps.round().max(1.0) as u32);
                Ok(PreviewEncoder::Gif(encoder, delay))
            }
            PreviewFormat::Apng => {
                let mut encoder = png::Encoder::new(writer, width, height);
                encoder.set_color(png::ColorType::Rgb);
                encoder.set_depth(png::BitDepth::Eight);
                let png_error = |e: png::EncodingError| format!("{path}: {e}");
                encoder.set_animated(frames, 0).map_err(png_error)?;
                let (numerator, denominator) = if fps.fract() == 0.0 && fps <= f64::from(u16::MAX) {
                    (1, fps as u16)
                } else {
                    ((1000.0 / fps).round().clamp(1.0, f64::from(u16::MAX)) as u16, 1000)
                };
                encoder.set_frame_delay(numerator, denominator).map_err(png_error)?;
                Ok(PreviewEncoder::Apng(encoder.write_header().map_err(png_error)?))
            }
        }
    }

    /// Adds the next picture.
    pub fn add(&mut self, picture: &Picture) -> Result<(), String> {
        match self {
            PreviewEncoder::Gif(encoder, delay) => {
                let buffer = image::RgbaImage::from_raw(picture.width, picture.height, picture.rgba())
                    .ok_or("a picture's size does not match its pixels")?;
                encoder
                    .encode_frame(image::Frame::from_parts(buffer, 0, 0, *delay))
                    .map_err(|e| format!("cannot encode a GIF frame: {e}"))
            }
            PreviewEncoder::Apng(writer) => {
                writer.write_image_data(&picture.rgb).map_err(|e| format!("cannot encode an APNG frame: {e}"))
            }
        }
    }

    /// Ends the stream (the GIF trailer, or the APNG's last chunk).
    pub fn finish(self) -> Result<(), String> {
        match self {
            PreviewEncoder::Gif(encoder, _) => {
                // the trailer is written when the encoder is dropped
                drop(encoder);
                Ok(())
            }
            PreviewEncoder::Apng(writer) => writer.finish().map_err(|e| format!("cannot finish the APNG: {e}")),
        }
    }
}
