//! Writing a [`Camera`] in any calibration format ([`Format`]): [`format_camera`] gives the
//! text, [`write_camera`] writes it atomically (a temporary file beside the destination, then
//! a rename), so a refused camera or a failed write leaves an existing file as it was.
//!
//! Every number is written in its shortest round-trip form (Rust's `{:?}`, with a `.` in the
//! mantissa and a signed exponent so that YAML 1.1 readers such as PyYAML still see a float),
//! so the file read back by [`super::parse_str`] gives the same camera bit for bit, except
//! where the format moves the pixel origin (COLMAP's +0.5, MATLAB's 1-based centre and its
//! stretch matrix: within an ulp or two) and where it pads (a radtan vector of 4 written as
//! ROS's plumb_bob has a fifth, zero, k3).
//!
//! Which format holds which model ([`Format::models`]):
//!
//! | format | models |
//! |---|---|
//! | `ocamcalib` (calib_results.txt) | ocamcalib |
//! | `opencv` (FileStorage YAML, or XML for a `.xml` path) | radtan, kb4 (`fisheye_model: 1`), mei (`xi`) |
//! | `kalibr` (camchain.yaml) | radtan (k1 k2 p1 p2), kb4 (equidistant), fov, mei (omni), ds, eucm |
//! | `basalt` (calibration JSON) | kb4, ds, eucm, ucm, fov |
//! | `ros` (camera_info YAML) | radtan (plumb_bob, rational_polynomial), kb4 (equidistant) |
//! | `colmap` (cameras.txt) | radtan (OPENCV, FULL_OPENCV), kb4 (OPENCV_FISHEYE), fov (FOV) |
//! | `matlab` (`jsonencode(fisheyeIntrinsics)`) | ocamcalib with a1 = 0 |
//!
//! A camera whose model a format holds can still be refused for a value the format has no
//! place for (a radtan k3 in Kalibr, a skew in Kalibr or COLMAP, OCamCalib's a1 in MATLAB):
//! the error names the parameter and the formats that can hold it.

use std::path::Path;

use crate::camera::{Camera, LensParams, ModelKind, Radtan};
use crate::error::{Error, Result};

/// A calibration file format that omniwarp writes (and reads: see the [module docs](super)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// OCamCalib's `calib_results.txt`.
    Ocamcalib,
    /// OpenCV FileStorage (YAML; XML where the path ends in `.xml`).
    Opencv,
    /// Kalibr's camchain YAML.
    Kalibr,
    /// basalt's calibration JSON.
    Basalt,
    /// ROS camera_info YAML.
    Ros,
    /// COLMAP's `cameras.txt`.
    Colmap,
    /// The JSON of MATLAB's `jsonencode(fisheyeIntrinsics)`.
    Matlab,
}

crate::names::spelled_enum!(Format, "calibration format", {
    Ocamcalib => "ocamcalib",
    Opencv => "opencv",
    Kalibr => "kalibr",
    Basalt => "basalt",
    Ros => "ros",
    Colmap => "colmap",
    Matlab => "matlab",
});

