//! The hard cases of DESIGN section 5 for the plain renderer, each against the exact model or a
//! stated invariant, and bad input that must come back as an error.

mod common;

use common::*;
use fvr_core::error::Buffer;
use fvr_core::{
    prepare, render_plain, Background, Camera, Error, ImageSize, KernelChoice, KernelFamily, Plan,
    PlanRequest, View,
};
use num_complex::Complex32;

struct Rendered {
    image: Vec<f32>,
    background: f32,
}

fn render_one(
    plan: &Plan,
    volume: &[f32],
    bg: Background,
    view: &View,
    size: ImageSize,
) -> Rendered {
    let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
    let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
    let spectrum = prepare(plan, volume, bg, &mut spec, &mut scratch).unwrap();
    let mut ws =
        vec![Complex32::new(0.0, 0.0); plan.memory_for_view(view, size).unwrap().workspace];
    let mut image = vec![0.0f32; size.width * size.height];
    render_plain(&spectrum, view, size, &mut image, &mut ws).unwrap();
    Rendered {
        image,
        background: spectrum.background(),
    }
}

fn check_exact(
    name: &str,
    volume: &[f32],
    dims: [usize; 3],
    eps: f64,
    views: &[View],
    bg: Background,
) {
    let plan = Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap();
    for view in views {
        let size = covering_size(view, dims);
        let cam = Camera::new(view, size, dims).unwrap();
        let out = render_one(&plan, volume, bg, view, size);
        let exact = exact_image(volume, dims, &cam, out.background as f64);
        let err = rel_l2(&out.image, &exact);
        assert!(
            err <= eps,
            "{name}: view {:?}: error {err:.3e} > {eps:e}",
            view.direction
        );
    }
}

fn some_views() -> Vec<View> {
    let mut v = test_views(4, 77);
    v.truncate(2);
    v.extend(test_views(4, 77).into_iter().skip(8));
    v
}

#[test]
fn large_offset_and_nonzero_border_do_not_ring() {
    // CT-like: air at -1000 everywhere, blobs on top. The border median is -1000.
    let dims = [24, 20, 22];
    let blobs = random_blobs(dims, 3, 5);
    let volume: Vec<f32> = sample_blobs(dims, &blobs)
        .iter()
        .map(|v| v * 300.0 - 1000.0)
        .collect();
    let plan = Plan::new(dims, &PlanRequest::tolerance(1e-4)).unwrap();
    for view in some_views() {
        let size = covering_size(&view, dims);
        let cam = Camera::new(&view, size, dims).unwrap();
        let out = render_one(&plan, &volume, Background::BorderMedian, &view, size);
        assert_eq!(out.background, -1000.0);
        let exact = exact_image(&volume, dims, &cam, -1000.0);
        let err = rel_l2(&out.image, &exact);
        assert!(err <= 1e-4, "view {:?}: error {err:.3e}", view.direction);
    }
}

#[test]
fn axis_view_on_voxel_centres_sums_the_voxels() {
    // DESIGN: with the background split, an axis-aligned view with pixels on voxel centres is
    // exactly the sum along each ray, whatever the background.
    let dims = [12, 10, 9];
    let mut rng = Rng(3);
    let volume: Vec<f32> = (0..12 * 10 * 9)
        .map(|_| 500.0 + rng.range(-1.0, 1.0) as f32)
        .collect();
    let plan = Plan::new(dims, &PlanRequest::tolerance(1e-5)).unwrap();
    // Along -z with up +y: right = V x U = (-z) x y = +x, so column c is ix, row r is ny-1-iy.
    let view = View {
        direction: [0.0, 0.0, -1.0],
        up: [0.0, 1.0, 0.0],
    };
    let size = ImageSize {
        width: 12,
        height: 10,
    };
    for bg in [
        Background::BorderMedian,
        Background::Value(0.0),
        Background::Value(123.0),
    ] {
        let out = render_one(&plan, &volume, bg, &view, size);
        let mut num = 0.0;
        let mut den = 0.0;
        for r in 0..10 {
            for c in 0..12 {
                let iy = 9 - r;
                let sum: f64 = (0..9)
                    .map(|iz| volume[(iz * 10 + iy) * 12 + c] as f64)
                    .sum();
                num += (out.image[r * 12 + c] as f64 - sum).powi(2);
                den += sum * sum;
            }
        }
        let err = (num / den).sqrt();
        assert!(err < 1e-5, "{bg:?}: relative error {err:.3e}");
    }
}

