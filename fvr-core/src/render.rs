//! One view, end to end: spectrum + [`Frame`] -> per-view kernels -> slice -> image.
//!
//! The frame's cue decides the per-axis kernels (see [`crate::cue`]): the plan's real table
//! for plain views, complex tables for the exponential cue, derivative jets for the linear and
//! Taylor cues. Only what the frame asks for is computed: a plain view does no cue work.
//!
//! [`render`] and [`render_channels`] are the f32 path (every cue, shading). [`render_as`] and
//! [`render_channels_as`] render in any [`Format`] (`f32`, [`Q31`], [`Q15`]): the fixed-point
//! formats support the plain view and the exponential cue (the complex-shifted slice), grey or
//! one image per colour channel, and return each image's block exponent.

use crate::band::{self, Bounds};
use crate::camera::{Camera, ImageSize, View};
use crate::cue::{DepthCue, Light};
use crate::error::{Buffer, Error};
use crate::fixed::{CQ31, Q15, Q31};
use crate::image::{synthesize, synthesize_as, workspace_len_as, PixelOps};
use crate::kernel::fixed::{FixedAxis, FixedWeight, WideAcc, CW15, CW31, W15, W31};
use crate::kernel::view::{ComplexTable, TapValues};
use crate::plan::{Plan, Weights};
pub use crate::plan::{Q15_FLOOR, Q31_FLOOR};
use crate::sample::Sample;
use crate::slice::{
    extract_band, extract_fixed, jet_size, AxisKernel, Jet, JetAxis, JetView, Weight,
};
use crate::spectrum::Spectrum;
use crate::spectrum::{envelope_bin_start, ENVELOPE_BINS};
use num_complex::{Complex32, Complex64};

/// What one image is: where the camera looks, its size, the depth cue and the lighting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// View direction and up hint.
    pub view: View,
    /// Image size.
    pub size: ImageSize,
    /// Depth cue.
    pub cue: DepthCue,
    /// Totsuka-Levoy directional shading, if any.
    pub light: Option<Light>,
}

impl Frame {
    /// A plain (uncued, unshaded) frame.
    pub fn plain(view: View, size: ImageSize) -> Frame {
        Frame {
            view,
            size,
            cue: DepthCue::None,
            light: None,
        }
    }
}

/// What a render did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameReport {
    /// The camera (basis, slice grid).
    pub camera: Camera,
    /// Taps per axis used by the slice.
    pub kernel_width: usize,
    /// The estimated relative L2 error of this image.
    pub estimate: f64,
    /// The radius (cycles per sample, each axis wrapped) past which slice points were left out
    /// ([`crate::band`]); `None` when every point was rendered.
    pub band: Option<f64>,
}

/// Renders `frame` into `image` (row-major, row 0 at the top), using `workspace` (at least
/// `plan.memory_for_view(view, size).workspace` elements).
pub fn render(
    spectrum: &Spectrum,
    frame: &Frame,
    image: &mut [f32],
    workspace: &mut [Complex32],
) -> Result<FrameReport, Error> {
    render_channels(&[spectrum], frame, &mut [image], workspace)
}

/// Renders the same frame of several spectra prepared with one plan (the channels of a colour
/// scene): the per-view kernels are built once and serve every channel.
pub fn render_channels(
    spectra: &[&Spectrum],
    frame: &Frame,
    images: &mut [&mut [f32]],
    workspace: &mut [Complex32],
) -> Result<FrameReport, Error> {
    let (plan, camera) = check_frame(
        spectra,
        frame,
        images.iter().map(|i| i.len()),
        workspace.len(),
    )?;
    let light = match frame.light {
        Some(l) => Some((l, l.unit()?)),
        None => None,
    };
    let dir = camera.dir;
    let mut estimate = view_estimate(spectra.iter().copied(), &DepthCue::None, dir, None);
    let mut kernel_width = plan.kernel().width;
    let mut job = Channels {
        spectra,
        images,
        camera: &camera,
        cue: &frame.cue,
        ambient: light.map_or(1.0, |(l, _)| l.ambient),
        workspace,
        lit: light.is_some(),
        band: None,
    };
    let cue = frame.cue.effective();
    // A kernel fitted to one volume: every view but an exponential one (judged by its own
    // tables below) rests on the plain weights, judged by the spectra's own profiles.
    if !matches!(cue, DepthCue::Exponential { .. }) {
        plan.check_plain_view(estimate)?;
    }
    // Each cue's kernels live in their own (not inlined) function, so a frame's stack holds only
    // what its cue needs (the jets' tables alone take ~70 KB).
    match cue {
        DepthCue::None => {
            estimate = view_estimate(spectra.iter().copied(), &cue, dir, None);
            f32_plain(&mut job, plan, light, dir, estimate)?
        }
        DepthCue::Exponential { extinction: r } => {
            let (width, view) = f32_exponential(&mut job, plan, light, dir, r)?;
            estimate = view;
            kernel_width = width.unwrap_or(kernel_width);
        }
        DepthCue::ExponentialConvolved {
            extinction: r,
            width,
        } => {
            kernel_width = f32_convolved(&mut job, plan, light, dir, r, width)?;
        }
        DepthCue::Linear { average, slope } => {
            f32_linear(&mut job, plan, light, dir, average, slope)?
        }
        DepthCue::Taylor {
            extinction: r,
            order,
        } => f32_taylor(&mut job, plan, light, dir, r, order)?,
    }
    // What a band left out adds its bound (checked against the images made).
    if let Some((_, left_out)) = job.band {
        estimate = libm::sqrt(estimate * estimate + left_out);
    }
    Ok(FrameReport {
        camera,
        kernel_width,
        estimate,
        band: job.band.map(|(rc2, _)| libm::sqrt(rc2)),
    })
}

