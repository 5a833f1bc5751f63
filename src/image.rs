//! Image containers and sampling options, separate from the algorithms that use them.

use crate::error::{clip, Error, Result};

/// Largest image side accepted anywhere (far beyond any sensor; guards against absurd sizes).
pub const MAX_SIDE: u32 = 1 << 16;

/// Largest pixel count accepted (1 Gpixel).
pub const MAX_PIXELS: u64 = 1 << 30;

/// Pixel layouts the kernels read and write. Samples are little-endian, rows tightly packed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PixelFormat {
    /// One 8-bit channel.
    Gray8,
    /// Three 8-bit channels.
    Rgb8,
    /// Four 8-bit channels.
    Rgba8,
    /// One 16-bit channel.
    Gray16,
    /// Four 16-bit channels.
    Rgba16,
    /// One f32 channel.
    GrayF32,
}

impl PixelFormat {
    /// Channels per pixel.
    pub const fn channels(self) -> u32 {
        match self {
            PixelFormat::Gray8 | PixelFormat::Gray16 | PixelFormat::GrayF32 => 1,
            PixelFormat::Rgb8 => 3,
            PixelFormat::Rgba8 | PixelFormat::Rgba16 => 4,
        }
    }

    /// Bytes per channel sample.
    pub const fn sample_bytes(self) -> u32 {
        match self {
            PixelFormat::Gray8 | PixelFormat::Rgb8 | PixelFormat::Rgba8 => 1,
            PixelFormat::Gray16 | PixelFormat::Rgba16 => 2,
            PixelFormat::GrayF32 => 4,
        }
    }

    /// Bytes per pixel.
    pub const fn pixel_bytes(self) -> u32 {
        self.channels() * self.sample_bytes()
    }

    /// Largest sample value of integer formats (255, 65535); `None` for f32.
    pub const fn max_value(self) -> Option<f64> {
        match self.sample_bytes() {
            1 => Some(255.0),
            2 => Some(65535.0),
            _ => None,
        }
    }
}

crate::names::spelled_enum!(PixelFormat, "pixel format", {
    Gray8 => "gray8",
    Rgb8 => "rgb8",
    Rgba8 => "rgba8",
    Gray16 => "gray16",
    Rgba16 => "rgba16",
    GrayF32 => "grayf32",
});

/// An image: size, format and tightly packed little-endian samples, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageBuf {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixel layout.
    pub format: PixelFormat,
    /// `width * height * format.pixel_bytes()` bytes.
    pub data: Vec<u8>,
}

/// Checks an image size against [`MAX_SIDE`] and [`MAX_PIXELS`].
pub fn check_size(what: &'static str, width: u32, height: u32) -> Result<()> {
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(Error::param(
            what,
            format!("{width}x{height}: each side must be 1 to {MAX_SIDE} pixels"),
        ));
    }
    if u64::from(width) * u64::from(height) > MAX_PIXELS {
        return Err(Error::param(
            what,
            format!("{width}x{height} is more than {MAX_PIXELS} pixels"),
        ));
    }
    Ok(())
}

impl ImageBuf {
    /// An image filled with zeros.
    pub fn new(width: u32, height: u32, format: PixelFormat) -> Result<Self> {
        check_size("image size", width, height)?;
        let len = width as usize * height as usize * format.pixel_bytes() as usize;
        Ok(ImageBuf {
            width,
            height,
            format,
            data: vec![0; len],
        })
    }

    /// Wraps existing bytes, checking their length.
    pub fn from_bytes(width: u32, height: u32, format: PixelFormat, data: Vec<u8>) -> Result<Self> {
        ImageRef::new(width, height, format, &data)?;
        Ok(ImageBuf {
            width,
            height,
            format,
            data,
        })
    }

    /// Bytes per row.
    pub fn stride(&self) -> usize {
        self.as_image_ref().stride()
    }

    /// Channel `c` of pixel (col `x`, row `y`) as f64 in the format's units (0..255,
    /// 0..65535, or the f32 value).
    pub fn get(&self, x: u32, y: u32, c: u32) -> f64 {
        self.as_image_ref().get(x, y, c)
    }

