//! Stages 2 and 3 per view, on the team: slice -> inverse 2D FFT -> image, with fvr-core's
//! contract (`fvr_core::render` and `fvr_core::image`: per-view kernels of the depth cue,
//! shading multiplier, half-pixel phase, Nyquist symmetrisation, crop, cue-weighted box term).
//!
//! Two phases per view, in one parallel region (one scoped spawn per helper thread, a barrier
//! between the phases):
//!
//! 1. Thread t owns the column block `a in c_t..c_{t+1}` of the half-plane slice (block edges on
//!    multiples of 4 columns, so a block row is whole `f32x8` vectors) for every channel. It
//!    fills the block row by row (an ordered walk along each slice row: consecutive points share
//!    most of their taps), with the half-pixel phase, the `1 / (Lu Lv)` normalisation and the
//!    shading multiplier folded into each value; the per-point setup is done once and serves
//!    every channel. Then it symmetrises the Nyquist row (and column, in the last block) and
//!    runs the column inverse FFTs of its block with the vertical FFT: no other thread's data is
//!    touched.
//! 2. After the barrier, thread t takes a share of the image rows of every channel: for each,
//!    it gathers the slice row from every block, untangles it and runs one rustfft complex FFT
//!    of `Lu/2` (the complex-to-real row), crops into the image row, and adds the box term.
//!
//! Per-view kernels ([`Renderer::render_frame`]): a plain view uses the plan's real tables on
//! the width-specialised fast path ([`crate::slice`]); the exponential cue and the paper's
//! widened filter use their complex per-axis tables on the table fast path ([`crate::cued`]);
//! the linear and Taylor cues (jet-valued weights) the same table setup with the jet sums of
//! [`crate::jets`], their few declined points by fvr-core's scalar `Interpolator::at`.
//!
//! The blocks, scratch and line buffers live in the [`Renderer`] and only grow; FFT plans are
//! cached per length. A view allocates no buffer beyond its per-view kernel tables (one box).

use crate::cued::{fill_block_tables, x_layout, TableSetup, TableTaps};
use crate::jets::{jet_finish, JetCue, JetTables};
use crate::lsq::{CueTable, LsAxis};
use crate::prepare::SpectrumBuf;
use crate::rfft::RealLine;
use crate::simd::Vector;
use crate::slice::{fill_block, Band, BlockOut, Setup, Shading};
use crate::slice::{point_frequency, walk_along_up, walk_block, CHUNK};
use crate::team::Team;
use crate::vfft::{row_vectors, Direction, VPlan};
use fvr_core::band::{self, Bounds};
use fvr_core::camera::box_chord;
use fvr_core::error::Buffer;
use fvr_core::kernel::view::{ComplexTable, TapValues};
use fvr_core::plan::Weights;
use fvr_core::render::view_estimate;
use fvr_core::slice::{
    jet_size, row_frequency, AxisKernel, Jet, JetInterpolator, JetWeight, JET_LEN,
};
use fvr_core::{Camera, DepthCue, Error, Frame, FrameReport, ImageSize, Light, Spectrum, View};
use num_complex::Complex32;
use rustfft::FftPlanner;
use std::sync::RwLock;
use wide::{f32x16, f32x8};

/// Something a [`Renderer`] can slice: fvr-core's borrowed [`Spectrum`] or a [`SpectrumBuf`].
pub trait SpectrumSource<'a> {
    /// The borrowed spectrum.
    fn spectrum(self) -> Result<Spectrum<'a>, Error>;
}

impl<'a> SpectrumSource<'a> for &Spectrum<'a> {
    fn spectrum(self) -> Result<Spectrum<'a>, Error> {
        Ok(*self)
    }
}

impl<'a> SpectrumSource<'a> for &'a SpectrumBuf {
    fn spectrum(self) -> Result<Spectrum<'a>, Error> {
        SpectrumBuf::spectrum(self)
    }
}

/// One column block of the slice (all channels), filled by whichever thread claims it.
#[derive(Default)]
struct Block {
    cols: std::ops::Range<usize>,
    /// Vectors per row.
    v: usize,
    /// Per channel, rows `0..=Lv` of `v` vectors (channel c from `c * (Lv + 1) * v`).
    data: Vec<f32x8>,
    /// Stockham scratch, `Lv` rows.
    scratch: Vec<f32x8>,
    /// A copy of `data` kept by the benchmark hooks.
    saved: Vec<f32x8>,
    /// Per channel, the bounds of the points this block left out ([`fvr_core::band`]).
    tail: Vec<f64>,
}

/// Vectors (4 columns each) per column block of the slice, at most. Phase 1 hands the blocks
/// out one at a time to whichever thread is free: a view's cost is far from even across its
/// columns (the points near the Hermitian plane `kx = 0` or the x Nyquist take two windows, the
/// share of new spectrum lines per point varies, and the band leaves out more of the outer
/// columns), so halving the columns between two threads left one waiting 10-40% of the slice
/// time on many views. Blocks of 16 columns keep each block's column FFTs batching 4 vectors,
/// but one such block is a ninth of a 256^2 slice, and at 1e-6 the thread that took the last
/// one finished 0.4-0.6 ms after the other (`examples/views.rs`, N = 128, 2 threads); so the
/// blocks shrink towards the end ([`block_columns`]: 16 columns while more than 48 remain,
/// then 8 while more than 16 remain, then 4) and the wait is a fraction of a 4-column block.
/// Fixed, not per thread count: every point's value and every column FFT are the same with 1,
/// 2 or 3 threads, bit for bit.
const BLOCK_VECTORS: usize = 4;

/// The column ranges of the slice blocks for `cols` columns (see [`BLOCK_VECTORS`]).
fn block_columns(cols: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
    let mut start = 0;
    std::iter::from_fn(move || {
        let left = cols.checked_sub(start).filter(|&l| l > 0)?;
        let size = if left > 48 {
            4 * BLOCK_VECTORS
        } else if left > 16 {
            8
        } else {
            4
        };
        let range = start..(start + size).min(cols);
        start = range.end;
        Some(range)
    })
}

