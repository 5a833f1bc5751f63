//! `omniwarp info`: what a calibration holds and how well its inverse polynomial works.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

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
        omniwarp_pictures::plot::write(&report, &file, path).map_err(|e| match e {
            omniwarp_pictures::Error::Library(e) => anyhow::Error::from(e),
            other => anyhow::anyhow!("--plot: {other}"),
        })?;
    }
    let mut out = std::io::stdout().lock();
    if a.json {
        serde_json::to_writer_pretty(&mut out, &report.to_json(&file))?;
        writeln!(out)?;
    } else {
        report.write_text(&mut out, &file)?;
        if let Some(path) = &a.plot {
            writeln!(out, "plot             {}", path.display())?;
        }
    }
    Ok(())
}
