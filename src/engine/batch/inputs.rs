//! From the user's arguments to [`BatchJob`]s: files, directories and glob patterns expanded
//! to image files (each once), then one output name per input in an output folder, with the
//! outputs that would replace an input refused and two inputs with one output an error.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

use super::BatchJob;

/// File extensions a directory or pattern picks up (compared case-insensitively).
pub const IMAGE_EXTENSIONS: [&str; 5] = ["png", "jpg", "jpeg", "tif", "tiff"];

/// True when the name ends in one of [`IMAGE_EXTENSIONS`] (any case).
pub fn is_image_name(path: &Path) -> bool {
    path.extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.as_str()))
}

/// True for an argument that is neither an existing path nor a plain name: a glob pattern.
pub fn is_pattern(arg: &Path) -> bool {
    !arg.exists() && arg.to_string_lossy().contains(['*', '?', '['])
}

/// One input (or argument) that cannot be processed, shown as `PATH: reason`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputFailure {
    /// The input file or argument.
    pub path: PathBuf,
    /// Why, without the path.
    pub reason: String,
}

impl InputFailure {
    /// A failure of `path`; a reason that already starts with `PATH: ` (as library errors
    /// about a file do) loses that prefix, so the path is said once.
    pub fn new(path: &Path, reason: impl std::fmt::Display) -> Self {
        let reason = reason.to_string();
        let prefix = format!("{}: ", path.display());
        let reason = reason
            .strip_prefix(&prefix)
            .map_or(reason.clone(), str::to_string);
        InputFailure {
            path: path.to_path_buf(),
            reason,
        }
    }
}

impl std::fmt::Display for InputFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.reason)
    }
}

