//! Slice extraction with per-view kernels: the exponential depth cue's complex per-axis
//! weights (least squares or the continued kernel), the paper's widened filter, and real
//! kernels wider than 8 taps.
//!
//! The kernels are fvr-core's own [`AxisKernel`]s (`ComplexTable` or `KernelTable`, one
//! per axis, widths up to 16 that may differ per axis), evaluated by their own `weights`
//! (the same f32 Horner loop fvr-core runs, so the weights are bitwise fvr-core's). What is
//! vectorised is everything else, as in the plain path ([`crate::slice`]):
//!
//! - **setup** per point ([`TableSetup::fast_setup`]): tap starts and offsets, the y and z
//!   storage offsets of up to 16 taps in two `i32x8`, the period signs (applied only when a
//!   tap actually wraps, which the sign mask says at once);
//! - **accumulation** ([`crate::slice::window_taps`]): the `wx` x taps of a point are
//!   contiguous, so each `(z, y)` tap pair is `NV` unaligned vector loads (`wx <= 4`: one
//!   f32x8; `<= 8`: one f32x16; `<= 12`: three f32x8; `<= 16`: two f32x16). A complex y weight
//!   costs two real FMAs per vector into two accumulators (`A += row re(w)`, `B += row
//!   im(w)`), joined once per z plane as `A + i B` and multiplied by the complex z weight;
//!   the x weights are applied in one lane-wise complex dot product at the end;
//! - points the fast path declines (x taps mirrored through kx = 0 or past Mx/2, loads near
//!   the end of the spectrum) take the general path over the same taps ([`TableSetup::point`]
//!   + [`crate::slice::evaluate`]), SIMD where the x taps fit a 16-lane window.
//!
//! Flip rule (fvr-core's `Interpolator::at`): kx is wrapped into [-1/2, 1/2] (one x period
//! sign per unit shift), then `Q(k) = conj Q(-k)` brings it to kx >= 0 with the *same*
//! complex kernels (the cue's imaginary shift is along V for k and -k alike). Mirrored x taps
//! read `G(-j)` with conjugated weights and the part's sum is conjugated.

use crate::simd::Vector;
use crate::slice::{
    evaluate, fold_x, point_frequency, point_multiplier, skipped, walk_along_up, walk_block,
    window_taps, BlockOut, Part, PointFix, PointTaps, TapWeight, Weight, CHUNK,
};
use fvr_core::kernel::table::MAX_WIDTH;
use fvr_core::slice::AxisKernel;
use fvr_core::Spectrum;
use num_complex::Complex32;
use wide::i32x8;

/// The per-view constants of a kernel-table slice: the three axes' kernels and the grid.
pub struct TableSetup<'t, A: AxisKernel<Offset = f32>> {
    axes: [&'t A; 3],
    widths: [usize; 3],
    grid: [i64; 3],
    log2: [u32; 3],
    negative: [bool; 3],
    stride: [usize; 3],
    fits_i32: bool,
    /// The largest y offset plus the largest z offset any tap can have.
    max_yz: usize,
    /// Per axis and vector of 8 taps: all ones in the lanes of real taps (`t < width`).
    keep: [[i32x8; 2]; 3],
}

/// A fast-path point after its setup. Its existence certifies [`window_taps`]'s contract for
/// any spectrum of at least `len` floats (only [`TableSetup::fast_setup`] makes one).
#[derive(Clone, Copy, Debug)]
pub struct TableTaps<W> {
    pub(crate) base: usize,
    pub(crate) len: usize,
    pub(crate) yo: [i32; MAX_WIDTH],
    pub(crate) zo: [i32; MAX_WIDTH],
    pub(crate) yw: [W; MAX_WIDTH],
    pub(crate) zw: [W; MAX_WIDTH],
    pub(crate) wx: [W; MAX_WIDTH],
    pub(crate) flip: bool,
    pub(crate) sign: f32,
}

impl<W: TapWeight> Default for TableTaps<W> {
    fn default() -> Self {
        TableTaps {
            base: 0,
            len: 0,
            yo: [0; MAX_WIDTH],
            zo: [0; MAX_WIDTH],
            yw: [W::zero(); MAX_WIDTH],
            zw: [W::zero(); MAX_WIDTH],
            wx: [W::zero(); MAX_WIDTH],
            flip: false,
            sign: 1.0,
        }
    }
}

