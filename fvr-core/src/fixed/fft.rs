//! Block-floating-point fixed-point FFTs (Q15 and Q31), integer-only.
//!
//! # What goes in, what comes out
//!
//! | function       | input                         | output                          |
//! |----------------|-------------------------------|---------------------------------|
//! | [`fft_q31`]    | `N` x [`CQ31`], in place       | `N` bins (or samples), in place |
//! | [`fft_q15`]    | `N` x [`CQ15`], in place       | same                            |
//! | [`rfft_q31`]   | `N` x [`Q31`] reals            | `N/2 + 1` x [`CQ31`] bins       |
//! | [`rfft_q15`]   | `N` x [`Q15`] reals            | `N/2 + 1` x [`CQ15`] bins       |
//! | [`irfft_q31`]  | `N/2 + 1` x [`CQ31`] (scratch) | `N` x [`Q31`] reals             |
//! | [`irfft_q15`]  | `N/2 + 1` x [`CQ15`] (scratch) | `N` x [`Q15`] reals             |
//!
//! `N` is a power of two in `2..=4096`; anything else, or a companion buffer
//! of the wrong length, is an [`FftError`] (never a panic). Nothing is
//! allocated: every transform works in the caller's buffers.
//!
//! Every function returns a **block exponent** `e`: the exact transform of
//! the input codes equals the output codes times `2^e`. The exponent is the
//! same whether you read the codes as integers or as Q values, because input
//! and output share one Q format (Q1.15 for `*_q15`, Q1.31 for `*_q31`):
//!
//! * forward: `X[k] = sum_n x[n] * exp(-2*pi*i*k*n/N) = out[k] * 2^e`;
//! * inverse: `x[n] = (1/N) * sum_k X[k] * exp(+2*pi*i*k*n/N) = out[n] * 2^e`
//!   (the `1/N` is part of `e`, so forward then inverse gives back the input
//!   times `2^(e_fwd + e_inv)`, with no loss of precision to the `1/N`);
//! * [`rfft_q31`]/[`rfft_q15`]: bins `0..=N/2` of the forward transform of a
//!   real signal (the rest are their conjugates);
//! * [`irfft_q31`]/[`irfft_q15`]: the inverse (with `1/N`) of the Hermitian
//!   spectrum whose bins `0..=N/2` are given; the imaginary parts of bins `0`
//!   and `N/2` are ignored (they are zero in a real signal's spectrum).
//!
//! # Algorithm
//!
//! Iterative radix-2 decimation in time: bit-reversal permutation, then
//! `log2 N` stages of butterflies `(a + w*b, a - w*b)`. Within a stage the
//! twiddle `w_j` for `j >= h/2` (half-span `h`) is `w_(j-h/2)` times `-i`
//! (`+i` for the inverse), so one table entry serves two butterflies and the
//! rotation by `∓i` is exact. The butterflies with `w = 1` or `w = ∓i` use no
//! multiply at all and are exact. Twiddles come from one quarter-wave Q31
//! table ([`super::tables`]); the real transforms run the `N/2`-point complex
//! FFT on even/odd samples packed as `re/im` and split (or, for the inverse,
//! pre-combine) the half spectrum with the `N`-point twiddles.
//!
//! # Scaling (block floating point)
//!
//! Before every stage (and before the real-FFT split/merge pass) the largest
//! component magnitude `M` of the block is known (it is tracked while the
//! previous stage writes its outputs). A stage can grow a component by at
//! most a factor `G`: `G = 2` for the first two stages (twiddles `1`, `∓i`)
//! and `G = 1 + sqrt 2` for the others (and for the split/merge pass). From
//! `M` and `G` the stage picks:
//!
//! * if `G * M` fits with a factor two to spare, a left shift by as many
//!   bits `k` as still fit (exact; it is what keeps a faint input at full
//!   precision: the input block is normalised up before the first stage and
//!   any later block that lost headroom is normalised up again);
//! * otherwise the smallest right shift `s` (0, 1 or 2) with which
//!   `G * M / 2^s` cannot overflow.
//!
//! The exponent accumulates `s - k` per stage. Every result is still
//! saturated on the way out, so even a mis-estimate could not wrap around.
//!
//! # Rounding
//!
//! * Q31: products are `i32 x i32 -> i64`; the two products of a complex
//!   multiply are summed exactly in `i64`, then carried with 30 fractional
//!   bits below the output LSB (`a << 30 ± (sum >> 1)` - the truncation is
//!   `2^-30` LSB), and the stage output is rounded once, to nearest (ties
//!   up), by the shift `30 + s`.
//! * Q15: the same with `i16 x i16 -> i32` products and 14 fractional bits;
//!   twiddles are the Q31 table entries rounded to Q15.
//! * Split/merge pass of the real transforms: each product is truncated to
//!   28 (Q31) or 12 (Q15) fractional bits before summing (the operands there
//!   have one extra integer bit), then one rounding shift as above.
//! * Butterflies with `w = 1` or `w = ∓i` round only when `s > 0`.
//!
//! So each stage adds at most one rounding (half an LSB) per output
//! component, plus a twiddle quantisation of `2^-32` (Q31) or `2^-16` (Q15)
//! relative; see the module tests for the measured end-to-end errors.

