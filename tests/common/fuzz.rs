//! Shared by the parser fuzz tests (tests/fuzz.rs, tests/calib_formats.rs): edits that mutate
//! a valid input, the case count and the time bound of one parse.
#![allow(dead_code)]

use std::time::{Duration, Instant};

use proptest::prelude::*;

/// Cases per target in CI (`OMNIWARP_FUZZ_CASES` overrides).
pub const FUZZ_CASES: u32 = 10_000;

/// Cases per target: `OMNIWARP_FUZZ_CASES`, else [`FUZZ_CASES`].
pub fn cases() -> u32 {
    std::env::var("OMNIWARP_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(FUZZ_CASES)
}

/// No single parse may take longer than this (linear parsers take microseconds).
pub const PARSE_TIME_LIMIT: Duration = Duration::from_secs(2);

/// One mutation of a valid input.
#[derive(Debug, Clone)]
pub enum Edit {
    Set(usize, u8),
    Insert(usize, Vec<u8>),
    Delete(usize, usize),
    Truncate(usize),
    Repeat(usize, usize, usize),
    /// `depth` copies of an opener (deep nesting).
    Nest(usize, &'static str, usize),
    /// A huge or odd number in place of a token.
    Number(usize, &'static str),
}

/// The byte-level edits: set, insert (of `inserts`' bytes, each as likely as one random
/// byte), delete, truncate, repeat; each of the five as likely.
pub fn edit(inserts: &'static [u8]) -> BoxedStrategy<Edit> {
    let byte = prop_oneof![
        inserts.len() as u32 => prop::sample::select(inserts),
        1 => any::<u8>(),
    ];
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Set(i, b)),
        (any::<usize>(), prop::collection::vec(byte, 1..16)).prop_map(|(i, v)| Edit::Insert(i, v)),
        (any::<usize>(), 1usize..32).prop_map(|(i, n)| Edit::Delete(i, n)),
        any::<usize>().prop_map(Edit::Truncate),
        (any::<usize>(), 1usize..64, 1usize..200).prop_map(|(i, n, k)| Edit::Repeat(i, n, k)),
    ]
    .boxed()
}

/// The structural edits of the calibration formats: deep nesting of an opener, a huge or odd
/// number in place of a token; each as likely.
pub fn nest_or_number() -> BoxedStrategy<Edit> {
    prop_oneof![
        (
            any::<usize>(),
            prop_oneof![
                Just("["),
                Just("{"),
                Just("- "),
                Just("a:\n "),
                Just("<a>"),
                Just("{\"a\":"),
                Just("&x [*x, ")
            ],
            1usize..5000
        )
            .prop_map(|(i, s, n)| Edit::Nest(i, s, n)),
        (
            any::<usize>(),
            prop_oneof![
                Just("1e999999"),
                Just("-1e400"),
                Just("99999999999999999999999999999999"),
                Just("4294967297"),
                Just("-0"),
                Just(".nan"),
                Just("inf"),
                Just("1e-400"),
                Just("0x10"),
            ]
        )
            .prop_map(|(i, s)| Edit::Number(i, s)),
    ]
    .boxed()
}

/// `v` with `edits` applied in order (every index taken modulo the length, so any edit
/// applies).
pub fn apply(mut v: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let len = v.len().max(1);
        match e {
            Edit::Set(i, b) if !v.is_empty() => {
                let i = i % v.len();
                v[i] = *b;
            }
            Edit::Set(..) => {}
            Edit::Insert(i, bytes) => {
                let i = i % (v.len() + 1);
                v.splice(i..i, bytes.iter().copied());
            }
            Edit::Delete(i, n) => {
                let i = i % len;
                let end = (i + n).min(v.len());
                if i < end {
                    v.drain(i..end);
                }
            }
            Edit::Truncate(i) => v.truncate(i % len),
            Edit::Repeat(i, n, k) => {
                let i = i % len;
                let end = (i + n).min(v.len());
                if i < end {
                    let piece = v[i..end].to_vec();
                    for _ in 0..*k {
                        v.splice(end..end, piece.iter().copied());
                    }
                }
            }
            Edit::Nest(i, s, n) => {
                let i = i % (v.len() + 1);
                let deep = s.repeat(*n);
                v.splice(i..i, deep.bytes());
            }
            Edit::Number(i, s) => {
                // Replace the token (a run of non-blank, non-separator bytes) at i.
                let i = i % len;
                let sep = |b: &u8| b" \t\r\n,[]{}<>:\"".contains(b);
                let start = v[..i.min(v.len())]
                    .iter()
                    .rposition(sep)
                    .map_or(0, |p| p + 1);
                let end = v[i.min(v.len())..]
                    .iter()
                    .position(sep)
                    .map_or(v.len(), |p| i + p);
                v.splice(start..end.max(start), s.bytes());
            }
        }
    }
    v
}

/// `f()`, asserting that it took less than [`PARSE_TIME_LIMIT`] (`what` names the parse).
pub fn timed<T>(what: &str, f: impl FnOnce() -> T) -> T {
    let t = Instant::now();
    let r = f();
    assert!(
        t.elapsed() < PARSE_TIME_LIMIT,
        "{what} took {:?}",
        t.elapsed()
    );
    r
}
