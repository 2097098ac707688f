//! Tests of the fixed-point FFTs against an `f64` reference DFT.
//!
//! Errors are relative L2 errors, `||out * 2^e - ref|| / ||ref||`, with the
//! reference computed in `f64` from the very integer codes that went in.

extern crate std;

use super::fft::{fft_q15, fft_q31, irfft_q15, irfft_q31, rfft_q15, rfft_q31, Direction, FftError};
use super::q::{CQ15, CQ31, Q15, Q31};
use super::tables::{q15_from_q31, QUARTER_SIN_Q31, TABLE_BYTES};
use std::format;
use std::vec;
use std::vec::Vec;

type C = (f64, f64);

/// splitmix64: deterministic test data.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `lo..=hi`.
    fn range(&mut self, lo: i64, hi: i64) -> i64 {
        let span = (hi - lo + 1) as u64;
        lo + (self.next() % span) as i64
    }
}

/// Unnormalised DFT with `exp(sign * 2 pi i k n / N)`.
fn dft(x: &[C], sign: f64) -> Vec<C> {
    let n = x.len();
    let tw: Vec<C> = (0..n)
        .map(|k| {
            let a = 2.0 * core::f64::consts::PI * k as f64 / n as f64;
            (a.cos(), sign * a.sin())
        })
        .collect();
    (0..n)
        .map(|k| {
            let (mut re, mut im) = (0.0, 0.0);
            let mut idx = 0usize;
            for &(xr, xi) in x {
                let (c, s) = tw[idx];
                re += xr * c - xi * s;
                im += xr * s + xi * c;
                idx += k;
                if idx >= n {
                    idx -= n;
                }
            }
            (re, im)
        })
        .collect()
}

fn rel_err(got: &[C], want: &[C]) -> f64 {
    assert_eq!(got.len(), want.len());
    let (mut num, mut den) = (0.0, 0.0);
    for (g, w) in got.iter().zip(want) {
        num += (g.0 - w.0).powi(2) + (g.1 - w.1).powi(2);
        den += w.0 * w.0 + w.1 * w.1;
    }
    if den == 0.0 {
        num.sqrt()
    } else {
        (num / den).sqrt()
    }
}

fn scale(raw: i64, e: i32) -> f64 {
    raw as f64 * 2f64.powi(e)
}

// ---------------------------------------------------------------------------
// Running the transforms on integer test vectors (codes as (i64, i64))
// ---------------------------------------------------------------------------

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Fmt {
    Q31,
    Q15,
}

impl Fmt {
    fn max(self) -> i64 {
        match self {
            Fmt::Q31 => i32::MAX as i64,
            Fmt::Q15 => i16::MAX as i64,
        }
    }
    fn min(self) -> i64 {
        match self {
            Fmt::Q31 => i32::MIN as i64,
            Fmt::Q15 => i16::MIN as i64,
        }
    }
}

fn run_fft(fmt: Fmt, x: &[(i64, i64)], dir: Direction) -> Vec<C> {
    match fmt {
        Fmt::Q31 => {
            let mut b: Vec<CQ31> = x
                .iter()
                .map(|&(r, i)| CQ31::new(r as i32, i as i32))
                .collect();
            let e = fft_q31(&mut b, dir).unwrap();
            b.iter()
                .map(|v| (scale(v.re as i64, e), scale(v.im as i64, e)))
                .collect()
        }
        Fmt::Q15 => {
            let mut b: Vec<CQ15> = x
                .iter()
                .map(|&(r, i)| CQ15::new(r as i16, i as i16))
                .collect();
            let e = fft_q15(&mut b, dir).unwrap();
            b.iter()
                .map(|v| (scale(v.re as i64, e), scale(v.im as i64, e)))
                .collect()
        }
    }
}

/// Forward then inverse; returns the round-tripped samples.
fn run_round_trip(fmt: Fmt, x: &[(i64, i64)]) -> Vec<C> {
    match fmt {
        Fmt::Q31 => {
            let mut b: Vec<CQ31> = x
                .iter()
                .map(|&(r, i)| CQ31::new(r as i32, i as i32))
                .collect();
            let e1 = fft_q31(&mut b, Direction::Forward).unwrap();
            let e2 = fft_q31(&mut b, Direction::Inverse).unwrap();
            b.iter()
                .map(|v| (scale(v.re as i64, e1 + e2), scale(v.im as i64, e1 + e2)))
                .collect()
        }
        Fmt::Q15 => {
            let mut b: Vec<CQ15> = x
                .iter()
                .map(|&(r, i)| CQ15::new(r as i16, i as i16))
                .collect();
            let e1 = fft_q15(&mut b, Direction::Forward).unwrap();
            let e2 = fft_q15(&mut b, Direction::Inverse).unwrap();
            b.iter()
                .map(|v| (scale(v.re as i64, e1 + e2), scale(v.im as i64, e1 + e2)))
                .collect()
        }
    }
}

