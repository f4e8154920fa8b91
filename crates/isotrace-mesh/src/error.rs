//! The errors of mesh validation, reading and writing ([`MeshError`]), each naming what went wrong
//! and, for files, the path.

use std::path::PathBuf;

/// What can go wrong when validating, reading or writing a mesh.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// An operating-system error while reading or writing a file.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// What was being done: "write", "read", "create a temporary file for", "rename into place".
        action: &'static str,
        /// The file concerned (the destination, for writes).
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file name's extension names no supported format.
    #[error(
        "cannot tell the mesh format of {}: extension {extension:?} is not supported (use .ply, .obj, .stl or .glb)",
        path.display()
    )]
    UnsupportedFormat {
        /// The file.
        path: PathBuf,
        /// Its extension (empty when it has none).
        extension: String,
    },
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {index}, but the mesh has only {vertex_count} vertices")]
    IndexOutOfRange {
        /// The triangle's index.
        triangle: usize,
        /// The bad vertex index.
        index: u32,
        /// The number of vertices.
        vertex_count: usize,
    },
    /// A vertex position (or normal) holds NaN or an infinity.
    #[error("{what} {index} is not finite: [{}, {}, {}]", value[0], value[1], value[2])]
    NonFinite {
        /// "vertex position" or "vertex normal".
        what: &'static str,
        /// The vertex's index.
        index: usize,
        /// The offending value.
        value: [f32; 3],
    },
    /// `normals` is neither empty nor as long as `positions`.
    #[error("the mesh has {normals} normals for {positions} vertices (there must be one per vertex, or none)")]
    NormalsLength {
        /// The number of normals.
        normals: usize,
        /// The number of vertices.
        positions: usize,
    },
    /// The mesh is too large for the format (binary STL counts triangles in 32 bits).
    #[error("{format} cannot hold {count} {what}")]
    TooLargeForFormat {
        /// The format's name.
        format: &'static str,
        /// The count that does not fit.
        count: usize,
        /// What is counted.
        what: &'static str,
    },
    /// A file could not be parsed.
    #[error("cannot read {format} file {}: {message}", path.display())]
    Parse {
        /// The format's name.
        format: &'static str,
        /// The file (`<stream>` when reading from a reader).
        path: PathBuf,
        /// What is wrong, and where.
        message: String,
    },
}
