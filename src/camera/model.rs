//! [`Camera`]: a validated calibration of any supported model, the type every engine op,
//! view, plan and rig takes. Pixels are (row, col) and rays are in the library's internal
//! axes (OCamCalib's: x along rows, y along columns, optical axis -z), whatever the model;
//! [`Camera::project_cv`] / [`Camera::unproject_cv`] speak OpenCV's conventions.

use glam::{DVec2, DVec3};

use super::lens::{Lens, Limits};
use super::ocam::{ExactInverse, FieldOfView, OcamCoeffs, OcamModel, RoundTripError};
use super::{DoubleSphere, Eucm, Fov, Kb4, Mei, Radtan, Ucm};
use crate::error::Result;

/// How a ray becomes a fisheye pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Projection {
    /// The toolbox's inverse polynomial `world2cam` (OCamCalib-compatible). Models other
    /// than OCamCalib have no inverse polynomial: for them this is their exact projection.
    #[default]
    Invpol,
    /// The exact inverse of `cam2world` (on the GPU: Newton steps from the invpol guess).
    Exact,
}

crate::names::spelled_enum!(Projection, "projection method", {
    Invpol => "invpol",
    Exact => "exact",
});

/// A camera model's name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ModelKind {
    /// Scaramuzza's OCamCalib (`calib_results.txt`).
    Ocamcalib,
    /// Kannala-Brandt k1..k4 ([`Kb4`]).
    Kb4,
    /// OpenCV pinhole radial-tangential ([`Radtan`]).
    Radtan,
    /// Mei's unified omnidirectional model ([`Mei`]).
    Mei,
    /// The unified camera model ([`Ucm`]).
    Ucm,
    /// The extended unified camera model ([`Eucm`]).
    Eucm,
    /// Double sphere ([`DoubleSphere`]).
    Ds,
    /// FOV ([`Fov`]).
    Fov,
}

crate::names::spelled_enum!(ModelKind, "camera model", {
    Ocamcalib => "ocamcalib",
    Kb4 => "kb4",
    Radtan => "radtan",
    Mei => "mei",
    Ucm => "ucm",
    Eucm => "eucm",
    Ds => "ds",
    Fov => "fov",
});

/// A calibration's parameters as a file states them, any values; [`Camera::new`] validates.
#[derive(Debug, Clone, PartialEq)]
pub enum LensParams {
    /// OCamCalib.
    Ocam(OcamCoeffs),
    /// Kannala-Brandt.
    Kb4(Kb4),
    /// Radial-tangential pinhole.
    Radtan(Radtan),
    /// Mei.
    Mei(Mei),
    /// UCM.
    Ucm(Ucm),
    /// EUCM.
    Eucm(Eucm),
    /// Double sphere.
    Ds(DoubleSphere),
    /// FOV.
    Fov(Fov),
}

/// A validated camera of any model (see the [module docs](self)).
///
/// Built by [`Camera::new`] (or from an [`OcamModel`]); immutable, cheap to clone.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    inner: Inner,
}

#[derive(Debug, Clone, PartialEq)]
enum Inner {
    Ocam(OcamModel),
    Kb4(Kb4, Limits),
    Radtan(Radtan, Limits),
    Mei(Mei, Limits),
    Ucm(Ucm, Limits),
    Eucm(Eucm, Limits),
    Ds(DoubleSphere, Limits),
    Fov(Fov, Limits),
}

/// `$body` with `$l` (the lens) and `$lim` (its limits) for every non-OCamCalib variant of
/// `$inner`, `$ocam` with `$m` for OCamCalib.
macro_rules! each_lens {
    ($inner:expr, $m:ident => $ocam:expr, ($l:ident, $lim:ident) => $body:expr) => {
        match $inner {
            Inner::Ocam($m) => $ocam,
            Inner::Kb4($l, $lim) => $body,
            Inner::Radtan($l, $lim) => $body,
            Inner::Mei($l, $lim) => $body,
            Inner::Ucm($l, $lim) => $body,
            Inner::Eucm($l, $lim) => $body,
            Inner::Ds($l, $lim) => $body,
            Inner::Fov($l, $lim) => $body,
        }
    };
}

