//! What a command tells the user: as aligned text on stderr, or as JSON on stdout (`--json`).
//!
//! The structures here are the JSON schema; [`Report::text`] renders the same facts for people.
//! Sizes are exact bytes in JSON and binary units in text; times are seconds.

use crate::cli::WidthsArg;
use crate::colour::Emission;
use crate::failure::Failure;
use crate::look::Look;
use crate::pipeline::Source;
use fvr_core::{DepthCue, FrameReport, Memory, Plan};
use serde::Serialize;
use std::io::Write;

#[derive(Serialize, Debug, Clone)]
pub struct InputReport {
    pub source: String,
    pub format: String,
    pub dtype: &'static str,
    pub dims: [usize; 3],
    pub spacing: [f64; 3],
    pub spacing_from: &'static str,
    pub value_range: [f32; 2],
    /// Dims rendered (after resampling to cubic voxels).
    pub rendered_dims: [usize; 3],
    /// Axes resampled (`x`, `y`, `z`), empty when none.
    pub resampled_axes: Vec<&'static str>,
    /// Width of a rendered voxel (and of a pixel) in the file's units.
    pub pixel: f64,
}

impl InputReport {
    pub fn new(s: &Source) -> Self {
        InputReport {
            source: s.name.clone(),
            format: s.format.clone(),
            dtype: s.dtype,
            dims: s.stored_dims,
            spacing: s.spacing,
            spacing_from: s.spacing_from,
            value_range: [s.range.0, s.range.1],
            rendered_dims: s.dims,
            resampled_axes: s
                .resampling
                .as_ref()
                .map(|r| r.axes.iter().map(|&a| ["x", "y", "z"][a]).collect())
                .unwrap_or_default(),
            pixel: s.pixel,
        }
    }
}

/// A plan's taps per axis as reports print them: `8` for one width, `8,7,7` when the planner
/// narrowed z, or y and z.
pub fn widths_label(w: [usize; 3]) -> String {
    if w[1] == w[0] && w[2] == w[0] {
        w[0].to_string()
    } else {
        format!("{},{},{}", w[0], w[1], w[2])
    }
}

#[derive(Serialize, Debug, Clone)]
pub struct PlanReport {
    /// The sample format planned for (`f32`, `q31`, `q15`): its roundoff floor is in the
    /// estimate, and the kernel was chosen to leave room for it.
    pub precision: &'static str,
    pub kernel: &'static str,
    /// Taps of the x axis (the widest).
    pub width: usize,
    /// Taps per axis of a plain view (x, y, z): z, or y and z, may be a tap narrower.
    pub kernel_widths: [usize; 3],
    pub beta: f64,
    /// The smallest effective oversampling over the axes.
    pub sigma: f64,
    pub grid: [usize; 3],
    pub estimated_error: f64,
    pub kernel_error: f64,
    /// The precision's roundoff floor.
    pub roundoff_error: f64,
    pub tolerance: f64,
    /// The strongest exponential cue (R per voxel) the kernel was chosen for.
    pub max_extinction: f64,
    /// `worst-case` (the kernel meets the tolerance for any volume of these dims) or `fitted`
    /// (for this volume's energy profile, `--widths fitted`).
    pub widths: &'static str,
    /// The background split off (None before prepare; the first spectrum's for colour).
    pub background: Option<f32>,
    pub background_from: &'static str,
}

impl PlanReport {
    pub fn new(plan: &Plan, background: Option<f32>, given: bool) -> Self {
        let k = plan.kernel();
        let e = plan.estimate();
        PlanReport {
            precision: plan.precision().name(),
            kernel: k.family.name(),
            width: k.width,
            kernel_widths: plan.widths(),
            beta: k.beta,
            sigma: plan.sigma(),
            grid: plan.grid(),
            estimated_error: e.total(),
            kernel_error: e.kernel,
            roundoff_error: e.roundoff,
            tolerance: plan.tolerance(),
            max_extinction: plan.max_extinction(),
            widths: if plan.profile().is_some() {
                WidthsArg::Fitted
            } else {
                WidthsArg::WorstCase
            }
            .name(),
            background,
            background_from: if given {
                "--background"
            } else {
                "border median"
            },
        }
    }
}

