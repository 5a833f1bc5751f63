//! The omniwarp undistortion service: an HTTP API over the library, as a library.
//!
//! Cameras are OCamCalib calibration files in one directory (one `ID.txt` per camera, read
//! again on every request), the service's only state, so replicas that share it behind a load
//! balancer agree without talking to each other. Images come in, undistorted images or remap
//! LUTs go out. Backend work goes through a bounded queue to a fixed set of worker threads;
//! LUTs are cached (LRU, bounded in bytes).
//!
//! Routes: `GET /healthz`, `/readyz`, `/metrics` (Prometheus), `/openapi.json`, `/v1/cameras`;
//! `GET|PUT|DELETE /v1/cameras/{id}`; `POST /v1/cameras/{id}/undistort` and
//! `/v1/cameras/{id}/lut`, with the view and sampling options of `omniwarp undistort` as query
//! parameters (`?view=cylindrical&hfov=150`). Errors are JSON `{"error": "..."}`.
//!
//! Three ways in, from the most to the least managed:
//! - [`run`]: what `omniwarp serve` does (bind, print `listening on http://ADDR`, serve until
//!   SIGTERM or Ctrl-C, drain, stop the workers);
//! - [`Service`]: the state, its [`Router`](Service::router) and its hardened HTTP/1 accept
//!   loop ([`Service::serve`]: header timeout, keep-alive limit, connection limit, drain);
//! - [`router`]: just the `axum::Router`, to nest in an application of one's own (which then
//!   brings its own server and connection limits).
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use axum::Router;
//!
//! let dir = std::env::temp_dir().join("omniwarp-serve-doc-example");
//! let undistortion = omniwarp_serve::router(omniwarp_serve::Config {
//!     calib_dir: dir,
//!     engine: omniwarp::Engine::Native,
//!     workers: 1,
//!     ..Default::default()
//! })?;
//! // Mounted under /fisheye, beside the application's own routes.
//! let app: Router = Router::new()
//!     .route("/", axum::routing::get(|| async { "my app" }))
//!     .nest("/fisheye", undistortion);
//! # drop(app);
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]

mod auth;
mod cache;
mod conn;
mod metrics;
mod openapi;
mod query;
pub mod queue;
mod routes;
mod store;

use std::future::Future;
use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use omniwarp::Engine;

pub use auth::{Access, AccessTokens, TokenError};
pub use queue::WorkQueue;
/// A log level, as [`init_logging`] takes it (`error`, `warn`, `info`, `debug`, `trace`).
pub use tracing::Level;

/// What can stop the service from starting.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The calibration directory cannot be used (not a directory, cannot be created or read).
    #[error("{0}")]
    CalibDir(String),
    /// A setting of [`Config`] is out of its range.
    #[error("invalid service setting: {0}")]
    Config(String),
    /// An operating-system resource (a socket, a thread, the runtime) could not be had.
    #[error("{what}")]
    Io {
        /// What was being done (`cannot listen on 127.0.0.1:8080`).
        what: String,
        /// Why it failed.
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> Error {
        let what = what.into();
        move |source| Error::Io { what, source }
    }
}

