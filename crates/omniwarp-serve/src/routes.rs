//! The routes, their errors, and the middleware (time limit, metrics, JSON errors).

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Instant;

use axum::body::Body;
use axum::extract::rejection::{PathRejection, QueryRejection};
use axum::extract::{MatchedPath, Path, Query, Request, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use image::ImageFormat;
use omniwarp::{SampleOptions, Strategy, Undistorter, View};
use serde::Serialize;
use serde_json::json;
use utoipa::ToSchema;

use crate::cache::Key;
use crate::conn::{drain, DRAIN_BYTES};
use crate::metrics::Gauges;
use crate::queue::{Cancel, Refused, Slot};
use crate::store::{valid_id, Camera, StoreError, MAX_ID_LEN};
use crate::{query, AppState};
use omniwarp::ViewSpec;

/// Seconds a client is told to wait after a 503.
const RETRY_AFTER_S: u32 = 1;

/// The body of every error response.
#[derive(Debug, Serialize, ToSchema)]
pub struct ErrorBody {
    /// What was wrong.
    pub error: String,
}

/// An error answer: a status and one message.
#[derive(Debug)]
pub struct ApiError {
    status: StatusCode,
    msg: String,
}

impl ApiError {
    /// An error answer; any token of the message longer than 80 characters is cut (a huge
    /// bad value is not echoed back whole).
    fn new(status: StatusCode, msg: impl Into<String>) -> Self {
        ApiError {
            status,
            msg: omniwarp::error::clip(&msg.into()),
        }
    }

    fn bad(msg: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, msg)
    }

    fn internal(msg: impl Into<String>) -> Self {
        let msg = msg.into();
        tracing::error!("internal error: {msg}");
        Self::new(StatusCode::INTERNAL_SERVER_ERROR, msg)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut r = (self.status, Json(ErrorBody { error: self.msg })).into_response();
        if self.status == StatusCode::PAYLOAD_TOO_LARGE {
            r.headers_mut()
                .insert(header::CONNECTION, HeaderValue::from_static("close"));
        }
        if self.status == StatusCode::SERVICE_UNAVAILABLE {
            r.headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from(RETRY_AFTER_S));
        }
        r
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        match e {
            StoreError::NotFound => ApiError::new(StatusCode::NOT_FOUND, "no such camera"),
            StoreError::Invalid(m) => ApiError::bad(m),
            StoreError::Io(m) => ApiError::internal(m),
        }
    }
}

type ApiResult<T> = Result<T, ApiError>;

/// The router over `state`.
pub fn router(state: Arc<AppState>) -> Router {
    Router::new()
        .route("/healthz", get(healthz))
        .route("/readyz", get(readyz))
        .route("/metrics", get(metrics))
        .route("/openapi.json", get(openapi))
        .route("/v1/cameras", get(list_cameras))
        .route(
            "/v1/cameras/{id}",
            get(get_camera).put(put_camera).delete(delete_camera),
        )
        .route("/v1/cameras/{id}/undistort", post(undistort))
        .route("/v1/cameras/{id}/lut", post(lut))
        .fallback(not_found)
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            authorize,
        ))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            time_limit,
        ))
        .layer(axum::middleware::map_response(json_errors))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            connection,
        ))
        .layer(tower_http::catch_panic::CatchPanicLayer::custom(panicked))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            count_requests,
        ))
        .layer(
            // Requests at debug level; 5xx answers too (503s under overload are expected and
            // counted in the metrics; a real failure is logged where it happens). Every line
            // logged while a request runs is in its span (its id, method and path; never
            // its headers, which may hold a token).
            tower_http::trace::TraceLayer::new_for_http()
                .make_span_with(request_span)
                .on_failure(
                    tower_http::trace::DefaultOnFailure::new().level(tracing::Level::DEBUG),
                ),
        )
        .layer(axum::middleware::from_fn(request_id))
        .with_state(state)
}

/// The request id header, accepted from the client (or the load balancer) or generated.
pub(crate) const REQUEST_ID: &str = "x-request-id";

/// Longest request id accepted; a longer or odd one is replaced by a generated one.
const MAX_REQUEST_ID: usize = 128;

/// An id as a client may send it: 1 to 128 of `A-Z a-z 0-9 - _ . : / + =` (UUIDs, hex,
/// base64, HAProxy's `%ID`), nothing that could break a log line.
fn valid_request_id(v: &[u8]) -> bool {
    (1..=MAX_REQUEST_ID).contains(&v.len())
        && v.iter()
            .all(|b| b.is_ascii_alphanumeric() || b"-_.:/+=".contains(b))
}

/// A new id: this process's start (unique per replica and restart) and a counter, in hex.
fn new_request_id() -> String {
    use std::sync::atomic::AtomicU64;
    use std::sync::OnceLock;
    static START: OnceLock<(u64, u32)> = OnceLock::new();
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let (t, pid) = *START.get_or_init(|| {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_micros() as u64)
            .unwrap_or_default();
        (t, std::process::id())
    });
    format!("{t:x}-{pid:x}-{:x}", NEXT.fetch_add(1, Ordering::Relaxed))
}

/// `x-request-id`: the client's when it is sane, else a new one; set on the request (for the
/// span and the handlers) and returned on the answer.
async fn request_id(mut req: Request, next: Next) -> Response {
    let id = match req.headers().get(REQUEST_ID) {
        Some(v) if valid_request_id(v.as_bytes()) => v.clone(),
        _ => HeaderValue::from_str(&new_request_id())
            .unwrap_or_else(|_| HeaderValue::from_static("-")),
    };
    req.headers_mut().insert(REQUEST_ID, id.clone());
    let mut r = next.run(req).await;
    r.headers_mut().insert(REQUEST_ID, id);
    r
}

