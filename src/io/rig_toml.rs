//! The rig file (TOML): cameras with their calibrations and poses, the outputs, the blend.
//!
//! ```toml
//! [[camera]]
//! name = "front"
//! calib = "front.txt"            # any calibration file (crate::io::calib), relative to this file
//! camera = "cam1"                # optional: the camera of a multi-camera file (as --camera)
//! calib_model = "kb4"            # optional: the model, where the file leaves it open (as --calib-model)
//! max_off_axis_deg = 95          # optional: the image circle (default: the calibration's FOV)
//! [camera.camera_to_vehicle]     # or [camera.vehicle_to_camera]: P_C = R P_V + t
//! axes = "flu"                   # camera axes: "ocamcalib" (default), "opencv" or "flu"
//! translation = [2.0, 0.0, 1.0]  # metres
//! ypr_deg = [0, 30, 0]           # or rotvec = [..] (rad), quat_xyzw = [..], rotation = [[..]x3]
//! # or instead of translation + rotation: matrix = [[r00, r01, r02, tx], .., [0, 0, 0, 1]]
//!
//! [birdseye]                     # optional; every key optional
//! z = 0.0                        # the ground plane z = const in the vehicle frame
//! x = [-6, 6]                    # forward extent (metres); y = [-5, 5] lateral (left > 0)
//! pixels_per_metre = 40          # or size = [width, height]
//!
//! [surround]                     # optional; every key optional
//! projection = "equirect"        # or "cylindrical"
//! centre = [0, 0, 1]             # vehicle frame (default: the mean camera centre)
//! radius = 10                    # metres (DEFAULT_SURROUND_RADIUS_M)
//! lon_deg = [-180, 180]          # azimuth, 0 = forward, > 0 to the right
//! lat_deg = [-90, 90]            # elevation
//! pixels_per_degree = 4          # or size = [width, height]
//!
//! [blend]                        # optional
//! feather_px = 16
//! angle_power = 4
//! ```
//!
//! Axes of a pose's camera frame: `ocamcalib` (x down the rows, y along the columns, optical
//! axis −z), `opencv` (x right, y down, looking along +z) or `flu` (looking along +x, y left,
//! z up: with `camera_to_vehicle` and `ypr_deg` the command line's yaw/pitch/roll, so
//! `ypr_deg = [90, 30, 0]` looks left and 30° down). The rotation forms: `rotvec` (axis times
//! angle, radians), `ypr_deg` (R = Rz(yaw) Ry(pitch) Rx(roll), degrees), `quat_xyzw`
//! (normalised), `rotation` (3x3, rows as written, orthonormal), or the 4x4 `matrix` (rows as
//! written: rotation and translation, last row 0 0 0 1). Every error names the file and the key.

use std::path::{Path, PathBuf};

use glam::{DMat3, DMat4, DQuat, DVec3, DVec4};
use serde::{Deserialize, Deserializer};

use crate::error::{Error, Result};
use crate::lie::{ocam_from_opencv, CameraPose, SE3, SO3};
use crate::rig::{
    Birdseye, BlendOptions, Rig, RigCamera, Surround, SurroundProjection,
    DEFAULT_PIXELS_PER_DEGREE, DEFAULT_PIXELS_PER_METRE, DEFAULT_SURROUND_RADIUS_M,
};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RigToml {
    camera: Vec<CameraToml>,
    birdseye: Option<BirdseyeToml>,
    surround: Option<SurroundToml>,
    blend: Option<BlendToml>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraToml {
    name: String,
    calib: PathBuf,
    #[serde(default, deserialize_with = "camera_name")]
    camera: Option<String>,
    calib_model: Option<crate::camera::ModelKind>,
    max_off_axis_deg: Option<f64>,
    camera_to_vehicle: Option<PoseToml>,
    vehicle_to_camera: Option<PoseToml>,
}

#[derive(Debug, Deserialize, Clone, Copy, Default, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum Axes {
    #[default]
    Ocamcalib,
    Opencv,
    Flu,
}

/// A camera's `camera` key: a name (`"cam1"`) or a number (basalt's index, COLMAP's id).
fn camera_name<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Option<String>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum NameOrNumber {
        Name(String),
        Number(i64),
    }
    match Option::<NameOrNumber>::deserialize(d) {
        Ok(v) => Ok(v.map(|v| match v {
            NameOrNumber::Name(s) => s,
            NameOrNumber::Number(n) => n.to_string(),
        })),
        Err(_) => Err(serde::de::Error::custom(
            "camera: expected a camera name (\"cam1\") or number (1)",
        )),
    }
}

