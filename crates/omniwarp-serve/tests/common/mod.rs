//! Support for the service's tests: the small test camera and image, the router called in
//! process (`oneshot`), the service on a loopback listener (connection-level tests), and
//! workers held busy through the service's own queue.
#![allow(dead_code)]

mod fixtures;
pub use fixtures::*;

use std::time::{Duration, Instant};

use axum::body::{Body, Bytes};
use axum::http::{HeaderMap, Method, Request, StatusCode};
use axum::Router;
use omniwarp::image::ImageBuf;
use omniwarp::{Engine, OcamModel, Projection, SampleOptions, View};
use omniwarp_serve::{Config, Service};
use tower::ServiceExt;

/// The service's defaults over `dir`, on the native engine (no GPU start-up in most tests).
pub fn config(dir: &std::path::Path) -> Config {
    Config {
        calib_dir: dir.to_path_buf(),
        engine: Engine::Native,
        ..Default::default()
    }
}

/// What the library itself gives for the default view of `model` at `size`.
pub fn reference(model: &OcamModel, src: &ImageBuf, w: u32, h: u32) -> Res<ImageBuf> {
    let view = View::perspective_sf(4.0, w, h)?;
    let lut = Engine::Native.lut(&model.clone().into(), &view, Projection::Invpol)?;
    Ok(Engine::Native.remap(src, &lut, &SampleOptions::default(), None)?)
}

/// A whole answer of the router.
#[derive(Debug)]
pub struct Reply {
    pub status: StatusCode,
    pub headers: HeaderMap,
    pub body: Bytes,
}

impl Reply {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers.get(name).and_then(|v| v.to_str().ok())
    }

    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }

    pub fn json(&self) -> Res<serde_json::Value> {
        Ok(serde_json::from_slice(&self.body)?)
    }
}

/// Checks the status; an error answer must be JSON `{ "error": ... }` containing `needle`.
/// Returns the body.
pub fn expect(r: &Reply, status: StatusCode, needle: &str) -> Res<Vec<u8>> {
    let text = r.text();
    if r.status != status {
        return Err(format!("status {}, expected {status}: {text}", r.status).into());
    }
    if status.is_client_error() || status.is_server_error() {
        let ctype = r.header("content-type").unwrap_or_default();
        if !ctype.starts_with("application/json") {
            return Err(format!("error with Content-Type {ctype:?}: {text}").into());
        }
        let v: serde_json::Value = serde_json::from_slice(&r.body)?;
        let msg = v["error"]
            .as_str()
            .ok_or(format!("no error field: {text}"))?;
        if !msg.contains(needle) {
            return Err(format!("error {msg:?} should contain {needle:?}").into());
        }
    }
    Ok(r.body.to_vec())
}

/// The service and its router, called in process (`tower::ServiceExt::oneshot`): no socket.
#[derive(Clone)]
pub struct App {
    pub service: Service,
    pub router: Router,
}

impl App {
    pub fn new(config: Config) -> Res<App> {
        let service = Service::new(config)?;
        let router = service.router();
        Ok(App { service, router })
    }

    /// Sends `req` through the router and reads the whole answer.
    pub async fn call(&self, req: Request<Body>) -> Res<Reply> {
        let r = self.router.clone().oneshot(req).await?;
        let (parts, body) = r.into_parts();
        let body = axum::body::to_bytes(body, usize::MAX).await?;
        Ok(Reply {
            status: parts.status,
            headers: parts.headers,
            body,
        })
    }

    pub async fn request(&self, method: Method, uri: &str) -> Res<Reply> {
        self.call(
            Request::builder()
                .method(method)
                .uri(uri)
                .body(Body::empty())?,
        )
        .await
    }

    pub async fn get(&self, uri: &str) -> Res<Reply> {
        self.request(Method::GET, uri).await
    }

    pub async fn post(&self, uri: &str) -> Res<Reply> {
        self.request(Method::POST, uri).await
    }

    pub async fn put_camera(&self, id: &str, text: &str) -> Res<Reply> {
        self.call(
            Request::put(format!("/v1/cameras/{id}"))
                .header("content-type", "text/plain")
                .body(Body::from(text.to_string()))?,
        )
        .await
    }

