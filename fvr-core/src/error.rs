//! Errors returned by every fallible entry point of fvr-core.
//!
//! Nothing in fvr-core panics on bad input: parameters out of range, buffers that are too
//! small, non-finite samples and unreachable tolerances all come back as an [`Error`].

use core::fmt;

/// Which caller-owned buffer an error refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Buffer {
    /// The volume samples handed to `prepare`.
    Volume,
    /// The spectrum storage handed to `prepare`.
    Spectrum,
    /// The scratch space handed to `prepare`.
    PrepareScratch,
    /// The per-view workspace handed to `render`.
    Workspace,
    /// The output image.
    Image,
    /// The transparency-density volume handed to the ray caster.
    Density,
    /// The scratch space handed to the ray caster.
    RayScratch,
    /// The per-pixel transmittance output of the ray caster.
    Transmittance,
}

/// Everything that can go wrong in fvr-core.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Error {
    /// A volume dimension is zero, or the padded grid would exceed the largest FFT size.
    InvalidDims {
        /// The dimensions given, `[nx, ny, nz]`.
        dims: [usize; 3],
    },
    /// The padded grid along some axis would need an FFT longer than fvr-core supports.
    GridTooLarge {
        /// The FFT length that would be needed.
        needed: usize,
        /// The largest supported length.
        max: usize,
    },
    /// The tolerance is not a finite number in (0, 1).
    InvalidTolerance(f64),
    /// The oversampling factor sigma is out of range (or not finite).
    InvalidSigma(f64),
    /// The requested tolerance is below what the configuration can reach in f32.
    ToleranceUnreachable {
        /// What was asked for.
        requested: f64,
        /// The best error estimate the planner could reach.
        best: f64,
    },
    /// The view direction is zero or not finite.
    InvalidView,
    /// The up hint is zero, not finite, or parallel to the view direction.
    UpParallelToView,
    /// An image side is zero, or the image is too large for the FFT sizes supported.
    InvalidImageSize {
        /// Requested width.
        width: usize,
        /// Requested height.
        height: usize,
    },
    /// A caller-owned buffer is too small (or, for the volume, not the exact length).
    BufferSize {
        /// Which buffer.
        buffer: Buffer,
        /// The length required, in elements.
        needed: usize,
        /// The length given.
        got: usize,
    },
    /// A volume sample is NaN or infinite.
    NonFiniteSample {
        /// Index of the first offending sample (x fastest).
        index: usize,
    },
    /// The background value is not finite.
    InvalidBackground,
    /// A kernel parameter (width, shape) is out of range.
    InvalidKernel,
    /// The spectrum passed to `render` was not produced for this plan (length mismatch).
    SpectrumMismatch,
    /// A depth-cue parameter is out of range (negative or non-finite extinction, bad order).
    InvalidCue,
    /// A transfer function's points are unsorted, too many, not finite and non-negative, or
    /// some colour times some opacity overflows f32.
    InvalidTransferFunction,
    /// A transparency-density sample is negative, NaN or infinite.
    InvalidDensity {
        /// Index of the first offending sample (x fastest).
        index: usize,
    },
    /// The discrete ray-casting step is not finite and positive, or would need too many
    /// samples per ray.
    InvalidStep(f64),
    /// The continuous ray integral would split a ray into more than 2^24 quadrature pieces:
    /// its tolerance is too small or its extinction (or density) too large.
    RayTooCostly {
        /// Pieces per ray the configuration would need at worst.
        pieces: f64,
    },
    /// A row range is empty-backwards or past the image.
    InvalidRows {
        /// First row asked for.
        start: usize,
        /// One past the last row asked for.
        end: usize,
        /// Image height.
        height: usize,
    },
    /// The volume's spectrum overflows f32: its samples (less the background) are too large
    /// for the sums of the 3D FFT.
    SpectrumOverflow,
    /// A pixel value does not fit in f32: exp(-R t) overflows for strong extinction in front
    /// of the centre plane, samples near f32's range overflow the sums, or the paper's
    /// normalisation divides by a vanishing opacity.
    ImageOverflow {
        /// Row of the first such pixel.
        row: usize,
        /// Its column.
        col: usize,
    },
    /// The request is valid but not supported by this path (e.g. a depth cue or shading the
    /// fixed-point renderer does not implement).
    Unsupported {
        /// What is not supported.
        what: &'static str,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::InvalidDims { dims } => write!(
                f,
                "invalid volume dimensions {}x{}x{}: every side must be at least 1",
                dims[0], dims[1], dims[2]
            ),
            Error::GridTooLarge { needed, max } => write!(
                f,
                "the padded grid needs an FFT of length {needed}, above the supported maximum {max}"
            ),
            Error::InvalidTolerance(t) => {
                write!(f, "tolerance {t} is invalid: it must be a finite number in (0, 1)")
            }
            Error::InvalidSigma(s) => write!(
                f,
                "oversampling factor {s} is invalid: it must be 1 (classic kernels only) or in [1.25, 4]"
            ),
            Error::ToleranceUnreachable { requested, best } if !best.is_finite() => write!(
                f,
                "tolerance {requested:.1e} cannot be reached in f32 with this configuration, not even by best effort: the error bound is unbounded (the extinction's dynamic range exceeds f32's)"
            ),
            Error::ToleranceUnreachable { requested, best } => write!(
                f,
                "tolerance {requested:.1e} cannot be reached in f32 with this configuration (best estimate {best:.1e}); ask for best effort to accept that"
            ),
            Error::InvalidView => write!(f, "the view direction is zero or not finite"),
            Error::UpParallelToView => write!(
                f,
                "the up vector is zero, not finite, or parallel to the view direction"
            ),
            Error::InvalidImageSize { width, height } => write!(
                f,
                "image size {width}x{height} is invalid: both sides must be at least 1 and the FFT must fit"
            ),
            Error::BufferSize { buffer, needed, got } => write!(
                f,
                "{buffer:?} buffer has {got} elements but {needed} are needed"
            ),
            Error::NonFiniteSample { index } => {
                write!(f, "volume sample {index} is NaN or infinite")
            }
            Error::InvalidBackground => write!(f, "the background value is not finite"),
            Error::InvalidKernel => write!(f, "kernel width or shape parameter out of range"),
            Error::SpectrumMismatch => {
                write!(f, "the spectrum does not belong to this plan")
            }
            Error::InvalidTransferFunction => write!(
                f,
                "transfer function points must be sorted by value, at most 64, with finite non-negative colour and opacity whose products fit in f32"
            ),
            Error::InvalidCue => write!(
                f,
                "depth-cue parameter out of range: extinction must be finite and >= 0"
            ),
            Error::InvalidDensity { index } => write!(
                f,
                "transparency density sample {index} is negative, NaN or infinite"
            ),
            Error::InvalidStep(s) => write!(
                f,
                "ray step {s} is invalid: it must be finite, positive and not need more than 2^24 samples per ray"
            ),
            Error::RayTooCostly { pieces } => write!(
                f,
                "the continuous ray integral would need {pieces:.1e} quadrature pieces per ray (at most 2^24): raise the tolerance or lower the extinction"
            ),
            Error::InvalidRows { start, end, height } => write!(
                f,
                "rows {start}..{end} are not a range within an image of height {height}"
            ),
            Error::SpectrumOverflow => write!(
                f,
                "the volume's spectrum overflows f32: its samples are too large; scale them down"
            ),
            Error::Unsupported { what } => write!(f, "not supported: {what}"),
            Error::ImageOverflow { row, col } => write!(
                f,
                "pixel ({row}, {col}) overflows f32: the extinction or the sample values are too large"
            ),
        }
    }
}
