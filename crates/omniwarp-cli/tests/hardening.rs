//! Hostile input (issue 11): no input is ever overwritten, every size has a bound, bad values
//! are refused with exit 2, echoed tokens are cut, parsers are linear and accept a BOM.

mod common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::cli::*;

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 temp path")
}

/// A small calibration (the bundled lens scaled to 160 x 160) and a grey PNG of its size.
fn small_case(dir: &Path) -> (PathBuf, PathBuf) {
    let m = omniwarp::assets::sample_model()
        .scaled(0.1, 160, 160)
        .expect("scaled");
    let calib = dir.join("c.txt");
    omniwarp::io::ocamcalib::write(&m, &calib).expect("calib");
    let img = dir.join("in.png");
    let mut buf = omniwarp::ImageBuf::new(160, 160, omniwarp::PixelFormat::Gray8).expect("img");
    for (k, v) in buf.data.iter_mut().enumerate() {
        *v = (k * 7 % 251) as u8;
    }
    omniwarp::io::image::write(&buf, &img).expect("png");
    (calib, img)
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_default()
}

#[test]
fn side_outputs_never_overwrite_inputs_or_each_other() -> TestResult {
    let dir = tmp("clobber");
    let (calib, img) = small_case(&dir);
    let (calib0, img0) = (bytes(&calib), bytes(&img));
    let out = dir.join("o.png");
    // Spelled differently, still the same file.
    let img_alias = dir.join(".").join("in.png");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--mask-out".into(), s(&img_alias).into()],
            "would overwrite the input image",
        ),
        (
            vec!["--view-json".into(), s(&calib).into()],
            "would overwrite the calibration",
        ),
        (
            vec!["--mask-out".into(), s(&out).into()],
            "are the same file",
        ),
    ];
    for (extra, want) in cases {
        let mut args = vec![
            "undistort",
            "--calib",
            s(&calib),
            s(&img),
            "-o",
            s(&out),
            "--backend",
            "cpu",
        ];
        args.extend(extra.iter().map(String::as_str));
        let r = run(&args, "")?;
        assert_data_error(&r, want);
        assert!(!out.exists(), "{extra:?}: the main output was written");
        assert_eq!(bytes(&calib), calib0);
        assert_eq!(bytes(&img), img0);
    }
    // `info --plot` onto the calibration, `lut --out` onto it, `remap -o` onto its LUT.
    let r = run(&["info", "--calib", s(&calib), "--plot", s(&calib)], "")?;
    assert_data_error(&r, "would overwrite the calibration");
    let lut = dir.join("l.npy");
    let r = run(
        &[
            "lut",
            "--calib",
            s(&calib),
            "--out",
            s(&lut),
            "--mask-out",
            s(&calib),
        ],
        "",
    )?;
    assert_data_error(&r, "would overwrite the calibration");
    assert!(!lut.exists());
    assert_eq!(bytes(&calib), calib0);
    // Batch: the mask may not overwrite one of the images.
    let batch = dir.join("batch");
    std::fs::create_dir_all(&batch)?;
    let r = run(
        &[
            "undistort",
            "--calib",
            s(&calib),
            s(&img),
            "--out-dir",
            s(&batch),
            "--mask-out",
            s(&img),
        ],
        "",
    )?;
    assert_data_error(&r, "would overwrite the input image");
    assert_eq!(bytes(&img), img0);
    Ok(())
}

#[cfg(unix)]
#[test]
fn a_failed_side_output_leaves_no_main_output() -> TestResult {
    let dir = tmp("atomic");
    let (calib, img) = small_case(&dir);
    let out = dir.join("o.png");
    // A --view-json into a folder that does not exist fails after the image was computed.
    let json = dir.join("missing-folder").join("v.json");
    let r = run(
        &[
            "undistort",
            "--calib",
            s(&calib),
            s(&img),
            "-o",
            s(&out),
            "--view-json",
            s(&json),
            "--backend",
            "cpu",
        ],
        "",
    )?;
    assert_data_error(&r, "v.json");
    assert!(!out.exists(), "the main output was left behind");
    let left: Vec<_> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
    // And with both fine, both appear.
    let json = dir.join("v.json");
    let r = run(
        &[
            "undistort",
            "--calib",
            s(&calib),
            s(&img),
            "-o",
            s(&out),
            "--view-json",
            s(&json),
            "--backend",
            "cpu",
        ],
        "",
    )?;
    assert_eq!(r.status.code(), Some(0), "{}", text(&r.stderr));
    assert!(out.exists() && json.exists());
    Ok(())
}

