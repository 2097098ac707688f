//! The band a view needs: which slice points its tolerance lets it leave out.
//!
//! In: a spectrum's radial [`Envelope`] (largest and mean `|G|^2` per bin of `r^2`, recorded by
//! [`Spectrum::with_recorded_envelope`] or fvr-simd's `SpectrumBuf::record_envelope`), the view's
//! per-axis kernel tables (the plan's real ones for a plain view, the exponential cue's complex
//! ones), the view's slice grid and the share of the tolerance the kernel leaves free. Out: a
//! squared radius `rc2`; slice points whose frequency, wrapped into the unit cell, has
//! `|k|^2 >= rc2` are set to 0.
//!
//! Why it is safe: a slice value is `Q(k) = sum w_x w_y w_z G(j)` over taps within half the
//! kernel's width of `M k` on every axis, so `|Q(k)| <= L1 max |G(j)|`, where `L1` is the
//! product over the axes of the largest `sum_t |w_t(u)|`, and every tap's radius lies within
//! `delta = |(w_d / 2 M_d)_d|` of `|k|` (the distance to the nearest integer is 1-Lipschitz on
//! each axis; a chunk of the envelope is counted at its smallest radius, which widens the
//! window by `(CHUNK - 1) / Mx`). [`Bounds::bound2`] is that bound squared per bin, checked
//! against the interpolator at random frequencies by
//! `tests/simd_agreement.rs::band_bound_holds_at_every_frequency` (worst `|Q|^2 / bound` 0.25
//! to 0.56 over blobs, the sphere and slab and white noise, plain; 0.008-0.15 exponential).
//! Splitting each axis's taps into near and far ones (the far ones read at the full reach,
//! the near ones at one grid step) was tried and chose wider radii: the two parts' largest
//! sums fall at different offsets, and their sum exceeds the L1 sum more than the shorter
//! reach saves on these spectra. The
//! skipped values' energy is at most the sum of the bounds of the skipped points (both
//! Hermitian halves), and by Parseval it reaches the full `Lu x Lv` image as that sum over
//! `Lu Lv`, so the relative L2 error of the (cropped) image from the skipped points is at most
//! `sqrt(T / (Lu Lv |I|^2))`. The renderer sums `T` while it walks the slice and checks this
//! against the image it made; a view that misses is rendered again with every point. The
//! radius itself is chosen before the walk from the envelope's means (a prediction of the
//! view's energy, only to choose well).
//!
//! What the cut costs is a few operations per point (the wrapped radius); what it saves is
//! the point's setup and taps. A smooth volume at a loose tolerance skips a third or more of
//! its slice; a full-band volume, or a tight tolerance, skips nothing.

use crate::kernel::view::TapValues;
use crate::spectrum::{envelope_bin, envelope_bin_start, Envelope, ENVELOPE_BINS, ENVELOPE_CHUNK};
use crate::Spectrum;

/// Share of the predicted image energy the chosen radius plans for: the prediction assumes
/// the spectrum's mean on every shell and the whole image inside the crop, and leaves the
/// corners' bound at its worst, so it errs low. On the N = 128 blobs at 3e-4 a share of 1/4
/// kept bounds of 7e-5 against the 3e-4 allowed; 1 keeps 1.5-1.7e-4, and no view missed.
const PREDICTION_SHARE: f64 = 1.0;

/// Share of the slice grid outside the disc `|k| <= 1/2` (`1 - pi/4`): corner points whose
/// wrapped radius is anywhere from 0.29 up.
const CORNERS: f64 = 1.0 - core::f64::consts::FRAC_PI_4;

/// The per-bin bounds of one spectrum under its plan's real kernel.
#[derive(Clone, Debug)]
pub struct Bounds {
    /// `bound2[b]`: the largest `|Q(k)|^2` of a slice point whose wrapped `|k|^2` is in bin b.
    pub bound2: [f64; ENVELOPE_BINS],
    /// `mean2[b]`: the predicted mean `|Q(k)|^2` of such a point.
    pub mean2: [f64; ENVELOPE_BINS],
}