/// The span of a request: its id, method and path (no query, no headers).
fn request_span(req: &Request) -> tracing::Span {
    let id = req
        .headers()
        .get(REQUEST_ID)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-");
    tracing::info_span!(
        "request",
        id = %id,
        method = %req.method(),
        path = %req.uri().path(),
    )
}

/// The access a request needs: reading (GET, HEAD, and POST to /undistort and /lut, which
/// change nothing) or writing (PUT, DELETE, and any other method).
fn needed_access(method: &axum::http::Method) -> crate::Access {
    use axum::http::Method;
    if method == Method::GET || method == Method::HEAD || method == Method::POST {
        crate::Access::Read
    } else {
        crate::Access::Write
    }
}

/// With `--auth-token-file`, every `/v1/` route needs `Authorization: Bearer TOKEN`: 401 (and
/// `WWW-Authenticate: Bearer`) without one, 403 for a token not accepted or a read token on
/// PUT/DELETE. Checked before the body is read or any work queued. Never logs the token.
async fn authorize(State(s): State<Arc<AppState>>, req: Request, next: Next) -> Response {
    let Some(auth) = &s.auth else {
        return next.run(req).await;
    };
    let path = req.uri().path();
    if !(path == "/v1" || path.starts_with("/v1/")) {
        return next.run(req).await;
    }
    let challenge = |msg: &str| {
        let mut r = ApiError::new(StatusCode::UNAUTHORIZED, msg).into_response();
        r.headers_mut().insert(
            header::WWW_AUTHENTICATE,
            HeaderValue::from_static("Bearer realm=\"omniwarp\""),
        );
        r
    };
    let Some(value) = req.headers().get(header::AUTHORIZATION) else {
        return challenge("this route needs a token: Authorization: Bearer TOKEN");
    };
    let Ok(token) = crate::auth::bearer(value.as_bytes()) else {
        return challenge("the Authorization header is not `Bearer TOKEN`");
    };
    let needed = needed_access(req.method());
    match auth.check(token) {
        None => {
            tracing::debug!("refused: a token that is not accepted");
            ApiError::new(StatusCode::FORBIDDEN, "the token is not accepted").into_response()
        }
        Some(have) if have < needed => {
            tracing::debug!("refused: a read-only token on a write route");
            ApiError::new(
                StatusCode::FORBIDDEN,
                "this token may only read and undistort; PUT and DELETE need a token of \
                 --auth-token-file",
            )
            .into_response()
        }
        Some(_) => next.run(req).await,
    }
}

fn panicked(_: Box<dyn std::any::Any + Send + 'static>) -> Response {
    ApiError::internal("internal error (a bug in omniwarp, please report it)").into_response()
}

async fn not_found() -> ApiError {
    ApiError::new(StatusCode::NOT_FOUND, "no such route")
}

/// The whole request, body upload included, within `--timeout-ms`: else 504. A job still
/// queued is then skipped, and one a worker runs stops at its next stage (LUT, decode, remap,
/// encode; a stage itself is not interrupted, and `--max-output-pixels` bounds it).
async fn time_limit(State(s): State<Arc<AppState>>, req: Request, next: Next) -> Response {
    match tokio::time::timeout(s.limits.timeout, next.run(req)).await {
        Ok(r) => r,
        Err(_) => ApiError::new(
            StatusCode::GATEWAY_TIMEOUT,
            format!(
                "the request took longer than the time limit ({} ms)",
                s.limits.timeout.as_millis()
            ),
        )
        .into_response(),
    }
}

/// A request body the handler may leave unread: the rest is taken back after the answer.
struct SharedBody(Arc<std::sync::Mutex<Option<Body>>>);

impl hyper::body::Body for SharedBody {
    type Data = axum::body::Bytes;
    type Error = axum::Error;

    fn poll_frame(
        self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<Option<Result<hyper::body::Frame<Self::Data>, Self::Error>>> {
        let mut slot = self.0.lock().unwrap_or_else(|p| p.into_inner());
        let Some(body) = slot.as_mut() else {
            return std::task::Poll::Ready(None);
        };
        let r = std::pin::Pin::new(body).poll_frame(cx);
        if matches!(r, std::task::Poll::Ready(None | Some(Err(_)))) {
            // Read to its end (or broken): nothing is left to drain.
            *slot = None;
        }
        r
    }
}

fn declared_length(headers: &HeaderMap) -> Option<u64> {
    headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok())
}

/// Connection hygiene around every route:
/// - a body the handler did not read to its end (an early error, a 503, or a route that
///   takes none, like `/lut`) is read and discarded after the answer, up to 8 MiB and 5 s,
///   so that the client reads the answer and the connection is kept instead of reset; a body
///   declared larger gets `Connection: close` (the close lingers, see `conn`);
/// - while the service drains, answers say `Connection: close`, so that clients reconnect
///   (to another replica).
async fn connection(State(s): State<Arc<AppState>>, req: Request, next: Next) -> Response {
    let declared = declared_length(req.headers());
    let (parts, body) = req.into_parts();
    let slot = Arc::new(std::sync::Mutex::new(Some(body)));
    let req = Request::from_parts(parts, Body::new(SharedBody(slot.clone())));
    let mut r = next.run(req).await;
    let rest = slot.lock().unwrap_or_else(|p| p.into_inner()).take();
    if let Some(rest) = rest.filter(|b| !hyper::body::Body::is_end_stream(b)) {
        if declared.is_some_and(|n| n > DRAIN_BYTES) {
            r.headers_mut()
                .insert(header::CONNECTION, HeaderValue::from_static("close"));
        } else {
            tokio::spawn(drain(rest, DRAIN_BYTES));
        }
    }
    if s.draining.load(Ordering::SeqCst) {
        r.headers_mut()
            .insert(header::CONNECTION, HeaderValue::from_static("close"));
    }
    r
}

