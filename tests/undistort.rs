//! The fused undistortion kernel (mapping + sampling in one pass) against its twin, the f64
//! LUT then the f64 remap, over whole images of every format and border; and tiling.
#![cfg(feature = "gpu")]

mod common;

use omniwarp::gpu::{GpuContext, GpuOptions};
use omniwarp::image::{Border, Interp, SampleOptions};
use omniwarp::Camera;
use omniwarp::{ImageBuf, Pinhole, PixelFormat, Projection, View, SO3};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// The GPU mapping is within 1e-3 px of the f64 one (tests/lut.rs, tests/fidelity.rs), so a
/// sample may move by that much along an edge as steep as the full range per pixel: one level
/// of rounding plus 1e-3 of the range (1 level for 8-bit, 66 for 16-bit; f32 values in 0..1).
fn tolerance(format: PixelFormat) -> f64 {
    1.0 + 1e-3 * format.max_value().unwrap_or(1.0)
}

/// Nearest-neighbour picks flip where the mapping sits within 1e-3 px of a pixel boundary:
/// at most this fraction of the samples may differ beyond the tolerance.
const NEAREST_FLIP_FRACTION: f64 = 2e-3;

/// The bundled photo, shrunk to 400 x 400 with the model scaled to match, in `format`.
fn photo(format: PixelFormat) -> Result<(Camera, ImageBuf), Box<dyn std::error::Error>> {
    let model = Camera::from(omniwarp::assets::sample_model().scaled(0.25, 400, 400)?);
    let rgba = image::load_from_memory(omniwarp::assets::SAMPLE_IMAGE_JPEG)?
        .resize_exact(400, 400, image::imageops::FilterType::Triangle)
        .to_rgba8();
    let mut img = ImageBuf::new(400, 400, format)?;
    for (x, y, p) in rgba.enumerate_pixels() {
        for c in 0..format.channels() {
            let v = f64::from(p[c as usize]);
            let v = match format {
                PixelFormat::Gray16 | PixelFormat::Rgba16 => v * 257.0,
                PixelFormat::GrayF32 => v / 255.0,
                _ => v,
            };
            img.set(x, y, c, v);
        }
    }
    Ok((model, img))
}

#[test]
fn fused_kernel_matches_lut_then_remap_for_every_format_and_border() -> TestResult {
    let Some(ctx) = common::gpu_engine() else {
        return Ok(());
    };
    let k = Pinhole::from_hfov(300, 200, 110f64.to_radians())?;
    let view = View::pinhole(k, 300, 200)?.rotated(SO3::from_euler_zyx(0.2, 0.7, 0.1));
    for format in PixelFormat::ALL {
        let (model, src) = photo(format)?;
        let mut summary = vec![];
        for interp in [Interp::Nearest, Interp::Bilinear, Interp::Bicubic] {
            for border in [
                Border::Constant,
                Border::Replicate,
                Border::Reflect,
                Border::Transparent,
            ] {
                let opts = SampleOptions {
                    interp,
                    border,
                    fill: [40.0, 80.0, 120.0, 200.0],
                    max_footprint: omniwarp::footprint::DEFAULT_MAX_FOOTPRINT,
                };
                let gpu = ctx.undistort(&model, &view, Projection::Exact, &src, &opts)?;
                let lut = omniwarp::Engine::Reference.lut(&model, &view, Projection::Exact)?;
                let cpu = omniwarp::Engine::Reference.remap(&src, &lut, &opts, None)?;
                let (mut worst, mut at, mut over, mut n) = (0.0f64, (0, 0, 0), 0u64, 0u64);
                for y in 0..view.height {
                    for x in 0..view.width {
                        for c in 0..format.channels() {
                            let d = (gpu.get(x, y, c) - cpu.get(x, y, c)).abs();
                            n += 1;
                            if d > tolerance(format) {
                                over += 1;
                            }
                            if d > worst {
                                worst = d;
                                at = (x, y, c);
                            }
                        }
                    }
                }
                let allowed = if interp == Interp::Nearest {
                    (NEAREST_FLIP_FRACTION * n as f64) as u64
                } else {
                    0
                };
                assert!(
                    over <= allowed,
                    "{format:?} {interp:?} {border:?}: {over} samples differ by more than {}; worst {worst} at \
                     (x {}, y {}, channel {}): GPU {} vs CPU {}",
                    tolerance(format), at.0, at.1, at.2, gpu.get(at.0, at.1, at.2), cpu.get(at.0, at.1, at.2)
                );
                summary.push(format!("{interp:?}/{border:?} {worst:.3}"));
            }
        }
        println!(
            "fused vs twin, {format:?}: worst |GPU - CPU| {}",
            summary.join(", ")
        );
    }
    Ok(())
}

