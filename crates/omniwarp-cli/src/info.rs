//! `omniwarp info`: what a calibration holds and how well its inverse polynomial works.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use omniwarp::camera::RoundTripError;

/// Arguments of `omniwarp info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    #[command(flatten)]
    calib: crate::calib::CalibArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Also draw the lens curve and the invpol error against the exact inverse into this PNG.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
}

/// Everything `info` reports, computed once for both output forms.
pub use omniwarp::report::CalibrationReport as Report;
use omniwarp::report::ROUND_TRIP_PIXEL_BUDGET;

/// The report as `info` prints it without `--json`.
pub fn write_text(r: &Report, out: &mut impl Write, file: &str) -> std::io::Result<()> {
    let m = &r.model;
    let rt = |e: &RoundTripError| {
        format!(
            "max {:.3e} px at (row {}, col {}), RMS {:.3e} px over {} pixels{}",
            e.max_px,
            e.worst.0,
            e.worst.1,
            e.rms_px,
            e.count,
            if e.failures > 0 {
                format!(", {} unmapped", e.failures)
            } else {
                String::new()
            }
        )
    };
    writeln!(out, "calibration      {file}")?;
    writeln!(
        out,
        "image size       {}x{} (width x height)",
        m.width(),
        m.height()
    )?;
    match m.ocam() {
        Some(o) => {
            writeln!(out, "centre           row {}, col {}", o.xc, o.yc)?;
            writeln!(out, "affine           c {}, d {}, e {}", o.c, o.d, o.e)?;
            writeln!(
                out,
                "ss               {} coefficients, a0 = {}",
                o.ss.len(),
                o.ss[0]
            )?;
            writeln!(out, "invpol           {} coefficients", o.invpol.len())?;
        }
        None => {
            writeln!(out, "model            {}", m.kind())?;
            let params: Vec<String> = m
                .named_params()
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect();
            writeln!(out, "parameters       {}", params.join(", "))?;
            let c = m.centre();
            writeln!(out, "centre           row {}, col {}", c.x, c.y)?;
        }
    }
    writeln!(
        out,
        "field of view    {:.2}° horizontal, {:.2}° vertical, {:.2}° diagonal; \
         largest off-axis angle {:.2}°",
        r.fov.horizontal_deg, r.fov.vertical_deg, r.fov.diagonal_deg, r.fov.max_off_axis_deg
    )?;
    if let Some(invpol) = &r.invpol {
        writeln!(out, "invpol round trip {}", rt(invpol))?;
    }
    writeln!(out, "exact round trip  {}", rt(&r.exact))?;
    if r.stride > 1 {
        writeln!(
            out,
            "                 (sampled: every {}th row and column, {} pixels, as the image has \
             more than {ROUND_TRIP_PIXEL_BUDGET})",
            r.stride, r.exact.count
        )?;
    }
    for (name, v) in &r.fits {
        match v.as_ref().and_then(|v| v.pinhole_intrinsics()) {
            Some(k) => writeln!(
                out,
                "K --fit {name:11} fx = fy = {:.3}, cx {}, cy {} ({}x{} forward perspective, {:.1}° across)",
                k.fx,
                k.cx,
                k.cy,
                m.width(),
                m.height(),
                k.hfov(m.width()).to_degrees()
            )?,
            None => writeln!(out, "K --fit {name:11} none (the lens does not see forward)")?,
        }
    }
    Ok(())
}

pub fn run(a: InfoArgs) -> anyhow::Result<()> {
    if let Some(path) = &a.plot {
        omniwarp::io::outputs::check_outputs(
            &[(path, "--plot")],
            &[(a.calib.path(), "calibration")],
        )?;
    }
    let model = a.calib.load()?;
    let report = Report::new(model);
    let file = a.calib.path().display().to_string();
    // The plot first: a bad plot path fails before anything is printed.
    if let Some(path) = &a.plot {
        crate::plot::write(&report, &file, path)?;
    }
    let mut out = std::io::stdout().lock();
    if a.json {
        serde_json::to_writer_pretty(&mut out, &report.to_json(&file))?;
        writeln!(out)?;
    } else {
        write_text(&report, &mut out, &file)?;
        if let Some(path) = &a.plot {
            writeln!(out, "plot             {}", path.display())?;
        }
    }
    Ok(())
}