/// The channels of one frame, sliced and transformed with the same kernels.
struct Channels<'a, 'b, 'c> {
    spectra: &'a [&'a Spectrum<'a>],
    images: &'b mut [&'c mut [f32]],
    camera: &'a Camera,
    cue: &'a DepthCue,
    ambient: f64,
    workspace: &'b mut [Complex32],
    /// Whether the frame is lit (a lit view renders every point).
    lit: bool,
    /// The band kept: its squared radius and the squared relative error bound of what it left
    /// out.
    band: Option<(f64, f64)>,
}

impl Channels<'_, '_, '_> {
    fn run<A>(
        &mut self,
        axes: [&A; 3],
        finish: impl Fn(&<A::W as Weight>::Acc, [f64; 3]) -> Complex32,
    ) -> Result<(), Error>
    where
        A: AxisKernel<Offset = f32>,
        A::W: Weight,
    {
        self.run_band(axes, None, finish)
    }

    /// [`Channels::run`], leaving out the slice points past the band ([`crate::band`]) of the
    /// view's kernel tables `tables` when every channel has an envelope and the frame is unlit
    /// (`budget2`: the squared error the kernel leaves free). The bound of what was left out is
    /// checked against every image made; if one misses, every channel is rendered again whole.
    fn run_band<A>(
        &mut self,
        axes: [&A; 3],
        tables: Option<([&dyn TapValues; 3], f64)>,
        finish: impl Fn(&<A::W as Weight>::Acc, [f64; 3]) -> Complex32,
    ) -> Result<(), Error>
    where
        A: AxisKernel<Offset = f32>,
        A::W: Weight,
    {
        if let Some((t, budget2)) = tables {
            if !self.lit && self.spectra.iter().all(|s| s.envelope().is_some()) {
                if let Some(rc2) = choose_cut(self.spectra, t, self.camera, budget2) {
                    let worst = self.pass(axes, &finish, Some((rc2, t)))?;
                    if worst <= budget2 {
                        self.band = Some((rc2, worst));
                        return Ok(());
                    }
                }
            }
        }
        self.pass(axes, &finish, None).map(|_| ())
    }

    /// Every channel's slice and image, leaving out the points past `band = (rc2, tables)`
    /// if given; returns the largest squared relative error bound of what was left out.
    fn pass<A>(
        &mut self,
        axes: [&A; 3],
        finish: &impl Fn(&<A::W as Weight>::Acc, [f64; 3]) -> Complex32,
        band: Option<(f64, [&dyn TapValues; 3])>,
    ) -> Result<f64, Error>
    where
        A: AxisKernel<Offset = f32>,
        A::W: Weight,
    {
        let camera = self.camera;
        let mut worst = 0.0f64;
        for (spectrum, image) in self.spectra.iter().zip(self.images.iter_mut()) {
            let tail = match band {
                Some((rc2, t)) => {
                    banded_extract(spectrum, camera, axes, finish, self.workspace, rc2, t)?
                }
                None => extract_band(spectrum, camera, axes, finish, self.workspace, None)?,
            };
            let background = (spectrum.background() as f64 * self.ambient) as f32;
            let dims = spectrum.plan().dims();
            synthesize(camera, dims, background, self.cue, self.workspace, image)?;
            crate::image::check_finite(image, camera)?;
            if band.is_some() {
                worst = worst.max(band::left_out_error2(tail, camera, image));
            }
        }
        Ok(worst)
    }
}

/// The band's radius for the channels `spectra` (each with an envelope) under `tables`
/// ([`band::cut_bin`], the largest over the channels), `None` if it leaves nothing out. Not
/// inlined: its bounds (2 KiB per channel) stay off the stack of views without a band.
#[inline(never)]
fn choose_cut(
    spectra: &[&Spectrum],
    tables: [&dyn TapValues; 3],
    camera: &Camera,
    budget2: f64,
) -> Option<f64> {
    let first = spectra
        .iter()
        .filter_map(|s| {
            s.envelope()
                .map(|e| Bounds::new(e, s.plan().grid(), tables))
        })
        .map(|b| band::cut_bin(&b, camera.lu, camera.lv, budget2))
        .max()
        .unwrap_or(ENVELOPE_BINS);
    (first < ENVELOPE_BINS).then(|| envelope_bin_start(first))
}

