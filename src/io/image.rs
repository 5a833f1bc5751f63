//! Image files (PNG, JPEG, TIFF) <-> [`ImageBuf`], keeping bit depth and channels.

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

/// Reads an image; the size is checked from the header before any pixel is decoded
/// (decompression bombs). Gray stays gray, 16 bits stay 16 bits; gray + alpha and 16-bit RGB
/// become RGBA.
pub fn read(path: impl AsRef<Path>) -> Result<ImageBuf> {
    let path = path.as_ref();
    let reader = ImageReader::open(path)
        .map_err(|e| bad(path, format!("cannot read: {e}")))?
        .with_guessed_format()
        .map_err(|e| bad(path, format!("cannot read: {e}")))?;
    if reader.format().is_none() {
        return Err(bad(path, "not a PNG, JPEG or TIFF image"));
    }
    decode(reader, path)
}

/// Decodes an image held in memory (`name` labels errors).
pub fn decode_bytes(bytes: &[u8], name: impl AsRef<Path>) -> Result<ImageBuf> {
    let path = name.as_ref();
    let reader = ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| bad(path, format!("cannot read: {e}")))?;
    if reader.format().is_none() {
        return Err(bad(path, "not a PNG, JPEG or TIFF image"));
    }
    decode(reader, path)
}

fn decode<R: std::io::BufRead + std::io::Seek>(
    mut reader: ImageReader<R>,
    path: &Path,
) -> Result<ImageBuf> {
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
    let (format, data) = match img {
        DynamicImage::ImageLuma8(b) => (PixelFormat::Gray8, b.into_raw()),
        DynamicImage::ImageRgb8(b) => (PixelFormat::Rgb8, b.into_raw()),
        DynamicImage::ImageRgba8(b) => (PixelFormat::Rgba8, b.into_raw()),
        DynamicImage::ImageLumaA8(_) => (PixelFormat::Rgba8, img.to_rgba8().into_raw()),
        DynamicImage::ImageLuma16(b) => (PixelFormat::Gray16, le16(b.into_raw())),
        DynamicImage::ImageRgba16(b) => (PixelFormat::Rgba16, le16(b.into_raw())),
        DynamicImage::ImageRgb16(_) | DynamicImage::ImageLumaA16(_) => {
            (PixelFormat::Rgba16, le16(img.to_rgba16().into_raw()))
        }
        other => {
            return Err(bad(
                path,
                format!(
                    "{:?} images are not supported (8/16-bit gray, RGB, RGBA are)",
                    other.color()
                ),
            ))
        }
    };
    ImageBuf::from_bytes(w, h, format, data)
}

fn le16(v: Vec<u16>) -> Vec<u8> {
    v.into_iter().flat_map(u16::to_le_bytes).collect()
}

fn ne16(b: &[u8]) -> Vec<u16> {
    b.chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect()
}

/// The `image` crate's view of an [`ImageBuf`].
fn to_dynamic(img: &ImageBuf, path: &Path) -> Result<DynamicImage> {
    let (w, h) = (img.width, img.height);
    let short = || bad(path, "internal: image buffer has the wrong length");
    Ok(match img.format {
        PixelFormat::Gray8 => DynamicImage::ImageLuma8(
            ::image::GrayImage::from_raw(w, h, img.data.clone()).ok_or_else(short)?,
        ),
        PixelFormat::Rgb8 => DynamicImage::ImageRgb8(
            ::image::RgbImage::from_raw(w, h, img.data.clone()).ok_or_else(short)?,
        ),
        PixelFormat::Rgba8 => DynamicImage::ImageRgba8(
            ::image::RgbaImage::from_raw(w, h, img.data.clone()).ok_or_else(short)?,
        ),
        PixelFormat::Gray16 => DynamicImage::ImageLuma16(
            ::image::ImageBuffer::from_raw(w, h, ne16(&img.data)).ok_or_else(short)?,
        ),
        PixelFormat::Rgba16 => DynamicImage::ImageRgba16(
            ::image::ImageBuffer::from_raw(w, h, ne16(&img.data)).ok_or_else(short)?,
        ),
        PixelFormat::GrayF32 => {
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
    let dynamic = to_dynamic(img, path)?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    dynamic
        .write_to(&mut bytes, format)
        .map_err(|e| bad(path, format!("cannot encode: {e}")))?;
    Ok(bytes.into_inner())
}

/// Encodes an image to the format of `path`'s extension and writes it atomically. JPEG takes
/// 8-bit gray and RGB only (RGBA loses nothing by being refused: use PNG).
pub fn write(img: &ImageBuf, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    let bytes = encode(img, format_for(path)?, path)?;
    crate::io::atomic_write(path, |mut f| {
        use std::io::Write;
        f.write_all(&bytes)
    })
}
