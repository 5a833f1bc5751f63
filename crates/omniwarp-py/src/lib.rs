//! `omniwarp._omniwarp`: the native part of the Python package `omniwarp` (PyO3 + rust-numpy).
//!
//! [`Camera`] (any supported calibration), [`Undistorter`] (one camera, one view, many
//! images: the library's plan) and [`undistort_files`] (the CLI's batch). View and sampling
//! options are the service's query keys (`view`, `sf`, `hfov`, ...; `size=(w, h)`), turned
//! into the same strings and parsed by the library's own parser
//! ([`omniwarp::view::query`]), so the messages are the library's. The GIL is released
//! while the engine works; errors are `ValueError` (bad input) or `RuntimeError` (engine
//! failure), never a panic.

use std::path::PathBuf;
use std::sync::Arc;

use numpy::ndarray::ArrayViewD;
use numpy::{
    Element, PyArray1, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple, PyType};

use glam::{DVec2, DVec3};
use omniwarp::batch::{BatchOptions, InputFailure};
use omniwarp::camera::{Axes, ModelKind};
use omniwarp::io::calib::{Format, Select};
use omniwarp::io::image::ReadOptions;
use omniwarp::view::query;
use omniwarp::{Engine, EngineChoice, ImageRef, PixelFormat, Projection, SampleOptions};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A library error as a Python exception: `RuntimeError` for an engine (GPU) failure,
/// `ValueError` for everything else (the input was wrong).
fn lib_err(e: omniwarp::Error) -> PyErr {
    let msg = one_line(&e);
    match e {
        omniwarp::Error::Gpu { .. } => PyRuntimeError::new_err(msg),
        _ => PyValueError::new_err(msg),
    }
}

/// An error with its chain of causes on one line (as the CLI prints it).
fn one_line(e: &dyn std::error::Error) -> String {
    let mut msg = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let s = c.to_string();
        if !msg.contains(&s) {
            msg.push_str(": ");
            msg.push_str(&s);
        }
        cause = c.source();
    }
    msg.replace('\n', " ")
}

fn value_err(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// Parses a spelled name (`"ocamcalib"`), the library's message on error.
fn parse_name<T: std::str::FromStr<Err = omniwarp::Error>>(s: &str) -> PyResult<T> {
    s.parse::<T>().map_err(lib_err)
}

// ---------------------------------------------------------------------------------------
// Camera
// ---------------------------------------------------------------------------------------

/// A validated calibration of any supported model (OCamCalib, Kannala-Brandt, OpenCV
/// radial-tangential, Mei, UCM, EUCM, double sphere, FOV), read from any supported file
/// format (told from the content). Build one with `Camera.load(path)` or
/// `Camera.from_str(text)`. Pickles as its calibration text.
#[pyclass(module = "omniwarp", name = "Camera", frozen)]
struct Camera {
    camera: omniwarp::Camera,
    /// The calibration text it was read from (what a pickle holds).
    text: String,
    /// The file, when loaded from one (named in messages, protected from batch outputs).
    path: Option<PathBuf>,
    /// The format the text was read as.
    format: Format,
    /// Which camera of a multi-camera file.
    select: Option<String>,
    /// The model asked for, where the file leaves it open.
    model: Option<ModelKind>,
}

impl Camera {
    fn parse(
        text: String,
        name: &str,
        path: Option<PathBuf>,
        camera: Option<String>,
        model: Option<String>,
    ) -> PyResult<Self> {
        let model = model.as_deref().map(parse_name::<ModelKind>).transpose()?;
        let sel = Select {
            camera: camera.clone(),
            model,
        };
        let (format, params) =
            omniwarp::io::calib::parse_str_detect(&text, name, &sel).map_err(lib_err)?;
        let cam = omniwarp::Camera::new(params).map_err(lib_err)?;
        Ok(Camera {
            camera: cam,
            text,
            path,
            format,
            select: camera,
            model,
        })
    }

    /// `(N, k)` float64 rows from any array-like (a copy only where it is not already one).
    fn rows<'py>(
        py: Python<'py>,
        obj: &Bound<'py, PyAny>,
        k: usize,
        what: &str,
    ) -> PyResult<Vec<f64>> {
        let np = py.import("numpy")?;
        let arr = np
            .call_method1("ascontiguousarray", (obj, "float64"))
            .map_err(|e| value_err(format!("{what}: expected an (N, {k}) float64 array ({e})")))?;
        let arr = arr
            .cast_into::<PyArrayDyn<f64>>()
            .map_err(|_| value_err(format!("{what}: expected an (N, {k}) float64 array")))?;
        let shape = arr.shape().to_vec();
        if !(shape.len() == 2 && shape[1] == k || shape.len() == 1 && shape[0] == k) {
            return Err(value_err(format!(
                "{what}: expected an (N, {k}) array, got shape {shape:?}"
            )));
        }
        let ro = arr.readonly();
        Ok(ro
            .as_slice()
            .map_err(|e| value_err(e.to_string()))?
            .to_vec())
    }
}

