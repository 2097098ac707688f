//! `fvr bench`: per-view time and accuracy of the renderer, as the peer benchmark measures them.
//!
//! One configuration = (N, tolerance, precision, backend, threads). For each: plan (in the
//! precision: `Plan::new_as`), prepare (timed
//! `--prepare-reps` times, median), then K Fibonacci views (the peer script's formula)
//! rendered one render call each after an untimed warm-up (`ms_per_view` is the median over
//! the views of slice + inverse 2D FFT + crop; with `--rounds R` the views and the batch passes
//! are timed R times in turn and each figure is the median over the rounds, every round's kept
//! beside it), and the error of view 0:
//!
//! - `error`: relative L2 of view 0's slice values at random points of the half plane (for
//!   fixed point the slice codes of `fvr_core::slice::extract_fixed` times their block
//!   exponent, with the Q weight tables the fixed-point renderer uses)
//!   (Hermitian weights, not on the Nyquist row or column) against a float64 brute-force DTFT
//!   of the exact model `sum_x (q_x - c) w(V.x) exp(-2 pi i k.x)` (times the shading
//!   multiplier with a light): by Parseval that estimates the image's error. The reference
//!   depends only on the volume, the cue and view 0, so it is computed once per N.
//! - `error_closed_form` (phantom, plain and exp cues, no light): the image against the blobs'
//!   closed form.
//!
//! Sweeps multiply the configurations; `--svg` draws ms per view against error.

use super::Global;
use crate::cli::{
    default_backend, Backend, BandArg, BenchCmd, KernelArg, Phantom, PlannedOpts, WidthsArg,
};
use crate::failure::{buffer, Failure};
use crate::look::{self, Look};
use crate::pipeline::{self, Engine, Prepared, Source};
use crate::report::{num, widths_label, Report};
use fvr_core::fixed::{CQ31, Q15, Q31};
use fvr_core::kernel::fixed::{FixedAxis, FixedWeight, WideAcc, CW15, CW31, W15, W31};
use fvr_core::phantom::closed_form_image;
use fvr_core::slice::Weight;
use fvr_core::{
    Camera, DepthCue, Error, Frame, ImageSize, KernelChoice, Plan, PlanRequest, Precision, Sample,
    Spectrum, View,
};
use num_complex::{Complex32, Complex64};
use serde::Serialize;
use std::time::Instant;

/// One configuration's measurements.
#[derive(Serialize, Debug, Clone)]
pub struct BenchResult {
    pub n: usize,
    pub dims: [usize; 3],
    pub tolerance: f64,
    /// `f32`, `q31` or `q15` (the plan is made for it, `Plan::new_as`).
    pub precision: &'static str,
    pub backend: Backend,
    pub threads: usize,
    pub kernel: &'static str,
    /// Taps per axis of the plan's kernel (its x axis, the widest).
    pub kernel_width: usize,
    /// Taps of a plain view per axis (x, y, z): the planner may take a tap off z, or y and z.
    pub kernel_widths: [usize; 3],
    /// Taps per axis of view 0's interpolation (wider for a cued view).
    pub view_kernel_width: usize,
    /// The mean over the views of their widest axis's taps (cued views' widths vary by
    /// direction, and with `--cue-widths fitted` by the data).
    pub view_kernel_width_mean: f64,
    pub sigma: f64,
    pub grid: [usize; 3],
    pub slice_grid: [usize; 2],
    pub image_size: [usize; 2],
    pub estimate: f64,
    pub prepare_ms: f64,
    pub prepare_ms_all: Vec<f64>,
    /// The band's radial envelope pass after prepare (`--band fitted`, simd backend).
    pub envelope_ms: Option<f64>,
    /// Views (of every timed pass) whose band missed its check and were rendered whole.
    pub band_misses: Option<usize>,
    /// Median over the views (with `--rounds`, the median over the rounds of each round's).
    pub ms_per_view: f64,
    /// Each round's median over the views.
    pub ms_per_view_rounds: Vec<f64>,
    /// Fastest and mean view over every round.
    pub ms_per_view_min: f64,
    pub ms_per_view_mean: f64,
    /// The same views rendered as batches of up to [`BATCH_FRAMES`] (each view whole on one
    /// thread, `Renderer::render_batch`; one after the other on the single-thread backends):
    /// wall time per view, the median over [`BATCH_PASSES`] passes over all views. The
    /// throughput figure, timed as the peers' batch mode is (with `--rounds`, the median over
    /// the rounds of each round's).
    pub batch_ms_per_view: f64,
    /// Each round's batch figure.
    pub batch_ms_per_view_rounds: Vec<f64>,
    /// Relative L2 error of view 0's slice values against the brute-force DTFT (null where
    /// the backend's slice values are not available: the core backend's jet cues). Fixed
    /// point: the slice codes before the image stage, whose Q31 roundoff
    /// `error_closed_form` includes.
    pub error: Option<f64>,
    pub error_closed_form: Option<f64>,
    pub reference_points: usize,
}

#[derive(Serialize, Debug, Clone)]
pub struct Growth {
    pub tolerance: f64,
    pub precision: &'static str,
    pub backend: Backend,
    pub threads: usize,
    pub ns: Vec<usize>,
    pub ms_per_view: Vec<f64>,
    /// p in ms ~ N^p, least squares on the logs.
    pub exponent: f64,
}

#[derive(Serialize, Debug, Clone)]
pub struct Machine {
    pub cpu: String,
    pub cores: usize,
    pub simd: Vec<&'static str>,
    pub target_features: Vec<&'static str>,
    pub unix_time: u64,
    pub date: String,
}

#[derive(Serialize, Debug, Clone)]
pub struct BenchReport {
    pub command: &'static str,
    pub source: String,
    pub cue: &'static str,
    pub cue_weight: String,
    /// `worst-case` or `fitted` (`--widths`: the plan's kernel width).
    pub widths: &'static str,
    /// `worst-case` or `fitted` (`--cue-widths`).
    pub cue_widths: &'static str,
    pub light: bool,
    pub views: usize,
    /// The first configuration's figures, repeated at the top level.
    pub prepare_ms: f64,
    pub ms_per_view: f64,
    pub error: Option<f64>,
    pub error_closed_form: Option<f64>,
    pub kernel_width: usize,
    pub sigma: f64,
    pub precision: &'static str,
    pub backend: Backend,
    pub threads: usize,
    pub tolerance: f64,
    pub machine: Machine,
    pub results: Vec<BenchResult>,
    pub growth: Vec<Growth>,
    pub svg: Option<String>,
    pub notes: Vec<String>,
}

