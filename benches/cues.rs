//! Criterion benchmarks of the depth cues against plain views (fvr-core, single thread): the
//! cost of an exponentially cued view relative to a plain one at the same tolerance and N, by
//! R.N, plus the paper's widened-filter route and the Taylor and linear cues.
//!
//! Each configuration first prints one line with the plan (sigma, widths per axis for a view
//! along an axis and along the diagonal) and the measured error against the closed-form blob
//! image, so error and time come from one run: `cargo bench --bench cues`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use fvr_core::phantom::{closed_form_image, demo_blobs, sample};
use fvr_core::{
    prepare, render, Background, Camera, DepthCue, Frame, ImageSize, Plan, PlanRequest, View,
};
use num_complex::Complex32;
use std::hint::black_box;

fn rel_l2(a: &[f32], b: &[f32]) -> f64 {
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x as f64 - *y as f64).powi(2))
        .sum();
    let den: f64 = b.iter().map(|y| (*y as f64).powi(2)).sum();
    (num / den).sqrt()
}

struct Setup {
    plan: Plan,
    spec: Vec<Complex32>,
}

fn setup(volume: &[f32], n: usize, request: PlanRequest) -> Option<Setup> {
    let plan = Plan::new([n; 3], &request).ok()?;
    let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
    let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
    prepare(
        &plan,
        volume,
        Background::Value(0.0),
        &mut spec,
        &mut scratch,
    )
    .ok()?;
    Some(Setup { plan, spec })
}

fn cues(c: &mut Criterion) {
    let n = 64;
    let dims = [n; 3];
    let blobs = demo_blobs(dims);
    let mut volume = vec![0.0f32; n * n * n];
    sample(dims, &blobs, &mut volume).unwrap();
    let size = ImageSize {
        width: n,
        height: n,
    };
    let views = [
        ("oblique", View::along([0.31, 0.52, 0.79])),
        ("axis", View::along([0.0, 0.0, 1.0])),
    ];
    let mut group = c.benchmark_group("cues");
    group.sample_size(20);
    for eps in [1e-4, 1e-6] {
        let plain_plan = setup(&volume, n, PlanRequest::tolerance(eps)).unwrap();
        for rn in [0.0, 1.0, 2.0, 4.0, 8.0] {
            let r = rn / n as f64;
            let Some(cued) = setup(
                &volume,
                n,
                PlanRequest {
                    max_extinction: r,
                    ..PlanRequest::tolerance(eps)
                },
            ) else {
                eprintln!("config eps={eps:e} R.N={rn}: unreachable in f32");
                continue;
            };
            for (name, view) in views {
                let cam = Camera::new(&view, size, dims).unwrap();
                let mut want = vec![0.0f32; n * n];
                closed_form_image(&blobs, &cam, r, &mut want).unwrap();
                let mem = cued.plan.memory_for_view(&view, size).unwrap();
                let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
                let mut img = vec![0.0f32; n * n];
                let frame = Frame {
                    view,
                    size,
                    cue: DepthCue::Exponential { extinction: r },
                    light: None,
                };
                let spectrum = fvr_core::Spectrum::from_parts(&cued.plan, &cued.spec, 0.0).unwrap();
                let rep = render(&spectrum, &frame, &mut img, &mut ws).unwrap();
                eprintln!(
                    "config eps={eps:e} R.N={rn} {name}: sigma {:.2} plain w {} (plain-only plan w {}), cued widths {:?}, est {:.2e}, measured {:.2e} vs closed form",
                    cued.plan.sigma(),
                    cued.plan.kernel().width,
                    plain_plan.plan.kernel().width,
                    cued.plan.exponential_widths(r, cam.dir).unwrap(),
                    rep.estimate,
                    rel_l2(&img, &want)
                );
                let id = format!("n{n}/eps{eps:e}/rn{rn}/{name}");
                group.bench_function(BenchmarkId::new("exp", &id), |b| {
                    b.iter(|| render(&spectrum, black_box(&frame), &mut img, &mut ws).unwrap())
                });
                if rn == 0.0 {
                    let plain =
                        fvr_core::Spectrum::from_parts(&plain_plan.plan, &plain_plan.spec, 0.0)
                            .unwrap();
                    let f = Frame::plain(view, size);
                    group.bench_function(BenchmarkId::new("plain", &id), |b| {
                        b.iter(|| render(&plain, black_box(&f), &mut img, &mut ws).unwrap())
                    });
                }
                if rn == 2.0 && name == "oblique" {
                    for (label, cue) in [
                        (
                            "paper-w16",
                            DepthCue::ExponentialConvolved {
                                extinction: r,
                                width: 16,
                            },
                        ),
                        (
                            "taylor4",
                            DepthCue::Taylor {
                                extinction: r,
                                order: 4,
                            },
                        ),
                        (
                            "linear",
                            DepthCue::Linear {
                                average: 1.0,
                                slope: -r,
                            },
                        ),
                    ] {
                        let f = Frame { cue, ..frame };
                        render(&spectrum, &f, &mut img, &mut ws).unwrap();
                        eprintln!("config eps={eps:e} R.N={rn} {name} {label}: measured {:.2e} vs closed form (exp)", rel_l2(&img, &want));
                        group.bench_function(BenchmarkId::new(label, &id), |b| {
                            b.iter(|| render(&spectrum, black_box(&f), &mut img, &mut ws).unwrap())
                        });
                    }
                }
            }
        }
    }
    group.finish();
}

criterion_group!(benches, cues);
criterion_main!(benches);
