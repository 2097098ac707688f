//! The soak of the reliability issue: many random views of one 64^3 volume through one
//! fvr-simd `Renderer` on two threads. Resident memory must stay flat once the workspaces have
//! grown to the largest view, and identical requests must give bitwise identical images (same
//! renderer later, a fresh renderer, other thread counts). A sample of the views is checked
//! against fvr-core's render and the blobs' closed form, so a soak that renders garbage fails.
//!
//! `soak_simd_renderer` runs the issue's 10,000 views (about 30 s on this 2-core machine, see
//! docs/reliability.md, section "Soak"); `soak_q15_core_is_deterministic` renders a few hundred
//! views through fvr-core's fixed-point path. The two tests take one lock so the memory samples
//! of one are not disturbed by the other. A counting global allocator gives the exact live heap
//! bytes and allocations per view beside the resident set. Run with `--nocapture` to see the
//! figures:
//!
//! ```sh
//! cargo test --test soak -- --nocapture
//! FVR_SOAK_VIEWS=50000 cargo test --test soak soak_simd -- --nocapture  # a longer soak
//! FVR_SOAK_THREADS=1 ...   # the soak renderer on one thread (the replays stay 1, 2, 3)
//! FVR_SOAK_LEAK=200 ...    # leak 200 bytes per view on purpose: the samples must see it
//! ```

mod common;

use common::{rel_l2, Rng};
use fvr_core::fixed::{CQ31, Q15};
use fvr_core::phantom::{closed_form_image, demo_blobs, sample};
use fvr_core::{
    Background, DepthCue, Frame, FrameReport, ImageSize, Light, Plan, PlanRequest, Precision, View,
};
use num_complex::Complex32;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// The system allocator, counting the live heap bytes and the allocations of the whole test
/// binary: a leak shows exactly here, where resident memory only sees it once it fills pages.
struct Counting;

