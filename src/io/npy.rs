//! Remap LUTs as NumPy `.npy` files: float32, shape (H, W, 2), C order, `[..., 0]` = mapx =
//! source column, `[..., 1]` = mapy = source row, so `cv2.remap(img, lut[..., 0], lut[..., 1],
//! ...)` works as is. Pixels with no source hold [`NO_SOURCE`](crate::image::NO_SOURCE).

use std::path::Path;

use crate::error::{Error, Result};
use crate::image::RemapLut;
use crate::io::atomic_write;

fn npy_err(path: &Path, msg: impl Into<String>) -> Error {
    Error::BadFile {
        path: path.to_path_buf(),
        msg: msg.into(),
    }
}

/// The `.npy` file of a LUT, in memory.
pub fn encode_lut(lut: &RemapLut) -> Result<Vec<u8>> {
    use npyz::WriterBuilder;
    let mut bytes = Vec::with_capacity(lut.map.len() * 8 + 128);
    npyz::WriteOptions::<f32>::new()
        .default_dtype()
        .shape(&[u64::from(lut.height), u64::from(lut.width), 2])
        .writer(&mut bytes)
        .begin_nd()
        .and_then(|mut w| {
            w.extend(lut.map.iter().flatten().copied())?;
            w.finish()
        })
        .map_err(|e| npy_err(Path::new("<memory>"), format!("encoding: {e}")))?;
    Ok(bytes)
}

/// Writes a LUT as `.npy` atomically (temporary file + rename).
pub fn write_lut(lut: &RemapLut, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    let bytes = encode_lut(lut).map_err(|e| match e {
        Error::BadFile { msg, .. } => npy_err(path, msg),
        other => other,
    })?;
    atomic_write(path, |mut file| {
        use std::io::Write;
        file.write_all(&bytes)
    })
}

/// Reads a LUT written by [`write_lut`] or by NumPy (`<f4` or `<f8`, shape (H, W, 2), C order).
pub fn read_lut(path: impl AsRef<Path>) -> Result<RemapLut> {
    let path = path.as_ref();
    let file = std::fs::File::open(path).map_err(|e| npy_err(path, format!("cannot read: {e}")))?;
    let npy = npyz::NpyFile::new(std::io::BufReader::new(file))
        .map_err(|e| npy_err(path, format!("not a .npy file: {e}")))?;
    let shape = npy.shape().to_vec();
    let (h, w) = match shape[..] {
        [h, w, 2] if h > 0 && w > 0 && h <= u64::from(u32::MAX) && w <= u64::from(u32::MAX) => {
            (h as u32, w as u32)
        }
        _ => {
            return Err(npy_err(
                path,
                format!("shape {shape:?}, expected (height, width, 2)"),
            ))
        }
    };
    crate::image::check_size("LUT size", w, h).map_err(|e| npy_err(path, e.to_string()))?;
    if npy.order() != npyz::Order::C {
        return Err(npy_err(
            path,
            "Fortran order; expected C order (numpy's default)",
        ));
    }
    let descr = npy.dtype().descr().trim_matches('\'').to_string();
    let flat: Vec<f32> = match descr.as_str() {
        "<f4" => npy.into_vec::<f32>(),
        "<f8" => npy
            .into_vec::<f64>()
            .map(|v| v.into_iter().map(|x| x as f32).collect()),
        other => {
            return Err(npy_err(
                path,
                format!("dtype {other}, expected float32 (<f4) or float64"),
            ))
        }
    }
    .map_err(|e| npy_err(path, format!("reading the data: {e}")))?;
    if flat.len() != w as usize * h as usize * 2 {
        return Err(npy_err(
            path,
            format!("{} values for shape {shape:?}", flat.len()),
        ));
    }
    let map = flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
    RemapLut::new(w, h, map)
}
