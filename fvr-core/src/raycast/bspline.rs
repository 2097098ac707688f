//! The interpolation kernels of the ray caster: centred B-splines of odd degree n, their
//! prefilter, and the boundary rule. No loops over the volume live here except the separable
//! prefilter, which is one line recursion applied along each axis.
//!
//! In: the fractional part f of a grid coordinate. Out: the n + 1 weights
//! `w_j = beta_n(f + (n-1)/2 - j)`, j = 0..=n, of the samples (or coefficients) at indices
//! `floor(u) - (n-1)/2 + j`.
//!
//! - Degree 1 is trilinear interpolation: it applies to the samples themselves.
//! - Degree n >= 3 interpolates through *coefficients* c with `sum_k c_k beta_n(x - k) = q_x`
//!   at every sample; c comes from the recursive prefilter (Unser, Aldroubi and Eden 1993;
//!   Thevenaz, Blu and Unser 2000): one causal and one anticausal first-order recursion per
//!   pole z_i of the sampled B-spline, times the gain `prod (1 - z_i)(1 - 1/z_i)`.
//!   As n grows, the cardinal spline tends to the sinc (band-limited) interpolant; degree 7
//!   is the smallest that meets 1e-4 against the band-limited model on smooth data (see the
//!   table in [`super`]).
//!
//! Boundary: samples are extended half-sample symmetrically about the box faces at +-n/2
//! (`q[-1-k] = q[k]`, `q[N+k] = q[N-1-k]`; period 2N). For degree 1 that is clamp-to-edge.
//! For every degree the integral of the interpolant over the box along an axis-aligned ray
//! through voxel centres is then exactly the sum of the samples on that ray (the DESIGN's
//! axis-aligned identity), because the interpolant of the 2N-periodic extension keeps its
//! mean.

/// The largest supported degree.
pub const MAX_DEGREE: usize = 11;

/// Poles in (-1, 0) of the sampled centred B-spline of degree 3, 5, ..., 11: the roots of
/// `z^((n-1)/2) sum_k beta_n(k) z^k` (computed by bisection from the exact rational samples).
const POLES_3: [f64; 1] = [-0.267_949_192_431_122_7];
const POLES_5: [f64; 2] = [-0.430_575_347_099_973_8, -0.043_096_288_203_264_65];
const POLES_7: [f64; 3] = [
    -0.535_280_430_796_438_1,
    -0.122_554_615_192_326_7,
    -0.009_148_694_809_608_279,
];
const POLES_9: [f64; 4] = [
    -0.607_997_389_168_626_1,
    -0.201_750_520_193_153_2,
    -0.043_222_608_540_481_75,
    -0.002_121_306_903_180_818,
];
const POLES_11: [f64; 5] = [
    -0.661_266_068_900_734_8,
    -0.272_180_349_294_786_1,
    -0.089_759_599_793_713_31,
    -0.016_669_627_366_234_65,
    -0.000_510_557_534_446_502,
];

/// The prefilter poles of odd `degree` (empty for degree 1; `None` for an unsupported degree).
pub fn poles(degree: usize) -> Option<&'static [f64]> {
    match degree {
        1 => Some(&[]),
        3 => Some(&POLES_3),
        5 => Some(&POLES_5),
        7 => Some(&POLES_7),
        9 => Some(&POLES_9),
        11 => Some(&POLES_11),
        _ => None,
    }
}

