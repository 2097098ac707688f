//! Quadrature rules for the continuous form (paper eq. 5): Gauss-Legendre rules of 1 to
//! [`MAX_NODES`] points, the a-priori choice of the rule for one sub-interval, and the
//! integration matrices that give the optical depth `∫ gamma` at every node.
//!
//! In: a tolerance, the bandwidth of the integrand. Out: per sub-interval of length h, the
//! fewest nodes m whose Gauss-Legendre remainder bound
//!
//! ```text
//! e(m, x) = x^(2m) (m!)^4 / ((2m+1) ((2m)!)^3),   x = h * omega
//! ```
//!
//! is below the tolerance, where omega bounds the integrand's derivatives
//! (`|f^(k)| <= omega^k max|f|`): `2 pi kappa + R` for a band-limited interpolant of
//! bandwidth kappa cycles per unit t, weighted by `exp(-R t)`. Longer sub-intervals are split.

use crate::kernel::quadrature::gauss_legendre;

/// The largest rule used.
pub const MAX_NODES: usize = 12;

/// Gauss-Legendre rules on [-1, 1] with m = 1..=MAX_NODES nodes, the largest `x = h omega`
/// each may take for a tolerance, and (optionally) the integration matrices
/// `s[m][i][j] = ∫_{-1}^{x_i} l_j(s) ds` of the Lagrange basis on the nodes.
pub struct Rules {
    nodes: [[f64; MAX_NODES]; MAX_NODES],
    weights: [[f64; MAX_NODES]; MAX_NODES],
    reach: [f64; MAX_NODES],
    integ: [[[f64; MAX_NODES]; MAX_NODES]; MAX_NODES],
    /// Smallest m allowed (2 for trilinear: it makes the R = 0 cubic pieces exact).
    min_nodes: usize,
    /// Halvings of a part that holds a clamped density's corner.
    kink_depth: usize,
    /// Per m: the m-node interpolant's Lagrange weights at the ends and between the nodes
    /// (m + 1 points), where a density can change sign unseen by the nodes themselves.
    between: [[[f64; MAX_NODES]; MAX_NODES + 1]; MAX_NODES],
}

/// The remainder bound e(m, x), in logs to avoid overflow.
fn log_bound(m: usize, x: f64) -> f64 {
    let lf = |k: usize| (1..=k).map(|i| libm::log(i as f64)).sum::<f64>();
    2.0 * m as f64 * libm::log(x) + 4.0 * lf(m) - libm::log(2.0 * m as f64 + 1.0) - 3.0 * lf(2 * m)
}

/// The largest `x = h omega` the biggest rule serves at `tolerance`: a sub-interval with a
/// larger x is split into `ceil(x / reach)` parts.
pub fn top_reach(tolerance: f64) -> f64 {
    let lx = (libm::log(tolerance) - log_bound(MAX_NODES, 1.0)) / (2.0 * MAX_NODES as f64);
    libm::exp(lx)
}

impl Rules {
    /// Rules for `tolerance` (relative, per sub-interval), with at least `min_nodes` nodes, and
    /// integration matrices when `with_integration` (needed only for a density gamma(x)).
    pub fn new(tolerance: f64, min_nodes: usize, with_integration: bool) -> Rules {
        let mut r = Rules {
            nodes: [[0.0; MAX_NODES]; MAX_NODES],
            weights: [[0.0; MAX_NODES]; MAX_NODES],
            reach: [0.0; MAX_NODES],
            integ: [[[0.0; MAX_NODES]; MAX_NODES]; MAX_NODES],
            between: [[[0.0; MAX_NODES]; MAX_NODES + 1]; MAX_NODES],
            min_nodes: min_nodes.clamp(1, MAX_NODES),
            kink_depth: kink_depth(tolerance),
        };
        let target = libm::log(tolerance);
        for m in 1..=MAX_NODES {
            let (x, w) = (&mut r.nodes[m - 1], &mut r.weights[m - 1]);
            // m <= 64 and the slices have MAX_NODES >= m entries: this cannot fail.
            let _ = gauss_legendre(m, x, w);
            // Largest x with e(m, x) <= tolerance: e is monotone in x.
            let lx = (target - log_bound(m, 1.0)) / (2.0 * m as f64);
            r.reach[m - 1] = libm::exp(lx);
        }
        if with_integration {
            for m in 1..=MAX_NODES {
                let (x, w) = (r.nodes[m - 1], r.weights[m - 1]);
                for i in 0..m {
                    let half = 0.5 * (x[i] + 1.0);
                    for j in 0..m {
                        // ∫_{-1}^{x_i} l_j by the same m-point rule mapped on [-1, x_i]:
                        // exact, since l_j has degree m - 1.
                        let mut s = 0.0;
                        for k in 0..m {
                            let p = -1.0 + half * (x[k] + 1.0);
                            s += w[k] * lagrange(&x[..m], j, p);
                        }
                        r.integ[m - 1][i][j] = half * s;
                    }
                }
                for k in 0..=m {
                    let p = match k {
                        0 => -1.0,
                        k if k == m => 1.0,
                        k => 0.5 * (x[k - 1] + x[k]),
                    };
                    for j in 0..m {
                        r.between[m - 1][k][j] = lagrange(&x[..m], j, p);
                    }
                }
            }
        }
        r
    }

