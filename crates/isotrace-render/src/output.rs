//! Writing images and checkpoints: PNG (tone-mapped to 8-bit sRGB), OpenEXR (linear `f32`), and a
//! film's accumulated sums, which a later run reads back to continue the render.
//!
//! Every file is written to a temporary file beside its destination, synced and renamed over it
//! ([`isotrace_geom::atomic_file`]), so a killed render leaves the previous checkpoint or image
//! whole, never half of a new one.
//!
//! PNG values are the linear radiance clamped to `[0, 1]` and encoded with the sRGB transfer
//! function (IEC 61966-2-1). A checkpoint is little-endian: the magic `ISOTRACE-FILM-1\n`, the
//! width, height and sample count (`u32`), the length and bytes of the caller's description of
//! what is being rendered (compared on resume, so a checkpoint cannot continue a different
//! render), then the per-pixel sums as `f64`. Reference images are read from numpy's `.npy`
//! (version 1, 2 or 3 headers, little-endian float32 in C order).

use crate::RenderError;
use crate::render::Film;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

const MAGIC: &[u8; 16] = b"ISOTRACE-FILM-1\n";

/// The sRGB encoding of a linear value in `[0, 1]`.
pub fn srgb_encode(linear: f32) -> f32 {
    let c = linear.clamp(0.0, 1.0);
    if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
}

/// 8-bit sRGB RGB bytes of a linear image (`height × width × 3`).
pub fn to_srgb8(linear: &[f32]) -> Vec<u8> {
    linear.iter().map(|&c| (srgb_encode(if c.is_nan() { 0.0 } else { c }) * 255.0 + 0.5) as u8).collect()
}

fn io_error(path: &Path, e: impl std::fmt::Display) -> RenderError {
    RenderError::Io(format!("{}: {e}", path.display()))
}

/// Writes `path` through a temporary file synced and renamed over it once complete
/// ([`isotrace_geom::atomic_file`]).
fn write_atomically(
    path: &Path,
    body: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), RenderError> {
    isotrace_geom::atomic_file::write_atomically(path, body).map_err(|e| RenderError::Io(e.to_string()))
}

/// Writes a film's mean image as PNG (`.png`) or OpenEXR (`.exr`), by the path's extension.
pub fn write_image(path: &Path, film: &Film) -> Result<(), RenderError> {
    let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let (w, h) = (film.width, film.height);
    let linear = film.image();
    match extension.as_deref() {
        Some("png") => write_atomically(path, |out| {
            image::write_buffer_with_format(
                out,
                &to_srgb8(&linear),
                w,
                h,
                image::ExtendedColorType::Rgb8,
                image::ImageFormat::Png,
            )
            .map_err(std::io::Error::other)
        }),
        Some("exr") => {
            let buffer =
                image::Rgb32FImage::from_raw(w, h, linear).ok_or_else(|| io_error(path, "image size mismatch"))?;
            write_atomically(path, |out| {
                image::DynamicImage::ImageRgb32F(buffer)
                    .write_to(out, image::ImageFormat::OpenExr)
                    .map_err(std::io::Error::other)
            })
        }
        _ => Err(RenderError::Io(format!("{}: the image must be a .png or an .exr file", path.display()))),
    }
}

/// Writes `film` as a checkpoint of the render `description` names.
pub fn write_checkpoint(path: &Path, film: &Film, description: &str) -> Result<(), RenderError> {
    write_atomically(path, |out| write_checkpoint_to(out, film, description))
}

/// Writes the bytes of a checkpoint of `film` for the render `description` names to `out` (what
/// [`write_checkpoint`] puts in its file; [`parse_checkpoint`] reads them back).
pub fn write_checkpoint_to(out: &mut impl Write, film: &Film, description: &str) -> std::io::Result<()> {
    let length = u32::try_from(description.len())
        .map_err(|_| std::io::Error::other("the render's description is longer than 4 GiB"))?;
    out.write_all(MAGIC)?;
    for v in [film.width, film.height, film.samples, length] {
        out.write_all(&v.to_le_bytes())?;
    }
    out.write_all(description.as_bytes())?;
    for s in &film.sums {
        for c in s {
            out.write_all(&c.to_le_bytes())?;
        }
    }
    Ok(())
}

