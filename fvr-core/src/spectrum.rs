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

use crate::error::Error;
use crate::plan::{half_len, Plan};
use num_complex::Complex32;

/// A spectrum ready for slicing, borrowing its plan and its storage.
#[derive(Clone, Copy, Debug)]
pub struct Spectrum<'a> {
    plan: &'a Plan,
    data: &'a [Complex32],
    background: f32,
}

impl<'a> Spectrum<'a> {
    /// Wraps spectrum data prepared earlier (e.g. kept in flash) for `plan`, with the
    /// background value that was split off.
    pub fn from_parts(
        plan: &'a Plan,
        data: &'a [Complex32],
        background: f32,
    ) -> Result<Spectrum<'a>, Error> {
        if data.len() < plan.spectrum_len() {
            return Err(Error::SpectrumMismatch);
        }
        if !background.is_finite() {
            return Err(Error::InvalidBackground);
        }
        Ok(Spectrum {
            plan,
            data: &data[..plan.spectrum_len()],
            background,
        })
    }

    /// The plan it was prepared with.
    pub fn plan(&self) -> &'a Plan {
        self.plan
    }

    /// The stored half spectrum.
    pub fn data(&self) -> &'a [Complex32] {
        self.data
    }

    /// The constant background c split off before the transform (its box term is added to
    /// every image analytically).
    pub fn background(&self) -> f32 {
        self.background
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
