//! Prolate spheroidal wave function of order zero, `ψ₀(x; c)` on `[-1, 1]`.
//!
//! # Definition
//!
//! For a bandwidth parameter `c > 0`, `ψ₀` is the even, bounded solution of
//! the prolate differential equation
//!
//! ```text
//! -d/dx[(1 - x²) dψ/dx] + c² x² ψ = χ ψ,      x ∈ [-1, 1],
//! ```
//!
//! with the smallest eigenvalue `χ = χ₀(c)` (Flammer's `λ₀₀`, tabulated in
//! Abramowitz & Stegun Table 21.1; DLMF §30.3 writes `λ⁰₀(c²) = χ₀ - c²`).
//! The same function is the top eigenfunction of the band-limited Fourier
//! integral operator (Slepian & Pollak 1961):
//!
//! ```text
//! ∫_{-1}^{1} e^{i c x t} ψ₀(t) dt = λ₀ ψ₀(x),     λ₀ > 0 real,
//! ```
//!
//! so for `|ξ| ≤ c` the Fourier transform of the kernel `ψ₀·1_{[-1,1]}` is
//! known in closed form, `λ₀ ψ₀(ξ/c)` ([`Pswf0::fourier_transform`]); this is
//! what gridding needs for its deapodisation (correction) factors.
//! Here `ψ₀` is normalised by `ψ₀(0) = 1`, which is also its maximum on
//! `[-1, 1]`.
//!
//! # Method (Xiao, Rokhlin & Yarvin 2001; Osipov, Rokhlin & Xiao 2013)
//!
//! Expand in normalised Legendre polynomials `P̄_k = √(k + ½) P_k`, even
//! degrees only: `ψ₀ = Σ_j β_j P̄_{2j}`. Using
//! `x² P̄_k = a_k P̄_{k+2} + b_k P̄_k + a_{k-2} P̄_{k-2}` with
//!
//! ```text
//! a_k = (k+1)(k+2) / ((2k+3) √((2k+1)(2k+5))),
//! b_k = (2k² + 2k - 1) / ((2k-1)(2k+3)),
//! ```
//!
//! the differential operator becomes the symmetric tridiagonal matrix
//! `T_{jj} = k(k+1) + c² b_k`, `T_{j,j+1} = c² a_k` (`k = 2j`), and
//! `(χ₀, β)` is its smallest eigenpair. We
//!
//! 1. bracket `χ₀` in `[Gershgorin lower bound, T₀₀ + |T₀₁|]` and bisect with
//!    the Sturm count (number of negative `LDLᵀ` pivots of `T - σI`) down to a
//!    few ulps, keeping the largest `σ` with count 0, so `T - σI` is
//!    positive definite and `σ` lies just below `χ₀`;
//! 2. run three steps of inverse iteration with shift `σ`, solving with the
//!    `LDLᵀ` (Thomas) factorisation, which is stable because `T - σI` is
//!    positive definite. The convergence factor per step is
//!    `(χ₀ - σ)/(χ₂ - σ) ≲ 1e-13` (the next even eigenvalue `χ₂` is at least
//!    6 above `χ₀`: 6 as `c → 0`, ≈ 4c for large `c`), so one step already
//!    gives the vector to full precision;
//! 3. take `χ₀` as the Rayleigh quotient `βᵀTβ / βᵀβ` (quadratically accurate
//!    in the vector error; the large diagonal entries `T_jj ~ k²` only meet
//!    the tiny tail components of `β`, so rounding stays at the `χ₀` scale);
//! 4. convert to ordinary Legendre coefficients and normalise by `ψ₀(0)`.
//!
//! Evaluation sums `Σ_j α_j P_{2j}(x)` by the Clenshaw recurrence in
//! `y = x²` for the even Legendre polynomials
//! `P_{k+2} = ((x² - B_k) P_k - C_k P_{k-2}) / A_k` (coefficients
//! precomputed at compile time), so one evaluation costs
//! [`Pswf0::eval_terms`] multiply-add steps: 8 at `c = 1`, 17 at `c = 10`,
//! 36 at `c = 60`.
//!
//! # Number of terms
//!
//! For degrees `k ≫ c` the coefficient recurrence gives
//! `|β_{j+1}/β_j| ≈ c² a_k / (k(k+1) - χ₀) ≈ c²/(4k²)`, so the coefficients
//! decay super-exponentially once `k > c/2`; before that they already decay
//! like a Gaussian `~exp(-k²/(4c))` (ψ₀ ≈ e^{-cx²/2} near the origin).
//! Measured with all 96 terms, the last degree with `|α_j| ≥ 1e-17` is 16,
//! 24, 34, 44, 54, 60, 72 for `c` = 1, 4, 10, 20, 30, 40, 60 (≈ `1.2c` for
//! large `c`, `c + 24` at `c = 10`). [`Pswf0::new`] therefore uses
//! `n = ⌈(1.5c + 40)/2⌉` even terms (degree `< 1.5c + 40`: 20 terms as
//! `c → 0`, 65 at `c = 60`, inside the fixed [`MAX_TERMS`] = 96), a margin
//! of at least 20 degrees beyond the `1e-17` point at every `c ≤ 60` (checked
//! by the `coefficient_decay_supports_term_rule` test). The margin is cheap:
//! it costs construction time only, because trailing coefficients whose
//! summed magnitude is below `1e-17` are dropped for evaluation (`|P_k| ≤ 1`
//! on `[-1, 1]`, so this bounds the truncation error).
//!
//! # Accuracy
//!
//! Against 80-digit references computed by a different method (DLMF 30.3.5
//! continued fraction for `χ₀`, DLMF 30.4.5 power series for `ψ₀`): absolute
//! error of `eval` ≤ 2.3e-16 (relative to the maximum `ψ₀(0) = 1`) at the
//! reference points, `χ₀` and `λ₀` relative error ≤ 2e-15, for `1 ≤ c ≤ 60`.
//! Over all `c ≤ 60` the rounding level of the evaluation is a few ulps
//! (worst observed `|ψ₀(0) - 1|` is 2e-15). The integral eigen-equation
//! holds with absolute residual ≤ 3.3e-15·λ₀ on `[-0.95, 0.95]`. Values far
//! out in the tail (e.g. `ψ₀(0.95; 60) ≈ 1e-18`) have only this absolute
//! accuracy, not relative accuracy.
//!
//! References: D. Slepian & H. O. Pollak, Bell Syst. Tech. J. 40 (1961);
//! H. Xiao, V. Rokhlin & N. Yarvin, Inverse Problems 17 (2001) 805–838;
//! A. Osipov, V. Rokhlin & H. Xiao, *Prolate Spheroidal Wave Functions of
//! Order Zero*, Springer (2013); Abramowitz & Stegun, Ch. 21; DLMF Ch. 30.

