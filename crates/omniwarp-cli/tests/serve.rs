//! `omniwarp serve` as a process: what only the binary can show (its exit status and its one
//! `error:` line at start-up, SIGTERM draining then exit 0, cameras kept across a kill -9 and a
//! restart, the temporaries a kill -9 leaves, running out of file descriptors under
//! `ulimit -n`). The routes and the connections are tested in process in
//! crates/omniwarp-serve/tests/.

mod common;
// The fixtures shared with the service crate's own tests.
#[path = "../../omniwarp-serve/tests/common/fixtures.rs"]
mod fixtures;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use reqwest::blocking::{Client, Response};
use reqwest::StatusCode;

use common::cli::BIN;
use fixtures::*;

/// The running binary; killed when dropped.
struct Server {
    child: Child,
    base: String,
    client: Client,
}

impl Server {
    fn start(dir: &Path, extra: &[&str]) -> Res<Server> {
        Self::start_limited(dir, extra, None)
    }

    /// `start`, with the file descriptor limit (`ulimit -n`) set to `nofile` when given.
    fn start_limited(dir: &Path, extra: &[&str], nofile: Option<u32>) -> Res<Server> {
        // The native backend unless the test names one (no GPU start-up in most tests).
        let backend: &[&str] = if extra.contains(&"--backend") {
            &[]
        } else {
            &["--backend", "native"]
        };
        let mut cmd = match nofile {
            Some(n) => {
                let mut c = Command::new("sh");
                c.arg("-c")
                    .arg(format!("ulimit -n {n} && exec \"$0\" \"$@\""))
                    .arg(BIN);
                c
            }
            None => Command::new(BIN),
        };
        let mut child = cmd
            .args(["serve", "--addr", "127.0.0.1:0"])
            .args(backend)
            .arg("--calib-dir")
            .arg(dir)
            .args(["--log-level", "warn"])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()?;
        let stdout = child.stdout.take().ok_or("no stdout")?;
        let mut line = String::new();
        BufReader::new(stdout).read_line(&mut line)?;
        let Some(addr) = line.trim().strip_prefix("listening on ") else {
            let status = child.wait()?;
            return Err(format!("first stdout line {line:?} (exit {status})").into());
        };
        let client = Client::builder().timeout(Duration::from_secs(60)).build()?;
        Ok(Server {
            child,
            base: addr.to_string(),
            client,
        })
    }

    fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    fn get(&self, path: &str) -> Res<Response> {
        Ok(self.client.get(self.url(path)).send()?)
    }

    fn put_camera(&self, id: &str, text: &str) -> Res<Response> {
        Ok(self
            .client
            .put(self.url(&format!("/v1/cameras/{id}")))
            .header("content-type", "text/plain")
            .body(text.to_string())
            .send()?)
    }

    /// A metric's value (the first sample whose name and labels start with `prefix`).
    fn metric(&self, prefix: &str) -> Res<f64> {
        let text = self.get("/metrics")?.text()?;
        let line = text
            .lines()
            .find(|l| l.starts_with(prefix))
            .ok_or_else(|| format!("no metric {prefix:?} in:\n{text}"))?;
        Ok(line.rsplit(' ').next().unwrap_or_default().parse()?)
    }

