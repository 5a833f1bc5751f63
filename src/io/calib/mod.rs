//! Calibration files of every common tool, read into [`LensParams`].
//!
//! The format is told from the content, never from the file name, in this order:
//!
//! 1. OpenCV FileStorage: XML (`<opencv_storage>`), or YAML with `!!opencv-matrix` tags or a
//!    `%YAML` header (`%YAML:1.0` from OpenCV 3/4, `%YAML 1.2` from OpenCV 5); a Kalibr
//!    camchain that starts with `%YAML:1.0`, as open_vins writes it, is still Kalibr, and a
//!    ROS camera_info with a header is still ROS ([`opencv`]);
//! 2. Kalibr camchain: top-level `camN:` mappings with a `camera_model` ([`kalibr`]);
//! 3. ROS camera_info: `camera_matrix` with `rows`/`cols`/`data` and a `distortion_model` or
//!    `distortion_coefficients` ([`ros`]);
//! 4. basalt calibration JSON: `{"value0": {... "intrinsics": ...}}` ([`basalt`]), or
//!    MATLAB's `jsonencode(fisheyeIntrinsics)`: a JSON with `MappingCoefficients` ([`matlab`]);
//! 5. COLMAP `cameras.txt`: lines `CAMERA_ID MODEL WIDTH HEIGHT PARAMS...` ([`colmap`]);
//! 6. otherwise OCamCalib `calib_results.txt`, read by [`crate::io::ocamcalib`] unchanged.
//!
//! A YAML file with neither the OpenCV marks nor the Kalibr or ROS shape is still read as
//! OpenCV FileStorage when it has a `camera_matrix` or `K` key (a hand-written file).
//!
//! [`Select`] picks a camera in a multi-camera file (Kalibr's `camN`, basalt's index, COLMAP's
//! `CAMERA_ID`) and the model where the file leaves it open (an OpenCV vector of four
//! coefficients: kb4 or radtan). Every malformed file is one [`Error::Calib`] naming the file,
//! the key (and the line where it is known) and what was expected; no input panics.
//!
//! Writing: [`format_camera`] and [`write_camera`] in any [`Format`] (see [`mod@write`]); Kalibr
//! rig chains: [`kalibr::read_chain`], [`kalibr::rig_from_camchain`],
//! [`kalibr::rig_toml_from_camchain`] and [`kalibr::camchain_from_rig`].

pub mod basalt;
pub mod colmap;
pub mod kalibr;
pub mod matlab;
pub mod opencv;
pub mod ros;
mod tree;
pub mod write;
mod xml;

pub use write::{format_camera, write_camera, Format};

use std::path::{Path, PathBuf};

use crate::camera::ocam::MAX_IMAGE_SIDE;
use crate::camera::{LensParams, ModelKind};
use crate::error::{clip, Error, Result};

use tree::Node;

/// Largest calibration file read, in bytes (the same limit as OCamCalib's).
pub const MAX_FILE_BYTES: u64 = crate::io::ocamcalib::MAX_FILE_BYTES;

/// The formats understood, as an error lists them.
pub const FORMATS: &str = "OpenCV FileStorage (YAML or XML), Kalibr camchain YAML, \
     ROS camera_info YAML, basalt calibration JSON, MATLAB fisheyeIntrinsics JSON, COLMAP cameras.txt, \
     OCamCalib calib_results.txt";

/// Which calibration to take from a file, where the file leaves it open.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Select {
    /// The camera of a multi-camera file: Kalibr's `camN` name (`cam1`, or just `1`),
    /// basalt's 0-based index, COLMAP's `CAMERA_ID`. `None`: Kalibr's `cam0`, basalt's
    /// camera 0, COLMAP's first camera. A file of one camera refuses a name.
    pub camera: Option<String>,
    /// The model the user asked for (the CLI's `--calib-model`): it decides an OpenCV vector
    /// of four coefficients (kb4 or radtan); for any other file it must agree with the file.
    pub model: Option<ModelKind>,
}

/// Reads the calibration file `path` (any format listed in the [module docs](self)).
pub fn read(path: &Path, sel: &Select) -> Result<LensParams> {
    let text = read_text(path)?;
    parse_str(&text, &path.to_string_lossy(), sel)
}

