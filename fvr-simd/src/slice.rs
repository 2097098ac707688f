//! Stage 2, slice extraction, vectorised: the gridding sum of `fvr_core::slice` at every slice
//! point, with fvr-core's exact semantics (f64 frequencies, x wrap with its period sign, the
//! Hermitian flip to `kx >= 0`, direct and mirrored x taps, per-axis period signs).
//!
//! Per point the work splits in two, kept apart as in FINUFFT's spreadinterp:
//!
//! - **setup** ([`Setup::point`]): the frequency, the three axes' tap starts and offsets, and
//!   the per-tap weights, one Horner loop over `f32x8` vectors of taps per axis (all `w` taps
//!   of an axis at once, from the plan's own [`fvr_core::kernel::table::KernelTable`]);
//!   the taps are described by a [`PointTaps`], generic over the weight type;
//! - **accumulation** ([`accumulate`]): the `w^3` sum on the Hermitian half. The `w` x taps of a
//!   point are contiguous in storage (or, mirrored, a contiguous run read backwards), so each
//!   `(z, y)` tap pair is `NV = ceil(w / 4)` unaligned `f32x8` loads of interleaved complex
//!   values, weighted by the y weight into a per-plane sum, which is weighted by the z weight;
//!   one final dot product with the x weights placed in lanes gives the value.
//!
//! The accumulation is generic over [`Weight`]: real `f32` weights now; `Complex32` weights
//! (the complex-shifted kernel of exponential depth cueing) already run through the same loop
//! and are tested against a scalar reference, so a complex-weight slicer only needs a setup
//! that produces `PointTaps<Complex32>`.
//!
//! Points whose x taps do not fit one window of `4 NV` lanes, or whose loads would run past the
//! end of the spectrum, take a scalar path over the same `PointTaps` (same sums, same order).

use crate::simd::{load, Vector, ZERO};
use fvr_core::kernel::table::{MAX_DEGREE, MAX_WIDTH};
use fvr_core::Spectrum;
use num_complex::Complex32;
use wide::{f32x8, i32x8};

/// Lanes of x weights: up to 16 taps = 4 vectors of 4 complex lanes.
pub const MAX_VECTORS: usize = MAX_WIDTH / 4;

/// What a point's setup does to a tap weight: the period sign and the conjugation of a
/// mirrored tap. Every weight type has it: real, complex, and the jets of the linear and
/// Taylor cues (which the vector sums of [`Weight`] do not take; see [`crate::jets`]).
pub trait TapWeight: Copy + Send + Sync + 'static {
    /// The zero weight.
    fn zero() -> Self;
    /// The weight times a period sign (+-1).
    fn signed(self, s: f32) -> Self;
    /// The complex conjugate (identity for real weights).
    fn conj(self) -> Self;
}

/// A per-axis tap weight the vector sums take: real, or complex for depth cueing. The vector
/// methods are generic over the [`Vector`] width, so the same accumulation runs on `f32x8`
/// and `f32x16`.
pub trait Weight: TapWeight + Default {
    /// `acc + row * w`, every complex lane of `row` times the weight.
    fn fma<V: Vector>(acc: V, row: V, w: Self) -> V;
    /// `a + b`.
    fn add(self, b: Self) -> Self;
    /// `z * w`.
    fn apply(self, z: Complex32) -> Complex32;
    /// `sum_t line[t] * w[t]` over the complex lanes `t` of the vectors of `line`, where
    /// `w[t]` is the weight of lane t.
    fn dot<V: Vector>(line: &[V], w: &[Self; MAX_WIDTH]) -> Complex32;
    /// Accumulates `row * w` into the pair `(a, b)` with real FMAs only: `a += row w` for
    /// real weights; `a += row re(w)`, `b += row im(w)` for complex ones.
    fn fma_pair<V: Vector>(a: &mut V, b: &mut V, row: V, w: Self);
    /// The sum a pair stands for: `a` (real weights) or `a + i b` (complex).
    fn join<V: Vector>(a: V, b: V) -> V;
    /// `sum_t acc[t] w[t]` over the complex lanes of the `NV` vectors of `acc`, lane `t`
    /// weighted by `w[t]` (taps past the window are zero weights).
    fn dot_lanes<V: Vector, const NV: usize>(acc: &[V; NV], w: &[Self; MAX_WIDTH]) -> Complex32;
}

impl TapWeight for f32 {
    #[inline(always)]
    fn zero() -> f32 {
        0.0
    }
    #[inline(always)]
    fn signed(self, s: f32) -> f32 {
        self * s
    }
    #[inline(always)]
    fn conj(self) -> f32 {
        self
    }
}

impl Weight for f32 {
    #[inline(always)]
    fn fma<V: Vector>(acc: V, row: V, w: f32) -> V {
        row.mul_add(V::splat(w), acc)
    }
    #[inline(always)]
    fn add(self, b: f32) -> f32 {
        self + b
    }
    #[inline(always)]
    fn apply(self, z: Complex32) -> Complex32 {
        z * self
    }
    #[inline(always)]
    fn dot<V: Vector>(line: &[V], w: &[f32; MAX_WIDTH]) -> Complex32 {
        let per = V::FLOATS / 2;
        let mut s = V::zero();
        for (k, l) in line.iter().enumerate() {
            let b = k * per;
            let lo = dup_real(w, b);
            let hi = if per > 4 { dup_real(w, b + 4) } else { ZERO };
            s = l.mul_add(V::from_halves(lo, hi), s);
        }
        s.reduce_complex()
    }
    #[inline(always)]
    fn fma_pair<V: Vector>(a: &mut V, _b: &mut V, row: V, w: f32) {
        *a = row.mul_add(V::splat(w), *a);
    }
    #[inline(always)]
    fn join<V: Vector>(a: V, _b: V) -> V {
        a
    }
    #[inline(always)]
    fn dot_lanes<V: Vector, const NV: usize>(acc: &[V; NV], w: &[f32; MAX_WIDTH]) -> Complex32 {
        let lo = f32x8::new([w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]]);
        let hi = f32x8::new([w[8], w[9], w[10], w[11], w[12], w[13], w[14], w[15]]);
        let (h0, h1) = crate::simd::duplicate_lanes(lo);
        let (h2, h3) = crate::simd::duplicate_lanes(hi);
        let halves = [h0, h1, h2, h3, ZERO];
        let per = V::FLOATS / 8;
        let mut s = V::zero();
        for (k, a) in acc.iter().enumerate() {
            let i = (k * per).min(3);
            let wv = V::from_halves(halves[i], if per > 1 { halves[i + 1] } else { ZERO });
            s = a.mul_add(wv, s);
        }
        s.reduce_complex()
    }
}

/// `[w[b], w[b], w[b+1], w[b+1], .., w[b+3], w[b+3]]` (zeros past the end).
#[inline(always)]
fn dup_real(w: &[f32; MAX_WIDTH], b: usize) -> f32x8 {
    let g = |i: usize| w.get(b + i).copied().unwrap_or(0.0);
    f32x8::new([g(0), g(0), g(1), g(1), g(2), g(2), g(3), g(3)])
}

impl TapWeight for Complex32 {
    #[inline(always)]
    fn zero() -> Complex32 {
        Complex32::new(0.0, 0.0)
    }
    #[inline(always)]
    fn signed(self, s: f32) -> Complex32 {
        self * s
    }
    #[inline(always)]
    fn conj(self) -> Complex32 {
        Complex32::conj(&self)
    }
}

impl Weight for Complex32 {
    #[inline(always)]
    fn fma<V: Vector>(acc: V, row: V, w: Complex32) -> V {
        // row * w = row * re + swap(row) * [-im, im, ...]
        row.swap_pairs()
            .mul_add(V::alternate(w.im), row.mul_add(V::splat(w.re), acc))
    }
    #[inline(always)]
    fn add(self, b: Complex32) -> Complex32 {
        self + b
    }
    #[inline(always)]
    fn apply(self, z: Complex32) -> Complex32 {
        z * self
    }
    #[inline(always)]
    fn dot<V: Vector>(line: &[V], w: &[Complex32; MAX_WIDTH]) -> Complex32 {
        let per = V::FLOATS / 2;
        let mut s = Complex32::new(0.0, 0.0);
        for (k, l) in line.iter().enumerate() {
            for (i, z) in l.to_complex().iter().enumerate().take(per) {
                if let Some(wt) = w.get(k * per + i) {
                    s += z * wt;
                }
            }
        }
        s
    }
    #[inline(always)]
    fn fma_pair<V: Vector>(a: &mut V, b: &mut V, row: V, w: Complex32) {
        *a = row.mul_add(V::splat(w.re), *a);
        *b = row.mul_add(V::splat(w.im), *b);
    }
    #[inline(always)]
    fn join<V: Vector>(a: V, b: V) -> V {
        // i b = swap(b) * [-1, 1, ...]
        b.swap_pairs().mul_add(V::alternate(1.0), a)
    }
    #[inline(always)]
    fn dot_lanes<V: Vector, const NV: usize>(
        acc: &[V; NV],
        w: &[Complex32; MAX_WIDTH],
    ) -> Complex32 {
        // acc * w lane-wise: (ar wr - ai wi) + i (ar wi + ai wr). With W the interleaved
        // weights, P = acc W holds (ar wr, ai wi) and Q = acc swap(W) holds (ar wi, ai wr).
        let f: &[f32; 2 * MAX_WIDTH] = bytemuck::cast_ref(w);
        let (mut p, mut q) = (V::zero(), V::zero());
        for (k, a) in acc.iter().enumerate() {
            let wv = V::load(f.get(k * V::FLOATS..).unwrap_or(&[]));
            p = a.mul_add(wv, p);
            q = a.mul_add(wv.swap_pairs(), q);
        }
        let (rp, rq) = (p.reduce_complex(), q.reduce_complex());
        Complex32::new(rp.re - rp.im, rq.re + rq.im)
    }
}

