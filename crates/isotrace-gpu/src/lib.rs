//! The GPU renderer: the scenes of `isotrace-render` ray marched and path traced by WGSL compute
//! shaders through wgpu (Vulkan, Metal, DX12; WebGPU in a browser), with the CPU renderer as its
//! reference.
//!
//! - [`encoding`]: the scene as flat, versioned `#[repr(C)]` buffers ([`EncodedScene`]) that one
//!   set of shaders ([`SHADER_SOURCE`]) interprets: a changed scene is a buffer upload.
//! - [`Gpu`]: an adapter and its device with the compiled pipelines; [`adapters`] lists what
//!   wgpu finds. No adapter is one error that names the fix (a software Vulkan driver).
//! - [`GpuScene`]: an encoded scene on the device; [`Gpu::render_samples`] adds samples to a
//!   [`Film`](isotrace_render::Film) as the CPU's `render_samples` does, with the same Philox
//!   streams and pixel strata, in short dispatches (no watchdog time-outs); [`Gpu::raycast`]
//!   casts rays against a field with the CPU's segment tracing.
//!
//! The shaders work in single precision where the CPU's march works in double: hits agree to
//! about 10⁻⁵ of the distance, and images are the CPU's picture up to noise, not bit for bit.
//! Each pixel's samples are added in order by one invocation, so the same device gives the same
//! image on every run.
//!
//! ```no_run
//! use isotrace_gpu::Gpu;
//! use isotrace_render::{RenderSettings, Film};
//! let gpu = Gpu::new()?; // the first adapter: a GPU, or lavapipe
//! let world = isotrace_render::cornell()?;
//! let scene = gpu.upload(&world)?;
//! let settings = RenderSettings { width: 64, height: 64, spp: 16, ..RenderSettings::default() };
//! let mut film = Film::new(64, 64)?;
//! gpu.render_samples(&scene, &settings, &mut film, 16, None)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod encoding;
mod error;
mod gpu;
pub mod variant;

#[doc(inline)]
pub use encoding::{ENCODING_VERSION, EncodedScene};
#[doc(inline)]
pub use error::GpuError;
#[doc(inline)]
pub use gpu::{AdapterReport, Gpu, GpuHits, GpuScene, adapters};
#[doc(inline)]
pub use variant::Variant;

/// The WGSL source of every shader, in one module: the encoding's records, Philox and the
/// strata, the fields and their march, geometry, shading, the integrators and entry points.
pub const SHADER_SOURCE: &str = concat!(
    include_str!("../shaders/common.wgsl"),
    include_str!("../shaders/rng.wgsl"),
    include_str!("../shaders/field.wgsl"),
    include_str!("../shaders/march.wgsl"),
    include_str!("../shaders/geometry.wgsl"),
    include_str!("../shaders/shading.wgsl"),
    include_str!("../shaders/integrators.wgsl"),
);

#[cfg(test)]
mod tests {
    #[test]
    fn the_shaders_parse_and_validate_without_a_device() {
        let module = naga::front::wgsl::parse_str(super::SHADER_SOURCE)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(super::SHADER_SOURCE)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(super::SHADER_SOURCE)));
        for entry in ["render", "raycast"] {
            assert!(module.entry_points.iter().any(|e| e.name == entry), "{entry}");
        }
    }
}
