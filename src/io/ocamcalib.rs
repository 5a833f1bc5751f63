//! Reading and writing OCamCalib `calib_results.txt` files.
//!
//! The file holds five data lines (ss, invpol, centre, affine, size), each after a `#` comment.
//! Comments and blank lines are skipped by content, never by counting lines; lines may end with
//! spaces or `\r`; exponents may have three digits; anything after the five data lines (some
//! exports append a pinhole K) is ignored. Every malformed file is an [`Error::Calib`] naming the
//! file, the line and what was expected.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::camera::ocam::{OcamCoeffs, OcamModel, MAX_COEFFS, MAX_IMAGE_SIDE};
use crate::error::{Error, Result};

/// Largest calibration file read, in bytes (real ones are under 2 KiB).
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// Reads and validates a calibration file.
pub fn read(path: impl AsRef<Path>) -> Result<OcamModel> {
    let path = path.as_ref();
    let calib_err = |msg: String| Error::Calib {
        path: path.to_path_buf(),
        line: None,
        msg,
    };
    let text = super::read_text(path, MAX_FILE_BYTES)
        .map_err(|e| calib_err(e.message("calibration file")))?;
    parse_str(&text, path)
}

/// Parses calibration text; `source` names it in errors (a path, or e.g. `"<stdin>"`).
pub fn parse_str(text: &str, source: impl AsRef<Path>) -> Result<OcamModel> {
    let source = source.as_ref().to_path_buf();
    if text.len() as u64 > MAX_FILE_BYTES {
        return Err(Error::Calib {
            path: source,
            line: None,
            msg: format!("{} bytes is too large for a calibration file", text.len()),
        });
    }
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut data = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let mut next = |what: &str| {
        data.next().ok_or_else(|| Error::Calib {
            path: source.clone(),
            line: None,
            msg: format!("file ends before the {what} line"),
        })
    };
    // Each line is parsed as soon as it is found, so errors come in file order.
    let p = LineParser { source: &source };
    let ss_line = next("ss (direct polynomial)")?;
    let ss = p.counted(ss_line, "ss")?;
    let invpol_line = next("invpol (inverse polynomial)")?;
    let invpol = p.counted(invpol_line, "invpol")?;
    let centre_line = next("centre (row col)")?;
    let [xc, yc] = p.fixed::<2>(centre_line, "centre (row col)")?;
    let affine_line = next("affine (c d e)")?;
    let [c, d, e] = p.fixed::<3>(affine_line, "affine parameters (c d e)")?;
    let size_line = next("image size (height width)")?;
    let [height, width] = p.fixed_int::<2>(size_line, "image size (height width)")?;

    let coeffs = OcamCoeffs {
        ss,
        invpol,
        xc,
        yc,
        c,
        d,
        e,
        height,
        width,
    };
    // Map validation failures back to the line that holds the offending value.
    OcamModel::new(coeffs).map_err(|err| {
        let msg = match &err {
            Error::InvalidParameter { what, msg } => format!("{what}: {msg}"),
            other => other.to_string(),
        };
        let line = match &err {
            Error::InvalidParameter { what: "ss", .. } => ss_line.0,
            Error::InvalidParameter { what: "invpol", .. } => invpol_line.0,
            Error::InvalidParameter {
                what: "affine" | "c" | "d" | "e",
                ..
            } => affine_line.0,
            Error::InvalidParameter {
                what: "height" | "width",
                ..
            } => size_line.0,
            _ => centre_line.0,
        };
        Error::Calib {
            path: source.clone(),
            line: Some(line),
            msg,
        }
    })
}

struct LineParser<'a> {
    source: &'a PathBuf,
}