/// OpenCV camera axes -> the library's (OCamCalib's) axes.
#[inline]
pub fn cv_to_ocam(p: DVec3) -> DVec3 {
    DVec3::new(p.y, p.x, -p.z)
}

/// The library's (OCamCalib's) axes -> OpenCV camera axes (the same swap).
#[inline]
pub fn ocam_to_cv(p: DVec3) -> DVec3 {
    DVec3::new(p.y, p.x, -p.z)
}

/// The axes and pixel order of the point API ([`crate::Engine::cam2world_in`],
/// [`crate::Engine::world2cam_in`]) and of `cam2world`/`world2cam --axes`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Axes {
    /// The library's (OCamCalib's): rays with x along the rows, y along the columns and the
    /// optical axis -z; pixels (row, col).
    #[default]
    Ocamcalib,
    /// OpenCV's (Kalibr's, basalt's): points with x right, y down, z forward; pixels (u, v)
    /// = (col, row).
    Opencv,
}

crate::names::spelled_enum!(Axes, "axes", {
    Ocamcalib => "ocamcalib",
    Opencv => "opencv",
});

impl Axes {
    /// The names of a pixel's two coordinates in these axes: `row,col` or `u,v` (the columns
    /// of `omniwarp cam2world`'s input).
    pub fn pixel_columns(self) -> &'static str {
        match self {
            Axes::Ocamcalib => "row,col",
            Axes::Opencv => "u,v",
        }
    }

    /// A pixel in these axes -> (row, col) (exact: a swap at most).
    #[inline]
    pub fn pixel_to_rc(self, p: DVec2) -> DVec2 {
        match self {
            Axes::Ocamcalib => p,
            Axes::Opencv => DVec2::new(p.y, p.x),
        }
    }

    /// (row, col) -> a pixel in these axes (exact).
    #[inline]
    pub fn rc_to_pixel(self, rc: DVec2) -> DVec2 {
        self.pixel_to_rc(rc)
    }

    /// A point in these axes -> the library's axes (exact: a swap and a sign).
    #[inline]
    pub fn to_library(self, p: DVec3) -> DVec3 {
        match self {
            Axes::Ocamcalib => p,
            Axes::Opencv => cv_to_ocam(p),
        }
    }

    /// A point in the library's axes -> these axes (exact).
    #[inline]
    pub fn from_library(self, p: DVec3) -> DVec3 {
        match self {
            Axes::Ocamcalib => p,
            Axes::Opencv => ocam_to_cv(p),
        }
    }
}

/// Densely sampled points per image side for the field of view of models other than OCamCalib.
const FOV_SIDE_SAMPLES: u32 = 2048;

impl Camera {
    /// The projection method `method` asks for on this camera (`--method`): its default
    /// (invpol for OCamCalib, exact for every other model, which has no inverse polynomial),
    /// or the one given. `invpol` asked of a model other than OCamCalib is an
    /// [`Error::Spec`](crate::Error::Spec) naming the model; `what` names the camera in it
    /// (e.g. "the calibration").
    ///
    /// ```
    /// use omniwarp::Projection;
    /// let cam = omniwarp::assets::sample_camera(); // OCamCalib
    /// assert_eq!(cam.projection_for(None, "the calibration")?, Projection::Invpol);
    /// assert_eq!(cam.projection_for(Some(Projection::Exact), "it")?, Projection::Exact);
    /// # Ok::<(), omniwarp::Error>(())
    /// ```
    pub fn projection_for(&self, method: Option<Projection>, what: &str) -> Result<Projection> {
        let ocam = self.kind() == ModelKind::Ocamcalib;
        match method {
            None if ocam => Ok(Projection::Invpol),
            None => Ok(Projection::Exact),
            Some(Projection::Invpol) if !ocam => Err(crate::Error::Spec(format!(
                "--method invpol: {what} is a {} camera, which has no inverse polynomial (only \
                 OCamCalib has one); use --method exact or leave --method out",
                self.kind()
            ))),
            Some(p) => Ok(p),
        }
    }

