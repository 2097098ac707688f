//! Q-format fixed-point scalars and complex pairs.
//!
//! | type   | storage          | value                         | range            |
//! |--------|------------------|-------------------------------|------------------|
//! | `Q15`  | `i16`            | `raw / 2^15`                  | `[-1, 1 - 2^-15]` |
//! | `Q31`  | `i32`            | `raw / 2^31`                  | `[-1, 1 - 2^-31]` |
//! | `CQ15` | `{re, im: i16}`  | `(re + i*im) / 2^15`          | each part as Q15 |
//! | `CQ31` | `{re, im: i32}`  | `(re + i*im) / 2^31`          | each part as Q31 |
//!
//! The FFTs in [`super::fft`] return a *block exponent* `e` next to the
//! buffer they wrote: every element then stands for `raw * 2^e / 2^15`
//! (Q15) or `raw * 2^e / 2^31` (Q31). [`Q31::to_f32_exp`] and friends apply
//! such an exponent on the way out; [`Q31::shift_sat`] applies it in integer
//! arithmetic.
//!
//! The `f32` conversions exist for the boundary of the system only (loading
//! data, displaying results). They round to nearest (ties away from zero) and
//! saturate: values at or beyond ±1 map to the extreme codes and NaN maps to
//! zero. Nothing in the FFT itself uses floating point.

/// Q1.15 scalar: value = `self.0 / 2^15`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(transparent)]
pub struct Q15(pub i16);

/// Q1.31 scalar: value = `self.0 / 2^31`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(transparent)]
pub struct Q31(pub i32);

/// Complex Q1.15: value = `(re + i*im) / 2^15`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(C)]
pub struct CQ15 {
    /// Real part, Q1.15 raw code.
    pub re: i16,
    /// Imaginary part, Q1.15 raw code.
    pub im: i16,
}

/// Complex Q1.31: value = `(re + i*im) / 2^31`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(C)]
pub struct CQ31 {
    /// Real part, Q1.31 raw code.
    pub re: i32,
    /// Imaginary part, Q1.31 raw code.
    pub im: i32,
}

/// `x * 2^e` for any `e`, in steps that stay within the normal `f32`
/// exponent range (so a representable result is never flushed early).
/// Built from bit patterns: no libm.
fn ldexp_f32(mut x: f32, mut e: i32) -> f32 {
    // 2^126 and 2^-126 are both normal f32 values.
    let big = f32::from_bits((127 + 126) << 23);
    let small = f32::from_bits(1 << 23);
    while e > 126 {
        x *= big;
        e -= 126;
        if x.is_infinite() || x == 0.0 {
            return x;
        }
    }
    while e < -126 {
        x *= small;
        e += 126;
        if x == 0.0 {
            return x;
        }
    }
    // Here -126 <= e <= 126, so the biased exponent is in 1..=253.
    x * f32::from_bits(((e + 127) as u32) << 23)
}

