//! The spatial reference renderer: a ray caster for the same model, camera and image as the
//! Fourier renderer (DESIGN section 2), and for what the Fourier renderer cannot do, a
//! general transparency density gamma(x).
//!
//! In: the volume q (x fastest, `nx * ny * nz` f32), a background c, an [`Opacity`], an
//! [`Integration`] form and an [`Interpolation`]; a [`Camera`]; caller-owned scratch (only
//! for the prefiltered spline coefficients) and image. Out: for pixel (r, c) with image-plane
//! point b = `camera.pixel(r, c)` and chord `[t0, t1]` = [`box_chord`] (faces at +-n/2),
//!
//! ```text
//! I(b) = ∫_{t0}^{t1} q(b + tV) exp(-R t) dt                                   (homogeneous R)
//! I(b) = ∫_{t0}^{t1} q(b + tV) exp(-∫_{t0}^{t} gamma(b + sV) ds) dt            (density gamma)
//! ```
//!
//! - Homogeneous: t is the depth from the plane through the volume centre (paper eqs. 8-10,
//!   the DESIGN's contract, what the Fourier renderer computes). R = 0 is the X-ray image.
//! - Density: the paper's eq. 5, t from where the ray enters the box. With gamma = R
//!   constant the two differ by exactly the factor `exp(R t0(b))` per pixel:
//!   `I_density(b) = exp(R t0(b)) I_homogeneous(b)`.
//! - Background: q is split as `(q - c)` interpolated plus c on the box. For homogeneous R
//!   the box term `c ∫_{t0}^{t1} exp(-R t) dt` is added in closed form; for a density it is
//!   integrated with the same transmittance as the rest.
//!
//! Integration ([`Integration`]):
//! - `Continuous` (eq. 5): the chord is cut where it crosses a grid plane (the interpolant
//!   is one polynomial between crossings) and each piece gets a Gauss-Legendre rule chosen
//!   from an a-priori remainder bound (`rules.rs`); the optical depth at each node comes from
//!   the Lagrange integration matrix of the same nodes.
//! - `Discrete` (eqs. 1-3): front-to-back compositing of premultiplied samples
//!   `p_k = q_k dt`, `beta_k = exp(-gamma_k dt)` at slab midpoints; first order in dt when
//!   gamma > 0 (each sample is attenuated by the slabs before it, not by half of its own),
//!   second order (the midpoint rule) for gamma = 0. For homogeneous R the first-order term is
//!   exactly the factor `exp(R dt / 2)` on the midpoint rule of the continuous integral.
//!
//! Interpolation ([`Interpolation`], kernels in `bspline.rs`, gather in `field.rs`):
//! - `Trilinear`: degree-1 B-spline on the samples, clamp-to-edge.
//! - `BandLimited`: the cardinal B-spline of degree 7 (prefiltered coefficients in the
//!   caller's f64 scratch). Cardinal splines tend to the sinc interpolant as the degree
//!   grows; degree 7 is the smallest that keeps Gaussian blobs of width 1.6 (the narrowest
//!   the contract covers) within 1e-4 of the band-limited model with a 10x margin.
//!   Measured, worst relative L2 over 14 views (axes, near-axes, random), N = 32, continuous
//!   form at tolerance 1e-6 (`tests/raycast.rs`, ignored `table` and `narrow`):
//!
//! | interpolation | blobs s in [1.6, 2.4], R = 0 vs exact model | R = 0.25 vs closed form | blobs s = 1.6, R = 0 / R = 0.25 |
//! |---|---|---|---|
//! | trilinear | 1.7e-2 | 1.9e-2 | — |
//! | B-spline 3 | 2.1e-4 | 2.6e-4 | 5.7e-4 / 6.6e-4 |
//! | B-spline 5 | 1.3e-5 | 2.0e-5 | 5.0e-5 / 6.5e-5 |
//! | B-spline 7 (`BandLimited`) | 2.1e-6 | 3.4e-6 | 1.0e-5 / 1.3e-5 |
//! | B-spline 9 | 5.8e-7 | 9.5e-7 | — |
//!
//!   The discrete form at step dt adds a first-order bias of about `R dt / 2` for R > 0
//!   (1.3e-2 at R = 0.05, dt = 0.5); at R = 0 it matches the continuous form on these blobs.
//!
//! Both interpolants use the half-sample symmetric extension at the faces, so an
//! axis-aligned ray through voxel centres integrates to exactly the sum of its voxels (the
//! DESIGN's identity), whatever c is.
//!
//! Caveats:
//! - Full-band content (a binary sphere + slab): exact along the axes, a few percent off
//!   axis against the exact model, whatever the degree. The projection of any interpolant
//!   then has in-plane frequencies above the pixel Nyquist, which point sampling at the
//!   pixels folds back, while the model stops at the Nyquist.
//! - A spline-interpolated density can dip below zero next to sharp edges (the samples are
//!   checked to be >= 0); the integrators clamp it at zero, so the transmittance stays in
//!   [0, 1], and the quadrature converges more slowly on the pieces where the clamp acts.
//!   Trilinear cannot dip.
//!
//! Rows: [`Prepared::render_rows`] renders rows r0..r1 from shared, read-only state, so a
//! threaded caller can split an image by rows. Nothing allocates; nothing panics on bad input.