/// The images of `dir` (directly inside, by extension), sorted.
fn list_dir(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.is_file() && is_image_name(&path) {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// The image files matching a glob pattern, sorted.
fn list_pattern(pattern: &Path) -> std::result::Result<Vec<PathBuf>, String> {
    let text = pattern
        .to_str()
        .ok_or("the pattern is not valid UTF-8".to_string())?;
    let paths = glob::glob(text).map_err(|e| format!("not a valid pattern: {e}"))?;
    let mut files = Vec::new();
    for p in paths {
        let p = p.map_err(|e| format!("cannot read {}", e.path().display()))?;
        if p.is_file() && is_image_name(&p) {
            files.push(p);
        }
    }
    files.sort();
    Ok(files)
}

/// Every image the arguments name, in argument order (directories and glob patterns expanded
/// to their image files, sorted), each file once however it is reached; arguments that name
/// no image are failures.
pub fn expand_inputs(args: &[PathBuf]) -> (Vec<PathBuf>, Vec<InputFailure>) {
    let (mut files, mut failures) = (Vec::new(), Vec::new());
    for arg in args {
        if arg.is_dir() {
            match list_dir(arg) {
                Ok(list) if list.is_empty() => failures.push(InputFailure::new(
                    arg,
                    "no .png, .jpg, .jpeg, .tif or .tiff file in this directory",
                )),
                Ok(list) => files.extend(list),
                Err(e) => failures.push(InputFailure::new(arg, format!("cannot list: {e}"))),
            }
        } else if is_pattern(arg) {
            match list_pattern(arg) {
                Ok(list) if list.is_empty() => failures.push(InputFailure::new(
                    arg,
                    "the pattern matches no .png, .jpg, .jpeg, .tif or .tiff file",
                )),
                Ok(list) => files.extend(list),
                Err(e) => failures.push(InputFailure::new(arg, e)),
            }
        } else if let Err(e) = std::fs::metadata(arg) {
            failures.push(InputFailure::new(arg, format!("cannot read: {e}")));
        } else {
            files.push(arg.clone());
        }
    }
    let mut seen = HashSet::new();
    files.retain(|f| seen.insert(std::fs::canonicalize(f).unwrap_or_else(|_| f.clone())));
    (files, failures)
}

/// The names by which a path may be reached: as resolved, and with only its folder resolved
/// (a symlink itself, which a rename would replace).
fn identities(path: &Path) -> Vec<PathBuf> {
    let mut ids = vec![std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())];
    if let (Some(dir), Some(name)) = (path.parent(), path.file_name()) {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        if let Ok(d) = std::fs::canonicalize(dir) {
            ids.push(d.join(name));
        }
    }
    ids
}

/// Output names that the file system may treat as one file.
fn collision_key(path: PathBuf) -> PathBuf {
    if cfg!(any(windows, target_os = "macos")) {
        PathBuf::from(path.to_string_lossy().to_lowercase())
    } else {
        path
    }
}

/// The jobs writing each of `inputs` to `out_dir/NAME.EXTENSION`. An output that would
/// replace an input (or one of `protected`) is a failure of that input; two inputs with the
/// same output are an [`Error::OutputClash`] before any work starts.
pub fn plan_outputs(
    inputs: Vec<PathBuf>,
    out_dir: &Path,
    extension: &str,
    protected: &[&Path],
) -> Result<(Vec<BatchJob>, Vec<InputFailure>)> {
    let keep: HashSet<PathBuf> = inputs
        .iter()
        .map(PathBuf::as_path)
        .chain(protected.iter().copied())
        .flat_map(identities)
        .collect();
    let dir_key = std::fs::canonicalize(out_dir).unwrap_or_else(|_| out_dir.to_path_buf());
    let (mut jobs, mut failures) = (Vec::new(), Vec::new());
    let mut by_output: HashMap<PathBuf, &Path> = HashMap::new();
    let mut collisions = Vec::new();
    for input in &inputs {
        let Some(stem) = input.file_stem() else {
            failures.push(InputFailure::new(input, "has no file name"));
            continue;
        };
        let mut name = stem.to_os_string();
        name.push(".");
        name.push(extension);
        let output = out_dir.join(&name);
        if keep.contains(&dir_key.join(&name)) {
            failures.push(InputFailure::new(
                input,
                format!(
                    "{}: the output would overwrite an input; choose another --out-dir or --format",
                    output.display()
                ),
            ));
            continue;
        }
        match by_output.get(&collision_key(dir_key.join(&name))) {
            Some(first) => collisions.push(format!(
                "{} would be written from both {} and {}",
                output.display(),
                first.display(),
                input.display()
            )),
            None => {
                by_output.insert(collision_key(dir_key.join(&name)), input);
                jobs.push(BatchJob::new(input.clone(), output));
            }
        }
    }
    if let Some(first) = collisions.first() {
        let more = match collisions.len() - 1 {
            0 => String::new(),
            n => format!(" (and {n} more outputs named twice)"),
        };
        return Err(Error::OutputClash(format!(
            "{first}{more}; nothing was written (rename the inputs or run them separately)"
        )));
    }
    Ok((jobs, failures))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("omniwarp-inputs-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn expands_dirs_and_patterns_once_sorted() {
        let dir = temp_dir("expand");
        for f in ["b.PNG", "a.jpg", "c.txt", "d.tiff"] {
            std::fs::write(dir.join(f), b"x").unwrap();
        }
        let pattern = dir.join("*.jpg");
        let (files, failures) = expand_inputs(&[dir.clone(), pattern, dir.join("missing.png")]);
        let names: Vec<_> = files
            .iter()
            .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a.jpg", "b.PNG", "d.tiff"]);
        assert_eq!(failures.len(), 1);
        assert!(
            failures[0].reason.starts_with("cannot read: "),
            "{}",
            failures[0]
        );
        let (_, failures) = expand_inputs(&[dir.join("*.gif")]);
        assert_eq!(
            failures[0].reason,
            "the pattern matches no .png, .jpg, .jpeg, .tif or .tiff file"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn plans_outputs_refusing_overwrites_and_clashes() {
        let dir = temp_dir("plan");
        for f in ["a.jpg", "b.png", "c.jpg"] {
            std::fs::write(dir.join(f), b"x").unwrap();
        }
        let inputs = vec![dir.join("a.jpg"), dir.join("b.png")];
        let (jobs, failures) = plan_outputs(inputs.clone(), &dir, "png", &[]).unwrap();
        assert_eq!(jobs, [BatchJob::new(dir.join("a.jpg"), dir.join("a.png"))]);
        assert_eq!(failures.len(), 1);
        assert_eq!(failures[0].path, dir.join("b.png"));
        assert!(failures[0]
            .reason
            .ends_with("would overwrite an input; choose another --out-dir or --format"));
        let out = dir.join("out");
        let clash = vec![dir.join("a.jpg"), dir.join("a.png"), dir.join("c.jpg")];
        std::fs::write(dir.join("a.png"), b"x").unwrap();
        let err = plan_outputs(clash, &out, "tiff", &[]).unwrap_err();
        assert!(matches!(err, Error::OutputClash(_)), "{err}");
        assert!(
            err.to_string().contains("would be written from both"),
            "{err}"
        );
        let protected = dir.join("out").join("c.tiff");
        let (jobs, failures) =
            plan_outputs(vec![dir.join("c.jpg")], &out, "tiff", &[&protected]).unwrap();
        assert!(jobs.is_empty());
        assert_eq!(failures.len(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failure_says_the_path_once() {
        let p = Path::new("x/a.png");
        assert_eq!(
            InputFailure::new(p, "x/a.png: bad").to_string(),
            "x/a.png: bad"
        );
        assert_eq!(InputFailure::new(p, "bad").reason, "bad");
    }
}
