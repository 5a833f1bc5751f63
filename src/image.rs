//! Image containers and sampling options, separate from the algorithms that use them.

use crate::error::{Error, Result};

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

    /// Every format, for tests and listings.
    pub const ALL: [PixelFormat; 6] = [
        PixelFormat::Gray8,
        PixelFormat::Rgb8,
        PixelFormat::Rgba8,
        PixelFormat::Gray16,
        PixelFormat::Rgba16,
        PixelFormat::GrayF32,
    ];
}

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
        Ok(ImageBuf {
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
        let d = &self.data;
        match f.sample_bytes() {
            1 => f64::from(d[i]),
            2 => f64::from(u16::from_le_bytes([d[i], d[i + 1]])),
            _ => f64::from(f32::from_le_bytes([d[i], d[i + 1], d[i + 2], d[i + 3]])),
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
}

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

/// How the remap and undistortion kernels sample the source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleOptions {
    /// Interpolation.
    pub interp: Interp,
    /// Border handling.
    pub border: Border,
    /// The constant border value per channel, in the format's units (0..255 for 8-bit).
    pub fill: [f64; 4],
}

impl SampleOptions {
    /// Checks the fill against the pixel format it will be written in: finite, and for 8- and
    /// 16-bit formats a whole number in 0..=255 or 0..=65535 (no silent clamping or rounding).
    pub fn validate(&self, format: PixelFormat) -> crate::error::Result<()> {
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

    /// The entry of output pixel (col `x`, row `y`).
    pub fn at(&self, x: u32, y: u32) -> [f32; 2] {
        self.map[y as usize * self.width as usize + x as usize]
    }
}
