//! The point API in OpenCV axes (`Engine::cam2world_in` / `world2cam_in` with `Axes::Opencv`)
//! against `Camera::unproject_cv` / `project_cv`: bit for bit on the f64 engines, within the
//! GPU kernels' contract on the GPU; `Axes::Ocamcalib` is `cam2world` / `world2cam` unchanged.

mod common;

use glam::{DVec2, DVec3};
use omniwarp::camera::Axes;
use omniwarp::io::calib::Select;
use omniwarp::{Camera, Engine, Projection};

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn cameras() -> Result<Vec<Camera>, omniwarp::Error> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/calib");
    let mut out = vec![Camera::from(omniwarp::assets::sample_model())];
    for (file, camera) in [
        ("small_kb4_160x120.yml", None),
        ("small_kalibr_ds_160x120.yaml", Some("cam1")),
        ("small_basalt_eucm_160x120.json", None),
        ("small_colmap_opencv_160x120.txt", None),
        ("opencv_omnidir.yml", None),
        ("basalt_mixed_types.json", Some("0")),
        ("basalt_mixed_types.json", Some("2")),
    ] {
        out.push(omniwarp::io::read_camera_with(
            dir.join(file),
            &Select {
                camera: camera.map(str::to_string),
                model: None,
            },
        )?);
    }
    Ok(out)
}

/// Pixels (u, v) over the image, edges and a few outside it.
fn grid(cam: &Camera) -> Vec<DVec2> {
    let (w, h) = (f64::from(cam.width()), f64::from(cam.height()));
    let mut v = vec![];
    for i in -1..=17 {
        for j in -1..=13 {
            v.push(DVec2::new(
                -0.5 + w * f64::from(i) / 16.0,
                -0.5 + h * f64::from(j) / 12.0,
            ));
        }
    }
    v
}

#[test]
fn opencv_axes_equal_project_cv_and_unproject_cv() -> TestResult {
    // (engine, whether it computes in f64)
    let mut engines = vec![(Engine::Reference, true), (Engine::Native, true)];
    engines.extend(common::gpu_engine().map(|g| (g, false)));
    for cam in cameras()? {
        let uv = grid(&cam);
        for (engine, exact) in &engines {
            let exact = *exact;
            let rays = engine.cam2world_in(&cam, &uv, Axes::Opencv)?;
            let mut valid = 0;
            for (p, got) in uv.iter().zip(&rays) {
                let want = cam.unproject_cv(*p);
                // On the f32 GPU the forward hemisphere only: near a lens' limit an f32 ulp
                // moves the ray far (tests/gpu_models.rs measures the kernels; here the axes).
                let forward = want.is_some_and(|r| r.z > 0.0);
                match (want, got) {
                    _ if !exact && !forward => {}
                    (Some(w), Some(g)) if exact => assert_eq!(w, *g, "{:?} {p}", cam.kind()),
                    // The f32 kernels' accuracy is tests/gpu_models.rs's subject; here the axes:
                    // agreement to 1e-4 rad (outside the image f32 is less exact).
                    (Some(w), Some(g)) => {
                        assert!((w - *g).length() < 1e-4, "{:?} {p}: {w} {g}", cam.kind())
                    }
                    (None, None) => {}
                    // The f32 GPU may decide differently within an ulp of the valid region.
                    _ if !exact => {}
                    (w, g) => panic!("{:?} {p}: {w:?} vs {g:?}", cam.kind()),
                }
                valid += usize::from(want.is_some());
            }
            assert!(valid > uv.len() / 2, "{:?}: {valid} rays", cam.kind());
            // Back through world2cam_in: project_cv's pixel (exact), scaled rays included.
            let points: Vec<DVec3> = rays
                .iter()
                .filter_map(|r| r.map(|r| r * 3.5))
                .filter(|r| exact || r.z > 0.0)
                .collect();
            let px = engine.world2cam_in(&cam, &points, Projection::Exact, Axes::Opencv)?;
            for (p, got) in points.iter().zip(&px) {
                let want = cam.project_cv(*p);
                match (want, got) {
                    (Some(w), Some(g)) if exact => assert_eq!(w, *g, "{:?} {p}", cam.kind()),
                    (Some(w), Some(g)) => {
                        assert!((w - *g).length() < 1e-2, "{:?} {p}: {w} {g}", cam.kind())
                    }
                    (None, None) => {}
                    _ if !exact => {}
                    (w, g) => panic!("{:?} {p}: {w:?} vs {g:?}", cam.kind()),
                }
            }
            // The library's own axes: exactly the plain calls.
            let rc: Vec<DVec2> = uv.iter().map(|p| DVec2::new(p.y, p.x)).collect();
            assert_eq!(
                engine.cam2world_in(&cam, &rc, Axes::Ocamcalib)?,
                engine.cam2world(&cam, &rc)?
            );
            let lib: Vec<DVec3> = points
                .iter()
                .map(|&p| omniwarp::camera::cv_to_ocam(p))
                .collect();
            for projection in [Projection::Invpol, Projection::Exact] {
                assert_eq!(
                    engine.world2cam_in(&cam, &lib, projection, Axes::Ocamcalib)?,
                    engine.world2cam(&cam, &lib, projection)?
                );
            }
        }
    }
    Ok(())
}

#[test]
fn axes_spellings_and_conversions() -> TestResult {
    assert_eq!("opencv".parse::<Axes>()?, Axes::Opencv);
    assert_eq!(Axes::default(), Axes::Ocamcalib);
    let err = "cv".parse::<Axes>().err().ok_or("cv parsed")?;
    assert!(err.to_string().contains("ocamcalib or opencv"), "{err}");
    // OpenCV's forward (+z) is the library's optical axis (-z); right (+x) is along the
    // columns (+y); down (+y) is along the rows (+x).
    let a = Axes::Opencv;
    assert_eq!(a.to_library(DVec3::Z), -DVec3::Z);
    assert_eq!(a.to_library(DVec3::X), DVec3::Y);
    assert_eq!(a.to_library(DVec3::Y), DVec3::X);
    assert_eq!(a.pixel_to_rc(DVec2::new(3.0, 7.0)), DVec2::new(7.0, 3.0));
    let p = DVec3::new(0.25, -1.5, 2.0);
    assert_eq!(a.from_library(a.to_library(p)), p);
    assert_eq!(Axes::Ocamcalib.to_library(p), p);
    Ok(())
}
