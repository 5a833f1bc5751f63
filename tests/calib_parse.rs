//! calib_results.txt: the oddities of real files, every malformed case, full-precision writing,
//! and thousands of mutated files thrown at the parser.

use omniwarp::io::ocamcalib::{parse_str, read, to_string, write};
use omniwarp::{Error, OcamCoeffs, OcamModel};
use proptest::prelude::*;

type TestResult = Result<(), Box<dyn std::error::Error>>;

const SAMPLE: &str = omniwarp::assets::SAMPLE_CALIB;

fn sample() -> OcamModel {
    omniwarp::assets::sample_model()
}

#[test]
fn the_sample_parses_to_its_values() {
    let m = sample();
    assert_eq!(
        m.ss,
        [
            -4.714441e+02,
            0.0,
            7.356108e-04,
            -3.773045e-07,
            5.800006e-10
        ]
    );
    assert_eq!(m.invpol.len(), 10);
    assert_eq!(m.invpol[0], 772.405470);
    assert_eq!(m.invpol[9], 2.968883);
    assert_eq!((m.xc, m.yc), (794.308657, 798.175741));
    assert_eq!((m.c, m.d, m.e), (1.000305, -0.000277, -0.000925));
    assert_eq!((m.height, m.width), (1600, 1600));
}

/// Real files from other cameras: three-digit exponents, CRLF, trailing spaces and tabs, blank
/// lines anywhere, a BOM, indented comments, a long invpol and an extra section at the end.
#[test]
fn oddities_of_real_files_are_accepted() -> TestResult {
    let long_invpol: Vec<String> = (0..31)
        .map(|k| format!("{:.6}", 1.0 / (k + 1) as f64))
        .collect();
    let text = format!(
        "\u{feff}#polynomial coefficients for the DIRECT mapping function\r\n\r\n\r\n\
         5 -5.517655e+002 0.000000e+000 8.130543e-004 -2.342105e-007 4.316447e-010 \t \r\n\
         \r\n   # inverse polynomial, indented comment\r\n\r\n\
         31 {} \r\n\n\n\
         #center: \"row\" and \"column\", starting from 0 (C convention)\n\
         522.593375\t949.509793   \n\
         #affine parameters \"c\", \"d\", \"e\"\n\n\n\n\
         1.000997 0.000342 0.000249\n\
         #image size: \"height\" and \"width\"\n\
         1080 1920\n\n\
         #camera Intrinsic parameters: <fx 0 cx, 0 fy cy, 0 0 1>\n\n\
         277.1 0 960\n0 277.1 540\n0 0 1\n",
        long_invpol.join(" ")
    );
    let m = parse_str(&text, "odd.txt")?;
    assert_eq!(m.ss[0], -551.7655);
    assert_eq!(m.ss[4], 4.316447e-10);
    assert_eq!(m.invpol.len(), 31);
    assert_eq!(m.invpol[30], 0.032258);
    assert_eq!((m.xc, m.yc), (522.593375, 949.509793));
    assert_eq!((m.height, m.width), (1080, 1920));
    Ok(())
}