/// Real forward transform; returns bins `0..=N/2`.
fn run_rfft(fmt: Fmt, x: &[i64]) -> Vec<C> {
    let n = x.len();
    match fmt {
        Fmt::Q31 => {
            let inp: Vec<Q31> = x.iter().map(|&v| Q31(v as i32)).collect();
            let mut out = vec![CQ31::ZERO; n / 2 + 1];
            let e = rfft_q31(&inp, &mut out).unwrap();
            out.iter()
                .map(|v| (scale(v.re as i64, e), scale(v.im as i64, e)))
                .collect()
        }
        Fmt::Q15 => {
            let inp: Vec<Q15> = x.iter().map(|&v| Q15(v as i16)).collect();
            let mut out = vec![CQ15::ZERO; n / 2 + 1];
            let e = rfft_q15(&inp, &mut out).unwrap();
            out.iter()
                .map(|v| (scale(v.re as i64, e), scale(v.im as i64, e)))
                .collect()
        }
    }
}

/// Complex-to-real inverse of bins `0..=N/2` given as codes.
fn run_irfft(fmt: Fmt, spec: &[(i64, i64)]) -> Vec<f64> {
    let n = 2 * (spec.len() - 1);
    match fmt {
        Fmt::Q31 => {
            let mut s: Vec<CQ31> = spec
                .iter()
                .map(|&(r, i)| CQ31::new(r as i32, i as i32))
                .collect();
            let mut out = vec![Q31::ZERO; n];
            let e = irfft_q31(&mut s, &mut out).unwrap();
            out.iter().map(|v| scale(v.0 as i64, e)).collect()
        }
        Fmt::Q15 => {
            let mut s: Vec<CQ15> = spec
                .iter()
                .map(|&(r, i)| CQ15::new(r as i16, i as i16))
                .collect();
            let mut out = vec![Q15::ZERO; n];
            let e = irfft_q15(&mut s, &mut out).unwrap();
            out.iter().map(|v| scale(v.0 as i64, e)).collect()
        }
    }
}

/// r2c followed by c2r, exponents combined; returns the reals.
fn run_real_round_trip(fmt: Fmt, x: &[i64]) -> Vec<f64> {
    let n = x.len();
    match fmt {
        Fmt::Q31 => {
            let inp: Vec<Q31> = x.iter().map(|&v| Q31(v as i32)).collect();
            let mut spec = vec![CQ31::ZERO; n / 2 + 1];
            let e1 = rfft_q31(&inp, &mut spec).unwrap();
            let mut out = vec![Q31::ZERO; n];
            let e2 = irfft_q31(&mut spec, &mut out).unwrap();
            out.iter().map(|v| scale(v.0 as i64, e1 + e2)).collect()
        }
        Fmt::Q15 => {
            let inp: Vec<Q15> = x.iter().map(|&v| Q15(v as i16)).collect();
            let mut spec = vec![CQ15::ZERO; n / 2 + 1];
            let e1 = rfft_q15(&inp, &mut spec).unwrap();
            let mut out = vec![Q15::ZERO; n];
            let e2 = irfft_q15(&mut spec, &mut out).unwrap();
            out.iter().map(|v| scale(v.0 as i64, e1 + e2)).collect()
        }
    }
}

// ---------------------------------------------------------------------------
// Test vectors
// ---------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// Uniform over the whole code range.
    Random,
    /// Uniform with max |code| = full scale / 1000.
    Faint,
    /// Every sample `MAX + i MAX`.
    DcMax,
    /// Every sample `MIN + i MIN`.
    DcMin,
    /// One `MIN + i MIN` sample (|x| = sqrt 2 full scale) at a random index.
    Impulse,
    /// `MAX` at index 0, zero elsewhere.
    ImpulseAt0,
    /// `(-1)^n MAX`: all energy at the Nyquist bin.
    Alternating,
    /// Each component `MAX` or `MIN` at random.
    RandomSigns,
    /// A full-scale complex exponential on a random bin.
    Tone,
}

const KINDS: [Kind; 9] = [
    Kind::Random,
    Kind::Faint,
    Kind::DcMax,
    Kind::DcMin,
    Kind::Impulse,
    Kind::ImpulseAt0,
    Kind::Alternating,
    Kind::RandomSigns,
    Kind::Tone,
];

