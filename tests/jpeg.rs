//! JPEG decoding against libjpeg-turbo as PIL runs it, damaged files, and file layouts kept.
//!
//! tests/fixtures/jpeg/ holds JPEGs made by PIL (tests/fixtures/gen_jpeg.py) and manifest.txt
//! with the SHA-256 of the pixels PIL decodes from each (cross-checked there against OpenCV's
//! imread); every one must decode here to exactly those bytes. JPEG outputs are what OpenCV's
//! `imencode` writes at the same quality, byte for byte (where OMNIWARP_PYTHON has cv2).

use std::error::Error;
use std::path::{Path, PathBuf};

use omniwarp::io::image::{self, FileLayout, ReadOptions};
use omniwarp::{ImageBuf, PixelFormat};
use sha2::{Digest, Sha256};

type TestResult = Result<(), Box<dyn Error>>;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const PHOTO: &str = "assets/matsuren_0/image.jpg";

fn root(p: &str) -> PathBuf {
    Path::new(ROOT).join(p)
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

struct Entry {
    path: PathBuf,
    width: u32,
    height: u32,
    channels: u32,
    sha256: String,
}

fn manifest() -> Result<Vec<Entry>, Box<dyn Error>> {
    let dir = root("tests/fixtures/jpeg");
    let text = std::fs::read_to_string(dir.join("manifest.txt"))?;
    let mut out = Vec::new();
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() != 5 {
            return Err(format!("manifest line `{line}`: expected 5 fields").into());
        }
        let path = if f[0].contains('/') {
            root(f[0])
        } else {
            dir.join(f[0])
        };
        out.push(Entry {
            path,
            width: f[1].parse()?,
            height: f[2].parse()?,
            channels: f[3].parse()?,
            sha256: f[4].to_string(),
        });
    }
    Ok(out)
}

#[test]
fn every_fixture_decodes_to_pils_pixels() -> TestResult {
    let entries = manifest()?;
    // 4:4:4/4:2:2/4:2:0 x baseline/progressive x q75/q95 at 333x217 and 61x43, grey, CMYK,
    // restart markers, and the bundled photo.
    if entries.len() < 27 {
        return Err(format!("manifest has {} entries, expected 28", entries.len()).into());
    }
    let mut bad = Vec::new();
    for e in &entries {
        let img = image::read(&e.path)?;
        let got = hex(&Sha256::digest(&img.data));
        let fmt_ok = img.format.channels() == e.channels && img.format.sample_bytes() == 1;
        if (img.width, img.height) != (e.width, e.height) || !fmt_ok || got != e.sha256 {
            bad.push(format!(
                "{}: expected {}x{}x{} sha256 {}, got {}x{} {:?} sha256 {got}",
                e.path.display(),
                e.width,
                e.height,
                e.channels,
                e.sha256,
                img.width,
                img.height,
                img.format
            ));
        }
    }
    if bad.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{} of {} differ from PIL:\n{}",
            bad.len(),
            entries.len(),
            bad.join("\n")
        )
        .into())
    }
}

#[test]
fn the_bundled_photo_is_in_the_manifest() -> TestResult {
    let entries = manifest()?;
    if !entries.iter().any(|e| e.path == root(PHOTO)) {
        return Err(format!("{PHOTO} missing from the manifest").into());
    }
    Ok(())
}