/// One thread's buffers for the row transforms.
#[derive(Default)]
struct Rows {
    spec: Vec<Complex32>,
    packed: Vec<Complex32>,
    fft: Vec<Complex32>,
    /// Seconds this thread spent in the last phase 1 (the blocks it claimed).
    busy1: f64,
    /// Seconds this thread spent in the last phase 2.
    busy: f64,
}

/// Plans and tables for one slice grid Lu x Lv.
struct GridPlans {
    lu: usize,
    lv: usize,
    column: VPlan,
    row: RealLine,
}

/// How the jet coefficients of the linear and Taylor cues make the slice value.
#[derive(Clone, Copy, Debug)]
enum JetMix {
    Linear { average: f64, slope: f64 },
    Taylor { r: f64, order: usize },
}

impl JetMix {
    /// (transform of q w, transform of q w'), as fvr-core combines them.
    #[inline]
    fn combine(&self, c: &JetWeight) -> (Complex32, Complex32) {
        match *self {
            JetMix::Linear { average, slope } => (
                c.c[0] * average as f32 + c.c[1] * slope as f32,
                c.c[0] * slope as f32,
            ),
            JetMix::Taylor { r, order } => {
                let mut sum = Complex32::new(0.0, 0.0);
                let mut lower = Complex32::new(0.0, 0.0);
                for m in 0..=order {
                    sum += c.c[m];
                    if m < order {
                        lower += c.c[m];
                    }
                }
                (sum, lower * (-r) as f32)
            }
        }
    }
}

/// The per-view interpolation weights of a frame.
enum Kernels {
    /// The plan's real tables (fast path per width, general path for w > 8).
    Plain,
    /// Complex per-axis tables (exponential cue with kernel weights, paper's route).
    Tables(Box<[ComplexTable; 3]>),
    /// The exponential cue's least-squares tables, built by [`crate::lsq`].
    Cue(Box<[CueTable; 3]>),
    /// Jet tables (linear and Taylor cues): the table setup with jet sums.
    Jets(Box<[JetTables; 3]>, JetMix),
}

/// Everything one view renders with: kernels, shading, box-term weight.
struct Job {
    kernels: Kernels,
    shade: Option<Shading>,
    /// Light for the jet cues' shading (`diffuse (2 pi i k.L F - V.L F')`).
    jet_light: Option<(Light, [f64; 3])>,
    cue: DepthCue,
    ambient: f64,
}

impl Job {
    fn plain() -> Job {
        Job {
            kernels: Kernels::Plain,
            shade: None,
            jet_light: None,
            cue: DepthCue::None,
            ambient: 1.0,
        }
    }
}

/// Renders views of one spectrum, or of the channels of one plan, reusing its workspaces
/// across views.
pub struct Renderer<'a> {
    spectra: Vec<Spectrum<'a>>,
    datas: Vec<&'a [f32]>,
    setup: Setup,
    team: Team,
    blocks: Vec<RwLock<Block>>,
    rows: Vec<Rows>,
    planner: FftPlanner<f32>,
    plans: Vec<GridPlans>,
    pu: Vec<Complex32>,
    pv: Vec<Complex32>,
    /// View-independent least-squares systems per (samples, grid, width).
    lsq: Vec<LsAxis>,
    /// One-thread renderers of [`Renderer::render_batch`], one per thread, made on first use.
    workers: Vec<Renderer<'a>>,
    /// Whether unlit plain and exponentially cued views leave out the points their tolerance
    /// does not need.
    band: bool,
    /// Per channel, the band bounds of plain views (empty unless every channel has an
    /// envelope).
    bounds: Vec<Bounds>,
    /// Per channel, the bounds of the view being rendered (plain, or its cue's kernels).
    cut: Vec<Bounds>,
    /// Views whose band missed the check and were rendered again whole.
    band_misses: usize,
}

impl<'a> Renderer<'a> {
    /// A renderer over `spectrum` (either backend's) on `threads` threads (0: one per core).
    pub fn new(spectrum: impl SpectrumSource<'a>, threads: usize) -> Result<Renderer<'a>, Error> {
        Renderer::channels([spectrum.spectrum()?], threads)
    }

    /// A renderer over the channels of a colour scene: spectra prepared with one plan (same
    /// dims, grid and kernel), rendered together by [`Renderer::render_channels`] with one
    /// per-view kernel build and one per-point setup for all of them.
    pub fn channels(
        spectra: impl IntoIterator<Item = Spectrum<'a>>,
        threads: usize,
    ) -> Result<Renderer<'a>, Error> {
        let spectra: Vec<Spectrum<'a>> = spectra.into_iter().collect();
        let Some(first) = spectra.first() else {
            return Err(Error::SpectrumMismatch);
        };
        let plan = first.plan();
        if spectra.iter().any(|s| {
            s.plan().dims() != plan.dims()
                || s.plan().grid() != plan.grid()
                || s.plan().kernel() != plan.kernel()
                || s.plan().axis_tables() != plan.axis_tables()
                || s.data().len() != first.data().len()
        }) {
            return Err(Error::SpectrumMismatch);
        }
        let team = Team::new(threads);
        let t = team.threads();
        let bounds = spectra
            .iter()
            .map(Bounds::plain)
            .collect::<Option<Vec<_>>>()
            .unwrap_or_default();
        Ok(Renderer {
            datas: spectra
                .iter()
                .map(|s| bytemuck::cast_slice(s.data()))
                .collect(),
            setup: Setup::new(first),
            spectra,
            team,
            blocks: Vec::new(),
            rows: (0..t).map(|_| Rows::default()).collect(),
            planner: FftPlanner::new(),
            plans: Vec::new(),
            pu: Vec::new(),
            pv: Vec::new(),
            lsq: Vec::new(),
            workers: Vec::new(),
            band: true,
            bounds,
            band_misses: 0,
            cut: Vec::new(),
        })
    }

