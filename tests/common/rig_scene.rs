//! The synthetic rig: 4 fisheye cameras around a vehicle, ~1 m high and tilted down, and two
//! analytic scenes (a textured ground plane in metres, a texture painted on a sphere), with
//! camera images rendered through the exact model (cam2world per sub-pixel, box-filtered).
//! Shared by tests/rig.rs and examples/make_synthetic_rig.rs (which writes
//! assets/synthetic_rig/). Camera axes are built here from look directions, independently of
//! the library's Euler and axis conventions, so the tests check those too.
#![allow(dead_code)]

use glam::{DMat3, DVec3};
use omniwarp::image::quantize;
use omniwarp::lie::CameraPose;
use omniwarp::Camera;
use omniwarp::{ImageBuf, OcamModel, PixelFormat, RigCamera, SE3, SO3};

/// The bundled 185° lens scaled to this fraction (1600 px -> 400 px).
pub const LENS_SCALE: f64 = 0.25;

/// The image circle of the bundled lens (degrees off axis) that the rig cameras contribute.
pub const MAX_OFF_AXIS_DEG: f64 = 92.0;

/// Sub-pixels per side when rendering a camera pixel or an output pixel (box filter).
pub const SUPERSAMPLE: u32 = 4;

/// The rig cameras' lens: the bundled calibration scaled by [`LENS_SCALE`].
pub fn lens() -> OcamModel {
    let m = omniwarp::assets::sample_model();
    let side = |v: u32| (f64::from(v) * LENS_SCALE).round() as u32;
    m.scaled(LENS_SCALE, side(m.width), side(m.height))
        .expect("the scaled sample is valid")
}

/// One camera: name, centre in the vehicle frame (metres), yaw (left of forward) and pitch
/// (down), degrees.
pub struct CameraSpec {
    pub name: &'static str,
    pub centre: DVec3,
    pub yaw_deg: f64,
    pub pitch_deg: f64,
}

/// Front, left, rear, right: a 4.6 m x 2 m vehicle, cameras 0.9-1.1 m high.
pub const CAMERAS: [CameraSpec; 4] = [
    CameraSpec {
        name: "front",
        centre: DVec3::new(2.3, 0.0, 0.9),
        yaw_deg: 0.0,
        pitch_deg: 35.0,
    },
    CameraSpec {
        name: "left",
        centre: DVec3::new(0.2, 1.0, 1.1),
        yaw_deg: 90.0,
        pitch_deg: 55.0,
    },
    CameraSpec {
        name: "rear",
        centre: DVec3::new(-2.3, 0.0, 1.0),
        yaw_deg: 180.0,
        pitch_deg: 35.0,
    },
    CameraSpec {
        name: "right",
        centre: DVec3::new(0.2, -1.0, 1.1),
        yaw_deg: -90.0,
        pitch_deg: 55.0,
    },
];

impl CameraSpec {
    /// (forward, left, up) of the camera in the vehicle frame, from its look direction.
    pub fn flu_axes(&self) -> (DVec3, DVec3, DVec3) {
        let (y, p) = (self.yaw_deg.to_radians(), self.pitch_deg.to_radians());
        let f = DVec3::new(y.cos() * p.cos(), y.sin() * p.cos(), -p.sin());
        let l = DVec3::new(-y.sin(), y.cos(), 0.0);
        (f, l, f.cross(l))
    }

    /// Camera (OCamCalib axes: x down, y right, z backward) -> vehicle rotation, as columns.
    pub fn ocam_to_vehicle(&self) -> DMat3 {
        let (f, l, u) = self.flu_axes();
        DMat3::from_cols(-u, -l, -f)
    }

    /// Camera (OpenCV axes: x right, y down, z forward) -> vehicle rotation, as columns.
    pub fn opencv_to_vehicle(&self) -> DMat3 {
        let (f, l, u) = self.flu_axes();
        DMat3::from_cols(-l, -u, f)
    }

    /// The camera's pose.
    pub fn pose(&self) -> CameraPose {
        let r = SO3::from_matrix(self.ocam_to_vehicle()).expect("orthonormal axes");
        CameraPose::from_camera_to_vehicle(SE3::new(r, self.centre))
    }
}

/// The rig's cameras with the lens, limited to its image circle.
pub fn rig_cameras(model: &OcamModel) -> Vec<RigCamera> {
    CAMERAS
        .iter()
        .map(|c| {
            let mut cam =
                RigCamera::new(c.name, Camera::from(model.clone()), c.pose()).expect("valid lens");
            cam.max_off_axis = MAX_OFF_AXIS_DEG.to_radians();
            cam
        })
        .collect()
}

