//! `omniwarp::io::calib`: every calibration format from real files (tests/fixtures/calib/,
//! see its README) and the variants, every parsed value asserted exactly (f64 `==`), and the
//! error cases by their message.

// The expected values are spelled as the files spell them (rustc rounds a literal correctly,
// as the readers must), digits past f64's included.
#![allow(clippy::excessive_precision)]

use std::path::{Path, PathBuf};

use omniwarp::camera::{DoubleSphere, Eucm, Fov, Kb4, Mei, Radtan, Ucm};
use omniwarp::io::calib::{self, Select};
use omniwarp::{LensParams, ModelKind};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/calib")
        .join(name)
}

fn read(name: &str) -> LensParams {
    read_sel(name, &Select::default())
}

fn read_sel(name: &str, sel: &Select) -> LensParams {
    match calib::read(&fixture(name), sel) {
        Ok(p) => p,
        Err(e) => panic!("{name}: {e}"),
    }
}

fn cam(c: &str) -> Select {
    Select {
        camera: Some(c.into()),
        model: None,
    }
}

fn model(m: ModelKind) -> Select {
    Select {
        camera: None,
        model: Some(m),
    }
}

/// The error message of parsing `text` as `name`.
fn err(text: &str, sel: &Select) -> String {
    match calib::parse_str(text, "bad.calib", sel) {
        Ok(p) => panic!("parsed: {p:?}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.starts_with("bad.calib"), "{msg}");
            assert!(!msg.contains('\n'), "{msg}");
            msg
        }
    }
}

fn has(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "{msg:?} lacks {p:?}");
    }
}

fn text(name: &str) -> String {
    std::fs::read_to_string(fixture(name)).expect("fixture")
}

// ---- OpenCV FileStorage ----

#[test]
fn opencv_tutorial_yaml_capitalised_keys_three_digit_exponents() {
    let want = LensParams::Radtan(Radtan {
        width: 640,
        height: 480,
        fx: 6.5746697810243404e+002,
        fy: 6.5746697810243404e+002,
        cx: 3.1950000000000000e+002,
        cy: 2.3950000000000000e+002,
        skew: 0.0,
        dist: vec![
            -4.1802327018241026e-001,
            5.0715243805833121e-001,
            0.0,
            0.0,
            -5.7843596847939704e-001,
        ],
    });
    assert_eq!(read("opencv_out_camera_data.yml"), want);
    // The same calibration as XML.
    assert_eq!(read("opencv_tutorial.xml"), want);
}

const FISHEYE_K: [f64; 9] = [
    286.60144163375528,
    0.0,
    422.2765876951761,
    0.0,
    286.4617087423328,
    395.2246466040553,
    0.0,
    0.0,
    1.0,
];
const FISHEYE_D: [f64; 4] = [
    -0.006762412326815424,
    0.045170283325720008,
    -0.043515167278210638,
    0.008374959821591333,
];
const PINHOLE_K: [f64; 9] = [
    657.46697810243404,
    0.0,
    319.5,
    0.0,
    657.46697810243404,
    239.5,
    0.0,
    0.0,
    1.0,
];
const PINHOLE_D: [f64; 8] = [
    -0.41802327018241026,
    0.50715243805833121,
    0.001,
    -0.002,
    -0.57843596847939704,
    0.0125,
    -0.00625,
    0.1,
];

#[test]
fn opencv_files_written_by_cv2() {
    // gen_opencv.py: cv2.FileStorage, OpenCV 5 (`%YAML 1.2`, `---`, lower-case keys).
    let fisheye = LensParams::Kb4(Kb4 {
        width: 848,
        height: 800,
        fx: FISHEYE_K[0],
        fy: FISHEYE_K[4],
        cx: FISHEYE_K[2],
        cy: FISHEYE_K[5],
        k: FISHEYE_D,
    });
    assert_eq!(read("cv2_fisheye.yml"), fisheye);
    let pinhole = LensParams::Radtan(Radtan {
        width: 640,
        height: 480,
        fx: PINHOLE_K[0],
        fy: PINHOLE_K[4],
        cx: PINHOLE_K[2],
        cy: PINHOLE_K[5],
        skew: 0.0,
        dist: PINHOLE_D.to_vec(),
    });
    assert_eq!(read("cv2_pinhole.yml"), pinhole);
    assert_eq!(read("cv2_pinhole.xml"), pinhole);
    // dt: f: the values OpenCV stores, f32.
    let f = |v: f64| f64::from(v as f32);
    let f32s = LensParams::Radtan(Radtan {
        width: 640,
        height: 480,
        fx: f(PINHOLE_K[0]),
        fy: f(PINHOLE_K[4]),
        cx: f(PINHOLE_K[2]),
        cy: f(PINHOLE_K[5]),
        skew: 0.0,
        dist: PINHOLE_D.iter().map(|&v| f(v)).collect(),
    });
    assert_eq!(read("cv2_pinhole_f32.yml"), f32s);
    assert_ne!(f32s, pinhole, "the f32 rounding is visible");
}