    /// Whether plain and exponentially cued views (without light) of spectra with a recorded
    /// envelope ([`crate::SpectrumBuf::record_envelope`]) leave out the slice points their
    /// tolerance does not need ([`fvr_core::band`]; on by default). Off, every point is
    /// rendered.
    pub fn set_band(&mut self, on: bool) {
        self.band = on;
        for w in &mut self.workers {
            w.band = on;
        }
    }

    /// Views so far (batch workers included) whose band missed its check against the image
    /// made and which were rendered again with every point: each cost about two views.
    pub fn band_misses(&self) -> usize {
        self.band_misses + self.workers.iter().map(|w| w.band_misses).sum::<usize>()
    }

    /// Threads used per view.
    pub fn threads(&self) -> usize {
        self.team.threads()
    }

    /// The (first) spectrum rendered.
    pub fn spectrum(&self) -> &Spectrum<'a> {
        &self.spectra[0]
    }

    /// Channels rendered per view.
    pub fn channel_count(&self) -> usize {
        self.spectra.len()
    }

    /// Renders the plain `view` at `size` into `image` (row-major, row 0 at the top; at least
    /// `width * height` values). Returns the camera used.
    pub fn render(
        &mut self,
        view: &View,
        size: ImageSize,
        image: &mut [f32],
    ) -> Result<Camera, Error> {
        self.render_frame(&Frame::plain(*view, size), image)
            .map(|r| r.camera)
    }

    /// Renders `frame` (any depth cue, optional shading) into `image`, as fvr-core's
    /// `render` does: same kernels, same estimate, same errors.
    pub fn render_frame(&mut self, frame: &Frame, image: &mut [f32]) -> Result<FrameReport, Error> {
        self.render_channels(frame, &mut [image])
    }

    /// Renders `frame` of every channel into `images` (one per channel, in order), as
    /// fvr-core's `render_channels` does.
    pub fn render_channels(
        &mut self,
        frame: &Frame,
        images: &mut [&mut [f32]],
    ) -> Result<FrameReport, Error> {
        if images.len() != self.spectra.len() {
            return Err(Error::SpectrumMismatch);
        }
        let plan = self.spectra[0].plan();
        frame.cue.validate()?;
        let light = match frame.light {
            Some(l) => Some((l, l.unit()?)),
            None => None,
        };
        let camera = Camera::new(&frame.view, frame.size, plan.dims())?;
        let (job, mut report) =
            build_job(&self.spectra, plan, frame, light, camera, &mut self.lsq)?;
        // Leave out what the kernel's share of the tolerance leaves room for; check the bound
        // of what was left out against the image made, and render every point if it misses.
        let budget2 = band::budget2(plan.tolerance(), report.estimate);
        let cut = match (&job.kernels, &job.shade) {
            _ if !self.band || self.bounds.is_empty() => false,
            (Kernels::Plain, None) => {
                self.cut.clone_from(&self.bounds);
                true
            }
            (Kernels::Cue(axes), None) => {
                let axes: [&dyn TapValues; 3] = [&axes[0], &axes[1], &axes[2]];
                self.cut.clear();
                for s in &self.spectra {
                    // Every channel has an envelope (`bounds` is not empty).
                    if let Some(env) = s.envelope() {
                        self.cut.push(Bounds::new(env, plan.grid(), axes));
                    }
                }
                true
            }
            _ => false,
        };
        let band = if cut {
            band::choose(&self.cut, camera.lu, camera.lv, budget2)
        } else {
            None
        };
        self.run_view(&camera, Some(&mut *images), Stages::ALL, &job, band)?;
        if band.is_some() {
            let worst = images
                .iter()
                .enumerate()
                .map(|(c, img)| {
                    let tail: f64 = self.blocks.iter().map(|b| read(b).tail[c]).sum();
                    band::left_out_error2(tail, &camera, img)
                })
                .fold(0.0f64, f64::max);
            if worst <= budget2 {
                report.estimate = (report.estimate.powi(2) + worst).sqrt();
                report.band = band.map(f64::sqrt);
            } else {
                self.band_misses += 1;
                self.run_view(&camera, Some(&mut *images), Stages::ALL, &job, None)?;
            }
        }
        for image in images.iter() {
            fvr_core::image::check_finite(image, &camera)?;
        }
        Ok(report)
    }

    /// Renders many frames at once, each whole view on one thread: the team's threads take
    /// the frames one at a time (in order, whichever is free), each with its own workspaces,
    /// so there is one spawn per batch instead of per view, no barrier, and no image row
    /// gathered across cores. This is the throughput mode (turntables, benchmarks against the
    /// batch mode of NUFFT libraries); [`Renderer::render_channels`] is the latency mode (one
    /// view split over the threads).
    ///
    /// `images[i]` receives frame `i` of every channel, channel `c` at offset
    /// `c * width * height` (so it holds at least `channels * width * height` values of frame
    /// `i`'s size). Each image is exactly what `render_channels` writes for that frame (the
    /// same kernels, the same sums in the same order: bit for bit). Returns the frames' reports
    /// in order. Every image is checked before any is rendered; if a frame fails
    /// (a tolerance the view cannot meet, say), the error of the first failing frame is
    /// returned and the other images hold their frames (a failed frame's image is unspecified).
    pub fn render_batch(
        &mut self,
        frames: &[Frame],
        images: &mut [&mut [f32]],
    ) -> Result<Vec<FrameReport>, Error> {
        if images.len() != frames.len() {
            return Err(Error::BufferSize {
                buffer: Buffer::Image,
                needed: frames.len(),
                got: images.len(),
            });
        }
        let channels = self.spectra.len();
        for (f, img) in frames.iter().zip(images.iter()) {
            let needed = f
                .size
                .width
                .checked_mul(f.size.height)
                .and_then(|n| n.checked_mul(channels))
                .ok_or(Error::InvalidImageSize {
                    width: f.size.width,
                    height: f.size.height,
                })?;
            if img.len() < needed {
                return Err(Error::BufferSize {
                    buffer: Buffer::Image,
                    needed,
                    got: img.len(),
                });
            }
        }
        let threads = self.team.threads().min(frames.len());
        if threads <= 1 {
            return frames
                .iter()
                .zip(images.iter_mut())
                .map(|(f, img)| self.render_channels(f, &mut channel_images(f, img, channels)))
                .collect();
        }
        while self.workers.len() < threads {
            let mut worker = Renderer::channels(self.spectra.iter().copied(), 1)?;
            worker.band = self.band;
            self.workers.push(worker);
        }
        // Each image is claimed by exactly one thread (the counter hands out each index once);
        // the lock only satisfies the borrow checker and is never contended.
        let slots: Vec<std::sync::Mutex<&mut [f32]>> = images
            .iter_mut()
            .map(|img| std::sync::Mutex::new(&mut **img))
            .collect();
        let next = std::sync::atomic::AtomicUsize::new(0);
        let work = |worker: &mut Renderer<'a>| {
            let mut done = Vec::new();
            loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(frame) = frames.get(i) else {
                    return done;
                };
                let mut img = slots[i].lock().unwrap_or_else(|e| e.into_inner());
                let r =
                    worker.render_channels(frame, &mut channel_images(frame, &mut img, channels));
                done.push((i, r));
            }
        };
        let mut results: Vec<Option<Result<FrameReport, Error>>> =
            (0..frames.len()).map(|_| None).collect();
        std::thread::scope(|s| {
            let (first, rest) = self.workers[..threads].split_at_mut(1);
            let helpers: Vec<_> = rest.iter_mut().map(|w| s.spawn(|| work(w))).collect();
            let mut all = work(&mut first[0]);
            for h in helpers {
                match h.join() {
                    Ok(done) => all.extend(done),
                    // A panic is a bug, not bad input: pass it on rather than hide it.
                    Err(panic) => std::panic::resume_unwind(panic),
                }
            }
            for (i, r) in all {
                results[i] = Some(r);
            }
        });
        results
            .into_iter()
            // Every index was handed out once, so every frame has its result.
            .map(|r| r.unwrap_or(Err(Error::SpectrumMismatch)))
            .collect()
    }

    /// The slice stage alone (slice with phases, symmetrisation), for benchmarks.
    #[doc(hidden)]
    pub fn bench_slice(&mut self, camera: &Camera) -> Result<(), Error> {
        self.run_view(
            camera,
            None,
            Stages {
                slice: true,
                columns: false,
            },
            &Job::plain(),
            None,
        )
    }

    /// The slice stage alone for `frame` (its cue and light), for benchmarks.
    #[doc(hidden)]
    pub fn bench_slice_frame(&mut self, frame: &Frame) -> Result<(), Error> {
        let plan = self.spectra[0].plan();
        let light = match frame.light {
            Some(l) => Some((l, l.unit()?)),
            None => None,
        };
        let camera = Camera::new(&frame.view, frame.size, plan.dims())?;
        let (job, _) = build_job(&self.spectra, plan, frame, light, camera, &mut self.lsq)?;
        self.run_view(
            &camera,
            None,
            Stages {
                slice: true,
                columns: false,
            },
            &job,
            None,
        )
    }

    /// The slice values of channel 0 at the points `(a, ib)` (column `a < Lu/2`, row `ib` in
    /// FFT order, not the Nyquist row) for `frame`, with the half-pixel phase and the
    /// normalisation divided out again: `Q(k)` (times the shading multiplier) at
    /// `k = camera.frequency(a, row_frequency(ib))`. For accuracy checks of the slice stage.
    #[doc(hidden)]
    pub fn bench_slice_points(
        &mut self,
        frame: &Frame,
        points: &[(usize, usize)],
    ) -> Result<Vec<Complex32>, Error> {
        self.bench_slice_frame(frame)?;
        let plan = self.spectra[0].plan();
        let camera = Camera::new(&frame.view, frame.size, plan.dims())?;
        let lv = camera.lv;
        let mut out = Vec::with_capacity(points.len());
        for &(a, ib) in points {
            let bad = Error::InvalidRows {
                start: ib,
                end: ib + 1,
                height: lv,
            };
            if a >= camera.lu / 2 || ib >= lv || ib == lv / 2 {
                return Err(bad);
            }
            let lock = self
                .blocks
                .iter()
                .find(|b| read(b).cols.contains(&a))
                .ok_or(bad)?;
            let b = read(lock);
            let row: &[Complex32] = bytemuck::cast_slice(&b.data[ib * b.v..][..b.v]);
            out.push(row[a - b.cols.start] / (self.pu[a] * self.pv[ib]));
        }
        Ok(out)
    }

    /// Seconds each thread worked in the last view's two phases (`[phase 1, phase 2]` per
    /// thread): on a shared machine, the largest share per phase plus the fork/join cost is
    /// what an uncontended run would take.
    #[doc(hidden)]
    pub fn bench_busy(&self) -> Vec<[f64; 2]> {
        self.rows.iter().map(|r| [r.busy1, r.busy]).collect()
    }

    /// Saves the slice blocks phase 1 left, for [`Renderer::bench_image`].
    #[doc(hidden)]
    pub fn bench_save(&mut self) {
        for b in &mut self.blocks {
            let b = b.get_mut().unwrap_or_else(|e| e.into_inner());
            b.saved.clone_from(&b.data);
        }
    }

    /// Restores the blocks saved by [`Renderer::bench_save`] (untimed benchmark setup).
    #[doc(hidden)]
    pub fn bench_restore(&mut self) {
        for b in &mut self.blocks {
            let b = b.get_mut().unwrap_or_else(|e| e.into_inner());
            let n = b.saved.len().min(b.data.len());
            let (data, saved) = (&mut b.data, &b.saved);
            data[..n].copy_from_slice(&saved[..n]);
        }
    }

    /// The image stage alone (column FFTs, rows, crop, box term) on the restored slice.
    #[doc(hidden)]
    pub fn bench_image(&mut self, camera: &Camera, image: &mut [f32]) -> Result<(), Error> {
        self.run_view(
            camera,
            Some(&mut [image]),
            Stages {
                slice: false,
                columns: true,
            },
            &Job::plain(),
            None,
        )
    }

    fn grid_plans(&mut self, lu: usize, lv: usize) -> Result<usize, Error> {
        if let Some(i) = self.plans.iter().position(|p| p.lu == lu && p.lv == lv) {
            return Ok(i);
        }
        let column = VPlan::new(lv, Direction::Inverse).ok_or(Error::InvalidImageSize {
            width: lu,
            height: lv,
        })?;
        let row = RealLine::new(lu, true, &mut self.planner);
        self.plans.push(GridPlans {
            lu,
            lv,
            column,
            row,
        });
        Ok(self.plans.len() - 1)
    }

    /// One view on the team: every thread runs phase 1 on its own column block, waits at the
    /// barrier, then runs phase 2 on its share of the image rows (if `images` are given).
    fn run_view(
        &mut self,
        camera: &Camera,
        images: Option<&mut [&mut [f32]]>,
        stages: Stages,
        job: &Job,
        band: Option<f64>,
    ) -> Result<(), Error> {
        let (lu, lv) = (camera.lu, camera.lv);
        let (w, h) = (camera.size.width, camera.size.height);
        let channels = self.spectra.len();
        if let Some(imgs) = &images {
            for img in imgs.iter() {
                if img.len() < w * h {
                    return Err(Error::BufferSize {
                        buffer: Buffer::Image,
                        needed: w * h,
                        got: img.len(),
                    });
                }
            }
        }
        let pi = self.grid_plans(lu, lv)?;
        let cols = lu / 2 + 1;
        let (even_w, even_h) = (w.is_multiple_of(2), h.is_multiple_of(2));
        // Half-pixel phases as fvr-core computes them; 1/(Lu Lv) (a power of two: exact) in pv.
        let tau = 2.0 * core::f64::consts::PI;
        self.pu.clear();
        self.pu.extend((0..cols).map(|a| {
            let ph = if even_w {
                tau * 0.5 * a as f64 / lu as f64
            } else {
                0.0
            };
            Complex32::new(ph.cos() as f32, ph.sin() as f32)
        }));
        let scale = 1.0 / (lu as f32 * lv as f32);
        self.pv.clear();
        self.pv.extend((0..=lv).map(|ib| {
            let fb = row_frequency(ib, lv) as f64;
            let ph = if even_h {
                tau * 0.5 * fb / lv as f64
            } else {
                0.0
            };
            Complex32::new(ph.cos() as f32, ph.sin() as f32) * scale
        }));
        let threads = self.team.threads();
        let nblocks = block_columns(cols).count();
        if self.blocks.len() < nblocks {
            self.blocks.resize_with(nblocks, Default::default);
        }
        let mut ranges = block_columns(cols);
        for b in self.blocks.iter_mut() {
            let b = b.get_mut().unwrap_or_else(|e| e.into_inner());
            b.cols = ranges.next().unwrap_or(cols..cols);
            b.v = row_vectors(b.cols.len()).max(1);
            grow(&mut b.data, channels * (lv + 1) * b.v);
            grow(&mut b.scratch, lv * b.v);
            b.tail.clear();
            b.tail.resize(channels, 0.0);
        }
        let line = &self.plans[pi].row;
        for r in &mut self.rows {
            grow(&mut r.spec, cols);
            grow(&mut r.packed, lu / 2);
            grow(&mut r.fft, line.scratch_len());
        }
        let backgrounds: Vec<f32> = self
            .spectra
            .iter()
            .map(|s| (s.background() as f64 * job.ambient) as f32)
            .collect();
        let ctx = ViewCtx {
            setup: &self.setup,
            spectra: &self.spectra,
            datas: &self.datas,
            camera,
            column: &self.plans[pi].column,
            line,
            pu: &self.pu,
            pv: &self.pv,
            blocks: &self.blocks[..nblocks],
            dims: self.spectra[0].plan().dims(),
            backgrounds: &backgrounds,
            job,
            stages,
            per: h.div_ceil(threads).max(1),
            band: band.map(|rc2| Band {
                rc2,
                bounds: &self.cut,
            }),
        };
        let barrier = std::sync::Barrier::new(threads);
        // Per thread, its share of the rows of every channel's image.
        let mut outs: Vec<Vec<&mut [f32]>> = (0..threads).map(|_| Vec::new()).collect();
        let have_images = images.is_some();
        if let Some(imgs) = images {
            for img in imgs.iter_mut() {
                for (t, chunk) in img[..w * h].chunks_mut(ctx.per * w).enumerate() {
                    if let Some(o) = outs.get_mut(t) {
                        o.push(chunk);
                    }
                }
            }
        }
        let mut shares = self
            .rows
            .iter_mut()
            .zip(outs)
            .enumerate()
            .map(|(t, (r, o))| (t, r, o));
        let next = std::sync::atomic::AtomicUsize::new(0);
        let work = |(t, rows, out): (usize, &mut Rows, Vec<&mut [f32]>)| {
            let start = std::time::Instant::now();
            loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if i >= nblocks {
                    break;
                }
                ctx.phase1(i);
            }
            rows.busy1 = start.elapsed().as_secs_f64();
            if threads > 1 {
                barrier.wait();
            }
            if have_images && out.len() == channels {
                ctx.phase2(t, rows, out);
            } else {
                rows.busy = 0.0;
            }
        };
        if threads == 1 {
            shares.for_each(work);
        } else {
            std::thread::scope(|s| {
                let first = shares.next();
                for item in shares {
                    s.spawn(|| work(item));
                }
                if let Some(item) = first {
                    work(item);
                }
            });
        }
        Ok(())
    }
}

