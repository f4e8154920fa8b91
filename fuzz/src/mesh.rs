//! The mesh reader targets: `ply_ascii`, `ply_binary`, `obj`, `stl_ascii`, `stl_binary` and `glb`
//! feed their input to [`Mesh::from_bytes`] in one [`Format`] (the entry point `Mesh::load` and
//! `Mesh::read_ply` use). PLY and STL each have one reader that tells ASCII from binary by the
//! file's content (the `format` line; whether the size matches the triangle count): their two
//! targets run the same reader from different seed corpora and dictionaries, so that each
//! encoding's mutations stay mostly within that encoding, where its code paths are.
//!
//! Contract, besides `Ok` or `Err` within the bound: an accepted mesh is valid, and what the
//! format's writer makes of it reads back bit for bit the same (positions, normals, triangles).
//! The round trip runs after the reader's measurement: the bound is the reader's alone.

use crate::{Bound, Outcome, bounded};
use isotrace_mesh::{Format, Mesh};
use std::path::Path;

/// PLY: 24 bytes per input byte + 16 KiB. A mesh holds 12 bytes per vertex (24 with normals), and
/// a binary vertex takes at least 3 bytes (6 with normals: `uchar` coordinates), an ASCII one at
/// least 6 ("0 0 0\n"): at most 4 bytes of positions and normals per byte. A polygon of n corners
/// becomes n − 2 triangles of 12 bytes from at least n + 1 bytes (a `uchar` count and `uchar`
/// indices): at most 12 bytes per byte. Reservations made from the header's counts must stay
/// within what the remaining bytes can hold, so 4 + 4 + 12 = 20, and 4 for the rest (a `Vec`'s
/// amortized growth beyond its reservation, the per-element row). The constant covers the header's
/// words and elements and the error's message.
pub const PLY: Bound = Bound::new(24, 16 << 10);

/// OBJ: 32 bytes per input byte + 16 KiB. A `v` line of at least 8 bytes ("v 0 0 0\n") gives 12
/// bytes; a face corner ("1 ", 2 bytes) gives a 12-byte triangle of the fan and a 12-byte entry of
/// the polygon being read, each `Vec` up to twice its length: 24 bytes per 2 input bytes, 12 per
/// byte, plus 8 for a corner's normal ("1//1 ", 5 bytes) and 16 per vertex for per-corner normals.
/// 32 leaves room for those to add up on one input.
pub const OBJ: Bound = Bound::new(32, 16 << 10);

/// STL: 8 bytes per input byte + 16 KiB. A binary triangle is 50 bytes for 48 of mesh (36 of
/// positions, 12 of indices), an ASCII vertex line ("vertex 0 0 0", 12 bytes and a newline) 12
/// bytes of position and 4 of index; twice that for `Vec` growth, and the numbers of one line.
pub const STL: Bound = Bound::new(8, 16 << 10);

/// glTF binary: 128 bytes per input byte + 16 KiB. The JSON chunk is parsed into a
/// `serde_json::Value` tree, which costs up to about 100 bytes per byte of JSON for many small
/// objects (`{"a":0}`, 7 bytes, holds a B-tree leaf of some 600 bytes); the mesh itself is at most
/// 4 bytes per byte of the BIN chunk (an `UNSIGNED_BYTE` index becomes a `u32`).
pub const GLB: Bound = Bound::new(128, 16 << 10);

/// Reads `data` as a mesh file in `format` under `bound`, then checks what was accepted.
pub fn read(data: &[u8], format: Format, bound: Bound) -> Outcome {
    let read = bounded(format.name(), data.len(), bound, || Mesh::from_bytes(data, format, Path::new("fuzz-input")));
    match read {
        Ok(mesh) => {
            check(&mesh, format);
            Outcome::Accepted
        }
        Err(e) => Outcome::refused(e),
    }
    .told(format.name())
}

/// An accepted mesh is valid, and the format's writer and reader give it back bit for bit.
fn check(mesh: &Mesh, format: Format) {
    if let Err(e) = mesh.validate() {
        panic!("the {} reader accepted an invalid mesh: {e}", format.name());
    }
    let mut bytes = Vec::new();
    let written = match format {
        Format::Ply => mesh.write_ply(&mut bytes),
        Format::Obj => mesh.write_obj(&mut bytes),
        Format::Stl => mesh.write_stl(&mut bytes),
        Format::Glb => mesh.write_glb(&mut bytes),
    };
    if let Err(e) = written {
        panic!("the {} writer failed on a mesh its reader accepted: {e}", format.name());
    }
    let back = match Mesh::from_bytes(&bytes, format, Path::new("round-trip")) {
        Ok(back) => back,
        Err(e) => panic!("the {} reader refused what its writer wrote: {e}", format.name()),
    };
    let bits = |points: &[glam::Vec3]| points.iter().map(|p| p.to_array().map(f32::to_bits)).collect::<Vec<_>>();
    assert_eq!(bits(&back.positions), bits(&mesh.positions), "{}: positions changed in a round trip", format.name());
    assert_eq!(bits(&back.normals), bits(&mesh.normals), "{}: normals changed in a round trip", format.name());
    assert_eq!(back.triangles, mesh.triangles, "{}: triangles changed in a round trip", format.name());
}