fn vector(fmt: Fmt, kind: Kind, n: usize, seed: u64) -> Vec<(i64, i64)> {
    let mut rng = Rng(seed ^ (n as u64).wrapping_mul(0x1234_5678_9ABC));
    let (mx, mn) = (fmt.max(), fmt.min());
    match kind {
        Kind::Random => (0..n)
            .map(|_| (rng.range(mn, mx), rng.range(mn, mx)))
            .collect(),
        Kind::Faint => {
            let f = mx / 1000;
            (0..n)
                .map(|_| (rng.range(-f, f), rng.range(-f, f)))
                .collect()
        }
        Kind::DcMax => vec![(mx, mx); n],
        Kind::DcMin => vec![(mn, mn); n],
        Kind::Impulse => {
            let mut v = vec![(0, 0); n];
            v[rng.range(0, n as i64 - 1) as usize] = (mn, mn);
            v
        }
        Kind::ImpulseAt0 => {
            let mut v = vec![(0, 0); n];
            v[0] = (mx, 0);
            v
        }
        Kind::Alternating => (0..n)
            .map(|i| if i % 2 == 0 { (mx, 0) } else { (-mx, 0) })
            .collect(),
        Kind::RandomSigns => {
            let pick = |r: &mut Rng| if r.next() & 1 == 0 { mx } else { mn };
            (0..n).map(|_| (pick(&mut rng), pick(&mut rng))).collect()
        }
        Kind::Tone => {
            let k = rng.range(0, n as i64 - 1) as f64;
            (0..n)
                .map(|i| {
                    let a = 2.0 * core::f64::consts::PI * k * i as f64 / n as f64;
                    let r = mx as f64 * 0.999;
                    ((r * a.cos()).round() as i64, (r * a.sin()).round() as i64)
                })
                .collect()
        }
    }
}

fn to_c(x: &[(i64, i64)]) -> Vec<C> {
    x.iter().map(|&(r, i)| (r as f64, i as f64)).collect()
}

fn fwd_err(fmt: Fmt, kind: Kind, n: usize, seed: u64) -> f64 {
    let x = vector(fmt, kind, n, seed);
    rel_err(&run_fft(fmt, &x, Direction::Forward), &dft(&to_c(&x), -1.0))
}

fn inv_err(fmt: Fmt, kind: Kind, n: usize, seed: u64) -> f64 {
    let x = vector(fmt, kind, n, seed);
    let want: Vec<C> = dft(&to_c(&x), 1.0)
        .into_iter()
        .map(|(r, i)| (r / n as f64, i / n as f64))
        .collect();
    rel_err(&run_fft(fmt, &x, Direction::Inverse), &want)
}

fn trip_err(fmt: Fmt, kind: Kind, n: usize, seed: u64) -> f64 {
    let x = vector(fmt, kind, n, seed);
    rel_err(&run_round_trip(fmt, &x), &to_c(&x))
}

fn real_vector(fmt: Fmt, kind: Kind, n: usize, seed: u64) -> Vec<i64> {
    // The real parts of the complex vectors (for Tone: a cosine).
    vector(fmt, kind, n, seed)
        .into_iter()
        .map(|v| v.0)
        .collect()
}

fn rfft_err(fmt: Fmt, kind: Kind, n: usize, seed: u64) -> f64 {
    let x = real_vector(fmt, kind, n, seed);
    let xc: Vec<C> = x.iter().map(|&v| (v as f64, 0.0)).collect();
    let want = dft(&xc, -1.0);
    rel_err(&run_rfft(fmt, &x), &want[..n / 2 + 1])
}

/// c2r of the (rounded) half spectrum of a real vector, against the f64
/// inverse DFT of that very Hermitian spectrum.
fn irfft_err(fmt: Fmt, kind: Kind, n: usize, seed: u64) -> f64 {
    let x = real_vector(fmt, kind, n, seed);
    let xc: Vec<C> = x.iter().map(|&v| (v as f64, 0.0)).collect();
    let spec = dft(&xc, -1.0);
    // Quantise the half spectrum to codes with a common exponent.
    let peak = spec[..n / 2 + 1]
        .iter()
        .fold(0.0f64, |m, c| m.max(c.0.abs()).max(c.1.abs()));
    let e = if peak == 0.0 {
        0
    } else {
        (peak / fmt.max() as f64).log2().ceil() as i32
    };
    let q = |v: f64| ((v * 2f64.powi(-e)).round() as i64).clamp(fmt.min(), fmt.max());
    let mut codes: Vec<(i64, i64)> = spec[..n / 2 + 1].iter().map(|c| (q(c.0), q(c.1))).collect();
    codes[0].1 = 0;
    codes[n / 2].1 = 0;
    // Full Hermitian spectrum of the codes, then the reference inverse.
    let mut full: Vec<C> = vec![(0.0, 0.0); n];
    for (k, &(r, i)) in codes.iter().enumerate() {
        full[k] = (r as f64, i as f64);
        if k > 0 && k < n / 2 {
            full[n - k] = (r as f64, -(i as f64));
        }
    }
    let want: Vec<C> = dft(&full, 1.0)
        .into_iter()
        .map(|(r, i)| (r / n as f64, i / n as f64))
        .collect();
    // Both sides in units of the codes (the common 2^e cancels).
    let got: Vec<C> = run_irfft(fmt, &codes)
        .into_iter()
        .map(|v| (v, 0.0))
        .collect();
    rel_err(&got, &want)
}