    /// Validates `params`, naming the first parameter out of range.
    pub fn new(params: LensParams) -> Result<Camera> {
        fn checked<L: Lens>(l: L, f: fn(L, Limits) -> Inner) -> Result<Inner> {
            let lim = l.check()?;
            Ok(f(l, lim))
        }
        let inner = match params {
            LensParams::Ocam(c) => Inner::Ocam(OcamModel::new(c)?),
            LensParams::Kb4(l) => checked(l, Inner::Kb4)?,
            LensParams::Radtan(l) => checked(l, Inner::Radtan)?,
            LensParams::Mei(l) => checked(l, Inner::Mei)?,
            LensParams::Ucm(l) => checked(l, Inner::Ucm)?,
            LensParams::Eucm(l) => checked(l, Inner::Eucm)?,
            LensParams::Ds(l) => checked(l, Inner::Ds)?,
            LensParams::Fov(l) => checked(l, Inner::Fov)?,
        };
        Ok(Camera { inner })
    }

    /// The model's name.
    pub fn kind(&self) -> ModelKind {
        match &self.inner {
            Inner::Ocam(_) => ModelKind::Ocamcalib,
            Inner::Kb4(..) => ModelKind::Kb4,
            Inner::Radtan(..) => ModelKind::Radtan,
            Inner::Mei(..) => ModelKind::Mei,
            Inner::Ucm(..) => ModelKind::Ucm,
            Inner::Eucm(..) => ModelKind::Eucm,
            Inner::Ds(..) => ModelKind::Ds,
            Inner::Fov(..) => ModelKind::Fov,
        }
    }

    /// The OCamCalib model, when this camera is one.
    pub fn ocam(&self) -> Option<&OcamModel> {
        match &self.inner {
            Inner::Ocam(m) => Some(m),
            _ => None,
        }
    }

    /// The parameters (a copy, to edit and validate again with [`Camera::new`]).
    pub fn params(&self) -> LensParams {
        match &self.inner {
            Inner::Ocam(m) => LensParams::Ocam(m.coeffs().clone()),
            Inner::Kb4(l, _) => LensParams::Kb4(l.clone()),
            Inner::Radtan(l, _) => LensParams::Radtan(l.clone()),
            Inner::Mei(l, _) => LensParams::Mei(l.clone()),
            Inner::Ucm(l, _) => LensParams::Ucm(l.clone()),
            Inner::Eucm(l, _) => LensParams::Eucm(l.clone()),
            Inner::Ds(l, _) => LensParams::Ds(l.clone()),
            Inner::Fov(l, _) => LensParams::Fov(l.clone()),
        }
    }

    /// The lens and its limits, for the engines' per-model kernels.
    pub(crate) fn limits(&self) -> Limits {
        each_lens!(&self.inner, m => Limits {
            max_off_axis: m.field_of_view().max_off_axis_deg.to_radians(),
            max_m_radius: f64::INFINITY,
        }, (_l, lim) => *lim)
    }

    /// The parameters as (name, value): fx, fy, cx, cy and the model's own (OCamCalib: xc,
    /// yc, c, d, e, ss0.., invpol0..).
    pub fn named_params(&self) -> Vec<(String, f64)> {
        each_lens!(&self.inner, m => {
            let mut v: Vec<(String, f64)> = vec![
                ("xc".into(), m.xc),
                ("yc".into(), m.yc),
                ("c".into(), m.c),
                ("d".into(), m.d),
                ("e".into(), m.e),
            ];
            v.extend(m.ss.iter().enumerate().map(|(k, a)| (format!("ss{k}"), *a)));
            v.extend(m.invpol.iter().enumerate().map(|(k, a)| (format!("invpol{k}"), *a)));
            v
        }, (l, _lim) => l.params().into_iter().map(|(n, v)| (n.to_string(), v)).collect())
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        each_lens!(&self.inner, m => m.width, (l, _lim) => l.size().0)
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        each_lens!(&self.inner, m => m.height, (l, _lim) => l.size().1)
    }

