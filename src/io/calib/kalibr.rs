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
