//! Depth cues and shading against the exact model (the DTFT of `q w(V.x)`, DESIGN section 2)
//! and closed-form blob images; the paper's claims about the Taylor orders; the hard cases of
//! strong attenuation and R -> 0.

mod common;

use common::*;
use fvr_core::{
    prepare, render, Background, Camera, CueWidths, DepthCue, Error, Frame, Light, Plan,
    PlanRequest, View,
};
use num_complex::Complex32;

struct Prepared {
    plan: Plan,
    spec: Vec<Complex32>,
    background: f32,
    meta: fvr_core::SpectrumMeta,
}

fn prepared(volume: &[f32], dims: [usize; 3], request: PlanRequest, bg: Background) -> Prepared {
    let plan = Plan::new(dims, &request).unwrap();
    let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
    let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
    let meta = prepare(&plan, volume, bg, &mut spec, &mut scratch)
        .unwrap()
        .meta();
    Prepared {
        plan,
        spec,
        background: meta.background,
        meta,
    }
}

impl Prepared {
    fn render(&self, frame: &Frame) -> Result<(Vec<f32>, fvr_core::FrameReport), Error> {
        let spectrum = fvr_core::Spectrum::from_meta(&self.plan, &self.spec, self.meta).unwrap();
        let mem = self.plan.memory_for_view(&frame.view, frame.size).unwrap();
        let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
        let mut img = vec![0.0f32; frame.size.width * frame.size.height];
        let report = render(&spectrum, frame, &mut img, &mut ws)?;
        Ok((img, report))
    }
}

fn frame(view: View, dims: [usize; 3], cue: DepthCue) -> Frame {
    Frame {
        view,
        size: covering_size(&view, dims),
        cue,
        light: None,
    }
}

fn views() -> Vec<View> {
    // Axes (the whole depth shift on one axis), a direction 1e-7 off an axis, and oblique ones.
    let all = test_views(4, 19);
    [0, 3, 5, 6, 8, 9, 10, 11].iter().map(|&i| all[i]).collect()
}

#[test]
fn exponential_matches_exact_model_at_1e4_up_to_rn_8() {
    let dims = [28, 24, 30];
    let volume = sample_blobs(dims, &random_blobs(dims, 5, 2));
    let n = 30.0;
    for rn in [0.5, 2.0, 4.0, 8.0] {
        let r = rn / n;
        let p = prepared(
            &volume,
            dims,
            PlanRequest {
                max_extinction: r,
                ..PlanRequest::tolerance(1e-4)
            },
            Background::Value(0.0),
        );
        for view in views() {
            let f = frame(view, dims, DepthCue::Exponential { extinction: r });
            let cam = Camera::new(&f.view, f.size, dims).unwrap();
            let exact = exact_image_weighted(&volume, dims, &cam, 0.0, |t| (-r * t).exp());
            let (img, rep) = p.render(&f).unwrap();
            let err = rel_l2(&img, &exact);
            assert!(
                err <= 1e-4,
                "R.N={rn} view {:?}: {err:.3e} (w {})",
                view.direction,
                rep.kernel_width
            );
            // The view's (data-aware) estimate is never below the measured error (how close it
            // comes is the stability suite's business).
            assert!(
                rep.estimate >= err,
                "R.N={rn} view {:?}: estimate {:.3e} measured {err:.3e}",
                view.direction,
                rep.estimate
            );
        }
    }
}

#[test]
fn exponential_matches_closed_form_at_1e6_up_to_rn_4() {
    let dims = [40, 36, 44];
    let blobs = random_blobs(dims, 8, 5);
    let volume = sample_blobs(dims, &blobs);
    let n = 44.0;
    for rn in [1.0, 4.0] {
        let r = rn / n;
        let p = prepared(
            &volume,
            dims,
            PlanRequest {
                max_extinction: r,
                ..PlanRequest::tolerance(1e-6)
            },
            Background::Value(0.0),
        );
        for view in views() {
            let f = frame(view, dims, DepthCue::Exponential { extinction: r });
            let cam = Camera::new(&f.view, f.size, dims).unwrap();
            let want = closed_form_image(&blobs, &cam, r);
            let (img, _) = p.render(&f).unwrap();
            let err = rel_l2(&img, &want);
            assert!(err <= 1e-5, "R.N={rn} view {:?}: {err:.3e}", view.direction);
        }
    }
}

