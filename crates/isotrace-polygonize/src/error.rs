//! The errors of polygonization ([`PolygonizeError`]) by marching cubes (Lorensen and Cline 1987,
//! in the Flying Edges form of Schroeder et al. 2015): every bad input is refused with a message
//! that says what was wrong and what to do, never with a panic.

/// Formats a byte count for people: `512 B`, `3.2 MiB`, `17.0 GiB`.
pub fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 6] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 { format!("{bytes} B") } else { format!("{v:.1} {}", UNITS[u]) }
}

/// The largest resolution (cells along the longest axis) that should fit in `limit`, by scaling
/// the grid down uniformly (memory grows about as the cube of the resolution).
pub(crate) fn suggested_resolution(cells: &[usize; 3], bytes: u64, limit: u64) -> usize {
    let longest = cells.iter().copied().max().unwrap_or(0) as f64;
    let factor = (limit as f64 / bytes.max(1) as f64).cbrt();
    ((longest * factor * 0.95).floor() as usize).max(1)
}

fn too_large_message(cells: &[usize; 3], bytes: &u64, limit: &u64) -> String {
    let resolution = cells.iter().copied().max().unwrap_or(0);
    format!(
        "meshing at resolution {resolution} ({} × {} × {} cells) needs about {}, more than the limit of {}; \
         lower the resolution (about {} would fit) or raise the limit (MeshOptions::max_bytes)",
        cells[0],
        cells[1],
        cells[2],
        human_bytes(*bytes),
        human_bytes(*limit),
        suggested_resolution(cells, *bytes, *limit)
    )
}

/// What can go wrong when polygonizing.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PolygonizeError {
    /// The grid would need more memory than allowed.
    #[error("{}", too_large_message(.cells, .bytes, .limit))]
    TooLarge {
        /// The grid's cells per axis.
        cells: [usize; 3],
        /// The estimated (or, once the surface is counted, exact) bytes needed.
        bytes: u64,
        /// The limit ([`crate::MeshOptions::max_bytes`]).
        limit: u64,
    },
    /// The box to mesh is empty, flat or not finite.
    #[error("the box to mesh is empty, flat or not finite: give finite bounds with min < max on every axis")]
    EmptyBounds,
    /// The grid's cells are too small for `f32` mesh positions at the grid's coordinates
    /// (see [`crate::GridSpec::MIN_F32_STEPS_PER_CELL`]).
    #[error(
        "the grid's cells ({cell} across) are too small for mesh positions at coordinates up to {magnitude}: \
         meshes store positions in single precision (f32), which steps by {step} there, and a cell must span \
         at least {} such steps ({min_cell}); mesh a region nearer the origin (translate the scene) or use \
         fewer cells",
        crate::GridSpec::MIN_F32_STEPS_PER_CELL
    )]
    BeyondF32 {
        /// The smallest edge of a cell.
        cell: f64,
        /// The largest coordinate of the grid's box, in absolute value.
        magnitude: f64,
        /// The spacing of `f32` values there.
        step: f64,
        /// The smallest cell edge allowed there.
        min_cell: f64,
    },
    /// Some axis of the grid has no cells.
    #[error("the grid needs at least one cell on every axis, got {} × {} × {}", cells[0], cells[1], cells[2])]
    NoCells {
        /// The cells per axis.
        cells: [usize; 3],
    },
    /// The field or the volume holds NaN.
    #[error(
        "{what} is NaN at sample [{}, {}, {}] (position ({}, {}, {})); fix the field or volume there",
        index[0], index[1], index[2], position[0], position[1], position[2]
    )]
    NonFinite {
        /// "the field" or "the volume".
        what: &'static str,
        /// The first offending sample, as lattice indices (x, y, z for fields; the array's
        /// [i, j, k] for volumes).
        index: [usize; 3],
        /// Its position in space.
        position: [f64; 3],
    },
    /// The volume's dimensions do not fit its values.
    #[error("volume dimensions {} × {} × {} do not fit {len} values: {reason}", dims[0], dims[1], dims[2])]
    BadDims {
        /// The dimensions given.
        dims: [usize; 3],
        /// The number of values given.
        len: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// The field does not validate ([`Field::validate`](isotrace_field::Field::validate)): a bad
    /// leaf or operator, or a field past the depth or node limits.
    #[error("invalid field: {0}")]
    InvalidField(String),
    /// A numeric parameter is out of its domain.
    #[error("{name} must be {expected}, got {value}")]
    BadParameter {
        /// The parameter.
        name: &'static str,
        /// Its value, printed.
        value: String,
        /// What it must be.
        expected: &'static str,
    },
    /// The iso level lies outside the range of the volume's values.
    #[error("surface level must be within the volume's data range: level {level} is outside [{min}, {max}]")]
    LevelOutsideRange {
        /// The level asked for.
        level: f64,
        /// The smallest value of the volume.
        min: f64,
        /// The largest value of the volume.
        max: f64,
    },
    /// The mesh would have more vertices than 32-bit indices can address.
    #[error("the mesh would have {vertices} vertices, more than 32-bit indices can address; lower the resolution")]
    TooManyVertices {
        /// The vertex count.
        vertices: u64,
    },
    /// Memory for the samples or the mesh could not be allocated.
    #[error("could not allocate {} for {what}; lower the resolution", human_bytes(*.bytes))]
    OutOfMemory {
        /// What the memory was for.
        what: &'static str,
        /// How much was asked for.
        bytes: u64,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_for_people() {
        assert_eq!(human_bytes(512), "512 B");
        assert_eq!(human_bytes(3 * 1024 * 1024 + 200 * 1024), "3.2 MiB");
        assert_eq!(human_bytes(17 << 30), "17.0 GiB");
    }

    #[test]
    fn too_large_suggests_a_resolution() {
        let e = PolygonizeError::TooLarge { cells: [2000, 1000, 1000], bytes: 64 << 30, limit: 8 << 30 };
        let s = e.to_string();
        assert!(s.contains("resolution 2000") && s.contains("64.0 GiB") && s.contains("8.0 GiB"), "{s}");
        assert!(s.contains("about 950 would fit"), "{s}");
    }
}
