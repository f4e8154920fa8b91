//! What can go wrong on the GPU.

/// An error of the GPU renderer.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// wgpu found no adapter at all.
    #[error(
        "no GPU adapter found (wgpu looked for Vulkan, Metal and DX12). Install a GPU driver, or a software \
         Vulkan driver: on Debian and Ubuntu `apt-get install mesa-vulkan-drivers` (lavapipe), then check with \
         `isotrace devices`{0}"
    )]
    NoAdapter(String),
    /// The adapter would not give a device.
    #[error("the GPU adapter {adapter} would not open a device: {message}")]
    Device {
        /// The adapter's name.
        adapter: String,
        /// wgpu's message.
        message: String,
    },
    /// The device was lost (a driver reset, a time-out, the GPU removed).
    #[error("the GPU device was lost: {0}")]
    DeviceLost(String),
    /// The device ran out of memory.
    #[error("the GPU ran out of memory: {0}")]
    OutOfMemory(String),
    /// A buffer would pass the adapter's limits.
    #[error("{0}")]
    TooLarge(String),
    /// The scene cannot be encoded for the GPU.
    #[error("the scene cannot go to the GPU: {0}")]
    Encode(String),
    /// wgpu refused a command (a bug in isotrace, reported with wgpu's words).
    #[error("the GPU refused a command: {0}")]
    Validation(String),
    /// The render settings are unusable.
    #[error(transparent)]
    Render(#[from] isotrace_render::RenderError),
}
