//! Exponential cue against plain views, side by side in one process (medians of interleaved
//! repetitions): `cargo run --release -p fvr-simd --example cues -- N EPS THREADS [REPS] [RN..]`.
//!
//! For each R.N: the plain view of the plain plan, the plain view of the cued plan (the planner
//! may widen the base kernel for the cue), and the exponentially cued view; whole views
//! (slice + inverse 2D FFT), plus the per-view kernel build alone.
use fvr_core::phantom::{closed_form_image, demo_blobs, sample};
use fvr_core::{Background, Camera, DepthCue, Frame, ImageSize, Plan, PlanRequest, View};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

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
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(128);
    let eps: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1e-6);
    let threads: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(2);
    let reps: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(30);
    let rns: Vec<f64> = if args.len() > 5 {
        args[5..].iter().filter_map(|s| s.parse().ok()).collect()
    } else {
        vec![1.0, 2.0, 8.0]
    };
    let dims = [n; 3];
    let blobs = demo_blobs(dims);
    let mut volume = vec![0.0f32; n * n * n];
    sample(dims, &blobs, &mut volume).unwrap();
    let size = ImageSize {
        width: n,
        height: n,
    };
    let view = View::along([0.31, 0.52, 0.79]);
    let cam = Camera::new(&view, size, dims).unwrap();
    let plain_plan = Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap();
    let plain_spec =
        fvr_simd::prepare(&plain_plan, &volume, Background::Value(0.0), threads).unwrap();
    let mut img = vec![0.0f32; n * n];
    for rn in rns {
        let r = rn / n as f64;
        let req = PlanRequest {
            max_extinction: r,
            ..PlanRequest::tolerance(eps)
        };
        let Ok(plan) = Plan::new(dims, &req) else {
            println!("R.N {rn}: unreachable at eps {eps:e}");
            continue;
        };
        let spec = fvr_simd::prepare(&plan, &volume, Background::Value(0.0), threads).unwrap();
        let mut plain_r = fvr_simd::Renderer::new(&plain_spec, threads).unwrap();
        let mut cued_r = fvr_simd::Renderer::new(&spec, threads).unwrap();
        let plain = Frame::plain(view, size);
        let cued = Frame {
            cue: DepthCue::Exponential { extinction: r },
            ..plain
        };
        // CUES_ONLY=exp|plain|cued-plain: only that render, `reps` times (for `perf stat`).
        if let Ok(only) = std::env::var("CUES_ONLY") {
            let (r, f) = match only.as_str() {
                "exp" => (&mut cued_r, &cued),
                "cued-plain" => (&mut cued_r, &plain),
                _ => (&mut plain_r, &plain),
            };
            for _ in 0..reps {
                r.render_frame(f, &mut img).unwrap();
            }
            continue;
        }
        let mut want = vec![0.0f32; n * n];
        closed_form_image(&blobs, &cam, r, &mut want).unwrap();
        let rep = cued_r.render_frame(&cued, &mut img).unwrap();
        let err = rel_l2(&img, &want);
        let widths = plan.exponential_widths(r, cam.dir).unwrap();
        let (mut a, mut b, mut c, mut k) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut sc, mut sp) = (Vec::new(), Vec::new());
        let fit = plan.fit_target();
        for _ in 0..reps {
            let t = Instant::now();
            plain_r.render_frame(&plain, &mut img).unwrap();
            a.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            cued_r.render_frame(&plain, &mut img).unwrap();
            b.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            cued_r.render_frame(&cued, &mut img).unwrap();
            c.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            for d in 0..3 {
                std::hint::black_box(plan.exponential_table(d, r * cam.dir[d], fit).unwrap());
            }
            k.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            cued_r.bench_slice_frame(&cued).unwrap();
            sc.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            cued_r.bench_slice_frame(&plain).unwrap();
            sp.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let (a, b, c, k) = (median(a), median(b), median(c), median(k));
        let (sc, sp) = (median(sc), median(sp));
        println!(
            "N {n} eps {eps:e} R.N {rn} threads {threads}: plain plan w {} | cued plan base w {} \
             exp widths {widths:?} (report w {}) | exp error vs closed form {err:.2e} | ms/view: \
             plain-plan plain {a:.3}, cued-plan plain {b:.3}, exp {c:.3} (fvr-core's kernel build {k:.3}; slice only: exp {sc:.3}, cued-plan plain {sp:.3}) | \
             exp/plain {:.2}x (vs plain plan), {:.2}x (vs cued plan's plain)",
            plain_plan.kernel().width,
            plan.kernel().width,
            rep.kernel_width,
            c / a,
            c / b
        );
    }
}
