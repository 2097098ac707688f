//! Built-in test volumes with closed-form images: sums of Gaussian blobs.
//!
//! In: blob parameters. Out: the sampled volume (x fastest), and the exact image of the
//! continuous blobs for a camera and an extinction R (DESIGN section 2):
//!
//! ```text
//! integral A exp(-|x - mu|^2 / 2 s^2) exp(-R t) dt = A sqrt(2 pi) s exp(-d^2 / 2 s^2) exp(-R V.mu + R^2 s^2 / 2)
//! ```
//!
//! with d the in-plane distance from the pixel to mu. For widths >= 1.6 voxels kept >= 6 s
//! from the faces, the sampled (band-limited) model matches this to ~1e-7, so these images
//! check a renderer without trusting any part of it.

use crate::camera::Camera;
use crate::error::{Buffer, Error};

/// One Gaussian blob in world coordinates (voxels, origin at the volume centre).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blob {
    /// Peak value A.
    pub amplitude: f64,
    /// Centre mu (x, y, z).
    pub centre: [f64; 3],
    /// Width s (standard deviation) in voxels.
    pub sigma: f64,
}

/// Blobs in the demo phantom.
pub const DEMO_BLOBS: usize = 12;

/// A deterministic phantom of [`DEMO_BLOBS`] blobs of width 1.6 to 3.2 voxels, each at least
/// 6 widths from every face (blobs that cannot fit shrink toward the centre).
pub fn demo_blobs(dims: [usize; 3]) -> [Blob; DEMO_BLOBS] {
    let mut state = 0x5EED_F00Du64;
    let mut next = move || {
        // SplitMix64: well-spread, dependency-free.
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let smallest = dims.iter().copied().min().unwrap_or(1) as f64;
    let max_sigma = (smallest / 16.0).clamp(1.6, 3.2);
    core::array::from_fn(|_| {
        let sigma = 1.6 + (max_sigma - 1.6) * next();
        let amplitude = 0.3 + 1.2 * next();
        let centre = [0, 1, 2].map(|d| {
            let lim = (dims[d] as f64 * 0.5 - 6.0 * sigma).max(0.0);
            lim * (2.0 * next() - 1.0)
        });
        Blob {
            amplitude,
            centre,
            sigma,
        }
    })
}

/// Samples the blobs at the voxel centres of `dims` into `out` (x fastest).
pub fn sample(dims: [usize; 3], blobs: &[Blob], out: &mut [f32]) -> Result<(), Error> {
    let [nx, ny, nz] = dims;
    let count = nx
        .checked_mul(ny)
        .and_then(|v| v.checked_mul(nz))
        .ok_or(Error::InvalidDims { dims })?;
    if out.len() != count {
        return Err(Error::BufferSize {
            buffer: Buffer::Volume,
            needed: count,
            got: out.len(),
        });
    }
    let world = |i: usize, n: usize| i as f64 - (n as f64 - 1.0) * 0.5;
    let gauss = |p: f64, c: f64, s: f64| libm::exp(-(p - c) * (p - c) / (2.0 * s * s));
    if blobs.is_empty() {
        out.fill(0.0);
    }
    // A blob is a product of one Gaussian per axis: its x factors are formed once per run of
    // `RUN` voxels and serve every row, its z factor once per plane, its y factor once per
    // row (three exponentials a row instead of one a voxel). Blobs go in groups of `GROUP`
    // (stack arrays, no allocator); a group's sum is added in f64 and stored in f32, the next
    // group's added to it.
    const RUN: usize = 32;
    const GROUP: usize = 16;
    for (g, group) in blobs.chunks(GROUP).enumerate() {
        for x0 in (0..nx).step_by(RUN) {
            let len = RUN.min(nx - x0);
            let mut gx = [[0.0f64; RUN]; GROUP];
            for (b, blob) in group.iter().enumerate() {
                for (i, v) in gx[b].iter_mut().enumerate().take(len) {
                    *v = blob.amplitude * gauss(world(x0 + i, nx), blob.centre[0], blob.sigma);
                }
            }
            for iz in 0..nz {
                let mut gz = [0.0f64; GROUP];
                for (b, blob) in group.iter().enumerate() {
                    gz[b] = gauss(world(iz, nz), blob.centre[2], blob.sigma);
                }
                for iy in 0..ny {
                    let mut acc = [0.0f64; RUN];
                    for (b, blob) in group.iter().enumerate() {
                        let f = gz[b] * gauss(world(iy, ny), blob.centre[1], blob.sigma);
                        for (a, x) in acc.iter_mut().zip(&gx[b]) {
                            *a += f * x;
                        }
                    }
                    let row = &mut out[(iz * ny + iy) * nx + x0..][..len];
                    for (o, a) in row.iter_mut().zip(acc) {
                        *o = if g == 0 { a as f32 } else { *o + a as f32 };
                    }
                }
            }
        }
    }
    Ok(())
}

/// The closed-form image of the continuous blobs for `camera` with extinction `extinction`.
pub fn closed_form_image(
    blobs: &[Blob],
    camera: &Camera,
    extinction: f64,
    out: &mut [f32],
) -> Result<(), Error> {
    if !(extinction.is_finite() && extinction >= 0.0) {
        return Err(Error::InvalidCue);
    }
    let (w, h) = (camera.size.width, camera.size.height);
    if out.len() < w * h {
        return Err(Error::BufferSize {
            buffer: Buffer::Image,
            needed: w * h,
            got: out.len(),
        });
    }
    let root_tau = libm::sqrt(2.0 * core::f64::consts::PI);
    for r in 0..h {
        for c in 0..w {
            let b = camera.pixel(r, c);
            let v: f64 = blobs
                .iter()
                .map(|bl| {
                    let rel = [0, 1, 2].map(|d| bl.centre[d] - b[d]);
                    let t: f64 = (0..3).map(|d| rel[d] * camera.dir[d]).sum();
                    let d2 = (0..3).map(|d| rel[d] * rel[d]).sum::<f64>() - t * t;
                    let depth: f64 = (0..3).map(|d| bl.centre[d] * camera.dir[d]).sum();
                    let s = bl.sigma;
                    bl.amplitude
                        * root_tau
                        * s
                        * libm::exp(
                            -d2 / (2.0 * s * s) - extinction * depth
                                + 0.5 * extinction * extinction * s * s,
                        )
                })
                .sum();
            out[r * w + c] = v as f32;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The separable sampling against the blobs' sum at each voxel, evaluated directly: an x
    /// extent that is no multiple of the run, and more blobs than one group.
    #[test]
    fn sampling_matches_the_blobs_at_every_voxel() {
        let dims = [45, 7, 9];
        let mut blobs = [Blob {
            amplitude: 0.0,
            centre: [0.0; 3],
            sigma: 1.0,
        }; 21];
        for (k, b) in blobs.iter_mut().enumerate() {
            let f = k as f64;
            *b = Blob {
                amplitude: 0.5 + 0.1 * f,
                centre: [
                    (f * 3.7) % 40.0 - 20.0,
                    (f * 1.3) % 6.0 - 3.0,
                    (f * 2.1) % 8.0 - 4.0,
                ],
                sigma: 1.2 + 0.15 * f,
            };
        }
        let mut out = [f32::NAN; 45 * 7 * 9];
        sample(dims, &blobs, &mut out).unwrap();
        let world = |i: usize, n: usize| i as f64 - (n as f64 - 1.0) * 0.5;
        let mut worst = 0.0f64;
        for iz in 0..9 {
            for iy in 0..7 {
                for ix in 0..45 {
                    let p = [world(ix, 45), world(iy, 7), world(iz, 9)];
                    let want: f64 = blobs
                        .iter()
                        .map(|b| {
                            let d2: f64 = (0..3).map(|d| (p[d] - b.centre[d]).powi(2)).sum();
                            b.amplitude * libm::exp(-d2 / (2.0 * b.sigma * b.sigma))
                        })
                        .sum();
                    let got = out[(iz * 7 + iy) * 45 + ix] as f64;
                    worst = worst.max((got - want).abs() / want.abs().max(1e-30));
                }
            }
        }
        assert!(worst < 1e-6, "worst relative difference {worst:e}");
        let mut empty = [f32::NAN; 45 * 7 * 9];
        sample(dims, &[], &mut empty).unwrap();
        assert!(empty.iter().all(|&v| v == 0.0));
    }
}