/// The peer benchmark's views ([`View::fibonacci`]).
pub fn fibonacci_views(k: usize) -> Vec<View> {
    (0..k).map(|i| View::fibonacci(i, k)).collect()
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        return f64::NAN;
    }
    s[s.len() / 2]
}

pub fn run(cmd: &BenchCmd, g: Global) -> Result<(), Failure> {
    pipeline::check_input(&cmd.input)?;
    if cmd.input.scene.is_some() || cmd.opts.look.tf.is_some() {
        return Err(Failure::usage(
            "fvr bench times grey renders of a volume or the phantom; --scene and --tf are \
             not benchmarked",
        ));
    }
    if !(1..=4096).contains(&cmd.views) {
        return Err(Failure::usage(format!(
            "--views {}: give 1 to 4096 views",
            cmd.views
        )));
    }
    if cmd.prepare_reps == 0 {
        return Err(Failure::usage("--prepare-reps 0: give at least 1"));
    }
    if !(1..=100).contains(&cmd.rounds) {
        return Err(Failure::usage(format!(
            "--rounds {}: give 1 to 100 rounds",
            cmd.rounds
        )));
    }
    let look = look::resolve(&cmd.opts.look)?;
    if look.normalise.is_some() {
        return Err(Failure::usage(
            "--normalise is a display choice; fvr bench measures the model itself",
        ));
    }
    let tolerances = if cmd.sweep_tolerance.is_empty() {
        vec![cmd.opts.tolerance]
    } else {
        cmd.sweep_tolerance.clone()
    };
    for &t in &tolerances {
        if !(t.is_finite() && t > 0.0 && t < 1.0) {
            return Err(Failure::usage(format!(
                "tolerance {t}: every tolerance must be in (0, 1)"
            )));
        }
    }
    let mut notes = Vec::new();
    let engines = engines(cmd, &look, &mut notes)?;
    if !cmd.sweep_n.is_empty() && cmd.input.phantom.is_none() {
        return Err(Failure::usage(
            "--sweep-n resizes the phantom: give --phantom blobs (not a file)",
        ));
    }
    let widths: Vec<Option<usize>> = if cmd.sweep_width.is_empty() {
        vec![None]
    } else {
        cmd.sweep_width.iter().map(|&w| Some(w)).collect()
    };
    for w in widths.iter().flatten() {
        if !(2..=fvr_core::kernel::table::MAX_WIDTH).contains(w) {
            return Err(Failure::usage(format!(
                "--sweep-width {w}: a width must be from 2 to {}",
                fvr_core::kernel::table::MAX_WIDTH
            )));
        }
    }
    if !cmd.sweep_width.is_empty() && cmd.opts.kernel != KernelArg::Auto {
        return Err(Failure::usage(
            "--sweep-width tunes ES and PSWF kernels of each width: drop --kernel",
        ));
    }
    let ns: Vec<Option<usize>> = if cmd.sweep_n.is_empty() {
        vec![None]
    } else {
        cmd.sweep_n.iter().map(|&n| Some(n)).collect()
    };
    for n in ns.iter().flatten() {
        if !(2..=1024).contains(n) {
            return Err(Failure::usage(format!(
                "--sweep-n {n}: N must be from 2 to 1024"
            )));
        }
    }
    if let Some(p) = &cmd.svg {
        crate::output::check_file("--svg", p)?;
    }
    let size_arg = super::check_size(cmd.opts.size)?;

    let mut results = Vec::new();
    let mut skipped: Option<Failure> = None;
    let mut source_name = String::new();
    let precisions: Vec<Precision> = engines.iter().fold(Vec::new(), |mut v, e| {
        if !v.contains(&e.0) {
            v.push(e.0);
        }
        v
    });
    // In a sweep, a tolerance one precision cannot reach skips that configuration only.
    let sweep = tolerances.len() * precisions.len() > 1;
    for n in &ns {
        let mut input = cmd.input.clone();
        if let Some(n) = n {
            input.phantom = Some(Phantom::Blobs(*n));
        }
        let src = pipeline::load(&input, crate::progress::Progress::new(false))?;
        source_name = src.name.clone();
        let side = src.dims.iter().copied().max().unwrap_or(1);
        let size = match size_arg {
            Some([w, h]) => ImageSize {
                width: w,
                height: h,
            },
            None => ImageSize {
                width: side,
                height: side,
            },
        };
        let views = fibonacci_views(cmd.views);
        let frames: Vec<Frame> = views
            .iter()
            .map(|&view| Frame {
                view,
                size,
                cue: look.cue,
                light: look.light,
            })
            .collect();
        let reference = Reference::new(&src, &cmd.opts, &look, &frames[0], cmd.reference_points)?;
        let profile = match cmd.opts.widths {
            WidthsArg::WorstCase => None,
            WidthsArg::Fitted => {
                pipeline::volume_profile(&src.data, src.dims, cmd.opts.background)?
            }
        };
        let band = cmd.opts.planned.band.resolve(cmd.views);
        for (&eps, &width) in tolerances
            .iter()
            .flat_map(|e| widths.iter().map(move |w| (e, w)))
        {
            for &p in &precisions {
                let mut opts = cmd.opts.clone();
                opts.tolerance = eps;
                opts.planned = PlannedOpts {
                    precision: p,
                    backend: None,
                    threads: None,
                    band,
                };
                let planned = pipeline::plan_request(&opts, &look)?;
                let req = match width {
                    // A swept width is measured whatever it reaches, with the tables fitted as
                    // closely as f32 holds them (the fit of a 1e-6 plan): a loose tolerance's
                    // fit would cap what a wide kernel shows.
                    Some(w) => PlanRequest {
                        profile,
                        kernel: KernelChoice::Width(w),
                        best_effort: true,
                        tolerance: eps.min(SWEPT_WIDTH_TOLERANCE),
                        ..planned
                    },
                    None => PlanRequest { profile, ..planned },
                };
                let plan = match Plan::new_as(src.dims, &req, p) {
                    Ok(plan) => plan,
                    Err(e @ Error::ToleranceUnreachable { .. }) if sweep => {
                        let f = pipeline::plan_failure(src.dims, &req, p, e);
                        let note = format!("skipped {p} at tolerance {eps:e}: {}", f.message());
                        if !notes.contains(&note) {
                            notes.push(note);
                        }
                        skipped.get_or_insert(f);
                        continue;
                    }
                    Err(e) => return Err(pipeline::plan_failure(src.dims, &req, p, e)),
                };
                for &(_, backend, threads) in engines.iter().filter(|e| e.0 == p) {
                    let planned = PlannedOpts {
                        precision: p,
                        backend: Some(backend),
                        threads: Some(threads),
                        band,
                    };
                    let r = measure(
                        &src, &plan, &planned, &frames, &look, &reference, cmd, n, &mut notes,
                    )?;
                    if !g.quiet && !g.json {
                        eprintln!(
                            "fvr bench: N {} eps {:e} {p} {} x{}: {:.3} ms/view, error {}",
                            r.n,
                            eps,
                            backend.name(),
                            threads,
                            r.ms_per_view,
                            r.error.map_or("n/a".into(), |e| format!("{e:.2e}"))
                        );
                    }
                    results.push(r);
                }
            }
        }
    }
    if results.is_empty() {
        return Err(skipped.unwrap_or_else(|| Failure::usage("no configuration to measure")));
    }
    let growth = growth(&results);
    let svg = match &cmd.svg {
        Some(p) => {
            let text = svg_plot(&results, &source_name, look.name());
            std::fs::write(p, text).map_err(|e| {
                Failure::internal(format!("--svg {}: cannot write: {e}", p.display()))
            })?;
            Some(p.display().to_string())
        }
        None => None,
    };
    let first = results[0].clone();
    let report = BenchReport {
        command: "bench",
        source: source_name,
        cue: look.name(),
        cue_weight: look.weight_text(),
        widths: cmd.opts.widths.name(),
        cue_widths: cmd.opts.cue_widths.name(),
        light: look.light.is_some(),
        views: cmd.views,
        prepare_ms: first.prepare_ms,
        ms_per_view: first.ms_per_view,
        error: first.error,
        error_closed_form: first.error_closed_form,
        kernel_width: first.kernel_width,
        sigma: first.sigma,
        precision: first.precision,
        backend: first.backend,
        threads: first.threads,
        tolerance: first.tolerance,
        machine: machine(),
        results,
        growth,
        svg,
        notes,
    };
    if g.json {
        report.emit(true, g.quiet);
    } else {
        report.answer(false);
    }
    Ok(())
}