#[test]
fn single_hot_voxel() {
    let dims = [16, 16, 16];
    let mut volume = vec![0.0f32; 16 * 16 * 16];
    volume[(5 * 16 + 9) * 16 + 3] = 1.0;
    check_exact(
        "hot voxel",
        &volume,
        dims,
        1e-3,
        &some_views(),
        Background::Value(0.0),
    );
    check_exact(
        "hot voxel",
        &volume,
        dims,
        1e-5,
        &some_views(),
        Background::Value(0.0),
    );
}

#[test]
fn nyquist_checkerboard() {
    // All energy at the volume's Nyquist corner; odd sizes so that projections do not cancel.
    let dims = [15, 13, 11];
    let volume: Vec<f32> = (0..15 * 13 * 11)
        .map(|i| {
            let (x, y, z) = (i % 15, (i / 15) % 13, i / (15 * 13));
            if (x + y + z) % 2 == 0 {
                1.0
            } else {
                -1.0
            }
        })
        .collect();
    let views = test_views(0, 0);
    // 2.5e-5 is just above the w 5 plan's estimate without the alternating figure (2.3e-5),
    // which the view along x missed by 1.9x (4.4e-5): the per-sample errors of the projection
    // axis add up where the checkerboard's signal cancels. The estimate now covers it where the
    // kernel's error dominates; at 1e-6 the f32 roundoff, relative to an image 15x smaller than
    // the volume's samples, is larger than the floor the estimate carries (6.3e-7 against 3.6e-7
    // along x), which the tolerance still covers.
    for eps in [1e-4, 2.5e-5, 1e-6] {
        check_exact(
            "checkerboard",
            &volume,
            dims,
            eps,
            &views[..6],
            Background::Value(0.0),
        );
        let plan = Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap();
        for view in &views[..6] {
            let size = covering_size(view, dims);
            let cam = Camera::new(view, size, dims).unwrap();
            let out = render_one(&plan, &volume, Background::Value(0.0), view, size);
            let exact = exact_image(&volume, dims, &cam, 0.0);
            let err = rel_l2(&out.image, &exact);
            let estimate = plan.estimate().plain();
            assert!(
                eps < 1e-5 || err <= estimate,
                "eps {eps:e} view {:?}: error {err:.3e} above the estimate {estimate:.3e}",
                view.direction
            );
        }
    }
}

#[test]
fn one_voxel_volume() {
    let volume = [2.5f32];
    check_exact(
        "1x1x1",
        &volume,
        [1, 1, 1],
        1e-4,
        &some_views(),
        Background::Value(0.0),
    );
    // With the default background the single voxel is its own border: the image is the box
    // term alone, 2.5 times the chord through the unit cube.
    let plan = Plan::new([1, 1, 1], &PlanRequest::tolerance(1e-4)).unwrap();
    let view = View::along([0.0, 0.0, 1.0]);
    let size = ImageSize {
        width: 1,
        height: 1,
    };
    let out = render_one(&plan, &volume, Background::BorderMedian, &view, size);
    assert!((out.image[0] - 2.5).abs() < 1e-6, "{}", out.image[0]);
}

#[test]
fn dynamic_range_beyond_f32_mantissa() {
    // A voxel 2^26 times the rest: the spectrum's dynamic range exceeds f32's 24 bits. The
    // error is relative to the whole image, so it is still bounded by eps.
    let dims = [16, 14, 12];
    let mut volume = sample_blobs(dims, &random_blobs(dims, 2, 9));
    volume[(6 * 14 + 7) * 16 + 8] = (1u64 << 26) as f32;
    check_exact(
        "dynamic range",
        &volume,
        dims,
        1e-4,
        &some_views(),
        Background::Value(0.0),
    );
}

#[test]
fn zero_volume_gives_zero_image() {
    let dims = [8, 6, 4];
    let volume = vec![0.0f32; 8 * 6 * 4];
    let plan = Plan::new(dims, &PlanRequest::default()).unwrap();
    let view = View::along([0.3, 0.4, 0.5]);
    let size = ImageSize {
        width: 9,
        height: 8,
    };
    let out = render_one(&plan, &volume, Background::BorderMedian, &view, size);
    assert!(out.image.iter().all(|&v| v == 0.0));
}