#[test]
fn opencv_omnidir_is_mei_with_skew() {
    assert_eq!(
        read("opencv_omnidir.yml"),
        LensParams::Mei(Mei {
            width: 1280,
            height: 960,
            fx: 1.1920836577813279e+03,
            fy: 1.1906423563417154e+03,
            cx: 6.4050000000000000e+02,
            cy: 4.8025000000000000e+02,
            skew: 0.25,
            xi: 1.5634765625,
            dist: [-0.25, 0.125, 0.001, -0.0005],
        })
    );
    // K, D and xi as a 1x1 matrix, the other omnidir scripts' keys.
    let t = "%YAML:1.0\nimage_width: 100\nimage_height: 50\nK: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 40., 0., 49.5, 0., 41., 24.5, 0., 0., 1. ]\nD: !!opencv-matrix\n   rows: 1\n   cols: 4\n   dt: d\n   data: [ 0.5, 0.25, 0., 0. ]\nxi: !!opencv-matrix\n   rows: 1\n   cols: 1\n   dt: d\n   data: [ 0.75 ]\n";
    assert_eq!(
        calib::parse_str(t, "k.yml", &Select::default()).expect("K D xi"),
        LensParams::Mei(Mei {
            width: 100,
            height: 50,
            fx: 40.0,
            fy: 41.0,
            cx: 49.5,
            cy: 24.5,
            skew: 0.0,
            xi: 0.75,
            dist: [0.5, 0.25, 0.0, 0.0],
        })
    );
}

/// An OpenCV YAML with `d` as the distortion vector and optional extra lines.
fn opencv_yaml(d: &str, extra: &str) -> String {
    format!(
        "%YAML:1.0\nimage_width: 640\nimage_height: 480\n{extra}camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0.5, 319.5, 0., 501., 239.5, 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: {}\n   dt: d\n   data: [ {d} ]\n",
        d.split(',').count()
    )
}

#[test]
fn opencv_four_coefficients_need_fisheye_model_or_calib_model() {
    let t = opencv_yaml("0.1, 0.01, 0.001, 0.0001", "");
    let msg = err(&t, &Select::default());
    has(
        &msg,
        &[
            "distortion_coefficients",
            "4 coefficients are ambiguous",
            "fisheye_model: 1",
            "--calib-model kb4|radtan",
        ],
    );
    let radtan = LensParams::Radtan(Radtan {
        width: 640,
        height: 480,
        fx: 500.0,
        fy: 501.0,
        cx: 319.5,
        cy: 239.5,
        skew: 0.5,
        dist: vec![0.1, 0.01, 0.001, 0.0001],
    });
    assert_eq!(
        calib::parse_str(&t, "a.yml", &model(ModelKind::Radtan)).expect("radtan"),
        radtan
    );
    let t0 = opencv_yaml("0.1, 0.01, 0.001, 0.0001", "fisheye_model: 0\n");
    assert_eq!(
        calib::parse_str(&t0, "a.yml", &Select::default()).expect("fisheye_model 0"),
        radtan
    );
    // kb4 has no skew: this K (skew 0.5) is refused as kb4, by either route.
    has(
        &err(&t, &model(ModelKind::Kb4)),
        &["skew K(0,1) = 0.5", "kb4 model has no skew"],
    );
    let noskew = t.replace("500., 0.5,", "500., 0.,");
    assert_eq!(
        calib::parse_str(&noskew, "a.yml", &model(ModelKind::Kb4)).expect("kb4"),
        LensParams::Kb4(Kb4 {
            width: 640,
            height: 480,
            fx: 500.0,
            fy: 501.0,
            cx: 319.5,
            cy: 239.5,
            k: [0.1, 0.01, 0.001, 0.0001],
        })
    );
    // A model that contradicts the file.
    has(
        &err(&t0, &model(ModelKind::Kb4)),
        &["--calib-model kb4", "holds a radtan calibration"],
    );
    has(
        &err(&t, &model(ModelKind::Ds)),
        &["4 coefficients", "not --calib-model ds"],
    );
}

#[test]
fn opencv_radtan_lengths_and_plain_lists() {
    for n in [5usize, 8, 12, 14] {
        let d: Vec<String> = (1..=n).map(|i| format!("{i}e-3")).collect();
        let p = calib::parse_str(&opencv_yaml(&d.join(", "), ""), "n.yml", &Select::default())
            .expect("radtan");
        let want: Vec<f64> = (1..=n)
            .map(|i| format!("{i}e-3").parse().unwrap())
            .collect();
        match p {
            LensParams::Radtan(r) => assert_eq!(r.dist, want),
            other => panic!("{other:?}"),
        }
    }
    let msg = err(&opencv_yaml("1, 2, 3, 4, 5, 6", ""), &Select::default());
    has(
        &msg,
        &[
            "distortion_coefficients",
            "6 coefficients, expected 4, 5, 8, 12 or 14",
        ],
    );
    // A hand-written file: no header, no tags, K as rows, D as a list.
    let t = "image_width: 10\nimage_height: 20\nK: [[5, 0, 4.5], [0, 6, 9.5], [0, 0, 1]]\nD: [0.5, 0.25, 0.125, 0.0625, 0.03125]\n";
    assert_eq!(
        calib::parse_str(t, "plain.yaml", &Select::default()).expect("plain"),
        LensParams::Radtan(Radtan {
            width: 10,
            height: 20,
            fx: 5.0,
            fy: 6.0,
            cx: 4.5,
            cy: 9.5,
            skew: 0.0,
            dist: vec![0.5, 0.25, 0.125, 0.0625, 0.03125],
        })
    );
}