/// The per-view kernels, shading and report of `frame`, exactly as fvr-core's
/// `render_channels` decides them (estimate, checks and errors included).
fn build_job(
    spectra: &[Spectrum],
    plan: &fvr_core::Plan,
    frame: &Frame,
    light: Option<(Light, [f64; 3])>,
    camera: Camera,
    cache: &mut Vec<LsAxis>,
) -> Result<(Job, FrameReport), Error> {
    let dir = camera.dir;
    let fit_target = plan.fit_target();
    let mut estimate = view_estimate(spectra, &DepthCue::None, dir, None);
    let mut kernel_width = plan.kernel().width;
    let shading = |r: f64| light.map(|(l, unit)| Shading::new(&l, unit, dir, r));
    let cue = frame.cue.effective();
    // As fvr-core: under a kernel fitted to one volume, every view but an exponential one
    // rests on the plain weights, judged by the spectra's own profiles.
    if !matches!(cue, DepthCue::Exponential { .. }) {
        plan.check_plain_view(estimate)?;
    }
    let (kernels, shade, jet_light) = match cue {
        DepthCue::None => (Kernels::Plain, shading(0.0), None),
        DepthCue::Exponential { extinction: r } => {
            // The view's own data-aware estimate from the tables it renders with, judged by
            // fvr-core's rule (`Plan::check_exponential_view`).
            let estimate_of = |t: [&dyn TapValues; 3]| view_estimate(spectra, &cue, dir, Some(t));
            let (kernels, view) = if plan.weights() == Weights::LeastSquares {
                let degree = plan.table().degree();
                let mut table = |d: usize, w: usize| {
                    crate::lsq::cached(cache, plan, w, d)?.table(r * dir[d], degree, fit_target)
                };
                let (axes, e) = plan.exponential_view(r, dir, &mut table, estimate_of)?;
                kernel_width = axes.iter().map(|a| a.width()).max().unwrap_or(kernel_width);
                (Kernels::Cue(Box::new(axes)), e)
            } else {
                let axes = [0, 1, 2].map(|d| plan.exponential_table(d, r * dir[d], fit_target));
                let axes = [axes[0]?, axes[1]?, axes[2]?];
                let e = estimate_of([&axes[0], &axes[1], &axes[2]]);
                kernel_width = axes.iter().map(|a| a.width()).max().unwrap_or(kernel_width);
                (Kernels::Tables(Box::new(axes)), e)
            };
            estimate = view;
            plan.check_exponential_view(r, estimate)?;
            (kernels, shading(r), None)
        }
        DepthCue::ExponentialConvolved {
            extinction: r,
            width,
        } => {
            let (w, axes) = plan.convolved_tables(dir, r, width)?;
            kernel_width = w;
            (Kernels::Tables(Box::new(axes)), shading(r), None)
        }
        DepthCue::Linear { average, slope } => (
            Kernels::Jets(
                Box::new(JetTables::for_view(plan, cache, dir, 1.0, 2)?),
                JetMix::Linear { average, slope },
            ),
            None,
            light,
        ),
        DepthCue::Taylor {
            extinction: r,
            order,
        } => (
            Kernels::Jets(
                Box::new(JetTables::for_view(plan, cache, dir, -r, order + 1)?),
                JetMix::Taylor { r, order },
            ),
            None,
            light,
        ),
    };
    Ok((
        Job {
            kernels,
            shade,
            jet_light,
            cue: frame.cue,
            ambient: light.map_or(1.0, |(l, _)| l.ambient),
        },
        FrameReport {
            camera,
            kernel_width,
            estimate,
            band: None,
        },
    ))
}