/// The (precision, backend, threads) configurations of the sweep. The fixed-point precisions
/// run on the core backend only: without a sweep the render rules apply as they are
/// ([`PlannedOpts::check`]: `--backend simd` or `--threads 2` with `--precision q15` is
/// refused); in a sweep, simd is skipped for them (with a note), and a precision left without
/// a backend is refused.
fn engines(
    cmd: &BenchCmd,
    look: &Look,
    notes: &mut Vec<String>,
) -> Result<Vec<(Precision, Backend, usize)>, Failure> {
    let planned = &cmd.opts.planned;
    let precisions = if cmd.sweep_precision.is_empty() {
        vec![planned.precision]
    } else {
        cmd.sweep_precision.clone()
    };
    let swept = !cmd.sweep_precision.is_empty()
        || !cmd.sweep_backend.is_empty()
        || !cmd.sweep_threads.is_empty();
    if !swept {
        planned.check().map_err(Failure::usage)?;
    }
    for &p in &precisions {
        pipeline::check_fixed(p, look)?;
    }
    let backends: Vec<Option<Backend>> = if cmd.sweep_backend.is_empty() {
        vec![planned.backend]
    } else {
        cmd.sweep_backend.iter().map(|&b| Some(b)).collect()
    };
    let thread_opts: Vec<Option<usize>> = if cmd.sweep_threads.is_empty() {
        vec![planned.threads]
    } else {
        cmd.sweep_threads.iter().map(|&t| Some(t)).collect()
    };
    // Every (precision, backend, threads), the core backend once on one thread.
    let mut out: Vec<(Precision, Backend, usize)> = Vec::new();
    for &p in &precisions {
        let mut any = false;
        for &b in &backends {
            let b = b.unwrap_or(default_backend(p));
            if p.is_fixed() && b == Backend::Simd {
                let note = format!(
                    "{p} runs on the core backend only (fvr-simd is f32 only): {p} x simd skipped"
                );
                if !notes.contains(&note) {
                    notes.push(note);
                }
                continue;
            }
            for &t in &thread_opts {
                if b == Backend::Simd {
                    crate::cli::check_threads(b, t).map_err(Failure::usage)?;
                } else if t == Some(0) {
                    return Err(Failure::usage("--threads 0: give at least 1 thread"));
                }
                let e = (p, b, crate::cli::thread_count(b, t));
                if !out.contains(&e) {
                    out.push(e);
                }
                any = true;
            }
        }
        if !any {
            return Err(Failure::usage(format!(
                "--precision {p} runs on the core backend (fvr-simd renders in f32 only); add \
                 core to --sweep-backend, or leave the backend out"
            )));
        }
    }
    Ok(out)
}

/// Prepares `reps` times with fvr-core in the format `S` (timed, in ms, into `ms`).
fn prepare_core_timed<S: Sample>(
    plan: &Plan,
    data: &[f32],
    bg: fvr_core::Background,
    reps: usize,
    ms: &mut Vec<f64>,
) -> Result<pipeline::Owned<S>, Failure> {
    let mut spec = buffer(plan.spectrum_len_as(S::PRECISION), S::SPEC_ZERO, "spectrum")?;
    let mut scratch = buffer(
        plan.prepare_scratch_len_as(S::PRECISION),
        S::SPEC_ZERO,
        "prepare scratch",
    )?;
    let mut meta = None;
    for _ in 0..reps {
        let t = Instant::now();
        let m = fvr_core::prepare_as::<S, f32>(plan, data, bg, &mut spec, &mut scratch)
            .map_err(|e| Failure::core("prepare", e))?
            .meta();
        ms.push(t.elapsed().as_secs_f64() * 1e3);
        meta = Some(m);
    }
    let meta = meta.ok_or_else(|| Failure::usage("--prepare-reps must be at least 1"))?;
    Ok((spec, meta))
}

impl BenchResult {
    /// View 0's error as measured: against the exact model where the slice values are
    /// available, else against the closed form.
    fn measured_error(&self) -> Option<f64> {
        self.error.or(self.error_closed_form)
    }
}

/// The tolerance a swept width is planned with (`--sweep-width`): the tightest table fit.
const SWEPT_WIDTH_TOLERANCE: f64 = 1e-6;

