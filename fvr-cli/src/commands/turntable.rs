//! `fvr turntable`: N views about an axis from one prepared spectrum.
//!
//! All frames are rendered before anything is written, so the tone map can be shared (the
//! global min..max, or `--window`) and an error while rendering leaves no file. If writing
//! fails part way, the files this run already wrote are removed again (and the frame folder,
//! if this run created it). Depth cues, shading and colour are those of `render`; colour frames
//! are RGB PNGs or an RGB APNG (a GIF is grey).

use super::{check_size, Global};
use crate::cli::{BackgroundArg, TurntableCmd};
use crate::colour;
use crate::failure::{buffer, Failure};
use crate::geometry;
use crate::io::write_png;
use crate::look;
use crate::output::{self, Written};
use crate::pipeline;
use crate::report::{
    ColourReport, CueReport, EngineReport, InputReport, MemoryReport, PlanReport, Report, Times,
    TurntableReport,
};
use fvr_core::{Frame, ImageSize, Memory};
use std::path::Path;
use std::time::Instant;

pub fn run(cmd: &TurntableCmd, g: Global) -> Result<(), Failure> {
    pipeline::check_input(&cmd.input)?;
    let look = look::resolve(&cmd.opts.look)?;
    let tf_path = cmd.opts.look.tf.as_deref();
    pipeline::check_colour(&cmd.input, tf_path)?;
    if cmd.gif.is_some() && (tf_path.is_some() || cmd.input.scene.is_some()) {
        return Err(Failure::usage(
            "--gif: a GIF is grey; colour (--tf, --scene) needs --apng or --out-dir",
        ));
    }
    let req = pipeline::plan_request(&cmd.opts, &look)?;
    let orbit = geometry::orbit(cmd.axis, cmd.elevation, cmd.view, cmd.frames, cmd.opts.up)?;
    let size = check_size(cmd.opts.size)?;
    if !(cmd.fps.is_finite() && cmd.fps > 0.0 && cmd.fps <= 1000.0) {
        return Err(Failure::usage(format!(
            "--fps {}: the frame rate must be in (0, 1000]",
            cmd.fps
        )));
    }
    output::check_window(cmd.opts.window)?;
    let bits = cmd.opts.bits.unwrap_or(8);
    if let Some(d) = &cmd.out_dir {
        output::check_dir("--out-dir", d)?;
    }
    if let Some(f) = &cmd.apng {
        output::check_file("--apng", f)?;
    }
    if let Some(f) = &cmd.gif {
        output::check_file("--gif", f)?;
        if bits == 16 && cmd.out_dir.is_none() {
            return Err(Failure::usage(
                "--bits 16: a GIF is 8-bit; use --apng or --out-dir for 16-bit frames",
            ));
        }
    }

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
            let mut n = 0;
            for v in &orbit.views {
                n = n.max(geometry::default_size(v, src.dims)?);
            }
            [n, n]
        }
    };
    let size = ImageSize {
        width: side[0],
        height: side[1],
    };
    if cmd.gif.is_some() {
        output::check_gif_size(size.width, size.height)?;
    }
    let mut emission = pipeline::emission(&mut src, tf.as_ref().zip(tf_path))?;

    let t = Instant::now();
    let precision = cmd.opts.planned.precision;
    let plan = pipeline::plan_for_volumes(src.dims, &req, &cmd.opts, &emission.volumes)?;
    let size_err = |e| Failure::core(&format!("--size {}x{}", side[0], side[1]), e);
    // One workspace serves every frame: the largest any of them needs.
    let mut memory: Option<Memory> = None;
    let mut largest = [0, 0];
    for v in &orbit.views {
        let m = plan
            .memory_for_view_as(v, size, precision)
            .map_err(size_err)?;
        let cam = fvr_core::Camera::new(v, size, src.dims).map_err(size_err)?;
        largest = [largest[0].max(cam.lu), largest[1].max(cam.lv)];
        if memory.is_none_or(|old| m.workspace > old.workspace) {
            memory = Some(m);
        }
    }
    let memory = memory.expect("at least one frame");
    times.plan = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let bg = pipeline::background(cmd.opts.background);
    let volumes = std::mem::take(&mut emission.volumes);
    let planned = cmd.opts.planned.for_views(orbit.views.len());
    let prepared = pipeline::prepare_all(&plan, volumes, bg, g.progress(), &planned)?;
    times.prepare = Some(t.elapsed().as_secs_f64());
    let backgrounds = prepared.backgrounds();

    let t = Instant::now();
    let n_px = size.width * size.height;
    let mut engine = pipeline::Engine::new(&planned, &plan, &prepared, memory.workspace, n_px)?;
    let mut frames: Vec<Vec<f32>> = Vec::with_capacity(orbit.views.len());
    let channels = prepared.len();
    // Frames are rendered in batches (each view whole on one thread; fvr-simd's throughput
    // mode), a few per thread so the progress bar moves.
    let per_batch = 4 * cmd.opts.planned.thread_count().max(1);
    let mut images = Vec::with_capacity(per_batch);
    for _ in 0..per_batch.min(orbit.views.len()) {
        images.push(buffer(channels * n_px, 0.0f32, "image")?);
    }
    let mut cue: Option<CueReport> = None;
    let mut channels_out = 1;
    let bar = g
        .progress()
        .bar(orbit.views.len() as u64, "rendering frames");
    for views in orbit.views.chunks(per_batch) {
        let batch: Vec<Frame> = views
            .iter()
            .map(|v| Frame {
                view: *v,
                size,
                cue: look.cue,
                light: look.light,
            })
            .collect();
        let images = &mut images[..batch.len()];
        let reports = pipeline::render_frames(&batch, &look, images, &mut engine)?;
        for ((fr, image), frame) in reports.iter().zip(images.iter_mut()).zip(&batch) {
            let this = CueReport::new(&look, &plan, fr)?;
            cue = Some(match cue {
                None => this,
                Some(c) => c.worst(&this),
            });
            let chans = fvr_simd::render::channel_images(frame, image, channels);
            let (nch, image) = output::compose(emission.channels.as_ref(), &chans, n_px)?;
            channels_out = nch;
            frames.push(image);
            bar.inc();
        }
    }
    bar.finish();
    drop(images);
    times.slice_image = Some(t.elapsed().as_secs_f64());
    drop(engine);
    drop(prepared);

    let (window, window_from) = match cmd.opts.window {
        Some(w) => (w, "--window"),
        None => {
            let (lo, hi) = frames
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |acc, f| {
                    let (lo, hi) = output::min_max(f);
                    (acc.0.min(lo), acc.1.max(hi))
                });
            ([lo as f64, hi as f64], "min..max over all frames")
        }
    };
    let mapped: Vec<Vec<f32>> = frames.iter().map(|f| output::tone_map(f, window)).collect();
    drop(frames);

    let t = Instant::now();
    let outputs = write_all(cmd, size, channels_out, bits, &mapped, g)?;
    times.write = Some(t.elapsed().as_secs_f64());

    TurntableReport {
        command: "turntable",
        input: InputReport::new(&src),
        frames: orbit.views.len(),
        axis: cmd.axis,
        elevation_degrees: cmd.elevation,
        start: orbit.start,
        views: orbit.views.iter().map(|v| v.direction).collect(),
        up_hint: orbit.views[0].up,
        image_size: side,
        largest_slice_grid: largest,
        cue: cue.expect("at least one frame"),
        colour: ColourReport::new(&emission, backgrounds.clone()),
        plan: PlanReport::new(
            &plan,
            backgrounds.first().copied(),
            matches!(cmd.opts.background, BackgroundArg::Value(_)),
        ),
        memory: MemoryReport::of(memory, backgrounds.len()),
        window,
        window_from,
        bits: if cmd.gif.is_some() && cmd.out_dir.is_none() && cmd.apng.is_none() {
            8
        } else {
            bits
        },
        outputs,
        engine: EngineReport::new(&planned),
        times,
        notes: Vec::new(),
    }
    .emit(g.json, g.quiet);
    Ok(())
}