/// The service's settings. `Config::default()` is `omniwarp serve`'s defaults, with the native
/// CPU engine.
#[derive(Debug, Clone)]
pub struct Config {
    /// The calibration directory: one `ID.txt` (calib_results.txt format) per camera; created
    /// if missing.
    pub calib_dir: PathBuf,
    /// Where the work runs.
    pub engine: Engine,
    /// Worker threads running engine jobs (decode, LUT, remap, encode), at least 1.
    pub workers: usize,
    /// Requests that may wait for a worker (uploading or queued) beside the running ones;
    /// beyond that a request gets 503 with Retry-After, before its body is read.
    pub queue: usize,
    /// Largest request body in bytes (413 beyond).
    pub max_body_bytes: usize,
    /// Largest input image in pixels, read from the header before decoding (413 beyond).
    pub max_pixels: u64,
    /// Largest output (width x height of the view), checked before any work or upload (400
    /// beyond); at least 1.
    pub max_output_pixels: u64,
    /// A request's head must arrive within this of the connection opening or of the previous
    /// answer; else the connection is closed ([`Service::serve`] only).
    pub header_timeout: Duration,
    /// A keep-alive connection with no request for this long after an answer is closed
    /// ([`Service::serve`] only).
    pub keep_alive: Duration,
    /// Open connections at most; a new one over the limit closes the longest-idle one, or
    /// gets 503 when every one is busy ([`Service::serve`] only).
    pub max_connections: usize,
    /// After the stop signal, how long the listener keeps accepting (with /readyz at 503)
    /// before it closes ([`Service::serve`] only).
    pub drain: Duration,
    /// Time limit of a whole request, body upload included (504 beyond).
    pub timeout: Duration,
    /// Bytes of LUTs the cache keeps (0: no cache).
    pub cache_bytes: usize,
    /// The bearer tokens every `/v1/` route requires (`None`: open to anyone who can reach
    /// it). `/healthz`, `/readyz`, `/metrics` and `/openapi.json` stay open.
    pub auth: Option<AccessTokens>,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            calib_dir: PathBuf::from("cameras"),
            engine: Engine::Native,
            workers: 2,
            queue: 16,
            max_body_bytes: 32 << 20,
            max_pixels: 40_000_000,
            max_output_pixels: 40_000_000,
            header_timeout: Duration::from_millis(10_000),
            keep_alive: Duration::from_millis(5_000),
            max_connections: 1024,
            drain: Duration::from_millis(1_000),
            timeout: Duration::from_millis(30_000),
            cache_bytes: 512 << 20,
            auth: None,
        }
    }
}

impl Config {
    /// Checks the settings that have a range (the CLI's flags enforce the same ones).
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |m: &str| Err(Error::Config(m.to_string()));
        if !(1..=256).contains(&self.workers) {
            return bad("workers must be in 1..=256");
        }
        if self.max_output_pixels == 0 {
            return bad("max_output_pixels must be at least 1");
        }
        if !(1..=1_000_000).contains(&self.max_connections) {
            return bad("max_connections must be in 1..=1000000");
        }
        for (d, name) in [
            (self.header_timeout, "header_timeout"),
            (self.keep_alive, "keep_alive"),
            (self.timeout, "timeout"),
        ] {
            if d < Duration::from_millis(1) {
                return Err(Error::Config(format!("{name} must be at least 1 ms")));
            }
        }
        Ok(())
    }
}

/// The limits a request is held to.
#[derive(Debug, Clone, Copy)]
struct Limits {
    /// Largest body.
    max_body_bytes: usize,
    /// Largest input image.
    max_pixels: u64,
    /// Largest output image or LUT, in pixels.
    max_output_pixels: u64,
    /// Whole-request time limit.
    timeout: Duration,
}

/// What every handler shares.
struct AppState {
    store: store::Store,
    cache: cache::LutCache,
    queue: queue::WorkQueue,
    metrics: metrics::Metrics,
    backend: Arc<Engine>,
    backend_name: String,
    limits: Limits,
    workers: usize,
    draining: AtomicBool,
    conns: Arc<conn::Registry>,
    /// PUT bodies being read or stored at once (the others wait, within the time limit).
    puts: tokio::sync::Semaphore,
    /// The tokens `/v1/` requires, when any.
    auth: Option<AccessTokens>,
}

/// PUT bodies (at most 1 MiB each) held at once.
const MAX_PUTS: usize = 16;

impl std::fmt::Debug for AppState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AppState")
            .field("dir", &self.store.dir())
            .field("backend", &self.backend_name)
            .field("limits", &self.limits)
            .finish()
    }
}

/// A running service: the camera store, the LUT cache, the work queue and its worker threads,
/// the metrics. Cheap to clone (one shared state); the workers stop at [`Service::shutdown`],
/// or when the last clone and the last router are dropped.
#[derive(Debug, Clone)]
pub struct Service {
    state: Arc<AppState>,
}