#[derive(Serialize, Debug, Clone, Copy)]
pub struct MemoryReport {
    /// Spectra held (one per distinct colour channel).
    pub spectra: usize,
    /// All spectra together.
    pub spectrum_bytes: usize,
    pub prepare_scratch_bytes: usize,
    pub workspace_bytes: usize,
    /// One image per spectrum.
    pub image_bytes: usize,
    pub total_bytes: usize,
}

impl From<Memory> for MemoryReport {
    fn from(m: Memory) -> Self {
        MemoryReport::of(m, 1)
    }
}

impl MemoryReport {
    /// The memory of `spectra` spectra and their images, one workspace and scratch shared.
    pub fn of(m: Memory, spectra: usize) -> Self {
        let k = spectra.max(1);
        let spectrum_bytes = m.spectrum_bytes() * k;
        let image_bytes = m.image_bytes() * k;
        MemoryReport {
            spectra: k,
            spectrum_bytes,
            prepare_scratch_bytes: m.prepare_scratch_bytes(),
            workspace_bytes: m.workspace_bytes(),
            image_bytes,
            total_bytes: spectrum_bytes
                + m.prepare_scratch_bytes()
                + m.workspace_bytes()
                + image_bytes,
        }
    }
}

/// The depth cue and shading of an image.
#[derive(Serialize, Debug, Clone)]
pub struct CueReport {
    /// `none`, `exp`, `exp-paper`, `taylor` or `linear`.
    pub cue: &'static str,
    /// The weight w(t) in words.
    pub weight: String,
    /// R per voxel (the linear cue's when given as 1 - R t).
    pub extinction: Option<f64>,
    /// R times the depth of the volume's box along the view, R sum_d |V_d| n_d: the
    /// attenuation across the volume is exp(-this). For a turntable, the largest over frames.
    pub optical_depth: Option<f64>,
    /// The linear cue's C_avg, C_cue.
    pub linear: Option<[f64; 2]>,
    pub taylor_order: Option<usize>,
    /// Taps per axis of the paper's widened filter.
    pub paper_width: Option<usize>,
    /// `--normalise`: divided by 1 - beta_final.
    pub normalised: bool,
    pub light: Option<LightReport>,
    /// Taps per axis (x, y, z) of the view's interpolation weights (for a turntable, the
    /// largest over frames).
    pub widths: [usize; 3],
    /// fvr-core's estimated relative L2 error of the view (for a turntable, the largest); in
    /// fixed point, the kernel's and the roundoff of every rounding made, a posteriori.
    pub estimate: f64,
    /// The precision rendered in.
    pub precision: &'static str,
    /// What the estimate covers, when it is not simply this view's.
    pub estimate_note: Option<&'static str>,
    /// `--band`: the radius (cycles per voxel, each axis wrapped) past which slice points were
    /// left out, their bound included in `estimate` (for a turntable, the smallest over the
    /// frames that left any out; null: every point rendered).
    pub band_radius: Option<f64>,
}

#[derive(Serialize, Debug, Clone, Copy)]
pub struct LightReport {
    pub direction: [f64; 3],
    pub ambient: f64,
    pub diffuse: f64,
}

