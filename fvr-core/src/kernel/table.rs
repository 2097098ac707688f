//! The kernel as a table of per-tap polynomials: what the slice loop evaluates.
//!
//! For a point at grid position `p`, the taps are `j = j0 + t`, `t = 0..w`, with
//! `j0 = ceil(p - w/2)`; the fractional offset `u = j0 - (p - w/2)` lies in [0, 1) and tap `t`
//! has weight `phi(w/2 - t - u)`. Each tap's weight is stored as a polynomial in `v = 2u - 1`
//! (a Chebyshev interpolant converted to monomials), so all `w` weights of an axis come from
//! one Horner loop that vectorises across taps, as in FINUFFT's piecewise-polynomial kernels.

use super::{Evaluator, KernelShape};
use crate::error::Error;

/// Widest kernel supported (taps per axis).
pub const MAX_WIDTH: usize = 16;
/// Highest polynomial degree per tap.
pub const MAX_DEGREE: usize = 20;
/// Gauss-Legendre nodes per unit interval for the kernel's Fourier transform.
const QUAD_NODES: usize = 16;

/// A kernel of width `w` as `w` polynomials of degree `degree` in the offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KernelTable {
    width: usize,
    degree: usize,
    coeffs: TapRows<f32>,
}

impl KernelTable {
    /// Fits `shape` with polynomials of the given degree (Chebyshev interpolation in f64).
    pub fn fit(shape: &KernelShape, degree: usize) -> Result<KernelTable, Error> {
        let w = shape.width;
        if w == 0 || w > MAX_WIDTH || degree > MAX_DEGREE {
            return Err(Error::InvalidKernel);
        }
        let eval = Evaluator::new(shape).ok_or(Error::InvalidKernel)?;
        Ok(KernelTable::from_fn(w, degree, |t, u| {
            eval.value(tap_argument(w, t, u))
        }))
    }

    /// The table whose tap `t` has the monomial coefficients (in `v = 2u - 1`) `mono(t)`.
    pub(crate) fn from_monomials(
        width: usize,
        degree: usize,
        mono: impl Fn(usize) -> [f64; MAX_DEGREE + 1],
    ) -> KernelTable {
        let (width, degree) = (width.min(MAX_WIDTH), degree.min(MAX_DEGREE));
        KernelTable {
            width,
            degree,
            coeffs: tap_rows(width, degree, mono),
        }
    }

    /// Fits `f(tap, u)` for taps `0..width` (width and degree already checked).
    pub(crate) fn from_fn(
        width: usize,
        degree: usize,
        f: impl Fn(usize, f64) -> f64,
    ) -> KernelTable {
        let (width, degree) = (width.min(MAX_WIDTH), degree.min(MAX_DEGREE));
        KernelTable {
            width,
            degree,
            coeffs: tap_rows(width, degree, |t| chebyshev_fit(degree, |u| f(t, u))),
        }
    }

    /// Fits `shape` with the lowest degree whose worst error (f32 coefficients included) is at
    /// most `target`, or the highest degree when none is. Returns the table and its fit error.
    pub fn fit_to(shape: &KernelShape, target: f64) -> Result<(KernelTable, f64), Error> {
        let first = if shape.family.is_classic() { 0 } else { 2 };
        let mut best = None;
        for degree in first..=MAX_DEGREE {
            let table = KernelTable::fit(shape, degree)?;
            let err = table.fit_error(shape)?;
            if err <= target {
                return Ok((table, err));
            }
            if best.is_none_or(|(_, e)| err < e) {
                best = Some((table, err));
            }
        }
        best.ok_or(Error::InvalidKernel)
    }

    /// Worst absolute difference between the table and the exact kernel over a fine grid.
    pub fn fit_error(&self, shape: &KernelShape) -> Result<f64, Error> {
        let eval = Evaluator::new(shape).ok_or(Error::InvalidKernel)?;
        let mut worst = 0.0f64;
        let samples = 64;
        for t in 0..self.width {
            for i in 0..=samples {
                let u = i as f64 / samples as f64;
                let exact = eval.value(tap_argument(self.width, t, u));
                worst = worst.max(libm::fabs(self.value(t, u) - exact));
            }
        }
        Ok(worst)
    }

    /// Taps per axis.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Polynomial degree per tap.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// The coefficients: `coeffs()[p][t]` multiplies `v^p` for tap `t` (zero for `t >= width`),
    /// `v = 2u - 1`. For SIMD evaluators that run the same Horner loop as [`Self::weights`].
    pub fn coeffs(&self) -> &[[f32; MAX_WIDTH]; MAX_DEGREE + 1] {
        &self.coeffs
    }

