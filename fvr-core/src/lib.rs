#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
// Numerical loops index several arrays by the same tap or axis; iterators would hide that.
#![allow(clippy::needless_range_loop)]
//! fvr-core: Fourier volume rendering with colour composition, on caller-owned buffers.
//!
//! The data flow, one module per stage:
//!
//! ```text
//! volume --prepare--> Spectrum --slice(Camera)--> slice grid --image--> W x H image
//! ```
//!
//! - [`plan`]: tolerance -> padding, kernel width and shape, error estimate, buffer sizes;
//! - [`prepare`]: deapodize, pad, 3D FFT, keep the Hermitian half ([`spectrum`]);
//! - [`slice`]: gridding interpolation of the central slice;
//! - [`image`]: half-pixel phase, Nyquist symmetrisation, inverse 2D FFT, crop, box term.
//!
//! No allocation, no panics on bad input: every entry point returns [`Error`].

pub mod band;
pub mod camera;
pub mod colour;
pub mod cue;
pub mod error;
pub mod fft;
pub mod fixed;
pub mod image;
pub mod kernel;
pub mod phantom;
pub mod plan;
pub mod prepare;
pub mod raycast;
pub mod render;
pub mod sample;
pub mod scene;
pub mod slice;
pub mod spectrum;

pub use camera::{Camera, ImageSize, View};
pub use cue::{DepthCue, Light};
pub use error::Error;
pub use kernel::{KernelFamily, KernelShape};
pub use plan::{
    CueWidths, ErrorEstimate, KernelChoice, Memory, Plan, PlanRequest, F32_FLOOR, Q15_FLOOR,
    Q31_FLOOR,
};
pub use prepare::{prepare, prepare_as, Background};
pub use render::{
    pixels_to_f32, render, render_as, render_channels, render_channels_as, render_plain, Format,
    Frame, FrameReport, Rendered,
};
pub use sample::{Precision, Sample, Voxel};
pub use spectrum::{EnergyProfile, Envelope, EnvelopeSums, Spectrum, SpectrumMeta};
