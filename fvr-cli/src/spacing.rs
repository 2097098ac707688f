//! Physical proportions: resampling an anisotropic volume to cubic voxels.
//!
//! fvr-core works in voxel units: one voxel per pixel, the same step along every axis. A volume
//! whose voxels are not cubes (CT slices 1.5 mm apart with 0.96 mm pixels) therefore renders
//! squashed unless something accounts for the spacing. The choice made here is to resample the
//! volume, before it is prepared, onto a grid of cubic voxels whose side is the finest spacing
//! `h = min(sx, sy, sz)`, and leave fvr-core and its error model untouched:
//!
//! - Other ways exist but each costs more than it buys. Transforming the view into voxel space
//!   (direction `S^-1 V`) is exact for the projection lines, but the pixel grid then maps to a
//!   sheared, non-orthonormal grid in voxel space, which the core's orthonormal camera cannot
//!   sample: the image would need a 2D resampling afterwards, which is no more exact than
//!   resampling the volume and is harder to reason about. A physical camera inside fvr-core
//!   (a non-orthogonal slice grid) would change the core for every caller.
//! - Axes whose spacing is already `h` are not touched (the new samples coincide with the old
//!   ones), so a volume with only a coarse z keeps its x and y samples exactly; a volume with
//!   cubic voxels is not resampled at all.
//! - Along a coarse axis of `n` samples at spacing `s`, the new axis has `n'` samples, the even
//!   number nearest `n s / h`, centred like the old ones: the box keeps its centre and, to
//!   within one new voxel, its length. Sample `i` sits at old index
//!   `p = (i - (n'-1)/2) h / s + (n-1)/2`. The count is even because default images are even
//!   squares: an even count puts the pixels of an axis-aligned view on voxel centres, where
//!   the image is exactly the sum of the voxels along the ray (DESIGN section 2). Between voxel
//!   centres the band-limited model rings wherever the volume is cut off by a face (a CT that
//!   ends in the neck), and that ringing would show as stripes along the face.
//! - The interpolator is Lanczos-3 (a windowed sinc, six taps): close to the band-limited model
//!   the project renders (DESIGN section 2), interpolating (an old sample is reproduced where
//!   a new one coincides with it) and local. Its weights are normalised to sum to one and the
//!   taps past an end repeat the end sample, so constants are kept exactly: CT air stays flat.
//! - The image is then in units of the new voxel: one pixel is `h` wide and a line integral
//!   counts length in units of `h` (report it as `pixel`).

/// Below this relative difference two spacings count as equal.
const SAME: f64 = 1e-6;
/// Lanczos window half-width (taps on each side).
const A: usize = 3;

/// What resampling did, for the report.
#[derive(Clone, Debug, PartialEq)]
pub struct Resampling {
    /// Dims before.
    pub from: [usize; 3],
    /// Dims after.
    pub to: [usize; 3],
    /// Side of the new cubic voxel.
    pub voxel: f64,
    /// Which axes were resampled (0 = x).
    pub axes: Vec<usize>,
}

/// The cubic voxel side and the resampled dims for `dims` at `spacing`, or `None` when the
/// voxels are cubes already.
pub fn isotropic_dims(dims: [usize; 3], spacing: [f64; 3]) -> Option<(f64, [usize; 3])> {
    let h = spacing.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = spacing.iter().copied().fold(0.0, f64::max);
    if hi <= h * (1.0 + SAME) {
        return None;
    }
    let to = [0, 1, 2].map(|d| {
        if spacing[d] <= h * (1.0 + SAME) {
            dims[d]
        } else {
            let half = dims[d] as f64 * spacing[d] / h * 0.5;
            (2 * half.round() as usize).max(2)
        }
    });
    Some((h, to))
}

/// Resamples `data` (x fastest, `dims`) to cubic voxels of the finest spacing. Returns `None`
/// (and leaves `data` alone) when the voxels are cubes already.
pub fn to_isotropic(
    data: &[f32],
    dims: [usize; 3],
    spacing: [f64; 3],
) -> Option<(Vec<f32>, Resampling)> {
    let (h, to) = isotropic_dims(dims, spacing)?;
    let mut cur_dims = dims;
    let mut cur: Option<Vec<f32>> = None;
    let mut axes = Vec::new();
    for d in 0..3 {
        if spacing[d] <= h * (1.0 + SAME) {
            continue;
        }
        let src = cur.as_deref().unwrap_or(data);
        let out = resample_axis(src, cur_dims, d, to[d], h / spacing[d]);
        cur_dims[d] = to[d];
        cur = Some(out);
        axes.push(d);
    }
    let out = cur?;
    Some((
        out,
        Resampling {
            from: dims,
            to,
            voxel: h,
            axes,
        },
    ))
}

fn lanczos(x: f64) -> f64 {
    use std::f64::consts::PI;
    let ax = x.abs();
    if ax < 1e-12 {
        1.0
    } else if ax >= A as f64 {
        0.0
    } else {
        let a = A as f64;
        a * (PI * x).sin() * (PI * x / a).sin() / (PI * PI * x * x)
    }
}

