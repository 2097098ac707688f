//! Interpolation weights in Q format for the fixed-point slice: per-axis tables made at view
//! setup from the plan's f32 polynomial tables, evaluated per point in integers.
//!
//! A [`FixedAxis`] holds, per tap, the weight as a Chebyshev series in `v = 2u - 1` (the offset
//! in Q1.31, `v = u - 2^31` from the Q0.32 offset), converted in f64 from the plan's f32
//! monomial table, with integer coefficients scaled by `2^hs` so that every intermediate of
//! Clenshaw's recurrence stays below 2^31 (its `b_k` are bounded by `sum_j (j-k+1) |a_j|`).
//! Each step is one `i32 x i32 -> i64` product rounded back by 30 bits, plus a coefficient;
//! unlike Horner's scheme on the monomials (whose coefficients reach hundreds in the
//! high-degree tables of short axes) the recurrence keeps ~29 bits relative to the weights.
//!
//! The result is scaled once more to the weight format so that a rigorous bound of
//! `sum_t |w_t(u)|` over every offset (per tap `sum_k |a_k|`, plus the rounding) is at most
//! 2^30 ([`W31`], [`CW31`], [`CW15`]: `i32` codes) or 2^14 ([`W15`]: `i16` codes). With every
//! spectrum component below full scale that bound makes each slice accumulation overflow-free:
//!
//! - Q31: `|line| <= sqrt 2 2^31 * 2^30 < 2^62` in `i64`, rounded to `i32` (`<= 2^31 / sqrt 2`)
//!   before each of the y and z levels;
//! - Q15 plain: `|line| <= sqrt 2 2^15 * 2^14 < 2^30` in `i32`; `|plane| < 2^44`,
//!   `|point| < 2^58` in `i64`;
//! - exponential cue ([`CW31`], [`CW15`], `i32` weights): the x line exact in `i64`
//!   (`< 2^62`, resp. `< 2^46`), the y and z levels exact in `i128` (`< 2^123`): the cue's
//!   weights cancel strongly, and rounding the levels to 32 bits (as the plain Q31 path does)
//!   was measured to add 40% to the Q31 error at `R N = 8`. Only `w^2 + w` of the `w^3`
//!   products per point are `i128`.
//!
//! A Q15 spectrum's (jy, jx) lines sit at their own exponents
//! ([`crate::Spectrum::line_shift`]): its slice sums each line along z first (the innermost
//! level, `line` above) and shifts that sum down to the spectrum's exponent, rounded, before
//! the next level ([`crate::slice::Weight::mac_line_shifted`]). A rounding right shift never
//! grows a magnitude, so the bounds above hold unchanged (every axis's weights obey the same
//! L1 bound, whichever level they sit at).
//!
//! A weight code `w` stands for `w * 2^exponent` ([`FixedAxis::exponent`]).

use super::table::{KernelTable, MAX_DEGREE, MAX_WIDTH};
use super::view::ComplexTable;
use crate::error::Error;
use crate::fixed::{CQ15, CQ31};
use crate::sample::{bit_len, scale_i64, shift_round};
use crate::slice::{AxisKernel, Weight};

/// A Q31 real weight.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct W31(pub i32);
/// A Q31 complex weight.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CW31 {
    /// Real part.
    pub re: i32,
    /// Imaginary part.
    pub im: i32,
}
/// A Q15 real weight.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct W15(pub i16);
/// The complex weight of the Q15 path (the exponential cue): `i32` codes like [`CW31`]. The
/// cue's weights reproduce `exp(-R V_d x_d)` across the volume and cancel strongly; 16 bits
/// would double the Q15 error at `R N = 8` (measured), so they keep 31 bits and multiply the
/// `i16` spectrum into `i64`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CW15 {
    /// Real part.
    pub re: i32,
    /// Imaginary part.
    pub im: i32,
}

/// A complex `i64` accumulator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Acc64 {
    /// Real part.
    pub re: i64,
    /// Imaginary part.
    pub im: i64,
}

/// A complex `i128` accumulator: the y and z levels of the exponential cue, whose weights
/// cancel strongly, keep every bit of their products (no rounding between the levels).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Acc128 {
    /// Real part.
    pub re: i128,
    /// Imaginary part.
    pub im: i128,
}

