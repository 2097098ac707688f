//! Gauss–Legendre quadrature on `[-1, 1]`, computed into caller-owned slices.
//!
//! The `n`-point rule `∫_{-1}^{1} f(x) dx ≈ Σ_i w_i f(x_i)` is exact for
//! polynomials of degree `≤ 2n - 1`. Its nodes `x_i` are the roots of the
//! Legendre polynomial `P_n` and its weights are
//!
//! ```text
//! w_i = 2 / ((1 - x_i²) · P_n'(x_i)²)
//! ```
//!
//! (Abramowitz & Stegun 25.4.29; DLMF §3.5(v)).
//!
//! # Method
//!
//! Each positive root is found by Newton's method on `P_n`, evaluated with the
//! three-term (Bonnet) recurrence `(k+1) P_{k+1} = (2k+1) x P_k - k P_{k-1}`,
//! with `P_n'(x) = n (P_{n-1} - x P_n) / ((1 - x)(1 + x))`. The starting guess is the
//! Tricomi asymptotic approximation
//!
//! ```text
//! x_i ≈ (1 - (n-1)/(8 n³)) · cos(π (i - 1/4) / (n + 1/2)),   i = 1..n,
//! ```
//!
//! which is accurate to `O(n⁻⁴)`, so Newton converges quadratically from the
//! first step and never jumps to a neighbouring root for `n ≤ 64`. Negative
//! nodes are the exact mirror images of the positive ones (so the rule is
//! exactly symmetric), and for odd `n` the middle node is exactly `0`.
//!
//! Weights are evaluated at the rounded node with `P_{n-1}` from the same
//! recurrence carried in double-double arithmetic (error-free transforms
//! with `fma`), and corrected to first order for the node's sub-ulp
//! residual, which matters near `±1` (see the code); they are accurate to a
//! few ulps *relative*, also for the smallest end weights.
//!
//! The rule is meant for plan-time work (kernel construction, tests); it costs
//! `O(n²)` flops and uses no allocation.

use core::f64::consts::PI;

/// Largest number of nodes supported by [`gauss_legendre`].
pub const MAX_GAUSS_LEGENDRE_NODES: usize = 64;

/// Errors returned by [`gauss_legendre`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QuadError {
    /// `n == 0` was requested.
    ZeroNodes,
    /// `n` exceeds [`MAX_GAUSS_LEGENDRE_NODES`].
    TooManyNodes {
        /// The requested number of nodes.
        requested: usize,
        /// The supported maximum.
        max: usize,
    },
    /// `nodes` or `weights` is shorter than `n`.
    BufferTooShort {
        /// The required length (`n`).
        needed: usize,
        /// Length of the `nodes` slice.
        nodes_len: usize,
        /// Length of the `weights` slice.
        weights_len: usize,
    },
}

impl core::fmt::Display for QuadError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            QuadError::ZeroNodes => write!(f, "Gauss-Legendre rule with zero nodes requested"),
            QuadError::TooManyNodes { requested, max } => write!(
                f,
                "Gauss-Legendre rule with {requested} nodes requested (maximum {max})"
            ),
            QuadError::BufferTooShort {
                needed,
                nodes_len,
                weights_len,
            } => write!(
                f,
                "Gauss-Legendre buffers too short: need {needed}, got nodes {nodes_len}, weights {weights_len}"
            ),
        }
    }
}

/// Returns `(P_n(x), P_{n-1}(x))` by the Bonnet recurrence (`n ≥ 1`).
fn legendre_pair(n: usize, x: f64) -> (f64, f64) {
    let mut p_prev = 1.0; // P_0
    let mut p = x; // P_1
    let mut k = 1usize;
    while k < n {
        let kf = k as f64;
        let p_next = ((2.0 * kf + 1.0) * x * p - kf * p_prev) / (kf + 1.0);
        p_prev = p;
        p = p_next;
        k += 1;
    }
    (p, p_prev)
}

/// Knuth's error-free sum: `a + b = s + e` exactly.
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// Error-free product via FMA: `a · b = p + e` exactly.
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, libm::fma(a, b, -p))
}

