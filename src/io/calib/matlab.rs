//! MATLAB's `fisheyeIntrinsics` (Computer Vision Toolbox) as `jsonencode(intrinsics)` writes
//! it: `{"MappingCoefficients": [a0, a2, a3, a4], "DistortionCenter": [cx, cy],
//! "StretchMatrix": [[c', d'], [e', 1]], "ImageSize": [rows, cols]}` (other keys ignored).
//!
//! It is Scaramuzza's model with z forward, u along the columns, 1-based pixels, no a1 and
//! a stretch matrix whose (2,2) entry is ignored (shared/models.md §2.6). As OCamCalib, with
//! s = 1/c' (c' > 0):
//!
//! - ss_k = -a_k s^(k-1) for k = 0, 2, 3, 4 and ss_1 = 0;
//! - c = 1/c', d = e'/c', e = d'/c';
//! - xc = cy - 1 (row, 0-based), yc = cx - 1 (column, 0-based);
//! - height, width = ImageSize.
//!
//! MATLAB has no inverse polynomial: the camera read gets one fitted
//! ([`crate::camera::OcamModel::fit_inverse_polynomial`], default options), and its exact
//! projection is MATLAB's (the smallest positive root). Written back, only an OCamCalib camera
//! with a1 = 0 and at most the powers 0, 2, 3, 4 has a MATLAB form.

use super::tree::Node;
use super::Ctx;
use crate::camera::ocam::{InvpolFitOptions, OcamCoeffs, OcamModel};
use crate::camera::LensParams;
use crate::error::{Error, Result};

/// Whether a JSON tree is a `fisheyeIntrinsics`: it has `MappingCoefficients`.
pub(crate) fn looks_like(root: &Node) -> bool {
    root.get("MappingCoefficients").is_some()
}

/// Reads a `fisheyeIntrinsics` tree into OCamCalib parameters (invpol fitted).
pub(crate) fn from_tree(root: &Node, cx: &Ctx) -> Result<LensParams> {
    let fixed = |key: &str, n: usize, what: &str| -> Result<Vec<f64>> {
        let node = cx.need(root, "", key)?;
        let v = cx.nums(node, key)?;
        if v.len() != n {
            return Err(cx.at(
                node,
                key,
                format!("{} values, expected {n} ({what})", v.len()),
            ));
        }
        Ok(v)
    };
    let a = fixed("MappingCoefficients", 4, "a0 a2 a3 a4")?;
    let centre = fixed("DistortionCenter", 2, "cx cy, 1-based")?;
    let s_node = cx.need(root, "", "StretchMatrix")?;
    let rows = s_node
        .seq()
        .filter(|r| r.len() == 2 && r.iter().all(|x| x.seq().is_some()))
        .ok_or_else(|| {
            cx.at(
                s_node,
                "StretchMatrix",
                format!(
                    "expected a 2x2 matrix [[c, d], [e, 1]], found {}",
                    s_node.describe()
                ),
            )
        })?;
    let r0 = cx.nums(&rows[0], "StretchMatrix[0]")?;
    let r1 = cx.nums(&rows[1], "StretchMatrix[1]")?;
    if r0.len() != 2 || r1.len() != 2 {
        return Err(cx.at(
            s_node,
            "StretchMatrix",
            "expected a 2x2 matrix [[c, d], [e, 1]]",
        ));
    }
    let size_node = cx.need(root, "", "ImageSize")?;
    let size = size_node.seq().filter(|s| s.len() == 2).ok_or_else(|| {
        cx.at(
            size_node,
            "ImageSize",
            format!("expected [rows, cols], found {}", size_node.describe()),
        )
    })?;
    let height = cx.side(&size[0], "ImageSize[0] (rows)")?;
    let width = cx.side(&size[1], "ImageSize[1] (cols)")?;
    let (c1, d1, e1) = (r0[0], r0[1], r1[0]);
    if c1 <= 0.0 {
        return Err(cx.at(
            s_node,
            "StretchMatrix",
            format!("S(1,1) = {c1}: expected > 0 (a stretch near 1)"),
        ));
    }
    if a[0] <= 0.0 {
        return Err(cx.at(
            cx.need(root, "", "MappingCoefficients")?,
            "MappingCoefficients",
            format!("a0 = {}: expected > 0 (MATLAB's z is forward)", a[0]),
        ));
    }
    let s = 1.0 / c1;
    let ss = vec![-a[0] * c1, 0.0, -a[1] * s, -a[2] * s * s, -a[3] * s * s * s];
    let coeffs = OcamCoeffs {
        ss,
        // A placeholder for the validation; the fit below replaces it.
        invpol: vec![0.0],
        xc: centre[1] - 1.0,
        yc: centre[0] - 1.0,
        c: s,
        d: e1 * s,
        e: d1 * s,
        height,
        width,
    };
    let bad = |e: Error| cx.err(None, format!("not a valid fisheye camera: {e}"));
    let model = OcamModel::new(coeffs).map_err(bad)?;
    let invpol = fit_invpol(&model).map_err(bad)?;
    let coeffs = OcamCoeffs {
        invpol,
        ..model.into_coeffs()
    };
    OcamModel::new(coeffs.clone()).map_err(bad)?;
    Ok(LensParams::Ocam(coeffs))
}

