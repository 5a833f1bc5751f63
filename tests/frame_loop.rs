//! The frame loop: each frame's output equals the one-shot LUT / undistortion of the same pose
//! (bitwise: the same kernels run), frames come out in order at every depth, no GPU object is
//! created after the first frame, and bad input gets a clear error.

mod common;

use glam::DVec3;
#[cfg(feature = "gpu")]
use omniwarp::gpu::{GpuContext, GpuOptions};
use omniwarp::image::{Border, ImageBuf, Interp, PixelFormat, SampleOptions};
use omniwarp::lie::CameraPose;
use omniwarp::realtime::{Extrinsics, FrameLoop, FrameLoopConfig, LoopMode, MAX_DEPTH};
use omniwarp::view::rotation_from_ypr;
use omniwarp::Camera;
use omniwarp::{Engine, Pinhole, Projection, View, SE3, SO3};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// Frames per run: more than the deepest loop, so slots are reused.
const FRAMES: usize = 7;

/// The sample lens at 1/10 scale (160 x 160): small frames for CI.
fn model() -> omniwarp::Result<Camera> {
    omniwarp::assets::sample_camera().scaled(0.1, 160, 160)
}

/// Frame `k`: the procedural scene seen by the fisheye, turned by k * 3° so frames differ.
fn frame(model: &Camera, k: usize, format: PixelFormat) -> omniwarp::Result<ImageBuf> {
    let turn = SO3::exp(DVec3::new(0.0, 0.0, (3.0 * k as f64).to_radians()));
    let rgb = common::render(model.width(), model.height(), |r, c| {
        model.cam2world(r, c).map(|ray| turn.act(ray))
    });
    let mut img = ImageBuf::new(rgb.width, rgb.height, format)?;
    for y in 0..rgb.height {
        for x in 0..rgb.width {
            for c in 0..format.channels() {
                let v = if c < 3 {
                    rgb.get(x, y, c.min(2))
                } else {
                    200.0
                };
                img.set(x, y, c, v);
            }
        }
    }
    Ok(img)
}

/// Pose `k`: a pan and tilt that changes every frame.
fn pose(k: usize) -> SO3 {
    let k = k as f64;
    rotation_from_ypr(
        (25.0 - 9.0 * k).to_radians(),
        (4.0 * k - 10.0).to_radians(),
        (2.0 * k).to_radians(),
    )
}

/// The one-shot result of `view` on `backend` in `mode`.
fn one_shot(
    backend: &Engine,
    config: &FrameLoopConfig,
    view: &View,
    src: &ImageBuf,
) -> omniwarp::Result<ImageBuf> {
    match config.mode {
        LoopMode::Fused => {
            backend.undistort(&config.model, view, config.projection, src, &config.sample)
        }
        LoopMode::Lut => {
            let lut = backend.lut(&config.model, view, config.projection)?;
            backend.remap(src, &lut, &config.sample, None)
        }
    }
}

/// The first differing byte of two outputs, for failure messages.
fn first_difference(a: &ImageBuf, b: &ImageBuf) -> String {
    let bpp = a.format.pixel_bytes() as usize;
    match a.data.iter().zip(&b.data).position(|(x, y)| x != y) {
        Some(i) => {
            let px = i / bpp;
            format!(
                "first difference at pixel (col {}, row {}) channel {}: {} vs {}",
                px % a.width as usize,
                px / a.width as usize,
                i % bpp,
                a.data[i],
                b.data[i]
            )
        }
        None => format!("sizes {} vs {} bytes", a.data.len(), b.data.len()),
    }
}

/// The configurations every backend is run with: formats with and without row padding
/// (97 gray pixels are 24.25 words), every interpolation and border, both projections.
fn configs(model: &Camera) -> omniwarp::Result<Vec<FrameLoopConfig>> {
    let persp = View::pinhole(Pinhole::from_hfov(96, 64, 100f64.to_radians())?, 96, 64)?;
    let odd = View::perspective_sf(3.0, 97, 61)?;
    let cyl = View::cylindrical(200f64.to_radians(), Some(70f64.to_radians()), 90, 40)?;
    // Minified: the area filter's box path as well as its bilinear one.
    let sphere = View::full_sphere(64, 32)?;
    let mut out = vec![];
    let cases = [
        (
            persp,
            PixelFormat::Rgb8,
            Interp::Bilinear,
            Border::Constant,
            Projection::Invpol,
        ),
        (
            odd,
            PixelFormat::Gray8,
            Interp::Bicubic,
            Border::Replicate,
            Projection::Exact,
        ),
        (
            cyl,
            PixelFormat::Rgba8,
            Interp::Nearest,
            Border::Transparent,
            Projection::Invpol,
        ),
        (
            sphere,
            PixelFormat::Rgba8,
            Interp::Area,
            Border::Reflect,
            Projection::Exact,
        ),
    ];
    for (view, format, interp, border, projection) in cases {
        for mode in [LoopMode::Fused, LoopMode::Lut] {
            let mut c = FrameLoopConfig::new(model, &view, format);
            c.mode = mode;
            c.projection = projection;
            c.sample = SampleOptions {
                interp,
                border,
                fill: [10.0, 20.0, 30.0, 40.0],
                max_footprint: omniwarp::footprint::DEFAULT_MAX_FOOTPRINT,
            };
            out.push(c);
        }
    }
    Ok(out)
}

