//! Kalibr's camchain YAML (also with open_vins' `%YAML:1.0` first line): top-level `camN`
//! mappings with `camera_model`, `intrinsics`, `distortion_model`, `distortion_coeffs` and
//! `resolution: [width, height]`; flow (`[a, b]`) or block (`- a`) lists alike. Other keys
//! (`T_cn_cnm1`, `T_cam_imu`, `T_imu_cam`, `rostopic`, ...) are not read.
//!
//! The pairs Kalibr's `AslamCamera` allows, and what they become:
//!
//! | camera_model `intrinsics` | distortion_model `distortion_coeffs` | model |
//! |---|---|---|
//! | `pinhole` `[fu fv pu pv]` | `radtan` `[k1 k2 p1 p2]` | radtan |
//! | `pinhole` | `equidistant` `[k1 k2 k3 k4]` | kb4 |
//! | `pinhole` | `fov` `[w]` | fov |
//! | `pinhole` | `none` `[]` | radtan, zero coefficients |
//! | `omni` `[xi fu fv pu pv]` | `radtan` `[k1 k2 p1 p2]` or `none` | mei |
//! | `ds` `[xi alpha fu fv pu pv]` | `none` | ds |
//! | `eucm` `[alpha beta fu fv pu pv]` | `none` | eucm |
//!
//! A missing `distortion_model` (with no `distortion_coeffs`) is `none`.

use super::tree::Node;
use super::{listing, Ctx, Select};
use crate::camera::lens::lens_struct;
use crate::camera::{DoubleSphere, Eucm, Fov, Kb4, LensParams, Mei, Radtan};
use crate::error::Result;

/// `camN` with N decimal digits.
fn is_cam_name(k: &str) -> bool {
    k.strip_prefix("cam")
        .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
}

/// Whether the tree is a camchain: a top-level `camN` mapping with a `camera_model`.
pub(crate) fn looks_like(root: &Node) -> bool {
    root.map().is_some_and(|m| {
        m.iter()
            .any(|(k, v)| is_cam_name(k) && v.get("camera_model").is_some())
    })
}

