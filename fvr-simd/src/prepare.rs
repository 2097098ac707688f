//! Stage 1, prepare, on several threads: volume -> the Hermitian half spectrum, in exactly
//! fvr-core's layout and convention (see `fvr_core::spectrum`), so either backend's spectrum
//! works with either slicer.
//!
//! Two parallel passes over the spectrum, each split by index ranges between the threads:
//!
//! 1. **x and y, plane by plane** (only the `nz` planes that hold samples): the `ny` sample rows
//!    of a plane are deapodized, packed and transformed as one batch of rustfft line FFTs
//!    (length `Mx/2`), untangled into the rows of a per-thread `My x (Mx/2+1)` matrix, which the
//!    vertical FFT ([`crate::vfft`]) then transforms along y, reading only the `ny` filled rows.
//!    The matrix (about 270 KB at Mx = My = 256) stays in L2 between the two transforms, and
//!    each plane is written to the spectrum once, with the y centring phase.
//! 2. **z, sheet by sheet**: for each `jy`, the `nz` filled rows `(jz, jy)` are gathered into the
//!    per-thread matrix (each row is a contiguous run of `Mx/2+1` values, so this is `nz`
//!    unit-stride copies), transformed vertically along z, and scattered back with the z
//!    centring phase. Thread t owns the sheets `jy` in its share, i.e. the same row range of
//!    every plane, handed to it as disjoint sub-slices.
//!
//! Nothing is zero-filled beforehand: every spectrum element is written by pass 1 (planes
//! below `nz`) or pass 2 (all planes).

use crate::rfft::RealLine;
use crate::team::{share, Team};
use crate::vfft::{put_row, row_vectors, take_row, Direction, VPlan};
use fvr_core::band::{cut_bin, kept_share, Bounds};
use fvr_core::error::Buffer;
use fvr_core::prepare::{add_row_energy, profile_of};
use fvr_core::render::view_estimate;
use fvr_core::spectrum::{
    envelope_bin, envelope_bin_start, frequency2, Envelope, EnvelopeSums, ENVELOPE_BINS,
    ENVELOPE_CHUNK, PROFILE_BINS,
};
use fvr_core::DepthCue;
use fvr_core::{Background, Error, Plan, Spectrum, SpectrumMeta};
use num_complex::Complex32;
use rustfft::FftPlanner;
use wide::f32x8;

/// A spectrum with owned storage (the plan is copied in).
#[derive(Clone, Debug)]
pub struct SpectrumBuf {
    plan: Plan,
    data: Vec<Complex32>,
    meta: SpectrumMeta,
}

/// The meta of a spectrum not prepared yet: background 0, no profile.
const EMPTY: SpectrumMeta = SpectrumMeta {
    background: 0.0,
    exponent: 0,
    profile: None,
    envelope: None,
};

/// Zeroed spectrum storage of `len` values, on transparent huge pages where the system offers
/// them. A view's slice reads taps scattered over the whole spectrum (for views near the x
/// axis, a few values of nearly every `(jz, jy)` row: every 4 KiB page of the 67 MB spectrum at
/// N = 128), so on 4 KiB pages nearly every new tap row is a TLB miss and a page walk
/// (measured over the bench's 64 views at N = 128, one thread: median view time -20-25%,
/// results unchanged). The advice is given before the first touch so the zeroing faults whole
/// 2 MiB pages in (with THP set to `madvise`, the common default, nothing else would). The
/// price is paid once, at allocation: on the development VM faulting 64 MiB of huge pages took
/// 200-300 ms against 15-50 ms for 4 KiB pages, so only [`SpectrumBuf::new`] (storage meant to be
/// reused by [`prepare_into`]) asks for them; [`prepare`] and [`SpectrumBuf::from_spectrum`]
/// allocate plainly.
fn storage(len: usize) -> Vec<Complex32> {
    let mut v: Vec<Complex32> = Vec::with_capacity(len);
    advise_huge_pages(&mut v);
    v.resize(len, Complex32::new(0.0, 0.0));
    v
}

