//! The planner: from a tolerance to padding, kernel width and shape, with an error estimate.
//!
//! In: volume dims `[nx, ny, nz]` and a [`PlanRequest`] (tolerance eps, oversampling sigma,
//! kernel choice). Out: a [`Plan`] holding the padded grid `M_d = pow2 >= sigma n_d`, the
//! kernel table and the estimated relative L2 error of an image.
//!
//! The estimate is measured, not looked up: for each axis the planner evaluates the 1D
//! gridding identity that the renderer relies on,
//!
//! ```text
//! e(u, x) = sum_t phi(s_t) exp(2 pi i s_t x / M) / phi_hat(x / M) - 1,   s_t = w/2 - t - u,
//! ```
//!
//! over offsets u in [0, 1) and positions |x| <= (n-1)/2, with the very table the slice loop
//! uses, and takes the RMS over u of the worst x. The axes add in quadrature, plus an f32
//! roundoff floor. The smallest width whose estimate meets eps wins; the shape parameter is
//! then tuned for that width by a golden-section search on the same estimate.

use crate::camera::{grid_len, Camera, ImageSize, View};
use crate::cue::DepthCue;
use crate::error::Error;
use crate::kernel::deapod::Deapodization;
use crate::kernel::least_squares::AxisSystem;
use crate::kernel::table::{KernelTable, MAX_WIDTH};
use crate::kernel::view::{ComplexTable, TapValues};
use crate::kernel::{KernelFamily, KernelShape};
use crate::sample::Precision;
use crate::spectrum::{EnergyProfile, PROFILE_BINS};
use num_complex::Complex64;

/// The default tolerance (relative L2 error of the image).
pub const DEFAULT_TOLERANCE: f64 = 1e-3;
/// The default oversampling factor.
pub const DEFAULT_SIGMA: f64 = 2.0;
/// The f32 roundoff floor of the whole pipeline, relative L2 (measured; see the README).
pub const F32_FLOOR: f64 = 2.5e-7;
/// The Q31 roundoff floor of a plain view, relative L2 (measured, worst over the fixed-point
/// accuracy tests; see `docs/firmware.md`).
pub const Q31_FLOOR: f64 = 3e-7;
/// The Q15 roundoff floor of a plain view (see [`Q31_FLOOR`]).
pub const Q15_FLOOR: f64 = 7e-4;

/// The roundoff floor of a sample format.
pub const fn floor_of(precision: Precision) -> f64 {
    match precision {
        Precision::F32 => F32_FLOOR,
        Precision::Q31 => Q31_FLOOR,
        Precision::Q15 => Q15_FLOOR,
    }
}

/// Which kernel the planner may use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KernelChoice {
    /// The planner tries every accurate family and keeps the one with the lower estimate.
    Auto,
    /// One family; the planner picks width and shape parameter.
    Family(KernelFamily),
    /// Exactly this kernel (width and shape fixed by the caller).
    Fixed(KernelShape),
    /// Exactly this many taps per axis (2 to [`MAX_WIDTH`]): the planner picks the accurate
    /// family (ES or PSWF) and tunes its shape parameter, as for its own widths; the estimate
    /// says what the width reaches (an error if it misses the tolerance, unless best effort).
    /// The speed-against-error curve of `fvr bench --sweep-width`.
    Width(usize),
}

/// How the per-tap interpolation weights are obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Weights {
    /// Least-squares optimal weights for the kernel's deapodization, per axis and per view
    /// ([`crate::kernel::least_squares`]); about ten times more accurate at the same width.
    LeastSquares,
    /// The kernel's own values (and, for the exponential cue, their analytic continuation).
    Kernel,
}

/// How an exponentially cued view's per-axis widths are chosen (least-squares weights only).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CueWidths {
    /// The worst case over every volume up to the plan's extinction
    /// ([`Plan::exponential_widths`]): data-independent, so rendering stays exactly linear in
    /// the volume, and the tolerance holds for any volume.
    #[default]
    WorstCase,
    /// Fitted per view to the data ([`Plan::exponential_view`]): the narrowest widths, from
    /// the plan's base width up, whose data-aware view estimate meets the tolerance; the
    /// worst-case widths when none does. The planner then keeps the plain views' base width
    /// (when its worst-case widths serve `max_extinction`) instead of widening it for the cue.
    /// Fewer taps on volumes whose energy stays away from the box faces; rendering is then
    /// linear in the volume only to within the tolerance, and the tolerance rests on the
    /// data-aware estimate.
    Fitted,
}

/// Widening steps [`CueWidths::Fitted`] tries before it takes the worst-case widths:
/// each costs up to three table builds and estimates.
pub const FITTED_WIDTH_STEPS: usize = 3;

/// With [`CueWidths::Fitted`] the planner keeps the plain views' base width when the worst
/// cued view there (the fallback of a view that does not fit) costs at most this many times
/// the taps of the cheapest base's.
pub const FITTED_BASE_COST: f64 = 1.5;

/// How [`Plan::exponential_view`] widens a view: up to which widths, which axes, how many
/// steps, and whether to stop once the last step's gain cannot reach the tolerance.
struct Widening {
    cap: [usize; 3],
    axes: [bool; 3],
    steps: usize,
    give_up: bool,
}

/// The three axes' tables at `widths`, built by `table(d, w)`.
fn tables_at<T>(
    table: &mut impl FnMut(usize, usize) -> Result<T, Error>,
    widths: [usize; 3],
) -> Result<[T; 3], Error> {
    Ok([
        table(0, widths[0])?,
        table(1, widths[1])?,
        table(2, widths[2])?,
    ])
}

/// What the caller asks of the planner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanRequest {
    /// Target relative L2 error of each image, in (0, 1).
    pub tolerance: f64,
    /// Oversampling factor: the padded grid is the power of two >= sigma n along each axis.
    /// 1 is allowed only for the classic kernels; otherwise [1.25, 4].
    pub sigma: f64,
    /// Kernel family, or a fixed kernel.
    pub kernel: KernelChoice,
    /// Accept a plan whose estimate misses the tolerance (the best reachable), instead of an
    /// error. The plan's estimate says what was reached.
    pub best_effort: bool,
    /// The strongest exponential depth cue (extinction R per voxel) the plan must serve within
    /// the tolerance; 0 for plain views only. The kernel is chosen for it, since its error grows
    /// with R (DESIGN section 4). Views with a larger R are checked one by one.
    pub max_extinction: f64,
    /// How the interpolation weights are obtained (least squares by default).
    pub weights: Weights,
    /// How exponentially cued views choose their widths (worst case by default).
    pub cue_widths: CueWidths,
    /// Whether the planner may take a tap off the z axis, or off y and z, where the plain
    /// estimate still meets the tolerance ([`Plan::kernels`]; true by default). The linear and
    /// Taylor cues interpolate with the plain widths (their order 0 is the plain view) but their
    /// higher orders need more of the kernel's accuracy than the plain estimate keeps: plan
    /// them with `false`.
    pub narrow_axes: bool,
    /// The energy profile of the volume the plan is for ([`crate::prepare::energy_profile`]),
    /// or `None` (the default) for any volume. With a profile the kernel is the narrowest
    /// whose *data-aware* estimate for that profile meets the tolerance, instead of the worst
    /// case over all volumes: fewer taps when the volume's energy stays off its box faces
    /// (the gridding error is least at the centre). Every view of such a plan that rests on
    /// the plain weights (all but exponentially cued ones, judged by their own tables) is then
    /// judged by its spectra's own data-aware estimate and refused when it misses
    /// ([`Plan::check_plain_view`]), so a spectrum of another volume cannot pass silently.
    pub profile: Option<EnergyProfile>,
}

/// How closely a kernel's or a per-view weight table's polynomial fit must follow the weights
/// it tabulates, for a plan of tolerance `eps`: 2% of it, and not below 2e-8 (f32 coefficients
/// cannot do better). Every table fit of a plan and of its views uses this one rule.
pub fn fit_target(eps: f64) -> f64 {
    (eps * 0.02).max(2e-8)
}

impl Default for PlanRequest {
    fn default() -> Self {
        PlanRequest {
            tolerance: DEFAULT_TOLERANCE,
            sigma: DEFAULT_SIGMA,
            kernel: KernelChoice::Auto,
            best_effort: false,
            max_extinction: 0.0,
            weights: Weights::LeastSquares,
            cue_widths: CueWidths::WorstCase,
            narrow_axes: true,
            profile: None,
        }
    }
}

impl PlanRequest {
    /// The default request with tolerance `eps`.
    pub fn tolerance(eps: f64) -> PlanRequest {
        PlanRequest {
            tolerance: eps,
            ..PlanRequest::default()
        }
    }
}

/// The planner's estimate of the relative L2 error of an image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorEstimate {
    /// Kernel (aliasing and truncation) error of a plain view, measured on the three axes.
    pub kernel: f64,
    /// f32 roundoff floor of a plain view.
    pub roundoff: f64,
    /// Kernel error of an exponentially cued view at the plan's `max_extinction`, worst over
    /// view directions (equal to `kernel` when that is 0).
    pub cue_kernel: f64,
    /// f32 roundoff of that cued view (its complex weights cancel more).
    pub cue_roundoff: f64,
}

impl ErrorEstimate {
    /// The worse of a plain view and a view cued at `max_extinction`, kernel and roundoff added
    /// in quadrature.
    pub fn total(&self) -> f64 {
        self.plain().max(self.cued())
    }

    /// A plain view's estimate.
    pub fn plain(&self) -> f64 {
        libm::sqrt(self.kernel * self.kernel + self.roundoff * self.roundoff)
    }

    /// An exponentially cued view's estimate at the plan's `max_extinction`.
    pub fn cued(&self) -> f64 {
        libm::sqrt(self.cue_kernel * self.cue_kernel + self.cue_roundoff * self.cue_roundoff)
    }
}