/// The taps of one part of a point's sum (direct, or mirrored through the origin).
#[derive(Clone, Copy, Debug)]
pub struct Part<W> {
    /// x taps: storage column and signed weight.
    pub x_index: [usize; MAX_WIDTH],
    /// x weights.
    pub x_weight: [W; MAX_WIDTH],
    /// Number of x taps.
    pub x_len: usize,
    /// y taps: float offset of the storage row (`2 * row * r`) and signed weight.
    pub y_offset: [usize; MAX_WIDTH],
    /// y weights.
    pub y_weight: [W; MAX_WIDTH],
    /// z taps: float offset of the storage plane and signed weight.
    pub z_offset: [usize; MAX_WIDTH],
    /// z weights.
    pub z_weight: [W; MAX_WIDTH],
    /// Number of y taps.
    pub y_len: usize,
    /// Number of z taps.
    pub z_len: usize,
}

impl<W: Weight> Part<W> {
    /// No taps.
    pub fn empty() -> Part<W> {
        Part {
            x_index: [0; MAX_WIDTH],
            x_weight: [W::default(); MAX_WIDTH],
            x_len: 0,
            y_offset: [0; MAX_WIDTH],
            y_weight: [W::default(); MAX_WIDTH],
            z_offset: [0; MAX_WIDTH],
            z_weight: [W::default(); MAX_WIDTH],
            y_len: 0,
            z_len: 0,
        }
    }
}

/// Everything the accumulation needs for one point: `value = direct + conj(mirrored)`.
#[derive(Clone, Copy, Debug)]
pub struct PointTaps<W> {
    /// Taps read as stored.
    pub direct: Part<W>,
    /// Taps whose frequency lies outside the stored half: read at `-j` (weights already
    /// conjugated), the part's sum is conjugated.
    pub mirrored: Part<W>,
}

/// The `w^3` sum of one part: SIMD when its x taps fit `4 NV` lanes from their lowest column
/// and every load is inside `data`, scalar otherwise. `data` is the spectrum as f32 lanes.
#[inline(always)]
pub fn accumulate<W: Weight, const NV: usize>(data: &[f32], part: &Part<W>) -> Complex32 {
    if part.x_len == 0 {
        return Complex32::new(0.0, 0.0);
    }
    let xs = &part.x_index[..part.x_len];
    let lo = xs.iter().copied().min().unwrap_or(0);
    let hi = xs.iter().copied().max().unwrap_or(0);
    let (ny, nz) = (part.y_len, part.z_len);
    let zmax = part.z_offset[..nz].iter().copied().max().unwrap_or(0);
    let ymax = part.y_offset[..ny].iter().copied().max().unwrap_or(0);
    if hi - lo >= 4 * NV || zmax + ymax + 2 * lo + 8 * NV > data.len() {
        return accumulate_scalar(data, part);
    }
    let mut xw = [W::default(); MAX_WIDTH];
    for (i, &x) in xs.iter().enumerate() {
        xw[x - lo] = xw[x - lo].add(part.x_weight[i]);
    }
    let acc = window::<W, NV>(
        data,
        2 * lo,
        &part.z_offset[..nz],
        &part.z_weight[..nz],
        &part.y_offset[..ny],
        &part.y_weight[..ny],
    );
    W::dot(&acc, &xw)
}

/// `sum_z wz sum_y wy row(base + z + y)` over the given taps, each row `NV` vectors: the
/// `(z, y)` part of the gridding sum, still split by x lane. The caller checks that every load
/// is inside `data`.
#[inline(always)]
pub fn window<W: Weight, const NV: usize>(
    data: &[f32],
    base: usize,
    z_offset: &[usize],
    z_weight: &[W],
    y_offset: &[usize],
    y_weight: &[W],
) -> [f32x8; NV] {
    let mut acc = [ZERO; NV];
    for (&zo, &wz) in z_offset.iter().zip(z_weight) {
        let zb = base + zo;
        let mut plane = [ZERO; NV];
        for (&yo, &wy) in y_offset.iter().zip(y_weight) {
            let at = zb + yo;
            for (k, p) in plane.iter_mut().enumerate() {
                *p = W::fma(*p, load(data, at + 8 * k), wy);
            }
        }
        for (a, p) in acc.iter_mut().zip(plane) {
            *a = W::fma(*a, p, wz);
        }
    }
    acc
}

/// [`window`] with the kernel widths fixed at compile time (`N` x taps, `NY` y taps, `NZ` z
/// taps: fully unrolled loops, offsets and weights in registers) and rows of `NV` vectors of
/// type `V`, without bounds checks.
///
/// # Safety
///
/// `base + max(z_offset[..NZ]) + max(y_offset[..NY]) + V::FLOATS * NV <= data.len()`, and
/// every offset is non-negative.
#[inline(always)]
#[allow(unsafe_code)]
pub unsafe fn window_n<
    W: Weight,
    V: Vector,
    const N: usize,
    const NY: usize,
    const NZ: usize,
    const NV: usize,
>(
    data: &[f32],
    base: usize,
    z_offset: &[i32; 8],
    z_weight: &[W; 8],
    y_offset: &[i32; 8],
    y_weight: &[W; 8],
) -> [V; NV] {
    let mut acc = [V::zero(); NV];
    for iz in 0..NZ.min(8) {
        let zb = base + z_offset[iz] as usize;
        let mut plane = [V::zero(); NV];
        for iy in 0..NY.min(8) {
            let at = zb + y_offset[iy] as usize;
            for (k, p) in plane.iter_mut().enumerate() {
                // SAFETY: `at + V::FLOATS * (k + 1) <= base + max z offset + max y offset +
                // V::FLOATS * NV`, which the caller checked is at most `data.len()` (the
                // contract of this function).
                let row = unsafe { x_window::<V, N>(data, at + V::FLOATS * k) };
                *p = W::fma(*p, row, y_weight[iy]);
            }
        }
        for (a, p) in acc.iter_mut().zip(plane) {
            *a = W::fma(*a, p, z_weight[iz]);
        }
    }
    acc
}

/// The `(z, y)` part of the gridding sum with per-axis tap counts `nz`, `ny` (up to 16) and
/// rows of `NV` vectors of type `V`, without bounds checks: per y tap one real FMA per vector
/// and weight component into the pair of [`Weight::fma_pair`], joined per z plane.
///
/// # Safety
///
/// `base + max(z_offset[..nz]) + max(y_offset[..ny]) + V::FLOATS * NV <= data.len()`, and
/// every offset is non-negative.
#[inline(always)]
#[allow(unsafe_code, clippy::too_many_arguments)]
pub unsafe fn window_taps<W: Weight, V: Vector, const NV: usize>(
    data: &[f32],
    base: usize,
    z_offset: &[i32; MAX_WIDTH],
    z_weight: &[W; MAX_WIDTH],
    nz: usize,
    y_offset: &[i32; MAX_WIDTH],
    y_weight: &[W; MAX_WIDTH],
    ny: usize,
) -> [V; NV] {
    let mut acc = [V::zero(); NV];
    let (ny, nz) = (ny.min(MAX_WIDTH), nz.min(MAX_WIDTH));
    if V::FLOATS * NV > 16 {
        // Rows of more than two ymm registers (9 or more taps): `2 NV` accumulators already
        // give enough independent FMA chains, and the even/odd sets below would need more
        // vector registers than AVX2 has (16), spilling in the innermost loop.
        for iz in 0..nz {
            let zb = base + z_offset[iz] as usize;
            let mut a = [V::zero(); NV];
            let mut b = [V::zero(); NV];
            for iy in 0..ny {
                let at = zb + y_offset[iy] as usize;
                for k in 0..NV {
                    // SAFETY: `at + V::FLOATS * (k + 1) <= base + max z offset + max y offset +
                    // V::FLOATS * NV <= data.len()` (this function's contract).
                    let row = unsafe { load_unchecked::<V>(data, at + V::FLOATS * k) };
                    W::fma_pair(&mut a[k], &mut b[k], row, y_weight[iy]);
                }
            }
            for k in 0..NV {
                acc[k] = W::fma(acc[k], W::join(a[k], b[k]), z_weight[iz]);
            }
        }
        return acc;
    }
    for iz in 0..nz {
        let zb = base + z_offset[iz] as usize;
        // Two sets of accumulators, even and odd y taps: the FMA latency (4 cycles) would
        // otherwise bound each y step by one chain per accumulator.
        let mut a = [[V::zero(); NV]; 2];
        let mut b = [[V::zero(); NV]; 2];
        let mut iy = 0;
        while iy + 1 < ny {
            let at0 = zb + y_offset[iy] as usize;
            let at1 = zb + y_offset[iy + 1] as usize;
            for k in 0..NV {
                // SAFETY: `at + V::FLOATS * (k + 1) <= base + max z offset + max y offset +
                // V::FLOATS * NV <= data.len()` for both rows (this function's contract).
                let (r0, r1) = unsafe {
                    (
                        load_unchecked::<V>(data, at0 + V::FLOATS * k),
                        load_unchecked::<V>(data, at1 + V::FLOATS * k),
                    )
                };
                W::fma_pair(&mut a[0][k], &mut b[0][k], r0, y_weight[iy]);
                W::fma_pair(&mut a[1][k], &mut b[1][k], r1, y_weight[iy + 1]);
            }
            iy += 2;
        }
        if iy < ny {
            let at = zb + y_offset[iy] as usize;
            for k in 0..NV {
                // SAFETY: as above.
                let row = unsafe { load_unchecked::<V>(data, at + V::FLOATS * k) };
                W::fma_pair(&mut a[0][k], &mut b[0][k], row, y_weight[iy]);
            }
        }
        for k in 0..NV {
            let plane = W::join(a[0][k].add(a[1][k]), b[0][k].add(b[1][k]));
            acc[k] = W::fma(acc[k], plane, z_weight[iz]);
        }
    }
    acc
}