/// Reads the selected camera (default `cam0`) of a camchain tree.
pub(crate) fn from_tree(root: &Node, cx: &Ctx, sel: &Select) -> Result<LensParams> {
    let cams: Vec<String> = root
        .map()
        .unwrap_or_default()
        .iter()
        .filter(|(k, _)| is_cam_name(k))
        .map(|(k, _)| k.clone())
        .collect();
    let want = match &sel.camera {
        None => "cam0".to_string(),
        Some(c) if c.bytes().all(|b| b.is_ascii_digit()) && !c.is_empty() => format!("cam{c}"),
        Some(c) => c.clone(),
    };
    let cam = root
        .get(&want)
        .filter(|_| is_cam_name(&want))
        .ok_or_else(|| {
            cx.err(
                None,
                format!(
                    "no camera {:?} in this Kalibr camchain (it has {}; pick one with --camera)",
                    crate::error::clip(&want),
                    listing(&cams)
                ),
            )
        })?;
    if cam.map().is_none() {
        return Err(cx.at(
            cam,
            &want,
            format!("expected a mapping, found {}", cam.describe()),
        ));
    }
    let key = |k: &str| format!("{want}.{k}");
    let model_node = cx.need(cam, &want, "camera_model")?;
    let model = cx.text(model_node, &key("camera_model"))?;
    let intr_node = cx.need(cam, &want, "intrinsics")?;
    let intr = cx.nums(intr_node, &key("intrinsics"))?;
    let (dist_model, dist_node) = match cam.get("distortion_model") {
        Some(n) => (
            cx.text(n, &key("distortion_model"))?,
            cam.get("distortion_coeffs"),
        ),
        None => ("none", cam.get("distortion_coeffs")),
    };
    let dist = match dist_node {
        Some(n) => cx.nums(n, &key("distortion_coeffs"))?,
        None if dist_model == "none" => Vec::new(),
        None => {
            return Err(cx.err(
                cam.line,
                format!(
                    "{} is missing (required with distortion_model {dist_model})",
                    key("distortion_coeffs")
                ),
            ))
        }
    };
    let res_node = cx.need(cam, &want, "resolution")?;
    let (width, height) = cx.size_pair(res_node, &key("resolution"))?;

    let counted = |node: &Node, k: &str, vals: &[f64], n: usize, names: &str| -> Result<()> {
        if vals.len() == n {
            Ok(())
        } else {
            Err(cx.at(
                node,
                &key(k),
                format!("{} values, expected {n} for {names}", vals.len()),
            ))
        }
    };
    let intr_count = |n: usize, names: &str| counted(intr_node, "intrinsics", &intr, n, names);
    let dnode = dist_node.unwrap_or(cam);
    let dist_count = |n: usize, names: &str| counted(dnode, "distortion_coeffs", &dist, n, names);
    let pinhole = |d: Vec<f64>| -> Result<LensParams> {
        intr_count(4, "pinhole [fu fv pu pv]")?;
        Ok(LensParams::Radtan(
            lens_struct!(Radtan, (width, height, intr[0], intr[1], intr[2], intr[3]), {
                skew: 0.0,
                dist: d,
            }),
        ))
    };
    match (model, dist_model) {
        ("pinhole", "radtan") => {
            dist_count(4, "radtan [k1 k2 p1 p2]")?;
            pinhole(dist.clone())
        }
        ("pinhole", "none") => {
            dist_count(0, "none")?;
            pinhole(vec![0.0; 4])
        }
        ("pinhole", "equidistant") => {
            intr_count(4, "pinhole [fu fv pu pv]")?;
            dist_count(4, "equidistant [k1 k2 k3 k4]")?;
            Ok(LensParams::Kb4(
                lens_struct!(Kb4, (width, height, intr[0], intr[1], intr[2], intr[3]), {
                    k: [dist[0], dist[1], dist[2], dist[3]],
                }),
            ))
        }
        ("pinhole", "fov") => {
            intr_count(4, "pinhole [fu fv pu pv]")?;
            dist_count(1, "fov [w]")?;
            Ok(LensParams::Fov(
                lens_struct!(Fov, (width, height, intr[0], intr[1], intr[2], intr[3]), {
                    w: dist[0],
                }),
            ))
        }
        ("omni", "radtan" | "none") => {
            intr_count(5, "omni [xi fu fv pu pv]")?;
            let d = if dist_model == "radtan" {
                dist_count(4, "radtan [k1 k2 p1 p2]")?;
                [dist[0], dist[1], dist[2], dist[3]]
            } else {
                dist_count(0, "none")?;
                [0.0; 4]
            };
            Ok(LensParams::Mei(
                lens_struct!(Mei, (width, height, intr[1], intr[2], intr[3], intr[4]), {
                    skew: 0.0,
                    xi: intr[0],
                    dist: d,
                }),
            ))
        }
        ("ds", "none") => {
            intr_count(6, "ds [xi alpha fu fv pu pv]")?;
            dist_count(0, "none")?;
            Ok(LensParams::Ds(
                lens_struct!(DoubleSphere, (width, height, intr[2], intr[3], intr[4], intr[5]), {
                    xi: intr[0],
                    alpha: intr[1],
                }),
            ))
        }
        ("eucm", "none") => {
            intr_count(6, "eucm [alpha beta fu fv pu pv]")?;
            dist_count(0, "none")?;
            Ok(LensParams::Eucm(
                lens_struct!(Eucm, (width, height, intr[2], intr[3], intr[4], intr[5]), {
                    alpha: intr[0],
                    beta: intr[1],
                }),
            ))
        }
        _ => Err(cx.at(
            model_node,
            &key("camera_model"),
            format!(
                "{:?} with distortion_model {:?} is not a Kalibr camera (allowed: pinhole with \
                 radtan, equidistant, fov or none; omni with radtan or none; ds or eucm with none)",
                crate::error::clip(model),
                crate::error::clip(dist_model)
            ),
        )),
    }
}

