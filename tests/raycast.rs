//! The spatial reference renderer (fvr_core::raycast) against the exact band-limited model,
//! the closed-form blob images, the Fourier renderer, and itself (discrete vs continuous,
//! density vs homogeneous).

mod common;

use common::*;
use fvr_core::error::Buffer;
use fvr_core::raycast::{Integration, Interpolation, Opacity, RayCast, RayReport};
use fvr_core::{camera::box_chord, Camera, Error, ImageSize, View};
use std::time::Instant;

fn cast(rc: &RayCast, cam: &Camera) -> Vec<f32> {
    cast_beta(rc, cam).0
}

/// The image and the per-pixel beta_final.
fn cast_beta(rc: &RayCast, cam: &Camera) -> (Vec<f32>, Vec<f32>, RayReport) {
    let mut scratch = vec![0.0f64; rc.scratch_len()];
    let n = cam.size.width * cam.size.height;
    let mut img = vec![0.0f32; n];
    let mut beta = vec![0.0f32; n];
    let rep = rc
        .render(cam, &mut img, Some(&mut beta), &mut scratch)
        .unwrap();
    (img, beta, rep)
}

fn blob_case(dims: [usize; 3], seed: u64) -> (Vec<Blob>, Vec<f32>) {
    let blobs = random_blobs(dims, 10, seed);
    let vol = sample_blobs(dims, &blobs);
    (blobs, vol)
}

fn camera(view: &View, dims: [usize; 3]) -> Camera {
    Camera::new(view, covering_size(view, dims), dims).unwrap()
}

fn config<'a>(
    vol: &'a [f32],
    dims: [usize; 3],
    interpolation: Interpolation,
    integration: Integration,
    opacity: Opacity<'a>,
) -> RayCast<'a> {
    RayCast {
        interpolation,
        integration,
        opacity,
        ..RayCast::new(vol, dims)
    }
}

const CONTINUOUS: Integration = Integration::Continuous { tolerance: 1e-6 };

fn homogeneous(r: f64) -> Opacity<'static> {
    Opacity::Homogeneous { extinction: r }
}

/// Views for the accuracy tests: the fixed ones of `test_views` (axes, near-axes) and random.
fn views(random: usize, seed: u64) -> Vec<View> {
    test_views(random, seed)
}

#[test]
fn band_limited_matches_exact_model_without_extinction() {
    // Non-cubic, so the centring conventions are exercised per axis.
    let dims = [34, 30, 32];
    let (_, vol) = blob_case(dims, 21);
    let mut worst = [0.0f64; 2];
    for (i, view) in views(4, 5).iter().enumerate() {
        let mut size = covering_size(view, dims);
        if i % 3 == 1 {
            size = ImageSize {
                width: size.width + 1,
                height: size.height - 1,
            };
        }
        let cam = Camera::new(view, size, dims).unwrap();
        let exact = exact_image(&vol, dims, &cam, 0.0);
        for (k, interp) in [Interpolation::BandLimited, Interpolation::Trilinear]
            .into_iter()
            .enumerate()
        {
            let img = cast(
                &config(&vol, dims, interp, CONTINUOUS, homogeneous(0.0)),
                &cam,
            );
            let err = rel_l2(&img, &exact);
            worst[k] = worst[k].max(err);
            if k == 0 {
                assert!(
                    err <= 1e-4,
                    "view {:?}: band-limited error {err:.3e}",
                    view.direction
                );
            }
        }
    }
    println!(
        "R = 0 vs exact model: band-limited {:.2e}, trilinear {:.2e}",
        worst[0], worst[1]
    );
    // Trilinear is the cheap classic: percent-level on these blobs, far from the model.
    assert!(
        worst[1] > 1e-3 && worst[1] < 5e-2,
        "trilinear {:.3e}",
        worst[1]
    );
}

#[test]
fn hard_case_sphere_and_slab_is_reported() {
    // A binary sphere + thin slab reaching the faces: full-band content. Along the axes the
    // ray caster is exact (pixels on voxel centres: the sum of the voxels, for any degree).
    // Off axis the projection of any interpolant has in-plane frequencies up to ~0.71 per
    // pixel, which point sampling at the pixels aliases, while the model stops at the image's
    // Nyquist: a few percent here, and raising the degree does not reduce it (it is the
    // model's definition, not interpolation error). Reported, with a loose bound.
    let dims = [24, 24, 24];
    let vol = sphere_and_slab(dims);
    let mut worst = [0.0f64; 3];
    for (i, view) in views(2, 9).iter().enumerate() {
        let cam = camera(view, dims);
        let exact = exact_image(&vol, dims, &cam, 0.0);
        for (k, interp) in [
            Interpolation::BandLimited,
            Interpolation::Trilinear,
            Interpolation::BSpline { degree: 11 },
        ]
        .into_iter()
        .enumerate()
        {
            let img = cast(
                &config(&vol, dims, interp, CONTINUOUS, homogeneous(0.0)),
                &cam,
            );
            let err = rel_l2(&img, &exact);
            if i < 8 {
                assert!(
                    err < 1e-6,
                    "{interp:?} near-axis view {:?}: {err:.2e}",
                    view.direction
                );
            } else {
                worst[k] = worst[k].max(err);
            }
        }
    }
    println!(
        "sphere + slab vs exact model, oblique: band-limited {:.2e}, trilinear {:.2e}, degree 11 {:.2e}",
        worst[0], worst[1], worst[2]
    );
    assert!(worst[0] < 0.1 && worst[1] < 0.1, "{worst:?}");
    assert!(
        worst[2] > 0.5 * worst[0],
        "degree 11 {:.2e} vs 7 {:.2e}",
        worst[2],
        worst[0]
    );
}

