//! The fixed-point pipeline (Q31, Q15) against the exact band-limited model (brute-force f64
//! DTFT, DESIGN section 2), next to the f32 path: plain views and the exponential cue on smooth
//! and hard 32^3 volumes over 20 views (the axes and their negatives, views 1e-7 off an axis,
//! random ones, odd and even image sizes); full-scale and faint inputs; integer volumes;
//! colour channels; exact buffer sizes; errors instead of panics.
//!
//! Each test prints its worst errors (`cargo test --test fixed_point -- --nocapture`); the
//! table in docs/firmware.md comes from these lines.

mod common;

use common::*;
use fvr_core::fixed::{CQ15, CQ31, Q15, Q31};
use fvr_core::{
    pixels_to_f32, prepare_as, render_as, render_channels_as, Background, Camera, DepthCue, Error,
    Format, Frame, ImageSize, Light, Plan, PlanRequest, Precision, Spectrum, View, Voxel,
};

/// Q31 bound on every plain view (the issue's).
const Q31_PLAIN: f64 = 1e-5;
/// Q15 bound on every plain view (the issue's).
const Q15_PLAIN: f64 = 3e-3;

/// A prepared spectrum of format S (owning its storage).
struct Prepared<S: Format> {
    spec: Vec<S::Spec>,
    background: f32,
    exponent: i32,
}

fn prepare<S: Format, V: Voxel>(plan: &Plan, volume: &[V], bg: Background) -> Prepared<S> {
    let mut spec = vec![S::SPEC_ZERO; plan.spectrum_len_as(S::PRECISION)];
    let mut scratch = vec![S::SPEC_ZERO; plan.prepare_scratch_len_as(S::PRECISION)];
    let s = prepare_as::<S, V>(plan, volume, bg, &mut spec, &mut scratch).unwrap();
    let (background, exponent) = (s.background(), s.exponent());
    Prepared {
        spec,
        background,
        exponent,
    }
}

impl<S: Format> Prepared<S> {
    fn spectrum<'a>(&'a self, plan: &'a Plan) -> Spectrum<'a, S> {
        Spectrum::from_raw(plan, &self.spec, self.background, self.exponent).unwrap()
    }

    fn render(&self, plan: &Plan, frame: &Frame) -> Result<Vec<f32>, Error> {
        self.render_with_estimate(plan, frame).map(|r| r.0)
    }

    /// The image as f32 and the renderer's estimate of its error.
    fn render_with_estimate(&self, plan: &Plan, frame: &Frame) -> Result<(Vec<f32>, f64), Error> {
        let spectrum = self.spectrum(plan);
        let mem = plan.memory_for_view_as(&frame.view, frame.size, S::PRECISION)?;
        let mut ws = vec![S::WORK_ZERO; mem.workspace];
        let mut img = vec![S::PIXEL_ZERO; mem.image];
        let r = render_as::<S>(&spectrum, frame, &mut img, &mut ws)?;
        let mut out = vec![0.0f32; img.len()];
        pixels_to_f32::<S>(&img, r.exponent, &mut out);
        Ok((out, r.report.estimate))
    }
}

/// The three formats of one volume.
struct Trio {
    f32: Prepared<f32>,
    q31: Prepared<Q31>,
    q15: Prepared<Q15>,
}

impl Trio {
    fn new<V: Voxel>(plan: &Plan, volume: &[V], bg: Background) -> Trio {
        Trio {
            f32: prepare(plan, volume, bg),
            q31: prepare(plan, volume, bg),
            q15: prepare(plan, volume, bg),
        }
    }

    /// Errors of (f32, Q31, Q15) against `exact`.
    fn errors(&self, plan: &Plan, frame: &Frame, exact: &[f64]) -> [f64; 3] {
        self.errors_and_estimates(plan, frame, exact).0
    }

    /// Errors of (f32, Q31, Q15) against `exact`, and the renderer's estimates.
    fn errors_and_estimates(
        &self,
        plan: &Plan,
        frame: &Frame,
        exact: &[f64],
    ) -> ([f64; 3], [f64; 3]) {
        // f32 refuses an image it cannot hold; the block exponents hold it.
        let a = match self.f32.render_with_estimate(plan, frame) {
            Err(Error::ImageOverflow { .. }) | Err(Error::SpectrumOverflow) => {
                (vec![f32::NAN; exact.len()], f64::INFINITY)
            }
            other => other.unwrap(),
        };
        let b = self.q31.render_with_estimate(plan, frame).unwrap();
        let c = self.q15.render_with_estimate(plan, frame).unwrap();
        // f32 can overflow where the block exponents cannot: report that as infinite.
        let err = |img: &[f32]| {
            let e = rel_l2(img, exact);
            if e.is_nan() {
                f64::INFINITY
            } else {
                e
            }
        };
        ([err(&a.0), err(&b.0), err(&c.0)], [a.1, b.1, c.1])
    }
}

