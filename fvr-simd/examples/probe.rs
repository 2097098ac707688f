//! Quick timing probe (min and median of repeated runs, robust on a shared machine):
//! `cargo run --release -p fvr-simd --example probe -- N EPS THREADS [REPS]`.
use fvr_core::phantom::{demo_blobs, sample};
use fvr_core::{Background, Camera, ImageSize, Plan, PlanRequest, View};
use std::time::Instant;

fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2])
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(128);
    let eps: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3e-4);
    let threads: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let reps: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(50);
    let dims = [n, n, n];
    let mut volume = vec![0.0f32; n * n * n];
    sample(dims, &demo_blobs(dims), &mut volume).unwrap();
    let plan = Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap();
    let mut spec = fvr_simd::SpectrumBuf::new(&plan);
    let mut prep = Vec::new();
    for _ in 0..3.max(reps / 10) {
        let t = Instant::now();
        fvr_simd::prepare_into(&plan, &volume, Background::Value(0.0), threads, &mut spec).unwrap();
        prep.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let view = View::along([0.31, 0.52, 0.79]);
    let size = ImageSize {
        width: n,
        height: n,
    };
    let cam = Camera::new(&view, size, dims).unwrap();
    let mut r = fvr_simd::Renderer::new(&spec, threads).unwrap();
    let mut img = vec![0.0f32; n * n];
    let (mut sl, mut im, mut vw) = (Vec::new(), Vec::new(), Vec::new());
    let mut crit = Vec::new();
    r.render(&view, size, &mut img).unwrap();
    for _ in 0..reps {
        let t = Instant::now();
        r.bench_slice(&cam).unwrap();
        sl.push(t.elapsed().as_secs_f64() * 1e3);
        r.bench_save();
        r.bench_restore();
        let t = Instant::now();
        r.bench_image(&cam, &mut img).unwrap();
        im.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        r.render(&view, size, &mut img).unwrap();
        vw.push(t.elapsed().as_secs_f64() * 1e3);
        let busy = r.bench_busy();
        let p1 = busy.iter().map(|b| b[0]).fold(0.0, f64::max);
        let p2 = busy.iter().map(|b| b[1]).fold(0.0, f64::max);
        crit.push((p1 + p2) * 1e3);
        if std::env::var("PROBE_SHARES").is_ok() {
            println!(
                "shares {:?}",
                busy.iter()
                    .map(|b| [b[0] * 1e3, b[1] * 1e3])
                    .collect::<Vec<_>>()
            );
        }
    }
    let blobs = demo_blobs(dims);
    let mut want = vec![0.0f32; n * n];
    fvr_core::phantom::closed_form_image(&blobs, &cam, 0.0, &mut want).unwrap();
    r.render(&view, size, &mut img).unwrap();
    let num: f64 = img
        .iter()
        .zip(&want)
        .map(|(a, b)| (*a as f64 - *b as f64).powi(2))
        .sum();
    let den: f64 = want.iter().map(|b| (*b as f64).powi(2)).sum();
    println!(
        "measured error vs closed form {:.2e} (estimate {:.2e})",
        (num / den).sqrt(),
        plan.estimate().total()
    );
    // fvr-core side by side (one thread), same plan, view and size.
    let (mut cprep, mut csl, mut cim, mut cvw) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut cspec = vec![num_complex::Complex32::new(0.0, 0.0); plan.spectrum_len()];
    let mut cscratch = vec![num_complex::Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
    let core_prep_reps = if n >= 128 { 2 } else { 5 };
    for _ in 0..core_prep_reps {
        let t = Instant::now();
        fvr_core::prepare(
            &plan,
            &volume,
            Background::Value(0.0),
            &mut cspec,
            &mut cscratch,
        )
        .unwrap();
        cprep.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let cs = fvr_core::prepare(
        &plan,
        &volume,
        Background::Value(0.0),
        &mut cspec,
        &mut cscratch,
    )
    .unwrap();
    let mem = plan.memory_for_view(&view, size).unwrap();
    let mut ws = vec![num_complex::Complex32::new(0.0, 0.0); mem.workspace];
    let core_reps = (reps / 4).max(3);
    for _ in 0..core_reps {
        let t = Instant::now();
        fvr_core::slice::extract(&cs, &cam, plan.axis_tables(), |v, _| *v, &mut ws).unwrap();
        csl.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        fvr_core::image::synthesize(
            &cam,
            dims,
            0.0,
            &fvr_core::DepthCue::None,
            &mut ws,
            &mut img,
        )
        .unwrap();
        cim.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        fvr_core::render_plain(&cs, &view, size, &mut img, &mut ws).unwrap();
        cvw.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let (cp, _) = stats(cprep);
    let (cs0, _) = stats(csl);
    let (ci0, _) = stats(cim);
    let (cv0, _) = stats(cvw);
    println!(
        "core (1 thread) min: prepare {cp:.3} | slice {cs0:.3} | image {ci0:.3} | view {cv0:.3} ms"
    );
    let (p0, p1) = stats(prep);
    let (s0, s1) = stats(sl);
    let (i0, i1) = stats(im);
    let (v0, v1) = stats(vw);
    let (c0, c1) = stats(crit);
    println!(
        "n={n} eps={eps:e} w={} deg={} t={threads} slice {}x{}: prepare min {p0:.3} med {p1:.3} | slice min {s0:.3} med {s1:.3} | image min {i0:.3} med {i1:.3} | view min {v0:.3} med {v1:.3} | view critical path (largest share per phase) min {c0:.3} med {c1:.3} ms",
        plan.kernel().width, plan.table().degree(), cam.lu, cam.lv
    );
}