#[test]
fn tiled_runs_give_the_same_bytes() -> TestResult {
    let Some(ctx) = common::gpu_engine() else {
        return Ok(());
    };
    // Small enough that the LUT (8 bytes per pixel), the output and the source need many tiles.
    let small = omniwarp::Engine::from(GpuContext::new(&GpuOptions {
        max_binding_bytes: Some(64 << 10),
        ..Default::default()
    })?);
    let (model, src) = photo(PixelFormat::Rgb8)?;
    let view = View::perspective_sf(4.0, 500, 400)?;
    for projection in [Projection::Invpol, Projection::Exact] {
        let a = ctx.lut(&model, &view, projection)?;
        let b = small.lut(&model, &view, projection)?;
        assert!(a == b, "{projection:?}: the tiled LUT differs");
        let opts = SampleOptions {
            interp: Interp::Bicubic,
            ..Default::default()
        };
        let a = ctx.undistort(&model, &view, projection, &src, &opts)?;
        let b = small.undistort(&model, &view, projection, &src, &opts)?;
        assert!(a == b, "{projection:?}: the tiled undistortion differs");
        let rays_a = ctx.unproject(&model, &SO3::identity())?;
        let rays_b = small.unproject(&model, &SO3::identity())?;
        assert!(rays_a == rays_b, "the tiled unprojection map differs");
    }
    Ok(())
}

#[test]
fn gpu_points_match_the_cpu() -> TestResult {
    let Some(ctx) = common::gpu_engine() else {
        return Ok(());
    };
    let model = Camera::from(omniwarp::assets::sample_model());
    let pixels: Vec<glam::DVec2> = (0..1600)
        .step_by(53)
        .flat_map(|r| {
            (0..1600)
                .step_by(61)
                .map(move |c| glam::DVec2::new(r as f64, c as f64))
        })
        .collect();
    let rays = ctx.cam2world(&model, &pixels)?;
    for (p, r) in pixels.iter().zip(&rays) {
        let (r, want) = (
            r.ok_or("no ray")?,
            model.cam2world(p.x, p.y).ok_or("no ray")?,
        );
        assert!((r - want).length() < 4e-6, "{p}: {r} vs {want}");
    }
    let cpu_rays: Vec<glam::DVec3> = pixels
        .iter()
        .filter_map(|p| model.cam2world(p.x, p.y))
        .collect();
    for projection in [Projection::Invpol, Projection::Exact] {
        let back = ctx.world2cam(&model, &cpu_rays, projection)?;
        for ((p, b), ray) in pixels.iter().zip(&back).zip(&cpu_rays) {
            let want = match projection {
                Projection::Invpol => model.world2cam(*ray, projection).ok_or("no pixel")?,
                Projection::Exact => *p,
            };
            let b = b.ok_or(format!("{p}: no pixel"))?;
            assert!(b.distance(want) < 1e-3, "{projection:?} {p}: {b} vs {want}");
        }
    }
    let odd = [
        glam::DVec3::ZERO,
        glam::DVec3::new(0.0, 0.0, 1.0),
        glam::DVec3::new(0.0, 0.0, -3.0),
    ];
    let exact = ctx.world2cam(&model, &odd, Projection::Exact)?;
    assert_eq!(exact[0], None);
    assert_eq!(exact[1], None);
    let centre = exact[2].ok_or("axis")?;
    assert!(centre.distance(model.centre()) < 1e-3);
    let invpol = ctx.world2cam(&model, &odd, Projection::Invpol)?;
    assert!(invpol
        .iter()
        .all(|p| p.is_some_and(|p| p.distance(model.centre()) < 1e-3)));
    Ok(())
}