/// Every other view gets an odd-by-even size, exercising both half-pixel phases.
fn size_for(i: usize, view: &View, dims: [usize; 3]) -> ImageSize {
    let s = covering_size(view, dims);
    if i % 2 == 1 {
        ImageSize {
            width: s.width + 1,
            height: s.height - 1,
        }
    } else {
        s
    }
}

fn cue(r: f64) -> DepthCue {
    if r == 0.0 {
        DepthCue::None
    } else {
        DepthCue::Exponential { extinction: r }
    }
}

/// Worst (f32, Q31, Q15) errors over `views` of `volume` with extinction `r`, asserting the
/// bounds per view.
fn sweep(
    name: &str,
    plan: &Plan,
    volume: &[f32],
    views: &[View],
    r: f64,
    bounds: [f64; 2],
) -> [f64; 3] {
    let dims = plan.dims();
    let trio = Trio::new(plan, volume, Background::Value(0.0));
    let mut worst = [0.0f64; 3];
    let mut ratio = [0.0f64; 2];
    for (i, view) in views.iter().enumerate() {
        let size = size_for(i, view, dims);
        let cam = Camera::new(view, size, dims).unwrap();
        let exact = exact_image_weighted(volume, dims, &cam, 0.0, |t| (-r * t).exp());
        let frame = Frame {
            cue: cue(r),
            ..Frame::plain(*view, size)
        };
        let (e, est) = trio.errors_and_estimates(plan, &frame, &exact);
        for k in 0..3 {
            worst[k] = worst[k].max(e[k]);
        }
        for k in 0..2 {
            ratio[k] = ratio[k].max(e[k + 1] / est[k + 1]);
        }
        // The renderer's estimates are honest: the plan's kernel part plus the a-posteriori
        // roundoff of the fixed formats.
        assert!(
            e[1] <= est[1] && e[2] <= est[2],
            "{name} view {:?}: errors {e:?} above estimates {est:?}",
            view.direction
        );
        assert!(
            e[1] <= bounds[0] && e[2] <= bounds[1],
            "{name} R.N={:.1} view {:?} {}x{}: f32 {:.2e} q31 {:.2e} q15 {:.2e}",
            r * dims[0] as f64,
            view.direction,
            size.width,
            size.height,
            e[0],
            e[1],
            e[2]
        );
    }
    eprintln!(
        "table: {name} R.N={:.0}: worst over {} views: f32 {:.2e} q31 {:.2e} q15 {:.2e} \
         (worst error/estimate: q31 {:.2} q15 {:.2})",
        r * dims[0] as f64,
        views.len(),
        worst[0],
        worst[1],
        worst[2],
        ratio[0],
        ratio[1]
    );
    worst
}

const DIMS: [usize; 3] = [32, 32, 32];

/// One plan serves the three formats: its tolerance is f32's and Q31's; Q15 renders with best
/// effort (without it a Q15 render refuses a tolerance below its floor, see the errors test).
fn shared(eps: f64) -> PlanRequest {
    PlanRequest {
        best_effort: true,
        ..PlanRequest::tolerance(eps)
    }
}

fn blobs() -> Vec<f32> {
    sample_blobs(DIMS, &random_blobs(DIMS, 6, 7))
}

#[test]
fn plain_views_meet_the_bounds() {
    let plan = Plan::new(DIMS, &shared(1e-6)).unwrap();
    let views = test_views(12, 11);
    assert_eq!(views.len(), 20);
    let w = sweep(
        "blobs 32^3 plain",
        &plan,
        &blobs(),
        &views,
        0.0,
        [Q31_PLAIN, Q15_PLAIN],
    );
    // Q31 is as accurate as f32 here (both sit on the kernel's 1e-6 and f32's roundoff).
    assert!(
        w[1] <= 2.0 * w[0].max(2e-7),
        "q31 {:.2e} vs f32 {:.2e}",
        w[1],
        w[0]
    );
    let hard = sphere_and_slab(DIMS);
    let w = sweep(
        "sphere+slab 32^3 plain",
        &plan,
        &hard,
        &views,
        0.0,
        [Q31_PLAIN, Q15_PLAIN],
    );
    assert!(
        w[1] <= 2.0 * w[0].max(2e-7),
        "q31 {:.2e} vs f32 {:.2e}",
        w[1],
        w[0]
    );
}

/// The exponential cue up to R N = 8, every format to the bounds: Q31 adds nothing
/// measurable to f32 (bound: the plan's tolerance, 1e-5); Q15 3e-3. The cued weights cancel
/// (the planner's amplification, about 6 at R N = 8 along an axis), so Q15's spectrum noise
/// grows; with one exponent for the whole spectrum (16 bits relative to its largest element)
/// the sphere and slab reached 3.6e-3 to 4.2e-3 here, with an exponent per line it stays below
/// 2e-3.
#[test]
fn exponential_cue_up_to_rn_8() {
    let views = test_views(12, 29);
    let hard = sphere_and_slab(DIMS);
    let vols = [("blobs 32^3", blobs()), ("sphere+slab 32^3", hard)];
    for rn in [2.0, 8.0] {
        let r = rn / 32.0;
        let plan = Plan::new(
            DIMS,
            &PlanRequest {
                max_extinction: r,
                ..shared(1e-5)
            },
        )
        .unwrap();
        for (name, vol) in &vols {
            let w = sweep(
                &format!("{name} exp"),
                &plan,
                vol,
                &views,
                r,
                [1e-5, Q15_PLAIN],
            );
            assert!(
                w[1] <= 1.5 * w[0] + 1e-6,
                "q31 {:.2e} vs f32 {:.2e}",
                w[1],
                w[0]
            );
        }
    }
}

