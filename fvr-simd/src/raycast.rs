//! The spatial baseline on the team: fvr-core's ray caster (`fvr_core::raycast`), its image
//! split by rows over the threads.
//!
//! [`fvr_core::raycast::Prepared`] is validated, read-only state (the prefiltered B-spline
//! coefficients live in the caller's scratch), and `render_rows` renders any row range from
//! it. Thread t renders the rows of its fixed share ([`crate::team::share`]) into its own
//! part of the image, so the image is bitwise fvr-core's single-threaded one whatever the
//! thread count (tested), and the reports merge (rays and evaluations add, the smallest
//! transmittance wins; the first error in row order is returned).
//!
//! Vectorisation: the per-sample work is the B-spline gather, `(n+1)^3` taps (512 at the
//! band-limited degree 7). fvr-core's interior gather already accumulates whole x rows
//! element-wise into `n + 1` lanes (`acc[kx] += wz wy c[kx]`), which the compiler vectorises
//! with the build's AVX2 (`x86-64-v3`) into `f64x4` multiplies and adds, so a hand-written
//! `f64x4` gather of the same rows would only add the FMA contraction; what is left per
//! sample is the Cox-de Boor weights and the rule bookkeeping. Threads are what pays here.

use crate::team::{share, Team};
use fvr_core::raycast::{Prepared, RayCast, RayReport};
use fvr_core::{Camera, Error};

/// Renders `camera`'s image from `prepared` on `threads` threads (0: one per core): the same
/// values as `prepared.render_rows(camera, 0..height, ..)`, bitwise.
pub fn render_prepared(
    prepared: &Prepared,
    camera: &Camera,
    image: &mut [f32],
    transmittance: Option<&mut [f32]>,
    threads: usize,
) -> Result<RayReport, Error> {
    let (w, h) = (camera.size.width, camera.size.height);
    if image.len() < w * h {
        return Err(Error::BufferSize {
            buffer: fvr_core::error::Buffer::Image,
            needed: w * h,
            got: image.len(),
        });
    }
    if let Some(t) = transmittance.as_deref() {
        if t.len() < w * h {
            return Err(Error::BufferSize {
                buffer: fvr_core::error::Buffer::Transmittance,
                needed: w * h,
                got: t.len(),
            });
        }
    }
    let team = Team::new(threads);
    let parts = team.threads().min(h.max(1));
    // Each share: its rows, its slice of the image and of the transmittance.
    let mut img_rest = &mut image[..w * h];
    let mut tr_rest = transmittance.map(|t| &mut t[..w * h]);
    let mut items = Vec::with_capacity(parts);
    for i in 0..parts {
        let rows = share(h, parts, i);
        let (img, rest) = img_rest.split_at_mut(rows.len() * w);
        img_rest = rest;
        let tr = match tr_rest.take() {
            Some(t) => {
                let (a, b) = t.split_at_mut(rows.len() * w);
                tr_rest = Some(b);
                Some(a)
            }
            None => None,
        };
        items.push((rows, img, tr));
    }
    let results: Vec<std::sync::Mutex<Option<Result<RayReport, Error>>>> =
        (0..parts).map(|_| std::sync::Mutex::new(None)).collect();
    team.run(items, |i, (rows, img, tr)| {
        let r = prepared.render_rows(camera, rows, img, tr);
        if let Ok(mut slot) = results[i].lock() {
            *slot = Some(r);
        }
    });
    let mut total: Option<RayReport> = None;
    for slot in results {
        let r = slot
            .into_inner()
            .unwrap_or_else(|e| e.into_inner())
            .unwrap_or(Err(Error::InvalidRows {
                start: 0,
                end: h,
                height: h,
            }))?;
        total = Some(match total {
            None => r,
            Some(t) => t.merge(r),
        });
    }
    total.ok_or(Error::InvalidRows {
        start: 0,
        end: h,
        height: h,
    })
}

/// Prepares `config` (prefilter into `scratch`, at least `config.scratch_len()`) and renders
/// `camera`'s image on `threads` threads: fvr-core's `RayCast::render`, threaded.
pub fn render(
    config: &RayCast,
    camera: &Camera,
    image: &mut [f32],
    transmittance: Option<&mut [f32]>,
    scratch: &mut [f64],
    threads: usize,
) -> Result<RayReport, Error> {
    let prepared = config.prepare(scratch)?;
    render_prepared(&prepared, camera, image, transmittance, threads)
}
