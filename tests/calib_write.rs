//! `omniwarp::io::calib` writers: every (format, model it holds) pair, for seeded random valid
//! cameras, `format_camera` then `parse_str` gives the same camera (every parameter to 1e-12,
//! relative; most bit for bit); refusals name the formats that can hold the camera; a refused
//! write leaves an existing file intact; MATLAB both ways (against MATLAB's own projection
//! formulas); Kalibr rig chains both ways; and, where OMNIWARP_PYTHON names a python with
//! cv2, OpenCV's own FileStorage reads our YAML and XML.

use std::path::PathBuf;

use glam::{DVec2, DVec3};
use omniwarp::camera::{
    DoubleSphere, Eucm, Fov, Kb4, Mei, OcamCoeffs, OcamModel, Projection, Radtan, Ucm,
};
use omniwarp::io::calib::{self, format_camera, kalibr, write_camera, Format, Select};
use omniwarp::lie::{CameraPose, SE3, SO3};
use omniwarp::{Camera, LensParams, ModelKind};

/// splitmix64: a seeded, dependency-free stream of numbers.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [a, b).
    fn uni(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * ((self.next() >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn size(&mut self) -> (u32, u32) {
        let w = 320 + (self.next() % 1600) as u32;
        let h = 240 + (self.next() % 1200) as u32;
        (w, h)
    }
}

/// The pinhole part of a random camera: (width, height, fx, fy, cx, cy).
fn intrinsics(r: &mut Rng, f: (f64, f64)) -> (u32, u32, f64, f64, f64, f64) {
    let (w, h) = r.size();
    let fx = r.uni(f.0, f.1) * f64::from(w);
    let fy = fx * r.uni(0.97, 1.03);
    let cx = f64::from(w) / 2.0 + r.uni(-20.0, 20.0);
    let cy = f64::from(h) / 2.0 + r.uni(-20.0, 20.0);
    (w, h, fx, fy, cx, cy)
}

/// A random valid camera of `model` that `format` can hold.
fn random_camera(r: &mut Rng, model: ModelKind, format: Format) -> Camera {
    for _ in 0..100 {
        let params = match model {
            ModelKind::Radtan => {
                let (width, height, fx, fy, cx, cy) = intrinsics(r, (0.5, 1.2));
                let lengths: &[usize] = match format {
                    Format::Opencv => &[4, 5, 8, 12, 14],
                    Format::Ros | Format::Colmap => &[4, 5, 8],
                    _ => &[4],
                };
                let n = lengths[(r.next() % lengths.len() as u64) as usize];
                let mut dist: Vec<f64> = (0..n).map(|_| r.uni(-0.02, 0.02)).collect();
                dist[0] = r.uni(-0.3, 0.1);
                if n == 5 && format == Format::Colmap {
                    dist[4] = 0.0; // OPENCV has no k3 (FULL_OPENCV needs 8)
                }
                if n == 14 {
                    dist[12] = r.uni(-0.01, 0.01);
                    dist[13] = r.uni(-0.01, 0.01);
                }
                let skew = match format {
                    Format::Opencv | Format::Ros => r.uni(-0.5, 0.5),
                    _ => 0.0,
                };
                LensParams::Radtan(Radtan {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    skew,
                    dist,
                })
            }
            ModelKind::Kb4 => {
                let (width, height, fx, fy, cx, cy) = intrinsics(r, (0.2, 0.4));
                LensParams::Kb4(Kb4 {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    k: [
                        r.uni(-0.05, 0.05),
                        r.uni(-0.01, 0.01),
                        r.uni(-0.005, 0.005),
                        r.uni(-0.001, 0.001),
                    ],
                })
            }
            ModelKind::Mei => {
                let (width, height, fx, fy, cx, cy) = intrinsics(r, (0.4, 0.8));
                LensParams::Mei(Mei {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    skew: if format == Format::Opencv {
                        r.uni(-0.5, 0.5)
                    } else {
                        0.0
                    },
                    xi: r.uni(0.5, 1.5),
                    dist: [
                        r.uni(-0.2, 0.1),
                        r.uni(-0.05, 0.05),
                        r.uni(-0.002, 0.002),
                        r.uni(-0.002, 0.002),
                    ],
                })
            }
            ModelKind::Ucm => {
                let (width, height, fx, fy, cx, cy) = intrinsics(r, (0.3, 0.6));
                LensParams::Ucm(Ucm {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    alpha: r.uni(0.4, 0.7),
                })
            }
            ModelKind::Eucm => {
                let (width, height, fx, fy, cx, cy) = intrinsics(r, (0.3, 0.6));
                LensParams::Eucm(Eucm {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    alpha: r.uni(0.4, 0.7),
                    beta: r.uni(0.8, 1.2),
                })
            }
            ModelKind::Ds => {
                let (width, height, fx, fy, cx, cy) = intrinsics(r, (0.2, 0.4));
                LensParams::Ds(DoubleSphere {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    xi: r.uni(-0.3, 0.1),
                    alpha: r.uni(0.5, 0.65),
                })
            }
            ModelKind::Fov => {
                let (width, height, fx, fy, cx, cy) = intrinsics(r, (0.3, 0.6));
                LensParams::Fov(Fov {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    w: r.uni(0.5, 1.2),
                })
            }
            ModelKind::Ocamcalib => LensParams::Ocam(random_ocam(r, format == Format::Matlab)),
        };
        if let Ok(c) = Camera::new(params) {
            return c;
        }
    }
    panic!("no valid random {model} camera in 100 tries");
}

/// A random OCamCalib camera near the bundled 185° lens (a1 = 0 and no power past 4 when
/// `matlab`), its invpol fitted.
fn random_ocam(r: &mut Rng, matlab: bool) -> OcamCoeffs {
    let (w, h) = (
        1200 + (r.next() % 800) as u32,
        1000 + (r.next() % 800) as u32,
    );
    let a0 = -r.uni(0.25, 0.35) * f64::from(w.min(h));
    let scale = -a0;
    let mut ss = vec![
        a0,
        0.0,
        r.uni(0.6, 0.9) / scale,
        -r.uni(0.1, 0.3) / (scale * scale),
        r.uni(0.0, 0.2) / (scale * scale * scale),
    ];
    if !matlab && r.next() % 2 == 0 {
        ss[1] = r.uni(-0.01, 0.01);
        ss.push(r.uni(-0.05, 0.05) / scale.powi(4));
    }
    let coeffs = OcamCoeffs {
        ss,
        invpol: vec![1.0],
        xc: f64::from(h) / 2.0 + r.uni(-30.0, 30.0),
        yc: f64::from(w) / 2.0 + r.uni(-30.0, 30.0),
        c: r.uni(0.999, 1.001),
        d: r.uni(-0.001, 0.001),
        e: r.uni(-0.001, 0.001),
        height: h,
        width: w,
    };
    let m = OcamModel::new(coeffs).expect("valid ocam");
    let fit = m
        .fit_inverse_polynomial(&Default::default())
        .expect("invpol fit");
    OcamCoeffs {
        invpol: fit.invpol,
        ..m.into_coeffs()
    }
}

/// The named parameters, a radtan vector padded with zeros to 14 (a vector of 4 and one of 5
/// with a zero k3 are the same lens), an OCamCalib ss to 5.
fn normal_params(c: &Camera) -> (ModelKind, u32, u32, Vec<(String, f64)>) {
    let mut p = c.named_params();
    match c.params() {
        LensParams::Radtan(l) => {
            p.retain(|(n, _)| {
                ![
                    "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4", "taux",
                    "tauy",
                ]
                .contains(&n.as_str())
            });
            let mut d = l.dist.clone();
            d.resize(14, 0.0);
            p.extend(
                d.into_iter()
                    .enumerate()
                    .map(|(i, v)| (format!("dist{i}"), v)),
            );
        }
        LensParams::Ocam(m) => {
            p.retain(|(n, _)| !n.starts_with("ss"));
            let mut ss = m.ss.clone();
            ss.resize(ss.len().max(5), 0.0);
            p.extend(
                ss.into_iter()
                    .enumerate()
                    .map(|(i, v)| (format!("ss{i}"), v)),
            );
        }
        _ => {}
    }
    (c.kind(), c.width(), c.height(), p)
}

/// Every parameter equal to 1e-12 (relative to max(1, |v|)); `skip` names left out.
fn assert_same(a: &Camera, b: &Camera, what: &str, skip: &[&str]) {
    let (ka, wa, ha, pa) = normal_params(a);
    let (kb, wb, hb, pb) = normal_params(b);
    assert_eq!((ka, wa, ha), (kb, wb, hb), "{what}");
    let pa: Vec<_> = pa
        .into_iter()
        .filter(|(n, _)| !skip.iter().any(|s| n.starts_with(s)))
        .collect();
    let pb: Vec<_> = pb
        .into_iter()
        .filter(|(n, _)| !skip.iter().any(|s| n.starts_with(s)))
        .collect();
    assert_eq!(
        pa.iter().map(|p| &p.0).collect::<Vec<_>>(),
        pb.iter().map(|p| &p.0).collect::<Vec<_>>(),
        "{what}"
    );
    for ((n, x), (_, y)) in pa.iter().zip(&pb) {
        assert!(
            (x - y).abs() <= 1e-12 * x.abs().max(1.0),
            "{what}: {n} {x:e} != {y:e}"
        );
    }
}

fn reread(text: &str) -> Camera {
    match calib::parse_str(text, "written", &Select::default()).and_then(Camera::new) {
        Ok(c) => c,
        Err(e) => panic!("{e}\n{text}"),
    }
}

#[test]
fn every_format_round_trips_every_model_it_holds() {
    let mut r = Rng(15);
    let mut pairs = 0;
    let mut exact = 0;
    let mut total = 0;
    for format in Format::ALL {
        for &model in format.models() {
            pairs += 1;
            for _ in 0..8 {
                let cam = random_camera(&mut r, model, format);
                let text = match format_camera(&cam, format) {
                    Ok(t) => t,
                    Err(e) => panic!("{format} {model}: {e}\n{:?}", cam.params()),
                };
                let back = reread(&text);
                // MATLAB's camera has a refitted invpol (it has none of its own).
                let skip: &[&str] = if format == Format::Matlab {
                    &["invpol"]
                } else {
                    &[]
                };
                assert_same(&cam, &back, &format!("{format} {model}\n{text}"), skip);
                total += 1;
                if normal_params(&cam) == normal_params(&back) {
                    exact += 1;
                }
                // What the format's name implies is what the text is.
                let first = text.lines().next().unwrap_or("");
                match format {
                    Format::Opencv => assert_eq!(first, "%YAML:1.0"),
                    Format::Kalibr => assert_eq!(first, "cam0:"),
                    Format::Basalt | Format::Matlab => assert!(first.starts_with('{')),
                    Format::Colmap => assert!(text.contains("\n1 ")),
                    Format::Ros => assert!(text.contains("projection_matrix:")),
                    Format::Ocamcalib => assert!(first.starts_with("#polynomial")),
                }
            }
        }
    }
    assert_eq!(pairs, 1 + 3 + 6 + 5 + 2 + 3 + 1);
    // Bit for bit except COLMAP's +0.5 and MATLAB's stretch and centre (and its invpol).
    println!("{exact} of {total} round trips bit-exact");
    assert!(exact * 2 > total, "{exact} of {total} bit-exact");
}

#[test]
fn a_model_a_format_cannot_hold_is_refused_naming_the_formats_that_can() {
    let mut r = Rng(7);
    for model in ModelKind::ALL {
        let cam = random_camera(&mut r, model, Format::Opencv);
        for format in Format::ALL {
            if format.holds(model) {
                continue;
            }
            let msg = format_camera(&cam, format)
                .expect_err("refused")
                .to_string();
            assert!(
                msg.contains(&format!("cannot hold a {model} camera")),
                "{msg}"
            );
            for f in Format::holding(model) {
                assert!(msg.contains(f.name()), "{format} {model}: {msg}");
            }
        }
    }
    // A value the format has no place for names the parameter and where it fits.
    let base = Radtan {
        width: 640,
        height: 480,
        fx: 500.0,
        fy: 500.0,
        cx: 320.0,
        cy: 240.0,
        skew: 0.0,
        dist: vec![-0.1, 0.01, 0.0, 0.0, 0.003],
    };
    let k3 = Camera::new(LensParams::Radtan(base.clone())).unwrap();
    let msg = format_camera(&k3, Format::Kalibr).unwrap_err().to_string();
    assert!(
        msg.contains("k3 = 0.003") && msg.contains("opencv"),
        "{msg}"
    );
    let k3_colmap = format_camera(&k3, Format::Colmap).expect("FULL_OPENCV");
    assert!(k3_colmap.contains(" FULL_OPENCV "), "{k3_colmap}");
    let skew = Camera::new(LensParams::Radtan(Radtan {
        skew: 0.25,
        dist: vec![0.0; 4],
        ..base.clone()
    }))
    .unwrap();
    for f in [Format::Kalibr, Format::Colmap] {
        let msg = format_camera(&skew, f).unwrap_err().to_string();
        assert!(
            msg.contains("skew") && msg.contains("opencv or ros"),
            "{f}: {msg}"
        );
    }
    let s1 = Camera::new(LensParams::Radtan(Radtan {
        dist: vec![
            -0.1, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.001, 0.0, 0.0, 0.0,
        ],
        ..base
    }))
    .unwrap();
    let msg = format_camera(&s1, Format::Ros).unwrap_err().to_string();
    assert!(
        msg.contains("s1 = 0.001") && msg.contains("opencv"),
        "{msg}"
    );
    // MATLAB has no a1.
    let ocam = omniwarp::assets::sample_camera();
    let mut c = ocam.ocam().unwrap().coeffs().clone();
    c.ss[1] = 1e-4;
    let a1 = Camera::new(LensParams::Ocam(c)).unwrap();
    let msg = format_camera(&a1, Format::Matlab).unwrap_err().to_string();
    assert!(
        msg.contains("a1 = 0.0001") && msg.contains("no a1"),
        "{msg}"
    );
}

/// A path in a fresh folder of test `test`.
fn scratch(test: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir()
        .join(format!("omniwarp_calib_write_{}", std::process::id()))
        .join(test);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn writing_is_atomic_and_a_refused_camera_writes_nothing() {
    let ucm = random_camera(&mut Rng(3), ModelKind::Ucm, Format::Basalt);
    let path = scratch("atomic", "keep.yaml");
    std::fs::write(&path, "existing\n").unwrap();
    let err = write_camera(&path, &ucm, Format::Opencv)
        .unwrap_err()
        .to_string();
    assert!(err.contains("basalt"), "{err}");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "existing\n");
    let xml = scratch("atomic", "keep.xml");
    std::fs::write(&xml, "existing\n").unwrap();
    assert!(write_camera(&xml, &ucm, Format::Opencv).is_err());
    assert_eq!(std::fs::read_to_string(&xml).unwrap(), "existing\n");
    // A folder that is not there: an error, no file.
    let nowhere = scratch("atomic", "no/such/folder/cam.json");
    assert!(write_camera(&nowhere, &ucm, Format::Basalt).is_err());
    assert!(!nowhere.exists());
    // Written, it replaces the file and reads back; no temporary file is left beside it.
    let json = scratch("atomic", "ucm.json");
    std::fs::write(&json, "existing\n").unwrap();
    write_camera(&json, &ucm, Format::Basalt).unwrap();
    let back = omniwarp::io::read_camera(&json).unwrap();
    assert_eq!(back, ucm);
    // XML for an OpenCV path ending in .xml, read back by our reader.
    let kb4 = random_camera(&mut Rng(4), ModelKind::Kb4, Format::Opencv);
    write_camera(&xml, &kb4, Format::Opencv).unwrap();
    let text = std::fs::read_to_string(&xml).unwrap();
    assert!(text.contains("<opencv_storage>"), "{text}");
    assert_eq!(omniwarp::io::read_camera(&xml).unwrap(), kb4);
    let dir = json.parent().unwrap();
    let names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names
            .iter()
            .all(|n| ["keep.yaml", "keep.xml", "ucm.json"].contains(&n.as_str())),
        "{names:?}"
    );
}

/// MATLAB's projection (shared/models.md §2.6, from computeImageProjection): OpenCV-axes
/// point -> 1-based (u', v') = (col, row), the smallest positive root of
/// a0 + (a1 - m) rho + a2 rho² + a3 rho³ + a4 rho⁴ with a1 = 0, m = z / |(x, y)|.
fn matlab_project(j: &serde_json::Value, p: DVec3) -> Option<DVec2> {
    let f = |k: &str, i: usize| j[k][i].as_f64().unwrap();
    let a = [
        f("MappingCoefficients", 0),
        0.0,
        f("MappingCoefficients", 1),
        f("MappingCoefficients", 2),
        f("MappingCoefficients", 3),
    ];
    let s = &j["StretchMatrix"];
    let (c, d, e) = (
        s[0][0].as_f64().unwrap(),
        s[0][1].as_f64().unwrap(),
        s[1][0].as_f64().unwrap(),
    );
    let n = p.x.hypot(p.y);
    let m = p.z / n;
    let poly = |r: f64| a[0] + (a[1] - m) * r + a[2] * r * r + a[3] * r.powi(3) + a[4] * r.powi(4);
    // The smallest positive root: the first sign change on a fine grid, then bisection.
    let step = 0.25;
    let mut lo = 0.0;
    let mut hit = None;
    for k in 1..40_000 {
        let hi = f64::from(k) * step;
        if poly(lo).signum() != poly(hi).signum() {
            hit = Some((lo, hi));
            break;
        }
        lo = hi;
    }
    let (mut lo, mut hi) = hit?;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if poly(lo).signum() == poly(mid).signum() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let rho = 0.5 * (lo + hi);
    let (u, v) = (p.x / n * rho, p.y / n * rho);
    Some(DVec2::new(
        c * u + d * v + f("DistortionCenter", 0),
        e * u + v + f("DistortionCenter", 1),
    ))
}

#[test]
fn matlab_both_ways_and_its_own_projection_agrees() {
    // MATLAB JSON -> camera -> MATLAB JSON: the same numbers.
    let json = r#"{"MappingCoefficients":[347.2,-0.0012,1.5e-6,-2.3e-9],"DistortionCenter":[640.7,481.2],"StretchMatrix":[[1.0004,0.0003],[-0.0002,1]],"ImageSize":[960,1280],"Other":"ignored"}"#;
    let cam = reread(json);
    assert_eq!(cam.kind(), ModelKind::Ocamcalib);
    let m = cam.ocam().unwrap();
    assert_eq!((m.height, m.width), (960, 1280));
    assert_eq!(
        (m.xc, m.yc),
        (480.2, 639.7),
        "1-based (cx, cy) -> 0-based (row, col)"
    );
    assert_eq!(m.ss[1], 0.0);
    assert!(m.ss[0] < 0.0);
    let again = format_camera(&cam, Format::Matlab).unwrap();
    let (x, y): (serde_json::Value, serde_json::Value) = (
        serde_json::from_str(json).unwrap(),
        serde_json::from_str(&again).unwrap(),
    );
    for key in [
        "MappingCoefficients",
        "DistortionCenter",
        "StretchMatrix",
        "ImageSize",
    ] {
        let flat = |v: &serde_json::Value| -> Vec<f64> {
            match v {
                serde_json::Value::Array(a) => a
                    .iter()
                    .flat_map(|e| match e {
                        serde_json::Value::Array(b) => {
                            b.iter().map(|n| n.as_f64().unwrap()).collect()
                        }
                        n => vec![n.as_f64().unwrap()],
                    })
                    .collect(),
                _ => panic!("{key}"),
            }
        };
        let (a, b) = (flat(&x[key]), flat(&y[key]));
        assert_eq!(a.len(), b.len(), "{key}");
        for (p, q) in a.iter().zip(&b) {
            assert!(
                (p - q).abs() <= 1e-12 * p.abs().max(1.0),
                "{key}: {p:e} vs {q:e}"
            );
        }
    }
    // The camera projects as MATLAB does: every random ray to 1e-9 px.
    let mut r = Rng(2);
    let proj = cam.projector();
    let fov = cam.field_of_view().max_off_axis_deg.to_radians();
    let mut worst = 0.0f64;
    for _ in 0..2000 {
        let theta = r.uni(0.01, fov.min(1.6));
        let phi = r.uni(-std::f64::consts::PI, std::f64::consts::PI);
        let p = DVec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        );
        let ours = proj
            .world2cam(omniwarp::camera::cv_to_ocam(p), Projection::Exact)
            .expect("in view");
        let theirs = matlab_project(&x, p).expect("a root");
        // (col, row) 1-based vs (row, col) 0-based.
        let d = DVec2::new(ours.y + 1.0, ours.x + 1.0).distance(theirs);
        worst = worst.max(d);
    }
    println!("MATLAB projection vs omniwarp's exact: max {worst:e} px");
    assert!(worst < 1e-9, "{worst:e} px");

    // OCamCalib (a1 = 0) -> MATLAB -> OCamCalib: the same lens.
    for seed in 0..6 {
        let ocam = random_camera(&mut Rng(100 + seed), ModelKind::Ocamcalib, Format::Matlab);
        let text = format_camera(&ocam, Format::Matlab).unwrap();
        let back = reread(&text);
        assert_same(&ocam, &back, &text, &["invpol"]);
        let (p1, p2) = (ocam.projector(), back.projector());
        let j: serde_json::Value = serde_json::from_str(&text).unwrap();
        let mut worst = 0.0f64;
        let fov = ocam.field_of_view().max_off_axis_deg.to_radians();
        for _ in 0..500 {
            let theta = r.uni(0.01, fov - 0.01);
            let phi = r.uni(-std::f64::consts::PI, std::f64::consts::PI);
            let p = DVec3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            );
            let q = omniwarp::camera::cv_to_ocam(p);
            let (a, b) = (
                p1.world2cam(q, Projection::Exact),
                p2.world2cam(q, Projection::Exact),
            );
            let (a, b) = (a.expect("seen"), b.expect("seen"));
            worst = worst.max(a.distance(b));
            let m = matlab_project(&j, p).expect("a root");
            worst = worst.max(DVec2::new(a.y + 1.0, a.x + 1.0).distance(m));
            // And the pixel's ray comes back the same.
            let (ra, rb) = (
                ocam.cam2world(a.x, a.y).unwrap(),
                back.cam2world(a.x, a.y).unwrap(),
            );
            assert!(ra.distance(rb) < 1e-12, "{}", ra.distance(rb));
        }
        assert!(worst < 1e-9, "seed {seed}: {worst:e} px");
    }
}

