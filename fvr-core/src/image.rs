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
//!
//! The same steps serve every sample format ([`synthesize_as`]). In fixed point the workspace is
//! [`CQ31`] with one slice exponent; every column IFFT and every row C2R returns its block
//! exponent, the rows are aligned to the largest at the end, and the image comes out as Q31 or
//! Q15 codes with one image exponent. The box term of the background is then added in integer
//! arithmetic ([`crate::fixed::boxterm`]): chords through the box in Q32.32 and, for the
//! exponential cue, an integer `exp`, saturating.

use crate::camera::{box_chord, Camera};
use crate::cue::DepthCue;
use crate::error::{Buffer, Error};
use crate::fft::{self, UnsupportedLength};
use crate::fixed::{Direction, CQ31, Q15, Q31};
use crate::sample::{shift_round, Centre, Fx, Precision, Sample, ZERO_EXP};
use crate::slice::{row_frequency, slice_len};
use num_complex::Complex32;

/// Workspace length of an f32 view with slice grid Lu x Lv, in complex elements.
pub const fn workspace_len(lu: usize, lv: usize) -> usize {
    workspace_len_as(lu, lv, Precision::F32)
}

/// Workspace length of a view with slice grid Lu x Lv in `precision`, in workspace elements
/// (`Complex32` or [`CQ31`]): the slice and the half-pixel phases, then f32: the twiddles and
/// one line; fixed point: one line (the C2R runs in place on `Lu/2 + 1` elements), the column
/// exponents and the row exponents (slice rows, then image rows). While the slice is filled,
/// the line and column-exponent areas hold one row of `i64` accumulators.
pub const fn workspace_len_as(lu: usize, lv: usize, precision: Precision) -> usize {
    let cols = lu / 2 + 1;
    if precision.is_fixed() {
        let line = if lv > cols { lv } else { cols };
        slice_len(lu, lv) + cols + line + cols + lv + 1
    } else {
        let line = if lv > lu / 2 { lv } else { lu / 2 };
        slice_len(lu, lv) + cols + lu / 2 + line
    }
}

/// A workspace element (`Complex32`, [`CQ31`]): what the image stage does with it.
pub trait WorkElement: Copy + Default {
    /// The unit phase `exp(2 pi i turns / 2^32)`; f32 evaluates `radians` (the same angle) in
    /// f64, fixed point uses the integer table.
    fn phase(turns: u32, radians: f64) -> Self;
    /// Times a unit phase.
    fn rotate(self, p: Self) -> Self;
    /// `(a + b) / 2`.
    fn half_sum(a: Self, b: Self) -> Self;
    /// The conjugate.
    fn conj(self) -> Self;
    /// The real part (imaginary part zeroed).
    fn real(self) -> Self;
    /// In-place inverse FFT with 1/N; returns its exponent (0 in f32).
    fn ifft(buf: &mut [Self]) -> Result<i32, UnsupportedLength>;
    /// The r2c twiddles an f32 C2R of length `lu` needs (nothing in fixed point).
    fn twiddles(lu: usize, out: &mut [Self]);
    /// The inverse real FFT of the bins `src` (`Lu/2 + 1`) into `line` (packed reals), with
    /// element `a` first scaled by `2^-shift(a)` (fixed point); returns its exponent.
    fn c2r(
        src: &[Self],
        twiddle: &[Self],
        line: &mut [Self],
        shift: impl Fn(usize) -> u32,
    ) -> Result<i32, UnsupportedLength>;
    /// Shifts a line left to full scale (exact); returns the bits shifted (0 in f32).
    fn normalise(buf: &mut [Self]) -> i32;
    /// An exponent kept in an element.
    fn from_exp(e: i32) -> Self;
    /// See [`WorkElement::from_exp`].
    fn to_exp(self) -> i32;
}

