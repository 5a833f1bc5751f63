//! The HTTP/1 connections: the accept loop, per-connection limits and the shutdown drain, run
//! with hyper's connection builder directly (axum::serve exposes none of these).
//!
//! - A request head must arrive within `--header-timeout-ms` of the connection opening, or of
//!   the previous response (hyper's header read timeout): a slow or silent client is closed.
//! - A keep-alive connection idle longer than `--keep-alive-ms` after a response is closed.
//! - At most `--max-connections` are open. A new one over the limit first closes the longest
//!   idle connection (no request in flight and its last answer flushed: between requests, or
//!   still sending its head); when every one is busy it gets a JSON 503 and is closed. When the process runs out of file
//!   descriptors, idle connections are closed the same way before accepting again.
//! - Errors hyper answers itself (400 malformed request or framing, 414, 431) get a JSON body
//!   like every other error (see [`ConnIo`]).
//! - A connection the server closes lingers (write side shut, reads discarded, bounded in time
//!   and bytes) so that a client still sending gets the answer rather than a reset.
//! - Shutdown: after the signal the listener still accepts for `--drain-ms` (/readyz says 503,
//!   answers carry `Connection: close`), then closes; idle connections (a half-sent head
//!   included) are closed at once, busy ones after their answer, and whatever is left after the
//!   request time limit plus the header timeout is dropped.

use std::collections::HashMap;
use std::future::Future;
use std::io;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::{Duration, Instant};

use axum::body::Body;
use axum::Router;
use http_body_util::BodyExt;
use hyper_util::rt::{TokioIo, TokioTimer};
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::Notify;

/// Largest request head (request line and headers) hyper buffers; 431 beyond. Also the most a
/// connection's read buffer holds, so open connections cost at most this each.
pub const MAX_HEAD_BYTES: usize = 96 << 10;

/// How long a connection the server closes keeps reading (and discarding) what the client
/// still sends, so that the answer is read rather than lost to a reset.
const LINGER: Duration = Duration::from_millis(1000);
/// The most bytes discarded while lingering.
const LINGER_BYTES: usize = 4 << 20;
/// Refusals (503 over the connection limit) being written at once; beyond, a connection
/// over the limit is closed without an answer.
const MAX_REFUSING: usize = 64;

/// The connection limits.
#[derive(Debug, Clone, Copy)]
pub struct ConnConfig {
    /// A request head must be complete within this of the connection opening or of the
    /// previous response.
    pub header_timeout: Duration,
    /// A connection with no request in flight for this long after a response is closed.
    pub keep_alive: Duration,
    /// Open connections at most.
    pub max_connections: usize,
    /// After the signal, how long the listener still accepts (with /readyz at 503).
    pub drain: Duration,
    /// After the listener closes, how long busy connections may take to finish.
    pub finish: Duration,
}

/// One open connection, shared by its task, its IO and its requests.
#[derive(Debug)]
struct ConnState {
    /// Requests whose handler runs or whose response body is being written.
    busy: AtomicUsize,
    /// Bytes were written and not yet flushed: hyper calls flush only once its own buffer is
    /// empty, so this is false once the last answer is entirely with the kernel.
    unflushed: AtomicBool,
    /// Responses finished.
    served: AtomicU64,
    /// When it last had nothing in flight (ms since the registry's epoch).
    idle_since_ms: AtomicU64,
    /// The server asked it to close (reaped, or shutdown).
    stop: AtomicBool,
    /// Dropped by the server with nothing in flight (reaped, idle at shutdown, idle
    /// keep-alive): no lingering.
    killed: AtomicBool,
    /// Close even when busy (the shutdown's hard end).
    force: AtomicBool,
    /// Wakes the task: a kill, or the end of a response.
    wake: Notify,
}

impl ConnState {
    fn new(now_ms: u64) -> Self {
        ConnState {
            busy: AtomicUsize::new(0),
            unflushed: AtomicBool::new(false),
            served: AtomicU64::new(0),
            idle_since_ms: AtomicU64::new(now_ms),
            stop: AtomicBool::new(false),
            killed: AtomicBool::new(false),
            force: AtomicBool::new(false),
            wake: Notify::new(),
        }
    }

    /// Nothing in flight: no handler, no answer still being written.
    fn is_idle(&self) -> bool {
        self.busy.load(Ordering::SeqCst) == 0 && !self.unflushed.load(Ordering::SeqCst)
    }

    fn kill(&self) {
        self.stop.store(true, Ordering::SeqCst);
        self.wake.notify_one();
    }
}