mod bspline;
mod field;
mod ray;
mod rules;

use core::ops::Range;

use crate::camera::{box_chord, Camera};
use crate::error::{Buffer, Error};
use field::{AnyField, Emission, Field, Shade};
use ray::{Absorber, Chord};
use rules::Rules;

pub use bspline::MAX_DEGREE;

/// The degree [`Interpolation::BandLimited`] uses.
pub const BAND_LIMITED_DEGREE: usize = 7;

/// The most samples one ray may take in the discrete form.
pub const MAX_STEPS_PER_RAY: f64 = 16_777_216.0;

/// What attenuates light along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Opacity<'a> {
    /// Homogeneous extinction R >= 0 per voxel; depth measured from the centre plane.
    Homogeneous {
        /// R (per voxel length).
        extinction: f64,
    },
    /// A transparency density gamma(x) >= 0 per voxel length, same dims and layout as the
    /// volume, interpolated like it; depth measured from the ray's entry into the box.
    Density {
        /// The gamma samples (x fastest).
        gamma: &'a [f32],
    },
}

/// How the ray integral is evaluated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integration {
    /// Quadrature of the continuous form (eq. 5) to a relative tolerance per polynomial piece,
    /// in (0, 1).
    Continuous {
        /// Relative tolerance of each piece's rule (bound, not estimate).
        tolerance: f64,
    },
    /// Front-to-back compositing (eqs. 1-3) with samples at most `step` apart (voxels).
    Discrete {
        /// Largest sample spacing dt > 0 (each ray uses `L / ceil(L / step)`).
        step: f64,
    },
}

/// How the volume is reconstructed between samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// Trilinear on the samples (8 taps; no scratch).
    Trilinear,
    /// The reference: cardinal B-spline of degree [`BAND_LIMITED_DEGREE`].
    BandLimited,
    /// Cardinal B-spline of any odd degree 1..=[`MAX_DEGREE`] (1 is trilinear).
    BSpline {
        /// Odd degree.
        degree: usize,
    },
}

impl Interpolation {
    /// The B-spline degree, or `None` when unsupported.
    pub fn degree(self) -> Option<usize> {
        match self {
            Interpolation::Trilinear => Some(1),
            Interpolation::BandLimited => Some(BAND_LIMITED_DEGREE),
            Interpolation::BSpline { degree } => {
                (degree % 2 == 1 && degree <= MAX_DEGREE).then_some(degree)
            }
        }
    }
}

/// A ray-casting configuration over a caller-owned volume.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayCast<'a> {
    /// Samples, x fastest, `nx * ny * nz`.
    pub volume: &'a [f32],
    /// `[nx, ny, nz]`.
    pub dims: [usize; 3],
    /// The constant background c (0 for none), handled as a box term.
    pub background: f32,
    /// Homogeneous extinction or a density volume.
    pub opacity: Opacity<'a>,
    /// Continuous or discrete.
    pub integration: Integration,
    /// Trilinear or band-limited.
    pub interpolation: Interpolation,
    /// Divide each pixel by `1 - beta_final` (the paper's `p_final / (1 - beta_final)`);
    /// pixels whose ray is not attenuated at all (`beta_final = 1`) are left as they are.
    pub normalise: bool,
    /// Totsuka-Levoy shading `ambient q + diffuse L.grad q` of the interpolant (the same
    /// linear model the Fourier renderer shades with); the background counts as ambient only.
    pub light: Option<crate::cue::Light>,
}

