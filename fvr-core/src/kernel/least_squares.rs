//! Least-squares optimal interpolation weights for one axis (Fessler-Sutton style min-max /
//! least-squares gridding, here with a target weight for the depth cues).
//!
//! The slice stage approximates, for every sample position x of the axis and offset u,
//!
//! ```text
//! sum_t psi_t(u) c(x) exp(2 pi i s_t x / M)  ~=  T(x),      s_t = w/2 - t - u,
//! ```
//!
//! with `c = 1 / phi_hat` the deapodization the spectrum was prepared with and `T(x) = 1`
//! (plain) or `exp(-a x)` (the exponential cue, `a = R V_d`). The kernel's own values
//! `psi_t = phi(s_t)` (or their continuation `phi(s_t - i delta)`) satisfy this only up to the
//! kernel's aliasing; here the weights are the least-squares solution over the axis's sample
//! positions instead. Its normal matrix
//!
//! ```text
//! G_{tt'} = sum_x c(x)^2 exp(2 pi i (t - t') x / M)
//! ```
//!
//! depends neither on u nor on the view, and is real, symmetric and Toeplitz; only the right-hand
//! side `b_t = sum_x c(x) T(x) exp(-2 pi i s_t x / M)` does. The solution is entire in u, so a
//! Chebyshev interpolant over the offsets of the same degree as the kernel table represents it.

use super::deapod::Deapodization;
use super::table::{chebyshev_columns, chebyshev_node, KernelTable, MAX_DEGREE, MAX_WIDTH};
use super::view::ComplexTable;
use crate::error::Error;
use num_complex::Complex64;

/// Positions per axis used in the sums: all of them up to this many, else evenly spaced.
const MAX_POSITIONS: usize = 256;

/// The view-independent part of one axis: its positions, deapodization and the Cholesky factor
/// of the normal matrix.
pub struct AxisSystem {
    width: usize,
    m: f64,
    positions: usize,
    span: f64,
    chol: [[f64; MAX_WIDTH]; MAX_WIDTH],
    /// `c(x)` at each position: a Clenshaw sum each, formed once here instead of in every
    /// right-hand side (the planner solves thousands of them).
    c: [f64; MAX_POSITIONS],
}

/// The target of jet coefficient m of the depth weight `exp(kappa x)`: `(kappa x)^m / m!`
/// (what the least-squares weights of the linear and Taylor cues reproduce along an axis).
pub fn jet_target(kappa: f64, m: usize) -> impl Fn(f64) -> f64 {
    let fact: f64 = (1..=m).map(|k| k as f64).product();
    move |x| libm::pow(kappa * x, m as f64) / fact
}

impl AxisSystem {
    /// The system for `width` taps on an axis of `n` samples padded to `m`.
    pub fn new(
        width: usize,
        n: usize,
        m: usize,
        deapod: &Deapodization,
    ) -> Result<AxisSystem, Error> {
        if width == 0 || width > MAX_WIDTH || n == 0 || m == 0 {
            return Err(Error::InvalidKernel);
        }
        let positions = n.min(MAX_POSITIONS);
        let mut sys = AxisSystem {
            width,
            m: m as f64,
            positions,
            span: (n as f64 - 1.0) * 0.5,
            chol: [[0.0; MAX_WIDTH]; MAX_WIDTH],
            c: [0.0; MAX_POSITIONS],
        };
        // g(k) = sum_x c(x)^2 cos(2 pi k x / M), k = 0..w.
        let mut g = [0.0f64; MAX_WIDTH];
        for i in 0..positions {
            let x = sys.position(i);
            let c = deapod.factor(x / sys.m);
            sys.c[i] = c;
            let co = libm::cos(2.0 * core::f64::consts::PI * x / sys.m);
            // Chebyshev recurrence cos((k+1)t) = 2 cos t cos kt - cos((k-1)t).
            let (mut prev, mut cur) = (co, 1.0);
            for gk in g.iter_mut().take(width) {
                *gk += c * c * cur;
                let next = 2.0 * co * cur - prev;
                prev = cur;
                cur = next;
            }
        }
        // Cholesky of the Toeplitz G, with a relative ridge that keeps the solve stable where
        // the exponentials are nearly dependent without changing well-determined weights.
        let ridge = 1e-13 * g[0];
        for i in 0..width {
            for j in 0..=i {
                let mut v = g[i - j] + if i == j { ridge } else { 0.0 };
                for k in 0..j {
                    v -= sys.chol[i][k] * sys.chol[j][k];
                }
                if i == j {
                    if v.is_nan() || v <= 0.0 {
                        return Err(Error::InvalidKernel);
                    }
                    sys.chol[i][i] = libm::sqrt(v);
                } else {
                    sys.chol[i][j] = v / sys.chol[j][j];
                }
            }
        }
        Ok(sys)
    }