impl CueReport {
    /// The report of one view rendered with `look`.
    pub fn new(look: &Look, plan: &Plan, frame: &FrameReport) -> Result<Self, Failure> {
        let dir = frame.camera.dir;
        let dims = plan.dims();
        let widths = match look.cue {
            DepthCue::Exponential { extinction } => plan
                .exponential_widths(extinction, dir)
                .map_err(|e| Failure::core("--extinction", e))?,
            DepthCue::ExponentialConvolved { width, .. } => [width; 3],
            _ => plan.widths(),
        };
        let depth: f64 = (0..3).map(|d| dir[d].abs() * dims[d] as f64).sum();
        let (linear, taylor_order, paper_width) = match look.cue {
            DepthCue::Linear { average, slope } => (Some([average, slope]), None, None),
            DepthCue::Taylor { order, .. } => (None, Some(order), None),
            DepthCue::ExponentialConvolved { width, .. } => (None, None, Some(width)),
            _ => (None, None, None),
        };
        let estimate_note = match look.cue {
            DepthCue::ExponentialConvolved { .. } => Some(
                "of a plain view: the paper's truncated B*H has no estimate of its own \
                 (compare with --cue exp)",
            ),
            DepthCue::Taylor { .. } | DepthCue::Linear { .. } => Some(
                "of the interpolation for this polynomial weight (a Taylor cue also differs \
                 from exp(-R t) by the terms it leaves out)",
            ),
            _ => None,
        };
        Ok(CueReport {
            cue: look.name(),
            weight: look.weight_text(),
            extinction: look.extinction(),
            optical_depth: look.extinction().map(|r| r * depth),
            linear,
            taylor_order,
            paper_width,
            normalised: look.normalise.is_some(),
            light: look.light.map(|l| LightReport {
                direction: l.direction,
                ambient: l.ambient,
                diffuse: l.diffuse,
            }),
            widths,
            estimate: frame.estimate,
            band_radius: frame.band,
            precision: plan.precision().name(),
            estimate_note,
        })
    }

    /// The worse of two views' reports (for a turntable).
    pub fn worst(mut self, other: &CueReport) -> Self {
        for d in 0..3 {
            self.widths[d] = self.widths[d].max(other.widths[d]);
        }
        self.estimate = self.estimate.max(other.estimate);
        self.optical_depth = match (self.optical_depth, other.optical_depth) {
            (Some(a), Some(b)) => Some(a.max(b)),
            (a, b) => a.or(b),
        };
        // The band that leaves out most: the smallest radius any frame kept.
        self.band_radius = match (self.band_radius, other.band_radius) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        self
    }
}

/// Where the colours come from and what they cost.
#[derive(Serialize, Debug, Clone)]
pub struct ColourReport {
    /// `grey` or `rgb`.
    pub mode: &'static str,
    pub from: String,
    /// Spectra prepared: one per distinct emission volume.
    pub spectra_prepared: usize,
    /// For R, G, B: the spectrum it is rendered from (null: black). Null for grey.
    pub channel_spectrum: Option<[Option<usize>; 3]>,
    /// The background split off each spectrum.
    pub backgrounds: Vec<f32>,
}

impl ColourReport {
    pub fn new(e: &Emission, backgrounds: Vec<f32>) -> Self {
        ColourReport {
            mode: if e.channels.is_some() { "rgb" } else { "grey" },
            from: e.from.clone(),
            spectra_prepared: backgrounds.len(),
            channel_spectrum: e.channels.map(|c| c.index),
            backgrounds,
        }
    }
}

#[derive(Serialize, Debug, Clone)]
pub struct ViewReport {
    pub direction: [f64; 3],
    pub up_hint: [f64; 3],
    /// Unit screen axes in volume coordinates.
    pub right: [f64; 3],
    pub up: [f64; 3],
    /// The slice grid Lu x Lv.
    pub slice_grid: [usize; 2],
}

#[derive(Serialize, Debug, Clone)]
pub struct OutputReport {
    pub path: String,
    pub format: &'static str,
    pub width: usize,
    pub height: usize,
    /// 1 (grey) or 3 (RGB, interleaved: a .npy is (H, W, 3)).
    pub channels: usize,
    /// PNG bit depth (None for .npy).
    pub bits: Option<u8>,
    /// The tone map LOW..HIGH of a PNG.
    pub window: Option<[f64; 2]>,
    pub window_from: Option<&'static str>,
    pub image_min: f32,
    pub image_max: f32,
}

/// Which implementation rendered, on how many threads, in which arithmetic.
#[derive(Serialize, Debug, Clone)]
pub struct EngineReport {
    /// `core` (fvr-core, scalar) or `simd` (fvr-simd).
    pub backend: crate::cli::Backend,
    /// `--backend`, `default`, or why it was chosen.
    pub backend_from: &'static str,
    pub threads: usize,
    /// `f32`, `q31` or `q15`.
    pub precision: &'static str,
    /// `--band` as decided: `fitted` or `full`.
    pub band: &'static str,
}

