//! The cameras: one `ID.txt` calibration file per camera in the calibration directory, which is
//! the service's only state. Every request reads the file again (a few KiB from the page
//! cache), so replicas sharing the directory see each other's changes at once; parsed models
//! are kept by content hash so that the parse itself runs once per version of a file.

use std::collections::HashMap;
use std::hash::{Hash, Hasher};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// Longest camera id.
pub const MAX_ID_LEN: usize = 64;

/// Parsed models kept (by content hash) before the map is emptied and refilled.
const MAX_PARSED: usize = 1024;

/// Extension of the calibration files in the directory.
const EXT: &str = "txt";

/// A temporary file of a PUT (`.ID.txt.tmp-...`) older than this is left over from a crash
/// (a PUT holds its file for one write of a few KiB and an fsync, milliseconds): removed at
/// start and by later PUTs (at most once per this period). Younger ones may belong to another
/// replica's PUT in flight and are left alone; no temporary is ever listed as a camera.
pub const STALE_TMP: std::time::Duration = std::time::Duration::from_secs(10);

/// Whether `name` is one of the temporary files a PUT writes.
fn is_tmp_name(name: &str) -> bool {
    name.starts_with('.') && name.contains(&format!(".{EXT}.tmp-"))
}

/// Whether `id` is a camera id: `[A-Za-z0-9_-]{1,64}` (so it can never name another path).
pub fn valid_id(id: &str) -> bool {
    (1..=MAX_ID_LEN).contains(&id.len())
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

/// One camera as read from the directory.
#[derive(Debug, Clone)]
pub struct Camera {
    /// The validated model.
    pub model: Arc<omniwarp::Camera>,
    /// A hash of the file's bytes: the version of the camera (cache keys use it).
    pub version: u64,
    /// The file's text.
    pub text: Arc<str>,
}

/// What went wrong reading or writing a camera.
#[derive(Debug)]
pub enum StoreError {
    /// No such camera.
    NotFound,
    /// The text is not a valid calibration (the parser's message).
    Invalid(String),
    /// The directory could not be read or written.
    Io(String),
}

/// The calibration directory.
#[derive(Debug)]
pub struct Store {
    dir: PathBuf,
    parsed: Mutex<HashMap<u64, Arc<omniwarp::Camera>>>,
    tmp_counter: AtomicU64,
    /// When temporaries were last swept.
    last_sweep: Mutex<Option<std::time::Instant>>,
}

fn content_hash(text: &str) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    text.hash(&mut h);
    h.finish()
}

impl Store {
    /// Opens (creating it if missing) the directory.
    pub fn open(dir: &Path) -> Result<Self, crate::Error> {
        if dir.exists() && !dir.is_dir() {
            return Err(crate::Error::CalibDir(format!(
                "{}: not a directory",
                dir.display()
            )));
        }
        std::fs::create_dir_all(dir).map_err(|e| {
            crate::Error::CalibDir(format!(
                "{}: cannot create the calibration directory: {e}",
                dir.display()
            ))
        })?;
        Ok(Store {
            dir: dir.to_path_buf(),
            parsed: Mutex::new(HashMap::new()),
            tmp_counter: AtomicU64::new(0),
            last_sweep: Mutex::new(None),
        })
    }