    /// The weights of all taps for offset `u` in [0, 1], in f32 (the slice loop's evaluation).
    #[inline]
    pub fn weights(&self, u: f32, out: &mut [f32; MAX_WIDTH]) {
        horner_taps(&self.coeffs, self.degree, u, out)
    }

    /// The weight of tap `t` at offset `u`, in f64 from the stored f32 coefficients.
    pub fn value(&self, t: usize, u: f64) -> f64 {
        if t >= self.width {
            return 0.0;
        }
        horner_value(&self.coeffs, self.degree, t, u)
    }

    /// A quadrature for the Fourier transform of the table kernel.
    pub fn transform(&self) -> KernelTransform {
        let mut nodes = [0.0f64; QUAD_NODES];
        let mut weights = [0.0f64; QUAD_NODES];
        // QUAD_NODES is within the rule's range and the slices are that long.
        let _ = super::quadrature::gauss_legendre(QUAD_NODES, &mut nodes, &mut weights);
        let mut out = KernelTransform {
            s: [0.0; MAX_WIDTH * QUAD_NODES],
            wv: [0.0; MAX_WIDTH * QUAD_NODES],
            count: 0,
        };
        for t in 0..self.width {
            for q in 0..QUAD_NODES {
                let u = 0.5 * (nodes[q] + 1.0);
                let i = out.count;
                out.s[i] = tap_argument(self.width, t, u);
                out.wv[i] = 0.5 * weights[q] * self.value(t, u);
                out.count += 1;
            }
        }
        out
    }
}

/// The argument `s = w/2 - t - u` of tap `t` at offset `u`.
#[inline]
pub(crate) fn tap_argument(width: usize, t: usize, u: f64) -> f64 {
    width as f64 * 0.5 - t as f64 - u
}

/// `phi_hat(xi) = integral phi(s) exp(-2 pi i xi s) ds` of a table kernel, by Gauss-Legendre
/// quadrature on each tap's unit interval (exact for its polynomials up to the cosine).
#[derive(Clone, Copy, Debug)]
pub struct KernelTransform {
    s: [f64; MAX_WIDTH * QUAD_NODES],
    wv: [f64; MAX_WIDTH * QUAD_NODES],
    count: usize,
}

impl KernelTransform {
    /// phi_hat at frequency `xi` (cycles per grid cell); real because phi is even.
    pub fn at(&self, xi: f64) -> f64 {
        let w = 2.0 * core::f64::consts::PI * xi;
        self.s[..self.count]
            .iter()
            .zip(&self.wv[..self.count])
            .map(|(s, wv)| wv * libm::cos(w * s))
            .sum()
    }
}

/// Values a Chebyshev fit works on: f64 (real kernels) and Complex64 (per-view kernels).
pub(crate) trait FitValue:
    Copy
    + core::ops::Add<Output = Self>
    + core::ops::Sub<Output = Self>
    + core::ops::Mul<f64, Output = Self>
{
    /// The f32 coefficient a table stores for it (f32, Complex32).
    type Stored: Copy
        + Default
        + core::ops::Add<Output = Self::Stored>
        + core::ops::Mul<f32, Output = Self::Stored>;
    /// The additive identity.
    fn zero() -> Self;
    /// Rounded to the stored f32 coefficient.
    fn stored(self) -> Self::Stored;
    /// A stored coefficient widened back to f64.
    fn widen(c: Self::Stored) -> Self;
}

impl FitValue for f64 {
    type Stored = f32;
    fn zero() -> Self {
        0.0
    }
    fn stored(self) -> f32 {
        self as f32
    }
    fn widen(c: f32) -> f64 {
        c as f64
    }
}

impl FitValue for num_complex::Complex64 {
    type Stored = num_complex::Complex32;
    fn zero() -> Self {
        num_complex::Complex64::new(0.0, 0.0)
    }
    fn stored(self) -> num_complex::Complex32 {
        num_complex::Complex32::new(self.re as f32, self.im as f32)
    }
    fn widen(c: num_complex::Complex32) -> Self {
        num_complex::Complex64::new(c.re as f64, c.im as f64)
    }
}

/// `coeffs[p][t]`, the coefficient of `v^p` of tap `t`, for a table of per-tap polynomials.
pub(crate) type TapRows<C> = [[C; MAX_WIDTH]; MAX_DEGREE + 1];