/// What a render did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RayReport {
    /// Pixels whose ray meets the box.
    pub rays: usize,
    /// Interpolant evaluations (emission and density each count one).
    pub evaluations: u64,
    /// Smallest `beta_final` over the rays (1 when none is attenuated).
    pub min_transmittance: f64,
}

impl RayReport {
    fn empty() -> RayReport {
        RayReport {
            rays: 0,
            evaluations: 0,
            min_transmittance: 1.0,
        }
    }

    /// Combines the reports of two row ranges.
    pub fn merge(self, other: RayReport) -> RayReport {
        RayReport {
            rays: self.rays + other.rays,
            evaluations: self.evaluations + other.evaluations,
            min_transmittance: self.min_transmittance.min(other.min_transmittance),
        }
    }
}

/// Scratch a configuration needs, in f64: 0 for trilinear, one volume of spline coefficients
/// otherwise (two with a density). f64, because the prefilter amplifies the top of the band
/// (by up to ~18 per axis at degree 7): in f32 the coefficients of a full-band volume lose
/// ~1e-5 relative, while the reference should stay at the level of the input's own rounding.
pub const fn scratch_len_for(dims: [usize; 3], degree: usize, density: bool) -> usize {
    if degree <= 1 {
        0
    } else {
        let n = dims[0] * dims[1] * dims[2];
        if density {
            2 * n
        } else {
            n
        }
    }
}

fn voxel_count(dims: [usize; 3]) -> Result<usize, Error> {
    if dims.contains(&0) {
        return Err(Error::InvalidDims { dims });
    }
    dims[0]
        .checked_mul(dims[1])
        .and_then(|v| v.checked_mul(dims[2]))
        .filter(|&v| v <= usize::MAX / 2)
        .ok_or(Error::InvalidDims { dims })
}

