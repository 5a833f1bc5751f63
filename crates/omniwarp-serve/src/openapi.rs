//! The OpenAPI document of the routes, from the handlers' `#[utoipa::path]` annotations.

use std::sync::OnceLock;

use utoipa::OpenApi;

/// The document (built once).
pub fn document() -> utoipa::openapi::OpenApi {
    static DOC: OnceLock<utoipa::openapi::OpenApi> = OnceLock::new();
    DOC.get_or_init(|| {
        let mut doc = super::routes::ApiDoc::openapi();
        doc.info.version = env!("CARGO_PKG_VERSION").to_string();
        doc
    })
    .clone()
}