/// [`extract_band`] past `rc2` with the bounds of `spectrum` under `tables` (not inlined, for
/// the same reason as [`choose_cut`]).
#[inline(never)]
fn banded_extract<A>(
    spectrum: &Spectrum,
    camera: &Camera,
    axes: [&A; 3],
    finish: &impl Fn(&<A::W as Weight>::Acc, [f64; 3]) -> Complex32,
    workspace: &mut [Complex32],
    rc2: f64,
    tables: [&dyn TapValues; 3],
) -> Result<f64, Error>
where
    A: AxisKernel<Offset = f32>,
    A::W: Weight,
{
    match spectrum.envelope() {
        Some(e) => {
            let bounds = Bounds::new(e, spectrum.plan().grid(), tables);
            extract_band(
                spectrum,
                camera,
                axes,
                finish,
                workspace,
                Some((rc2, &bounds)),
            )
        }
        None => extract_band(spectrum, camera, axes, finish, workspace, None),
    }
}

/// Checks a frame against its channels and buffers, in any format: one image per spectrum,
/// every spectrum of one plan, a valid cue, a workspace and images of at least the view's
/// sizes. Returns the plan and the camera.
fn check_frame<'p, S: Sample>(
    spectra: &[&Spectrum<'p, S>],
    frame: &Frame,
    image_lens: impl ExactSizeIterator<Item = usize>,
    workspace: usize,
) -> Result<(&'p Plan, Camera), Error> {
    let Some(first) = spectra.first() else {
        return Err(Error::SpectrumMismatch);
    };
    let plan = first.plan();
    if image_lens.len() != spectra.len()
        || spectra.iter().any(|s| {
            s.plan().dims() != plan.dims()
                || s.plan().grid() != plan.grid()
                || s.plan().kernels() != plan.kernels()
                || s.plan().axis_tables() != plan.axis_tables()
        })
    {
        return Err(Error::SpectrumMismatch);
    }
    frame.cue.validate()?;
    let camera = Camera::new(&frame.view, frame.size, plan.dims())?;
    let needed = workspace_len_as(camera.lu, camera.lv, S::PRECISION);
    if workspace < needed {
        return Err(Error::BufferSize {
            buffer: Buffer::Workspace,
            needed,
            got: workspace,
        });
    }
    let pixels = frame.size.width * frame.size.height;
    for got in image_lens {
        if got < pixels {
            return Err(Error::BufferSize {
                buffer: Buffer::Image,
                needed: pixels,
                got,
            });
        }
    }
    Ok((plan, camera))
}

/// The data-aware estimate of a view, the worst over its channels' energy profiles
/// ([`Plan::frame_estimate`]); every f32 backend reports this.
pub fn view_estimate<'s, 'a: 's>(
    spectra: impl IntoIterator<Item = &'s Spectrum<'a>>,
    cue: &DepthCue,
    dir: [f64; 3],
    exponential: Option<[&dyn TapValues; 3]>,
) -> f64 {
    spectra
        .into_iter()
        .map(|s| s.plan().frame_estimate(s.profile(), cue, dir, exponential))
        .fold(0.0, f64::max)
}

type Lit = Option<(Light, [f64; 3])>;

#[inline(never)]
fn f32_plain(
    job: &mut Channels,
    plan: &Plan,
    light: Lit,
    dir: [f64; 3],
    estimate: f64,
) -> Result<(), Error> {
    let finish = shading(light, dir, 0.0);
    let t = plan.axis_tables();
    let free = band::budget2(plan.tolerance(), estimate);
    job.run_band(t, Some(([t[0], t[1], t[2]], free)), |v, k| finish(*v, k))
}

/// The per-axis tables of an exponentially cued f32 view of `spectra` (channels of one plan)
/// along `dir` (unit) with extinction `r`, and the view's data-aware estimate
/// ([`view_estimate`]). Least-squares weights: [`Plan::exponential_view`] (worst-case or
/// fitted widths, widened while the view's own estimate misses), and a view that still misses
/// is refused. The kernel's own weights have one width: a view beyond the plan's extinction is
/// refused when its estimate misses.
pub fn exponential_tables<'s, 'a: 's>(
    spectra: impl IntoIterator<Item = &'s Spectrum<'a>> + Clone,
    plan: &Plan,
    dir: [f64; 3],
    r: f64,
) -> Result<([ComplexTable; 3], f64), Error> {
    let cue = DepthCue::Exponential { extinction: r };
    let judge = |t: [&dyn TapValues; 3]| view_estimate(spectra.clone(), &cue, dir, Some(t));
    let (axes, estimate) = if plan.weights() == Weights::LeastSquares {
        plan.exponential_view(
            r,
            dir,
            |d, w| plan.least_squares_table(d, w, r * dir[d]),
            judge,
        )?
    } else {
        let fit_target = plan.fit_target();
        let axes = [0, 1, 2].map(|d| plan.exponential_table(d, r * dir[d], fit_target));
        let axes = [axes[0]?, axes[1]?, axes[2]?];
        let e = judge([&axes[0], &axes[1], &axes[2]]);
        (axes, e)
    };
    plan.check_exponential_view(r, estimate)?;
    Ok((axes, estimate))
}

