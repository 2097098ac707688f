//! Real line transforms on contiguous rows, built on rustfft (run-time AVX/SSE dispatch).
//!
//! Same packing as `fvr_core::fft`: a real line of length `M` runs as one complex FFT of
//! length `h = M/2` on `z[m] = x[2m] + i x[2m+1]`, untangled with `exp(-2 pi i a / M)`:
//!
//! ```text
//! X[a] = (Z[a] + conj Z[h-a]) / 2 + exp(-2 pi i a/M) (Z[a] - conj Z[h-a]) / 2i,  a = 0..=h
//! ```
//!
//! The inverse here is unnormalised and skips the factor 1/2 of the untangling: the image
//! stage folds `1 / (Lu Lv)` into the phase it applies to the slice anyway.

use num_complex::Complex32;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Real transforms of length `M = 2h` (h a power of two, h >= 1).
#[derive(Clone)]
pub struct RealLine {
    h: usize,
    fft: Arc<dyn Fft<f32>>,
    /// `exp(-2 pi i a / M)`, a < h.
    twiddle: Vec<Complex32>,
}

impl RealLine {
    /// A forward (`inverse = false`) or inverse plan for real lines of length `m` (even).
    pub fn new(m: usize, inverse: bool, planner: &mut FftPlanner<f32>) -> RealLine {
        let h = (m / 2).max(1);
        let fft = if inverse {
            planner.plan_fft_inverse(h)
        } else {
            planner.plan_fft_forward(h)
        };
        let twiddle = (0..h)
            .map(|a| {
                let ph = -2.0 * core::f64::consts::PI * a as f64 / (2 * h) as f64;
                Complex32::new(ph.cos() as f32, ph.sin() as f32)
            })
            .collect();
        RealLine { h, fft, twiddle }
    }

    /// Complex length h.
    pub fn half(&self) -> usize {
        self.h
    }

    /// Scratch rustfft needs, in complex elements.
    pub fn scratch_len(&self) -> usize {
        self.fft.get_inplace_scratch_len()
    }

    /// In-place complex FFTs of every length-h chunk of `packed` (a whole number of them).
    /// Returns false if a buffer is too short.
    pub fn transform(&self, packed: &mut [Complex32], scratch: &mut [Complex32]) -> bool {
        let need = self.scratch_len();
        if packed.is_empty() || !packed.len().is_multiple_of(self.h) || scratch.len() < need {
            return false;
        }
        self.fft.process_with_scratch(packed, &mut scratch[..need]);
        true
    }

    /// The half spectrum `out[0..=h]` of a line whose packed FFT `z` (h values) was just taken.
    #[inline]
    pub fn untangle_forward(&self, z: &[Complex32], out: &mut [Complex32]) {
        let h = self.h;
        if z.len() < h || out.len() < h + 1 {
            return;
        }
        let half = Complex32::new(0.5, 0.0);
        let neg_half_i = Complex32::new(0.0, -0.5);
        let z0 = z[0];
        out[0] = Complex32::new(z0.re + z0.im, 0.0);
        out[h] = Complex32::new(z0.re - z0.im, 0.0);
        for a in 1..h {
            let za = z[a];
            let zb = z[h - a].conj();
            let even = (za + zb) * half;
            let odd = (za - zb) * neg_half_i;
            out[a] = even + self.twiddle[a] * odd;
        }
    }

    /// Packs the half spectrum `spec[0..=h]` for an inverse transform (unnormalised, without
    /// the untangling's 1/2; the imaginary parts of `X[0]` and `X[h]` are dropped).
    #[inline]
    pub fn tangle_inverse(&self, spec: &[Complex32], packed: &mut [Complex32]) {
        let h = self.h;
        if spec.len() < h + 1 || packed.len() < h {
            return;
        }
        let i = Complex32::new(0.0, 1.0);
        let fetch = |k: usize| {
            if k == 0 || k == h {
                Complex32::new(spec[k].re, 0.0)
            } else {
                spec[k]
            }
        };
        for (a, p) in packed.iter_mut().enumerate().take(h) {
            let xa = fetch(a);
            let xb = fetch(h - a).conj();
            *p = (xa + xb) + i * ((xa - xb) * self.twiddle[a].conj());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn real_lines_round_trip_like_fvr_core() {
        let mut planner = FftPlanner::new();
        for m in [4usize, 16, 256] {
            let x: Vec<f32> = (0..m).map(|i| ((i * 37 % 11) as f32 - 5.0) * 0.3).collect();
            let fwd = RealLine::new(m, false, &mut planner);
            let inv = RealLine::new(m, true, &mut planner);
            let h = m / 2;
            let mut packed: Vec<Complex32> = (0..h)
                .map(|i| Complex32::new(x[2 * i], x[2 * i + 1]))
                .collect();
            let mut scratch =
                vec![Complex32::new(0.0, 0.0); fwd.scratch_len().max(inv.scratch_len())];
            assert!(fwd.transform(&mut packed, &mut scratch));
            let mut spec = vec![Complex32::new(0.0, 0.0); h + 1];
            fwd.untangle_forward(&packed, &mut spec);
            // Against fvr-core's microfft real transform.
            let mut core_packed: Vec<Complex32> = (0..h)
                .map(|i| Complex32::new(x[2 * i], x[2 * i + 1]))
                .collect();
            let mut tw = vec![Complex32::new(0.0, 0.0); h];
            fvr_core::fft::twiddles(m, &mut tw);
            let mut want = vec![Complex32::new(0.0, 0.0); h + 1];
            fvr_core::fft::real_forward(&mut core_packed, &tw, &mut want).unwrap();
            for (a, b) in spec.iter().zip(&want) {
                assert!((a - b).norm() < 1e-4 * m as f32, "m={m}");
            }
            inv.tangle_inverse(&spec, &mut packed);
            assert!(inv.transform(&mut packed, &mut scratch));
            for i in 0..h {
                let s = 1.0 / m as f32;
                assert!((packed[i].re * s - x[2 * i]).abs() < 1e-5, "m={m}");
                assert!((packed[i].im * s - x[2 * i + 1]).abs() < 1e-5, "m={m}");
            }
        }
    }
}