/// An array of exactly N values (TOML's fixed-size arrays would silently drop extra ones).
fn exact_1d<'de, D, T, const N: usize>(d: D) -> std::result::Result<Option<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    use serde::de::Error as _;
    let Some(v) = Option::<Vec<T>>::deserialize(d)? else {
        return Ok(None);
    };
    let n = v.len();
    <[T; N]>::try_from(v)
        .map(Some)
        .map_err(|_| D::Error::custom(format!("expected {N} values, found {n}")))
}

/// An R x C matrix (rows of exactly C numbers), refusing any other shape.
fn exact_2d<'de, D, const R: usize, const C: usize>(
    d: D,
) -> std::result::Result<Option<[[f64; C]; R]>, D::Error>
where
    D: Deserializer<'de>,
{
    use serde::de::Error as _;
    let Some(rows) = Option::<Vec<Vec<f64>>>::deserialize(d)? else {
        return Ok(None);
    };
    let shape = || {
        format!(
            "expected a {R}x{C} matrix, found {} rows of {}",
            rows.len(),
            rows.iter()
                .map(|r| r.len().to_string())
                .collect::<Vec<_>>()
                .join("/")
        )
    };
    if rows.len() != R || rows.iter().any(|r| r.len() != C) {
        return Err(D::Error::custom(shape()));
    }
    let mut m = [[0.0; C]; R];
    for (dst, src) in m.iter_mut().zip(&rows) {
        dst.copy_from_slice(src);
    }
    Ok(Some(m))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseToml {
    #[serde(default)]
    axes: Axes,
    #[serde(default, deserialize_with = "exact_1d")]
    translation: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_1d")]
    rotvec: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_1d")]
    ypr_deg: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_1d")]
    quat_xyzw: Option<[f64; 4]>,
    #[serde(default, deserialize_with = "exact_2d")]
    rotation: Option<[[f64; 3]; 3]>,
    #[serde(default, deserialize_with = "exact_2d")]
    matrix: Option<[[f64; 4]; 4]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BirdseyeToml {
    z: Option<f64>,
    #[serde(default, deserialize_with = "exact_1d")]
    x: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "exact_1d")]
    y: Option<[f64; 2]>,
    pixels_per_metre: Option<f64>,
    #[serde(default, deserialize_with = "exact_1d")]
    size: Option<[u32; 2]>,
}