/// An accumulator as `(re, im)` in `i64`, times `2^-shift` (rounded): what a slice row is
/// stashed as before its exponent is chosen.
pub trait WideAcc: Copy {
    /// Right shift that brings every value of the accumulator's bound into `i64`.
    const STASH_SHIFT: u32;
    /// `(re, im) * 2^-STASH_SHIFT`, rounded.
    fn stash(&self) -> (i64, i64);
}

impl WideAcc for Acc64 {
    const STASH_SHIFT: u32 = 0;
    #[inline(always)]
    fn stash(&self) -> (i64, i64) {
        (self.re, self.im)
    }
}

#[inline(always)]
fn round128(v: i128, s: u32) -> i64 {
    let r = (v + (1i128 << (s - 1))) >> s;
    r.clamp(i64::MIN as i128, i64::MAX as i128) as i64
}

impl WideAcc for Acc128 {
    /// Complex-cue points are below 2^123 (see the module docs).
    const STASH_SHIFT: u32 = 61;
    #[inline(always)]
    fn stash(&self) -> (i64, i64) {
        (round128(self.re, 61), round128(self.im, 61))
    }
}

/// A complex `i32` accumulator (the Q15 x line).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Acc32 {
    /// Real part.
    pub re: i32,
    /// Imaginary part.
    pub im: i32,
}

/// What the fixed-point weights share: their format and how a table scales them.
pub trait FixedWeight: Copy + Default {
    /// Complex weights (the exponential cue) or real ones.
    const COMPLEX: bool;
    /// The bound of `sum_t |w_t|` in codes.
    const L1_TARGET: u64;
    /// Rounding shifts the accumulation applies between the line and the point (Q31: two
    /// levels of 31 bits; Q15: none).
    const LEVEL_SHIFT: i32;
    /// From parts (saturating; the imaginary part is ignored for real weights).
    fn from_parts(re: i64, im: i64) -> Self;
}

#[inline(always)]
fn sat32(v: i64) -> i64 {
    v.clamp(i32::MIN as i64, i32::MAX as i64)
}

/// `round(v / 2^31)` saturated to the i32 range.
#[inline(always)]
fn r31(v: i64) -> i64 {
    sat32(shift_round(v, 31))
}

impl FixedWeight for W31 {
    const COMPLEX: bool = false;
    const L1_TARGET: u64 = 1 << 30;
    const LEVEL_SHIFT: i32 = 62;
    fn from_parts(re: i64, _: i64) -> Self {
        W31(sat32(re) as i32)
    }
}

impl FixedWeight for CW31 {
    const COMPLEX: bool = true;
    const L1_TARGET: u64 = 1 << 30;
    /// No rounding between the levels (i128); the stash drops 61 bits.
    const LEVEL_SHIFT: i32 = 61;
    fn from_parts(re: i64, im: i64) -> Self {
        CW31 {
            re: sat32(re) as i32,
            im: sat32(im) as i32,
        }
    }
}

impl FixedWeight for W15 {
    const COMPLEX: bool = false;
    const L1_TARGET: u64 = 1 << 14;
    const LEVEL_SHIFT: i32 = 0;
    fn from_parts(re: i64, _: i64) -> Self {
        W15(re.clamp(i16::MIN as i64, i16::MAX as i64) as i16)
    }
}

impl FixedWeight for CW15 {
    const COMPLEX: bool = true;
    const L1_TARGET: u64 = 1 << 30;
    /// No rounding between the levels (i128); the stash drops 61 bits.
    const LEVEL_SHIFT: i32 = 61;
    fn from_parts(re: i64, im: i64) -> Self {
        CW15 {
            re: sat32(re) as i32,
            im: sat32(im) as i32,
        }
    }
}