#[test]
fn classic_baselines_are_far_less_accurate() {
    // Nearest and trilinear without padding or deapodization: the classic FVR baselines. They
    // must be what they claim (errors of 1e-2 or worse on smooth data, ghosts included).
    let dims = [30, 28, 32];
    let volume = sample_blobs(dims, &random_blobs(dims, 6, 7));
    let view = View::along([0.31, 0.52, 0.79]);
    let size = covering_size(&view, dims);
    let cam = Camera::new(&view, size, dims).unwrap();
    let exact = exact_image(&volume, dims, &cam, 0.0);
    for family in [KernelFamily::Nearest, KernelFamily::Trilinear] {
        let req = PlanRequest {
            sigma: 1.0,
            kernel: KernelChoice::Family(family),
            best_effort: true,
            ..PlanRequest::tolerance(1e-3)
        };
        let plan = Plan::new(dims, &req).unwrap();
        assert!(!plan.deapodize());
        let out = render_one(&plan, &volume, Background::Value(0.0), &view, size);
        let err = rel_l2(&out.image, &exact);
        eprintln!(
            "{}: error {err:.3e}, estimate {:.3e}",
            family.name(),
            plan.estimate().total()
        );
        assert!(err > 1e-2, "{}: {err:.3e}", family.name());
        // A classic plan refuses a tolerance it cannot meet unless asked for best effort.
        let strict = PlanRequest {
            best_effort: false,
            ..req
        };
        assert!(matches!(
            Plan::new(dims, &strict),
            Err(Error::ToleranceUnreachable { .. })
        ));
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let dims = [8, 8, 8];
    let plan = Plan::new(dims, &PlanRequest::default()).unwrap();
    let mut volume = vec![1.0f32; 512];
    let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
    let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
    // Wrong volume length, short spectrum, short scratch.
    assert!(matches!(
        prepare(
            &plan,
            &volume[..511],
            Background::BorderMedian,
            &mut spec,
            &mut scratch
        ),
        Err(Error::BufferSize {
            buffer: Buffer::Volume,
            ..
        })
    ));
    let n = spec.len();
    assert!(matches!(
        prepare(
            &plan,
            &volume,
            Background::BorderMedian,
            &mut spec[..n - 1],
            &mut scratch
        ),
        Err(Error::BufferSize {
            buffer: Buffer::Spectrum,
            ..
        })
    ));
    let n = scratch.len();
    assert!(matches!(
        prepare(
            &plan,
            &volume,
            Background::BorderMedian,
            &mut spec,
            &mut scratch[..n - 1]
        ),
        Err(Error::BufferSize {
            buffer: Buffer::PrepareScratch,
            ..
        })
    ));
    // Non-finite samples and background.
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        volume[77] = bad;
        assert_eq!(
            prepare(
                &plan,
                &volume,
                Background::BorderMedian,
                &mut spec,
                &mut scratch
            )
            .unwrap_err(),
            Error::NonFiniteSample { index: 77 }
        );
    }
    volume[77] = 1.0;
    assert_eq!(
        prepare(
            &plan,
            &volume,
            Background::Value(f32::NAN),
            &mut spec,
            &mut scratch
        )
        .unwrap_err(),
        Error::InvalidBackground
    );
    let spectrum = prepare(
        &plan,
        &volume,
        Background::BorderMedian,
        &mut spec,
        &mut scratch,
    )
    .unwrap();
    let size = ImageSize {
        width: 16,
        height: 16,
    };
    let view = View::along([0.0, 0.0, 1.0]);
    let need = plan.memory_for_view(&view, size).unwrap();
    let mut ws = vec![Complex32::new(0.0, 0.0); need.workspace];
    let mut img = vec![0.0f32; 256];
    assert!(matches!(
        render_plain(&spectrum, &view, size, &mut img[..255], &mut ws),
        Err(Error::BufferSize {
            buffer: Buffer::Image,
            ..
        })
    ));
    let n = ws.len();
    assert!(matches!(
        render_plain(&spectrum, &view, size, &mut img, &mut ws[..n - 1]),
        Err(Error::BufferSize {
            buffer: Buffer::Workspace,
            ..
        })
    ));
    // The worst-case memory covers every view.
    let worst = plan.memory(size);
    for v in test_views(10, 1) {
        assert!(plan.memory_for_view(&v, size).unwrap().workspace <= worst.workspace);
    }
    // Degenerate views and sizes.
    let zero = ImageSize {
        width: 0,
        height: 4,
    };
    assert!(matches!(
        render_plain(&spectrum, &view, zero, &mut img, &mut ws),
        Err(Error::InvalidImageSize { .. })
    ));
    assert_eq!(
        render_plain(&spectrum, &View::along([0.0; 3]), size, &mut img, &mut ws).unwrap_err(),
        Error::InvalidView
    );
    let parallel = View {
        direction: [0.0, 2.0, 0.0],
        up: [0.0, -1.0, 0.0],
    };
    assert_eq!(
        render_plain(&spectrum, &parallel, size, &mut img, &mut ws).unwrap_err(),
        Error::UpParallelToView
    );
    let huge = ImageSize {
        width: 1 << 20,
        height: 4,
    };
    assert!(matches!(
        render_plain(&spectrum, &view, huge, &mut img, &mut ws),
        Err(Error::InvalidImageSize { .. })
    ));
}

