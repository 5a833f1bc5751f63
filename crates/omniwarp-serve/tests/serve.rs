//! `omniwarp serve` over loopback: the real binary on a free port, every route, each bad input
//! (a 4xx, never a crash), overload (503 + Retry-After), the time limit, concurrent PUT and
//! undistort of one camera, restart persistence and SIGTERM draining.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use omniwarp::image::{ImageBuf, PixelFormat};
use omniwarp::{Engine, OcamModel, Projection, SampleOptions, View};
use reqwest::blocking::{Client, Response};
use reqwest::StatusCode;

type TestResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;
type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

const BIN: &str = env!("CARGO_BIN_EXE_omniwarp");

/// Side of the small test camera (the sample calibration scaled down, so a request is fast
/// in a debug build).
const SIDE: u32 = 160;

/// Longest wait for the server to start or for a state it must reach.
const WAIT: Duration = Duration::from_secs(20);

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("omniwarp-serve-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The sample calibration scaled to SIDE x SIDE, with its centre moved by `shift` pixels.
fn small_model(shift: f64) -> Res<OcamModel> {
    let full = omniwarp::io::ocamcalib::parse_str(omniwarp::assets::SAMPLE_CALIB, "sample")?;
    let mut m = full.scaled(f64::from(SIDE) / f64::from(full.width), SIDE, SIDE)?;
    m.xc += shift;
    m.yc += shift;
    Ok(m)
}

fn small_calib(shift: f64) -> Res<String> {
    Ok(omniwarp::io::ocamcalib::to_string(&small_model(shift)?))
}

/// A SIDE x SIDE RGB test pattern.
fn test_image() -> Res<ImageBuf> {
    let mut data = Vec::with_capacity((SIDE * SIDE * 3) as usize);
    for y in 0..SIDE {
        for x in 0..SIDE {
            data.extend([
                (x * 255 / SIDE) as u8,
                (y * 255 / SIDE) as u8,
                ((x ^ y) & 255) as u8,
            ]);
        }
    }
    Ok(ImageBuf::from_bytes(SIDE, SIDE, PixelFormat::Rgb8, data)?)
}

fn png(img: &ImageBuf) -> Res<Vec<u8>> {
    Ok(omniwarp::io::image::encode(
        img,
        image::ImageFormat::Png,
        "test",
    )?)
}

/// The running binary; killed when dropped.
struct Server {
    child: Child,
    base: String,
    client: Client,
}

impl Server {
    fn start(dir: &Path, extra: &[&str]) -> Res<Server> {
        Self::start_limited(dir, extra, None)
    }

    /// `start`, with the file descriptor limit (`ulimit -n`) set to `nofile` when given.
    fn start_limited(dir: &Path, extra: &[&str], nofile: Option<u32>) -> Res<Server> {
        // The native backend unless the test names one (no GPU start-up in most tests).
        let backend: &[&str] = if extra.contains(&"--backend") {
            &[]
        } else {
            &["--backend", "native"]
        };
        let mut cmd = match nofile {
            Some(n) => {
                let mut c = Command::new("sh");
                c.arg("-c")
                    .arg(format!("ulimit -n {n} && exec \"$0\" \"$@\""))
                    .arg(BIN);
                c
            }
            None => Command::new(BIN),
        };
        let mut child = cmd
            .args(["serve", "--addr", "127.0.0.1:0"])
            .args(backend)
            .arg("--calib-dir")
            .arg(dir)
            .args(["--log-level", "warn"])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()?;
        let stdout = child.stdout.take().ok_or("no stdout")?;
        let mut line = String::new();
        BufReader::new(stdout).read_line(&mut line)?;
        let Some(addr) = line.trim().strip_prefix("listening on ") else {
            let status = child.wait()?;
            return Err(format!("first stdout line {line:?} (exit {status})").into());
        };
        let client = Client::builder().timeout(Duration::from_secs(60)).build()?;
        Ok(Server {
            child,
            base: addr.to_string(),
            client,
        })
    }

    /// Sends `request` as is over a new connection (no client-side URL normalisation) and
    /// returns the status and body.
    fn raw(&self, request: &str) -> Res<(u16, String)> {
        use std::io::{Read, Write};
        let addr = self.base.strip_prefix("http://").ok_or("base")?;
        let mut stream = std::net::TcpStream::connect(addr)?;
        stream.set_read_timeout(Some(WAIT))?;
        stream.write_all(request.as_bytes())?;
        let mut answer = String::new();
        stream.read_to_string(&mut answer)?;
        let status = answer
            .split(' ')
            .nth(1)
            .and_then(|c| c.parse().ok())
            .ok_or(format!("answer {answer:?}"))?;
        let body = answer
            .split("\r\n\r\n")
            .nth(1)
            .unwrap_or_default()
            .to_string();
        Ok((status, body))
    }

    fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    fn get(&self, path: &str) -> Res<Response> {
        Ok(self.client.get(self.url(path)).send()?)
    }

    fn put_camera(&self, id: &str, text: &str) -> Res<Response> {
        Ok(self
            .client
            .put(self.url(&format!("/v1/cameras/{id}")))
            .header("content-type", "text/plain")
            .body(text.to_string())
            .send()?)
    }

    fn undistort(&self, id: &str, query: &str, ctype: &str, body: Vec<u8>) -> Res<Response> {
        Ok(self
            .client
            .post(self.url(&format!("/v1/cameras/{id}/undistort?{query}")))
            .header("content-type", ctype)
            .body(body)
            .send()?)
    }

    /// A metric's value (the first sample whose name and labels start with `prefix`).
    fn metric(&self, prefix: &str) -> Res<f64> {
        let text = self.get("/metrics")?.text()?;
        let line = text
            .lines()
            .find(|l| l.starts_with(prefix))
            .ok_or_else(|| format!("no metric {prefix:?} in:\n{text}"))?;
        Ok(line.rsplit(' ').next().unwrap_or_default().parse()?)
    }

    /// Waits until `metric` reaches `value`.
    fn wait_metric(&self, metric: &str, value: f64) -> TestResult {
        let start = Instant::now();
        while self.metric(metric)? != value {
            if start.elapsed() > WAIT {
                return Err(format!("{metric} did not reach {value}").into());
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(())
    }

    /// Fails when the process has exited (a crash).
    fn alive(&mut self) -> TestResult {
        if let Some(status) = self.child.try_wait()? {
            return Err(format!("the server exited: {status}").into());
        }
        expect(self.get("/healthz")?, StatusCode::OK, "")?;
        Ok(())
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Checks the status; an error answer must be JSON `{ "error": ... }` containing `needle`.
/// Returns the body.
fn expect(r: Response, status: StatusCode, needle: &str) -> Res<Vec<u8>> {
    let got = r.status();
    let ctype = r
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default()
        .to_string();
    let body = r.bytes()?.to_vec();
    let text = String::from_utf8_lossy(&body).into_owned();
    if got != status {
        return Err(format!("status {got}, expected {status}: {text}").into());
    }
    if status.is_client_error() || status.is_server_error() {
        if !ctype.starts_with("application/json") {
            return Err(format!("error with Content-Type {ctype:?}: {text}").into());
        }
        let v: serde_json::Value = serde_json::from_slice(&body)?;
        let msg = v["error"]
            .as_str()
            .ok_or(format!("no error field: {text}"))?;
        if !msg.contains(needle) {
            return Err(format!("error {msg:?} should contain {needle:?}").into());
        }
    }
    Ok(body)
}

/// What the library itself gives for the default view of `model` at `size`.
fn reference(model: &OcamModel, src: &ImageBuf, w: u32, h: u32) -> Res<ImageBuf> {
    let view = View::perspective_sf(4.0, w, h)?;
    let lut = Engine::Native.lut(model, &view, Projection::Invpol)?;
    Ok(Engine::Native.remap(src, &lut, &SampleOptions::default(), None)?)
}

fn decode(bytes: &[u8]) -> Res<ImageBuf> {
    Ok(omniwarp::io::image::decode_bytes(bytes, "response")?)
}

#[test]
fn health_metrics_openapi_and_unknown_routes() -> TestResult {
    let dir = tmp_dir("health");
    let s = Server::start(&dir, &[])?;
    let v: serde_json::Value =
        serde_json::from_slice(&expect(s.get("/healthz")?, StatusCode::OK, "")?)?;
    if v["status"] != "ok" {
        return Err(format!("healthz {v}").into());
    }
    let v: serde_json::Value =
        serde_json::from_slice(&expect(s.get("/readyz")?, StatusCode::OK, "")?)?;
    let backend = v["backend"].as_str().unwrap_or_default();
    if !backend.starts_with("native CPU") {
        return Err(format!("readyz backend {v}").into());
    }
    expect(
        s.get("/no/such/route")?,
        StatusCode::NOT_FOUND,
        "no such route",
    )?;
    expect(
        s.client.post(s.url("/healthz")).send()?,
        StatusCode::METHOD_NOT_ALLOWED,
        "method not allowed",
    )?;

    // Every sample line of /metrics is `name{labels} number`; the families are there.
    let text = s.get("/metrics")?.text()?;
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
        serde_json::from_slice(&expect(s.get("/openapi.json")?, StatusCode::OK, "")?)?;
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
        let method = reqwest::Method::from_bytes(method.to_uppercase().as_bytes())?;
        let r = s.client.request(method, s.url(&path)).send()?;
        let body = r.text()?;
        if body.contains("no such route") {
            return Err(format!("{route}: not served").into());
        }
    }
    Ok(())
}

#[test]
fn cameras_crud_and_bad_ids() -> TestResult {
    let dir = tmp_dir("crud");
    let s = Server::start(&dir, &[])?;
    let list: serde_json::Value =
        serde_json::from_slice(&expect(s.get("/v1/cameras")?, StatusCode::OK, "")?)?;
    if list["cameras"] != serde_json::json!([]) {
        return Err(format!("empty directory lists {list}").into());
    }
    let calib = small_calib(0.0)?;
    let v: serde_json::Value = serde_json::from_slice(&expect(
        s.put_camera("front-0", &calib)?,
        StatusCode::CREATED,
        "",
    )?)?;
    if v["created"] != true || v["width"] != SIDE {
        return Err(format!("PUT answered {v}").into());
    }
    let v: serde_json::Value = serde_json::from_slice(&expect(
        s.put_camera("front-0", &calib)?,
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
    let v: serde_json::Value =
        serde_json::from_slice(&expect(s.get("/v1/cameras/front-0")?, StatusCode::OK, "")?)?;
    let m = small_model(0.0)?;
    if v["height"] != SIDE
        || v["centre"][0].as_f64() != Some(m.xc)
        || v["ss"].as_array().map(Vec::len) != Some(m.ss.len())
    {
        return Err(format!("GET answered {v}").into());
    }
    let text = s
        .client
        .get(s.url("/v1/cameras/front-0"))
        .header("accept", "text/plain")
        .send()?
        .text()?;
    if text != calib {
        return Err(format!("GET text/plain gave {text:?}").into());
    }
    let list: serde_json::Value =
        serde_json::from_slice(&expect(s.get("/v1/cameras")?, StatusCode::OK, "")?)?;
    if list["cameras"][0]["id"] != "front-0" || list["cameras"].as_array().map(Vec::len) != Some(1)
    {
        return Err(format!("list {list}").into());
    }

    // Bad ids, each a 400 with a JSON error; sent raw, as a hostile client would (an HTTP
    // library would normalise the dots away).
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
        for method in ["GET", "PUT", "DELETE"] {
            let req = format!(
                "{method} /v1/cameras/{bad} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\
                 Content-Type: text/plain\r\nContent-Length: {}\r\n\r\n{calib}",
                calib.len()
            );
            let (status, body) = s.raw(&req)?;
            let v: serde_json::Value = serde_json::from_str(&body)?;
            let msg = v["error"].as_str().unwrap_or_default();
            if status != 400 || !msg.contains("camera id") {
                return Err(format!("{method} id {bad:?}: {status} {body}").into());
            }
        }
    }
    expect(
        s.put_camera("broken", "# not a calibration\n1 2 3\n")?,
        StatusCode::BAD_REQUEST,
        "camera broken",
    )?;
    expect(
        s.client
            .put(s.url("/v1/cameras/json"))
            .header("content-type", "application/json")
            .body(calib.clone())
            .send()?,
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        "Content-Type",
    )?;
    expect(
        s.put_camera("huge", &"#".repeat(2 << 20))?,
        StatusCode::PAYLOAD_TOO_LARGE,
        "limit",
    )?;
    expect(
        s.client
            .put(s.url("/v1/cameras/binary"))
            .body(vec![0xff, 0xfe, 0x00])
            .send()?,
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
        s.client.delete(s.url("/v1/cameras/front-0")).send()?,
        StatusCode::NO_CONTENT,
        "",
    )?;
    expect(
        s.get("/v1/cameras/front-0")?,
        StatusCode::NOT_FOUND,
        "no such camera",
    )?;
    expect(
        s.client.delete(s.url("/v1/cameras/front-0")).send()?,
        StatusCode::NOT_FOUND,
        "no such camera",
    )?;
    Ok(())
}

#[test]
fn undistort_and_lut_match_the_library() -> TestResult {
    let dir = tmp_dir("work");
    let mut s = Server::start(&dir, &[])?;
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    let src = test_image()?;
    let model = small_model(0.0)?;
    let want = reference(&model, &src, 80, 60)?;

    let r = s.undistort("cam", "size=80x60", "image/png", png(&src)?)?;
    let ctype = r.headers().get("content-type").cloned();
    let cache = r.headers().get("x-omniwarp-lut-cache").cloned();
    let got = decode(&expect(r, StatusCode::OK, "")?)?;
    if ctype.as_ref().map(|v| v.as_bytes()) != Some(b"image/png") {
        return Err(format!("Content-Type {ctype:?}").into());
    }
    if got != want {
        return Err(format!(
            "the served image ({}x{}) differs from the library's ({}x{})",
            got.width, got.height, want.width, want.height
        )
        .into());
    }
    if cache.as_ref().map(|v| v.as_bytes()) != Some(b"miss") {
        return Err(format!("first request: cache {cache:?}").into());
    }
    // Same view spelled another way (sf=4 is the default): a cache hit, same answer, as
    // application/octet-stream sniffed.
    let r = s.undistort(
        "cam",
        "sf=4&size=80x60",
        "application/octet-stream",
        png(&src)?,
    )?;
    let cache = r.headers().get("x-omniwarp-lut-cache").cloned();
    if decode(&expect(r, StatusCode::OK, "")?)? != want {
        return Err("the cached LUT gave another image".into());
    }
    if cache.as_ref().map(|v| v.as_bytes()) != Some(b"hit") {
        return Err(format!("second request: cache {cache:?}").into());
    }
    if s.metric("omniwarp_lut_cache_hits_total")? != 1.0 {
        return Err("the metrics should count one cache hit".into());
    }
    // JPEG out, JPEG in, other view kinds.
    let r = s.undistort(
        "cam",
        "view=cylindrical&hfov=150&size=96x48&format=jpeg&interp=bicubic",
        "image/png",
        png(&src)?,
    )?;
    let img = decode(&expect(r, StatusCode::OK, "")?)?;
    if (img.width, img.height) != (96, 48) {
        return Err(format!("cylindrical jpeg is {}x{}", img.width, img.height).into());
    }
    let jpeg = omniwarp::io::image::encode(&src, image::ImageFormat::Jpeg, "test")?;
    let r = s.undistort(
        "cam",
        "view=equirect&size=64x32&yaw=-30",
        "image/jpeg",
        jpeg,
    )?;
    let img = decode(&expect(r, StatusCode::OK, "")?)?;
    if (img.width, img.height) != (64, 32) {
        return Err(format!("equirect is {}x{}", img.width, img.height).into());
    }

    // The LUT as .npy, equal to the library's.
    let r = s
        .client
        .post(s.url("/v1/cameras/cam/lut?size=40x30&method=exact"))
        .send()?;
    let npy = expect(r, StatusCode::OK, "")?;
    let path = dir.join("lut.npy");
    std::fs::write(&path, &npy)?;
    let got = omniwarp::io::npy::read_lut(&path)?;
    std::fs::remove_file(&path)?;
    let want = Engine::Native.lut(
        &model,
        &View::perspective_sf(4.0, 40, 30)?,
        Projection::Exact,
    )?;
    if got != want {
        return Err("the served LUT differs from the library's".into());
    }
    s.alive()
}

#[test]
fn bad_uploads_and_queries_are_4xx() -> TestResult {
    let dir = tmp_dir("bad");
    let mut s = Server::start(
        &dir,
        &["--max-pixels", "1000000", "--max-body-bytes", "200000"],
    )?;
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    let body = png(&test_image()?)?;

    expect(
        s.undistort("nope", "", "image/png", body.clone())?,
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
    ] {
        expect(
            s.undistort("cam", q, "image/png", body.clone())?,
            StatusCode::BAD_REQUEST,
            needle,
        )
        .map_err(|e| format!("?{q}: {e}"))?;
    }
    expect(
        s.client
            .post(s.url("/v1/cameras/cam/lut?interp=nearest"))
            .send()?,
        StatusCode::BAD_REQUEST,
        "unknown query parameter",
    )?;
    // A huge bad token is not echoed back whole (issue 11, item 12).
    let huge = format!("{}\n", "7".repeat(150_000));
    let r = s.put_camera(
        "huge",
        &small_calib(0.0)?.replacen('\n', &format!("\n{huge}"), 1),
    )?;
    let status = r.status();
    let text = r.text()?;
    if status != StatusCode::BAD_REQUEST || text.len() > 1000 || !text.contains("chars)") {
        return Err(format!("huge token: {status}, {} bytes: {:.200}", text.len(), text).into());
    }
    // Content types.
    expect(
        s.undistort("cam", "", "text/plain", body.clone())?,
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        "Content-Type",
    )?;
    expect(
        s.client
            .post(s.url("/v1/cameras/cam/undistort"))
            .body(body.clone())
            .send()?,
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        "missing",
    )?;
    expect(
        s.undistort(
            "cam",
            "",
            "application/octet-stream",
            b"GIF89a....".to_vec(),
        )?,
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        "not a PNG",
    )?;
    expect(
        s.undistort("cam", "", "image/jpeg", body.clone())?,
        StatusCode::BAD_REQUEST,
        "not a JPEG",
    )?;
    // Corrupt: a PNG signature then garbage; a PNG cut in half (header fine, data short).
    let mut garbage = body[..8].to_vec();
    garbage.extend([7u8; 100]);
    expect(
        s.undistort("cam", "", "image/png", garbage)?,
        StatusCode::BAD_REQUEST,
        "corrupt",
    )?;
    expect(
        s.undistort("cam", "", "image/png", body[..body.len() / 2].to_vec())?,
        StatusCode::BAD_REQUEST,
        "corrupt",
    )?;
    // Not the calibration's size.
    let small = ImageBuf::new(SIDE / 2, SIDE, PixelFormat::Gray8)?;
    expect(
        s.undistort("cam", "", "image/png", png(&small)?)?,
        StatusCode::UNPROCESSABLE_ENTITY,
        "calibrated for",
    )?;
    // A decompression bomb: a tiny PNG whose header says 20000 x 20000; refused from the
    // header, before any decoding (a decode would need 400 MB).
    let bomb = png_header_only(20000, 20000);
    let t = Instant::now();
    expect(
        s.undistort("cam", "", "image/png", bomb)?,
        StatusCode::PAYLOAD_TOO_LARGE,
        "more than the limit",
    )?;
    if t.elapsed() > Duration::from_secs(2) {
        return Err(format!("the bomb took {:?} to refuse", t.elapsed()).into());
    }
    // Body limit, declared and chunked.
    expect(
        s.undistort("cam", "", "image/png", vec![0u8; 300_000])?,
        StatusCode::PAYLOAD_TOO_LARGE,
        "larger than the limit",
    )?;
    let chunked = reqwest::blocking::Body::new(std::io::Cursor::new(vec![0u8; 300_000]));
    expect(
        s.client
            .post(s.url("/v1/cameras/cam/undistort"))
            .header("content-type", "image/png")
            .body(chunked)
            .send()?,
        StatusCode::PAYLOAD_TOO_LARGE,
        "larger than the limit",
    )?;
    // A 16-bit image cannot be sent back as JPEG.
    let deep = ImageBuf::new(SIDE, SIDE, PixelFormat::Gray16)?;
    expect(
        s.undistort("cam", "format=jpeg", "image/png", png(&deep)?)?,
        StatusCode::UNPROCESSABLE_ENTITY,
        "JPEG",
    )?;
    // Still serving.
    s.alive()?;
    expect(
        s.undistort("cam", "size=32x32", "image/png", body)?,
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

/// A request running on its own thread: its status and body.
type Pending = std::thread::JoinHandle<Res<(StatusCode, Vec<u8>)>>;

/// Spawns a request on its own thread.
fn spawn_undistort(s: &Server, query: &str) -> Res<Pending> {
    let client = s.client.clone();
    let url = s.url(&format!("/v1/cameras/cam/undistort?{query}"));
    let body = png(&test_image()?)?;
    Ok(std::thread::spawn(move || -> Res<(StatusCode, Vec<u8>)> {
        let r = client
            .post(url)
            .header("content-type", "image/png")
            .body(body)
            .send()?;
        let status = r.status();
        Ok((status, r.bytes()?.to_vec()))
    }))
}

fn join<T>(h: std::thread::JoinHandle<Res<T>>) -> Res<T> {
    h.join().map_err(|_| "a request thread panicked")?
}

#[test]
fn full_queue_is_503_with_retry_after() -> TestResult {
    let dir = tmp_dir("overload");
    // One worker, one waiting job, and every job takes 1.5 s: the third request in is refused.
    let mut s = Server::start(
        &dir,
        &[
            "--workers",
            "1",
            "--queue",
            "1",
            "--test-job-delay-ms",
            "1500",
        ],
    )?;
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    let first = spawn_undistort(&s, "size=16x16")?;
    s.wait_metric("omniwarp_queue_running", 1.0)?;
    let second = spawn_undistort(&s, "size=16x16")?;
    s.wait_metric("omniwarp_queue_depth", 1.0)?;
    let r = s.undistort("cam", "size=16x16", "image/png", png(&test_image()?)?)?;
    let retry = r.headers().get("retry-after").cloned();
    expect(r, StatusCode::SERVICE_UNAVAILABLE, "busy")?;
    if retry.as_ref().map(|v| v.as_bytes()) != Some(b"1") {
        return Err(format!("Retry-After {retry:?}").into());
    }
    for h in [first, second] {
        let (status, _) = join(h)?;
        if status != StatusCode::OK {
            return Err(format!("a queued request got {status}").into());
        }
    }
    if s.metric("omniwarp_queue_rejected_total")? != 1.0 {
        return Err("one rejection should be counted".into());
    }
    s.alive()
}

#[test]
fn slow_request_times_out_with_504() -> TestResult {
    let dir = tmp_dir("timeout");
    let mut s = Server::start(&dir, &["--timeout-ms", "300", "--test-job-delay-ms", "800"])?;
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    let t = Instant::now();
    expect(
        s.undistort("cam", "size=16x16", "image/png", png(&test_image()?)?)?,
        StatusCode::GATEWAY_TIMEOUT,
        "time limit",
    )?;
    if t.elapsed() > Duration::from_millis(790) {
        return Err(format!("the 504 came after {:?}", t.elapsed()).into());
    }
    s.alive()
}

#[test]
fn concurrent_put_and_undistort_of_one_camera() -> TestResult {
    let dir = tmp_dir("race");
    let s = Server::start(&dir, &["--workers", "2", "--queue", "64"])?;
    let calibs = [small_calib(0.0)?, small_calib(3.0)?];
    let src = test_image()?;
    let refs = [
        reference(&small_model(0.0)?, &src, 48, 48)?,
        reference(&small_model(3.0)?, &src, 48, 48)?,
    ];
    if refs[0] == refs[1] {
        return Err("the two calibrations should give different images".into());
    }
    expect(s.put_camera("cam", &calibs[0])?, StatusCode::CREATED, "")?;
    const ROUNDS: usize = 12;
    let writer = {
        let client = s.client.clone();
        let url = s.url("/v1/cameras/cam");
        let calibs = calibs.clone();
        std::thread::spawn(move || -> Res<()> {
            for i in 0..ROUNDS {
                let r = client.put(&url).body(calibs[(i + 1) % 2].clone()).send()?;
                if r.status() != StatusCode::OK {
                    return Err(format!("PUT {i}: {}", r.status()).into());
                }
            }
            Ok(())
        })
    };
    let readers: Vec<_> = (0..2)
        .map(|_| {
            (0..ROUNDS / 2)
                .map(|_| spawn_undistort(&s, "size=48x48"))
                .collect::<Res<Vec<_>>>()
        })
        .collect::<Res<Vec<_>>>()?;
    join(writer)?;
    let mut seen = [0, 0];
    for h in readers.into_iter().flatten() {
        let (status, body) = join(h)?;
        if status != StatusCode::OK {
            return Err(format!("an undistort during PUTs got {status}").into());
        }
        let img = decode(&body)?;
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
    let r = s.undistort("cam", "size=48x48", "image/png", png(&src)?)?;
    if decode(&expect(r, StatusCode::OK, "")?)? != refs[ROUNDS % 2] {
        return Err("after the PUTs the old calibration is served".into());
    }
    eprintln!("undistorts served by calibration: {seen:?}");
    Ok(())
}

#[test]
fn restart_keeps_every_acknowledged_camera() -> TestResult {
    let dir = tmp_dir("restart");
    let ids = ["a", "b-1", "c_2", "D3", "e"];
    {
        let mut s = Server::start(&dir, &[])?;
        for (i, id) in ids.iter().enumerate() {
            expect(
                s.put_camera(id, &small_calib(i as f64)?)?,
                StatusCode::CREATED,
                "",
            )?;
        }
        // No goodbye: SIGKILL right after the last acknowledgement.
        s.child.kill()?;
        s.child.wait()?;
    }
    // A stray temporary file (as a crash mid-write would leave) is not a camera.
    std::fs::write(dir.join(".x.txt.tmp-1-2-3"), "partial")?;
    let s = Server::start(&dir, &[])?;
    let list: serde_json::Value =
        serde_json::from_slice(&expect(s.get("/v1/cameras")?, StatusCode::OK, "")?)?;
    let got: Vec<&str> = list["cameras"]
        .as_array()
        .ok_or("cameras")?
        .iter()
        .filter_map(|c| c["id"].as_str())
        .collect();
    let mut want = ids.to_vec();
    want.sort();
    if got != want {
        return Err(format!("after restart {got:?}, expected {want:?}").into());
    }
    for (i, id) in ids.iter().enumerate() {
        let text = s
            .client
            .get(s.url(&format!("/v1/cameras/{id}")))
            .header("accept", "text/plain")
            .send()?
            .text()?;
        if text != small_calib(i as f64)? {
            return Err(format!("camera {id} changed across the restart").into());
        }
    }
    Ok(())
}

#[cfg(unix)]
#[test]
fn sigterm_finishes_the_request_in_flight() -> TestResult {
    let dir = tmp_dir("sigterm");
    let mut s = Server::start(&dir, &["--test-job-delay-ms", "1000"])?;
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    let in_flight = spawn_undistort(&s, "size=24x24")?;
    s.wait_metric("omniwarp_queue_running", 1.0)?;
    let kill = Command::new("kill")
        .args(["-TERM", &s.child.id().to_string()])
        .status()?;
    if !kill.success() {
        return Err("kill -TERM failed".into());
    }
    let (status, body) = join(in_flight)?;
    if status != StatusCode::OK || decode(&body)?.width != 24 {
        return Err(format!("the request in flight got {status}").into());
    }
    let start = Instant::now();
    let code = loop {
        if let Some(st) = s.child.try_wait()? {
            break st.code();
        }
        if start.elapsed() > WAIT {
            return Err("the server did not exit after SIGTERM".into());
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    if code != Some(0) {
        return Err(format!("exit status {code:?} after SIGTERM").into());
    }
    if s.get("/healthz").is_ok() {
        return Err("still answering after shutdown".into());
    }
    Ok(())
}

/// The same over the GPU backend, when there is a GPU (lavapipe counts; CI sets
/// OMNIWARP_REQUIRE_GPU=1 to make its absence a failure).
#[test]
fn gpu_backend_serves_the_same_image() -> TestResult {
    let dir = tmp_dir("gpu");
    let s = match Server::start(&dir, &["--backend", "gpu"]) {
        Ok(s) => s,
        Err(e) if std::env::var("OMNIWARP_REQUIRE_GPU").as_deref() != Ok("1") => {
            eprintln!("skipping the GPU service test: {e}");
            return Ok(());
        }
        Err(e) => return Err(e),
    };
    let v: serde_json::Value =
        serde_json::from_slice(&expect(s.get("/readyz")?, StatusCode::OK, "")?)?;
    if v["gpu"] != true {
        return Err(format!("readyz {v}").into());
    }
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    let src = test_image()?;
    let got = decode(&expect(
        s.undistort("cam", "size=64x48", "image/png", png(&src)?)?,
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

#[test]
fn startup_errors_exit_1_with_one_error_line() -> TestResult {
    let dir = tmp_dir("startup");
    let s = Server::start(&dir, &[])?;
    let taken = s.base.strip_prefix("http://").ok_or("base")?.to_string();
    let not_dir = dir.join("file");
    std::fs::write(&not_dir, "x")?;
    for (args, needle) in [
        (vec!["--addr", taken.as_str()], "cannot listen on"),
        (
            vec!["--calib-dir", not_dir.to_str().ok_or("path")?],
            "not a directory",
        ),
    ] {
        let out = Command::new(BIN)
            .args(["serve", "--backend", "native", "--log-level", "error"])
            .args(if args[0] == "--addr" {
                vec!["--calib-dir", dir.to_str().ok_or("path")?]
            } else {
                vec![]
            })
            .args(&args)
            .output()?;
        let err = String::from_utf8_lossy(&out.stderr);
        let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error: ")).collect();
        if out.status.code() != Some(1) || errors.len() != 1 || !errors[0].contains(needle) {
            return Err(format!("{args:?}: exit {:?}, stderr {err:?}", out.status.code()).into());
        }
    }
    Ok(())
}

#[test]
fn damaged_jpegs_are_400_unless_allow_truncated() -> TestResult {
    let dir = tmp_dir("damaged");
    let mut s = Server::start(&dir, &[])?;
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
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
            s.undistort("cam", "", "image/jpeg", body.clone())?,
            StatusCode::BAD_REQUEST,
            "truncated or corrupt JPEG",
        )
        .map_err(|e| format!("{what}: {e}"))?;
        let r = s.undistort("cam", "allow_truncated=true", "image/jpeg", body)?;
        let warning = r
            .headers()
            .get("x-omniwarp-warning")
            .and_then(|v| v.to_str().ok())
            .map(str::to_string)
            .ok_or(format!("{what}: no x-omniwarp-warning header"))?;
        let img = decode(&expect(r, StatusCode::OK, "")?)?;
        if !warning.contains("JPEG") || (img.width, img.height) != (SIDE, SIDE) {
            return Err(
                format!("{what}: warning {warning:?}, {}x{}", img.width, img.height).into(),
            );
        }
    }
    // A clean file: no warning; a bad value: 400.
    let r = s.undistort("cam", "allow_truncated=true", "image/jpeg", good.clone())?;
    if r.headers().contains_key("x-omniwarp-warning") {
        return Err("a clean JPEG got a warning header".into());
    }
    expect(r, StatusCode::OK, "")?;
    expect(
        s.undistort("cam", "allow_truncated=maybe", "image/jpeg", good)?,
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
        s.undistort("cam", "", "image/png", la_png.into_inner())?,
        StatusCode::OK,
        "",
    )?;
    let color = image::load_from_memory(&back)?.color();
    if color != image::ColorType::La8 {
        return Err(format!("grey + alpha PNG came back as {color:?}").into());
    }
    s.alive()
}

// ----- hardening (issue 11: items 2-5, 13-16), raw TCP where the protocol is the point -----

/// The server's address, `127.0.0.1:PORT`.
fn addr(s: &Server) -> Res<String> {
    Ok(s.base.strip_prefix("http://").ok_or("base")?.to_string())
}

/// A new loopback connection with read/write timeouts.
fn connect(s: &Server) -> Res<std::net::TcpStream> {
    let stream = std::net::TcpStream::connect(addr(s)?)?;
    stream.set_read_timeout(Some(WAIT))?;
    stream.set_write_timeout(Some(WAIT))?;
    Ok(stream)
}

/// One response read off `stream`: status, lower-cased head, body (by Content-Length).
fn read_response(stream: &mut std::net::TcpStream) -> Res<(u16, String, Vec<u8>)> {
    use std::io::Read;
    let mut buf = Vec::new();
    let mut byte = [0u8; 1];
    while !buf.ends_with(b"\r\n\r\n") {
        if stream.read(&mut byte)? == 0 {
            return Err(format!("closed after {:?}", String::from_utf8_lossy(&buf)).into());
        }
        buf.push(byte[0]);
    }
    let head = String::from_utf8_lossy(&buf).to_ascii_lowercase();
    let status = head
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .ok_or(format!("head {head:?}"))?;
    let len: usize = head
        .lines()
        .find_map(|l| l.strip_prefix("content-length: "))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(0);
    let mut body = vec![0u8; len];
    stream.read_exact(&mut body)?;
    Ok((status, head, body))
}

/// The `error` of a JSON error body.
fn json_error(head: &str, body: &[u8]) -> Res<String> {
    if !head.contains("content-type: application/json") {
        return Err(format!("not JSON: {head:?} {:?}", String::from_utf8_lossy(body)).into());
    }
    let v: serde_json::Value = serde_json::from_slice(body)?;
    Ok(v["error"]
        .as_str()
        .ok_or(format!("no error in {v}"))?
        .to_string())
}

/// Waits until the server closes `stream` (EOF or reset); how long it took.
fn wait_closed(stream: &mut std::net::TcpStream, within: Duration) -> Res<Duration> {
    use std::io::Read;
    let start = Instant::now();
    stream.set_read_timeout(Some(within))?;
    let mut buf = [0u8; 4096];
    loop {
        match stream.read(&mut buf) {
            Ok(0) => return Ok(start.elapsed()),
            Ok(_) => {}
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                return Err(format!("still open after {:?}", start.elapsed()).into())
            }
            Err(_) => return Ok(start.elapsed()),
        }
        if start.elapsed() > within {
            return Err(format!("still open after {:?}", start.elapsed()).into());
        }
    }
}

#[test]
fn lut_with_a_body_is_answered_not_reset() -> TestResult {
    // Item 13: the route takes no body; one sent anyway is read and discarded after the
    // answer, so the client reads the answer (no "connection reset") and the connection stays.
    let dir = tmp_dir("lutbody");
    let s = Server::start(&dir, &[])?;
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    let body = vec![7u8; 1 << 20];
    for i in 0..20 {
        let r = s
            .client
            .post(s.url("/v1/cameras/cam/lut?size=16x16"))
            .header("content-type", "application/octet-stream")
            .body(body.clone())
            .send()
            .map_err(|e| format!("request {i}: {e}"))?;
        expect(r, StatusCode::OK, "")?;
        // An early error with a body is not reset either.
        let r = s
            .client
            .post(s.url("/v1/cameras/nosuch/lut"))
            .body(body.clone())
            .send()
            .map_err(|e| format!("request {i} (404): {e}"))?;
        expect(r, StatusCode::NOT_FOUND, "no such camera")?;
    }
    // Over raw TCP: the answer, then the connection still serves a second request.
    let mut c = connect(&s)?;
    use std::io::Write;
    let req = format!(
        "POST /v1/cameras/cam/lut?size=8x8 HTTP/1.1\r\nHost: x\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    c.write_all(req.as_bytes())?;
    c.write_all(&body)?;
    let (status, _, _) = read_response(&mut c)?;
    c.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")?;
    let (status2, _, _) = read_response(&mut c)?;
    if (status, status2) != (200, 200) {
        return Err(format!("statuses {status} {status2}").into());
    }
    Ok(())
}

#[test]
fn protocol_errors_have_json_bodies() -> TestResult {
    // Item 14: the errors hyper answers itself (malformed framing, 414, 431) are JSON too.
    let dir = tmp_dir("protoerr");
    let s = Server::start(&dir, &[])?;
    let long_uri = format!("GET /{} HTTP/1.1\r\nHost: x\r\n\r\n", "a".repeat(70_000));
    let big_head = format!(
        "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Big: {}\r\n\r\n",
        "a".repeat(300_000)
    );
    let many = format!(
        "GET /healthz HTTP/1.1\r\nHost: x\r\n{}\r\n",
        "X-A: b\r\n".repeat(200)
    );
    let cases: [(&str, &str, u16, &str); 6] = [
        (
            "two Content-Length",
            "POST /v1/cameras/a/lut HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\nContent-Length: 6\r\n\r\nhello!",
            400,
            "malformed",
        ),
        (
            "negative Content-Length",
            "POST /v1/cameras/a/lut HTTP/1.1\r\nHost: x\r\nContent-Length: -1\r\n\r\n",
            400,
            "malformed",
        ),
        ("garbage", "NOT HTTP AT ALL\r\n\r\n", 400, "malformed"),
        ("long URI", &long_uri, 414, "URI"),
        ("big head", &big_head, 431, "too large"),
        ("many headers", &many, 431, "too large"),
    ];
    for (what, req, want, needle) in cases {
        use std::io::Write;
        let mut c = connect(&s)?;
        c.write_all(req.as_bytes())?;
        let (status, head, body) = read_response(&mut c).map_err(|e| format!("{what}: {e}"))?;
        let msg = json_error(&head, &body).map_err(|e| format!("{what}: {e}"))?;
        if status != want || !msg.contains(needle) {
            return Err(
                format!("{what}: {status} {msg:?}, expected {want} with {needle:?}").into(),
            );
        }
    }
    s.get("/healthz")?;
    Ok(())
}

#[test]
fn invented_methods_do_not_grow_metrics() -> TestResult {
    // Item 15: 1000 made-up methods are one label value, "other".
    let dir = tmp_dir("methods");
    let s = Server::start(&dir, &[])?;
    let invent = |i: usize| -> TestResult {
        use std::io::Write;
        let mut c = connect(&s)?;
        c.write_all(
            format!("M{i}X /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n").as_bytes(),
        )?;
        let (status, _, _) = read_response(&mut c)?;
        if status != 405 {
            return Err(format!("method {i}: {status}").into());
        }
        Ok(())
    };
    invent(0)?;
    s.get("/metrics")?;
    let size_before = s.get("/metrics")?.text()?.len();
    for i in 1..1000 {
        invent(i)?;
    }
    let text = s.get("/metrics")?.text()?;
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

#[test]
fn stale_temporaries_are_removed_at_start() -> TestResult {
    // Item 16: kill -9 during PUTs, then restart: no temporary left behind is a camera, and
    // those older than the stale age are removed at start (the age stands for the time a
    // restart takes; a younger one may be another replica's PUT in flight).
    let dir = tmp_dir("staletmp");
    let acknowledged = std::sync::Arc::new(std::sync::Mutex::new(Vec::<String>::new()));
    {
        let mut s = Server::start(&dir, &[])?;
        let writers: Vec<_> = (0..4)
            .map(|w| {
                let client = s.client.clone();
                let base = s.base.clone();
                let acked = acknowledged.clone();
                let calib = small_calib(w as f64)?;
                Ok(std::thread::spawn(move || {
                    for i in 0..10_000 {
                        let id = format!("w{w}-{}", i % 8);
                        match client
                            .put(format!("{base}/v1/cameras/{id}"))
                            .body(calib.clone())
                            .send()
                        {
                            Ok(r) if r.status().is_success() => {
                                acked.lock().map(|mut a| a.push(id)).ok();
                            }
                            _ => return,
                        }
                    }
                }))
            })
            .collect::<Res<Vec<_>>>()?;
        std::thread::sleep(Duration::from_millis(400));
        s.child.kill()?;
        s.child.wait()?;
        for w in writers {
            let _ = w.join();
        }
    }
    let old = std::time::SystemTime::now() - Duration::from_secs(3600);
    let mut leftovers = 0;
    for e in std::fs::read_dir(&dir)? {
        let e = e?;
        if e.file_name().to_string_lossy().contains(".tmp-") {
            std::fs::File::options()
                .write(true)
                .open(e.path())?
                .set_modified(old)?;
            leftovers += 1;
        }
    }
    // Planted: an old one (a crash an hour ago) and a fresh one (a PUT in flight elsewhere).
    let planted_old = dir.join(".x.txt.tmp-1-2-3");
    std::fs::write(&planted_old, "")?;
    std::fs::File::options()
        .write(true)
        .open(&planted_old)?
        .set_modified(old)?;
    let fresh = dir.join(".y.txt.tmp-4-5-6");
    std::fs::write(&fresh, "partial")?;
    eprintln!("{leftovers} temporaries left by kill -9");
    let s = Server::start(&dir, &[])?;
    let names: Vec<String> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    if names != [".y.txt.tmp-4-5-6".to_string()] {
        return Err(format!("temporaries after restart: {names:?}").into());
    }
    let list: serde_json::Value =
        serde_json::from_slice(&expect(s.get("/v1/cameras")?, StatusCode::OK, "")?)?;
    let listed: Vec<String> = list["cameras"]
        .as_array()
        .ok_or("cameras")?
        .iter()
        .map(|c| {
            if c.get("error").is_some() {
                Err(format!("an unusable camera is listed: {c}"))
            } else {
                Ok(c["id"].as_str().unwrap_or_default().to_string())
            }
        })
        .collect::<Result<_, _>>()?;
    let acked = acknowledged.lock().map_err(|_| "poisoned")?.clone();
    if acked.is_empty() {
        return Err("no PUT was acknowledged before the kill".into());
    }
    for id in &acked {
        if !listed.contains(id) {
            return Err(format!("acknowledged camera {id} lost").into());
        }
    }
    if listed
        .iter()
        .any(|id| id.contains("tmp") || id.starts_with('.'))
    {
        return Err(format!("a temporary is listed: {listed:?}").into());
    }
    Ok(())
}

#[test]
fn output_size_is_bounded_before_any_work() -> TestResult {
    // Item 2: --max-output-pixels, a 400 (an out-of-range query value), before the body.
    let dir = tmp_dir("outsize");
    let s = Server::start(&dir, &["--max-output-pixels", "10000"])?;
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    expect(
        s.client
            .post(s.url("/v1/cameras/cam/lut?size=100x100"))
            .send()?,
        StatusCode::OK,
        "",
    )?;
    for q in ["size=101x100", "size=30000x30000", "view=equirect"] {
        expect(
            s.client
                .post(s.url(&format!("/v1/cameras/cam/lut?{q}")))
                .send()?,
            StatusCode::BAD_REQUEST,
            "max-output-pixels",
        )?;
    }
    // /undistort: refused from the head alone, while the 30 MiB body is never sent.
    use std::io::Write;
    let mut c = connect(&s)?;
    c.write_all(
        b"POST /v1/cameras/cam/undistort?size=32768x32768 HTTP/1.1\r\nHost: x\r\n\
          Content-Type: image/png\r\nContent-Length: 31457280\r\n\r\n",
    )?;
    let t = Instant::now();
    let (status, head, body) = read_response(&mut c)?;
    let msg = json_error(&head, &body)?;
    if status != 400 || !msg.contains("max-output-pixels") || t.elapsed() > Duration::from_secs(5) {
        return Err(format!("{status} {msg:?} after {:?}", t.elapsed()).into());
    }
    // A parse error of the view options is a 400 JSON error too.
    expect(
        s.undistort("cam", "yaw=abc", "image/png", png(&test_image()?)?)?,
        StatusCode::BAD_REQUEST,
        "yaw",
    )?;
    Ok(())
}

#[test]
fn a_timed_out_or_abandoned_job_frees_its_worker() -> TestResult {
    // Item 2: a job whose request got its 504, or whose client went away, stops at its next
    // stage (here the test hook's 5 s delay, which is such a stage) instead of holding the
    // only worker for 5 s.
    let dir = tmp_dir("cancel");
    let s = Server::start(
        &dir,
        &[
            "--workers",
            "1",
            "--timeout-ms",
            "400",
            "--test-job-delay-ms",
            "5000",
        ],
    )?;
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    expect(
        s.undistort("cam", "size=16x16", "image/png", png(&test_image()?)?)?,
        StatusCode::GATEWAY_TIMEOUT,
        "time limit",
    )?;
    let t = Instant::now();
    s.wait_metric("omniwarp_queue_running", 0.0)?;
    s.wait_metric("omniwarp_queue_admitted", 0.0)?;
    let freed = t.elapsed();
    if freed > Duration::from_millis(1500) {
        return Err(format!("the worker was busy {freed:?} after the 504").into());
    }
    if s.metric("omniwarp_jobs_cancelled_total")? != 1.0 {
        return Err("one cancelled job should be counted".into());
    }
    eprintln!("worker free {freed:?} after the 504");
    Ok(())
}

#[test]
fn abandoned_job_frees_its_worker() -> TestResult {
    // Item 2: a client that goes away (here: its own 300 ms time-out) cancels its job too.
    let dir = tmp_dir("gone");
    let s = Server::start(&dir, &["--workers", "1", "--test-job-delay-ms", "5000"])?;
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    let impatient = Client::builder()
        .timeout(Duration::from_millis(300))
        .build()?;
    let r = impatient
        .post(s.url("/v1/cameras/cam/undistort?size=16x16"))
        .header("content-type", "image/png")
        .body(png(&test_image()?)?)
        .send();
    if r.is_ok() {
        return Err("the impatient request should have timed out".into());
    }
    let t = Instant::now();
    s.wait_metric("omniwarp_queue_running", 0.0)?;
    let freed = t.elapsed();
    if freed > Duration::from_millis(1500) {
        return Err(format!("the worker was busy {freed:?} after the client left").into());
    }
    s.wait_metric("omniwarp_jobs_cancelled_total", 1.0)?;
    eprintln!("worker free {freed:?} after the client left");
    Ok(())
}

#[test]
fn refused_uploads_get_503_before_their_body() -> TestResult {
    // Item 3: the queue slot is taken before the body is read. Two slots (1 worker + 1 queued)
    // are held by uploads that stall after 1 KiB of a declared 30 MiB; the next 8 uploads get
    // their 503 at once from their head alone: their bodies are never sent.
    let dir = tmp_dir("admission");
    let s = Server::start(&dir, &["--workers", "1", "--queue", "1"])?;
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    use std::io::Write;
    let head = b"POST /v1/cameras/cam/undistort?size=16x16 HTTP/1.1\r\nHost: x\r\n\
                 Content-Type: image/png\r\nContent-Length: 31457280\r\n\r\n";
    let mut held = Vec::new();
    for _ in 0..2 {
        let mut c = connect(&s)?;
        c.write_all(head)?;
        c.write_all(&[0u8; 1024])?;
        held.push(c);
    }
    s.wait_metric("omniwarp_queue_admitted", 2.0)?;
    let refused: Vec<_> = (0..8)
        .map(|_| -> Res<_> {
            let mut c = connect(&s)?;
            c.write_all(head)?;
            Ok(c)
        })
        .collect::<Res<_>>()?;
    let t = Instant::now();
    for mut c in refused {
        let (status, head, body) = read_response(&mut c)?;
        let msg = json_error(&head, &body)?;
        if status != 503 || !msg.contains("busy") || !head.contains("retry-after: 1") {
            return Err(format!("{status} {msg:?}").into());
        }
    }
    if t.elapsed() > Duration::from_secs(5) {
        return Err(format!("the 503s took {:?}", t.elapsed()).into());
    }
    if s.metric("omniwarp_queue_rejected_total")? != 8.0 {
        return Err("8 rejections should be counted".into());
    }
    // The stalled uploads give their slots back when their clients go.
    drop(held);
    s.wait_metric("omniwarp_queue_admitted", 0.0)?;
    expect(
        s.undistort("cam", "size=16x16", "image/png", png(&test_image()?)?)?,
        StatusCode::OK,
        "",
    )?;
    Ok(())
}

#[test]
fn slow_and_idle_connections_are_closed() -> TestResult {
    // Item 4: half-sent heads (silent, or one byte every 100 ms) are closed after
    // --header-timeout-ms; a keep-alive connection after --keep-alive-ms.
    let dir = tmp_dir("slowloris");
    let s = Server::start(
        &dir,
        &["--header-timeout-ms", "600", "--keep-alive-ms", "400"],
    )?;
    use std::io::Write;
    let mut silent = Vec::new();
    for _ in 0..50 {
        let mut c = connect(&s)?;
        c.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")?;
        silent.push(c);
    }
    let mut trickle = connect(&s)?;
    let mut writer = trickle.try_clone()?;
    let start = Instant::now();
    let trickler = std::thread::spawn(move || {
        // 60 bytes at one every 100 ms: 6 s, ten times the header timeout.
        for b in format!(
            "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: {}",
            "a".repeat(28)
        )
        .bytes()
        {
            if writer.write_all(&[b]).is_err() {
                return;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    });
    let trickle_closed = wait_closed(&mut trickle, Duration::from_secs(3))
        .map_err(|e| format!("trickling head: {e}"))?;
    let _ = trickler.join();
    if trickle_closed > Duration::from_millis(2000) {
        return Err(format!("the trickling head was closed after {trickle_closed:?}").into());
    }
    if start.elapsed() > Duration::from_secs(10) {
        return Err("slow".into());
    }
    for (i, c) in silent.iter_mut().enumerate() {
        wait_closed(c, Duration::from_secs(3)).map_err(|e| format!("silent {i}: {e}"))?;
    }
    // Keep-alive: one request answered, then closed when idle.
    let mut ka = connect(&s)?;
    ka.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")?;
    let (status, _, _) = read_response(&mut ka)?;
    let idle = wait_closed(&mut ka, Duration::from_secs(3))?;
    if status != 200 || idle < Duration::from_millis(300) {
        return Err(format!("keep-alive: {status}, closed after {idle:?}").into());
    }
    eprintln!("trickling head closed after {trickle_closed:?}, idle keep-alive after {idle:?}");
    s.get("/healthz")?;
    Ok(())
}

#[test]
fn healthz_answers_while_idle_connections_are_held() -> TestResult {
    // Item 4: at --max-connections, a new connection closes the longest-idle one; when every
    // open one is busy it gets a JSON 503.
    let dir = tmp_dir("maxconn");
    let s = Server::start(&dir, &["--max-connections", "20"])?;
    use std::io::Write;
    let mut idle = Vec::new();
    for i in 0..100 {
        let mut c = connect(&s)?;
        if i % 2 == 0 {
            c.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")?;
        }
        idle.push(c);
    }
    for _ in 0..5 {
        let t = Instant::now();
        let mut c = connect(&s)?;
        c.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")?;
        let (status, _, _) = read_response(&mut c)?;
        if status != 200 || t.elapsed() > Duration::from_secs(2) {
            return Err(format!("healthz {status} after {:?}", t.elapsed()).into());
        }
    }
    let open = s.metric("omniwarp_connections_open ")?;
    let reaped = s.metric("omniwarp_connections_reaped_total")?;
    if open > 20.0 || reaped < 80.0 {
        return Err(format!("{open} open, {reaped} reaped").into());
    }
    drop(idle);

    // The case: `ulimit -n 256` and 300 idle connections, with the default (larger)
    // --max-connections: descriptors run out first, and idle connections are closed then.
    #[cfg(unix)]
    {
        let dir = tmp_dir("maxconn-fds");
        let s = Server::start_limited(&dir, &[], Some(256))?;
        let mut idle = Vec::new();
        for _ in 0..300 {
            idle.push(connect(&s)?);
        }
        for _ in 0..5 {
            let t = Instant::now();
            let mut c = connect(&s)?;
            c.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")?;
            let (status, _, _) = read_response(&mut c)?;
            if status != 200 || t.elapsed() > Duration::from_secs(2) {
                return Err(format!("ulimit 256: healthz {status} after {:?}", t.elapsed()).into());
            }
        }
        drop(idle);
    }

    // Every connection busy: a JSON 503.
    let dir = tmp_dir("maxconn-busy");
    let s = Server::start(
        &dir,
        &[
            "--max-connections",
            "2",
            "--workers",
            "2",
            "--test-job-delay-ms",
            "3000",
        ],
    )?;
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    let a = spawn_undistort(&s, "size=16x16")?;
    s.wait_metric("omniwarp_queue_running", 1.0)?;
    let b = {
        let url = s.url("/v1/cameras/cam/undistort?size=16x16");
        let body = png(&test_image()?)?;
        std::thread::spawn(move || -> Res<StatusCode> {
            // Its own client: a new connection, which closes the idle metrics one.
            Ok(Client::new()
                .post(url)
                .header("content-type", "image/png")
                .body(body)
                .send()?
                .status())
        })
    };
    std::thread::sleep(Duration::from_millis(800));
    let mut c = connect(&s)?;
    c.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")?;
    let (status, head, body) = read_response(&mut c)?;
    let msg = json_error(&head, &body)?;
    if status != 503 || !msg.contains("too many connections") {
        return Err(format!("{status} {msg:?}").into());
    }
    let (sa, _) = join(a)?;
    let sb = join(b)?;
    if sa != StatusCode::OK || sb != StatusCode::OK {
        return Err(format!("busy requests got {sa} {sb}").into());
    }
    Ok(())
}

#[cfg(unix)]
#[test]
fn sigterm_drains_then_exits_despite_a_half_sent_head() -> TestResult {
    // Item 5: during --drain-ms the listener still accepts and /readyz says 503; then the
    // process exits, well before the 10 s header timeout a half-sent head would otherwise
    // take.
    let dir = tmp_dir("drain");
    let mut s = Server::start(
        &dir,
        &["--drain-ms", "1500", "--header-timeout-ms", "10000"],
    )?;
    use std::io::Write;
    let mut half = connect(&s)?;
    half.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")?;
    let kill = Command::new("kill")
        .args(["-TERM", &s.child.id().to_string()])
        .status()?;
    if !kill.success() {
        return Err("kill -TERM failed".into());
    }
    let t = Instant::now();
    std::thread::sleep(Duration::from_millis(200));
    let mut c = connect(&s)?;
    c.write_all(b"GET /readyz HTTP/1.1\r\nHost: x\r\n\r\n")?;
    let (status, head, body) = read_response(&mut c)?;
    let msg = json_error(&head, &body)?;
    if status != 503 || !msg.contains("shutting down") || !head.contains("connection: close") {
        return Err(format!("readyz during the drain: {status} {msg:?} {head:?}").into());
    }
    expect(s.get("/healthz")?, StatusCode::OK, "")?;
    let code = loop {
        if let Some(st) = s.child.try_wait()? {
            break st.code();
        }
        if t.elapsed() > WAIT {
            return Err("the server did not exit after SIGTERM".into());
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let took = t.elapsed();
    if code != Some(0) || took > Duration::from_millis(4000) || took < Duration::from_millis(1400) {
        return Err(format!("exit {code:?} after {took:?}").into());
    }
    wait_closed(&mut half, Duration::from_secs(1))?;
    eprintln!("exited {took:?} after SIGTERM (drain 1.5 s, header timeout 10 s)");
    Ok(())
}

#[test]
fn reaping_never_cuts_an_answer_short() -> TestResult {
    // Item 4: a connection whose answer is still being written (here a 16 MB LUT its client
    // does not read yet) is not idle: at the limit, a new connection is refused rather than
    // the answer cut short.
    let dir = tmp_dir("noreap");
    let s = Server::start(&dir, &["--max-connections", "1"])?;
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    // The PUT's keep-alive connection is idle: the raw one below closes it.
    use std::io::{Read, Write};
    let mut a = connect(&s)?;
    a.write_all(b"POST /v1/cameras/cam/lut?size=2000x1000 HTTP/1.1\r\nHost: x\r\n\r\n")?;
    // Let the answer fill the socket buffers.
    std::thread::sleep(Duration::from_millis(1500));
    let mut b = connect(&s)?;
    b.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")?;
    let (status, head, body) = read_response(&mut b)?;
    let msg = json_error(&head, &body)?;
    if status != 503 || !msg.contains("too many connections") {
        return Err(format!("the second connection got {status} {msg:?}").into());
    }
    let (status, _, lut) = read_response(&mut a)?;
    // 2000 x 1000 x 2 float32 and the .npy header.
    if status != 200 || lut.len() < 16_000_000 {
        return Err(format!("the LUT: {status}, {} bytes", lut.len()).into());
    }
    let mut rest = Vec::new();
    a.set_read_timeout(Some(Duration::from_millis(200)))?;
    let _ = a.read_to_end(&mut rest);
    Ok(())
}
