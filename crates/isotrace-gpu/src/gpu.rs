//! The device side: adapters, the device and its pipelines, scenes on the device, progressive
//! rendering in short dispatches, and ray casting.
//!
//! Every wgpu call that can fail is watched: buffer creation inside an out-of-memory error scope,
//! commands under the device's uncaptured-error handler (which would otherwise panic), and the
//! device-lost callback; each becomes a [`GpuError`].

use crate::encoding::EncodedScene;
use crate::variant::{LINEAR_SCAN_OBJECTS, Variant, integrator};
use crate::{GpuError, SHADER_SOURCE};
use bytemuck::{Pod, Zeroable};
use isotrace_geom::Ray;
use isotrace_render::{
    Camera, Counters, Film, FovAxis, Implicit, ImplicitHits, Integrator, MarchCost, RenderSettings, World,
    strata_layout,
};
use std::collections::HashMap;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// An adapter wgpu found, as `isotrace devices` prints it.
#[derive(Clone, Debug, PartialEq)]
pub struct AdapterReport {
    /// The adapter's name (`llvmpipe (LLVM 15.0.6, 256 bits)`, `NVIDIA H100 80GB HBM3`).
    pub name: String,
    /// The backend: Vulkan, Metal, Dx12 or BrowserWebGpu.
    pub backend: String,
    /// Discrete, integrated, virtual, CPU (a software rasterizer such as lavapipe) or other.
    pub device_type: String,
    /// The driver and its version.
    pub driver: String,
    /// The largest storage buffer binding, in bytes.
    pub max_storage_buffer_binding_size: u64,
    /// The largest buffer, in bytes.
    pub max_buffer_size: u64,
    /// The most workgroups a dispatch may have on each axis.
    pub max_compute_workgroups_per_dimension: u32,
    /// The most invocations a workgroup may have.
    pub max_compute_invocations_per_workgroup: u32,
}

impl AdapterReport {
    fn of(adapter: &wgpu::Adapter) -> Self {
        let info = adapter.get_info();
        let limits = adapter.limits();
        AdapterReport {
            name: info.name,
            backend: format!("{:?}", info.backend),
            device_type: format!("{:?}", info.device_type),
            driver: format!("{} {}", info.driver, info.driver_info).trim().to_string(),
            max_storage_buffer_binding_size: limits.max_storage_buffer_binding_size,
            max_buffer_size: limits.max_buffer_size,
            max_compute_workgroups_per_dimension: limits.max_compute_workgroups_per_dimension,
            max_compute_invocations_per_workgroup: limits.max_compute_invocations_per_workgroup,
        }
    }
}

/// The backends isotrace asks for: `WGPU_BACKEND` if set (wgpu's own variable), else Vulkan,
/// Metal, DX12 and WebGPU (OpenGL lacks what the shaders need on many drivers).
fn backends() -> wgpu::Backends {
    wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY)
}

fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: backends(),
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    })
}

/// Every adapter wgpu finds, in its order.
pub fn adapters() -> Vec<AdapterReport> {
    pollster::block_on(instance().enumerate_adapters(backends())).iter().map(AdapterReport::of).collect()
}

/// What the device's callbacks have reported since the last check.
#[derive(Default)]
struct Reports {
    lost: Option<String>,
    errors: Vec<(bool, String)>,
}

/// A compute entry point of the shaders.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Entry {
    Render,
    Raycast,
}

/// An adapter's device with the renderer's pipelines.
pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    report: AdapterReport,
    /// The pipelines compiled so far, by entry point and variant (each on first use).
    pipelines: Mutex<HashMap<(Entry, Variant), wgpu::ComputePipeline>>,
    render_layout: wgpu::BindGroupLayout,
    raycast_layout: wgpu::BindGroupLayout,
    reports: Arc<Mutex<Reports>>,
    /// Whether every scene renders with the generic variant (for tests and measurements).
    generic: bool,
}

impl std::fmt::Debug for Gpu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Gpu").field("adapter", &self.report).finish_non_exhaustive()
    }
}

/// A scene's buffers on a device.
pub struct GpuScene {
    buffers: [wgpu::Buffer; 7],
    /// The first [`LINEAR_SCAN_OBJECTS`] objects, zero-padded: the render entry point's uniform
    /// copy for the linear scan.
    scan_objects: wgpu::Buffer,
    /// What it holds: the render pipeline's specialization (any integrator).
    variant: Variant,
    camera: Camera,
    bytes: u64,
}