/// Which stages a view runs (all, or one alone for the benchmarks).
#[derive(Clone, Copy)]
struct Stages {
    slice: bool,
    columns: bool,
}

impl Stages {
    const ALL: Stages = Stages {
        slice: true,
        columns: true,
    };
}

/// Everything the threads of one view share (read-only, except each block under its lock).
struct ViewCtx<'v, 'a> {
    setup: &'v Setup,
    spectra: &'v [Spectrum<'a>],
    datas: &'v [&'a [f32]],
    camera: &'v Camera,
    column: &'v VPlan,
    line: &'v RealLine,
    pu: &'v [Complex32],
    pv: &'v [Complex32],
    blocks: &'v [RwLock<Block>],
    dims: [usize; 3],
    /// Per channel, the background times the ambient weight (the box term's constant).
    backgrounds: &'v [f32],
    job: &'v Job,
    stages: Stages,
    /// Image rows per thread.
    per: usize,
    /// The view's band, if it leaves points out.
    band: Option<Band<'v>>,
}

fn read(b: &RwLock<Block>) -> std::sync::RwLockReadGuard<'_, Block> {
    b.read().unwrap_or_else(|e| e.into_inner())
}

impl ViewCtx<'_, '_> {
    /// Phase 1 for block `i`: slice, symmetrise, column FFTs (every channel).
    fn phase1(&self, i: usize) {
        let Some(lock) = self.blocks.get(i) else {
            return;
        };
        let mut guard = lock.write().unwrap_or_else(|e| e.into_inner());
        let b = &mut *guard;
        if b.cols.is_empty() {
            return;
        }
        let (lu, lv) = (self.camera.lu, self.camera.lv);
        let stride = 4 * b.v;
        let per_channel = (lv + 1) * b.v;
        let channels = self.datas.len();
        if self.stages.slice {
            let out: &mut [num_complex::Complex32] =
                bytemuck::cast_slice_mut(&mut b.data[..channels * per_channel]);
            let o = BlockOut {
                cols: b.cols.clone(),
                out,
                stride,
                chan: (lv + 1) * stride,
                pu: self.pu,
                pv: self.pv,
                shade: self.job.shade,
                band: self.band,
                tail: &mut b.tail,
            };
            self.fill(o);
            for c in 0..channels {
                let out: &mut [Complex32] =
                    bytemuck::cast_slice_mut(&mut b.data[c * per_channel..][..per_channel]);
                symmetrise(out, stride, b.cols.clone(), lu, lv);
            }
        }
        if self.stages.columns {
            for c in 0..channels {
                let d = &mut b.data[c * per_channel..][..per_channel];
                self.column.run(d, &mut b.scratch, b.v, lv);
            }
        }
    }

