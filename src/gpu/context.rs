//! Adapter selection and the one device shared by all kernels.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use crate::error::{Error, GpuErrorKind, Result};
use crate::gpu::timer::GpuTimer;

/// Environment variable that picks an adapter by (case-insensitive) name substring.
pub const ADAPTER_ENV: &str = "OMNIWARP_ADAPTER";

/// What the error says when no adapter exists: where a software one comes from.
pub const NO_ADAPTER_HINT: &str = "no GPU adapter found; for a software Vulkan driver install \
    Mesa's lavapipe (Debian/Ubuntu package `mesa-vulkan-drivers`), or use the CPU backend";

/// How to choose the adapter.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct GpuOptions {
    /// Pick the first adapter whose name contains this (case-insensitive); `None` reads
    /// [`ADAPTER_ENV`], and without it the high-performance adapter is chosen.
    pub adapter: Option<String>,
    /// Lowers the largest storage binding used (bytes), e.g. to test tiling; `None` uses the
    /// device's limit.
    pub max_binding_bytes: Option<u64>,
}

/// A short description of an adapter.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdapterSummary {
    /// The adapter's name, e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`.
    pub name: String,
    /// Backend (Vulkan, Metal, Dx12, ...).
    pub backend: String,
    /// Device type (DiscreteGpu, IntegratedGpu, Cpu, ...).
    pub device_type: String,
    /// Driver name and version.
    pub driver: String,
}

impl AdapterSummary {
    fn from_info(info: &wgpu::AdapterInfo) -> Self {
        AdapterSummary {
            name: info.name.clone(),
            backend: format!("{:?}", info.backend),
            device_type: format!("{:?}", info.device_type),
            driver: format!("{} {}", info.driver, info.driver_info)
                .trim()
                .to_string(),
        }
    }

    /// Whether this is a software (CPU) implementation such as lavapipe.
    pub fn is_software(&self) -> bool {
        self.device_type == "Cpu"
    }
}

impl std::fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({}, {})", self.name, self.backend, self.device_type)
    }
}

fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

/// Lists every adapter the system offers.
pub fn list_adapters() -> Vec<AdapterSummary> {
    let instance = instance();
    pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()))
        .iter()
        .map(|a| AdapterSummary::from_info(&a.get_info()))
        .collect()
}

/// The device, queue and compiled pipelines, shared by every kernel.
pub struct GpuContext {
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    summary: AdapterSummary,
    binding_limit: u64,
    pipelines: Mutex<HashMap<PipelineKey, Arc<wgpu::ComputePipeline>>>,
    pool: Mutex<HashMap<(u64, u32), Vec<wgpu::Buffer>>>,
    errors: Arc<Mutex<Vec<String>>>,
    counters: Counters,
    pub(crate) timer: GpuTimer,
}

/// How many GPU objects a context has created: the frame loop's tests assert that none are
/// created after its first frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GpuStats {
    /// Pipelines compiled (pipeline-cache misses).
    pub pipelines_compiled: u64,
    /// Buffers created (pool misses, uniforms and buffers owned by callers).
    pub buffers_created: u64,
    /// Bind groups created.
    pub bind_groups_created: u64,
}

/// The atomic counters behind [`GpuStats`].
#[derive(Debug, Default)]
struct Counters {
    pipelines: AtomicU64,
    buffers: AtomicU64,
    bind_groups: AtomicU64,
}

/// A compiled pipeline: kernel name and its override constants (name, value bits).
type PipelineKey = (&'static str, Vec<(&'static str, u64)>);

/// Buffers kept per (size, usage) for reuse; more are dropped when returned.
const POOL_PER_KEY: usize = 3;

/// A buffer borrowed from the context's pool; it goes back to the pool when dropped.
pub(crate) struct PooledBuffer<'a> {
    ctx: &'a GpuContext,
    buffer: Option<wgpu::Buffer>,
}

impl std::ops::Deref for PooledBuffer<'_> {
    type Target = wgpu::Buffer;
    fn deref(&self) -> &wgpu::Buffer {
        self.buffer.as_ref().expect("present until drop")
    }
}

impl Drop for PooledBuffer<'_> {
    fn drop(&mut self) {
        if let (Some(b), Ok(mut pool)) = (self.buffer.take(), self.ctx.pool.lock()) {
            let list = pool.entry((b.size(), b.usage().bits())).or_default();
            if list.len() < POOL_PER_KEY {
                list.push(b);
            }
        }
    }
}

impl std::fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuContext")
            .field("adapter", &self.summary)
            .finish_non_exhaustive()
    }
}

/// Copies per submission in [`GpuContext::copy_bandwidth`] (alternating directions).
pub const BANDWIDTH_COPIES: u64 = 4;

