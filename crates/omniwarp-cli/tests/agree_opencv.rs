//! `omniwarp lut --calib FILE.yml --k fx,fy,cx,cy --size WxH` against the maps OpenCV's
//! `initUndistortRectifyMap` computes from the same files (tests/fixtures/maps, written by
//! tests/fixtures/gen_maps.py: kb4 from a `fisheye_model: 1` YAML with cv2.fisheye, radtan
//! with 5, 8, 12 and 14 coefficients with cv2, mei with cv2.omnidir), wherever OpenCV's map
//! lands inside the image and omniwarp has a source (the library's agree_opencv test explains
//! the few pixels where OpenCV folds back past the model's range; here their count must be the
//! generator's): 2e-4 px with `--backend cpu`, 1e-3 px with `native` (and `gpu` where
//! OMNIWARP_REQUIRE_GPU=1).

mod common;

use std::path::PathBuf;

use common::cli::*;
use omniwarp::image::NO_SOURCE;
use serde_json::Value;

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn maps_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("tests/fixtures/maps")
}

fn s(p: &std::path::Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn backends() -> Vec<(&'static str, f64)> {
    let mut v = vec![("cpu", 2e-4), ("native", 1e-3)];
    if std::env::var("OMNIWARP_REQUIRE_GPU").is_ok_and(|v| v == "1") {
        v.push(("gpu", 1e-3));
    }
    v
}

fn agree(file: &str) -> TestResult {
    let dir = maps_dir();
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(dir.join(file))?)?;
    let tmp = tmp(&format!("agree-{file}"));
    let out = tmp.join("lut.npy");
    for case in doc["cases"].as_array().ok_or("cases")? {
        let name = case["name"].as_str().ok_or("name")?;
        let calib = dir.join(case["calib"].as_str().ok_or("calib")?);
        let k: Vec<String> = case["knew"]
            .as_array()
            .ok_or("knew")?
            .iter()
            .map(|v| format!("{:?}", num(v)))
            .collect();
        let size = case["size"].as_array().ok_or("size")?;
        let size = format!("{}x{}", num(&size[0]), num(&size[1]));
        let cs = case["calib_size"].as_array().ok_or("calib_size")?;
        let (w, h) = (num(&cs[0]) as f32 - 1.0, num(&cs[1]) as f32 - 1.0);
        let cv = omniwarp::io::npy::read_lut(dir.join(case["map"].as_str().ok_or("map")?))?;
        for (backend, tol) in backends() {
            let _ = std::fs::remove_file(&out);
            let k = k.join(",");
            let r = run(
                &[
                    "lut",
                    "--calib",
                    s(&calib),
                    "--k",
                    &k,
                    "--size",
                    &size,
                    "--out",
                    s(&out),
                    "--backend",
                    backend,
                ],
                "",
            )?;
            assert!(r.status.success(), "{name}: {}", text(&r.stderr));
            let lut = omniwarp::io::npy::read_lut(&out)?;
            assert_eq!((lut.width, lut.height), (cv.width, cv.height), "{name}");
            let (mut worst, mut compared, mut excluded) = (0.0f64, 0usize, 0usize);
            for y in 0..cv.height {
                for x in 0..cv.width {
                    let [cu, cv_] = cv.at(x, y);
                    if !(cu >= 0.0 && cv_ >= 0.0 && cu <= w && cv_ <= h) {
                        continue;
                    }
                    let [u, v] = lut.at(x, y);
                    if u == NO_SOURCE {
                        excluded += 1;
                        continue;
                    }
                    let err = f64::from(u - cu).hypot(f64::from(v - cv_));
                    assert!(
                        err <= tol,
                        "{name} --backend {backend}: ({x}, {y}) {u},{v} against OpenCV's \
                         {cu},{cv_} ({err:e} px)"
                    );
                    worst = worst.max(err);
                    compared += 1;
                }
            }
            println!(
                "{name}: omniwarp lut --k {k} --size {size} --backend {backend}: worst {worst:.3e} \
                 px over {compared} pixels, {excluded} excluded"
            );
            assert_eq!(
                excluded,
                num(&case["folded_inside"]) as usize,
                "{name} --backend {backend}: pixels without a source where OpenCV's map is inside"
            );
            assert_eq!(compared + excluded, num(&case["inside"]) as usize, "{name}");
        }
    }
    Ok(())
}

#[test]
fn lut_equals_opencv_fisheye_and_pinhole_maps() -> TestResult {
    agree("opencv.json")
}

#[test]
fn lut_equals_opencv_omnidir_maps() -> TestResult {
    agree("omnidir.json")
}
