//! Shared helpers for the integration tests: test volumes, a brute-force f64 reference of the
//! exact band-limited model (DESIGN section 2), closed-form Gaussian-blob images and a minimal
//! .npy reader for ../shared/vectors.
#![allow(dead_code)]

use fvr_core::{Camera, ImageSize, View};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// A Gaussian blob: amplitude, centre (world x, y, z in voxels), width sigma.
#[derive(Clone, Copy, Debug)]
pub struct Blob {
    pub amp: f64,
    pub centre: [f64; 3],
    pub sigma: f64,
}

/// A small deterministic generator (SplitMix64), so tests need no crate.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// A random unit vector.
    pub fn direction(&mut self) -> [f64; 3] {
        loop {
            let v = [
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            ];
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if n > 0.1 && n <= 1.0 {
                return [v[0] / n, v[1] / n, v[2] / n];
            }
        }
    }
}

/// World position of voxel index i along an axis of n samples.
pub fn world(i: usize, n: usize) -> f64 {
    i as f64 - (n as f64 - 1.0) * 0.5
}

/// Random blobs of width 1.6 to 2.4 kept well inside the box (>= 6 sigma from each face), where
/// the sampled model and the closed form agree to ~1e-7.
pub fn random_blobs(dims: [usize; 3], count: usize, seed: u64) -> Vec<Blob> {
    let mut rng = Rng(seed);
    (0..count)
        .map(|_| {
            let sigma = rng.range(1.6, 2.4);
            let centre = [0, 1, 2].map(|d| {
                let lim = (dims[d] as f64 * 0.5 - 6.0 * sigma).max(0.0);
                rng.range(-lim, lim)
            });
            Blob {
                amp: rng.range(0.3, 1.5),
                centre,
                sigma,
            }
        })
        .collect()
}

/// Samples a sum of blobs on the voxel grid (x fastest).
pub fn sample_blobs(dims: [usize; 3], blobs: &[Blob]) -> Vec<f32> {
    let [nx, ny, nz] = dims;
    let mut v = vec![0.0f32; nx * ny * nz];
    for iz in 0..nz {
        for iy in 0..ny {
            for ix in 0..nx {
                let p = [world(ix, nx), world(iy, ny), world(iz, nz)];
                let s: f64 = blobs
                    .iter()
                    .map(|b| {
                        let d2: f64 = (0..3).map(|d| (p[d] - b.centre[d]).powi(2)).sum();
                        b.amp * (-d2 / (2.0 * b.sigma * b.sigma)).exp()
                    })
                    .sum();
                v[(iz * ny + iy) * nx + ix] = s as f32;
            }
        }
    }
    v
}

/// The hard volume: a solid sphere plus a thin oblique slab, values 0 and 1.
pub fn sphere_and_slab(dims: [usize; 3]) -> Vec<f32> {
    let [nx, ny, nz] = dims;
    let r = dims.iter().copied().min().unwrap() as f64 * 0.28;
    let n = {
        let v = [0.3f64, -0.5, 0.8];
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / l, v[1] / l, v[2] / l]
    };
    let mut out = vec![0.0f32; nx * ny * nz];
    for iz in 0..nz {
        for iy in 0..ny {
            for ix in 0..nx {
                let p = [world(ix, nx), world(iy, ny), world(iz, nz)];
                let c = [p[0] - 2.0, p[1] + 1.0, p[2] - 0.5];
                let in_sphere = c[0] * c[0] + c[1] * c[1] + c[2] * c[2] <= r * r;
                let dist = p[0] * n[0] + p[1] * n[1] + p[2] * n[2] - 3.0;
                let in_slab = dist.abs() <= 1.0;
                if in_sphere || in_slab {
                    out[(iz * ny + iy) * nx + ix] = 1.0;
                }
            }
        }
    }
    out
}

/// The closed-form image of blobs with extinction R (DESIGN section 2).
pub fn closed_form_image(blobs: &[Blob], cam: &Camera, extinction: f64) -> Vec<f64> {
    let (w, h) = (cam.size.width, cam.size.height);
    let mut img = vec![0.0; w * h];
    for r in 0..h {
        for c in 0..w {
            let b = cam.pixel(r, c);
            img[r * w + c] = blobs
                .iter()
                .map(|bl| {
                    let rel = [0, 1, 2].map(|d| bl.centre[d] - b[d]);
                    let t: f64 = (0..3).map(|d| rel[d] * cam.dir[d]).sum();
                    let d2: f64 = (0..3).map(|d| rel[d] * rel[d]).sum::<f64>() - t * t;
                    let s = bl.sigma;
                    let depth: f64 = (0..3).map(|d| bl.centre[d] * cam.dir[d]).sum();
                    bl.amp
                        * (2.0 * PI).sqrt()
                        * s
                        * (-d2 / (2.0 * s * s)).exp()
                        * (-extinction * depth + extinction * extinction * s * s * 0.5).exp()
                })
                .sum();
        }
    }
    img
}

