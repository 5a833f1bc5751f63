//! Image files (PNG, JPEG, TIFF) <-> [`ImageBuf`], keeping bit depth and channels.
//!
//! JPEG is decoded by libjpeg-turbo's decoder ([`crate::io`]'s `jpeg` module), so the pixels
//! equal OpenCV's `imread` and PIL's byte for byte; PNG and TIFF by the `image` crate. The
//! kernels take Gray8, Rgb8, Rgba8, Gray16, Rgba16 and GrayF32; a file whose layout is none of
//! these (grey + alpha, 16-bit RGB) is read expanded to one ([`FileLayout`] says how) and
//! [`write_as`] / [`encode_as`] store it back in the file's own layout. The expansion is exact:
//! every channel is sampled independently, so an R = G = B image stays R = G = B.

use std::path::Path;

use ::image::{DynamicImage, ImageFormat, ImageReader, Limits};

use crate::error::{Error, Result};
use crate::image::{check_size, ImageBuf, PixelFormat, MAX_PIXELS, MAX_SIDE};

fn bad(path: &Path, msg: impl Into<String>) -> Error {
    Error::BadFile {
        path: path.to_path_buf(),
        msg: msg.into(),
    }
}

/// How [`read_with`] and [`decode_bytes_with`] treat a damaged file.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Decode a truncated or corrupt JPEG anyway (libjpeg fills what is missing with grey) and
    /// report its problem in [`Decoded::warning`] instead of failing. Default false: such a file
    /// is an error. PNG and TIFF decoders cannot go on past damage, so for them it changes
    /// nothing.
    pub allow_truncated: bool,
}

/// How a file's pixels were laid out, when the [`ImageBuf`] holds them expanded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum FileLayout {
    /// The buffer's own format is the file's.
    #[default]
    AsIs,
    /// Grey + alpha (8 or 16 bits), held as RGBA with R = G = B.
    GrayAlpha,
    /// 16-bit RGB, held as RGBA16 with alpha 65535.
    Rgb16,
}

/// An image as read from a file.
#[derive(Debug, Clone)]
pub struct Decoded {
    /// The pixels, in a format the kernels take.
    pub image: ImageBuf,
    /// The file's own layout, for [`write_as`] / [`encode_as`].
    pub layout: FileLayout,
    /// With [`ReadOptions::allow_truncated`]: what was wrong with the file, if anything
    /// (libjpeg's first warning, e.g. "Premature end of JPEG file").
    pub warning: Option<String>,
}

/// Reads an image; the size is checked from the header before any pixel is decoded
/// (decompression bombs). Gray stays gray, 16 bits stay 16 bits; gray + alpha and 16-bit RGB
/// become RGBA (use [`read_with`] to learn the file's layout and write it back). A truncated or
/// corrupt file is an error.
pub fn read(path: impl AsRef<Path>) -> Result<ImageBuf> {
    Ok(read_with(path, &ReadOptions::default())?.image)
}

/// Decodes an image held in memory (`name` labels errors), like [`read`].
pub fn decode_bytes(bytes: &[u8], name: impl AsRef<Path>) -> Result<ImageBuf> {
    Ok(decode_bytes_with(bytes, name, &ReadOptions::default())?.image)
}

/// Reads an image with options, also telling its file layout and any warning.
///
/// ```
/// use omniwarp::io::image::{read_with, ReadOptions};
/// let opts = ReadOptions { allow_truncated: true };
/// let d = read_with("assets/matsuren_0/image.jpg", &opts)?;
/// assert!(d.warning.is_none());
/// # Ok::<(), omniwarp::Error>(())
/// ```
pub fn read_with(path: impl AsRef<Path>, opts: &ReadOptions) -> Result<Decoded> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| bad(path, format!("cannot read: {e}")))?;
    decode_bytes_with(&bytes, path, opts)
}

/// Decodes an image held in memory with options (`name` labels errors).
pub fn decode_bytes_with(
    bytes: &[u8],
    name: impl AsRef<Path>,
    opts: &ReadOptions,
) -> Result<Decoded> {
    let path = name.as_ref();
    if super::jpeg::is_jpeg(bytes) {
        let d = super::jpeg::decode(bytes).map_err(|e| bad(path, format!("bad JPEG: {e}")))?;
        let warning = match d.warnings.first() {
            None => None,
            Some(_) if opts.allow_truncated => Some(format!(
                "{}: truncated or corrupt JPEG decoded anyway: {}",
                path.display(),
                d.warnings.join("; ")
            )),
            Some(_) => {
                return Err(bad(
                    path,
                    format!(
                        "truncated or corrupt JPEG: {} (allow_truncated decodes it anyway)",
                        d.warnings.join("; ")
                    ),
                ))
            }
        };
        return Ok(Decoded {
            image: d.image,
            layout: FileLayout::AsIs,
            warning,
        });
    }
    let reader = ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| bad(path, format!("cannot read: {e}")))?;
    match reader.format() {
        Some(ImageFormat::Png | ImageFormat::Tiff) => {}
        // The `image` crate's own JPEG guess (the SOI alone) is not a JPEG libjpeg can read.
        Some(ImageFormat::Jpeg) => return Err(bad(path, "bad JPEG: no marker after SOI")),
        _ => return Err(bad(path, "not a PNG, JPEG or TIFF image")),
    }
    let (image, layout) = decode(reader, path)?;
    Ok(Decoded {
        image,
        layout,
        warning: None,
    })
}

