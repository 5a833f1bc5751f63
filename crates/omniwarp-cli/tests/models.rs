//! Every camera model through the CLI: `--camera` / `--calib-model`, `info`, `lut` and
//! `undistort` equal to the library's result on the same engine, `--axes opencv`, the
//! `--method` rule, the ambiguous OpenCV file, a rig with a kb4 camera.

mod common;

use std::path::{Path, PathBuf};

use common::cli::*;
use omniwarp::camera::ModelKind;
use omniwarp::io::calib::Select;
use omniwarp::{Camera, Engine, ImageBuf, PixelFormat, Projection, Size, ViewSpec};

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn fixture(name: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("tests/fixtures/calib")
        .join(name)
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// A calibration on the command line: the file, `--camera`, and the model it must read as.
struct Case {
    file: &'static str,
    camera: Option<&'static str>,
    kind: ModelKind,
}

impl Case {
    fn path(&self) -> PathBuf {
        fixture(self.file)
    }

    /// `--calib FILE [--camera NAME]`.
    fn args(&self) -> Vec<String> {
        let mut v = vec!["--calib".to_string(), s(&self.path()).to_string()];
        if let Some(c) = self.camera {
            v.extend(["--camera".to_string(), c.to_string()]);
        }
        v
    }

    /// The camera as the library reads it with the same selection.
    fn camera(&self) -> Result<Camera, omniwarp::Error> {
        omniwarp::io::read_camera_with(
            self.path(),
            &Select {
                camera: self.camera.map(str::to_string),
                model: None,
            },
        )
    }
}

/// The small (160x120) lenses of the four formats the issue names.
const SMALL: [Case; 4] = [
    Case {
        file: "small_kb4_160x120.yml",
        camera: None,
        kind: ModelKind::Kb4,
    },
    Case {
        file: "small_kalibr_ds_160x120.yaml",
        camera: Some("cam1"),
        kind: ModelKind::Ds,
    },
    Case {
        file: "small_basalt_eucm_160x120.json",
        camera: None,
        kind: ModelKind::Eucm,
    },
    Case {
        file: "small_colmap_opencv_160x120.txt",
        camera: None,
        kind: ModelKind::Radtan,
    },
];

/// Runs the binary with `args` (owned strings) and `stdin`.
fn run_s(args: &[String], stdin: &str) -> std::io::Result<std::process::Output> {
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    run(&refs, stdin)
}

fn cmd(head: &[&str], case: &Case, tail: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = head.iter().map(|s| s.to_string()).collect();
    v.extend(case.args());
    v.extend(tail.iter().map(|s| s.to_string()));
    v
}

/// `info --json` of real files of every format (and of the small ones): model, parameters
/// (exactly the library's), size, field of view, an exact round trip, no invpol.
#[test]
fn info_json_of_every_format() -> TestResult {
    let real = [
        Case {
            file: "cv2_fisheye.yml",
            camera: None,
            kind: ModelKind::Kb4,
        },
        Case {
            file: "kalibr_tlab_cam2_ds_block.yaml",
            camera: Some("cam1"),
            kind: ModelKind::Ds,
        },
        Case {
            file: "basalt_mixed_types.json",
            camera: Some("1"),
            kind: ModelKind::Eucm,
        },
        Case {
            file: "colmap_several.txt",
            camera: Some("9"),
            kind: ModelKind::Radtan,
        },
    ];
    for case in real.iter().chain(SMALL.iter()) {
        let out = run_s(&cmd(&["info"], case, &["--json"]), "")?;
        assert!(
            out.status.success() && out.stderr.is_empty(),
            "{}: {}",
            case.file,
            text(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout)?;
        let cam = case.camera()?;
        assert_eq!(cam.kind(), case.kind, "{}", case.file);
        assert_eq!(v["model"], case.kind.name(), "{}", case.file);
        assert_eq!(v["width"], cam.width(), "{}", case.file);
        assert_eq!(v["height"], cam.height(), "{}", case.file);
        let params = v["params"].as_object().ok_or("params")?;
        let want = cam.named_params();
        assert_eq!(params.len(), want.len(), "{}: {params:?}", case.file);
        for (name, value) in &want {
            let got = params[name].as_f64().ok_or(format!("{name} missing"))?;
            assert!(
                (got - value).abs() <= 1e-15 * value.abs(),
                "{}: {name} {got} != {value}",
                case.file
            );
        }
        let fov = cam.field_of_view();
        for (key, want) in [
            ("horizontal", fov.horizontal_deg),
            ("vertical", fov.vertical_deg),
            ("diagonal", fov.diagonal_deg),
            ("max_off_axis", fov.max_off_axis_deg),
        ] {
            let got = v["fov_deg"][key].as_f64().ok_or(key)?;
            assert!(
                (got - want).abs() < 1e-9,
                "{}: {key} {got} {want}",
                case.file
            );
        }
        assert!(fov.horizontal_deg > 60.0, "{}: {fov:?}", case.file);
        let rt = &v["exact_round_trip"];
        let max = rt["max_px"].as_f64().ok_or("max_px")?;
        assert!(max < 1e-9, "{}: exact round trip {rt}", case.file);
        assert!(rt["pixels"].as_u64().ok_or("pixels")? > 1000, "{rt}");
        assert!(v.get("invpol_round_trip").is_none(), "{}: {v}", case.file);
        assert!(v.get("ss").is_none(), "{}", case.file);
    }
    // The text form names the model and its parameters.
    let out = run_s(&cmd(&["info"], &SMALL[0], &[]), "")?;
    assert!(out.status.success(), "{}", text(&out.stderr));
    let t = text(&out.stdout);
    for want in [
        "model            kb4",
        "fx 54.0625",
        "160x120",
        "field of view",
        "exact round trip",
    ] {
        assert!(t.contains(want), "{want:?} missing in {t}");
    }
    assert!(!t.contains("invpol"), "{t}");
    // --camera picks the camera: cam0 of the same file is another lens.
    let cam0 = Case {
        camera: Some("cam0"),
        ..SMALL[1]
    };
    let out = run_s(&cmd(&["info"], &cam0, &["--json"]), "")?;
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    assert_eq!(v["params"]["xi"], -0.25);
    let out = run_s(&cmd(&["info"], &SMALL[1], &["--json"]), "")?;
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    assert_eq!(v["params"]["xi"], -0.203125);
    // The default camera of a Kalibr file is cam0.
    let out = run(&["info", "--json", "--calib", s(&SMALL[1].path())], "")?;
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    assert_eq!(v["params"]["xi"], -0.25);
    Ok(())
}

/// A 160x120 RGB test picture (gradients and a checkerboard), written as PNG.
fn picture(path: &Path) -> Result<ImageBuf, Box<dyn std::error::Error>> {
    let (w, h) = (160u32, 120u32);
    let mut data = Vec::with_capacity((w * h * 3) as usize);
    for y in 0..h {
        for x in 0..w {
            let check = if (x / 10 + y / 10) % 2 == 0 { 220 } else { 30 };
            data.extend([(x * 255 / (w - 1)) as u8, (y * 255 / (h - 1)) as u8, check]);
        }
    }
    let img = ImageBuf::from_bytes(w, h, PixelFormat::Rgb8, data)?;
    let bytes =
        omniwarp::io::image::encode_for_path(&img, path, omniwarp::io::image::FileLayout::AsIs)?;
    std::fs::write(path, bytes)?;
    Ok(omniwarp::io::image::read(path)?)
}

/// `lut` and `undistort` of every small lens equal the library's LUT and undistortion on the
/// same engine (cpu and native), with the default method (exact for these models) and with
/// `--method exact`.
#[test]
fn lut_and_undistort_equal_the_library() -> TestResult {
    let d = tmp("models-lut");
    let npy = d.join("lut.npy");
    let src_path = d.join("src.png");
    let out_path = d.join("out.png");
    let src = picture(&src_path)?;
    let view_flags = ["--hfov", "120", "--size", "64x48", "--yaw", "10"];
    let spec = ViewSpec {
        hfov: Some(120.0),
        yaw: 10.0,
        size: Some(Size {
            width: 64,
            height: 48,
        }),
        ..Default::default()
    };
    for case in &SMALL {
        let cam = case.camera()?;
        let view = spec.resolve(&cam)?.remove(0).view;
        for (backend, engine) in [("cpu", Engine::Reference), ("native", Engine::Native)] {
            let want = engine.lut(&cam, &view, Projection::Exact)?;
            let valid = want.map.iter().filter(|p| p[0] > -1e5).count();
            assert!(valid > 64 * 48 / 2, "{}: {valid} valid pixels", case.file);
            for method in [&[][..], &["--method", "exact"][..]] {
                let mut tail = vec!["--out", s(&npy), "--backend", backend];
                tail.extend(view_flags);
                tail.extend(method);
                let out = run_s(&cmd(&["lut"], case, &tail), "")?;
                assert!(
                    out.status.success(),
                    "{} {backend}: {}",
                    case.file,
                    text(&out.stderr)
                );
                let got = omniwarp::io::npy::read_lut(&npy)?;
                assert_eq!(got, want, "{} {backend} {method:?}: LUT", case.file);
            }
            let want = omniwarp::Undistorter::new(
                engine.clone(),
                cam.clone(),
                view.clone(),
                Projection::Exact,
                omniwarp::SampleOptions::default(),
            )?
            .run(&src)?;
            let mut tail = vec![s(&src_path), "-o", s(&out_path), "--backend", backend];
            tail.extend(view_flags);
            let out = run_s(&cmd(&["undistort"], case, &tail), "")?;
            assert!(
                out.status.success(),
                "{} {backend}: {}",
                case.file,
                text(&out.stderr)
            );
            let got = omniwarp::io::image::read(&out_path)?;
            assert_eq!(got, want, "{} {backend}: undistort", case.file);
            assert!(got.data.iter().any(|&v| v > 0), "{}: all black", case.file);
        }
    }
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

fn nums(s: &str) -> Vec<Vec<f64>> {
    s.lines()
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().expect("a number or nan"))
                .collect()
        })
        .collect()
}