/// The complex value index (tap) held by complex lane `lane` of an x window of `n` taps loaded
/// by [`x_window`] into a vector of `floats` lanes; `None` for a lane that repeats a tap the
/// lower half already holds (its weight must be zero).
pub const fn x_window_tap(floats: usize, n: usize, lane: usize) -> Option<usize> {
    if floats == 16 && n > 4 && n < 8 && lane >= 4 {
        let tap = lane + n - 8;
        if tap >= 4 {
            Some(tap)
        } else {
            None
        }
    } else {
        Some(lane)
    }
}

/// An x window of `N` complex taps from `at` as one vector. A 16-lane vector with `4 < N < 8`
/// is loaded as two overlapping halves, taps `0..4` and `N - 4 .. N`, so the load touches only
/// the 64-byte lines of the `2N` floats it needs (one full 64-byte load from an unaligned `at`
/// touches two lines 7 times in 8; the `N` taps need two 4 times in 8 at `N = 5`): in a cold
/// view the lines, not the arithmetic, set the time. [`x_window_tap`] says which tap each lane
/// holds.
///
/// # Safety
///
/// `at + V::FLOATS <= data.len()`.
#[inline(always)]
#[allow(unsafe_code)]
pub(crate) unsafe fn x_window<V: Vector, const N: usize>(data: &[f32], at: usize) -> V {
    if V::FLOATS == 16 && N > 4 && N < 8 {
        // SAFETY: both halves end by `at + 16 <= data.len()` (`2N - 8 < 8`).
        unsafe {
            V::from_halves(
                load_unchecked::<f32x8>(data, at),
                load_unchecked::<f32x8>(data, at + 2 * N - 8),
            )
        }
    } else {
        // SAFETY: the caller's contract.
        unsafe { load_unchecked::<V>(data, at) }
    }
}

/// `V::FLOATS` floats of `data` from `at`, without a bounds check.
///
/// # Safety
///
/// `at + V::FLOATS <= data.len()`.
#[inline(always)]
#[allow(unsafe_code)]
pub(crate) unsafe fn load_unchecked<V: Vector>(data: &[f32], at: usize) -> V {
    debug_assert!(at + V::FLOATS <= data.len());
    // SAFETY: the caller guarantees that the V::FLOATS floats from `at` are inside `data`;
    // V (f32x8 or f32x16) is plain old data of exactly that many f32 lanes, and the read is
    // unaligned.
    unsafe { core::ptr::read_unaligned(data.as_ptr().add(at).cast::<V>()) }
}

/// The same sum, one complex value at a time.
pub fn accumulate_scalar<W: Weight>(data: &[f32], part: &Part<W>) -> Complex32 {
    let at = |off: usize| {
        Complex32::new(
            data.get(off).copied().unwrap_or(0.0),
            data.get(off + 1).copied().unwrap_or(0.0),
        )
    };
    let mut acc = Complex32::new(0.0, 0.0);
    for iz in 0..part.z_len {
        let mut plane = Complex32::new(0.0, 0.0);
        for iy in 0..part.y_len {
            let base = part.z_offset[iz] + part.y_offset[iy];
            let mut line = Complex32::new(0.0, 0.0);
            for ix in 0..part.x_len {
                line += part.x_weight[ix].apply(at(base + 2 * part.x_index[ix]));
            }
            plane += part.y_weight[iy].apply(line);
        }
        acc += part.z_weight[iz].apply(plane);
    }
    acc
}

/// The value of one point from its taps.
#[inline(always)]
pub fn evaluate<W: Weight, const NV: usize>(data: &[f32], taps: &PointTaps<W>) -> Complex32 {
    let d = accumulate::<W, NV>(data, &taps.direct);
    if taps.mirrored.x_len == 0 {
        d
    } else {
        d + accumulate::<W, NV>(data, &taps.mirrored).conj()
    }
}

/// The per-spectrum constants of the real-weight setup.
#[derive(Clone, Debug)]
pub struct Setup {
    grid: [i64; 3],
    log2: [u32; 3],
    /// Period sign is -1 (even n) per axis.
    negative: [bool; 3],
    /// Float offsets per storage row index along y and z.
    stride: [usize; 3],
    /// Taps per axis (the plan's [`fvr_core::Plan::widths`]).
    widths: [usize; 3],
    /// Vectors of taps per axis for the Horner loop (1 for w <= 8, else 2).
    tap_vectors: usize,
    degree: usize,
    /// `coeffs[d][p][h]`: coefficients of `v^p` for taps `8h .. 8h + 8` of axis d (the plan's
    /// per-axis least-squares weights; a lower-degree axis is padded with zero coefficients).
    coeffs: [[[f32x8; 2]; MAX_DEGREE + 1]; 3],
    /// `coeffs` with the x axis's taps in the lanes [`x_window`] loads them into (`wx` of the
    /// fast path).
    fast_coeffs: [[[f32x8; 2]; MAX_DEGREE + 1]; 3],
    /// For a point whose x window crosses kx = 0 by `s` taps (`start = -s`, `0 < s < w`),
    /// `[s][0]` the x coefficients of its direct window read from x = 0 and `[s][1]` those of
    /// its mirrored window read from x = 1, each in [`x_window`]'s lanes (zero where the lane
    /// is not one of that window's taps). See [`Setup::fast_entries`].
    mirror_coeffs: [[[f32x8; MAX_DEGREE + 1]; 2]; 8],
    /// For a point whose x window passes the x Nyquist `Mx/2` by `e` taps (`0 < e < w`),
    /// `[e][0]` the x coefficients of its direct window (taps up to `Mx/2`) and `[e][1]` those
    /// of its wrapped window, read mirrored from `x = Mx/2 - e` (tap `w - 1 - pos`).
    nyquist_coeffs: [[[f32x8; MAX_DEGREE + 1]; 2]; 8],
    /// Per axis, all ones in the lanes of real taps (`t < widths[d]`).
    valid: [i32x8; 3],
    /// Every float offset into the spectrum fits an i32 (the fast path computes them so).
    fits_i32: bool,
}

/// A fast-path point after its setup: the window's base, the y/z offsets and signed weights,
/// the x weights, and the flip and sign to apply. Its existence certifies `window_n`'s
/// contract for `data` (only [`Setup::fast_setup`] makes one).
#[derive(Clone, Copy, Debug)]
pub struct FastTaps {
    base: usize,
    /// The data length the loads were checked against (channels of one plan share it).
    len: usize,
    yo: [i32; 8],
    zo: [i32; 8],
    yw: [f32; 8],
    zw: [f32; 8],
    wx: f32x8,
    flip: bool,
    sign: f32,
}

impl Default for FastTaps {
    fn default() -> FastTaps {
        FastTaps {
            base: 0,
            len: 0,
            yo: [0; 8],
            zo: [0; 8],
            yw: [0.0; 8],
            zw: [0.0; 8],
            wx: ZERO,
            flip: false,
            sign: 1.0,
        }
    }
}

