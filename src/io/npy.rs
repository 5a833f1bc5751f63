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
    encode_pairs(lut.width, lut.height, &lut.map)
}

/// The `.npy` file of per-pixel pairs of a `width` x `height` image, in memory: float32
/// (H, W, 2), C order. [`crate::footprint::singular_values`] in this layout is what
/// `omniwarp lut --footprint` writes.
pub fn encode_pairs(width: u32, height: u32, pairs: &[[f32; 2]]) -> Result<Vec<u8>> {
    if pairs.len() != width as usize * height as usize {
        return Err(Error::param(
            "npy pairs",
            format!("{} pairs for {width}x{height}", pairs.len()),
        ));
    }
    use npyz::WriterBuilder;
    let mut bytes = Vec::with_capacity(pairs.len() * 8 + 128);
    npyz::WriteOptions::<f32>::new()
        .default_dtype()
        .shape(&[u64::from(height), u64::from(width), 2])
        .writer(&mut bytes)
        .begin_nd()
        .and_then(|mut w| {
            w.extend(pairs.iter().flatten().copied())?;
            w.finish()
        })
        .map_err(|e| npy_err(Path::new("<memory>"), format!("encoding: {e}")))?;
    Ok(bytes)
}

/// The footprint of a LUT ([`crate::footprint::singular_values`]: major and minor axis in
/// source pixels per output pixel, NaN where there is no source) as a float32 (H, W, 2)
/// `.npy`, in memory.
pub fn encode_footprint(lut: &RemapLut) -> Result<Vec<u8>> {
    encode_pairs(
        lut.width,
        lut.height,
        &crate::footprint::singular_values(lut),
    )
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

/// The largest `.npy` header accepted (NumPy writes ~128 bytes; its own reader caps at 10 KiB).
pub const MAX_HEADER_BYTES: usize = 64 << 10;

/// The header of a `.npy` file: the dtype, the order and the shape.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NpyHeader {
    /// `descr`, e.g. `<f4`.
    pub descr: String,
    /// `fortran_order`.
    pub fortran_order: bool,
    /// `shape`.
    pub shape: Vec<u64>,
    /// Bytes before the data (magic, version, length and header).
    pub data_offset: usize,
}

/// Parses the header at the start of `bytes` (the whole header must be there): magic, version
/// 1, 2 or 3, a header of at most [`MAX_HEADER_BYTES`], and its Python dict literal with the keys
/// `descr`, `fortran_order` and `shape` only, by a single left-to-right pass (linear time, no
/// recursion). `what` names the file in errors.
pub fn parse_header(bytes: &[u8], what: &Path) -> Result<NpyHeader> {
    let bad = |msg: String| npy_err(what, msg);
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("not a .npy file (no \\x93NUMPY magic)".into()));
    }
    let (len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(bad(format!("unsupported .npy version {v}"))),
    };
    if len > MAX_HEADER_BYTES {
        return Err(bad(format!(
            "header of {len} bytes, more than the limit of {MAX_HEADER_BYTES}"
        )));
    }
    let text = bytes
        .get(start..start + len)
        .ok_or_else(|| bad(format!("truncated header ({len} bytes declared)")))?;
    let text = std::str::from_utf8(text).map_err(|_| bad("header is not UTF-8".into()))?;
    let mut p = DictParser {
        s: text.as_bytes(),
        i: 0,
    };
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    p.expect(b'{').map_err(bad)?;
    loop {
        p.ws();
        if p.eat(b'}') {
            break;
        }
        let key = p.string().map_err(bad)?;
        p.ws();
        p.expect(b':').map_err(bad)?;
        p.ws();
        match key.as_str() {
            "descr" if descr.is_none() => descr = Some(p.string().map_err(bad)?),
            "fortran_order" if fortran.is_none() => fortran = Some(p.boolean().map_err(bad)?),
            "shape" if shape.is_none() => shape = Some(p.tuple().map_err(bad)?),
            k => {
                return Err(bad(format!(
                    "unexpected or repeated header key {:?}",
                    crate::error::clip(k)
                )))
            }
        }
        p.ws();
        if !p.eat(b',') {
            p.ws();
            p.expect(b'}').map_err(bad)?;
            break;
        }
    }
    p.ws();
    if p.i != p.s.len() {
        return Err(bad("text after the header's dict".into()));
    }
    match (descr, fortran, shape) {
        (Some(descr), Some(fortran_order), Some(shape)) => Ok(NpyHeader {
            descr,
            fortran_order,
            shape,
            data_offset: start + len,
        }),
        _ => Err(bad(
            "header lacks one of 'descr', 'fortran_order', 'shape'".into()
        )),
    }
}

/// A one-pass reader of the few Python literals a `.npy` header holds.
struct DictParser<'a> {
    s: &'a [u8],
    i: usize,
}

