//! A firmware-style renderer: the built-in 32^3 blob phantom rendered in Q15, Q31 and f32 from
//! static buffers whose sizes come from fvr-core's `const fn`s, each image checked against the
//! phantom's closed form (`phantom::closed_form_image`) for a plain view and an exponentially
//! cued one. Exit status 0 only when every format meets its bound.
//!
//! The Q15 and Q31 paths take the volume as `i16` codes (the integer input path: centring,
//! normalisation, FFTs, slice and image are integer arithmetic); f32 takes it as f32.
//!
//! The stack high-water mark is measured, not guessed: before each phase (planning, prepare,
//! each render) the 4 MiB below the current frame are painted with a pattern, and after it the
//! deepest word that no longer holds the pattern gives the bytes used below `main`'s frame.
#![no_std]
#![no_main]
// Single-format builds (`--no-default-features --features q15`) leave the others unused.
#![cfg_attr(
    not(all(feature = "f32", feature = "q31", feature = "q15")),
    allow(unused)
)]

use core::fmt::Write;
use fvr_core::fixed::{CQ15, CQ31, Q15, Q31};
use fvr_core::phantom::{closed_form_image, demo_blobs, sample, Blob};
use fvr_core::plan::Memory;
use fvr_core::{
    pixels_to_f32, prepare_as, render_as, Background, Camera, DepthCue, Error, Format, Frame,
    ImageSize, Plan, PlanRequest, Precision, View, Voxel,
};
use num_complex::Complex32;

const N: usize = 32;
const DIMS: [usize; 3] = [N; 3];
const SIGMA: f64 = 2.0;
const SIZE: ImageSize = ImageSize {
    width: 48,
    height: 48,
};
const VOXELS: usize = N * N * N;
const PIXELS: usize = SIZE.width * SIZE.height;
/// Extinction of the cued frame: R N = 4.
const EXTINCTION: f64 = 4.0 / N as f64;

/// Exact buffer sizes of each format, for any view at `SIZE` (static placement).
const M_F32: Memory = Memory::of(DIMS, SIGMA, SIZE, Precision::F32);
const M_Q31: Memory = Memory::of(DIMS, SIGMA, SIZE, Precision::Q31);
const M_Q15: Memory = Memory::of(DIMS, SIGMA, SIZE, Precision::Q15);

const C0: Complex32 = Complex32::new(0.0, 0.0);

static mut VOLUME: [f32; VOXELS] = [0.0; VOXELS];
#[cfg(feature = "q15")]
static mut CODES: [i16; VOXELS] = [0; VOXELS];
static mut REFERENCE: [f32; PIXELS] = [0.0; PIXELS];
static mut OUT: [f32; PIXELS] = [0.0; PIXELS];

#[cfg(feature = "f32")]
static mut F32_SPECTRUM: [Complex32; M_F32.spectrum] = [C0; M_F32.spectrum];
#[cfg(feature = "f32")]
static mut F32_SCRATCH: [Complex32; M_F32.prepare_scratch] = [C0; M_F32.prepare_scratch];
#[cfg(feature = "f32")]
static mut F32_WORKSPACE: [Complex32; M_F32.workspace] = [C0; M_F32.workspace];
#[cfg(feature = "f32")]
static mut F32_IMAGE: [f32; M_F32.image] = [0.0; M_F32.image];

#[cfg(feature = "q31")]
static mut Q31_SPECTRUM: [CQ31; M_Q31.spectrum] = [CQ31::ZERO; M_Q31.spectrum];
#[cfg(feature = "q31")]
static mut Q31_SCRATCH: [CQ31; M_Q31.prepare_scratch] = [CQ31::ZERO; M_Q31.prepare_scratch];
#[cfg(feature = "q31")]
static mut Q31_WORKSPACE: [CQ31; M_Q31.workspace] = [CQ31::ZERO; M_Q31.workspace];
#[cfg(feature = "q31")]
static mut Q31_IMAGE: [Q31; M_Q31.image] = [Q31::ZERO; M_Q31.image];

