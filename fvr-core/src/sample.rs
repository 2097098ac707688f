//! Sample formats: what the pipeline computes in. One generic pipeline (prepare, slice, image)
//! runs on any [`Sample`]: `f32` (the original path, microfft), [`Q31`] and [`Q15`] (integer
//! only, block floating point on the fixed-point FFTs of [`crate::fixed`]).
//!
//! A format fixes three element types and the arithmetic between them:
//!
//! | format | spectrum + prepare scratch | render workspace | image pixel | weights | slice sums |
//! |---|---|---|---|---|---|
//! | `f32` | `Complex32` (8 B) | `Complex32` (8 B) | `f32` | f32 / Complex32 | f32 |
//! | [`Q31`] | [`CQ31`] (8 B) | [`CQ31`] (8 B) | [`Q31`] (`i32`) | `i32` / 2 x `i32` | i64 (line rounded to i32 per level) |
//! | [`Q15`] | [`CQ15`] (4 B) | [`CQ31`] (8 B) | [`Q15`] (`i16`) | `i16` / 2 x `i16` | i32 line, i64 plane and point |
//!
//! # Q formats at every stage boundary (fixed formats)
//!
//! Every fixed-point quantity is an integer code `c` with a block exponent `e`, standing for the
//! value `c * 2^e`; the exponent belongs to the block (spectrum, slice, image), not the element.
//!
//! 1. **Volume in** ([`Voxel`]): `f32`, `u8`, `i8`, `u16`, `i16` or `i32` samples. The background
//!    `c` is split off first (exactly, in integers, for integer volumes: `c` is kept to 1/256),
//!    then the centred volume is normalised to full scale: its largest `|v - c|` is shifted to
//!    `[2^30, 2^31)` and the shift becomes the input exponent, so a faint volume keeps every bit.
//! 2. **Deapodization**: each axis's factors `1/phi_hat` as a mantissa in the format's Q
//!    (`[2^(B-1), 2^B)`, B = 31 or 15) with its own exponent. Each x row of
//!    `(v - c) * f_x * f_y * f_z` is formed in `i64` and normalised to the row's own full scale
//!    (per-row exponent) before its FFT.
//! 3. **Prepare FFTs**: r2c along x, c2c along y and z with the block-floating-point transforms
//!    of [`crate::fixed`]; each line keeps its exponent, lines are aligned (rounding right
//!    shifts) to the largest exponent only where they meet (the next axis's gather), and the
//!    centring phases are applied with one bit of headroom taken only when a line needs it.
//! 4. **Spectrum**: the Hermitian half in [`CQ31`] / [`CQ15`] with one block exponent
//!    ([`crate::Spectrum::exponent`]); its largest component code ([`crate::Spectrum::peak`]) is
//!    recorded for the slice stage's bound. Q31 aligns every line to that exponent; Q15 keeps
//!    each (jy, jx) line at its own full scale, a byte per line recording how far below the
//!    exponent it sits ([`crate::Spectrum::line_shift`]), so a weak line keeps its 16 bits. A
//!    Q15 spectrum takes half the bytes of an f32 one plus a byte per line (0.4% at 32^3).
//! 5. **Weights** ([`crate::kernel::fixed`]): per-axis, per-view tables in Q format made at view
//!    setup from the plan's f32 polynomial tables; evaluated per point by an integer Horner
//!    scheme (Q1.31 offsets) and scaled so that the sum of `|w|` over the taps is at most 2^30
//!    (Q31) or 2^14 (Q15), a bound that makes every accumulation overflow-free.
//! 6. **Slice accumulator**: Q31: `i32 x i32` products summed in `i64` per x line, rounded to
//!    `i32` before each of the y and z levels (again `i32 x i32 -> i64`); Q15: `i16 x i16`
//!    products summed in `i32` per z line (one spectrum line, one exponent; no overflow by the
//!    weight bound), that sum shifted to the spectrum's exponent (rounded), `i32 x i16 -> i64`
//!    for x and y. The point value is stored in the `CQ31` workspace with one slice exponent
//!    chosen from the a-priori bound `peak * L1_x * L1_y * L1_z` (saturation is a safety net
//!    that bound makes unreachable).
//! 7. **Image**: column IFFTs and per-row C2R in Q31 with exponents per column and per row,
//!    aligned at the end; out as [`Q31`] or [`Q15`] codes with one image exponent. The box term
//!    of the background is added in integer arithmetic (chords in Q32.32, an integer
//!    `exp` for the exponential cue), saturating.
//!
//! Positions on the padded grid are formed per slice point in Q32.32 (`i64`) from per-view
//! step vectors, so the tap index and the fractional offset (Q0.32) are integer operations;
//! the only floating point in a fixed-point render is per view (camera, tables), never per
//! sample.

use crate::error::Error;
use crate::fft::UnsupportedLength;
use crate::fixed::{self, Direction, CQ15, CQ31, Q15, Q31};
use num_complex::Complex32;

/// The sample type of a pipeline, for run-time selection (`--precision`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Precision {
    /// `f32` floating point (microfft).
    F32,
    /// Q1.31 fixed point (`i32`), block floating point.
    Q31,
    /// Q1.15 fixed point (`i16`), block floating point.
    Q15,
}

impl Precision {
    /// Every precision, f32 first.
    pub const ALL: [Precision; 3] = [Precision::F32, Precision::Q31, Precision::Q15];

