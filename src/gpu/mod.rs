//! wgpu plumbing: adapter, device, pipelines, dispatch, readback. Nothing geometric.

mod context;
pub mod kernels;
pub mod lut;
pub mod points;
pub(crate) mod readback;
pub mod remap;
pub mod rig;
pub mod shaders;
mod timer;
pub mod undistort;
pub mod uniforms;

pub use context::{
    list_adapters, use_private_runtime_dir, AdapterSummary, GpuContext, GpuOptions, GpuStats,
    ADAPTER_ENV, NO_ADAPTER_HINT,
};
pub use timer::{GpuTime, GpuTimeSource};
