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
//! Iterative decimation in time on a bit-reversed buffer, radix-4: every
//! pass fuses two radix-2 stages, so a 4^p-point transform takes `p` passes;
//! when `log2 N` is odd, one radix-2 pass with `w = 1` comes first. A radix-4
//! butterfly on the elements `j, j+h, j+2h, j+3h` of a group of `4h` (the
//! binary bit-reversed order, so the second and third operands are the ones
//! swapped relative to digit reversal) is, with `w = exp(∓2 pi i j / 4h)`:
//!
//! ```text
//! s0 = a + w^2 b   s1 = a - w^2 b   s2 = w c + w^3 d   s3 = w c - w^3 d
//! y[j] = s0 + s2   y[j+h] = s1 ∓ i s3   y[j+2h] = s0 - s2   y[j+3h] = s1 ± i s3
//! ```
//!
//! (upper signs forward). The butterflies with `j = 0` (all twiddles 1) use
//! no multiply and are exact. Twiddles come from one quarter-wave Q31 table
//! ([`super::tables`]) by symmetry, for every size. The real transforms run
//! the `N/2`-point complex FFT on even/odd samples packed as `re/im` and split
//! (or, for the inverse, pre-combine) the half spectrum with the `N`-point
//! twiddles: `2 X[k] = A - i w^k B` with `A = Z[k] + conj Z[N/2-k]`,
//! `B = Z[k] - conj Z[N/2-k]`, and `2 Z[k] = A' + i conj(w^k) B'` for the
//! inverse (`A'`, `B'` likewise from `X`).
//!
//! # Scaling (block floating point)
//!
//! Before every pass (and before the real-FFT split/merge pass) the largest
//! component magnitude `M` of the block is known exactly (it is tracked while
//! the previous pass writes its outputs). A pass can grow a component by at
//! most a factor `G`: `G = 2` for the radix-2 pass, `G = 4` for a radix-4
//! pass whose twiddles are all 1 (the first one), `G = 1 + 3 sqrt 2 = 5.243`
//! for the other radix-4 passes and `G = 2` for the split/merge pass of the
//! real transforms (its twiddles lie in the first quadrant, so e.g.
//! `Re 2 X[k] = a (1 - sin) + c (1 + sin) + (b + d) cos <= 2 M (1 + cos)`).
//! From `M` and `G` the pass picks:
//!
//! * when even `2 * G * M` fits, a left shift of the whole block by as many
//!   bits `k` as keep `G * M` in range (exact; this is what keeps a faint
//!   input at full precision: the input block is normalised up before the
//!   first pass, and any later block that lost headroom is normalised again);
//! * otherwise the smallest right shift `s` (0..=3, applied inside the pass,
//!   with rounding) with which `G * M / 2^s` cannot overflow.
//!
//! The bound `G * M` is computed with `G` rounded up in 16.16 fixed point
//! plus a margin of 4 LSB, which covers the twiddles' rounding (a quantised
//! twiddle can be longer than 1 by `0.71 * 2^-15` in Q15), so the shift
//! choice provably prevents overflow for every input. The exponent
//! accumulates `s - k` per pass. Every result is saturated on the way out
//! anyway, so nothing could ever wrap around.
//!
//! # Rounding
//!
//! * Q31: products are `i32 x i32 -> i64`; the two products of a complex
//!   multiply are summed exactly in `i64` and kept with 28 fractional bits
//!   below the output LSB (a truncation of `2^-28` LSB), the adds of the
//!   butterfly are exact in `i64`, and each output is rounded once, to
//!   nearest (ties up), by the shift `28 + s`, then saturated to `i32`.
//! * Q15: the same with `i16 x i16 -> i32` products, 12 fractional bits and
//!   `i32` adds; twiddles are the Q31 table entries rounded to Q15.
//! * Split/merge pass of the real transforms: each product is truncated to
//!   28 (Q31) or 12 (Q15) fractional bits before summing (its operands have
//!   one extra integer bit), then one rounding shift as above.
//! * Passes without multiplies (`w = 1`) round only when `s > 0`.
//!
//! So each pass adds one rounding (at most half an LSB) per output component,
//! plus a twiddle quantisation of `2^-32` (Q31) or `2^-16` (Q15) relative;
//! see the module tests for the measured end-to-end errors.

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
/// Real split/merge pass. With `Z[k] = a + ib`, `Z[N/2-k] = c + id` and the
/// first-quadrant twiddle `cos - i sin` (`k <= N/4`), every output component
/// is a sum like `(a (1 - sin) + c (1 + sin) + (b + d) cos) / 2`, so it is at
/// most `M (1 + cos) <= 2 M` (likewise for the merge of the inverse).
const G_SPLIT: u64 = 2 << 16;
/// Radix-4 butterfly with unit twiddles.
const G_FOUR: u64 = 4 << 16;
/// Radix-4 butterfly: `1 + 3 sqrt(2)` = 5.2426407.. -> 343582.6 / 65536.
const G_R4: u64 = 343_583;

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
    type Tw: Copy + core::ops::Neg<Output = Self::Tw>;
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
    /// `(a + b, a - b) / 2^s` (radix-2 butterfly with `w = 1`).
    fn bf_unit(a: Self, b: Self, s: u32) -> (Self, Self);
    /// Radix-4 butterfly with all twiddles 1: `(s0 + s2, s1 ∓ i s3, s0 - s2,
    /// s1 ± i s3) / 2^s` with `s0 = a + b`, `s1 = a - b`, `s2 = c + d`,
    /// `s3 = c - d` (upper signs forward).
    fn r4_unit<const INV: bool>(q: [Self; 4], s: u32) -> [Self; 4];
    /// Radix-4 butterfly: as [`Arith::r4_unit`] with `b`, `c`, `d` first
    /// multiplied by the twiddles `wb`, `wc`, `wd` (each `(cos, sin)`, used as
    /// `cos ∓ i sin`).
    fn r4<const INV: bool>(
        q: [Self; 4],
        wb: (Self::Tw, Self::Tw),
        wc: (Self::Tw, Self::Tw),
        wd: (Self::Tw, Self::Tw),
        s: u32,
    ) -> [Self; 4];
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

