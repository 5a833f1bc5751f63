//! wgpu plumbing: adapter, device, pipelines, dispatch, readback. Nothing geometric.
//!
//! The public face is the context ([`GpuContext`], [`GpuOptions`], adapters, timing); the
//! kernels run through [`Engine::Gpu`](crate::Engine::Gpu). Inside: `context` (device,
//! buffers, pipelines), `shaders` (one WGSL kernel per file over `shaders/common/`),
//! `uniforms` (the `#[repr(C)]` parameter structs and enum codes), `readback`, the generic
//! drivers `tiles` (row tiles of one item per pixel) and `sampler` (bands over
//! `sample.wgsl`), one driver per kernel under `kernels/`, and the frame loop's engine
//! `frame`.

mod context;
pub(crate) mod frame;
pub(crate) mod kernels;
pub(crate) use kernels::remap_tile_count;
#[cfg(test)]
mod models_tests;
pub(crate) mod readback;
pub(crate) mod sampler;
pub(crate) mod shaders;
pub(crate) mod tiles;
mod timer;
pub(crate) mod uniforms;
#[cfg(test)]
mod wgsl_tests;

pub use context::{
    list_adapters, use_private_runtime_dir, AdapterSummary, GpuContext, GpuOptions, GpuStats,
    ADAPTER_ENV, BANDWIDTH_COPIES, NO_ADAPTER_HINT,
};
pub use timer::{GpuTime, GpuTimeSource};