#[pymethods]
impl Camera {
    /// Reads the calibration file `path` (any supported format, told from the content).
    /// `camera` picks one camera of a multi-camera file (Kalibr's `cam1`, basalt's index,
    /// COLMAP's CAMERA_ID); `model` decides where the file leaves it open (an OpenCV vector of
    /// four coefficients: `"kb4"` or `"radtan"`). Raises ValueError naming what is wrong.
    #[classmethod]
    #[pyo3(signature = (path, camera = None, model = None))]
    fn load(
        _cls: &Bound<'_, PyType>,
        path: PathBuf,
        camera: Option<String>,
        model: Option<String>,
    ) -> PyResult<Self> {
        let text = omniwarp::io::calib::read_text(&path).map_err(lib_err)?;
        let name = path.to_string_lossy().into_owned();
        Self::parse(text, &name, Some(path), camera, model)
    }

    /// Parses calibration text of any supported format. `format` (`"ocamcalib"`, `"opencv"`,
    /// `"kalibr"`, `"basalt"`, `"ros"`, `"colmap"`, `"matlab"`), when given, must be the
    /// format the text is; `camera` and `model` as for `Camera.load`.
    #[classmethod]
    #[pyo3(signature = (text, format = None, camera = None, model = None))]
    fn from_str(
        _cls: &Bound<'_, PyType>,
        text: String,
        format: Option<String>,
        camera: Option<String>,
        model: Option<String>,
    ) -> PyResult<Self> {
        let want = format.as_deref().map(parse_name::<Format>).transpose()?;
        let cam = Self::parse(text, "<string>", None, camera, model)?;
        if let Some(want) = want {
            if want != cam.format {
                return Err(value_err(format!(
                    "format {:?}: the text is {} (format {:?})",
                    want.name(),
                    cam.format.description(),
                    cam.format.name()
                )));
            }
        }
        Ok(cam)
    }

