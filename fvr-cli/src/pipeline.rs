//! The steps every command shares: load the input, fix its proportions, colour it, plan,
//! prepare, render a frame.
//!
//! Each step checks what it is given before doing anything costly, and returns a [`Failure`]
//! with one line naming the problem. Nothing here writes a file.

use crate::cli::{
    Backend, BackgroundArg, BandArg, EndianArg, InputArgs, KernelArg, Phantom, PlannedOpts,
    RenderOpts, Scene, SpacingArg, WidthsArg,
};
use crate::colour::{self, Emission};
use crate::failure::{buffer, Failure};
use crate::io::{self, Endian, LoadOptions, RawSpec};
use crate::look::Look;
use crate::progress::Progress;
use crate::spacing::{to_isotropic, Resampling};
use fvr_core::colour::TransferFunction;
use fvr_core::fixed::{Q15, Q31};
use fvr_core::phantom::{demo_blobs, sample, Blob, DEMO_BLOBS};
use fvr_core::{
    Background, Error, Frame, FrameReport, KernelChoice, KernelFamily, Plan, PlanRequest, Spectrum,
    SpectrumMeta,
};
use fvr_core::{CueWidths, DepthCue, Format, Precision, Sample};
use num_complex::Complex32;
use std::path::Path;
use std::time::Instant;

/// The built-in molecule of `fvr demo`: PDB entry 1HPV (HIV-1 protease with the inhibitor
/// VX-478), gzip-compressed.
pub const BUILTIN_PDB: &[u8] = include_bytes!("../data/1hpv.pdb.gz");

/// A loaded volume, as it will be rendered.
pub struct Source {
    /// The file name, or `phantom blobs:N`.
    pub name: String,
    /// `NRRD`, `NPY`, ..., or `phantom`.
    pub format: String,
    /// The stored sample type.
    pub dtype: &'static str,
    /// Dims as stored.
    pub stored_dims: [usize; 3],
    /// The spacing used (after `--spacing`).
    pub spacing: [f64; 3],
    /// Where the spacing came from: `file`, `command line`, `ignored` or `built in`.
    pub spacing_from: &'static str,
    /// Smallest and largest stored sample.
    pub range: (f32, f32),
    /// Dims rendered (after resampling).
    pub dims: [usize; 3],
    /// Samples rendered, x fastest (empty for a scene: see `scene`).
    pub data: Vec<f32>,
    /// A scene's emission volumes (already coloured).
    pub scene: Option<Emission>,
    /// What resampling did, if anything.
    pub resampling: Option<Resampling>,
    /// Width of one rendered voxel (and pixel) in the file's units.
    pub pixel: f64,
    /// The phantom's blobs (their image is known in closed form).
    pub blobs: Option<[Blob; DEMO_BLOBS]>,
    /// Seconds spent loading and resampling.
    pub load_s: f64,
    pub resample_s: f64,
}

/// Checks the input options that need no file.
pub fn check_input(input: &InputArgs) -> Result<(), Failure> {
    if input.input.is_none() && input.phantom.is_none() && input.scene.is_none() {
        return Err(Failure::usage(
            "no input: give INPUT (a volume file), --phantom blobs[:N] or --scene \
             sphere-plane[:N]|molecule:FILE.pdb; see --help",
        ));
    }
    if let (Some(_), SpacingArg::Given(s)) = (&input.scene, input.spacing) {
        return Err(Failure::usage(format!(
            "--spacing {},{},{}: a scene is built on cubic voxels; --spacing applies to \
             volume files",
            s[0], s[1], s[2]
        )));
    }
    let r = input.pdb_resolution;
    if !(r.is_finite() && r > 0.0) {
        return Err(Failure::usage(format!(
            "--pdb-resolution {r}: the voxel size must be a positive number of Å"
        )));
    }
    Ok(())
}