    /// The image borrowed as an [`ImageRef`] (no copy).
    pub fn as_image_ref(&self) -> ImageRef<'_> {
        ImageRef {
            width: self.width,
            height: self.height,
            format: self.format,
            data: &self.data,
        }
    }

    /// The image as 8-bit RGB (for display): gray repeated, alpha dropped, 16 bits scaled to
    /// 8, f32 gray read as 0..1 (clamped); rounded to nearest.
    ///
    /// ```
    /// use omniwarp::{ImageBuf, PixelFormat};
    /// let mut img = ImageBuf::new(1, 1, PixelFormat::Gray16)?;
    /// img.set(0, 0, 0, 65535.0);
    /// assert_eq!(img.to_rgb8().data, [255, 255, 255]);
    /// # Ok::<(), omniwarp::Error>(())
    /// ```
    pub fn to_rgb8(&self) -> ImageBuf {
        let to8 = |v: f64| match self.format.max_value() {
            Some(max) => (v * 255.0 / max).round() as u8,
            None => (v.clamp(0.0, 1.0) * 255.0).round() as u8,
        };
        let gray = self.format.channels() < 3;
        let mut data = Vec::with_capacity(self.width as usize * self.height as usize * 3);
        for y in 0..self.height {
            for x in 0..self.width {
                let c = |c| to8(self.get(x, y, if gray { 0 } else { c }));
                data.extend([c(0), c(1), c(2)]);
            }
        }
        ImageBuf {
            width: self.width,
            height: self.height,
            format: PixelFormat::Rgb8,
            data,
        }
    }

    /// Sets channel `c` of pixel (`x`, `y`) from a value already rounded and clamped to the
    /// format's range (see [`quantize`]).
    pub fn set(&mut self, x: u32, y: u32, c: u32, v: f64) {
        let f = self.format;
        let i = (y as usize * self.width as usize + x as usize) * f.pixel_bytes() as usize
            + (c * f.sample_bytes()) as usize;
        match f.sample_bytes() {
            1 => self.data[i] = v as u8,
            2 => self.data[i..i + 2].copy_from_slice(&(v as u16).to_le_bytes()),
            _ => self.data[i..i + 4].copy_from_slice(&(v as f32).to_le_bytes()),
        }
    }
}

/// A borrowed image: the same layout as [`ImageBuf`] over bytes someone else owns (an
/// [`ImageBuf`], a NumPy array, a mapped video frame), read in place. Every op that reads a
/// source image takes one, or anything that converts into one (`&ImageBuf` does).
///
/// ```
/// use omniwarp::image::{ImageBuf, ImageRef, PixelFormat};
/// let bytes = [10u8, 20, 30, 40, 50, 60];
/// let img = ImageRef::new(3, 2, PixelFormat::Gray8, &bytes)?;
/// assert_eq!(img.get(2, 1, 0), 60.0);
/// let owned: ImageBuf = img.to_image_buf();
/// assert_eq!(owned.as_image_ref().data, &bytes);
/// assert!(ImageRef::new(3, 3, PixelFormat::Gray8, &bytes).is_err()); // 6 bytes, 9 wanted
/// # Ok::<(), omniwarp::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageRef<'a> {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixel layout.
    pub format: PixelFormat,
    /// `width * height * format.pixel_bytes()` bytes.
    pub data: &'a [u8],
}

impl<'a> ImageRef<'a> {
    /// Borrows `data` as an image, checking the size and the data's length.
    pub fn new(width: u32, height: u32, format: PixelFormat, data: &'a [u8]) -> Result<Self> {
        check_size("image size", width, height)?;
        let want = width as usize * height as usize * format.pixel_bytes() as usize;
        if data.len() != want {
            return Err(Error::param(
                "image data",
                format!(
                    "{} bytes for a {width}x{height} {format:?} image (expected {want})",
                    data.len()
                ),
            ));
        }
        Ok(ImageRef {
            width,
            height,
            format,
            data,
        })
    }

    /// Bytes per row.
    pub fn stride(&self) -> usize {
        self.width as usize * self.format.pixel_bytes() as usize
    }