#[test]
fn matlab_files_are_checked() {
    let fixture = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/calib/matlab_fisheye_intrinsics.json");
    let t0 = std::time::Instant::now();
    let cam = omniwarp::io::read_camera(&fixture).unwrap();
    println!(
        "1280x960 MATLAB camera read in {:.3} s",
        t0.elapsed().as_secs_f64()
    );
    let m = cam.ocam().expect("ocamcalib");
    assert_eq!((m.xc, m.yc, m.height, m.width), (480.25, 639.75, 960, 1280));
    assert_eq!(m.ss[0], -347.25 * 1.0004);
    assert_eq!((m.ss[1], m.ss.len()), (0.0, 5));
    let fit = m.invpol_error();
    assert!(fit.max_px <= 1e-3, "invpol {} px", fit.max_px);
    let bad = [
        (
            r#"{"MappingCoefficients":[-1,0,0,0],"DistortionCenter":[1,1],"StretchMatrix":[[1,0],[0,1]],"ImageSize":[10,10]}"#,
            "a0 = -1",
        ),
        (
            r#"{"MappingCoefficients":[300,0,0],"DistortionCenter":[1,1],"StretchMatrix":[[1,0],[0,1]],"ImageSize":[10,10]}"#,
            "3 values, expected 4",
        ),
        (
            r#"{"MappingCoefficients":[300,0,0,0],"DistortionCenter":[1,1],"StretchMatrix":[1,0,0,1],"ImageSize":[10,10]}"#,
            "2x2",
        ),
        (
            r#"{"MappingCoefficients":[300,0,0,0],"DistortionCenter":[1,1],"StretchMatrix":[[-1,0],[0,1]],"ImageSize":[10,10]}"#,
            "S(1,1)",
        ),
        (
            r#"{"MappingCoefficients":[300,0,0,0],"DistortionCenter":[1,1],"StretchMatrix":[[1,0],[0,1]]}"#,
            "ImageSize is missing",
        ),
    ];
    // A huge image reads quickly (the invpol fit runs on a smaller copy) and its invpol still
    // projects as the exact inverse does.
    let t0 = std::time::Instant::now();
    let huge = reread(
        r#"{"MappingCoefficients":[24000,-1.7e-5,2.1e-10,-2.6e-15],"DistortionCenter":[50000.5,40000.5],"StretchMatrix":[[1,0],[0,1]],"ImageSize":[80000,100000]}"#,
    );
    let secs = t0.elapsed().as_secs_f64();
    assert!(secs < 30.0, "{secs} s");
    let proj = huge.projector();
    let fov = huge.field_of_view().max_off_axis_deg.to_radians();
    let mut r = Rng(5);
    let mut worst = 0.0f64;
    for _ in 0..1000 {
        let theta = r.uni(0.0, fov);
        let phi = r.uni(-std::f64::consts::PI, std::f64::consts::PI);
        let q = DVec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            -theta.cos(),
        );
        let (a, b) = (
            proj.world2cam(q, Projection::Invpol).unwrap(),
            proj.world2cam(q, Projection::Exact).unwrap(),
        );
        worst = worst.max(a.distance(b));
    }
    println!("100000x80000 MATLAB camera read in {secs:.2} s; invpol vs exact max {worst:e} px");
    assert!(worst < 2e-3, "{worst:e} px");
    for (text, want) in bad {
        let msg = calib::parse_str(text, "m.json", &Select::default())
            .unwrap_err()
            .to_string();
        assert!(
            msg.starts_with("m.json") && msg.contains(want),
            "{want}: {msg}"
        );
    }
}

