//! The output view on the command line: `--view` and its parameters as clap flags, turned
//! into the library's [`ViewSpec`] (which resolves, checks and describes the views), and the
//! side outputs (`--mask-out`, `--view-json`).

use std::path::PathBuf;

use clap::Args;
use omniwarp::io::outputs::SideOutputs;
use omniwarp::view::{FitMode, ViewName, ViewSpec};
use omniwarp::{Camera, Projection, View};

use crate::warp::{choice, parse_size, Size};
use crate::UsageError;

/// The output view.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// The kind of output view.
    #[arg(long = "view", value_parser = choice::<ViewName>(), default_value_t)]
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
    #[arg(long, value_parser = choice::<FitMode>())]
    fit: Option<FitMode>,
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
    /// Camera: the target camera's calibration (any model and format `calib` reads); the
    /// output is what it would see, at its size (--size resamples it, same aspect ratio).
    #[arg(long, value_name = "FILE")]
    view_calib: Option<PathBuf>,
    /// Output size WxH (width x height); default: the calibration's image size (equirect:
    /// width x width/2 for the full sphere; panoramic: 2 pi rmax x (rmax - rmin); faces: H x H/2).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    size: Option<Size>,
    #[arg(long, help = crate::calib::METHOD_HELP, value_parser = choice::<Projection>())]
    method: Option<Projection>,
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

/// `s` as `n` comma-separated finite numbers (one of the counts in `n`), or a usage error
/// naming `flag` and quoting `s`.
pub fn numbers(flag: &str, s: &str, n: &[usize]) -> Result<Vec<f64>, UsageError> {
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
        ))),
    }
}

/// A library error as the CLI reports it: a [`omniwarp::Error::Spec`] (the caller's
/// mistake) is a usage error (exit status 2), anything else exits 1.
pub fn usage_if_spec(e: omniwarp::Error) -> anyhow::Error {
    match e {
        omniwarp::Error::Spec(msg) => UsageError(msg).into(),
        other => other.into(),
    }
}

impl ViewArgs {
    /// The flags as the library's [`ViewSpec`]. A list flag that does not parse is a usage
    /// error, reported after the spec's own checks (so `--lon` with `--view perspective`
    /// says it does not apply, whatever its value).
    pub fn spec(&self) -> anyhow::Result<ViewSpec> {
        let mut bad: Option<UsageError> = None;
        let mut list = |flag: &str, s: &Option<String>, n: &[usize], stand_in: &[f64]| {
            s.as_deref().map(|s| match numbers(flag, s, n) {
                Ok(v) => v,
                Err(e) => {
                    bad.get_or_insert(e);
                    stand_in.to_vec()
                }
            })
        };
        let rotvec = list("--rotvec", &self.rotvec, &[3], &[0.0; 3]);
        let k = list("--k", &self.k, &[4, 5], &[1.0, 1.0, 0.0, 0.0]);
        let lon = list("--lon", &self.lon, &[2], &[-180.0, 180.0]);
        let lat = list("--lat", &self.lat, &[2], &[-90.0, 90.0]);
        let mut spec = ViewSpec {
            view: self.kind,
            sf: self.sf,
            hfov: self.hfov,
            vfov: self.vfov,
            focal: self.focal,
            k,
            fit: self.fit,
            balance: self.balance,
            yaw: self.yaw,
            pitch: self.pitch,
            roll: self.roll,
            rotvec: rotvec.map(|v| [v[0], v[1], v[2]]),
            lon: lon.map(|v| [v[0], v[1]]),
            lat: lat.map(|v| [v[0], v[1]]),
            rmin: self.rmin,
            rmax: self.rmax,
            faces: self
                .faces
                .as_ref()
                .map(|f| f.split(',').map(str::to_string).collect()),
            view_calib: self.view_calib.clone(),
            view_camera: None,
            target: None,
            size: self.size,
            // Carried, not used to resolve the views: `projection` decides it per camera.
            method: self.method.unwrap_or_default(),
        };
        spec.validate().map_err(usage_if_spec)?;
        if let Some(e) = bad {
            return Err(e.into());
        }
        // The camera view's target, read once the flags are known to go together (a file
        // that cannot be read is bad data: exit 1).
        if let Some(path) = &spec.view_calib {
            spec.target = Some(std::sync::Arc::new(omniwarp::io::read_camera(path)?));
        }
        Ok(spec)
    }

    /// The views to render, each with its name (`None` for a single view), as the library
    /// resolves them; anything the user got wrong is a usage error.
    pub fn views(&self, model: &Camera) -> anyhow::Result<Vec<(Option<String>, View)>> {
        let views = self.spec()?.resolve(model).map_err(usage_if_spec)?;
        Ok(views.into_iter().map(|v| (v.name, v.view)).collect())
    }

    /// Sets the output size used when `--size` was not given (`stream`: the frame size);
    /// not for the camera view, whose size is its target camera's.
    pub fn default_size(&mut self, width: u32, height: u32) {
        if self.kind != ViewName::Camera {
            self.size.get_or_insert(Size { width, height });
        }
    }

    /// `--mask-out` and `--view-json`.
    pub fn side_outputs(&self) -> SideOutputs {
        SideOutputs {
            mask: self.mask_out.clone(),
            view_json: self.view_json.clone(),
        }
    }

    /// The projection method for `model` ([`crate::calib::projection_for`]): a usage error
    /// for `--method invpol` on a model other than OCamCalib.
    pub fn projection(&self, model: &Camera) -> Result<Projection, UsageError> {
        crate::calib::projection_for(self.method, model, "the calibration")
    }
}