#[test]
fn opencv_errors_name_the_key() {
    let good = opencv_yaml("0.1, 0.01, 0.001, 0.0001, 0.5", "");
    assert!(calib::parse_str(&good, "g.yml", &Select::default()).is_ok());
    has(
        &err(&good.replace("image_width: 640\n", ""), &Select::default()),
        &["image_width is missing", "required"],
    );
    has(
        &err(
            &good.replace("image_height: 480", "image_height: 0"),
            &Select::default(),
        ),
        &[
            "image_height",
            "expected an integer from 1 to",
            "found \"0\"",
        ],
    );
    has(
        &err(
            &good.replace("0.001, 0.0001", "0.001, x1"),
            &Select::default(),
        ),
        &[
            "distortion_coefficients.data[3]",
            "expected a finite number",
            "\"x1\"",
        ],
    );
    has(
        &err(&good.replace("501.", "1e999"), &Select::default()),
        &["camera_matrix.data[4]", "\"1e999\""],
    );
    has(
        &err(
            &good.replace("0., 0., 1. ]", "0., 0., 2. ]"),
            &Select::default(),
        ),
        &["camera_matrix", "K(2,2) is 2, expected 1"],
    );
    has(
        &err(
            &good.replace("rows: 3\n   cols: 3", "rows: 3\n   cols: 2"),
            &Select::default(),
        ),
        &["camera_matrix.data", "9 values, expected rows x cols = 3x2"],
    );
    has(
        &err(&good.replace("dt: d", "dt: u"), &Select::default()),
        &["camera_matrix.dt", "expected d (f64) or f (f32)"],
    );
    has(
        &err(
            &good.replace("image_width: 640\n", "image_width: 640\nImage_Width: 640\n"),
            &Select::default(),
        ),
        &["image_width and Image_Width both given"],
    );
    has(
        &err(
            &good.replace("camera_matrix", "camera_matrx"),
            &Select::default(),
        ),
        &["camera_matrix or K is missing"],
    );
    has(
        &err(
            &opencv_yaml("0.1, 0.01, 0.001, 0.0001", "fisheye_model: 2\n"),
            &Select::default(),
        ),
        &["fisheye_model", "expected 0 or 1"],
    );
    has(
        &err(&good, &cam("cam1")),
        &["--camera \"cam1\"", "holds one camera"],
    );
    // YAML syntax errors carry the line.
    let msg = err(&good.replace("rows: 3", "rows: [3"), &Select::default());
    has(&msg, &["bad.calib:", "not valid YAML"]);
    // XML errors too.
    let xml = text("opencv_tutorial.xml");
    let msg = err(&xml.replace("</rows>", "</cols>"), &Select::default());
    has(&msg, &["bad.calib:14:", "XML", "</cols> closes <rows>"]);
    let msg = err(
        &xml.replace("<image_Width>640", "<image_Width>64.5"),
        &Select::default(),
    );
    has(&msg, &["image_Width", "\"64.5\""]);
}

// ---- Kalibr ----

fn ds_cam0_tlab3() -> LensParams {
    LensParams::Ds(DoubleSphere {
        width: 1440,
        height: 1080,
        fx: 311.5035934792431,
        fy: 310.4208935862048,
        cx: 728.3181809093231,
        cy: 539.8167845218333,
        xi: -0.21934749669766757,
        alpha: 0.5879434001849153,
    })
}

#[test]
fn kalibr_ds_flow_and_block_lists() {
    assert_eq!(read("kalibr_tlab_cam3_ds_flow.yaml"), ds_cam0_tlab3());
    assert_eq!(
        read_sel("kalibr_tlab_cam3_ds_flow.yaml", &cam("cam0")),
        ds_cam0_tlab3()
    );
    let cam1 = LensParams::Ds(DoubleSphere {
        width: 1440,
        height: 1080,
        fx: 317.10006423186894,
        fy: 316.1060857272548,
        cx: 807.9102875977263,
        cy: 534.9340522034217,
        xi: -0.20630128027924707,
        alpha: 0.5918822747581824,
    });
    assert_eq!(
        read_sel("kalibr_tlab_cam3_ds_flow.yaml", &cam("cam1")),
        cam1
    );
    assert_eq!(read_sel("kalibr_tlab_cam3_ds_flow.yaml", &cam("1")), cam1);
    assert_eq!(
        read_sel("kalibr_tlab_cam2_ds_block.yaml", &cam("cam1")),
        LensParams::Ds(DoubleSphere {
            width: 1440,
            height: 1080,
            fx: 311.6715906468154,
            fy: 310.6613548700665,
            cx: 687.1579797426853,
            cy: 559.7727575289533,
            xi: -0.21677681596032894,
            alpha: 0.587977543619732,
        })
    );
    assert_eq!(
        read("kalibr_tlab_cam2_ds_block.yaml"),
        LensParams::Ds(DoubleSphere {
            width: 1440,
            height: 1080,
            fx: 318.6883374413428,
            fy: 317.5010683797286,
            cx: 712.2281452798978,
            cy: 537.961252938991,
            xi: -0.2038494352012735,
            alpha: 0.5933630462270887,
        })
    );
    // The ds/eucm/omni files all give the model they name.
    assert_eq!(
        calib::kind(&read_sel(
            "kalibr_tlab_cam3_ds_flow.yaml",
            &model(ModelKind::Ds)
        )),
        ModelKind::Ds
    );
}

