//! COLMAP's `cameras.txt`: one camera a line, `CAMERA_ID MODEL WIDTH HEIGHT PARAMS...`, `#`
//! comments. COLMAP puts pixel centres at +0.5 (the top-left pixel's centre is (0.5, 0.5)), so
//! 0.5 is subtracted from cx and cy. The models and what they become:
//!
//! | MODEL | PARAMS | model |
//! |---|---|---|
//! | `SIMPLE_PINHOLE` | f cx cy | radtan, zero coefficients |
//! | `PINHOLE` | fx fy cx cy | radtan, zero coefficients |
//! | `SIMPLE_RADIAL` | f cx cy k | radtan [k 0 0 0] |
//! | `RADIAL` | f cx cy k1 k2 | radtan [k1 k2 0 0] |
//! | `OPENCV` | fx fy cx cy k1 k2 p1 p2 | radtan |
//! | `FULL_OPENCV` | fx fy cx cy k1 k2 p1 p2 k3 k4 k5 k6 | radtan (8) |
//! | `OPENCV_FISHEYE` | fx fy cx cy k1 k2 k3 k4 | kb4 |
//! | `FOV` | fx fy cx cy omega | fov |
//! | `SIMPLE_RADIAL_FISHEYE` | f cx cy k | kb4 [k 0 0 0] |
//! | `RADIAL_FISHEYE` | f cx cy k1 k2 | kb4 [k1 k2 0 0] |
//!
//! `THIN_PRISM_FISHEYE` is refused: its p1 p2 sx1 sy1 terms are in none of omniwarp's models.

use super::{Ctx, Select};
use crate::camera::{Fov, Kb4, LensParams, Radtan};
use crate::error::Result;

/// The models read, as an error lists them.
const MODELS: &str = "SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, FULL_OPENCV, \
                      OPENCV_FISHEYE, FOV, SIMPLE_RADIAL_FISHEYE or RADIAL_FISHEYE";

/// Whether the first data line is a COLMAP camera: an integer, an upper-case model name.
pub(crate) fn looks_like(first: &str) -> bool {
    let mut t = first.split_whitespace();
    t.next().is_some_and(|id| id.parse::<u64>().is_ok())
        && t.next().is_some_and(|m| {
            m.starts_with(|c: char| c.is_ascii_uppercase())
                && m.bytes()
                    .all(|b| b.is_ascii_uppercase() || b.is_ascii_digit() || b == b'_')
        })
}

/// Reads the selected camera (its CAMERA_ID; default the first line's).
pub(crate) fn parse(text: &str, cx: &Ctx, sel: &Select) -> Result<LensParams> {
    let want: Option<u64> = match &sel.camera {
        None => None,
        Some(c) => Some(c.trim().parse().map_err(|_| {
            cx.err(
                None,
                format!(
                    "--camera {:?}: a COLMAP camera is named by its CAMERA_ID (an integer)",
                    crate::error::clip(c)
                ),
            )
        })?),
    };
    let mut ids: Vec<u64> = Vec::new();
    let mut chosen: Option<(usize, Vec<&str>)> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let l = raw.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let toks: Vec<&str> = l.split_whitespace().collect();
        if toks.len() < 4 {
            return Err(cx.err(
                Some(line),
                format!(
                    "{} fields, expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS...",
                    toks.len()
                ),
            ));
        }
        let id: u64 = toks[0].parse().map_err(|_| {
            cx.err(
                Some(line),
                format!(
                    "CAMERA_ID: expected an integer, found {}",
                    super::show(toks[0])
                ),
            )
        })?;
        if ids.contains(&id) {
            return Err(cx.err(Some(line), format!("CAMERA_ID {id} appears twice")));
        }
        ids.push(id);
        if chosen.is_none() && want.is_none_or(|w| w == id) {
            chosen = Some((line, toks));
        }
        if ids.len() > 100_000 {
            return Err(cx.err(Some(line), "more than 100000 cameras"));
        }
    }
    let Some((line, toks)) = chosen else {
        let have: Vec<String> = ids.iter().map(u64::to_string).collect();
        return Err(match want {
            Some(w) => cx.err(
                None,
                format!(
                    "no camera with CAMERA_ID {w} (the file has {}; pick one with --camera)",
                    super::listing(&have)
                ),
            ),
            None => cx.err(
                None,
                "no camera lines (CAMERA_ID MODEL WIDTH HEIGHT PARAMS...)",
            ),
        });
    };
    camera(&toks, line, cx)
}