/// Where Q15's error comes from (the diagnosis behind the per-line exponents): the f32 path
/// (no Q15 weights or sums) rendering the Q15 spectrum, and the exact f32 spectrum quantised to
/// 16 bits with one exponent or with one per (jy, jx) line, next to the Q15 render; worst over
/// the views of the sweeps. Run with
/// `cargo test --release --test fixed_point q15_error_sources -- --ignored --nocapture`.
#[test]
#[ignore = "prints a diagnosis; slow"]
fn q15_error_sources() {
    use num_complex::Complex32;
    // Rounds every part to 16 bits below the largest of its group (the element's line, or one
    // group for all).
    fn quantise(data: &[Complex32], groups: usize) -> Vec<Complex32> {
        let mut max = vec![0.0f32; groups];
        for (i, v) in data.iter().enumerate() {
            max[i % groups] = max[i % groups].max(v.re.abs()).max(v.im.abs());
        }
        let step = |m: f32| 2f64.powi((m as f64).log2().floor() as i32 - 14);
        let q = |x: f32, s: f64| ((x as f64 / s).round().clamp(-32768.0, 32767.0) * s) as f32;
        data.iter()
            .enumerate()
            .map(|(i, v)| {
                let m = max[i % groups];
                if m > 0.0 {
                    Complex32::new(q(v.re, step(m)), q(v.im, step(m)))
                } else {
                    *v
                }
            })
            .collect()
    }
    let views = test_views(12, 29);
    for (name, vol) in [("blobs", blobs()), ("sphere+slab", sphere_and_slab(DIMS))] {
        for rn in [0.0, 2.0, 8.0] {
            let r = rn / 32.0;
            let eps = if r == 0.0 { 1e-6 } else { 1e-5 };
            let req = PlanRequest {
                max_extinction: r,
                ..shared(eps)
            };
            let plan = Plan::new(DIMS, &req).unwrap();
            let trio = Trio::new(&plan, &vol, Background::Value(0.0));
            let grid = plan.grid();
            let lines = (grid[0] / 2 + 1) * grid[1];
            let q15 = trio.q15.spectrum(&plan);
            let as_f32 = |spec: Vec<Complex32>| Prepared::<f32> {
                spec,
                background: 0.0,
                exponent: 0,
            };
            let stored = q15.data().iter().enumerate().map(|(i, c)| {
                let e = q15.exponent() - q15.line_shift(i % lines) as i32;
                Complex32::new(c.re as f32, c.im as f32) * 2f32.powi(e)
            });
            let spectra = [
                as_f32(stored.collect()),
                as_f32(quantise(&trio.f32.spec, 1)),
                as_f32(quantise(&trio.f32.spec, lines)),
            ];
            let mut worst = [0.0f64; 4];
            for (i, view) in views.iter().enumerate() {
                let size = size_for(i, view, DIMS);
                let cam = Camera::new(view, size, DIMS).unwrap();
                let exact = exact_image_weighted(&vol, DIMS, &cam, 0.0, |t| (-r * t).exp());
                let frame = Frame {
                    cue: cue(r),
                    ..Frame::plain(*view, size)
                };
                for (k, s) in spectra.iter().enumerate() {
                    worst[k] = worst[k].max(rel_l2(&s.render(&plan, &frame).unwrap(), &exact));
                }
                let q15 = trio.q15.render(&plan, &frame).unwrap();
                worst[3] = worst[3].max(rel_l2(&q15, &exact));
            }
            eprintln!(
                "diagnosis: {name} R.N={rn}: f32 path on the Q15 spectrum {:.2e}, on the exact \
                 spectrum in 16 bits with one exponent {:.2e}, one per line {:.2e}; Q15 {:.2e}",
                worst[0], worst[1], worst[2], worst[3]
            );
        }
    }
}

