//! Stage 1, prepare: volume samples -> [`Spectrum`].
//!
//! In: `nx * ny * nz` f32 samples, x fastest; a [`Background`] choice. Out: the Hermitian half
//! of the 3D DFT of
//!
//! ```text
//! q'(x) = (q(x) - c) / (phi_hat_x(x_x / Mx) phi_hat_y(x_y / My) phi_hat_z(x_z / Mz))
//! ```
//!
//! zero-padded to the plan's grid, with the centring phase folded in (see [`crate::spectrum`]).
//! Dividing by the kernel's separable transform (deapodization) is what makes the slice
//! stage's interpolation exact up to the kernel's aliasing error; splitting off the constant
//! background c (DESIGN section 2) keeps a volume with a non-zero border from ringing: its box
//! term is added analytically to each image.
//!
//! The transform runs along x (real to complex), then y, then z, skipping the lines that are
//! known to be zero padding.

use crate::error::{Buffer, Error};
use crate::fft;
use crate::plan::{half_len, Plan};
use crate::spectrum::{bin_of, EnergyProfile, Spectrum, PROFILE_BINS};
use num_complex::Complex32;

/// How the constant background c is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Background {
    /// The median of the border voxels (the default).
    BorderMedian,
    /// A given value (0 for none).
    Value(f32),
}

/// Lines transformed together along y and z, so each gathered cache line is used fully.
const BLOCK: usize = 8;

struct ScratchLayout {
    line: usize,
    twiddle: usize,
    deapod: [usize; 3],
    phase: [usize; 3],
    total: usize,
}

const fn layout(dims: [usize; 3], grid: [usize; 3]) -> ScratchLayout {
    let mut max_m = grid[0];
    if grid[1] > max_m {
        max_m = grid[1];
    }
    if grid[2] > max_m {
        max_m = grid[2];
    }
    let line = BLOCK * max_m;
    let twiddle = grid[0] / 2;
    let deapod = dims;
    let phase = [half_len(grid[0]), grid[1], grid[2]];
    let total = line + twiddle + dims[0] + dims[1] + dims[2] + phase[0] + phase[1] + phase[2];
    ScratchLayout {
        line,
        twiddle,
        deapod,
        phase,
        total,
    }
}

/// Scratch length `prepare` needs, in complex elements.
pub(crate) const fn scratch_len(dims: [usize; 3], grid: [usize; 3]) -> usize {
    layout(dims, grid).total
}