/// Returns the widest axis's taps and the view's estimate.
#[inline(never)]
fn f32_exponential(
    job: &mut Channels,
    plan: &Plan,
    light: Lit,
    dir: [f64; 3],
    r: f64,
) -> Result<(Option<usize>, f64), Error> {
    let (axes, estimate) = exponential_tables(job.spectra.iter().copied(), plan, dir, r)?;
    let finish = shading(light, dir, r);
    let free = band::budget2(plan.tolerance(), estimate);
    let tables: [&dyn TapValues; 3] = [&axes[0], &axes[1], &axes[2]];
    job.run_band(
        [&axes[0], &axes[1], &axes[2]],
        Some((tables, free)),
        |v, k| finish(*v, k),
    )?;
    Ok((axes.iter().map(|a| a.width()).max(), estimate))
}

/// The paper's route; returns the taps per axis it used.
#[inline(never)]
fn f32_convolved(
    job: &mut Channels,
    plan: &Plan,
    light: Lit,
    dir: [f64; 3],
    r: f64,
    width: usize,
) -> Result<usize, Error> {
    let (w, axes) = plan.convolved_tables(dir, r, width)?;
    let finish = shading(light, dir, r);
    job.run([&axes[0], &axes[1], &axes[2]], |v, k| finish(*v, k))?;
    Ok(w)
}

#[inline(never)]
fn f32_linear(
    job: &mut Channels,
    plan: &Plan,
    light: Lit,
    dir: [f64; 3],
    average: f64,
    slope: f64,
) -> Result<(), Error> {
    // Jets in the depth variable: coefficient 1 is the transform of q t.
    let axes = plan.jet_axes(dir, 1.0, 2)?;
    let views = axes.each_ref().map(JetView::<2>);
    let finish = shading_jet(light, dir, |c: &Jet<2>| {
        (
            c.0[0] * average as f32 + c.0[1] * slope as f32,
            c.0[0] * slope as f32,
        )
    });
    job.run([&views[0], &views[1], &views[2]], |v, k| finish(v, k))
}

#[inline(never)]
fn f32_taylor(
    job: &mut Channels,
    plan: &Plan,
    light: Lit,
    dir: [f64; 3],
    r: f64,
    order: usize,
) -> Result<(), Error> {
    // Jets scaled by -R: the Taylor polynomial is the sum of the coefficients, its derivative
    // (for shading) -R times the sum of all but the last.
    let axes = plan.jet_axes(dir, -r, order + 1)?;
    match jet_size(order + 1) {
        2 => taylor_run::<2>(job, &axes, light, dir, r, order),
        3 => taylor_run::<3>(job, &axes, light, dir, r, order),
        5 => taylor_run::<5>(job, &axes, light, dir, r, order),
        _ => taylor_run::<{ crate::slice::JET_LEN }>(job, &axes, light, dir, r, order),
    }
}

/// The Taylor cue on jets of `L > order` coefficients (those past `order` are not read).
fn taylor_run<const L: usize>(
    job: &mut Channels,
    axes: &[JetAxis; 3],
    light: Lit,
    dir: [f64; 3],
    r: f64,
    order: usize,
) -> Result<(), Error> {
    let views = axes.each_ref().map(JetView::<L>);
    let finish = shading_jet(light, dir, |c: &Jet<L>| {
        let mut sum = Complex32::new(0.0, 0.0);
        let mut lower = Complex32::new(0.0, 0.0);
        for m in 0..=order.min(L - 1) {
            sum += c.0[m];
            if m < order {
                lower += c.0[m];
            }
        }
        (sum, lower * (-r) as f32)
    });
    job.run([&views[0], &views[1], &views[2]], |v, k| finish(v, k))
}

/// The per-point multiplier of plain and exponential views: 1, or with shading
/// `ambient + diffuse 2 pi i z.L` at `z = k - i R V / 2 pi`.
fn shading(
    light: Option<(Light, [f64; 3])>,
    dir: [f64; 3],
    r: f64,
) -> impl Fn(Complex32, [f64; 3]) -> Complex32 {
    move |v, k| match light {
        None => v,
        Some((l, unit)) => {
            let kl = k[0] * unit[0] + k[1] * unit[1] + k[2] * unit[2];
            let vl = dir[0] * unit[0] + dir[1] * unit[1] + dir[2] * unit[2];
            // 2 pi i (k - i R V / 2 pi).L = 2 pi i k.L + R V.L
            let m = Complex64::new(
                l.ambient + l.diffuse * r * vl,
                l.diffuse * 2.0 * core::f64::consts::PI * kl,
            );
            v * Complex32::new(m.re as f32, m.im as f32)
        }
    }
}

