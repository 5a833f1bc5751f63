//! Support for the CLI's tests: running the binary (`cli`), and the library tests' shared
//! fixtures (GPU context, scenes), included from the root's tests/common.
#![allow(dead_code, unused_imports)]

pub mod cli;

#[path = "../../../../tests/common/mod.rs"]
mod root;

pub use root::*;
