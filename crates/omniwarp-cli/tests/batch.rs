//! `omniwarp undistort` over many inputs: files, directories and glob patterns into
//! `--out-dir`, `--format`, failures listed at the end (exit 1), usage errors (exit 2), inputs
//! never overwritten. Small (160 x 160) images of a scaled copy of the bundled camera.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

type TestResult = Result<(), Box<dyn std::error::Error>>;

const BIN: &str = env!("CARGO_BIN_EXE_omniwarp");

/// The images' side: the bundled 1600 px camera scaled by 1/10.
const SIDE: u32 = 160;

/// A fresh, empty temp folder for one test.
fn tmp(name: &str) -> Result<PathBuf, Box<dyn std::error::Error>> {
    let d = std::env::temp_dir().join(format!("omniwarp-batch-{}-{name}", std::process::id()));
    if d.exists() {
        std::fs::remove_dir_all(&d)?;
    }
    std::fs::create_dir_all(&d)?;
    Ok(d)
}

/// The bundled calibration scaled to 160 x 160, written in `dir`.
fn small_calib(dir: &Path) -> Result<PathBuf, Box<dyn std::error::Error>> {
    let model = omniwarp::assets::sample_model().scaled(0.1, SIDE, SIDE)?;
    let path = dir.join("calib_results.txt");
    omniwarp::io::ocamcalib::write(&model, &path)?;
    Ok(path)
}

/// The bundled photo at 160 x 160 (computed once).
fn photo() -> &'static image::RgbImage {
    static PHOTO: OnceLock<image::RgbImage> = OnceLock::new();
    PHOTO.get_or_init(|| {
        let full = image::load_from_memory(omniwarp::assets::SAMPLE_IMAGE_JPEG)
            .expect("the bundled photo decodes")
            .to_rgb8();
        image::imageops::resize(&full, SIDE, SIDE, image::imageops::FilterType::Triangle)
    })
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Runs the binary without XDG_RUNTIME_DIR (as on a bare server); stderr is a pipe, so
/// progress comes as plain lines.
fn run(args: &[&str]) -> std::io::Result<Output> {
    Command::new(BIN)
        .args(args)
        .env_remove("XDG_RUNTIME_DIR")
        .output()
}

/// `undistort --calib CALIB` + `args`, on `backend`.
fn undistort(calib: &Path, args: &[&str], backend: &str) -> std::io::Result<Output> {
    let mut all = vec!["undistort", "--calib", s(calib), "--backend", backend];
    all.extend_from_slice(args);
    run(&all)
}

/// The `error: ` lines of stderr.
fn errors(out: &Output) -> Vec<String> {
    text(&out.stderr)
        .lines()
        .filter(|l| l.starts_with("error: "))
        .map(str::to_string)
        .collect()
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Result<Vec<String>, Box<dyn std::error::Error>> {
    let mut v = std::fs::read_dir(dir)?
        .map(|e| Ok(e?.file_name().to_string_lossy().into_owned()))
        .collect::<std::io::Result<Vec<_>>>()?;
    v.sort();
    Ok(v)
}

/// The GPU when CI requires it (`OMNIWARP_REQUIRE_GPU=1`), else whatever `auto` finds.
fn default_backend() -> &'static str {
    if std::env::var("OMNIWARP_REQUIRE_GPU").is_ok_and(|v| v == "1") {
        "gpu"
    } else {
        "auto"
    }
}