impl Weight<CQ31> for W31 {
    type Line = Acc64;
    type Acc = Acc64;
    fn nothing() -> Self {
        W31(0)
    }
    fn line_zero() -> Acc64 {
        Acc64::default()
    }
    fn zero() -> Acc64 {
        Acc64::default()
    }
    #[inline(always)]
    fn mac_sample(line: &mut Acc64, w: Self, g: CQ31) {
        let w = w.0 as i64;
        line.re += w * g.re as i64;
        line.im += w * g.im as i64;
    }
    #[inline(always)]
    fn mac_line(acc: &mut Acc64, w: Self, line: &Acc64) {
        let w = w.0 as i64;
        acc.re += w * r31(line.re);
        acc.im += w * r31(line.im);
    }
    #[inline(always)]
    fn mac_inner(acc: &mut Acc64, w: Self, a: &Acc64) {
        <W31 as Weight<CQ31>>::mac_line(acc, w, a)
    }
    fn add(a: &Acc64, b: &Acc64) -> Acc64 {
        Acc64 {
            re: a.re + b.re,
            im: a.im + b.im,
        }
    }
    fn conj(self) -> Self {
        self
    }
    fn conj_acc(a: &Acc64) -> Acc64 {
        Acc64 {
            re: a.re,
            im: -a.im,
        }
    }
    fn neg(self) -> Self {
        W31(self.0.saturating_neg())
    }
    fn neg_acc(a: &Acc64) -> Acc64 {
        Acc64 {
            re: -a.re,
            im: -a.im,
        }
    }
}

impl Weight<CQ31> for CW31 {
    type Line = Acc64;
    type Acc = Acc128;
    fn nothing() -> Self {
        CW31::default()
    }
    fn line_zero() -> Acc64 {
        Acc64::default()
    }
    fn zero() -> Acc128 {
        Acc128::default()
    }
    #[inline(always)]
    fn mac_sample(line: &mut Acc64, w: Self, g: CQ31) {
        let (wr, wi, gr, gi) = (w.re as i64, w.im as i64, g.re as i64, g.im as i64);
        line.re += wr * gr - wi * gi;
        line.im += wr * gi + wi * gr;
    }
    #[inline(always)]
    fn mac_line(acc: &mut Acc128, w: Self, line: &Acc64) {
        let (wr, wi) = (w.re as i128, w.im as i128);
        let (lr, li) = (line.re as i128, line.im as i128);
        acc.re += wr * lr - wi * li;
        acc.im += wr * li + wi * lr;
    }
    #[inline(always)]
    fn mac_inner(acc: &mut Acc128, w: Self, a: &Acc128) {
        let (wr, wi) = (w.re as i128, w.im as i128);
        acc.re += wr * a.re - wi * a.im;
        acc.im += wr * a.im + wi * a.re;
    }
    fn add(a: &Acc128, b: &Acc128) -> Acc128 {
        Acc128 {
            re: a.re + b.re,
            im: a.im + b.im,
        }
    }
    fn conj(self) -> Self {
        CW31 {
            re: self.re,
            im: self.im.saturating_neg(),
        }
    }
    fn conj_acc(a: &Acc128) -> Acc128 {
        Acc128 {
            re: a.re,
            im: -a.im,
        }
    }
    fn neg(self) -> Self {
        CW31 {
            re: self.re.saturating_neg(),
            im: self.im.saturating_neg(),
        }
    }
    fn neg_acc(a: &Acc128) -> Acc128 {
        Acc128 {
            re: -a.re,
            im: -a.im,
        }
    }
}

impl Weight<CQ15> for W15 {
    type Line = Acc32;
    type Acc = Acc64;
    fn nothing() -> Self {
        W15(0)
    }
    fn line_zero() -> Acc32 {
        Acc32::default()
    }
    fn zero() -> Acc64 {
        Acc64::default()
    }
    #[inline(always)]
    fn mac_sample(line: &mut Acc32, w: Self, g: CQ15) {
        let w = w.0 as i32;
        line.re += w * g.re as i32;
        line.im += w * g.im as i32;
    }
    #[inline(always)]
    fn mac_line(acc: &mut Acc64, w: Self, line: &Acc32) {
        let w = w.0 as i64;
        acc.re += w * line.re as i64;
        acc.im += w * line.im as i64;
    }
    #[inline(always)]
    fn mac_line_shifted(acc: &mut Acc64, w: Self, line: &Acc32, shift: u32) {
        let w = w.0 as i64;
        acc.re += w * shift_round(line.re as i64, shift);
        acc.im += w * shift_round(line.im as i64, shift);
    }
    #[inline(always)]
    fn mac_inner(acc: &mut Acc64, w: Self, a: &Acc64) {
        let w = w.0 as i64;
        acc.re += w * a.re;
        acc.im += w * a.im;
    }
    fn add(a: &Acc64, b: &Acc64) -> Acc64 {
        Acc64 {
            re: a.re + b.re,
            im: a.im + b.im,
        }
    }
    fn conj(self) -> Self {
        self
    }
    fn conj_acc(a: &Acc64) -> Acc64 {
        Acc64 {
            re: a.re,
            im: -a.im,
        }
    }
    fn neg(self) -> Self {
        W15(self.0.saturating_neg())
    }
    fn neg_acc(a: &Acc64) -> Acc64 {
        Acc64 {
            re: -a.re,
            im: -a.im,
        }
    }
}

