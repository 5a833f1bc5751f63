//! `omniwarp stream`: a video made with ffmpeg goes through frame by frame; each output frame
//! equals the library's one-shot undistortion of its input with that frame's pose; the end of
//! input, a short last frame and a closed stdout end as documented.

mod common;

use omniwarp::Camera;
use std::io::{Read, Write};
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

use omniwarp::image::{ImageBuf, SampleOptions};
use omniwarp::realtime::{frame_time, PosePath};
use omniwarp::{Engine, Pinhole, Projection, View, SO3};

type TestResult = Result<(), Box<dyn std::error::Error>>;

const BIN: &str = env!("CARGO_BIN_EXE_omniwarp");

/// Set to 1 (CI does) to make a missing ffmpeg a failure instead of a skip.
const REQUIRE_FFMPEG_ENV: &str = "OMNIWARP_REQUIRE_FFMPEG";

/// Frames of the test video.
const FRAMES: usize = 6;
/// The frame size: the sample calibration (1600 x 1600) at 1/10 scale.
const SIDE: u32 = 160;
/// The view on the command line and its twin below.
const OUT: (u32, u32) = (96, 64);
const HFOV_DEG: f64 = 100.0;
const PAN_RATE: &str = "15";
const FPS: &str = "10";

fn calib() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("assets/matsuren_0/calib_results.txt")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("omniwarp-stream-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn model() -> omniwarp::Result<Camera> {
    omniwarp::assets::sample_camera().scaled(f64::from(SIDE) / 1600.0, SIDE, SIDE)
}

/// Frame `k` of the test video: the procedural scene through the fisheye, turning 4° a frame.
fn frame(model: &Camera, k: usize) -> ImageBuf {
    let turn = SO3::exp(glam::DVec3::new(0.0, 0.0, (4.0 * k as f64).to_radians()));
    common::render(SIDE, SIDE, |r, c| {
        model.cam2world(r, c).map(|ray| turn.act(ray))
    })
}

/// The arguments that give the view below (plus `extra`).
fn stream_args<'a>(calib: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "stream",
        "--calib",
        calib,
        "--size",
        "160x160",
        "--pix-fmt",
        "rgb24",
        "--out-size",
        "96x64",
        "--hfov",
        "100",
        "--pitch",
        "10",
        "--pan-rate",
        PAN_RATE,
        "--fps",
        FPS,
    ];
    v.extend_from_slice(extra);
    v
}

/// The one-shot output of frame `k` on `backend`, with the pose the stream gives it.
fn expected(
    backend: &Engine,
    model: &Camera,
    src: &ImageBuf,
    k: usize,
) -> omniwarp::Result<ImageBuf> {
    let base = omniwarp::view::rotation_from_ypr(0.0, 10f64.to_radians(), 0.0);
    let path = PosePath::pan_rate(PAN_RATE.parse().unwrap_or_default())?;
    let rotation = path.rotation_at(frame_time(k as u64, FPS.parse().unwrap_or(1.0))) * base;
    let view = View::pinhole(
        Pinhole::from_hfov(OUT.0, OUT.1, HFOV_DEG.to_radians())?,
        OUT.0,
        OUT.1,
    )?
    .rotated(rotation);
    backend.undistort(
        model,
        &view,
        Projection::Invpol,
        src,
        &SampleOptions::default(),
    )
}

fn have_ffmpeg() -> bool {
    let ok = Command::new("ffmpeg")
        .arg("-version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        if std::env::var(REQUIRE_FFMPEG_ENV).is_ok_and(|v| v == "1") {
            panic!("{REQUIRE_FFMPEG_ENV}=1 but ffmpeg is missing");
        }
        eprintln!("skipping the ffmpeg test: no ffmpeg (apt-get install ffmpeg)");
    }
    ok
}