    /// The slice values of block `o` by the job's kernels.
    fn fill(&self, o: BlockOut) {
        match &self.job.kernels {
            Kernels::Plain => {
                // Widths up to 8 get a fast path compiled for their widths (the planner's z
                // axis, or y and z, may be a tap narrower than x); wider kernels (and every
                // point the fast path declines) take the general one.
                macro_rules! fast {
                    ($v:ty, $n:tt, $ny:tt, $nz:tt, $nv:tt) => {
                        fill_block::<$v, $n, $ny, $nz, $nv>
                    };
                }
                let f = crate::plain_fast_path!(self.setup.widths(), fast, {
                    // Real kernels of 9..16 taps, and narrowed widths without a fast path of
                    // their own: the table fast path with the plan's real per-axis tables.
                    let tables = self.spectra[0].plan().axis_tables();
                    let setup = TableSetup::new(&self.spectra[0], tables);
                    return tables_dispatch(&setup, self.datas, self.camera, o);
                });
                f(self.setup, self.datas, self.camera, o)
            }
            Kernels::Tables(axes) => {
                let setup = TableSetup::new(&self.spectra[0], [&axes[0], &axes[1], &axes[2]]);
                tables_dispatch(&setup, self.datas, self.camera, o)
            }
            Kernels::Cue(axes) => {
                let setup = TableSetup::new(&self.spectra[0], [&axes[0], &axes[1], &axes[2]]);
                tables_dispatch(&setup, self.datas, self.camera, o)
            }
            Kernels::Jets(axes, mix) => self.fill_jets(axes, *mix, o),
        }
    }

