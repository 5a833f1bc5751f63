//! GPU time of the compute passes, apart from uploads and readbacks: timestamp queries where
//! the adapter has them (`wgpu::Features::TIMESTAMP_QUERY`), otherwise submit-to-done wall time
//! of each compute submission.
//!
//! Off by default (it costs a resolve and a readback per measurement); [`GpuContext::start_gpu_timing`]
//! turns it on, [`GpuContext::take_gpu_time`] reads and resets it.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::error::{Error, GpuErrorKind, Result};
use crate::gpu::GpuContext;

/// Timestamp slots: two per compute pass (beginning, end). A measurement holding more passes
/// than this reports no GPU time rather than a partial one.
const QUERY_SLOTS: u32 = 512;

/// How the GPU time was measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GpuTimeSource {
    /// Timestamp queries written at the beginning and end of every compute pass.
    Timestamps,
    /// Wall time from each compute submission to its completion (includes the queued buffer
    /// writes executed at that submission; excludes readbacks).
    SubmitToDone,
}

/// The summed GPU time of the compute passes since timing started.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpuTime {
    /// Total time.
    pub total: Duration,
    /// Compute passes measured.
    pub passes: u32,
    /// How it was measured.
    pub source: GpuTimeSource,
}

/// Per-context timing state.
pub(crate) struct GpuTimer {
    queries: Option<Queries>,
    state: Mutex<State>,
}

struct Queries {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    /// Nanoseconds per timestamp tick.
    period_ns: f64,
}

#[derive(Default)]
struct State {
    enabled: bool,
    /// Passes recorded (timestamps: slot pairs used).
    passes: u32,
    overflow: bool,
    /// Submit-to-done total (fallback only).
    waited: Duration,
}

impl GpuTimer {
    /// Timer for `device`; `timestamps` when the device was created with TIMESTAMP_QUERY.
    pub(crate) fn new(device: &wgpu::Device, queue: &wgpu::Queue, timestamps: bool) -> Self {
        let queries = timestamps.then(|| {
            let bytes = u64::from(QUERY_SLOTS) * u64::from(wgpu::QUERY_SIZE);
            Queries {
                set: device.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("omniwarp timestamps"),
                    ty: wgpu::QueryType::Timestamp,
                    count: QUERY_SLOTS,
                }),
                resolve: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("timestamp resolve"),
                    size: bytes,
                    usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                }),
                readback: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("timestamp readback"),
                    size: bytes,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                period_ns: f64::from(queue.get_timestamp_period()),
            }
        });
        GpuTimer {
            queries,
            state: Mutex::default(),
        }
    }

    fn source(&self) -> GpuTimeSource {
        if self.queries.is_some() {
            GpuTimeSource::Timestamps
        } else {
            GpuTimeSource::SubmitToDone
        }
    }

    /// The timestamp writes of the next compute pass, when timing with timestamps.
    fn pass_writes(&self) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        let q = self.queries.as_ref()?;
        let mut s = self.state.lock().ok()?;
        if !s.enabled {
            return None;
        }
        if (s.passes + 1) * 2 > QUERY_SLOTS {
            s.overflow = true;
            return None;
        }
        let i = s.passes * 2;
        s.passes += 1;
        Some(wgpu::ComputePassTimestampWrites {
            query_set: &q.set,
            beginning_of_pass_write_index: Some(i),
            end_of_pass_write_index: Some(i + 1),
        })
    }

    /// Whether submissions must be timed by waiting (timing on, no timestamps).
    fn times_submissions(&self) -> bool {
        self.queries.is_none() && self.state.lock().is_ok_and(|s| s.enabled)
    }
}

impl GpuContext {
    /// Whether this device measures GPU time with timestamp queries (else submit-to-done).
    pub fn has_timestamp_queries(&self) -> bool {
        self.timer.queries.is_some()
    }

