//! The targets of the renderer's file readers: `npy` feeds its input to
//! [`isotrace_render::parse_npy_rgb`] (what `read_npy_rgb` reads reference images with), and
//! `checkpoint` to [`isotrace_render::parse_checkpoint`] (what `read_checkpoint` resumes renders
//! from).
//!
//! A checkpoint is read for a film size and a render's description, which the caller gives; the
//! `checkpoint` target takes them from the front of its input, so that the fuzzer varies them
//! too: width (`u16`, little-endian), height (`u16`), the description's length n (`u8`), n bytes
//! of description (as UTF-8, invalid bytes replaced), and then the file. Its seeds are made that
//! way (see `fuzz/make_seeds.py`).

use crate::{Bound, Outcome, bounded};
use isotrace_render::{parse_checkpoint, parse_npy_rgb, write_checkpoint_to};

/// .npy: 8 bytes per input byte + 4 KiB. The values are a copy of the data, 1 byte per byte; the
/// shape's numbers are 8 bytes each from at least 2 bytes of header ("1,"), and an error quoting
/// them writes at most a few bytes for each byte of them.
pub const NPY: Bound = Bound::new(8, 4 << 10);

/// Checkpoints: 8 bytes per input byte + 4 KiB. The sums are a copy of the data (24 bytes per
/// 24); the description is compared without copying, unless it is not UTF-8, when its lossy copy
/// and an error quoting it take at most 3 bytes per byte each.
pub const CHECKPOINT: Bound = Bound::new(8, 4 << 10);

/// Reads `data` as a .npy reference image; an accepted one holds height × width × 3 values.
pub fn npy(data: &[u8]) -> Outcome {
    match bounded("npy", data.len(), NPY, || parse_npy_rgb(data)) {
        Ok((h, w, values)) => {
            assert_eq!(Some(values.len()), h.checked_mul(w).and_then(|n| n.checked_mul(3)), "{h} x {w} x 3 values");
            Outcome::Accepted
        }
        Err(e) => Outcome::refused(e),
    }
    .told("npy")
}

/// The film size and description at the front of a `checkpoint` input, and the file after them.
pub fn split_checkpoint_input(data: &[u8]) -> Option<(u32, u32, String, &[u8])> {
    let (head, rest) = data.split_at_checked(5)?;
    let width = u32::from(u16::from_le_bytes([head[0], head[1]]));
    let height = u32::from(u16::from_le_bytes([head[2], head[3]]));
    let (description, file) = rest.split_at_checked(usize::from(head[4]))?;
    Some((width, height, String::from_utf8_lossy(description).into_owned(), file))
}

/// Reads the file of a `checkpoint` input for its film size and description; an accepted one is
/// a film of that size, which written again gives the file's bytes back exactly.
pub fn checkpoint(data: &[u8]) -> Outcome {
    let Some((width, height, description, file)) = split_checkpoint_input(data) else {
        return Outcome::Refused("too short for a film size and a description".into());
    };
    let read = bounded("checkpoint", file.len(), CHECKPOINT, || parse_checkpoint(file, width, height, &description));
    match read {
        Ok(film) => {
            assert_eq!((film.width, film.height), (width, height), "the film has the size asked for");
            assert_eq!(film.sums.len() as u64, u64::from(width) * u64::from(height), "one sum a pixel");
            let mut again = Vec::new();
            write_checkpoint_to(&mut again, &film, &description).expect("writing to memory");
            assert!(again == file, "an accepted checkpoint, written again, differs from the file");
            Outcome::Accepted
        }
        Err(e) => Outcome::refused(e),
    }
    .told("checkpoint")
}
