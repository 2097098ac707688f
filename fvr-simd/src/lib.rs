//! fvr-simd: the stages of fvr-core with SIMD (`wide::f32x8`) and threads.
//!
//! Same [`fvr_core::Plan`], same spectrum layout and convention, results within the plan's
//! tolerance of fvr-core's, errors as [`fvr_core::Error`] (nothing panics on bad input):
//!
//! ```no_run
//! use fvr_core::{Background, ImageSize, Plan, PlanRequest, View};
//! # fn main() -> Result<(), fvr_core::Error> {
//! # let volume = vec![0.0f32; 64 * 64 * 64];
//! let plan = Plan::new([64, 64, 64], &PlanRequest::tolerance(1e-3))?;
//! let spectrum = fvr_simd::prepare(&plan, &volume, Background::BorderMedian, 2)?;
//! let mut renderer = fvr_simd::Renderer::new(&spectrum, 2)?;
//! let size = ImageSize { width: 96, height: 96 };
//! let mut image = vec![0.0f32; 96 * 96];
//! let camera = renderer.render(&View::along([0.3, 0.5, 0.8]), size, &mut image)?;
//! # let _ = camera; Ok(()) }
//! ```
//!
//! Modules: [`prepare`] (two-pass threaded 3D FFT), [`slice`] (the vectorised gridding sum,
//! generic over the weight type), [`render`] (slice + inverse 2D FFT per view), and the FFT
//! building blocks [`vfft`] (vertical Stockham FFT on rows of vectors) and [`rfft`] (rustfft
//! real lines).

// Numerical loops index several arrays by the same tap or axis; iterators would hide that.
#![allow(clippy::needless_range_loop)]
// One unsafe function, the unchecked vector load of the slice's inner loop (see
// `slice::window_n`); everything else is safe code.
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod cued;
pub mod lsq;
pub mod prepare;
pub mod raycast;
pub mod render;
pub mod rfft;
pub mod simd;
pub mod slice;
pub mod team;
pub mod vfft;

pub use prepare::{prepare, prepare_into, SpectrumBuf};
pub use render::{Renderer, SpectrumSource};
