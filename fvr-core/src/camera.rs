//! Camera geometry: view direction, image plane and the slice grid (DESIGN section 2).
//!
//! In: a [`View`] (direction V, up hint U), an [`ImageSize`] W x H and the volume dims.
//! Out: a [`Camera`] with the orthonormal basis
//!
//! ```text
//! right = normalize(V x U),  up = right x V
//! pixel (r, c) sits at  b = (c - (W-1)/2) right + ((H-1)/2 - r) up      (row 0 at the top)
//! ```
//!
//! and the slice grid `k = (a/Lu) right + (b/Lv) up`, `a in [-Lu/2, Lu/2)`, `b in [-Lv/2, Lv/2)`,
//! whose periods Lu, Lv (powers of two) cover both the image and the volume's projected extent,
//! so the periodic image never wraps onto itself.

use crate::error::Error;
use crate::fft::MAX_LEN;

/// A viewing direction and an up hint, in volume coordinates (x, y, z).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// The direction the camera looks along (need not be unit length).
    pub direction: [f64; 3],
    /// The up hint; only its component orthogonal to `direction` matters.
    pub up: [f64; 3],
}

impl View {
    /// View `i` of `k` spread evenly over the sphere, the Fibonacci lattice `fvr bench` and
    /// the peer benchmark (`benches/peers`) share: `z = 1 - (2i+1)/k`, `r = sqrt(1 - z^2)`,
    /// direction `(r cos phi, r sin phi, z)` with `phi = i pi (3 - sqrt 5)`; up hint (0, 1, 0),
    /// or (0, 0, 1) when `|V_y| > 0.99`. `k = 0` is taken as 1.
    pub fn fibonacci(i: usize, k: usize) -> View {
        let golden = core::f64::consts::PI * (3.0 - libm::sqrt(5.0));
        let z = 1.0 - (2 * i + 1) as f64 / k.max(1) as f64;
        let r = libm::sqrt((1.0 - z * z).max(0.0));
        let phi = i as f64 * golden;
        let direction = [r * libm::cos(phi), r * libm::sin(phi), z];
        let up = if libm::fabs(direction[1]) > 0.99 {
            [0.0, 0.0, 1.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        View { direction, up }
    }

    /// A view along `direction` with the default up hint (0, 1, 0).
    pub fn along(direction: [f64; 3]) -> View {
        View {
            direction,
            up: [0.0, 1.0, 0.0],
        }
    }
}

/// Image size in pixels (one voxel per pixel).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageSize {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
}

/// Below this, |V x U| / (|V| |U|) counts as parallel.
const PARALLEL_LIMIT: f64 = 1e-9;

/// The orthonormal camera basis and the slice grid for one view and image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Unit view direction V.
    pub dir: [f64; 3],
    /// Unit image x axis.
    pub right: [f64; 3],
    /// Unit image y axis (up on screen).
    pub up: [f64; 3],
    /// Image size.
    pub size: ImageSize,
    /// Slice grid period along `right` (power of two).
    pub lu: usize,
    /// Slice grid period along `up` (power of two).
    pub lv: usize,
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: [f64; 3]) -> f64 {
    libm::sqrt(dot(a, a))
}

fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn finite(a: [f64; 3]) -> bool {
    a.iter().all(|v| v.is_finite())
}

/// The smallest power of two >= max(n, 4), or an error above [`MAX_LEN`].
pub(crate) const fn grid_len(n: usize) -> Option<usize> {
    let n = if n < 4 { 4 } else { n };
    match n.checked_next_power_of_two() {
        Some(p) if p <= MAX_LEN => Some(p),
        _ => None,
    }
}

impl Camera {
    /// Builds the camera for `view` and `size` over a volume of `dims` = [nx, ny, nz].
    pub fn new(view: &View, size: ImageSize, dims: [usize; 3]) -> Result<Camera, Error> {
        let Basis { dir, right, up } = basis(view)?;
        if size.width == 0 || size.height == 0 {
            return Err(Error::InvalidImageSize {
                width: size.width,
                height: size.height,
            });
        }
        let [eu, ev] = projected_extent(right, up, dims);
        let bad = Error::InvalidImageSize {
            width: size.width,
            height: size.height,
        };
        let lu = grid_len(size.width.max(eu)).ok_or(bad)?;
        let lv = grid_len(size.height.max(ev)).ok_or(bad)?;
        Ok(Camera {
            dir,
            right,
            up,
            size,
            lu,
            lv,
        })
    }

    /// World position of the centre of pixel (row, col) on the image plane through the origin.
    pub fn pixel(&self, row: usize, col: usize) -> [f64; 3] {
        let (u, v) = self.pixel_uv(row, col);
        [
            u * self.right[0] + v * self.up[0],
            u * self.right[1] + v * self.up[1],
            u * self.right[2] + v * self.up[2],
        ]
    }

    /// In-plane coordinates (u along right, v along up) of pixel (row, col).
    pub fn pixel_uv(&self, row: usize, col: usize) -> (f64, f64) {
        let w = self.size.width as f64;
        let h = self.size.height as f64;
        (col as f64 - (w - 1.0) * 0.5, (h - 1.0) * 0.5 - row as f64)
    }

    /// The 3D frequency of slice grid point (a, b) (integers, not wrapped).
    pub fn frequency(&self, a: i64, b: i64) -> [f64; 3] {
        let su = a as f64 / self.lu as f64;
        let sv = b as f64 / self.lv as f64;
        [
            su * self.right[0] + sv * self.up[0],
            su * self.right[1] + sv * self.up[1],
            su * self.right[2] + sv * self.up[2],
        ]
    }
}

