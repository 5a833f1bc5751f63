//! STMaps: a remap LUT as the float32 OpenEXR image that Nuke's STMap node, gyroflow and
//! other VFX tools read.
//!
//! The convention (Nuke's, which gyroflow exports): the STMap has the output's size; each of
//! its pixels holds in red and green where in the source image that output pixel samples, as
//! fractions of the source's width and height, with y measured upwards from the bottom edge and
//! pixel centres at half-integers (Nuke's pixel (x, y) covers x..x+1, y..y+1). For omniwarp's
//! 0-based pixel centres (col, row, row 0 at the top) of a `source_width` x `source_height`
//! source that is
//!
//! * red = (col + 0.5) / source_width,
//! * green = 1 - (row + 0.5) / source_height,
//!
//! so the identity map of a W x H image holds red = (j + 0.5) / W and green = 1 - (i + 0.5) / H
//! in output pixel (i, j) (Nuke's identity STMap, `(x + 0.5) / width`, `(y + 0.5) / height`).
//! Blue is 0. Alpha is 1 where the LUT has a source and 0 where it has none
//! ([`NO_SOURCE`]); there red and green hold [`NO_SOURCE`] unchanged (-1e6, far outside
//! 0..1, so the tools sample their outside value). Computed in f64 from the f32 LUT entry and
//! rounded once to f32.
//!
//! The file is an OpenEXR with the channels R, G, B, A (float32), written by the `image`
//! crate's OpenEXR encoder: the `exr` crate's default encoding, lossless RLE in 64 x 64 tiles.

use std::path::Path;

use crate::error::{Error, Result};
use crate::image::{RemapLut, NO_SOURCE};
use crate::io::atomic_write;

/// The STMap (red, green, blue, alpha) of one LUT entry (col, row) over a `source_width` x
/// `source_height` source (see the [module docs](self)).
pub fn stmap_pixel(entry: [f32; 2], source_width: u32, source_height: u32) -> [f32; 4] {
    let [col, row] = entry;
    if col == NO_SOURCE && row == NO_SOURCE {
        return [NO_SOURCE, NO_SOURCE, 0.0, 0.0];
    }
    let s = (f64::from(col) + 0.5) / f64::from(source_width);
    let t = 1.0 - (f64::from(row) + 0.5) / f64::from(source_height);
    [s as f32, t as f32, 0.0, 1.0]
}

/// The OpenEXR file (in memory) of the STMap of `lut`, which samples a `source_width` x
/// `source_height` source (the fisheye image for a view's LUT, the view for an inverse LUT).
pub fn encode_stmap(lut: &RemapLut, source_width: u32, source_height: u32) -> Result<Vec<u8>> {
    crate::image::check_size("STMap source size", source_width, source_height)?;
    if lut.map.len() != lut.width as usize * lut.height as usize {
        return Err(Error::param(
            "LUT",
            format!("{} entries for {}x{}", lut.map.len(), lut.width, lut.height),
        ));
    }
    let pixels: Vec<f32> = lut
        .map
        .iter()
        .flat_map(|&e| stmap_pixel(e, source_width, source_height))
        .collect();
    let mut bytes = std::io::Cursor::new(Vec::with_capacity(pixels.len() * 4 + 1024));
    use image::ImageEncoder as _;
    image::codecs::openexr::OpenExrEncoder::new(&mut bytes)
        .write_image(
            bytemuck::cast_slice(&pixels),
            lut.width,
            lut.height,
            image::ExtendedColorType::Rgba32F,
        )
        .map_err(|e| Error::BadFile {
            path: "<memory>".into(),
            msg: format!("encoding the STMap: {e}"),
        })?;
    Ok(bytes.into_inner())
}

/// Writes the STMap of `lut` (see [`encode_stmap`]) atomically (temporary file + rename).
pub fn write_stmap(
    lut: &RemapLut,
    source_width: u32,
    source_height: u32,
    path: impl AsRef<Path>,
) -> Result<()> {
    let path = path.as_ref();
    let bytes = encode_stmap(lut, source_width, source_height).map_err(|e| match e {
        Error::BadFile { msg, .. } => Error::BadFile {
            path: path.to_path_buf(),
            msg,
        },
        other => other,
    })?;
    atomic_write(path, |mut file| {
        use std::io::Write;
        file.write_all(&bytes)
    })
}

/// Whether `path` names an STMap (`.exr`, any case): the `lut` command's choice between
/// `.npy` and STMap output.
pub fn is_stmap_path(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"))
}