static LIVE_BYTES: AtomicI64 = AtomicI64::new(0);
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: every call is forwarded unchanged to `System`, which upholds `GlobalAlloc`'s
// contract; the counters are only updated around it.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's layout, as `GlobalAlloc::alloc` requires.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            LIVE_BYTES.fetch_add(layout.size() as i64, Ordering::Relaxed);
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as for `alloc`.
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            LIVE_BYTES.fetch_add(layout.size() as i64, Ordering::Relaxed);
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from this allocator (hence from `System`) with `layout`.
        unsafe { System.dealloc(ptr, layout) };
        LIVE_BYTES.fetch_sub(layout.size() as i64, Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: `ptr` came from `System` with `layout`; the caller guarantees `new_size`.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            LIVE_BYTES.fetch_add(new_size as i64 - layout.size() as i64, Ordering::Relaxed);
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        p
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn live_bytes() -> i64 {
    LIVE_BYTES.load(Ordering::Relaxed)
}

fn allocations() -> u64 {
    ALLOCATIONS.load(Ordering::Relaxed)
}

const DIMS: [usize; 3] = [64, 64, 64];
/// The plan's tolerance.
const EPS: f64 = 1e-3;
/// The strongest exponential cue of the soak (R N = 2), which the plan is made for.
const R_MAX: f64 = 2.0 / 64.0;
/// Extinctions of the exponential and Taylor cues.
const EXTINCTIONS: [f64; 3] = [0.5 / 64.0, 1.0 / 64.0, R_MAX];
/// Image sizes: square, odd by odd, wide, tall, tiny, larger than the volume's extent.
const SIZES: [(usize, usize); 8] = [
    (64, 64),
    (63, 65),
    (96, 48),
    (48, 96),
    (65, 63),
    (31, 33),
    (7, 5),
    (128, 100),
];
/// The issue's view count; `FVR_SOAK_VIEWS` overrides it (a longer soak, or a short one).
const VIEWS: usize = 10_000;
/// Views rendered before the memory baseline is taken (after the covering warm-up).
const WARM_UP: usize = 500;
/// Resident memory is sampled every this many views.
const SAMPLE_EVERY: usize = 500;
/// Every this many views the image's hash is kept and the request re-rendered at the end.
const KEEP_EVERY: usize = 97;
/// Every this many views the image is checked against fvr-core (and the closed form).
const CHECK_EVERY: usize = 50;
/// Allowed growth of resident memory after the warm-up, KiB. The renderer's workspaces only
/// grow, to the largest view: the covering warm-up renders every size and cue kind on the
/// largest slice grid (128 x 128), and the first 500 views fill the caches it cannot (the
/// least-squares systems of the widths of new directions, other slice grids' FFT plans), so
/// after them nothing needs to grow, and the live heap count ([`HEAP_LIMIT`]) checks that to
/// the byte. The resident set still moves a little without a
/// live byte more: with one thread not at all; with two, in rare steps of 8-20 KiB (a helper
/// thread spawned while the previous view's helper is still exiting gets a fresh stack, and
/// possibly a malloc arena). Measured: 16-124 KiB over the 10,000 views, 140 KiB over 50,000
/// (flat for 26,000 views in between). 1 MiB is seven times the worst seen over five times as
/// many views and 6% of the process's 18 MiB: "flat" at the scale the issue asks about, while
/// leaks of any size are the exact heap count's job.
const GROWTH_LIMIT_KIB: u64 = 1024;
/// Allowed change of the live heap bytes between the baseline and the end of the soak. The
/// renderer's caches and workspaces are complete after the warm-up and the soak loop itself
/// allocates nothing that it keeps, so the count should return exactly to the baseline; but a
/// scoped helper thread frees a 176-byte allocation as it exits, which can be after the view
/// that spawned it has returned, so one or two such frees may be in flight at either sample.
/// 4 KiB leaves room for those and catches a leak of one byte per view.
const HEAP_LIMIT: i64 = 4096;
/// fvr-simd against fvr-core on the same frame: same kernels, f32 roundoff apart (the bound of
/// tests/simd_agreement.rs, 20 times tighter than the plan's tolerance).
const VS_CORE: f64 = if 0.05 * EPS > 2e-6 { 0.05 * EPS } else { 2e-6 };

/// The two soaks must not run at the same time: one's allocations would show in the other's
/// memory samples.
static SERIAL: Mutex<()> = Mutex::new(());

/// The process's resident set (`VmRSS`) or peak (`VmHWM`) from /proc/self/status, KiB: the same
/// counter as the second field of /proc/self/statm, in KiB rather than pages. `None` off Linux.
fn status_kib(field: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(field))?;
    line[field.len()..]
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()
}

fn rss_kib() -> Option<u64> {
    status_kib("VmRSS:")
}

