//! Evaluation of an interpolated volume at one world point: the gather loop over the
//! `(n+1)^3` taps of a separable B-spline kernel (weights from [`super::bspline`]).
//!
//! In: samples or prefiltered coefficients (x fastest), dims, degree, a constant to subtract.
//! Out: `sum_{i,j,k} wx_i wy_j wz_k data[k][j][i] - offset` at the point, with voxel
//! (ix, iy, iz) at world `(ix - (nx-1)/2, ...)` (DESIGN section 2) and the half-sample
//! symmetric extension outside the samples.

use super::bspline::{fold, weights};

/// A stored sample type: f32 volumes, f64 spline coefficients.
pub trait Sample: Copy {
    /// The value in f64.
    fn get(self) -> f64;
}

impl Sample for f32 {
    #[inline(always)]
    fn get(self) -> f64 {
        self as f64
    }
}

impl Sample for f64 {
    #[inline(always)]
    fn get(self) -> f64 {
        self
    }
}

/// An interpolated scalar volume.
#[derive(Clone, Copy, Debug)]
pub struct Field<'a, S> {
    data: &'a [S],
    dims: [usize; 3],
    centre: [f64; 3],
    degree: usize,
    offset: f64,
}

impl<'a, S: Sample> Field<'a, S> {
    /// A field over `data` (length `nx * ny * nz`, checked by the caller) interpolated with
    /// the B-spline of odd `degree` (1 to 11, checked by the caller), minus `offset`.
    pub fn new(data: &'a [S], dims: [usize; 3], degree: usize, offset: f64) -> Field<'a, S> {
        Field {
            data,
            dims,
            centre: dims.map(|n| (n as f64 - 1.0) * 0.5),
            degree,
            offset,
        }
    }

    /// The value at world point `p`.
    #[inline]
    pub fn value(&self, p: [f64; 3]) -> f64 {
        let s = match self.degree {
            1 => self.gather::<2>(p),
            3 => self.gather::<4>(p),
            5 => self.gather::<6>(p),
            7 => self.gather::<8>(p),
            9 => self.gather::<10>(p),
            _ => self.gather::<12>(p),
        };
        s - self.offset
    }

    #[inline(always)]
    fn gather<const T: usize>(&self, p: [f64; 3]) -> f64 {
        let mut w = [[0.0f64; T]; 3];
        let mut idx = [[0usize; T]; 3];
        let back = (T as i64 - 2) / 2;
        let mut interior = true;
        let mut first = [0usize; 3];
        for d in 0..3 {
            let u = p[d] + self.centre[d];
            let fl = libm::floor(u);
            weights::<T>(u - fl, &mut w[d]);
            let i0 = fl as i64 - back;
            let n = self.dims[d];
            if i0 >= 0 && i0 + T as i64 <= n as i64 {
                first[d] = i0 as usize;
                for j in 0..T {
                    idx[d][j] = i0 as usize + j;
                }
            } else {
                interior = false;
                for j in 0..T {
                    idx[d][j] = fold(i0 + j as i64, n);
                }
            }
        }
        let [nx, ny, _] = self.dims;
        let mut sz = 0.0;
        if interior {
            // Contiguous rows of T samples: accumulate the rows with weight wz * wy into T
            // lanes (vertical, so it vectorises), then one dot product with the x weights.
            let mut acc = [0.0f64; T];
            for kz in 0..T {
                for ky in 0..T {
                    let wyz = w[2][kz] * w[1][ky];
                    let row = ((first[2] + kz) * ny + first[1] + ky) * nx + first[0];
                    let taps = &self.data[row..row + T];
                    for kx in 0..T {
                        acc[kx] += wyz * taps[kx].get();
                    }
                }
            }
            for kx in 0..T {
                sz += w[0][kx] * acc[kx];
            }
            return sz;
        }
        for kz in 0..T {
            let plane = idx[2][kz] * ny;
            let mut sy = 0.0;
            for ky in 0..T {
                let row = (plane + idx[1][ky]) * nx;
                let mut sx = 0.0;
                for kx in 0..T {
                    sx += w[0][kx] * self.data[row + idx[0][kx]].get();
                }
                sy += w[1][ky] * sx;
            }
            sz += w[2][kz] * sy;
        }
        sz
    }
}

/// A field over f32 samples (trilinear) or f64 coefficients (splines).
#[derive(Clone, Copy, Debug)]
pub enum AnyField<'a> {
    /// Interpolates the samples themselves.
    Samples(Field<'a, f32>),
    /// Interpolates prefiltered coefficients.
    Coefficients(Field<'a, f64>),
}

impl AnyField<'_> {
    /// The value at world point `p`.
    #[inline(always)]
    pub fn value(&self, p: [f64; 3]) -> f64 {
        match self {
            AnyField::Samples(f) => f.value(p),
            AnyField::Coefficients(f) => f.value(p),
        }
    }
}

/// Totsuka-Levoy shading of the emission: `ambient g + diffuse L.grad g`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shade {
    /// Weight of the unshaded emission.
    pub ambient: f64,
    /// Weight of the gradient term.
    pub diffuse: f64,
    /// Unit light direction L.
    pub light: [f64; 3],
}

/// The emission the rays integrate: the interpolant, optionally shaded.
#[derive(Clone, Copy, Debug)]
pub struct Emission<'a> {
    /// The interpolated `q - c`.
    pub field: AnyField<'a>,
    /// Shading, if any.
    pub shade: Option<Shade>,
}

/// Step of the central differences for the gradient: truncation ~h^2/6 times the third
/// derivative, roundoff ~1e-16 |g| / h, both far below what the reference needs.
const GRADIENT_STEP: f64 = 1e-3;

impl Emission<'_> {
    /// The emission at world point `p`.
    #[inline]
    pub fn value(&self, p: [f64; 3]) -> f64 {
        let g = self.field.value(p);
        match self.shade {
            None => g,
            Some(s) => {
                let mut grad = 0.0;
                for k in 0..3 {
                    if s.light[k] != 0.0 {
                        let (mut a, mut b) = (p, p);
                        a[k] += GRADIENT_STEP;
                        b[k] -= GRADIENT_STEP;
                        grad += s.light[k] * (self.field.value(a) - self.field.value(b));
                    }
                }
                s.ambient * g + s.diffuse * grad / (2.0 * GRADIENT_STEP)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trilinear_reproduces_samples_and_midpoints() {
        let dims = [3, 2, 2];
        let data: [f32; 12] = core::array::from_fn(|i| i as f32);
        let f = Field::new(&data, dims, 1, 0.5);
        // Voxel (2, 1, 1) is at world (1, 0.5, 0.5), value 11.
        assert!((f.value([1.0, 0.5, 0.5]) - 10.5).abs() < 1e-12);
        // Midway between voxels 0 and 1 along x.
        assert!((f.value([-0.5, -0.5, -0.5]) - 0.0).abs() < 1e-12);
        // Beyond the last sample: clamp to edge.
        assert!((f.value([1.4, 0.5, 0.5]) - 10.5).abs() < 1e-12);
    }
}
