//! The CLI contract: spellings, formats, exit codes (0 ok, 1 bad data, 2 bad usage), one
//! `error:` line, no driver noise, never a panic.

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

type TestResult = Result<(), Box<dyn std::error::Error>>;

const BIN: &str = env!("CARGO_BIN_EXE_omniwarp");

fn calib() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/matsuren_0/calib_results.txt")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("omniwarp-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Runs the binary with `stdin`, without XDG_RUNTIME_DIR (as on a bare server).
fn run(args: &[&str], stdin: &str) -> std::io::Result<Output> {
    let mut child = Command::new(BIN)
        .args(args)
        .env_remove("XDG_RUNTIME_DIR")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()?;
    let mut input = child.stdin.take().expect("piped stdin");
    let data = stdin.as_bytes().to_vec();
    let writer = std::thread::spawn(move || {
        let _ = input.write_all(&data);
    });
    let out = child.wait_with_output()?;
    let _ = writer.join();
    Ok(out)
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Exit 1 with exactly one line on stderr, starting `error: `.
fn assert_data_error(out: &Output, must_contain: &str) {
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {err}");
    assert_eq!(err.lines().count(), 1, "one line expected: {err:?}");
    assert!(err.starts_with("error: "), "{err:?}");
    assert!(
        err.contains(must_contain),
        "{err:?} should name {must_contain:?}"
    );
}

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
