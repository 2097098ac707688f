//! fvr-simd against the exact band-limited model (brute-force f64 DTFT) and against fvr-core:
//! every view kind of `common::test_views`, even/odd/non-cubic volumes and image sizes, eps in
//! {1e-2, 1e-3, 1e-6}, 1 and 2 threads, spectra swapped between the backends, bitwise
//! repeatability, and bad input.

mod common;

use common::*;
use fvr_core::error::Buffer;
use fvr_core::{
    prepare, render_plain, Background, Camera, Error, ImageSize, Plan, PlanRequest, Spectrum, View,
};
use num_complex::Complex32;

const TOLERANCES: [f64; 3] = [1e-2, 1e-3, 1e-6];

fn core_spectrum(plan: &Plan, volume: &[f32], bg: Background) -> fvr_simd::SpectrumBuf {
    let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
    let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
    let s = prepare(plan, volume, bg, &mut spec, &mut scratch).unwrap();
    fvr_simd::SpectrumBuf::from_spectrum(&s)
}

fn core_image(spectrum: &Spectrum, view: &View, size: ImageSize) -> Vec<f32> {
    let mem = spectrum.plan().memory_for_view(view, size).unwrap();
    let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
    let mut img = vec![0.0f32; size.width * size.height];
    render_plain(spectrum, view, size, &mut img, &mut ws).unwrap();
    img
}

fn to_f64(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| x as f64).collect()
}

/// Relative L2 difference of two spectra.
fn spectrum_diff(a: &[Complex32], b: &[Complex32]) -> f64 {
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm_sqr() as f64)
        .sum();
    let den: f64 = b.iter().map(|y| y.norm_sqr() as f64).sum();
    (num / den).sqrt()
}

#[test]
fn prepare_matches_core_to_roundoff() {
    for (dims, seed) in [
        ([30, 28, 32], 1u64),
        ([21, 17, 25], 2),
        ([16, 16, 16], 3),
        ([5, 3, 2], 4),
        ([1, 7, 9], 5),
        ([40, 12, 20], 6),
    ] {
        let volume: Vec<f32> = sample_blobs(dims, &random_blobs(dims, 4, seed))
            .iter()
            .map(|v| v + 0.25)
            .collect();
        for sigma in [2.0, 1.25] {
            let req = PlanRequest {
                sigma,
                ..PlanRequest::tolerance(1e-3)
            };
            let plan = Plan::new(dims, &req).unwrap();
            let want = core_spectrum(&plan, &volume, Background::BorderMedian);
            for threads in [1, 2, 3] {
                let got =
                    fvr_simd::prepare(&plan, &volume, Background::BorderMedian, threads).unwrap();
                assert_eq!(got.data().len(), want.data().len());
                assert_eq!(got.background(), want.background(), "{dims:?}");
                let d = spectrum_diff(got.data(), want.data());
                assert!(
                    d < 2e-6,
                    "{dims:?} sigma {sigma} threads {threads}: {d:.2e}"
                );
            }
        }
    }
}

#[test]
fn prepare_is_deterministic_and_reuses_storage() {
    let dims = [24, 20, 18];
    let volume = sample_blobs(dims, &random_blobs(dims, 3, 9));
    let plan = Plan::new(dims, &PlanRequest::tolerance(1e-3)).unwrap();
    let a = fvr_simd::prepare(&plan, &volume, Background::Value(0.0), 2).unwrap();
    let mut b = fvr_simd::SpectrumBuf::new(&plan);
    fvr_simd::prepare_into(&plan, &volume, Background::Value(0.0), 1, &mut b).unwrap();
    assert_eq!(a.data(), b.data(), "1 and 2 threads");
    fvr_simd::prepare_into(&plan, &volume, Background::Value(0.0), 2, &mut b).unwrap();
    assert_eq!(a.data(), b.data(), "repeat into the same storage");
    // The benchmark's alternative z pass (gather + rustfft) computes the same spectrum.
    fvr_simd::prepare::prepare_with_engine(
        &plan,
        &volume,
        Background::Value(0.0),
        2,
        &mut b,
        fvr_simd::prepare::StridedEngine::RustFftGather,
    )
    .unwrap();
    assert!(spectrum_diff(b.data(), a.data()) < 1e-6);
}