/// Runs the binary with `input` on stdin (fed by a thread), collecting stdout and stderr.
fn run_with_input(args: &[&str], input: Vec<u8>) -> std::io::Result<Output> {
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

fn check_frames(
    backend: &Engine,
    model: &Camera,
    inputs: &[ImageBuf],
    stdout: &[u8],
) -> TestResult {
    let frame_bytes = (OUT.0 * OUT.1 * 3) as usize;
    assert_eq!(
        stdout.len(),
        inputs.len() * frame_bytes,
        "{} frames of {frame_bytes} bytes expected, got {} bytes",
        inputs.len(),
        stdout.len()
    );
    for (k, (src, got)) in inputs
        .iter()
        .zip(stdout.chunks_exact(frame_bytes))
        .enumerate()
    {
        let want = expected(backend, model, src, k)?;
        let diff = want.data.iter().zip(got).filter(|(a, b)| a != b).count();
        assert_eq!(
            diff,
            0,
            "{}: frame {k}: {diff} bytes differ from the one-shot",
            backend.name()
        );
    }
    Ok(())
}

#[test]
fn an_ffmpeg_video_goes_through_frame_by_frame() -> TestResult {
    if !have_ffmpeg() {
        return Ok(());
    }
    let model = model()?;
    let frames: Vec<ImageBuf> = (0..FRAMES).map(|k| frame(&model, k)).collect();
    let dir = tmp("ffmpeg");
    let raw: Vec<u8> = frames.iter().flat_map(|f| f.data.iter().copied()).collect();
    let video = dir.join("fisheye.mkv");
    // Encode losslessly (FFV1), as a camera recording would arrive.
    let mut enc = Command::new("ffmpeg")
        .args([
            "-v", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", "160x160",
        ])
        .args(["-r", FPS, "-i", "-", "-c:v", "ffv1"])
        .arg(&video)
        .stdin(Stdio::piped())
        .spawn()?;
    enc.stdin.take().ok_or("ffmpeg stdin")?.write_all(&raw)?;
    assert!(
        enc.wait()?.success(),
        "ffmpeg could not encode the test video"
    );
    // Decode with ffmpeg straight into omniwarp stream, as the README shows.
    let calib = calib();
    let calib = calib.to_str().ok_or("calib path")?;
    let mut dec = Command::new("ffmpeg")
        .args(["-v", "error", "-i"])
        .arg(&video)
        .args(["-f", "rawvideo", "-pix_fmt", "rgb24", "-"])
        .stdout(Stdio::piped())
        .spawn()?;
    let decoded = dec.stdout.take().ok_or("ffmpeg stdout")?;
    let out = Command::new(BIN)
        .args(stream_args(calib, &["--backend", "native"]))
        .stdin(Stdio::from(decoded))
        .output()?;
    assert!(
        dec.wait()?.success(),
        "ffmpeg could not decode the test video"
    );
    assert!(
        out.status.success(),
        "stream failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "stderr without --verbose: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    check_frames(&Engine::Native, &model, &frames, &out.stdout)?;
    // The same stream on the GPU (lavapipe in CI), fed from memory, both modes.
    if common::gpu_engine().is_some() {
        for mode in ["fused", "lut"] {
            let out = run_with_input(
                &stream_args(calib, &["--backend", "gpu", "--mode", mode, "--verbose"]),
                raw.clone(),
            )?;
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "stream --backend gpu failed: {err}");
            assert!(
                err.contains(&format!("stream: {FRAMES} frames")),
                "summary: {err}"
            );
            check_frames(
                &common::gpu_engine().expect("gpu"),
                &model,
                &frames,
                &out.stdout,
            )?;
        }
    }
    Ok(())
}

#[test]
fn a_short_last_frame_is_an_error_naming_it() -> TestResult {
    let model = model()?;
    let frames: Vec<ImageBuf> = (0..2).map(|k| frame(&model, k)).collect();
    let mut raw: Vec<u8> = frames.iter().flat_map(|f| f.data.iter().copied()).collect();
    raw.extend_from_slice(&frames[0].data[..1000]);
    let calib = calib();
    let out = run_with_input(
        &stream_args(calib.to_str().ok_or("path")?, &["--backend", "native"]),
        raw,
    )?;
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "one error line: {err}");
    assert!(
        err.starts_with("error: frame 2 (0-based) is short: got 1000 of 76800 bytes"),
        "{err}"
    );
    // The whole frames before it were written.
    check_frames(&Engine::Native, &model, &frames, &out.stdout)
}

#[test]
fn end_of_input_at_a_frame_boundary_is_a_clean_end() -> TestResult {
    let calib = calib();
    let calib = calib.to_str().ok_or("path")?;
    let empty = run_with_input(&stream_args(calib, &["--backend", "native"]), vec![])?;
    assert!(empty.status.success() && empty.stdout.is_empty() && empty.stderr.is_empty());
    // Gray frames, default output size (the frame size), no pose path.
    let gray = vec![128u8; (SIDE * SIDE * 3) as usize];
    let out = run_with_input(
        &[
            "stream",
            "--calib",
            calib,
            "--size",
            "160x160",
            "--pix-fmt",
            "gray",
            "--backend",
            "native",
        ],
        gray,
    )?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        out.stdout.len(),
        (SIDE * SIDE * 3) as usize,
        "3 gray frames of 160x160"
    );
    Ok(())
}

