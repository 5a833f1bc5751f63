//! basalt's calibration JSON (cereal): `{"value0": {"intrinsics": [{"camera_type": ..,
//! "intrinsics": {..}}, ..], "resolution": [[w, h], ..], ..}}`. Camera types: `kb4`
//! {fx fy cx cy k1 k2 k3 k4}, `ds` {.. xi alpha}, `eucm` {.. alpha beta}, `ucm` {.. alpha},
//! `fov` {.. w}, `pinhole` {fx fy cx cy} (radtan with four zeros). `T_imu_cam`, `vignette` and
//! the IMU fields are not read.

use super::tree::Node;
use super::{Ctx, Select};
use crate::camera::lens::lens_struct;
use crate::camera::{DoubleSphere, Eucm, Fov, Kb4, LensParams, Radtan, Ucm};
use crate::error::Result;

/// Whether the tree is a basalt calibration: `value0` with `intrinsics`.
pub(crate) fn looks_like(root: &Node) -> bool {
    root.get("value0")
        .is_some_and(|v| v.get("intrinsics").is_some())
}

/// Reads the selected camera (a 0-based index, default 0).
pub(crate) fn from_tree(root: &Node, cx: &Ctx, sel: &Select) -> Result<LensParams> {
    let v0 = cx.need(root, "", "value0")?;
    let intr_list = cx.need(v0, "value0", "intrinsics")?;
    let cams = intr_list.seq().ok_or_else(|| {
        cx.at(
            intr_list,
            "value0.intrinsics",
            format!("expected a list of cameras, found {}", intr_list.describe()),
        )
    })?;
    let index = match &sel.camera {
        None => 0,
        Some(c) => c.trim().parse::<usize>().map_err(|_| {
            cx.err(
                None,
                format!(
                    "--camera {:?}: a basalt camera is named by its index, 0 to {}",
                    crate::error::clip(c),
                    cams.len().saturating_sub(1)
                ),
            )
        })?,
    };
    let cam = cams.get(index).ok_or_else(|| {
        let have: Vec<String> = (0..cams.len()).map(|i| i.to_string()).collect();
        cx.err(
            None,
            format!(
                "no camera {index} in this basalt file (it has {}; pick one with --camera)",
                super::listing(&have)
            ),
        )
    })?;
    let at = format!("value0.intrinsics[{index}]");
    let ty_node = cx.need(cam, &at, "camera_type")?;
    let ty = cx.text(ty_node, &format!("{at}.camera_type"))?;
    let p_path = format!("{at}.intrinsics");
    let p = cx.need(cam, &at, "intrinsics")?;
    if p.map().is_none() {
        return Err(cx.at(
            p,
            &p_path,
            format!("expected a mapping, found {}", p.describe()),
        ));
    }
    let f = |k: &str| -> Result<f64> { cx.num(cx.need(p, &p_path, k)?, &format!("{p_path}.{k}")) };

    let res = cx.need(v0, "value0", "resolution")?;
    let res_path = format!("value0.resolution[{index}]");
    let size = res.seq().and_then(|r| r.get(index)).ok_or_else(|| {
        cx.at(
            res,
            "value0.resolution",
            format!(
                "no entry {index} (found {}): the image size is required",
                res.describe()
            ),
        )
    })?;
    let (width, height) = cx.size_pair(size, &res_path)?;
    let (fx, fy, cxx, cy) = (f("fx")?, f("fy")?, f("cx")?, f("cy")?);
    Ok(match ty {
        "kb4" => LensParams::Kb4(lens_struct!(Kb4, (width, height, fx, fy, cxx, cy), {
            k: [f("k1")?, f("k2")?, f("k3")?, f("k4")?],
        })),
        "ds" => LensParams::Ds(
            lens_struct!(DoubleSphere, (width, height, fx, fy, cxx, cy), {
                xi: f("xi")?,
                alpha: f("alpha")?,
            }),
        ),
        "eucm" => LensParams::Eucm(lens_struct!(Eucm, (width, height, fx, fy, cxx, cy), {
            alpha: f("alpha")?,
            beta: f("beta")?,
        })),
        "ucm" => LensParams::Ucm(lens_struct!(Ucm, (width, height, fx, fy, cxx, cy), {
            alpha: f("alpha")?,
        })),
        "fov" => LensParams::Fov(lens_struct!(Fov, (width, height, fx, fy, cxx, cy), {
            w: f("w")?,
        })),
        "pinhole" => LensParams::Radtan(lens_struct!(Radtan, (width, height, fx, fy, cxx, cy), {
            skew: 0.0,
            dist: vec![0.0; 4],
        })),
        other => {
            return Err(cx.at(
                ty_node,
                &format!("{at}.camera_type"),
                format!(
                    "{:?} is not understood (expected kb4, ds, eucm, ucm, fov or pinhole)",
                    crate::error::clip(other)
                ),
            ))
        }
    })
}