/// Named variants of a file.
type Variants = Vec<(&'static str, Vec<u8>)>;

/// The damaged variants of the bundled photo used below.
fn damaged() -> Result<Variants, Box<dyn Error>> {
    let good = std::fs::read(root(PHOTO))?;
    let n = good.len();
    let mut overwritten = good.clone();
    // 64 bytes of the entropy-coded data at 60 % of the file replaced by a fixed pattern.
    for (i, b) in overwritten[n * 6 / 10..n * 6 / 10 + 64]
        .iter_mut()
        .enumerate()
    {
        *b = (i as u8).wrapping_mul(37).wrapping_add(11) & 0x7F;
    }
    Ok(vec![
        ("third", good[..n / 3].to_vec()),
        ("half", good[..n / 2].to_vec()),
        ("last_byte", good[..n - 1].to_vec()),
        ("overwritten", overwritten),
    ])
}

#[test]
fn damaged_jpegs_are_refused_naming_the_file() -> TestResult {
    for (what, bytes) in damaged()? {
        let name = format!("cut_{what}.jpg");
        match image::decode_bytes(&bytes, &name) {
            Ok(_) => return Err(format!("{what}: a damaged JPEG decoded without error").into()),
            Err(e) => {
                let msg = e.to_string();
                if !msg.contains(&name) || !msg.contains("truncated or corrupt JPEG") {
                    return Err(format!(
                        "{what}: message `{msg}` does not name the file and the problem"
                    )
                    .into());
                }
            }
        }
    }
    Ok(())
}

#[test]
fn damaged_jpegs_decode_with_allow_truncated_and_one_warning() -> TestResult {
    let opts = ReadOptions {
        allow_truncated: true,
    };
    let good = image::read(root(PHOTO))?;
    for (what, bytes) in damaged()? {
        let d = image::decode_bytes_with(&bytes, "x.jpg", &opts)?;
        let warning = d.warning.ok_or(format!("{what}: no warning"))?;
        if !warning.contains("x.jpg") {
            return Err(format!("{what}: warning `{warning}` does not name the file").into());
        }
        if (d.image.width, d.image.height, d.image.format) != (good.width, good.height, good.format)
        {
            return Err(format!(
                "{what}: decoded {}x{} {:?}",
                d.image.width, d.image.height, d.image.format
            )
            .into());
        }
        if what == "third" && !warning.contains("Premature end of JPEG file") {
            return Err(format!("{what}: warning `{warning}` is not libjpeg's").into());
        }
    }
    // A clean file has no warning.
    let d = image::read_with(root(PHOTO), &opts)?;
    if let Some(w) = d.warning {
        return Err(format!("clean file warned: {w}").into());
    }
    Ok(())
}

#[test]
fn hopeless_jpegs_are_errors_even_when_allowed() -> TestResult {
    let good = std::fs::read(root(PHOTO))?;
    let opts = ReadOptions {
        allow_truncated: true,
    };
    // Cut inside the header: no image at all.
    for cut in [3, 20, 200] {
        if image::decode_bytes_with(&good[..cut], "h.jpg", &opts).is_ok() {
            return Err(format!("a JPEG cut at {cut} bytes decoded").into());
        }
    }
    // Garbage after SOI.
    if image::decode_bytes_with(&[0xFF, 0xD8, 0xFF, 0x00, 1, 2, 3], "g.jpg", &opts).is_ok() {
        return Err("garbage after SOI decoded".into());
    }
    let mut bomb = good.clone();
    let sof = (0..bomb.len() - 9)
        .find(|&i| bomb[i] == 0xFF && matches!(bomb[i + 1], 0xC0 | 0xC2))
        .ok_or("no SOF")?;
    // A header claiming 60000 x 60000 (3.6 Gpixel, over MAX_PIXELS): refused from the header.
    bomb[sof + 5..sof + 9].copy_from_slice(&[0xEA, 0x60, 0xEA, 0x60]);
    let t = std::time::Instant::now();
    match image::decode_bytes_with(&bomb, "bomb.jpg", &opts) {
        Ok(_) => return Err("a 60000 x 60000 header decoded".into()),
        Err(e) if !e.to_string().contains("image size") => {
            return Err(format!("bomb refused for another reason: {e}").into())
        }
        Err(_) => {}
    }
    if t.elapsed().as_secs_f64() > 1.0 {
        return Err(format!("bomb took {:?} to refuse", t.elapsed()).into());
    }
    Ok(())
}

fn png_bytes(img: &ImageBuf, layout: FileLayout) -> Result<Vec<u8>, Box<dyn Error>> {
    Ok(image::encode_as(
        img,
        ::image::ImageFormat::Png,
        "t.png",
        layout,
    )?)
}

#[test]
fn truncated_and_corrupt_png_and_tiff_are_refused() -> TestResult {
    let img = image::read(root(PHOTO))?;
    let png = png_bytes(&img, FileLayout::AsIs)?;
    let tiff = image::encode(&img, ::image::ImageFormat::Tiff, "t.tiff")?;
    let opts = ReadOptions {
        allow_truncated: true,
    };
    for (kind, good) in [("png", &png), ("tiff", &tiff)] {
        let n = good.len();
        let mut overwritten = good.clone();
        overwritten[n / 2..n / 2 + 64].fill(0x5A);
        let mut cases = vec![
            ("third", good[..n / 3].to_vec()),
            ("half", good[..n / 2].to_vec()),
        ];
        if kind == "png" {
            // A TIFF's last bytes may be the directory or pixel data the decoder never needs
            // alone; a PNG's are the IEND chunk, and its CRCs catch overwritten data.
            cases.push(("overwritten", overwritten));
        }
        for (what, bytes) in cases {
            for o in [ReadOptions::default(), opts] {
                if let Ok(d) = image::decode_bytes_with(&bytes, format!("x.{kind}"), &o) {
                    return Err(format!(
                        "{kind} {what} (allow_truncated {}): decoded {}x{} without error",
                        o.allow_truncated, d.image.width, d.image.height
                    )
                    .into());
                }
            }
        }
    }
    Ok(())
}

fn gradient(width: u32, height: u32, channels: usize, bytes: usize) -> Vec<u8> {
    let mut v = Vec::new();
    for y in 0..height as usize {
        for x in 0..width as usize {
            for c in 0..channels {
                let s = (x * 4099 + y * 977 + c * 12345) % 65536;
                if bytes == 1 {
                    v.push((s >> 8) as u8);
                } else {
                    v.extend_from_slice(&(s as u16).to_le_bytes());
                }
            }
        }
    }
    v
}

#[test]
fn grey_alpha_and_rgb16_pngs_round_trip_in_their_layout() -> TestResult {
    let (w, h) = (37, 23);
    let la8 = ::image::DynamicImage::ImageLumaA8(
        ::image::ImageBuffer::from_raw(w, h, gradient(w, h, 2, 1)).ok_or("la8")?,
    );
    let la16_raw: Vec<u16> = gradient(w, h, 2, 2)
        .chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect();
    let la16 = ::image::DynamicImage::ImageLumaA16(
        ::image::ImageBuffer::from_raw(w, h, la16_raw).ok_or("la16")?,
    );
    let rgb16_raw: Vec<u16> = gradient(w, h, 3, 2)
        .chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect();
    let rgb16 = ::image::DynamicImage::ImageRgb16(
        ::image::ImageBuffer::from_raw(w, h, rgb16_raw).ok_or("rgb16")?,
    );
    for (name, src, layout, format) in [
        ("la8", la8, FileLayout::GrayAlpha, PixelFormat::Rgba8),
        ("la16", la16, FileLayout::GrayAlpha, PixelFormat::Rgba16),
        ("rgb16", rgb16, FileLayout::Rgb16, PixelFormat::Rgba16),
    ] {
        let mut bytes = std::io::Cursor::new(Vec::new());
        src.write_to(&mut bytes, ::image::ImageFormat::Png)?;
        let d = image::decode_bytes_with(bytes.get_ref(), name, &ReadOptions::default())?;
        if (d.layout, d.image.format) != (layout, format) {
            return Err(format!("{name}: read as {:?} {:?}", d.layout, d.image.format).into());
        }
        let back = png_bytes(&d.image, d.layout)?;
        let again = ::image::load_from_memory(&back)?;
        if again.color() != src.color() || again.as_bytes() != src.as_bytes() {
            return Err(format!(
                "{name}: written back as {:?}, pixels equal: {}",
                again.color(),
                again.as_bytes() == src.as_bytes()
            )
            .into());
        }
    }
    Ok(())
}

/// Mutated JPEGs (bytes flipped, runs overwritten, cuts, markers inserted) never panic: every
/// one is an `Ok` or an `Err`, strict or with allow_truncated.
#[test]
fn mutated_jpegs_never_panic() -> TestResult {
    let base = std::fs::read(root("tests/fixtures/jpeg/rgb_prog_q95_420_61x43.jpg"))?;
    let cmyk = std::fs::read(root("tests/fixtures/jpeg/cmyk_base_q90_61x43.jpg"))?;
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move |n: usize| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % n as u64) as usize
    };
    let (mut ok, mut refused) = (0, 0);
    for i in 0..600 {
        let mut b = if i % 2 == 0 {
            base.clone()
        } else {
            cmyk.clone()
        };
        match i % 4 {
            0 => {
                for _ in 0..1 + next(8) {
                    let at = next(b.len());
                    b[at] = next(256) as u8;
                }
            }
            1 => {
                let at = next(b.len());
                b.truncate(at.max(1));
            }
            2 => {
                let at = next(b.len() - 2);
                b.insert(at, 0xFF);
                b.insert(at + 1, [0xC0, 0xC4, 0xDA, 0xDB, 0xDD, 0xD9, 0xD0][next(7)]);
            }
            _ => {
                let at = next(b.len());
                let len = next(64).min(b.len() - at);
                b[at..at + len].fill(next(256) as u8);
            }
        }
        for opts in [
            ReadOptions::default(),
            ReadOptions {
                allow_truncated: true,
            },
        ] {
            match image::decode_bytes_with(&b, "m.jpg", &opts) {
                Ok(_) => ok += 1,
                Err(_) => refused += 1,
            }
        }
    }
    // Both outcomes occur: the mutations do reach the decoder's error and warning paths.
    if ok == 0 || refused == 0 {
        return Err(format!("{ok} decoded, {refused} refused: expected some of each").into());
    }
    Ok(())
}