    /// The pixel (row, col) of the optical axis (OCamCalib: the distortion centre).
    pub fn centre(&self) -> DVec2 {
        each_lens!(&self.inner, m => DVec2::new(m.xc, m.yc), (l, _lim) => {
            let pp = l.principal_point();
            DVec2::new(pp.y, pp.x)
        })
    }

    /// Pixel (row, col) -> unit ray (library axes), or `None` where the model has no ray
    /// (OCamCalib has one for every pixel: the toolbox's `cam2world`, bit for bit).
    pub fn cam2world(&self, row: f64, col: f64) -> Option<DVec3> {
        each_lens!(&self.inner, m => Some(m.cam2world(row, col)),
            (l, lim) => l.unproject(lim, DVec2::new(col, row)).map(cv_to_ocam))
    }

    /// The projection of many rays, with what it needs built once (OCamCalib's exact table).
    pub fn projector(&self) -> Projector<'_> {
        Projector {
            camera: self,
            exact: self.ocam().map(ExactInverse::new),
        }
    }

    /// Ray (library axes, any scale) -> pixel (row, col), or `None` where the lens cannot see
    /// it. Builds OCamCalib's exact table on each call: use [`Camera::projector`] for many.
    pub fn world2cam(&self, ray: DVec3, projection: Projection) -> Option<DVec2> {
        self.projector().world2cam(ray, projection)
    }

    /// Point in OpenCV camera axes -> pixel (u, v) = (col, row), OpenCV's convention
    /// (OCamCalib by its exact inverse).
    pub fn project_cv(&self, p: DVec3) -> Option<DVec2> {
        self.world2cam(cv_to_ocam(p), Projection::Exact)
            .map(|rc| DVec2::new(rc.y, rc.x))
    }

    /// Pixel (u, v) = (col, row) -> unit ray in OpenCV camera axes.
    pub fn unproject_cv(&self, uv: DVec2) -> Option<DVec3> {
        self.cam2world(uv.y, uv.x).map(ocam_to_cv)
    }

    /// The same lens for images resampled by `scale` to `width` x `height` (pixel centres map
    /// by x' = scale (x + 0.5) - 0.5).
    pub fn scaled(&self, scale: f64, width: u32, height: u32) -> Result<Camera> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(crate::Error::param(
                "scale",
                format!("{scale} (must be > 0)"),
            ));
        }
        match &self.inner {
            Inner::Ocam(m) => Ok(Camera::from(m.scaled(scale, width, height)?)),
            _ => Camera::new(match self.params() {
                LensParams::Ocam(_) => unreachable!("handled above"),
                LensParams::Kb4(l) => LensParams::Kb4(l.scaled(scale, width, height)),
                LensParams::Radtan(l) => LensParams::Radtan(l.scaled(scale, width, height)),
                LensParams::Mei(l) => LensParams::Mei(l.scaled(scale, width, height)),
                LensParams::Ucm(l) => LensParams::Ucm(l.scaled(scale, width, height)),
                LensParams::Eucm(l) => LensParams::Eucm(l.scaled(scale, width, height)),
                LensParams::Ds(l) => LensParams::Ds(l.scaled(scale, width, height)),
                LensParams::Fov(l) => LensParams::Fov(l.scaled(scale, width, height)),
            }),
        }
    }

    /// The field of view over the image (OCamCalib: from its exact model; other models: from
    /// their unprojection, sampled densely along the image border and its axes through the
    /// principal point, capped by the model's limit where a pixel has no ray).
    pub fn field_of_view(&self) -> FieldOfView {
        if let Inner::Ocam(m) = &self.inner {
            return m.field_of_view();
        }
        let lim = self.limits();
        let (h, w) = (self.height() as f64 - 0.5, self.width() as f64 - 0.5);
        let off = |row: f64, col: f64| match self.cam2world(row, col) {
            Some(r) => r.x.hypot(r.y).atan2(-r.z),
            None => lim.max_off_axis,
        };
        let n = FOV_SIDE_SAMPLES;
        let lerp = |a: f64, b: f64, k: u32| a + (b - a) * f64::from(k) / f64::from(n);
        let mut max_off = 0.0f64;
        for k in 0..=n {
            for (r, c) in [
                (-0.5, lerp(-0.5, w, k)),
                (h, lerp(-0.5, w, k)),
                (lerp(-0.5, h, k), -0.5),
                (lerp(-0.5, h, k), w),
            ] {
                max_off = max_off.max(off(r, c));
            }
        }
        let centre = self.centre();
        let across = |a: (f64, f64), b: (f64, f64)| (off(a.0, a.1) + off(b.0, b.1)).to_degrees();
        FieldOfView {
            max_off_axis_deg: max_off.to_degrees(),
            horizontal_deg: across((centre.x, -0.5), (centre.x, w)),
            vertical_deg: across((-0.5, centre.y), (h, centre.y)),
            diagonal_deg: across((-0.5, -0.5), (h, w)).max(across((-0.5, w), (h, -0.5))),
        }
    }

    /// Round trip pixel -> [`cam2world`](Self::cam2world) -> `projection` over every pixel
    /// (`stride` 1) or every `stride`-th row and column; a pixel without a ray, or whose ray
    /// does not come back, counts as a failure.
    pub fn round_trip_error(&self, stride: u32, projection: Projection) -> RoundTripError {
        let proj = self.projector();
        let stride = stride.max(1) as usize;
        let mut out = RoundTripError {
            max_px: 0.0,
            rms_px: 0.0,
            worst: (0, 0),
            count: 0,
            failures: 0,
        };
        let mut sum_sq = 0.0;
        for row in (0..self.height()).step_by(stride) {
            for col in (0..self.width()).step_by(stride) {
                let p = DVec2::new(f64::from(row), f64::from(col));
                out.count += 1;
                match self
                    .cam2world(p.x, p.y)
                    .and_then(|ray| proj.world2cam(ray, projection))
                {
                    Some(q) if q.is_finite() => {
                        let err = q.distance(p);
                        sum_sq += err * err;
                        if err > out.max_px {
                            out.max_px = err;
                            out.worst = (row, col);
                        }
                    }
                    _ => out.failures += 1,
                }
            }
        }
        let ok = (out.count - out.failures).max(1);
        out.rms_px = (sum_sq / ok as f64).sqrt();
        out
    }
}

