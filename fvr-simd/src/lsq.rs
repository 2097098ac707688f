//! The exponential cue's per-view least-squares weights, built fast.
//!
//! fvr-core builds them per view and axis (`Plan::exponential_table` ->
//! `kernel::least_squares::AxisSystem::complex_table`): for each offset u it needs (7 probes +
//! `degree + 1` Chebyshev nodes per degree tried) it sums, over the axis's sample positions x,
//! `c(x) exp(-a x) exp(-2 pi i s_t x / M)` for every tap t, evaluating the deapodization `c`
//! (a 32-term Clenshaw sum), the target and two `sincos` per position, and then solves with
//! the Cholesky factor of the (view-independent) normal matrix. At N = 128, eps = 1e-6,
//! R N = 2 that is 0.6 ms per view on one core (the `cues` example), an eighth of a plain
//! view.
//!
//! Here the same least-squares problem is solved with the view-independent parts kept across
//! views ([`LsAxis`], cached per axis and width in the renderer): fvr-core's [`AxisSystem`]
//! (positions, `c(x)`, Cholesky factor) and beside it the tap exponentials
//! `E_t(x) = exp(2 pi i t x / M)`. Per view only `h(x) = c(x) exp(-a x)` is formed once; per
//! offset one `sincos` per position gives `g(x) = h(x) exp(-2 pi i (w/2 - u) x / M)`, and the
//! right-hand side `b_t = sum_x g(x) E_t(x)` is `w` dot products in `f64x4`. Everything else
//! is fvr-core's own code ([`AxisSystem::solve_normal`], [`AxisSystem::table_of`]: the degree
//! rule, the nodes, the Chebyshev to monomial conversion, the f32 rounding), so the table is
//! fvr-core's up to the f64 summation order of `b` (the weights agree to ~1e-15 relative; the
//! f32 coefficients to their last bit, occasionally one ulp). The result is a [`CueTable`], an
//! [`AxisKernel`] with a vector Horner.

use fvr_core::kernel::deapod::Deapodization;
use fvr_core::kernel::least_squares::AxisSystem;
use fvr_core::kernel::table::{MAX_DEGREE, MAX_WIDTH};
use fvr_core::kernel::view::{ComplexTable, TapValues};
use fvr_core::slice::AxisKernel;
use fvr_core::Error;
use num_complex::{Complex32, Complex64};
use wide::{f32x8, f64x4};

/// Positions per axis used in the sums: all of them up to this many, else evenly spaced
/// (fvr-core's `MAX_POSITIONS`).
const MAX_POSITIONS: usize = 256;

/// fvr-core's [`ComplexTable`] (per-tap polynomials in `v = 2u - 1` with complex f32
/// coefficients, which serve the error model's f64 values) with its coefficients split for
/// the vector Horner of [`AxisKernel::weights`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CueTable {
    table: ComplexTable,
    /// `split[p][h] = (re, im)` of the coefficients of `v^p` of taps `8h .. 8h + 8`.
    split: [[(f32x8, f32x8); 2]; MAX_DEGREE + 1],
}

impl CueTable {
    /// fvr-core's table with the same coefficients.
    pub fn to_complex(&self) -> ComplexTable {
        self.table
    }

    /// The table with `t`'s coefficients.
    pub fn from_complex(t: &ComplexTable) -> CueTable {
        let mut split = [[(f32x8::ZERO, f32x8::ZERO); 2]; MAX_DEGREE + 1];
        for (p, halves) in split.iter_mut().enumerate().take(t.degree() + 1) {
            for (h, v) in halves.iter_mut().enumerate() {
                let c = |i: usize| t.coefficient(p, 8 * h + i);
                *v = (
                    f32x8::new(core::array::from_fn(|i| c(i).re)),
                    f32x8::new(core::array::from_fn(|i| c(i).im)),
                );
            }
        }
        CueTable { table: *t, split }
    }

    /// Polynomial degree per tap.
    pub fn degree(&self) -> usize {
        self.table.degree()
    }

    /// The weight of tap `t` at offset `u`, in f64 from the stored coefficients.
    pub fn value(&self, t: usize, u: f64) -> Complex64 {
        self.table.value(t, u)
    }
}

impl TapValues for CueTable {
    fn taps(&self) -> usize {
        self.table.width()
    }
    fn tap_value(&self, t: usize, u: f64) -> Complex64 {
        self.table.value(t, u)
    }
}

