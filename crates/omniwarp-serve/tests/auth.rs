//! Access control, request ids and the PUT body types, in process (`oneshot`): every `/v1/`
//! route with no token, a malformed header, a wrong token, a read token and a write token;
//! the open routes; the tokens after a reload (what SIGHUP calls), a failed reload keeping the
//! old ones; `x-request-id` accepted, replaced or generated.

mod common;

use axum::body::Body;
use axum::http::{Method, Request, StatusCode};
use common::*;
use omniwarp_serve::AccessTokens;

/// A request to `uri` with `method`, `Authorization` set to `auth` when given; PUTs carry a
/// calibration, POST /undistort an image.
fn request(method: &Method, uri: &str, auth: Option<&str>) -> Res<Request<Body>> {
    let mut b = Request::builder().method(method.clone()).uri(uri);
    if let Some(a) = auth {
        b = b.header("authorization", a);
    }
    let body = if *method == Method::PUT {
        b = b.header("content-type", "text/plain");
        Body::from(small_calib(0.0)?)
    } else if uri.contains("/undistort") {
        let img = png(&test_image()?)?;
        b = b
            .header("content-type", "image/png")
            .header("content-length", img.len());
        Body::from(img)
    } else {
        Body::empty()
    };
    Ok(b.body(body)?)
}

struct Setup {
    app: App,
    dir: std::path::PathBuf,
    write_file: std::path::PathBuf,
}

fn setup(name: &str) -> Res<Setup> {
    let dir = tmp_dir(name);
    let tokens = tmp_dir(&format!("{name}-tokens"));
    let write_file = tokens.join("write.txt");
    let read_file = tokens.join("read.txt");
    std::fs::write(&write_file, "# admins\nwrite-one\n\n  write-two  \n")?;
    std::fs::write(&read_file, "read-one\n")?;
    let mut c = config(&dir);
    c.auth = Some(AccessTokens::from_files(&write_file, Some(read_file))?);
    Ok(Setup {
        app: App::new(c)?,
        dir,
        write_file,
    })
}

