//! The Fourier renderer against the spatial baseline (the ray caster on the same threads), on
//! one exponentially cued view of the blob phantom, each at a comparable error against the
//! closed-form image:
//! `cargo run --release -p fvr-simd --example speedup -- N EPS THREADS RN DEGREE RAY_TOL [ROWS]`.
//!
//! ROWS (default: all) renders only every k-th row band for the ray caster's accuracy probe;
//! the timing is always of the whole image.
use fvr_core::phantom::{closed_form_image, demo_blobs, sample};
use fvr_core::raycast::{Integration, Interpolation, Opacity, RayCast};
use fvr_core::{Background, Camera, DepthCue, Frame, ImageSize, Plan, PlanRequest, View};
use std::time::Instant;

fn rel_l2(a: &[f32], b: &[f32]) -> f64 {
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x as f64 - *y as f64).powi(2))
        .sum();
    let den: f64 = b.iter().map(|y| (*y as f64).powi(2)).sum();
    (num / den).sqrt()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, d: f64| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let n = arg(1, 256.0) as usize;
    let eps = arg(2, 1e-3);
    let threads = arg(3, 2.0) as usize;
    let rn = arg(4, 2.0);
    let degree = arg(5, 5.0) as usize;
    let ray_tol = arg(6, 1e-4);
    let dims = [n; 3];
    let blobs = demo_blobs(dims);
    let mut volume = vec![0.0f32; n * n * n];
    sample(dims, &blobs, &mut volume).unwrap();
    let r = rn / n as f64;
    let view = View::along([0.31, 0.52, 0.79]);
    let size = ImageSize {
        width: n,
        height: n,
    };
    let cam = Camera::new(&view, size, dims).unwrap();
    let mut want = vec![0.0f32; n * n];
    closed_form_image(&blobs, &cam, r, &mut want).unwrap();

    // Fourier: plan and prepare once, then the view (median of 7).
    let req = PlanRequest {
        max_extinction: r,
        ..PlanRequest::tolerance(eps)
    };
    let plan = Plan::new(dims, &req).unwrap();
    let t = Instant::now();
    let spec = fvr_simd::prepare(&plan, &volume, Background::Value(0.0), threads).unwrap();
    let prepare_ms = t.elapsed().as_secs_f64() * 1e3;
    let mut renderer = fvr_simd::Renderer::new(&spec, threads).unwrap();
    let frame = Frame {
        cue: DepthCue::Exponential { extinction: r },
        ..Frame::plain(view, size)
    };
    let mut img = vec![0.0f32; n * n];
    let rep = renderer.render_frame(&frame, &mut img).unwrap();
    let mut times = Vec::new();
    for _ in 0..7 {
        let t = Instant::now();
        renderer.render_frame(&frame, &mut img).unwrap();
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let fourier_ms = times[times.len() / 2];
    let fourier_err = rel_l2(&img, &want);

    // The ray caster: B-spline of `degree`, continuous form at `ray_tol`, same view and cue.
    let rc = RayCast {
        opacity: Opacity::Homogeneous { extinction: r },
        integration: Integration::Continuous { tolerance: ray_tol },
        interpolation: Interpolation::BSpline { degree },
        ..RayCast::new(&volume, dims)
    };
    let mut scratch = vec![0.0f64; rc.scratch_len()];
    let t = Instant::now();
    let prepared = rc.prepare(&mut scratch).unwrap();
    let ray_prepare_ms = t.elapsed().as_secs_f64() * 1e3;
    let mut ray = vec![0.0f32; n * n];
    let t = Instant::now();
    let ray_rep =
        fvr_simd::raycast::render_prepared(&prepared, &cam, &mut ray, None, threads).unwrap();
    let ray_ms = t.elapsed().as_secs_f64() * 1e3;
    let ray_err = rel_l2(&ray, &want);
    println!(
        "N {n} R.N {rn} threads {threads}: Fourier eps {eps:e} (widths {}, estimate {:.1e}) error \
         {fourier_err:.2e}, prepare {prepare_ms:.0} ms, view {fourier_ms:.2} ms (median of 7) | \
         ray caster B-spline {degree} tol {ray_tol:e}: error {ray_err:.2e}, prefilter \
         {ray_prepare_ms:.0} ms, view {ray_ms:.0} ms ({} evaluations) | speed-up per view \
         {:.0}x",
        rep.kernel_width,
        rep.estimate,
        ray_rep.evaluations,
        ray_ms / fourier_ms
    );
}