    /// POST /undistort with `body`, its length declared.
    pub async fn undistort(&self, id: &str, query: &str, ctype: &str, body: Vec<u8>) -> Res<Reply> {
        self.call(undistort_request(id, query, ctype, body)?).await
    }

    /// A metric's value (the first sample whose name and labels start with `prefix`).
    pub async fn metric(&self, prefix: &str) -> Res<f64> {
        let text = self.get("/metrics").await?.text();
        let line = text
            .lines()
            .find(|l| l.starts_with(prefix))
            .ok_or_else(|| format!("no metric {prefix:?} in:\n{text}"))?;
        Ok(line.rsplit(' ').next().unwrap_or_default().parse()?)
    }

    /// Waits until `metric` reaches `value`.
    pub async fn wait_metric(&self, metric: &str, value: f64) -> TestResult {
        let start = Instant::now();
        while self.metric(metric).await? != value {
            if start.elapsed() > WAIT {
                return Err(format!("{metric} did not reach {value}").into());
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        Ok(())
    }
}

pub fn undistort_request(id: &str, query: &str, ctype: &str, body: Vec<u8>) -> Res<Request<Body>> {
    Ok(Request::post(format!("/v1/cameras/{id}/undistort?{query}"))
        .header("content-type", ctype)
        .header("content-length", body.len())
        .body(Body::from(body))?)
}

/// Every worker of a service held by a job of the test's own, through the service's public
/// queue (each takes a slot like a request does), until [`Busy::release`] or drop.
pub struct Busy {
    release: Vec<std::sync::mpsc::Sender<()>>,
    done: Vec<tokio::sync::oneshot::Receiver<()>>,
}

impl Busy {
    /// Holds `n` workers; returns once all `n` jobs run.
    pub fn hold(service: &Service, n: usize) -> Res<Busy> {
        let q = service.queue();
        let (mut release, mut done) = (vec![], vec![]);
        for _ in 0..n {
            let slot = q.admit().map_err(|e| format!("admit: {e:?}"))?;
            let (tx, rx) = std::sync::mpsc::channel::<()>();
            let job = q
                .submit(slot, move |_| {
                    let _ = rx.recv();
                })
                .map_err(|e| format!("submit: {e:?}"))?;
            release.push(tx);
            done.push(job);
        }
        let start = Instant::now();
        while q.stats.running.load(std::sync::atomic::Ordering::SeqCst) < n {
            if start.elapsed() > WAIT {
                return Err("the holding jobs did not start".into());
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        Ok(Busy { release, done })
    }

    /// Lets the held workers go and waits for their jobs to end.
    pub async fn release(mut self) -> TestResult {
        for tx in self.release.drain(..) {
            let _ = tx.send(());
        }
        for rx in self.done.drain(..) {
            rx.await.map_err(|_| "a holding job was dropped")?;
        }
        Ok(())
    }
}

impl Drop for Busy {
    fn drop(&mut self) {
        for tx in self.release.drain(..) {
            let _ = tx.send(());
        }
    }
}

/// A request body that sends `first`, then nothing, forever (a stalled upload).
pub struct Stalled {
    pub first: Option<Bytes>,
}

impl hyper::body::Body for Stalled {
    type Data = Bytes;
    type Error = std::convert::Infallible;

    fn poll_frame(
        mut self: std::pin::Pin<&mut Self>,
        _: &mut std::task::Context<'_>,
    ) -> std::task::Poll<Option<Result<hyper::body::Frame<Bytes>, Self::Error>>> {
        match self.first.take() {
            Some(b) => std::task::Poll::Ready(Some(Ok(hyper::body::Frame::data(b)))),
            None => std::task::Poll::Pending,
        }
    }
}

/// The service on a loopback listener, run by its own accept loop ([`Service::serve`]) on a
/// runtime of the test's own: for what happens on connections (timeouts, limits, framing,
/// the drain).
pub struct Server {
    pub service: Service,
    pub base: String,
    pub client: reqwest::blocking::Client,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    second: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Server {
    pub fn start(config: Config) -> Res<Server> {
        let service = Service::new(config)?;
        let listener = std::net::TcpListener::bind("127.0.0.1:0")?;
        listener.set_nonblocking(true)?;
        let base = format!("http://{}", listener.local_addr()?);
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()?;
        let (stop, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let (second, second_rx) = tokio::sync::oneshot::channel::<()>();
        let svc = service.clone();
        let thread = std::thread::spawn(move || {
            rt.block_on(async move {
                let Ok(listener) = tokio::net::TcpListener::from_std(listener) else {
                    return;
                };
                svc.serve(
                    listener,
                    async {
                        let _ = stop_rx.await;
                    },
                    async {
                        let _ = second_rx.await;
                    },
                )
                .await;
            });
            // Connections still open are dropped with the runtime.
            rt.shutdown_timeout(Duration::from_millis(100));
        });
        let client = reqwest::blocking::Client::builder()
            .timeout(Duration::from_secs(60))
            .build()?;
        Ok(Server {
            service,
            base,
            client,
            stop: Some(stop),
            second: Some(second),
            thread: Some(thread),
        })
    }

    /// Starts the shutdown (as the first SIGTERM does).
    pub fn stop(&mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
    }

    /// Whether the accept loop has returned (every connection closed).
    pub fn stopped(&self) -> bool {
        self.thread.as_ref().is_none_or(|t| t.is_finished())
    }

    pub fn addr(&self) -> Res<String> {
        Ok(self.base.strip_prefix("http://").ok_or("base")?.to_string())
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    pub fn get(&self, path: &str) -> Res<reqwest::blocking::Response> {
        Ok(self.client.get(self.url(path)).send()?)
    }

    pub fn put_camera(&self, id: &str, text: &str) -> Res<reqwest::blocking::Response> {
        Ok(self
            .client
            .put(self.url(&format!("/v1/cameras/{id}")))
            .header("content-type", "text/plain")
            .body(text.to_string())
            .send()?)
    }

    /// A metric's value (the first sample whose name and labels start with `prefix`).
    pub fn metric(&self, prefix: &str) -> Res<f64> {
        let text = self.get("/metrics")?.text()?;
        let line = text
            .lines()
            .find(|l| l.starts_with(prefix))
            .ok_or_else(|| format!("no metric {prefix:?} in:\n{text}"))?;
        Ok(line.rsplit(' ').next().unwrap_or_default().parse()?)
    }

    /// Waits until `metric` reaches `value`.
    pub fn wait_metric(&self, metric: &str, value: f64) -> TestResult {
        let start = Instant::now();
        while self.metric(metric)? != value {
            if start.elapsed() > WAIT {
                return Err(format!("{metric} did not reach {value}").into());
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(())
    }

    /// A new loopback connection with read/write timeouts.
    pub fn connect(&self) -> Res<std::net::TcpStream> {
        let stream = std::net::TcpStream::connect(self.addr()?)?;
        stream.set_read_timeout(Some(WAIT))?;
        stream.set_write_timeout(Some(WAIT))?;
        Ok(stream)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop();
        if let Some(tx) = self.second.take() {
            let _ = tx.send(());
        }
        // Not joined: a connection a test left busy may hold the loop for its time limit.
        drop(self.thread.take());
    }
}

/// Checks a reqwest answer like [`expect`].
pub fn expect_http(
    r: reqwest::blocking::Response,
    status: StatusCode,
    needle: &str,
) -> Res<Vec<u8>> {
    let reply = Reply {
        status: StatusCode::from_u16(r.status().as_u16())?,
        headers: {
            let mut h = HeaderMap::new();
            for (k, v) in r.headers() {
                if let (Ok(k), Ok(v)) = (
                    axum::http::HeaderName::from_bytes(k.as_str().as_bytes()),
                    axum::http::HeaderValue::from_bytes(v.as_bytes()),
                ) {
                    h.append(k, v);
                }
            }
            h
        },
        body: r.bytes()?.to_vec().into(),
    };
    expect(&reply, status, needle)
}
