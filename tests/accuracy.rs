//! Accuracy of the plain renderer against the exact band-limited model (brute-force f64 DTFT)
//! and against closed-form Gaussian-blob images (DESIGN section 2).

mod common;

use common::*;
use fvr_core::{prepare, render_plain, Background, Camera, ImageSize, Plan, PlanRequest, View};
use num_complex::Complex32;

const TOLERANCES: [f64; 5] = [1e-1, 1e-2, 1e-3, 1e-4, 1e-5];

fn render_with(
    plan: &Plan,
    volume: &[f32],
    bg: Background,
    view: &View,
    size: ImageSize,
) -> Vec<f32> {
    let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
    let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
    let spectrum = prepare(plan, volume, bg, &mut spec, &mut scratch).unwrap();
    let mem = plan.memory_for_view(view, size).unwrap();
    let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
    let mut img = vec![0.0f32; size.width * size.height];
    render_plain(&spectrum, view, size, &mut img, &mut ws).unwrap();
    img
}

/// Every tolerance over every view: the measured error is within eps.
fn sweep(name: &str, volume: &[f32], dims: [usize; 3], views: &[View], odd_sizes: bool) {
    let plans: Vec<Plan> = TOLERANCES
        .iter()
        .map(|&eps| Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap())
        .collect();
    let mut worst = [0.0f64; 5];
    for (i, view) in views.iter().enumerate() {
        let mut size = covering_size(view, dims);
        if odd_sizes && i % 2 == 1 {
            size = ImageSize {
                width: size.width + 1,
                height: size.height - 1,
            };
        }
        let cam = Camera::new(view, size, dims).unwrap();
        let exact = exact_image(volume, dims, &cam, 0.0);
        for (j, plan) in plans.iter().enumerate() {
            let img = render_with(plan, volume, Background::Value(0.0), view, size);
            let err = rel_l2(&img, &exact);
            worst[j] = worst[j].max(err);
            assert!(
                err <= TOLERANCES[j],
                "{name}: view {:?} size {}x{} eps {:e}: error {err:.3e} (plan w={} est {:.2e})",
                view.direction,
                size.width,
                size.height,
                TOLERANCES[j],
                plan.kernel().width,
                plan.estimate().total()
            );
        }
    }
    for (j, plan) in plans.iter().enumerate() {
        eprintln!(
            "{name}: eps {:e} w {} beta {:.2} sigma {:.2} est {:.2e} worst measured {:.2e}",
            TOLERANCES[j],
            plan.kernel().width,
            plan.kernel().beta,
            plan.sigma(),
            plan.estimate().total(),
            worst[j]
        );
    }
}

#[test]
fn smooth_volume_meets_every_tolerance() {
    let dims = [30, 28, 32];
    let volume = sample_blobs(dims, &random_blobs(dims, 6, 7));
    sweep("blobs 30x28x32", &volume, dims, &test_views(13, 11), true);
}

#[test]
fn smooth_odd_volume_meets_every_tolerance() {
    let dims = [21, 17, 25];
    let volume = sample_blobs(dims, &random_blobs(dims, 4, 3));
    sweep("blobs 21x17x25", &volume, dims, &test_views(13, 5), true);
}

#[test]
fn hard_volume_meets_every_tolerance() {
    let dims = [31, 24, 27];
    let volume = sphere_and_slab(dims);
    sweep(
        "sphere+slab 31x24x27",
        &volume,
        dims,
        &test_views(13, 23),
        true,
    );
}