    /// The name the command line uses: `f32`, `q31`, `q15`.
    pub const fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::Q31 => "q31",
            Precision::Q15 => "q15",
        }
    }

    /// Parses `f32`, `q31` or `q15` (any case).
    pub fn parse(text: &str) -> Option<Precision> {
        Precision::ALL
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(text.trim()))
    }

    /// Whether the format is fixed point (integer only per sample).
    pub const fn is_fixed(self) -> bool {
        !matches!(self, Precision::F32)
    }

    /// Whether the format's stored spectrum keeps an exponent per (jy, jx) line (a byte of line
    /// shift each, see [`crate::spectrum`]): Q15 only. Q31's 32 bits relative to the largest
    /// element lose nothing measurable when the lines are aligned to one exponent (Q31 equals
    /// f32 on every accuracy test); Q15's 16 bits do, on strongly cued views of hard volumes.
    pub const fn line_shifts(self) -> bool {
        matches!(self, Precision::Q15)
    }

    /// Bytes of one spectrum (and prepare scratch) element.
    pub const fn spectrum_element_bytes(self) -> usize {
        match self {
            Precision::F32 => core::mem::size_of::<Complex32>(),
            Precision::Q31 => core::mem::size_of::<CQ31>(),
            Precision::Q15 => core::mem::size_of::<CQ15>(),
        }
    }

    /// Bytes of one render workspace element.
    pub const fn workspace_element_bytes(self) -> usize {
        match self {
            Precision::F32 => core::mem::size_of::<Complex32>(),
            Precision::Q31 | Precision::Q15 => core::mem::size_of::<CQ31>(),
        }
    }

    /// Bytes of one image pixel.
    pub const fn pixel_bytes(self) -> usize {
        match self {
            Precision::F32 => core::mem::size_of::<f32>(),
            Precision::Q31 => core::mem::size_of::<Q31>(),
            Precision::Q15 => core::mem::size_of::<Q15>(),
        }
    }
}

impl core::str::FromStr for Precision {
    type Err = Error;
    fn from_str(s: &str) -> Result<Precision, Error> {
        Precision::parse(s).ok_or(Error::Unsupported {
            what: "precision (expected f32, q31 or q15)",
        })
    }
}

impl core::fmt::Display for Precision {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for super::Q31 {}
    impl Sealed for super::Q15 {}
    impl Sealed for u8 {}
    impl Sealed for i8 {}
    impl Sealed for u16 {}
    impl Sealed for i16 {}
    impl Sealed for i32 {}
}

/// The exponent of a block known to be all zero: below every real exponent, so it never wins a
/// maximum, and any alignment to it shifts to zero.
pub(crate) const ZERO_EXP: i32 = -(1 << 14);

/// The background and input normalisation of one prepare call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Centre {
    /// The background c as f32 (what [`crate::Spectrum::background`] reports).
    pub value: f32,
    /// c exactly, as `mantissa * 2^exponent` (integer volumes: 1/256 units).
    pub mantissa: i64,
    /// See `mantissa`.
    pub exponent: i32,
}

impl Centre {
    /// The exact decomposition of an f32 background (integer bit operations only).
    pub fn of_f32(c: f32) -> Centre {
        let (mantissa, exponent) = f32_parts(c);
        Centre {
            value: c,
            mantissa,
            exponent,
        }
    }

    /// A background of `fix / 256` volume units.
    pub(crate) fn of_fixed(fix: i64) -> Centre {
        Centre {
            value: fix as f32 / 256.0,
            mantissa: fix,
            exponent: -(VOXEL_FRAC as i32),
        }
    }
}

/// `(m, e)` with `x = m * 2^e` exactly, for a finite f32 (0 for others).
pub(crate) fn f32_parts(x: f32) -> (i64, i32) {
    let bits = x.to_bits();
    let sign = if bits >> 31 == 1 { -1i64 } else { 1 };
    let exp = ((bits >> 23) & 0xFF) as i32;
    let frac = (bits & 0x7F_FFFF) as i64;
    match exp {
        0 => (sign * frac, -149),
        255 => (0, 0),
        e => (sign * (frac | 0x80_0000), e - 150),
    }
}

/// Fractional bits integer volumes are centred with (`(v << 8) - round(256 c)`).
pub(crate) const VOXEL_FRAC: u32 = 8;

/// How centred samples become the normalised codes `n` (|n| < 2^31) of the fixed-point path:
/// `n = centred * 2^-shift` (rounded), with `v - c = n * 2^exp`.
#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputScale {
    pub(crate) centre: Centre,
    /// Integer volumes: c in 1/256 units.
    pub(crate) c_fix: i64,
    /// Right shift (negative: left) from the centred value to the code.
    pub(crate) shift: i32,
    /// Exponent of the codes in volume units.
    pub(crate) exp: i32,
    /// The largest deapodization exponent along x (rows are aligned to it).
    pub(crate) kx_max: i32,
}

impl InputScale {
    /// The normalised code of one sample.
    #[inline]
    pub fn code<V: Voxel>(&self, v: V) -> i64 {
        if V::INTEGER {
            shift_round(
                (v.to_i64() << VOXEL_FRAC) - self.c_fix,
                self.shift.max(0) as u32,
            ) << (-self.shift).max(0)
        } else {
            // The boundary conversion of float input: v - c in f32 as the f32 path forms it,
            // scaled by a power of two (exact) and rounded.
            let x = v.to_f32() - self.centre.value;
            round_f32(ldexp(x, -self.shift))
        }
    }
}

/// A volume sample type: `f32`, or integers of up to 32 bits.
pub trait Voxel: sealed::Sealed + Copy + Send + Sync + 'static {
    /// Integer samples are centred and normalised exactly, without floating point.
    const INTEGER: bool;
    /// The value as f32 (exact for 8- and 16-bit integers).
    fn to_f32(self) -> f32;
    /// The value as i64 (integers; 0 for f32).
    fn to_i64(self) -> i64;
    /// NaN and infinities are refused.
    fn is_finite(self) -> bool;
    /// An order-preserving i32 key (for the border median).
    fn key(self) -> i32;
    /// The sample of a key.
    fn from_key(k: i32) -> Self;
}

impl Voxel for f32 {
    const INTEGER: bool = false;
    fn to_f32(self) -> f32 {
        self
    }
    fn to_i64(self) -> i64 {
        0
    }
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
    fn key(self) -> i32 {
        let b = self.to_bits() as i32;
        if b < 0 {
            b ^ 0x7FFF_FFFF
        } else {
            b
        }
    }
    fn from_key(k: i32) -> f32 {
        let b = if k < 0 { k ^ 0x7FFF_FFFF } else { k };
        f32::from_bits(b as u32)
    }
}

