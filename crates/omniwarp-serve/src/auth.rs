//! Access control: bearer tokens read from files, reloaded on demand (SIGHUP in `omniwarp
//! serve`), compared in constant time, never logged.
//!
//! Two kinds: write tokens (`--auth-token-file`) may do everything; read tokens
//! (`--read-token-file`) may list and read cameras and POST `/undistort` and `/lut`, not PUT or
//! DELETE. Only `/v1/` routes are guarded; `/healthz`, `/readyz`, `/metrics` and
//! `/openapi.json` stay open (probes and scrapers carry no token).

use std::path::{Path, PathBuf};
use std::sync::{Arc, RwLock};

use sha2::{Digest, Sha256};

/// What a token may do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Access {
    /// List and read cameras, undistort, LUTs.
    Read,
    /// Also PUT and DELETE cameras.
    Write,
}

/// A token as kept in memory: its SHA-256 (fixed length: comparing two says nothing about
/// the length of either token).
type Hash = [u8; 32];

fn hash(token: &[u8]) -> Hash {
    Sha256::digest(token).into()
}

/// Equal hashes, in time that does not depend on where they differ.
fn ct_eq(a: &Hash, b: &Hash) -> bool {
    let diff = a
        .iter()
        .zip(b.iter())
        .fold(0u8, |acc, (x, y)| acc | (x ^ y));
    std::hint::black_box(diff) == 0
}

#[derive(Default)]
struct Sets {
    write: Vec<Hash>,
    read: Vec<Hash>,
}

/// The tokens the service accepts, from one or two files; [`AccessTokens::reload`] reads the
/// files again (what SIGHUP does in `omniwarp serve`). Cheap to clone (shared). Its `Debug`
/// shows the files and the counts, never a token.
#[derive(Clone)]
pub struct AccessTokens {
    sets: Arc<RwLock<Arc<Sets>>>,
    write_file: PathBuf,
    read_file: Option<PathBuf>,
}

impl std::fmt::Debug for AccessTokens {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (w, r) = self.counts();
        f.debug_struct("AccessTokens")
            .field("write_file", &self.write_file)
            .field("read_file", &self.read_file)
            .field("write_tokens", &w)
            .field("read_tokens", &r)
            .finish()
    }
}

/// Why the token files cannot be used.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{0}")]
pub struct TokenError(String);

/// The tokens of one file: one a line, surrounding blanks trimmed; blank lines and lines
/// starting with `#` are ignored. An unreadable file, or one with no token, is an error.
fn read_tokens(path: &Path, flag: &str) -> Result<Vec<Hash>, TokenError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| TokenError(format!("{flag} {}: {e}", path.display())))?;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        // A token goes in one header value: printable ASCII without blanks.
        if !t.bytes().all(|b| b.is_ascii_graphic()) {
            return Err(TokenError(format!(
                "{flag} {}: line {}: a token is printable ASCII without spaces",
                path.display(),
                n + 1
            )));
        }
        out.push(hash(t.as_bytes()));
    }
    if out.is_empty() {
        return Err(TokenError(format!(
            "{flag} {}: no token in the file (one a line; blank lines and # comments are \
             ignored)",
            path.display()
        )));
    }
    Ok(out)
}

impl AccessTokens {
    /// Reads the write tokens from `write_file` and, when given, the read-only tokens from
    /// `read_file`. Either file unreadable or without a token is an error naming it.
    pub fn from_files(
        write_file: impl Into<PathBuf>,
        read_file: Option<PathBuf>,
    ) -> Result<AccessTokens, TokenError> {
        let t = AccessTokens {
            sets: Arc::default(),
            write_file: write_file.into(),
            read_file,
        };
        t.reload()?;
        Ok(t)
    }

