//! `cam2world` and `world2cam`: CSV points on stdin, CSV points on stdout.

use std::io::{BufRead, BufWriter, Write};
use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use glam::DVec3;

/// Arguments of `omniwarp cam2world`.
#[derive(Debug, Args)]
pub struct Cam2worldArgs {
    /// The OCamCalib calibration file (calib_results.txt).
    #[arg(long, value_name = "FILE")]
    calib: PathBuf,
}

/// How `world2cam` maps rays to pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum Method {
    /// The toolbox's inverse polynomial (bit for bit its `world2cam`).
    #[default]
    Invpol,
    /// The exact inverse of cam2world (root of ss(rho) = tan(theta) rho).
    Exact,
}

/// Arguments of `omniwarp world2cam`.
#[derive(Debug, Args)]
pub struct World2camArgs {
    /// The OCamCalib calibration file (calib_results.txt).
    #[arg(long, value_name = "FILE")]
    calib: PathBuf,
    /// invpol: the toolbox's formula; exact: the exact inverse (`nan,nan` where the lens cannot see).
    #[arg(long, value_enum, default_value_t)]
    method: Method,
}

/// Formats an f64 in its shortest round-trip form (`nan` for NaN).
fn num(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else {
        format!("{v:?}")
    }
}

/// Parses one CSV line of `N` finite numbers; `None` if any field is not a number.
fn fields<const N: usize>(line: &str) -> Option<Result<[f64; N], String>> {
    let parts: Vec<&str> = line.split(',').map(str::trim).collect();
    let mut out = [0.0; N];
    let mut numbers = 0;
    for (i, p) in parts.iter().enumerate() {
        let v: f64 = p.parse().ok()?;
        if !v.is_finite() {
            return Some(Err(format!("{p:?} is not a finite number")));
        }
        if i < N {
            out[i] = v;
        }
        numbers += 1;
    }
    if numbers != N {
        return Some(Err(format!(
            "expected {N} comma-separated numbers, found {numbers}"
        )));
    }
    Some(Ok(out))
}

/// Reads stdin line by line, mapping each line of `N` numbers through `f`.
fn stream<const N: usize>(
    columns: &str,
    mut f: impl FnMut([f64; N]) -> String,
) -> anyhow::Result<()> {
    let stdin = std::io::stdin().lock();
    let mut out = BufWriter::new(std::io::stdout().lock());
    for (i, line) in stdin.lines().enumerate() {
        let line_no = i + 1;
        let line = line.with_context(|| format!("<stdin>:{line_no}: cannot read"))?;
        let text = line.trim();
        match fields::<N>(text) {
            Some(Ok(v)) => writeln!(out, "{}", f(v))?,
            Some(Err(msg)) => bail!("<stdin>:{line_no}: {msg} ({columns})"),
            None if line_no == 1 => {} // a header
            None => bail!("<stdin>:{line_no}: expected {columns}, found {text:?}"),
        }
    }
    out.flush()?;
    Ok(())
}

pub fn cam2world(a: Cam2worldArgs) -> anyhow::Result<()> {
    let model = omniwarp::io::ocamcalib::read(&a.calib)?;
    stream::<2>("row,col", |[row, col]| {
        let r = model.cam2world(row, col);
        format!("{},{},{}", num(r.x), num(r.y), num(r.z))
    })
}

pub fn world2cam(a: World2camArgs) -> anyhow::Result<()> {
    let model = omniwarp::io::ocamcalib::read(&a.calib)?;
    let exact = model.exact_inverse();
    stream::<3>("X,Y,Z", |[x, y, z]| {
        let p = DVec3::new(x, y, z);
        let px = match a.method {
            Method::Invpol => Some(model.world2cam(p)),
            Method::Exact => exact.world2cam(p),
        };
        match px {
            Some(px) => format!("{},{}", num(px.x), num(px.y)),
            None => "nan,nan".into(),
        }
    })
}