/// Frames per batch of the batch timing (the peers' batch mode renders 64 views per call).
pub const BATCH_FRAMES: usize = 64;
/// Timed passes of the batch timing over all views.
pub const BATCH_PASSES: usize = 3;

/// Plans, prepares and renders one configuration.
#[allow(clippy::too_many_arguments)]
fn measure(
    src: &Source,
    plan: &Plan,
    planned: &crate::cli::PlannedOpts,
    frames: &[Frame],
    look: &Look,
    reference: &Reference,
    cmd: &BenchCmd,
    n: &Option<usize>,
    notes: &mut Vec<String>,
) -> Result<BenchResult, Failure> {
    let bg = pipeline::background(cmd.opts.background);
    // Prepare into storage allocated once (as FFTW's output array is): the first call faults
    // the pages in, the median of the repetitions is the steady state.
    let mut prepare_ms = Vec::new();
    let mut envelope_ms = None;
    let fail = |e| Failure::core("prepare", e);
    let reps = cmd.prepare_reps;
    let precision = planned.precision;
    let prepared = match (precision, planned.backend()) {
        (Precision::F32, Backend::Simd) => {
            let mut buf = fvr_simd::SpectrumBuf::new(plan);
            for _ in 0..reps {
                let t = Instant::now();
                fvr_simd::prepare_into(plan, &src.data, bg, planned.thread_count(), &mut buf)
                    .map_err(fail)?;
                prepare_ms.push(t.elapsed().as_secs_f64() * 1e3);
            }
            if planned.band == BandArg::Fitted {
                let t = Instant::now();
                buf.record_envelope(planned.thread_count());
                envelope_ms = Some(t.elapsed().as_secs_f64() * 1e3);
            }
            Prepared::F32(vec![buf.into_parts()])
        }
        (Precision::F32, Backend::Core) => {
            let mut owned = prepare_core_timed::<f32>(plan, &src.data, bg, reps, &mut prepare_ms)?;
            if planned.band == BandArg::Fitted {
                let t = Instant::now();
                pipeline::record_core_envelope(plan, &mut owned)?;
                envelope_ms = Some(t.elapsed().as_secs_f64() * 1e3);
            }
            Prepared::F32(vec![owned])
        }
        (Precision::Q31, _) => Prepared::Q31(vec![prepare_core_timed::<Q31>(
            plan,
            &src.data,
            bg,
            reps,
            &mut prepare_ms,
        )?]),
        (Precision::Q15, _) => Prepared::Q15(vec![prepare_core_timed::<Q15>(
            plan,
            &src.data,
            bg,
            reps,
            &mut prepare_ms,
        )?]),
    };
    let size = frames[0].size;
    let mut workspace = 0;
    for f in frames {
        let m = plan
            .memory_for_view_as(&f.view, size, precision)
            .map_err(|e| Failure::core("bench view", e))?;
        workspace = workspace.max(m.workspace);
    }
    let n_px = size.width * size.height;
    let mut engine = Engine::new(planned, plan, &prepared, workspace, n_px)?;
    let mut images = vec![vec![0.0f32; n_px]];
    // Warm-up (plans the FFTs, faults the pages in), view 0's image kept for the error.
    let fr = pipeline::render_frame(&frames[0], look, &mut images, &mut engine)?;
    let image0 = images[0].clone();
    let channels = engine.channels();
    let mut batch_images = Vec::new();
    for _ in 0..frames.len().min(BATCH_FRAMES) {
        batch_images.push(buffer(channels * n_px, 0.0f32, "batch image")?);
    }
    let mut ms = Vec::with_capacity(frames.len() * cmd.rounds);
    let (mut round_ms, mut round_batch_ms) = (Vec::new(), Vec::new());
    let mut widths = 0;
    for _ in 0..cmd.rounds {
        let first = ms.len();
        widths = 0;
        for f in frames {
            let t = Instant::now();
            let report = pipeline::render_frame(f, look, &mut images, &mut engine)?;
            ms.push(t.elapsed().as_secs_f64() * 1e3);
            widths += report.kernel_width;
        }
        round_ms.push(median(&ms[first..]));
        let mut batch_ms = Vec::with_capacity(BATCH_PASSES);
        for _ in 0..BATCH_PASSES {
            let t = Instant::now();
            for batch in frames.chunks(BATCH_FRAMES) {
                let images = &mut batch_images[..batch.len()];
                pipeline::render_frames(batch, look, images, &mut engine)?;
            }
            batch_ms.push(t.elapsed().as_secs_f64() * 1e3 / frames.len() as f64);
        }
        round_batch_ms.push(median(&batch_ms));
    }
    drop(batch_images);
    // Slice values of view 0 at the reference points.
    let widen = |v: Vec<Complex32>| -> Vec<Complex64> {
        v.into_iter()
            .map(|c| Complex64::new(c.re as f64, c.im as f64))
            .collect()
    };
    let band_misses = match &engine {
        Engine::Simd { renderer, .. } => Some(renderer.band_misses()),
        _ => None,
    };
    let values = match &mut engine {
        Engine::Simd { renderer, .. } => Some(widen(
            renderer
                .bench_slice_points(&frames[0], &reference.points)
                .map_err(|e| Failure::core("bench slice", e))?,
        )),
        Engine::Core { spectra, .. } => {
            core_slice_points(&spectra[0], &frames[0], reference)?.map(widen)
        }
        Engine::Q31(f) => {
            fixed_slice_points::<Q31, W31, CW31>(&f.spectra[0], &frames[0], reference)?
        }
        Engine::Q15(f) => {
            fixed_slice_points::<Q15, W15, CW15>(&f.spectra[0], &frames[0], reference)?
        }
    };
    drop(engine);
    if values.is_none() && !notes.iter().any(|s| s.contains("core backend's slice")) {
        notes.push(format!(
            "the core backend's slice values are not available for --cue {} (error is null)",
            look.name()
        ));
    }
    // The points the render's band left out are 0 in its image: so at the reference points.
    let values = values.map(|mut v| {
        if let Some(r) = fr.band {
            for (value, &(a, ib)) in v.iter_mut().zip(&reference.points) {
                let k = fr
                    .camera
                    .frequency(a as i64, fvr_core::slice::row_frequency(ib, fr.camera.lv));
                if fvr_core::band::left_out_bin(k, r * r).is_some() {
                    *value = Complex64::new(0.0, 0.0);
                }
            }
        }
        v
    });
    let error = values.map(|v| reference.error(&v));
    let error_closed_form = match (&src.blobs, look.cue, look.light) {
        (Some(blobs), DepthCue::None | DepthCue::Exponential { .. }, None) => {
            let mut want = vec![0.0f32; size.width * size.height];
            closed_form_image(blobs, &fr.camera, look.cue.extinction(), &mut want)
                .map_err(|e| Failure::core("closed form", e))?;
            let num: f64 = image0
                .iter()
                .zip(&want)
                .map(|(a, b)| (*a as f64 - *b as f64).powi(2))
                .sum();
            let den: f64 = want.iter().map(|b| (*b as f64).powi(2)).sum();
            Some((num / den).sqrt())
        }
        _ => None,
    };
    let k = plan.kernel();
    Ok(BenchResult {
        n: n.unwrap_or_else(|| src.dims.iter().copied().max().unwrap_or(0)),
        dims: src.dims,
        tolerance: plan.tolerance(),
        precision: precision.name(),
        backend: planned.backend(),
        threads: planned.thread_count(),
        kernel: k.family.name(),
        kernel_width: k.width,
        kernel_widths: plan.widths(),
        view_kernel_width: fr.kernel_width,
        view_kernel_width_mean: widths as f64 / frames.len().max(1) as f64,
        sigma: plan.sigma(),
        grid: plan.grid(),
        slice_grid: [fr.camera.lu, fr.camera.lv],
        image_size: [size.width, size.height],
        estimate: fr.estimate,
        prepare_ms: median(&prepare_ms),
        prepare_ms_all: prepare_ms,
        envelope_ms,
        band_misses,
        ms_per_view: median(&round_ms),
        ms_per_view_rounds: round_ms,
        ms_per_view_min: ms.iter().copied().fold(f64::INFINITY, f64::min),
        ms_per_view_mean: ms.iter().sum::<f64>() / ms.len() as f64,
        batch_ms_per_view: median(&round_batch_ms),
        batch_ms_per_view_rounds: round_batch_ms,
        error,
        error_closed_form,
        reference_points: reference.points.len(),
    })
}

