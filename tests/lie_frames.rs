//! Vehicle ↔ camera transforms and the OCamCalib ↔ OpenCV axis change.

mod common;

use glam::{DMat3, DVec3};
use omniwarp::lie::{ocam_from_opencv, opencv_from_ocam, CameraPose, SE3, SO3};
use proptest::prelude::*;

use common::lie::{check, rotation, vec3, TestResult};

/// Point round trips with coordinates up to ≈ 100 m: a few hundred ulps.
const POINT_TOL: f64 = 1e-12;
/// The axis change is built from 1/√2, so its entries are exact up to a few ulps.
const AXIS_TOL: f64 = 1e-15;

fn pose() -> impl Strategy<Value = CameraPose> {
    (rotation(), vec3(5.0)).prop_map(|(r, t)| CameraPose::from_vehicle_to_camera(SE3::new(r, t)))
}

/// A camera 1.5 m above and 2 m ahead of the vehicle origin, looking forward
/// (OpenCV axes: camera z = vehicle x, camera x = −vehicle y, camera y = −vehicle z).
fn front_camera() -> CameraPose {
    let camera_in_vehicle = DMat3::from_cols(
        DVec3::new(0.0, -1.0, 0.0), // camera x axis, in vehicle coordinates
        DVec3::new(0.0, 0.0, -1.0), // camera y axis
        DVec3::new(1.0, 0.0, 0.0),  // camera z axis (optical axis)
    );
    let rotation = SO3::from_matrix(camera_in_vehicle).expect("a proper rotation");
    CameraPose::from_camera_to_vehicle(SE3::new(rotation, DVec3::new(2.0, 0.0, 1.5)))
}

#[test]
fn ocam_opencv_axis_change() -> TestResult {
    let cv_from_ocam = opencv_from_ocam();
    // OpenCV axes are (y, x, −z) of the OCamCalib frame.
    for (ocam, cv) in [
        (DVec3::X, DVec3::Y),
        (DVec3::Y, DVec3::X),
        (DVec3::Z, -DVec3::Z),
    ] {
        let got = cv_from_ocam.act(ocam);
        check((got - cv).length() < AXIS_TOL, || {
            format!("opencv_from_ocam({ocam}): expected {cv}, got {got}")
        })?;
        let back = ocam_from_opencv().act(cv);
        check((back - ocam).length() < AXIS_TOL, || {
            format!("ocam_from_opencv({cv}): expected {ocam}, got {back}")
        })?;
    }
    let m = cv_from_ocam.matrix();
    check((m.determinant() - 1.0).abs() < AXIS_TOL, || {
        format!(
            "axis change must be a proper rotation, det = {}",
            m.determinant()
        )
    })?;
    check(
        (cv_from_ocam.to_quat().length() - 1.0).abs() < AXIS_TOL,
        || "axis-change quaternion is not unit".to_string(),
    )?;
    let round = ocam_from_opencv() * opencv_from_ocam();
    check(round.angle_to(&SO3::IDENTITY) < AXIS_TOL, || {
        "ocam_from_opencv · opencv_from_ocam should be the identity".to_string()
    })?;
    // The OCamCalib optical axis −z is the OpenCV forward axis +z.
    let forward = cv_from_ocam.act(-DVec3::Z);
    check((forward - DVec3::Z).length() < AXIS_TOL, || {
        format!("OCam optical axis −z should map to OpenCV +z, got {forward}")
    })
}

#[test]
fn front_camera_sees_points_ahead() -> TestResult {
    let cam = front_camera();
    check(
        (cam.camera_centre_in_vehicle() - DVec3::new(2.0, 0.0, 1.5)).length() < POINT_TOL,
        || {
            format!(
                "camera centre: expected (2, 0, 1.5), got {}",
                cam.camera_centre_in_vehicle()
            )
        },
    )?;
    // A point 10 m ahead of the camera and 1 m to the vehicle's left (+y).
    let p_v = DVec3::new(12.0, 1.0, 1.5);
    let p_c = cam.vehicle_point_to_camera(p_v);
    let expected = DVec3::new(-1.0, 0.0, 10.0);
    check((p_c - expected).length() < POINT_TOL, || {
        format!("vehicle {p_v} in camera: expected {expected}, got {p_c}")
    })?;
    let dir = cam.vehicle_direction_to_camera(DVec3::X);
    check((dir - DVec3::Z).length() < POINT_TOL, || {
        format!("vehicle forward in camera: expected +z, got {dir}")
    })?;
    // The same camera in OCamCalib axes looks along −z.
    let ocam = cam.with_camera_axes(ocam_from_opencv());
    let p_ocam = ocam.vehicle_point_to_camera(p_v);
    let expected_ocam = ocam_from_opencv().act(expected);
    check(
        (p_ocam - expected_ocam).length() < POINT_TOL && p_ocam.z < 0.0,
        || format!("vehicle {p_v} in OCam camera: expected {expected_ocam}, got {p_ocam}"),
    )?;
    check(
        (ocam.camera_centre_in_vehicle() - cam.camera_centre_in_vehicle()).length() < POINT_TOL,
        || "changing camera axes must not move the camera centre".to_string(),
    )
}