impl std::fmt::Debug for GpuScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuScene").field("bytes", &self.bytes).finish_non_exhaustive()
    }
}

impl GpuScene {
    /// The bytes the scene takes on the device.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }
}

/// The hits of [`Gpu::raycast`]: the CPU's [`ImplicitHits`].
pub type GpuHits = ImplicitHits;

/// The uniform of one dispatch (`Params` in the shaders).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
struct Params {
    width: u32,
    height: u32,
    row_start: u32,
    rows: u32,
    sample_start: u32,
    sample_count: u32,
    seed: u32,
    integrator: u32,
    max_depth: u32,
    strata: [u32; 5],
    ray_count: u32,
    pad0: u32,
    tan_x: f32,
    tan_y: f32,
    pad1: [f32; 2],
}

/// How long one dispatch should take: far under any watchdog (Windows resets a GPU after 2 s).
const TARGET_DISPATCH: Duration = Duration::from_millis(40);

/// Rays a raycast dispatch takes at most.
const RAYS_PER_DISPATCH: usize = 1 << 20;

fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// The scene's bindings 0 to 7, then the entry point's storage buffers and uniforms.
fn layout_entries(storage: &[(u32, bool)], uniforms: &[u32]) -> Vec<wgpu::BindGroupLayoutEntry> {
    let mut entries = vec![uniform_entry(0)];
    entries.extend((1..=6).map(|b| storage_entry(b, true)));
    entries.push(uniform_entry(7));
    entries.extend(storage.iter().map(|&(b, ro)| storage_entry(b, ro)));
    entries.extend(uniforms.iter().map(|&b| uniform_entry(b)));
    entries
}

impl Gpu {
    /// The device of the first adapter wgpu finds (a high-performance one first), or of the
    /// adapter named by `ISOTRACE_GPU` (a part of its name) when that is set.
    pub fn new() -> Result<Gpu, GpuError> {
        Self::with_adapter(std::env::var("ISOTRACE_GPU").ok().as_deref())
    }