fn decode<R: std::io::BufRead + std::io::Seek>(
    mut reader: ImageReader<R>,
    path: &Path,
) -> Result<(ImageBuf, FileLayout)> {
    let mut limits = Limits::default();
    limits.max_image_width = Some(MAX_SIDE);
    limits.max_image_height = Some(MAX_SIDE);
    // 16-bit RGBA of the largest accepted image, plus the decoder's own buffers.
    limits.max_alloc = Some(MAX_PIXELS * 8 + (64 << 20));
    reader.limits(limits);
    let img = reader
        .decode()
        .map_err(|e| bad(path, format!("cannot decode: {e}")))?;
    check_size("image size", img.width(), img.height()).map_err(|e| bad(path, e.to_string()))?;
    let (w, h) = (img.width(), img.height());
    let (format, data, layout) = match img {
        DynamicImage::ImageLuma8(b) => (PixelFormat::Gray8, b.into_raw(), FileLayout::AsIs),
        DynamicImage::ImageRgb8(b) => (PixelFormat::Rgb8, b.into_raw(), FileLayout::AsIs),
        DynamicImage::ImageRgba8(b) => (PixelFormat::Rgba8, b.into_raw(), FileLayout::AsIs),
        DynamicImage::ImageLumaA8(_) => (
            PixelFormat::Rgba8,
            img.to_rgba8().into_raw(),
            FileLayout::GrayAlpha,
        ),
        DynamicImage::ImageLuma16(b) => (PixelFormat::Gray16, le16(b.into_raw()), FileLayout::AsIs),
        DynamicImage::ImageRgba16(b) => (PixelFormat::Rgba16, le16(b.into_raw()), FileLayout::AsIs),
        DynamicImage::ImageRgb16(_) => (
            PixelFormat::Rgba16,
            le16(img.to_rgba16().into_raw()),
            FileLayout::Rgb16,
        ),
        DynamicImage::ImageLumaA16(_) => (
            PixelFormat::Rgba16,
            le16(img.to_rgba16().into_raw()),
            FileLayout::GrayAlpha,
        ),
        other => {
            return Err(bad(
                path,
                format!(
                    "{:?} images are not supported (8/16-bit gray, gray + alpha, RGB, RGBA are)",
                    other.color()
                ),
            ))
        }
    };
    Ok((ImageBuf::from_bytes(w, h, format, data)?, layout))
}

fn le16(v: Vec<u16>) -> Vec<u8> {
    v.into_iter().flat_map(u16::to_le_bytes).collect()
}

fn ne16(b: &[u8]) -> Vec<u16> {
    b.chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect()
}

/// The `image` crate's view of an [`ImageBuf`], in the file layout `layout` where the buffer
/// holds it expanded (RGBA -> grey + alpha takes R and A; RGBA16 -> RGB16 drops A).
fn to_dynamic(img: &ImageBuf, path: &Path, layout: FileLayout) -> Result<DynamicImage> {
    let (w, h) = (img.width, img.height);
    let short = || bad(path, "internal: image buffer has the wrong length");
    let pick = |keep: &[usize], step: usize| -> Vec<u8> {
        img.data
            .chunks_exact(step)
            .flat_map(|p| keep.iter().map(move |&i| p[i]))
            .collect()
    };
    Ok(match (img.format, layout) {
        (PixelFormat::Rgba8, FileLayout::GrayAlpha) => DynamicImage::ImageLumaA8(
            ::image::GrayAlphaImage::from_raw(w, h, pick(&[0, 3], 4)).ok_or_else(short)?,
        ),
        (PixelFormat::Rgba16, FileLayout::GrayAlpha) => DynamicImage::ImageLumaA16(
            ::image::ImageBuffer::from_raw(w, h, ne16(&pick(&[0, 1, 6, 7], 8)))
                .ok_or_else(short)?,
        ),
        (PixelFormat::Rgba16, FileLayout::Rgb16) => DynamicImage::ImageRgb16(
            ::image::ImageBuffer::from_raw(w, h, ne16(&pick(&[0, 1, 2, 3, 4, 5], 8)))
                .ok_or_else(short)?,
        ),
        (PixelFormat::Gray8, _) => DynamicImage::ImageLuma8(
            ::image::GrayImage::from_raw(w, h, img.data.clone()).ok_or_else(short)?,
        ),
        (PixelFormat::Rgb8, _) => DynamicImage::ImageRgb8(
            ::image::RgbImage::from_raw(w, h, img.data.clone()).ok_or_else(short)?,
        ),
        (PixelFormat::Rgba8, _) => DynamicImage::ImageRgba8(
            ::image::RgbaImage::from_raw(w, h, img.data.clone()).ok_or_else(short)?,
        ),
        (PixelFormat::Gray16, _) => DynamicImage::ImageLuma16(
            ::image::ImageBuffer::from_raw(w, h, ne16(&img.data)).ok_or_else(short)?,
        ),
        (PixelFormat::Rgba16, _) => DynamicImage::ImageRgba16(
            ::image::ImageBuffer::from_raw(w, h, ne16(&img.data)).ok_or_else(short)?,
        ),
        (PixelFormat::GrayF32, _) => {
            return Err(bad(
                path,
                "gray f32 images cannot be written as PNG/JPEG/TIFF here",
            ))
        }
    })
}