impl LineParser<'_> {
    fn err(&self, line: usize, msg: String) -> Error {
        Error::Calib {
            path: self.source.clone(),
            line: Some(line),
            msg,
        }
    }

    fn number(&self, line: usize, what: &str, tok: &str) -> Result<f64> {
        // Rust's parser also takes "inf", "nan" and "infinity": not numbers in a calibration.
        let v: f64 = tok
            .parse()
            .map_err(|_| self.err(line, format!("{what}: expected a number, found {tok:?}")))?;
        if !v.is_finite() {
            return Err(self.err(line, format!("{what}: {tok:?} is not a finite number")));
        }
        Ok(v)
    }

    /// A count N followed by exactly N numbers.
    fn counted(&self, (line, text): (usize, &str), what: &str) -> Result<Vec<f64>> {
        let mut toks = text.split_whitespace();
        let count_tok = toks.next().unwrap_or_default();
        let count: usize = count_tok.parse().map_err(|_| {
            self.err(
                line,
                format!("{what}: expected the coefficient count (an integer), found {count_tok:?}"),
            )
        })?;
        if count == 0 || count > MAX_COEFFS {
            return Err(self.err(
                line,
                format!("{what}: count {count} is out of range (expected 1 to {MAX_COEFFS})"),
            ));
        }
        let vals = toks
            .map(|t| self.number(line, what, t))
            .collect::<Result<Vec<_>>>()?;
        if vals.len() != count {
            return Err(self.err(
                line,
                format!(
                    "{what}: the count says {count} coefficients, the line has {}",
                    vals.len()
                ),
            ));
        }
        Ok(vals)
    }

    /// Exactly N numbers.
    fn fixed<const N: usize>(&self, (line, text): (usize, &str), what: &str) -> Result<[f64; N]> {
        let vals = text
            .split_whitespace()
            .map(|t| self.number(line, what, t))
            .collect::<Result<Vec<_>>>()?;
        vals.try_into().map_err(|v: Vec<f64>| {
            self.err(
                line,
                format!("{what}: expected {N} numbers, found {}", v.len()),
            )
        })
    }

    /// Exactly N positive integers (image sizes).
    fn fixed_int<const N: usize>(
        &self,
        (line, text): (usize, &str),
        what: &str,
    ) -> Result<[u32; N]> {
        let toks: Vec<&str> = text.split_whitespace().collect();
        if toks.len() != N {
            return Err(self.err(
                line,
                format!("{what}: expected {N} integers, found {} values", toks.len()),
            ));
        }
        let mut out = [0u32; N];
        for (o, t) in out.iter_mut().zip(toks) {
            let v: i64 = t
                .parse()
                .map_err(|_| self.err(line, format!("{what}: expected an integer, found {t:?}")))?;
            if v <= 0 || v > MAX_IMAGE_SIDE as i64 {
                return Err(self.err(
                    line,
                    format!("{what}: {v} is out of range (expected 1 to {MAX_IMAGE_SIDE})"),
                ));
            }
            *o = v as u32;
        }
        Ok(out)
    }
}

/// Formats a model as `calib_results.txt` text with full precision (shortest round-trip form),
/// so that [`parse_str`] of the result gives back exactly the same model. Takes the plain
/// coefficients (an [`OcamModel`] derefs to them), valid or not: parsing validates.
pub fn to_string(model: &OcamCoeffs) -> String {
    let mut s = String::new();
    let list = |s: &mut String, p: &[f64], sci: bool| {
        let _ = write!(s, "{}", p.len());
        for v in p {
            let _ = if sci {
                write!(s, " {}", toolbox_exp(*v))
            } else {
                write!(s, " {v:?}")
            };
        }
        s.push_str("\n\n");
    };
    s.push_str("#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). These are used by cam2world\n\n");
    list(&mut s, &model.ss, true);
    s.push_str("#polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). These are used by world2cam\n\n");
    list(&mut s, &model.invpol, false);
    s.push_str("#center: \"row\" and \"column\", starting from 0 (C convention)\n\n");
    let _ = write!(s, "{:?} {:?}\n\n", model.xc, model.yc);
    s.push_str("#affine parameters \"c\", \"d\", \"e\"\n\n");
    let _ = write!(s, "{:?} {:?} {:?}\n\n", model.c, model.d, model.e);
    s.push_str("#image size: \"height\" and \"width\"\n\n");
    let _ = writeln!(s, "{} {}", model.height, model.width);
    s
}

/// `v` as the toolbox's `%e` spells it (a signed exponent of at least two digits,
/// `-4.714441e+02`), with the shortest mantissa that reads back as exactly `v`.
fn toolbox_exp(v: f64) -> String {
    let s = format!("{v:e}");
    match s.split_once('e').map(|(m, e)| (m, e.parse::<i32>())) {
        Some((mant, Ok(exp))) => {
            let sign = if exp < 0 { '-' } else { '+' };
            format!("{mant}e{sign}{:02}", exp.unsigned_abs())
        }
        _ => s,
    }
}

/// Writes a model to a file atomically (a temporary file in the same folder, then a rename),
/// so that an existing file is never left half-written.
pub fn write(model: &OcamModel, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    // No `validate()` here any more: an `OcamModel` has passed it when it was built.
    crate::io::atomic_write(path, |mut f| {
        use std::io::Write;
        f.write_all(to_string(model).as_bytes())
    })
}
