//! Colour composition: the paper's red sphere behind a blue plane seen from both sides, RGB
//! scenes from a transfer function (one spectrum per distinct channel), and the paper's
//! normalisation.

mod common;

use common::*;
use fvr_core::colour::{interleave, ControlPoint, TransferFunction};
use fvr_core::scene::SpherePlane;
use fvr_core::{
    prepare, render_channels, Background, Camera, DepthCue, Frame, ImageSize, Plan, PlanRequest,
    Spectrum, View,
};
use num_complex::Complex32;

struct Scene {
    plan: Plan,
    spectra: Vec<(Vec<Complex32>, fvr_core::SpectrumMeta)>,
}

impl Scene {
    fn new(volumes: &[Vec<f32>], dims: [usize; 3], request: PlanRequest) -> Scene {
        let plan = Plan::new(dims, &request).unwrap();
        let spectra = volumes
            .iter()
            .map(|v| {
                let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
                let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
                let meta = prepare(&plan, v, Background::Value(0.0), &mut spec, &mut scratch)
                    .unwrap()
                    .meta();
                (spec, meta)
            })
            .collect();
        Scene { plan, spectra }
    }

    /// One image per spectrum.
    fn render(&self, frame: &Frame) -> Vec<Vec<f32>> {
        let spectra: Vec<Spectrum> = self
            .spectra
            .iter()
            .map(|(s, meta)| Spectrum::from_meta(&self.plan, s, *meta).unwrap())
            .collect();
        let refs: Vec<&Spectrum> = spectra.iter().collect();
        let n = frame.size.width * frame.size.height;
        let mut images = vec![vec![0.0f32; n]; spectra.len()];
        let mut views: Vec<&mut [f32]> = images.iter_mut().map(|i| i.as_mut_slice()).collect();
        let mem = self.plan.memory_for_view(&frame.view, frame.size).unwrap();
        let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
        render_channels(&refs, frame, &mut views, &mut ws).unwrap();
        images
    }
}

fn sphere_plane(n: usize) -> (SpherePlane, Vec<Vec<f32>>) {
    let scene = SpherePlane::new(n);
    let vols = [0, 2]
        .iter()
        .map(|&c| {
            let mut v = vec![0.0f32; n * n * n];
            scene.sample(n, c, &mut v).unwrap();
            v
        })
        .collect();
    (scene, vols)
}

/// Pixels well inside both the sphere's disc and the plane's rectangle as seen along +-z.
fn overlap(scene: &SpherePlane, cam: &Camera) -> Vec<usize> {
    let (w, h) = (cam.size.width, cam.size.height);
    (0..w * h)
        .filter(|&i| {
            let b = cam.pixel(i / w, i % w);
            let dx = b[0] - scene.sphere_centre[0];
            let dy = b[1] - scene.sphere_centre[1];
            let in_disc = (dx * dx + dy * dy).sqrt() < scene.sphere_radius - 2.0;
            let in_rect = (b[0] - scene.plane_centre[0]).abs() < scene.plane_half[0] - 2.0
                && (b[1] - scene.plane_centre[1]).abs() < scene.plane_half[1] - 2.0;
            in_disc && in_rect
        })
        .collect()
}

#[test]
fn occlusion_flips_with_the_view() {
    let n = 48;
    let (geometry, vols) = sphere_plane(n);
    let r = 6.0 / n as f64;
    let scene = Scene::new(
        &vols,
        [n; 3],
        PlanRequest {
            max_extinction: r,
            ..PlanRequest::tolerance(1e-3)
        },
    );
    let size = ImageSize {
        width: 64,
        height: 64,
    };
    let mut ratios = Vec::new();
    for z in [1.0, -1.0] {
        let view = View {
            direction: [0.0, 0.0, z],
            up: [0.0, 1.0, 0.0],
        };
        let frame = Frame {
            view,
            size,
            cue: DepthCue::Exponential { extinction: r },
            light: None,
        };
        let images = scene.render(&frame);
        let cam = Camera::new(&view, size, [n; 3]).unwrap();
        let region = overlap(&geometry, &cam);
        assert!(region.len() > 50, "overlap of {} pixels", region.len());
        let red: f64 = region.iter().map(|&i| images[0][i] as f64).sum();
        let blue: f64 = region.iter().map(|&i| images[1][i] as f64).sum();
        ratios.push(blue / red);
    }
    // Along +z the plane is in front: blue dominates the overlap. Along -z, red does.
    assert!(ratios[0] > 1.5, "blue/red along +z: {:.3}", ratios[0]);
    assert!(ratios[1] < 1.0 / 1.5, "blue/red along -z: {:.3}", ratios[1]);
}

