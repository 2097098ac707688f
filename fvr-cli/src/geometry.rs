//! Views from the command line: the up-hint rule, default image sizes, turntable orbits.

use crate::cli::fmt_vec;
use crate::failure::Failure;
use fvr_core::camera::{basis, projected_extent};
use fvr_core::{Error, View};

/// Below this sine of the angle between the view and y, the default up (0,1,0) is replaced
/// by (0,0,1). fvr-core itself only refuses exact parallels (1e-9); a view this close to y
/// would give an up vector that swings wildly with tiny changes of the view.
pub const NEAR_PARALLEL: f64 = 1e-6;

/// The default up hint.
pub const DEFAULT_UP: [f64; 3] = [0.0, 1.0, 0.0];
/// The default up hint for views along y.
pub const FALLBACK_UP: [f64; 3] = [0.0, 0.0, 1.0];

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = norm(v);
    [v[0] / n, v[1] / n, v[2] / n]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn nonzero(v: [f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite()) && norm(v) > 0.0 && norm(v).is_finite()
}

/// A view with the up hint decided, and a note when the default had to change.
#[derive(Clone, Debug, PartialEq)]
pub struct Resolved {
    pub view: View,
    pub note: Option<String>,
}

/// The view for `--view direction [--up up]`, checked as fvr-core will check it.
pub fn resolve(direction: [f64; 3], up: Option<[f64; 3]>) -> Result<Resolved, Failure> {
    if !nonzero(direction) {
        return Err(Failure::usage(format!(
            "--view {}: the view direction is zero",
            fmt_vec(direction)
        )));
    }
    let (up, note) = match up {
        Some(u) => {
            if !nonzero(u) {
                return Err(Failure::usage(format!(
                    "--up {}: the up vector is zero",
                    fmt_vec(u)
                )));
            }
            (u, None)
        }
        None => {
            let sin = norm(cross(unit(direction), DEFAULT_UP));
            if sin < NEAR_PARALLEL {
                let note = format!(
                    "the view is along y, so up is {} instead of the default {}",
                    fmt_vec(FALLBACK_UP),
                    fmt_vec(DEFAULT_UP)
                );
                (FALLBACK_UP, Some(note))
            } else {
                (DEFAULT_UP, None)
            }
        }
    };
    let view = View { direction, up };
    match basis(&view) {
        Ok(_) => Ok(Resolved { view, note }),
        Err(Error::UpParallelToView) => Err(Failure::usage(format!(
            "--up {}: the up vector is parallel to the view direction {}",
            fmt_vec(up),
            fmt_vec(direction)
        ))),
        Err(e) => Err(Failure::core(&format!("--view {}", fmt_vec(direction)), e)),
    }
}

/// `n` rounded up to an even number (and at least 2).
fn even(n: usize) -> usize {
    n.max(2).next_multiple_of(2)
}

/// The default image: the smallest even square covering the volume's projected box.
pub fn default_size(view: &View, dims: [usize; 3]) -> Result<usize, Failure> {
    let b = basis(view).map_err(|e| Failure::core("", e))?;
    let [eu, ev] = projected_extent(b.right, b.up, dims);
    Ok(even(eu.max(ev)))
}

/// The largest default size of any view: the box diagonal bounds every projected extent.
pub fn largest_default_size(dims: [usize; 3]) -> usize {
    let d = dims.map(|n| n as f64);
    let diag = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    even((diag - 1e-9).ceil() as usize)
}

/// A turntable orbit: the views of `frames` frames about `axis`.
#[derive(Debug)]
pub struct Orbit {
    pub views: Vec<View>,
    /// The start direction actually used (unit, perpendicular to the axis).
    pub start: [f64; 3],
}