/// Exact buffer sizes for a configuration, in elements and bytes. The element types are the
/// sample format's ([`crate::Sample`]): f32 `Complex32` / `f32`; Q31 `CQ31` / `Q31`; Q15 `CQ15`
/// spectrum and prepare scratch, `CQ31` workspace, `Q15` image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Memory {
    /// Spectrum length in complex elements (Q15: with its line shifts,
    /// [`Plan::spectrum_len_as`]).
    pub spectrum: usize,
    /// Scratch for `prepare`, in complex (spectrum) elements.
    pub prepare_scratch: usize,
    /// Per-view workspace for `render`, in complex (workspace) elements.
    pub workspace: usize,
    /// Image length in pixels.
    pub image: usize,
    /// The sample format the sizes are for.
    pub precision: Precision,
}

impl Memory {
    /// The sizes of `dims` at oversampling `sigma` for images of `size` (any view) in
    /// `precision`, in `const` context (what [`Plan::memory_as`] returns for that plan).
    pub const fn of(dims: [usize; 3], sigma: f64, size: ImageSize, precision: Precision) -> Memory {
        Memory {
            spectrum: spectrum_len_in(dims, sigma, precision),
            prepare_scratch: prepare_scratch_len_in(dims, sigma, precision),
            workspace: workspace_len_in(dims, size, precision),
            image: size.width * size.height,
            precision,
        }
    }
    /// Bytes of the spectrum.
    pub const fn spectrum_bytes(&self) -> usize {
        self.spectrum * self.precision.spectrum_element_bytes()
    }
    /// Bytes of the prepare scratch.
    pub const fn prepare_scratch_bytes(&self) -> usize {
        self.prepare_scratch * self.precision.spectrum_element_bytes()
    }
    /// Bytes of the render workspace.
    pub const fn workspace_bytes(&self) -> usize {
        self.workspace * self.precision.workspace_element_bytes()
    }
    /// Bytes of the image.
    pub const fn image_bytes(&self) -> usize {
        self.image * self.precision.pixel_bytes()
    }
    /// Everything at once (prepare scratch and render workspace are needed at different times
    /// but are counted separately here).
    pub const fn total_bytes(&self) -> usize {
        self.spectrum_bytes()
            + self.prepare_scratch_bytes()
            + self.workspace_bytes()
            + self.image_bytes()
    }
    /// What rendering needs once the spectrum is prepared: spectrum, workspace and image
    /// (the prepare scratch can be reused or dropped).
    pub const fn render_bytes(&self) -> usize {
        self.spectrum_bytes() + self.workspace_bytes() + self.image_bytes()
    }
}

/// Everything fixed for a volume before its spectrum is prepared.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    dims: [usize; 3],
    grid: [usize; 3],
    shape: KernelShape,
    table: KernelTable,
    /// Per axis: the kernel its weights and deapodization come from (`shape` on every axis
    /// unless the planner narrowed some, [`Plan::kernels`]).
    shapes: [KernelShape; 3],
    /// Per axis: the deapodization prepare divides that axis by, from `shapes[d]`.
    deapods: [Deapodization; 3],
    weights: Weights,
    cue_widths: CueWidths,
    axis_tables: [KernelTable; 3],
    /// Least-squares weights only: per axis, the largest |R V_d| each width serves within the
    /// per-axis share of the tolerance (0 where a width was not examined).
    cue_reach: [[f64; MAX_WIDTH + 1]; 3],
    /// The share of the tolerance each cued axis may use.
    cue_share: f64,
    /// The plain weights' errors per axis, kept for the data-aware per-view estimate.
    plain_errors: [AxisError; 3],
    /// The energy profile the kernel was chosen for ([`PlanRequest::profile`]).
    profile: Option<EnergyProfile>,

    estimate: ErrorEstimate,
    tolerance: f64,
    max_extinction: f64,
    best_effort: bool,
    /// The roundoff floor of the format the plan is for.
    floor: f64,
    precision: Precision,
}

/// Columns stored per row of the Hermitian half spectrum.
pub(crate) const fn half_len(mx: usize) -> usize {
    mx / 2 + 1
}

impl Plan {
    /// Plans for a volume of `dims = [nx, ny, nz]` rendered in f32.
    pub fn new(dims: [usize; 3], request: &PlanRequest) -> Result<Plan, Error> {
        Plan::new_as(dims, request, Precision::F32)
    }

    /// Plans for a volume rendered in `precision`: the estimates carry that format's roundoff
    /// floor ([`floor_of`]), so the kernel is chosen to leave room for it and a tolerance below
    /// the floor is [`Error::ToleranceUnreachable`] (unless best effort). Any plan can serve
    /// any format; this one's estimates are right for `precision`.
    pub fn new_as(
        dims: [usize; 3],
        request: &PlanRequest,
        precision: Precision,
    ) -> Result<Plan, Error> {
        let floor = floor_of(precision);
        let eps = request.tolerance;
        if !(eps.is_finite() && eps > 0.0 && eps < 1.0) {
            return Err(Error::InvalidTolerance(eps));
        }
        if dims.contains(&0) {
            return Err(Error::InvalidDims { dims });
        }
        let classic = match request.kernel {
            KernelChoice::Family(f) => f.is_classic(),
            KernelChoice::Fixed(s) => s.family.is_classic(),
            KernelChoice::Auto | KernelChoice::Width(_) => false,
        };
        let sigma = request.sigma;
        let sigma_ok = sigma.is_finite() && ((1.25..=4.0).contains(&sigma) || sigma == 1.0);
        if !sigma_ok || (sigma == 1.0 && !classic) {
            return Err(Error::InvalidSigma(sigma));
        }
        let mut grid = [0usize; 3];
        for d in 0..3 {
            grid[d] = grid_len_for(dims[d], sigma);
            if grid[d] == 0 {
                let want = sigma * dims[d] as f64;
                return Err(Error::GridTooLarge {
                    needed: if want < usize::MAX as f64 {
                        libm::ceil(want) as usize
                    } else {
                        usize::MAX
                    },
                    max: crate::fft::MAX_LEN,
                });
            }
        }
        let spectrum_len = half_len(grid[0])
            .checked_mul(grid[1])
            .and_then(|v| v.checked_mul(grid[2]));
        if spectrum_len.is_none() {
            return Err(Error::InvalidDims { dims });
        }
        let r_max = request.max_extinction;
        if !(r_max.is_finite() && r_max >= 0.0) {
            return Err(Error::InvalidCue);
        }
        let weights = if classic {
            Weights::Kernel
        } else {
            request.weights
        };
        let candidate = |shape: KernelShape| -> Result<Plan, Error> {
            let fit_target = fit_target(eps);
            let (table, _) = KernelTable::fit_to(&shape, fit_target)?;
            let deapod = if shape.family.is_classic() {
                Deapodization::none()
            } else {
                Deapodization::new(&table.transform())
            };
            let mut axis_tables = [table; 3];
            if weights == Weights::LeastSquares {
                for d in 0..3 {
                    axis_tables[d] =
                        match (0..d).find(|&e| dims[e] == dims[d] && grid[e] == grid[d]) {
                            Some(same) => axis_tables[same],
                            None => {
                                // Least squares wins by about ten times wherever an axis has more
                                // samples than taps; on tiny axes (a handful of samples) the kernel's
                                // own weights can be better, so keep whichever measures better.
                                let ls = AxisSystem::new(shape.width, dims[d], grid[d], &deapod)?
                                    .real_table(table.degree(), fit_target);
                                let error = |t: &KernelTable| {
                                    axis_error_of(
                                        t.width(),
                                        |tap, u| Complex64::new(t.value(tap, u), 0.0),
                                        &deapod,
                                        dims[d],
                                        grid[d],
                                        |_| 1.0,
                                    )
                                    .worst()
                                };
                                if error(&ls) <= error(&table) {
                                    ls
                                } else {
                                    table
                                }
                            }
                        };
                }
            }
            let mut plan = Plan {
                dims,
                grid,
                shape,
                table,
                shapes: [shape; 3],
                deapods: [deapod; 3],
                weights,
                cue_widths: request.cue_widths,
                axis_tables,
                cue_reach: [[0.0; MAX_WIDTH + 1]; 3],
                cue_share: 1.0 / 3.0,
                plain_errors: [AxisError::default(); 3],
                profile: request.profile,
                estimate: ErrorEstimate {
                    kernel: 0.0,
                    roundoff: 0.0,
                    cue_kernel: 0.0,
                    cue_roundoff: 0.0,
                },
                tolerance: eps,
                max_extinction: r_max,
                best_effort: request.best_effort,
                floor,
                precision,
            };
            plan.plain_errors = plan.plain_axis_errors();
            plan.estimate = plan.estimate_errors()?;
            if weights == Weights::Kernel && r_max > 0.0 {
                // The continued kernel has phi's width: the cue constrains the search.
                plan.estimate_cue(fit_target)?;
            }
            Ok(plan)
        };
        let plan = match request.kernel {
            KernelChoice::Fixed(shape) => candidate(shape)?,
            KernelChoice::Width(width) => {
                if !(2..=MAX_WIDTH).contains(&width) {
                    return Err(Error::InvalidKernel);
                }
                let beta0 = default_beta(width, sigma_eff(dims, grid));
                let mut best: Option<Plan> = None;
                for family in [KernelFamily::ExpSemicircle, KernelFamily::Prolate] {
                    let p = tune_beta(family, width, beta0, &candidate)?;
                    if best.is_none_or(|b| p.estimate.total() < b.estimate.total()) {
                        best = Some(p);
                    }
                }
                best.ok_or(Error::InvalidKernel)?
            }
            KernelChoice::Family(family) => search(family, eps, sigma_eff(dims, grid), &candidate)?,
            KernelChoice::Auto => {
                let mut best: Option<Plan> = None;
                for family in [KernelFamily::ExpSemicircle, KernelFamily::Prolate] {
                    if let Ok(p) = search(family, eps, sigma_eff(dims, grid), &candidate) {
                        if best.is_none_or(|b| better(&p, &b, eps)) {
                            best = Some(p);
                        }
                    }
                }
                best.ok_or(Error::InvalidKernel)?
            }
        };
        let mut plan = plan;
        let fixed = matches!(
            request.kernel,
            KernelChoice::Fixed(_) | KernelChoice::Width(_)
        );
        let cued = plan.weights == Weights::LeastSquares && r_max > 0.0;
        if cued && fixed {
            plan = plan.with_cue_widths()?;
        } else if cued {
            // A wider base kernel costs plain views taps but lets cued ones widen less: keep the
            // base width whose worst cued view (along an axis, or the diagonal) is cheapest.
            let mut best: Option<(usize, Plan)> = None;
            let mut plain_base: Option<(usize, Plan)> = None;
            let base = plan.shape;
            for width in base.width..=MAX_WIDTH {
                // A wider base costs at least width^3 taps per cued view: stop once that is no
                // cheaper than the best found.
                if best
                    .as_ref()
                    .is_some_and(|(c, _)| width * width * width >= *c)
                {
                    break;
                }
                let trial = if width == base.width {
                    plan
                } else {
                    tune_beta(
                        base.family,
                        width,
                        default_beta(width, sigma_eff(dims, grid)),
                        &candidate,
                    )?
                };
                if trial.estimate.plain() > eps {
                    continue;
                }
                let Ok(trial) = trial.with_cue_widths() else {
                    continue;
                };
                if trial.estimate.cued() > eps {
                    continue;
                }
                let cost = trial.worst_cued_taps();
                if width == base.width {
                    plain_base = Some((cost, trial));
                }
                if best.as_ref().is_none_or(|(c, _)| cost < *c) {
                    best = Some((cost, trial));
                }
            }
            // Fitted widths start each cued view at the base width: they keep the plain views'
            // base unless its worst case (the fallback) costs much more than the best base's.
            let fitted = request.cue_widths == CueWidths::Fitted;
            plan = match (best, plain_base) {
                (Some((c, _)), Some((cp, p)))
                    if fitted && cp as f64 <= FITTED_BASE_COST * c as f64 =>
                {
                    p
                }
                (Some((_, p)), _) => p,
                (None, _) => plan.with_cue_widths()?,
            };
        }
        // A tap fewer on y and z where the tolerance allows it: a plain plan's taps per point are
        // wx wy wz, and a narrower x axis would not load fewer vectors (rows of 8 taps are one
        // f32x16 whatever their count from 5 up). Cued plans keep one width, chosen above for
        // their cued views' cost.
        let narrowable = request.narrow_axes
            && !fixed
            && !cued
            && plan.weights == Weights::LeastSquares
            && !plan.shape.family.is_classic()
            && plan.shape.width >= 4
            && plan.estimate.total() <= eps;
        if narrowable {
            plan = plan.narrowest(eps, &candidate)?;
        }
        let total = plan.estimate.total();
        // Best effort accepts a large error, never an unbounded one (exp(R N / 2) past f32).
        if (total > eps && !request.best_effort) || !total.is_finite() {
            return Err(Error::ToleranceUnreachable {
                requested: eps,
                best: total,
            });
        }
        Ok(plan)
    }

