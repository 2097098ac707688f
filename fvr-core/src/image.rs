//! Stage 3, image: slice -> image, by the inverse 2D DFT of DESIGN section 2.
//!
//! In: the slice `S(a, b)` from [`crate::slice::extract`]. Out: the W x H image
//!
//! ```text
//! I(u, v) = Re (1/(Lu Lv)) sum_{a in [-Lu/2, Lu/2), b in [-Lv/2, Lv/2)} S(a, b) exp(2 pi i (a u/Lu + b v/Lv))
//! ```
//!
//! at the pixel centres `u = c - (W-1)/2`, `v = (H-1)/2 - r`, plus the background's box term.
//! For an even side the centres are half-integers: writing `u = m + 1/2` moves the half pixel
//! into the phase `exp(i pi a / Lu)` applied to the slice, so one inverse FFT at integer `m`
//! serves. Taking the real part of the one-sided grid is the same as the inverse DFT of its
//! Hermitian symmetrisation, which on the Nyquist row and column averages the points at
//! +-1/2 ([`symmetrise`]); the inverse then runs as column FFTs over the half plane and one
//! complex-to-real FFT per image row, only for the rows the image keeps.

use crate::camera::{box_chord, Camera};
use crate::cue::DepthCue;
use crate::error::{Buffer, Error};
use crate::fft;
use crate::slice::{row_frequency, slice_len};
use num_complex::Complex32;

/// Workspace length of a view with slice grid Lu x Lv, in complex elements.
pub const fn workspace_len(lu: usize, lv: usize) -> usize {
    let line = if lv > lu / 2 { lv } else { lu / 2 };
    slice_len(lu, lv) + (lu / 2 + 1) + lu / 2 + line
}

/// Turns the slice at the front of `workspace` into the image, adding `background` times the
/// cue-weighted chord `integral w(t) dt` through the volume's box of `dims`.
pub fn synthesize(
    camera: &Camera,
    dims: [usize; 3],
    background: f32,
    cue: &DepthCue,
    workspace: &mut [Complex32],
    image: &mut [f32],
) -> Result<(), Error> {
    let (lu, lv) = (camera.lu, camera.lv);
    let (w, h) = (camera.size.width, camera.size.height);
    let needed = workspace_len(lu, lv);
    if workspace.len() < needed {
        return Err(Error::BufferSize {
            buffer: Buffer::Workspace,
            needed,
            got: workspace.len(),
        });
    }
    if image.len() < w * h {
        return Err(Error::BufferSize {
            buffer: Buffer::Image,
            needed: w * h,
            got: image.len(),
        });
    }
    let cols = lu / 2 + 1;
    let (slice, rest) = workspace.split_at_mut(slice_len(lu, lv));
    let (phase_u, rest) = rest.split_at_mut(cols);
    let (twiddle, rest) = rest.split_at_mut(lu / 2);
    let line = &mut rest[..lv.max(lu / 2)];
    let bad_len = |_| Error::InvalidImageSize {
        width: w,
        height: h,
    };

    half_pixel_phase(slice, phase_u, lu, lv, w % 2 == 0, h % 2 == 0);
    symmetrise(slice, lu, lv);

    // Inverse along v for every stored column.
    let col = &mut line[..lv];
    for a in 0..cols {
        for (ib, v) in col.iter_mut().enumerate() {
            *v = slice[ib * cols + a];
        }
        fft::inverse(col).map_err(bad_len)?;
        for (ib, v) in col.iter().enumerate() {
            slice[ib * cols + a] = *v;
        }
    }

    // Complex-to-real along u, only for the rows the image keeps.
    fft::twiddles(lu, twiddle);
    let packed = &mut line[..lu / 2];
    let top = ((h - 1) / 2) as i64;
    let left = (w / 2) as i64;
    for r in 0..h {
        let iv = (top - r as i64).rem_euclid(lv as i64) as usize;
        fft::real_inverse(&slice[iv * cols..][..cols], twiddle, packed).map_err(bad_len)?;
        let out = &mut image[r * w..][..w];
        for (c, o) in out.iter_mut().enumerate() {
            let iu = (c as i64 - left).rem_euclid(lu as i64) as usize;
            let z = packed[iu / 2];
            *o = if iu.is_multiple_of(2) { z.re } else { z.im };
        }
    }

    if background != 0.0 {
        add_box_term(camera, dims, background, cue, image);
    }
    Ok(())
}