/// The views of a turntable: frame k looks along the start direction turned by 360 k / N
/// degrees about the axis (right-handed), tilted by `elevation` degrees so that the camera sits
/// above the equator (the view then has a component along -axis). Up is `up` or the axis.
pub fn orbit(
    axis: [f64; 3],
    elevation: f64,
    start: Option<[f64; 3]>,
    frames: usize,
    up: Option<[f64; 3]>,
) -> Result<Orbit, Failure> {
    if frames == 0 {
        return Err(Failure::usage("--frames 0: at least one frame is needed"));
    }
    if frames > 100_000 {
        return Err(Failure::usage(format!(
            "--frames {frames}: at most 100000 frames"
        )));
    }
    if !nonzero(axis) {
        return Err(Failure::usage(format!(
            "--axis {}: the axis is zero",
            fmt_vec(axis)
        )));
    }
    if !(elevation.is_finite() && elevation.abs() < 90.0) {
        return Err(Failure::usage(format!(
            "--elevation {elevation}: it must be strictly between -90 and 90 degrees"
        )));
    }
    let a = unit(axis);
    let h0 = match start {
        Some(s) => {
            if !nonzero(s) {
                return Err(Failure::usage(format!(
                    "--view {}: the view direction is zero",
                    fmt_vec(s)
                )));
            }
            let u = unit(s);
            let d = dot(u, a);
            let h = [u[0] - d * a[0], u[1] - d * a[1], u[2] - d * a[2]];
            if norm(h) < NEAR_PARALLEL {
                return Err(Failure::usage(format!(
                    "--view {}: the start direction is parallel to the axis {}",
                    fmt_vec(s),
                    fmt_vec(axis)
                )));
            }
            unit(h)
        }
        None => {
            // The coordinate axis least aligned with the rotation axis (ties: x, then y, then z).
            let mut best = 0;
            for d in 1..3 {
                if a[d].abs() < a[best].abs() - 1e-12 {
                    best = d;
                }
            }
            let mut e = [0.0; 3];
            e[best] = 1.0;
            let d = dot(e, a);
            unit([e[0] - d * a[0], e[1] - d * a[1], e[2] - d * a[2]])
        }
    };
    let side = cross(a, h0);
    let (se, ce) = elevation.to_radians().sin_cos();
    let up = up.unwrap_or(axis);
    let mut views = Vec::with_capacity(frames);
    for k in 0..frames {
        let theta = std::f64::consts::TAU * k as f64 / frames as f64;
        let (s, c) = theta.sin_cos();
        let h = [0, 1, 2].map(|d| c * h0[d] + s * side[d]);
        let direction = [0, 1, 2].map(|d| ce * h[d] - se * a[d]);
        let view = View { direction, up };
        if basis(&view).is_err() {
            return Err(Failure::usage(format!(
                "--up {}: the up vector is parallel to the view of frame {k} ({})",
                fmt_vec(up),
                fmt_vec(direction)
            )));
        }
        views.push(view);
    }
    Ok(Orbit { views, start: h0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn up_rule() {
        let r = resolve([1.0, 0.0, 0.0], None).unwrap();
        assert_eq!((r.view.up, r.note), (DEFAULT_UP, None));
        let r = resolve([0.0, -3.0, 0.0], None).unwrap();
        assert_eq!(r.view.up, FALLBACK_UP);
        assert!(r.note.unwrap().contains("along y"));
        let r = resolve([1e-8, 1.0, 0.0], None).unwrap();
        assert_eq!(r.view.up, FALLBACK_UP);
        let r = resolve([1e-3, 1.0, 0.0], None).unwrap();
        assert_eq!(r.view.up, DEFAULT_UP);
        let e = resolve([0.0, 0.0, 0.0], None).unwrap_err();
        assert_eq!(e.message(), "--view 0,0,0: the view direction is zero");
        let e = resolve([0.0, 0.0, 1.0], Some([0.0, 0.0, -2.0])).unwrap_err();
        assert_eq!(
            e.message(),
            "--up 0,0,-2: the up vector is parallel to the view direction 0,0,1"
        );
        assert_eq!(e.code, 2);
        let e = resolve([0.0, 0.0, 1.0], Some([0.0; 3])).unwrap_err();
        assert!(e.message().contains("zero"));
    }

    #[test]
    fn sizes() {
        let v = View::along([0.0, 0.0, 1.0]);
        assert_eq!(default_size(&v, [30, 20, 10]).unwrap(), 30);
        assert_eq!(default_size(&v, [31, 20, 10]).unwrap(), 32);
        let v = View::along([1.0, 1.0, 1.0]);
        let s = default_size(&v, [32, 32, 32]).unwrap();
        assert!(s > 32 && s <= largest_default_size([32, 32, 32]), "{s}");
        assert_eq!(largest_default_size([3, 4, 0]), 6);
    }

    #[test]
    fn orbit_turns_about_the_axis() {
        let o = orbit([0.0, 0.0, 1.0], 0.0, None, 4, None).unwrap();
        assert_eq!(o.start, [1.0, 0.0, 0.0]);
        let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|d| (a[d] - b[d]).abs() < 1e-12);
        assert!(close(o.views[1].direction, [0.0, 1.0, 0.0]));
        assert!(close(o.views[2].direction, [-1.0, 0.0, 0.0]));
        assert_eq!(o.views[0].up, [0.0, 0.0, 1.0]);
        let o = orbit([0.0, 0.0, 1.0], 30.0, Some([0.0, 2.0, 5.0]), 1, None).unwrap();
        let d = o.views[0].direction;
        assert!(close(d, [0.0, 0.75f64.sqrt(), -0.5]), "{d:?}");
        assert!(orbit([0.0; 3], 0.0, None, 4, None).is_err());
        assert!(orbit([0.0, 0.0, 1.0], 90.0, None, 4, None).is_err());
        assert!(orbit([0.0, 0.0, 1.0], 0.0, None, 0, None).is_err());
        assert!(orbit([0.0, 0.0, 1.0], 0.0, Some([0.0, 0.0, 1.0]), 3, None).is_err());
        let e = orbit([0.0, 0.0, 1.0], 0.0, None, 4, Some([1.0, 0.0, 0.0])).unwrap_err();
        assert!(e.message().contains("frame 0"), "{e}");
    }
}
