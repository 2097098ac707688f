//! Interpolation kernels for gridding, kept apart from the loops that use them.
//!
//! A kernel is an even function phi(s) supported on |s| <= w/2 (s in grid cells). The slice
//! stage never evaluates it directly: [`table::KernelTable`] holds it as one polynomial per tap
//! in the fractional grid offset, so every family costs the same per sample (a Horner
//! evaluation), and the deapodization uses the Fourier transform of exactly that polynomial
//! kernel.
//!
//! Families:
//! - exponential of semicircle (FINUFFT), `phi(s) = exp(beta (sqrt(1 - (2s/w)^2) - 1))`;
//! - prolate spheroidal wave function of order 0, `phi(s) = psi_0(2s/w; c = beta)`;
//! - the classic FVR baselines: nearest neighbour (w = 1) and the trilinear tent (w = 2).

pub mod deapod;
pub mod fixed;
pub mod jet;
pub mod least_squares;
pub mod pswf;
pub mod quadrature;
pub mod table;
pub mod view;

use jet::Jet;
use num_complex::Complex64;

/// The shape of a kernel family.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KernelFamily {
    /// Exponential of semicircle, `exp(beta (sqrt(1 - t^2) - 1))`, `t = 2s/w`.
    ExpSemicircle,
    /// Prolate spheroidal wave function psi_0 with bandwidth `c = beta`.
    Prolate,
    /// Classic FVR trilinear interpolation (tent, width 2), no padding or deapodization.
    Trilinear,
    /// Classic FVR nearest-neighbour interpolation (width 1), no padding or deapodization.
    Nearest,
}

impl KernelFamily {
    /// A short lower-case name for reports.
    pub fn name(self) -> &'static str {
        match self {
            KernelFamily::ExpSemicircle => "es",
            KernelFamily::Prolate => "pswf",
            KernelFamily::Trilinear => "trilinear",
            KernelFamily::Nearest => "nearest",
        }
    }

    /// Whether this is one of the classic, unpadded, uncorrected FVR baselines.
    pub fn is_classic(self) -> bool {
        matches!(self, KernelFamily::Trilinear | KernelFamily::Nearest)
    }
}

/// A kernel family with its width (taps per axis) and shape parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KernelShape {
    /// The family.
    pub family: KernelFamily,
    /// Support width w in grid cells = taps per axis.
    pub width: usize,
    /// Shape parameter: beta for ES, c for PSWF; unused by the classic kernels.
    pub beta: f64,
}

/// A kernel ready for evaluation in f64 at plan time. The PSWF variant carries its Legendre
/// coefficients inline (no allocator); it lives only on the planner's stack.
#[allow(clippy::large_enum_variant)]
pub(crate) enum Evaluator {
    Es { half: f64, beta: f64 },
    Pswf { half: f64, psi: pswf::Pswf0 },
    Tent,
    Box,
}

impl Evaluator {
    pub(crate) fn new(shape: &KernelShape) -> Option<Evaluator> {
        let half = shape.width as f64 * 0.5;
        match shape.family {
            KernelFamily::ExpSemicircle => {
                (shape.beta.is_finite() && shape.beta > 0.0).then_some(Evaluator::Es {
                    half,
                    beta: shape.beta,
                })
            }
            KernelFamily::Prolate => pswf::Pswf0::new(shape.beta)
                .ok()
                .map(|psi| Evaluator::Pswf { half, psi }),
            KernelFamily::Trilinear => Some(Evaluator::Tent),
            KernelFamily::Nearest => Some(Evaluator::Box),
        }
    }

    /// phi at a complex argument: the analytic continuation of the kernel's formula inside
    /// the strip |Re s| <= w/2, zero outside it (the support stays truncated).
    pub(crate) fn value_complex(&self, s: Complex64) -> Complex64 {
        let zero = Complex64::new(0.0, 0.0);
        match self {
            Evaluator::Es { half, beta } => {
                let t = s / *half;
                if libm::fabs(t.re) > 1.0 {
                    zero
                } else {
                    // Re(1 - t^2) > 0 inside the strip, so the principal root is analytic there.
                    ((-(t * t) + 1.0).sqrt() - 1.0).scale(*beta).exp()
                }
            }
            Evaluator::Pswf { half, psi } => {
                let t = s / *half;
                if libm::fabs(t.re) > 1.0 {
                    zero
                } else {
                    psi.eval_complex(t)
                }
            }
            Evaluator::Tent => {
                if libm::fabs(s.re) > 1.0 {
                    zero
                } else if s.re >= 0.0 {
                    -s + 1.0
                } else {
                    s + 1.0
                }
            }
            Evaluator::Box => {
                if libm::fabs(s.re) <= 0.5 {
                    Complex64::new(1.0, 0.0)
                } else {
                    zero
                }
            }
        }
    }

    /// phi and its derivatives at real `s` (a jet of `len` coefficients), zero outside the
    /// support.
    pub(crate) fn jet(&self, s: f64, len: usize) -> Jet {
        let var = Jet::variable(s, len);
        match self {
            Evaluator::Es { half, beta } => {
                if libm::fabs(s) > *half {
                    return Jet::constant(0.0, len);
                }
                let t = var.scale(1.0 / half);
                let root = t.mul(&t).scale(-1.0).add_scalar(1.0).sqrt();
                root.add_scalar(-1.0).scale(*beta).exp()
            }
            Evaluator::Pswf { half, psi } => {
                if libm::fabs(s) > *half {
                    return Jet::constant(0.0, len);
                }
                psi.eval_jet(&var.scale(1.0 / half))
            }
            Evaluator::Tent => {
                if libm::fabs(s) > 1.0 {
                    Jet::constant(0.0, len)
                } else if s >= 0.0 {
                    var.scale(-1.0).add_scalar(1.0)
                } else {
                    var.add_scalar(1.0)
                }
            }
            Evaluator::Box => Jet::constant(if libm::fabs(s) <= 0.5 { 1.0 } else { 0.0 }, len),
        }
    }

    /// phi(s), zero outside the support.
    pub(crate) fn value(&self, s: f64) -> f64 {
        match self {
            Evaluator::Es { half, beta } => {
                let t = s / half;
                if libm::fabs(t) > 1.0 {
                    0.0
                } else {
                    libm::exp(beta * (libm::sqrt(1.0 - t * t) - 1.0))
                }
            }
            Evaluator::Pswf { half, psi } => {
                let t = s / half;
                if libm::fabs(t) > 1.0 {
                    0.0
                } else {
                    psi.eval(t)
                }
            }
            Evaluator::Tent => (1.0 - libm::fabs(s)).max(0.0),
            Evaluator::Box => {
                if libm::fabs(s) <= 0.5 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }
}