impl<'a> RayCast<'a> {
    /// A configuration with the defaults: no background, R = 0, continuous to 1e-6,
    /// band-limited, no normalisation.
    pub fn new(volume: &'a [f32], dims: [usize; 3]) -> RayCast<'a> {
        RayCast {
            volume,
            dims,
            background: 0.0,
            opacity: Opacity::Homogeneous { extinction: 0.0 },
            integration: Integration::Continuous { tolerance: 1e-6 },
            interpolation: Interpolation::BandLimited,
            normalise: false,
            light: None,
        }
    }

    /// Scratch [`RayCast::render`] and [`RayCast::prepare`] need, in f64 (0 if the
    /// interpolation is invalid; `prepare` reports that).
    pub fn scratch_len(&self) -> usize {
        let density = matches!(self.opacity, Opacity::Density { .. });
        match self.interpolation.degree() {
            Some(d) if voxel_count(self.dims).is_ok() => scratch_len_for(self.dims, d, density),
            _ => 0,
        }
    }

    /// Checks every parameter and buffer; returns the voxel count, the degree and the
    /// largest gamma.
    fn validate(&self) -> Result<(usize, usize, f64), Error> {
        let count = voxel_count(self.dims)?;
        if self.volume.len() != count {
            return Err(Error::BufferSize {
                buffer: Buffer::Volume,
                needed: count,
                got: self.volume.len(),
            });
        }
        if let Some(index) = self.volume.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteSample { index });
        }
        if !self.background.is_finite() {
            return Err(Error::InvalidBackground);
        }
        let degree = self.interpolation.degree().ok_or(Error::InvalidKernel)?;
        let gamma_max = match self.opacity {
            Opacity::Homogeneous { extinction } => {
                if !(extinction.is_finite() && extinction >= 0.0) {
                    return Err(Error::InvalidCue);
                }
                extinction
            }
            Opacity::Density { gamma } => {
                if gamma.len() != count {
                    return Err(Error::BufferSize {
                        buffer: Buffer::Density,
                        needed: count,
                        got: gamma.len(),
                    });
                }
                if let Some(index) = gamma.iter().position(|g| !(g.is_finite() && *g >= 0.0)) {
                    return Err(Error::InvalidDensity { index });
                }
                gamma.iter().fold(0.0f64, |m, &g| m.max(g as f64))
            }
        };
        match self.integration {
            Integration::Continuous { tolerance } => {
                if !(tolerance.is_finite() && tolerance > 0.0 && tolerance < 1.0) {
                    return Err(Error::InvalidTolerance(tolerance));
                }
                // A ray's pieces: its length times the integrand's rate bound (the worst
                // direction's bandwidth pi sqrt(3) plus the largest extinction) over the reach
                // of the largest rule. A tiny tolerance or a huge extinction would otherwise
                // split each ray into billions of pieces (a hang, not an answer).
                let diag = libm::sqrt(self.dims.iter().map(|&n| n as f64 * n as f64).sum());
                let omega = core::f64::consts::PI * libm::sqrt(3.0) + gamma_max;
                let pieces = diag * omega / rules::top_reach(tolerance);
                if pieces.is_nan() || pieces > MAX_STEPS_PER_RAY {
                    return Err(Error::RayTooCostly { pieces });
                }
            }
            Integration::Discrete { step } => {
                let diag = libm::sqrt(self.dims.iter().map(|&n| n as f64 * n as f64).sum());
                if !(step.is_finite() && step > 0.0 && diag / step <= MAX_STEPS_PER_RAY) {
                    return Err(Error::InvalidStep(step));
                }
            }
        }
        Ok((count, degree, gamma_max))
    }

    /// Validates the configuration and, for splines, writes the prefiltered coefficients of
    /// `q - c` (and of gamma) into `scratch` (at least [`RayCast::scratch_len`]).
    pub fn prepare<'s>(&'s self, scratch: &'s mut [f64]) -> Result<Prepared<'s>, Error> {
        let (count, degree, gamma_max) = self.validate()?;
        let density = match self.opacity {
            Opacity::Density { gamma } => Some(gamma),
            Opacity::Homogeneous { .. } => None,
        };
        let needed = scratch_len_for(self.dims, degree, density.is_some());
        if scratch.len() < needed {
            return Err(Error::BufferSize {
                buffer: Buffer::RayScratch,
                needed,
                got: scratch.len(),
            });
        }
        let c = self.background as f64;
        let (emission, gamma) = if degree == 1 {
            (
                AnyField::Samples(Field::new(self.volume, self.dims, 1, c)),
                density.map(|g| AnyField::Samples(Field::new(g, self.dims, 1, 0.0))),
            )
        } else {
            // `poles` is Some for every degree `Interpolation::degree` accepts.
            let poles = bspline::poles(degree).ok_or(Error::InvalidKernel)?;
            let (em, rest) = scratch[..needed].split_at_mut(count);
            for (o, &v) in em.iter_mut().zip(self.volume) {
                *o = v as f64 - c;
            }
            bspline::prefilter_volume(em, self.dims, poles);
            let gam = match density {
                Some(g) => {
                    for (o, &v) in rest.iter_mut().zip(g) {
                        *o = v as f64;
                    }
                    bspline::prefilter_volume(rest, self.dims, poles);
                    Some(&*rest)
                }
                None => None,
            };
            (
                AnyField::Coefficients(Field::new(em, self.dims, degree, 0.0)),
                gam.map(|g| AnyField::Coefficients(Field::new(g, self.dims, degree, 0.0))),
            )
        };
        let shade = match self.light {
            Some(l) => Some(Shade {
                ambient: l.ambient,
                diffuse: l.diffuse,
                light: l.unit()?,
            }),
            None => None,
        };
        Ok(Prepared {
            dims: self.dims,
            degree,
            background: c * shade.map_or(1.0, |s| s.ambient),
            extinction: match self.opacity {
                Opacity::Homogeneous { extinction } => extinction,
                Opacity::Density { .. } => 0.0,
            },
            gamma_max,
            emission: Emission {
                field: emission,
                shade,
            },
            gamma,
            integration: self.integration,
            normalise: self.normalise,
        })
    }

    /// Renders the whole image (row-major, row 0 at the top, `width * height` at least), and
    /// `beta_final` per pixel into `transmittance` when given.
    pub fn render(
        &self,
        camera: &Camera,
        image: &mut [f32],
        transmittance: Option<&mut [f32]>,
        scratch: &mut [f64],
    ) -> Result<RayReport, Error> {
        let prepared = self.prepare(scratch)?;
        prepared.render_rows(camera, 0..camera.size.height, image, transmittance)
    }
}