    /// Channel `c` of pixel (col `x`, row `y`) as f64 in the format's units (0..255,
    /// 0..65535, or the f32 value).
    pub fn get(&self, x: u32, y: u32, c: u32) -> f64 {
        let f = self.format;
        let i = (y as usize * self.width as usize + x as usize) * f.pixel_bytes() as usize
            + (c * f.sample_bytes()) as usize;
        let d = self.data;
        match f.sample_bytes() {
            1 => f64::from(d[i]),
            2 => f64::from(u16::from_le_bytes([d[i], d[i + 1]])),
            _ => f64::from(f32::from_le_bytes([d[i], d[i + 1], d[i + 2], d[i + 3]])),
        }
    }

    /// A copy that owns its pixels.
    pub fn to_image_buf(&self) -> ImageBuf {
        ImageBuf {
            width: self.width,
            height: self.height,
            format: self.format,
            data: self.data.to_vec(),
        }
    }
}

impl<'a> From<&'a ImageBuf> for ImageRef<'a> {
    fn from(img: &'a ImageBuf) -> Self {
        img.as_image_ref()
    }
}

/// Rounds half up and clamps to an integer format's range; f32 values pass through.
pub fn quantize(format: PixelFormat, v: f64) -> f64 {
    match format.max_value() {
        Some(max) => (v + 0.5).floor().clamp(0.0, max),
        None => v,
    }
}

/// Interpolation of the source image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Interp {
    /// The nearest pixel (round half up).
    Nearest,
    /// Bilinear over the pixels at floor and floor + 1.
    #[default]
    Bilinear,
    /// Bicubic convolution with OpenCV's a = -0.75 over 4 x 4 pixels.
    Bicubic,
    /// Footprint-aware anti-aliasing: bilinear where the view does not minify, the mean of the
    /// source over each output pixel's footprint (bicubic samples, one per source pixel along
    /// each side) where it does (see [`crate::footprint`]; bounded by
    /// [`SampleOptions::max_footprint`]).
    Area,
}

crate::names::spelled_enum!(Interp, "interpolation", {
    Nearest => "nearest",
    Bilinear => "bilinear",
    Bicubic => "bicubic",
    Area => "area",
});

/// The default bound on [`Interp::Area`]'s footprint, in source pixels per output pixel
/// ([`SampleOptions::max_footprint`]).
pub const DEFAULT_MAX_FOOTPRINT: f64 = 16.0;
/// The largest bound accepted (at most 64 x 64 bicubic samples per pixel).
pub const MAX_FOOTPRINT: f64 = 64.0;

/// What a sample outside the source image reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Border {
    /// The fill value.
    #[default]
    Constant,
    /// The nearest edge pixel (OpenCV BORDER_REPLICATE: aaa|abcd|ddd).
    Replicate,
    /// Mirrored with the edge repeated (OpenCV BORDER_REFLECT: cba|abcd|dcb).
    Reflect,
    /// Where the sample point lies outside the pixel-centre rectangle [0, W-1] x [0, H-1] (or
    /// has no source), the destination pixel is left as it was; inside it, neighbours beyond
    /// the edge replicate.
    Transparent,
}

crate::names::spelled_enum!(Border, "border", {
    Constant => "constant",
    Replicate => "replicate",
    Reflect => "reflect",
    Transparent => "transparent",
});

/// How the remap and undistortion kernels sample the source.
///
/// With serde (field names as the CLI's `--interp`, `--border`, `--fill`; missing fields take
/// their defaults, unknown ones are refused), `fill` is one number, 3 or 4 numbers (as an
/// array or a comma-separated string: `"0,0,0"`), as [`parse_fill`] reads it.
///
/// ```
/// use omniwarp::{Border, Interp, SampleOptions};
/// let o: SampleOptions = serde_json::from_str(r#"{"interp": "bicubic", "fill": "10,20,30"}"#)?;
/// assert_eq!(o.interp, Interp::Bicubic);
/// assert_eq!(o.border, Border::Constant);
/// assert_eq!(o.fill, [10.0, 20.0, 30.0, 255.0]);
/// # Ok::<(), serde_json::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SampleOptions {
    /// Interpolation.
    pub interp: Interp,
    /// Border handling.
    pub border: Border,
    /// The constant border value per channel, in the format's units (0..255 for 8-bit).
    #[serde(deserialize_with = "de_fill")]
    pub fill: [f64; 4],
    /// [`Interp::Area`]'s bound on the footprint's axes, in source pixels per output pixel
    /// (1 to [`MAX_FOOTPRINT`]; default
    /// [`DEFAULT_MAX_FOOTPRINT`]): a view that minifies more reads at most a
    /// fixed box per pixel (at most ceil(m)^2 bicubic samples). Ignored by the other
    /// interpolations.
    pub max_footprint: f64,
}