/// Full scale: every sample at the largest value (f32 1.0, u16 65535, i16 -32768), and a single
/// full-scale voxel (at the centre and in the corner, where the deapodization is largest). An
/// overflow or a wrap-around anywhere would show as an O(1) error.
#[test]
fn full_scale_inputs_do_not_overflow() {
    let plan = Plan::new(DIMS, &shared(1e-6)).unwrap();
    let views = test_views(2, 5);
    let n = DIMS.iter().product::<usize>();
    let check = |name: &str, trio: &Trio, model: &[f32], bg: f64, r: f64| {
        let mut worst = [0.0f64; 3];
        for (i, view) in views.iter().enumerate() {
            let size = size_for(i, view, DIMS);
            let cam = Camera::new(view, size, DIMS).unwrap();
            let exact = exact_image_weighted(model, DIMS, &cam, bg, |t| (-r * t).exp());
            let frame = Frame {
                cue: cue(r),
                ..Frame::plain(*view, size)
            };
            let (e, est) = trio.errors_and_estimates(&plan, &frame, &exact);
            for k in 0..3 {
                worst[k] = worst[k].max(e[k]);
            }
            assert!(
                e[1] <= Q31_PLAIN && e[2] <= Q15_PLAIN,
                "{name} view {:?}: {e:?}",
                view.direction
            );
            assert!(
                e[1] <= est[1] && e[2] <= est[2],
                "{name} view {:?}: errors {e:?} above estimates {est:?}",
                view.direction
            );
        }
        eprintln!(
            "table: full scale {name}: f32 {:.2e} q31 {:.2e} q15 {:.2e}",
            worst[0], worst[1], worst[2]
        );
    };
    let zero = Background::Value(0.0);
    let ones = vec![1.0f32; n];
    check(
        "all 1.0 (f32)",
        &Trio::new(&plan, &ones, zero),
        &ones,
        0.0,
        0.0,
    );
    let u = vec![u16::MAX; n];
    let uf: Vec<f32> = u.iter().map(|&v| v as f32).collect();
    check(
        "all 65535 (u16)",
        &Trio::new(&plan, &u, zero),
        &uf,
        0.0,
        0.0,
    );
    let i = vec![i16::MIN; n];
    let if32: Vec<f32> = i.iter().map(|&v| v as f32).collect();
    check(
        "all -32768 (i16)",
        &Trio::new(&plan, &i, zero),
        &if32,
        0.0,
        0.0,
    );
    // All at full scale with the border median split off: the image is the box term alone.
    let bm = Background::BorderMedian;
    check(
        "all 65535, border median (u16)",
        &Trio::new(&plan, &u, bm),
        &uf,
        65535.0,
        0.0,
    );
    check(
        "all 65535, border median, exp R.N=4",
        &Trio::new(&plan, &u, bm),
        &uf,
        65535.0,
        0.125,
    );
    for (at, label) in [([16, 16, 16], "centre"), ([0, 0, 0], "corner")] {
        let mut v = vec![0i16; n];
        v[(at[2] * 32 + at[1]) * 32 + at[0]] = i16::MAX;
        let vf: Vec<f32> = v.iter().map(|&x| x as f32).collect();
        check(
            &format!("one voxel 32767 (i16) at the {label}"),
            &Trio::new(&plan, &v, zero),
            &vf,
            0.0,
            0.0,
        );
        let mut f = vec![0.0f32; n];
        f[(at[2] * 32 + at[1]) * 32 + at[0]] = f32::MAX / 4.0;
        check(
            &format!("one voxel f32::MAX/4 at the {label}"),
            &Trio::new(&plan, &f, zero),
            &f,
            0.0,
            0.0,
        );
    }
}

/// Faint input: the blobs at 1/1000 of full scale, as Q15-style `i16` codes (at most 33) and as
/// f32. The image must not vanish and its error must stay within 3x the full-scale input's.
/// A negative control shows the test can fail: quantising the faint f32 volume to codes
/// without normalising it first (what a naive boundary conversion does) misses that bound.
#[test]
fn faint_input_keeps_precision() {
    let plan = Plan::new(DIMS, &shared(1e-6)).unwrap();
    let views = test_views(2, 17);
    let vol = blobs();
    let peak = vol.iter().cloned().fold(0.0f32, f32::max);
    let full: Vec<f32> = vol.iter().map(|v| v / peak).collect();
    let faint: Vec<f32> = full.iter().map(|v| v * 1e-3).collect();
    let codes_full: Vec<i16> = full.iter().map(|v| (v * 32767.0).round() as i16).collect();
    let codes_faint: Vec<i16> = faint.iter().map(|v| (v * 32767.0).round() as i16).collect();
    assert!(codes_faint.iter().all(|&c| c <= 33));
    let as_f32 = |c: &[i16]| c.iter().map(|&v| v as f32).collect::<Vec<f32>>();
    let zero = Background::Value(0.0);
    let cases: [(&str, Trio, Vec<f32>); 4] = [
        ("f32 full", Trio::new(&plan, &full, zero), full.clone()),
        ("f32 faint", Trio::new(&plan, &faint, zero), faint.clone()),
        (
            "i16 full",
            Trio::new(&plan, &codes_full, zero),
            as_f32(&codes_full),
        ),
        (
            "i16 faint",
            Trio::new(&plan, &codes_faint, zero),
            as_f32(&codes_faint),
        ),
    ];
    let naive = Trio::new(&plan, &codes_faint, zero);
    let mut worst = [[0.0f64; 3]; 5];
    for (i, view) in views.iter().enumerate() {
        let size = size_for(i, view, DIMS);
        let cam = Camera::new(view, size, DIMS).unwrap();
        let frame = Frame::plain(*view, size);
        for (k, (name, trio, model)) in cases.iter().enumerate() {
            let exact = exact_image(model, DIMS, &cam, 0.0);
            let e = trio.errors(&plan, &frame, &exact);
            for f in 0..3 {
                worst[k][f] = worst[k][f].max(e[f]);
            }
            // Not vanished: the Q15 image carries the model's energy.
            let img = trio.q15.render(&plan, &frame).unwrap();
            let got: f64 = img.iter().map(|&v| (v as f64).powi(2)).sum::<f64>().sqrt();
            let want: f64 = exact.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!(
                (got / want - 1.0).abs() < 1e-2,
                "{name}: image norm {got:.3e} vs {want:.3e}"
            );
        }
        // The naive path against the faint f32 volume it was meant to represent (scaled back).
        let exact = exact_image(&faint, DIMS, &cam, 0.0);
        let img = naive.q15.render(&plan, &frame).unwrap();
        let img: Vec<f32> = img.iter().map(|v| v / 32767.0).collect();
        worst[4][2] = worst[4][2].max(rel_l2(&img, &exact));
    }
    for (k, name) in ["f32 full", "f32 faint", "i16 full", "i16 faint"]
        .iter()
        .enumerate()
    {
        eprintln!(
            "table: faint test, {name}: f32 {:.2e} q31 {:.2e} q15 {:.2e}",
            worst[k][0], worst[k][1], worst[k][2]
        );
    }
    eprintln!(
        "table: faint test, control (naive Q15 codes of the faint f32 volume): q15 {:.2e}",
        worst[4][2]
    );
    for f in 1..3 {
        // Faint vs full scale, for f32 input and for integer codes.
        assert!(
            worst[1][f] <= 3.0 * worst[0][f],
            "f32 input, format {f}: {:?}",
            worst
        );
        assert!(
            worst[3][f] <= 3.0 * worst[2][f],
            "i16 input, format {f}: {:?}",
            worst
        );
    }
    // The control: without normalisation the faint input loses ~10 bits and fails the bound.
    assert!(
        worst[4][2] > 3.0 * worst[0][2],
        "the control should fail: {:?}",
        worst
    );
}