/// fvr-core's slice values at the reference points, for the cues whose kernels are public
/// (plain and exp): `fvr_core::slice::extract` with the same kernels `render` uses.
fn core_slice_points(
    spectrum: &Spectrum,
    frame: &Frame,
    reference: &Reference,
) -> Result<Option<Vec<Complex32>>, Failure> {
    let plan = spectrum.plan();
    let camera =
        Camera::new(&frame.view, frame.size, plan.dims()).map_err(|e| Failure::core("view", e))?;
    let light = match frame.light {
        Some(l) => Some((l, l.unit().map_err(|e| Failure::core("--light", e))?)),
        None => None,
    };
    let cols = camera.lu / 2 + 1;
    let mut slice =
        vec![Complex32::new(0.0, 0.0); fvr_core::slice::slice_len(camera.lu, camera.lv)];
    let fail = |e| Failure::core("bench slice", e);
    let r = match frame.cue {
        DepthCue::None => 0.0,
        DepthCue::Exponential { extinction } => extinction,
        _ => return Ok(None),
    };
    let shade = light.map(|(l, unit)| fvr_simd::slice::Shading::new(&l, unit, camera.dir, r));
    let finish = |v: &Complex32, k: [f64; 3]| match &shade {
        Some(s) => *v * s.at(k),
        None => *v,
    };
    if r == 0.0 {
        fvr_core::slice::extract(spectrum, &camera, plan.axis_tables(), finish, &mut slice)
            .map_err(fail)?;
    } else {
        // The tables the renderer chose for this view (fitted or worst case).
        let (t, _) =
            fvr_core::render::exponential_tables([spectrum], plan, camera.dir, r).map_err(fail)?;
        fvr_core::slice::extract(spectrum, &camera, [&t[0], &t[1], &t[2]], finish, &mut slice)
            .map_err(fail)?;
    }
    Ok(Some(
        reference
            .points
            .iter()
            .map(|&(a, ib)| slice[ib * cols + a])
            .collect(),
    ))
}

/// fvr-core's fixed-point slice values at the reference points: `extract_fixed` with the Q
/// tables the fixed-point renderer builds (`WR` plain, `WC` exponential cue), the codes times
/// the slice's block exponent.
fn fixed_slice_points<S, WR, WC>(
    spectrum: &Spectrum<S>,
    frame: &Frame,
    reference: &Reference,
) -> Result<Option<Vec<Complex64>>, Failure>
where
    S: Sample,
    WR: FixedWeight + Weight<S::Spec>,
    <WR as Weight<S::Spec>>::Acc: WideAcc,
    WC: FixedWeight + Weight<S::Spec>,
    <WC as Weight<S::Spec>>::Acc: WideAcc,
{
    let plan = spectrum.plan();
    let camera =
        Camera::new(&frame.view, frame.size, plan.dims()).map_err(|e| Failure::core("view", e))?;
    if frame.light.is_some() {
        return Ok(None);
    }
    let fail = |e| Failure::core("bench slice", e);
    let mut ws =
        vec![CQ31::ZERO; fvr_core::image::workspace_len_as(camera.lu, camera.lv, S::PRECISION)];
    let r = match frame.cue {
        DepthCue::None => 0.0,
        DepthCue::Exponential { extinction } => extinction,
        _ => return Ok(None),
    };
    let sliced = if r == 0.0 {
        let t = plan.axis_tables();
        let axes = [
            FixedAxis::<WR>::real(t[0]).map_err(fail)?,
            FixedAxis::<WR>::real(t[1]).map_err(fail)?,
            FixedAxis::<WR>::real(t[2]).map_err(fail)?,
        ];
        fvr_core::slice::extract_fixed(spectrum, &camera, [&axes[0], &axes[1], &axes[2]], &mut ws)
            .map_err(fail)?
    } else {
        if r > plan.max_extinction() {
            return Ok(None);
        }
        let fit = plan.fit_target();
        let axis = |d: usize| {
            plan.exponential_table(d, r * camera.dir[d], fit)
                .and_then(|t| FixedAxis::<WC>::complex(&t))
                .map_err(fail)
        };
        let axes = [axis(0)?, axis(1)?, axis(2)?];
        fvr_core::slice::extract_fixed(spectrum, &camera, [&axes[0], &axes[1], &axes[2]], &mut ws)
            .map_err(fail)?
    };
    let scale = 2f64.powi(sliced.exponent);
    let cols = camera.lu / 2 + 1;
    Ok(Some(
        reference
            .points
            .iter()
            .map(|&(a, ib)| {
                let c = ws[ib * cols + a];
                Complex64::new(c.re as f64 * scale, c.im as f64 * scale)
            })
            .collect(),
    ))
}