    /// Starts (or restarts) measuring the GPU time of compute passes; read it with
    /// [`take_gpu_time`](Self::take_gpu_time). Without timestamp queries every compute
    /// submission then waits for its completion, which serialises work that could overlap.
    pub fn start_gpu_timing(&self) {
        if let Ok(mut s) = self.timer.state.lock() {
            *s = State {
                enabled: true,
                ..State::default()
            };
        }
    }

    /// The GPU time since [`start_gpu_timing`](Self::start_gpu_timing), and stops timing.
    /// `None` when timing was not started or more passes ran than the timer holds.
    pub fn take_gpu_time(&self) -> Result<Option<GpuTime>> {
        let s =
            std::mem::take(&mut *self.timer.state.lock().map_err(|_| {
                Error::gpu(GpuErrorKind::Internal, "GPU timer", "GPU timer poisoned")
            })?);
        if !s.enabled || s.overflow {
            return Ok(None);
        }
        let source = self.timer.source();
        let Some(q) = &self.timer.queries else {
            return Ok(Some(GpuTime {
                total: s.waited,
                passes: s.passes,
                source,
            }));
        };
        if s.passes == 0 {
            return Ok(Some(GpuTime {
                total: Duration::ZERO,
                passes: 0,
                source,
            }));
        }
        let n = s.passes * 2;
        let bytes = u64::from(n) * u64::from(wgpu::QUERY_SIZE);
        let mut enc = self.encoder();
        enc.resolve_query_set(&q.set, 0..n, &q.resolve, 0);
        enc.copy_buffer_to_buffer(&q.resolve, 0, &q.readback, 0, bytes);
        self.queue.submit([enc.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        q.readback
            .map_async(wgpu::MapMode::Read, ..bytes, move |r| {
                let _ = tx.send(r);
            });
        self.wait()?;
        rx.recv()
            .map_err(|_| {
                Error::gpu(
                    GpuErrorKind::Map,
                    "GPU timer",
                    "GPU timer: the map callback never ran",
                )
            })?
            .map_err(|e| Error::gpu(GpuErrorKind::Map, "GPU timer", format!("GPU timer: {e}")))?;
        let ticks: Vec<u64> = {
            let view = q.readback.get_mapped_range(..bytes).map_err(|e| {
                Error::gpu(GpuErrorKind::Map, "GPU timer", format!("GPU timer: {e}"))
            })?;
            bytemuck::cast_slice(&view).to_vec()
        };
        q.readback.unmap();
        self.check("GPU timer")?;
        let total_ticks: u64 = ticks
            .chunks_exact(2)
            .map(|p| p[1].saturating_sub(p[0]))
            .sum();
        Ok(Some(GpuTime {
            total: Duration::from_secs_f64(total_ticks as f64 * q.period_ns * 1e-9),
            passes: s.passes,
            source,
        }))
    }

    /// Records one dispatch of `pipeline` with `bind` into `enc` (with timestamp writes when
    /// timing).
    pub(crate) fn dispatch(
        &self,
        enc: &mut wgpu::CommandEncoder,
        pipeline: &wgpu::ComputePipeline,
        bind: &wgpu::BindGroup,
        groups: (u32, u32),
    ) {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: None,
            timestamp_writes: self.timer.pass_writes(),
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, bind, &[]);
        pass.dispatch_workgroups(groups.0, groups.1, 1);
    }

    /// Submits `enc`, the encoder of compute passes; when timing without timestamp queries,
    /// waits for it and adds the submit-to-done time.
    pub(crate) fn submit_compute(&self, enc: wgpu::CommandEncoder) -> Result<()> {
        if !self.timer.times_submissions() {
            self.queue.submit([enc.finish()]);
            return Ok(());
        }
        let t = Instant::now();
        self.queue.submit([enc.finish()]);
        self.wait()?;
        let dt = t.elapsed();
        if let Ok(mut s) = self.timer.state.lock() {
            s.waited += dt;
            s.passes += 1;
        }
        Ok(())
    }
}