/// One camera line's parameters.
fn camera(toks: &[&str], line: usize, cx: &Ctx) -> Result<LensParams> {
    let model = toks[1];
    let side = |i: usize, what: &str| -> Result<u32> {
        match toks[i].parse::<i64>() {
            Ok(v) if (1..=i64::from(crate::camera::ocam::MAX_IMAGE_SIDE)).contains(&v) => {
                Ok(v as u32)
            }
            _ => Err(cx.err(
                Some(line),
                format!(
                    "{what}: expected an integer from 1 to {}, found {}",
                    crate::camera::ocam::MAX_IMAGE_SIDE,
                    super::show(toks[i])
                ),
            )),
        }
    };
    let width = side(2, "WIDTH")?;
    let height = side(3, "HEIGHT")?;
    let names: &[&str] = match model {
        "SIMPLE_PINHOLE" => &["f", "cx", "cy"],
        "PINHOLE" => &["fx", "fy", "cx", "cy"],
        "SIMPLE_RADIAL" | "SIMPLE_RADIAL_FISHEYE" => &["f", "cx", "cy", "k"],
        "RADIAL" | "RADIAL_FISHEYE" => &["f", "cx", "cy", "k1", "k2"],
        "OPENCV" => &["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"],
        "FULL_OPENCV" => &[
            "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6",
        ],
        "OPENCV_FISHEYE" => &["fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"],
        "FOV" => &["fx", "fy", "cx", "cy", "omega"],
        "THIN_PRISM_FISHEYE" => {
            return Err(cx.err(
                Some(line),
                "THIN_PRISM_FISHEYE is not supported: its p1 p2 sx1 sy1 terms do not map onto \
                 kb4 (OPENCV_FISHEYE) or any other model omniwarp has",
            ))
        }
        other => {
            return Err(cx.err(
                Some(line),
                format!(
                    "unknown COLMAP model {}; understood: {MODELS}",
                    super::show(other)
                ),
            ))
        }
    };
    let params = &toks[4..];
    if params.len() != names.len() {
        return Err(cx.err(
            Some(line),
            format!(
                "{model}: {} parameters, expected {} ({})",
                params.len(),
                names.len(),
                names.join(" ")
            ),
        ));
    }
    let p = params
        .iter()
        .zip(names)
        .map(|(t, n)| {
            super::parse_number(t).ok_or_else(|| {
                cx.err(
                    Some(line),
                    format!(
                        "{model} {n}: expected a finite number, found {}",
                        super::show(t)
                    ),
                )
            })
        })
        .collect::<Result<Vec<f64>>>()?;
    // (fx, fy, cx, cy) in OpenCV's pixel convention, then the rest.
    let (fx, fy, cx0, cy0, rest) = if names[0] == "f" {
        (p[0], p[0], p[1] - 0.5, p[2] - 0.5, &p[3..])
    } else {
        (p[0], p[1], p[2] - 0.5, p[3] - 0.5, &p[4..])
    };
    let radtan = |dist: Vec<f64>| {
        LensParams::Radtan(Radtan {
            width,
            height,
            fx,
            fy,
            cx: cx0,
            cy: cy0,
            skew: 0.0,
            dist,
        })
    };
    let kb4 = |k: [f64; 4]| {
        LensParams::Kb4(Kb4 {
            width,
            height,
            fx,
            fy,
            cx: cx0,
            cy: cy0,
            k,
        })
    };
    Ok(match model {
        "SIMPLE_PINHOLE" | "PINHOLE" => radtan(vec![0.0; 4]),
        "SIMPLE_RADIAL" => radtan(vec![rest[0], 0.0, 0.0, 0.0]),
        "RADIAL" => radtan(vec![rest[0], rest[1], 0.0, 0.0]),
        "OPENCV" | "FULL_OPENCV" => radtan(rest.to_vec()),
        "OPENCV_FISHEYE" => kb4([rest[0], rest[1], rest[2], rest[3]]),
        "SIMPLE_RADIAL_FISHEYE" => kb4([rest[0], 0.0, 0.0, 0.0]),
        "RADIAL_FISHEYE" => kb4([rest[0], rest[1], 0.0, 0.0]),
        _ => LensParams::Fov(Fov {
            width,
            height,
            fx,
            fy,
            cx: cx0,
            cy: cy0,
            w: rest[0],
        }),
    })
}

/// The `cameras.txt` of one camera (CAMERA_ID 1, COLMAP's header comments): radtan as
/// `OPENCV` (k1 k2 p1 p2) or `FULL_OPENCV` (k1..k6), kb4 as `OPENCV_FISHEYE`, fov as `FOV`;
/// cx and cy moved by +0.5 to COLMAP's pixel convention. No skew.
pub(crate) fn to_text(params: &LensParams) -> Result<String> {
    use super::write::{no_skew, num, radtan_first, Format};
    let (w, h, fx, fy, cx, cy, model, rest) = match params {
        LensParams::Radtan(l) => {
            no_skew(l.skew, Format::Colmap, crate::camera::ModelKind::Radtan)?;
            let (model, d) = if l.dist.iter().skip(4).all(|v| *v == 0.0) {
                ("OPENCV", radtan_first(l, 4, Format::Colmap, "")?)
            } else {
                (
                    "FULL_OPENCV",
                    radtan_first(
                        l,
                        8,
                        Format::Colmap,
                        "COLMAP's FULL_OPENCV holds k1 k2 p1 p2 k3 k4 k5 k6 only",
                    )?,
                )
            };
            (l.width, l.height, l.fx, l.fy, l.cx, l.cy, model, d)
        }
        LensParams::Kb4(l) => (
            l.width,
            l.height,
            l.fx,
            l.fy,
            l.cx,
            l.cy,
            "OPENCV_FISHEYE",
            l.k.to_vec(),
        ),
        LensParams::Fov(l) => (l.width, l.height, l.fx, l.fy, l.cx, l.cy, "FOV", vec![l.w]),
        other => {
            let m = super::kind(other);
            return Err(crate::Error::spec(format!(
                "the colmap format cannot hold a {m} camera; formats that can: {}",
                super::write::holding_list(m, None)
            )));
        }
    };
    let mut vals = vec![fx, fy, cx + 0.5, cy + 0.5];
    vals.extend(rest);
    let vals: Vec<String> = vals.into_iter().map(num).collect();
    Ok(format!(
        "# Camera list with one line of data per camera:\n\
         #   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n\
         # Number of cameras: 1\n\
         1 {model} {w} {h} {}\n",
        vals.join(" ")
    ))
}