/// The brute-force float64 slice values of view 0 at random points.
struct Reference {
    points: Vec<(usize, usize)>,
    /// Hermitian weight of each point (2 off the a = 0 column, 1 on it).
    weights: Vec<f64>,
    values: Vec<Complex64>,
}

impl Reference {
    fn new(
        src: &Source,
        opts: &crate::cli::RenderOpts,
        look: &Look,
        frame: &Frame,
        points: Option<usize>,
    ) -> Result<Reference, Failure> {
        let dims = src.dims;
        let camera = Camera::new(&frame.view, frame.size, dims)
            .map_err(|e| Failure::core("bench view", e))?;
        let voxels: usize = dims.iter().product();
        let count = points.unwrap_or_else(|| {
            let scale = (128.0f64.powi(3) / voxels as f64).min(1.0);
            ((4000.0 * scale) as usize).max(200)
        });
        // The background the renderer splits off (its box term is exact, not in the slice).
        let c = match pipeline::background(opts.background) {
            fvr_core::Background::Value(v) => v,
            fvr_core::Background::BorderMedian => pipeline::border_median(&src.data, dims),
        } as f64;
        let (lu, lv) = (camera.lu, camera.lv);
        let mut rng = 0x9E37_79B9_7F4A_7C15u64 ^ (lu * 31 + lv) as u64;
        let mut next = move || {
            rng = rng.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = rng;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        let mut pts = Vec::with_capacity(count);
        while pts.len() < count {
            let a = (next() % (lu / 2) as u64) as usize;
            let ib = (next() % lv as u64) as usize;
            if ib == lv / 2 {
                continue;
            }
            pts.push((a, ib));
        }
        let weights = pts
            .iter()
            .map(|&(a, _)| if a == 0 { 1.0 } else { 2.0 })
            .collect();
        // q'(x) = (q - c) w(V.x), f64.
        let [nx, ny, nz] = dims;
        let world = |i: usize, n: usize| i as f64 - (n as f64 - 1.0) * 0.5;
        let mut q = vec![0.0f64; voxels];
        for iz in 0..nz {
            for iy in 0..ny {
                for ix in 0..nx {
                    let i = (iz * ny + iy) * nx + ix;
                    let t = world(ix, nx) * camera.dir[0]
                        + world(iy, ny) * camera.dir[1]
                        + world(iz, nz) * camera.dir[2];
                    q[i] = (src.data[i] as f64 - c) * look.cue.weight(t);
                }
            }
        }
        let ks: Vec<[f64; 3]> = pts
            .iter()
            .map(|&(a, ib)| camera.frequency(a as i64, fvr_core::slice::row_frequency(ib, lv)))
            .collect();
        let mut values = dtft(&q, dims, &ks);
        if let Some(l) = look.light {
            let unit = l.unit().map_err(|e| Failure::core("--light", e))?;
            let r = match look.cue {
                DepthCue::Exponential { extinction } => extinction,
                _ => 0.0,
            };
            let vl: f64 = (0..3).map(|d| camera.dir[d] * unit[d]).sum();
            for (v, k) in values.iter_mut().zip(&ks) {
                let kl: f64 = (0..3).map(|d| k[d] * unit[d]).sum();
                *v *= Complex64::new(
                    l.ambient + l.diffuse * r * vl,
                    l.diffuse * 2.0 * std::f64::consts::PI * kl,
                );
            }
            if !matches!(look.cue, DepthCue::None | DepthCue::Exponential { .. }) {
                values.clear();
            }
        }
        Ok(Reference {
            points: pts,
            weights,
            values,
        })
    }

    /// Relative L2 error of `got` (values at the points).
    fn error(&self, got: &[Complex64]) -> f64 {
        if self.values.len() != got.len() {
            return f64::NAN;
        }
        let (mut num, mut den) = (0.0, 0.0);
        for ((g, w), v) in got.iter().zip(&self.weights).zip(&self.values) {
            let d = g - v;
            num += w * d.norm_sqr();
            den += w * v.norm_sqr();
        }
        (num / den).sqrt()
    }
}

/// `sum_x q_x exp(-2 pi i k.x)` at centred positions for every k, separably (the x factor per
/// point, then rows and planes), four points per pass in `f64x4` lanes, on two threads.
fn dtft(q: &[f64], dims: [usize; 3], ks: &[[f64; 3]]) -> Vec<Complex64> {
    use wide::f64x4;
    let [nx, ny, nz] = dims;
    let world = |i: usize, n: usize| i as f64 - (n as f64 - 1.0) * 0.5;
    let tau = 2.0 * std::f64::consts::PI;
    let group = |pts: &[[f64; 3]]| -> [Complex64; 4] {
        let lane = |d: usize, i: usize, n: usize, sin: bool| -> f64x4 {
            f64x4::new(core::array::from_fn(|p| {
                let k = pts.get(p).map_or(0.0, |k| k[d]);
                let (s, c) = (-tau * k * world(i, n)).sin_cos();
                if sin {
                    s
                } else {
                    c
                }
            }))
        };
        let ex: Vec<(f64x4, f64x4)> = (0..nx)
            .map(|i| (lane(0, i, nx, false), lane(0, i, nx, true)))
            .collect();
        let ey: Vec<(f64x4, f64x4)> = (0..ny)
            .map(|i| (lane(1, i, ny, false), lane(1, i, ny, true)))
            .collect();
        let ez: Vec<(f64x4, f64x4)> = (0..nz)
            .map(|i| (lane(2, i, nz, false), lane(2, i, nz, true)))
            .collect();
        let (mut tr, mut ti) = (f64x4::ZERO, f64x4::ZERO);
        for iz in 0..nz {
            let (mut pr, mut pi) = (f64x4::ZERO, f64x4::ZERO);
            for iy in 0..ny {
                let row = &q[(iz * ny + iy) * nx..][..nx];
                let (mut rr, mut ri) = (f64x4::ZERO, f64x4::ZERO);
                for (v, e) in row.iter().zip(&ex) {
                    let v = f64x4::splat(*v);
                    rr = v.mul_add(e.0, rr);
                    ri = v.mul_add(e.1, ri);
                }
                let (cy, sy) = ey[iy];
                pr += rr * cy - ri * sy;
                pi += rr * sy + ri * cy;
            }
            let (cz, sz) = ez[iz];
            tr += pr * cz - pi * sz;
            ti += pr * sz + pi * cz;
        }
        let (r, i) = (tr.to_array(), ti.to_array());
        core::array::from_fn(|p| Complex64::new(r[p], i[p]))
    };
    let chunks: Vec<&[[f64; 3]]> = ks.chunks(4).collect();
    let mut out = vec![[Complex64::new(0.0, 0.0); 4]; chunks.len()];
    let half = chunks.len().div_ceil(2);
    let (a, b) = out.split_at_mut(half.min(chunks.len()));
    std::thread::scope(|s| {
        let (ca, cb) = chunks.split_at(half.min(chunks.len()));
        s.spawn(move || {
            for (o, c) in b.iter_mut().zip(cb) {
                *o = group(c);
            }
        });
        for (o, c) in a.iter_mut().zip(ca) {
            *o = group(c);
        }
    });
    out.into_iter().flatten().take(ks.len()).collect()
}

/// Per (tolerance, precision, backend, threads) over the swept N: the least-squares slope of log ms
/// against log N.
fn growth(results: &[BenchResult]) -> Vec<Growth> {
    let mut out: Vec<Growth> = Vec::new();
    for r in results {
        match out.iter_mut().find(|g| {
            g.tolerance == r.tolerance
                && g.precision == r.precision
                && g.backend == r.backend
                && g.threads == r.threads
        }) {
            Some(g) => {
                if !g.ns.contains(&r.n) {
                    g.ns.push(r.n);
                    g.ms_per_view.push(r.ms_per_view);
                }
            }
            None => out.push(Growth {
                tolerance: r.tolerance,
                precision: r.precision,
                backend: r.backend,
                threads: r.threads,
                ns: vec![r.n],
                ms_per_view: vec![r.ms_per_view],
                exponent: f64::NAN,
            }),
        }
    }
    out.retain(|g| g.ns.len() >= 2);
    for g in &mut out {
        let xs: Vec<f64> = g.ns.iter().map(|&n| (n as f64).ln()).collect();
        let ys: Vec<f64> = g.ms_per_view.iter().map(|&m| m.ln()).collect();
        let k = xs.len() as f64;
        let (mx, my) = (xs.iter().sum::<f64>() / k, ys.iter().sum::<f64>() / k);
        let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
        let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
        g.exponent = sxy / sxx;
    }
    out
}

fn machine() -> Machine {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let cpu = info
        .lines()
        .find_map(|l| {
            l.strip_prefix("model name")
                .map(|r| r.trim_start_matches([' ', '\t', ':']).to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let flags = info
        .lines()
        .find_map(|l| l.strip_prefix("flags"))
        .unwrap_or("");
    let has = |f: &str| flags.split_whitespace().any(|x| x == f);
    let simd = ["sse4_2", "avx", "avx2", "fma", "avx512f"]
        .into_iter()
        .filter(|f| has(f))
        .collect();
    let mut target_features = Vec::new();
    if cfg!(target_feature = "avx2") {
        target_features.push("avx2");
    }
    if cfg!(target_feature = "fma") {
        target_features.push("fma");
    }
    if cfg!(target_feature = "avx512f") {
        target_features.push("avx512f");
    }
    let unix_time = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    Machine {
        cpu,
        cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        simd,
        target_features,
        unix_time,
        date: civil_date(unix_time),
    }
}

/// `YYYY-MM-DDTHH:MM:SSZ` of a Unix time (the civil-from-days algorithm).
fn civil_date(t: u64) -> String {
    let days = (t / 86400) as i64;
    let secs = t % 86400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if m <= 2 { 1 } else { 0 };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    )
}

/// The speed-error plot: log error (x) against log ms per view (y), one polyline per
/// (N, precision, backend, threads), points labelled with their tolerance.
fn svg_plot(results: &[BenchResult], source: &str, cue: &str) -> String {
    let (w, h) = (720.0, 480.0);
    let (left, right, top, bottom) = (80.0, 200.0, 40.0, 60.0);
    let pts: Vec<(f64, f64)> = results
        .iter()
        .filter_map(|r| r.measured_error().map(|e| (e, r.ms_per_view)))
        .filter(|(e, m)| *e > 0.0 && *m > 0.0)
        .collect();
    let mut out = String::new();
    out.push_str(&format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" \
         viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    ));
    let esc = |s: &str| {
        s.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    out.push_str(&format!(
        "<text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">fvr bench: {} (cue {}) \
         - ms per view against error</text>\n",
        (left + w - right) / 2.0,
        esc(source),
        esc(cue)
    ));
    if pts.is_empty() {
        out.push_str("<text x=\"100\" y=\"100\">no measured errors to plot</text>\n</svg>\n");
        return out;
    }
    let decade = |v: f64, up: bool| {
        let l = v.log10();
        if up {
            l.ceil()
        } else {
            l.floor()
        }
    };
    let (mut ex0, mut ex1) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut my0, mut my1) = (f64::INFINITY, f64::NEG_INFINITY);
    for &(e, m) in &pts {
        ex0 = ex0.min(decade(e, false));
        ex1 = ex1.max(decade(e, true));
        my0 = my0.min(decade(m, false));
        my1 = my1.max(decade(m, true));
    }
    if ex1 <= ex0 {
        ex1 = ex0 + 1.0;
    }
    if my1 <= my0 {
        my1 = my0 + 1.0;
    }
    let (pw, ph) = (w - left - right, h - top - bottom);
    let px = |e: f64| left + (e.log10() - ex0) / (ex1 - ex0) * pw;
    let py = |m: f64| top + ph - (m.log10() - my0) / (my1 - my0) * ph;
    out.push_str(&format!(
        "<rect x=\"{left}\" y=\"{top}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" \
         stroke=\"black\"/>\n"
    ));
    let mut d = ex0;
    while d <= ex1 + 1e-9 {
        let x = left + (d - ex0) / (ex1 - ex0) * pw;
        out.push_str(&format!(
            "<line x1=\"{x:.1}\" y1=\"{top}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#ddd\"/>\n\
             <text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">1e{d}</text>\n",
            top + ph,
            top + ph + 16.0
        ));
        d += 1.0;
    }
    let mut d = my0;
    while d <= my1 + 1e-9 {
        let y = top + ph - (d - my0) / (my1 - my0) * ph;
        let label = 10f64.powf(d);
        out.push_str(&format!(
            "<line x1=\"{left}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#ddd\"/>\n\
             <text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>\n",
            left + pw,
            left - 6.0,
            y + 4.0,
            num(label)
        ));
        d += 1.0;
    }
    out.push_str(&format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">relative L2 error of view 0</text>\n\
         <text x=\"20\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 20 {})\">ms \
         per view (median)</text>\n",
        left + pw / 2.0,
        h - 16.0,
        top + ph / 2.0,
        top + ph / 2.0
    ));
    let colours = [
        "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
    ];
    let mut series: Vec<(usize, &str, Backend, usize)> = Vec::new();
    for r in results {
        let key = (r.n, r.precision, r.backend, r.threads);
        if !series.contains(&key) {
            series.push(key);
        }
    }
    for (si, key) in series.iter().enumerate() {
        let colour = colours[si % colours.len()];
        let mut line: Vec<&BenchResult> = results
            .iter()
            .filter(|r| (r.n, r.precision, r.backend, r.threads) == *key)
            .filter(|r| r.measured_error().is_some_and(|e| e > 0.0))
            .collect();
        // Along the error axis (a tolerance sweep and a width sweep alike).
        let error_of = |r: &BenchResult| r.measured_error().unwrap_or(1.0);
        line.sort_by(|a, b| error_of(b).total_cmp(&error_of(a)));
        let coords: Vec<String> = line
            .iter()
            .map(|r| {
                let e = error_of(r);
                format!("{:.1},{:.1}", px(e), py(r.ms_per_view))
            })
            .collect();
        out.push_str(&format!(
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\"/>\n",
            coords.join(" ")
        ));
        for r in &line {
            let e = error_of(r);
            out.push_str(&format!(
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3.5\" fill=\"{colour}\"/>\n\
                 <text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\">{:.0e} w{}</text>\n",
                px(e),
                py(r.ms_per_view),
                px(e) + 5.0,
                py(r.ms_per_view) - 5.0,
                r.tolerance,
                r.kernel_width
            ));
        }
        let ly = top + 16.0 + 18.0 * si as f64;
        out.push_str(&format!(
            "<line x1=\"{}\" y1=\"{ly:.1}\" x2=\"{}\" y2=\"{ly:.1}\" stroke=\"{colour}\" \
             stroke-width=\"2\"/>\n<text x=\"{}\" y=\"{:.1}\">N {} {} {} x{}</text>\n",
            left + pw + 12.0,
            left + pw + 36.0,
            left + pw + 42.0,
            ly + 4.0,
            key.0,
            key.1,
            key.2.name(),
            key.3
        ));
    }
    out.push_str("</svg>\n");
    out
}

impl Report for BenchReport {
    fn text(&self) -> String {
        let mut out = format!(
            "fvr bench: {} ({} views, cue {}: {}{})\nmachine: {}, {} cores, {} ({})\n",
            self.source,
            self.views,
            self.cue,
            self.cue_weight,
            if self.light { ", shaded" } else { "" },
            self.machine.cpu,
            self.machine.cores,
            self.machine.simd.join(" "),
            self.machine.date
        );
        out.push_str(&format!(
            "{:>5} {:>8} {:>4} {:>7} {:>3} {:>10} {:>7} {:>11} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
            "N",
            "eps",
            "prec",
            "backend",
            "thr",
            "w (view)",
            "sigma",
            "prepare ms",
            "ms/view",
            "min ms",
            "batch ms",
            "error",
            "closed"
        ));
        for r in &self.results {
            let e = |v: Option<f64>| v.map_or("n/a".into(), |x| format!("{x:.2e}"));
            out.push_str(&format!(
                "{:>5} {:>8} {:>4} {:>7} {:>3} {:>10} {:>7.2} {:>11.2} {:>10.3} {:>10.3} {:>10.3} \
                 {:>10} {:>10}\n",
                r.n,
                format!("{:.0e}", r.tolerance),
                r.precision,
                r.backend.name(),
                r.threads,
                format!(
                    "{} ({})",
                    widths_label(r.kernel_widths),
                    r.view_kernel_width
                ),
                r.sigma,
                r.prepare_ms,
                r.ms_per_view,
                r.ms_per_view_min,
                r.batch_ms_per_view,
                e(r.error),
                e(r.error_closed_form)
            ));
        }
        let list = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:.3}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        for r in self
            .results
            .iter()
            .filter(|r| r.ms_per_view_rounds.len() > 1)
        {
            out.push_str(&format!(
                "rounds (N {}, eps {:.0e}, {} x{}): ms/view {}; batch ms {}\n",
                r.n,
                r.tolerance,
                r.backend.name(),
                r.threads,
                list(&r.ms_per_view_rounds),
                list(&r.batch_ms_per_view_rounds)
            ));
        }
        for g in &self.growth {
            out.push_str(&format!(
                "growth: eps {:.0e} {} {} x{}: ms/view ~ N^{:.2} over N = {:?}\n",
                g.tolerance,
                g.precision,
                g.backend.name(),
                g.threads,
                g.exponent,
                g.ns
            ));
        }
        if let Some(s) = &self.svg {
            out.push_str(&format!("wrote {s}\n"));
        }
        for n in &self.notes {
            out.push_str(&format!("note: {n}\n"));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn views_and_dates() {
        let v = fibonacci_views(64);
        assert_eq!(v.len(), 64);
        for x in &v {
            let n: f64 = x.direction.iter().map(|a| a * a).sum();
            assert!((n - 1.0).abs() < 1e-12);
        }
        assert!((v[0].direction[2] - (1.0 - 1.0 / 64.0)).abs() < 1e-15);
        assert_eq!(civil_date(0), "1970-01-01T00:00:00Z");
        assert_eq!(civil_date(1_765_584_000), "2025-12-13T00:00:00Z");
        let q = vec![1.0, 2.0, 0.5, -1.0, 0.25, 3.0, 0.0, 1.5];
        let ks = [[0.1, -0.2, 0.3], [0.0, 0.0, 0.0], [0.45, 0.2, -0.1]];
        let got = dtft(&q, [2, 2, 2], &ks);
        for (k, g) in ks.iter().zip(&got) {
            let mut want = Complex64::new(0.0, 0.0);
            for (i, &qi) in q.iter().enumerate() {
                let x = [
                    (i % 2) as f64 - 0.5,
                    (i / 2 % 2) as f64 - 0.5,
                    (i / 4) as f64 - 0.5,
                ];
                let ph = -2.0 * std::f64::consts::PI * (k[0] * x[0] + k[1] * x[1] + k[2] * x[2]);
                want += Complex64::from_polar(qi, ph);
            }
            assert!((g - want).norm() < 1e-12, "{k:?}");
        }
    }
}