    /// The rule for a sub-interval of length `h` with bound `omega`: `(pieces, m)`, the number
    /// of equal parts to split it into and the nodes for each part.
    #[inline]
    pub fn choose(&self, h: f64, omega: f64) -> (usize, usize) {
        let x = h * omega;
        let top = self.reach[MAX_NODES - 1];
        let pieces = if x > top {
            libm::ceil(x / top) as usize
        } else {
            1
        };
        let x = x / pieces as f64;
        let mut m = self.min_nodes;
        while m < MAX_NODES && x > self.reach[m - 1] {
            m += 1;
        }
        (pieces, m)
    }

    /// How many times a sub-interval that holds a kink of the integrand is halved (see
    /// [`kink_depth`]).
    #[inline]
    pub fn kink_depth(&self) -> usize {
        self.kink_depth
    }

    /// Whether the m-node interpolant of `values` changes sign over [-1, 1], judged at the
    /// nodes, the ends and the midpoints between nodes.
    pub fn changes_sign(&self, m: usize, values: &[f64]) -> bool {
        let (mut below, mut above) = (false, false);
        for &v in &values[..m] {
            below |= v < 0.0;
            above |= v > 0.0;
        }
        for row in &self.between[m - 1][..=m] {
            let v: f64 = row[..m].iter().zip(values).map(|(l, v)| l * v).sum();
            below |= v < 0.0;
            above |= v > 0.0;
        }
        below && above
    }

    /// Nodes of the m-point rule on [-1, 1].
    #[inline]
    pub fn nodes(&self, m: usize) -> &[f64] {
        &self.nodes[m - 1][..m]
    }

    /// Weights of the m-point rule.
    #[inline]
    pub fn weights(&self, m: usize) -> &[f64] {
        &self.weights[m - 1][..m]
    }

    /// Row i of the m-point integration matrix.
    #[inline]
    pub fn integration_row(&self, m: usize, i: usize) -> &[f64] {
        &self.integ[m - 1][i][..m]
    }
}

/// Deepest bisection of a sub-interval that holds a kink (a clamped density's zero): 16 levels
/// at most, so a kink ends in a part of length h / 2^depth <= 1/65536 voxel.
pub const MAX_KINK_DEPTH: usize = 16;

/// Halvings that bring a kink's error under `tolerance`. A Gauss rule on a part of length h
/// across a slope break s errs by about s h^2 (the rule cannot follow the corner), and the
/// parts before the one holding the kink are smooth and exact to the tolerance; so h =
/// 2^-depth voxel with 4^-depth <= tolerance / 10 suffices.
fn kink_depth(tolerance: f64) -> usize {
    let t = if tolerance > 0.0 { tolerance } else { 1e-300 };
    let d = libm::ceil(libm::log(10.0 / t) / libm::log(4.0));
    if d.is_nan() || d < 1.0 {
        1
    } else if d > MAX_KINK_DEPTH as f64 {
        MAX_KINK_DEPTH
    } else {
        d as usize
    }
}

/// The Lagrange basis polynomial j of `nodes`, at p.
fn lagrange(nodes: &[f64], j: usize, p: f64) -> f64 {
    let mut v = 1.0;
    for (k, &xk) in nodes.iter().enumerate() {
        if k != j {
            v *= (p - xk) / (nodes[j] - xk);
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chosen_rule_meets_the_bound_on_a_band_limited_integrand() {
        // ∫_0^h cos(omega t) dt for the worst frequency: the chosen rule is within tolerance.
        for tol in [1e-3, 1e-6, 1e-9] {
            let rules = Rules::new(tol, 1, false);
            for &(h, omega) in &[(1.0, 3.0), (1.7, 9.0), (0.3, 2.0), (5.0, 20.0)] {
                let (pieces, m) = rules.choose(h, omega);
                let hp = h / pieces as f64;
                let mut s = 0.0;
                for p in 0..pieces {
                    let a = p as f64 * hp;
                    for (x, w) in rules.nodes(m).iter().zip(rules.weights(m)) {
                        s += 0.5 * hp * w * libm::cos(omega * (a + 0.5 * hp * (x + 1.0)));
                    }
                }
                let exact = libm::sin(omega * h) / omega;
                assert!(
                    (s - exact).abs() <= tol * h,
                    "tol {tol} h {h} omega {omega}: m {m}"
                );
            }
        }
    }

    #[test]
    fn integration_matrix_integrates_polynomials() {
        let rules = Rules::new(1e-6, 1, true);
        for m in 1..=MAX_NODES {
            let x = rules.nodes(m);
            // f(s) = s^(m-1): ∫_{-1}^{x_i} = (x_i^m - (-1)^m) / m.
            for i in 0..m {
                let row = rules.integration_row(m, i);
                let got: f64 = (0..m)
                    .map(|j| row[j] * libm::pow(x[j], (m - 1) as f64))
                    .sum();
                let want = (libm::pow(x[i], m as f64) - libm::pow(-1.0, m as f64)) / m as f64;
                assert!((got - want).abs() < 1e-12, "m {m} i {i}: {got} vs {want}");
            }
        }
    }
}
