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
//!
//! The same tap logic serves every sample format: [`Weight`] is generic over the spectrum
//! element it multiplies. The fixed-point formats ([`extract_grid`]) form each point's grid
//! position `M_d k_d` in Q32.32 (`i64`) from per-view step vectors ([`GridSteps`]), so the
//! period shift, the first tap index and the fractional offset (Q0.32) are integer operations
//! ([`Interpolator::at_grid`]); their weights ([`crate::kernel::fixed`]) are integer tables.

use crate::camera::Camera;
use crate::error::{Buffer, Error};
use crate::fixed::CQ31;
use crate::kernel::fixed::{FixedAxis, FixedWeight, WideAcc};
use crate::kernel::table::{KernelTable, MAX_WIDTH};
use crate::kernel::view::ComplexTable;
use crate::sample::{bit_len, scale_i64, Fx, Sample, ZERO_EXP};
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
/// cues), multiplying spectrum elements of type `G` (`Complex32` by default; the fixed-point
/// weights of [`crate::kernel::fixed`] multiply `CQ31` or `CQ15`). The separable sum runs
/// `line = sum_x w_x g` ([`Weight::Line`]), then `plane = sum_y w_y line` and
/// `point = sum_z w_z plane` ([`Weight::Acc`]).
pub trait Weight<G = Complex32>: Copy {
    /// The innermost (x) sum.
    type Line: Copy;
    /// The y and z sums.
    type Acc: Copy;
    /// The zero weight (a filler for unused taps).
    fn nothing() -> Self;
    /// The zero line.
    fn line_zero() -> Self::Line;
    /// The zero accumulator.
    fn zero() -> Self::Acc;
    /// `line += w g` for a spectrum sample g.
    fn mac_sample(line: &mut Self::Line, w: Self, g: G);
    /// `acc += w line`.
    fn mac_line(acc: &mut Self::Acc, w: Self, line: &Self::Line);
    /// `acc += w line 2^-shift` (the line rounded), for a line summed from one spectrum line
    /// stored `shift` bits below the spectrum's exponent ([`Spectrum::line_shift`]). Only
    /// formats with line shifts (Q15) pass a non-zero shift; the others' weights need not
    /// implement it.
    #[inline(always)]
    fn mac_line_shifted(acc: &mut Self::Acc, w: Self, line: &Self::Line, shift: u32) {
        debug_assert_eq!(shift, 0, "a line shift for a format without line shifts");
        Self::mac_line(acc, w, line)
    }
    /// `acc += w a` for an inner sum a.
    fn mac_inner(acc: &mut Self::Acc, w: Self, a: &Self::Acc);
    /// `a + b`.
    fn add(a: &Self::Acc, b: &Self::Acc) -> Self::Acc;
    /// The conjugate weight (for taps mirrored through the origin).
    fn conj(self) -> Self;
    /// The conjugate accumulator.
    fn conj_acc(a: &Self::Acc) -> Self::Acc;
    /// `-w` (a period sign).
    fn neg(self) -> Self;
    /// `-a`.
    fn neg_acc(a: &Self::Acc) -> Self::Acc;
}