impl Weight<CQ15> for CW15 {
    type Line = Acc64;
    type Acc = Acc128;
    fn nothing() -> Self {
        CW15::default()
    }
    fn line_zero() -> Acc64 {
        Acc64::default()
    }
    fn zero() -> Acc128 {
        Acc128::default()
    }
    #[inline(always)]
    fn mac_sample(line: &mut Acc64, w: Self, g: CQ15) {
        let (wr, wi, gr, gi) = (w.re as i64, w.im as i64, g.re as i64, g.im as i64);
        line.re += wr * gr - wi * gi;
        line.im += wr * gi + wi * gr;
    }

    #[inline(always)]
    fn mac_line(acc: &mut Acc128, w: Self, line: &Acc64) {
        let (wr, wi) = (w.re as i128, w.im as i128);
        let (lr, li) = (line.re as i128, line.im as i128);
        acc.re += wr * lr - wi * li;
        acc.im += wr * li + wi * lr;
    }
    #[inline(always)]
    fn mac_line_shifted(acc: &mut Acc128, w: Self, line: &Acc64, shift: u32) {
        let shifted = Acc64 {
            re: shift_round(line.re, shift),
            im: shift_round(line.im, shift),
        };
        <CW15 as Weight<CQ15>>::mac_line(acc, w, &shifted)
    }
    #[inline(always)]
    fn mac_inner(acc: &mut Acc128, w: Self, a: &Acc128) {
        let (wr, wi) = (w.re as i128, w.im as i128);
        acc.re += wr * a.re - wi * a.im;
        acc.im += wr * a.im + wi * a.re;
    }
    fn add(a: &Acc128, b: &Acc128) -> Acc128 {
        Acc128 {
            re: a.re + b.re,
            im: a.im + b.im,
        }
    }
    fn conj(self) -> Self {
        CW15 {
            re: self.re,
            im: self.im.saturating_neg(),
        }
    }
    fn conj_acc(a: &Acc128) -> Acc128 {
        Acc128 {
            re: a.re,
            im: -a.im,
        }
    }
    fn neg(self) -> Self {
        CW15 {
            re: self.re.saturating_neg(),
            im: self.im.saturating_neg(),
        }
    }
    fn neg_acc(a: &Acc128) -> Acc128 {
        Acc128 {
            re: -a.re,
            im: -a.im,
        }
    }
}

/// The Chebyshev coefficients `a_k` of the polynomial `sum_p c(p) v^p`, from
/// `v^p = 2^(1-p) sum_j binom(p, j) T_(p-2j)` (half for `T_0`), in f64.
fn to_chebyshev(degree: usize, c: impl Fn(usize) -> f64) -> [f64; MAX_DEGREE + 1] {
    let mut a = [0.0f64; MAX_DEGREE + 1];
    for p in 0..=degree {
        let cp = c(p);
        if cp == 0.0 {
            continue;
        }
        let scale = libm::ldexp(cp, 1 - p as i32);
        let mut binom = 1.0f64;
        for j in 0..=p / 2 {
            let k = p - 2 * j;
            a[k] += if k == 0 { 0.5 } else { 1.0 } * scale * binom;
            binom = binom * (p - j) as f64 / (j + 1) as f64;
        }
    }
    a
}

/// A Chebyshev series `sum_k c_k T_k(v)` in f64 (the weights before quantization).
fn clenshaw(c: &[(f64, f64)], v: f64) -> (f64, f64) {
    let (mut b1, mut b2) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
    for k in (1..c.len()).rev() {
        let b0 = (
            c[k].0 + 2.0 * v * b1.0 - b2.0,
            c[k].1 + 2.0 * v * b1.1 - b2.1,
        );
        b2 = b1;
        b1 = b0;
    }
    (c[0].0 + v * b1.0 - b2.0, c[0].1 + v * b1.1 - b2.1)
}

