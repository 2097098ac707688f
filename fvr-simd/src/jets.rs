//! Slice extraction for the linear and Taylor depth cues, vectorised: fvr-core's
//! `JetInterpolator` sum, whose weights are jets (truncated power series `sum_m c_m e^m` in
//! the cue's depth variable, complex coefficients, `L` of them) and whose value is a jet.
//!
//! In: a spectrum, the view's three [`fvr_core::slice::JetView`] axes (fvr-core's
//! per-coefficient tables), a fast-path point's taps from
//! [`crate::cued::TableSetup::fast_setup`] (the same setup as the exponential
//! cue's, period signs and conjugation applied coefficient-wise). Out: the jet
//! `Q(k) = sum_{x,y,z} q w_x w_y w_z`, the products truncated after `L` coefficients.
//!
//! The sum runs as the complex-weight one does ([`crate::cued`]), once per coefficient where
//! a coefficient is needed, and the truncated products where the axes meet:
//! - per `(z, y)` tap row: `NV` vector loads, then for each coefficient m of the y weight two
//!   real FMAs per vector into the pair `(A_m, B_m)` (`2 L` FMAs per vector, the loads shared);
//! - per z plane: `Y_m = A_m + i B_m`, and `Z_{m+j} += Y_m wz_j` for `m + j < L`;
//! - at the end, per x coefficient j, the lane-wise dot products `Q_{m+j} += Z_m . wx_j`.
//!
//! Points the fast path declines (x taps through kx = 0 or past Mx/2, loads near the end of
//! the spectrum: a few percent of a slice) are left to fvr-core's interpolator by the caller.

use crate::cued::TableTaps;
use crate::lsq::{CueTable, LsAxis};
use crate::simd::Vector;
use crate::slice::{TapWeight, Weight};
use fvr_core::kernel::table::MAX_WIDTH;
use fvr_core::plan::Weights;
use fvr_core::slice::{jet_weights, AxisKernel, Jet, JetAxis, JET_LEN};
use fvr_core::{Error, Plan};
use num_complex::Complex32;

/// One axis of a jet cue twice over: fvr-core's [`JetAxis`] (for the points the fast path
/// declines) and the same coefficients as [`CueTable`]s, whose vector Horner gives the fast
/// path's weights.
#[derive(Clone, Copy, Debug)]
pub struct JetTables {
    /// fvr-core's axis.
    pub axis: JetAxis,
    tables: [CueTable; JET_LEN],
}

impl JetTables {
    /// The fast tables of `axis`.
    pub fn new(axis: JetAxis) -> JetTables {
        JetTables {
            tables: core::array::from_fn(|m| CueTable::from_complex(axis.table(m))),
            axis,
        }
    }

    /// The three axes of a view along the unit `dir` for the jet variable `scale * t`, `len`
    /// coefficients (fvr-core's [`Plan::jet_axes`]). Least-squares weights are solved by
    /// [`LsAxis`] (its view-independent part cached in `cache`, as for the exponential cue):
    /// fvr-core's tables to f64 summation order at a fraction of the time; kernel weights
    /// come from fvr-core.
    pub fn for_view(
        plan: &Plan,
        cache: &mut Vec<LsAxis>,
        dir: [f64; 3],
        scale: f64,
        len: usize,
    ) -> Result<[JetTables; 3], Error> {
        if plan.weights() != Weights::LeastSquares {
            let axes = plan.jet_axes(dir, scale, len)?;
            return Ok(axes.map(JetTables::new));
        }
        let len = len.clamp(1, JET_LEN);
        let fit = plan.fit_target();
        let start = plan.table().degree();
        // Coefficients past `len`: zero weights (fvr-core's blank tables).
        let blank = CueTable::from_complex(&fvr_core::kernel::view::ComplexTable::scaled(
            plan.table(),
            num_complex::Complex64::new(0.0, 0.0),
        ));
        let mut out = Vec::with_capacity(3);
        for d in 0..3 {
            let sys = crate::lsq::cached(cache, plan, plan.jet_width(d, len), d)?;
            let mut tables = [blank; JET_LEN];
            for (m, t) in tables.iter_mut().enumerate().take(len) {
                *t = sys.jet_table(scale * dir[d], m, start, fit)?;
            }
            let axis = JetAxis::new(tables.map(|t| t.to_complex()), len);
            out.push(JetTables { axis, tables });
        }
        Ok([out[0], out[1], out[2]])
    }
}

/// A [`JetTables`] read as jets of `L >= len` coefficients (the ones past its `len` zero): the
/// fast path's axis kernel for the linear and Taylor cues.
#[derive(Clone, Copy, Debug)]
pub struct JetCue<'a, const L: usize>(pub &'a JetTables);

impl<const L: usize> AxisKernel for JetCue<'_, L> {
    type W = Jet<L>;
    type Offset = f32;
    #[inline]
    fn width(&self) -> usize {
        self.0.tables[0].width()
    }
    #[inline(always)]
    fn weights(&self, u: f32, out: &mut [Jet<L>; MAX_WIDTH]) {
        jet_weights(&self.0.tables, self.0.axis.len(), u, out)
    }
}

impl<const L: usize> TapWeight for Jet<L> {
    #[inline(always)]
    fn zero() -> Jet<L> {
        Jet::ZERO
    }
    #[inline(always)]
    fn signed(self, s: f32) -> Jet<L> {
        Jet(self.0.map(|c| c * s))
    }
    #[inline(always)]
    fn conj(self) -> Jet<L> {
        <Jet<L> as fvr_core::slice::Weight>::conj(self)
    }
}

