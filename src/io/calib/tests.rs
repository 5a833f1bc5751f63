//! Unit tests of the tree builders, the number parser and the format detection.

// Expected values are spelled as files spell them.
#![allow(clippy::excessive_precision)]

use super::tree::{self, Val};
use super::*;

fn cx() -> Ctx<'static> {
    Ctx { name: "t" }
}

#[test]
fn numbers_are_correctly_rounded_and_finite() {
    assert_eq!(
        parse_number("6.5746697810243404e+002"),
        Some(657.46697810243404)
    );
    assert_eq!(parse_number("0."), Some(0.0));
    assert_eq!(parse_number("-.5"), Some(-0.5));
    assert_eq!(parse_number(" 1e-3 "), Some(0.001));
    for bad in [
        "",
        "inf",
        "-infinity",
        "NaN",
        ".nan",
        "1e999",
        "0x10",
        "1,5",
        "1_0",
        "e",
    ] {
        assert_eq!(parse_number(bad), None, "{bad:?}");
    }
}

#[test]
fn yaml_tree_keeps_text_lines_and_tags() {
    let t = "%YAML:1.0\n---\na: !!opencv-matrix\n   rows: 3\n   data: [ 1., 2e+002 ]\nb:\n  - x\n  - ~\n";
    let doc = tree::from_yaml(t, &cx()).expect("yaml");
    assert!(doc.opencv_tags);
    let a = doc.root.get("a").expect("a");
    // A block mapping starts where its first key does.
    assert_eq!(a.line, Some(4));
    assert_eq!(a.get("rows").and_then(|n| n.scalar()), Some("3"));
    let data = a.get("data").and_then(|d| d.seq()).expect("data");
    assert_eq!(data[1].scalar(), Some("2e+002"));
    assert_eq!(data[1].line, Some(5));
    let b = doc.root.get("b").and_then(|b| b.seq()).expect("b");
    assert_eq!(b[0].scalar(), Some("x"));
    assert_eq!(b[1].scalar(), Some(""), "null is empty text");
    // No tags, a standard header.
    let doc = tree::from_yaml("%YAML 1.2\n---\nk: 1\n", &cx()).expect("yaml 1.2");
    assert!(!doc.opencv_tags);
    assert_eq!(doc.root.get("k").and_then(|n| n.scalar()), Some("1"));
    // Aliases expand.
    let doc = tree::from_yaml("a: &x [1, 2]\nb: *x\n", &cx()).expect("alias");
    assert_eq!(
        doc.root.get("a").map(|n| &n.val),
        doc.root.get("b").map(|n| &n.val)
    );
    assert_eq!(
        doc.root.get("b").and_then(|n| n.seq()).map(<[_]>::len),
        Some(2)
    );
}

#[test]
fn yaml_tree_refuses_duplicates_complex_keys_and_depth() {
    let e = tree::from_yaml("a: 1\nb: 2\na: 3\n", &cx())
        .expect_err("dup")
        .to_string();
    assert!(e.contains("the key \"a\" appears twice"), "{e}");
    let e = tree::from_yaml("? [1, 2]\n: 3\n", &cx())
        .expect_err("complex")
        .to_string();
    assert!(e.contains("mapping key that is a list"), "{e}");
    let deep = format!("a: {}1{}", "[".repeat(33), "]".repeat(33));
    let e = tree::from_yaml(&deep, &cx()).expect_err("deep").to_string();
    assert!(e.contains("nested more than 32 deep"), "{e}");
    let ok = format!("a: {}1{}", "[".repeat(31), "]".repeat(31));
    assert!(tree::from_yaml(&ok, &cx()).is_ok());
    let e = tree::from_yaml("a: [1,\n", &cx())
        .expect_err("syntax")
        .to_string();
    assert!(e.starts_with("t:") && e.contains("not valid YAML"), "{e}");
}

