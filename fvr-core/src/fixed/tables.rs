//! The one twiddle table: a quarter wave of sine in Q1.31.
//!
//! `QUARTER_SIN_Q31[k] = round(sin(2*pi*k / 4096) * 2^31)` for
//! `k = 0..=1024` (the entry for `k = 1024`, exactly 1.0, saturates to
//! `i32::MAX`). Every twiddle of every power-of-two size up to 4096 is one
//! of these entries (stride `4096 / N`), with cosines read backwards:
//! `cos(2*pi*k/4096) = QUARTER_SIN_Q31[1024 - k]`. The Q15 transforms derive
//! their twiddles from the same entries with one rounding shift
//! ([`q15_from_q31`]), so both formats share 4100 bytes of flash.
//!
//! The table is computed at compile time by an integer-only `const fn`
//! (a Taylor series in 2.62 fixed point held in `i128`); there is no float
//! and no libm anywhere, neither at build time nor at run time. A unit test
//! checks every entry against `f64::sin`.

/// Number of table steps in a quarter circle.
pub const QUARTER: usize = 1024;

/// Number of table steps in the full circle: the largest supported FFT size.
pub const CIRCLE: usize = 4 * QUARTER;

/// Flash used by the twiddle table, in bytes.
pub const TABLE_BYTES: usize = core::mem::size_of::<[i32; QUARTER + 1]>();

/// `sin(2*pi*k/4096)` in Q1.31 for `k = 0..=1024` (see the module docs).
pub static QUARTER_SIN_Q31: [i32; QUARTER + 1] = quarter_sine_q31();

/// `round(pi * 2^62)`.
const PI_Q62: i128 = 14_488_038_916_154_245_685;

/// `sin(pi * k / 2048)` rounded to Q1.31, saturated, for `0 <= k <= 1024`.
const fn sin_q31(k: usize) -> i32 {
    // x = pi * k / 2048 in Q2.62 (x <= pi/2 < 2, x^2 < 2.47: all products of
    // two such values stay below 2^126).
    let x = PI_Q62 * (k as i128) / 2048;
    let x2 = (x * x) >> 62;
    // sin x = x - x^3/3! + x^5/5! - ...; each term is the previous one times
    // -x^2 / ((2n)(2n+1)). The terms shrink monotonically for x <= pi/2, and
    // the truncation of ~20 terms at 2^-62 is far below the 2^-31 rounding.
    let mut term = x;
    let mut sum = x;
    let mut n: i128 = 1;
    while term != 0 && n < 40 {
        term = -((term * x2) >> 62) / ((2 * n) * (2 * n + 1));
        sum += term;
        n += 1;
    }
    let v = (sum + (1i128 << 30)) >> 31;
    if v > i32::MAX as i128 {
        i32::MAX
    } else {
        v as i32
    }
}

const fn quarter_sine_q31() -> [i32; QUARTER + 1] {
    let mut t = [0i32; QUARTER + 1];
    let mut k = 0;
    while k <= QUARTER {
        t[k] = sin_q31(k);
        k += 1;
    }
    t
}

/// A non-negative Q1.31 table entry rounded to Q1.15 (`round(v / 2^16)`,
/// saturated at `i16::MAX`).
#[inline(always)]
pub const fn q15_from_q31(v: i32) -> i16 {
    // floor((floor(v / 2^15) + 1) / 2) == floor((v + 2^15) / 2^16), with no
    // overflow for v near i32::MAX.
    let r = ((v >> 15) + 1) >> 1;
    if r > i16::MAX as i32 {
        i16::MAX
    } else {
        r as i16
    }
}

/// `(cos, sin)` of the angle `2 pi phase / 2^32` in Q1.31 (each saturated to
/// `i32::MAX` at exactly 1), for any `phase` (a fraction of a turn in Q0.32).
///
/// Integer only: the quarter-wave table gives the nearest multiple `a` of
/// `2 pi / 4096` below the angle, and the remainder `b < 2 pi / 4096` is
/// rotated in with `cos b = 1 - b^2/2 + b^4/24`, `sin b = b - b^3/6` in Q2.62
/// (truncation below `2^-40`). Every result is within `2^-31` of the exact
/// value (the tests check all table steps and random phases against `f64`).
/// This is what the renderer's fixed-point paths build their phase tables
/// with: no float and no libm.
pub fn cis_q31(phase: u32) -> (i32, i32) {
    let idx = (phase >> 20) as usize;
    let r = (phase & 0xF_FFFF) as i128;
    let q = idx & (QUARTER - 1);
    // The stored 1.0 is saturated to 2^31 - 1; the rotation uses the exact 2^31.
    let c0 = if q == 0 {
        1i128 << 31
    } else {
        QUARTER_SIN_Q31[QUARTER - q] as i128
    };
    let s0 = QUARTER_SIN_Q31[q] as i128;
    let (c, s) = match (idx / QUARTER) & 3 {
        0 => (c0, s0),
        1 => (-s0, c0),
        2 => (-c0, -s0),
        _ => (s0, -c0),
    };
    let sat = |v: i128| v.clamp(i32::MIN as i128, i32::MAX as i128) as i32;
    if r == 0 {
        return (sat(c), sat(s));
    }
    // b = 2 pi r / 2^32 in Q2.62.
    let b = (PI_Q62 * r) >> 31;
    let b2 = (b * b) >> 62;
    let one = 1i128 << 62;
    let cb = one - b2 / 2 + ((b2 * b2) >> 62) / 24;
    let sb = b - ((b2 * b) >> 62) / 6;
    // Q1.31 x Q2.62 -> Q3.93, rounded to Q1.31.
    let round = |v: i128| sat((v + (1i128 << 61)) >> 62);
    (round(c * cb - s * sb), round(s * cb + c * sb))
}