/// Largest supported bandwidth parameter `c`.
pub const MAX_C: f64 = 60.0;

/// Capacity of the fixed coefficient array: number of even Legendre terms
/// (degrees `0, 2, …, 2·MAX_TERMS - 2 = 190`).
pub const MAX_TERMS: usize = 96;

/// Smallest term count accepted by [`Pswf0::with_terms`].
pub const MIN_TERMS: usize = 2;

/// Threshold on the summed magnitude of dropped trailing coefficients.
const TAIL_DROP: f64 = 1e-17;

/// Errors from constructing a [`Pswf0`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PswfError {
    /// `c` is NaN or infinite.
    NotFinite,
    /// `c <= 0`.
    NonPositive,
    /// `c > MAX_C`.
    TooLarge {
        /// The rejected value.
        c: f64,
        /// The supported maximum, [`MAX_C`].
        max: f64,
    },
    /// A term count outside `MIN_TERMS..=MAX_TERMS` was requested.
    BadTermCount {
        /// The rejected count.
        requested: usize,
    },
    /// The eigen-solver broke down (not expected for valid input; reported
    /// instead of panicking).
    Numerical,
}

impl core::fmt::Display for PswfError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            PswfError::NotFinite => write!(f, "PSWF bandwidth c is not finite"),
            PswfError::NonPositive => write!(f, "PSWF bandwidth c must be positive"),
            PswfError::TooLarge { c, max } => {
                write!(
                    f,
                    "PSWF bandwidth c = {c} exceeds the supported maximum {max}"
                )
            }
            PswfError::BadTermCount { requested } => write!(
                f,
                "PSWF term count {requested} outside {MIN_TERMS}..={MAX_TERMS}"
            ),
            PswfError::Numerical => write!(f, "PSWF eigen-solver failed"),
        }
    }
}

/// One step of the even-Legendre recurrence in `y = x²`:
/// `P_{2j+2} = (alpha·y + beta)·P_{2j} - gamma·P_{2j-2}`.
/// `gamma_next` is the `gamma` of step `j + 1`, as Clenshaw needs it.
#[derive(Clone, Copy)]
struct Rec {
    alpha: f64,
    beta: f64,
    gamma_next: f64,
}

/// `gamma` of step `j` (coefficient of `P_{2j-2}`), `k = 2j`.
const fn rec_gamma(j: usize) -> f64 {
    let k = (2 * j) as f64;
    k * (k - 1.0) * (2.0 * k + 3.0) / ((2.0 * k - 1.0) * (k + 1.0) * (k + 2.0))
}

const fn build_rec() -> [Rec; MAX_TERMS] {
    let mut t = [Rec {
        alpha: 0.0,
        beta: 0.0,
        gamma_next: 0.0,
    }; MAX_TERMS];
    let mut j = 0;
    while j < MAX_TERMS {
        let k = (2 * j) as f64;
        let den = (k + 1.0) * (k + 2.0);
        t[j] = Rec {
            // 1/A_k, -B_k/A_k with A_k = (k+1)(k+2)/((2k+1)(2k+3)),
            // B_k = (2k²+2k-1)/((2k-1)(2k+3)).
            alpha: (2.0 * k + 1.0) * (2.0 * k + 3.0) / den,
            beta: -(2.0 * k * k + 2.0 * k - 1.0) * (2.0 * k + 1.0) / ((2.0 * k - 1.0) * den),
            gamma_next: rec_gamma(j + 1),
        };
        j += 1;
    }
    t
}

/// Recurrence coefficients, computed at compile time.
static REC: [Rec; MAX_TERMS] = build_rec();

/// `Σ_j coef_j P_{2j}(x)` by Clenshaw's recurrence in `y = x²`.
fn clenshaw_even(coef: &[f64], y: f64) -> f64 {
    let mut b1 = 0.0;
    let mut b2 = 0.0;
    for (&a, r) in coef.iter().zip(REC.iter()).rev() {
        let b0 = a + (r.alpha * y + r.beta) * b1 - r.gamma_next * b2;
        b2 = b1;
        b1 = b0;
    }
    b1
}

/// [`clenshaw_even`] at a complex `y = x²`: the analytic continuation (ψ₀ is entire).
fn clenshaw_even_complex(coef: &[f64], y: num_complex::Complex64) -> num_complex::Complex64 {
    use num_complex::Complex64;
    let mut b1 = Complex64::new(0.0, 0.0);
    let mut b2 = Complex64::new(0.0, 0.0);
    for (&a, r) in coef.iter().zip(REC.iter()).rev() {
        let b0 = (y * r.alpha + r.beta) * b1 - b2 * r.gamma_next + a;
        b2 = b1;
        b1 = b0;
    }
    b1
}

/// [`clenshaw_even`] on truncated Taylor series in `y` (value and derivatives).
fn clenshaw_even_jet(coef: &[f64], y: &super::jet::Jet) -> super::jet::Jet {
    use super::jet::Jet;
    let k = y.len();
    let mut b1 = Jet::constant(0.0, k);
    let mut b2 = Jet::constant(0.0, k);
    for (&a, r) in coef.iter().zip(REC.iter()).rev() {
        let mut b0 = y.scale(r.alpha).add_scalar(r.beta).mul(&b1);
        b0 = b0.sub(&b2.scale(r.gamma_next)).add_scalar(a);
        b2 = b1;
        b1 = b0;
    }
    b1
}

/// The order-zero prolate spheroidal wave function `ψ₀(x; c)`, normalised so
/// that `ψ₀(0) = 1`. See the [module documentation](self) for the method.
///
/// Construction costs a few tens of microseconds and no allocation; the
/// value is ~0.8 KiB and can be kept in a plan.
#[derive(Clone, Debug)]
pub struct Pswf0 {
    c: f64,
    chi: f64,
    lambda: f64,
    n_terms: usize,
    n_eval: usize,
    /// Ordinary Legendre coefficients: `ψ₀(x) = Σ_j coef[j] P_{2j}(x)`.
    coef: [f64; MAX_TERMS],
}