/// The DTFT of the samples, `Q(k) = sum_x q_x exp(-2 pi i k.x)` at centred positions, for
/// every point of `ks`, in f64, on two threads.
pub fn dtft(volume: &[f32], dims: [usize; 3], background: f64, ks: &[[f64; 3]]) -> Vec<(f64, f64)> {
    let q: Vec<f64> = volume.iter().map(|&v| v as f64 - background).collect();
    dtft_f64(&q, dims, ks)
}

/// [`dtft`] of f64 samples.
pub fn dtft_f64(q: &[f64], dims: [usize; 3], ks: &[[f64; 3]]) -> Vec<(f64, f64)> {
    let [nx, ny, nz] = dims;
    let work = |chunk: &[[f64; 3]]| -> Vec<(f64, f64)> {
        let mut ex = vec![(0.0, 0.0); nx];
        let mut ey = vec![(0.0, 0.0); ny];
        let mut ez = vec![(0.0, 0.0); nz];
        chunk
            .iter()
            .map(|k| {
                let fill = |e: &mut Vec<(f64, f64)>, n: usize, kd: f64| {
                    for (i, v) in e.iter_mut().enumerate() {
                        let ph = -2.0 * PI * kd * world(i, n);
                        *v = (ph.cos(), ph.sin());
                    }
                };
                fill(&mut ex, nx, k[0]);
                fill(&mut ey, ny, k[1]);
                fill(&mut ez, nz, k[2]);
                let (mut re, mut im) = (0.0, 0.0);
                for iz in 0..nz {
                    let (mut pr, mut pi) = (0.0, 0.0);
                    for iy in 0..ny {
                        let row = &q[(iz * ny + iy) * nx..][..nx];
                        let (mut lr, mut li) = (0.0, 0.0);
                        for (v, e) in row.iter().zip(&ex) {
                            lr += v * e.0;
                            li += v * e.1;
                        }
                        let e = ey[iy];
                        pr += lr * e.0 - li * e.1;
                        pi += lr * e.1 + li * e.0;
                    }
                    let e = ez[iz];
                    re += pr * e.0 - pi * e.1;
                    im += pr * e.1 + pi * e.0;
                }
                (re, im)
            })
            .collect()
    };
    let mid = ks.len() / 2;
    std::thread::scope(|s| {
        let h = s.spawn(|| work(&ks[..mid]));
        let mut b = work(&ks[mid..]);
        let mut a = h.join().unwrap();
        a.append(&mut b);
        a
    })
}

/// The exact image of the depth-weighted model: the DTFT of `(q_x - c) w(V.x)` on the slice
/// grid, inverse-transformed at the pixel centres, plus `c integral w(t) dt` over each pixel's
/// chord through the box (by fine midpoint quadrature, independent of the renderer's closed
/// forms).
pub fn exact_image_weighted(
    volume: &[f32],
    dims: [usize; 3],
    cam: &Camera,
    background: f64,
    weight: impl Fn(f64) -> f64,
) -> Vec<f64> {
    let [nx, ny, nz] = dims;
    let mut weighted = vec![0.0f32; volume.len()];
    let mut weighted64 = vec![0.0f64; volume.len()];
    for iz in 0..nz {
        for iy in 0..ny {
            for ix in 0..nx {
                let i = (iz * ny + iy) * nx + ix;
                let t = world(ix, nx) * cam.dir[0]
                    + world(iy, ny) * cam.dir[1]
                    + world(iz, nz) * cam.dir[2];
                weighted64[i] = (volume[i] as f64 - background) * weight(t);
                weighted[i] = weighted64[i] as f32;
            }
        }
    }
    let mut img = exact_image_f64(&weighted64, dims, cam);
    if background != 0.0 {
        for r in 0..cam.size.height {
            for c in 0..cam.size.width {
                let b = cam.pixel(r, c);
                if let Some((t0, t1)) = fvr_core::camera::box_chord(b, cam.dir, dims) {
                    let n = 4000;
                    let h = (t1 - t0) / n as f64;
                    let integral: f64 = (0..n).map(|i| weight(t0 + (i as f64 + 0.5) * h) * h).sum();
                    img[r * cam.size.width + c] += background * integral;
                }
            }
        }
    }
    let _ = weighted;
    img
}

/// The exact image of the band-limited model for `cam` (its Lu x Lv grid), by brute force:
/// the DTFT on the slice grid, then the inverse DFT evaluated at the pixel centres directly.
/// `background` is split off and its box term added analytically, as in DESIGN section 2.
pub fn exact_image(volume: &[f32], dims: [usize; 3], cam: &Camera, background: f64) -> Vec<f64> {
    let q: Vec<f64> = volume.iter().map(|&v| v as f64 - background).collect();
    let mut img = exact_image_f64(&q, dims, cam);
    if background != 0.0 {
        for r in 0..cam.size.height {
            for c in 0..cam.size.width {
                let b = cam.pixel(r, c);
                if let Some((t0, t1)) = fvr_core::camera::box_chord(b, cam.dir, dims) {
                    img[r * cam.size.width + c] += background * (t1 - t0);
                }
            }
        }
    }
    img
}

