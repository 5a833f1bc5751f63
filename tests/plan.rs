//! `Undistorter` (one view, many images) and the batch pipeline: the plan's output equals the
//! one-shot engine calls bit for bit on every engine, format, interpolation and border, at odd
//! sizes; inputs are checked; the batch reports progress, keeps going past bad files and
//! writes what the plan gives. Also the shared benchmark workloads.

mod common;

use omniwarp::Camera;
use std::path::{Path, PathBuf};

use omniwarp::batch::{self, BatchJob, BatchOptions, Event};
use omniwarp::image::{Border, Interp, PixelFormat, SampleOptions};
use omniwarp::io::image::ReadOptions;
use omniwarp::workloads::{self, Workloads};
use omniwarp::{Engine, ImageBuf, PreparedLut, Projection, Strategy, Undistorter, View};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// The bundled camera at 1/20 scale on an odd-sized frame (81 x 79).
fn small_model() -> omniwarp::Result<Camera> {
    omniwarp::assets::sample_camera().scaled(0.05, 81, 79)
}

/// A deterministic image of `format` with finite, in-range samples (f32 included).
fn noise(w: u32, h: u32, format: PixelFormat, seed: u64) -> omniwarp::Result<ImageBuf> {
    let mut img = ImageBuf::new(w, h, format)?;
    let max = format.max_value().unwrap_or(1.0);
    let mut x = 0x9e37_79b9_7f4a_7c15u64 ^ seed;
    for y in 0..h {
        for col in 0..w {
            for c in 0..format.channels() {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                let v = (x >> 11) as f64 / (1u64 << 53) as f64 * max;
                let v = if format == PixelFormat::GrayF32 {
                    v
                } else {
                    v.floor()
                };
                img.set(col, y, c, v);
            }
        }
    }
    Ok(img)
}

/// Odd-sized views of several kinds.
fn views() -> omniwarp::Result<Vec<View>> {
    Ok(vec![
        View::perspective_sf(3.0, 37, 23)?,
        View::cylindrical(200f64.to_radians(), None, 41, 19)?
            .rotated(omniwarp::view::rotation_from_ypr(0.3, -0.2, 0.1)),
        View::full_sphere(33, 17)?,
    ])
}

/// Every interpolation with every border (fills that fit every format).
fn samplings() -> Vec<SampleOptions> {
    let mut v = vec![];
    for interp in [Interp::Nearest, Interp::Bilinear, Interp::Bicubic] {
        for border in [
            Border::Constant,
            Border::Replicate,
            Border::Reflect,
            Border::Transparent,
        ] {
            v.push(SampleOptions {
                interp,
                border,
                fill: [0.0, 1.0, 0.0, 1.0],
                max_footprint: omniwarp::footprint::DEFAULT_MAX_FOOTPRINT,
            });
        }
    }
    v
}

/// The first differing byte of two images, for the failure message.
fn first_diff(a: &ImageBuf, b: &ImageBuf) -> String {
    if (a.width, a.height, a.format) != (b.width, b.height, b.format) {
        return format!(
            "{}x{} {:?} vs {}x{} {:?}",
            a.width, a.height, a.format, b.width, b.height, b.format
        );
    }
    match a.data.iter().zip(&b.data).position(|(x, y)| x != y) {
        Some(i) => format!("byte {i}: {} vs {}", a.data[i], b.data[i]),
        None => "equal".into(),
    }
}

