//! A "vertical" FFT: one transform down the columns of a matrix of rows, every butterfly
//! applied to whole rows of `f32x8` vectors.
//!
//! The strided passes (y and z of the 3D prepare, the columns of the image's inverse 2D FFT)
//! transform many lines that sit side by side in memory: element r of every line lies in row r.
//! Instead of gathering each line, transforming it and scattering it back, this runs the
//! butterflies on rows: the twiddle of a butterfly is the same for every column, so it is
//! broadcast once and the vector loop runs over `s * V` contiguous vectors. No transpose, all
//! lanes busy, unit stride.
//!
//! The algorithm is Stockham's autosort (no bit reversal): radix-4 stages (one radix-2 stage
//! when log2 n is odd), ping-ponging between the data and a scratch matrix of the same size.
//! Stage with sub-length `L = r m` and stride `s`:
//!
//! ```text
//! y[q + s (r p + k)] = w_L^{p k} sum_j x[q + s (p + j m)] w_r^{j k},   p < m, q < s, k < r
//! ```
//!
//! Rows at or beyond `filled` are known zeros (zero padding): the first stage never reads them,
//! and when `filled <= n / 2` it runs a pruned butterfly on the first half only.

use crate::simd::{cmul_splat, mul_i, mul_neg_i, ZERO};
use num_complex::Complex32;
use wide::f32x8;

/// Direction of a transform.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// `exp(-2 pi i ...)`.
    Forward,
    /// `exp(+2 pi i ...)` (unnormalised).
    Inverse,
}

#[derive(Clone, Debug)]
struct Stage {
    radix: usize,
    /// m = L / radix.
    m: usize,
    /// s: rows per element group.
    s: usize,
    /// `(w_L^{pk}).re, .im` splats for p in 0..m, k in 1..radix.
    twiddles: Vec<(f32x8, f32x8)>,
}

/// A plan for vertical transforms of `n` rows (a power of two >= 1).
#[derive(Clone, Debug)]
pub struct VPlan {
    n: usize,
    direction: Direction,
    stages: Vec<Stage>,
}

impl VPlan {
    /// Plans a transform of `n` rows; `None` unless n is a power of two.
    pub fn new(n: usize, direction: Direction) -> Option<VPlan> {
        if n == 0 || !n.is_power_of_two() {
            return None;
        }
        let sign = match direction {
            Direction::Forward => -1.0,
            Direction::Inverse => 1.0,
        };
        let mut stages = Vec::new();
        let (mut len, mut s) = (n, 1usize);
        while len > 1 {
            let radix = if len % 4 == 0 { 4 } else { 2 };
            let m = len / radix;
            let mut twiddles = Vec::with_capacity(m * (radix - 1));
            for p in 0..m {
                for k in 1..radix {
                    let ph = sign * 2.0 * core::f64::consts::PI * (p * k) as f64 / len as f64;
                    twiddles.push((f32x8::splat(ph.cos() as f32), f32x8::splat(ph.sin() as f32)));
                }
            }
            stages.push(Stage {
                radix,
                m,
                s,
                twiddles,
            });
            len = m;
            s *= radix;
        }
        Some(VPlan {
            n,
            direction,
            stages,
        })
    }

    /// Rows per transform.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the plan is the trivial length-1 transform.
    pub fn is_empty(&self) -> bool {
        self.n <= 1
    }

    /// The direction.
    pub fn direction(&self) -> Direction {
        self.direction
    }

    /// Transforms the `n` rows of `data` (row r is `data[r * v..][..v]`) in place, column by
    /// column, using `scratch` (at least as long). Rows at or beyond `filled` are taken as zero
    /// whatever they hold. Returns false (and does nothing) if a buffer is too short.
    pub fn run(&self, data: &mut [f32x8], scratch: &mut [f32x8], v: usize, filled: usize) -> bool {
        let total = self.n * v;
        if data.len() < total || scratch.len() < total {
            return false;
        }
        let data = &mut data[..total];
        let scratch = &mut scratch[..total];
        if self.stages.is_empty() {
            if filled == 0 {
                data.fill(ZERO);
            }
            return true;
        }
        let fwd = self.direction == Direction::Forward;
        let filled = filled.min(self.n);
        // First stage: reads only rows below `filled`.
        let first = &self.stages[0];
        let half = first.m * (first.radix / 2);
        if filled <= half {
            data[filled * v..half * v].fill(ZERO);
            match (first.radix, fwd) {
                (4, true) => radix4_half::<true>(first, data, scratch, v),
                (4, false) => radix4_half::<false>(first, data, scratch, v),
                _ => radix2_half(first, data, scratch, v),
            }
        } else {
            data[filled * v..].fill(ZERO);
            match (first.radix, fwd) {
                (4, true) => radix4::<true>(first, data, scratch, v),
                (4, false) => radix4::<false>(first, data, scratch, v),
                _ => radix2(first, data, scratch, v),
            }
        }
        let mut in_scratch = true;
        for st in &self.stages[1..] {
            let (x, y) = if in_scratch {
                (&*scratch, &mut *data)
            } else {
                (&*data, &mut *scratch)
            };
            match (st.radix, fwd) {
                (4, true) => radix4::<true>(st, x, y, v),
                (4, false) => radix4::<false>(st, x, y, v),
                _ => radix2(st, x, y, v),
            }
            in_scratch = !in_scratch;
        }
        if in_scratch {
            data.copy_from_slice(scratch);
        }
        true
    }
}

