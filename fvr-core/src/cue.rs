//! Depth cues and directional shading: how one view weights depth.
//!
//! In: a [`DepthCue`] (and optionally a [`Light`]) for a view. Out: the per-axis kernels the
//! slice stage interpolates with, the finishing multiplier per slice point, and the box term of
//! the background. With depth `t = V.x` (0 at the volume centre) the image is
//! `I(b) = integral q(b + tV) w(t) dt` (DESIGN section 2, paper eqs. 7-12) with
//!
//! | cue | w(t) | how the slice gets it |
//! |---|---|---|
//! | none | 1 | the real kernel phi (plain FVR, the 0th Taylor order) |
//! | linear (Totsuka-Levoy) | a + b t | phi and its derivative along V (jets of order 1) |
//! | exponential (Deng-Tang) | exp(-R t) | phi continued to complex frequencies `k - i R V / 2 pi` |
//! | exponential, paper's route | exp(-R t) | the widened filter `H' = B * H` (eq. 11) |
//! | Taylor order n | sum_{m<=n} (-R t)^m / m! | jets of order n: the first n derivatives along V |
//!
//! Shading (Totsuka-Levoy, linear in the volume): the emission becomes
//! `ambient q + diffuse L.grad q`, whose transform is `(ambient + diffuse 2 pi i z.L) Q(z)` at the
//! (possibly complex) frequency z; the gradient is folded into the per-point multiplier.

use crate::error::Error;
use crate::kernel::jet::MAX_ORDER;

/// How depth is weighted along each ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DepthCue {
    /// Plain FVR: the X-ray projection.
    None,
    /// Totsuka-Levoy linear depth cue `average + slope * t`.
    Linear {
        /// C_avg.
        average: f64,
        /// C_cue, per voxel of depth.
        slope: f64,
    },
    /// Deng-Tang exponential cue `exp(-R t)` by the complex-shifted slice (the default route).
    Exponential {
        /// R, per voxel, >= 0.
        extinction: f64,
    },
    /// `exp(-R t)` by the paper's route: the depth kernel's transform B convolved into the
    /// interpolation filter, truncated to `width` taps (0 lets the renderer pick).
    ExponentialConvolved {
        /// R, per voxel, >= 0.
        extinction: f64,
        /// Taps per axis of the widened filter (0: automatic).
        width: usize,
    },
    /// The Taylor polynomial of order `order` (0..=8) of `exp(-R t)`.
    Taylor {
        /// R, per voxel, >= 0.
        extinction: f64,
        /// Order n.
        order: usize,
    },
}

/// A directional light for Totsuka-Levoy shading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// Direction L towards the light (normalised internally).
    pub direction: [f64; 3],
    /// Weight of the unshaded emission.
    pub ambient: f64,
    /// Weight of the gradient term.
    pub diffuse: f64,
}

