//! `omniwarp lut --inverse` and STMap output (`--out FILE.exr`): the files hold what the library
//! computes, and the inverse map draws an undistorted view back onto the fisheye image.

mod common;

use std::path::{Path, PathBuf};

use common::cli::*;
use omniwarp::image::NO_SOURCE;

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn sample_image() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("assets/matsuren_0/image.jpg")
}

const VIEW: [&str; 6] = ["--sf", "3", "--size", "400x300", "--yaw", "20"];

fn lut(out: &Path, extra: &[&str]) -> TestResult {
    let c = calib();
    let args = [
        &["lut", "--calib", s(&c), "--out", s(out), "--backend", "cpu"][..],
        &VIEW,
        extra,
    ]
    .concat();
    let r = run(&args, "")?;
    assert!(r.status.success(), "{args:?}: {}", text(&r.stderr));
    Ok(())
}

/// The view of `VIEW` as the library builds it (the same flags through the library's spec).
fn library_view(camera: &omniwarp::Camera) -> omniwarp::View {
    let spec: omniwarp::ViewSpec =
        serde_json::from_str(r#"{"sf": 3, "size": "400x300", "yaw": 20}"#).expect("a view spec");
    let views = spec.resolve(camera).expect("the view");
    assert_eq!(views.len(), 1);
    views[0].view.clone()
}

/// `lut --inverse` writes the library's inverse LUT, of the calibration's size; `lut --out
/// FILE.exr` writes the STMap of the forward LUT and `--inverse --out FILE.exr` that of the
/// inverse, both as the library encodes them and decodable by the `image` crate.
#[test]
fn inverse_and_stmap_files_hold_the_library_maps() -> TestResult {
    let d = tmp("maps");
    let camera = omniwarp::assets::sample_camera();
    let view = library_view(&camera);
    let want = omniwarp::view::inverse_lut(&camera, &view)?;

    let inv = d.join("inv.npy");
    lut(&inv, &["--inverse"])?;
    let got = omniwarp::io::npy::read_lut(&inv)?;
    assert_eq!((got.width, got.height), (camera.width(), camera.height()));
    assert_eq!(got, want, "lut --inverse is the library's inverse LUT");
    let landed = got.map.iter().filter(|e| e[0] != NO_SOURCE).count();
    assert!(landed > 10_000 && landed < got.map.len(), "{landed}");

    let fwd = d.join("fwd.npy");
    lut(&fwd, &[])?;
    let forward = omniwarp::io::npy::read_lut(&fwd)?;
    for (path, map, (sw, sh), extra) in [
        (
            d.join("fwd.exr"),
            &forward,
            (camera.width(), camera.height()),
            &[][..],
        ),
        (d.join("inv.EXR"), &want, (400, 300), &["--inverse"][..]),
    ] {
        lut(&path, extra)?;
        let bytes = std::fs::read(&path)?;
        assert_eq!(
            bytes,
            omniwarp::io::stmap::encode_stmap(map, sw, sh)?,
            "{}",
            path.display()
        );
        let img =
            image::load_from_memory_with_format(&bytes, image::ImageFormat::OpenExr)?.to_rgba32f();
        assert_eq!(img.dimensions(), (map.width, map.height));
        for (px, e) in img.pixels().zip(&map.map) {
            assert_eq!(px.0, omniwarp::io::stmap::stmap_pixel(*e, sw, sh));
        }
    }
    // With side outputs (which describe the view, so need its forward LUT) the inverse is the
    // same and the mask is the one the forward command writes.
    let (inv2, m_inv, m_fwd) = (d.join("inv2.npy"), d.join("m_inv.png"), d.join("m_fwd.png"));
    lut(&inv2, &["--inverse", "--mask-out", s(&m_inv)])?;
    assert_eq!(omniwarp::io::npy::read_lut(&inv2)?, want);
    lut(&d.join("fwd2.npy"), &["--mask-out", s(&m_fwd)])?;
    assert_eq!(
        image::open(&m_inv)?.to_luma8(),
        image::open(&m_fwd)?.to_luma8()
    );
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

/// The use the inverse map is for: `remap` of the undistorted view through the inverse LUT
/// draws the view back onto the fisheye image; where the view covers the fisheye, that is the
/// fisheye image again, up to twice bilinear resampling.
#[test]
fn remap_through_the_inverse_draws_the_view_back() -> TestResult {
    let d = tmp("maps-back");
    let c = calib();
    let (view_png, inv, back) = (d.join("view.png"), d.join("inv.npy"), d.join("back.png"));
    let common = ["--interp", "bilinear", "--backend", "cpu"];
    let r = run(
        &[
            &[
                "undistort",
                "--calib",
                s(&c),
                s(&sample_image()),
                "-o",
                s(&view_png),
            ][..],
            &VIEW,
            &common,
        ]
        .concat(),
        "",
    )?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    lut(&inv, &["--inverse"])?;
    let r = run(
        &[
            &["remap", "--lut", s(&inv), s(&view_png), "-o", s(&back)][..],
            &common,
        ]
        .concat(),
        "",
    )?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    let orig = image::open(sample_image())?.to_rgb8();
    let back = image::open(&back)?.to_rgb8();
    let map = omniwarp::io::npy::read_lut(&inv)?;
    assert_eq!(orig.dimensions(), back.dimensions());
    // Fisheye pixels that land at least 2 view pixels inside the view's border.
    let (mut se, mut n, mut outside_dark) = (0.0f64, 0usize, true);
    for (k, (a, b)) in orig.pixels().zip(back.pixels()).enumerate() {
        let [x, y] = map.map[k];
        if x == NO_SOURCE {
            outside_dark &= b.0 == [0, 0, 0];
            continue;
        }
        if !(2.0..=397.0).contains(&x) || !(2.0..=297.0).contains(&y) {
            continue;
        }
        n += 1;
        for ch in 0..3 {
            se += (f64::from(a.0[ch]) - f64::from(b.0[ch])).powi(2);
        }
    }
    let psnr = 10.0 * (255.0f64.powi(2) / (se / (3 * n) as f64)).log10();
    println!("view drawn back on the fisheye: {n} pixels, PSNR {psnr:.1} dB");
    assert!(n > 10_000, "{n}");
    assert!(psnr > 30.0, "PSNR {psnr:.1} dB");
    assert!(outside_dark, "pixels with no inverse take the border (0)");
    std::fs::remove_dir_all(&d)?;
    Ok(())
}
