//! A frame loop between two byte streams: raw frames in (as
//! [`rawvideo`](crate::io::rawvideo) reads them), undistorted raw frames of the same pixel
//! format out. A reader thread and a writer thread around the loop let I/O overlap the
//! compute; frame and output buffers go round between them, so a long stream allocates
//! nothing per frame (`omniwarp stream` is this over stdin and stdout).
//!
//! ```
//! use omniwarp::realtime::{pipe, FrameLoop, FrameLoopConfig};
//! use omniwarp::{Engine, PixelFormat, View, SO3};
//! let model = omniwarp::assets::sample_camera().scaled(0.01, 16, 16)?; // 16 x 16 frames
//! let view = View::perspective_sf(4.0, 8, 6)?;
//! let config = FrameLoopConfig::new(&model, &view, PixelFormat::Gray8);
//! let mut frames = FrameLoop::new(&Engine::Native, &config)?;
//! let input = std::io::Cursor::new(vec![9u8; 16 * 16 * 2 + 5]); // two frames and 5 bytes
//! let output = SharedBuf::default();
//! let piped = pipe::pipe(&mut frames, input, output.clone(), |_| SO3::identity())?;
//! assert_eq!(piped.written, 2);
//! assert!(matches!(piped.input, Some(pipe::InputError::Short { index: 2, got: 5, .. })));
//! assert_eq!(output.0.lock().unwrap().len(), 2 * 8 * 6);
//! # #[derive(Clone, Default)]
//! # struct SharedBuf(std::sync::Arc<std::sync::Mutex<Vec<u8>>>);
//! # impl std::io::Write for SharedBuf {
//! #     fn write(&mut self, b: &[u8]) -> std::io::Result<usize> { self.0.lock().unwrap().write(b) }
//! #     fn flush(&mut self) -> std::io::Result<()> { Ok(()) }
//! # }
//! # Ok::<(), pipe::PipeError>(())
//! ```

use std::io::{Read, Write};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};

use crate::image::{ImageBuf, PixelFormat};
use crate::io::rawvideo::{FrameReader, RawFrame};
use crate::lie::SO3;
use crate::realtime::FrameLoop;

/// What was wrong with the input when it did not end cleanly between frames.
#[derive(Debug)]
pub enum InputError {
    /// The input ended inside frame `index` (0-based): `got` of its `want` bytes.
    Short {
        /// The frame's number, 0-based.
        index: u64,
        /// Bytes there were.
        got: usize,
        /// Bytes a frame has.
        want: usize,
    },
    /// Reading frame `index` (0-based) failed.
    Read {
        /// The frame's number, 0-based.
        index: u64,
        /// The I/O error.
        error: std::io::Error,
    },
}

/// How a [`pipe`] that ran to its end went: the frames before an input error are written.
#[derive(Debug)]
pub struct Piped {
    /// Frames written to the output.
    pub written: u64,
    /// `None` when the input ended cleanly between frames, else what was wrong with it.
    pub input: Option<InputError>,
}