    /// The model's name: `ocamcalib`, `kb4`, `radtan`, `mei`, `ucm`, `eucm`, `ds` or `fov`.
    #[getter]
    fn model(&self) -> &'static str {
        self.camera.kind().name()
    }

    /// Image width in pixels.
    #[getter]
    fn width(&self) -> u32 {
        self.camera.width()
    }

    /// Image height in pixels.
    #[getter]
    fn height(&self) -> u32 {
        self.camera.height()
    }

    /// The parameters by name (fx, fy, cx, cy and the model's own; OCamCalib: xc, yc, c, d,
    /// e, ss0.., invpol0..), as a new dict.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.camera.named_params() {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// The field of view over the image in degrees: a dict with `horizontal`, `vertical`,
    /// `diagonal` (full angles through the centre / corner to corner) and `max_off_axis` (the
    /// largest angle from the optical axis inside the image).
    #[getter]
    fn fov_deg<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let f = py.detach(|| self.camera.field_of_view());
        let d = PyDict::new(py);
        d.set_item("horizontal", f.horizontal_deg)?;
        d.set_item("vertical", f.vertical_deg)?;
        d.set_item("diagonal", f.diagonal_deg)?;
        d.set_item("max_off_axis", f.max_off_axis_deg)?;
        Ok(d)
    }

    /// The format the calibration was read as (`ocamcalib`, `opencv`, ...).
    #[getter]
    fn format(&self) -> &'static str {
        self.format.name()
    }

    /// Pixels -> unit rays. `pixels`: float64 (N, 2), (row, col) with `axes="ocamcalib"`
    /// (rays in the library's axes: x down the rows, y along the columns, optical axis -z), or
    /// (u, v) = (col, row) with `axes="opencv"` (rays x right, y down, z forward). Returns
    /// (N, 3) float64; rows of NaN where the model has no ray.
    #[pyo3(signature = (pixels, axes = String::from("ocamcalib")))]
    fn cam2world<'py>(
        &self,
        py: Python<'py>,
        pixels: &Bound<'py, PyAny>,
        axes: String,
    ) -> PyResult<Bound<'py, PyAny>> {
        let axes: Axes = parse_name(&axes)?;
        let flat = Self::rows(py, pixels, 2, "pixels")?;
        let pts: Vec<DVec2> = flat
            .chunks_exact(2)
            .map(|p| DVec2::new(p[0], p[1]))
            .collect();
        let rays = py
            .detach(|| Engine::Native.cam2world_in(&self.camera, &pts, axes))
            .map_err(lib_err)?;
        let out: Vec<f64> = rays
            .iter()
            .flat_map(|r| r.map_or([f64::NAN; 3], |r| r.to_array()))
            .collect();
        PyArray1::from_vec(py, out)
            .reshape([pts.len(), 3])
            .map(Bound::into_any)
    }

    /// Points -> pixels. `points`: float64 (N, 3), any scale, in `axes` (see `cam2world`).
    /// `method`: `"invpol"` (the toolbox's inverse polynomial, OCamCalib only) or `"exact"`;
    /// default invpol for OCamCalib, exact for the other models. Returns (N, 2) float64
    /// ((row, col), or (u, v) with `axes="opencv"`); rows of NaN where the lens cannot see
    /// the point.
    #[pyo3(signature = (points, method = None, axes = String::from("ocamcalib")))]
    fn world2cam<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
        method: Option<String>,
        axes: String,
    ) -> PyResult<Bound<'py, PyAny>> {
        let axes: Axes = parse_name(&axes)?;
        let method = method
            .as_deref()
            .map(parse_name::<Projection>)
            .transpose()?;
        let projection = self
            .camera
            .projection_for(method, "the calibration")
            .map_err(|e| value_err(query::query_names(&e.to_string())))?;
        let flat = Self::rows(py, points, 3, "points")?;
        let pts: Vec<DVec3> = flat
            .chunks_exact(3)
            .map(|p| DVec3::new(p[0], p[1], p[2]))
            .collect();
        let px = py
            .detach(|| Engine::Native.world2cam_in(&self.camera, &pts, projection, axes))
            .map_err(lib_err)?;
        let out: Vec<f64> = px
            .iter()
            .flat_map(|p| p.map_or([f64::NAN; 2], |p| p.to_array()))
            .collect();
        PyArray1::from_vec(py, out)
            .reshape([pts.len(), 2])
            .map(Bound::into_any)
    }

    /// The lens profile that `omniwarp info --plot` draws, as an RGB image: uint8
    /// (1000, 1200, 3), the lens curve (off-axis angle against sensor radius) above the
    /// inverse polynomial's error against the exact inverse. OCamCalib only: ValueError for
    /// the other models, which have no inverse polynomial.
    fn profile_plot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let file = self
            .path
            .as_ref()
            .map_or_else(|| "<string>".to_string(), |p| p.display().to_string());
        let camera = self.camera.clone();
        let img = py
            .detach(|| {
                let report = omniwarp::report::CalibrationReport::new(camera);
                omniwarp_pictures::plot::render(&report, &file)
            })
            .map_err(|e| value_err(e.to_string()))?;
        let (h, w) = (img.height as usize, img.width as usize);
        PyArray1::from_vec(py, img.data)
            .reshape([h, w, 3])
            .map(Bound::into_any)
    }

    fn __repr__(&self) -> String {
        format!(
            "omniwarp.Camera(model={:?}, width={}, height={}, format={:?}{})",
            self.camera.kind().name(),
            self.camera.width(),
            self.camera.height(),
            self.format.name(),
            self.path
                .as_ref()
                .map(|p| format!(", path={:?}", p.display().to_string()))
                .unwrap_or_default()
        )
    }

    /// Pickles as `Camera.from_str(text, None, camera, model)`: the calibration text, not a
    /// file name (the file need not exist where it is unpickled).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let me = slf.get();
        let ctor = slf.get_type().getattr("from_str")?;
        let args = (
            me.text.clone(),
            py.None(),
            me.select.clone(),
            me.model.map(|m| m.name()),
        );
        PyTuple::new(py, [ctor, args.into_pyobject(py)?.into_any()])
    }
}

// ---------------------------------------------------------------------------------------
// View options: Python keyword arguments -> the service's query pairs
// ---------------------------------------------------------------------------------------

/// The keyword arguments `Undistorter` and `undistort_files` take for the view and the
/// sampling: the service's query keys.
fn known_keys() -> Vec<&'static str> {
    let mut k: Vec<&str> = query::VIEW_KEYS
        .iter()
        .chain(&query::SAMPLE_KEYS)
        .copied()
        .collect();
    k.sort_unstable();
    k
}