impl Service {
    /// Opens the calibration directory (creating it if missing; removing temporaries a crash
    /// left), logs the cameras it holds, and starts the worker threads.
    pub fn new(config: Config) -> Result<Service, Error> {
        config.validate()?;
        let store = store::Store::open(&config.calib_dir)?;
        let stale = store.remove_stale_tmp(store::STALE_TMP);
        if stale > 0 {
            tracing::info!(
                "{}: removed {stale} stale temporary file(s) left by a crash",
                config.calib_dir.display()
            );
        }
        let ids = store.ids().map_err(|e| Error::CalibDir(format!("{e:?}")))?;
        let mut valid = 0;
        for id in &ids {
            match store.get(id) {
                Ok(_) => valid += 1,
                Err(e) => tracing::warn!("camera {id}: skipped until fixed: {e:?}"),
            }
        }
        tracing::info!(
            "{}: {valid} camera(s) loaded, {} invalid",
            config.calib_dir.display(),
            ids.len() - valid
        );
        let backend_name = config.engine.name();
        tracing::info!("backend: {backend_name}");
        if let Some(t) = &config.auth {
            let (w, r) = t.counts();
            tracing::info!("access control: {w} write token(s), {r} read token(s) for /v1/");
        }
        let queue = queue::WorkQueue::new(config.workers, config.queue)
            .map_err(Error::io("starting the worker threads"))?;
        let ms = |d: Duration| u64::try_from(d.as_millis()).unwrap_or(u64::MAX);
        Ok(Service {
            state: Arc::new(AppState {
                store,
                cache: cache::LutCache::new(config.cache_bytes),
                queue,
                metrics: metrics::Metrics::default(),
                backend: Arc::new(config.engine),
                backend_name,
                limits: Limits {
                    max_body_bytes: config.max_body_bytes,
                    max_pixels: config.max_pixels,
                    max_output_pixels: config.max_output_pixels,
                    timeout: config.timeout,
                },
                workers: config.workers,
                draining: AtomicBool::new(false),
                puts: tokio::sync::Semaphore::new(MAX_PUTS),
                auth: config.auth.clone(),
                conns: Arc::new(conn::Registry::new(conn::ConnConfig {
                    header_timeout: config.header_timeout,
                    keep_alive: config.keep_alive,
                    max_connections: config.max_connections,
                    drain: config.drain,
                    // A request in flight ends within its time limit; its answer then has a
                    // header timeout's worth of time to be written.
                    finish: Duration::from_millis(
                        ms(config.timeout).saturating_add(ms(config.header_timeout)),
                    ),
                })),
            }),
        })
    }

    /// The routes over this service's state (see the crate's docs for the list).
    pub fn router(&self) -> Router {
        routes::router(self.state.clone())
    }

    /// The queue in front of the workers: every `/undistort` and `/lut` request takes one of
    /// its slots before its body is read, and runs as one of its jobs. Work submitted here
    /// shares the workers (and the 503 limits) with the requests.
    pub fn queue(&self) -> &WorkQueue {
        &self.state.queue
    }

    /// The engine the work runs on, as `/readyz` and `/metrics` name it.
    pub fn engine_name(&self) -> &str {
        &self.state.backend_name
    }

    /// Reads the token files again (what SIGHUP does in `omniwarp serve`): on success the new
    /// tokens are in force at once and the old ones are refused; on an error the old ones
    /// stay and the error says what was wrong. Returns the numbers of write and read tokens;
    /// `Ok(None)` when the service has no access control.
    pub fn reload_tokens(&self) -> Result<Option<(usize, usize)>, TokenError> {
        match &self.state.auth {
            Some(a) => a.reload().map(Some),
            None => Ok(None),
        }
    }

    /// Starts the shutdown: `/readyz` answers 503 from now on and every answer carries
    /// `Connection: close` (clients reconnect, to another replica).
    pub fn start_draining(&self) {
        self.state.draining.store(true, Ordering::SeqCst);
    }

    /// Serves the router on `listener` with the connection limits of the [`Config`] until
    /// `stop` resolves, then drains: /readyz says 503 while the listener still accepts for
    /// [`Config::drain`], then it closes, idle connections close, the requests in flight are
    /// answered. `second` resolving ends the drain at once (a second signal). Returns when
    /// every connection is closed; the workers keep running until [`Service::shutdown`].
    pub async fn serve(
        &self,
        listener: tokio::net::TcpListener,
        stop: impl Future<Output = ()>,
        second: impl Future<Output = ()>,
    ) {
        let app = self.router();
        let state = self.state.clone();
        let first = async move {
            stop.await;
            state.draining.store(true, Ordering::SeqCst);
            tracing::info!("shutting down: finishing the requests in flight");
        };
        conn::serve(listener, app, self.state.conns.clone(), first, second).await;
        tracing::info!("stopped: every request in flight was answered");
    }

