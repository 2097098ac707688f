//! Truncated Taylor series ("jets") in f64: forward-mode derivatives of the kernels to any
//! order up to [`MAX_ORDER`], exact to roundoff, used by the linear and Taylor depth cues.
//!
//! A jet `[a_0, ..., a_n]` stands for `a_0 + a_1 e + ... + a_n e^n`; arithmetic truncates at
//! the jet's length.

/// Highest derivative order kept.
pub const MAX_ORDER: usize = 8;
const CAP: usize = MAX_ORDER + 1;

/// A truncated Taylor series with up to `MAX_ORDER + 1` coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet {
    c: [f64; CAP],
    len: usize,
}

impl Jet {
    /// The constant `v` with `len` coefficients (clamped to 1..=MAX_ORDER+1).
    pub fn constant(v: f64, len: usize) -> Jet {
        let mut c = [0.0; CAP];
        c[0] = v;
        Jet {
            c,
            len: len.clamp(1, CAP),
        }
    }

    /// The variable `v + e`.
    pub fn variable(v: f64, len: usize) -> Jet {
        let mut j = Jet::constant(v, len);
        if j.len > 1 {
            j.c[1] = 1.0;
        }
        j
    }

    /// Number of coefficients.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the jet has no coefficients (never: at least the value is kept).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Coefficient m (the m-th derivative over m!).
    pub fn coeff(&self, m: usize) -> f64 {
        if m < self.len {
            self.c[m]
        } else {
            0.0
        }
    }

    /// Coefficientwise sum.
    pub fn add(&self, o: &Jet) -> Jet {
        let mut r = *self;
        for m in 0..self.len {
            r.c[m] += o.coeff(m);
        }
        r
    }

    /// Coefficientwise difference.
    pub fn sub(&self, o: &Jet) -> Jet {
        let mut r = *self;
        for m in 0..self.len {
            r.c[m] -= o.coeff(m);
        }
        r
    }

    /// Adds a constant.
    pub fn add_scalar(&self, v: f64) -> Jet {
        let mut r = *self;
        r.c[0] += v;
        r
    }

    /// Multiplies by a constant.
    pub fn scale(&self, v: f64) -> Jet {
        let mut r = *self;
        for m in 0..self.len {
            r.c[m] *= v;
        }
        r
    }

    /// Truncated product.
    pub fn mul(&self, o: &Jet) -> Jet {
        let mut r = Jet::constant(0.0, self.len);
        for m in 0..self.len {
            let mut s = 0.0;
            for k in 0..=m {
                s += self.c[k] * o.coeff(m - k);
            }
            r.c[m] = s;
        }
        r
    }

    /// `exp` by the recurrence `m b_m = sum_k k a_k b_{m-k}`.
    pub fn exp(&self) -> Jet {
        let mut r = Jet::constant(libm::exp(self.c[0]), self.len);
        for m in 1..self.len {
            let mut s = 0.0;
            for k in 1..=m {
                s += k as f64 * self.c[k] * r.c[m - k];
            }
            r.c[m] = s / m as f64;
        }
        r
    }

    /// `sqrt` by the recurrence `2 b_0 b_m = a_m - sum_{k=1}^{m-1} b_k b_{m-k}`; NaN past a
    /// zero of the argument's value, as for the scalar square root.
    pub fn sqrt(&self) -> Jet {
        let b0 = libm::sqrt(self.c[0]);
        let mut r = Jet::constant(b0, self.len);
        for m in 1..self.len {
            let mut s = self.c[m];
            for k in 1..m {
                s -= r.c[k] * r.c[m - k];
            }
            r.c[m] = s / (2.0 * b0);
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_and_sqrt_match_known_series() {
        // exp(x) at 0.3: every coefficient e^0.3 / m!.
        let e = Jet::variable(0.3, 9).exp();
        let mut fact = 1.0;
        for m in 0..9 {
            if m > 0 {
                fact *= m as f64;
            }
            assert!((e.coeff(m) - libm::exp(0.3) / fact).abs() < 1e-14);
        }
        // sqrt(1 + x) at 0: binomial series 1, 1/2, -1/8, 1/16.
        let s = Jet::variable(1.0, 4).sqrt();
        for (m, want) in [1.0, 0.5, -0.125, 0.0625].iter().enumerate() {
            assert!((s.coeff(m) - want).abs() < 1e-15);
        }
    }
}