/// The weights of the `degree + 1` taps at fractional offset `f` in [0, 1), into `w[..=degree]`
/// (`w_j = beta_n(f + (n-1)/2 - j)`), by the Cox-de Boor recurrence for uniform knots:
/// `b^(k)_j = ((f + k-1-j) b^(k-1)_{j-1} + (j+1-f) b^(k-1)_j) / (k-1)`, `b^(1)_0 = 1`.
#[inline(always)]
pub fn weights<const T: usize>(f: f64, w: &mut [f64; T]) {
    const INV: [f64; 12] = [
        0.0,
        1.0,
        1.0 / 2.0,
        1.0 / 3.0,
        1.0 / 4.0,
        1.0 / 5.0,
        1.0 / 6.0,
        1.0 / 7.0,
        1.0 / 8.0,
        1.0 / 9.0,
        1.0 / 10.0,
        1.0 / 11.0,
    ];
    w[0] = 1.0;
    for k in 2..=T {
        let inv = INV[k - 1];
        // In place, from the top down, so b^(k-1)_{j-1} is still the old value.
        let kf = k as f64;
        w[k - 1] = (f + kf - 1.0 - (k - 1) as f64) * w[k - 2] * inv;
        for j in (1..k - 1).rev() {
            let jf = j as f64;
            w[j] = ((f + kf - 1.0 - jf) * w[j - 1] + (jf + 1.0 - f) * w[j]) * inv;
        }
        w[0] = (1.0 - f) * w[0] * inv;
    }
}

/// Folds an index into [0, n) by the half-sample symmetric extension (period 2n).
#[inline(always)]
pub fn fold(i: i64, n: usize) -> usize {
    let p = 2 * n as i64;
    let m = i.rem_euclid(p);
    if m >= n as i64 {
        (p - 1 - m) as usize
    } else {
        m as usize
    }
}

/// Causal initial value `sum_{k>=0} z^k x_ext[-k]` for the half-sample symmetric extension
/// of the line `x` (read through `get`), exact: over whole periods when the horizon is longer
/// than a period, truncated at |z|^k < 1e-17 otherwise.
fn causal_init(z: f64, n: usize, get: &impl Fn(usize) -> f64) -> f64 {
    let horizon = (libm::log(1e-17) / libm::log(libm::fabs(z))) as usize + 1;
    let period = 2 * n;
    if horizon >= period {
        let mut s = 0.0;
        let mut zk = 1.0;
        for k in 0..period {
            s += zk * get(fold(-(k as i64), n));
            zk *= z;
        }
        s / (1.0 - zk)
    } else {
        let mut s = 0.0;
        let mut zk = 1.0;
        for k in 0..horizon {
            s += zk * get(fold(-(k as i64), n));
            zk *= z;
        }
        s
    }
}

/// Prefilters one line of `n` values at `data[start + k * stride]` in place, for the given poles (half-sample symmetric boundary).
pub fn prefilter_line(data: &mut [f64], start: usize, stride: usize, n: usize, poles: &[f64]) {
    if n < 2 || poles.is_empty() {
        // A single sample extends to a constant, whose coefficients equal it.
        return;
    }
    let gain: f64 = poles.iter().map(|&z| (1.0 - z) * (1.0 - 1.0 / z)).product();
    let at = |k: usize| start + k * stride;
    for k in 0..n {
        data[at(k)] *= gain;
    }
    for &z in poles {
        let init = causal_init(z, n, &|k| data[at(k)]);
        // Causal: c+[k] = x[k] + z c+[k-1].
        let mut prev = init;
        data[at(0)] = prev;
        for k in 1..n {
            prev = data[at(k)] + z * prev;
            data[at(k)] = prev;
        }
        // Anticausal: c-[N-1] = z/(z-1) c+[N-1]; c-[k] = z (c-[k+1] - c+[k]).
        let mut next = z / (z - 1.0) * prev;
        data[at(n - 1)] = next;
        for k in (0..n - 1).rev() {
            next = z * (next - data[at(k)]);
            data[at(k)] = next;
        }
    }
}