/// One axis's weights in Q format (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedAxis<W> {
    width: usize,
    degree: usize,
    /// `coeffs[k][t]`: `(re, im)` of the Chebyshev coefficient `a_k` of tap `t`, times `2^hs`.
    coeffs: [[(i32, i32); MAX_WIDTH]; MAX_DEGREE + 1],
    /// Weight code = recurrence value `* 2^out_shift`.
    out_shift: i32,
    exponent: i32,
    l1: u64,
    /// `max_u sqrt(sum_t |w_t(u)|^2)` as a value (sampled): how the weights carry white noise.
    l2: f64,
    /// The worst relative error of the weight codes (see [`FixedAxis::quantization`]).
    quantization: f64,
    /// Its rms over the offsets (see [`FixedAxis::quantization_rms`]).
    quantization_rms: f64,
    _w: core::marker::PhantomData<W>,
}

impl<W: FixedWeight> FixedAxis<W> {
    /// The table of a real f32 kernel table (plain views).
    pub fn real(table: &KernelTable) -> Result<FixedAxis<W>, Error> {
        Self::build(table.width(), table.degree(), |p, t| {
            (table.coeffs()[p][t] as f64, 0.0)
        })
    }

    /// The table of a complex f32 kernel table (the exponential cue); `W` must be complex.
    pub fn complex(table: &ComplexTable) -> Result<FixedAxis<W>, Error> {
        if !W::COMPLEX {
            return Err(Error::InvalidKernel);
        }
        Self::build(table.width(), table.degree(), |p, t| {
            let c = table.coefficient(p, t);
            (c.re as f64, c.im as f64)
        })
    }