/// Appends the camchain entry `name` of a radtan (k1 k2 p1 p2), kb4, fov, mei, ds or eucm
/// camera (no skew: Kalibr has none), with its `T_cn_cnm1` when given.
pub(crate) fn write_camera(
    s: &mut String,
    name: &str,
    params: &LensParams,
    t_cn_cnm1: Option<&[[f64; 4]; 4]>,
) -> Result<()> {
    use super::write::{no_skew, num_list, radtan_first, Format};
    use crate::camera::ModelKind;
    use std::fmt::Write as _;
    let (model, intr, dist_model, dist, (w, h)) = match params {
        LensParams::Radtan(l) => {
            no_skew(l.skew, Format::Kalibr, ModelKind::Radtan)?;
            let d = radtan_first(
                l,
                4,
                Format::Kalibr,
                "Kalibr's radtan holds k1 k2 p1 p2 only",
            )?;
            let i = vec![l.fx, l.fy, l.cx, l.cy];
            ("pinhole", i, "radtan", d, (l.width, l.height))
        }
        LensParams::Kb4(l) => {
            let i = vec![l.fx, l.fy, l.cx, l.cy];
            (
                "pinhole",
                i,
                "equidistant",
                l.k.to_vec(),
                (l.width, l.height),
            )
        }
        LensParams::Fov(l) => {
            let i = vec![l.fx, l.fy, l.cx, l.cy];
            ("pinhole", i, "fov", vec![l.w], (l.width, l.height))
        }
        LensParams::Mei(l) => {
            no_skew(l.skew, Format::Kalibr, ModelKind::Mei)?;
            let i = vec![l.xi, l.fx, l.fy, l.cx, l.cy];
            ("omni", i, "radtan", l.dist.to_vec(), (l.width, l.height))
        }
        LensParams::Ds(l) => {
            let i = vec![l.xi, l.alpha, l.fx, l.fy, l.cx, l.cy];
            ("ds", i, "none", vec![], (l.width, l.height))
        }
        LensParams::Eucm(l) => {
            let i = vec![l.alpha, l.beta, l.fx, l.fy, l.cx, l.cy];
            ("eucm", i, "none", vec![], (l.width, l.height))
        }
        other => {
            let m = super::kind(other);
            return Err(crate::Error::spec(format!(
                "the kalibr format cannot hold a {m} camera; formats that can: {}",
                super::write::holding_list(m, None)
            )));
        }
    };
    let _ = writeln!(s, "{name}:");
    if let Some(t) = t_cn_cnm1 {
        let _ = writeln!(s, "  T_cn_cnm1:");
        for row in t {
            let _ = writeln!(s, "  - [{}]", num_list(row));
        }
    }
    let _ = writeln!(s, "  camera_model: {model}");
    let _ = writeln!(s, "  intrinsics: [{}]", num_list(&intr));
    let _ = writeln!(s, "  distortion_model: {dist_model}");
    let _ = writeln!(s, "  distortion_coeffs: [{}]", num_list(&dist));
    let _ = writeln!(s, "  resolution: [{w}, {h}]");
    let _ = writeln!(s, "  rostopic: /{name}/image_raw");
    Ok(())
}

/// One camera of a camchain ([`read_chain`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ChainCamera {
    /// Its name, `camN`.
    pub name: String,
    /// Its calibration (not validated: [`crate::Camera::new`] does).
    pub params: LensParams,
    /// `T_cn_cnm1`, row-major: points from the previous camera's frame to this one's (OpenCV
    /// axes); `None` where the file has none (always for cam0).
    pub t_cn_cnm1: Option<[[f64; 4]; 4]>,
    /// `T_cam_imu` (or the inverse of `T_imu_cam`), row-major, where the file has one.
    pub t_cam_imu: Option<[[f64; 4]; 4]>,
}