    /// Volume dims `[nx, ny, nz]`.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }
    /// Padded grid `[Mx, My, Mz]` (powers of two).
    pub fn grid(&self) -> [usize; 3] {
        self.grid
    }
    /// The smallest effective oversampling `M_d / n_d` over the axes.
    pub fn sigma(&self) -> f64 {
        sigma_eff(self.dims, self.grid)
    }
    /// The kernel chosen: the x axis's, and the widest (see [`Plan::kernels`]).
    pub fn kernel(&self) -> KernelShape {
        self.shape
    }
    /// The kernel of each axis (x, y, z): [`Plan::kernel`] on every axis, unless the planner
    /// narrowed the y or z axis by a tap where the tolerance allows it (plain plans with
    /// least-squares weights; each narrowed axis with its own tuned shape and deapodization).
    pub fn kernels(&self) -> [KernelShape; 3] {
        self.shapes
    }
    /// Taps per axis of a plain view (x, y, z).
    pub fn widths(&self) -> [usize; 3] {
        self.shapes.map(|s| s.width)
    }
    /// The kernel ([`Plan::kernel`], the x axis's) as the slice loop evaluates it; each axis's
    /// own weights are [`Plan::axis_tables`].
    pub fn table(&self) -> &KernelTable {
        &self.table
    }
    /// Whether the volume is divided by the kernel's transform (false for classic kernels).
    pub fn deapodize(&self) -> bool {
        !self.shape.family.is_classic()
    }
    /// The estimated relative L2 error of an image.
    pub fn estimate(&self) -> ErrorEstimate {
        self.estimate
    }
    /// The tolerance asked for.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }
    /// The fit of this plan's tables ([`fit_target`] of its tolerance).
    pub fn fit_target(&self) -> f64 {
        fit_target(self.tolerance)
    }
    /// The strongest exponential cue the plan was chosen for.
    pub fn max_extinction(&self) -> f64 {
        self.max_extinction
    }
    /// Whether estimates above the tolerance are accepted.
    pub fn best_effort(&self) -> bool {
        self.best_effort
    }

    /// The estimated error of one exponentially cued view along `dir` (unit) with extinction
    /// `r`: what a view beyond `max_extinction` is checked with.
    pub fn exponential_estimate(&self, r: f64, dir: [f64; 3]) -> Result<f64, Error> {
        let fit_target = self.fit_target();
        let mut shifted = [AxisError::default(); 3];
        let mut plain = [AxisError::default(); 3];
        for d in 0..3 {
            plain[d] = self.axis_error(d);
            shifted[d] = self.shifted_axis_error(d, r * dir[d], fit_target)?;
        }
        let along = projection_axes(dir, self.dims);
        let kernel = combine_oblique(&shifted).max(combine_aligned(&shifted, along));
        let roundoff = self.floor * amplification(&shifted, &plain);
        Ok(libm::sqrt(kernel * kernel + roundoff * roundoff))
    }

    /// How much more the roundoff of a view cued with extinction `r` along `dir` is amplified
    /// than a plain view's (the cued weights cancel more): the factor the f32 floor of
    /// [`Plan::exponential_estimate`] carries, and the fixed-point renderer scales its floors
    /// with. For `r <= max_extinction` the plan's worst case is
    /// `estimate().cue_roundoff / floor`.
    pub fn exponential_amplification(&self, r: f64, dir: [f64; 3]) -> Result<f64, Error> {
        let fit_target = self.fit_target();
        let mut shifted = [AxisError::default(); 3];
        let mut plain = [AxisError::default(); 3];
        for d in 0..3 {
            plain[d] = self.axis_error(d);
            shifted[d] = self.shifted_axis_error(d, r * dir[d], fit_target)?;
        }
        Ok(amplification(&shifted, &plain))
    }

    /// The sample format the plan's estimates are for ([`Plan::new_as`]).
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// The roundoff floor in the plan's estimates (its format's).
    pub fn floor(&self) -> f64 {
        self.floor
    }

    /// The deapodization the spectrum is prepared with along axis `d` (x, y, z).
    pub fn deapodization(&self, d: usize) -> &Deapodization {
        &self.deapods[d.min(2)]
    }

    /// How the interpolation weights are obtained.
    pub fn weights(&self) -> Weights {
        self.weights
    }

    /// How exponentially cued views choose their widths.
    pub fn cue_widths(&self) -> CueWidths {
        self.cue_widths
    }

    /// The plain interpolation weights of each axis (x, y, z), as the slice loop evaluates them.
    pub fn axis_tables(&self) -> [&KernelTable; 3] {
        [
            &self.axis_tables[0],
            &self.axis_tables[1],
            &self.axis_tables[2],
        ]
    }

    /// The exponential cue's weights of axis `d` for the extinction component `a = R V_d`: least
    /// squares for the target `exp(-a x)`, or the kernel continued to the shifted frequency.
    pub fn exponential_table(
        &self,
        d: usize,
        a: f64,
        fit_target: f64,
    ) -> Result<ComplexTable, Error> {
        let d = d.min(2);
        match self.weights {
            Weights::LeastSquares => {
                let width = self.cue_axis_width(d, a, fit_target)?;
                self.least_squares_table(d, width, a)
            }
            Weights::Kernel => {
                let delta = self.grid[d] as f64 * a / (2.0 * core::f64::consts::PI);
                Ok(ComplexTable::continued(
                    &self.shapes[d],
                    delta,
                    self.table.degree(),
                    fit_target,
                )?
                .0)
            }
        }
    }

    /// The paper's route to the exponential cue (`DepthCue::ExponentialConvolved`): per axis the
    /// interpolation filter convolved with the depth kernel, `H' = B * H`, `width` taps (0: the
    /// plan's width + 4). Returns the width used and the three tables.
    pub fn convolved_tables(
        &self,
        dir: [f64; 3],
        r: f64,
        width: usize,
    ) -> Result<(usize, [ComplexTable; 3]), Error> {
        let w = if width == 0 {
            (self.shape.width + 4).min(MAX_WIDTH)
        } else {
            width
        };
        let fit_target = self.fit_target();
        let axes = [0, 1, 2].map(|d| {
            // H is each axis's own kernel: a narrowed axis is deapodized by its own.
            let own = if self.shapes[d] == self.shape {
                self.table
            } else {
                KernelTable::fit_to(&self.shapes[d], fit_target)?.0
            };
            ComplexTable::convolved(
                &own,
                r * dir[d],
                self.dims[d],
                self.grid[d],
                w,
                own.degree(),
                fit_target,
            )
        });
        Ok((w, [axes[0]?.0, axes[1]?.0, axes[2]?.0]))
    }

    /// `Err(ToleranceUnreachable)` when a view's `estimate` misses the tolerance and the plan
    /// was not made with `best_effort`, or is unbounded (NaN or infinite, whatever the plan):
    /// the rule every renderer applies to a view it judges.
    pub fn check_estimate(&self, estimate: f64) -> Result<(), Error> {
        let unbounded = !estimate.is_finite();
        if (estimate > self.tolerance && !self.best_effort) || unbounded {
            return Err(Error::ToleranceUnreachable {
                requested: self.tolerance,
                best: estimate,
            });
        }
        Ok(())
    }

