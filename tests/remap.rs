//! The GPU remap against its f64 CPU twin over whole images: every format x interpolation x
//! border, with a LUT mixing a smooth warp, points outside on all sides, exact integers, exact
//! edges, far-away points, NO_SOURCE and NaN; tiling under a small binding limit gives the same
//! bytes as one tile; bad input gives errors.

mod common;

use omniwarp::gpu::{remap, GpuContext, GpuOptions};
use omniwarp::image::{Border, ImageBuf, Interp, PixelFormat, RemapLut, SampleOptions, NO_SOURCE};
use omniwarp::Error;

type TestResult = Result<(), Box<dyn std::error::Error>>;

use common::sampling::*;

/// Every format x interp x border on a 203 x 157 source (rows not word-aligned) and a 201 x 149
/// output; Transparent runs over a random destination.
#[test]
fn gpu_matches_the_cpu_twin_for_every_format_interp_and_border() -> TestResult {
    let Some(ctx) = common::gpu() else {
        return Ok(());
    };
    let (sw, sh, w, h) = (203, 157, 201, 149);
    let lut = mixed_lut(w, h, sw, sh, 7);
    for (k, format) in PixelFormat::ALL.into_iter().enumerate() {
        let src = random_image(sw, sh, format, 100 + k as u64);
        let dst = random_image(w, h, format, 200 + k as u64);
        let mut line = format!("{format:?}: worst |GPU - CPU| (samples differing of {})", {
            w * h * format.channels() * BORDERS.len() as u32
        });
        for interp in INTERPS {
            let (mut worst, mut differ) = (0.0f64, 0);
            for border in BORDERS {
                let o = opts(format, interp, border);
                let what = format!("{format:?} {interp:?} {border:?}");
                let gpu = remap::remap(ctx, &src, &lut, &o, Some(&dst))?;
                let cpu = omniwarp::cpu::remap(&src, &lut, &o, Some(&dst))?;
                let ((d, ..), n) = compare(&what, &gpu, &cpu, &src)?;
                worst = worst.max(d);
                differ += n;
            }
            line += &format!(" {interp:?} {worst:.3e} ({differ})");
        }
        println!("{line}");
    }
    Ok(())
}

/// A 1024 x 768 image per format, one interp/border pair each plus Transparent without a
/// destination.
#[test]
fn gpu_matches_the_cpu_twin_on_a_1024_x_768_image() -> TestResult {
    let Some(ctx) = common::gpu() else {
        return Ok(());
    };
    let (w, h) = (1024, 768);
    let lut = mixed_lut(w, h, w, h, 11);
    let cases = [
        (Interp::Bilinear, Border::Constant),
        (Interp::Bicubic, Border::Reflect),
        (Interp::Nearest, Border::Transparent),
    ];
    for (k, format) in PixelFormat::ALL.into_iter().enumerate() {
        let src = random_image(w, h, format, 300 + k as u64);
        let (interp, border) = cases[k % cases.len()];
        let o = opts(format, interp, border);
        let gpu = remap::remap(ctx, &src, &lut, &o, None)?;
        let cpu = omniwarp::cpu::remap(&src, &lut, &o, None)?;
        let what = format!("1024x768 {format:?} {interp:?} {border:?}");
        let ((d, ..), differ) = compare(&what, &gpu, &cpu, &src)?;
        let samples = w * h * format.channels();
        println!("{what}: worst |GPU - CPU| {d:.3e} ({differ} of {samples} samples differ)");
    }
    Ok(())
}

/// On the half-pixel grid every weight is a short binary fraction (bilinear 1/2, 1/4; bicubic
/// 19/32, -3/32), so the f32 sums are exact wherever they need at most 24 bits: 8-bit formats
/// with every interpolation, 16-bit ones with nearest and bilinear. There the GPU must give the
/// twin's bytes exactly, .5 ties (rounded half up) included.
#[test]
fn half_pixel_grid_gives_identical_bytes() -> TestResult {
    let Some(ctx) = common::gpu() else {
        return Ok(());
    };
    let (sw, sh) = (23, 17);
    let (w, h) = (2 * sw + 13, 2 * sh + 13);
    let map = (0..h)
        .flat_map(|y| (0..w).map(move |x| [x as f32 / 2.0 - 3.5, y as f32 / 2.0 - 3.0]))
        .collect();
    let lut = RemapLut::new(w, h, map)?;
    for (k, format) in PixelFormat::ALL.into_iter().enumerate() {
        let interps: &[Interp] = match format.sample_bytes() {
            1 => &INTERPS,
            2 => &INTERPS[..2],
            _ => &[],
        };
        let src = random_image(sw, sh, format, 600 + k as u64);
        for &interp in interps {
            for border in BORDERS {
                let o = opts(format, interp, border);
                let gpu = remap::remap(ctx, &src, &lut, &o, None)?;
                let cpu = omniwarp::cpu::remap(&src, &lut, &o, None)?;
                if gpu.data != cpu.data {
                    let what = format!("{format:?} {interp:?} {border:?}");
                    let msg = match compare(&what, &gpu, &cpu, &src) {
                        Ok(((d, x, y, c, g, e), _)) => format!(
                            "{what}: bytes differ; worst at (x {x}, y {y}) channel {c}: GPU {g} \
                             vs CPU {e} (difference {d})"
                        ),
                        Err(msg) => msg,
                    };
                    return Err(msg.into());
                }
            }
        }
    }
    Ok(())
}

