//! The fixtures that the service's tests and the CLI's process-level `serve` tests share
//! (crates/omniwarp-cli/tests/serve.rs includes this file with `#[path]`): the small test
//! camera and image, PNG coding, a temporary folder, and reading raw HTTP answers off a
//! loopback connection.
#![allow(dead_code)]

use std::path::PathBuf;
use std::time::{Duration, Instant};

use omniwarp::image::{ImageBuf, PixelFormat};
use omniwarp::OcamModel;

pub type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;
pub type TestResult = Res<()>;

/// Side of the small test camera (the sample calibration scaled down, so a request is fast
/// in a debug build).
pub const SIDE: u32 = 160;

/// Longest wait for a state the service must reach.
pub const WAIT: Duration = Duration::from_secs(20);

pub fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("omniwarp-serve-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The sample calibration scaled to SIDE x SIDE, with its centre moved by `shift` pixels.
pub fn small_model(shift: f64) -> Res<OcamModel> {
    let full = omniwarp::io::ocamcalib::parse_str(omniwarp::assets::SAMPLE_CALIB, "sample")?;
    let mut m = full
        .scaled(f64::from(SIDE) / f64::from(full.width), SIDE, SIDE)?
        .into_coeffs();
    m.xc += shift;
    m.yc += shift;
    Ok(OcamModel::new(m)?)
}

pub fn small_calib(shift: f64) -> Res<String> {
    let m = small_model(shift)?;
    Ok(omniwarp::io::ocamcalib::to_string(&m))
}

/// A SIDE x SIDE RGB test pattern.
pub fn test_image() -> Res<ImageBuf> {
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

pub fn png(img: &ImageBuf) -> Res<Vec<u8>> {
    Ok(omniwarp::io::image::encode(
        img,
        image::ImageFormat::Png,
        "test",
    )?)
}

pub fn decode(bytes: &[u8]) -> Res<ImageBuf> {
    Ok(omniwarp::io::image::decode_bytes(bytes, "response")?)
}

/// One response read off `stream`: status, lower-cased head, body (by Content-Length).
pub fn read_response(stream: &mut std::net::TcpStream) -> Res<(u16, String, Vec<u8>)> {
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
pub fn json_error(head: &str, body: &[u8]) -> Res<String> {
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
pub fn wait_closed(stream: &mut std::net::TcpStream, within: Duration) -> Res<Duration> {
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