impl WorkElement for Complex32 {
    #[inline]
    fn phase(_: u32, radians: f64) -> Complex32 {
        let (s, c) = libm::sincos(radians);
        Complex32::new(c as f32, s as f32)
    }
    #[inline]
    fn rotate(self, p: Complex32) -> Complex32 {
        self * p
    }
    #[inline]
    fn half_sum(a: Complex32, b: Complex32) -> Complex32 {
        (a + b) * 0.5
    }
    fn conj(self) -> Complex32 {
        Complex32::conj(&self)
    }
    fn real(self) -> Complex32 {
        Complex32::new(self.re, 0.0)
    }
    fn ifft(buf: &mut [Complex32]) -> Result<i32, UnsupportedLength> {
        fft::inverse(buf)?;
        Ok(0)
    }
    fn twiddles(lu: usize, out: &mut [Complex32]) {
        fft::twiddles(lu, out)
    }
    fn c2r(
        src: &[Complex32],
        twiddle: &[Complex32],
        line: &mut [Complex32],
        _: impl Fn(usize) -> u32,
    ) -> Result<i32, UnsupportedLength> {
        let h = src.len().saturating_sub(1);
        let packed = line.get_mut(..h).ok_or(UnsupportedLength(2 * h))?;
        fft::real_inverse(src, twiddle, packed)?;
        Ok(0)
    }
    fn normalise(_: &mut [Complex32]) -> i32 {
        0
    }
    fn from_exp(e: i32) -> Complex32 {
        Complex32::new(e as f32, 0.0)
    }
    fn to_exp(self) -> i32 {
        self.re as i32
    }
}

impl WorkElement for CQ31 {
    #[inline]
    fn phase(turns: u32, _: f64) -> CQ31 {
        crate::sample::phasor::<CQ31>(turns)
    }
    #[inline]
    fn rotate(self, p: CQ31) -> CQ31 {
        Fx::rotate(self, p)
    }
    #[inline]
    fn half_sum(a: CQ31, b: CQ31) -> CQ31 {
        let h = |x: i32, y: i32| ((x as i64 + y as i64 + 1) >> 1) as i32;
        CQ31::new(h(a.re, b.re), h(a.im, b.im))
    }
    fn conj(self) -> CQ31 {
        CQ31::new(self.re, self.im.saturating_neg())
    }
    fn real(self) -> CQ31 {
        CQ31::new(self.re, 0)
    }
    fn ifft(buf: &mut [CQ31]) -> Result<i32, UnsupportedLength> {
        if buf.len() == 1 {
            return Ok(0);
        }
        let n = buf.len();
        crate::fixed::fft_q31(buf, Direction::Inverse).map_err(|_| UnsupportedLength(n))
    }
    fn twiddles(_: usize, _: &mut [CQ31]) {}
    fn c2r(
        src: &[CQ31],
        _: &[CQ31],
        line: &mut [CQ31],
        shift: impl Fn(usize) -> u32,
    ) -> Result<i32, UnsupportedLength> {
        let n = 2 * src.len().saturating_sub(1);
        let buf = line.get_mut(..src.len()).ok_or(UnsupportedLength(n))?;
        for (a, (b, v)) in buf.iter_mut().zip(src).enumerate() {
            *b = Fx::shr(*v, shift(a));
        }
        crate::fixed::irfft_packed_q31(buf).map_err(|_| UnsupportedLength(n))
    }
    fn normalise(buf: &mut [CQ31]) -> i32 {
        crate::sample::fx_normalise(buf)
    }
    fn from_exp(e: i32) -> CQ31 {
        CQ31::new(e, 0)
    }
    fn to_exp(self) -> i32 {
        self.re
    }
}

/// The image stage's pixel operations of a format.
pub trait PixelOps: Sample<Work: WorkElement> {
    /// Magnitude bits of a pixel code (31 or 15; 24, the mantissa, for f32).
    const PIXEL_BITS: i32;
    /// The integer code of a pixel (0 for f32).
    fn code(p: Self::Pixel) -> i64;
    /// The pixel of a packed C2R output element (its real part, or its imaginary part when
    /// `odd`), as the format stores it (Q15 drops [`Sample::PIXEL_SHIFT`] bits, rounding).
    fn pixel(w: Self::Work, odd: bool) -> Self::Pixel;
    /// Aligns the rows (exponents kept in `row_exps`) to one image exponent and adds
    /// `background` times the cue-weighted chord through the box; returns the image exponent.
    fn finish(
        camera: &Camera,
        dims: [usize; 3],
        background: Centre,
        cue: &DepthCue,
        row_exps: &[Self::Work],
        image: &mut [Self::Pixel],
    ) -> i32;
}