use super::q::{CQ15, CQ31, Q15, Q31};
use super::tables::{q15_from_q31, CIRCLE, QUARTER, QUARTER_SIN_Q31};

/// Smallest supported transform length.
pub const MIN_LEN: usize = 2;
/// Largest supported transform length.
pub const MAX_LEN: usize = CIRCLE;

/// Transform direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Direction {
    /// `X[k] = sum_n x[n] exp(-2 pi i k n / N)`.
    Forward,
    /// `x[n] = (1/N) sum_k X[k] exp(+2 pi i k n / N)`.
    Inverse,
}

/// Why a transform was refused. The buffers are left untouched.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FftError {
    /// The transform length is not a power of two in `2..=4096`.
    UnsupportedLength {
        /// The length that was passed.
        len: usize,
    },
    /// A second buffer does not have the length the transform needs.
    BufferLength {
        /// The length the transform needs.
        expected: usize,
        /// The length that was passed.
        found: usize,
    },
}

impl core::fmt::Display for FftError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FftError::UnsupportedLength { len } => write!(
                f,
                "FFT length {len} is not a power of two in {MIN_LEN}..={MAX_LEN}"
            ),
            FftError::BufferLength { expected, found } => {
                write!(
                    f,
                    "buffer has length {found}, the transform needs {expected}"
                )
            }
        }
    }
}

/// Growth bounds in 16.16 fixed point (rounded up).
const G_TWO: u64 = 2 << 16;
/// `1 + sqrt(2)` = 2.41421356.. -> 158217.9 / 65536.
const G_R2: u64 = 158_218;

// ---------------------------------------------------------------------------
// Per-format arithmetic
// ---------------------------------------------------------------------------

/// Arithmetic of one complex fixed-point format. Every method saturates its
/// results; the shift choice (see the module docs) makes saturation a
/// safety net that ordinary data never reaches.
trait Arith: Copy {
    /// Real scalar of the same format.
    type Real: Copy;
    /// Twiddle component type.
    type Tw: Copy;
    /// Largest positive raw component value.
    const LIMIT: u64;

    fn tw(q31: i32) -> Self::Tw;
    fn pack(re: Self::Real, im: Self::Real) -> Self;
    fn unpack(self) -> (Self::Real, Self::Real);
    fn real_part(self) -> Self;
    /// `max(|re|, |im|)`.
    fn absmax(self) -> u32;
    /// Exact left shift (saturating).
    fn shl_sat(self, k: u32) -> Self;
    /// `(a + r(b), a - r(b)) / 2^s`, `r(b) = b` or `∓i b` (`ROT`; `-i` forward).
    fn bf_unit<const INV: bool, const ROT: bool>(a: Self, b: Self, s: u32) -> (Self, Self);
    /// `(a + t, a - t) / 2^s` with `t = r(w b)`, `w = c ∓ i sn` (`∓`: forward/inverse).
    fn bf_tw<const INV: bool, const ROT: bool>(
        a: Self,
        b: Self,
        c: Self::Tw,
        sn: Self::Tw,
        s: u32,
    ) -> (Self, Self);
    /// r2c split of bin pair `(k, M-k)`; `w = c - i sn = exp(-2 pi i k / N)`.
    fn split_fwd(zk: Self, zmk: Self, c: Self::Tw, sn: Self::Tw, s: u32) -> (Self, Self);
    /// c2r merge of bin pair `(k, M-k)`; same `c`, `sn` as [`Arith::split_fwd`].
    fn split_inv(xk: Self, xmk: Self, c: Self::Tw, sn: Self::Tw, s: u32) -> (Self, Self);
    /// r2c bins `0` and `N/2` from `Z[0]`: `(re + im, re - im) / 2^s`.
    fn split_fwd_dc(z: Self, s: u32) -> (Self, Self);
    /// c2r `Z[0]` from bins `0` and `N/2`: `(x0 + xm, x0 - xm) / 2^(s+1)` (real parts).
    fn split_inv_dc(x0: Self, xm: Self, s: u32) -> Self;
    /// `conj(z) / 2^s` (the middle bin of both split and merge).
    fn conj_shift(z: Self, s: u32) -> Self;
}