/// The text of the calibration file `path`, as [`read`] reads it (at most [`MAX_FILE_BYTES`],
/// UTF-8), for a caller that keeps the text (the Python package pickles a camera as its text).
pub fn read_text(path: &Path) -> Result<String> {
    super::read_text(path, MAX_FILE_BYTES).map_err(|e| Error::Calib {
        path: path.to_path_buf(),
        line: None,
        msg: e.message("calibration file"),
    })
}

/// Parses calibration text of any format listed in the [module docs](self); `name` names it
/// in errors (a path, or e.g. `"<stdin>"`).
pub fn parse_str(text: &str, name: &str, sel: &Select) -> Result<LensParams> {
    parse_str_detect(text, name, sel).map(|(_, params)| params)
}

/// [`parse_str`], also saying which [`Format`] the text was read as (told from the content).
///
/// ```
/// use omniwarp::io::calib::{parse_str_detect, Format, Select};
/// let (format, _) = parse_str_detect(omniwarp::assets::SAMPLE_CALIB, "sample", &Select::default())?;
/// assert_eq!(format, Format::Ocamcalib);
/// # Ok::<(), omniwarp::Error>(())
/// ```
pub fn parse_str_detect(text: &str, name: &str, sel: &Select) -> Result<(Format, LensParams)> {
    let cx = Ctx { name };
    if text.len() as u64 > MAX_FILE_BYTES {
        return Err(cx.err(
            None,
            format!(
                "{} bytes is too large for a calibration file (limit {MAX_FILE_BYTES})",
                text.len()
            ),
        ));
    }
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let (format, params) = parse_any(text, &cx, sel)?;
    if let Some(want) = sel.model {
        let got = kind(&params);
        if got != want {
            return Err(cx.err(
                None,
                format!("--calib-model {want}, but this {format} file holds a {got} calibration"),
            ));
        }
    }
    let format = match format {
        "OpenCV FileStorage" => Format::Opencv,
        "basalt" => Format::Basalt,
        "MATLAB fisheyeIntrinsics" => Format::Matlab,
        "Kalibr" => Format::Kalibr,
        "ROS camera_info" => Format::Ros,
        "COLMAP" => Format::Colmap,
        _ => Format::Ocamcalib,
    };
    Ok((format, params))
}

/// The model of a parameter set.
pub fn kind(params: &LensParams) -> ModelKind {
    match params {
        LensParams::Ocam(_) => ModelKind::Ocamcalib,
        LensParams::Kb4(_) => ModelKind::Kb4,
        LensParams::Radtan(_) => ModelKind::Radtan,
        LensParams::Mei(_) => ModelKind::Mei,
        LensParams::Ucm(_) => ModelKind::Ucm,
        LensParams::Eucm(_) => ModelKind::Eucm,
        LensParams::Ds(_) => ModelKind::Ds,
        LensParams::Fov(_) => ModelKind::Fov,
    }
}

