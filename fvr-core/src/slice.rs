//! Stage 2, slice: spectrum + camera (+ per-view kernels) -> the central slice on the camera's
//! grid.
//!
//! In: a [`Spectrum`], a [`Camera`] and per-axis kernels. Out: `S(a, b) = Q((a/Lu) right +
//! (b/Lv) up)` for `a in 0..=Lu/2` and `b in [-Lv/2, Lv/2]` (the Hermitian half the image stage
//! needs, plus the row `b = +Lv/2` for its Nyquist average), where Q is the DTFT of the samples
//! (minus the background), evaluated by gridding:
//!
//! ```text
//! Q(k) ~= sum_j psi_x(Mx kx - jx) psi_y(My ky - jy) psi_z(Mz kz - jz) G(j)
//! ```
//!
//! over the `w_x w_y w_z` grid points nearest `M k` (the widths may differ per axis: a cued
//! view widens only the axes its depth shift needs). For plain FVR `psi = phi`, the real kernel the
//! spectrum was deapodized for; for the depth cues `psi` is a per-view kernel with complex or
//! jet-valued weights ([`Weight`], [`AxisKernel`]). Entries outside the stored half come from
//! the symmetries of G (see [`crate::spectrum`]): `G(-j) = conj G(j)` and the per-axis period
//! sign. Frequencies are formed in f64: in f32 the phase error `2 pi x dk` at the volume's edge
//! would already be ~1e-5 for N = 128.

use crate::camera::Camera;
use crate::error::{Buffer, Error};
use crate::kernel::table::{KernelTable, MAX_WIDTH};
use crate::kernel::view::ComplexTable;
use crate::spectrum::Spectrum;
use num_complex::Complex32;

/// Slice buffer length for a camera: `(Lu/2 + 1) * (Lv + 1)` complex values.
pub const fn slice_len(lu: usize, lv: usize) -> usize {
    (lu / 2 + 1) * (lv + 1)
}

/// The frequency index of slice row `ib` (`0..=Lv`): FFT order, then `+Lv/2` for row `Lv`.
pub fn row_frequency(ib: usize, lv: usize) -> i64 {
    if ib == lv {
        (lv / 2) as i64
    } else if ib < lv / 2 {
        ib as i64
    } else {
        ib as i64 - lv as i64
    }
}

/// A tap weight: real (plain FVR), complex (exponential cue) or a jet (linear and Taylor
/// cues). `Acc` is what a weighted sum of spectrum samples accumulates into.
pub trait Weight: Copy {
    /// The accumulator type.
    type Acc: Copy;
    /// The zero weight (a filler for unused taps).
    fn nothing() -> Self;
    /// The zero accumulator.
    fn zero() -> Self::Acc;
    /// `acc += w g` for a spectrum sample g.
    fn mac_sample(acc: &mut Self::Acc, w: Self, g: Complex32);
    /// `acc += w a` for an inner sum a.
    fn mac_inner(acc: &mut Self::Acc, w: Self, a: &Self::Acc);
    /// `a + b`.
    fn add(a: &Self::Acc, b: &Self::Acc) -> Self::Acc;
    /// The conjugate weight (for taps mirrored through the origin).
    fn conj(self) -> Self;
    /// The conjugate accumulator.
    fn conj_acc(a: &Self::Acc) -> Self::Acc;
    /// `w * s` for a sign `s = +-1`.
    fn signed(self, s: f32) -> Self;
    /// `a * s` for a sign `s = +-1`.
    fn signed_acc(a: &Self::Acc, s: f32) -> Self::Acc;
}

impl Weight for f32 {
    type Acc = Complex32;
    fn nothing() -> f32 {
        0.0
    }
    fn zero() -> Complex32 {
        Complex32::new(0.0, 0.0)
    }
    #[inline(always)]
    fn mac_sample(acc: &mut Complex32, w: f32, g: Complex32) {
        *acc += g * w;
    }
    #[inline(always)]
    fn mac_inner(acc: &mut Complex32, w: f32, a: &Complex32) {
        *acc += *a * w;
    }
    fn add(a: &Complex32, b: &Complex32) -> Complex32 {
        a + b
    }
    fn conj(self) -> f32 {
        self
    }
    fn conj_acc(a: &Complex32) -> Complex32 {
        a.conj()
    }
    fn signed(self, s: f32) -> f32 {
        self * s
    }
    fn signed_acc(a: &Complex32, s: f32) -> Complex32 {
        a * s
    }
}

