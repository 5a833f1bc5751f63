//! Output views as data: what every output pixel looks at. One LUT kernel and one fused kernel
//! evaluate every view; a new view kind adds a case, not a kernel.
//!
//! Ray-based views (perspective, cylindrical, equirectangular) build the ray of an output pixel
//! in the virtual camera's OpenCV axes (x right, y down, z forward), turn it into OCamCalib axes
//! ((x, y, z)_ocam = (y, x, -z)_cv) and rotate it by [`View::rotation`] into the fisheye frame.
//! The panoramic view is the toolbox's polar unwrap around the distortion centre (no ray).
//! The camera view is what another calibrated camera (any model) would see: its own
//! `cam2world` gives the ray of each output pixel, in library axes, before the rotation.

pub mod fit;
pub mod inverse;
pub mod path;
pub mod query;
pub mod spec;

use std::sync::Arc;

use glam::{DMat3, DVec2, DVec3};

use crate::camera::{ocam_to_cv, Camera, Pinhole, Projector};
use crate::error::{Error, Result};
use crate::image::check_size;
use crate::lie::SO3;

pub use inverse::{inverse_lut, inverse_map};
pub use spec::{view_json, FitMode, NamedView, ViewName, ViewSpec, CUBE_FACES};

pub use crate::camera::Projection;

/// The kind of output view and its parameters (angles in radians).
///
/// Not `Copy`: the camera view holds its target camera (behind an [`Arc`], so cloning a view
/// stays cheap).
#[derive(Debug, Clone, PartialEq)]
pub enum ViewKind {
    /// OCamCalib's perspective view: output pixel (i, j) looks along
    /// M = (i - H/2, j - W/2, -W/sf) in the fisheye frame (focal length W/sf for both axes,
    /// principal point exactly (H/2, W/2)), as the toolbox's
    /// `create_perspecive_undistortion_LUT`.
    PerspectiveSf {
        /// The toolbox's zoom factor: larger sf, wider view.
        sf: f64,
    },
    /// A virtual pinhole camera with any K.
    Pinhole(Pinhole),
    /// A cylinder around the virtual camera's vertical (y) axis: column j is the azimuth
    /// (j - cx) / fx, row i the height (i - cy) / fy on a unit-radius cylinder.
    Cylindrical {
        /// Pixels per radian of azimuth.
        fx: f64,
        /// Pixels per unit of height (at unit radius).
        fy: f64,
        /// Column of azimuth 0.
        cx: f64,
        /// Row of height 0.
        cy: f64,
    },
    /// Longitude / latitude: column j spans [lon_min, lon_max], row i [lat_max, lat_min] (row 0
    /// at the top), pixel centres at (j + 0.5) and (i + 0.5) of the window. Longitude 0,
    /// latitude 0 is the virtual camera's forward axis; latitude > 0 is up. The full sphere
    /// (-180..180 x -90..90 degrees) is allowed.
    Equirect {
        /// Left edge longitude.
        lon_min: f64,
        /// Right edge longitude.
        lon_max: f64,
        /// Bottom edge latitude.
        lat_min: f64,
        /// Top edge latitude.
        lat_max: f64,
    },
    /// The toolbox's panoramic unwrap (`create_panoramic_undistortion_LUT`) for catadioptric
    /// cameras: theta = -j / W 2 pi, rho = rmax - (rmax - rmin) / H i,
    /// mapx = yc + rho sin(theta), mapy = xc + rho cos(theta). Row 0 is the outer radius.
    Panoramic {
        /// Inner radius (pixels), at the last row.
        rmin: f64,
        /// Outer radius (pixels), at row 0.
        rmax: f64,
    },
    /// What the target camera (any model) would see: output pixel (row, col) looks along the
    /// target's `cam2world(row, col)` (library axes), turned by [`View::rotation`]; a pixel
    /// the target cannot unproject has no source. The view's size is the target's.
    Camera(Arc<Camera>),
}

/// An output view: kind, size and the virtual camera's orientation.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// What each output pixel looks at.
    pub kind: ViewKind,
    /// Output width in pixels.
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
    /// Rotation from the virtual camera's frame to the fisheye camera frame (both with
    /// OCamCalib axes: x down, y right, -z forward). Identity looks along the fisheye's axis.
    /// Not used by the panoramic view.
    pub rotation: SO3,
}

