//! The query string of `/undistort` and `/lut`: the CLI's view and sampling options under the
//! same names without the leading `--` (`?view=cylindrical&hfov=150&size=1280x480`),
//! deserialized by serde into the library's own types ([`ViewSpec`], [`SampleOptions`]), which
//! the CLI's flags also become, so both accept and refuse the same things.

use omniwarp::{SampleOptions, ViewSpec};
use serde::Deserialize;

/// Query keys that choose the view (both routes).
pub use omniwarp::view::query::VIEW_KEYS;

/// Query keys of the sampling options (`/undistort` only).
pub use omniwarp::view::query::SAMPLE_KEYS;

/// Query keys of the response (`/undistort` only).
pub const OUTPUT_KEYS: [&str; 2] = ["format", "allow_truncated"];

/// CLI options that the service refuses: they name files on the server or several outputs.
const REFUSED: [(&str, &str); 4] = [
    ("mask_out", "writes a file on the server"),
    ("view_json", "writes a file on the server"),
    (
        "view_calib",
        "names a file on the server; give view_camera=ID, a stored camera's id",
    ),
    (
        "faces",
        "gives several images; ask once per face with yaw/pitch",
    ),
];

/// The response's image format (`format=`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// Lossless, 8 or 16 bits, gray, RGB or RGBA.
    #[default]
    Png,
    /// 8-bit gray or RGB only.
    #[serde(alias = "jpg")]
    Jpeg,
    /// Lossless, 8 or 16 bits, gray, RGB or RGBA.
    #[serde(alias = "tif")]
    Tiff,
}

impl Format {
    /// The `image` crate's format.
    pub fn image_format(self) -> image::ImageFormat {
        match self {
            Format::Png => image::ImageFormat::Png,
            Format::Jpeg => image::ImageFormat::Jpeg,
            Format::Tiff => image::ImageFormat::Tiff,
        }
    }
}

/// The response's options.
#[derive(Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Output {
    format: Format,
    /// `allow_truncated=true`: decode a truncated or corrupt JPEG anyway, with a warning header.
    allow_truncated: bool,
}

/// The options of an `/undistort` request.
#[derive(Debug)]
pub struct Undistort {
    /// The view.
    pub view: ViewSpec,
    /// Sampling.
    pub sample: SampleOptions,
    /// The response's image format.
    pub format: Format,
    /// Decode a damaged JPEG anyway (`allow_truncated=true`).
    pub allow_truncated: bool,
}

/// The pairs with their keys spelled with `_` (`allow-truncated` is `allow_truncated`), after
/// refusing unknown and repeated keys (a query that says two things is an error) and the CLI
/// options that are not served.
fn checked(
    pairs: &[(String, String)],
    allowed: &[&[&str]],
) -> Result<Vec<(String, String)>, String> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::with_capacity(pairs.len());
    for (k, v) in pairs {
        let key = k.replace('-', "_");
        if let Some((_, why)) = REFUSED.iter().find(|(r, _)| *r == key) {
            return Err(format!("query parameter {k:?} is not served: it {why}"));
        }
        if !allowed.iter().any(|set| set.contains(&key.as_str())) {
            let mut names: Vec<&str> = allowed.iter().flat_map(|s| s.iter().copied()).collect();
            names.sort_unstable();
            return Err(format!(
                "unknown query parameter {k:?} (known: {})",
                names.join(", ")
            ));
        }
        if !seen.insert(key.clone()) {
            return Err(format!("query parameter {k:?} is given more than once"));
        }
        out.push((key, v.clone()));
    }
    Ok(out)
}

/// The library's messages name the CLI's flags (`--sf`): in a query they are `sf`.
pub use omniwarp::view::query::query_names;

use omniwarp::view::query::{only, parse};

fn view(pairs: &[(String, String)]) -> Result<ViewSpec, String> {
    // Checked there (a value out of range, options that do not go together) so that a bad
    // query is a 400 before the camera is read.
    omniwarp::view::query::view_spec(pairs)
}