impl Weight for Complex32 {
    type Acc = Complex32;
    fn nothing() -> Complex32 {
        Complex32::new(0.0, 0.0)
    }
    fn zero() -> Complex32 {
        Complex32::new(0.0, 0.0)
    }
    #[inline(always)]
    fn mac_sample(acc: &mut Complex32, w: Complex32, g: Complex32) {
        *acc += g * w;
    }
    #[inline(always)]
    fn mac_inner(acc: &mut Complex32, w: Complex32, a: &Complex32) {
        *acc += *a * w;
    }
    fn add(a: &Complex32, b: &Complex32) -> Complex32 {
        a + b
    }
    fn conj(self) -> Complex32 {
        Complex32::conj(&self)
    }
    fn conj_acc(a: &Complex32) -> Complex32 {
        a.conj()
    }
    fn signed(self, s: f32) -> Complex32 {
        self * s
    }
    fn signed_acc(a: &Complex32, s: f32) -> Complex32 {
        a * s
    }
}

/// Most coefficients a jet weight carries (Taylor order 8).
pub const JET_LEN: usize = crate::kernel::jet::MAX_ORDER + 1;

/// A truncated power series in the cue's depth variable with complex coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JetWeight {
    /// Coefficients; only the first `len` are used.
    pub c: [Complex32; JET_LEN],
    /// Number of coefficients.
    pub len: usize,
}

impl Weight for JetWeight {
    type Acc = JetWeight;
    fn nothing() -> JetWeight {
        <JetWeight as Weight>::zero()
    }
    fn zero() -> JetWeight {
        JetWeight {
            c: [Complex32::new(0.0, 0.0); JET_LEN],
            len: JET_LEN,
        }
    }
    #[inline(always)]
    fn mac_sample(acc: &mut JetWeight, w: JetWeight, g: Complex32) {
        for m in 0..w.len {
            acc.c[m] += w.c[m] * g;
        }
        acc.len = w.len;
    }
    #[inline(always)]
    fn mac_inner(acc: &mut JetWeight, w: JetWeight, a: &JetWeight) {
        let len = w.len.min(a.len);
        for m in 0..len {
            let mut s = Complex32::new(0.0, 0.0);
            for k in 0..=m {
                s += w.c[k] * a.c[m - k];
            }
            acc.c[m] += s;
        }
        acc.len = len;
    }
    fn add(a: &JetWeight, b: &JetWeight) -> JetWeight {
        let mut r = *a;
        for m in 0..JET_LEN {
            r.c[m] += b.c[m];
        }
        r.len = a.len.min(b.len);
        r
    }
    fn conj(self) -> JetWeight {
        let mut r = self;
        for c in r.c.iter_mut() {
            *c = c.conj();
        }
        r
    }
    fn conj_acc(a: &JetWeight) -> JetWeight {
        a.conj()
    }
    fn signed(self, s: f32) -> JetWeight {
        let mut r = self;
        for c in r.c.iter_mut() {
            *c *= s;
        }
        r
    }
    fn signed_acc(a: &JetWeight, s: f32) -> JetWeight {
        a.signed(s)
    }
}

/// The weights of one axis's taps as a function of the fractional offset.
pub trait AxisKernel {
    /// The weight type.
    type W: Weight;
    /// Taps per axis.
    fn width(&self) -> usize;
    /// All tap weights at offset `u` in [0, 1).
    fn weights(&self, u: f32, out: &mut [Self::W; MAX_WIDTH]);
}

impl AxisKernel for KernelTable {
    type W = f32;
    fn width(&self) -> usize {
        KernelTable::width(self)
    }
    #[inline]
    fn weights(&self, u: f32, out: &mut [f32; MAX_WIDTH]) {
        KernelTable::weights(self, u, out)
    }
}

impl AxisKernel for ComplexTable {
    type W = Complex32;
    fn width(&self) -> usize {
        ComplexTable::width(self)
    }
    #[inline]
    fn weights(&self, u: f32, out: &mut [Complex32; MAX_WIDTH]) {
        ComplexTable::weights(self, u, out)
    }
}