impl Pswf0 {
    /// Number of even Legendre terms [`Pswf0::new`] uses for bandwidth `c`:
    /// `⌈(1.5c + 40)/2⌉`, capped to `MIN_TERMS..=MAX_TERMS`.
    pub fn default_terms(c: f64) -> usize {
        let deg = libm::ceil(1.5 * c + 40.0);
        let n = if deg.is_finite() && deg > 0.0 {
            (deg as usize).div_ceil(2)
        } else {
            MIN_TERMS
        };
        n.clamp(MIN_TERMS, MAX_TERMS)
    }

    /// Computes `ψ₀(·; c)` with [`Pswf0::default_terms`] terms.
    ///
    /// # Errors
    ///
    /// [`PswfError::NotFinite`] for NaN/±∞, [`PswfError::NonPositive`] for
    /// `c <= 0`, [`PswfError::TooLarge`] for `c > MAX_C`.
    pub fn new(c: f64) -> Result<Pswf0, PswfError> {
        Self::check_c(c)?;
        Self::with_terms(c, Self::default_terms(c))
    }

    /// Computes `ψ₀(·; c)` from exactly `n_terms` even Legendre terms
    /// (degrees `0..=2·n_terms - 2`). Mainly for convergence studies.
    ///
    /// # Errors
    ///
    /// As [`Pswf0::new`], plus [`PswfError::BadTermCount`] if `n_terms` is
    /// outside `MIN_TERMS..=MAX_TERMS`.
    pub fn with_terms(c: f64, n_terms: usize) -> Result<Pswf0, PswfError> {
        Self::check_c(c)?;
        if !(MIN_TERMS..=MAX_TERMS).contains(&n_terms) {
            return Err(PswfError::BadTermCount { requested: n_terms });
        }
        let c2 = c * c;
        let mut diag = [0.0f64; MAX_TERMS];
        let mut off = [0.0f64; MAX_TERMS]; // off[j] couples j and j+1
        for (j, (d, e)) in diag.iter_mut().zip(off.iter_mut()).enumerate() {
            let k = (2 * j) as f64;
            let b = (2.0 * k * k + 2.0 * k - 1.0) / ((2.0 * k - 1.0) * (2.0 * k + 3.0));
            let a = (k + 1.0) * (k + 2.0)
                / ((2.0 * k + 3.0) * libm::sqrt((2.0 * k + 1.0) * (2.0 * k + 5.0)));
            *d = k * (k + 1.0) + c2 * b;
            *e = c2 * a;
        }
        let diag = diag.get(..n_terms).ok_or(PswfError::Numerical)?;
        let off = off.get(..n_terms - 1).ok_or(PswfError::Numerical)?;

        let sigma = lowest_eigenvalue_lower_bound(diag, off)?;

        // Inverse iteration with the positive-definite shift sigma.
        let mut v = [0.0f64; MAX_TERMS];
        let v = v.get_mut(..n_terms).ok_or(PswfError::Numerical)?;
        if let Some(v0) = v.first_mut() {
            *v0 = 1.0;
        }
        for _ in 0..3 {
            solve_shifted(diag, off, sigma, v)?;
            let norm = libm::sqrt(v.iter().map(|x| x * x).sum::<f64>());
            if !(norm.is_finite() && norm > 0.0) {
                return Err(PswfError::Numerical);
            }
            v.iter_mut().for_each(|x| *x /= norm);
        }
        // Rayleigh quotient (v has unit norm).
        let mut chi = 0.0;
        for (j, (&vj, &dj)) in v.iter().zip(diag.iter()).enumerate() {
            chi += dj * vj * vj;
            if let (Some(&ej), Some(&vn)) = (off.get(j), v.get(j + 1)) {
                chi += 2.0 * ej * vj * vn;
            }
        }

        // Ordinary-Legendre coefficients, then normalise psi(0) = 1.
        let mut coef = [0.0f64; MAX_TERMS];
        for (j, (cj, &vj)) in coef.iter_mut().zip(v.iter()).enumerate() {
            *cj = vj * libm::sqrt(2.0 * j as f64 + 0.5);
        }
        let psi0 = clenshaw_even(coef.get(..n_terms).ok_or(PswfError::Numerical)?, 0.0);
        if !(psi0.is_finite() && psi0 != 0.0) {
            return Err(PswfError::Numerical);
        }
        coef.iter_mut().for_each(|x| *x /= psi0);

        // Drop a negligible tail for evaluation.
        let mut n_eval = n_terms;
        let mut dropped = 0.0;
        while n_eval > 1 {
            let Some(&last) = coef.get(n_eval - 1) else {
                break;
            };
            dropped += libm::fabs(last);
            if dropped > TAIL_DROP {
                break;
            }
            n_eval -= 1;
        }

        Ok(Pswf0 {
            c,
            chi,
            // ∫_{-1}^{1} P_{2j} = 2 δ_{j0}, and λ₀ ψ₀(0) = ∫ ψ₀.
            lambda: 2.0 * coef[0],
            n_terms,
            n_eval,
            coef,
        })
    }

    fn check_c(c: f64) -> Result<(), PswfError> {
        if !c.is_finite() {
            Err(PswfError::NotFinite)
        } else if c <= 0.0 {
            Err(PswfError::NonPositive)
        } else if c > MAX_C {
            Err(PswfError::TooLarge { c, max: MAX_C })
        } else {
            Ok(())
        }
    }

    /// `ψ₀(x; c)` for `|x| ≤ 1`; `0` for `|x| > 1`; NaN for NaN.
    pub fn eval(&self, x: f64) -> f64 {
        if x.is_nan() {
            return f64::NAN;
        }
        if !(-1.0..=1.0).contains(&x) {
            return 0.0;
        }
        self.eval_unchecked_range(x)
    }

    /// ψ₀ at a complex argument (the analytic continuation; no truncation to |x| <= 1).
    pub fn eval_complex(&self, x: num_complex::Complex64) -> num_complex::Complex64 {
        let n = self.n_eval.min(MAX_TERMS);
        let coef = self.coef.get(..n).unwrap_or(&[]);
        clenshaw_even_complex(coef, x * x)
    }

    /// ψ₀ and its derivatives at `x` (a Taylor jet in x; no truncation to |x| <= 1).
    pub fn eval_jet(&self, x: &super::jet::Jet) -> super::jet::Jet {
        let n = self.n_eval.min(MAX_TERMS);
        let coef = self.coef.get(..n).unwrap_or(&[]);
        clenshaw_even_jet(coef, &x.mul(x))
    }