/// The longest image side the invpol fit runs on (its check visits every pixel): a larger
/// image is fitted at this size, with the error bound scaled down with it, and the fitted
/// polynomial scaled back (rho scales with the image, so invpol does exactly).
const FIT_SIDE: u32 = 1024;

/// The inverse polynomial of a MATLAB camera (it has none): the default fit's 1e-3 px.
fn fit_invpol(model: &OcamModel) -> Result<Vec<f64>> {
    let opts = InvpolFitOptions::default();
    let side = model.width.max(model.height);
    if side <= FIT_SIDE {
        return Ok(model.fit_inverse_polynomial(&opts)?.invpol);
    }
    let s = f64::from(FIT_SIDE) / f64::from(side);
    let small_side = |v: u32| ((f64::from(v) * s).round() as u32).max(1);
    let small = model.scaled(s, small_side(model.width), small_side(model.height))?;
    let fit = small.fit_inverse_polynomial(&InvpolFitOptions {
        max_error_px: opts.max_error_px * s,
        ..opts
    })?;
    Ok(fit.invpol.iter().map(|a| a / s).collect())
}

/// The `jsonencode(fisheyeIntrinsics)` JSON of an OCamCalib camera with a1 = 0 and no power
/// past 4 (MATLAB has neither); c > 0.
pub(crate) fn to_json(params: &LensParams) -> Result<String> {
    use super::write::num;
    let LensParams::Ocam(m) = params else {
        let k = super::kind(params);
        return Err(Error::spec(format!(
            "the matlab format cannot hold a {k} camera; formats that can: {}",
            super::write::holding_list(k, None)
        )));
    };
    let ss = |k: usize| m.ss.get(k).copied().unwrap_or(0.0);
    if ss(1) != 0.0 {
        return Err(Error::param(
            "ss",
            format!(
                "a1 = {}: MATLAB's fisheyeIntrinsics has no a1 term (write ocamcalib, or convert to an a1 = 0 fit)",
                num(ss(1))
            ),
        ));
    }
    if let Some((k, v)) = m.ss.iter().enumerate().skip(5).find(|(_, v)| **v != 0.0) {
        return Err(Error::param(
            "ss",
            format!(
                "a{k} = {}: MATLAB's fisheyeIntrinsics has the powers 0, 2, 3 and 4 only (write ocamcalib)",
                num(*v)
            ),
        ));
    }
    if m.c <= 0.0 {
        return Err(Error::param(
            "c",
            format!("{}: MATLAB's stretch S(1,1) = 1/c must be > 0", num(m.c)),
        ));
    }
    let c1 = 1.0 / m.c;
    // a_k = -ss_k c'^(k-1).
    let a = [
        -ss(0) / c1,
        -ss(2) * c1,
        -ss(3) * c1 * c1,
        -ss(4) * c1 * c1 * c1,
    ];
    let (d1, e1) = (m.e * c1, m.d * c1);
    Ok(format!(
        "{{\"MappingCoefficients\":[{},{},{},{}],\"DistortionCenter\":[{},{}],\
         \"StretchMatrix\":[[{},{}],[{},1.0]],\"ImageSize\":[{},{}]}}\n",
        num(a[0]),
        num(a[1]),
        num(a[2]),
        num(a[3]),
        num(m.yc + 1.0),
        num(m.xc + 1.0),
        num(c1),
        num(d1),
        num(e1),
        m.height,
        m.width
    ))
}