/// Asks for the line holding `data[at]` to be brought into L2 (`prefetcht1`): a hint, no load;
/// an index out of range prefetches an unrelated line, harmlessly. See [`FastTaps::prefetch`].
#[inline(always)]
#[allow(unsafe_code)]
pub(crate) fn prefetch(data: &[f32], at: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use core::arch::x86_64::{_mm_prefetch, _MM_HINT_T1};
        // SAFETY: a prefetch reads nothing into the program and cannot fault, whatever the
        // address; `wrapping_add` forms the address without `add`'s in-bounds requirement, so
        // no range check (two per tap row, a branch each) is needed.
        unsafe { _mm_prefetch::<_MM_HINT_T1>(data.as_ptr().wrapping_add(at).cast::<i8>()) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (data, at);
}

impl FastTaps {
    /// Prefetches the lines of each of the `NZ x NY` tap rows this point will load (the first
    /// and the last of the row's `2N` floats: a row of 5 or more taps straddles two lines about
    /// half the time, and leaving the second to the load itself cost ~15% of a cold view). Issued
    /// by the walk right after the point's setup, while the rest of the chunk is set up: the
    /// misses of the whole chunk are then in flight together (a prefetch retires without
    /// waiting for its line), where the loads alone would wait on them a few points at a time.
    /// A view's slice touches 1.5-5 MB of the spectrum, nearly all of it not in cache. Only
    /// kernels up to [`PREFETCH_MAX_WIDTH`] wide do this (wider, it costs more than it hides).
    #[inline(always)]
    pub(crate) fn prefetch<const N: usize, const NY: usize, const NZ: usize>(&self, data: &[f32]) {
        for iz in 0..NZ.min(8) {
            let zb = self.base + self.zo[iz] as usize;
            for iy in 0..NY.min(8) {
                let at = zb + self.yo[iy] as usize;
                prefetch(data, at);
                prefetch(data, at + 2 * N - 1);
            }
        }
    }
}

/// The load half of [`Setup::fast_point`].
#[inline(always)]
pub fn fast_finish<V: Vector, const N: usize, const NY: usize, const NZ: usize>(
    data: &[f32],
    p: &FastTaps,
) -> Complex32 {
    // Another channel of the same plan has the same length; anything shorter is a bug.
    assert!(
        data.len() >= p.len,
        "fast taps checked for a longer spectrum"
    );
    // SAFETY: `p` came from `Setup::fast_setup::<V, N, NY, NZ>` on a spectrum of `p.len <=
    // data.len()` floats, which checked `base + max y + max z + V::FLOATS <= p.len`:
    // window_n's contract (offsets are non-negative, masked row indices times positive
    // strides, and fit i32).
    #[allow(unsafe_code)]
    let [acc] =
        unsafe { window_n::<f32, V, N, NY, NZ, 1>(data, p.base, &p.zo, &p.zw, &p.yo, &p.yw) };
    let (l0, l1) = crate::simd::duplicate_lanes(p.wx);
    let v = acc.mul(V::from_halves(l0, l1)).reduce_complex();
    let v = if p.flip { v.conj() } else { v };
    v * p.sign
}

/// fvr-core's `Interpolator::at` rule for the x axis of a slice point: kx is wrapped into
/// [-1/2, 1/2] (one period sign per unit shift when the x period sign is negative, i.e.
/// `negative_x`), then `Q(k) = conj Q(-k)` brings it to kx >= 0. Returns the folded
/// frequency, whether to conjugate the value (`flip`) and the sign to multiply it by.
#[inline(always)]
pub(crate) fn fold_x(k: [f64; 3], negative_x: bool) -> ([f64; 3], bool, f32) {
    // x wrap: shift by round(kx) (0 whenever |kx| < 1/2, the common case).
    let (k0, sign) = if k[0].abs() < 0.5 {
        (k[0], 1.0f32)
    } else {
        let shift = k[0].round();
        let odd = negative_x && (shift as i64) % 2 != 0;
        (k[0] - shift, if odd { -1.0 } else { 1.0 })
    };
    let flip = k0 < 0.0;
    let k = if flip {
        [-k0, -k[1], -k[2]]
    } else {
        [k0, k[1], k[2]]
    };
    (k, flip, sign)
}

/// The integer value of an integral f64 of magnitude below 2^51, by the 1.5 * 2^52 trick
/// (three instructions, where `as i64` saturates in six). Garbage for other inputs, which the
/// callers' range checks then reject.
#[inline(always)]
fn exact_int(x: f64) -> i64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    (x + MAGIC).to_bits() as i64 - MAGIC.to_bits() as i64
}

/// Taps 0..8 of the three axes' weights by Horner's rule for degree `D` (unrolled).
#[inline(always)]
fn horner3<const D: usize>(c: &[[[f32x8; 2]; MAX_DEGREE + 1]; 3], v: [f32x8; 3]) -> [f32x8; 3] {
    let mut w = [c[0][D][0], c[1][D][0], c[2][D][0]];
    for p in (0..D).rev() {
        for d in 0..3 {
            w[d] = w[d].mul_add(v[d], c[d][p][0]);
        }
    }
    w
}

/// The start of a fast point's setup ([`Setup::fast_setup`]).
#[derive(Clone, Copy)]
struct FastStart {
    start: [i64; 3],
    v: [f32x8; 3],
    flip: bool,
    sign: f32,
}

/// What [`Setup::point`] returns besides the taps: conjugate the sum (Hermitian flip), and the
/// x period sign.
#[derive(Clone, Copy, Debug)]
pub struct PointFix {
    /// Conjugate the value.
    pub flip: bool,
    /// Multiply by this sign.
    pub sign: f32,
}

impl Setup {
    /// Constants for `spectrum`.
    pub fn new(spectrum: &Spectrum) -> Setup {
        let plan = spectrum.plan();
        let g = plan.grid();
        let tables = plan.axis_tables();
        let table = tables[0];
        let degree = tables.iter().map(|t| t.degree()).max().unwrap_or(0);
        let row = spectrum.row_len();
        let mut coeffs = [[[ZERO; 2]; MAX_DEGREE + 1]; 3];
        for (d, t) in tables.iter().enumerate() {
            for (p, c) in t.coeffs().iter().enumerate().take(t.degree() + 1) {
                for (h, v) in coeffs[d][p].iter_mut().enumerate() {
                    let mut a = [0.0f32; 8];
                    a.copy_from_slice(&c[8 * h..8 * h + 8]);
                    *v = f32x8::new(a);
                }
            }
        }
        let mut fast_coeffs = coeffs;
        for (p, c) in fast_coeffs[0].iter_mut().enumerate() {
            let taps = coeffs[0][p][0].to_array();
            c[0] = f32x8::new(core::array::from_fn(|lane| {
                x_window_tap(16, table.width(), lane).map_or(0.0, |t| taps[t])
            }));
        }
        // Window position `pos` from x = 0 holds tap `pos + s`; from x = 1, the mirrored tap
        // `j = -(1 + pos)`, i.e. tap `s - 1 - pos`.
        let mut mirror_coeffs = [[[ZERO; MAX_DEGREE + 1]; 2]; 8];
        let mut nyquist_coeffs = [[[ZERO; MAX_DEGREE + 1]; 2]; 8];
        for (sh, (sets, nyq)) in mirror_coeffs
            .iter_mut()
            .zip(nyquist_coeffs.iter_mut())
            .enumerate()
            .skip(1)
        {
            for (p, c) in coeffs[0].iter().enumerate() {
                let taps = c[0].to_array();
                let lanes = |tap_of: &dyn Fn(usize) -> Option<usize>| {
                    f32x8::new(core::array::from_fn(|lane| {
                        x_window_tap(16, table.width(), lane)
                            .and_then(tap_of)
                            .filter(|&t| t < table.width().min(8))
                            .map_or(0.0, |t| taps[t])
                    }))
                };
                sets[0][p] = lanes(&|pos| Some(pos + sh));
                sets[1][p] = lanes(&|pos| (pos < sh).then(|| sh - 1 - pos));
                let w = table.width();
                nyq[0][p] = lanes(&|pos| (pos + sh < w).then_some(pos));
                nyq[1][p] = lanes(&|pos| (pos < sh && sh < w).then(|| w - 1 - pos));
            }
        }
        let signs = spectrum.period_signs();
        Setup {
            grid: [g[0] as i64, g[1] as i64, g[2] as i64],
            log2: [
                g[0].trailing_zeros(),
                g[1].trailing_zeros(),
                g[2].trailing_zeros(),
            ],
            negative: [signs[0] < 0.0, signs[1] < 0.0, signs[2] < 0.0],
            stride: [2, 2 * row, 2 * row * g[1]],
            widths: tables.map(|t| t.width()),
            tap_vectors: if tables.iter().all(|t| t.width() <= 8) {
                1
            } else {
                2
            },
            degree,
            coeffs,
            fast_coeffs,
            mirror_coeffs,
            nyquist_coeffs,
            valid: tables.map(|t| {
                i32x8::new([0, 1, 2, 3, 4, 5, 6, 7].map(|l| if l < t.width() { -1 } else { 0 }))
            }),
            fits_i32: 2 * spectrum.data().len() + 64 < i32::MAX as usize,
        }
    }

    /// Taps per axis (x, y, z).
    pub fn widths(&self) -> [usize; 3] {
        self.widths
    }

    /// `f32x8` vectors an x window needs (`ceil(w / 4)`, the widest axis's `w`: the general
    /// path's windows hold any axis's taps).
    pub fn vectors(&self) -> usize {
        self.widths.iter().max().map_or(1, |w| w.div_ceil(4))
    }

    /// All tap weights of one axis at offset `u` (Horner in `v = 2u - 1`, vectors of taps).
    #[inline(always)]
    fn weights(&self, d: usize, u: f32) -> [f32; MAX_WIDTH] {
        let v = f32x8::splat(2.0 * u - 1.0);
        let mut out = [0.0f32; MAX_WIDTH];
        let c = &self.coeffs[d];
        for h in 0..self.tap_vectors {
            let mut acc = c[self.degree][h];
            for p in (0..self.degree).rev() {
                acc = acc.mul_add(v, c[p][h]);
            }
            out[8 * h..8 * h + 8].copy_from_slice(&acc.to_array());
        }
        out
    }

    /// Offsets (floats), signed weights and the largest offset of the first `N` taps of axis
    /// `d` (1 or 2) from `start`, eight lanes at once in i32 (the fast path runs only when
    /// every spectrum offset fits an i32).
    #[inline(always)]
    fn taps8(&self, d: usize, start: i64, w: f32x8) -> ([i32; 8], [f32; 8], usize) {
        self.taps8_at(
            d,
            i32x8::splat(start as i32) + i32x8::new([0, 1, 2, 3, 4, 5, 6, 7]),
            w,
        )
    }

    /// [`Setup::taps8`] for the frequencies `j` (per lane), e.g. the mirrored `-(start + t)`.
    #[inline(always)]
    fn taps8_at(&self, d: usize, j: i32x8, w: f32x8) -> ([i32; 8], [f32; 8], usize) {
        let m = self.grid[d] as i32;
        let off = (j & i32x8::splat(m - 1)) * i32x8::splat(self.stride[d] as i32);
        let q = (j + i32x8::splat(m / 2)) >> self.log2[d];
        let sign = (q & i32x8::splat(if self.negative[d] { 1 } else { 0 })) << 31u32;
        let w: f32x8 = bytemuck::cast(bytemuck::cast::<f32x8, i32x8>(w) ^ sign);
        let lanes = (off & self.valid[d]).reduce_max();
        (off.to_array(), w.to_array(), lanes.max(0) as usize)
    }