/// Prepares the spectrum of `volume` (x fastest, `nx * ny * nz` samples) for `plan`.
pub fn prepare<'a>(
    plan: &'a Plan,
    volume: &[f32],
    background: Background,
    spectrum: &'a mut [Complex32],
    scratch: &mut [Complex32],
) -> Result<Spectrum<'a>, Error> {
    let dims = plan.dims();
    let grid = plan.grid();
    let [nx, ny, nz] = dims;
    let count = nx * ny * nz;
    if volume.len() != count {
        return Err(Error::BufferSize {
            buffer: Buffer::Volume,
            needed: count,
            got: volume.len(),
        });
    }
    let slen = plan.spectrum_len();
    if spectrum.len() < slen {
        return Err(Error::BufferSize {
            buffer: Buffer::Spectrum,
            needed: slen,
            got: spectrum.len(),
        });
    }
    let lay = layout(dims, grid);
    if scratch.len() < lay.total {
        return Err(Error::BufferSize {
            buffer: Buffer::PrepareScratch,
            needed: lay.total,
            got: scratch.len(),
        });
    }
    if let Some(index) = volume.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFiniteSample { index });
    }
    let spectrum = &mut spectrum[..slen];
    let c = match background {
        Background::Value(c) if c.is_finite() => c,
        Background::Value(_) => return Err(Error::InvalidBackground),
        Background::BorderMedian => border_median(volume, dims, spectrum),
    };

    let (line, rest) = scratch.split_at_mut(lay.line);
    let (twiddle, rest) = rest.split_at_mut(lay.twiddle);
    let (dx, rest) = rest.split_at_mut(lay.deapod[0]);
    let (dy, rest) = rest.split_at_mut(lay.deapod[1]);
    let (dz, rest) = rest.split_at_mut(lay.deapod[2]);
    let (px, rest) = rest.split_at_mut(lay.phase[0]);
    let (py, rest) = rest.split_at_mut(lay.phase[1]);
    let (pz, _) = rest.split_at_mut(lay.phase[2]);

    let deapod = plan.deapodization();
    for (d, table) in [&mut *dx, &mut *dy, &mut *dz].into_iter().enumerate() {
        let centre = (dims[d] as f64 - 1.0) * 0.5;
        for (i, v) in table.iter_mut().enumerate() {
            let f = deapod.factor((i as f64 - centre) / grid[d] as f64);
            *v = Complex32::new(f as f32, 0.0);
        }
    }
    centring_phase(px, grid[0], dims[0], false);
    centring_phase(py, grid[1], dims[1], true);
    centring_phase(pz, grid[2], dims[2], true);
    fft::twiddles(grid[0], twiddle);

    spectrum.fill(Complex32::new(0.0, 0.0));
    let row = half_len(grid[0]);
    let [mx, my, mz] = grid;
    let packed = &mut line[..mx / 2];
    let fft_err = |_| Error::GridTooLarge {
        needed: mx.max(my).max(mz),
        max: fft::MAX_LEN,
    };

    // x: real to complex, only for rows that hold samples; the energy profile on the way.
    let mut energy = [[0.0f64; PROFILE_BINS]; 3];
    for iz in 0..nz {
        for iy in 0..ny {
            let scale = dy[iy].re * dz[iz].re;
            let src = &volume[(iz * ny + iy) * nx..][..nx];
            let mut line = 0.0f64;
            for (ix, &v) in src.iter().enumerate() {
                let e = ((v - c) as f64) * ((v - c) as f64);
                energy[0][bin_of(ix, nx)] += e;
                line += e;
            }
            energy[1][bin_of(iy, ny)] += line;
            energy[2][bin_of(iz, nz)] += line;
            let sample = |i: usize| {
                if i < nx {
                    (src[i] - c) * dx[i].re * scale
                } else {
                    0.0
                }
            };
            for (m, p) in packed.iter_mut().enumerate() {
                *p = Complex32::new(sample(2 * m), sample(2 * m + 1));
            }
            let out = &mut spectrum[(iz * my + iy) * row..][..row];
            fft::real_forward(packed, twiddle, out).map_err(fft_err)?;
            for (o, p) in out.iter_mut().zip(px.iter()) {
                *o *= *p;
            }
        }
    }

    // y: only planes that hold samples; rows at or beyond ny are still zero.
    for iz in 0..nz {
        let plane = iz * my * row;
        transform_lines(spectrum, line, row, my, ny, py, |r, jx| {
            plane + r * row + jx
        })
        .map_err(fft_err)?;
    }
    // z: every (jy, jx) line; planes at or beyond nz are still zero.
    for jy in 0..my {
        transform_lines(spectrum, line, row, mz, nz, pz, |r, jx| {
            (r * my + jy) * row + jx
        })
        .map_err(fft_err)?;
    }
    // Samples near f32's range overflow the FFT's sums (or `q - c` itself): refuse the result
    // rather than hand render an inf or NaN spectrum.
    if spectrum
        .iter()
        .any(|z| !(z.re.is_finite() && z.im.is_finite()))
    {
        return Err(Error::SpectrumOverflow);
    }
    let spectrum = Spectrum::from_parts(plan, &*spectrum, c)?;
    Ok(match profile_of(&energy, dims) {
        Some(p) => spectrum.with_profile(p),
        None => spectrum,
    })
}