/// For each view: the exact image once, then every eps, both prepares, both renderers and
/// 1 and 2 threads against it and against fvr-core.
fn sweep(name: &str, volume: &[f32], dims: [usize; 3], views: &[View]) {
    let plans: Vec<Plan> = TOLERANCES
        .iter()
        .map(|&eps| Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap())
        .collect();
    let core_specs: Vec<_> = plans
        .iter()
        .map(|p| core_spectrum(p, volume, Background::Value(0.0)))
        .collect();
    let simd_specs: Vec<_> = plans
        .iter()
        .map(|p| fvr_simd::prepare(p, volume, Background::Value(0.0), 2).unwrap())
        .collect();
    let mut renderers: Vec<Vec<fvr_simd::Renderer>> = [1, 2]
        .iter()
        .map(|&t| {
            simd_specs
                .iter()
                .map(|s| fvr_simd::Renderer::new(s, t).unwrap())
                .collect()
        })
        .collect();
    let mut worst = [[0.0f64; 2]; 3];
    for (i, view) in views.iter().enumerate() {
        let mut size = covering_size(view, dims);
        match i % 3 {
            1 => {
                size = ImageSize {
                    width: size.width + 1,
                    height: size.height - 1,
                }
            }
            2 => {
                size = ImageSize {
                    width: size.width + 3,
                    height: size.height,
                }
            }
            _ => {}
        }
        let cam = Camera::new(view, size, dims).unwrap();
        let exact = exact_image(volume, dims, &cam, 0.0);
        for (j, eps) in TOLERANCES.iter().enumerate() {
            let core_img = core_image(&core_specs[j].spectrum().unwrap(), view, size);
            let core_err = rel_l2(&core_img, &exact);
            let mut first: Option<Vec<f32>> = None;
            for (ti, rs) in renderers.iter_mut().enumerate() {
                let mut img = vec![0.0f32; size.width * size.height];
                let got = rs[j].render(view, size, &mut img).unwrap();
                assert_eq!(got, cam);
                let err = rel_l2(&img, &exact);
                let vs_core = rel_l2(&img, &to_f64(&core_img));
                worst[j][0] = worst[j][0].max(err);
                worst[j][1] = worst[j][1].max(vs_core);
                let ctx = format!(
                    "{name}: view {:?} size {}x{} eps {eps:e} threads {}",
                    view.direction,
                    size.width,
                    size.height,
                    ti + 1
                );
                assert!(err <= *eps, "{ctx}: error {err:.3e} (core {core_err:.3e})");
                assert!(vs_core <= *eps, "{ctx}: vs core {vs_core:.3e}");
                // The same request again: bitwise the same image.
                let mut again = vec![0.0f32; img.len()];
                rs[j].render(view, size, &mut again).unwrap();
                assert_eq!(img, again, "{ctx}: repeat");
                match &first {
                    None => first = Some(img),
                    Some(f) => assert_eq!(f, &img, "{ctx}: 1 vs 2 threads"),
                }
            }
            // The spectra are interchangeable: core's with the SIMD renderer, the SIMD one
            // with core's renderer.
            let mut swapped = fvr_simd::Renderer::new(&core_specs[j], 2).unwrap();
            let mut img = vec![0.0f32; size.width * size.height];
            swapped.render(view, size, &mut img).unwrap();
            assert!(
                rel_l2(&img, &exact) <= *eps,
                "{name}: core spectrum, simd renderer"
            );
            let img = core_image(&simd_specs[j].spectrum().unwrap(), view, size);
            assert!(
                rel_l2(&img, &exact) <= *eps,
                "{name}: simd spectrum, core renderer"
            );
        }
    }
    for (j, eps) in TOLERANCES.iter().enumerate() {
        eprintln!(
            "{name}: eps {eps:e} w {} worst vs exact {:.2e} worst vs core {:.2e}",
            plans[j].kernel().width,
            worst[j][0],
            worst[j][1]
        );
    }
}

#[test]
fn smooth_volume_matches_exact_and_core() {
    let dims = [30, 28, 32];
    let volume = sample_blobs(dims, &random_blobs(dims, 6, 7));
    sweep("blobs 30x28x32", &volume, dims, &test_views(7, 11));
}

#[test]
fn odd_volume_matches_exact_and_core() {
    let dims = [21, 17, 25];
    let volume = sample_blobs(dims, &random_blobs(dims, 4, 3));
    sweep("blobs 21x17x25", &volume, dims, &test_views(7, 5));
}

#[test]
fn hard_volume_matches_exact_and_core() {
    let dims = [31, 24, 27];
    sweep(
        "sphere+slab 31x24x27",
        &sphere_and_slab(dims),
        dims,
        &test_views(5, 23),
    );
}

#[test]
fn tiny_and_flat_volumes_match_core() {
    // Grids of 4 or 8 cells: the kernel wraps around the whole period, x taps mirror and
    // alias onto each other; the scalar fallback and the lane windows must agree with core.
    for dims in [[1, 1, 1], [2, 3, 1], [5, 3, 2], [3, 9, 4]] {
        let volume: Vec<f32> = (0..dims.iter().product::<usize>())
            .map(|i| ((i * 37) % 11) as f32 * 0.1 + 0.5)
            .collect();
        for eps in [1e-2, 1e-6] {
            let plan = Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap();
            let core = core_spectrum(&plan, &volume, Background::Value(0.0));
            for view in test_views(3, 17) {
                let size = covering_size(&view, dims);
                let want = core_image(&core.spectrum().unwrap(), &view, size);
                for threads in [1, 2] {
                    let mut r = fvr_simd::Renderer::new(&core, threads).unwrap();
                    let mut img = vec![0.0f32; size.width * size.height];
                    r.render(&view, size, &mut img).unwrap();
                    let d = rel_l2(&img, &to_f64(&want));
                    assert!(d <= eps.max(1e-6), "{dims:?} eps {eps:e} {view:?}: {d:.2e}");
                }
            }
        }
    }
}

#[test]
fn background_box_term_matches_exact() {
    let dims = [24, 20, 22];
    let volume: Vec<f32> = sample_blobs(dims, &random_blobs(dims, 3, 5))
        .iter()
        .map(|v| v * 300.0 - 1000.0)
        .collect();
    let plan = Plan::new(dims, &PlanRequest::tolerance(1e-4)).unwrap();
    let spec = fvr_simd::prepare(&plan, &volume, Background::BorderMedian, 2).unwrap();
    assert_eq!(spec.background(), -1000.0);
    let mut r = fvr_simd::Renderer::new(&spec, 2).unwrap();
    for view in test_views(3, 77) {
        let size = covering_size(&view, dims);
        let cam = Camera::new(&view, size, dims).unwrap();
        let exact = exact_image(&volume, dims, &cam, -1000.0);
        let mut img = vec![0.0f32; size.width * size.height];
        r.render(&view, size, &mut img).unwrap();
        let err = rel_l2(&img, &exact);
        assert!(err <= 1e-4, "{view:?}: {err:.3e}");
    }
}