/// Request counts and latency per route.
async fn count_requests(State(s): State<Arc<AppState>>, req: Request, next: Next) -> Response {
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map(|p| p.as_str().to_string())
        .unwrap_or_else(|| "unmatched".into());
    let method = req.method().to_string();
    let start = Instant::now();
    s.metrics.in_flight.fetch_add(1, Ordering::Relaxed);
    let r = next.run(req).await;
    s.metrics.in_flight.fetch_sub(1, Ordering::Relaxed);
    s.metrics.record_request(
        &route,
        &method,
        r.status().as_u16(),
        start.elapsed().as_secs_f64(),
    );
    r
}

/// Error answers made by axum itself (405, a rejected extractor) become `{ "error": ... }`.
async fn json_errors(r: Response) -> Response {
    let status = r.status();
    let is_json = r
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes().starts_with(b"application/json"));
    if !(status.is_client_error() || status.is_server_error()) || is_json {
        return r;
    }
    let (mut parts, body) = r.into_parts();
    let text = axum::body::to_bytes(body, 4096).await.unwrap_or_default();
    let text = String::from_utf8_lossy(&text).trim().to_string();
    let msg = if text.is_empty() {
        status.canonical_reason().unwrap_or("error").to_lowercase()
    } else {
        text
    };
    parts.headers.remove(header::CONTENT_LENGTH);
    parts.headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/json"),
    );
    let body = serde_json::to_vec(&ErrorBody { error: msg }).unwrap_or_default();
    Response::from_parts(parts, Body::from(body))
}

/// Runs blocking work (file system) off the async threads.
async fn blocking<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> ApiResult<T> {
    let span = tracing::Span::current();
    tokio::task::spawn_blocking(move || span.in_scope(f))
        .await
        .map_err(|e| ApiError::internal(format!("a blocking task failed: {e}")))
}

fn camera_id(path: Result<Path<String>, PathRejection>) -> ApiResult<String> {
    let Path(id) = path.map_err(|e| ApiError::bad(format!("camera id: {e}")))?;
    if valid_id(&id) {
        Ok(id)
    } else {
        Err(ApiError::bad(format!(
            "camera id {id:?}: expected 1 to {MAX_ID_LEN} of A-Z a-z 0-9 _ -"
        )))
    }
}

fn query_pairs(
    q: Result<Query<Vec<(String, String)>>, QueryRejection>,
) -> ApiResult<Vec<(String, String)>> {
    q.map(|Query(p)| p)
        .map_err(|e| ApiError::bad(format!("query: {e}")))
}

async fn load_camera(s: &Arc<AppState>, id: &str) -> ApiResult<Camera> {
    let (s2, id2) = (s.clone(), id.to_string());
    Ok(blocking(move || s2.store.get(&id2)).await??)
}

fn body_too_large(limit: usize) -> ApiError {
    ApiError::new(
        StatusCode::PAYLOAD_TOO_LARGE,
        format!("the body is larger than the limit ({limit} bytes)"),
    )
}

/// Reads the body, refusing more than `limit` bytes with 413 (and `Connection: close`). An
/// oversized body is read and thrown away up to 8 MiB past the limit before the 413 is sent,
/// so that an ordinary client, still sending, reads the answer instead of a connection reset;
/// one declared larger gets the 413 at once.
async fn read_body(headers: &HeaderMap, body: Body, limit: usize) -> ApiResult<axum::body::Bytes> {
    use http_body_util::BodyExt;
    let too_large = || body_too_large(limit);
    let declared = declared_length(headers);
    let limit64 = limit as u64;
    if declared.is_some_and(|n| n > limit64.saturating_add(DRAIN_BYTES)) {
        return Err(too_large());
    }
    let mut data = Vec::with_capacity(declared.unwrap_or(0).min(limit64) as usize);
    let mut seen: u64 = 0;
    let mut body = body;
    while let Some(frame) = body.frame().await {
        let frame = frame.map_err(|e| ApiError::bad(format!("reading the body: {e}")))?;
        let Ok(chunk) = frame.into_data() else {
            continue;
        };
        seen += chunk.len() as u64;
        if seen > limit64.saturating_add(DRAIN_BYTES) {
            break;
        }
        if seen <= limit64 {
            data.extend_from_slice(&chunk);
        }
    }
    if seen > limit64 {
        return Err(too_large());
    }
    Ok(data.into())
}

fn content_type(headers: &HeaderMap) -> Option<String> {
    headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .map(|v| {
            v.split(';')
                .next()
                .unwrap_or_default()
                .trim()
                .to_ascii_lowercase()
        })
}

/// The image format an upload's Content-Type declares: image/png, image/jpeg, image/tiff, or
/// `None` for application/octet-stream (the body's first bytes decide). Any other type, or
/// none, is 415, before the body is read.
fn declared_format(headers: &HeaderMap) -> ApiResult<Option<ImageFormat>> {
    match content_type(headers).as_deref() {
        Some("image/png") => Ok(Some(ImageFormat::Png)),
        Some("image/jpeg" | "image/jpg") => Ok(Some(ImageFormat::Jpeg)),
        Some("image/tiff") => Ok(Some(ImageFormat::Tiff)),
        Some("application/octet-stream") => Ok(None),
        other => Err(ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            format!(
                "Content-Type {}: send image/png, image/jpeg, image/tiff or \
                 application/octet-stream",
                other.map_or("missing".to_string(), |t| format!("{t:?}"))
            ),
        )),
    }
}

/// The upload's format from its first bytes, which must agree with the declared type (400
/// otherwise); with application/octet-stream, anything but PNG, JPEG or TIFF is 415.
fn upload_format(declared: Option<ImageFormat>, body: &[u8]) -> ApiResult<ImageFormat> {
    let sniffed = image::guess_format(body)
        .ok()
        .filter(|f| matches!(f, ImageFormat::Png | ImageFormat::Jpeg | ImageFormat::Tiff));
    match (declared, sniffed) {
        (Some(d), Some(s)) if d == s => Ok(s),
        (Some(d), _) => Err(ApiError::bad(format!(
            "the body is not a {} image, as its Content-Type says",
            format_name(d)
        ))),
        (None, Some(s)) => Ok(s),
        (None, None) => Err(ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "the body is not a PNG, JPEG or TIFF image",
        )),
    }
}

