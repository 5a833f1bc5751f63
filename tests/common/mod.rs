//! Shared test support: the GPU context for GPU tests.
#![allow(dead_code)]

use std::sync::OnceLock;

use omniwarp::gpu::{GpuContext, GpuOptions};

/// Set to 1 (CI does) to make a missing adapter a test failure instead of a skip.
pub const REQUIRE_GPU_ENV: &str = "OMNIWARP_REQUIRE_GPU";

/// The shared GPU context, or `None` (with a note on stderr) when there is no adapter and
/// `OMNIWARP_REQUIRE_GPU` is not set. Panics (fails the test) when it is set.
pub fn gpu() -> Option<&'static GpuContext> {
    static CTX: OnceLock<Option<GpuContext>> = OnceLock::new();
    CTX.get_or_init(|| match GpuContext::new(&GpuOptions::default()) {
        Ok(ctx) => {
            eprintln!("GPU tests on {}", ctx.adapter());
            Some(ctx)
        }
        Err(e) => {
            if std::env::var(REQUIRE_GPU_ENV).is_ok_and(|v| v == "1") {
                panic!("{REQUIRE_GPU_ENV}=1 but no GPU: {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    })
    .as_ref()
}