/// Parses the query of `/undistort`.
pub fn undistort(pairs: &[(String, String)]) -> Result<Undistort, String> {
    let pairs = checked(pairs, &[&VIEW_KEYS, &SAMPLE_KEYS, &OUTPUT_KEYS])?;
    let view = view(&pairs).map_err(|e| query_names(&e))?;
    let sample: SampleOptions = omniwarp::view::query::sample_options(&pairs)?;
    let out: Output = parse(&only(&pairs, &OUTPUT_KEYS))?;
    Ok(Undistort {
        view,
        sample,
        format: out.format,
        allow_truncated: out.allow_truncated,
    })
}

/// Parses the query of `/lut`.
pub fn lut(pairs: &[(String, String)]) -> Result<ViewSpec, String> {
    let pairs = checked(pairs, &[&VIEW_KEYS])?;
    view(&pairs).map_err(|e| query_names(&e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pairs(q: &[(&str, &str)]) -> Vec<(String, String)> {
        q.iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn same_names_as_the_cli() -> Result<(), String> {
        let q = undistort(&pairs(&[
            ("view", "cylindrical"),
            ("hfov", "150"),
            ("size", "64x32"),
            ("interp", "bicubic"),
            ("format", "jpeg"),
            ("yaw", "-10"),
        ]))?;
        if q.format != Format::Jpeg {
            return Err(format!("format {:?}", q.format));
        }
        for (bad, want) in [
            (vec![("sf", "4"), ("sf", "5")], "more than once"),
            (vec![("mask_out", "/etc/x")], "not served"),
            (vec![("faces", "cube")], "not served"),
            (vec![("bogus", "1")], "unknown query parameter"),
            (vec![("interp", "magic")], "invalid value"),
            (vec![("size", "0x10")], "size"),
        ] {
            match undistort(&pairs(&bad)) {
                Err(e) if e.contains(want) && !e.contains("--") => {}
                other => {
                    return Err(format!(
                        "{bad:?}: {other:?}, expected an error with {want:?}"
                    ))
                }
            }
        }
        if lut(&pairs(&[("interp", "nearest")])).is_ok() {
            return Err("lut should refuse sampling options".into());
        }
        Ok(())
    }

    /// Cases of the query-string fuzz in CI (`OMNIWARP_FUZZ_CASES` overrides).
    const FUZZ_CASES: u32 = 10_000;

    fn value() -> impl proptest::strategy::Strategy<Value = String> {
        use proptest::prelude::*;
        prop_oneof![
            Just("nan".to_string()),
            Just("inf".to_string()),
            Just("-inf".to_string()),
            Just("0".to_string()),
            Just("-5".to_string()),
            Just("1e308".to_string()),
            Just("64x48".to_string()),
            Just("65536x65536".to_string()),
            Just("cylindrical".to_string()),
            Just("equirect".to_string()),
            Just("panoramic".to_string()),
            "-?[0-9]{0,4}(\\.[0-9]{0,3})?",
            "[-0-9.,xeE]{0,12}",
            any::<String>().prop_map(|s| s.chars().take(40).collect()),
        ]
    }

    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config {
            cases: std::env::var("OMNIWARP_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(FUZZ_CASES),
            ..Default::default()
        })]

        /// Random queries: parsed or refused with a message, never a panic; a query that
        /// parses gives views the library accepts, or a usage error.
        #[test]
        fn random_queries_never_panic(
            q in proptest::collection::vec(
                (proptest::sample::select(
                    VIEW_KEYS.iter().chain(&SAMPLE_KEYS).chain(&OUTPUT_KEYS).copied()
                        .chain(["allow_truncated", "bogus", "mask_out"]).collect::<Vec<_>>()
                ), value()),
                0..6,
            )
        ) {
            let pairs: Vec<(String, String)> =
                q.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
            let model = omniwarp::Camera::from(omniwarp::assets::sample_model());
            match undistort(&pairs) {
                Ok(u) => {
                    if let Ok(views) = u.view.resolve(&model) {
                        for v in views {
                            proptest::prop_assert!(v.view.validate().is_ok());
                        }
                    }
                }
                Err(e) => proptest::prop_assert!(!e.is_empty()),
            }
            let _ = lut(&pairs);
        }
    }
}