macro_rules! integer_voxel {
    ($($t:ty),*) => {$(
        impl Voxel for $t {
            const INTEGER: bool = true;
            fn to_f32(self) -> f32 {
                self as f32
            }
            fn to_i64(self) -> i64 {
                self as i64
            }
            fn is_finite(self) -> bool {
                true
            }
            fn key(self) -> i32 {
                self as i32
            }
            fn from_key(k: i32) -> $t {
                k as $t
            }
        }
    )*};
}
integer_voxel!(u8, i8, u16, i16, i32);

/// `round(v / 2^s)`, ties up; 0 for shifts of 63 and more.
#[inline(always)]
pub(crate) fn shift_round(v: i64, s: u32) -> i64 {
    if s == 0 {
        v
    } else if s >= 63 {
        0
    } else {
        (v >> s) + ((v >> (s - 1)) & 1)
    }
}

/// `v * 2^s` for any s: a rounding right shift for s < 0, a saturating left shift otherwise.
#[inline(always)]
pub(crate) fn scale_i64(v: i64, s: i32) -> i64 {
    if s <= 0 {
        shift_round(v, s.unsigned_abs())
    } else if s >= 63 {
        if v == 0 {
            0
        } else if v > 0 {
            i64::MAX
        } else {
            i64::MIN
        }
    } else {
        v.checked_shl(s as u32)
            .filter(|r| r >> s == v)
            .unwrap_or(if v > 0 { i64::MAX } else { i64::MIN })
    }
}

/// Number of significant bits of `|v|` (0 for 0).
#[inline(always)]
pub(crate) fn bit_len(v: u64) -> i32 {
    64 - v.leading_zeros() as i32
}

/// `x * 2^e` in f32 (exact for normal results).
pub(crate) fn ldexp(x: f32, e: i32) -> f32 {
    let mut x = x;
    let mut e = e;
    while e > 100 {
        x *= f32::from_bits((127 + 100) << 23);
        e -= 100;
    }
    while e < -100 {
        x *= f32::from_bits((127 - 100) << 23);
        e += 100;
    }
    x * f32::from_bits(((e + 127) as u32) << 23)
}

