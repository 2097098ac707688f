//! The real CT head (../shared/data/ct_head.nrrd: int16, 256x256x108, spacing
//! 0.957 x 0.957 x 1.5) through the `fvr` binary.
//!
//! Its air is not the -1024 of the scanner's padding: the border median is -998 and the air
//! is noisy (only 5% of the voxels are -1024), and the head reaches the volume's faces (the
//! neck at the bottom, the head holder). So "no ringing" is checked two ways:
//! - on the file as it is, axis views with pixels on voxel centres must equal the plain sums
//!   of the voxels along each ray (DESIGN section 2), air and all;
//! - on a copy whose air (below -500 HU) is set to exactly -1024, an oblique view in physical
//!   proportions must be flat outside the head's projected footprint: -1024 times the chord.

mod common;

use common::*;
use fvr_cli::io::{load, LoadOptions, Volume};
use std::path::Path;

fn ct() -> Volume {
    load(&shared("ct_head.nrrd"), &LoadOptions::default()).unwrap()
}

/// Renders with `args` to `out` and returns the JSON report and the image.
fn render(input: &Path, out: &Path, args: &[&str]) -> (serde_json::Value, usize, usize, Vec<f32>) {
    let mut a = vec![
        "render".to_string(),
        input.display().to_string(),
        "--json".into(),
        format!("--out={}", out.display()),
    ];
    a.extend(args.iter().map(|s| s.to_string()));
    let j = fvr(&a).json();
    let (w, h, img) = read_image(out);
    (j, w, h, img)
}

/// The image of an axis-aligned view as plain voxel sums: for each pixel, the voxel indices its
/// centre lands on (None outside the volume) and the sum along the view axis.
fn voxel_sums(
    v: &Volume,
    right: [f64; 3],
    up: [f64; 3],
    dir: [f64; 3],
    w: usize,
    h: usize,
) -> Vec<Option<f64>> {
    let [nx, ny, nz] = v.dims;
    let n = [nx, ny, nz];
    let along = (0..3).find(|&d| dir[d].abs() > 0.5).unwrap();
    let mut out = Vec::with_capacity(w * h);
    for r in 0..h {
        for c in 0..w {
            let (pu, pv) = (
                c as f64 - (w as f64 - 1.0) / 2.0,
                (h as f64 - 1.0) / 2.0 - r as f64,
            );
            let mut idx = [0usize; 3];
            let mut inside = true;
            for d in 0..3 {
                if d == along {
                    continue;
                }
                let world = pu * right[d] + pv * up[d];
                let i = world + (n[d] as f64 - 1.0) / 2.0;
                assert!(
                    (i - i.round()).abs() < 1e-9,
                    "pixel centres must land on voxel centres"
                );
                if i < -0.5 || i > n[d] as f64 - 0.5 {
                    inside = false;
                }
                idx[d] = i.round().max(0.0) as usize;
            }
            if !inside {
                out.push(None);
                continue;
            }
            let mut s = 0.0;
            for k in 0..n[along] {
                idx[along] = k;
                s += v.data[idx[0] + nx * (idx[1] + ny * idx[2])] as f64;
            }
            out.push(Some(s));
        }
    }
    out
}