/// `madvise(MADV_HUGEPAGE)` on the whole 2 MiB pages inside `v`'s allocation (advice only: the
/// contents and the allocation are unchanged, and a refusal changes nothing but the speed).
#[cfg(target_os = "linux")]
#[allow(unsafe_code)]
fn advise_huge_pages(v: &mut Vec<Complex32>) {
    const HUGE: usize = 2 << 20;
    let start = v.as_mut_ptr() as usize;
    let end = start + v.capacity() * core::mem::size_of::<Complex32>();
    let (a, b) = (start.next_multiple_of(HUGE), end / HUGE * HUGE);
    if b > a {
        // SAFETY: [a, b) lies inside the allocation `v` owns (page-aligned subrange), and
        // MADV_HUGEPAGE is advisory: it neither frees nor changes memory, only how the kernel
        // backs it.
        unsafe {
            libc::madvise(a as *mut libc::c_void, b - a, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge_pages(_: &mut Vec<Complex32>) {}

impl SpectrumBuf {
    /// Zeroed storage for `plan` (background 0), on transparent huge pages where available
    /// (faster slices; a one-off cost at allocation, see the crate README).
    pub fn new(plan: &Plan) -> SpectrumBuf {
        SpectrumBuf {
            plan: *plan,
            data: storage(plan.spectrum_len()),
            meta: EMPTY,
        }
    }

    /// An owned copy of a borrowed spectrum (for example one fvr-core prepared).
    pub fn from_spectrum(spectrum: &Spectrum) -> SpectrumBuf {
        SpectrumBuf {
            plan: *spectrum.plan(),
            data: spectrum.data().to_vec(),
            meta: spectrum.meta(),
        }
    }

    /// The borrowed view every slicer takes.
    pub fn spectrum(&self) -> Result<Spectrum<'_>, Error> {
        Spectrum::from_meta(&self.plan, &self.data, self.meta)
    }

    /// The plan.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The half spectrum, `data[(jz * My + jy) * (Mx/2 + 1) + jx]`.
    pub fn data(&self) -> &[Complex32] {
        &self.data
    }

    /// The background split off.
    pub fn background(&self) -> f32 {
        self.meta.background
    }

    /// Records the spectrum's radial envelope ([`fvr_core::Envelope`]) on `threads` threads (0:
    /// one per core): one pass over the spectrum (at N = 128, 2 threads, 5-10 ms, about a
    /// fifth of the prepare), after which its renderers leave out the slice points a view's
    /// tolerance does not need ([`crate::Renderer::set_band`]). Worth it for a spectrum
    /// rendered many times; a spectrum without it renders every point. A first look at every
    /// 8th z plane decides whether the pass is worth making: if a view at the plan's
    /// tolerance would leave nothing out even by that sample (a full-band volume such as a CT
    /// head), no envelope is recorded.
    pub fn record_envelope(&mut self, threads: usize) {
        if self.data.len() != self.plan.spectrum_len() {
            return;
        }
        // Every 8th z plane first (an eighth of the pass): if even that sample says a view
        // of the plan's tolerance would leave nothing out (a full-band volume), the whole
        // pass would buy nothing, and the spectrum keeps no envelope (its views render every
        // point, as they would with one).
        let sample = self.envelope_of_planes(threads, SAMPLE_PLANES);
        if !self.worth_a_band(sample) {
            self.meta.envelope = None;
            return;
        }
        self.meta.envelope = Some(self.envelope_of_planes(threads, 1));
    }

    /// Whether a plain view of the plan's worst-case slice grid (`Lu = Lv` = the padded grid's
    /// largest side) would leave out at least [`SAMPLE_MIN_SAVED`] of its points by the
    /// envelope `env` at the plan's tolerance.
    fn worth_a_band(&self, env: Envelope) -> bool {
        let Ok(spectrum) = Spectrum::from_meta(
            &self.plan,
            &self.data,
            SpectrumMeta {
                envelope: Some(env),
                ..self.meta
            },
        ) else {
            return false;
        };
        let Some(bounds) = Bounds::plain(&spectrum) else {
            return false;
        };
        let side = self.plan.grid().into_iter().max().unwrap_or(1);
        // The views' own (data-aware) estimate, the worst of the axes and the diagonal.
        let d = 1.0 / 3f64.sqrt();
        let dirs = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [d, d, d]];
        let estimate = dirs
            .iter()
            .map(|&dir| view_estimate([&spectrum], &DepthCue::None, dir, None))
            .fold(0.0f64, f64::max);
        let budget2 = fvr_core::band::budget2(self.plan.tolerance(), estimate);
        let cut = cut_bin(&bounds, side, side, budget2);
        cut < ENVELOPE_BINS && 1.0 - kept_share(envelope_bin_start(cut)) >= SAMPLE_MIN_SAVED
    }

    /// The envelope of the z planes `jz = 0, step, 2 step, ..` on `threads` threads.
    fn envelope_of_planes(&self, threads: usize, step: usize) -> Envelope {
        let grid = self.plan.grid();
        let row = grid[0] / 2 + 1;
        let plane = row * grid[1];
        let team = Team::new(threads);
        let parts = team.threads();
        let mut sums: Vec<EnvelopeSums> = (0..parts).map(|_| EnvelopeSums::default()).collect();
        let data = &self.data;
        let x2: Vec<f64> = (0..row.div_ceil(ENVELOPE_CHUNK))
            .map(|i| frequency2(ENVELOPE_CHUNK * i, grid[0]))
            .collect();
        let planes: Vec<usize> = (0..grid[2]).step_by(step.max(1)).collect();
        team.run(sums.iter_mut().enumerate(), |_, (t, sums)| {
            let mut acc = EnvelopeAcc::default();
            for &jz in &planes[share(planes.len(), parts, t)] {
                for (jy, r) in data[jz * plane..][..plane].chunks_exact(row).enumerate() {
                    let yz = frequency2(jy, grid[1]) + frequency2(jz, grid[2]);
                    acc.add_row(&x2, yz, r);
                }
            }
            acc.finish(sums);
        });
        let mut all = EnvelopeSums::default();
        for s in &sums {
            all.merge(s);
        }
        all.finish()
    }

    /// The storage and what goes with it (background, energy profile), for callers that keep
    /// spectra as plain vectors and rebuild them with [`Spectrum::from_meta`].
    pub fn into_parts(self) -> (Vec<Complex32>, SpectrumMeta) {
        (self.data, self.meta)
    }
}

/// Prepares the spectrum of `volume` (x fastest) for `plan` on `threads` threads (0: one per
/// core). Same result as [`fvr_core::prepare`] up to f32 roundoff.
pub fn prepare(
    plan: &Plan,
    volume: &[f32],
    background: Background,
    threads: usize,
) -> Result<SpectrumBuf, Error> {
    let mut out = SpectrumBuf {
        plan: *plan,
        data: Vec::new(),
        meta: EMPTY,
    };
    prepare_into(plan, volume, background, threads, &mut out)?;
    Ok(out)
}

/// [`prepare`] into existing storage (reused when it already has the right length, so a
/// repeated prepare does not fault in fresh pages).
pub fn prepare_into(
    plan: &Plan,
    volume: &[f32],
    background: Background,
    threads: usize,
    out: &mut SpectrumBuf,
) -> Result<(), Error> {
    let team = Team::new(threads);
    prepare_with(plan, volume, background, &team, out)
}

/// How the strided z pass runs (for the FFT comparison benchmark; [`prepare`] always uses
/// [`StridedEngine::Vertical`]).
#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StridedEngine {
    /// The vertical FFT on whole rows ([`crate::vfft`]).
    Vertical,
    /// Gather blocks of 8 columns into contiguous lines, rustfft, scatter (FFTW-style).
    RustFftGather,
}

/// [`prepare_into`] with a choice of z-pass engine (benchmarks).
#[doc(hidden)]
pub fn prepare_with_engine(
    plan: &Plan,
    volume: &[f32],
    background: Background,
    threads: usize,
    out: &mut SpectrumBuf,
    engine: StridedEngine,
) -> Result<(), Error> {
    let team = Team::new(threads);
    prepare_engine(plan, volume, background, &team, out, engine)
}

/// Everything fixed for one prepare: tables and line plans.
struct Tables {
    dx: Vec<f32>,
    dy: Vec<f32>,
    dz: Vec<f32>,
    px: Vec<Complex32>,
    py: Vec<Complex32>,
    pz: Vec<Complex32>,
    xline: RealLine,
    yplan: VPlan,
    zplan: VPlan,
}

/// Columns per gathered block of the rustfft z pass.
const GATHER: usize = 8;

/// The z lines of sheet `jy` by gather / rustfft / scatter, [`GATHER`] columns at a time.
fn z_lines_gathered(
    sheets: &mut [&mut [Complex32]],
    jy: usize,
    row: usize,
    nz: usize,
    fft: &dyn rustfft::Fft<f32>,
    pz: &[Complex32],
    s: &mut Scratch,
) {
    let mz = sheets.len();
    let mut jx = 0;
    while jx < row {
        let b = GATHER.min(row - jx);
        let lines = &mut s.lines[..b * mz];
        for (jz, plane) in sheets.iter().enumerate() {
            let src = &plane[jy * row + jx..][..b];
            for (i, v) in src.iter().enumerate() {
                lines[i * mz + jz] = if jz < nz {
                    *v
                } else {
                    Complex32::new(0.0, 0.0)
                };
            }
        }
        let need = fft.get_inplace_scratch_len();
        fft.process_with_scratch(lines, &mut s.fft[..need]);
        for (jz, plane) in sheets.iter_mut().enumerate() {
            let dst = &mut plane[jy * row + jx..][..b];
            for (i, v) in dst.iter_mut().enumerate() {
                *v = lines[i * mz + jz] * pz[jz];
            }
        }
        jx += b;
    }
}

/// z planes per plane sampled by [`SpectrumBuf::record_envelope`]'s first look.
const SAMPLE_PLANES: usize = 8;

/// The share of a view's points the sample must promise to leave out for the whole pass to
/// be made: the CT head at 1e-3 cuts past |k| = 0.76, the slice's far corners only (nothing
/// saved, 39-57 ms spent); the blobs at 3e-4 leave out about half, at 1e-6 about a tenth.
const SAMPLE_MIN_SAVED: f64 = 0.05;

/// Per-thread scratch.
struct Scratch {
    packed: Vec<Complex32>,
    fft: Vec<Complex32>,
    /// Gathered lines (rustfft z pass only).
    lines: Vec<Complex32>,
    a: Vec<f32x8>,
    b: Vec<f32x8>,
    /// This thread's share of the energy profile (pass 1).
    energy: [[f64; PROFILE_BINS]; 3],
    /// Sum of `0 * value` over the spectrum values this thread finished (pass 2): NaN exactly
    /// when one of them is infinite or NaN.
    overflow: f32x8,
}

pub(crate) fn prepare_with(
    plan: &Plan,
    volume: &[f32],
    background: Background,
    team: &Team,
    out: &mut SpectrumBuf,
) -> Result<(), Error> {
    prepare_engine(plan, volume, background, team, out, StridedEngine::Vertical)
}

fn prepare_engine(
    plan: &Plan,
    volume: &[f32],
    background: Background,
    team: &Team,
    out: &mut SpectrumBuf,
    engine: StridedEngine,
) -> Result<(), Error> {
    let dims = plan.dims();
    let grid = plan.grid();
    let [nx, ny, nz] = dims;
    let [mx, my, mz] = grid;
    let count = nx * ny * nz;
    if volume.len() != count {
        return Err(Error::BufferSize {
            buffer: Buffer::Volume,
            needed: count,
            got: volume.len(),
        });
    }
    if let Some(index) = volume.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFiniteSample { index });
    }
    let c = match background {
        Background::Value(c) if c.is_finite() => c,
        Background::Value(_) => return Err(Error::InvalidBackground),
        Background::BorderMedian => border_median(volume, dims),
    };
    let row = mx / 2 + 1;
    let plane_len = row * my;
    let slen = plan.spectrum_len();
    let fft_err = Error::GridTooLarge {
        needed: mx.max(my).max(mz),
        max: fvr_core::fft::MAX_LEN,
    };
    let tables = tables(plan).ok_or(fft_err)?;

    out.plan = *plan;
    out.meta = SpectrumMeta {
        background: c,
        ..EMPTY
    };
    if out.data.len() != slen {
        out.data.clear();
        out.data.resize(slen, Complex32::new(0.0, 0.0));
    }
    let threads = team.threads();
    let v = row_vectors(row);
    let zfft = FftPlanner::new().plan_fft_forward(mz);
    let mut scratch: Vec<Scratch> = (0..threads)
        .map(|_| Scratch {
            packed: vec![Complex32::new(0.0, 0.0); ny * tables.xline.half()],
            fft: vec![
                Complex32::new(0.0, 0.0);
                tables
                    .xline
                    .scratch_len()
                    .max(zfft.get_inplace_scratch_len())
            ],
            lines: if engine == StridedEngine::RustFftGather {
                vec![Complex32::new(0.0, 0.0); GATHER * mz]
            } else {
                Vec::new()
            },
            a: vec![f32x8::ZERO; my.max(mz) * v],
            b: vec![f32x8::ZERO; my.max(mz) * v],
            energy: [[0.0; PROFILE_BINS]; 3],
            overflow: f32x8::ZERO,
        })
        .collect();

    // Pass 1: x and y for the planes that hold samples.
    {
        let mut planes = out.data.chunks_exact_mut(plane_len).take(nz).enumerate();
        let mut work: Vec<Vec<(usize, &mut [Complex32])>> = Vec::with_capacity(threads);
        for t in 0..threads {
            work.push(planes.by_ref().take(share(nz, threads, t).len()).collect());
        }
        let t = &tables;
        team.run(
            work.into_iter().zip(scratch.iter_mut()),
            |_, (planes, s)| {
                for (iz, plane) in planes {
                    xy_plane(t, volume, dims, c, iz, plane, s, v);
                }
            },
        );
    }

    let mut energy = [[0.0f64; PROFILE_BINS]; 3];
    for s in &scratch {
        for (total, part) in energy.iter_mut().flatten().zip(s.energy.iter().flatten()) {
            *total += part;
        }
    }
    out.meta.profile = profile_of(&energy, dims);

    // Pass 2: z for every (jy, jx) line.
    {
        let mut work: Vec<Vec<&mut [Complex32]>> =
            (0..threads).map(|_| Vec::with_capacity(mz)).collect();
        for plane in out.data.chunks_exact_mut(plane_len) {
            let mut rest = plane;
            for (t, w) in work.iter_mut().enumerate() {
                let (mine, tail) = rest.split_at_mut(share(my, threads, t).len() * row);
                w.push(mine);
                rest = tail;
            }
        }
        let t = &tables;
        team.run(
            work.into_iter().zip(scratch.iter_mut()),
            |_, (mut sheets, s)| {
                let rows = sheets.first().map_or(0, |p| p.len() / row);
                if engine == StridedEngine::RustFftGather {
                    for jy in 0..rows {
                        z_lines_gathered(&mut sheets, jy, row, nz, &*zfft, &t.pz, s);
                    }
                    let overflowed = sheets.iter().any(|p| {
                        fvr_core::image::first_non_finite(bytemuck::cast_slice(&p[..])).is_some()
                    });
                    if overflowed {
                        s.overflow = f32x8::splat(f32::NAN);
                    }
                    return;
                }
                for jy in 0..rows {
                    for (jz, plane) in sheets.iter().enumerate().take(nz) {
                        put_row(&mut s.a[jz * v..][..v], &plane[jy * row..][..row]);
                    }
                    t.zplan.run(&mut s.a, &mut s.b, v, nz);
                    // Checked while the sheet is in cache: no extra pass over the spectrum.
                    let sheet = &s.a[..mz * v];
                    s.overflow = sheet
                        .iter()
                        .fold(s.overflow, |acc, x| acc + *x * f32x8::ZERO);
                    for (jz, plane) in sheets.iter_mut().enumerate() {
                        take_row(&mut plane[jy * row..][..row], &s.a[jz * v..][..v], t.pz[jz]);
                    }
                }
            },
        );
    }
    // As fvr-core: samples near f32's range overflow the FFT's sums (or q - c itself), and
    // such a spectrum is refused, not handed to the renderer.
    if scratch
        .iter()
        .any(|s| s.overflow.to_array().iter().any(|x| x.is_nan()))
    {
        // Nothing of it may be rendered: `spectrum()` refuses an empty buffer (the
        // allocation is kept for the next prepare).
        out.data.truncate(0);
        return Err(Error::SpectrumOverflow);
    }
    Ok(())
}