/// Prefilters a whole volume (x fastest) in place along x, then y, then z.
pub fn prefilter_volume(data: &mut [f64], dims: [usize; 3], poles: &[f64]) {
    let [nx, ny, nz] = dims;
    for iz in 0..nz {
        for iy in 0..ny {
            prefilter_line(data, (iz * ny + iy) * nx, 1, nx, poles);
        }
    }
    for iz in 0..nz {
        for ix in 0..nx {
            prefilter_line(data, iz * ny * nx + ix, nx, ny, poles);
        }
    }
    for iy in 0..ny {
        for ix in 0..nx {
            prefilter_line(data, iy * nx + ix, nx * ny, nz, poles);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The centred B-spline of degree n by its explicit formula, at -|x| (even function),
    /// where the alternating sum has the fewest terms.
    fn beta(n: usize, x: f64) -> f64 {
        let x = -libm::fabs(x);
        let mut s = 0.0;
        let mut binom = 1.0;
        let mut fact = 1.0;
        for k in 1..=n {
            fact *= k as f64;
        }
        for k in 0..=n + 1 {
            let t = x + (n + 1) as f64 * 0.5 - k as f64;
            if t > 0.0 {
                s += if k % 2 == 0 { 1.0 } else { -1.0 } * binom * libm::pow(t, n as f64);
            }
            binom = binom * (n + 1 - k) as f64 / (k + 1) as f64;
        }
        s / fact
    }

    fn check_weights<const T: usize>() {
        let n = T - 1;
        for i in 0..10 {
            let f = i as f64 * 0.1 + 0.013;
            let mut w = [0.0; T];
            weights::<T>(f, &mut w);
            let sum: f64 = w.iter().sum();
            assert!((sum - 1.0).abs() < 1e-14, "degree {n}: sum {sum}");
            for j in 0..T {
                let want = beta(n, f + (n as f64 - 1.0) * 0.5 - j as f64);
                assert!(
                    (w[j] - want).abs() < 1e-13,
                    "degree {n} j {j}: {} vs {want}",
                    w[j]
                );
            }
        }
    }

    #[test]
    fn weights_match_explicit_bspline() {
        check_weights::<2>();
        check_weights::<4>();
        check_weights::<6>();
        check_weights::<8>();
        check_weights::<10>();
        check_weights::<12>();
    }

    #[test]
    fn poles_are_roots_of_the_sampled_spline() {
        for n in [3usize, 5, 7, 9, 11] {
            let h = (n - 1) / 2;
            for &z in poles(n).unwrap() {
                let p: f64 = (0..=2 * h)
                    .map(|k| beta(n, k as f64 - h as f64) * libm::pow(z, k as f64))
                    .sum();
                assert!(p.abs() < 1e-14, "degree {n} pole {z}: residual {p}");
            }
        }
    }

    #[test]
    fn fold_is_half_sample_symmetric() {
        assert_eq!(fold(-1, 5), 0);
        assert_eq!(fold(-2, 5), 1);
        assert_eq!(fold(5, 5), 4);
        assert_eq!(fold(6, 5), 3);
        assert_eq!(fold(10, 5), 0);
        assert_eq!(fold(-7, 1), 0);
    }

    /// Prefilter then evaluate at the samples: the interpolant passes through them, also at
    /// the ends and for lines shorter than the filter's horizon.
    #[test]
    fn prefilter_interpolates() {
        for n in [1usize, 2, 3, 5, 17, 40] {
            let x: [f64; 40] = core::array::from_fn(|i| libm::sin(i as f64 * 1.7) + 0.3);
            for degree in [3usize, 5, 7, 9, 11] {
                let mut c = x;
                prefilter_line(&mut c, 0, 1, n, poles(degree).unwrap());
                let h = (degree as i64 - 1) / 2;
                for k in 0..n {
                    // At an integer the weights are beta_n(h - j).
                    let v: f64 = (0..=degree)
                        .map(|j| {
                            beta(degree, (h - j as i64) as f64)
                                * c[fold(k as i64 - h + j as i64, n)]
                        })
                        .sum();
                    assert!(
                        (v - x[k]).abs() < 1e-12,
                        "n {n} degree {degree} k {k}: {v} vs {}",
                        x[k]
                    );
                }
            }
        }
    }
}
