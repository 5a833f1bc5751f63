//! The OpenAPI document of the routes, from the handlers' `#[utoipa::path]` annotations, plus
//! the access control that `--auth-token-file` adds to every `/v1/` route.

use std::sync::OnceLock;

use utoipa::openapi::security::{Http, HttpAuthScheme, SecurityRequirement, SecurityScheme};
use utoipa::openapi::{Components, ContentBuilder, Ref, RefOr, ResponseBuilder};
use utoipa::OpenApi;

/// The name of the bearer-token scheme in the document.
const BEARER: &str = "bearer";

/// The document (built once).
pub fn document() -> utoipa::openapi::OpenApi {
    static DOC: OnceLock<utoipa::openapi::OpenApi> = OnceLock::new();
    DOC.get_or_init(|| {
        let mut doc = super::routes::ApiDoc::openapi();
        doc.info.version = env!("CARGO_PKG_VERSION").to_string();
        add_access_control(&mut doc);
        doc
    })
    .clone()
}

/// Every `/v1/` operation: the bearer scheme as an alternative to none (a service started
/// without `--auth-token-file` is open), and the 401 and 403 answers it can give.
fn add_access_control(doc: &mut utoipa::openapi::OpenApi) {
    doc.components
        .get_or_insert_with(Components::new)
        .add_security_scheme(
            BEARER,
            SecurityScheme::Http(Http::new(HttpAuthScheme::Bearer)),
        );
    let error = |description: &str| {
        let schema: RefOr<utoipa::openapi::Schema> = RefOr::Ref(Ref::from_schema_name("ErrorBody"));
        ResponseBuilder::new()
            .description(description)
            .content(
                "application/json",
                ContentBuilder::new().schema(Some(schema)).build(),
            )
            .build()
    };
    for (path, item) in doc.paths.paths.iter_mut() {
        if !path.starts_with("/v1/") {
            continue;
        }
        let ops = [
            &mut item.get,
            &mut item.put,
            &mut item.post,
            &mut item.delete,
            &mut item.head,
            &mut item.patch,
        ];
        for op in ops.into_iter().flatten() {
            op.security = Some(vec![
                SecurityRequirement::default(),
                SecurityRequirement::new(BEARER, Vec::<String>::new()),
            ]);
            let r = &mut op.responses.responses;
            r.insert(
                "401".into(),
                RefOr::T(error(
                    "With --auth-token-file: no `Authorization: Bearer TOKEN` header (the \
                     answer carries `WWW-Authenticate: Bearer`)",
                )),
            );
            r.insert(
                "403".into(),
                RefOr::T(error(
                    "With --auth-token-file: a token that is not accepted, or a read-only \
                     token (--read-token-file) on PUT or DELETE",
                )),
            );
        }
    }
}