#[cfg(feature = "q15")]
static mut Q15_SPECTRUM: [CQ15; M_Q15.spectrum] = [CQ15::ZERO; M_Q15.spectrum];
#[cfg(feature = "q15")]
static mut Q15_SCRATCH: [CQ15; M_Q15.prepare_scratch] = [CQ15::ZERO; M_Q15.prepare_scratch];
#[cfg(feature = "q15")]
static mut Q15_WORKSPACE: [CQ31; M_Q15.workspace] = [CQ31::ZERO; M_Q15.workspace];
#[cfg(feature = "q15")]
static mut Q15_IMAGE: [Q15; M_Q15.image] = [Q15::ZERO; M_Q15.image];

#[repr(C)]
struct Timespec {
    sec: i64,
    nsec: i64,
}

#[link(name = "c")]
extern "C" {
    fn write(fd: i32, buf: *const u8, count: usize) -> isize;
    fn clock_gettime(clock: i32, ts: *mut Timespec) -> i32;
    fn exit(code: i32) -> !;
}

struct Stdout;

impl Write for Stdout {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        // SAFETY: the pointer and length come from a valid &str; fd 1 is stdout.
        unsafe { write(1, s.as_ptr(), s.len()) };
        Ok(())
    }
}

/// The precompiled `core` for this target refers to the unwinding personality routine even
/// though this program aborts on panic and never unwinds; a stub satisfies the linker.
#[no_mangle]
pub extern "C" fn rust_eh_personality() {}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    let _ = Stdout.write_str("fvr-firmware: panic\n");
    // SAFETY: exit never returns and takes a plain status code.
    unsafe { exit(101) }
}

/// Monotonic time in seconds.
fn now() -> f64 {
    let mut ts = Timespec { sec: 0, nsec: 0 };
    // SAFETY: a valid pointer to a timespec; CLOCK_MONOTONIC is 1 on Linux.
    unsafe { clock_gettime(1, &mut ts) };
    ts.sec as f64 + ts.nsec as f64 * 1e-9
}

// ---------------------------------------------------------------------------
// Stack painting
// ---------------------------------------------------------------------------

const PAINT_BYTES: usize = 4 << 20;
/// Bytes below `main`'s marker left unpainted (the painter's own frame lives there).
const GAP: usize = 4096;
const PATTERN: u64 = 0xA5A5_5A5A_C3C3_3C3C;

/// Painting is off when the program gets an argument (`--no-paint`, for running under tools
/// such as valgrind that refuse accesses far below the stack pointer).
static mut PAINTING: bool = true;

fn painting() -> bool {
    // SAFETY: written once in `main` before any read; single-threaded.
    unsafe { *core::ptr::addr_of!(PAINTING) }
}

/// Fills `[top - GAP - PAINT_BYTES, top - GAP)` with the pattern.
#[inline(never)]
fn paint(top: usize) {
    if !painting() {
        return;
    }
    let hi = (top - GAP) & !7;
    let mut a = hi - PAINT_BYTES;
    while a < hi {
        // SAFETY: the main thread's stack below the current frame is mapped on demand up to the
        // stack limit (8 MiB by default), and nothing lives there while it is being painted.
        unsafe { (a as *mut u64).write_volatile(PATTERN) };
        a += 8;
    }
}

/// Bytes of stack used below `top` since the last `paint(top)`.
#[inline(never)]
fn high_water(top: usize) -> usize {
    if !painting() {
        return 0;
    }
    let hi = (top - GAP) & !7;
    let mut a = hi - PAINT_BYTES;
    // SAFETY: the same region `paint` wrote.
    while a < hi && unsafe { (a as *const u64).read_volatile() } == PATTERN {
        a += 8;
    }
    top - a
}

// ---------------------------------------------------------------------------
// Rendering
// ---------------------------------------------------------------------------