/// A three-camera camchain: cam1 and cam2 with T_cn_cnm1 (as Kalibr writes them).
const CHAIN: &str = "cam0:
  camera_model: ds
  intrinsics: [-0.21934749669766757, 0.5879434001849153, 311.5035934792431, 310.4208935862048,
    728.3181809093231, 539.8167845218333]
  distortion_model: none
  distortion_coeffs: []
  resolution: [1440, 1080]
  rostopic: /cam0/image_raw
cam1:
  T_cn_cnm1:
  - [0.9999480747291271, 0.0006406993329994618, -0.0101704154228592, -0.19915196073323715]
  - [-0.0005612461795760954, 0.9999693196368866, 0.007813116386227722, -0.001252903072502885]
  - [0.01017510924927833, -0.007807002581242237, 0.9999177555491544, 0.002707180449198482]
  - [0.0, 0.0, 0.0, 1.0]
  camera_model: pinhole
  intrinsics: [461.6, 460.3, 366.3, 249.0]
  distortion_model: equidistant
  distortion_coeffs: [-0.01, 0.02, -0.003, 0.0004]
  resolution: [752, 480]
cam2:
  T_cn_cnm1:
  - [0.0, 0.0, 1.0, 0.05]
  - [0.0, 1.0, 0.0, 0.0]
  - [-1.0, 0.0, 0.0, -0.1]
  - [0.0, 0.0, 0.0, 1.0]
  camera_model: omni
  intrinsics: [1.2, 700.0, 701.0, 640.0, 480.0]
  distortion_model: radtan
  distortion_coeffs: [-0.1, 0.02, 0.001, -0.001]
  resolution: [1280, 960]