impl DepthCue {
    /// Checks the parameters: finite, extinction >= 0, order <= 8, width <= 16.
    pub fn validate(&self) -> Result<(), Error> {
        let ok = match *self {
            DepthCue::None => true,
            DepthCue::Linear { average, slope } => average.is_finite() && slope.is_finite(),
            DepthCue::Exponential { extinction } => extinction.is_finite() && extinction >= 0.0,
            DepthCue::ExponentialConvolved { extinction, width } => {
                extinction.is_finite()
                    && extinction >= 0.0
                    && width <= crate::kernel::table::MAX_WIDTH
            }
            DepthCue::Taylor { extinction, order } => {
                extinction.is_finite() && extinction >= 0.0 && order <= MAX_ORDER
            }
        };
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidCue)
        }
    }

    /// The cue a view renders with: an exponential or Taylor cue without extinction weighs
    /// every depth by 1, which is a plain view and costs exactly what one does.
    pub fn effective(self) -> DepthCue {
        match self {
            DepthCue::Exponential { extinction } | DepthCue::Taylor { extinction, .. }
                if extinction == 0.0 =>
            {
                DepthCue::None
            }
            cue => cue,
        }
    }

    /// R for the exponential and Taylor cues, 0 otherwise.
    pub fn extinction(&self) -> f64 {
        match *self {
            DepthCue::Exponential { extinction }
            | DepthCue::ExponentialConvolved { extinction, .. }
            | DepthCue::Taylor { extinction, .. } => extinction,
            DepthCue::None | DepthCue::Linear { .. } => 0.0,
        }
    }

    /// A short name for reports.
    pub fn name(&self) -> &'static str {
        match self {
            DepthCue::None => "none",
            DepthCue::Linear { .. } => "linear",
            DepthCue::Exponential { .. } => "exp",
            DepthCue::ExponentialConvolved { .. } => "exp-convolved",
            DepthCue::Taylor { .. } => "taylor",
        }
    }

    /// The depth weight w(t).
    pub fn weight(&self, t: f64) -> f64 {
        match *self {
            DepthCue::None => 1.0,
            DepthCue::Linear { average, slope } => average + slope * t,
            DepthCue::Exponential { extinction }
            | DepthCue::ExponentialConvolved { extinction, .. } => libm::exp(-extinction * t),
            DepthCue::Taylor { extinction, order } => {
                let (mut term, mut sum) = (1.0, 1.0);
                for m in 1..=order {
                    term *= -extinction * t / m as f64;
                    sum += term;
                }
                sum
            }
        }
    }

    /// `integral_{t0}^{t1} w(t) dt`, in closed form (the background's box term per pixel).
    /// The exponential's uses `expm1`, so R -> 0 tends to `t1 - t0` with no 0/0.
    pub fn integral(&self, t0: f64, t1: f64) -> f64 {
        match *self {
            DepthCue::None => t1 - t0,
            DepthCue::Linear { average, slope } => {
                average * (t1 - t0) + 0.5 * slope * (t1 * t1 - t0 * t0)
            }
            DepthCue::Exponential { extinction: r }
            | DepthCue::ExponentialConvolved { extinction: r, .. } => {
                if r == 0.0 {
                    t1 - t0
                } else {
                    // e^{-R t0} (1 - e^{-R (t1 - t0)}) / R
                    -libm::exp(-r * t0) * libm::expm1(-r * (t1 - t0)) / r
                }
            }
            DepthCue::Taylor {
                extinction: r,
                order,
            } => {
                // sum_m (-R)^m (t1^{m+1} - t0^{m+1}) / (m+1)!
                let (mut p0, mut p1, mut coef, mut sum) = (t0, t1, 1.0, 0.0);
                for m in 0..=order {
                    coef /= (m + 1) as f64;
                    sum += coef * (p1 - p0);
                    coef *= -r;
                    p0 *= t0;
                    p1 *= t1;
                }
                sum
            }
        }
    }
}

impl Light {
    /// Checks the parameters and returns the unit light direction.
    pub fn unit(&self) -> Result<[f64; 3], Error> {
        let d = self.direction;
        let n = libm::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        if !(n.is_finite() && n > 0.0 && self.ambient.is_finite() && self.diffuse.is_finite()) {
            return Err(Error::InvalidCue);
        }
        Ok([d[0] / n, d[1] / n, d[2] / n])
    }
}

/// The paper's normalisation `p / (1 - beta_final)` of one pixel with homogeneous extinction R:
/// `p` composites from the ray's entry, `p = e^{R t0} I(b)`, and `beta_final = e^{-R (t1 - t0)}`.
/// Undefined for R = 0 (nothing is opaque): `None` then, or when the ray misses the box.
pub fn paper_normalisation(value: f64, extinction: f64, chord: Option<(f64, f64)>) -> Option<f64> {
    let (t0, t1) = chord?;
    if !(extinction > 0.0 && extinction.is_finite()) || t1 <= t0 {
        return None;
    }
    let opacity = -libm::expm1(-extinction * (t1 - t0));
    Some(libm::exp(extinction * t0) * value / opacity)
}