fn format_name(f: ImageFormat) -> &'static str {
    match f {
        ImageFormat::Png => "PNG",
        ImageFormat::Jpeg => "JPEG",
        ImageFormat::Tiff => "TIFF",
        _ => "supported",
    }
}

/// The image's size from its header alone, checked against `--max-pixels` and the camera
/// before a pixel is decoded (decompression bombs).
fn check_dimensions(
    body: &[u8],
    format: ImageFormat,
    model: &omniwarp::Camera,
    max_pixels: u64,
) -> ApiResult<()> {
    let reader = image::ImageReader::with_format(std::io::Cursor::new(body), format);
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| ApiError::bad(format!("corrupt {} image: {e}", format_name(format))))?;
    if u64::from(w) * u64::from(h) > max_pixels {
        return Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!("the image is {w}x{h}, more than the limit of {max_pixels} pixels"),
        ));
    }
    if (w, h) != (model.width(), model.height()) {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            format!(
                "the image is {w}x{h} but the camera is calibrated for {}x{} images",
                model.width(),
                model.height()
            ),
        ));
    }
    Ok(())
}

/// Something that holds the view options of a query.
trait HasView: Send + 'static {
    fn view_spec(&self) -> &ViewSpec;
    fn view_spec_mut(&mut self) -> &mut ViewSpec;
}

impl HasView for ViewSpec {
    fn view_spec(&self) -> &ViewSpec {
        self
    }
    fn view_spec_mut(&mut self) -> &mut ViewSpec {
        self
    }
}

impl HasView for query::Undistort {
    fn view_spec(&self) -> &ViewSpec {
        &self.view
    }
    fn view_spec_mut(&mut self) -> &mut ViewSpec {
        &mut self.view
    }
}

/// The camera view's target: the stored camera `view_camera` names (a malformed id is 400, an
/// unknown one 404, as for the camera in the path), set as the spec's target.
async fn resolve_target<Q: HasView>(s: &Arc<AppState>, mut q: Q) -> ApiResult<Q> {
    let Some(id) = q.view_spec().view_camera.clone() else {
        return Ok(q);
    };
    if !valid_id(&id) {
        return Err(ApiError::bad(format!(
            "view_camera {id:?}: expected 1 to {MAX_ID_LEN} of A-Z a-z 0-9 _ -"
        )));
    }
    let target = load_camera(s, &id).await.map_err(|e| {
        if e.status == StatusCode::NOT_FOUND {
            ApiError::new(
                StatusCode::NOT_FOUND,
                format!("view_camera {id:?}: no such camera"),
            )
        } else {
            e
        }
    })?;
    q.view_spec_mut().target = Some(target.model);
    Ok(q)
}

/// The one view a query asks for, resolved off the async threads (a fit searches) before any
/// body is read or work queued: view errors are the client's, 400.
async fn resolve_view<Q: HasView>(q: Q, camera: &Camera) -> ApiResult<(View, Q)> {
    let model = camera.model.clone();
    blocking(move || {
        let views = q
            .view_spec()
            .resolve(&model)
            .map_err(|e| ApiError::bad(query::query_names(&e.to_string())))?;
        match &views[..] {
            [one] if one.name.is_none() => Ok((one.view.clone(), q)),
            _ => Err(ApiError::bad("the query gives several views; ask for one")),
        }
    })
    .await?
}

/// The plan of `view` for `camera`, from the cache or made (its LUT computed, then cached);
/// also whether it was a hit. Always [`Strategy::CachedLut`]: `/lut` answers with the LUT, and
/// `/undistort` gives the bytes of [`Engine::lut`](omniwarp::Engine::lut) then
/// [`Engine::remap`](omniwarp::Engine::remap) on every engine. The plan's own sampling options
/// are the defaults: each request runs it with its own ([`Undistorter::run_with`]).
fn plan_for(
    s: &AppState,
    id: &str,
    camera: &Camera,
    view: &View,
    projection: omniwarp::Projection,
) -> ApiResult<(Undistorter, bool)> {
    let key = Key::new(id, camera.version, view, projection);
    if let Some(plan) = s.cache.get(&key) {
        return Ok((plan, true));
    }
    let start = Instant::now();
    let plan = Undistorter::with_strategy(
        (*s.backend).clone(),
        (*camera.model).clone(),
        view.clone(),
        projection,
        SampleOptions::default(),
        Strategy::CachedLut,
    )
    // The cache bounds its memory by the LUTs' bytes: no tables beside them.
    .map(|p| p.with_prepared_tables(false))
    .map_err(|e| ApiError::internal(format!("computing the LUT: {e}")))?;
    s.metrics
        .record_backend("lut", start.elapsed().as_secs_f64());
    s.cache.insert(key, plan.clone());
    Ok((plan, false))
}

/// A queue slot for a request, taken before its body is read: 503 when every slot is taken
/// or the service stops.
fn admit(s: &AppState) -> ApiResult<Slot> {
    s.queue.admit().map_err(|e| refused(s, e))
}

fn refused(s: &AppState, e: Refused) -> ApiError {
    match e {
        Refused::Full => ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            format!(
                "busy: {} requests are running or waiting (--workers + --queue, the queue's \
                 limit of {} waiting included); retry after {RETRY_AFTER_S} s",
                s.queue.slots(),
                s.queue.capacity()
            ),
        ),
        Refused::Closed => ApiError::new(StatusCode::SERVICE_UNAVAILABLE, "shutting down"),
    }
}

