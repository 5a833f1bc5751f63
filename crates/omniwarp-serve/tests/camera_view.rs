//! `view=camera&view_camera=ID` in process (`tower::ServiceExt::oneshot`): the LUT into
//! another stored camera equals the library's, the cache key holds the target camera (a new
//! target calibration is a miss), and a missing, unknown or malformed id, or a file path, is a
//! 4xx.

mod common;

use axum::http::StatusCode;
use common::*;
use omniwarp::{Engine, Projection, View};

/// A small double-sphere calibration (Kalibr camchain), stored as the target.
const TARGET: &str = include_str!("../../../tests/fixtures/calib/small_kalibr_ds_160x120.yaml");

async fn lut_of(s: &App, dir: &std::path::Path, query: &str) -> Res<(omniwarp::RemapLut, String)> {
    let r = s.post(&format!("/v1/cameras/cam/lut?{query}")).await?;
    let npy = expect(&r, StatusCode::OK, "")?;
    let cache = r
        .header("x-omniwarp-lut-cache")
        .unwrap_or_default()
        .to_string();
    let path = dir.join("lut.npy");
    std::fs::write(&path, &npy)?;
    let lut = omniwarp::io::npy::read_lut(&path)?;
    std::fs::remove_file(&path)?;
    Ok((lut, cache))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn view_camera_renders_into_another_stored_camera() -> TestResult {
    let dir = tmp_dir("camera-view");
    let s = App::new(config(&dir))?;
    expect(
        &s.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    expect(&s.put_camera("ds", TARGET).await?, StatusCode::CREATED, "")?;
    let source: omniwarp::Camera = small_model(0.0)?.into();
    let target = omniwarp::io::parse_camera(TARGET, "target")?;

    let (got, cache) = lut_of(&s, &dir, "view=camera&view_camera=ds&yaw=10&method=exact").await?;
    let view = View::camera(target.clone())?.rotated(omniwarp::view::rotation_from_ypr(
        10f64.to_radians(),
        0.0,
        0.0,
    ));
    let want = Engine::Native.lut(&source, &view, Projection::Exact)?;
    if (got.width, got.height) != (target.width(), target.height()) || got != want {
        return Err(format!(
            "the served camera-view LUT ({}x{}) differs from the library's",
            got.width, got.height
        )
        .into());
    }
    if cache != "miss" {
        return Err(format!("first request: cache {cache:?}").into());
    }
    let (_, cache) = lut_of(&s, &dir, "view=camera&view_camera=ds&yaw=10&method=exact").await?;
    if cache != "hit" {
        return Err(format!("second request: cache {cache:?}").into());
    }
    // The target is in the key: another target calibration under the same id is a miss, and
    // answers with the new target.
    let moved = TARGET.replacen("160", "320", 1).replacen("120", "240", 1);
    let moved_cam = omniwarp::io::parse_camera(&moved, "moved")?;
    if (moved_cam.width(), moved_cam.height()) != (320, 240) {
        return Err("the fixture's resolution line moved".into());
    }
    expect(&s.put_camera("ds", &moved).await?, StatusCode::OK, "")?;
    let (got, cache) = lut_of(&s, &dir, "view=camera&view_camera=ds&yaw=10&method=exact").await?;
    if cache != "miss" || (got.width, got.height) != (320, 240) {
        return Err(format!(
            "after a new target: cache {cache:?}, {}x{}",
            got.width, got.height
        )
        .into());
    }

    // The image route too.
    let r = s
        .undistort(
            "cam",
            "view=camera&view_camera=ds",
            "image/png",
            png(&test_image()?)?,
        )
        .await?;
    let img = decode(&expect(&r, StatusCode::OK, "")?)?;
    if (img.width, img.height) != (320, 240) {
        return Err(format!("undistort into the target: {}x{}", img.width, img.height).into());
    }

    // Errors: the client's, never a 5xx.
    for (query, status, needle) in [
        ("view=camera", StatusCode::BAD_REQUEST, "view camera needs"),
        (
            "view=camera&view_camera=nobody",
            StatusCode::NOT_FOUND,
            "view_camera \"nobody\": no such camera",
        ),
        (
            "view=camera&view_camera=..%2Fcam",
            StatusCode::BAD_REQUEST,
            "view_camera",
        ),
        (
            "view_camera=ds",
            StatusCode::BAD_REQUEST,
            "view_camera does not apply to view perspective",
        ),
        (
            "view=camera&view_calib=%2Fetc%2Fpasswd",
            StatusCode::BAD_REQUEST,
            "view_calib",
        ),
    ] {
        let r = s.post(&format!("/v1/cameras/cam/lut?{query}")).await?;
        expect(&r, status, needle).map_err(|e| format!("{query}: {e}"))?;
    }
    Ok(())
}