/// Runs FRAMES frames through a loop of each depth and checks every output against the
/// one-shot of its pose, in order.
fn check_backend(backend: &Engine) -> TestResult {
    check_camera(backend, &model()?)
}

/// [`check_backend`] with `model` as the source camera.
fn check_camera(backend: &Engine, model: &Camera) -> TestResult {
    let model = model.clone();
    for config in configs(&model)? {
        let frames: Vec<ImageBuf> = (0..FRAMES)
            .map(|k| frame(&model, k, config.format))
            .collect::<omniwarp::Result<_>>()?;
        let expected: Vec<ImageBuf> = (0..FRAMES)
            .map(|k| {
                one_shot(
                    backend,
                    &config,
                    &config.view.clone().rotated(pose(k)),
                    &frames[k],
                )
            })
            .collect::<omniwarp::Result<_>>()?;
        // Consecutive frames differ (else order would not be tested).
        assert!(
            expected.windows(2).all(|w| w[0] != w[1]),
            "outputs should differ per frame"
        );
        for depth in 1..=MAX_DEPTH {
            let mut c = config.clone();
            c.depth = depth;
            let mut fl = FrameLoop::new(backend, &c)?;
            let (mut got, mut most) = (vec![], 0);
            for (k, f) in frames.iter().enumerate() {
                if let Some(out) = fl.submit(f, pose(k))? {
                    got.push(out);
                }
                most = most.max(fl.in_flight());
            }
            // Frame N + 1 was submitted before frame N was taken, up to `depth` at once.
            assert_eq!(most, depth, "frames in flight at once");
            while let Some(out) = fl.next_output()? {
                got.push(out);
            }
            assert_eq!(
                got.len(),
                FRAMES,
                "{:?} depth {depth}: every frame comes out",
                c.mode
            );
            for (k, out) in got.into_iter().enumerate() {
                assert_eq!(out.index, k as u64, "frames come out in order");
                assert!(
                    out.image == expected[k],
                    "{} {:?} {:?} {:?} depth {depth} frame {k}: the loop's output differs from \
                     the one-shot: {}",
                    backend.name(),
                    c.mode,
                    c.format,
                    c.sample,
                    first_difference(&out.image, &expected[k])
                );
                fl.recycle(out.image);
            }
        }
    }
    Ok(())
}

/// The frame loop with lenses of other models (a 185° kb4 and a double sphere, 160 x 160):
/// the same frames as the one-shot calls on the native engine and the GPU.
#[test]
fn frames_of_other_models_equal_the_one_shot() -> TestResult {
    let mut engines = vec![Engine::Native];
    engines.extend(common::gpu_engine());
    for kind in [omniwarp::ModelKind::Kb4, omniwarp::ModelKind::Ds] {
        let camera = omniwarp::workloads::camera(kind, 160, 160)?;
        for engine in &engines {
            check_camera(engine, &camera)?;
        }
    }
    Ok(())
}

#[test]
fn gpu_frames_equal_the_one_shot_in_order() -> TestResult {
    let Some(gpu) = common::gpu_engine() else {
        return Ok(());
    };
    check_backend(&gpu)
}

#[test]
fn native_frames_equal_the_one_shot_in_order() -> TestResult {
    check_backend(&Engine::Native)
}

#[test]
fn cpu_frames_equal_the_one_shot() -> TestResult {
    let model = model()?;
    let config = &configs(&model)?[0];
    let mut fl = FrameLoop::new(&Engine::Reference, config)?;
    for k in 0..3 {
        let f = frame(&model, k, config.format)?;
        let want = one_shot(
            &Engine::Reference,
            config,
            &config.view.clone().rotated(pose(k)),
            &f,
        )?;
        assert!(fl.process(&f, pose(k))? == want, "frame {k}");
    }
    Ok(())
}

#[cfg(feature = "gpu")]
#[test]
fn no_gpu_object_is_created_after_the_first_frame() -> TestResult {
    if common::gpu_engine().is_none() {
        return Ok(());
    }
    // A context of its own: other tests of this binary share `common::gpu()` concurrently.
    let engine = Engine::from(GpuContext::new(&GpuOptions::default())?);
    let model = model()?;
    for config in configs(&model)? {
        let mut fl = FrameLoop::new(&engine, &config)?;
        let f = frame(&model, 0, config.format)?;
        let first = fl.process(&f, pose(0))?;
        fl.recycle(first);
        let after_first = engine.gpu_context().expect("gpu").stats();
        assert!(after_first.buffers_created > 0 && after_first.pipelines_compiled > 0);
        for k in 1..FRAMES {
            if let Some(out) = fl.submit(&f, pose(k))? {
                fl.recycle(out.image);
            }
        }
        while let Some(out) = fl.next_output()? {
            fl.recycle(out.image);
        }
        assert_eq!(
            engine.gpu_context().expect("gpu").stats(),
            after_first,
            "{:?}: pipelines, buffers or bind groups were created after the first frame",
            config.mode
        );
    }
    Ok(())
}