/// Round to nearest i64 (f32 input boundary; |x| < 2^62 expected, saturated otherwise).
pub(crate) fn round_f32(x: f32) -> i64 {
    if x.is_nan() {
        return 0;
    }
    let t = x as i64;
    let frac = x - t as f32;
    if frac >= 0.5 {
        t.saturating_add(1)
    } else if frac <= -0.5 {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// The fixed-point complex element types ([`CQ31`], [`CQ15`]) as the pipeline uses them.
pub(crate) trait Fx: Copy + Default + PartialEq + core::fmt::Debug {
    /// Fractional bits: 31 or 15.
    const BITS: u32;
    /// Largest code.
    const MAX: i64 = (1i64 << Self::BITS) - 1;
    fn make(re: i64, im: i64) -> Self;
    fn re(self) -> i64;
    fn im(self) -> i64;
    fn fft(buf: &mut [Self], dir: Direction) -> Result<i32, fixed::FftError>;
    fn rfft_packed(buf: &mut [Self]) -> Result<i32, fixed::FftError>;

    /// Saturating constructor.
    #[inline(always)]
    fn sat(re: i64, im: i64) -> Self {
        Self::make(
            re.clamp(-Self::MAX - 1, Self::MAX),
            im.clamp(-Self::MAX - 1, Self::MAX),
        )
    }
    #[inline(always)]
    fn absmax(self) -> u64 {
        self.re().unsigned_abs().max(self.im().unsigned_abs())
    }
    /// Both parts times `2^-s`, rounded.
    #[inline(always)]
    fn shr(self, s: u32) -> Self {
        Self::make(shift_round(self.re(), s), shift_round(self.im(), s))
    }
    /// `self * p / 2^BITS` (p a unit phase in the same format), rounded and saturated.
    #[inline(always)]
    fn rotate(self, p: Self) -> Self {
        let (a, b, c, d) = (self.re(), self.im(), p.re(), p.im());
        let re = shift_round(a * c - b * d, Self::BITS);
        let im = shift_round(a * d + b * c, Self::BITS);
        Self::sat(re, im)
    }
}

impl Fx for CQ31 {
    const BITS: u32 = 31;
    #[inline(always)]
    fn make(re: i64, im: i64) -> Self {
        CQ31::new(re as i32, im as i32)
    }
    #[inline(always)]
    fn re(self) -> i64 {
        self.re as i64
    }
    #[inline(always)]
    fn im(self) -> i64 {
        self.im as i64
    }
    fn fft(buf: &mut [Self], dir: Direction) -> Result<i32, fixed::FftError> {
        fixed::fft_q31(buf, dir)
    }
    fn rfft_packed(buf: &mut [Self]) -> Result<i32, fixed::FftError> {
        fixed::rfft_packed_q31(buf)
    }
}

impl Fx for CQ15 {
    const BITS: u32 = 15;
    #[inline(always)]
    fn make(re: i64, im: i64) -> Self {
        CQ15::new(re as i16, im as i16)
    }
    #[inline(always)]
    fn re(self) -> i64 {
        self.re as i64
    }
    #[inline(always)]
    fn im(self) -> i64 {
        self.im as i64
    }
    fn fft(buf: &mut [Self], dir: Direction) -> Result<i32, fixed::FftError> {
        fixed::fft_q15(buf, dir)
    }
    fn rfft_packed(buf: &mut [Self]) -> Result<i32, fixed::FftError> {
        fixed::rfft_packed_q15(buf)
    }
}

/// A unit phasor `exp(2 pi i turns / 2^32)` in a fixed format (from the Q31 table, integer
/// only).
#[inline]
pub(crate) fn phasor<F: Fx>(turns: u32) -> F {
    let (c, s) = fixed::cis_q31(turns);
    let sh = 31 - F::BITS;
    F::sat(shift_round(c as i64, sh), shift_round(s as i64, sh))
}

/// The turn fraction `f (n - 1) / (2 m)` in Q0.32 (m a power of two <= 4096).
#[inline]
pub(crate) fn centring_turns(f: i64, n: usize, m: usize) -> u32 {
    let num = f * (n as i64 - 1);
    let den = 2 * m as i64;
    let r = num.rem_euclid(den) as u64;
    ((r << 32) / den as u64) as u32
}

/// The operations of a sample format, as the generic stages use them. Implemented for `f32`,
/// [`Q31`] and [`Q15`] only (sealed). The methods are building blocks of the pipeline, public so
/// that the element types stay nameable; they are not needed to use it.
pub trait Sample: sealed::Sealed + Copy + Default + core::fmt::Debug + PartialEq + 'static {
    /// Spectrum and prepare-scratch element.
    type Spec: Copy + Default + core::fmt::Debug + PartialEq + Send + Sync + 'static;
    /// Render workspace element (slice and image passes).
    type Work: Copy + Default + core::fmt::Debug + PartialEq + Send + Sync + 'static;
    /// Image pixel.
    type Pixel: Copy + Default + core::fmt::Debug + PartialEq + Send + Sync + 'static;
    /// The run-time tag.
    const PRECISION: Precision;
    /// Zero of each element type (for static buffers).
    const SPEC_ZERO: Self::Spec;
    /// See [`Sample::SPEC_ZERO`].
    const WORK_ZERO: Self::Work;
    /// See [`Sample::SPEC_ZERO`].
    const PIXEL_ZERO: Self::Pixel;
    /// Lines carry block exponents (fixed point); every exponent is 0 in f32.
    const BLOCK_FLOAT: bool;
    /// Bits a pixel code drops relative to the Q31 work codes (16 for Q15).
    const PIXEL_SHIFT: i32;
    /// The stored spectrum keeps an exponent per (jy, jx) line ([`Precision::line_shifts`]): a
    /// table of line shifts follows the codes.
    const LINE_SHIFTS: bool = Self::PRECISION.line_shifts();

    /// Deapodization factor as stored in the prepare scratch.
    fn deapod_entry(factor: f64) -> Self::Spec;
    /// The exponent of a deapodization entry (0 in f32).
    fn deapod_exp(entry: Self::Spec) -> i32;
    /// `exp(2 pi i f (n-1)/(2m))`, the centring phase of frequency index f.
    fn centring_phase(f: i64, n: usize, m: usize) -> Self::Spec;
    /// Fills the r2c twiddles of length m (f32 only; fixed formats use the const table).
    fn twiddles(m: usize, out: &mut [Self::Spec]);
    /// Whether the r2c pass needs [`Sample::twiddles`] in scratch.
    const TWIDDLES: bool;
    /// Packs one x row `(v - c) * f_x * f_y * f_z` (zero padded) into `packed` as
    /// `x[2m] + i x[2m+1]`; returns the row's exponent, [`ZERO_EXP`] for an all-zero row.
    #[doc(hidden)]
    fn pack_row<V: Voxel>(
        src: &[V],
        scale: &InputScale,
        dx: &[Self::Spec],
        dy: Self::Spec,
        dz: Self::Spec,
        packed: &mut [Self::Spec],
    ) -> i32;
    /// R2c of the row packed in `line` into `out` (`M/2 + 1` bins); returns the exponent added.
    fn rfft(
        line: &mut [Self::Spec],
        twiddle: &[Self::Spec],
        out: &mut [Self::Spec],
    ) -> Result<i32, UnsupportedLength>;
    /// In-place forward complex FFT; returns the exponent added.
    fn fft(buf: &mut [Self::Spec]) -> Result<i32, UnsupportedLength>;
    /// Multiplies by unit phases element-wise; returns the exponent added (a headroom bit).
    fn rotate(buf: &mut [Self::Spec], phase: &[Self::Spec]) -> i32;
    /// Shifts a line left to full scale (exact); returns the bits shifted (0 in f32). Keeps
    /// the largest line of a block at full scale, so the lines aligned to it keep their bits.
    fn normalise(buf: &mut [Self::Spec]) -> i32;
    /// Rounding right shift by `s` bits (identity in f32).
    fn shr(v: Self::Spec, s: u32) -> Self::Spec;
    /// Stores exponent `i` of a table of line exponents packed in scratch elements (as `i16`:
    /// four per `CQ31`, two per `CQ15`; unused in f32).
    fn put_exp(table: &mut [Self::Spec], i: usize, e: i32);
    /// See [`Sample::put_exp`].
    fn get_exp(table: &[Self::Spec], i: usize) -> i32;
    /// Stores shift `i` of a table of line shifts packed in spectrum elements (one byte each:
    /// four per `CQ15`, eight per `CQ31`; unused in f32).
    fn put_shift(table: &mut [Self::Spec], i: usize, s: u8);
    /// See [`Sample::put_shift`].
    fn get_shift(table: &[Self::Spec], i: usize) -> u32;
    /// The largest component code (0 in f32).
    fn peak(data: &[Self::Spec]) -> u64;
    /// Whether every element is finite (fixed-point codes always are).
    fn finite(data: &[Self::Spec]) -> bool;
    /// The border median of `volume` (keys kept in `store`); `None` when `store` is too short.
    #[doc(hidden)]
    fn border_median<V: Voxel>(
        volume: &[V],
        dims: [usize; 3],
        store: &mut [Self::Spec],
    ) -> Option<Centre>;

    /// A pixel as f32, given the image exponent.
    fn pixel_to_f32(p: Self::Pixel, exponent: i32) -> f32;
}

impl Sample for f32 {
    type Spec = Complex32;
    type Work = Complex32;
    type Pixel = f32;
    const PRECISION: Precision = Precision::F32;
    const SPEC_ZERO: Complex32 = Complex32::new(0.0, 0.0);
    const WORK_ZERO: Complex32 = Complex32::new(0.0, 0.0);
    const PIXEL_ZERO: f32 = 0.0;
    const BLOCK_FLOAT: bool = false;
    const PIXEL_SHIFT: i32 = 0;
    const TWIDDLES: bool = true;

    fn deapod_entry(factor: f64) -> Complex32 {
        Complex32::new(factor as f32, 0.0)
    }
    fn deapod_exp(_: Complex32) -> i32 {
        0
    }
    fn centring_phase(f: i64, n: usize, m: usize) -> Complex32 {
        let c = (n as f64 - 1.0) * 0.5;
        let (s, co) = libm::sincos(2.0 * core::f64::consts::PI * f as f64 * c / m as f64);
        Complex32::new(co as f32, s as f32)
    }
    fn twiddles(m: usize, out: &mut [Complex32]) {
        crate::fft::twiddles(m, out)
    }
    #[inline]
    fn pack_row<V: Voxel>(
        src: &[V],
        scale: &InputScale,
        dx: &[Complex32],
        dy: Complex32,
        dz: Complex32,
        packed: &mut [Complex32],
    ) -> i32 {
        let c = scale.centre.value;
        let s = dy.re * dz.re;
        let nx = src.len();
        let sample = |i: usize| {
            if i < nx {
                (src[i].to_f32() - c) * dx[i].re * s
            } else {
                0.0
            }
        };
        for (m, p) in packed.iter_mut().enumerate() {
            *p = Complex32::new(sample(2 * m), sample(2 * m + 1));
        }
        0
    }
    fn rfft(
        line: &mut [Complex32],
        twiddle: &[Complex32],
        out: &mut [Complex32],
    ) -> Result<i32, UnsupportedLength> {
        let h = out.len().saturating_sub(1);
        let packed = line.get_mut(..h).ok_or(UnsupportedLength(2 * h))?;
        crate::fft::real_forward(packed, twiddle, out)?;
        Ok(0)
    }
    fn fft(buf: &mut [Complex32]) -> Result<i32, UnsupportedLength> {
        crate::fft::forward(buf)?;
        Ok(0)
    }
    #[inline]
    fn rotate(buf: &mut [Complex32], phase: &[Complex32]) -> i32 {
        for (v, p) in buf.iter_mut().zip(phase) {
            *v *= *p;
        }
        0
    }
    fn normalise(_: &mut [Complex32]) -> i32 {
        0
    }
    #[inline(always)]
    fn shr(v: Complex32, _: u32) -> Complex32 {
        v
    }
    fn put_exp(_: &mut [Complex32], _: usize, _: i32) {}
    fn get_exp(_: &[Complex32], _: usize) -> i32 {
        0
    }
    fn put_shift(_: &mut [Complex32], _: usize, _: u8) {}
    fn get_shift(_: &[Complex32], _: usize) -> u32 {
        0
    }
    fn finite(data: &[Complex32]) -> bool {
        data.iter().all(|z| z.re.is_finite() && z.im.is_finite())
    }
    fn peak(_: &[Complex32]) -> u64 {
        0
    }
    fn border_median<V: Voxel>(
        volume: &[V],
        dims: [usize; 3],
        store: &mut [Complex32],
    ) -> Option<Centre> {
        let mut keys = F32Keys(store);
        let (lo, hi) = median_keys(volume, dims, &mut keys, |v: V| v.to_f32())?;
        Some(Centre::of_f32(if lo == hi { lo } else { 0.5 * (lo + hi) }))
    }
    fn pixel_to_f32(p: f32, _: i32) -> f32 {
        p
    }
}

macro_rules! fixed_sample {
    ($t:ty, $spec:ty, $pixel:expr, $prec:expr, $pshift:expr) => {
        impl Sample for $t {
            type Spec = $spec;
            type Work = CQ31;
            type Pixel = $t;
            const PRECISION: Precision = $prec;
            const SPEC_ZERO: $spec = <$spec>::ZERO;
            const WORK_ZERO: CQ31 = CQ31::ZERO;
            const PIXEL_ZERO: $t = $pixel;
            const BLOCK_FLOAT: bool = true;
            const PIXEL_SHIFT: i32 = $pshift;
            const TWIDDLES: bool = false;

            fn deapod_entry(factor: f64) -> $spec {
                fx_deapod_entry::<$spec>(factor)
            }
            fn deapod_exp(entry: $spec) -> i32 {
                entry.im() as i32
            }
            fn centring_phase(f: i64, n: usize, m: usize) -> $spec {
                phasor::<$spec>(centring_turns(f, n, m))
            }
            fn twiddles(_: usize, _: &mut [$spec]) {}
            #[inline]
            fn pack_row<V: Voxel>(
                src: &[V],
                scale: &InputScale,
                dx: &[$spec],
                dy: $spec,
                dz: $spec,
                packed: &mut [$spec],
            ) -> i32 {
                fx_pack_row(src, scale, dx, dy, dz, packed)
            }
            fn rfft(
                line: &mut [$spec],
                _: &[$spec],
                out: &mut [$spec],
            ) -> Result<i32, UnsupportedLength> {
                let n = out.len();
                let len = 2 * n.saturating_sub(1);
                let buf = line.get_mut(..n).ok_or(UnsupportedLength(len))?;
                let e = <$spec as Fx>::rfft_packed(buf).map_err(|_| UnsupportedLength(len))?;
                out.copy_from_slice(buf);
                Ok(e)
            }
            fn fft(buf: &mut [$spec]) -> Result<i32, UnsupportedLength> {
                if buf.len() == 1 {
                    return Ok(0);
                }
                let n = buf.len();
                <$spec as Fx>::fft(buf, Direction::Forward).map_err(|_| UnsupportedLength(n))
            }
            fn rotate(buf: &mut [$spec], phase: &[$spec]) -> i32 {
                fx_rotate(buf, phase)
            }
            fn normalise(buf: &mut [$spec]) -> i32 {
                fx_normalise(buf)
            }
            #[inline(always)]
            fn shr(v: $spec, s: u32) -> $spec {
                Fx::shr(v, s)
            }
            fn put_exp(table: &mut [$spec], i: usize, e: i32) {
                fx_put_exp(table, i, e)
            }
            fn get_exp(table: &[$spec], i: usize) -> i32 {
                fx_get_exp(table, i)
            }
            fn put_shift(table: &mut [$spec], i: usize, s: u8) {
                fx_put_shift(table, i, s)
            }
            #[inline(always)]
            fn get_shift(table: &[$spec], i: usize) -> u32 {
                fx_get_shift(table, i)
            }
            fn finite(_: &[$spec]) -> bool {
                true
            }
            fn peak(data: &[$spec]) -> u64 {
                data.iter().fold(0, |m, v| m.max(v.absmax()))
            }
            fn border_median<V: Voxel>(
                volume: &[V],
                dims: [usize; 3],
                store: &mut [$spec],
            ) -> Option<Centre> {
                fx_border_median(volume, dims, store)
            }
            fn pixel_to_f32(p: $t, exponent: i32) -> f32 {
                p.to_f32_exp(exponent.saturating_add(<$t>::FRAC_BITS as i32))
            }
        }
    };
}

fixed_sample!(Q31, CQ31, Q31(0), Precision::Q31, 0);
fixed_sample!(Q15, CQ15, Q15(0), Precision::Q15, 16);

/// A deapodization factor as (mantissa in `[2^(B-1), 2^B)`, exponent): `f = m 2^e`.
fn fx_deapod_entry<F: Fx>(factor: f64) -> F {
    if !(factor.is_finite() && factor > 0.0) {
        return F::make(0, 0);
    }
    let (mant, e) = libm::frexp(factor);
    let mut m = libm::round(mant * (1u64 << F::BITS) as f64) as i64;
    let mut e = e - F::BITS as i32;
    if m > F::MAX {
        m >>= 1;
        e += 1;
    }
    F::make(m, e as i64)
}

/// The fixed-point x row: `p_i = n_i m_x(i) m_yz` in i64, aligned to the largest x exponent,
/// normalised to the row's full scale.
fn fx_pack_row<V: Voxel, F: Fx>(
    src: &[V],
    scale: &InputScale,
    dx: &[F],
    dy: F,
    dz: F,
    packed: &mut [F],
) -> i32 {
    let b = F::BITS;
    // m_yz = m_y m_z / 2^B, in [2^(B-2), 2^B).
    let myz = shift_round(dy.re() * dz.re(), b);
    let kyz = dy.im() as i32 + dz.im() as i32 + b as i32;
    let kx = scale.kx_max;
    let value = |i: usize| -> i64 {
        let t = shift_round(scale.code(src[i]) * dx[i].re(), b);
        shift_round(t * myz, (kx - dx[i].im() as i32).max(0) as u32)
    };
    let nx = src.len();
    let mut max = 0u64;
    for i in 0..nx {
        max = max.max(value(i).unsigned_abs());
    }
    if max == 0 {
        packed.fill(F::make(0, 0));
        return ZERO_EXP;
    }
    // Codes below 2^B: shift = bit_len(max) - B (negative: left).
    let s = bit_len(max) - b as i32;
    let code = |i: usize| -> i64 {
        if i < nx {
            scale_i64(value(i), -s).clamp(-F::MAX, F::MAX)
        } else {
            0
        }
    };
    for (m, p) in packed.iter_mut().enumerate() {
        *p = F::make(code(2 * m), code(2 * m + 1));
    }
    scale.exp + kx + kyz + b as i32 + s
}

/// Exponents per element of a packed exponent table: `i16`s, four per CQ31, two per CQ15.
pub(crate) const fn exps_per_element(precision: Precision) -> usize {
    match precision {
        Precision::F32 => 1,
        Precision::Q31 => 4,
        Precision::Q15 => 2,
    }
}

fn fx_put_exp<F: Fx>(table: &mut [F], i: usize, e: i32) {
    let e = e.clamp(i16::MIN as i32, i16::MAX as i32) as i64 & 0xFFFF;
    if F::BITS == 31 {
        let (k, j) = (i / 4, i % 4);
        let v = table[k];
        let part = if j < 2 { v.re() } else { v.im() } as u32 as i64;
        let sh = 16 * (j % 2);
        let part = (part & !(0xFFFF << sh)) | (e << sh);
        let part = part as u32 as i32 as i64;
        table[k] = if j < 2 {
            F::make(part, v.im())
        } else {
            F::make(v.re(), part)
        };
    } else {
        let (k, j) = (i / 2, i % 2);
        let v = table[k];
        let e = e as u16 as i16 as i64;
        table[k] = if j == 0 {
            F::make(e, v.im())
        } else {
            F::make(v.re(), e)
        };
    }
}

fn fx_get_exp<F: Fx>(table: &[F], i: usize) -> i32 {
    if F::BITS == 31 {
        let (k, j) = (i / 4, i % 4);
        let v = table[k];
        let part = if j < 2 { v.re() } else { v.im() } as u32;
        (part >> (16 * (j % 2))) as u16 as i16 as i32
    } else {
        let v = table[i / 2];
        (if i.is_multiple_of(2) { v.re() } else { v.im() }) as i32
    }
}

/// Bytes of a fixed-point element (`CQ15`: 4, `CQ31`: 8): the line shifts packed per element.
const fn bytes_per_element<F: Fx>() -> usize {
    (F::BITS as usize + 1) / 4
}

/// The element's two codes as one bit pattern (the real part in the low half).
#[inline(always)]
fn fx_bits<F: Fx>(v: F) -> u64 {
    let half = F::BITS + 1;
    let mask = u64::MAX >> (64 - half);
    (v.re() as u64 & mask) | ((v.im() as u64 & mask) << half)
}

fn fx_put_shift<F: Fx>(table: &mut [F], i: usize, s: u8) {
    let per = bytes_per_element::<F>();
    let half = F::BITS + 1;
    let at = 8 * (i % per) as u32;
    let bits = (fx_bits(table[i / per]) & !(0xFF << at)) | ((s as u64) << at);
    // Sign-extend each half back to its code.
    let part = |b: u64| ((b << (64 - half)) as i64) >> (64 - half);
    table[i / per] = F::make(part(bits), part(bits >> half));
}

#[inline(always)]
fn fx_get_shift<F: Fx>(table: &[F], i: usize) -> u32 {
    let per = bytes_per_element::<F>();
    ((fx_bits(table[i / per]) >> (8 * (i % per))) & 0xFF) as u32
}

/// Shifts `buf` left until its largest component is in `[2^(B-1), 2^B)`; returns the shift.
pub(crate) fn fx_normalise<F: Fx>(buf: &mut [F]) -> i32 {
    let max = buf.iter().fold(0u64, |m, v| m.max(v.absmax()));
    if max == 0 {
        return 0;
    }
    let k = F::BITS as i32 - bit_len(max);
    if k > 0 {
        for v in buf.iter_mut() {
            *v = F::make(v.re() << k, v.im() << k);
        }
    }
    k.max(0)
}

/// Rotation by unit phases with a headroom bit taken when the block could exceed full scale.
fn fx_rotate<F: Fx>(buf: &mut [F], phase: &[F]) -> i32 {
    let max = buf.iter().fold(0u64, |m, v| m.max(v.absmax()));
    // |Re (z p)| <= |z| <= sqrt 2 * max; 181/128 > sqrt 2, plus a rounding LSB.
    let extra = if (max * 181).div_ceil(128) + 1 > F::MAX as u64 {
        1
    } else {
        0
    };
    for (v, p) in buf.iter_mut().zip(phase) {
        let z = if extra == 1 { Fx::shr(*v, 1) } else { *v };
        *v = z.rotate(*p);
    }
    extra
}

// ---------------------------------------------------------------------------
// Border median (shared by every format)
// ---------------------------------------------------------------------------

/// Keys kept in a scratch slice.
pub(crate) trait Keys {
    type K: Copy + PartialOrd;
    fn capacity(&self) -> usize;
    fn get(&self, i: usize) -> Self::K;
    fn set(&mut self, i: usize, k: Self::K);
    fn swap(&mut self, i: usize, j: usize) {
        let (a, b) = (self.get(i), self.get(j));
        self.set(i, b);
        self.set(j, a);
    }
}

/// f32 keys, two per `Complex32`.
pub(crate) struct F32Keys<'a>(pub &'a mut [Complex32]);

