//! The background's box term of a fixed-point image, in integer arithmetic.
//!
//! Each pixel gets `c * integral_{t0}^{t1} w(t) dt` over its chord through the volume's box
//! (faces at `+-n/2`), with `w = 1` (plain) or `exp(-R t)` (exponential cue):
//!
//! ```text
//! plain:        c L,                                  L = t1 - t0
//! exponential:  c L g(R L) exp(-R t0),   g(z) = (1 - exp(-z)) / z   (g(0) = 1: no 0/0)
//! ```
//!
//! Per view the camera basis, the reciprocal direction and R are converted once to Q32.32; per
//! pixel the chord is formed with `i64`/`i128` products, `exp` by range reduction to
//! `2^-n 2^-f` and a Taylor series of `2^-f = exp(-f ln 2)` in Q2.62, and `g` by its series
//! below 1/2. Values are carried as `mantissa * 2^exponent` (mantissa below 2^62), so neither
//! a strong attenuation nor a large background overflows; the image stage picks an exponent
//! that holds the largest box term and saturates on the (then unreachable) overflow.

use crate::camera::Camera;
use crate::cue::DepthCue;
use crate::sample::Centre;

/// `round(log2(e) * 2^62)`.
const LOG2E_Q62: i128 = 6_653_256_548_922_161_246;
/// `round(ln(2) * 2^62)`.
const LN2_Q62: i128 = 3_196_577_161_300_663_915;
const ONE_Q62: i128 = 1 << 62;

/// `m * 2^e` with `|m| < 2^62` (rounding).
fn norm(m: i128, e: i32) -> (i128, i32) {
    let bits = 128 - m.unsigned_abs().leading_zeros() as i32;
    if bits <= 62 {
        return (m, e);
    }
    let s = (bits - 62) as u32;
    ((m + (1i128 << (s - 1))) >> s, e + s as i32)
}

/// `exp(-x)` for `x` in Q32.32 as `(m, n)`: `exp(-x) = m 2^(-62 - n)`, `m` in `(2^61, 2^62]`.
fn exp_neg(x: i64) -> (i128, i32) {
    let y = (x as i128 * LOG2E_Q62) >> 62;
    let n = (y >> 32).clamp(-(1 << 20), 1 << 20);
    let f = y - (n << 32);
    let z = (f * LN2_Q62) >> 32;
    let (mut sum, mut term) = (ONE_Q62, ONE_Q62);
    for k in 1..=24i128 {
        term = -((term * z) >> 62) / k;
        sum += term;
        if term == 0 {
            break;
        }
    }
    (sum, n as i32)
}

/// `g(z) = (1 - exp(-z)) / z` for `z >= 0` in Q32.32, in Q2.62.
fn one_minus_exp_over(z: i64) -> i128 {
    if z < (1 << 31) {
        let zq = (z as i128) << 30;
        let (mut sum, mut term) = (ONE_Q62, ONE_Q62);
        for k in 1..=24i128 {
            term = -((term * zq) >> 62) / (k + 1);
            sum += term;
            if term == 0 {
                break;
            }
        }
        sum
    } else {
        let (m, n) = exp_neg(z);
        let e = if n >= 0 {
            m >> n.min(127)
        } else {
            m << (-n).min(64)
        };
        ((ONE_Q62 - e) << 32) / z as i128
    }
}

/// The box term of one view.
#[derive(Clone, Copy, Debug)]
pub struct BoxTerm {
    right: [i64; 3],
    up: [i64; 3],
    inv: [Option<i64>; 3],
    half: [i64; 3],
    size: [usize; 2],
    extinction: i64,
    centre: (i64, i32),
    max_bits: i32,
}

/// Below this, a direction component counts as parallel to the faces.
const PARALLEL: f64 = 1.0 / (1u64 << 24) as f64;

