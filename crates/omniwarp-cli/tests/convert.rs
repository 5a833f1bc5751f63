//! `omniwarp convert`: the report is what an independent evaluation of the written file gives;
//! refusals exit 2 (a format that cannot hold the model) or 1 (a fit worse than --max-rms,
//! nothing written); `--rig` takes a Kalibr camchain to a rig file and back.

mod common;

use std::path::{Path, PathBuf};

use common::cli::*;
use omniwarp::convert::{evaluate, FitOptions};
use omniwarp::io::calib::kalibr;

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("tests/fixtures/calib")
        .join(name)
}

#[test]
fn the_report_is_the_written_files() -> TestResult {
    let dir = tmp("convert-report");
    let out = dir.join("kb4.yaml");
    let c = calib();
    let o = run(
        &[
            "convert",
            "--calib",
            s(&c),
            "--to",
            "kb4",
            "-o",
            s(&out),
            "--json",
        ],
        "",
    )?;
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout)?;
    for key in [
        "model",
        "format",
        "rms_px",
        "max_px",
        "max_at",
        "p99_px",
        "rms_deg",
        "max_angle_deg",
        "samples",
        "params",
    ] {
        assert!(j.get(key).is_some(), "{key} missing from {j}");
    }
    assert_eq!(j["model"], "kb4");
    assert_eq!(j["format"], "opencv");
    for key in ["row", "col", "angle_deg"] {
        assert!(j["max_at"][key].is_f64(), "max_at.{key}: {j}");
    }
    // Re-read the file and evaluate it afresh against the source.
    let source = omniwarp::io::read_camera(&c)?;
    let written = omniwarp::io::read_camera_with(
        &out,
        &omniwarp::io::calib::Select {
            camera: None,
            model: Some(omniwarp::camera::ModelKind::Kb4),
        },
    )?;
    let r = evaluate(&source, &written, None, &FitOptions::default())?;
    assert_eq!(j["rms_px"].as_f64(), Some(r.rms_px));
    assert_eq!(j["max_px"].as_f64(), Some(r.max_px));
    assert_eq!(j["p99_px"].as_f64(), Some(r.p99_px));
    assert_eq!(j["rms_deg"].as_f64(), Some(r.rms_deg));
    assert_eq!(j["samples"].as_u64(), Some(r.samples as u64));
    for (k, v) in written.named_params() {
        assert_eq!(j["params"][&k].as_f64(), Some(v), "params.{k}");
    }
    // Sanity of the numbers themselves (measured 0.392 / 0.742 px; the affine's skew alone is
    // 0.73 px at the edge).
    assert!(r.rms_px < 0.5 && r.max_px < 1.0, "{r:?}");
    assert!(r.max_angle_deg > 92.0, "covers the 185° lens: {r:?}");
    let err = text(&o.stderr);
    assert!(err.contains("rms") && err.contains("off axis"), "{err}");
    Ok(())
}

#[test]
fn a_format_that_cannot_hold_the_model_is_a_usage_error() -> TestResult {
    let dir = tmp("convert-format");
    let c = calib();
    let out = dir.join("ds.yaml");
    let o = run(
        &["convert", "--calib", s(&c), "--to", "ds", "-o", s(&out)],
        "",
    )?;
    assert_usage_error(&o, "formats that can: kalibr, basalt");
    assert!(!out.exists());
    let odd = dir.join("cam.cfg");
    let o = run(
        &["convert", "--calib", s(&c), "--to", "kb4", "-o", s(&odd)],
        "",
    )?;
    assert_usage_error(&o, "--format");
    // The output may not be the input.
    let o = run(
        &[
            "convert",
            "--calib",
            s(&c),
            "--to",
            "ocamcalib",
            "-o",
            s(&c),
        ],
        "",
    )?;
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("overwrite"), "{}", text(&o.stderr));
    Ok(())
}

#[test]
fn a_fit_worse_than_max_rms_writes_nothing() -> TestResult {
    let dir = tmp("convert-max-rms");
    let out = dir.join("fov.json");
    std::fs::write(&out, "keep me")?;
    let src = fixture("small_kb4_160x120.yml");
    let o = run(
        &[
            "convert",
            "--calib",
            s(&src),
            "--calib-model",
            "kb4",
            "--to",
            "fov",
            "-o",
            s(&out),
            "--max-rms",
            "1e-9",
        ],
        "",
    )?;
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("--max-rms"), "{}", text(&o.stderr));
    assert_eq!(std::fs::read_to_string(&out)?, "keep me");
    // Without the limit it is written.
    let o = run(
        &[
            "convert",
            "--calib",
            s(&src),
            "--calib-model",
            "kb4",
            "--to",
            "fov",
            "-o",
            s(&out),
        ],
        "",
    )?;
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert_eq!(
        omniwarp::io::read_camera(&out)?.kind(),
        omniwarp::camera::ModelKind::Fov
    );
    Ok(())
}