/// Loads the input and resamples it to cubic voxels (unless `--spacing ignore`).
pub fn load(input: &InputArgs, progress: Progress) -> Result<Source, Failure> {
    check_input(input)?;
    let t = Instant::now();
    let stage = progress.spinner("loading");
    let mut src = match (&input.input, input.phantom) {
        _ if input.scene.is_some() => scene(input)?,
        (_, Some(Phantom::Blobs(n))) => phantom(n)?,
        (Some(path), None) => {
            let opts = LoadOptions {
                raw: input.dims.map(|dims| RawSpec {
                    dims,
                    // clap makes --type required with --dims.
                    dtype: input.sample_type.unwrap_or(io::SampleType::U8),
                    endian: match input.endian.unwrap_or(EndianArg::Little) {
                        EndianArg::Little => Endian::Little,
                        EndianArg::Big => Endian::Big,
                    },
                    offset: input.offset.unwrap_or(0),
                }),
                pdb_resolution: input.pdb_resolution,
                ..LoadOptions::default()
            };
            let v = io::load(path, &opts)?;
            let range = v.range();
            Source {
                name: path.display().to_string(),
                format: v.format.name().to_string(),
                dtype: v.dtype,
                stored_dims: v.dims,
                spacing: v.spacing,
                spacing_from: "file",
                range,
                dims: v.dims,
                data: v.data,
                scene: None,
                resampling: None,
                pixel: 1.0,
                blobs: None,
                load_s: 0.0,
                resample_s: 0.0,
            }
        }
        // check_input above refuses this already.
        (None, None) => return Err(Failure::usage("no input")),
    };
    stage.finish();
    src.load_s = t.elapsed().as_secs_f64();

    match input.spacing {
        SpacingArg::File => {}
        SpacingArg::Ignore => {
            src.spacing = [1.0; 3];
            src.spacing_from = "ignored";
        }
        SpacingArg::Given(s) => {
            src.spacing = s;
            src.spacing_from = "command line";
        }
    }
    let t = Instant::now();
    let cubic = src.spacing.iter().copied().fold(f64::INFINITY, f64::min);
    src.pixel = cubic;
    if let Some((data, r)) = to_isotropic(&src.data, src.dims, src.spacing) {
        src.data = data;
        src.dims = r.to;
        src.resampling = Some(r);
    }
    src.resample_s = t.elapsed().as_secs_f64();
    Ok(src)
}

fn phantom(n: usize) -> Result<Source, Failure> {
    let dims = [n; 3];
    let blobs = demo_blobs(dims);
    let mut data = buffer(n * n * n, 0.0f32, "phantom")?;
    sample(dims, &blobs, &mut data).map_err(|e| Failure::core("phantom", e))?;
    let range = data
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    Ok(Source {
        name: format!("phantom blobs:{n}"),
        format: "phantom".into(),
        dtype: "float32",
        stored_dims: dims,
        spacing: [1.0; 3],
        spacing_from: "built in",
        range,
        dims,
        data,
        scene: None,
        resampling: None,
        pixel: 1.0,
        blobs: Some(blobs),
        load_s: 0.0,
        resample_s: 0.0,
    })
}

/// A built-in scene (`--scene`): its emission volumes, already coloured.
fn scene(input: &InputArgs) -> Result<Source, Failure> {
    let (name, format, dims, spacing, spacing_from, emission) = match &input.scene {
        Some(Scene::SpherePlane(n)) => (
            format!("scene sphere-plane:{n}"),
            "scene".to_string(),
            [*n; 3],
            1.0,
            "built in",
            colour::sphere_plane(*n)?,
        ),
        Some(Scene::Molecule(path)) => {
            let (dims, voxel, e) = molecule(path, None, input.pdb_resolution)?;
            (
                path.display().to_string(),
                "PDB, CPK colours".to_string(),
                dims,
                voxel,
                "file",
                e,
            )
        }
        None => return Err(Failure::usage("no scene")),
    };
    Ok(Source {
        name,
        format,
        dtype: "float32",
        stored_dims: dims,
        spacing: [spacing; 3],
        spacing_from,
        range: emission.range(),
        dims,
        data: Vec::new(),
        scene: Some(emission),
        resampling: None,
        pixel: 1.0,
        blobs: None,
        load_s: 0.0,
        resample_s: 0.0,
    })
}

/// A PDB file (or `bytes` standing for it) as CPK-coloured emission: dims, voxel size in Å,
/// emission.
pub fn molecule(
    path: &Path,
    bytes: Option<&[u8]>,
    resolution: f64,
) -> Result<([usize; 3], f64, Emission), Failure> {
    let opts = LoadOptions {
        pdb_resolution: resolution,
        ..LoadOptions::default()
    };
    let d = io::load_pdb_weighted(path, bytes, &opts, colour::cpk_weight)?;
    let from = format!(
        "CPK colours of {} atoms (C grey, O red, N blue, S yellow, P orange, others pink)",
        d.atoms
    );
    let e = colour::dedup_rgb(d.channels, from)?;
    Ok((d.dims, d.voxel, e))
}

