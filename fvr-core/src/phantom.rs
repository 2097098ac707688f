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
    for iz in 0..nz {
        for iy in 0..ny {
            for ix in 0..nx {
                let p = [world(ix, nx), world(iy, ny), world(iz, nz)];
                let v: f64 = blobs
                    .iter()
                    .map(|b| {
                        let d2: f64 = (0..3)
                            .map(|d| (p[d] - b.centre[d]) * (p[d] - b.centre[d]))
                            .sum();
                        b.amplitude * libm::exp(-d2 / (2.0 * b.sigma * b.sigma))
                    })
                    .sum();
                out[(iz * ny + iy) * nx + ix] = v as f32;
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