/// The paper's scene: a sphere behind a plane, two colour channels, seen from both sides.
#[test]
fn density_occludes_where_homogeneous_extinction_only_cues_depth() {
    let dims = [32, 32, 32];
    let n = {
        let v = [0.3f64, -0.5, 0.8];
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        v.map(|x| x / l)
    };
    let centre = n.map(|x| -5.0 * x);
    let count = dims.iter().product::<usize>();
    let (mut red, mut blue) = (vec![0.0f32; count], vec![0.0f32; count]);
    for iz in 0..32 {
        for iy in 0..32 {
            for ix in 0..32 {
                let p = [world(ix, 32), world(iy, 32), world(iz, 32)];
                let i = (iz * 32 + iy) * 32 + ix;
                let d2: f64 = (0..3).map(|d| (p[d] - centre[d]).powi(2)).sum();
                red[i] = (d2 <= 25.0) as u8 as f32;
                blue[i] =
                    (((0..3).map(|d| p[d] * n[d]).sum::<f64>() - 4.0).abs() <= 1.0) as u8 as f32;
            }
        }
    }
    let gamma: Vec<f32> = red.iter().zip(&blue).map(|(r, b)| 0.4 * (r + b)).collect();
    // blue / red over the sphere's silhouette, from the slab's side (V = -n) and the sphere's.
    let ratio = |v: [f64; 3], opacity: Opacity| {
        let view = View {
            direction: v,
            up: [0.0, 1.0, 0.0],
        };
        let cam = camera(&view, dims);
        let (su, sv) = (
            (0..3).map(|d| centre[d] * cam.right[d]).sum::<f64>(),
            (0..3).map(|d| centre[d] * cam.up[d]).sum::<f64>(),
        );
        let mut sums = [0.0f64; 2];
        for (k, vol) in [&blue, &red].into_iter().enumerate() {
            let img = cast(
                &config(vol, dims, Interpolation::Trilinear, CONTINUOUS, opacity),
                &cam,
            );
            for row in 0..cam.size.height {
                for col in 0..cam.size.width {
                    let (u, w) = cam.pixel_uv(row, col);
                    if (u - su).powi(2) + (w - sv).powi(2) < 9.0 {
                        sums[k] += img[row * cam.size.width + col] as f64;
                    }
                }
            }
        }
        sums[0] / sums[1]
    };
    let back = n.map(|x| -x);
    let density = Opacity::Density { gamma: &gamma };
    let flip_density = ratio(back, density) / ratio(n, density);
    let flip_homogeneous = ratio(back, homogeneous(0.1)) / ratio(n, homogeneous(0.1));
    println!("blue/red flip between the two sides: density {flip_density:.1}, homogeneous R=0.1 {flip_homogeneous:.1}");
    assert!(flip_density > 30.0, "density flip {flip_density:.2}");
    assert!(
        flip_homogeneous > 1.5 && flip_homogeneous < 0.2 * flip_density,
        "homogeneous flip {flip_homogeneous:.2}"
    );
}

#[test]
fn homogeneous_extinction_matches_closed_form() {
    let dims = [32, 32, 32];
    let (blobs, vol) = blob_case(dims, 33);
    let vs = views(3, 17);
    let mut worst_tri = 0.0f64;
    for r in [0.05, 0.1, 0.25] {
        for view in vs.iter().skip(3) {
            let cam = camera(view, dims);
            let want = closed_form_image(&blobs, &cam, r);
            let img = cast(
                &config(
                    &vol,
                    dims,
                    Interpolation::BandLimited,
                    CONTINUOUS,
                    homogeneous(r),
                ),
                &cam,
            );
            let err = rel_l2(&img, &want);
            assert!(
                err <= 1e-4,
                "R {r} view {:?}: error {err:.3e}",
                view.direction
            );
            let tri = cast(
                &config(
                    &vol,
                    dims,
                    Interpolation::Trilinear,
                    CONTINUOUS,
                    homogeneous(r),
                ),
                &cam,
            );
            worst_tri = worst_tri.max(rel_l2(&tri, &want));
        }
    }
    println!("R in {{0.05, 0.1, 0.25}} vs closed form: trilinear worst {worst_tri:.2e}");
    assert!(
        worst_tri > 1e-3 && worst_tri < 5e-2,
        "trilinear {worst_tri:.3e}"
    );
}