/// Replaces data line `k` (0-based among non-comment lines) of the sample.
fn with_line(k: usize, new: &str) -> String {
    let mut seen = 0;
    SAMPLE
        .lines()
        .map(|l| {
            let t = l.trim();
            if t.is_empty() || t.starts_with('#') {
                return l.to_string();
            }
            seen += 1;
            if seen - 1 == k {
                new.to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn malformed_files_name_the_file_line_and_what_was_expected() {
    // The sample's data lines are lines 3, 7, 11, 15 and 19.
    let cases: Vec<(String, Option<usize>, &str)> = vec![
        (
            with_line(0, "5 -471.4 0 7e-4 -3e-7"),
            Some(3),
            "count says 5 coefficients, the line has 4",
        ),
        (
            with_line(0, "5 -471.4 0 7e-4 -3e-7 5e-10 9"),
            Some(3),
            "the line has 6",
        ),
        (with_line(0, "x -471.4"), Some(3), "coefficient count"),
        (with_line(0, "0"), Some(3), "count 0 is out of range"),
        (with_line(0, "100000 1"), Some(3), "out of range"),
        (
            with_line(0, "2 -471.4 abc"),
            Some(3),
            "expected a number, found \"abc\"",
        ),
        (with_line(0, "2 -471.4 nan"), Some(3), "not a finite number"),
        (with_line(0, "2 -471.4 inf"), Some(3), "not a finite number"),
        (
            with_line(0, "2 -471.4 1e999"),
            Some(3),
            "not a finite number",
        ),
        (with_line(0, "2 471.4 0"), Some(3), "must be negative"),
        (with_line(1, "3 1 2"), Some(7), "count says 3"),
        (
            with_line(2, "794.3"),
            Some(11),
            "expected 2 numbers, found 1",
        ),
        (
            with_line(2, "794.3 798 1"),
            Some(11),
            "expected 2 numbers, found 3",
        ),
        (with_line(3, "1 2"), Some(15), "expected 3 numbers"),
        (with_line(3, "0.5 1 0.5"), Some(15), "singular"),
        (with_line(3, "0 0 0"), Some(15), "singular"),
        (with_line(4, "1600"), Some(19), "expected 2 integers"),
        (with_line(4, "0 1600"), Some(19), "0 is out of range"),
        (with_line(4, "-5 1600"), Some(19), "out of range"),
        (with_line(4, "1600 1600.5"), Some(19), "expected an integer"),
        (with_line(4, "1600 99999999999"), Some(19), "out of range"),
        ("".to_string(), None, "file ends before the ss"),
        (
            "# only a comment\n\n".to_string(),
            None,
            "file ends before the ss",
        ),
        (
            SAMPLE.lines().take(12).collect::<Vec<_>>().join("\n"),
            None,
            "before the affine",
        ),
    ];
    for (text, line, want) in cases {
        let err = parse_str(&text, "bad.txt").expect_err(want);
        match &err {
            Error::Calib { path, line: l, msg } => {
                assert_eq!(path.to_str(), Some("bad.txt"));
                assert_eq!(*l, line, "line of {msg:?}");
                assert!(
                    msg.contains(want),
                    "message {msg:?} should contain {want:?}"
                );
            }
            other => panic!("expected a Calib error, got {other:?}"),
        }
        let shown = err.to_string();
        assert!(shown.starts_with("bad.txt"), "{shown}");
        assert!(!shown.contains('\n'), "one line: {shown:?}");
    }
}

#[test]
fn file_errors_name_the_file() -> TestResult {
    let dir = std::env::temp_dir().join(format!("omniwarp-parse-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let missing = dir.join("missing.txt");
    let err = read(&missing).unwrap_err().to_string();
    assert!(
        err.contains("missing.txt") && err.contains("cannot read"),
        "{err}"
    );
    let binary = dir.join("binary.txt");
    std::fs::write(&binary, [0xff, 0xfe, 0x00, 0x80])?;
    let err = read(&binary).unwrap_err().to_string();
    assert!(err.contains("binary.txt") && err.contains("UTF-8"), "{err}");
    let big = dir.join("big.txt");
    std::fs::write(&big, vec![b' '; 2 << 20])?;
    assert!(read(&big).unwrap_err().to_string().contains("too large"));
    assert!(read(&dir)
        .unwrap_err()
        .to_string()
        .contains("not a regular file"));
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}

#[test]
fn written_files_read_back_identically_and_atomically() -> TestResult {
    let dir = std::env::temp_dir().join(format!("omniwarp-write-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("calib_results.txt");
    let m = sample();
    write(&m, &path)?;
    assert_eq!(read(&path)?, m);
    // An invalid model cannot be built (so none can be written).
    let mut bad = m.clone().into_coeffs();
    bad.width = 0;
    assert!(OcamModel::new(bad).is_err());
    // A second write replaces the file whole (a temporary renamed over it), none left behind.
    let other = m.scaled(0.5, m.width / 2, m.height / 2)?;
    assert_ne!(other, m);
    write(&other, &path)?;
    assert_eq!(read(&path)?, other);
    assert_eq!(
        std::fs::read_dir(&dir)?.count(),
        1,
        "no temporary file left"
    );
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e6..1e6f64,
        (-1e-3..1e-3f64),
        // Any bit pattern of a magnitude a lens coefficient can have (subnormals included).
        any::<f64>().prop_filter("finite, < 1e20", |v| v.abs() < 1e20),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    /// Full precision: every f64 of a valid model survives the text form bit for bit; a model
    /// the library finds implausible (centre far outside, terms beyond 1e30) is refused by the
    /// parser with one line naming the source, never accepted.
    #[test]
    fn write_then_parse_is_the_identity(
        a0 in -1e4..-1e-3f64,
        ss_rest in prop::collection::vec(finite(), 0..8),
        invpol in prop::collection::vec(finite(), 1..40),
        row_frac in -1.0..2.0f64, col_frac in -1.0..2.0f64,
        c in 0.5..2.0f64, d in -0.1..0.1f64, e in -0.1..0.1f64,
        height in 1u32..20000, width in 1u32..20000,
    ) {
        let mut ss = vec![a0];
        // Coefficient k of ss in units of the image's size, so that most models are lenses.
        let size = f64::from(height.max(width));
        ss.extend(ss_rest.iter().zip(1..).map(|(v, k)| v / size.powi(k)));
        let (xc, yc) = (row_frac * f64::from(height), col_frac * f64::from(width));
        let coeffs = OcamCoeffs { ss, invpol, xc, yc, c, d, e, height, width };
        let text = to_string(&coeffs);
        match OcamModel::new(coeffs) {
            Ok(m) => {
                let back = parse_str(&text, "roundtrip").map_err(|e| TestCaseError::fail(e.to_string()))?;
                prop_assert_eq!(back, m);
            }
            Err(_) => {
                let err = parse_str(&text, "roundtrip").expect_err("an invalid model").to_string();
                prop_assert!(err.starts_with("roundtrip") && !err.contains('\n'), "{}", err);
            }
        }
    }
}

/// A small deterministic generator (xorshift64*), so the fuzz corpus is the same every run.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const FUZZ_BYTES: &[u8] = b"0123456789.-+eE \t\n\r#xnaif\x00\xff,;";

fn mutate(rng: &mut Rng, src: &[u8]) -> Vec<u8> {
    let mut b = src.to_vec();
    for _ in 0..1 + rng.below(4) {
        match rng.below(6) {
            0 if !b.is_empty() => {
                let i = rng.below(b.len());
                b[i] = FUZZ_BYTES[rng.below(FUZZ_BYTES.len())];
            }
            1 => {
                let n = rng.below(b.len() + 1);
                b.truncate(n);
            }
            2 => {
                let i = rng.below(b.len() + 1);
                b.insert(i, FUZZ_BYTES[rng.below(FUZZ_BYTES.len())]);
            }
            3 if !b.is_empty() => {
                let i = rng.below(b.len());
                b.remove(i);
            }
            4 => {
                // Swap two lines.
                let text = String::from_utf8_lossy(&b).into_owned();
                let mut lines: Vec<&str> = text.lines().collect();
                if lines.len() > 1 {
                    let (i, j) = (rng.below(lines.len()), rng.below(lines.len()));
                    lines.swap(i, j);
                }
                b = lines.join("\n").into_bytes();
            }
            _ => {
                // Duplicate or drop a line.
                let text = String::from_utf8_lossy(&b).into_owned();
                let mut lines: Vec<&str> = text.lines().collect();
                if !lines.is_empty() {
                    let i = rng.below(lines.len());
                    if rng.below(2) == 0 {
                        lines.insert(i, lines[i]);
                    } else {
                        lines.remove(i);
                    }
                }
                b = lines.join("\n").into_bytes();
            }
        }
    }
    b
}

#[test]
fn thousands_of_mutated_files_give_ok_or_a_clear_error() -> TestResult {
    let dir = std::env::temp_dir().join(format!("omniwarp-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("fuzz.txt");
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let (mut ok, mut err) = (0, 0);
    for i in 0..20_000 {
        let bytes = mutate(&mut rng, SAMPLE.as_bytes());
        // Every 10th case goes through the file reader (UTF-8 and size checks), the rest
        // through the text parser.
        let result = if i % 10 == 0 {
            std::fs::write(&path, &bytes)?;
            read(&path)
        } else {
            match std::str::from_utf8(&bytes) {
                Ok(text) => parse_str(text, "fuzz.txt"),
                Err(_) => continue,
            }
        };
        match result {
            Ok(m) => {
                m.validate()?;
                // Whatever parses also survives a write/parse round trip.
                assert_eq!(parse_str(&to_string(&m), "again")?, m);
                ok += 1;
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.contains("fuzz.txt"),
                    "error does not name the file: {msg}"
                );
                assert!(!msg.contains('\n'), "multi-line error: {msg:?}");
                err += 1;
            }
        }
    }
    println!("mutated calibration files: {ok} parsed, {err} rejected with an error");
    assert!(
        ok > 100 && err > 1000,
        "ok {ok}, err {err}: the mutations should hit both"
    );
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
