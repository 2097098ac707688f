//! `fvr render`: one view to .npy or .png.

use super::{check_size, Global};
use crate::cli::RenderCmd;
use crate::failure::{buffer, Failure};
use crate::geometry;
use crate::io::{write_npy_f32, write_png};
use crate::output::{self, Kind};
use crate::pipeline;
use crate::report::{
    InputReport, MemoryReport, OutputReport, PlanReport, RenderReport, Report, Times, ViewReport,
};
use fvr_core::{ImageSize, Spectrum};
use num_complex::Complex32;
use std::time::Instant;

pub fn run(cmd: &RenderCmd, g: Global) -> Result<(), Failure> {
    // Everything that needs no file is checked first: a mistake costs no load.
    pipeline::check_input(&cmd.input)?;
    let req = pipeline::plan_request(&cmd.opts)?;
    let resolved = geometry::resolve(cmd.view, cmd.opts.up)?;
    let view = resolved.view;
    let size = check_size(cmd.opts.size)?;
    let kind = output::kind(&cmd.out)?;
    output::check_file("--out", &cmd.out)?;
    output::check_window(cmd.opts.window)?;
    if kind == Kind::Npy {
        if cmd.opts.window.is_some() {
            return Err(Failure::usage(
                "--window applies to .png output; .npy holds the exact image, unscaled",
            ));
        }
        if cmd.opts.bits.is_some() {
            return Err(Failure::usage(
                "--bits applies to .png output; .npy is always float32",
            ));
        }
    }
    let bits = cmd.opts.bits.unwrap_or(8);

    let mut src = pipeline::load(&cmd.input, g.progress())?;
    let mut times = Times {
        load: src.load_s,
        resample: src.resample_s,
        ..Times::default()
    };
    let side = match size {
        Some(s) => s,
        None => {
            let n = geometry::default_size(&view, src.dims)?;
            [n, n]
        }
    };
    let size = ImageSize {
        width: side[0],
        height: side[1],
    };

    let t = Instant::now();
    let plan = pipeline::plan(src.dims, &req)?;
    let memory = plan
        .memory_for_view(&view, size)
        .map_err(|e| Failure::core(&format!("--size {}x{}", side[0], side[1]), e))?;
    times.plan = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let bg = pipeline::background(cmd.opts.background);
    let (spectrum, c) = pipeline::prepare(&plan, &src.data, bg, g.progress())?;
    times.prepare = Some(t.elapsed().as_secs_f64());
    // The samples are no longer needed; give their memory back before rendering.
    src.data = Vec::new();
    let spectrum =
        Spectrum::from_parts(&plan, &spectrum, c).map_err(|e| Failure::core("spectrum", e))?;

    let t = Instant::now();
    let mut image = buffer(memory.image, 0.0f32, "image")?;
    let mut workspace = buffer(memory.workspace, Complex32::new(0.0, 0.0), "workspace")?;
    let camera = fvr_core::render_plain(&spectrum, &view, size, &mut image, &mut workspace)
        .map_err(|e| Failure::core("render", e))?;
    times.slice_image = Some(t.elapsed().as_secs_f64());
    drop(workspace);

    let t = Instant::now();
    let (lo, hi) = output::min_max(&image);
    let (w, h) = (size.width, size.height);
    let (window, window_from) = match kind {
        Kind::Npy => (None, None),
        Kind::Png => match cmd.opts.window {
            Some(win) => (Some(win), Some("--window")),
            None => (Some([lo as f64, hi as f64]), Some("image min..max")),
        },
    };
    let written = match (kind, window) {
        (Kind::Png, Some(win)) => {
            write_png(&cmd.out, w, h, 1, bits, &output::tone_map(&image, win))
        }
        _ => write_npy_f32(&cmd.out, &[h, w], &image),
    };
    written.map_err(|e| {
        Failure::internal(format!("--out {}: cannot write: {e}", cmd.out.display()))
    })?;
    times.write = Some(t.elapsed().as_secs_f64());

    let report = RenderReport {
        command: "render",
        input: InputReport::new(&src),
        view: ViewReport {
            direction: view.direction,
            up_hint: view.up,
            right: camera.right,
            up: camera.up,
            slice_grid: [camera.lu, camera.lv],
        },
        plan: PlanReport::new(
            &plan,
            Some(c),
            matches!(cmd.opts.background, crate::cli::BackgroundArg::Value(_)),
        ),
        memory: MemoryReport::from(memory),
        output: OutputReport {
            path: cmd.out.display().to_string(),
            format: match kind {
                Kind::Npy => "npy",
                Kind::Png => "png",
            },
            width: w,
            height: h,
            bits: (kind == Kind::Png).then_some(bits),
            window,
            window_from,
            image_min: lo,
            image_max: hi,
        },
        times,
        notes: resolved.note.into_iter().collect(),
    };
    report.emit(g.json, g.quiet);
    Ok(())
}
