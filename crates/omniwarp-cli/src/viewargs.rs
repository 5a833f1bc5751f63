//! The output view on the command line: `--view` and its parameters, rotations, fit
//! strategies, named multi-views, and the side outputs (`--mask-out`, `--view-json`).

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use glam::DVec3;
use omniwarp::fit::{fit_view, Fit, FitKind};
use omniwarp::image::{ImageBuf, PixelFormat, RemapLut, NO_SOURCE};
use omniwarp::view::{rotation_from_rotvec, rotation_from_ypr};
use omniwarp::{OcamModel, Pinhole, Projection, View, ViewKind, SO3};
use serde_json::json;

use crate::warp::{parse_size, MethodArg, Size};
use crate::UsageError;

/// The kinds of output view.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum ViewName {
    /// A virtual pinhole camera (default; `--sf` is the OCamCalib-compatible one).
    #[default]
    Perspective,
    /// A cylinder around the virtual camera's vertical axis.
    Cylindrical,
    /// Longitude / latitude (the full 360 x 180 sphere by default).
    Equirect,
    /// The toolbox's polar unwrap around the centre (catadioptric cameras).
    Panoramic,
}

/// A fit strategy on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FitArg {
    /// Crop to the widest view with no empty pixel.
    Valid,
    /// Keep every pixel the lens sees (within 85° of the view's axis).
    All,
}

/// The output view.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// The kind of output view.
    #[arg(long = "view", value_enum, default_value_t)]
    kind: ViewName,
    /// Perspective: OCamCalib-compatible view with this zoom factor (focal length W/sf,
    /// principal point (H/2, W/2)); the toolbox's programs use 4, the default perspective.
    #[arg(long, value_name = "S", value_parser = positive_f64)]
    sf: Option<f64>,
    /// Perspective / cylindrical: horizontal field of view in degrees.
    #[arg(long, value_name = "DEG", value_parser = positive_f64)]
    hfov: Option<f64>,
    /// Perspective / cylindrical: vertical field of view in degrees.
    #[arg(long, value_name = "DEG", value_parser = positive_f64)]
    vfov: Option<f64>,
    /// Perspective / cylindrical: focal length in pixels (square pixels, centred).
    #[arg(long, value_name = "PX", value_parser = positive_f64)]
    focal: Option<f64>,
    /// Perspective: a full K as fx,fy,cx,cy[,skew] (cx = column, cy = row).
    #[arg(long, value_name = "FX,FY,CX,CY[,S]")]
    k: Option<String>,
    /// Perspective / cylindrical: choose the focal length: `valid` = no empty pixel, `all` =
    /// keep every pixel the lens sees (within 85° of the axis).
    #[arg(long, value_enum)]
    fit: Option<FitArg>,
    /// Perspective / cylindrical: 0 (= --fit valid) .. 1 (= --fit all), as OpenCV's balance.
    #[arg(long, value_name = "B", value_parser = unit_f64)]
    balance: Option<f64>,
    /// Virtual camera yaw in degrees (> 0 turns left), R = Rz(yaw) Ry(pitch) Rx(roll) in
    /// forward-left-up axes.
    #[arg(
        long,
        value_name = "DEG",
        allow_hyphen_values = true,
        default_value_t = 0.0,
        value_parser = finite_f64
    )]
    yaw: f64,
    /// Virtual camera pitch in degrees (> 0 looks down).
    #[arg(
        long,
        value_name = "DEG",
        allow_hyphen_values = true,
        default_value_t = 0.0,
        value_parser = finite_f64
    )]
    pitch: f64,
    /// Virtual camera roll in degrees (> 0 rolls right).
    #[arg(
        long,
        value_name = "DEG",
        allow_hyphen_values = true,
        default_value_t = 0.0,
        value_parser = finite_f64
    )]
    roll: f64,
    /// Virtual camera rotation vector x,y,z (radians, forward-left-up axes) instead of yaw,
    /// pitch, roll.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    rotvec: Option<String>,
    /// Equirect: longitude window MIN,MAX in degrees (default -180,180).
    #[arg(long, value_name = "MIN,MAX", allow_hyphen_values = true)]
    lon: Option<String>,
    /// Equirect: latitude window MIN,MAX in degrees (default -90,90).
    #[arg(long, value_name = "MIN,MAX", allow_hyphen_values = true)]
    lat: Option<String>,
    /// Panoramic: inner radius in pixels.
    #[arg(long, value_name = "R", value_parser = nonnegative_f64)]
    rmin: Option<f64>,
    /// Panoramic: outer radius in pixels.
    #[arg(long, value_name = "R", value_parser = positive_f64)]
    rmax: Option<f64>,
    /// Several perspective views at once, each to its own file (NAME appended to the output
    /// name): a comma list of front,left,right,back,up,down, or `cube` for all six faces.
    /// Each is a 90° view (or --hfov/--focal/--fit) turned from the --yaw/--pitch/--roll one.
    #[arg(long, value_name = "LIST")]
    faces: Option<String>,
    /// Output size WxH (width x height); default: the calibration's image size (equirect:
    /// width x width/2 for the full sphere; panoramic: 2 pi rmax x (rmax - rmin); faces: H x H/2).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    size: Option<Size>,
    /// How rays become fisheye pixels: the toolbox's invpol, or the exact inverse.
    #[arg(long, value_enum, default_value_t)]
    pub method: MethodArg,
    /// Also write which output pixels have a source (PNG, 255 = has one, 0 = none).
    #[arg(long, value_name = "FILE.png")]
    mask_out: Option<PathBuf>,
    /// Also write the view's parameters (K, rotation, window...) as JSON, so the output can be
    /// used as a camera downstream.
    #[arg(long, value_name = "FILE.json")]
    view_json: Option<PathBuf>,
}

