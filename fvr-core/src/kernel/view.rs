//! Per-view kernels for the depth cues: complex tables built for one view and one axis.
//!
//! With the exponential cue the slice value is the DTFT of `q exp(-R V.x)`. Per axis the
//! weighting `exp(-R V_d x_d)` is absorbed into the kernel, which becomes complex:
//!
//! - **continued** (the complex-shifted slice, DESIGN section 4): `psi(s) = phi(s - i delta_d)`,
//!   the analytic continuation of the kernel, `delta_d = M_d R V_d / 2 pi` grid cells. Same
//!   width as phi;
//! - **convolved** (the paper's route, eq. 11, `H' = B * H`): `psi(s) = integral b_d(kappa)
//!   phi(s - M_d kappa) d kappa` with `b_d` the DTFT of the sampled weight
//!   `exp(-R V_d x)`, i.e. `sinh(n lambda/2) / sinh(lambda/2)`, `lambda = R V_d + 2 pi i
//!   kappa`; wider than phi, truncated to the width asked for.
//!
//! Either way the result is a [`ComplexTable`]: per-tap polynomials in the offset u with
//! complex coefficients, fitted once per view, evaluated by the same Horner loop as the real
//! table. The linear and Taylor cues use derivative tables ([`DerivativeTables`]): the jet
//! coefficients `phi^(m)(s) / m!`, real and view-independent, times a per-axis power `mu_d^m`.

use super::jet::MAX_ORDER;
use super::table::{
    chebyshev_fit, horner_taps, horner_value, tap_argument, tap_rows, KernelTable, TapRows,
    MAX_DEGREE, MAX_WIDTH,
};
use super::{Evaluator, KernelShape};
use crate::error::Error;
use num_complex::{Complex32, Complex64};

/// A kernel of width `w` as `w` polynomials with complex coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComplexTable {
    width: usize,
    degree: usize,
    coeffs: TapRows<Complex32>,
}

const ZERO: Complex32 = Complex32::new(0.0, 0.0);

/// The f64 tap values of an axis's weight table, what the per-view error model integrates
/// ([`crate::Plan::frame_estimate`]); any backend's exponential tables implement it.
pub trait TapValues {
    /// Taps.
    fn taps(&self) -> usize;
    /// The weight of tap `t` at offset `u` in [0, 1).
    fn tap_value(&self, t: usize, u: f64) -> Complex64;
}

impl TapValues for ComplexTable {
    fn taps(&self) -> usize {
        ComplexTable::width(self)
    }
    fn tap_value(&self, t: usize, u: f64) -> Complex64 {
        self.value(t, u)
    }
}

impl ComplexTable {
    /// Fits `f(tap, u)` for `width` taps with the lowest degree (from `start`) whose worst error
    /// over a fine grid is at most `target` relative to the largest value; returns the table and
    /// that relative fit error.
    pub fn fit(
        width: usize,
        start: usize,
        target: f64,
        f: impl Fn(usize, f64) -> Complex64,
    ) -> Result<(ComplexTable, f64), Error> {
        if width == 0 || width > MAX_WIDTH {
            return Err(Error::InvalidKernel);
        }
        // Samples of f on the check grid, once.
        const CHECK: usize = 24;
        let mut peak = 0.0f64;
        for t in 0..width {
            for i in 0..=CHECK {
                peak = peak.max(f(t, i as f64 / CHECK as f64).norm());
            }
        }
        let peak = if peak > 0.0 { peak } else { 1.0 };
        let mut best: Option<(ComplexTable, f64)> = None;
        let mut degree = start.min(MAX_DEGREE);
        loop {
            let table = ComplexTable::from_fn(width, degree, &f);
            let mut err = 0.0f64;
            for t in 0..width {
                for i in 0..=CHECK {
                    let u = i as f64 / CHECK as f64;
                    err = err.max((table.value(t, u) - f(t, u)).norm() / peak);
                }
            }
            if best.as_ref().is_none_or(|(_, e)| err < *e) {
                best = Some((table, err));
            }
            if err <= target || degree >= MAX_DEGREE {
                break;
            }
            degree = (degree + 2).min(MAX_DEGREE);
        }
        best.ok_or(Error::InvalidKernel)
    }