";

fn rows(t: &SE3) -> [[f64; 4]; 4] {
    let m = t.matrix();
    [0, 1, 2, 3].map(|i| m.row(i).to_array())
}

#[test]
fn kalibr_chain_to_rig_and_back() {
    let chain = kalibr::read_chain(CHAIN, "chain.yaml").unwrap();
    assert_eq!(chain.len(), 3);
    assert_eq!(chain[0].t_cn_cnm1, None);
    let rig = kalibr::rig_from_camchain(CHAIN, "chain.yaml", None).unwrap();
    let names: Vec<&str> = rig.cameras.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["cam0", "cam1", "cam2"]);
    // cam0 is the vehicle frame, forward-left-up: its optical axis is the vehicle's +x.
    let c0 = &rig.cameras[0].pose;
    assert!(c0.camera_centre_in_vehicle().length() < 1e-15);
    let axis = c0.camera_direction_to_vehicle(DVec3::new(0.0, 0.0, -1.0));
    assert!((axis - DVec3::X).length() < 1e-15, "{axis}");
    // Image down (OpenCV +y) is the vehicle's -z; image right (+x) is -y.
    let down = c0.camera_direction_to_vehicle(omniwarp::camera::cv_to_ocam(DVec3::Y));
    assert!((down + DVec3::Z).length() < 1e-15, "{down}");
    // cam1's centre in cam0's OpenCV frame is -R^T t: about 0.2 m to cam0's right, which
    // is the vehicle's -y.
    let c1 = rig.cameras[1].pose.camera_centre_in_vehicle();
    assert!(
        (c1.y + 0.1991).abs() < 1e-3 && c1.x.abs() < 0.01 && c1.z.abs() < 0.01,
        "{c1}"
    );
    // Back to a camchain: the same intrinsics and transforms.
    let text = kalibr::camchain_from_rig(&rig).unwrap();
    let back = kalibr::read_chain(&text, "back.yaml").unwrap();
    assert_eq!(back.len(), 3);
    for (a, b) in chain.iter().zip(&back) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.params, b.params, "{}", a.name);
        match (&a.t_cn_cnm1, &b.t_cn_cnm1) {
            (None, None) => {}
            (Some(x), Some(y)) => {
                for (rx, ry) in x.iter().zip(y) {
                    for (p, q) in rx.iter().zip(ry) {
                        assert!((p - q).abs() < 1e-12, "{}: {p} vs {q}", a.name);
                    }
                }
            }
            other => panic!("{}: {other:?}", a.name),
        }
    }
    // With cam0's pose given, every pose moves with it and the chain is unchanged.
    let pose0 = CameraPose::from_vehicle_to_camera(SE3::new(
        SO3::from_euler_zyx(0.3, -0.2, 0.1),
        DVec3::new(0.5, -1.0, 2.0),
    ));
    let moved = kalibr::rig_from_camchain(CHAIN, "chain.yaml", Some(&pose0)).unwrap();
    for (x, y) in rows(&moved.cameras[0].pose.vehicle_to_camera())
        .iter()
        .flatten()
        .zip(rows(&pose0.vehicle_to_camera()).iter().flatten())
    {
        assert!((x - y).abs() < 1e-12, "{x} vs {y}");
    }
    let text2 = kalibr::camchain_from_rig(&moved).unwrap();
    let back2 = kalibr::read_chain(&text2, "back2.yaml").unwrap();
    for (a, b) in back.iter().zip(&back2) {
        if let (Some(x), Some(y)) = (&a.t_cn_cnm1, &b.t_cn_cnm1) {
            for (rx, ry) in x.iter().zip(y) {
                for (p, q) in rx.iter().zip(ry) {
                    assert!((p - q).abs() < 1e-12, "{p} vs {q}");
                }
            }
        }
    }
    // The relative motion of two rig cameras is T_cn_cnm1 whatever cam0's pose.
    let rel =
        rig.cameras[2].pose.vehicle_to_camera() * rig.cameras[1].pose.vehicle_to_camera().inverse();
    let rel_moved = moved.cameras[2].pose.vehicle_to_camera()
        * moved.cameras[1].pose.vehicle_to_camera().inverse();
    for (x, y) in rows(&rel)
        .iter()
        .flatten()
        .zip(rows(&rel_moved).iter().flatten())
    {
        assert!((x - y).abs() < 1e-12);
    }
}