impl Keys for F32Keys<'_> {
    type K = f32;
    fn capacity(&self) -> usize {
        self.0.len() * 2
    }
    fn get(&self, i: usize) -> f32 {
        let c = self.0[i / 2];
        if i.is_multiple_of(2) {
            c.re
        } else {
            c.im
        }
    }
    fn set(&mut self, i: usize, v: f32) {
        let c = &mut self.0[i / 2];
        if i.is_multiple_of(2) {
            c.re = v;
        } else {
            c.im = v;
        }
    }
}

/// i32 keys in a fixed-point slice: two per CQ31, one per CQ15 (high and low halves).
struct FxKeys<'a, F: Fx>(&'a mut [F]);

impl<F: Fx> Keys for FxKeys<'_, F> {
    type K = i32;
    fn capacity(&self) -> usize {
        if F::BITS == 31 {
            self.0.len() * 2
        } else {
            self.0.len()
        }
    }
    fn get(&self, i: usize) -> i32 {
        if F::BITS == 31 {
            let c = self.0[i / 2];
            (if i.is_multiple_of(2) { c.re() } else { c.im() }) as i32
        } else {
            let c = self.0[i];
            ((c.re() << 16) | (c.im() & 0xFFFF)) as i32
        }
    }
    fn set(&mut self, i: usize, v: i32) {
        if F::BITS == 31 {
            let c = self.0[i / 2];
            self.0[i / 2] = if i.is_multiple_of(2) {
                F::make(v as i64, c.im())
            } else {
                F::make(c.re(), v as i64)
            };
        } else {
            self.0[i] = F::make((v >> 16) as i64, (v as i16) as i64);
        }
    }
}