impl PixelOps for f32 {
    const PIXEL_BITS: i32 = 24;
    fn code(_: f32) -> i64 {
        0
    }
    fn pixel(w: Complex32, odd: bool) -> f32 {
        if odd {
            w.im
        } else {
            w.re
        }
    }
    fn finish(
        camera: &Camera,
        dims: [usize; 3],
        background: Centre,
        cue: &DepthCue,
        _: &[Complex32],
        image: &mut [f32],
    ) -> i32 {
        if background.value != 0.0 {
            add_box_term(camera, dims, background.value, cue, image);
        }
        0
    }
}

impl PixelOps for Q31 {
    const PIXEL_BITS: i32 = 31;
    fn code(p: Q31) -> i64 {
        p.0 as i64
    }
    fn pixel(w: CQ31, odd: bool) -> Q31 {
        Q31(if odd { w.im } else { w.re })
    }
    fn finish(
        camera: &Camera,
        dims: [usize; 3],
        background: Centre,
        cue: &DepthCue,
        row_exps: &[CQ31],
        image: &mut [Q31],
    ) -> i32 {
        let exp = |r: usize| row_exps[r].to_exp();
        let make = |v: i64| Q31(v.clamp(i32::MIN as i64, i32::MAX as i64) as i32);
        finish_fixed(
            camera,
            dims,
            background,
            cue,
            exp,
            image,
            31,
            |p| p.0 as i64,
            make,
        )
    }
}

impl PixelOps for Q15 {
    const PIXEL_BITS: i32 = 15;
    fn code(p: Q15) -> i64 {
        p.0 as i64
    }
    fn pixel(w: CQ31, odd: bool) -> Q15 {
        let v = if odd { w.im } else { w.re };
        Q15(shift_round(v as i64, 16).clamp(i16::MIN as i64, i16::MAX as i64) as i16)
    }
    fn finish(
        camera: &Camera,
        dims: [usize; 3],
        background: Centre,
        cue: &DepthCue,
        row_exps: &[CQ31],
        image: &mut [Q15],
    ) -> i32 {
        let exp = |r: usize| row_exps[r].to_exp();
        let make = |v: i64| Q15(v.clamp(i16::MIN as i64, i16::MAX as i64) as i16);
        finish_fixed(
            camera,
            dims,
            background,
            cue,
            exp,
            image,
            15,
            |p| p.0 as i64,
            make,
        )
    }
}

/// `Err(ImageOverflow)` at the first pixel of the `camera`'s image that is infinite or NaN: a
/// finite spectrum can still give pixels beyond f32 (sums of samples near its range, or the
/// weights of a best-effort view at an extinction far past the plan's), and such an image is
/// an error, not a result. Every f32 renderer checks its images with this.
pub fn check_finite(image: &[f32], camera: &Camera) -> Result<(), Error> {
    let w = camera.size.width;
    let n = (w * camera.size.height).min(image.len());
    match first_non_finite(&image[..n]) {
        Some(i) => Err(Error::ImageOverflow {
            row: i / w,
            col: i % w,
        }),
        None => Ok(()),
    }
}

/// The index of the first value that is infinite or NaN. One pass of lane-wise sums of
/// `0 * v` (NaN exactly for those, and vectorised), the search only when there is one.
pub fn first_non_finite(values: &[f32]) -> Option<usize> {
    let chunks = values.chunks_exact(8);
    let tail = chunks.remainder();
    let mut acc = [0.0f32; 8];
    for c in chunks {
        for (a, v) in acc.iter_mut().zip(c) {
            *a += *v * 0.0;
        }
    }
    if acc.iter().all(|a| *a == 0.0) && tail.iter().all(|v| v.is_finite()) {
        return None;
    }
    values.iter().position(|v| !v.is_finite())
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
    synthesize_as::<f32>(
        camera,
        dims,
        Centre::of_f32(background),
        cue,
        0,
        workspace,
        image,
    )
    .map(|_| ())
}