/// A finite number (clap value parser: NaN and infinities are usage errors).
pub fn finite_f64(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err("must be a finite number".into()),
        Err(_) => Err("not a number".into()),
    }
}

/// A finite number > 0.
pub fn positive_f64(s: &str) -> Result<f64, String> {
    let v = finite_f64(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err("must be > 0".into())
    }
}

/// A finite number >= 0.
pub fn nonnegative_f64(s: &str) -> Result<f64, String> {
    let v = finite_f64(s)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err("must be >= 0".into())
    }
}

/// A number in 0..=1.
pub fn unit_f64(s: &str) -> Result<f64, String> {
    let v = finite_f64(s)?;
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err("must be in 0..1".into())
    }
}

fn numbers(flag: &str, s: &str, n: &[usize]) -> anyhow::Result<Vec<f64>> {
    let v: Option<Vec<f64>> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect();
    match v {
        Some(v) if n.contains(&v.len()) => Ok(v),
        _ => Err(UsageError(format!(
            "{flag} {s:?}: expected {} comma-separated numbers",
            n.iter()
                .map(|k| k.to_string())
                .collect::<Vec<_>>()
                .join(" or ")
        ))
        .into()),
    }
}

/// The six cube faces as (name, yaw, pitch) in degrees, forward-left-up.
const FACES: [(&str, f64, f64); 6] = [
    ("front", 0.0, 0.0),
    ("left", 90.0, 0.0),
    ("right", -90.0, 0.0),
    ("back", 180.0, 0.0),
    ("up", 0.0, -90.0),
    ("down", 0.0, 90.0),
];

impl ViewArgs {
    fn usage(msg: impl Into<String>) -> anyhow::Error {
        UsageError(msg.into()).into()
    }