    /// The common case in one pass, or `None`: all `N <= 8` x taps inside the stored half
    /// (no mirror, no wrap), every load inside `data`. Same value as [`Setup::point`] +
    /// [`evaluate`], with the width known at compile time and the x weights kept in a register.
    #[inline(always)]
    pub fn fast_point<V: Vector, const N: usize, const NY: usize, const NZ: usize>(
        &self,
        data: &[f32],
        k: [f64; 3],
    ) -> Option<Complex32> {
        let mut p = FastTaps::default();
        self.fast_setup::<V, N, NY, NZ>(data, k, &mut p)
            .then(|| fast_finish::<V, N, NY, NZ>(data, &p))
    }

    /// The setup half of [`Setup::fast_point`]: everything but the loads.
    #[inline(always)]
    pub fn fast_setup<V: Vector, const N: usize, const NY: usize, const NZ: usize>(
        &self,
        data: &[f32],
        k: [f64; 3],
        out: &mut FastTaps,
    ) -> bool {
        let Some(at) = self.fast_start::<V, N, NY, NZ>(k) else {
            return false;
        };
        self.fast_direct::<V, N>(data, at, out)
    }

    /// Every fast setup of a point at once: one entry in `out[0]` when its x taps lie inside
    /// the stored half ([`Setup::fast_setup`]), two when its window crosses kx = 0 or the x
    /// Nyquist ([`Setup::fast_split`]), 0 when the point needs the general path. The point's
    /// value is the sum of [`fast_finish`] over the entries. The fold and the tap starts are
    /// computed once for both tries.
    #[inline(always)]
    pub fn fast_entries<V: Vector, const N: usize, const NY: usize, const NZ: usize>(
        &self,
        data: &[f32],
        k: [f64; 3],
        out: &mut [FastTaps; 2],
    ) -> usize {
        let Some(at) = self.fast_start::<V, N, NY, NZ>(k) else {
            return 0;
        };
        if self.fast_direct::<V, N>(data, at, &mut out[0]) {
            1
        } else {
            self.fast_split::<V, N>(data, at, out)
        }
    }

    /// What every fast point needs first: the folded frequency's tap starts, the Horner
    /// arguments `2u - 1` per axis, the flip and the sign; `None` if the fast path cannot
    /// take widths `N`, `NY`, `NZ` with vectors `V` at all.
    #[inline(always)]
    fn fast_start<V: Vector, const N: usize, const NY: usize, const NZ: usize>(
        &self,
        k: [f64; 3],
    ) -> Option<FastStart> {
        let widths = [N, NY, NZ];
        if widths.iter().any(|&w| w > 8)
            || 2 * N > V::FLOATS
            || widths != self.widths
            || !self.fits_i32
        {
            return None;
        }
        let (k, flip, sign) = fold_x(k, self.negative[0]);
        let half = widths.map(|w| w as f64 * 0.5);
        let mut start = [0i64; 3];
        let mut v = [ZERO; 3];
        for d in 0..3 {
            let p = self.grid[d] as f64 * k[d] - half[d];
            let j0 = p.ceil();
            start[d] = exact_int(j0);
            v[d] = f32x8::splat(2.0 * ((j0 - p) as f32) - 1.0);
        }
        Some(FastStart {
            start,
            v,
            flip,
            sign,
        })
    }

    /// The fast setup of a point whose x taps all lie in the stored half (no mirror, no wrap).
    #[inline(always)]
    fn fast_direct<V: Vector, const N: usize>(
        &self,
        data: &[f32],
        at: FastStart,
        out: &mut FastTaps,
    ) -> bool {
        let FastStart {
            start,
            v,
            flip,
            sign,
        } = at;
        if start[0] < 0 || start[0] + N as i64 - 1 > self.grid[0] / 2 {
            return false;
        }
        // Horner, the three axes interleaved, unrolled for the plan's degree.
        let c = &self.fast_coeffs;
        let [wx, wy, wz] = match self.degree {
            4 => horner3::<4>(c, v),
            5 => horner3::<5>(c, v),
            6 => horner3::<6>(c, v),
            7 => horner3::<7>(c, v),
            8 => horner3::<8>(c, v),
            9 => horner3::<9>(c, v),
            10 => horner3::<10>(c, v),
            11 => horner3::<11>(c, v),
            12 => horner3::<12>(c, v),
            _ => {
                let mut w = [
                    c[0][self.degree][0],
                    c[1][self.degree][0],
                    c[2][self.degree][0],
                ];
                for p in (0..self.degree).rev() {
                    for d in 0..3 {
                        w[d] = w[d].mul_add(v[d], c[d][p][0]);
                    }
                }
                w
            }
        };
        // y and z taps for t = 0..8 at once: storage row `j & (m - 1)`, period count
        // `q = (j + m/2) >> log2 m`, and the period sign as the f32 sign bit (odd q, even n).
        let (yo, yw, ymax) = self.taps8(1, start[1], wy);
        let (zo, zw, zmax) = self.taps8(2, start[2], wz);
        let base = 2 * start[0] as usize;
        if base + ymax + zmax + V::FLOATS > data.len() {
            return false;
        }
        *out = FastTaps {
            base,
            len: data.len(),
            yo,
            zo,
            yw,
            zw,
            wx,
            flip,
            sign,
        };
        true
    }

    /// The fast path of a point whose `N` x taps cross kx = 0 (`-N < start < 0`: within
    /// `w/2` grid steps of the Hermitian plane, about 2% of a slice's points, all of them for
    /// a view along x), as two fast windows with real weights: the direct taps `j >= 0` read
    /// from x = 0, and the mirrored ones `j < 0` read at `-j` (x = 1.., rows `-jy`, `-jz`)
    /// with the window's sum conjugated (`Q = direct + conj(mirrored)`, `G(-j) = conj G(j)`),
    /// which is the second entry's flip toggled. A window past the x Nyquist (`start + N - 1 >
    /// Mx/2`, points near the slice's kx = ±1/2 edge) is split the same way: taps up to
    /// `Mx/2` direct, the rest one x period on (its sign) and mirrored at `x = Mx - j`.
    /// Returns the entries written to `out` (2), or 0 when the point needs the general path.
    /// Same taps and weights as [`Setup::point`].
    #[inline(always)]
    fn fast_split<V: Vector, const N: usize>(
        &self,
        data: &[f32],
        at: FastStart,
        out: &mut [FastTaps; 2],
    ) -> usize {
        let FastStart {
            start,
            v,
            flip,
            sign,
        } = at;
        let half_x = self.grid[0] / 2;
        let n = N as i64;
        // The direct window's base, the wrapped window's base, their x coefficient sets and
        // the wrapped window's sign. Both windows must lie inside the stored half (on grids
        // of 4 or 8 x cells a window can cross kx = 0 and the Nyquist at once: refused).
        let (base, mirror_base, sets, mirror_sign) = if start[0] < 0 {
            if start[0] <= -n || start[0] + n - 1 > half_x || -start[0] > half_x {
                return 0;
            }
            let s = (-start[0]) as usize;
            (0, 2, &self.mirror_coeffs[s.min(7)], sign)
        } else {
            // Taps j > Mx/2 are j - Mx: one x period (sign) and mirrored at x = Mx - j.
            let e = start[0] + n - 1 - half_x;
            if e <= 0 || e >= n || half_x - e < 0 {
                return 0;
            }
            let period = if self.negative[0] { -sign } else { sign };
            let x0 = (half_x - e) as usize;
            (
                2 * start[0] as usize,
                2 * x0,
                &self.nyquist_coeffs[(e as usize).min(7)],
                period,
            )
        };
        let horner = |c: &[f32x8; MAX_DEGREE + 1], v: f32x8| {
            let mut w = c[self.degree];
            for p in (0..self.degree).rev() {
                w = w.mul_add(v, c[p]);
            }
            w
        };
        let axis = |d: usize| -> [f32x8; MAX_DEGREE + 1] {
            core::array::from_fn(|p| self.fast_coeffs[d][p][0])
        };
        let (wy, wz) = (horner(&axis(1), v[1]), horner(&axis(2), v[2]));
        let lanes = i32x8::new([0, 1, 2, 3, 4, 5, 6, 7]);
        let (yo, yw, ymax) = self.taps8(1, start[1], wy);
        let (zo, zw, zmax) = self.taps8(2, start[2], wz);
        let (myo, myw, mymax) = self.taps8_at(1, -(i32x8::splat(start[1] as i32) + lanes), wy);
        let (mzo, mzw, mzmax) = self.taps8_at(2, -(i32x8::splat(start[2] as i32) + lanes), wz);
        if base.max(mirror_base) + ymax.max(mymax) + zmax.max(mzmax) + V::FLOATS > data.len() {
            return 0;
        }
        out[0] = FastTaps {
            base,
            len: data.len(),
            yo,
            zo,
            yw,
            zw,
            wx: horner(&sets[0], v[0]),
            flip,
            sign,
        };
        out[1] = FastTaps {
            base: mirror_base,
            len: data.len(),
            yo: myo,
            zo: mzo,
            yw: myw,
            zw: mzw,
            wx: horner(&sets[1], v[0]),
            flip: !flip,
            sign: mirror_sign,
        };
        2
    }

