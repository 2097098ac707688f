//! Interleaved-complex helpers on `wide::f32x8` (four complex numbers `re, im, re, im, ...`).
//!
//! `wide` has no pair swap or `fmaddsub`; with AVX and FMA enabled at compile time they come
//! from `safe_arch`'s safe wrappers (one `vpermilps`, one `vfmaddsub`), otherwise from portable
//! lane code that computes the same values.

use num_complex::Complex32;
use wide::f32x8;

/// Zero.
pub const ZERO: f32x8 = f32x8::ZERO;

/// `[b, a, d, c, ...]`: swaps the two lanes of every complex number.
#[inline(always)]
pub fn swap_pairs(v: f32x8) -> f32x8 {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        use core::arch::x86_64::__m256;
        let m: __m256 = v.into();
        f32x8::from(safe_arch::permute_m256::<0b10_11_00_01>(safe_arch::m256(m)).0)
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    {
        let a = v.to_array();
        f32x8::new([a[1], a[0], a[3], a[2], a[5], a[4], a[7], a[6]])
    }
}

/// `a * b -+ c`: even lanes `a b - c`, odd lanes `a b + c`.
#[inline(always)]
pub fn mul_addsub(a: f32x8, b: f32x8, c: f32x8) -> f32x8 {
    #[cfg(all(target_arch = "x86_64", target_feature = "fma"))]
    {
        use core::arch::x86_64::__m256;
        let (a, b, c): (__m256, __m256, __m256) = (a.into(), b.into(), c.into());
        f32x8::from(
            safe_arch::fused_mul_addsub_m256(
                safe_arch::m256(a),
                safe_arch::m256(b),
                safe_arch::m256(c),
            )
            .0,
        )
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "fma")))]
    {
        const ALT: f32x8 = f32x8::new([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0]);
        a.mul_add(b, c * ALT)
    }
}

/// Every complex lane of `v` times the scalar `w`.
#[inline(always)]
pub fn cmul_scalar(v: f32x8, w: Complex32) -> f32x8 {
    mul_addsub(v, f32x8::splat(w.re), swap_pairs(v) * f32x8::splat(w.im))
}

/// Every complex lane of `v` times the scalar `w` given as splats `(re, im)`.
#[inline(always)]
pub fn cmul_splat(v: f32x8, wr: f32x8, wi: f32x8) -> f32x8 {
    mul_addsub(v, wr, swap_pairs(v) * wi)
}

/// Lane-wise complex product of two interleaved vectors.
#[inline(always)]
pub fn cmul(v: f32x8, w: f32x8) -> f32x8 {
    let wa = w.to_array();
    let wr = f32x8::new([wa[0], wa[0], wa[2], wa[2], wa[4], wa[4], wa[6], wa[6]]);
    let wi = f32x8::new([wa[1], wa[1], wa[3], wa[3], wa[5], wa[5], wa[7], wa[7]]);
    mul_addsub(v, wr, swap_pairs(v) * wi)
}

/// `-i v` (forward radix-4 rotation): `(re, im) -> (im, -re)`.
#[inline(always)]
pub fn mul_neg_i(v: f32x8) -> f32x8 {
    const SIGN: f32x8 = f32x8::new([1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0]);
    swap_pairs(v) * SIGN
}

/// `+i v`: `(re, im) -> (-im, re)`.
#[inline(always)]
pub fn mul_i(v: f32x8) -> f32x8 {
    const SIGN: f32x8 = f32x8::new([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0]);
    swap_pairs(v) * SIGN
}

/// Loads 8 floats from `s[at..at + 8]` (zeros if that is out of range; callers check first).
#[inline(always)]
pub fn load(s: &[f32], at: usize) -> f32x8 {
    s.get(at..at + 8)
        .and_then(|c| <[f32; 8]>::try_from(c).ok())
        .map_or(ZERO, f32x8::new)
}

/// Sum of the real (even) lanes and of the imaginary (odd) lanes.
#[inline(always)]
pub fn reduce_complex(v: f32x8) -> Complex32 {
    let a = v.to_array();
    Complex32::new((a[0] + a[2]) + (a[4] + a[6]), (a[1] + a[3]) + (a[5] + a[7]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lanes(v: f32x8) -> [Complex32; 4] {
        let a = v.to_array();
        [0, 1, 2, 3].map(|i| Complex32::new(a[2 * i], a[2 * i + 1]))
    }

    fn pack(c: [Complex32; 4]) -> f32x8 {
        f32x8::new([
            c[0].re, c[0].im, c[1].re, c[1].im, c[2].re, c[2].im, c[3].re, c[3].im,
        ])
    }

    #[test]
    fn complex_helpers_match_scalar_arithmetic() {
        let x = [
            Complex32::new(1.0, 2.0),
            Complex32::new(-3.0, 0.5),
            Complex32::new(0.25, -4.0),
            Complex32::new(7.0, 1.5),
        ];
        let y = [
            Complex32::new(0.5, -1.0),
            Complex32::new(2.0, 3.0),
            Complex32::new(-1.0, 0.0),
            Complex32::new(0.0, 1.0),
        ];
        let w = Complex32::new(0.6, -0.8);
        let v = pack(x);
        let close = |a: Complex32, b: Complex32| (a - b).norm() < 1e-5;
        for i in 0..4 {
            assert!(close(lanes(cmul_scalar(v, w))[i], x[i] * w));
            assert!(close(lanes(cmul(v, pack(y)))[i], x[i] * y[i]));
            assert!(close(
                lanes(mul_neg_i(v))[i],
                x[i] * Complex32::new(0.0, -1.0)
            ));
            assert!(close(lanes(mul_i(v))[i], x[i] * Complex32::new(0.0, 1.0)));
            assert_eq!(lanes(swap_pairs(v))[i], Complex32::new(x[i].im, x[i].re));
        }
        let s = reduce_complex(v);
        assert!(close(s, x[0] + x[1] + x[2] + x[3]));
    }
}