#[test]
fn kalibr_chain_as_a_rig_file() {
    let dir = scratch("rigfile", "x").parent().unwrap().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("camchain.yaml"), CHAIN).unwrap();
    let toml =
        kalibr::rig_toml_from_camchain(CHAIN, "camchain.yaml", "camchain.yaml", None).unwrap();
    std::fs::write(dir.join("rig.toml"), &toml).unwrap();
    let from_file = omniwarp::io::rig_toml::read(dir.join("rig.toml"))
        .unwrap_or_else(|e| panic!("{e}\n{toml}"));
    let direct = kalibr::rig_from_camchain(CHAIN, "camchain.yaml", None).unwrap();
    assert_eq!(from_file.cameras.len(), 3);
    for (a, b) in from_file.cameras.iter().zip(&direct.cameras) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.model, b.model);
        for (x, y) in rows(&a.pose.vehicle_to_camera())
            .iter()
            .flatten()
            .zip(rows(&b.pose.vehicle_to_camera()).iter().flatten())
        {
            assert!((x - y).abs() < 1e-12, "{}: {x} vs {y}", a.name);
        }
    }
}

#[test]
fn kalibr_chains_are_checked() {
    let gap = CHAIN.replace("cam1:", "cam3:");
    let msg = kalibr::read_chain(&gap, "g.yaml").unwrap_err().to_string();
    assert!(msg.contains("cam1 is missing"), "{msg}");
    let no_t = CHAIN.replacen("  T_cn_cnm1:\n", "  T_other:\n", 1);
    let msg = kalibr::rig_from_camchain(&no_t, "n.yaml", None)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("cam1.T_cn_cnm1 is missing"), "{msg}");
    let not_rigid = CHAIN.replace("[0.0, 1.0, 0.0, 0.0]", "[0.0, 2.0, 0.0, 0.0]");
    let msg = kalibr::rig_from_camchain(&not_rigid, "r.yaml", None)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("cam2.T_cn_cnm1") && msg.contains("rigid"),
        "{msg}"
    );
    // A ucm camera has no Kalibr form.
    let mut rig = kalibr::rig_from_camchain(CHAIN, "c.yaml", None).unwrap();
    rig.cameras[1].model = random_camera(&mut Rng(9), ModelKind::Ucm, Format::Basalt);
    let msg = kalibr::camchain_from_rig(&rig).unwrap_err().to_string();
    assert!(msg.contains("cam1") && msg.contains("basalt"), "{msg}");
}