/// JPEG outputs (libjpeg-turbo's encoder, quality 75) decode, through libjpeg-turbo, to the
/// image that was encoded within JPEG's loss on a smooth picture, gray and RGB, odd sizes
/// included; a side past libjpeg's 65500 is refused with that limit named, 65500 itself is
/// written.
#[test]
fn jpeg_outputs_decode_close_to_what_was_encoded() -> TestResult {
    for (format, (w, h)) in [
        (PixelFormat::Gray8, (97u32, 61u32)),
        (PixelFormat::Rgb8, (97, 61)),
        (PixelFormat::Rgb8, (640, 480)),
    ] {
        let ch = format.pixel_bytes() as usize;
        let mut data = Vec::with_capacity(w as usize * h as usize * ch);
        for y in 0..h {
            for x in 0..w {
                for c in 0..ch {
                    let v = 128.0
                        + 60.0 * ((x as f64) / 17.0 + c as f64).sin()
                        + 50.0 * ((y as f64) / 13.0).cos();
                    data.push(v.round() as u8);
                }
            }
        }
        let img = ImageBuf::from_bytes(w, h, format, data)?;
        let bytes = image::encode(&img, ::image::ImageFormat::Jpeg, "t.jpg")?;
        let back = image::decode_bytes(&bytes, "t.jpg")?;
        assert_eq!((back.width, back.height, back.format), (w, h, format));
        let mean = img
            .data
            .iter()
            .zip(&back.data)
            .map(|(&a, &b)| f64::from(a.abs_diff(b)))
            .sum::<f64>()
            / img.data.len() as f64;
        assert!(mean < 3.0, "{format:?} {w}x{h}: mean error {mean}");
    }
    let wide = ImageBuf::new(65501, 1, PixelFormat::Gray8)?;
    let e = image::encode(&wide, ::image::ImageFormat::Jpeg, "wide.jpg")
        .err()
        .ok_or("a 65501-wide JPEG was encoded")?;
    assert!(e.to_string().contains("at most 65500 x 65500"), "{e}");
    let widest = ImageBuf::new(65500, 1, PixelFormat::Gray8)?;
    let bytes = image::encode(&widest, ::image::ImageFormat::Jpeg, "widest.jpg")?;
    let back = image::decode_bytes(&bytes, "widest.jpg")?;
    assert_eq!((back.width, back.height), (65500, 1));
    Ok(())
}

