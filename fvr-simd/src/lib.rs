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
// Three kinds of unsafe, each allowed where it is used and justified there: the unchecked
// vector loads of the slice's inner loop (`slice::window_n` via `slice::x_window`,
// `slice::window_taps`), the tap-row prefetch
// (`slice::prefetch`) and the huge-page advice of the spectrum storage
// (`prepare::advise_huge_pages`); everything else is safe code.
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod cued;
pub mod jets;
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

/// The crate's `unsafe` sites end to end on a volume small enough for Miri
/// (`cargo +nightly miri test -p fvr-simd --lib unsafe_sites`): the huge-page advice of
/// `SpectrumBuf::new`, the prefetch and the unchecked loads of the slice, on one and two
/// threads, against fvr-core.
#[cfg(test)]
mod unsafe_sites {
    use fvr_core::{Background, Frame, ImageSize, Plan, PlanRequest, View};

    #[test]
    fn unsafe_sites_render_what_fvr_core_renders() {
        let dims = [6, 5, 7];
        let volume: Vec<f32> = (0..dims.iter().product::<usize>())
            .map(|i| ((i * 37 % 11) as f32 - 5.0) * 0.25)
            .collect();
        let plan = Plan::new(dims, &PlanRequest::tolerance(1e-3)).unwrap();
        let mut spectrum = crate::SpectrumBuf::new(&plan);
        crate::prepare_into(&plan, &volume, Background::Value(0.0), 2, &mut spectrum).unwrap();
        let size = ImageSize {
            width: 9,
            height: 8,
        };
        let frame = Frame::plain(View::along([0.3, -0.5, 0.8]), size);
        let core = spectrum.spectrum().unwrap();
        let m = plan.memory_for_view(&frame.view, size).unwrap();
        let mut workspace = vec![num_complex::Complex32::new(0.0, 0.0); m.workspace];
        let mut want = vec![0.0f32; 72];
        fvr_core::render(&core, &frame, &mut want, &mut workspace).unwrap();
        let norm: f64 = want.iter().map(|v| (*v as f64).powi(2)).sum::<f64>().sqrt();
        assert!(norm > 0.0);
        for threads in [1, 2] {
            let mut r = crate::Renderer::new(&spectrum, threads).unwrap();
            let mut got = vec![f32::NAN; 72];
            r.render_frame(&frame, &mut got).unwrap();
            let err: f64 = got
                .iter()
                .zip(&want)
                .map(|(a, b)| (*a as f64 - *b as f64).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(err <= 1e-5 * norm, "threads {threads}: {err} of {norm}");
        }
    }
}