    /// Taps.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Sample positions the sums run over: all of the axis's up to 256, else 256 evenly
    /// spaced.
    pub fn positions(&self) -> usize {
        self.positions
    }

    /// The deapodization `c(x)` at position `i` of [`Self::positions`].
    pub fn deapodization_at(&self, i: usize) -> f64 {
        self.c.get(i).copied().unwrap_or(0.0)
    }

    /// Position `i` of [`Self::positions`], centred (`-(n-1)/2 ..= (n-1)/2`).
    pub fn position(&self, i: usize) -> f64 {
        if self.positions == 1 {
            0.0
        } else {
            -self.span + 2.0 * self.span * i as f64 / (self.positions - 1) as f64
        }
    }

    /// The least-squares weights at offset u for the target `exp(-a x)`.
    pub fn weights(&self, u: f64, a: f64, out: &mut [Complex64; MAX_WIDTH]) {
        self.weights_for(u, &|x| libm::exp(-a * x), out)
    }

    /// The least-squares weights at offset u for any real target `T(x)`.
    pub fn weights_for(
        &self,
        u: f64,
        target: &dyn Fn(f64) -> f64,
        out: &mut [Complex64; MAX_WIDTH],
    ) {
        let w = self.width;
        let tau = 2.0 * core::f64::consts::PI;
        let mut b = [Complex64::new(0.0, 0.0); MAX_WIDTH];
        for i in 0..self.positions {
            let x = self.position(i);
            let h = self.c[i] * target(x);
            // exp(-2 pi i s_t x / M) = exp(-2 pi i (w/2 - u) x / M) exp(2 pi i t x / M)
            let (s0, c0) = libm::sincos(-tau * (w as f64 * 0.5 - u) * x / self.m);
            let (s1, c1) = libm::sincos(tau * x / self.m);
            let step = Complex64::new(c1, s1);
            let mut e = Complex64::new(c0, s0) * h;
            for bt in b.iter_mut().take(w) {
                *bt += e;
                e *= step;
            }
        }
        self.solve_normal(&b, out);
    }

    /// Solves `G psi = b` for the weights `psi` with the factor `G = L L^T`, whatever the
    /// right-hand side's sums came from (fvr-simd forms them its own way).
    pub fn solve_normal(&self, b: &[Complex64; MAX_WIDTH], out: &mut [Complex64; MAX_WIDTH]) {
        let w = self.width;
        let mut y = [Complex64::new(0.0, 0.0); MAX_WIDTH];
        for i in 0..w {
            let mut v = b[i];
            for k in 0..i {
                v -= y[k] * self.chol[i][k];
            }
            y[i] = v / self.chol[i][i];
        }
        for i in (0..w).rev() {
            let mut v = y[i];
            for k in i + 1..w {
                v -= out[k] * self.chol[k][i];
            }
            out[i] = v / self.chol[i][i];
        }
    }

    /// The weights as a complex table over offsets for the target `exp(-a x)`: Chebyshev
    /// interpolation at the lowest degree (from `degree`) that reproduces the least-squares
    /// solution between the nodes to `fit` relative to the largest weight.
    pub fn complex_table(&self, a: f64, degree: usize, fit: f64) -> Result<ComplexTable, Error> {
        if !a.is_finite() {
            return Err(Error::InvalidCue);
        }
        Ok(self.table_for(&|x| libm::exp(-a * x), degree, fit))
    }