impl Weight for f32 {
    type Line = Complex32;
    type Acc = Complex32;
    fn nothing() -> f32 {
        0.0
    }
    fn line_zero() -> Complex32 {
        Complex32::new(0.0, 0.0)
    }
    fn zero() -> Complex32 {
        Complex32::new(0.0, 0.0)
    }
    #[inline(always)]
    fn mac_sample(acc: &mut Complex32, w: f32, g: Complex32) {
        *acc += g * w;
    }
    #[inline(always)]
    fn mac_line(acc: &mut Complex32, w: f32, a: &Complex32) {
        *acc += *a * w;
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
    fn neg(self) -> f32 {
        -self
    }
    fn neg_acc(a: &Complex32) -> Complex32 {
        -a
    }
}

impl Weight for Complex32 {
    type Line = Complex32;
    type Acc = Complex32;
    fn nothing() -> Complex32 {
        Complex32::new(0.0, 0.0)
    }
    fn line_zero() -> Complex32 {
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
    fn mac_line(acc: &mut Complex32, w: Complex32, a: &Complex32) {
        *acc += *a * w;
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
    fn neg(self) -> Complex32 {
        -self
    }
    fn neg_acc(a: &Complex32) -> Complex32 {
        -a
    }
}

/// Most coefficients a jet weight carries (Taylor order 8).
pub const JET_LEN: usize = crate::kernel::jet::MAX_ORDER + 1;

/// A truncated power series in the cue's depth variable with complex coefficients and a
/// runtime length: the value [`JetInterpolator::at`] returns (the interpolation itself runs on
/// [`Jet`]s of a compiled size).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JetWeight {
    /// Coefficients; only the first `len` are used.
    pub c: [Complex32; JET_LEN],
    /// Number of coefficients.
    pub len: usize,
}

/// The jet sizes the interpolation is compiled for: a cue needing `len` coefficients runs with
/// the smallest of these at least `len` (linear: 2; Taylor order n: n + 1 rounded up), the extra
/// coefficients zero on every axis. Coefficient m of a truncated product depends only on the
/// factors' coefficients `0..=m`, so the rounding changes nothing the cue reads; it keeps the
/// number of compiled copies of the tap loops at four.
pub const JET_SIZES: [usize; 4] = [2, 3, 5, JET_LEN];

/// The compiled jet size for a cue needing `len` coefficients (see [`JET_SIZES`]).
pub fn jet_size(len: usize) -> usize {
    JET_SIZES
        .iter()
        .copied()
        .find(|&s| s >= len)
        .unwrap_or(JET_LEN)
}

/// A jet weight with a compile-time number of coefficients `L` (one of [`JET_SIZES`]): the
/// weight type of the interpolation for the linear and Taylor cues. Products truncate at `L`
/// coefficients, and the loops over them have fixed bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet<const L: usize>(pub [Complex32; L]);

impl<const L: usize> Jet<L> {
    /// The zero jet.
    pub const ZERO: Jet<L> = Jet([Complex32::new(0.0, 0.0); L]);

    /// The jet as a [`JetWeight`] of `len` coefficients (at most `L`).
    pub fn widen(&self, len: usize) -> JetWeight {
        let mut c = [Complex32::new(0.0, 0.0); JET_LEN];
        let len = len.min(L);
        c[..len].copy_from_slice(&self.0[..len]);
        JetWeight { c, len }
    }
}

impl<const L: usize> Weight for Jet<L> {
    type Line = Jet<L>;
    type Acc = Jet<L>;
    #[inline(always)]
    fn nothing() -> Jet<L> {
        Jet::ZERO
    }
    #[inline(always)]
    fn line_zero() -> Jet<L> {
        Jet::ZERO
    }
    #[inline(always)]
    fn zero() -> Jet<L> {
        Jet::ZERO
    }
    #[inline(always)]
    fn mac_sample(acc: &mut Jet<L>, w: Jet<L>, g: Complex32) {
        for m in 0..L {
            acc.0[m] += w.0[m] * g;
        }
    }
    #[inline(always)]
    fn mac_line(acc: &mut Jet<L>, w: Jet<L>, a: &Jet<L>) {
        <Jet<L> as Weight>::mac_inner(acc, w, a)
    }
    #[inline(always)]
    fn mac_inner(acc: &mut Jet<L>, w: Jet<L>, a: &Jet<L>) {
        for m in 0..L {
            let mut s = Complex32::new(0.0, 0.0);
            for k in 0..=m {
                s += w.0[k] * a.0[m - k];
            }
            acc.0[m] += s;
        }
    }
    #[inline(always)]
    fn add(a: &Jet<L>, b: &Jet<L>) -> Jet<L> {
        let mut r = *a;
        for m in 0..L {
            r.0[m] += b.0[m];
        }
        r
    }
    #[inline(always)]
    fn conj(self) -> Jet<L> {
        Jet(self.0.map(|c| c.conj()))
    }
    #[inline(always)]
    fn conj_acc(a: &Jet<L>) -> Jet<L> {
        a.conj()
    }
    #[inline(always)]
    fn neg(self) -> Jet<L> {
        Jet(self.0.map(|c| -c))
    }
    #[inline(always)]
    fn neg_acc(a: &Jet<L>) -> Jet<L> {
        a.neg()
    }
}

/// The weights of one axis's taps as a function of the fractional offset.
pub trait AxisKernel {
    /// The weight type.
    type W: Copy;
    /// The fractional offset: `f32` in [0, 1) for the float kernels, `u32` (Q0.32) for the
    /// fixed-point ones.
    type Offset: Copy;
    /// Taps per axis.
    fn width(&self) -> usize;
    /// All tap weights at offset `u`.
    fn weights(&self, u: Self::Offset, out: &mut [Self::W; MAX_WIDTH]);
}

impl AxisKernel for KernelTable {
    type W = f32;
    type Offset = f32;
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
    type Offset = f32;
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
    /// The axis with tables for coefficients `0..len` (all of one width; the blank tables past
    /// `len` may be of another, zero weights either way).
    pub fn new(tables: [ComplexTable; JET_LEN], len: usize) -> JetAxis {
        JetAxis {
            tables,
            len: len.clamp(1, JET_LEN),
        }
    }
}

impl JetAxis {
    /// Coefficients the axis carries.
    pub fn len(&self) -> usize {
        self.len
    }