#[test]
fn bad_input_is_an_error() {
    let dims = [8, 8, 8];
    let plan = Plan::new(dims, &PlanRequest::default()).unwrap();
    let good = vec![1.0f32; 512];
    assert_eq!(
        fvr_simd::prepare(&plan, &good[..511], Background::Value(0.0), 2).unwrap_err(),
        Error::BufferSize {
            buffer: Buffer::Volume,
            needed: 512,
            got: 511
        }
    );
    // Samples near f32's range overflow the transform's sums: refused, as fvr-core refuses
    // them (fvr-simd used to return the inf / NaN spectrum), on every thread count and into
    // reused storage, which is then left with nothing to render.
    let huge: Vec<f32> = (0..512)
        .map(|i| if i % 3 == 0 { 3.0e38 } else { -2.5e38 })
        .collect();
    let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
    let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
    assert_eq!(
        prepare(
            &plan,
            &huge,
            Background::Value(0.0),
            &mut spec,
            &mut scratch
        )
        .unwrap_err(),
        Error::SpectrumOverflow
    );
    for threads in [1, 2, 3] {
        assert_eq!(
            fvr_simd::prepare(&plan, &huge, Background::Value(0.0), threads).unwrap_err(),
            Error::SpectrumOverflow
        );
        let mut buf = fvr_simd::prepare(&plan, &good, Background::Value(0.0), threads).unwrap();
        let err = fvr_simd::prepare_into(&plan, &huge, Background::Value(0.0), threads, &mut buf);
        assert_eq!(err, Err(Error::SpectrumOverflow));
        assert!(buf.spectrum().is_err());
        fvr_simd::prepare_into(&plan, &good, Background::Value(0.0), threads, &mut buf).unwrap();
        assert!(buf.spectrum().is_ok());
    }
    let mut nan = good.clone();
    nan[100] = f32::NAN;
    assert_eq!(
        fvr_simd::prepare(&plan, &nan, Background::Value(0.0), 2).unwrap_err(),
        Error::NonFiniteSample { index: 100 }
    );
    assert_eq!(
        fvr_simd::prepare(&plan, &good, Background::Value(f32::INFINITY), 1).unwrap_err(),
        Error::InvalidBackground
    );
    // Zero threads means one per core.
    let spec = fvr_simd::prepare(&plan, &good, Background::Value(0.0), 0).unwrap();
    let mut r = fvr_simd::Renderer::new(&spec, 0).unwrap();
    assert!(r.threads() >= 1);
    let size = ImageSize {
        width: 12,
        height: 10,
    };
    let mut img = vec![0.0f32; 120];
    assert_eq!(
        r.render(&View::along([0.0, 0.0, 0.0]), size, &mut img),
        Err(Error::InvalidView)
    );
    assert_eq!(
        r.render(&View::along([0.0, 1.0, 0.0]), size, &mut img),
        Err(Error::UpParallelToView)
    );
    assert!(matches!(
        r.render(&View::along([0.0, 0.0, 1.0]), size, &mut img[..119]),
        Err(Error::BufferSize {
            buffer: Buffer::Image,
            ..
        })
    ));
    assert!(matches!(
        r.render(
            &View::along([0.0, 0.0, 1.0]),
            ImageSize {
                width: 0,
                height: 3
            },
            &mut img
        ),
        Err(Error::InvalidImageSize { .. })
    ));
    assert!(matches!(
        r.render(
            &View::along([0.0, 0.0, 1.0]),
            ImageSize {
                width: 5000,
                height: 3
            },
            &mut img
        ),
        Err(Error::InvalidImageSize { .. })
    ));
    // A spectrum from a different plan cannot be built from too little data.
    let other = Plan::new([16, 16, 16], &PlanRequest::default()).unwrap();
    assert_eq!(
        Spectrum::from_parts(&other, spec.data(), 0.0).unwrap_err(),
        Error::SpectrumMismatch
    );
    // An axis view of a constant volume is the sum along the ray: 8 per pixel.
    r.render(&View::along([0.0, 0.0, 1.0]), size, &mut img)
        .unwrap();
    let cam = Camera::new(&View::along([0.0, 0.0, 1.0]), size, dims).unwrap();
    let exact = exact_image(&good, dims, &cam, 0.0);
    assert!(rel_l2(&img, &exact) < 1e-3);
}

#[test]
fn every_kernel_width_matches_core() {
    // Widths 1 (nearest), 2 (trilinear), 3..=8 (fast paths compiled per width) and 10, 12
    // (general path only), on even, odd and non-cubic volumes.
    use fvr_core::{KernelChoice, KernelFamily, KernelShape};
    for dims in [[20, 16, 24], [15, 21, 9]] {
        let volume = sample_blobs(dims, &random_blobs(dims, 3, 31));
        let mut shapes: Vec<(KernelShape, f64)> = vec![
            (
                KernelShape {
                    family: KernelFamily::Nearest,
                    width: 1,
                    beta: 0.0,
                },
                1.0,
            ),
            (
                KernelShape {
                    family: KernelFamily::Trilinear,
                    width: 2,
                    beta: 0.0,
                },
                1.0,
            ),
        ];
        for width in [3, 4, 5, 6, 7, 8, 10, 12] {
            shapes.push((
                KernelShape {
                    family: KernelFamily::ExpSemicircle,
                    width,
                    beta: 2.3 * width as f64,
                },
                2.0,
            ));
        }
        for (shape, sigma) in shapes {
            let req = PlanRequest {
                tolerance: 0.5,
                sigma,
                kernel: KernelChoice::Fixed(shape),
                best_effort: true,
                ..PlanRequest::default()
            };
            let plan = Plan::new(dims, &req).unwrap();
            let core = core_spectrum(&plan, &volume, Background::Value(0.0));
            let simd = fvr_simd::prepare(&plan, &volume, Background::Value(0.0), 2).unwrap();
            let mut r = fvr_simd::Renderer::new(&simd, 2).unwrap();
            for view in test_views(2, 3) {
                let size = covering_size(&view, dims);
                let want = core_image(&core.spectrum().unwrap(), &view, size);
                let mut img = vec![0.0f32; size.width * size.height];
                r.render(&view, size, &mut img).unwrap();
                let d = rel_l2(&img, &to_f64(&want));
                assert!(d < 2e-6, "{dims:?} w={} {view:?}: {d:.2e}", shape.width);
            }
        }
    }
}