#[test]
fn bad_view_values_are_usage_errors_everywhere() -> TestResult {
    let dir = tmp("values");
    let (calib, img) = small_case(&dir);
    let out = dir.join("o.png");
    let cases: &[(&[&str], &str)] = &[
        (&["--yaw", "nan"], "--yaw"),
        (&["--yaw", "inf"], "--yaw"),
        (&["--pitch=-inf"], "--pitch"),
        (&["--focal", "0"], "--focal"),
        (&["--focal=-5"], "--focal"),
        (&["--sf", "0"], "--sf"),
        (&["--hfov", "0"], "--hfov"),
        (&["--hfov", "180"], "--hfov"),
        (&["--vfov", "200"], "--vfov"),
        (&["--balance", "1.5"], "--balance"),
        (&["--size", "65536x65536"], "--size"),
        (&["--fill", "999"], "fill"),
        (&["--fill=-1"], "--fill"),
        (&["--fill", "255.5"], "fill"),
        (&["--fill", "nan"], "--fill"),
        (&["--view", "cylindrical", "--hfov", "400"], "--hfov"),
        (
            &["--view", "panoramic", "--rmin", "50", "--rmax", "20"],
            "--rmin",
        ),
        (&["--view", "equirect", "--lat", "-100,10"], "equirect"),
    ];
    for (extra, want) in cases {
        let mut args = vec!["undistort", "--calib", s(&calib), s(&img), "-o", s(&out)];
        args.extend_from_slice(extra);
        let r = run(&args, "")?;
        assert_usage_error(&r, want);
        assert!(!out.exists(), "{extra:?} wrote an output");
    }
    // lut --yaw nan used to write NaN entries.
    let lut = dir.join("l.npy");
    let r = run(
        &[
            "lut",
            "--calib",
            s(&calib),
            "--out",
            s(&lut),
            "--yaw",
            "nan",
        ],
        "",
    )?;
    assert_usage_error(&r, "--yaw");
    assert!(!lut.exists());
    // The library refuses the same values, whatever builds the view.
    let m = omniwarp::assets::sample_camera();
    let mut v = omniwarp::View::perspective_sf(4.0, 64, 48)?;
    v.rotation = omniwarp::view::rotation_from_ypr(f64::NAN, 0.0, 0.0);
    assert!(omniwarp::Engine::Native
        .lut(&m, &v, omniwarp::Projection::Invpol)
        .is_err());
    assert!(omniwarp::Engine::Reference
        .lut(&m, &v, omniwarp::Projection::Invpol)
        .is_err());
    let zero = omniwarp::Pinhole {
        fx: 0.0,
        fy: 0.0,
        cx: 1.0,
        cy: 1.0,
        skew: 0.0,
    };
    assert!(omniwarp::View::pinhole(zero, 64, 48).is_err());
    let opts = omniwarp::image::SampleOptions {
        fill: [999.0; 4],
        ..Default::default()
    };
    assert!(opts.validate(omniwarp::PixelFormat::Gray8).is_err());
    assert!(opts.validate(omniwarp::PixelFormat::Gray16).is_ok());
    Ok(())
}