fn real_trip_err(fmt: Fmt, kind: Kind, n: usize, seed: u64) -> f64 {
    let x = real_vector(fmt, kind, n, seed);
    let got: Vec<C> = run_real_round_trip(fmt, &x)
        .into_iter()
        .map(|v| (v, 0.0))
        .collect();
    let want: Vec<C> = x.iter().map(|&v| (v as f64, 0.0)).collect();
    rel_err(&got, &want)
}

const SIZES: [usize; 12] = [2, 4, 8, 16, 32, 64, 128, 256, 512, 1024, 2048, 4096];

// ---------------------------------------------------------------------------
// Report (run with `cargo test -p fvr-core --release -- --ignored --nocapture`)
// ---------------------------------------------------------------------------

#[test]
#[ignore = "prints the accuracy table; slow-ish"]
fn accuracy_report() {
    for fmt in [Fmt::Q31, Fmt::Q15] {
        for kind in KINDS {
            let mut line = format!("{fmt:?} {kind:?}:");
            for &n in &SIZES {
                line += &format!(" {n}:{:.2e}", fwd_err(fmt, kind, n, 1));
            }
            std::println!("fwd  {line}");
        }
        for kind in [Kind::Random, Kind::Faint] {
            let mut l1 = format!("{fmt:?} {kind:?}:");
            let mut l2 = l1.clone();
            let mut l3 = l1.clone();
            let mut l4 = l1.clone();
            let mut l5 = l1.clone();
            for &n in &SIZES {
                l1 += &format!(" {n}:{:.2e}", inv_err(fmt, kind, n, 2));
                l2 += &format!(" {n}:{:.2e}", trip_err(fmt, kind, n, 3));
                l3 += &format!(" {n}:{:.2e}", rfft_err(fmt, kind, n, 4));
                l4 += &format!(" {n}:{:.2e}", irfft_err(fmt, kind, n, 5));
                l5 += &format!(" {n}:{:.2e}", real_trip_err(fmt, kind, n, 6));
            }
            std::println!("inv  {l1}");
            std::println!("trip {l2}");
            std::println!("r2c  {l3}");
            std::println!("c2r  {l4}");
            std::println!("rtrip {l5}");
        }
    }
}

// ---------------------------------------------------------------------------
// Asserted bounds
// ---------------------------------------------------------------------------

/// Measured error bound of one transform of length `n`: 2 LSB of relative
/// error per radix-2 stage (plus one), i.e. `2 (log2 n + 1) 2^-31` for Q31
/// and `2 (log2 n + 1) 2^-15` for Q15. The measured errors (see
/// `accuracy_report`) are 2-4x below it: for random full-scale data at
/// n = 4096, 4.3e-9 (Q31) and 2.9e-4 (Q15) against bounds of 1.2e-8 and
/// 7.9e-4.
fn bound(fmt: Fmt, n: usize) -> f64 {
    let lsb = match fmt {
        Fmt::Q31 => 2f64.powi(-31),
        Fmt::Q15 => 2f64.powi(-15),
    };
    2.0 * (n.trailing_zeros() as f64 + 1.0) * lsb
}

const CHECK_SIZES: [usize; 5] = [8, 64, 512, 2048, 4096];

#[test]
fn complex_forward_random_all_sizes() {
    for fmt in [Fmt::Q31, Fmt::Q15] {
        for &n in &SIZES {
            for seed in 0..2 {
                let e = fwd_err(fmt, Kind::Random, n, 10 + seed);
                assert!(e <= bound(fmt, n), "{fmt:?} n={n}: {e:e}");
            }
        }
    }
}