/// Reads a checkpoint written by [`write_checkpoint`] for the render `description` names, of a
/// `width` × `height` film; refuses another render's checkpoint, another size, and a truncated or
/// foreign file, naming the file and what differs ([`parse_checkpoint`] on the file's bytes).
pub fn read_checkpoint(path: &Path, width: u32, height: u32, description: &str) -> Result<Film, RenderError> {
    let bytes = std::fs::read(path).map_err(|e| io_error(path, e))?;
    parse_checkpoint(&bytes, width, height, description).map_err(|e| match e {
        RenderError::Checkpoint(what) => RenderError::Checkpoint(format!("{}: {what}", path.display())),
        other => other,
    })
}

/// Parses the bytes of a checkpoint (see [`read_checkpoint`]): a [`RenderError::Checkpoint`] says
/// what is wrong when they are not a checkpoint, are cut short or too long, or were made for
/// another render (a description that differs in any byte) or another film size.
pub fn parse_checkpoint(bytes: &[u8], width: u32, height: u32, description: &str) -> Result<Film, RenderError> {
    let bad = |what: String| RenderError::Checkpoint(what);
    if bytes.len() < 32 || &bytes[..16] != MAGIC {
        return Err(bad("not an isotrace checkpoint".into()));
    }
    let word = |k: usize| u32::from_le_bytes(bytes[16 + 4 * k..20 + 4 * k].try_into().expect("4 bytes"));
    let (w, h, samples, len) = (word(0), word(1), word(2), word(3) as usize);
    let text_end = 32 + len;
    if bytes.len() < text_end {
        return Err(bad("truncated".into()));
    }
    // compared byte for byte: a lossy decoding would let a description whose invalid bytes
    // differ pass for this one
    let stored = &bytes[32..text_end];
    if stored != description.as_bytes() {
        let stored = String::from_utf8_lossy(stored);
        return Err(bad(format!("made for another render ({stored}), not this one ({description})")));
    }
    if (w, h) != (width, height) {
        return Err(bad(format!("made for a {w} × {h} image, not {width} × {height}")));
    }
    // in u64: 24 bytes for each of up to 2^64 pixels would overflow usize
    let pixels = u64::from(w) * u64::from(h);
    let expected = pixels.checked_mul(24);
    if expected != Some((bytes.len() - text_end) as u64) {
        let expected = expected.map_or_else(|| "more than 2^64".to_owned(), |n| format!("the {n}"));
        return Err(bad(format!("holds {} bytes of sums, not {expected} of {pixels} pixels", bytes.len() - text_end)));
    }
    let sums = bytes[text_end..]
        .chunks_exact(24)
        .map(|c| [0, 1, 2].map(|k| f64::from_le_bytes(c[8 * k..8 * k + 8].try_into().expect("8 bytes"))))
        .collect();
    Ok(Film { width: w, height: h, sums, samples })
}

/// Reads a little-endian float32 .npy array of shape (h, w, 3) (a reference image): its height,
/// width and values; the error names the file and what is wrong with it ([`parse_npy_rgb`] on
/// the file's bytes).
pub fn read_npy_rgb(path: &Path) -> Result<(usize, usize, Vec<f32>), RenderError> {
    let bytes = std::fs::read(path).map_err(|e| RenderError::Io(format!("{}: {e}", path.display())))?;
    parse_npy_rgb(&bytes).map_err(|e| match e {
        RenderError::Io(what) => RenderError::Io(format!("{}: {what}", path.display())),
        other => other,
    })
}