/// Applies the optional `∓i` rotation: forward `-i (re, im) = (im, -re)`,
/// inverse `+i (re, im) = (-im, re)`.
#[inline(always)]
fn rot<const INV: bool, const ROT: bool, T: core::ops::Neg<Output = T>>(re: T, im: T) -> (T, T) {
    if !ROT {
        (re, im)
    } else if INV {
        (-im, re)
    } else {
        (im, -re)
    }
}

/// `round(y / 2^sh)` (ties up) saturated to `i32`; `sh >= 1`.
#[inline(always)]
fn rnd31(y: i64, sh: u32) -> i32 {
    let v = (y + (1i64 << (sh - 1))) >> sh;
    v.clamp(i32::MIN as i64, i32::MAX as i64) as i32
}

/// `round(y / 2^sh)` (ties up) saturated to `i16`; `sh >= 1`.
#[inline(always)]
fn rnd15(y: i32, sh: u32) -> i16 {
    let v = (y + (1i32 << (sh - 1))) >> sh;
    v.clamp(i16::MIN as i32, i16::MAX as i32) as i16
}

/// Fractional bits kept below the LSB in the Q31 butterflies.
const F31: u32 = 30;
/// Fractional bits kept below the LSB in the Q31 split/merge pass.
const FS31: u32 = 28;
/// Fractional bits kept below the LSB in the Q15 butterflies.
const F15: u32 = 14;
/// Fractional bits kept below the LSB in the Q15 split/merge pass.
const FS15: u32 = 12;

impl Arith for CQ31 {
    type Real = Q31;
    type Tw = i32;
    const LIMIT: u64 = i32::MAX as u64;

