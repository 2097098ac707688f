//! The deapodization factors `1 / phi_hat(xi)` of a kernel, as a Chebyshev series.
//!
//! `phi_hat` of a compactly supported kernel is entire, so a degree-31 Chebyshev interpolant on
//! `xi in [0, 1/2]` (every `|x| / M` a padded axis can reach) reproduces the quadrature to
//! roundoff. Prepare, the least-squares weights and the planner all read the factors from here,
//! so they agree exactly and cost 32 multiply-adds each.

use super::table::KernelTransform;

const TERMS: usize = 32;
const XI_MAX: f64 = 0.5;

/// `phi_hat(xi)` on `[0, 1/2]` (even in xi).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Deapodization {
    coeffs: [f64; TERMS],
}

impl Deapodization {
    /// Fits the transform of a kernel table.
    pub fn new(transform: &KernelTransform) -> Deapodization {
        let mut coeffs = [0.0f64; TERMS];
        for j in 0..TERMS {
            let theta = core::f64::consts::PI * (j as f64 + 0.5) / TERMS as f64;
            let xi = 0.5 * XI_MAX * (libm::cos(theta) + 1.0);
            let f = transform.at(xi);
            for (m, c) in coeffs.iter_mut().enumerate() {
                *c += f * libm::cos(m as f64 * theta);
            }
        }
        for (m, c) in coeffs.iter_mut().enumerate() {
            *c *= if m == 0 { 1.0 } else { 2.0 } / TERMS as f64;
        }
        Deapodization { coeffs }
    }

    /// A transform that is 1 everywhere (the classic kernels are not deapodized).
    pub fn none() -> Deapodization {
        let mut coeffs = [0.0f64; TERMS];
        coeffs[0] = 1.0;
        Deapodization { coeffs }
    }

    /// `phi_hat(xi)` by Clenshaw's recurrence.
    pub fn transform(&self, xi: f64) -> f64 {
        let x = (2.0 * libm::fabs(xi) / XI_MAX - 1.0).min(1.0);
        let (mut b1, mut b2) = (0.0, 0.0);
        for &c in self.coeffs[1..].iter().rev() {
            let b0 = 2.0 * x * b1 - b2 + c;
            b2 = b1;
            b1 = b0;
        }
        x * b1 - b2 + self.coeffs[0]
    }

    /// The factor `1 / phi_hat(xi)` a sample at `x / M = xi` is multiplied by.
    pub fn factor(&self, xi: f64) -> f64 {
        1.0 / self.transform(xi)
    }
}

#[cfg(test)]
mod tests {
    use super::super::table::KernelTable;
    use super::super::{KernelFamily, KernelShape};
    use super::*;

    #[test]
    fn matches_the_quadrature() {
        for w in [3, 8, 16] {
            let shape = KernelShape {
                family: KernelFamily::ExpSemicircle,
                width: w,
                beta: 2.3 * w as f64,
            };
            let t = KernelTable::fit(&shape, 12).unwrap().transform();
            let d = Deapodization::new(&t);
            for i in 0..=50 {
                let xi = 0.5 * i as f64 / 50.0;
                let (a, b) = (d.transform(xi), t.at(xi));
                assert!(
                    (a - b).abs() < 1e-12 * t.at(0.0),
                    "w={w} xi={xi}: {a} vs {b}"
                );
            }
        }
    }
}
