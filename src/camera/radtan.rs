//! OpenCV's pinhole radial-tangential model with 4, 5, 8, 12 or 14 coefficients (also Kalibr pinhole-radtan, ROS plumb_bob/rational_polynomial, COLMAP PINHOLE/OPENCV/FULL_OPENCV ...).

/// An OpenCV pinhole lens with distortion k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [taux tauy]]]] and skew from K.
#[derive(Debug, Clone, PartialEq)]
pub struct Radtan {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length along u (pixels).
    pub fx: f64,
    /// Focal length along v (pixels).
    pub fy: f64,
    /// Principal point u (column, 0-based, integer = pixel centre).
    pub cx: f64,
    /// Principal point v (row, 0-based).
    pub cy: f64,
    /// Skew K(0,1): u = fx x'' + skew y'' + cx (OpenCV's projectPoints ignores it; kept for K files that have it).
    pub skew: f64,
    /// The distortion vector in OpenCV's order; 4, 5, 8, 12 or 14 values.
    pub dist: Vec<f64>,
}

// PENDING(models): the f64 projection lands with the model work; until then the model is
// refused when a camera is built, so nothing below is reachable.
impl crate::camera::Lens for Radtan {
    const NAME: &'static str = "radtan";
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }
    fn check(&self) -> crate::error::Result<crate::camera::Limits> {
        Err(crate::error::Error::param(
            "camera model",
            "radtan is not supported yet",
        ))
    }
    fn project(&self, _: &crate::camera::Limits, _: glam::DVec3) -> Option<glam::DVec2> {
        None
    }
    fn unproject(&self, _: &crate::camera::Limits, _: glam::DVec2) -> Option<glam::DVec3> {
        None
    }
    fn params(&self) -> Vec<(&'static str, f64)> {
        vec![
            ("fx", self.fx),
            ("fy", self.fy),
            ("cx", self.cx),
            ("cy", self.cy),
        ]
    }
    fn principal_point(&self) -> glam::DVec2 {
        glam::DVec2::new(self.cx, self.cy)
    }
    fn scaled(&self, _: f64, _: u32, _: u32) -> Self {
        self.clone()
    }
}
