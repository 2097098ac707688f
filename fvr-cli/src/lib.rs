#![forbid(unsafe_code)]
//! fvr-cli: loading, writing and reporting around fvr-core.

pub mod io;
pub mod spacing;