impl Bounds {
    /// The bounds of a plain view of `spectrum` (the plan's real tables; `None` without a
    /// recorded envelope).
    pub fn plain(spectrum: &Spectrum) -> Option<Bounds> {
        let t = spectrum.plan().axis_tables();
        Some(Bounds::new(
            spectrum.envelope()?,
            spectrum.plan().grid(),
            [t[0], t[1], t[2]],
        ))
    }

    /// The bounds of a spectrum with envelope `env` on `grid` under the per-axis tables `axes`.
    pub fn new(env: &Envelope, grid: [usize; 3], axes: [&dyn TapValues; 3]) -> Bounds {
        let mut l1 = 1.0f64;
        let mut gain2 = 1.0f64;
        let mut delta2 = 0.0f64;
        for d in 0..3 {
            let t = axes[d];
            // The weights are polynomials of modest degree in u: their L1 sum on a fine grid,
            // plus a margin for what lies between the nodes (the bound); and the mean of
            // |sum_t w_t|^2, what a smooth spectrum's values are scaled by (the prediction:
            // the exponential cue's weights have a large L1 sum but a small one).
            let (mut worst, mut mean) = (0.0f64, 0.0f64);
            for i in 0..=256 {
                let u = i as f64 / 256.0;
                let (mut sum, mut total) = (0.0f64, num_complex::Complex64::new(0.0, 0.0));
                for tap in 0..t.taps() {
                    let w = t.tap_value(tap, u);
                    sum += w.norm();
                    total += w;
                }
                worst = worst.max(sum);
                mean += total.norm_sqr() / 257.0;
            }
            l1 *= worst * 1.01;
            gain2 *= mean;
            let half = t.taps() as f64 / (2.0 * grid[d] as f64);
            delta2 += half * half;
        }
        let delta = libm::sqrt(delta2);
        let chunk = (ENVELOPE_CHUNK - 1) as f64 / grid[0] as f64;
        let l2 = l1 * l1;
        let mut bound2 = [0.0f64; ENVELOPE_BINS];
        let mut mean2 = [0.0f64; ENVELOPE_BINS];
        for b in 0..ENVELOPE_BINS {
            let lo = libm::sqrt(envelope_bin_start(b)) - delta - chunk;
            let hi = if b + 1 < ENVELOPE_BINS {
                libm::sqrt(envelope_bin_start(b + 1)) + delta
            } else {
                1.0
            };
            let lo = lo.max(0.0);
            let (first, last) = (envelope_bin(lo * lo), envelope_bin(hi * hi));
            let peak = env.peak[first..=last].iter().fold(0.0f32, |a, &x| a.max(x));
            bound2[b] = l2 * peak as f64;
            mean2[b] = gain2 * env.mean[b] as f64;
        }
        Bounds { bound2, mean2 }
    }
}

/// The squared wrapped radius of frequency `k` (cycles per sample; each axis reduced to its
/// distance from the nearest integer). A slice point has `|k_d| <= 1/sqrt 2` on every axis
/// (`k = su right + sv up`, `|su|, |sv| <= 1/2`), so one conditional step wraps it; larger
/// values take a floor.
#[inline(always)]
pub fn wrapped_r2(k: [f64; 3]) -> f64 {
    let wrap = |x: f64| {
        if x > 0.5 {
            if x < 1.5 {
                x - 1.0
            } else {
                x - libm::floor(x + 0.5)
            }
        } else if x < -0.5 {
            if x > -1.5 {
                x + 1.0
            } else {
                x - libm::floor(x + 0.5)
            }
        } else {
            x
        }
    };
    // Not `k.map(wrap)`: that was compiled as a call per point, its result read back through
    // the stack (6% of a 1e-6 view's slice time).
    let (x, y, z) = (wrap(k[0]), wrap(k[1]), wrap(k[2]));
    x * x + y * y + z * z
}

/// The squared radius past which a view of `lu x lv` slice points leaves points out, so that
/// the bound of what it leaves out is predicted to stay within `budget2` (squared relative
/// error) for every channel's `bounds`; `None` when it would leave out nothing.
pub fn choose(bounds: &[Bounds], lu: usize, lv: usize, budget2: f64) -> Option<f64> {
    let first = bounds
        .iter()
        .map(|b| cut_bin(b, lu, lv, budget2))
        .max()
        .unwrap_or(ENVELOPE_BINS);
    (first < ENVELOPE_BINS).then(|| envelope_bin_start(first))
}