/// Checks that `--tf` goes with an input it can classify.
pub fn check_colour(input: &InputArgs, tf: Option<&Path>) -> Result<(), Failure> {
    if let (Some(tf), Some(_)) = (tf, &input.scene) {
        return Err(Failure::usage(format!(
            "--tf {}: a scene has its own colours; --tf classifies a volume file or the phantom",
            tf.display()
        )));
    }
    Ok(())
}

/// The emission volumes of the source: its scene, its samples classified by `tf`, or its
/// samples as they are (grey). The samples are moved out of `src`.
pub fn emission(
    src: &mut Source,
    tf: Option<(&TransferFunction, &Path)>,
) -> Result<Emission, Failure> {
    if let Some(e) = src.scene.take() {
        return Ok(e);
    }
    let data = std::mem::take(&mut src.data);
    match tf {
        None => Ok(Emission::grey(data)),
        Some((tf, path)) => colour::classify(tf, &data, &path.display().to_string()),
    }
}

/// The planner request of the render options, checked before any file is read: planned for
/// the strongest exponential cue of `look` (its width depends on it).
pub fn plan_request(opts: &RenderOpts, look: &Look) -> Result<PlanRequest, Failure> {
    let eps = opts.tolerance;
    if !(eps.is_finite() && eps > 0.0 && eps < 1.0) {
        return Err(Failure::usage(format!(
            "--tolerance {eps}: the tolerance must be a number in (0, 1), e.g. 1e-3"
        )));
    }
    let kernel = match opts.kernel {
        KernelArg::Auto => KernelChoice::Auto,
        KernelArg::Es => KernelChoice::Family(KernelFamily::ExpSemicircle),
        KernelArg::Pswf => KernelChoice::Family(KernelFamily::Prolate),
        KernelArg::Trilinear => KernelChoice::Family(KernelFamily::Trilinear),
        KernelArg::Nearest => KernelChoice::Family(KernelFamily::Nearest),
    };
    let classic = matches!(opts.kernel, KernelArg::Trilinear | KernelArg::Nearest);
    let sigma = opts.sigma.unwrap_or(if classic { 1.0 } else { 2.0 });
    let ok = sigma.is_finite() && ((1.25..=4.0).contains(&sigma) || (sigma == 1.0 && classic));
    if !ok {
        return Err(Failure::usage(format!(
            "--sigma {sigma}: the oversampling must be in [1.25, 4]{}",
            if classic {
                ", or 1"
            } else {
                " (1 only with --kernel trilinear or nearest)"
            }
        )));
    }
    opts.planned.check().map_err(Failure::usage)?;
    check_fixed(opts.planned.precision, look)?;
    Ok(PlanRequest {
        tolerance: eps,
        sigma,
        kernel,
        best_effort: opts.best_effort,
        max_extinction: look.plan_extinction(),
        narrow_axes: look.plan_narrow_axes(),
        cue_widths: match opts.cue_widths {
            WidthsArg::WorstCase => CueWidths::WorstCase,
            WidthsArg::Fitted => CueWidths::Fitted,
        },
        ..PlanRequest::default()
    })
}

/// Refuses what fixed point does not render (before any file is read): cues other than none
/// and exp, and shading.
pub fn check_fixed(precision: Precision, look: &Look) -> Result<(), Failure> {
    if !precision.is_fixed() {
        return Ok(());
    }
    if look.light.is_some() {
        return Err(Failure::usage(format!(
            "--light: shading is not available in fixed point (--precision {precision}); use \
             --precision f32"
        )));
    }
    match look.cue {
        DepthCue::None | DepthCue::Exponential { .. } => Ok(()),
        _ => Err(Failure::usage(format!(
            "--cue {}: fixed point (--precision {precision}) renders --cue none and exp only; \
             use --precision f32 for this cue",
            look.name()
        ))),
    }
}

/// Plans for `dims` in `precision` (`Plan::new_as`: the kernel leaves room for the format's
/// roundoff floor), with errors in terms of the command line.
pub fn plan(dims: [usize; 3], req: &PlanRequest, precision: Precision) -> Result<Plan, Failure> {
    Plan::new_as(dims, req, precision).map_err(|e| plan_failure(dims, req, precision, e))
}

/// The energy profile of `volume` about the background prepare will split off: what
/// `--widths fitted` plans the kernel for.
pub fn volume_profile(
    volume: &[f32],
    dims: [usize; 3],
    background: BackgroundArg,
) -> Result<Option<fvr_core::EnergyProfile>, Failure> {
    let c = match background {
        BackgroundArg::Value(c) => c,
        BackgroundArg::Auto => border_median(volume, dims),
    };
    fvr_core::prepare::energy_profile(volume, dims, c)
        .map_err(|e| Failure::core("--widths fitted", e))
}