/// A smooth LUT whose bands read only nearby source rows: cols outside on both sides, rows a
/// little outside at the top and bottom, NO_SOURCE and NaN sprinkled in.
fn local_lut(w: u32, h: u32, sw: u32, sh: u32) -> RemapLut {
    let mut rng = Rng(5);
    let mut map = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let u = f64::from(x) / f64::from(w - 1);
            let v = f64::from(y) / f64::from(h - 1);
            let warp = [
                -10.0 + u * (f64::from(sw) + 20.0),
                -3.0 + v * (f64::from(sh) + 6.0) + 1.5 * (7.0 * u).sin(),
            ];
            let p = match rng.below(50) {
                0 => [f64::from(NO_SOURCE); 2],
                1 => [f64::NAN, 0.0],
                2 => warp.map(f64::round),
                _ => warp,
            };
            map.push([p[0] as f32, p[1] as f32]);
        }
    }
    RemapLut::new(w, h, map).expect("valid LUT")
}

/// Binding limit of the tiling test: below the source, the output and the LUT of every format
/// (smallest: Gray8, 31.9 KB and 29.9 KB; the LUT is 240 KB), so each is split over tiles.
const SMALL_BINDING: u64 = 16 * 1024;

#[test]
fn tiles_give_the_same_bytes_as_one_tile() -> TestResult {
    let Some(ctx) = common::gpu() else {
        return Ok(());
    };
    let small = GpuContext::new(&GpuOptions {
        max_binding_bytes: Some(SMALL_BINDING),
        ..Default::default()
    })?;
    assert_eq!(small.binding_limit(), SMALL_BINDING);
    let (sw, sh, w, h) = (203, 157, 201, 149);
    let lut = local_lut(w, h, sw, sh);
    let lut_bytes = u64::from(w * h) * 8;
    for (k, format) in PixelFormat::ALL.into_iter().enumerate() {
        let src = random_image(sw, sh, format, 400 + k as u64);
        let dst = random_image(w, h, format, 500 + k as u64);
        let (src_bytes, dst_bytes) = (src.data.len() as u64, dst.data.len() as u64);
        assert!(src_bytes.min(dst_bytes).min(lut_bytes) > SMALL_BINDING);
        let mut counts = vec![];
        for interp in INTERPS {
            for border in BORDERS {
                let o = opts(format, interp, border);
                let what = format!("{format:?} {interp:?} {border:?}");
                let tiles = remap::remap_tile_count(&small, &src, &lut, &o)?;
                assert_eq!(remap::remap_tile_count(ctx, &src, &lut, &o)?, 1, "{what}");
                assert!(
                    tiles as u64 >= lut_bytes / SMALL_BINDING,
                    "{what}: {tiles} tiles"
                );
                counts.push(tiles);
                let tiled = remap::remap(&small, &src, &lut, &o, Some(&dst))?;
                let whole = remap::remap(ctx, &src, &lut, &o, Some(&dst))?;
                if let Some(i) = (0..whole.data.len()).find(|&i| tiled.data[i] != whole.data[i]) {
                    let px = i / format.pixel_bytes() as usize;
                    return Err(format!(
                        "{what}: tiled and untiled differ first at pixel (x {}, y {}), byte {i}",
                        px % w as usize,
                        px / w as usize
                    )
                    .into());
                }
            }
        }
        println!(
            "tiling {format:?}: source {src_bytes} B, output {dst_bytes} B, LUT {lut_bytes} B, \
             limit {SMALL_BINDING} B: {}..={} tiles, identical bytes",
            counts.iter().min().unwrap_or(&0),
            counts.iter().max().unwrap_or(&0)
        );
    }
    Ok(())
}

#[test]
fn a_source_window_over_the_limit_is_a_clear_error() -> TestResult {
    let Some(_) = common::gpu() else {
        return Ok(());
    };
    let small = GpuContext::new(&GpuOptions {
        max_binding_bytes: Some(SMALL_BINDING),
        ..Default::default()
    })?;
    let src = random_image(203, 157, PixelFormat::Rgba8, 1);
    // Every output row reads a column of the whole source: 157 rows x 812 B > 16 KiB.
    let map = (0..157 * 8).map(|i| [50.0, (i % 157) as f32]).collect();
    let lut = RemapLut::new(157, 8, map)?;
    match remap::remap(&small, &src, &lut, &SampleOptions::default(), None) {
        Err(Error::Gpu(msg)) => assert!(msg.contains("source window"), "{msg}"),
        other => panic!("expected Error::Gpu about the source window, got {other:?}"),
    }
    Ok(())
}

#[test]
fn bad_destinations_are_errors_on_the_gpu_too() -> TestResult {
    let Some(ctx) = common::gpu() else {
        return Ok(());
    };
    let src = random_image(20, 10, PixelFormat::Rgb8, 1);
    let lut = mixed_lut(8, 6, 20, 10, 2);
    let o = opts(PixelFormat::Rgb8, Interp::Bilinear, Border::Transparent);
    for dst in [
        ImageBuf::new(8, 7, PixelFormat::Rgb8)?,
        ImageBuf::new(8, 6, PixelFormat::Rgba8)?,
    ] {
        assert!(remap::remap(ctx, &src, &lut, &o, Some(&dst)).is_err());
        assert!(omniwarp::cpu::remap(&src, &lut, &o, Some(&dst)).is_err());
    }
    let mut broken = src.clone();
    broken.data.truncate(7);
    assert!(remap::remap(ctx, &broken, &lut, &o, None).is_err());
    let mut short = lut.clone();
    short.map.pop();
    assert!(remap::remap(ctx, &src, &short, &o, None).is_err());
    Ok(())
}