impl AxisKernel for CueTable {
    type W = Complex32;
    type Offset = f32;
    fn width(&self) -> usize {
        self.table.width()
    }
    /// Horner in `v = 2u - 1` with FMAs on `f32x8` vectors of 8 taps' real and imaginary
    /// parts (only the vectors the width needs), interleaved into `out` at the end. Taps from
    /// the width up to the next multiple of 8 are zero; later ones are left as they are.
    #[inline(always)]
    fn weights(&self, u: f32, out: &mut [Complex32; MAX_WIDTH]) {
        let v = f32x8::splat(2.0 * u - 1.0);
        let halves = self.table.width().div_ceil(8).min(2);
        let d = self.table.degree();
        let f: &mut [f32; 2 * MAX_WIDTH] = bytemuck::cast_mut(out);
        for h in 0..halves {
            let (mut re, mut im) = self.split[d][h];
            for p in (0..d).rev() {
                let (cr, ci) = self.split[p][h];
                re = re.mul_add(v, cr);
                im = im.mul_add(v, ci);
            }
            let (lo, hi) = crate::simd::interleave(re, im);
            f[16 * h..16 * h + 8].copy_from_slice(&lo.to_array());
            f[16 * h + 8..16 * h + 16].copy_from_slice(&hi.to_array());
        }
    }
}

/// The view-independent part of one axis's least-squares system: fvr-core's [`AxisSystem`]
/// (positions, deapodization, the Cholesky factor of the normal matrix, the degree rule) and
/// the per-position values the fast right-hand side reads.
pub struct LsAxis {
    system: AxisSystem,
    n: usize,
    m: f64,
    /// The deapodization the system was built for (axes of one plan may differ).
    deapod: Deapodization,
    /// Positions, padded with zero-weight entries to a multiple of 4.
    x: Vec<f64>,
    /// `E_t(x)`, real and imaginary parts, row t at `t * len`.
    e_re: Vec<f64>,
    e_im: Vec<f64>,
}

impl LsAxis {
    /// The system for `width` taps on an axis of `n` samples padded to `m`.
    pub fn new(width: usize, n: usize, m: usize, deapod: &Deapodization) -> Result<LsAxis, Error> {
        let system = AxisSystem::new(width, n, m, deapod)?;
        let positions = system.positions();
        let mf = m as f64;
        let len = positions.next_multiple_of(4);
        let mut x = vec![0.0; len];
        for (i, xi) in x.iter_mut().enumerate().take(positions) {
            *xi = system.position(i);
        }
        let mut e_re = vec![0.0; width * len];
        let mut e_im = vec![0.0; width * len];
        let tau = 2.0 * core::f64::consts::PI;
        for t in 0..width {
            for i in 0..positions {
                let (s, co) = libm::sincos(tau * t as f64 * x[i] / mf);
                e_re[t * len + i] = co;
                e_im[t * len + i] = s;
            }
        }
        Ok(LsAxis {
            system,
            n,
            m: mf,
            deapod: *deapod,
            x,
            e_re,
            e_im,
        })
    }

    /// Taps.
    pub fn width(&self) -> usize {
        self.system.width()
    }

    /// Samples on the axis.
    pub fn samples(&self) -> usize {
        self.n
    }

    /// Padded grid length of the axis.
    pub fn grid(&self) -> usize {
        self.m as usize
    }

    /// The least-squares weights at offset `u` for the per-position target values `h = c(x)
    /// T(x)`: the right-hand side `b_t = sum_x g(x) E_t(x)` in `f64x4`, then fvr-core's solve.
    fn solve(&self, h: &[f64], u: f64, out: &mut [Complex64; MAX_WIDTH]) {
        let w = self.width();
        let len = self.x.len();
        let tau = 2.0 * core::f64::consts::PI;
        let mut g_re = [0.0f64; MAX_POSITIONS];
        let mut g_im = [0.0f64; MAX_POSITIONS];
        for i in 0..len {
            let (s0, c0) = libm::sincos(-tau * (w as f64 * 0.5 - u) * self.x[i] / self.m);
            g_re[i] = c0 * h[i];
            g_im[i] = s0 * h[i];
        }
        let mut b = [Complex64::new(0.0, 0.0); MAX_WIDTH];
        let load = |v: &[f64], i: usize| f64x4::new([v[i], v[i + 1], v[i + 2], v[i + 3]]);
        for (t, bt) in b.iter_mut().enumerate().take(w) {
            let er = &self.e_re[t * len..][..len];
            let ei = &self.e_im[t * len..][..len];
            let (mut re, mut im) = (f64x4::ZERO, f64x4::ZERO);
            for i in (0..len).step_by(4) {
                let (gr, gi) = (load(&g_re, i), load(&g_im, i));
                let (xr, xi) = (load(er, i), load(ei, i));
                re = gr.mul_add(xr, re) - gi * xi;
                im = gr.mul_add(xi, im) + gi * xr;
            }
            *bt = Complex64::new(re.reduce_add(), im.reduce_add());
        }
        self.system.solve_normal(&b, out);
    }