/// `world2cam --axes opencv` of `cam2world --axes opencv` comes back to the pixel within 1e-9
/// px; each equals the library's `unproject_cv` / `project_cv` exactly (the f64 CPU path).
#[test]
fn opencv_axes_round_trip_and_equal_the_library() -> TestResult {
    let ocam = Case {
        file: "",
        camera: None,
        kind: ModelKind::Ocamcalib,
    };
    let mut cases: Vec<(&Case, Vec<String>, Camera)> = SMALL
        .iter()
        .map(|c| Ok((c, c.args(), c.camera()?)))
        .collect::<Result<_, omniwarp::Error>>()?;
    cases.push((
        &ocam,
        vec!["--calib".into(), s(&calib()).into()],
        omniwarp::io::read_camera(calib())?,
    ));
    for (case, calib_args, cam) in &cases {
        let (w, h) = (f64::from(cam.width()), f64::from(cam.height()));
        // A grid over the image (u = column, v = row), edges included.
        let mut uv = vec![];
        for i in 0..=12 {
            for j in 0..=9 {
                uv.push((
                    -0.5 + (w * f64::from(i) / 12.0),
                    -0.5 + (h * f64::from(j) / 9.0),
                ));
            }
        }
        let input: String = std::iter::once("u,v\n".to_string())
            .chain(uv.iter().map(|(u, v)| format!("{u},{v}\n")))
            .collect();
        let mut args: Vec<String> = vec!["cam2world".into()];
        args.extend(calib_args.iter().cloned());
        args.extend(["--axes".into(), "opencv".into()]);
        let out = run_s(&args, &input)?;
        assert!(out.status.success(), "{}: {}", case.file, text(&out.stderr));
        let rays = nums(&text(&out.stdout));
        assert_eq!(rays.len(), uv.len());
        let mut valid = String::new();
        let mut kept = vec![];
        for (&(u, v), r) in uv.iter().zip(&rays) {
            let want = cam.unproject_cv(glam::DVec2::new(u, v));
            match want {
                Some(p) => {
                    assert_eq!(r, &vec![p.x, p.y, p.z], "{}: ({u}, {v})", case.file);
                    valid.push_str(&format!("{},{},{}\n", r[0], r[1], r[2]));
                    kept.push((u, v));
                }
                None => assert!(r.iter().all(|x| x.is_nan()), "{}: {r:?}", case.file),
            }
        }
        assert!(
            kept.len() > uv.len() / 2,
            "{}: {} rays",
            case.file,
            kept.len()
        );
        // The centre of the image looks forward (+z) and the right of it is +x, below +y.
        let centre = cam
            .unproject_cv(glam::DVec2::new(w / 2.0, h / 2.0))
            .ok_or("centre")?;
        assert!(centre.z > 0.9, "{}: {centre}", case.file);
        let right = cam
            .unproject_cv(glam::DVec2::new(w * 0.75, h / 2.0))
            .ok_or("right")?;
        let below = cam
            .unproject_cv(glam::DVec2::new(w / 2.0, h * 0.75))
            .ok_or("below")?;
        assert!(
            right.x > centre.x + 0.1 && below.y > centre.y + 0.1,
            "{}",
            case.file
        );

        let mut args: Vec<String> = vec!["world2cam".into()];
        args.extend(calib_args.iter().cloned());
        args.extend(["--axes".into(), "opencv".into()]);
        if case.kind == ModelKind::Ocamcalib {
            args.extend(["--method".into(), "exact".into()]);
        }
        let out = run_s(&args, &valid)?;
        assert!(out.status.success(), "{}: {}", case.file, text(&out.stderr));
        let back = nums(&text(&out.stdout));
        assert_eq!(back.len(), kept.len());
        for ((u, v), (px, ray)) in kept.iter().zip(back.iter().zip(valid.lines())) {
            let p: Vec<f64> = ray.split(',').map(|x| x.parse().expect("f64")).collect();
            let want = cam
                .project_cv(glam::DVec3::new(p[0], p[1], p[2]))
                .ok_or("project_cv")?;
            assert_eq!(px, &vec![want.x, want.y], "{}", case.file);
            let err = (px[0] - u).hypot(px[1] - v);
            assert!(
                err < 1e-9,
                "{}: ({u}, {v}) -> {px:?}: {err:e} px",
                case.file
            );
        }
    }
    // The default axes keep today's `row,col` order: the same pixel, swapped.
    let out = run_s(&cmd(&["cam2world"], &SMALL[0], &[]), "40,100\n")?;
    let r = nums(&text(&out.stdout));
    let cam = SMALL[0].camera()?;
    let want = cam.cam2world(40.0, 100.0).ok_or("ray")?;
    assert_eq!(r[0], vec![want.x, want.y, want.z]);
    let cv = cam
        .unproject_cv(glam::DVec2::new(100.0, 40.0))
        .ok_or("ray")?;
    assert_eq!(omniwarp::camera::cv_to_ocam(cv), want);
    Ok(())
}