impl Format {
    /// The format a file name implies: `.txt` ocamcalib, `.json` basalt, `.yaml`, `.yml` and
    /// `.xml` opencv (case-insensitive); `None` for any other name. COLMAP's `cameras.txt` is
    /// a `.txt` too, so it is ocamcalib here: COLMAP, Kalibr, ROS and MATLAB are asked for
    /// by name.
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "txt" => Some(Format::Ocamcalib),
            "json" => Some(Format::Basalt),
            "yaml" | "yml" | "xml" => Some(Format::Opencv),
            _ => None,
        }
    }

    /// The models this format holds (see the [module docs](self)).
    pub fn models(self) -> &'static [ModelKind] {
        use ModelKind as M;
        match self {
            Format::Ocamcalib | Format::Matlab => &[M::Ocamcalib],
            Format::Opencv => &[M::Radtan, M::Kb4, M::Mei],
            Format::Kalibr => &[M::Radtan, M::Kb4, M::Fov, M::Mei, M::Ds, M::Eucm],
            Format::Basalt => &[M::Kb4, M::Ds, M::Eucm, M::Ucm, M::Fov],
            Format::Ros => &[M::Radtan, M::Kb4],
            Format::Colmap => &[M::Radtan, M::Kb4, M::Fov],
        }
    }

    /// Whether this format holds cameras of `model`.
    pub fn holds(self, model: ModelKind) -> bool {
        self.models().contains(&model)
    }

    /// The formats that hold cameras of `model`, in [`Format::ALL`]'s order.
    pub fn holding(model: ModelKind) -> Vec<Format> {
        Format::ALL.into_iter().filter(|f| f.holds(model)).collect()
    }

    /// What the format is, for messages ("Kalibr camchain YAML").
    pub fn description(self) -> &'static str {
        match self {
            Format::Ocamcalib => "OCamCalib calib_results.txt",
            Format::Opencv => "OpenCV FileStorage",
            Format::Kalibr => "Kalibr camchain YAML",
            Format::Basalt => "basalt calibration JSON",
            Format::Ros => "ROS camera_info YAML",
            Format::Colmap => "COLMAP cameras.txt",
            Format::Matlab => "MATLAB fisheyeIntrinsics JSON",
        }
    }
}

/// `a, b or c` of the formats that hold `model` (or "none").
pub(crate) fn holding_list(model: ModelKind, except: Option<Format>) -> String {
    let names: Vec<&str> = Format::holding(model)
        .into_iter()
        .filter(|f| Some(*f) != except)
        .map(Format::name)
        .collect();
    if names.is_empty() {
        "none".into()
    } else {
        crate::names::one_of(&names)
    }
}

/// The calibration text of `camera` in `format` (OpenCV: YAML). Refuses a model the format
/// cannot hold, naming the formats that can, and a value it has no place for.
pub fn format_camera(camera: &Camera, format: Format) -> Result<String> {
    let model = camera.kind();
    if !format.holds(model) {
        return Err(Error::spec(format!(
            "the {} format ({}) cannot hold a {model} camera; formats that can: {}",
            format,
            format.description(),
            holding_list(model, None)
        )));
    }
    let params = camera.params();
    match format {
        Format::Ocamcalib => match &params {
            LensParams::Ocam(c) => Ok(crate::io::ocamcalib::to_string(c)),
            _ => unreachable!("holds() checked the model"),
        },
        Format::Opencv => super::opencv::to_yaml(&params),
        Format::Kalibr => {
            let mut s = String::new();
            super::kalibr::write_camera(&mut s, "cam0", &params, None)?;
            Ok(s)
        }
        Format::Basalt => super::basalt::to_json(&params),
        Format::Ros => super::ros::to_yaml(&params),
        Format::Colmap => super::colmap::to_text(&params),
        Format::Matlab => super::matlab::to_json(&params),
    }
}

/// Writes `camera` to `path` in `format` ([`format_camera`]; OpenCV as XML where `path` ends
/// in `.xml`, else YAML), atomically: nothing is written when the camera is refused, and a
/// failed write leaves an existing file intact.
pub fn write_camera(path: &Path, camera: &Camera, format: Format) -> Result<()> {
    let xml = format == Format::Opencv
        && path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("xml"));
    let text = if xml {
        if !format.holds(camera.kind()) {
            // The same refusal as format_camera's.
            format_camera(camera, format)?;
        }
        super::opencv::to_xml(&camera.params())?
    } else {
        format_camera(camera, format)?
    };
    crate::io::atomic_write(path, |mut f| {
        use std::io::Write;
        f.write_all(text.as_bytes())
    })
}

/// `v` in its shortest round-trip form, always with a `.` in the mantissa and, in exponent
/// form, a signed exponent (`1.0e-7`, `2.5e+16`): a float to YAML 1.1 (PyYAML), YAML 1.2,
/// JSON, TOML, OpenCV and C's `strtod` alike.
pub(crate) fn num(v: f64) -> String {
    let s = format!("{v:?}");
    match s.split_once('e') {
        None => s,
        Some((mant, exp)) => {
            let mant = if mant.contains('.') {
                mant.to_string()
            } else {
                format!("{mant}.0")
            };
            let exp = if exp.starts_with('-') {
                exp.to_string()
            } else {
                format!("+{exp}")
            };
            format!("{mant}e{exp}")
        }
    }
}