/// A fill value as the CLI's `--fill` takes it: one value (every channel), three (RGB, alpha
/// 255) or four, separated by commas, each finite and within 0..=65535. The errors are
/// [`Error::Spec`], naming `--fill`.
///
/// ```
/// assert_eq!(omniwarp::image::parse_fill("7")?, [7.0; 4]);
/// assert!(omniwarp::image::parse_fill("1,2").is_err());
/// # Ok::<(), omniwarp::Error>(())
/// ```
pub fn parse_fill(text: &str) -> Result<[f64; 4]> {
    let vals: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(|| {
            Error::spec(format!(
                "--fill {text:?}: expected finite numbers separated by commas"
            ))
        })?;
    fill_from(&vals, text)
}

fn fill_from(vals: &[f64], text: &str) -> Result<[f64; 4]> {
    if let Some(v) = vals.iter().find(|v| !(0.0..=65535.0).contains(*v)) {
        return Err(Error::spec(format!(
            "--fill {v}: must be in 0..255 (8-bit) or 0..65535 (16-bit)"
        )));
    }
    match vals[..] {
        [v] => Ok([v; 4]),
        [a, b, c] => Ok([a, b, c, 255.0]),
        [a, b, c, d] => Ok([a, b, c, d]),
        _ => Err(Error::spec(format!(
            "--fill {text:?}: give 1, 3 or 4 values"
        ))),
    }
}

fn de_fill<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<[f64; 4], D::Error> {
    use serde::de::Error as _;
    let vals = crate::de::numbers(d)?;
    match vals {
        crate::de::Numbers::Text(t) => parse_fill(&t).map_err(D::Error::custom),
        crate::de::Numbers::List(v) => {
            let text = v
                .iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(",");
            if v.iter().any(|x| !x.is_finite()) {
                return Err(D::Error::custom(format!(
                    "--fill {text:?}: expected finite numbers separated by commas"
                )));
            }
            fill_from(&v, &text).map_err(D::Error::custom)
        }
    }
}

/// An image size, `WxH` (width first, as ffmpeg and ImageMagick) in text and serde.
///
/// ```
/// let s: omniwarp::image::Size = "640x480".parse()?;
/// assert_eq!((s.width, s.height), (640, 480));
/// assert_eq!(s.to_string(), "640x480");
/// # Ok::<(), omniwarp::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Size {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl Size {
    /// `WxH` parsed: each side 1..=[`MAX_SIDE`], at most [`MAX_PIXELS`]; the error message
    /// (the CLI's, quoting the text) without the [`Error`] wrapper.
    pub fn parse_message(s: &str) -> std::result::Result<Self, String> {
        let (w, h) = s
            .split_once(['x', 'X'])
            .ok_or_else(|| format!("{s:?} is not WxH (e.g. 640x480: 640 wide, 480 high)"))?;
        let side = |v: &str| {
            v.trim()
                .parse::<u32>()
                .ok()
                .filter(|&n| n > 0 && n <= MAX_SIDE)
                .ok_or_else(|| format!("{v:?} in {s:?} is not a size from 1 to {MAX_SIDE}"))
        };
        let size = Size {
            width: side(w)?,
            height: side(h)?,
        };
        let pixels = u64::from(size.width) * u64::from(size.height);
        if pixels > MAX_PIXELS {
            return Err(format!(
                "{s:?} is {pixels} pixels, more than the limit of {MAX_PIXELS}"
            ));
        }
        Ok(size)
    }
}

impl std::fmt::Display for Size {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.width, self.height)
    }
}

impl std::str::FromStr for Size {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Size::parse_message(s).map_err(|m| Error::spec(format!("--size: {}", clip(&m))))
    }
}

impl serde::Serialize for Size {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Size {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        Size::parse_message(&s)
            .map_err(|m| serde::de::Error::custom(format!("--size: {}", clip(&m))))
    }
}