#[test]
fn matches_the_fourier_renderer() {
    use fvr_core::{prepare, render_plain, Background, Plan, PlanRequest};
    use num_complex::Complex32;
    let dims = [32, 28, 30];
    let (_, vol) = blob_case(dims, 41);
    // CT-like: air at -1000 with the blobs on top, background the border median on both sides.
    let ct: Vec<f32> = vol.iter().map(|v| v * 300.0 - 1000.0).collect();
    let plan = Plan::new(dims, &PlanRequest::tolerance(1e-6)).unwrap();
    for volume in [&vol, &ct] {
        let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
        let mut scr = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
        let spectrum =
            prepare(&plan, volume, Background::BorderMedian, &mut spec, &mut scr).unwrap();
        for view in views(2, 3).iter().skip(6) {
            let size = covering_size(view, dims);
            let mut ws =
                vec![Complex32::new(0.0, 0.0); plan.memory_for_view(view, size).unwrap().workspace];
            let mut fourier = vec![0.0f32; size.width * size.height];
            let cam = render_plain(&spectrum, view, size, &mut fourier, &mut ws).unwrap();
            let rc = RayCast {
                background: spectrum.background(),
                ..RayCast::new(volume, dims)
            };
            let img = cast(&rc, &cam);
            let want: Vec<f64> = fourier.iter().map(|&v| v as f64).collect();
            let err = rel_l2(&img, &want);
            assert!(
                err <= 1e-4,
                "view {:?} c {}: {err:.3e}",
                view.direction,
                rc.background
            );
        }
    }
}

#[test]
fn matches_the_fourier_renderer_with_extinction_and_shading() {
    // The depth-cue issue's target: spatial (homogeneous R, band-limited) against Fourier
    // within 1e-4, and the shading of the same linear model (ambient q + diffuse L.grad q).
    use fvr_core::{prepare, render, Background, DepthCue, Frame, Light, Plan, PlanRequest};
    use num_complex::Complex32;
    let dims = [30, 28, 32];
    let (_, vol) = blob_case(dims, 17);
    let light = Light {
        direction: [0.5, 0.7, -0.4],
        ambient: 0.3,
        diffuse: 0.8,
    };
    for (r, lit) in [
        (0.1, None),
        (0.2, None),
        (0.0, Some(light)),
        (0.1, Some(light)),
    ] {
        let plan = Plan::new(
            dims,
            &PlanRequest {
                max_extinction: r,
                ..PlanRequest::tolerance(1e-6)
            },
        )
        .unwrap();
        let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
        let mut scr = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
        let spectrum = prepare(&plan, &vol, Background::Value(0.0), &mut spec, &mut scr).unwrap();
        for view in views(2, 9).iter().skip(6) {
            let size = covering_size(view, dims);
            let mut ws =
                vec![Complex32::new(0.0, 0.0); plan.memory_for_view(view, size).unwrap().workspace];
            let mut fourier = vec![0.0f32; size.width * size.height];
            let frame = Frame {
                view: *view,
                size,
                cue: DepthCue::Exponential { extinction: r },
                light: lit,
            };
            let rep = render(&spectrum, &frame, &mut fourier, &mut ws).unwrap();
            let rc = RayCast {
                opacity: homogeneous(r),
                light: lit,
                ..RayCast::new(&vol, dims)
            };
            let img = cast(&rc, &rep.camera);
            let want: Vec<f64> = fourier.iter().map(|&v| v as f64).collect();
            let err = rel_l2(&img, &want);
            println!(
                "R {r} light {}: view {:?}: spatial vs Fourier {err:.2e}",
                lit.is_some(),
                view.direction
            );
            assert!(
                err <= 1e-4,
                "R {r} light {lit:?} view {:?}: {err:.3e}",
                view.direction
            );
        }
    }
}