    #[inline(always)]
    fn tw(q31: i32) -> i32 {
        q31
    }
    #[inline(always)]
    fn pack(re: Q31, im: Q31) -> Self {
        CQ31 { re: re.0, im: im.0 }
    }
    #[inline(always)]
    fn unpack(self) -> (Q31, Q31) {
        (Q31(self.re), Q31(self.im))
    }
    #[inline(always)]
    fn real_part(self) -> Self {
        CQ31 { re: self.re, im: 0 }
    }
    #[inline(always)]
    fn absmax(self) -> u32 {
        self.re.unsigned_abs().max(self.im.unsigned_abs())
    }
    #[inline(always)]
    fn shl_sat(self, k: u32) -> Self {
        let k = k.min(32);
        let sat = |v: i32| ((v as i64) << k).clamp(i32::MIN as i64, i32::MAX as i64) as i32;
        CQ31 {
            re: sat(self.re),
            im: sat(self.im),
        }
    }
    #[inline(always)]
    fn bf_unit<const INV: bool, const ROT: bool>(a: Self, b: Self, s: u32) -> (Self, Self) {
        let (tr, ti) = rot::<INV, ROT, i64>(b.re as i64, b.im as i64);
        let (ar, ai) = (a.re as i64, a.im as i64);
        // 2v rounded by s + 1 == v rounded by s (and exactly v for s == 0).
        let sh = s + 1;
        (
            CQ31 {
                re: rnd31((ar + tr) << 1, sh),
                im: rnd31((ai + ti) << 1, sh),
            },
            CQ31 {
                re: rnd31((ar - tr) << 1, sh),
                im: rnd31((ai - ti) << 1, sh),
            },
        )
    }
    #[inline(always)]
    fn bf_tw<const INV: bool, const ROT: bool>(
        a: Self,
        b: Self,
        c: i32,
        sn: i32,
        s: u32,
    ) -> (Self, Self) {
        let (br, bi, c, sn) = (b.re as i64, b.im as i64, c as i64, sn as i64);
        // |b| components <= 2^31, |c|, |sn| < 2^31: each product < 2^62 and the
        // sum of two < 2^63 - exact in i64.
        let (pr, pi) = if INV {
            (br * c - bi * sn, bi * c + br * sn)
        } else {
            (br * c + bi * sn, bi * c - br * sn)
        };
        let (tr, ti) = rot::<INV, ROT, i64>(pr >> (31 - F31), pi >> (31 - F31));
        let (ar, ai) = ((a.re as i64) << F31, (a.im as i64) << F31);
        let sh = F31 + s;
        (
            CQ31 {
                re: rnd31(ar + tr, sh),
                im: rnd31(ai + ti, sh),
            },
            CQ31 {
                re: rnd31(ar - tr, sh),
                im: rnd31(ai - ti, sh),
            },
        )
    }
    #[inline(always)]
    fn split_fwd(zk: Self, zmk: Self, c: i32, sn: i32, s: u32) -> (Self, Self) {
        let (a, b, cc, d) = (zk.re as i64, zk.im as i64, zmk.re as i64, zmk.im as i64);
        let (c, sn) = (c as i64, sn as i64);
        // A = Z[k] + conj Z[M-k], B = Z[k] - conj Z[M-k]: |components| <= 2^32.
        let (ar, ai) = (a + cc, b - d);
        let (br, bi) = (a - cc, b + d);
        // Q = w B, w = c - i sn; each product < 2^63, truncated to FS31 bits.
        let p = 31 - FS31;
        let qr = ((br * c) >> p) + ((bi * sn) >> p);
        let qi = ((bi * c) >> p) - ((br * sn) >> p);
        let (ar, ai) = (ar << FS31, ai << FS31);
        // 2 X[k] = A - i Q, 2 X[M-k] = conj A - i conj Q.
        let sh = FS31 + 1 + s;
        (
            CQ31 {
                re: rnd31(ar + qi, sh),
                im: rnd31(ai - qr, sh),
            },
            CQ31 {
                re: rnd31(ar - qi, sh),
                im: rnd31(-ai - qr, sh),
            },
        )
    }
    #[inline(always)]
    fn split_inv(xk: Self, xmk: Self, c: i32, sn: i32, s: u32) -> (Self, Self) {
        let (a, b, cc, d) = (xk.re as i64, xk.im as i64, xmk.re as i64, xmk.im as i64);
        let (c, sn) = (c as i64, sn as i64);
        let (ar, ai) = (a + cc, b - d);
        let (br, bi) = (a - cc, b + d);
        // R = conj(w) B, conj(w) = c + i sn.
        let p = 31 - FS31;
        let rr = ((br * c) >> p) - ((bi * sn) >> p);
        let ri = ((bi * c) >> p) + ((br * sn) >> p);
        let (ar, ai) = (ar << FS31, ai << FS31);
        // 2 Z[k] = A + i R, 2 Z[M-k] = conj A + i conj R.
        let sh = FS31 + 1 + s;
        (
            CQ31 {
                re: rnd31(ar - ri, sh),
                im: rnd31(ai + rr, sh),
            },
            CQ31 {
                re: rnd31(ar + ri, sh),
                im: rnd31(-ai + rr, sh),
            },
        )
    }
    #[inline(always)]
    fn split_fwd_dc(z: Self, s: u32) -> (Self, Self) {
        let (r, i) = (z.re as i64, z.im as i64);
        (
            CQ31 {
                re: rnd31((r + i) << 1, s + 1),
                im: 0,
            },
            CQ31 {
                re: rnd31((r - i) << 1, s + 1),
                im: 0,
            },
        )
    }
    #[inline(always)]
    fn split_inv_dc(x0: Self, xm: Self, s: u32) -> Self {
        let (a, c) = (x0.re as i64, xm.re as i64);
        CQ31 {
            re: rnd31(a + c, s + 1),
            im: rnd31(a - c, s + 1),
        }
    }
    #[inline(always)]
    fn conj_shift(z: Self, s: u32) -> Self {
        CQ31 {
            re: rnd31((z.re as i64) << 1, s + 1),
            im: rnd31(-(z.im as i64) << 1, s + 1),
        }
    }
}

impl Arith for CQ15 {
    type Real = Q15;
    type Tw = i16;
    const LIMIT: u64 = i16::MAX as u64;