/// Per envelope bin, vector partial maxima and sums of `|G|^2` ([`EnvelopeSums::add_row`]
/// with the horizontal reductions left to the end).
struct EnvelopeAcc {
    peak: [f32x8; ENVELOPE_BINS],
    sum: [f32x8; ENVELOPE_BINS],
    count: [u64; ENVELOPE_BINS],
}

impl Default for EnvelopeAcc {
    fn default() -> Self {
        EnvelopeAcc {
            peak: [f32x8::ZERO; ENVELOPE_BINS],
            sum: [f32x8::ZERO; ENVELOPE_BINS],
            count: [0; ENVELOPE_BINS],
        }
    }
}

impl EnvelopeAcc {
    /// [`EnvelopeSums::add_row`] with vectors of 4 values, `x2[i]` the squared x frequency of
    /// chunk i: the bin's vectors stay in registers while consecutive chunks share it.
    fn add_row(&mut self, x2: &[f64], yz: f64, row: &[Complex32]) {
        const _: () = assert!(ENVELOPE_CHUNK == 4);
        let floats: &[f32] = bytemuck::cast_slice(row);
        let (mut bin, mut peak, mut sum, mut count) = (0, self.peak[0], self.sum[0], 0u64);
        for (i, &x) in x2.iter().enumerate() {
            let b = envelope_bin(x + yz);
            if b != bin {
                self.put(bin, peak, sum, count);
                (bin, peak, sum, count) = (b, self.peak[b], self.sum[b], 0);
            }
            let v = match floats.get(8 * i..8 * i + 8) {
                Some(c) => crate::simd::load(c, 0),
                None => {
                    // The row's last values (its length need not be a multiple of 4).
                    let mut a = [0.0f32; 8];
                    let rest = &floats[(8 * i).min(floats.len())..];
                    a[..rest.len()].copy_from_slice(rest);
                    f32x8::new(a)
                }
            };
            let n = v * v;
            peak = peak.max(n + crate::simd::swap_pairs(n));
            sum += n;
            count += (row.len() - 4 * i).min(4) as u64;
        }
        self.put(bin, peak, sum, count);
    }