/// The JPEG encoder is libjpeg-turbo's with its defaults: for the same pixels, the bytes OpenCV's
/// `imencode(".jpg", quality 75)` writes (when OMNIWARP_PYTHON names a python with cv2; skipped
/// with a line otherwise). RGB at an odd size (partial MCUs, 4:2:0) and gray.
#[test]
fn jpeg_outputs_are_the_bytes_opencv_writes() -> TestResult {
    let Some(py) = std::env::var_os("OMNIWARP_PYTHON") else {
        println!(
            "skipped: set OMNIWARP_PYTHON to a python with cv2 (opencv-python-headless) to run"
        );
        return Ok(());
    };
    let dir = std::env::temp_dir().join(format!("omniwarp-jpeg-cv-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let mut args = Vec::new();
    for (format, (w, h)) in [
        (PixelFormat::Rgb8, (333u32, 217u32)),
        (PixelFormat::Gray8, (97, 61)),
    ] {
        let ch = format.pixel_bytes() as usize;
        let data = (0..w as usize * h as usize * ch)
            .map(|i| {
                let (x, y, c) = (i / ch % w as usize, i / ch / w as usize, i % ch);
                (128.0 + 90.0 * ((x * (c + 1)) as f64 / 11.0).sin() * ((y as f64) / 7.0).cos())
                    as u8
            })
            .collect();
        let img = ImageBuf::from_bytes(w, h, format, data)?;
        let png = dir.join(format!("{format:?}.png"));
        let jpg = dir.join(format!("{format:?}.jpg"));
        image::write(&img, &png)?;
        image::write(&img, &jpg)?;
        args.extend([png, jpg]);
    }
    let script = r#"
import sys, cv2
a = sys.argv[1:]
for png, jpg in zip(a[::2], a[1::2]):
    ok, ref = cv2.imencode(".jpg", cv2.imread(png, cv2.IMREAD_UNCHANGED), [cv2.IMWRITE_JPEG_QUALITY, 75])
    ours = open(jpg, "rb").read()
    print(png, len(ours), len(ref), "same" if ok and ours == ref.tobytes() else "DIFFERENT")
"#;
    let out = std::process::Command::new(py)
        .arg("-c")
        .arg(script)
        .args(&args)
        .output()?;
    std::fs::remove_dir_all(&dir)?;
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "python: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(text.lines().count(), 2, "{text}");
    assert!(text.lines().all(|l| l.ends_with(" same")), "{text}");
    Ok(())
}