    /// Reads the files again and, when both can be used, replaces the tokens at once (requests
    /// in progress keep the set they started with). On an error the old tokens stay in force.
    /// Returns the numbers of write and read tokens now accepted.
    pub fn reload(&self) -> Result<(usize, usize), TokenError> {
        let write = read_tokens(&self.write_file, "--auth-token-file")?;
        let read = match &self.read_file {
            Some(p) => read_tokens(p, "--read-token-file")?,
            None => Vec::new(),
        };
        let counts = (write.len(), read.len());
        *self.sets.write().unwrap_or_else(|p| p.into_inner()) = Arc::new(Sets { write, read });
        Ok(counts)
    }

    /// The numbers of write and read tokens accepted now.
    pub fn counts(&self) -> (usize, usize) {
        let s = self.current();
        (s.write.len(), s.read.len())
    }

    fn current(&self) -> Arc<Sets> {
        self.sets.read().unwrap_or_else(|p| p.into_inner()).clone()
    }

    /// What `token` may do, if anything. Every known token is compared (no early exit), each
    /// in constant time over fixed-length hashes.
    pub fn check(&self, token: &str) -> Option<Access> {
        let h = hash(token.as_bytes());
        let s = self.current();
        let mut write = false;
        let mut read = false;
        for w in &s.write {
            write |= ct_eq(&h, w);
        }
        for r in &s.read {
            read |= ct_eq(&h, r);
        }
        if write {
            Some(Access::Write)
        } else if read {
            Some(Access::Read)
        } else {
            None
        }
    }
}

/// The token of an `Authorization: Bearer TOKEN` header value: `Err(())` when the header is
/// there but not a bearer token.
pub(crate) fn bearer(value: &[u8]) -> Result<&str, ()> {
    let v = std::str::from_utf8(value).map_err(|_| ())?.trim();
    let (scheme, rest) = v.split_once(' ').ok_or(())?;
    if !scheme.eq_ignore_ascii_case("bearer") {
        return Err(());
    }
    let t = rest.trim();
    if t.is_empty() {
        Err(())
    } else {
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_reload_and_kinds() {
        let dir = std::env::temp_dir().join(format!("omniwarp-auth-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let w = dir.join("w");
        let r = dir.join("r");
        std::fs::write(&w, "# admins\n\n  alpha  \nbeta\n").unwrap();
        std::fs::write(&r, "gamma\n").unwrap();
        let t = AccessTokens::from_files(&w, Some(r.clone())).unwrap();
        assert_eq!(t.counts(), (2, 1));
        assert_eq!(t.check("alpha"), Some(Access::Write));
        assert_eq!(t.check("beta"), Some(Access::Write));
        assert_eq!(t.check("gamma"), Some(Access::Read));
        assert_eq!(t.check("alph"), None);
        assert_eq!(t.check("# admins"), None);
        assert_eq!(t.check(""), None);
        // A failed reload keeps the old tokens.
        std::fs::write(&w, "# nothing\n").unwrap();
        assert!(t.reload().unwrap_err().to_string().contains("no token"));
        assert_eq!(t.check("alpha"), Some(Access::Write));
        std::fs::write(&w, "delta\n").unwrap();
        assert_eq!(t.reload().unwrap(), (1, 1));
        assert_eq!(t.check("alpha"), None);
        assert_eq!(t.check("delta"), Some(Access::Write));
        assert!(!format!("{t:?}").contains("delta"));
        std::fs::write(&w, "bad token\n").unwrap();
        assert!(t.reload().unwrap_err().to_string().contains("line 1"));
        let missing = AccessTokens::from_files(dir.join("missing"), None).unwrap_err();
        assert!(missing.to_string().contains("--auth-token-file"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bearer_header() {
        assert_eq!(bearer(b"Bearer abc"), Ok("abc"));
        assert_eq!(bearer(b"bearer   abc "), Ok("abc"));
        assert_eq!(bearer(b"Basic abc"), Err(()));
        assert_eq!(bearer(b"Bearer "), Err(()));
        assert_eq!(bearer(b"abc"), Err(()));
    }
}