    /// [`Plan::check_estimate`] for a plain view's data-aware `estimate`, for a plan made for
    /// one volume's energy profile ([`PlanRequest::profile`]): its kernel meets the tolerance
    /// for that volume, so a spectrum whose own profile misses is refused. A plan for any
    /// volume meets it by construction (its estimate is the worst case): nothing to check.
    pub fn check_plain_view(&self, estimate: f64) -> Result<(), Error> {
        if self.profile.is_some() {
            self.check_estimate(estimate)?;
        }
        Ok(())
    }

    /// The energy profile the plan's kernel was chosen for, if any ([`PlanRequest::profile`]).
    pub fn profile(&self) -> Option<&EnergyProfile> {
        self.profile.as_ref()
    }

    /// [`Plan::check_estimate`] for an exponentially cued view with extinction `r`: every
    /// view with least-squares weights (widened by [`Plan::exponential_view`] until its own
    /// estimate meets the tolerance, so one that still misses cannot), and with the kernel's own
    /// weights (one width) a view beyond the plan's extinction.
    pub fn check_exponential_view(&self, r: f64, estimate: f64) -> Result<(), Error> {
        if self.weights == Weights::LeastSquares || r > self.max_extinction {
            self.check_estimate(estimate)?;
        }
        Ok(())
    }

    /// The jet axes of a view along `dir` (linear and Taylor cues): the jet variable e stands
    /// for `scale * t`, `t = V.x`, so axis d carries `exp(e scale V_d x_d)`, `len` orders.
    pub fn jet_axes(
        &self,
        dir: [f64; 3],
        scale: f64,
        len: usize,
    ) -> Result<[crate::slice::JetAxis; 3], Error> {
        let t = [0, 1, 2].map(|d| self.jet_tables(d, scale * dir[d], len));
        Ok([
            crate::slice::JetAxis::new(t[0]?, len),
            crate::slice::JetAxis::new(t[1]?, len),
            crate::slice::JetAxis::new(t[2]?, len),
        ])
    }

    /// Taps of axis `d` for jets of `len` coefficients (least-squares weights): the plain
    /// view's width for order 0 alone (so it is the plain view), the plan's full width when
    /// higher orders contribute (their weights need more taps than a narrowed axis keeps: the
    /// linear cue measured 1.28e-3 at a 1e-3 tolerance on a plan narrowed to [4,4,3]).
    pub fn jet_width(&self, d: usize, len: usize) -> usize {
        if len > 1 {
            self.shape.width
        } else {
            self.shapes[d.min(2)].width
        }
    }

    /// The linear and Taylor cues' weights for axis `d`: the jet coefficients `(kappa x)^m / m!`
    /// of the depth weight `exp(kappa x_d)`, `m = 0..len`, by least squares or from the
    /// kernel's derivatives (`phi^(m)(s) / m!` times `(i M kappa / 2 pi)^m`).
    pub fn jet_tables(
        &self,
        d: usize,
        kappa: f64,
        len: usize,
    ) -> Result<[ComplexTable; crate::slice::JET_LEN], Error> {
        let d = d.min(2);
        let len = len.clamp(1, crate::slice::JET_LEN);
        let fit_target = self.fit_target();
        let blank = ComplexTable::scaled(&self.table, Complex64::new(0.0, 0.0));
        let mut out = [blank; crate::slice::JET_LEN];
        match self.weights {
            Weights::LeastSquares => {
                let sys = AxisSystem::new(
                    self.jet_width(d, len),
                    self.dims[d],
                    self.grid[d],
                    &self.deapods[d],
                )?;
                for (m, t) in out.iter_mut().enumerate().take(len) {
                    *t = sys.jet_table(kappa, m, self.table.degree(), fit_target)?;
                }
            }
            Weights::Kernel => {
                let tables = crate::kernel::view::DerivativeTables::new(
                    &self.shapes[d],
                    len,
                    self.table.degree() + 2,
                )?;
                let mu = Complex64::new(
                    0.0,
                    self.grid[d] as f64 * kappa / (2.0 * core::f64::consts::PI),
                );
                let mut power = Complex64::new(1.0, 0.0);
                for (m, t) in out.iter_mut().enumerate().take(len) {
                    *t = ComplexTable::scaled(tables.table(m), power);
                    power *= mu;
                }
            }
        }
        Ok(out)
    }

    /// Axis d's least-squares table of the exponential cue `exp(-a x_d)` at `width` taps.
    pub fn least_squares_table(
        &self,
        d: usize,
        width: usize,
        a: f64,
    ) -> Result<ComplexTable, Error> {
        let d = d.min(2);
        let fit_target = self.fit_target();
        AxisSystem::new(width, self.dims[d], self.grid[d], &self.deapods[d])?.complex_table(
            a,
            self.table.degree(),
            fit_target,
        )
    }

    /// The per-axis share of the tolerance a cued axis may use: its plain error, or a third of
    /// the kernel budget if that is larger (the three axes' errors add at worst linearly).
    fn axis_budget(&self, d: usize) -> f64 {
        let plain = self.axis_error(d);
        let cue_floor = self.floor * 2.0;
        let budget = libm::sqrt((self.tolerance * self.tolerance - cue_floor * cue_floor).max(0.0));
        plain.worst().max(budget * self.cue_share)
    }

    /// The width axis `d` needs for the extinction component `a` (least-squares weights): from
    /// the plan's reach table when `a` is within it, else by trying widths one by one.
    fn cue_axis_width(&self, d: usize, a: f64, fit_target: f64) -> Result<usize, Error> {
        let a = libm::fabs(a);
        let base = self.shapes[d].width;
        if a == 0.0 {
            return Ok(base);
        }
        if let Some(w) = (base..=MAX_WIDTH).find(|&w| self.cue_reach[d][w] >= a) {
            return Ok(w);
        }
        let budget = self.axis_budget(d);
        let _ = fit_target;
        for w in base..=MAX_WIDTH {
            if self.shifted_error_at(d, w, a)?.worst() <= budget {
                return Ok(w);
            }
        }
        if self.best_effort {
            Ok(MAX_WIDTH)
        } else {
            Err(Error::ToleranceUnreachable {
                requested: self.tolerance,
                best: self.shifted_error_at(d, MAX_WIDTH, a)?.worst() * 3.0,
            })
        }
    }

    fn shifted_error_at(&self, d: usize, width: usize, a: f64) -> Result<AxisError, Error> {
        let table = self.least_squares_table(d, width, a)?;
        Ok(axis_error_of(
            table.width(),
            |t, u| table.value(t, u),
            &self.deapods[d],
            self.dims[d],
            self.grid[d],
            |x| libm::exp(-a * x),
        ))
    }