/// 50 images, PNG and JPEG alternately, number 17 corrupt: 49 outputs, one error, exit 1,
/// one progress line per image; the batch's pixels equal the single-file command's.
fn fifty_with_one_corrupt(backend: &str) -> TestResult {
    let d = tmp(&format!("fifty-{backend}"))?;
    let calib = small_calib(&d)?;
    let input = d.join("in");
    std::fs::create_dir(&input)?;
    for i in 0..50 {
        let ext = if i % 2 == 0 { "png" } else { "jpg" };
        let path = input.join(format!("img{i:03}.{ext}"));
        if i == 17 {
            std::fs::write(&path, b"\xff\xd8\xff not a jpeg")?;
        } else {
            photo().save(&path)?;
        }
    }
    let out_dir = d.join("out");
    let r = undistort(
        &calib,
        &[s(&input), "--out-dir", s(&out_dir), "--sf", "3"],
        backend,
    )?;
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "exit 1 expected; stderr: {err}");
    let errs = errors(&r);
    assert_eq!(errs.len(), 1, "one error expected: {errs:?}");
    assert!(errs[0].contains("img017.jpg"), "{errs:?}");
    let outs = names(&out_dir)?;
    assert_eq!(outs.len(), 49, "49 outputs expected: {outs:?}");
    assert!(outs.iter().all(|n| n.ends_with(".png")), "{outs:?}");
    assert!(!outs.contains(&"img017.png".to_string()), "{outs:?}");
    let progress = err.lines().filter(|l| l.starts_with('[')).count();
    assert_eq!(progress, 50, "one progress line per image: {err}");
    assert!(err.contains("[50/50] "), "{err}");

    // The same image alone through `-o` gives the same pixels.
    let one = d.join("one.png");
    let r = undistort(
        &calib,
        &[s(&input.join("img003.jpg")), "-o", s(&one), "--sf", "3"],
        backend,
    )?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    assert_eq!(
        image::open(&one)?.to_rgb8(),
        image::open(out_dir.join("img003.png"))?.to_rgb8(),
        "batch and single-file outputs differ"
    );
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

#[test]
fn fifty_images_one_corrupt_cpu() -> TestResult {
    fifty_with_one_corrupt("cpu")
}

#[test]
fn fifty_images_one_corrupt_default_backend() -> TestResult {
    fifty_with_one_corrupt(default_backend())
}

