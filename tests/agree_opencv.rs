//! Agreement with OpenCV's undistortion maps: calibration files written by cv2.FileStorage,
//! read by `io::read_camera`, and the view `--k fx,fy,cx,cy --size WxH` builds, give the LUT
//! OpenCV's `initUndistortRectifyMap` computes (cv2.fisheye for kb4, cv2 for radtan with 5, 8,
//! 12 and 14 coefficients, cv2.omnidir RECTIFY_PERSPECTIVE for mei), wherever OpenCV's map lands
//! inside the image: within [`REFERENCE_PX`] on the f64 engine and [`F32_PX`] on the f32 ones.
//! The fixtures are written by tests/fixtures/gen_maps.py (run by hand; the JSON files record
//! the versions). The same files' cameras also project OpenCV's `projectPoints` points to 1e-9 px.
//!
//! OpenCV's maps project every output ray forward, with no validity test: past the model's
//! monotonic range (kb4: theta beyond the first root of d'(theta)) they fold back into the
//! image, where omniwarp says "no source". Those pixels are left out of the comparison and
//! counted: each must lie beyond the bound the generator computed in NumPy, and their number
//! must be the generator's count.

mod common;

use glam::{DVec2, DVec3};
use omniwarp::image::NO_SOURCE;
use omniwarp::{Camera, Engine, ModelKind, Projection, RemapLut, Size, View, ViewName, ViewSpec};
use serde_json::Value;

/// The f64 engine against OpenCV's map (its CV_32FC1 maps are f32: ~3e-5 px at 1000 px).
const REFERENCE_PX: f64 = 2e-4;
/// The f32 engines (native, GPU).
const F32_PX: f64 = 1e-3;
/// Camera::project_cv against projectPoints (relative beyond 1000 px).
const PROJECT_PX: f64 = 1e-9;

fn dir() -> String {
    format!("{}/tests/fixtures/maps", env!("CARGO_MANIFEST_DIR"))
}

