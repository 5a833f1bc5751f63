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
    /// The complete WGSL module text; a kernel with `view.wgsl` also gets the target camera's
    /// functions ([`retarget`]).
    pub fn source(&self) -> String {
        let mut text = self.parts.concat();
        if self.parts.contains(&VIEW) {
            text.push_str(&retarget(&[CAMERA, KB4, RADTAN, MEI, UCM, EUCM, DS, FOV]));
        }
        text
    }
}

/// The function the camera view calls on its target camera (`shaders/common/view.wgsl`).
const TARGET_ENTRY: &str = "cam_cam2world";

/// The camera view's target camera in WGSL: `cam_cam2world` and every function it calls from
/// `parts`, copied with `tgt_` before their names and `view.target_cam` for the source camera's
/// `cam` uniform. WGSL has neither generics nor pointers to uniforms as function parameters, so
/// this is how one body serves both cameras (the copy is validated with every kernel by naga
/// in the tests, and the GPU results are compared with the f64 reference).
fn retarget(parts: &[&str]) -> String {
    let fns: Vec<(String, String)> = parts.iter().flat_map(|p| top_level_fns(p)).collect();
    let calls = |body: &str, name: &str| find_word(body, &format!("{name}(")).is_some();
    // The functions reachable from the entry point.
    let mut keep = vec![TARGET_ENTRY.to_string()];
    let mut k = 0;
    while k < keep.len() {
        let body = fns
            .iter()
            .find(|(n, _)| *n == keep[k])
            .map_or("", |(_, b)| b.as_str());
        for (n, _) in &fns {
            if !keep.contains(n) && calls(body, n) {
                keep.push(n.clone());
            }
        }
        k += 1;
    }
    let mut out = String::from(
        "\n// Generated: the camera view's target camera (src/gpu/shaders.rs, `retarget`).\n",
    );
    for (name, body) in fns.iter().filter(|(n, _)| keep.contains(n)) {
        let mut text = replace_word(body, "cam.", "view.target_cam.");
        for other in &keep {
            text = replace_word(&text, &format!("{other}("), &format!("tgt_{other}("));
        }
        debug_assert!(text.contains(&format!("fn tgt_{name}(")));
        out.push_str(&text);
        out.push('\n');
    }
    out
}

/// The top-level `fn` items of a WGSL text as (name, text), comments dropped.
fn top_level_fns(src: &str) -> Vec<(String, String)> {
    let mut out = vec![];
    let mut current: Option<(String, String)> = None;
    let mut depth = 0i32;
    for line in src.lines() {
        let code = line.split("//").next().unwrap_or("");
        if depth == 0 && current.is_none() {
            if let Some(rest) = code.strip_prefix("fn ") {
                let name = rest.split('(').next().unwrap_or("").trim().to_string();
                current = Some((name, String::new()));
            }
        }
        depth += code.matches('{').count() as i32 - code.matches('}').count() as i32;
        if let Some((_, text)) = &mut current {
            text.push_str(code.trim_end());
            text.push('\n');
            if depth == 0 && code.contains('}') {
                out.extend(current.take());
            }
        }
    }
    out
}

/// The first index of `word` in `text` not preceded by an identifier character.
fn find_word(text: &str, word: &str) -> Option<usize> {
    let ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    text.match_indices(word)
        .map(|(i, _)| i)
        .find(|&i| !text[..i].chars().next_back().is_some_and(ident))
}

/// `text` with every `from` not preceded by an identifier character replaced by `to`.
fn replace_word(text: &str, from: &str, to: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = find_word(rest, from) {
        out.push_str(&rest[..i]);
        out.push_str(to);
        rest = &rest[i + from.len()..];
    }
    out.push_str(rest);
    out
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
    REMAP_AREA,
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

/// The area-filtered remap ([`crate::footprint`]): the footprint from the LUT's differences,
/// bilinear or the EWA per pixel.
pub const REMAP_AREA: KernelSource = KernelSource {
    name: "remap_area",
    parts: &[
        CONSTS,
        SAMPLE,
        include_str!("../../shaders/remap_area.wgsl"),
    ],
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The target camera's copy: every function `cam_cam2world` needs, each model's
    /// unprojection included, reading `view.target_cam` only; nothing of the projection.
    #[test]
    fn the_target_camera_is_the_unprojection_on_view_target_cam() {
        let text = retarget(&[CAMERA, KB4, RADTAN, MEI, UCM, EUCM, DS, FOV]);
        for f in [
            "cam_cam2world",
            "ocam_cam2world",
            "cam_unproject_lens",
            "kb4_unproject",
            "radtan_unproject",
            "mei_unproject",
            "ucm_unproject",
            "eucm_unproject",
            "ds_unproject",
            "fov_unproject",
        ] {
            assert!(text.contains(&format!("fn tgt_{f}(")), "tgt_{f} missing");
        }
        assert!(
            find_word(&text, "cam.").is_none(),
            "the source camera is read"
        );
        assert!(text.contains("view.target_cam."));
        assert!(
            !text.contains("fn tgt_cam_world2cam("),
            "the projection is not needed"
        );
        // Calls go to the copies: no call of an original that has a copy.
        for (name, _) in top_level_fns(&text) {
            let original = name.trim_start_matches("tgt_");
            assert!(
                find_word(&text, &format!("{original}(")).is_none(),
                "{original} is called"
            );
        }
    }
}