    /// The table for the target `exp(-a x)` (fvr-core's `complex_table(a, degree, fit)`).
    pub fn table(&self, a: f64, start: usize, fit: f64) -> Result<CueTable, Error> {
        if !a.is_finite() {
            return Err(Error::InvalidCue);
        }
        Ok(self.table_for(&|x| libm::exp(-a * x), start, fit))
    }

    /// The table for the jet coefficient `(kappa x)^m / m!` of the linear and Taylor cues'
    /// depth weight `exp(kappa x)` (fvr-core's `AxisSystem::jet_table`).
    pub fn jet_table(
        &self,
        kappa: f64,
        m: usize,
        start: usize,
        fit: f64,
    ) -> Result<CueTable, Error> {
        if !kappa.is_finite() {
            return Err(Error::InvalidCue);
        }
        Ok(self.table_for(
            &fvr_core::kernel::least_squares::jet_target(kappa, m),
            start,
            fit,
        ))
    }

    /// The table for any real target `T(x)`, by fvr-core's degree rule and interpolation
    /// ([`AxisSystem::table_of`]) over this axis's fast solve.
    fn table_for(&self, target: &dyn Fn(f64) -> f64, start: usize, fit: f64) -> CueTable {
        let mut h = [0.0f64; MAX_POSITIONS];
        for i in 0..self.system.positions() {
            h[i] = self.system.deapodization_at(i) * target(self.x[i]);
        }
        let h = &h[..self.x.len()];
        CueTable::from_complex(
            &self
                .system
                .table_of(&|u, out| self.solve(h, u, out), start, fit),
        )
    }
}

/// The view-independent system of axis `d` for kernel width `width` from `cache`, built and
/// kept there on first use (the renderer's cache, shared by every cue that solves per view).
pub fn cached<'c>(
    cache: &'c mut Vec<LsAxis>,
    plan: &fvr_core::Plan,
    width: usize,
    d: usize,
) -> Result<&'c LsAxis, Error> {
    let (n, m) = (plan.dims()[d], plan.grid()[d]);
    let deapod = plan.deapodization(d);
    let i = match cache.iter().position(|s| {
        s.width() == width && s.samples() == n && s.grid() == m && s.deapod == *deapod
    }) {
        Some(i) => i,
        None => {
            cache.push(LsAxis::new(width, n, m, deapod)?);
            cache.len() - 1
        }
    };
    Ok(&cache[i])
}

#[cfg(test)]
mod tests {
    use super::*;
    use fvr_core::{Plan, PlanRequest};

    /// The fast build against fvr-core's `exponential_table`: same width and degree, weights
    /// equal to f32 roundoff at every offset.
    #[test]
    fn tables_match_core() {
        for (dims, eps, r) in [
            ([32, 32, 32], 1e-6, 2.0 / 32.0),
            ([40, 24, 30], 1e-4, 8.0 / 40.0),
        ] {
            let req = PlanRequest {
                max_extinction: r,
                ..PlanRequest::tolerance(eps)
            };
            let plan = Plan::new(dims, &req).unwrap();
            let fit = plan.fit_target();
            let dir = [0.31f64, -0.52, 0.79];
            let norm = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
            let widths = plan.exponential_widths(r, dir.map(|v| v / norm)).unwrap();
            for d in 0..3 {
                let a = r * dir[d] / norm;
                let want = plan.exponential_table(d, a, fit).unwrap();
                let sys =
                    LsAxis::new(widths[d], dims[d], plan.grid()[d], plan.deapodization(d)).unwrap();
                let got = sys.table(a, plan.table().degree(), fit).unwrap();
                assert_eq!(got.width(), want.width());
                assert_eq!(got.degree(), want.degree(), "axis {d}");
                let peak = (0..want.width())
                    .map(|t| want.value(t, 0.5).norm())
                    .fold(0.0, f64::max);
                for i in 0..=20 {
                    let u = i as f64 / 20.0;
                    for t in 0..want.width() {
                        let e = (got.value(t, u) - want.value(t, u)).norm() / peak;
                        assert!(e < 1e-6, "axis {d} tap {t} u {u}: {e:.2e}");
                    }
                }
            }
        }
    }
}