/// Double-double `a·b` (`a`, `b` as unevaluated sums hi + lo).
fn dd_mul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let (p, e) = two_prod(a.0, b.0);
    two_sum(p, e + (a.0 * b.1 + a.1 * b.0))
}

/// Double-double `a - b`.
fn dd_sub(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let (s, e) = two_sum(a.0, -b.0);
    two_sum(s, e + (a.1 - b.1))
}

/// Double-double `a / b` for a double `b`.
fn dd_div_f(a: (f64, f64), b: f64) -> (f64, f64) {
    let q = a.0 / b;
    let (p, e) = two_prod(q, b);
    two_sum(q, ((a.0 - p) - e + a.1) / b)
}

/// `(P_n(x), P_{n-1}(x))` by the Bonnet recurrence carried in double-double
/// arithmetic, so both are correct to about one rounding (the plain
/// recurrence accumulates ~`n·ε`, which the weights would square).
fn legendre_pair_accurate(n: usize, x: f64) -> (f64, f64) {
    let mut p_prev = (1.0, 0.0);
    let mut p = (x, 0.0);
    for k in 1..n {
        let kf = k as f64;
        let t = two_prod(2.0 * kf + 1.0, x);
        let num = dd_sub(dd_mul(t, p), dd_mul((kf, 0.0), p_prev));
        p_prev = p;
        p = dd_div_f(num, kf + 1.0);
    }
    (p.0 + p.1, p_prev.0 + p_prev.1)
}

