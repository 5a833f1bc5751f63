//! Multi-camera rigs: a synthetic rig of 4 fisheye cameras around a vehicle (tests/common/
//! rig_scene.rs), images rendered through the exact model, composed into a bird's-eye view of
//! a textured ground plane and a surround panorama of a scene on the projection sphere, against
//! the scenes rendered directly; the GPU rig kernel against its f64 twin; the rig file.

mod common;
#[path = "common/rig_scene.rs"]
mod rig_scene;

use std::path::Path;

use glam::{DVec2, DVec3};
use omniwarp::rig::{
    Birdseye, OutputSurface, Rig, RigOptions, RigRender, Surround, SurroundProjection,
};
use omniwarp::{Engine, ImageBuf, Projection, RigCamera};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// The issue's bound for the bird's-eye view over covered pixels.
const MIN_PSNR_DB: f64 = 30.0;

/// A rig with one camera 0.3 m off, or turned 3°, must score below this: "well below" 30 dB.
const WRONG_POSE_MAX_DB: f64 = 24.0;

/// The same pixels from different backends: f32 vs f64 coordinates (< 1e-3 px) and weights
/// move a bilinear sample by far less than a level; the blend rounds once, so 1 level, plus 1
/// for a rounding boundary crossed in a per-camera remap.
const BACKEND_MAX_LEVELS: f64 = 2.0;

/// GPU (f32) vs f64 twin source coordinates, the LUT kernel's bound.
const MAP_TOL_PX: f64 = 1e-3;

/// GPU vs f64 weights: the border ramp's slope (1.5 / feather_px per px) times MAP_TOL_PX,
/// plus f32 rounding of the angular term (slope 4 / θ_max per rad, θ in error ~1e-6).
const WEIGHT_TOL: f64 = 5e-4;

/// Pixels where one side sees the point and the other not, as a fraction of the output: only
/// where f32 and f64 disagree on a boundary (weight ~ 0 there).
const VISIBILITY_MISMATCH_FRACTION: f64 = 1e-3;

/// Output pixels with so little total weight that quantised blending is ill-defined are left
/// out of PSNR (a camera's last pixels before its coverage ends; none where another overlaps).
const MIN_WEIGHT_SUM: f32 = 1e-6;

fn backends() -> Vec<Engine> {
    let mut b = vec![Engine::Reference, Engine::Native];
    if let Some(e) = common::gpu_engine() {
        b.push(e);
    }
    b
}

fn synthetic_rig(cameras: Vec<RigCamera>) -> Rig {
    Rig {
        cameras,
        birdseye: None,
        surround: None,
        blend: Default::default(),
    }
}

/// The bird's-eye patch of the tests: 12 m x 10 m around the vehicle at 25 px/m.
fn birdseye() -> Result<Birdseye, omniwarp::Error> {
    Birdseye::with_resolution(0.0, [-6.0, 6.0], [-5.0, 5.0], 25.0)
}

fn covered_psnr(out: &RigRender, truth: &ImageBuf) -> (f64, u64) {
    let w = out.image.width;
    common::psnr(&out.image, truth, |x, y| {
        out.weight_sum[(y * w + x) as usize] > MIN_WEIGHT_SUM
    })
}

fn max_level_difference(a: &ImageBuf, b: &ImageBuf) -> (f64, (u32, u32)) {
    let mut worst = (0.0, (0, 0));
    for y in 0..a.height {
        for x in 0..a.width {
            for c in 0..a.format.channels() {
                let d = (a.get(x, y, c) - b.get(x, y, c)).abs();
                if d > worst.0 {
                    worst = (d, (x, y));
                }
            }
        }
    }
    worst
}

/// The synthetic rig's cameras and their images of the textured ground plane.
fn ground_images() -> (Vec<RigCamera>, Vec<ImageBuf>) {
    let model = rig_scene::lens();
    let cameras = rig_scene::rig_cameras(&model);
    let scene = rig_scene::ground_scene(0.0);
    let images = cameras
        .iter()
        .map(|c| rig_scene::render_camera(c, &scene))
        .collect();
    (cameras, images)
}