/// The `/v1/` routes: method, path, whether it writes, the status it answers when allowed.
fn routes() -> Vec<(Method, &'static str, bool, StatusCode)> {
    vec![
        (Method::GET, "/v1/cameras", false, StatusCode::OK),
        (Method::GET, "/v1/cameras/cam", false, StatusCode::OK),
        (
            Method::POST,
            "/v1/cameras/cam/undistort?size=40x30",
            false,
            StatusCode::OK,
        ),
        (
            Method::POST,
            "/v1/cameras/cam/lut?size=40x30",
            false,
            StatusCode::OK,
        ),
        (Method::PUT, "/v1/cameras/cam", true, StatusCode::OK),
        (Method::PUT, "/v1/cameras/new", true, StatusCode::CREATED),
        (
            Method::DELETE,
            "/v1/cameras/new",
            true,
            StatusCode::NO_CONTENT,
        ),
        // An unknown /v1/ route is guarded too (nothing is told without a token).
        (Method::GET, "/v1/nothing", false, StatusCode::NOT_FOUND),
    ]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_route_needs_the_right_kind_of_token() -> TestResult {
    let s = setup("auth-routes")?;
    let app = &s.app;
    // The camera the routes use, put with a write token.
    let r = app
        .call(request(
            &Method::PUT,
            "/v1/cameras/cam",
            Some("Bearer write-one"),
        )?)
        .await?;
    expect(&r, StatusCode::CREATED, "")?;

    for (method, uri, writes, ok) in routes() {
        let what = format!("{method} {uri}");
        // No token: 401 and the challenge.
        let r = app.call(request(&method, uri, None)?).await?;
        expect(&r, StatusCode::UNAUTHORIZED, "needs a token")
            .map_err(|e| format!("{what}: {e}"))?;
        if !r
            .header("www-authenticate")
            .unwrap_or_default()
            .starts_with("Bearer")
        {
            return Err(format!(
                "{what}: WWW-Authenticate {:?}",
                r.header("www-authenticate")
            )
            .into());
        }
        // Not a bearer token: 401 too.
        for bad in ["Basic d3JpdGUtb25lOg==", "Bearer", "write-one"] {
            let r = app.call(request(&method, uri, Some(bad))?).await?;
            expect(&r, StatusCode::UNAUTHORIZED, "Bearer")
                .map_err(|e| format!("{what} {bad:?}: {e}"))?;
        }
        // Wrong tokens (a prefix, an extension, another case, a comment line): 403.
        for bad in ["write-on", "write-one2", "WRITE-ONE", "# admins", "admins"] {
            let r = app
                .call(request(&method, uri, Some(&format!("Bearer {bad}")))?)
                .await?;
            expect(&r, StatusCode::FORBIDDEN, "not accepted")
                .map_err(|e| format!("{what} {bad:?}: {e}"))?;
        }
        // A read token: allowed to read, 403 on writes (and nothing changed).
        let r = app
            .call(request(&method, uri, Some("Bearer read-one"))?)
            .await?;
        if writes {
            expect(&r, StatusCode::FORBIDDEN, "only read")
                .map_err(|e| format!("{what} read: {e}"))?;
        } else {
            expect(&r, ok, "").map_err(|e| format!("{what} read: {e}"))?;
        }
        // Both write tokens may do everything (the scheme's case does not matter).
        for (n, tok) in ["Bearer write-one", "bearer write-two"].iter().enumerate() {
            if method == Method::DELETE && n == 1 {
                // Deleted by the first; put it back so the second can delete it too.
                expect(
                    &app.call(request(&Method::PUT, "/v1/cameras/new", Some(tok))?)
                        .await?,
                    StatusCode::CREATED,
                    "",
                )?;
            }
            let r = app.call(request(&method, uri, Some(tok))?).await?;
            let want = if method == Method::PUT && uri.ends_with("/new") && n == 1 {
                StatusCode::OK // it exists after the first PUT
            } else {
                ok
            };
            expect(&r, want, "").map_err(|e| format!("{what} {tok}: {e}"))?;
        }
    }
    // A read token's PUT and DELETE changed nothing.
    if s.dir.join("new.txt").exists() {
        return Err("the camera deleted by a write token came back".into());
    }

    // The open routes need nothing.
    for uri in ["/healthz", "/readyz", "/metrics", "/openapi.json"] {
        expect(&app.get(uri).await?, StatusCode::OK, "").map_err(|e| format!("{uri}: {e}"))?;
    }
    // The OpenAPI document says so: the bearer scheme, and 401/403 on every /v1/ operation
    // (with "no requirement" as the other choice: a service without tokens is open), none on
    // the open routes.
    let doc: serde_json::Value = serde_json::from_slice(&expect(
        &app.get("/openapi.json").await?,
        StatusCode::OK,
        "",
    )?)?;
    if doc["components"]["securitySchemes"]["bearer"]["scheme"] != "bearer" {
        return Err(format!("no bearer scheme: {}", doc["components"]).into());
    }
    let mut guarded = 0;
    for (path, ops) in doc["paths"].as_object().ok_or("no paths")? {
        for (method, op) in ops.as_object().ok_or("no operations")? {
            let codes = op["responses"].as_object().ok_or("no responses")?;
            let has = codes.contains_key("401") && codes.contains_key("403");
            let security = op["security"].to_string();
            if path.starts_with("/v1/") {
                if !has || security != r#"[{},{"bearer":[]}]"# {
                    return Err(format!("{method} {path}: {op}").into());
                }
                guarded += 1;
            } else if has || !op["security"].is_null() {
                return Err(format!("open route {method} {path} documents a token: {op}").into());
            }
        }
    }
    // GET /v1/cameras, GET PUT DELETE /v1/cameras/{id}, POST .../undistort and .../lut.
    if guarded != 6 {
        return Err(format!("{guarded} guarded operations documented").into());
    }
    // The refusals are counted like any answer.
    let refused = app
        .metric("omniwarp_http_requests_total{route=\"/v1/cameras\",method=\"GET\",status=\"401\"}")
        .await?;
    if refused < 1.0 {
        return Err(format!("401s counted {refused}").into());
    }
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn reloaded_tokens_replace_the_old_ones_and_a_bad_file_keeps_them() -> TestResult {
    let s = setup("auth-reload")?;
    let app = &s.app;
    let get = |tok: &'static str| {
        let app = app.clone();
        async move {
            app.call(request(
                &Method::GET,
                "/v1/cameras",
                Some(&format!("Bearer {tok}")),
            )?)
            .await
        }
    };
    expect(&get("write-one").await?, StatusCode::OK, "")?;
    expect(&get("fresh").await?, StatusCode::FORBIDDEN, "not accepted")?;

    std::fs::write(&s.write_file, "fresh\n")?;
    let counts = app.service.reload_tokens()?;
    if counts != Some((1, 1)) {
        return Err(format!("reload counts {counts:?}").into());
    }
    expect(&get("fresh").await?, StatusCode::OK, "")?;
    // The old write tokens are refused at once; the read token (its file unchanged) stays.
    expect(
        &get("write-one").await?,
        StatusCode::FORBIDDEN,
        "not accepted",
    )?;
    expect(
        &get("write-two").await?,
        StatusCode::FORBIDDEN,
        "not accepted",
    )?;
    expect(&get("read-one").await?, StatusCode::OK, "")?;

    // An empty file, then a missing one: errors naming the file; the tokens in force stay.
    std::fs::write(&s.write_file, "# rotated\n\n")?;
    let e = app
        .service
        .reload_tokens()
        .err()
        .ok_or("an empty file reloaded")?;
    if !e.to_string().contains("no token") || !e.to_string().contains("write.txt") {
        return Err(format!("empty file error: {e}").into());
    }
    expect(&get("fresh").await?, StatusCode::OK, "")?;
    std::fs::remove_file(&s.write_file)?;
    let e = app
        .service
        .reload_tokens()
        .err()
        .ok_or("a missing file reloaded")?;
    if !e.to_string().contains("--auth-token-file") {
        return Err(format!("missing file error: {e}").into());
    }
    expect(&get("fresh").await?, StatusCode::OK, "")?;
    expect(
        &get("write-one").await?,
        StatusCode::FORBIDDEN,
        "not accepted",
    )?;
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_token_files_everything_is_open() -> TestResult {
    let dir = tmp_dir("auth-open");
    let app = App::new(config(&dir))?;
    expect(
        &app.put_camera("cam", &small_calib(0.0)?).await?,
        StatusCode::CREATED,
        "",
    )?;
    expect(&app.get("/v1/cameras/cam").await?, StatusCode::OK, "")?;
    // A token sent to an open service is ignored.
    let r = app
        .call(request(
            &Method::DELETE,
            "/v1/cameras/cam",
            Some("Bearer x"),
        )?)
        .await?;
    expect(&r, StatusCode::NO_CONTENT, "")?;
    if app.service.reload_tokens()?.is_some() {
        return Err("reload without token files".into());
    }
    Ok(())
}

#[test]
fn unusable_token_files_are_errors_naming_them() -> TestResult {
    let d = tmp_dir("auth-files");
    let empty = d.join("empty.txt");
    std::fs::write(&empty, "\n# only a comment\n")?;
    let e = AccessTokens::from_files(&empty, None)
        .err()
        .ok_or("empty file accepted")?;
    if !e.to_string().contains("empty.txt") || !e.to_string().contains("no token") {
        return Err(format!("{e}").into());
    }
    let good = d.join("good.txt");
    std::fs::write(&good, "t\n")?;
    let e = AccessTokens::from_files(&good, Some(d.join("nope.txt")))
        .err()
        .ok_or("missing read file accepted")?;
    if !e.to_string().contains("--read-token-file") || !e.to_string().contains("nope.txt") {
        return Err(format!("{e}").into());
    }
    let spaced = d.join("spaced.txt");
    std::fs::write(&spaced, "two words\n")?;
    let e = AccessTokens::from_files(&spaced, None)
        .err()
        .ok_or("a token with a space")?;
    if !e.to_string().contains("line 1") {
        return Err(format!("{e}").into());
    }
    // Debug never shows a token.
    let t = AccessTokens::from_files(&good, None)?;
    std::fs::write(&good, "s3cret-token\n")?;
    t.reload()?;
    if format!("{t:?}").contains("s3cret") {
        return Err("Debug shows a token".into());
    }
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn request_ids_are_kept_or_generated_and_returned() -> TestResult {
    let dir = tmp_dir("request-id");
    let app = App::new(config(&dir))?;
    let with = |id: &str| -> Res<Request<Body>> {
        Ok(Request::get("/v1/cameras")
            .header("x-request-id", id)
            .body(Body::empty())?)
    };
    let r = app.call(with("client-42.a:b/c+d=")?).await?;
    if r.header("x-request-id") != Some("client-42.a:b/c+d=") {
        return Err(format!("id not kept: {:?}", r.header("x-request-id")).into());
    }
    // Odd characters or too long: replaced by a generated one (on error answers too).
    for bad in ["has space", "semi;colon", &"x".repeat(129), ""] {
        let r = app.call(with(bad)?).await?;
        let got = r.header("x-request-id").unwrap_or_default().to_string();
        if got.is_empty() || got == bad || got.len() > 128 {
            return Err(format!("id {bad:?} answered as {got:?}").into());
        }
    }
    let long = "y".repeat(128);
    let r = app.call(with(&long)?).await?;
    if r.header("x-request-id") != Some(long.as_str()) {
        return Err("a 128-character id was not kept".into());
    }
    // None sent: generated, different each time, on 404s and health routes too.
    let mut seen = std::collections::HashSet::new();
    for uri in ["/v1/cameras", "/v1/cameras", "/healthz", "/no/such"] {
        let r = app.get(uri).await?;
        let id = r
            .header("x-request-id")
            .ok_or(format!("{uri}: no x-request-id"))?
            .to_string();
        if !seen.insert(id.clone()) {
            return Err(format!("id {id} given twice").into());
        }
    }
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn curl_form_type_is_accepted_for_calibrations_not_images() -> TestResult {
    let dir = tmp_dir("form-type");
    let app = App::new(config(&dir))?;
    let put = |ctype: &str, body: String| -> Res<Request<Body>> {
        Ok(Request::put("/v1/cameras/cam")
            .header("content-type", ctype)
            .body(Body::from(body))?)
    };
    // What `curl -X PUT --data-binary @calib_results.txt URL` sends.
    let r = app
        .call(put("application/x-www-form-urlencoded", small_calib(0.0)?)?)
        .await?;
    expect(&r, StatusCode::CREATED, "")?;
    let stored = app.get("/v1/cameras/cam").await?;
    expect(&stored, StatusCode::OK, "")?;
    // The content is still validated.
    let r = app
        .call(put("application/x-www-form-urlencoded", "a=1&b=2".into())?)
        .await?;
    if r.status != StatusCode::BAD_REQUEST {
        return Err(format!("form body as a calibration: {} {}", r.status, r.text()).into());
    }
    // Other types are still 415.
    let r = app.call(put("image/png", small_calib(0.0)?)?).await?;
    expect(&r, StatusCode::UNSUPPORTED_MEDIA_TYPE, "Content-Type")?;
    // Images sent with the form type: 415.
    let r = app
        .undistort(
            "cam",
            "size=40x30",
            "application/x-www-form-urlencoded",
            png(&test_image()?)?,
        )
        .await?;
    expect(&r, StatusCode::UNSUPPORTED_MEDIA_TYPE, "Content-Type")?;
    Ok(())
}