/// The plan of `req` in `opts`' precision, with the kernel width `--widths` asks for over the
/// emission `volumes` (one per spectrum): worst-case, or fitted to each volume's energy profile
/// about its background (`--background`), keeping the widest of the per-volume kernels so that
/// every channel meets the tolerance (each plain view is checked against its spectra's own
/// profiles anyway).
pub fn plan_for_volumes(
    dims: [usize; 3],
    req: &PlanRequest,
    opts: &RenderOpts,
    volumes: &[Vec<f32>],
) -> Result<Plan, Failure> {
    let precision = opts.planned.precision;
    if opts.widths == WidthsArg::WorstCase {
        return plan(dims, req, precision);
    }
    let mut best: Option<Plan> = None;
    for v in volumes {
        let profile = volume_profile(v, dims, opts.background)?;
        let fitted = PlanRequest { profile, ..*req };
        let p = plan(dims, &fitted, precision)?;
        // The widest plan serves every channel: most taps per point (a plan may narrow z, or
        // y and z, by a tap), then the widest x.
        let taps = |q: &Plan| (q.widths().iter().product::<usize>(), q.kernel().width);
        if best.as_ref().is_none_or(|b| taps(&p) > taps(b)) {
            best = Some(p);
        }
    }
    match best {
        Some(p) => Ok(p),
        None => plan(dims, req, precision),
    }
}

/// A planner error in terms of the command line.
pub fn plan_failure(
    dims: [usize; 3],
    req: &PlanRequest,
    precision: Precision,
    e: Error,
) -> Failure {
    let floor = fvr_core::plan::floor_of(precision);
    match e {
        Error::ToleranceUnreachable { requested, best }
            if precision.is_fixed() && requested < floor =>
        {
            // A cued plan's best can be a per-axis figure below the floor: quote it only when
            // it says more than the floor does.
            let best = if best > 1.05 * floor {
                format!(", the best estimate {best:.1e}")
            } else {
                String::new()
            };
            let other = if precision == Precision::Q15 {
                "q31"
            } else {
                "f32"
            };
            Failure::usage(format!(
                "--tolerance {requested:e} cannot be reached in {precision}: its roundoff floor \
                 is {floor:.0e}{best}; raise the tolerance, use --precision {other}, or pass \
                 --best-effort to accept that"
            ))
        }
        Error::ToleranceUnreachable { requested, best } if req.max_extinction > 0.0 => {
            let r = req.max_extinction;
            let n = dims.iter().copied().max().unwrap_or(1) as f64;
            // The core reports a per-axis figure when no width serves an axis's share of
            // the tolerance; it can then be below the tolerance itself, so only a larger one is
            // quoted.
            let best = if best > requested {
                format!(" (the best estimate is {best:.1e})")
            } else {
                " (no kernel width up to 16 taps meets it)".into()
            };
            Failure::usage(format!(
                "--extinction {r}: R N = {:.3} is too strong an exponential cue for \
                 --tolerance {requested:e} in {precision} with this kernel and sigma{best}; \
                 lower R, raise the tolerance, or pass --best-effort",
                r * n
            ))
        }
        Error::ToleranceUnreachable { requested, best } => Failure::usage(format!(
            "--tolerance {requested:e} cannot be reached in {precision} with this kernel and \
             sigma (the best estimate is {best:.1e}); pass --best-effort to accept that"
        )),
        Error::GridTooLarge { needed, max } => {
            let [nx, ny, nz] = dims;
            Failure::usage(format!(
                "the volume ({nx}x{ny}x{nz}) is too large: its padded grid needs an FFT of \
                 length {needed}, above the supported {max}; lower --sigma or crop the volume"
            ))
        }
        e => Failure::core("plan", e),
    }
}

/// The core's background choice.
pub fn background(arg: BackgroundArg) -> Background {
    match arg {
        BackgroundArg::Auto => Background::BorderMedian,
        BackgroundArg::Value(c) => Background::Value(c),
    }
}

/// Prepares the spectrum into a fresh buffer (the scratch is freed before returning).
pub fn prepare(
    plan: &Plan,
    data: &[f32],
    bg: Background,
    progress: Progress,
) -> Result<(Vec<Complex32>, SpectrumMeta), Failure> {
    let zero = Complex32::new(0.0, 0.0);
    let mut spectrum = buffer(plan.spectrum_len(), zero, "spectrum")?;
    let mut scratch = buffer(plan.prepare_scratch_len(), zero, "prepare scratch")?;
    let stage = progress.spinner("preparing the spectrum (3D FFT)");
    let meta = fvr_core::prepare(plan, data, bg, &mut spectrum, &mut scratch)
        .map_err(|e| Failure::core("prepare", e))?
        .meta();
    stage.finish();
    Ok((spectrum, meta))
}