#[test]
fn complex_inverse_random_all_sizes() {
    for fmt in [Fmt::Q31, Fmt::Q15] {
        for &n in &SIZES {
            let e = inv_err(fmt, Kind::Random, n, 20);
            assert!(e <= bound(fmt, n), "{fmt:?} n={n}: {e:e}");
        }
    }
}

#[test]
fn full_scale_inputs_do_not_overflow() {
    // Every sample at +max / -max, impulses of full scale (one of them
    // sqrt(2) x full scale), alternating and random-sign full-scale
    // patterns, a full-scale tone. A wrap-around anywhere would give an
    // error of order 1.
    for fmt in [Fmt::Q31, Fmt::Q15] {
        for kind in KINDS {
            for &n in SIZES.iter() {
                let e = fwd_err(fmt, kind, n, 30);
                assert!(e <= bound(fmt, n), "fwd {fmt:?} {kind:?} n={n}: {e:e}");
                if CHECK_SIZES.contains(&n) {
                    let e = inv_err(fmt, kind, n, 31);
                    assert!(e <= bound(fmt, n), "inv {fmt:?} {kind:?} n={n}: {e:e}");
                }
            }
        }
    }
}

#[test]
fn faint_input_keeps_precision() {
    // max |code| = full scale / 1000: the error relative to the signal must
    // stay within 3x that of a full-scale random input of the same size.
    for fmt in [Fmt::Q31, Fmt::Q15] {
        for &n in &SIZES {
            let full = fwd_err(fmt, Kind::Random, n, 40);
            let faint = fwd_err(fmt, Kind::Faint, n, 41);
            assert!(
                faint <= 3.0 * full + 1e-15,
                "{fmt:?} n={n}: faint {faint:e} vs full {full:e}"
            );
            assert!(faint <= bound(fmt, n), "{fmt:?} n={n}: {faint:e}");
            let full = rfft_err(fmt, Kind::Random, n, 42);
            let faint = rfft_err(fmt, Kind::Faint, n, 43);
            assert!(
                faint <= 3.0 * full + 1e-15,
                "r2c {fmt:?} n={n}: faint {faint:e} vs full {full:e}"
            );
            let full = irfft_err(fmt, Kind::Random, n, 44);
            let faint = irfft_err(fmt, Kind::Faint, n, 45);
            assert!(
                faint <= 3.0 * full + 1e-15,
                "c2r {fmt:?} n={n}: faint {faint:e} vs full {full:e}"
            );
        }
    }
}

#[test]
fn block_exponent_is_scale_invariant() {
    // x and x * 2^k normalise to the same block: identical codes, exponent
    // shifted by exactly k.
    let mut rng = Rng(7);
    let n = 256;
    let x: Vec<CQ31> = (0..n)
        .map(|_| CQ31::new(rng.range(-1000, 1000) as i32, rng.range(-1000, 1000) as i32))
        .collect();
    let mut a = x.clone();
    let mut b: Vec<CQ31> = x
        .iter()
        .map(|v| CQ31::new(v.re << 12, v.im << 12))
        .collect();
    let ea = fft_q31(&mut a, Direction::Forward).unwrap();
    let eb = fft_q31(&mut b, Direction::Forward).unwrap();
    assert_eq!(a, b);
    assert_eq!(eb, ea + 12);
}

#[test]
fn output_uses_the_available_range() {
    // Block floating point must not throw bits away: the largest output
    // component of a random block sits in the top 3 bits of the range.
    for &n in &SIZES {
        let x = vector(Fmt::Q31, Kind::Faint, n, 50);
        let mut b: Vec<CQ31> = x
            .iter()
            .map(|&(r, i)| CQ31::new(r as i32, i as i32))
            .collect();
        fft_q31(&mut b, Direction::Forward).unwrap();
        let m = b
            .iter()
            .map(|v| v.re.unsigned_abs().max(v.im.unsigned_abs()))
            .max()
            .unwrap();
        assert!(m >= 1 << 28, "n={n}: max {m}");
        let x = vector(Fmt::Q15, Kind::Faint, n, 51);
        let mut b: Vec<CQ15> = x
            .iter()
            .map(|&(r, i)| CQ15::new(r as i16, i as i16))
            .collect();
        fft_q15(&mut b, Direction::Forward).unwrap();
        let m = b
            .iter()
            .map(|v| v.re.unsigned_abs().max(v.im.unsigned_abs()))
            .max()
            .unwrap();
        assert!(m >= 1 << 12, "n={n}: max {m}");
    }
}