#[test]
fn without_extinction_the_two_sides_are_mirror_images() {
    let n = 40;
    let (_, vols) = sphere_plane(n);
    let scene = Scene::new(&vols, [n; 3], PlanRequest::tolerance(1e-4));
    let size = ImageSize {
        width: 58,
        height: 58,
    };
    let render = |z: f64| {
        scene.render(&Frame {
            view: View {
                direction: [0.0, 0.0, z],
                up: [0.0, 1.0, 0.0],
            },
            size,
            cue: DepthCue::Exponential { extinction: 0.0 },
            light: None,
        })
    };
    let (front, back) = (render(1.0), render(-1.0));
    for c in 0..2 {
        // right(-V) = -right(V), up(-V) = up(V): columns reverse.
        let mirrored: Vec<f64> = (0..58 * 58)
            .map(|i| front[c][(i / 58) * 58 + (57 - i % 58)] as f64)
            .collect();
        let d = rel_l2(&back[c], &mirrored);
        assert!(d < 1e-4, "channel {c}: {d:.3e}");
    }
}

#[test]
fn transfer_function_scene_matches_exact_per_channel() {
    // Blobs classified by a transfer function with distinct R and B and G equal to R.
    let dims = [24, 22, 26];
    let volume = sample_blobs(dims, &random_blobs(dims, 5, 33));
    let tf = TransferFunction::new(&[
        ControlPoint {
            value: 0.0,
            colour: [0.0, 0.0, 0.0],
            opacity: 0.0,
        },
        ControlPoint {
            value: 0.5,
            colour: [1.0, 1.0, 0.2],
            opacity: 0.6,
        },
        ControlPoint {
            value: 1.5,
            colour: [0.2, 0.2, 1.0],
            opacity: 1.0,
        },
    ])
    .unwrap();
    let ch = tf.channels();
    assert_eq!(ch.spectra, 2, "R and G share, B separate");
    let emissions: Vec<Vec<f32>> = (0..ch.spectra)
        .map(|i| {
            let mut out = vec![0.0f32; volume.len()];
            tf.classify(&volume, ch.source[i], &mut out).unwrap();
            out
        })
        .collect();
    let r = 2.0 / 26.0;
    let scene = Scene::new(
        &emissions,
        dims,
        PlanRequest {
            max_extinction: r,
            ..PlanRequest::tolerance(1e-4)
        },
    );
    let view = View::along([0.4, -0.3, 0.87]);
    let size = covering_size(&view, dims);
    let images = scene.render(&Frame {
        view,
        size,
        cue: DepthCue::Exponential { extinction: r },
        light: None,
    });
    let refs: Vec<&[f32]> = images.iter().map(|v| v.as_slice()).collect();
    let mut rgb = vec![0.0f32; 3 * size.width * size.height];
    interleave(&ch, &refs, &mut rgb).unwrap();
    let cam = Camera::new(&view, size, dims).unwrap();
    for c in 0..3 {
        let mut emission = vec![0.0f32; volume.len()];
        tf.classify(&volume, c, &mut emission).unwrap();
        let exact = exact_image_weighted(&emission, dims, &cam, 0.0, |t| (-r * t).exp());
        let got: Vec<f32> = (0..size.width * size.height)
            .map(|p| rgb[3 * p + c])
            .collect();
        let err = rel_l2(&got, &exact);
        assert!(err <= 1e-4, "channel {c}: {err:.3e}");
    }
}

