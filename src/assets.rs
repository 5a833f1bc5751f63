//! The bundled sample, compiled into the library: a real 185° fisheye calibration and a photo
//! taken with it (matsuren/ocamcalib_undistort, MIT licence; see `assets/matsuren_0/SOURCE.md`).

/// `calib_results.txt` of the sample camera (1600 x 1600, 185°).
pub const SAMPLE_CALIB: &str = include_str!("../assets/matsuren_0/calib_results.txt");

/// A JPEG photo taken with the sample camera.
pub const SAMPLE_IMAGE_JPEG: &[u8] = include_bytes!("../assets/matsuren_0/image.jpg");

/// The sample's licence and origin notice.
pub const SAMPLE_NOTICE: &str = include_str!("../assets/matsuren_0/SOURCE.md");

/// The sample calibration, parsed.
pub fn sample_model() -> crate::OcamModel {
    crate::io::ocamcalib::parse_str(SAMPLE_CALIB, "<bundled sample>")
        .expect("the bundled calibration is valid (checked by tests)")
}

/// The bundled calibration as a [`Camera`](crate::Camera).
pub fn sample_camera() -> crate::Camera {
    crate::Camera::from(sample_model())
}
