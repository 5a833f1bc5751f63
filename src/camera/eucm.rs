//! The extended unified camera model (basalt and Kalibr eucm).

/// An EUCM lens: rho = sqrt(beta (x^2 + y^2) + z^2), m = (x, y) / (alpha rho + (1 - alpha) z).
#[derive(Debug, Clone, PartialEq)]
pub struct Eucm {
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
    /// alpha in [0, 1].
    pub alpha: f64,
    /// beta > 0.
    pub beta: f64,
}

// PENDING(models): the f64 projection lands with the model work; until then the model is
// refused when a camera is built, so nothing below is reachable.
impl crate::camera::Lens for Eucm {
    const NAME: &'static str = "eucm";
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }
    fn check(&self) -> crate::error::Result<crate::camera::Limits> {
        Err(crate::error::Error::param(
            "camera model",
            "eucm is not supported yet",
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