/// The open connections, and what `/metrics` reports of them.
#[derive(Debug)]
pub struct Registry {
    conns: Mutex<HashMap<u64, Arc<ConnState>>>,
    next_id: AtomicU64,
    epoch: Instant,
    /// Settings.
    pub config: ConnConfig,
    /// Idle connections closed to make room.
    pub reaped: AtomicU64,
    /// Connections refused with 503 at the limit.
    pub refused: AtomicU64,
    refusing: AtomicUsize,
    /// Idle connections closed because the process ran out of file descriptors.
    reaped_for_files: AtomicU64,
    /// Wakes the shutdown when a connection ends.
    closed: Notify,
}

impl Registry {
    /// An empty registry.
    pub fn new(config: ConnConfig) -> Self {
        Registry {
            conns: Mutex::new(HashMap::new()),
            next_id: AtomicU64::new(0),
            epoch: Instant::now(),
            config,
            reaped: AtomicU64::new(0),
            refused: AtomicU64::new(0),
            refusing: AtomicUsize::new(0),
            reaped_for_files: AtomicU64::new(0),
            closed: Notify::new(),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<u64, Arc<ConnState>>> {
        self.conns.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn now_ms(&self) -> u64 {
        self.epoch.elapsed().as_millis() as u64
    }

    /// Open connections.
    pub fn open(&self) -> usize {
        self.lock().len()
    }

    /// Closes the connection idle the longest (none in flight); whether there was one.
    fn reap_one(&self) -> bool {
        let mut conns = self.lock();
        let victim = conns
            .iter()
            .filter(|(_, c)| c.is_idle())
            .min_by_key(|(_, c)| c.idle_since_ms.load(Ordering::SeqCst))
            .map(|(id, _)| *id);
        match victim.and_then(|id| conns.remove(&id)) {
            Some(c) => {
                c.kill();
                self.reaped.fetch_add(1, Ordering::Relaxed);
                self.closed.notify_waiters();
                true
            }
            None => false,
        }
    }

    fn register(&self) -> (u64, Arc<ConnState>) {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let st = Arc::new(ConnState::new(self.now_ms()));
        self.lock().insert(id, st.clone());
        (id, st)
    }

    fn remove(&self, id: u64) {
        self.lock().remove(&id);
        self.closed.notify_waiters();
    }

    /// Closes the idle connections and asks the busy ones to close after their answer
    /// (`force`: close them too).
    fn close_all(&self, force: bool) {
        for c in self.lock().values() {
            if force {
                c.force.store(true, Ordering::SeqCst);
            }
            c.kill();
        }
    }
}

/// Counts a request on its connection from the handler's start to the end of its response
/// body.
struct BusyGuard {
    st: Arc<ConnState>,
    reg: Arc<Registry>,
}

impl BusyGuard {
    fn new(st: Arc<ConnState>, reg: Arc<Registry>) -> Self {
        st.busy.fetch_add(1, Ordering::SeqCst);
        BusyGuard { st, reg }
    }
}

impl Drop for BusyGuard {
    fn drop(&mut self) {
        self.st
            .idle_since_ms
            .store(self.reg.now_ms(), Ordering::SeqCst);
        self.st.served.fetch_add(1, Ordering::SeqCst);
        self.st.busy.fetch_sub(1, Ordering::SeqCst);
        self.st.wake.notify_one();
    }
}

/// Serves `app` on `listener` until `stop` resolves, then drains as the module says.
/// `draining` is set when `stop` resolves; `second` resolves on a second signal, which ends
/// the drain early.
pub async fn serve(
    listener: TcpListener,
    app: Router,
    reg: Arc<Registry>,
    stop: impl Future<Output = ()>,
    second: impl Future<Output = ()>,
) {
    let cfg = reg.config;
    let mut stop = std::pin::pin!(stop);
    let mut accepting_until: Option<tokio::time::Instant> = None;
    let mut second = std::pin::pin!(second);
    loop {
        let until = accepting_until;
        let drain_over = async move {
            match until {
                Some(t) => tokio::time::sleep_until(t).await,
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            r = listener.accept() => match r {
                Ok((stream, _)) => admit(stream, &app, &reg),
                Err(e) => {
                    if is_out_of_files(&e) && reg.reap_one() {
                        let n = reg.reaped_for_files.fetch_add(1, Ordering::Relaxed);
                        if n % 1000 == 0 {
                            tracing::warn!(
                                "out of file descriptors: closing idle connections to accept new \
                                 ones ({} so far); raise `ulimit -n` or lower --max-connections",
                                n + 1
                            );
                        }
                    } else {
                        tracing::debug!("accept: {e}");
                    }
                    // The reaped connection's descriptor is freed by its task.
                    tokio::time::sleep(Duration::from_millis(5)).await;
                }
            },
            () = &mut stop, if accepting_until.is_none() => {
                accepting_until = Some(tokio::time::Instant::now() + cfg.drain);
                if !cfg.drain.is_zero() {
                    tracing::info!(
                        "draining: still accepting for {} ms (/readyz answers 503)",
                        cfg.drain.as_millis()
                    );
                }
            }
            () = &mut second, if accepting_until.is_some() => {
                tracing::info!("second signal: ending the drain");
                break;
            }
            () = drain_over => break,
        }
    }
    drop(listener);
    // Idle connections (a half-sent head too) close now; busy ones after their answer.
    reg.close_all(false);
    let deadline = tokio::time::Instant::now() + cfg.finish;
    loop {
        let closed = reg.closed.notified();
        let mut closed = std::pin::pin!(closed);
        // Registered before the count is read, so that no close is missed.
        closed.as_mut().enable();
        if reg.open() == 0 {
            break;
        }
        if tokio::time::timeout_at(deadline, closed).await.is_err() {
            tracing::warn!(
                "{} connection(s) still open {} ms after the listener closed: dropped",
                reg.open(),
                cfg.finish.as_millis()
            );
            reg.close_all(true);
            // Give the tasks a moment to drop their sockets.
            let _ = tokio::time::timeout(Duration::from_millis(200), async {
                while reg.open() > 0 {
                    tokio::time::sleep(Duration::from_millis(5)).await;
                }
            })
            .await;
            break;
        }
    }
}

#[cfg(unix)]
fn is_out_of_files(e: &io::Error) -> bool {
    // EMFILE, ENFILE (the same numbers on Linux, the BSDs and macOS).
    matches!(e.raw_os_error(), Some(24 | 23))
}

#[cfg(not(unix))]
fn is_out_of_files(_: &io::Error) -> bool {
    false
}

fn admit(stream: TcpStream, app: &Router, reg: &Arc<Registry>) {
    let _ = stream.set_nodelay(true);
    if reg.open() >= reg.config.max_connections && !reg.reap_one() {
        reg.refused.fetch_add(1, Ordering::Relaxed);
        if reg.refusing.fetch_add(1, Ordering::SeqCst) < MAX_REFUSING {
            let reg = reg.clone();
            let max = reg.config.max_connections;
            tokio::spawn(async move {
                refuse(stream, max).await;
                reg.refusing.fetch_sub(1, Ordering::SeqCst);
            });
        } else {
            reg.refusing.fetch_sub(1, Ordering::SeqCst);
        }
        return;
    }
    let (id, st) = reg.register();
    let app = app.clone();
    let reg = reg.clone();
    tokio::spawn(async move {
        run_conn(stream, st, app, reg.clone()).await;
        reg.remove(id);
    });
}

/// A JSON 503 to a connection over the limit, then a lingering close.
async fn refuse(mut stream: TcpStream, max: usize) {
    let body = serde_json::json!({
        "error": format!(
            "too many connections: all {max} open ones are busy (--max-connections); retry after 1 s"
        )
    })
    .to_string();
    let msg = error_response(503, "Service Unavailable", &body, true);
    if tokio::time::timeout(LINGER, stream.write_all(&msg))
        .await
        .is_ok()
    {
        linger(stream).await;
    }
}

/// An HTTP/1.1 error answer with a JSON body and `Connection: close`.
fn error_response(status: u16, reason: &str, body: &str, retry: bool) -> Vec<u8> {
    let retry = if retry { "retry-after: 1\r\n" } else { "" };
    format!(
        "HTTP/1.1 {status} {reason}\r\ncontent-type: application/json\r\n{retry}\
         connection: close\r\ncontent-length: {}\r\n\r\n{body}",
        body.len()
    )
    .into_bytes()
}

/// Shuts the write side, then reads and discards until the client closes, or for at most
/// [`LINGER`] and [`LINGER_BYTES`].
async fn linger(mut stream: TcpStream) {
    let _ = stream.shutdown().await;
    let _ = tokio::time::timeout(LINGER, async {
        let mut buf = vec![0u8; 16 << 10];
        let mut seen = 0;
        while seen < LINGER_BYTES {
            match stream.read(&mut buf).await {
                Ok(0) | Err(_) => return,
                Ok(n) => seen += n,
            }
        }
    })
    .await;
}

async fn run_conn(stream: TcpStream, st: Arc<ConnState>, app: Router, reg: Arc<Registry>) {
    let cfg = reg.config;
    let io = TokioIo::new(ConnIo::new(stream, st.clone()));
    let svc = {
        let st = st.clone();
        let reg = reg.clone();
        let tower = hyper_util::service::TowerToHyperService::new(app);
        hyper::service::service_fn(move |req: hyper::Request<hyper::body::Incoming>| {
            let guard = BusyGuard::new(st.clone(), reg.clone());
            let fut = hyper::service::Service::call(&tower, req);
            async move {
                let resp = fut.await?;
                // The guard lives until hyper has written (and dropped) the response body.
                Ok::<_, std::convert::Infallible>(resp.map(move |b| {
                    Body::new(b.map_frame(move |f| {
                        let _held = &guard;
                        f
                    }))
                }))
            }
        })
    };
    let mut builder = hyper::server::conn::http1::Builder::new();
    builder
        .timer(TokioTimer::new())
        .header_read_timeout(cfg.header_timeout)
        .max_buf_size(MAX_HEAD_BYTES)
        .keep_alive(true);
    let conn = builder.serve_connection(io, svc);
    let mut conn = std::pin::pin!(conn);
    let mut closing = false;
    loop {
        let idle_deadline = if !closing && st.is_idle() && st.served.load(Ordering::SeqCst) > 0 {
            let since = st.idle_since_ms.load(Ordering::SeqCst);
            let at = reg.epoch + Duration::from_millis(since) + cfg.keep_alive;
            Some(tokio::time::Instant::from_std(at))
        } else {
            None
        };
        let idle = async move {
            match idle_deadline {
                Some(t) => tokio::time::sleep_until(t).await,
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            r = conn.as_mut() => {
                if let Err(e) = r {
                    tracing::debug!("connection: {e}");
                }
                return;
            }
            () = st.wake.notified() => {
                let stop = st.stop.load(Ordering::SeqCst);
                // Idle means nothing is in flight and the last answer has left: a connection
                // between requests, or one still sending its head, is dropped at once.
                if st.force.load(Ordering::SeqCst) || (stop && st.is_idle()) {
                    st.killed.store(true, Ordering::SeqCst);
                    return;
                }
                if stop && !closing {
                    // Busy: hyper closes it after the answer.
                    conn.as_mut().graceful_shutdown();
                    closing = true;
                }
            }
            () = idle => {
                if st.is_idle() {
                    st.killed.store(true, Ordering::SeqCst);
                    return;
                }
            }
        }
    }
}

/// The socket as hyper sees it. It replaces the empty-bodied error answers hyper writes itself
/// (a head with a 4xx/5xx status and `content-length: 0`, which no route of ours sends) by the
/// same status with a JSON `{"error": ...}` body, and when dropped it lingers (see
/// [`linger`]) unless the server killed the connection.
struct ConnIo {
    stream: Option<TcpStream>,
    st: Arc<ConnState>,
    /// The JSON answer still to write, once an error head of hyper's was seen.
    replacement: Option<(Vec<u8>, usize)>,
}

impl ConnIo {
    fn new(stream: TcpStream, st: Arc<ConnState>) -> Self {
        ConnIo {
            stream: Some(stream),
            st,
            replacement: None,
        }
    }

    fn stream(&mut self) -> io::Result<Pin<&mut TcpStream>> {
        match self.stream.as_mut() {
            Some(s) => Ok(Pin::new(s)),
            None => Err(io::Error::new(io::ErrorKind::NotConnected, "closed")),
        }
    }

    /// Writes what is left of the replacement; Ready(Ok) once all of it is out.
    fn poll_replacement(&mut self, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        loop {
            let Some((bytes, done)) = self.replacement.as_ref() else {
                return Poll::Ready(Ok(()));
            };
            if *done >= bytes.len() {
                return Poll::Ready(Ok(()));
            }
            let rest = bytes[*done..].to_vec();
            let n = match self.stream()?.poll_write(cx, &rest) {
                Poll::Ready(Ok(n)) => n,
                Poll::Ready(Err(e)) => return Poll::Ready(Err(e)),
                Poll::Pending => return Poll::Pending,
            };
            if n == 0 {
                return Poll::Ready(Err(io::ErrorKind::WriteZero.into()));
            }
            if let Some((_, done)) = self.replacement.as_mut() {
                *done += n;
            }
        }
    }
}

/// The JSON answer for an error head hyper wrote itself, if `buf` is one.
fn replace_hyper_error(buf: &[u8]) -> Option<Vec<u8>> {
    let head_end = buf.windows(4).position(|w| w == b"\r\n\r\n")? + 4;
    let head = std::str::from_utf8(&buf[..head_end]).ok()?;
    let rest = head
        .strip_prefix("HTTP/1.1 ")
        .or_else(|| head.strip_prefix("HTTP/1.0 "))?;
    let status: u16 = rest.get(..3)?.parse().ok()?;
    if status < 400
        || !head
            .to_ascii_lowercase()
            .contains("\r\ncontent-length: 0\r\n")
    {
        return None;
    }
    let (reason, msg) = match status {
        400 => (
            "Bad Request",
            "malformed HTTP request: its request line, a header or its framing (e.g. \
             Content-Length) is invalid",
        ),
        414 => ("URI Too Long", "the request's URI is too long"),
        431 => (
            "Request Header Fields Too Large",
            "the request's head (request line and headers) is too large",
        ),
        _ => ("Error", "the request could not be read"),
    };
    let body = serde_json::json!({ "error": msg }).to_string();
    Some(error_response(status, reason, &body, false))
}

impl AsyncRead for ConnIo {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        self.stream()?.poll_read(cx, buf)
    }
}

impl AsyncWrite for ConnIo {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        if self.replacement.is_none() && self.st.busy.load(Ordering::SeqCst) == 0 {
            if let Some(bytes) = replace_hyper_error(buf) {
                self.replacement = Some((bytes, 0));
            }
        }
        if self.replacement.is_some() {
            // Hyper's own answer (and anything after it: it closes next) is swallowed.
            return match self.poll_replacement(cx) {
                Poll::Ready(Ok(())) => Poll::Ready(Ok(buf.len())),
                Poll::Ready(Err(e)) => Poll::Ready(Err(e)),
                Poll::Pending => Poll::Pending,
            };
        }
        let r = self.stream()?.poll_write(cx, buf);
        if matches!(r, Poll::Ready(Ok(n)) if n > 0) {
            self.st.unflushed.store(true, Ordering::SeqCst);
        }
        r
    }

    /// Vectored, so that hyper queues a response body's buffers instead of copying them into
    /// its own (the memory bound counts each output once).
    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        if self.replacement.is_none() && self.st.busy.load(Ordering::SeqCst) == 0 {
            if let Some(bytes) = bufs
                .iter()
                .find(|b| !b.is_empty())
                .and_then(|b| replace_hyper_error(b))
            {
                self.replacement = Some((bytes, 0));
            }
        }
        if self.replacement.is_some() {
            let total = bufs.iter().map(|b| b.len()).sum();
            return match self.poll_replacement(cx) {
                Poll::Ready(Ok(())) => Poll::Ready(Ok(total)),
                Poll::Ready(Err(e)) => Poll::Ready(Err(e)),
                Poll::Pending => Poll::Pending,
            };
        }
        let r = self.stream()?.poll_write_vectored(cx, bufs);
        if matches!(r, Poll::Ready(Ok(n)) if n > 0) {
            self.st.unflushed.store(true, Ordering::SeqCst);
        }
        r
    }

    fn is_write_vectored(&self) -> bool {
        true
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        match self.poll_replacement(cx) {
            Poll::Ready(Ok(())) => {}
            other => return other,
        }
        let r = self.stream()?.poll_flush(cx);
        if matches!(r, Poll::Ready(Ok(()))) && self.st.unflushed.swap(false, Ordering::SeqCst) {
            self.st.wake.notify_one();
        }
        r
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        match self.poll_replacement(cx) {
            Poll::Ready(Ok(())) => {}
            other => return other,
        }
        self.stream()?.poll_shutdown(cx)
    }
}

impl Drop for ConnIo {
    fn drop(&mut self) {
        let Some(stream) = self.stream.take() else {
            return;
        };
        if self.st.killed.load(Ordering::SeqCst) {
            return;
        }
        if let Ok(rt) = tokio::runtime::Handle::try_current() {
            rt.spawn(linger(stream));
        }
    }
}

/// Whether a body the handler left unread can be read and discarded after the answer (so
/// that the connection is kept and the client reads the answer rather than a reset): bodies
/// declared larger than this are not, and the answer says `Connection: close`.
pub const DRAIN_BYTES: u64 = 8 << 20;
/// How long such a body may take to arrive.
pub const DRAIN_TIME: Duration = Duration::from_secs(5);

/// Reads and discards what is left of `body`, at most `max` bytes and [`DRAIN_TIME`];
/// dropping it earlier makes hyper close the connection (which then lingers).
pub async fn drain(body: Body, max: u64) {
    let _ = tokio::time::timeout(DRAIN_TIME, async move {
        let mut body = body;
        let mut seen = 0u64;
        while let Some(frame) = body.frame().await {
            let Ok(frame) = frame else { return };
            if let Ok(data) = frame.into_data() {
                seen += data.len() as u64;
                if seen > max {
                    return;
                }
            }
        }
    })
    .await;
}
