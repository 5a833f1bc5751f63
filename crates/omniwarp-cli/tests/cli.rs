//! The CLI contract: spellings, formats, exit codes (0 ok, 1 bad data, 2 bad usage), one
//! `error:` line, no driver noise, never a panic.

mod common;

use std::path::PathBuf;
use std::process::Command;

use common::cli::*;

type TestResult = Result<(), Box<dyn std::error::Error>>;

#[test]
fn info_prints_text_and_json() -> TestResult {
    let c = calib();
    let out = run(&["info", "--calib", c.to_str().ok_or("path")?], "")?;
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(out.stderr.is_empty(), "noise: {}", text(&out.stderr));
    let t = text(&out.stdout);
    for want in [
        "1600x1600",
        "794.308657",
        "field of view",
        "invpol round trip",
        "exact round trip",
    ] {
        assert!(t.contains(want), "{want:?} missing in {t}");
    }
    let out = run(
        &["info", "--calib", c.to_str().ok_or("path")?, "--json"],
        "",
    )?;
    assert!(
        out.status.success() && out.stderr.is_empty(),
        "{}",
        text(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    assert_eq!(v["width"], 1600);
    assert_eq!(v["centre"]["row"], 794.308657);
    assert_eq!(v["ss_len"], 5);
    assert_eq!(v["invpol_len"], 10);
    let h = v["fov_deg"]["horizontal"].as_f64().ok_or("fov")?;
    assert!((185.0..188.0).contains(&h), "{h}");
    assert!(v["exact_round_trip"]["max_px"].as_f64().ok_or("max")? < 1e-9);
    let inv = v["invpol_round_trip"]["rms_px"].as_f64().ok_or("rms")?;
    assert!(inv > 1e-4 && inv < 1e-2, "{inv}");
    Ok(())
}

#[test]
fn bad_calibrations_exit_1_naming_file_and_line() -> TestResult {
    let d = tmp("bad");
    let bad = d.join("bad.txt");
    std::fs::write(&bad, "5 1 2 3\nnot a calibration\n")?;
    let out = run(&["info", "--calib", bad.to_str().ok_or("path")?], "")?;
    assert_data_error(&out, "bad.txt:1");
    let missing = d.join("missing.txt");
    let out = run(
        &["cam2world", "--calib", missing.to_str().ok_or("path")?],
        "1,2\n",
    )?;
    assert_data_error(&out, "missing.txt");
    Ok(())
}

#[test]
fn bad_usage_exits_2() -> TestResult {
    for args in [
        &["info", "--no-such-flag"][..],
        &["info"],
        &["no-such-command"],
        &["world2cam", "--calib", "x", "--method", "magic"],
        &[],
    ] {
        let out = run(args, "")?;
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            text(&out.stderr)
        );
    }
    let out = run(&["--help"], "")?;
    assert_eq!(out.status.code(), Some(0));
    for cmd in ["info", "cam2world", "world2cam", "devices", "demo"] {
        assert!(text(&out.stdout).contains(cmd), "--help lists {cmd}");
    }
    Ok(())
}

fn nums(s: &str) -> Vec<Vec<f64>> {
    s.lines()
        .map(|l| l.split(',').map(|v| v.parse().expect("a number")).collect())
        .collect()
}

#[test]
fn cam2world_then_exact_world2cam_round_trips() -> TestResult {
    let c = calib();
    let c = c.to_str().ok_or("path")?;
    let pixels: Vec<(f64, f64)> = (0..1600)
        .step_by(97)
        .flat_map(|r| (0..1600).step_by(89).map(move |col| (r as f64, col as f64)))
        .collect();
    let mut input = String::from("row,col\n");
    for (r, col) in &pixels {
        input.push_str(&format!("{r},{col}\n"));
    }
    let out = run(&["cam2world", "--calib", c], &input)?;
    assert!(
        out.status.success() && out.stderr.is_empty(),
        "{}",
        text(&out.stderr)
    );
    let rays = text(&out.stdout);
    let parsed = nums(&rays);
    assert_eq!(parsed.len(), pixels.len(), "one output line per input line");
    for r in &parsed {
        let n = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        assert!((n - 1.0).abs() < 1e-12, "not a unit ray: {r:?}");
    }
    let out = run(&["world2cam", "--calib", c, "--method", "exact"], &rays)?;
    assert!(out.status.success(), "{}", text(&out.stderr));
    let back = nums(&text(&out.stdout));
    for ((r, col), b) in pixels.iter().zip(&back) {
        let err = (r - b[0]).hypot(col - b[1]);
        assert!(err < 1e-9, "({r}, {col}) came back as {b:?}");
    }
    // The toolbox form: the axis maps to exactly the centre, printed in shortest form.
    let out = run(&["world2cam", "--calib", c], "X,Y,Z\n0,0,-1\n")?;
    assert_eq!(text(&out.stdout), "794.308657,798.175741\n");
    let out = run(&["cam2world", "--calib", c], "794.308657,798.175741\n")?;
    let axis = nums(&text(&out.stdout));
    assert!((axis[0][2] + 1.0).abs() < 1e-12, "{axis:?}");
    // A ray the lens cannot see.
    let out = run(
        &["world2cam", "--calib", c, "--method", "exact"],
        "0,0,1\n0.1,0,-1\n",
    )?;
    let t = text(&out.stdout);
    assert!(t.starts_with("nan,nan\n") && t.lines().count() == 2, "{t}");
    Ok(())
}

#[test]
fn bad_point_input_exits_1_naming_the_line() -> TestResult {
    let c = calib();
    let c = c.to_str().ok_or("path")?;
    let out = run(&["cam2world", "--calib", c], "row,col\n1,2\nabc,4\n")?;
    assert_data_error(&out, "<stdin>:3");
    let out = run(&["cam2world", "--calib", c], "1,2,3\n")?;
    assert_data_error(&out, "<stdin>:1: expected 2");
    let out = run(&["world2cam", "--calib", c], "1,2,nan\n")?;
    assert_data_error(&out, "not a finite number");
    let out = run(&["world2cam", "--calib", c], "1,2,3\n\n")?;
    assert_data_error(&out, "<stdin>:2");
    Ok(())
}

#[test]
fn random_stdin_never_panics() -> TestResult {
    let c = calib();
    let c = c.to_str().ok_or("path")?;
    let mut seed = 0x1234_5678_9abc_def0u64;
    for i in 0..40 {
        let mut s = String::new();
        for _ in 0..(i * 7 % 50) {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            s.push(b"0123456789,.-e\n naxyz"[(seed % 21) as usize] as char);
        }
        for cmd in ["cam2world", "world2cam"] {
            let out = run(&[cmd, "--calib", c], &s)?;
            let code = out.status.code();
            assert!(
                code == Some(0) || code == Some(1),
                "{cmd} on {s:?}: {code:?} {}",
                text(&out.stderr)
            );
            assert!(!text(&out.stderr).contains("panicked"));
        }
    }
    Ok(())
}

#[test]
fn gpu_commands_print_no_driver_noise() -> TestResult {
    let out = run(&["devices"], "")?;
    assert!(out.status.success());
    assert!(
        !text(&out.stderr).contains("XDG_RUNTIME_DIR"),
        "{}",
        text(&out.stderr)
    );
    let d = tmp("demo");
    let out = run(&["demo", "--out-dir", d.to_str().ok_or("path")?], "")?;
    let err = text(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        !err.contains("XDG_RUNTIME_DIR") && !err.contains("panicked"),
        "{err}"
    );
    for f in [
        "perspective_sf4.png",
        "rays.png",
        "calib_results.txt",
        "info.json",
        "NOTICE.md",
    ] {
        assert!(d.join(f).is_file(), "demo did not write {f}");
    }
    let notice = std::fs::read_to_string(d.join("NOTICE.md"))?;
    assert!(notice.contains("MIT License"));
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

fn sample_image() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("assets/matsuren_0/image.jpg")
}

fn s(p: &std::path::Path) -> &str {
    p.to_str().expect("utf-8 path")
}

#[test]
fn lut_writes_the_npy_contract() -> TestResult {
    let d = tmp("lut");
    let out = d.join("lut.npy");
    let c = calib();
    let mut backends = vec!["cpu", "native", "auto"];
    if std::env::var("OMNIWARP_REQUIRE_GPU").is_ok_and(|v| v == "1") {
        backends.push("gpu"); // auto may pick native where the only GPU is a software one
    }
    for backend in backends {
        let r = run(
            &[
                "lut",
                "--calib",
                s(&c),
                "--sf",
                "4",
                "--size",
                "640x480",
                "--out",
                s(&out),
                "--backend",
                backend,
            ],
            "",
        )?;
        assert!(r.status.success(), "{}", text(&r.stderr));
        let lut = omniwarp::io::npy::read_lut(&out)?;
        assert_eq!(
            (lut.width, lut.height),
            (640, 480),
            "--size is width x height"
        );
        let [x, y] = lut.at(320, 240);
        assert!(
            (f64::from(x) - 798.175741).abs() < 1e-3 && (f64::from(y) - 794.308657).abs() < 1e-3,
            "{x} {y}"
        );
        // The header is numpy's: float32, C order, (480, 640, 2).
        let bytes = std::fs::read(&out)?;
        let header = String::from_utf8_lossy(&bytes[..128]);
        assert!(
            header.contains("'descr': '<f4'") && header.contains("(480, 640, 2"),
            "{header}"
        );
        assert!(header.contains("'fortran_order': False"), "{header}");
    }
    for bad in ["640", "0x480", "640x", "axb", "100000x2"] {
        let r = run(
            &["lut", "--calib", s(&c), "--size", bad, "--out", s(&out)],
            "",
        )?;
        assert_eq!(
            r.status.code(),
            Some(2),
            "--size {bad}: {}",
            text(&r.stderr)
        );
    }
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

#[test]
fn undistort_keeps_depth_and_channels_and_refuses_bad_input() -> TestResult {
    let d = tmp("und");
    let c = calib();
    let photo = image::open(sample_image())?;
    let gray = d.join("gray.png");
    photo.to_luma8().save(&gray)?;
    let deep = d.join("deep.png");
    photo.to_rgba16().save(&deep)?;
    for (input, color) in [
        (&gray, image::ColorType::L8),
        (&deep, image::ColorType::Rgba16),
    ] {
        let out = d.join("out.png");
        let r = run(
            &[
                "undistort",
                "--calib",
                s(&c),
                s(input),
                "-o",
                s(&out),
                "--size",
                "320x240",
                "--interp",
                "bicubic",
            ],
            "",
        )?;
        assert!(r.status.success(), "{}", text(&r.stderr));
        let img = image::open(&out)?;
        assert_eq!((img.width(), img.height(), img.color()), (320, 240, color));
    }
    // A corrupt image: exit 1, nothing written.
    let bad = d.join("bad.jpg");
    std::fs::write(&bad, b"\xff\xd8\xff garbage")?;
    let out = d.join("never.png");
    let r = run(&["undistort", "--calib", s(&c), s(&bad), "-o", s(&out)], "")?;
    assert_data_error(&r, "bad.jpg");
    assert!(!out.exists());
    // The output may not be the input, which stays as it was.
    let before = std::fs::read(&gray)?;
    let r = run(
        &["undistort", "--calib", s(&c), s(&gray), "-o", s(&gray)],
        "",
    )?;
    assert_data_error(&r, "overwrite");
    assert_eq!(std::fs::read(&gray)?, before);
    // A size that does not match the calibration.
    let small = d.join("small.png");
    photo.thumbnail(400, 400).save(&small)?;
    let r = run(
        &["undistort", "--calib", s(&c), s(&small), "-o", s(&out)],
        "",
    )?;
    assert_data_error(&r, "is for 1600x1600 images");
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

#[test]
fn remap_through_the_lut_equals_undistort() -> TestResult {
    let d = tmp("remap");
    let c = calib();
    let lut = d.join("lut.npy");
    let r = run(
        &[
            "lut",
            "--calib",
            s(&c),
            "--sf",
            "3",
            "--size",
            "400x300",
            "--out",
            s(&lut),
            "--backend",
            "cpu",
        ],
        "",
    )?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    let (a, b) = (d.join("a.png"), d.join("b.png"));
    let common = [
        "--interp",
        "bilinear",
        "--border",
        "replicate",
        "--backend",
        "cpu",
    ];
    let r = run(
        &[
            &["remap", "--lut", s(&lut), s(&sample_image()), "-o", s(&a)][..],
            &common,
        ]
        .concat(),
        "",
    )?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    let r = run(
        &[
            &[
                "undistort",
                "--calib",
                s(&c),
                s(&sample_image()),
                "-o",
                s(&b),
                "--sf",
                "3",
                "--size",
                "400x300",
            ][..],
            &common,
        ]
        .concat(),
        "",
    )?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    assert_eq!(image::open(&a)?.to_rgb8(), image::open(&b)?.to_rgb8());
    // A file that is not a LUT.
    let r = run(
        &["remap", "--lut", s(&c), s(&sample_image()), "-o", s(&a)],
        "",
    )?;
    assert_data_error(&r, "calib_results.txt");
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

#[test]
fn without_any_adapter_auto_warns_once_and_gpu_fails_clearly() -> TestResult {
    let d = tmp("noadapter");
    let out = d.join("lut.npy");
    let c = calib();
    let no_gpu = |args: &[&str]| {
        Command::new(BIN)
            .args(args)
            .env("VK_ICD_FILENAMES", "/nonexistent.json")
            .env("VK_DRIVER_FILES", "/nonexistent.json")
            .env_remove("OMNIWARP_ADAPTER")
            .output()
    };
    let r = no_gpu(&["lut", "--calib", s(&c), "--size", "64x48", "--out", s(&out)])?;
    let err = text(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert_eq!(err.lines().count(), 1, "one warning line: {err:?}");
    assert!(
        err.starts_with("warning: ") && err.contains("CPU"),
        "{err:?}"
    );
    assert!(out.is_file());
    let r = no_gpu(&[
        "lut",
        "--calib",
        s(&c),
        "--size",
        "64x48",
        "--out",
        s(&out),
        "--backend",
        "gpu",
    ])?;
    assert_data_error(&r, "mesa-vulkan-drivers");
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

#[test]
fn every_view_kind_and_the_side_outputs() -> TestResult {
    let d = tmp("views");
    let c = calib();
    let img = sample_image();
    let out = d.join("v.png");
    for (args, size) in [
        (
            &[
                "--view",
                "perspective",
                "--hfov",
                "100",
                "--yaw",
                "30",
                "--pitch",
                "-10",
            ][..],
            (320, 240),
        ),
        (
            &[
                "--view",
                "perspective",
                "--k",
                "200,210,160,120,0.5",
                "--rotvec",
                "0,0.3,0",
            ],
            (320, 240),
        ),
        (
            &["--view", "perspective", "--fit", "valid", "--pitch", "40"],
            (320, 240),
        ),
        (&["--view", "perspective", "--balance", "0.3"], (320, 240)),
        (
            &["--view", "cylindrical", "--hfov", "200", "--vfov", "90"],
            (400, 200),
        ),
        (&["--view", "cylindrical", "--fit", "all"], (400, 200)),
        (
            &[
                "--view", "equirect", "--lon", "-120,120", "--lat", "-60,70", "--method", "exact",
            ],
            (480, 260),
        ),
        (
            &["--view", "panoramic", "--rmin", "100", "--rmax", "780"],
            (600, 200),
        ),
    ] {
        let size = format!("{}x{}", size.0, size.1);
        let mask = d.join("mask.png");
        let json = d.join("view.json");
        let base = [
            "undistort",
            "--calib",
            s(&c),
            s(&img),
            "-o",
            s(&out),
            "--size",
            &size,
        ];
        let extra = ["--mask-out", s(&mask), "--view-json", s(&json)];
        let r = run(&[&base[..], args, &extra].concat(), "")?;
        assert!(r.status.success(), "{args:?}: {}", text(&r.stderr));
        let (w, h) = image::image_dimensions(&out)?;
        assert_eq!(format!("{w}x{h}"), size, "{args:?}");
        let m = image::open(&mask)?.to_luma8();
        assert_eq!(m.dimensions(), (w, h));
        assert!(m.pixels().any(|p| p[0] == 255), "{args:?}: empty mask");
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json)?)?;
        assert_eq!(v["width"], w, "{args:?}");
        assert_eq!(v["kind"], args[1], "{args:?}: {v}");
    }
    // A full-sphere equirect with the exact method: part of the sphere has no source.
    let mask = d.join("sphere_mask.png");
    let r = run(
        &[
            "undistort",
            "--calib",
            s(&c),
            s(&img),
            "-o",
            s(&out),
            "--view",
            "equirect",
            "--method",
            "exact",
            "--mask-out",
            s(&mask),
        ],
        "",
    )?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    let m = image::open(&mask)?.to_luma8();
    assert_eq!(m.dimensions(), (1600, 800), "default full-sphere size");
    assert!(m.pixels().any(|p| p[0] == 0) && m.pixels().any(|p| p[0] == 255));
    // Six cube faces, one file each.
    let cube = d.join("cube.png");
    let r = run(
        &[
            "undistort",
            "--calib",
            s(&c),
            s(&img),
            "-o",
            s(&cube),
            "--faces",
            "cube",
            "--size",
            "128x128",
        ],
        "",
    )?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    for f in ["front", "left", "right", "back", "up", "down"] {
        assert!(d.join(format!("cube_{f}.png")).is_file(), "{f}");
    }
    let lut = d.join("faces.npy");
    let r = run(
        &[
            "lut",
            "--calib",
            s(&c),
            "--out",
            s(&lut),
            "--faces",
            "left,front,right",
            "--size",
            "64x64",
        ],
        "",
    )?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    assert!(d.join("faces_left.npy").is_file() && d.join("faces_right.npy").is_file());
    // Options that do not fit together are usage errors.
    for bad in [
        &["--sf", "4", "--hfov", "90"][..],
        &["--view", "panoramic"],
        &["--view", "equirect", "--sf", "2"],
        &["--fit", "all", "--balance", "0.5"],
        &["--rotvec", "0,0,1", "--yaw", "3"],
        &["--faces", "sideways"],
        &["--balance", "2"],
        &["--lon", "1,2,3", "--view", "equirect"],
    ] {
        let r = run(
            &[
                &["undistort", "--calib", s(&c), s(&img), "-o", s(&out)][..],
                bad,
            ]
            .concat(),
            "",
        )?;
        assert_eq!(r.status.code(), Some(2), "{bad:?}: {}", text(&r.stderr));
        assert!(text(&r.stderr).starts_with("error: "), "{bad:?}");
    }
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

/// `bench` on each CPU backend names it; `auto` picks a hardware GPU when there is one, else
/// the native CPU path (lavapipe alone, as on CI, is skipped without a warning).
#[test]
fn bench_names_the_backend_and_auto_skips_software_adapters() -> TestResult {
    let bench = |backend: &str| {
        run(
            &[
                "bench",
                "--quick",
                "--sizes",
                "48x32",
                "--runs",
                "1",
                "--backend",
                backend,
            ],
            "",
        )
    };
    for (backend, name) in [
        ("native", "backend: native CPU"),
        ("cpu", "backend: CPU (f64"),
    ] {
        let r = bench(backend)?;
        assert!(r.status.success(), "{backend}: {}", text(&r.stderr));
        assert!(
            text(&r.stdout).starts_with(name),
            "--backend {backend}: expected {name:?}, got {}",
            text(&r.stdout)
        );
    }
    let adapters = omniwarp::gpu::list_adapters();
    let hardware = adapters.iter().any(|a| !a.is_software());
    let r = bench("auto")?;
    assert!(r.status.success(), "auto: {}", text(&r.stderr));
    let out = text(&r.stdout);
    assert_eq!(
        out.starts_with("backend: native CPU"),
        !hardware,
        "adapters {adapters:?}: auto chose {}",
        out.lines().next().unwrap_or_default()
    );
    // A software adapter is skipped quietly; only no adapter at all warns.
    assert_eq!(
        text(&r.stderr).contains("warning"),
        adapters.is_empty(),
        "{}",
        text(&r.stderr)
    );
    Ok(())
}

/// `bench --quick --json` of a 48x32 workload on `backend`: the JSON and its `bandwidth_gbs`
/// (checked finite and positive).
fn quick_bench_json(backend: &str) -> Result<(serde_json::Value, f64), Box<dyn std::error::Error>> {
    let r = run(
        &[
            "bench",
            "--quick",
            "--json",
            "--sizes",
            "48x32",
            "--runs",
            "1",
            "--backend",
            backend,
        ],
        "",
    )?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout)?;
    let bw = v["bandwidth_gbs"].as_f64().ok_or("no bandwidth_gbs")?;
    assert!(bw.is_finite() && bw > 0.0, "{v}");
    Ok((v, bw))
}

/// `bench --json` on a CPU backend reports this machine's memory bandwidth and, per workload,
/// the bytes it moves and their share of that bandwidth.
#[test]
fn bench_json_has_the_bandwidth_and_each_workloads_bytes() -> TestResult {
    let (v, bw) = quick_bench_json("native")?;
    assert_eq!(
        Some(bw),
        v["bandwidth"]["copy_gbs"]
            .as_f64()
            .zip(v["bandwidth"]["triad_gbs"].as_f64())
            .map(|(c, t)| c.max(t))
    );
    let results = v["results"].as_array().ok_or("no results")?;
    assert!(!results.is_empty());
    for w in results {
        let bytes = w["bytes"].as_u64().ok_or("no bytes")?;
        let ms = w["median_ms"].as_f64().ok_or("no median_ms")?;
        let pct = w["pct_of_bandwidth"]
            .as_f64()
            .ok_or("no pct_of_bandwidth")?;
        assert!(bytes >= 48 * 32, "{w}");
        let want = bytes as f64 / (ms * 1e-3) / 1e9 / bw * 100.0;
        assert!((pct - want).abs() <= 1e-9 * want.max(1.0), "{w}");
    }
    Ok(())
}

/// `bench --json --backend gpu` measures the device memory's bandwidth (buffer copies, no
/// triad) and reports each workload's share of it over its compute passes' time.
#[test]
fn bench_json_on_a_gpu_has_the_device_bandwidth() -> TestResult {
    if common::gpu().is_none() {
        return Ok(());
    }
    let (v, bw) = quick_bench_json("gpu")?;
    assert_eq!(v["bandwidth"]["copy_gbs"].as_f64(), Some(bw));
    assert!(v["bandwidth"]["triad_gbs"].is_null(), "{v}");
    let method = v["bandwidth"]["method"].as_str().unwrap_or_default();
    assert!(method.contains("device memory"), "{method}");
    for w in v["results"].as_array().ok_or("no results")? {
        let bytes = w["bytes"].as_u64().ok_or("no bytes")? as f64;
        let ms = w["gpu_median_ms"]
            .as_f64()
            .or(w["median_ms"].as_f64())
            .ok_or("no time")?;
        let pct = w["pct_of_bandwidth"]
            .as_f64()
            .ok_or("no pct_of_bandwidth")?;
        let want = bytes / (ms * 1e-3) / 1e9 / bw * 100.0;
        assert!((pct - want).abs() <= 1e-9 * want.max(1.0), "{w}");
    }
    Ok(())
}

/// A JPEG cut at a third, in half, at its last byte, or with entropy-coded bytes overwritten:
/// `undistort` and `remap` exit 1 naming the file; with `--allow-truncated` they write the
/// output with one `warning:` line.
#[test]
fn damaged_jpegs_exit_1_unless_allow_truncated() -> TestResult {
    let d = tmp("damaged");
    let c = calib();
    let good = std::fs::read(sample_image())?;
    let n = good.len();
    let mut overwritten = good.clone();
    overwritten[n / 2..n / 2 + 48].fill(0x21);
    let lut = d.join("lut.npy");
    let r = run(
        &[
            "lut",
            "--calib",
            s(&c),
            "--size",
            "160x120",
            "--out",
            s(&lut),
            "--backend",
            "native",
        ],
        "",
    )?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    for (what, bytes) in [
        ("third", &good[..n / 3]),
        ("half", &good[..n / 2]),
        ("lastbyte", &good[..n - 1]),
        ("overwritten", &overwritten[..]),
    ] {
        let input = d.join(format!("{what}.jpg"));
        std::fs::write(&input, bytes)?;
        let out = d.join(format!("{what}.png"));
        let und = [
            "undistort",
            "--calib",
            s(&c),
            s(&input),
            "-o",
            s(&out),
            "--size",
            "160x120",
            "--backend",
            "native",
        ];
        let rem = [
            "remap",
            "--lut",
            s(&lut),
            s(&input),
            "-o",
            s(&out),
            "--backend",
            "native",
        ];
        for cmd in [&und[..], &rem[..]] {
            let r = run(cmd, "")?;
            assert_data_error(&r, &format!("{what}.jpg: truncated or corrupt JPEG"));
            assert!(!out.exists(), "{what}: {cmd:?} wrote an output");
            let mut allowed = cmd.to_vec();
            allowed.push("--allow-truncated");
            let r = run(&allowed, "")?;
            let err = text(&r.stderr);
            assert!(r.status.success(), "{what}: {cmd:?}: {err}");
            assert_eq!(err.lines().count(), 1, "{what}: one line expected: {err:?}");
            assert!(
                err.starts_with("warning: ") && err.contains(&format!("{what}.jpg")),
                "{err:?}"
            );
            assert!(image::open(&out)?.width() == 160, "{what}: output");
            std::fs::remove_file(&out)?;
        }
    }
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

/// 16-bit RGB, 8- and 16-bit grey + alpha PNGs come out of `undistort` in the same colour type
/// and depth; with `--border transparent` the alpha of a grey + alpha output is the fill's
/// where nothing was sampled (the full-sphere view's back, which a 185° lens cannot see) and
/// the source's inside.
#[test]
fn undistort_keeps_rgb16_and_grey_alpha_pngs() -> TestResult {
    let d = tmp("layouts");
    let c = calib();
    let photo = image::open(sample_image())?;
    let rgb16 = image::DynamicImage::ImageRgb16(photo.to_rgb16());
    let la8 = image::DynamicImage::ImageLumaA8(photo.to_luma_alpha8());
    let la16 = image::DynamicImage::ImageLumaA16(photo.to_luma_alpha16());
    for (name, img) in [("rgb16", rgb16), ("la8", la8), ("la16", la16)] {
        let input = d.join(format!("{name}.png"));
        img.save(&input)?;
        let out = d.join(format!("{name}.out.png"));
        let r = run(
            &[
                "undistort",
                "--calib",
                s(&c),
                s(&input),
                "-o",
                s(&out),
                "--size",
                "200x150",
                "--view",
                "equirect",
                "--method",
                "exact",
                "--border",
                "transparent",
                "--backend",
                "native",
            ],
            "",
        )?;
        assert!(r.status.success(), "{name}: {}", text(&r.stderr));
        let back = image::open(&out)?;
        assert_eq!(back.color(), img.color(), "{name}: colour type and depth");
        if name == "la8" {
            // The source is opaque: alpha 255 where the view sees the fisheye image (forward,
            // the centre), the fill's (0) where it cannot (the left edge's middle: straight back).
            let la = back.to_luma_alpha8();
            let corner = la.get_pixel(0, 75).0[1];
            let centre = la.get_pixel(100, 75).0[1];
            assert_eq!((corner, centre), (0, 255), "{name}: alpha corner/centre");
        }
    }
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

#[test]
fn lut_footprint_writes_the_singular_values() -> TestResult {
    let d = tmp("lut_footprint");
    let (out, fp) = (d.join("lut.npy"), d.join("footprint.npy"));
    let c = calib();
    let r = run(
        &[
            "lut",
            "--calib",
            s(&c),
            "--view",
            "equirect",
            "--size",
            "300x150",
            "--out",
            s(&out),
            "--footprint",
            s(&fp),
            "--backend",
            "cpu",
        ],
        "",
    )?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    let lut = omniwarp::io::npy::read_lut(&out)?;
    // The footprint file is float32 (H, W, 2), as a LUT is: the same reader reads it.
    let f = omniwarp::io::npy::read_lut(&fp)?;
    assert_eq!((f.width, f.height), (300, 150));
    assert_eq!(
        f.map
            .iter()
            .map(|p| p.map(f32::to_bits))
            .collect::<Vec<_>>(),
        omniwarp::footprint::singular_values(&lut)
            .iter()
            .map(|p| p.map(f32::to_bits))
            .collect::<Vec<_>>()
    );
    // Where the lens sees, major >= minor >= 0; the full sphere minifies somewhere; no source:
    // NaN.
    let mut minified = 0;
    for (p, l) in f.map.iter().zip(&lut.map) {
        if l[0] == omniwarp::image::NO_SOURCE {
            assert!(p[0].is_nan() && p[1].is_nan());
        } else {
            assert!(p[0] >= p[1] && p[1] >= 0.0, "{p:?}");
            minified += usize::from(p[0] > 1.0);
        }
    }
    assert!(minified > 100, "{minified}");
    // --max-footprint out of range is a usage error.
    let img = d.join("in.png");
    omniwarp::io::image::write(
        &omniwarp::ImageBuf::new(1600, 1600, omniwarp::PixelFormat::Gray8)?,
        &img,
    )?;
    for (m, code) in [("0.5", 2), ("65", 2), ("4", 0)] {
        let r = run(
            &[
                "undistort",
                "--calib",
                s(&c),
                s(&img),
                "-o",
                s(&d.join("o.png")),
                "--size",
                "64x48",
                "--interp",
                "area",
                "--max-footprint",
                m,
                "--backend",
                "native",
            ],
            "",
        )?;
        assert_eq!(r.status.code(), Some(code), "{m}: {}", text(&r.stderr));
    }
    std::fs::remove_dir_all(&d)?;
    Ok(())
}