#[test]
fn zero_extinction_is_plain_and_the_limit_is_continuous() {
    let dims = [20, 18, 22];
    let volume = sample_blobs(dims, &random_blobs(dims, 3, 8));
    let p = prepared(
        &volume,
        dims,
        PlanRequest {
            max_extinction: 0.1,
            ..PlanRequest::tolerance(1e-5)
        },
        Background::BorderMedian,
    );
    for view in views() {
        let (plain, _) = p.render(&frame(view, dims, DepthCue::None)).unwrap();
        for r in [0.0, 1e-300, 1e-12, 1e-9] {
            for cue in [
                DepthCue::Exponential { extinction: r },
                DepthCue::Taylor {
                    extinction: r,
                    order: 3,
                },
            ] {
                let (img, _) = p.render(&frame(view, dims, cue)).unwrap();
                assert!(img.iter().all(|v| v.is_finite()), "{cue:?}");
                let plain64: Vec<f64> = plain.iter().map(|&v| v as f64).collect();
                let d = rel_l2(&img, &plain64);
                assert!(d < 2e-6, "{cue:?} view {:?}: {d:.3e}", view.direction);
            }
        }
    }
}

#[test]
fn taylor_orders_reproduce_plain_and_linear_cueing() {
    // The paper: plain FVR is the 0th Taylor order of exp(-R t), Totsuka-Levoy's linear cue the
    // 1st (C_avg = 1, C_cue = -R).
    let dims = [24, 22, 26];
    let volume = sample_blobs(dims, &random_blobs(dims, 4, 12));
    let p = prepared(
        &volume,
        dims,
        PlanRequest::tolerance(1e-6),
        Background::Value(0.0),
    );
    let r = 2.0 / 26.0;
    for view in views() {
        let (plain, _) = p.render(&frame(view, dims, DepthCue::None)).unwrap();
        let (t0, _) = p
            .render(&frame(
                view,
                dims,
                DepthCue::Taylor {
                    extinction: r,
                    order: 0,
                },
            ))
            .unwrap();
        let (lin, _) = p
            .render(&frame(
                view,
                dims,
                DepthCue::Linear {
                    average: 1.0,
                    slope: -r,
                },
            ))
            .unwrap();
        let (t1, _) = p
            .render(&frame(
                view,
                dims,
                DepthCue::Taylor {
                    extinction: r,
                    order: 1,
                },
            ))
            .unwrap();
        let as64 = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<f64>>();
        assert!(rel_l2(&t0, &as64(&plain)) < 1e-6, "order 0 vs plain");
        assert!(rel_l2(&t1, &as64(&lin)) < 1e-6, "order 1 vs linear");
        // And each against its exact model.
        let cam = Camera::new(&view, covering_size(&view, dims), dims).unwrap();
        let exact_lin = exact_image_weighted(&volume, dims, &cam, 0.0, |t| 1.0 - r * t);
        let err = rel_l2(&lin, &exact_lin);
        assert!(err < 1e-5, "linear vs exact: {err:.3e}");
    }
}

#[test]
fn taylor_error_falls_with_order_until_the_series_cancels() {
    // A volume that fills its box in depth, so every order of the series matters.
    let dims = [24, 24, 24];
    let volume = sphere_and_slab(dims);
    let p = prepared(
        &volume,
        dims,
        PlanRequest::tolerance(1e-6),
        Background::Value(0.0),
    );
    let view = View::along([0.3, 0.5, 0.81]);
    let cam = Camera::new(&view, covering_size(&view, dims), dims).unwrap();
    for rn in [1.0, 4.0, 16.0] {
        let r = rn / 24.0;
        let exact = exact_image_weighted(&volume, dims, &cam, 0.0, |t| (-r * t).exp());
        let errs: Vec<f64> = (0..=8)
            .map(|order| {
                let cue = DepthCue::Taylor {
                    extinction: r,
                    order,
                };
                let (img, _) = p.render(&frame(view, dims, cue)).unwrap();
                rel_l2(&img, &exact)
            })
            .collect();
        let shown: Vec<String> = errs.iter().map(|e| format!("{e:.2e}")).collect();
        eprintln!("R.N={rn}: Taylor errors by order 0..8: {}", shown.join(" "));
        match rn as u32 {
            1 | 4 => {
                // The truncation error falls with every order until it meets the f32 floor.
                for n in 1..=8 {
                    if errs[n - 1] > 1e-5 {
                        assert!(errs[n] < errs[n - 1], "R.N={rn} order {n}: {errs:?}");
                    }
                }
                let bound = if rn == 1.0 { 1e-6 } else { 1e-3 };
                assert!(errs[8] < bound, "{errs:?}");
            }
            // At R.N = 16 the partial sums grow with the order while n < R t (up to ~14 at the
            // back of the box): past order 3 the error rises, and by order 8 it exceeds the image.
            _ => {
                assert!(errs[8] > errs[3] && errs[8] > 1.0, "{errs:?}");
            }
        }
    }
}

