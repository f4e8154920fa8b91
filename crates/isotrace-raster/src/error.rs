//! The errors of the rasterizer: bad sizes, cameras that cannot see, meshes that cannot be drawn.

/// What can go wrong when setting up a camera or rendering.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RasterError {
    /// The picture's size is zero or too large.
    #[error("a picture must be 1 to {max} pixels on each side, got {width}×{height}")]
    Size {
        /// The width asked for.
        width: u32,
        /// The height asked for.
        height: u32,
        /// The largest side allowed.
        max: u32,
    },
    /// The supersampling factor is out of range.
    #[error("supersampling must be 1 to {max} samples along each axis of a pixel, got {got}")]
    Supersampling {
        /// The factor asked for.
        got: u32,
        /// The largest allowed.
        max: u32,
    },
    /// The camera is degenerate: non-finite, its eye on its target, its up along its view, or
    /// a field of view outside (0°, 180°).
    #[error("bad camera: {0}")]
    Camera(String),
    /// The box to frame is empty or infinite.
    #[error("cannot frame an empty or infinite box")]
    Bounds,
    /// The mesh fails [`isotrace_mesh::Mesh::validate`].
    #[error("cannot draw the mesh: {0}")]
    Mesh(#[from] isotrace_mesh::MeshError),
}