fn rel_l2(a: &[f32], b: &[f32]) -> f64 {
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(b) {
        num += (*x as f64 - *y as f64) * (*x as f64 - *y as f64);
        den += *y as f64 * *y as f64;
    }
    sqrt(num / den)
}

fn sqrt(x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let mut r = if x > 1.0 { x } else { 1.0 };
    for _ in 0..200 {
        r = 0.5 * (r + x / r);
    }
    r
}

/// One format's results.
struct Outcome {
    kernel: usize,
    errors: [f64; 2],
    estimates: [f64; 2],
    prepare_s: f64,
    render_s: [f64; 2],
    /// Stack used by each call into fvr-core (below the caller's frame): planning, prepare,
    /// the two renders.
    stack: [usize; 4],
    /// The program's deepest stack below `main`'s frame.
    total: usize,
}

/// Runs `f` with the stack below this frame painted; returns its result, the bytes of stack
/// `f` used and the deepest point below `main`'s marker `top`.
#[inline(never)]
fn measured<T>(top: usize, f: impl FnOnce() -> T) -> (T, usize, usize) {
    let here = 0u8;
    let from = core::hint::black_box(&here) as *const u8 as usize;
    paint(from);
    let r = f();
    let used = high_water(from);
    (r, used, top - from + used)
}

/// The two frames: an oblique plain view and an exponentially cued one.
fn frames() -> [Frame; 2] {
    [
        Frame::plain(View::along([0.31, 0.52, 0.79]), SIZE),
        Frame {
            cue: DepthCue::Exponential {
                extinction: EXTINCTION,
            },
            ..Frame::plain(View::along([-0.6, 0.2, 0.77]), SIZE)
        },
    ]
}

/// Spectrum, prepare scratch, workspace and image of a format.
type Buffers<'a, S> = (
    &'a mut [<S as fvr_core::Sample>::Spec],
    &'a mut [<S as fvr_core::Sample>::Spec],
    &'a mut [<S as fvr_core::Sample>::Work],
    &'a mut [<S as fvr_core::Sample>::Pixel],
);

#[allow(clippy::too_many_arguments)]
fn run<S: Format, V: Voxel>(
    request: &PlanRequest,
    volume: &[V],
    (spectrum, scratch, workspace, image): Buffers<S>,
    out: &mut [f32],
    reference: &mut [f32],
    blobs: &[Blob],
    scale: f32,
    top: usize,
) -> Result<Outcome, Error> {
    let (plan, plan_stack, deep0) = measured(top, || Plan::new_as(DIMS, request, S::PRECISION));
    let plan = plan?;
    let t0 = now();
    let (spectrum, prepare_stack, deep1) = measured(top, || {
        prepare_as::<S, V>(&plan, volume, Background::Value(0.0), spectrum, scratch)
    });
    let spectrum = spectrum?;
    let prepare_s = now() - t0;
    let mut outcome = Outcome {
        kernel: plan.kernel().width,
        errors: [0.0; 2],
        estimates: [0.0; 2],
        prepare_s,
        render_s: [0.0; 2],
        stack: [plan_stack, prepare_stack, 0, 0],
        total: deep0.max(deep1),
    };
    for (i, frame) in frames().iter().enumerate() {
        let t0 = now();
        let (rendered, stack, deep) =
            measured(top, || render_as::<S>(&spectrum, frame, image, workspace));
        let rendered = rendered?;
        outcome.render_s[i] = now() - t0;
        outcome.stack[2 + i] = stack;
        outcome.total = outcome.total.max(deep);
        pixels_to_f32::<S>(image, rendered.exponent, out);
        for v in out.iter_mut() {
            *v *= scale;
        }
        let camera = Camera::new(&frame.view, frame.size, DIMS)?;
        closed_form_image(blobs, &camera, frame.cue.extinction(), reference)?;
        outcome.errors[i] = rel_l2(out, reference);
        outcome.estimates[i] = rendered.report.estimate;
    }
    Ok(outcome)
}