    fn eval_unchecked_range(&self, x: f64) -> f64 {
        let n = self.n_eval.min(MAX_TERMS);
        let coef = self.coef.get(..n).unwrap_or(&[]);
        clenshaw_even(coef, x * x)
    }

    /// The prolate eigenvalue `χ₀(c)` (smallest eigenvalue of the
    /// differential operator; A&S 21.1 `λ₀₀`).
    pub fn chi(&self) -> f64 {
        self.chi
    }

    /// The integral-operator eigenvalue `λ₀ = ∫_{-1}^{1} ψ₀(t) dt` (with
    /// `ψ₀(0) = 1`), so that `∫_{-1}^{1} e^{icxt} ψ₀(t) dt = λ₀ ψ₀(x)`.
    /// The energy concentration is `μ₀ = c λ₀² / (2π)`.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// Fourier transform `∫_{-1}^{1} e^{iξt} ψ₀(t) dt = λ₀ ψ₀(ξ/c)` for
    /// `|ξ| ≤ c` (real, since `ψ₀` is even); `None` outside the band, where
    /// no closed form is available.
    pub fn fourier_transform(&self, xi: f64) -> Option<f64> {
        let x = xi / self.c;
        if (-1.0..=1.0).contains(&x) {
            Some(self.lambda * self.eval_unchecked_range(x))
        } else {
            None
        }
    }

    /// The bandwidth parameter `c`.
    pub fn c(&self) -> f64 {
        self.c
    }

    /// Number of even Legendre terms used to compute the eigenvector.
    pub fn terms(&self) -> usize {
        self.n_terms
    }

    /// Number of terms kept for evaluation (the cost of one [`eval`](Self::eval)).
    pub fn eval_terms(&self) -> usize {
        self.n_eval
    }

    /// Ordinary Legendre coefficients `α_j` with `ψ₀ = Σ_j α_j P_{2j}`
    /// (normalised so `ψ₀(0) = 1`), `terms()` of them.
    pub fn legendre_coefficients(&self) -> &[f64] {
        self.coef.get(..self.n_terms).unwrap_or(&[])
    }
}

/// Number of negative pivots of `LDLᵀ = T - x I` (= number of eigenvalues
/// of `T` below `x`, Sylvester's law of inertia).
fn sturm_count(diag: &[f64], off: &[f64], x: f64, pivmin: f64) -> usize {
    let mut count = 0;
    let mut q = 1.0;
    let mut e_prev = 0.0;
    for (j, &d) in diag.iter().enumerate() {
        q = d - x - e_prev * e_prev / q;
        if libm::fabs(q) < pivmin {
            q = -pivmin;
        }
        if q < 0.0 {
            count += 1;
        }
        e_prev = off.get(j).copied().unwrap_or(0.0);
    }
    count
}

