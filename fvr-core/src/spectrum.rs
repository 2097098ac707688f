//! The prepared spectrum: the Hermitian half of the padded, deapodized volume's 3D DFT.
//!
//! Layout: `data[(jz * My + jy) * (Mx/2 + 1) + jx]`, `jx in 0..=Mx/2`, rows and planes in FFT
//! order (index `j` holds frequency `j` below `M/2` and `j - M` from `M/2` on; `M/2` itself is
//! `-M/2`). Each entry is
//!
//! ```text
//! G(j) = sum_x q'(x) exp(-2 pi i sum_d j_d x_d / M_d),   x_d = i_d - (n_d - 1)/2,
//! ```
//!
//! the DTFT of the deapodized samples at the grid frequencies, with the volume's centring phase
//! folded in. G is Hermitian, `G(-j) = conj G(j)`, and (anti)periodic along each axis,
//! `G(j + M_d e_d) = s_d G(j)` with `s_d = (-1)^(n_d - 1)`.
//!
//! The element type is the sample format's ([`Sample::Spec`]): `Complex32` for f32 (the
//! default), [`crate::fixed::CQ31`] or [`crate::fixed::CQ15`] for the fixed-point formats, whose
//! codes stand for `G = code * 2^exponent` in the volume's units with one block
//! [`Spectrum::exponent`].
//!
//! Q15 keeps an exponent per (jy, jx) line (the z lines prepare transforms last): element
//! `(jz, jy, jx)` stands for `code * 2^(exponent - shift(jy, jx))`, each line at its own full
//! scale. One exponent for the whole spectrum would keep 16 bits relative to its largest
//! element only, and a weak line (high frequencies, most of the spectrum) would lose the bits
//! that its share of a strongly cued image needs: on the 32^3 sphere and slab at `R N = 8`,
//! quantising the exact spectrum to 16 bits with one exponent gives 3.3e-3, with one per line
//! 3.9e-4. The shifts are bytes, `My (Mx/2 + 1)` of them packed four per `CQ15` after the
//! codes ([`stored_len`]); shifts past 255 are stored as 255 (such a line is below every
//! product the slice keeps).

use crate::error::Error;
use crate::plan::{half_len, Plan};
use crate::sample::{Centre, Precision, Sample};
use num_complex::Complex32;

/// Elements a spectrum of `precision` takes on a padded `grid`: the Hermitian half, then for Q15
/// the line shifts (one byte per (jy, jx) line).
pub const fn stored_len(grid: [usize; 3], precision: Precision) -> usize {
    let lines = half_len(grid[0]) * grid[1];
    // Four byte-sized shifts per CQ15, the only format with them.
    let shifts = if precision.line_shifts() {
        lines.div_ceil(4)
    } else {
        0
    };
    lines * grid[2] + shifts
}

/// Bins of the energy profile along each axis.
pub const PROFILE_BINS: usize = 16;

/// The bin of sample `i` of an axis of `n` samples (each sample its own bin when n is small).
pub fn bin_of(i: usize, n: usize) -> usize {
    if n <= PROFILE_BINS {
        i
    } else {
        i * PROFILE_BINS / n
    }
}

/// The central sample of bin `b` of an axis of `n` samples.
pub fn bin_centre(b: usize, n: usize) -> usize {
    if n <= PROFILE_BINS {
        b
    } else {
        // The samples of bin b are ceil(b n / B) .. ceil((b+1) n / B) - 1.
        let lo = (b * n).div_ceil(PROFILE_BINS);
        let hi = ((b + 1) * n).div_ceil(PROFILE_BINS) - 1;
        (lo + hi) / 2
    }
}

/// Where the energy `sum (q - c)^2` of the band-limited part lies along each axis: fractions
/// per bin, summing to 1 per axis. It makes the error estimate of a view data-aware: the
/// gridding error varies with position (least at the centre), so a volume whose energy sits
/// in the middle renders better than one that fills its box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnergyProfile {
    /// `bins[d][b]`: the fraction of the energy in bin b along axis d.
    pub bins: [[f32; PROFILE_BINS]; 3],
}

/// What a spectrum carries besides its data: keep it with stored spectrum data to rebuild the
/// [`Spectrum`] later with [`Spectrum::from_meta`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpectrumMeta {
    /// The constant background split off before the transform.
    pub background: f32,
    /// The block exponent (0 for f32).
    pub exponent: i32,
    /// The volume's energy profile, if known.
    pub profile: Option<EnergyProfile>,
}

/// A spectrum ready for slicing, borrowing its plan and its storage.
#[derive(Clone, Copy, Debug)]
pub struct Spectrum<'a, S: Sample = f32> {
    plan: &'a Plan,
    data: &'a [S::Spec],
    /// Q15: the line shifts (see the module docs); empty otherwise.
    shifts: &'a [S::Spec],
    centre: Centre,
    exponent: i32,
    peak: u64,
    profile: Option<EnergyProfile>,
}

impl<'a> Spectrum<'a, f32> {
    /// Wraps f32 spectrum data prepared earlier (e.g. kept in flash) for `plan`, with the
    /// background value that was split off.
    pub fn from_parts(
        plan: &'a Plan,
        data: &'a [Complex32],
        background: f32,
    ) -> Result<Spectrum<'a>, Error> {
        Spectrum::from_raw(plan, data, background, 0)
    }
}