/// Queues `job` under `slot` and waits for it: 503 when the service stops. When this future
/// is dropped (504, client gone) the job is skipped or stops at its next stage.
async fn run_job<T: Send + 'static>(
    s: &Arc<AppState>,
    slot: Slot,
    job: impl FnOnce(&AppState, &Cancel<'_>) -> T + Send + 'static,
) -> ApiResult<T> {
    let s2 = s.clone();
    // The job's log lines (on a worker thread) are in the request's span.
    let span = tracing::Span::current();
    let rx = s
        .queue
        .submit(slot, move |c| span.in_scope(|| job(&s2, c)))
        .map_err(|e| refused(s, e))?;
    rx.await
        .map_err(|_| ApiError::internal("the worker dropped the job"))
}

/// Stops a job whose request went away (the answer is never sent).
fn stage(c: &Cancel<'_>) -> ApiResult<()> {
    if c.is_cancelled() {
        Err(ApiError::new(
            StatusCode::GATEWAY_TIMEOUT,
            "the request went away",
        ))
    } else {
        Ok(())
    }
}

/// Refuses, before any work or upload, an output of more than `--max-output-pixels`: 400, a
/// query value out of the accepted range like any other (413 is about the request's own
/// content, which this is not).
fn check_output(width: u32, height: u32, max: u64) -> ApiResult<()> {
    let n = u64::from(width) * u64::from(height);
    if n > max {
        return Err(ApiError::bad(format!(
            "the output would be {width}x{height} = {n} pixels, more than the limit of {max} \
             (--max-output-pixels)"
        )));
    }
    Ok(())
}

/// The output size a query names (`size=WxH`), checked before the camera is even read.
fn check_query_size(pairs: &[(String, String)], max: u64) -> ApiResult<()> {
    for (k, v) in pairs {
        if k == "size" {
            if let Ok(size) = v.parse::<omniwarp::Size>() {
                check_output(size.width, size.height, max)?;
            }
        }
    }
    Ok(())
}

/// `x-omniwarp-lut-cache: hit|miss`: whether the LUT came from the cache.
fn cache_header(hit: bool) -> (header::HeaderName, &'static str) {
    (
        header::HeaderName::from_static("x-omniwarp-lut-cache"),
        if hit { "hit" } else { "miss" },
    )
}

// ----- the routes -----

/// Liveness: the process answers.
#[utoipa::path(get, path = "/healthz", tag = "health",
    responses((status = 200, description = "Alive", content_type = "application/json")))]
async fn healthz() -> Json<serde_json::Value> {
    Json(json!({ "status": "ok" }))
}

/// Readiness: the backend is up and the service is not shutting down.
#[utoipa::path(get, path = "/readyz", tag = "health",
    responses(
        (status = 200, description = "Ready; names the backend", content_type = "application/json"),
        (status = 503, description = "Shutting down", body = ErrorBody),
    ))]
async fn readyz(State(s): State<Arc<AppState>>) -> ApiResult<Json<serde_json::Value>> {
    if s.draining.load(Ordering::SeqCst) {
        return Err(ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "shutting down",
        ));
    }
    Ok(Json(json!({
        "status": "ready",
        "backend": s.backend_name,
        "gpu": s.backend.gpu_context().is_some(),
        "workers": s.workers,
    })))
}

/// Prometheus metrics (text exposition format).
#[utoipa::path(get, path = "/metrics", tag = "health",
    responses((status = 200, description = "Prometheus text", content_type = "text/plain")))]
async fn metrics(State(s): State<Arc<AppState>>) -> impl IntoResponse {
    let q = &s.queue.stats;
    let c = &s.cache.stats;
    let (entries, bytes) = s.cache.usage();
    let g = Gauges {
        queue_waiting: q.waiting.load(Ordering::SeqCst) as u64,
        queue_running: q.running.load(Ordering::SeqCst) as u64,
        queue_capacity: s.queue.capacity() as u64,
        queue_rejected: q.rejected.load(Ordering::Relaxed) as u64,
        workers: s.workers as u64,
        cache_hits: c.hits.load(Ordering::Relaxed),
        cache_misses: c.misses.load(Ordering::Relaxed),
        cache_evictions: c.evictions.load(Ordering::Relaxed),
        cache_entries: entries as u64,
        cache_bytes: bytes as u64,
        cache_capacity: s.cache.capacity() as u64,
        queue_admitted: q.admitted.load(Ordering::SeqCst) as u64,
        queue_slots: s.queue.slots() as u64,
        jobs_cancelled: q.cancelled.load(Ordering::Relaxed) as u64,
        connections_open: s.conns.open() as u64,
        connections_max: s.conns.config.max_connections as u64,
        connections_reaped: s.conns.reaped.load(Ordering::Relaxed),
        connections_refused: s.conns.refused.load(Ordering::Relaxed),
    };
    (
        [(
            header::CONTENT_TYPE,
            "text/plain; version=0.0.4; charset=utf-8",
        )],
        s.metrics.render(&g, &s.backend_name),
    )
}

/// This document.
#[utoipa::path(get, path = "/openapi.json", tag = "health",
    responses((status = 200, description = "OpenAPI 3.1", content_type = "application/json")))]
async fn openapi() -> Json<utoipa::openapi::OpenApi> {
    Json(super::openapi::document())
}

/// One camera in a listing.
#[derive(Debug, Serialize, ToSchema)]
pub struct CameraSummary {
    /// The id.
    pub id: String,
    /// Image width the camera is calibrated for.
    pub width: Option<u32>,
    /// Image height.
    pub height: Option<u32>,
    /// Why the file is unusable, when it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The cameras in the calibration directory.
#[derive(Debug, Serialize, ToSchema)]
pub struct CameraList {
    /// Sorted by id.
    pub cameras: Vec<CameraSummary>,
}

/// Lists the cameras (the directory now, including other replicas' changes).
#[utoipa::path(get, path = "/v1/cameras", tag = "cameras",
    responses((status = 200, body = CameraList)))]