    #[inline(always)]
    fn tw(q31: i32) -> i16 {
        q15_from_q31(q31)
    }
    #[inline(always)]
    fn pack(re: Q15, im: Q15) -> Self {
        CQ15 { re: re.0, im: im.0 }
    }
    #[inline(always)]
    fn unpack(self) -> (Q15, Q15) {
        (Q15(self.re), Q15(self.im))
    }
    #[inline(always)]
    fn real_part(self) -> Self {
        CQ15 { re: self.re, im: 0 }
    }
    #[inline(always)]
    fn absmax(self) -> u32 {
        (self.re.unsigned_abs().max(self.im.unsigned_abs())) as u32
    }
    #[inline(always)]
    fn shl_sat(self, k: u32) -> Self {
        let k = k.min(16);
        let sat = |v: i16| ((v as i32) << k).clamp(i16::MIN as i32, i16::MAX as i32) as i16;
        CQ15 {
            re: sat(self.re),
            im: sat(self.im),
        }
    }
    #[inline(always)]
    fn bf_unit<const INV: bool, const ROT: bool>(a: Self, b: Self, s: u32) -> (Self, Self) {
        let (tr, ti) = rot::<INV, ROT, i32>(b.re as i32, b.im as i32);
        let (ar, ai) = (a.re as i32, a.im as i32);
        let sh = s + 1;
        (
            CQ15 {
                re: rnd15((ar + tr) << 1, sh),
                im: rnd15((ai + ti) << 1, sh),
            },
            CQ15 {
                re: rnd15((ar - tr) << 1, sh),
                im: rnd15((ai - ti) << 1, sh),
            },
        )
    }
    #[inline(always)]
    fn bf_tw<const INV: bool, const ROT: bool>(
        a: Self,
        b: Self,
        c: i16,
        sn: i16,
        s: u32,
    ) -> (Self, Self) {
        let (br, bi, c, sn) = (b.re as i32, b.im as i32, c as i32, sn as i32);
        // |b| <= 2^15, |c|, |sn| <= 2^15 - 1: the sum of two products is
        // below 2^31 - 2^16 - exact in i32.
        let (pr, pi) = if INV {
            (br * c - bi * sn, bi * c + br * sn)
        } else {
            (br * c + bi * sn, bi * c - br * sn)
        };
        let (tr, ti) = rot::<INV, ROT, i32>(pr >> (15 - F15), pi >> (15 - F15));
        let (ar, ai) = ((a.re as i32) << F15, (a.im as i32) << F15);
        let sh = F15 + s;
        (
            CQ15 {
                re: rnd15(ar + tr, sh),
                im: rnd15(ai + ti, sh),
            },
            CQ15 {
                re: rnd15(ar - tr, sh),
                im: rnd15(ai - ti, sh),
            },
        )
    }
    #[inline(always)]
    fn split_fwd(zk: Self, zmk: Self, c: i16, sn: i16, s: u32) -> (Self, Self) {
        let (a, b, cc, d) = (zk.re as i32, zk.im as i32, zmk.re as i32, zmk.im as i32);
        let (c, sn) = (c as i32, sn as i32);
        let (ar, ai) = (a + cc, b - d);
        let (br, bi) = (a - cc, b + d);
        // |B| components <= 2^16, times < 2^15: each product < 2^31.
        let p = 15 - FS15;
        let qr = ((br * c) >> p) + ((bi * sn) >> p);
        let qi = ((bi * c) >> p) - ((br * sn) >> p);
        let (ar, ai) = (ar << FS15, ai << FS15);
        let sh = FS15 + 1 + s;
        (
            CQ15 {
                re: rnd15(ar + qi, sh),
                im: rnd15(ai - qr, sh),
            },
            CQ15 {
                re: rnd15(ar - qi, sh),
                im: rnd15(-ai - qr, sh),
            },
        )
    }
    #[inline(always)]
    fn split_inv(xk: Self, xmk: Self, c: i16, sn: i16, s: u32) -> (Self, Self) {
        let (a, b, cc, d) = (xk.re as i32, xk.im as i32, xmk.re as i32, xmk.im as i32);
        let (c, sn) = (c as i32, sn as i32);
        let (ar, ai) = (a + cc, b - d);
        let (br, bi) = (a - cc, b + d);
        let p = 15 - FS15;
        let rr = ((br * c) >> p) - ((bi * sn) >> p);
        let ri = ((bi * c) >> p) + ((br * sn) >> p);
        let (ar, ai) = (ar << FS15, ai << FS15);
        let sh = FS15 + 1 + s;
        (
            CQ15 {
                re: rnd15(ar - ri, sh),
                im: rnd15(ai + rr, sh),
            },
            CQ15 {
                re: rnd15(ar + ri, sh),
                im: rnd15(-ai + rr, sh),
            },
        )
    }
    #[inline(always)]
    fn split_fwd_dc(z: Self, s: u32) -> (Self, Self) {
        let (r, i) = (z.re as i32, z.im as i32);
        (
            CQ15 {
                re: rnd15((r + i) << 1, s + 1),
                im: 0,
            },
            CQ15 {
                re: rnd15((r - i) << 1, s + 1),
                im: 0,
            },
        )
    }
    #[inline(always)]
    fn split_inv_dc(x0: Self, xm: Self, s: u32) -> Self {
        let (a, c) = (x0.re as i32, xm.re as i32);
        CQ15 {
            re: rnd15(a + c, s + 1),
            im: rnd15(a - c, s + 1),
        }
    }
    #[inline(always)]
    fn conj_shift(z: Self, s: u32) -> Self {
        CQ15 {
            re: rnd15((z.re as i32) << 1, s + 1),
            im: rnd15(-(z.im as i32) << 1, s + 1),
        }
    }
}

// ---------------------------------------------------------------------------
// Block scaling
// ---------------------------------------------------------------------------