#[test]
fn birdseye_reproduces_the_ground_texture() -> TestResult {
    let (cameras, images) = ground_images();
    let b = birdseye()?;
    let truth = rig_scene::render_ground_truth(b.x, b.y, b.width, b.height);
    let surface = OutputSurface::Birdseye(b);
    let rig = synthetic_rig(cameras.clone());
    let mut reference: Option<ImageBuf> = None;
    for backend in backends() {
        for projection in [Projection::Exact, Projection::Invpol] {
            let opts = RigOptions {
                projection,
                ..Default::default()
            };
            let out = backend.render_rig(&rig, &surface, &images, &opts)?;
            let (db, n) = covered_psnr(&out, &truth);
            let total = u64::from(b.width * b.height);
            println!(
                "bird's-eye {}x{} ({projection:?}, {}): PSNR {db:.2} dB over {n} of {total} covered pixels",
                b.width,
                b.height,
                backend.name()
            );
            assert!(n * 10 > total * 9, "only {n} of {total} pixels covered");
            assert!(db >= MIN_PSNR_DB, "PSNR {db:.2} dB < {MIN_PSNR_DB}");
            match &reference {
                None => reference = Some(out.image),
                Some(r) => {
                    let (d, at) = max_level_difference(r, &out.image);
                    println!("  vs the CPU twin: worst {d} levels at {at:?}");
                    assert!(
                        d <= BACKEND_MAX_LEVELS,
                        "{} differs by {d} at {at:?}",
                        backend.name()
                    );
                }
            }
        }
    }
    // The test can fail: the same images through a rig with one pose wrong.
    let wrong = |i: usize, pose: omniwarp::lie::CameraPose| {
        let mut cams = cameras.clone();
        cams[i].pose = pose;
        synthetic_rig(cams)
    };
    let moved = {
        let p = cameras[1].pose.camera_to_vehicle();
        let shifted = omniwarp::SE3::new(p.rotation, p.translation + DVec3::new(0.3, 0.0, 0.0));
        omniwarp::lie::CameraPose::from_camera_to_vehicle(shifted)
    };
    let turned = {
        let p = cameras[0].pose.camera_to_vehicle();
        let tilt = omniwarp::SO3::from_axis_angle(DVec3::Y, 3f64.to_radians());
        omniwarp::lie::CameraPose::from_camera_to_vehicle(omniwarp::SE3::new(
            tilt * p.rotation,
            p.translation,
        ))
    };
    for (what, rig) in [
        ("left camera 0.3 m forward", wrong(1, moved)),
        ("front camera pitched 3° more", wrong(0, turned)),
    ] {
        let out = Engine::Native.render_rig(&rig, &surface, &images, &Default::default())?;
        let (db, _) = covered_psnr(&out, &truth);
        println!("wrong pose ({what}): PSNR {db:.2} dB");
        assert!(db < WRONG_POSE_MAX_DB, "{what}: still {db:.2} dB");
    }
    Ok(())
}

fn equirect_direction(s: &Surround) -> impl Fn(f64, f64) -> DVec3 + '_ {
    move |r, c| {
        let psi = s.lon[0] + c * (s.lon[1] - s.lon[0]) / f64::from(s.width);
        let phi = s.lat[1] - r * (s.lat[1] - s.lat[0]) / f64::from(s.height);
        DVec3::new(phi.cos() * psi.cos(), -phi.cos() * psi.sin(), phi.sin())
    }
}

fn cylinder_direction(s: &Surround) -> impl Fn(f64, f64) -> DVec3 + '_ {
    move |r, c| {
        let psi = s.lon[0] + c * (s.lon[1] - s.lon[0]) / f64::from(s.width);
        let (h0, h1) = (s.lat[0].tan(), s.lat[1].tan());
        DVec3::new(
            psi.cos(),
            -psi.sin(),
            h1 - r * (h1 - h0) / f64::from(s.height),
        )
    }
}

