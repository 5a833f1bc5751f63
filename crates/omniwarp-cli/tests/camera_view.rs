//! `--view camera --view-calib FILE`: the LUT into another camera model, its `--view-json`,
//! `--size` resampling, and the usage errors (exit 2).

mod common;

use std::path::PathBuf;

use common::cli::*;
use omniwarp::image::NO_SOURCE;
use omniwarp::{Projection, View};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// The contract of every engine: within 1e-3 px of the f64 reference.
const LUT_TOL_PX: f64 = 1e-3;

fn s(p: &std::path::Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// A small double-sphere calibration (Kalibr camchain).
fn target_calib() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("tests/fixtures/calib/small_kalibr_ds_160x120.yaml")
}

#[test]
fn lut_renders_into_the_target_camera() -> TestResult {
    let d = tmp("camera-view");
    let (out, json) = (d.join("lut.npy"), d.join("view.json"));
    let (c, t) = (calib(), target_calib());
    let r = run(
        &[
            "lut",
            "--calib",
            s(&c),
            "--view",
            "camera",
            "--view-calib",
            s(&t),
            "--yaw",
            "15",
            "--method",
            "exact",
            "--backend",
            "native",
            "--out",
            s(&out),
            "--view-json",
            s(&json),
        ],
        "",
    )?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    let lut = omniwarp::io::npy::read_lut(&out)?;
    let source = omniwarp::io::read_camera(&c)?;
    let target = omniwarp::io::read_camera(&t)?;
    assert_eq!((lut.width, lut.height), (target.width(), target.height()));
    let view = View::camera(target.clone())?.rotated(omniwarp::view::rotation_from_ypr(
        15f64.to_radians(),
        0.0,
        0.0,
    ));
    let want = omniwarp::reference::lut_f64(&source, &view, Projection::Exact)?;
    let (mut worst, mut n) = (0.0f64, 0u32);
    for y in 0..lut.height {
        for x in 0..lut.width {
            let g = lut.at(x, y);
            match want[(y * lut.width + x) as usize] {
                Some(p) => {
                    let e = (f64::from(g[0]) - p.x).hypot(f64::from(g[1]) - p.y);
                    worst = worst.max(e);
                    n += 1;
                }
                None => assert_eq!(g, [NO_SOURCE; 2], "pixel (x {x}, y {y})"),
            }
        }
    }
    println!("--view camera (ds 160x120): worst |CLI - f64| {worst:.3e} px over {n} pixels");
    assert!(
        n > 10_000 && worst < LUT_TOL_PX,
        "{n} pixels, worst {worst:e} px"
    );
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json)?)?;
    assert_eq!(v["kind"], "camera");
    assert_eq!(v["model"], target.kind().name());
    assert_eq!(
        (v["width"].as_u64(), v["height"].as_u64()),
        (Some(160), Some(120))
    );
    let xi = target
        .named_params()
        .into_iter()
        .find(|(n, _)| n == "xi")
        .ok_or("xi")?
        .1;
    assert_eq!(v["params"]["xi"].as_f64(), Some(xi));

    // --size resamples the target, keeping its aspect ratio.
    let r = run(
        &[
            "lut",
            "--calib",
            s(&c),
            "--view",
            "camera",
            "--view-calib",
            s(&t),
            "--size",
            "320x240",
            "--out",
            s(&out),
            "--backend",
            "native",
        ],
        "",
    )?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    let lut = omniwarp::io::npy::read_lut(&out)?;
    assert_eq!((lut.width, lut.height), (320, 240));
    let r = run(
        &[
            "lut",
            "--calib",
            s(&c),
            "--view",
            "camera",
            "--view-calib",
            s(&t),
            "--size",
            "320x100",
            "--out",
            s(&out),
        ],
        "",
    )?;
    assert_usage_error(&r, "aspect ratio");
    Ok(())
}

#[test]
fn camera_view_usage_errors_exit_2() -> TestResult {
    let d = tmp("camera-view-usage");
    let out = d.join("lut.npy");
    let (c, t) = (calib(), target_calib());
    let r = run(
        &[
            "lut",
            "--calib",
            s(&c),
            "--view",
            "camera",
            "--out",
            s(&out),
        ],
        "",
    )?;
    assert_usage_error(&r, "--view camera needs --view-calib");
    let r = run(
        &[
            "lut",
            "--calib",
            s(&c),
            "--view",
            "equirect",
            "--view-calib",
            s(&t),
            "--out",
            s(&out),
        ],
        "",
    )?;
    assert_usage_error(&r, "--view-calib does not apply to --view equirect");
    let r = run(
        &[
            "lut",
            "--calib",
            s(&c),
            "--view-calib",
            s(&t),
            "--out",
            s(&out),
        ],
        "",
    )?;
    assert_usage_error(&r, "--view-calib does not apply to --view perspective");
    // A target that cannot be read is bad data (exit 1), named.
    let missing = d.join("missing.yaml");
    let r = run(
        &[
            "lut",
            "--calib",
            s(&c),
            "--view",
            "camera",
            "--view-calib",
            s(&missing),
            "--out",
            s(&out),
        ],
        "",
    )?;
    assert_data_error(&r, "missing.yaml");
    assert!(!out.exists(), "nothing written on an error");
    Ok(())
}

#[test]
fn stream_renders_frames_into_the_target_camera() -> TestResult {
    let (c, t) = (calib(), target_calib());
    let model = omniwarp::assets::sample_camera().scaled(160.0 / 1600.0, 160, 160)?;
    let target = omniwarp::io::read_camera(&t)?;
    // Two gray frames with a pattern.
    let frames: Vec<omniwarp::ImageBuf> = (0..2u32)
        .map(|k| {
            let data = (0..160 * 160u32)
                .map(|i| ((i % 160) * 7 + (i / 160) * 3 + k * 50) as u8)
                .collect();
            omniwarp::ImageBuf::from_bytes(160, 160, omniwarp::PixelFormat::Gray8, data)
        })
        .collect::<Result<_, _>>()?;
    let input: Vec<u8> = frames.iter().flat_map(|f| f.data.clone()).collect();
    let args = [
        "stream",
        "--calib",
        s(&c),
        "--size",
        "160x160",
        "--pix-fmt",
        "gray",
        "--view",
        "camera",
        "--view-calib",
        s(&t),
        "--backend",
        "native",
    ];
    let out = run_bytes(&args, input)?;
    assert!(out.status.success(), "{}", text(&out.stderr));
    // The output is the target's size (not the frame size), each frame the one-shot's.
    let n = (target.width() * target.height()) as usize;
    assert_eq!(out.stdout.len(), 2 * n, "2 frames of the target's 160x120");
    let view = View::camera(target)?;
    for (k, got) in out.stdout.chunks_exact(n).enumerate() {
        let want = omniwarp::Engine::Native.undistort(
            &model,
            &view,
            Projection::Invpol,
            &frames[k],
            &omniwarp::SampleOptions::default(),
        )?;
        assert!(want.data == got, "frame {k} differs from the one-shot");
    }
    Ok(())
}

/// Runs the binary with `input` (bytes) on stdin.
fn run_bytes(args: &[&str], input: Vec<u8>) -> std::io::Result<std::process::Output> {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let mut child = Command::new(BIN)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()?;
    let mut stdin = child.stdin.take().ok_or(std::io::ErrorKind::BrokenPipe)?;
    let feeder = std::thread::spawn(move || {
        let _ = stdin.write_all(&input);
    });
    let out = child.wait_with_output()?;
    let _ = feeder.join();
    Ok(out)
}