/// One prepared spectrum of format `S`: its data and what rebuilds the [`Spectrum`].
pub type Owned<S> = (Vec<<S as Sample>::Spec>, SpectrumMeta);

/// Prepared spectra of one plan (one per emission volume), in the format of `--precision`.
pub enum Prepared {
    F32(Vec<Owned<f32>>),
    Q31(Vec<Owned<Q31>>),
    Q15(Vec<Owned<Q15>>),
}

impl Prepared {
    /// The background split off each spectrum.
    pub fn backgrounds(&self) -> Vec<f32> {
        match self {
            Prepared::F32(v) => v.iter().map(|p| p.1.background).collect(),
            Prepared::Q31(v) => v.iter().map(|p| p.1.background).collect(),
            Prepared::Q15(v) => v.iter().map(|p| p.1.background).collect(),
        }
    }

    /// Spectra held.
    pub fn len(&self) -> usize {
        match self {
            Prepared::F32(v) => v.len(),
            Prepared::Q31(v) => v.len(),
            Prepared::Q15(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The precision the spectra are in.
    pub fn precision(&self) -> Precision {
        match self {
            Prepared::F32(_) => Precision::F32,
            Prepared::Q31(_) => Precision::Q31,
            Prepared::Q15(_) => Precision::Q15,
        }
    }
}

/// Prepares one spectrum per emission volume in the chosen precision with the chosen backend
/// (for fvr-core one scratch serves them all; each volume is freed once its spectrum exists).
pub fn prepare_all(
    plan: &Plan,
    volumes: Vec<Vec<f32>>,
    bg: Background,
    progress: Progress,
    engine: &PlannedOpts,
) -> Result<Prepared, Failure> {
    let k = volumes.len();
    let what = |i: usize| {
        if k == 1 {
            "preparing the spectrum (3D FFT)".to_string()
        } else {
            format!("preparing spectrum {} of {k} (3D FFT)", i + 1)
        }
    };
    match engine.precision {
        Precision::Q31 => {
            return Ok(Prepared::Q31(prepare_core::<Q31>(
                plan, volumes, bg, progress,
            )?))
        }
        Precision::Q15 => {
            return Ok(Prepared::Q15(prepare_core::<Q15>(
                plan, volumes, bg, progress,
            )?))
        }
        Precision::F32 => {}
    }
    if engine.backend() == Backend::Simd {
        let threads = engine.thread_count();
        let mut out = Vec::with_capacity(k);
        for (i, data) in volumes.into_iter().enumerate() {
            let stage = progress.spinner(&what(i));
            let mut s = fvr_simd::prepare(plan, &data, bg, threads)
                .map_err(|e| Failure::core("prepare", e))?;
            if engine.band == BandArg::Fitted {
                s.record_envelope(threads);
            }
            stage.finish();
            drop(data);
            out.push(s.into_parts());
        }
        return Ok(Prepared::F32(out));
    }
    let mut out = prepare_core::<f32>(plan, volumes, bg, progress)?;
    if engine.band == BandArg::Fitted {
        for o in &mut out {
            record_core_envelope(plan, o)?;
        }
    }
    Ok(Prepared::F32(out))
}

/// Records fvr-core's radial envelope of a prepared f32 spectrum (`--band fitted` on the core
/// backend).
pub fn record_core_envelope(plan: &Plan, owned: &mut Owned<f32>) -> Result<(), Failure> {
    let s = Spectrum::from_meta(plan, &owned.0, owned.1)
        .map_err(|e| Failure::core("prepare", e))?
        .with_recorded_envelope();
    owned.1 = s.meta();
    Ok(())
}

/// fvr-core's `prepare_as` in the format `S`, one spectrum per volume, one scratch for all.
pub fn prepare_core<S: Sample>(
    plan: &Plan,
    volumes: Vec<Vec<f32>>,
    bg: Background,
    progress: Progress,
) -> Result<Vec<Owned<S>>, Failure> {
    let k = volumes.len();
    let mut scratch = buffer(
        plan.prepare_scratch_len_as(S::PRECISION),
        S::SPEC_ZERO,
        "prepare scratch",
    )?;
    let mut out = Vec::with_capacity(k);
    for (i, data) in volumes.into_iter().enumerate() {
        let mut spectrum = buffer(plan.spectrum_len_as(S::PRECISION), S::SPEC_ZERO, "spectrum")?;
        let what = if k == 1 {
            format!("preparing the spectrum (3D FFT, {})", S::PRECISION)
        } else {
            format!(
                "preparing spectrum {} of {k} (3D FFT, {})",
                i + 1,
                S::PRECISION
            )
        };
        let stage = progress.spinner(&what);
        let meta = fvr_core::prepare_as::<S, f32>(plan, &data, bg, &mut spectrum, &mut scratch)
            .map_err(|e| Failure::core("prepare", e))?
            .meta();
        stage.finish();
        drop(data);
        out.push((spectrum, meta));
    }
    Ok(out)
}

/// Views of prepared spectra for the renderer.
pub fn spectra<'a, S: Sample>(
    plan: &'a Plan,
    prepared: &'a [Owned<S>],
) -> Result<Vec<Spectrum<'a, S>>, Failure> {
    prepared
        .iter()
        .map(|(s, m)| Spectrum::from_meta(plan, s, *m).map_err(|e| Failure::core("spectrum", e)))
        .collect()
}

/// The renderer of a command over its prepared spectra: fvr-core's (one thread, a
/// workspace; f32 or fixed point) or fvr-simd's (its own per-thread workspaces, the channels
/// sharing the per-view kernels and per-point setup).
pub enum Engine<'a> {
    /// fvr-core's `render_channels` in f32.
    Core {
        spectra: Vec<Spectrum<'a>>,
        /// The workspace of the largest view.
        workspace: Vec<Complex32>,
    },
    /// fvr-simd's renderer over all channels.
    Simd {
        spectra: Vec<Spectrum<'a>>,
        renderer: Box<fvr_simd::Renderer<'a>>,
    },
    /// fvr-core's fixed-point `render_channels_as` in Q31.
    Q31(Fixed<'a, Q31>),
    /// The same in Q15.
    Q15(Fixed<'a, Q15>),
}

/// fvr-core's fixed-point renderer: spectra, workspace and pixel codes of format `S`.
pub struct Fixed<'a, S: Format> {
    pub spectra: Vec<Spectrum<'a, S>>,
    workspace: Vec<S::Work>,
    pixels: Vec<Vec<S::Pixel>>,
    exponents: Vec<i32>,
}

impl<'a, S: Format> Fixed<'a, S> {
    fn new(
        plan: &'a Plan,
        prepared: &'a [Owned<S>],
        workspace: usize,
        image: usize,
    ) -> Result<Self, Failure> {
        let spectra = spectra::<S>(plan, prepared)?;
        let mut pixels = Vec::with_capacity(spectra.len());
        for _ in 0..spectra.len() {
            pixels.push(buffer(image, S::PIXEL_ZERO, "image")?);
        }
        Ok(Fixed {
            workspace: buffer(workspace, S::WORK_ZERO, "workspace")?,
            exponents: vec![0; spectra.len()],
            spectra,
            pixels,
        })
    }