impl EngineReport {
    pub fn new(o: &crate::cli::PlannedOpts) -> Self {
        EngineReport {
            backend: o.backend(),
            backend_from: o.backend_from(),
            threads: o.thread_count(),
            precision: o.precision.name(),
            band: o.band.name(),
        }
    }
}

/// Seconds per stage; absent stages are null.
#[derive(Serialize, Debug, Clone, Default)]
pub struct Times {
    pub load: f64,
    pub resample: f64,
    pub plan: f64,
    pub prepare: Option<f64>,
    /// Slice and image (fvr-core's `render`): for a turntable, the sum over frames.
    pub slice_image: Option<f64>,
    pub write: Option<f64>,
}

#[derive(Serialize, Debug, Clone)]
pub struct RenderReport {
    pub command: &'static str,
    pub input: InputReport,
    pub view: ViewReport,
    pub cue: CueReport,
    pub colour: ColourReport,
    pub plan: PlanReport,
    pub memory: MemoryReport,
    pub output: OutputReport,
    pub engine: EngineReport,
    pub times: Times,
    pub notes: Vec<String>,
}

#[derive(Serialize, Debug, Clone)]
pub struct InfoReport {
    pub command: &'static str,
    pub input: InputReport,
    pub border_median: f32,
    /// The memory of a render at the default tolerance, for any view at the largest default
    /// image size (the worst case).
    pub render: Option<InfoMemory>,
    /// Why the default plan fails, when it does.
    pub render_error: Option<String>,
}

#[derive(Serialize, Debug, Clone)]
pub struct InfoMemory {
    pub tolerance: f64,
    pub image_size: [usize; 2],
    /// The precision `plan` and `memory` are for (`--precision`).
    pub precision: &'static str,
    pub plan: PlanReport,
    pub memory: MemoryReport,
    /// The same buffers in every precision (f32, q31, q15).
    pub by_precision: Vec<PrecisionMemory>,
}

/// The memory of one precision.
#[derive(Serialize, Debug, Clone)]
pub struct PrecisionMemory {
    pub precision: &'static str,
    pub memory: MemoryReport,
}

#[derive(Serialize, Debug, Clone)]
pub struct TurntableReport {
    pub command: &'static str,
    pub input: InputReport,
    pub frames: usize,
    pub axis: [f64; 3],
    pub elevation_degrees: f64,
    pub start: [f64; 3],
    /// The view direction of each frame (the up hint is `up_hint` for all).
    pub views: Vec<[f64; 3]>,
    pub up_hint: [f64; 3],
    pub image_size: [usize; 2],
    pub largest_slice_grid: [usize; 2],
    pub cue: CueReport,
    pub colour: ColourReport,
    pub plan: PlanReport,
    pub memory: MemoryReport,
    pub window: [f64; 2],
    pub window_from: &'static str,
    pub bits: u8,
    pub outputs: Vec<String>,
    pub engine: EngineReport,
    pub times: Times,
    pub notes: Vec<String>,
}