#[test]
fn axis_views_are_the_sums_of_the_voxels() {
    let v = ct();
    let dir = scratch("ct-axes");
    let out = dir.join("a.npy");
    for (view, tol) in [("0,0,1", "1e-4"), ("1,0,0", "1e-4"), ("0,-1,0", "1e-3")] {
        let (j, w, h, img) = render(
            &shared("ct_head.nrrd"),
            &out,
            &[
                &format!("--view={view}"),
                "--spacing=ignore",
                &format!("--tolerance={tol}"),
            ],
        );
        let sums = voxel_sums(
            &v,
            vec3(&j["view"]["right"]),
            vec3(&j["view"]["up"]),
            vec3(&j["view"]["direction"]),
            w,
            h,
        );
        let (mut got, mut want) = (Vec::new(), Vec::new());
        let (mut max_err, mut peak, mut outside) = (0.0f64, 0.0f64, 0.0f64);
        for (&g, s) in img.iter().zip(&sums) {
            match s {
                Some(s) => {
                    got.push(g);
                    want.push(*s as f32);
                    max_err = max_err.max((g as f64 - s).abs());
                    peak = peak.max(s.abs());
                }
                None => outside = outside.max((g as f64).abs()),
            }
        }
        let l2 = rel_l2(&got, &want);
        let t: f64 = tol.parse().unwrap();
        println!(
            "view {view} at {tol}: {w}x{h}, relative L2 {l2:.2e}, max error {:.2e} of the peak, \
             outside the box {:.2e}; times {}",
            max_err / peak,
            outside / peak,
            j["times"]
        );
        assert!(l2 <= t, "view {view}: relative L2 {l2:e} above {tol}");
        assert!(
            max_err <= t * peak,
            "view {view}: max error {max_err} (peak {peak})"
        );
        assert!(
            outside <= t * peak,
            "view {view}: {outside} outside the box"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Writes the CT with its air (below -500 HU) set to exactly -1024, as raw NRRD with the
/// file's spacing.
fn clean_air_copy(v: &Volume, path: &Path) -> Vec<i16> {
    let clean: Vec<i16> = v
        .data
        .iter()
        .map(|&x| if x < -500.0 { -1024 } else { x as i16 })
        .collect();
    let bytes: Vec<u8> = clean.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(path, nrrd("short", v.dims, v.spacing, "raw", &bytes)).unwrap();
    clean
}

/// Per pixel, the chessboard distance (in pixels) to the projection of the nearest voxel that
/// is not air, for a camera `right`, `up` over rendered dims `rdims` whose voxel (x, y, z) of the
/// stored volume sits at world `(x - cx, y - cy, (z - cz) * zscale)`.
fn distance_to_footprint(
    clean: &[i16],
    dims: [usize; 3],
    zscale: f64,
    right: [f64; 3],
    up: [f64; 3],
    w: usize,
    h: usize,
) -> Vec<u32> {
    let [nx, ny, nz] = dims;
    let mut dist = vec![u32::MAX; w * h];
    let mut queue = std::collections::VecDeque::new();
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                if clean[x + nx * (y + ny * z)] == -1024 {
                    continue;
                }
                let p = [
                    x as f64 - (nx as f64 - 1.0) / 2.0,
                    y as f64 - (ny as f64 - 1.0) / 2.0,
                    (z as f64 - (nz as f64 - 1.0) / 2.0) * zscale,
                ];
                let u: f64 = (0..3).map(|d| p[d] * right[d]).sum();
                let v: f64 = (0..3).map(|d| p[d] * up[d]).sum();
                let c = (u + (w as f64 - 1.0) / 2.0).round();
                let r = ((h as f64 - 1.0) / 2.0 - v).round();
                if c >= 0.0 && r >= 0.0 && (c as usize) < w && (r as usize) < h {
                    let i = r as usize * w + c as usize;
                    if dist[i] != 0 {
                        dist[i] = 0;
                        queue.push_back(i);
                    }
                }
            }
        }
    }
    while let Some(i) = queue.pop_front() {
        let (r, c) = ((i / w) as i64, (i % w) as i64);
        for dr in -1..=1 {
            for dc in -1..=1 {
                let (rr, cc) = (r + dr, c + dc);
                if rr < 0 || cc < 0 || rr >= h as i64 || cc >= w as i64 {
                    continue;
                }
                let j = rr as usize * w + cc as usize;
                if dist[j] == u32::MAX {
                    dist[j] = dist[i] + 1;
                    queue.push_back(j);
                }
            }
        }
    }
    dist
}