#[test]
fn echoed_tokens_are_cut() -> TestResult {
    let dir = tmp("echo");
    let (calib, img) = small_case(&dir);
    // One argument may hold at most 128 KiB on Linux.
    let huge = "9".repeat(100_000);
    for args in [
        vec![
            "undistort",
            "--calib",
            s(&calib),
            s(&img),
            "--yaw",
            huge.as_str(),
        ],
        vec![
            "undistort",
            "--calib",
            s(&calib),
            s(&img),
            "--k",
            huge.as_str(),
        ],
        vec![
            "undistort",
            "--calib",
            s(&calib),
            s(&img),
            "--size",
            huge.as_str(),
        ],
    ] {
        let r = run(&args, "")?;
        let err = text(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{}", &err[..err.len().min(300)]);
        assert!(err.len() < 2000, "{} bytes on stderr", err.len());
        assert!(err.contains("chars)"), "{}", &err[..err.len().min(300)]);
    }
    Ok(())
}

#[test]
fn rig_matrices_of_the_wrong_shape_are_refused() -> TestResult {
    let rig = std::fs::read_to_string(
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
            .join("assets/synthetic_rig/rig.toml"),
    )?;
    let base =
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("assets/synthetic_rig");
    assert!(omniwarp::io::rig_toml::parse_str(&rig, "rig.toml", &base).is_ok());
    let five = rig.replace(
        "  [0.0, 0.0, 0.0, 1.0],\n]",
        "  [0.0, 0.0, 0.0, 1.0],\n  [0.0, 0.0, 0.0, 0.0],\n]",
    );
    assert_ne!(five, rig, "the bundled rig has no 4x4 matrix to extend");
    let err = omniwarp::io::rig_toml::parse_str(&five, "rig.toml", &base)
        .expect_err("a 5x4 matrix")
        .to_string();
    assert!(err.contains("expected a 4x4 matrix, found 5 rows"), "{err}");
    let wide = rig.replace(
        "  [0.0, 0.0, 0.0, 1.0],\n]",
        "  [0.0, 0.0, 0.0, 1.0, 7.0],\n]",
    );
    let err = omniwarp::io::rig_toml::parse_str(&wide, "rig.toml", &base)
        .expect_err("a row of 5")
        .to_string();
    assert!(err.contains("4x4"), "{err}");
    let long = rig.replacen(
        "translation = [2.3, 0.0, 0.9]",
        "translation = [2.3, 0.0, 0.9, 1.0]",
        1,
    );
    let err = omniwarp::io::rig_toml::parse_str(&long, "rig.toml", &base)
        .expect_err("4 translation values")
        .to_string();
    assert!(err.contains("expected 3 values, found 4"), "{err}");
    // A byte order mark is accepted.
    assert!(
        omniwarp::io::rig_toml::parse_str(&format!("\u{feff}{rig}"), "rig.toml", &base).is_ok()
    );
    Ok(())
}

#[test]
fn absurd_calibrations_are_refused() {
    use omniwarp::{OcamCoeffs, OcamModel};
    let base = omniwarp::assets::sample_model().into_coeffs();
    let huge = OcamCoeffs {
        ss: vec![-471.4, 0.0, 1e300],
        ..base.clone()
    };
    let err = OcamModel::new(huge).expect_err("1e300").to_string();
    assert!(err.contains("coefficients far too large"), "{err}");
    let huge_inv = OcamCoeffs {
        invpol: vec![772.0, 1e308, 1e308],
        ..base.clone()
    };
    assert!(OcamModel::new(huge_inv).is_err());
    let far = OcamCoeffs {
        xc: 1e7,
        ..base.clone()
    };
    let err = OcamModel::new(far.clone())
        .expect_err("far centre")
        .to_string();
    assert!(err.contains("outside the image"), "{err}");
    // The text form is refused at parse time, naming the file.
    let text = omniwarp::io::ocamcalib::to_string(&far);
    let err = omniwarp::io::ocamcalib::parse_str(&text, "far.txt")
        .expect_err("far centre")
        .to_string();
    assert!(err.contains("far.txt") && err.contains("centre"), "{err}");
    // A real centre just outside the image (a crop) is fine.
    let crop = OcamCoeffs { xc: -100.0, ..base };
    assert!(OcamModel::new(crop).is_ok());
}

#[test]
fn a_crafted_npy_header_is_refused_in_linear_time() -> TestResult {
    let dir = tmp("npy");
    let path = dir.join("bad.npy");
    for depth in [30usize, 10_000, 60_000] {
        let header = "{".repeat(depth);
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend_from_slice(&(header.len() as u16).to_le_bytes());
        b.extend_from_slice(header.as_bytes());
        std::fs::write(&path, &b)?;
        let t = Instant::now();
        let err = omniwarp::io::npy::read_lut(&path)
            .expect_err("crafted")
            .to_string();
        assert!(
            t.elapsed() < Duration::from_secs(1),
            "{depth} braces: {:?}",
            t.elapsed()
        );
        assert!(err.contains("bad.npy"), "{err}");
    }
    // A version-2 header longer than the limit is refused before it is read.
    let mut b = b"\x93NUMPY\x02\x00".to_vec();
    b.extend_from_slice(&(1u32 << 30).to_le_bytes());
    std::fs::write(&path, &b)?;
    let err = omniwarp::io::npy::read_lut(&path)
        .expect_err("huge")
        .to_string();
    assert!(err.contains("limit"), "{err}");
    // What NumPy writes still reads, and a truncated file does not.
    let lut = omniwarp::RemapLut::new(3, 2, vec![[1.5, 2.5]; 6])?;
    let good = omniwarp::io::npy::encode_lut(&lut)?;
    std::fs::write(&path, &good)?;
    assert_eq!(omniwarp::io::npy::read_lut(&path)?.map, lut.map);
    std::fs::write(&path, &good[..good.len() - 3])?;
    let err = omniwarp::io::npy::read_lut(&path)
        .expect_err("truncated")
        .to_string();
    assert!(err.contains("truncated"), "{err}");
    let numpy_style = "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3, 2), }";
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    let padded = format!("{numpy_style:<117}\n");
    b.extend_from_slice(&(padded.len() as u16).to_le_bytes());
    b.extend_from_slice(padded.as_bytes());
    for k in 0..12 {
        b.extend_from_slice(&(k as f64).to_le_bytes());
    }
    std::fs::write(&path, &b)?;
    let back = omniwarp::io::npy::read_lut(&path)?;
    assert_eq!((back.width, back.height, back.map[5]), (3, 2, [10.0, 11.0]));
    Ok(())
}

#[test]
fn info_samples_huge_calibrations_and_says_so() -> TestResult {
    let dir = tmp("info");
    let m = omniwarp::OcamModel::new(omniwarp::OcamCoeffs {
        height: 60_000,
        width: 60_000,
        xc: 30_000.0,
        yc: 30_000.0,
        ..omniwarp::assets::sample_model().into_coeffs()
    })?;
    let calib = dir.join("big.txt");
    omniwarp::io::ocamcalib::write(&m, &calib)?;
    let t = Instant::now();
    let r = run(&["info", "--calib", s(&calib), "--json"], "")?;
    assert_eq!(r.status.code(), Some(0), "{}", text(&r.stderr));
    assert!(t.elapsed() < Duration::from_secs(120), "{:?}", t.elapsed());
    let v: serde_json::Value = serde_json::from_slice(&r.stdout)?;
    let stride = v["round_trip_stride"].as_u64().ok_or("no stride")?;
    assert!(stride > 1, "{stride}");
    let pixels = v["invpol_round_trip"]["pixels"]
        .as_u64()
        .ok_or("no count")?;
    assert!(pixels <= 1 << 24, "{pixels}");
    let r = run(&["info", "--calib", s(&calib)], "")?;
    assert!(
        text(&r.stdout).contains("sampled: every"),
        "{}",
        text(&r.stdout)
    );
    // The bundled one is still every pixel.
    let r = run(&["info", "--calib", s(&common::cli::calib()), "--json"], "")?;
    let v: serde_json::Value = serde_json::from_slice(&r.stdout)?;
    assert_eq!(v["round_trip_stride"], 1);
    assert_eq!(v["invpol_round_trip"]["pixels"], 1600 * 1600);
    Ok(())
}

#[test]
fn a_byte_order_mark_opens_every_text_input() -> TestResult {
    let csv = "\u{feff}t,yaw,pitch,roll\n0,0,0,0\n1,10,0,0\n";
    let path = omniwarp::io::pose_csv::parse_str(csv, "bom.csv")?;
    assert_eq!(path.keyframe_count(), 2);
    let r = run(
        &["cam2world", "--calib", s(&calib())],
        "\u{feff}row,col\n100,200\n",
    )?;
    assert_eq!(r.status.code(), Some(0), "{}", text(&r.stderr));
    assert_eq!(text(&r.stdout).lines().count(), 1);
    let text_calib = std::fs::read_to_string(calib())?;
    assert!(
        omniwarp::io::ocamcalib::parse_str(&format!("\u{feff}{text_calib}"), "bom.txt").is_ok()
    );
    Ok(())
}