impl From<OcamModel> for Camera {
    fn from(m: OcamModel) -> Camera {
        Camera {
            inner: Inner::Ocam(m),
        }
    }
}

impl TryFrom<LensParams> for Camera {
    type Error = crate::Error;

    fn try_from(p: LensParams) -> Result<Camera> {
        Camera::new(p)
    }
}

/// [`Camera::world2cam`] for many rays (see [`Camera::projector`]).
#[derive(Debug, Clone)]
pub struct Projector<'a> {
    camera: &'a Camera,
    exact: Option<ExactInverse<'a>>,
}

impl Projector<'_> {
    /// The camera.
    pub fn camera(&self) -> &Camera {
        self.camera
    }

    /// Ray (library axes, any scale) -> pixel (row, col), or `None` where the lens cannot see
    /// it. `projection` chooses OCamCalib's inverse; the other models have one projection.
    #[inline]
    pub fn world2cam(&self, ray: DVec3, projection: Projection) -> Option<DVec2> {
        each_lens!(&self.camera.inner, m => match (projection, &self.exact) {
            (Projection::Exact, Some(exact)) => exact.world2cam(ray),
            _ => Some(m.world2cam(ray)),
        }, (l, lim) => l.project(lim, ocam_to_cv(ray)).map(|uv| DVec2::new(uv.y, uv.x)))
    }

    /// OCamCalib's exact inverse (its bracketing table), when the camera is one.
    pub fn ocam_exact(&self) -> Option<&ExactInverse<'_>> {
        self.exact.as_ref()
    }
}