/// fvr-core's image of `frame` for every spectrum of `specs` (its `render_channels`).
fn core_frame(
    specs: &[fvr_simd::SpectrumBuf],
    frame: &fvr_core::Frame,
) -> (Vec<Vec<f32>>, fvr_core::FrameReport) {
    let spectra: Vec<Spectrum> = specs.iter().map(|s| s.spectrum().unwrap()).collect();
    let refs: Vec<&Spectrum> = spectra.iter().collect();
    let mem = spectra[0]
        .plan()
        .memory_for_view(&frame.view, frame.size)
        .unwrap();
    let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
    let n = frame.size.width * frame.size.height;
    let mut imgs = vec![vec![0.0f32; n]; specs.len()];
    let mut views: Vec<&mut [f32]> = imgs.iter_mut().map(|i| i.as_mut_slice()).collect();
    let rep = fvr_core::render_channels(&refs, frame, &mut views, &mut ws).unwrap();
    (imgs, rep)
}

/// Every depth cue, with and without shading, 1 and 2 threads, against fvr-core's render of
/// the same frame (same kernels and estimate), and the exponential cue against the closed form.
#[test]
fn every_cue_and_shading_matches_core() {
    use fvr_core::{DepthCue, Frame, Light};
    let dims = [30, 28, 32];
    let blobs = random_blobs(dims, 6, 41);
    let volume = sample_blobs(dims, &blobs);
    let light = Light {
        direction: [0.4, 0.8, -0.3],
        ambient: 0.4,
        diffuse: 0.9,
    };
    use fvr_core::CueWidths::{Fitted, WorstCase};
    let mut fitted_narrower = 0;
    // (eps, R N of the views, R N the plan is made for, widths): fitted widths on a plan made
    // for plain views fit from its base width (its exponential views are beyond the plan's
    // extinction, checked one by one).
    for (eps, rn, planned_rn, cue_widths) in [
        (1e-4, 2.0, 2.0, WorstCase),
        (1e-6, 2.0, 2.0, WorstCase),
        (1e-4, 8.0, 8.0, WorstCase),
        (1e-6, 2.0, 0.0, Fitted),
        (1e-4, 4.0, 0.0, Fitted),
    ] {
        let r = rn / 32.0;
        let req = PlanRequest {
            max_extinction: planned_rn / 32.0,
            cue_widths,
            ..PlanRequest::tolerance(eps)
        };
        let plan = Plan::new(dims, &req).unwrap();
        let spec = fvr_simd::prepare(&plan, &volume, Background::Value(0.0), 2).unwrap();
        let cues = [
            DepthCue::None,
            DepthCue::Exponential { extinction: r },
            DepthCue::ExponentialConvolved {
                extinction: r,
                width: 0,
            },
            DepthCue::ExponentialConvolved {
                extinction: r,
                width: 16,
            },
            DepthCue::Taylor {
                extinction: r,
                order: 3,
            },
            DepthCue::Linear {
                average: 1.0,
                slope: -r,
            },
        ];
        let mut renderers: Vec<fvr_simd::Renderer> = [1, 2]
            .iter()
            .map(|&t| fvr_simd::Renderer::new(&spec, t).unwrap())
            .collect();
        let mut worst = [0.0f64; 6];
        let mut widest = 0;
        let mut narrower = 0;
        let cue_index = |c: &DepthCue| cues.iter().position(|x| x == c).unwrap_or(0);
        for (vi, view) in test_views(2, 19).into_iter().enumerate() {
            let size = covering_size(&view, dims);
            for cue in cues {
                for lit in [None, Some(light)] {
                    if lit.is_some() && vi % 2 == 1 && !matches!(cue, DepthCue::Exponential { .. })
                    {
                        continue;
                    }
                    let frame = Frame {
                        view,
                        size,
                        cue,
                        light: lit,
                    };
                    let (want, want_rep) = core_frame(std::slice::from_ref(&spec), &frame);
                    let mut first: Option<Vec<f32>> = None;
                    for rd in renderers.iter_mut() {
                        let mut img = vec![0.0f32; size.width * size.height];
                        let rep = rd.render_frame(&frame, &mut img).unwrap();
                        // Same camera and kernels; the estimate integrates each backend's own
                        // exponential tables (fitted independently, each within the plan's fit
                        // target of the exact weights), so it agrees to the fits: 1%, or the
                        // fit target itself where the alternating sum of a view along an axis
                        // (which adds the per-sample differences up) sets the estimate.
                        assert_eq!(rep.camera, want_rep.camera, "{cue:?}");
                        assert_eq!(rep.kernel_width, want_rep.kernel_width, "{cue:?}");
                        let fits = (1e-2 * want_rep.estimate).max(plan.fit_target());
                        assert!(
                            (rep.estimate - want_rep.estimate).abs() <= fits,
                            "{cue:?}: estimate {} against fvr-core's {}",
                            rep.estimate,
                            want_rep.estimate
                        );
                        let d = rel_l2(&img, &to_f64(&want[0]));
                        let ctx = format!(
                            "eps {eps:e} R.N {rn} {cue_widths:?} {cue:?} light {} view {:?} \
                             threads {}",
                            lit.is_some(),
                            view.direction,
                            rd.threads()
                        );
                        // Same kernels, f32 roundoff apart (FMA vs mul + add, summation order).
                        assert!(d <= 2e-6_f64.max(0.05 * eps), "{ctx}: vs core {d:.2e}");
                        worst[cue_index(&cue)] = worst[cue_index(&cue)].max(d);
                        widest = widest.max(rep.kernel_width);
                        if cue == (DepthCue::Exponential { extinction: r }) && lit.is_none() {
                            let cam = Camera::new(&view, size, dims).unwrap();
                            let worst_case = plan.exponential_widths(r, cam.dir).unwrap();
                            let narrow = rep.kernel_width < worst_case.into_iter().max().unwrap();
                            narrower += usize::from(narrow);
                            let exact = closed_form_image(&blobs, &cam, r);
                            let e = rel_l2(&img, &exact);
                            assert!(e <= eps, "{ctx}: vs closed form {e:.2e}");
                        }
                        match &first {
                            None => first = Some(img),
                            Some(f) => assert_eq!(f, &img, "{ctx}: 1 vs 2 threads"),
                        }
                    }
                }
            }
        }
        eprintln!(
            "eps {eps:e} R.N {rn} {cue_widths:?}: widest kernel {widest}, worst vs core per cue \
             (none, exp, paper, paper16, taylor3, linear) {:?}",
            worst.map(|x| format!("{x:.1e}"))
        );
        if cue_widths == WorstCase {
            assert_eq!(
                narrower, 0,
                "eps {eps:e} R.N {rn}: worst-case widths narrowed"
            );
        } else {
            fitted_narrower += narrower;
        }
    }
    assert!(
        fitted_narrower > 0,
        "no fitted exponential view was narrower"
    );
}

