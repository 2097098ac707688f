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
use crate::error::Error;
use crate::kernel::table::{KernelTable, KernelTransform, MAX_WIDTH};
use crate::kernel::{KernelFamily, KernelShape};
use num_complex::Complex64;

/// The default tolerance (relative L2 error of the image).
pub const DEFAULT_TOLERANCE: f64 = 1e-3;
/// The default oversampling factor.
pub const DEFAULT_SIGMA: f64 = 2.0;
/// The f32 roundoff floor of the whole pipeline, relative L2 (measured; see the README).
pub const F32_FLOOR: f64 = 2.5e-7;

/// Which kernel the planner may use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KernelChoice {
    /// The planner tries every accurate family and keeps the one with the lower estimate.
    Auto,
    /// One family; the planner picks width and shape parameter.
    Family(KernelFamily),
    /// Exactly this kernel (width and shape fixed by the caller).
    Fixed(KernelShape),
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
}

impl Default for PlanRequest {
    fn default() -> Self {
        PlanRequest {
            tolerance: DEFAULT_TOLERANCE,
            sigma: DEFAULT_SIGMA,
            kernel: KernelChoice::Auto,
            best_effort: false,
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
    /// Kernel (aliasing and truncation) error, measured on the three axes.
    pub kernel: f64,
    /// f32 roundoff floor.
    pub roundoff: f64,
}

impl ErrorEstimate {
    /// Kernel and roundoff error added in quadrature.
    pub fn total(&self) -> f64 {
        libm::sqrt(self.kernel * self.kernel + self.roundoff * self.roundoff)
    }
}

/// Exact buffer sizes for a configuration, in elements and bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Memory {
    /// Spectrum length in complex f32 elements.
    pub spectrum: usize,
    /// Scratch for `prepare`, in complex f32 elements.
    pub prepare_scratch: usize,
    /// Per-view workspace for `render`, in complex f32 elements.
    pub workspace: usize,
    /// Image length in f32 elements.
    pub image: usize,
}

impl Memory {
    /// Bytes of the spectrum.
    pub fn spectrum_bytes(&self) -> usize {
        self.spectrum * 8
    }
    /// Bytes of the prepare scratch.
    pub fn prepare_scratch_bytes(&self) -> usize {
        self.prepare_scratch * 8
    }
    /// Bytes of the render workspace.
    pub fn workspace_bytes(&self) -> usize {
        self.workspace * 8
    }
    /// Bytes of the image.
    pub fn image_bytes(&self) -> usize {
        self.image * 4
    }
    /// Everything at once (prepare scratch and render workspace are needed at different times
    /// but are counted separately here).
    pub fn total_bytes(&self) -> usize {
        self.spectrum_bytes()
            + self.prepare_scratch_bytes()
            + self.workspace_bytes()
            + self.image_bytes()
    }
}

/// Everything fixed for a volume before its spectrum is prepared.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    dims: [usize; 3],
    grid: [usize; 3],
    shape: KernelShape,
    table: KernelTable,
    estimate: ErrorEstimate,
    tolerance: f64,
}

/// Columns stored per row of the Hermitian half spectrum.
pub(crate) const fn half_len(mx: usize) -> usize {
    mx / 2 + 1
}

