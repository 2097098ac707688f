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
//!
//! One driver serves every sample format ([`Sample`]): [`prepare`] is the f32 path,
//! [`prepare_as`] any format and any [`Voxel`] type. In the fixed-point formats every line
//! carries its own block exponent: the x rows are normalised to full scale one by one, a line
//! of the next axis is gathered by aligning its elements to their largest exponent (rounding
//! right shifts), and at the end Q31 aligns the spectrum to one exponent while Q15 keeps the z
//! lines' own exponents as shifts below the largest (see [`crate::spectrum`]). So a faint
//! region keeps its precision until it meets a stronger one, and nothing is divided by N on
//! the way (the FFTs' block exponents carry the growth). See [`crate::sample`] for the Q
//! formats.

use crate::error::{Buffer, Error};
use crate::fft::{self, UnsupportedLength};
use crate::plan::{half_len, Plan};
use crate::sample::{
    bit_len, exps_per_element, f32_parts, Centre, InputScale, Precision, Sample, Voxel, ZERO_EXP,
};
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
    /// Fixed point: exponents of the x rows, then of the z lines (packed `i16`s).
    exps_a: usize,
    /// Fixed point: exponents of the y lines (packed `i16`s).
    exps_b: usize,
    total: usize,
}

const fn layout(dims: [usize; 3], grid: [usize; 3], precision: Precision) -> ScratchLayout {
    let mut max_m = grid[0];
    if grid[1] > max_m {
        max_m = grid[1];
    }
    if grid[2] > max_m {
        max_m = grid[2];
    }
    let line = BLOCK * max_m;
    let fixed = precision.is_fixed();
    let twiddle = if fixed { 0 } else { grid[0] / 2 };
    let deapod = dims;
    let row = half_len(grid[0]);
    let phase = [row, grid[1], grid[2]];
    let (exps_a, exps_b) = if fixed {
        let xa = dims[1] * dims[2];
        let za = grid[1] * row;
        let per = exps_per_element(precision);
        let a = if xa > za { xa } else { za };
        (a.div_ceil(per), (dims[2] * row).div_ceil(per))
    } else {
        (0, 0)
    };
    let total = line
        + twiddle
        + dims[0]
        + dims[1]
        + dims[2]
        + phase[0]
        + phase[1]
        + phase[2]
        + exps_a
        + exps_b;
    ScratchLayout {
        line,
        twiddle,
        deapod,
        phase,
        exps_a,
        exps_b,
        total,
    }
}

/// Scratch length the f32 `prepare` needs, in complex elements.
pub(crate) const fn scratch_len(dims: [usize; 3], grid: [usize; 3]) -> usize {
    layout(dims, grid, Precision::F32).total
}

/// Scratch length `prepare_as` needs for `precision`, in spectrum elements.
pub(crate) const fn scratch_len_as(
    dims: [usize; 3],
    grid: [usize; 3],
    precision: Precision,
) -> usize {
    layout(dims, grid, precision).total
}

/// Prepares the spectrum of `volume` (x fastest, `nx * ny * nz` samples) for `plan`.
pub fn prepare<'a>(
    plan: &'a Plan,
    volume: &[f32],
    background: Background,
    spectrum: &'a mut [Complex32],
    scratch: &mut [Complex32],
) -> Result<Spectrum<'a>, Error> {
    prepare_as::<f32, f32>(plan, volume, background, spectrum, scratch)
}