#[test]
fn surround_reproduces_a_scene_on_the_projection_sphere() -> TestResult {
    let model = rig_scene::lens();
    let cameras = rig_scene::rig_cameras(&model);
    let rig = synthetic_rig(cameras);
    let (centre, radius) = (rig.camera_centroid() + DVec3::new(0.1, 0.2, 0.0), 8.0);
    let render = |scene: &dyn Fn(DVec3, DVec3) -> [f64; 3]| -> Vec<ImageBuf> {
        rig.cameras
            .iter()
            .map(|c| rig_scene::render_camera(c, scene))
            .collect()
    };
    let on_sphere = render(&rig_scene::sphere_scene(centre, radius));
    let on_cylinder = render(&rig_scene::cylinder_scene(centre, radius));
    let pi = std::f64::consts::PI;
    let deg = |d: f64| d.to_radians();
    let equirect = Surround {
        projection: SurroundProjection::Equirect,
        centre,
        radius,
        lon: [-pi, pi],
        lat: [deg(-80.0), deg(60.0)],
        width: 540,
        height: 210,
    };
    let cylinder = Surround {
        projection: SurroundProjection::Cylindrical,
        lat: [deg(-60.0), deg(45.0)],
        height: 240,
        ..equirect
    };
    // Each scene is painted on its projection surface: the texture at the direction of the
    // surface point from the centre, which is the output pixel's direction.
    let cases = [
        (
            "equirect",
            equirect,
            &on_sphere,
            rig_scene::render_directions(
                equirect.width,
                equirect.height,
                equirect_direction(&equirect),
                rig_scene::sphere_texture,
            ),
        ),
        (
            "cylindrical",
            cylinder,
            &on_cylinder,
            rig_scene::render_directions(
                cylinder.width,
                cylinder.height,
                cylinder_direction(&cylinder),
                rig_scene::sphere_texture,
            ),
        ),
    ];
    for (name, s, images, truth) in &cases {
        let surface = OutputSurface::Surround(*s);
        let total = u64::from(s.width * s.height);
        for backend in backends() {
            let out = backend.render_rig(&rig, &surface, images, &Default::default())?;
            let (db, n) = covered_psnr(&out, truth);
            println!(
                "surround {name} {}x{} ({}): PSNR {db:.2} dB over {n} of {total} covered pixels",
                s.width,
                s.height,
                backend.name()
            );
            assert!(n * 2 > total, "only {n} of {total} pixels covered");
            assert!(db >= MIN_PSNR_DB, "{name}: PSNR {db:.2} dB < {MIN_PSNR_DB}");
        }
    }
    // Only on the scene's sphere do the cameras agree: a 3x larger radius misplaces them.
    let (name, s, images, truth) = &cases[0];
    let far = OutputSurface::Surround(Surround {
        radius: 3.0 * s.radius,
        ..*s
    });
    let out = Engine::Native.render_rig(&rig, &far, images, &Default::default())?;
    let (db, _) = covered_psnr(&out, truth);
    println!("surround {name} on a sphere 3x too large: PSNR {db:.2} dB");
    assert!(
        db < WRONG_POSE_MAX_DB,
        "wrong radius still scores {db:.2} dB"
    );
    Ok(())
}

#[test]
fn gpu_rig_map_matches_the_f64_twin() -> TestResult {
    let Some(ctx) = common::gpu_engine() else {
        return Ok(());
    };
    let model = rig_scene::lens();
    let cameras = rig_scene::rig_cameras(&model);
    let rig = synthetic_rig(cameras);
    let pi = std::f64::consts::PI;
    let surround = Surround {
        projection: SurroundProjection::Equirect,
        centre: rig.camera_centroid(),
        radius: 10.0,
        lon: [-pi, pi],
        lat: [-pi / 2.0, pi / 2.0],
        width: 360,
        height: 180,
    };
    let surfaces = [
        ("birdseye", OutputSurface::Birdseye(birdseye()?)),
        ("equirect", OutputSurface::Surround(surround)),
        (
            "cylindrical",
            OutputSurface::Surround(Surround {
                projection: SurroundProjection::Cylindrical,
                lat: [-1.2, 1.0],
                ..surround
            }),
        ),
    ];
    for (name, surface) in &surfaces {
        for projection in [Projection::Invpol, Projection::Exact] {
            let (mut worst_px, mut worst_w, mut mismatched, mut compared) =
                (0.0f64, 0.0f64, 0u64, 0u64);
            let mut worst_at = String::new();
            for cam in &rig.cameras {
                let gpu = ctx.rig_map(cam, surface, &rig.blend, projection)?;
                let cpu = omniwarp::reference::rig_map_f64(cam, surface, &rig.blend, projection)?;
                for (i, c) in cpu.iter().enumerate() {
                    let g = gpu.lut.map[i];
                    let gw = f64::from(gpu.weight[i]);
                    let cw = c.map_or(0.0, |c| c.1);
                    worst_w = worst_w.max((gw - cw).abs());
                    match c {
                        Some((p, _)) if gw > 0.0 => {
                            compared += 1;
                            let e = DVec2::new(f64::from(g[0]), f64::from(g[1])).distance(*p);
                            if e > worst_px {
                                worst_px = e;
                                worst_at =
                                    format!("camera {} pixel {i}: GPU {g:?} vs CPU {p}", cam.name);
                            }
                        }
                        None if gw == 0.0 => {}
                        _ => mismatched += 1,
                    }
                }
            }
            let total = (surface.size().0 * surface.size().1) as f64 * rig.cameras.len() as f64;
            println!(
                "rig_map {name} ({projection:?}): worst |GPU - CPU| {worst_px:.2e} px ({worst_at}), \
                 worst weight difference {worst_w:.2e}, {mismatched} visibility mismatches, \
                 {compared} compared"
            );
            assert!(
                compared as f64 > 0.2 * total,
                "{name}: only {compared} compared"
            );
            assert!(
                worst_px <= MAP_TOL_PX,
                "{name}: {worst_at}: {worst_px:e} px"
            );
            assert!(
                worst_w <= WEIGHT_TOL,
                "{name}: weight difference {worst_w:e}"
            );
            assert!(
                mismatched as f64 <= VISIBILITY_MISMATCH_FRACTION * total,
                "{name}: {mismatched} visibility mismatches"
            );
        }
    }
    Ok(())
}