/// One Python value as the service's query string spells it: strings as they are, booleans
/// `true`/`false`, numbers as Python's `str` writes them (shortest round trip), tuples and
/// lists joined by `sep` (`x` for `size`, `,` otherwise).
fn spell(key: &str, v: &Bound<'_, PyAny>, nested: bool) -> PyResult<String> {
    if v.cast::<PyString>().is_ok() {
        return v.extract::<String>();
    }
    if let Ok(b) = v.cast::<pyo3::types::PyBool>() {
        return Ok(if b.is_true() { "true" } else { "false" }.into());
    }
    if !nested && (v.cast::<PyTuple>().is_ok() || v.cast::<PyList>().is_ok()) {
        let sep = if key == "size" { "x" } else { "," };
        let parts: PyResult<Vec<String>> =
            v.try_iter()?.map(|item| spell(key, &item?, true)).collect();
        return Ok(parts?.join(sep));
    }
    // Integers (numpy's too) as integers, other numbers as Python writes a float.
    if v.hasattr("__index__")? {
        return v.call_method0("__index__")?.str()?.extract::<String>();
    }
    if v.hasattr("__float__")? {
        let f: f64 = v.extract()?;
        return f.into_pyobject(v.py())?.str()?.extract::<String>();
    }
    Err(value_err(format!(
        "invalid value {} for {key}: expected a string, a number{}",
        v.repr().map(|r| r.to_string()).unwrap_or_default(),
        if nested { "" } else { " or a tuple" }
    )))
}

/// What the keyword arguments say: the query pairs (for the library's parser and for a
/// pickle), and the camera-view target (`view_camera=Camera`).
struct ViewArgs {
    pairs: Vec<(String, String)>,
    target: Option<Py<Camera>>,
}

impl ViewArgs {
    fn from_kwargs(view: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let (mut pairs, mut target) = (Vec::new(), None);
        let Some(view) = view else {
            return Ok(ViewArgs { pairs, target });
        };
        let known = known_keys();
        for (k, v) in view.iter() {
            let key: String = k.extract()?;
            if !known.contains(&key.as_str()) {
                return Err(value_err(format!(
                    "unknown keyword argument '{key}' (known: {})",
                    known.join(", ")
                )));
            }
            if v.is_none() {
                continue;
            }
            if key == "view_camera" {
                let cam = v.cast::<Camera>().map_err(|_| {
                    value_err("view_camera: expected an omniwarp.Camera (the target camera)")
                })?;
                target = Some(cam.clone().unbind());
                continue;
            }
            pairs.push((key.clone(), spell(&key, &v, false)?));
        }
        Ok(ViewArgs { pairs, target })
    }

    /// The keyword arguments again (strings, and the target camera), for a pickle.
    fn to_kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.pairs {
            d.set_item(k, v)?;
        }
        if let Some(t) = &self.target {
            d.set_item("view_camera", t.clone_ref(py))?;
        }
        Ok(d)
    }

    /// The one view, its projection and the sampling options for `camera`, with the
    /// library's checks and messages (flags named as keys).
    fn resolve(
        &self,
        py: Python<'_>,
        camera: &omniwarp::Camera,
    ) -> PyResult<(omniwarp::View, Projection, SampleOptions)> {
        let mut spec = query::view_spec(&self.pairs).map_err(value_err)?;
        let sample = query::sample_options(&self.pairs).map_err(value_err)?;
        if let Some(t) = &self.target {
            spec.target = Some(Arc::new(t.get().camera.clone()));
        }
        let method_given = self.pairs.iter().any(|(k, _)| k == "method");
        let projection = camera
            .projection_for(method_given.then_some(spec.method), "the calibration")
            .map_err(|e| value_err(query::query_names(&e.to_string())))?;
        // A fit searches: without the GIL.
        let views = py
            .detach(|| spec.resolve(camera))
            .map_err(|e| value_err(query::query_names(&e.to_string())))?;
        match views.as_slice() {
            [one] if one.name.is_none() => Ok((one.view.clone(), projection, sample)),
            _ => Err(value_err("the options give several views; ask for one")),
        }
    }
}

fn open_engine(py: Python<'_>, backend: &str) -> PyResult<Engine> {
    let choice: EngineChoice = parse_name(backend)?;
    py.detach(|| Engine::open(choice)).map_err(lib_err)
}

// ---------------------------------------------------------------------------------------
// Undistorter
// ---------------------------------------------------------------------------------------

/// One camera, one view and one set of sampling options on one engine, for many images.
///
/// `Undistorter(camera, backend="auto", **view)`: `backend` is `"auto"` (a hardware GPU
/// when there is one, else the native CPU path), `"gpu"`, `"native"` or `"cpu"` (the f64
/// reference); `view` are the service's query keys (`view`, `sf`, `hfov`, `vfov`, `focal`,
/// `k`, `fit`, `balance`, `yaw`, `pitch`, `roll`, `rotvec`, `lon`, `lat`, `rmin`, `rmax`,
/// `size`, `method`, `interp`, `border`, `fill`, `max_footprint`, and `view_camera` as an
/// `omniwarp.Camera`)
/// as Python values: `size=(w, h)`, `k=(fx, fy, cx, cy)`, `rotvec=(x, y, z)`,
/// `lon=(min, max)`, `fill=(r, g, b)`. Pickles as its camera, backend name and view (the
/// engine is opened again where it is unpickled).
#[pyclass(module = "omniwarp", name = "Undistorter", frozen)]
struct Undistorter {
    plan: omniwarp::Undistorter,
    camera: Py<Camera>,
    backend: String,
    args: ViewArgs,
    view_json: String,
}