    #[inline(always)]
    fn put(&mut self, bin: usize, peak: f32x8, sum: f32x8, count: u64) {
        self.peak[bin] = peak;
        self.sum[bin] = sum;
        self.count[bin] += count;
    }

    fn finish(&self, out: &mut EnvelopeSums) {
        for b in 0..ENVELOPE_BINS {
            let peak = self.peak[b]
                .to_array()
                .iter()
                .fold(0.0f32, |a, &x| a.max(x));
            out.add_run(b, peak, self.sum[b].reduce_add() as f64, self.count[b]);
        }
    }
}

/// x (real to complex) and y transforms of sample plane `iz`, written into `plane`.
#[allow(clippy::too_many_arguments)]
fn xy_plane(
    t: &Tables,
    volume: &[f32],
    dims: [usize; 3],
    c: f32,
    iz: usize,
    plane: &mut [Complex32],
    s: &mut Scratch,
    v: usize,
) {
    let [nx, ny, _] = dims;
    let h = t.xline.half();
    let row = h + 1;
    for iy in 0..ny {
        let scale = t.dy[iy] * t.dz[iz];
        let src = &volume[(iz * ny + iy) * nx..][..nx];
        add_row_energy(&mut s.energy, src.iter().copied(), [iy, iz], dims, c);
        // Packed as z[m] = x[2m] + i x[2m+1]: the real line is the float view of the row.
        let dst: &mut [f32] = bytemuck::cast_slice_mut(&mut s.packed[iy * h..][..h]);
        let (head, tail) = dst.split_at_mut(nx.min(2 * h));
        for ((o, &x), &d) in head.iter_mut().zip(src).zip(&t.dx) {
            *o = (x - c) * d * scale;
        }
        tail.fill(0.0);
    }
    t.xline.transform(&mut s.packed[..ny * h], &mut s.fft);
    for iy in 0..ny {
        let dst: &mut [Complex32] = bytemuck::cast_slice_mut(&mut s.a[iy * v..][..v]);
        t.xline
            .untangle_forward(&s.packed[iy * h..][..h], &mut dst[..row]);
        for (o, p) in dst[..row].iter_mut().zip(&t.px) {
            *o *= *p;
        }
    }
    t.yplan.run(&mut s.a, &mut s.b, v, ny);
    let my = t.yplan.len();
    for r in 0..my {
        take_row(&mut plane[r * row..][..row], &s.a[r * v..][..v], t.py[r]);
    }
}