/// An axis of the linear or Taylor cue: one complex table per jet coefficient m, the weights
/// whose sum reproduces `(kappa x)^m / m!` along the axis.
#[derive(Clone, Copy, Debug)]
pub struct JetAxis {
    tables: [ComplexTable; JET_LEN],
    len: usize,
}

impl JetAxis {
    /// The axis with tables for coefficients `0..len` (all of one width).
    pub fn new(tables: [ComplexTable; JET_LEN], len: usize) -> JetAxis {
        JetAxis {
            tables,
            len: len.clamp(1, JET_LEN),
        }
    }
}

impl AxisKernel for JetAxis {
    type W = JetWeight;
    fn width(&self) -> usize {
        self.tables[0].width()
    }
    fn weights(&self, u: f32, out: &mut [JetWeight; MAX_WIDTH]) {
        let mut w = [Complex32::new(0.0, 0.0); MAX_WIDTH];
        for o in out.iter_mut() {
            o.len = self.len;
        }
        for m in 0..self.len {
            self.tables[m].weights(u, &mut w);
            for t in 0..MAX_WIDTH {
                out[t].c[m] = w[t];
            }
        }
    }
}

/// Fills `slice` (row-major, rows `0..=Lv` as in [`row_frequency`], `Lu/2 + 1` columns) with
/// `finish(Q(k), k)` for every grid frequency k, Q interpolated with the per-axis kernels.
pub fn extract<A: AxisKernel>(
    spectrum: &Spectrum,
    camera: &Camera,
    axes: [&A; 3],
    finish: impl Fn(&<A::W as Weight>::Acc, [f64; 3]) -> Complex32,
    slice: &mut [Complex32],
) -> Result<(), Error> {
    let (lu, lv) = (camera.lu, camera.lv);
    let cols = lu / 2 + 1;
    let needed = slice_len(lu, lv);
    if slice.len() < needed {
        return Err(Error::BufferSize {
            buffer: Buffer::Workspace,
            needed,
            got: slice.len(),
        });
    }
    let interp = Interpolator::new(spectrum, axes);
    for ib in 0..=lv {
        let fb = row_frequency(ib, lv);
        let row = &mut slice[ib * cols..][..cols];
        for (a, out) in row.iter_mut().enumerate() {
            let k = camera.frequency(a as i64, fb);
            *out = finish(&interp.at(k), k);
        }
    }
    Ok(())
}

/// Taps of one axis: where each sits in storage and its signed weight.
struct Taps<W> {
    index: [usize; MAX_WIDTH],
    weight: [W; MAX_WIDTH],
    len: usize,
}

impl<W: Weight> Taps<W> {
    fn new() -> Taps<W> {
        Taps {
            index: [0; MAX_WIDTH],
            weight: [W::nothing(); MAX_WIDTH],
            len: 0,
        }
    }

    fn push(&mut self, index: usize, weight: W) {
        self.index[self.len] = index;
        self.weight[self.len] = weight;
        self.len += 1;
    }
}

/// Evaluates Q at arbitrary frequencies from a spectrum with per-axis kernels.
pub struct Interpolator<'a, A: AxisKernel> {
    spectrum: &'a Spectrum<'a>,
    axes: [&'a A; 3],
    grid: [i64; 3],
    signs: [f32; 3],
    row: usize,
}

