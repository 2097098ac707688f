//! How an image weights depth and light: `--cue`, `--extinction`, `--linear`, `--paper-width`,
//! `--normalise` and `--light` resolved into fvr-core's [`DepthCue`] and [`Light`].
//!
//! Everything here is checked before any file is read, and every mistake is one line that
//! names the flag. The rules:
//!
//! - `--extinction R` alone means `--cue exp`; `--cue exp`, `exp-paper` and `taylor:N` need it.
//! - `--cue linear` is the paper's first-order term `1 - R t` (give `--extinction R`), or
//!   Totsuka and Levoy's `C_avg + C_cue t` (give `--linear C_AVG,C_CUE`), not both.
//! - The plan is made for the strongest exponential cue it will render
//!   ([`Look::plan_extinction`]): for `--cue exp` that is R, since the kernel width it needs
//!   grows with R (DESIGN section 4); the other cues use the plain kernel (the paper's route
//!   widens it itself, the jets of the Taylor and linear cues have its width).
//! - `--normalise` is the paper's `p / (1 - beta_final)` ([`fvr_core::cue::paper_normalise`]):
//!   defined for the exponential cue and its Taylor approximations with R > 0.

use crate::cli::{fmt_vec, Cue, LookOpts};
use crate::failure::Failure;
use fvr_core::kernel::jet::MAX_ORDER;
use fvr_core::kernel::table::MAX_WIDTH;
use fvr_core::{DepthCue, Light};

/// Shading's default weight of the unshaded emission.
pub const DEFAULT_AMBIENT: f64 = 0.4;
/// Shading's default weight of the gradient term.
pub const DEFAULT_DIFFUSE: f64 = 0.6;
/// The paper's route: taps per axis of the widened filter by default.
pub const DEFAULT_PAPER_WIDTH: usize = MAX_WIDTH;

/// A resolved depth cue and light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    pub cue: DepthCue,
    pub light: Option<Light>,
    /// `--normalise`: the extinction R > 0 to normalise with.
    pub normalise: Option<f64>,
}

impl Default for Look {
    fn default() -> Self {
        Look {
            cue: DepthCue::None,
            light: None,
            normalise: None,
        }
    }
}

impl Look {
    /// The `max_extinction` to plan for.
    pub fn plan_extinction(&self) -> f64 {
        match self.cue {
            DepthCue::Exponential { extinction } => extinction,
            _ => 0.0,
        }
    }

    /// Whether the plan may narrow its z (or y and z) axis (`PlanRequest::narrow_axes`): not
    /// for linear and Taylor cues whose higher orders contribute (a slope, or an order from 1
    /// with R > 0), which need the full width; their order 0 alone is the plain view.
    pub fn plan_narrow_axes(&self) -> bool {
        match self.cue {
            DepthCue::Linear { slope, .. } => slope == 0.0,
            DepthCue::Taylor { extinction, order } => order == 0 || extinction == 0.0,
            _ => true,
        }
    }

    /// The cue's name as the command line spells it.
    pub fn name(&self) -> &'static str {
        match self.cue {
            DepthCue::None => "none",
            DepthCue::Linear { .. } => "linear",
            DepthCue::Exponential { .. } => "exp",
            DepthCue::ExponentialConvolved { .. } => "exp-paper",
            DepthCue::Taylor { .. } => "taylor",
        }
    }

    /// R, for the cues that have one (the linear cue has one when given as `1 - R t`).
    pub fn extinction(&self) -> Option<f64> {
        match self.cue {
            DepthCue::None => None,
            DepthCue::Linear { average, slope } => (average == 1.0).then_some(-slope),
            c => Some(c.extinction()),
        }
    }

    /// A one-line description of the weight, e.g. `exp(-0.1 t)`.
    pub fn weight_text(&self) -> String {
        let n = crate::report::num;
        match self.cue {
            DepthCue::None => "w = 1 (X-ray projection)".into(),
            DepthCue::Linear { average, slope } => {
                format!("w = {} + {} t", n(average), n(slope))
            }
            DepthCue::Exponential { extinction } => format!("w = exp(-{} t)", n(extinction)),
            DepthCue::ExponentialConvolved { extinction, width } => format!(
                "w = exp(-{} t) by the widened filter B*H, {width} taps per axis",
                n(extinction)
            ),
            DepthCue::Taylor { extinction, order } => format!(
                "w = order-{order} Taylor polynomial of exp(-{} t)",
                n(extinction)
            ),
        }
    }
}