/// Upper bound (with a 2-LSB margin for twiddle rounding) of the largest
/// component a stage with growth `g` (16.16) can produce from max `m`.
#[inline]
fn need(m: u64, g: u64) -> u64 {
    ((m * g + 0xFFFF) >> 16) + 2
}

/// Whether values bounded by `n` stay within `limit` after a rounding right
/// shift by `s`.
#[inline]
fn fits(n: u64, s: u32, limit: u64) -> bool {
    if s == 0 {
        n <= limit
    } else {
        // round(v / 2^s) <= v / 2^s + 1/2 <= limit.
        n <= (limit << s) - (1u64 << (s - 1))
    }
}

/// Chooses the scaling before a pass with growth `g` over a block whose
/// largest component is `m`: normalises the block up by `k` bits when it
/// has the headroom (exactly, in place) and returns `(k, s, m * 2^k)`, where
/// `s` is the right shift the pass must apply.
fn prepare<T: Arith>(buf: &mut [T], m: u32, g: u64) -> (u32, u32, u32) {
    if m == 0 {
        return (0, 0, 0);
    }
    let limit = T::LIMIT;
    let m = m as u64;
    let mut k = 0u32;
    // m << (k + 1) <= limit keeps m * g inside u64 and the shift exact.
    while (m << (k + 1)) <= limit && fits(need(m << (k + 1), g), 0, limit) {
        k += 1;
    }
    if k > 0 {
        for v in buf.iter_mut() {
            *v = v.shl_sat(k);
        }
        return (k, 0, (m << k) as u32);
    }
    let n = need(m, g);
    let mut s = 0u32;
    while s < 8 && !fits(n, s, limit) {
        s += 1;
    }
    (0, s, m as u32)
}

fn absmax_of<T: Arith>(buf: &[T]) -> u32 {
    buf.iter().fold(0u32, |m, v| m.max(v.absmax()))
}

// ---------------------------------------------------------------------------
// Complex FFT core
// ---------------------------------------------------------------------------

/// In-place bit-reversal permutation of a power-of-two-length buffer.
fn bit_reverse<T>(buf: &mut [T]) {
    let n = buf.len();
    if n <= 2 {
        return;
    }
    let shift = usize::BITS - n.trailing_zeros();
    for i in 0..n {
        let j = i.reverse_bits() >> shift;
        if i < j {
            buf.swap(i, j);
        }
    }
}

/// First radix-2 stage: `w = 1` only.
fn stage_first<T: Arith>(buf: &mut [T], s: u32) -> u32 {
    let mut m = 0u32;
    for pair in buf.chunks_exact_mut(2) {
        if let [a, b] = pair {
            let (x, y) = T::bf_unit::<false, false>(*a, *b, s);
            m = m.max(x.absmax()).max(y.absmax());
            *a = x;
            *b = y;
        }
    }
    m
}

/// One radix-2 stage with half-span `h >= 2` (groups of `2h`). Returns the
/// largest output component.
fn stage<T: Arith, const INV: bool>(buf: &mut [T], h: usize, s: u32) -> u32 {
    let half = h / 2;
    // Twiddle j (j < half) is exp(∓2 pi i j / (2h)), table index j * step.
    let step = (QUARTER / half).max(1);
    let mut m = 0u32;
    for grp in buf.chunks_exact_mut(2 * h) {
        let (lo, hi) = grp.split_at_mut(h);
        let (lo0, lo1) = lo.split_at_mut(half);
        let (hi0, hi1) = hi.split_at_mut(half);
        let mut it = lo0
            .iter_mut()
            .zip(hi0.iter_mut())
            .zip(lo1.iter_mut().zip(hi1.iter_mut()));
        // j = 0: w = 1 and w = ∓i, exact.
        if let Some(((a0, b0), (a1, b1))) = it.next() {
            let (x0, y0) = T::bf_unit::<INV, false>(*a0, *b0, s);
            let (x1, y1) = T::bf_unit::<INV, true>(*a1, *b1, s);
            m = m
                .max(x0.absmax())
                .max(y0.absmax())
                .max(x1.absmax())
                .max(y1.absmax());
            *a0 = x0;
            *b0 = y0;
            *a1 = x1;
            *b1 = y1;
        }
        // sin(j step) = T[j step], cos(j step) = T[1024 - j step].
        let sines = QUARTER_SIN_Q31.iter().step_by(step).skip(1);
        let cosines = QUARTER_SIN_Q31.iter().rev().step_by(step).skip(1);
        for (((a0, b0), (a1, b1)), (&sn, &c)) in it.zip(sines.zip(cosines)) {
            let (c, sn) = (T::tw(c), T::tw(sn));
            let (x0, y0) = T::bf_tw::<INV, false>(*a0, *b0, c, sn, s);
            let (x1, y1) = T::bf_tw::<INV, true>(*a1, *b1, c, sn, s);
            m = m
                .max(x0.absmax())
                .max(y0.absmax())
                .max(x1.absmax())
                .max(y1.absmax());
            *a0 = x0;
            *b0 = y0;
            *a1 = x1;
            *b1 = y1;
        }
    }
    m
}