/// FNV-1a over 32-bit words.
fn hash_words(words: impl IntoIterator<Item = u32>) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for w in words {
        h = (h ^ w as u64).wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn hash_image(img: &[f32]) -> u64 {
    hash_words(img.iter().map(|v| v.to_bits()))
}

/// A direction on or near an axis: one component +-1, the others 0 or +-10^-k, k in 1..=12.
fn near_axis(rng: &mut Rng) -> [f64; 3] {
    let axis = (rng.next_u64() % 3) as usize;
    let mut d = [0.0; 3];
    for (i, v) in d.iter_mut().enumerate() {
        let sign = if rng.next_u64().is_multiple_of(2) {
            1.0
        } else {
            -1.0
        };
        *v = if i == axis {
            sign
        } else if rng.uniform() < 0.3 {
            0.0
        } else {
            sign * 10f64.powi(-(1 + (rng.next_u64() % 12) as i32))
        };
    }
    d
}

fn cross_norm(a: [f64; 3], b: [f64; 3]) -> f64 {
    let c = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    let na = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let nb = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
    (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt() / (na * nb)
}

/// A random view: 20% on or near an axis, the rest uniform on the sphere; the up hint random
/// (sometimes an axis, any length) and not within ~3 degrees of the view direction.
fn random_view(rng: &mut Rng) -> View {
    let direction = if rng.uniform() < 0.2 {
        near_axis(rng)
    } else {
        rng.direction()
    };
    let up = loop {
        let u = if rng.uniform() < 0.3 {
            let mut a = [0.0; 3];
            a[(rng.next_u64() % 3) as usize] = 1.0;
            a
        } else {
            let d = rng.direction();
            let s = rng.range(0.5, 3.0);
            [d[0] * s, d[1] * s, d[2] * s]
        };
        if cross_norm(direction, u) > 0.05 {
            break u;
        }
    };
    View { direction, up }
}

fn pick<T: Copy>(rng: &mut Rng, items: &[T]) -> T {
    items[(rng.next_u64() % items.len() as u64) as usize]
}

/// A random frame: the cue mix is 45% plain, 40% exponential, 7% linear, 5% the paper's
/// convolved exponential, 3% Taylor (the last three take 9-20 ms per view against 1 ms, so they
/// are fewer: the soak stays well within a minute); a quarter of the frames are lit.
fn random_frame(rng: &mut Rng) -> Frame {
    let view = random_view(rng);
    let (width, height) = pick(rng, &SIZES);
    let u = rng.uniform();
    let cue = if u < 0.45 {
        DepthCue::None
    } else if u < 0.85 {
        DepthCue::Exponential {
            extinction: pick(rng, &EXTINCTIONS),
        }
    } else if u < 0.92 {
        DepthCue::Linear {
            average: 1.0,
            slope: -rng.range(0.0, 0.5 / 64.0),
        }
    } else if u < 0.97 {
        DepthCue::ExponentialConvolved {
            extinction: pick(rng, &EXTINCTIONS),
            width: 0,
        }
    } else {
        DepthCue::Taylor {
            extinction: pick(rng, &EXTINCTIONS),
            order: 2 + (rng.next_u64() % 3) as usize,
        }
    };
    let light = (rng.uniform() < 0.25).then(|| Light {
        direction: rng.direction(),
        ambient: rng.range(0.2, 0.6),
        diffuse: rng.range(0.3, 0.9),
    });
    Frame {
        view,
        size: ImageSize { width, height },
        cue,
        light,
    }
}

/// Every cue kind, lit and unlit, at every size, along a diagonal (the largest slice grid):
/// rendering these first grows every workspace to its final size.
fn covering_frames() -> Vec<Frame> {
    let light = Light {
        direction: [0.4, 0.8, -0.3],
        ambient: 0.4,
        diffuse: 0.9,
    };
    let cues = [
        DepthCue::None,
        DepthCue::Exponential { extinction: R_MAX },
        DepthCue::ExponentialConvolved {
            extinction: R_MAX,
            width: 0,
        },
        DepthCue::Linear {
            average: 1.0,
            slope: -0.5 / 64.0,
        },
        DepthCue::Taylor {
            extinction: R_MAX,
            order: 4,
        },
    ];
    let mut out = Vec::new();
    for &(width, height) in &SIZES {
        for cue in cues {
            for lit in [None, Some(light)] {
                out.push(Frame {
                    view: View {
                        direction: [0.577, -0.577, 0.578],
                        up: [0.0, 1.0, 0.0],
                    },
                    size: ImageSize { width, height },
                    cue,
                    light: lit,
                });
            }
        }
    }
    out
}

/// The blobs phantom plus a constant 0.25 (the border median, so the box term is exercised).
fn volume() -> (
    Vec<f32>,
    [fvr_core::phantom::Blob; fvr_core::phantom::DEMO_BLOBS],
) {
    let blobs = demo_blobs(DIMS);
    let mut v = vec![0.0f32; DIMS.iter().product()];
    sample(DIMS, &blobs, &mut v).unwrap();
    for x in &mut v {
        *x += 0.25;
    }
    (v, blobs)
}

fn largest_pixels() -> usize {
    SIZES.iter().map(|&(w, h)| w * h).max().unwrap()
}

/// One kept request and what the soak's renderer returned for it.
struct Kept {
    /// ("warm-up", i) or ("view", i).
    label: (&'static str, usize),
    frame: Frame,
    hash: u64,
    /// Filled in when the soak renders the frame.
    report: Option<FrameReport>,
}

fn keep(label: (&'static str, usize), frame: Frame) -> Kept {
    Kept {
        label,
        frame,
        hash: 0,
        report: None,
    }
}

fn describe(frame: &Frame) -> String {
    format!(
        "{:?} {}x{} {:?} lit {}",
        frame.view.direction,
        frame.size.width,
        frame.size.height,
        frame.cue,
        frame.light.is_some()
    )
}

/// The cue kinds of the mix, for the time breakdown.
const KINDS: [&str; 5] = ["plain", "exponential", "convolved", "linear", "taylor"];

fn kind(cue: &DepthCue) -> usize {
    match cue {
        DepthCue::None => 0,
        DepthCue::Exponential { .. } => 1,
        DepthCue::ExponentialConvolved { .. } => 2,
        DepthCue::Linear { .. } => 3,
        DepthCue::Taylor { .. } => 4,
    }
}

fn percent(part: f64, whole: f64) -> f64 {
    100.0 * part / whole
}

/// The exact image of the blobs for `cam` with extinction `r` (closed form, into `exact`),
/// plus the background `bg`'s box term along each pixel's chord, as f64 into `exact64`.
fn exact_image(
    blobs: &[fvr_core::phantom::Blob],
    cam: &fvr_core::Camera,
    frame: &Frame,
    r: f64,
    bg: f64,
    exact: &mut [f32],
    exact64: &mut [f64],
) {
    closed_form_image(blobs, cam, r, exact).unwrap();
    for row in 0..cam.size.height {
        for col in 0..cam.size.width {
            let k = row * cam.size.width + col;
            let b = cam.pixel(row, col);
            let boxed = fvr_core::camera::box_chord(b, cam.dir, DIMS)
                .map_or(0.0, |(t0, t1)| bg * frame.cue.integral(t0, t1));
            exact64[k] = exact[k] as f64 + boxed;
        }
    }
}

#[test]
fn soak_simd_renderer() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let t_all = Instant::now();
    let rss_start = rss_kib();

    let (vol, blobs) = volume();
    let req = PlanRequest {
        max_extinction: R_MAX,
        ..PlanRequest::tolerance(EPS)
    };
    let plan = Plan::new(DIMS, &req).unwrap();
    let spec = fvr_simd::prepare(&plan, &vol, Background::BorderMedian, 2).unwrap();
    assert_eq!(spec.background(), 0.25);
    {
        // The prepare is bitwise independent of its thread count too.
        let one = fvr_simd::prepare(&plan, &vol, Background::BorderMedian, 1).unwrap();
        assert!(one.data() == spec.data(), "prepare: 1 vs 2 threads differ");
    }
    let spectrum = spec.spectrum().unwrap();

    let mut rng = Rng(0x50A4_2024);
    let views = std::env::var("FVR_SOAK_VIEWS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(VIEWS);
    let frames: Vec<Frame> = (0..views).map(|_| random_frame(&mut rng)).collect();
    let n_px = largest_pixels();
    // Every buffer the soak loop writes is allocated *and written* here: a buffer of zeros
    // from calloc would only become resident when the loop first touched it, which the memory
    // samples would show as growth. NaN also shows any pixel or workspace element a renderer
    // reads before writing.
    let mut image = vec![f32::NAN; n_px];
    // Buffers of the accuracy checks, allocated once: fvr-core allocates nothing per view.
    let core_ws_len = SIZES
        .iter()
        .map(|&(width, height)| plan.memory(ImageSize { width, height }).workspace)
        .max()
        .unwrap();
    let mut core_ws = vec![Complex32::new(f32::NAN, f32::NAN); core_ws_len];
    let mut core_img = vec![f32::NAN; n_px];
    let mut exact = vec![f32::NAN; n_px];
    let mut exact64 = vec![f64::NAN; n_px];
    let covering = covering_frames();
    // The kept requests (the warm-up's, then every KEEP_EVERY-th view), all entries written now.
    let mut kept: Vec<Kept> = covering
        .iter()
        .enumerate()
        .map(|(i, f)| keep(("warm-up", i), *f))
        .chain(
            (0..views)
                .step_by(KEEP_EVERY)
                .map(|i| keep(("view", i), frames[i])),
        )
        .collect();
    let mut samples: Vec<(usize, u64)> = vec![(0, 0); views / SAMPLE_EVERY + 1];
    samples.clear();
    let mut worst_core = 0.0f64;
    let mut worst_exact = 0.0f64;
    let (mut checked_core, mut checked_exact) = (0usize, 0usize);

    // `FVR_SOAK_THREADS` overrides the soak renderer's two threads (the replays stay 1, 2, 3).
    let threads = std::env::var("FVR_SOAK_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2);
    let mut renderer = fvr_simd::Renderer::new(&spec, threads).unwrap();
    let rss_prepared = rss_kib();
    for (i, frame) in covering.iter().enumerate() {
        let report = renderer
            .render_frame(frame, &mut image)
            .unwrap_or_else(|e| panic!("warm-up {}: {e:?}", describe(frame)));
        kept[i].hash = hash_image(&image[..frame.size.width * frame.size.height]);
        kept[i].report = Some(report);
    }
    let rss_covered = rss_kib();

    // `FVR_SOAK_LEAK=B` leaks B bytes per view on purpose: a check that the memory samples
    // would see a leak (docs/reliability.md gives what it showed).
    let leak: usize = std::env::var("FVR_SOAK_LEAK")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let mut render_secs = 0.0f64;
    // Per cue kind, unlit and lit: (views, seconds, allocations).
    let mut per_kind = [[(0usize, 0.0f64, 0u64); 2]; KINDS.len()];
    // Per cue kind, the fewest and most allocations of one view; per view, its allocations
    // (written now, see `image`).
    let mut alloc_range = [(u64::MAX, 0u64); KINDS.len()];
    let mut allocs_of = vec![u64::MAX; views];
    // Live heap bytes at the baseline; after it, the views whose render left the live heap
    // changed (by up to one helper thread's exit, see HEAP_LIMIT) and the largest change.
    let mut heap_base = None;
    let (mut heap_changed, mut heap_largest) = (0usize, 0i64);
    for (i, frame) in frames.iter().enumerate() {
        let (heap0, allocs0) = (live_bytes(), allocations());
        let t = Instant::now();
        let report = renderer
            .render_frame(frame, &mut image)
            .unwrap_or_else(|e| panic!("view {i} {}: {e:?}", describe(frame)));
        let secs = t.elapsed().as_secs_f64();
        let (heap1, allocs1) = (live_bytes(), allocations());
        if i >= WARM_UP && heap1 != heap0 {
            heap_changed += 1;
            heap_largest = heap_largest.max((heap1 - heap0).abs());
        }
        if leak > 0 {
            std::hint::black_box(vec![1u8; leak]).leak();
        }
        render_secs += secs;
        let slot = &mut per_kind[kind(&frame.cue)][frame.light.is_some() as usize];
        slot.0 += 1;
        slot.1 += secs;
        slot.2 += allocs1 - allocs0;
        allocs_of[i] = allocs1 - allocs0;
        let range = &mut alloc_range[kind(&frame.cue)];
        *range = (
            range.0.min(allocs1 - allocs0),
            range.1.max(allocs1 - allocs0),
        );
        let n = frame.size.width * frame.size.height;
        let img = &image[..n];
        assert!(
            img.iter().all(|v| v.is_finite()),
            "view {i}: non-finite pixel"
        );
        if i % KEEP_EVERY == 0 {
            let k = &mut kept[covering.len() + i / KEEP_EVERY];
            k.hash = hash_image(img);
            k.report = Some(report);
        }
        if i % CHECK_EVERY == 0 {
            let core_rep = fvr_core::render(&spectrum, frame, &mut core_img, &mut core_ws)
                .unwrap_or_else(|e| panic!("core, view {i} {}: {e:?}", describe(frame)));
            assert_eq!(core_rep.camera, report.camera, "view {i}");
            assert_eq!(core_rep.kernel_width, report.kernel_width, "view {i}");
            for (e, c) in exact64.iter_mut().zip(&core_img[..n]) {
                *e = *c as f64;
            }
            let d = rel_l2(img, &exact64[..n]);
            assert!(
                d <= VS_CORE,
                "view {i} {}: vs fvr-core {d:.2e} > {VS_CORE:.0e}",
                describe(frame)
            );
            worst_core = worst_core.max(d);
            checked_core += 1;
            let r = match frame.cue {
                DepthCue::None => Some(0.0),
                DepthCue::Exponential { extinction } => Some(extinction),
                _ => None,
            };
            if let (Some(r), None) = (r, frame.light) {
                let bg = spec.background() as f64;
                exact_image(
                    &blobs,
                    &report.camera,
                    frame,
                    r,
                    bg,
                    &mut exact,
                    &mut exact64,
                );
                let e = rel_l2(img, &exact64[..n]);
                assert!(
                    e <= EPS,
                    "view {i} {}: vs closed form {e:.2e} > {EPS:.0e}",
                    describe(frame)
                );
                worst_exact = worst_exact.max(e);
                checked_exact += 1;
            }
        }
        if i + 1 == WARM_UP {
            heap_base = Some(live_bytes());
        }
        if (i + 1) % SAMPLE_EVERY == 0 {
            if let Some(kib) = rss_kib() {
                samples.push((i + 1, kib));
            }
        }
    }
    let rss_end = rss_kib();
    let heap_end = live_bytes();
    let hwm = status_kib("VmHWM:");
    let loop_secs = t_all.elapsed().as_secs_f64();

    // Bitwise identity: the kept requests again, with the soak's renderer (its workspaces now
    // at their largest, holding the last view's data), with a fresh two-thread renderer in
    // reverse order, and with fresh renderers on one and three threads.
    let mut mismatches: Vec<String> = Vec::new();
    let mut replay = |name: &str, r: &mut fvr_simd::Renderer, reverse: bool| {
        let order: Vec<&Kept> = if reverse {
            kept.iter().rev().collect()
        } else {
            kept.iter().collect()
        };
        for k in order {
            let frame = &k.frame;
            let rep = r.render_frame(frame, &mut image).unwrap();
            let n = frame.size.width * frame.size.height;
            let h = hash_image(&image[..n]);
            if h != k.hash || Some(rep) != k.report {
                mismatches.push(format!(
                    "{name}: {} {} {} (image {}, report {})",
                    k.label.0,
                    k.label.1,
                    describe(frame),
                    if h == k.hash { "same" } else { "differs" },
                    if Some(rep) == k.report {
                        "same"
                    } else {
                        "differs"
                    },
                ));
            }
        }
    };
    replay("same renderer, later", &mut renderer, false);
    drop(renderer);
    for (threads, reverse) in [(2, true), (1, false), (3, true)] {
        let mut fresh = fvr_simd::Renderer::new(&spec, threads).unwrap();
        replay(&format!("fresh, {threads} threads"), &mut fresh, reverse);
    }

    let mib = |k: Option<u64>| {
        k.map_or("n/a".to_string(), |k| {
            format!("{:.2} MiB", k as f64 / 1024.0)
        })
    };
    eprintln!(
        "soak: {views} views of {DIMS:?} blobs, eps {EPS:e} (w = {}), {threads} threads",
        plan.kernel().width
    );
    eprintln!(
        "soak: rss start {}, after prepare + renderer {}, after covering warm-up ({} frames) {}, \
         end {}, peak {}",
        mib(rss_start),
        mib(rss_prepared),
        covering.len(),
        mib(rss_covered),
        mib(rss_end),
        mib(hwm)
    );
    let list: Vec<String> = samples.iter().map(|(v, k)| format!("{v}:{k}")).collect();
    eprintln!(
        "soak: rss KiB every {SAMPLE_EVERY} views: {}",
        list.join(" ")
    );
    eprintln!(
        "soak: render time {render_secs:.2} s ({:.0} views/s, {:.3} ms/view); wall \
         {loop_secs:.2} s including the checks ({:.0}% rendering)",
        views as f64 / render_secs,
        1e3 * render_secs / views as f64,
        percent(render_secs, loop_secs)
    );
    for ((name, slots), (lo, hi)) in KINDS.iter().zip(&per_kind).zip(alloc_range) {
        let [(n0, s0, a0), (n1, s1, a1)] = *slots;
        eprintln!(
            "soak:   {name:<11} unlit {n0:>5} views {:>7.3} ms/view, lit {n1:>5} views {:>7.3} \
             ms/view; allocations per view {:.2} (fewest {lo}, most {hi})",
            1e3 * s0 / n0.max(1) as f64,
            1e3 * s1 / n1.max(1) as f64,
            (a0 + a1) as f64 / (n0 + n1).max(1) as f64,
        );
    }
    // Views that allocated more than the fewest of their kind: the caches filling (a new
    // least-squares system, a new grid's FFT plans) or a workspace growing.
    let extra: Vec<usize> = (0..views)
        .filter(|&i| allocs_of[i] > alloc_range[kind(&frames[i].cue)].0)
        .collect();
    eprintln!(
        "soak: {} views allocated more than the fewest of their kind: {:?}",
        extra.len(),
        extra
            .iter()
            .map(|&i| (i, KINDS[kind(&frames[i].cue)], allocs_of[i]))
            .collect::<Vec<_>>()
    );
    eprintln!(
        "soak: {checked_core} views vs fvr-core: worst {worst_core:.2e}; {checked_exact} vs the \
         closed form: worst {worst_exact:.2e}; {} requests replayed 4 times, {} mismatches",
        kept.len(),
        mismatches.len()
    );

    let heap_base = heap_base.unwrap_or(heap_end);
    let heap_growth = heap_end - heap_base;
    eprintln!(
        "soak: live heap {heap_base} bytes at view {WARM_UP}, {heap_end} at the end \
         ({heap_growth:+} bytes, limit {HEAP_LIMIT}); {heap_changed} views after the warm-up left \
         it changed, by at most {heap_largest} bytes"
    );
    assert!(
        heap_growth.abs() <= HEAP_LIMIT,
        "the live heap changed by {heap_growth} bytes after the warm-up"
    );
    assert!(
        mismatches.is_empty(),
        "not bitwise identical:\n{}",
        mismatches.join("\n")
    );
    match samples.iter().find(|(v, _)| *v == WARM_UP) {
        Some(&(_, base)) => {
            let top = samples.iter().map(|s| s.1).max().unwrap();
            let growth = top.saturating_sub(base);
            eprintln!(
                "soak: rss baseline {base} KiB at view {WARM_UP}, highest later sample {top} KiB: \
                 growth {growth} KiB (limit {GROWTH_LIMIT_KIB} KiB)"
            );
            assert!(
                growth <= GROWTH_LIMIT_KIB,
                "resident memory grew by {growth} KiB after the warm-up: {}",
                list.join(" ")
            );
        }
        None => eprintln!(
            "soak: no resident-set sample at view {WARM_UP} (no /proc/self/status, or fewer \
             views): memory check skipped"
        ),
    }
}

/// fvr-core's fixed-point path (Q15 spectrum, Q31 workspace) on a few hundred random views:
/// plain and exponential, every size. The core allocates nothing per view, so its memory is
/// flat by construction; what is checked is bitwise determinism (every view rendered twice,
/// the second pass in reverse order, block exponents included) and that the images stay within
/// Q15's plain bound (3e-3, tests/fixed_point.rs) of the closed form.
#[test]
fn soak_q15_core_is_deterministic() {
    const Q15_VIEWS: usize = 300;
    const Q15_BOUND: f64 = 3e-3;
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (vol, blobs) = volume();
    let req = PlanRequest {
        max_extinction: R_MAX,
        best_effort: true,
        ..PlanRequest::tolerance(EPS)
    };
    let plan = Plan::new(DIMS, &req).unwrap();
    let mut spec = vec![CQ15_ZERO; plan.spectrum_len_as(Precision::Q15)];
    let mut scratch = vec![CQ15_ZERO; plan.prepare_scratch_len_as(Precision::Q15)];
    let spectrum = fvr_core::prepare_as::<Q15, f32>(
        &plan,
        &vol,
        Background::BorderMedian,
        &mut spec,
        &mut scratch,
    )
    .unwrap();
    drop(scratch);
    let ws_len = SIZES
        .iter()
        .map(|&(width, height)| {
            plan.memory_as(ImageSize { width, height }, Precision::Q15)
                .workspace
        })
        .max()
        .unwrap();
    // Written now (see soak_simd_renderer), the workspace with codes a render must not read.
    let mut ws = vec![
        CQ31 {
            re: 0x1234_5678,
            im: -0x0765_4321
        };
        ws_len
    ];
    let n_px = largest_pixels();
    let mut img = vec![Q15(0x5555); n_px];
    let mut as_f32 = vec![f32::NAN; n_px];
    let mut exact = vec![f32::NAN; n_px];
    let mut exact64 = vec![f64::NAN; n_px];

    let mut rng = Rng(0x0015_50A4);
    let frames: Vec<Frame> = (0..Q15_VIEWS)
        .map(|i| {
            let (width, height) = SIZES[i % SIZES.len()];
            let cue = if i % 2 == 0 {
                DepthCue::None
            } else {
                DepthCue::Exponential {
                    extinction: pick(&mut rng, &EXTINCTIONS),
                }
            };
            Frame {
                view: random_view(&mut rng),
                size: ImageSize { width, height },
                cue,
                light: None,
            }
        })
        .collect();
    let rss_before = rss_kib();
    let mut render = |frame: &Frame, img: &mut [Q15]| -> (u64, fvr_core::Rendered) {
        let r = fvr_core::render_as::<Q15>(&spectrum, frame, img, &mut ws)
            .unwrap_or_else(|e| panic!("q15 {}: {e:?}", describe(frame)));
        let n = frame.size.width * frame.size.height;
        let h = hash_words(
            img[..n]
                .iter()
                .map(|p| p.0 as u16 as u32)
                .chain([r.exponent as u32]),
        );
        (h, r)
    };
    let mut first = vec![(0u64, None); Q15_VIEWS];
    let mut worst = 0.0f64;
    for (i, frame) in frames.iter().enumerate() {
        let (h, r) = render(frame, &mut img);
        first[i] = (h, Some(r));
        let n = frame.size.width * frame.size.height;
        fvr_core::pixels_to_f32::<Q15>(&img[..n], r.exponent, &mut as_f32[..n]);
        let cam = r.report.camera;
        let ext = match frame.cue {
            DepthCue::Exponential { extinction } => extinction,
            _ => 0.0,
        };
        let bg = spectrum.background() as f64;
        exact_image(&blobs, &cam, frame, ext, bg, &mut exact, &mut exact64);
        let e = rel_l2(&as_f32[..n], &exact64[..n]);
        assert!(
            e <= Q15_BOUND,
            "q15 {}: vs closed form {e:.2e}",
            describe(frame)
        );
        worst = worst.max(e);
    }
    let mut mismatches = Vec::new();
    for (i, frame) in frames.iter().enumerate().rev() {
        let (h, r) = render(frame, &mut img);
        if (h, Some(r)) != first[i] {
            mismatches.push(format!("q15 view {i} {}", describe(frame)));
        }
    }
    let rss_after = rss_kib();
    eprintln!(
        "soak q15: {Q15_VIEWS} views twice, worst vs closed form {worst:.2e}, rss {:?} -> {:?} \
         KiB, {} mismatches",
        rss_before,
        rss_after,
        mismatches.len()
    );
    assert!(mismatches.is_empty(), "{}", mismatches.join("\n"));
}

const CQ15_ZERO: fvr_core::fixed::CQ15 = fvr_core::fixed::CQ15::ZERO;
