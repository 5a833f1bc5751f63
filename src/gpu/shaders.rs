//! WGSL sources: each kernel file with the shared pieces it uses prepended.

/// `shaders/common/consts.wgsl`.
const CONSTS: &str = include_str!("../../shaders/common/consts.wgsl");
/// `shaders/common/camera.wgsl`.
const CAMERA: &str = include_str!("../../shaders/common/camera.wgsl");
/// `shaders/common/points.wgsl`.
const POINTS: &str = include_str!("../../shaders/common/points.wgsl");
/// `shaders/common/view.wgsl`.
const VIEW: &str = include_str!("../../shaders/common/view.wgsl");
/// `shaders/common/trig.wgsl`: portable sin/cos (used by view.wgsl and the rig kernels).
const TRIG: &str = include_str!("../../shaders/common/trig.wgsl");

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

/// The LUT generation kernel.
pub const LUT: KernelSource = KernelSource {
    name: "lut",
    parts: &[
        CONSTS,
        CAMERA,
        TRIG,
        VIEW,
        include_str!("../../shaders/lut.wgsl"),
    ],
};

/// cam2world over a list of pixels.
pub const CAM2WORLD_POINTS: KernelSource = KernelSource {
    name: "cam2world_points",
    parts: &[
        CAMERA,
        POINTS,
        include_str!("../../shaders/cam2world_points.wgsl"),
    ],
};

/// world2cam (invpol or exact) over a list of rays.
pub const WORLD2CAM_POINTS: KernelSource = KernelSource {
    name: "world2cam_points",
    parts: &[
        CAMERA,
        POINTS,
        include_str!("../../shaders/world2cam_points.wgsl"),
    ],
};

/// Every kernel, for validation and pipeline warm-up.
#[cfg(test)]
pub const ALL: &[KernelSource] = &[
    UNPROJECT,
    LUT,
    CAM2WORLD_POINTS,
    WORLD2CAM_POINTS,
    REMAP,
    UNDISTORT,
    RIG_MAP,
];

/// `shaders/common/sample.wgsl`: border modes, nearest/bilinear/bicubic fetch, word stores.
const SAMPLE: &str = include_str!("../../shaders/common/sample.wgsl");

/// The remap kernel (output pixel samples the source at its LUT entry).
pub const REMAP: KernelSource = KernelSource {
    name: "remap",
    parts: &[CONSTS, SAMPLE, include_str!("../../shaders/remap.wgsl")],
};

/// The fused undistortion kernel (mapping and sampling in one pass, no LUT).
pub const UNDISTORT: KernelSource = KernelSource {
    name: "undistort",
    parts: &[
        CONSTS,
        CAMERA,
        TRIG,
        VIEW,
        SAMPLE,
        include_str!("../../shaders/undistort.wgsl"),
    ],
};

/// `shaders/common/rig.wgsl`: rig surfaces and one camera's view of them.
const RIG: &str = include_str!("../../shaders/common/rig.wgsl");

/// The rig camera map kernel (source pixel and blend weight per output pixel).
pub const RIG_MAP: KernelSource = KernelSource {
    name: "rig_map",
    parts: &[
        CONSTS,
        CAMERA,
        TRIG,
        RIG,
        include_str!("../../shaders/rig_map.wgsl"),
    ],
};