#[test]
fn render_rejects_bad_inputs() -> TestResult {
    let model = rig_scene::lens();
    let rig = synthetic_rig(rig_scene::rig_cameras(&model));
    let surface = OutputSurface::Birdseye(birdseye()?);
    let img = ImageBuf::new(model.width, model.height, omniwarp::PixelFormat::Rgb8)?;
    let three = vec![img.clone(); 3];
    let e = Engine::Reference
        .render_rig(&rig, &surface, &three, &Default::default())
        .unwrap_err();
    assert!(e.to_string().contains("3 images for 4 cameras"), "{e}");
    let mut wrong_size = vec![img.clone(); 4];
    wrong_size[2] = ImageBuf::new(10, 10, omniwarp::PixelFormat::Rgb8)?;
    let e = Engine::Reference
        .render_rig(&rig, &surface, &wrong_size, &Default::default())
        .unwrap_err();
    assert!(e.to_string().contains("camera `rear` is 10x10"), "{e}");
    let mut mixed = vec![img; 4];
    mixed[1] = ImageBuf::new(model.width, model.height, omniwarp::PixelFormat::Gray8)?;
    let e = Engine::Reference
        .render_rig(&rig, &surface, &mixed, &Default::default())
        .unwrap_err();
    assert!(e.to_string().contains("camera `left` is Gray8"), "{e}");
    Ok(())
}

/// The bundled rig file against the cameras it was generated from: its four pose formats
/// (forward-left-up yaw/pitch/roll and quaternion, OpenCV 4x4 vehicle-to-camera, OCamCalib
/// 3x3) give the same vehicle-to-camera motions to this tolerance (the file's decimals).
const BUNDLED_POSE_TOL: f64 = 1e-12;

fn bundled_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/synthetic_rig")
}

#[test]
fn the_bundled_rig_has_the_synthetic_poses_and_reproduces_its_ground() -> TestResult {
    let dir = bundled_dir();
    let rig = omniwarp::io::rig_toml::read(dir.join("rig.toml"))?;
    assert_eq!(rig.cameras.len(), rig_scene::CAMERAS.len());
    for (cam, spec) in rig.cameras.iter().zip(&rig_scene::CAMERAS) {
        assert_eq!(cam.name, spec.name);
        let (a, b) = (
            cam.pose.vehicle_to_camera().matrix(),
            spec.pose().vehicle_to_camera().matrix(),
        );
        let err = (a - b)
            .to_cols_array()
            .iter()
            .fold(0f64, |m, v| m.max(v.abs()));
        println!("bundled camera {}: pose differs by {err:.1e}", cam.name);
        assert!(
            err <= BUNDLED_POSE_TOL,
            "{}: file pose {a} vs {b}",
            cam.name
        );
        assert!((cam.max_off_axis - rig_scene::MAX_OFF_AXIS_DEG.to_radians()).abs() < 1e-12);
    }
    let images = rig
        .cameras
        .iter()
        .map(|c| omniwarp::io::image::read(dir.join(format!("{}.png", c.name))))
        .collect::<Result<Vec<_>, _>>()?;
    let b = rig.birdseye.ok_or("the bundled rig has a [birdseye]")?;
    let truth = rig_scene::render_ground_truth(b.x, b.y, b.width, b.height);
    let surface = OutputSurface::Birdseye(b);
    let out = Engine::Native.render_rig(&rig, &surface, &images, &Default::default())?;
    let (db, n) = covered_psnr(&out, &truth);
    println!(
        "bundled rig bird's-eye {}x{}: PSNR {db:.2} dB over {n} covered pixels",
        b.width, b.height
    );
    assert!(db >= MIN_PSNR_DB, "PSNR {db:.2} dB < {MIN_PSNR_DB}");
    Ok(())
}

