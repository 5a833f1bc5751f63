//! JPEG decoding with libjpeg-turbo's decoder (the copy vendored in MozJPEG, compiled from C by
//! the `mozjpeg-sys` crate), so the pixels are the ones OpenCV's `imread`, PIL and the OCamCalib
//! toolbox read: accurate integer IDCT (`JDCT_ISLOW`), fancy upsampling, libjpeg's defaults.
//! Encoding with the same library's encoder in its libjpeg-turbo profile ([`encode`]): what
//! OpenCV's `imwrite` and PIL write at the same quality.
//!
//! libjpeg reports a fatal error through `error_exit`, which must not return. Here it unwinds
//! (`mozjpeg-sys`'s `unwinding` feature compiles the C with `-fexceptions`, so a Rust unwind may
//! cross its frames) to a `catch_unwind` around the whole decode, which turns it into an `Err`:
//! no input makes this module panic or abort. Warnings (`emit_message` at level -1: "Premature
//! end of JPEG file", "Corrupt JPEG data: ...") are collected and returned with the pixels; the
//! caller decides whether they are errors.

use std::ffi::{c_int, c_long, c_ulong, c_void};
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};

use mozjpeg_sys::{
    boolean, jpeg_c_set_int_param, jpeg_common_struct, jpeg_compress_struct, jpeg_create_compress,
    jpeg_create_decompress, jpeg_decompress_struct, jpeg_destroy_compress, jpeg_destroy_decompress,
    jpeg_error_mgr, jpeg_finish_compress, jpeg_finish_decompress, jpeg_mem_dest, jpeg_mem_src,
    jpeg_progress_mgr, jpeg_read_header, jpeg_read_scanlines, jpeg_set_defaults, jpeg_set_quality,
    jpeg_start_compress, jpeg_start_decompress, jpeg_std_error, jpeg_write_scanlines, JCP_FASTEST,
    JINT_COMPRESS_PROFILE, J_COLOR_SPACE, J_DCT_METHOD,
};

use crate::image::{check_size, ImageBuf, PixelFormat, MAX_PIXELS};

/// Progressive scans read before a file is refused: a few dozen is usual, and each scan costs a
/// pass over the whole coefficient buffer, so thousands of tiny scans are a CPU bomb (the limit
/// libjpeg-turbo's documentation suggests for untrusted input is of this order).
const MAX_SCANS: c_int = 1000;

/// Warnings kept per file (libjpeg can emit one per corrupt MCU).
const MAX_WARNINGS: usize = 8;

/// What a successful decode gives.
pub(crate) struct Decoded {
    /// Gray8 (greyscale files) or Rgb8 (YCbCr, RGB, CMYK and YCCK files).
    pub image: ImageBuf,
    /// libjpeg's warnings, in order (empty for a clean file).
    pub warnings: Vec<String>,
}

/// A fatal libjpeg error, carried by the unwind from `error_exit` to `catch_unwind`.
struct Fatal(String);

/// Set through `client_data`.
struct State {
    warnings: Vec<String>,
    dropped: usize,
}

/// Whether `bytes` start like a JPEG file (SOI then a marker).
pub(crate) fn is_jpeg(bytes: &[u8]) -> bool {
    bytes.len() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF
}

/// Decodes a JPEG file held in memory; `Err` is libjpeg's message (or the size check's).
pub(crate) fn decode(bytes: &[u8]) -> Result<Decoded, String> {
    let mut state = State {
        warnings: Vec::new(),
        dropped: 0,
    };
    // SAFETY: the C structs are plain data that libjpeg initialises (jpeg_std_error,
    // jpeg_create_decompress); they, `state` and `bytes` outlive every libjpeg call, which all
    // happen inside `run`, and `Guard` destroys the decompressor on every exit, unwinds included.
    let result = caught(|| unsafe { run(bytes, &mut state) });
    let mut warnings = state.warnings;
    if state.dropped > 0 {
        warnings.push(format!("... and {} more warnings", state.dropped));
    }
    result.map(|image| Decoded { image, warnings })
}

