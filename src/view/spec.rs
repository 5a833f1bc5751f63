//! The user's intent for the output view, as data: [`ViewSpec`] says what a person asks for
//! (a 120° perspective turned 30° left, the six cube faces, a panorama between two radii) and
//! [`ViewSpec::resolve`] turns it into [`View`]s for one camera, with the defaults, checks and
//! messages of the CLI. The CLI's flags, the service's query string and JSON files all become a
//! `ViewSpec`; [`view_json`] describes resolved views for downstream use (`--view-json`).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use glam::DVec3;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use crate::camera::{Camera, Pinhole};
use crate::de;
use crate::error::{Error, Result};
use crate::image::Size;
use crate::lie::SO3;
use crate::view::fit::{fit_view, Fit, FitKind};
use crate::view::{rotation_from_rotvec, rotation_from_ypr, Projection, View, ViewKind};

/// The kinds of output view, by name (the CLI's `--view`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ViewName {
    /// A virtual pinhole camera (the default; `sf` is the OCamCalib-compatible one).
    #[default]
    Perspective,
    /// A cylinder around the virtual camera's vertical axis.
    Cylindrical,
    /// Longitude / latitude (the full 360 x 180 sphere by default).
    Equirect,
    /// The toolbox's polar unwrap around the centre (catadioptric cameras).
    Panoramic,
    /// What another calibrated camera (any model) would see: lens conversion of images.
    Camera,
}

crate::names::spelled_enum!(ViewName, "view", {
    Perspective => "perspective",
    Cylindrical => "cylindrical",
    Equirect => "equirect",
    Panoramic => "panoramic",
    Camera => "camera",
});

/// A fit strategy by name (the CLI's `--fit`); `balance` is its own field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FitMode {
    /// Crop to the widest view with no empty pixel ([`Fit::Valid`]).
    Valid,
    /// Keep every pixel the lens sees within 85° of the view's axis ([`Fit::All`]).
    All,
}

crate::names::spelled_enum!(FitMode, "fit", {
    Valid => "valid",
    All => "all",
});

impl From<FitMode> for Fit {
    fn from(m: FitMode) -> Self {
        match m {
            FitMode::Valid => Fit::Valid,
            FitMode::All => Fit::All,
        }
    }
}

/// The six cube faces as (name, yaw, pitch) in degrees, forward-left-up (`faces = "cube"`).
pub const CUBE_FACES: [(&str, f64, f64); 6] = [
    ("front", 0.0, 0.0),
    ("left", 90.0, 0.0),
    ("right", -90.0, 0.0),
    ("back", 180.0, 0.0),
    ("up", 0.0, -90.0),
    ("down", 0.0, 90.0),
];

/// The toolbox's default zoom factor: the perspective view when no intrinsics are given.
pub const DEFAULT_SF: f64 = 4.0;

/// A resolved view with its name: `None` for a single view, the face name with `faces`.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedView {
    /// The face name (`front`, ...), or `None` for the one view of a spec without faces.
    pub name: Option<String>,
    /// The view.
    pub view: View,
}