/// The orthonormal camera frame of a view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Basis {
    /// Unit view direction V.
    pub dir: [f64; 3],
    /// normalize(V x U).
    pub right: [f64; 3],
    /// right x V.
    pub up: [f64; 3],
}

/// The unit basis (V, right, up) of a view, or an error for a degenerate one.
pub fn basis(view: &View) -> Result<Basis, Error> {
    let nv = norm(view.direction);
    if !finite(view.direction) || !nv.is_finite() || nv == 0.0 {
        return Err(Error::InvalidView);
    }
    let dir = scale(view.direction, 1.0 / nv);
    let nu = norm(view.up);
    if !finite(view.up) || !nu.is_finite() || nu == 0.0 {
        return Err(Error::UpParallelToView);
    }
    let hint = scale(view.up, 1.0 / nu);
    let r = cross(dir, hint);
    let nr = norm(r);
    if nr.is_nan() || nr <= PARALLEL_LIMIT {
        return Err(Error::UpParallelToView);
    }
    let right = scale(r, 1.0 / nr);
    let up = cross(right, dir);
    Ok(Basis { dir, right, up })
}

/// Width of the volume's box (faces at +-n/2) projected on `right` and `up`, rounded up to whole
/// pixels. A hair of slack keeps an axis-aligned view from being rounded up by roundoff.
pub fn projected_extent(right: [f64; 3], up: [f64; 3], dims: [usize; 3]) -> [usize; 2] {
    let ext = |a: [f64; 3]| {
        let e: f64 = (0..3).map(|d| libm::fabs(a[d]) * dims[d] as f64).sum();
        libm::ceil(e - 1e-9).max(1.0) as usize
    };
    [ext(right), ext(up)]
}

/// The chord of the ray `b + t V` through the box with faces at +-n/2: `(t_enter, t_exit)`, or
/// `None` when the ray misses it.
pub fn box_chord(b: [f64; 3], dir: [f64; 3], dims: [usize; 3]) -> Option<(f64, f64)> {
    let mut t0 = f64::NEG_INFINITY;
    let mut t1 = f64::INFINITY;
    for d in 0..3 {
        let half = dims[d] as f64 * 0.5;
        if dir[d] == 0.0 {
            if b[d] < -half || b[d] > half {
                return None;
            }
        } else {
            let inv = 1.0 / dir[d];
            let (a, c) = ((-half - b[d]) * inv, (half - b[d]) * inv);
            let (lo, hi) = if a < c { (a, c) } else { (c, a) };
            t0 = t0.max(lo);
            t1 = t1.min(hi);
        }
    }
    (t1 > t0).then_some((t0, t1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fibonacci_views_cover_the_sphere_evenly() {
        let k = 64;
        let mut mean = [0.0f64; 3];
        for i in 0..k {
            let v = View::fibonacci(i, k);
            let d = v.direction;
            assert!((dot(d, d) - 1.0).abs() < 1e-12, "view {i}: {d:?}");
            assert!((d[2] - (1.0 - (2 * i + 1) as f64 / k as f64)).abs() < 1e-15);
            let want_up = if d[1].abs() > 0.99 {
                [0.0, 0.0, 1.0]
            } else {
                [0.0, 1.0, 0.0]
            };
            assert_eq!(v.up, want_up);
            for a in 0..3 {
                mean[a] += d[a] / k as f64;
            }
        }
        // Evenly spread: the directions average to (nearly) nothing.
        assert!(dot(mean, mean).sqrt() < 0.05, "{mean:?}");
        let d = View::fibonacci(0, 0).direction;
        assert!(d.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn basis_matches_design_convention() {
        // Looking down +z with up hint +y: right = V x U = z x y = -x.
        let b = basis(&View::along([0.0, 0.0, 1.0])).unwrap();
        assert_eq!(b.dir, [0.0, 0.0, 1.0]);
        assert_eq!(b.right, [-1.0, 0.0, 0.0]);
        assert_eq!(b.up, [0.0, 1.0, 0.0]);
    }

    #[test]
    fn degenerate_views_are_errors() {
        assert_eq!(
            basis(&View::along([0.0, 0.0, 0.0])),
            Err(Error::InvalidView)
        );
        assert_eq!(
            basis(&View::along([f64::NAN, 0.0, 1.0])),
            Err(Error::InvalidView)
        );
        assert_eq!(
            basis(&View::along([0.0, 2.0, 0.0])),
            Err(Error::UpParallelToView)
        );
        let v = View {
            direction: [0.0, 0.0, 1.0],
            up: [0.0; 3],
        };
        assert_eq!(basis(&v), Err(Error::UpParallelToView));
    }

    #[test]
    fn grid_covers_image_and_extent() {
        let c = Camera::new(
            &View::along([1.0, 1.0, 1.0]),
            ImageSize {
                width: 10,
                height: 70,
            },
            [32, 32, 32],
        )
        .unwrap();
        // right is orthogonal to (1,1,1): its projected extent is above 32.
        assert!(c.lu >= 64 && c.lv >= 70);
        let axis = Camera::new(
            &View::along([0.0, 0.0, 1.0]),
            ImageSize {
                width: 32,
                height: 32,
            },
            [32, 32, 32],
        )
        .unwrap();
        assert_eq!((axis.lu, axis.lv), (32, 32));
    }

    #[test]
    fn chord_through_box() {
        let (t0, t1) = box_chord([0.0; 3], [0.0, 0.0, 1.0], [4, 6, 8]).unwrap();
        assert_eq!((t0, t1), (-4.0, 4.0));
        assert!(box_chord([3.0, 0.0, 0.0], [0.0, 0.0, 1.0], [4, 6, 8]).is_none());
    }
}