#[test]
fn kalibr_open_vins_header_and_t_imu_cam() {
    assert_eq!(
        read("kalibr_openvins_euroc.yaml"),
        LensParams::Radtan(Radtan {
            width: 752,
            height: 480,
            fx: 458.654,
            fy: 457.296,
            cx: 367.215,
            cy: 248.375,
            skew: 0.0,
            dist: vec![-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05],
        })
    );
    assert_eq!(
        read_sel("kalibr_openvins_euroc.yaml", &cam("cam1")),
        LensParams::Radtan(Radtan {
            width: 752,
            height: 480,
            fx: 457.587,
            fy: 456.134,
            cx: 379.999,
            cy: 255.238,
            skew: 0.0,
            dist: vec![-0.28368365, 0.07451284, -0.00010473, -3.55590700e-05],
        })
    );
}

#[test]
fn kalibr_every_allowed_pair() {
    let f = "kalibr_models.yaml";
    assert_eq!(
        read(f),
        LensParams::Kb4(Kb4 {
            width: 752,
            height: 480,
            fx: 461.5,
            fy: 460.25,
            cx: 362.75,
            cy: 248.125,
            k: [-0.0625, 0.03125, -0.015625, 0.0078125],
        })
    );
    assert_eq!(
        read_sel(f, &cam("cam1")),
        LensParams::Fov(Fov {
            width: 640,
            height: 480,
            fx: 300.5,
            fy: 301.5,
            cx: 320.5,
            cy: 240.5,
            w: 0.925,
        })
    );
    assert_eq!(
        read_sel(f, &cam("cam2")),
        LensParams::Radtan(Radtan {
            width: 640,
            height: 480,
            fx: 500.0,
            fy: 500.0,
            cx: 319.5,
            cy: 239.5,
            skew: 0.0,
            dist: vec![0.0; 4],
        })
    );
    assert_eq!(
        read_sel(f, &cam("cam3")),
        LensParams::Mei(Mei {
            width: 1280,
            height: 960,
            fx: 1200.5,
            fy: 1199.25,
            cx: 640.5,
            cy: 480.5,
            skew: 0.0,
            xi: 1.625,
            dist: [-0.25, 0.125, 0.001, -0.0005],
        })
    );
    assert_eq!(
        read_sel(f, &cam("cam4")),
        LensParams::Mei(Mei {
            width: 1280,
            height: 960,
            fx: 700.5,
            fy: 699.25,
            cx: 640.5,
            cy: 480.5,
            skew: 0.0,
            xi: 0.875,
            dist: [0.0; 4],
        })
    );
    assert_eq!(
        read_sel(f, &cam("cam5")),
        LensParams::Eucm(Eucm {
            width: 752,
            height: 480,
            fx: 460.76484651566468,
            fy: 459.4051018049483,
            cx: 365.8937161309615,
            cy: 249.33499869752445,
            alpha: 0.5903581983911644,
            beta: 1.1271079618289745,
        })
    );
    // cam6 has no distortion keys at all: none.
    assert_eq!(
        read_sel(f, &cam("cam6")),
        LensParams::Ds(DoubleSphere {
            width: 752,
            height: 480,
            fx: 349.7560023050409,
            fy: 348.72454229977037,
            cx: 365.89440762590149,
            cy: 249.32995565708704,
            xi: -0.2409573942178872,
            alpha: 0.566996899163044,
        })
    );
}

#[test]
fn kalibr_errors() {
    let t = text("kalibr_tlab_cam3_ds_flow.yaml");
    has(
        &err(&t, &cam("cam7")),
        &["no camera \"cam7\"", "it has cam0, cam1", "--camera"],
    );
    has(
        &err(
            &t.replacen("  resolution: [1440, 1080]\n", "", 1),
            &Select::default(),
        ),
        &["cam0.resolution is missing"],
    );
    has(
        &err(
            &t.replacen("[1440, 1080]", "[1440.5, 1080]", 1),
            &Select::default(),
        ),
        &["cam0.resolution[0] (width)", "\"1440.5\""],
    );
    has(
        &err(
            &t.replacen("0.5879434001849153", "0.58.79", 1),
            &Select::default(),
        ),
        &["cam0.intrinsics[1]", "\"0.58.79\""],
    );
    has(
        &err(
            &t.replacen("camera_model: ds", "camera_model: pinhole", 1),
            &Select::default(),
        ),
        &["cam0.intrinsics", "6 values, expected 4 for pinhole"],
    );
    has(
        &err(
            &t.replacen("distortion_model: none", "distortion_model: radtan", 1),
            &Select::default(),
        ),
        &[
            "cam0.camera_model",
            "\"ds\" with distortion_model \"radtan\"",
            "allowed:",
        ],
    );
    has(
        &err(
            &t.replacen("camera_model: ds", "camera_model: mystery", 1),
            &Select::default(),
        ),
        &["\"mystery\"", "is not a Kalibr camera"],
    );
    has(
        &err(&t, &model(ModelKind::Kb4)),
        &[
            "--calib-model kb4",
            "this Kalibr file holds a ds calibration",
        ],
    );
}

// ---- ROS camera_info ----

#[test]
fn ros_plumb_bob_by_default() {
    assert_eq!(
        read("ros_mekabot_plumb_bob.yml"),
        LensParams::Radtan(Radtan {
            width: 800,
            height: 600,
            fx: 538.63,
            fy: 539.723,
            cx: 457.698,
            cy: 297.003,
            skew: 0.0,
            dist: vec![-0.30678, 0.0825017, 0.0028784, -0.00015829, 0.0],
        })
    );
}