#[test]
fn a_closed_stdout_ends_quietly() -> TestResult {
    let calib = calib();
    let args = stream_args(calib.to_str().ok_or("path")?, &["--backend", "native"]);
    let mut child = Command::new(BIN)
        .args(&args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()?;
    let mut stdin = child.stdin.take().ok_or("stdin")?;
    // Far more input than will be read: the stream must stop when stdout closes.
    let feeder = std::thread::spawn(move || {
        let frame = vec![7u8; (SIDE * SIDE * 3) as usize];
        for _ in 0..2000 {
            if stdin.write_all(&frame).is_err() {
                break;
            }
        }
    });
    let mut stdout = child.stdout.take().ok_or("stdout")?;
    let mut first = vec![0u8; 100];
    stdout.read_exact(&mut first)?;
    drop(stdout);
    let out = child.wait_with_output()?;
    let _ = feeder.join();
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(())
}

#[test]
fn bad_arguments_are_usage_errors() -> TestResult {
    let calib = calib();
    let calib = calib.to_str().ok_or("path")?;
    let dir = tmp("args");
    let bad_csv = dir.join("bad.csv");
    std::fs::write(&bad_csv, "t,yaw,pitch,roll\n0,1,2,3\n1,oops,0,0\n")?;
    let bad_csv = bad_csv.to_str().ok_or("path")?.to_string();
    let cases: [(&[&str], i32, &str); 5] = [
        (&["--size", "100x50"], 2, "the calibration is for 1600x1600"),
        (&["--faces", "cube"], 2, "--faces does not apply to stream"),
        (&["--fps", "0"], 2, "--fps 0"),
        (
            &["--path", &bad_csv, "--size", "160x160"],
            1,
            "bad.csv:3: yaw",
        ),
        (&["--pix-fmt", "yuv420p"], 2, "yuv420p"),
    ];
    for (extra, code, want) in cases {
        let mut args = vec!["stream", "--calib", calib];
        args.extend_from_slice(extra);
        let out = run_with_input(&args, vec![])?;
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{extra:?}: {err}");
        assert!(err.contains(want), "{extra:?}: {err}");
        assert!(err.starts_with("error:"), "{extra:?}: {err}");
    }
    Ok(())
}

#[test]
fn a_keyframe_path_turns_the_view_frame_by_frame() -> TestResult {
    let model = model()?;
    let frames: Vec<ImageBuf> = (0..5).map(|k| frame(&model, k)).collect();
    let raw: Vec<u8> = frames.iter().flat_map(|f| f.data.iter().copied()).collect();
    let dir = tmp("path");
    let csv = dir.join("ptz.csv");
    // Frames at 0, 0.1, ... 0.4 s: two between the keyframes, the last two held at the end.
    std::fs::write(
        &csv,
        "# pan right, tilt down\nt,yaw,pitch,roll\n0,20,0,0\n0.25,-20,15,5\n",
    )?;
    let calib = calib();
    let args = [
        "stream",
        "--calib",
        calib.to_str().ok_or("path")?,
        "--size",
        "160x160",
        "--out-size",
        "96x64",
        "--hfov",
        "100",
        "--path",
        csv.to_str().ok_or("path")?,
        "--fps",
        "10",
        "--backend",
        "native",
        "--interp",
        "bicubic",
    ];
    let out = run_with_input(&args, raw)?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let path = omniwarp::io::pose_csv::read(&csv)?;
    let view = View::pinhole(
        Pinhole::from_hfov(OUT.0, OUT.1, HFOV_DEG.to_radians())?,
        OUT.0,
        OUT.1,
    )?;
    let opts = SampleOptions {
        interp: omniwarp::Interp::Bicubic,
        ..Default::default()
    };
    let n = (OUT.0 * OUT.1 * 3) as usize;
    assert_eq!(out.stdout.len(), 5 * n, "5 frames");
    let mut previous: Option<&[u8]> = None;
    for (k, got) in out.stdout.chunks_exact(n).enumerate() {
        let v = view
            .clone()
            .rotated(path.rotation_at(frame_time(k as u64, 10.0)));
        let want = Engine::Native.undistort(&model, &v, Projection::Invpol, &frames[k], &opts)?;
        assert!(
            want.data == got,
            "frame {k} differs from the one-shot of its keyframe pose"
        );
        if let Some(p) = previous {
            assert!(p != got, "frame {k} should differ from frame {}", k - 1);
        }
        previous = Some(got);
    }
    Ok(())
}