    /// Flags given that do not belong to `kind`.
    fn check_flags(&self) -> anyhow::Result<()> {
        let given = |set: bool, flag: &str, kinds: &[ViewName]| {
            if set && !kinds.contains(&self.kind) {
                Err(Self::usage(format!(
                    "{flag} does not apply to --view {}",
                    self.kind
                        .to_possible_value()
                        .map(|v| v.get_name().to_string())
                        .unwrap_or_default()
                )))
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
        let rotated =
            self.yaw != 0.0 || self.pitch != 0.0 || self.roll != 0.0 || self.rotvec.is_some();
        given(rotated, "a rotation", &[Perspective, Cylindrical, Equirect])?;
        if self.rotvec.is_some() && (self.yaw != 0.0 || self.pitch != 0.0 || self.roll != 0.0) {
            return Err(Self::usage(
                "give --rotvec or --yaw/--pitch/--roll, not both",
            ));
        }
        let intrinsics = [
            self.sf.is_some(),
            self.hfov.is_some() || self.vfov.is_some(),
            self.focal.is_some(),
            self.k.is_some(),
            self.fit.is_some() || self.balance.is_some(),
        ];
        if intrinsics.iter().filter(|&&b| b).count() > 1 {
            return Err(Self::usage(
                "choose one of --sf, --hfov/--vfov, --focal, --k, --fit/--balance",
            ));
        }
        if self.fit.is_some() && self.balance.is_some() {
            return Err(Self::usage("give --fit or --balance, not both"));
        }
        let (hfov_max, what) = match self.kind {
            Cylindrical => (360.0, "a cylinder takes up to 360"),
            _ => (180.0, "a perspective view takes less than 180"),
        };
        if let Some(h) = self
            .hfov
            .filter(|&h| h > hfov_max || (h == 180.0 && hfov_max == 180.0))
        {
            return Err(Self::usage(format!("--hfov {h}: {what} degrees")));
        }
        if let Some(v) = self.vfov.filter(|&v| v >= 180.0) {
            return Err(Self::usage(format!(
                "--vfov {v}: must be less than 180 degrees"
            )));
        }
        if let (Some(a), Some(b)) = (self.rmin, self.rmax) {
            if a >= b {
                return Err(Self::usage(format!(
                    "--rmin {a} --rmax {b}: needs rmin < rmax"
                )));
            }
        }
        Ok(())
    }

    fn rotation(&self) -> anyhow::Result<SO3> {
        match &self.rotvec {
            Some(s) => {
                let v = numbers("--rotvec", s, &[3])?;
                Ok(rotation_from_rotvec(DVec3::new(v[0], v[1], v[2])))
            }
            None => Ok(rotation_from_ypr(
                self.yaw.to_radians(),
                self.pitch.to_radians(),
                self.roll.to_radians(),
            )),
        }
    }

    fn fit(&self) -> anyhow::Result<Option<Fit>> {
        Ok(match (self.fit, self.balance) {
            (Some(FitArg::Valid), _) => Some(Fit::Valid),
            (Some(FitArg::All), _) => Some(Fit::All),
            (None, Some(b)) if (0.0..=1.0).contains(&b) => Some(Fit::Balance(b)),
            (None, Some(b)) => return Err(Self::usage(format!("--balance {b}: must be in 0..1"))),
            (None, None) => None,
        })
    }

    fn degrees(&self, flag: &str, v: Option<f64>) -> anyhow::Result<Option<f64>> {
        match v {
            Some(d) if d > 0.0 && d.is_finite() => Ok(Some(d.to_radians())),
            Some(d) => Err(Self::usage(format!("{flag} {d}: must be > 0 degrees"))),
            None => Ok(None),
        }
    }

    fn perspective(&self, model: &OcamModel, size: Size, rotation: SO3) -> anyhow::Result<View> {
        let (w, h) = (size.width, size.height);
        if let Some(fit) = self.fit()? {
            return Ok(fit_view(model, FitKind::Perspective, fit, w, h, rotation)?);
        }
        let view = if let Some(sf) = self.sf {
            View::perspective_sf(sf, w, h)?
        } else if let Some(hfov) = self.degrees("--hfov", self.hfov)? {
            View::pinhole(Pinhole::from_hfov(w, h, hfov)?, w, h)?
        } else if let Some(vfov) = self.degrees("--vfov", self.vfov)? {
            View::pinhole(Pinhole::from_vfov(w, h, vfov)?, w, h)?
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
        } else if let Some(k) = &self.k {
            let v = numbers("--k", k, &[4, 5])?;
            let k = Pinhole {
                fx: v[0],
                fy: v[1],
                cx: v[2],
                cy: v[3],
                skew: v.get(4).copied().unwrap_or(0.0),
            };
            View::pinhole(Pinhole::from_k(k.k())?, w, h)?
        } else {
            View::perspective_sf(crate::warp::DEFAULT_SF, w, h)?
        };
        Ok(view.rotated(rotation))
    }

    fn window(
        &self,
        flag: &str,
        s: &Option<String>,
        default: (f64, f64),
    ) -> anyhow::Result<(f64, f64)> {
        match s {
            Some(s) => {
                let v = numbers(flag, s, &[2])?;
                Ok((v[0].to_radians(), v[1].to_radians()))
            }
            None => Ok((default.0.to_radians(), default.1.to_radians())),
        }
    }

    /// The views to render, each with its name (`None` for a single view). A view parameter
    /// the library refuses (an equirect window, a field of view, a size) is a usage error.
    pub fn views(&self, model: &OcamModel) -> anyhow::Result<Vec<(Option<String>, View)>> {
        let views =
            self.views_unchecked(model)
                .map_err(|e| match e.downcast_ref::<omniwarp::Error>() {
                    Some(lib @ omniwarp::Error::InvalidParameter { .. }) => {
                        Self::usage(lib.to_string())
                    }
                    _ => e,
                })?;
        for (_, v) in &views {
            v.validate().map_err(|e| Self::usage(e.to_string()))?;
        }
        Ok(views)
    }

    fn views_unchecked(&self, model: &OcamModel) -> anyhow::Result<Vec<(Option<String>, View)>> {
        self.check_flags()?;
        let rotation = self.rotation()?;
        let calib = Size {
            width: model.width,
            height: model.height,
        };
        let view = match self.kind {
            ViewName::Perspective if self.faces.is_some() => {
                let list = self.faces.as_deref().unwrap_or_default();
                let names: Vec<&str> = if list == "cube" {
                    FACES.iter().map(|f| f.0).collect()
                } else {
                    list.split(',').map(str::trim).collect()
                };
                let side = (model.height / 2).max(1);
                let size = self.size.unwrap_or(Size {
                    width: side,
                    height: side,
                });
                let mut out = vec![];
                for name in names {
                    let (_, yaw, pitch) = FACES.iter().find(|f| f.0 == name).ok_or_else(|| {
                        Self::usage(format!(
                            "--faces: unknown face {name:?} (use front, left, right, back, up, down or cube)"
                        ))
                    })?;
                    let face =
                        rotation * rotation_from_ypr(yaw.to_radians(), pitch.to_radians(), 0.0);
                    let v = if self.sf.is_none()
                        && self.hfov.is_none()
                        && self.vfov.is_none()
                        && self.focal.is_none()
                        && self.k.is_none()
                        && self.fit()?.is_none()
                    {
                        View::pinhole(
                            Pinhole::from_hfov(size.width, size.height, 90f64.to_radians())?,
                            size.width,
                            size.height,
                        )?
                        .rotated(face)
                    } else {
                        self.perspective(model, size, face)?
                    };
                    out.push((Some(name.to_string()), v));
                }
                return Ok(out);
            }
            ViewName::Perspective => {
                self.perspective(model, self.size.unwrap_or(calib), rotation)?
            }
            ViewName::Cylindrical => {
                let size = self.size.unwrap_or(calib);
                let (w, h) = (size.width, size.height);
                if let Some(hfov) = self.degrees("--hfov", self.hfov)? {
                    View::cylindrical(hfov, self.degrees("--vfov", self.vfov)?, w, h)?
                        .rotated(rotation)
                } else if let Some(f) = self.focal {
                    View::cylindrical(w as f64 / f, None, w, h)?.rotated(rotation)
                } else if self.vfov.is_some() {
                    return Err(Self::usage(
                        "--vfov with --view cylindrical needs --hfov too",
                    ));
                } else {
                    fit_view(
                        model,
                        FitKind::Cylindrical,
                        self.fit()?.unwrap_or(Fit::Valid),
                        w,
                        h,
                        rotation,
                    )?
                }
            }
            ViewName::Equirect => {
                let lon = self.window("--lon", &self.lon, (-180.0, 180.0))?;
                let lat = self.window("--lat", &self.lat, (-90.0, 90.0))?;
                let size = self.size.unwrap_or_else(|| {
                    let w = model.width.max(2);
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
            ViewName::Panoramic => {
                let (Some(rmin), Some(rmax)) = (self.rmin, self.rmax) else {
                    return Err(Self::usage("--view panoramic needs --rmin and --rmax"));
                };
                let size = self.size.unwrap_or_else(|| Size {
                    width: (std::f64::consts::TAU * rmax).round().clamp(1.0, 65536.0) as u32,
                    height: (rmax - rmin).round().clamp(1.0, 65536.0) as u32,
                });
                View::panoramic(rmin, rmax, size.width, size.height)?
            }
        };
        Ok(vec![(None, view)])
    }

    /// Sets the output size used when `--size` was not given (`stream`: the frame size).
    pub fn default_size(&mut self, width: u32, height: u32) {
        self.size.get_or_insert(Size { width, height });
    }

    /// Whether `--mask-out` or `--view-json` was asked for.
    pub fn wants_side_outputs(&self) -> bool {
        self.mask_out.is_some() || self.view_json.is_some()
    }

    /// The projection method.
    pub fn projection(&self) -> Projection {
        self.method.into()
    }

    /// The paths `--mask-out` and `--view-json` will write for views named `names`, each
    /// with its flag (for [`omniwarp::io::outputs::check_outputs`]).
    pub fn side_output_paths(&self, names: &[Option<String>]) -> Vec<(PathBuf, &'static str)> {
        let mut out = vec![];
        if let Some(path) = &self.mask_out {
            for name in names {
                out.push((suffixed(path, name.as_deref()), "--mask-out"));
            }
        }
        if let Some(path) = &self.view_json {
            out.push((path.clone(), "--view-json"));
        }
        out
    }

    /// Stages `--mask-out` and `--view-json` for `views` (with their LUTs), names suffixed, in
    /// `staged` (written when the command commits).
    pub fn stage_side_outputs(
        &self,
        model: &OcamModel,
        views: &[(Option<String>, View, &RemapLut)],
        staged: &mut omniwarp::io::outputs::Staged,
    ) -> anyhow::Result<()> {
        if let Some(path) = &self.mask_out {
            for (name, _, lut) in views {
                let out = suffixed(path, name.as_deref());
                let bytes = omniwarp::io::image::encode_for_path(
                    &mask(model, lut)?,
                    &out,
                    omniwarp::io::image::FileLayout::AsIs,
                )?;
                staged.add(&out, &bytes)?;
            }
        }
        if let Some(path) = &self.view_json {
            let list: Vec<serde_json::Value> = views
                .iter()
                .map(|(name, view, _)| view_json(name.as_deref(), view, self.projection()))
                .collect();
            let value = if list.len() == 1 && views[0].0.is_none() {
                list.into_iter().next().unwrap_or_default()
            } else {
                json!({ "views": list })
            };
            let text = serde_json::to_string_pretty(&value)? + "\n";
            staged.add(path, text.as_bytes())?;
        }
        Ok(())
    }
}

/// `out.png` + `left` -> `out_left.png`; unchanged without a name.
pub fn suffixed(path: &Path, name: Option<&str>) -> PathBuf {
    match name {
        None => path.to_path_buf(),
        Some(n) => {
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let ext = path
                .extension()
                .map(|e| format!(".{}", e.to_string_lossy()))
                .unwrap_or_default();
            path.with_file_name(format!("{stem}_{n}{ext}"))
        }
    }
}

/// 255 where the output pixel's source lies inside the fisheye image, 0 elsewhere.
pub fn mask(model: &OcamModel, lut: &RemapLut) -> anyhow::Result<ImageBuf> {
    let (w, h) = (model.width as f32 - 1.0, model.height as f32 - 1.0);
    let data = lut
        .map
        .iter()
        .map(|&[c, r]| {
            let inside = c != NO_SOURCE && c >= 0.0 && r >= 0.0 && c <= w && r <= h;
            if inside {
                255
            } else {
                0
            }
        })
        .collect();
    Ok(ImageBuf::from_bytes(
        lut.width,
        lut.height,
        PixelFormat::Gray8,
        data,
    )?)
}

/// The parameters of a view as JSON: enough to use the output as a camera downstream.
pub fn view_json(name: Option<&str>, view: &View, projection: Projection) -> serde_json::Value {
    let r = view.rotation.matrix();
    let rows = |m: glam::DMat3| {
        [
            m.row(0).to_array(),
            m.row(1).to_array(),
            m.row(2).to_array(),
        ]
    };
    let q = view.rotation.to_quat();
    let mut v = json!({
        "width": view.width,
        "height": view.height,
        "projection": format!("{projection:?}").to_lowercase(),
        "rotation_virtual_to_fisheye": {
            "matrix_rows": rows(r),
            "quaternion_xyzw": [q.x, q.y, q.z, q.w],
            "frames": "both OCamCalib camera axes: x down (rows), y right (columns), -z forward",
        },
    });
    let kind = match view.kind {
        ViewKind::PerspectiveSf { .. } | ViewKind::Pinhole(_) => {
            let k = view.pinhole_intrinsics().unwrap_or_default();
            json!({
                "kind": "perspective",
                "K": rows(k.k()),
                "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy, "skew": k.skew,
                "axes": "OpenCV: x right, y down, z forward; pixel centres at integers",
                "sf": match view.kind { ViewKind::PerspectiveSf { sf } => json!(sf), _ => json!(null) },
            })
        }
        ViewKind::Cylindrical { fx, fy, cx, cy } => json!({
            "kind": "cylindrical",
            "fx_px_per_rad": fx, "fy_px_per_unit_height": fy, "cx": cx, "cy": cy,
            "model": "azimuth = (col - cx) / fx, height = (row - cy) / fy on a unit cylinder about the camera's y (down) axis",
        }),
        ViewKind::Equirect {
            lon_min,
            lon_max,
            lat_min,
            lat_max,
        } => json!({
            "kind": "equirect",
            "lon_deg": [lon_min.to_degrees(), lon_max.to_degrees()],
            "lat_deg": [lat_min.to_degrees(), lat_max.to_degrees()],
            "model": "lon = lon_min + (col + 0.5) dlon, lat = lat_max - (row + 0.5) dlat; lon 0, lat 0 = forward",
        }),
        ViewKind::Panoramic { rmin, rmax } => json!({
            "kind": "panoramic", "rmin": rmin, "rmax": rmax,
            "model": "theta = -col / W 2 pi, rho = rmax - (rmax - rmin) / H row (OCamCalib)",
        }),
    };
    if let (Some(obj), Some(k)) = (v.as_object_mut(), kind.as_object()) {
        obj.extend(k.clone());
        if let Some(n) = name {
            obj.insert("name".into(), json!(n));
        }
    }
    v
}