/// The stored coefficient rows of taps `0..width`, tap `t`'s monomial coefficients in
/// `v = 2u - 1` being `mono(t)` (zero past `degree` and past `width`).
pub(crate) fn tap_rows<T: FitValue>(
    width: usize,
    degree: usize,
    mono: impl Fn(usize) -> [T; MAX_DEGREE + 1],
) -> TapRows<T::Stored> {
    let mut coeffs = [[T::Stored::default(); MAX_WIDTH]; MAX_DEGREE + 1];
    for t in 0..width.min(MAX_WIDTH) {
        let m = mono(t);
        for p in 0..=degree.min(MAX_DEGREE) {
            coeffs[p][t] = m[p].stored();
        }
    }
    coeffs
}

/// All taps' weights at offset `u` by Horner in `v = 2u - 1` in f32, across the taps (the loop
/// that vectorises; the slice's evaluation of both table kinds).
#[inline(always)]
pub(crate) fn horner_taps<C>(coeffs: &TapRows<C>, degree: usize, u: f32, out: &mut [C; MAX_WIDTH])
where
    C: Copy + core::ops::Add<Output = C> + core::ops::Mul<f32, Output = C>,
{
    let v = 2.0 * u - 1.0;
    *out = coeffs[degree];
    for p in (0..degree).rev() {
        let c = &coeffs[p];
        for t in 0..MAX_WIDTH {
            out[t] = out[t] * v + c[t];
        }
    }
}

/// Tap `t`'s weight at offset `u`, in f64 from the stored coefficients.
pub(crate) fn horner_value<T: FitValue>(
    coeffs: &TapRows<T::Stored>,
    degree: usize,
    t: usize,
    u: f64,
) -> T {
    let v = 2.0 * u - 1.0;
    let mut acc = T::widen(coeffs[degree][t]);
    for p in (0..degree).rev() {
        acc = acc * v + T::widen(coeffs[p][t]);
    }
    acc
}

/// The degree-`degree` Chebyshev interpolant of `f` on u in [0, 1] (at the Chebyshev points of
/// the first kind), as monomial coefficients in `v = 2u - 1`.
pub(crate) fn chebyshev_fit<T: FitValue>(
    degree: usize,
    f: impl Fn(f64) -> T,
) -> [T; MAX_DEGREE + 1] {
    let mut vals = [[T::zero(); 1]; MAX_DEGREE + 1];
    for (j, v) in vals.iter_mut().enumerate().take(degree.min(MAX_DEGREE) + 1) {
        v[0] = f(chebyshev_node(degree, j));
    }
    chebyshev_columns(1, degree, &mut vals);
    vals.map(|v| v[0])
}

/// The Chebyshev node `u_j = (cos(pi (j + 1/2) / (degree + 1)) + 1) / 2` of a degree's
/// interpolant, `j = 0..=degree`.
pub(crate) fn chebyshev_node(degree: usize, j: usize) -> f64 {
    let n = degree.min(MAX_DEGREE) + 1;
    0.5 * (libm::cos(core::f64::consts::PI * (j as f64 + 0.5) / n as f64) + 1.0)
}

/// The Chebyshev interpolants of taps `0..width` through their values at the nodes
/// ([`chebyshev_node`]), in place: on entry `vals[j][t]` is tap t's value at node j, on return
/// `vals[p][t]` its coefficient of `v^p`, `v = 2u - 1` (zero past `degree`). Column by column,
/// so no second array; the node cosines are computed once for all taps (what a per-view table
/// build pays for).
pub(crate) fn chebyshev_columns<T: FitValue, const W: usize>(
    width: usize,
    degree: usize,
    vals: &mut [[T; W]; MAX_DEGREE + 1],
) {
    let degree = degree.min(MAX_DEGREE);
    let n = degree + 1;
    let mut cosines = [[0.0f64; MAX_DEGREE + 1]; MAX_DEGREE + 1];
    for (j, row) in cosines.iter_mut().enumerate().take(n) {
        let theta = core::f64::consts::PI * (j as f64 + 0.5) / n as f64;
        for (m, c) in row.iter_mut().enumerate().take(n) {
            *c = libm::cos(m as f64 * theta);
        }
    }
    for t in 0..width.min(W) {
        let mut cheb = [T::zero(); MAX_DEGREE + 1];
        for (j, cos_j) in cosines.iter().enumerate().take(n) {
            let fv = vals[j][t];
            for (c, &cos) in cheb.iter_mut().zip(cos_j).take(n) {
                *c = *c + fv * cos;
            }
        }
        for (m, c) in cheb.iter_mut().enumerate().take(n) {
            *c = *c * (if m == 0 { 1.0 } else { 2.0 } / n as f64);
        }
        let mono = chebyshev_to_monomial(&cheb, degree);
        for (row, m) in vals.iter_mut().zip(mono) {
            row[t] = m;
        }
    }
}