/// What the user asks to see: the view's kind and parameters, before a camera is known.
///
/// Every field is optional (`Default` is the toolbox's perspective view with sf 4, the
/// calibration's size). The serde names are the CLI's flags with `-` as `_`; angles are in
/// degrees except `rotvec` (radians):
///
/// | field | CLI | meaning |
/// |---|---|---|
/// | `view` | `--view` | `perspective` (default), `cylindrical`, `equirect`, `panoramic`, `camera` |
/// | `sf` | `--sf` | perspective: OCamCalib zoom factor (focal W/sf) |
/// | `hfov`, `vfov` | `--hfov`, `--vfov` | perspective / cylindrical field of view |
/// | `focal` | `--focal` | perspective / cylindrical focal length, pixels |
/// | `k` | `--k` | perspective: fx,fy,cx,cy\[,skew\] |
/// | `fit` | `--fit` | `valid` or `all` |
/// | `balance` | `--balance` | 0 (= valid) .. 1 (= all) |
/// | `yaw`, `pitch`, `roll` | same | the virtual camera's turn, forward-left-up |
/// | `rotvec` | `--rotvec` | x,y,z rotation vector instead of yaw/pitch/roll |
/// | `lon`, `lat` | same | equirect window min,max |
/// | `rmin`, `rmax` | same | panoramic radii, pixels |
/// | `faces` | `--faces` | perspective: `cube` or a list of front,left,right,back,up,down |
/// | `view_calib` | `--view-calib` | camera: the target camera's calibration file |
/// | `view_camera` | (service) | camera: the id of a stored calibration, the service resolves it |
/// | `size` | `--size` | `WxH` |
/// | `method` | `--method` | `invpol` (default) or `exact` |
///
/// Numbers may be given as strings and lists (`k`, `rotvec`, `lon`, `lat`, `faces`) as
/// comma-separated strings, so a flat string map (a URL query, axum's `Query`) deserializes as
/// well as JSON does. Unknown fields are refused.
///
/// The camera view's target is [`target`](Self::target), which the caller resolves (the CLI
/// reads the file `view_calib`, the service looks up the id `view_camera`, a program passes
/// any camera). `target` is not serialized: the path or the id says where it came from.
///
/// ```
/// use omniwarp::view::{ViewName, ViewSpec};
/// let model = omniwarp::assets::sample_camera();
/// // From JSON, or from a query string (`serde_urlencoded`, axum's `Query`): the same type.
/// let spec: ViewSpec = serde_json::from_str(r#"{"view": "cylindrical", "hfov": 150, "yaw": 20}"#)?;
/// let query: ViewSpec = serde_urlencoded::from_str("view=cylindrical&hfov=150&yaw=20")?;
/// assert_eq!(spec, query);
/// let views = spec.resolve(&model)?;
/// assert_eq!(views.len(), 1);
/// assert_eq!(views[0].view.name(), ViewName::Cylindrical);
/// assert_eq!((views[0].view.width, views[0].view.height), (model.width(), model.height()));
///
/// let cube = ViewSpec { faces: Some(vec!["cube".into()]), ..Default::default() };
/// assert_eq!(cube.resolve(&model)?.len(), 6);
/// // Contradictions are `Error::Spec`, with the CLI's messages.
/// let bad = ViewSpec { sf: Some(4.0), hfov: Some(90.0), ..Default::default() };
/// assert!(matches!(bad.resolve(&model), Err(omniwarp::Error::Spec(_))));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewSpec {
    /// The kind of output view.
    pub view: ViewName,
    /// Perspective: the OCamCalib zoom factor (focal length W/sf, principal point (H/2, W/2)).
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "de::opt_number"
    )]
    pub sf: Option<f64>,
    /// Perspective / cylindrical: horizontal field of view, degrees.
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "de::opt_number"
    )]
    pub hfov: Option<f64>,
    /// Perspective / cylindrical: vertical field of view, degrees.
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "de::opt_number"
    )]
    pub vfov: Option<f64>,
    /// Perspective / cylindrical: focal length in pixels (square pixels, centred).
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "de::opt_number"
    )]
    pub focal: Option<f64>,
    /// Perspective: a full K as fx, fy, cx, cy[, skew] (cx = column, cy = row).
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "de::opt_list"
    )]
    pub k: Option<Vec<f64>>,
    /// Perspective / cylindrical: choose the focal length by a fit.
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "de::some")]
    pub fit: Option<FitMode>,
    /// Perspective / cylindrical: 0 (= fit valid) .. 1 (= fit all), as OpenCV's balance.
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "de::opt_number"
    )]
    pub balance: Option<f64>,
    /// Virtual camera yaw, degrees (> 0 turns left); R = Rz(yaw) Ry(pitch) Rx(roll) in
    /// forward-left-up axes.
    #[serde(skip_serializing_if = "is_zero", deserialize_with = "de::number")]
    pub yaw: f64,
    /// Virtual camera pitch, degrees (> 0 looks down).
    #[serde(skip_serializing_if = "is_zero", deserialize_with = "de::number")]
    pub pitch: f64,
    /// Virtual camera roll, degrees (> 0 rolls right).
    #[serde(skip_serializing_if = "is_zero", deserialize_with = "de::number")]
    pub roll: f64,
    /// Virtual camera rotation vector x, y, z (radians, forward-left-up axes) instead of yaw,
    /// pitch, roll.
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "de::opt_array"
    )]
    pub rotvec: Option<[f64; 3]>,
    /// Equirect: longitude window min, max in degrees (default -180, 180).
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "de::opt_array"
    )]
    pub lon: Option<[f64; 2]>,
    /// Equirect: latitude window min, max in degrees (default -90, 90).
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "de::opt_array"
    )]
    pub lat: Option<[f64; 2]>,
    /// Panoramic: inner radius in pixels.
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "de::opt_number"
    )]
    pub rmin: Option<f64>,
    /// Panoramic: outer radius in pixels.
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "de::opt_number"
    )]
    pub rmax: Option<f64>,
    /// Several perspective views at once: face names (front, left, right, back, up, down), or
    /// the one name `cube` for all six. Each is a 90° view (or the hfov/focal/fit one) turned
    /// from the yaw/pitch/roll one.
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "de::opt_names"
    )]
    pub faces: Option<Vec<String>>,
    /// Camera: the target camera's calibration file (any format [`crate::io::read_camera`]
    /// reads); the caller reads it into [`target`](Self::target).
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "de::some")]
    pub view_calib: Option<PathBuf>,
    /// Camera: the id of a stored calibration (the service's `view_camera`); the caller
    /// resolves it into [`target`](Self::target).
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "de::some")]
    pub view_camera: Option<String>,
    /// Camera: the target camera itself, supplied by the caller; wins over
    /// [`view_calib`](Self::view_calib). Not serialized.
    #[serde(skip)]
    pub target: Option<Arc<Camera>>,
    /// Output size; default the calibration's image size (equirect: width x width/2 for the
    /// full sphere; panoramic: 2 pi rmax x (rmax - rmin); faces: H/2 x H/2; camera: the
    /// target's size, another size resamples the target with [`Camera::scaled`] and keeps its
    /// aspect ratio).
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "de::some")]
    pub size: Option<Size>,
    /// How rays become fisheye pixels.
    pub method: Projection,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn spec_err(msg: impl Into<String>) -> Error {
    Error::spec(msg)
}