/// The plan request of every format: a tolerance, the cued frame's extinction, best effort
/// (each image is checked against its bound here, not by the planner).
fn request(tolerance: f64) -> PlanRequest {
    PlanRequest {
        tolerance,
        max_extinction: EXTINCTION,
        best_effort: true,
        ..PlanRequest::default()
    }
}

/// The inputs every format renders from.
struct Scene<'a> {
    blobs: [Blob; fvr_core::phantom::DEMO_BLOBS],
    volume: &'a [f32],
    /// The phantom as `i16` codes at 3/4 of full scale (the integer input path).
    #[cfg_attr(not(feature = "q15"), allow(dead_code))]
    codes: &'a [i16],
    /// Volume units per code.
    #[cfg_attr(not(feature = "q15"), allow(dead_code))]
    code_scale: f32,
}

/// Q15 from the `i16` codes: every stage in integers (the codes' rounding, ~1e-5 relative, is
/// far below Q15's error).
#[cfg(feature = "q15")]
fn q15(
    scene: &Scene,
    out: &mut [f32],
    reference: &mut [f32],
    top: usize,
) -> Result<Outcome, Error> {
    // SAFETY: single-threaded program; the Q15 buffers are borrowed once, here.
    let b = unsafe {
        (
            &mut *core::ptr::addr_of_mut!(Q15_SPECTRUM),
            &mut *core::ptr::addr_of_mut!(Q15_SCRATCH),
            &mut *core::ptr::addr_of_mut!(Q15_WORKSPACE),
            &mut *core::ptr::addr_of_mut!(Q15_IMAGE),
        )
    };
    let buffers = (
        b.0.as_mut_slice(),
        b.1.as_mut_slice(),
        b.2.as_mut_slice(),
        b.3.as_mut_slice(),
    );
    run::<Q15, i16>(
        &request(1e-3),
        scene.codes,
        buffers,
        out,
        reference,
        &scene.blobs,
        scene.code_scale,
        top,
    )
}

/// Q31 from the f32 volume (codes would bring their own 1e-5 rounding, which Q31 would see).
#[cfg(feature = "q31")]
fn q31(
    scene: &Scene,
    out: &mut [f32],
    reference: &mut [f32],
    top: usize,
) -> Result<Outcome, Error> {
    // SAFETY: as in `q15`.
    let b = unsafe {
        (
            &mut *core::ptr::addr_of_mut!(Q31_SPECTRUM),
            &mut *core::ptr::addr_of_mut!(Q31_SCRATCH),
            &mut *core::ptr::addr_of_mut!(Q31_WORKSPACE),
            &mut *core::ptr::addr_of_mut!(Q31_IMAGE),
        )
    };
    let buffers = (
        b.0.as_mut_slice(),
        b.1.as_mut_slice(),
        b.2.as_mut_slice(),
        b.3.as_mut_slice(),
    );
    run::<Q31, f32>(
        &request(1e-6),
        scene.volume,
        buffers,
        out,
        reference,
        &scene.blobs,
        1.0,
        top,
    )
}

/// f32 (microfft) from the f32 volume.
#[cfg(feature = "f32")]
fn f32_case(
    scene: &Scene,
    out: &mut [f32],
    reference: &mut [f32],
    top: usize,
) -> Result<Outcome, Error> {
    // SAFETY: as in `q15`.
    let b = unsafe {
        (
            &mut *core::ptr::addr_of_mut!(F32_SPECTRUM),
            &mut *core::ptr::addr_of_mut!(F32_SCRATCH),
            &mut *core::ptr::addr_of_mut!(F32_WORKSPACE),
            &mut *core::ptr::addr_of_mut!(F32_IMAGE),
        )
    };
    let buffers = (
        b.0.as_mut_slice(),
        b.1.as_mut_slice(),
        b.2.as_mut_slice(),
        b.3.as_mut_slice(),
    );
    run::<f32, f32>(
        &request(1e-4),
        scene.volume,
        buffers,
        out,
        reference,
        &scene.blobs,
        1.0,
        top,
    )
}