    /// The table of coefficient `m` (`m < len`; past it, a table of zero weights).
    pub fn table(&self, m: usize) -> &ComplexTable {
        &self.tables[m.min(JET_LEN - 1)]
    }

    /// Never: an axis carries at least coefficient 0.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// A [`JetAxis`] read as jets of `L >= len` coefficients (the ones past its `len` are zero): the
/// axis kernel of the linear and Taylor cues' interpolation.
#[derive(Clone, Copy, Debug)]
pub struct JetView<'a, const L: usize>(pub &'a JetAxis);

impl<const L: usize> AxisKernel for JetView<'_, L> {
    type W = Jet<L>;
    type Offset = f32;
    #[inline]
    fn width(&self) -> usize {
        self.0.tables[0].width()
    }
    #[inline]
    fn weights(&self, u: f32, out: &mut [Jet<L>; MAX_WIDTH]) {
        jet_weights(&self.0.tables, self.0.len, u, out)
    }
}

/// Jet weights at offset `u` from one complex kernel per coefficient: coefficient m of tap t
/// is `tables[m]`'s weight of tap t for `m < len`, zero from `len` on (the weights of
/// [`JetView`], and of a backend's own jet tables).
#[inline(always)]
pub fn jet_weights<K: AxisKernel<W = Complex32, Offset = f32>, const L: usize>(
    tables: &[K],
    len: usize,
    u: f32,
    out: &mut [Jet<L>; MAX_WIDTH],
) {
    let width = tables.first().map_or(0, |t| t.width()).min(MAX_WIDTH);
    let mut w = [Complex32::new(0.0, 0.0); MAX_WIDTH];
    for m in 0..L {
        match tables.get(m).filter(|_| m < len) {
            Some(table) => {
                table.weights(u, &mut w);
                for t in 0..width {
                    out[t].0[m] = w[t];
                }
            }
            None => {
                for o in out[..width].iter_mut() {
                    o.0[m] = Complex32::new(0.0, 0.0);
                }
            }
        }
    }
}

/// Evaluates the jet-valued Q of the linear and Taylor cues at arbitrary frequencies: an
/// [`Interpolator`] over [`JetView`]s of the compiled size [`jet_size`] for the axes' length.
#[derive(Clone, Copy)]
pub struct JetInterpolator<'a> {
    spectrum: &'a Spectrum<'a>,
    axes: [&'a JetAxis; 3],
    len: usize,
}

impl<'a> JetInterpolator<'a> {
    /// An interpolator over `spectrum` with jet axes `axes` (x, y, z; the shortest sets the
    /// number of coefficients).
    pub fn new(spectrum: &'a Spectrum<'a>, axes: [&'a JetAxis; 3]) -> JetInterpolator<'a> {
        let len = axes.iter().map(|a| a.len).min().unwrap_or(1);
        JetInterpolator {
            spectrum,
            axes,
            len,
        }
    }

    /// Q(k) for a real frequency k (cycles per voxel), its first `len` coefficients.
    pub fn at(&self, k: [f64; 3]) -> JetWeight {
        match jet_size(self.len) {
            2 => self.at_size::<2>(k),
            3 => self.at_size::<3>(k),
            5 => self.at_size::<5>(k),
            _ => self.at_size::<JET_LEN>(k),
        }
    }

    fn at_size<const L: usize>(&self, k: [f64; 3]) -> JetWeight {
        let v = self.axes.map(JetView::<L>);
        Interpolator::new(self.spectrum, [&v[0], &v[1], &v[2]])
            .at(k)
            .widen(self.len)
    }
}

/// Fills `slice` (row-major, rows `0..=Lv` as in [`row_frequency`], `Lu/2 + 1` columns) with
/// `finish(Q(k), k)` for every grid frequency k, Q interpolated with the per-axis kernels.
pub fn extract<A>(
    spectrum: &Spectrum,
    camera: &Camera,
    axes: [&A; 3],
    finish: impl Fn(&<A::W as Weight>::Acc, [f64; 3]) -> Complex32,
    slice: &mut [Complex32],
) -> Result<(), Error>
where
    A: AxisKernel<Offset = f32>,
    A::W: Weight,
{
    extract_band(spectrum, camera, axes, finish, slice, None).map(|_| ())
}

/// [`extract`] leaving out the points past a band ([`crate::band`]): with `band = (rc2,
/// bounds)`, a point whose wrapped `|k|^2` is at least `rc2` is 0. Returns the sum of the
/// bounds of the points left out (over this half plane).
pub fn extract_band<A>(
    spectrum: &Spectrum,
    camera: &Camera,
    axes: [&A; 3],
    finish: impl Fn(&<A::W as Weight>::Acc, [f64; 3]) -> Complex32,
    slice: &mut [Complex32],
    band: Option<(f64, &crate::band::Bounds)>,
) -> Result<f64, Error>
where
    A: AxisKernel<Offset = f32>,
    A::W: Weight,
{
    let (lu, lv) = (camera.lu, camera.lv);
    let cols = lu / 2 + 1;
    check_slice(lu, lv, slice.len())?;
    let interp = Interpolator::new(spectrum, axes);
    let mut tail = 0.0;
    for ib in 0..=lv {
        let fb = row_frequency(ib, lv);
        let row = &mut slice[ib * cols..][..cols];
        for (a, out) in row.iter_mut().enumerate() {
            let k = camera.frequency(a as i64, fb);
            if let Some((rc2, bounds)) = band {
                if crate::band::leaves_out(k, rc2, bounds, &mut tail) {
                    *out = Complex32::new(0.0, 0.0);
                    continue;
                }
            }
            *out = finish(&interp.at(k), k);
        }
    }
    Ok(tail)
}

fn check_slice(lu: usize, lv: usize, got: usize) -> Result<(), Error> {
    let needed = slice_len(lu, lv);
    if got < needed {
        return Err(Error::BufferSize {
            buffer: Buffer::Workspace,
            needed,
            got,
        });
    }
    Ok(())
}

/// The per-view step vectors of the slice grid on the padded grid, in Q32.32 grid cells: the
/// point `(a, b)` sits at `P_d = a step_a[d] + b step_b[d] = M_d k_d`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GridSteps {
    /// `M_d right_d / Lu` in Q32.32.
    pub step_a: [i64; 3],
    /// `M_d up_d / Lv` in Q32.32.
    pub step_b: [i64; 3],
}

impl GridSteps {
    /// The steps of `camera` on a padded grid (computed once per view, in f64).
    pub fn new(camera: &Camera, grid: [usize; 3]) -> GridSteps {
        let q = |x: f64| libm::round(x * 4_294_967_296.0) as i64;
        GridSteps {
            step_a: [0, 1, 2].map(|d| q(grid[d] as f64 * camera.right[d] / camera.lu as f64)),
            step_b: [0, 1, 2].map(|d| q(grid[d] as f64 * camera.up[d] / camera.lv as f64)),
        }
    }

