//! The GPU behind `device="gpu"` (and `"auto"`) of `render` and `raycast`, and `isotrace.devices()`.
//!
//! Opening a device and compiling its pipelines takes seconds (15 to 20 on lavapipe, a software
//! Vulkan driver), so the process opens one [`Gpu`], lazily, on the first call that asks for it,
//! and every later call shares it. A device that would not open is remembered too: its error is
//! raised again at once rather than retried. Calls onto the device are serialized (one at a time:
//! the device's error reports are not tied to a call), always with the GIL released.

use crate::errors::GpuError as PyGpuError;
use crate::errors::error;
use isotrace_gpu::{Gpu, GpuError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Mutex, MutexGuard, OnceLock};

/// The process's device: opened on first use, or the message of why it would not open.
static GPU: OnceLock<Result<Gpu, String>> = OnceLock::new();

/// Held while a call uses the device.
static IN_USE: Mutex<()> = Mutex::new(());

/// Where a `render` or `raycast` runs: the `device` argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Device {
    /// On the CPU's cores (the default).
    Cpu,
    /// On the GPU; an error where no adapter opens.
    Gpu,
    /// On the GPU where an adapter opens, else on the CPU.
    Auto,
}

impl Device {
    /// The device named `name`: "cpu", "gpu" or "auto"; an `isotrace.Error` for anything else.
    pub(crate) fn from_name(name: &str) -> PyResult<Device> {
        match name {
            "cpu" => Ok(Device::Cpu),
            "gpu" => Ok(Device::Gpu),
            "auto" => Ok(Device::Auto),
            other => Err(error(format!("unknown device {other:?}: use \"cpu\", \"gpu\" or \"auto\""))),
        }
    }
}

/// A GPU error as an `isotrace.GpuError`, with the error's own message; the render settings'
/// own errors (which the CPU would raise too) as the CPU path raises them, `isotrace.Error`.
pub(crate) fn gpu_error(e: GpuError) -> PyErr {
    match e {
        GpuError::Render(e) => error(e.to_string()),
        e => PyGpuError::new_err(e.to_string()),
    }
}

/// The process's device, opened (without the GIL) if this is the first call to want it.
fn shared(py: Python<'_>) -> &'static Result<Gpu, String> {
    if let Some(gpu) = GPU.get() {
        return gpu;
    }
    py.detach(|| GPU.get_or_init(|| Gpu::new().map_err(|e| e.to_string())))
}

/// The device a call with `device` runs on: `None` for the CPU. `device="gpu"` raises the
/// `isotrace.GpuError` of a device that would not open; `"auto"` then falls back to the CPU.
pub(crate) fn select(py: Python<'_>, device: Device) -> PyResult<Option<&'static Gpu>> {
    if device == Device::Cpu {
        return Ok(None);
    }
    match shared(py) {
        Ok(gpu) => Ok(Some(gpu)),
        Err(_) if device == Device::Auto => Ok(None),
        Err(message) => Err(PyGpuError::new_err(message.clone())),
    }
}

/// Runs `f` on the device, one call at a time; call it with the GIL released.
pub(crate) fn exclusive<R>(f: impl FnOnce() -> R) -> R {
    // a call that panicked left nothing half-done in `()`: the lock is still good
    let _guard: MutexGuard<'_, ()> = IN_USE.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    f()
}

/// The GPU adapters wgpu finds, in its order, each a dict: `name`, `backend` ("Vulkan",
/// "Metal", "Dx12"), `device_type` ("DiscreteGpu", "IntegratedGpu", "Cpu" for a software driver
/// such as lavapipe, ...), `driver`, and the limits `max_storage_buffer_binding_size`,
/// `max_buffer_size` (bytes), `max_compute_workgroups_per_dimension` and
/// `max_compute_invocations_per_workgroup`. Empty where there is none (`device="gpu"` then
/// raises isotrace.GpuError, `device="auto"` runs on the CPU).
#[pyfunction]
pub fn devices(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    let reports = py.detach(isotrace_gpu::adapters);
    reports
        .into_iter()
        .map(|r| {
            let d = PyDict::new(py);
            d.set_item("name", r.name)?;
            d.set_item("backend", r.backend)?;
            d.set_item("device_type", r.device_type)?;
            d.set_item("driver", r.driver)?;
            d.set_item("max_storage_buffer_binding_size", r.max_storage_buffer_binding_size)?;
            d.set_item("max_buffer_size", r.max_buffer_size)?;
            d.set_item("max_compute_workgroups_per_dimension", r.max_compute_workgroups_per_dimension)?;
            d.set_item("max_compute_invocations_per_workgroup", r.max_compute_invocations_per_workgroup)?;
            Ok(d)
        })
        .collect()
}