    /// Taps per slice point of the costliest view cued at `max_extinction` (along an axis or
    /// the diagonal).
    fn worst_cued_taps(&self) -> usize {
        let r = self.max_extinction;
        let d = 1.0 / libm::sqrt(3.0);
        let dirs = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [d, d, d]];
        dirs.iter()
            .map(|&dir| {
                self.exponential_widths(r, dir)
                    .map_or(usize::MAX, |w| w[0] * w[1] * w[2])
            })
            .max()
            .unwrap_or(usize::MAX)
    }

    /// Fills the reach table for views up to `max_extinction` and the cued estimate. Each axis
    /// gets a share of the tolerance; if the three shares combined miss it, they shrink.
    fn with_cue_widths(mut self) -> Result<Plan, Error> {
        let fit_target = self.fit_target();
        // Each axis may use 1/sqrt(3) of the tolerance (three axes in quadrature); if the
        // directions checked add up to more, the share shrinks.
        let mut share = 1.0 / libm::sqrt(3.0);
        for _ in 0..5 {
            self.fill_reach(share)?;
            self.estimate_cue(fit_target)?;
            if self.estimate.cued() <= self.tolerance {
                break;
            }
            share *= 0.7;
        }
        Ok(self)
    }

    fn fill_reach(&mut self, share: f64) -> Result<(), Error> {
        self.cue_share = share;
        self.cue_reach = [[0.0; MAX_WIDTH + 1]; 3];
        let r_max = self.max_extinction;
        let (dims, grid) = (self.dims, self.grid);
        for d in 0..3 {
            let same_axis = |e: usize| {
                dims[e] == dims[d] && grid[e] == grid[d] && self.shapes[e] == self.shapes[d]
            };
            if let Some(same) = (0..d).find(|&e| same_axis(e)) {
                self.cue_reach[d] = self.cue_reach[same];
                continue;
            }
            let budget = self.axis_budget(d);
            for w in self.shapes[d].width..=MAX_WIDTH {
                // Bisection for the largest |a| <= r_max this width serves; the error there is
                // the worst this width contributes to any view (it grows with |a|).
                if self.shifted_error_at(d, w, r_max)?.worst() <= budget {
                    self.cue_reach[d][w] = r_max;
                    break;
                }
                let (mut lo, mut hi) = (0.0, r_max);
                for _ in 0..8 {
                    let mid = 0.5 * (lo + hi);
                    if self.shifted_error_at(d, w, mid)?.worst() <= budget {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                self.cue_reach[d][w] = lo;
            }
        }
        Ok(())
    }

    /// The least-squares tables of an exponentially cued view along `dir` with extinction `r`
    /// and their estimate (`estimate`: the backend's [`Plan::frame_estimate`] over its
    /// channels, data-aware through their energy profiles); `table(d, w)` builds axis d's
    /// table at width w (each backend with its own solver).
    ///
    /// - [`CueWidths::WorstCase`]: the widths of [`Plan::exponential_widths`], which serve any
    ///   volume up to the plan's extinction by the plan's estimate;
    /// - [`CueWidths::Fitted`]: from the base width up, at most [`FITTED_WIDTH_STEPS`] times the
    ///   axis whose one more tap lowers the view's estimate most (giving up early when the last
    ///   step's gain cannot reach the tolerance), else the worst-case widths.
    ///
    /// Either way, a view whose own estimate still misses the tolerance is widened the same way
    /// (any axis, up to 16 taps) until it meets it: the plan's estimate models where a volume's
    /// energy may lie, and a volume can put more of it where the cue amplifies it (the
    /// sphere-plane scene at R N = 6 seen along -z missed 1e-3 by 3.8x at the worst-case
    /// widths, with its view estimate saying so). The caller refuses what still misses
    /// ([`Plan::check_estimate`]).
    pub fn exponential_view<T: TapValues + Copy>(
        &self,
        r: f64,
        dir: [f64; 3],
        mut table: impl FnMut(usize, usize) -> Result<T, Error>,
        estimate: impl Fn([&dyn TapValues; 3]) -> f64,
    ) -> Result<([T; 3], f64), Error> {
        let judge = |t: &[T; 3]| estimate([&t[0], &t[1], &t[2]]);
        // The worst-case widths of a view beyond the plan's extinction (no reach table) cost a
        // least-squares solve per width tried: fitted views compute them only on the fallback.
        let planned = if r <= self.max_extinction || self.cue_widths == CueWidths::WorstCase {
            Some(self.exponential_widths(r, dir)?)
        } else {
            None
        };
        if self.cue_widths == CueWidths::Fitted {
            let cap = planned.unwrap_or([MAX_WIDTH; 3]);
            let mut widths = [0, 1, 2].map(|d| self.shapes[d].width.min(cap[d]));
            if Some(widths) != planned {
                let mut tables = tables_at(&mut table, widths)?;
                let mut e = judge(&tables);
                let fit = Widening {
                    cap,
                    axes: [0, 1, 2].map(|d| r * dir[d] != 0.0),
                    steps: FITTED_WIDTH_STEPS,
                    give_up: true,
                };
                self.widen(&fit, &mut widths, &mut tables, &mut e, &mut table, &judge)?;
                if e <= self.tolerance {
                    return Ok((tables, e));
                }
            }
        }
        let mut widths = match planned {
            Some(w) => w,
            None => self.exponential_widths(r, dir)?,
        };
        let mut tables = tables_at(&mut table, widths)?;
        let mut e = judge(&tables);
        let more = Widening {
            cap: [MAX_WIDTH; 3],
            axes: [true; 3],
            steps: 3 * MAX_WIDTH,
            give_up: false,
        };
        self.widen(&more, &mut widths, &mut tables, &mut e, &mut table, &judge)?;
        Ok((tables, e))
    }

    /// Widens `tables` (of `widths`, estimate `e`) one tap at a time on the axis that lowers
    /// the estimate most, until it meets the tolerance or `how` says stop.
    fn widen<T: TapValues + Copy>(
        &self,
        how: &Widening,
        widths: &mut [usize; 3],
        tables: &mut [T; 3],
        e: &mut f64,
        table: &mut impl FnMut(usize, usize) -> Result<T, Error>,
        judge: &impl Fn(&[T; 3]) -> f64,
    ) -> Result<(), Error> {
        let mut gain = f64::INFINITY;
        for step in 0..how.steps {
            if *e <= self.tolerance {
                break;
            }
            // Each try costs table builds: when the last step's gain, repeated over the steps
            // left, would not reach the tolerance, stop trying.
            let left = (how.steps - step) as f64;
            if how.give_up && *e > self.tolerance * libm::pow(gain, left) {
                break;
            }
            let mut best: Option<(usize, T, f64)> = None;
            for d in 0..3 {
                if widths[d] >= how.cap[d] || !how.axes[d] {
                    continue;
                }
                let mut trial = *tables;
                trial[d] = table(d, widths[d] + 1)?;
                let te = judge(&trial);
                if best.as_ref().is_none_or(|b| te < b.2) {
                    best = Some((d, trial[d], te));
                }
            }
            let Some((d, t, te)) = best else { break };
            if !how.give_up && te >= *e {
                // No axis helps: more taps will not either.
                break;
            }
            widths[d] += 1;
            tables[d] = t;
            gain = *e / te;
            *e = te;
        }
        Ok(())
    }

    /// The widths per axis of an exponentially cued view along `dir` with extinction `r`.
    pub fn exponential_widths(&self, r: f64, dir: [f64; 3]) -> Result<[usize; 3], Error> {
        let fit_target = self.fit_target();
        match self.weights {
            Weights::Kernel => Ok(self.widths()),
            Weights::LeastSquares => {
                let w = [0, 1, 2].map(|d| self.cue_axis_width(d, r * dir[d], fit_target));
                Ok([w[0]?, w[1]?, w[2]?])
            }
        }
    }

    fn axis_error(&self, d: usize) -> AxisError {
        let t = &self.axis_tables[d];
        axis_error_of(
            t.width(),
            |tap, u| Complex64::new(t.value(tap, u), 0.0),
            &self.deapods[d],
            self.dims[d],
            self.grid[d],
            |_| 1.0,
        )
    }

    fn shifted_axis_error(&self, d: usize, a: f64, fit_target: f64) -> Result<AxisError, Error> {
        let table = self.exponential_table(d, a, fit_target)?;
        Ok(axis_error_of(
            table.width(),
            |t, u| table.value(t, u),
            &self.deapods[d],
            self.dims[d],
            self.grid[d],
            |x| libm::exp(-a * x),
        ))
    }

    /// The estimate of this plan's kernel: plain views, and views cued up to `max_extinction`.
    ///
    /// A view's error is the worse of two kinds of view:
    /// - oblique views see every axis at offsets spread over the cell: the axes' mean (bias)
    ///   errors add coherently and their fluctuations in quadrature, `(sum |mu_d|)^2 + sum var_d`;
    /// - axis-aligned views (and views in a coordinate plane) sample some axes at one offset for
    ///   the whole slice (a grid-aligned frequency, or a slice grid commensurate with the padded
    ///   grid), so those errors add coherently, `sum_d |e_d(u_aligned)|`, and the axis the view
    ///   projects along adds its alternating figure where that is larger
    ///   ([`AxisError::alternating`]).
    ///
    /// For the exponential cue each axis carries the shift of its component of V; the worst
    /// directions are along an axis (the whole shift on one axis) and the diagonal.
    /// The estimated relative L2 error of one image of `cue` along `dir` (unit), data-aware:
    /// each axis's gridding error is weighted by where the volume's energy lies along it
    /// (`profile`, recorded by prepare), where the plan's own estimate assumes the worst
    /// position. `exponential` are the per-axis tables an exponential view renders with. Other
    /// cues report the plain figure (the Taylor cue's truncation is its own, intended, error).
    pub fn frame_estimate(
        &self,
        profile: Option<&EnergyProfile>,
        cue: &DepthCue,
        dir: [f64; 3],
        exponential: Option<[&dyn TapValues; 3]>,
    ) -> f64 {
        let bins = |d: usize| profile.map(|p| &p.bins[d]);
        let weighted = |e: &[AxisError; 3]| [0, 1, 2].map(|d| e[d].weighted(bins(d)));
        let along = projection_axes(dir, self.dims);
        let combine = |e: &[AxisError; 3]| combine_oblique(e).max(combine_aligned(e, along));
        let plain = weighted(&self.plain_errors);
        let r = cue.extinction();
        match (cue, exponential) {
            (DepthCue::Exponential { .. }, Some(tables)) if r > 0.0 => {
                let shifted = [0, 1, 2].map(|d| {
                    let a = r * dir[d];
                    let t = tables[d];
                    axis_error_of(
                        t.taps(),
                        |tap, u| t.tap_value(tap, u),
                        &self.deapods[d],
                        self.dims[d],
                        self.grid[d],
                        |x| libm::exp(-a * x),
                    )
                });
                let kernel = combine(&weighted(&shifted));
                let roundoff = F32_FLOOR * amplification(&shifted, &self.plain_errors);
                libm::sqrt(kernel * kernel + roundoff * roundoff)
            }
            _ => {
                let kernel = combine(&plain);
                libm::sqrt(kernel * kernel + F32_FLOOR * F32_FLOOR)
            }
        }
    }

    fn estimate_errors(&self) -> Result<ErrorEstimate, Error> {
        let plain = self.plain_axis_errors();
        // For a given volume, its data-aware estimate (what `frame_estimate` says of its
        // plain views); for any volume, the worst position's.
        let plain = [0, 1, 2].map(|d| plain[d].weighted(self.profile.as_ref().map(|p| &p.bins[d])));
        let kernel = combine_oblique(&plain).max(combine_aligned(&plain, [true; 3]));
        Ok(ErrorEstimate {
            kernel,
            roundoff: self.floor,
            cue_kernel: kernel,
            cue_roundoff: self.floor,
        })
    }

    /// This plan with its y and z axes, or its z axis alone, taking the kernel a tap narrower
    /// (its shape tuned by `candidate` as the planner tunes its own widths): the fewest taps
    /// per point that still meet `eps`, or this plan if neither does. (Never y alone: the
    /// backends compile fast paths for `[w, w, w]`, `[w, w, w - 1]` and `[w, w - 1, w - 1]`.)
    /// Not inlined: its plans stay off the planner's stack frame when it does not run (a
    /// firmware plan for a cue, `docs/firmware.md`).
    #[inline(never)]
    fn narrowest(
        self,
        eps: f64,
        candidate: &dyn Fn(KernelShape) -> Result<Plan, Error>,
    ) -> Result<Plan, Error> {
        let w = self.shape.width - 1;
        let beta0 = default_beta(w, sigma_eff(self.dims, self.grid));
        let with = |narrow: &Plan, axes: &[usize]| -> Result<Plan, Error> {
            let mut p = self;
            for &d in axes {
                p.shapes[d] = narrow.shapes[d];
                p.deapods[d] = narrow.deapods[d];
                p.axis_tables[d] = narrow.axis_tables[d];
            }
            p.plain_errors = p.plain_axis_errors();
            p.estimate = p.estimate_errors()?;
            Ok(p)
        };
        // The narrower shape tuned for the narrowed plan's own estimate (the axes' errors
        // combine with the wider ones', which weights mean and spread otherwise than in a
        // plan of one width).
        let on = |axes: &'static [usize]| {
            move |shape: KernelShape| -> Result<Plan, Error> { with(&candidate(shape)?, axes) }
        };
        // A narrowing the tables cannot be built for is one not taken: the plan stands.
        for axes in [&[1usize, 2][..], &[2][..]] {
            if let Ok(p) = tune_beta(self.shape.family, w, beta0, &on(axes)) {
                if p.estimate.total() <= eps {
                    return Ok(p);
                }
            }
        }
        Ok(self)
    }

    fn plain_axis_errors(&self) -> [AxisError; 3] {
        let (dims, grid) = (self.dims, self.grid);
        let mut plain = [AxisError::default(); 3];
        for d in 0..3 {
            // Axes of equal length and grid (a cubic volume) share one measurement.
            let same_axis = |e: usize| {
                dims[e] == dims[d]
                    && grid[e] == grid[d]
                    && self.axis_tables[e] == self.axis_tables[d]
            };
            plain[d] = match (0..d).find(|&e| same_axis(e)) {
                Some(same) => plain[same],
                None => self.axis_error(d),
            };
        }
        plain
    }

    /// Fills the cued part of the estimate for views up to `max_extinction` with the current
    /// cue width.
    fn estimate_cue(&mut self, fit_target: f64) -> Result<(), Error> {
        let r_max = self.max_extinction;
        if r_max == 0.0 || self.shape.family.is_classic() {
            return Ok(());
        }
        let plain = self.plain_axis_errors();
        // Axis components of the directions checked, up to sign (the error is even in a): the
        // three axes, the diagonal, the face diagonals and six generic directions, so that
        // mixes of per-axis shifts, and so of per-axis widths, are represented.
        const H: f64 = core::f64::consts::FRAC_1_SQRT_2;
        const T: f64 = 0.577_350_269_189_625_8; // 1 / sqrt(3)
        const DIRS: [[f64; 3]; 13] = [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [T, T, T],
            [H, H, 0.0],
            [H, 0.0, H],
            [0.0, H, H],
            [0.872_871_561, 0.436_435_780, 0.218_217_890],
            [0.218_217_890, 0.872_871_561, 0.436_435_780],
            [0.436_435_780, 0.218_217_890, 0.872_871_561],
            [0.688_247_202, 0.688_247_202, 0.229_415_734],
            [0.229_415_734, 0.688_247_202, 0.688_247_202],
            [0.688_247_202, 0.229_415_734, 0.688_247_202],
        ];
        let (mut worst, mut amp) = (0.0f64, 1.0f64);
        for dir in DIRS {
            let mut e = plain;
            for d in 0..3 {
                if dir[d] != 0.0 {
                    e[d] = self.shifted_axis_error(d, r_max * dir[d], fit_target)?;
                }
            }
            worst = worst.max(combine_oblique(&e));
            if dir.iter().filter(|c| **c != 0.0).count() == 1 {
                // A view along an axis pins every axis's offset.
                worst = worst.max(combine_aligned(&e, projection_axes(dir, self.dims)));
            }
            amp = amp.max(amplification(&e, &plain));
        }
        self.estimate.cue_kernel = worst;
        self.estimate.cue_roundoff = self.floor * amp;
        Ok(())
    }

    /// Spectrum length in complex elements: the Hermitian half `(Mx/2+1) x My x Mz` (the f32
    /// and Q31 spectra; see [`Plan::spectrum_len_as`]).
    pub fn spectrum_len(&self) -> usize {
        half_len(self.grid[0]) * self.grid[1] * self.grid[2]
    }

    /// Spectrum length in elements of `precision`: [`Plan::spectrum_len`], plus for Q15 its
    /// line shifts (one byte per (jy, jx) line, see [`crate::spectrum`]).
    pub fn spectrum_len_as(&self, precision: Precision) -> usize {
        crate::spectrum::stored_len(self.grid, precision)
    }

    /// Scratch length for `prepare`, in complex elements.
    pub fn prepare_scratch_len(&self) -> usize {
        crate::prepare::scratch_len(self.dims, self.grid)
    }

    /// Scratch length for [`crate::prepare_as`] in `precision`, in spectrum elements.
    pub fn prepare_scratch_len_as(&self, precision: Precision) -> usize {
        crate::prepare::scratch_len_as(self.dims, self.grid, precision)
    }

    /// Exact memory for rendering one image of `size` from the worst-case view (what static
    /// placement needs). Use [`Plan::memory_for_view`] for one known view.
    pub fn memory(&self, size: ImageSize) -> Memory {
        self.memory_as(size, Precision::F32)
    }

    /// [`Plan::memory`] in `precision`.
    pub fn memory_as(&self, size: ImageSize, precision: Precision) -> Memory {
        let [lu, lv] = worst_slice_grid(self.dims, size);
        self.memory_with(size, lu, lv, precision)
    }

    /// Exact memory for rendering `view` at `size`.
    pub fn memory_for_view(&self, view: &View, size: ImageSize) -> Result<Memory, Error> {
        self.memory_for_view_as(view, size, Precision::F32)
    }

    /// [`Plan::memory_for_view`] in `precision`.
    pub fn memory_for_view_as(
        &self,
        view: &View,
        size: ImageSize,
        precision: Precision,
    ) -> Result<Memory, Error> {
        let cam = Camera::new(view, size, self.dims)?;
        Ok(self.memory_with(size, cam.lu, cam.lv, precision))
    }

    fn memory_with(&self, size: ImageSize, lu: usize, lv: usize, precision: Precision) -> Memory {
        Memory {
            spectrum: self.spectrum_len_as(precision),
            prepare_scratch: self.prepare_scratch_len_as(precision),
            workspace: crate::image::workspace_len_as(lu, lv, precision),
            image: size.width * size.height,
            precision,
        }
    }
}