    /// The table whose tap `t` has the monomial coefficients (in `v = 2u - 1`) `mono(t)`.
    pub(crate) fn from_monomials(
        width: usize,
        degree: usize,
        mono: impl Fn(usize) -> [Complex64; MAX_DEGREE + 1],
    ) -> ComplexTable {
        let (width, degree) = (width.min(MAX_WIDTH), degree.min(MAX_DEGREE));
        ComplexTable {
            width,
            degree,
            coeffs: tap_rows(width, degree, mono),
        }
    }

    fn from_fn(width: usize, degree: usize, f: &impl Fn(usize, f64) -> Complex64) -> ComplexTable {
        ComplexTable {
            width,
            degree,
            coeffs: tap_rows(width, degree, |t| chebyshev_fit(degree, |u| f(t, u))),
        }
    }

    /// The complex-shifted kernel `phi(s - i delta)` of `shape` (the continued route).
    pub fn continued(
        shape: &KernelShape,
        delta: f64,
        start_degree: usize,
        target: f64,
    ) -> Result<(ComplexTable, f64), Error> {
        if !delta.is_finite() {
            return Err(Error::InvalidCue);
        }
        let eval = Evaluator::new(shape).ok_or(Error::InvalidKernel)?;
        let w = shape.width;
        ComplexTable::fit(w, start_degree, target, |t, u| {
            eval.value_complex(Complex64::new(tap_argument(w, t, u), -delta))
        })
    }

    /// The paper's modified filter `H' = B * H` for one axis: `b` is the DTFT of the weight
    /// `exp(-a x)` sampled at the `n` centred positions of the axis (`a = R V_d`), `m` the
    /// padded length, `width` the taps kept.
    pub fn convolved(
        table: &KernelTable,
        a: f64,
        n: usize,
        m: usize,
        width: usize,
        start_degree: usize,
        target: f64,
    ) -> Result<(ComplexTable, f64), Error> {
        if !a.is_finite() || n == 0 || m == 0 {
            return Err(Error::InvalidCue);
        }
        let w = table.width();
        let mut nodes = [0.0f64; 8];
        let mut weights = [0.0f64; 8];
        super::quadrature::gauss_legendre(8, &mut nodes, &mut weights)
            .map_err(|_| Error::InvalidKernel)?;
        // H'(s) = (1/M) integral phi(tau) b((s - tau)/M) d tau over phi's support, one unit
        // interval (one tap of phi) at a time.
        let h = |s: f64| -> Complex64 {
            let mut acc = Complex64::new(0.0, 0.0);
            for tap in 0..w {
                for q in 0..8 {
                    let u = 0.5 * (nodes[q] + 1.0);
                    let tau = tap_argument(w, tap, u);
                    let kappa = (s - tau) / m as f64;
                    acc += depth_kernel(a, kappa, n, m) * (0.5 * weights[q] * table.value(tap, u));
                }
            }
            acc / m as f64
        };
        ComplexTable::fit(width, start_degree, target, |t, u| {
            h(tap_argument(width, t, u))
        })
    }

    /// The real table `real` times the constant `factor`.
    pub fn scaled(real: &KernelTable, factor: Complex64) -> ComplexTable {
        let mut coeffs = [[ZERO; MAX_WIDTH]; MAX_DEGREE + 1];
        let f = Complex32::new(factor.re as f32, factor.im as f32);
        for (row, src) in coeffs.iter_mut().zip(real.coeffs()).take(real.degree() + 1) {
            for (c, v) in row.iter_mut().zip(src).take(real.width()) {
                *c = f * *v;
            }
        }
        ComplexTable {
            width: real.width(),
            degree: real.degree(),
            coeffs,
        }
    }

    /// A table from its monomial coefficients: `coeffs[p][t]` multiplies `v^p` (`v = 2u - 1`)
    /// for tap t; width and degree are clamped to the table's limits (a backend that builds
    /// the same tables its own way hands them back as fvr-core's with this).
    pub fn from_coefficients(
        width: usize,
        degree: usize,
        coeffs: [[Complex32; MAX_WIDTH]; MAX_DEGREE + 1],
    ) -> ComplexTable {
        let width = width.min(MAX_WIDTH);
        let degree = degree.min(MAX_DEGREE);
        let mut c = [[ZERO; MAX_WIDTH]; MAX_DEGREE + 1];
        for p in 0..=degree {
            c[p][..width].copy_from_slice(&coeffs[p][..width]);
        }
        ComplexTable {
            width,
            degree,
            coeffs: c,
        }
    }

