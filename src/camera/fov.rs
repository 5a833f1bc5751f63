//! The FOV (Devernay-Faugeras, "ATAN") model in basalt's atan2 form (also Kalibr pinhole-fov, COLMAP FOV).

/// A FOV lens: r = |(x, y)|, m = (x, y) atan2(2 tan(w/2) r, z) / (r w).
#[derive(Debug, Clone, PartialEq)]
pub struct Fov {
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
    /// w (COLMAP's omega), radians.
    pub w: f64,
}

// PENDING(models): the f64 projection lands with the model work; until then the model is
// refused when a camera is built, so nothing below is reachable.
impl crate::camera::Lens for Fov {
    const NAME: &'static str = "fov";
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }
    fn check(&self) -> crate::error::Result<crate::camera::Limits> {
        Err(crate::error::Error::param(
            "camera model",
            "fov is not supported yet",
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