    #[inline(never)]
    fn build(
        width: usize,
        degree: usize,
        coef: impl Fn(usize, usize) -> (f64, f64),
    ) -> Result<FixedAxis<W>, Error> {
        if width == 0 || width > MAX_WIDTH || degree > MAX_DEGREE {
            return Err(Error::InvalidKernel);
        }
        // Each tap's polynomial in Chebyshev form (f64, from the f32 monomials), one tap at a
        // time (twice: for the bound, then for the codes) to keep the frame small.
        let cheb = |t: usize| -> [(f64, f64); MAX_DEGREE + 1] {
            let re = to_chebyshev(degree, |p| coef(p, t).0);
            let im = to_chebyshev(degree, |p| coef(p, t).1);
            core::array::from_fn(|k| (re[k], if W::COMPLEX { im[k] } else { 0.0 }))
        };
        // Clenshaw's b_k = sum_j U_(j-k)(v) a_j, |U_n| <= n + 1: the bound of every
        // intermediate, which the coefficient scale 2^hs keeps below 2^31 - 2^12 (room for the
        // coefficients' and the steps' rounding; `b v` stays inside i64 regardless).
        let mut bound = 0.0f64;
        for t in 0..width {
            for p in 0..=degree {
                let (r, i) = coef(p, t);
                if !(r.is_finite() && i.is_finite()) {
                    return Err(Error::InvalidKernel);
                }
            }
            let c = cheb(t);
            for part in 0..2 {
                let a = |j: usize| libm::fabs(if part == 0 { c[j].0 } else { c[j].1 });
                for k in 0..=degree {
                    let b: f64 = (k..=degree).map(|j| (j - k + 1) as f64 * a(j)).sum();
                    bound = bound.max(b);
                }
            }
        }
        let mut axis = FixedAxis {
            width,
            degree,
            coeffs: [[(0, 0); MAX_WIDTH]; MAX_DEGREE + 1],
            out_shift: 0,
            exponent: 0,
            l1: 0,
            l2: 0.0,
            quantization: 0.0,
            quantization_rms: 0.0,
            _w: core::marker::PhantomData,
        };
        if bound == 0.0 {
            return Ok(axis);
        }
        let (_, e) = libm::frexp(((1u64 << 31) - (1 << 12)) as f64 / bound);
        let hs = e - 1;
        let scale = libm::ldexp(1.0, hs);
        for t in 0..width {
            let c = cheb(t);
            for k in 0..=degree {
                let (r, i) = c[k];
                axis.coeffs[k][t] = (libm::round(r * scale) as i32, libm::round(i * scale) as i32);
            }
        }
        // A rigorous bound of sum_t max_u |h_t(u)| in table codes: |p(v)| <= sum_k |a_k| on
        // [-1, 1] (tight for smooth weights), plus the recurrence's rounding (half an LSB per
        // step, carried by U_(k-1) with |U_(k-1)| <= k: below (degree + 1)^2 in all).
        let mut l1h = 0u64;
        for t in 0..width {
            let (mut re, mut im) = (0.0f64, 0.0f64);
            for k in 0..=degree {
                re += libm::fabs(axis.coeffs[k][t].0 as f64);
                im += libm::fabs(axis.coeffs[k][t].1 as f64);
            }
            let peak = libm::sqrt(re * re + im * im);
            l1h += libm::ceil(peak) as u64 + ((degree + 1) * (degree + 1)) as u64 + 2;
        }
        // Weight codes: out_shift with l1h * 2^out_shift <= target.
        let out_shift = bit_len(W::L1_TARGET) - 1 - bit_len(l1h);
        let l1 = if out_shift >= 0 {
            l1h << out_shift
        } else {
            (l1h >> (-out_shift)) + 1
        } + width as u64;
        axis.out_shift = out_shift;
        axis.exponent = -(hs + out_shift);
        axis.l1 = l1;
        // The noise gain, and the quantization of the weights themselves: the codes against
        // the f64 series they round, per offset both coherently (the error of the weights' sum
        // against the sum: a smooth spectrum, and every point of an axis-aligned view shares
        // its offsets) and as white noise (L2 norms over the taps); the worst offset.
        const OFFSETS: usize = 65;
        // Per offset: sum of errors (re, im), sum of weights (re, im), L2^2 of each.
        let mut acc = [[0.0f64; 6]; OFFSETS];
        for t in 0..width {
            let c = cheb(t);
            for (i, a) in acc.iter_mut().enumerate() {
                let u = (((i as u64) << 32) / (OFFSETS as u64 - 1)).min(u32::MAX as u64) as u32;
                let v = u as f64 / 2_147_483_648.0 - 1.0;
                let (r, im) = axis.value(t, u);
                let (er, ei) = clenshaw(&c[..=degree], v);
                let (dr, di) = (r - er, im - ei);
                a[0] += dr;
                a[1] += di;
                a[2] += er;
                a[3] += ei;
                a[4] += dr * dr + di * di;
                a[5] += er * er + ei * ei;
            }
        }
        let (mut l2, mut worst, mut mean_sq) = (0.0f64, 0.0f64, 0.0f64);
        for a in &acc {
            let mut here = 0.0f64;
            let sq: f64 = a[4] + a[5];
            l2 = l2.max(sq + 2.0 * libm::sqrt(a[4] * a[5]));
            let sum = a[2] * a[2] + a[3] * a[3];
            if sum > 0.0 {
                here = here.max(libm::sqrt((a[0] * a[0] + a[1] * a[1]) / sum));
            }
            if a[5] > 0.0 {
                here = here.max(libm::sqrt(a[4] / a[5]));
            }
            worst = worst.max(here);
            mean_sq += here * here / OFFSETS as f64;
        }
        axis.l2 = libm::sqrt(l2);
        axis.quantization = worst;
        axis.quantization_rms = libm::sqrt(mean_sq);
        Ok(axis)
    }

    /// Tap `t` at offset `u` (Q0.32) by Clenshaw's recurrence in `v = 2u - 1` (Q1.31):
    /// `b_k = a_k + 2 v b_(k+1) - b_(k+2)`, `p = a_0 + v b_1 - b_2`; `(re, im)` in table codes.
    /// Every product is `i32 x i32 -> i64`, rounded back by 31 (or 30: the doubling) bits.
    #[inline(always)]
    fn horner(&self, t: usize, u: u32) -> (i64, i64) {
        let v = u as i64 - (1i64 << 31);
        let part = |get: &dyn Fn(usize) -> i64| -> i64 {
            let (mut b1, mut b2) = (0i64, 0i64);
            for k in (1..=self.degree).rev() {
                let b0 = get(k) + shift_round(b1 * v, 30) - b2;
                b2 = b1;
                b1 = b0;
            }
            get(0) + shift_round(b1 * v, 31) - b2
        };
        let re = part(&|k| self.coeffs[k][t].0 as i64);
        let im = if W::COMPLEX {
            part(&|k| self.coeffs[k][t].1 as i64)
        } else {
            0
        };
        (re, im)
    }

    /// Taps per axis.
    pub fn width(&self) -> usize {
        self.width
    }