    /// Removes the temporary files older than `older_than` (see [`STALE_TMP`]); returns how
    /// many.
    pub fn remove_stale_tmp(&self, older_than: std::time::Duration) -> usize {
        *self.last_sweep.lock().unwrap_or_else(|p| p.into_inner()) =
            Some(std::time::Instant::now());
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return 0;
        };
        let now = std::time::SystemTime::now();
        let mut removed = 0;
        for e in entries.filter_map(|e| e.ok()) {
            let Ok(name) = e.file_name().into_string() else {
                continue;
            };
            if !is_tmp_name(&name) {
                continue;
            }
            let Ok(meta) = e.metadata() else { continue };
            let age = meta
                .modified()
                .ok()
                .and_then(|m| now.duration_since(m).ok())
                .unwrap_or_default();
            if meta.is_file() && age >= older_than && std::fs::remove_file(e.path()).is_ok() {
                removed += 1;
            }
        }
        if removed > 0 {
            self.sync_dir();
        }
        removed
    }

    /// Sweeps the stale temporaries when the last sweep is older than [`STALE_TMP`].
    fn sweep_now_and_then(&self) {
        let due = self
            .last_sweep
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .is_none_or(|t| t.elapsed() >= STALE_TMP);
        if due {
            let n = self.remove_stale_tmp(STALE_TMP);
            if n > 0 {
                tracing::info!("removed {n} stale temporary file(s) left by a crash");
            }
        }
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path(&self, id: &str) -> PathBuf {
        self.dir.join(format!("{id}.{EXT}"))
    }

    fn parse(&self, id: &str, text: &str) -> Result<(Arc<omniwarp::Camera>, u64), StoreError> {
        let version = content_hash(text);
        if let Some(m) = self.lock().get(&version) {
            return Ok((m.clone(), version));
        }
        let model = omniwarp::io::parse_camera(text, format!("camera {id}"))
            .map_err(|e| StoreError::Invalid(e.to_string()))?;
        let model = Arc::new(model);
        let mut parsed = self.lock();
        if parsed.len() >= MAX_PARSED {
            parsed.clear();
        }
        parsed.insert(version, model.clone());
        Ok((model, version))
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<u64, Arc<omniwarp::Camera>>> {
        // The map holds no invariant a panic could break: take it back after a poison.
        self.parsed.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The camera `id` (a valid id) as its file is now.
    pub fn get(&self, id: &str) -> Result<Camera, StoreError> {
        let path = self.path(id);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(StoreError::NotFound),
            Err(e) => return Err(StoreError::Io(format!("{}: {e}", path.display()))),
        };
        let text = String::from_utf8(bytes)
            .map_err(|_| StoreError::Invalid(format!("{}: not UTF-8 text", path.display())))?;
        let (model, version) = self.parse(id, &text)?;
        Ok(Camera {
            model,
            version,
            text: text.into(),
        })
    }

    /// The ids in the directory, sorted (files whose names are not `ID.txt` are ignored).
    pub fn ids(&self) -> Result<Vec<String>, StoreError> {
        let entries = std::fs::read_dir(&self.dir)
            .map_err(|e| StoreError::Io(format!("{}: {e}", self.dir.display())))?;
        let mut ids: Vec<String> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let name = e.file_name().into_string().ok()?;
                let id = name.strip_suffix(&format!(".{EXT}"))?;
                (valid_id(id) && e.file_type().ok()?.is_file()).then(|| id.to_string())
            })
            .collect();
        ids.sort();
        Ok(ids)
    }

    /// Validates `text` and writes it as camera `id`: a temporary file in the directory,
    /// flushed to disk, renamed over `ID.txt`, and the directory flushed, so that once this
    /// returns the camera survives a crash and a reader sees either the old file or the new
    /// one, never a part. Returns the model and whether the camera is new.
    pub fn put(&self, id: &str, text: &str) -> Result<(Arc<omniwarp::Camera>, bool), StoreError> {
        let (model, _) = self.parse(id, text)?;
        self.sweep_now_and_then();
        let path = self.path(id);
        let io = |e: std::io::Error| StoreError::Io(format!("{}: {e}", path.display()));
        let (tmp, mut file) = self.create_tmp(id).map_err(io)?;
        let written = file
            .write_all(text.as_bytes())
            .and_then(|()| file.sync_all());
        drop(file);
        let existed = path.exists();
        let renamed = written.and_then(|()| std::fs::rename(&tmp, &path));
        if let Err(e) = renamed {
            let _ = std::fs::remove_file(&tmp);
            return Err(io(e));
        }
        self.sync_dir();
        Ok((model, !existed))
    }

    /// Removes camera `id`; `NotFound` when there was none.
    pub fn delete(&self, id: &str) -> Result<(), StoreError> {
        let path = self.path(id);
        match std::fs::remove_file(&path) {
            Ok(()) => {
                self.sync_dir();
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(StoreError::NotFound),
            Err(e) => Err(StoreError::Io(format!("{}: {e}", path.display()))),
        }
    }

    /// A new temporary file next to the cameras, created exclusively, named so that no other
    /// request or replica (which may share the process id, e.g. pid 1 in containers) picks it.
    fn create_tmp(&self, id: &str) -> std::io::Result<(PathBuf, std::fs::File)> {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or_default();
        loop {
            let n = self.tmp_counter.fetch_add(1, Ordering::Relaxed);
            let tmp = self.dir.join(format!(
                ".{id}.{EXT}.tmp-{}-{n}-{nanos}",
                std::process::id()
            ));
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&tmp)
            {
                Ok(f) => return Ok((tmp, f)),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e),
            }
        }
    }

    /// Flushes the directory entry changes (rename, unlink) to disk where the OS allows it.
    fn sync_dir(&self) {
        #[cfg(unix)]
        if let Ok(d) = std::fs::File::open(&self.dir) {
            let _ = d.sync_all();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::valid_id;

    #[test]
    fn ids() {
        for good in ["a", "cam-0_front", &"x".repeat(64)] {
            assert!(valid_id(good), "{good:?} should be a valid id");
        }
        for bad in [
            "",
            "..",
            "a/b",
            "a.txt",
            "é",
            " a",
            &"x".repeat(65),
            "%2e%2e",
        ] {
            assert!(!valid_id(bad), "{bad:?} should be refused");
        }
    }
}