#[test]
fn radtan_past_its_field_is_refused_with_the_angle() -> TestResult {
    let dir = tmp("convert-radtan");
    let out = dir.join("radtan.yaml");
    let c = calib();
    let o = run(
        &["convert", "--calib", s(&c), "--to", "radtan", "-o", s(&out)],
        "",
    )?;
    assert_data_error(&o, "max");
    assert!(!out.exists());
    Ok(())
}

#[test]
fn colmap_files_state_the_half_pixel_offset() -> TestResult {
    let dir = tmp("convert-colmap");
    let out = dir.join("cameras.txt");
    let src = fixture("small_kb4_160x120.yml");
    let o = run(
        &[
            "convert",
            "--calib",
            s(&src),
            "--calib-model",
            "kb4",
            "--to",
            "kb4",
            "-o",
            s(&out),
            "--format",
            "colmap",
            "--json",
        ],
        "",
    )?;
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout)?;
    let written = omniwarp::io::read_camera(&out)?;
    let lib = written.named_params();
    let cx = lib
        .iter()
        .find(|(k, _)| k == "cx")
        .map(|p| p.1)
        .expect("cx");
    // The report's params are the file's: COLMAP's centre is the library's + 0.5.
    assert_eq!(j["params"]["cx"].as_f64(), Some(cx + 0.5));
    let line = std::fs::read_to_string(&out)?;
    assert!(line.contains("OPENCV_FISHEYE"), "{line}");
    // kb4 into kb4: its own parameters back.
    assert!(j["max_px"].as_f64().expect("max_px") < 1e-6, "{j}");
    Ok(())
}

#[test]
fn a_camchain_becomes_a_rig_file_and_back() -> TestResult {
    let dir = tmp("convert-rig");
    let chain = dir.join("chain.yaml");
    std::fs::copy(fixture("kalibr_tlab_cam3_ds_flow.yaml"), &chain)?;
    let rig = dir.join("rig.toml");
    let o = run(&["convert", "--rig", s(&chain), "-o", s(&rig)], "")?;
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let back = dir.join("back.yaml");
    let o = run(&["convert", "--rig", s(&rig), "-o", s(&back)], "")?;
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let a = kalibr::read_chain(&std::fs::read_to_string(&chain)?, "chain")?;
    let b = kalibr::read_chain(&std::fs::read_to_string(&back)?, "back")?;
    assert_eq!(a.len(), b.len());
    assert_eq!(a.len(), 2);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.params, y.params, "{}", x.name);
        match (x.t_cn_cnm1, y.t_cn_cnm1) {
            (None, None) => {}
            (Some(p), Some(q)) => {
                for i in 0..4 {
                    for k in 0..4 {
                        assert!((p[i][k] - q[i][k]).abs() < 1e-12, "{} T[{i}][{k}]", x.name);
                    }
                }
            }
            other => panic!("{}: T_cn_cnm1 {other:?}", x.name),
        }
    }
    // Every camera converted, the report per camera in one JSON object.
    let kb = dir.join("kb4.yaml");
    let o = run(
        &[
            "convert",
            "--rig",
            s(&chain),
            "--to",
            "kb4",
            "-o",
            s(&kb),
            "--json",
        ],
        "",
    )?;
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout)?;
    let cams = j["cameras"].as_array().expect("cameras");
    assert_eq!(cams.len(), 2);
    let c = kalibr::read_chain(&std::fs::read_to_string(&kb)?, "kb4")?;
    for (cam, r) in c.iter().zip(cams) {
        assert_eq!(r["model"], "kb4");
        assert!(r["rms_px"].as_f64().expect("rms") < 1.0, "{r}");
        assert!(matches!(cam.params, omniwarp::camera::LensParams::Kb4(_)));
    }
    // A model Kalibr cannot hold, and a pose for a rig file that has its own.
    let o = run(
        &[
            "convert",
            "--rig",
            s(&chain),
            "--to",
            "ocamcalib",
            "-o",
            s(&kb),
        ],
        "",
    )?;
    assert_usage_error(&o, "kalibr");
    let o = run(
        &[
            "convert",
            "--rig",
            s(&rig),
            "--cam0-pose",
            "0,0,1,0,0,0",
            "-o",
            s(&kb),
        ],
        "",
    )?;
    assert_usage_error(&o, "--cam0-pose");
    Ok(())
}