/// The band-limited model's image of f64 samples (no background).
pub fn exact_image_f64(q: &[f64], dims: [usize; 3], cam: &Camera) -> Vec<f64> {
    let (lu, lv) = (cam.lu as i64, cam.lv as i64);
    // Half plane a in [0, Lu/2], b in [-Lv/2, Lv/2]; the rest by Q(-k) = conj Q(k).
    let mut ks = Vec::new();
    for b in -lv / 2..=lv / 2 {
        for a in 0..=lu / 2 {
            ks.push(cam.frequency(a, b));
        }
    }
    let half = dtft_f64(q, dims, &ks);
    let cols = (lu / 2 + 1) as usize;
    let q = |a: i64, b: i64| -> (f64, f64) {
        if a >= 0 {
            half[((b + lv / 2) as usize) * cols + a as usize]
        } else {
            let v = half[((-b + lv / 2) as usize) * cols + (-a) as usize];
            (v.0, -v.1)
        }
    };
    let (w, h) = (cam.size.width, cam.size.height);
    let norm = 1.0 / (lu * lv) as f64;
    let cis = |ph: f64| (ph.cos(), ph.sin());
    // R(b, c) = sum_a Q(a, b) exp(2 pi i a u_c / Lu), then I = Re sum_b R(b, c) exp(2 pi i b v_r / Lv).
    let mut rows = vec![(0.0, 0.0); (lv as usize) * w];
    for b in -lv / 2..lv / 2 {
        for c in 0..w {
            let (u, _) = cam.pixel_uv(0, c);
            let (mut sr, mut si) = (0.0, 0.0);
            for a in -lu / 2..lu / 2 {
                let (qr, qi) = q(a, b);
                let (co, s) = cis(2.0 * PI * a as f64 * u / lu as f64);
                sr += qr * co - qi * s;
                si += qr * s + qi * co;
            }
            rows[((b + lv / 2) as usize) * w + c] = (sr, si);
        }
    }
    let mut img = vec![0.0; w * h];
    for r in 0..h {
        let (_, v) = cam.pixel_uv(r, 0);
        for b in -lv / 2..lv / 2 {
            let (co, s) = cis(2.0 * PI * b as f64 * v / lv as f64);
            for c in 0..w {
                let (rr, ri) = rows[((b + lv / 2) as usize) * w + c];
                img[r * w + c] += (rr * co - ri * s) * norm;
            }
        }
    }
    img
}

/// Relative L2 difference of `got` against `want`.
pub fn rel_l2(got: &[f32], want: &[f64]) -> f64 {
    let num: f64 = got
        .iter()
        .zip(want)
        .map(|(g, w)| (*g as f64 - w).powi(2))
        .sum();
    let den: f64 = want.iter().map(|w| w * w).sum();
    (num / den).sqrt()
}

/// The views every accuracy test sweeps: the three axes and their negatives, two directions
/// 1e-7 away from an axis, and random ones; each with an up hint not parallel to it.
pub fn test_views(random: usize, seed: u64) -> Vec<View> {
    let mut v: Vec<[f64; 3]> = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [1e-7, 0.0, 1.0],
        [1.0, -1e-7, 1e-7],
    ];
    let mut rng = Rng(seed);
    for _ in 0..random {
        v.push(rng.direction());
    }
    v.into_iter()
        .map(|d| {
            let up = if d[1].abs() > 0.9 {
                [0.0, 0.0, 1.0]
            } else {
                [0.0, 1.0, 0.0]
            };
            View { direction: d, up }
        })
        .collect()
}

/// The smallest even square that covers the volume's projected extent for `view`.
pub fn covering_size(view: &View, dims: [usize; 3]) -> ImageSize {
    let b = fvr_core::camera::basis(view).unwrap();
    let e = fvr_core::camera::projected_extent(b.right, b.up, dims);
    let side = e[0].max(e[1]).div_ceil(2) * 2;
    ImageSize {
        width: side,
        height: side,
    }
}

/// ../shared relative to the workspace root.
pub fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared")
}

/// Reads a little-endian float32 or float64 .npy file: (shape, values as f64).
pub fn read_npy(path: &Path) -> (Vec<usize>, Vec<f64>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&bytes[..6], b"\x93NUMPY");
    let (hlen, start) = if bytes[6] == 1 {
        (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10)
    } else {
        (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        )
    };
    let header = std::str::from_utf8(&bytes[start..start + hlen]).unwrap();
    let shape_str = &header[header.find("'shape': (").unwrap() + 10..];
    let shape: Vec<usize> = shape_str[..shape_str.find(')').unwrap()]
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    let data = &bytes[start + hlen..];
    let values = if header.contains("'<f4'") {
        data.chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64)
            .collect()
    } else if header.contains("'<f8'") {
        data.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    } else {
        panic!("unsupported dtype in {header}")
    };
    (shape, values)
}