/// The per-point value of jet cues: `combine` returns (transform of q w, transform of q w');
/// shading adds `diffuse (2 pi i k.L F[q w] - V.L F[q w'])` (integration by parts of
/// `L.grad q w(t)`).
fn shading_jet<const L: usize>(
    light: Option<(Light, [f64; 3])>,
    dir: [f64; 3],
    combine: impl Fn(&Jet<L>) -> (Complex32, Complex32),
) -> impl Fn(&Jet<L>, [f64; 3]) -> Complex32 {
    move |c, k| {
        let (f, fd) = combine(c);
        match light {
            None => f,
            Some((l, unit)) => {
                let kl = k[0] * unit[0] + k[1] * unit[1] + k[2] * unit[2];
                let vl = dir[0] * unit[0] + dir[1] * unit[1] + dir[2] * unit[2];
                let grad = Complex32::new(0.0, (2.0 * core::f64::consts::PI * kl) as f32);
                f * l.ambient as f32 + (f * grad - fd * vl as f32) * l.diffuse as f32
            }
        }
    }
}

/// A plain render of `view` at `size` (no cue, no light).
pub fn render_plain(
    spectrum: &Spectrum,
    view: &View,
    size: ImageSize,
    image: &mut [f32],
    workspace: &mut [Complex32],
) -> Result<Camera, Error> {
    render(spectrum, &Frame::plain(*view, size), image, workspace).map(|r| r.camera)
}

/// A sample format the whole pipeline runs in: `f32`, [`Q31`] or [`Q15`] (sealed). Generic code
/// (a command line's `--precision`) can be written once over `S: Format`.
pub trait Format: PixelOps {
    /// Renders `frame` of every spectrum into `images`, each image's block exponent into
    /// `exponents` (0 for f32). See [`render_channels_as`].
    #[doc(hidden)]
    fn render_frame(
        spectra: &[&Spectrum<Self>],
        frame: &Frame,
        images: &mut [&mut [Self::Pixel]],
        exponents: &mut [i32],
        workspace: &mut [Self::Work],
    ) -> Result<FrameReport, Error>;
}

impl Format for f32 {
    fn render_frame(
        spectra: &[&Spectrum<f32>],
        frame: &Frame,
        images: &mut [&mut [f32]],
        exponents: &mut [i32],
        workspace: &mut [Complex32],
    ) -> Result<FrameReport, Error> {
        if exponents.len() < spectra.len() {
            return Err(Error::SpectrumMismatch);
        }
        let report = render_channels(spectra, frame, images, workspace)?;
        exponents[..spectra.len()].fill(0);
        Ok(report)
    }
}

impl Format for Q31 {
    fn render_frame(
        spectra: &[&Spectrum<Q31>],
        frame: &Frame,
        images: &mut [&mut [Q31]],
        exponents: &mut [i32],
        workspace: &mut [CQ31],
    ) -> Result<FrameReport, Error> {
        render_fixed::<Q31, W31, CW31>(spectra, frame, images, exponents, workspace)
    }
}

impl Format for Q15 {
    fn render_frame(
        spectra: &[&Spectrum<Q15>],
        frame: &Frame,
        images: &mut [&mut [Q15]],
        exponents: &mut [i32],
        workspace: &mut [CQ31],
    ) -> Result<FrameReport, Error> {
        render_fixed::<Q15, W15, CW15>(spectra, frame, images, exponents, workspace)
    }
}

/// One image rendered in some format: what [`render`] reports, and the image's block exponent
/// (pixel code `p` stands for `p * 2^exponent`; 0 for f32).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rendered {
    /// Camera, kernel width, estimate.
    pub report: FrameReport,
    /// The image's block exponent.
    pub exponent: i32,
}

/// Renders `frame` into `image` in the format `S` (`f32`, [`Q31`] or [`Q15`]): `image` holds
/// `width * height` pixels (row 0 at the top), `workspace` at least
/// `plan.memory_for_view_as(view, size, S::PRECISION).workspace` elements.
///
/// Fixed point supports `DepthCue::None` and `DepthCue::Exponential` without a light (other
/// cues and shading are [`Error::Unsupported`]). Use [`pixels_to_f32`] to read the result.
pub fn render_as<S: Format>(
    spectrum: &Spectrum<S>,
    frame: &Frame,
    image: &mut [S::Pixel],
    workspace: &mut [S::Work],
) -> Result<Rendered, Error> {
    let mut exponent = [0i32; 1];
    let report = S::render_frame(&[spectrum], frame, &mut [image], &mut exponent, workspace)?;
    Ok(Rendered {
        report,
        exponent: exponent[0],
    })
}