    /// The Q32.32 grid position of slice point `(a, b)`.
    #[inline(always)]
    pub fn at(&self, a: i64, b: i64) -> [i64; 3] {
        [0, 1, 2].map(|d| a * self.step_a[d] + b * self.step_b[d])
    }
}

/// [`extract`] for the fixed-point formats: every point's position on the padded grid comes
/// from [`GridSteps`] in integers and [`Interpolator::at_grid`] evaluates it; `point(ib, a,
/// acc, shift)` receives the points row by row (`ib` as in [`row_frequency`], `a` in
/// `0..=Lu/2`; `shift` the smallest line shift among the point's taps), so the caller can scale
/// each row to its own exponent before storing it.
pub fn extract_grid<S, A>(
    spectrum: &Spectrum<S>,
    camera: &Camera,
    axes: [&A; 3],
    mut point: impl FnMut(usize, usize, &<A::W as Weight<S::Spec>>::Acc, u32),
) where
    S: Sample,
    A: AxisKernel<Offset = u32>,
    A::W: Weight<S::Spec>,
{
    let (lu, lv) = (camera.lu, camera.lv);
    let cols = lu / 2 + 1;
    let steps = GridSteps::new(camera, spectrum.plan().grid());
    let interp = Interpolator::new(spectrum, axes);
    for ib in 0..=lv {
        let fb = row_frequency(ib, lv);
        let mut p = steps.at(0, fb);
        for a in 0..cols {
            let (acc, shift) = interp.at_grid(p);
            point(ib, a, &acc, shift);
            for d in 0..3 {
                p[d] += steps.step_a[d];
            }
        }
    }
}

/// The most bits below the spectrum's LSB that the a-posteriori noise estimate credits a point
/// whose taps all lie on weak Q15 lines ([`FixedSlice::line_lsb`]). A weak line's own codes
/// are finer, but the noise the prepare FFTs left in it comes mostly from their x and y
/// stages, whose scales are those of the rows and columns the line was transformed with, not
/// its own: measured on the 32^3 tests (blobs, sphere and slab, plain and cued to `R N = 8`),
/// one bit keeps every error below 0.83 of its estimate, two bits let two sweeps exceed it
/// (1.02).
pub const LINE_NOISE_SHIFT: u32 = 1;

/// What the fixed-point slice stage reports besides the slice codes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedSlice {
    /// The slice's block exponent: element codes stand for `code * 2^exponent`.
    pub exponent: i32,
    /// The scale of the spectrum's rounding noise where the slice read it, in LSBs of the
    /// spectrum's exponent: the rms over the points of `2^-s`, s the smallest line shift among
    /// a point's taps, capped at [`LINE_NOISE_SHIFT`] (1 without line shifts; between 1/2 and 1
    /// for Q15).
    pub line_lsb: f64,
}

/// The fixed-point slice stage: fills the slice at the front of `workspace` (at least
/// [`crate::image::workspace_len_as`] elements for the camera) with Q interpolated by the Q
/// tables `axes`, and returns the slice's block exponent (element codes stand for
/// `code * 2^exponent`), ready for [`crate::image::synthesize_as`], with the scale of the
/// spectrum noise it read.
///
/// Each row's accumulators wait in the workspace past the slice (an `i64` pair per point, two
/// elements each, bit for bit) until the row's largest is known; the row is stored at its own
/// exponent with one bit of headroom (for the half-pixel rotation), and the rows are aligned
/// to the largest at the end.
pub fn extract_fixed<S, W>(
    spectrum: &Spectrum<S>,
    camera: &Camera,
    axes: [&FixedAxis<W>; 3],
    workspace: &mut [CQ31],
) -> Result<FixedSlice, Error>
where
    S: Sample,
    W: FixedWeight + Weight<S::Spec>,
    <W as Weight<S::Spec>>::Acc: WideAcc,
{
    let (lu, lv) = (camera.lu, camera.lv);
    let cols = lu / 2 + 1;
    let n = slice_len(lu, lv);
    let needed = crate::image::workspace_len_as(lu, lv, crate::sample::Precision::Q31);
    if workspace.len() < needed {
        return Err(Error::BufferSize {
            buffer: Buffer::Workspace,
            needed,
            got: workspace.len(),
        });
    }
    let (slice, rest) = workspace.split_at_mut(n);
    let (_, rest) = rest.split_at_mut(cols);
    let (stash, rest) = rest.split_at_mut(lv.max(cols) + cols);
    let row_exps = &mut rest[..lv + 1];
    let base =
        spectrum.exponent() + axes.iter().map(|a| a.exponent()).sum::<i32>() + W::LEVEL_SHIFT;
    let split = |v: i64| CQ31::new((v >> 32) as i32, v as u32 as i32);
    let join = |c: CQ31| ((c.re as i64) << 32) | (c.im as u32 as i64);
    let mut max = 0u64;
    // The sum over the points of 4^-shift, in units of 4^-LINE_NOISE_SHIFT (integers).
    let mut lsb_energy = 0u64;
    extract_grid::<S, FixedAxis<W>>(spectrum, camera, axes, |ib, a, acc, shift| {
        lsb_energy += 1 << (2 * (LINE_NOISE_SHIFT - shift.min(LINE_NOISE_SHIFT)));
        let (re, im) = acc.stash();
        stash[2 * a] = split(re);
        stash[2 * a + 1] = split(im);
        max = max.max(re.unsigned_abs()).max(im.unsigned_abs());
        if a + 1 == cols {
            let shift = if max == 0 { 0 } else { bit_len(max) - 30 };
            for (b, out) in slice[ib * cols..][..cols].iter_mut().enumerate() {
                let q = |v: i64| scale_i64(v, -shift).clamp(-(1 << 30), 1 << 30) as i32;
                *out = CQ31::new(q(join(stash[2 * b])), q(join(stash[2 * b + 1])));
            }
            row_exps[ib] = CQ31::new(if max == 0 { ZERO_EXP } else { base + shift }, 0);
            max = 0;
        }
    });
    let top = row_exps.iter().map(|e| e.re).max().unwrap_or(ZERO_EXP);
    let slice_exp = if top == ZERO_EXP { 0 } else { top };
    for (ib, e) in row_exps.iter().enumerate() {
        let s = (slice_exp - e.re).max(0) as u32;
        if s > 0 {
            for v in slice[ib * cols..][..cols].iter_mut() {
                *v = Fx::shr(*v, s);
            }
        }
    }
    let mean = lsb_energy as f64 / n as f64;
    Ok(FixedSlice {
        exponent: slice_exp,
        line_lsb: libm::ldexp(libm::sqrt(mean), -(LINE_NOISE_SHIFT as i32)),
    })
}

/// Where a point's taps start on each axis, its fractional offsets, and the symmetries used to
/// reach it (see [`Interpolator::at`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Located<U> {
    /// First tap index per axis (unwrapped).
    pub start: [i64; 3],
    /// Fractional offset per axis.
    pub offset: [U; 3],
    /// The point was mirrored through the origin (`Q(k) = conj Q(-k)`).
    pub flip: bool,
    /// An odd period shift along x with an antiperiodic x axis: the value changes sign.
    pub negate: bool,
}

