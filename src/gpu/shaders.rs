//! WGSL sources: each kernel file with the shared pieces it uses prepended.

/// `shaders/common/consts.wgsl`.
const CONSTS: &str = include_str!("../../shaders/common/consts.wgsl");
/// `shaders/common/camera.wgsl`.
const CAMERA: &str = include_str!("../../shaders/common/camera.wgsl");
/// `shaders/common/points.wgsl`.
const POINTS: &str = include_str!("../../shaders/common/points.wgsl");
/// `shaders/common/view.wgsl`.
const VIEW: &str = include_str!("../../shaders/common/view.wgsl");
/// `shaders/common/trig.wgsl`: portable sin/cos (used by the camera models, view.wgsl and the
/// rig kernels).
const TRIG: &str = include_str!("../../shaders/common/trig.wgsl");

/// `shaders/models/*.wgsl`: the camera models other than OCamCalib, which
/// `cam_world2cam` / `cam_cam2world` (camera.wgsl) dispatch to.
const KB4: &str = include_str!("../../shaders/models/kb4.wgsl");
/// `shaders/models/radtan.wgsl` (its distortion is also Mei's).
const RADTAN: &str = include_str!("../../shaders/models/radtan.wgsl");
/// `shaders/models/mei.wgsl`.
const MEI: &str = include_str!("../../shaders/models/mei.wgsl");
/// `shaders/models/ucm.wgsl`.
const UCM: &str = include_str!("../../shaders/models/ucm.wgsl");
/// `shaders/models/eucm.wgsl`.
const EUCM: &str = include_str!("../../shaders/models/eucm.wgsl");
/// `shaders/models/ds.wgsl`.
const DS: &str = include_str!("../../shaders/models/ds.wgsl");
/// `shaders/models/fov.wgsl`.
const FOV: &str = include_str!("../../shaders/models/fov.wgsl");

/// The parts of a kernel that uses the camera: consts.wgsl where named, then camera.wgsl with
/// what it needs (trig.wgsl and every model), then the kernel's own parts.
macro_rules! with_camera {
    (consts; $($part:expr),* $(,)?) => {
        &[CONSTS, CAMERA, TRIG, KB4, RADTAN, MEI, UCM, EUCM, DS, FOV, $($part),*]
    };
    ($($part:expr),* $(,)?) => {
        &[CAMERA, TRIG, KB4, RADTAN, MEI, UCM, EUCM, DS, FOV, $($part),*]
    };
}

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
    parts: with_camera!(include_str!("../../shaders/unproject.wgsl")),
};

/// The LUT generation kernel.
pub const LUT: KernelSource = KernelSource {
    name: "lut",
    parts: with_camera!(consts; VIEW, include_str!("../../shaders/lut.wgsl")),
};

/// cam2world over a list of pixels.
pub const CAM2WORLD_POINTS: KernelSource = KernelSource {
    name: "cam2world_points",
    parts: with_camera!(POINTS, include_str!("../../shaders/cam2world_points.wgsl")),
};

/// world2cam (invpol or exact) over a list of rays.
pub const WORLD2CAM_POINTS: KernelSource = KernelSource {
    name: "world2cam_points",
    parts: with_camera!(POINTS, include_str!("../../shaders/world2cam_points.wgsl")),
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
    parts: with_camera!(consts; VIEW, SAMPLE, include_str!("../../shaders/undistort.wgsl")),
};

/// `shaders/common/rig.wgsl`: rig surfaces and one camera's view of them.
const RIG: &str = include_str!("../../shaders/common/rig.wgsl");

/// The rig camera map kernel (source pixel and blend weight per output pixel).
pub const RIG_MAP: KernelSource = KernelSource {
    name: "rig_map",
    parts: with_camera!(consts; RIG, include_str!("../../shaders/rig_map.wgsl")),
};