/// The plan against `Engine::undistort` and `Engine::lut` + `Engine::remap` on `engine`, for
/// every view, format and sampling: bit for bit what its strategy's one-shot calls give.
fn plan_matches_one_shot(engine: &Engine, formats: &[PixelFormat]) -> TestResult {
    let model = small_model()?;
    for (fi, &format) in formats.iter().enumerate() {
        let src = noise(model.width(), model.height(), format, fi as u64)?;
        for view in views()? {
            for projection in [Projection::Invpol, Projection::Exact] {
                let lut = engine.lut(&model, &view, projection)?;
                for opts in samplings() {
                    let plan = Undistorter::new(
                        engine.clone(),
                        model.clone(),
                        view.clone(),
                        projection,
                        opts,
                    )?;
                    let got = plan.run(&src)?;
                    let what = format!("{format:?} {view:?} {projection:?} {opts:?}");
                    let remapped = engine.remap(&src, &lut, &opts, None)?;
                    match plan.strategy() {
                        Strategy::CachedLut => {
                            assert_eq!(got, remapped, "{what}: {}", first_diff(&got, &remapped));
                            // On the CPU engines the one-shot undistortion is the same.
                            let fused = engine.undistort(&model, &view, projection, &src, &opts)?;
                            assert_eq!(got, fused, "{what}: {}", first_diff(&got, &fused));
                        }
                        Strategy::Fused => {
                            let fused = engine.undistort(&model, &view, projection, &src, &opts)?;
                            assert_eq!(got, fused, "{what}: {}", first_diff(&got, &fused));
                        }
                    }
                    assert_eq!(plan.lut()?, &lut, "{what}: the plan's LUT");
                }
            }
        }
    }
    Ok(())
}

#[test]
fn native_plan_equals_the_one_shot_calls() -> TestResult {
    let plan = Undistorter::new(
        Engine::Native,
        small_model()?,
        views()?[0].clone(),
        Projection::Exact,
        SampleOptions::default(),
    )?;
    assert_eq!(plan.strategy(), Strategy::CachedLut);
    plan_matches_one_shot(&Engine::Native, &PixelFormat::ALL)
}

#[test]
fn reference_plan_equals_the_one_shot_calls() -> TestResult {
    // The f64 twin is slow: three formats cover 8 bits, 16 bits and f32.
    plan_matches_one_shot(
        &Engine::Reference,
        &[PixelFormat::Rgb8, PixelFormat::Gray16, PixelFormat::GrayF32],
    )
}

#[test]
fn gpu_plan_equals_the_one_shot_calls() -> TestResult {
    let Some(gpu) = common::gpu_engine() else {
        return Ok(());
    };
    let model = small_model()?;
    let plan = Undistorter::new(
        gpu.clone(),
        model.clone(),
        views()?[0].clone(),
        Projection::Invpol,
        SampleOptions::default(),
    )?;
    assert_eq!(plan.strategy(), Strategy::Fused);
    plan_matches_one_shot(
        &gpu,
        &[
            PixelFormat::Gray8,
            PixelFormat::Rgb8,
            PixelFormat::Rgba8,
            PixelFormat::Rgba16,
            PixelFormat::GrayF32,
        ],
    )?;
    // A cached-LUT plan on the GPU gives the LUT-then-remap result.
    let src = noise(model.width(), model.height(), PixelFormat::Rgba8, 7)?;
    for view in views()? {
        let opts = SampleOptions {
            interp: Interp::Bicubic,
            ..Default::default()
        };
        let plan = Undistorter::with_strategy(
            gpu.clone(),
            model.clone(),
            view.clone(),
            Projection::Exact,
            opts,
            Strategy::CachedLut,
        )?;
        let lut = gpu.lut(&model, &view, Projection::Exact)?;
        let want = gpu.remap(&src, &lut, &opts, None)?;
        let got = plan.run(&src)?;
        assert_eq!(got, want, "{view:?}: {}", first_diff(&got, &want));
    }
    Ok(())
}