#[test]
fn linear_cue_matches_exact_model() {
    let dims = [22, 26, 20];
    let volume = sample_blobs(dims, &random_blobs(dims, 4, 31));
    let p = prepared(
        &volume,
        dims,
        PlanRequest::tolerance(1e-5),
        Background::BorderMedian,
    );
    for view in views() {
        let cue = DepthCue::Linear {
            average: 0.8,
            slope: 0.03,
        };
        let f = frame(view, dims, cue);
        let cam = Camera::new(&f.view, f.size, dims).unwrap();
        let exact =
            exact_image_weighted(&volume, dims, &cam, p.background as f64, |t| 0.8 + 0.03 * t);
        let (img, _) = p.render(&f).unwrap();
        let err = rel_l2(&img, &exact);
        assert!(err <= 1e-5, "view {:?}: {err:.3e}", view.direction);
    }
}

#[test]
fn exponential_with_background_and_offset() {
    // CT-like: -1000 everywhere with structure, exponential cue; the box term is the cue's
    // integral over each chord.
    let dims = [20, 22, 18];
    let volume: Vec<f32> = sample_blobs(dims, &random_blobs(dims, 3, 77))
        .iter()
        .map(|v| 400.0 * v - 1000.0)
        .collect();
    let r = 3.0 / 22.0;
    let p = prepared(
        &volume,
        dims,
        PlanRequest {
            max_extinction: r,
            ..PlanRequest::tolerance(1e-4)
        },
        Background::BorderMedian,
    );
    assert_eq!(p.background, -1000.0);
    for view in views() {
        let f = frame(view, dims, DepthCue::Exponential { extinction: r });
        let cam = Camera::new(&f.view, f.size, dims).unwrap();
        let exact = exact_image_weighted(&volume, dims, &cam, -1000.0, |t| (-r * t).exp());
        let (img, _) = p.render(&f).unwrap();
        let err = rel_l2(&img, &exact);
        assert!(err <= 1e-4, "view {:?}: {err:.3e}", view.direction);
    }
}

/// `CueWidths::Fitted`: exponential views take the widths their own data-aware estimate asks
/// for, from the plan's base width up (`Plan::exponential_view`), not the worst case over all
/// volumes. Still within the tolerance of the exact model and under their estimate, on smooth
/// blobs (where the widths stay narrow) and on the full-band sphere + slab (where the estimate
/// must widen them), on a plan made for plain views and on one made for the extinction.
#[test]
fn fitted_cue_widths_meet_the_tolerance_with_fewer_taps() {
    let dims = [24, 22, 26];
    let n = 26.0;
    let smooth = sample_blobs(dims, &random_blobs(dims, 5, 7));
    let hard = sphere_and_slab(dims);
    for (name, volume) in [("blobs", &smooth), ("sphere+slab", &hard)] {
        for (eps, planned_rn) in [(1e-4, 0.0), (1e-6, 0.0), (1e-6, 2.0)] {
            let request = PlanRequest {
                max_extinction: planned_rn / n,
                cue_widths: CueWidths::Fitted,
                ..PlanRequest::tolerance(eps)
            };
            let p = prepared(volume, dims, request, Background::Value(0.0));
            let (mut narrower, mut total) = (0, 0);
            for rn in [0.5, 2.0] {
                let r = rn / n;
                for view in views() {
                    let f = frame(view, dims, DepthCue::Exponential { extinction: r });
                    let cam = Camera::new(&f.view, f.size, dims).unwrap();
                    let exact = exact_image_weighted(volume, dims, &cam, 0.0, |t| (-r * t).exp());
                    let (img, rep) = p.render(&f).unwrap();
                    let err = rel_l2(&img, &exact);
                    let ctx = format!(
                        "{name} eps {eps:e} plan R.N {planned_rn} R.N {rn} view {:?}",
                        view.direction
                    );
                    assert!(err <= eps, "{ctx}: {err:.3e} (w {})", rep.kernel_width);
                    assert!(rep.estimate >= err, "{ctx}: estimate {:.3e}", rep.estimate);
                    let worst = p.plan.exponential_widths(r, cam.dir).unwrap();
                    let widest = worst.iter().copied().max().unwrap_or(0);
                    assert!(rep.kernel_width <= widest, "{ctx}: w {}", rep.kernel_width);
                    narrower += usize::from(rep.kernel_width < widest);
                    total += 1;
                }
            }
            println!(
                "{name} eps {eps:e} plan R.N {planned_rn}: {narrower} of {total} views narrower"
            );
            if name == "blobs" {
                assert!(narrower > 0, "{name} eps {eps:e}: no view fitted narrower");
            }
        }
    }
}

