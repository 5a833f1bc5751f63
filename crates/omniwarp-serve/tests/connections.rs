//! Connection-level behaviour (issue 11: items 4, 5, 13, 14), in process: the crate's own
//! accept loop ([`omniwarp_serve::Service::serve`]) on a loopback listener, spoken to over raw
//! TCP where the protocol is the point.

mod common;

use std::io::Write;
use std::time::{Duration, Instant};

use axum::http::StatusCode;
use common::*;
use omniwarp_serve::Config;

#[test]
fn lut_with_a_body_is_answered_not_reset() -> TestResult {
    // Item 13: the route takes no body; one sent anyway is read and discarded after the
    // answer, so the client reads the answer (no "connection reset") and the connection stays.
    let dir = tmp_dir("lutbody");
    let s = Server::start(config(&dir))?;
    expect_http(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    let body = vec![7u8; 1 << 20];
    for i in 0..20 {
        let r = s
            .client
            .post(s.url("/v1/cameras/cam/lut?size=16x16"))
            .header("content-type", "application/octet-stream")
            .body(body.clone())
            .send()
            .map_err(|e| format!("request {i}: {e}"))?;
        expect_http(r, StatusCode::OK, "")?;
        // An early error with a body is not reset either.
        let r = s
            .client
            .post(s.url("/v1/cameras/nosuch/lut"))
            .body(body.clone())
            .send()
            .map_err(|e| format!("request {i} (404): {e}"))?;
        expect_http(r, StatusCode::NOT_FOUND, "no such camera")?;
    }
    // Over raw TCP: the answer, then the connection still serves a second request.
    let mut c = s.connect()?;
    let req = format!(
        "POST /v1/cameras/cam/lut?size=8x8 HTTP/1.1\r\nHost: x\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    c.write_all(req.as_bytes())?;
    c.write_all(&body)?;
    let (status, _, _) = read_response(&mut c)?;
    c.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")?;
    let (status2, _, _) = read_response(&mut c)?;
    if (status, status2) != (200, 200) {
        return Err(format!("statuses {status} {status2}").into());
    }
    Ok(())
}

#[test]
fn protocol_errors_have_json_bodies() -> TestResult {
    // Item 14: the errors hyper answers itself (malformed framing, 414, 431) are JSON too.
    let dir = tmp_dir("protoerr");
    let s = Server::start(config(&dir))?;
    let long_uri = format!("GET /{} HTTP/1.1\r\nHost: x\r\n\r\n", "a".repeat(70_000));
    let big_head = format!(
        "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Big: {}\r\n\r\n",
        "a".repeat(300_000)
    );
    let many = format!(
        "GET /healthz HTTP/1.1\r\nHost: x\r\n{}\r\n",
        "X-A: b\r\n".repeat(200)
    );
    let cases: [(&str, &str, u16, &str); 6] = [
        (
            "two Content-Length",
            "POST /v1/cameras/a/lut HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\nContent-Length: 6\r\n\r\nhello!",
            400,
            "malformed",
        ),
        (
            "negative Content-Length",
            "POST /v1/cameras/a/lut HTTP/1.1\r\nHost: x\r\nContent-Length: -1\r\n\r\n",
            400,
            "malformed",
        ),
        ("garbage", "NOT HTTP AT ALL\r\n\r\n", 400, "malformed"),
        ("long URI", &long_uri, 414, "URI"),
        ("big head", &big_head, 431, "too large"),
        ("many headers", &many, 431, "too large"),
    ];
    for (what, req, want, needle) in cases {
        let mut c = s.connect()?;
        c.write_all(req.as_bytes())?;
        let (status, head, body) = read_response(&mut c).map_err(|e| format!("{what}: {e}"))?;
        let msg = json_error(&head, &body).map_err(|e| format!("{what}: {e}"))?;
        if status != want || !msg.contains(needle) {
            return Err(
                format!("{what}: {status} {msg:?}, expected {want} with {needle:?}").into(),
            );
        }
    }
    s.get("/healthz")?;
    Ok(())
}

#[test]
fn slow_and_idle_connections_are_closed() -> TestResult {
    // Item 4: half-sent heads (silent, or one byte every 100 ms) are closed after the header
    // timeout; a keep-alive connection after the keep-alive time.
    let dir = tmp_dir("slowloris");
    let s = Server::start(Config {
        header_timeout: Duration::from_millis(600),
        keep_alive: Duration::from_millis(400),
        ..config(&dir)
    })?;
    let mut silent = Vec::new();
    for _ in 0..50 {
        let mut c = s.connect()?;
        c.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")?;
        silent.push(c);
    }
    let mut trickle = s.connect()?;
    let mut writer = trickle.try_clone()?;
    let start = Instant::now();
    let trickler = std::thread::spawn(move || {
        // 60 bytes at one every 100 ms: 6 s, ten times the header timeout.
        for b in format!(
            "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: {}",
            "a".repeat(28)
        )
        .bytes()
        {
            if writer.write_all(&[b]).is_err() {
                return;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    });
    let trickle_closed = wait_closed(&mut trickle, Duration::from_secs(3))
        .map_err(|e| format!("trickling head: {e}"))?;
    let _ = trickler.join();
    if trickle_closed > Duration::from_millis(2000) {
        return Err(format!("the trickling head was closed after {trickle_closed:?}").into());
    }
    if start.elapsed() > Duration::from_secs(10) {
        return Err("slow".into());
    }
    for (i, c) in silent.iter_mut().enumerate() {
        wait_closed(c, Duration::from_secs(3)).map_err(|e| format!("silent {i}: {e}"))?;
    }
    // Keep-alive: one request answered, then closed when idle.
    let mut ka = s.connect()?;
    ka.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")?;
    let (status, _, _) = read_response(&mut ka)?;
    let idle = wait_closed(&mut ka, Duration::from_secs(3))?;
    if status != 200 || idle < Duration::from_millis(300) {
        return Err(format!("keep-alive: {status}, closed after {idle:?}").into());
    }
    eprintln!("trickling head closed after {trickle_closed:?}, idle keep-alive after {idle:?}");
    s.get("/healthz")?;
    Ok(())
}

#[test]
fn healthz_answers_while_idle_connections_are_held() -> TestResult {
    // Item 4: at the connection limit, a new connection closes the longest-idle one; when
    // every open one is busy it gets a JSON 503. (Running out of file descriptors first, with
    // `ulimit -n`, is a property of the process: crates/omniwarp-cli/tests/serve.rs.)
    let dir = tmp_dir("maxconn");
    let s = Server::start(Config {
        max_connections: 20,
        ..config(&dir)
    })?;
    let mut idle = Vec::new();
    for i in 0..100 {
        let mut c = s.connect()?;
        if i % 2 == 0 {
            c.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")?;
        }
        idle.push(c);
    }
    for _ in 0..5 {
        let t = Instant::now();
        let mut c = s.connect()?;
        c.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")?;
        let (status, _, _) = read_response(&mut c)?;
        if status != 200 || t.elapsed() > Duration::from_secs(2) {
            return Err(format!("healthz {status} after {:?}", t.elapsed()).into());
        }
    }
    let open = s.metric("omniwarp_connections_open ")?;
    let reaped = s.metric("omniwarp_connections_reaped_total")?;
    if open > 20.0 || reaped < 80.0 {
        return Err(format!("{open} open, {reaped} reaped").into());
    }
    drop(idle);

    // Every connection busy: a JSON 503. The one worker is held by the test; two requests
    // wait for it on their own connections.
    let dir = tmp_dir("maxconn-busy");
    let s = Server::start(Config {
        max_connections: 2,
        workers: 1,
        ..config(&dir)
    })?;
    expect_http(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    let busy = Busy::hold(&s.service, 1)?;
    let waiting: Vec<_> = (0..2)
        .map(|_| -> Res<_> {
            let url = s.url("/v1/cameras/cam/undistort?size=16x16");
            let body = png(&test_image()?)?;
            Ok(std::thread::spawn(move || -> Res<u16> {
                // Its own client: a new connection (the first closes the idle PUT one).
                Ok(reqwest::blocking::Client::new()
                    .post(url)
                    .header("content-type", "image/png")
                    .body(body)
                    .send()?
                    .status()
                    .as_u16())
            }))
        })
        .collect::<Res<_>>()?;
    let start = Instant::now();
    while s
        .service
        .queue()
        .stats
        .waiting
        .load(std::sync::atomic::Ordering::SeqCst)
        < 2
    {
        if start.elapsed() > WAIT {
            return Err("the two requests did not queue".into());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut c = s.connect()?;
    c.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")?;
    let (status, head, body) = read_response(&mut c)?;
    let msg = json_error(&head, &body)?;
    if status != 503 || !msg.contains("too many connections") {
        return Err(format!("{status} {msg:?}").into());
    }
    let busy_rt = tokio::runtime::Builder::new_current_thread().build()?;
    busy_rt.block_on(busy.release())?;
    for h in waiting {
        let status = h.join().map_err(|_| "a request thread panicked")??;
        if status != 200 {
            return Err(format!("a busy request got {status}").into());
        }
    }
    Ok(())
}

#[test]
fn reaping_never_cuts_an_answer_short() -> TestResult {
    // Item 4: a connection whose answer is still being written (here a 16 MB LUT its client
    // does not read yet) is not idle: at the limit, a new connection is refused rather than
    // the answer cut short.
    let dir = tmp_dir("noreap");
    let s = Server::start(Config {
        max_connections: 1,
        ..config(&dir)
    })?;
    expect_http(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    // The PUT's keep-alive connection is idle: the raw one below closes it.
    use std::io::Read;
    let mut a = s.connect()?;
    a.write_all(b"POST /v1/cameras/cam/lut?size=2000x1000 HTTP/1.1\r\nHost: x\r\n\r\n")?;
    // Let the answer fill the socket buffers.
    std::thread::sleep(Duration::from_millis(1500));
    let mut b = s.connect()?;
    b.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")?;
    let (status, head, body) = read_response(&mut b)?;
    let msg = json_error(&head, &body)?;
    if status != 503 || !msg.contains("too many connections") {
        return Err(format!("the second connection got {status} {msg:?}").into());
    }
    let (status, _, lut) = read_response(&mut a)?;
    // 2000 x 1000 x 2 float32 and the .npy header.
    if status != 200 || lut.len() < 16_000_000 {
        return Err(format!("the LUT: {status}, {} bytes", lut.len()).into());
    }
    let mut rest = Vec::new();
    a.set_read_timeout(Some(Duration::from_millis(200)))?;
    let _ = a.read_to_end(&mut rest);
    Ok(())
}

#[test]
fn the_drain_accepts_then_ends_despite_a_half_sent_head() -> TestResult {
    // Item 5, in process: after the stop, the listener still accepts for the drain time and
    // /readyz says 503 with `Connection: close`; then the loop returns, well before the 10 s
    // header timeout a half-sent head would otherwise take. (The same through SIGTERM and the
    // process's exit status: crates/omniwarp-cli/tests/serve.rs.)
    let dir = tmp_dir("drain");
    let mut s = Server::start(Config {
        drain: Duration::from_millis(1500),
        header_timeout: Duration::from_millis(10_000),
        ..config(&dir)
    })?;
    let mut half = s.connect()?;
    half.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")?;
    s.stop();
    let t = Instant::now();
    std::thread::sleep(Duration::from_millis(200));
    let mut c = s.connect()?;
    c.write_all(b"GET /readyz HTTP/1.1\r\nHost: x\r\n\r\n")?;
    let (status, head, body) = read_response(&mut c)?;
    let msg = json_error(&head, &body)?;
    if status != 503 || !msg.contains("shutting down") || !head.contains("connection: close") {
        return Err(format!("readyz during the drain: {status} {msg:?} {head:?}").into());
    }
    expect_http(s.get("/healthz")?, StatusCode::OK, "")?;
    while !s.stopped() {
        if t.elapsed() > WAIT {
            return Err("the accept loop did not return after the stop".into());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let took = t.elapsed();
    if took > Duration::from_millis(4000) || took < Duration::from_millis(1400) {
        return Err(format!("the loop returned after {took:?}").into());
    }
    wait_closed(&mut half, Duration::from_secs(1))?;
    if s.get("/healthz").is_ok() {
        return Err("still answering after the drain".into());
    }
    eprintln!("returned {took:?} after the stop (drain 1.5 s, header timeout 10 s)");
    Ok(())
}

#[test]
fn serve_runs_until_its_shutdown_future() -> TestResult {
    // `omniwarp_serve::serve`: the whole life in one call (start, serve, drain, stop the
    // workers), ended by the future it is given.
    let dir = tmp_dir("serve-fn");
    let listener = std::net::TcpListener::bind("127.0.0.1:0")?;
    listener.set_nonblocking(true)?;
    let addr = listener.local_addr()?;
    let (stop, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let config = Config {
        drain: Duration::ZERO,
        ..config(&dir)
    };
    let server = std::thread::spawn(move || {
        rt.block_on(async move {
            let listener = tokio::net::TcpListener::from_std(listener)?;
            omniwarp_serve::serve(listener, config, async {
                let _ = stop_rx.await;
            })
            .await?;
            Res::Ok(())
        })
    });
    let r = reqwest::blocking::get(format!("http://{addr}/healthz"))?;
    expect_http(r, StatusCode::OK, "")?;
    let _ = stop.send(());
    let t = Instant::now();
    while !server.is_finished() {
        if t.elapsed() > WAIT {
            return Err("serve did not return after its shutdown future".into());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    server.join().map_err(|_| "the server thread panicked")??;
    if reqwest::blocking::get(format!("http://{addr}/healthz")).is_ok() {
        return Err("still answering after serve returned".into());
    }
    Ok(())
}