/// The threaded ray caster is fvr-core's, bitwise, for every thread count: trilinear and
/// B-spline, homogeneous extinction and a density, with shading, with and without the
/// transmittance output; errors are the same too.
#[test]
fn threaded_ray_caster_is_core_bitwise() {
    use fvr_core::raycast::{Integration, Interpolation, Opacity, RayCast};
    use fvr_core::Light;
    let dims = [18, 15, 13];
    let volume = sample_blobs(dims, &random_blobs(dims, 4, 61));
    let gamma: Vec<f32> = volume.iter().map(|v| 0.05 * v).collect();
    let light = Light {
        direction: [0.3, -0.5, 0.8],
        ambient: 0.4,
        diffuse: 0.6,
    };
    let configs = [
        (
            Interpolation::BandLimited,
            Opacity::Homogeneous { extinction: 0.04 },
            Integration::Continuous { tolerance: 1e-5 },
            None,
        ),
        (
            Interpolation::Trilinear,
            Opacity::Homogeneous { extinction: 0.0 },
            Integration::Discrete { step: 0.5 },
            Some(light),
        ),
        (
            Interpolation::BSpline { degree: 3 },
            Opacity::Density { gamma: &gamma },
            Integration::Continuous { tolerance: 1e-4 },
            Some(light),
        ),
    ];
    for (interpolation, opacity, integration, light) in configs {
        let rc = RayCast {
            background: 0.1,
            opacity,
            integration,
            interpolation,
            light,
            ..RayCast::new(&volume, dims)
        };
        for view in test_views(2, 5) {
            let size = covering_size(&view, dims);
            let cam = Camera::new(&view, size, dims).unwrap();
            let n = size.width * size.height;
            let mut scratch = vec![0.0f64; rc.scratch_len()];
            let (mut want, mut want_t) = (vec![0.0f32; n], vec![0.0f32; n]);
            let want_rep = rc
                .render(&cam, &mut want, Some(&mut want_t), &mut scratch)
                .unwrap();
            for threads in [1, 2, 3] {
                let (mut img, mut tr) = (vec![0.0f32; n], vec![0.0f32; n]);
                let rep = fvr_simd::raycast::render(
                    &rc,
                    &cam,
                    &mut img,
                    Some(&mut tr),
                    &mut scratch,
                    threads,
                )
                .unwrap();
                assert_eq!(img, want, "{interpolation:?} threads {threads}");
                assert_eq!(tr, want_t);
                assert_eq!(rep, want_rep);
                let mut plain = vec![0.0f32; n];
                fvr_simd::raycast::render(&rc, &cam, &mut plain, None, &mut scratch, threads)
                    .unwrap();
                assert_eq!(plain, want);
            }
        }
    }
    // Errors as fvr-core reports them.
    let rc = RayCast::new(&volume, dims);
    let cam = Camera::new(
        &View::along([0.0, 0.0, 1.0]),
        covering_size(&View::along([0.0, 0.0, 1.0]), dims),
        dims,
    )
    .unwrap();
    let mut scratch = vec![0.0f64; rc.scratch_len()];
    let mut small = vec![0.0f32; 3];
    assert!(matches!(
        fvr_simd::raycast::render(&rc, &cam, &mut small, None, &mut scratch, 2),
        Err(Error::BufferSize { .. })
    ));
    let mut img = vec![0.0f32; cam.size.width * cam.size.height];
    assert!(matches!(
        fvr_simd::raycast::render(&rc, &cam, &mut img, None, &mut [], 2),
        Err(Error::BufferSize { .. })
    ));
}