/// What an input array is: its size, channels and element type.
struct Shape {
    height: u32,
    width: u32,
    channels: usize,
    /// (H, W) rather than (H, W, C).
    flat: bool,
}

fn shape_of(arr: &Bound<'_, PyUntypedArray>) -> PyResult<Shape> {
    let s = arr.shape();
    let (h, w, c, flat) = match *s {
        [h, w] => (h, w, 1, true),
        [h, w, c] => (h, w, c, false),
        _ => {
            return Err(value_err(format!(
                "image: expected an (H, W) or (H, W, C) array, got shape {s:?}"
            )))
        }
    };
    if ![1, 3, 4].contains(&c) {
        return Err(value_err(format!(
            "image: {c} channels (expected 1, 3 or 4), shape {s:?}"
        )));
    }
    let side = |n: usize| u32::try_from(n).map_err(|_| value_err(format!("image: {n} pixels")));
    Ok(Shape {
        height: side(h)?,
        width: side(w)?,
        channels: c,
        flat,
    })
}

/// The samples of `arr` in row-major order: a view of the array's memory when it is
/// C-contiguous, gathered from its strides otherwise.
fn samples<'a, T: Element + Copy>(
    ro: &'a numpy::PyReadonlyArrayDyn<'_, T>,
) -> std::borrow::Cow<'a, [T]> {
    // as_slice also takes Fortran-ordered memory: only C order is row-major.
    let c_order = ro.as_array().is_standard_layout();
    match ro.as_slice() {
        Ok(s) if c_order => std::borrow::Cow::Borrowed(s),
        _ => {
            INPUT_COPIES.fetch_add(1, Ordering::Relaxed);
            let v: ArrayViewD<'_, T> = ro.as_array();
            std::borrow::Cow::Owned(v.iter().copied().collect())
        }
    }
}

/// How many times an input image was copied before the engine read it (a strided array
/// gathered into row-major order, an RGB uint16 array widened to RGBA, a float32 colour image
/// split into planes): C-contiguous images in one of the library's formats are read in place
/// and do not count. A test hook (`omniwarp._input_copies()`), not an API.
static INPUT_COPIES: AtomicUsize = AtomicUsize::new(0);

#[pyfunction]
fn _input_copies() -> usize {
    INPUT_COPIES.load(Ordering::Relaxed)
}

/// `v`'s samples as little-endian bytes: the memory itself on a little-endian machine.
fn le_bytes<T: Sample>(v: &[T]) -> std::borrow::Cow<'_, [u8]> {
    if cfg!(target_endian = "little") {
        std::borrow::Cow::Borrowed(bytemuck::cast_slice(v))
    } else {
        INPUT_COPIES.fetch_add(1, Ordering::Relaxed);
        let mut b = Vec::with_capacity(std::mem::size_of_val(v));
        T::to_le(v, &mut b);
        std::borrow::Cow::Owned(b)
    }
}

/// A sample type of the images: the library's format for each channel count it has one
/// for, and its little-endian bytes.
trait Sample: Element + bytemuck::Pod + Send + Sync + 'static {
    /// The library's format of `channels` samples of this type, where there is one.
    fn format(channels: usize) -> Option<PixelFormat>;
    /// The opaque alpha of an RGB image held as RGBA (integer types).
    fn opaque() -> Option<Self>;
    fn to_le(v: &[Self], out: &mut Vec<u8>);
    /// The samples of little-endian bytes (for uint8 the bytes themselves, no copy).
    fn from_le(b: Vec<u8>) -> Vec<Self>;
}

impl Sample for u8 {
    fn format(channels: usize) -> Option<PixelFormat> {
        match channels {
            1 => Some(PixelFormat::Gray8),
            3 => Some(PixelFormat::Rgb8),
            4 => Some(PixelFormat::Rgba8),
            _ => None,
        }
    }
    fn opaque() -> Option<u8> {
        Some(u8::MAX)
    }
    fn to_le(v: &[u8], out: &mut Vec<u8>) {
        out.extend_from_slice(v);
    }
    fn from_le(b: Vec<u8>) -> Vec<u8> {
        b
    }
}