#[test]
fn xml_tree_mappings_sequences_entities() {
    let t = "<?xml version=\"1.0\"?>\n<!-- c -->\n<opencv_storage>\n<a type_id='opencv-matrix'><rows>1</rows><data>\n 1. 2.</data></a>\n<s><_>x &amp; y</_><_>&#65;&#x42;</_></s>\n<e/>\n<c><![CDATA[<raw>]]></c>\n</opencv_storage>\n";
    let root = xml::parse(t, &cx()).expect("xml");
    let a = root.get("a").expect("a");
    assert_eq!(a.line, Some(4));
    assert_eq!(a.get("data").and_then(|n| n.scalar()), Some("1. 2."));
    let s = root.get("s").and_then(|n| n.seq()).expect("seq");
    assert_eq!(s[0].scalar(), Some("x & y"));
    assert_eq!(s[1].scalar(), Some("AB"));
    assert_eq!(root.get("e").and_then(|n| n.scalar()), Some(""));
    assert_eq!(root.get("c").and_then(|n| n.scalar()), Some("<raw>"));
    assert!(matches!(
        xml::parse("<opencv_storage/>", &cx()).map(|n| n.val),
        Ok(Val::Map(m)) if m.is_empty()
    ));
    for (bad, what) in [
        ("<other></other>", "expected <opencv_storage>"),
        (
            "<opencv_storage><a>1</b></opencv_storage>",
            "</b> closes <a>",
        ),
        ("<opencv_storage><a>1", "never closed"),
        (
            "<opencv_storage><a>&bogus;</a></opencv_storage>",
            "unknown entity",
        ),
        (
            "<opencv_storage><a>1<b/></a></opencv_storage>",
            "mixes text and elements",
        ),
        (
            "<opencv_storage><a/><a/></opencv_storage>",
            "<a> appears twice",
        ),
        ("<opencv_storage></opencv_storage>x", "text after"),
        (
            "<opencv_storage x=1></opencv_storage>",
            "unquoted attribute",
        ),
    ] {
        let e = xml::parse(bad, &cx()).expect_err(bad).to_string();
        assert!(e.contains(what), "{bad}: {e}");
    }
}

#[test]
fn json_tree_numbers_round_trip() {
    let root =
        tree::from_json("{\"a\": [286.60144163375528, 7, -0.0, 1e-300]}", &cx()).expect("json");
    let a = root.get("a").and_then(|n| n.seq()).expect("a");
    let vals: Vec<f64> = a
        .iter()
        .map(|n| parse_number(n.scalar().unwrap_or("")).unwrap_or(f64::NAN))
        .collect();
    assert_eq!(
        vals[0],
        "286.60144163375528".parse::<f64>().unwrap_or_default()
    );
    assert_eq!(vals[1], 7.0);
    assert_eq!(vals[3], 1e-300);
    let e = tree::from_json("{\"a\": \n 1,}", &cx())
        .expect_err("bad")
        .to_string();
    assert!(e.starts_with("t:2: not valid JSON"), "{e}");
}

/// serde_json's `float_roundtrip` (Cargo.toml): every decimal parses as `str::parse` does,
/// also the hard cases of the default fast path (17+ significant digits, long mantissas).
#[test]
fn json_floats_match_str_parse() {
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    for _ in 0..20_000 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let v = f64::from_bits(x >> 2); // finite, positive
        if !v.is_finite() {
            continue;
        }
        for s in [
            format!("{v:e}"),
            format!("{:.25e}", v),
            format!("{}", (x % 1_000_000_007) as f64 / 997.0),
        ] {
            let root = tree::from_json(&format!("[{s}]"), &cx()).expect("json");
            let got = root
                .seq()
                .and_then(|a| a[0].scalar())
                .and_then(parse_number);
            assert_eq!(got, s.parse::<f64>().ok(), "{s}");
        }
    }
}

#[test]
fn detection_helpers() {
    assert!(looks_yaml("camera_matrix: !!opencv-matrix"));
    assert!(looks_yaml("cam0:"));
    assert!(looks_yaml("\"image_width\": 3"));
    assert!(!looks_yaml(
        "1 SIMPLE_RADIAL 4240 2830 6876.88 2120 1415 0.206773"
    ));
    assert!(!looks_yaml("5 -2.0e+02 0.0 1.0e-03"));
    assert!(!looks_yaml("%YAML:1.0"));
    assert!(colmap::looks_like(
        "1 SIMPLE_RADIAL 4240 2830 6876.88 2120 1415 0.206773"
    ));
    assert!(!colmap::looks_like("5 -2.0e+02 0.0 1.0e-03"));
    assert!(looks_ocam("5 -2.0e+02 0.0 1.0e-03"));
    assert!(!looks_ocam("hello world"));
    assert_eq!(first_data_line("# c\n\n---\n  x: 1\n"), "x: 1");
}

#[test]
fn parse_str_limits_size_and_strips_bom() {
    let big = "#".repeat(MAX_FILE_BYTES as usize + 1);
    let e = parse_str(&big, "big", &Select::default())
        .expect_err("big")
        .to_string();
    assert!(e.contains("too large"), "{e}");
    let t = "\u{feff}1 PINHOLE 4 3 2 2 2.5 2\n";
    assert!(matches!(
        parse_str(t, "bom", &Select::default()),
        Ok(LensParams::Radtan(r)) if r.cx == 2.0 && r.cy == 1.5 && r.width == 4
    ));
    // Messages are one line, cut when long.
    let e = cx()
        .err(None, format!("a\nb {}", "x ".repeat(1000)))
        .to_string();
    assert!(
        !e.contains('\n') && e.len() < 420 && e.ends_with("..."),
        "{e}"
    );
}