/// The padded length of an axis of `n` samples at oversampling `sigma`, as [`Plan::new`] picks
/// it (0 when out of range), usable in `const` context for static buffers.
pub const fn grid_len_for(n: usize, sigma: f64) -> usize {
    let x = sigma * n as f64;
    let mut c = x as usize;
    if (c as f64) < x {
        c = c.saturating_add(1);
    }
    match grid_len(c) {
        Some(p) => p,
        None => 0,
    }
}

/// [`grid_len_for`] on each axis of `dims`.
pub const fn grid_for(dims: [usize; 3], sigma: f64) -> [usize; 3] {
    [
        grid_len_for(dims[0], sigma),
        grid_len_for(dims[1], sigma),
        grid_len_for(dims[2], sigma),
    ]
}

/// [`Plan::spectrum_len`] for `dims` at `sigma`, in `const` context.
pub const fn spectrum_len_for(dims: [usize; 3], sigma: f64) -> usize {
    let g = grid_for(dims, sigma);
    (g[0] / 2 + 1) * g[1] * g[2]
}

/// [`spectrum_len_for`] in `precision` ([`Plan::spectrum_len_as`]), in `const` context.
pub const fn spectrum_len_in(dims: [usize; 3], sigma: f64, precision: Precision) -> usize {
    let g = grid_for(dims, sigma);
    crate::spectrum::stored_len(g, precision)
}

/// [`Plan::prepare_scratch_len`] for `dims` at `sigma`, in `const` context.
pub const fn prepare_scratch_len_for(dims: [usize; 3], sigma: f64) -> usize {
    let g = grid_for(dims, sigma);
    crate::prepare::scratch_len(dims, g)
}

/// The render workspace for any view of `dims` at `size` ([`Plan::memory`]'s worst case), in
/// `const` context.
pub const fn workspace_len_for(dims: [usize; 3], size: ImageSize) -> usize {
    workspace_len_in(dims, size, Precision::F32)
}

/// [`prepare_scratch_len_for`] in `precision` (spectrum elements), in `const` context.
pub const fn prepare_scratch_len_in(dims: [usize; 3], sigma: f64, precision: Precision) -> usize {
    let g = grid_for(dims, sigma);
    crate::prepare::scratch_len_as(dims, g, precision)
}

/// [`workspace_len_for`] in `precision` (workspace elements), in `const` context.
pub const fn workspace_len_in(dims: [usize; 3], size: ImageSize, precision: Precision) -> usize {
    let [lu, lv] = worst_slice_grid(dims, size);
    crate::image::workspace_len_as(lu, lv, precision)
}

/// The largest slice grid any view of `dims` at `size` can need: the box's diagonal bounds every
/// projected extent.
const fn worst_slice_grid(dims: [usize; 3], size: ImageSize) -> [usize; 2] {
    let d2 = (dims[0] * dims[0] + dims[1] * dims[1] + dims[2] * dims[2]) as f64;
    // Integer square root, rounded up, without libm (const context).
    let mut diag = 0usize;
    while ((diag * diag) as f64) < d2 {
        diag += 1;
    }
    let wu = if size.width > diag { size.width } else { diag };
    let wv = if size.height > diag {
        size.height
    } else {
        diag
    };
    match (grid_len(wu), grid_len(wv)) {
        (Some(lu), Some(lv)) => [lu, lv],
        _ => [0, 0],
    }
}

fn sigma_eff(dims: [usize; 3], grid: [usize; 3]) -> f64 {
    (0..3)
        .map(|d| grid[d] as f64 / dims[d] as f64)
        .fold(f64::INFINITY, f64::min)
}

/// `a` is preferable to `b`: meets eps with fewer taps, or is more accurate at the same width.
fn better(a: &Plan, b: &Plan, eps: f64) -> bool {
    let (ea, eb) = (a.estimate.total(), b.estimate.total());
    match (ea <= eps, eb <= eps) {
        (true, false) => true,
        (false, true) => false,
        (true, true) => (a.shape.width, ea) < (b.shape.width, eb),
        (false, false) => ea < eb,
    }
}

/// The shape parameter FINUFFT's rule gives for width w and oversampling sigma; the search
/// starts from it.
fn default_beta(width: usize, sigma: f64) -> f64 {
    0.97 * core::f64::consts::PI * width as f64 * (1.0 - 0.5 / sigma)
}