/// Round to nearest, ties away from zero, saturating to `i32`; NaN -> 0.
fn round_sat_i32(v: f32) -> i32 {
    if v.is_nan() {
        return 0;
    }
    // `as` truncates toward zero and saturates.
    let t = v as i32;
    // For |v| < 2^24 the difference is exact; beyond that `v` is integral
    // (or the cast saturated, and the saturating add/sub keeps it there).
    let frac = v - t as f32;
    if frac >= 0.5 {
        t.saturating_add(1)
    } else if frac <= -0.5 {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// Rounding, saturating arithmetic shift of an `i64` by `exp` bits
/// (left when positive).
fn shift_i64(v: i64, exp: i32) -> i64 {
    if exp >= 0 {
        let e = exp.unsigned_abs().min(63);
        // Saturate instead of shifting bits out.
        if v == 0 {
            0
        } else if v.unsigned_abs().leading_zeros() <= e {
            if v < 0 {
                i64::MIN
            } else {
                i64::MAX
            }
        } else {
            v << e
        }
    } else {
        let e = exp.unsigned_abs();
        if e >= 63 {
            0
        } else {
            // (v + 2^(e-1)) >> e without overflow: v is an i32 or i16 here.
            (v + (1i64 << (e - 1))) >> e
        }
    }
}

impl Q15 {
    /// Number of fractional bits.
    pub const FRAC_BITS: u32 = 15;
    /// Largest code, `1 - 2^-15`.
    pub const MAX: Self = Q15(i16::MAX);
    /// Smallest code, `-1`.
    pub const MIN: Self = Q15(i16::MIN);
    /// Zero.
    pub const ZERO: Self = Q15(0);

    /// Saturating conversion from `f32` (round to nearest; NaN -> 0).
    pub fn from_f32(x: f32) -> Self {
        let v = round_sat_i32(x * 32768.0);
        Q15(v.clamp(i16::MIN as i32, i16::MAX as i32) as i16)
    }

    /// Value as `f32` (exact).
    pub fn to_f32(self) -> f32 {
        self.0 as f32 * (1.0 / 32768.0)
    }

    /// Value times `2^exp` as `f32`: use with the block exponent of an FFT.
    pub fn to_f32_exp(self, exp: i32) -> f32 {
        ldexp_f32(self.0 as f32, exp.saturating_sub(15))
    }

    /// `self * 2^exp` in Q15, rounding (ties up) when `exp < 0` and
    /// saturating when the result does not fit.
    pub fn shift_sat(self, exp: i32) -> Self {
        let v = shift_i64(self.0 as i64, exp);
        Q15(v.clamp(i16::MIN as i64, i16::MAX as i64) as i16)
    }
}

impl Q31 {
    /// Number of fractional bits.
    pub const FRAC_BITS: u32 = 31;
    /// Largest code, `1 - 2^-31`.
    pub const MAX: Self = Q31(i32::MAX);
    /// Smallest code, `-1`.
    pub const MIN: Self = Q31(i32::MIN);
    /// Zero.
    pub const ZERO: Self = Q31(0);

    /// Saturating conversion from `f32` (round to nearest; NaN -> 0).
    pub fn from_f32(x: f32) -> Self {
        // Multiplying by a power of two is exact (or overflows to ±inf,
        // which the cast saturates).
        Q31(round_sat_i32(x * 2_147_483_648.0))
    }

    /// Value as `f32` (rounded to the 24-bit `f32` mantissa).
    pub fn to_f32(self) -> f32 {
        self.0 as f32 * (1.0 / 2_147_483_648.0)
    }

    /// Value times `2^exp` as `f32`: use with the block exponent of an FFT.
    pub fn to_f32_exp(self, exp: i32) -> f32 {
        ldexp_f32(self.0 as f32, exp.saturating_sub(31))
    }

    /// `self * 2^exp` in Q31, rounding (ties up) when `exp < 0` and
    /// saturating when the result does not fit.
    pub fn shift_sat(self, exp: i32) -> Self {
        let v = shift_i64(self.0 as i64, exp);
        Q31(v.clamp(i32::MIN as i64, i32::MAX as i64) as i32)
    }
}

impl CQ15 {
    /// Zero.
    pub const ZERO: Self = CQ15 { re: 0, im: 0 };

    /// From raw codes.
    pub const fn new(re: i16, im: i16) -> Self {
        CQ15 { re, im }
    }

    /// Saturating conversion from a pair of `f32`.
    pub fn from_f32(re: f32, im: f32) -> Self {
        CQ15 {
            re: Q15::from_f32(re).0,
            im: Q15::from_f32(im).0,
        }
    }

    /// `(re, im)` as `f32`.
    pub fn to_f32(self) -> (f32, f32) {
        (Q15(self.re).to_f32(), Q15(self.im).to_f32())
    }

    /// `(re, im) * 2^exp` as `f32`: use with the block exponent of an FFT.
    pub fn to_f32_exp(self, exp: i32) -> (f32, f32) {
        (Q15(self.re).to_f32_exp(exp), Q15(self.im).to_f32_exp(exp))
    }

    /// Both parts times `2^exp`, rounded and saturated (see [`Q15::shift_sat`]).
    pub fn shift_sat(self, exp: i32) -> Self {
        CQ15 {
            re: Q15(self.re).shift_sat(exp).0,
            im: Q15(self.im).shift_sat(exp).0,
        }
    }
}

impl CQ31 {
    /// Zero.
    pub const ZERO: Self = CQ31 { re: 0, im: 0 };

    /// From raw codes.
    pub const fn new(re: i32, im: i32) -> Self {
        CQ31 { re, im }
    }

    /// Saturating conversion from a pair of `f32`.
    pub fn from_f32(re: f32, im: f32) -> Self {
        CQ31 {
            re: Q31::from_f32(re).0,
            im: Q31::from_f32(im).0,
        }
    }

    /// `(re, im)` as `f32`.
    pub fn to_f32(self) -> (f32, f32) {
        (Q31(self.re).to_f32(), Q31(self.im).to_f32())
    }

    /// `(re, im) * 2^exp` as `f32`: use with the block exponent of an FFT.
    pub fn to_f32_exp(self, exp: i32) -> (f32, f32) {
        (Q31(self.re).to_f32_exp(exp), Q31(self.im).to_f32_exp(exp))
    }

    /// Both parts times `2^exp`, rounded and saturated (see [`Q31::shift_sat`]).
    pub fn shift_sat(self, exp: i32) -> Self {
        CQ31 {
            re: Q31(self.re).shift_sat(exp).0,
            im: Q31(self.im).shift_sat(exp).0,
        }
    }
}
