//! `fvr render`: one view to .npy or .png, grey or colour, plain or depth-cued.

use super::{check_size, Global};
use crate::cli::{BackgroundArg, RenderCmd};
use crate::colour;
use crate::failure::{buffer, Failure};
use crate::geometry;
use crate::io::{write_npy_f32, write_png};
use crate::look;
use crate::output::{self, Kind};
use crate::pipeline;
use crate::report::{
    ColourReport, CueReport, EngineReport, InputReport, MemoryReport, OutputReport, PlanReport,
    RenderReport, Report, Times, ViewReport,
};
use fvr_core::{Frame, ImageSize};
use std::time::Instant;

pub fn run(cmd: &RenderCmd, g: Global) -> Result<(), Failure> {
    // Everything that needs no volume is checked first: a mistake costs no load.
    pipeline::check_input(&cmd.input)?;
    let look = look::resolve(&cmd.opts.look)?;
    let tf_path = cmd.opts.look.tf.as_deref();
    pipeline::check_colour(&cmd.input, tf_path)?;
    let req = pipeline::plan_request(&cmd.opts, &look)?;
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
    let tf = tf_path.map(colour::load_tf).transpose()?;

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
    let mut emission = pipeline::emission(&mut src, tf.as_ref().zip(tf_path))?;

    let t = Instant::now();
    let precision = cmd.opts.planned.precision;
    let plan = pipeline::plan_for_volumes(src.dims, &req, &cmd.opts, &emission.volumes)?;
    let memory = plan
        .memory_for_view_as(&view, size, precision)
        .map_err(|e| Failure::core(&format!("--size {}x{}", side[0], side[1]), e))?;
    times.plan = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let bg = pipeline::background(cmd.opts.background);
    let channels = emission.channels;
    // The volumes move into prepare, which frees each once its spectrum exists.
    let volumes = std::mem::take(&mut emission.volumes);
    // One view: the band's envelope pass would cost more than it saves (`--band auto`).
    let planned = cmd.opts.planned.for_views(1);
    let prepared = pipeline::prepare_all(&plan, volumes, bg, g.progress(), &planned)?;
    times.prepare = Some(t.elapsed().as_secs_f64());
    let backgrounds = prepared.backgrounds();

    let t = Instant::now();
    let n_px = size.width * size.height;
    let mut images = Vec::with_capacity(prepared.len());
    for _ in 0..prepared.len() {
        images.push(buffer(memory.image, 0.0f32, "image")?);
    }
    let mut engine =
        pipeline::Engine::new(&planned, &plan, &prepared, memory.workspace, memory.image)?;
    let frame = Frame {
        view,
        size,
        cue: look.cue,
        light: look.light,
    };
    let stage = g.progress().spinner("rendering");
    let fr = pipeline::render_frame(&frame, &look, &mut images, &mut engine)?;
    stage.finish();
    times.slice_image = Some(t.elapsed().as_secs_f64());
    drop(engine);
    drop(prepared);
    let cue = CueReport::new(&look, &plan, &fr)?;
    let camera = fr.camera;
    let mut notes: Vec<String> = resolved.note.into_iter().collect();
    if fr.estimate > plan.tolerance() {
        let why = if plan.best_effort() || !precision.is_fixed() {
            " (--best-effort)".to_string()
        } else {
            // The fixed-point renderer checks the plan's estimate, then reports its own: the
            // kernel's plus the roundoff this render measured, an upper estimate.
            format!(
                ": in {precision} it adds the roundoff this render measured to the plan's \
                 {:.1e} (an upper estimate; --precision q31 or a larger --tolerance leaves \
                 room)",
                plan.estimate().total()
            )
        };
        notes.push(format!(
            "the estimated error of this view, {:.1e}, misses the tolerance {:.0e}{why}",
            fr.estimate,
            plan.tolerance()
        ));
    }

    let t = Instant::now();
    let (nch, image) = output::compose(channels.as_ref(), &images, n_px)?;
    drop(images);
    let (lo, hi) = output::min_max(&image);
    let (w, h) = (size.width, size.height);
    let (window, window_from) = match kind {
        Kind::Npy => (None, None),
        Kind::Png => match cmd.opts.window {
            Some(win) => (Some(win), Some("--window")),
            None if nch == 3 => (
                Some([lo as f64, hi as f64]),
                Some("image min..max over all channels"),
            ),
            None => (Some([lo as f64, hi as f64]), Some("image min..max")),
        },
    };
    let written = match (kind, window) {
        (Kind::Png, Some(win)) => {
            write_png(&cmd.out, w, h, nch, bits, &output::tone_map(&image, win))
        }
        _ if nch == 3 => write_npy_f32(&cmd.out, &[h, w, 3], &image),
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
        cue,
        colour: ColourReport::new(&emission, backgrounds.clone()),
        plan: PlanReport::new(
            &plan,
            backgrounds.first().copied(),
            matches!(cmd.opts.background, BackgroundArg::Value(_)),
        ),
        memory: MemoryReport::of(memory, backgrounds.len()),
        output: OutputReport {
            path: cmd.out.display().to_string(),
            format: match kind {
                Kind::Npy => "npy",
                Kind::Png => "png",
            },
            width: w,
            height: h,
            channels: nch,
            bits: (kind == Kind::Png).then_some(bits),
            window,
            window_from,
            image_min: lo,
            image_max: hi,
        },
        engine: EngineReport::new(&planned),
        times,
        notes,
    };
    report.emit(g.json, g.quiet);
    Ok(())
}
