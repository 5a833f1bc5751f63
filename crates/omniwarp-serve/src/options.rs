//! The CLI's view and sampling options (`omniwarp undistort`), as the query string of
//! `/undistort` and `/lut` spells them: a private copy of the CLI's clap definitions, so that
//! the service accepts and refuses the same values as the CLI.
//!
//! Temporary: the library's serde `ViewSpec` replaces this file once it lands.

use clap::{Args, ValueEnum};
use glam::DVec3;
use omniwarp::fit::{fit_view, Fit, FitKind};
use omniwarp::image::{Border, Interp, SampleOptions};
use omniwarp::view::{rotation_from_rotvec, rotation_from_ypr};
use omniwarp::{OcamModel, Pinhole, Projection, View, SO3};

/// A usage error found after parsing (conflicting or irrelevant options).
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

fn usage(msg: impl Into<String>) -> anyhow::Error {
    UsageError(msg.into()).into()
}

/// `WxH`, width first, as in ffmpeg and ImageMagick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
}

/// Parses `WxH` (each side 1..=MAX_SIDE, the product within MAX_PIXELS).
pub fn parse_size(s: &str) -> Result<Size, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{s:?} is not WxH (e.g. 640x480: 640 wide, 480 high)"))?;
    let side = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|&n| n > 0 && n <= omniwarp::image::MAX_SIDE)
            .ok_or_else(|| {
                format!(
                    "{v:?} in {s:?} is not a size from 1 to {}",
                    omniwarp::image::MAX_SIDE
                )
            })
    };
    let size = Size {
        width: side(w)?,
        height: side(h)?,
    };
    let pixels = u64::from(size.width) * u64::from(size.height);
    if pixels > omniwarp::image::MAX_PIXELS {
        return Err(format!(
            "{s:?} is {pixels} pixels, more than the limit of {}",
            omniwarp::image::MAX_PIXELS
        ));
    }
    Ok(size)
}

/// `world2cam` method on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum MethodArg {
    /// The toolbox's inverse polynomial.
    #[default]
    Invpol,
    /// The exact inverse of cam2world.
    Exact,
}

impl From<MethodArg> for Projection {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Invpol => Projection::Invpol,
            MethodArg::Exact => Projection::Exact,
        }
    }
}

/// The toolbox's default zoom factor.
pub const DEFAULT_SF: f64 = 4.0;

/// Interpolation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum InterpArg {
    /// Nearest neighbour.
    Nearest,
    /// Bilinear.
    #[default]
    Bilinear,
    /// Bicubic.
    Bicubic,
}

/// Border mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum BorderArg {
    /// The --fill value.
    #[default]
    Constant,
    /// The nearest edge pixel.
    Replicate,
    /// Mirrored, edge repeated (OpenCV BORDER_REFLECT).
    Reflect,
    /// Leave the output pixel (the fill value on a new output).
    Transparent,
}

/// How the source is sampled.
#[derive(Debug, Args)]
pub struct SampleArgs {
    /// Interpolation.
    #[arg(long, value_enum, default_value_t)]
    interp: InterpArg,
    /// What samples outside the source read.
    #[arg(long, value_enum, default_value_t)]
    border: BorderArg,
    /// The constant border value in the image's units (0..255 for 8-bit): one value, or one per
    /// channel separated by commas (grey + alpha images take the RGBA form G,G,G,A).
    #[arg(long, value_name = "V", default_value = "0")]
    fill: String,
}

impl SampleArgs {
    /// The library's sampling options.
    pub fn options(&self) -> anyhow::Result<SampleOptions> {
        let vals: Vec<f64> = self
            .fill
            .split(',')
            .map(|v| v.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect::<Option<_>>()
            .ok_or_else(|| {
                usage(format!(
                    "--fill {:?}: expected finite numbers separated by commas",
                    self.fill
                ))
            })?;
        if let Some(v) = vals.iter().find(|v| !(0.0..=65535.0).contains(*v)) {
            return Err(usage(format!(
                "--fill {v}: must be in 0..255 (8-bit) or 0..65535 (16-bit)"
            )));
        }
        let fill = match vals[..] {
            [v] => [v; 4],
            [a, b, c] => [a, b, c, 255.0],
            [a, b, c, d] => [a, b, c, d],
            _ => {
                return Err(usage(format!(
                    "--fill {:?}: give 1, 3 or 4 values",
                    self.fill
                )))
            }
        };
        Ok(SampleOptions {
            interp: match self.interp {
                InterpArg::Nearest => Interp::Nearest,
                InterpArg::Bilinear => Interp::Bilinear,
                InterpArg::Bicubic => Interp::Bicubic,
            },
            border: match self.border {
                BorderArg::Constant => Border::Constant,
                BorderArg::Replicate => Border::Replicate,
                BorderArg::Reflect => Border::Reflect,
                BorderArg::Transparent => Border::Transparent,
            },
            fill,
        })
    }
}

/// Output file format of names that omniwarp chooses (`--out-dir`, or the default name).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum FormatArg {
    /// Lossless, 8 or 16 bits, gray, RGB or RGBA.
    #[default]
    Png,
    /// 8-bit gray or RGB only (16-bit or alpha images fail, listed).
    #[value(alias = "jpg")]
    Jpeg,
    /// Lossless, 8 or 16 bits, gray, RGB or RGBA.
    #[value(alias = "tif")]
    Tiff,
}

impl FormatArg {
    /// The `image` crate's format.
    pub fn image_format(self) -> image::ImageFormat {
        match self {
            FormatArg::Png => image::ImageFormat::Png,
            FormatArg::Jpeg => image::ImageFormat::Jpeg,
            FormatArg::Tiff => image::ImageFormat::Tiff,
        }
    }
}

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
    /// Output size WxH (width x height); default: the calibration's image size (equirect:
    /// width x width/2 for the full sphere; panoramic: 2 pi rmax x (rmax - rmin)).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    size: Option<Size>,
    /// How rays become fisheye pixels: the toolbox's invpol, or the exact inverse.
    #[arg(long, value_enum, default_value_t)]
    pub method: MethodArg,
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

impl ViewArgs {
    fn usage(msg: impl Into<String>) -> anyhow::Error {
        usage(msg)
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
            View::perspective_sf(DEFAULT_SF, w, h)?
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

    /// The projection method.
    pub fn projection(&self) -> Projection {
        self.method.into()
    }
}