/// Converts Chebyshev coefficients `c[0..=degree]` to monomial coefficients.
fn chebyshev_to_monomial<T: FitValue>(
    c: &[T; MAX_DEGREE + 1],
    degree: usize,
) -> [T; MAX_DEGREE + 1] {
    let mut out = [T::zero(); MAX_DEGREE + 1];
    // t_prev = T_{m-1}, t_cur = T_m as monomial coefficient arrays.
    let mut t_prev = [0.0f64; MAX_DEGREE + 1];
    let mut t_cur = [0.0f64; MAX_DEGREE + 1];
    t_prev[0] = 1.0;
    out[0] = out[0] + c[0];
    if degree == 0 {
        return out;
    }
    t_cur[1] = 1.0;
    for p in 0..=degree {
        out[p] = out[p] + c[1] * t_cur[p];
    }
    for m in 2..=degree {
        let mut next = [0.0f64; MAX_DEGREE + 1];
        for p in 0..=degree {
            let up = if p > 0 { 2.0 * t_cur[p - 1] } else { 0.0 };
            next[p] = up - t_prev[p];
        }
        for p in 0..=degree {
            out[p] = out[p] + c[m] * next[p];
        }
        t_prev = t_cur;
        t_cur = next;
    }
    out
}

impl crate::kernel::view::TapValues for KernelTable {
    fn taps(&self) -> usize {
        self.width
    }
    fn tap_value(&self, t: usize, u: f64) -> num_complex::Complex64 {
        num_complex::Complex64::new(self.value(t, u), 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::super::KernelFamily;
    use super::*;

    fn es(w: usize) -> KernelShape {
        KernelShape {
            family: KernelFamily::ExpSemicircle,
            width: w,
            beta: 2.3 * w as f64,
        }
    }

    #[test]
    fn classic_kernels_are_exact() {
        let tent = KernelShape {
            family: KernelFamily::Trilinear,
            width: 2,
            beta: 0.0,
        };
        let (t, err) = KernelTable::fit_to(&tent, 1e-7).unwrap();
        assert!(err < 1e-7 && t.degree() == 1);
        let mut w = [0.0; MAX_WIDTH];
        t.weights(0.25, &mut w);
        assert!((w[0] - 0.25).abs() < 1e-7 && (w[1] - 0.75).abs() < 1e-7);
    }

    #[test]
    fn es_table_matches_kernel() {
        // The fit is limited by the square-root edge of the ES kernel (amplitude ~e^-beta) and,
        // for wide kernels, by f32 coefficients.
        for width in [4, 7, 10] {
            let shape = es(width);
            let (t, err) = KernelTable::fit_to(&shape, 1e-9).unwrap();
            let bound = (0.5 * libm::exp(-shape.beta)).max(5e-8);
            assert!(err < bound, "w={width} err={err}");
            let ev = Evaluator::new(&shape).unwrap();
            let mut w = [0.0; MAX_WIDTH];
            t.weights(0.3, &mut w);
            for (tap, wt) in w.iter().enumerate().take(width) {
                let exact = ev.value(tap_argument(width, tap, 0.3f32 as f64));
                assert!((*wt as f64 - exact).abs() < 1e-6, "w={width} tap={tap}");
            }
        }
    }

    #[test]
    fn transform_of_tent_is_sinc_squared() {
        let tent = KernelShape {
            family: KernelFamily::Trilinear,
            width: 2,
            beta: 0.0,
        };
        let t = KernelTable::fit(&tent, 1).unwrap().transform();
        for xi in [0.0, 0.1, 0.37] {
            let x: f64 = core::f64::consts::PI * xi;
            let exact = if xi == 0.0 {
                1.0
            } else {
                (libm::sin(x) / x).powi(2)
            };
            assert!((t.at(xi) - exact).abs() < 1e-6, "xi={xi}");
        }
    }

    #[test]
    fn bad_shapes_are_errors() {
        assert_eq!(KernelTable::fit(&es(0), 4), Err(Error::InvalidKernel));
        assert_eq!(KernelTable::fit(&es(17), 4), Err(Error::InvalidKernel));
        let mut bad = es(4);
        bad.beta = f64::NAN;
        assert_eq!(KernelTable::fit(&bad, 4), Err(Error::InvalidKernel));
    }
}