#[test]
fn inverse_is_not_minus_t() -> TestResult {
    let v2c = SE3::new(
        SO3::exp(DVec3::new(0.0, 0.0, 0.5)),
        DVec3::new(1.0, 2.0, 3.0),
    );
    let cam = CameraPose::from_vehicle_to_camera(v2c);
    let c2v = cam.camera_to_vehicle();
    let rt = v2c.rotation.matrix().transpose();
    check(
        (c2v.translation - (-(rt * v2c.translation))).length() < POINT_TOL,
        || {
            format!(
                "camera_to_vehicle translation: expected −Rᵀt, got {}",
                c2v.translation
            )
        },
    )?;
    check((c2v.translation + v2c.translation).length() > 0.1, || {
        "camera_to_vehicle translation must not be −t".to_string()
    })?;
    check(cam.camera_centre_in_vehicle() == c2v.translation, || {
        "camera centre should equal the camera-to-vehicle translation".to_string()
    })?;
    check(
        cam.vehicle_point_to_camera(cam.camera_centre_in_vehicle())
            .length()
            < POINT_TOL,
        || "camera centre should map to the camera origin".to_string(),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn point_round_trips(cam in pose(), p in vec3(100.0)) {
        let p_c = cam.vehicle_point_to_camera(p);
        let expected = cam.vehicle_to_camera.rotation.matrix() * p + cam.vehicle_to_camera.translation;
        prop_assert!((p_c - expected).length() < POINT_TOL,
            "P_C: expected R P_V + t = {}, got {}", expected, p_c);
        let back = cam.camera_point_to_vehicle(p_c);
        prop_assert!((back - p).length() < POINT_TOL,
            "P_V -> P_C -> P_V: expected {}, got {}", p, back);
        let via = cam.camera_to_vehicle().transform_point(p_c);
        prop_assert!((via - p).length() < POINT_TOL,
            "camera_to_vehicle() maps back to {}, expected {}", via, p);
        let d = cam.camera_direction_to_vehicle(cam.vehicle_direction_to_camera(p));
        prop_assert!((d - p).length() < POINT_TOL, "direction round trip: expected {}, got {}", p, d);
    }

    #[test]
    fn constructors_agree(cam in pose()) {
        let again = CameraPose::from_camera_to_vehicle(cam.camera_to_vehicle());
        let a = again.vehicle_to_camera();
        let b = cam.vehicle_to_camera;
        prop_assert!(a.rotation.angle_to(&b.rotation) < POINT_TOL
            && (a.translation - b.translation).length() < POINT_TOL,
            "from_camera_to_vehicle(camera_to_vehicle()): expected {:?}, got {:?}", b, a);
        let centre = cam.camera_centre_in_vehicle();
        let expected = -(b.rotation.matrix().transpose() * b.translation);
        prop_assert!((centre - expected).length() < POINT_TOL,
            "camera centre: expected −Rᵀt = {}, got {}", expected, centre);
    }

    #[test]
    fn axis_change_commutes_with_projection(cam in pose(), p in vec3(100.0)) {
        let ocam = cam.with_camera_axes(ocam_from_opencv());
        let direct = ocam.vehicle_point_to_camera(p);
        let via = ocam_from_opencv().act(cam.vehicle_point_to_camera(p));
        prop_assert!((direct - via).length() < POINT_TOL,
            "OCam pose: expected {}, got {}", via, direct);
        let back = ocam.with_camera_axes(opencv_from_ocam());
        prop_assert!((back.vehicle_point_to_camera(p) - cam.vehicle_point_to_camera(p)).length()
            < POINT_TOL, "OpenCV -> OCam -> OpenCV pose changed the projection");
    }
}
