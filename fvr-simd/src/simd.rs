//! Interleaved-complex helpers on `wide::f32x8` (four complex numbers `re, im, re, im, ...`).
//!
//! `wide` has no pair swap or `fmaddsub`; with AVX and FMA enabled at compile time they come
//! from `safe_arch`'s safe wrappers (one `vpermilps`, one `vfmaddsub`), otherwise from portable
//! lane code that computes the same values.

use num_complex::Complex32;
/// The vector types the slice is written for (re-exported for [`crate::plain_fast_path`]).
pub use wide::{f32x16, f32x8};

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

/// `[w0, w0, w1, w1, w2, w2, w3, w3]` and `[w4, w4, ..., w7, w7]`: real weights of 8 taps
/// laid out to multiply interleaved complex lanes.
#[inline(always)]
pub fn duplicate_lanes(w: f32x8) -> (f32x8, f32x8) {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        use core::arch::x86_64::__m256;
        let m = safe_arch::m256(<__m256>::from(w));
        let lo = safe_arch::unpack_lo_m256(m, m); // w0 w0 w1 w1 | w4 w4 w5 w5
        let hi = safe_arch::unpack_hi_m256(m, m); // w2 w2 w3 w3 | w6 w6 w7 w7
        (
            f32x8::from(safe_arch::permute2z_m256::<0x20>(lo, hi).0),
            f32x8::from(safe_arch::permute2z_m256::<0x31>(lo, hi).0),
        )
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    {
        let a = w.to_array();
        (
            f32x8::new([a[0], a[0], a[1], a[1], a[2], a[2], a[3], a[3]]),
            f32x8::new([a[4], a[4], a[5], a[5], a[6], a[6], a[7], a[7]]),
        )
    }
}

/// Interleaves the real parts `re` and imaginary parts `im` of 8 complex numbers:
/// `([r0, i0, .., r3, i3], [r4, i4, .., r7, i7])`.
#[inline(always)]
pub fn interleave(re: f32x8, im: f32x8) -> (f32x8, f32x8) {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        use core::arch::x86_64::__m256;
        let r = safe_arch::m256(<__m256>::from(re));
        let i = safe_arch::m256(<__m256>::from(im));
        let lo = safe_arch::unpack_lo_m256(r, i); // r0 i0 r1 i1 | r4 i4 r5 i5
        let hi = safe_arch::unpack_hi_m256(r, i); // r2 i2 r3 i3 | r6 i6 r7 i7
        (
            f32x8::from(safe_arch::permute2z_m256::<0x20>(lo, hi).0),
            f32x8::from(safe_arch::permute2z_m256::<0x31>(lo, hi).0),
        )
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    {
        let (r, i) = (re.to_array(), im.to_array());
        (
            f32x8::new([r[0], i[0], r[1], i[1], r[2], i[2], r[3], i[3]]),
            f32x8::new([r[4], i[4], r[5], i[5], r[6], i[6], r[7], i[7]]),
        )
    }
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
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        use core::arch::x86_64::__m256;
        let m = safe_arch::m256(<__m256>::from(v));
        // (c0 + c2, c1 + c3) in both 128-bit halves, then the two halves' sum.
        let h = safe_arch::add_m256(m, safe_arch::permute2z_m256::<0x01>(m, m));
        let q = safe_arch::add_m256(h, safe_arch::permute_m256::<0b01_00_11_10>(h));
        let a = f32x8::from(q.0).to_array();
        Complex32::new(a[0], a[1])
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    {
        let a = v.to_array();
        Complex32::new((a[0] + a[4]) + (a[2] + a[6]), (a[1] + a[5]) + (a[3] + a[7]))
    }
}

/// A vector of interleaved complex f32 lanes: `f32x8` (4 complex) or `f32x16` (8 complex).
/// With AVX-512 enabled at compile time `f32x16` is one zmm register, otherwise two ymm.
pub trait Vector: bytemuck::Pod + Send + Sync + 'static {
    /// f32 lanes.
    const FLOATS: usize;
    /// All zeros.
    fn zero() -> Self;
    /// All lanes `x`.
    fn splat(x: f32) -> Self;
    /// `[-x, x, -x, x, ...]`.
    fn alternate(x: f32) -> Self;
    /// The first `FLOATS` values of `s` (zeros if `s` is shorter).
    fn load(s: &[f32]) -> Self;
    /// `self * b + c`.
    fn mul_add(self, b: Self, c: Self) -> Self;
    /// `self * b`.
    fn mul(self, b: Self) -> Self;
    /// `self + b`.
    fn add(self, b: Self) -> Self;
    /// Swaps re and im of every complex lane.
    fn swap_pairs(self) -> Self;
    /// The sum of the complex lanes.
    fn reduce_complex(self) -> Complex32;
    /// Builds the vector from f32x8 halves (`hi` ignored by `f32x8`).
    fn from_halves(lo: f32x8, hi: f32x8) -> Self;
    /// The lanes as an array of complex values (up to 8; the rest zero).
    fn to_complex(self) -> [Complex32; 8];
}