impl Plan {
    /// Plans for a volume of `dims = [nx, ny, nz]`.
    pub fn new(dims: [usize; 3], request: &PlanRequest) -> Result<Plan, Error> {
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
            KernelChoice::Auto => false,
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
        let roundoff = F32_FLOOR;
        let candidate = |shape: KernelShape| -> Result<Plan, Error> {
            let fit_target = (eps * 0.02).max(2e-8);
            let (table, _) = KernelTable::fit_to(&shape, fit_target)?;
            let kernel = kernel_error(&table, !shape.family.is_classic(), dims, grid);
            Ok(Plan {
                dims,
                grid,
                shape,
                table,
                estimate: ErrorEstimate { kernel, roundoff },
                tolerance: eps,
            })
        };
        let plan = match request.kernel {
            KernelChoice::Fixed(shape) => candidate(shape)?,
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
        let total = plan.estimate.total();
        if total > eps && !request.best_effort {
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
    /// The kernel chosen.
    pub fn kernel(&self) -> KernelShape {
        self.shape
    }
    /// The kernel as the slice loop evaluates it.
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

    /// Spectrum length in complex elements: the Hermitian half `(Mx/2+1) x My x Mz`.
    pub fn spectrum_len(&self) -> usize {
        half_len(self.grid[0]) * self.grid[1] * self.grid[2]
    }

    /// Scratch length for `prepare`, in complex elements.
    pub fn prepare_scratch_len(&self) -> usize {
        crate::prepare::scratch_len(self.dims, self.grid)
    }

    /// Exact memory for rendering one image of `size` from the worst-case view (what static
    /// placement needs). Use [`Plan::memory_for_view`] for one known view.
    pub fn memory(&self, size: ImageSize) -> Memory {
        let [lu, lv] = worst_slice_grid(self.dims, size);
        self.memory_with(size, lu, lv)
    }

    /// Exact memory for rendering `view` at `size`.
    pub fn memory_for_view(&self, view: &View, size: ImageSize) -> Result<Memory, Error> {
        let cam = Camera::new(view, size, self.dims)?;
        Ok(self.memory_with(size, cam.lu, cam.lv))
    }

    fn memory_with(&self, size: ImageSize, lu: usize, lv: usize) -> Memory {
        Memory {
            spectrum: self.spectrum_len(),
            prepare_scratch: self.prepare_scratch_len(),
            workspace: crate::image::workspace_len(lu, lv),
            image: size.width * size.height,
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

/// [`Plan::spectrum_len`] for `dims` at `sigma`, in `const` context.
pub const fn spectrum_len_for(dims: [usize; 3], sigma: f64) -> usize {
    let g = [
        grid_len_for(dims[0], sigma),
        grid_len_for(dims[1], sigma),
        grid_len_for(dims[2], sigma),
    ];
    (g[0] / 2 + 1) * g[1] * g[2]
}

/// [`Plan::prepare_scratch_len`] for `dims` at `sigma`, in `const` context.
pub const fn prepare_scratch_len_for(dims: [usize; 3], sigma: f64) -> usize {
    let g = [
        grid_len_for(dims[0], sigma),
        grid_len_for(dims[1], sigma),
        grid_len_for(dims[2], sigma),
    ];
    crate::prepare::scratch_len(dims, g)
}

/// The render workspace for any view of `dims` at `size` ([`Plan::memory`]'s worst case), in
/// `const` context.
pub const fn workspace_len_for(dims: [usize; 3], size: ImageSize) -> usize {
    let [lu, lv] = worst_slice_grid(dims, size);
    crate::image::workspace_len(lu, lv)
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
    // reach is tuned, and the search stops at the first tuned plan that meets eps.
    let mut best: Option<Plan> = None;
    for width in 2..=MAX_WIDTH {
        let beta0 = default_beta(width, sigma);
        let first = candidate(KernelShape {
            family,
            width,
            beta: beta0,
        })?;
        let plan = if first.estimate.total() <= 4.0 * eps || width == MAX_WIDTH {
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
        if p1.estimate.kernel < p2.estimate.kernel {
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
    Ok(if p1.estimate.kernel < p2.estimate.kernel {
        p1
    } else {
        p2
    })
}

/// Offsets u sampled per axis, and positions x.
const U_SAMPLES: usize = 16;
const X_SAMPLES: usize = 24;

/// The kernel part of the error estimate, the worse of two kinds of view:
/// - oblique views see every axis at offsets spread over the cell: the axes' mean (bias) errors
///   add coherently and their fluctuations in quadrature, `(sum |mu_d|)^2 + sum var_d`;
/// - axis-aligned views (and views in a coordinate plane) sample some axes at one offset for
///   the whole slice (a grid-aligned frequency, or a slice grid commensurate with the padded
///   grid), so those errors add coherently, `sum_d |e_d(u_aligned)|`.
fn kernel_error(table: &KernelTable, deapodize: bool, dims: [usize; 3], grid: [usize; 3]) -> f64 {
    let transform = table.transform();
    let mut errors = [AxisError::default(); 3];
    for d in 0..3 {
        // Axes of equal length and grid (a cubic volume) share one measurement.
        errors[d] = match (0..d).find(|&e| dims[e] == dims[d] && grid[e] == grid[d]) {
            Some(same) => errors[same],
            None => axis_error(table, &transform, deapodize, dims[d], grid[d]),
        };
    }
    let bias: f64 = errors.iter().map(|e| e.mean).sum();
    let var: f64 = errors
        .iter()
        .map(|e| (e.rms * e.rms - e.mean * e.mean).max(0.0))
        .sum();
    let oblique = libm::sqrt(bias * bias + var);
    let aligned: f64 = errors.iter().map(|e| e.aligned).sum();
    oblique.max(aligned)
}

/// The 1D gridding error of one axis, each figure at its worst position.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct AxisError {
    /// Magnitude of the mean over offsets u in the cell.
    pub mean: f64,
    /// RMS over offsets u in the cell.
    pub rms: f64,
    /// At the offset of a grid-aligned frequency (0 for even widths, 1/2 for odd).
    pub aligned: f64,
}

/// The relative error `e(u, x)` of the 1D gridding identity, summarised over offsets, at the
/// worst position.
pub(crate) fn axis_error(
    table: &KernelTable,
    transform: &KernelTransform,
    deapodize: bool,
    n: usize,
    m: usize,
) -> AxisError {
    let w = table.width();
    let half = (n as f64 - 1.0) * 0.5;
    let aligned_u = if w.is_multiple_of(2) { 0.0 } else { 0.5 };
    let mut out = AxisError::default();
    let positions = if n == 1 { 1 } else { X_SAMPLES + 1 };
    for ix in 0..positions {
        let x = if n == 1 {
            0.0
        } else {
            -half + 2.0 * half * ix as f64 / X_SAMPLES as f64
        };
        let xi = x / m as f64;
        let corr = if deapodize { transform.at(xi) } else { 1.0 };
        let error_at = |u: f64| {
            let mut acc = Complex64::new(0.0, 0.0);
            for t in 0..w {
                let s = crate::kernel::table::tap_argument(w, t, u);
                let (sn, cs) = libm::sincos(2.0 * core::f64::consts::PI * s * xi);
                acc += Complex64::new(cs, sn) * table.value(t, u);
            }
            acc / corr - 1.0
        };
        let mut sum = Complex64::new(0.0, 0.0);
        let mut sum_sq = 0.0;
        for iu in 0..U_SAMPLES {
            let e = error_at((iu as f64 + 0.5) / U_SAMPLES as f64);
            sum += e;
            sum_sq += e.norm_sqr();
        }
        out.mean = out.mean.max((sum / U_SAMPLES as f64).norm());
        out.rms = out.rms.max(libm::sqrt(sum_sq / U_SAMPLES as f64));
        out.aligned = out.aligned.max(error_at(aligned_u).norm());
    }
    out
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
    fn const_sizes_match_the_plan() {
        for dims in [[16, 16, 16], [30, 28, 32], [1, 7, 100], [5, 3, 2]] {
            for sigma in [1.25, 2.0, 3.0] {
                let req = PlanRequest {
                    sigma,
                    ..PlanRequest::tolerance(1e-3)
                };
                let plan = Plan::new(dims, &req).unwrap();
                assert_eq!(spectrum_len_for(dims, sigma), plan.spectrum_len());
                assert_eq!(
                    prepare_scratch_len_for(dims, sigma),
                    plan.prepare_scratch_len()
                );
                let size = ImageSize {
                    width: 20,
                    height: 9,
                };
                assert_eq!(workspace_len_for(dims, size), plan.memory(size).workspace);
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
