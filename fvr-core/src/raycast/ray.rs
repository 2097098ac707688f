//! One ray: the integral of the emission along the chord `b + tV, t in [t0, t1]`, weighted by
//! the depth kernel, in the continuous form (paper eq. 5, by quadrature) or the discrete
//! front-to-back form (paper eqs. 1-3).
//!
//! In: the ray, the emission field g = interp(q - c), the background c, the opacity (constant
//! R, or a density field gamma). Out: the pixel value and the optical depth of the chord
//! `tau = ∫_{t0}^{t1} gamma` (so beta_final = exp(-tau)), and the number of field evaluations.
//!
//! - Homogeneous R (DESIGN section 2, t measured from the centre plane):
//!   `I = ∫ g exp(-R t) dt + c ∫ exp(-R t) dt`, the second term in closed form.
//! - Density gamma: `I = ∫ (g + c) exp(-∫_{t0}^{t} gamma) dt` (the paper's eq. 5 with t from
//!   the entry point), all numerically.

use super::field::{AnyField as Field, Emission};
use super::rules::{Rules, MAX_KINK_DEPTH, MAX_NODES};

/// What absorbs along the ray.
#[derive(Clone, Copy)]
pub enum Absorber<'a> {
    /// gamma = R everywhere; weights exp(-R t) with t from the centre plane.
    Constant(f64),
    /// gamma(x), interpolated; weights exp(-∫ from the entry point).
    Field(&'a Field<'a>),
}

/// The density at `p`, clamped at zero. A spline through samples >= 0 can still dip below
/// zero next to a sharp edge; a negative density would amplify the light behind it
/// (transmittance above 1), which no medium does. Where the clamp acts, the piece is no
/// longer a polynomial and the Gauss rule converges algebraically there, not exponentially.
#[inline(always)]
fn absorption(gamma: f64) -> f64 {
    gamma.max(0.0)
}

/// The geometry of one ray restricted to the box.
#[derive(Clone, Copy, Debug)]
pub struct Chord {
    /// Image-plane point b.
    pub b: [f64; 3],
    /// Unit direction V.
    pub dir: [f64; 3],
    /// Entry depth.
    pub t0: f64,
    /// Exit depth.
    pub t1: f64,
}

impl Chord {
    #[inline(always)]
    fn at(&self, t: f64) -> [f64; 3] {
        [
            self.b[0] + t * self.dir[0],
            self.b[1] + t * self.dir[1],
            self.b[2] + t * self.dir[2],
        ]
    }
}

/// The result for one ray.
#[derive(Clone, Copy, Debug, Default)]
pub struct RayValue {
    /// The composited value.
    pub value: f64,
    /// Optical depth of the chord (beta_final = exp(-depth)).
    pub depth: f64,
    /// Field evaluations made (emission and density counted separately).
    pub evaluations: u64,
}

/// `∫_0^L exp(-R s) ds`, with the R -> 0 limit taken exactly.
fn box_weight(r: f64, len: f64) -> f64 {
    if r == 0.0 {
        len
    } else {
        -libm::expm1(-r * len) / r
    }
}

/// The continuous form: the chord is cut at every crossing of a grid plane (where the
/// interpolant's polynomial pieces meet), and each piece is integrated by the Gauss-Legendre
/// rule that [`Rules::choose`] picks for its length and the bound `omega`.
pub fn continuous(
    chord: &Chord,
    dims: [usize; 3],
    emission: &Emission,
    absorber: Absorber,
    background: f64,
    rules: &Rules,
    omega: f64,
) -> RayValue {
    let Chord { b, dir, t0, t1 } = *chord;
    // Grid coordinate u_d(t) = b_d + (n_d - 1)/2 + t V_d; knots at integer u_d.
    let mut k = [0.0f64; 3];
    let mut next = [f64::INFINITY; 3];
    let mut base = [0.0f64; 3];
    let mut sign = [0.0f64; 3];
    for d in 0..3 {
        if dir[d] != 0.0 {
            base[d] = b[d] + (dims[d] as f64 - 1.0) * 0.5;
            let u0 = base[d] + t0 * dir[d];
            sign[d] = if dir[d] > 0.0 { 1.0 } else { -1.0 };
            k[d] = if dir[d] > 0.0 {
                libm::floor(u0) + 1.0
            } else {
                libm::ceil(u0) - 1.0
            };
            next[d] = (k[d] - base[d]) / dir[d];
        }
    }
    let mut out = RayValue::default();
    let mut acc = 0.0;
    // Optical depth from the entry point (density only).
    let mut tau = 0.0;
    let (rate, field) = match absorber {
        Absorber::Constant(r) => (r, None),
        Absorber::Field(f) => (0.0, Some(f)),
    };
    let mut a = t0;
    while a < t1 {
        let e = next[0].min(next[1]).min(next[2]).min(t1);
        let h = e - a;
        if h > 1e-12 {
            let (parts, m) = rules.choose(h, omega);
            let hp = h / parts as f64;
            let (nodes, weights) = (rules.nodes(m), rules.weights(m));
            for part in 0..parts {
                let start = a + part as f64 * hp;
                let half = 0.5 * hp;
                match field {
                    None => {
                        for i in 0..m {
                            let t = start + half * (nodes[i] + 1.0);
                            let g = emission.value(chord.at(t));
                            acc += half * weights[i] * g * libm::exp(-rate * (t - t0));
                        }
                        out.evaluations += m as u64;
                    }
                    Some(gamma) => {
                        let along = Along {
                            chord,
                            emission,
                            gamma,
                            background,
                            rules,
                        };
                        along.part(start, hp, m, &mut acc, &mut tau, &mut out.evaluations);
                    }
                }
            }
        }
        // Step every axis whose crossing was reached.
        for d in 0..3 {
            if next[d] <= e {
                k[d] += sign[d];
                next[d] = (k[d] - base[d]) / dir[d];
            }
        }
        a = e;
    }
    finish(out, acc, tau, absorber, background, t0, t1)
}

