//! Criterion benchmarks of the fixed-point pipeline against f32, stage by stage (prepare, slice,
//! image), single thread, at N = 32 and 64, on the demo blob phantom, one oblique plain view.
//!
//! Every format uses the same plan (tolerance 1e-3, the f32 plan's kernel), so each stage does
//! the same work in each format. Before timing, each configuration prints one line with its
//! kernel, the bytes of each buffer and its measured error against the phantom's closed form,
//! so speed, memory and error come from the same run: `cargo bench --bench fixed_stages`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use fvr_core::fixed::{Q15, Q31};
use fvr_core::image::synthesize_as;
use fvr_core::kernel::fixed::{FixedAxis, FixedWeight, WideAcc, W15, W31};
use fvr_core::phantom::{closed_form_image, demo_blobs, sample};
use fvr_core::slice::{extract, extract_fixed, slice_len, Weight};
use fvr_core::{
    pixels_to_f32, prepare, prepare_as, Background, Camera, DepthCue, Format, ImageSize, Plan,
    PlanRequest, Precision, View,
};
use num_complex::Complex32;
use std::hint::black_box;

const SIZES: [usize; 2] = [32, 64];
const TOLERANCE: f64 = 1e-3;

fn rel_l2(a: &[f32], b: &[f32]) -> f64 {
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x as f64 - *y as f64).powi(2))
        .sum();
    let den: f64 = b.iter().map(|y| (*y as f64).powi(2)).sum();
    (num / den).sqrt()
}

struct Case {
    n: usize,
    volume: Vec<f32>,
    want: Vec<f32>,
    camera: Camera,
}

fn line(case: &Case, plan: &Plan, p: Precision, img: &[f32]) {
    let mem = plan.memory_as(case.camera.size, p);
    eprintln!(
        "config n={} {p}: kernel {} w={} grid {:?} slice {}x{} | measured {:.2e} vs closed form | spectrum {} B, prepare scratch {} B, workspace {} B, image {} B",
        case.n,
        plan.kernel().family.name(),
        plan.kernel().width,
        plan.grid(),
        case.camera.lu,
        case.camera.lv,
        rel_l2(img, &case.want),
        mem.spectrum_bytes(),
        mem.prepare_scratch_bytes(),
        mem.workspace_bytes(),
        mem.image_bytes()
    );
}

fn f32_stages(c: &mut Criterion, case: &Case) {
    let plan = Plan::new([case.n; 3], &PlanRequest::tolerance(TOLERANCE)).unwrap();
    let cam = case.camera;
    let mem = plan.memory_as(cam.size, Precision::F32);
    let mut spec = vec![Complex32::new(0.0, 0.0); mem.spectrum];
    let mut scratch = vec![Complex32::new(0.0, 0.0); mem.prepare_scratch];
    let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
    let mut img = vec![0.0f32; mem.image];
    let id = format!("n{}", case.n);
    let mut group = c.benchmark_group("stages/f32");
    group.sample_size(10);
    group.bench_function(BenchmarkId::new("prepare", &id), |b| {
        b.iter(|| {
            prepare(
                &plan,
                black_box(&case.volume),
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
        &case.volume,
        Background::Value(0.0),
        &mut spec,
        &mut scratch,
    )
    .unwrap();
    let dims = plan.dims();
    extract(&spectrum, &cam, plan.axis_tables(), |v, _| *v, &mut ws).unwrap();
    let slice: Vec<Complex32> = ws[..slice_len(cam.lu, cam.lv)].to_vec();
    fvr_core::image::synthesize(&cam, dims, 0.0, &DepthCue::None, &mut ws, &mut img).unwrap();
    line(case, &plan, Precision::F32, &img);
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
            |w| fvr_core::image::synthesize(&cam, dims, 0.0, &DepthCue::None, w, &mut img).unwrap(),
            criterion::BatchSize::LargeInput,
        )
    });
    group.finish();
}

fn fixed_stages<S, W>(c: &mut Criterion, case: &Case)
where
    S: Format<Work = fvr_core::fixed::CQ31>,
    W: FixedWeight + Weight<S::Spec>,
    <W as Weight<S::Spec>>::Acc: WideAcc,
{
    let p = S::PRECISION;
    let plan = Plan::new(
        [case.n; 3],
        &PlanRequest {
            best_effort: true,
            ..PlanRequest::tolerance(TOLERANCE)
        },
    )
    .unwrap();
    let cam = case.camera;
    let mem = plan.memory_as(cam.size, p);
    let mut spec = vec![S::SPEC_ZERO; mem.spectrum];
    let mut scratch = vec![S::SPEC_ZERO; mem.prepare_scratch];
    let mut ws = vec![S::WORK_ZERO; mem.workspace];
    let mut img = vec![S::PIXEL_ZERO; mem.image];
    let id = format!("n{}", case.n);
    let mut group = c.benchmark_group(format!("stages/{p}"));
    group.sample_size(10);
    group.bench_function(BenchmarkId::new("prepare", &id), |b| {
        b.iter(|| {
            prepare_as::<S, f32>(
                &plan,
                black_box(&case.volume),
                Background::Value(0.0),
                &mut spec,
                &mut scratch,
            )
            .map(|_| ())
            .unwrap()
        })
    });
    let spectrum = prepare_as::<S, f32>(
        &plan,
        &case.volume,
        Background::Value(0.0),
        &mut spec,
        &mut scratch,
    )
    .unwrap();
    let t = plan.axis_tables();
    let axes = [
        FixedAxis::<W>::real(t[0]).unwrap(),
        FixedAxis::<W>::real(t[1]).unwrap(),
        FixedAxis::<W>::real(t[2]).unwrap(),
    ];
    let refs = [&axes[0], &axes[1], &axes[2]];
    let dims = plan.dims();
    let centre = spectrum.centre();
    let e = extract_fixed(&spectrum, &cam, refs, &mut ws)
        .unwrap()
        .exponent;
    let slice = ws[..slice_len(cam.lu, cam.lv)].to_vec();
    let exp =
        synthesize_as::<S>(&cam, dims, centre, &DepthCue::None, e, &mut ws, &mut img).unwrap();
    let mut out = vec![0.0f32; img.len()];
    pixels_to_f32::<S>(&img, exp, &mut out);
    line(case, &plan, p, &out);
    group.bench_function(BenchmarkId::new("slice", &id), |b| {
        b.iter(|| extract_fixed(&spectrum, &cam, refs, black_box(&mut ws)).unwrap())
    });
    group.bench_function(BenchmarkId::new("image", &id), |b| {
        b.iter_batched_ref(
            || {
                let mut w = ws.clone();
                w[..slice.len()].copy_from_slice(&slice);
                w
            },
            |w| synthesize_as::<S>(&cam, dims, centre, &DepthCue::None, e, w, &mut img).unwrap(),
            criterion::BatchSize::LargeInput,
        )
    });
    group.finish();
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
        let camera = Camera::new(&view, size, dims).unwrap();
        let mut want = vec![0.0f32; n * n];
        closed_form_image(&blobs, &camera, 0.0, &mut want).unwrap();
        let case = Case {
            n,
            volume,
            want,
            camera,
        };
        f32_stages(c, &case);
        fixed_stages::<Q31, W31>(c, &case);
        fixed_stages::<Q15, W15>(c, &case);
    }
}

criterion_group!(benches, stages);
criterion_main!(benches);