/// Multiplies `S(a, b)` by `exp(2 pi i (a su / Lu + b sv / Lv))`, `su, sv` = 1/2 for even sides.
fn half_pixel_phase(
    slice: &mut [Complex32],
    phase_u: &mut [Complex32],
    lu: usize,
    lv: usize,
    even_w: bool,
    even_h: bool,
) {
    if !even_w && !even_h {
        return;
    }
    let cols = lu / 2 + 1;
    let tau = 2.0 * core::f64::consts::PI;
    for (a, p) in phase_u.iter_mut().enumerate() {
        let ph = if even_w {
            tau * 0.5 * a as f64 / lu as f64
        } else {
            0.0
        };
        let (s, c) = libm::sincos(ph);
        *p = Complex32::new(c as f32, s as f32);
    }
    for ib in 0..=lv {
        let fb = row_frequency(ib, lv) as f64;
        let ph = if even_h {
            tau * 0.5 * fb / lv as f64
        } else {
            0.0
        };
        let (s, c) = libm::sincos(ph);
        let pv = Complex32::new(c as f32, s as f32);
        for (v, pu) in slice[ib * cols..][..cols].iter_mut().zip(phase_u.iter()) {
            *v *= *pu * pv;
        }
    }
}

/// Hermitian symmetrisation of the one-sided grid `[-L/2, L/2)^2` (the real part of the model),
/// on the half plane `a in 0..=Lu/2` with the extra row `b = +Lv/2`:
/// - Nyquist row, `a < Lu/2`: `H(a, -Lv/2) = (T(a, -Lv/2) + T(a, +Lv/2)) / 2`;
/// - Nyquist column, `|b| < Lv/2`: `H(Lu/2, b) = (T(Lu/2, b) + conj T(Lu/2, -b)) / 2`;
/// - the corner: `H(Lu/2, -Lv/2) = Re T(Lu/2, +Lv/2)` (the model's corner point is
///   `(-Lu/2, -Lv/2)`, whose mirror image is `(+Lu/2, +Lv/2)`).
fn symmetrise(slice: &mut [Complex32], lu: usize, lv: usize) {
    let cols = lu / 2 + 1;
    let hr = lu / 2;
    let nyq = lv / 2; // row index of b = -Lv/2
    let extra = lv; // row index of b = +Lv/2
    let corner = slice[extra * cols + hr].re;
    for a in 0..hr {
        let t = (slice[nyq * cols + a] + slice[extra * cols + a]) * 0.5;
        slice[nyq * cols + a] = t;
    }
    for ib in 1..nyq {
        let jb = lv - ib; // row of -b
        let p = slice[ib * cols + hr];
        let m = slice[jb * cols + hr];
        let h = (p + m.conj()) * 0.5;
        slice[ib * cols + hr] = h;
        slice[jb * cols + hr] = h.conj();
    }
    slice[hr] = Complex32::new(slice[hr].re, 0.0);
    slice[nyq * cols + hr] = Complex32::new(corner, 0.0);
}

/// Adds `c integral_{t0}^{t1} w(t) dt` over each pixel's chord through the box (faces at
/// +-n/2).
fn add_box_term(camera: &Camera, dims: [usize; 3], c: f32, cue: &DepthCue, image: &mut [f32]) {
    let w = camera.size.width;
    for (i, px) in image.iter_mut().enumerate().take(w * camera.size.height) {
        let b = camera.pixel(i / w, i % w);
        if let Some((t0, t1)) = box_chord(b, camera.dir, dims) {
            *px += (c as f64 * cue.integral(t0, t1)) as f32;
        }
    }
}
