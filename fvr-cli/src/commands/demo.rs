//! `fvr demo [DIR]`: the paper's two kinds of test scene, each Fourier render beside the
//! spatial ray caster's image of the same view.
//!
//! - The red sphere behind a blue plane (fvr-core's `scene::SpherePlane`, an N^3 volume) seen
//!   along +z and -z, with R N = 6 (the front object hides the other, so the dominant colour
//!   of the overlap flips with the view) and with R = 0 (no occlusion: mirror images).
//! - A molecule (1HPV built in, or `--pdb FILE`) in CPK colours, without and with exponential
//!   depth cueing (an optical depth of 6 across the volume).
//!
//! The Fourier images use the exponential cue by the complex-shifted slice, planned for the
//! scene's R. The ray caster (`fvr_core::raycast`) renders the same model on the same camera:
//! band-limited interpolation (cardinal B-spline of degree 7), continuous integration
//! (Gauss-Legendre pieces between grid planes), homogeneous R, depth from the centre plane.
//! Its quadrature tolerance is [`RAY_TOLERANCE`] per piece rather than the reference's 1e-6:
//! the difference to the exact model stays far below the Fourier tolerance and the demo runs
//! in seconds; its rows are split over two threads.
//!
//! Every file goes through write-then-rename, and if anything fails the files this run wrote
//! are removed again (and DIR, if this run created it).

use super::Global;
use crate::cli::DemoCmd;
use crate::colour::{self, Emission};
use crate::failure::{buffer, Failure};
use crate::geometry;
use crate::io::{write_atomic, write_npy_f32, write_png};
use crate::look::Look;
use crate::output::{self, Written};
use crate::pipeline;
use crate::report::{num, seconds, Report};
use fvr_core::raycast::{Integration, Interpolation, Opacity, RayCast};
use fvr_core::{Background, Camera, DepthCue, Frame, ImageSize, PlanRequest};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The ray caster's quadrature tolerance per polynomial piece.
pub const RAY_TOLERANCE: f64 = 1e-4;
/// R times the depth of the volume along the view in the cued images.
pub const OPTICAL_DEPTH: f64 = 6.0;
/// The molecule's view.
const MOLECULE_VIEW: [f64; 3] = [1.0, 0.3, 0.2];
/// Pixels between the two images of a pair (before magnification).
const GAP: usize = 2;
/// Each image of a pair is magnified (pixel replication) to at least this width in the PNG.
const MIN_PNG_SIDE: usize = 256;

/// One image pair of the demo.
struct Case {
    name: &'static str,
    what: String,
    view: [f64; 3],
    extinction: f64,
}

/// One scene: its emission volumes and its cases.
struct Group {
    label: String,
    emission: Emission,
    dims: [usize; 3],
    cases: Vec<Case>,
}

#[derive(Serialize, Debug, Clone)]
pub struct CaseReport {
    pub name: String,
    pub scene: String,
    pub what: String,
    pub view: [f64; 3],
    pub extinction: f64,
    /// R times the depth of the volume along the view.
    pub optical_depth: f64,
    pub image_size: [usize; 2],
    /// The PNG's magnification (pixel replication).
    pub zoom: usize,
    pub spectra: usize,
    /// Side by side: Fourier left, ray caster right.
    pub png: String,
    pub fourier_npy: String,
    pub raycast_npy: String,
    /// |Fourier - ray caster| / |ray caster|, L2 over every pixel and channel.
    pub relative_l2: f64,
    /// max |Fourier - ray caster| over the ray caster's peak.
    pub max_relative: f64,
    /// fvr-core's estimate of the Fourier image's error.
    pub fourier_estimate: f64,
    /// The PNG's tone map.
    pub window: [f64; 2],
    pub fourier_seconds: f64,
    pub raycast_seconds: f64,
}

#[derive(Serialize, Debug, Clone)]
pub struct DemoReport {
    pub command: &'static str,
    pub dir: String,
    pub tolerance: f64,
    pub raycaster: String,
    pub cases: Vec<CaseReport>,
    /// Every file written, index.md last.
    pub files: Vec<String>,
    pub seconds: f64,
}

impl Report for DemoReport {
    fn text(&self) -> String {
        let mut out = String::new();
        for c in &self.cases {
            out.push_str(&format!(
                "{:<24} R {:<8} Fourier vs ray caster: rel. L2 {:.1e}, max {:.1e} of the peak \
                 (Fourier {}, ray caster {})\n",
                c.name,
                num(c.extinction),
                c.relative_l2,
                c.max_relative,
                seconds(c.fourier_seconds),
                seconds(c.raycast_seconds)
            ));
        }
        out.push_str(&format!(
            "wrote    {} files in {} ({} in all); see {}\n",
            self.files.len(),
            self.dir,
            seconds(self.seconds),
            Path::new(&self.dir).join("index.md").display()
        ));
        out
    }
}