#[test]
fn strong_attenuation_is_refused_not_garbled() {
    let dims = [24, 24, 24];
    let volume = sample_blobs(dims, &random_blobs(dims, 3, 1));
    // Planning for R.N = 30 at 1e-4 cannot be met in f32: an error, not a plan.
    let r = 30.0 / 24.0;
    let req = PlanRequest {
        max_extinction: r,
        ..PlanRequest::tolerance(1e-4)
    };
    assert!(matches!(
        Plan::new(dims, &req),
        Err(Error::ToleranceUnreachable { .. })
    ));
    // A plan for plain views asked for such a view refuses it too...
    let p = prepared(
        &volume,
        dims,
        PlanRequest::tolerance(1e-4),
        Background::Value(0.0),
    );
    let f = frame(
        View::along([0.0, 0.0, 1.0]),
        dims,
        DepthCue::Exponential { extinction: r },
    );
    assert!(matches!(
        p.render(&f),
        Err(Error::ToleranceUnreachable { .. })
    ));
    // ...unless best effort is asked for: then the image comes with an estimate above eps.
    let be = prepared(
        &volume,
        dims,
        PlanRequest {
            best_effort: true,
            ..PlanRequest::tolerance(1e-4)
        },
        Background::Value(0.0),
    );
    let (img, rep) = be.render(&f).unwrap();
    assert!(img.iter().all(|v| v.is_finite()));
    assert!(rep.estimate > 1e-4, "estimate {:.3e}", rep.estimate);
    // Best effort stops where the bound does: at R.N = 178 the cued roundoff estimate
    // (exp(R N / 2) times the f32 floor) is infinite, and no plan is one (found by the
    // no-panic property test).
    let req = PlanRequest {
        sigma: 1.25,
        best_effort: true,
        max_extinction: 0.0867,
        ..PlanRequest::tolerance(1e-5)
    };
    match Plan::new([1, 1, 2048], &req) {
        Err(e @ Error::ToleranceUnreachable { best, .. }) if best.is_infinite() => {
            assert!(e.to_string().contains("not even by best effort"), "{e}");
        }
        other => panic!("expected an unbounded-estimate error, got {other:?}"),
    }
}

#[test]
fn bad_cues_are_errors() {
    let dims = [8, 8, 8];
    let p = prepared(
        &vec![1.0; 512],
        dims,
        PlanRequest::default(),
        Background::Value(0.0),
    );
    let view = View::along([0.0, 0.0, 1.0]);
    for cue in [
        DepthCue::Exponential { extinction: -0.1 },
        DepthCue::Exponential {
            extinction: f64::NAN,
        },
        DepthCue::Exponential {
            extinction: f64::INFINITY,
        },
        DepthCue::Taylor {
            extinction: 0.1,
            order: 9,
        },
        DepthCue::Linear {
            average: f64::NAN,
            slope: 0.0,
        },
    ] {
        assert_eq!(
            p.render(&frame(view, dims, cue)).unwrap_err(),
            Error::InvalidCue
        );
    }
    let mut f = frame(view, dims, DepthCue::None);
    f.light = Some(Light {
        direction: [0.0; 3],
        ambient: 1.0,
        diffuse: 1.0,
    });
    assert_eq!(p.render(&f).unwrap_err(), Error::InvalidCue);
    let req = PlanRequest {
        max_extinction: -1.0,
        ..PlanRequest::default()
    };
    assert_eq!(Plan::new(dims, &req).unwrap_err(), Error::InvalidCue);
}

/// The closed-form image of blobs shaded by `ambient q + diffuse L.grad q` with extinction R:
/// along the ray, `L.grad g = -(L.(b - mu) + t L.V) g / s^2`, and `integral t g e^{-Rt} dt =
/// (t_c - R s^2) integral g e^{-Rt} dt`, `t_c = V.(mu - b)`.
fn shaded_closed_form(blobs: &[Blob], cam: &Camera, r: f64, light: &Light) -> Vec<f64> {
    let plain = |bl: &Blob| closed_form_image(std::slice::from_ref(bl), cam, r);
    let l = {
        let d = light.direction;
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        [d[0] / n, d[1] / n, d[2] / n]
    };
    let lv: f64 = (0..3).map(|k| l[k] * cam.dir[k]).sum();
    let (w, h) = (cam.size.width, cam.size.height);
    let mut out = vec![0.0; w * h];
    for bl in blobs {
        let i0 = plain(bl);
        for rr in 0..h {
            for c in 0..w {
                let b = cam.pixel(rr, c);
                let tc: f64 = (0..3).map(|k| cam.dir[k] * (bl.centre[k] - b[k])).sum();
                let lb: f64 = (0..3).map(|k| l[k] * (b[k] - bl.centre[k])).sum();
                let s2 = bl.sigma * bl.sigma;
                let v = i0[rr * w + c];
                out[rr * w + c] +=
                    light.ambient * v - light.diffuse / s2 * (lb + lv * (tc - r * s2)) * v;
            }
        }
    }
    out
}