/// The cameras of a camchain, `cam0`, `cam1`, ... in order (numbered from 0 without a gap,
/// as `T_cn_cnm1` needs); `name` names the text in errors.
pub fn read_chain(text: &str, name: &str) -> Result<Vec<ChainCamera>> {
    let cx = Ctx { name };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let doc = super::tree::from_yaml(text, &cx)?;
    if !looks_like(&doc.root) {
        return Err(cx.err(
            None,
            "not a Kalibr camchain (no top-level camN mapping with a camera_model)",
        ));
    }
    let mut numbers: Vec<usize> = Vec::new();
    for (k, _) in doc.root.map().unwrap_or_default() {
        if is_cam_name(k) {
            let n = k[3..].parse::<usize>().map_err(|_| {
                cx.err(
                    None,
                    format!("{:?}: camera number out of range", crate::error::clip(k)),
                )
            })?;
            if format!("cam{n}") != *k {
                return Err(cx.err(
                    None,
                    format!("{k}: write camera numbers without leading zeros"),
                ));
            }
            numbers.push(n);
        }
    }
    numbers.sort_unstable();
    if let Some((i, n)) = numbers.iter().enumerate().find(|(i, n)| *i != **n) {
        return Err(cx.err(
            None,
            format!(
                "the cameras are not cam0, cam1, ... in a row (cam{i} is missing, cam{n} is there): T_cn_cnm1 chains consecutive cameras"
            ),
        ));
    }
    let mut out = Vec::with_capacity(numbers.len());
    for n in numbers {
        let cam_name = format!("cam{n}");
        let sel = Select {
            camera: Some(cam_name.clone()),
            model: None,
        };
        let params = from_tree(&doc.root, &cx, &sel)?;
        let cam = doc.root.get(&cam_name).expect("listed above");
        let t_cn_cnm1 = match cam.get("T_cn_cnm1") {
            Some(node) => Some(matrix4(node, &format!("{cam_name}.T_cn_cnm1"), &cx)?),
            None => None,
        };
        let t_cam_imu = match (cam.get("T_cam_imu"), cam.get("T_imu_cam")) {
            (Some(node), _) => Some(matrix4(node, &format!("{cam_name}.T_cam_imu"), &cx)?),
            (None, Some(node)) => {
                let key = format!("{cam_name}.T_imu_cam");
                let m = matrix4(node, &key, &cx)?;
                Some(se3_rows(&se3(&m, node, &key, &cx)?.inverse()))
            }
            (None, None) => None,
        };
        out.push(ChainCamera {
            name: cam_name,
            params,
            t_cn_cnm1,
            t_cam_imu,
        });
    }
    Ok(out)
}

/// A 4x4 matrix given as four rows of four numbers.
fn matrix4(node: &Node, key: &str, cx: &Ctx) -> Result<[[f64; 4]; 4]> {
    let rows = node.seq().filter(|r| r.len() == 4).ok_or_else(|| {
        cx.at(
            node,
            key,
            format!("expected 4 rows of 4 numbers, found {}", node.describe()),
        )
    })?;
    let mut m = [[0.0; 4]; 4];
    for (i, (dst, row)) in m.iter_mut().zip(rows).enumerate() {
        let vals = cx.nums(row, &format!("{key}[{i}]"))?;
        if vals.len() != 4 {
            return Err(cx.at(
                row,
                &format!("{key}[{i}]"),
                format!("{} values, expected 4", vals.len()),
            ));
        }
        dst.copy_from_slice(&vals);
    }
    Ok(m)
}

/// The rigid motion of a row-major 4x4 matrix (a rotation and a last row 0 0 0 1).
fn se3(m: &[[f64; 4]; 4], node: &Node, key: &str, cx: &Ctx) -> Result<crate::lie::SE3> {
    let cols = |j: usize| glam::DVec4::new(m[0][j], m[1][j], m[2][j], m[3][j]);
    let mat = glam::DMat4::from_cols(cols(0), cols(1), cols(2), cols(3));
    crate::lie::SE3::from_matrix(mat)
        .map_err(|e| cx.at(node, key, format!("not a rigid motion: {e}")))
}