/// OpenCV's own FileStorage reads our YAML and XML (when OMNIWARP_PYTHON names a python with
/// cv2; skipped with a line otherwise).
#[test]
fn opencv_filestorage_reads_what_we_write() {
    let Some(py) = std::env::var_os("OMNIWARP_PYTHON") else {
        println!(
            "skipped: set OMNIWARP_PYTHON to a python with cv2 (opencv-python-headless) to run"
        );
        return;
    };
    let script = r#"
import sys, json, cv2
out = []
for path in sys.argv[1:]:
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
    assert fs.isOpened(), path
    d = {"w": int(fs.getNode("image_width").real()), "h": int(fs.getNode("image_height").real()),
         "K": fs.getNode("camera_matrix").mat().flatten().tolist(),
         "D": fs.getNode("distortion_coefficients").mat().flatten().tolist()}
    xi = fs.getNode("xi")
    if not xi.empty():
        d["xi"] = xi.mat().flatten().tolist()
    fm = fs.getNode("fisheye_model")
    if not fm.empty():
        d["fisheye"] = int(fm.real())
    out.append(d)
print(json.dumps(out))
"#;
    let mut r = Rng(11);
    let mut paths = Vec::new();
    let mut cams = Vec::new();
    for model in [ModelKind::Radtan, ModelKind::Kb4, ModelKind::Mei] {
        for k in 0..4 {
            let cam = random_camera(&mut r, model, Format::Opencv);
            for ext in ["yml", "xml"] {
                let p = scratch("cv2", &format!("cv_{model}_{k}.{ext}"));
                write_camera(&p, &cam, Format::Opencv).unwrap();
                paths.push(p);
                cams.push(cam.clone());
            }
        }
    }
    let out = std::process::Command::new(py)
        .arg("-c")
        .arg(script)
        .args(&paths)
        .output()
        .expect("run OMNIWARP_PYTHON");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(got.len(), cams.len());
    let exact = std::cell::Cell::new(0usize);
    let values = std::cell::Cell::new(0usize);
    let close = |a: f64, b: f64, what: &str| {
        assert!(
            (a - b).abs() <= 1e-12 * a.abs().max(1.0),
            "{what}: {a:e} vs {b:e}"
        );
        values.set(values.get() + 1);
        if a.to_bits() == b.to_bits() {
            exact.set(exact.get() + 1);
        }
    };
    let mut n = 0;
    for ((cam, g), path) in cams.iter().zip(&got).zip(&paths) {
        let what = path.display().to_string();
        let v = |k: &str| -> Vec<f64> {
            g[k].as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        assert_eq!(g["w"].as_u64().unwrap() as u32, cam.width(), "{what}");
        assert_eq!(g["h"].as_u64().unwrap() as u32, cam.height(), "{what}");
        let (k, d, xi, fisheye) = match cam.params() {
            LensParams::Radtan(l) => (
                [l.fx, l.skew, l.cx, 0.0, l.fy, l.cy, 0.0, 0.0, 1.0],
                l.dist.clone(),
                None,
                Some(0),
            ),
            LensParams::Kb4(l) => (
                [l.fx, 0.0, l.cx, 0.0, l.fy, l.cy, 0.0, 0.0, 1.0],
                l.k.to_vec(),
                None,
                Some(1),
            ),
            LensParams::Mei(l) => (
                [l.fx, l.skew, l.cx, 0.0, l.fy, l.cy, 0.0, 0.0, 1.0],
                l.dist.to_vec(),
                Some(l.xi),
                None,
            ),
            other => panic!("{other:?}"),
        };
        let gk = v("K");
        assert_eq!(gk.len(), 9, "{what}");
        for (a, b) in k.iter().zip(&gk) {
            close(*a, *b, &what);
        }
        let gd = v("D");
        assert_eq!(gd.len(), d.len(), "{what}");
        for (a, b) in d.iter().zip(&gd) {
            close(*a, *b, &what);
        }
        match xi {
            Some(x) => close(x, v("xi")[0], &what),
            None => assert!(g.get("xi").is_none(), "{what}"),
        }
        assert_eq!(g.get("fisheye").and_then(|f| f.as_i64()), fisheye, "{what}");
        n += 1;
    }
    println!(
        "cv2.FileStorage read {n} files (YAML and XML) equal to 1e-12; {} of {} values bit-exact",
        exact.get(),
        values.get()
    );
}

#[test]
fn ocamcalib_text_is_the_toolbox_layout() {
    let cam = omniwarp::assets::sample_camera();
    let text = format_camera(&cam, Format::Ocamcalib).unwrap();
    let data: Vec<&str> = text
        .lines()
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect();
    // ss as the toolbox's %e spells it (shortest digits), invpol, centre (row col), affine,
    // size (height width).
    assert_eq!(
        data[0],
        "5 -4.714441e+02 0e+00 7.356108e-04 -3.773045e-07 5.800006e-10"
    );
    assert!(
        data[1].starts_with("10 772.40547 504.754051 "),
        "{}",
        data[1]
    );
    assert_eq!(data[2], "794.308657 798.175741");
    assert_eq!(data[3], "1.000305 -0.000277 -0.000925");
    assert_eq!(data[4], "1600 1600");
    assert_eq!(reread(&text), cam);
}

/// PyYAML (Kalibr's and ROS python's YAML reader: YAML 1.1, where `1e-7` would be a string)
/// reads every number of our Kalibr camchain and ROS camera_info as the float we wrote (when
/// OMNIWARP_PYTHON names a python with PyYAML; skipped with a line otherwise).
#[test]
fn pyyaml_reads_our_numbers_as_floats() {
    let Some(py) = std::env::var_os("OMNIWARP_PYTHON") else {
        println!("skipped: set OMNIWARP_PYTHON to a python with PyYAML to run");
        return;
    };
    let script = r#"
import sys, json
try:
    import yaml
except ImportError:
    print("null"); sys.exit(0)
def floats(v, out):
    if isinstance(v, dict):
        for k in sorted(v): floats(v[k], out)
    elif isinstance(v, list):
        for x in v: floats(x, out)
    elif isinstance(v, float):
        out.append(v)
    elif isinstance(v, str) and any(c.isdigit() for c in v) and not v.startswith("/"):
        raise SystemExit("a number read as a string: %r" % v)
res = []
for path in sys.argv[1:]:
    out = []
    floats(yaml.safe_load(open(path)), out)
    res.append(out)
print(json.dumps(res))
"#;
    // Numbers of every form: tiny (exponent), large, negative zero.
    let kb4 = Camera::new(LensParams::Kb4(Kb4 {
        width: 1280,
        height: 960,
        fx: 412.5,
        fy: 411.25,
        cx: 640.1,
        cy: 480.0,
        k: [-0.0125, 1.0e-7, -2.5e-9, -0.0],
    }))
    .unwrap();
    let radtan = Camera::new(LensParams::Radtan(Radtan {
        width: 640,
        height: 480,
        fx: 500.0,
        fy: 501.0,
        cx: 320.0,
        cy: 240.0,
        skew: 0.0,
        dist: vec![-0.1, 3e-6, 1e-8, -4e-7, 2e-5],
    }))
    .unwrap();
    let mut rig = kalibr::rig_from_camchain(CHAIN, "c.yaml", None).unwrap();
    rig.cameras[1].model = kb4.clone();
    let chain = kalibr::camchain_from_rig(&rig).unwrap();
    let texts = [
        chain.clone(),
        format_camera(&kb4, Format::Kalibr).unwrap(),
        format_camera(&radtan, Format::Ros).unwrap(),
        format_camera(&kb4, Format::Ros).unwrap(),
    ];
    let paths: Vec<PathBuf> = texts
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let p = scratch("pyyaml", &format!("f{i}.yaml"));
            std::fs::write(&p, t).unwrap();
            p
        })
        .collect();
    let out = std::process::Command::new(py)
        .arg("-c")
        .arg(script)
        .args(&paths)
        .output()
        .expect("run OMNIWARP_PYTHON");
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let got: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    if got.is_null() {
        println!("skipped: OMNIWARP_PYTHON has no PyYAML");
        return;
    }
    // What each file holds as floats, in PyYAML's sorted-key order, must include our values.
    let want_kb4 = [412.5, 411.25, 640.1, 480.0, -0.0125, 1.0e-7, -2.5e-9, -0.0];
    let mut n = 0;
    for (i, vals) in got.as_array().unwrap().iter().enumerate() {
        let vals: Vec<f64> = vals
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let has = |x: f64| vals.iter().any(|v| v.to_bits() == x.to_bits());
        let want: &[f64] = match i {
            0 | 1 | 3 => &want_kb4,
            _ => &[500.0, 501.0, 320.0, 240.0, -0.1, 3e-6, 1e-8, -4e-7, 2e-5],
        };
        for &x in want {
            assert!(has(x), "file {i}: {x:e} not among {vals:?}\n{}", texts[i]);
            n += 1;
        }
    }
    println!("PyYAML read {n} numbers of 4 files as the same floats");
}