/// `f`, with a libjpeg fatal error (the unwind from `error_exit`) turned into its message.
fn caught<T>(f: impl FnOnce() -> Result<T, String>) -> Result<T, String> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => match payload.downcast::<Fatal>() {
            Ok(fatal) => Err(fatal.0),
            // Not libjpeg's error: a bug here, not bad input.
            Err(other) => resume_unwind(other),
        },
    }
}

/// Encodes `data` (`width` x `height`, `channels` = 1 for gray or 3 for RGB, rows packed) as a
/// baseline JPEG of `quality` (1..=100) with libjpeg-turbo's defaults: the `JCP_FASTEST`
/// profile (MozJPEG's own trellis and progressive extensions off), 4:2:0 chroma for RGB, the
/// accurate integer DCT, the standard Huffman tables. `Err` is libjpeg's message.
pub(crate) fn encode(
    data: &[u8],
    width: u32,
    height: u32,
    channels: usize,
    quality: u8,
) -> Result<Vec<u8>, String> {
    let stride = width as usize * channels;
    if !(channels == 1 || channels == 3) || data.len() != stride * height as usize {
        return Err(format!(
            "internal: {} bytes for a {width}x{height} image of {channels} channels",
            data.len()
        ));
    }
    let mut state = State {
        warnings: Vec::new(),
        dropped: 0,
    };
    // SAFETY: as in `decode`: the structs, `state`, `data` and the output buffer outlive every
    // libjpeg call (all inside `compress`), and the guards destroy the compressor and free the
    // buffer on every exit.
    caught(|| unsafe { compress(data, width, height, channels, quality, &mut state) })
}

/// Destroys the compressor, then frees the memory destination's buffer, when dropped.
struct CompressGuard<'a> {
    cinfo: &'a mut jpeg_compress_struct,
    buffer: *mut u8,
}

impl Drop for CompressGuard<'_> {
    fn drop(&mut self) {
        // SAFETY: the struct was set up by jpeg_create_compress; the buffer (null, or malloc'ed
        // by libjpeg's memory destination) is the caller's to free once the compressor is gone.
        unsafe {
            jpeg_destroy_compress(self.cinfo);
            libc::free(self.buffer.cast());
        }
    }
}

unsafe fn compress(
    data: &[u8],
    width: u32,
    height: u32,
    channels: usize,
    quality: u8,
    state: &mut State,
) -> Result<Vec<u8>, String> {
    let mut err = error_manager();
    let mut cinfo: Box<jpeg_compress_struct> = Box::new(std::mem::zeroed());
    cinfo.common.err = &mut *err;
    jpeg_create_compress(&mut *cinfo);
    let mut guard = CompressGuard {
        cinfo: &mut cinfo,
        buffer: std::ptr::null_mut(),
    };
    let mut size: c_ulong = 0;
    let buffer: *mut *mut u8 = &mut guard.buffer;
    let cinfo = &mut *guard.cinfo;
    cinfo.common.client_data = state as *mut State as *mut c_void;
    jpeg_mem_dest(cinfo, buffer, &mut size);
    cinfo.image_width = width;
    cinfo.image_height = height;
    cinfo.input_components = channels as c_int;
    cinfo.in_color_space = if channels == 1 {
        J_COLOR_SPACE::JCS_GRAYSCALE
    } else {
        J_COLOR_SPACE::JCS_RGB
    };
    // Before jpeg_set_defaults: which defaults it sets.
    jpeg_c_set_int_param(cinfo, JINT_COMPRESS_PROFILE, JCP_FASTEST as c_int);
    jpeg_set_defaults(cinfo);
    jpeg_set_quality(cinfo, c_int::from(quality.clamp(1, 100)), true as boolean);
    cinfo.dct_method = J_DCT_METHOD::JDCT_ISLOW;
    jpeg_start_compress(cinfo, true as boolean);
    let stride = width as usize * channels;
    let rows: Vec<*const u8> = data.chunks_exact(stride).map(|r| r.as_ptr()).collect();
    while cinfo.next_scanline < height {
        let done = cinfo.next_scanline as usize;
        let n = jpeg_write_scanlines(cinfo, rows[done..].as_ptr(), (height as usize - done) as _);
        if n == 0 {
            return Err("internal: libjpeg took no scanline".into());
        }
    }
    jpeg_finish_compress(cinfo);
    let buffer = *buffer;
    if buffer.is_null() {
        return Err("internal: libjpeg wrote no output buffer".into());
    }
    Ok(std::slice::from_raw_parts(buffer, size as usize).to_vec())
}