/// Applies [`paper_normalisation`] to every pixel of an image rendered with `camera` over a
/// volume of `dims` with extinction R > 0; pixels whose ray misses the box are set to 0.
///
/// A pixel whose normalised value does not fit in f32 (a tiny R makes `1 - beta_final` tiny)
/// is an [`Error::ImageOverflow`]; the pixels before it have been normalised by then.
pub fn paper_normalise(
    camera: &crate::camera::Camera,
    dims: [usize; 3],
    extinction: f64,
    image: &mut [f32],
) -> Result<(), Error> {
    if !(extinction > 0.0 && extinction.is_finite()) {
        return Err(Error::InvalidCue);
    }
    let w = camera.size.width;
    for (i, px) in image.iter_mut().enumerate().take(w * camera.size.height) {
        let (row, col) = (i / w, i % w);
        let chord = crate::camera::box_chord(camera.pixel(row, col), camera.dir, dims);
        let v = paper_normalisation(*px as f64, extinction, chord).unwrap_or(0.0);
        if v.is_nan() || libm::fabs(v) > f32::MAX as f64 {
            return Err(Error::ImageOverflow { row, col });
        }
        *px = v as f32;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrals_match_quadrature() {
        let cues = [
            DepthCue::None,
            DepthCue::Linear {
                average: 0.7,
                slope: -0.02,
            },
            DepthCue::Exponential { extinction: 0.13 },
            DepthCue::Exponential { extinction: 0.0 },
            DepthCue::Exponential { extinction: 1e-300 },
            DepthCue::Taylor {
                extinction: 0.2,
                order: 5,
            },
        ];
        for cue in cues {
            let (t0, t1) = (-7.5, 11.25);
            let n = 20000;
            let h = (t1 - t0) / n as f64;
            let mid: f64 = (0..n)
                .map(|i| cue.weight(t0 + (i as f64 + 0.5) * h) * h)
                .sum();
            let exact = cue.integral(t0, t1);
            assert!(
                (mid - exact).abs() < 1e-6 * exact.abs().max(1.0),
                "{cue:?}: {mid} vs {exact}"
            );
        }
    }

    #[test]
    fn taylor_tends_to_exponential() {
        let t = 3.0;
        let e = DepthCue::Exponential { extinction: 0.1 }.weight(t);
        let mut last = f64::INFINITY;
        for order in 0..=8 {
            let err = (DepthCue::Taylor {
                extinction: 0.1,
                order,
            }
            .weight(t)
                - e)
                .abs();
            assert!(err < last);
            last = err;
        }
        assert!(last < 1e-9);
    }

    #[test]
    fn bad_parameters_are_errors() {
        for cue in [
            DepthCue::Exponential { extinction: -1.0 },
            DepthCue::Exponential {
                extinction: f64::NAN,
            },
            DepthCue::Taylor {
                extinction: 0.1,
                order: 9,
            },
            DepthCue::Linear {
                average: f64::INFINITY,
                slope: 0.0,
            },
        ] {
            assert_eq!(cue.validate(), Err(Error::InvalidCue));
        }
        assert!(paper_normalisation(1.0, 0.0, Some((0.0, 1.0))).is_none());
    }

    #[test]
    fn paper_normalise_refuses_what_f32_cannot_hold() {
        // R = 1e-307: 1 - beta_final ~ 1e-306, so a pixel of 50 normalises to ~1e307 (found by
        // tests/no_panic.rs; it used to be written as inf).
        let view = crate::camera::View::along([0.0, 0.0, 1.0]);
        let size = crate::camera::ImageSize {
            width: 3,
            height: 2,
        };
        let dims = [3, 2, 8];
        let cam = crate::camera::Camera::new(&view, size, dims).unwrap();
        let mut image = [0.0, 50.0, 1.0, 1.0, 1.0, 1.0];
        assert_eq!(
            paper_normalise(&cam, dims, 1e-307, &mut image),
            Err(Error::ImageOverflow { row: 0, col: 1 })
        );
        let mut image = [0.0, 50.0, 1.0, 1.0, 1.0, 1.0];
        paper_normalise(&cam, dims, 0.1, &mut image).unwrap();
        assert!(image.iter().all(|v| v.is_finite()));
    }
}