fn tables(plan: &Plan) -> Option<Tables> {
    let dims = plan.dims();
    let grid = plan.grid();
    let deapod = |d: usize| -> Vec<f32> {
        let centre = (dims[d] as f64 - 1.0) * 0.5;
        let correction = plan.deapodization(d);
        (0..dims[d])
            .map(|i| correction.factor((i as f64 - centre) / grid[d] as f64) as f32)
            .collect()
    };
    let mut planner = FftPlanner::new();
    Some(Tables {
        dx: deapod(0),
        dy: deapod(1),
        dz: deapod(2),
        px: centring_phase(grid[0] / 2 + 1, grid[0], dims[0], false),
        py: centring_phase(grid[1], grid[1], dims[1], true),
        pz: centring_phase(grid[2], grid[2], dims[2], true),
        xline: RealLine::new(grid[0], false, &mut planner),
        yplan: VPlan::new(grid[1], Direction::Forward)?,
        zplan: VPlan::new(grid[2], Direction::Forward)?,
    })
}

/// `exp(2 pi i f c / m)` for the first `len` indices, as fvr-core's prepare computes it.
fn centring_phase(len: usize, m: usize, n: usize, signed: bool) -> Vec<Complex32> {
    let c = (n as f64 - 1.0) * 0.5;
    (0..len)
        .map(|r| {
            let f = if signed && r >= m / 2 {
                r as f64 - m as f64
            } else {
                r as f64
            };
            let (s, co) = (2.0 * core::f64::consts::PI * f * c / m as f64).sin_cos();
            Complex32::new(co as f32, s as f32)
        })
        .collect()
}