/// The air outside the footprint (farther than `margin` pixels, chord at least `min_chord`
/// voxels) against -1024 times the chord: (worst relative error, worst error over the image's
/// peak, RMS relative error, pixels checked).
fn air_error(
    img: &[f32],
    dist: &[u32],
    rdims: [usize; 3],
    cam: &fvr_core::Camera,
    margin: u32,
    min_chord: f64,
) -> (f64, f64, f64, usize) {
    let (w, h) = (cam.size.width, cam.size.height);
    let peak = img.iter().fold(0.0f64, |m, &v| m.max((v as f64).abs()));
    let (mut worst, mut worst_abs, mut sq, mut count) = (0.0f64, 0.0f64, 0.0f64, 0);
    for r in 0..h {
        for c in 0..w {
            if dist[r * w + c] <= margin {
                continue;
            }
            let Some((t0, t1)) = fvr_core::camera::box_chord(cam.pixel(r, c), cam.dir, rdims)
            else {
                continue;
            };
            if t1 - t0 < min_chord {
                continue;
            }
            let want = -1024.0 * (t1 - t0);
            let e = ((img[r * w + c] as f64 - want) / want).abs();
            worst = worst.max(e);
            worst_abs = worst_abs.max((img[r * w + c] as f64 - want).abs() / peak);
            sq += e * e;
            count += 1;
        }
    }
    (worst, worst_abs, (sq / count as f64).sqrt(), count)
}

/// The camera a render used, from its report.
fn camera_of(j: &serde_json::Value, w: usize, h: usize, dims: [usize; 3]) -> fvr_core::Camera {
    let view = fvr_core::View {
        direction: vec3(&j["view"]["direction"]),
        up: vec3(&j["view"]["up_hint"]),
    };
    let size = fvr_core::ImageSize {
        width: w,
        height: h,
    };
    fvr_core::Camera::new(&view, size, dims).unwrap()
}