#[test]
fn ros_equidistant_and_rational_polynomial() {
    assert_eq!(
        read("ros_equidistant.yaml"),
        LensParams::Kb4(Kb4 {
            width: 848,
            height: 800,
            fx: FISHEYE_K[0],
            fy: FISHEYE_K[4],
            cx: FISHEYE_K[2],
            cy: FISHEYE_K[5],
            k: FISHEYE_D,
        })
    );
    assert_eq!(
        read("ros_rational_polynomial.yaml"),
        LensParams::Radtan(Radtan {
            width: 1280,
            height: 720,
            fx: 640.25,
            fy: 641.125,
            cx: 639.75,
            cy: 359.5,
            skew: 0.5,
            dist: vec![0.25, -0.125, 0.001, -0.002, 0.0625, 0.5, -0.0625, 0.03125],
        })
    );
}

#[test]
fn ros_errors() {
    let t = text("ros_mekabot_plumb_bob.yml");
    has(
        &err(&t.replace("image_height: 600\n", ""), &Select::default()),
        &["image_height is missing"],
    );
    has(
        &err(&t.replace("cols: 5", "cols: 4"), &Select::default()),
        &[
            "distortion_coefficients.data",
            "5 values, expected rows x cols = 1x4",
        ],
    );
    has(
        &err(
            &t.replace("camera_name:", "distortion_model: plumb_bob\ncamera_name:")
                .replace("-0.00015829, 0]", "-0.00015829]")
                .replace("cols: 5", "cols: 4"),
            &Select::default(),
        ),
        &[
            "distortion_coefficients",
            "4 values, expected 5 for plumb_bob",
        ],
    );
    has(
        &err(
            &t.replace("camera_name:", "distortion_model: fisheye\ncamera_name:"),
            &Select::default(),
        ),
        &[
            "distortion_model",
            "\"fisheye\" is not understood",
            "plumb_bob, rational_polynomial or equidistant",
        ],
    );
    has(
        &err(
            &t.replace(
                "538.63, 0, 457.698, 0, 539.723",
                "538.63, 0, 457.698, 1, 539.723",
            ),
            &Select::default(),
        ),
        &["camera_matrix", "K(1,0) is 1, expected 0"],
    );
    has(&err(&t, &cam("0")), &["holds one camera"]);
}

// ---- basalt ----

#[test]
fn basalt_ds_and_kb4() {
    assert_eq!(
        read("basalt_euroc_ds_calib.json"),
        LensParams::Ds(DoubleSphere {
            width: 752,
            height: 480,
            fx: 349.7560023050409,
            fy: 348.72454229977037,
            cx: 365.89440762590149,
            cy: 249.32995565708704,
            xi: -0.2409573942178872,
            alpha: 0.566996899163044,
        })
    );
    assert_eq!(
        read_sel("basalt_euroc_ds_calib.json", &cam("1")),
        LensParams::Ds(DoubleSphere {
            width: 752,
            height: 480,
            fx: 361.6713883800533,
            fy: 360.5856493689301,
            cx: 379.40818394080869,
            cy: 255.9772968522045,
            xi: -0.21300835384809328,
            alpha: 0.5767008625037023,
        })
    );
    assert_eq!(
        read("basalt_t265_kb4_calib.json"),
        LensParams::Kb4(Kb4 {
            width: 848,
            height: 800,
            fx: FISHEYE_K[0],
            fy: FISHEYE_K[4],
            cx: FISHEYE_K[2],
            cy: FISHEYE_K[5],
            k: FISHEYE_D,
        })
    );
    assert_eq!(
        read_sel("basalt_t265_kb4_calib.json", &cam("1")),
        LensParams::Kb4(Kb4 {
            width: 848,
            height: 800,
            fx: 286.94962264945976,
            fy: 286.69078453656996,
            cx: 431.3293011565108,
            cy: 390.0750907521924,
            k: [
                -0.00917659267037002,
                0.05074013237676034,
                -0.04804389088255095,
                0.009643678532407408,
            ],
        })
    );
}

#[test]
fn basalt_ucm_eucm_fov_pinhole() {
    let f = "basalt_mixed_types.json";
    assert_eq!(
        read(f),
        LensParams::Ucm(Ucm {
            width: 752,
            height: 480,
            fx: 349.7560023050409,
            fy: 348.72454229977037,
            cx: 365.89440762590149,
            cy: 249.32995565708704,
            alpha: 0.590,
        })
    );
    assert_eq!(
        read_sel(f, &cam("1")),
        LensParams::Eucm(Eucm {
            width: 752,
            height: 480,
            fx: 460.76484651566468,
            fy: 459.4051018049483,
            cx: 365.8937161309615,
            cy: 249.33499869752445,
            alpha: 0.5903581983911644,
            beta: 1.1271079618289745,
        })
    );
    assert_eq!(
        read_sel(f, &cam("2")),
        LensParams::Fov(Fov {
            width: 1024,
            height: 1024,
            fx: 379.045,
            fy: 379.008,
            cx: 505.512,
            cy: 509.969,
            w: 0.9259487501905697,
        })
    );
    assert_eq!(
        read_sel(f, &cam("3")),
        LensParams::Radtan(Radtan {
            width: 752,
            height: 480,
            fx: 458.654,
            fy: 457.296,
            cx: 367.215,
            cy: 248.375,
            skew: 0.0,
            dist: vec![0.0; 4],
        })
    );
}

