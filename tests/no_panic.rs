//! Hostile arguments to every public entry point of fvr-core: each call returns an error or a
//! valid result (a finite image, a finite estimate), and never panics. fvr-simd's renderer
//! gets the same frames, one at a time and as batches, and must reach fvr-core's outcome.
//!
//! Property tests (proptest, with shrinking) over random dims (0, small, huge enough that their
//! product overflows), tolerances and sigmas (0, negative, NaN, inf, tiny), views (zero,
//! non-finite, up parallel to the view), depth cues (negative, NaN, 1e30 extinction, Taylor
//! orders and filter widths out of range), lights, transfer functions and buffers of the wrong
//! size (empty, one short, larger). Case counts are kept small so the file runs in seconds: the
//! planner's searches dominate, so plans for the render tests are built once.

use fvr_core::colour::{ControlPoint, TransferFunction, MAX_POINTS};
use fvr_core::cue::paper_normalise;
use fvr_core::error::Buffer;
use fvr_core::plan::{CueWidths, Weights};
use fvr_core::raycast::{Integration, Interpolation, Opacity, RayCast};
use fvr_core::{
    prepare, render, render_channels, Background, Camera, DepthCue, Error, Frame, ImageSize,
    KernelChoice, KernelFamily, KernelShape, Light, Plan, PlanRequest, Spectrum, View,
};
use num_complex::Complex32;
use proptest::prelude::*;
use std::sync::OnceLock;

// ---------------------------------------------------------------------------------------------
// Strategies

/// f64 values that break naive arithmetic, and ordinary ones in `lo..hi`.
fn nasty_f64(lo: f64, hi: f64) -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        3 => lo..hi,
        1 => prop::sample::select(vec![
            0.0,
            -0.0,
            -1.0,
            1.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            5e-324,
            1e-300,
            1e-12,
            1e30,
            1e300,
            f64::MAX,
            -f64::MAX,
        ]),
    ]
}

fn nasty_f32(lo: f32, hi: f32) -> impl Strategy<Value = f32> + Clone {
    prop_oneof![
        4 => lo..hi,
        1 => prop::sample::select(vec![
            0.0f32,
            -0.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MIN_POSITIVE,
            1e-45,
            1e30,
            3e38,
            f32::MAX,
            -f32::MAX,
        ]),
    ]
}

/// A volume side: mostly small, sometimes 0 or so large that the product overflows.
fn side() -> impl Strategy<Value = usize> {
    prop_oneof![
        6 => 1usize..24,
        1 => Just(0usize),
        1 => prop::sample::select(vec![
            2048usize,
            4096,
            1 << 20,
            1 << 32,
            usize::MAX / 3,
            usize::MAX / 2 + 1,
            usize::MAX,
        ]),
    ]
}

fn vec3(lo: f64, hi: f64) -> impl Strategy<Value = [f64; 3]> {
    [nasty_f64(lo, hi), nasty_f64(lo, hi), nasty_f64(lo, hi)]
}

/// Views: random, axis-aligned, zero, non-finite, and up parallel to the view.
fn view() -> impl Strategy<Value = View> {
    prop_oneof![
        4 => (vec3(-1.0, 1.0), vec3(-1.0, 1.0)).prop_map(|(direction, up)| View { direction, up }),
        2 => vec3(-1.0, 1.0).prop_map(View::along),
        1 => prop::sample::select(vec![
            [1.0, 0.0, 0.0],
            [0.0, 0.0, -1.0],
            [1e-7, 0.0, 1.0],
            [0.0, 1.0, 0.0],
            [0.0; 3],
        ])
        .prop_map(View::along),
        1 => (vec3(-1.0, 1.0), -3.0f64..3.0).prop_map(|(d, s)| View {
            direction: d,
            up: [d[0] * s, d[1] * s, d[2] * s],
        }),
    ]
}

fn image_size() -> impl Strategy<Value = ImageSize> {
    let s = prop_oneof![8 => 1usize..40, 1 => Just(0usize), 1 => Just(1usize << 20)];
    (s.clone(), s).prop_map(|(width, height)| ImageSize { width, height })
}

fn family() -> impl Strategy<Value = KernelFamily> {
    prop::sample::select(vec![
        KernelFamily::Nearest,
        KernelFamily::Trilinear,
        KernelFamily::ExpSemicircle,
        KernelFamily::Prolate,
    ])
}