impl Sample for u16 {
    fn format(channels: usize) -> Option<PixelFormat> {
        match channels {
            1 => Some(PixelFormat::Gray16),
            4 => Some(PixelFormat::Rgba16),
            _ => None,
        }
    }
    fn opaque() -> Option<u16> {
        Some(u16::MAX)
    }
    fn to_le(v: &[u16], out: &mut Vec<u8>) {
        out.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    }
    fn from_le(b: Vec<u8>) -> Vec<u16> {
        b.chunks_exact(2)
            .map(|c| u16::from_le_bytes([c[0], c[1]]))
            .collect()
    }
}

impl Sample for f32 {
    fn format(channels: usize) -> Option<PixelFormat> {
        (channels == 1).then_some(PixelFormat::GrayF32)
    }
    fn opaque() -> Option<f32> {
        None
    }
    fn to_le(v: &[f32], out: &mut Vec<u8>) {
        out.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    }
    fn from_le(b: Vec<u8>) -> Vec<f32> {
        b.chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    }
}

impl Undistorter {
    /// Undistorts an image of sample type `T`: the library's formats directly (uint8 gray /
    /// RGB / RGBA, uint16 gray / RGBA, float32 gray); uint16 RGB as RGBA with alpha 65535 (as
    /// the CLI reads a 16-bit RGB file) and the alpha dropped after; float32 RGB / RGBA one
    /// channel at a time (the kernels sample channels independently; each plane gets its
    /// channel's fill).
    fn run_typed<'py, T: Sample>(
        &self,
        py: Python<'py>,
        arr: &Bound<'py, PyUntypedArray>,
        shape: Shape,
    ) -> PyResult<Bound<'py, PyAny>> {
        let typed = arr
            .cast::<PyArrayDyn<T>>()
            .map_err(|e| value_err(e.to_string()))?;
        let ro = typed.readonly();
        let data = samples(&ro);
        let (w, h, c) = (shape.width, shape.height, shape.channels);
        let plan = &self.plan;
        let opts = *plan.options();
        let out_bytes: Vec<u8> = py
            .detach(|| -> omniwarp::Result<Vec<u8>> {
                // The engine reads the bytes in place: for a C-contiguous array in one of the
                // library's formats, the array's own memory.
                let single = |format: PixelFormat, bytes: &[u8]| {
                    let img = ImageRef::new(w, h, format, bytes)?;
                    plan.run(img).map(|o| o.data)
                };
                if let Some(format) = T::format(c) {
                    return single(format, &le_bytes(&data));
                }
                if let (3, Some(alpha), Some(format)) = (c, T::opaque(), T::format(4)) {
                    // RGB held as RGBA with an opaque alpha (as the CLI reads a 16-bit RGB
                    // file), the alpha dropped after.
                    INPUT_COPIES.fetch_add(1, Ordering::Relaxed);
                    let rgba: Vec<T> = data
                        .chunks_exact(3)
                        .flat_map(|p| [p[0], p[1], p[2], alpha])
                        .collect();
                    let o = single(format, &le_bytes(&rgba))?;
                    let k = std::mem::size_of::<T>();
                    return Ok(o
                        .chunks_exact(4 * k)
                        .flat_map(|p| p[..3 * k].iter().copied())
                        .collect());
                }
                // One channel at a time, each plane with its channel's fill.
                let gray = T::format(1).ok_or_else(|| {
                    omniwarp::Error::Spec(format!("image: {c} channels of this type"))
                })?;
                let k = std::mem::size_of::<T>();
                INPUT_COPIES.fetch_add(1, Ordering::Relaxed);
                let mut planes = Vec::with_capacity(c);
                for ch in 0..c {
                    let plane: Vec<T> = data.iter().skip(ch).step_by(c).copied().collect();
                    let bytes = le_bytes(&plane);
                    let o = SampleOptions {
                        fill: [opts.fill[ch]; 4],
                        ..opts
                    };
                    planes.push(plan.run_with(ImageRef::new(w, h, gray, &bytes)?, &o)?.data);
                }
                let n = planes[0].len() / k;
                let mut out = Vec::with_capacity(n * c * k);
                for i in 0..n {
                    for p in &planes {
                        out.extend_from_slice(&p[i * k..(i + 1) * k]);
                    }
                }
                Ok(out)
            })
            .map_err(lib_err)?;
        drop(data);
        let view = plan.view();
        let (vw, vh) = (view.width as usize, view.height as usize);
        let out = PyArray1::from_vec(py, T::from_le(out_bytes));
        if shape.flat {
            out.reshape([vh, vw]).map(Bound::into_any)
        } else {
            out.reshape([vh, vw, c]).map(Bound::into_any)
        }
    }
}