/// Taps `(index, weight)` for each new sample along an axis of `n` old samples, new length `m`,
/// new step `step` in old samples.
fn taps(n: usize, m: usize, step: f64) -> Vec<[(usize, f64); 2 * A]> {
    let (c_old, c_new) = ((n as f64 - 1.0) * 0.5, (m as f64 - 1.0) * 0.5);
    (0..m)
        .map(|i| {
            let p = (i as f64 - c_new) * step + c_old;
            let base = p.floor() as i64 - (A as i64 - 1);
            let mut t = [(0usize, 0.0f64); 2 * A];
            // A new sample on an old one takes that sample, exactly.
            let on = ((p - p.round()).abs() < 1e-9).then_some(p.round() as i64);
            for (j, tap) in t.iter_mut().enumerate() {
                let k = base + j as i64;
                let w = match on {
                    Some(r) => f64::from(u8::from(k == r)),
                    None => lanczos(p - k as f64),
                };
                *tap = (k.clamp(0, n as i64 - 1) as usize, w);
            }
            let sum: f64 = t.iter().map(|&(_, w)| w).sum();
            for tap in &mut t {
                tap.1 /= sum;
            }
            t
        })
        .collect()
}

/// Resamples axis `axis` of `data` (dims `dims`) to `m` samples `step` old samples apart.
fn resample_axis(data: &[f32], dims: [usize; 3], axis: usize, m: usize, step: f64) -> Vec<f32> {
    let n = dims[axis];
    let t = taps(n, m, step);
    let mut out_dims = dims;
    out_dims[axis] = m;
    let stride_in = [1, dims[0], dims[0] * dims[1]];
    let stride_out = [1, out_dims[0], out_dims[0] * out_dims[1]];
    let mut out = vec![0.0f32; out_dims.iter().product()];
    // The two other axes index the lines along `axis`.
    let others: Vec<usize> = (0..3).filter(|&d| d != axis).collect();
    let (a, b) = (others[0], others[1]);
    for ib in 0..dims[b] {
        for ia in 0..dims[a] {
            let base_in = ia * stride_in[a] + ib * stride_in[b];
            let base_out = ia * stride_out[a] + ib * stride_out[b];
            for (i, taps) in t.iter().enumerate() {
                let v: f64 = taps
                    .iter()
                    .map(|&(k, w)| w * data[base_in + k * stride_in[axis]] as f64)
                    .sum();
                out[base_out + i * stride_out[axis]] = v as f32;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_voxels_are_left_alone() {
        assert!(to_isotropic(&[0.0; 8], [2, 2, 2], [0.5, 0.5, 0.5]).is_none());
        assert!(to_isotropic(&[0.0; 8], [2, 2, 2], [1.0, 1.0, 1.0 + 1e-9]).is_none());
    }

    #[test]
    fn dims_follow_the_physical_length() {
        let (h, to) = isotropic_dims([256, 256, 108], [0.9570312, 0.9570312, 1.5]).unwrap();
        assert_eq!((h, to), (0.9570312, [256, 256, 170]));
        assert_eq!(
            isotropic_dims([4, 6, 8], [2.0, 1.0, 3.0]).unwrap().1,
            [8, 6, 24]
        );
        assert_eq!(
            isotropic_dims([3, 6, 1], [1.0, 1.0, 1.2]).unwrap().1,
            [3, 6, 2]
        );
        assert_eq!(
            isotropic_dims([3, 6, 7], [1.0, 1.0, 1.5]).unwrap().1,
            [3, 6, 10]
        );
    }

    #[test]
    fn constants_come_through_exactly() {
        // n = 5 at spacing 2 -> 10 samples at old index (i - 4.5)/2 + 2, none on an old one,
        // and the outer ones past the last old sample: a constant must come through exactly.
        let dims = [2, 1, 5];
        let data = vec![7.0f32; 10];
        let (out, r) = to_isotropic(&data, dims, [1.0, 1.0, 2.0]).unwrap();
        assert_eq!(r.to, [2, 1, 10]);
        assert_eq!(r.axes, vec![2]);
        assert!(out.iter().all(|&v| (v - 7.0).abs() < 1e-5), "{out:?}");
    }

    #[test]
    fn coinciding_samples_are_exact_and_smooth_data_is_close() {
        // n = 40 at spacing 3 -> 120 new samples at old index (i - 59.5)/3 + 19.5 = (i - 1)/3:
        // every third lands on an old sample.
        let n = 40;
        // A sinusoid at a quarter of the old Nyquist frequency.
        let f = |x: f64| (0.26 * x).sin();
        let old: Vec<f32> = (0..n).map(|i| f(3.0 * i as f64) as f32).collect();
        let (out, r) = to_isotropic(&old, [1, 1, n], [1.0, 1.0, 3.0]).unwrap();
        assert_eq!(r.to[2], 3 * n);
        let mut worst: f32 = 0.0;
        for (i, &v) in out.iter().enumerate() {
            let p = (i as f64 - (3 * n - 1) as f64 * 0.5) / 3.0 + (n - 1) as f64 * 0.5;
            if (p - p.round()).abs() < 1e-9 {
                assert_eq!(v, old[p.round() as usize], "i={i}");
            } else if p > 4.0 && p < n as f64 - 5.0 {
                // Interior: a smooth signal is interpolated closely.
                worst = worst.max((v - f(3.0 * p) as f32).abs());
            }
        }
        // Lanczos-3 at a quarter of Nyquist: 0.6% (linear interpolation would give 7.6%).
        assert!(worst < 0.01, "{worst}");
    }
}