/// The row-major 4x4 matrix of a rigid motion.
fn se3_rows(t: &crate::lie::SE3) -> [[f64; 4]; 4] {
    let m = t.matrix();
    let mut out = [[0.0; 4]; 4];
    for (i, row) in out.iter_mut().enumerate() {
        *row = m.row(i).to_array();
    }
    out
}

/// The frame a camchain's rig is in.
fn vehicle_to_cam0(cam0_pose: Option<&crate::lie::CameraPose>) -> crate::lie::CameraPose {
    use crate::lie::{CameraPose, SE3};
    match cam0_pose {
        Some(p) => *p,
        // cam0's forward-left-up axes: the vehicle frame looks where cam0 looks.
        None => CameraPose::from_camera_to_vehicle(SE3::identity())
            .with_camera_axes(crate::view::ocam_from_flu()),
    }
}

/// Each camera's vehicle -> camera motion in OpenCV axes (P_C = T P_V), from cam0's pose
/// and the chain: T_cn_cnm1 where every camera past cam0 has one, else T_cam_imu where every
/// camera has one.
fn chain_poses(
    chain: &[ChainCamera],
    cam0_pose: Option<&crate::lie::CameraPose>,
    name: &str,
) -> Result<Vec<crate::lie::SE3>> {
    use crate::lie::{opencv_from_ocam, SE3};
    let cx = Ctx { name };
    let v_to_c0 = SE3::new(opencv_from_ocam(), glam::DVec3::ZERO)
        * vehicle_to_cam0(cam0_pose).vehicle_to_camera();
    let dummy = Node {
        line: None,
        val: super::tree::Val::Scalar(String::new()),
    };
    let by_chain = chain.iter().skip(1).all(|c| c.t_cn_cnm1.is_some());
    let by_imu = chain.iter().all(|c| c.t_cam_imu.is_some());
    let mut out: Vec<SE3> = Vec::with_capacity(chain.len());
    if by_chain {
        for c in chain {
            let t = match (&c.t_cn_cnm1, out.last()) {
                (Some(m), Some(prev)) => {
                    se3(m, &dummy, &format!("{}.T_cn_cnm1", c.name), &cx)? * *prev
                }
                _ => v_to_c0,
            };
            out.push(t);
        }
    } else if by_imu {
        let imu = |c: &ChainCamera| {
            se3(
                c.t_cam_imu.as_ref().expect("checked"),
                &dummy,
                &format!("{}.T_cam_imu", c.name),
                &cx,
            )
        };
        let c0_imu = imu(&chain[0])?;
        for c in chain {
            // T_cn_c0 = T_cn_imu T_c0_imu^-1.
            out.push(imu(c)? * c0_imu.inverse() * v_to_c0);
        }
    } else {
        let missing = chain
            .iter()
            .skip(1)
            .find(|c| c.t_cn_cnm1.is_none())
            .map_or("cam1", |c| c.name.as_str());
        return Err(cx.err(
            None,
            format!("{missing}.T_cn_cnm1 is missing (and not every camera has T_cam_imu): the cameras' poses are unknown"),
        ));
    }
    Ok(out)
}

/// The rig of a Kalibr camchain of N cameras (`name` names the text in errors): each
/// camera's pose chains the `T_cn_cnm1` (or, where those are missing, the cameras'
/// `T_cam_imu`) from cam0, whose pose is `cam0_pose` (vehicle -> camera, OCamCalib camera
/// axes, as [`crate::rig::RigCamera::pose`]) or by default cam0's own forward-left-up frame
/// (x along its optical axis, y to the left of its image, z up its image: the vehicle frame
/// looks where cam0 looks). The cameras are named `cam0`, `cam1`, ...
pub fn rig_from_camchain(
    text: &str,
    name: &str,
    cam0_pose: Option<&crate::lie::CameraPose>,
) -> Result<crate::rig::Rig> {
    use crate::lie::{ocam_from_opencv, CameraPose, SE3};
    let chain = read_chain(text, name)?;
    let poses = chain_poses(&chain, cam0_pose, name)?;
    let cx = Ctx { name };
    let mut cameras = Vec::with_capacity(chain.len());
    for (c, t) in chain.into_iter().zip(poses) {
        let model =
            crate::Camera::new(c.params).map_err(|e| cx.err(None, format!("{}: {e}", c.name)))?;
        let pose =
            CameraPose::from_vehicle_to_camera(SE3::new(ocam_from_opencv(), glam::DVec3::ZERO) * t);
        cameras.push(crate::rig::RigCamera::new(c.name, model, pose)?);
    }
    Ok(crate::rig::Rig {
        cameras,
        birdseye: None,
        surround: None,
        blend: crate::rig::BlendOptions::default(),
    })
}