    /// The device of the first adapter whose name contains `name` (any adapter for `None`).
    pub fn with_adapter(name: Option<&str>) -> Result<Gpu, GpuError> {
        let instance = instance();
        let adapter = match name {
            Some(name) => {
                let all = pollster::block_on(instance.enumerate_adapters(backends()));
                let found: Vec<String> = all.iter().map(|a| a.get_info().name).collect();
                all.into_iter().find(|a| a.get_info().name.to_lowercase().contains(&name.to_lowercase())).ok_or_else(
                    || {
                        GpuError::NoAdapter(format!(
                            " (none is named like {name:?}; found: {})",
                            if found.is_empty() { "none".to_string() } else { found.join(", ") }
                        ))
                    },
                )?
            }
            None => pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                ..Default::default()
            }))
            .map_err(|e| GpuError::NoAdapter(format!(" ({e})")))?,
        };
        let report = AdapterReport::of(&adapter);
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("isotrace"),
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device { adapter: report.name.clone(), message: e.to_string() })?;
        let reports = Arc::new(Mutex::new(Reports::default()));
        {
            let reports = Arc::clone(&reports);
            device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                let oom = matches!(e, wgpu::Error::OutOfMemory { .. });
                if let Ok(mut r) = reports.lock() {
                    r.errors.push((oom, e.to_string()));
                }
            }));
        }
        {
            let reports = Arc::clone(&reports);
            device.set_device_lost_callback(move |reason, message| {
                if let Ok(mut r) = reports.lock() {
                    r.lost = Some(format!("{reason:?}: {message}"));
                }
            });
        }
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        // the generic source, checked once here (each variant is compiled on its first use)
        drop(device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("isotrace shaders"),
            source: wgpu::ShaderSource::Wgsl(SHADER_SOURCE.into()),
        }));
        let render_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("render"),
            entries: &layout_entries(&[(8, false)], &[12]),
        });
        let raycast_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("raycast"),
            entries: &layout_entries(&[(10, true), (11, false)], &[]),
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Validation(format!("the shaders did not compile on {}: {e}", report.name)));
        }
        let gpu = Gpu {
            device,
            queue,
            report,
            pipelines: Default::default(),
            render_layout,
            raycast_layout,
            reports,
            generic: false,
        };
        gpu.check()?;
        Ok(gpu)
    }

    /// The pipeline of `entry` in `variant`, compiled on its first use (a software GPU takes a
    /// second or more) and kept.
    fn pipeline(&self, entry: Entry, variant: Variant) -> Result<wgpu::ComputePipeline, GpuError> {
        let variant = if self.generic { Variant::GENERIC } else { variant };
        let lock = || {
            self.pipelines
                .lock()
                .map_err(|_| GpuError::DeviceLost("a thread panicked while compiling a pipeline".into()))
        };
        if let Some(p) = lock()?.get(&(entry, variant)) {
            return Ok(p.clone());
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = self.device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("isotrace shaders, specialized"),
            source: wgpu::ShaderSource::Wgsl(variant.source().into()),
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Validation(format!(
                "the shaders of {variant:?} did not compile on {}: {e}",
                self.report.name
            )));
        }
        let (layout, name) = match entry {
            Entry::Render => (&self.render_layout, "render"),
            Entry::Raycast => (&self.raycast_layout, "raycast"),
        };
        let pipeline = self.build_pipeline(&module, layout, name)?;
        lock()?.insert((entry, variant), pipeline.clone());
        Ok(pipeline)
    }

    /// The pipeline of entry point `entry` of `module`.
    fn build_pipeline(
        &self,
        module: &wgpu::ShaderModule,
        layout: &wgpu::BindGroupLayout,
        entry: &str,
    ) -> Result<wgpu::ComputePipeline, GpuError> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let pl = self.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(entry),
            bind_group_layouts: &[Some(layout)],
            immediate_size: 0,
        });
        let pipeline = self.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: Some(&pl),
            module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Validation(format!(
                "the {entry} pipeline did not build on {}: {e}",
                self.report.name
            )));
        }
        Ok(pipeline)
    }

    /// Compiles the render pipeline for `scene` and `settings`' integrator now (it is otherwise
    /// compiled by the first [`Gpu::render_samples`] of a scene of its variant; on a software
    /// GPU that takes a second or more), so that timings of renders leave it out.
    pub fn prepare_render(&self, scene: &GpuScene, settings: &RenderSettings) -> Result<(), GpuError> {
        // drivers may compile at the first dispatch, not at pipeline creation: render one pixel
        // of an empty scene with the same variant
        let mut scene_of_nothing = self.upload_encoded(&EncodedScene::nothing())?;
        scene_of_nothing.variant = scene.variant;
        let scene = scene_of_nothing;
        let settings = RenderSettings { width: 1, height: 1, spp: 1, ..*settings };
        let mut film = Film::new(1, 1)?;
        self.render_samples(&scene, &settings, &mut film, 1, None)
    }

    /// Whether renders use [`Variant::GENERIC`] for every scene instead of the variant of the
    /// scene (the default): the same image, for tests and for measuring what specialization
    /// gains.
    pub fn set_generic(&mut self, generic: bool) {
        self.generic = generic;
    }

    /// Destroys the device, as a driver reset would: every later call answers with an error (for
    /// tests of that path).
    pub fn destroy(&self) {
        self.device.destroy();
    }

    /// The adapter the device is on.
    pub fn adapter(&self) -> &AdapterReport {
        &self.report
    }

    /// What the callbacks reported: the device lost, or a refused command.
    fn check(&self) -> Result<(), GpuError> {
        let mut r = self.reports.lock().map_err(|_| GpuError::DeviceLost("a callback panicked".into()))?;
        if let Some(lost) = r.lost.take() {
            return Err(GpuError::DeviceLost(lost));
        }
        if let Some((oom, message)) = r.errors.drain(..).next() {
            return Err(if oom { GpuError::OutOfMemory(message) } else { GpuError::Validation(message) });
        }
        Ok(())
    }

    /// Waits for the device to finish what was submitted.
    fn wait(&self) -> Result<(), GpuError> {
        self.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| GpuError::DeviceLost(e.to_string()))?;
        self.check()
    }

    /// A buffer of `bytes` with `usage`, refused before wgpu sees it when past the adapter's
    /// limits, and checked for running out of memory.
    fn buffer(&self, label: &str, bytes: u64, usage: wgpu::BufferUsages) -> Result<wgpu::Buffer, GpuError> {
        self.check()?;
        self.fits(label, bytes, usage.contains(wgpu::BufferUsages::STORAGE))?;
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.max(16),
            usage,
            mapped_at_creation: false,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::OutOfMemory(format!("{label} ({bytes} bytes): {e}")));
        }
        Ok(buffer)
    }

    fn fits(&self, label: &str, bytes: u64, storage: bool) -> Result<(), GpuError> {
        let limit = if storage {
            self.report.max_storage_buffer_binding_size.min(self.report.max_buffer_size)
        } else {
            self.report.max_buffer_size
        };
        if bytes > limit {
            return Err(GpuError::TooLarge(format!(
                "the {label} would take {bytes} bytes, more than the {limit} bytes a buffer may bind on {}",
                self.report.name
            )));
        }
        Ok(())
    }

    fn buffer_with(&self, label: &str, data: &[u8], usage: wgpu::BufferUsages) -> Result<wgpu::Buffer, GpuError> {
        // (not create_buffer_init: it panics on a lost device instead of reporting)
        let buffer = self.buffer(label, data.len() as u64, usage | wgpu::BufferUsages::COPY_DST)?;
        self.queue.write_buffer(&buffer, 0, data);
        Ok(buffer)
    }

    /// `world` encoded ([`EncodedScene::from_world`]) and uploaded.
    pub fn upload(&self, world: &World) -> Result<GpuScene, GpuError> {
        self.upload_encoded(&EncodedScene::from_world(world)?)
    }

    /// An encoded scene's arrays as buffers on the device.
    pub fn upload_encoded(&self, scene: &EncodedScene) -> Result<GpuScene, GpuError> {
        self.check()?;
        let storage = wgpu::BufferUsages::STORAGE;
        let nodes: Vec<isotrace_accel::bvh::BvhNode> =
            if scene.nodes.is_empty() { vec![bytemuck::Zeroable::zeroed()] } else { scene.nodes.clone() };
        let objects: Vec<crate::encoding::GpuObject> =
            if scene.objects.is_empty() { vec![bytemuck::Zeroable::zeroed()] } else { scene.objects.clone() };
        let buffers = [
            self.buffer_with("scene header", bytemuck::bytes_of(&scene.header), wgpu::BufferUsages::UNIFORM)?,
            self.buffer_with("objects", bytemuck::cast_slice(&objects), storage)?,
            self.buffer_with("BVH nodes", bytemuck::cast_slice(&nodes), storage)?,
            self.buffer_with("index words", bytemuck::cast_slice(&scene.words), storage)?,
            self.buffer_with("triangles", bytemuck::cast_slice(&scene.triangles), storage)?,
            self.buffer_with("field programs", bytemuck::cast_slice(&scene.ops), storage)?,
            self.buffer_with("blobby primitives", bytemuck::cast_slice(&scene.prims), storage)?,
        ];
        let mut scan: Vec<crate::encoding::GpuObject> =
            scene.objects.iter().take(LINEAR_SCAN_OBJECTS as usize).copied().collect();
        scan.resize(LINEAR_SCAN_OBJECTS as usize, bytemuck::Zeroable::zeroed());
        let scan_objects =
            self.buffer_with("objects for the linear scan", bytemuck::cast_slice(&scan), wgpu::BufferUsages::UNIFORM)?;
        let bytes = buffers.iter().map(wgpu::Buffer::size).sum::<u64>() + scan_objects.size();
        let h = &scene.header;
        let m = h.camera;
        let to_world = glam::Affine3A::from_cols(
            glam::Vec3A::new(m[0][0], m[1][0], m[2][0]),
            glam::Vec3A::new(m[0][1], m[1][1], m[2][1]),
            glam::Vec3A::new(m[0][2], m[1][2], m[2][2]),
            glam::Vec3A::new(m[0][3], m[1][3], m[2][3]),
        );
        let fov_axis = match h.fov_axis {
            0 => FovAxis::X,
            1 => FovAxis::Y,
            3 => FovAxis::Larger,
            _ => FovAxis::Smaller,
        };
        let camera = Camera { to_world, fov_degrees: h.fov_degrees, fov_axis, near_clip: h.near_clip[0] };
        self.check()?;
        Ok(GpuScene { buffers, scan_objects, variant: Variant::of_scene(scene, None), camera, bytes })
    }

    fn bind_group(
        &self,
        layout: &wgpu::BindGroupLayout,
        scene: &GpuScene,
        params: &wgpu::Buffer,
        extra: &[(u32, &wgpu::Buffer)],
    ) -> wgpu::BindGroup {
        let mut entries: Vec<wgpu::BindGroupEntry> = scene
            .buffers
            .iter()
            .enumerate()
            .map(|(k, b)| wgpu::BindGroupEntry { binding: k as u32, resource: b.as_entire_binding() })
            .collect();
        entries.push(wgpu::BindGroupEntry { binding: 7, resource: params.as_entire_binding() });
        entries.extend(
            extra.iter().map(|&(binding, b)| wgpu::BindGroupEntry { binding, resource: b.as_entire_binding() }),
        );
        self.device.create_bind_group(&wgpu::BindGroupDescriptor { label: None, layout, entries: &entries })
    }

    /// Reads `bytes` of `buffer` (a COPY_SRC buffer) back to the host.
    fn read(&self, buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<u8>, GpuError> {
        let staging = self.buffer("readback", bytes, wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST)?;
        let mut encoder = self.device.create_command_encoder(&Default::default());
        encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, bytes);
        self.queue.submit([encoder.finish()]);
        let slice = staging.slice(..bytes);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait()?;
        rx.recv()
            .map_err(|_| GpuError::DeviceLost("the readback was never mapped".into()))?
            .map_err(|e| GpuError::DeviceLost(format!("the readback could not be mapped: {e}")))?;
        let data = slice
            .get_mapped_range()
            .map_err(|e| GpuError::DeviceLost(format!("the readback could not be read: {e}")))?
            .to_vec();
        staging.unmap();
        Ok(data)
    }

    /// Adds samples `film.samples .. film.samples + count` of every pixel to `film`, as
    /// `isotrace_render::render_samples` does on the CPU (the same streams and strata; `settings`'
    /// `spp` is the stratification's total), adding samples and rays to `counters` as dispatches
    /// finish. The samples are summed on the device in `f32` over this call and then added to the
    /// film's `f64` sums, so a render split into the same calls gives the same image every run.
    pub fn render_samples(
        &self,
        scene: &GpuScene,
        settings: &RenderSettings,
        film: &mut Film,
        count: u32,
        counters: Option<&Counters>,
    ) -> Result<(), GpuError> {
        settings.check()?;
        self.check()?;
        if (film.width, film.height) != (settings.width, settings.height) {
            return Err(GpuError::Render(isotrace_render::RenderError::Settings(format!(
                "the film is {} × {} but the settings say {} × {}",
                film.width, film.height, settings.width, settings.height
            ))));
        }
        let (width, height) = (settings.width, settings.height);
        let pixels = u64::from(width) * u64::from(height);
        let accum_bytes = pixels * 16;
        self.fits("accumulation film", accum_bytes, true)?;
        let accum = self.buffer(
            "accumulation film",
            accum_bytes,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        )?;
        let params_buffer =
            self.buffer("dispatch parameters", 96, wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST)?;
        let integrator = match settings.integrator {
            Integrator::Path => integrator::PATH,
            Integrator::LightOnly => integrator::LIGHT_ONLY,
            Integrator::BsdfOnly => integrator::BSDF_ONLY,
            Integrator::Preview => integrator::PREVIEW,
            Integrator::Normals => integrator::NORMALS,
        };
        let pipeline = self.pipeline(Entry::Render, Variant { integrator: Some(integrator), ..scene.variant })?;
        let group =
            self.bind_group(&self.render_layout, scene, &params_buffer, &[(8, &accum), (12, &scene.scan_objects)]);
        let tan_x = scene.camera.tan_half_x(width, height);
        let mut params = Params {
            width,
            height,
            seed: settings.seed,
            integrator,
            max_depth: settings.max_depth.unwrap_or(0),
            strata: strata_layout(settings.spp),
            tan_x,
            tan_y: tan_x * height as f32 / width as f32,
            ..Params::default()
        };
        let (start, end) = (film.samples, film.samples.saturating_add(count));
        // the work of a dispatch (rows × samples), grown or shrunk toward TARGET_DISPATCH
        let mut rows = height.min((16_384 / width).max(8));
        let mut samples_per = 1u32;
        let max_groups = self.report.max_compute_workgroups_per_dimension;
        if width.div_ceil(8) > max_groups {
            return Err(GpuError::TooLarge(format!(
                "an image {width} pixels wide needs {} workgroups a row, more than the {max_groups} of {}",
                width.div_ceil(8),
                self.report.name
            )));
        }
        let mut sample = start;
        while sample < end {
            let n = samples_per.min(end - sample);
            let mut row = 0;
            while row < height {
                let r = rows.min(height - row);
                params.row_start = row;
                params.rows = r;
                params.sample_start = sample;
                params.sample_count = n;
                self.queue.write_buffer(&params_buffer, 0, bytemuck::bytes_of(&params));
                let mut encoder = self.device.create_command_encoder(&Default::default());
                {
                    let mut pass = encoder.begin_compute_pass(&Default::default());
                    pass.set_pipeline(&pipeline);
                    pass.set_bind_group(0, &group, &[]);
                    pass.dispatch_workgroups(width.div_ceil(8), r.div_ceil(8).min(max_groups), 1);
                }
                let began = Instant::now();
                self.queue.submit([encoder.finish()]);
                self.wait()?;
                let took = began.elapsed();
                if let Some(c) = counters {
                    c.samples.fetch_add(u64::from(n) * u64::from(r) * u64::from(width), Ordering::Relaxed);
                }
                row += r;
                // adapt the next dispatch: more rows first, then more samples a dispatch
                if took < TARGET_DISPATCH / 3 {
                    if rows < height {
                        rows = (rows * 2).min(height);
                    } else {
                        samples_per = samples_per.saturating_mul(2).min(1 << 16);
                    }
                } else if took > TARGET_DISPATCH * 2 {
                    if samples_per > 1 {
                        samples_per /= 2;
                    } else {
                        rows = (rows / 2).max(8);
                    }
                }
            }
            sample += n;
        }
        let sums = self.read(&accum, accum_bytes)?;
        // per pixel: three f32 sums and the u32 count of its rays
        let sums: &[[u32; 4]] = bytemuck::cast_slice(&sums);
        let mut rays = 0u64;
        for (film_sum, s) in film.sums.iter_mut().zip(sums) {
            for c in 0..3 {
                film_sum[c] += f64::from(f32::from_bits(s[c]));
            }
            rays += u64::from(s[3]);
        }
        film.samples = end;
        if let Some(c) = counters {
            c.rays.fetch_add(rays, Ordering::Relaxed);
        }
        Ok(())
    }

    /// Casts `rays` against the implicit surface with the CPU's segment tracing (in single
    /// precision): per ray its hit distance (infinite where it misses), unit normal and cost.
    pub fn raycast(&self, implicit: &Implicit, rays: &[Ray]) -> Result<GpuHits, GpuError> {
        let scene = self.upload_encoded(&EncodedScene::from_implicit(implicit)?)?;
        let mut hits = ImplicitHits {
            t: vec![f64::INFINITY; rays.len()],
            normals: vec![[0.0; 3]; rays.len()],
            costs: vec![MarchCost::default(); rays.len()],
        };
        if rays.is_empty() {
            return Ok(hits);
        }
        let pipeline = self.pipeline(Entry::Raycast, scene.variant)?;
        let params_buffer =
            self.buffer("dispatch parameters", 96, wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST)?;
        for (batch, chunk) in rays.chunks(RAYS_PER_DISPATCH).enumerate() {
            let input: Vec<[f32; 4]> = chunk
                .iter()
                .flat_map(|r| {
                    let tmax = if r.tmax.is_finite() { r.tmax } else { 3.0e38 };
                    [r.origin.extend(r.tmin).to_array(), r.direction.extend(tmax).to_array()]
                })
                .collect();
            let rays_in = self.buffer_with("rays", bytemuck::cast_slice(&input), wgpu::BufferUsages::STORAGE)?;
            let out_bytes = input.len() as u64 * 16;
            let out = self.buffer("hits", out_bytes, wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC)?;
            let group = self.bind_group(&self.raycast_layout, &scene, &params_buffer, &[(10, &rays_in), (11, &out)]);
            let params = Params { ray_count: chunk.len() as u32, ..Params::default() };
            self.queue.write_buffer(&params_buffer, 0, bytemuck::bytes_of(&params));
            let mut encoder = self.device.create_command_encoder(&Default::default());
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, &group, &[]);
                pass.dispatch_workgroups((chunk.len() as u32).div_ceil(64), 1, 1);
            }
            self.queue.submit([encoder.finish()]);
            self.wait()?;
            let data = self.read(&out, out_bytes)?;
            let data: &[[f32; 4]] = bytemuck::cast_slice(&data);
            let first = batch * RAYS_PER_DISPATCH;
            for (k, pair) in data.chunks_exact(2).enumerate() {
                let (h, cost) = (pair[0], pair[1]);
                let i = first + k;
                hits.costs[i] = MarchCost { evaluations: cost[0].to_bits(), steps: cost[1].to_bits() };
                if h[0] < 3.0e38 {
                    hits.t[i] = f64::from(h[0]);
                    hits.normals[i] = [h[1], h[2], h[3]].map(f64::from);
                }
            }
        }
        Ok(hits)
    }
}
