//! Each GPU kernel against its f64 twin over whole images, and GPU timing (on lavapipe in CI).
//! The WGSL validation and uniform layouts are unit tests of the library (src/gpu/wgsl_tests.rs).
#![cfg(feature = "gpu")]

mod common;

use omniwarp::Camera;
use omniwarp::SO3;

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// f32 rays: |GPU - CPU| per component is a few f32 ulps of the unit vector (measured 6.4e-7
/// on lavapipe for the sample); 4e-6 leaves room for other drivers' sqrt/division rounding.
const UNPROJECT_RAY_TOL: f64 = 4e-6;

#[test]
fn unprojection_gpu_matches_the_cpu_twin_over_the_whole_image() -> TestResult {
    let Some(engine) = common::gpu_engine() else {
        return Ok(());
    };
    let model = Camera::from(omniwarp::assets::sample_model());
    for rotation in [SO3::identity(), SO3::from_euler_zyx(0.3, -0.2, 1.1)] {
        let gpu = engine.unproject(&model, &rotation)?;
        let cpu = omniwarp::reference::unproject_map(&model, &rotation)?;
        assert_eq!(gpu.len(), cpu.len());
        let (worst, i) = gpu
            .iter()
            .zip(&cpu)
            .enumerate()
            .map(|(i, (g, c))| ((g.as_dvec3() - *c).abs().max_element(), i))
            .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a });
        let (row, col) = (i as u32 / model.width(), i as u32 % model.width());
        println!("unproject: worst |GPU - CPU| {worst:.3e} at (row {row}, col {col})");
        assert!(
            worst <= UNPROJECT_RAY_TOL,
            "unproject: pixel (row {row}, col {col}): GPU {} vs CPU {}, difference {worst:e} > {UNPROJECT_RAY_TOL:e}",
            gpu[i],
            cpu[i]
        );
    }
    Ok(())
}

#[test]
fn gpu_timing_counts_every_compute_pass_and_stops_when_taken() -> TestResult {
    if common::gpu_engine().is_none() {
        return Ok(());
    }
    // Its own device: the shared one runs other tests' passes in parallel.
    let ctx = std::sync::Arc::new(omniwarp::gpu::GpuContext::new(
        &omniwarp::gpu::GpuOptions {
            max_binding_bytes: Some(640 * 8 * 200),
            ..Default::default()
        },
    )?);
    println!(
        "{}: timestamp queries {}",
        ctx.adapter(),
        ctx.has_timestamp_queries()
    );
    let model = Camera::from(omniwarp::assets::sample_model());
    let view = omniwarp::View::perspective_sf(4.0, 640, 480)?;
    let lut = |ctx: &std::sync::Arc<omniwarp::gpu::GpuContext>| {
        omniwarp::Engine::Gpu(ctx.clone()).lut(&model, &view, omniwarp::Projection::Invpol)
    };
    lut(&ctx)?; // compile the pipeline first
    assert_eq!(ctx.take_gpu_time()?, None, "timing was never started");
    ctx.start_gpu_timing();
    let t = std::time::Instant::now();
    lut(&ctx)?;
    let wall = t.elapsed();
    let time = ctx
        .take_gpu_time()?
        .ok_or("no GPU time after start_gpu_timing")?;
    println!(
        "LUT 640x480 in 3 tiles: GPU {:?} ({:?}), end to end {wall:?}",
        time.total, time.source
    );
    // 480 rows at 200 rows per tile: 3 dispatches, one pass each.
    assert_eq!(time.passes, 3);
    assert!(time.total > std::time::Duration::ZERO);
    assert!(
        time.total <= wall,
        "GPU time {:?} > wall {wall:?}",
        time.total
    );
    let expected = if ctx.has_timestamp_queries() {
        omniwarp::gpu::GpuTimeSource::Timestamps
    } else {
        omniwarp::gpu::GpuTimeSource::SubmitToDone
    };
    assert_eq!(time.source, expected);
    assert_eq!(ctx.take_gpu_time()?, None, "taking the time stops timing");
    Ok(())
}