    /// Taps of y or z for frequencies `mirror * (start + t)`: storage offsets, signed weights.
    #[inline(always)]
    fn axis(&self, d: usize, start: i64, w: &[f32; MAX_WIDTH], mirror: i64, part: &mut Part<f32>) {
        let m = self.grid[d];
        let (offset, weight) = if d == 1 {
            (&mut part.y_offset, &mut part.y_weight)
        } else {
            (&mut part.z_offset, &mut part.z_weight)
        };
        for t in 0..self.widths[d] {
            let j = mirror * (start + t as i64);
            let q = (j + m / 2) >> self.log2[d];
            let r = (j & (m - 1)) as usize;
            offset[t] = r * self.stride[d];
            weight[t] = if self.negative[d] && q & 1 != 0 {
                -w[t]
            } else {
                w[t]
            };
        }
    }

    /// The taps of the point at frequency `k` (cycles per voxel), fvr-core's `Interpolator::at`
    /// decomposed: `Q(k) = sign * flip?(direct + conj mirrored)`.
    #[inline(always)]
    pub fn point(&self, k: [f64; 3], taps: &mut PointTaps<f32>) -> PointFix {
        let [w, wy, wz] = self.widths;
        let (k, flip, sign) = fold_x(k, self.negative[0]);
        let mut start = [0i64; 3];
        let mut weights = [[0.0f32; MAX_WIDTH]; 3];
        for d in 0..3 {
            let p = self.grid[d] as f64 * k[d] - self.widths[d] as f64 * 0.5;
            let j0 = p.ceil();
            start[d] = j0 as i64;
            weights[d] = self.weights(d, (j0 - p) as f32);
        }
        let mx = self.grid[0];
        let (d, m) = (&mut taps.direct, &mut taps.mirrored);
        d.x_len = 0;
        m.x_len = 0;
        for t in 0..w {
            let j = start[0] + t as i64;
            let q = (j + mx / 2 - 1) >> self.log2[0];
            let f = j - (q << self.log2[0]);
            let wt = if self.negative[0] && q & 1 != 0 {
                -weights[0][t]
            } else {
                weights[0][t]
            };
            if f >= 0 {
                d.x_index[d.x_len] = f as usize;
                d.x_weight[d.x_len] = wt;
                d.x_len += 1;
            } else {
                m.x_index[m.x_len] = (-f) as usize;
                m.x_weight[m.x_len] = wt;
                m.x_len += 1;
            }
        }
        if d.x_len > 0 {
            d.y_len = wy;
            d.z_len = wz;
            self.axis(1, start[1], &weights[1], 1, d);
            self.axis(2, start[2], &weights[2], 1, d);
        }
        if m.x_len > 0 {
            m.y_len = wy;
            m.z_len = wz;
            self.axis(1, start[1], &weights[1], -1, m);
            self.axis(2, start[2], &weights[2], -1, m);
        }
        PointFix { flip, sign }
    }
}

/// The per-point multiplier of Totsuka-Levoy shading, as fvr-core forms it:
/// `(ambient + diffuse R V.L) + i diffuse 2 pi k.L` in f64, rounded to f32 per part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shading {
    /// Unit light direction L.
    pub unit: [f64; 3],
    /// The real part, `ambient + diffuse R V.L`.
    pub re: f32,
    /// `diffuse 2 pi`: the imaginary part is this times `k.L`.
    pub scale: f64,
}

impl Shading {
    /// The multiplier for `light` on a view along `dir` with extinction `r` (0: plain).
    pub fn new(light: &fvr_core::Light, unit: [f64; 3], dir: [f64; 3], r: f64) -> Shading {
        let vl = dir[0] * unit[0] + dir[1] * unit[1] + dir[2] * unit[2];
        Shading {
            unit,
            re: (light.ambient + light.diffuse * r * vl) as f32,
            scale: light.diffuse * 2.0 * core::f64::consts::PI,
        }
    }

    /// The multiplier at frequency `k` (the view's own, before any wrap or flip).
    #[inline(always)]
    pub fn at(&self, k: [f64; 3]) -> Complex32 {
        let kl = k[0] * self.unit[0] + k[1] * self.unit[1] + k[2] * self.unit[2];
        Complex32::new(self.re, (self.scale * kl) as f32)
    }
}

/// Where one thread writes its column block: channel `c`'s row `ib` at
/// `out[c * chan + ib * stride + (a - cols.start)]`, each value times `pu[a] * pv[ib]` (and the
/// shading multiplier, if any).
pub(crate) struct BlockOut<'o> {
    pub cols: std::ops::Range<usize>,
    pub out: &'o mut [Complex32],
    pub stride: usize,
    pub chan: usize,
    pub pu: &'o [Complex32],
    pub pv: &'o [Complex32],
    pub shade: Option<Shading>,
    /// The view's band ([`fvr_core::band`], plain or exponentially cued): points past it are 0,
    /// their bounds summed into `tail` (per channel).
    pub band: Option<Band<'o>>,
    pub tail: &'o mut [f64],
}

/// The band cut of a view: squared radius and each channel's bounds under the view's kernels.
#[derive(Clone, Copy)]
pub(crate) struct Band<'b> {
    pub rc2: f64,
    pub bounds: &'b [fvr_core::band::Bounds],
}

/// Whether point `at` (frequency `k`) lies past the band: then every channel's value there is
/// written as 0 and its bound added to the channel's `tail` (per channel,
/// [`fvr_core::band::leaves_out`]).
#[inline(always)]
pub(crate) fn skipped(
    band: &Option<Band>,
    k: [f64; 3],
    out: &mut [Complex32],
    chan: usize,
    at: usize,
    tail: &mut [f64],
) -> bool {
    let Some(b) = band else {
        return false;
    };
    let Some(bin) = fvr_core::band::left_out_bin(k, b.rc2) else {
        return false;
    };
    for (c, (t, bounds)) in tail.iter_mut().zip(b.bounds).enumerate() {
        out[c * chan + at] = Complex32::new(0.0, 0.0);
        *t += bounds.bound2[bin];
    }
    true
}

/// What the slice value of point `p` (frequency `k`) is multiplied by as it is written: its
/// column and row phases `pu`, `pv` (with `1/(Lu Lv)`; [`BlockOut`]'s), and the shading
/// multiplier if lit. Fields rather than the `BlockOut`, whose `out` the fill loops hold.
#[inline(always)]
pub(crate) fn point_multiplier(
    pu: &[Complex32],
    pv: &[Complex32],
    shade: &Option<Shading>,
    p: &WalkPoint,
    k: [f64; 3],
) -> Complex32 {
    let phase = pu[p.a] * pv[p.ib];
    match shade {
        Some(s) => s.at(k) * phase,
        None => phase,
    }
}

/// The frequency of slice point `(a, ib)` as fvr-core's `Camera::frequency` forms it (`1/L` is
/// a power of two, so the products are the quotients).
#[inline(always)]
pub(crate) fn point_frequency(camera: &fvr_core::Camera, su: f64, sv: f64) -> [f64; 3] {
    let (right, up) = (camera.right, camera.up);
    [
        su * right[0] + sv * up[0],
        su * right[1] + sv * up[1],
        su * right[2] + sv * up[2],
    ]
}

/// The widest kernel whose fast points prefetch their tap rows ([`FastTaps::prefetch`]).
/// Measured with `fvr bench --phantom blobs:128 --views 64` (median ms per view, binaries
/// alternated 3-4 times): without the prefetch at w8 (`--tolerance 1e-6`) 2.45-2.91 ms against
/// 2.79-3.49 with it on 2 threads, 4.73-4.91 against 5.02-5.11 on one; at w7 (1e-5) it still
/// pays on one thread (3.44-3.52 with, 3.93-3.99 without; even on two) and at w5 clearly
/// (the views example, 2 threads: 1.22-1.54 with, 1.60-1.77 without). At w8 the `2 w^2 = 128`
/// prefetches of a point, twice its loads and nearly all for lines the previous point already
/// brought into L1, compete with the loads for the load ports; prefetching only the rows a
/// point adds recovered part of it at w8 and lost at w5, so the rule is by width.
const PREFETCH_MAX_WIDTH: usize = 7;

/// The width triples the plain fast path ([`fill_block`]) is compiled for, each with its row
/// layout: expands to `$call!(V, N, NY, NZ, NV)` for the triple `$widths` (`[wx, wy, wz]`;
/// the planner may take a tap off z, or off y and z), or to `$other` for any other triple
/// (widths above 8 take the table path). The renderer, the fast path's test and the `views`
/// example dispatch through this one list.
#[doc(hidden)]
#[macro_export]
macro_rules! plain_fast_path {
    ($widths:expr, $call:ident, $other:expr) => {
        match $widths {
            [1, 1, 1] => $call!($crate::simd::f32x8, 1, 1, 1, 1),
            [2, 2, 2] => $call!($crate::simd::f32x8, 2, 2, 2, 1),
            [3, 3, 3] => $call!($crate::simd::f32x8, 3, 3, 3, 1),
            [4, 4, 4] => $call!($crate::simd::f32x8, 4, 4, 4, 1),
            [4, 4, 3] => $call!($crate::simd::f32x8, 4, 4, 3, 1),
            [4, 3, 3] => $call!($crate::simd::f32x8, 4, 3, 3, 1),
            [5, 5, 5] => $call!($crate::simd::f32x16, 5, 5, 5, 2),
            [5, 5, 4] => $call!($crate::simd::f32x16, 5, 5, 4, 2),
            [5, 4, 4] => $call!($crate::simd::f32x16, 5, 4, 4, 2),
            [6, 6, 6] => $call!($crate::simd::f32x16, 6, 6, 6, 2),
            [6, 6, 5] => $call!($crate::simd::f32x16, 6, 6, 5, 2),
            [6, 5, 5] => $call!($crate::simd::f32x16, 6, 5, 5, 2),
            [7, 7, 7] => $call!($crate::simd::f32x16, 7, 7, 7, 2),
            [7, 7, 6] => $call!($crate::simd::f32x16, 7, 7, 6, 2),
            [7, 6, 6] => $call!($crate::simd::f32x16, 7, 6, 6, 2),
            [8, 8, 8] => $call!($crate::simd::f32x16, 8, 8, 8, 2),
            [8, 8, 7] => $call!($crate::simd::f32x16, 8, 8, 7, 2),
            [8, 7, 7] => $call!($crate::simd::f32x16, 8, 7, 7, 2),
            _ => $other,
        }
    };
}