    /// Waits until `metric` reaches `value`.
    fn wait_metric(&self, metric: &str, value: f64) -> TestResult {
        let start = Instant::now();
        while self.metric(metric)? != value {
            if start.elapsed() > WAIT {
                return Err(format!("{metric} did not reach {value}").into());
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(())
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Checks the status; an error answer must be JSON `{ "error": ... }` containing `needle`.
/// Returns the body.
fn expect(r: Response, status: StatusCode, needle: &str) -> Res<Vec<u8>> {
    let got = r.status();
    let ctype = r
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default()
        .to_string();
    let body = r.bytes()?.to_vec();
    let text = String::from_utf8_lossy(&body).into_owned();
    if got != status {
        return Err(format!("status {got}, expected {status}: {text}").into());
    }
    if status.is_client_error() || status.is_server_error() {
        if !ctype.starts_with("application/json") {
            return Err(format!("error with Content-Type {ctype:?}: {text}").into());
        }
        let v: serde_json::Value = serde_json::from_slice(&body)?;
        let msg = v["error"]
            .as_str()
            .ok_or(format!("no error field: {text}"))?;
        if !msg.contains(needle) {
            return Err(format!("error {msg:?} should contain {needle:?}").into());
        }
    }
    Ok(body)
}

/// A new loopback connection with read/write timeouts.
fn connect(s: &Server) -> Res<std::net::TcpStream> {
    let stream = std::net::TcpStream::connect(addr(s)?)?;
    stream.set_read_timeout(Some(WAIT))?;
    stream.set_write_timeout(Some(WAIT))?;
    Ok(stream)
}

/// The server's address, `127.0.0.1:PORT`.
fn addr(s: &Server) -> Res<String> {
    Ok(s.base.strip_prefix("http://").ok_or("base")?.to_string())
}

#[test]
fn startup_errors_exit_1_with_one_error_line() -> TestResult {
    let dir = tmp_dir("startup");
    let s = Server::start(&dir, &[])?;
    let taken = s.base.strip_prefix("http://").ok_or("base")?.to_string();
    let not_dir = dir.join("file");
    std::fs::write(&not_dir, "x")?;
    for (args, needle) in [
        (vec!["--addr", taken.as_str()], "cannot listen on"),
        (
            vec!["--calib-dir", not_dir.to_str().ok_or("path")?],
            "not a directory",
        ),
    ] {
        let out = Command::new(BIN)
            .args(["serve", "--backend", "native", "--log-level", "error"])
            .args(if args[0] == "--addr" {
                vec!["--calib-dir", dir.to_str().ok_or("path")?]
            } else {
                vec![]
            })
            .args(&args)
            .output()?;
        let err = String::from_utf8_lossy(&out.stderr);
        let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error: ")).collect();
        if out.status.code() != Some(1) || errors.len() != 1 || !errors[0].contains(needle) {
            return Err(format!("{args:?}: exit {:?}, stderr {err:?}", out.status.code()).into());
        }
    }
    Ok(())
}

#[test]
fn restart_keeps_every_acknowledged_camera() -> TestResult {
    let dir = tmp_dir("restart");
    let ids = ["a", "b-1", "c_2", "D3", "e"];
    {
        let mut s = Server::start(&dir, &[])?;
        for (i, id) in ids.iter().enumerate() {
            expect(
                s.put_camera(id, &small_calib(i as f64)?)?,
                StatusCode::CREATED,
                "",
            )?;
        }
        // No goodbye: SIGKILL right after the last acknowledgement.
        s.child.kill()?;
        s.child.wait()?;
    }
    // A stray temporary file (as a crash mid-write would leave) is not a camera.
    std::fs::write(dir.join(".x.txt.tmp-1-2-3"), "partial")?;
    let s = Server::start(&dir, &[])?;
    let list: serde_json::Value =
        serde_json::from_slice(&expect(s.get("/v1/cameras")?, StatusCode::OK, "")?)?;
    let got: Vec<&str> = list["cameras"]
        .as_array()
        .ok_or("cameras")?
        .iter()
        .filter_map(|c| c["id"].as_str())
        .collect();
    let mut want = ids.to_vec();
    want.sort();
    if got != want {
        return Err(format!("after restart {got:?}, expected {want:?}").into());
    }
    for (i, id) in ids.iter().enumerate() {
        let text = s
            .client
            .get(s.url(&format!("/v1/cameras/{id}")))
            .header("accept", "text/plain")
            .send()?
            .text()?;
        if text != small_calib(i as f64)? {
            return Err(format!("camera {id} changed across the restart").into());
        }
    }
    Ok(())
}

#[cfg(unix)]
#[test]
fn sigterm_finishes_the_request_in_flight() -> TestResult {
    // The request in flight is an upload still being sent when SIGTERM comes: it is answered
    // in full, then the process exits 0.
    let dir = tmp_dir("sigterm");
    let mut s = Server::start(&dir, &[])?;
    expect(
        s.put_camera("cam", &small_calib(0.0)?)?,
        StatusCode::CREATED,
        "",
    )?;
    use std::io::Write;
    let body = png(&test_image()?)?;
    let mut c = connect(&s)?;
    write!(
        c,
        "POST /v1/cameras/cam/undistort?size=24x24 HTTP/1.1\r\nHost: x\r\n\
         Content-Type: image/png\r\nContent-Length: {}\r\n\r\n",
        body.len()
    )?;
    c.write_all(&body[..body.len() / 2])?;
    s.wait_metric("omniwarp_queue_admitted", 1.0)?;
    let kill = Command::new("kill")
        .args(["-TERM", &s.child.id().to_string()])
        .status()?;
    if !kill.success() {
        return Err("kill -TERM failed".into());
    }
    // The signal is taken (the drain has begun) before the rest of the body is sent.
    let start = Instant::now();
    while s.get("/readyz")?.status() != StatusCode::SERVICE_UNAVAILABLE {
        if start.elapsed() > WAIT {
            return Err("/readyz never said 503 after SIGTERM".into());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    c.write_all(&body[body.len() / 2..])?;
    let (status, _, answer) = read_response(&mut c)?;
    if status != 200 || decode(&answer)?.width != 24 {
        return Err(format!("the request in flight got {status}").into());
    }
    let code = loop {
        if let Some(st) = s.child.try_wait()? {
            break st.code();
        }
        if start.elapsed() > WAIT {
            return Err("the server did not exit after SIGTERM".into());
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    if code != Some(0) {
        return Err(format!("exit status {code:?} after SIGTERM").into());
    }
    if s.get("/healthz").is_ok() {
        return Err("still answering after shutdown".into());
    }
    Ok(())
}

#[test]
fn stale_temporaries_are_removed_at_start() -> TestResult {
    // Item 16: kill -9 during PUTs, then restart: no temporary left behind is a camera, and
    // those older than the stale age are removed at start (the age stands for the time a
    // restart takes; a younger one may be another replica's PUT in flight).
    let dir = tmp_dir("staletmp");
    let acknowledged = std::sync::Arc::new(std::sync::Mutex::new(Vec::<String>::new()));
    {
        let mut s = Server::start(&dir, &[])?;
        let writers: Vec<_> = (0..4)
            .map(|w| {
                let client = s.client.clone();
                let base = s.base.clone();
                let acked = acknowledged.clone();
                let calib = small_calib(w as f64)?;
                Ok(std::thread::spawn(move || {
                    for i in 0..10_000 {
                        let id = format!("w{w}-{}", i % 8);
                        match client
                            .put(format!("{base}/v1/cameras/{id}"))
                            .body(calib.clone())
                            .send()
                        {
                            Ok(r) if r.status().is_success() => {
                                acked.lock().map(|mut a| a.push(id)).ok();
                            }
                            _ => return,
                        }
                    }
                }))
            })
            .collect::<Res<Vec<_>>>()?;
        std::thread::sleep(Duration::from_millis(400));
        s.child.kill()?;
        s.child.wait()?;
        for w in writers {
            let _ = w.join();
        }
    }
    let old = std::time::SystemTime::now() - Duration::from_secs(3600);
    let mut leftovers = 0;
    for e in std::fs::read_dir(&dir)? {
        let e = e?;
        if e.file_name().to_string_lossy().contains(".tmp-") {
            std::fs::File::options()
                .write(true)
                .open(e.path())?
                .set_modified(old)?;
            leftovers += 1;
        }
    }
    // Planted: an old one (a crash an hour ago) and a fresh one (a PUT in flight elsewhere).
    let planted_old = dir.join(".x.txt.tmp-1-2-3");
    std::fs::write(&planted_old, "")?;
    std::fs::File::options()
        .write(true)
        .open(&planted_old)?
        .set_modified(old)?;
    let fresh = dir.join(".y.txt.tmp-4-5-6");
    std::fs::write(&fresh, "partial")?;
    eprintln!("{leftovers} temporaries left by kill -9");
    let s = Server::start(&dir, &[])?;
    let names: Vec<String> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    if names != [".y.txt.tmp-4-5-6".to_string()] {
        return Err(format!("temporaries after restart: {names:?}").into());
    }
    let list: serde_json::Value =
        serde_json::from_slice(&expect(s.get("/v1/cameras")?, StatusCode::OK, "")?)?;
    let listed: Vec<String> = list["cameras"]
        .as_array()
        .ok_or("cameras")?
        .iter()
        .map(|c| {
            if c.get("error").is_some() {
                Err(format!("an unusable camera is listed: {c}"))
            } else {
                Ok(c["id"].as_str().unwrap_or_default().to_string())
            }
        })
        .collect::<Result<_, _>>()?;
    let acked = acknowledged.lock().map_err(|_| "poisoned")?.clone();
    if acked.is_empty() {
        return Err("no PUT was acknowledged before the kill".into());
    }
    for id in &acked {
        if !listed.contains(id) {
            return Err(format!("acknowledged camera {id} lost").into());
        }
    }
    if listed
        .iter()
        .any(|id| id.contains("tmp") || id.starts_with('.'))
    {
        return Err(format!("a temporary is listed: {listed:?}").into());
    }
    Ok(())
}

#[cfg(unix)]
#[test]
fn sigterm_drains_then_exits_despite_a_half_sent_head() -> TestResult {
    // Item 5: during --drain-ms the listener still accepts and /readyz says 503; then the
    // process exits, well before the 10 s header timeout a half-sent head would otherwise
    // take.
    let dir = tmp_dir("drain");
    let mut s = Server::start(
        &dir,
        &["--drain-ms", "1500", "--header-timeout-ms", "10000"],
    )?;
    use std::io::Write;
    let mut half = connect(&s)?;
    half.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")?;
    let kill = Command::new("kill")
        .args(["-TERM", &s.child.id().to_string()])
        .status()?;
    if !kill.success() {
        return Err("kill -TERM failed".into());
    }
    let t = Instant::now();
    std::thread::sleep(Duration::from_millis(200));
    let mut c = connect(&s)?;
    c.write_all(b"GET /readyz HTTP/1.1\r\nHost: x\r\n\r\n")?;
    let (status, head, body) = read_response(&mut c)?;
    let msg = json_error(&head, &body)?;
    if status != 503 || !msg.contains("shutting down") || !head.contains("connection: close") {
        return Err(format!("readyz during the drain: {status} {msg:?} {head:?}").into());
    }
    expect(s.get("/healthz")?, StatusCode::OK, "")?;
    let code = loop {
        if let Some(st) = s.child.try_wait()? {
            break st.code();
        }
        if t.elapsed() > WAIT {
            return Err("the server did not exit after SIGTERM".into());
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let took = t.elapsed();
    if code != Some(0) || took > Duration::from_millis(4000) || took < Duration::from_millis(1400) {
        return Err(format!("exit {code:?} after {took:?}").into());
    }
    wait_closed(&mut half, Duration::from_secs(1))?;
    eprintln!("exited {took:?} after SIGTERM (drain 1.5 s, header timeout 10 s)");
    Ok(())
}

/// The case: `ulimit -n 256` and 300 idle connections, with the default (larger)
/// --max-connections: descriptors run out first, and idle connections are closed then.
#[cfg(unix)]
#[test]
fn out_of_file_descriptors_closes_idle_connections() -> TestResult {
    use std::io::Write;
    let dir = tmp_dir("maxconn-fds");
    let s = Server::start_limited(&dir, &[], Some(256))?;
    let mut idle = Vec::new();
    for _ in 0..300 {
        idle.push(connect(&s)?);
    }
    for _ in 0..5 {
        let t = Instant::now();
        let mut c = connect(&s)?;
        c.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")?;
        let (status, _, _) = read_response(&mut c)?;
        if status != 200 || t.elapsed() > Duration::from_secs(2) {
            return Err(format!("ulimit 256: healthz {status} after {:?}", t.elapsed()).into());
        }
    }
    drop(idle);
    Ok(())
}

/// `kill -SIG pid`.
#[cfg(unix)]
fn send_signal(child: &Child, sig: &str) -> TestResult {
    let st = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()?;
    if !st.success() {
        return Err(format!("kill {sig}: {st}").into());
    }
    Ok(())
}

#[cfg(unix)]
#[test]
fn tokens_reload_on_sighup_and_logs_are_json_with_the_request_id_and_no_token() -> TestResult {
    let dir = tmp_dir("sighup");
    let token_dir = tmp_dir("sighup-tokens");
    let tokens = token_dir.join("tokens.txt");

    // An empty token file stops the start, with one error line naming it.
    std::fs::write(&tokens, "# none yet\n")?;
    let out = Command::new(BIN)
        .args(["serve", "--addr", "127.0.0.1:0", "--backend", "native"])
        .arg("--calib-dir")
        .arg(&dir)
        .arg("--auth-token-file")
        .arg(&tokens)
        .output()?;
    let err = String::from_utf8_lossy(&out.stderr);
    if out.status.code() != Some(1)
        || !err
            .lines()
            .any(|l| l.starts_with("error: ") && l.contains("tokens.txt"))
    {
        return Err(format!("empty token file: exit {:?}, {err}", out.status.code()).into());
    }

    std::fs::write(&tokens, "old-s3cret\n")?;
    let mut child = Command::new(BIN)
        .args(["serve", "--addr", "127.0.0.1:0", "--backend", "native"])
        .args(["--log-level", "info", "--log-format", "json"])
        .arg("--calib-dir")
        .arg(&dir)
        .arg("--auth-token-file")
        .arg(&tokens)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()?;
    let logged = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
    let reader = {
        let mut stderr = child.stderr.take().ok_or("stderr")?;
        let logged = logged.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n) = std::io::Read::read(&mut stderr, &mut buf) {
                if n == 0 {
                    break;
                }
                logged
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .push_str(&String::from_utf8_lossy(&buf[..n]));
            }
        })
    };
    let mut line = String::new();
    BufReader::new(child.stdout.take().ok_or("stdout")?).read_line(&mut line)?;
    let base = line
        .trim()
        .strip_prefix("listening on ")
        .ok_or(format!("first line {line:?}"))?
        .to_string();
    let client = Client::builder().timeout(WAIT).build()?;
    let get = |tok: &str| -> Res<Response> {
        Ok(client
            .get(format!("{base}/v1/cameras"))
            .header("authorization", format!("Bearer {tok}"))
            .send()?)
    };
    let r = client
        .put(format!("{base}/v1/cameras/cam"))
        .header("authorization", "Bearer old-s3cret")
        .header("x-request-id", "rid-put-1")
        .body(small_calib(0.0)?)
        .send()?;
    if r.headers()
        .get("x-request-id")
        .and_then(|v| v.to_str().ok())
        != Some("rid-put-1")
    {
        return Err(format!("x-request-id {:?}", r.headers().get("x-request-id")).into());
    }
    expect(r, StatusCode::CREATED, "")?;
    expect(get("new-s3cret")?, StatusCode::FORBIDDEN, "not accepted")?;

    // SIGHUP with a new file: the new token works, the old one is refused.
    std::fs::write(&tokens, "new-s3cret\n")?;
    send_signal(&child, "-HUP")?;
    let start = Instant::now();
    while get("new-s3cret")?.status() != StatusCode::OK {
        if start.elapsed() > WAIT {
            return Err("the new token was never accepted after SIGHUP".into());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    expect(get("old-s3cret")?, StatusCode::FORBIDDEN, "not accepted")?;

    // SIGHUP with an empty file: a warning, the tokens in force stay, the process lives.
    std::fs::write(&tokens, "\n")?;
    send_signal(&child, "-HUP")?;
    let start = Instant::now();
    while !logged
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .contains("tokens not reloaded")
    {
        if start.elapsed() > WAIT {
            return Err("no warning after a SIGHUP with an empty token file".into());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    expect(get("new-s3cret")?, StatusCode::OK, "")?;

    send_signal(&child, "-TERM")?;
    let status = child.wait()?;
    let _ = reader.join();
    if !status.success() {
        return Err(format!("exit {status}").into());
    }
    let logged = logged.lock().unwrap_or_else(|p| p.into_inner()).clone();
    if logged.contains("s3cret") {
        return Err(format!("a token was logged:\n{logged}").into());
    }
    // Every line is a JSON object; the PUT's line carries its request id in its span.
    let mut put_line = None;
    for l in logged.lines() {
        let v: serde_json::Value =
            serde_json::from_str(l).map_err(|e| format!("not JSON: {l:?}: {e}"))?;
        if v["fields"]["message"]
            .as_str()
            .is_some_and(|m| m.contains("camera cam created"))
        {
            put_line = Some(v);
        }
    }
    let v = put_line.ok_or(format!("no `camera cam created` line in:\n{logged}"))?;
    if v["span"]["id"] != "rid-put-1" || v["span"]["method"] != "PUT" || v["level"] != "INFO" {
        return Err(format!("the PUT's log line {v}").into());
    }
    Ok(())
}

#[test]
fn a_non_loopback_address_without_tokens_warns_at_start() -> TestResult {
    let dir = tmp_dir("open-warning");
    let tokens = tmp_dir("open-warning-tokens").join("tokens.txt");
    std::fs::write(&tokens, "s3cret\n")?;
    // (address, token file) -> whether the warning is expected.
    let cases: [(&str, bool, bool); 3] = [
        ("0.0.0.0:0", false, true),
        ("0.0.0.0:0", true, false),
        ("127.0.0.1:0", false, false),
    ];
    for (addr, with_tokens, warns) in cases {
        let mut cmd = Command::new(BIN);
        cmd.args(["serve", "--addr", addr, "--backend", "native"])
            .arg("--calib-dir")
            .arg(&dir);
        if with_tokens {
            cmd.arg("--auth-token-file").arg(&tokens);
        }
        let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn()?;
        let mut line = String::new();
        BufReader::new(child.stdout.take().ok_or("stdout")?).read_line(&mut line)?;
        child.kill()?;
        let out = child.wait_with_output()?;
        let err = String::from_utf8_lossy(&out.stderr);
        if !line.starts_with("listening on ") {
            return Err(format!("{addr}: first line {line:?}, stderr {err}").into());
        }
        let warned = err
            .lines()
            .any(|l| l.contains("WARN") && l.contains("without access control"));
        if warned != warns {
            return Err(format!("{addr} tokens={with_tokens}: warned {warned}:\n{err}").into());
        }
    }
    Ok(())
}