/// The median of the border voxels (any index at 0 or n-1), as fvr-core defines it.
pub(crate) fn border_median(volume: &[f32], dims: [usize; 3]) -> f32 {
    let [nx, ny, nz] = dims;
    let mut b = Vec::new();
    for iz in 0..nz {
        for iy in 0..ny {
            let row = &volume[(iz * ny + iy) * nx..][..nx];
            if iz == 0 || iz == nz - 1 || iy == 0 || iy == ny - 1 {
                b.extend_from_slice(row);
            } else {
                b.push(row[0]);
                if nx > 1 {
                    b.push(row[nx - 1]);
                }
            }
        }
    }
    let n = b.len();
    if n == 0 {
        return 0.0;
    }
    let k = (n - 1) / 2;
    let (_, lower, upper) = b.select_nth_unstable_by(k, f32::total_cmp);
    let lower = *lower;
    if n % 2 == 1 {
        lower
    } else {
        let up = upper.iter().copied().fold(f32::INFINITY, f32::min);
        0.5 * (lower + up)
    }
}

#[cfg(test)]
mod envelope_tests {
    use super::*;

    /// The vector envelope pass is fvr-core's scalar one (`Spectrum::with_recorded_envelope`):
    /// the same peaks (the same f32 products) and means to f32 summation order. On this
    /// full-band volume `record_envelope` records none (its sample says no view would leave
    /// anything out); on smooth blobs it records the whole pass's envelope.
    #[test]
    fn vector_envelope_is_the_scalar_one() {
        let dims = [20, 17, 24];
        let volume: Vec<f32> = (0..dims.iter().product::<usize>())
            .map(|i| ((i * 37 % 101) as f32 * 0.01).sin() + (i % 7) as f32 * 0.1)
            .collect();
        let plan = Plan::new(dims, &fvr_core::PlanRequest::tolerance(1e-4)).unwrap();
        let mut spec = prepare(&plan, &volume, Background::Value(0.0), 2).unwrap();
        let got = spec.envelope_of_planes(2, 1);
        spec.record_envelope(2);
        assert!(spec.spectrum().unwrap().envelope().is_none());
        let mut blobs = vec![0.0f32; volume.len()];
        fvr_core::phantom::sample(dims, &fvr_core::phantom::demo_blobs(dims), &mut blobs).unwrap();
        let mut smooth = prepare(&plan, &blobs, Background::Value(0.0), 2).unwrap();
        let whole = smooth.envelope_of_planes(1, 1);
        smooth.record_envelope(2);
        let recorded = smooth.spectrum().unwrap().envelope().copied().unwrap();
        assert_eq!(recorded.peak, whole.peak);
        let want = *spec
            .spectrum()
            .unwrap()
            .with_recorded_envelope()
            .envelope()
            .unwrap();
        assert_eq!(got.peak, want.peak);
        for (g, w) in got.mean.iter().zip(&want.mean) {
            assert!((g - w).abs() <= 1e-5 * w.abs(), "{g} against {w}");
        }
        assert!(want.peak.iter().filter(|&&p| p > 0.0).count() > ENVELOPE_BINS / 2);
    }
}
