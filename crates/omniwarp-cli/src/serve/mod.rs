//! `omniwarp serve`: the undistortion service, an HTTP API over the library.
//!
//! The calibration directory is the only state (one `ID.txt` per camera, read again on every
//! request), so replicas that share it behind a load balancer agree without talking to each
//! other. Backend work goes through a bounded queue to a fixed set of worker threads; LUTs are
//! cached (LRU, bounded in bytes).

mod cache;
mod conn;
mod metrics;
mod openapi;
mod query;
mod queue;
mod routes;
mod store;

use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use clap::Args;

use crate::{open_backend, BackendArg};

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
    /// Where the work runs.
    #[arg(long, value_enum, default_value_t)]
    backend: BackendArg,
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
    log_level: tracing::Level,
    /// Test hook: every job sleeps this long before it runs (makes overload and shutdown
    /// tests deterministic).
    #[arg(long, default_value_t = 0, hide = true)]
    test_job_delay_ms: u64,
}

/// The limits a request is held to.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Largest body.
    pub max_body_bytes: usize,
    /// Largest input image.
    pub max_pixels: u64,
    /// Largest output image or LUT, in pixels.
    pub max_output_pixels: u64,
    /// Whole-request time limit.
    pub timeout: Duration,
}

/// What every handler shares.
pub struct AppState {
    store: store::Store,
    cache: cache::LutCache,
    queue: queue::WorkQueue,
    metrics: metrics::Metrics,
    backend: Arc<omniwarp::Engine>,
    backend_name: String,
    limits: Limits,
    workers: usize,
    draining: AtomicBool,
    conns: Arc<conn::Registry>,
    /// PUT bodies being read or stored at once (the others wait, within the time limit).
    puts: tokio::sync::Semaphore,
}

/// PUT bodies (at most 1 MiB each) held at once.
pub const MAX_PUTS: usize = 16;

impl std::fmt::Debug for AppState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AppState")
            .field("dir", &self.store.dir())
            .field("backend", &self.backend_name)
            .field("limits", &self.limits)
            .finish()
    }
}

/// Runs the service until SIGTERM or Ctrl-C.
pub fn run(a: ServeArgs) -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_max_level(a.log_level)
        .with_target(false)
        .with_ansi(false)
        .init();
    let store = store::Store::open(&a.calib_dir)?;
    let stale = store.remove_stale_tmp(store::STALE_TMP);
    if stale > 0 {
        tracing::info!(
            "{}: removed {stale} stale temporary file(s) left by a crash",
            a.calib_dir.display()
        );
    }
    let ids = store.ids().map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let mut valid = 0;
    for id in &ids {
        match store.get(id) {
            Ok(_) => valid += 1,
            Err(e) => tracing::warn!("camera {id}: skipped until fixed: {e:?}"),
        }
    }
    tracing::info!(
        "{}: {valid} camera(s) loaded, {} invalid",
        a.calib_dir.display(),
        ids.len() - valid
    );
    let opened = open_backend(a.backend)?;
    let backend_name = opened.name();
    tracing::info!("backend: {backend_name}");
    let workers = usize::from(a.workers);
    let queue = queue::WorkQueue::new(workers, a.queue, Duration::from_millis(a.test_job_delay_ms))
        .context("starting the worker threads")?;
    let state = Arc::new(AppState {
        store,
        cache: cache::LutCache::new(a.cache_bytes),
        queue,
        metrics: metrics::Metrics::default(),
        backend: Arc::new(opened),
        backend_name,
        limits: Limits {
            max_body_bytes: a.max_body_bytes,
            max_pixels: a.max_pixels,
            max_output_pixels: a.max_output_pixels,
            timeout: Duration::from_millis(a.timeout_ms),
        },
        workers,
        draining: AtomicBool::new(false),
        puts: tokio::sync::Semaphore::new(MAX_PUTS),
        conns: Arc::new(conn::Registry::new(conn::ConnConfig {
            header_timeout: Duration::from_millis(a.header_timeout_ms),
            keep_alive: Duration::from_millis(a.keep_alive_ms),
            max_connections: a.max_connections as usize,
            drain: Duration::from_millis(a.drain_ms),
            // A request in flight ends within its time limit; its answer then has a header
            // timeout's worth of time to be written.
            finish: Duration::from_millis(a.timeout_ms.saturating_add(a.header_timeout_ms)),
        })),
    });
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("omniwarp-http")
        .build()
        .context("starting the async runtime")?;
    let result = rt.block_on(serve(a.addr, state.clone()));
    // Every request has been answered; the queue is empty or holds only abandoned jobs.
    state.queue.shutdown();
    result
}

async fn serve(addr: SocketAddr, state: Arc<AppState>) -> anyhow::Result<()> {
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .with_context(|| format!("cannot listen on {addr}"))?;
    let bound = listener.local_addr()?;
    let signals = Signals::install();
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "listening on http://{bound}")?;
        out.flush()?;
    }
    tracing::info!("listening on http://{bound}");
    let app = routes::router(state.clone());
    let (count_tx, count_rx) = tokio::sync::watch::channel(0u32);
    tokio::spawn(count_signals(signals, count_tx));
    let first = {
        let state = state.clone();
        let mut rx = count_rx.clone();
        async move {
            let _ = rx.wait_for(|&n| n >= 1).await;
            state
                .draining
                .store(true, std::sync::atomic::Ordering::SeqCst);
            tracing::info!("shutting down: finishing the requests in flight");
        }
    };
    let second = {
        let mut rx = count_rx;
        async move {
            let _ = rx.wait_for(|&n| n >= 2).await;
        }
    };
    conn::serve(listener, app, state.conns.clone(), first, second).await;
    tracing::info!("stopped: every request in flight was answered");
    Ok(())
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