#[test]
fn inputs_are_checked() -> TestResult {
    let model = small_model()?;
    let view = views()?[0].clone();
    let nan = SampleOptions {
        fill: [f64::NAN, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    for engine in [Engine::Native, Engine::Reference] {
        let r = Undistorter::new(
            engine.clone(),
            model.clone(),
            view.clone(),
            Projection::Exact,
            nan,
        );
        assert!(r.is_err(), "a NaN fill must be refused by new");
        let bright = SampleOptions {
            fill: [300.0; 4],
            ..Default::default()
        };
        let plan = Undistorter::new(
            engine,
            model.clone(),
            view.clone(),
            Projection::Exact,
            bright,
        )?;
        // Another size than the calibration's.
        let small = noise(80, 79, PixelFormat::Rgb8, 1)?;
        let e = plan.run(&small).expect_err("a wrong size must be refused");
        assert!(e.to_string().contains("81x79"), "{e}");
        // A fill that does not fit 8 bits, fine for 16 bits.
        let rgb = noise(81, 79, PixelFormat::Rgb8, 2)?;
        let e = plan.run(&rgb).expect_err("fill 300 on 8-bit images");
        assert!(e.to_string().contains("fill"), "{e}");
        plan.run(&noise(81, 79, PixelFormat::Gray16, 3)?)?;
    }
    Ok(())
}

#[test]
fn clones_share_the_plan_across_threads() -> TestResult {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Undistorter>();
    let model = small_model()?;
    let plan = Undistorter::new(
        Engine::Native,
        model.clone(),
        views()?[1].clone(),
        Projection::Exact,
        SampleOptions::default(),
    )?;
    let copy = plan.clone();
    assert!(std::ptr::eq(plan.lut()?, copy.lut()?), "one LUT for clones");
    let srcs: Vec<ImageBuf> = (0..4)
        .map(|k| noise(81, 79, PixelFormat::Rgba8, k))
        .collect::<omniwarp::Result<_>>()?;
    let alone: Vec<ImageBuf> = srcs
        .iter()
        .map(|s| plan.run(s))
        .collect::<omniwarp::Result<_>>()?;
    let threaded: Vec<ImageBuf> = std::thread::scope(|s| {
        let handles: Vec<_> = srcs
            .iter()
            .map(|src| {
                let p = copy.clone();
                s.spawn(move || p.run(src))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("no panic"))
            .collect::<omniwarp::Result<_>>()
    })?;
    assert_eq!(alone, threaded);
    // A fused plan computes its LUT on demand, once.
    let fused = Undistorter::with_strategy(
        Engine::Native,
        model,
        views()?[1].clone(),
        Projection::Exact,
        SampleOptions::default(),
        Strategy::Fused,
    )?;
    assert_eq!(fused.run(&srcs[0])?, alone[0]);
    assert_eq!(fused.lut()?, plan.lut()?);
    assert!(std::ptr::eq(fused.lut()?, fused.lut()?));
    Ok(())
}

/// A fresh, empty temp folder for one test.
fn tmp(name: &str) -> std::io::Result<PathBuf> {
    let d = std::env::temp_dir().join(format!("omniwarp-plan-{}-{name}", std::process::id()));
    if d.exists() {
        std::fs::remove_dir_all(&d)?;
    }
    std::fs::create_dir_all(&d)?;
    Ok(d)
}

/// What the progress callback saw.
#[derive(Debug, Default)]
struct Seen {
    written: Vec<usize>,
    failed: Vec<usize>,
    warnings: Vec<usize>,
    done: Vec<usize>,
}

fn run_batch(
    plan: &Undistorter,
    jobs: &[BatchJob],
    opts: &BatchOptions,
) -> (Vec<batch::BatchFailure>, Seen) {
    let mut seen = Seen::default();
    let failures = batch::run(plan, jobs, opts, |p| {
        assert_eq!(p.total, jobs.len());
        assert_eq!(p.job, &jobs[p.index]);
        match p.event {
            Event::Written => seen.written.push(p.index),
            Event::Failed(_) => seen.failed.push(p.index),
            Event::Warning(_) => {
                seen.warnings.push(p.index);
                return;
            }
        }
        seen.done.push(p.done);
    });
    (failures, seen)
}

#[test]
fn batch_reports_progress_and_failures_per_file() -> TestResult {
    let d = tmp("batch")?;
    let model = small_model()?;
    let plan = Undistorter::new(
        Engine::Native,
        model.clone(),
        views()?[0].clone(),
        Projection::Invpol,
        SampleOptions::default(),
    )?;
    let (input, out) = (d.join("in"), d.join("out"));
    std::fs::create_dir_all(&input)?;
    std::fs::create_dir_all(&out)?;
    let mut jobs = vec![];
    for i in 0..9 {
        let path = input.join(format!("img{i}.png"));
        match i {
            3 => std::fs::write(&path, b"\x89PNG not a png")?,
            5 => omniwarp::io::image::write(&noise(40, 40, PixelFormat::Rgb8, 5)?, &path)?,
            _ => omniwarp::io::image::write(
                &noise(model.width(), model.height(), PixelFormat::Rgb8, i)?,
                &path,
            )?,
        }
        // Job 7's output folder does not exist: its write fails.
        let dir = if i == 7 {
            d.join("missing")
        } else {
            out.clone()
        };
        jobs.push(BatchJob::new(path, dir.join(format!("img{i}.png"))));
    }
    let calib = Path::new("calib_results.txt");
    let opts = BatchOptions {
        calib: Some(calib.to_path_buf()),
        codec_threads: Some(3),
        ..Default::default()
    };
    let (failures, mut seen) = run_batch(&plan, &jobs, &opts);
    let idx: Vec<usize> = failures.iter().map(|f| f.index).collect();
    assert_eq!(idx, [3, 5, 7], "failures in input order: {failures:?}");
    assert_eq!(failures[0].input, jobs[3].input);
    let size = failures[1].error.to_string();
    assert!(
        size.contains("the image is 40x40 but the calibration calib_results.txt is for 81x79"),
        "{size}"
    );
    assert!(
        size.starts_with(&jobs[5].input.display().to_string()),
        "{size}"
    );
    seen.failed.sort_unstable();
    seen.written.sort_unstable();
    assert_eq!(seen.failed, [3, 5, 7]);
    assert_eq!(seen.written, [0, 1, 2, 4, 6, 8]);
    assert_eq!(
        seen.done,
        (1..=9).collect::<Vec<_>>(),
        "done counts up by one"
    );
    assert!(seen.warnings.is_empty());
    for (i, job) in jobs.iter().enumerate() {
        if idx.contains(&i) {
            assert!(
                !job.output.exists(),
                "failed job {i} wrote {:?}",
                job.output
            );
            continue;
        }
        let src = omniwarp::io::image::read(&job.input)?;
        let want = plan.run(&src)?;
        let got = omniwarp::io::image::read(&job.output)?;
        assert_eq!(got, want, "job {i}: {}", first_diff(&got, &want));
    }
    // No jobs: nothing called, nothing failed.
    let (failures, seen) = run_batch(&plan, &[], &opts);
    assert!(failures.is_empty() && seen.done.is_empty());
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

#[test]
fn batch_reports_decode_warnings_of_damaged_files_read_anyway() -> TestResult {
    let d = tmp("warn")?;
    let model = small_model()?;
    let plan = Undistorter::new(
        Engine::Native,
        model.clone(),
        views()?[0].clone(),
        Projection::Invpol,
        SampleOptions::default(),
    )?;
    let good = d.join("good.jpg");
    omniwarp::io::image::write(
        &noise(model.width(), model.height(), PixelFormat::Rgb8, 1)?,
        &good,
    )?;
    let bytes = std::fs::read(&good)?;
    let cut = d.join("cut.jpg");
    std::fs::write(&cut, &bytes[..bytes.len() / 2])?;
    let jobs = vec![
        BatchJob::new(&good, d.join("good.png")),
        BatchJob::new(&cut, d.join("cut.png")),
    ];
    let (failures, seen) = run_batch(&plan, &jobs, &BatchOptions::default());
    assert_eq!(failures.len(), 1, "{failures:?}");
    assert_eq!(failures[0].index, 1);
    assert!(seen.warnings.is_empty());
    let allow = BatchOptions {
        read: ReadOptions {
            allow_truncated: true,
        },
        ..Default::default()
    };
    let (failures, seen) = run_batch(&plan, &jobs, &allow);
    assert!(failures.is_empty(), "{failures:?}");
    assert_eq!(seen.warnings, [1], "one warning, for the cut file");
    assert!(d.join("cut.png").is_file());
    std::fs::remove_dir_all(&d)?;
    Ok(())
}

#[test]
fn the_standard_workloads_run_in_bench_order() -> TestResult {
    let engine = Engine::Native;
    let data = Workloads::new(&engine, 65, 33)?;
    assert_eq!(data.model, Camera::from(workloads::model(65, 33)?));
    assert_eq!(
        data.lut,
        engine.lut(&data.model, &data.view, Projection::Invpol)?
    );
    let names: Vec<String> = data
        .list(&engine)
        .iter()
        .map(|w| format!("{} {}", w.name, w.variant))
        .collect();
    assert_eq!(
        names,
        [
            "unproject rays",
            "lut invpol",
            "lut exact",
            "remap rgba8 bilinear",
            "remap gray8 bilinear",
            "remap rgb8 bilinear",
            "remap rgba8 bicubic",
            "remap gray8 bicubic",
            "remap rgba8 nearest",
            "remap gray8 nearest",
            "remap rgba8 nearest prepared",
            "remap gray8 nearest prepared",
            "prepare nearest table",
            "remap gray8 area",
            "remap gray8 bilinear equirect",
            "remap gray8 area equirect",
            "remap gray8 bilinear pinhole60",
            "remap gray8 area pinhole60",
            "remap gray8 area equirect prepared",
            "remap gray8 area pinhole60 prepared",
            "undistort fused rgba8 bilinear",
            "undistort rgba8 area",
        ]
    );
    for w in data.list(&engine) {
        (w.run)()?;
    }
    // Deterministic noise: the same bytes every time, not all equal.
    let a = workloads::image(16, 8, PixelFormat::Gray8)?;
    assert_eq!(a, workloads::image(16, 8, PixelFormat::Gray8)?);
    assert!(a.data.iter().any(|&b| b != a.data[0]));
    Ok(())
}

/// A prepared LUT remaps byte for byte as its LUT does (new outputs and kept ones, every
/// format, interpolation and border, area under its table's bound and another, views with
/// pixels outside the image circle and views that minify), holds a table only once a remap
/// or `prepare` asked for it, and refuses a source of another size.
#[test]
fn a_prepared_lut_remaps_as_its_lut() -> TestResult {
    let model = small_model()?;
    let engine = Engine::Native;
    for view in views()? {
        let lut = engine.lut(&model, &view, Projection::Exact)?;
        let prepared = PreparedLut::new(lut.clone(), model.width(), model.height())?;
        assert_eq!(prepared.table_bytes(), 0);
        assert_eq!(prepared.source_size(), (model.width(), model.height()));
        for (fi, format) in PixelFormat::ALL.into_iter().enumerate() {
            let src = noise(model.width(), model.height(), format, 7 + fi as u64)?;
            let dst = noise(view.width, view.height, format, 99)?;
            // Area under the default bound and another one: the first remap that can use the
            // table goes through the LUT, the second (default bound, kept output) builds it
            // under its bound; the other bound's remaps then decide per pixel.
            let area = Border::ALL.into_iter().flat_map(|border| {
                [omniwarp::footprint::DEFAULT_MAX_FOOTPRINT, 2.5].map(|max_footprint| {
                    SampleOptions {
                        interp: Interp::Area,
                        border,
                        fill: [0.0, 1.0, 0.0, 1.0],
                        max_footprint,
                    }
                })
            });
            for opts in samplings().into_iter().chain(area) {
                for kept in [None, Some(&dst)] {
                    let want = engine.remap(&src, &lut, &opts, kept)?;
                    let got = engine.remap_prepared(&src, &prepared, &opts, kept)?;
                    let what = format!("{format:?} {view:?} {opts:?} kept {}", kept.is_some());
                    assert_eq!(got, want, "{what}: {}", first_diff(&got, &want));
                }
            }
        }
        // The nearest remaps above built its table (4 bytes per output pixel), the area
        // remaps theirs (32 bytes per minified pixel, and the rows' starts).
        assert!(prepared.table_bytes() >= lut.map.len() * 4, "{view:?}");
        assert!(
            prepared.table_bytes()
                <= lut.map.len() * 4 + (lut.map.len() + 1) * 8 + lut.map.len() * 32
        );
        let other = noise(model.width() + 1, model.height(), PixelFormat::Gray8, 1)?;
        let e = engine
            .remap_prepared(&other, &prepared, &SampleOptions::default(), None)
            .unwrap_err();
        assert!(e.to_string().contains("prepared for 81x79"), "{e}");
    }
    let lut = engine.lut(&model, &views()?[0], Projection::Exact)?;
    let prepared = PreparedLut::new(lut, model.width(), model.height())?;
    let with = |interp| SampleOptions {
        interp,
        ..Default::default()
    };
    prepared.prepare(&with(Interp::Bilinear))?;
    assert_eq!(prepared.table_bytes(), 0);
    // A remap that could use a table goes through the LUT the first time, builds the table
    // the second (a LUT that serves one image gains nothing from it).
    let src = noise(model.width(), model.height(), PixelFormat::Gray8, 3)?;
    let first = engine.remap_prepared(&src, &prepared, &with(Interp::Area), None)?;
    assert_eq!(prepared.table_bytes(), 0);
    let second = engine.remap_prepared(&src, &prepared, &with(Interp::Area), None)?;
    assert!(prepared.table_bytes() > 0);
    assert_eq!(first, second);
    let area_bytes = prepared.table_bytes();
    prepared.prepare(&with(Interp::Nearest))?;
    assert_eq!(
        prepared.table_bytes(),
        area_bytes + prepared.lut().map.len() * 4
    );
    Ok(())
}

/// A native plan builds its cached LUT's tables by the second remap that can use one, unless
/// they are turned off (the service's cache); the images are the same either way.
#[test]
fn a_plan_builds_tables_unless_told_not_to() -> TestResult {
    let model = small_model()?;
    let view = View::full_sphere(33, 17)?;
    let src = noise(model.width(), model.height(), PixelFormat::Rgba8, 5)?;
    let mut outs = vec![];
    for allowed in [true, false] {
        let plan = Undistorter::new(
            Engine::Native,
            model.clone(),
            view.clone(),
            Projection::Exact,
            SampleOptions::default(),
        )?
        .with_prepared_tables(allowed);
        for interp in [Interp::Nearest, Interp::Area] {
            let opts = SampleOptions {
                interp,
                ..Default::default()
            };
            for _ in 0..2 {
                outs.push((interp, plan.run_with(&src, &opts)?));
            }
        }
        let bytes = plan.prepared_lut()?.table_bytes();
        assert_eq!(
            bytes > 0,
            allowed,
            "tables allowed: {allowed}, {bytes} bytes"
        );
    }
    for (interp, img) in &outs {
        let first = &outs.iter().find(|(i, _)| i == interp).unwrap().1;
        assert_eq!(img, first, "{interp:?}");
    }
    Ok(())
}

/// Remaps through one prepared LUT from rayon's own threads (frames in parallel) while its
/// tables are built on those threads; every result is the one-shot remap's. (The tables are
/// built outside their `OnceLock`'s initialiser: a review reproduced a deadlock, with 16
/// threads and an 8M-entry LUT, when a building thread stole a remap through the same LUT
/// that waited on the lock it held. This smaller case did not hang on 2 or 16 threads
/// either way, so it checks the results, not that fix.)
#[test]
fn parallel_remaps_through_one_prepared_lut_finish_and_agree() -> TestResult {
    use rayon::prelude::*;
    let model = small_model()?;
    let view = View::full_sphere(512, 256)?;
    let engine = Engine::Native;
    let lut = engine.lut(&model, &view, Projection::Exact)?;
    let src = noise(model.width(), model.height(), PixelFormat::Gray8, 11)?;
    let opts = |interp| SampleOptions {
        interp,
        ..Default::default()
    };
    let want = [Interp::Nearest, Interp::Area].map(|i| engine.remap(&src, &lut, &opts(i), None));
    let prepared = PreparedLut::new(lut, model.width(), model.height())?;
    engine.remap_prepared(&src, &prepared, &opts(Interp::Nearest), None)?;
    let results: Vec<_> = (0..64)
        .into_par_iter()
        .map(|k| {
            let i = [Interp::Nearest, Interp::Area][k % 2];
            (
                k % 2,
                engine.remap_prepared(&src, &prepared, &opts(i), None),
            )
        })
        .collect();
    for (k, got) in results {
        assert_eq!(got?, *want[k].as_ref().map_err(|e| e.to_string())?, "{k}");
    }
    assert!(prepared.table_bytes() > 0);
    Ok(())
}