#[test]
fn open_vins_chain_poses_come_from_t_imu_cam() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/calib/kalibr_openvins_euroc.yaml");
    let text = std::fs::read_to_string(&path).unwrap();
    let chain = kalibr::read_chain(&text, "euroc").unwrap();
    assert!(chain
        .iter()
        .all(|c| c.t_cn_cnm1.is_none() && c.t_cam_imu.is_some()));
    let rig = kalibr::rig_from_camchain(&text, "euroc", None).unwrap();
    // Independently: cam1's centre in cam0's OpenCV frame is R_C0toI^T (p_C1inI - p_C0inI),
    // from the file's T_imu_cam (rotation camera -> IMU, camera position in the IMU frame).
    let r0 = [
        [0.0148655429818, -0.999880929698, 0.00414029679422],
        [0.999557249008, 0.0149672133247, 0.025715529948],
        [-0.0257744366974, 0.00375618835797, 0.999660727178],
    ];
    let p0 = [-0.0216401454975, -0.064676986768, 0.00981073058949];
    let p1 = [-0.0198435579556, 0.0453689425024, 0.00786212447038];
    let d = [p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]];
    let c = [0, 1, 2].map(|j| (0..3).map(|i| r0[i][j] * d[i]).sum::<f64>());
    // cam0's OpenCV (x right, y down, z forward) -> the vehicle's forward-left-up.
    let want = DVec3::new(c[2], -c[0], -c[1]);
    let got = rig.cameras[1].pose.camera_centre_in_vehicle();
    println!(
        "cam1 centre {got}: {:e} m from the independent value",
        (got - want).length()
    );
    assert!((got - want).length() < 1e-12, "{got} vs {want}");
    // EuRoC's stereo baseline: about 11 cm to cam0's right.
    assert!((got.y + 0.11).abs() < 0.01, "{got}");
}
