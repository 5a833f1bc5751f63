//! `cam2world` and `world2cam`: CSV points on stdin, CSV points on stdout.

use std::io::{BufWriter, Write};

use clap::{Args, ValueEnum};
use glam::{DVec2, DVec3};
use omniwarp::camera::Axes;
use omniwarp::io::points_csv;
use omniwarp::Projection;

use crate::calib::{projection_for, CalibArgs, METHOD_HELP};
use crate::warp::choice;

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

/// `--axes`: the points' axes and the pixels' order.
#[derive(Debug, Args)]
pub struct AxesArg {
    /// ocamcalib: pixels `row,col`, rays with x down the rows, y along the columns, optical
    /// axis -z (the toolbox's); opencv: pixels `u,v` (u = column, v = row), points with x
    /// right, y down, z forward (OpenCV's, Kalibr's, basalt's).
    #[arg(long, value_parser = choice(&Axes::ALL, Axes::name), default_value_t)]
    axes: Axes,
}

/// Arguments of `omniwarp cam2world`.
#[derive(Debug, Args)]
pub struct Cam2worldArgs {
    #[command(flatten)]
    calib: CalibArgs,
    #[command(flatten)]
    axes: AxesArg,
    /// cpu: f64, the toolbox's formula; gpu: the f32 kernel.
    #[arg(long, value_enum, default_value_t)]
    backend: PointsBackend,
}

/// Arguments of `omniwarp world2cam`.
#[derive(Debug, Args)]
pub struct World2camArgs {
    #[command(flatten)]
    calib: CalibArgs,
    #[command(flatten)]
    axes: AxesArg,
    #[arg(long, help = METHOD_HELP, value_parser = choice(&Projection::ALL, Projection::name))]
    method: Option<Projection>,
    /// cpu: f64, the toolbox's formula; gpu: the f32 kernel.
    #[arg(long, value_enum, default_value_t)]
    backend: PointsBackend,
}

/// Every point on stdin ([`omniwarp::io::points_csv::read`]).
fn read_points<const N: usize>(columns: &str) -> anyhow::Result<Vec<[f64; N]>> {
    let stdin = std::io::stdin().lock();
    Ok(points_csv::read(stdin, "<stdin>", columns)?)
}

/// Writes `f`'s lines to stdout, buffered.
fn write_out(
    f: impl FnOnce(&mut BufWriter<std::io::StdoutLock>) -> std::io::Result<()>,
) -> anyhow::Result<()> {
    let mut out = BufWriter::new(std::io::stdout().lock());
    f(&mut out)?;
    out.flush()?;
    Ok(())
}

pub fn cam2world(a: Cam2worldArgs) -> anyhow::Result<()> {
    let model = a.calib.load()?;
    let points = read_points::<2>(a.axes.axes.pixel_columns())?;
    let px: Vec<DVec2> = points.iter().map(|&[r, c]| DVec2::new(r, c)).collect();
    let engine = a.backend.open()?;
    let rays = engine.cam2world_in(&model, &px, a.axes.axes)?;
    write_out(|out| points_csv::write_triples(out, &rays))
}

pub fn world2cam(a: World2camArgs) -> anyhow::Result<()> {
    let model = a.calib.load()?;
    let projection = projection_for(a.method, &model, "the calibration")?;
    let rays: Vec<DVec3> = read_points::<3>("X,Y,Z")?
        .into_iter()
        .map(DVec3::from_array)
        .collect();
    let engine = a.backend.open()?;
    let pixels = engine.world2cam_in(&model, &rays, projection, a.axes.axes)?;
    write_out(|out| points_csv::write_pairs(out, &pixels))
}