fn kernel_choice() -> impl Strategy<Value = KernelChoice> {
    prop_oneof![
        2 => Just(KernelChoice::Auto),
        2 => family().prop_map(KernelChoice::Family),
        2 => (family(), 0usize..20, nasty_f64(0.0, 40.0)).prop_map(|(family, width, beta)| {
            KernelChoice::Fixed(KernelShape { family, width, beta })
        }),
        1 => (0usize..20).prop_map(KernelChoice::Width),
    ]
}

fn cue() -> impl Strategy<Value = DepthCue> {
    let r = nasty_f64(0.0, 0.3);
    prop_oneof![
        2 => Just(DepthCue::None),
        1 => (nasty_f64(-2.0, 2.0), nasty_f64(-0.1, 0.1))
            .prop_map(|(average, slope)| DepthCue::Linear { average, slope }),
        2 => r.clone().prop_map(|extinction| DepthCue::Exponential { extinction }),
        1 => (r.clone(), 0usize..20)
            .prop_map(|(extinction, width)| DepthCue::ExponentialConvolved { extinction, width }),
        1 => (r, 0usize..12).prop_map(|(extinction, order)| DepthCue::Taylor { extinction, order }),
    ]
}

fn light() -> impl Strategy<Value = Option<Light>> {
    prop_oneof![
        2 => Just(None),
        1 => (vec3(-1.0, 1.0), nasty_f64(0.0, 1.0), nasty_f64(0.0, 1.0)).prop_map(
            |(direction, ambient, diffuse)| Some(Light { direction, ambient, diffuse })
        ),
    ]
}

/// A buffer length around `needed`: empty, one short, exact, or longer.
fn length(needed: usize, pick: u8) -> usize {
    match pick % 6 {
        0 => 0,
        1 => needed.saturating_sub(1),
        2 => needed / 2,
        5 => needed + 7,
        _ => needed,
    }
}

