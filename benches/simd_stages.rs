//! Criterion benchmarks of fvr-simd's stages beside fvr-core's: prepare, slice, image and the
//! full view (slice + inverse 2D FFT + crop) at N = 32, 64, 128 (prepare also at 256), eps in
//! {1e-2, 1e-3, 3e-4, 1e-6}, 1 and 2 threads, on the demo blob phantom and one oblique view,
//! image N x N (a 256^2 slice at N = 128).
//!
//! Before timing, each configuration prints its plan and the measured error of both backends
//! against the phantom's closed-form image, so speed and error come from the same run:
//! `cargo bench --bench simd_stages`. Filter with e.g. `-- 'view/.*n128'`.

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use fvr_core::image::synthesize;
use fvr_core::phantom::{closed_form_image, demo_blobs, sample};
use fvr_core::slice::{extract, slice_len};
use fvr_core::{
    prepare, render_plain, Background, Camera, DepthCue, ImageSize, Plan, PlanRequest, View,
};
use num_complex::Complex32;
use std::hint::black_box;
use std::time::{Duration, Instant};

const SIZES: [usize; 3] = [32, 64, 128];
const TOLERANCES: [f64; 4] = [1e-2, 1e-3, 3e-4, 1e-6];
const THREADS: [usize; 2] = [1, 2];

fn rel_l2(a: &[f32], b: &[f32]) -> f64 {
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x as f64 - *y as f64).powi(2))
        .sum();
    let den: f64 = b.iter().map(|y| (*y as f64).powi(2)).sum();
    (num / den).sqrt()
}

fn phantom(
    n: usize,
) -> (
    Vec<f32>,
    [fvr_core::phantom::Blob; fvr_core::phantom::DEMO_BLOBS],
) {
    let dims = [n, n, n];
    let blobs = demo_blobs(dims);
    let mut volume = vec![0.0f32; n * n * n];
    sample(dims, &blobs, &mut volume).unwrap();
    (volume, blobs)
}

fn prepare_stage(c: &mut Criterion) {
    let mut group = c.benchmark_group("prepare");
    for n in [32, 64, 128, 256] {
        let dims = [n, n, n];
        let (volume, _) = phantom(n);
        let plan = Plan::new(dims, &PlanRequest::tolerance(1e-3)).unwrap();
        let id = format!("n{n}");
        group.sample_size(if n >= 128 { 10 } else { 20 });
        if n >= 256 {
            group.measurement_time(Duration::from_secs(20));
        }
        // fvr-core at 256 takes seconds per run; it is timed up to 128.
        if n <= 128 {
            let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
            let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
            group.bench_function(BenchmarkId::new("core", &id), |b| {
                b.iter(|| {
                    prepare(
                        &plan,
                        black_box(&volume),
                        Background::Value(0.0),
                        &mut spec,
                        &mut scratch,
                    )
                    .map(|_| ())
                    .unwrap()
                })
            });
        }
        for t in THREADS {
            let mut out = fvr_simd::SpectrumBuf::new(&plan);
            group.bench_function(BenchmarkId::new(format!("simd_t{t}"), &id), |b| {
                b.iter(|| {
                    fvr_simd::prepare_into(
                        &plan,
                        black_box(&volume),
                        Background::Value(0.0),
                        t,
                        &mut out,
                    )
                    .unwrap()
                })
            });
        }
    }
    group.finish();
}

