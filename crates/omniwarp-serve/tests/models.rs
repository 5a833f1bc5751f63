//! Cameras of every format through the service (router in process): PUT any supported file,
//! GET its model and parameters, undistort and LUT equal to the library's on the service's
//! engine.

mod common;

use axum::body::Body;
use axum::http::{Request, StatusCode};
use common::*;
use omniwarp::camera::ModelKind;
use omniwarp::image::{ImageBuf, PixelFormat, SampleOptions};
use omniwarp::{Engine, Projection, Size, ViewSpec};

fn fixture(name: &str) -> Res<String> {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("tests/fixtures/calib")
        .join(name);
    Ok(std::fs::read_to_string(path)?)
}

/// A 160x120 RGB pattern.
fn picture() -> Res<ImageBuf> {
    let (w, h) = (160u32, 120u32);
    let mut data = Vec::with_capacity((w * h * 3) as usize);
    for y in 0..h {
        for x in 0..w {
            let check = if (x / 10 + y / 10) % 2 == 0 { 220 } else { 30 };
            data.extend([(x * 255 / (w - 1)) as u8, (y * 255 / (h - 1)) as u8, check]);
        }
    }
    Ok(ImageBuf::from_bytes(w, h, PixelFormat::Rgb8, data)?)
}

async fn put(s: &App, id: &str, ctype: &str, text: &str) -> Res<Reply> {
    s.call(
        Request::put(format!("/v1/cameras/{id}"))
            .header("content-type", ctype)
            .body(Body::from(text.to_string()))?,
    )
    .await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_format_is_stored_described_and_served() -> TestResult {
    let dir = tmp_dir("models");
    let s = App::new(config(&dir))?;
    let cases = [
        ("kb4", "small_kb4_160x120.yml", "text/plain", ModelKind::Kb4),
        (
            "ds",
            "small_kalibr_ds_160x120.yaml",
            "application/yaml",
            ModelKind::Ds,
        ),
        (
            "eucm",
            "small_basalt_eucm_160x120.json",
            "application/json",
            ModelKind::Eucm,
        ),
        (
            "radtan",
            "small_colmap_opencv_160x120.txt",
            "text/plain; charset=utf-8",
            ModelKind::Radtan,
        ),
    ];
    let src = picture()?;
    let body = png(&src)?;
    let spec = ViewSpec {
        hfov: Some(120.0),
        size: Some(Size {
            width: 64,
            height: 48,
        }),
        ..Default::default()
    };
    for (id, file, ctype, kind) in cases {
        let text = fixture(file)?;
        let cam = omniwarp::io::parse_camera(&text, file)?;
        assert_eq!(cam.kind(), kind);
        let r = put(&s, id, ctype, &text).await?;
        let v: serde_json::Value = serde_json::from_slice(&expect(&r, StatusCode::CREATED, "")?)?;
        assert_eq!(
            (v["width"].as_u64(), v["height"].as_u64()),
            (Some(160), Some(120))
        );

        // GET: the model and its parameters by name, as the library lists them.
        let v = s.get(&format!("/v1/cameras/{id}")).await?;
        let v: serde_json::Value = serde_json::from_slice(&expect(&v, StatusCode::OK, "")?)?;
        assert_eq!(v["model"], kind.name(), "{id}: {v}");
        let params = v["params"].as_object().ok_or("params")?;
        let want = cam.named_params();
        assert_eq!(params.len(), want.len(), "{id}: {v}");
        for (name, value) in &want {
            assert_eq!(params[name].as_f64(), Some(*value), "{id}: {name}");
        }
        assert!(v.get("ss").is_none() && v.get("invpol").is_none(), "{v}");
        let centre = cam.centre();
        assert_eq!(v["centre"], serde_json::json!([centre.x, centre.y]));
        // The stored file is the one sent (Accept: text/plain).
        let r = s
            .call(
                Request::get(format!("/v1/cameras/{id}"))
                    .header("accept", "text/plain")
                    .body(Body::empty())?,
            )
            .await?;
        assert_eq!(expect(&r, StatusCode::OK, "")?, text.as_bytes());

        // undistort and lut: the library's on the service's engine (native), the default
        // method being the exact projection of these models.
        let view = spec.resolve(&cam)?.remove(0).view;
        let want = omniwarp::Undistorter::new(
            Engine::Native,
            cam.clone(),
            view.clone(),
            Projection::Exact,
            SampleOptions::default(),
        )?
        .run(&src)?;
        for query in ["hfov=120&size=64x48", "hfov=120&size=64x48&method=exact"] {
            let r = s.undistort(id, query, "image/png", body.clone()).await?;
            let got = decode(&expect(&r, StatusCode::OK, "")?)?;
            assert_eq!(got, want, "{id} {query}: undistort");
        }
        assert!(want.data.iter().any(|&v| v > 0), "{id}: all black");
        let r = s
            .post(&format!("/v1/cameras/{id}/lut?hfov=120&size=64x48"))
            .await?;
        let npy = expect(&r, StatusCode::OK, "")?;
        let path = dir.join(format!("{id}.npy.out"));
        std::fs::write(&path, &npy)?;
        let got = omniwarp::io::npy::read_lut(&path)?;
        std::fs::remove_file(&path)?;
        assert_eq!(
            got,
            Engine::Native.lut(&cam, &view, Projection::Exact)?,
            "{id}: lut"
        );
        // An image of another size is refused, naming the camera's.
        let r = s
            .undistort(id, "", "image/png", png(&test_image()?)?)
            .await?;
        expect(
            &r,
            StatusCode::UNPROCESSABLE_ENTITY,
            "calibrated for 160x120",
        )?;
    }
    // The list names every camera with its size.
    let v = s.get("/v1/cameras").await?;
    let v: serde_json::Value = serde_json::from_slice(&expect(&v, StatusCode::OK, "")?)?;
    assert_eq!(v["cameras"].as_array().map(Vec::len), Some(4), "{v}");
    // The ambiguous OpenCV file is refused with the hint, and nothing is stored.
    let r = put(
        &s,
        "amb",
        "text/plain",
        &fixture("small_ambiguous_160x120.yml")?,
    )
    .await?;
    expect(&r, StatusCode::BAD_REQUEST, "fisheye_model: 1")?;
    expect(&s.get("/v1/cameras/amb").await?, StatusCode::NOT_FOUND, "")?;
    // Still not any Content-Type.
    let r = put(&s, "img", "image/png", &fixture("small_kb4_160x120.yml")?).await?;
    expect(&r, StatusCode::UNSUPPORTED_MEDIA_TYPE, "Content-Type")?;
    Ok(())
}