/// The file format chosen by a path's extension (png, jpg/jpeg, tif/tiff).
pub fn format_for(path: &Path) -> Result<ImageFormat> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "png" => Ok(ImageFormat::Png),
        "jpg" | "jpeg" => Ok(ImageFormat::Jpeg),
        "tif" | "tiff" => Ok(ImageFormat::Tiff),
        _ => Err(bad(
            path,
            "unknown output extension (use .png, .jpg or .tiff)",
        )),
    }
}

/// Encodes an image in memory as `format` (PNG, JPEG, TIFF); `name` labels errors. JPEG takes
/// 8-bit gray and RGB only (RGBA loses nothing by being refused: use PNG).
pub fn encode(img: &ImageBuf, format: ImageFormat, name: impl AsRef<Path>) -> Result<Vec<u8>> {
    encode_as(img, format, name, FileLayout::AsIs)
}

/// [`encode`] in a file layout: an RGBA buffer read from a grey + alpha file
/// ([`Decoded::layout`]) is stored as grey + alpha again, an RGBA16 one read from 16-bit RGB as
/// 16-bit RGB. A layout that does not fit the buffer's format (e.g. `Rgb16` for Gray8) is
/// ignored.
pub fn encode_as(
    img: &ImageBuf,
    format: ImageFormat,
    name: impl AsRef<Path>,
    layout: FileLayout,
) -> Result<Vec<u8>> {
    let path = name.as_ref();
    if format == ImageFormat::Jpeg && !matches!(img.format, PixelFormat::Gray8 | PixelFormat::Rgb8)
    {
        return Err(bad(
            path,
            format!(
                "JPEG cannot hold {:?} pixels; use .png or .tiff",
                img.format
            ),
        ));
    }
    if format == ImageFormat::Jpeg {
        return encode_jpeg(img, path);
    }
    let dynamic = to_dynamic(img, path, layout)?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    dynamic
        .write_to(&mut bytes, format)
        .map_err(|e| bad(path, format!("cannot encode: {e}")))?;
    Ok(bytes.into_inner())
}

/// The quality of the JPEGs omniwarp writes (libjpeg's scale, 1 to 100; the `image` crate's
/// and PIL's default).
pub const JPEG_QUALITY: u8 = 75;

/// The widest and tallest JPEG libjpeg(-turbo) writes (its `JPEG_MAX_DIMENSION`; the format's
/// own 16-bit fields would allow 65535).
pub const JPEG_MAX_SIDE: u32 = 65500;

/// An 8-bit gray or RGB image as a baseline JPEG of [`JPEG_QUALITY`]: libjpeg-turbo's encoder
/// with its defaults (4:2:0 chroma for RGB; see `io::jpeg::encode`).
fn encode_jpeg(img: &ImageBuf, path: &Path) -> Result<Vec<u8>> {
    let channels = match img.format {
        PixelFormat::Rgb8 => 3,
        _ => 1,
    };
    if img.width > JPEG_MAX_SIDE || img.height > JPEG_MAX_SIDE {
        return Err(bad(
            path,
            format!(
                "libjpeg writes at most {JPEG_MAX_SIDE} x {JPEG_MAX_SIDE} pixels, not {}x{}; use \
                 .png or .tiff",
                img.width, img.height
            ),
        ));
    }
    super::jpeg::encode(&img.data, img.width, img.height, channels, JPEG_QUALITY)
        .map_err(|e| bad(path, format!("cannot encode: {e}")))
}

/// Encodes an image to the format of `path`'s extension and writes it atomically. JPEG takes
/// 8-bit gray and RGB only (RGBA loses nothing by being refused: use PNG).
pub fn write(img: &ImageBuf, path: impl AsRef<Path>) -> Result<()> {
    write_as(img, path, FileLayout::AsIs)
}

/// The bytes [`write_as`] would write to `path`: the format of its extension, in `layout`.
pub fn encode_for_path(img: &ImageBuf, path: &Path, layout: FileLayout) -> Result<Vec<u8>> {
    encode_as(img, format_for(path)?, path, layout)
}

/// [`write()`] in a file layout (see [`encode_as`]).
pub fn write_as(img: &ImageBuf, path: impl AsRef<Path>, layout: FileLayout) -> Result<()> {
    let path = path.as_ref();
    let bytes = encode_for_path(img, path, layout)?;
    crate::io::atomic_write(path, |mut f| {
        use std::io::Write;
        f.write_all(&bytes)
    })
}