/// `Renderer::render_batch`: every frame of a mixed batch (plain, exponential, linear and
/// Taylor cues, shading, sizes that differ from frame to frame, two channels) is what
/// `render_channels` makes of it alone, bit for bit, on 1, 2 and 3 threads; plain and
/// exponential frames meet the tolerance against the exact model; bad batches are errors
/// that touch no image, and a frame the plan cannot render fails the batch.
#[test]
fn batch_renders_each_frame_as_alone() {
    use fvr_core::{DepthCue, Frame, Light};
    let dims = [26, 24, 28];
    let red = sample_blobs(dims, &random_blobs(dims, 5, 61));
    let blue = sphere_and_slab(dims);
    let eps = 1e-4;
    let r = 2.0 / 28.0;
    let req = PlanRequest {
        max_extinction: r,
        ..PlanRequest::tolerance(eps)
    };
    let plan = Plan::new(dims, &req).unwrap();
    let specs = [&red, &blue].map(|v| fvr_simd::prepare(&plan, v, Background::Value(0.0), 2));
    let [Ok(s0), Ok(s1)] = specs else {
        panic!("prepare failed")
    };
    let channels = || [s0.spectrum().unwrap(), s1.spectrum().unwrap()];
    let light = Light {
        direction: [-0.2, 0.9, 0.4],
        ambient: 0.3,
        diffuse: 0.8,
    };
    let cues = [
        DepthCue::None,
        DepthCue::Exponential { extinction: r },
        DepthCue::Linear {
            average: 1.0,
            slope: -r,
        },
        DepthCue::Taylor {
            extinction: r,
            order: 2,
        },
    ];
    let mut frames = Vec::new();
    for (i, view) in test_views(3, 29).into_iter().enumerate() {
        let full = covering_size(&view, dims);
        let size = if i % 3 == 1 {
            ImageSize {
                width: 17,
                height: 13,
            }
        } else {
            full
        };
        frames.push(Frame {
            view,
            size,
            cue: cues[i % cues.len()],
            light: (i % 5 == 2).then_some(light),
        });
    }
    assert!(frames.len() >= 8, "{} frames", frames.len());
    let len = |f: &Frame| 2 * f.size.width * f.size.height;
    // Each frame alone, on one thread.
    let mut alone = fvr_simd::Renderer::channels(channels(), 1).unwrap();
    let mut want = Vec::new();
    for f in &frames {
        let n = f.size.width * f.size.height;
        let mut img = vec![0.0f32; 2 * n];
        let (a, b) = img.split_at_mut(n);
        let rep = alone.render_channels(f, &mut [a, b]).unwrap();
        want.push((img, rep));
    }
    // Plain and exponential frames against the exact model, per channel.
    let mut checked = 0;
    for (f, (img, rep)) in frames.iter().zip(&want) {
        let rr = match (f.cue, f.light) {
            (DepthCue::None, None) => 0.0,
            (DepthCue::Exponential { extinction }, None) => extinction,
            _ => continue,
        };
        let n = f.size.width * f.size.height;
        for (c, v) in [&red, &blue].iter().enumerate() {
            let exact = exact_image_weighted(v, dims, &rep.camera, 0.0, |t| (-rr * t).exp());
            let e = rel_l2(&img[c * n..][..n], &exact);
            assert!(
                e <= eps,
                "{:?} {:?} channel {c}: {e:.2e}",
                f.view.direction,
                f.cue
            );
            checked += 1;
        }
    }
    assert!(
        checked >= 4,
        "{checked} images checked against the exact model"
    );
    // An extinction so far past the plan's that exp(-R t) leaves f32 in front of the centre:
    // fvr-core's error, from fvr-simd too (it used to return a NaN image as a result).
    let mut overflow = frames[4];
    overflow.cue = DepthCue::Exponential { extinction: 60.0 };
    let n = overflow.size.width * overflow.size.height;
    let mut img = vec![0.0f32; 2 * n];
    let (a, b) = img.split_at_mut(n);
    let got = alone.render_channels(&overflow, &mut [a, b]).unwrap_err();
    let (s0c, s1c) = (s0.spectrum().unwrap(), s1.spectrum().unwrap());
    let mem = plan.memory_for_view(&overflow.view, overflow.size).unwrap();
    let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
    let mut core_imgs = vec![0.0f32; 2 * n];
    let (a, b) = core_imgs.split_at_mut(n);
    let want_err =
        fvr_core::render_channels(&[&s0c, &s1c], &overflow, &mut [a, b], &mut ws).unwrap_err();
    assert_eq!(got, want_err);
    for threads in [1, 2, 3] {
        let mut rd = fvr_simd::Renderer::channels(channels(), threads).unwrap();
        for round in 0..2 {
            let mut imgs: Vec<Vec<f32>> = frames.iter().map(|f| vec![f32::NAN; len(f)]).collect();
            let mut refs: Vec<&mut [f32]> = imgs.iter_mut().map(|i| &mut i[..]).collect();
            let reps = rd.render_batch(&frames, &mut refs).unwrap();
            assert_eq!(reps.len(), frames.len());
            for (i, ((img, rep), (w, wrep))) in imgs.iter().zip(&reps).zip(&want).enumerate() {
                assert_eq!(
                    rep, wrep,
                    "threads {threads} round {round} frame {i}: report"
                );
                assert!(
                    img.iter().zip(w).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "threads {threads} round {round} frame {i}: image differs"
                );
            }
        }
        // Bad batches: nothing is rendered, every image keeps its contents.
        let mut imgs: Vec<Vec<f32>> = frames.iter().map(|f| vec![7.0f32; len(f)]).collect();
        imgs[3].truncate(len(&frames[3]) - 1);
        let mut refs: Vec<&mut [f32]> = imgs.iter_mut().map(|i| &mut i[..]).collect();
        assert!(matches!(
            rd.render_batch(&frames, &mut refs),
            Err(Error::BufferSize {
                buffer: Buffer::Image,
                ..
            })
        ));
        assert!(matches!(
            rd.render_batch(&frames[..2], &mut refs),
            Err(Error::BufferSize {
                buffer: Buffer::Image,
                ..
            })
        ));
        assert!(imgs.iter().all(|i| i.iter().all(|&v| v == 7.0)));
        // A frame beyond the plan's extinction and reach fails the whole batch.
        let mut bad = frames.clone();
        bad[4].cue = DepthCue::Exponential { extinction: 60.0 };
        let mut imgs: Vec<Vec<f32>> = bad.iter().map(|f| vec![0.0f32; len(f)]).collect();
        let mut refs: Vec<&mut [f32]> = imgs.iter_mut().map(|i| &mut i[..]).collect();
        let err = rd.render_batch(&bad, &mut refs).unwrap_err();
        assert!(matches!(err, Error::ImageOverflow { .. }), "{err:?}");
        assert!(rd.render_batch(&[], &mut []).unwrap().is_empty());
    }
}