/// The x vector layout a width needs: `(vector floats, vectors)` as dispatched by the caller.
pub fn x_layout(wx: usize) -> (usize, usize) {
    match wx {
        0..=4 => (8, 1),
        5..=8 => (16, 1),
        9..=12 => (8, 3),
        _ => (16, 2),
    }
}

impl<'t, A: AxisKernel<Offset = f32>> TableSetup<'t, A>
where
    A::W: TapWeight,
{
    /// Constants for `spectrum` with the per-axis kernels `axes` (x, y, z).
    pub fn new(spectrum: &Spectrum, axes: [&'t A; 3]) -> Self {
        let plan = spectrum.plan();
        let g = plan.grid();
        let row = spectrum.row_len();
        let signs = spectrum.period_signs();
        let stride = [2, 2 * row, 2 * row * g[1]];
        TableSetup {
            axes,
            widths: [axes[0].width(), axes[1].width(), axes[2].width()],
            grid: [g[0] as i64, g[1] as i64, g[2] as i64],
            log2: [
                g[0].trailing_zeros(),
                g[1].trailing_zeros(),
                g[2].trailing_zeros(),
            ],
            negative: [signs[0] < 0.0, signs[1] < 0.0, signs[2] < 0.0],
            stride,
            fits_i32: 2 * spectrum.data().len() + 64 < i32::MAX as usize,
            max_yz: stride[1] * (g[1] - 1) + stride[2] * (g[2] - 1),
            keep: [0, 1, 2].map(|d| {
                let w = axes[d].width() as i32;
                [0, 1].map(|h| {
                    i32x8::new([0, 1, 2, 3, 4, 5, 6, 7].map(|t| if 8 * h + t < w { -1 } else { 0 }))
                })
            }),
        }
    }

    /// Taps per axis.
    pub fn widths(&self) -> [usize; 3] {
        self.widths
    }

    /// Storage offsets (floats) of taps `start..start + 16` of axis `d` (1 or 2) and the mask
    /// of the taps (below the width) whose period sign is -1.
    #[inline(always)]
    fn offsets(&self, d: usize, start: i64) -> ([i32; MAX_WIDTH], u32) {
        let m = self.grid[d] as i32;
        let w = self.widths[d];
        let mut out = [0i32; MAX_WIDTH];
        let mut neg = 0u32;
        let lanes = i32x8::new([0, 1, 2, 3, 4, 5, 6, 7]);
        let odd = i32x8::splat(if self.negative[d] { 1 } else { 0 });
        for h in 0..w.div_ceil(8) {
            let j = i32x8::splat(start as i32 + 8 * h as i32) + lanes;
            let off = (j & i32x8::splat(m - 1)) * i32x8::splat(self.stride[d] as i32);
            let q = (j + i32x8::splat(m / 2)) >> self.log2[d];
            let keep = self.keep[d][h.min(1)];
            let sign = ((q & odd) << 31u32) & keep;
            neg |= sign.to_bitmask() << (8 * h);
            out[8 * h..8 * h + 8].copy_from_slice(&off.to_array());
        }
        (out, neg)
    }

    /// The largest of the first `w` offsets (non-negative by construction).
    #[inline(never)]
    fn max_offset(offsets: &[i32; MAX_WIDTH], w: usize) -> usize {
        offsets[..w.min(MAX_WIDTH)]
            .iter()
            .copied()
            .max()
            .unwrap_or(0)
            .max(0) as usize
    }

    /// The common case in one pass, or `false`: all x taps inside the stored half (no mirror,
    /// no wrap), every load of the `floats * nv`-float x window inside `data`.
    #[inline(always)]
    pub fn fast_setup(
        &self,
        data: &[f32],
        k: [f64; 3],
        window_floats: usize,
        out: &mut TableTaps<A::W>,
    ) -> bool {
        if !self.fits_i32 {
            return false;
        }
        let (k, flip, sign) = fold_x(k, self.negative[0]);
        let mut start = [0i64; 3];
        let mut u = [0.0f32; 3];
        for d in 0..3 {
            let p = self.grid[d] as f64 * k[d] - self.widths[d] as f64 * 0.5;
            let j0 = p.ceil();
            start[d] = j0 as i64;
            u[d] = (j0 - p) as f32;
        }
        if start[0] < 0 || start[0] + self.widths[0] as i64 - 1 > self.grid[0] / 2 {
            return false;
        }
        let (yo, yneg) = self.offsets(1, start[1]);
        let (zo, zneg) = self.offsets(2, start[2]);
        let base = 2 * start[0] as usize;
        // No y or z offset exceeds the last row's and the last plane's, so the window fits
        // whatever the taps when it fits there; only windows that reach past the last x
        // entry need their own offsets' maximum.
        if base + self.max_yz + window_floats > data.len()
            && base
                + Self::max_offset(&yo, self.widths[1])
                + Self::max_offset(&zo, self.widths[2])
                + window_floats
                > data.len()
        {
            return false;
        }
        self.axes[0].weights(u[0], &mut out.wx);
        self.axes[1].weights(u[1], &mut out.yw);
        self.axes[2].weights(u[2], &mut out.zw);
        if yneg != 0 {
            flip_signs(&mut out.yw, yneg);
        }
        if zneg != 0 {
            flip_signs(&mut out.zw, zneg);
        }
        out.base = base;
        out.len = data.len();
        out.yo = yo;
        out.zo = zo;
        out.flip = flip;
        out.sign = sign;
        true
    }
}

impl<'t, A: AxisKernel<Offset = f32>> TableSetup<'t, A>
where
    A::W: Weight,
{
    /// y or z taps for frequencies `mirror * (start + t)`: storage offsets and signed weights
    /// (conjugated for the mirrored part).
    fn axis(
        &self,
        d: usize,
        start: i64,
        w: &[A::W; MAX_WIDTH],
        mirror: i64,
        part: &mut Part<A::W>,
    ) {
        let m = self.grid[d];
        let n = self.widths[d];
        let (offset, weight) = if d == 1 {
            part.y_len = n;
            (&mut part.y_offset, &mut part.y_weight)
        } else {
            part.z_len = n;
            (&mut part.z_offset, &mut part.z_weight)
        };
        for t in 0..n {
            let j = mirror * (start + t as i64);
            let q = (j + m / 2) >> self.log2[d];
            let r = (j & (m - 1)) as usize;
            offset[t] = r * self.stride[d];
            let wt = if self.negative[d] && q & 1 != 0 {
                w[t].signed(-1.0)
            } else {
                w[t]
            };
            weight[t] = if mirror < 0 { wt.conj() } else { wt };
        }
    }

    /// The taps of the point at frequency `k`, fvr-core's `Interpolator::at` decomposed:
    /// `Q(k) = sign * flip?(direct + conj mirrored)`.
    pub fn point(&self, k: [f64; 3], taps: &mut PointTaps<A::W>) -> PointFix {
        let (k, flip, sign) = fold_x(k, self.negative[0]);
        let mut start = [0i64; 3];
        let mut weights = [[A::W::default(); MAX_WIDTH]; 3];
        for d in 0..3 {
            let p = self.grid[d] as f64 * k[d] - self.widths[d] as f64 * 0.5;
            let j0 = p.ceil();
            start[d] = j0 as i64;
            self.axes[d].weights((j0 - p) as f32, &mut weights[d]);
        }
        let mx = self.grid[0];
        let (dp, mp) = (&mut taps.direct, &mut taps.mirrored);
        dp.x_len = 0;
        mp.x_len = 0;
        for t in 0..self.widths[0] {
            let j = start[0] + t as i64;
            let q = (j + mx / 2 - 1) >> self.log2[0];
            let f = j - (q << self.log2[0]);
            let wt = if self.negative[0] && q & 1 != 0 {
                weights[0][t].signed(-1.0)
            } else {
                weights[0][t]
            };
            if f >= 0 {
                dp.x_index[dp.x_len] = f as usize;
                dp.x_weight[dp.x_len] = wt;
                dp.x_len += 1;
            } else {
                mp.x_index[mp.x_len] = (-f) as usize;
                mp.x_weight[mp.x_len] = wt.conj();
                mp.x_len += 1;
            }
        }
        if dp.x_len > 0 {
            self.axis(1, start[1], &weights[1], 1, dp);
            self.axis(2, start[2], &weights[2], 1, dp);
        }
        if mp.x_len > 0 {
            self.axis(1, start[1], &weights[1], -1, mp);
            self.axis(2, start[2], &weights[2], -1, mp);
        }
        PointFix { flip, sign }
    }
}

/// Negates the weights of the taps whose bit is set in `mask`.
#[inline(never)]
fn flip_signs<W: TapWeight>(w: &mut [W; MAX_WIDTH], mask: u32) {
    for (t, x) in w.iter_mut().enumerate() {
        if mask >> t & 1 != 0 {
            *x = x.signed(-1.0);
        }
    }
}

/// The value of a fast-path point of `data` (a spectrum at least as long as the one its
/// setup checked).
#[inline(always)]
pub fn table_finish<W: Weight, V: Vector, const NV: usize>(
    data: &[f32],
    widths: [usize; 3],
    p: &TableTaps<W>,
) -> Complex32 {
    assert!(
        data.len() >= p.len,
        "table taps checked for a longer spectrum"
    );
    // SAFETY: `p` came from `TableSetup::fast_setup` with `window_floats = V::FLOATS * NV`
    // on a spectrum of `p.len <= data.len()` floats, which checked `base + max z offset + max
    // y offset (over the axes' widths) + V::FLOATS * NV <= p.len`; offsets are masked row
    // indices times positive strides, non-negative and within i32.
    #[allow(unsafe_code)]
    let acc = unsafe {
        window_taps::<W, V, NV>(
            data, p.base, &p.zo, &p.zw, widths[2], &p.yo, &p.yw, widths[1],
        )
    };
    let v = W::dot_lanes(&acc, &p.wx);
    let v = if p.flip { v.conj() } else { v };
    v * p.sign
}

/// Fills the block `o` of every channel of `datas` with the slice interpolated by the kernels
/// of `setup`: `V`, `NV` the x window layout of the x width ([`x_layout`]).
pub(crate) fn fill_block_tables<A, V: Vector, const NV: usize>(
    setup: &TableSetup<A>,
    datas: &[&[f32]],
    camera: &fvr_core::Camera,
    o: BlockOut,
) where
    A: AxisKernel<Offset = f32>,
    A::W: Weight,
{
    let inv_lu = 1.0 / camera.lu as f64;
    let Some(&first) = datas.first() else {
        return;
    };
    let widths = setup.widths;
    let mut taps = PointTaps {
        direct: Part::<A::W>::empty(),
        mirrored: Part::<A::W>::empty(),
    };
    const HALF: usize = CHUNK / 2;
    let mut fast = [TableTaps::<A::W>::default(); HALF];
    let mut slot = [0usize; HALF];
    let mut mul = [Complex32::new(1.0, 0.0); HALF];
    let out = o.out;
    let tail = o.tail;
    let along_up = walk_along_up(camera);
    walk_block(camera, along_up, o.cols.clone(), o.stride, HALF, |pts| {
        let mut n = 0;
        for p in pts {
            let k = point_frequency(camera, p.a as f64 * inv_lu, p.sv);
            if skipped(&o.band, k, out, o.chan, p.at, tail) {
                continue;
            }
            let m = point_multiplier(o.pu, o.pv, &o.shade, p, k);
            if setup.fast_setup(first, k, V::FLOATS * NV, &mut fast[n]) {
                slot[n] = p.at;
                mul[n] = m;
                n += 1;
            } else {
                let fix = setup.point(k, &mut taps);
                for (c, data) in datas.iter().enumerate() {
                    let v = evaluate::<A::W, 4>(data, &taps);
                    let v = (if fix.flip { v.conj() } else { v }) * fix.sign;
                    out[c * o.chan + p.at] = v * m;
                }
            }
        }
        for (c, data) in datas.iter().enumerate() {
            let chan = &mut out[c * o.chan..];
            for ((t, &at), m) in fast[..n].iter().zip(&slot[..n]).zip(&mul[..n]) {
                chan[at] = table_finish::<A::W, V, NV>(data, widths, t) * m;
            }
        }
    });
}