/// Points per chunk of a row: all setups of a chunk first, then all its loads.
pub(crate) const CHUNK: usize = 32;

/// One slice point of a walk: column `a`, row `ib` (FFT order, `lv` the extra Nyquist row), its
/// index in the block's output and its frequency along `up`, `row_frequency(ib) / lv`.
#[derive(Clone, Copy, Default)]
pub(crate) struct WalkPoint {
    pub a: usize,
    pub ib: usize,
    pub at: usize,
    pub sv: f64,
}

/// Whether the points of a view's slice are walked along `up` (columns) rather than along
/// `right` (rows): along the image axis whose step moves least across the spectrum's slow
/// storage axes. Consecutive points share most of their taps either way; what the order
/// decides is how far apart the *new* taps of each step are. A step along z lands in another
/// plane (`My (Mx/2+1)` values away: another page for every tap row, which no hardware
/// prefetcher follows), a step along y in the next row of the same planes (a constant stride
/// the prefetchers do follow), a step along x in the same rows. `right` is horizontal
/// (`right[1] = 0` for the usual up vector), so for views near the x axis it points along z
/// and the row walk jumps planes at every point, while `up` then points along y.
/// Each point's value is the same in either order (no sums across points).
pub(crate) fn walk_along_up(camera: &fvr_core::Camera) -> bool {
    let cost = |v: [f64; 3]| 4.0 * v[2].abs() + v[1].abs();
    cost(camera.up) < cost(camera.right)
}

/// Calls `f` with the points of block `cols` (all rows `0..=lv`, output row stride `stride`) in
/// chunks of at most `chunk <= CHUNK` consecutive points of one walk line: rows of the block in
/// order when walking along `right`, its columns when `along_up` ([`walk_along_up`]).
#[inline(always)]
pub(crate) fn walk_block(
    camera: &fvr_core::Camera,
    along_up: bool,
    cols: std::ops::Range<usize>,
    stride: usize,
    chunk: usize,
    mut f: impl FnMut(&[WalkPoint]),
) {
    let lv = camera.lv;
    let inv_lv = 1.0 / lv as f64;
    let sv_of = |ib: usize| fvr_core::slice::row_frequency(ib, lv) as f64 * inv_lv;
    let c0 = cols.start;
    let mut pts = [WalkPoint::default(); CHUNK];
    let chunk = chunk.clamp(1, CHUNK);
    if along_up {
        let rows = lv + 1;
        for a in cols {
            let mut done = 0;
            while done < rows {
                let len = chunk.min(rows - done);
                for (i, p) in pts[..len].iter_mut().enumerate() {
                    let ib = done + i;
                    *p = WalkPoint {
                        a,
                        ib,
                        at: ib * stride + (a - c0),
                        sv: sv_of(ib),
                    };
                }
                f(&pts[..len]);
                done += len;
            }
        }
    } else {
        let width = cols.len();
        for ib in 0..=lv {
            let sv = sv_of(ib);
            let mut done = 0;
            while done < width {
                let len = chunk.min(width - done);
                for (i, p) in pts[..len].iter_mut().enumerate() {
                    let a = c0 + done + i;
                    *p = WalkPoint {
                        a,
                        ib,
                        at: ib * stride + (a - c0),
                        sv,
                    };
                }
                f(&pts[..len]);
                done += len;
            }
        }
    }
}

/// Fills the block `o` with the plain (real-weight) slice of every spectrum of `datas` (the
/// channels of one plan: the per-point setup is shared, the loads run once per channel).
pub(crate) fn fill_block<
    V: Vector,
    const N: usize,
    const NY: usize,
    const NZ: usize,
    const NV: usize,