#[pymethods]
impl Undistorter {
    #[new]
    #[pyo3(signature = (camera, backend = String::from("auto"), **view))]
    fn new(
        py: Python<'_>,
        camera: Bound<'_, Camera>,
        backend: String,
        view: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let args = ViewArgs::from_kwargs(view)?;
        let cam = camera.get().camera.clone();
        let (v, projection, sample) = args.resolve(py, &cam)?;
        let view_json = omniwarp::view::view_json(
            &[omniwarp::NamedView {
                name: None,
                view: v.clone(),
            }],
            projection,
        )
        .map_err(lib_err)?;
        let engine = open_engine(py, &backend)?;
        let plan = py
            .detach(|| omniwarp::Undistorter::new(engine, cam, v, projection, sample))
            .map_err(lib_err)?;
        Ok(Undistorter {
            plan,
            camera: camera.unbind(),
            backend,
            args,
            view_json,
        })
    }

    /// Undistorts `image`: a NumPy array uint8, uint16 or float32, (H, W) or (H, W, C) with C
    /// in 1, 3 or 4, of the calibration's size; C-contiguous (read in place) or strided.
    /// Returns a new array of the view's size with the same dtype and channels.
    fn undistort<'py>(
        &self,
        py: Python<'py>,
        image: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let arr = image.cast::<PyUntypedArray>().map_err(|_| {
            value_err(format!(
                "image: expected a NumPy array, got {}",
                image
                    .get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ))
        })?;
        let shape = shape_of(arr)?;
        let dt = arr.dtype();
        if dt.is_equiv_to(&numpy::dtype::<u8>(py)) {
            self.run_typed::<u8>(py, arr, shape)
        } else if dt.is_equiv_to(&numpy::dtype::<u16>(py)) {
            self.run_typed::<u16>(py, arr, shape)
        } else if dt.is_equiv_to(&numpy::dtype::<f32>(py)) {
            self.run_typed::<f32>(py, arr, shape)
        } else {
            Err(value_err(format!(
                "image: dtype {} (expected uint8, uint16 or float32)",
                dt.str().map(|s| s.to_string()).unwrap_or_default()
            )))
        }
    }

    /// `u(image)` is `u.undistort(image)`.
    fn __call__<'py>(
        &self,
        py: Python<'py>,
        image: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.undistort(py, image)
    }

    /// The view's remap LUT as float32 (H, W, 2): per output pixel the fisheye (x, y) =
    /// (col, row) it shows, OpenCV's convention, so `cv2.remap(img, u.lut(), None,
    /// cv2.INTER_LINEAR)` samples through it. Pixels without a source hold -1e6.
    fn lut<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let flat: Vec<f32> = py
            .detach(|| {
                self.plan
                    .lut()
                    .map(|l| l.map.iter().flat_map(|p| *p).collect())
            })
            .map_err(lib_err)?;
        let v = self.plan.view();
        PyArray1::from_vec(py, flat)
            .reshape([v.height as usize, v.width as usize, 2])
            .map(Bound::into_any)
    }

    /// The coverage mask as uint8 (H, W): 255 where the output pixel's source lies inside
    /// the fisheye image, 0 elsewhere (the CLI's `--mask-out`).
    fn mask<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let m = self.plan.model();
        let img = py
            .detach(|| self.plan.lut().and_then(|l| l.mask(m.width(), m.height())))
            .map_err(lib_err)?;
        PyArray1::from_vec(py, img.data)
            .reshape([img.height as usize, img.width as usize])
            .map(Bound::into_any)
    }

    /// The view as JSON (the CLI's `--view-json`): its kind, size, intrinsics and rotation.
    fn view_json(&self) -> String {
        self.view_json.clone()
    }

    /// The engine's name (the adapter, or which CPU path).
    #[getter]
    fn engine(&self) -> String {
        self.plan.engine().name()
    }

    /// The backend asked for (`auto`, `gpu`, `native`, `cpu`).
    #[getter]
    fn backend(&self) -> String {
        self.backend.clone()
    }

    /// The camera.
    #[getter]
    fn camera(&self, py: Python<'_>) -> Py<Camera> {
        self.camera.clone_ref(py)
    }

    /// The output (width, height).
    #[getter]
    fn size(&self) -> (u32, u32) {
        let v = self.plan.view();
        (v.width, v.height)
    }

    fn __repr__(&self) -> String {
        let v = self.plan.view();
        let kw: Vec<String> = self
            .args
            .pairs
            .iter()
            .map(|(k, v)| format!("{k}={v:?}"))
            .collect();
        format!(
            "omniwarp.Undistorter({}, backend={:?}{}{}) -> {}x{} on {}",
            self.camera.get().__repr__(),
            self.backend,
            if kw.is_empty() { "" } else { ", " },
            kw.join(", "),
            v.width,
            v.height,
            self.plan.engine().name()
        )
        .replace('"', "'")
    }

    /// Pickles as `Undistorter(camera, backend, **view)`: the calibration text and the view
    /// options, not the engine (opened again where it is unpickled, `auto` resolved there).
    fn __getnewargs_ex__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyTuple>, Bound<'py, PyDict>)> {
        let args = PyTuple::new(
            py,
            [
                self.camera.clone_ref(py).into_any(),
                PyString::new(py, &self.backend).into_any().unbind(),
            ],
        )?;
        Ok((args, self.args.to_kwargs(py)?))
    }
}