impl GpuContext {
    /// Opens the adapter chosen by `opts` and creates the device.
    pub fn new(opts: &GpuOptions) -> Result<Self> {
        let instance = instance();
        let wanted = opts
            .adapter
            .clone()
            .or_else(|| std::env::var(ADAPTER_ENV).ok().filter(|s| !s.is_empty()));
        let adapter = match &wanted {
            Some(name) => {
                let needle = name.to_lowercase();
                let all = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
                let names: Vec<String> = all.iter().map(|a| a.get_info().name).collect();
                all.into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&needle))
                    .ok_or_else(|| {
                        Error::gpu(
                            GpuErrorKind::NoAdapter,
                            "adapter",
                            if names.is_empty() {
                                format!("no adapter named {name:?}: {NO_ADAPTER_HINT}")
                            } else {
                                format!(
                                    "no adapter named {name:?}; there are: {}",
                                    names.join(", ")
                                )
                            },
                        )
                    })?
            }
            None => pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                ..Default::default()
            }))
            .map_err(|e| {
                Error::gpu(
                    GpuErrorKind::NoAdapter,
                    "adapter",
                    format!("{NO_ADAPTER_HINT} ({e})"),
                )
            })?,
        };
        let summary = AdapterSummary::from_info(&adapter.get_info());
        // Ask for the adapter's own buffer limits (often far above WebGPU's defaults); the rest
        // stays at the portable defaults.
        let have = adapter.limits();
        let limits = wgpu::Limits {
            max_storage_buffer_binding_size: have.max_storage_buffer_binding_size,
            max_buffer_size: have.max_buffer_size,
            max_compute_workgroups_per_dimension: have.max_compute_workgroups_per_dimension,
            ..wgpu::Limits::default()
        };
        // Timestamp queries (GPU time apart from transfers) where the adapter has them.
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let required_features = if timestamps {
            wgpu::Features::TIMESTAMP_QUERY
        } else {
            wgpu::Features::empty()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("omniwarp"),
            required_features,
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| {
            Error::gpu(
                GpuErrorKind::Device,
                "device",
                format!("cannot create a device on {summary}: {e}"),
            )
        })?;
        let errors: Arc<Mutex<Vec<String>>> = Arc::default();
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut v) = sink.lock() {
                v.push(e.to_string());
            }
        }));
        let binding_limit = limits.max_storage_buffer_binding_size
            .min(limits.max_buffer_size)
            .min(opts.max_binding_bytes.unwrap_or(u64::MAX))
            // Storage bindings are sized in 4-byte words; keep the limit a multiple of 256.
            / 256
            * 256;
        let timer = GpuTimer::new(&device, &queue, timestamps);
        Ok(GpuContext {
            timer,
            device,
            queue,
            summary,
            binding_limit: binding_limit.max(256),
            pipelines: Mutex::default(),
            pool: Mutex::default(),
            errors,
            counters: Counters::default(),
        })
    }

    /// The adapter in use.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.summary
    }

    /// The largest storage buffer binding kernels use, in bytes; larger work is tiled.
    pub fn binding_limit(&self) -> u64 {
        self.binding_limit
    }

    /// How many pipelines, buffers and bind groups this context has created so far.
    pub fn stats(&self) -> GpuStats {
        GpuStats {
            pipelines_compiled: self.counters.pipelines.load(Ordering::Relaxed),
            buffers_created: self.counters.buffers.load(Ordering::Relaxed),
            bind_groups_created: self.counters.bind_groups.load(Ordering::Relaxed),
        }
    }

    /// A new buffer of `size` bytes and `usage` (counted in [`GpuStats::buffers_created`]).
    pub(crate) fn create_buffer(
        &self,
        label: &str,
        size: u64,
        usage: wgpu::BufferUsages,
    ) -> wgpu::Buffer {
        self.counters.buffers.fetch_add(1, Ordering::Relaxed);
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage,
            mapped_at_creation: false,
        })
    }

    /// A buffer of exactly `size` bytes and `usage`, reused from earlier calls when possible.
    pub(crate) fn buffer(
        &self,
        label: &str,
        size: u64,
        usage: wgpu::BufferUsages,
    ) -> PooledBuffer<'_> {
        let reused = self
            .pool
            .lock()
            .ok()
            .and_then(|mut p| p.get_mut(&(size, usage.bits())).and_then(Vec::pop));
        let buffer = reused.unwrap_or_else(|| self.create_buffer(label, size, usage));
        PooledBuffer {
            ctx: self,
            buffer: Some(buffer),
        }
    }

    /// A uniform buffer holding `value`.
    pub(crate) fn uniform<T: bytemuck::Pod>(&self, label: &str, value: &T) -> wgpu::Buffer {
        use wgpu::util::DeviceExt;
        self.counters.buffers.fetch_add(1, Ordering::Relaxed);
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::bytes_of(value),
                usage: wgpu::BufferUsages::UNIFORM,
            })
    }

    /// A bind group for group 0 of `pipeline` with `buffers` at bindings 0, 1, 2, ...
    pub(crate) fn bind_group(
        &self,
        pipeline: &wgpu::ComputePipeline,
        buffers: &[&wgpu::Buffer],
    ) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: b.as_entire_binding(),
            })
            .collect();
        self.counters.bind_groups.fetch_add(1, Ordering::Relaxed);
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries,
        })
    }

    /// A new command encoder.
    pub(crate) fn encoder(&self) -> wgpu::CommandEncoder {
        self.device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor::default())
    }

    /// Returns the pipeline of `name` specialised by WGSL `override` `constants`, compiling
    /// `source` on first use of that combination.
    pub(crate) fn pipeline(
        &self,
        name: &'static str,
        source: &str,
        constants: &[(&'static str, f64)],
    ) -> Result<Arc<wgpu::ComputePipeline>> {
        let key: PipelineKey = (
            name,
            constants.iter().map(|&(n, v)| (n, v.to_bits())).collect(),
        );
        let mut cache = self.pipelines.lock().map_err(|_| {
            Error::gpu(
                GpuErrorKind::Internal,
                "pipeline",
                "pipeline cache poisoned",
            )
        })?;
        if let Some(p) = cache.get(&key) {
            return Ok(p.clone());
        }
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(name),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        self.counters.pipelines.fetch_add(1, Ordering::Relaxed);
        let pipeline = Arc::new(self.device.create_compute_pipeline(
            &wgpu::ComputePipelineDescriptor {
                label: Some(name),
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants,
                    ..Default::default()
                },
                cache: None,
            },
        ));
        self.check(name)?;
        cache.insert(key, pipeline.clone());
        Ok(pipeline)
    }

    /// Turns errors the device reported since the last check into an `Err`.
    pub(crate) fn check(&self, what: &'static str) -> Result<()> {
        let mut errs = self
            .errors
            .lock()
            .map_err(|_| Error::gpu(GpuErrorKind::Internal, what, "error log poisoned"))?;
        if errs.is_empty() {
            return Ok(());
        }
        let msg = errs.join("; ");
        errs.clear();
        let kind = if msg.to_lowercase().contains("out of memory") {
            GpuErrorKind::OutOfMemory
        } else {
            GpuErrorKind::Validation
        };
        Err(Error::gpu(kind, what, format!("{what}: {msg}")))
    }

    /// The device memory's bandwidth as buffer-to-buffer copies see it, in GB/s (1e9 bytes a
    /// second, each copied byte counted once read and once written, as STREAM's copy counts):
    /// [`BANDWIDTH_COPIES`] copies between two buffers of `bytes` (at most the device's
    /// buffer limit, a multiple of 4; created here and dropped on return) per submission,
    /// timed from submit to done, the best of `runs` after one untimed submission. Returns the
    /// rate and the buffer size used.
    pub fn copy_bandwidth(&self, bytes: u64, runs: usize) -> Result<(f64, u64)> {
        let size = (bytes.min(self.device.limits().max_buffer_size) / 4 * 4).max(4);
        let usage = wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST;
        let a = self.create_buffer("bandwidth a", size, usage);
        let b = self.create_buffer("bandwidth b", size, usage);
        let pass = || -> Result<f64> {
            let mut enc = self.encoder();
            for i in 0..BANDWIDTH_COPIES {
                let (from, to) = if i % 2 == 0 { (&a, &b) } else { (&b, &a) };
                enc.copy_buffer_to_buffer(from, 0, to, 0, size);
            }
            let t = std::time::Instant::now();
            self.queue.submit([enc.finish()]);
            self.wait()?;
            Ok(t.elapsed().as_secs_f64())
        };
        pass()?;
        let mut best = f64::INFINITY;
        for _ in 0..runs.max(1) {
            best = best.min(pass()?);
        }
        self.check("bandwidth")?;
        let moved = 2.0 * (BANDWIDTH_COPIES * size) as f64;
        Ok((moved / best.max(1e-9) / 1e9, size))
    }

    /// Blocks until all submitted work is done.
    pub(crate) fn wait(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| {
                Error::gpu(
                    GpuErrorKind::Wait,
                    "wait",
                    format!("waiting for the device: {e}"),
                )
            })
    }
}

/// Points Mesa's drivers at a private runtime directory when `XDG_RUNTIME_DIR` is unset or
/// unusable, so that they do not print `error: XDG_RUNTIME_DIR is invalid or not set` at every
/// instance creation. Sets an environment variable: call it before any other thread starts
/// (the CLI calls it first thing in the commands that open the GPU).
pub fn use_private_runtime_dir() {
    let usable = std::env::var_os("XDG_RUNTIME_DIR")
        .map(std::path::PathBuf::from)
        .is_some_and(|p| p.is_absolute() && p.is_dir());
    if usable {
        return;
    }
    let dir = std::env::temp_dir().join(format!("omniwarp-runtime-{}", user_id()));
    if std::fs::create_dir_all(&dir).is_ok() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        // Edition 2021: safe to call; the caller guarantees no other thread reads the
        // environment concurrently.
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}

fn user_id() -> String {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let Ok(m) = std::fs::metadata("/proc/self") {
            return m.uid().to_string();
        }
    }
    "user".into()
}