/// The rig file (TOML, [`crate::io::rig_toml`]) of a Kalibr camchain: one `[[camera]]` per
/// `camN` whose `calib` is `calib_path` (the camchain itself, as the rig file will name it:
/// relative to the rig file's folder) with `camera = "camN"`, and its pose as
/// `vehicle_to_camera` in OpenCV axes (a 4x4 `matrix`), chained as [`rig_from_camchain`]
/// chains it.
pub fn rig_toml_from_camchain(
    text: &str,
    name: &str,
    calib_path: &str,
    cam0_pose: Option<&crate::lie::CameraPose>,
) -> Result<String> {
    use std::fmt::Write as _;
    let chain = read_chain(text, name)?;
    let poses = chain_poses(&chain, cam0_pose, name)?;
    let cx = Ctx { name };
    let mut s = String::from(
        "# A rig from a Kalibr camchain: each camera's pose chains T_cn_cnm1 from cam0.\n",
    );
    let quoted = toml_string(calib_path);
    for (c, t) in chain.iter().zip(poses) {
        // Every camera must be one omniwarp can use.
        crate::Camera::new(c.params.clone())
            .map_err(|e| cx.err(None, format!("{}: {e}", c.name)))?;
        let _ = writeln!(
            s,
            "\n[[camera]]\nname = \"{}\"\ncalib = {quoted}\ncamera = \"{}\"",
            c.name, c.name
        );
        let _ = writeln!(
            s,
            "[camera.vehicle_to_camera]\naxes = \"opencv\"\nmatrix = ["
        );
        for row in se3_rows(&t) {
            let _ = writeln!(s, "    [{}],", super::write::num_list(&row));
        }
        s.push_str("]\n");
    }
    Ok(s)
}

/// A TOML basic string.
fn toml_string(v: &str) -> String {
    let mut s = String::from("\"");
    for ch in v.chars() {
        match ch {
            '"' => s.push_str("\\\""),
            '\\' => s.push_str("\\\\"),
            c if c.is_control() => {
                let _ = std::fmt::Write::write_fmt(&mut s, format_args!("\\u{:04X}", c as u32));
            }
            c => s.push(c),
        }
    }
    s.push('"');
    s
}

/// The Kalibr camchain of a rig: its cameras as `cam0`, `cam1`, ... in the rig's order, each
/// past the first with `T_cn_cnm1` from the consecutive poses (OpenCV axes). The vehicle
/// frame is not in a camchain: [`rig_from_camchain`] of the result with cam0's pose gives the
/// rig's poses back.
pub fn camchain_from_rig(rig: &crate::rig::Rig) -> Result<String> {
    use crate::lie::{opencv_from_ocam, SE3};
    if rig.cameras.is_empty() {
        return Err(crate::Error::param("rig", "no cameras"));
    }
    let mut s = String::new();
    let mut prev: Option<SE3> = None;
    for (i, c) in rig.cameras.iter().enumerate() {
        let t = SE3::new(opencv_from_ocam(), glam::DVec3::ZERO) * c.pose.vehicle_to_camera();
        let rel = prev.map(|p| se3_rows(&(t * p.inverse())));
        write_camera(&mut s, &format!("cam{i}"), &c.model.params(), rel.as_ref())
            .map_err(|e| crate::Error::spec(format!("rig camera {} ({}): {e}", i, c.name)))?;
        prev = Some(t);
    }
    Ok(s)
}