#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum ProjectionToml {
    Equirect,
    Cylindrical,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SurroundToml {
    projection: Option<ProjectionToml>,
    #[serde(default, deserialize_with = "exact_1d")]
    centre: Option<[f64; 3]>,
    radius: Option<f64>,
    #[serde(default, deserialize_with = "exact_1d")]
    lon_deg: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "exact_1d")]
    lat_deg: Option<[f64; 2]>,
    pixels_per_degree: Option<f64>,
    #[serde(default, deserialize_with = "exact_1d")]
    size: Option<[u32; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BlendToml {
    feather_px: Option<f64>,
    angle_power: Option<f64>,
}

/// Largest rig file read, in bytes (a rig of dozens of cameras is a few KiB).
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// Reads a rig file (at most [`MAX_FILE_BYTES`], UTF-8); calibration paths are relative to its folder.
pub fn read(path: impl AsRef<Path>) -> Result<Rig> {
    let path = path.as_ref();
    let text = super::read_text(path, MAX_FILE_BYTES).map_err(|e| match e {
        // As before: the OS error names the file once.
        super::TextFileError::Io(error) => Error::Io {
            path: path.to_path_buf(),
            error,
        },
        other => Error::RigFile {
            path: path.to_path_buf(),
            line: None,
            msg: other.message("rig file"),
        },
    })?;
    let base = path.parent().unwrap_or(Path::new("."));
    parse_str(&text, path, base)
}

/// The 1-based line of byte `offset` of `text`.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Parses rig-file text (`source` names it in errors); calibration paths are relative to
/// `base`.
pub fn parse_str(text: &str, source: impl AsRef<Path>, base: impl AsRef<Path>) -> Result<Rig> {
    // A UTF-8 byte order mark is not TOML.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let source = source.as_ref();
    let bad = |msg: String| Error::RigFile {
        path: source.to_path_buf(),
        line: None,
        msg,
    };
    let doc: RigToml = toml::from_str(text).map_err(|e| Error::RigFile {
        path: source.to_path_buf(),
        line: e.span().map(|s| line_of(text, s.start)),
        msg: e.message().trim().to_string(),
    })?;
    if doc.camera.is_empty() {
        return Err(bad("no [[camera]] entries".into()));
    }
    let mut cameras: Vec<RigCamera> = Vec::with_capacity(doc.camera.len());
    for (i, c) in doc.camera.iter().enumerate() {
        let key = format!("camera[{i}] `{}`", c.name);
        if cameras.iter().any(|o| o.name == c.name) {
            return Err(bad(format!("{key}: name: another camera has this name")));
        }
        let pose = match (&c.camera_to_vehicle, &c.vehicle_to_camera) {
            (Some(p), None) => pose(p).map(|(se3, axes)| {
                CameraPose::from_camera_to_vehicle(se3).with_camera_axes(ocam_from(axes))
            }),
            (None, Some(p)) => pose(p).map(|(se3, axes)| {
                CameraPose::from_vehicle_to_camera(se3).with_camera_axes(ocam_from(axes))
            }),
            (None, None) => Err("give its pose as camera_to_vehicle or vehicle_to_camera".into()),
            (Some(_), Some(_)) => {
                Err("give camera_to_vehicle or vehicle_to_camera, not both".into())
            }
        }
        .map_err(|m| {
            let which = match (&c.camera_to_vehicle, &c.vehicle_to_camera) {
                (Some(_), None) => ".camera_to_vehicle",
                (None, Some(_)) => ".vehicle_to_camera",
                _ => "",
            };
            bad(format!("{key}{which}: {m}"))
        })?;
        let calib_path = base.as_ref().join(&c.calib);
        let sel = crate::io::calib::Select {
            camera: c.camera.clone(),
            model: c.calib_model,
        };
        let model = crate::io::read_camera_with(&calib_path, &sel)
            .map_err(|e| bad(format!("{key}: calib: {e}")))?;
        let mut cam = RigCamera::new(c.name.clone(), model, pose)
            .map_err(|e| bad(format!("{key}: calib {}: {e}", calib_path.display())))?;
        if let Some(deg) = c.max_off_axis_deg {
            if !(deg.is_finite() && deg > 0.0 && deg <= 180.0) {
                return Err(bad(format!(
                    "{key}: max_off_axis_deg: {deg} (expected 0 < angle <= 180)"
                )));
            }
            cam.max_off_axis = cam.max_off_axis.min(deg.to_radians());
        }
        cameras.push(cam);
    }
    let mut rig = Rig {
        cameras,
        birdseye: None,
        surround: None,
        blend: BlendOptions::default(),
    };
    if let Some(b) = &doc.blend {
        let d = BlendOptions::default();
        rig.blend = BlendOptions {
            feather_px: b.feather_px.unwrap_or(d.feather_px),
            angle_power: b.angle_power.unwrap_or(d.angle_power),
        };
        rig.blend
            .validate()
            .map_err(|e| bad(format!("[blend]: {e}")))?;
    }
    if let Some(b) = &doc.birdseye {
        rig.birdseye = Some(birdseye(&rig, b).map_err(|e| bad(format!("[birdseye]: {e}")))?);
    }
    if let Some(s) = &doc.surround {
        rig.surround = Some(surround(&rig, s).map_err(|e| bad(format!("[surround]: {e}")))?);
    }
    Ok(rig)
}

/// The rotation taking the named camera axes to OCamCalib axes.
fn ocam_from(axes: Axes) -> SO3 {
    match axes {
        Axes::Ocamcalib => SO3::identity(),
        Axes::Opencv => ocam_from_opencv(),
        Axes::Flu => crate::view::ocam_from_flu(),
    }
}

fn finite<const N: usize>(key: &str, v: [f64; N]) -> Result<[f64; N], String> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(format!("{key}: {v:?} has a non-finite value"))
    }
}

