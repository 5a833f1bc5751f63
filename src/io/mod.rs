//! File formats: calibration files, images, `.npy` LUTs, rig files (TOML), pose paths (CSV).
//! The text formats are read through one `read_text` (a size limit, UTF-8 checked).

pub mod calib;
pub mod image;
mod jpeg;
pub mod npy;
pub mod ocamcalib;
pub mod outputs;
pub mod points_csv;
pub mod pose_csv;
pub mod rawvideo;
pub mod rig_toml;
pub mod stmap;

use std::path::Path;

use crate::error::Result;

/// Writes a file atomically: `write` fills a temporary file in the same folder, which is then
/// renamed over `path`, so a reader never sees a half-written file and a failure leaves any
/// existing file as it was (a [`outputs::Staged`] set of one file).
pub(crate) fn atomic_write(
    path: &Path,
    write: impl FnOnce(std::fs::File) -> std::io::Result<()>,
) -> Result<()> {
    let mut staged = outputs::Staged::new();
    staged.add_with(path, write)?;
    staged.commit()
}

/// Why [`read_text`] gave no text.
#[derive(Debug)]
pub(crate) enum TextFileError {
    /// The file could not be opened or read.
    Io(std::io::Error),
    /// Not a regular file (a folder, a device).
    NotAFile,
    /// Larger than the limit.
    TooLarge {
        /// The file's size.
        bytes: u64,
        /// The limit.
        limit: u64,
    },
    /// Not UTF-8: the offset of the first invalid byte.
    NotUtf8(usize),
}

impl TextFileError {
    /// The message, naming the format as `what` ("calibration file").
    pub(crate) fn message(&self, what: &str) -> String {
        match self {
            TextFileError::Io(e) => format!("cannot read: {e}"),
            TextFileError::NotAFile => "not a regular file".into(),
            TextFileError::TooLarge { bytes, limit } => {
                format!("{bytes} bytes is too large for a {what} (limit {limit})")
            }
            TextFileError::NotUtf8(at) => format!("not a text file (invalid UTF-8 at byte {at})"),
        }
    }
}

/// The text of the regular file `path`: at most `limit` bytes (checked before reading, and
/// while reading, for a file that grows), UTF-8 (a byte order mark is left to the parser).
pub(crate) fn read_text(path: &Path, limit: u64) -> std::result::Result<String, TextFileError> {
    use std::io::Read as _;
    let meta = std::fs::metadata(path).map_err(TextFileError::Io)?;
    if !meta.is_file() {
        return Err(TextFileError::NotAFile);
    }
    if meta.len() > limit {
        return Err(TextFileError::TooLarge {
            bytes: meta.len(),
            limit,
        });
    }
    let file = std::fs::File::open(path).map_err(TextFileError::Io)?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(TextFileError::Io)?;
    if bytes.len() as u64 > limit {
        return Err(TextFileError::TooLarge {
            bytes: bytes.len() as u64,
            limit,
        });
    }
    String::from_utf8(bytes).map_err(|e| TextFileError::NotUtf8(e.utf8_error().valid_up_to()))
}

/// Reads a calibration file of any supported format ([`calib`]) into a validated
/// [`Camera`](crate::Camera): the file's own camera (the first of a multi-camera file).
pub fn read_camera(path: impl AsRef<Path>) -> Result<crate::Camera> {
    read_camera_with(path, &calib::Select::default())
}

/// [`read_camera`] with the camera (and, for an ambiguous OpenCV file, the model) chosen.
pub fn read_camera_with(path: impl AsRef<Path>, sel: &calib::Select) -> Result<crate::Camera> {
    crate::Camera::new(calib::read(path.as_ref(), sel)?)
}

/// Parses calibration text of any supported format; `source` names it in errors.
pub fn parse_camera(text: &str, source: impl AsRef<Path>) -> Result<crate::Camera> {
    parse_camera_with(text, source, &calib::Select::default())
}

/// [`parse_camera`] with the camera (and model) chosen.
pub fn parse_camera_with(
    text: &str,
    source: impl AsRef<Path>,
    sel: &calib::Select,
) -> Result<crate::Camera> {
    let name = source.as_ref().to_string_lossy();
    crate::Camera::new(calib::parse_str(text, &name, sel)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;

    fn scratch(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("omniwarp-io-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let path = dir.join(name);
        let _ = std::fs::write(&path, bytes);
        path
    }

    #[test]
    fn read_text_checks_size_kind_and_utf8() {
        let path = scratch("limit.txt", b"0123456789");
        assert!(matches!(read_text(&path, 10), Ok(t) if t == "0123456789"));
        assert!(matches!(
            read_text(&path, 9),
            Err(TextFileError::TooLarge {
                bytes: 10,
                limit: 9
            })
        ));
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        assert!(matches!(read_text(&dir, 10), Err(TextFileError::NotAFile)));
        let bad = scratch("bad.txt", b"ok\xff");
        assert!(matches!(
            read_text(&bad, 10),
            Err(TextFileError::NotUtf8(2))
        ));
        let missing = dir.join("missing.txt");
        assert!(matches!(read_text(&missing, 10), Err(TextFileError::Io(_))));
    }

    /// The pose CSV and rig readers go through `read_text` and keep file and line as fields.
    #[test]
    fn pose_and_rig_errors_name_file_and_line() {
        let bad = scratch("path.csv", b"t,yaw,pitch,roll\n0,\xff,0,0\n");
        match pose_csv::read(&bad) {
            Err(Error::PosePath {
                path,
                line: None,
                msg,
            }) => {
                assert_eq!(path, bad);
                assert!(msg.contains("invalid UTF-8 at byte 19"), "{msg}");
            }
            other => panic!("{other:?}"),
        }
        match pose_csv::parse_str("t,yaw,pitch,roll\n0,0,0\n", "p.csv") {
            Err(e @ Error::PosePath { line: Some(2), .. }) => {
                assert_eq!(
                    e.to_string(),
                    "p.csv:2: 3 fields, expected 4 (t,yaw,pitch,roll)"
                )
            }
            other => panic!("{other:?}"),
        }
        let rig = scratch("rig.toml", b"[[camera]]\nname = \"a\"\ncolour = 1\n\xfe");
        match rig_toml::read(&rig) {
            Err(Error::RigFile {
                line: None, msg, ..
            }) => assert!(msg.contains("UTF-8"), "{msg}"),
            other => panic!("{other:?}"),
        }
        match rig_toml::parse_str("[[camera]]\nname = \"a\"\ncolour = 1\n", "rig.toml", ".") {
            Err(e @ Error::RigFile { line: Some(3), .. }) => {
                assert!(e.to_string().starts_with("rig.toml: line 3: "), "{e}")
            }
            other => panic!("{other:?}"),
        }
    }
}
