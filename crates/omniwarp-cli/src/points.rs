//! `cam2world` and `world2cam`: CSV points on stdin, CSV points on stdout.

use std::io::{BufWriter, Write};
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use glam::{DVec2, DVec3};
use omniwarp::io::points_csv::number as num;
use omniwarp::Projection;

/// Where the points commands compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum PointsBackend {
    /// f64 on the CPU, bit for bit the toolbox (the default).
    #[default]
    Cpu,
    /// f32 WGSL kernels on the GPU (about 1e-4 px / 1e-7 rad).
    Gpu,
    /// The GPU when there is one, else the CPU.
    Auto,
}

impl PointsBackend {
    /// The GPU context to use, `None` for the f64 CPU (auto also takes the CPU where the only
    /// GPU is a software one).
    fn open(self) -> anyhow::Result<omniwarp::Engine> {
        crate::open_backend(match self {
            PointsBackend::Cpu => crate::BackendArg::Cpu,
            PointsBackend::Gpu => crate::BackendArg::Gpu,
            PointsBackend::Auto => crate::BackendArg::Auto,
        })
    }
}

/// Arguments of `omniwarp cam2world`.
#[derive(Debug, Args)]
pub struct Cam2worldArgs {
    /// The OCamCalib calibration file (calib_results.txt).
    #[arg(long, value_name = "FILE")]
    calib: PathBuf,
    /// cpu: f64, the toolbox's formula; gpu: the f32 kernel.
    #[arg(long, value_enum, default_value_t)]
    backend: PointsBackend,
}

/// Arguments of `omniwarp world2cam`.
#[derive(Debug, Args)]
pub struct World2camArgs {
    /// The OCamCalib calibration file (calib_results.txt).
    #[arg(long, value_name = "FILE")]
    calib: PathBuf,
    /// invpol: the toolbox's formula; exact: the exact inverse (`nan,nan` where the lens cannot see).
    #[arg(long, value_parser = crate::warp::choice(&Projection::ALL, Projection::name), default_value_t)]
    method: Projection,
    /// cpu: f64, the toolbox's formula; gpu: the f32 kernel.
    #[arg(long, value_enum, default_value_t)]
    backend: PointsBackend,
}

/// Every point on stdin ([`omniwarp::io::points_csv::read`]).
fn read_points<const N: usize>(columns: &str) -> anyhow::Result<Vec<[f64; N]>> {
    let stdin = std::io::stdin().lock();
    Ok(omniwarp::io::points_csv::read(stdin, "<stdin>", columns)?)
}

fn write_lines(lines: impl Iterator<Item = String>) -> anyhow::Result<()> {
    let mut out = BufWriter::new(std::io::stdout().lock());
    for l in lines {
        writeln!(out, "{l}")?;
    }
    out.flush()?;
    Ok(())
}

pub fn cam2world(a: Cam2worldArgs) -> anyhow::Result<()> {
    let model = omniwarp::io::read_camera(&a.calib)?;
    let points = read_points::<2>("row,col")?;
    let px: Vec<DVec2> = points.iter().map(|&[r, c]| DVec2::new(r, c)).collect();
    let rays: Vec<Option<DVec3>> = a.backend.open()?.cam2world(&model, &px)?;
    write_lines(rays.iter().map(|r| match r {
        Some(r) => format!("{},{},{}", num(r.x), num(r.y), num(r.z)),
        None => "nan,nan,nan".into(),
    }))
}

pub fn world2cam(a: World2camArgs) -> anyhow::Result<()> {
    let model = omniwarp::io::read_camera(&a.calib)?;
    let rays: Vec<DVec3> = read_points::<3>("X,Y,Z")?
        .into_iter()
        .map(DVec3::from_array)
        .collect();
    let projection = a.method;
    let pixels: Vec<Option<DVec2>> = a.backend.open()?.world2cam(&model, &rays, projection)?;
    write_lines(pixels.iter().map(|px| match px {
        Some(px) => format!("{},{}", num(px.x), num(px.y)),
        None => "nan,nan".into(),
    }))
}