async fn list_cameras(State(s): State<Arc<AppState>>) -> ApiResult<Json<CameraList>> {
    let list = blocking(move || -> Result<Vec<CameraSummary>, StoreError> {
        let ids = s.store.ids()?;
        Ok(ids
            .into_iter()
            .map(|id| match s.store.get(&id) {
                Ok(c) => CameraSummary {
                    width: Some(c.model.width()),
                    height: Some(c.model.height()),
                    id,
                    error: None,
                },
                Err(e) => CameraSummary {
                    id,
                    width: None,
                    height: None,
                    error: Some(match e {
                        StoreError::Invalid(m) | StoreError::Io(m) => m,
                        StoreError::NotFound => "removed".into(),
                    }),
                },
            })
            .collect())
    })
    .await??;
    Ok(Json(CameraList { cameras: list }))
}

/// A camera's parameters.
#[derive(Debug, Serialize, ToSchema)]
pub struct CameraInfo {
    /// The id.
    pub id: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// The camera model (`ocamcalib`, `kb4`, `radtan`, `mei`, `ucm`, `eucm`, `ds`, `fov`).
    pub model: String,
    /// The model's parameters by name (as `omniwarp info --json` lists them).
    pub params: std::collections::BTreeMap<String, f64>,
    /// The pixel (row, col) of the optical axis (OCamCalib: the distortion centre).
    pub centre: [f64; 2],
    /// OCamCalib: affine parameters c, d, e.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub affine: Option<[f64; 3]>,
    /// OCamCalib: the direct polynomial.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ss: Option<Vec<f64>>,
    /// OCamCalib: the inverse polynomial.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub invpol: Option<Vec<f64>>,
}

/// A camera: its parameters as JSON, or its calibration file with `Accept: text/plain`.
#[utoipa::path(get, path = "/v1/cameras/{id}", tag = "cameras",
    params(("id" = String, Path, description = "Camera id, [A-Za-z0-9_-]{1,64}")),
    responses(
        (status = 200, content((CameraInfo = "application/json"), (String = "text/plain"))),
        (status = 400, description = "Malformed id", body = ErrorBody),
        (status = 404, description = "No such camera", body = ErrorBody),
    ))]
async fn get_camera(
    State(s): State<Arc<AppState>>,
    path: Result<Path<String>, PathRejection>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    let id = camera_id(path)?;
    let c = load_camera(&s, &id).await?;
    let wants_text = headers
        .get(header::ACCEPT)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.contains("text/plain"));
    if wants_text {
        return Ok((
            [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
            c.text.to_string(),
        )
            .into_response());
    }
    let m = &c.model;
    let centre = m.centre();
    let ocam = m.ocam();
    Ok(Json(CameraInfo {
        id,
        width: m.width(),
        height: m.height(),
        model: m.kind().name().to_string(),
        params: m.named_params().into_iter().collect(),
        centre: [centre.x, centre.y],
        affine: ocam.map(|o| [o.c, o.d, o.e]),
        ss: ocam.map(|o| o.ss.clone()),
        invpol: ocam.map(|o| o.invpol.clone()),
    })
    .into_response())
}

/// The answer to a PUT.
#[derive(Debug, Serialize, ToSchema)]
pub struct PutResult {
    /// The id.
    pub id: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// True when the camera is new (201), false when it replaced one (200).
    pub created: bool,
}

/// Stores a camera: the body is a calibration file of any format the library reads (OCamCalib
/// calib_results.txt, OpenCV FileStorage YAML/XML, Kalibr camchain, ROS camera_info, basalt
/// JSON, COLMAP cameras.txt; its first camera), validated by the library's parser, then
/// written atomically (temporary file, flush, rename). Once answered, it survives a restart.
#[utoipa::path(put, path = "/v1/cameras/{id}", tag = "cameras",
    params(("id" = String, Path, description = "Camera id, [A-Za-z0-9_-]{1,64}")),
    request_body(content = String, content_type = "text/plain",
        description = "A calibration file of any supported format, told from its content (text/plain, application/octet-stream, application/json, a YAML or XML type, or no Content-Type)"),
    responses(
        (status = 201, description = "Created", body = PutResult),
        (status = 200, description = "Replaced", body = PutResult),
        (status = 400, description = "Malformed id or calibration", body = ErrorBody),
        (status = 413, description = "Body too large", body = ErrorBody),
        (status = 415, description = "Wrong Content-Type", body = ErrorBody),
    ))]
async fn put_camera(
    State(s): State<Arc<AppState>>,
    path: Result<Path<String>, PathRejection>,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Response> {
    let id = camera_id(path)?;
    match content_type(&headers).as_deref() {
        // The format is told from the content; these types only say it is text.
        None
        | Some(
            "text/plain"
            // curl's default for --data-binary: `curl -X PUT --data-binary @calib_results.txt`.
            | "application/x-www-form-urlencoded"
            | "application/octet-stream"
            | "application/json"
            | "application/yaml"
            | "application/x-yaml"
            | "text/yaml"
            | "text/x-yaml"
            | "application/xml"
            | "text/xml",
        ) => {}
        Some(other) => {
            return Err(ApiError::new(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                format!(
                    "Content-Type {other:?}: send the calibration as text/plain (or as JSON, \
                     YAML or XML)"
                ),
            ))
        }
    }
    let limit = (omniwarp::io::ocamcalib::MAX_FILE_BYTES as usize).min(s.limits.max_body_bytes);
    // At most MAX_PUTS bodies in memory; the others wait their turn (within the time limit).
    let _permit = s
        .puts
        .acquire()
        .await
        .map_err(|_| ApiError::new(StatusCode::SERVICE_UNAVAILABLE, "shutting down"))?;
    let bytes = read_body(&headers, body, limit).await?;
    let text = String::from_utf8(bytes.to_vec()).map_err(|e| {
        ApiError::bad(format!(
            "the calibration is not UTF-8 text (invalid at byte {})",
            e.utf8_error().valid_up_to()
        ))
    })?;
    let s2 = s.clone();
    let id2 = id.clone();
    let (model, created) = blocking(move || s2.store.put(&id2, &text)).await??;
    s.cache.remove_camera(&id);
    tracing::info!(
        "camera {id} {}",
        if created { "created" } else { "replaced" }
    );
    let status = if created {
        StatusCode::CREATED
    } else {
        StatusCode::OK
    };
    Ok((
        status,
        Json(PutResult {
            id,
            width: model.width(),
            height: model.height(),
            created,
        }),
    )
        .into_response())
}

/// Removes a camera.
#[utoipa::path(delete, path = "/v1/cameras/{id}", tag = "cameras",
    params(("id" = String, Path, description = "Camera id, [A-Za-z0-9_-]{1,64}")),
    responses(
        (status = 204, description = "Removed"),
        (status = 400, description = "Malformed id", body = ErrorBody),
        (status = 404, description = "No such camera", body = ErrorBody),
    ))]