/// The band (`fvr_simd::band`): plain views of a spectrum with a recorded envelope leave out
/// the slice points whose bound fits in the tolerance the kernel leaves free. On smooth blobs
/// most views do, and every image stays within the tolerance of the exact model with its
/// estimate (which then includes the band's bound) within it too; on the full-band sphere and
/// slab every image stays within the tolerance whatever the band does; an image cropped to a
/// corner of its projection (so the bound of what was left out is large against the image)
/// fails the check and is rendered whole, bitwise the band-off image.
#[test]
fn band_leaves_out_only_what_the_tolerance_allows() {
    let dims = [32, 32, 32];
    let blobs = random_blobs(dims, 6, 41);
    let smooth = sample_blobs(dims, &blobs);
    let hard = sphere_and_slab(dims);
    let views = test_views(4, 17);
    for (name, volume) in [("blobs", &smooth), ("sphere and slab", &hard)] {
        for eps in [1e-3, 1e-4] {
            let plan = Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap();
            let mut spec = fvr_simd::prepare(&plan, volume, Background::Value(0.0), 2).unwrap();
            spec.record_envelope(2);
            for threads in [1, 2] {
                let mut r = fvr_simd::Renderer::new(&spec, threads).unwrap();
                let mut cut = 0;
                for view in &views {
                    let size = covering_size(view, dims);
                    let mut img = vec![0.0f32; size.width * size.height];
                    let frame = fvr_core::Frame::plain(*view, size);
                    let report = r.render_frame(&frame, &mut img).unwrap();
                    let want = exact_image(volume, dims, &report.camera, 0.0);
                    let e = rel_l2(&img, &want);
                    assert!(e <= eps, "{name} eps {eps:e} {view:?}: error {e:.2e}");
                    assert!(
                        report.estimate <= eps,
                        "{name}: estimate {:.2e}",
                        report.estimate
                    );
                    if let Some(rho) = report.band {
                        assert!(rho > 0.0 && rho < 0.87, "{name}: radius {rho}");
                        cut += 1;
                    }
                    // fvr-core runs the same band from the same envelope.
                    let core_spec = spec.spectrum().unwrap();
                    let mem = plan.memory_for_view(view, size).unwrap();
                    let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
                    let mut core_img = vec![0.0f32; size.width * size.height];
                    let core_report =
                        fvr_core::render(&core_spec, &frame, &mut core_img, &mut ws).unwrap();
                    assert_eq!(core_report.band, report.band, "{name} eps {eps:e} {view:?}");
                    let e = rel_l2(&core_img, &want);
                    assert!(
                        e <= eps,
                        "{name} eps {eps:e} {view:?}: fvr-core error {e:.2e}"
                    );
                }
                if name == "blobs" {
                    assert!(cut * 2 >= views.len(), "eps {eps:e}: only {cut} views cut");
                }
            }
        }
    }
    // A blob off to a corner seen through a 6 x 6 crop of the centre: the image holds almost
    // none of the slice's energy, the check fails, the view is rendered whole.
    let corner = sample_blobs(
        dims,
        &[Blob {
            amp: 1.0,
            centre: [9.0, 9.0, 9.0],
            sigma: 2.0,
        }],
    );
    // (fvr-core's envelope, recorded unconditionally: fvr-simd's first look at a sample of
    // planes may find too little to leave out to make the pass.)
    let plan = Plan::new(dims, &PlanRequest::tolerance(1e-3)).unwrap();
    let spec = core_spectrum(&plan, &corner, Background::Value(0.0));
    let core = spec.spectrum().unwrap().with_recorded_envelope();
    let mut r = fvr_simd::Renderer::new(&core, 1).unwrap();
    let size = ImageSize {
        width: 6,
        height: 6,
    };
    let view = View::along([0.2, 0.3, 0.93]);
    let frame = fvr_core::Frame::plain(view, size);
    let mut banded = vec![0.0f32; 36];
    let mut whole = vec![0.0f32; 36];
    let mut any_cut = false;
    for up in [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]] {
        let frame = fvr_core::Frame {
            view: View { up, ..view },
            ..frame
        };
        r.set_band(true);
        let kept = r.render_frame(&frame, &mut banded).unwrap().band;
        r.set_band(false);
        r.render_frame(&frame, &mut whole).unwrap();
        if kept.is_none() {
            assert_eq!(banded, whole, "a view rendered whole is the band-off image");
        } else {
            any_cut = true;
        }
    }
    assert!(!any_cut, "a 6 x 6 crop kept a band");
    assert_eq!(
        r.band_misses(),
        2,
        "both views chose a band and missed the check"
    );
}

