//! `omniwarp serve`: its flags, turned into an [`omniwarp_serve::Config`]; the service itself
//! is the `omniwarp-serve` crate.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use clap::builder::TypedValueParser as _;
use clap::Args;

use crate::open_backend;
use omniwarp::EngineChoice;

/// Arguments of `omniwarp serve`.
#[derive(Debug, Args)]
#[command(after_help = "\
Routes: GET /healthz, /readyz, /metrics, /openapi.json, /v1/cameras; GET|PUT|DELETE \
/v1/cameras/{id}; POST /v1/cameras/{id}/undistort and /v1/cameras/{id}/lut, with the view \
and sampling options of `omniwarp undistort` as query parameters (?view=cylindrical&hfov=150). \
Errors are JSON {\"error\": \"...\"}. The first line on stdout is `listening on http://ADDR`. \
SIGTERM or Ctrl-C: /readyz answers 503 while the listener still accepts for --drain-ms, then \
it closes, idle connections close, the requests in flight are answered, exit 0 (a second \
signal ends the drain at once).")]
pub struct ServeArgs {
    /// The address to listen on (port 0: any free port; the bound one is printed).
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: SocketAddr,
    /// The calibration directory: one ID.txt (calib_results.txt format) per camera; created
    /// if missing. The service's only state.
    #[arg(long, value_name = "DIR", default_value = "cameras")]
    calib_dir: PathBuf,
    #[arg(long, help = crate::BACKEND_HELP, value_parser = crate::warp::choice::<EngineChoice>(), default_value_t)]
    backend: EngineChoice,
    /// Worker threads running backend jobs (decode, LUT, remap, encode).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u16).range(1..=256))]
    workers: u16,
    /// Requests that may wait for a worker (uploading or queued) beside the running ones;
    /// beyond that a request gets 503 with Retry-After, before its body is read.
    #[arg(long, default_value_t = 16)]
    queue: usize,
    /// Largest request body in bytes (413 beyond).
    #[arg(long, default_value_t = 32 << 20)]
    max_body_bytes: usize,
    /// Largest input image in pixels, read from the header before decoding (413 beyond).
    #[arg(long, default_value_t = 40_000_000)]
    max_pixels: u64,
    /// Largest output (width x height of the view, /undistort and /lut), checked before any
    /// work or upload (400 beyond).
    #[arg(long, default_value_t = 40_000_000, value_parser = clap::value_parser!(u64).range(1..))]
    max_output_pixels: u64,
    /// A request's head must arrive within this many milliseconds of the connection opening
    /// or of the previous answer; else the connection is closed.
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..))]
    header_timeout_ms: u64,
    /// A keep-alive connection with no request for this many milliseconds after an answer is
    /// closed.
    #[arg(long, default_value_t = 5_000, value_parser = clap::value_parser!(u64).range(1..))]
    keep_alive_ms: u64,
    /// Open connections at most; a new one over the limit closes the longest-idle one, or
    /// gets 503 when every one is busy.
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    max_connections: u64,
    /// After SIGTERM, how long the listener keeps accepting (with /readyz at 503) before it
    /// closes, in milliseconds.
    #[arg(long, default_value_t = 1_000)]
    drain_ms: u64,
    /// Time limit of a whole request, body upload included, in milliseconds (504 beyond).
    #[arg(long, default_value_t = 30_000, value_parser = clap::value_parser!(u64).range(1..))]
    timeout_ms: u64,
    /// Bytes of LUTs the cache keeps (0: no cache).
    #[arg(long, default_value_t = 512 << 20)]
    cache_bytes: usize,
    /// Log level on stderr: error, warn, info (start, stop, failures) or debug (every request).
    #[arg(long, default_value = "info")]
    log_level: omniwarp_serve::Level,
    /// Log lines as plain text or as JSON objects, one a line (for log shippers). A request's
    /// lines carry its id (the x-request-id it was sent, or a generated one; the answer
    /// carries it too), method and path.
    #[arg(long, default_value = "text", value_parser = clap::builder::PossibleValuesParser::new(omniwarp_serve::LogFormat::NAMES).try_map(|s| s.parse::<omniwarp_serve::LogFormat>()))]
    log_format: omniwarp_serve::LogFormat,
    /// Bearer tokens (one a line; blank lines and # comments ignored) that every /v1/ route
    /// then requires: `Authorization: Bearer TOKEN` (401 without, 403 for a wrong one).
    /// /healthz, /readyz, /metrics and /openapi.json stay open. Read again on SIGHUP (on an
    /// error the old tokens stay). Without it, anyone who can reach the port may replace or
    /// delete every camera.
    #[arg(long, value_name = "FILE")]
    auth_token_file: Option<PathBuf>,
    /// Read-only tokens (same format): they may list and read cameras and POST /undistort and
    /// /lut; PUT and DELETE need a token of --auth-token-file (else 403). Read again on SIGHUP.
    #[arg(long, value_name = "FILE", requires = "auth_token_file")]
    read_token_file: Option<PathBuf>,
}

/// Runs the service until SIGTERM or Ctrl-C.
pub fn run(a: ServeArgs) -> anyhow::Result<()> {
    omniwarp_serve::init_logging_as(a.log_level, a.log_format);
    let auth = match &a.auth_token_file {
        Some(w) => Some(omniwarp_serve::AccessTokens::from_files(
            w,
            a.read_token_file.clone(),
        )?),
        None => None,
    };
    let engine = open_backend(a.backend)?;
    let config = omniwarp_serve::Config {
        calib_dir: a.calib_dir,
        engine,
        workers: usize::from(a.workers),
        queue: a.queue,
        max_body_bytes: a.max_body_bytes,
        max_pixels: a.max_pixels,
        max_output_pixels: a.max_output_pixels,
        header_timeout: Duration::from_millis(a.header_timeout_ms),
        keep_alive: Duration::from_millis(a.keep_alive_ms),
        max_connections: usize::try_from(a.max_connections).unwrap_or(usize::MAX),
        drain: Duration::from_millis(a.drain_ms),
        timeout: Duration::from_millis(a.timeout_ms),
        cache_bytes: a.cache_bytes,
        auth,
    };
    Ok(omniwarp_serve::run(a.addr, config)?)
}