/// Colour: the paper's red sphere behind a blue plane, two spectra rendered with one set of
/// per-view kernels, exponential cue, against the exact weighted model per channel.
#[test]
fn colour_channels_match_the_model() {
    use fvr_core::scene::SpherePlane;
    let n = 32;
    let scene = SpherePlane::new(n);
    let mut red = vec![0.0f32; n * n * n];
    let mut blue = vec![0.0f32; n * n * n];
    scene.sample(n, 0, &mut red).unwrap();
    scene.sample(n, 2, &mut blue).unwrap();
    let r = 4.0 / 32.0;
    let plan = Plan::new(
        DIMS,
        &PlanRequest {
            max_extinction: r,
            ..shared(1e-5)
        },
    )
    .unwrap();
    fn run<S: Format>(plan: &Plan, vols: [&[f32]; 2], frame: &Frame) -> [Vec<f32>; 2] {
        let p: [Prepared<S>; 2] = vols.map(|v| prepare(plan, v, Background::BorderMedian));
        let s = [p[0].spectrum(plan), p[1].spectrum(plan)];
        let mem = plan
            .memory_for_view_as(&frame.view, frame.size, S::PRECISION)
            .unwrap();
        let mut ws = vec![S::WORK_ZERO; mem.workspace];
        let mut a = vec![S::PIXEL_ZERO; mem.image];
        let mut b = vec![S::PIXEL_ZERO; mem.image];
        let mut exps = [0i32; 2];
        render_channels_as::<S>(
            &[&s[0], &s[1]],
            frame,
            &mut [&mut a, &mut b],
            &mut exps,
            &mut ws,
        )
        .unwrap();
        let mut out = [vec![0.0f32; mem.image], vec![0.0f32; mem.image]];
        pixels_to_f32::<S>(&a, exps[0], &mut out[0]);
        pixels_to_f32::<S>(&b, exps[1], &mut out[1]);
        out
    }
    let mut worst = [0.0f64; 3];
    for dir in [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.3, -0.2, 0.93]] {
        let view = View::along(dir);
        let size = covering_size(&view, DIMS);
        let frame = Frame {
            cue: cue(r),
            ..Frame::plain(view, size)
        };
        let cam = Camera::new(&view, size, DIMS).unwrap();
        let vols: [&[f32]; 2] = [&red, &blue];
        let images = [
            run::<f32>(&plan, vols, &frame),
            run::<Q31>(&plan, vols, &frame),
            run::<Q15>(&plan, vols, &frame),
        ];
        for c in 0..2 {
            let exact = exact_image_weighted(vols[c], DIMS, &cam, 0.0, |t| (-r * t).exp());
            for f in 0..3 {
                let e = rel_l2(&images[f][c], &exact);
                worst[f] = worst[f].max(e);
            }
        }
    }
    eprintln!(
        "table: sphere-plane RGB 32^3 exp R.N=4: f32 {:.2e} q31 {:.2e} q15 {:.2e}",
        worst[0], worst[1], worst[2]
    );
    assert!(worst[1] <= 1e-5 && worst[2] <= 3e-3, "{worst:?}");
}

