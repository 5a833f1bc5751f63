//! The router in process (`tower::ServiceExt::oneshot`, no socket, no subprocess): every
//! route, each bad input (a 4xx, never a crash), overload (503 + Retry-After), the time limit,
//! cancelled jobs, and concurrent PUT and undistort of one camera. Workers are held busy by
//! jobs the test submits to the service's own queue.

mod common;

use std::time::{Duration, Instant};

use axum::body::{Body, Bytes};
use axum::http::{Method, Request, StatusCode};
use common::*;
use omniwarp::image::{ImageBuf, Interp, PixelFormat, SampleOptions};
use omniwarp::{Engine, Projection, View};
use omniwarp_serve::Config;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn health_metrics_openapi_and_unknown_routes() -> TestResult {
    let dir = tmp_dir("health");
    let s = App::new(config(&dir))?;
    let v: serde_json::Value =
        serde_json::from_slice(&expect(&s.get("/healthz").await?, StatusCode::OK, "")?)?;
    if v["status"] != "ok" {
        return Err(format!("healthz {v}").into());
    }
    let v: serde_json::Value =
        serde_json::from_slice(&expect(&s.get("/readyz").await?, StatusCode::OK, "")?)?;
    let backend = v["backend"].as_str().unwrap_or_default();
    if !backend.starts_with("native CPU") || v["gpu"] != false || v["workers"] != 2 {
        return Err(format!("readyz backend {v}").into());
    }
    expect(
        &s.get("/no/such/route").await?,
        StatusCode::NOT_FOUND,
        "no such route",
    )?;
    expect(
        &s.post("/healthz").await?,
        StatusCode::METHOD_NOT_ALLOWED,
        "method not allowed",
    )?;

    // Every sample line of /metrics is `name{labels} number`; the families are there.
    let r = s.get("/metrics").await?;
    if !r
        .header("content-type")
        .unwrap_or_default()
        .starts_with("text/plain")
    {
        return Err(format!("/metrics Content-Type {:?}", r.header("content-type")).into());
    }
    let text = r.text();
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let (name, value) = line
            .rsplit_once(' ')
            .ok_or(format!("metric line {line:?}"))?;
        value
            .parse::<f64>()
            .map_err(|e| format!("metric line {line:?}: {e}"))?;
        let bare = name.split('{').next().unwrap_or_default();
        if bare.is_empty() || !bare.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(format!("metric name in {line:?}").into());
        }
        if name.contains('{') && !name.ends_with('}') {
            return Err(format!("labels in {line:?}").into());
        }
    }
    for family in [
        "omniwarp_http_requests_total{route=\"/healthz\",method=\"GET\",status=\"200\"} 1",
        "omniwarp_http_request_duration_seconds_bucket{route=\"/readyz\",le=\"+Inf\"} 1",
        "omniwarp_http_requests_total{route=\"unmatched\",method=\"GET\",status=\"404\"} 1",
        "omniwarp_queue_depth 0",
        "omniwarp_queue_capacity 16",
        "omniwarp_lut_cache_hits_total 0",
        "omniwarp_backend_info{backend=",
    ] {
        if !text.contains(family) {
            return Err(format!("/metrics lacks {family:?}:\n{text}").into());
        }
    }

    // The OpenAPI document lists exactly the routes and methods served.
    let doc: serde_json::Value =
        serde_json::from_slice(&expect(&s.get("/openapi.json").await?, StatusCode::OK, "")?)?;
    let paths = doc["paths"]
        .as_object()
        .ok_or("no paths in /openapi.json")?;
    let mut got: Vec<String> = paths
        .iter()
        .flat_map(|(p, ops)| {
            ops.as_object()
                .into_iter()
                .flat_map(|o| o.keys())
                .filter(|m| ["get", "put", "post", "delete"].contains(&m.as_str()))
                .map(move |m| format!("{m} {p}"))
        })
        .collect();
    got.sort();
    let mut want = vec![
        "get /healthz",
        "get /readyz",
        "get /metrics",
        "get /openapi.json",
        "get /v1/cameras",
        "get /v1/cameras/{id}",
        "put /v1/cameras/{id}",
        "delete /v1/cameras/{id}",
        "post /v1/cameras/{id}/undistort",
        "post /v1/cameras/{id}/lut",
    ];
    want.sort();
    if got != want {
        return Err(format!("OpenAPI routes {got:?}, expected {want:?}").into());
    }
    // ...and each of them answers (not the 404 fallback).
    for route in &want {
        let (method, path) = route.split_once(' ').ok_or("route")?;
        let path = path.replace("{id}", "nosuchcamera");
        let method = Method::from_bytes(method.to_uppercase().as_bytes())?;
        let body = s.request(method, &path).await?.text();
        if body.contains("no such route") {
            return Err(format!("{route}: not served").into());
        }
    }
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cameras_crud_and_bad_ids() -> TestResult {
    let dir = tmp_dir("crud");
    let s = App::new(config(&dir))?;
    let list = s.get("/v1/cameras").await?;
    expect(&list, StatusCode::OK, "")?;
    if list.json()?["cameras"] != serde_json::json!([]) {
        return Err(format!("empty directory lists {}", list.text()).into());
    }
    let calib = small_calib(0.0)?;
    let v: serde_json::Value = serde_json::from_slice(&expect(
        &s.put_camera("front-0", &calib).await?,
        StatusCode::CREATED,
        "",
    )?)?;
    if v["created"] != true || v["width"] != SIDE {
        return Err(format!("PUT answered {v}").into());
    }
    let v: serde_json::Value = serde_json::from_slice(&expect(
        &s.put_camera("front-0", &calib).await?,
        StatusCode::OK,
        "",
    )?)?;
    if v["created"] != false {
        return Err(format!("second PUT answered {v}").into());
    }
    let on_disk = std::fs::read_to_string(dir.join("front-0.txt"))?;
    if on_disk != calib {
        return Err("the file on disk is not the body PUT".into());
    }
    let v: serde_json::Value = serde_json::from_slice(&expect(
        &s.get("/v1/cameras/front-0").await?,
        StatusCode::OK,
        "",
    )?)?;
    let m = small_model(0.0)?;
    if v["height"] != SIDE
        || v["centre"][0].as_f64() != Some(m.xc)
        || v["ss"].as_array().map(Vec::len) != Some(m.ss.len())
    {
        return Err(format!("GET answered {v}").into());
    }
    let text = s
        .call(
            Request::get("/v1/cameras/front-0")
                .header("accept", "text/plain")
                .body(Body::empty())?,
        )
        .await?
        .text();
    if text != calib {
        return Err(format!("GET text/plain gave {text:?}").into());
    }
    let list: serde_json::Value =
        serde_json::from_slice(&expect(&s.get("/v1/cameras").await?, StatusCode::OK, "")?)?;
    if list["cameras"][0]["id"] != "front-0" || list["cameras"].as_array().map(Vec::len) != Some(1)
    {
        return Err(format!("list {list}").into());
    }

    // Bad ids, each a 400 with a JSON error; the path goes to the router as written (no
    // client normalises the dots away).
    for bad in [
        "..",
        "a.b",
        "%2e%2e",
        "..%2F..%2Fetc%2Fpasswd",
        "a%2Fb",
        &"x".repeat(65),
        "caf%C3%A9",
        "%FF",
    ] {
        for method in [Method::GET, Method::PUT, Method::DELETE] {
            let r = s
                .call(
                    Request::builder()
                        .method(method.clone())
                        .uri(format!("/v1/cameras/{bad}"))
                        .header("content-type", "text/plain")
                        .body(Body::from(calib.clone()))?,
                )
                .await?;
            expect(&r, StatusCode::BAD_REQUEST, "camera id")
                .map_err(|e| format!("{method} id {bad:?}: {e}"))?;
        }
    }
    expect(
        &s.put_camera("broken", "# not a calibration\n1 2 3\n")
            .await?,
        StatusCode::BAD_REQUEST,
        "camera broken",
    )?;
    expect(
        &s.call(
            Request::put("/v1/cameras/png")
                .header("content-type", "image/png")
                .body(Body::from(calib.clone()))?,
        )
        .await?,
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        "Content-Type",
    )?;
    expect(
        &s.put_camera("huge", &"#".repeat(2 << 20)).await?,
        StatusCode::PAYLOAD_TOO_LARGE,
        "limit",
    )?;
    expect(
        &s.call(Request::put("/v1/cameras/binary").body(Body::from(vec![0xffu8, 0xfe, 0x00]))?)
            .await?,
        StatusCode::BAD_REQUEST,
        "UTF-8",
    )?;
    // Nothing but the one camera was written, inside the directory or out of it.
    let names: Vec<String> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    if names != ["front-0.txt"] {
        return Err(format!("directory holds {names:?}").into());
    }
    if dir.parent().ok_or("parent")?.join("a.b.txt").exists() {
        return Err("a file was written outside the directory".into());
    }

    expect(
        &s.request(Method::DELETE, "/v1/cameras/front-0").await?,
        StatusCode::NO_CONTENT,
        "",
    )?;
    expect(
        &s.get("/v1/cameras/front-0").await?,
        StatusCode::NOT_FOUND,
        "no such camera",
    )?;
    expect(
        &s.request(Method::DELETE, "/v1/cameras/front-0").await?,
        StatusCode::NOT_FOUND,
        "no such camera",
    )?;
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn undistort_and_lut_match_the_library() -> TestResult {
    let dir = tmp_dir("work");
    let s = App::new(config(&dir))?;
    expect(
        &s.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    let src = test_image()?;
    let model = small_model(0.0)?;
    let want = reference(&model, &src, 80, 60)?;

    let r = s
        .undistort("cam", "size=80x60", "image/png", png(&src)?)
        .await?;
    let got = decode(&expect(&r, StatusCode::OK, "")?)?;
    if r.header("content-type") != Some("image/png") {
        return Err(format!("Content-Type {:?}", r.header("content-type")).into());
    }
    if got != want {
        return Err(format!(
            "the served image ({}x{}) differs from the library's ({}x{})",
            got.width, got.height, want.width, want.height
        )
        .into());
    }
    if r.header("x-omniwarp-lut-cache") != Some("miss") {
        return Err(format!(
            "first request: cache {:?}",
            r.header("x-omniwarp-lut-cache")
        )
        .into());
    }
    // Same view spelled another way (sf=4 is the default): a cache hit, same answer, as
    // application/octet-stream sniffed.
    let r = s
        .undistort(
            "cam",
            "sf=4&size=80x60",
            "application/octet-stream",
            png(&src)?,
        )
        .await?;
    if decode(&expect(&r, StatusCode::OK, "")?)? != want {
        return Err("the cached LUT gave another image".into());
    }
    if r.header("x-omniwarp-lut-cache") != Some("hit") {
        return Err(format!(
            "second request: cache {:?}",
            r.header("x-omniwarp-lut-cache")
        )
        .into());
    }
    if s.metric("omniwarp_lut_cache_hits_total").await? != 1.0 {
        return Err("the metrics should count one cache hit".into());
    }
    // JPEG out, JPEG in, other view kinds.
    let r = s
        .undistort(
            "cam",
            "view=cylindrical&hfov=150&size=96x48&format=jpeg&interp=bicubic",
            "image/png",
            png(&src)?,
        )
        .await?;
    let img = decode(&expect(&r, StatusCode::OK, "")?)?;
    if (img.width, img.height) != (96, 48) || r.header("content-type") != Some("image/jpeg") {
        return Err(format!("cylindrical jpeg is {}x{}", img.width, img.height).into());
    }
    let jpeg = omniwarp::io::image::encode(&src, image::ImageFormat::Jpeg, "test")?;
    let r = s
        .undistort(
            "cam",
            "view=equirect&size=64x32&yaw=-30",
            "image/jpeg",
            jpeg,
        )
        .await?;
    let img = decode(&expect(&r, StatusCode::OK, "")?)?;
    if (img.width, img.height) != (64, 32) {
        return Err(format!("equirect is {}x{}", img.width, img.height).into());
    }
    // interp=area on a thumbnail (the lens minified about 8 times): the library's area
    // filter, not its bilinear.
    let r = s
        .undistort(
            "cam",
            "size=20x15&interp=area&max_footprint=6",
            "image/png",
            png(&src)?,
        )
        .await?;
    let got = decode(&expect(&r, StatusCode::OK, "")?)?;
    let thumb = View::perspective_sf(4.0, 20, 15)?;
    let lut = Engine::Native.lut(&model.clone().into(), &thumb, Projection::Invpol)?;
    let area = SampleOptions {
        interp: Interp::Area,
        max_footprint: 6.0,
        ..SampleOptions::default()
    };
    if got != Engine::Native.remap(&src, &lut, &area, None)? {
        return Err("interp=area served another image than the library's area filter".into());
    }
    if got == reference(&model, &src, 20, 15)? {
        return Err("interp=area served bilinear's image on a minified view".into());
    }

    // The LUT as .npy, equal to the library's.
    let r = s
        .post("/v1/cameras/cam/lut?size=40x30&method=exact")
        .await?;
    let npy = expect(&r, StatusCode::OK, "")?;
    if r.header("content-disposition") != Some("attachment; filename=\"cam.npy\"") {
        return Err(format!("Content-Disposition {:?}", r.header("content-disposition")).into());
    }
    let path = dir.join("lut.npy");
    std::fs::write(&path, &npy)?;
    let got = omniwarp::io::npy::read_lut(&path)?;
    std::fs::remove_file(&path)?;
    let want = Engine::Native.lut(
        &model.into(),
        &View::perspective_sf(4.0, 40, 30)?,
        Projection::Exact,
    )?;
    if got != want {
        return Err("the served LUT differs from the library's".into());
    }
    expect(&s.get("/healthz").await?, StatusCode::OK, "")?;
    Ok(())
}

/// The cache's hits, misses and entries, from `/metrics`.
async fn cache_counts(s: &App) -> Res<(f64, f64, f64)> {
    Ok((
        s.metric("omniwarp_lut_cache_hits_total").await?,
        s.metric("omniwarp_lut_cache_misses_total").await?,
        s.metric("omniwarp_lut_cache_entries").await?,
    ))
}

/// One request and what it did to the cache: its answer's bytes, and whether the header and
/// the metrics agree it was `want` ("hit" or "miss").
async fn cached(s: &App, path: &str, query: &str, want: &str) -> Res<Vec<u8>> {
    let (h0, m0, _) = cache_counts(s).await?;
    let r = if path == "lut" {
        s.post(&format!("/v1/cameras/cam/lut?{query}")).await?
    } else {
        s.undistort("cam", query, "image/png", png(&test_image()?)?)
            .await?
    };
    let body = expect(&r, StatusCode::OK, "")?;
    let (h1, m1, _) = cache_counts(s).await?;
    let counted = match (h1 - h0, m1 - m0) {
        (1.0, 0.0) => "hit",
        (0.0, 1.0) => "miss",
        d => return Err(format!("{path}?{query}: hits/misses moved by {d:?}").into()),
    };
    if counted != want || r.header("x-omniwarp-lut-cache") != Some(want) {
        return Err(format!(
            "{path}?{query}: expected a {want}, the metrics say {counted}, the header {:?}",
            r.header("x-omniwarp-lut-cache")
        )
        .into());
    }
    Ok(body)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_cache_holds_one_plan_per_camera_version_view_and_projection() -> TestResult {
    let dir = tmp_dir("plans");
    let s = App::new(config(&dir))?;
    expect(
        &s.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    let src = test_image()?;
    let view = View::perspective_sf(4.0, 48, 36)?;
    // A miss, then a hit for the identical request.
    let first = cached(&s, "undistort", "size=48x36", "miss").await?;
    let again = cached(&s, "undistort", "size=48x36", "hit").await?;
    if first != again || decode(&first)? != reference(&small_model(0.0)?, &src, 48, 36)? {
        return Err("the cached plan gave another image than the library".into());
    }
    // The sampling options are not in the key: the same plan runs with them, and gives what
    // the library gives with them.
    let nearest = decode(&cached(&s, "undistort", "size=48x36&interp=nearest", "hit").await?)?;
    let opts = SampleOptions {
        interp: Interp::Nearest,
        ..SampleOptions::default()
    };
    let want = Engine::Native.remap(
        &src,
        &Engine::Native.lut(&small_model(0.0)?.into(), &view, Projection::Invpol)?,
        &opts,
        None,
    )?;
    if nearest != want || nearest == decode(&first)? {
        return Err("interp=nearest through the cached plan is not the library's".into());
    }
    // `/lut` of the same view shares the plan.
    cached(&s, "lut", "size=48x36", "hit").await?;
    // Another view, size or projection: another plan.
    cached(&s, "undistort", "size=48x36&sf=3", "miss").await?;
    cached(&s, "undistort", "size=48x32", "miss").await?;
    cached(&s, "undistort", "size=48x36&yaw=10", "miss").await?;
    cached(&s, "lut", "size=48x36&method=exact", "miss").await?;
    cached(&s, "lut", "size=48x36&method=exact", "hit").await?;
    if cache_counts(&s).await?.2 != 5.0 {
        return Err(format!("entries {:?}, expected 5", cache_counts(&s).await?).into());
    }
    // A PUT of a new calibration: its plans are gone, the next request is a miss and answers
    // with the new calibration.
    expect(
        &s.put_camera("cam", &small_calib(3.0)?).await?,
        StatusCode::OK,
        "",
    )?;
    if cache_counts(&s).await?.2 != 0.0 {
        return Err("the PUT should drop the camera's plans".into());
    }
    let moved = decode(&cached(&s, "undistort", "size=48x36", "miss").await?)?;
    if moved != reference(&small_model(3.0)?, &src, 48, 36)? || moved == decode(&first)? {
        return Err("after the PUT the service should use the new calibration".into());
    }
    cached(&s, "undistort", "size=48x36", "hit").await?;
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_uploads_and_queries_are_4xx() -> TestResult {
    let dir = tmp_dir("bad");
    let s = App::new(Config {
        max_pixels: 1_000_000,
        max_body_bytes: 200_000,
        ..config(&dir)
    })?;
    expect(
        &s.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    let body = png(&test_image()?)?;

    expect(
        &s.undistort("nope", "", "image/png", body.clone()).await?,
        StatusCode::NOT_FOUND,
        "no such camera",
    )?;
    for (q, needle) in [
        ("interp=magic", "invalid value"),
        ("bogus=1", "unknown query parameter"),
        ("size=0x0", "size"),
        ("sf=abc", "invalid value"),
        ("sf=4&sf=5", "more than once"),
        ("view=equirect&sf=4", "sf does not apply"),
        ("mask_out=/tmp/x.png", "not served"),
        ("fill=1,2", "fill"),
        ("hfov=-5", "hfov"),
        ("yaw=inf", "yaw"),
        ("yaw=nan", "yaw"),
        ("focal=0", "focal"),
        ("focal=-5", "focal"),
        ("sf=0", "sf"),
        ("hfov=180", "hfov"),
        ("fill=999", "fill"),
        ("fill=255.5", "fill"),
        ("interp=area&max_footprint=65", "max_footprint"),
        ("max_footprint=0.5", "max_footprint"),
        ("max_footprint=big", "invalid value"),
    ] {
        let r = s.undistort("cam", q, "image/png", body.clone()).await?;
        expect(&r, StatusCode::BAD_REQUEST, needle).map_err(|e| format!("?{q}: {e}"))?;
        if r.text().contains("--") {
            return Err(format!("?{q}: a CLI spelling in {}", r.text()).into());
        }
    }
    expect(
        &s.post("/v1/cameras/cam/lut?interp=nearest").await?,
        StatusCode::BAD_REQUEST,
        "unknown query parameter",
    )?;
    // A huge bad token is not echoed back whole (issue 11, item 12).
    let huge = format!("{}\n", "7".repeat(150_000));
    let r = s
        .put_camera(
            "huge",
            &small_calib(0.0)?.replacen('\n', &format!("\n{huge}"), 1),
        )
        .await?;
    let text = r.text();
    if r.status != StatusCode::BAD_REQUEST || text.len() > 1000 || !text.contains("chars)") {
        return Err(format!(
            "huge token: {}, {} bytes: {:.200}",
            r.status,
            text.len(),
            text
        )
        .into());
    }
    // Content types.
    expect(
        &s.undistort("cam", "", "text/plain", body.clone()).await?,
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        "Content-Type",
    )?;
    expect(
        &s.call(Request::post("/v1/cameras/cam/undistort").body(Body::from(body.clone()))?)
            .await?,
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        "missing",
    )?;
    expect(
        &s.undistort(
            "cam",
            "",
            "application/octet-stream",
            b"GIF89a....".to_vec(),
        )
        .await?,
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        "not a PNG",
    )?;
    expect(
        &s.undistort("cam", "", "image/jpeg", body.clone()).await?,
        StatusCode::BAD_REQUEST,
        "not a JPEG",
    )?;
    // Corrupt: a PNG signature then garbage; a PNG cut in half (header fine, data short).
    let mut garbage = body[..8].to_vec();
    garbage.extend([7u8; 100]);
    expect(
        &s.undistort("cam", "", "image/png", garbage).await?,
        StatusCode::BAD_REQUEST,
        "corrupt",
    )?;
    expect(
        &s.undistort("cam", "", "image/png", body[..body.len() / 2].to_vec())
            .await?,
        StatusCode::BAD_REQUEST,
        "corrupt",
    )?;
    // Not the calibration's size.
    let small = ImageBuf::new(SIDE / 2, SIDE, PixelFormat::Gray8)?;
    expect(
        &s.undistort("cam", "", "image/png", png(&small)?).await?,
        StatusCode::UNPROCESSABLE_ENTITY,
        "calibrated for",
    )?;
    // A decompression bomb: a tiny PNG whose header says 20000 x 20000; refused from the
    // header, before any decoding (a decode would need 400 MB).
    let bomb = png_header_only(20000, 20000);
    let t = Instant::now();
    expect(
        &s.undistort("cam", "", "image/png", bomb).await?,
        StatusCode::PAYLOAD_TOO_LARGE,
        "more than the limit",
    )?;
    if t.elapsed() > Duration::from_secs(2) {
        return Err(format!("the bomb took {:?} to refuse", t.elapsed()).into());
    }
    // Body limit, declared and undeclared (chunked).
    let r = s
        .undistort("cam", "", "image/png", vec![0u8; 300_000])
        .await?;
    expect(&r, StatusCode::PAYLOAD_TOO_LARGE, "larger than the limit")?;
    if r.header("connection") != Some("close") {
        return Err(format!("413 without Connection: close: {:?}", r.headers).into());
    }
    expect(
        &s.call(
            Request::post("/v1/cameras/cam/undistort")
                .header("content-type", "image/png")
                .body(Body::from(vec![0u8; 300_000]))?,
        )
        .await?,
        StatusCode::PAYLOAD_TOO_LARGE,
        "larger than the limit",
    )?;
    // A 16-bit image cannot be sent back as JPEG.
    let deep = ImageBuf::new(SIDE, SIDE, PixelFormat::Gray16)?;
    expect(
        &s.undistort("cam", "format=jpeg", "image/png", png(&deep)?)
            .await?,
        StatusCode::UNPROCESSABLE_ENTITY,
        "JPEG",
    )?;
    // Still serving.
    expect(
        &s.undistort("cam", "size=32x32", "image/png", body).await?,
        StatusCode::OK,
        "",
    )?;
    Ok(())
}

/// The CRC-32 of PNG chunks.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// A valid PNG signature, IHDR (8-bit gray, `w` x `h`), a short IDAT and IEND: a few dozen
/// bytes whose header promises `w * h` pixels.
fn png_header_only(w: u32, h: u32) -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut chunk = |kind: &[u8], data: &[u8]| {
        out.extend((data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend(data);
        out.extend(&body);
        out.extend(crc32(&body).to_be_bytes());
    };
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 0, 0, 0, 0]);
    chunk(b"IHDR", &ihdr);
    chunk(b"IDAT", &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]);
    chunk(b"IEND", &[]);
    out
}

/// Spawns an undistort request on the runtime: its whole answer.
fn spawn_undistort(s: &App, query: &str) -> Res<tokio::task::JoinHandle<Res<Reply>>> {
    let s = s.clone();
    let body = png(&test_image()?)?;
    let query = query.to_string();
    Ok(tokio::spawn(async move {
        s.undistort("cam", &query, "image/png", body).await
    }))
}

async fn join(h: tokio::task::JoinHandle<Res<Reply>>) -> Res<Reply> {
    h.await.map_err(|e| format!("a request task failed: {e}"))?
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn full_queue_is_503_with_retry_after() -> TestResult {
    let dir = tmp_dir("overload");
    // One worker, one waiting job: the worker held by the test, one request waiting, the
    // next one refused.
    let s = App::new(Config {
        workers: 1,
        queue: 1,
        ..config(&dir)
    })?;
    expect(
        &s.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    let busy = Busy::hold(&s.service, 1)?;
    s.wait_metric("omniwarp_queue_running", 1.0).await?;
    let waiting = spawn_undistort(&s, "size=16x16")?;
    s.wait_metric("omniwarp_queue_depth", 1.0).await?;
    let r = s
        .undistort("cam", "size=16x16", "image/png", png(&test_image()?)?)
        .await?;
    expect(&r, StatusCode::SERVICE_UNAVAILABLE, "busy")?;
    if r.header("retry-after") != Some("1") {
        return Err(format!("Retry-After {:?}", r.header("retry-after")).into());
    }
    busy.release().await?;
    let r = join(waiting).await?;
    if r.status != StatusCode::OK {
        return Err(format!("the queued request got {}", r.status).into());
    }
    if s.metric("omniwarp_queue_rejected_total").await? != 1.0 {
        return Err("one rejection should be counted".into());
    }
    expect(&s.get("/healthz").await?, StatusCode::OK, "")?;
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slow_request_times_out_with_504() -> TestResult {
    let dir = tmp_dir("timeout");
    let s = App::new(Config {
        timeout: Duration::from_millis(300),
        ..config(&dir)
    })?;
    expect(
        &s.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    // Both workers held: the request waits in the queue past its time limit.
    let busy = Busy::hold(&s.service, 2)?;
    let t = Instant::now();
    expect(
        &s.undistort("cam", "size=16x16", "image/png", png(&test_image()?)?)
            .await?,
        StatusCode::GATEWAY_TIMEOUT,
        "time limit (300 ms)",
    )?;
    if t.elapsed() > Duration::from_millis(790) {
        return Err(format!("the 504 came after {:?}", t.elapsed()).into());
    }
    busy.release().await?;
    expect(&s.get("/healthz").await?, StatusCode::OK, "")?;
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_put_and_undistort_of_one_camera() -> TestResult {
    let dir = tmp_dir("race");
    let s = App::new(Config {
        workers: 2,
        queue: 64,
        ..config(&dir)
    })?;
    let calibs = [small_calib(0.0)?, small_calib(3.0)?];
    let src = test_image()?;
    let refs = [
        reference(&small_model(0.0)?, &src, 48, 48)?,
        reference(&small_model(3.0)?, &src, 48, 48)?,
    ];
    if refs[0] == refs[1] {
        return Err("the two calibrations should give different images".into());
    }
    expect(
        &s.put_camera("cam", &calibs[0]).await?,
        StatusCode::CREATED,
        "",
    )?;
    const ROUNDS: usize = 12;
    let writer = {
        let s = s.clone();
        let calibs = calibs.clone();
        tokio::spawn(async move {
            for i in 0..ROUNDS {
                let r = s.put_camera("cam", &calibs[(i + 1) % 2]).await?;
                if r.status != StatusCode::OK {
                    return Err(format!("PUT {i}: {}", r.status).into());
                }
            }
            Res::Ok(())
        })
    };
    let readers = (0..ROUNDS)
        .map(|_| spawn_undistort(&s, "size=48x48"))
        .collect::<Res<Vec<_>>>()?;
    writer
        .await
        .map_err(|e| format!("the writer failed: {e}"))??;
    let mut seen = [0, 0];
    for h in readers {
        let r = join(h).await?;
        if r.status != StatusCode::OK {
            return Err(format!("an undistort during PUTs got {}", r.status).into());
        }
        let img = decode(&r.body)?;
        let which = refs
            .iter()
            .position(|r| *r == img)
            .ok_or("an image matches neither calibration")?;
        seen[which] += 1;
    }
    // The last PUT wrote calibs[ROUNDS % 2]: that is what is served and stored now.
    let last = &calibs[ROUNDS % 2];
    if std::fs::read_to_string(dir.join("cam.txt"))? != *last {
        return Err("the stored file is not the last PUT".into());
    }
    let r = s
        .undistort("cam", "size=48x48", "image/png", png(&src)?)
        .await?;
    if decode(&expect(&r, StatusCode::OK, "")?)? != refs[ROUNDS % 2] {
        return Err("after the PUTs the old calibration is served".into());
    }
    eprintln!("undistorts served by calibration: {seen:?}");
    Ok(())
}

/// The same over the GPU engine, when there is a GPU (lavapipe counts; CI sets
/// OMNIWARP_REQUIRE_GPU=1 to make its absence a failure).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn gpu_engine_serves_the_same_image() -> TestResult {
    omniwarp::gpu::use_private_runtime_dir();
    let engine = match Engine::gpu() {
        Ok(e) => e,
        Err(e) if std::env::var("OMNIWARP_REQUIRE_GPU").as_deref() != Ok("1") => {
            eprintln!("skipping the GPU service test: {e}");
            return Ok(());
        }
        Err(e) => return Err(e.into()),
    };
    let dir = tmp_dir("gpu");
    let s = App::new(Config {
        engine,
        ..config(&dir)
    })?;
    let v: serde_json::Value =
        serde_json::from_slice(&expect(&s.get("/readyz").await?, StatusCode::OK, "")?)?;
    if v["gpu"] != true {
        return Err(format!("readyz {v}").into());
    }
    expect(
        &s.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    let src = test_image()?;
    let got = decode(&expect(
        &s.undistort("cam", "size=64x48", "image/png", png(&src)?)
            .await?,
        StatusCode::OK,
        "",
    )?)?;
    let want = reference(&small_model(0.0)?, &src, 64, 48)?;
    // The GPU and native paths agree within the kernels' accuracy contract, not bit for bit.
    let worst = got
        .data
        .iter()
        .zip(&want.data)
        .map(|(a, b)| a.abs_diff(*b))
        .max()
        .ok_or("empty image")?;
    if (got.width, got.height) != (64, 48) || worst > GPU_MAX_DIFF {
        return Err(format!(
            "GPU image {}x{}, worst difference {worst}",
            got.width, got.height
        )
        .into());
    }
    Ok(())
}

/// Largest 8-bit difference between the GPU and native images: both sample the same f32 map
/// within the remap accuracy contract (a fraction of a level), a level of rounding each way.
const GPU_MAX_DIFF: u8 = 2;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn damaged_jpegs_are_400_unless_allow_truncated() -> TestResult {
    let dir = tmp_dir("damaged");
    let s = App::new(config(&dir))?;
    expect(
        &s.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    let good = omniwarp::io::image::encode(&test_image()?, image::ImageFormat::Jpeg, "t.jpg")?;
    let n = good.len();
    let mut overwritten = good.clone();
    overwritten[n * 6 / 10..n * 6 / 10 + 32].fill(0x3C);
    for (what, body) in [
        ("third", good[..n / 3].to_vec()),
        ("half", good[..n / 2].to_vec()),
        ("overwritten", overwritten),
    ] {
        expect(
            &s.undistort("cam", "", "image/jpeg", body.clone()).await?,
            StatusCode::BAD_REQUEST,
            "truncated or corrupt JPEG",
        )
        .map_err(|e| format!("{what}: {e}"))?;
        let r = s
            .undistort("cam", "allow_truncated=true", "image/jpeg", body)
            .await?;
        let warning = r
            .header("x-omniwarp-warning")
            .map(str::to_string)
            .ok_or(format!("{what}: no x-omniwarp-warning header"))?;
        let img = decode(&expect(&r, StatusCode::OK, "")?)?;
        if !warning.contains("JPEG") || (img.width, img.height) != (SIDE, SIDE) {
            return Err(
                format!("{what}: warning {warning:?}, {}x{}", img.width, img.height).into(),
            );
        }
    }
    // A clean file: no warning; a bad value: 400.
    let r = s
        .undistort("cam", "allow_truncated=true", "image/jpeg", good.clone())
        .await?;
    if r.headers.contains_key("x-omniwarp-warning") {
        return Err("a clean JPEG got a warning header".into());
    }
    expect(&r, StatusCode::OK, "")?;
    expect(
        &s.undistort("cam", "allow_truncated=maybe", "image/jpeg", good)
            .await?,
        StatusCode::BAD_REQUEST,
        "invalid value",
    )?;
    // A grey + alpha PNG comes back grey + alpha.
    let la: Vec<u8> = (0..SIDE * SIDE)
        .flat_map(|i| [(i % 251) as u8, (i % 13 * 19) as u8])
        .collect();
    let mut la_png = std::io::Cursor::new(Vec::new());
    image::DynamicImage::ImageLumaA8(image::GrayAlphaImage::from_raw(SIDE, SIDE, la).ok_or("la")?)
        .write_to(&mut la_png, image::ImageFormat::Png)?;
    let back = expect(
        &s.undistort("cam", "", "image/png", la_png.into_inner())
            .await?,
        StatusCode::OK,
        "",
    )?;
    let color = image::load_from_memory(&back)?.color();
    if color != image::ColorType::La8 {
        return Err(format!("grey + alpha PNG came back as {color:?}").into());
    }
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn invented_methods_do_not_grow_metrics() -> TestResult {
    // Item 15: 1000 made-up methods are one label value, "other".
    let dir = tmp_dir("methods");
    let s = App::new(config(&dir))?;
    let invent = |i: usize| {
        let s = s.clone();
        async move {
            let r = s
                .request(Method::from_bytes(format!("M{i}X").as_bytes())?, "/healthz")
                .await?;
            if r.status != StatusCode::METHOD_NOT_ALLOWED {
                return Err(format!("method {i}: {}", r.status).into());
            }
            Res::Ok(())
        }
    };
    invent(0).await?;
    s.get("/metrics").await?;
    let size_before = s.get("/metrics").await?.body.len();
    for i in 1..1000 {
        invent(i).await?;
    }
    let text = s.get("/metrics").await?.text();
    let other =
        "omniwarp_http_requests_total{route=\"/healthz\",method=\"other\",status=\"405\"} 1000";
    if !text.contains(other) || text.contains("M1X") {
        return Err(format!("/metrics:\n{text}").into());
    }
    // The same lines, only the counts grew (a few digits each).
    if text.len() > size_before + 256 {
        return Err(format!("/metrics grew from {size_before} to {} bytes", text.len()).into());
    }
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn output_size_is_bounded_before_any_work() -> TestResult {
    // Item 2: max_output_pixels, a 400 (an out-of-range query value), before the body.
    let dir = tmp_dir("outsize");
    let s = App::new(Config {
        max_output_pixels: 10_000,
        ..config(&dir)
    })?;
    expect(
        &s.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    expect(
        &s.post("/v1/cameras/cam/lut?size=100x100").await?,
        StatusCode::OK,
        "",
    )?;
    for q in ["size=101x100", "size=30000x30000", "view=equirect"] {
        expect(
            &s.post(&format!("/v1/cameras/cam/lut?{q}")).await?,
            StatusCode::BAD_REQUEST,
            "max-output-pixels",
        )?;
    }
    // /undistort: refused from the head alone; the 30 MiB body it declares never comes.
    let t = Instant::now();
    let r = s
        .call(
            Request::post("/v1/cameras/cam/undistort?size=32768x32768")
                .header("content-type", "image/png")
                .header("content-length", 31_457_280)
                .body(Body::new(Stalled { first: None }))?,
        )
        .await?;
    expect(&r, StatusCode::BAD_REQUEST, "max-output-pixels")?;
    if t.elapsed() > Duration::from_secs(5) {
        return Err(format!("the 400 came after {:?}", t.elapsed()).into());
    }
    // A parse error of the view options is a 400 JSON error too.
    expect(
        &s.undistort("cam", "yaw=abc", "image/png", png(&test_image()?)?)
            .await?,
        StatusCode::BAD_REQUEST,
        "yaw",
    )?;
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_timed_out_job_frees_its_worker() -> TestResult {
    // Item 2: a job whose request got its 504 is skipped when it was still queued, and stops
    // at its next stage when a worker had taken it, instead of holding the worker.
    let dir = tmp_dir("cancel");
    let s = App::new(Config {
        workers: 1,
        timeout: Duration::from_millis(400),
        ..config(&dir)
    })?;
    expect(
        &s.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    // Queued behind the test's job past its time limit: skipped.
    let busy = Busy::hold(&s.service, 1)?;
    expect(
        &s.undistort("cam", "size=16x16", "image/png", png(&test_image()?)?)
            .await?,
        StatusCode::GATEWAY_TIMEOUT,
        "time limit",
    )?;
    busy.release().await?;
    let t = Instant::now();
    s.wait_metric("omniwarp_queue_running", 0.0).await?;
    s.wait_metric("omniwarp_queue_admitted", 0.0).await?;
    let freed = t.elapsed();
    if freed > Duration::from_millis(1500) {
        return Err(format!("the worker was busy {freed:?} after the 504").into());
    }
    if s.metric("omniwarp_jobs_cancelled_total").await? != 1.0 {
        return Err("one cancelled job should be counted".into());
    }
    if s.metric("omniwarp_backend_seconds_count").await.is_ok() {
        return Err("the skipped job ran on the engine".into());
    }
    eprintln!("worker free {freed:?} after the 504");
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_running_job_stops_at_its_next_stage() -> TestResult {
    // Item 2: a job a worker runs when its request times out stops at the next stage: here
    // the LUT of a large view (9 Mpx) on the f64 reference engine (one thread) outlasts the
    // time limit, and the
    // decode, remap and encode that follow it never run.
    let dir = tmp_dir("stage");
    let s = App::new(Config {
        workers: 1,
        engine: Engine::Reference,
        timeout: Duration::from_millis(100),
        ..config(&dir)
    })?;
    expect(
        &s.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    let t = Instant::now();
    expect(
        &s.undistort("cam", "size=3000x3000", "image/png", png(&test_image()?)?)
            .await?,
        StatusCode::GATEWAY_TIMEOUT,
        "time limit",
    )?;
    if t.elapsed() > Duration::from_millis(1500) {
        return Err(format!("the 504 came after {:?}", t.elapsed()).into());
    }
    s.wait_metric("omniwarp_jobs_cancelled_total", 1.0).await?;
    s.wait_metric("omniwarp_queue_running", 0.0).await?;
    let text = s.get("/metrics").await?.text();
    let lut = "omniwarp_backend_seconds_count{op=\"lut\"} 1";
    if !text.contains(lut) || text.contains("op=\"remap\"") {
        return Err(format!("expected one LUT and no remap:\n{text}").into());
    }
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn abandoned_job_frees_its_worker() -> TestResult {
    // Item 2: a client that goes away (here: the request's future dropped after 300 ms)
    // cancels its job too.
    let dir = tmp_dir("gone");
    let s = App::new(Config {
        workers: 1,
        ..config(&dir)
    })?;
    expect(
        &s.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    let busy = Busy::hold(&s.service, 1)?;
    let impatient = tokio::time::timeout(
        Duration::from_millis(300),
        s.undistort("cam", "size=16x16", "image/png", png(&test_image()?)?),
    )
    .await;
    if impatient.is_ok() {
        return Err("the impatient request should have timed out".into());
    }
    busy.release().await?;
    let t = Instant::now();
    s.wait_metric("omniwarp_queue_running", 0.0).await?;
    s.wait_metric("omniwarp_queue_admitted", 0.0).await?;
    let freed = t.elapsed();
    if freed > Duration::from_millis(1500) {
        return Err(format!("the worker was busy {freed:?} after the client left").into());
    }
    s.wait_metric("omniwarp_jobs_cancelled_total", 1.0).await?;
    eprintln!("worker free {freed:?} after the client left");
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn refused_uploads_get_503_before_their_body() -> TestResult {
    // Item 3: the queue slot is taken before the body is read. Two slots (1 worker + 1 queued)
    // are held by uploads that stall after 1 KiB of a declared 30 MiB; the next 8 uploads get
    // their 503 at once from their head alone: their bodies are never read.
    let dir = tmp_dir("admission");
    let s = App::new(Config {
        workers: 1,
        queue: 1,
        ..config(&dir)
    })?;
    expect(
        &s.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    let stalled = |first: Option<Bytes>| -> Res<Request<Body>> {
        Ok(Request::post("/v1/cameras/cam/undistort?size=16x16")
            .header("content-type", "image/png")
            .header("content-length", 31_457_280)
            .body(Body::new(Stalled { first }))?)
    };
    let mut held = Vec::new();
    for _ in 0..2 {
        let (s2, req) = (s.clone(), stalled(Some(Bytes::from(vec![0u8; 1024])))?);
        held.push(tokio::spawn(async move { s2.call(req).await }));
    }
    s.wait_metric("omniwarp_queue_admitted", 2.0).await?;
    let t = Instant::now();
    for _ in 0..8 {
        let r = s.call(stalled(None)?).await?;
        expect(&r, StatusCode::SERVICE_UNAVAILABLE, "busy")?;
        if r.header("retry-after") != Some("1") {
            return Err(format!("Retry-After {:?}", r.header("retry-after")).into());
        }
    }
    if t.elapsed() > Duration::from_secs(5) {
        return Err(format!("the 503s took {:?}", t.elapsed()).into());
    }
    if s.metric("omniwarp_queue_rejected_total").await? != 8.0 {
        return Err("8 rejections should be counted".into());
    }
    // The stalled uploads give their slots back when their clients go.
    for h in held {
        h.abort();
    }
    s.wait_metric("omniwarp_queue_admitted", 0.0).await?;
    expect(
        &s.undistort("cam", "size=16x16", "image/png", png(&test_image()?)?)
            .await?,
        StatusCode::OK,
        "",
    )?;
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn draining_says_not_ready_and_close() -> TestResult {
    // What the first SIGTERM starts, as public API: /readyz 503, `Connection: close` on every
    // answer, /healthz still 200.
    let dir = tmp_dir("draining");
    let s = App::new(config(&dir))?;
    expect(&s.get("/readyz").await?, StatusCode::OK, "")?;
    s.service.start_draining();
    let r = s.get("/readyz").await?;
    expect(&r, StatusCode::SERVICE_UNAVAILABLE, "shutting down")?;
    let r = s.get("/healthz").await?;
    expect(&r, StatusCode::OK, "")?;
    if r.header("connection") != Some("close") {
        return Err(format!("no Connection: close while draining: {:?}", r.headers).into());
    }
    // After the workers stop, work is refused as shutting down, not queued.
    let s2 = s.service.clone();
    tokio::task::spawn_blocking(move || s2.shutdown()).await?;
    expect(
        &s.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    expect(
        &s.undistort("cam", "size=16x16", "image/png", png(&test_image()?)?)
            .await?,
        StatusCode::SERVICE_UNAVAILABLE,
        "shutting down",
    )?;
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn nests_in_another_app() -> TestResult {
    // The crate's example: the router under a prefix of an application's own.
    use tower::ServiceExt;
    let dir = tmp_dir("nest");
    let app = axum::Router::new()
        .route("/", axum::routing::get(|| async { "my app" }))
        .nest("/fisheye", omniwarp_serve::router(config(&dir))?);
    let r = app
        .clone()
        .oneshot(Request::get("/fisheye/healthz").body(Body::empty())?)
        .await?;
    if r.status() != StatusCode::OK {
        return Err(format!("/fisheye/healthz: {}", r.status()).into());
    }
    let r = app.oneshot(Request::get("/").body(Body::empty())?).await?;
    let body = axum::body::to_bytes(r.into_body(), 1024).await?;
    if &body[..] != b"my app" {
        return Err(format!("/: {body:?}").into());
    }
    // Settings out of range are refused, not served.
    match omniwarp_serve::router(Config {
        workers: 0,
        ..config(&dir)
    }) {
        Err(omniwarp_serve::Error::Config(m)) if m.contains("workers") => Ok(()),
        other => Err(format!("workers 0: {:?}", other.err()).into()),
    }
}