/// The rotation taking forward-left-up axes (x forward, y left, z up) to OCamCalib camera axes
/// (forward = -z, left = -y, up = -x).
pub fn ocam_from_flu() -> SO3 {
    let m = DMat3::from_cols(
        DVec3::new(0.0, 0.0, -1.0),
        DVec3::new(0.0, -1.0, 0.0),
        DVec3::new(-1.0, 0.0, 0.0),
    );
    SO3::from_matrix(m).expect("a constant proper rotation")
}

/// The virtual camera's orientation from yaw, pitch, roll (radians) in the forward-left-up
/// convention of ROS / aerospace: R = Rz(yaw) Ry(pitch) Rx(roll), so yaw > 0 turns left,
/// pitch > 0 looks down, roll > 0 rolls right; as a [`View::rotation`].
pub fn rotation_from_ypr(yaw: f64, pitch: f64, roll: f64) -> SO3 {
    conjugate_flu(SO3::from_euler_zyx(yaw, pitch, roll))
}

/// The virtual camera's orientation from a rotation vector (axis times angle, radians) in
/// forward-left-up axes; as a [`View::rotation`].
pub fn rotation_from_rotvec(v: DVec3) -> SO3 {
    conjugate_flu(SO3::exp(v))
}

fn conjugate_flu(r: SO3) -> SO3 {
    let m = ocam_from_flu();
    m * r * m.inverse()
}

fn positive(what: &'static str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Error::param(what, format!("{v} (must be > 0)")))
    }
}

impl View {
    fn new(kind: ViewKind, width: u32, height: u32) -> Result<Self> {
        check_size("output size", width, height)?;
        Ok(View {
            kind,
            width,
            height,
            rotation: SO3::identity(),
        })
    }

    /// The OCamCalib-compatible perspective view with zoom factor `sf`.
    pub fn perspective_sf(sf: f64, width: u32, height: u32) -> Result<Self> {
        positive("sf", sf)?;
        Self::new(ViewKind::PerspectiveSf { sf }, width, height)
    }

    /// A virtual pinhole view.
    pub fn pinhole(k: Pinhole, width: u32, height: u32) -> Result<Self> {
        Self::new(ViewKind::Pinhole(k.validated()?), width, height)
    }

    /// A cylindrical view with the given horizontal field of view (radians, up to 2 pi) and a
    /// vertical field of view (radians, < pi) or, if `None`, square pixels on the cylinder.
    pub fn cylindrical(hfov: f64, vfov: Option<f64>, width: u32, height: u32) -> Result<Self> {
        check_size("output size", width, height)?;
        let hfov = positive("horizontal field of view", hfov)?;
        if hfov > std::f64::consts::TAU {
            return Err(Error::param("horizontal field of view", "at most 360°"));
        }
        let fx = width as f64 / hfov;
        let fy = match vfov {
            Some(v) if v > 0.0 && v < std::f64::consts::PI => {
                (height as f64 / 2.0) / (v / 2.0).tan()
            }
            Some(v) => {
                return Err(Error::param(
                    "vertical field of view",
                    format!("{:.3}° (a cylinder needs 0° < vfov < 180°)", v.to_degrees()),
                ))
            }
            None => fx,
        };
        Self::new(
            ViewKind::Cylindrical {
                fx,
                fy,
                cx: (width as f64 - 1.0) / 2.0,
                cy: (height as f64 - 1.0) / 2.0,
            },
            width,
            height,
        )
    }

    /// An equirectangular window (radians); [`full_sphere`](Self::full_sphere) is the whole.
    pub fn equirect(
        (lon_min, lon_max): (f64, f64),
        (lat_min, lat_max): (f64, f64),
        width: u32,
        height: u32,
    ) -> Result<Self> {
        let pi = std::f64::consts::PI;
        let ok = lon_min < lon_max
            && lat_min < lat_max
            && lon_max - lon_min <= 2.0 * pi + 1e-12
            && lat_min >= -pi / 2.0 - 1e-12
            && lat_max <= pi / 2.0 + 1e-12;
        if !ok
            || ![lon_min, lon_max, lat_min, lat_max]
                .iter()
                .all(|v| v.is_finite())
        {
            return Err(Error::param(
                "equirect window",
                format!(
                    "longitude {:.3}..{:.3}°, latitude {:.3}..{:.3}°: needs min < max, at most 360° \
                     of longitude and latitudes within -90..90°",
                    lon_min.to_degrees(),
                    lon_max.to_degrees(),
                    lat_min.to_degrees(),
                    lat_max.to_degrees()
                ),
            ));
        }
        Self::new(
            ViewKind::Equirect {
                lon_min,
                lon_max,
                lat_min,
                lat_max,
            },
            width,
            height,
        )
    }