#[test]
fn directories_and_patterns_expand_sorted_once_not_recursively() -> TestResult {
    let d = tmp("expand")?;
    let calib = small_calib(&d)?;
    let input = d.join("in");
    std::fs::create_dir_all(input.join("sub"))?;
    photo().save(input.join("b.jpg"))?;
    photo().save(input.join("a.png"))?;
    photo().save_with_format(input.join("c.TIFF"), image::ImageFormat::Tiff)?;
    photo().save(input.join("sub/d.png"))?;
    std::fs::write(input.join("notes.txt"), "not an image")?;
    let out_dir = d.join("out");
    // The directory, then a quoted pattern naming a.png again, then a.png by a third name.
    let pattern = input.join("*.png");
    let again = input.join("sub/../a.png");
    let r = undistort(
        &calib,
        &[s(&input), s(&pattern), s(&again), "--out-dir", s(&out_dir)],
        "cpu",
    )?;
    let err = text(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert_eq!(names(&out_dir)?, ["a.png", "b.png", "c.png"]);
    let order: Vec<&str> = err.lines().filter(|l| l.starts_with('[')).collect();
    assert_eq!(order.len(), 3, "each input once: {err}");
    assert!(order[0].starts_with("[1/3] "), "{err}");

    // A pattern that matches nothing is an error naming it; the rest is still done.
    let nothing = d.join("in/*.jpeg");
    let out2 = d.join("out2");
    let r = undistort(
        &calib,
        &[s(&nothing), s(&input.join("b.jpg")), "--out-dir", s(&out2)],
        "cpu",
    )?;
    assert_eq!(r.status.code(), Some(1), "{}", text(&r.stderr));
    let errs = errors(&r);
    assert_eq!(errs.len(), 1, "{errs:?}");
    assert!(errs[0].contains(s(&nothing)), "{errs:?}");
    assert_eq!(names(&out2)?, ["b.png"]);
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

#[test]
fn format_picks_the_extension_and_encoding() -> TestResult {
    let d = tmp("format")?;
    let calib = small_calib(&d)?;
    let src = d.join("img001.png");
    photo().save(&src)?;
    for (format, name, want) in [
        ("jpeg", "img001.jpg", image::ImageFormat::Jpeg),
        ("tiff", "img001.tiff", image::ImageFormat::Tiff),
        ("png", "img001.png", image::ImageFormat::Png),
        // The aliases clap accepted before the CLI took the library's spellings.
        ("jpg", "img001.jpg", image::ImageFormat::Jpeg),
        ("tif", "img001.tiff", image::ImageFormat::Tiff),
    ] {
        let out_dir = d.join(format!("out-{format}"));
        let r = undistort(
            &calib,
            &[s(&src), "--out-dir", s(&out_dir), "--format", format],
            "cpu",
        )?;
        assert!(r.status.success(), "{format}: {}", text(&r.stderr));
        assert_eq!(names(&out_dir)?, [name]);
        let got = image::ImageReader::open(out_dir.join(name))?.with_guessed_format()?;
        assert_eq!(got.format(), Some(want), "{name}");
        assert_eq!(got.decode()?.color(), image::ColorType::Rgb8, "{name}");
    }
    // One input without -o or --out-dir: next to it, with --format's extension.
    let r = undistort(&calib, &[s(&src), "--format", "tiff"], "cpu")?;
    assert!(r.status.success(), "{}", text(&r.stderr));
    assert!(
        r.stderr.is_empty(),
        "a single file prints nothing: {}",
        text(&r.stderr)
    );
    assert!(d.join("img001.undistorted.tiff").is_file());
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

#[test]
fn two_inputs_with_one_output_name_fail_before_any_work() -> TestResult {
    let d = tmp("collide")?;
    let calib = small_calib(&d)?;
    for sub in ["a", "b"] {
        std::fs::create_dir(d.join(sub))?;
    }
    let (a, b, c) = (d.join("a/x.jpg"), d.join("b/x.png"), d.join("a/y.png"));
    for p in [&a, &b, &c] {
        photo().save(p)?;
    }
    let out_dir = d.join("out");
    let r = undistort(
        &calib,
        &[s(&c), s(&a), s(&b), "--out-dir", s(&out_dir)],
        "cpu",
    )?;
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "one error line: {err}");
    assert!(
        err.starts_with("error: ") && err.contains("x.png") && err.contains(s(&a)),
        "{err}"
    );
    assert!(err.contains(s(&b)), "{err}");
    assert!(!out_dir.join("y.png").exists(), "no work may start");
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

#[test]
fn bad_usage_exits_2() -> TestResult {
    let d = tmp("usage")?;
    let calib = small_calib(&d)?;
    let (a, b) = (d.join("a.png"), d.join("b.png"));
    photo().save(&a)?;
    photo().save(&b)?;
    let o = d.join("o.png");
    for args in [
        &[s(&a), s(&b), "-o", s(&o)][..],
        &[s(&d), "-o", s(&o)],
        &[s(&a), s(&b)],
        &[s(&d)],
        &[s(&a), "-o", s(&o), "--out-dir", s(&d)],
        &[s(&a), "-o", s(&o), "--format", "jpeg"],
        &[s(&a), "--out-dir", s(&d), "--format", "gif"],
        &[],
    ] {
        let r = undistort(&calib, args, "cpu")?;
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", text(&r.stderr));
        assert!(!o.exists(), "{args:?} wrote {}", o.display());
    }
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

#[test]
fn bad_files_are_listed_and_the_rest_written() -> TestResult {
    let d = tmp("bad")?;
    let calib = small_calib(&d)?;
    let input = d.join("in");
    std::fs::create_dir(&input)?;
    photo().save(input.join("good.png"))?;
    let deep = image::DynamicImage::ImageRgb8(photo().clone()).to_rgba16();
    deep.save(input.join("deep.png"))?;
    image::imageops::thumbnail(photo(), 80, 80).save(input.join("small.png"))?;
    photo().save(input.join("blocked.png"))?;
    let out_dir = d.join("out");
    // An output name taken by a folder cannot be written (even as root).
    std::fs::create_dir_all(out_dir.join("blocked.jpg"))?;
    let r = undistort(
        &calib,
        &[s(&input), "--out-dir", s(&out_dir), "--format", "jpeg"],
        default_backend(),
    )?;
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    let errs = errors(&r);
    assert_eq!(errs.len(), 3, "{err}");
    let find = |name: &str| {
        errs.iter()
            .find(|l| l.starts_with(&format!("error: {}: ", s(&input.join(name)))))
            .cloned()
            .unwrap_or_default()
    };
    assert!(find("deep.png").contains("JPEG cannot hold"), "{errs:?}");
    assert!(
        find("small.png").contains("is for 160x160 images"),
        "{errs:?}"
    );
    assert!(find("blocked.png").contains("blocked.jpg"), "{errs:?}");
    // Nothing partial: only the good output and the blocking folder.
    assert_eq!(names(&out_dir)?, ["blocked.jpg", "good.jpg"]);
    assert!(out_dir.join("blocked.jpg").is_dir());
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

#[test]
fn the_input_folder_as_out_dir_never_overwrites_an_input() -> TestResult {
    let d = tmp("inplace")?;
    let calib = small_calib(&d)?;
    let (png, jpg) = (d.join("a.png"), d.join("b.jpg"));
    photo().save(&png)?;
    photo().save(&jpg)?;
    let before = std::fs::read(&png)?;
    let r = undistort(&calib, &[s(&d), "--out-dir", s(&d)], "cpu")?;
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    let errs = errors(&r);
    assert_eq!(errs.len(), 1, "{err}");
    assert!(
        errs[0].starts_with(&format!("error: {}: ", s(&png))) && errs[0].contains("overwrite"),
        "{errs:?}"
    );
    assert_eq!(std::fs::read(&png)?, before, "the input changed");
    assert_eq!(names(&d)?, ["a.png", "b.jpg", "b.png", "calib_results.txt"]);
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

/// A batch with JPEGs cut at a third, in half and at the last byte: each listed among the
/// failures naming the file (exit 1), the clean one written; with `--allow-truncated` all are
/// written, exit 0, one `warning:` line per damaged file.
#[test]
fn truncated_jpegs_are_batch_failures_unless_allowed() -> TestResult {
    let d = tmp("truncated")?;
    let calib = small_calib(&d)?;
    let input = d.join("in");
    std::fs::create_dir(&input)?;
    let good = input.join("good.jpg");
    photo().save(&good)?;
    let bytes = std::fs::read(&good)?;
    let n = bytes.len();
    let cuts = [("third", n / 3), ("half", n / 2), ("lastbyte", n - 1)];
    for (name, len) in cuts {
        std::fs::write(input.join(format!("{name}.jpg")), &bytes[..len])?;
    }
    let out_dir = d.join("out");
    let r = undistort(&calib, &[s(&input), "--out-dir", s(&out_dir)], "native")?;
    assert_eq!(r.status.code(), Some(1), "stderr: {}", text(&r.stderr));
    let errs = errors(&r);
    assert_eq!(errs.len(), 3, "three failures expected: {errs:?}");
    for (name, _) in cuts {
        assert!(
            errs.iter()
                .any(|e| e.contains(&format!("{name}.jpg"))
                    && e.contains("truncated or corrupt JPEG")),
            "{name}.jpg not listed: {errs:?}"
        );
    }
    assert_eq!(names(&out_dir)?, vec!["good.png".to_string()]);

    let out_dir = d.join("out2");
    let r = undistort(
        &calib,
        &[s(&input), "--out-dir", s(&out_dir), "--allow-truncated"],
        "native",
    )?;
    let err = text(&r.stderr);
    assert!(r.status.success(), "{err}");
    let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("warning: ")).collect();
    assert_eq!(warnings.len(), 3, "one warning per damaged file: {err}");
    assert_eq!(names(&out_dir)?.len(), 4);
    std::fs::remove_dir_all(&d)?;
    Ok(())
}