/// Integer volumes of every width go through the integer path exactly (u8, i8, u16, i32, with
/// a background split off in integers).
#[test]
fn integer_volumes_match_their_model() {
    let plan = Plan::new([20, 18, 22], &shared(1e-6)).unwrap();
    let dims = plan.dims();
    let vol = sample_blobs(dims, &random_blobs(dims, 4, 3));
    let view = View::along([0.3, 0.5, 0.81]);
    let size = covering_size(&view, dims);
    let cam = Camera::new(&view, size, dims).unwrap();
    let frame = Frame::plain(view, size);
    fn case<V: Voxel + Copy>(
        plan: &Plan,
        frame: &Frame,
        cam: &Camera,
        v: &[V],
        f: &[f32],
    ) -> [f64; 2] {
        let dims = plan.dims();
        let trio = Trio::new(plan, v, Background::BorderMedian);
        let bg = trio.q31.background as f64;
        assert_eq!(trio.q31.background, trio.q15.background);
        let exact = exact_image(f, dims, cam, bg);
        let e = trio.errors(plan, frame, &exact);
        [e[1], e[2]]
    }
    let u8s: Vec<u8> = vol
        .iter()
        .map(|v| (v * 150.0 + 20.0).round() as u8)
        .collect();
    let i8s: Vec<i8> = vol
        .iter()
        .map(|v| (v * 100.0 - 50.0).round() as i8)
        .collect();
    let u16s: Vec<u16> = vol
        .iter()
        .map(|v| (v * 40000.0 + 1000.0).round() as u16)
        .collect();
    let i32s: Vec<i32> = vol.iter().map(|v| (v * 1e9 - 3e8).round() as i32).collect();
    let f = |x: &[f32]| x.to_vec();
    let e = [
        (
            "u8",
            case(
                &plan,
                &frame,
                &cam,
                &u8s,
                &f(&u8s.iter().map(|&v| v as f32).collect::<Vec<_>>()),
            ),
        ),
        (
            "i8",
            case(
                &plan,
                &frame,
                &cam,
                &i8s,
                &f(&i8s.iter().map(|&v| v as f32).collect::<Vec<_>>()),
            ),
        ),
        (
            "u16",
            case(
                &plan,
                &frame,
                &cam,
                &u16s,
                &f(&u16s.iter().map(|&v| v as f32).collect::<Vec<_>>()),
            ),
        ),
        (
            "i32",
            case(
                &plan,
                &frame,
                &cam,
                &i32s,
                &f(&i32s.iter().map(|&v| v as f64 as f32).collect::<Vec<_>>()),
            ),
        ),
    ];
    for (name, [q31, q15]) in e {
        eprintln!("table: integer {name} with border median: q31 {q31:.2e} q15 {q15:.2e}");
        // i32 samples above 2^24 are not exact in the f32 model: allow f32 rounding there.
        let b31 = if name == "i32" { 1e-5 } else { 2e-6 };
        assert!(
            q31 <= b31 && q15 <= Q15_PLAIN,
            "{name}: {q31:.2e} {q15:.2e}"
        );
    }
}

#[test]
fn memory_is_exact_and_q15_halves_the_spectrum() {
    let plan = Plan::new_as(DIMS, &PlanRequest::tolerance(1e-3), Precision::Q15).unwrap();
    let size = ImageSize {
        width: 40,
        height: 36,
    };
    let f = plan.memory_as(size, Precision::F32);
    let q31 = plan.memory_as(size, Precision::Q31);
    let q15 = plan.memory_as(size, Precision::Q15);
    assert_eq!(f, plan.memory(size));
    assert!(plan.estimate().total() <= 1e-3 && plan.estimate().roundoff == fvr_core::Q15_FLOOR);
    // Q15: half of f32's codes, plus a byte per (jy, jx) line for its exponent.
    let grid = plan.grid();
    let lines = (grid[0] / 2 + 1) * grid[1];
    assert_eq!(q15.spectrum, plan.spectrum_len() + lines.div_ceil(4));
    assert_eq!(
        q15.spectrum_bytes(),
        f.spectrum_bytes() / 2 + lines.div_ceil(4) * 4
    );
    assert!(q15.spectrum_bytes() as f64 <= 0.51 * f.spectrum_bytes() as f64);
    assert_eq!(q31.spectrum_bytes(), f.spectrum_bytes());
    assert_eq!(q15.image_bytes() * 2, f.image_bytes());
    assert_eq!(
        fvr_core::plan::Memory::of(DIMS, 2.0, size, Precision::Q15),
        q15
    );
    // Exactly these sizes work; one element less is an error, never a panic.
    let vol = blobs();
    let view = View::along([0.2, 0.9, -0.4]);
    let frame = Frame::plain(view, size);
    let mut spec = vec![CQ15::ZERO; q15.spectrum];
    let mut scratch = vec![CQ15::ZERO; q15.prepare_scratch];
    let bg = Background::Value(0.0);
    assert!(matches!(
        prepare_as::<Q15, f32>(&plan, &vol, bg, &mut spec[1..], &mut scratch),
        Err(Error::BufferSize { .. })
    ));
    assert!(matches!(
        prepare_as::<Q15, f32>(&plan, &vol, bg, &mut spec, &mut scratch[1..]),
        Err(Error::BufferSize { .. })
    ));
    let s = prepare_as::<Q15, f32>(&plan, &vol, bg, &mut spec, &mut scratch).unwrap();
    let mut ws = vec![CQ31::ZERO; q15.workspace];
    let mut img = vec![Q15(0); q15.image];
    assert!(matches!(
        render_as::<Q15>(&s, &frame, &mut img[1..], &mut ws),
        Err(Error::BufferSize { .. })
    ));
    let view_ws = plan
        .memory_for_view_as(&view, size, Precision::Q15)
        .unwrap()
        .workspace;
    assert!(view_ws <= q15.workspace);
    assert!(matches!(
        render_as::<Q15>(&s, &frame, &mut img, &mut ws[..view_ws - 1]),
        Err(Error::BufferSize { .. })
    ));
    render_as::<Q15>(&s, &frame, &mut img, &mut ws[..view_ws]).unwrap();
}