fn view_stages(c: &mut Criterion) {
    let view = View::along([0.31, 0.52, 0.79]);
    for n in SIZES {
        let dims = [n, n, n];
        let (volume, blobs) = phantom(n);
        let size = ImageSize {
            width: n,
            height: n,
        };
        let cam = Camera::new(&view, size, dims).unwrap();
        let mut want = vec![0.0f32; n * n];
        closed_form_image(&blobs, &cam, 0.0, &mut want).unwrap();
        for eps in TOLERANCES {
            let plan = Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap();
            let mem = plan.memory_for_view(&view, size).unwrap();
            let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
            let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
            let spectrum = prepare(
                &plan,
                &volume,
                Background::Value(0.0),
                &mut spec,
                &mut scratch,
            )
            .unwrap();
            let simd_spec = fvr_simd::prepare(&plan, &volume, Background::Value(0.0), 2).unwrap();
            let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
            let mut img = vec![0.0f32; n * n];
            render_plain(&spectrum, &view, size, &mut img, &mut ws).unwrap();
            let core_err = rel_l2(&img, &want);
            let mut renderers: Vec<fvr_simd::Renderer> = THREADS
                .iter()
                .map(|&t| fvr_simd::Renderer::new(&simd_spec, t).unwrap())
                .collect();
            let mut simd_img = vec![0.0f32; n * n];
            renderers[1].render(&view, size, &mut simd_img).unwrap();
            eprintln!(
                "config n={n} eps={eps:e}: kernel {} w={} sigma={:.2} grid {:?} slice {}x{} | est {:.2e} | measured vs closed form: core {:.2e} simd {:.2e} | simd vs core {:.2e}",
                plan.kernel().family.name(),
                plan.kernel().width,
                plan.sigma(),
                plan.grid(),
                cam.lu,
                cam.lv,
                plan.estimate().total(),
                core_err,
                rel_l2(&simd_img, &want),
                rel_l2(&simd_img, &img),
            );
            let id = format!("n{n}/eps{eps:e}");
            let samples = if n >= 128 { 20 } else { 30 };

            let mut group = c.benchmark_group("slice");
            group.sample_size(samples);
            group.bench_function(BenchmarkId::new("core", &id), |b| {
                b.iter(|| {
                    extract(
                        &spectrum,
                        &cam,
                        plan.axis_tables(),
                        |v, _| *v,
                        black_box(&mut ws),
                    )
                    .unwrap()
                })
            });
            for (r, t) in renderers.iter_mut().zip(THREADS) {
                group.bench_function(BenchmarkId::new(format!("simd_t{t}"), &id), |b| {
                    b.iter(|| r.bench_slice(black_box(&cam)).unwrap())
                });
            }
            group.finish();

            let mut group = c.benchmark_group("image");
            group.sample_size(samples);
            extract(&spectrum, &cam, plan.axis_tables(), |v, _| *v, &mut ws).unwrap();
            let slice: Vec<Complex32> = ws[..slice_len(cam.lu, cam.lv)].to_vec();
            group.bench_function(BenchmarkId::new("core", &id), |b| {
                b.iter_batched_ref(
                    || {
                        let mut w = ws.clone();
                        w[..slice.len()].copy_from_slice(&slice);
                        w
                    },
                    |w| synthesize(&cam, dims, 0.0, &DepthCue::None, w, &mut img).unwrap(),
                    BatchSize::LargeInput,
                )
            });
            for (r, t) in renderers.iter_mut().zip(THREADS) {
                r.bench_slice(&cam).unwrap();
                r.bench_save();
                group.bench_function(BenchmarkId::new(format!("simd_t{t}"), &id), |b| {
                    b.iter_custom(|iters| {
                        let mut total = Duration::ZERO;
                        for _ in 0..iters {
                            r.bench_restore();
                            let start = Instant::now();
                            r.bench_image(&cam, black_box(&mut simd_img)).unwrap();
                            total += start.elapsed();
                        }
                        total
                    })
                });
            }
            group.finish();

            let mut group = c.benchmark_group("view");
            group.sample_size(samples);
            group.bench_function(BenchmarkId::new("core", &id), |b| {
                b.iter(|| {
                    render_plain(&spectrum, black_box(&view), size, &mut img, &mut ws).unwrap()
                })
            });
            for (r, t) in renderers.iter_mut().zip(THREADS) {
                group.bench_function(BenchmarkId::new(format!("simd_t{t}"), &id), |b| {
                    b.iter(|| r.render(black_box(&view), size, &mut simd_img).unwrap())
                });
            }
            group.finish();
        }
    }
}

criterion_group!(benches, prepare_stage, view_stages);
criterion_main!(benches);