    /// Renders the frame's pixel codes, then converts them with their block exponents.
    fn render(&mut self, frame: &Frame, views: &mut [&mut [f32]]) -> Result<FrameReport, Error> {
        let n = frame.size.width * frame.size.height;
        if self.pixels.iter().any(|p| p.len() < n) {
            return Err(Error::BufferSize {
                buffer: fvr_core::error::Buffer::Image,
                needed: n,
                got: self.pixels.iter().map(Vec::len).min().unwrap_or(0),
            });
        }
        let refs: Vec<&Spectrum<S>> = self.spectra.iter().collect();
        let mut px: Vec<&mut [S::Pixel]> = self.pixels.iter_mut().map(|p| &mut p[..n]).collect();
        let report = fvr_core::render_channels_as::<S>(
            &refs,
            frame,
            &mut px,
            &mut self.exponents,
            &mut self.workspace,
        )?;
        for ((p, e), v) in self
            .pixels
            .iter()
            .zip(&self.exponents)
            .zip(views.iter_mut())
        {
            fvr_core::pixels_to_f32::<S>(&p[..n], *e, &mut v[..n]);
        }
        Ok(report)
    }
}

impl<'a> Engine<'a> {
    /// The engine `opts` asks for over the `prepared` spectra of `plan`; `workspace` is the
    /// core backend's need (in the precision's elements), `image` the pixels of the largest
    /// frame.
    pub fn new(
        opts: &PlannedOpts,
        plan: &'a Plan,
        prepared: &'a Prepared,
        workspace: usize,
        image: usize,
    ) -> Result<Engine<'a>, Failure> {
        Ok(match prepared {
            Prepared::Q31(p) => Engine::Q31(Fixed::new(plan, p, workspace, image)?),
            Prepared::Q15(p) => Engine::Q15(Fixed::new(plan, p, workspace, image)?),
            Prepared::F32(p) => {
                let spectra = spectra::<f32>(plan, p)?;
                match opts.backend() {
                    Backend::Core => Engine::Core {
                        spectra,
                        workspace: buffer(workspace, Complex32::new(0.0, 0.0), "workspace")?,
                    },
                    Backend::Simd => {
                        let mut renderer = fvr_simd::Renderer::channels(
                            spectra.iter().copied(),
                            opts.thread_count(),
                        )
                        .map_err(|e| Failure::core("renderer", e))?;
                        renderer.set_band(opts.band == BandArg::Fitted);
                        Engine::Simd {
                            spectra,
                            renderer: Box::new(renderer),
                        }
                    }
                }
            }
        })
    }