/// The motion a pose table gives (in its own camera axes) and those axes.
fn pose(p: &PoseToml) -> Result<(SE3, Axes), String> {
    let rotations = [
        p.rotvec.is_some(),
        p.ypr_deg.is_some(),
        p.quat_xyzw.is_some(),
        p.rotation.is_some(),
    ];
    let n_rot = rotations.iter().filter(|&&b| b).count();
    if let Some(m) = p.matrix {
        if n_rot > 0 || p.translation.is_some() {
            return Err(
                "matrix: give the 4x4 matrix alone, without translation or a rotation".into(),
            );
        }
        let rows = m
            .map(|r| finite("matrix", r))
            .into_iter()
            .collect::<Result<Vec<_>, _>>()?;
        let row = |i: usize| DVec4::from_array(rows[i]);
        let mat = DMat4::from_cols(row(0), row(1), row(2), row(3)).transpose();
        let se3 = SE3::from_matrix(mat).map_err(|e| format!("matrix: {e}"))?;
        return Ok((se3, p.axes));
    }
    let t = p
        .translation
        .ok_or("translation: missing (metres, [x, y, z]; or give a 4x4 matrix)")?;
    let t = DVec3::from_array(finite("translation", t)?);
    if n_rot != 1 {
        return Err(format!(
            "give exactly one rotation (rotvec, ypr_deg, quat_xyzw or rotation), found {n_rot}"
        ));
    }
    let r = if let Some(v) = p.rotvec {
        SO3::exp(DVec3::from_array(finite("rotvec", v)?))
    } else if let Some([y, pi, r]) = p.ypr_deg {
        finite("ypr_deg", [y, pi, r])?;
        SO3::from_euler_zyx(y.to_radians(), pi.to_radians(), r.to_radians())
    } else if let Some(q) = p.quat_xyzw {
        let [x, y, z, w] = finite("quat_xyzw", q)?;
        SO3::from_quat(DQuat::from_xyzw(x, y, z, w)).map_err(|e| format!("quat_xyzw: {e}"))?
    } else if let Some(m) = p.rotation {
        let rows = m
            .map(|r| finite("rotation", r))
            .into_iter()
            .collect::<Result<Vec<_>, _>>()?;
        let row = |i: usize| DVec3::from_array(rows[i]);
        let mat = DMat3::from_cols(row(0), row(1), row(2)).transpose();
        SO3::from_matrix(mat).map_err(|e| format!("rotation: {e}"))?
    } else {
        return Err("no rotation".into());
    };
    Ok((SE3::new(r, t), p.axes))
}

fn birdseye(rig: &Rig, b: &BirdseyeToml) -> Result<Birdseye> {
    let d = rig.default_birdseye()?;
    let z = b.z.unwrap_or(d.z);
    let (x, y) = (b.x.unwrap_or(d.x), b.y.unwrap_or(d.y));
    match (b.size, b.pixels_per_metre) {
        (Some(_), Some(_)) => Err(Error::param(
            "birdseye",
            "give size or pixels_per_metre, not both",
        )),
        (Some([w, h]), None) => Birdseye::new(z, x, y, w, h),
        (None, ppm) => Birdseye::with_resolution(z, x, y, ppm.unwrap_or(DEFAULT_PIXELS_PER_METRE)),
    }
}

fn surround(rig: &Rig, s: &SurroundToml) -> Result<Surround> {
    let projection = match s.projection.unwrap_or(ProjectionToml::Equirect) {
        ProjectionToml::Equirect => SurroundProjection::Equirect,
        ProjectionToml::Cylindrical => SurroundProjection::Cylindrical,
    };
    let default_lat = match projection {
        SurroundProjection::Equirect => [-90.0, 90.0],
        SurroundProjection::Cylindrical => [-60.0, 60.0],
    };
    let lon = s.lon_deg.unwrap_or([-180.0, 180.0]);
    let lat = s.lat_deg.unwrap_or(default_lat);
    let (width, height) = match (s.size, s.pixels_per_degree) {
        (Some(_), Some(_)) => {
            return Err(Error::param(
                "surround",
                "give size or pixels_per_degree, not both",
            ))
        }
        (Some([w, h]), None) => (w, h),
        (None, ppd) => {
            let ppd = ppd.unwrap_or(DEFAULT_PIXELS_PER_DEGREE);
            if !(ppd.is_finite() && ppd > 0.0) {
                return Err(Error::param(
                    "surround pixels_per_degree",
                    format!("{ppd} (must be > 0)"),
                ));
            }
            let side = |r: [f64; 2]| ((r[1] - r[0]) * ppd).round().clamp(1.0, 65536.0) as u32;
            (side(lon), side(lat))
        }
    };
    let surround = Surround {
        projection,
        centre: s
            .centre
            .map_or_else(|| rig.camera_centroid(), DVec3::from_array),
        radius: s.radius.unwrap_or(DEFAULT_SURROUND_RADIUS_M),
        lon: lon.map(f64::to_radians),
        lat: lat.map(f64::to_radians),
        width,
        height,
    };
    surround.validate()?;
    Ok(surround)
}