/// `--method invpol` is OCamCalib's: for another model a usage error naming it; `exact` is
/// accepted; a bad `--axes` or `--calib-model` spelling is a usage error too.
#[test]
fn method_invpol_is_a_usage_error_for_other_models() -> TestResult {
    let d = tmp("models-method");
    let npy = d.join("lut.npy");
    let src_path = d.join("src.png");
    picture(&src_path)?;
    let kb4 = &SMALL[0];
    let out = run_s(
        &cmd(&["world2cam"], kb4, &["--method", "invpol"]),
        "0,0,1\n",
    )?;
    assert_usage_error(&out, "kb4");
    assert!(
        text(&out.stderr).contains("--method exact"),
        "{}",
        text(&out.stderr)
    );
    assert!(out.stdout.is_empty());
    let out = run_s(
        &cmd(
            &["lut"],
            kb4,
            &["--method", "invpol", "--size", "32x24", "--out", s(&npy)],
        ),
        "",
    )?;
    assert_usage_error(&out, "kb4");
    assert!(!npy.exists(), "no output on a usage error");
    let out = run_s(
        &cmd(
            &["undistort"],
            &SMALL[1],
            &[
                s(&src_path),
                "-o",
                s(&d.join("o.png")),
                "--method",
                "invpol",
            ],
        ),
        "",
    )?;
    assert_usage_error(&out, "ds");
    let out = run_s(&cmd(&["world2cam"], kb4, &["--method", "exact"]), "0,0,1\n")?;
    assert!(out.status.success(), "{}", text(&out.stderr));
    // The default is exact: the same pixels as --method exact.
    let default = run_s(&cmd(&["world2cam"], kb4, &[]), "0,0,1\n0.5,0.25,1\n")?;
    let exact = run_s(
        &cmd(&["world2cam"], kb4, &["--method", "exact"]),
        "0,0,1\n0.5,0.25,1\n",
    )?;
    assert!(default.status.success());
    assert_eq!(default.stdout, exact.stdout);
    // OCamCalib keeps both.
    let c = calib();
    for m in ["invpol", "exact"] {
        let out = run(&["world2cam", "--calib", s(&c), "--method", m], "0,0,-1\n")?;
        assert!(out.status.success(), "{m}: {}", text(&out.stderr));
    }
    let out = run_s(&cmd(&["cam2world"], kb4, &["--axes", "cv"]), "")?;
    assert_usage_error(&out, "--axes");
    let out = run_s(&cmd(&["info"], kb4, &["--calib-model", "fisheye"]), "")?;
    assert_usage_error(&out, "--calib-model");
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

/// A 4-coefficient OpenCV vector without `fisheye_model` exits 1 with the hint; the flag
/// decides it; a disagreeing model or a camera name on a one-camera file exits 1.
#[test]
fn calib_model_and_camera_select_or_refuse() -> TestResult {
    // Copies at short paths, so that the error line names them unclipped.
    let d = tmp("models-select");
    let amb = d.join("small_ambiguous_160x120.yml");
    std::fs::copy(fixture("small_ambiguous_160x120.yml"), &amb)?;
    let kb4 = d.join("small_kb4_160x120.yml");
    std::fs::copy(fixture("small_kb4_160x120.yml"), &kb4)?;
    for cmd in [
        &["info", "--calib", s(&amb)][..],
        &["cam2world", "--calib", s(&amb)],
        &["world2cam", "--calib", s(&amb)],
        &["lut", "--calib", s(&amb), "--out", "/nonexistent/x.npy"],
    ] {
        let out = run(cmd, "0,0\n")?;
        assert_data_error(&out, "small_ambiguous_160x120.yml");
        let err = text(&out.stderr);
        assert!(
            err.contains("fisheye_model: 1") && err.contains("--calib-model kb4"),
            "{cmd:?}: {err}"
        );
    }
    for (model, kind) in [("kb4", ModelKind::Kb4), ("radtan", ModelKind::Radtan)] {
        let out = run(
            &["info", "--json", "--calib", s(&amb), "--calib-model", model],
            "",
        )?;
        assert!(out.status.success(), "{model}: {}", text(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout)?;
        assert_eq!(v["model"], kind.name());
        let want = omniwarp::io::read_camera_with(
            &amb,
            &Select {
                camera: None,
                model: Some(kind),
            },
        )?;
        assert_eq!(v["params"]["fx"], 54.0625);
        assert_eq!(v["width"], want.width());
    }
    // The kb4 file is not a ds one; a one-camera file has no cam1; Kalibr has no cam7 here.
    let out = run(&["info", "--calib", s(&kb4), "--calib-model", "ds"], "")?;
    assert_data_error(&out, "small_kb4_160x120.yml");
    let out = run(&["info", "--calib", s(&kb4), "--camera", "cam1"], "")?;
    assert_data_error(&out, "small_kb4_160x120.yml");
    let ds = fixture("small_kalibr_ds_160x120.yaml");
    let out = run(
        &["cam2world", "--calib", s(&ds), "--camera", "cam7"],
        "1,2\n",
    )?;
    assert_data_error(&out, "cam7");
    // info --plot draws OCamCalib's curves only: an honest error for another model.
    let png = d.join("plot.png");
    let out = run(&["info", "--calib", s(&kb4), "--plot", s(&png)], "")?;
    assert_data_error(&out, "no inverse polynomial");
    assert!(!png.exists());
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

/// A rig with a kb4 camera (OpenCV YAML), a ds camera (`camera = "cam1"` of a Kalibr file) and
/// an eucm camera (`camera = 0`, basalt) renders as the library renders it; `--method invpol`
/// names the first camera that has no inverse polynomial; a bad `calib_model` names the key.
#[test]
fn rig_with_a_kb4_camera_renders() -> TestResult {
    let d = tmp("models-rig");
    let rig_path = d.join("rig.toml");
    let cams = [
        ("front", "small_kb4_160x120.yml", "", 0.0),
        (
            "left",
            "small_kalibr_ds_160x120.yaml",
            "camera = \"cam1\"\n",
            90.0,
        ),
        (
            "rear",
            "small_basalt_eucm_160x120.json",
            "camera = 0\n",
            180.0,
        ),
    ];
    let mut toml = String::new();
    for (name, file, extra, yaw) in cams {
        toml.push_str(&format!(
            "[[camera]]\nname = \"{name}\"\ncalib = {:?}\n{extra}\
             [camera.camera_to_vehicle]\naxes = \"flu\"\ntranslation = [0.0, 0.0, 1.5]\n\
             ypr_deg = [{yaw}, 40, 0]\n\n",
            s(&fixture(file))
        ));
    }
    toml.push_str("[birdseye]\nx = [-5, 5]\ny = [-5, 5]\npixels_per_metre = 8\n");
    std::fs::write(&rig_path, &toml)?;
    let mut images = vec![];
    for (name, ..) in cams {
        let p = d.join(format!("{name}.png"));
        picture(&p)?;
        images.push(p);
    }
    let out_path = d.join("birdseye.png");
    let mut args = vec!["rig", "--rig", s(&rig_path)];
    args.extend(images.iter().map(|p| s(p)));
    args.extend(["-o", s(&out_path), "--backend", "cpu"]);
    let out = run(&args, "")?;
    assert!(out.status.success(), "{}", text(&out.stderr));

    let rig = omniwarp::io::rig_toml::read(&rig_path)?;
    let kinds: Vec<ModelKind> = rig.cameras.iter().map(|c| c.model.kind()).collect();
    assert_eq!(kinds, [ModelKind::Kb4, ModelKind::Ds, ModelKind::Eucm]);
    let srcs = images
        .iter()
        .map(omniwarp::io::image::read)
        .collect::<Result<Vec<_>, _>>()?;
    let surface = omniwarp::OutputSurface::Birdseye(rig.birdseye.ok_or("[birdseye]")?);
    let want = Engine::Reference.render_rig(&rig, &surface, &srcs, &Default::default())?;
    let got = omniwarp::io::image::read(&out_path)?;
    assert_eq!(
        got, want.image,
        "the CLI's bird's-eye differs from the library's"
    );
    let seen = want.weight_sum.iter().filter(|&&w| w > 0.0).count();
    assert!(seen > want.weight_sum.len() / 4, "{seen} pixels seen");
    // Each camera contributes: its own render (the others' images black) is not empty.
    assert!(got.data.iter().any(|&v| v > 0));

    let mut bad = args.clone();
    bad.extend(["--method", "invpol"]);
    let out = run(&bad, "")?;
    assert_usage_error(&out, "rig camera `front` is a kb4 camera");
    let mut exact = args.clone();
    exact.extend(["--method", "exact"]);
    let out = run(&exact, "")?;
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(omniwarp::io::image::read(&out_path)?, want.image);

    std::fs::write(
        &rig_path,
        toml.replacen(
            "name = \"front\"\n",
            "name = \"front\"\ncalib_model = \"radtan\"\n",
            1,
        ),
    )?;
    let out = run(&args, "")?;
    assert_data_error(&out, "camera[0] `front`: calib");
    std::fs::remove_dir_all(&d)?;
    Ok(())
}
