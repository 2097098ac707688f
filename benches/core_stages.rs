//! Criterion benchmarks of fvr-core's stages (single thread): prepare, slice and image at
//! N = 32, 64, 128 and eps in {1e-2, 1e-3, 1e-6}, on the demo blob phantom, one oblique view.
//!
//! Before timing, each configuration prints one line with its plan, the bytes it uses and its
//! measured error against the phantom's closed-form image, so speed and error come from the
//! same run: `cargo bench --bench core_stages`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use fvr_core::image::synthesize;
use fvr_core::phantom::{closed_form_image, demo_blobs, sample};
use fvr_core::slice::{extract, slice_len};
use fvr_core::{
    prepare, Background, Camera, DepthCue, ImageSize, KernelChoice, KernelFamily, Plan,
    PlanRequest, View,
};
use num_complex::Complex32;
use std::hint::black_box;

const SIZES: [usize; 3] = [32, 64, 128];
const TOLERANCES: [f64; 3] = [1e-2, 1e-3, 1e-6];

fn rel_l2(a: &[f32], b: &[f32]) -> f64 {
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x as f64 - *y as f64).powi(2))
        .sum();
    let den: f64 = b.iter().map(|y| (*y as f64).powi(2)).sum();
    (num / den).sqrt()
}

fn stages(c: &mut Criterion) {
    let view = View::along([0.31, 0.52, 0.79]);
    for n in SIZES {
        let dims = [n, n, n];
        let blobs = demo_blobs(dims);
        let mut volume = vec![0.0f32; n * n * n];
        sample(dims, &blobs, &mut volume).unwrap();
        let size = ImageSize {
            width: n,
            height: n,
        };
        let cam = Camera::new(&view, size, dims).unwrap();
        let mut want = vec![0.0f32; n * n];
        closed_form_image(&blobs, &cam, 0.0, &mut want).unwrap();
        let mut configs: Vec<(String, PlanRequest)> = TOLERANCES
            .iter()
            .map(|&eps| (format!("eps{eps:e}"), PlanRequest::tolerance(eps)))
            .collect();
        // The classic FVR baselines: no padding, no deapodization.
        for (name, family) in [
            ("nearest", KernelFamily::Nearest),
            ("trilinear", KernelFamily::Trilinear),
        ] {
            configs.push((
                name.to_string(),
                PlanRequest {
                    sigma: 1.0,
                    kernel: KernelChoice::Family(family),
                    best_effort: true,
                    ..PlanRequest::default()
                },
            ));
        }
        for (label, request) in configs {
            let plan = Plan::new(dims, &request).unwrap();
            let mem = plan.memory_for_view(&view, size).unwrap();
            let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
            let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
            let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
            let mut img = vec![0.0f32; n * n];
            let id = format!("n{n}/{label}");
            let mut group = c.benchmark_group("core");
            group.sample_size(if n >= 128 { 10 } else { 20 });
            group.bench_function(BenchmarkId::new("prepare", &id), |b| {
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
            let spectrum = prepare(
                &plan,
                &volume,
                Background::Value(0.0),
                &mut spec,
                &mut scratch,
            )
            .unwrap();
            extract(&spectrum, &cam, plan.axis_tables(), |v, _| *v, &mut ws).unwrap();
            let slice: Vec<Complex32> = ws[..slice_len(cam.lu, cam.lv)].to_vec();
            synthesize(&cam, dims, 0.0, &DepthCue::None, &mut ws, &mut img).unwrap();
            eprintln!(
                "config n={n} {label}: kernel {} w={} beta={:.2} sigma={:.2} grid {:?} slice {}x{} | est {:.2e} measured {:.2e} vs closed form | spectrum {} B, prepare scratch {} B, workspace {} B, image {} B",
                plan.kernel().family.name(),
                plan.kernel().width,
                plan.kernel().beta,
                plan.sigma(),
                plan.grid(),
                cam.lu,
                cam.lv,
                plan.estimate().total(),
                rel_l2(&img, &want),
                mem.spectrum_bytes(),
                mem.prepare_scratch_bytes(),
                mem.workspace_bytes(),
                mem.image_bytes()
            );
            group.bench_function(BenchmarkId::new("slice", &id), |b| {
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
            group.bench_function(BenchmarkId::new("image", &id), |b| {
                b.iter_batched_ref(
                    || {
                        let mut w = ws.clone();
                        w[..slice.len()].copy_from_slice(&slice);
                        w
                    },
                    |w| synthesize(&cam, dims, 0.0, &DepthCue::None, w, &mut img).unwrap(),
                    criterion::BatchSize::LargeInput,
                )
            });
            group.finish();
        }
    }
}

criterion_group!(benches, stages);
criterion_main!(benches);