#[test]
fn basalt_errors() {
    let t = text("basalt_euroc_ds_calib.json");
    has(&err(&t, &cam("2")), &["no camera 2", "it has 0, 1"]);
    has(
        &err(&t, &cam("left")),
        &["--camera \"left\"", "index, 0 to 1"],
    );
    has(
        &err(
            &t.replace(
                "\"camera_type\": \"ds\"",
                "\"camera_type\": \"pinhole-radtan8\"",
            ),
            &Select::default(),
        ),
        &[
            "value0.intrinsics[0].camera_type",
            "\"pinhole-radtan8\" is not understood",
        ],
    );
    has(
        &err(
            &t.replace("\"alpha\": 0.566996899163044", "\"alpha\": \"big\""),
            &Select::default(),
        ),
        &["value0.intrinsics[0].intrinsics.alpha", "\"big\""],
    );
    has(
        &err(
            &t.replace("\"xi\": -0.2409573942178872,", ""),
            &Select::default(),
        ),
        &["value0.intrinsics[0].intrinsics.xi is missing"],
    );
    let no_res = t.replace("\"resolution\"", "\"resolutions\"");
    has(
        &err(&no_res, &Select::default()),
        &["value0.resolution is missing"],
    );
    has(
        &err(&t.replace("752,", "-752,"), &Select::default()),
        &["value0.resolution[0][0] (width)", "\"-752\""],
    );
    let msg = err(&t.replace("\"fy\": 348", "\"fy\" 348"), &Select::default());
    has(&msg, &["bad.calib:28:", "not valid JSON"]);
    has(
        &err("{\"value1\": 3}", &Select::default()),
        &["unknown calibration format", "basalt calibration JSON"],
    );
}

// ---- COLMAP ----

#[test]
fn colmap_simple_radial_with_half_pixel_shift() {
    assert_eq!(
        read("colmap_blowtorch_cameras.txt"),
        LensParams::Radtan(Radtan {
            width: 4240,
            height: 2830,
            fx: 6876.88,
            fy: 6876.88,
            cx: 2120.0 - 0.5,
            cy: 1415.0 - 0.5,
            skew: 0.0,
            dist: vec![0.206773, 0.0, 0.0, 0.0],
        })
    );
}