    /// Checks what the constructors check, for a view built or changed by hand: the size, the
    /// kind's parameters (finite, focal lengths and sf > 0, pinhole fields of view < 180°,
    /// equirect and panoramic windows) and a finite rotation. Every engine calls it before any
    /// work, so a NaN or zero parameter is an error, never a black or mirrored image.
    pub fn validate(&self) -> Result<()> {
        check_size("output size", self.width, self.height)?;
        let m = self.rotation.matrix();
        let finite = m.to_cols_array().iter().all(|v| v.is_finite());
        let orthonormal = (m * m.transpose() - glam::DMat3::IDENTITY)
            .to_cols_array()
            .iter()
            .all(|v| v.abs() < 1e-6);
        if !(finite && orthonormal) {
            return Err(Error::param(
                "view rotation",
                "not a finite rotation (NaN or infinite angles?)",
            ));
        }
        match self.kind {
            ViewKind::PerspectiveSf { sf } => positive("sf", sf).map(|_| ()),
            ViewKind::Pinhole(k) => k.validated().map(|_| ()),
            ViewKind::Camera(ref c) => {
                if (c.width(), c.height()) == (self.width, self.height) {
                    Ok(())
                } else {
                    Err(Error::param(
                        "camera view size",
                        format!(
                            "{}x{} is not the target camera's {}x{} (resample the target with                              Camera::scaled instead)",
                            self.width,
                            self.height,
                            c.width(),
                            c.height()
                        ),
                    ))
                }
            }
            ViewKind::Cylindrical { fx, fy, cx, cy } => {
                positive("cylindrical fx", fx)?;
                positive("cylindrical fy", fy)?;
                if cx.is_finite() && cy.is_finite() {
                    Ok(())
                } else {
                    Err(Error::param(
                        "cylindrical centre",
                        format!("({cx}, {cy}) is not finite"),
                    ))
                }
            }
            ViewKind::Equirect {
                lon_min,
                lon_max,
                lat_min,
                lat_max,
            } => Self::equirect(
                (lon_min, lon_max),
                (lat_min, lat_max),
                self.width,
                self.height,
            )
            .map(|_| ()),
            ViewKind::Panoramic { rmin, rmax } => {
                Self::panoramic(rmin, rmax, self.width, self.height).map(|_| ())
            }
        }
    }

    /// The view of the `target` camera (any model) at its own size: the output image is what
    /// it would see, the source lens converted into the target's (see [`ViewKind::Camera`]).
    /// Resample the target with [`Camera::scaled`] for another output size.
    pub fn camera(target: impl Into<Arc<Camera>>) -> Result<Self> {
        let target = target.into();
        let (w, h) = (target.width(), target.height());
        Self::new(ViewKind::Camera(target), w, h)
    }

    /// The target camera of a camera view, `None` for other kinds.
    pub fn target_camera(&self) -> Option<&Camera> {
        match &self.kind {
            ViewKind::Camera(c) => Some(c),
            _ => None,
        }
    }

    /// The whole sphere, -180..180° of longitude by -90..90° of latitude.
    pub fn full_sphere(width: u32, height: u32) -> Result<Self> {
        let pi = std::f64::consts::PI;
        Self::equirect((-pi, pi), (-pi / 2.0, pi / 2.0), width, height)
    }

    /// The toolbox's panoramic unwrap between radii `rmin` and `rmax` (pixels).
    pub fn panoramic(rmin: f64, rmax: f64, width: u32, height: u32) -> Result<Self> {
        if !(rmin.is_finite() && rmax.is_finite() && rmin >= 0.0 && rmax > rmin) {
            return Err(Error::param(
                "panoramic radii",
                format!("rmin {rmin}, rmax {rmax}: needs 0 <= rmin < rmax"),
            ));
        }
        Self::new(ViewKind::Panoramic { rmin, rmax }, width, height)
    }

