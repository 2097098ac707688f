//! Gauss-Legendre quadrature nodes and weights on [-1, 1] (plan-time, f64).

/// Bad arguments to [`gauss_legendre`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuadError {
    /// n is zero or above 64.
    BadOrder,
    /// The output slices are shorter than n.
    ShortBuffer,
}

/// Fills the first `n` entries of `nodes` and `weights` with the n-point Gauss-Legendre rule.
pub fn gauss_legendre(n: usize, nodes: &mut [f64], weights: &mut [f64]) -> Result<(), QuadError> {
    if n == 0 || n > 64 {
        return Err(QuadError::BadOrder);
    }
    if nodes.len() < n || weights.len() < n {
        return Err(QuadError::ShortBuffer);
    }
    let nf = n as f64;
    for i in 0..n.div_ceil(2) {
        let mut x = libm::cos(core::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5));
        let mut dp = 1.0;
        for _ in 0..100 {
            let (p, d) = legendre(n, x);
            dp = d;
            let dx = p / d;
            x -= dx;
            if libm::fabs(dx) < 1e-16 {
                break;
            }
        }
        let (_, d) = legendre(n, x);
        if d != 0.0 {
            dp = d;
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        nodes[i] = -x;
        weights[i] = w;
        nodes[n - 1 - i] = x;
        weights[n - 1 - i] = w;
    }
    Ok(())
}

/// P_n(x) and P_n'(x) by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    let p = if n == 0 { 1.0 } else { p1 };
    let d = n as f64 * (x * p - p0) / (x * x - 1.0);
    (p, d)
}