/// The first envelope bin one channel's view can leave out ([`choose`] takes the largest over
/// the channels; [`ENVELOPE_BINS`]: none).
pub fn cut_bin(c: &Bounds, lu: usize, lv: usize, budget2: f64) -> usize {
    if budget2.is_nan() || budget2 <= 0.0 {
        return ENVELOPE_BINS;
    }
    let points = lu as f64 * lv as f64;
    let width = envelope_bin_start(1);
    // Bins wholly inside the disc |k| <= 1/2: an annulus of the slice plane, pi width Lu Lv
    // points (the corners are accounted for separately).
    let disc = (0..ENVELOPE_BINS)
        .take_while(|&b| envelope_bin_start(b + 1) <= 0.25)
        .count();
    let per_bin = core::f64::consts::PI * width * points;
    let energy: f64 = c.mean2[..disc].iter().map(|m| m * per_bin).sum();
    let allowed = budget2 * energy * PREDICTION_SHARE;
    let (mut tail, mut worst) = (0.0f64, 0.0f64);
    let mut cut = ENVELOPE_BINS;
    for b in (0..ENVELOPE_BINS).rev() {
        if b < disc {
            tail += per_bin * c.bound2[b];
        }
        worst = worst.max(c.bound2[b]);
        if tail + CORNERS * points * worst > allowed {
            break;
        }
        cut = b;
    }
    cut
}

/// The share of a view's slice grid (the square `|su|, |sv| <= 1/2`) inside the radius
/// `sqrt(rc2)`: what a band keeps of it, the corners' wrapped points aside.
pub fn kept_share(rc2: f64) -> f64 {
    let (r, h) = (libm::sqrt(rc2.max(0.0)), 0.5f64);
    if r <= h {
        core::f64::consts::PI * r * r
    } else if r * r >= 2.0 * h * h {
        1.0
    } else {
        // The disc less its four segments past the square's sides.
        let segment = r * r * libm::acos(h / r) - h * libm::sqrt(r * r - h * h);
        core::f64::consts::PI * r * r - 4.0 * segment
    }
}

/// The envelope bin of slice point `k` if it lies past the band `rc2` (wrapped `|k|^2 >=
/// rc2`), `None` if the band keeps it: the one rule every renderer and the benchmark apply.
#[inline(always)]
pub fn left_out_bin(k: [f64; 3], rc2: f64) -> Option<usize> {
    let r2 = wrapped_r2(k);
    (r2 >= rc2).then(|| envelope_bin(r2))
}

/// Whether slice point `k` lies past the band `rc2`; if so, its bound under `bounds` is added
/// to `tail` (the caller writes the point as 0).
#[inline(always)]
pub fn leaves_out(k: [f64; 3], rc2: f64, bounds: &Bounds, tail: &mut f64) -> bool {
    match left_out_bin(k, rc2) {
        Some(bin) => {
            *tail += bounds.bound2[bin];
            true
        }
        None => false,
    }
}

/// The squared error a view's band may add: the tolerance's square less the kernel's
/// estimate's (the two add in quadrature); 0 or less leaves nothing out.
pub fn budget2(tolerance: f64, estimate: f64) -> f64 {
    tolerance * tolerance - estimate * estimate
}

/// The squared relative L2 error bound of `image` (the `camera`'s crop) from the points left
/// out, whose bounds sum to `tail` over one Hermitian half of the `Lu x Lv` slice: by Parseval
/// `2 tail / (Lu Lv)` against the image's energy.
pub fn left_out_error2(tail: f64, camera: &crate::Camera, image: &[f32]) -> f64 {
    let n = (camera.size.width * camera.size.height).min(image.len());
    let energy: f64 = image[..n].iter().map(|&x| x as f64 * x as f64).sum();
    let t = 2.0 * tail / (camera.lu as f64 * camera.lv as f64);
    if energy > 0.0 {
        t / energy
    } else if t == 0.0 {
        0.0
    } else {
        f64::INFINITY
    }
}