/// A libjpeg error manager whose errors unwind to [`caught`] and whose warnings go to the
/// [`State`] in `client_data`.
unsafe fn error_manager() -> Box<jpeg_error_mgr> {
    let mut err: Box<jpeg_error_mgr> = Box::new(std::mem::zeroed());
    jpeg_std_error(&mut err);
    err.error_exit = Some(error_exit);
    err.emit_message = Some(emit_message);
    err.output_message = Some(output_message);
    err
}

/// Destroys the decompressor when dropped (libjpeg allows destroy after an error).
struct Guard<'a>(&'a mut jpeg_decompress_struct);

impl Drop for Guard<'_> {
    fn drop(&mut self) {
        // SAFETY: the struct was set up by jpeg_create_decompress.
        unsafe { jpeg_destroy_decompress(self.0) }
    }
}

unsafe fn run(bytes: &[u8], state: &mut State) -> Result<ImageBuf, String> {
    let mut err = error_manager();
    let mut progress = Box::new(jpeg_progress_mgr {
        progress_monitor: Some(progress_monitor),
        pass_counter: 0,
        pass_limit: 0,
        completed_passes: 0,
        total_passes: 0,
    });
    let mut cinfo: Box<jpeg_decompress_struct> = Box::new(std::mem::zeroed());
    cinfo.common.err = &mut *err;
    jpeg_create_decompress(&mut *cinfo);
    let guard = Guard(&mut cinfo);
    let cinfo = &mut *guard.0;
    cinfo.common.client_data = state as *mut State as *mut c_void;
    cinfo.common.progress = &mut *progress;
    // Coefficient buffers (progressive files) beyond what the largest accepted image needs are
    // an error ("Insufficient memory"), not an allocation.
    (*cinfo.common.mem).max_memory_to_use =
        (MAX_PIXELS * 8 + (64 << 20)).min(c_long::MAX as u64) as c_long;
    jpeg_mem_src(cinfo, bytes.as_ptr(), bytes.len() as c_ulong);
    jpeg_read_header(cinfo, true as boolean);
    // The size from the header, before any pixel is decoded (decompression bombs).
    check_size("image size", cinfo.image_width, cinfo.image_height).map_err(|e| e.to_string())?;
    let (format, cmyk) = match cinfo.jpeg_color_space {
        J_COLOR_SPACE::JCS_GRAYSCALE => (PixelFormat::Gray8, false),
        J_COLOR_SPACE::JCS_CMYK | J_COLOR_SPACE::JCS_YCCK => (PixelFormat::Rgb8, true),
        J_COLOR_SPACE::JCS_YCbCr | J_COLOR_SPACE::JCS_RGB => (PixelFormat::Rgb8, false),
        other => {
            return Err(format!(
                "unsupported JPEG colour space {other:?} with {} components",
                cinfo.num_components
            ))
        }
    };
    cinfo.out_color_space = match (format, cmyk) {
        (PixelFormat::Gray8, _) => J_COLOR_SPACE::JCS_GRAYSCALE,
        (_, true) => J_COLOR_SPACE::JCS_CMYK,
        _ => J_COLOR_SPACE::JCS_RGB,
    };
    // libjpeg's defaults, stated: what djpeg, PIL and OpenCV use.
    cinfo.dct_method = J_DCT_METHOD::JDCT_ISLOW;
    cinfo.do_fancy_upsampling = true as boolean;
    jpeg_start_decompress(cinfo);
    let (w, h) = (cinfo.output_width, cinfo.output_height);
    let comps = cinfo.output_components as usize;
    let want = if cmyk { 4 } else { format.channels() as usize };
    if comps != want || (w, h) != (cinfo.image_width, cinfo.image_height) {
        return Err(format!(
            "internal: libjpeg gives {comps} components at {w}x{h}, expected {want}"
        ));
    }
    let stride = w as usize * comps;
    let mut data = vec![0u8; stride * h as usize];
    let mut rows: Vec<*mut u8> = data
        .chunks_exact_mut(stride)
        .map(|r| r.as_mut_ptr())
        .collect();
    while cinfo.output_scanline < h {
        let done = cinfo.output_scanline as usize;
        let got = jpeg_read_scanlines(cinfo, rows[done..].as_mut_ptr(), (h as usize - done) as _);
        if got == 0 {
            return Err("internal: libjpeg returned no scanline".into());
        }
    }
    jpeg_finish_decompress(cinfo);
    drop(guard);
    if cmyk {
        data = cmyk_to_rgb(&data);
    }
    ImageBuf::from_bytes(w, h, format, data).map_err(|e| e.to_string())
}