>(
    setup: &Setup,
    datas: &[&[f32]],
    camera: &fvr_core::Camera,
    o: BlockOut,
) {
    let inv_lu = 1.0 / camera.lu as f64;
    let mut taps = PointTaps {
        direct: Part::empty(),
        mirrored: Part::empty(),
    };
    let Some(&first) = datas.first() else {
        return;
    };
    // Per chunk of a walk line: first every point's setup (independent iterations, no loads of
    // the spectrum), then every fast point's w^2 loads and FMAs (addresses already in L1), so
    // the out-of-order core overlaps points instead of waiting on one point's chain.
    // Up to two fast entries per point (a window crossing kx = 0 or the x Nyquist is two);
    // `add`: the entry adds to its point's value instead of setting it.
    let mut fast = [FastTaps::default(); 2 * CHUNK];
    let mut slot = [0usize; 2 * CHUNK];
    let mut mul = [Complex32::new(1.0, 0.0); 2 * CHUNK];
    let mut add = [false; 2 * CHUNK];
    let out = o.out;
    let tail = o.tail;
    let along_up = walk_along_up(camera);
    walk_block(camera, along_up, o.cols.clone(), o.stride, CHUNK, |pts| {
        let mut n = 0;
        for p in pts {
            let k = point_frequency(camera, p.a as f64 * inv_lu, p.sv);
            if skipped(&o.band, k, out, o.chan, p.at, tail) {
                continue;
            }
            let m = point_multiplier(o.pu, o.pv, &o.shade, p, k);
            // At most two entries per point and CHUNK points per call: room for two is left.
            let entries = match fast[n..].first_chunk_mut::<2>() {
                Some(pair) => setup.fast_entries::<V, N, NY, NZ>(first, k, pair),
                None => 0,
            };
            if entries > 0 {
                for i in n..n + entries {
                    if N <= PREFETCH_MAX_WIDTH {
                        fast[i].prefetch::<N, NY, NZ>(first);
                    }
                    slot[i] = p.at;
                    mul[i] = m;
                    add[i] = i > n;
                }
                n += entries;
            } else {
                let fix = setup.point(k, &mut taps);
                for (c, data) in datas.iter().enumerate() {
                    let v = evaluate::<f32, NV>(data, &taps);
                    let v = (if fix.flip { v.conj() } else { v }) * fix.sign;
                    out[c * o.chan + p.at] = v * m;
                }
            }
        }
        for (c, data) in datas.iter().enumerate() {
            let chan = &mut out[c * o.chan..];
            for (((t, &at), m), &add) in fast[..n]
                .iter()
                .zip(&slot[..n])
                .zip(&mul[..n])
                .zip(&add[..n])
            {
                let v = fast_finish::<V, N, NY, NZ>(data, t) * m;
                chan[at] = if add { chan[at] + v } else { v };
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part_for_test<W: Weight>(
        mk: impl Fn(usize) -> W,
        lo: usize,
        w: usize,
        row: usize,
    ) -> Part<W> {
        let mut p = Part::empty();
        for t in 0..w {
            p.x_index[t] = lo + t;
            p.x_weight[t] = mk(t);
            p.y_offset[t] = 2 * row * (t * 3 % 7);
            p.y_weight[t] = mk(t + 5);
            p.z_offset[t] = 2 * row * 7 * (t * 5 % 6);
            p.z_weight[t] = mk(t + 9);
        }
        p.x_len = w;
        p.y_len = w;
        p.z_len = w;
        p
    }

    /// The unchecked loads of `window_n`, up to the very last float of the data, against the
    /// bounds-checked scalar sum.
    #[test]
    #[allow(unsafe_code)]
    fn unchecked_window_matches_scalar_up_to_the_last_element() {
        use wide::f32x16;
        let data: Vec<f32> = (0..600)
            .map(|i| ((i * 37 % 101) as f32 - 50.0) * 0.01)
            .collect();
        let (zo, yo) = (
            [0, 100, 200, 300, 400, 0, 0, 0],
            [0, 20, 40, 60, 80, 0, 0, 0],
        );
        let w = [0.5f32, -0.25, 1.0, 0.75, 0.1, 0.0, 0.0, 0.0];
        let wc = w.map(|x| Complex32::new(x, 0.5 * x));
        // The farthest row ends exactly at data.len(): 104 + 400 + 80 + 16 = 600.
        let base = 104;
        // SAFETY: base + max z + max y + 16 = 600 = data.len() (window_n's contract).
        let [real] = unsafe { window_n::<f32, f32x16, 5, 5, 5, 1>(&data, base, &zo, &w, &yo, &w) };
        // SAFETY: as above.
        let [cplx] =
            unsafe { window_n::<Complex32, f32x16, 5, 5, 5, 1>(&data, base, &zo, &wc, &yo, &wc) };
        let mut part = Part::<f32>::empty();
        let mut partc = Part::<Complex32>::empty();
        for t in 0..5 {
            part.y_offset[t] = yo[t] as usize;
            part.z_offset[t] = zo[t] as usize;
            part.y_weight[t] = w[t];
            part.z_weight[t] = w[t];
            partc.y_offset[t] = yo[t] as usize;
            partc.z_offset[t] = zo[t] as usize;
            partc.y_weight[t] = wc[t];
            partc.z_weight[t] = wc[t];
        }
        part.y_len = 5;
        part.z_len = 5;
        partc.y_len = 5;
        partc.z_len = 5;
        let (r, c) = (real.to_complex(), cplx.to_complex());
        for lane in 0..8 {
            // The overlapping halves of `x_window`: lanes 4..8 hold taps 1..5 (tap 4 new).
            let held = if lane < 4 { lane } else { lane - 3 };
            assert_eq!(
                x_window_tap(16, 5, lane),
                (lane < 4 || held == 4).then_some(held)
            );
            // One x tap of weight 1 at the held column picks out that lane.
            part.x_len = 1;
            part.x_index[0] = base / 2 + held;
            part.x_weight[0] = 1.0;
            partc.x_len = 1;
            partc.x_index[0] = base / 2 + held;
            partc.x_weight[0] = Complex32::new(1.0, 0.0);
            let want = accumulate_scalar(&data, &part);
            let wantc = accumulate_scalar(&data, &partc);
            assert!((r[lane] - want).norm() < 1e-5, "lane {lane}");
            assert!((c[lane] - wantc).norm() < 1e-5, "lane {lane}");
        }
    }

    /// Points whose x window crosses kx = 0 or the x Nyquist: the two fast windows of
    /// `fast_entries` sum to the general path's value, for every fast width (f32x8
    /// and the overlapping f32x16 halves), both flips, odd and even grids' period signs.
    #[test]
    #[cfg_attr(miri, ignore = "plans and prepares spectra: hours under Miri")]
    fn mirrored_fast_windows_match_the_general_path() {
        use fvr_core::{Background, Plan, PlanRequest};
        fn check<V: Vector, const N: usize, const NY: usize, const NZ: usize>(
            plan: &Plan,
            dims: [usize; 3],
        ) {
            let volume: Vec<f32> = (0..dims.iter().product::<usize>())
                .map(|i| ((i * 7919 % 1013) as f32 - 500.0) * 1e-3)
                .collect();
            let mut buf = crate::SpectrumBuf::new(plan);
            crate::prepare_into(plan, &volume, Background::Value(0.0), 1, &mut buf).unwrap();
            let spec = buf.spectrum().unwrap();
            let setup = Setup::new(&spec);
            let data: &[f32] = bytemuck::cast_slice(spec.data());
            let mx = plan.grid()[0] as f64;
            let mut taps = PointTaps {
                direct: Part::empty(),
                mirrored: Part::empty(),
            };
            let mut pair = [FastTaps::default(); 2];
            let mut hits = 0;
            for i in 0..400 {
                let f = i as f64 * 0.618_034 % 1.0;
                // kx within w/2 grid steps of 0 or of the x Nyquist, of either sign; ky, kz
                // anywhere.
                let kx = (f - 0.5) * N as f64 / mx + if i % 2 == 1 { 0.5 } else { 0.0 };
                let k = [
                    kx,
                    (i as f64 * 0.377) % 1.0 - 0.5,
                    (i as f64 * 0.291) % 1.0 - 0.5,
                ];
                let fix = setup.point(k, &mut taps);
                let want = evaluate::<f32, 4>(data, &taps);
                let want = (if fix.flip { want.conj() } else { want }) * fix.sign;
                if setup.fast_entries::<V, N, NY, NZ>(data, k, &mut pair) == 2 {
                    hits += 1;
                    let got = fast_finish::<V, N, NY, NZ>(data, &pair[0])
                        + fast_finish::<V, N, NY, NZ>(data, &pair[1]);
                    assert!(
                        (got - want).norm() <= 1e-5 * (1.0 + want.norm()),
                        "w {N}, k {k:?}: {got} vs {want}"
                    );
                }
            }
            assert!(hits > 100, "w {N}: only {hits} mirrored points");
        }
        let mut widths = Vec::new();
        for dims in [[16, 12, 14], [15, 13, 11]] {
            for eps in [
                1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7,
            ] {
                let plan = Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap();
                let w = plan.widths();
                widths.push(w);
                macro_rules! checked {
                    ($v:ty, $n:tt, $ny:tt, $nz:tt, $nv:tt) => {
                        check::<$v, $n, $ny, $nz>(&plan, dims)
                    };
                }
                crate::plain_fast_path!(w, checked, {});
            }
        }
        for w in 3..=8 {
            assert!(
                widths.iter().any(|v| v[0] == w),
                "width {w} not covered: {widths:?}"
            );
        }
        assert!(
            widths.iter().any(|v| v[2] < v[0]),
            "no narrowed plan covered: {widths:?}"
        );
    }

    /// `window_taps` (the depth cues' accumulation) against the scalar sum for complex
    /// weights, at every row layout `cued::x_layout` dispatches: one f32x8, one f32x16, three
    /// f32x8 and two f32x16 (the last two take the single-accumulator loop).
    #[test]
    #[allow(unsafe_code)]
    fn window_taps_match_scalar_for_every_layout() {
        use wide::f32x16;
        let row = 40;
        let data: Vec<f32> = (0..2 * row * 17 * 17 + 64)
            .map(|i| ((i * 7919 % 1013) as f32 - 500.0) * 1e-3)
            .collect();
        fn run<V: Vector, const NV: usize>(data: &[f32], row: usize, w: usize) {
            let mk = |t: usize| Complex32::new(0.1 + 0.07 * t as f32, 0.3 - 0.05 * t as f32);
            let part = part_for_test(mk, 3, w.min(MAX_WIDTH), row);
            let mut zo = [0i32; MAX_WIDTH];
            let mut yo = [0i32; MAX_WIDTH];
            let mut zw = [Complex32::new(0.0, 0.0); MAX_WIDTH];
            let mut yw = zw;
            for t in 0..w {
                zo[t] = part.z_offset[t] as i32;
                yo[t] = part.y_offset[t] as i32;
                zw[t] = part.z_weight[t];
                yw[t] = part.y_weight[t];
            }
            let base = 2 * part.x_index[0];
            let reach =
                base + *zo.iter().max().unwrap() as usize + *yo.iter().max().unwrap() as usize;
            assert!(reach + V::FLOATS * NV <= data.len());
            // SAFETY: checked just above (window_taps' contract); offsets are non-negative.
            let acc =
                unsafe { window_taps::<Complex32, V, NV>(data, base, &zo, &zw, w, &yo, &yw, w) };
            let mut xw = [Complex32::new(0.0, 0.0); MAX_WIDTH];
            xw[..w].copy_from_slice(&part.x_weight[..w]);
            let got = Complex32::dot_lanes(&acc, &xw);
            let want = accumulate_scalar(data, &part);
            assert!(
                (got - want).norm() <= 1e-5 * (1.0 + want.norm()),
                "w {w}, {} x {NV}: {got} vs {want}",
                V::FLOATS
            );
        }
        for w in 1..=4 {
            run::<f32x8, 1>(&data, row, w);
        }
        for w in 5..=8 {
            run::<f32x16, 1>(&data, row, w);
        }
        for w in 9..=12 {
            run::<f32x8, 3>(&data, row, w);
        }
        for w in 13..=16 {
            run::<f32x16, 2>(&data, row, w);
        }
    }

    #[test]
    fn simd_sum_matches_scalar_for_real_and_complex_weights() {
        let row = 20;
        let data: Vec<f32> = (0..2 * row * 7 * 6)
            .map(|i| ((i * 7919 % 1013) as f32 - 500.0) * 1e-3)
            .collect();
        for w in 1..=8usize {
            let real = part_for_test(|t| 0.1 + 0.07 * t as f32, 3, w, row);
            let cplx = part_for_test(
                |t| Complex32::new(0.1 + 0.07 * t as f32, 0.3 - 0.05 * t as f32),
                3,
                w,
                row,
            );
            let close = |a: Complex32, b: Complex32| (a - b).norm() <= 1e-5 * (1.0 + b.norm());
            let (r1, r2) = (
                accumulate::<f32, 2>(&data, &real),
                accumulate_scalar(&data, &real),
            );
            assert!(close(r1, r2), "w={w}: {r1} vs {r2}");
            let (c1, c2) = (
                accumulate::<Complex32, 2>(&data, &cplx),
                accumulate_scalar(&data, &cplx),
            );
            assert!(close(c1, c2), "w={w}: {c1} vs {c2}");
            // Complex weights with zero imaginary parts are the real weights.
            let as_c = part_for_test(|t| Complex32::new(0.1 + 0.07 * t as f32, 0.0), 3, w, row);
            assert!(close(accumulate::<Complex32, 2>(&data, &as_c), r1));
        }
        // A window that does not fit, and loads past the end, fall back to the scalar sum.
        let mut wide = part_for_test(|t| 1.0 + t as f32, 0, 4, row);
        wide.x_index[3] = 15;
        assert_eq!(
            accumulate::<f32, 1>(&data, &wide),
            accumulate_scalar(&data, &wide)
        );
        let tail = part_for_test(|t| 1.0 + t as f32, row - 2, 2, row);
        let near_end = &data[..tail.z_offset.iter().max().unwrap() + 2 * row * 6 + 2 * row];
        let v = accumulate::<f32, 4>(near_end, &tail);
        assert!((v - accumulate_scalar(near_end, &tail)).norm() < 1e-4);
    }
}
