//! A fisheye on a vehicle: a point in the vehicle frame -> camera frame -> pixel, and back.
//!
//! `cargo run --release --example vehicle_frames` prints each step and checks the round trip.
//! Vehicle frame ISO 8855: x forward, y left, z up (metres, origin on the ground under the rear
//! axle). The camera is the bundled 185° fisheye, 3.8 m ahead and 0.6 m up, looking forward and
//! tilted 15° down; its mounting is given in OpenCV camera axes (x right, y down, z forward),
//! as calibration tools usually report it, and converted to OCamCalib axes (x down, y right,
//! optical axis -z) for the lens model.

use glam::{DMat3, DVec3};
use omniwarp::lie::{ocam_from_opencv, CameraPose};
use omniwarp::{SE3, SO3};

/// Round trips agree to this many metres (f64 through a few rotations and the exact inverse of
/// the lens, ~1e-12 px: far below).
const TOLERANCE_M: f64 = 1e-9;

/// A point or direction to 4 decimals.
fn show(p: DVec3) -> String {
    format!("({:.4}, {:.4}, {:.4})", p.x, p.y, p.z)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = omniwarp::assets::sample_model();

    // Camera -> vehicle: the columns are the OpenCV camera axes written in vehicle coordinates
    // (right = -y, down = -z, forward = +x), then a 15° downward tilt about the camera's x axis.
    let level = SO3::from_matrix(DMat3::from_cols(-DVec3::Y, -DVec3::Z, DVec3::X))?;
    let tilt = SO3::from_axis_angle(DVec3::X, -15f64.to_radians());
    let centre = DVec3::new(3.8, 0.0, 0.6);
    let opencv = CameraPose::from_camera_to_vehicle(SE3::new(level * tilt, centre));
    let ocam = opencv.with_camera_axes(ocam_from_opencv());
    println!(
        "camera centre in the vehicle {} m",
        show(ocam.camera_centre_in_vehicle())
    );

    // A traffic cone on the ground, 10 m ahead of the axle and 2.5 m to the left.
    let p_vehicle = DVec3::new(10.0, 2.5, 0.0);
    let p_opencv = opencv.vehicle_point_to_camera(p_vehicle);
    let p_ocam = ocam.vehicle_point_to_camera(p_vehicle);
    println!("cone in the vehicle frame   {} m", show(p_vehicle));
    println!("  -> OpenCV camera frame    {} m", show(p_opencv));
    println!("  -> OCamCalib camera frame {} m", show(p_ocam));
    assert!(ocam_from_opencv().act(p_opencv).distance(p_ocam) < TOLERANCE_M);
    assert!(ocam.camera_point_to_vehicle(p_ocam).distance(p_vehicle) < TOLERANCE_M);

    let px = model
        .world2cam_exact(p_ocam)
        .ok_or("the lens does not see the cone")?;
    println!(
        "  -> pixel                  row {:.3}, col {:.3}",
        px.x, px.y
    );

    // Back: the pixel's ray, from the camera centre, meets the ground (z = 0) at the cone.
    let ray = ocam.camera_direction_to_vehicle(model.cam2world(px.x, px.y));
    let origin = ocam.camera_centre_in_vehicle();
    let back = origin + ray * (-origin.z / ray.z);
    println!("pixel -> ray in the vehicle {}", show(ray));
    println!("  -> meets the ground at    {} m", show(back));
    let err = back.distance(p_vehicle);
    assert!(err < TOLERANCE_M, "round trip off by {err:e} m");
    println!("round trip error {err:.1e} m");
    Ok(())
}