#[test]
fn forward_inverse_round_trip() {
    for fmt in [Fmt::Q31, Fmt::Q15] {
        for &n in &SIZES {
            for kind in [Kind::Random, Kind::Faint, Kind::RandomSigns] {
                let e = trip_err(fmt, kind, n, 60);
                assert!(e <= 2.0 * bound(fmt, n), "{fmt:?} {kind:?} n={n}: {e:e}");
            }
        }
    }
}

#[test]
fn real_forward_against_reference() {
    for fmt in [Fmt::Q31, Fmt::Q15] {
        for &n in &SIZES {
            for kind in KINDS {
                let e = rfft_err(fmt, kind, n, 70);
                assert!(e <= bound(fmt, n), "{fmt:?} {kind:?} n={n}: {e:e}");
            }
        }
    }
}

#[test]
fn real_forward_matches_complex_transform() {
    for fmt in [Fmt::Q31, Fmt::Q15] {
        for &n in &SIZES {
            let x = real_vector(fmt, Kind::Random, n, 80);
            let xc: Vec<(i64, i64)> = x.iter().map(|&v| (v, 0)).collect();
            let full = run_fft(fmt, &xc, Direction::Forward);
            let half = run_rfft(fmt, &x);
            let e = rel_err(&half, &full[..n / 2 + 1]);
            assert!(e <= 2.0 * bound(fmt, n), "{fmt:?} n={n}: {e:e}");
        }
    }
}

#[test]
fn real_inverse_against_reference() {
    for fmt in [Fmt::Q31, Fmt::Q15] {
        for &n in &SIZES {
            for kind in KINDS {
                let e = irfft_err(fmt, kind, n, 90);
                assert!(e <= bound(fmt, n), "{fmt:?} {kind:?} n={n}: {e:e}");
            }
        }
    }
}

#[test]
fn real_inverse_matches_complex_inverse() {
    // c2r of a half spectrum == complex inverse of the full Hermitian one.
    for &n in &CHECK_SIZES {
        let mut rng = Rng(95);
        let half: Vec<(i64, i64)> = (0..=n / 2)
            .map(|k| {
                let im = if k == 0 || k == n / 2 {
                    0
                } else {
                    rng.range(-(1 << 30), 1 << 30)
                };
                (rng.range(-(1 << 30), 1 << 30), im)
            })
            .collect();
        let mut full = vec![(0i64, 0i64); n];
        for (k, &(r, i)) in half.iter().enumerate() {
            full[k] = (r, i);
            if k > 0 && k < n / 2 {
                full[n - k] = (r, -i);
            }
        }
        let c = run_fft(Fmt::Q31, &full, Direction::Inverse);
        let r: Vec<C> = run_irfft(Fmt::Q31, &half)
            .into_iter()
            .map(|v| (v, 0.0))
            .collect();
        let e = rel_err(&r, &c);
        assert!(e <= 2.0 * bound(Fmt::Q31, n), "n={n}: {e:e}");
    }
}

#[test]
fn real_round_trip() {
    for fmt in [Fmt::Q31, Fmt::Q15] {
        for &n in &SIZES {
            for kind in [Kind::Random, Kind::Faint, Kind::Alternating, Kind::DcMin] {
                let e = real_trip_err(fmt, kind, n, 100);
                assert!(e <= 2.0 * bound(fmt, n), "{fmt:?} {kind:?} n={n}: {e:e}");
            }
        }
    }
}

#[test]
fn bad_lengths_are_errors() {
    for len in [0usize, 1, 3, 5, 6, 7, 12, 100, 1000, 4095, 4097, 6144, 8192] {
        let mut b31 = vec![CQ31::new(5, 7); len];
        let mut b15 = vec![CQ15::new(5, 7); len];
        for dir in [Direction::Forward, Direction::Inverse] {
            assert_eq!(
                fft_q31(&mut b31, dir),
                Err(FftError::UnsupportedLength { len })
            );
            assert_eq!(
                fft_q15(&mut b15, dir),
                Err(FftError::UnsupportedLength { len })
            );
        }
        assert!(b31.iter().all(|v| *v == CQ31::new(5, 7)));
        assert!(b15.iter().all(|v| *v == CQ15::new(5, 7)));
        // Real transforms: `len` reals, a matching half spectrum.
        let r31 = vec![Q31(3); len];
        let r15 = vec![Q15(3); len];
        let mut s31 = vec![CQ31::ZERO; len / 2 + 1];
        let mut s15 = vec![CQ15::ZERO; len / 2 + 1];
        let err = Err(FftError::UnsupportedLength { len });
        assert_eq!(rfft_q31(&r31, &mut s31), err);
        assert_eq!(rfft_q15(&r15, &mut s15), err);
        let mut o31 = vec![Q31::ZERO; len];
        let mut o15 = vec![Q15::ZERO; len];
        assert_eq!(irfft_q31(&mut s31, &mut o31), err);
        assert_eq!(irfft_q15(&mut s15, &mut o15), err);
    }
    // Right transform length, wrong companion buffer.
    let r31 = vec![Q31(3); 64];
    let r15 = vec![Q15(3); 64];
    for bins in [0usize, 32, 34, 64] {
        let mut s31 = vec![CQ31::ZERO; bins];
        let mut s15 = vec![CQ15::ZERO; bins];
        let err = Err(FftError::BufferLength {
            expected: 33,
            found: bins,
        });
        assert_eq!(rfft_q31(&r31, &mut s31), err);
        assert_eq!(rfft_q15(&r15, &mut s15), err);
        let mut o31 = vec![Q31::ZERO; 64];
        let mut o15 = vec![Q15::ZERO; 64];
        assert_eq!(irfft_q31(&mut s31, &mut o31), err);
        assert_eq!(irfft_q15(&mut s15, &mut o15), err);
    }
    let e = FftError::UnsupportedLength { len: 3 };
    assert!(format!("{e}").contains("power of two"));
}

