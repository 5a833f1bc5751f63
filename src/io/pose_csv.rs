//! The pose path CSV (keyframes of the virtual camera's orientation or pose); the format is
//! described in [`crate::view::path`]. Every error is an [`Error::PosePath`] naming the
//! file and, where the problem is on one line, the line.

use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::error::{Error, Result};
use crate::lie::SE3;
use crate::view::path::{Keyframe, PosePath};
use crate::view::{ocam_from_flu, rotation_from_rotvec, rotation_from_ypr};

/// Largest pose path file read, in bytes (a keyframe is a line of tens of bytes).
pub const MAX_FILE_BYTES: u64 = 16 << 20;

/// The CSV column sets, as their header lines.
const HEADER_YPR: &str = "t,yaw,pitch,roll";
/// Rotation vector keyframes.
const HEADER_ROTVEC: &str = "t,rx,ry,rz";
/// SE3 keyframes.
const HEADER_SE3: &str = "t,rx,ry,rz,tx,ty,tz";

/// Reads a keyframes CSV (at most [`MAX_FILE_BYTES`], UTF-8).
pub fn read(path: impl AsRef<Path>) -> Result<PosePath> {
    let path = path.as_ref();
    let text = super::read_text(path, MAX_FILE_BYTES).map_err(|e| match e {
        // As before: the OS error names the file once.
        super::TextFileError::Io(error) => Error::Io {
            path: path.to_path_buf(),
            error,
        },
        other => Error::PosePath {
            path: path.to_path_buf(),
            line: None,
            msg: other.message("pose path"),
        },
    })?;
    parse_str(&text, path)
}

/// Parses a keyframes CSV; `path` names the source in errors (`file:line: ...`).
pub fn parse_str(text: &str, path: impl AsRef<Path>) -> Result<PosePath> {
    // A UTF-8 byte order mark (spreadsheets write one) is not part of the header.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let path: PathBuf = path.as_ref().to_path_buf();
    let err = |line: Option<usize>, msg: String| Error::PosePath {
        path: path.clone(),
        line,
        msg,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (hline, header) = lines
        .next()
        .ok_or_else(|| err(None, "empty: expected a header line and keyframes".into()))?;
    let header: String = header
        .split(',')
        .map(str::trim)
        .collect::<Vec<_>>()
        .join(",");
    let columns = match header.to_ascii_lowercase().as_str() {
        HEADER_YPR | HEADER_ROTVEC => 4,
        HEADER_SE3 => 7,
        _ => {
            return Err(err(
                Some(hline),
                format!(
                    "header {header:?}: expected {HEADER_YPR:?} (degrees), {HEADER_ROTVEC:?} \
                     (rotation vector, radians) or {HEADER_SE3:?} (SE3 pose)"
                ),
            ))
        }
    };
    let ypr = header.eq_ignore_ascii_case(HEADER_YPR);
    let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
    for (n, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != columns {
            return Err(err(
                Some(n),
                format!("{} fields, expected {columns} ({header})", fields.len()),
            ));
        }
        let mut vals = Vec::with_capacity(columns);
        for (f, name) in fields.iter().zip(header.split(',')) {
            match f.parse::<f64>() {
                Ok(v) if v.is_finite() => vals.push(v),
                _ => {
                    return Err(err(
                        Some(n),
                        format!("{name} = {f:?} is not a finite number"),
                    ))
                }
            }
        }
        if let Some(&(pn, ref prev)) = rows.last() {
            if vals[0] <= prev[0] {
                return Err(err(
                    Some(n),
                    format!(
                        "time {} s is not after line {pn}'s {} s (times must strictly \
                         increase)",
                        vals[0], prev[0]
                    ),
                ));
            }
        }
        rows.push((n, vals));
    }
    if rows.is_empty() {
        return Err(err(Some(hline), "a header but no keyframes".into()));
    }
    let flu = ocam_from_flu();
    match columns {
        4 => PosePath::from_rotations(
            rows.iter()
                .map(|(_, v)| Keyframe {
                    t: v[0],
                    value: if ypr {
                        rotation_from_ypr(v[1].to_radians(), v[2].to_radians(), v[3].to_radians())
                    } else {
                        rotation_from_rotvec(DVec3::new(v[1], v[2], v[3]))
                    },
                })
                .collect(),
        ),
        _ => PosePath::from_poses(
            rows.iter()
                .map(|(_, v)| Keyframe {
                    t: v[0],
                    value: SE3::new(
                        rotation_from_rotvec(DVec3::new(v[1], v[2], v[3])),
                        flu.act(DVec3::new(v[4], v[5], v[6])),
                    ),
                })
                .collect(),
        ),
    }
}