async fn delete_camera(
    State(s): State<Arc<AppState>>,
    path: Result<Path<String>, PathRejection>,
) -> ApiResult<StatusCode> {
    let id = camera_id(path)?;
    let s2 = s.clone();
    let id2 = id.clone();
    blocking(move || s2.store.delete(&id2)).await??;
    s.cache.remove_camera(&id);
    tracing::info!("camera {id} deleted");
    Ok(StatusCode::NO_CONTENT)
}

/// The view query parameters, for the OpenAPI document (parsed by the CLI's own options: the
/// same names without `--`; see `omniwarp undistort --help`).
#[derive(Debug, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
#[allow(dead_code)] // documentation only
pub struct ViewParams {
    /// perspective (default), cylindrical, equirect, panoramic or camera.
    view: Option<String>,
    /// Perspective: OCamCalib zoom factor (focal length W/sf); default 4.
    sf: Option<f64>,
    /// Perspective / cylindrical: horizontal field of view, degrees.
    hfov: Option<f64>,
    /// Perspective / cylindrical: vertical field of view, degrees.
    vfov: Option<f64>,
    /// Perspective / cylindrical: focal length in pixels.
    focal: Option<f64>,
    /// Perspective: fx,fy,cx,cy[,skew].
    k: Option<String>,
    /// Perspective / cylindrical: valid or all.
    fit: Option<String>,
    /// Perspective / cylindrical: 0 (valid) .. 1 (all).
    balance: Option<f64>,
    /// Yaw in degrees (> 0 turns left).
    yaw: Option<f64>,
    /// Pitch in degrees (> 0 looks down).
    pitch: Option<f64>,
    /// Roll in degrees (> 0 rolls right).
    roll: Option<f64>,
    /// Rotation vector x,y,z in radians instead of yaw/pitch/roll.
    rotvec: Option<String>,
    /// Equirect: longitude window MIN,MAX in degrees.
    lon: Option<String>,
    /// Equirect: latitude window MIN,MAX in degrees.
    lat: Option<String>,
    /// Panoramic: inner radius, pixels.
    rmin: Option<f64>,
    /// Panoramic: outer radius, pixels.
    rmax: Option<f64>,
    /// Camera: the id of another stored camera; the output is what it would see (404 if none).
    view_camera: Option<String>,
    /// Output size WxH (default: the calibration's image size).
    size: Option<String>,
    /// invpol (default) or exact.
    method: Option<String>,
}

/// The sampling query parameters of `/undistort`, for the OpenAPI document.
#[derive(Debug, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
#[allow(dead_code)] // documentation only
pub struct SampleParams {
    /// nearest, bilinear (default) or bicubic.
    interp: Option<String>,
    /// constant (default), replicate, reflect or transparent.
    border: Option<String>,
    /// The constant border value: one number, or 3 or 4 comma-separated.
    fill: Option<String>,
    /// The response's format: png (default), jpeg or tiff.
    format: Option<String>,
    /// true: decode a truncated or corrupt JPEG anyway (libjpeg fills the missing part with
    /// grey) and say what was wrong in the `x-omniwarp-warning` response header; default false:
    /// such an upload is a 400.
    allow_truncated: Option<bool>,
}

/// Undistorts an image of the camera into the view of the query.
#[utoipa::path(post, path = "/v1/cameras/{id}/undistort", tag = "work",
    params(("id" = String, Path, description = "Camera id"), ViewParams, SampleParams),
    request_body(description = "The fisheye image, of the calibration's size",
        content(("image/png"), ("image/jpeg"), ("image/tiff"), ("application/octet-stream"))),
    responses(
        (status = 200, description = "The undistorted image",
            content(("image/png"), ("image/jpeg"), ("image/tiff"))),
        (status = 400, description = "Malformed id or query, corrupt image", body = ErrorBody),
        (status = 404, description = "No such camera", body = ErrorBody),
        (status = 413, description = "Body or image too large", body = ErrorBody),
        (status = 415, description = "Wrong Content-Type", body = ErrorBody),
        (status = 422, description = "Image size is not the calibration's, or the format cannot hold the pixels", body = ErrorBody),
        (status = 503, description = "Queue full or shutting down (Retry-After)", body = ErrorBody),
        (status = 504, description = "Time limit", body = ErrorBody),
    ))]