/// Detects the format and parses; returns the format's name with the parameters.
fn parse_any(text: &str, cx: &Ctx, sel: &Select) -> Result<(&'static str, LensParams)> {
    let start = text.trim_start();
    if start.starts_with('<') {
        if !text.contains("<opencv_storage") {
            return Err(cx.unknown("an XML file without <opencv_storage>"));
        }
        let root = xml::parse(text, cx)?;
        one_camera(cx, sel, "OpenCV FileStorage")?;
        return Ok(("OpenCV FileStorage", opencv::from_tree(&root, cx, sel)?));
    }
    if start.starts_with('{') {
        let root = tree::from_json(text, cx)?;
        if basalt::looks_like(&root) {
            return Ok(("basalt", basalt::from_tree(&root, cx, sel)?));
        }
        if matlab::looks_like(&root) {
            one_camera(cx, sel, "MATLAB fisheyeIntrinsics")?;
            return Ok(("MATLAB fisheyeIntrinsics", matlab::from_tree(&root, cx)?));
        }
        return Err(cx.unknown(
            "a JSON file with neither value0.intrinsics (basalt's form) nor MappingCoefficients (MATLAB's)",
        ));
    }
    let first = first_data_line(text);
    // OpenCV 3/4 write `%YAML:1.0`, OpenCV 5 a standard `%YAML 1.2` and `---`.
    let opencv_header = start.starts_with("%YAML");
    if opencv_header || text.contains("!!opencv-matrix") || looks_yaml(first) {
        let doc = tree::from_yaml(text, cx)?;
        if kalibr::looks_like(&doc.root) {
            return Ok(("Kalibr", kalibr::from_tree(&doc.root, cx, sel)?));
        }
        if doc.opencv_tags {
            one_camera(cx, sel, "OpenCV FileStorage")?;
            return Ok(("OpenCV FileStorage", opencv::from_tree(&doc.root, cx, sel)?));
        }
        if ros::looks_like(&doc.root) {
            one_camera(cx, sel, "ROS camera_info")?;
            return Ok(("ROS camera_info", ros::from_tree(&doc.root, cx)?));
        }
        if opencv_header || opencv::looks_like(&doc.root) {
            one_camera(cx, sel, "OpenCV FileStorage")?;
            return Ok(("OpenCV FileStorage", opencv::from_tree(&doc.root, cx, sel)?));
        }
        return Err(cx.unknown("a YAML file of none of these shapes"));
    }
    if colmap::looks_like(first) {
        return Ok(("COLMAP", colmap::parse(text, cx, sel)?));
    }
    if looks_ocam(first) {
        one_camera(cx, sel, "OCamCalib")?;
        // Its errors as it words them, clipped as every error here is.
        let model = crate::io::ocamcalib::parse_str(text, cx.name).map_err(|e| match e {
            Error::Calib { line, msg, .. } => cx.err(line, msg),
            other => other,
        })?;
        return Ok(("OCamCalib", LensParams::Ocam(model.coeffs().clone())));
    }
    Err(cx.unknown("not one of them"))
}

/// A file of one camera refuses `--camera`.
fn one_camera(cx: &Ctx, sel: &Select, format: &str) -> Result<()> {
    match &sel.camera {
        Some(c) => Err(cx.err(
            None,
            format!(
                "--camera {:?}: this {format} file holds one camera (names are for Kalibr, basalt and COLMAP files)",
                c
            ),
        )),
        None => Ok(()),
    }
}

/// The first line that is neither blank nor a `#` comment nor a YAML `---`, trimmed.
fn first_data_line(text: &str) -> &str {
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#') && *l != "---")
        .unwrap_or("")
}

/// `key:` or `"key":` at the start of the line.
fn looks_yaml(line: &str) -> bool {
    let body = line.trim_start_matches(['"', '\'']);
    match body.find(':') {
        Some(at) => {
            body[..at]
                .trim_end_matches(['"', '\''])
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == ' ')
                && body.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        }
        None => false,
    }
}

/// OCamCalib's first data line: a coefficient count, then numbers. Any line that starts
/// like a number counts, so a damaged calib_results.txt gets OCamCalib's own error (naming
/// the line and the token) rather than "unknown format".
fn looks_ocam(line: &str) -> bool {
    line.split_whitespace().next().is_some_and(|t| {
        t.starts_with(|c: char| c.is_ascii_digit() || matches!(c, '+' | '-' | '.'))
    })
}

/// The longest error message (past it, the message is cut), so that an echoed piece of a
/// mangled file keeps the error one short line.
const MAX_MESSAGE_CHARS: usize = 400;

/// The file being parsed, for errors.
pub(crate) struct Ctx<'a> {
    /// The file's name as given.
    pub(crate) name: &'a str,
}