impl<'a, S: Sample> Spectrum<'a, S> {
    /// Wraps spectrum data of any format prepared earlier for `plan`: the codes (Q15: and the
    /// line shifts after them, [`Plan::spectrum_len_as`] elements in all), the background that
    /// was split off and the block exponent ([`Spectrum::exponent`], 0 for f32) that
    /// [`crate::prepare_as`] reported.
    pub fn from_raw(
        plan: &'a Plan,
        data: &'a [S::Spec],
        background: f32,
        exponent: i32,
    ) -> Result<Spectrum<'a, S>, Error> {
        if data.len() < plan.spectrum_len_as(S::PRECISION) {
            return Err(Error::SpectrumMismatch);
        }
        if !background.is_finite() {
            return Err(Error::InvalidBackground);
        }
        let (data, shifts) = data.split_at(plan.spectrum_len());
        Spectrum::assemble(plan, data, shifts, Centre::of_f32(background), exponent)
    }

    /// The spectrum of the codes `data` and (Q15) the line shifts `shifts`.
    pub(crate) fn assemble(
        plan: &'a Plan,
        data: &'a [S::Spec],
        shifts: &'a [S::Spec],
        centre: Centre,
        exponent: i32,
    ) -> Result<Spectrum<'a, S>, Error> {
        let n = plan.spectrum_len();
        let t = plan.spectrum_len_as(S::PRECISION) - n;
        if data.len() < n || shifts.len() < t {
            return Err(Error::SpectrumMismatch);
        }
        let (data, shifts) = (&data[..n], &shifts[..t]);
        Ok(Spectrum {
            plan,
            data,
            shifts,
            centre,
            exponent,
            peak: S::peak(data),
            profile: None,
        })
    }

    /// Rebuilds a spectrum from its data and the [`SpectrumMeta`] of the one prepared.
    pub fn from_meta(
        plan: &'a Plan,
        data: &'a [S::Spec],
        meta: SpectrumMeta,
    ) -> Result<Spectrum<'a, S>, Error> {
        let s = Spectrum::from_raw(plan, data, meta.background, meta.exponent)?;
        Ok(match meta.profile {
            Some(p) => s.with_profile(p),
            None => s,
        })
    }

    /// The background, exponent and profile, to store beside the data.
    pub fn meta(&self) -> SpectrumMeta {
        SpectrumMeta {
            background: self.background(),
            exponent: self.exponent,
            profile: self.profile,
        }
    }

    /// The same spectrum with the energy profile of its volume (prepare records it; one kept
    /// with stored spectra can be reattached).
    pub fn with_profile(mut self, profile: EnergyProfile) -> Spectrum<'a, S> {
        self.profile = Some(profile);
        self
    }

    /// The volume's energy profile, when known: what the per-view error estimate weights the
    /// gridding error with. Without it the estimate assumes the worst position.
    pub fn profile(&self) -> Option<&EnergyProfile> {
        self.profile.as_ref()
    }

    /// The plan it was prepared with.
    pub fn plan(&self) -> &'a Plan {
        self.plan
    }

    /// The stored half spectrum (the codes; without Q15's line shifts).
    pub fn data(&self) -> &'a [S::Spec] {
        self.data
    }

    /// Bits the codes of line `line = jy (Mx/2 + 1) + jx` sit below [`Spectrum::exponent`]
    /// (Q15; 0 in the other formats, whose lines share the exponent).
    #[inline(always)]
    pub fn line_shift(&self, line: usize) -> u32 {
        if S::LINE_SHIFTS {
            S::get_shift(self.shifts, line)
        } else {
            0
        }
    }

    /// The constant background c split off before the transform (its box term is added to
    /// every image analytically). Integer volumes keep it to 1/256 of a unit.
    pub fn background(&self) -> f32 {
        self.centre.value
    }

    /// The background exactly, as `(mantissa, exponent)`: `c = mantissa * 2^exponent`.
    pub fn background_parts(&self) -> (i64, i32) {
        (self.centre.mantissa, self.centre.exponent)
    }

    /// The background as the image stage takes it ([`crate::image::synthesize_as`]).
    pub fn centre(&self) -> Centre {
        self.centre
    }

    /// The block exponent: an element with codes `(re, im)` stands for `(re + i im) *
    /// 2^exponent` in the volume's units (0 for f32, whose elements are values; Q15 lines
    /// `2^-`[`Spectrum::line_shift`] times that).
    pub fn exponent(&self) -> i32 {
        self.exponent
    }

    /// The largest component code (`max |re|, |im|`; 0 for f32).
    pub fn peak(&self) -> u64 {
        self.peak
    }

    /// Columns per row, `Mx/2 + 1`.
    pub fn row_len(&self) -> usize {
        half_len(self.plan.grid()[0])
    }

    /// The sign `s_d = (-1)^(n_d - 1)` picked up per period along each axis.
    pub fn period_signs(&self) -> [f32; 3] {
        let dims = self.plan.dims();
        [0, 1, 2].map(|d| if dims[d].is_multiple_of(2) { -1.0 } else { 1.0 })
    }
}