/// The adds of a radix-4 butterfly on already twiddled operands `a, b, c, d`
/// (as `(re, im)` pairs in any integer type): returns outputs 0..4 in the
/// order `j, j + h, j + 2h, j + 3h`.
#[inline(always)]
fn r4_combine<const INV: bool, T>(a: (T, T), b: (T, T), c: (T, T), d: (T, T)) -> [(T, T); 4]
where
    T: Copy + core::ops::Add<Output = T> + core::ops::Sub<Output = T>,
{
    let s0 = (a.0 + b.0, a.1 + b.1);
    let s1 = (a.0 - b.0, a.1 - b.1);
    let s2 = (c.0 + d.0, c.1 + d.1);
    let s3 = (c.0 - d.0, c.1 - d.1);
    // forward: y1 = s1 - i s3, y3 = s1 + i s3; inverse the other way round.
    let (y1, y3) = if INV {
        ((s1.0 - s3.1, s1.1 + s3.0), (s1.0 + s3.1, s1.1 - s3.0))
    } else {
        ((s1.0 + s3.1, s1.1 - s3.0), (s1.0 - s3.1, s1.1 + s3.0))
    };
    [
        (s0.0 + s2.0, s0.1 + s2.1),
        y1,
        (s0.0 - s2.0, s0.1 - s2.1),
        y3,
    ]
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

/// Fractional bits kept below the LSB in the Q31 radix-4 butterflies.
const F31: u32 = 28;
/// Fractional bits kept below the LSB in the Q31 split/merge pass.
const FS31: u32 = 28;
/// Fractional bits kept below the LSB in the Q15 radix-4 butterflies.
const F15: u32 = 12;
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
    fn bf_unit(a: Self, b: Self, s: u32) -> (Self, Self) {
        let (ar, ai, br, bi) = (a.re as i64, a.im as i64, b.re as i64, b.im as i64);
        // 2v rounded by s + 1 == v rounded by s (and exactly v for s == 0).
        let sh = s + 1;
        (
            CQ31 {
                re: rnd31((ar + br) << 1, sh),
                im: rnd31((ai + bi) << 1, sh),
            },
            CQ31 {
                re: rnd31((ar - br) << 1, sh),
                im: rnd31((ai - bi) << 1, sh),
            },
        )
    }
    #[inline(always)]
    fn r4_unit<const INV: bool>(q: [Self; 4], s: u32) -> [Self; 4] {
        let w = |v: CQ31| ((v.re as i64) << 1, (v.im as i64) << 1);
        let y = r4_combine::<INV, i64>(w(q[0]), w(q[1]), w(q[2]), w(q[3]));
        y.map(|(r, i)| CQ31 {
            re: rnd31(r, s + 1),
            im: rnd31(i, s + 1),
        })
    }
    #[inline(always)]
    fn r4<const INV: bool>(
        q: [Self; 4],
        wb: (i32, i32),
        wc: (i32, i32),
        wd: (i32, i32),
        s: u32,
    ) -> [Self; 4] {
        // |components| <= 2^31, |cos|, |sin| < 2^31: each product < 2^62 and
        // the sum of two < 2^63 - exact in i64; kept to F31 fractional bits.
        #[inline(always)]
        fn mul<const INV: bool>(b: CQ31, w: (i32, i32)) -> (i64, i64) {
            let (br, bi, c, sn) = (b.re as i64, b.im as i64, w.0 as i64, w.1 as i64);
            let (pr, pi) = if INV {
                (br * c - bi * sn, bi * c + br * sn)
            } else {
                (br * c + bi * sn, bi * c - br * sn)
            };
            (pr >> (31 - F31), pi >> (31 - F31))
        }
        let a = ((q[0].re as i64) << F31, (q[0].im as i64) << F31);
        // |a| <= 2^59, each twiddled term <= 2^60: every output < 2^62.
        let y = r4_combine::<INV, i64>(
            a,
            mul::<INV>(q[1], wb),
            mul::<INV>(q[2], wc),
            mul::<INV>(q[3], wd),
        );
        y.map(|(r, i)| CQ31 {
            re: rnd31(r, F31 + s),
            im: rnd31(i, F31 + s),
        })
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
    fn bf_unit(a: Self, b: Self, s: u32) -> (Self, Self) {
        let (ar, ai, br, bi) = (a.re as i32, a.im as i32, b.re as i32, b.im as i32);
        let sh = s + 1;
        (
            CQ15 {
                re: rnd15((ar + br) << 1, sh),
                im: rnd15((ai + bi) << 1, sh),
            },
            CQ15 {
                re: rnd15((ar - br) << 1, sh),
                im: rnd15((ai - bi) << 1, sh),
            },
        )
    }
    #[inline(always)]
    fn r4_unit<const INV: bool>(q: [Self; 4], s: u32) -> [Self; 4] {
        let w = |v: CQ15| ((v.re as i32) << 1, (v.im as i32) << 1);
        let y = r4_combine::<INV, i32>(w(q[0]), w(q[1]), w(q[2]), w(q[3]));
        y.map(|(r, i)| CQ15 {
            re: rnd15(r, s + 1),
            im: rnd15(i, s + 1),
        })
    }
    #[inline(always)]
    fn r4<const INV: bool>(
        q: [Self; 4],
        wb: (i16, i16),
        wc: (i16, i16),
        wd: (i16, i16),
        s: u32,
    ) -> [Self; 4] {
        // |components| <= 2^15, |cos|, |sin| <= 2^15 - 1: the sum of two
        // products is below 2^31 - 2^16 - exact in i32; kept to F15 bits.
        #[inline(always)]
        fn mul<const INV: bool>(b: CQ15, w: (i16, i16)) -> (i32, i32) {
            let (br, bi, c, sn) = (b.re as i32, b.im as i32, w.0 as i32, w.1 as i32);
            let (pr, pi) = if INV {
                (br * c - bi * sn, bi * c + br * sn)
            } else {
                (br * c + bi * sn, bi * c - br * sn)
            };
            (pr >> (15 - F15), pi >> (15 - F15))
        }
        let a = ((q[0].re as i32) << F15, (q[0].im as i32) << F15);
        // |a| <= 2^27, each twiddled term <= 2^28: every output < 2^30.
        let y = r4_combine::<INV, i32>(
            a,
            mul::<INV>(q[1], wb),
            mul::<INV>(q[2], wc),
            mul::<INV>(q[3], wd),
        );
        y.map(|(r, i)| CQ15 {
            re: rnd15(r, F15 + s),
            im: rnd15(i, F15 + s),
        })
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

/// Upper bound of the largest component a pass with growth `g` (16.16,
/// rounded up) can produce from a block whose largest component is `m`.
/// The 4-LSB margin covers the twiddle rounding: three Q15 twiddles up to
/// `0.71 * 2^-15` longer than 1 on operands of `sqrt 2 * 2^15` add < 3.1 LSB.
#[inline]
fn need(m: u64, g: u64) -> u64 {
    ((m * g + 0xFFFF) >> 16) + 4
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

/// `(cos, sin)` of `2 pi idx / 4096` for any `idx` (taken mod 4096), from
/// the quarter-wave table. Magnitudes are converted to the format first and
/// the signs applied after, so a Q15 twiddle never reaches `-32768`.
#[inline(always)]
fn cos_sin<T: Arith>(idx: usize) -> (T::Tw, T::Tw) {
    let r = idx & (QUARTER - 1);
    let sn = T::tw(QUARTER_SIN_Q31[r]);
    let c = T::tw(QUARTER_SIN_Q31[QUARTER - r]);
    match (idx / QUARTER) & 3 {
        0 => (c, sn),
        1 => (-sn, c),
        2 => (-c, -sn),
        _ => (sn, -c),
    }
}

/// Radix-2 stage with half-span 1 (`w = 1` only), used first when
/// `log2 N` is odd.
fn stage_first<T: Arith>(buf: &mut [T], s: u32) -> u32 {
    let mut m = 0u32;
    for pair in buf.chunks_exact_mut(2) {
        if let [a, b] = pair {
            let (x, y) = T::bf_unit(*a, *b, s);
            m = m.max(x.absmax()).max(y.absmax());
            *a = x;
            *b = y;
        }
    }
    m
}

/// One radix-4 pass: groups of `4h`, butterflies on elements
/// `j, j + h, j + 2h, j + 3h` (the bit-reversed order of two fused radix-2
/// stages), twiddles `w^2j, w^j, w^3j` for operands 1, 2, 3 with
/// `w = exp(∓2 pi i / 4h)`. Returns the largest output component.
fn stage_r4<T: Arith, const INV: bool>(buf: &mut [T], h: usize, s: u32) -> u32 {
    // Table steps per unit of j: 4096 / (4h).
    let step = QUARTER / h;
    let mut m = 0u32;
    for grp in buf.chunks_exact_mut(4 * h) {
        let (q0, rest) = grp.split_at_mut(h);
        let (q1, rest) = rest.split_at_mut(h);
        let (q2, q3) = rest.split_at_mut(h);
        let mut it = q0
            .iter_mut()
            .zip(q1.iter_mut())
            .zip(q2.iter_mut().zip(q3.iter_mut()));
        if let Some(((a, b), (c, d))) = it.next() {
            let y = T::r4_unit::<INV>([*a, *b, *c, *d], s);
            for v in &y {
                m = m.max(v.absmax());
            }
            [*a, *b, *c, *d] = y;
        }
        let mut i1 = 0;
        for ((a, b), (c, d)) in it {
            i1 += step;
            let y = T::r4::<INV>(
                [*a, *b, *c, *d],
                cos_sin::<T>(2 * i1),
                cos_sin::<T>(i1),
                cos_sin::<T>(3 * i1),
                s,
            );
            for v in &y {
                m = m.max(v.absmax());
            }
            [*a, *b, *c, *d] = y;
        }
    }
    m
}

/// Growth bound of the radix-4 pass with quarter-span `h`: only the first
/// pass (`h == 1`) has unit twiddles alone.
fn r4_growth(h: usize) -> u64 {
    if h == 1 {
        G_FOUR
    } else {
        G_R4
    }
}

/// Unnormalised in-place FFT of a power-of-two length `1..=4096` (checked by
/// the callers). Returns `(exponent, largest output component)`.
fn fft_core<T: Arith, const INV: bool>(buf: &mut [T]) -> (i32, u32) {
    let n = buf.len();
    bit_reverse(buf);
    let mut m = absmax_of(buf);
    let mut exp = 0i32;
    let mut h = 1usize;
    if n.trailing_zeros() % 2 == 1 {
        let (k, s, _) = prepare(buf, m, G_TWO);
        exp += s as i32 - k as i32;
        m = stage_first(buf, s);
        h = 2;
    }
    while h < n {
        let (k, s, _) = prepare(buf, m, r4_growth(h));
        exp += s as i32 - k as i32;
        m = stage_r4::<T, INV>(buf, h, s);
        h <<= 2;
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
    Ok(rfft_packed_core(output, n))
}

/// The r2c transform of `n` reals already packed as `buf[m] = x[2m] + i x[2m+1]`
/// (`buf.len() == n/2 + 1`, checked by the callers).
fn rfft_packed_core<T: Arith>(buf: &mut [T], n: usize) -> i32 {
    let (body, _) = buf.split_at_mut(n / 2);
    let (e, m) = fft_core::<T, false>(body);
    let (k, s, _) = prepare(body, m, G_SPLIT);
    split_forward(buf, n, s);
    e + s as i32 - k as i32
}

/// Checks the buffer of a packed real transform: `n/2 + 1` elements, `n` a
/// supported length. Returns `n`.
fn packed_len<T>(buf: &[T]) -> Result<usize, FftError> {
    let n = buf.len().saturating_sub(1).saturating_mul(2);
    check_len(n).map_err(|_| FftError::UnsupportedLength { len: n })?;
    Ok(n)
}

fn rfft_packed_generic<T: Arith>(buf: &mut [T]) -> Result<i32, FftError> {
    let n = packed_len(buf)?;
    Ok(rfft_packed_core(buf, n))
}

fn irfft_packed_generic<T: Arith>(buf: &mut [T]) -> Result<i32, FftError> {
    let n = packed_len(buf)?;
    Ok(irfft_packed_core(buf, n))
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
    let e = irfft_packed_core(spectrum, n);
    let (body, _) = spectrum.split_at_mut(half);
    for (z, pair) in body.iter().zip(output.chunks_exact_mut(2)) {
        if let [re, im] = pair {
            (*re, *im) = z.unpack();
        }
    }
    Ok(e)
}

/// The c2r transform of the bins `buf[0..=n/2]`, leaving the `n` reals packed
/// as `buf[m] = x[2m] + i x[2m+1]` (`buf.len() == n/2 + 1`, checked by the
/// callers).
fn irfft_packed_core<T: Arith>(buf: &mut [T], n: usize) -> i32 {
    let half = n / 2;
    if let Some(v) = buf.first_mut() {
        *v = v.real_part();
    }
    if let Some(v) = buf.last_mut() {
        *v = v.real_part();
    }
    let m = absmax_of(buf);
    let (k, s, _) = prepare(buf, m, G_SPLIT);
    split_inverse(buf, n, s);
    let (body, _) = buf.split_at_mut(half);
    let (e, _) = fft_core::<T, true>(body);
    // z = IDFT_half(Z) / half, Z = stored * 2^(s - k).
    e - half.trailing_zeros() as i32 + s as i32 - k as i32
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

/// [`rfft_q31`] on reals already packed in place: `buf` holds `N/2 + 1`
/// elements, the first `N/2` of which are `x[2m] + i x[2m+1]` (the last is
/// spare); on return it holds the bins `0..=N/2`. Saves the copy when the
/// caller assembles the input itself (as the renderer's prepare stage does).
pub fn rfft_packed_q31(buf: &mut [CQ31]) -> Result<i32, FftError> {
    rfft_packed_generic(buf)
}

/// [`rfft_q15`] on reals already packed in place (see [`rfft_packed_q31`]).
pub fn rfft_packed_q15(buf: &mut [CQ15]) -> Result<i32, FftError> {
    rfft_packed_generic(buf)
}

/// [`irfft_q31`] leaving its output packed in place: `buf` holds the bins
/// `0..=N/2` (`N/2 + 1` elements); on return `buf[m] = x[2m] + i x[2m+1]` for
/// `m < N/2` and the last element is scratch.
pub fn irfft_packed_q31(buf: &mut [CQ31]) -> Result<i32, FftError> {
    irfft_packed_generic(buf)
}

/// [`irfft_q15`] leaving its output packed in place (see [`irfft_packed_q31`]).
pub fn irfft_packed_q15(buf: &mut [CQ15]) -> Result<i32, FftError> {
    irfft_packed_generic(buf)
}

#[cfg(test)]
mod tests {
    //! Pass-level worst cases: operands aligned with their twiddles so that
    //! an output reaches the growth bound. An underestimated bound shows up
    //! here as saturation (a mismatch with the exact value), even though
    //! random data would never reach it.
    extern crate std;
    use super::*;
    use std::vec::Vec;

    /// Raw twiddle `(cos, sin)` of table index `idx` as f64 codes.
    fn tw_f64<T: Arith>(idx: usize) -> (f64, f64)
    where
        T::Tw: Into<i32>,
    {
        let (c, s) = cos_sin::<T>(idx);
        (c.into() as f64, s.into() as f64)
    }

    fn sign(v: f64) -> i64 {
        if v < 0.0 {
            -1
        } else {
            1
        }
    }

    /// Radix-4 pass of span 4h on one group built so that output 0 of the
    /// butterfly `j` has the largest possible real part, with the growth
    /// bound the transform uses for that pass. Returns (exact, got * 2^s).
    fn worst_r4<T: Arith>(
        h: usize,
        j: usize,
        m: i64,
        mk: impl Fn(i64, i64) -> T,
        re: impl Fn(&T) -> i64,
        one: f64,
    ) -> (f64, f64)
    where
        T::Tw: Into<i32>,
    {
        let mut buf: Vec<T> = (0..4 * h).map(|_| mk(0, 0)).collect();
        let step = QUARTER / h;
        let i1 = j * step;
        // Forward twiddle applied to operand p: w_p = cos - i sin, so
        // Re(w_p q) = cos q.re + sin q.im: pick q's signs to match.
        let mut exact = m as f64;
        buf[j] = mk(m, m);
        for (p, idx) in [(1usize, 2 * i1), (2, i1), (3, 3 * i1)] {
            // j = 0 is the exact unit butterfly.
            let (c, s) = if j == 0 { (one, 0.0) } else { tw_f64::<T>(idx) };
            let q = (m * sign(c), m * sign(s));
            buf[j + p * h] = mk(q.0, q.1);
            exact += (c * q.0 as f64 + s * q.1 as f64) / one;
        }
        let mx = absmax_of(&buf);
        let (k, s, _) = prepare(&mut buf, mx, r4_growth(h));
        assert_eq!(k, 0);
        stage_r4::<T, false>(&mut buf, h, s);
        (exact, re(&buf[j]) as f64 * 2f64.powi(s as i32))
    }

    #[test]
    fn radix4_worst_case_alignment_does_not_saturate() {
        for h in [1usize, 2, 4, 16, 64, 256, 1024] {
            for j in [0, 1, h / 4, h / 3, h / 2, h - 1] {
                if j >= h {
                    continue;
                }
                // Full scale, just below (the shift choice is tight there),
                // and 90% / 80% of it.
                for frac in [1.0, 0.0, 0.9, 0.8] {
                    let m31 = if frac == 0.0 {
                        i32::MAX as i64 - 2
                    } else {
                        (i32::MAX as f64 * frac) as i64
                    };
                    let (want, got) = worst_r4::<CQ31>(
                        h,
                        j,
                        m31,
                        |a, b| CQ31::new(a as i32, b as i32),
                        |v| v.re as i64,
                        2f64.powi(31),
                    );
                    assert!((want - got).abs() <= 8.0, "Q31 h={h} j={j}: {want} {got}");
                    let m15 = if frac == 0.0 {
                        i16::MAX as i64 - 2
                    } else {
                        (i16::MAX as f64 * frac) as i64
                    };
                    let (want, got) = worst_r4::<CQ15>(
                        h,
                        j,
                        m15,
                        |a, b| CQ15::new(a as i16, b as i16),
                        |v| v.re as i64,
                        2f64.powi(15),
                    );
                    assert!((want - got).abs() <= 8.0, "Q15 h={h} j={j}: {want} {got}");
                }
            }
        }
    }

    #[test]
    fn split_worst_case_alignment_does_not_saturate() {
        // 2 Re X[1] = a (1 - sin) + c (1 + sin) + (b + d) cos with all four
        // at +M: close to 4 M, the growth bound of the split pass. Several M
        // so that both "shift" and "no shift" decisions are exercised.
        for n in [16usize, 256, 4096] {
            let half = n / 2;
            let th = 2.0 * core::f64::consts::PI / n as f64;
            for frac in [1.0, 0.9, 0.75, 0.6] {
                let mut buf = std::vec![CQ31::ZERO; half + 1];
                let mx = (i32::MAX as f64 * frac) as i32;
                buf[1] = CQ31::new(mx, mx);
                buf[half - 1] = CQ31::new(mx, mx);
                let (k, s, _) = prepare(&mut buf[..half], mx as u32, G_SPLIT);
                assert_eq!(k, 0);
                split_forward(&mut buf, n, s);
                let m = mx as f64;
                let want = (m * (1.0 - th.sin()) + m * (1.0 + th.sin()) + 2.0 * m * th.cos()) / 2.0;
                let got = buf[1].re as f64 * 2f64.powi(s as i32);
                assert!(
                    (want - got).abs() <= 4.0 + want * 1e-9,
                    "n={n}: {want} {got}"
                );
                // The c2r merge: 2 Re Z[1] = a (1 - sin) + c (1 + sin)
                // - (b + d) cos, largest with X[1] = X[N/2 - 1] = q - i q.
                let mut spec = std::vec![CQ15::ZERO; half + 1];
                let q = (i16::MAX as f64 * frac) as i16;
                spec[1] = CQ15::new(q, -q);
                spec[half - 1] = CQ15::new(q, -q);
                let (k, s, _) = prepare(&mut spec, q as u32, G_SPLIT);
                assert_eq!(k, 0);
                split_inverse(&mut spec, n, s);
                let got = spec[1].re as f64 * 2f64.powi(s as i32);
                let want = q as f64 * (1.0 + th.cos());
                assert!((got - want).abs() <= 4.0, "n={n}: {want} {got}");
            }
        }
    }
}