/// The basalt calibration JSON of one kb4, ds, eucm, ucm or fov camera: `T_imu_cam` the
/// identity, the intrinsics and the resolution, and the IMU fields basalt's loader expects
/// set to zero biases (not a calibration of any IMU).
pub(crate) fn to_json(params: &LensParams) -> Result<String> {
    use super::write::num;
    let (ty, w, h, fields): (&str, u32, u32, Vec<(&str, f64)>) = match params {
        LensParams::Kb4(l) => (
            "kb4",
            l.width,
            l.height,
            vec![
                ("fx", l.fx),
                ("fy", l.fy),
                ("cx", l.cx),
                ("cy", l.cy),
                ("k1", l.k[0]),
                ("k2", l.k[1]),
                ("k3", l.k[2]),
                ("k4", l.k[3]),
            ],
        ),
        LensParams::Ds(l) => (
            "ds",
            l.width,
            l.height,
            vec![
                ("fx", l.fx),
                ("fy", l.fy),
                ("cx", l.cx),
                ("cy", l.cy),
                ("xi", l.xi),
                ("alpha", l.alpha),
            ],
        ),
        LensParams::Eucm(l) => (
            "eucm",
            l.width,
            l.height,
            vec![
                ("fx", l.fx),
                ("fy", l.fy),
                ("cx", l.cx),
                ("cy", l.cy),
                ("alpha", l.alpha),
                ("beta", l.beta),
            ],
        ),
        LensParams::Ucm(l) => (
            "ucm",
            l.width,
            l.height,
            vec![
                ("fx", l.fx),
                ("fy", l.fy),
                ("cx", l.cx),
                ("cy", l.cy),
                ("alpha", l.alpha),
            ],
        ),
        LensParams::Fov(l) => (
            "fov",
            l.width,
            l.height,
            vec![
                ("fx", l.fx),
                ("fy", l.fy),
                ("cx", l.cx),
                ("cy", l.cy),
                ("w", l.w),
            ],
        ),
        other => {
            let m = super::kind(other);
            return Err(crate::Error::spec(format!(
                "the basalt format cannot hold a {m} camera; formats that can: {}",
                super::write::holding_list(m, None)
            )));
        }
    };
    let intr: Vec<String> = fields
        .iter()
        .map(|(k, v)| format!("                    \"{k}\": {}", num(*v)))
        .collect();
    let zeros = |n: usize| vec!["0.0"; n].join(", ");
    Ok(format!(
        r#"{{
    "value0": {{
        "T_imu_cam": [
            {{
                "px": 0.0,
                "py": 0.0,
                "pz": 0.0,
                "qx": 0.0,
                "qy": 0.0,
                "qz": 0.0,
                "qw": 1.0
            }}
        ],
        "intrinsics": [
            {{
                "camera_type": "{ty}",
                "intrinsics": {{
{}
                }}
            }}
        ],
        "resolution": [
            [
                {w},
                {h}
            ]
        ],
        "vignette": [],
        "calib_accel_bias": [{}],
        "calib_gyro_bias": [{}],
        "imu_update_rate": 200.0,
        "accel_noise_std": [0.0, 0.0, 0.0],
        "gyro_noise_std": [0.0, 0.0, 0.0],
        "accel_bias_std": [0.0, 0.0, 0.0],
        "gyro_bias_std": [0.0, 0.0, 0.0],
        "cam_time_offset_ns": 0
    }}
}}
"#,
        intr.join(",\n"),
        zeros(9),
        zeros(12)
    ))
}
