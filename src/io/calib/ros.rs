//! ROS camera_info YAML (camera_calibration_parsers): `image_width`, `image_height`,
//! `camera_matrix` and `distortion_coefficients` as `{rows, cols, data}` (row-major), and
//! `distortion_model`: `plumb_bob` (5: k1 k2 p1 p2 k3, the default when the key is missing),
//! `rational_polynomial` (8: k1 k2 p1 p2 k3 k4 k5 k6) -> radtan; `equidistant` (4: k1..k4) ->
//! kb4. `camera_name`, `rectification_matrix` and `projection_matrix` are not read.

use super::opencv::{camera_matrix, matrix};
use super::tree::Node;
use super::Ctx;
use crate::camera::{Kb4, LensParams, Radtan};
use crate::error::Result;

/// Whether the tree is a camera_info: `camera_matrix` with `data`, and a distortion key.
pub(crate) fn looks_like(root: &Node) -> bool {
    root.get("camera_matrix")
        .is_some_and(|k| k.get("data").is_some())
        && (root.get("distortion_model").is_some() || root.get("distortion_coefficients").is_some())
}

/// Reads a camera_info tree.
pub(crate) fn from_tree(root: &Node, cx: &Ctx) -> Result<LensParams> {
    let width = cx.side(cx.need(root, "", "image_width")?, "image_width")?;
    let height = cx.side(cx.need(root, "", "image_height")?, "image_height")?;
    let k_node = cx.need(root, "", "camera_matrix")?;
    let (rows, cols, k) = matrix(k_node, "camera_matrix", cx)?;
    if (rows, cols) != (3, 3) {
        return Err(cx.at(
            k_node,
            "camera_matrix",
            format!("expected rows: 3, cols: 3, found {rows}x{cols}"),
        ));
    }
    let (fx, skew, cx0, fy, cy0) = camera_matrix(&k, k_node, "camera_matrix", cx)?;
    let model = match root.get("distortion_model") {
        Some(n) => cx.text(n, "distortion_model")?,
        None => "plumb_bob",
    };
    let d_node = cx.need(root, "", "distortion_coefficients")?;
    let (_, _, d) = matrix(d_node, "distortion_coefficients", cx)?;
    let want = match model {
        "plumb_bob" => 5,
        "rational_polynomial" => 8,
        "equidistant" => 4,
        other => {
            let n = root.get("distortion_model").unwrap_or(root);
            return Err(cx.at(
                n,
                "distortion_model",
                format!(
                    "{:?} is not understood (expected plumb_bob, rational_polynomial or equidistant)",
                    crate::error::clip(other)
                ),
            ));
        }
    };
    if d.len() != want {
        return Err(cx.at(
            d_node,
            "distortion_coefficients",
            format!("{} values, expected {want} for {model}", d.len()),
        ));
    }
    if model == "equidistant" {
        if skew != 0.0 {
            return Err(cx.at(
                k_node,
                "camera_matrix",
                format!("skew K(0,1) = {skew}: the kb4 model (equidistant) has no skew"),
            ));
        }
        return Ok(LensParams::Kb4(Kb4 {
            width,
            height,
            fx,
            fy,
            cx: cx0,
            cy: cy0,
            k: [d[0], d[1], d[2], d[3]],
        }));
    }
    Ok(LensParams::Radtan(Radtan {
        width,
        height,
        fx,
        fy,
        cx: cx0,
        cy: cy0,
        skew,
        dist: d,
    }))
}

/// The camera_info YAML of a radtan (plumb_bob with 5 coefficients, rational_polynomial
/// with 8) or kb4 (equidistant) camera, as camera_calibration_parsers writes it: R the
/// identity and P = [K | 0].
pub(crate) fn to_yaml(params: &LensParams) -> Result<String> {
    use super::write::{num_list, radtan_first, Format};
    use std::fmt::Write as _;
    let (w, h, fx, skew, cx, fy, cy, model, d) = match params {
        LensParams::Radtan(l) => {
            let d = if l.dist.iter().skip(5).all(|v| *v == 0.0) {
                radtan_first(l, 5, Format::Ros, "")?
            } else {
                radtan_first(
                    l,
                    8,
                    Format::Ros,
                    "ROS's rational_polynomial holds k1 k2 p1 p2 k3 k4 k5 k6 only",
                )?
            };
            let model = if d.len() == 5 {
                "plumb_bob"
            } else {
                "rational_polynomial"
            };
            (l.width, l.height, l.fx, l.skew, l.cx, l.fy, l.cy, model, d)
        }
        LensParams::Kb4(l) => (
            l.width,
            l.height,
            l.fx,
            0.0,
            l.cx,
            l.fy,
            l.cy,
            "equidistant",
            l.k.to_vec(),
        ),
        other => {
            let m = super::kind(other);
            return Err(crate::Error::spec(format!(
                "the ros format cannot hold a {m} camera; formats that can: {}",
                super::write::holding_list(m, None)
            )));
        }
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "image_width: {w}\nimage_height: {h}\ncamera_name: camera"
    );
    let mat = |s: &mut String, key: &str, rows: usize, cols: usize, data: &[f64]| {
        let _ = writeln!(
            s,
            "{key}:\n  rows: {rows}\n  cols: {cols}\n  data: [{}]",
            num_list(data)
        );
    };
    mat(
        &mut s,
        "camera_matrix",
        3,
        3,
        &[fx, skew, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
    );
    let _ = writeln!(s, "distortion_model: {model}");
    mat(&mut s, "distortion_coefficients", 1, d.len(), &d);
    let eye = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    mat(&mut s, "rectification_matrix", 3, 3, &eye);
    let p = [fx, skew, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0];
    mat(&mut s, "projection_matrix", 3, 4, &p);
    Ok(s)
}