/// `a, b, c` of [`num`]s.
pub(crate) fn num_list(v: &[f64]) -> String {
    v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", ")
}

/// The names of OpenCV's distortion vector, in order.
const DIST_NAMES: [&str; 14] = [
    "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4", "taux", "tauy",
];

/// The first `n` coefficients of a radtan vector (padded with zeros), refusing a non-zero
/// coefficient past them: `what` names the format's model ("Kalibr's radtan holds k1 k2 p1 p2").
pub(crate) fn radtan_first(l: &Radtan, n: usize, format: Format, what: &str) -> Result<Vec<f64>> {
    if let Some((i, v)) = l.dist.iter().enumerate().skip(n).find(|(_, v)| **v != 0.0) {
        return Err(Error::param(
            "dist",
            format!(
                "{} = {}: {what}; formats that can hold it: {}",
                DIST_NAMES[i],
                num(*v),
                radtan_formats(l.dist.len(), format)
            ),
        ));
    }
    let mut d: Vec<f64> = l.dist.iter().copied().take(n).collect();
    d.resize(n, 0.0);
    Ok(d)
}

/// The formats other than `except` that hold a radtan vector of `len` coefficients.
fn radtan_formats(len: usize, except: Format) -> String {
    let mut f = vec![Format::Opencv];
    if len <= 8 {
        f.extend([Format::Ros, Format::Colmap]);
    }
    let names: Vec<&str> = f
        .into_iter()
        .filter(|x| *x != except)
        .map(Format::name)
        .collect();
    crate::names::one_of(&names)
}

/// Refuses a non-zero skew in a format without one.
pub(crate) fn no_skew(skew: f64, format: Format, model: ModelKind) -> Result<()> {
    if skew == 0.0 {
        return Ok(());
    }
    Err(Error::param(
        "skew",
        format!(
            "{}: the {format} format has no skew for a {model} camera; formats that can hold it: {}",
            num(skew),
            match model {
                ModelKind::Radtan => "opencv or ros",
                _ => "opencv",
            }
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_and_stay_floats() {
        for v in [
            0.0,
            -0.0,
            1.0,
            0.1,
            -2.5e-7,
            1e-5,
            9.99e-6,
            1e16,
            1.2345678901234567e21,
            5e-324,
            f64::MAX,
            -f64::MIN_POSITIVE,
            657.466_978_102_434,
        ] {
            let s = num(v);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
            assert!(s.contains('.'), "{s}");
            if let Some((_, e)) = s.split_once('e') {
                assert!(e.starts_with(['+', '-']), "{s}");
            }
        }
        assert_eq!(num(1e-7), "1.0e-7");
        assert_eq!(num(2.5e16), "2.5e+16");
        assert_eq!(num(3.0), "3.0");
    }

    #[test]
    fn formats_from_paths_and_models() {
        let p = |s: &str| Format::from_path(Path::new(s));
        assert_eq!(p("calib_results.txt"), Some(Format::Ocamcalib));
        assert_eq!(p("sparse/cameras.txt"), Some(Format::Ocamcalib));
        assert_eq!(p("a/b.JSON"), Some(Format::Basalt));
        assert_eq!(p("x.yml"), Some(Format::Opencv));
        assert_eq!(p("x.yaml"), Some(Format::Opencv));
        assert_eq!(p("x.xml"), Some(Format::Opencv));
        assert_eq!(p("x.toml"), None);
        assert_eq!(p("noext"), None);
        assert_eq!(
            Format::holding(ModelKind::Ucm),
            vec![Format::Basalt],
            "only basalt has ucm"
        );
        assert_eq!(
            Format::holding(ModelKind::Ocamcalib),
            vec![Format::Ocamcalib, Format::Matlab]
        );
        assert_eq!(
            Format::holding(ModelKind::Radtan),
            vec![Format::Opencv, Format::Kalibr, Format::Ros, Format::Colmap]
        );
        for f in Format::ALL {
            assert_eq!(f.name().parse::<Format>().unwrap(), f);
        }
        assert!("yaml".parse::<Format>().is_err());
    }
}
