#![no_std]
#![forbid(unsafe_code)]
//! fvr-core: Fourier volume rendering on caller-owned buffers.
pub mod fixed;