/// [`render_channels`] in any format: the same frame of several spectra prepared with one plan
/// (the channels of a colour scene), the per-view kernels built once. `exponents[i]` receives
/// image `i`'s block exponent (each channel has its own; see [`pixels_to_f32`]).
pub fn render_channels_as<S: Format>(
    spectra: &[&Spectrum<S>],
    frame: &Frame,
    images: &mut [&mut [S::Pixel]],
    exponents: &mut [i32],
    workspace: &mut [S::Work],
) -> Result<FrameReport, Error> {
    S::render_frame(spectra, frame, images, exponents, workspace)
}

/// Converts pixel codes with their block exponent to f32 values (display, comparison).
pub fn pixels_to_f32<S: Sample>(pixels: &[S::Pixel], exponent: i32, out: &mut [f32]) {
    for (o, p) in out.iter_mut().zip(pixels) {
        *o = S::pixel_to_f32(*p, exponent);
    }
}

/// The a-posteriori roundoff estimate of a fixed-point image adds, in quadrature, the relative
/// errors of each rounding the pipeline makes (`FixedJob::run` measures the data-dependent
/// parts per view):
///
/// - the spectrum's block floating point: each line's rounding is relative to its own scale,
///   so where a slice passes (through the large low-frequency lines) the spectrum carries
///   `BFP_NSR * 2^-B * sqrt(stages)` relative noise, `B` the format's bits and `stages` the
///   radix-2 stages of the three prepare FFTs (the classical BFP noise-to-signal law; the
///   constant measured at 1.4 on 32^3 blobs by rendering the Q15 spectrum through the f32
///   path, 1.8e-4 there, and taken with a margin);
/// - white noise of [`NOISE_LSB`] spectrum LSBs per element through the weights, against the
///   slice's rms: the last rounding alone measured 0.32-0.45 LSB rms against a Q31 spectrum,
///   but the exponential cue's cancelling weights on the sphere-and-slab volume needed 1.34
///   LSB to cover their views (32^3, Q15, 40 views, one exponent for the whole spectrum),
///   hence 2. For Q15, whose lines keep their own exponents, the LSB is the one the slice
///   read ([`crate::slice::FixedSlice::line_lsb`], at most
///   [`crate::slice::LINE_NOISE_SHIFT`] bits finer than the spectrum's): with it the worst
///   error/estimate of the 32^3 sweeps is 0.45 plain and 0.83 cued;
/// - the weights' own quantization ([`crate::kernel::fixed::FixedAxis::quantization`], the
///   worst offset's, summed over the axes, times [`WEIGHT_MARGIN`]): ~2e-4 per axis for
///   15-bit weights, measured to add 5.4e-4 to the axis-aligned Q15 views of 32^3 blobs
///   (every point there shares one offset per axis);
/// - the rounding of the slice and pixel codes (one LSB against their rms);
/// - the plan's kernel part, and Q31's small constant floor (its other roundings).
pub const BFP_NSR: f64 = 2.0;
/// Spectrum LSBs of white noise per element in the a-posteriori estimate (see [`BFP_NSR`]).
pub const NOISE_LSB: f64 = 2.0;
/// Margin on the weights' measured quantization in the a-posteriori estimate (see
/// [`BFP_NSR`]): the quantization is sampled at 65 offsets, not every one.
pub const WEIGHT_MARGIN: f64 = 1.5;

