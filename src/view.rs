//! Output views as data: what ray every output pixel looks along. One LUT kernel and one fused
//! kernel evaluate every view; a new view kind adds a case, not a kernel.

use glam::{DVec2, DVec3};

use crate::camera::Pinhole;
use crate::error::{Error, Result};
use crate::image::check_size;
use crate::lie::SO3;

/// How a ray becomes a fisheye pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Projection {
    /// The toolbox's inverse polynomial `world2cam` (OCamCalib-compatible).
    #[default]
    Invpol,
    /// The exact inverse of `cam2world` (on the GPU: Newton steps from the invpol guess).
    Exact,
}

/// The kind of output view and its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ViewKind {
    /// OCamCalib's perspective view: output pixel (i, j) looks along
    /// M = (i - H/2, j - W/2, -W/sf) in the fisheye frame (focal length W/sf for both axes,
    /// principal point exactly (H/2, W/2)), as the toolbox's
    /// `create_perspecive_undistortion_LUT`.
    PerspectiveSf {
        /// The toolbox's zoom factor: larger sf, wider view.
        sf: f64,
    },
    /// A virtual pinhole camera with any K (OpenCV axes: x right, y down, z forward).
    Pinhole(Pinhole),
}

/// An output view: kind, size and the virtual camera's orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// What each output pixel looks at.
    pub kind: ViewKind,
    /// Output width in pixels.
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
    /// Rotation from the virtual camera's frame to the fisheye camera frame (both with
    /// OCamCalib axes: x down, y right, -z forward). Identity looks along the fisheye's axis.
    pub rotation: SO3,
}

impl View {
    /// The OCamCalib-compatible perspective view with zoom factor `sf`.
    pub fn perspective_sf(sf: f64, width: u32, height: u32) -> Result<Self> {
        if !(sf.is_finite() && sf > 0.0) {
            return Err(Error::param("sf", format!("{sf} (must be > 0)")));
        }
        check_size("output size", width, height)?;
        Ok(View {
            kind: ViewKind::PerspectiveSf { sf },
            width,
            height,
            rotation: SO3::identity(),
        })
    }

    /// A virtual pinhole view.
    pub fn pinhole(k: Pinhole, width: u32, height: u32) -> Result<Self> {
        check_size("output size", width, height)?;
        Ok(View {
            kind: ViewKind::Pinhole(k),
            width,
            height,
            rotation: SO3::identity(),
        })
    }

    /// The same view with the virtual camera rotated (virtual frame -> fisheye frame).
    pub fn rotated(self, rotation: SO3) -> Self {
        View { rotation, ..self }
    }

    /// The pinhole intrinsics equivalent to this view (OpenCV axes), when it is a perspective.
    pub fn pinhole_intrinsics(&self) -> Pinhole {
        match self.kind {
            ViewKind::PerspectiveSf { sf } => {
                let f = self.width as f64 / sf;
                Pinhole {
                    fx: f,
                    fy: f,
                    cx: self.width as f64 / 2.0,
                    cy: self.height as f64 / 2.0,
                    skew: 0.0,
                }
            }
            ViewKind::Pinhole(k) => k,
        }
    }

    /// The ray (any scale) of output pixel (row, col) in the fisheye camera frame, f64.
    pub fn ray(&self, row: f64, col: f64) -> DVec3 {
        let local = match self.kind {
            // Exactly the toolbox's M (in double here; the toolbox uses float).
            ViewKind::PerspectiveSf { sf } => {
                let (w, h) = (self.width as f64, self.height as f64);
                DVec3::new(row - h / 2.0, col - w / 2.0, -w / sf)
            }
            ViewKind::Pinhole(k) => {
                let cv = k.unproject(DVec2::new(col, row));
                DVec3::new(cv.y, cv.x, -cv.z)
            }
        };
        self.rotation.act(local)
    }
}