#[test]
fn unsupported_and_bad_input_are_errors() {
    let plan = Plan::new([8, 8, 8], &PlanRequest::tolerance(1e-3)).unwrap();
    let mut vol = vec![0.5f32; 512];
    let q = prepare::<Q31, f32>(&plan, &vol, Background::Value(0.0));
    let view = View::along([0.0, 0.0, 1.0]);
    let size = ImageSize {
        width: 8,
        height: 8,
    };
    for cue in [
        DepthCue::Linear {
            average: 1.0,
            slope: 0.1,
        },
        DepthCue::Taylor {
            extinction: 0.1,
            order: 2,
        },
    ] {
        let frame = Frame {
            cue,
            ..Frame::plain(view, size)
        };
        assert!(matches!(
            q.render(&plan, &frame),
            Err(Error::Unsupported { .. })
        ));
    }
    let lit = Frame {
        light: Some(Light {
            direction: [0.0, 1.0, 0.0],
            ambient: 1.0,
            diffuse: 0.5,
        }),
        ..Frame::plain(view, size)
    };
    assert!(matches!(
        q.render(&plan, &lit),
        Err(Error::Unsupported { .. })
    ));
    vol[77] = f32::NAN;
    let mut spec = vec![CQ31::ZERO; plan.spectrum_len()];
    let mut scratch = vec![CQ31::ZERO; plan.prepare_scratch_len_as(Precision::Q31)];
    assert_eq!(
        prepare_as::<Q31, f32>(&plan, &vol, Background::Value(0.0), &mut spec, &mut scratch).err(),
        Some(Error::NonFiniteSample { index: 77 })
    );
    assert_eq!("q15".parse::<Precision>(), Ok(Precision::Q15));
    assert!("q7".parse::<Precision>().is_err());
    // A Q15 render asked for more than Q15 can give says so: the plan for Q15 refuses, and an
    // f32 plan's Q15 render does.
    assert!(matches!(
        Plan::new_as([8, 8, 8], &PlanRequest::tolerance(1e-4), Precision::Q15),
        Err(Error::ToleranceUnreachable { .. })
    ));
    let strict = Plan::new([8, 8, 8], &PlanRequest::tolerance(1e-5)).unwrap();
    let q15 = prepare::<Q15, f32>(&strict, &[0.5f32; 512], Background::Value(0.0));
    assert!(matches!(
        q15.render(&strict, &Frame::plain(view, size)),
        Err(Error::ToleranceUnreachable { .. })
    ));
}

#[test]
fn empty_and_tiny_volumes() {
    for dims in [[1usize, 1, 1], [5, 3, 2], [16, 16, 16]] {
        let plan = Plan::new(dims, &PlanRequest::tolerance(1e-3)).unwrap();
        let n = dims.iter().product();
        let view = View::along([0.3, 0.4, 0.87]);
        let size = covering_size(&view, dims);
        let frame = Frame::plain(view, size);
        let zeros = vec![0u16; n];
        let trio = Trio::new(&plan, &zeros, Background::Value(0.0));
        for img in [
            trio.q31.render(&plan, &frame).unwrap(),
            trio.q15.render(&plan, &frame).unwrap(),
        ] {
            assert!(img.iter().all(|&v| v == 0.0));
        }
        let mut one = vec![0u8; n];
        one[n / 2] = 200;
        let cam = Camera::new(&view, size, dims).unwrap();
        let model: Vec<f32> = one.iter().map(|&v| v as f32).collect();
        let exact = exact_image(&model, dims, &cam, 0.0);
        let e = Trio::new(&plan, &one, Background::Value(0.0)).errors(&plan, &frame, &exact);
        assert!(e[1] <= 1e-3 && e[2] <= 3e-3, "{dims:?}: {e:?}");
    }
}