fn soft_step(x: f64, width: f64) -> f64 {
    let t = (x / width + 0.5).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The ground texture at (x, y) metres, 0..255 per channel: smooth waves (periods 1.6-4 m),
/// a checkerboard of 1 m squares and 25 cm stripes every 2.5 m, with edges 8 cm wide.
pub fn ground_texture(x: f64, y: f64) -> [f64; 3] {
    let tau = std::f64::consts::TAU;
    let edge = 0.08;
    // Checkerboard: product of two soft square waves in [-1, 1] of period 2 m.
    let sq = |v: f64| {
        let f = v / 2.0 - (v / 2.0).floor(); // position in the period, 0..1
        2.0 * (soft_step((f - 0.25) * 2.0, edge) - soft_step((f - 0.75) * 2.0, edge)) - 1.0
    };
    let checker = sq(x) * sq(y);
    let stripe_pos = (x / 2.5 - (x / 2.5).round()) * 2.5; // distance to the nearest stripe
    let stripe = soft_step(0.125 - stripe_pos.abs(), edge);
    let w1 = (tau * x / 4.0 + 0.3).sin() * (tau * y / 3.0).cos();
    let w2 = (tau * (0.6 * x + 0.8 * y) / 1.6 + 1.0).sin();
    [
        128.0 + 45.0 * checker + 30.0 * w1 + 40.0 * stripe,
        128.0 + 30.0 * checker + 40.0 * w2 + 40.0 * stripe,
        128.0 - 35.0 * checker + 35.0 * w1 * w2 + 40.0 * stripe,
    ]
}

/// What a ray sees in the ground scene: the texture where it meets the plane z = `z0`, else a
/// sky gradient.
pub fn ground_scene(z0: f64) -> impl Fn(DVec3, DVec3) -> [f64; 3] {
    move |origin: DVec3, dir: DVec3| {
        if dir.z < -1e-9 {
            let s = (z0 - origin.z) / dir.z;
            if s > 0.0 {
                let p = origin + s * dir;
                return ground_texture(p.x, p.y);
            }
        }
        let up = dir.normalize().z.max(0.0);
        [120.0 + 100.0 * up, 160.0 + 60.0 * up, 230.0]
    }
}

/// A texture on the unit sphere of directions (0..255): waves of the direction with periods
/// 8-45° and soft-edged bands every 30° of azimuth.
pub fn sphere_texture(d: DVec3) -> [f64; 3] {
    let d = d.normalize();
    let wave = |a: f64, b: f64, c: f64, phase: f64| (a * d.x + b * d.y + c * d.z + phase).sin();
    let az = d.y.atan2(d.x).to_degrees();
    let band_pos = (az / 30.0 - (az / 30.0).round()) * 30.0;
    let band = soft_step(3.0 - band_pos.abs(), 2.0);
    [
        128.0
            + 40.0 * wave(8.0, 3.0, -2.0, 0.3)
            + 30.0 * wave(-14.0, 20.0, 10.0, 1.1)
            + 30.0 * band,
        128.0 + 45.0 * wave(4.0, -10.0, 6.0, 2.0) + 25.0 * band,
        128.0 + 40.0 * wave(-9.0, 7.0, 11.0, 0.1) - 30.0 * band,
    ]
}

/// What a ray from inside the sphere (`centre`, `radius`) sees: the sphere texture at the
/// direction from the centre of the point where it leaves the sphere.
pub fn sphere_scene(centre: DVec3, radius: f64) -> impl Fn(DVec3, DVec3) -> [f64; 3] {
    move |origin: DVec3, dir: DVec3| {
        let d = dir.normalize();
        let o = origin - centre;
        // |o + s d| = radius, the positive root.
        let b = o.dot(d);
        let c = o.length_squared() - radius * radius;
        let s = -b + (b * b - c).max(0.0).sqrt();
        sphere_texture(o + s * d)
    }
}

/// What a ray from inside the vertical cylinder (`centre`, `radius`) sees: the sphere
/// texture at the direction from the centre of the point where it meets the cylinder.
pub fn cylinder_scene(centre: DVec3, radius: f64) -> impl Fn(DVec3, DVec3) -> [f64; 3] {
    move |origin: DVec3, dir: DVec3| {
        let o = origin - centre;
        // |o.xy + s d.xy| = radius, the positive root.
        let (a, b) = (dir.x * dir.x + dir.y * dir.y, o.x * dir.x + o.y * dir.y);
        let c = o.x * o.x + o.y * o.y - radius * radius;
        let s = (-b + (b * b - a * c).max(0.0).sqrt()) / a.max(1e-300);
        sphere_texture(o + s * dir)
    }
}

/// Writes `v` (0..255 floats) into pixel (x, y) of an RGB8 image.
fn put(img: &mut ImageBuf, x: u32, y: u32, v: [f64; 3]) {
    for (c, v) in v.into_iter().enumerate() {
        img.set(x, y, c as u32, quantize(img.format, v));
    }
}

/// The image `camera` takes of `scene` (ray origin, direction in the vehicle frame -> RGB),
/// through the exact model: the mean of [`SUPERSAMPLE`]² cam2world rays per pixel.
pub fn render_camera(camera: &RigCamera, scene: &dyn Fn(DVec3, DVec3) -> [f64; 3]) -> ImageBuf {
    let m = &camera.model;
    let mut img = ImageBuf::new(m.width(), m.height(), PixelFormat::Rgb8).expect("valid size");
    let origin = camera.pose.camera_centre_in_vehicle();
    let n = SUPERSAMPLE;
    for row in 0..m.height() {
        for col in 0..m.width() {
            let mut acc = [0.0; 3];
            for sy in 0..n {
                for sx in 0..n {
                    let r = f64::from(row) - 0.5 + (f64::from(sy) + 0.5) / f64::from(n);
                    let c = f64::from(col) - 0.5 + (f64::from(sx) + 0.5) / f64::from(n);
                    let dir = camera.pose.camera_direction_to_vehicle(
                        m.cam2world(r, c)
                            .expect("an OCamCalib lens has a ray for every pixel"),
                    );
                    for (a, v) in acc.iter_mut().zip(scene(origin, dir)) {
                        *a += v;
                    }
                }
            }
            put(&mut img, col, row, acc.map(|a| a / f64::from(n * n)));
        }
    }
    img
}

/// The ground texture seen straight from above over `x` x `y` metres in `width` x `height`
/// pixels (row 0 at x_max, column 0 at y_max, each pixel the mean over its footprint): the
/// bird's-eye ground truth, written from the documented layout, not the library's code.
pub fn render_ground_truth(x: [f64; 2], y: [f64; 2], width: u32, height: u32) -> ImageBuf {
    let mut img = ImageBuf::new(width, height, PixelFormat::Rgb8).expect("valid size");
    let (dx, dy) = (
        (x[1] - x[0]) / f64::from(height),
        (y[1] - y[0]) / f64::from(width),
    );
    let n = SUPERSAMPLE;
    for row in 0..height {
        for col in 0..width {
            let mut acc = [0.0; 3];
            for sy in 0..n {
                for sx in 0..n {
                    let px = x[1] - (f64::from(row) + (f64::from(sy) + 0.5) / f64::from(n)) * dx;
                    let py = y[1] - (f64::from(col) + (f64::from(sx) + 0.5) / f64::from(n)) * dy;
                    for (a, v) in acc.iter_mut().zip(ground_texture(px, py)) {
                        *a += v;
                    }
                }
            }
            put(&mut img, col, row, acc.map(|a| a / f64::from(n * n)));
        }
    }
    img
}

/// An image of `texture` over the directions `dir(row, col)` (continuous pixel-area
/// coordinates: pixel (i, j) spans [i, i + 1) x [j, j + 1)), each pixel the mean over its
/// footprint: a surround ground truth, from the documented layout.
pub fn render_directions(
    width: u32,
    height: u32,
    dir: impl Fn(f64, f64) -> DVec3,
    texture: impl Fn(DVec3) -> [f64; 3],
) -> ImageBuf {
    let mut img = ImageBuf::new(width, height, PixelFormat::Rgb8).expect("valid size");
    let n = SUPERSAMPLE;
    for row in 0..height {
        for col in 0..width {
            let mut acc = [0.0; 3];
            for sy in 0..n {
                for sx in 0..n {
                    let r = f64::from(row) + (f64::from(sy) + 0.5) / f64::from(n);
                    let c = f64::from(col) + (f64::from(sx) + 0.5) / f64::from(n);
                    for (a, v) in acc.iter_mut().zip(texture(dir(r, c))) {
                        *a += v;
                    }
                }
            }
            put(&mut img, col, row, acc.map(|a| a / f64::from(n * n)));
        }
    }
    img
}