fn check_image(image: &[f32], size: ImageSize) {
    let n = size.width * size.height;
    if let Some(i) = image[..n].iter().position(|v| !v.is_finite()) {
        panic!(
            "Ok but pixel {i} of {}x{} is {}",
            size.width, size.height, image[i]
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Plan::new

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn plan_new_errs_or_plans(
        dims in [side(), side(), side()],
        tolerance in nasty_f64(1e-5, 0.3),
        sigma in prop_oneof![3 => 1.25f64..4.0, 1 => nasty_f64(0.5, 5.0)],
        kernel in kernel_choice(),
        best_effort in any::<bool>(),
        max_extinction in prop_oneof![3 => Just(0.0), 1 => nasty_f64(0.0, 0.5)],
        lsq in any::<bool>(),
    ) {
        let request = PlanRequest {
            tolerance,
            sigma,
            kernel,
            best_effort,
            max_extinction,
            weights: if lsq { Weights::LeastSquares } else { Weights::Kernel },
            ..PlanRequest::default()
        };
        match Plan::new(dims, &request) {
            Err(_) => {}
            Ok(plan) => {
                let e = plan.estimate();
                for x in [e.kernel, e.roundoff, e.cue_kernel, e.cue_roundoff, e.total()] {
                    prop_assert!(x.is_finite() && x >= 0.0, "estimate {e:?}");
                }
                if !best_effort {
                    prop_assert!(e.total() <= tolerance, "estimate {e:?} above {tolerance}");
                }
                for d in 0..3 {
                    let (n, m) = (plan.dims()[d], plan.grid()[d]);
                    prop_assert!(m.is_power_of_two() && m >= n, "grid {:?}", plan.grid());
                }
                prop_assert!(plan.spectrum_len() > 0 && plan.prepare_scratch_len() > 0);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// prepare, render, render_channels

/// Plans built once for the render tests: odd, non-cubic, one-voxel, classic, best effort,
/// cued, kernel weights.
fn plans() -> &'static [Plan] {
    static PLANS: OnceLock<Vec<Plan>> = OnceLock::new();
    PLANS.get_or_init(|| {
        let mut out = Vec::new();
        let mut add = |dims: [usize; 3], req: PlanRequest| out.push(Plan::new(dims, &req).unwrap());
        add([5, 4, 3], PlanRequest::tolerance(1e-3));
        add([1, 1, 1], PlanRequest::tolerance(1e-4));
        add(
            [8, 8, 8],
            PlanRequest {
                max_extinction: 0.2,
                ..PlanRequest::tolerance(1e-3)
            },
        );
        add(
            [7, 9, 6],
            PlanRequest {
                best_effort: true,
                ..PlanRequest::tolerance(1e-7)
            },
        );
        add(
            [6, 6, 6],
            PlanRequest {
                sigma: 1.0,
                kernel: KernelChoice::Family(KernelFamily::Trilinear),
                best_effort: true,
                ..PlanRequest::tolerance(1e-2)
            },
        );
        add(
            [6, 5, 7],
            PlanRequest {
                weights: Weights::Kernel,
                best_effort: true,
                max_extinction: 0.1,
                ..PlanRequest::tolerance(1e-3)
            },
        );
        // Exponential widths fitted to the data: on a cued plan, and on a plain one at a
        // tolerance only best effort reaches.
        add(
            [8, 7, 9],
            PlanRequest {
                max_extinction: 0.2,
                cue_widths: CueWidths::Fitted,
                ..PlanRequest::tolerance(1e-4)
            },
        );
        add(
            [9, 6, 7],
            PlanRequest {
                best_effort: true,
                cue_widths: CueWidths::Fitted,
                ..PlanRequest::tolerance(1e-7)
            },
        );
        // A kernel fitted to one volume's energy profile (a blob in the middle): the random
        // volumes rendered with it are mostly not that volume, so their plain views are judged.
        let dims = [10, 9, 8];
        let blob: Vec<f32> = (0..dims[0] * dims[1] * dims[2])
            .map(|i| {
                let (x, y, z) = (i % 10, (i / 10) % 9, i / 90);
                let r2 = [(x, 4.5), (y, 4.0), (z, 3.5)]
                    .iter()
                    .map(|&(c, m)| (c as f32 - m).powi(2))
                    .sum::<f32>();
                (-r2 / 4.0).exp()
            })
            .collect();
        add(
            dims,
            PlanRequest {
                profile: fvr_core::prepare::energy_profile(&blob, dims, 0.0).unwrap(),
                ..PlanRequest::tolerance(1e-4)
            },
        );
        out
    })
}

#[derive(Debug, Clone)]
struct VolumeCase {
    plan: usize,
    values: Vec<f32>,
    background: Background,
    lengths: [u8; 3],
}

fn volume_case() -> impl Strategy<Value = VolumeCase> {
    let n = plans().len();
    (0..n, any::<u64>(), 0u8..4)
        .prop_flat_map(|(plan, _, scale)| {
            let dims = plans()[plan].dims();
            let count = dims[0] * dims[1] * dims[2];
            // Mostly ordinary values; sometimes huge ones that overflow the FFT, or NaN.
            let values = match scale {
                0 => prop::collection::vec(nasty_f32(-1e30, 1e30), count).boxed(),
                1 => prop::collection::vec(-f32::MAX..f32::MAX, count).boxed(),
                _ => prop::collection::vec(-2.0f32..2.0, count).boxed(),
            };
            let background = prop_oneof![
                2 => Just(Background::BorderMedian),
                1 => nasty_f32(-10.0, 10.0).prop_map(Background::Value),
            ];
            (
                Just(plan),
                values,
                background,
                [any::<u8>(), any::<u8>(), any::<u8>()],
            )
        })
        .prop_map(|(plan, values, background, lengths)| VolumeCase {
            plan,
            values,
            background,
            lengths,
        })
}

#[derive(Debug, Clone)]
struct FrameCase {
    frame: Frame,
    image_len: u8,
    workspace_len: u8,
}

fn frame_case() -> impl Strategy<Value = FrameCase> {
    (
        view(),
        image_size(),
        cue(),
        light(),
        any::<u8>(),
        any::<u8>(),
    )
        .prop_map(
            |(view, size, cue, light, image_len, workspace_len)| FrameCase {
                frame: Frame {
                    view,
                    size,
                    cue,
                    light,
                },
                image_len,
                workspace_len,
            },
        )
}

/// Renders `f` with buffers sized as the case says; checks the invariants of an Ok.
fn render_case(spectrum: &Spectrum, f: &FrameCase) -> Result<(), TestCaseError> {
    let plan = spectrum.plan();
    let size = f.frame.size;
    let pixels = size.width.saturating_mul(size.height).min(1 << 22);
    let ws_needed = plan
        .memory_for_view(&f.frame.view, size)
        .map(|m| m.workspace)
        .unwrap_or(64)
        .min(1 << 22);
    let mut image = vec![0.0f32; length(pixels, f.image_len)];
    let mut ws = vec![Complex32::new(0.0, 0.0); length(ws_needed, f.workspace_len)];
    let core = render(spectrum, &f.frame, &mut image, &mut ws);
    // fvr-simd on the same frame and image buffer (it keeps its own workspaces): an error or
    // a finite image, and the same outcome as fvr-core's unless fvr-core's workspace was short.
    let threads = 1 + (f.workspace_len % 2) as usize;
    let mut simd_image = vec![0.0f32; image.len()];
    let simd = fvr_simd::Renderer::new(spectrum, threads)
        .and_then(|mut r| r.render_frame(&f.frame, &mut simd_image));
    match (&core, &simd) {
        (_, Ok(_)) => check_image(&simd_image, size),
        (
            Err(Error::BufferSize {
                buffer: Buffer::Workspace,
                ..
            }),
            Err(_),
        ) => {}
        (Ok(_), Err(e)) => prop_assert!(false, "fvr-core rendered, fvr-simd refused: {e:?}"),
        (Err(_), Err(_)) => {}
    }
    if let (Err(e), Ok(_)) = (&core, &simd) {
        prop_assert!(
            matches!(
                e,
                Error::BufferSize {
                    buffer: Buffer::Workspace,
                    ..
                }
            ),
            "fvr-simd rendered, fvr-core refused: {e:?}"
        );
    }
    match core {
        Err(_) => {}
        Ok(report) => {
            check_image(&image, size);
            prop_assert!(
                report.estimate.is_finite() && report.estimate >= 0.0,
                "estimate {}",
                report.estimate
            );
            prop_assert!(report.kernel_width >= 1);
            let cam = report.camera;
            prop_assert!(cam.lu >= size.width && cam.lv >= size.height);
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn prepare_and_render_err_or_finite(
        vol in volume_case(),
        frames in prop::collection::vec(frame_case(), 1..6),
    ) {
        let plan = &plans()[vol.plan];
        let slen = length(plan.spectrum_len(), vol.lengths[0]);
        let sclen = length(plan.prepare_scratch_len(), vol.lengths[1]);
        let vlen = length(vol.values.len(), vol.lengths[2]).min(vol.values.len());
        let mut spec = vec![Complex32::new(0.0, 0.0); slen];
        let mut scratch = vec![Complex32::new(0.0, 0.0); sclen];
        let core = prepare(plan, &vol.values[..vlen], vol.background, &mut spec, &mut scratch);
        // fvr-simd's prepare (it owns its storage): the same outcome, unless fvr-core's
        // buffers were short; a finite spectrum when Ok.
        let threads = 1 + (vol.lengths[0] % 3) as usize;
        let simd = fvr_simd::prepare(plan, &vol.values[..vlen], vol.background, threads);
        let short = |e: &Error| matches!(
            e,
            Error::BufferSize { buffer: Buffer::Spectrum | Buffer::PrepareScratch, .. }
        );
        match (&core, &simd) {
            (Ok(_), Err(e)) => prop_assert!(false, "fvr-core prepared, fvr-simd refused: {e:?}"),
            (Err(e), Ok(_)) => prop_assert!(short(e), "fvr-simd prepared, fvr-core refused: {e:?}"),
            _ => {}
        }
        if let Ok(s) = &simd {
            prop_assert!(s.background().is_finite());
            prop_assert!(s.data().iter().all(|z| z.re.is_finite() && z.im.is_finite()));
        }
        // Into reused storage: an overflow leaves nothing a renderer would take.
        let mut buf = fvr_simd::SpectrumBuf::new(plan);
        if let Err(e) = fvr_simd::prepare_into(plan, &vol.values[..vlen], vol.background, threads, &mut buf) {
            prop_assert!(buf.data().iter().all(|z| z.re.is_finite() && z.im.is_finite()));
            if e == Error::SpectrumOverflow {
                prop_assert!(buf.spectrum().is_err());
            }
        }
        // With its envelope: both backends' views then leave out what their band allows.
        let spectrum = match core {
            Err(_) => return Ok(()),
            Ok(s) => s.with_recorded_envelope(),
        };
        prop_assert!(spectrum.background().is_finite());
        prop_assert!(
            spectrum.data().iter().all(|z| z.re.is_finite() && z.im.is_finite()),
            "prepare returned Ok with a non-finite spectrum"
        );
        for f in &frames {
            render_case(&spectrum, f)?;
        }
        // The frames as one fvr-simd batch, each image sized as its case says: an error, or
        // every image finite and what the frame renders alone.
        let pixels = |f: &FrameCase| {
            let n = f.frame.size.width.saturating_mul(f.frame.size.height).min(1 << 22);
            length(n, f.image_len)
        };
        let mut imgs: Vec<Vec<f32>> = frames.iter().map(|f| vec![0.0f32; pixels(f)]).collect();
        let mut refs: Vec<&mut [f32]> = imgs.iter_mut().map(|i| &mut i[..]).collect();
        let batch: Vec<Frame> = frames.iter().map(|f| f.frame).collect();
        let mut r = fvr_simd::Renderer::new(&spectrum, 2).unwrap();
        if let Ok(reports) = r.render_batch(&batch, &mut refs) {
            prop_assert_eq!(reports.len(), batch.len());
            for (f, img) in batch.iter().zip(&imgs) {
                check_image(img, f.size);
                let mut alone = vec![0.0f32; img.len()];
                r.render_frame(f, &mut alone).unwrap();
                prop_assert!(alone == *img, "batch image differs from the frame alone");
            }
        }
    }

    #[test]
    fn render_channels_err_or_finite(
        channels in 0usize..4,
        images in 0usize..4,
        other_plan in any::<bool>(),
        f in frame_case(),
    ) {
        let plan = &plans()[0];
        let odd = &plans()[2];
        let mut specs: Vec<Vec<Complex32>> = Vec::new();
        let mut bgs = Vec::new();
        for c in 0..channels {
            let p = if other_plan && c == 1 { odd } else { plan };
            let dims = p.dims();
            let vol: Vec<f32> = (0..dims[0] * dims[1] * dims[2])
                .map(|i| ((i * (c + 3)) % 7) as f32 - 2.0)
                .collect();
            let mut spec = vec![Complex32::new(0.0, 0.0); p.spectrum_len()];
            let mut scratch = vec![Complex32::new(0.0, 0.0); p.prepare_scratch_len()];
            let s = prepare(p, &vol, Background::BorderMedian, &mut spec, &mut scratch).unwrap();
            bgs.push(s.background());
            specs.push(spec);
        }
        let spectra: Vec<Spectrum> = (0..channels)
            .map(|c| {
                let p = if other_plan && c == 1 { odd } else { plan };
                Spectrum::from_parts(p, &specs[c], bgs[c]).unwrap()
            })
            .collect();
        let refs: Vec<&Spectrum> = spectra.iter().collect();
        let size = f.frame.size;
        let pixels = size.width.saturating_mul(size.height).min(1 << 22);
        let mut bufs: Vec<Vec<f32>> = (0..images).map(|_| vec![0.0; length(pixels, f.image_len)]).collect();
        let mut outs: Vec<&mut [f32]> = bufs.iter_mut().map(|b| b.as_mut_slice()).collect();
        let ws_needed = plan.memory(ImageSize { width: size.width.min(64), height: size.height.min(64) }).workspace;
        let mut ws = vec![Complex32::new(0.0, 0.0); length(ws_needed, f.workspace_len)];
        let core = render_channels(&refs, &f.frame, &mut outs, &mut ws);
        match &core {
            Err(e) => {
                if channels == 0 || channels != images || (other_plan && channels >= 2) {
                    prop_assert_eq!(*e, Error::SpectrumMismatch);
                }
            }
            Ok(_) => {
                prop_assert!(channels > 0 && channels == images && !(other_plan && channels >= 2));
                for b in &bufs {
                    check_image(b, size);
                }
            }
        }
        // fvr-simd over the same channels: the same outcome (its workspaces are its own).
        let mut simd_bufs: Vec<Vec<f32>> = (0..images).map(|_| vec![0.0; length(pixels, f.image_len)]).collect();
        let mut simd_outs: Vec<&mut [f32]> = simd_bufs.iter_mut().map(|b| b.as_mut_slice()).collect();
        let simd = fvr_simd::Renderer::channels(spectra.iter().copied(), 2)
            .and_then(|mut r| r.render_channels(&f.frame, &mut simd_outs));
        match (&core, &simd) {
            (_, Ok(_)) => {
                prop_assert!(
                    core.is_ok() || matches!(core, Err(Error::BufferSize { buffer: Buffer::Workspace, .. })),
                    "fvr-simd rendered, fvr-core refused: {core:?}"
                );
                for b in &simd_bufs {
                    check_image(b, size);
                }
            }
            (Ok(_), Err(e)) => prop_assert!(false, "fvr-core rendered, fvr-simd refused: {e:?}"),
            (Err(_), Err(_)) => {}
        }
    }

    #[test]
    fn spectrum_from_parts_checks_its_parts(short in 0usize..3, bg in nasty_f32(-5.0, 5.0)) {
        let plan = &plans()[0];
        let data = vec![Complex32::new(0.0, 0.0); plan.spectrum_len() + 1 - short.min(1) * 2];
        match Spectrum::from_parts(plan, &data, bg) {
            Ok(s) => prop_assert!(bg.is_finite() && short == 0 && s.data().len() == plan.spectrum_len()),
            Err(e) => prop_assert!(
                (short > 0 && e == Error::SpectrumMismatch) || (!bg.is_finite() && e == Error::InvalidBackground)
            ),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Camera::new

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn camera_is_orthonormal_or_an_error(v in view(), size in image_size(), dims in [side(), side(), side()]) {
        if let Ok(cam) = Camera::new(&v, size, dims) {
            let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            for (a, b, want) in [
                (cam.dir, cam.dir, 1.0),
                (cam.right, cam.right, 1.0),
                (cam.up, cam.up, 1.0),
                (cam.dir, cam.right, 0.0),
                (cam.dir, cam.up, 0.0),
                (cam.right, cam.up, 0.0),
            ] {
                let d = dot(a, b);
                prop_assert!((d - want).abs() < 1e-9, "basis {cam:?}");
            }
            prop_assert!(cam.lu.is_power_of_two() && cam.lv.is_power_of_two());
            prop_assert!(cam.lu >= size.width && cam.lv >= size.height);
            let p = cam.pixel(size.height - 1, size.width - 1);
            prop_assert!(p.iter().all(|x| x.is_finite()));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Transfer functions

fn control_point() -> impl Strategy<Value = ControlPoint> {
    (
        nasty_f32(-2000.0, 2000.0),
        [
            nasty_f32(0.0, 2.0),
            nasty_f32(0.0, 2.0),
            nasty_f32(0.0, 2.0),
        ],
        nasty_f32(0.0, 1.0),
    )
        .prop_map(|(value, colour, opacity)| ControlPoint {
            value,
            colour,
            opacity,
        })
}

/// Text built from the characters of the format (digits, signs, exponents, separators,
/// comments, newlines) and a few words that parse as floats.
fn tf_text() -> impl Strategy<Value = String> {
    let token = prop::sample::select(vec![
        "0", "1", "7", "-", "+", ".", "e", "E", "38", "-45", " ", "\t", ",", "\n", "\r\n", "#",
        "inf", "NaN", "-0", "1e39", "3.4e38", "1e-46", "x", "\u{a0}", "\u{2028}",
    ]);
    prop::collection::vec(token, 0..120).prop_map(|t| t.concat())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn transfer_function_new_and_classify(
        mut points in prop::collection::vec(control_point(), 0..(MAX_POINTS + 4)),
        sort in any::<bool>(),
        volume in prop::collection::vec(nasty_f32(-3000.0, 3000.0), 0..40),
        out_len in any::<u8>(),
        channel in 0usize..5,
    ) {
        if sort {
            points.sort_by(|a, b| a.value.total_cmp(&b.value));
            points.dedup_by(|a, b| a.value == b.value);
        }
        let Ok(tf) = TransferFunction::new(&points) else { return Ok(()) };
        prop_assert!(!points.is_empty() && points.len() <= MAX_POINTS);
        let mut out = vec![0.0f32; length(volume.len(), out_len)];
        match tf.classify(&volume, channel, &mut out) {
            Err(_) => {}
            Ok(()) => {
                prop_assert!(volume.iter().all(|v| v.is_finite()) && out.len() == volume.len());
                prop_assert!(out.iter().all(|v| v.is_finite() && *v >= 0.0), "{out:?}");
            }
        }
        for v in volume.iter().chain(&[f32::NAN, f32::INFINITY, -f32::MAX]) {
            let (c, a) = tf.lookup(*v);
            prop_assert!(a.is_finite() && a >= 0.0 && c.iter().all(|x| x.is_finite() && *x >= 0.0));
        }
        let ch = tf.channels();
        prop_assert!(ch.spectra <= 3);
    }

    #[test]
    fn transfer_function_parse(text in tf_text()) {
        if let Ok(tf) = TransferFunction::parse(&text) {
            let pts = tf.points();
            prop_assert!(!pts.is_empty() && pts.len() <= MAX_POINTS);
            prop_assert!(pts.windows(2).all(|w| w[0].value < w[1].value));
            for c in 0..3 {
                let e = tf.emission(pts[0].value * 0.5 + pts[pts.len() - 1].value * 0.5, c);
                prop_assert!(e.is_finite() && e >= 0.0);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The ray caster

#[derive(Debug, Clone)]
struct RayCase {
    dims: [usize; 3],
    values: Vec<f32>,
    gamma: Option<Vec<f32>>,
    background: f32,
    extinction: f64,
    integration: Integration,
    interpolation: Interpolation,
    normalise: bool,
    lengths: [u8; 4],
    view: View,
    size: ImageSize,
}

fn ray_case() -> impl Strategy<Value = RayCase> {
    let small = prop_oneof![8 => 1usize..6, 1 => Just(0usize), 1 => Just(usize::MAX)];
    [small.clone(), small.clone(), small]
        .prop_flat_map(|dims| {
            let count = dims
                .iter()
                .try_fold(1usize, |a, &d| a.checked_mul(d))
                .unwrap_or(0)
                .min(300);
            let integration = prop_oneof![
                1 => nasty_f64(1e-8, 0.5).prop_map(|tolerance| Integration::Continuous { tolerance }),
                1 => prop_oneof![
                    3 => 0.05f64..2.0,
                    1 => prop::sample::select(vec![0.0, -1.0, f64::NAN, f64::INFINITY, 1e-300, 1e-3]),
                ]
                .prop_map(|step| Integration::Discrete { step }),
            ];
            let interpolation = prop_oneof![
                1 => Just(Interpolation::Trilinear),
                1 => Just(Interpolation::BandLimited),
                1 => (0usize..14).prop_map(|degree| Interpolation::BSpline { degree }),
            ];
            (
                Just(dims),
                prop::collection::vec(nasty_f32(-1e3, 1e3), count),
                prop::option::of(prop::collection::vec(nasty_f32(-0.1, 0.5), count)),
                nasty_f32(-10.0, 10.0),
                nasty_f64(0.0, 0.5),
                integration,
                interpolation,
                any::<bool>(),
                [any::<u8>(), any::<u8>(), any::<u8>(), any::<u8>()],
                view(),
                (1usize..8, 1usize..8).prop_map(|(width, height)| ImageSize { width, height }),
            )
        })
        .prop_map(
            |(dims, values, gamma, background, extinction, integration, interpolation, normalise, lengths, view, size)| {
                RayCase {
                    dims,
                    values,
                    gamma,
                    background,
                    extinction,
                    integration,
                    interpolation,
                    normalise,
                    lengths,
                    view,
                    size,
                }
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn raycast_err_or_finite(c in ray_case()) {
        let vlen = length(c.values.len(), c.lengths[0]).min(c.values.len());
        let opacity = match &c.gamma {
            Some(g) => Opacity::Density { gamma: &g[..length(g.len(), c.lengths[1]).min(g.len())] },
            None => Opacity::Homogeneous { extinction: c.extinction },
        };
        let rc = RayCast {
            volume: &c.values[..vlen],
            dims: c.dims,
            background: c.background,
            opacity,
            integration: c.integration,
            interpolation: c.interpolation,
            normalise: c.normalise,
            // Shading half the time, with the (possibly degenerate) view direction as the light.
            light: c.normalise.then_some(fvr_core::Light {
                direction: c.view.direction,
                ambient: 0.5,
                diffuse: 1.0,
            }),
        };
        let cam_dims = c.dims.map(|d| d.min(64));
        let Ok(cam) = Camera::new(&c.view, c.size, cam_dims) else { return Ok(()) };
        let mut scratch = vec![0.0f64; length(rc.scratch_len(), c.lengths[2])];
        let pixels = c.size.width * c.size.height;
        let mut image = vec![0.0f32; length(pixels, c.lengths[3])];
        let mut trans = vec![0.0f32; pixels];
        match rc.render(&cam, &mut image, Some(&mut trans), &mut scratch) {
            Err(_) => {}
            Ok(report) => {
                check_image(&image, c.size);
                prop_assert!(trans.iter().all(|t| (0.0..=1.0).contains(t)), "{trans:?}");
                prop_assert!(report.rays <= pixels);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// cue::paper_normalise

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn paper_normalise_err_or_finite(
        v in view(),
        size in (1usize..12, 1usize..12).prop_map(|(width, height)| ImageSize { width, height }),
        dims in [side(), side(), side()],
        extinction in nasty_f64(0.0, 2.0),
        mut image in prop::collection::vec(nasty_f32(-100.0, 100.0), 0..150),
    ) {
        let Ok(cam) = Camera::new(&v, size, dims.map(|d| d.clamp(1, 64))) else { return Ok(()) };
        let input_finite = image.iter().all(|x| x.is_finite());
        match paper_normalise(&cam, dims, extinction, &mut image) {
            Err(_) => {}
            Ok(()) => {
                if input_finite {
                    prop_assert!(image.iter().all(|x| x.is_finite()), "{image:?}");
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// No unsafe code

/// fvr-core and fvr-cli forbid unsafe code at the crate root, and no source file of either
/// uses the keyword in code (so a binary root without the attribute is covered too).
#[test]
fn no_unsafe_code_in_core_and_cli() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for krate in ["fvr-core", "fvr-cli"] {
        let lib = std::fs::read_to_string(root.join(krate).join("src/lib.rs")).unwrap();
        assert!(
            lib.lines().any(|l| l.trim() == "#![forbid(unsafe_code)]"),
            "{krate}/src/lib.rs lacks #![forbid(unsafe_code)]"
        );
        let mut stack = vec![root.join(krate).join("src")];
        let mut files = 0;
        while let Some(dir) = stack.pop() {
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    stack.push(path);
                } else if path.extension().is_some_and(|e| e == "rs") {
                    files += 1;
                    let text = std::fs::read_to_string(&path).unwrap();
                    for (i, line) in text.lines().enumerate() {
                        let code = line.split("//").next().unwrap_or("");
                        let has = code
                            .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                            .any(|w| w == "unsafe");
                        // The attribute itself names unsafe_code, not the keyword.
                        assert!(!has, "{}:{}: unsafe: {line}", path.display(), i + 1);
                    }
                }
            }
        }
        assert!(files > 3, "{krate}: only {files} source files found");
    }
}

/// Found by `raycast_err_or_finite`: a continuous tolerance of 1e-300, or an extinction of 1e30,
/// split every ray into ~1e12 (or ~1e29) quadrature pieces, a hang rather than an answer.
#[test]
fn costly_continuous_rays_are_refused_at_once() {
    let dims = [5, 5, 5];
    let volume: Vec<f32> = (0..125).map(|i| (i % 7) as f32).collect();
    let gamma = vec![3e38f32; 125];
    let cam = Camera::new(
        &View::along([0.3, 0.5, 0.8]),
        ImageSize {
            width: 7,
            height: 7,
        },
        dims,
    )
    .unwrap();
    let cases = [
        (1e-300, Opacity::Homogeneous { extinction: 0.3 }),
        (5e-324, Opacity::Homogeneous { extinction: 0.0 }),
        (1e-6, Opacity::Homogeneous { extinction: 1e30 }),
        (1e-6, Opacity::Density { gamma: &gamma }),
    ];
    for (tolerance, opacity) in cases {
        let rc = RayCast {
            opacity,
            integration: Integration::Continuous { tolerance },
            interpolation: Interpolation::Trilinear,
            ..RayCast::new(&volume, dims)
        };
        let mut image = vec![0.0f32; 49];
        let started = std::time::Instant::now();
        let r = rc.render(&cam, &mut image, None, &mut []);
        assert!(
            matches!(r, Err(Error::RayTooCostly { .. })),
            "tolerance {tolerance:e}: {r:?}"
        );
        assert!(started.elapsed().as_secs_f64() < 1.0);
    }
}