/// [`synthesize`] in any format: the slice at the front of `workspace` has the block exponent
/// `slice_exp` (0 in f32; see [`crate::sample`]); returns the image's exponent (pixel code `p`
/// stands for `p * 2^exponent`; 0 in f32).
pub fn synthesize_as<S: PixelOps>(
    camera: &Camera,
    dims: [usize; 3],
    background: Centre,
    cue: &DepthCue,
    slice_exp: i32,
    workspace: &mut [S::Work],
    image: &mut [S::Pixel],
) -> Result<i32, Error> {
    let (lu, lv) = (camera.lu, camera.lv);
    let (w, h) = (camera.size.width, camera.size.height);
    let needed = workspace_len_as(lu, lv, S::PRECISION);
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
    let fixed = S::BLOCK_FLOAT;
    let cols = lu / 2 + 1;
    let (slice, rest) = workspace.split_at_mut(slice_len(lu, lv));
    let (phase_u, rest) = rest.split_at_mut(cols);
    let (twiddle, rest) = rest.split_at_mut(if fixed { 0 } else { lu / 2 });
    let (line, rest) = rest.split_at_mut(if fixed { lv.max(cols) } else { lv.max(lu / 2) });
    let (col_exps, rest) = rest.split_at_mut(if fixed { cols } else { 0 });
    let (row_exps, _) = rest.split_at_mut(if fixed { lv + 1 } else { 0 });
    let bad_len = |_| Error::InvalidImageSize {
        width: w,
        height: h,
    };

    half_pixel_phase(slice, phase_u, lu, lv, w % 2 == 0, h % 2 == 0);
    symmetrise(slice, lu, lv);

    // Inverse along v for every stored column.
    let col = &mut line[..lv];
    let mut top = ZERO_EXP;
    for a in 0..cols {
        for (ib, v) in col.iter_mut().enumerate() {
            *v = slice[ib * cols + a];
        }
        let e = S::Work::ifft(col).map_err(bad_len)? - S::Work::normalise(col);
        for (ib, v) in col.iter().enumerate() {
            slice[ib * cols + a] = *v;
        }
        if fixed {
            col_exps[a] = S::Work::from_exp(slice_exp + e);
            top = top.max(slice_exp + e);
        }
    }

    // Complex-to-real along u, only for the rows the image keeps.
    S::Work::twiddles(lu, twiddle);
    let row_top = ((h - 1) / 2) as i64;
    let left = (w / 2) as i64;
    for r in 0..h {
        let iv = (row_top - r as i64).rem_euclid(lv as i64) as usize;
        let src = &slice[iv * cols..][..cols];
        // Fixed point: the columns are aligned to the largest exponent on the way in.
        let e = S::Work::c2r(src, twiddle, line, |a| {
            (top - col_exps[a].to_exp()).max(0) as u32
        })
        .map_err(bad_len)?
            - S::Work::normalise(&mut line[..lu / 2]);
        let out = &mut image[r * w..][..w];
        for (c, o) in out.iter_mut().enumerate() {
            let iu = (c as i64 - left).rem_euclid(lu as i64) as usize;
            *o = S::pixel(line[iu / 2], !iu.is_multiple_of(2));
        }
        if fixed {
            row_exps[r] = S::Work::from_exp(top + e + S::PIXEL_SHIFT);
        }
    }
    Ok(S::finish(
        camera,
        dims,
        background,
        cue,
        &row_exps[..if fixed { h } else { 0 }],
        &mut image[..w * h],
    ))
}

/// Multiplies `S(a, b)` by `exp(2 pi i (a su / Lu + b sv / Lv))`, `su, sv` = 1/2 for even sides.
fn half_pixel_phase<W: WorkElement>(
    slice: &mut [W],
    phase_u: &mut [W],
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
    // a / (2 Lu) and b / (2 Lv) turns in Q0.32 (wrapping for negative b).
    let turns = |f: i64, l: usize| ((f << 31) / l as i64) as u32;
    for (a, p) in phase_u.iter_mut().enumerate() {
        *p = if even_w {
            W::phase(turns(a as i64, lu), tau * 0.5 * a as f64 / lu as f64)
        } else {
            W::phase(0, 0.0)
        };
    }
    for ib in 0..=lv {
        let fb = row_frequency(ib, lv);
        let pv = if even_h {
            W::phase(turns(fb, lv), tau * 0.5 * fb as f64 / lv as f64)
        } else {
            W::phase(0, 0.0)
        };
        for (v, pu) in slice[ib * cols..][..cols].iter_mut().zip(phase_u.iter()) {
            *v = v.rotate(pu.rotate(pv));
        }
    }
}