fn load(name: &str) -> Value {
    let path = format!("{}/{name}", dir());
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The view `--k fx,fy,cx,cy --size WxH` gives (the CLI's spec, resolved by the library).
fn k_view(camera: &Camera, case: &Value) -> View {
    let k: Vec<f64> = case["knew"]
        .as_array()
        .expect("knew")
        .iter()
        .map(f)
        .collect();
    let size = case["size"].as_array().expect("size");
    let spec = ViewSpec {
        view: ViewName::Perspective,
        k: Some(k),
        size: Some(Size {
            width: f(&size[0]) as u32,
            height: f(&size[1]) as u32,
        }),
        ..ViewSpec::default()
    };
    let mut views = spec.resolve(camera).expect("the --k view resolves");
    assert_eq!(views.len(), 1);
    views.remove(0).view
}

/// The model's bound as the generator states it: whether the view's ray at (row, col) lies
/// beyond it (kb4 / mei: off-axis angle past theta_max; radtan: pinhole radius past r_max).
fn beyond(case: &Value, view: &View, row: u32, col: u32) -> bool {
    let ray = view
        .ray(f64::from(row), f64::from(col))
        .expect("a pinhole view has a ray at every pixel");
    // Library axes: optical axis -z.
    let (off, z) = (ray.x.hypot(ray.y), -ray.z);
    match case["model"].as_str().expect("model") {
        "radtan" => case["r_max"].as_f64().is_some_and(|r_max| off / z > r_max),
        _ => off.atan2(z) > f(&case["theta_max"]),
    }
}

/// What one engine's LUT did against OpenCV's map.
#[derive(Debug, Default)]
struct Agreement {
    worst_px: f64,
    compared: usize,
    outside: usize,
    excluded: usize,
}

/// `lut` against OpenCV's `cv` over the pixels where `cv` lands inside the camera's image;
/// panics on an excluded pixel the bound does not explain, or a disagreement above `tol`.
fn compare(
    case: &Value,
    camera: &Camera,
    view: &View,
    lut: &RemapLut,
    cv: &RemapLut,
    tol: f64,
) -> Agreement {
    let name = case["name"].as_str().unwrap_or("?");
    let (w, h) = (camera.width() as f32 - 1.0, camera.height() as f32 - 1.0);
    let mut a = Agreement::default();
    for y in 0..cv.height {
        for x in 0..cv.width {
            let [cu, cv_] = cv.at(x, y);
            if !(cu >= 0.0 && cv_ >= 0.0 && cu <= w && cv_ <= h) {
                a.outside += 1;
                continue;
            }
            let [u, v] = lut.at(x, y);
            if u == NO_SOURCE {
                assert!(
                    beyond(case, view, y, x),
                    "{name}: pixel ({x}, {y}) has no source, OpenCV's map {cu}, {cv_} is inside \
                     and its ray is within the model's monotonic range"
                );
                a.excluded += 1;
                continue;
            }
            let err = f64::from(u - cu).hypot(f64::from(v - cv_));
            assert!(
                err <= tol,
                "{name}: pixel ({x}, {y}): {u}, {v} against OpenCV's {cu}, {cv_} ({err:e} px)"
            );
            a.worst_px = a.worst_px.max(err);
            a.compared += 1;
        }
    }
    a
}

fn engines() -> Vec<(Engine, f64)> {
    let mut v = vec![(Engine::Reference, REFERENCE_PX), (Engine::Native, F32_PX)];
    if let Some(gpu) = common::gpu_engine() {
        v.push((gpu, F32_PX));
    }
    v
}

fn model_kind(name: &str) -> ModelKind {
    match name {
        "kb4" => ModelKind::Kb4,
        "radtan" => ModelKind::Radtan,
        "mei" => ModelKind::Mei,
        other => panic!("unexpected model {other}"),
    }
}

fn agree(file: &str) {
    let doc = load(file);
    let cases = doc["cases"].as_array().expect("cases");
    assert!(!cases.is_empty());
    let engines = engines();
    for case in cases {
        let name = case["name"].as_str().expect("name");
        let calib = format!("{}/{}", dir(), case["calib"].as_str().expect("calib"));
        let camera = omniwarp::io::read_camera(&calib).unwrap_or_else(|e| panic!("{calib}: {e}"));
        assert_eq!(camera.kind(), model_kind(case["model"].as_str().unwrap()));
        let size = case["calib_size"].as_array().expect("calib_size");
        assert_eq!(
            (camera.width(), camera.height()),
            (f(&size[0]) as u32, f(&size[1]) as u32)
        );
        let view = k_view(&camera, case);
        let map = format!("{}/{}", dir(), case["map"].as_str().expect("map"));
        let cv = omniwarp::io::npy::read_lut(&map).unwrap_or_else(|e| panic!("{map}: {e}"));
        assert_eq!((cv.width, cv.height), (view.width, view.height));
        let inside = f(&case["inside"]) as usize;
        let folded = f(&case["folded_inside"]) as usize;
        for (engine, tol) in &engines {
            let lut = engine
                .lut(&camera, &view, Projection::Exact)
                .unwrap_or_else(|e| panic!("{name} on {}: {e}", engine.name()));
            let a = compare(case, &camera, &view, &lut, &cv, *tol);
            println!(
                "{name} ({file}, {}x{}) on {}: worst {:.3e} px over {} pixels; {} outside the \
                 image, {} excluded (beyond the monotonic range, OpenCV folds)",
                view.width,
                view.height,
                engine.name(),
                a.worst_px,
                a.compared,
                a.outside,
                a.excluded
            );
            assert_eq!(a.compared + a.excluded, inside, "{name}: inside pixels");
            assert_eq!(
                a.excluded,
                folded,
                "{name} on {}: excluded pixels against the generator's count",
                engine.name()
            );
            assert!(
                a.compared * 2 > inside,
                "{name}: most inside pixels compared"
            );
        }
        // The same camera projects OpenCV's projectPoints points.
        let pts = case["points"].as_array().expect("points");
        let pxs = case["pixels"].as_array().expect("pixels");
        assert!(pts.len() >= 8 && pts.len() == pxs.len());
        let mut worst = 0.0f64;
        for (p, q) in pts.iter().zip(pxs) {
            let p = DVec3::new(f(&p[0]), f(&p[1]), f(&p[2]));
            let want = DVec2::new(f(&q[0]), f(&q[1]));
            let got = camera
                .project_cv(p)
                .unwrap_or_else(|| panic!("{name}: {p} has no pixel (OpenCV: {want})"));
            let err = got.distance(want);
            assert!(
                err <= PROJECT_PX * (want.length() / 1e3).max(1.0),
                "{name}: project_cv({p}) = {got}, OpenCV {want} ({err:e} px)"
            );
            worst = worst.max(err);
        }
        println!(
            "{name}: Camera::project_cv against projectPoints: worst {worst:.3e} px over {} points",
            pts.len()
        );
    }
}

#[test]
fn kb4_and_radtan_luts_equal_opencv_maps() {
    agree("opencv.json");
}

#[test]
fn mei_luts_equal_opencv_omnidir_maps() {
    agree("omnidir.json");
}

/// The comparison can fail: the kb4 lens read from the same file with its principal point
/// moved by a thousandth of a pixel misses OpenCV's map by more than [`REFERENCE_PX`].
#[test]
fn a_principal_point_off_by_a_thousandth_of_a_pixel_disagrees() {
    let doc = load("opencv.json");
    let case = doc["cases"]
        .as_array()
        .expect("cases")
        .iter()
        .find(|c| c["model"] == "kb4")
        .expect("a kb4 case");
    let calib = format!("{}/{}", dir(), case["calib"].as_str().expect("calib"));
    let camera = omniwarp::io::read_camera(&calib).expect("the fixture reads");
    let view = k_view(&camera, case);
    let cv = omniwarp::io::npy::read_lut(format!("{}/{}", dir(), case["map"].as_str().unwrap()))
        .expect("the map reads");
    let omniwarp::LensParams::Kb4(mut lens) = camera.params() else {
        panic!("not kb4");
    };
    lens.cx += 1e-3;
    let moved = Camera::new(omniwarp::LensParams::Kb4(lens)).expect("still valid");
    let lut = Engine::Reference
        .lut(&moved, &view, Projection::Exact)
        .expect("the LUT");
    let worst = (0..cv.height)
        .flat_map(|y| (0..cv.width).map(move |x| (x, y)))
        .map(|(x, y)| {
            let ([u, v], [cu, cv_]) = (lut.at(x, y), cv.at(x, y));
            f64::from(u - cu).hypot(f64::from(v - cv_))
        })
        .fold(0.0f64, f64::max);
    println!("cx + 1e-3 px: worst {worst:.3e} px against OpenCV's map");
    assert!(
        worst > REFERENCE_PX,
        "a moved lens still agrees ({worst:e} px)"
    );
}