impl<'a, A: AxisKernel> Interpolator<'a, A> {
    /// An interpolator over `spectrum` with kernels `axes` (x, y, z).
    pub fn new(spectrum: &'a Spectrum<'a>, axes: [&'a A; 3]) -> Interpolator<'a, A> {
        let g = spectrum.plan().grid();
        Interpolator {
            spectrum,
            axes,
            grid: [g[0] as i64, g[1] as i64, g[2] as i64],
            signs: spectrum.period_signs(),
            row: spectrum.row_len(),
        }
    }

    /// Q(k) for a real frequency k (cycles per voxel).
    pub fn at(&self, k: [f64; 3]) -> <A::W as Weight>::Acc {
        let widths = [
            self.axes[0].width(),
            self.axes[1].width(),
            self.axes[2].width(),
        ];
        // Bring kx into [-1/2, 1/2] (one period sign per unit shift), then use Q(k) =
        // conj Q(-k) so that kx >= 0 and most x taps fall inside the stored half. The cues'
        // imaginary frequency shift is along V for k and -k alike, so it stays in the kernels.
        let shift = libm::round(k[0]);
        let sign = if self.signs[0] < 0.0 && (shift as i64) % 2 != 0 {
            -1.0f32
        } else {
            1.0
        };
        let mut k = [k[0] - shift, k[1], k[2]];
        let flip = k[0] < 0.0;
        if flip {
            k = [-k[0], -k[1], -k[2]];
        }
        let mut start = [0i64; 3];
        let mut weights: [[A::W; MAX_WIDTH]; 3] = [[A::W::nothing(); MAX_WIDTH]; 3];
        for d in 0..3 {
            let p = self.grid[d] as f64 * k[d] - widths[d] as f64 * 0.5;
            let j0 = libm::ceil(p);
            start[d] = j0 as i64;
            self.axes[d].weights((j0 - p) as f32, &mut weights[d]);
        }
        // x taps: inside the half (direct) or mirrored through the origin.
        let (mut xd, mut xm) = (Taps::new(), Taps::new());
        let mx = self.grid[0];
        for t in 0..widths[0] {
            let j = start[0] + t as i64;
            let q = (j + mx / 2 - 1).div_euclid(mx);
            let f = j - q * mx;
            let wt = weights[0][t].signed(self.period_sign(0, q));
            if f >= 0 {
                xd.push(f as usize, wt);
            } else {
                xm.push((-f) as usize, wt);
            }
        }
        let mut acc = <A::W as Weight>::zero();
        if xd.len > 0 {
            acc = A::W::add(&acc, &self.sum(&xd, &weights, start, 1, widths));
        }
        if xm.len > 0 {
            // sum w conj(G(-j)) = conj(sum conj(w) G(-j)).
            for t in 0..xm.len {
                xm.weight[t] = xm.weight[t].conj();
            }
            let inner = self.sum(&xm, &weights, start, -1, widths);
            acc = A::W::add(&acc, &A::W::conj_acc(&inner));
        }
        let v = if flip { A::W::conj_acc(&acc) } else { acc };
        A::W::signed_acc(&v, sign)
    }

    fn period_sign(&self, axis: usize, q: i64) -> f32 {
        if self.signs[axis] < 0.0 && q % 2 != 0 {
            -1.0
        } else {
            1.0
        }
    }

    /// y or z taps at frequencies `mirror * (start + t)`, as storage offsets and signed weights
    /// (conjugated for the mirrored half).
    fn axis_taps(
        &self,
        axis: usize,
        start: i64,
        weights: &[A::W; MAX_WIDTH],
        mirror: i64,
        w: usize,
    ) -> Taps<A::W> {
        let m = self.grid[axis];
        let stride = if axis == 1 {
            self.row
        } else {
            self.row * self.grid[1] as usize
        };
        let mut taps = Taps::new();
        for (t, wt) in weights.iter().enumerate().take(w) {
            let j = mirror * (start + t as i64);
            let q = (j + m / 2).div_euclid(m);
            let f = j - q * m;
            let r = if f < 0 { f + m } else { f } as usize;
            let wt = wt.signed(self.period_sign(axis, q));
            taps.push(r * stride, if mirror < 0 { wt.conj() } else { wt });
        }
        taps
    }

    /// `sum_z sum_y sum_x w G` over x taps `xs`, with y and z taps mirrored when `mirror < 0`.
    fn sum(
        &self,
        xs: &Taps<A::W>,
        weights: &[[A::W; MAX_WIDTH]; 3],
        start: [i64; 3],
        mirror: i64,
        widths: [usize; 3],
    ) -> <A::W as Weight>::Acc {
        let ys = self.axis_taps(1, start[1], &weights[1], mirror, widths[1]);
        let zs = self.axis_taps(2, start[2], &weights[2], mirror, widths[2]);
        let data = self.spectrum.data();
        let mut acc = A::W::zero();
        for iz in 0..zs.len {
            let mut plane = A::W::zero();
            for iy in 0..ys.len {
                let base = zs.index[iz] + ys.index[iy];
                let mut line = A::W::zero();
                for ix in 0..xs.len {
                    A::W::mac_sample(&mut line, xs.weight[ix], data[base + xs.index[ix]]);
                }
                A::W::mac_inner(&mut plane, ys.weight[iy], &line);
            }
            A::W::mac_inner(&mut acc, zs.weight[iz], &plane);
        }
        acc
    }
}