/// Fitted order p of err(step) ~ step^p by least squares on logs.
fn order(steps: &[f64], errs: &[f64]) -> f64 {
    let n = steps.len() as f64;
    let xs: Vec<f64> = steps.iter().map(|s| s.ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let num: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let den: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    num / den
}

#[test]
fn discrete_compositing_converges_to_continuous() {
    let dims = [24, 24, 24];
    let (_, vol) = blob_case(dims, 55);
    // A density that varies: a floor plus the blobs themselves (opacity follows emission).
    let gamma: Vec<f32> = vol.iter().map(|v| 0.02 + 0.1 * v).collect();
    let view = View::along([0.36, -0.48, 0.8]);
    let cam = camera(&view, dims);
    let steps = [0.4, 0.2, 0.1, 0.05];
    let cases: [(&str, Interpolation, Opacity, f64, f64); 4] = [
        (
            "homogeneous R=0.1",
            Interpolation::BandLimited,
            homogeneous(0.1),
            0.9,
            1.1,
        ),
        (
            "density",
            Interpolation::BandLimited,
            Opacity::Density { gamma: &gamma },
            0.9,
            1.1,
        ),
        (
            "density trilinear",
            Interpolation::Trilinear,
            Opacity::Density { gamma: &gamma },
            0.9,
            1.1,
        ),
        // No absorption: the midpoint rule on the kinked trilinear interpolant.
        (
            "R=0 trilinear",
            Interpolation::Trilinear,
            homogeneous(0.0),
            1.8,
            2.3,
        ),
    ];
    for (name, interp, opacity, lo, hi) in cases {
        let reference: Vec<f64> = cast(&config(&vol, dims, interp, CONTINUOUS, opacity), &cam)
            .iter()
            .map(|&v| v as f64)
            .collect();
        let errs: Vec<f64> = steps
            .iter()
            .map(|&step| {
                let img = cast(
                    &config(&vol, dims, interp, Integration::Discrete { step }, opacity),
                    &cam,
                );
                rel_l2(&img, &reference)
            })
            .collect();
        let p = order(&steps, &errs);
        println!(
            "{name}: errors {errs:?}, order {p:.2}",
            errs = errs.iter().map(|e| format!("{e:.2e}")).collect::<Vec<_>>()
        );
        assert!(p > lo && p < hi, "{name}: order {p:.2}, errors {errs:?}");
    }
    // Homogeneous R: the first-order term is exactly exp(R dt / 2), with dt = L / ceil(L / step)
    // per ray; without it the discrete form is the midpoint rule, spectrally accurate here.
    let r = 0.1;
    let reference = cast(
        &config(
            &vol,
            dims,
            Interpolation::BandLimited,
            CONTINUOUS,
            homogeneous(r),
        ),
        &cam,
    );
    let reference: Vec<f64> = reference.iter().map(|&v| v as f64).collect();
    for step in [0.5, 0.25] {
        let img = cast(
            &config(
                &vol,
                dims,
                Interpolation::BandLimited,
                Integration::Discrete { step },
                homogeneous(r),
            ),
            &cam,
        );
        let corrected: Vec<f32> = (0..img.len())
            .map(|i| {
                let (row, col) = (i / cam.size.width, i % cam.size.width);
                match box_chord(cam.pixel(row, col), cam.dir, dims) {
                    Some((t0, t1)) => {
                        let dt = (t1 - t0) / ((t1 - t0) / step).ceil().max(1.0);
                        (img[i] as f64 * (-r * dt / 2.0).exp()) as f32
                    }
                    None => img[i],
                }
            })
            .collect();
        let err = rel_l2(&corrected, &reference);
        println!("homogeneous R=0.1, step {step}: discrete x exp(-R dt/2) vs continuous {err:.2e}");
        assert!(err < 1e-5, "step {step}: {err:.3e}");
    }
}

#[test]
fn constant_density_is_homogeneous_times_entry_factor() {
    // gamma = R on the box: exp(-∫_{t0}^{t} R) = exp(-R t) exp(R t0), so
    // I_density(b) = exp(R t0(b)) I_homogeneous(b), and both have beta_final = exp(-R L(b)).
    let dims = [20, 22, 18];
    let (_, vol) = blob_case(dims, 61);
    let r = 0.15;
    let gamma = vec![r as f32; vol.len()];
    let view = View::along([-0.3, 0.5, 0.81]);
    let cam = camera(&view, dims);
    let integrations = [CONTINUOUS, Integration::Discrete { step: 0.3 }];
    for interp in [Interpolation::Trilinear, Interpolation::BandLimited] {
        for integ in integrations {
            // The box term is analytic for homogeneous, numerical for a density; the discrete
            // form composites it (first order), so compare it with c = 0 only.
            let c = if matches!(integ, Integration::Continuous { .. }) {
                0.3
            } else {
                0.0
            };
            let hom = RayCast {
                background: c,
                ..config(&vol, dims, interp, integ, homogeneous(r))
            };
            let den = RayCast {
                background: c,
                ..config(
                    &vol,
                    dims,
                    interp,
                    integ,
                    Opacity::Density { gamma: &gamma },
                )
            };
            let (ih, bh, _) = cast_beta(&hom, &cam);
            let (id, bd, _) = cast_beta(&den, &cam);
            let mut worst = 0.0f64;
            for row in 0..cam.size.height {
                for col in 0..cam.size.width {
                    let i = row * cam.size.width + col;
                    let want = match box_chord(cam.pixel(row, col), cam.dir, dims) {
                        Some((t0, t1)) => {
                            let rel = (bd[i] as f64 / (-r * (t1 - t0)).exp() - 1.0).abs();
                            assert!(
                                rel < 1e-6 && (bh[i] / bd[i] - 1.0).abs() < 1e-6,
                                "beta {} {}",
                                bh[i],
                                bd[i]
                            );
                            ih[i] as f64 * (r * t0).exp()
                        }
                        None => 0.0,
                    };
                    worst = worst.max((id[i] as f64 - want).abs() / (1.0 + want.abs()));
                }
            }
            assert!(worst < 2e-6, "{interp:?} {integ:?}: {worst:.3e}");
        }
    }
}

#[test]
fn flat_air_background_is_the_box_term() {
    let dims = [26, 24, 28];
    let c = -1000.0f32;
    let air = vec![c; dims[0] * dims[1] * dims[2]];
    let blobs = random_blobs(dims, 4, 71);
    let ct: Vec<f32> = sample_blobs(dims, &blobs)
        .iter()
        .map(|v| v * 300.0 + c)
        .collect();
    let scaled: Vec<Blob> = blobs
        .iter()
        .map(|b| Blob {
            amp: b.amp * 300.0,
            ..*b
        })
        .collect();
    for view in views(2, 13).iter().skip(5) {
        let cam = camera(view, dims);
        for r in [0.0, 0.1] {
            // The model's box term: c ∫_{t0}^{t1} exp(-R t) dt.
            let box_term: Vec<f64> = (0..cam.size.height * cam.size.width)
                .map(|i| {
                    let (row, col) = (i / cam.size.width, i % cam.size.width);
                    match box_chord(cam.pixel(row, col), cam.dir, dims) {
                        Some((t0, t1)) if r == 0.0 => c as f64 * (t1 - t0),
                        Some((t0, t1)) => c as f64 * ((-r * t0).exp() - (-r * t1).exp()) / r,
                        None => 0.0,
                    }
                })
                .collect();
            for interp in [Interpolation::Trilinear, Interpolation::BandLimited] {
                for integ in [CONTINUOUS, Integration::Discrete { step: 0.5 }] {
                    let rc = RayCast {
                        background: c,
                        ..config(&air, dims, interp, integ, homogeneous(r))
                    };
                    let flat = cast(&rc, &cam);
                    let err = rel_l2(&flat, &box_term);
                    assert!(err < 1e-7, "air {interp:?} {integ:?} R {r}: {err:.2e}");
                    if matches!(integ, Integration::Continuous { .. }) {
                        let img = cast(&RayCast { volume: &ct, ..rc }, &cam);
                        let blobs_only: Vec<f32> = img
                            .iter()
                            .zip(&box_term)
                            .map(|(v, b)| (*v as f64 - b) as f32)
                            .collect();
                        let err = rel_l2(&blobs_only, &closed_form_image(&scaled, &cam, r));
                        let bound = if interp == Interpolation::Trilinear {
                            5e-2
                        } else {
                            1e-4
                        };
                        assert!(err < bound, "ct {interp:?} R {r}: {err:.2e}");
                    }
                }
            }
        }
    }
}

#[test]
fn axis_aligned_rays_through_voxel_centres_sum_the_voxels() {
    // Any volume, any background: the half-sample symmetric extension keeps the integral.
    let dims = [6, 8, 10];
    let mut rng = Rng(99);
    let vol: Vec<f32> = (0..480).map(|_| rng.range(-1200.0, 300.0) as f32).collect();
    let view = View::along([0.0, 0.0, 1.0]);
    let size = ImageSize {
        width: 6,
        height: 8,
    };
    let cam = Camera::new(&view, size, dims).unwrap();
    for interp in [Interpolation::Trilinear, Interpolation::BandLimited] {
        for integ in [CONTINUOUS, Integration::Discrete { step: 1.0 }] {
            for c in [0.0f32, -1000.0] {
                let rc = RayCast {
                    background: c,
                    ..config(&vol, dims, interp, integ, homogeneous(0.0))
                };
                let img = cast(&rc, &cam);
                for row in 0..8 {
                    for col in 0..6 {
                        // right = -x, up = +y for a view along +z.
                        let (ix, iy) = (5 - col, 7 - row);
                        let sum: f64 = (0..10).map(|iz| vol[(iz * 8 + iy) * 6 + ix] as f64).sum();
                        let got = img[row * 6 + col] as f64;
                        assert!(
                            (got - sum).abs() <= 1e-5 * sum.abs().max(1.0),
                            "{interp:?} {integ:?} c {c}: ({row}, {col}) {got} vs {sum}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn continuous_tolerance_is_honoured_on_full_band_content() {
    let dims = [20, 20, 20];
    let vol = sphere_and_slab(dims);
    let gamma: Vec<f32> = vol.iter().map(|v| 0.3 * v).collect();
    let view = View::along([0.6, 0.3, -0.74]);
    let cam = camera(&view, dims);
    for interp in [Interpolation::Trilinear, Interpolation::BandLimited] {
        for opacity in [homogeneous(0.2), Opacity::Density { gamma: &gamma }] {
            let fine = cast(
                &config(
                    &vol,
                    dims,
                    interp,
                    Integration::Continuous { tolerance: 1e-12 },
                    opacity,
                ),
                &cam,
            );
            let fine: Vec<f64> = fine.iter().map(|&v| v as f64).collect();
            for tol in [1e-2, 1e-4, 1e-6] {
                let img = cast(
                    &config(
                        &vol,
                        dims,
                        interp,
                        Integration::Continuous { tolerance: tol },
                        opacity,
                    ),
                    &cam,
                );
                let err = rel_l2(&img, &fine);
                let kind = match opacity {
                    Opacity::Density { .. } => "density",
                    Opacity::Homogeneous { .. } => "homogeneous",
                };
                println!("{interp:?} {kind}: tolerance {tol:e} -> {err:.2e}");
                assert!(err <= tol.max(1e-6), "{interp:?} tol {tol:e}: {err:.3e}");
            }
        }
    }
}

/// A spline through densities >= 0 dips below zero beside a step; the integrators clamp it
/// there (no medium amplifies light), and the continuous form must still meet its tolerance
/// across the clamp's corners (the halving of parts that hold a corner is what keeps
/// `continuous_tolerance_is_honoured_on_full_band_content` under its bounds with a density),
/// checked here against the midpoint rule at a tiny step (an
/// independent method: eqs. 2-3 weight each slab by the transmittance at its front, an O(h)
/// error that one Richardson step removes, leaving ~1e-7 at h = 2e-4).
#[test]
fn a_dipping_spline_density_is_clamped_and_integrated_across_its_corners() {
    // The shrunk proptest case: trilinear would give 1 exactly at both pixels.
    let (vol, gamma) = ([0.0f32; 3], [0.0f32, 0.0, 0.2620562]);
    let rc = config(
        &vol,
        [3, 1, 1],
        Interpolation::BandLimited,
        Integration::Continuous { tolerance: 1e-8 },
        Opacity::Density { gamma: &gamma },
    );
    let view = View::along([0.0, 0.0, 1.0]);
    let cam = Camera::new(
        &view,
        ImageSize {
            width: 2,
            height: 1,
        },
        [3, 1, 1],
    )
    .unwrap();
    let (_, beta, _) = cast_beta(&rc, &cam);
    assert!(beta.iter().all(|b| (0.0..=1.0).contains(b)), "{beta:?}");

    // A dense 2x2x2 cube in a clear 6^3 box, seen obliquely: the spline rings below zero
    // around it, and the rays cross the ringing at every angle.
    let dims = [6, 6, 6];
    let inside = |i: usize| (2..4).contains(&i);
    let gamma: Vec<f32> = (0..216)
        .map(|i| {
            if inside(i % 6) && inside(i / 6 % 6) && inside(i / 36) {
                2.0
            } else {
                0.0
            }
        })
        .collect();
    let vol: Vec<f32> = (0..216).map(|i| 1.0 + 0.01 * i as f32).collect();
    let view = View::along([0.6, 0.3, -0.74]);
    let cam = Camera::new(
        &view,
        ImageSize {
            width: 3,
            height: 3,
        },
        dims,
    )
    .unwrap();
    let with = |integration| {
        let rc = config(
            &vol,
            dims,
            Interpolation::BandLimited,
            integration,
            Opacity::Density { gamma: &gamma },
        );
        let (img, beta, _) = cast_beta(&rc, &cam);
        (img, beta)
    };
    let (fine, beta_ref) = with(Integration::Discrete { step: 2e-4 });
    let (coarse, _) = with(Integration::Discrete { step: 4e-4 });
    let reference: Vec<f64> = fine
        .iter()
        .zip(&coarse)
        .map(|(&f, &c)| 2.0 * f as f64 - c as f64)
        .collect();
    let beta_ref: Vec<f64> = beta_ref.iter().map(|&b| b as f64).collect();
    for tol in [1e-4, 1e-6] {
        let (got, beta) = with(Integration::Continuous { tolerance: tol });
        let err = rel_l2(&got, &reference);
        let beta_err = rel_l2(&beta, &beta_ref);
        println!("tolerance {tol:e}: value {err:.2e}, transmittance {beta_err:.2e}");
        assert!(err <= tol.max(1e-6), "tol {tol:e}: value {err:.2e}");
        assert!(
            beta_err <= tol.max(1e-6),
            "tol {tol:e}: transmittance {beta_err:.2e}"
        );
    }
}

#[test]
fn rows_split_across_threads_match_the_whole_image() {
    let dims = [20, 20, 20];
    let (_, vol) = blob_case(dims, 81);
    let gamma: Vec<f32> = vol.iter().map(|v| 0.1 * v).collect();
    let rc = config(
        &vol,
        dims,
        Interpolation::BandLimited,
        CONTINUOUS,
        Opacity::Density { gamma: &gamma },
    );
    let cam = camera(&View::along([0.2, 0.9, -0.4]), dims);
    let (whole, beta, report) = cast_beta(&rc, &cam);
    let mut scratch = vec![0.0f64; rc.scratch_len()];
    let prepared = rc.prepare(&mut scratch).unwrap();
    let (w, h) = (cam.size.width, cam.size.height);
    let mut img = vec![0.0f32; w * h];
    let mut bt = vec![0.0f32; w * h];
    let split = h / 3;
    let (top, bottom) = img.split_at_mut(split * w);
    let (btop, bbottom) = bt.split_at_mut(split * w);
    let (ra, rb) = std::thread::scope(|s| {
        let a = s.spawn(|| {
            prepared
                .render_rows(&cam, 0..split, top, Some(btop))
                .unwrap()
        });
        let b = prepared
            .render_rows(&cam, split..h, bottom, Some(bbottom))
            .unwrap();
        (a.join().unwrap(), b)
    });
    assert_eq!(img, whole);
    assert_eq!(bt, beta);
    assert_eq!(ra.merge(rb), report);
    assert!(report.min_transmittance < 1.0 && report.rays > 0);
}

#[test]
fn normalisation_divides_by_opacity() {
    let dims = [16, 16, 16];
    let (_, vol) = blob_case(dims, 91);
    let gamma: Vec<f32> = vol.iter().map(|v| 0.05 + 0.2 * v).collect();
    let cam = camera(&View::along([0.5, 0.5, 0.7]), dims);
    for integ in [CONTINUOUS, Integration::Discrete { step: 0.25 }] {
        let rc = config(
            &vol,
            dims,
            Interpolation::BandLimited,
            integ,
            Opacity::Density { gamma: &gamma },
        );
        let (img, beta, _) = cast_beta(&rc, &cam);
        let norm = cast(
            &RayCast {
                normalise: true,
                ..rc
            },
            &cam,
        );
        for i in 0..img.len() {
            let want = if beta[i] < 1.0 {
                img[i] as f64 / (1.0 - beta[i] as f64)
            } else {
                img[i] as f64
            };
            assert!(
                (norm[i] as f64 - want).abs() <= 1e-5 * want.abs().max(1e-3),
                "{i}: {} vs {want}",
                norm[i]
            );
        }
    }
}

#[test]
fn bad_inputs_are_errors() {
    let dims = [8, 8, 8];
    let vol = vec![0.5f32; 512];
    let cam = camera(&View::along([0.3, 0.2, 0.9]), dims);
    let n = cam.size.width * cam.size.height;
    let run = |rc: &RayCast| {
        let mut scratch = vec![0.0f64; rc.scratch_len().max(1024)];
        let mut img = vec![0.0f32; n];
        rc.render(&cam, &mut img, None, &mut scratch)
    };
    let ok = RayCast::new(&vol, dims);
    assert!(run(&ok).is_ok());
    let bad_dims = RayCast::new(&vol, [8, 0, 8]);
    assert_eq!(run(&bad_dims), Err(Error::InvalidDims { dims: [8, 0, 8] }));
    let huge = RayCast::new(&vol, [usize::MAX, 2, 2]);
    assert!(matches!(run(&huge), Err(Error::InvalidDims { .. })));
    assert_eq!(
        run(&RayCast::new(&vol[..500], dims)),
        Err(Error::BufferSize {
            buffer: Buffer::Volume,
            needed: 512,
            got: 500
        })
    );
    let mut nan = vol.clone();
    nan[77] = f32::NAN;
    assert_eq!(
        run(&RayCast::new(&nan, dims)),
        Err(Error::NonFiniteSample { index: 77 })
    );
    let bg = RayCast {
        background: f32::INFINITY,
        ..ok
    };
    assert_eq!(run(&bg), Err(Error::InvalidBackground));
    for r in [-0.1, f64::NAN, f64::INFINITY] {
        let rc = RayCast {
            opacity: homogeneous(r),
            ..ok
        };
        assert_eq!(run(&rc), Err(Error::InvalidCue), "R {r}");
    }
    let short = vec![0.1f32; 511];
    let rc = RayCast {
        opacity: Opacity::Density { gamma: &short },
        ..ok
    };
    assert_eq!(
        run(&rc),
        Err(Error::BufferSize {
            buffer: Buffer::Density,
            needed: 512,
            got: 511
        })
    );
    for (i, g) in [(3usize, -0.5f32), (9, f32::NAN), (11, f32::INFINITY)] {
        let mut gamma = vec![0.1f32; 512];
        gamma[i] = g;
        let rc = RayCast {
            opacity: Opacity::Density { gamma: &gamma },
            ..ok
        };
        assert_eq!(
            run(&rc),
            Err(Error::InvalidDensity { index: i }),
            "gamma {g}"
        );
    }
    for tol in [0.0, 1.0, -1e-3, f64::NAN] {
        let rc = RayCast {
            integration: Integration::Continuous { tolerance: tol },
            ..ok
        };
        assert!(
            matches!(run(&rc), Err(Error::InvalidTolerance(_))),
            "tol {tol}"
        );
    }
    for step in [0.0, -0.5, f64::NAN, f64::INFINITY, 1e-9] {
        let rc = RayCast {
            integration: Integration::Discrete { step },
            ..ok
        };
        assert!(
            matches!(run(&rc), Err(Error::InvalidStep(_))),
            "step {step}"
        );
    }
    for degree in [0, 2, 4, 13] {
        let rc = RayCast {
            interpolation: Interpolation::BSpline { degree },
            ..ok
        };
        assert_eq!(run(&rc), Err(Error::InvalidKernel), "degree {degree}");
    }
    // Buffers too small.
    let mut img = vec![0.0f32; n];
    let mut small = vec![0.0f64; 511];
    assert_eq!(
        ok.render(&cam, &mut img, None, &mut small),
        Err(Error::BufferSize {
            buffer: Buffer::RayScratch,
            needed: 512,
            got: 511
        })
    );
    let mut scratch = vec![0.0f64; ok.scratch_len()];
    assert_eq!(
        ok.render(&cam, &mut img[..n - 1], None, &mut scratch),
        Err(Error::BufferSize {
            buffer: Buffer::Image,
            needed: n,
            got: n - 1
        })
    );
    let mut beta = vec![0.0f32; 3];
    assert_eq!(
        ok.render(&cam, &mut img, Some(&mut beta), &mut scratch),
        Err(Error::BufferSize {
            buffer: Buffer::Transmittance,
            needed: n,
            got: 3
        })
    );
    let prepared = ok.prepare(&mut scratch).unwrap();
    let h = cam.size.height;
    #[allow(clippy::reversed_empty_ranges)]
    let backwards = 3..2;
    assert!(matches!(
        prepared.render_rows(&cam, backwards, &mut img, None),
        Err(Error::InvalidRows { .. })
    ));
    assert!(matches!(
        prepared.render_rows(&cam, 0..h + 1, &mut img, None),
        Err(Error::InvalidRows { .. })
    ));
    // Extinction strong enough to overflow f32 in front of the centre plane.
    let rc = RayCast {
        opacity: homogeneous(20.0),
        ..ok
    };
    assert!(matches!(run(&rc), Err(Error::ImageOverflow { .. })));
    // Trilinear needs no scratch; a 1x1x1 volume works.
    assert_eq!(
        RayCast {
            interpolation: Interpolation::Trilinear,
            ..ok
        }
        .scratch_len(),
        0
    );
    let one = [2.0f32];
    let cam1 = Camera::new(
        &View::along([0.0, 0.0, 1.0]),
        ImageSize {
            width: 1,
            height: 1,
        },
        [1, 1, 1],
    )
    .unwrap();
    for interp in [Interpolation::Trilinear, Interpolation::BandLimited] {
        let img = cast(
            &RayCast {
                interpolation: interp,
                ..RayCast::new(&one, [1, 1, 1])
            },
            &cam1,
        );
        assert!((img[0] - 2.0).abs() < 1e-6, "{interp:?}: {}", img[0]);
    }
}

/// Prints the accuracy table (interpolation x integration x R): `cargo test --release --test
/// raycast -- --ignored --nocapture table`.
#[test]
#[ignore]
fn table() {
    let dims = [32, 32, 32];
    let (blobs, vol) = blob_case(dims, 7);
    let views = test_views(6, 11);
    let interps = [
        ("trilinear", Interpolation::Trilinear),
        ("bspline3", Interpolation::BSpline { degree: 3 }),
        ("bspline5", Interpolation::BSpline { degree: 5 }),
        ("bspline7", Interpolation::BandLimited),
        ("bspline9", Interpolation::BSpline { degree: 9 }),
    ];
    let integs = [
        ("cont 1e-6", Integration::Continuous { tolerance: 1e-6 }),
        ("disc 0.5", Integration::Discrete { step: 0.5 }),
        ("disc 0.1", Integration::Discrete { step: 0.1 }),
    ];
    let exacts: Vec<Vec<f64>> = views
        .iter()
        .map(|v| exact_image(&vol, dims, &camera(v, dims), 0.0))
        .collect();
    for (iname, interp) in interps {
        for (gname, integ) in integs {
            for r in [0.0, 0.05, 0.1, 0.25] {
                let mut worst_exact = 0.0f64;
                let mut worst_closed = 0.0f64;
                let t = Instant::now();
                for (v, exact) in views.iter().zip(&exacts) {
                    let cam = camera(v, dims);
                    let mut rc = RayCast::new(&vol, dims);
                    rc.interpolation = interp;
                    rc.integration = integ;
                    rc.opacity = Opacity::Homogeneous { extinction: r };
                    let img = cast(&rc, &cam);
                    if r == 0.0 {
                        worst_exact = worst_exact.max(rel_l2(&img, exact));
                    }
                    worst_closed =
                        worst_closed.max(rel_l2(&img, &closed_form_image(&blobs, &cam, r)));
                }
                println!(
                    "{iname:10} {gname:10} R={r:<5} exact {worst_exact:.2e} closed {worst_closed:.2e}  ({:.0} ms/view)",
                    t.elapsed().as_secs_f64() * 1e3 / views.len() as f64
                );
            }
        }
    }
}

#[test]
#[ignore]
fn narrow() {
    let dims = [32, 32, 32];
    let mut blobs = random_blobs(dims, 10, 3);
    for b in &mut blobs {
        b.sigma = 1.6;
    }
    let vol = sample_blobs(dims, &blobs);
    let views = test_views(6, 11);
    for degree in [3usize, 5, 7] {
        let mut worst = [0.0f64; 2];
        for v in &views {
            let cam = camera(v, dims);
            let exact = exact_image(&vol, dims, &cam, 0.0);
            for (k, r) in [0.0, 0.25].into_iter().enumerate() {
                let mut rc = RayCast::new(&vol, dims);
                rc.interpolation = Interpolation::BSpline { degree };
                rc.opacity = Opacity::Homogeneous { extinction: r };
                let img = cast(&rc, &cam);
                let e = if r == 0.0 {
                    rel_l2(&img, &exact)
                } else {
                    rel_l2(&img, &closed_form_image(&blobs, &cam, r))
                };
                worst[k] = worst[k].max(e);
            }
        }
        println!(
            "degree {degree}: R=0 vs exact {:.2e}, R=0.25 vs closed {:.2e}",
            worst[0], worst[1]
        );
    }
}

#[test]
#[ignore]
fn timing() {
    for n in [32usize, 64] {
        let dims = [n, n, n];
        let (_, vol) = blob_case(dims, 7);
        let gamma: Vec<f32> = vol.iter().map(|v| 0.05 + 0.1 * v).collect();
        let view = View::along([0.31, 0.52, 0.79]);
        let cam = camera(&view, dims);
        for (name, interp, integ) in [
            (
                "trilinear cont",
                Interpolation::Trilinear,
                Integration::Continuous { tolerance: 1e-6 },
            ),
            (
                "trilinear disc 0.5",
                Interpolation::Trilinear,
                Integration::Discrete { step: 0.5 },
            ),
            (
                "bandlimited cont 1e-6",
                Interpolation::BandLimited,
                Integration::Continuous { tolerance: 1e-6 },
            ),
            (
                "bandlimited cont 1e-3",
                Interpolation::BandLimited,
                Integration::Continuous { tolerance: 1e-3 },
            ),
            (
                "bandlimited density cont",
                Interpolation::BandLimited,
                Integration::Continuous { tolerance: 1e-6 },
            ),
            (
                "bandlimited disc 0.5",
                Interpolation::BandLimited,
                Integration::Discrete { step: 0.5 },
            ),
        ] {
            let mut rc = RayCast::new(&vol, dims);
            rc.interpolation = interp;
            rc.integration = integ;
            if name.contains("density") {
                rc.opacity = Opacity::Density { gamma: &gamma };
            }
            let mut scratch = vec![0.0f64; rc.scratch_len()];
            let mut img = vec![0.0f32; cam.size.width * cam.size.height];
            // Best of 3: the machine is shared.
            let mut ms = f64::INFINITY;
            let mut rep = RayReport::default();
            for _ in 0..3 {
                let t = Instant::now();
                rep = rc.render(&cam, &mut img, None, &mut scratch).unwrap();
                ms = ms.min(t.elapsed().as_secs_f64() * 1e3);
            }
            println!(
                "N={n} {}x{} {name:24} {ms:8.1} ms  {} rays {:.1} evals/ray {:.0} ns/eval",
                cam.size.width,
                cam.size.height,
                rep.rays,
                rep.evaluations as f64 / rep.rays as f64,
                ms * 1e6 / rep.evaluations as f64
            );
        }
    }
}