    /// The plan the spectra were prepared with.
    pub fn dims(&self) -> [usize; 3] {
        match self {
            Engine::Core { spectra, .. } | Engine::Simd { spectra, .. } => spectra[0].plan().dims(),
            Engine::Q31(f) => f.spectra[0].plan().dims(),
            Engine::Q15(f) => f.spectra[0].plan().dims(),
        }
    }

    /// Spectra (channels) rendered per frame.
    pub fn channels(&self) -> usize {
        match self {
            Engine::Core { spectra, .. } | Engine::Simd { spectra, .. } => spectra.len(),
            Engine::Q31(f) => f.spectra.len(),
            Engine::Q15(f) => f.spectra.len(),
        }
    }

    /// Renders `frames` into `images` (image i: frame i of every spectrum, channel c at offset
    /// `c * width * height`). fvr-simd renders them as one batch, each view whole on one of
    /// its threads (`Renderer::render_batch`); the single-thread engines one after the other.
    pub fn render_batch(
        &mut self,
        frames: &[Frame],
        images: &mut [&mut [f32]],
    ) -> Result<Vec<FrameReport>, Error> {
        if let Engine::Simd { renderer, .. } = self {
            return renderer.render_batch(frames, images);
        }
        if images.len() != frames.len() {
            return Err(Error::BufferSize {
                buffer: fvr_core::error::Buffer::Image,
                needed: frames.len(),
                got: images.len(),
            });
        }
        let channels = self.channels();
        let mut reports = Vec::with_capacity(frames.len());
        for (f, img) in frames.iter().zip(images.iter_mut()) {
            let mut views = fvr_simd::render::channel_images(f, img, channels);
            reports.push(self.render(f, &mut views)?);
        }
        Ok(reports)
    }

    /// Renders `frame` of every spectrum into `views` (f32 pixels, one image per spectrum).
    pub fn render(
        &mut self,
        frame: &Frame,
        views: &mut [&mut [f32]],
    ) -> Result<FrameReport, Error> {
        match self {
            Engine::Core { spectra, workspace } => fvr_core::render_channels(
                &spectra.iter().collect::<Vec<_>>(),
                frame,
                views,
                workspace,
            ),
            Engine::Simd { renderer, .. } => renderer.render_channels(frame, views),
            Engine::Q31(f) => f.render(frame, views),
            Engine::Q15(f) => f.render(frame, views),
        }
    }
}

/// Renders one frame of every spectrum into `images` (one per spectrum, each at least
/// width x height), then applies `--normalise`.
pub fn render_frame(
    frame: &Frame,
    look: &Look,
    images: &mut [Vec<f32>],
    engine: &mut Engine,
) -> Result<FrameReport, Failure> {
    let mut views: Vec<&mut [f32]> = images.iter_mut().map(|i| i.as_mut_slice()).collect();
    let report = engine
        .render(frame, &mut views)
        .map_err(|e| render_failure(e, frame))?;
    let dims = engine.dims();
    finish_frame(frame, look, &report, dims, &mut views)?;
    Ok(report)
}

