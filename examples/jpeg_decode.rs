//! JPEG decode speed: omniwarp's decoder (`io::image::decode_bytes`: libjpeg-turbo's C decoder,
//! no SIMD) against the `image` crate's zune-jpeg (what omniwarp used before; not
//! bit-identical to libjpeg-turbo).
//!
//! `cargo run --release --example jpeg_decode [-- FILE.jpg ...]`: without files it decodes a
//! 3840x2160 JPEG it makes from the bundled photo (scaled, `image`'s encoder, quality 90).
//! Prints the median, min and max of 15 decodes per file and decoder.

use std::time::Instant;

const RUNS: usize = 15;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    for path in std::env::args().skip(1) {
        files.push((path.clone(), std::fs::read(&path)?));
    }
    if files.is_empty() {
        let photo = image::load_from_memory(omniwarp::assets::SAMPLE_IMAGE_JPEG)?.to_rgb8();
        let big =
            image::imageops::resize(&photo, 3840, 2160, image::imageops::FilterType::Triangle);
        let mut bytes = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 90).encode_image(&big)?;
        files.push(("bundled photo at 3840x2160, q90".into(), bytes));
    }
    for (name, bytes) in &files {
        let ours =
            time(|| omniwarp::io::image::decode_bytes(bytes, "bench").map(|i| i.data.len()))?;
        let zune = time(|| image::load_from_memory(bytes).map(|i| i.as_bytes().len()))?;
        println!("{name} ({} KiB)", bytes.len() / 1024);
        for (what, t) in [
            ("omniwarp (libjpeg-turbo C)", ours),
            ("image crate (zune-jpeg)", zune),
        ] {
            println!(
                "  {what:28} median {:7.2} ms  min {:7.2}  max {:7.2}",
                t[RUNS / 2],
                t[0],
                t[RUNS - 1]
            );
        }
    }
    Ok(())
}

/// Sorted times (ms) of RUNS calls, after one warm-up.
fn time<E: std::error::Error + 'static>(
    mut f: impl FnMut() -> Result<usize, E>,
) -> Result<Vec<f64>, Box<dyn std::error::Error>> {
    f()?;
    let mut t = Vec::with_capacity(RUNS);
    for _ in 0..RUNS {
        let start = Instant::now();
        std::hint::black_box(f()?);
        t.push(start.elapsed().as_secs_f64() * 1e3);
    }
    t.sort_by(f64::total_cmp);
    Ok(t)
}
