//! Stages 2 and 3 per view, on the team: slice -> inverse 2D FFT -> image, with fvr-core's
//! contract (`fvr_core::image`: half-pixel phase, Nyquist symmetrisation, crop, box term).
//!
//! Two phases per view, in one parallel region (one scoped spawn per helper thread, a barrier
//! between the phases):
//!
//! 1. Thread t owns the column block `a in c_t..c_{t+1}` of the half-plane slice (block edges on
//!    multiples of 4 columns, so a block row is whole `f32x8` vectors). It fills the block row by
//!    row (an ordered walk along each slice row: consecutive points share most of their taps),
//!    with the half-pixel phase and the `1 / (Lu Lv)` normalisation folded into each value,
//!    symmetrises the Nyquist row (and column, in the last block), and runs the column inverse
//!    FFTs of its block with the vertical FFT: no other thread's data is touched.
//! 2. After the barrier, thread t takes a share of the image rows: for each, it gathers the slice row from every
//!    block, untangles it and runs one rustfft complex FFT of `Lu/2` (the complex-to-real row),
//!    crops into the image row, and adds the box term.
//!
//! The blocks, scratch and line buffers live in the [`Renderer`] and only grow; FFT plans are
//! cached per length. A view allocates no buffer.

use crate::prepare::SpectrumBuf;
use crate::rfft::RealLine;
use crate::slice::{fill_block, Setup};
use crate::team::{share, Team};
use crate::vfft::{row_vectors, Direction, VPlan};
use fvr_core::camera::box_chord;
use fvr_core::error::Buffer;
use fvr_core::slice::row_frequency;
use fvr_core::{Camera, Error, ImageSize, Spectrum, View};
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

/// One thread's column block of the slice.
#[derive(Default)]
struct Block {
    cols: std::ops::Range<usize>,
    /// Vectors per row.
    v: usize,
    /// Rows `0..=Lv` of `v` vectors.
    data: Vec<f32x8>,
    /// Stockham scratch, `Lv` rows.
    scratch: Vec<f32x8>,
    /// A copy of `data` kept by the benchmark hooks.
    saved: Vec<f32x8>,
    /// Seconds this block's thread spent in the last phase 1.
    busy: f64,
}

/// One thread's buffers for the row transforms.
#[derive(Default)]
struct Rows {
    spec: Vec<Complex32>,
    packed: Vec<Complex32>,
    fft: Vec<Complex32>,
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

/// Renders views of one spectrum, reusing its workspaces across views.
pub struct Renderer<'a> {
    spectrum: Spectrum<'a>,
    data: &'a [f32],
    setup: Setup,
    team: Team,
    blocks: Vec<RwLock<Block>>,
    rows: Vec<Rows>,
    planner: FftPlanner<f32>,
    plans: Vec<GridPlans>,
    pu: Vec<Complex32>,
    pv: Vec<Complex32>,
}

impl<'a> Renderer<'a> {
    /// A renderer over `spectrum` (either backend's) on `threads` threads (0: one per core).
    pub fn new(spectrum: impl SpectrumSource<'a>, threads: usize) -> Result<Renderer<'a>, Error> {
        let spectrum = spectrum.spectrum()?;
        let team = Team::new(threads);
        let t = team.threads();
        Ok(Renderer {
            spectrum,
            data: bytemuck::cast_slice(spectrum.data()),
            setup: Setup::new(&spectrum),
            team,
            blocks: (0..t).map(|_| RwLock::new(Block::default())).collect(),
            rows: (0..t).map(|_| Rows::default()).collect(),
            planner: FftPlanner::new(),
            plans: Vec::new(),
            pu: Vec::new(),
            pv: Vec::new(),
        })
    }

    /// Threads used per view.
    pub fn threads(&self) -> usize {
        self.team.threads()
    }

    /// The spectrum rendered.
    pub fn spectrum(&self) -> &Spectrum<'a> {
        &self.spectrum
    }

