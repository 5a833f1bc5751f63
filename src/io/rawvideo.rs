//! Raw video frames: rows top to bottom, pixels packed, no header (what
//! `ffmpeg -f rawvideo -pix_fmt rgb24 -` writes), read one exact-size frame at a time.
//!
//! ```
//! use omniwarp::io::rawvideo::{FrameReader, RawFrame};
//! use omniwarp::PixelFormat;
//! let bytes = vec![7u8; 2 * 2 * 3 + 5]; // one 2x2 RGB frame, then 5 bytes of a second
//! let mut frames = FrameReader::new(&bytes[..], 2, 2, PixelFormat::Rgb8);
//! assert!(matches!(frames.read(Vec::new())?, RawFrame::Frame(f) if f.data.len() == 12));
//! assert!(matches!(frames.read(Vec::new())?, RawFrame::Short { index: 1, got: 5, want: 12 }));
//! # Ok::<(), std::io::Error>(())
//! ```

use std::io::{ErrorKind, Read};

use crate::image::{ImageBuf, PixelFormat};

/// Bytes of one `width` x `height` frame of `format`.
pub fn frame_bytes(width: u32, height: u32, format: PixelFormat) -> usize {
    width as usize * height as usize * format.pixel_bytes() as usize
}

/// Reads as much of `buf` as the input holds (retrying interrupted reads); the number of
/// bytes read, less than `buf.len()` only at the end of the input.
pub fn read_full(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// What [`FrameReader::read`] found.
#[derive(Debug)]
pub enum RawFrame {
    /// A whole frame.
    Frame(ImageBuf),
    /// The input ended cleanly, between frames.
    End,
    /// The input ended inside frame `index` (0-based): `got` of its `want` bytes.
    Short {
        /// The frame's number, 0-based.
        index: u64,
        /// Bytes there were.
        got: usize,
        /// Bytes a frame has.
        want: usize,
    },
}

/// Frames of one size and pixel format from a byte stream.
#[derive(Debug)]
pub struct FrameReader<R> {
    input: R,
    width: u32,
    height: u32,
    format: PixelFormat,
    index: u64,
}

impl<R: Read> FrameReader<R> {
    /// Frames of `width` x `height` `format` pixels from `input`.
    pub fn new(input: R, width: u32, height: u32, format: PixelFormat) -> Self {
        FrameReader {
            input,
            width,
            height,
            format,
            index: 0,
        }
    }

    /// Bytes of one frame.
    pub fn frame_bytes(&self) -> usize {
        frame_bytes(self.width, self.height, self.format)
    }

    /// The next frame, read into `buf` (resized to a frame; pass a recycled frame's buffer
    /// to avoid an allocation).
    pub fn read(&mut self, mut buf: Vec<u8>) -> std::io::Result<RawFrame> {
        let want = self.frame_bytes();
        buf.resize(want, 0);
        let got = read_full(&mut self.input, &mut buf)?;
        let index = self.index;
        self.index += 1;
        Ok(match got {
            0 => RawFrame::End,
            got if got < want => RawFrame::Short { index, got, want },
            _ => RawFrame::Frame(
                ImageBuf::from_bytes(self.width, self.height, self.format, buf)
                    .map_err(|e| std::io::Error::other(e.to_string()))?,
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gives its bytes a few at a time, with an interruption first.
    struct Trickle(Vec<u8>, bool);

    impl Read for Trickle {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            if !self.1 {
                self.1 = true;
                return Err(ErrorKind::Interrupted.into());
            }
            let n = buf.len().min(self.0.len()).min(3);
            buf[..n].copy_from_slice(&self.0[..n]);
            self.0.drain(..n);
            Ok(n)
        }
    }

    #[test]
    fn whole_frames_then_end() {
        let data: Vec<u8> = (0..32).collect();
        let mut r = FrameReader::new(Trickle(data, false), 4, 2, PixelFormat::Rgba8);
        assert_eq!(r.frame_bytes(), 32);
        match r.read(Vec::new()).unwrap() {
            RawFrame::Frame(f) => assert_eq!(f.data, (0..32).collect::<Vec<u8>>()),
            other => panic!("{other:?}"),
        }
        assert!(matches!(r.read(vec![1; 100]).unwrap(), RawFrame::End));
    }

    #[test]
    fn a_short_frame_says_which_and_how_short() {
        let mut r = FrameReader::new(&[0u8; 5][..], 2, 1, PixelFormat::Gray8);
        assert!(matches!(r.read(Vec::new()).unwrap(), RawFrame::Frame(_)));
        assert!(matches!(r.read(Vec::new()).unwrap(), RawFrame::Frame(_)));
        match r.read(Vec::new()).unwrap() {
            RawFrame::Short { index, got, want } => assert_eq!((index, got, want), (2, 1, 2)),
            other => panic!("{other:?}"),
        }
        assert_eq!(frame_bytes(3, 2, PixelFormat::Rgb8), 18);
    }
}