/// Why a [`pipe`] stopped before its end.
#[derive(Debug, thiserror::Error)]
pub enum PipeError {
    /// The frame loop failed on a frame.
    #[error(transparent)]
    Frame(#[from] crate::Error),
    /// Writing frame `index` (0-based) failed (a closed output is an error of kind
    /// `BrokenPipe`, which a command-line tool may treat as a quiet end).
    #[error("writing frame {index}")]
    Write {
        /// The frame's number, 0-based.
        index: u64,
        /// The I/O error.
        #[source]
        error: std::io::Error,
    },
    /// Flushing the output after the last frame failed.
    #[error("flushing the output")]
    Flush(#[source] std::io::Error),
    /// The writer thread panicked (a bug).
    #[error("the writer thread panicked")]
    WriterPanicked,
}

/// Runs `frames` over every frame of `input` (frames of the loop's input size and format,
/// packed, no header), writing each output's bytes to `output` in order; frame `n` (0-based)
/// is turned by `rotation_at(n)` (virtual -> fisheye, as [`FrameLoop::submit`] takes it).
/// Up to the loop's depth frames are read ahead and waiting to be written.
pub fn pipe<R, W>(
    frames: &mut FrameLoop,
    input: R,
    output: W,
    mut rotation_at: impl FnMut(u64) -> SO3,
) -> Result<Piped, PipeError>
where
    R: Read + Send + 'static,
    W: Write + Send + 'static,
{
    let config = frames.config();
    let (fw, fh, format, depth) = (
        config.input_width,
        config.input_height,
        config.format,
        config.depth,
    );
    let (in_tx, in_rx) = sync_channel::<Result<RawFrame, std::io::Error>>(depth);
    let (back_tx, back_rx) = channel::<Vec<u8>>();
    std::thread::spawn(move || reader(input, in_tx, back_rx, fw, fh, format));
    let (out_tx, out_rx) = sync_channel::<ImageBuf>(depth);
    let (done_tx, done_rx) = channel::<ImageBuf>();
    let writer = std::thread::spawn(move || writer(output, out_rx, done_tx));

    let mut ended = None;
    // Sends an output to the writer; false when the writer stopped (its error says why).
    let send = |img: ImageBuf| out_tx.send(img).is_ok();
    let mut writer_open = true;
    for (index, input) in (0u64..).zip(in_rx.iter()) {
        let frame = match input {
            Ok(RawFrame::Frame(f)) => f,
            Ok(RawFrame::End) => break,
            Ok(RawFrame::Short { index, got, want }) => {
                ended = Some(InputError::Short { index, got, want });
                break;
            }
            Err(error) => {
                ended = Some(InputError::Read { index, error });
                break;
            }
        };
        let ready = frames.submit(&frame, rotation_at(index))?;
        let _ = back_tx.send(frame.data);
        while let Ok(img) = done_rx.try_recv() {
            frames.recycle(img);
        }
        if let Some(out) = ready {
            if !send(out.image) {
                writer_open = false;
                break;
            }
        }
    }
    if writer_open {
        while let Some(out) = frames.next_output()? {
            if !send(out.image) {
                break;
            }
        }
    }
    drop(out_tx);
    let written = writer.join().map_err(|_| PipeError::WriterPanicked)??;
    Ok(Piped {
        written,
        input: ended,
    })
}

/// Reads frames until the input ends (cleanly or not) or fails, reusing the buffers sent
/// back; sends every result, the last one included.
fn reader(
    input: impl Read,
    tx: SyncSender<Result<RawFrame, std::io::Error>>,
    back: Receiver<Vec<u8>>,
    w: u32,
    h: u32,
    format: PixelFormat,
) {
    let mut frames = FrameReader::new(input, w, h, format);
    loop {
        let msg = frames.read(back.try_recv().unwrap_or_default());
        let last = !matches!(msg, Ok(RawFrame::Frame(_)));
        if tx.send(msg).is_err() || last {
            return;
        }
    }
}

/// Writes every output; the number written.
fn writer(
    mut output: impl Write,
    rx: Receiver<ImageBuf>,
    done: Sender<ImageBuf>,
) -> Result<u64, PipeError> {
    let mut n = 0;
    for img in rx {
        output
            .write_all(&img.data)
            .map_err(|error| PipeError::Write { index: n, error })?;
        n += 1;
        let _ = done.send(img);
    }
    output.flush().map_err(PipeError::Flush)?;
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::realtime::FrameLoopConfig;
    use crate::{Engine, View};

    fn frames() -> FrameLoop {
        let model = crate::assets::sample_camera()
            .scaled(0.01, 16, 16)
            .expect("scaled");
        let view = View::perspective_sf(4.0, 8, 6).expect("view");
        let config = FrameLoopConfig::new(&model, &view, PixelFormat::Gray8);
        FrameLoop::new(&Engine::Native, &config).expect("loop")
    }

    /// Takes `ok` bytes, then fails every write.
    struct FailAfter(usize);

    impl Write for FailAfter {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            if self.0 < b.len() {
                return Err(std::io::ErrorKind::BrokenPipe.into());
            }
            self.0 -= b.len();
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    /// Gives `ok` bytes of zeros, then fails.
    struct ReadFails(usize);

    impl Read for ReadFails {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            if self.0 == 0 {
                return Err(std::io::Error::other("disk on fire"));
            }
            let n = buf.len().min(self.0);
            buf[..n].fill(0);
            self.0 -= n;
            Ok(n)
        }
    }

    #[test]
    fn a_clean_end_writes_every_frame() {
        let input = std::io::Cursor::new(vec![5u8; 16 * 16 * 3]);
        let piped = pipe(&mut frames(), input, std::io::sink(), |_| SO3::identity()).unwrap();
        assert_eq!(piped.written, 3);
        assert!(piped.input.is_none());
    }

    #[test]
    fn a_failed_write_names_its_frame() {
        let input = std::io::Cursor::new(vec![5u8; 16 * 16 * 4]);
        // Room for two 8 x 6 frames.
        match pipe(&mut frames(), input, FailAfter(2 * 48), |_| SO3::identity()) {
            Err(PipeError::Write { index, error }) => {
                assert_eq!((index, error.kind()), (2, std::io::ErrorKind::BrokenPipe));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_failed_read_is_reported_after_the_frames_before_it() {
        let rotations = std::sync::Mutex::new(vec![]);
        let input = ReadFails(16 * 16 * 2);
        let piped = pipe(&mut frames(), input, std::io::sink(), |n| {
            rotations.lock().unwrap().push(n);
            SO3::identity()
        })
        .unwrap();
        assert_eq!(piped.written, 2);
        assert_eq!(*rotations.lock().unwrap(), [0, 1]);
        match piped.input {
            Some(InputError::Read { index: 2, error }) => {
                assert_eq!(error.to_string(), "disk on fire");
            }
            other => panic!("{other:?}"),
        }
    }
}