    /// Stops taking work, lets the workers finish the jobs queued (skipping abandoned ones)
    /// and waits for them. Blocks: from async code, call it on a blocking thread.
    pub fn shutdown(&self) {
        self.state.queue.shutdown();
    }
}

/// The service's routes for `config`, to serve or to nest in another axum application (see
/// the crate's example). Starts the worker threads; they stop when the router (every clone)
/// is dropped. Connection limits (header timeout, keep-alive, connection count, drain) are the
/// server's business: [`Service::serve`] has them, a plain `axum::serve` does not.
pub fn router(config: Config) -> Result<Router, Error> {
    Ok(Service::new(config)?.router())
}

/// Serves `config` on `listener` (see [`Service::serve`]) until `shutdown` resolves, drains,
/// and stops the workers.
pub async fn serve(
    listener: tokio::net::TcpListener,
    config: Config,
    shutdown: impl Future<Output = ()>,
) -> Result<(), Error> {
    let service = Service::new(config)?;
    service
        .serve(listener, shutdown, std::future::pending())
        .await;
    let s = service.clone();
    tokio::task::spawn_blocking(move || s.shutdown())
        .await
        .map_err(|e| Error::Io {
            what: "stopping the workers".into(),
            source: std::io::Error::other(e.to_string()),
        })
}

/// How log lines are written: [`LogFormat::Text`] (one plain line per event) or
/// [`LogFormat::Json`] (one JSON object per line, for log shippers).
///
/// ```
/// use omniwarp_serve::LogFormat;
/// for (name, format) in LogFormat::NAMES.iter().zip(LogFormat::ALL) {
///     assert_eq!(name.parse::<LogFormat>(), Ok(format));
/// }
/// assert_eq!("json".parse::<LogFormat>(), Ok(LogFormat::Json));
/// let e = "xml".parse::<LogFormat>().unwrap_err();
/// assert_eq!(e, r#"log format "xml": expected text or json"#);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogFormat {
    /// `2026-01-01T00:00:00Z  INFO request{id=... method=PUT path=/v1/cameras/a}: camera a created`.
    #[default]
    Text,
    /// `{"timestamp":...,"level":"INFO","fields":{"message":...},"span":{"id":...},...}`.
    Json,
}

impl LogFormat {
    /// Every format, in the order of [`LogFormat::NAMES`].
    pub const ALL: [LogFormat; 2] = [LogFormat::Text, LogFormat::Json];
    /// The names `from_str` takes (and `omniwarp serve --log-format` lists).
    pub const NAMES: [&'static str; 2] = ["text", "json"];
}

impl std::str::FromStr for LogFormat {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let i = Self::NAMES
            .iter()
            .position(|&n| n == s)
            .ok_or_else(|| format!("log format {s:?}: expected {}", Self::NAMES.join(" or ")))?;
        Ok(Self::ALL[i])
    }
}

/// Logs to stderr at `level` and above, one plain line per event (no colours, no module
/// names), as `omniwarp serve` does. Call once, before [`Service::new`].
pub fn init_logging(level: Level) {
    init_logging_as(level, LogFormat::Text);
}

/// [`init_logging`] in `format`. A request's lines carry its span: `request{id=...
/// method=... path=...}` (the id is the `x-request-id` the answer carries). Call once.
pub fn init_logging_as(level: Level, format: LogFormat) {
    let b = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_max_level(level)
        .with_target(false)
        .with_ansi(false);
    match format {
        LogFormat::Text => b.init(),
        LogFormat::Json => b
            .json()
            .with_current_span(true)
            .with_span_list(false)
            .init(),
    }
}