/// The narrowest kernel of `family` meeting eps, with its shape parameter tuned.
fn search(
    family: KernelFamily,
    eps: f64,
    sigma: f64,
    candidate: &dyn Fn(KernelShape) -> Result<Plan, Error>,
) -> Result<Plan, Error> {
    match family {
        KernelFamily::Nearest | KernelFamily::Trilinear => {
            let width = if family == KernelFamily::Nearest {
                1
            } else {
                2
            };
            return candidate(KernelShape {
                family,
                width,
                beta: 0.0,
            });
        }
        KernelFamily::ExpSemicircle | KernelFamily::Prolate => {}
    }
    // Widths whose default shape misses eps by far are skipped untuned; the first width within
    // reach is tuned, and the search stops at the first tuned plan that meets eps. "Within
    // reach" is 8x: tuning gained up to 4.2x over FINUFFT's shape (ES w 6 on 20x18x22: 2.4e-6
    // -> 5.6e-7), so at 4x a tolerance of 5.7e-7 skipped w 6 and took w 7; the wider reach
    // costs one more tuning at some tolerances (planning 128^3 took 27-71 ms, now 33-87 ms).
    const REACH: f64 = 8.0;
    let mut best: Option<Plan> = None;
    for width in 2..=MAX_WIDTH {
        let beta0 = default_beta(width, sigma);
        let first = candidate(KernelShape {
            family,
            width,
            beta: beta0,
        })?;
        let plan = if first.estimate.total() <= REACH * eps || width == MAX_WIDTH {
            tune_beta(family, width, beta0, candidate)?
        } else {
            first
        };
        let done = plan.estimate.total() <= eps;
        if best.is_none_or(|b| better(&plan, &b, eps)) {
            best = Some(plan);
        }
        if done {
            break;
        }
    }
    best.ok_or(Error::InvalidKernel)
}

/// Golden-section search of the shape parameter in [0.75, 1.2] x beta0 on the estimate.
fn tune_beta(
    family: KernelFamily,
    width: usize,
    beta0: f64,
    candidate: &dyn Fn(KernelShape) -> Result<Plan, Error>,
) -> Result<Plan, Error> {
    let shape = |beta| KernelShape {
        family,
        width,
        beta,
    };
    let eval = |beta: f64| candidate(shape(beta));
    let g = 0.5 * (libm::sqrt(5.0) - 1.0);
    let (mut lo, mut hi) = (0.75 * beta0, 1.2 * beta0);
    let mut x1 = hi - g * (hi - lo);
    let mut x2 = lo + g * (hi - lo);
    let mut p1 = eval(x1)?;
    let mut p2 = eval(x2)?;
    for _ in 0..12 {
        if p1.estimate.total() < p2.estimate.total() {
            hi = x2;
            x2 = x1;
            p2 = p1;
            x1 = hi - g * (hi - lo);
            p1 = eval(x1)?;
        } else {
            lo = x1;
            x1 = x2;
            p1 = p2;
            x2 = lo + g * (hi - lo);
            p2 = eval(x2)?;
        }
    }
    Ok(if p1.estimate.total() < p2.estimate.total() {
        p1
    } else {
        p2
    })
}

/// Offsets u sampled per axis, and positions for the worst figures of a long axis.
const WORST_POSITIONS: usize = 40;
const U_SAMPLES: usize = 16;

/// The oblique-view combination of per-axis errors.
fn combine_oblique(e: &[AxisError; 3]) -> f64 {
    let bias: f64 = e.iter().map(|a| a.mean).sum();
    let var: f64 = e
        .iter()
        .map(|a| (a.rms * a.rms - a.mean * a.mean).max(0.0))
        .sum();
    libm::sqrt(bias * bias + var)
}

/// The axis-aligned-view combination of per-axis errors: every axis at its aligned offset,
/// and an axis the view may project along (`along`, [`projection_axes`]) with its alternating
/// figure where that is larger (the worst such axis).
fn combine_aligned(e: &[AxisError; 3], along: [bool; 3]) -> f64 {
    let sum: f64 = e.iter().map(|a| a.aligned).sum();
    let extra = (0..3)
        .filter(|&d| along[d])
        .map(|d| (e[d].alternating - e[d].aligned).max(0.0))
        .fold(0.0, f64::max);
    sum + extra
}

/// The axes a view along `dir` projects along, for [`combine_aligned`]: an axis whose ray
/// drifts less than half a voxel sideways across the volume's depth along it (so an
/// alternating volume still projects as one). (A plan-wide estimate, for any direction, takes
/// every axis.)
fn projection_axes(dir: [f64; 3], dims: [usize; 3]) -> [bool; 3] {
    [0, 1, 2].map(|d| {
        let c = libm::fabs(dir[d]);
        let side = libm::sqrt((1.0 - c * c).max(0.0));
        c > 0.0 && side * (dims[d] as f64) < 0.5 * c
    })
}

/// How much more the shifted kernels' weights cancel than the plain ones: the product over axes
/// of the ratio of their worst L1 norms, which scales the f32 roundoff.
fn amplification(shifted: &[AxisError; 3], plain: &[AxisError; 3]) -> f64 {
    (0..3)
        .map(|d| (shifted[d].l1 / plain[d].l1.max(1e-300)).max(1.0))
        .product()
}

/// The 1D gridding error of one axis, each figure at its worst position.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct AxisError {
    /// Magnitude of the mean over offsets u in the cell.
    pub mean: f64,
    /// RMS over offsets u in the cell.
    pub rms: f64,
    /// At the offset of a grid-aligned frequency (0 for even widths, 1/2 for odd).
    pub aligned: f64,
    /// Largest sum of |weights| over offsets.
    pub l1: f64,
    /// Relative error of the projection along this axis of a volume alternating along it.
    pub alternating: f64,
    /// Absolute errors at each energy-profile bin's central sample.
    pub bins: [BinError; PROFILE_BINS],
    /// Bins used (the axis length when it is shorter than [`PROFILE_BINS`]).
    pub bin_count: usize,
}

/// The absolute error figures at one sample position, and the target's square there.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct BinError {
    pub mean: f64,
    pub rms: f64,
    pub aligned: f64,
    pub target_sq: f64,
}

impl AxisError {
    /// The figure that bounds this axis's contribution to any view's error.
    pub fn worst(&self) -> f64 {
        self.rms.max(self.aligned)
    }

    /// The errors weighted by where the volume's energy lies along this axis (`bins` sums to
    /// 1): each figure's square averaged over the bins with the volume's energy times the
    /// target's square, relative to the average of the target's square with the same weights.
    /// Without a profile, the worst position's figures.
    pub fn weighted(&self, profile: Option<&[f32; PROFILE_BINS]>) -> AxisError {
        let Some(p) = profile else { return *self };
        let (mut mean, mut rms, mut aligned, mut norm) = (0.0, 0.0, 0.0, 0.0);
        for (b, e) in self.bins.iter().enumerate().take(self.bin_count) {
            let wgt = p[b] as f64;
            mean += wgt * e.mean * libm::sqrt(e.target_sq);
            rms += wgt * e.rms * e.rms;
            aligned += wgt * e.aligned * e.aligned;
            norm += wgt * e.target_sq;
        }
        if norm.is_nan() || norm <= 0.0 {
            return *self;
        }
        let aligned = libm::sqrt(aligned / norm);
        AxisError {
            mean: mean / norm,
            rms: libm::sqrt(rms / norm),
            aligned,
            // The alternating sum comes from the same face errors as the aligned figure: scaled
            // as the profile scales that.
            alternating: if self.aligned > 0.0 {
                self.alternating * (aligned / self.aligned).min(1.0)
            } else {
                self.alternating
            },
            ..*self
        }
    }
}

/// The error of the 1D gridding identity
///
/// ```text
/// e(u, x) = sum_t psi_t(u) exp(2 pi i s_t x / M) / phi_hat(x / M) - T(x),   s_t = w/2 - t - u,
/// ```
///
/// relative to the RMS of the target T over the axis's sample positions, summarised over
/// offsets at the worst position, and per energy-profile bin (at each bin's central sample) for
/// the data-aware estimate.
pub(crate) fn axis_error_of(
    w: usize,
    psi: impl Fn(usize, f64) -> Complex64,
    deapod: &Deapodization,
    n: usize,
    m: usize,
    target: impl Fn(f64) -> f64,
) -> AxisError {
    let half = (n as f64 - 1.0) * 0.5;
    let aligned_u = if w.is_multiple_of(2) { 0.0 } else { 0.5 };
    let mut out = AxisError::default();
    let scale = {
        let sq: f64 = (0..n)
            .map(|i| {
                let t = target(i as f64 - half);
                t * t
            })
            .sum();
        let rms = libm::sqrt(sq / n as f64);
        if rms > 0.0 {
            1.0 / rms
        } else {
            1.0
        }
    };
    // The weights' L1 norm relative to the target's scale: how much the sum cancels.
    let mut psi_u = [[Complex64::new(0.0, 0.0); MAX_WIDTH]; U_SAMPLES + 1];
    let mut l1 = 0.0f64;
    for (iu, row) in psi_u.iter_mut().enumerate() {
        let u = if iu < U_SAMPLES {
            (iu as f64 + 0.5) / U_SAMPLES as f64
        } else {
            aligned_u
        };
        for (t, v) in row.iter_mut().enumerate().take(w) {
            *v = psi(t, u);
        }
        l1 = l1.max(row.iter().take(w).map(|v| v.norm()).sum());
    }
    out.l1 = l1 * scale;
    // Only the sample positions carry data: the least-squares weights fit exactly those. The
    // positions are each profile bin's central sample and the two ends.
    // The worst figures look at every sample of short axes and at WORST_POSITIONS evenly
    // spaced ones of long axes (the error oscillates between neighbouring samples near the
    // faces); the bins at their central samples.
    let bins = n.min(PROFILE_BINS);
    let spread = if n <= WORST_POSITIONS {
        n
    } else {
        WORST_POSITIONS
    };
    for slot in 0..bins + spread {
        let i = if slot < bins {
            crate::spectrum::bin_centre(slot, n)
        } else if spread == n {
            slot - bins
        } else {
            ((slot - bins) * (n - 1) + (spread - 1) / 2) / (spread - 1)
        };
        let x = i as f64 - half;
        let xi = x / m as f64;
        let corr = deapod.transform(xi);
        let want = target(x);
        let phases = identity_phases(w, xi);
        let error_at =
            |iu: usize, u: f64| identity_value(&phases, &psi_u[iu], w, u, xi, corr) - want;
        let mut sum = Complex64::new(0.0, 0.0);
        let mut sum_sq = 0.0;
        for iu in 0..U_SAMPLES {
            let e = error_at(iu, (iu as f64 + 0.5) / U_SAMPLES as f64);
            sum += e;
            sum_sq += e.norm_sqr();
        }
        let mean = (sum / U_SAMPLES as f64).norm();
        let rms = libm::sqrt(sum_sq / U_SAMPLES as f64);
        let aligned = error_at(U_SAMPLES, aligned_u).norm();
        out.mean = out.mean.max(mean * scale);
        out.rms = out.rms.max(rms * scale);
        out.aligned = out.aligned.max(aligned * scale);
        if slot < bins {
            out.bins[slot] = BinError {
                mean,
                rms,
                aligned,
                target_sq: want * want,
            };
        }
    }
    out.bin_count = bins;
    out.alternating = alternating_error(w, &psi_u[U_SAMPLES], aligned_u, deapod, n, m, &target);
    out
}