/// Unnormalised in-place FFT of a power-of-two length `1..=4096` (checked by
/// the callers). Returns `(exponent, largest output component)`.
fn fft_core<T: Arith, const INV: bool>(buf: &mut [T]) -> (i32, u32) {
    let n = buf.len();
    bit_reverse(buf);
    let mut m = absmax_of(buf);
    let mut exp = 0i32;
    let mut h = 1usize;
    while h < n {
        let g = if h <= 2 { G_TWO } else { G_R2 };
        let (k, s, _) = prepare(buf, m, g);
        exp += s as i32 - k as i32;
        m = if h == 1 {
            stage_first(buf, s)
        } else {
            stage::<T, INV>(buf, h, s)
        };
        h <<= 1;
    }
    (exp, m)
}

fn check_len(n: usize) -> Result<(), FftError> {
    if n.is_power_of_two() && (MIN_LEN..=MAX_LEN).contains(&n) {
        Ok(())
    } else {
        Err(FftError::UnsupportedLength { len: n })
    }
}

fn fft_generic<T: Arith>(buf: &mut [T], dir: Direction) -> Result<i32, FftError> {
    let n = buf.len();
    check_len(n)?;
    Ok(match dir {
        Direction::Forward => fft_core::<T, false>(buf).0,
        Direction::Inverse => fft_core::<T, true>(buf).0 - n.trailing_zeros() as i32,
    })
}

// ---------------------------------------------------------------------------
// Real transforms
// ---------------------------------------------------------------------------

/// Twiddles `exp(-2 pi i k / n)` for `k = 1, 2, ..`, as `(cos, sin)` raw Q31.
fn real_twiddles(n: usize) -> impl Iterator<Item = (i32, i32)> {
    let step = (CIRCLE / n).max(1);
    let sines = QUARTER_SIN_Q31.iter().step_by(step).skip(1);
    let cosines = QUARTER_SIN_Q31.iter().rev().step_by(step).skip(1);
    cosines.zip(sines).map(|(&c, &s)| (c, s))
}

fn rfft_generic<T: Arith>(input: &[T::Real], output: &mut [T]) -> Result<i32, FftError> {
    let n = input.len();
    check_len(n)?;
    let half = n / 2;
    if output.len() != half + 1 {
        return Err(FftError::BufferLength {
            expected: half + 1,
            found: output.len(),
        });
    }
    let (body, _) = output.split_at_mut(half);
    for (z, pair) in body.iter_mut().zip(input.chunks_exact(2)) {
        if let [re, im] = pair {
            *z = T::pack(*re, *im);
        }
    }
    let (e, m) = fft_core::<T, false>(body);
    let (k, s, _) = prepare(body, m, G_R2);
    split_forward(output, n, s);
    Ok(e + s as i32 - k as i32)
}

/// `buf` holds `Z[0..half]` (and one spare slot); writes `X[0..=half]`,
/// each rounded from `2 X / 2^(s+1)`.
fn split_forward<T: Arith>(buf: &mut [T], n: usize, s: u32) {
    let Some((first, rest)) = buf.split_first_mut() else {
        return;
    };
    let Some((last, mid)) = rest.split_last_mut() else {
        return;
    };
    let (x0, xm) = T::split_fwd_dc(*first, s);
    *first = x0;
    *last = xm;
    // mid = bins 1..half; pairs (k, half - k) for k < half/2, then the middle.
    let len = mid.len();
    let (left, right) = mid.split_at_mut(len / 2);
    let Some((center, right)) = right.split_first_mut() else {
        return;
    };
    *center = T::conj_shift(*center, s);
    for ((zk, zmk), (c, sn)) in left
        .iter_mut()
        .zip(right.iter_mut().rev())
        .zip(real_twiddles(n))
    {
        let (a, b) = T::split_fwd(*zk, *zmk, T::tw(c), T::tw(sn), s);
        *zk = a;
        *zmk = b;
    }
}

