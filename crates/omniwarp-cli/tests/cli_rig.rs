//! `omniwarp rig` on the bundled synthetic rig: outputs, the library's result, exit codes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

type TestResult = Result<(), Box<dyn std::error::Error>>;

const BIN: &str = env!("CARGO_BIN_EXE_omniwarp");

fn bundled(name: &str) -> String {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("assets/synthetic_rig")
        .join(name)
        .display()
        .to_string()
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("omniwarp-cli-rig-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

fn run(args: &[&str]) -> std::io::Result<Output> {
    Command::new(BIN).arg("rig").args(args).output()
}

fn images() -> Vec<String> {
    ["front", "left", "rear", "right"]
        .iter()
        .map(|n| bundled(&format!("{n}.png")))
        .collect()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn rig_writes_the_libraries_birdseye_and_surround() -> TestResult {
    let rig_file = bundled("rig.toml");
    let imgs = images();
    let out = tmp("birdseye.png");
    let mask = tmp("mask.png");
    let mut args = vec!["--rig", &rig_file];
    args.extend(imgs.iter().map(String::as_str));
    let be_args = [
        &args[..],
        &[
            "-o",
            out.to_str().unwrap(),
            "--mask-out",
            mask.to_str().unwrap(),
            "--backend",
            "cpu",
        ],
    ]
    .concat();
    let o = run(&be_args)?;
    assert!(o.status.success(), "{}", stderr(&o));
    // The same as the library with the file's [birdseye].
    let rig = omniwarp::io::rig_toml::read(&rig_file)?;
    let srcs = imgs
        .iter()
        .map(omniwarp::io::image::read)
        .collect::<Result<Vec<_>, _>>()?;
    let surface = omniwarp::OutputSurface::Birdseye(rig.birdseye.ok_or("no [birdseye]")?);
    let want =
        omniwarp::Engine::Reference.render_rig(&rig, &surface, &srcs, &Default::default())?;
    let got = omniwarp::io::image::read(&out)?;
    assert_eq!(
        got, want.image,
        "the CLI's bird's-eye differs from the library's"
    );
    let m = omniwarp::io::image::read(&mask)?;
    assert_eq!((m.width, m.height), (250, 300));
    assert!(
        m.data.iter().all(|&v| v == 255),
        "the bundled bird's-eye is fully covered"
    );

    let pano = tmp("pano.png");
    let s_args = [
        &args[..],
        &[
            "-o",
            pano.to_str().unwrap(),
            "--view",
            "surround",
            "--projection",
            "cylindrical",
            "--lat",
            "-50,30",
            "--size",
            "360x150",
            "--backend",
            "native",
        ],
    ]
    .concat();
    let o = run(&s_args)?;
    assert!(o.status.success(), "{}", stderr(&o));
    let p = omniwarp::io::image::read(&pano)?;
    assert_eq!((p.width, p.height), (360, 150));
    Ok(())
}

#[test]
fn rig_usage_and_data_errors_exit_2_and_1() -> TestResult {
    let rig_file = bundled("rig.toml");
    let imgs = images();
    let out = tmp("x.png");
    let out = out.to_str().unwrap();
    // Three images for four cameras: usage.
    let o = run(&["--rig", &rig_file, &imgs[0], &imgs[1], &imgs[2], "-o", out])?;
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("3 images for the 4 cameras"),
        "{}",
        stderr(&o)
    );
    // Surround options on the bird's-eye: usage.
    let mut args = vec!["--rig", rig_file.as_str()];
    args.extend(imgs.iter().map(String::as_str));
    let o = run(&[&args[..], &["-o", out, "--radius", "5"]].concat())?;
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // A bad rig file: data error, one line naming the file and key.
    let bad = tmp("bad.toml");
    std::fs::write(&bad, "[[camera]]\nname = \"a\"\ncalib = \"missing.txt\"\n[camera.vehicle_to_camera]\ntranslation = [0, 0, 0]\nrotvec = [0, 0, 0]\n")?;
    let o = run(&["--rig", bad.to_str().unwrap(), &imgs[0], "-o", out])?;
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(
        e.starts_with("error: ")
            && e.contains("bad.toml")
            && e.contains("calib")
            && e.contains("missing.txt"),
        "{e}"
    );
    Ok(())
}

#[test]
fn a_truncated_jpeg_fails_the_rig_unless_allowed() -> TestResult {
    let mut imgs = images();
    let front = image::open(&imgs[0])?.to_rgb8();
    let jpg = tmp("front_cut.jpg");
    let mut bytes = std::io::Cursor::new(Vec::new());
    front.write_to(&mut bytes, image::ImageFormat::Jpeg)?;
    let bytes = bytes.into_inner();
    std::fs::write(&jpg, &bytes[..bytes.len() / 2])?;
    imgs[0] = jpg.display().to_string();
    let out = tmp("cut_birdseye.png").display().to_string();
    let mut args = vec!["--rig".to_string(), bundled("rig.toml")];
    args.extend(imgs);
    args.extend([
        "-o".to_string(),
        out.clone(),
        "--backend".into(),
        "native".into(),
    ]);
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let r = run(&a)?;
    assert_eq!(r.status.code(), Some(1), "{}", stderr(&r));
    assert!(
        stderr(&r).contains("front_cut.jpg: truncated or corrupt JPEG"),
        "{}",
        stderr(&r)
    );
    let mut a = a.clone();
    a.push("--allow-truncated");
    let r = run(&a)?;
    assert!(r.status.success(), "{}", stderr(&r));
    let warnings = stderr(&r)
        .lines()
        .filter(|l| l.starts_with("warning: "))
        .count();
    assert_eq!(warnings, 1, "{}", stderr(&r));
    assert!(Path::new(&out).exists());
    Ok(())
}
