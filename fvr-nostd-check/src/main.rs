//! Prepares and renders a 16^3 blob phantom with fvr-core from static buffers, compares the
//! image with the closed form, prints the error and exits 0 when it is within tolerance.
#![no_std]
#![no_main]

use core::fmt::Write;
use fvr_core::phantom::{closed_form_image, demo_blobs, sample};
use fvr_core::plan::{prepare_scratch_len_for, spectrum_len_for, workspace_len_for};
use fvr_core::{prepare, render_plain, Background, Camera, ImageSize, Plan, PlanRequest, View};
use num_complex::Complex32;

const N: usize = 16;
const DIMS: [usize; 3] = [N, N, N];
const SIZE: ImageSize = ImageSize {
    width: 24,
    height: 24,
};
const TOLERANCE: f64 = 1e-3;
const ZERO: Complex32 = Complex32::new(0.0, 0.0);

/// Every buffer the renderer needs, sized at compile time.
struct Buffers {
    volume: [f32; N * N * N],
    spectrum: [Complex32; spectrum_len_for(DIMS, 2.0)],
    scratch: [Complex32; prepare_scratch_len_for(DIMS, 2.0)],
    workspace: [Complex32; workspace_len_for(DIMS, SIZE)],
    image: [f32; SIZE.width * SIZE.height],
    reference: [f32; SIZE.width * SIZE.height],
}

static mut BUFFERS: Buffers = Buffers {
    volume: [0.0; N * N * N],
    spectrum: [ZERO; spectrum_len_for(DIMS, 2.0)],
    scratch: [ZERO; prepare_scratch_len_for(DIMS, 2.0)],
    workspace: [ZERO; workspace_len_for(DIMS, SIZE)],
    image: [0.0; SIZE.width * SIZE.height],
    reference: [0.0; SIZE.width * SIZE.height],
};

#[link(name = "c")]
extern "C" {
    fn write(fd: i32, buf: *const u8, count: usize) -> isize;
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
    let _ = Stdout.write_str("fvr-nostd-check: panic\n");
    // SAFETY: exit never returns and takes a plain status code.
    unsafe { exit(101) }
}

fn run(b: &mut Buffers) -> Result<f64, fvr_core::Error> {
    let blobs = demo_blobs(DIMS);
    sample(DIMS, &blobs, &mut b.volume)?;
    let plan = Plan::new(DIMS, &PlanRequest::tolerance(TOLERANCE))?;
    let spectrum = prepare(
        &plan,
        &b.volume,
        Background::BorderMedian,
        &mut b.spectrum,
        &mut b.scratch,
    )?;
    let view = View::along([0.31, 0.52, 0.79]);
    let camera = render_plain(&spectrum, &view, SIZE, &mut b.image, &mut b.workspace)?;
    let reference = Camera::new(&view, SIZE, DIMS)?;
    closed_form_image(&blobs, &reference, 0.0, &mut b.reference)?;
    let _ = camera;
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (x, y) in b.image.iter().zip(b.reference.iter()) {
        num += (*x as f64 - *y as f64) * (*x as f64 - *y as f64);
        den += (*y as f64) * (*y as f64);
    }
    Ok(libm_sqrt(num / den))
}

fn libm_sqrt(x: f64) -> f64 {
    // Newton on f64; avoids depending on libm here just for one square root.
    if x <= 0.0 {
        return 0.0;
    }
    let mut r = if x > 1.0 { x } else { 1.0 };
    for _ in 0..200 {
        r = 0.5 * (r + x / r);
    }
    r
}

#[no_mangle]
pub extern "C" fn main(_argc: i32, _argv: *const *const u8) -> i32 {
    // SAFETY: single-threaded program; this is the only reference ever taken to BUFFERS.
    let buffers = unsafe { &mut *core::ptr::addr_of_mut!(BUFFERS) };
    let mut out = Stdout;
    match run(buffers) {
        Ok(err) if err <= TOLERANCE => {
            let _ = writeln!(
                out,
                "fvr-nostd-check: 16^3 phantom, relative L2 error {err:.3e} <= {TOLERANCE:e}: ok"
            );
            0
        }
        Ok(err) => {
            let _ = writeln!(
                out,
                "fvr-nostd-check: relative L2 error {err:.3e} above {TOLERANCE:e}"
            );
            1
        }
        Err(e) => {
            let _ = writeln!(out, "fvr-nostd-check: {e}");
            2
        }
    }
}
