//! Running the `omniwarp` binary in CLI tests: exit codes, one `error:` line.

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

pub const BIN: &str = env!("CARGO_BIN_EXE_omniwarp");

pub fn calib() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("assets/matsuren_0/calib_results.txt")
}

pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("omniwarp-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Runs the binary with `stdin`, without XDG_RUNTIME_DIR (as on a bare server).
pub fn run(args: &[&str], stdin: &str) -> std::io::Result<Output> {
    let mut child = Command::new(BIN)
        .args(args)
        .env_remove("XDG_RUNTIME_DIR")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()?;
    let mut input = child.stdin.take().expect("piped stdin");
    let data = stdin.as_bytes().to_vec();
    let writer = std::thread::spawn(move || {
        let _ = input.write_all(&data);
    });
    let out = child.wait_with_output()?;
    let _ = writer.join();
    Ok(out)
}

pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Exit 1 with exactly one line on stderr, starting `error: `.
pub fn assert_data_error(out: &Output, must_contain: &str) {
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {err}");
    assert_eq!(err.lines().count(), 1, "one line expected: {err:?}");
    assert!(err.starts_with("error: "), "{err:?}");
    assert!(
        err.contains(must_contain),
        "{err:?} should name {must_contain:?}"
    );
}

/// Exit 2 (bad usage) with `must_contain` on stderr and no panic.
pub fn assert_usage_error(out: &Output, must_contain: &str) {
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(err.contains("error"), "{err:?}");
    assert!(!err.contains("panicked"), "{err:?}");
    assert!(
        err.contains(must_contain),
        "{err:?} should name {must_contain:?}"
    );
}