/// `1.5 MiB`.
pub fn bytes(n: usize) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = n as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{n} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// `412 ms` or `7.12 s`.
pub fn seconds(s: f64) -> String {
    if s < 1.0 {
        format!("{:.0} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
}

fn dims(d: [usize; 3]) -> String {
    format!("{}x{}x{}", d[0], d[1], d[2])
}

/// A number for people: integers as they are, else 5 significant digits, in scientific
/// notation when very small or very large.
pub fn num(v: f64) -> String {
    if v == v.round() && v.abs() < 1e15 {
        return format!("{v}");
    }
    let e = v.abs().log10().floor();
    if !(-3.0..7.0).contains(&e) {
        return format!("{v:.4e}");
    }
    let decimals = (4.0 - e).max(0.0) as usize;
    let s = format!("{v:.decimals$}");
    if decimals == 0 {
        return s;
    }
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn vec3(v: [f64; 3]) -> String {
    format!("({}, {}, {})", num(v[0]), num(v[1]), num(v[2]))
}

fn line(out: &mut String, key: &str, text: String) {
    out.push_str(&format!("{key:<9}{text}\n"));
}

fn input_lines(out: &mut String, i: &InputReport) {
    line(
        out,
        "input",
        format!(
            "{}: {} {} {}, values {} .. {}",
            i.source,
            i.format,
            i.dtype,
            dims(i.dims),
            num(i.value_range[0] as f64),
            num(i.value_range[1] as f64)
        ),
    );
    let sp = format!(
        "{} x {} x {}",
        num(i.spacing[0]),
        num(i.spacing[1]),
        num(i.spacing[2])
    );
    let text = if i.resampled_axes.is_empty() {
        format!("{sp} ({}); rendered as stored", i.spacing_from)
    } else {
        format!(
            "{sp} ({}); resampled along {} to {} cubic voxels of {} (Lanczos-3)",
            i.spacing_from,
            i.resampled_axes.join(", "),
            dims(i.rendered_dims),
            num(i.pixel)
        )
    };
    line(out, "spacing", text);
}

fn plan_lines(out: &mut String, p: &PlanReport) {
    let beta = if p.beta > 0.0 {
        format!(", beta {:.3}", p.beta)
    } else {
        String::new()
    };
    let bg = match p.background {
        Some(c) => format!(", background {} ({})", num(c as f64), p.background_from),
        None => String::new(),
    };
    line(
        out,
        "plan",
        format!(
            "{}: kernel {} w={}{beta}, sigma {:.2}, grid {}{bg}",
            p.precision,
            p.kernel,
            widths_label(p.kernel_widths),
            p.sigma,
            dims(p.grid)
        ),
    );
    line(
        out,
        "",
        format!(
            "estimated error {:.1e} (kernel {:.1e}, {} roundoff {:.1e}; tolerance {:.0e}){}",
            p.estimated_error,
            p.kernel_error,
            p.precision,
            p.roundoff_error,
            p.tolerance,
            if p.widths == WidthsArg::Fitted.name() {
                "; width fitted to this volume's energy profile"
            } else {
                ""
            }
        ),
    );
}

fn cue_lines(out: &mut String, c: &CueReport) {
    let mut text = format!("{}: {}", c.cue, c.weight);
    if let Some(d) = c.optical_depth {
        text.push_str(&format!(" (optical depth {} across the volume)", num(d)));
    }
    if c.normalised {
        text.push_str(", normalised by 1 - beta_final");
    }
    line(out, "cue", text);
    let w = c.widths;
    let mut text = format!(
        "widths {}x{}x{} taps, estimated error of the view {:.1e} in {}",
        w[0], w[1], w[2], c.estimate, c.precision
    );
    if let Some(n) = c.estimate_note {
        text.push_str(&format!(" ({n})"));
    }
    line(out, "", text);
    if let Some(l) = &c.light {
        line(
            out,
            "light",
            format!(
                "towards {}, ambient {}, diffuse {}",
                vec3(l.direction),
                num(l.ambient),
                num(l.diffuse)
            ),
        );
    }
}

fn colour_line(out: &mut String, c: &ColourReport) {
    let rgb = match c.channel_spectrum {
        None => String::new(),
        Some(idx) => {
            let parts: Vec<String> = ["R", "G", "B"]
                .iter()
                .zip(idx)
                .map(|(n, i)| match i {
                    Some(i) => format!("{n} from {i}"),
                    None => format!("{n} black"),
                })
                .collect();
            format!(" ({})", parts.join(", "))
        }
    };
    line(
        out,
        "colour",
        format!(
            "{} from {}: {} spectr{} prepared{rgb}",
            if c.mode == "rgb" { "RGB" } else { "grey" },
            c.from,
            c.spectra_prepared,
            if c.spectra_prepared == 1 { "um" } else { "a" }
        ),
    );
}

fn memory_line(out: &mut String, m: &MemoryReport) {
    let spectra = if m.spectra == 1 {
        "spectrum".to_string()
    } else {
        format!("{} spectra", m.spectra)
    };
    line(
        out,
        "memory",
        format!(
            "{spectra} {}, prepare scratch {}, workspace {}, image {} (total {})",
            bytes(m.spectrum_bytes),
            bytes(m.prepare_scratch_bytes),
            bytes(m.workspace_bytes),
            bytes(m.image_bytes),
            bytes(m.total_bytes)
        ),
    );
}

fn engine_line(out: &mut String, e: &EngineReport) {
    let fixed = e.precision != "f32";
    let what = match e.backend {
        crate::cli::Backend::Core if fixed => "fvr-core (fixed point)",
        crate::cli::Backend::Core => "fvr-core (scalar reference)",
        crate::cli::Backend::Simd => "fvr-simd (SIMD)",
    };
    let from = match e.backend_from {
        "--backend" | "default" => String::new(),
        why => format!(" ({why})"),
    };
    line(
        out,
        "engine",
        format!(
            "{what}{from}, {} thread{}, {}{}",
            e.threads,
            if e.threads == 1 { "" } else { "s" },
            e.precision,
            if fixed {
                " (integer only per sample, block floating point)"
            } else {
                ""
            }
        ),
    );
}

fn times_line(out: &mut String, t: &Times, render_label: &str) {
    let mut parts = vec![format!("load {}", seconds(t.load))];
    if t.resample > 0.0005 {
        parts.push(format!("resample {}", seconds(t.resample)));
    }
    parts.push(format!("plan {}", seconds(t.plan)));
    if let Some(p) = t.prepare {
        parts.push(format!("prepare {}", seconds(p)));
    }
    if let Some(r) = t.slice_image {
        parts.push(format!("{render_label} {}", seconds(r)));
    }
    if let Some(w) = t.write {
        parts.push(format!("write {}", seconds(w)));
    }
    line(out, "time", parts.join(", "));
}

fn notes_lines(out: &mut String, notes: &[String]) {
    for n in notes {
        line(out, "note", n.clone());
    }
}

/// A report, as text or JSON.
pub trait Report: Serialize {
    fn text(&self) -> String;

    fn json(&self) -> String {
        serde_json::to_string_pretty(self)
            .unwrap_or_else(|e| format!("{{\"error\": \"cannot format the report: {e}\"}}"))
    }

    /// A report beside the command's real output: JSON on stdout, or text on stderr unless
    /// quiet (JSON is printed even then: it was asked for).
    fn emit(&self, json: bool, quiet: bool) {
        // A closed pipe (`fvr ... --json | head`) is not worth a failure.
        if json {
            let _ = writeln!(std::io::stdout(), "{}", self.json());
        } else if !quiet {
            let _ = write!(std::io::stderr(), "{}", self.text());
        }
    }

    /// A report that is the command's answer (`fvr info`): on stdout, as JSON or text.
    fn answer(&self, json: bool) {
        let _ = if json {
            writeln!(std::io::stdout(), "{}", self.json())
        } else {
            write!(std::io::stdout(), "{}", self.text())
        };
    }
}

impl Report for RenderReport {
    fn text(&self) -> String {
        let mut out = String::new();
        input_lines(&mut out, &self.input);
        let v = &self.view;
        line(
            &mut out,
            "view",
            format!(
                "direction {}, up hint {}; screen right {}, up {}",
                vec3(v.direction),
                vec3(v.up_hint),
                vec3(v.right),
                vec3(v.up)
            ),
        );
        cue_lines(&mut out, &self.cue);
        colour_line(&mut out, &self.colour);
        plan_lines(&mut out, &self.plan);
        let o = &self.output;
        line(
            &mut out,
            "image",
            format!(
                "{}x{} pixels of {}, slice grid {}x{} (Lu x Lv), values {} .. {}",
                o.width,
                o.height,
                num(self.input.pixel),
                v.slice_grid[0],
                v.slice_grid[1],
                num(o.image_min as f64),
                num(o.image_max as f64)
            ),
        );
        memory_line(&mut out, &self.memory);
        engine_line(&mut out, &self.engine);
        times_line(&mut out, &self.times, "slice+image");
        notes_lines(&mut out, &self.notes);
        let what = match (o.bits, o.window, o.channels) {
            (Some(b), Some(w), 1) => format!(
                "{b}-bit grey PNG, tone map {} .. {} ({})",
                num(w[0]),
                num(w[1]),
                o.window_from.unwrap_or("")
            ),
            (Some(b), Some(w), _) => format!(
                "{b}-bit RGB PNG, one tone map {} .. {} for all channels ({})",
                num(w[0]),
                num(w[1]),
                o.window_from.unwrap_or("")
            ),
            (_, _, 1) => "float32 NPY (H, W), the exact image".into(),
            _ => "float32 NPY (H, W, 3), the exact image of each channel".into(),
        };
        line(&mut out, "wrote", format!("{}: {what}", o.path));
        out
    }
}

impl Report for InfoReport {
    fn text(&self) -> String {
        let mut out = String::new();
        input_lines(&mut out, &self.input);
        line(
            &mut out,
            "border",
            format!("median {}", num(self.border_median as f64)),
        );
        if let Some(m) = &self.render {
            line(
                    &mut out,
                    "render",
                    format!(
                        "at the default tolerance {:.0e}, any view up to the largest default size {}x{}:",
                        m.tolerance, m.image_size[0], m.image_size[1]
                    ),
                );
            plan_lines(&mut out, &m.plan);
            memory_line(&mut out, &m.memory);
            let others: Vec<String> = m
                .by_precision
                .iter()
                .map(|p| {
                    format!(
                        "{} {} (spectrum {}, workspace {})",
                        p.precision,
                        bytes(p.memory.total_bytes),
                        bytes(p.memory.spectrum_bytes),
                        bytes(p.memory.workspace_bytes)
                    )
                })
                .collect();
            line(&mut out, "", format!("by precision: {}", others.join("; ")));
        }
        if let Some(e) = &self.render_error {
            line(&mut out, "render", format!("the default plan fails: {e}"));
        }
        out
    }
}

impl Report for TurntableReport {
    fn text(&self) -> String {
        let mut out = String::new();
        input_lines(&mut out, &self.input);
        line(
            &mut out,
            "orbit",
            format!(
                "{} frames about {}, elevation {}°, from {}",
                self.frames,
                vec3(self.axis),
                num(self.elevation_degrees),
                vec3(self.start)
            ),
        );
        plan_lines(&mut out, &self.plan);
        line(
            &mut out,
            "image",
            format!(
                "{}x{} pixels of {}, slice grid up to {}x{}",
                self.image_size[0],
                self.image_size[1],
                num(self.input.pixel),
                self.largest_slice_grid[0],
                self.largest_slice_grid[1]
            ),
        );
        cue_lines(&mut out, &self.cue);
        colour_line(&mut out, &self.colour);
        memory_line(&mut out, &self.memory);
        engine_line(&mut out, &self.engine);
        times_line(&mut out, &self.times, "slice+image (all frames)");
        notes_lines(&mut out, &self.notes);
        line(
            &mut out,
            "wrote",
            format!(
                "{}-bit {}, one tone map {} .. {} ({}): {}",
                self.bits,
                if self.colour.mode == "rgb" {
                    "RGB"
                } else {
                    "grey"
                },
                num(self.window[0]),
                num(self.window[1]),
                self.window_from,
                self.outputs.join(", ")
            ),
        );
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units() {
        assert_eq!(bytes(512), "512 B");
        assert_eq!(bytes(3 << 20), "3.0 MiB");
        assert_eq!(seconds(0.4124), "412 ms");
        assert_eq!(seconds(7.123), "7.12 s");
        assert_eq!(num(0.9570312), "0.95703");
        assert_eq!(num(2.0), "2");
        assert_eq!(num(-262144.0), "-262144");
        assert_eq!(num(-257140.046875), "-257140");
        assert_eq!(num(1.5), "1.5");
        assert_eq!(num(13.856779098510742), "13.857");
        assert_eq!(num(7.2e-23), "7.2000e-23");
        assert_eq!(num(-0.00025581), "-2.5581e-4");
    }
}