fn write_all(
    cmd: &TurntableCmd,
    size: ImageSize,
    channels: usize,
    bits: u8,
    frames: &[Vec<f32>],
    g: Global,
) -> Result<Vec<String>, Failure> {
    let (w, h) = (size.width, size.height);
    let mut written = Written::default();
    let fail = |p: &Path, e: std::io::Error| {
        Failure::internal(format!("{}: cannot write: {e}", p.display()))
    };
    let mut outputs = Vec::new();
    if let Some(dir) = &cmd.out_dir {
        if !dir.exists() {
            std::fs::create_dir(dir).map_err(|e| fail(dir, e))?;
            written.created_dir = Some(dir.clone());
        }
        let bar = g.progress().bar(frames.len() as u64, "writing frames");
        for (k, f) in frames.iter().enumerate() {
            let p = dir.join(output::frame_name(k, frames.len()));
            write_png(&p, w, h, channels, bits, f).map_err(|e| fail(&p, e))?;
            written.files.push(p);
            bar.inc();
        }
        bar.finish();
        outputs.push(format!(
            "{} frames in {}",
            frames.len(),
            dir.join(output::frame_name(0, frames.len())).display()
        ));
    }
    if let Some(p) = &cmd.apng {
        output::write_apng(p, w, h, channels, bits, cmd.fps, frames).map_err(|e| fail(p, e))?;
        written.files.push(p.clone());
        outputs.push(format!("APNG {}", p.display()));
    }
    if let Some(p) = &cmd.gif {
        output::write_gif(p, w, h, cmd.fps, frames).map_err(|e| fail(p, e))?;
        written.files.push(p.clone());
        outputs.push(format!("GIF {}", p.display()));
    }
    written.keep();
    Ok(outputs)
}