#[test]
fn paper_normalisation_matches_compositing_from_the_entry_point() {
    // p / (1 - beta_final) with p composited from where each ray enters the box: a uniform
    // volume of emission q renders as q / R everywhere the ray crosses the box.
    let n = 16;
    let volume = vec![0.7f32; n * n * n];
    let r = 0.2;
    let plan = Plan::new(
        [n; 3],
        &PlanRequest {
            max_extinction: r,
            ..PlanRequest::tolerance(1e-5)
        },
    )
    .unwrap();
    let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
    let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
    let spectrum = prepare(
        &plan,
        &volume,
        Background::BorderMedian,
        &mut spec,
        &mut scratch,
    )
    .unwrap();
    let view = View::along([0.3, 0.2, 0.93]);
    let size = ImageSize {
        width: 20,
        height: 20,
    };
    let frame = Frame {
        view,
        size,
        cue: DepthCue::Exponential { extinction: r },
        light: None,
    };
    let mut img = vec![0.0f32; 400];
    let mem = plan.memory_for_view(&view, size).unwrap();
    let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
    let rep = fvr_core::render(&spectrum, &frame, &mut img, &mut ws).unwrap();
    fvr_core::cue::paper_normalise(&rep.camera, [n; 3], r, &mut img).unwrap();
    for (i, v) in img.iter().enumerate() {
        let b = rep.camera.pixel(i / 20, i % 20);
        if let Some((t0, t1)) = fvr_core::camera::box_chord(b, rep.camera.dir, [n; 3]) {
            if t1 - t0 > 1e-3 {
                assert!((v - 0.7 / 0.2).abs() < 1e-3, "pixel {i}: {v}");
            }
        }
    }
    assert!(fvr_core::cue::paper_normalise(&rep.camera, [n; 3], 0.0, &mut img).is_err());
}

/// The sphere-plane scene at R N = 6 along +-z, each channel against the exact model at
/// tolerance 1e-3: with the plan's worst-case widths the blue plane seen along -z missed by
/// 3.8x (3.8e-3; its view's own estimate said 4.4e-3), so a view whose estimate misses is
/// widened until it meets it (`Plan::exponential_view`). Both backends.
#[test]
fn sphere_plane_exponential_views_meet_the_tolerance() {
    let n = 48;
    let dims = [n, n, n];
    let r = 6.0 / n as f64;
    let eps = 1e-3;
    let (_, vols) = sphere_plane(n);
    let request = PlanRequest {
        max_extinction: r,
        ..PlanRequest::tolerance(eps)
    };
    let plan = Plan::new(dims, &request).unwrap();
    for (c, vol) in vols.iter().enumerate() {
        let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
        let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
        let meta = prepare(&plan, vol, Background::Value(0.0), &mut spec, &mut scratch)
            .unwrap()
            .meta();
        let spectrum = Spectrum::from_meta(&plan, &spec, meta).unwrap();
        let simd = fvr_simd::prepare(&plan, vol, Background::Value(0.0), 2).unwrap();
        let mut renderer = fvr_simd::Renderer::new(&simd, 2).unwrap();
        for z in [1.0, -1.0] {
            let view = View::along([0.0, 0.0, z]);
            let size = covering_size(&view, dims);
            let frame = Frame {
                view,
                size,
                cue: DepthCue::Exponential { extinction: r },
                light: None,
            };
            let cam = Camera::new(&view, size, dims).unwrap();
            let exact = exact_image_weighted(vol, dims, &cam, 0.0, |t| (-r * t).exp());
            let mem = plan.memory_for_view(&frame.view, frame.size).unwrap();
            let mut ws = vec![Complex32::new(0.0, 0.0); mem.workspace];
            let mut core = vec![0.0f32; size.width * size.height];
            let rep = fvr_core::render(&spectrum, &frame, &mut core, &mut ws).unwrap();
            let mut fast = vec![0.0f32; size.width * size.height];
            let fast_rep = renderer.render_frame(&frame, &mut fast).unwrap();
            for (name, img, rep) in [("core", &core, rep), ("simd", &fast, fast_rep)] {
                let err = rel_l2(img, &exact);
                let ctx = format!("{name} channel {c} view z {z}");
                assert!(err <= eps, "{ctx}: {err:.2e} (w {})", rep.kernel_width);
                assert!(rep.estimate <= eps, "{ctx}: estimate {:.2e}", rep.estimate);
                assert!(
                    rep.estimate >= err,
                    "{ctx}: estimate {:.2e} < {err:.2e}",
                    rep.estimate
                );
            }
        }
    }
}
