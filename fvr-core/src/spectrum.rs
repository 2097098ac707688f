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

/// Bins of the radial [`Envelope`], uniform in `r^2` over `[0, 3/4]` (`r` the length of a
/// frequency in cycles per sample, each axis wrapped into `[-1/2, 1/2]`: `r <= sqrt(3)/2`).
pub const ENVELOPE_BINS: usize = 128;

/// Stored values per envelope chunk: each run of this many consecutive `jx` of a row is
/// counted at its smallest radius (so a bound must widen its window by `(CHUNK - 1) / Mx`).
pub const ENVELOPE_CHUNK: usize = 4;

/// The envelope bin of a squared radius `r2` (cycles per sample squared).
#[inline(always)]
pub fn envelope_bin(r2: f64) -> usize {
    // `as` saturates (negative and NaN to 0).
    ((r2 * (ENVELOPE_BINS as f64 / 0.75)) as usize).min(ENVELOPE_BINS - 1)
}

/// The squared radius where envelope bin `b` starts.
pub fn envelope_bin_start(b: usize) -> f64 {
    b as f64 * (0.75 / ENVELOPE_BINS as f64)
}

/// How large a spectrum's values are by radius: per [`envelope_bin`], the largest and the mean
/// `|G(j)|^2` of the stored values. The largest bounds every slice value a view could leave out
/// (a slice value is a weighted sum of the taps around it, so `|Q(k)| <= sum |w| max |G|` over
/// the taps, whose radii are within the kernel's half-diagonal of `|k|`); the mean predicts a
/// view's energy. Recorded by fvr-simd's prepare; `None` where a spectrum was made without it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Envelope {
    /// `peak[b]`: the largest `|G|^2` counted in bin b (a chunk of [`ENVELOPE_CHUNK`] values at
    /// its smallest radius).
    pub peak: [f32; ENVELOPE_BINS],
    /// `mean[b]`: the mean `|G|^2` of the values counted in bin b (0 where none is).
    pub mean: [f32; ENVELOPE_BINS],
}

/// The running sums an [`Envelope`] is made of: add every stored row once (in any order, on
/// any number of partial sums merged afterwards), then [`EnvelopeSums::finish`].
#[derive(Clone, Debug)]
pub struct EnvelopeSums {
    peak: [f32; ENVELOPE_BINS],
    sum: [f64; ENVELOPE_BINS],
    count: [u64; ENVELOPE_BINS],
}

impl Default for EnvelopeSums {
    fn default() -> Self {
        EnvelopeSums {
            peak: [0.0; ENVELOPE_BINS],
            sum: [0.0; ENVELOPE_BINS],
            count: [0; ENVELOPE_BINS],
        }
    }
}

/// The squared frequency of index `j` on an axis of `m` (FFT order), in cycles per sample.
pub fn frequency2(j: usize, m: usize) -> f64 {
    let f = if j < m / 2 {
        j as f64
    } else {
        j as f64 - m as f64
    } / m as f64;
    f * f
}

impl EnvelopeSums {
    /// Adds the stored row `(jy, jz)` of a spectrum on `grid`: its `Mx/2 + 1` values `row`
    /// (`jx = 0..`). Overflow is the caller's to check (prepare refuses such a spectrum).
    pub fn add_row(&mut self, grid: [usize; 3], jy: usize, jz: usize, row: &[Complex32]) {
        let yz = frequency2(jy, grid[1]) + frequency2(jz, grid[2]);
        for (i, values) in row.chunks(ENVELOPE_CHUNK).enumerate() {
            let bin = envelope_bin(frequency2(i * ENVELOPE_CHUNK, grid[0]) + yz);
            let (mut peak, mut sum) = (0.0f32, 0.0f64);
            for v in values {
                let n = v.re * v.re + v.im * v.im;
                peak = peak.max(n);
                sum += n as f64;
            }
            self.add_run(bin, peak, sum, values.len() as u64);
        }
    }

    /// Adds `count` values of bin `bin` whose largest `|G|^2` is `peak` and whose sum is `sum`.
    #[inline]
    pub fn add_run(&mut self, bin: usize, peak: f32, sum: f64, count: u64) {
        if let Some(p) = self.peak.get_mut(bin) {
            *p = p.max(peak);
            self.sum[bin] += sum;
            self.count[bin] += count;
        }
    }

    /// Adds another partial sum.
    pub fn merge(&mut self, other: &EnvelopeSums) {
        for b in 0..ENVELOPE_BINS {
            self.add_run(b, other.peak[b], other.sum[b], other.count[b]);
        }
    }

    /// The envelope of the rows added.
    pub fn finish(&self) -> Envelope {
        let mut mean = [0.0f32; ENVELOPE_BINS];
        for b in 0..ENVELOPE_BINS {
            if self.count[b] > 0 {
                mean[b] = (self.sum[b] / self.count[b] as f64) as f32;
            }
        }
        Envelope {
            peak: self.peak,
            mean,
        }
    }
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
    /// The spectrum's radial envelope, if recorded.
    pub envelope: Option<Envelope>,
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
    envelope: Option<Envelope>,
}

impl<'a> Spectrum<'a, f32> {
    /// The spectrum with its radial [`Envelope`] recorded (one pass over the data): its
    /// unlit plain and exponentially cued views then leave out the slice points their
    /// tolerance does not need ([`crate::band`]).
    pub fn with_recorded_envelope(self) -> Spectrum<'a, f32> {
        let grid = self.plan.grid();
        let row = grid[0] / 2 + 1;
        let mut sums = EnvelopeSums::default();
        for (r, values) in self.data.chunks_exact(row).enumerate() {
            sums.add_row(grid, r % grid[1], r / grid[1], values);
        }
        self.with_envelope(sums.finish())
    }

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
            envelope: None,
        })
    }

    /// Rebuilds a spectrum from its data and the [`SpectrumMeta`] of the one prepared.
    pub fn from_meta(
        plan: &'a Plan,
        data: &'a [S::Spec],
        meta: SpectrumMeta,
    ) -> Result<Spectrum<'a, S>, Error> {
        let mut s = Spectrum::from_raw(plan, data, meta.background, meta.exponent)?;
        s.profile = meta.profile;
        s.envelope = meta.envelope;
        Ok(s)
    }

    /// The background, exponent and profile, to store beside the data.
    pub fn meta(&self) -> SpectrumMeta {
        SpectrumMeta {
            background: self.background(),
            exponent: self.exponent,
            profile: self.profile,
            envelope: self.envelope,
        }
    }

    /// The same spectrum with the energy profile of its volume (prepare records it; one kept
    /// with stored spectra can be reattached).
    pub fn with_profile(mut self, profile: EnergyProfile) -> Spectrum<'a, S> {
        self.profile = Some(profile);
        self
    }

    /// The same spectrum with its radial envelope (fvr-simd's prepare records it).
    pub fn with_envelope(mut self, envelope: Envelope) -> Spectrum<'a, S> {
        self.envelope = Some(envelope);
        self
    }

    /// The spectrum's radial envelope, when recorded: what lets a view leave out the slice
    /// points its tolerance does not need.
    pub fn envelope(&self) -> Option<&Envelope> {
        self.envelope.as_ref()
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
