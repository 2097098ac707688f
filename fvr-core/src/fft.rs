//! f32 FFTs of power-of-two lengths on caller buffers, built on microfft.
//!
//! microfft offers one function per length; [`forward`] and [`inverse`] pick it at run time.
//! The real transforms ([`real_forward`], [`real_inverse`]) run one complex FFT of half the
//! length on the even/odd samples packed as `z[m] = x[2m] + i x[2m+1]` and untangle the halves
//! with the twiddles `exp(-2 pi i a / M)` from [`twiddles`]:
//!
//! ```text
//! X[a] = (Z[a] + conj Z[M/2-a]) / 2 + exp(-2 pi i a/M) (Z[a] - conj Z[M/2-a]) / 2i,  a = 0..=M/2
//! ```
//!
//! Conventions: `forward` is unnormalised, `exp(-2 pi i ...)`; `inverse` is `exp(+2 pi i ...)`
//! and divides by the length (microfft's convention), so `inverse(forward(x)) = x`.

use num_complex::Complex32;

/// The longest complex FFT supported (microfft's `size-4096` feature).
pub const MAX_LEN: usize = 4096;

/// The buffer length is not a supported power of two.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnsupportedLength(pub usize);

macro_rules! dispatch {
    ($buf:expr, $module:ident, $($n:literal => $f:ident),* $(,)?) => {
        match $buf.len() {
            1 => Ok(()),
            $( $n => {
                let a: &mut [Complex32; $n] = $buf.try_into().map_err(|_| UnsupportedLength($n))?;
                let _ = microfft::$module::$f(a);
                Ok(())
            } )*
            n => Err(UnsupportedLength(n)),
        }
    };
}

/// In-place forward complex FFT, `X[a] = sum_m x[m] exp(-2 pi i a m / N)`.
pub fn forward(buf: &mut [Complex32]) -> Result<(), UnsupportedLength> {
    dispatch!(buf, complex,
        2 => cfft_2, 4 => cfft_4, 8 => cfft_8, 16 => cfft_16, 32 => cfft_32, 64 => cfft_64,
        128 => cfft_128, 256 => cfft_256, 512 => cfft_512, 1024 => cfft_1024,
        2048 => cfft_2048, 4096 => cfft_4096)
}

/// In-place inverse complex FFT, `x[m] = (1/N) sum_a X[a] exp(+2 pi i a m / N)`.
pub fn inverse(buf: &mut [Complex32]) -> Result<(), UnsupportedLength> {
    dispatch!(buf, inverse,
        2 => ifft_2, 4 => ifft_4, 8 => ifft_8, 16 => ifft_16, 32 => ifft_32, 64 => ifft_64,
        128 => ifft_128, 256 => ifft_256, 512 => ifft_512, 1024 => ifft_1024,
        2048 => ifft_2048, 4096 => ifft_4096)
}

/// Fills `out[a] = exp(-2 pi i a / m)` for `a < out.len()` (normally `m / 2` entries).
pub fn twiddles(m: usize, out: &mut [Complex32]) {
    let step = -2.0 * core::f64::consts::PI / m as f64;
    for (a, t) in out.iter_mut().enumerate() {
        let (s, c) = libm::sincos(step * a as f64);
        *t = Complex32::new(c as f32, s as f32);
    }
}

/// Forward real FFT of length `M = 2 * packed.len()`.
///
/// In: `packed[m] = x[2m] + i x[2m+1]`; `twiddle` from [`twiddles`]`(M, ..)` with `M/2` entries.
/// Out: `out[a] = X[a]` for `a = 0..=M/2`. `packed` is used as scratch.
pub fn real_forward(
    packed: &mut [Complex32],
    twiddle: &[Complex32],
    out: &mut [Complex32],
) -> Result<(), UnsupportedLength> {
    let h = packed.len();
    if twiddle.len() < h || out.len() < h + 1 {
        return Err(UnsupportedLength(2 * h));
    }
    forward(packed)?;
    for (a, o) in out.iter_mut().enumerate().take(h + 1) {
        let za = packed[a % h];
        let zb = packed[(h - a) % h].conj();
        let even = (za + zb) * 0.5;
        let odd = (za - zb) * Complex32::new(0.0, -0.5);
        let tw = if a < h {
            twiddle[a]
        } else {
            -Complex32::new(1.0, 0.0)
        };
        *o = even + tw * odd;
    }
    Ok(())
}

/// Inverse real FFT of length `M = 2 * packed.len()`, normalised by `1/M`.
///
/// In: `spec[a] = X[a]` for `a = 0..=M/2` (the Hermitian half; the imaginary parts of `X[0]` and
/// `X[M/2]` are ignored, which is the real part of the full inverse). Out: `packed[m] = x[2m] + i
/// x[2m+1]`.
pub fn real_inverse(
    spec: &[Complex32],
    twiddle: &[Complex32],
    packed: &mut [Complex32],
) -> Result<(), UnsupportedLength> {
    let h = packed.len();
    if twiddle.len() < h || spec.len() < h + 1 {
        return Err(UnsupportedLength(2 * h));
    }
    // X[0] and X[M/2] of a real signal are real; dropping their imaginary parts (roundoff of an
    // almost Hermitian input) is the real part of the full inverse.
    let fetch = |i: usize| {
        if i == 0 || i == h {
            Complex32::new(spec[i].re, 0.0)
        } else {
            spec[i]
        }
    };
    for (a, p) in packed.iter_mut().enumerate() {
        let xa = fetch(a);
        let xb = fetch(h - a).conj();
        let even = xa + xb;
        let odd = (xa - xb) * twiddle[a].conj();
        *p = (even + Complex32::new(0.0, 1.0) * odd) * 0.5;
    }
    inverse(packed)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    fn dft(x: &[f64], a: usize) -> (f64, f64) {
        let n = x.len() as f64;
        x.iter().enumerate().fold((0.0, 0.0), |(re, im), (m, v)| {
            let ph = -2.0 * core::f64::consts::PI * (a * m) as f64 / n;
            (re + v * ph.cos(), im + v * ph.sin())
        })
    }

    #[test]
    fn real_round_trip_matches_dft() {
        for m in [4usize, 8, 64, 512] {
            let x: Vec<f64> = (0..m).map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.3).collect();
            let mut packed: Vec<Complex32> = (0..m / 2)
                .map(|i| Complex32::new(x[2 * i] as f32, x[2 * i + 1] as f32))
                .collect();
            let mut tw = std::vec![Complex32::new(0.0, 0.0); m / 2];
            twiddles(m, &mut tw);
            let mut spec = std::vec![Complex32::new(0.0, 0.0); m / 2 + 1];
            real_forward(&mut packed, &tw, &mut spec).unwrap();
            for (a, s) in spec.iter().enumerate() {
                let (re, im) = dft(&x, a);
                assert!((s.re as f64 - re).abs() < 1e-4 * m as f64, "m={m} a={a}");
                assert!((s.im as f64 - im).abs() < 1e-4 * m as f64, "m={m} a={a}");
            }
            real_inverse(&spec, &tw, &mut packed).unwrap();
            for i in 0..m / 2 {
                assert!((packed[i].re as f64 - x[2 * i]).abs() < 1e-5);
                assert!((packed[i].im as f64 - x[2 * i + 1]).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn unsupported_lengths_are_errors() {
        let mut b = [Complex32::new(0.0, 0.0); 3];
        assert_eq!(forward(&mut b), Err(UnsupportedLength(3)));
        let mut big = std::vec![Complex32::new(0.0, 0.0); 8192];
        assert_eq!(inverse(&mut big), Err(UnsupportedLength(8192)));
    }
}