/// The band on exponentially cued views (bounds from the view's complex tables): blobs at
/// R N = 2 and 8, both backends within the tolerance of the closed-form image, the same band,
/// most views cut at R N = 2, and no view's choice missing its check (a miss renders the view
/// twice: the choice predicts the image's energy from the weights' sum, not their L1 sum,
/// which the shift inflates; with the L1 sum most views at R N = 8 missed).
#[test]
fn band_serves_the_exponential_cue() {
    let dims = [32, 32, 32];
    let blobs = random_blobs(dims, 6, 41);
    let volume = sample_blobs(dims, &blobs);
    let views = test_views(4, 23);
    for (eps, rn) in [(1e-3, 2.0), (1e-4, 2.0), (1e-4, 8.0)] {
        let r = rn / 32.0;
        let req = PlanRequest {
            max_extinction: r,
            ..PlanRequest::tolerance(eps)
        };
        let plan = Plan::new(dims, &req).unwrap();
        let mut spec = fvr_simd::prepare(&plan, &volume, Background::Value(0.0), 2).unwrap();
        spec.record_envelope(2);
        let core_spec = spec.spectrum().unwrap();
        let mut renderer = fvr_simd::Renderer::new(&spec, 2).unwrap();
        let mut cut = 0;
        for view in &views {
            let size = covering_size(view, dims);
            let frame = fvr_core::Frame {
                cue: fvr_core::DepthCue::Exponential { extinction: r },
                ..fvr_core::Frame::plain(*view, size)
            };
            let mut img = vec![0.0f32; size.width * size.height];
            let report = renderer.render_frame(&frame, &mut img).unwrap();
            let want = closed_form_image(&blobs, &report.camera, r);
            let e = rel_l2(&img, &want);
            assert!(e <= eps, "eps {eps:e} {view:?}: error {e:.2e}");
            let mem = plan.memory_for_view(view, size).unwrap();
            let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
            let mut core_img = vec![0.0f32; size.width * size.height];
            let core_report = fvr_core::render(&core_spec, &frame, &mut core_img, &mut ws).unwrap();
            assert_eq!(core_report.band, report.band);
            let e = rel_l2(&core_img, &want);
            assert!(e <= eps, "eps {eps:e} {view:?}: fvr-core error {e:.2e}");
            cut += report.band.is_some() as usize;
        }
        if rn == 2.0 {
            assert!(cut * 2 >= views.len(), "eps {eps:e}: only {cut} views cut");
        }
        assert_eq!(renderer.band_misses(), 0, "eps {eps:e} R N {rn}");
    }
}

/// The band's bound bounds: at 3000 random frequencies of the unit cell (wrapped radii up to
/// sqrt 3 / 2), every slice value `|Q(k)|^2` of fvr-core's interpolator is at most
/// `Bounds::bound2` of its bin, for plain kernels at three tolerances and the exponential
/// cue's tables, on smooth blobs, the full-band sphere and slab, and white noise.
#[test]
fn band_bound_holds_at_every_frequency() {
    let dims = [20, 18, 22];
    let mut noise = vec![0.0f32; dims.iter().product()];
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    for v in &mut noise {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        *v = (state >> 40) as f32 / (1u64 << 24) as f32 - 0.5;
    }
    let volumes = [
        ("blobs", sample_blobs(dims, &random_blobs(dims, 5, 7))),
        ("sphere and slab", sphere_and_slab(dims)),
        ("noise", noise),
    ];
    for (name, volume) in &volumes {
        for eps in [1e-2, 1e-4, 1e-6] {
            let r = 2.0 / 20.0;
            let req = PlanRequest {
                max_extinction: r,
                ..PlanRequest::tolerance(eps)
            };
            let plan = Plan::new(dims, &req).unwrap();
            let mut buf = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
            let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
            let spec = prepare(
                &plan,
                volume,
                Background::Value(0.0),
                &mut buf,
                &mut scratch,
            )
            .unwrap()
            .with_recorded_envelope();
            let env = *spec.envelope().unwrap();
            let t = plan.axis_tables();
            let plain = fvr_core::band::Bounds::plain(&spec).unwrap();
            let interp = fvr_core::slice::Interpolator::new(&spec, t);
            let dir = [0.48, -0.6, 0.64];
            let (exp, _) = fvr_core::render::exponential_tables([&spec], &plan, dir, r).unwrap();
            let cued = fvr_core::band::Bounds::new(&env, plan.grid(), [&exp[0], &exp[1], &exp[2]]);
            let exp_interp = fvr_core::slice::Interpolator::new(&spec, [&exp[0], &exp[1], &exp[2]]);
            let mut rng = Rng(91);
            let (mut worst, mut worst_cued) = (0.0f64, 0.0f64);
            for _ in 0..3000 {
                let k = [0, 1, 2].map(|_| rng.range(-0.7, 0.7));
                let bin = fvr_core::spectrum::envelope_bin(fvr_core::band::wrapped_r2(k));
                let q = interp.at(k).norm_sqr() as f64;
                worst = worst.max(q / plain.bound2[bin]);
                let q = exp_interp.at(k).norm_sqr() as f64;
                worst_cued = worst_cued.max(q / cued.bound2[bin]);
            }
            assert!(worst <= 1.0, "{name} eps {eps:e}: |Q|^2 / bound {worst:.3}");
            assert!(
                worst_cued <= 1.0,
                "{name} eps {eps:e}: exp |Q|^2 / bound {worst_cued:.3}"
            );
            println!(
                "{name} eps {eps:e}: worst |Q|^2/bound plain {worst:.2e}, exp {worst_cued:.2e}"
            );
        }
    }
}