/// The fixed-point renderer: per-view Q tables, integer slice, Q31 image stage.
fn render_fixed<S, WR, WC>(
    spectra: &[&Spectrum<S>],
    frame: &Frame,
    images: &mut [&mut [S::Pixel]],
    exponents: &mut [i32],
    workspace: &mut [CQ31],
) -> Result<FrameReport, Error>
where
    S: PixelOps<Work = CQ31>,
    WR: FixedWeight + Weight<S::Spec>,
    WC: FixedWeight + Weight<S::Spec>,
    <WR as Weight<S::Spec>>::Acc: WideAcc,
    <WC as Weight<S::Spec>>::Acc: WideAcc,
{
    if exponents.len() < spectra.len() {
        return Err(Error::SpectrumMismatch);
    }
    if frame.light.is_some() {
        return Err(Error::Unsupported {
            what: "shading in fixed point",
        });
    }
    let (plan, camera) = check_frame(
        spectra,
        frame,
        images.iter().map(|i| i.len()),
        workspace.len(),
    )?;
    let floor = crate::plan::floor_of(S::PRECISION);
    let dir = camera.dir;
    let fit_target = plan.fit_target();
    // A plan made for this format already carries its floor; another plan's estimate gets it
    // added, grown by the cue's amplification (its weights cancel more than plain ones).
    let same = plan.precision() == S::PRECISION;
    let estimate_of = |planned: f64, amp: f64| -> Result<f64, Error> {
        let e = if same {
            planned
        } else {
            let roundoff = floor * amp.max(1.0);
            libm::sqrt(planned * planned + roundoff * roundoff)
        };
        plan.check_estimate(e)?;
        Ok(e)
    };
    // After the render: the terms of [`BFP_NSR`].
    let fixed_floor = if S::PRECISION == crate::sample::Precision::Q31 {
        floor
    } else {
        0.0
    };
    let stages: f64 = plan.grid().iter().map(|&n| libm::log2(n as f64)).sum();
    let bfp = BFP_NSR * libm::ldexp(libm::sqrt(stages), S::PIXEL_SHIFT - 31);
    let a_posteriori = |kernel: f64, job: &FixedJob<S>| {
        let terms = [
            kernel,
            fixed_floor,
            bfp,
            NOISE_LSB * job.roundoff,
            WEIGHT_MARGIN * job.weights,
            job.store,
            job.pixel,
        ];
        libm::sqrt(terms.iter().map(|t| t * t).sum())
    };
    let mut job = FixedJob::<S> {
        spectra,
        images,
        exponents,
        camera: &camera,
        cue: &frame.cue,
        workspace,
        roundoff: 0.0,
        weights: 0.0,
        store: 0.0,
        pixel: 0.0,
    };
    match frame.cue {
        DepthCue::None => {
            estimate_of(plan.estimate().plain(), 1.0)?;
            // A plan fitted to one volume's profile: judged by the spectra's own (a fixed-point
            // prepare records none, so the worst case: such a plan is refused unless it meets
            // the tolerance anyway or is best effort).
            let own = spectra
                .iter()
                .map(|s| plan.frame_estimate(s.profile(), &DepthCue::None, dir, None))
                .fold(0.0, f64::max);
            plan.check_plain_view(own)?;
            fixed_plain::<S, WR>(&mut job, plan)?;
            Ok(FrameReport {
                camera,
                kernel_width: plan.kernel().width,
                estimate: a_posteriori(plan.estimate().kernel, &job),
                band: None,
            })
        }
        DepthCue::Exponential { extinction: r } => {
            let (planned, kernel, amp) = cue_estimates(plan, r, dir, !same)?;
            estimate_of(planned, amp)?;
            let kernel_width = fixed_exponential::<S, WC>(&mut job, plan, r, dir, fit_target)?;
            Ok(FrameReport {
                camera,
                kernel_width,
                estimate: a_posteriori(kernel, &job),
                band: None,
            })
        }
        _ => Err(Error::Unsupported {
            what: "this depth cue in fixed point (plain and exponential only)",
        }),
    }
}

/// The plan's estimates of a view cued with extinction `r` along `dir`: (the whole estimate,
/// its kernel part, and when `amp` the roundoff amplification, else 1). Out of line: the
/// least-squares work behind them needs stack the rest of a render does not.
#[inline(never)]
fn cue_estimates(plan: &Plan, r: f64, dir: [f64; 3], amp: bool) -> Result<(f64, f64, f64), Error> {
    let (planned, kernel) = if r > plan.max_extinction() {
        let e = plan.exponential_estimate(r, dir)?;
        (e, e)
    } else if r > 0.0 {
        (plan.estimate().cued(), plan.estimate().cue_kernel)
    } else {
        (plan.estimate().plain(), plan.estimate().kernel)
    };
    let a = if !amp || r == 0.0 {
        1.0
    } else if r > plan.max_extinction() {
        plan.exponential_amplification(r, dir)?
    } else {
        plan.estimate().cue_roundoff / plan.floor()
    };
    Ok((planned, kernel, a))
}

/// A plain fixed-point view: the plan's tables in Q format (in a frame of their own, like the
/// cue's, so a render's stack holds only what its cue needs).
#[inline(never)]
fn fixed_plain<S, W>(job: &mut FixedJob<S>, plan: &Plan) -> Result<(), Error>
where
    S: PixelOps<Work = CQ31>,
    W: FixedWeight + Weight<S::Spec>,
    <W as Weight<S::Spec>>::Acc: WideAcc,
{
    let t = plan.axis_tables();
    let (x, y, z) = (
        FixedAxis::<W>::real(t[0])?,
        FixedAxis::<W>::real(t[1])?,
        FixedAxis::<W>::real(t[2])?,
    );
    job.run([&x, &y, &z])
}

/// An exponentially cued fixed-point view: the plan's per-view complex tables in Q format.
/// Returns the widest axis's taps.
#[inline(never)]
fn fixed_exponential<S, W>(
    job: &mut FixedJob<S>,
    plan: &Plan,
    r: f64,
    dir: [f64; 3],
    fit_target: f64,
) -> Result<usize, Error>
where
    S: PixelOps<Work = CQ31>,
    W: FixedWeight + Weight<S::Spec>,
    <W as Weight<S::Spec>>::Acc: WideAcc,
{
    let axis = |d: usize| {
        plan.exponential_table(d, r * dir[d], fit_target)
            .and_then(|t| FixedAxis::<W>::complex(&t))
    };
    let (x, y, z) = (axis(0)?, axis(1)?, axis(2)?);
    job.run([&x, &y, &z])?;
    Ok(x.width().max(y.width()).max(z.width()))
}