    /// The weights for the jet coefficient `(kappa x)^m / m!` of the depth weight
    /// `exp(kappa x)` along this axis (the linear and Taylor cues).
    pub fn jet_table(
        &self,
        kappa: f64,
        m: usize,
        degree: usize,
        fit: f64,
    ) -> Result<ComplexTable, Error> {
        if !kappa.is_finite() {
            return Err(Error::InvalidCue);
        }
        Ok(self.table_for(&jet_target(kappa, m), degree, fit))
    }

    /// The plain weights (target 1) as a real table, with the degree chosen as for
    /// [`AxisSystem::complex_table`].
    pub fn real_table(&self, degree: usize, fit: f64) -> KernelTable {
        let one = |_: f64| 1.0;
        let (degree, mono) =
            self.fit_weights(&|u, out| self.weights_for(u, &one, out), degree, fit);
        KernelTable::from_monomials(self.width, degree, |t| {
            core::array::from_fn(|p| mono[p][t].re)
        })
    }

    fn table_for(&self, target: &dyn Fn(f64) -> f64, degree: usize, fit: f64) -> ComplexTable {
        self.table_of(&|u, out| self.weights_for(u, target, out), degree, fit)
    }

    /// The table of the least-squares weights `solve(u, out)` of this system (any right-hand
    /// side): Chebyshev interpolation in u at the lowest degree from `start` that reproduces
    /// the solution between the nodes to `fit` relative to the largest weight.
    pub fn table_of(
        &self,
        solve: &dyn Fn(f64, &mut [Complex64; MAX_WIDTH]),
        start: usize,
        fit: f64,
    ) -> ComplexTable {
        let (degree, mono) = self.fit_weights(solve, start, fit);
        ComplexTable::from_monomials(self.width, degree, |t| core::array::from_fn(|p| mono[p][t]))
    }

    /// The degree rule and the interpolant: from `start` up in steps of 2, the first degree
    /// whose interpolant through the solutions at its nodes matches the solution at 7 probe
    /// offsets between the nodes (checked in f64, where the table's f32 rounding does not blur
    /// it); returns that degree and the monomial coefficients in `v = 2u - 1`, `[p][t]`.
    fn fit_weights(
        &self,
        solve: &dyn Fn(f64, &mut [Complex64; MAX_WIDTH]),
        start: usize,
        fit: f64,
    ) -> (usize, [[Complex64; MAX_WIDTH]; MAX_DEGREE + 1]) {
        const PROBES: usize = 7;
        let mut probes = [[Complex64::new(0.0, 0.0); MAX_WIDTH]; PROBES];
        let mut peak = 0.0f64;
        for (i, p) in probes.iter_mut().enumerate() {
            solve((i as f64 + 0.5) / PROBES as f64, p);
            peak = p.iter().take(self.width).fold(peak, |m, v| m.max(v.norm()));
        }
        let peak = if peak > 0.0 { peak } else { 1.0 };
        let mut degree = start.min(MAX_DEGREE);
        loop {
            // The solutions at the nodes, turned into the monomial coefficients in place.
            let mut mono = [[Complex64::new(0.0, 0.0); MAX_WIDTH]; MAX_DEGREE + 1];
            for (j, node) in mono.iter_mut().enumerate().take(degree + 1) {
                solve(chebyshev_node(degree, j), node);
            }
            chebyshev_columns(self.width, degree, &mut mono);
            let mut err = 0.0f64;
            for (i, p) in probes.iter().enumerate() {
                let v = 2.0 * ((i as f64 + 0.5) / PROBES as f64) - 1.0;
                for t in 0..self.width {
                    let mut acc = Complex64::new(0.0, 0.0);
                    for q in (0..=degree).rev() {
                        acc = acc * v + mono[q][t];
                    }
                    err = err.max((acc - p[t]).norm() / peak);
                }
            }
            if err <= fit || degree >= MAX_DEGREE {
                return (degree, mono);
            }
            degree = (degree + 2).min(MAX_DEGREE);
        }
    }
}