/// Largest `σ` found by bisection with Sturm count 0 (so `T - σI` is
/// positive definite) that is within a few ulps below the smallest
/// eigenvalue.
fn lowest_eigenvalue_lower_bound(diag: &[f64], off: &[f64]) -> Result<f64, PswfError> {
    let mut scale = 0.0f64;
    let mut lo = f64::INFINITY;
    for (j, &d) in diag.iter().enumerate() {
        let left = if j > 0 {
            off.get(j - 1).copied().unwrap_or(0.0)
        } else {
            0.0
        };
        let right = off.get(j).copied().unwrap_or(0.0);
        lo = lo.min(d - libm::fabs(left) - libm::fabs(right));
        scale = scale.max(libm::fabs(d) + libm::fabs(left) + libm::fabs(right));
    }
    let pivmin = f64::MIN_POSITIVE * (1.0 + scale);
    let d0 = diag.first().copied().ok_or(PswfError::Numerical)?;
    let e0 = off.first().copied().unwrap_or(0.0);
    // Rayleigh quotient of e_0 is d0, so the smallest eigenvalue is <= d0.
    let mut hi = d0 + libm::fabs(e0) + f64::EPSILON * scale;
    lo -= 1e-3 * (1.0 + libm::fabs(lo));
    if sturm_count(diag, off, lo, pivmin) != 0 || sturm_count(diag, off, hi, pivmin) == 0 {
        return Err(PswfError::Numerical);
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi || hi - lo <= 2.0 * f64::EPSILON * libm::fabs(hi) {
            break;
        }
        if sturm_count(diag, off, mid, pivmin) == 0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

/// Solves `(T - σI) y = v` in place by the `LDLᵀ` (Thomas) algorithm.
/// Requires `T - σI` positive definite (all pivots positive), which the
/// caller guarantees by taking `σ` with Sturm count 0.
fn solve_shifted(diag: &[f64], off: &[f64], sigma: f64, v: &mut [f64]) -> Result<(), PswfError> {
    let n = diag.len();
    if n == 0 || v.len() != n || off.len() + 1 != n {
        return Err(PswfError::Numerical);
    }
    let mut piv = [0.0f64; MAX_TERMS];
    // Factor T - σI = L D Lᵀ (unit lower bidiagonal L with l_j = e_j / p_j,
    // D = diag(p)) and forward-substitute L z = v (z overwrites v).
    // The pivots are computed with exactly the arithmetic of `sturm_count`
    // (`q_j = d_j - σ - e_{j-1}²/q_{j-1}`), so Sturm count 0 at `σ` means
    // every pivot here is positive. A pivot is floored at its own rounding
    // level so that a near-zero one cannot overflow the solution; that is a
    // backward perturbation of size ε·|T| and harmless for inverse iteration.
    let mut prev_piv = 1.0;
    let mut prev_z = 0.0;
    for j in 0..n {
        let e = if j == 0 {
            0.0
        } else {
            off.get(j - 1).copied().unwrap_or(0.0)
        };
        let d = diag.get(j).copied().ok_or(PswfError::Numerical)?;
        let schur = e * e / prev_piv;
        let mut p = d - sigma - schur;
        let floor = f64::EPSILON * (libm::fabs(d - sigma) + libm::fabs(schur));
        if !(p.is_finite() && p > -floor) {
            return Err(PswfError::Numerical);
        }
        if p < floor {
            p = floor.max(f64::MIN_POSITIVE);
        }
        let (Some(z), Some(pj)) = (v.get_mut(j), piv.get_mut(j)) else {
            return Err(PswfError::Numerical);
        };
        *z -= (e / prev_piv) * prev_z;
        *pj = p;
        prev_piv = p;
        prev_z = *z;
    }
    // Back-substitute D Lᵀ y = z: y_j = (z_j - e_j y_{j+1}) / p_j.
    let mut y_next = 0.0;
    for j in (0..n).rev() {
        let e = off.get(j).copied().unwrap_or(0.0);
        let (Some(z), Some(&p)) = (v.get_mut(j), piv.get(j)) else {
            return Err(PswfError::Numerical);
        };
        *z = (*z - e * y_next) / p;
        y_next = *z;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::kernel::quadrature::gauss_legendre;
    use std::vec::Vec;

    /// Composite Gauss–Legendre rule on [-1, 1]: `panels` equal panels of
    /// `n` nodes each.
    fn composite_rule(panels: usize, n: usize) -> Vec<(f64, f64)> {
        let mut x = [0.0; 64];
        let mut w = [0.0; 64];
        gauss_legendre(n, &mut x, &mut w).unwrap();
        let h = 2.0 / panels as f64;
        let mut out = Vec::new();
        for p in 0..panels {
            let mid = -1.0 + (p as f64 + 0.5) * h;
            for i in 0..n {
                out.push((mid + 0.5 * h * x[i], 0.5 * h * w[i]));
            }
        }
        out
    }

    /// ∫_{-1}^{1} cos(ξ t) ψ(t) dt by the given rule.
    fn cos_transform(p: &Pswf0, rule: &[(f64, f64)], xi: f64) -> f64 {
        rule.iter()
            .map(|&(t, w)| w * (xi * t).cos() * p.eval(t))
            .sum()
    }

    /// Independent references, computed with 80-digit arithmetic (mpmath) by
    /// a *different* method: χ₀ as the root of the DLMF 30.3.5 continued
    /// fraction (power-series basis, λ⁰₀ = χ₀ - c²); ψ₀ from the DLMF
    /// 30.4.4–30.4.5 power series at that root, divided by its value at 0;
    /// λ₀ = ∫ψ₀ by term-wise integration of the series. Columns:
    /// c, χ₀, λ₀, ψ₀(0.25), ψ₀(0.5), ψ₀(0.75), ψ₀(0.9).
    #[allow(clippy::excessive_precision)]
    const REFERENCE: [[f64; 7]; 9] = [
        [
            1.0,
            0.319000055146892739783982,
            1.896743902392399326651,
            0.9900617633354359139,
            0.96061108379211767352,
            0.91272405048948775816,
            0.87584103774844688233,
        ],
        [
            2.0,
            1.127734064849931282486979,
            1.663237981467973189916,
            0.96516377254037678119,
            0.86541102315333440233,
            0.71421207637612846922,
            0.60691800474701522783,
        ],
        [
            3.1622776601683793,
            2.305040107940431635679732,
            1.396632332724719462701,
            0.92981177568152879323,
            0.74023068763336658752,
            0.48620278678941866462,
            0.3314755180041950228,
        ],
        [
            4.0,
            3.172067422197480791779736,
            1.250733093139881554378,
            0.90454701659818497338,
            0.65888770792807811105,
            0.3623751071291059665,
            0.20496366563879160766,
        ],
        [
            10.0,
            9.228304297249945151012269,
            0.7926654420476526634386,
            0.74624929039848537985,
            0.29233710736467572536,
            0.04616684119593673913,
            0.0065182736668554414289,
        ],
        [
            20.0,
            19.23997579922602236029016,
            0.5604991216397928330255,
            0.54301456680706889246,
            0.076429753161584867907,
            0.0015538925022274530634,
            0.000022779717247515823604,
        ],
        [
            30.0,
            29.24347171624928972263906,
            0.457645616431884496676,
            0.39523491457962477448,
            0.020007245933252862258,
            0.000052519732586418780517,
            8.0506493668374654047e-8,
        ],
        [
            40.0,
            39.24515864723128074919839,
            0.3963327297606011013345,
            0.28769002356327056614,
            0.0052388008602094992006,
            1.7766859544535652702e-6,
            2.8515027212110146026e-10,
        ],
        [
            60.0,
            59.2468077600483414095678,
            0.3236043187592832090067,
            0.15243625289669556402,
            0.0003592814857774758381,
            2.0349400811040279437e-9,
            3.5846565440868147811e-15,
        ],
    ];

    #[test]
    fn chi_matches_published_tables() {
        // Abramowitz & Stegun Table 21.1 (p. 760) tabulates λ₀₀ = χ₀ against
        // c² to six decimals; the printed entries are truncated (each true
        // value lies less than 1e-6 above the printed one).
        for (c2, printed) in [(1.0f64, 0.319000), (4.0, 1.127734), (10.0, 2.305040)] {
            let chi = Pswf0::new(c2.sqrt()).unwrap().chi();
            assert!(
                (0.0..1e-6).contains(&(chi - printed)),
                "c²={c2}: χ₀={chi} vs A&S {printed}"
            );
        }
        // N. A. Usov, "Spheroidal quantum well", arXiv:2307.04124, Tables
        // 1a/1b (c = 1 and c = 2, 11 decimals).
        for (c, printed) in [(1.0, 0.31900005515), (2.0, 1.12773406485)] {
            let chi = Pswf0::new(c).unwrap().chi();
            assert!((chi - printed).abs() < 5e-12, "c={c}: {chi} vs {printed}");
        }
    }

    #[test]
    fn chi_and_lambda_match_high_precision_references() {
        let (mut worst_chi, mut worst_lambda) = (0.0f64, 0.0f64);
        for row in REFERENCE {
            let p = Pswf0::new(row[0]).unwrap();
            worst_chi = worst_chi.max((p.chi() - row[1]).abs() / row[1]);
            worst_lambda = worst_lambda.max((p.lambda() - row[2]).abs() / row[2]);
            let rel = (p.chi() - row[1]).abs() / row[1];
            assert!(
                rel < 1e-14,
                "c={}: χ₀ {} vs {} (rel {rel:e})",
                row[0],
                p.chi(),
                row[1]
            );
            let rel = (p.lambda() - row[2]).abs() / row[2];
            assert!(
                rel < 1e-14,
                "c={}: λ₀ {} vs {} (rel {rel:e})",
                row[0],
                p.lambda(),
                row[2]
            );
            // Slepian–Pollak: the concentration c λ₀²/(2π) is in (0, 1).
            let mu = row[0] * p.lambda() * p.lambda() / (2.0 * core::f64::consts::PI);
            assert!(mu > 0.0 && mu < 1.0 + 1e-14, "c={}: μ₀={mu}", row[0]);
        }
        std::println!("max rel error: χ₀ {worst_chi:.1e}, λ₀ {worst_lambda:.1e}");
        // Known concentrations (Slepian & Pollak 1961): μ₀(1) ≈ 0.5726,
        // μ₀(4) ≈ 0.9959.
        for (c, mu_ref) in [(1.0f64, 0.5726), (4.0, 0.9959)] {
            let l = Pswf0::new(c).unwrap().lambda();
            let mu = c * l * l / (2.0 * core::f64::consts::PI);
            assert!((mu - mu_ref).abs() < 1e-4, "c={c}: μ₀={mu}");
        }
    }

    #[test]
    fn values_match_power_series_reference() {
        let mut worst = 0.0f64;
        for row in REFERENCE {
            let p = Pswf0::new(row[0]).unwrap();
            for (x, want) in [0.25, 0.5, 0.75, 0.9].into_iter().zip(&row[3..]) {
                for s in [1.0, -1.0] {
                    let err = (p.eval(s * x) - want).abs();
                    worst = worst.max(err);
                    assert!(
                        err < 1e-14,
                        "c={} x={}: {} vs {want} ({err:e})",
                        row[0],
                        s * x,
                        p.eval(s * x)
                    );
                }
            }
        }
        std::println!("max |ψ₀ - reference| = {worst:e} (relative to ψ₀(0) = 1)");
    }

    #[test]
    fn satisfies_integral_eigen_equation() {
        // ∫ cos(cxt) ψ₀(t) dt = λ₀ ψ₀(x). 16 panels × 48 nodes integrate
        // cos(c x t)·ψ₀(t) (effective bandwidth ≤ 2c = 120) to ~1e-16.
        let rule = composite_rule(16, 48);
        for c in [0.5, 1.0, 2.0, 4.0, 10.0, 20.0, 30.0, 45.0, 60.0] {
            let p = Pswf0::new(c).unwrap();
            let lam = p.lambda();
            let mut ratio_min = f64::INFINITY;
            let mut ratio_max = f64::NEG_INFINITY;
            let mut resid = 0.0f64;
            for i in 0..=190 {
                let x = -0.95 + 0.01 * i as f64;
                let integral = cos_transform(&p, &rule, c * x);
                let psi = p.eval(x);
                // Absolute residual relative to max |λ₀ψ₀| = λ₀: meaningful
                // for all x, including the tail where ψ₀ ~ 1e-18 (c = 60).
                resid = resid.max((integral - lam * psi).abs() / lam);
                // The ratio is only meaningful where ψ₀ is not tiny.
                if psi > 1e-3 {
                    ratio_min = ratio_min.min(integral / psi);
                    ratio_max = ratio_max.max(integral / psi);
                }
            }
            std::println!(
                "c={c:4}: eigen-equation residual {resid:.1e}, ratio spread {:.1e}",
                (ratio_max - ratio_min) / lam
            );
            assert!(resid < 1e-14, "c={c}: residual {resid:e}");
            assert!(
                (ratio_max - ratio_min) / lam < 1e-12,
                "c={c}: ratio not constant"
            );
            // The constant ratio is the λ₀ derived from the coefficients.
            assert!((ratio_max - lam).abs() / lam < 1e-12, "c={c}");
        }
    }

    #[test]
    fn eigen_equation_detects_a_wrong_function() {
        // The residual check is sensitive: ψ₀ for a slightly different c
        // fails it by many orders of magnitude.
        let rule = composite_rule(16, 48);
        let c = 10.0;
        let wrong = Pswf0::new(c * (1.0 + 1e-6)).unwrap();
        let lam = wrong.lambda();
        let resid = (0..=19)
            .map(|i| -0.95 + 0.1 * i as f64)
            .map(|x| (cos_transform(&wrong, &rule, c * x) - lam * wrong.eval(x)).abs() / lam)
            .fold(0.0f64, f64::max);
        assert!(resid > 1e-8, "{resid:e}");
    }

    #[test]
    fn fourier_transform_in_band() {
        let rule = composite_rule(16, 48);
        for c in [3.0, 25.0, 60.0] {
            let p = Pswf0::new(c).unwrap();
            for i in 0..=20 {
                let xi = c * (-1.0 + 0.1 * i as f64);
                let ft = p.fourier_transform(xi).unwrap();
                let q = cos_transform(&p, &rule, xi);
                assert!((ft - q).abs() < 1e-14 * p.lambda(), "c={c} ξ={xi}");
            }
            let ft0 = p.fourier_transform(0.0).unwrap();
            assert!((ft0 - p.lambda()).abs() < 1e-15 * p.lambda());
            assert!(p.fourier_transform(c * 1.000001).is_none());
            assert!(p.fourier_transform(f64::NAN).is_none());
        }
    }

    #[test]
    fn even_normalised_positive_and_decreasing() {
        for c in [1e-3, 0.3, 1.0, 7.5, 33.0, 60.0] {
            let p = Pswf0::new(c).unwrap();
            assert!(
                (p.eval(0.0) - 1.0).abs() < 4e-15,
                "c={c}: ψ₀(0)={}",
                p.eval(0.0)
            );
            let mut prev = p.eval(0.0);
            for i in 1..=1000 {
                let x = i as f64 / 1000.0;
                let v = p.eval(x);
                // Even symmetry holds bit for bit (evaluation is in x²).
                assert_eq!(v, p.eval(-x));
                // ψ₀ has no zeros and its maximum on [-1,1] is at 0; allow
                // rounding noise where it is ~1e-26 near x = 1 for c = 60.
                assert!(v > -1e-15 && v <= prev + 1e-15, "c={c} x={x}");
                prev = v;
            }
            assert_eq!(p.eval(1.0 + 1e-12), 0.0);
            assert_eq!(p.eval(-7.0), 0.0);
            assert_eq!(p.eval(f64::INFINITY), 0.0);
            assert!(p.eval(f64::NAN).is_nan());
            assert!(p.eval(1.0) > 0.0 || c > 50.0);
        }
    }

    #[test]
    fn clenshaw_matches_direct_summation() {
        // Independent evaluation path: Σ α_j P_{2j}(x) with P_k from the
        // ordinary Bonnet recurrence in x, summed forward.
        let mut worst = 0.0f64;
        for i in 1..=120 {
            let c = 0.5 * i as f64;
            let p = Pswf0::new(c).unwrap();
            let coef = p.legendre_coefficients();
            for ix in 0..=200 {
                let x = ix as f64 / 200.0;
                // (P_{deg-1}, P_deg), starting at deg = 1.
                let (mut pm, mut pk, mut deg) = (1.0f64, x, 1usize);
                let mut sum = coef[0];
                for (j, &a) in coef.iter().enumerate().skip(1) {
                    while deg < 2 * j {
                        let d = deg as f64;
                        let next = ((2.0 * d + 1.0) * x * pk - d * pm) / (d + 1.0);
                        pm = pk;
                        pk = next;
                        deg += 1;
                    }
                    sum += a * pk;
                }
                worst = worst.max((sum - p.eval(x)).abs());
            }
        }
        std::println!("max |Clenshaw - direct sum| = {worst:e}");
        assert!(worst < 5e-15, "{worst:e}");
    }

    #[test]
    fn converged_in_number_of_terms() {
        for c in [0.01, 1.0, 4.0, 10.0, 17.0, 30.0, 44.0, 60.0] {
            let base = Pswf0::new(c).unwrap();
            let n0 = base.terms();
            for n in [n0 + 1, n0 + 7, (n0 + MAX_TERMS) / 2, MAX_TERMS] {
                let n = n.min(MAX_TERMS);
                let more = Pswf0::with_terms(c, n).unwrap();
                let mut diff = 0.0f64;
                for i in 0..=400 {
                    let x = i as f64 / 400.0;
                    diff = diff.max((more.eval(x) - base.eval(x)).abs());
                }
                assert!(diff < 1e-15, "c={c} n={n}: {diff:e}");
                assert!(
                    (more.chi() - base.chi()).abs() < 4e-15 * base.chi(),
                    "c={c} n={n}"
                );
                assert!((more.lambda() - base.lambda()).abs() < 4e-15 * base.lambda());
            }
            // The evaluation tail really is negligible: its coefficients sum
            // to ≤ 1e-17.
            let tail: f64 = base.legendre_coefficients()[base.eval_terms()..]
                .iter()
                .map(|a| a.abs())
                .sum();
            assert!(tail <= TAIL_DROP, "c={c}: {tail:e}");
        }
        // And too few terms is detected by the same comparison.
        let few = Pswf0::with_terms(60.0, 12).unwrap();
        let full = Pswf0::new(60.0).unwrap();
        assert!((few.eval(0.3) - full.eval(0.3)).abs() > 1e-6);
    }

    #[test]
    fn coefficient_decay_supports_term_rule() {
        // Highest degree with |α_j| ≥ 1e-17, computed with all MAX_TERMS
        // terms, must sit well inside the default degree 2·terms - 2.
        for c in [0.01, 1.0, 4.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0] {
            let full = Pswf0::with_terms(c, MAX_TERMS).unwrap();
            let last = full
                .legendre_coefficients()
                .iter()
                .rposition(|a| a.abs() >= 1e-17)
                .unwrap();
            let needed_degree = 2 * last;
            let default_degree = 2 * Pswf0::default_terms(c) - 2;
            assert!(
                needed_degree + 20 <= default_degree,
                "c={c}: {needed_degree} vs {default_degree}"
            );
        }
    }

    #[test]
    fn large_c_shape_close_to_kaiser_bessel_and_es() {
        // Modified Bessel I₀ by its power series (adequate for z ≤ 60).
        fn i0(z: f64) -> f64 {
            let (mut term, mut sum) = (1.0f64, 1.0f64);
            for k in 1..300 {
                term *= (0.5 * z) * (0.5 * z) / (k * k) as f64;
                sum += term;
            }
            sum
        }
        for c in [30.0, 45.0, 60.0] {
            let p = Pswf0::new(c).unwrap();
            for i in 0..=18 {
                let x = i as f64 * 0.05;
                let u = (1.0 - x * x).sqrt();
                let psi = p.eval(x);
                let es = (c * (u - 1.0)).exp();
                let kb = i0(c * u) / i0(c);
                // Kaiser–Bessel with β = c: within 3.5 % on |x| ≤ 0.5.
                if x <= 0.5 {
                    assert!(
                        (kb / psi - 1.0).abs() < 0.035,
                        "c={c} x={x}: KB/ψ={}",
                        kb / psi
                    );
                    // ES with β = c is lower by the WKB amplitude below
                    // (≈ 10 % at x = 0.5).
                    assert!(
                        (es / psi - 1.0).abs() < 0.11,
                        "c={c} x={x}: ES/ψ={}",
                        es / psi
                    );
                }
                // Two-term WKB asymptotics of the prolate ODE:
                // ψ₀ ≈ √(2 / (u(1+u))) · e^{c(u-1)}, u = √(1-x²).
                let wkb = (2.0 / (u * (1.0 + u))).sqrt() * es;
                assert!(
                    (wkb / psi - 1.0).abs() < 0.6 / c,
                    "c={c} x={x}: WKB/ψ={}",
                    wkb / psi
                );
            }
        }
    }

    #[test]
    fn tiny_c_tends_to_constant() {
        for c in [1e-300, f64::MIN_POSITIVE, 5e-324, 1e-8] {
            let p = Pswf0::new(c).unwrap();
            assert!((p.eval(0.7) - 1.0).abs() < 1e-15, "c={c}");
            assert!((p.lambda() - 2.0).abs() < 1e-15, "c={c}");
            assert!(p.chi() >= 0.0 && p.chi() < 1e-15, "c={c}");
        }
        // χ₀ = c²/3 - 2c⁴/135 + O(c⁶) (DLMF 30.3.8–30.3.9 with m = n = 0:
        // ℓ₂ = -2/3, ℓ₄ = -2/135, and χ₀ = λ⁰₀ + c²).
        for c in [1e-2f64, 3e-2] {
            let p = Pswf0::new(c).unwrap();
            let c4 = 2.0 * c.powi(4) / 135.0;
            let resid = p.chi() - (c * c / 3.0 - c4);
            std::println!("c={c}: small-c series residual {resid:e} (c⁴ term {c4:e})");
            assert!(resid.abs() < 1e-3 * c4, "c={c}: {resid:e}");
        }
    }

    #[test]
    fn errors_for_bad_c_and_term_counts() {
        assert_eq!(Pswf0::new(0.0).unwrap_err(), PswfError::NonPositive);
        assert_eq!(Pswf0::new(-0.0).unwrap_err(), PswfError::NonPositive);
        assert_eq!(Pswf0::new(-3.0).unwrap_err(), PswfError::NonPositive);
        assert_eq!(Pswf0::new(f64::NAN).unwrap_err(), PswfError::NotFinite);
        assert_eq!(Pswf0::new(f64::INFINITY).unwrap_err(), PswfError::NotFinite);
        assert_eq!(
            Pswf0::new(f64::NEG_INFINITY).unwrap_err(),
            PswfError::NotFinite
        );
        assert!(matches!(
            Pswf0::new(60.000001),
            Err(PswfError::TooLarge { .. })
        ));
        assert!(Pswf0::new(MAX_C).is_ok());
        assert_eq!(
            Pswf0::with_terms(1.0, 1).unwrap_err(),
            PswfError::BadTermCount { requested: 1 }
        );
        assert_eq!(
            Pswf0::with_terms(1.0, MAX_TERMS + 1).unwrap_err(),
            PswfError::BadTermCount {
                requested: MAX_TERMS + 1
            }
        );
        assert_eq!(
            Pswf0::with_terms(f64::NAN, 10).unwrap_err(),
            PswfError::NotFinite
        );
        assert!(Pswf0::with_terms(1.0, MIN_TERMS).is_ok());
        // Every c in a fine sweep of (0, 60] succeeds, with χ₀ < c (Slepian)
        // and ψ₀(0) = 1 to rounding (worst observed 2e-15, at c ≈ 55.8).
        for i in 1..=6000 {
            let c = i as f64 * 0.01;
            let p = Pswf0::new(c).unwrap();
            assert!(p.chi() > 0.0 && p.chi() < c, "c={c}");
            assert!((p.eval(0.0) - 1.0).abs() < 4e-15, "c={c}");
        }
    }

    /// Gridding (aliasing) error of ES vs PSWF kernels — a measurement, not
    /// a pass/fail check. Run with
    /// `cargo test --release -p fvr-core --lib pswf::tests::gridding_error -- --ignored --nocapture`.
    ///
    /// Kernel of width `w` fine-grid cells, `φ(x) = K(2x/w)`, upsampling `σ`.
    /// For a passband frequency `|ξ| ≤ π/σ` (radians per fine cell) the
    /// aliasing error of the spread-then-FFT step is
    /// `ε(ξ) = √(Σ_{m≠0} |φ̂(ξ + 2πm)|²) / |φ̂(ξ)|` with `φ̂(ξ) ∝ K̂(ξw/2)`,
    /// `K̂(η) = ∫_{-1}^{1} K(t) cos(ηt) dt`. We report `max_ξ ε(ξ)` with the
    /// shape parameter (`β` for ES `e^{β(√(1-t²)-1)}`, `c` for ψ₀) set to
    /// `γ·πw(1 - 1/(2σ))` and `γ` scanned, per kernel, for its best value.
    #[test]
    #[ignore]
    fn gridding_error() {
        use std::println;
        // Quadrature in θ (t = sin θ) so the ES kernel's √ edge is smooth.
        let rule = composite_rule(160, 48);
        let nodes: Vec<(f64, f64)> = rule
            .iter()
            .map(|&(u, w)| {
                let th = 0.5 * core::f64::consts::PI * u;
                (th.sin(), 0.5 * core::f64::consts::PI * w * th.cos())
            })
            .collect();
        let images = 30i32;
        let worst = |kvals: &[f64], w: f64, sigma: f64| -> f64 {
            let ft = |eta: f64| -> f64 {
                nodes
                    .iter()
                    .zip(kvals)
                    .map(|(&(t, wt), &k)| wt * k * (eta * t).cos())
                    .sum()
            };
            let mut worst = 0.0f64;
            for i in 0..=10 {
                let xi = core::f64::consts::PI / sigma * i as f64 / 10.0;
                let main = ft(xi * w / 2.0);
                let mut alias2 = 0.0;
                for m in (-images..=images).filter(|&m| m != 0) {
                    let a = ft((xi + 2.0 * core::f64::consts::PI * m as f64) * w / 2.0);
                    alias2 += a * a;
                }
                worst = worst.max(alias2.sqrt() / main.abs());
            }
            worst
        };
        for sigma in [2.0, 1.25] {
            println!("sigma = {sigma}");
            println!("   w |  ES best eps (gamma) | PSWF best eps (gamma) | PSWF/ES");
            for w in [4usize, 5, 6, 7, 8, 10, 12] {
                let wf = w as f64;
                let base = core::f64::consts::PI * wf * (1.0 - 0.5 / sigma);
                let mut best_es = (f64::INFINITY, 0.0);
                let mut best_ps = (f64::INFINITY, 0.0);
                for j in 0..=24 {
                    let gamma = 0.80 + 0.01 * j as f64;
                    let par = gamma * base;
                    let es: Vec<f64> = nodes
                        .iter()
                        .map(|&(t, _)| (par * ((1.0 - t * t).sqrt() - 1.0)).exp())
                        .collect();
                    let e = worst(&es, wf, sigma);
                    if e < best_es.0 {
                        best_es = (e, gamma);
                    }
                    if par <= MAX_C {
                        let p = Pswf0::new(par).unwrap();
                        let ps: Vec<f64> = nodes.iter().map(|&(t, _)| p.eval(t)).collect();
                        let e = worst(&ps, wf, sigma);
                        if e < best_ps.0 {
                            best_ps = (e, gamma);
                        }
                    }
                }
                println!(
                    "  {w:2} |   {:.2e} ({:.2})    |    {:.2e} ({:.2})     | {:.2}",
                    best_es.0,
                    best_es.1,
                    best_ps.0,
                    best_ps.1,
                    best_ps.0 / best_es.0
                );
            }
        }
    }

    /// Timing: `cargo test --release -p fvr-core --lib pswf::tests::timing -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn timing() {
        use std::hint::black_box;
        use std::time::Instant;
        for c in [4.0, 10.0, 20.0, 40.0, 60.0] {
            let t = Instant::now();
            let reps = 200;
            for _ in 0..reps {
                black_box(Pswf0::new(black_box(c)).unwrap());
            }
            let build = t.elapsed().as_secs_f64() / reps as f64;
            let p = Pswf0::new(c).unwrap();
            let n = 2_000_000;
            let t = Instant::now();
            let mut s = 0.0;
            for i in 0..n {
                s += p.eval(black_box((i % 2001) as f64 * 1e-3 - 1.0));
            }
            black_box(s);
            let per = t.elapsed().as_secs_f64() / n as f64;
            std::println!(
                "c={c:4}: new() {:.1} µs, eval {:.1} ns ({} terms)",
                build * 1e6,
                per * 1e9,
                p.eval_terms()
            );
        }
    }
}
