//! Bounded fuzzing of every text/binary parser on stable Rust (proptest): the calibration file,
//! the `.npy` header, the pose-path CSV and the rig TOML. Each target mutates a valid input
//! (byte edits, insertions, deletions, truncation, repetition of a slice) or makes random bytes,
//! and asserts that the parser returns (Ok or one error that names the source) without a panic,
//! within a time bound. `FUZZ_CASES` cases per target (the service's query string is fuzzed
//! in the binary's unit tests). More: `OMNIWARP_FUZZ_CASES=1000000 cargo test --release --test fuzz`.

use proptest::prelude::*;

#[path = "common/fuzz.rs"]
mod fuzz_support;
use fuzz_support::{apply, cases, edit, timed};

/// What insertions favour: openers, separators and number characters.
const INSERTS: &[u8] = b"{([,\n\"-e";

fn input(valid: &'static [u8]) -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        4 => prop::collection::vec(edit(INSERTS), 1..6).prop_map(move |e| apply(valid.to_vec(), &e)),
        1 => prop::collection::vec(any::<u8>(), 0..512),
    ]
}

const CALIB: &[u8] = include_bytes!("../assets/matsuren_0/calib_results.txt");
const RIG: &[u8] = include_bytes!("../assets/synthetic_rig/rig.toml");
const POSES: &[u8] = b"t,yaw,pitch,roll\n0,0,0,0\n1.5,30,-10,2\n3,90,0,0\n";
const POSES_SE3: &[u8] = b"t,rx,ry,rz,tx,ty,tz\n0,0,0,0,0,0,0\n2,0.1,0.2,0.3,1,2,3\n";

fn npy_valid() -> &'static [u8] {
    static NPY: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    NPY.get_or_init(|| {
        let lut = omniwarp::RemapLut::new(4, 3, vec![[1.0, 2.0]; 12]).expect("lut");
        omniwarp::io::npy::encode_lut(&lut).expect("npy")
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    fn calibration_files(bytes in input(CALIB)) {
        let text = String::from_utf8_lossy(&bytes);
        let r = timed("calibration", || omniwarp::io::ocamcalib::parse_str(&text, "fuzz.txt"));
        if let Err(e) = r {
            let msg = e.to_string();
            prop_assert!(msg.contains("fuzz.txt") && !msg.contains('\n'), "{}", msg);
        }
    }

    #[test]
    fn npy_headers_and_files(bytes in input(npy_valid())) {
        let dir = std::env::temp_dir().join(format!("omniwarp-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let _ = timed("npy header", || omniwarp::io::npy::parse_header(&bytes, "fuzz.npy".as_ref()));
        let path = dir.join(format!("{:?}.npy", std::thread::current().id()).replace(['(', ')'], ""));
        std::fs::write(&path, &bytes).expect("write");
        if let Err(e) = timed("npy file", || omniwarp::io::npy::read_lut(&path)) {
            prop_assert!(e.to_string().contains(".npy"), "{}", e);
        }
    }

    #[test]
    fn pose_csvs(bytes in prop_oneof![input(POSES), input(POSES_SE3)]) {
        let text = String::from_utf8_lossy(&bytes);
        if let Ok(path) = timed("pose csv", || omniwarp::io::pose_csv::parse_str(&text, "fuzz.csv")) {
            // A path that parsed can be sampled anywhere.
            let r = path.rotation_at(0.7).matrix();
            prop_assert!(r.to_cols_array().iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn rig_files(bytes in input(RIG)) {
        let text = String::from_utf8_lossy(&bytes);
        let base = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/synthetic_rig");
        if let Err(e) = timed("rig toml", || omniwarp::io::rig_toml::parse_str(&text, "fuzz.toml", &base)) {
            prop_assert!(e.to_string().contains("fuzz.toml") || e.to_string().contains(".txt"), "{}", e);
        }
    }
}
