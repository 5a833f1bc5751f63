//! OpenCV FileStorage (YAML or XML) as the calibration samples write it: the camera
//! calibration tutorial (`camera_matrix`, `distortion_coefficients`, `image_width`,
//! `image_height`, `fisheye_model`), its older capitalised keys (`Camera_Matrix`,
//! `Distortion_Coefficients`, `image_Width`), and the omnidir sample (`camera_matrix` or `K`,
//! `distortion_coefficients` or `D`, `xi`). Keys match case-insensitively.
//!
//! The model: `xi` -> mei (four coefficients k1 k2 p1 p2); `fisheye_model: 1` -> kb4 (k1..k4);
//! otherwise radtan with 4, 5, 8, 12 or 14 coefficients, except that a vector of four without
//! `fisheye_model` is refused unless [`Select::model`] says kb4 or radtan. K's skew K(0,1) is
//! kept for radtan and mei (kb4 has none: a non-zero skew is refused). Matrices are
//! `!!opencv-matrix` (`rows`, `cols`, `dt` `d` or `f`, `data` row-major; `f` values are rounded
//! to f32 as OpenCV stores them) or plain lists.

use super::tree::{Node, Val};
use super::{Ctx, Select};
use crate::camera::{Kb4, LensParams, Mei, ModelKind, Radtan};
use crate::error::Result;

/// Whether a YAML tree without OpenCV's marks is still an OpenCV file (it has a camera
/// matrix under one of OpenCV's names).
pub(crate) fn looks_like(root: &Node) -> bool {
    ["camera_matrix", "K"]
        .iter()
        .any(|k| !root.get_ci(k).is_empty())
}

/// The lengths of an OpenCV radtan vector.
const RADTAN_LENGTHS: [usize; 5] = [4, 5, 8, 12, 14];