/// The table of docs/firmware.md: 16^3, 32^3 and 64^3 demo phantoms in each format, each with
/// the plan made for its format (`Plan::new_as`), against the phantom's closed form; RAM from
/// `Plan::memory_as`; time single-threaded, the best of three. Run with
/// `cargo test --test fixed_point firmware_table -- --ignored --nocapture`.
#[test]
#[ignore = "prints the firmware table; slow"]
fn firmware_table() {
    use fvr_core::phantom::{closed_form_image, demo_blobs, sample as sample_phantom};
    use std::time::Instant;
    fn best<T>(f: &mut dyn FnMut() -> T) -> (T, f64) {
        let mut t = f64::INFINITY;
        let mut r = None;
        for _ in 0..3 {
            let s = Instant::now();
            r = Some(f());
            t = t.min(s.elapsed().as_secs_f64());
        }
        (r.unwrap(), t)
    }
    fn row<S: Format>(n: usize, eps: f64, volume: &[f32], blobs: &[fvr_core::phantom::Blob]) {
        let dims = [n; 3];
        let r = 4.0 / n as f64;
        let plan = Plan::new_as(
            dims,
            &PlanRequest {
                max_extinction: r,
                best_effort: true,
                ..PlanRequest::tolerance(eps)
            },
            S::PRECISION,
        )
        .unwrap();
        let views = [
            View::along([0.31, 0.52, 0.79]),
            View::along([-0.6, 0.2, 0.77]),
        ];
        let size = views
            .iter()
            .map(|v| covering_size(v, dims))
            .max_by_key(|s| s.width)
            .unwrap();
        let mem = plan.memory_as(size, S::PRECISION);
        let mut spec = vec![S::SPEC_ZERO; mem.spectrum];
        let mut scratch = vec![S::SPEC_ZERO; mem.prepare_scratch];
        let (_, t_prep) = best(&mut || {
            prepare_as::<S, f32>(
                &plan,
                volume,
                Background::Value(0.0),
                &mut spec,
                &mut scratch,
            )
            .unwrap()
            .exponent()
        });
        let e = prepare_as::<S, f32>(
            &plan,
            volume,
            Background::Value(0.0),
            &mut spec,
            &mut scratch,
        )
        .unwrap()
        .exponent();
        let spectrum = Spectrum::<S>::from_raw(&plan, &spec, 0.0, e).unwrap();
        let mut ws = vec![S::WORK_ZERO; mem.workspace];
        let mut img = vec![S::PIXEL_ZERO; mem.image];
        let mut out = vec![0.0f32; mem.image];
        let mut want = vec![0.0f32; mem.image];
        let mut cells = Vec::new();
        let mut times = Vec::new();
        for (i, view) in views.iter().enumerate() {
            let frame = Frame {
                cue: cue(if i == 0 { 0.0 } else { r }),
                ..Frame::plain(*view, size)
            };
            let (rendered, t) =
                best(&mut || render_as::<S>(&spectrum, &frame, &mut img, &mut ws).unwrap());
            pixels_to_f32::<S>(&img, rendered.exponent, &mut out);
            let cam = Camera::new(view, size, dims).unwrap();
            closed_form_image(blobs, &cam, frame.cue.extinction(), &mut want).unwrap();
            let err = out
                .iter()
                .zip(&want)
                .map(|(a, b)| (*a as f64 - *b as f64).powi(2))
                .sum::<f64>()
                .sqrt()
                / want.iter().map(|b| (*b as f64).powi(2)).sum::<f64>().sqrt();
            cells.push(format!("{err:.1e}"));
            times.push(format!("{:.1}", t * 1e3));
        }
        let kib = |b: usize| format!("{:.1}", b as f64 / 1024.0);
        eprintln!(
            "| {n}^3 | {} | {eps:.0e} | {} | {} | {} | {} | {} | {} | {} | {} | {:.1} | {} / {} |",
            S::PRECISION,
            plan.kernel().width,
            kib(mem.spectrum_bytes()),
            kib(mem.prepare_scratch_bytes()),
            kib(mem.workspace_bytes()),
            kib(mem.image_bytes()),
            kib(mem.spectrum_bytes()
                + mem.prepare_scratch_bytes().max(mem.workspace_bytes())
                + mem.image_bytes()),
            cells[0],
            cells[1],
            t_prep * 1e3,
            times[0],
            times[1]
        );
    }
    eprintln!("| volume | format | tolerance | w | spectrum KiB | prepare scratch KiB | workspace KiB | image KiB | RAM KiB | error plain | error exp R.N=4 | prepare ms | render ms plain / exp |");
    eprintln!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for n in [16usize, 32, 64] {
        let dims = [n; 3];
        let blobs = demo_blobs(dims);
        let mut volume = vec![0.0f32; n * n * n];
        sample_phantom(dims, &blobs, &mut volume).unwrap();
        row::<f32>(n, 1e-3, &volume, &blobs);
        row::<Q31>(n, 1e-3, &volume, &blobs);
        row::<Q15>(n, 1e-3, &volume, &blobs);
        row::<f32>(n, 1e-6, &volume, &blobs);
        row::<Q31>(n, 1e-6, &volume, &blobs);
    }
}