/// A validated configuration with its interpolants ready: shared, read-only, so row ranges
/// can be rendered from several threads.
#[derive(Clone, Copy, Debug)]
pub struct Prepared<'a> {
    dims: [usize; 3],
    degree: usize,
    background: f64,
    extinction: f64,
    gamma_max: f64,
    emission: Emission<'a>,
    gamma: Option<AnyField<'a>>,
    integration: Integration,
    normalise: bool,
}

impl Prepared<'_> {
    /// Renders rows `rows` of the camera's image into `image` (row `rows.start` first,
    /// `rows.len() * width` elements at least), and `beta_final` into `transmittance` (same
    /// layout) when given.
    pub fn render_rows(
        &self,
        camera: &Camera,
        rows: Range<usize>,
        image: &mut [f32],
        mut transmittance: Option<&mut [f32]>,
    ) -> Result<RayReport, Error> {
        let (w, h) = (camera.size.width, camera.size.height);
        if rows.start > rows.end || rows.end > h {
            return Err(Error::InvalidRows {
                start: rows.start,
                end: rows.end,
                height: h,
            });
        }
        let needed = rows.len() * w;
        if image.len() < needed {
            return Err(Error::BufferSize {
                buffer: Buffer::Image,
                needed,
                got: image.len(),
            });
        }
        if let Some(t) = transmittance.as_deref() {
            if t.len() < needed {
                return Err(Error::BufferSize {
                    buffer: Buffer::Transmittance,
                    needed,
                    got: t.len(),
                });
            }
        }
        let dir = camera.dir;
        // Bandwidth along the ray of an interpolant of samples (Nyquist 1/2 per axis), and the
        // bound on the depth kernel's rate.
        let kappa = 0.5 * (libm::fabs(dir[0]) + libm::fabs(dir[1]) + libm::fabs(dir[2]));
        let rate = match self.gamma {
            Some(_) => self.gamma_max,
            None => self.extinction,
        };
        let omega = 2.0 * core::f64::consts::PI * kappa + rate;
        let rules = match self.integration {
            Integration::Continuous { tolerance } => Some(Rules::new(
                tolerance,
                if self.degree == 1 { 2 } else { 1 },
                self.gamma.is_some(),
            )),
            Integration::Discrete { .. } => None,
        };
        let absorber = match &self.gamma {
            Some(g) => Absorber::Field(g),
            None => Absorber::Constant(self.extinction),
        };
        let mut report = RayReport::empty();
        for (i, row) in rows.enumerate() {
            for col in 0..w {
                let b = camera.pixel(row, col);
                let out = match box_chord(b, dir, self.dims) {
                    None => ray::RayValue::default(),
                    Some((t0, t1)) => {
                        let chord = Chord { b, dir, t0, t1 };
                        report.rays += 1;
                        match (self.integration, &rules) {
                            (Integration::Discrete { step }, _) => ray::discrete(
                                &chord,
                                &self.emission,
                                absorber,
                                self.background,
                                step,
                            ),
                            (_, Some(rules)) => ray::continuous(
                                &chord,
                                self.dims,
                                &self.emission,
                                absorber,
                                self.background,
                                rules,
                                omega,
                            ),
                            // Continuous always has rules.
                            (_, None) => ray::RayValue::default(),
                        }
                    }
                };
                report.evaluations += out.evaluations;
                let beta = libm::exp(-out.depth);
                report.min_transmittance = report.min_transmittance.min(beta);
                let mut v = out.value;
                if self.normalise && out.depth > 0.0 {
                    v /= -libm::expm1(-out.depth);
                }
                if v.is_nan() || libm::fabs(v) > f32::MAX as f64 {
                    return Err(Error::ImageOverflow { row, col });
                }
                image[i * w + col] = v as f32;
                if let Some(t) = transmittance.as_deref_mut() {
                    t[i * w + col] = beta as f32;
                }
            }
        }
        Ok(report)
    }
}