/// `buf` holds `X[0..=half]`; writes `Z[0..half]`, each rounded from
/// `2 Z / 2^(s+1)`.
fn split_inverse<T: Arith>(buf: &mut [T], n: usize, s: u32) {
    let Some((first, rest)) = buf.split_first_mut() else {
        return;
    };
    let Some((last, mid)) = rest.split_last_mut() else {
        return;
    };
    *first = T::split_inv_dc(*first, *last, s);
    let len = mid.len();
    let (left, right) = mid.split_at_mut(len / 2);
    let Some((center, right)) = right.split_first_mut() else {
        return;
    };
    *center = T::conj_shift(*center, s);
    for ((xk, xmk), (c, sn)) in left
        .iter_mut()
        .zip(right.iter_mut().rev())
        .zip(real_twiddles(n))
    {
        let (a, b) = T::split_inv(*xk, *xmk, T::tw(c), T::tw(sn), s);
        *xk = a;
        *xmk = b;
    }
}

fn irfft_generic<T: Arith>(spectrum: &mut [T], output: &mut [T::Real]) -> Result<i32, FftError> {
    let n = output.len();
    check_len(n)?;
    let half = n / 2;
    if spectrum.len() != half + 1 {
        return Err(FftError::BufferLength {
            expected: half + 1,
            found: spectrum.len(),
        });
    }
    if let Some(v) = spectrum.first_mut() {
        *v = v.real_part();
    }
    if let Some(v) = spectrum.last_mut() {
        *v = v.real_part();
    }
    let m = absmax_of(spectrum);
    let (k, s, _) = prepare(spectrum, m, G_R2);
    split_inverse(spectrum, n, s);
    let (body, _) = spectrum.split_at_mut(half);
    let (e, _) = fft_core::<T, true>(body);
    for (z, pair) in body.iter().zip(output.chunks_exact_mut(2)) {
        if let [re, im] = pair {
            (*re, *im) = z.unpack();
        }
    }
    // z = IDFT_half(Z) / half, Z = stored * 2^(s - k).
    Ok(e - half.trailing_zeros() as i32 + s as i32 - k as i32)
}

// ---------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------

/// In-place complex FFT of Q1.31 data, `buf.len()` a power of two in
/// `2..=4096`. Returns the block exponent `e`: the transform (see
/// [`Direction`]) of the input equals the output times `2^e`.
pub fn fft_q31(buf: &mut [CQ31], dir: Direction) -> Result<i32, FftError> {
    fft_generic(buf, dir)
}

/// In-place complex FFT of Q1.15 data, `buf.len()` a power of two in
/// `2..=4096`. Returns the block exponent `e`: the transform (see
/// [`Direction`]) of the input equals the output times `2^e`.
pub fn fft_q15(buf: &mut [CQ15], dir: Direction) -> Result<i32, FftError> {
    fft_generic(buf, dir)
}

/// Forward FFT of `N = input.len()` real Q1.31 samples (`N` a power of two
/// in `2..=4096`) into `output`, which must hold exactly `N/2 + 1` bins
/// (`0..=N/2`). Returns the block exponent: `X[k] = output[k] * 2^e`.
pub fn rfft_q31(input: &[Q31], output: &mut [CQ31]) -> Result<i32, FftError> {
    rfft_generic(input, output)
}

/// Forward FFT of `N = input.len()` real Q1.15 samples (`N` a power of two
/// in `2..=4096`) into `output`, which must hold exactly `N/2 + 1` bins
/// (`0..=N/2`). Returns the block exponent: `X[k] = output[k] * 2^e`.
pub fn rfft_q15(input: &[Q15], output: &mut [CQ15]) -> Result<i32, FftError> {
    rfft_generic(input, output)
}

/// Inverse FFT (with the `1/N`) of a Hermitian spectrum given by its bins
/// `0..=N/2` in `spectrum` into `N = output.len()` real Q1.31 samples (`N` a
/// power of two in `2..=4096`, `spectrum.len() == N/2 + 1`). `spectrum` is
/// used as scratch and overwritten. Returns the block exponent:
/// `x[n] = output[n] * 2^e`.
pub fn irfft_q31(spectrum: &mut [CQ31], output: &mut [Q31]) -> Result<i32, FftError> {
    irfft_generic(spectrum, output)
}

/// Inverse FFT (with the `1/N`) of a Hermitian spectrum given by its bins
/// `0..=N/2` in `spectrum` into `N = output.len()` real Q1.15 samples (`N` a
/// power of two in `2..=4096`, `spectrum.len() == N/2 + 1`). `spectrum` is
/// used as scratch and overwritten. Returns the block exponent:
/// `x[n] = output[n] * 2^e`.
pub fn irfft_q15(spectrum: &mut [CQ15], output: &mut [Q15]) -> Result<i32, FftError> {
    irfft_generic(spectrum, output)
}