/// Hermitian symmetrisation of the one-sided grid `[-L/2, L/2)^2` (the real part of the model),
/// on the half plane `a in 0..=Lu/2` with the extra row `b = +Lv/2`:
/// - Nyquist row, `a < Lu/2`: `H(a, -Lv/2) = (T(a, -Lv/2) + T(a, +Lv/2)) / 2`;
/// - Nyquist column, `|b| < Lv/2`: `H(Lu/2, b) = (T(Lu/2, b) + conj T(Lu/2, -b)) / 2`;
/// - the corner: `H(Lu/2, -Lv/2) = Re T(Lu/2, +Lv/2)` (the model's corner point is
///   `(-Lu/2, -Lv/2)`, whose mirror image is `(+Lu/2, +Lv/2)`).
fn symmetrise<W: WorkElement>(slice: &mut [W], lu: usize, lv: usize) {
    let cols = lu / 2 + 1;
    let hr = lu / 2;
    let nyq = lv / 2; // row index of b = -Lv/2
    let extra = lv; // row index of b = +Lv/2
    let corner = slice[extra * cols + hr].real();
    for a in 0..hr {
        let t = W::half_sum(slice[nyq * cols + a], slice[extra * cols + a]);
        slice[nyq * cols + a] = t;
    }
    for ib in 1..nyq {
        let jb = lv - ib; // row of -b
        let p = slice[ib * cols + hr];
        let m = slice[jb * cols + hr];
        let h = W::half_sum(p, m.conj());
        slice[ib * cols + hr] = h;
        slice[jb * cols + hr] = h.conj();
    }
    slice[hr] = slice[hr].real();
    slice[nyq * cols + hr] = corner;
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

/// The fixed-point end of the image stage: one exponent for the image (room for the box term
/// when there is a background), every row shifted to it, then the box term added in codes.
#[allow(clippy::too_many_arguments)]
fn finish_fixed<P: Copy>(
    camera: &Camera,
    dims: [usize; 3],
    background: Centre,
    cue: &DepthCue,
    row_exp: impl Fn(usize) -> i32,
    image: &mut [P],
    bits: i32,
    code: impl Fn(P) -> i64,
    make: impl Fn(i64) -> P,
) -> i32 {
    let (w, h) = (camera.size.width, camera.size.height);
    let mut top = (0..h).map(&row_exp).max().unwrap_or(ZERO_EXP);
    let boxes = if background.mantissa != 0 {
        crate::fixed::boxterm::BoxTerm::new(camera, dims, background, cue)
    } else {
        None
    };
    if let Some(b) = &boxes {
        // Image codes below 2^bits, box values below 2^(bit length): one more bit for the sum.
        let reach = b.max_bits() - bits;
        top = if top == ZERO_EXP {
            reach
        } else {
            top.max(reach)
        } + 1;
    }
    if top == ZERO_EXP {
        return 0;
    }
    for r in 0..h {
        let s = (top - row_exp(r)).max(0) as u32;
        for p in image[r * w..][..w].iter_mut() {
            *p = make(shift_round(code(*p), s));
        }
    }
    if let Some(b) = &boxes {
        for r in 0..h {
            for c in 0..w {
                let add = b.code(r, c, top);
                let p = &mut image[r * w + c];
                *p = make(code(*p).saturating_add(add));
            }
        }
    }
    top
}

#[cfg(test)]
mod tests {
    use super::{check_finite, first_non_finite};
    use crate::camera::{Camera, ImageSize, View};

    #[test]
    fn first_non_finite_finds_every_kind_anywhere() {
        for len in [0, 1, 7, 8, 9, 23, 64] {
            let mut clean = [0.0f32; 64];
            for (i, v) in clean.iter_mut().enumerate() {
                *v = i as f32 * -1.5e30;
            }
            assert_eq!(first_non_finite(&clean[..len]), None, "len {len}");
            for at in 0..len {
                for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                    let mut v = clean;
                    v[at] = bad;
                    if at + 1 < len {
                        v[len - 1] = f32::INFINITY;
                    }
                    assert_eq!(first_non_finite(&v[..len]), Some(at), "len {len} at {at}");
                }
            }
        }
    }

    #[test]
    fn check_finite_names_the_pixel_and_ignores_the_rest_of_the_buffer() {
        let size = ImageSize {
            width: 5,
            height: 4,
        };
        let cam = Camera::new(&View::along([0.0, 0.0, 1.0]), size, [4, 4, 4]).unwrap();
        let mut image = [1.0f32; 24];
        image[22] = f32::NAN;
        assert_eq!(check_finite(&image, &cam), Ok(()));
        image[13] = f32::INFINITY;
        assert_eq!(
            check_finite(&image, &cam),
            Err(crate::Error::ImageOverflow { row: 2, col: 3 })
        );
    }
}