impl Vector for f32x8 {
    const FLOATS: usize = 8;
    #[inline(always)]
    fn zero() -> Self {
        ZERO
    }
    #[inline(always)]
    fn splat(x: f32) -> Self {
        f32x8::splat(x)
    }
    #[inline(always)]
    fn alternate(x: f32) -> Self {
        f32x8::new([-x, x, -x, x, -x, x, -x, x])
    }
    #[inline(always)]
    fn load(s: &[f32]) -> Self {
        load(s, 0)
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        f32x8::mul_add(self, b, c)
    }
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        self * b
    }
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        self + b
    }
    #[inline(always)]
    fn swap_pairs(self) -> Self {
        swap_pairs(self)
    }
    #[inline(always)]
    fn reduce_complex(self) -> Complex32 {
        reduce_complex(self)
    }
    #[inline(always)]
    fn from_halves(lo: f32x8, _hi: f32x8) -> Self {
        lo
    }
    fn to_complex(self) -> [Complex32; 8] {
        let a = self.to_array();
        let mut out = [Complex32::new(0.0, 0.0); 8];
        for i in 0..4 {
            out[i] = Complex32::new(a[2 * i], a[2 * i + 1]);
        }
        out
    }
}

impl Vector for f32x16 {
    const FLOATS: usize = 16;
    #[inline(always)]
    fn zero() -> Self {
        f32x16::ZERO
    }
    #[inline(always)]
    fn splat(x: f32) -> Self {
        f32x16::splat(x)
    }
    #[inline(always)]
    fn alternate(x: f32) -> Self {
        f32x16::new([-x, x, -x, x, -x, x, -x, x, -x, x, -x, x, -x, x, -x, x])
    }
    #[inline(always)]
    fn load(s: &[f32]) -> Self {
        s.get(..16)
            .and_then(|c| <[f32; 16]>::try_from(c).ok())
            .map_or(f32x16::ZERO, f32x16::new)
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        f32x16::mul_add(self, b, c)
    }
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        self * b
    }
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        self + b
    }
    #[inline(always)]
    fn swap_pairs(self) -> Self {
        #[cfg(all(target_arch = "x86_64", target_feature = "avx512f"))]
        {
            use core::arch::x86_64::__m512;
            let m = safe_arch::m512(<__m512>::from(self));
            f32x16::from(safe_arch::shuffle_m512::<0b10_11_00_01>(m, m).0)
        }
        #[cfg(not(all(target_arch = "x86_64", target_feature = "avx512f")))]
        {
            let [lo, hi]: [f32x8; 2] = bytemuck::cast(self);
            bytemuck::cast([swap_pairs(lo), swap_pairs(hi)])
        }
    }
    #[inline(always)]
    fn reduce_complex(self) -> Complex32 {
        let [lo, hi]: [f32x8; 2] = bytemuck::cast(self);
        reduce_complex(lo + hi)
    }
    #[inline(always)]
    fn from_halves(lo: f32x8, hi: f32x8) -> Self {
        bytemuck::cast([lo, hi])
    }
    fn to_complex(self) -> [Complex32; 8] {
        let a = self.to_array();
        let mut out = [Complex32::new(0.0, 0.0); 8];
        for i in 0..8 {
            out[i] = Complex32::new(a[2 * i], a[2 * i + 1]);
        }
        out
    }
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
        let (l0, l1) = duplicate_lanes(f32x8::new([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]));
        assert_eq!(l0.to_array(), [1.0, 1.0, 2.0, 2.0, 3.0, 3.0, 4.0, 4.0]);
        assert_eq!(l1.to_array(), [5.0, 5.0, 6.0, 6.0, 7.0, 7.0, 8.0, 8.0]);
        let s = reduce_complex(v);
        assert!(close(s, x[0] + x[1] + x[2] + x[3]));
        let (i0, i1) = interleave(
            f32x8::new([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]),
            f32x8::new([-1.0, -2.0, -3.0, -4.0, -5.0, -6.0, -7.0, -8.0]),
        );
        assert_eq!(i0.to_array(), [1.0, -1.0, 2.0, -2.0, 3.0, -3.0, 4.0, -4.0]);
        assert_eq!(i1.to_array(), [5.0, -5.0, 6.0, -6.0, 7.0, -7.0, 8.0, -8.0]);
        let v16 = <f32x16 as Vector>::from_halves(pack(x), pack(y));
        let sw = v16.swap_pairs().to_complex();
        for i in 0..4 {
            assert_eq!(sw[i], Complex32::new(x[i].im, x[i].re));
            assert_eq!(sw[4 + i], Complex32::new(y[i].im, y[i].re));
        }
        let total: Complex32 = x.iter().chain(&y).sum();
        assert!(close(v16.reduce_complex(), total));
    }
}