/// What one part of a chord through a density needs.
struct Along<'a, 'b> {
    chord: &'b Chord,
    emission: &'b Emission<'a>,
    gamma: &'b Field<'a>,
    background: f64,
    rules: &'b Rules,
}

impl Along<'_, '_> {
    /// The part `[start, start + len]` with the m-point rule: adds its composited emission
    /// `∫ (g + c) exp(-tau(t))` to `acc` and its optical depth to `tau`. The rule is exact to
    /// the tolerance only where the clamped density is smooth, so a part whose density
    /// changes sign (the clamp's corner is inside) is halved, front half first
    /// (tau accumulates front to back), at most `rules.kink_depth()` times.
    fn part(&self, start: f64, len: f64, m: usize, acc: &mut f64, tau: &mut f64, evals: &mut u64) {
        let (nodes, weights) = (self.rules.nodes(m), self.rules.weights(m));
        // Depth-first, one pending back half per level: kink_depth + 1 entries at most.
        let mut pending = [(0.0f64, 0.0f64, 0usize); MAX_KINK_DEPTH + 1];
        pending[0] = (start, len, 0);
        let mut count = 1;
        while count > 0 {
            count -= 1;
            let (a, h, depth) = pending[count];
            let half = 0.5 * h;
            let mut gam = [0.0f64; MAX_NODES];
            let mut em = [0.0f64; MAX_NODES];
            for i in 0..m {
                let p = self.chord.at(a + half * (nodes[i] + 1.0));
                em[i] = self.emission.value(p) + self.background;
                gam[i] = self.gamma.value(p);
            }
            *evals += 2 * m as u64;
            let corner = self.rules.changes_sign(m, &gam);
            if corner && depth < self.rules.kink_depth() && count + 2 <= pending.len() {
                pending[count] = (a + half, half, depth + 1);
                pending[count + 1] = (a, half, depth + 1);
                count += 2;
                continue;
            }
            for g in &mut gam[..m] {
                *g = absorption(*g);
            }
            let mut through = 0.0;
            for i in 0..m {
                let row = self.rules.integration_row(m, i);
                let mut inner = 0.0;
                for j in 0..m {
                    inner += row[j] * gam[j];
                }
                let trans = libm::exp(-(*tau + half * inner));
                *acc += half * weights[i] * em[i] * trans;
                through += weights[i] * gam[i];
            }
            *tau += half * through;
        }
    }
}

/// The discrete form (eqs. 2-3): `n = ceil(L / step)` samples at the midpoints of equal
/// slabs of `dt = L / n <= step`; `p_k = g_k dt`, `beta_k = exp(-gamma_k dt)`,
/// `p_out = p_in + p_k beta_in`, `beta_out = beta_in beta_k`.
pub fn discrete(
    chord: &Chord,
    emission: &Emission,
    absorber: Absorber,
    background: f64,
    step: f64,
) -> RayValue {
    let (t0, t1) = (chord.t0, chord.t1);
    let len = t1 - t0;
    let n = libm::ceil(len / step).max(1.0) as usize;
    let dt = len / n as f64;
    let mut out = RayValue::default();
    let mut p = 0.0;
    let mut beta_in = 1.0;
    let mut tau = 0.0;
    match absorber {
        Absorber::Constant(r) => {
            let beta_k = libm::exp(-r * dt);
            for k in 0..n {
                let t = t0 + (k as f64 + 0.5) * dt;
                p += emission.value(chord.at(t)) * dt * beta_in;
                beta_in *= beta_k;
            }
            out.evaluations = n as u64;
        }
        Absorber::Field(gamma) => {
            for k in 0..n {
                let x = chord.at(t0 + (k as f64 + 0.5) * dt);
                let g = emission.value(x) + background;
                let gk = absorption(gamma.value(x)) * dt;
                p += g * dt * beta_in;
                beta_in *= libm::exp(-gk);
                tau += gk;
            }
            out.evaluations = 2 * n as u64;
        }
    }
    finish(out, p, tau, absorber, background, t0, t1)
}

/// Adds the centre-plane factor and the analytic box term (homogeneous), or takes the
/// accumulated value as it is (density).
fn finish(
    mut out: RayValue,
    acc: f64,
    tau: f64,
    absorber: Absorber,
    background: f64,
    t0: f64,
    t1: f64,
) -> RayValue {
    match absorber {
        Absorber::Constant(r) => {
            let len = t1 - t0;
            out.value = libm::exp(-r * t0) * (acc + background * box_weight(r, len));
            out.depth = r * len;
        }
        Absorber::Field(_) => {
            out.value = acc;
            out.depth = tau;
        }
    }
    out
}
