//! The service as a fleet, with real parts: `python3 bench/fleet.py --quick` runs HAProxy
//! (deploy/fleet/haproxy.cfg) and three replicas of this build's binary, and two of its
//! scenarios: a rolling restart under load (0 failed requests) and camera PUTs and DELETEs
//! under load with a kill -9 of every replica in turn (no acknowledged camera lost or served
//! stale). The small test camera and image keep it short in a debug build.
//!
//! Skipped, with a note, when `haproxy` or `python3` is missing; a failure instead when
//! OMNIWARP_REQUIRE_HAPROXY=1 (CI sets it and installs haproxy).

#[path = "../../omniwarp-serve/tests/common/fixtures.rs"]
mod fixtures;

use std::path::PathBuf;
use std::process::Command;

use fixtures::*;

const BIN: &str = env!("CARGO_BIN_EXE_omniwarp");
const REQUIRE_ENV: &str = "OMNIWARP_REQUIRE_HAPROXY";

fn found(cmd: &str, arg: &str) -> bool {
    Command::new(cmd)
        .arg(arg)
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn rolling_restart_and_puts_through_haproxy() -> TestResult {
    let required = std::env::var(REQUIRE_ENV).is_ok_and(|v| v == "1");
    for (cmd, arg) in [("haproxy", "-v"), ("python3", "--version")] {
        if !found(cmd, arg) {
            if required {
                return Err(format!("{cmd} is missing and {REQUIRE_ENV}=1").into());
            }
            eprintln!("note: {cmd} not found: the fleet test is skipped (apt-get install haproxy)");
            return Ok(());
        }
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dir = tmp_dir("fleet");
    let calib = dir.join("calib.txt");
    let image = dir.join("image.png");
    let out = dir.join("summary.json");
    std::fs::write(&calib, small_calib(0.0)?)?;
    std::fs::write(&image, png(&test_image()?)?)?;
    let run = Command::new("python3")
        .arg(root.join("bench/fleet.py"))
        .args(["--quick", "--scenarios", "rolling_restart,puts"])
        .arg("--bin")
        .arg(BIN)
        .arg("--calib")
        .arg(&calib)
        .arg("--image")
        .arg(&image)
        .args(["--query", "size=80x60", "--concurrency", "4"])
        .arg("--json")
        .arg(&out)
        .output()?;
    let stderr = String::from_utf8_lossy(&run.stderr);
    if !run.status.success() {
        return Err(format!("bench/fleet.py failed ({}):\n{stderr}", run.status).into());
    }
    // The summary on stdout is the one written, with the contract's keys.
    let printed: serde_json::Value = serde_json::from_slice(&run.stdout)?;
    let written: serde_json::Value = serde_json::from_slice(&std::fs::read(&out)?)?;
    if printed != written {
        return Err(format!("printed {printed} but wrote {written}").into());
    }
    let keys = |v: &serde_json::Value| -> Vec<String> {
        let mut k: Vec<String> = v
            .as_object()
            .map(|o| o.keys().cloned().collect())
            .unwrap_or_default();
        k.sort();
        k
    };
    if keys(&written) != ["puts", "rolling_restart"] {
        return Err(format!("scenarios {written}").into());
    }
    if keys(&written["rolling_restart"]) != ["failed", "requests"]
        || keys(&written["puts"]) != ["acknowledged", "lost", "stale"]
    {
        return Err(format!("summary keys {written}").into());
    }
    let n = |v: &serde_json::Value| v.as_u64().ok_or(format!("not a count: {v}"));
    let rr = &written["rolling_restart"];
    let puts = &written["puts"];
    if n(&rr["failed"])? != 0 || n(&rr["requests"])? < 20 {
        return Err(format!("rolling restart {rr}\n{stderr}").into());
    }
    if n(&puts["lost"])? != 0 || n(&puts["stale"])? != 0 || n(&puts["acknowledged"])? < 30 {
        return Err(format!("puts {puts}\n{stderr}").into());
    }
    // Every replica was restarted and killed (the log says so).
    for needle in [
        "r1 exited 0",
        "r2 exited 0",
        "r3 exited 0",
        "r1 killed",
        "r3 killed",
    ] {
        if !stderr.contains(needle) {
            return Err(format!("no {needle:?} in:\n{stderr}").into());
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