fn fx_border_median<V: Voxel, F: Fx>(
    volume: &[V],
    dims: [usize; 3],
    store: &mut [F],
) -> Option<Centre> {
    let mut keys = FxKeys(store);
    let (lo, hi) = median_keys(volume, dims, &mut keys, |v: V| v.key())?;
    if V::INTEGER {
        // (lo + hi) / 2 in 1/256 units.
        Some(Centre::of_fixed(
            (lo as i64 + hi as i64) << (VOXEL_FRAC - 1),
        ))
    } else {
        let (a, b) = (V::from_key(lo).to_f32(), V::from_key(hi).to_f32());
        Some(Centre::of_f32(if lo == hi { a } else { 0.5 * (a + b) }))
    }
}

/// The lower and upper middle of the border voxels (any index at 0 or n-1), kept in `keys`.
pub(crate) fn median_keys<V: Voxel, S: Keys>(
    volume: &[V],
    dims: [usize; 3],
    keys: &mut S,
    key: impl Fn(V) -> S::K,
) -> Option<(S::K, S::K)> {
    let [nx, ny, nz] = dims;
    let mut n = 0usize;
    let cap = keys.capacity();
    let mut push = |v: V, keys: &mut S| {
        if n < cap {
            keys.set(n, key(v));
        }
        n += 1;
    };
    for iz in 0..nz {
        for iy in 0..ny {
            let row = &volume[(iz * ny + iy) * nx..][..nx];
            if iz == 0 || iz == nz - 1 || iy == 0 || iy == ny - 1 {
                for &v in row {
                    push(v, keys);
                }
            } else {
                push(row[0], keys);
                if nx > 1 {
                    push(row[nx - 1], keys);
                }
            }
        }
    }
    if n == 0 || n > cap {
        return None;
    }
    let lower = select(keys, n, (n - 1) / 2);
    if n % 2 == 1 {
        Some((lower, lower))
    } else {
        // The upper middle is the smallest value above the selected position.
        let mut upper = keys.get(n / 2);
        for i in n / 2 + 1..n {
            let v = keys.get(i);
            if v < upper {
                upper = v;
            }
        }
        Some((lower, upper))
    }
}