/// A number the CLI's value parsers would take: finite, and > 0 / >= 0 / in 0..1.
fn check_number(flag: &str, v: Option<f64>, ok: fn(f64) -> bool, want: &str) -> Result<()> {
    match v {
        Some(x) if !x.is_finite() => Err(spec_err(format!("{flag} {x}: must be a finite number"))),
        Some(x) if !ok(x) => Err(spec_err(format!("{flag} {x}: {want}"))),
        _ => Ok(()),
    }
}

impl ViewSpec {
    /// Checks the spec without a camera: every number finite and in range (what the CLI's
    /// value parsers check), no option that does not apply to the view's kind, at most one way
    /// of choosing the intrinsics, fields of view below their limits, `rmin < rmax`. The
    /// errors are [`Error::Spec`] with the CLI's messages.
    pub fn validate(&self) -> Result<()> {
        let positive = |x: f64| x > 0.0;
        check_number("--sf", self.sf, positive, "must be > 0")?;
        check_number("--hfov", self.hfov, positive, "must be > 0")?;
        check_number("--vfov", self.vfov, positive, "must be > 0")?;
        check_number("--focal", self.focal, positive, "must be > 0")?;
        check_number(
            "--balance",
            self.balance,
            |b| (0.0..=1.0).contains(&b),
            "must be in 0..1",
        )?;
        check_number("--rmin", self.rmin, |x| x >= 0.0, "must be >= 0")?;
        check_number("--rmax", self.rmax, positive, "must be > 0")?;
        for (flag, v) in [
            ("--yaw", self.yaw),
            ("--pitch", self.pitch),
            ("--roll", self.roll),
        ] {
            check_number(flag, Some(v), |_| true, "")?;
        }
        type List<'a> = (&'a str, Option<&'a [f64]>, &'a [usize]);
        let lists: [List; 4] = [
            ("--k", self.k.as_deref(), &[4, 5]),
            ("--rotvec", self.rotvec.as_ref().map(|v| &v[..]), &[3]),
            ("--lon", self.lon.as_ref().map(|v| &v[..]), &[2]),
            ("--lat", self.lat.as_ref().map(|v| &v[..]), &[2]),
        ];
        for (flag, list, n) in lists {
            if let Some(v) = list {
                if !n.contains(&v.len()) || v.iter().any(|x| !x.is_finite()) {
                    return Err(spec_err(format!(
                        "{flag} {:?}: expected {} comma-separated numbers",
                        join(v),
                        n.iter()
                            .map(|k| k.to_string())
                            .collect::<Vec<_>>()
                            .join(" or ")
                    )));
                }
            }
        }
        self.check_flags()
    }

    /// Options given that do not belong to the view's kind, and contradictions.
    fn check_flags(&self) -> Result<()> {
        let kind = self.view;
        let given = |set: bool, flag: &str, kinds: &[ViewName]| {
            if set && !kinds.contains(&kind) {
                Err(spec_err(format!("{flag} does not apply to --view {kind}")))
            } else {
                Ok(())
            }
        };
        use ViewName::*;
        given(self.sf.is_some(), "--sf", &[Perspective])?;
        given(self.k.is_some(), "--k", &[Perspective])?;
        given(self.faces.is_some(), "--faces", &[Perspective])?;
        given(self.hfov.is_some(), "--hfov", &[Perspective, Cylindrical])?;
        given(self.vfov.is_some(), "--vfov", &[Perspective, Cylindrical])?;
        given(self.focal.is_some(), "--focal", &[Perspective, Cylindrical])?;
        given(self.fit.is_some(), "--fit", &[Perspective, Cylindrical])?;
        given(
            self.balance.is_some(),
            "--balance",
            &[Perspective, Cylindrical],
        )?;
        given(self.lon.is_some(), "--lon", &[Equirect])?;
        given(self.lat.is_some(), "--lat", &[Equirect])?;
        given(
            self.rmin.is_some() || self.rmax.is_some(),
            "--rmin/--rmax",
            &[Panoramic],
        )?;
        given(self.view_calib.is_some(), "--view-calib", &[Camera])?;
        given(self.view_camera.is_some(), "view_camera", &[Camera])?;
        given(self.target.is_some(), "a target camera", &[Camera])?;
        if kind == Camera && self.view_calib.is_some() && self.view_camera.is_some() {
            return Err(spec_err("give --view-calib or view_camera, not both"));
        }
        let ypr = self.yaw != 0.0 || self.pitch != 0.0 || self.roll != 0.0;
        given(
            ypr || self.rotvec.is_some(),
            "a rotation",
            &[Perspective, Cylindrical, Equirect, Camera],
        )?;
        if self.rotvec.is_some() && ypr {
            return Err(spec_err("give --rotvec or --yaw/--pitch/--roll, not both"));
        }
        let intrinsics = [
            self.sf.is_some(),
            self.hfov.is_some() || self.vfov.is_some(),
            self.focal.is_some(),
            self.k.is_some(),
            self.fit.is_some() || self.balance.is_some(),
        ];
        if intrinsics.iter().filter(|&&b| b).count() > 1 {
            return Err(spec_err(
                "choose one of --sf, --hfov/--vfov, --focal, --k, --fit/--balance",
            ));
        }
        if self.fit.is_some() && self.balance.is_some() {
            return Err(spec_err("give --fit or --balance, not both"));
        }
        let (hfov_max, what) = match kind {
            Cylindrical => (360.0, "a cylinder takes up to 360"),
            _ => (180.0, "a perspective view takes less than 180"),
        };
        if let Some(h) = self
            .hfov
            .filter(|&h| h > hfov_max || (h == 180.0 && hfov_max == 180.0))
        {
            return Err(spec_err(format!("--hfov {h}: {what} degrees")));
        }
        if let Some(v) = self.vfov.filter(|&v| v >= 180.0) {
            return Err(spec_err(format!(
                "--vfov {v}: must be less than 180 degrees"
            )));
        }
        if let (Some(a), Some(b)) = (self.rmin, self.rmax) {
            if a >= b {
                return Err(spec_err(format!(
                    "--rmin {a} --rmax {b}: needs rmin < rmax"
                )));
            }
        }
        Ok(())
    }

    /// The virtual camera's rotation (a [`View::rotation`]).
    pub fn rotation(&self) -> SO3 {
        match self.rotvec {
            Some([x, y, z]) => rotation_from_rotvec(DVec3::new(x, y, z)),
            None => rotation_from_ypr(
                self.yaw.to_radians(),
                self.pitch.to_radians(),
                self.roll.to_radians(),
            ),
        }
    }

    fn fit_strategy(&self) -> Option<Fit> {
        match (self.fit, self.balance) {
            (Some(m), _) => Some(m.into()),
            (None, Some(b)) => Some(Fit::Balance(b)),
            (None, None) => None,
        }
    }

    fn intrinsics_given(&self) -> bool {
        self.sf.is_some()
            || self.hfov.is_some()
            || self.vfov.is_some()
            || self.focal.is_some()
            || self.k.is_some()
            || self.fit_strategy().is_some()
    }

    fn perspective(&self, model: &Camera, size: Size, rotation: SO3) -> Result<View> {
        let (w, h) = (size.width, size.height);
        if let Some(fit) = self.fit_strategy() {
            return fit_view(model, FitKind::Perspective, fit, w, h, rotation);
        }
        let view = if let Some(sf) = self.sf {
            View::perspective_sf(sf, w, h)?
        } else if let Some(hfov) = self.hfov {
            View::pinhole(Pinhole::from_hfov(w, h, hfov.to_radians())?, w, h)?
        } else if let Some(vfov) = self.vfov {
            View::pinhole(Pinhole::from_vfov(w, h, vfov.to_radians())?, w, h)?
        } else if let Some(f) = self.focal {
            let centre = Pinhole::from_hfov(w, h, 1.0)?;
            View::pinhole(
                Pinhole {
                    fx: f,
                    fy: f,
                    ..centre
                },
                w,
                h,
            )?
        } else if let Some(v) = &self.k {
            let (&[fx, fy, cx, cy], skew) = (
                v.first_chunk::<4>()
                    .ok_or_else(|| spec_err("--k: expected 4 or 5 comma-separated numbers"))?,
                v.get(4).copied().unwrap_or(0.0),
            );
            let k = Pinhole {
                fx,
                fy,
                cx,
                cy,
                skew,
            };
            View::pinhole(Pinhole::from_k(k.k())?, w, h)?
        } else {
            View::perspective_sf(DEFAULT_SF, w, h)?
        };
        Ok(view.rotated(rotation))
    }

    /// The target camera of a camera view: [`target`](Self::target); an error naming what is
    /// missing otherwise. The caller reads [`view_calib`](Self::view_calib) (with
    /// [`crate::io::read_camera`], as the CLI does) or looks up
    /// [`view_camera`](Self::view_camera) (the service) into `target`: views do no I/O.
    pub fn target_camera(&self) -> Result<Arc<Camera>> {
        if let Some(t) = &self.target {
            return Ok(t.clone());
        }
        match (&self.view_calib, &self.view_camera) {
            (Some(path), _) => Err(spec_err(format!(
                "--view-calib {}: not read (the caller reads it into ViewSpec::target with \
                 omniwarp::io::read_camera)",
                path.display()
            ))),
            (None, Some(id)) => Err(spec_err(format!(
                "view_camera {id:?}: a stored calibration id, resolved by the service only"
            ))),
            (None, None) => Err(spec_err(
                "--view camera needs --view-calib FILE, or view_camera ID in the service (the target \
                 camera)",
            )),
        }
    }

    /// The camera view at the target's size, or at `size` by resampling the target.
    fn camera_view(&self) -> Result<View> {
        let target = self.target_camera()?;
        let Some(size) = self.size else {
            return View::camera(target);
        };
        let (w, h) = (target.width(), target.height());
        if (size.width, size.height) == (w, h) {
            return View::camera(target);
        }
        let scale = f64::from(size.width) / f64::from(w);
        // The resampled target keeps its aspect ratio: the height within a pixel of h scale.
        if (f64::from(size.height) - f64::from(h) * scale).abs() > 1.0 {
            return Err(spec_err(format!(
                "--size {}x{}: a camera view keeps the target camera's aspect ratio ({w}x{h};                  e.g. --size {}x{})",
                size.width,
                size.height,
                size.width,
                (f64::from(h) * scale).round().max(1.0)
            )));
        }
        View::camera(target.scaled(scale, size.width, size.height)?)
    }

    /// The views this spec asks for on `model`'s images, each with its name (`None` for a
    /// single view, the face names with [`faces`](Self::faces)). Everything the caller got
    /// wrong, including a view the library refuses (an equirect window, a field of view, a
    /// size), is an [`Error::Spec`]; other errors (a malformed model) pass through.
    pub fn resolve(&self, model: &Camera) -> Result<Vec<NamedView>> {
        let views = self.resolve_unchecked(model).map_err(|e| match e {
            lib @ Error::InvalidParameter { .. } => spec_err(lib.to_string()),
            other => other,
        })?;
        for v in &views {
            v.view.validate().map_err(|e| spec_err(e.to_string()))?;
        }
        Ok(views)
    }

    fn resolve_unchecked(&self, model: &Camera) -> Result<Vec<NamedView>> {
        self.validate()?;
        let rotation = self.rotation();
        let calib = Size {
            width: model.width(),
            height: model.height(),
        };
        let view = match self.view {
            ViewName::Perspective if self.faces.is_some() => {
                let names = self.faces.as_deref().unwrap_or_default();
                let names: Vec<&str> = match names {
                    [one] if one == "cube" => CUBE_FACES.iter().map(|f| f.0).collect(),
                    _ => names.iter().map(|n| n.trim()).collect(),
                };
                let side = (model.height() / 2).max(1);
                let size = self.size.unwrap_or(Size {
                    width: side,
                    height: side,
                });
                let mut out = vec![];
                for name in names {
                    let (face, yaw, pitch) =
                        CUBE_FACES.iter().find(|f| f.0 == name).ok_or_else(|| {
                            spec_err(format!(
                                "--faces: unknown face {:?} (use front, left, right, back, up, \
                                 down or cube)",
                                name
                            ))
                        })?;
                    let turned =
                        rotation * rotation_from_ypr(yaw.to_radians(), pitch.to_radians(), 0.0);
                    let view = if self.intrinsics_given() {
                        self.perspective(model, size, turned)?
                    } else {
                        View::pinhole(
                            Pinhole::from_hfov(size.width, size.height, 90f64.to_radians())?,
                            size.width,
                            size.height,
                        )?
                        .rotated(turned)
                    };
                    out.push(NamedView {
                        name: Some(face.to_string()),
                        view,
                    });
                }
                return Ok(out);
            }
            ViewName::Perspective => {
                self.perspective(model, self.size.unwrap_or(calib), rotation)?
            }
            ViewName::Cylindrical => {
                let size = self.size.unwrap_or(calib);
                let (w, h) = (size.width, size.height);
                if let Some(hfov) = self.hfov {
                    View::cylindrical(hfov.to_radians(), self.vfov.map(f64::to_radians), w, h)?
                        .rotated(rotation)
                } else if let Some(f) = self.focal {
                    View::cylindrical(w as f64 / f, None, w, h)?.rotated(rotation)
                } else if self.vfov.is_some() {
                    return Err(spec_err("--vfov with --view cylindrical needs --hfov too"));
                } else {
                    fit_view(
                        model,
                        FitKind::Cylindrical,
                        self.fit_strategy().unwrap_or(Fit::Valid),
                        w,
                        h,
                        rotation,
                    )?
                }
            }
            ViewName::Equirect => {
                let radians = |[a, b]: [f64; 2]| (a.to_radians(), b.to_radians());
                let lon = radians(self.lon.unwrap_or([-180.0, 180.0]));
                let lat = radians(self.lat.unwrap_or([-90.0, 90.0]));
                let size = self.size.unwrap_or_else(|| {
                    let w = model.width().max(2);
                    let h = (w as f64 * (lat.1 - lat.0) / (lon.1 - lon.0))
                        .round()
                        .max(1.0) as u32;
                    Size {
                        width: w,
                        height: h,
                    }
                });
                View::equirect(lon, lat, size.width, size.height)?.rotated(rotation)
            }
            ViewName::Camera => self.camera_view()?.rotated(rotation),
            ViewName::Panoramic => {
                let (Some(rmin), Some(rmax)) = (self.rmin, self.rmax) else {
                    return Err(spec_err("--view panoramic needs --rmin and --rmax"));
                };
                let size = self.size.unwrap_or_else(|| Size {
                    width: (std::f64::consts::TAU * rmax).round().clamp(1.0, 65536.0) as u32,
                    height: (rmax - rmin).round().clamp(1.0, 65536.0) as u32,
                });
                View::panoramic(rmin, rmax, size.width, size.height)?
            }
        };
        Ok(vec![NamedView { name: None, view }])
    }
}