    /// Renders `view` at `size` into `image` (row-major, row 0 at the top; at least
    /// `width * height` values). Returns the camera used.
    pub fn render(
        &mut self,
        view: &View,
        size: ImageSize,
        image: &mut [f32],
    ) -> Result<Camera, Error> {
        let dims = self.spectrum.plan().dims();
        let camera = Camera::new(view, size, dims)?;
        self.run_view(&camera, Some(image), Stages::ALL)?;
        Ok(camera)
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
        )
    }

    /// Seconds each thread worked in the last view's two phases (`[phase 1, phase 2]` per
    /// thread): on a shared machine, the largest share per phase plus the fork/join cost is
    /// what an uncontended run would take.
    #[doc(hidden)]
    pub fn bench_busy(&self) -> Vec<[f64; 2]> {
        self.blocks
            .iter()
            .zip(&self.rows)
            .map(|(b, r)| [read(b).busy, r.busy])
            .collect()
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
            Some(image),
            Stages {
                slice: false,
                columns: true,
            },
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
    /// barrier, then runs phase 2 on its share of the image rows (if `image` is given).
    fn run_view(
        &mut self,
        camera: &Camera,
        image: Option<&mut [f32]>,
        stages: Stages,
    ) -> Result<(), Error> {
        let (lu, lv) = (camera.lu, camera.lv);
        let (w, h) = (camera.size.width, camera.size.height);
        if let Some(img) = &image {
            if img.len() < w * h {
                return Err(Error::BufferSize {
                    buffer: Buffer::Image,
                    needed: w * h,
                    got: img.len(),
                });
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
        for (t, b) in self.blocks.iter_mut().enumerate() {
            let b = b.get_mut().unwrap_or_else(|e| e.into_inner());
            let r = share(cols.div_ceil(4), threads, t);
            b.cols = (4 * r.start).min(cols)..(4 * r.end).min(cols);
            b.v = row_vectors(b.cols.len()).max(1);
            grow(&mut b.data, (lv + 1) * b.v);
            grow(&mut b.scratch, lv * b.v);
        }
        let line = &self.plans[pi].row;
        for r in &mut self.rows {
            grow(&mut r.spec, cols);
            grow(&mut r.packed, lu / 2);
            grow(&mut r.fft, line.scratch_len());
        }
        let ctx = ViewCtx {
            setup: &self.setup,
            data: self.data,
            camera,
            column: &self.plans[pi].column,
            line,
            pu: &self.pu,
            pv: &self.pv,
            blocks: &self.blocks,
            dims: self.spectrum.plan().dims(),
            background: self.spectrum.background(),
            stages,
            per: h.div_ceil(threads).max(1),
        };
        let barrier = std::sync::Barrier::new(threads);
        let mut chunks = image.map(|img| img[..w * h].chunks_mut(ctx.per * w));
        let mut shares = self.rows.iter_mut().enumerate().map(|(t, r)| {
            let out = chunks.as_mut().and_then(|c| c.next());
            (t, r, out)
        });
        let work = |(t, rows, out): (usize, &mut Rows, Option<&mut [f32]>)| {
            ctx.phase1(t);
            if threads > 1 {
                barrier.wait();
            }
            if let Some(out) = out {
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
struct ViewCtx<'v> {
    setup: &'v Setup,
    data: &'v [f32],
    camera: &'v Camera,
    column: &'v VPlan,
    line: &'v RealLine,
    pu: &'v [Complex32],
    pv: &'v [Complex32],
    blocks: &'v [RwLock<Block>],
    dims: [usize; 3],
    background: f32,
    stages: Stages,
    /// Image rows per thread.
    per: usize,
}

fn read(b: &RwLock<Block>) -> std::sync::RwLockReadGuard<'_, Block> {
    b.read().unwrap_or_else(|e| e.into_inner())
}

impl ViewCtx<'_> {
    /// Phase 1 for block `t`: slice, symmetrise, column FFTs.
    fn phase1(&self, t: usize) {
        let Some(lock) = self.blocks.get(t) else {
            return;
        };
        let mut guard = lock.write().unwrap_or_else(|e| e.into_inner());
        let b = &mut *guard;
        let start = std::time::Instant::now();
        b.busy = 0.0;
        if b.cols.is_empty() {
            return;
        }
        let (lu, lv) = (self.camera.lu, self.camera.lv);
        let stride = 4 * b.v;
        if self.stages.slice {
            let out: &mut [Complex32] = bytemuck::cast_slice_mut(&mut b.data[..(lv + 1) * b.v]);
            let c = b.cols.clone();
            // Widths up to 8 get a fast path compiled for their width; wider kernels (and every
            // point the fast path declines) take the general one.
            let f = match (self.setup.width(), self.setup.vectors()) {
                (1, _) => fill_block::<f32x8, 1, 1>,
                (2, _) => fill_block::<f32x8, 2, 1>,
                (3, _) => fill_block::<f32x8, 3, 1>,
                (4, _) => fill_block::<f32x8, 4, 1>,
                (5, _) => fill_block::<f32x16, 5, 2>,
                (6, _) => fill_block::<f32x16, 6, 2>,
                (7, _) => fill_block::<f32x16, 7, 2>,
                (8, _) => fill_block::<f32x16, 8, 2>,
                (_, 3) => fill_block::<f32x16, 0, 3>,
                _ => fill_block::<f32x16, 0, 4>,
            };
            f(
                self.setup,
                self.data,
                self.camera,
                c,
                out,
                stride,
                self.pu,
                self.pv,
            );
            symmetrise(out, stride, b.cols.clone(), lu, lv);
        }
        if self.stages.columns {
            self.column.run(&mut b.data, &mut b.scratch, b.v, lv);
        }
        b.busy = start.elapsed().as_secs_f64();
    }

    /// Phase 2 for image rows `t * per ..`: gather, complex-to-real row, crop, box term.
    fn phase2(&self, t: usize, bufs: &mut Rows, out: &mut [f32]) {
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
        for (i, px) in out.chunks_mut(w).enumerate() {
            let r = r0 + i;
            let iv = (top - r as i64).rem_euclid(lv as i64) as usize;
            for lock in self.blocks {
                let b = read(lock);
                if b.cols.is_empty() {
                    continue;
                }
                let src: &[Complex32] = bytemuck::cast_slice(&b.data[iv * b.v..][..b.v]);
                spec[b.cols.clone()].copy_from_slice(&src[..b.cols.len()]);
            }
            self.line.tangle_inverse(spec, packed);
            self.line.transform(packed, &mut bufs.fft);
            for (col, o) in px.iter_mut().enumerate() {
                let iu = (col as i64 - left).rem_euclid(lu as i64) as usize;
                let z = packed[iu / 2];
                *o = if iu.is_multiple_of(2) { z.re } else { z.im };
            }
            let c = self.background;
            if c != 0.0 {
                for (col, o) in px.iter_mut().enumerate() {
                    let b = camera.pixel(r, col);
                    if let Some((t0, t1)) = box_chord(b, camera.dir, self.dims) {
                        *o += c * (t1 - t0) as f32;
                    }
                }
            }
        }
        bufs.busy = start.elapsed().as_secs_f64();
    }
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