/// Reads the calibration of an OpenCV FileStorage tree.
pub(crate) fn from_tree(root: &Node, cx: &Ctx, sel: &Select) -> Result<LensParams> {
    if root.map().is_none() {
        return Err(cx.at(root, "the file", "expected a mapping of keys"));
    }
    let find = |names: &[&str]| -> Result<Option<(String, &Node)>> {
        let mut found: Vec<(&str, &Node)> = Vec::new();
        for n in names {
            found.extend(root.get_ci(n));
        }
        match found.as_slice() {
            [] => Ok(None),
            [(k, v)] => Ok(Some((k.to_string(), *v))),
            [(a, _), (b, v), ..] => Err(cx.at(
                v,
                b,
                format!("{a} and {b} both given (keys match case-insensitively): keep one"),
            )),
        }
    };
    let need = |names: &[&str]| -> Result<(String, &Node)> {
        find(names)?.ok_or_else(|| {
            cx.err(
                root.line,
                format!(
                    "{} is missing (required; keys match case-insensitively)",
                    names.join(" or ")
                ),
            )
        })
    };
    let width_node = need(&["image_width"])?;
    let height_node = need(&["image_height"])?;
    let (kk, k_node) = need(&["camera_matrix", "K"])?;
    let (dk, d_node) = need(&["distortion_coefficients", "D"])?;
    let xi = find(&["xi"])?;
    let fisheye = find(&["fisheye_model"])?;

    let width = cx.side(width_node.1, &width_node.0)?;
    let height = cx.side(height_node.1, &height_node.0)?;
    let (rows, cols, k) = matrix(k_node, &kk, cx)?;
    // A plain list of nine values is K row by row.
    let flat9 = matches!(k_node.val, Val::Seq(_)) && k.len() == 9;
    if (rows, cols) != (3, 3) && !flat9 {
        return Err(cx.at(
            k_node,
            &kk,
            format!("expected a 3x3 matrix, found {rows}x{cols}"),
        ));
    }
    let (fx, skew, cx0, fy, cy0) = camera_matrix(&k, k_node, &kk, cx)?;
    let (rows, cols, d) = matrix(d_node, &dk, cx)?;
    if rows != 1 && cols != 1 {
        return Err(cx.at(
            d_node,
            &dk,
            format!("expected a vector (1xN or Nx1), found {rows}x{cols}"),
        ));
    }
    let fisheye = match &fisheye {
        None => None,
        Some((name, n)) => match n.scalar().map(str::trim) {
            Some("0") => Some(false),
            Some("1") => Some(true),
            _ => return Err(cx.at(n, name, format!("expected 0 or 1, found {}", n.describe()))),
        },
    };
    let four = |d: &[f64]| -> Result<[f64; 4]> {
        d.try_into().map_err(|_| {
            cx.at(
                d_node,
                &dk,
                format!(
                    "{} coefficients, expected 4 (k1 k2 p1 p2 / k1..k4)",
                    d.len()
                ),
            )
        })
    };

    if let Some((xk, xn)) = &xi {
        if fisheye == Some(true) {
            return Err(cx.at(
                xn,
                xk,
                "given with fisheye_model: 1 (xi is the omnidir model's, fisheye_model the fisheye one's): keep one",
            ));
        }
        let xi = match &xn.val {
            Val::Scalar(_) => cx.num(xn, xk)?,
            _ => match matrix(xn, xk, cx)? {
                (1, 1, v) => v[0],
                (r, c, _) => {
                    return Err(cx.at(xn, xk, format!("expected one number, found {r}x{c}")))
                }
            },
        };
        let dist = four(&d)?;
        return Ok(LensParams::Mei(Mei {
            width,
            height,
            fx,
            fy,
            cx: cx0,
            cy: cy0,
            skew,
            xi,
            dist,
        }));
    }
    let as_kb4 = match (fisheye, d.len()) {
        (Some(true), _) => true,
        (Some(false), _) => false,
        (None, 4) => match sel.model {
            Some(ModelKind::Kb4) => true,
            Some(ModelKind::Radtan) => false,
            Some(other) => {
                return Err(cx.at(
                    d_node,
                    &dk,
                    format!("4 coefficients, read as kb4 or radtan, not --calib-model {other}"),
                ))
            }
            None => {
                return Err(cx.at(
                    d_node,
                    &dk,
                    "4 coefficients are ambiguous: OpenCV fisheye (kb4: k1 k2 k3 k4) or \
                     pinhole radtan (k1 k2 p1 p2); add `fisheye_model: 1` (kb4) or \
                     `fisheye_model: 0` (radtan) to the file, or pass --calib-model kb4|radtan",
                ))
            }
        },
        (None, _) => false,
    };
    if as_kb4 {
        let k4 = four(&d)?;
        if skew != 0.0 {
            return Err(cx.at(
                k_node,
                &kk,
                format!("skew K(0,1) = {skew}: the kb4 model has no skew"),
            ));
        }
        return Ok(LensParams::Kb4(Kb4 {
            width,
            height,
            fx,
            fy,
            cx: cx0,
            cy: cy0,
            k: k4,
        }));
    }
    if !RADTAN_LENGTHS.contains(&d.len()) {
        return Err(cx.at(
            d_node,
            &dk,
            format!(
                "{} coefficients, expected 4, 5, 8, 12 or 14 (k1 k2 p1 p2 [k3 [k4 k5 k6 [s1..s4 [tx ty]]]])",
                d.len()
            ),
        ));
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

/// fx, skew, cx, fy, cy of a row-major 3x3 K `[fx s cx; 0 fy cy; 0 0 1]` (the zeros and the
/// one are checked).
pub(crate) fn camera_matrix(
    k: &[f64],
    node: &Node,
    key: &str,
    cx: &Ctx,
) -> Result<(f64, f64, f64, f64, f64)> {
    for (i, want) in [(3, 0.0), (6, 0.0), (7, 0.0), (8, 1.0)] {
        if k[i] != want {
            return Err(cx.at(
                node,
                key,
                format!(
                    "K({},{}) is {}, expected {want} (K = [fx s cx; 0 fy cy; 0 0 1])",
                    i / 3,
                    i % 3,
                    k[i]
                ),
            ));
        }
    }
    Ok((k[0], k[1], k[2], k[4], k[5]))
}

/// A matrix: (rows, cols, row-major values). An `opencv-matrix` mapping (`rows`, `cols`,
/// `dt`, `data`: a list, or XML's text of numbers), a ROS mapping (no `dt`), a flat list (a
/// column) or a list of rows.
pub(crate) fn matrix(node: &Node, key: &str, cx: &Ctx) -> Result<(usize, usize, Vec<f64>)> {
    let sub = |k: &str| -> Option<&Node> { node.get_ci(k).first().map(|(_, v)| *v) };
    match &node.val {
        Val::Map(_) => {
            let need = |k: &str| {
                sub(k).ok_or_else(|| {
                    cx.at(
                        node,
                        key,
                        format!("{k} is missing (expected rows, cols and data)"),
                    )
                })
            };
            let dim = |k: &str| -> Result<usize> {
                let n = need(k)?;
                let path = format!("{key}.{k}");
                match n.scalar().map(str::trim).map(str::parse::<usize>) {
                    Some(Ok(v)) if v <= 1024 => Ok(v),
                    _ => Err(cx.at(
                        n,
                        &path,
                        format!("expected an integer from 0 to 1024, found {}", n.describe()),
                    )),
                }
            };
            let rows = dim("rows")?;
            let cols = dim("cols")?;
            let f32s = match sub("dt") {
                None => false,
                Some(n) => match n.scalar().map(str::trim) {
                    Some("d") => false,
                    Some("f") => true,
                    _ => {
                        return Err(cx.at(
                            n,
                            &format!("{key}.dt"),
                            format!("expected d (f64) or f (f32), found {}", n.describe()),
                        ))
                    }
                },
            };
            let data_node = need("data")?;
            let path = format!("{key}.data");
            let mut data = match &data_node.val {
                Val::Scalar(s) => s
                    .split_whitespace()
                    .enumerate()
                    .map(|(i, t)| {
                        super::parse_number(t).ok_or_else(|| {
                            cx.at(
                                data_node,
                                &format!("{path}[{i}]"),
                                format!("expected a finite number, found {}", super::show(t)),
                            )
                        })
                    })
                    .collect::<Result<Vec<f64>>>()?,
                _ => cx.nums(data_node, &path)?,
            };
            if f32s {
                // OpenCV reads a text number as f64 and stores it into the f32 matrix.
                data.iter_mut().for_each(|v| *v = f64::from(*v as f32));
                if let Some(i) = data.iter().position(|v| !v.is_finite()) {
                    return Err(cx.at(
                        data_node,
                        &format!("{path}[{i}]"),
                        "out of the f32 range (dt: f)",
                    ));
                }
            }
            if data.len() != rows * cols {
                return Err(cx.at(
                    data_node,
                    &path,
                    format!(
                        "{} values, expected rows x cols = {rows}x{cols}",
                        data.len()
                    ),
                ));
            }
            Ok((rows, cols, data))
        }
        Val::Seq(items) if items.iter().all(|i| i.seq().is_some()) && !items.is_empty() => {
            let mut data = Vec::new();
            let mut cols = None;
            for (r, row) in items.iter().enumerate() {
                let vals = cx.nums(row, &format!("{key}[{r}]"))?;
                if *cols.get_or_insert(vals.len()) != vals.len() {
                    return Err(cx.at(row, &format!("{key}[{r}]"), "rows of different lengths"));
                }
                data.extend(vals);
            }
            Ok((items.len(), cols.unwrap_or(0), data))
        }
        Val::Seq(_) => {
            let data = cx.nums(node, key)?;
            Ok((data.len(), 1, data))
        }
        Val::Scalar(_) => Err(cx.at(
            node,
            key,
            format!("expected a matrix, found {}", node.describe()),
        )),
    }
}

/// One entry of a written FileStorage file.
enum Entry {
    /// An integer.
    Int(i64),
    /// A `rows` x `cols` f64 matrix, row-major.
    Mat(usize, usize, Vec<f64>),
}

/// The entries of a camera's FileStorage file, in the calibration sample's order.
fn entries(params: &LensParams) -> Result<Vec<(&'static str, Entry)>> {
    let k = |fx: f64, skew: f64, cx: f64, fy: f64, cy: f64| {
        Entry::Mat(3, 3, vec![fx, skew, cx, 0.0, fy, cy, 0.0, 0.0, 1.0])
    };
    let size = |w: u32, h: u32| {
        vec![
            ("image_width", Entry::Int(i64::from(w))),
            ("image_height", Entry::Int(i64::from(h))),
        ]
    };
    Ok(match params {
        LensParams::Radtan(l) => {
            let mut e = size(l.width, l.height);
            e.push(("fisheye_model", Entry::Int(0)));
            e.push(("camera_matrix", k(l.fx, l.skew, l.cx, l.fy, l.cy)));
            e.push((
                "distortion_coefficients",
                Entry::Mat(l.dist.len(), 1, l.dist.clone()),
            ));
            e
        }
        LensParams::Kb4(l) => {
            let mut e = size(l.width, l.height);
            e.push(("fisheye_model", Entry::Int(1)));
            e.push(("camera_matrix", k(l.fx, 0.0, l.cx, l.fy, l.cy)));
            e.push(("distortion_coefficients", Entry::Mat(4, 1, l.k.to_vec())));
            e
        }
        LensParams::Mei(l) => {
            let mut e = size(l.width, l.height);
            e.push(("camera_matrix", k(l.fx, l.skew, l.cx, l.fy, l.cy)));
            e.push(("distortion_coefficients", Entry::Mat(1, 4, l.dist.to_vec())));
            e.push(("xi", Entry::Mat(1, 1, vec![l.xi])));
            e
        }
        other => {
            let m = super::kind(other);
            return Err(crate::Error::spec(format!(
                "the opencv format cannot hold a {m} camera; formats that can: {}",
                super::write::holding_list(m, None)
            )));
        }
    })
}

/// The FileStorage YAML of a radtan, kb4 or mei camera, as `cv::FileStorage` writes it
/// (`%YAML:1.0`, `!!opencv-matrix`, `dt: d`), numbers in their shortest round-trip form.
pub(crate) fn to_yaml(params: &LensParams) -> Result<String> {
    use std::fmt::Write as _;
    let mut s = String::from("%YAML:1.0\n---\n");
    for (key, e) in entries(params)? {
        match e {
            Entry::Int(v) => {
                let _ = writeln!(s, "{key}: {v}");
            }
            Entry::Mat(rows, cols, data) => {
                let _ = write!(
                    s,
                    "{key}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n   data: [ {} ]\n",
                    super::write::num_list(&data)
                );
            }
        }
    }
    Ok(s)
}

/// The FileStorage XML of a radtan, kb4 or mei camera, as `cv::FileStorage` writes it.
pub(crate) fn to_xml(params: &LensParams) -> Result<String> {
    use std::fmt::Write as _;
    let mut s = String::from("<?xml version=\"1.0\"?>\n<opencv_storage>\n");
    for (key, e) in entries(params)? {
        match e {
            Entry::Int(v) => {
                let _ = writeln!(s, "<{key}>{v}</{key}>");
            }
            Entry::Mat(rows, cols, data) => {
                let data: Vec<String> = data.iter().map(|v| super::write::num(*v)).collect();
                let _ = write!(
                    s,
                    "<{key} type_id=\"opencv-matrix\">\n  <rows>{rows}</rows>\n  <cols>{cols}</cols>\n  <dt>d</dt>\n  <data>\n    {}</data></{key}>\n",
                    data.join(" ")
                );
            }
        }
    }
    s.push_str("</opencv_storage>\n");
    Ok(s)
}