const GOOD_CAMERA: &str = r#"
[[camera]]
name = "front"
calib = "fisheye.txt"
[camera.camera_to_vehicle]
axes = "flu"
translation = [2.3, 0.0, 0.9]
ypr_deg = [0.0, 35.0, 0.0]
"#;

#[test]
fn rig_file_errors_name_the_file_and_the_key() -> TestResult {
    let dir = bundled_dir();
    let parse = |text: &str| omniwarp::io::rig_toml::parse_str(text, "my_rig.toml", &dir);
    let rig = parse(GOOD_CAMERA)?;
    assert_eq!(rig.cameras.len(), 1);
    let cases: [(&str, String, &[&str]); 10] = [
        (
            "unknown key",
            GOOD_CAMERA.replace("calib =", "colour = 1\ncalib ="),
            &["line 4", "unknown field `colour`"],
        ),
        (
            "non-orthonormal rotation",
            GOOD_CAMERA.replace(
                "ypr_deg = [0.0, 35.0, 0.0]",
                "rotation = [[1, 0, 0], [0, 1, 0], [0, 0.2, 1]]",
            ),
            &["camera[0] `front`.camera_to_vehicle: rotation: matrix is not a rotation"],
        ),
        (
            "missing calibration",
            GOOD_CAMERA.replace("fisheye.txt", "nope.txt"),
            &["camera[0] `front`: calib:", "nope.txt"],
        ),
        (
            "bad bottom row",
            GOOD_CAMERA.replace(
                "translation = [2.3, 0.0, 0.9]\nypr_deg = [0.0, 35.0, 0.0]",
                "matrix = [[1, 0, 0, 1], [0, 1, 0, 2], [0, 0, 1, 3], [0, 0, 1, 1]]",
            ),
            &["camera_to_vehicle: matrix: bottom row"],
        ),
        (
            "matrix with a translation",
            GOOD_CAMERA.replace(
                "ypr_deg = [0.0, 35.0, 0.0]",
                "matrix = [[1, 0, 0, 1], [0, 1, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]]",
            ),
            &["matrix: give the 4x4 matrix alone"],
        ),
        (
            "two poses",
            format!("{GOOD_CAMERA}[camera.vehicle_to_camera]\ntranslation = [0, 0, 0]\nrotvec = [0, 0, 0]\n"),
            &["camera[0] `front`: give camera_to_vehicle or vehicle_to_camera, not both"],
        ),
        (
            "two rotations",
            GOOD_CAMERA.replace("ypr_deg", "rotvec = [0, 0, 0]\nypr_deg"),
            &["exactly one rotation", "found 2"],
        ),
        (
            "unknown axes",
            GOOD_CAMERA.replace("\"flu\"", "\"enu\""),
            &["line 6", "unknown variant `enu`"],
        ),
        (
            "duplicate name",
            format!("{GOOD_CAMERA}{GOOD_CAMERA}"),
            &["camera[1] `front`: name: another camera has this name"],
        ),
        (
            "size and resolution",
            format!("{GOOD_CAMERA}[birdseye]\nsize = [100, 100]\npixels_per_metre = 10\n"),
            &["[birdseye]", "not both"],
        ),
    ];
    for (what, text, wants) in &cases {
        let e = match parse(text) {
            Ok(_) => return Err(format!("{what}: parsed without error").into()),
            Err(e) => e.to_string(),
        };
        println!("{what}: {e}");
        assert!(e.starts_with("my_rig.toml: "), "{what}: {e}");
        for want in *wants {
            assert!(e.contains(want), "{what}: {e:?} lacks {want:?}");
        }
    }
    Ok(())
}