/// The relative error the weights' quantization adds to a view. Along the slice the offsets of
/// axis d step by `M_d right_d / Lu` per column and `M_d up_d / Lv` per row (in cells of the
/// padded grid). Where both steps are (near) multiples of `1/q`, `q <= 8`, the slice's points
/// share at most `q` offsets (axis-aligned and coordinate-plane views, slice grids
/// commensurate with the padded grid): that axis's worst offset counts, and such axes add
/// linearly (their errors are coherent over the whole image). Otherwise the offsets sweep the
/// cell and the axis adds its rms over the offsets, in quadrature with the other sweeping ones.
fn weight_quantization<W: FixedWeight>(
    camera: &Camera,
    grid: [usize; 3],
    axes: [&FixedAxis<W>; 3],
) -> f64 {
    // Drift of the offsets across the slice from the nearest q-periodic pattern, in cells.
    let drift = |step: f64, len: usize| {
        (1..=8)
            .map(|q| {
                let s = step * q as f64;
                (s - libm::round(s)).abs() * len as f64
            })
            .fold(f64::INFINITY, f64::min)
    };
    let (mut shared, mut sweeping) = (0.0f64, 0.0f64);
    for (d, axis) in axes.iter().enumerate() {
        let m = grid[d] as f64;
        let su = m * camera.right[d] / camera.lu as f64;
        let sv = m * camera.up[d] / camera.lv as f64;
        // Four cells of drift still leave neighbouring points' offsets close: count them shared.
        if drift(su, camera.lu) < 4.0 && drift(sv, camera.lv) < 4.0 {
            shared += axis.quantization();
        } else {
            sweeping += axis.quantization_rms() * axis.quantization_rms();
        }
    }
    shared + libm::sqrt(sweeping)
}

/// The channels of one fixed-point frame.
struct FixedJob<'a, 'b, 'c, S: Sample> {
    spectra: &'a [&'a Spectrum<'a, S>],
    images: &'b mut [&'c mut [S::Pixel]],
    exponents: &'b mut [i32],
    camera: &'a Camera,
    cue: &'a DepthCue,
    workspace: &'b mut [CQ31],
    /// The largest a-posteriori roundoff estimate over the channels (see `run`).
    roundoff: f64,
    /// The relative error the weights' quantization adds: the axes' in quadrature.
    weights: f64,
    /// The largest relative rounding of the slice codes over the channels: one LSB against
    /// their rms (the slice exponent comes from an a-priori bound, which the exponential cue's
    /// cancelling weights can put far above the values).
    store: f64,
    /// The largest relative rounding of the pixel codes over the channels: one LSB per pixel
    /// (two roundings: the row's, then the image's alignment) against the image's norm.
    pixel: f64,
}

impl<S: PixelOps<Work = CQ31>> FixedJob<'_, '_, '_, S> {
    fn run<W>(&mut self, axes: [&FixedAxis<W>; 3]) -> Result<(), Error>
    where
        W: FixedWeight + Weight<S::Spec>,
        <W as Weight<S::Spec>>::Acc: WideAcc,
    {
        for (i, (spectrum, image)) in self.spectra.iter().zip(self.images.iter_mut()).enumerate() {
            let sliced = extract_fixed(spectrum, self.camera, axes, self.workspace)?;
            let slice_exp = sliced.exponent;
            // The a-posteriori roundoff estimate: white noise of one spectrum LSB per element
            // through the weights (their L2 gain), against the slice's rms (the energy is
            // summed in integers).
            let slice = &self.workspace[..crate::slice::slice_len(self.camera.lu, self.camera.lv)];
            let energy: u128 = slice
                .iter()
                .map(|c| {
                    let (r, i) = (c.re as i128, c.im as i128);
                    (r * r + i * i) as u128
                })
                .sum();
            let rms = libm::ldexp(libm::sqrt(energy as f64 / slice.len() as f64), slice_exp);
            let noise = libm::ldexp(sliced.line_lsb, spectrum.exponent())
                * axes.iter().map(|a| a.l2()).product::<f64>();
            let roundoff = if rms > 0.0 { noise / rms } else { 0.0 };
            self.roundoff = self.roundoff.max(roundoff);
            self.weights = weight_quantization(self.camera, spectrum.plan().grid(), axes);
            // The slice's own rounding to its codes (one LSB against their rms).
            if energy > 0 {
                let store = libm::sqrt(slice.len() as f64 / energy as f64);
                self.store = self.store.max(store);
            }
            let dims = spectrum.plan().dims();
            self.exponents[i] = synthesize_as::<S>(
                self.camera,
                dims,
                spectrum.centre(),
                self.cue,
                slice_exp,
                self.workspace,
                image,
            )?;
            let pixels = self.camera.size.width * self.camera.size.height;
            let energy: u128 = image[..pixels]
                .iter()
                .map(|p| {
                    let c = S::code(*p) as i128;
                    (c * c) as u128
                })
                .sum();
            if energy > 0 {
                self.pixel = self.pixel.max(libm::sqrt(pixels as f64 / energy as f64));
            }
        }
        Ok(())
    }
}