    /// Taps per axis.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Polynomial degree per tap.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// Coefficient of `v^p` for tap `t` (0 outside the table).
    pub fn coefficient(&self, p: usize, t: usize) -> Complex32 {
        if p <= self.degree && t < self.width {
            self.coeffs[p][t]
        } else {
            ZERO
        }
    }

    /// The weights of all taps for offset `u` in [0, 1].
    #[inline]
    pub fn weights(&self, u: f32, out: &mut [Complex32; MAX_WIDTH]) {
        horner_taps(&self.coeffs, self.degree, u, out)
    }

    /// The weight of tap `t` at offset `u`, in f64 from the stored coefficients.
    pub fn value(&self, t: usize, u: f64) -> Complex64 {
        if t >= self.width {
            return Complex64::new(0.0, 0.0);
        }
        horner_value(&self.coeffs, self.degree, t, u)
    }
}

/// `sum_{i<n} exp(-lambda x_i)` over the centred positions `x_i = i - (n-1)/2`, with
/// `lambda = a + 2 pi i kappa`: `sinh(n lambda / 2) / sinh(lambda / 2)`, by series near 0 so that
/// a vanishing extinction and frequency never divide 0 by 0.
pub(crate) fn dirichlet(a: f64, kappa: f64, n: usize) -> Complex64 {
    let half = Complex64::new(0.5 * a, core::f64::consts::PI * kappa);
    let nf = n as f64;
    // sinh(n z) / sinh(z) = n sinhc(n z) / sinhc(z): finite, n, at z = 0.
    sinhc(half * nf) / sinhc(half) * nf
}

/// The DTFT of the depth weight over one period of the padded grid, the paper's B. Only the n
/// sample positions meet data, so the weight in the padding is free: it is held at its value
/// at the nearer face, `exp(-a clamp(x, x_min, x_max))`. Over the whole period B is then a
/// discrete delta at R = 0 (the widened filter reduces to the kernel itself), and it does not
/// grow into the padding for R > 0.
pub(crate) fn depth_kernel(a: f64, kappa: f64, n: usize, m: usize) -> Complex64 {
    let x_max = (n as f64 - 1.0) * 0.5;
    let pad = m.saturating_sub(n);
    let (above, below) = (pad / 2, pad - pad / 2);
    let rho = Complex64::new(0.0, -2.0 * core::f64::consts::PI * kappa).exp();
    let phase = |x: f64| Complex64::new(0.0, -2.0 * core::f64::consts::PI * kappa * x).exp();
    // sum_{k=1}^{p} z^k, exact for z = 1.
    let geometric = |z: Complex64, p: usize| -> Complex64 {
        if (z - 1.0).norm() < 1e-9 {
            Complex64::new(p as f64, 0.0)
        } else {
            z * (Complex64::new(1.0, 0.0) - z.powu(p as u32)) / (Complex64::new(1.0, 0.0) - z)
        }
    };
    let inside = dirichlet(a, kappa, n);
    let top = phase(x_max) * geometric(rho, above) * libm::exp(-a * x_max);
    let bottom = phase(-x_max) * geometric(rho.conj(), below) * libm::exp(a * x_max);
    inside + top + bottom
}

/// sinh(z) / z, with full relative accuracy near 0 (and 1 at 0).
fn sinhc(z: Complex64) -> Complex64 {
    if z.norm() < 1e-2 {
        let z2 = z * z;
        Complex64::new(1.0, 0.0) + z2 / 6.0 + z2 * z2 / 120.0 + z2 * z2 * z2 / 5040.0
    } else {
        z.sinh() / z
    }
}

/// The jet coefficients `phi^(m)(s) / m!`, `m = 0..len`, of a kernel as real tables: what the
/// linear and Taylor cues multiply by the per-axis powers `mu_d^m`.
#[derive(Clone, Copy, Debug)]
pub struct DerivativeTables {
    len: usize,
    tables: [KernelTable; MAX_ORDER + 1],
}