#[test]
fn the_readme_rig_file_parses() -> TestResult {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md"))?;
    let rigs = readme
        .split("## Rigs")
        .nth(1)
        .ok_or("README has a Rigs section")?;
    let block = rigs
        .split("```toml\n")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .ok_or("the Rigs section has a toml block")?;
    let text = block
        .replace("front.txt", "fisheye.txt")
        .replace("rear.txt", "fisheye.txt");
    let rig = omniwarp::io::rig_toml::parse_str(&text, "README.md", bundled_dir())?;
    assert_eq!(rig.cameras.len(), 2);
    let rear = rig.cameras[1].pose;
    let centre = rear.camera_centre_in_vehicle();
    assert!(
        centre.distance(DVec3::new(-2.3, 0.0, 1.0)) < 1e-12,
        "rear centre {centre}"
    );
    // It looks straight back: its optical axis (-z in OCamCalib axes) is -x of the vehicle.
    let axis = rear.camera_direction_to_vehicle(DVec3::new(0.0, 0.0, -1.0));
    assert!(
        axis.distance(DVec3::new(-1.0, 0.0, 0.0)) < 1e-12,
        "rear axis {axis}"
    );
    let front_axis = rig.cameras[0]
        .pose
        .camera_direction_to_vehicle(DVec3::new(0.0, 0.0, -1.0));
    let down = 35f64.to_radians();
    assert!(
        front_axis.distance(DVec3::new(down.cos(), 0.0, -down.sin())) < 1e-12,
        "front axis {front_axis}"
    );
    assert!(rig.birdseye.is_some() && rig.surround.is_some());
    Ok(())
}

#[test]
fn surface_specs_change_only_what_they_name() {
    let rig = omniwarp::io::rig_toml::read("assets/synthetic_rig/rig.toml").unwrap();
    let base = rig
        .birdseye
        .unwrap_or_else(|| rig.default_birdseye().unwrap());
    let b = omniwarp::rig::BirdseyeSpec::default()
        .resolve(&rig)
        .unwrap();
    assert_eq!((b.x, b.y, b.z), (base.x, base.y, base.z));
    let b = omniwarp::rig::BirdseyeSpec {
        size: Some((200, 100)),
        z: Some(0.5),
        ..Default::default()
    }
    .resolve(&rig)
    .unwrap();
    assert_eq!((b.width, b.height, b.z), (200, 100, 0.5));
    let both = omniwarp::rig::BirdseyeSpec {
        size: Some((200, 100)),
        ppm: Some(10.0),
        ..Default::default()
    };
    assert!(both.resolve(&rig).is_err());
    let spec: omniwarp::rig::SurroundSpec = serde_json::from_str(
        r#"{"projection": "cylindrical", "lon_deg": [-90, 90], "size": [64, 32]}"#,
    )
    .unwrap();
    let s = spec.resolve(&rig).unwrap();
    assert_eq!(s.projection, omniwarp::rig::SurroundProjection::Cylindrical);
    assert!((s.lon[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert_eq!((s.width, s.height), (64, 32));
    let bad = omniwarp::rig::SurroundSpec {
        radius: Some(-1.0),
        ..Default::default()
    };
    assert!(bad.resolve(&rig).is_err());
}

/// `interp area` through a rig: a coarse bird's-eye patch (40 m x 40 m at 4 px/m) minifies the
/// cameras' images far from the vehicle; the area filter runs there (it differs from bilinear)
/// and every engine agrees with the f64 twin within the rig tests' bound.
#[test]
fn area_renders_the_rig_on_every_engine() -> TestResult {
    let (cameras, images) = ground_images();
    let b = Birdseye::with_resolution(0.0, [-20.0, 20.0], [-20.0, 20.0], 4.0)?;
    let surface = OutputSurface::Birdseye(b);
    let rig = synthetic_rig(cameras);
    let opts = |interp| RigOptions {
        sample: omniwarp::SampleOptions {
            interp,
            ..Default::default()
        },
        ..Default::default()
    };
    let want =
        Engine::Reference.render_rig(&rig, &surface, &images, &opts(omniwarp::Interp::Area))?;
    let bilinear =
        Engine::Reference.render_rig(&rig, &surface, &images, &opts(omniwarp::Interp::Bilinear))?;
    let (d, at) = max_level_difference(&want.image, &bilinear.image);
    println!("rig area vs bilinear: up to {d} levels at {at:?}");
    assert!(
        d >= 8.0,
        "area equals bilinear on a minified bird's-eye: {d}"
    );
    for backend in backends() {
        let got = backend.render_rig(&rig, &surface, &images, &opts(omniwarp::Interp::Area))?;
        let (d, at) = max_level_difference(&want.image, &got.image);
        println!("rig area, {}: worst {d} levels at {at:?}", backend.name());
        assert!(d <= BACKEND_MAX_LEVELS, "{}: {d} at {at:?}", backend.name());
    }
    Ok(())
}