fn check(cmd: &DemoCmd) -> Result<(), Failure> {
    if !(8..=256).contains(&cmd.n) {
        return Err(Failure::usage(format!(
            "--n {}: the sphere-plane side must be from 8 to 256",
            cmd.n
        )));
    }
    let eps = cmd.tolerance;
    if !(eps.is_finite() && eps > 0.0 && eps < 1.0) {
        return Err(Failure::usage(format!(
            "--tolerance {eps}: the tolerance must be a number in (0, 1), e.g. 1e-3"
        )));
    }
    let r = cmd.pdb_resolution;
    if !(r.is_finite() && r > 0.0) {
        return Err(Failure::usage(format!(
            "--pdb-resolution {r}: the voxel size must be a positive number of Å"
        )));
    }
    output::check_dir("DIR", &cmd.dir)
}

/// R sum_d |V_d| n_d for a unit view.
fn depth(dir: [f64; 3], dims: [usize; 3]) -> f64 {
    (0..3).map(|d| dir[d].abs() * dims[d] as f64).sum()
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}

pub fn run(cmd: &DemoCmd, g: Global) -> Result<(), Failure> {
    let start = Instant::now();
    check(cmd)?;
    let n = cmd.n;
    let r_sp = OPTICAL_DEPTH / n as f64;
    let sp = Group {
        label: format!("sphere-plane:{n}"),
        emission: colour::sphere_plane(n)?,
        dims: [n; 3],
        cases: vec![
            Case {
                name: "sphere_plane_front",
                what: "the red sphere behind the blue plane, seen along +z with R N = 6: the \
                       plane is in front and hides the sphere, blue dominates the overlap"
                    .into(),
                view: [0.0, 0.0, 1.0],
                extinction: r_sp,
            },
            Case {
                name: "sphere_plane_back",
                what: "the same scene seen along -z with R N = 6: now the sphere is in front, \
                       red dominates the overlap (the occlusion flips)"
                    .into(),
                view: [0.0, 0.0, -1.0],
                extinction: r_sp,
            },
            Case {
                name: "sphere_plane_front_r0",
                what: "along +z with R = 0 (the X-ray projection): no occlusion, red and blue \
                       add up to magenta where they overlap"
                    .into(),
                view: [0.0, 0.0, 1.0],
                extinction: 0.0,
            },
            Case {
                name: "sphere_plane_back_r0",
                what: "along -z with R = 0: the mirror image of the +z view".into(),
                view: [0.0, 0.0, -1.0],
                extinction: 0.0,
            },
        ],
    };
    let (pdb_name, pdb_path, pdb_bytes) = match &cmd.pdb {
        Some(p) => (p.display().to_string(), p.clone(), None),
        None => (
            "1HPV (built in)".to_string(),
            PathBuf::from("1hpv.pdb.gz (built in)"),
            Some(pipeline::BUILTIN_PDB),
        ),
    };
    let (mol_dims, voxel, mol_emission) =
        pipeline::molecule(&pdb_path, pdb_bytes, cmd.pdb_resolution)?;
    let mv = unit(MOLECULE_VIEW);
    let r_mol = OPTICAL_DEPTH / depth(mv, mol_dims);
    let mol = Group {
        label: format!("molecule {pdb_name} at {} Å per voxel", num(voxel)),
        emission: mol_emission,
        dims: mol_dims,
        cases: vec![
            Case {
                name: "molecule_plain",
                what: format!(
                    "{pdb_name} in CPK colours (C grey, O red, N blue, S yellow), no depth cue: \
                     every atom counts whatever its depth"
                ),
                view: MOLECULE_VIEW,
                extinction: 0.0,
            },
            Case {
                name: "molecule_cued",
                what: format!(
                    "the same view with exponential depth cueing, optical depth {} across the \
                     volume: near atoms bright, far ones fade",
                    num(OPTICAL_DEPTH)
                ),
                view: MOLECULE_VIEW,
                extinction: r_mol,
            },
        ],
    };
    let groups = [sp, mol];

    let steps: usize = groups.iter().map(|g| 1 + 2 * g.cases.len()).sum();
    let bar = g.progress().bar(steps as u64, "demo");
    let mut written = Written::default();
    if !cmd.dir.exists() {
        std::fs::create_dir(&cmd.dir)
            .map_err(|e| Failure::internal(format!("{}: cannot create: {e}", cmd.dir.display())))?;
        written.created_dir = Some(cmd.dir.clone());
    }
    let mut cases = Vec::new();
    for group in groups {
        render_group(cmd, group, &bar, &mut written, &mut cases)?;
    }
    bar.finish();

    let index = cmd.dir.join("index.md");
    let text = index_text(cmd, &cases);
    write_atomic(&index, |w| w.write_all(text.as_bytes()))
        .map_err(|e| Failure::internal(format!("{}: cannot write: {e}", index.display())))?;
    written.files.push(index);
    let files = written
        .files
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    written.keep();
    DemoReport {
        command: "demo",
        dir: cmd.dir.display().to_string(),
        tolerance: cmd.tolerance,
        raycaster: raycaster_text(),
        cases,
        files,
        seconds: start.elapsed().as_secs_f64(),
    }
    .emit(g.json, g.quiet);
    Ok(())
}