#[test]
fn shading_matches_closed_form() {
    let dims = [30, 28, 32];
    let blobs = random_blobs(dims, 6, 14);
    let volume = sample_blobs(dims, &blobs);
    let light = Light {
        direction: [0.4, 0.8, -0.3],
        ambient: 0.4,
        diffuse: 0.9,
    };
    for (rn, cue) in [
        (0.0, DepthCue::None),
        (
            2.0,
            DepthCue::Exponential {
                extinction: 2.0 / 32.0,
            },
        ),
    ] {
        let r = rn / 32.0;
        let p = prepared(
            &volume,
            dims,
            PlanRequest {
                max_extinction: r,
                ..PlanRequest::tolerance(1e-5)
            },
            Background::Value(0.0),
        );
        for view in views() {
            let mut f = frame(view, dims, cue);
            f.light = Some(light);
            let cam = Camera::new(&f.view, f.size, dims).unwrap();
            let want = shaded_closed_form(&blobs, &cam, r, &light);
            let (img, _) = p.render(&f).unwrap();
            let err = rel_l2(&img, &want);
            assert!(err <= 3e-5, "{cue:?} view {:?}: {err:.3e}", view.direction);
        }
    }
}

#[test]
fn shaded_jets_match_shaded_exponential_at_high_order() {
    // Shading folds into the jets through the derivative of the depth weight; at order 8 and
    // R.N = 1 the Taylor cue must agree with the exponential one.
    let dims = [24, 24, 24];
    let volume = sample_blobs(dims, &random_blobs(dims, 4, 40));
    let r = 1.0 / 24.0;
    let p = prepared(
        &volume,
        dims,
        PlanRequest {
            max_extinction: r,
            ..PlanRequest::tolerance(1e-6)
        },
        Background::Value(0.0),
    );
    let light = Some(Light {
        direction: [1.0, -0.5, 0.2],
        ambient: 0.3,
        diffuse: 1.0,
    });
    for view in views() {
        let mut fe = frame(view, dims, DepthCue::Exponential { extinction: r });
        fe.light = light;
        let mut ft = frame(
            view,
            dims,
            DepthCue::Taylor {
                extinction: r,
                order: 8,
            },
        );
        ft.light = light;
        let (a, _) = p.render(&fe).unwrap();
        let (b, _) = p.render(&ft).unwrap();
        let a64: Vec<f64> = a.iter().map(|&v| v as f64).collect();
        let d = rel_l2(&b, &a64);
        assert!(d < 5e-6, "view {:?}: {d:.3e}", view.direction);
    }
}

#[test]
fn paper_route_converges_but_needs_wide_filters() {
    // H' = B * H: the paper's widened filter. It is a baseline: measured, not the default.
    let dims = [24, 24, 24];
    let volume = sample_blobs(dims, &random_blobs(dims, 4, 9));
    let r = 2.0 / 24.0;
    let p = prepared(
        &volume,
        dims,
        PlanRequest::tolerance(1e-4),
        Background::Value(0.0),
    );
    let view = View::along([0.3, 0.5, 0.81]);
    let cam = Camera::new(&view, covering_size(&view, dims), dims).unwrap();
    let exact = exact_image_weighted(&volume, dims, &cam, 0.0, |t| (-r * t).exp());
    let mut errs = Vec::new();
    for width in [8, 12, 16] {
        let (img, rep) = p
            .render(&frame(
                view,
                dims,
                DepthCue::ExponentialConvolved {
                    extinction: r,
                    width,
                },
            ))
            .unwrap();
        assert_eq!(rep.kernel_width, width);
        errs.push(rel_l2(&img, &exact));
    }
    eprintln!("paper route errors at w = 8, 12, 16: {errs:?}");
    assert!(errs[2] < errs[0], "{errs:?}");
    let (img, _) = p
        .render(&frame(view, dims, DepthCue::Exponential { extinction: r }))
        .unwrap();
    let ours = rel_l2(&img, &exact);
    assert!(
        ours < errs[2],
        "complex shift {ours:.3e} vs paper route {:.3e}",
        errs[2]
    );
}