impl DictParser<'_> {
    fn ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }
    fn eat(&mut self, c: u8) -> bool {
        if self.s.get(self.i) == Some(&c) {
            self.i += 1;
            true
        } else {
            false
        }
    }
    fn expect(&mut self, c: u8) -> std::result::Result<(), String> {
        if self.eat(c) {
            Ok(())
        } else {
            Err(format!(
                "header: expected '{}' at byte {}",
                c as char, self.i
            ))
        }
    }
    fn string(&mut self) -> std::result::Result<String, String> {
        let q = match self.s.get(self.i) {
            Some(&q @ (b'\'' | b'"')) => q,
            _ => return Err(format!("header: expected a string at byte {}", self.i)),
        };
        let from = self.i + 1;
        let len = self.s[from..]
            .iter()
            .position(|&c| c == q)
            .ok_or_else(|| "header: unterminated string".to_string())?;
        self.i = from + len + 1;
        Ok(String::from_utf8_lossy(&self.s[from..from + len]).into_owned())
    }
    fn boolean(&mut self) -> std::result::Result<bool, String> {
        for (word, v) in [(&b"True"[..], true), (&b"False"[..], false)] {
            if self.s[self.i..].starts_with(word) {
                self.i += word.len();
                return Ok(v);
            }
        }
        Err(format!("header: expected True or False at byte {}", self.i))
    }
    fn tuple(&mut self) -> std::result::Result<Vec<u64>, String> {
        self.expect(b'(')?;
        let mut v = Vec::new();
        loop {
            self.ws();
            if self.eat(b')') {
                return Ok(v);
            }
            let from = self.i;
            while self.i < self.s.len() && self.s[self.i].is_ascii_digit() {
                self.i += 1;
            }
            let n = std::str::from_utf8(&self.s[from..self.i])
                .ok()
                .and_then(|t| t.parse::<u64>().ok())
                .ok_or_else(|| format!("header: expected a dimension at byte {from}"))?;
            if v.len() == 32 {
                return Err("header: more than 32 dimensions".into());
            }
            v.push(n);
            self.ws();
            if !self.eat(b',') {
                self.ws();
                self.expect(b')')?;
                return Ok(v);
            }
        }
    }
}

/// Reads a LUT written by [`write_lut`] or by NumPy (float32 or float64 in either byte order,
/// shape (H, W, 2), C order). The header is parsed by [`parse_header`]; the data must be exactly
/// as long as the shape says (a truncated or padded file is refused).
pub fn read_lut(path: impl AsRef<Path>) -> Result<RemapLut> {
    use std::io::Read;
    let path = path.as_ref();
    let mut file =
        std::fs::File::open(path).map_err(|e| npy_err(path, format!("cannot read: {e}")))?;
    let file_len = file
        .metadata()
        .map_err(|e| npy_err(path, format!("cannot read: {e}")))?
        .len();
    let mut head = Vec::with_capacity(4096);
    (&mut file)
        .take(12 + MAX_HEADER_BYTES as u64)
        .read_to_end(&mut head)
        .map_err(|e| npy_err(path, format!("cannot read: {e}")))?;
    let header = parse_header(&head, path)?;
    let (h, w) = match header.shape[..] {
        [h, w, 2] if h > 0 && w > 0 && h <= u64::from(u32::MAX) && w <= u64::from(u32::MAX) => {
            (h as u32, w as u32)
        }
        _ => {
            return Err(npy_err(
                path,
                format!("shape {:?}, expected (height, width, 2)", header.shape),
            ))
        }
    };
    crate::image::check_size("LUT size", w, h).map_err(|e| npy_err(path, e.to_string()))?;
    if header.fortran_order {
        return Err(npy_err(
            path,
            "Fortran order; expected C order (numpy's default)",
        ));
    }
    let (size, little) = match header.descr.as_str() {
        "<f4" => (4, true),
        ">f4" => (4, false),
        "<f8" => (8, true),
        ">f8" => (8, false),
        other => {
            return Err(npy_err(
                path,
                format!(
                    "dtype {}, expected float32 (<f4) or float64",
                    crate::error::clip(other)
                ),
            ))
        }
    };
    let count = w as usize * h as usize * 2;
    let want = header.data_offset as u64 + (count * size) as u64;
    if file_len != want {
        return Err(npy_err(
            path,
            format!(
                "{file_len} bytes, but the header's shape {:?} needs {want}: truncated or padded",
                header.shape
            ),
        ));
    }
    let mut data = head.split_off(header.data_offset.min(head.len()));
    data.reserve_exact((count * size).saturating_sub(data.len()));
    file.read_to_end(&mut data)
        .map_err(|e| npy_err(path, format!("reading the data: {e}")))?;
    if data.len() != count * size {
        return Err(npy_err(path, "the file changed while it was read"));
    }
    let flat: Vec<f32> = match (size, little) {
        (4, true) => data
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
        (4, false) => data
            .chunks_exact(4)
            .map(|c| f32::from_be_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
        (_, little) => data
            .chunks_exact(8)
            .map(|c| {
                let b: [u8; 8] = c.try_into().expect("8 bytes");
                (if little {
                    f64::from_le_bytes(b)
                } else {
                    f64::from_be_bytes(b)
                }) as f32
            })
            .collect(),
    };
    let map = flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
    RemapLut::new(w, h, map)
}
