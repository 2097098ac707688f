//! Stage 2, slice: spectrum + camera -> the central slice on the camera's grid.
//!
//! In: a [`Spectrum`] and a [`Camera`]. Out: `S(a, b) = Q((a/Lu) right + (b/Lv) up)` for
//! `a in 0..=Lu/2` and `b in [-Lv/2, Lv/2]` (the Hermitian half the image stage needs, plus the
//! row `b = +Lv/2` for its Nyquist average), where Q is the DTFT of the samples (minus the
//! background), evaluated by gridding:
//!
//! ```text
//! Q(k) ~= sum_j phi_x(Mx kx - jx) phi_y(My ky - jy) phi_z(Mz kz - jz) G(j)
//! ```
//!
//! over the `w^3` grid points nearest `M k`. Entries outside the stored half come from the
//! symmetries of G (see [`crate::spectrum`]): `G(-j) = conj G(j)` and the per-axis period sign.
//! Frequencies are formed in f64: in f32 the phase error `2 pi x dk` at the volume's edge would
//! already be ~1e-5 for N = 128.

use crate::camera::Camera;
use crate::error::{Buffer, Error};
use crate::kernel::table::MAX_WIDTH;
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

/// Fills `slice` (row-major, rows `0..=Lv` as in [`row_frequency`], `Lu/2 + 1` columns).
pub fn extract(spectrum: &Spectrum, camera: &Camera, slice: &mut [Complex32]) -> Result<(), Error> {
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
    let interp = Interpolator::new(spectrum);
    for ib in 0..=lv {
        let fb = row_frequency(ib, lv);
        let row = &mut slice[ib * cols..][..cols];
        for (a, out) in row.iter_mut().enumerate() {
            *out = interp.at(camera.frequency(a as i64, fb));
        }
    }
    Ok(())
}

/// Taps of one axis: where each sits in storage and its signed weight.
struct Taps {
    index: [usize; MAX_WIDTH],
    weight: [f32; MAX_WIDTH],
    len: usize,
}

impl Taps {
    const EMPTY: Taps = Taps {
        index: [0; MAX_WIDTH],
        weight: [0.0; MAX_WIDTH],
        len: 0,
    };

    fn push(&mut self, index: usize, weight: f32) {
        self.index[self.len] = index;
        self.weight[self.len] = weight;
        self.len += 1;
    }
}

/// Evaluates Q at arbitrary frequencies from a spectrum.
pub struct Interpolator<'a> {
    spectrum: &'a Spectrum<'a>,
    grid: [i64; 3],
    signs: [f32; 3],
    row: usize,
}

impl<'a> Interpolator<'a> {
    /// An interpolator over `spectrum`.
    pub fn new(spectrum: &'a Spectrum<'a>) -> Interpolator<'a> {
        let g = spectrum.plan().grid();
        Interpolator {
            spectrum,
            grid: [g[0] as i64, g[1] as i64, g[2] as i64],
            signs: spectrum.period_signs(),
            row: spectrum.row_len(),
        }
    }

    /// Q(k) for a real frequency k (cycles per voxel).
    pub fn at(&self, k: [f64; 3]) -> Complex32 {
        let table = self.spectrum.plan().table();
        let w = table.width();
        // Bring kx into [-1/2, 1/2] (one period sign per unit shift), then use Q(k) =
        // conj Q(-k) so that kx >= 0 and most x taps fall inside the stored half.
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
        let mut weights = [[0.0f32; MAX_WIDTH]; 3];
        for d in 0..3 {
            let p = self.grid[d] as f64 * k[d] - w as f64 * 0.5;
            let j0 = libm::ceil(p);
            start[d] = j0 as i64;
            table.weights((j0 - p) as f32, &mut weights[d]);
        }
        // x taps: inside the half (direct) or mirrored through the origin.
        let (mut xd, mut xm) = (Taps::EMPTY, Taps::EMPTY);
        let mx = self.grid[0];
        for t in 0..w {
            let j = start[0] + t as i64;
            let q = (j + mx / 2 - 1).div_euclid(mx);
            let f = j - q * mx;
            let wt = weights[0][t] * self.period_sign(0, q);
            if f >= 0 {
                xd.push(f as usize, wt);
            } else {
                xm.push((-f) as usize, wt);
            }
        }
        let mut acc = Complex32::new(0.0, 0.0);
        if xd.len > 0 {
            acc += self.sum(&xd, &weights, start, 1);
        }
        if xm.len > 0 {
            acc += self.sum(&xm, &weights, start, -1).conj();
        }
        let v = if flip { acc.conj() } else { acc };
        v * sign
    }

    fn period_sign(&self, axis: usize, q: i64) -> f32 {
        if self.signs[axis] < 0.0 && q % 2 != 0 {
            -1.0
        } else {
            1.0
        }
    }

    /// y or z taps at frequencies `mirror * (start + t)`, as storage offsets and signed weights.
    fn axis_taps(&self, axis: usize, start: i64, weights: &[f32; MAX_WIDTH], mirror: i64) -> Taps {
        let m = self.grid[axis];
        let stride = if axis == 1 {
            self.row
        } else {
            self.row * self.grid[1] as usize
        };
        let mut taps = Taps::EMPTY;
        for (t, wt) in weights
            .iter()
            .enumerate()
            .take(self.spectrum.plan().table().width())
        {
            let j = mirror * (start + t as i64);
            let q = (j + m / 2).div_euclid(m);
            let f = j - q * m;
            let r = if f < 0 { f + m } else { f } as usize;
            taps.push(r * stride, wt * self.period_sign(axis, q));
        }
        taps
    }

    /// `sum_z sum_y sum_x w G` over x taps `xs`, with y and z taps mirrored when `mirror < 0`.
    fn sum(
        &self,
        xs: &Taps,
        weights: &[[f32; MAX_WIDTH]; 3],
        start: [i64; 3],
        mirror: i64,
    ) -> Complex32 {
        let ys = self.axis_taps(1, start[1], &weights[1], mirror);
        let zs = self.axis_taps(2, start[2], &weights[2], mirror);
        let data = self.spectrum.data();
        let mut acc = Complex32::new(0.0, 0.0);
        for iz in 0..zs.len {
            let mut plane = Complex32::new(0.0, 0.0);
            for iy in 0..ys.len {
                let base = zs.index[iz] + ys.index[iy];
                let mut line = Complex32::new(0.0, 0.0);
                for ix in 0..xs.len {
                    line += data[base + xs.index[ix]] * xs.weight[ix];
                }
                plane += line * ys.weight[iy];
            }
            acc += plane * zs.weight[iz];
        }
        acc
    }
}