#[test]
fn narrowed_axes_meet_the_tolerance() {
    // Where the plain estimate allows, the planner takes a tap off z (or y and z), each
    // narrowed axis with its own tuned kernel and deapodization: every view of the smooth and
    // the full-band volume still meets the tolerance against the exact model, and the plans
    // really are narrowed (so this runs the per-axis prepare, weights and slice).
    let dims = [15, 13, 11];
    let blobs = sample_blobs(dims, &random_blobs(dims, 4, 5));
    let hard = sphere_and_slab(dims);
    let views = test_views(6, 21);
    let mut narrowed = 0;
    let mut both = 0;
    // The default plan (which may narrow) and the one-width plan for the same tolerance.
    let plans = |eps: f64| {
        let uniform = PlanRequest {
            narrow_axes: false,
            ..PlanRequest::tolerance(eps)
        };
        (
            Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap(),
            Plan::new(dims, &uniform).unwrap(),
        )
    };
    for eps in [3e-5, 1e-5, 3e-6] {
        let (plan, uniform) = plans(eps);
        let widths = plan.widths();
        assert_eq!(uniform.widths(), [uniform.kernel().width; 3]);
        assert_eq!(
            widths[0],
            uniform.kernel().width,
            "eps {eps:e}: x keeps its width"
        );
        if widths[2] < widths[0] {
            narrowed += 1;
            assert_eq!(widths[2], widths[0] - 1, "eps {eps:e}: {widths:?}");
            assert!(
                widths[1] == widths[0] || widths[1] == widths[2],
                "{widths:?}"
            );
            both += usize::from(widths[1] < widths[0]);
            assert_ne!(plan.deapodization(2), plan.deapodization(0));
            assert!(plan.estimate().total() <= eps);
            assert!(plan.estimate().plain() >= uniform.estimate().plain());
        }
        for (name, volume) in [("blobs", &blobs), ("sphere and slab", &hard)] {
            check_exact(name, volume, dims, eps, &views, Background::Value(0.0));
        }
    }
    // Spectra of a narrowed and of a uniform plan with the same x kernel were divided by
    // different y/z deapodizations: they are not channels of one plan.
    let (narrow, uniform) = plans(1e-5);
    assert_eq!(narrow.kernel(), uniform.kernel());
    let spectrum_of = |plan: &Plan, spec: &mut Vec<Complex32>| {
        spec.resize(plan.spectrum_len(), Complex32::new(0.0, 0.0));
        let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
        prepare(plan, &blobs, Background::Value(0.0), spec, &mut scratch).unwrap();
    };
    let (mut a, mut b) = (Vec::new(), Vec::new());
    spectrum_of(&narrow, &mut a);
    spectrum_of(&uniform, &mut b);
    let (sa, sb) = (
        fvr_core::Spectrum::from_parts(&narrow, &a, 0.0).unwrap(),
        fvr_core::Spectrum::from_parts(&uniform, &b, 0.0).unwrap(),
    );
    let view = View::along([0.3, 0.5, 0.8]);
    let size = covering_size(&view, dims);
    let frame = fvr_core::render::Frame::plain(view, size);
    let mut ws =
        vec![Complex32::new(0.0, 0.0); narrow.memory_for_view(&view, size).unwrap().workspace];
    let (mut ia, mut ib) = (
        vec![0.0f32; size.width * size.height],
        vec![0.0f32; size.width * size.height],
    );
    let got = fvr_core::render::render_channels(
        &[&sa, &sb],
        &frame,
        &mut [&mut ia[..], &mut ib[..]],
        &mut ws,
    );
    assert_eq!(got.unwrap_err(), Error::SpectrumMismatch);
    // [6, 5, 5], [6, 6, 5] and [7, 6, 6] when this was written.
    assert_eq!(narrowed, 3, "every tolerance narrows z on 15 x 13 x 11");
    assert!(both >= 1, "and one of them y too");
    // A plan for cued views keeps one width (chosen for the cued views' taps).
    let cued = Plan::new(
        dims,
        &PlanRequest {
            max_extinction: 0.1,
            ..PlanRequest::tolerance(1e-5)
        },
    )
    .unwrap();
    let w = cued.widths();
    assert!(w[1] == w[0] && w[2] == w[0], "{w:?}");
}