/// `-i v` for a forward transform, `+i v` for an inverse one.
#[inline(always)]
fn rot<const FWD: bool>(v: f32x8) -> f32x8 {
    if FWD {
        mul_neg_i(v)
    } else {
        mul_i(v)
    }
}

fn radix4<const FWD: bool>(st: &Stage, x: &[f32x8], y: &mut [f32x8], v: usize) {
    let len = st.s * v;
    let m = st.m;
    for (p, out) in y.chunks_exact_mut(4 * len).enumerate().take(m) {
        let x0 = &x[p * len..][..len];
        let x1 = &x[(p + m) * len..][..len];
        let x2 = &x[(p + 2 * m) * len..][..len];
        let x3 = &x[(p + 3 * m) * len..][..len];
        let (y0, rest) = out.split_at_mut(len);
        let (y1, rest) = rest.split_at_mut(len);
        let (y2, y3) = rest.split_at_mut(len);
        if p == 0 {
            for i in 0..len {
                let a0 = x0[i] + x2[i];
                let a1 = x0[i] - x2[i];
                let a2 = x1[i] + x3[i];
                let a3 = rot::<FWD>(x1[i] - x3[i]);
                y0[i] = a0 + a2;
                y1[i] = a1 + a3;
                y2[i] = a0 - a2;
                y3[i] = a1 - a3;
            }
        } else {
            let t = &st.twiddles[3 * p..3 * p + 3];
            let (w1r, w1i) = t[0];
            let (w2r, w2i) = t[1];
            let (w3r, w3i) = t[2];
            for i in 0..len {
                let a0 = x0[i] + x2[i];
                let a1 = x0[i] - x2[i];
                let a2 = x1[i] + x3[i];
                let a3 = rot::<FWD>(x1[i] - x3[i]);
                y0[i] = a0 + a2;
                y1[i] = cmul_splat(a1 + a3, w1r, w1i);
                y2[i] = cmul_splat(a0 - a2, w2r, w2i);
                y3[i] = cmul_splat(a1 - a3, w3r, w3i);
            }
        }
    }
}

/// First radix-4 stage (s = 1) when rows from n/2 on are zero: x2 = x3 = 0.
fn radix4_half<const FWD: bool>(st: &Stage, x: &[f32x8], y: &mut [f32x8], v: usize) {
    let len = st.s * v;
    let m = st.m;
    for (p, out) in y.chunks_exact_mut(4 * len).enumerate().take(m) {
        let x0 = &x[p * len..][..len];
        let x1 = &x[(p + m) * len..][..len];
        let (y0, rest) = out.split_at_mut(len);
        let (y1, rest) = rest.split_at_mut(len);
        let (y2, y3) = rest.split_at_mut(len);
        let t = &st.twiddles[3 * p..3 * p + 3];
        let (w1r, w1i) = t[0];
        let (w2r, w2i) = t[1];
        let (w3r, w3i) = t[2];
        for i in 0..len {
            let a = x0[i];
            let b = x1[i];
            let rb = rot::<FWD>(b);
            y0[i] = a + b;
            y1[i] = cmul_splat(a + rb, w1r, w1i);
            y2[i] = cmul_splat(a - b, w2r, w2i);
            y3[i] = cmul_splat(a - rb, w3r, w3i);
        }
    }
}

fn radix2(st: &Stage, x: &[f32x8], y: &mut [f32x8], v: usize) {
    let len = st.s * v;
    let m = st.m;
    for (p, out) in y.chunks_exact_mut(2 * len).enumerate().take(m) {
        let x0 = &x[p * len..][..len];
        let x1 = &x[(p + m) * len..][..len];
        let (y0, y1) = out.split_at_mut(len);
        let (wr, wi) = st.twiddles[p];
        if p == 0 {
            for i in 0..len {
                y0[i] = x0[i] + x1[i];
                y1[i] = x0[i] - x1[i];
            }
        } else {
            for i in 0..len {
                y0[i] = x0[i] + x1[i];
                y1[i] = cmul_splat(x0[i] - x1[i], wr, wi);
            }
        }
    }
}

/// First radix-2 stage when the second half is zero.
fn radix2_half(st: &Stage, x: &[f32x8], y: &mut [f32x8], v: usize) {
    let len = st.s * v;
    for (p, out) in y.chunks_exact_mut(2 * len).enumerate().take(st.m) {
        let x0 = &x[p * len..][..len];
        let (y0, y1) = out.split_at_mut(len);
        let (wr, wi) = st.twiddles[p];
        for i in 0..len {
            y0[i] = x0[i];
            y1[i] = cmul_splat(x0[i], wr, wi);
        }
    }
}