impl DerivativeTables {
    /// Tables for derivatives `0..len` of `shape`, fitted at `degree`.
    pub fn new(shape: &KernelShape, len: usize, degree: usize) -> Result<DerivativeTables, Error> {
        if len == 0 || len > MAX_ORDER + 1 {
            return Err(Error::InvalidCue);
        }
        let eval = Evaluator::new(shape).ok_or(Error::InvalidKernel)?;
        let w = shape.width;
        if w == 0 || w > MAX_WIDTH {
            return Err(Error::InvalidKernel);
        }
        let blank = KernelTable::from_fn(w, 0, |_, _| 0.0);
        let mut tables = [blank; MAX_ORDER + 1];
        for (m, table) in tables.iter_mut().enumerate().take(len) {
            *table = KernelTable::from_fn(w, degree, |t, u| {
                eval.jet(tap_argument(w, t, u), m + 1).coeff(m)
            });
        }
        Ok(DerivativeTables { len, tables })
    }

    /// Number of coefficients (cue order + 1).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are none (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Table of coefficient m.
    pub fn table(&self, m: usize) -> &KernelTable {
        &self.tables[m.min(MAX_ORDER)]
    }
}

#[cfg(test)]
mod tests {
    use super::super::KernelFamily;
    use super::*;

    fn shape(family: KernelFamily) -> KernelShape {
        KernelShape {
            family,
            width: 8,
            beta: 18.0,
        }
    }

    #[test]
    fn zero_shift_reproduces_the_real_kernel() {
        for family in [KernelFamily::ExpSemicircle, KernelFamily::Prolate] {
            let s = shape(family);
            let (real, _) = KernelTable::fit_to(&s, 1e-8).unwrap();
            let (c, err) = ComplexTable::continued(&s, 0.0, 8, 1e-8).unwrap();
            assert!(err < 1e-6, "{family:?}: {err}");
            for t in 0..8 {
                let d = c.value(t, 0.3) - real.value(t, 0.3);
                assert!(d.norm() < 1e-6, "{family:?} tap {t}: {d}");
            }
        }
    }

    #[test]
    fn continuation_is_analytic_in_the_shift() {
        // phi(s - i d) for small d matches phi(s) - i d phi'(s) - d^2 phi''(s)/2.
        let s = shape(KernelFamily::Prolate);
        let ev = Evaluator::new(&s).unwrap();
        let d = 1e-3;
        for x in [-2.5, -0.3, 0.0, 1.7] {
            let z = ev.value_complex(Complex64::new(x, -d));
            let j = ev.jet(x, 3);
            let want = Complex64::new(j.coeff(0) - d * d * j.coeff(2), -d * j.coeff(1));
            assert!((z - want).norm() < 1e-8, "x={x}: {z} vs {want}");
        }
    }

    #[test]
    fn depth_kernel_matches_direct_sum() {
        for (a, kappa, n, m) in [
            (0.0, 0.013, 5, 16),
            (0.2, 0.31, 8, 16),
            (-0.1, 0.07, 13, 32),
        ] {
            let x_max = (n as f64 - 1.0) * 0.5;
            let pad = m - n;
            let (above, below) = (pad / 2, pad - pad / 2);
            let direct: Complex64 = (0..m)
                .map(|i| {
                    let x = i as f64 - below as f64 - x_max;
                    let t = x.clamp(-x_max, x_max);
                    Complex64::new(-a * t, -2.0 * core::f64::consts::PI * kappa * x).exp()
                })
                .sum();
            let _ = above;
            let got = depth_kernel(a, kappa, n, m);
            assert!(
                (got - direct).norm() < 1e-9 * direct.norm().max(1.0),
                "{a} {kappa} {n} {m}"
            );
        }
    }

    #[test]
    fn dirichlet_matches_direct_sum() {
        for (a, kappa, n) in [
            (0.0, 0.0, 5),
            (0.3, 0.01, 8),
            (-0.2, 0.37, 13),
            (1e-9, 1e-9, 64),
        ] {
            let direct: Complex64 = (0..n)
                .map(|i| {
                    let x = i as f64 - (n as f64 - 1.0) * 0.5;
                    (-Complex64::new(a, 2.0 * core::f64::consts::PI * kappa) * x).exp()
                })
                .sum();
            let got = dirichlet(a, kappa, n);
            assert!(
                (got - direct).norm() < 1e-9 * direct.norm().max(1.0),
                "{a} {kappa} {n}"
            );
        }
    }
}