/// The k-th smallest of the first n keys (they are reordered so that positions above k hold
/// values >= it). Quickselect with median-of-three pivots, falling back to a heap-based
/// selection if the partitions degrade.
pub(crate) fn select<S: Keys>(s: &mut S, n: usize, k: usize) -> S::K {
    let (mut lo, mut hi) = (0usize, n - 1);
    let mut budget = 2 * (usize::BITS - n.leading_zeros()) as usize + 8;
    while lo < hi {
        if budget == 0 {
            return heap_select(s, lo, hi, k);
        }
        budget -= 1;
        let mid = lo + (hi - lo) / 2;
        if s.get(mid) < s.get(lo) {
            s.swap(mid, lo);
        }
        if s.get(hi) < s.get(lo) {
            s.swap(hi, lo);
        }
        if s.get(hi) < s.get(mid) {
            s.swap(hi, mid);
        }
        let pivot = s.get(mid);
        let (mut i, mut j) = (lo, hi);
        while i <= j {
            while s.get(i) < pivot {
                i += 1;
            }
            while s.get(j) > pivot {
                j -= 1;
            }
            if i <= j {
                s.swap(i, j);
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
            return s.get(k);
        }
    }
    s.get(k)
}

/// Heap-sorts positions lo..=hi (ascending) and returns position k.
pub(crate) fn heap_select<S: Keys>(s: &mut S, lo: usize, hi: usize, k: usize) -> S::K {
    let len = hi - lo + 1;
    let sift = |s: &mut S, mut root: usize, end: usize| loop {
        let mut child = 2 * root + 1;
        if child >= end {
            break;
        }
        if child + 1 < end && s.get(lo + child) < s.get(lo + child + 1) {
            child += 1;
        }
        if s.get(lo + root) < s.get(lo + child) {
            s.swap(lo + root, lo + child);
            root = child;
        } else {
            break;
        }
    };
    for start in (0..len / 2).rev() {
        sift(s, start, len);
    }
    for end in (1..len).rev() {
        s.swap(lo, lo + end);
        sift(s, 0, end);
    }
    s.get(k)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    #[test]
    fn keys_preserve_order() {
        let vals = [-3.5f32, -0.0, 0.0, 1e-30, 2.0, f32::MAX, -f32::MAX];
        for a in vals {
            for b in vals {
                if a < b {
                    assert!(a.key() < b.key(), "{a} {b}");
                }
                assert_eq!(f32::from_key(a.key()).to_bits(), a.to_bits());
            }
        }
        let mut store = std::vec![CQ15::ZERO; 4];
        let mut k = FxKeys(&mut store);
        for (i, v) in [-70000i32, 65535, -1, i32::MIN].into_iter().enumerate() {
            k.set(i, v);
            assert_eq!(k.get(i), v);
        }
    }

    #[test]
    fn packed_exponents_round_trip() {
        let mut a = std::vec![CQ31::ZERO; 3];
        let mut b = std::vec![CQ15::ZERO; 6];
        let vals = [-16384, 7, -1, 300, 0, -200, 32767, -32768, 5, 6, 11, -12];
        for (i, &e) in vals.iter().enumerate() {
            fx_put_exp(&mut a, i, e);
            fx_put_exp(&mut b, i, e);
        }
        for (i, &e) in vals.iter().enumerate() {
            assert_eq!(fx_get_exp(&a, i), e);
            assert_eq!(fx_get_exp(&b, i), e);
        }
        let shifts = [0u8, 255, 1, 128, 7, 0, 200, 99, 3, 4, 5, 6];
        let (mut a, mut b) = (std::vec![CQ31::ZERO; 2], std::vec![CQ15::ZERO; 3]);
        for (i, &s) in shifts.iter().enumerate() {
            fx_put_shift(&mut a, i, s);
            fx_put_shift(&mut b, i, s);
        }
        for (i, &s) in shifts.iter().enumerate() {
            assert_eq!(fx_get_shift(&a, i), s as u32);
            assert_eq!(fx_get_shift(&b, i), s as u32);
        }
    }

    #[test]
    fn f32_parts_are_exact() {
        for x in [0.0f32, -2.5, 1e-40, 3.0e38, 0.1] {
            let (m, e) = f32_parts(x);
            assert_eq!(m as f64 * 2f64.powi(e), x as f64);
        }
    }

    #[test]
    fn median_matches_sort() {
        let v: Vec<i16> = (0..27).map(|i| ((i * 7919) % 31) as i16 - 9).collect();
        let mut store = std::vec![CQ15::ZERO; 40];
        let c = fx_border_median(&v, [3, 3, 3], &mut store).unwrap();
        let mut b: Vec<i16> = (0..27).filter(|&i| i != 13).map(|i| v[i]).collect();
        b.sort();
        assert_eq!(c.mantissa, (b[12] as i64 + b[13] as i64) * 128);
    }

    #[test]
    fn precision_names_round_trip() {
        for p in Precision::ALL {
            assert_eq!(Precision::parse(p.name()), Some(p));
        }
        assert_eq!(Precision::parse("Q15"), Some(Precision::Q15));
        assert!(Precision::parse("f64").is_none());
    }
}