    /// The same view with the virtual camera rotated (virtual frame -> fisheye frame).
    pub fn rotated(self, rotation: SO3) -> Self {
        View { rotation, ..self }
    }

    /// The name of the view's kind (perspective for both perspective kinds).
    pub fn name(&self) -> ViewName {
        match self.kind {
            ViewKind::PerspectiveSf { .. } | ViewKind::Pinhole(_) => ViewName::Perspective,
            ViewKind::Cylindrical { .. } => ViewName::Cylindrical,
            ViewKind::Equirect { .. } => ViewName::Equirect,
            ViewKind::Panoramic { .. } => ViewName::Panoramic,
            ViewKind::Camera(_) => ViewName::Camera,
        }
    }

    /// The pinhole intrinsics of a perspective view (OpenCV axes), `None` for other kinds.
    pub fn pinhole_intrinsics(&self) -> Option<Pinhole> {
        match self.kind {
            ViewKind::PerspectiveSf { sf } => {
                let f = self.width as f64 / sf;
                Some(Pinhole {
                    fx: f,
                    fy: f,
                    cx: self.width as f64 / 2.0,
                    cy: self.height as f64 / 2.0,
                    skew: 0.0,
                })
            }
            ViewKind::Pinhole(k) => Some(k),
            _ => None,
        }
    }

    /// The ray of output pixel (row, col) in the virtual camera's OpenCV axes (any scale);
    /// `None` for the panoramic view and where a camera view's target has no ray.
    pub fn local_ray_cv(&self, row: f64, col: f64) -> Option<DVec3> {
        match self.kind {
            ViewKind::Camera(ref c) => c.cam2world(row, col).map(ocam_to_cv),
            ViewKind::PerspectiveSf { sf } => {
                // Exactly the toolbox's M (in double here; the toolbox uses float), in cv axes.
                let (w, h) = (self.width as f64, self.height as f64);
                Some(DVec3::new(col - w / 2.0, row - h / 2.0, w / sf))
            }
            ViewKind::Pinhole(k) => Some(k.unproject(DVec2::new(col, row))),
            ViewKind::Cylindrical { fx, fy, cx, cy } => {
                let phi = (col - cx) / fx;
                Some(DVec3::new(phi.sin(), (row - cy) / fy, phi.cos()))
            }
            ViewKind::Equirect {
                lon_min,
                lon_max,
                lat_min,
                lat_max,
            } => {
                let lon = lon_min + (col + 0.5) * (lon_max - lon_min) / self.width as f64;
                let lat = lat_max - (row + 0.5) * (lat_max - lat_min) / self.height as f64;
                Some(DVec3::new(
                    lat.cos() * lon.sin(),
                    -lat.sin(),
                    lat.cos() * lon.cos(),
                ))
            }
            ViewKind::Panoramic { .. } => None,
        }
    }

    /// The ray (any scale) of output pixel (row, col) in the fisheye camera frame, f64;
    /// `None` for the panoramic view and where a camera view's target has no ray.
    pub fn ray(&self, row: f64, col: f64) -> Option<DVec3> {
        if let ViewKind::Camera(c) = &self.kind {
            // The target's own ray (library axes), without the round trip through cv axes.
            return Some(self.rotation.act(c.cam2world(row, col)?));
        }
        let cv = self.local_ray_cv(row, col)?;
        Some(self.rotation.act(DVec3::new(cv.y, cv.x, -cv.z)))
    }

    /// The fisheye pixel (col, row) = (mapx, mapy) that output pixel (row, col) shows, in f64;
    /// `None` where the lens cannot see the ray (only with [`Projection::Exact`]).
    /// `camera` is the camera's [`Projector`] (built once by callers mapping many pixels).
    pub fn source(
        &self,
        camera: &Projector<'_>,
        projection: Projection,
        row: f64,
        col: f64,
    ) -> Option<DVec2> {
        if let ViewKind::Panoramic { rmin, rmax } = self.kind {
            let theta = -col / self.width as f64 * 2.0 * std::f64::consts::PI;
            let rho = rmax - (rmax - rmin) / self.height as f64 * row;
            let c = camera.camera().centre();
            return Some(DVec2::new(c.y + rho * theta.sin(), c.x + rho * theta.cos()));
        }
        let ray = self.ray(row, col)?;
        camera
            .world2cam(ray, projection)
            .map(|p| DVec2::new(p.y, p.x))
    }
}