async fn undistort(
    State(s): State<Arc<AppState>>,
    path: Result<Path<String>, PathRejection>,
    q: Result<Query<Vec<(String, String)>>, QueryRejection>,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Response> {
    let id = camera_id(path)?;
    let pairs = query_pairs(q)?;
    check_query_size(&pairs, s.limits.max_output_pixels)?;
    let q = query::undistort(&pairs).map_err(ApiError::bad)?;
    let camera = load_camera(&s, &id).await?;
    let q = resolve_target(&s, q).await?;
    let (view, q) = resolve_view(q, &camera).await?;
    check_output(view.width, view.height, s.limits.max_output_pixels)?;
    let declared = declared_format(&headers)?;
    if declared_length(&headers)
        .is_some_and(|n| n > (s.limits.max_body_bytes as u64).saturating_add(DRAIN_BYTES))
    {
        // Refused before a slot is taken or a byte read.
        return Err(body_too_large(s.limits.max_body_bytes));
    }
    // The slot before the body: a refused upload is answered at once, unread.
    let slot = admit(&s)?;
    let body = read_body(&headers, body, s.limits.max_body_bytes).await?;
    let format = upload_format(declared, &body)?;
    check_dimensions(&body, format, &camera.model, s.limits.max_pixels)?;
    let opts = q.sample;
    let (out_format, projection) = (q.format, q.view.method);
    let read = omniwarp::io::image::ReadOptions {
        allow_truncated: q.allow_truncated,
    };
    let (bytes, hit, warning) = run_job(&s, slot, move |s, c| -> ApiResult<(Vec<u8>, bool, _)> {
        stage(c)?;
        let (plan, hit) = plan_for(s, &id, &camera, &view, projection)?;
        stage(c)?;
        let src = omniwarp::io::image::decode_bytes_with(&body, "upload", &read)
            .map_err(|e| ApiError::bad(format!("corrupt image: {e}")))?;
        drop(body);
        opts.validate(src.image.format)
            .map_err(|e| ApiError::bad(format!("fill: {e}")))?;
        stage(c)?;
        let start = Instant::now();
        let out = plan
            .run_with(&src.image, &opts)
            .map_err(|e| ApiError::internal(format!("undistorting: {e}")))?;
        s.metrics
            .record_backend("remap", start.elapsed().as_secs_f64());
        let (layout, warning) = (src.layout, src.warning.clone());
        drop((src, plan));
        stage(c)?;
        let bytes =
            omniwarp::io::image::encode_as(&out, out_format.image_format(), "response", layout)
                .map_err(|e| ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, e.to_string()))?;
        Ok((bytes, hit, warning))
    })
    .await??;
    let mime = match out_format.image_format() {
        ImageFormat::Jpeg => "image/jpeg",
        ImageFormat::Tiff => "image/tiff",
        _ => "image/png",
    };
    let mut response = ([(header::CONTENT_TYPE, mime), cache_header(hit)], bytes).into_response();
    if let Some(w) = warning {
        response.headers_mut().insert(
            header::HeaderName::from_static("x-omniwarp-warning"),
            warning_value(&w),
        );
    }
    Ok(response)
}

/// A warning as a header value: printable ASCII only (anything else becomes `?`), at most
/// 512 bytes.
fn warning_value(w: &str) -> header::HeaderValue {
    let clean: String = w
        .chars()
        .map(|c| if (' '..='~').contains(&c) { c } else { '?' })
        .take(512)
        .collect();
    header::HeaderValue::from_str(&clean)
        .unwrap_or_else(|_| header::HeaderValue::from_static("damaged image decoded anyway"))
}

/// The remap LUT of the view, as NumPy `.npy` float32 (H, W, 2): mapx, mapy.
#[utoipa::path(post, path = "/v1/cameras/{id}/lut", tag = "work",
    params(("id" = String, Path, description = "Camera id"), ViewParams),
    responses(
        (status = 200, description = "The .npy file", content_type = "application/octet-stream"),
        (status = 400, description = "Malformed id or query", body = ErrorBody),
        (status = 404, description = "No such camera", body = ErrorBody),
        (status = 503, description = "Queue full or shutting down (Retry-After)", body = ErrorBody),
        (status = 504, description = "Time limit", body = ErrorBody),
    ))]
async fn lut(
    State(s): State<Arc<AppState>>,
    path: Result<Path<String>, PathRejection>,
    q: Result<Query<Vec<(String, String)>>, QueryRejection>,
) -> ApiResult<Response> {
    let id = camera_id(path)?;
    let pairs = query_pairs(q)?;
    check_query_size(&pairs, s.limits.max_output_pixels)?;
    let view_args = query::lut(&pairs).map_err(ApiError::bad)?;
    let camera = load_camera(&s, &id).await?;
    let view_args = resolve_target(&s, view_args).await?;
    let (view, view_args) = resolve_view(view_args, &camera).await?;
    check_output(view.width, view.height, s.limits.max_output_pixels)?;
    let projection = view_args.method;
    let id2 = id.clone();
    let slot = admit(&s)?;
    let (bytes, hit) = run_job(&s, slot, move |s, c| -> ApiResult<(Vec<u8>, bool)> {
        stage(c)?;
        let (plan, hit) = plan_for(s, &id2, &camera, &view, projection)?;
        stage(c)?;
        let lut = plan
            .lut()
            .map_err(|e| ApiError::internal(format!("computing the LUT: {e}")))?;
        let bytes =
            omniwarp::io::npy::encode_lut(lut).map_err(|e| ApiError::internal(e.to_string()))?;
        Ok((bytes, hit))
    })
    .await??;
    let disposition = format!("attachment; filename=\"{id}.npy\"");
    let mut r = (
        [
            (header::CONTENT_TYPE, "application/octet-stream"),
            cache_header(hit),
        ],
        bytes,
    )
        .into_response();
    if let Ok(v) = HeaderValue::from_str(&disposition) {
        r.headers_mut().insert(header::CONTENT_DISPOSITION, v);
    }
    Ok(r)
}

/// The route table the OpenAPI document is built from.
#[derive(utoipa::OpenApi)]
#[openapi(
    info(
        title = "omniwarp serve",
        description = "Fisheye (OCamCalib) undistortion as a service: cameras are calibration files in one directory; images in, undistorted images or LUTs out."
    ),
    paths(
        healthz,
        readyz,
        metrics,
        openapi,
        list_cameras,
        get_camera,
        put_camera,
        delete_camera,
        undistort,
        lut
    ),
    components(schemas(ErrorBody, CameraList, CameraSummary, CameraInfo, PutResult))
)]
pub struct ApiDoc;