#[test]
fn shared_vectors_match_closed_form() {
    let dir = shared().join("vectors");
    let (shape, vol) = read_npy(&dir.join("blobs_30x28x32.npy"));
    assert_eq!(shape, vec![30, 28, 32]);
    let dims = [32, 28, 30];
    let volume: Vec<f32> = vol.iter().map(|&v| v as f32).collect();
    let plan = Plan::new(dims, &PlanRequest::tolerance(1e-6)).unwrap();
    let cases = [
        ("img_view0_R0.npy", [0.31, 0.52, 0.79], [0.0, 1.0, 0.0]),
        ("img_view1_R0.npy", [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ("img_view2_R0.npy", [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ("img_view3_R0.npy", [0.2, -0.9, 0.3], [0.0, 0.0, 1.0]),
    ];
    for (file, direction, up) in cases {
        let (shape, want) = read_npy(&dir.join(file));
        assert_eq!(shape, vec![44, 48]);
        let view = View { direction, up };
        let size = ImageSize {
            width: 48,
            height: 44,
        };
        let img = render_with(&plan, &volume, Background::Value(0.0), &view, size);
        let err = rel_l2(&img, &want);
        eprintln!("{file}: {err:.2e}");
        assert!(err <= 2e-6, "{file}: error {err:.3e}");
    }
    // The background case: blobs + 2.5 everywhere, background split off.
    let (_, vol) = read_npy(&dir.join("blobs_plus_2.5_30x28x32.npy"));
    let volume: Vec<f32> = vol.iter().map(|&v| v as f32).collect();
    let (_, want) = read_npy(&dir.join("img_background2.5_view0_R0.npy"));
    let view = View {
        direction: [0.31, 0.52, 0.79],
        up: [0.0, 1.0, 0.0],
    };
    let size = ImageSize {
        width: 48,
        height: 44,
    };
    let img = render_with(&plan, &volume, Background::BorderMedian, &view, size);
    let err = rel_l2(&img, &want);
    eprintln!("background 2.5: {err:.2e}");
    assert!(err <= 2e-6, "background case: error {err:.3e}");
}

#[test]
fn generated_blobs_match_closed_form_at_1e6() {
    let dims = [40, 36, 44];
    let blobs = random_blobs(dims, 8, 99);
    let volume = sample_blobs(dims, &blobs);
    let plan = Plan::new(dims, &PlanRequest::tolerance(1e-6)).unwrap();
    for view in test_views(6, 41) {
        let size = covering_size(&view, dims);
        let cam = Camera::new(&view, size, dims).unwrap();
        let want = closed_form_image(&blobs, &cam, 0.0);
        let img = render_with(&plan, &volume, Background::Value(0.0), &view, size);
        let err = rel_l2(&img, &want);
        assert!(err <= 2e-6, "view {:?}: error {err:.3e}", view.direction);
    }
}

/// Kernels fitted to one volume's energy profile (`PlanRequest::profile`): on a volume whose
/// energy sits well inside its box the planner picks fewer taps than the worst case, and both
/// backends still meet the tolerance against the exact model; the profile is the one prepare
/// records; a spectrum of a volume with its energy at the box faces is refused by both
/// backends' plain views (and rendered, with an estimate above eps, on best effort).
#[test]
fn fitted_kernel_widths_meet_the_tolerance_for_their_volume() {
    use fvr_core::prepare::energy_profile;
    use fvr_core::{render, DepthCue, Error, Frame};
    let dims = [24, 26, 22];
    let blobs = vec![
        Blob {
            amp: 1.0,
            centre: [0.5, -0.7, 0.3],
            sigma: 2.0,
        },
        Blob {
            amp: 0.6,
            centre: [-2.0, 1.5, 1.0],
            sigma: 1.7,
        },
    ];
    let inside = sample_blobs(dims, &blobs);
    // The same amount of structure, but only in the two outermost layers of every face.
    let mut shell = vec![0.0f32; inside.len()];
    let [nx, ny, nz] = dims;
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let edge = |i: usize, n: usize| i < 2 || i + 2 >= n;
                if edge(x, nx) || edge(y, ny) || edge(z, nz) {
                    shell[(z * ny + y) * nx + x] = (((x * 7 + y * 3 + z * 5) % 11) as f32) * 0.1;
                }
            }
        }
    }
    let profile = energy_profile(&inside, dims, 0.0).unwrap();
    assert!(profile.is_some());
    let mut narrower = 0;
    for eps in [1e-4, 1e-5, 1e-6] {
        let worst = Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap();
        let req = PlanRequest {
            profile,
            ..PlanRequest::tolerance(eps)
        };
        let plan = Plan::new(dims, &req).unwrap();
        assert!(plan.kernel().width <= worst.kernel().width, "eps {eps:e}");
        narrower += usize::from(plan.kernel().width < worst.kernel().width);
        assert_eq!(plan.profile(), profile.as_ref());
        let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
        let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
        let s = prepare(
            &plan,
            &inside,
            Background::Value(0.0),
            &mut spec,
            &mut scratch,
        )
        .unwrap();
        assert_eq!(
            s.profile(),
            profile.as_ref(),
            "prepare records the same profile"
        );
        let simd_spec = fvr_simd::prepare(&plan, &inside, Background::Value(0.0), 2).unwrap();
        let mut simd = fvr_simd::Renderer::new(&simd_spec, 2).unwrap();
        for view in test_views(4, 71) {
            let size = covering_size(&view, dims);
            let cam = Camera::new(&view, size, dims).unwrap();
            let exact = exact_image(&inside, dims, &cam, 0.0);
            let frame = Frame::plain(view, size);
            let mem = plan.memory_for_view(&view, size).unwrap();
            let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
            let mut img = vec![0.0f32; size.width * size.height];
            let rep = render(&s, &frame, &mut img, &mut ws).unwrap();
            let e = rel_l2(&img, &exact);
            assert!(
                rep.estimate <= eps,
                "eps {eps:e}: estimate {:.2e}",
                rep.estimate
            );
            assert!(
                e <= eps,
                "eps {eps:e} w {} {:?}: {e:.2e}",
                plan.kernel().width,
                view.direction
            );
            let mut img = vec![0.0f32; size.width * size.height];
            simd.render_frame(&frame, &mut img).unwrap();
            let e = rel_l2(&img, &exact);
            assert!(e <= eps, "simd eps {eps:e} {:?}: {e:.2e}", view.direction);
        }
        // A volume the kernel was not fitted to: refused where it would miss.
        if plan.kernel().width < worst.kernel().width {
            let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
            let s = prepare(
                &plan,
                &shell,
                Background::Value(0.0),
                &mut spec,
                &mut scratch,
            )
            .unwrap();
            let view = View::along([0.3, -0.5, 0.8]);
            let size = covering_size(&view, dims);
            let frame = Frame {
                view,
                size,
                cue: DepthCue::None,
                light: None,
            };
            let mem = plan.memory_for_view(&view, size).unwrap();
            let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
            let mut img = vec![0.0f32; size.width * size.height];
            let got = render(&s, &frame, &mut img, &mut ws);
            assert!(
                matches!(got, Err(Error::ToleranceUnreachable { requested, best }) if requested == eps && best > eps),
                "eps {eps:e}: {got:?}"
            );
            let simd_spec = fvr_simd::prepare(&plan, &shell, Background::Value(0.0), 1).unwrap();
            let mut r = fvr_simd::Renderer::new(&simd_spec, 1).unwrap();
            assert!(matches!(
                r.render_frame(&frame, &mut img),
                Err(Error::ToleranceUnreachable { .. })
            ));
            // Views that rest on the plain weights are judged the same way (the linear cue).
            let linear = Frame {
                cue: DepthCue::Linear {
                    average: 1.0,
                    slope: -0.01,
                },
                ..frame
            };
            assert!(matches!(
                render(&s, &linear, &mut img, &mut ws),
                Err(Error::ToleranceUnreachable { .. })
            ));
            assert!(matches!(
                r.render_frame(&linear, &mut img),
                Err(Error::ToleranceUnreachable { .. })
            ));
            let lenient = Plan::new(
                dims,
                &PlanRequest {
                    best_effort: true,
                    ..req
                },
            )
            .unwrap();
            let s = prepare(
                &lenient,
                &shell,
                Background::Value(0.0),
                &mut spec,
                &mut scratch,
            )
            .unwrap();
            let rep = render(&s, &frame, &mut img, &mut ws).unwrap();
            assert!(
                rep.estimate > eps,
                "best effort reports the miss: {:.2e}",
                rep.estimate
            );
        }
    }
    assert!(
        narrower >= 2,
        "only {narrower} tolerances got a narrower kernel"
    );
    // Bad input to the profile: errors, not panics; a flat volume has none.
    assert_eq!(energy_profile(&[2.0; 8], [2, 2, 2], 2.0), Ok(None));
    assert!(energy_profile(&inside[..10], dims, 0.0).is_err());
    assert!(energy_profile(&[f32::NAN; 8], [2, 2, 2], 0.0).is_err());
    assert!(energy_profile(&[1.0; 8], [2, 2, 2], f32::INFINITY).is_err());
    assert!(energy_profile(&[1.0; 8], [0, 2, 2], 0.0).is_err());
}