#[test]
fn any_length_and_content_never_panics() {
    let mut rng = Rng(110);
    for len in 0..=70usize {
        let mut b31: Vec<CQ31> = (0..len)
            .map(|_| CQ31::new(rng.next() as i32, rng.next() as i32))
            .collect();
        let mut b15: Vec<CQ15> = (0..len)
            .map(|_| CQ15::new(rng.next() as i16, rng.next() as i16))
            .collect();
        let _ = fft_q31(&mut b31, Direction::Forward);
        let _ = fft_q15(&mut b15, Direction::Inverse);
        let r31: Vec<Q31> = (0..len).map(|_| Q31(rng.next() as i32)).collect();
        let mut s31 = vec![CQ31::new(i32::MIN, i32::MIN); len / 2 + 1];
        let _ = rfft_q31(&r31, &mut s31);
        let mut o31 = vec![Q31::ZERO; len];
        let _ = irfft_q31(&mut s31, &mut o31);
        let r15: Vec<Q15> = (0..len).map(|_| Q15(rng.next() as i16)).collect();
        let mut s15 = vec![CQ15::new(i16::MIN, i16::MAX); len / 2 + 1];
        let _ = rfft_q15(&r15, &mut s15);
        let mut o15 = vec![Q15::ZERO; len];
        let _ = irfft_q15(&mut s15, &mut o15);
    }
    // All-extreme blocks at the largest size.
    let mut b = vec![CQ31::new(i32::MIN, i32::MIN); 4096];
    assert!(fft_q31(&mut b, Direction::Inverse).is_ok());
    let mut s = vec![CQ15::new(i16::MIN, i16::MIN); 2049];
    let mut o = vec![Q15::ZERO; 4096];
    assert!(irfft_q15(&mut s, &mut o).is_ok());
}

#[test]
fn zero_input_gives_zero_output() {
    let mut b = vec![CQ31::ZERO; 64];
    assert_eq!(fft_q31(&mut b, Direction::Forward), Ok(0));
    assert!(b.iter().all(|v| *v == CQ31::ZERO));
    let mut s = vec![CQ15::ZERO; 33];
    let mut o = vec![Q15(9); 64];
    assert!(irfft_q15(&mut s, &mut o).is_ok());
    assert!(o.iter().all(|v| v.0 == 0));
}

#[test]
fn twiddle_table_matches_f64_sine() {
    assert_eq!(QUARTER_SIN_Q31.len(), 1025);
    assert_eq!(TABLE_BYTES, 4100);
    let mut q15_exact = 0;
    for (k, &v) in QUARTER_SIN_Q31.iter().enumerate() {
        let s = (core::f64::consts::PI * k as f64 / 2048.0).sin();
        let want = (s * 2f64.powi(31)).round().min(i32::MAX as f64) as i32;
        assert_eq!(v, want, "entry {k}");
        let w15 = (s * 32768.0).round().min(32767.0) as i32;
        let got15 = q15_from_q31(v) as i32;
        assert!((got15 - w15).abs() <= 1, "q15 entry {k}");
        q15_exact += (got15 == w15) as usize;
    }
    // Double rounding may move a Q15 entry by one code only at exact ties.
    assert!(q15_exact >= 1020, "{q15_exact}");
}