fn raycaster_text() -> String {
    format!(
        "fvr_core::raycast: band-limited interpolation (cardinal B-spline of degree {}), \
         continuous integration (Gauss-Legendre between grid planes, tolerance {:.0e} per \
         piece), homogeneous R, depth from the centre plane, the Fourier image's camera",
        fvr_core::raycast::BAND_LIMITED_DEGREE,
        RAY_TOLERANCE
    )
}

fn render_group(
    cmd: &DemoCmd,
    mut group: Group,
    bar: &crate::progress::Stage,
    written: &mut Written,
    out: &mut Vec<CaseReport>,
) -> Result<(), Failure> {
    let dims = group.dims;
    let r_max = group.cases.iter().map(|c| c.extinction).fold(0.0, f64::max);
    let req = PlanRequest {
        max_extinction: r_max,
        ..PlanRequest::tolerance(cmd.tolerance)
    };
    let plan = pipeline::plan(dims, &req, fvr_core::Precision::F32)?;
    let channels = group.emission.channels;
    // The ray caster needs the volumes too: prepare from copies.
    let volumes = group.emission.volumes.clone();
    let prepared = pipeline::prepare_all(
        &plan,
        volumes,
        Background::BorderMedian,
        crate::progress::Progress::new(false),
        &crate::cli::PlannedOpts::core(),
    )?;
    let backgrounds = prepared.backgrounds();
    bar.inc();
    for case in &group.cases {
        let resolved = geometry::resolve(case.view, None)?;
        let view = resolved.view;
        let side = geometry::default_size(&view, dims)?;
        let size = ImageSize {
            width: side,
            height: side,
        };
        let memory = plan
            .memory_for_view(&view, size)
            .map_err(|e| Failure::core("demo", e))?;
        let n_px = side * side;

        // Fourier.
        let t = Instant::now();
        let cue = if case.extinction > 0.0 {
            DepthCue::Exponential {
                extinction: case.extinction,
            }
        } else {
            DepthCue::None
        };
        let look = Look {
            cue,
            ..Look::default()
        };
        let frame = Frame {
            view,
            size,
            cue,
            light: None,
        };
        let mut images = Vec::new();
        for _ in 0..prepared.len() {
            images.push(buffer(n_px, 0.0f32, "image")?);
        }
        let mut engine = pipeline::Engine::new(
            &crate::cli::PlannedOpts::core(),
            &plan,
            &prepared,
            memory.workspace,
            n_px,
        )?;
        let fr = pipeline::render_frame(&frame, &look, &mut images, &mut engine)?;
        drop(engine);
        let (nch, fourier) = output::compose(channels.as_ref(), &images, n_px)?;
        let fourier_seconds = t.elapsed().as_secs_f64();
        bar.inc();

        // The ray caster, channel by channel, on the same camera.
        let t = Instant::now();
        for (i, image) in images.iter_mut().enumerate() {
            raycast(
                &group.emission.volumes[i],
                dims,
                backgrounds[i],
                case.extinction,
                &fr.camera,
                image,
            )?;
        }
        let (_, spatial) = output::compose(channels.as_ref(), &images, n_px)?;
        let raycast_seconds = t.elapsed().as_secs_f64();
        bar.inc();

        let (relative_l2, max_relative) = difference(&fourier, &spatial);
        let (flo, fhi) = output::min_max(&fourier);
        let (slo, shi) = output::min_max(&spatial);
        let window = [flo.min(slo) as f64, fhi.max(shi) as f64];
        let zoom = cmd.zoom.unwrap_or(MIN_PNG_SIDE.div_ceil(side)).max(1);
        let (pw, ph, pair) = side_by_side(&fourier, &spatial, side, side, nch, window, zoom);
        let png = cmd.dir.join(format!("{}.png", case.name));
        let f_npy = cmd.dir.join(format!("{}.fourier.npy", case.name));
        let s_npy = cmd.dir.join(format!("{}.raycast.npy", case.name));
        let shape: Vec<usize> = if nch == 3 {
            vec![side, side, 3]
        } else {
            vec![side, side]
        };
        let fail = |p: &Path, e: std::io::Error| {
            Failure::internal(format!("{}: cannot write: {e}", p.display()))
        };
        write_png(&png, pw, ph, nch, 8, &pair).map_err(|e| fail(&png, e))?;
        written.files.push(png.clone());
        write_npy_f32(&f_npy, &shape, &fourier).map_err(|e| fail(&f_npy, e))?;
        written.files.push(f_npy.clone());
        write_npy_f32(&s_npy, &shape, &spatial).map_err(|e| fail(&s_npy, e))?;
        written.files.push(s_npy.clone());

        let name_of = |p: &Path| {
            p.file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        out.push(CaseReport {
            name: case.name.to_string(),
            scene: group.label.clone(),
            what: case.what.clone(),
            view: case.view,
            extinction: case.extinction,
            optical_depth: case.extinction * depth(fr.camera.dir, dims),
            image_size: [side, side],
            zoom,
            spectra: prepared.len(),
            png: name_of(&png),
            fourier_npy: name_of(&f_npy),
            raycast_npy: name_of(&s_npy),
            relative_l2,
            max_relative,
            fourier_estimate: fr.estimate,
            window,
            fourier_seconds,
            raycast_seconds,
        });
    }
    // Free the scene before the next one.
    group.emission.volumes.clear();
    Ok(())
}

/// One channel's ray-cast image, rows split over two threads.
fn raycast(
    volume: &[f32],
    dims: [usize; 3],
    background: f32,
    extinction: f64,
    camera: &Camera,
    image: &mut [f32],
) -> Result<(), Failure> {
    let rc = RayCast {
        background,
        opacity: Opacity::Homogeneous { extinction },
        integration: Integration::Continuous {
            tolerance: RAY_TOLERANCE,
        },
        interpolation: Interpolation::BandLimited,
        normalise: false,
        ..RayCast::new(volume, dims)
    };
    let mut scratch = buffer(rc.scratch_len(), 0.0f64, "ray-caster scratch")?;
    let prepared = rc
        .prepare(&mut scratch)
        .map_err(|e| Failure::core("ray caster", e))?;
    let (w, h) = (camera.size.width, camera.size.height);
    let half = h / 2;
    let (top, bottom) = image[..w * h].split_at_mut(half * w);
    let (a, b) = std::thread::scope(|s| {
        let upper = s.spawn(|| prepared.render_rows(camera, 0..half, top, None));
        let lower = prepared.render_rows(camera, half..h, bottom, None);
        (upper.join(), lower)
    });
    let a = a.map_err(|_| Failure::internal("ray caster: a thread panicked"))?;
    a.and(b).map_err(|e| Failure::core("ray caster", e))?;
    Ok(())
}

/// Relative L2 and max differences of `a` against `b`.
fn difference(a: &[f32], b: &[f32]) -> (f64, f64) {
    let (mut e, mut r, mut max, mut peak) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (&x, &y) in a.iter().zip(b) {
        let d = x as f64 - y as f64;
        e += d * d;
        r += (y as f64) * (y as f64);
        max = max.max(d.abs());
        peak = peak.max((y as f64).abs());
    }
    let rel = |num: f64, den: f64| if den > 0.0 { num / den } else { num };
    (rel(e.sqrt(), r.sqrt()), rel(max, peak))
}

/// The sRGB encoding of a linear intensity in [0, 1] (IEC 61966-2-1), what a PNG viewer
/// expects: without it, faint emission (a far object under depth cueing) looks black.
pub fn srgb(v: f32) -> f32 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// The two images side by side (`a` left), one linear tone map then sRGB encoding, a
/// mid-grey gap between them, each pixel replicated `zoom` x `zoom` times. Returns the PNG's
/// width, height and samples.
fn side_by_side(
    a: &[f32],
    b: &[f32],
    w: usize,
    h: usize,
    nch: usize,
    window: [f64; 2],
    zoom: usize,
) -> (usize, usize, Vec<f32>) {
    let encode =
        |x: &[f32]| -> Vec<f32> { output::tone_map(x, window).into_iter().map(srgb).collect() };
    let (ma, mb) = (encode(a), encode(b));
    let pw = (2 * w + GAP) * zoom;
    let ph = h * zoom;
    let mut out = vec![0.5f32; pw * ph * nch];
    for r in 0..ph {
        let row = &mut out[r * pw * nch..(r + 1) * pw * nch];
        let src = r / zoom;
        for c in 0..w * zoom {
            let from = (src * w + c / zoom) * nch;
            row[c * nch..(c + 1) * nch].copy_from_slice(&ma[from..from + nch]);
            let to = ((w + GAP) * zoom + c) * nch;
            row[to..to + nch].copy_from_slice(&mb[from..from + nch]);
        }
    }
    (pw, ph, out)
}

fn index_text(cmd: &DemoCmd, cases: &[CaseReport]) -> String {
    let mut s = String::new();
    s.push_str("# fvr demo\n\n");
    s.push_str(&format!(
        "Written by `fvr demo` (fvr {}). The scenes of Deng and Tang, \"Color composition in \
         frequency domain volume rendering\": a red sphere behind a blue plane seen from both \
         sides, and a molecule with and without depth cueing.\n\n",
        env!("CARGO_PKG_VERSION")
    ));
    s.push_str(
        "Each PNG shows the **Fourier volume render (left)** beside the **spatial ray \
         caster's image (right)** of the same view, with one tone map for both images and all \
         three channels: linear from the window in the table (LOW is black, HIGH full \
         intensity), then sRGB-encoded for display (so faint emission stays visible), each \
         pixel magnified by the zoom factor, a grey gap between the two. The `.npy` files \
         hold the float32 images, shape (H, W, 3), RGB, linear and unscaled.\n\n",
    );
    s.push_str(
        "Both compute I(b) = ∫ q(b + tV) exp(-R t) dt (DESIGN.md §2): q the emission of one \
         colour channel, t the depth from the volume centre, R the extinction per voxel, one \
         pixel per voxel.\n\n",
    );
    s.push_str(&format!(
        "- Fourier: fvr-core, the exponential cue by the complex-shifted slice, planned for \
         the scene's R at tolerance {:.0e} (estimated errors below).\n- Ray caster: {}. \
         (The reference tests use 1e-6 per piece; {:.0e} keeps the demo fast and its own \
         error far below the differences shown.)\n\n",
        cmd.tolerance,
        raycaster_text(),
        RAY_TOLERANCE
    ));
    s.push_str(
        "| image | scene | view | R per voxel | optical depth | Fourier vs ray caster, \
         relative L2 | max difference / peak | Fourier estimate | window | Fourier | ray \
         caster |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for c in cases {
        s.push_str(&format!(
            "| [{png}]({png}) | {} | {},{},{} | {} | {} | {:.2e} | {:.2e} | {:.1e} | {} .. {} \
             | {} | {} |\n",
            c.scene,
            num(c.view[0]),
            num(c.view[1]),
            num(c.view[2]),
            num(c.extinction),
            num(c.optical_depth),
            c.relative_l2,
            c.max_relative,
            c.fourier_estimate,
            num(c.window[0]),
            num(c.window[1]),
            seconds(c.fourier_seconds),
            seconds(c.raycast_seconds),
            png = c.png,
        ));
    }
    s.push_str("\n## Files\n\n");
    for c in cases {
        s.push_str(&format!(
            "- [{png}]({png}): {} ({}x{} pixels each, shown x{}, Fourier left, ray caster \
             right).\n  \
             [{f}]({f}) is the Fourier image, [{r}]({r}) the ray caster's ({} spectr{} \
             prepared).\n",
            c.what,
            c.image_size[0],
            c.image_size[1],
            c.zoom,
            c.spectra,
            if c.spectra == 1 { "um" } else { "a" },
            png = c.png,
            f = c.fourier_npy,
            r = c.raycast_npy,
        ));
    }
    s.push_str(
        "\nNotes: the sphere-plane scene has edges about one voxel wide, so it is nearly \
         full-band; along the axes the two renderers agree closely, which is what these \
         views test. Where both objects overlap, the view with R > 0 shows the front object's \
         colour: exp(-R t) weights near points (t < 0) up and far ones down.\n",
    );
    s
}