impl SampleOptions {
    /// Checks the fill against the pixel format it will be written in: finite, and for 8- and
    /// 16-bit formats a whole number in 0..=255 or 0..=65535 (no silent clamping or rounding).
    pub fn validate(&self, format: PixelFormat) -> crate::error::Result<()> {
        let m = self.max_footprint;
        if !(1.0..=MAX_FOOTPRINT).contains(&m) {
            return Err(crate::error::Error::param(
                "max_footprint",
                format!("{m}: needs 1 to {} source pixels", MAX_FOOTPRINT),
            ));
        }
        for &v in &self.fill {
            let ok = v.is_finite()
                && match format.max_value() {
                    Some(max) => v >= 0.0 && v <= max && v.fract() == 0.0,
                    None => true,
                };
            if !ok {
                let want = match format.max_value() {
                    Some(max) => format!("a whole number from 0 to {max}"),
                    None => "a finite number".into(),
                };
                return Err(crate::error::Error::param(
                    "fill",
                    format!("{v} for {format:?} pixels: needs {want}"),
                ));
            }
        }
        Ok(())
    }
}

impl Default for SampleOptions {
    fn default() -> Self {
        SampleOptions {
            interp: Interp::Bilinear,
            border: Border::Constant,
            fill: [0.0; 4],
            max_footprint: DEFAULT_MAX_FOOTPRINT,
        }
    }
}

/// Marks a LUT entry with no source pixel: both coordinates are this value, outside any image,
/// so `cv2.remap` (and omniwarp's remap) give the border there.
pub const NO_SOURCE: f32 = -1.0e6;

/// A remap look-up table: for every output pixel the source (col, row), f32, row-major.
/// This is the `.npy` layout (H, W, 2) with `[..., 0]` = mapx = column, `[..., 1]` = mapy = row.
#[derive(Debug, Clone, PartialEq)]
pub struct RemapLut {
    /// Output width.
    pub width: u32,
    /// Output height.
    pub height: u32,
    /// `width * height` entries of (col, row); [`NO_SOURCE`] where there is none.
    pub map: Vec<[f32; 2]>,
}

impl RemapLut {
    /// Wraps a map, checking its length.
    pub fn new(width: u32, height: u32, map: Vec<[f32; 2]>) -> Result<Self> {
        check_size("LUT size", width, height)?;
        if map.len() != width as usize * height as usize {
            return Err(Error::param(
                "LUT",
                format!("{} entries for {width}x{height}", map.len()),
            ));
        }
        Ok(RemapLut { width, height, map })
    }

    /// The coverage mask of the LUT over a `source_width` x `source_height` source: 255 where
    /// the output pixel's source lies inside the source image's pixel centres
    /// (0..=W-1, 0..=H-1), 0 elsewhere (and where there is no source), as `Gray8`.
    pub fn mask(&self, source_width: u32, source_height: u32) -> Result<ImageBuf> {
        let (w, h) = (source_width as f32 - 1.0, source_height as f32 - 1.0);
        let data = self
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
        ImageBuf::from_bytes(self.width, self.height, PixelFormat::Gray8, data)
    }

    /// The entry of output pixel (col `x`, row `y`).
    pub fn at(&self, x: u32, y: u32) -> [f32; 2] {
        self.map[y as usize * self.width as usize + x as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converts_every_format_to_rgb8() -> Result<()> {
        for format in PixelFormat::ALL {
            let mut img = ImageBuf::new(3, 1, format)?;
            let top = format.max_value().unwrap_or(1.0);
            for c in 0..format.channels() {
                img.set(1, 0, c, top);
                img.set(2, 0, c, top * f64::from(c + 1) / 5.0);
            }
            let rgb = img.to_rgb8();
            assert_eq!(
                (rgb.width, rgb.height, rgb.format),
                (3, 1, PixelFormat::Rgb8)
            );
            assert_eq!(rgb.data[..6], [0, 0, 0, 255, 255, 255], "{format:?}");
            // A fifth, two and three fifths of the range, per channel (gray: the first).
            let want: Vec<u8> = (0..3)
                .map(|c| if format.channels() < 3 { 0 } else { c })
                .map(|c| 51 * (c as u8 + 1))
                .collect();
            assert_eq!(rgb.data[6..], want[..], "{format:?}");
        }
        Ok(())
    }
}
