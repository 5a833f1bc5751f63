//! Vehicle ↔ camera frame helpers and the fixed OCamCalib ↔ OpenCV axis change.
//!
//! Convention: a point P_V in the vehicle frame maps to the camera frame by the
//! vehicle-to-camera motion, P_C = R P_V + t. Its inverse is (Rᵀ, −Rᵀ t), never (Rᵀ, −t).
//!
//! Camera axes: the OCamCalib frame has x along image rows (down), y along columns
//! (right) and the optical axis along −z; the OpenCV frame has x right, y down and z
//! forward. So the OpenCV axes are (y, x, −z) of the OCamCalib frame, a proper
//! rotation (det +1) by π about (1, 1, 0)/√2, which is its own inverse.

use std::f64::consts::FRAC_1_SQRT_2;

use glam::{DQuat, DVec3};

use super::{SE3, SO3};

/// The rotation p_ocam = R p_opencv taking OpenCV camera coordinates to OCamCalib ones.
pub const fn ocam_from_opencv() -> SO3 {
    // Rotation by π about (1, 1, 0)/√2: quaternion (sin(π/2)·axis, cos(π/2)) = (1/√2, 1/√2, 0, 0).
    SO3::from_unit_quat_unchecked(DQuat::from_xyzw(FRAC_1_SQRT_2, FRAC_1_SQRT_2, 0.0, 0.0))
}

/// The rotation p_opencv = R p_ocam taking OCamCalib camera coordinates to OpenCV ones
/// (equal to [`ocam_from_opencv`], an involution).
pub const fn opencv_from_ocam() -> SO3 {
    ocam_from_opencv()
}

/// Extrinsics of one camera: the motion taking vehicle coordinates to camera coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CameraPose {
    /// P_C = R P_V + t.
    pub vehicle_to_camera: SE3,
}

impl CameraPose {
    /// Pose from the vehicle-to-camera motion (P_C = R P_V + t).
    pub const fn from_vehicle_to_camera(vehicle_to_camera: SE3) -> CameraPose {
        CameraPose { vehicle_to_camera }
    }

    /// Pose from the camera-to-vehicle motion (P_V = R P_C + t, i.e. camera orientation and centre in the vehicle).
    pub fn from_camera_to_vehicle(camera_to_vehicle: SE3) -> CameraPose {
        CameraPose {
            vehicle_to_camera: camera_to_vehicle.inverse(),
        }
    }

    /// The vehicle-to-camera motion.
    pub fn vehicle_to_camera(&self) -> SE3 {
        self.vehicle_to_camera
    }

    /// The camera-to-vehicle motion (Rᵀ, −Rᵀ t).
    pub fn camera_to_vehicle(&self) -> SE3 {
        self.vehicle_to_camera.inverse()
    }

    /// Maps a point from vehicle to camera coordinates: R P_V + t.
    pub fn vehicle_point_to_camera(&self, p_vehicle: DVec3) -> DVec3 {
        self.vehicle_to_camera.transform_point(p_vehicle)
    }

    /// Maps a point from camera to vehicle coordinates: Rᵀ (P_C − t).
    pub fn camera_point_to_vehicle(&self, p_camera: DVec3) -> DVec3 {
        self.vehicle_to_camera
            .rotation
            .inverse()
            .act(p_camera - self.vehicle_to_camera.translation)
    }

    /// Maps a direction from vehicle to camera coordinates (rotation only): R d.
    pub fn vehicle_direction_to_camera(&self, d_vehicle: DVec3) -> DVec3 {
        self.vehicle_to_camera.transform_vector(d_vehicle)
    }

    /// Maps a direction from camera to vehicle coordinates (rotation only): Rᵀ d.
    pub fn camera_direction_to_vehicle(&self, d_camera: DVec3) -> DVec3 {
        self.vehicle_to_camera.rotation.inverse().act(d_camera)
    }

    /// The camera's optical centre in vehicle coordinates: −Rᵀ t.
    pub fn camera_centre_in_vehicle(&self) -> DVec3 {
        -self
            .vehicle_to_camera
            .rotation
            .inverse()
            .act(self.vehicle_to_camera.translation)
    }

    /// Re-expresses the camera frame in other axes: `new_from_old` maps old camera
    /// coordinates to new ones (e.g. [`ocam_from_opencv`] turns an OpenCV pose into an OCamCalib one).
    pub fn with_camera_axes(&self, new_from_old: SO3) -> CameraPose {
        CameraPose {
            vehicle_to_camera: SE3::new(new_from_old, DVec3::ZERO) * self.vehicle_to_camera,
        }
    }
}