impl Ctx<'_> {
    /// An [`Error::Calib`] for this file (the message clipped to one short line).
    pub(crate) fn err(&self, line: Option<usize>, msg: impl AsRef<str>) -> Error {
        let mut msg = clip(&msg.as_ref().replace(['\n', '\r'], " "));
        if let Some((cut, _)) = msg.char_indices().nth(MAX_MESSAGE_CHARS) {
            msg.truncate(cut);
            msg.push_str("...");
        }
        Error::Calib {
            path: PathBuf::from(self.name),
            line,
            msg,
        }
    }

    /// The error for a file of no known format.
    fn unknown(&self, what: &str) -> Error {
        self.err(
            None,
            format!("unknown calibration format ({what}); understood: {FORMATS}"),
        )
    }

    /// An error about `key` of `node` (with the node's line when known).
    pub(crate) fn at(&self, node: &Node, key: &str, msg: impl AsRef<str>) -> Error {
        self.err(node.line, format!("{key}: {}", msg.as_ref()))
    }

    /// The finite number `node` is (`key` names it in errors).
    pub(crate) fn num(&self, node: &Node, key: &str) -> Result<f64> {
        match node.scalar() {
            Some(s) => parse_number(s).ok_or_else(|| {
                self.at(
                    node,
                    key,
                    format!("expected a finite number, found {}", show(s)),
                )
            }),
            None => Err(self.at(
                node,
                key,
                format!("expected a number, found {}", node.describe()),
            )),
        }
    }

    /// The image side `node` is: an integer from 1 to [`MAX_IMAGE_SIDE`].
    pub(crate) fn side(&self, node: &Node, key: &str) -> Result<u32> {
        let bad = |found: String| {
            self.at(
                node,
                key,
                format!("expected an integer from 1 to {MAX_IMAGE_SIDE}, found {found}"),
            )
        };
        let s = node.scalar().ok_or_else(|| bad(node.describe()))?;
        match s.trim().parse::<i64>() {
            Ok(v) if (1..=i64::from(MAX_IMAGE_SIDE)).contains(&v) => Ok(v as u32),
            _ => Err(bad(show(s))),
        }
    }

    /// The numbers of the sequence `node`.
    pub(crate) fn nums(&self, node: &Node, key: &str) -> Result<Vec<f64>> {
        let items = node.seq().ok_or_else(|| {
            self.at(
                node,
                key,
                format!("expected a list of numbers, found {}", node.describe()),
            )
        })?;
        items
            .iter()
            .enumerate()
            .map(|(i, n)| self.num(n, &format!("{key}[{i}]")))
            .collect()
    }

    /// The string `node` is.
    pub(crate) fn text<'n>(&self, node: &'n Node, key: &str) -> Result<&'n str> {
        node.scalar().ok_or_else(|| {
            self.at(
                node,
                key,
                format!("expected a name, found {}", node.describe()),
            )
        })
    }

    /// The value of `key` in the mapping `map` (named `path` in errors), required.
    pub(crate) fn need<'n>(&self, map: &'n Node, path: &str, key: &str) -> Result<&'n Node> {
        map.get(key).ok_or_else(|| {
            self.err(
                map.line,
                format!("{} is missing (required)", join(path, key)),
            )
        })
    }

    /// `[width, height]` from a two-element list of image sides.
    pub(crate) fn size_pair(&self, node: &Node, key: &str) -> Result<(u32, u32)> {
        match node.seq() {
            Some([w, h]) => Ok((
                self.side(w, &format!("{key}[0] (width)"))?,
                self.side(h, &format!("{key}[1] (height)"))?,
            )),
            _ => Err(self.at(
                node,
                key,
                format!("expected [width, height], found {}", node.describe()),
            )),
        }
    }
}

/// `path.key`, or `key` at the top.
pub(crate) fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// A finite number in decimal (three-digit exponents, `0.` and `.5` included; not `inf` or
/// `nan` in any spelling). Correctly rounded, as `str::parse` is.
pub(crate) fn parse_number(s: &str) -> Option<f64> {
    let t = s.trim();
    if !t
        .bytes()
        .all(|b| b.is_ascii_digit() || matches!(b, b'.' | b'e' | b'E' | b'+' | b'-'))
    {
        return None;
    }
    t.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// A scalar as an error shows it.
pub(crate) fn show(s: &str) -> String {
    if s.trim().is_empty() {
        "nothing".into()
    } else {
        format!("{:?}", clip(s))
    }
}

/// The names in `list`, as an error lists them.
pub(crate) fn listing(list: &[String]) -> String {
    if list.is_empty() {
        "none".into()
    } else {
        list.join(", ")
    }
}

#[cfg(test)]
mod tests;