/// Prepares the spectrum of `volume` in the sample format `S` (`f32`, [`crate::fixed::Q31`] or
/// [`crate::fixed::Q15`]) from samples of any [`Voxel`] type (`f32`, `u8`, `i8`, `u16`, `i16`,
/// `i32`).
///
/// `spectrum` needs [`Plan::spectrum_len_as`] elements and `scratch`
/// [`Plan::prepare_scratch_len_as`] (both of `S::Spec`). For the fixed-point formats the result
/// carries its block exponent ([`Spectrum::exponent`]); integer volumes are centred and
/// normalised without floating point, f32 volumes are converted once at the boundary (after
/// subtracting the background, scaled so that the largest `|v - c|` reaches full scale).
pub fn prepare_as<'a, S: Sample, V: Voxel>(
    plan: &'a Plan,
    volume: &[V],
    background: Background,
    spectrum: &'a mut [S::Spec],
    scratch: &mut [S::Spec],
) -> Result<Spectrum<'a, S>, Error> {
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
    let stored = plan.spectrum_len_as(S::PRECISION);
    if spectrum.len() < stored {
        return Err(Error::BufferSize {
            buffer: Buffer::Spectrum,
            needed: stored,
            got: spectrum.len(),
        });
    }
    let slen = plan.spectrum_len();
    let lay = layout(dims, grid, S::PRECISION);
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
    let (spectrum, shifts) = spectrum[..stored].split_at_mut(slen);
    let centre = match background {
        Background::Value(c) if !c.is_finite() => return Err(Error::InvalidBackground),
        Background::Value(c) if V::INTEGER && S::BLOCK_FLOAT => {
            if libm::fabsf(c) > (1u64 << 40) as f32 {
                return Err(Error::InvalidBackground);
            }
            Centre::of_fixed(libm::round(c as f64 * 256.0) as i64)
        }
        Background::Value(c) => Centre::of_f32(c),
        Background::BorderMedian => {
            S::border_median(volume, dims, spectrum).ok_or(Error::BufferSize {
                buffer: Buffer::Spectrum,
                needed: count,
                got: spectrum.len(),
            })?
        }
    };

    let (line, rest) = scratch.split_at_mut(lay.line);
    let (twiddle, rest) = rest.split_at_mut(lay.twiddle);
    let (dx, rest) = rest.split_at_mut(lay.deapod[0]);
    let (dy, rest) = rest.split_at_mut(lay.deapod[1]);
    let (dz, rest) = rest.split_at_mut(lay.deapod[2]);
    let (px, rest) = rest.split_at_mut(lay.phase[0]);
    let (py, rest) = rest.split_at_mut(lay.phase[1]);
    let (pz, rest) = rest.split_at_mut(lay.phase[2]);
    let (exps_a, rest) = rest.split_at_mut(lay.exps_a);
    let (exps_b, _) = rest.split_at_mut(lay.exps_b);

    for (d, table) in [&mut *dx, &mut *dy, &mut *dz].into_iter().enumerate() {
        let centre = (dims[d] as f64 - 1.0) * 0.5;
        let deapod = plan.deapodization(d);
        for (i, v) in table.iter_mut().enumerate() {
            *v = S::deapod_entry(deapod.factor((i as f64 - centre) / grid[d] as f64));
        }
    }
    centring_phase::<S>(px, grid[0], dims[0], false);
    centring_phase::<S>(py, grid[1], dims[1], true);
    centring_phase::<S>(pz, grid[2], dims[2], true);
    if S::TWIDDLES {
        S::twiddles(grid[0], twiddle);
    }
    let scale = input_scale::<S, V>(volume, centre, dx);

    spectrum.fill(S::SPEC_ZERO);
    let row = half_len(grid[0]);
    let [mx, my, mz] = grid;
    let fft_err = |_| Error::GridTooLarge {
        needed: mx.max(my).max(mz),
        max: fft::MAX_LEN,
    };
    let exp_at = |e: &[S::Spec], i: usize| S::get_exp(e, i);

    // x: real to complex, only for rows that hold samples; the energy profile on the way.
    let mut energy = [[0.0f64; PROFILE_BINS]; 3];
    for iz in 0..nz {
        for iy in 0..ny {
            let src = &volume[(iz * ny + iy) * nx..][..nx];
            if !S::BLOCK_FLOAT {
                // The energy profile (the f32 path; the fixed formats stay integer per sample and
                // estimate with the worst position).
                let row = src.iter().map(|v| v.to_f32());
                add_row_energy(&mut energy, row, [iy, iz], dims, centre.value);
            }
            let e_row = S::pack_row(src, &scale, dx, dy[iy], dz[iz], &mut line[..mx / 2]);
            let out = &mut spectrum[(iz * my + iy) * row..][..row];
            let e = if e_row == ZERO_EXP {
                ZERO_EXP
            } else {
                let e_fft = S::rfft(line, twiddle, out).map_err(fft_err)?;
                let extra = S::rotate(out, px);
                e_row + e_fft + extra - S::normalise(out)
            };
            if S::BLOCK_FLOAT {
                S::put_exp(exps_a, iz * ny + iy, e);
            }
        }
    }

    // y: only planes that hold samples; rows at or beyond ny are still zero.
    for iz in 0..nz {
        let plane = iz * my * row;
        let (src, dst) = (&*exps_a, &mut *exps_b);
        transform_lines::<S>(
            spectrum,
            line,
            row,
            my,
            ny,
            py,
            |r, jx| plane + r * row + jx,
            |r, _| exp_at(src, iz * ny + r),
            |jx, e| S::put_exp(dst, iz * row + jx, e),
        )
        .map_err(fft_err)?;
    }
    // z: every (jy, jx) line; planes at or beyond nz are still zero.
    for jy in 0..my {
        let (src, dst) = (&*exps_b, &mut *exps_a);
        transform_lines::<S>(
            spectrum,
            line,
            row,
            mz,
            nz,
            pz,
            |r, jx| (r * my + jy) * row + jx,
            |r, jx| exp_at(src, r * row + jx),
            |jx, e| S::put_exp(dst, jy * row + jx, e),
        )
        .map_err(fft_err)?;
    }

    // The block exponent is the largest line's. Q15 records every (jy, jx) line's distance
    // below it (its codes stay at the line's own full scale); Q31 aligns the lines to it.
    let mut exponent = 0;
    if S::BLOCK_FLOAT {
        let lines = my * row;
        let top = (0..lines)
            .map(|i| S::get_exp(exps_a, i))
            .max()
            .unwrap_or(ZERO_EXP);
        if top != ZERO_EXP {
            exponent = top;
        }
        let below = |i: usize| (exponent - S::get_exp(exps_a, i)).clamp(0, u8::MAX as i32);
        if S::LINE_SHIFTS {
            for i in 0..lines {
                S::put_shift(shifts, i, below(i) as u8);
            }
        } else if top != ZERO_EXP {
            for (i, v) in spectrum.iter_mut().enumerate() {
                let s = below(i % lines);
                if s > 0 {
                    *v = S::shr(*v, s as u32);
                }
            }
        }
    }
    // Samples near f32's range overflow the FFT's sums (or q - c itself): refuse the result
    // rather than hand render an inf or NaN spectrum.
    if !S::finite(spectrum) {
        return Err(Error::SpectrumOverflow);
    }
    let spectrum = Spectrum::assemble(plan, &*spectrum, &*shifts, centre, exponent)?;
    Ok(match profile_of(&energy, dims) {
        Some(p) if !S::BLOCK_FLOAT => spectrum.with_profile(p),
        _ => spectrum,
    })
}

