//! The files a command writes, checked before any work and written together.
//!
//! Rule: every output path of a command (main outputs, masks, view descriptions, plots, faces)
//! is checked against every input and against each other **by identity** (the same file by
//! device and inode where it exists, else the same canonical folder and name), not by spelling,
//! before anything is computed. Then every output is staged as a temporary file beside its
//! destination and only when all of them were written are they renamed into place, so a failed
//! side output leaves no main output behind, and an existing file is never half-overwritten.

use std::path::{Path, PathBuf};

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::image::RemapLut;
use crate::view::{NamedView, Projection, View};

/// What identifies a file: (device, inode) where it exists, else its canonical path.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Identity {
    #[cfg(unix)]
    Inode(u64, u64),
    Path(PathBuf),
}

fn identity(path: &Path) -> Option<Identity> {
    #[cfg(unix)]
    if let Ok(meta) = std::fs::metadata(path) {
        use std::os::unix::fs::MetadataExt;
        return Some(Identity::Inode(meta.dev(), meta.ino()));
    }
    if let Ok(p) = std::fs::canonicalize(path) {
        return Some(Identity::Path(p));
    }
    // Not there yet: its folder's canonical path and its name.
    let name = path.file_name()?;
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let parent = std::fs::canonicalize(parent).unwrap_or_else(|_| parent.to_path_buf());
    Some(Identity::Path(parent.join(name)))
}