#[test]
fn colmap_every_model_and_camera_ids() {
    let f = "colmap_several.txt";
    let radtan = |w, h, fx, fy, cx: f64, cy: f64, dist: Vec<f64>| {
        LensParams::Radtan(Radtan {
            width: w,
            height: h,
            fx,
            fy,
            cx: cx - 0.5,
            cy: cy - 0.5,
            skew: 0.0,
            dist,
        })
    };
    let kb4 = |w, h, fx, fy, cx: f64, cy: f64, k| {
        LensParams::Kb4(Kb4 {
            width: w,
            height: h,
            fx,
            fy,
            cx: cx - 0.5,
            cy: cy - 0.5,
            k,
        })
    };
    // The first camera by default (ID 3, not 1).
    let first = radtan(1920, 1080, 1500.5, 1501.25, 960.5, 540.5, vec![0.0; 4]);
    assert_eq!(read(f), first);
    assert_eq!(read_sel(f, &cam("3")), first);
    assert_eq!(
        read_sel(f, &cam("7")),
        radtan(640, 480, 500.0, 500.0, 320.0, 240.0, vec![0.0; 4])
    );
    assert_eq!(
        read_sel(f, &cam("8")),
        radtan(
            1000,
            800,
            700.125,
            700.125,
            500.5,
            400.5,
            vec![-0.0625, 0.015625, 0.0, 0.0]
        )
    );
    assert_eq!(
        read_sel(f, &cam("9")),
        radtan(
            752,
            480,
            458.654,
            457.296,
            367.215,
            248.375,
            vec![-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
        )
    );
    assert_eq!(
        read_sel(f, &cam("10")),
        radtan(
            640,
            480,
            657.46697810243404,
            657.46697810243404,
            319.5,
            239.5,
            vec![
                -0.41802327018241026,
                0.50715243805833121,
                0.001,
                -0.002,
                -0.57843596847939704,
                0.01,
                0.02,
                0.03
            ]
        )
    );
    assert_eq!(
        read_sel(f, &cam("11")),
        kb4(
            848,
            800,
            FISHEYE_K[0],
            FISHEYE_K[4],
            422.7765876951761,
            395.7246466040553,
            FISHEYE_D
        )
    );
    assert_eq!(
        read_sel(f, &cam("12")),
        LensParams::Fov(Fov {
            width: 1024,
            height: 1024,
            fx: 379.045,
            fy: 379.008,
            cx: 505.512 - 0.5,
            cy: 509.969 - 0.5,
            w: 0.9259487501905697,
        })
    );
    assert_eq!(
        read_sel(f, &cam("13")),
        kb4(
            1280,
            960,
            320.5,
            320.5,
            640.0,
            480.0,
            [0.03125, 0.0, 0.0, 0.0]
        )
    );
    assert_eq!(
        read_sel(f, &cam("14")),
        kb4(
            1280,
            960,
            321.5,
            321.5,
            639.5,
            479.5,
            [0.03125, -0.0078125, 0.0, 0.0]
        )
    );
    assert_eq!(
        read_sel(f, &cam("15")),
        radtan(
            4240,
            2830,
            6876.88,
            6876.88,
            2120.0,
            1415.0,
            vec![0.206773, 0.0, 0.0, 0.0]
        )
    );
}

#[test]
fn colmap_errors() {
    let f = "colmap_several.txt";
    let msg = calib::read(&fixture(f), &cam("16"))
        .unwrap_err()
        .to_string();
    has(
        &msg,
        &[
            ":16:",
            "THIN_PRISM_FISHEYE is not supported",
            "do not map onto kb4",
        ],
    );
    let msg = calib::read(&fixture(f), &cam("4")).unwrap_err().to_string();
    has(
        &msg,
        &[
            "no camera with CAMERA_ID 4",
            "the file has 3, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16",
        ],
    );
    let t = text(f);
    has(
        &err(&t, &cam("x")),
        &["--camera \"x\"", "CAMERA_ID (an integer)"],
    );
    has(
        &err(
            "1 SIMPLE_RADIAL 4240 2830 6876.88 2120 1415\n",
            &Select::default(),
        ),
        &[
            "bad.calib:1:",
            "SIMPLE_RADIAL: 3 parameters, expected 4 (f cx cy k)",
        ],
    );
    has(
        &err(
            "# c\n1 SIMPLE_RADIAL 4240 2830 6876.88 2120 1415 0.2x\n",
            &Select::default(),
        ),
        &["bad.calib:2:", "SIMPLE_RADIAL k", "\"0.2x\""],
    );
    has(
        &err("1 PINHOLE 0 480 1 1 1 1\n", &Select::default()),
        &["WIDTH", "found \"0\""],
    );
    has(
        &err(
            "1 RAD_TAN_THIN_PRISM_FISHEYE 640 480 1 1 1 1\n",
            &Select::default(),
        ),
        &[
            "unknown COLMAP model \"RAD_TAN_THIN_PRISM_FISHEYE\"",
            "understood: SIMPLE_PINHOLE",
        ],
    );
    has(
        &err(
            "1 PINHOLE 640 480 1 1 1 1\n1 PINHOLE 640 480 1 1 1 1\n",
            &Select::default(),
        ),
        &["bad.calib:2:", "CAMERA_ID 1 appears twice"],
    );
    has(
        &err("1 PINHOLE 640 480 1 1 1 1\n", &model(ModelKind::Kb4)),
        &["this COLMAP file holds a radtan calibration"],
    );
}

// ---- OCamCalib and the format detection ----

#[test]
fn ocamcalib_goes_through_its_parser_unchanged() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/matsuren_0/calib_results.txt");
    let want = omniwarp::io::ocamcalib::read(&path).expect("ocam");
    match calib::read(&path, &Select::default()).expect("ocam") {
        LensParams::Ocam(c) => assert_eq!(&c, want.coeffs()),
        other => panic!("{other:?}"),
    }
    let t = std::fs::read_to_string(&path).expect("text");
    // Its errors are its own (file and line).
    let bad = t.replacen("#center", "#center\n1 2 3", 1);
    let direct = omniwarp::io::ocamcalib::parse_str(&bad, "bad.calib")
        .unwrap_err()
        .to_string();
    assert_eq!(err(&bad, &Select::default()), direct);
    has(
        &err(&t, &cam("cam0")),
        &["this OCamCalib file holds one camera"],
    );
}

#[test]
fn unknown_formats_list_the_understood_ones() {
    for t in [
        "",
        "hello world\n",
        "<html></html>",
        "[1, 2]",
        "a: 1\nb: 2\n",
        "\u{0}\u{1}",
    ] {
        let msg = err(t, &Select::default());
        has(
            &msg,
            &[
                "unknown calibration format",
                "OpenCV FileStorage (YAML or XML)",
                "Kalibr camchain YAML",
                "ROS camera_info YAML",
                "basalt calibration JSON",
                "MATLAB fisheyeIntrinsics JSON",
                "COLMAP cameras.txt",
                "OCamCalib calib_results.txt",
            ],
        );
    }
}