    /// The linear and Taylor cues: the jets of fast points by [`crate::jets`] (SIMD), the
    /// others by fvr-core's scalar jet interpolation; then the cue's mix and the shading.
    fn fill_jets(&self, axes: &[JetTables; 3], mix: JetMix, o: BlockOut) {
        let len = axes.iter().map(|a| a.axis.len()).min().unwrap_or(1);
        match jet_size(len) {
            2 => self.fill_jets_sized::<2>(axes, len, mix, o),
            3 => self.fill_jets_sized::<3>(axes, len, mix, o),
            5 => self.fill_jets_sized::<5>(axes, len, mix, o),
            _ => self.fill_jets_sized::<JET_LEN>(axes, len, mix, o),
        }
    }

    /// [`ViewCtx::fill_jets`] for jets of the compiled size `L`.
    fn fill_jets_sized<const L: usize>(
        &self,
        axes: &[JetTables; 3],
        len: usize,
        mix: JetMix,
        o: BlockOut,
    ) {
        let views = [
            JetCue::<L>(&axes[0]),
            JetCue::<L>(&axes[1]),
            JetCue::<L>(&axes[2]),
        ];
        let setup = TableSetup::new(&self.spectra[0], [&views[0], &views[1], &views[2]]);
        match x_layout(setup.widths()[0]) {
            (8, 1) => self.jet_points::<f32x8, L, 1>(&setup, axes, len, mix, o),
            (16, 1) => self.jet_points::<f32x16, L, 1>(&setup, axes, len, mix, o),
            (8, _) => self.jet_points::<f32x8, L, 3>(&setup, axes, len, mix, o),
            _ => self.jet_points::<f32x16, L, 2>(&setup, axes, len, mix, o),
        }
    }

    /// Every point of block `o` for the jet cues, rows of `NV` vectors `V`.
    fn jet_points<V: Vector, const L: usize, const NV: usize>(
        &self,
        setup: &TableSetup<JetCue<L>>,
        axes: &[JetTables; 3],
        len: usize,
        mix: JetMix,
        o: BlockOut,
    ) {
        let interps: Vec<JetInterpolator> = self
            .spectra
            .iter()
            .map(|s| JetInterpolator::new(s, [&axes[0].axis, &axes[1].axis, &axes[2].axis]))
            .collect();
        let Some(&first) = self.datas.first() else {
            return;
        };
        let light = self.job.jet_light;
        let camera = self.camera;
        let dir = camera.dir;
        let widths = setup.widths();
        let inv_lu = 1.0 / camera.lu as f64;
        let mut taps = TableTaps::<Jet<L>>::default();
        let BlockOut {
            cols,
            out,
            stride,
            chan,
            pu,
            pv,
            ..
        } = o;
        walk_block(camera, walk_along_up(camera), cols, stride, CHUNK, |pts| {
            for p in pts {
                let k = point_frequency(camera, p.a as f64 * inv_lu, p.sv);
                let fast = setup.fast_setup(first, k, V::FLOATS * NV, &mut taps);
                for (c, interp) in interps.iter().enumerate() {
                    let jet = if fast {
                        jet_finish::<V, L, NV>(self.datas[c], widths, &taps).widen(len)
                    } else {
                        interp.at(k)
                    };
                    let (f, fd) = mix.combine(&jet);
                    let v = match light {
                        None => f,
                        Some((l, unit)) => {
                            let kl = k[0] * unit[0] + k[1] * unit[1] + k[2] * unit[2];
                            let vl = dir[0] * unit[0] + dir[1] * unit[1] + dir[2] * unit[2];
                            let grad =
                                Complex32::new(0.0, (2.0 * core::f64::consts::PI * kl) as f32);
                            f * l.ambient as f32 + (f * grad - fd * vl as f32) * l.diffuse as f32
                        }
                    };
                    out[c * chan + p.at] = v * (pu[p.a] * pv[p.ib]);
                }
            }
        });
    }