/// Resolves and checks the options.
pub fn resolve(o: &LookOpts) -> Result<Look, Failure> {
    let u = |m: String| Err(Failure::usage(m));
    let cue = o.cue.unwrap_or(if o.extinction.is_some() {
        Cue::Exp
    } else {
        Cue::None
    });
    let spelled = match cue {
        Cue::None => "none".to_string(),
        Cue::Linear => "linear".into(),
        Cue::Exp => "exp".into(),
        Cue::ExpPaper => "exp-paper".into(),
        Cue::Taylor(n) => format!("taylor:{n}"),
    };
    if o.linear.is_some() && cue != Cue::Linear {
        return u(format!(
            "--linear applies to --cue linear, not --cue {spelled}"
        ));
    }
    if o.paper_width.is_some() && cue != Cue::ExpPaper {
        return u(format!(
            "--paper-width applies to --cue exp-paper, not --cue {spelled}"
        ));
    }
    let need_r = || -> Result<f64, Failure> {
        o.extinction.ok_or_else(|| {
            Failure::usage(format!(
                "--cue {spelled} needs --extinction R (per voxel, R >= 0)"
            ))
        })
    };
    let cue = match cue {
        Cue::None => {
            if let Some(r) = o.extinction {
                return u(format!(
                    "--extinction {r} has no effect with --cue none; use --cue exp (or leave \
                     --cue out)"
                ));
            }
            DepthCue::None
        }
        Cue::Exp => DepthCue::Exponential {
            extinction: need_r()?,
        },
        Cue::ExpPaper => {
            let width = o.paper_width.unwrap_or(DEFAULT_PAPER_WIDTH);
            if !(1..=MAX_WIDTH).contains(&width) {
                return u(format!(
                    "--paper-width {width}: the widened filter has 1 to {MAX_WIDTH} taps per axis"
                ));
            }
            DepthCue::ExponentialConvolved {
                extinction: need_r()?,
                width,
            }
        }
        Cue::Taylor(n) => {
            if n as usize > MAX_ORDER {
                return u(format!(
                    "--cue taylor:{n}: the order must be from 0 to {MAX_ORDER}"
                ));
            }
            DepthCue::Taylor {
                extinction: need_r()?,
                order: n as usize,
            }
        }
        Cue::Linear => match (o.extinction, o.linear) {
            (Some(r), None) => DepthCue::Linear {
                average: 1.0,
                slope: -r,
            },
            (None, Some([a, b])) => DepthCue::Linear {
                average: a,
                slope: b,
            },
            (None, None) => {
                return u(
                    "--cue linear needs --extinction R (w = 1 - R t) or --linear \
                          C_AVG,C_CUE (w = C_avg + C_cue t)"
                        .into(),
                )
            }
            (Some(_), Some(_)) => {
                return u(
                    "--cue linear takes --extinction R (w = 1 - R t) or --linear \
                          C_AVG,C_CUE, not both"
                        .into(),
                )
            }
        },
    };
    if cue.validate().is_err() {
        // The parsers above rule this out; say what fvr-core refused all the same.
        return u(format!("the depth cue {cue:?} is out of range"));
    }
    let normalise = if o.normalise {
        let r = match cue {
            DepthCue::Exponential { extinction }
            | DepthCue::ExponentialConvolved { extinction, .. }
            | DepthCue::Taylor { extinction, .. } => extinction,
            _ => 0.0,
        };
        if r <= 0.0 {
            return u(
                "--normalise divides by the opacity 1 - exp(-R L) of each ray, which \
                      needs an extinction R > 0 (--cue exp, exp-paper or taylor:N with \
                      --extinction R)"
                    .into(),
            );
        }
        Some(r)
    } else {
        None
    };
    let light = match o.light {
        None => None,
        Some(d) => {
            let l = Light {
                direction: d,
                ambient: o.ambient.unwrap_or(DEFAULT_AMBIENT),
                diffuse: o.diffuse.unwrap_or(DEFAULT_DIFFUSE),
            };
            if l.unit().is_err() {
                return u(format!(
                    "--light {}: the light direction is zero",
                    fmt_vec(d)
                ));
            }
            Some(l)
        }
    };
    Ok(Look {
        cue,
        light,
        normalise,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(cue: Option<Cue>, r: Option<f64>) -> LookOpts {
        LookOpts {
            cue,
            extinction: r,
            ..LookOpts::default()
        }
    }

    #[test]
    fn rules() {
        let l = resolve(&opts(None, Some(0.1))).unwrap();
        assert_eq!(l.cue, DepthCue::Exponential { extinction: 0.1 });
        assert_eq!(l.plan_extinction(), 0.1);
        let l = resolve(&opts(None, None)).unwrap();
        assert_eq!(l, Look::default());
        let l = resolve(&opts(Some(Cue::Linear), Some(0.05))).unwrap();
        assert_eq!(
            l.cue,
            DepthCue::Linear {
                average: 1.0,
                slope: -0.05
            }
        );
        assert_eq!((l.plan_extinction(), l.extinction()), (0.0, Some(0.05)));
        let l = resolve(&opts(Some(Cue::ExpPaper), Some(0.2))).unwrap();
        assert_eq!(
            l.cue,
            DepthCue::ExponentialConvolved {
                extinction: 0.2,
                width: 16
            }
        );
        for (o, want) in [
            (opts(Some(Cue::Exp), None), "--cue exp needs --extinction"),
            (opts(Some(Cue::Taylor(2)), None), "taylor:2 needs"),
            (opts(Some(Cue::Taylor(9)), Some(0.1)), "from 0 to 8"),
            (opts(Some(Cue::None), Some(0.1)), "no effect"),
            (opts(Some(Cue::Linear), None), "--cue linear needs"),
            (
                LookOpts {
                    linear: Some([1.0, 0.1]),
                    ..opts(Some(Cue::Linear), Some(0.1))
                },
                "not both",
            ),
            (
                LookOpts {
                    linear: Some([1.0, 0.1]),
                    ..opts(None, None)
                },
                "--linear applies",
            ),
            (
                LookOpts {
                    paper_width: Some(20),
                    ..opts(Some(Cue::ExpPaper), Some(0.1))
                },
                "1 to 16",
            ),
            (
                LookOpts {
                    normalise: true,
                    ..opts(None, None)
                },
                "R > 0",
            ),
            (
                LookOpts {
                    normalise: true,
                    ..opts(Some(Cue::Exp), Some(0.0))
                },
                "R > 0",
            ),
            (
                LookOpts {
                    light: Some([0.0; 3]),
                    ..opts(None, None)
                },
                "light direction is zero",
            ),
        ] {
            let e = resolve(&o).unwrap_err();
            assert_eq!(e.code, 2);
            assert!(e.message().contains(want), "{want}: {e}");
        }
        let l = resolve(&LookOpts {
            light: Some([0.0, 0.0, -1.0]),
            ambient: Some(0.2),
            ..opts(None, None)
        })
        .unwrap();
        assert_eq!(
            l.light,
            Some(Light {
                direction: [0.0, 0.0, -1.0],
                ambient: 0.2,
                diffuse: DEFAULT_DIFFUSE
            })
        );
    }
}
