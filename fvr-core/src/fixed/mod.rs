//! Integer-only fixed-point FFTs for FPU-less targets: Q15 (`i16`) and Q31
//! (`i32`), complex and real, with block floating point.
//!
//! * [`q`]: the scalar and complex Q types ([`Q15`], [`Q31`], [`CQ15`],
//!   [`CQ31`]: value = raw / 2^15 or raw / 2^31) and their saturating
//!   conversions from and to `f32` (for the system boundary only).
//! * [`fft`]: in-place radix-4 (plus one radix-2 pass for odd powers)
//!   complex FFTs of every power-of-two size
//!   `2..=4096` ([`fft_q31`], [`fft_q15`]), real-input forward transforms
//!   producing the `N/2 + 1` bins of the Hermitian half spectrum
//!   ([`rfft_q31`], [`rfft_q15`]) and their complex-to-real inverses
//!   ([`irfft_q31`], [`irfft_q15`]), also on data packed in place
//!   ([`rfft_packed_q31`], [`irfft_packed_q31`] and the Q15 pair).
//! * [`tables`]: the single quarter-wave Q31 twiddle table (4100 bytes of
//!   flash) that serves every size and both formats, and [`cis_q31`], any
//!   unit phase in Q1.31 from it (integer only).
//! * [`boxterm`]: the background's box term of a fixed-point image, in
//!   integer arithmetic (used by the renderer's fixed-point image stage).
//!
//! Every transform returns a block exponent `e` with `true result =
//! output * 2^e`; the scaling is decided per stage from the data, so a faint
//! block keeps its precision and a full-scale block cannot overflow. There
//! is no float, no allocation, no `unsafe` and no panic path on any input:
//! unsupported lengths are reported as [`FftError`].
//!
//! ```
//! use fvr_core::fixed::{fft_q31, Direction, CQ31};
//!
//! let mut buf = [CQ31::ZERO; 8];
//! buf[0] = CQ31::new(1 << 30, 0); // an impulse of 0.5
//! let e = fft_q31(&mut buf, Direction::Forward).unwrap();
//! // Every bin of an impulse's spectrum is the impulse's value, 0.5.
//! for bin in &buf {
//!     let (re, im) = bin.to_f32_exp(e);
//!     assert!((re - 0.5).abs() < 1e-6 && im.abs() < 1e-6);
//! }
//! ```

pub mod boxterm;
pub mod fft;
pub mod q;
pub mod tables;

#[cfg(test)]
mod tests;

pub use fft::{
    fft_q15, fft_q31, irfft_packed_q15, irfft_packed_q31, irfft_q15, irfft_q31, rfft_packed_q15,
    rfft_packed_q31, rfft_q15, rfft_q31, Direction, FftError, MAX_LEN, MIN_LEN,
};
pub use q::{CQ15, CQ31, Q15, Q31};
pub use tables::cis_q31;
