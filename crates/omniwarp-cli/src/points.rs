//! `cam2world` and `world2cam`: CSV points on stdin, CSV points on stdout.

use std::io::{BufWriter, Write};

use clap::Args;
use glam::{DVec2, DVec3};
use omniwarp::camera::Axes;
use omniwarp::io::points_csv;
use omniwarp::{EngineChoice, Projection};

use crate::calib::{projection_for, CalibArgs, METHOD_HELP};
use crate::warp::choice;

/// The help of the points commands' `--backend`.
const POINTS_BACKEND_HELP: &str = "Where the points are computed: cpu (f64, bit for bit the \
     toolbox; the default), native (the same f64 on the CPU), gpu (the f32 WGSL kernels: about \
     1e-4 px / 1e-7 rad), auto (a hardware GPU when there is one, else the CPU)";

/// `--axes`: the points' axes and the pixels' order.
#[derive(Debug, Args)]
pub struct AxesArg {
    /// ocamcalib: pixels `row,col`, rays with x down the rows, y along the columns, optical
    /// axis -z (the toolbox's); opencv: pixels `u,v` (u = column, v = row), points with x
    /// right, y down, z forward (OpenCV's, Kalibr's, basalt's).
    #[arg(long, value_parser = choice::<Axes>(), default_value_t)]
    axes: Axes,
}

/// Arguments of `omniwarp cam2world`.
#[derive(Debug, Args)]
pub struct Cam2worldArgs {
    #[command(flatten)]
    calib: CalibArgs,
    #[command(flatten)]
    axes: AxesArg,
    #[arg(long, help = POINTS_BACKEND_HELP, value_parser = choice::<EngineChoice>(), default_value = "cpu")]
    backend: EngineChoice,
}

/// Arguments of `omniwarp world2cam`.
#[derive(Debug, Args)]
pub struct World2camArgs {
    #[command(flatten)]
    calib: CalibArgs,
    #[command(flatten)]
    axes: AxesArg,
    #[arg(long, help = METHOD_HELP, value_parser = choice::<Projection>())]
    method: Option<Projection>,
    #[arg(long, help = POINTS_BACKEND_HELP, value_parser = choice::<EngineChoice>(), default_value = "cpu")]
    backend: EngineChoice,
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
    let engine = crate::open_backend(a.backend)?;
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
    let engine = crate::open_backend(a.backend)?;
    let pixels = engine.world2cam_in(&model, &rays, projection, a.axes.axes)?;
    write_out(|out| points_csv::write_pairs(out, &pixels))
}
