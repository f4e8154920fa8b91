//! The renderer's errors.

/// What the renderer refuses or fails at, with the thing at fault named.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// A camera that cannot form an image.
    #[error("camera: {0}")]
    Camera(String),
    /// A shape that cannot be built.
    #[error("shape: {0}")]
    Shape(String),
    /// A material or emission out of range.
    #[error("material: {0}")]
    Material(String),
    /// Render settings out of range.
    #[error("settings: {0}")]
    Settings(String),
    /// A scene that single precision cannot render right: too small for the offsets of secondary
    /// rays, or too far from the origin for its size ([`crate::World::new`]).
    #[error("precision: {0}")]
    Precision(String),
    /// A checkpoint that cannot continue this render.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// A file that could not be written or read.
    #[error("{0}")]
    Io(String),
}