/// Vectors per row for `cols` complex columns.
pub const fn row_vectors(cols: usize) -> usize {
    (2 * cols).div_ceil(8)
}

/// Copies `src` (complex) into the vector row `dst`, zero-padding the tail.
#[inline]
pub fn put_row(dst: &mut [f32x8], src: &[Complex32]) {
    let floats: &[f32] = bytemuck::cast_slice(src);
    let mut chunks = floats.chunks_exact(8);
    let mut i = 0;
    for c in &mut chunks {
        dst[i] = f32x8::new(c.try_into().unwrap_or([0.0; 8]));
        i += 1;
    }
    let rem = chunks.remainder();
    if !rem.is_empty() {
        let mut a = [0.0f32; 8];
        a[..rem.len()].copy_from_slice(rem);
        dst[i] = f32x8::new(a);
        i += 1;
    }
    for d in &mut dst[i..] {
        *d = ZERO;
    }
}

/// Copies the vector row `src` into `dst` (complex), times `phase` (a scalar).
#[inline]
pub fn take_row(dst: &mut [Complex32], src: &[f32x8], phase: Complex32) {
    let floats: &mut [f32] = bytemuck::cast_slice_mut(dst);
    let (wr, wi) = (f32x8::splat(phase.re), f32x8::splat(phase.im));
    let mut chunks = floats.chunks_exact_mut(8);
    let mut i = 0;
    for c in &mut chunks {
        c.copy_from_slice(&cmul_splat(src[i], wr, wi).to_array());
        i += 1;
    }
    let rem = chunks.into_remainder();
    if !rem.is_empty() {
        let a = cmul_splat(src[i], wr, wi).to_array();
        let n = rem.len();
        rem.copy_from_slice(&a[..n]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dft(x: &[Complex32], sign: f64) -> Vec<Complex32> {
        let n = x.len();
        (0..n)
            .map(|k| {
                let mut acc = (0.0f64, 0.0f64);
                for (j, v) in x.iter().enumerate() {
                    let ph = sign * 2.0 * core::f64::consts::PI * ((j * k) % n) as f64 / n as f64;
                    let (s, c) = ph.sin_cos();
                    acc.0 += v.re as f64 * c - v.im as f64 * s;
                    acc.1 += v.re as f64 * s + v.im as f64 * c;
                }
                Complex32::new(acc.0 as f32, acc.1 as f32)
            })
            .collect()
    }

    #[test]
    fn columns_match_dft_every_length_and_pruning() {
        let cols = 5; // not a multiple of 4: exercises the padded tail
        let v = row_vectors(cols);
        for n in [1usize, 2, 4, 8, 16, 32, 64, 128, 512] {
            for dir in [Direction::Forward, Direction::Inverse] {
                for filled in [n, n / 2 + 1, n / 2, n / 4, 1] {
                    let plan = VPlan::new(n, dir).unwrap();
                    let mut rows = vec![vec![Complex32::new(0.0, 0.0); cols]; n];
                    for (r, row) in rows.iter_mut().enumerate().take(filled) {
                        for (c, z) in row.iter_mut().enumerate() {
                            let t = (r * 7 + c * 13) as f32;
                            *z = Complex32::new((t * 0.37).sin(), (t * 0.11).cos());
                        }
                    }
                    let mut data = vec![ZERO; n * v];
                    for r in 0..n {
                        // Rows at or beyond `filled` hold garbage that must be ignored.
                        let src = if r < filled {
                            rows[r].clone()
                        } else {
                            vec![Complex32::new(9.0, -9.0); cols]
                        };
                        put_row(&mut data[r * v..][..v], &src);
                    }
                    let mut scratch = vec![ZERO; n * v];
                    assert!(plan.run(&mut data, &mut scratch, v, filled));
                    let sign = if dir == Direction::Forward { -1.0 } else { 1.0 };
                    for c in 0..cols {
                        let col: Vec<Complex32> = rows.iter().map(|r| r[c]).collect();
                        let want = dft(&col, sign);
                        for r in 0..n {
                            let mut got = vec![Complex32::new(0.0, 0.0); cols];
                            take_row(&mut got, &data[r * v..][..v], Complex32::new(1.0, 0.0));
                            let err = (got[c] - want[r]).norm();
                            assert!(err < 1e-4 * n as f32, "n={n} {dir:?} filled={filled}");
                        }
                    }
                }
            }
        }
        assert!(VPlan::new(12, Direction::Forward).is_none());
        let plan = VPlan::new(8, Direction::Forward).unwrap();
        assert!(!plan.run(&mut [ZERO; 4], &mut [ZERO; 4], 1, 8));
    }
}
