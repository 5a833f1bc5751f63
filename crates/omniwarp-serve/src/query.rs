//! The query string of `/undistort` and `/lut`: the CLI's view and sampling options under the
//! same names without the leading `--` (`?view=cylindrical&hfov=150&size=1280x480`), parsed by
//! a copy of the clap definitions the CLI uses ([`crate::options`]), so both accept and refuse
//! the same things.

use clap::Parser;

use crate::options::{FormatArg, SampleArgs, ViewArgs};

/// Query keys that choose the view (both routes).
pub const VIEW_KEYS: [&str; 18] = [
    "view", "sf", "hfov", "vfov", "focal", "k", "fit", "balance", "yaw", "pitch", "roll", "rotvec",
    "lon", "lat", "rmin", "rmax", "size", "method",
];

/// Query keys that only `/undistort` takes.
pub const SAMPLE_KEYS: [&str; 5] = ["interp", "border", "fill", "format", "allow_truncated"];

/// CLI options that the service refuses: they name files on the server or several outputs.
const REFUSED: [(&str, &str); 3] = [
    ("mask_out", "writes a file on the server"),
    ("view_json", "writes a file on the server"),
    (
        "faces",
        "gives several images; ask once per face with yaw/pitch",
    ),
];

#[derive(Debug, Parser)]
#[command(name = "query", no_binary_name = true, disable_help_flag = true)]
struct UndistortQuery {
    #[command(flatten)]
    view: ViewArgs,
    #[command(flatten)]
    sample: SampleArgs,
    #[arg(long, value_enum, default_value_t)]
    format: FormatArg,
    /// `allow_truncated=true`: decode a truncated or corrupt JPEG anyway, with a warning header.
    #[arg(long, value_name = "BOOL", default_value_t = false, action = clap::ArgAction::Set)]
    allow_truncated: bool,
}

#[derive(Debug, Parser)]
#[command(name = "query", no_binary_name = true, disable_help_flag = true)]
struct LutQuery {
    #[command(flatten)]
    view: ViewArgs,
}

/// The options of an `/undistort` request.
#[derive(Debug)]
pub struct Undistort {
    /// The view.
    pub view: ViewArgs,
    /// Sampling.
    pub sample: SampleArgs,
    /// The response's image format.
    pub format: FormatArg,
    /// Decode a damaged JPEG anyway (`allow_truncated=true`).
    pub allow_truncated: bool,
}

/// Turns `key=value` pairs into `--key=value` arguments, refusing unknown and repeated keys
/// (clap would take the last of a repeated one; a query that says two things is an error).
fn to_args(pairs: &[(String, String)], allowed: &[&[&str]]) -> Result<Vec<String>, String> {
    let mut seen = std::collections::HashSet::new();
    let mut args = Vec::with_capacity(pairs.len());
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
        args.push(format!("--{}={v}", key.replace('_', "-")));
    }
    Ok(args)
}

/// clap's message without its `error: ` prefix, usage and tips, and with the CLI's `--name`
/// spelled as the query's `name`.
fn clap_message(e: &clap::Error) -> String {
    let text = e.to_string();
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("Usage:") && !l.starts_with("For more"))
        .filter(|l| !l.starts_with("tip:"));
    let first = lines.next().unwrap_or("invalid query").to_string();
    let mut msg = first.strip_prefix("error: ").unwrap_or(&first).to_string();
    for l in lines {
        msg.push(' ');
        msg.push_str(l);
    }
    query_names(&msg)
}

/// `--sf` -> `sf`, `--rmin/--rmax` -> `rmin/rmax` in messages shared with the CLI.
pub fn query_names(msg: &str) -> String {
    let mut out = String::with_capacity(msg.len());
    let mut rest = msg;
    while let Some(i) = rest.find("--") {
        out.push_str(&rest[..i]);
        let after = &rest[i + 2..];
        if !after.starts_with(|c: char| c.is_ascii_lowercase()) {
            out.push_str("--");
        }
        rest = after;
    }
    out.push_str(rest);
    out
}

/// Parses the query of `/undistort`.
pub fn undistort(pairs: &[(String, String)]) -> Result<Undistort, String> {
    let args = to_args(pairs, &[&VIEW_KEYS, &SAMPLE_KEYS])?;
    let q = UndistortQuery::try_parse_from(args).map_err(|e| clap_message(&e))?;
    // Checked here so that a bad fill is a 400 before any work is queued.
    q.sample
        .options()
        .map_err(|e| query_names(&format!("{e:#}")))?;
    Ok(Undistort {
        view: q.view,
        sample: q.sample,
        format: q.format,
        allow_truncated: q.allow_truncated,
    })
}

/// Parses the query of `/lut`.
pub fn lut(pairs: &[(String, String)]) -> Result<ViewArgs, String> {
    let args = to_args(pairs, &[&VIEW_KEYS])?;
    Ok(LutQuery::try_parse_from(args)
        .map_err(|e| clap_message(&e))?
        .view)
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
        if q.format != FormatArg::Jpeg {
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
                    VIEW_KEYS.iter().chain(&SAMPLE_KEYS).copied()
                        .chain(["allow_truncated", "bogus", "mask_out"]).collect::<Vec<_>>()
                ), value()),
                0..6,
            )
        ) {
            let pairs: Vec<(String, String)> =
                q.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
            let model = omniwarp::assets::sample_model();
            match undistort(&pairs) {
                Ok(u) => {
                    let _ = u.sample.options();
                    if let Ok(views) = u.view.views(&model) {
                        for (_, v) in views {
                            proptest::prop_assert!(v.validate().is_ok());
                        }
                    }
                }
                Err(e) => proptest::prop_assert!(!e.is_empty()),
            }
            let _ = lut(&pairs);
        }
    }
}
