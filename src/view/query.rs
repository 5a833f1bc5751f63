//! `key=value` pairs (a URL query, Python keyword arguments) into the library's own types:
//! [`ViewSpec`] and [`SampleOptions`] under the CLI's names without the leading `--`
//! (`view=cylindrical`, `hfov=150`, `size=1280x480`), with the library's messages. The service
//! (`omniwarp-serve`) and the Python package (`omniwarp-py`) both parse through here, so they
//! accept and refuse the same things.
//!
//! ```
//! use omniwarp::view::query;
//! let pairs = vec![("view".to_string(), "cylindrical".to_string()), ("hfov".into(), "150".into())];
//! let spec = query::view_spec(&pairs)?;
//! assert_eq!(spec.hfov, Some(150.0));
//! let bad = vec![("sf".to_string(), "-1".to_string())];
//! assert!(query::view_spec(&bad).unwrap_err().starts_with("sf -1"));
//! # Ok::<(), String>(())
//! ```

use serde::de::DeserializeOwned;

use crate::image::SampleOptions;
use crate::view::ViewSpec;

/// Keys that choose the view.
pub const VIEW_KEYS: [&str; 19] = [
    "view",
    "sf",
    "hfov",
    "vfov",
    "focal",
    "k",
    "fit",
    "balance",
    "yaw",
    "pitch",
    "roll",
    "rotvec",
    "lon",
    "lat",
    "rmin",
    "rmax",
    "size",
    "method",
    "view_camera",
];

/// Keys of the sampling options (`max_footprint`: `interp=area`'s bound, as the CLI's
/// `--max-footprint`).
pub const SAMPLE_KEYS: [&str; 4] = ["interp", "border", "fill", "max_footprint"];

/// The pairs whose keys are in `keys`.
pub fn only(pairs: &[(String, String)], keys: &[&str]) -> Vec<(String, String)> {
    pairs
        .iter()
        .filter(|(k, _)| keys.contains(&k.as_str()))
        .cloned()
        .collect()
}

/// Deserializes `T` from `pairs` (as a query string, by `serde_urlencoded`, as axum's
/// `Query` does). serde's messages do not say which parameter was wrong: on an error each pair
/// is tried alone, and the message names the first that fails by itself.
pub fn parse<T: DeserializeOwned>(pairs: &[(String, String)]) -> Result<T, String> {
    let from = |p: &[(String, String)]| -> Result<T, String> {
        let text = serde_urlencoded::to_string(p).map_err(|e| e.to_string())?;
        serde_urlencoded::from_str(&text).map_err(|e| e.to_string())
    };
    from(pairs).map_err(|all| {
        pairs
            .iter()
            .find_map(|(k, v)| {
                from(std::slice::from_ref(&(k.clone(), v.clone())))
                    .err()
                    .map(|e| format!("invalid value {v:?} for {k}: {e}"))
            })
            .unwrap_or(all)
    })
}

/// The library's messages name the CLI's flags (`--sf`): as keys they are `sf`.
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

/// The [`ViewSpec`] of the pairs with keys in [`VIEW_KEYS`] (others are ignored: the caller
/// refuses unknown keys), checked by [`ViewSpec::validate`] so that a bad value is refused
/// before a camera is read. The message names keys, not flags.
pub fn view_spec(pairs: &[(String, String)]) -> Result<ViewSpec, String> {
    let spec: ViewSpec = parse(&only(pairs, &VIEW_KEYS)).map_err(|e| query_names(&e))?;
    spec.validate()
        .map_err(|e| query_names(&crate::error::clip(&e.to_string())))?;
    Ok(spec)
}

/// The [`SampleOptions`] of the pairs with keys in [`SAMPLE_KEYS`] (others are ignored).
pub fn sample_options(pairs: &[(String, String)]) -> Result<SampleOptions, String> {
    parse(&only(pairs, &SAMPLE_KEYS)).map_err(|e| query_names(&e))
}