/// Renders `frames` as one batch ([`Engine::render_batch`]) into `images` (image i: frame i
/// of every spectrum, channel c at offset `c * width * height`), then applies `--normalise`
/// to each, as [`render_frame`] does for one frame.
pub fn render_frames(
    frames: &[Frame],
    look: &Look,
    images: &mut [Vec<f32>],
    engine: &mut Engine,
) -> Result<Vec<FrameReport>, Failure> {
    let mut views: Vec<&mut [f32]> = images.iter_mut().map(|i| i.as_mut_slice()).collect();
    let reports = engine
        .render_batch(frames, &mut views)
        .map_err(|e| render_failure(e, &frames[0]))?;
    let (dims, channels) = (engine.dims(), engine.channels());
    for ((frame, report), image) in frames.iter().zip(&reports).zip(views.iter_mut()) {
        let mut chans = fvr_simd::render::channel_images(frame, image, channels);
        finish_frame(frame, look, report, dims, &mut chans)?;
    }
    Ok(reports)
}

/// The CLI's line for a render error of `frame` (its cue names the option to change).
fn render_failure(e: Error, frame: &Frame) -> Failure {
    match e {
        // A plain view is refused only by a kernel fitted to the volume's energy profile
        // (the plan for any volume meets the tolerance on every view by construction).
        Error::ToleranceUnreachable { requested, best } if frame.cue.extinction() == 0.0 => {
            Failure::usage(format!(
                "--widths fitted: this view's estimated error {best:.1e} misses --tolerance \
                 {requested:e} (views are judged by their spectra's own energy profiles, and a \
                 fixed-point prepare records none: the worst case); use --widths worst-case or \
                 pass --best-effort"
            ))
        }
        Error::ToleranceUnreachable { requested, best } => Failure::usage(format!(
            "--extinction {}: this view's estimated error {best:.1e} misses --tolerance \
             {requested:e}; lower R, raise the tolerance, or pass --best-effort",
            frame.cue.extinction()
        )),
        Error::ImageOverflow { row, col } => Failure::usage(format!(
            "--extinction {}: pixel (row {row}, column {col}) overflows f32 (exp(-R t) in \
             front of the centre); lower R",
            frame.cue.extinction()
        )),
        e => Failure::core("render", e),
    }
}

/// `--normalise` on the rendered channel `images` of `frame`, and the check that every pixel
/// is finite.
fn finish_frame(
    frame: &Frame,
    look: &Look,
    report: &FrameReport,
    dims: [usize; 3],
    images: &mut [&mut [f32]],
) -> Result<(), Failure> {
    let n = frame.size.width * frame.size.height;
    if let Some(r) = look.normalise {
        for image in images.iter_mut() {
            fvr_core::cue::paper_normalise(&report.camera, dims, r, &mut image[..n])
                .map_err(|e| Failure::core("--normalise", e))?;
        }
    }
    if images.iter().any(|i| i[..n].iter().any(|v| !v.is_finite())) {
        return Err(Failure::usage(format!(
            "--extinction {}: the image does not fit in f32; lower R",
            frame.cue.extinction()
        )));
    }
    Ok(())
}

/// The median of the border voxels (every index at 0 or n-1), the mean of the two middle ones
/// for an even count: what `Background::BorderMedian` splits off.
pub fn border_median(data: &[f32], dims: [usize; 3]) -> f32 {
    let [nx, ny, nz] = dims;
    let mut v = Vec::new();
    for iz in 0..nz {
        for iy in 0..ny {
            let row = &data[(iz * ny + iy) * nx..][..nx];
            if iz == 0 || iz == nz - 1 || iy == 0 || iy == ny - 1 {
                v.extend_from_slice(row);
            } else {
                v.push(row[0]);
                if nx > 1 {
                    v.push(row[nx - 1]);
                }
            }
        }
    }
    let n = v.len();
    let (_, &mut lower, upper) = v.select_nth_unstable_by((n - 1) / 2, f32::total_cmp);
    if n % 2 == 1 {
        lower
    } else {
        let upper = upper.iter().copied().fold(f32::INFINITY, f32::min);
        0.5 * (lower + upper)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn border_median_matches_the_core() {
        // The core's value is what prepare reports; compare on odd and even border counts.
        for dims in [[5, 4, 3], [4, 4, 4], [1, 1, 1], [7, 1, 2]] {
            let n: usize = dims.iter().product();
            let data: Vec<f32> = (0..n).map(|i| ((i * 7919) % 23) as f32 - 5.0).collect();
            let plan = Plan::new(dims, &PlanRequest::default()).unwrap();
            let (_, c) =
                prepare(&plan, &data, Background::BorderMedian, Progress::new(false)).unwrap();
            assert_eq!(border_median(&data, dims), c.background, "{dims:?}");
        }
    }
}
