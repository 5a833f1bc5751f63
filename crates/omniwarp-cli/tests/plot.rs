//! `omniwarp info --plot`: the PNG is written (with and without `--json`), has the documented
//! size and real content, and a bad path is one `error:` line with exit 1 and no leftovers.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

type TestResult = Result<(), Box<dyn std::error::Error>>;

const BIN: &str = env!("CARGO_BIN_EXE_omniwarp");

/// The plot's size (`plot::WIDTH` x `plot::HEIGHT` in the CLI).
const SIZE: (u32, u32) = (1200, 1000);

fn calib() -> String {
    format!(
        "{}/assets/matsuren_0/calib_results.txt",
        concat!(env!("CARGO_MANIFEST_DIR"), "/../..")
    )
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("omniwarp-plot-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn info(args: &[&str]) -> std::io::Result<Output> {
    Command::new(BIN).arg("info").args(args).output()
}

/// RGB pixels of a PNG, checking its size.
fn pixels(path: &Path) -> Result<Vec<[u8; 3]>, Box<dyn std::error::Error>> {
    let img = omniwarp::io::image::read(path)?;
    assert_eq!((img.width, img.height), SIZE, "{}", path.display());
    assert_eq!(img.format, omniwarp::PixelFormat::Rgb8);
    Ok(img
        .data
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect())
}

#[test]
fn plot_is_written_and_not_blank() -> TestResult {
    let dir = tmp("ok");
    let png = dir.join("lens.png");
    let c = calib();
    let out = info(&["--calib", &c, "--plot", png.to_str().ok_or("path")?])?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && out.stderr.is_empty(), "{stderr}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("plot "));
    let px = pixels(&png)?;
    let white = px.iter().filter(|p| **p == [255, 255, 255]).count();
    let ink = px.len() - white;
    // Axes, grid, text and two curves: a few percent of the picture, far from all of it.
    assert!(
        ink > px.len() / 50 && ink < px.len() / 2,
        "{ink} of {} pixels are not white",
        px.len()
    );
    // The lens curve is blue, the invpol error red.
    let blue = px
        .iter()
        .filter(|p| p[2] > 200 && p[0] < 60 && p[1] < 60)
        .count();
    let red = px
        .iter()
        .filter(|p| p[0] > 200 && p[1] < 60 && p[2] < 60)
        .count();
    assert!(blue > 1000 && red > 1000, "{blue} blue, {red} red pixels");

    // With --json the plot is the same and stdout stays one JSON object.
    let png2 = dir.join("lens-json.png");
    let out = info(&[
        "--calib",
        &c,
        "--json",
        "--plot",
        png2.to_str().ok_or("path")?,
    ])?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    assert!(v["fov_deg"]["horizontal"].is_number(), "{v}");
    assert_eq!(pixels(&png2)?, px, "the plot does not depend on --json");
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}

#[test]
fn bad_plot_path_is_one_error_line() -> TestResult {
    let dir = tmp("bad");
    let c = calib();
    for (path, names) in [
        (dir.join("missing/lens.png"), "missing/lens.png"),
        (dir.join("lens.txt"), "lens.txt"),
    ] {
        let out = info(&["--calib", &c, "--plot", path.to_str().ok_or("path")?])?;
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert_eq!(err.lines().count(), 1, "{err:?}");
        assert!(err.starts_with("error: ") && err.contains(names), "{err:?}");
        assert!(out.stdout.is_empty(), "nothing printed before the failure");
    }
    let left: Vec<_> = std::fs::read_dir(&dir)?.collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