type Case = fn(&Scene, &mut [f32], &mut [f32], usize) -> Result<Outcome, Error>;

#[no_mangle]
pub extern "C" fn main(argc: i32, _argv: *const *const u8) -> i32 {
    // SAFETY: before anything reads it; single-threaded.
    unsafe { *core::ptr::addr_of_mut!(PAINTING) = argc <= 1 };
    let marker = 0u8;
    let top = core::hint::black_box(&marker) as *const u8 as usize;
    let mut out = Stdout;
    // SAFETY: single-threaded program; each static is borrowed once, here.
    let (volume, reference, pixels) = unsafe {
        (
            &mut *core::ptr::addr_of_mut!(VOLUME),
            &mut *core::ptr::addr_of_mut!(REFERENCE),
            &mut *core::ptr::addr_of_mut!(OUT),
        )
    };
    let blobs = demo_blobs(DIMS);
    if sample(DIMS, &blobs, volume).is_err() {
        return 2;
    }
    let peak = volume.iter().fold(0.0f32, |m, v| m.max(*v));
    #[cfg(feature = "q15")]
    // SAFETY: as above.
    let codes: &mut [i16] = unsafe { &mut *core::ptr::addr_of_mut!(CODES) };
    #[cfg(not(feature = "q15"))]
    let codes: &mut [i16] = &mut [];
    for (c, v) in codes.iter_mut().zip(volume.iter()) {
        let x = *v / peak * 24576.0;
        *c = (x + if x >= 0.0 { 0.5 } else { -0.5 }) as i16;
    }
    let scene = Scene {
        blobs,
        volume,
        codes,
        code_scale: peak / 24576.0,
    };
    // Bounds against the closed form: the 3e-3 (Q15) and 1e-5 (Q31); the plan's
    // tolerance for f32.
    let cases: &[(Precision, f64, Case)] = &[
        #[cfg(feature = "q15")]
        (Precision::Q15, 3e-3, q15),
        #[cfg(feature = "q31")]
        (Precision::Q31, 1e-5, q31),
        #[cfg(feature = "f32")]
        (Precision::F32, 1e-4, f32_case),
    ];
    let mut ok = !cases.is_empty();
    let _ = writeln!(
        out,
        "fvr-firmware: {N}^3 blob phantom, {}x{} images, sigma {SIGMA}: plain view and exponential cue R.N = 4",
        SIZE.width, SIZE.height
    );
    for &(precision, bound, case) in cases {
        let m = Memory::of(DIMS, SIGMA, SIZE, precision);
        match case(&scene, pixels, reference, top) {
            Ok(o) => {
                let pass = o.errors.iter().all(|e| *e <= bound);
                ok &= pass;
                let _ = writeln!(
                    out,
                    "{precision}: w {} | plain {:.2e} (est {:.1e}), exp {:.2e} (est {:.1e}) <= {bound:e}: {} | prepare {:.1} ms, render {:.1} + {:.1} ms | spectrum {} B, prepare scratch {} B, workspace {} B, image {} B | stack used by Plan::new_as {} B, prepare_as {} B, render_as {} B (plain) / {} B (exp); program {} B",
                    o.kernel,
                    o.errors[0],
                    o.estimates[0],
                    o.errors[1],
                    o.estimates[1],
                    if pass { "ok" } else { "FAILED" },
                    o.prepare_s * 1e3,
                    o.render_s[0] * 1e3,
                    o.render_s[1] * 1e3,
                    m.spectrum_bytes(),
                    m.prepare_scratch_bytes(),
                    m.workspace_bytes(),
                    m.image_bytes(),
                    o.stack[0],
                    o.stack[1],
                    o.stack[2],
                    o.stack[3],
                    o.total,
                );
            }
            Err(e) => {
                ok = false;
                let _ = writeln!(out, "{precision}: {e}");
            }
        }
    }
    if ok {
        0
    } else {
        1
    }
}