#[test]
fn air_outside_the_head_is_flat() {
    let v = ct();
    let dir = scratch("ct-air");
    let input = dir.join("clean.nrrd");
    let clean = clean_air_copy(&v, &input);
    let out = dir.join("o.npy");
    let rdims = [256, 256, 170];
    let zscale = 1.5 / 0.9570312;
    // (worst relative error, worst error over the image's peak, RMS relative error) of the
    // air at least `margin` pixels from the head, on rays with a chord of at least `min_chord`.
    let air = |args: &[&str], margin: u32, min_chord: f64| {
        let (j, w, h, img) = render(&input, &out, args);
        assert_eq!(j["input"]["rendered_dims"], serde_json::json!(rdims));
        let cam = camera_of(&j, w, h, rdims);
        let dist = distance_to_footprint(&clean, v.dims, zscale, cam.right, cam.up, w, h);
        let (worst, of_peak, rms, count) = air_error(&img, &dist, rdims, &cam, margin, min_chord);
        println!(
            "{args:?}: {count} air pixels (chord >= {min_chord}), relative error worst \
             {worst:.2e} rms {rms:.2e}, worst {of_peak:.2e} of the peak; background {}; times {}",
            j["plan"]["background"], j["times"]
        );
        assert!(count > 5000, "{count} pixels checked");
        (worst, of_peak, rms, img)
    };

    // A side view in physical proportions puts the pixels on voxel centres (170 rendered
    // slices, an even number, like the 256-pixel image), where the model is the sum of the
    // voxels: the air is -1024 times the chord to 1e-4 up to 5 pixels from the head (the
    // Lanczos taps along z reach 3 stored slices, 4.7 pixels).
    let (worst, _, _, _) = air(&["--view=1,0,0", "--tolerance=1e-5"], 5, 1.0);
    assert!(worst <= 1e-4, "side view: the air is not flat ({worst:e})");

    // An oblique view: the band-limited model (DESIGN section 2) has slowly decaying tails
    // around the head's sharp edges, visible as faint stripes in the air, about 1e-3 of the
    // image's peak. They are the model's, not the renderer's: the renderer at tolerance 1e-3
    // and at 1e-5 differs by far less.
    let oblique = ["--view=1,0.6,0.3", "--up=0,0,1"];
    let fine_args = [&oblique[..], &["--tolerance=1e-5"]].concat();
    let (_, of_peak, rms, fine) = air(&fine_args, 5, 1.0);
    assert!(
        of_peak <= 2e-3 && rms <= 3e-3,
        "oblique view: {of_peak:e} {rms:e}"
    );
    let (_, _, _, coarse) = air(&oblique, 5, 1.0);
    let peak = fine.iter().fold(0.0f32, |m, &x| m.max(x.abs())) as f64;
    let moved = fine
        .iter()
        .zip(&coarse)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs() as f64));
    println!("tolerance 1e-3 vs 1e-5: {:.2e} of the peak", moved / peak);
    assert!(moved <= 0.1 * of_peak * peak, "{moved} of {peak}");

    // The check can fail: without the background split the box's edges ring.
    let (_, _, rms0, _) = air(&[&oblique[..], &["--background=0"]].concat(), 5, 1.0);
    assert!(rms0 > 5.0 * rms, "{rms0:e} vs {rms:e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn png_with_a_window_in_physical_proportions() {
    let dir = scratch("ct-png");
    let png_path = dir.join("head.png");
    let npy_path = dir.join("head.npy");
    let window = [-200000.0, 20000.0];
    let win = format!("--window={},{}", window[0], window[1]);
    let r = fvr([
        "render",
        shared("ct_head.nrrd").to_str().unwrap(),
        "--view=0,1,0",
        &win,
        &format!("--out={}", png_path.display()),
    ]);
    r.ok();
    println!("{}", r.stderr);
    assert!(r.stderr.contains("up is 0,0,1"));
    // Only the report: the progress bars (prepare takes over half a second here) stay hidden
    // when stderr is not a terminal.
    for l in r.stderr.lines() {
        let key = l.split_whitespace().next().unwrap_or("");
        let known = [
            "input",
            "spacing",
            "view",
            "plan",
            "estimated",
            "image",
            "memory",
        ];
        let more = ["time", "note", "wrote", "cue", "widths", "colour", "engine"];
        assert!(
            known.contains(&key) || more.contains(&key),
            "unexpected line {l:?}"
        );
    }
    let (j, w, h, img) = render(&shared("ct_head.nrrd"), &npy_path, &["--view=0,1,0"]);
    assert_eq!(j["view"]["up"], serde_json::json!([0.0, 0.0, 1.0]));
    let (pw, ph, bits, px) = read_png(&png_path);
    assert_eq!((pw, ph, bits), (w, h, 8));
    assert_eq!((w, h), (256, 256));
    for (&v, &p) in img.iter().zip(&px) {
        // The writer's arithmetic: the tone map rounded to f32, then quantised in f32.
        let t = (((v as f64 - window[0]) / (window[1] - window[0])) as f32).clamp(0.0, 1.0);
        assert_eq!(p, (t * 255.0 + 0.5) as u16);
    }
    // In physical proportions the 108 slices of 1.5 mm span 170 pixels of 0.957 mm: rows
    // 43..213 hold the head, and the rows above and below are outside the volume (zero).
    let row_peak = |r: usize| {
        img[r * w..(r + 1) * w]
            .iter()
            .fold(0.0f32, |m, &v| m.max(v.abs()))
    };
    assert!(
        row_peak(42) < 1.0 && row_peak(213) < 1.0,
        "{} {}",
        row_peak(42),
        row_peak(213)
    );
    assert!(row_peak(43) > 1e5 && row_peak(212) > 1e5);
    // The air beside the head: about -998 HU over 256 voxels.
    let air = img[128 * w + 2] as f64;
    assert!((air / (-998.0 * 256.0) - 1.0).abs() < 0.01, "{air}");
    // 16-bit.
    fvr([
        "render",
        shared("ct_head.nrrd").to_str().unwrap(),
        "--view=0,1,0",
        &win,
        "--bits=16",
        "-q",
        &format!("--out={}", png_path.display()),
    ])
    .ok();
    let (_, _, bits, px16) = read_png(&png_path);
    assert_eq!(bits, 16);
    for (&p8, &p16) in px.iter().zip(&px16) {
        assert!((p16 as f64 / 257.0 - p8 as f64).abs() <= 0.51);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