#[test]
fn the_extension_does_not_matter() {
    let dir = std::env::temp_dir().join(format!("omniwarp-calib-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    for name in [
        "kalibr_openvins_euroc.yaml",
        "basalt_euroc_ds_calib.json",
        "opencv_tutorial.xml",
    ] {
        let moved = dir.join(format!("{name}.txt"));
        std::fs::copy(fixture(name), &moved).expect("copy");
        assert_eq!(
            calib::read(&moved, &Select::default()).expect("read"),
            read(name)
        );
    }
    let msg = calib::read(&dir.join("missing.yaml"), &Select::default())
        .unwrap_err()
        .to_string();
    has(&msg, &["missing.yaml", "cannot read"]);
}

// ---- fuzzing (as tests/fuzz.rs does for calib_results.txt) ----

#[path = "common/fuzz.rs"]
mod fuzz_support;

mod fuzz {
    use std::time::{Duration, Instant};

    use omniwarp::io::calib::{self, Select};
    use proptest::prelude::*;

    use super::fuzz_support::{apply, cases, edit, nest_or_number};

    /// What insertions favour: the openers, separators and markers of YAML, JSON and XML.
    const INSERTS: &[u8] = b"{[<>/:,\n \"-&*!#e";

    const FIXTURES: &[&[u8]] = &[
        include_bytes!("fixtures/calib/opencv_out_camera_data.yml"),
        include_bytes!("fixtures/calib/opencv_tutorial.xml"),
        include_bytes!("fixtures/calib/opencv_omnidir.yml"),
        include_bytes!("fixtures/calib/cv2_fisheye.yml"),
        include_bytes!("fixtures/calib/cv2_pinhole.xml"),
        include_bytes!("fixtures/calib/cv2_pinhole_f32.yml"),
        include_bytes!("fixtures/calib/kalibr_tlab_cam3_ds_flow.yaml"),
        include_bytes!("fixtures/calib/kalibr_tlab_cam2_ds_block.yaml"),
        include_bytes!("fixtures/calib/kalibr_openvins_euroc.yaml"),
        include_bytes!("fixtures/calib/kalibr_models.yaml"),
        include_bytes!("fixtures/calib/ros_mekabot_plumb_bob.yml"),
        include_bytes!("fixtures/calib/ros_equidistant.yaml"),
        include_bytes!("fixtures/calib/basalt_euroc_ds_calib.json"),
        include_bytes!("fixtures/calib/basalt_mixed_types.json"),
        include_bytes!("fixtures/calib/colmap_several.txt"),
        include_bytes!("fixtures/calib/colmap_blowtorch_cameras.txt"),
        include_bytes!("fixtures/calib/matlab_fisheye_intrinsics.json"),
        include_bytes!("../assets/matsuren_0/calib_results.txt"),
    ];

    /// The byte edits and the structural ones (as likely as each byte edit).
    fn edit_any() -> impl Strategy<Value = super::fuzz_support::Edit> {
        prop_oneof![5 => edit(INSERTS), 2 => nest_or_number()]
    }

    fn input() -> impl Strategy<Value = Vec<u8>> {
        prop_oneof![
            8 => (0..FIXTURES.len(), prop::collection::vec(edit_any(), 1..6))
                .prop_map(|(f, e)| apply(FIXTURES[f].to_vec(), &e)),
            1 => prop::collection::vec(any::<u8>(), 0..512),
        ]
    }

    fn select() -> impl Strategy<Value = Select> {
        (
            prop_oneof![
                Just(None),
                Just(Some("cam1".to_string())),
                Just(Some("1".to_string()))
            ],
            prop_oneof![
                Just(None),
                Just(Some(omniwarp::ModelKind::Kb4)),
                Just(Some(omniwarp::ModelKind::Radtan))
            ],
        )
            .prop_map(|(camera, model)| Select { camera, model })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

        #[test]
        fn mutated_calibration_files(bytes in input(), sel in select()) {
            let text = String::from_utf8_lossy(&bytes);
            let t = Instant::now();
            let r = calib::parse_str(&text, "fuzz.calib", &sel);
            prop_assert!(t.elapsed() < Duration::from_secs(2), "took {:?}", t.elapsed());
            match r {
                Ok(p) => {
                    // A parsed value validates (or is refused) without a panic.
                    let _ = omniwarp::Camera::new(p);
                }
                Err(e) => {
                    let msg = e.to_string();
                    prop_assert!(msg.starts_with("fuzz.calib") && !msg.contains('\n'), "{}", msg);
                    prop_assert!(msg.len() < 1000, "{}", msg);
                }
            }
        }
    }

    /// The nesting limits, deterministically: deep YAML, JSON and XML are errors.
    #[test]
    fn deep_nesting_is_an_error() {
        let n = 100_000;
        for (t, what) in [
            (format!("a: {}", "[".repeat(n)), "recursion limit exceeded"),
            (
                format!("a:\n{}", "- ".repeat(n)),
                "nested more than 32 deep",
            ),
            (format!("a: {}", "[".repeat(40)), "nested more than 32 deep"),
            (
                format!("a:\n{}1", "- ".repeat(40)),
                "nested more than 32 deep",
            ),
            (
                format!("{}{}", "{\"value0\":".repeat(n), "1"),
                "not valid JSON",
            ),
            (
                format!("<opencv_storage>{}", "<a>".repeat(n)),
                "nested more than",
            ),
        ] {
            let msg = calib::parse_str(&t, "deep", &Select::default())
                .unwrap_err()
                .to_string();
            assert!(msg.contains(what), "{msg}");
        }
        // Aliases that multiply (a billion laughs) stop at the node limit.
        let mut t = String::from("a: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n");
        for i in 1..12 {
            let p = i - 1;
            t.push_str(&format!(
                "b{i}: &a{i} [*a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}]\n"
            ));
        }
        let start = Instant::now();
        let msg = calib::parse_str(&t, "laughs", &Select::default())
            .unwrap_err()
            .to_string();
        assert!(msg.contains("YAML nodes"), "{msg}");
        assert!(start.elapsed() < Duration::from_secs(5));
    }
}

#[test]
fn crlf_and_bom_read_the_same() {
    for name in [
        "opencv_out_camera_data.yml",
        "opencv_tutorial.xml",
        "cv2_fisheye.yml",
        "kalibr_tlab_cam2_ds_block.yaml",
        "kalibr_openvins_euroc.yaml",
        "ros_mekabot_plumb_bob.yml",
        "basalt_euroc_ds_calib.json",
        "colmap_several.txt",
    ] {
        let crlf = format!("\u{feff}{}", text(name).replace('\n', "\r\n"));
        assert_eq!(
            calib::parse_str(&crlf, name, &Select::default()).expect(name),
            read(name),
            "{name}"
        );
    }
}