// ---------------------------------------------------------------------------------------
// Batches of files
// ---------------------------------------------------------------------------------------

/// Undistorts image files into `out_dir` with the CLI's batch semantics (`omniwarp
/// undistort --out-dir`): `inputs` are files, directories (their images) or glob patterns;
/// each output is `out_dir/NAME.png` (or `format="jpeg"`/`"tiff"`), written whole or not at
/// all; a bad file does not stop the batch. Returns a dict: `written` (output paths),
/// `failed` (a list of (input, reason)).
#[pyfunction]
#[pyo3(signature = (inputs, out_dir, camera, backend = String::from("auto"), format = String::from("png"), allow_truncated = false, **view))]
#[allow(clippy::too_many_arguments)]
fn undistort_files<'py>(
    py: Python<'py>,
    inputs: &Bound<'py, PyAny>,
    out_dir: PathBuf,
    camera: Bound<'py, Camera>,
    backend: String,
    format: String,
    allow_truncated: bool,
    view: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let inputs: Vec<PathBuf> = if inputs.cast::<PyString>().is_ok() {
        vec![inputs.extract()?]
    } else if let Ok(p) = inputs.extract::<PathBuf>() {
        vec![p]
    } else {
        inputs
            .try_iter()
            .map_err(|_| value_err("inputs: expected a path or a list of paths"))?
            .map(|i| i?.extract::<PathBuf>())
            .collect::<PyResult<_>>()
            .map_err(|_| value_err("inputs: expected a path or a list of paths"))?
    };
    let extension = parse_name::<omniwarp::batch::OutputFormat>(&format)?.extension();
    let args = ViewArgs::from_kwargs(view)?;
    let cam = camera.get();
    let (v, projection, sample) = args.resolve(py, &cam.camera)?;
    let (found, mut failures) = omniwarp::batch::expand_inputs(&inputs);
    let protected: Vec<&std::path::Path> = cam.path.iter().map(PathBuf::as_path).collect();
    let (jobs, refused) =
        omniwarp::batch::plan_outputs(found, &out_dir, extension, &protected).map_err(lib_err)?;
    failures.extend(refused);
    let mut written = Vec::new();
    if !jobs.is_empty() {
        std::fs::create_dir_all(&out_dir).map_err(|e| {
            value_err(format!(
                "{}: cannot create the output folder: {e}",
                out_dir.display()
            ))
        })?;
        let engine = open_engine(py, &backend)?;
        let model = cam.camera.clone();
        let opts = BatchOptions {
            read: ReadOptions { allow_truncated },
            calib: cam.path.clone(),
            codec_threads: None,
        };
        let failed = py
            .detach(|| -> omniwarp::Result<_> {
                let plan = omniwarp::Undistorter::new(engine, model, v, projection, sample)?;
                Ok(omniwarp::batch::run(&plan, &jobs, &opts, |_| {}))
            })
            .map_err(lib_err)?;
        let bad: std::collections::HashSet<usize> = failed.iter().map(|f| f.index).collect();
        written.extend(
            jobs.iter()
                .enumerate()
                .filter(|(i, _)| !bad.contains(i))
                .map(|(_, j)| j.output.clone()),
        );
        failures.extend(
            failed
                .into_iter()
                .map(|f| InputFailure::new(&f.input, one_line(&f.error))),
        );
    }
    let report = PyDict::new(py);
    let written: Vec<String> = written
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    report.set_item("written", written)?;
    let failed: Vec<(String, String)> = failures
        .iter()
        .map(|f| (f.path.to_string_lossy().into_owned(), f.reason.clone()))
        .collect();
    report.set_item("failed", failed)?;
    Ok(report)
}

/// The native module `omniwarp._omniwarp` (re-exported by the package `omniwarp`).
#[pymodule]
fn _omniwarp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Camera>()?;
    m.add_class::<Undistorter>()?;
    m.add_function(wrap_pyfunction!(undistort_files, m)?)?;
    m.add_function(wrap_pyfunction!(_input_copies, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("VIEW_KEYS", known_keys())?;
    Ok(())
}