impl BoxTerm {
    /// The box term of `camera` over a volume of `dims` with background `centre`, for a plain
    /// or exponential cue (`None` for a zero background or another cue).
    pub fn new(
        camera: &Camera,
        dims: [usize; 3],
        centre: Centre,
        cue: &DepthCue,
    ) -> Option<BoxTerm> {
        let r = match *cue {
            DepthCue::None => 0.0,
            DepthCue::Exponential { extinction } => extinction,
            _ => return None,
        };
        if centre.mantissa == 0 {
            return None;
        }
        let q = |x: f64| libm::round(x * 4_294_967_296.0) as i64;
        let mut b = BoxTerm {
            right: camera.right.map(q),
            up: camera.up.map(q),
            inv: camera
                .dir
                .map(|d| (libm::fabs(d) > PARALLEL).then(|| q(1.0 / d))),
            half: dims.map(|n| (n as i64) << 31),
            size: [camera.size.width, camera.size.height],
            extinction: q(r),
            centre: (centre.mantissa, centre.exponent),
            max_bits: i32::MIN,
        };
        let mut max_bits = i32::MIN;
        for row in 0..b.size[1] {
            for col in 0..b.size[0] {
                if let Some((m, e)) = b.value(row, col) {
                    if m != 0 {
                        max_bits = max_bits.max(128 - m.unsigned_abs().leading_zeros() as i32 + e);
                    }
                }
            }
        }
        b.max_bits = max_bits;
        (max_bits != i32::MIN).then_some(b)
    }

    /// Every box value is below `2^max_bits` in magnitude.
    pub fn max_bits(&self) -> i32 {
        self.max_bits
    }

    /// The chord `(t0, t1)` of pixel (row, col) in Q32.32.
    fn chord(&self, row: usize, col: usize) -> Option<(i64, i64)> {
        let [w, h] = self.size;
        let du = 2 * col as i64 - (w as i64 - 1);
        let dv = (h as i64 - 1) - 2 * row as i64;
        let (mut t0, mut t1) = (i128::MIN, i128::MAX);
        for d in 0..3 {
            let b = ((du as i128 * self.right[d] as i128 + dv as i128 * self.up[d] as i128) >> 1)
                as i64;
            let half = self.half[d];
            match self.inv[d] {
                None => {
                    if b < -half || b > half {
                        return None;
                    }
                }
                Some(inv) => {
                    let ta = ((-half - b) as i128 * inv as i128) >> 32;
                    let tb = ((half - b) as i128 * inv as i128) >> 32;
                    t0 = t0.max(ta.min(tb));
                    t1 = t1.min(ta.max(tb));
                }
            }
        }
        (t1 > t0).then_some((t0 as i64, t1 as i64))
    }

    /// The box value of pixel (row, col) as `(m, e)`: `m 2^e` in volume units.
    fn value(&self, row: usize, col: usize) -> Option<(i128, i32)> {
        let (t0, t1) = self.chord(row, col)?;
        let len = t1 - t0;
        let (cm, ce) = self.centre;
        let (m, e) = norm(cm as i128 * len as i128, ce - 32);
        if self.extinction == 0 {
            return Some((m, e));
        }
        let clamp = |v: i128| v.clamp(i64::MIN as i128, i64::MAX as i128) as i64;
        let z = clamp((self.extinction as i128 * len as i128) >> 32);
        let (m, e) = norm(m * one_minus_exp_over(z), e - 62);
        let x0 = clamp((self.extinction as i128 * t0 as i128) >> 32);
        let (me, n) = exp_neg(x0);
        Some(norm(m * me, e - 62 - n))
    }

    /// The box value of pixel (row, col) in codes of exponent `exponent` (rounded, saturated).
    pub fn code(&self, row: usize, col: usize, exponent: i32) -> i64 {
        let Some((m, e)) = self.value(row, col) else {
            return 0;
        };
        let s = e - exponent;
        let v = if s >= 0 {
            if s >= 64 || m.unsigned_abs().leading_zeros() < s as u32 + 65 {
                if m > 0 {
                    i64::MAX as i128
                } else {
                    i64::MIN as i128
                }
            } else {
                m << s
            }
        } else {
            let s = (-s) as u32;
            if s >= 127 {
                0
            } else {
                (m + (1i128 << (s - 1))) >> s
            }
        };
        v.clamp(i64::MIN as i128, i64::MAX as i128) as i64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_and_g_match_f64() {
        // Q32.32 arguments: about 1e-10 relative.
        for x in [
            -20.0f64, -3.3, -0.5, 0.0, 1e-9, 0.25, 0.5, 0.7, 2.0, 9.5, 40.0,
        ] {
            let xq = (x * 4_294_967_296.0).round() as i64;
            let (m, n) = exp_neg(xq);
            let got = m as f64 * 2f64.powi(-62 - n);
            let want = (-x).exp();
            assert!(
                (got - want).abs() <= 1e-9 * want,
                "exp({x}): {got} vs {want}"
            );
            if x >= 0.0 {
                let g = one_minus_exp_over(xq) as f64 / 2f64.powi(62);
                let want = if x == 0.0 { 1.0 } else { -(-x).exp_m1() / x };
                assert!((g - want).abs() < 1e-9, "g({x}): {g} vs {want}");
            }
        }
    }
}