/// Normalises per-bin energies into an [`EnergyProfile`] (`None` for an all-zero volume or
/// energies beyond f64, where no weighting is meaningful).
pub fn profile_of(energy: &[[f64; PROFILE_BINS]; 3], dims: [usize; 3]) -> Option<EnergyProfile> {
    let mut bins = [[0.0f32; PROFILE_BINS]; 3];
    for d in 0..3 {
        let total: f64 = energy[d].iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return None;
        }
        for b in 0..dims[d].min(PROFILE_BINS) {
            bins[d][b] = (energy[d][b] / total) as f32;
        }
    }
    Some(EnergyProfile { bins })
}

/// Transforms the `row` lines of length `m` whose element `r` of line `jx` sits at
/// `at(r, jx)`, in blocks of [`BLOCK`] lines, multiplying by `phase`. Only the first `filled`
/// elements of each line can be non-zero.
fn transform_lines(
    spectrum: &mut [Complex32],
    line: &mut [Complex32],
    row: usize,
    m: usize,
    filled: usize,
    phase: &[Complex32],
    at: impl Fn(usize, usize) -> usize,
) -> Result<(), fft::UnsupportedLength> {
    let mut jx = 0;
    while jx < row {
        let block = BLOCK.min(row - jx);
        for b in 0..block {
            let l = &mut line[b * m..][..m];
            for (r, v) in l.iter_mut().enumerate() {
                *v = if r < filled {
                    spectrum[at(r, jx + b)]
                } else {
                    Complex32::new(0.0, 0.0)
                };
            }
            fft::forward(l)?;
        }
        for r in 0..m {
            let base = at(r, jx);
            for b in 0..block {
                spectrum[base + b] = line[b * m + r] * phase[r];
            }
        }
        jx += block;
    }
    Ok(())
}

/// `phase[r] = exp(2 pi i f c / m)` with `c = (n - 1)/2` and f the frequency of index r
/// (`r - m` from `m/2` on when `signed`, the y and z layout; plain `r` for the x half).
fn centring_phase(phase: &mut [Complex32], m: usize, n: usize, signed: bool) {
    let c = (n as f64 - 1.0) * 0.5;
    for (r, p) in phase.iter_mut().enumerate() {
        let f = if signed && r >= m / 2 {
            r as f64 - m as f64
        } else {
            r as f64
        };
        let (s, co) = libm::sincos(2.0 * core::f64::consts::PI * f * c / m as f64);
        *p = Complex32::new(co as f32, s as f32);
    }
}

/// The median of the border voxels (any index at 0 or n-1), using `store` as scratch.
fn border_median(volume: &[f32], dims: [usize; 3], store: &mut [Complex32]) -> f32 {
    let [nx, ny, nz] = dims;
    let mut n = 0usize;
    let mut push = |v: f32, store: &mut [Complex32]| {
        set(store, n, v);
        n += 1;
    };
    for iz in 0..nz {
        for iy in 0..ny {
            let row = &volume[(iz * ny + iy) * nx..][..nx];
            if iz == 0 || iz == nz - 1 || iy == 0 || iy == ny - 1 {
                for &v in row {
                    push(v, store);
                }
            } else {
                push(row[0], store);
                if nx > 1 {
                    push(row[nx - 1], store);
                }
            }
        }
    }
    let lower = select(store, n, (n - 1) / 2);
    if n % 2 == 1 {
        lower
    } else {
        // The upper middle is the smallest value above the selected position.
        let upper = (n / 2..n)
            .map(|i| get(store, i))
            .fold(f32::INFINITY, f32::min);
        0.5 * (lower + upper)
    }
}

/// f32 element i of a complex slice viewed as interleaved reals.
fn get(s: &[Complex32], i: usize) -> f32 {
    let c = s[i / 2];
    if i.is_multiple_of(2) {
        c.re
    } else {
        c.im
    }
}

fn set(s: &mut [Complex32], i: usize, v: f32) {
    let c = &mut s[i / 2];
    if i.is_multiple_of(2) {
        c.re = v;
    } else {
        c.im = v;
    }
}

fn swap(s: &mut [Complex32], i: usize, j: usize) {
    let (a, b) = (get(s, i), get(s, j));
    set(s, i, b);
    set(s, j, a);
}