fn join(v: &[f64]) -> String {
    v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

/// The rotation of a view as the view JSON gives it.
#[derive(Serialize)]
struct RotationJson {
    frames: &'static str,
    matrix_rows: [[f64; 3]; 3],
    quaternion_xyzw: [f64; 4],
}

fn rows(m: glam::DMat3) -> [[f64; 3]; 3] {
    [
        m.row(0).to_array(),
        m.row(1).to_array(),
        m.row(2).to_array(),
    ]
}

/// The parameters of one view as a JSON object (keys in sorted order).
fn view_object(
    name: Option<&str>,
    view: &View,
    projection: Projection,
) -> BTreeMap<&'static str, Value> {
    let q = view.rotation.to_quat();
    let mut v: BTreeMap<&'static str, Value> = BTreeMap::new();
    v.insert("width", json!(view.width));
    v.insert("height", json!(view.height));
    v.insert("projection", json!(projection.name()));
    v.insert(
        "rotation_virtual_to_fisheye",
        json!(RotationJson {
            frames: "both OCamCalib camera axes: x down (rows), y right (columns), -z forward",
            matrix_rows: rows(view.rotation.matrix()),
            quaternion_xyzw: [q.x, q.y, q.z, q.w],
        }),
    );
    let mut put = |pairs: Vec<(&'static str, Value)>| v.extend(pairs);
    match view.kind {
        ViewKind::PerspectiveSf { .. } | ViewKind::Pinhole(_) => {
            let k = view.pinhole_intrinsics().unwrap_or_default();
            put(vec![
                ("kind", json!("perspective")),
                ("K", json!(rows(k.k()))),
                ("fx", json!(k.fx)),
                ("fy", json!(k.fy)),
                ("cx", json!(k.cx)),
                ("cy", json!(k.cy)),
                ("skew", json!(k.skew)),
                (
                    "axes",
                    json!("OpenCV: x right, y down, z forward; pixel centres at integers"),
                ),
                (
                    "sf",
                    match view.kind {
                        ViewKind::PerspectiveSf { sf } => json!(sf),
                        _ => Value::Null,
                    },
                ),
            ]);
        }
        ViewKind::Cylindrical { fx, fy, cx, cy } => put(vec![
            ("kind", json!("cylindrical")),
            ("fx_px_per_rad", json!(fx)),
            ("fy_px_per_unit_height", json!(fy)),
            ("cx", json!(cx)),
            ("cy", json!(cy)),
            (
                "model",
                json!(
                    "azimuth = (col - cx) / fx, height = (row - cy) / fy on a unit cylinder \
                     about the camera's y (down) axis"
                ),
            ),
        ]),
        ViewKind::Equirect {
            lon_min,
            lon_max,
            lat_min,
            lat_max,
        } => put(vec![
            ("kind", json!("equirect")),
            (
                "lon_deg",
                json!([lon_min.to_degrees(), lon_max.to_degrees()]),
            ),
            (
                "lat_deg",
                json!([lat_min.to_degrees(), lat_max.to_degrees()]),
            ),
            (
                "model",
                json!(
                    "lon = lon_min + (col + 0.5) dlon, lat = lat_max - (row + 0.5) dlat; lon 0, \
                     lat 0 = forward"
                ),
            ),
        ]),
        ViewKind::Camera(ref c) => put(vec![
            ("kind", json!("camera")),
            ("model", json!(c.kind().name())),
            (
                "params",
                Value::Object(
                    c.named_params()
                        .into_iter()
                        .map(|(n, v)| (n, json!(v)))
                        .collect(),
                ),
            ),
            (
                "axes",
                json!(
                    "the target camera's own: output pixel (row, col) looks along its \
                     cam2world(row, col), then the rotation"
                ),
            ),
        ]),
        ViewKind::Panoramic { rmin, rmax } => put(vec![
            ("kind", json!("panoramic")),
            ("rmin", json!(rmin)),
            ("rmax", json!(rmax)),
            (
                "model",
                json!("theta = -col / W 2 pi, rho = rmax - (rmax - rmin) / H row (OCamCalib)"),
            ),
        ]),
    }
    if let Some(n) = name {
        v.insert("name", json!(n));
    }
    v
}

/// The description of resolved views that `--view-json` writes: enough to use each output as
/// a camera downstream (K, rotation, window, model), pretty-printed with a final newline. One
/// unnamed view is one object; named views (faces) are `{"views": [...]}`, each with its
/// `name`. Keys are sorted; the format is extended, never changed.
///
/// ```
/// let model = omniwarp::assets::sample_camera();
/// let views = omniwarp::view::ViewSpec::default().resolve(&model)?;
/// let text = omniwarp::view::view_json(&views, omniwarp::Projection::Invpol)?;
/// let v: serde_json::Value = serde_json::from_str(&text)?;
/// assert_eq!(v["kind"], "perspective");
/// assert_eq!(v["sf"], 4.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn view_json(views: &[NamedView], projection: Projection) -> Result<String> {
    let mut list: Vec<_> = views
        .iter()
        .map(|v| view_object(v.name.as_deref(), &v.view, projection))
        .collect();
    let text = match views {
        [one] if one.name.is_none() => serde_json::to_string_pretty(&list.pop()),
        _ => {
            let mut all = BTreeMap::new();
            all.insert("views", list);
            serde_json::to_string_pretty(&all)
        }
    };
    text.map(|t| t + "\n")
        .map_err(|e| Error::param("view JSON", e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::de::value::{Error as ValueError, MapDeserializer};

    fn sample() -> Camera {
        crate::assets::sample_camera()
    }

    fn full() -> ViewSpec {
        ViewSpec {
            view: ViewName::Perspective,
            k: Some(vec![400.0, 410.0, 300.0, 200.0]),
            yaw: -10.0,
            faces: Some(vec!["front".into(), "up".into()]),
            size: Some(Size {
                width: 64,
                height: 48,
            }),
            method: Projection::Exact,
            ..Default::default()
        }
    }

    #[test]
    fn from_a_url_query() -> std::result::Result<(), serde_urlencoded::de::Error> {
        let q: ViewSpec = serde_urlencoded::from_str(
            "k=400,410,300,200&yaw=-10&faces=front,up&size=64x48&method=exact",
        )?;
        assert_eq!(q, full());
        let q: ViewSpec =
            serde_urlencoded::from_str("view=equirect&lon=-90,90&lat=-45.5,45&rotvec=0,0.1,0")?;
        assert_eq!(q.view, ViewName::Equirect);
        assert_eq!(q.lon, Some([-90.0, 90.0]));
        assert_eq!(q.lat, Some([-45.5, 45.0]));
        assert_eq!(q.rotvec, Some([0.0, 0.1, 0.0]));
        let q: ViewSpec = serde_urlencoded::from_str("view=panoramic&rmin=10&rmax=200.5")?;
        assert_eq!((q.rmin, q.rmax), (Some(10.0), Some(200.5)));
        let q: ViewSpec = serde_urlencoded::from_str("fit=all&balance=0.25&sf=3&hfov=90")?;
        assert_eq!(q.fit, Some(FitMode::All));
        assert_eq!(
            (q.balance, q.sf, q.hfov),
            (Some(0.25), Some(3.0), Some(90.0))
        );
        Ok(())
    }

    /// A flat string map, as axum's `Query<HashMap<String, String>>` holds it.
    #[test]
    fn from_a_flat_string_map() -> std::result::Result<(), ValueError> {
        let map: Vec<(String, String)> = [
            ("k", "400,410,300,200"),
            ("yaw", "-10"),
            ("faces", "front,up"),
            ("size", "64x48"),
            ("method", "exact"),
        ]
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
        let spec = ViewSpec::deserialize(MapDeserializer::new(map.into_iter()))?;
        assert_eq!(spec, full());
        Ok(())
    }

    /// Flattened into a larger query type (serde buffers the values as strings).
    #[test]
    fn flattened_into_a_query() -> std::result::Result<(), serde_urlencoded::de::Error> {
        #[derive(Deserialize)]
        struct Query {
            #[serde(flatten)]
            view: ViewSpec,
            interp: crate::Interp,
        }
        let q: Query = serde_urlencoded::from_str("interp=bicubic&hfov=120&yaw=5&lon=1,2")?;
        assert_eq!(q.interp, crate::Interp::Bicubic);
        assert_eq!((q.view.hfov, q.view.yaw), (Some(120.0), 5.0));
        assert_eq!(q.view.lon, Some([1.0, 2.0]));
        Ok(())
    }

    #[test]
    fn refuses_unknown_fields_and_bad_values() {
        for (query, want) in [
            ("bogus=1", "unknown field `bogus`"),
            (
                "view=sphere",
                "invalid view: \"sphere\" (use perspective, cylindrical, equirect, panoramic or camera)",
            ),
            ("sf=abc", "\"abc\" is not a number"),
            ("lon=1,2,3", "expected 2 comma-separated numbers, got 3"),
            (
                "size=0x10",
                "--size: \"0\" in \"0x10\" is not a size from 1 to 65536",
            ),
            ("method=fast", "invalid projection method"),
        ] {
            match serde_urlencoded::from_str::<ViewSpec>(query) {
                Err(e) => assert!(e.to_string().contains(want), "{query}: {e}"),
                Ok(s) => panic!("{query}: accepted as {s:?}"),
            }
        }
    }

    #[test]
    fn json_round_trip() -> std::result::Result<(), serde_json::Error> {
        let spec = full();
        let text = serde_json::to_string(&spec)?;
        assert_eq!(serde_json::from_str::<ViewSpec>(&text)?, spec);
        assert_eq!(
            serde_json::to_string(&ViewSpec::default())?,
            r#"{"view":"perspective","method":"invpol"}"#
        );
        Ok(())
    }

    fn spec_message(spec: &ViewSpec) -> String {
        match spec.resolve(&sample()) {
            Err(Error::Spec(m)) => m,
            other => panic!("{spec:?}: expected a spec error, got {other:?}"),
        }
    }

    /// The CLI's messages (its tests check them through the binary too).
    #[test]
    fn contradictions_are_spec_errors() {
        let d = ViewSpec::default;
        for (spec, want) in [
            (
                ViewSpec {
                    sf: Some(3.0),
                    hfov: Some(90.0),
                    ..d()
                },
                "choose one of --sf, --hfov/--vfov, --focal, --k, --fit/--balance",
            ),
            (
                ViewSpec {
                    view: ViewName::Cylindrical,
                    sf: Some(3.0),
                    ..d()
                },
                "--sf does not apply to --view cylindrical",
            ),
            (
                ViewSpec {
                    view: ViewName::Panoramic,
                    ..d()
                },
                "--view panoramic needs --rmin and --rmax",
            ),
            (
                ViewSpec {
                    hfov: Some(180.0),
                    ..d()
                },
                "--hfov 180: a perspective view takes less than 180 degrees",
            ),
            (
                ViewSpec {
                    sf: Some(-1.0),
                    ..d()
                },
                "--sf -1: must be > 0",
            ),
            (
                ViewSpec {
                    yaw: f64::NAN,
                    ..d()
                },
                "--yaw NaN: must be a finite number",
            ),
            (
                ViewSpec {
                    k: Some(vec![1.0, 2.0, 3.0]),
                    ..d()
                },
                "--k \"1,2,3\": expected 4 or 5 comma-separated numbers",
            ),
            (
                ViewSpec {
                    faces: Some(vec!["bogus".into()]),
                    ..d()
                },
                "--faces: unknown face \"bogus\" (use front, left, right, back, up, down or cube)",
            ),
            (
                ViewSpec {
                    view: ViewName::Equirect,
                    lon: Some([10.0, 5.0]),
                    ..d()
                },
                "invalid equirect window: longitude 10.000..5.000°",
            ),
        ] {
            let m = spec_message(&spec);
            assert!(m.starts_with(want), "{spec:?}: {m:?}, expected {want:?}");
        }
    }

    #[test]
    fn defaults_and_faces() -> Result<()> {
        let m = sample();
        let one = ViewSpec::default().resolve(&m)?;
        assert_eq!(one.len(), 1);
        assert_eq!(one[0].name, None);
        assert_eq!(
            one[0].view,
            View::perspective_sf(DEFAULT_SF, m.width(), m.height())?
        );
        let cube = ViewSpec {
            faces: Some(vec!["cube".into()]),
            ..Default::default()
        }
        .resolve(&m)?;
        let names: Vec<_> = cube
            .iter()
            .map(|v| v.name.as_deref().unwrap_or(""))
            .collect();
        assert_eq!(names, ["front", "left", "right", "back", "up", "down"]);
        let side = m.height() / 2;
        assert!(cube
            .iter()
            .all(|v| (v.view.width, v.view.height) == (side, side)));
        let text = view_json(&cube, Projection::Invpol)?;
        let value: Value =
            serde_json::from_str(&text).map_err(|e| Error::param("json", e.to_string()))?;
        assert_eq!(value["views"][1]["name"], "left");
        assert!(text.ends_with("}\n"));
        Ok(())
    }

    #[test]
    fn enum_spellings_round_trip() -> Result<()> {
        for v in ViewName::ALL {
            assert_eq!(v.to_string().parse::<ViewName>()?, v);
        }
        for v in FitMode::ALL {
            assert_eq!(v.to_string().parse::<FitMode>()?, v);
        }
        for v in Projection::ALL {
            assert_eq!(v.to_string().parse::<Projection>()?, v);
        }
        for v in crate::Interp::ALL {
            assert_eq!(v.to_string().parse::<crate::Interp>()?, v);
        }
        for v in crate::Border::ALL {
            assert_eq!(v.to_string().parse::<crate::Border>()?, v);
        }
        for v in crate::PixelFormat::ALL {
            assert_eq!(v.to_string().parse::<crate::PixelFormat>()?, v);
        }
        assert!("Bilinear".parse::<crate::Interp>().is_err());
        Ok(())
    }
}