#[test]
fn vehicle_extrinsics_compose_with_the_camera_pose() -> TestResult {
    let model = model()?;
    let view = View::perspective_sf(4.0, 32, 24)?;
    let mut config = FrameLoopConfig::new(&model, &view, PixelFormat::Gray8);
    // The fisheye mounted turned 90° about the vehicle's z, 1 m forward.
    let mount = SO3::exp(DVec3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
    config.camera_pose = CameraPose::from_camera_to_vehicle(SE3::new(mount, DVec3::X));
    // A virtual camera with the fisheye's own orientation (elsewhere: translation is ignored)
    // looks along the fisheye's axis.
    let same = CameraPose::from_camera_to_vehicle(SE3::new(mount, DVec3::new(0.0, 2.0, 0.5)));
    let r = config.rotation(&Extrinsics::Vehicle(same));
    assert!(
        r.angle_to(&SO3::identity()) < 1e-12,
        "same orientation: identity, got {r:?}"
    );
    // Turned a further 30° about the vehicle's z: 30° about that axis seen from the fisheye.
    let turn = SO3::exp(DVec3::new(0.0, 0.0, 30f64.to_radians()));
    let virt = CameraPose::from_camera_to_vehicle(SE3::new(turn * mount, DVec3::ZERO));
    let r = config.rotation(&Extrinsics::Vehicle(virt));
    let axis_in_fisheye = mount.inverse().act(DVec3::Z);
    let want = SO3::exp(axis_in_fisheye * 30f64.to_radians());
    assert!(r.angle_to(&want) < 1e-12, "got {r:?}, want {want:?}");
    // And the loop renders it as the camera-frame rotation.
    let f = frame(&model, 0, PixelFormat::Gray8)?;
    let mut fl = FrameLoop::new(&Engine::Native, &config)?;
    let a = fl.process(&f, Extrinsics::Vehicle(virt))?;
    let b = fl.process(&f, Extrinsics::Camera(r))?;
    assert!(
        a == b,
        "vehicle and camera extrinsics of the same rotation render the same"
    );
    Ok(())
}

#[test]
fn bad_input_is_a_clear_error() -> TestResult {
    let model = model()?;
    let view = View::perspective_sf(4.0, 32, 24)?;
    let mut config = FrameLoopConfig::new(&model, &view, PixelFormat::Rgb8);
    config.depth = 0;
    let e = FrameLoop::new(&Engine::Native, &config)
        .unwrap_err()
        .to_string();
    assert!(e.contains("depth"), "{e}");
    config.depth = 2;
    let mut fl = FrameLoop::new(&Engine::Native, &config)?;
    let wrong = ImageBuf::new(100, 100, PixelFormat::Rgb8)?;
    let e = fl.submit(&wrong, SO3::identity()).unwrap_err().to_string();
    assert!(
        e.contains("frame 0") && e.contains("100x100") && e.contains("160x160"),
        "{e}"
    );
    #[cfg(feature = "gpu")]
    if common::gpu_engine().is_some() {
        // The loop does not tile: a frame larger than one binding is refused up front.
        let small = GpuContext::new(&GpuOptions {
            max_binding_bytes: Some(16 * 1024),
            ..Default::default()
        })?;
        let e = FrameLoop::new(&Engine::from(small), &config)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("binding limit") && e.contains("input frame"),
            "{e}"
        );
    }
    Ok(())
}

#[test]
fn odd_frame_sizes_pad_the_upload() -> TestResult {
    // 157 x 157 gray frames are 24649 bytes, not whole words; the output rows are not either.
    let model = Camera::from(omniwarp::assets::sample_model().scaled(157.0 / 1600.0, 157, 157)?);
    let view = View::perspective_sf(3.0, 61, 37)?;
    let config = FrameLoopConfig::new(&model, &view, PixelFormat::Gray8);
    let mut backends = vec![Engine::Native];
    if let Some(e) = common::gpu_engine() {
        backends.push(e);
    }
    for backend in backends {
        let mut fl = FrameLoop::new(&backend, &config)?;
        for k in 0..4 {
            let f = frame(&model, k, PixelFormat::Gray8)?;
            let want = one_shot(&backend, &config, &view.clone().rotated(pose(k)), &f)?;
            let got = fl.process(&f, pose(k))?;
            assert!(
                got == want,
                "{} frame {k}: {}",
                backend.name(),
                first_difference(&got, &want)
            );
        }
    }
    Ok(())
}