/// Adds the squared deviations from `centre` of the x row `(iy, iz)` of a volume of `dims` to
/// the per-axis bins of `energy` (what [`profile_of`] normalises). Every prepare, on any
/// backend, accumulates its profile with this.
pub fn add_row_energy(
    energy: &mut [[f64; PROFILE_BINS]; 3],
    row: impl Iterator<Item = f32>,
    [iy, iz]: [usize; 2],
    dims: [usize; 3],
    centre: f32,
) {
    let mut row_energy = 0.0f64;
    for (ix, v) in row.enumerate() {
        let d = (v - centre) as f64;
        energy[0][bin_of(ix, dims[0])] += d * d;
        row_energy += d * d;
    }
    energy[1][bin_of(iy, dims[1])] += row_energy;
    energy[2][bin_of(iz, dims[2])] += row_energy;
}

/// The energy profile of `volume` (`dims`, x fastest) about its `background` value, as
/// prepare records it in the spectrum: what [`crate::PlanRequest::profile`] plans a kernel for
/// before the spectrum exists. `Ok(None)` for a volume equal to its background everywhere.
pub fn energy_profile(
    volume: &[f32],
    dims: [usize; 3],
    background: f32,
) -> Result<Option<EnergyProfile>, Error> {
    let [nx, ny, nz] = dims;
    let count = nx
        .checked_mul(ny)
        .and_then(|v| v.checked_mul(nz))
        .filter(|&c| c > 0)
        .ok_or(Error::InvalidDims { dims })?;
    if volume.len() < count {
        return Err(Error::BufferSize {
            buffer: Buffer::Volume,
            needed: count,
            got: volume.len(),
        });
    }
    if !background.is_finite() {
        return Err(Error::InvalidBackground);
    }
    if let Some(index) = volume[..count].iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFiniteSample { index });
    }
    let mut energy = [[0.0f64; PROFILE_BINS]; 3];
    for (i, row) in volume[..count].chunks_exact(nx).enumerate() {
        add_row_energy(
            &mut energy,
            row.iter().copied(),
            [i % ny, i / ny],
            dims,
            background,
        );
    }
    Ok(profile_of(&energy, dims))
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

/// The normalisation of the fixed-point path: the codes `n` of the centred samples have their
/// largest magnitude in `[2^30, 2^31)`.
fn input_scale<S: Sample, V: Voxel>(volume: &[V], centre: Centre, dx: &[S::Spec]) -> InputScale {
    // Integer volumes in a fixed format are centred in 1/256 units (`Centre::of_fixed`).
    let c_fix = if V::INTEGER && S::BLOCK_FLOAT {
        centre.mantissa
    } else {
        0
    };
    let mut scale = InputScale {
        centre,
        c_fix,
        shift: 0,
        exp: 0,
        kx_max: dx.iter().map(|&e| S::deapod_exp(e)).max().unwrap_or(0),
    };
    if !S::BLOCK_FLOAT {
        return scale;
    }
    if V::INTEGER {
        let max = volume
            .iter()
            .map(|v| ((v.to_i64() << crate::sample::VOXEL_FRAC) - c_fix).unsigned_abs())
            .max()
            .unwrap_or(0);
        scale.shift = if max == 0 { 0 } else { bit_len(max) - 31 };
        scale.exp = scale.shift - crate::sample::VOXEL_FRAC as i32;
    } else {
        let max = volume
            .iter()
            .map(|v| libm::fabsf(v.to_f32() - centre.value))
            .fold(0.0f32, f32::max);
        if max > 0.0 && max.is_finite() {
            let (m, e) = f32_parts(max);
            scale.shift = bit_len(m.unsigned_abs()) + e - 31;
        }
        scale.exp = scale.shift;
    }
    scale
}