/// CMYK (or YCCK, which libjpeg turns into CMYK) to RGB as PIL does it: the samples taken as
/// Adobe-inverted (what Photoshop, PIL and libjpeg's Adobe marker write), then PIL's `cmyk2rgb`,
/// R = (255 - K) - (C (255 - K) + 128) * 257 / 65536, with integer arithmetic exactly as PIL's.
/// Colour management (an embedded ICC profile) is not applied, as in PIL's `convert("RGB")` and
/// OpenCV's `imread`.
fn cmyk_to_rgb(cmyk: &[u8]) -> Vec<u8> {
    let muldiv255 = |a: i32, b: i32| {
        let t = a * b + 128;
        ((t >> 8) + t) >> 8
    };
    let mut out = Vec::with_capacity(cmyk.len() / 4 * 3);
    for p in cmyk.chunks_exact(4) {
        let nk = p[3] as i32; // 255 - K, K = 255 - stored
        for &s in &p[..3] {
            let c = 255 - s as i32;
            out.push((nk - muldiv255(c, nk)).clamp(0, 255) as u8);
        }
    }
    out
}

/// libjpeg's message for the error or warning in `cinfo.err`.
unsafe fn message(cinfo: &mut jpeg_common_struct) -> String {
    let mut buf = [0u8; 200]; // JMSG_LENGTH_MAX is 200
    let err = &*cinfo.err;
    if let Some(format) = err.format_message {
        // The binding declares the buffer `&[u8; 80]`; libjpeg writes up to JMSG_LENGTH_MAX
        // bytes through it, so hand it a mutable buffer of that size under the C signature.
        let format: unsafe extern "C-unwind" fn(&mut jpeg_common_struct, *mut u8) =
            std::mem::transmute(format);
        format(cinfo, buf.as_mut_ptr());
    }
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    String::from_utf8_lossy(&buf[..end]).into_owned()
}

unsafe extern "C-unwind" fn error_exit(cinfo: &mut jpeg_common_struct) {
    let msg = message(cinfo);
    // resume_unwind: no panic hook, so nothing is printed; caught in `decode`.
    resume_unwind(Box::new(Fatal(msg)))
}

unsafe extern "C-unwind" fn emit_message(cinfo: &mut jpeg_common_struct, level: c_int) {
    if level >= 0 {
        return; // trace messages
    }
    (*cinfo.err).num_warnings += 1;
    let msg = message(cinfo);
    let state = &mut *(cinfo.client_data as *mut State);
    if state.warnings.len() < MAX_WARNINGS {
        state.warnings.push(msg);
    } else {
        state.dropped += 1;
    }
}

unsafe extern "C-unwind" fn output_message(_cinfo: &mut jpeg_common_struct) {}

unsafe extern "C-unwind" fn progress_monitor(cinfo: &mut jpeg_common_struct) {
    if cinfo.is_decompressor != 0 {
        // SAFETY: a decompressor's common struct is the first field of jpeg_decompress_struct.
        let d = &*(cinfo as *mut jpeg_common_struct as *const jpeg_decompress_struct);
        if d.input_scan_number > MAX_SCANS {
            resume_unwind(Box::new(Fatal(format!(
                "more than {MAX_SCANS} progressive scans (a decompression bomb?)"
            ))));
        }
    }
}