/// The tap phases of the gridding identity at `xi = x / M`: `exp(2 pi i (w/2 - t) xi)` for
/// the taps `t < w` (shared by every offset, `exp(2 pi i s_t xi)` with `s_t = w/2 - t - u`
/// being this times `exp(-2 pi i u xi)`).
fn identity_phases(w: usize, xi: f64) -> [Complex64; MAX_WIDTH] {
    let tau = 2.0 * core::f64::consts::PI;
    let mut phases = [Complex64::new(0.0, 0.0); MAX_WIDTH];
    for (t, v) in phases.iter_mut().enumerate().take(w) {
        let (sn, cs) = libm::sincos(tau * (w as f64 * 0.5 - t as f64) * xi);
        *v = Complex64::new(cs, sn);
    }
    phases
}

/// The left side of the gridding identity at `xi` for offset `u` and weights `psi`, from its
/// tap phases ([`identity_phases`]) and the deapodization's transform there, `corr`:
/// `exp(-2 pi i u xi) sum_t phases_t psi_t / corr`, what the target `T(x)` is compared with.
fn identity_value(
    phases: &[Complex64; MAX_WIDTH],
    psi: &[Complex64; MAX_WIDTH],
    w: usize,
    u: f64,
    xi: f64,
    corr: f64,
) -> Complex64 {
    let (sn, cs) = libm::sincos(-2.0 * core::f64::consts::PI * u * xi);
    let mut acc = Complex64::new(0.0, 0.0);
    for t in 0..w {
        acc += phases[t] * psi[t];
    }
    acc * Complex64::new(cs, sn) / corr
}

/// The relative error of the projection along an axis (frequency 0 on it: offset `u`, weights
/// `psi`) of a volume alternating in sign along it, all its energy at the axis's Nyquist: the
/// per-position errors are summed with alternating signs, so an error that oscillates between
/// neighbouring samples (as it does near the faces) adds up where the signal cancels to one
/// sample's worth. The worst run of odd length from a face (the whole axis when `n` is odd;
/// on an even axis the signal of the whole run cancels to 0, and a volume one sample shorter
/// inside the box does not). The Nyquist checkerboard of the hard cases measured 4.4e-5 along
/// x at w 5 (15 x 13 x 11, eps 1e-4) where the figures at single positions gave 2.3e-5.
fn alternating_error(
    w: usize,
    psi: &[Complex64; MAX_WIDTH],
    u: f64,
    deapod: &Deapodization,
    n: usize,
    m: usize,
    target: &impl Fn(f64) -> f64,
) -> f64 {
    let half = (n as f64 - 1.0) * 0.5;
    let at = |i: usize| {
        let x = i as f64 - half;
        let xi = x / m as f64;
        let value = identity_value(&identity_phases(w, xi), psi, w, u, xi, deapod.transform(xi));
        let want = target(x);
        (value - want, want)
    };
    // The runs: the whole axis when n is odd; samples 0..n-1 and 1..n when it is even. Each
    // sample's error is computed once and added to every run that holds it, signed from the
    // run's first sample.
    let runs = if n % 2 == 1 {
        [(0, n), (0, 0)]
    } else {
        [(0, n - 1), (1, n)]
    };
    let mut sums = [(Complex64::new(0.0, 0.0), 0.0f64); 2];
    for i in 0..n {
        let (e, want) = at(i);
        for ((lo, hi), (err, sig)) in runs.iter().zip(sums.iter_mut()) {
            if (*lo..*hi).contains(&i) {
                let s = if (i - lo) % 2 == 0 { 1.0 } else { -1.0 };
                *err += e * s;
                *sig += want * s;
            }
        }
    }
    sums.iter()
        .filter(|(_, sig)| libm::fabs(*sig) > 0.0)
        .map(|(err, sig)| err.norm() / libm::fabs(*sig))
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerance_drives_width() {
        let mut last = 0;
        for eps in [1e-2, 1e-3, 1e-4, 1e-5, 1e-6] {
            let p = Plan::new([32, 32, 32], &PlanRequest::tolerance(eps)).unwrap();
            assert!(p.estimate().total() <= eps);
            assert!(p.kernel().width >= last);
            last = p.kernel().width;
        }
        assert!(last <= 10, "w at 1e-6 = {last}");
    }

    #[test]
    fn a_requested_width_is_the_width_planned() {
        let dims = [20, 18, 22];
        let mut last = f64::INFINITY;
        for w in 2..=9 {
            let req = PlanRequest {
                kernel: KernelChoice::Width(w),
                best_effort: true,
                ..PlanRequest::tolerance(1e-6)
            };
            let p = Plan::new(dims, &req).unwrap();
            assert_eq!(p.kernel().width, w);
            assert!(!p.kernel().family.is_classic());
            // Each tap buys accuracy until the f32 floor (2.5e-7) is all that is left.
            let e = p.estimate().total();
            assert!(e < last || e < 4e-7, "w {w}: {e:.2e} after {last:.2e}");
            last = e;
            // A tolerance just above what this width reaches gets no wider kernel (the search
            // tunes every width whose default shape is within reach of it).
            if (3..=8).contains(&w) {
                let searched = Plan::new(dims, &PlanRequest::tolerance(e * 1.01)).unwrap();
                assert!(
                    searched.kernel().width <= w,
                    "w {w}: search took {}",
                    searched.kernel().width
                );
            }
        }
        // At the width a tolerance's search settles on, the requested width is as good.
        for eps in [1e-3, 1e-4, 1e-5] {
            let searched = Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap();
            let req = PlanRequest {
                kernel: KernelChoice::Width(searched.kernel().width),
                ..PlanRequest::tolerance(eps)
            };
            let p = Plan::new(dims, &req).unwrap();
            assert!(
                p.estimate().total() <= searched.estimate().total() * 1.0001,
                "eps {eps:e}"
            );
        }
        for w in [0, 1, MAX_WIDTH + 1] {
            let req = PlanRequest {
                kernel: KernelChoice::Width(w),
                best_effort: true,
                ..PlanRequest::default()
            };
            assert_eq!(
                Plan::new(dims, &req).unwrap_err(),
                Error::InvalidKernel,
                "w {w}"
            );
        }
        // A width too narrow for the tolerance is an error unless best effort.
        let req = PlanRequest {
            kernel: KernelChoice::Width(3),
            ..PlanRequest::tolerance(1e-6)
        };
        assert!(matches!(
            Plan::new(dims, &req),
            Err(Error::ToleranceUnreachable { .. })
        ));
    }

    #[test]
    fn const_sizes_match_the_plan() {
        for dims in [[16, 16, 16], [30, 28, 32], [1, 7, 100], [5, 3, 2]] {
            for sigma in [1.25, 2.0, 3.0] {
                let req = PlanRequest {
                    sigma,
                    ..PlanRequest::tolerance(1e-3)
                };
                let plan = Plan::new(dims, &req).unwrap();
                assert_eq!(spectrum_len_for(dims, sigma), plan.spectrum_len());
                for p in Precision::ALL {
                    assert_eq!(spectrum_len_in(dims, sigma, p), plan.spectrum_len_as(p));
                }
                assert_eq!(
                    prepare_scratch_len_for(dims, sigma),
                    plan.prepare_scratch_len()
                );
                let size = ImageSize {
                    width: 20,
                    height: 9,
                };
                assert_eq!(workspace_len_for(dims, size), plan.memory(size).workspace);
                for p in Precision::ALL {
                    assert_eq!(Memory::of(dims, sigma, size, p), plan.memory_as(size, p));
                }
            }
        }
    }

    #[test]
    fn bad_requests_are_errors() {
        for eps in [0.0, -1.0, f64::NAN, 1.0, f64::INFINITY] {
            assert!(matches!(
                Plan::new([8, 8, 8], &PlanRequest::tolerance(eps)),
                Err(Error::InvalidTolerance(_))
            ));
        }
        assert!(matches!(
            Plan::new([0, 8, 8], &PlanRequest::default()),
            Err(Error::InvalidDims { .. })
        ));
        assert!(matches!(
            Plan::new([8, 8, 5000], &PlanRequest::default()),
            Err(Error::GridTooLarge { .. })
        ));
        assert!(matches!(
            Plan::new([8, 8, usize::MAX], &PlanRequest::default()),
            Err(Error::GridTooLarge { .. })
        ));
        let r = PlanRequest {
            sigma: 1.0,
            ..PlanRequest::default()
        };
        assert_eq!(Plan::new([8, 8, 8], &r), Err(Error::InvalidSigma(1.0)));
        assert!(matches!(
            Plan::new([8, 8, 8], &PlanRequest::tolerance(1e-9)),
            Err(Error::ToleranceUnreachable { .. })
        ));
        let be = PlanRequest {
            best_effort: true,
            ..PlanRequest::tolerance(1e-9)
        };
        let p = Plan::new([8, 8, 8], &be).unwrap();
        assert!(p.estimate().total() > 1e-9);
    }
}