/// Computes the `n`-point Gauss–Legendre rule on `[-1, 1]`.
///
/// On success `nodes[..n]` holds the nodes in increasing order and
/// `weights[..n]` the matching weights; entries past `n` are left untouched.
/// Nodes and weights are accurate to a few ulps (≲ 1e-15).
///
/// # Errors
///
/// [`QuadError::ZeroNodes`] if `n == 0`, [`QuadError::TooManyNodes`] if
/// `n > MAX_GAUSS_LEGENDRE_NODES`, and [`QuadError::BufferTooShort`] if either
/// slice is shorter than `n`. Nothing is written on error.
pub fn gauss_legendre(n: usize, nodes: &mut [f64], weights: &mut [f64]) -> Result<(), QuadError> {
    if n == 0 {
        return Err(QuadError::ZeroNodes);
    }
    if n > MAX_GAUSS_LEGENDRE_NODES {
        return Err(QuadError::TooManyNodes {
            requested: n,
            max: MAX_GAUSS_LEGENDRE_NODES,
        });
    }
    let (Some(nodes), Some(weights)) = (nodes.get_mut(..n), weights.get_mut(..n)) else {
        return Err(QuadError::BufferTooShort {
            needed: n,
            nodes_len: nodes.len(),
            weights_len: weights.len(),
        });
    };

    let nf = n as f64;
    let tricomi = 1.0 - (nf - 1.0) / (8.0 * nf * nf * nf);
    // Roots in (0, 1), largest first: i = 1..=n/2. For odd n the middle root
    // (i = (n+1)/2) is exactly zero and handled with the same formula below.
    let half = n.div_ceil(2);
    for i in 0..half {
        let x = if 2 * i + 1 == n {
            0.0
        } else {
            let theta = PI * (i as f64 + 0.75) / (nf + 0.5);
            let mut x = tricomi * libm::cos(theta);
            // Newton iteration; quadratic convergence from the O(n^-4) guess.
            for _ in 0..16 {
                let (p, p1) = legendre_pair(n, x);
                let dp = nf * (p1 - x * p) / ((1.0 - x) * (1.0 + x));
                let dx = p / dp;
                x -= dx;
                if libm::fabs(dx) <= 1e-17 {
                    break;
                }
            }
            x
        };
        // 1 - x² as (1 - x)(1 + x): `1 - x` is exact for x ∈ [½, 1], whereas
        // `x*x - 1` loses ~3 digits to cancellation at the end nodes.
        let one_minus_x2 = (1.0 - x) * (1.0 + x);
        let (p, p1) = legendre_pair_accurate(n, x);
        let dp = nf * (p1 - x * p) / one_minus_x2;
        // The weight is sensitive to the node near ±1:
        // d ln w / dx = -2x / (1 - x²) at a root (use the Legendre ODE,
        // P'' = 2x P' / (1 - x²)), which is ≈ -1400 for the end nodes of
        // n = 64, so a half-ulp node error would cost 1e-13 in w. Correct
        // to first order with the sub-ulp Newton residual δ = P_n / P_n'
        // (x* = x - δ): ln w(x*) = ln w(x) + 2x δ / (1 - x²).
        let delta = p / dp;
        let w = 2.0 / (one_minus_x2 * dp * dp) * (1.0 + 2.0 * x * delta / one_minus_x2);
        // i-th largest positive root goes to index n-1-i, its mirror to i.
        if let (Some(xp), Some(wp)) = (nodes.get_mut(n - 1 - i), weights.get_mut(n - 1 - i)) {
            *xp = x;
            *wp = w;
        }
        if let (Some(xm), Some(wm)) = (nodes.get_mut(i), weights.get_mut(i)) {
            *xm = -x;
            *wm = w;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    fn rule(
        n: usize,
    ) -> (
        [f64; MAX_GAUSS_LEGENDRE_NODES],
        [f64; MAX_GAUSS_LEGENDRE_NODES],
    ) {
        let mut x = [0.0; MAX_GAUSS_LEGENDRE_NODES];
        let mut w = [0.0; MAX_GAUSS_LEGENDRE_NODES];
        gauss_legendre(n, &mut x, &mut w).unwrap();
        (x, w)
    }

    /// Exact ∫_{-1}^{1} x^k dx.
    fn monomial_integral(k: usize) -> f64 {
        if k % 2 == 1 {
            0.0
        } else {
            2.0 / (k as f64 + 1.0)
        }
    }

    #[test]
    fn small_rules_match_closed_forms() {
        let (x, w) = rule(1);
        assert_eq!(x[0], 0.0);
        assert!((w[0] - 2.0).abs() < 1e-15);
        let (x, w) = rule(2);
        let r = 1.0 / 3.0f64.sqrt();
        assert!((x[0] + r).abs() < 2e-16 && (x[1] - r).abs() < 2e-16);
        assert!((w[0] - 1.0).abs() < 1e-15 && (w[1] - 1.0).abs() < 1e-15);
        let (x, w) = rule(3);
        let r = (0.6f64).sqrt();
        assert!((x[0] + r).abs() < 2e-16 && x[1] == 0.0 && (x[2] - r).abs() < 2e-16);
        assert!((w[0] - 5.0 / 9.0).abs() < 1e-15 && (w[1] - 8.0 / 9.0).abs() < 1e-15);
    }

    #[test]
    fn exact_for_degree_2n_minus_1() {
        for n in [
            1usize, 2, 3, 4, 5, 7, 8, 10, 13, 16, 20, 24, 31, 32, 40, 48, 57, 63, 64,
        ] {
            let (x, w) = rule(n);
            // Monomials x^k for k ≤ 2n-1: |x|^k ≤ 1, so the rounding error is
            // bounded by Σ|w| · eps = 2 eps per monomial.
            for k in 0..(2 * n) {
                let q: f64 = (0..n).map(|i| w[i] * x[i].powi(k as i32)).sum();
                let exact = monomial_integral(k);
                assert!(
                    (q - exact).abs() < 1e-14,
                    "n={n} k={k}: {q} vs {exact} (err {:e})",
                    q - exact
                );
            }
            // Legendre P_{2n-1} and P_{2n-2} (the hardest polynomials of the
            // exact degree range; they integrate to 0 for degree ≥ 1).
            for deg in [2 * n - 1, 2 * n - 2] {
                if deg == 0 {
                    continue;
                }
                let q: f64 = (0..n).map(|i| w[i] * legendre_pair(deg, x[i]).0).sum();
                assert!(q.abs() < 1e-14, "n={n} P_{deg}: {q:e}");
            }
            // One degree higher the rule is not exact: for x^{2n} the error
            // is exactly E_n = 2^{2n+1} (n!)^4 / ((2n+1) ((2n)!)^2)
            // (A&S 25.4.29). Checking it detects a rule of the wrong order
            // or with slightly wrong nodes/weights.
            if n <= 16 {
                let q: f64 = (0..n).map(|i| w[i] * x[i].powi(2 * n as i32)).sum();
                let fact = |m: usize| (1..=m).map(|k| k as f64).product::<f64>();
                let e_n = 2f64.powi(2 * n as i32 + 1) * fact(n).powi(4)
                    / ((2 * n + 1) as f64 * fact(2 * n).powi(2));
                let err = monomial_integral(2 * n) - q;
                assert!(e_n > 1e-12, "n={n}");
                assert!((err - e_n).abs() < 1e-14, "n={n}: {err:e} vs {e_n:e}");
            }
        }
    }

    #[test]
    fn weights_sum_to_two_nodes_symmetric_sorted_positive() {
        for n in 1..=MAX_GAUSS_LEGENDRE_NODES {
            let (x, w) = rule(n);
            let s: f64 = w[..n].iter().sum();
            assert!((s - 2.0).abs() < 1e-14, "n={n}: sum {s}");
            for i in 0..n {
                assert_eq!(x[i], -x[n - 1 - i], "n={n} i={i}");
                assert_eq!(w[i], w[n - 1 - i], "n={n} i={i}");
                assert!(w[i] > 0.0 && x[i].abs() < 1.0);
                if i + 1 < n {
                    assert!(x[i] < x[i + 1], "n={n} not increasing at {i}");
                }
                // Nodes are roots of P_n to working accuracy: the Newton
                // correction P_n / P_n' is below one ulp of the node.
                let (p, p1) = legendre_pair(n, x[i]);
                let xi = x[i];
                let dp = n as f64 * (xi * p - p1) / (xi * xi - 1.0);
                assert!((p / dp).abs() <= 1.2e-16, "n={n} i={i}: {:e}", p / dp);
            }
        }
    }

    #[test]
    fn known_64_point_values() {
        // Largest node and its weight of the 64-point rule (A&S Table 25.4
        // style reference, recomputed with 40-digit arithmetic).
        let (x, w) = rule(64);
        assert!((x[63] - 0.999_305_041_735_772_1).abs() < 2e-16, "{}", x[63]);
        assert!(
            (w[63] - 0.001_783_280_721_696_432_9).abs() < 1e-17,
            "{}",
            w[63]
        );
    }

    #[test]
    fn integrates_smooth_function() {
        // ∫_{-1}^{1} e^x dx = e - 1/e, reached to machine precision by n = 12.
        let (x, w) = rule(12);
        let q: f64 = (0..12).map(|i| w[i] * x[i].exp()).sum();
        let exact = core::f64::consts::E - 1.0 / core::f64::consts::E;
        assert!((q - exact).abs() < 1e-15, "{:e}", q - exact);
    }

    #[test]
    fn errors() {
        let mut x = [0.0; 8];
        let mut w = [0.0; 8];
        assert_eq!(gauss_legendre(0, &mut x, &mut w), Err(QuadError::ZeroNodes));
        assert_eq!(
            gauss_legendre(65, &mut x, &mut w),
            Err(QuadError::TooManyNodes {
                requested: 65,
                max: 64
            })
        );
        assert_eq!(
            gauss_legendre(9, &mut x, &mut w),
            Err(QuadError::BufferTooShort {
                needed: 9,
                nodes_len: 8,
                weights_len: 8
            })
        );
        let mut short = [0.0; 3];
        assert!(gauss_legendre(4, &mut x, &mut short).is_err());
        assert!(gauss_legendre(4, &mut short, &mut w).is_err());
        // Nothing written on error.
        assert!(x.iter().chain(w.iter()).all(|&v| v == 0.0));
        // Longer buffers are fine and their tail is untouched.
        let mut x = [7.0; 10];
        let mut w = [7.0; 10];
        gauss_legendre(4, &mut x, &mut w).unwrap();
        assert!(x[4..].iter().chain(w[4..].iter()).all(|&v| v == 7.0));
    }
}