/// The k-th smallest of the first n interleaved values (they are reordered so that positions
/// above k hold values >= it). Quickselect with median-of-three pivots, falling back to a
/// heap-based selection if the partitions degrade.
fn select(s: &mut [Complex32], n: usize, k: usize) -> f32 {
    let (mut lo, mut hi) = (0usize, n - 1);
    let mut budget = 2 * (usize::BITS - n.leading_zeros()) as usize + 8;
    while lo < hi {
        if budget == 0 {
            return heap_select(s, lo, hi, k);
        }
        budget -= 1;
        let mid = lo + (hi - lo) / 2;
        if get(s, mid) < get(s, lo) {
            swap(s, mid, lo);
        }
        if get(s, hi) < get(s, lo) {
            swap(s, hi, lo);
        }
        if get(s, hi) < get(s, mid) {
            swap(s, hi, mid);
        }
        let pivot = get(s, mid);
        let (mut i, mut j) = (lo, hi);
        while i <= j {
            while get(s, i) < pivot {
                i += 1;
            }
            while get(s, j) > pivot {
                j -= 1;
            }
            if i <= j {
                swap(s, i, j);
                i += 1;
                if j == 0 {
                    break;
                }
                j -= 1;
            }
        }
        if k <= j {
            hi = j;
        } else if k >= i {
            lo = i;
        } else {
            return get(s, k);
        }
    }
    get(s, k)
}

/// Heap-sorts positions lo..=hi (ascending) and returns position k.
fn heap_select(s: &mut [Complex32], lo: usize, hi: usize, k: usize) -> f32 {
    let len = hi - lo + 1;
    let sift = |s: &mut [Complex32], mut root: usize, end: usize| loop {
        let mut child = 2 * root + 1;
        if child >= end {
            break;
        }
        if child + 1 < end && get(s, lo + child) < get(s, lo + child + 1) {
            child += 1;
        }
        if get(s, lo + root) < get(s, lo + child) {
            swap(s, lo + root, lo + child);
            root = child;
        } else {
            break;
        }
    };
    for start in (0..len / 2).rev() {
        sift(s, start, len);
    }
    for end in (1..len).rev() {
        swap(s, lo, lo + end);
        sift(s, 0, end);
    }
    get(s, k)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    #[test]
    fn median_of_border() {
        // 3x3x3 with the centre voxel huge: the border (26 voxels) median ignores it.
        let mut v: Vec<f32> = (0..27).map(|i| i as f32).collect();
        v[13] = 1e9;
        let mut store = std::vec![Complex32::new(0.0, 0.0); 14];
        let m = border_median(&v, [3, 3, 3], &mut store);
        let mut b: Vec<f32> = (0..27).filter(|&i| i != 13).map(|i| i as f32).collect();
        b.sort_by(f32::total_cmp);
        assert_eq!(m, 0.5 * (b[12] + b[13]));
    }

    #[test]
    fn select_matches_sort_on_adversarial_orders() {
        for n in [1usize, 2, 3, 10, 101, 1000] {
            for pattern in 0..4 {
                let vals: Vec<f32> = (0..n)
                    .map(|i| match pattern {
                        0 => i as f32,
                        1 => (n - i) as f32,
                        2 => (i % 3) as f32,
                        _ => ((i * 7919) % 1013) as f32,
                    })
                    .collect();
                let mut store = std::vec![Complex32::new(0.0, 0.0); n.div_ceil(2)];
                for (i, v) in vals.iter().enumerate() {
                    set(&mut store, i, *v);
                }
                let mut sorted = vals.clone();
                sorted.sort_by(f32::total_cmp);
                for k in [0, n / 2, n - 1] {
                    let mut s = store.clone();
                    assert_eq!(select(&mut s, n, k), sorted[k], "n={n} p={pattern} k={k}");
                }
                let mut s = store.clone();
                assert_eq!(heap_select(&mut s, 0, n - 1, n / 2), sorted[n / 2]);
            }
        }
    }
}