#[test]
fn q_conversions_saturate_and_round() {
    assert_eq!(Q15::from_f32(0.5), Q15(16384));
    assert_eq!(Q15::from_f32(-1.0), Q15::MIN);
    assert_eq!(Q15::from_f32(1.0), Q15::MAX);
    assert_eq!(Q15::from_f32(7.0), Q15::MAX);
    assert_eq!(Q15::from_f32(-7.0), Q15::MIN);
    assert_eq!(Q15::from_f32(f32::NAN), Q15::ZERO);
    assert_eq!(Q15::from_f32(f32::INFINITY), Q15::MAX);
    assert_eq!(Q15::from_f32(1.5 / 32768.0), Q15(2));
    assert_eq!(Q15::from_f32(-1.5 / 32768.0), Q15(-2));
    assert_eq!(Q15::from_f32(0.499_999_97 / 32768.0), Q15(0));
    assert_eq!(Q31::from_f32(0.5), Q31(1 << 30));
    assert_eq!(Q31::from_f32(1.0), Q31::MAX);
    assert_eq!(Q31::from_f32(-1.0), Q31::MIN);
    assert_eq!(Q31::from_f32(-3.0), Q31::MIN);
    assert_eq!(Q31::from_f32(f32::NEG_INFINITY), Q31::MIN);
    assert_eq!(Q31::from_f32(f32::NAN), Q31::ZERO);
    assert_eq!(Q31::from_f32(2.5 / 2_147_483_648.0), Q31(3));
    assert_eq!(Q31(1 << 30).to_f32(), 0.5);
    assert_eq!(Q15::MIN.to_f32(), -1.0);
    assert_eq!(Q31(1 << 30).to_f32_exp(3), 4.0);
    assert_eq!(Q15(16384).to_f32_exp(-200), 0.0);
    assert_eq!(Q15(16384).to_f32_exp(-140), 2f32.powi(-141));
    assert_eq!(CQ31::from_f32(0.25, -0.25), CQ31::new(1 << 29, -(1 << 29)));
    assert_eq!(
        CQ15::from_f32(0.25, 2.0).to_f32(),
        (0.25, 32767.0 / 32768.0)
    );
    assert_eq!(Q31(3).shift_sat(-1), Q31(2));
    assert_eq!(Q31(-3).shift_sat(-1), Q31(-1));
    assert_eq!(Q31(1 << 20).shift_sat(11), Q31::MAX);
    assert_eq!(Q31(-(1 << 20)).shift_sat(11), Q31::MIN);
    assert_eq!(Q31(5).shift_sat(-100), Q31(0));
    assert_eq!(Q15(100).shift_sat(2), Q15(400));
    assert_eq!(Q15(100).shift_sat(100), Q15::MAX);
    assert_eq!(CQ15::new(-100, 3).shift_sat(-1), CQ15::new(-50, 2));
    assert_eq!(
        CQ31::new(1, -1).shift_sat(40),
        CQ31::new(i32::MAX, i32::MIN)
    );
}

#[test]
fn exponent_applies_to_values() {
    // An impulse of 0.5 has a flat spectrum of 0.5; its inverse is 0.5 / N
    // at n = 0, i.e. 2^-1 / N.
    let mut b = [CQ15::ZERO; 16];
    b[0] = CQ15::new(16384, 0);
    let e = fft_q15(&mut b, Direction::Forward).unwrap();
    for v in &b {
        assert_eq!(v.to_f32_exp(e), (0.5, 0.0));
    }
    let mut c = [CQ31::ZERO; 16];
    c[0] = CQ31::new(1 << 30, 0);
    let e = fft_q31(&mut c, Direction::Inverse).unwrap();
    assert_eq!(c[0].to_f32_exp(e), (0.5 / 16.0, 0.0));
    assert_eq!(c[5].to_f32_exp(e), (0.5 / 16.0, 0.0));
}

#[test]
fn cis_matches_f64_everywhere() {
    use super::tables::cis_q31;
    let one = 2f64.powi(31);
    let mut rng = Rng(77);
    let mut worst = 0.0f64;
    for i in 0..20000u64 {
        let phase = if i < 4096 {
            (i as u32) << 20
        } else {
            rng.next() as u32
        };
        let (c, s) = cis_q31(phase);
        let a = 2.0 * core::f64::consts::PI * phase as f64 / 2f64.powi(32);
        let (wc, ws) = (
            (a.cos() * one).min(i32::MAX as f64),
            (a.sin() * one).min(i32::MAX as f64),
        );
        worst = worst.max((c as f64 - wc).abs()).max((s as f64 - ws).abs());
    }
    assert!(worst <= 1.0, "worst error {worst} LSB");
}