/// Transforms the `row` lines of length `m` whose element `r` of line `jx` sits at
/// `at(r, jx)`, in blocks of [`BLOCK`] lines, multiplying by `phase`. Only the first `filled`
/// elements of each line can be non-zero. Fixed point: element `r` of line `jx` has the
/// exponent `src_exp(r, jx)`; the line is gathered aligned to the largest, and its exponent
/// after the transform goes to `out_exp(jx, e)`.
#[allow(clippy::too_many_arguments)]
fn transform_lines<S: Sample>(
    spectrum: &mut [S::Spec],
    line: &mut [S::Spec],
    row: usize,
    m: usize,
    filled: usize,
    phase: &[S::Spec],
    at: impl Fn(usize, usize) -> usize,
    src_exp: impl Fn(usize, usize) -> i32,
    mut out_exp: impl FnMut(usize, i32),
) -> Result<(), UnsupportedLength> {
    let mut jx = 0;
    while jx < row {
        let block = BLOCK.min(row - jx);
        for b in 0..block {
            let l = &mut line[b * m..][..m];
            let top = if S::BLOCK_FLOAT {
                (0..filled)
                    .map(|r| src_exp(r, jx + b))
                    .max()
                    .unwrap_or(ZERO_EXP)
            } else {
                0
            };
            if top == ZERO_EXP {
                l.fill(S::SPEC_ZERO);
                out_exp(jx + b, ZERO_EXP);
                continue;
            }
            for (r, v) in l.iter_mut().enumerate() {
                *v = if r >= filled {
                    S::SPEC_ZERO
                } else if S::BLOCK_FLOAT {
                    S::shr(spectrum[at(r, jx + b)], (top - src_exp(r, jx + b)) as u32)
                } else {
                    spectrum[at(r, jx + b)]
                };
            }
            let e = S::fft(l)?;
            let extra = S::rotate(l, phase);
            if S::BLOCK_FLOAT {
                let up = S::normalise(l);
                out_exp(jx + b, top + e + extra - up);
            }
        }
        for r in 0..m {
            let base = at(r, jx);
            for b in 0..block {
                spectrum[base + b] = line[b * m + r];
            }
        }
        jx += block;
    }
    Ok(())
}

/// `phase[r] = exp(2 pi i f c / m)` with `c = (n - 1)/2` and f the frequency of index r
/// (`r - m` from `m/2` on when `signed`, the y and z layout; plain `r` for the x half).
fn centring_phase<S: Sample>(phase: &mut [S::Spec], m: usize, n: usize, signed: bool) {
    for (r, p) in phase.iter_mut().enumerate() {
        let f = if signed && r >= m / 2 {
            r as i64 - m as i64
        } else {
            r as i64
        };
        *p = S::centring_phase(f, n, m);
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::sample::{heap_select, median_keys, select, F32Keys, Keys};
    use std::vec::Vec;

    #[test]
    fn median_of_border() {
        // 3x3x3 with the centre voxel huge: the border (26 voxels) median ignores it.
        let mut v: Vec<f32> = (0..27).map(|i| i as f32).collect();
        v[13] = 1e9;
        let mut store = std::vec![Complex32::new(0.0, 0.0); 14];
        let c = <f32 as Sample>::border_median(&v, [3, 3, 3], &mut store).unwrap();
        let mut b: Vec<f32> = (0..27).filter(|&i| i != 13).map(|i| i as f32).collect();
        b.sort_by(f32::total_cmp);
        assert_eq!(c.value, 0.5 * (b[12] + b[13]));
        let mut keys = F32Keys(&mut store);
        assert!(median_keys(&v, [3, 3, 3], &mut keys, |x: f32| x).is_some());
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
                {
                    let mut k = F32Keys(&mut store);
                    for (i, v) in vals.iter().enumerate() {
                        k.set(i, *v);
                    }
                }
                let mut sorted = vals.clone();
                sorted.sort_by(f32::total_cmp);
                for k in [0, n / 2, n - 1] {
                    let mut s = store.clone();
                    assert_eq!(
                        select(&mut F32Keys(&mut s), n, k),
                        sorted[k],
                        "n={n} p={pattern} k={k}"
                    );
                }
                let mut s = store.clone();
                assert_eq!(
                    heap_select(&mut F32Keys(&mut s), 0, n - 1, n / 2),
                    sorted[n / 2]
                );
            }
        }
    }
}
