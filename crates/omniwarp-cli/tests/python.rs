//! The Python package's pytest suite (crates/omniwarp-py/tests), run by `cargo test`.
//!
//! The Python is `OMNIWARP_PYTHON` (CI's venv, used as it is: the packages the tests need are
//! installed into it) or else `python3`, in which case a virtual environment is made under
//! cargo's target dir (`CARGO_TARGET_TMPDIR`) and kept for the next run. The wheel is built
//! and installed by pip through maturin, the package's PEP 517 backend (`pip install
//! crates/omniwarp-py`, the documented install) into cargo's own target dir with the `dev`
//! profile (not `test`: cargo builds a library with it as a test harness, an executable Python
//! cannot load), so it reuses the dependencies `cargo test` has just built (cargo
//! holds its build lock only while it builds, not while the tests run).
//! `OMNIWARP_PY_TARGET_DIR` and `OMNIWARP_PY_PROFILE` override the two. Then pytest runs with
//! this crate's `omniwarp` binary as `OMNIWARP_CLI` (the results are compared with it).
//!
//! Without a Python >= 3.9, or when pip cannot install what is missing (no network), the test
//! prints why and passes; with `OMNIWARP_REQUIRE_PYTHON=1` (CI) it fails instead.

use std::path::{Path, PathBuf};
use std::process::Command;

fn require() -> bool {
    std::env::var("OMNIWARP_REQUIRE_PYTHON").as_deref() == Ok("1")
}

/// Skips (a printed note) or, with OMNIWARP_REQUIRE_PYTHON=1, fails.
fn skip(why: &str) {
    if require() {
        panic!("the Python tests cannot run: {why} (OMNIWARP_REQUIRE_PYTHON=1)");
    }
    eprintln!("note: skipping the Python package's tests: {why} (set OMNIWARP_REQUIRE_PYTHON=1 to fail instead)");
}

fn runs(cmd: &mut Command) -> Result<String, String> {
    match cmd.output() {
        Ok(o) if o.status.success() => Ok(String::from_utf8_lossy(&o.stdout).into_owned()),
        Ok(o) => Err(format!(
            "{:?}: {}\n{}{}",
            cmd,
            o.status,
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )),
        Err(e) => Err(format!("{cmd:?}: {e}")),
    }
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The Python to use, making the venv when it is not OMNIWARP_PYTHON.
fn python() -> Result<PathBuf, String> {
    if let Some(p) = std::env::var_os("OMNIWARP_PYTHON") {
        return Ok(PathBuf::from(p));
    }
    let venv = Path::new(env!("CARGO_TARGET_TMPDIR")).join("omniwarp-py-venv");
    let py = venv.join("bin/python");
    if !py.exists() {
        runs(Command::new("python3").args(["-m", "venv"]).arg(&venv))
            .map_err(|e| format!("no python3 to make a venv with: {e}"))?;
    }
    Ok(py)
}

#[test]
fn python_package() {
    let py = match python() {
        Ok(p) => p,
        Err(e) => return skip(&e),
    };
    let version = runs(Command::new(&py).args([
        "-c",
        "import sys; assert sys.version_info >= (3, 9), sys.version; print(sys.version.split()[0])",
    ]));
    if let Err(e) = version {
        return skip(&format!("no Python >= 3.9 at {}: {e}", py.display()));
    }
    // What the tests need; installed when missing (quietly; network needed once).
    let missing = runs(Command::new(&py).args([
        "-c",
        "import importlib.util as u; print(' '.join(p for m, p in [('numpy','numpy'),('pytest','pytest'),('cv2','opencv-python-headless'),('maturin','maturin')] if u.find_spec(m) is None))",
    ]));
    let missing = match missing {
        Ok(m) => m.split_whitespace().map(str::to_string).collect::<Vec<_>>(),
        Err(e) => return skip(&e),
    };
    if !missing.is_empty() {
        eprintln!("installing into {}: {}", py.display(), missing.join(" "));
        if let Err(e) = runs(
            Command::new(&py)
                .args(["-m", "pip", "install", "-q", "--disable-pip-version-check"])
                .args(&missing),
        ) {
            return skip(&format!("pip could not install {}: {e}", missing.join(" ")));
        }
    }
    let target = std::env::var_os("OMNIWARP_PY_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_TARGET_TMPDIR")).join(".."));
    let profile = std::env::var("OMNIWARP_PY_PROFILE").unwrap_or_else(|_| "dev".into());
    let started = std::time::Instant::now();
    // maturin's PEP 517 hooks run the `maturin` program from PATH: the venv's bin first (the
    // venv is not activated).
    let mut path = vec![py.parent().map(Path::to_path_buf).unwrap_or_default()];
    path.extend(std::env::split_paths(
        &std::env::var_os("PATH").unwrap_or_default(),
    ));
    let path = std::env::join_paths(path).expect("PATH");
    // The wheel: pip -> maturin (PEP 517), no build isolation (maturin is in the venv; no
    // network needed).
    let built = runs(
        Command::new(&py)
            .current_dir(repo())
            .args([
                "-m",
                "pip",
                "install",
                "-q",
                "--disable-pip-version-check",
                "--no-build-isolation",
                "--no-deps",
                "--force-reinstall",
                "./crates/omniwarp-py",
            ])
            .env("PATH", &path)
            .env("CARGO_TARGET_DIR", &target)
            .env("MATURIN_PEP517_ARGS", format!("--profile {profile}"))
            .env_remove("CARGO_BUILD_TARGET_DIR"),
    );
    if let Err(e) = built {
        panic!("building and installing the wheel failed: {e}");
    }
    eprintln!(
        "wheel built (profile {profile}) and installed in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    let started = std::time::Instant::now();
    let out = Command::new(&py)
        .current_dir(repo())
        .args([
            "-m",
            "pytest",
            "crates/omniwarp-py/tests",
            "-q",
            "-rs",
            "-p",
            "no:cacheprovider",
        ])
        .env("OMNIWARP_CLI", env!("CARGO_BIN_EXE_omniwarp"))
        .env("OMNIWARP_REQUIRE_CLI", "1")
        .output()
        .expect("run pytest");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!(
        "{text}\npytest ran in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    assert!(out.status.success(), "pytest failed:\n{text}");
}
