//! WGSL sources: each kernel file with the shared pieces it uses prepended.

/// `shaders/common/camera.wgsl`.
const CAMERA: &str = include_str!("../../shaders/common/camera.wgsl");

/// A compute kernel's name and complete WGSL source.
#[derive(Debug, Clone, Copy)]
pub struct KernelSource {
    /// The kernel's name (its file stem in `shaders/`).
    pub name: &'static str,
    /// Shared pieces, in order, then the kernel file.
    pub parts: &'static [&'static str],
}

impl KernelSource {
    /// The complete WGSL module text.
    pub fn source(&self) -> String {
        self.parts.concat()
    }
}

/// The unprojection map kernel.
pub const UNPROJECT: KernelSource = KernelSource {
    name: "unproject",
    parts: &[CAMERA, include_str!("../../shaders/unproject.wgsl")],
};

/// Every kernel, for validation and pipeline warm-up.
pub const ALL: &[KernelSource] = &[UNPROJECT, REMAP];

/// `shaders/common/sample.wgsl`: border modes, nearest/bilinear/bicubic fetch, word stores.
const SAMPLE: &str = include_str!("../../shaders/common/sample.wgsl");

/// The remap kernel (output pixel samples the source at its LUT entry).
pub const REMAP: KernelSource = KernelSource {
    name: "remap",
    parts: &[SAMPLE, include_str!("../../shaders/remap.wgsl")],
};
