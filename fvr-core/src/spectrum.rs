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

use crate::error::Error;
use crate::plan::{half_len, Plan};
use crate::sample::{Centre, Sample};
use num_complex::Complex32;

/// A spectrum ready for slicing, borrowing its plan and its storage.
#[derive(Clone, Copy, Debug)]
pub struct Spectrum<'a, S: Sample = f32> {
    plan: &'a Plan,
    data: &'a [S::Spec],
    centre: Centre,
    exponent: i32,
    peak: u64,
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
    /// Wraps spectrum data of any format prepared earlier for `plan`: the codes, the
    /// background that was split off and the block exponent ([`Spectrum::exponent`], 0 for
    /// f32) that [`crate::prepare_as`] reported.
    pub fn from_raw(
        plan: &'a Plan,
        data: &'a [S::Spec],
        background: f32,
        exponent: i32,
    ) -> Result<Spectrum<'a, S>, Error> {
        if data.len() < plan.spectrum_len() {
            return Err(Error::SpectrumMismatch);
        }
        if !background.is_finite() {
            return Err(Error::InvalidBackground);
        }
        Spectrum::assemble(plan, data, Centre::of_f32(background), exponent)
    }

    pub(crate) fn assemble(
        plan: &'a Plan,
        data: &'a [S::Spec],
        centre: Centre,
        exponent: i32,
    ) -> Result<Spectrum<'a, S>, Error> {
        if data.len() < plan.spectrum_len() {
            return Err(Error::SpectrumMismatch);
        }
        let data = &data[..plan.spectrum_len()];
        Ok(Spectrum {
            plan,
            data,
            centre,
            exponent,
            peak: S::peak(data),
        })
    }

    /// The plan it was prepared with.
    pub fn plan(&self) -> &'a Plan {
        self.plan
    }

    /// The stored half spectrum.
    pub fn data(&self) -> &'a [S::Spec] {
        self.data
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
    /// 2^exponent` in the volume's units (0 for f32, whose elements are values).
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