    /// Phase 2 for image rows `t * per ..` of every channel: gather, complex-to-real row,
    /// crop, box term.
    fn phase2(&self, t: usize, bufs: &mut Rows, outs: Vec<&mut [f32]>) {
        let start = std::time::Instant::now();
        let camera = self.camera;
        let (lu, lv) = (camera.lu, camera.lv);
        let (w, h) = (camera.size.width, camera.size.height);
        let cols = lu / 2 + 1;
        let top = ((h - 1) / 2) as i64;
        let left = (w / 2) as i64;
        let r0 = t * self.per;
        let spec = &mut bufs.spec[..cols];
        let packed = &mut bufs.packed[..lu / 2];
        for (c, out) in outs.into_iter().enumerate() {
            for (i, px) in out.chunks_mut(w).enumerate() {
                let r = r0 + i;
                let iv = (top - r as i64).rem_euclid(lv as i64) as usize;
                for lock in self.blocks {
                    let b = read(lock);
                    if b.cols.is_empty() {
                        continue;
                    }
                    let at = (c * (lv + 1) + iv) * b.v;
                    let src: &[Complex32] = bytemuck::cast_slice(&b.data[at..][..b.v]);
                    spec[b.cols.clone()].copy_from_slice(&src[..b.cols.len()]);
                }
                self.line.tangle_inverse(spec, packed);
                self.line.transform(packed, &mut bufs.fft);
                for (col, o) in px.iter_mut().enumerate() {
                    let iu = (col as i64 - left).rem_euclid(lu as i64) as usize;
                    let z = packed[iu / 2];
                    *o = if iu.is_multiple_of(2) { z.re } else { z.im };
                }
                let bg = self.backgrounds[c];
                if bg != 0.0 {
                    let cue = &self.job.cue;
                    for (col, o) in px.iter_mut().enumerate() {
                        let b = camera.pixel(r, col);
                        if let Some((t0, t1)) = box_chord(b, camera.dir, self.dims) {
                            *o += (bg as f64 * cue.integral(t0, t1)) as f32;
                        }
                    }
                }
            }
        }
        bufs.busy = start.elapsed().as_secs_f64();
    }
}

/// The table fast path for the x width of `setup`.
fn tables_dispatch<A>(setup: &TableSetup<A>, datas: &[&[f32]], camera: &Camera, o: BlockOut)
where
    A: AxisKernel<Offset = f32>,
    A::W: crate::slice::Weight,
{
    match x_layout(setup.widths()[0]) {
        (8, 1) => fill_block_tables::<A, f32x8, 1>(setup, datas, camera, o),
        (16, 1) => fill_block_tables::<A, f32x16, 1>(setup, datas, camera, o),
        (8, _) => fill_block_tables::<A, f32x8, 3>(setup, datas, camera, o),
        _ => fill_block_tables::<A, f32x16, 2>(setup, datas, camera, o),
    }
}

/// Frame `f`'s channel images inside one image of a [`Renderer::render_batch`] batch (channel
/// `c` at `c * width * height`): the layout the batch writes, for callers that read it back.
pub fn channel_images<'i>(f: &Frame, img: &'i mut [f32], channels: usize) -> Vec<&'i mut [f32]> {
    let n = f.size.width * f.size.height;
    img.chunks_mut(n.max(1)).take(channels).collect()
}

fn grow<T: Default + Clone>(v: &mut Vec<T>, len: usize) {
    if v.len() < len {
        v.resize(len, T::default());
    }
}

/// fvr-core's Nyquist symmetrisation (`fvr_core::image`), on the columns `cols` of the slice
/// held in `s` (row `ib` at `s[ib * stride + (a - cols.start)]`).
fn symmetrise(
    s: &mut [Complex32],
    stride: usize,
    cols: std::ops::Range<usize>,
    lu: usize,
    lv: usize,
) {
    let hr = lu / 2;
    let nyq = lv / 2;
    let extra = lv;
    let c0 = cols.start;
    let at = |ib: usize, a: usize| ib * stride + (a - c0);
    let has_nyquist_col = cols.contains(&hr);
    let corner = if has_nyquist_col {
        s[at(extra, hr)].re
    } else {
        0.0
    };
    for a in cols.clone().filter(|&a| a < hr) {
        let t = (s[at(nyq, a)] + s[at(extra, a)]) * 0.5;
        s[at(nyq, a)] = t;
    }
    if has_nyquist_col {
        for ib in 1..nyq {
            let jb = lv - ib;
            let p = s[at(ib, hr)];
            let m = s[at(jb, hr)];
            let h = (p + m.conj()) * 0.5;
            s[at(ib, hr)] = h;
            s[at(jb, hr)] = h.conj();
        }
        s[at(0, hr)] = Complex32::new(s[at(0, hr)].re, 0.0);
        s[at(nyq, hr)] = Complex32::new(corner, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::block_columns;

    /// The blocks tile the columns in order, each a whole number of 4-column vectors but the
    /// last, 16 columns wide until at most 48 remain, and the last blocks 4 wide.
    #[test]
    fn blocks_tile_the_columns_and_shrink_towards_the_end() {
        for cols in [1, 2, 3, 4, 5, 17, 33, 49, 65, 129, 257, 513] {
            let blocks: Vec<_> = block_columns(cols).collect();
            let mut next = 0;
            for (i, b) in blocks.iter().enumerate() {
                assert_eq!(
                    b.start, next,
                    "{cols} columns: block {i} starts at {}",
                    b.start
                );
                assert!(
                    !b.is_empty() && b.len() <= 16,
                    "{cols} columns: block {i} {b:?}"
                );
                let last = i + 1 == blocks.len();
                assert!(last || b.len() % 4 == 0, "{cols} columns: block {i} {b:?}");
                let left = cols - b.start;
                let want = if left > 48 {
                    16
                } else if left > 16 {
                    8
                } else {
                    4
                };
                assert_eq!(b.len(), want.min(left), "{cols} columns: block {i} {b:?}");
                next = b.end;
            }
            assert_eq!(next, cols, "{cols} columns covered");
        }
        // A 256^2 slice (129 columns): six blocks of 16, three of 8, two of 4 and one column.
        let sizes: Vec<usize> = block_columns(129).map(|b| b.len()).collect();
        assert_eq!(sizes, [16, 16, 16, 16, 16, 16, 8, 8, 8, 4, 4, 1]);
    }
}