/// The jet value of a fast-path point of `data` (a spectrum at least as long as the one its
/// setup checked), with `widths` the axes' tap counts and rows of `NV` vectors `V`
/// ([`crate::cued::x_layout`] of the x width).
#[inline(always)]
pub fn jet_finish<V: Vector, const L: usize, const NV: usize>(
    data: &[f32],
    widths: [usize; 3],
    p: &TableTaps<Jet<L>>,
) -> Jet<L> {
    let (ny, nz) = (widths[1].min(MAX_WIDTH), widths[2].min(MAX_WIDTH));
    let mut acc = [[V::zero(); NV]; L];
    for iz in 0..nz {
        let zb = p.base + p.zo[iz] as usize;
        let mut a = [[V::zero(); NV]; L];
        let mut b = [[V::zero(); NV]; L];
        for iy in 0..ny {
            let at = zb + p.yo[iy] as usize;
            let wy = &p.yw[iy].0;
            for k in 0..NV {
                // Checked: a short slice loads zeros (the setup already checked the bounds).
                let row = V::load(data.get(at + V::FLOATS * k..).unwrap_or(&[]));
                for m in 0..L {
                    Complex32::fma_pair(&mut a[m][k], &mut b[m][k], row, wy[m]);
                }
            }
        }
        let wz = &p.zw[iz].0;
        for m in 0..L {
            for k in 0..NV {
                let plane = Complex32::join(a[m][k], b[m][k]);
                for j in 0..L - m {
                    acc[m + j][k] = Complex32::fma(acc[m + j][k], plane, wz[j]);
                }
            }
        }
    }
    let mut out = Jet::<L>::ZERO;
    for j in 0..L {
        let wx: [Complex32; MAX_WIDTH] = core::array::from_fn(|t| p.wx[t].0[j]);
        for m in 0..L - j {
            out.0[m + j] += Complex32::dot_lanes(&acc[m], &wx);
        }
    }
    let out = if p.flip { out.conj() } else { out };
    out.signed(p.sign)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cued::TableSetup;
    use fvr_core::phantom::{demo_blobs, sample};
    use fvr_core::slice::JetInterpolator;
    use fvr_core::{Background, Plan, PlanRequest};
    use wide::{f32x16, f32x8};

    /// Every fast point of a few directions and widths, with this crate's tables
    /// ([`JetTables::for_view`]), equals fvr-core's scalar jet interpolation with its own
    /// ([`Plan::jet_axes`]) to f32 rounding, coefficient by coefficient.
    #[test]
    fn fast_jets_match_the_scalar_interpolator() {
        let dims = [16, 16, 16];
        let mut volume = vec![0.0f32; 16 * 16 * 16];
        sample(dims, &demo_blobs(dims), &mut volume).unwrap();
        for eps in [1e-2, 1e-4, 1e-6] {
            let plan = Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap();
            let mut buf = vec![num_complex::Complex32::new(0.0, 0.0); plan.spectrum_len()];
            let mut scratch =
                vec![num_complex::Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
            let spec = fvr_core::prepare(
                &plan,
                &volume,
                Background::Value(0.0),
                &mut buf,
                &mut scratch,
            )
            .unwrap();
            let data: &[f32] = bytemuck::cast_slice(spec.data());
            for dir in [[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.48, -0.6, 0.64]] {
                let axes = plan.jet_axes(dir, -0.05, 3).unwrap();
                let mine = JetTables::for_view(&plan, &mut Vec::new(), dir, -0.05, 3).unwrap();
                let views = [
                    JetCue::<3>(&mine[0]),
                    JetCue::<3>(&mine[1]),
                    JetCue::<3>(&mine[2]),
                ];
                let setup = TableSetup::new(&spec, [&views[0], &views[1], &views[2]]);
                let interp = JetInterpolator::new(&spec, [&axes[0], &axes[1], &axes[2]]);
                let widths = setup.widths();
                let mut taps = TableTaps::<Jet<3>>::default();
                let (mut fast, mut worst) = (0, 0.0f32);
                for i in 0..400 {
                    let t = i as f64 * 0.618_034;
                    let k = [
                        (t.fract() - 0.5) * 0.9,
                        ((t * 1.7).fract() - 0.5) * 0.9,
                        ((t * 2.3).fract() - 0.5) * 0.9,
                    ];
                    let floats = crate::cued::x_layout(widths[0]);
                    if !setup.fast_setup(data, k, floats.0 * floats.1, &mut taps) {
                        continue;
                    }
                    fast += 1;
                    let got = match floats {
                        (8, 1) => jet_finish::<f32x8, 3, 1>(data, widths, &taps),
                        (16, 1) => jet_finish::<f32x16, 3, 1>(data, widths, &taps),
                        (8, 3) => jet_finish::<f32x8, 3, 3>(data, widths, &taps),
                        _ => jet_finish::<f32x16, 3, 2>(data, widths, &taps),
                    };
                    let want = interp.at(k);
                    let scale = want.c[..3].iter().map(|c| c.norm()).fold(1e-3f32, f32::max);
                    for m in 0..3 {
                        worst = worst.max((got.0[m] - want.c[m]).norm() / scale);
                    }
                }
                assert!(
                    fast > 200,
                    "eps {eps:e} dir {dir:?}: only {fast} fast points"
                );
                assert!(worst < 2e-5, "eps {eps:e} dir {dir:?}: {worst:.2e}");
            }
        }
    }
}
