//! Built-in scenes of the paper (Deng and Tang, figs. 4-5): a red sphere behind a blue plane.
//!
//! In: the side n of a cubic volume and a colour channel. Out: that channel's emission volume
//! (x fastest). Seen along +z the plane is in front and covers part of the sphere; seen along -z
//! the sphere is in front. With a homogeneous extinction R > 0 the front object dominates where
//! the two overlap, and the dominance flips with the view. Edges are smoothed over about a
//! voxel (a tanh profile), so the scene is close to band-limited and renders without ringing.

use crate::colour::Channels;
use crate::error::{Buffer, Error};

/// The sphere-plane scene's channels: red from the sphere, blue from the plane, no green.
pub const SPHERE_PLANE_CHANNELS: Channels = Channels {
    spectra: 2,
    index: [Some(0), None, Some(1)],
    source: [0, 2, 0],
};

/// Geometry of the sphere-plane scene in voxels, for a cube of side n centred on the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpherePlane {
    /// Sphere centre.
    pub sphere_centre: [f64; 3],
    /// Sphere radius.
    pub sphere_radius: f64,
    /// Plane centre (its middle plane is z = centre[2]).
    pub plane_centre: [f64; 3],
    /// Half sizes of the plane's slab along x, y, z.
    pub plane_half: [f64; 3],
    /// Edge width of the smoothing profile.
    pub edge: f64,
}

impl SpherePlane {
    /// The scene scaled to a cube of side `n`.
    pub fn new(n: usize) -> SpherePlane {
        let n = n as f64;
        SpherePlane {
            sphere_centre: [0.1 * n, 0.0, 0.18 * n],
            sphere_radius: 0.2 * n,
            plane_centre: [-0.12 * n, 0.0, -0.18 * n],
            plane_half: [0.22 * n, 0.3 * n, 0.04 * n],
            edge: 0.6,
        }
    }

    fn smooth_step(&self, signed_distance: f64) -> f64 {
        // 1 inside, 0 outside, over about 2 * edge voxels.
        0.5 * (1.0 - libm::tanh(signed_distance / self.edge))
    }

    /// Sphere density at world point p.
    pub fn sphere(&self, p: [f64; 3]) -> f64 {
        let d: f64 = (0..3)
            .map(|k| (p[k] - self.sphere_centre[k]) * (p[k] - self.sphere_centre[k]))
            .sum();
        self.smooth_step(libm::sqrt(d) - self.sphere_radius)
    }

    /// Plane (slab) density at world point p.
    pub fn plane(&self, p: [f64; 3]) -> f64 {
        (0..3)
            .map(|k| self.smooth_step(libm::fabs(p[k] - self.plane_centre[k]) - self.plane_half[k]))
            .product()
    }

    /// Writes the emission of channel `c` (0 = red: the sphere, 2 = blue: the plane, 1 = green:
    /// nothing) for the cube of side n into `out`.
    pub fn sample(&self, n: usize, c: usize, out: &mut [f32]) -> Result<(), Error> {
        let count = n
            .checked_mul(n)
            .and_then(|v| v.checked_mul(n))
            .ok_or(Error::InvalidDims { dims: [n; 3] })?;
        if out.len() != count {
            return Err(Error::BufferSize {
                buffer: Buffer::Volume,
                needed: count,
                got: out.len(),
            });
        }
        let w = |i: usize| i as f64 - (n as f64 - 1.0) * 0.5;
        for iz in 0..n {
            for iy in 0..n {
                for ix in 0..n {
                    let p = [w(ix), w(iy), w(iz)];
                    let v = match c {
                        0 => self.sphere(p),
                        2 => self.plane(p),
                        _ => 0.0,
                    };
                    out[(iz * n + iy) * n + ix] = v as f32;
                }
            }
        }
        Ok(())
    }
}