/// Whether `a` and `b` name the same file (hard links and symbolic links included; two paths
/// to a file not yet there are the same when their folders and names are).
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (identity(a), identity(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

/// Refuses a set of outputs that would overwrite one of `inputs` or each other. Each entry is a
/// path and what it is (`"output"`, `"--mask-out"`, `"calibration"`...), named in the error.
pub fn check_outputs<P: AsRef<Path>>(
    outputs: &[(P, &str)],
    inputs: &[(&Path, &str)],
) -> Result<()> {
    let ids: Vec<Option<Identity>> = outputs.iter().map(|(p, _)| identity(p.as_ref())).collect();
    for (k, ((path, role), id)) in outputs.iter().zip(&ids).enumerate() {
        let path = path.as_ref();
        for (input, what) in inputs {
            let same = match (id, identity(input)) {
                (Some(x), Some(y)) => *x == y,
                _ => path == *input,
            };
            if same {
                return Err(clash(path, role, input, what));
            }
        }
        for ((other, other_role), other_id) in outputs[..k].iter().zip(&ids) {
            let other = other.as_ref();
            let same = match (id, other_id) {
                (Some(x), Some(y)) => x == y,
                _ => path == other,
            };
            if same {
                return Err(Error::OutputClash(format!(
                    "{}: the {role} and the {other_role} ({}) are the same file",
                    path.display(),
                    other.display()
                )));
            }
        }
    }
    Ok(())
}

fn clash(path: &Path, role: &str, input: &Path, what: &str) -> Error {
    Error::OutputClash(format!(
        "{}: the {role} would overwrite the {what} {}",
        path.display(),
        input.display()
    ))
}

/// Files written together: each [`add`](Self::add) writes a temporary file beside its
/// destination; [`commit`](Self::commit) renames them all into place. Dropped uncommitted
/// (an error on the way), the temporaries are removed and no destination has changed.
#[derive(Debug, Default)]
pub struct Staged {
    files: Vec<(PathBuf, PathBuf)>,
}

impl Staged {
    /// Nothing staged yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Writes `bytes` to a temporary file beside `path`.
    pub fn add(&mut self, path: impl AsRef<Path>, bytes: &[u8]) -> Result<()> {
        use std::io::Write;
        self.add_with(path.as_ref(), |mut f| f.write_all(bytes))
    }

    /// Lets `write` fill a temporary file beside `path`.
    pub fn add_with(
        &mut self,
        path: &Path,
        write: impl FnOnce(std::fs::File) -> std::io::Result<()>,
    ) -> Result<()> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = path.with_file_name(format!(
            ".{name}.tmp{}-{}",
            std::process::id(),
            self.files.len()
        ));
        if let Err(error) = std::fs::File::create(&tmp).and_then(write) {
            let _ = std::fs::remove_file(&tmp);
            return Err(Error::Io {
                path: path.to_path_buf(),
                error,
            });
        }
        self.files.push((tmp, path.to_path_buf()));
        Ok(())
    }

    /// Renames every staged file into place, in the order added.
    pub fn commit(mut self) -> Result<()> {
        let files = std::mem::take(&mut self.files);
        let mut rest = files.into_iter();
        while let Some((tmp, path)) = rest.next() {
            if let Err(error) = std::fs::rename(&tmp, &path) {
                let _ = std::fs::remove_file(&tmp);
                for (t, _) in rest {
                    let _ = std::fs::remove_file(t);
                }
                return Err(Error::Io { path, error });
            }
        }
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        for (tmp, _) in &self.files {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// The file of a named view: `out.png` + `left` -> `out_left.png`; `path` itself without a
/// name (the naming rule of every multi-view output: faces, masks).
///
/// ```
/// use std::path::Path;
/// use omniwarp::io::outputs::suffixed;
/// assert_eq!(suffixed(Path::new("a/out.png"), Some("left")), Path::new("a/out_left.png"));
/// assert_eq!(suffixed(Path::new("out.png"), None), Path::new("out.png"));
/// ```
pub fn suffixed(path: &Path, name: Option<&str>) -> PathBuf {
    match name {
        None => path.to_path_buf(),
        Some(n) => {
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let ext = path
                .extension()
                .map(|e| format!(".{}", e.to_string_lossy()))
                .unwrap_or_default();
            path.with_file_name(format!("{stem}_{n}{ext}"))
        }
    }
}

/// The default output of `undistort INPUT` without `-o`: `NAME.undistorted.EXT` next to it.
///
/// ```
/// use std::path::Path;
/// use omniwarp::io::outputs::undistorted_name;
/// let out = undistorted_name(Path::new("in/cam0.jpg"), "png");
/// assert_eq!(out, Path::new("in/cam0.undistorted.png"));
/// ```
pub fn undistorted_name(input: &Path, extension: &str) -> PathBuf {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    input.with_file_name(format!("{stem}.undistorted.{extension}"))
}

/// The side outputs of a view command: `--mask-out` (which output pixels have a source: a
/// PNG per view, 255 = has one) and `--view-json` (every view's parameters in one file).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SideOutputs {
    /// Where the mask goes (suffixed by each view's name).
    pub mask: Option<PathBuf>,
    /// Where the view description goes.
    pub view_json: Option<PathBuf>,
}

impl SideOutputs {
    /// Whether any side output was asked for.
    pub fn any(&self) -> bool {
        self.mask.is_some() || self.view_json.is_some()
    }

    /// The paths written for views named `names`, each with its flag (for [`check_outputs`]).
    pub fn paths(&self, names: &[Option<String>]) -> Vec<(PathBuf, &'static str)> {
        let mut out = vec![];
        if let Some(path) = &self.mask {
            for name in names {
                out.push((suffixed(path, name.as_deref()), "--mask-out"));
            }
        }
        if let Some(path) = &self.view_json {
            out.push((path.clone(), "--view-json"));
        }
        out
    }

    /// Every output of a command that writes `main` (suffixed by each of `names`, with its
    /// `role`), then the side outputs.
    pub fn with_main(
        &self,
        main: &Path,
        role: &'static str,
        names: &[Option<String>],
    ) -> Vec<(PathBuf, &'static str)> {
        let mut out: Vec<_> = names
            .iter()
            .map(|n| (suffixed(main, n.as_deref()), role))
            .collect();
        out.extend(self.paths(names));
        out
    }

    /// Stages the side outputs of `views` (each with its name and LUT on `model`) in
    /// `staged`, names suffixed: written when the command commits.
    pub fn stage(
        &self,
        model: &Camera,
        views: &[(Option<String>, View, &RemapLut)],
        projection: Projection,
        staged: &mut Staged,
    ) -> Result<()> {
        if let Some(path) = &self.mask {
            for (name, _, lut) in views {
                let out = suffixed(path, name.as_deref());
                let bytes = crate::io::image::encode_for_path(
                    &lut.mask(model.width(), model.height())?,
                    &out,
                    crate::io::image::FileLayout::AsIs,
                )?;
                staged.add(&out, &bytes)?;
            }
        }
        if let Some(path) = &self.view_json {
            let named: Vec<NamedView> = views
                .iter()
                .map(|(name, view, _)| NamedView {
                    name: name.clone(),
                    view: view.clone(),
                })
                .collect();
            let text = crate::view::view_json(&named, projection)?;
            staged.add(path, text.as_bytes())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spellings_links_and_pending_files() {
        let dir = std::env::temp_dir().join(format!("omniwarp-outputs-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let input = dir.join("in.png");
        std::fs::write(&input, b"x").unwrap();
        let odd = dir.join("sub").join("..").join("in.png");
        assert!(same_file(&input, &odd));
        std::fs::hard_link(&input, dir.join("hard.png")).unwrap();
        assert!(same_file(&input, &dir.join("hard.png")));
        assert!(same_file(&dir.join("new.png"), &dir.join("sub/../new.png")));
        assert!(!same_file(&dir.join("new.png"), &input));
        let err = check_outputs(&[(&odd, "--mask-out")], &[(&input, "input image")]);
        let msg = err.unwrap_err().to_string();
        assert!(
            msg.contains("the --mask-out would overwrite the input image"),
            "{msg}"
        );
        let a = dir.join("m.png");
        let err = check_outputs(&[(&a, "output"), (&dir.join("./m.png"), "--mask-out")], &[]);
        assert!(err.unwrap_err().to_string().contains("are the same file"));
        // Staged files appear only on commit, and vanish when dropped.
        let mut s = Staged::new();
        s.add(dir.join("a.txt"), b"a").unwrap();
        assert!(!dir.join("a.txt").exists());
        drop(s);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 3);
        let mut s = Staged::new();
        s.add(dir.join("a.txt"), b"a").unwrap();
        s.add(dir.join("b.txt"), b"b").unwrap();
        s.commit().unwrap();
        assert_eq!(std::fs::read(dir.join("b.txt")).unwrap(), b"b");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn side_outputs_plan_and_stage_every_view() {
        let dir = std::env::temp_dir().join(format!("omniwarp-side-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let side = SideOutputs {
            mask: Some(dir.join("m.png")),
            view_json: Some(dir.join("v.json")),
        };
        assert!(side.any() && !SideOutputs::default().any());
        let names = [Some("front".to_string()), Some("left".to_string())];
        let planned = side.with_main(&dir.join("o.png"), "output", &names);
        let files: Vec<_> = planned
            .iter()
            .map(|(p, r)| (p.file_name().unwrap().to_str().unwrap(), *r))
            .collect();
        assert_eq!(
            files,
            [
                ("o_front.png", "output"),
                ("o_left.png", "output"),
                ("m_front.png", "--mask-out"),
                ("m_left.png", "--mask-out"),
                ("v.json", "--view-json")
            ]
        );
        let model = Camera::from(crate::assets::sample_model().scaled(0.05, 80, 80).unwrap());
        let view = View::perspective_sf(4.0, 16, 12).unwrap();
        let lut = crate::Engine::Native
            .lut(&model, &view, Projection::Exact)
            .unwrap();
        let views: Vec<_> = names
            .iter()
            .map(|n| (n.clone(), view.clone(), &lut))
            .collect();
        let mut staged = Staged::new();
        side.stage(&model, &views, Projection::Exact, &mut staged)
            .unwrap();
        staged.commit().unwrap();
        let mask = crate::io::image::read(dir.join("m_left.png")).unwrap();
        assert_eq!(mask, lut.mask(80, 80).unwrap());
        let text = std::fs::read_to_string(dir.join("v.json")).unwrap();
        let named: Vec<_> = names
            .iter()
            .map(|n| NamedView {
                name: n.clone(),
                view: view.clone(),
            })
            .collect();
        assert_eq!(
            text,
            crate::view::view_json(&named, Projection::Exact).unwrap()
        );
        assert_eq!(
            undistorted_name(Path::new("a/b.c.tif"), "jpg"),
            Path::new("a/b.c.undistorted.jpg")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