/// Taps of one axis: where each sits in storage and its signed weight.
struct Taps<W> {
    index: [usize; MAX_WIDTH],
    weight: [W; MAX_WIDTH],
    len: usize,
}

impl<W: Copy> Taps<W> {
    fn new(nothing: W) -> Taps<W> {
        Taps {
            index: [0; MAX_WIDTH],
            weight: [nothing; MAX_WIDTH],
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
pub struct Interpolator<'a, A: AxisKernel, S: Sample = f32> {
    spectrum: &'a Spectrum<'a, S>,
    axes: [&'a A; 3],
    grid: [i64; 3],
    signs: [f32; 3],
    row: usize,
}

impl<'a, A: AxisKernel<Offset = f32>, S: Sample> Interpolator<'a, A, S>
where
    A::W: Weight<S::Spec>,
{
    /// Q(k) for a real frequency k (cycles per voxel).
    pub fn at(&self, k: [f64; 3]) -> <A::W as Weight<S::Spec>>::Acc {
        let widths = self.widths();
        // Bring kx into [-1/2, 1/2] (one period sign per unit shift), then use Q(k) =
        // conj Q(-k) so that kx >= 0 and most x taps fall inside the stored half. The cues'
        // imaginary frequency shift is along V for k and -k alike, so it stays in the kernels.
        let shift = libm::round(k[0]);
        let negate = self.signs[0] < 0.0 && (shift as i64) % 2 != 0;
        let mut k = [k[0] - shift, k[1], k[2]];
        let flip = k[0] < 0.0;
        if flip {
            k = [-k[0], -k[1], -k[2]];
        }
        let mut start = [0i64; 3];
        let mut offset = [0.0f32; 3];
        for d in 0..3 {
            let p = self.grid[d] as f64 * k[d] - widths[d] as f64 * 0.5;
            let j0 = libm::ceil(p);
            start[d] = j0 as i64;
            offset[d] = (j0 - p) as f32;
        }
        self.evaluate(&Located {
            start,
            offset,
            flip,
            negate,
        })
        .0
    }
}

impl<'a, A: AxisKernel<Offset = u32>, S: Sample> Interpolator<'a, A, S>
where
    A::W: Weight<S::Spec>,
{
    /// Q at the grid position `p_d = M_d k_d` given in Q32.32 grid cells (see [`GridSteps`]):
    /// [`Interpolator::at`] in integer arithmetic. The period shift is `round(p_x / M_x)`, the
    /// first tap `ceil(p_d - w_d/2)` and the offset its distance to `p_d - w_d/2` in Q0.32.
    /// Also returns the smallest line shift among the taps (see [`Interpolator::evaluate`]).
    pub fn at_grid(&self, p: [i64; 3]) -> (<A::W as Weight<S::Spec>>::Acc, u32) {
        let widths = self.widths();
        let log_mx = self.grid[0].trailing_zeros();
        // floor(p_x / (M_x 2^32) + 1/2)
        let shift = (p[0] + (self.grid[0] << 31)) >> (32 + log_mx);
        let negate = self.signs[0] < 0.0 && shift % 2 != 0;
        let mut p = [p[0] - (shift << (32 + log_mx)), p[1], p[2]];
        let flip = p[0] < 0;
        if flip {
            p = [-p[0], -p[1], -p[2]];
        }
        let mut start = [0i64; 3];
        let mut offset = [0u32; 3];
        for d in 0..3 {
            let q = p[d] - ((widths[d] as i64) << 31);
            let j0 = -((-q) >> 32);
            start[d] = j0;
            offset[d] = ((j0 << 32) - q) as u32;
        }
        self.evaluate(&Located {
            start,
            offset,
            flip,
            negate,
        })
    }
}

impl<'a, A: AxisKernel, S: Sample> Interpolator<'a, A, S>
where
    A::W: Weight<S::Spec>,
{
    /// An interpolator over `spectrum` with kernels `axes` (x, y, z).
    pub fn new(spectrum: &'a Spectrum<'a, S>, axes: [&'a A; 3]) -> Interpolator<'a, A, S> {
        let g = spectrum.plan().grid();
        Interpolator {
            spectrum,
            axes,
            grid: [g[0] as i64, g[1] as i64, g[2] as i64],
            signs: spectrum.period_signs(),
            row: spectrum.row_len(),
        }
    }

    /// Taps per axis.
    pub fn widths(&self) -> [usize; 3] {
        [
            self.axes[0].width(),
            self.axes[1].width(),
            self.axes[2].width(),
        ]
    }

    /// Q at a located point: weights from the offsets, x taps inside the stored half (direct)
    /// or mirrored through the origin, the separable sum, then the point's symmetries. Also
    /// returns the smallest [`Spectrum::line_shift`] among the taps (0 without line shifts):
    /// the point's largest line, whose LSB bounds the rounding noise of every tap.
    pub fn evaluate(&self, loc: &Located<A::Offset>) -> (<A::W as Weight<S::Spec>>::Acc, u32) {
        let widths = self.widths();
        let start = loc.start;
        let nothing = <A::W as Weight<S::Spec>>::nothing();
        let mut weights: [[A::W; MAX_WIDTH]; 3] = [[nothing; MAX_WIDTH]; 3];
        for d in 0..3 {
            self.axes[d].weights(loc.offset[d], &mut weights[d]);
        }
        let (mut xd, mut xm) = (Taps::new(nothing), Taps::new(nothing));
        let mx = self.grid[0];
        for t in 0..widths[0] {
            let j = start[0] + t as i64;
            let q = (j + mx / 2 - 1).div_euclid(mx);
            let f = j - q * mx;
            let wt = self.signed(weights[0][t], 0, q);
            if f >= 0 {
                xd.push(f as usize, wt);
            } else {
                xm.push((-f) as usize, wt);
            }
        }
        let mut acc = <A::W as Weight<S::Spec>>::zero();
        let mut nearest = if S::LINE_SHIFTS { u32::MAX } else { 0 };
        if xd.len > 0 {
            let (direct, shift) = self.sum(&xd, &weights, start, 1, widths);
            acc = A::W::add(&acc, &direct);
            nearest = nearest.min(shift);
        }
        if xm.len > 0 {
            // sum w conj(G(-j)) = conj(sum conj(w) G(-j)).
            for t in 0..xm.len {
                xm.weight[t] = xm.weight[t].conj();
            }
            let (inner, shift) = self.sum(&xm, &weights, start, -1, widths);
            acc = A::W::add(&acc, &A::W::conj_acc(&inner));
            nearest = nearest.min(shift);
        }
        let v = if loc.flip { A::W::conj_acc(&acc) } else { acc };
        let v = if loc.negate { A::W::neg_acc(&v) } else { v };
        (v, nearest)
    }

    /// The weight with the period sign of shift `q` along `axis`.
    #[inline(always)]
    fn signed(&self, w: A::W, axis: usize, q: i64) -> A::W {
        if self.signs[axis] < 0.0 && q % 2 != 0 {
            w.neg()
        } else {
            w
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
        let mut taps = Taps::new(<A::W as Weight<S::Spec>>::nothing());
        for (t, wt) in weights.iter().enumerate().take(w) {
            let j = mirror * (start + t as i64);
            let q = (j + m / 2).div_euclid(m);
            let f = j - q * m;
            let r = if f < 0 { f + m } else { f } as usize;
            let wt = self.signed(*wt, axis, q);
            taps.push(r * stride, if mirror < 0 { wt.conj() } else { wt });
        }
        taps
    }

    /// `sum_z sum_y sum_x w G` over x taps `xs`, with y and z taps mirrored when `mirror < 0`,
    /// and the smallest line shift among the taps.
    fn sum(
        &self,
        xs: &Taps<A::W>,
        weights: &[[A::W; MAX_WIDTH]; 3],
        start: [i64; 3],
        mirror: i64,
        widths: [usize; 3],
    ) -> (<A::W as Weight<S::Spec>>::Acc, u32) {
        let ys = self.axis_taps(1, start[1], &weights[1], mirror, widths[1]);
        let zs = self.axis_taps(2, start[2], &weights[2], mirror, widths[2]);
        let data = self.spectrum.data();
        let mut acc = <A::W as Weight<S::Spec>>::zero();
        if !S::LINE_SHIFTS {
            for iz in 0..zs.len {
                let mut plane = <A::W as Weight<S::Spec>>::zero();
                for iy in 0..ys.len {
                    let base = zs.index[iz] + ys.index[iy];
                    let mut line = <A::W as Weight<S::Spec>>::line_zero();
                    for ix in 0..xs.len {
                        A::W::mac_sample(&mut line, xs.weight[ix], data[base + xs.index[ix]]);
                    }
                    A::W::mac_line(&mut plane, ys.weight[iy], &line);
                }
                A::W::mac_inner(&mut acc, zs.weight[iz], &plane);
            }
            return (acc, 0);
        }
        // Q15: each (jy, jx) line has its own exponent, so the innermost sum runs along z
        // (one line, one exponent) and is brought to the spectrum's exponent once, rounded,
        // before the x and y levels: the sums and their bounds are those of one exponent. The
        // z weights' 14 or more fraction bits keep that rounding 14 bits below the spectrum's
        // LSB, far below the noise the prepare FFTs leave in every line (about half that LSB,
        // see LINE_NOISE_SHIFT). The same elements are read in another order (the w_y w_z
        // lines of the x taps stay in cache).
        let mut nearest = u32::MAX;
        for iy in 0..ys.len {
            let mut plane = <A::W as Weight<S::Spec>>::zero();
            for ix in 0..xs.len {
                let at = ys.index[iy] + xs.index[ix];
                let mut line = <A::W as Weight<S::Spec>>::line_zero();
                for iz in 0..zs.len {
                    A::W::mac_sample(&mut line, zs.weight[iz], data[zs.index[iz] + at]);
                }
                let shift = self.spectrum.line_shift(at);
                nearest = nearest.min(shift);
                A::W::mac_line_shifted(&mut plane, xs.weight[ix], &line, shift);
            }
            A::W::mac_inner(&mut acc, ys.weight[iy], &plane);
        }
        (acc, nearest)
    }
}