    /// A weight code `w` stands for `w * 2^exponent`.
    pub fn exponent(&self) -> i32 {
        self.exponent
    }

    /// A rigorous bound of `sum_t |w_t(u)|` over every offset, in weight codes.
    pub fn l1(&self) -> u64 {
        self.l1
    }

    /// `max_u sqrt(sum_t |w_t(u)|^2)` in value units (sampled at 65 offsets): the gain of the
    /// weights on white noise, which the renderer's roundoff estimate uses.
    pub fn l2(&self) -> f64 {
        self.l2
    }

    /// The worst relative error the weights' quantization adds to an interpolated value, over
    /// 65 offsets: `|sum_t (w_code - w)| / |sum_t w|` (a smooth spectrum) or `|w_code - w|_2 /
    /// |w|_2` over the taps (a white one), `w` the f64 weights the codes round. Below 1e-8 for
    /// the 31-bit weights; ~2e-4 for [`W15`]'s 15 bits, where it rivals the spectrum's
    /// rounding.
    pub fn quantization(&self) -> f64 {
        self.quantization
    }

    /// [`FixedAxis::quantization`] as the rms over the offsets instead of the worst: what an
    /// axis whose offsets sweep the whole cell across the slice (an oblique view) adds, the
    /// errors of the points' different offsets averaging in the image's L2 norm.
    pub fn quantization_rms(&self) -> f64 {
        self.quantization_rms
    }

    /// The weight of tap `t` at offset `u` (Q0.32) as f64 (for tests and reports).
    pub fn value(&self, t: usize, u: u32) -> (f64, f64) {
        if t >= self.width {
            return (0.0, 0.0);
        }
        let (r, i) = self.horner(t, u);
        let f = libm::ldexp(1.0, self.exponent);
        (
            scale_i64(r, self.out_shift) as f64 * f,
            scale_i64(i, self.out_shift) as f64 * f,
        )
    }
}

impl<W: FixedWeight> AxisKernel for FixedAxis<W> {
    type W = W;
    type Offset = u32;
    fn width(&self) -> usize {
        self.width
    }
    #[inline]
    fn weights(&self, u: u32, out: &mut [W; MAX_WIDTH]) {
        for (t, o) in out.iter_mut().enumerate().take(self.width) {
            let (r, i) = self.horner(t, u);
            *o = W::from_parts(scale_i64(r, self.out_shift), scale_i64(i, self.out_shift));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::{KernelFamily, KernelShape};

    #[test]
    fn weights_match_the_f32_table() {
        let shape = KernelShape {
            family: KernelFamily::ExpSemicircle,
            width: 7,
            beta: 2.3 * 7.0,
        };
        let (table, _) = KernelTable::fit_to(&shape, 1e-8).unwrap();
        let q31 = FixedAxis::<W31>::real(&table).unwrap();
        let q15 = FixedAxis::<W15>::real(&table).unwrap();
        let mut worst = [0.0f64; 2];
        let mut peak = 0.0f64;
        for i in 0..1000u64 {
            let u = ((i * 4_294_967_291) % (1 << 32)) as u32;
            let uf = u as f64 / 4_294_967_296.0;
            let mut w31 = [W31(0); MAX_WIDTH];
            let mut w15 = [W15(0); MAX_WIDTH];
            q31.weights(u, &mut w31);
            q15.weights(u, &mut w15);
            let (mut s31, mut s15) = (0u64, 0u64);
            for t in 0..7 {
                let want = table.value(t, uf);
                peak = peak.max(want.abs());
                let g31 = w31[t].0 as f64 * libm::ldexp(1.0, q31.exponent());
                let g15 = w15[t].0 as f64 * libm::ldexp(1.0, q15.exponent());
                worst[0] = worst[0].max((g31 - want).abs());
                worst[1] = worst[1].max((g15 - want).abs());
                s31 += w31[t].0.unsigned_abs() as u64;
                s15 += w15[t].0.unsigned_abs() as u64;
            }
            assert!(s31 <= q31.l1() && q31.l1() <= 1 << 30);
            assert!(s15 <= q15.l1() && q15.l1() <= (1 << 14) + 16);
        }
        assert!(worst[0] < 1e-7 * peak, "{worst:?}");
        assert!(worst[1] < 3e-4 * peak, "{worst:?}");
    }
}