/// `omniwarp serve`: starts the service, listens on `addr` (port 0: any free one), prints
/// `listening on http://ADDR` (the bound address) as the first line on stdout, and serves until
/// SIGTERM or Ctrl-C; then drains (see [`Service::serve`]; a second signal ends the drain at
/// once) and stops the workers. Blocks; makes its own async runtime.
pub fn run(addr: SocketAddr, config: Config) -> Result<(), Error> {
    if config.auth.is_none() && !addr.ip().is_loopback() {
        tracing::warn!(
            "listening on {addr}, not a loopback address, without access control: anyone who \
             can reach it may replace or delete every camera (--auth-token-file)"
        );
    }
    let service = Service::new(config)?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("omniwarp-http")
        .build()
        .map_err(Error::io("starting the async runtime"))?;
    let result = rt.block_on(run_until_signalled(addr, &service));
    // Every request has been answered; the queue is empty or holds only abandoned jobs.
    service.shutdown();
    result
}

async fn run_until_signalled(addr: SocketAddr, service: &Service) -> Result<(), Error> {
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .map_err(Error::io(format!("cannot listen on {addr}")))?;
    let bound = listener
        .local_addr()
        .map_err(Error::io("reading the bound address"))?;
    let signals = Signals::install();
    // SIGHUP reloads the tokens; handled before the `listening` line, like the stop signals.
    #[cfg(unix)]
    if service.state.auth.is_some() {
        use tokio::signal::unix::{signal, SignalKind};
        let mut hup = signal(SignalKind::hangup()).map_err(Error::io("handling SIGHUP"))?;
        let s = service.clone();
        tokio::spawn(async move {
            while hup.recv().await.is_some() {
                reload_on_signal(&s);
            }
        });
    }
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "listening on http://{bound}")
            .and_then(|()| out.flush())
            .map_err(Error::io("writing to stdout"))?;
    }
    tracing::info!("listening on http://{bound}");
    let (count_tx, count_rx) = tokio::sync::watch::channel(0u32);
    tokio::spawn(count_signals(signals, count_tx));
    let first = {
        let mut rx = count_rx.clone();
        async move {
            let _ = rx.wait_for(|&n| n >= 1).await;
        }
    };
    let second = {
        let mut rx = count_rx;
        async move {
            let _ = rx.wait_for(|&n| n >= 2).await;
        }
    };
    service.serve(listener, first, second).await;
    Ok(())
}

/// SIGHUP: the token files read again; on an error the old tokens stay (and a warning says
/// why).
fn reload_on_signal(service: &Service) {
    match service.reload_tokens() {
        Ok(Some((w, r))) => {
            tracing::info!("SIGHUP: tokens reloaded: {w} write token(s), {r} read token(s)")
        }
        Ok(None) => {}
        Err(e) => tracing::warn!("SIGHUP: tokens not reloaded, the old ones stay: {e}"),
    }
}

/// The signals that stop the service: SIGTERM and SIGINT (Ctrl-C). Made before the
/// `listening` line is printed, so that a signal sent as soon as it is read is handled (not
/// the default action, which would kill the process mid-drain).
struct Signals {
    #[cfg(unix)]
    term: Option<tokio::signal::unix::Signal>,
    #[cfg(unix)]
    int: Option<tokio::signal::unix::Signal>,
}

impl Signals {
    fn install() -> Self {
        #[cfg(unix)]
        {
            use tokio::signal::unix::{signal, SignalKind};
            Signals {
                term: signal(SignalKind::terminate()).ok(),
                int: signal(SignalKind::interrupt()).ok(),
            }
        }
        #[cfg(not(unix))]
        Signals {}
    }
}

#[cfg(unix)]
async fn recv_opt(s: &mut Option<tokio::signal::unix::Signal>) {
    match s.as_mut() {
        Some(s) => {
            s.recv().await;
        }
        None => std::future::pending::<()>().await,
    }
}

/// Counts SIGTERM and Ctrl-C: the first starts the shutdown (from then /readyz says 503), a
/// second ends the drain at once.
async fn count_signals(mut signals: Signals, tx: tokio::sync::watch::Sender<u32>) {
    loop {
        #[cfg(unix)]
        tokio::select! {
            () = recv_opt(&mut signals.term) => {},
            () = recv_opt(&mut signals.int) => {},
        }
        #[cfg(not(unix))]
        {
            let _ = &mut signals;
            if tokio::signal::ctrl_c().await.is_err() {
                std::future::pending::<()>().await;
            }
        }
        tx.send_modify(|n| *n += 1);
    }
}