/// Parses the bytes of a .npy file (format versions 1, 2 and 3) holding a little-endian float32
/// array of shape (h, w, 3) in C order: its height, width and values. A [`RenderError::Io`] says
/// what is wrong: another format, version, dtype, order or shape, a header cut short, or data of
/// another size than the shape's.
pub fn parse_npy_rgb(bytes: &[u8]) -> Result<(usize, usize, Vec<f32>), RenderError> {
    let bad = |what: &str| RenderError::Io(what.to_owned());
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("not a .npy file"));
    }
    // version 1 has a 2-byte header length; versions 2 and 3 (3: the header may be UTF-8) 4 bytes
    let (header_len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            let length = bytes.get(8..12).ok_or_else(|| bad("truncated: the header length is cut off"))?;
            (u32::from_le_bytes(length.try_into().expect("4 bytes")) as usize, 12)
        }
        version => return Err(bad(&format!(".npy format version {version} is not supported (only 1, 2 and 3)"))),
    };
    let header = std::str::from_utf8(bytes.get(start..start + header_len).ok_or_else(|| bad("truncated"))?)
        .map_err(|_| bad("bad header"))?;
    if !header.contains("'<f4'") || header.contains("'fortran_order': True") {
        return Err(bad("expected little-endian float32 in C order"));
    }
    let shape =
        header.split("'shape':").nth(1).and_then(|s| s.split(['(', ')']).nth(1)).ok_or_else(|| bad("no shape"))?;
    let dims: Vec<usize> = shape
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().map_err(|_| bad("bad shape")))
        .collect::<Result<_, _>>()?;
    let [h, w, 3] = dims[..] else { return Err(bad(&format!("expected shape (H, W, 3), got {dims:?}"))) };
    let data = &bytes[start + header_len..];
    let expected = h.checked_mul(w).and_then(|n| n.checked_mul(3 * 4));
    if expected != Some(data.len()) {
        let expected = expected.map_or_else(|| "more than memory can hold".to_owned(), |n| n.to_string());
        return Err(bad(&format!(
            "the data does not match the shape ({h}, {w}, 3): {} bytes of data, not {expected}",
            data.len()
        )));
    }
    Ok((h, w, data.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_has_its_breakpoints() {
        assert_eq!(srgb_encode(0.0), 0.0);
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_encode(0.18) - 0.4613).abs() < 1e-3);
        assert_eq!(to_srgb8(&[2.0, -1.0, f32::NAN]), vec![255, 0, 0]);
    }

    /// A version-1 .npy file of `shape` and `values` (`descr` its dtype).
    fn npy(descr: &str, shape: &str, values: &[f32]) -> Vec<u8> {
        let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
        while (10 + header.len() + 1) % 64 != 0 {
            header.push(' ');
        }
        header.push('\n');
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend((header.len() as u16).to_le_bytes());
        bytes.extend(header.as_bytes());
        bytes.extend(values.iter().flat_map(|v| v.to_le_bytes()));
        bytes
    }

    #[test]
    fn npy_references_are_read_and_bad_ones_named() {
        let dir = std::env::temp_dir().join(format!("isotrace-npy-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("good.npy");
        let values: Vec<f32> = (0..12).map(|k| k as f32 * 0.5).collect();
        std::fs::write(&good, npy("<f4", "(2, 2, 3)", &values)).unwrap();
        assert_eq!(read_npy_rgb(&good).unwrap(), (2, 2, values.clone()));
        for (name, bytes, why) in [
            ("f8.npy", npy("<f8", "(2, 2, 3)", &values), "float32"),
            ("gray.npy", npy("<f4", "(2, 6)", &values), "shape"),
            ("short.npy", npy("<f4", "(2, 3, 3)", &values), "does not match"),
            ("text.npy", b"not numpy at all".to_vec(), "not a .npy"),
        ] {
            let path = dir.join(name);
            std::fs::write(&path, bytes).unwrap();
            let err = read_npy_rgb(&path).unwrap_err().to_string();
            assert!(err.contains(name) && err.contains(why), "{name}: {err}");
        }
        assert!(read_npy_rgb(&dir.join("absent.npy")).unwrap_err().to_string().contains("absent.npy"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Found by the `npy` fuzz target: a version-2 file cut off inside its header length
    /// panicked on a slice out of range.
    #[test]
    fn a_header_length_cut_off_is_an_error() {
        let e = parse_npy_rgb(b"\x93NUMPY\x02\x00t\x93N").unwrap_err().to_string();
        assert!(e.contains("truncated") && e.contains("header length"), "{e}");
        let e = parse_npy_rgb(b"\x93NUMPY\x04\x00\x00\x00\x00\x00").unwrap_err().to_string();
        assert!(e.contains("version 4 is not supported"), "{e}");
    }

    /// A shape whose size overflows (2^62 × 4 × 3 values) is refused, not wrapped around to the
    /// data's length (found by reading the code while writing the `npy` fuzz target).
    #[test]
    fn a_shape_too_large_to_hold_is_an_error() {
        let e = parse_npy_rgb(&npy("<f4", "(4611686018427387904, 4, 3)", &[0.0; 3])).unwrap_err().to_string();
        assert!(e.contains("does not match the shape") && e.contains("more than memory can hold"), "{e}");
        let e = parse_npy_rgb(&npy("<f4", "(2, 2, 3)", &[0.0; 3])).unwrap_err().to_string();
        assert!(e.contains("12 bytes of data, not 48"), "{e}");
        let mut v3 = npy("<f4", "(1, 1, 3)", &[1.0, 2.0, 3.0]);
        // version 3 differs from version 2 only in the header's encoding: rewrite the version-1 prefix
        let header_len = u16::from_le_bytes([v3[8], v3[9]]);
        v3.splice(6..10, [3, 0].into_iter().chain(u32::from(header_len).to_le_bytes()));
        assert_eq!(parse_npy_rgb(&v3).unwrap(), (1, 1, vec![1.0, 2.0, 3.0]));
    }

    /// Found by the `checkpoint` fuzz target: the descriptions were compared after a lossy
    /// decoding, so a stored description with an invalid byte matched another one whose byte
    /// differed (both decode to U+FFFD).
    #[test]
    fn descriptions_are_compared_byte_for_byte() {
        let mut file = MAGIC.to_vec();
        for v in [1u32, 1, 1, 14] {
            file.extend(v.to_le_bytes());
        }
        file.extend(b"furnace seed \xc5");
        file.extend([1.0f64, 1.0, 1.0].iter().flat_map(|c| c.to_le_bytes()));
        let e = parse_checkpoint(&file, 1, 1, "furnace seed \u{fffd}").unwrap_err().to_string();
        assert!(e.contains("another render"), "{e}");
        let film = parse_checkpoint(&file, 1, 1, &String::from_utf8_lossy(b"furnace seed \xc5"));
        assert!(film.is_err(), "the stored bytes are not the description's");
    }

    /// The film's size in bytes is computed without overflow for the largest sizes a header holds
    /// (found by reading the code while writing the `checkpoint` fuzz target).
    #[test]
    fn the_largest_film_sizes_are_refused_without_overflow() {
        let mut file = MAGIC.to_vec();
        for v in [u32::MAX, u32::MAX, 1, 0] {
            file.extend(v.to_le_bytes());
        }
        let e = parse_checkpoint(&file, u32::MAX, u32::MAX, "").unwrap_err().to_string();
        assert!(e.contains("holds 0 bytes of sums, not more than 2^64"), "{e}");
    }

    #[test]
    fn checkpoints_round_trip_and_refuse_other_renders() {
        let dir = std::env::temp_dir().join(format!("isotrace-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.ckpt");
        let mut film = Film::new(3, 2).unwrap();
        film.samples = 7;
        film.sums[4] = [1.5, -2.0, 1e300];
        write_checkpoint(&path, &film, "cornell 3x2").unwrap();
        assert_eq!(read_checkpoint(&path, 3, 2, "cornell 3x2").unwrap(), film);
        let other = read_checkpoint(&path, 3, 2, "cornell 3x2 seed 1").unwrap_err().to_string();
        assert!(other.contains("another render"), "{other}");
        assert!(read_checkpoint(&path, 2, 3, "cornell 3x2").is_err());
        // a truncated file is refused, not read short
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 5]).unwrap();
        assert!(read_checkpoint(&path, 3, 2, "cornell 3x2").unwrap_err().to_string().contains("bytes of sums"));
        std::fs::write(&path, b"hello").unwrap();
        assert!(read_checkpoint(&path, 3, 2, "cornell 3x2").is_err());
        // no temporary files are left behind
        write_image(&dir.join("a.png"), &film).unwrap();
        write_image(&dir.join("a.exr"), &film).unwrap();
        assert!(write_image(&dir.join("a.bmp"), &film).is_err());
        let names: Vec<String> =
            std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        assert!(names.iter().all(|n| !n.contains("partial")), "{names:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
