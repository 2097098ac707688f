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
