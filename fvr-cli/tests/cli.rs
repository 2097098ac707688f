//! The `fvr` binary end to end, on small files the tests write themselves.

mod common;

use common::*;
use fvr_core::phantom::{closed_form_image, demo_blobs};
use fvr_core::{Camera, ImageSize, View};
use std::path::Path;

/// A 20x14x9 int16 volume with a non-zero border (like CT air) and some structure.
fn test_volume() -> ([usize; 3], Vec<i16>) {
    let dims = [20, 14, 9];
    let mut v = Vec::new();
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let (fx, fy, fz) = (x as f64 - 9.5, y as f64 - 6.5, z as f64 - 4.0);
                let r2 = fx * fx / 30.0 + fy * fy / 12.0 + fz * fz / 6.0;
                let noise = ((x * 7 + y * 13 + z * 29) % 11) as f64;
                v.push((-1000.0 + 1200.0 * (-r2).exp() + noise) as i16);
            }
        }
    }
    (dims, v)
}

/// The default image side: the smallest even number covering the projected box.
fn default_side(view: [f64; 3], dims: [usize; 3]) -> usize {
    let b = fvr_core::camera::basis(&View::along(view)).unwrap();
    let [eu, ev] = fvr_core::camera::projected_extent(b.right, b.up, dims);
    let side = eu.max(ev).next_multiple_of(2);
    // Covering: every box corner projects inside the image.
    for corner in 0..8 {
        let p: Vec<f64> = (0..3)
            .map(|d| (if corner >> d & 1 == 1 { 0.5 } else { -0.5 }) * dims[d] as f64)
            .collect();
        for axis in [b.right, b.up] {
            let t: f64 = (0..3).map(|d| p[d] * axis[d]).sum();
            assert!(t.abs() <= side as f64 / 2.0 + 1e-9);
        }
    }
    side
}

fn le16(v: &[i16]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

#[test]
fn every_format_renders_the_same_image() {
    let dir = scratch("formats");
    let (dims, vol) = test_volume();
    let [nx, ny, nz] = dims;
    let shape = [nz, ny, nx];
    let i16le = le16(&vol);
    let f32le: Vec<u8> = vol.iter().flat_map(|&x| (x as f32).to_le_bytes()).collect();
    let f64be: Vec<u8> = vol.iter().flat_map(|&x| (x as f64).to_be_bytes()).collect();
    let i16be: Vec<u8> = vol.iter().flat_map(|x| x.to_be_bytes()).collect();
    let files: Vec<(&str, Vec<u8>, Vec<&str>)> = vec![
        ("v_i2.npy", npy("<i2", &shape, &i16le), vec![]),
        ("v_f4.npy", npy("<f4", &shape, &f32le), vec![]),
        ("v_f8.npy", npy(">f8", &shape, &f64be), vec![]),
        (
            "v.nrrd",
            nrrd("short", dims, [1.0; 3], "raw", &i16le),
            vec![],
        ),
        (
            "vz.nrrd",
            nrrd("short", dims, [1.0; 3], "gzip", &i16le),
            vec![],
        ),
        ("v.nii", nifti(dims, 4, 16, [1.0; 3], &i16le), vec![]),
        (
            "v.nii.gz",
            gz(&nifti(dims, 4, 16, [1.0; 3], &i16le)),
            vec![],
        ),
        ("v.mrc", mrc(dims, 1, &i16le), vec![]),
        (
            "v_le.raw",
            i16le.clone(),
            vec!["--dims", "20,14,9", "--type", "int16"],
        ),
        (
            "v_be.img",
            [vec![0xee; 7], i16be].concat(),
            vec![
                "--dims", "20,14,9", "--type", "i16", "--endian", "big", "--offset", "7",
            ],
        ),
    ];
    let mut reference: Option<Vec<f32>> = None;
    for (name, bytes, extra) in &files {
        let input = dir.join(name);
        std::fs::write(&input, bytes).unwrap();
        let out = dir.join(format!("{name}.npy"));
        let mut args = vec!["render".to_string(), input.display().to_string()];
        args.extend(extra.iter().map(|s| s.to_string()));
        args.extend(
            ["--view", "1,0.4,0.25", "--json", "--out"]
                .iter()
                .map(|s| s.to_string()),
        );
        args.push(out.display().to_string());
        let report = fvr(&args).json();
        assert_eq!(
            report["input"]["dims"],
            serde_json::json!([20, 14, 9]),
            "{name}"
        );
        let (w, h, img) = read_image(&out);
        let side = default_side([1.0, 0.4, 0.25], dims);
        assert_eq!((w, h), (side, side), "{name}: the default size");
        match &reference {
            None => reference = Some(img),
            Some(r) => {
                let e = rel_l2(&img, r);
                assert!(e <= 1e-6, "{name}: differs from v_i2.npy by {e:e}");
            }
        }
    }
    // The air really was split off: the image is far from zero inside the box.
    let r = reference.unwrap();
    assert!(r.iter().any(|&v| v < -5000.0));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unsigned_and_float_npy_types_agree() {
    let dir = scratch("npy-types");
    let dims = [9usize, 8, 7];
    let vals: Vec<u8> = (0..dims.iter().product::<usize>())
        .map(|i| ((i * 37) % 251) as u8)
        .collect();
    let shape = [7, 8, 9];
    let as_u16: Vec<u8> = vals
        .iter()
        .flat_map(|&v| (v as u16).to_le_bytes())
        .collect();
    let as_f32: Vec<u8> = vals
        .iter()
        .flat_map(|&v| (v as f32).to_le_bytes())
        .collect();
    let mut images = Vec::new();
    for (name, bytes) in [
        ("u1.npy", npy("|u1", &shape, &vals)),
        ("u2.npy", npy("<u2", &shape, &as_u16)),
        ("f4.npy", npy("<f4", &shape, &as_f32)),
    ] {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        let out = dir.join(format!("{name}.out.npy"));
        fvr([
            "render",
            p.to_str().unwrap(),
            "--view",
            "0.2,0.3,1",
            "-q",
            "--out",
            out.to_str().unwrap(),
        ])
        .ok();
        images.push(read_image(&out).2);
    }
    assert_eq!(images[0], images[1]);
    assert_eq!(images[0], images[2]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The rendered .npy of the phantom against the closed-form image of its continuous blobs.
fn phantom_error(n: usize, view: [f64; 3], extra: &[&str]) -> (f64, f64) {
    let dir = scratch(&format!("phantom-{n}-{}", extra.join("")));
    let out = dir.join("p.npy");
    let mut args = vec![
        "render".to_string(),
        format!("--phantom=blobs:{n}"),
        format!("--view={}", arg_vec(view)),
        "-q".into(),
        format!("--out={}", out.display()),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    fvr(&args).ok();
    let (w, h, img) = read_image(&out);
    let dims = [n; 3];
    // Not along y, so the up hint is the default (0,1,0).
    let size = ImageSize {
        width: w,
        height: h,
    };
    let camera = Camera::new(&View::along(view), size, dims).unwrap();
    let mut exact = vec![0.0f32; w * h];
    closed_form_image(&demo_blobs(dims), &camera, 0.0, &mut exact).unwrap();
    let peak = exact.iter().fold(0.0f32, |m, &v| m.max(v.abs())) as f64;
    let max_err = img
        .iter()
        .zip(&exact)
        .map(|(&a, &b)| (a as f64 - b as f64).abs())
        .fold(0.0, f64::max);
    std::fs::remove_dir_all(&dir).unwrap();
    (rel_l2(&img, &exact), max_err / peak)
}

#[test]
fn phantom_matches_its_closed_form_image() {
    let view = [0.3, 1.0, 0.55];
    let (l2, max) = phantom_error(48, view, &["--tolerance=1e-5"]);
    println!("tolerance 1e-5: relative L2 {l2:.2e}, max {max:.2e} of the peak");
    assert!(l2 <= 1e-5, "relative L2 {l2:e} above the tolerance asked");
    assert!(max <= 1e-4, "max error {max:e} of the peak");
    let (l2, _) = phantom_error(48, view, &["--tolerance=1e-3"]);
    assert!(l2 <= 1e-3, "{l2:e}");
    // The check can fail: the classic trilinear baseline misses by far.
    let (l2, _) = phantom_error(48, view, &["--kernel=trilinear", "--best-effort"]);
    println!("trilinear: relative L2 {l2:.2e}");
    assert!(l2 > 1e-2, "{l2:e}");
}

#[test]
fn render_reports_plan_memory_and_times() {
    let dir = scratch("report");
    let out = dir.join("b.png");
    let r = fvr([
        "render",
        "--phantom=blobs:32",
        "--view=1,1,1",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    let j = r.json();
    assert!(r.stderr.is_empty(), "stderr: {}", r.stderr);
    let plan = &j["plan"];
    assert!(["es", "pswf"].contains(&plan["kernel"].as_str().unwrap()));
    let w = plan["width"].as_u64().unwrap();
    assert!((2..=16).contains(&w));
    assert!(plan["beta"].as_f64().unwrap() > 0.0);
    assert_eq!(plan["grid"], serde_json::json!([64, 64, 64]));
    assert!(plan["estimated_error"].as_f64().unwrap() <= 1e-3);
    assert_eq!(j["view"]["slice_grid"], serde_json::json!([64, 64]));
    let m = &j["memory"];
    // (Mx/2+1) My Mz complex f32.
    assert_eq!(m["spectrum_bytes"], 33 * 64 * 64 * 8);
    let side = default_side([1.0, 1.0, 1.0], [32; 3]);
    assert_eq!(m["image_bytes"], side * side * 4);
    for k in ["load", "plan", "prepare", "slice_image", "write"] {
        assert!(j["times"][k].as_f64().unwrap() >= 0.0, "{k}");
    }
    let (pw, ph, bits, px) = read_png(&out);
    assert_eq!((pw, ph, bits), (side, side, 8));
    // Min-max tone map: both ends are used.
    assert_eq!(px.iter().min(), Some(&0));
    assert_eq!(px.iter().max(), Some(&255));

    // Text report on stderr, nothing on stdout; --quiet silences it.
    let r = fvr([
        "render",
        "--phantom=blobs:32",
        "--view=0,1,0",
        "--size=40x30",
        "--bits=16",
        "--out",
        out.to_str().unwrap(),
    ]);
    r.ok();
    assert!(r.stdout.is_empty());
    for key in [
        "plan",
        "estimated error",
        "memory",
        "time",
        "slice grid",
        "wrote",
    ] {
        assert!(r.stderr.contains(key), "{key} missing from:\n{}", r.stderr);
    }
    assert!(
        r.stderr.contains("the view is along y, so up is 0,0,1"),
        "{}",
        r.stderr
    );
    let (pw, ph, bits, _) = read_png(&out);
    assert_eq!((pw, ph, bits), (40, 30, 16));
    let r = fvr([
        "-q",
        "render",
        "--phantom=blobs:16",
        "--view=0,0,1",
        "--out",
        out.to_str().unwrap(),
    ]);
    r.ok();
    assert!(r.stderr.is_empty() && r.stdout.is_empty());
    assert_eq!(listing(&dir), ["b.png"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn window_maps_image_units_to_grey() {
    let dir = scratch("window");
    let npy = dir.join("i.npy");
    let png = dir.join("i.png");
    let base = ["render", "--phantom=blobs:24", "--view=0,0,1", "-q"];
    fvr(base.iter().copied().chain(["--out", npy.to_str().unwrap()])).ok();
    fvr(base
        .iter()
        .copied()
        .chain(["--window=2,12", "--out", png.to_str().unwrap()]))
    .ok();
    let (_, _, img) = read_image(&npy);
    let (_, _, _, px) = read_png(&png);
    for (&v, &p) in img.iter().zip(&px) {
        let want = (((v as f64 - 2.0) / 10.0).clamp(0.0, 1.0) * 255.0 + 0.5) as u16;
        assert_eq!(p, want, "value {v}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn info_describes_the_volume_and_its_memory() {
    let dir = scratch("info");
    let (dims, vol) = test_volume();
    let p = dir.join("v.nrrd");
    std::fs::write(
        &p,
        nrrd("short", dims, [0.5, 0.5, 1.0], "gzip", &le16(&vol)),
    )
    .unwrap();
    let r = fvr(["info", p.to_str().unwrap()]);
    let text = r.ok();
    for key in [
        "NRRD",
        "int16",
        "20x14x9",
        "0.5 x 0.5 x 1",
        "median",
        "spectrum",
    ] {
        assert!(text.contains(key), "{key} missing from:\n{text}");
    }
    let j = fvr(["info", p.to_str().unwrap(), "--json"]).json();
    assert_eq!(j["input"]["format"], "NRRD");
    assert_eq!(j["input"]["dtype"], "int16");
    assert_eq!(j["input"]["dims"], serde_json::json!([20, 14, 9]));
    assert_eq!(j["input"]["spacing"], serde_json::json!([0.5, 0.5, 1.0]));
    // z is resampled to the finest spacing: 9 voxels of 1 -> 18 of 0.5.
    assert_eq!(j["input"]["rendered_dims"], serde_json::json!([20, 14, 18]));
    let lo = *vol.iter().min().unwrap() as f64;
    let hi = *vol.iter().max().unwrap() as f64;
    assert_eq!(j["input"]["value_range"], serde_json::json!([lo, hi]));
    let median = j["border_median"].as_f64().unwrap();
    assert!((-1000.0..=-985.0).contains(&median), "{median}");
    // The memory is what the core's planner says for the worst view at the largest default
    // size (the box diagonal, rounded up to even).
    let plan = fvr_core::Plan::new([20, 14, 18], &fvr_core::PlanRequest::default()).unwrap();
    let size = ImageSize {
        width: 32,
        height: 32,
    };
    let mem = plan.memory(size);
    let m = &j["render"];
    assert_eq!(m["image_size"], serde_json::json!([32, 32]));
    assert_eq!(m["memory"]["spectrum_bytes"], mem.spectrum_bytes());
    assert_eq!(
        m["memory"]["prepare_scratch_bytes"],
        mem.prepare_scratch_bytes()
    );
    assert_eq!(m["memory"]["workspace_bytes"], mem.workspace_bytes());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn turntable_frames_share_one_tone_map() {
    let dir = scratch("turntable");
    let frames = dir.join("frames");
    let apng = dir.join("turn.png");
    let j = fvr([
        "turntable",
        "--phantom=blobs:24",
        "--frames=5",
        "--elevation=20",
        "--json",
        "--out-dir",
        frames.to_str().unwrap(),
        "--apng",
        apng.to_str().unwrap(),
    ])
    .json();
    assert_eq!(
        listing(&frames),
        (0..5)
            .map(|k| format!("frame_00{k}.png"))
            .collect::<Vec<_>>()
    );
    let window = j["window"].as_array().unwrap();
    let (lo, hi) = (window[0].as_f64().unwrap(), window[1].as_f64().unwrap());
    let views = j["views"].as_array().unwrap();
    assert_eq!(views.len(), 5);
    let up = vec3(&j["up_hint"]);
    assert_eq!(up, [0.0, 1.0, 0.0]);
    let side = j["image_size"][0].as_u64().unwrap();
    // Each frame is the plain render of its view with the shared window.
    for (k, v) in views.iter().enumerate() {
        let single = dir.join(format!("single{k}.png"));
        fvr([
            "render".to_string(),
            "--phantom=blobs:24".into(),
            format!("--view={}", arg_vec(vec3(v))),
            format!("--up={}", arg_vec(up)),
            format!("--size={side}"),
            format!("--window={lo},{hi}"),
            "-q".into(),
            format!("--out={}", single.display()),
        ])
        .ok();
        let a = read_png(&single).3;
        let b = read_png(&frames.join(format!("frame_00{k}.png"))).3;
        assert_eq!(a, b, "frame {k}");
    }
    // The APNG holds the five frames.
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&apng).unwrap()));
    let r = dec.read_info().unwrap();
    let actl = r.info().animation_control.expect("an animated PNG");
    assert_eq!((actl.num_frames, actl.num_plays), (5, 0));

    // A GIF, 16-bit PNG frames refused for it, and frame counts checked.
    let gif_path = dir.join("turn.gif");
    fvr([
        "turntable",
        "--phantom=blobs:16",
        "--frames=3",
        "--axis=0,0,1",
        "-q",
        "--gif",
        gif_path.to_str().unwrap(),
    ])
    .ok();
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opts
        .read_info(std::fs::File::open(&gif_path).unwrap())
        .unwrap();
    let mut n = 0;
    while d.read_next_frame().unwrap().is_some() {
        n += 1;
    }
    assert_eq!(n, 3);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn help_and_planned_options() {
    let r = fvr(["--help"]);
    assert!(r.ok().contains("Examples:") && r.stdout.contains("turntable"));
    let r = fvr(["render", "--help"]);
    for key in [
        "--view",
        "--tolerance",
        "--kernel",
        "--window",
        "--spacing",
        "Examples:",
    ] {
        assert!(r.ok().contains(key), "{key}");
    }
    assert!(fvr(["--version"]).ok().starts_with("fvr "));
    // The depth-cue and colour options are documented.
    for key in [
        "--cue",
        "--extinction",
        "--tf",
        "--light",
        "--scene",
        "--normalise",
    ] {
        assert!(r.stdout.contains(key), "{key}");
    }
    // Contradictory engine options are refused with one line (tests/precision.rs has the
    // fixed-point ones in full).
    for (extra, why) in [
        ("--precision=q15 --backend=simd", "f32 only"),
        ("--threads=0", "at least 1"),
        ("--backend=core --threads=2", "one thread"),
    ] {
        let mut args = vec!["render", "--phantom=blobs", "--view=0,0,1", "--out=x.png"];
        args.extend(extra.split(' '));
        let r = fvr(&args);
        assert_eq!(r.code, 2, "{extra}: {}", r.stderr);
        assert!(r.stderr.contains(why), "{extra}: {}", r.stderr);
        assert!(!Path::new("x.png").exists());
    }
    let r = fvr(["bench"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("no input"), "{}", r.stderr);
    assert!(fvr(["demo", "--help"]).ok().contains("ray caster"));
}

/// One bad invocation: exit 2, one line on stderr, no output file, no temporary left.
fn refused(dir: &Path, args: &[String], out: &Path, expect: &str) {
    let before = listing(dir);
    let r = fvr(args);
    assert_ne!(r.code, 101, "{args:?} panicked: {}", r.stderr);
    assert_eq!(r.code, 2, "{args:?}: {}", r.stderr);
    let lines: Vec<&str> = r.stderr.lines().collect();
    println!("{}", r.stderr.trim_end());
    assert_eq!(lines.len(), 1, "{args:?}: {}", r.stderr);
    assert!(lines[0].starts_with("fvr: "), "{}", lines[0]);
    assert!(
        lines[0].contains(expect),
        "{args:?}: {:?} does not mention {expect:?}",
        lines[0]
    );
    assert!(r.stdout.is_empty(), "{args:?}: stdout {}", r.stdout);
    assert!(!out.exists(), "{args:?} left {}", out.display());
    assert_eq!(listing(dir), before, "{args:?} left a file behind");
}

#[test]
fn bad_input_exits_2_with_one_line_and_no_output() {
    let dir = scratch("bad");
    let (dims, vol) = test_volume();
    let [nx, ny, nz] = dims;
    let good = dir.join("good.nrrd");
    std::fs::write(&good, nrrd("short", dims, [1.0; 3], "raw", &le16(&vol))).unwrap();
    let truncated = dir.join("short.nrrd");
    let full = nrrd("short", dims, [1.0; 3], "raw", &le16(&vol));
    std::fs::write(&truncated, &full[..full.len() - 100]).unwrap();
    let complex = dir.join("complex.npy");
    std::fs::write(
        &complex,
        npy("<c8", &[nz, ny, nx], &vec![0; nx * ny * nz * 8]),
    )
    .unwrap();
    let mut with_nan: Vec<f32> = vol.iter().map(|&v| v as f32).collect();
    with_nan[77] = f32::NAN;
    let nan = dir.join("nan.npy");
    let bytes: Vec<u8> = with_nan.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&nan, npy("<f4", &[nz, ny, nx], &bytes)).unwrap();
    with_nan[77] = f32::INFINITY;
    let inf = dir.join("inf.npy");
    let bytes: Vec<u8> = with_nan.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&inf, npy("<f4", &[nz, ny, nx], &bytes)).unwrap();
    let garbage = dir.join("garbage.nii");
    std::fs::write(&garbage, b"not a nifti file at all").unwrap();
    let folder = dir.join("folder.npy");
    std::fs::create_dir(&folder).unwrap();

    let out = dir.join("out.png");
    let o = format!("--out={}", out.display());
    let g = good.display().to_string();
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<String>>();
    let cases: Vec<(Vec<String>, &str)> = vec![
        // Files.
        (
            s(&["render", "missing.nrrd", "--view=0,0,1", &o]),
            "cannot read",
        ),
        (
            s(&["render", folder.to_str().unwrap(), "--view=0,0,1", &o]),
            "cannot read",
        ),
        (
            s(&["render", truncated.to_str().unwrap(), "--view=0,0,1", &o]),
            "but the data has",
        ),
        (
            s(&["render", complex.to_str().unwrap(), "--view=0,0,1", &o]),
            "c8",
        ),
        (
            s(&["render", nan.to_str().unwrap(), "--view=0,0,1", &o]),
            "NaN",
        ),
        (
            s(&["render", inf.to_str().unwrap(), "--view=0,0,1", &o]),
            "infinite",
        ),
        (
            s(&["render", garbage.to_str().unwrap(), "--view=0,0,1", &o]),
            "garbage.nii",
        ),
        (
            s(&["render", "vol.tif", "--view=0,0,1", &o]),
            "unknown extension",
        ),
        (
            s(&[
                "render",
                &g,
                "--dims=20,14,10",
                "--type=int16",
                "--view=0,0,1",
                &o,
            ]),
            "the layout says",
        ),
        (
            s(&[
                "render",
                &g,
                "--dims=20,14,9",
                "--type=cplx",
                "--view=0,0,1",
                &o,
            ]),
            "sample type",
        ),
        // Views.
        (
            s(&["render", &g, "--view=0,0,0", &o]),
            "--view 0,0,0: the view direction is zero",
        ),
        (
            s(&["render", &g, "--view=0,0,1", "--up=0,0,-3", &o]),
            "parallel to the view",
        ),
        (
            s(&["render", &g, "--view=0,0,1", "--up=0,0,0", &o]),
            "the up vector is zero",
        ),
        (s(&["render", &g, "--view=1,2", &o]), "three numbers"),
        (s(&["render", &g, "--view=1,nan,2", &o]), "finite"),
        // Sizes, tolerances, kernels.
        (
            s(&["render", &g, "--view=0,0,1", "--size=0x10", &o]),
            "--size 0x10",
        ),
        (
            s(&["render", &g, "--view=0,0,1", "--size=10x0", &o]),
            "at least 1",
        ),
        (
            s(&["render", &g, "--view=0,0,1", "--size=9000", &o]),
            "not supported",
        ),
        (
            s(&["render", &g, "--view=0,0,1", "--size=big", &o]),
            "--size",
        ),
        (
            s(&["render", &g, "--view=0,0,1", "--tolerance=0", &o]),
            "--tolerance 0",
        ),
        (
            s(&["render", &g, "--view=0,0,1", "--tolerance=-1e-3", &o]),
            "--tolerance",
        ),
        (
            s(&["render", &g, "--view=0,0,1", "--tolerance=1e-12", &o]),
            "--best-effort",
        ),
        (
            s(&["render", &g, "--view=0,0,1", "--sigma=1", &o]),
            "--sigma 1",
        ),
        (
            s(&["render", &g, "--view=0,0,1", "--kernel=cubic", &o]),
            "cubic",
        ),
        (
            s(&["render", &g, "--view=0,0,1", "--background=air", &o]),
            "--background",
        ),
        // Outputs.
        (s(&["render", &g, "--view=0,0,1", "--out=x.tif"]), ".npy"),
        (
            s(&[
                "render",
                &g,
                "--view=0,0,1",
                &format!("--out={}/no/x.png", dir.display()),
            ]),
            "does not exist",
        ),
        (
            s(&["render", &g, "--view=0,0,1", "--bits=12", &o]),
            "8 or 16",
        ),
        (
            s(&["render", &g, "--view=0,0,1", "--window=5,5", &o]),
            "LOW must be below HIGH",
        ),
        (
            s(&[
                "render",
                &g,
                "--view=0,0,1",
                "--window=1,5",
                &format!("--out={}/o.npy", dir.display()),
            ]),
            "--window applies to .png",
        ),
        // Usage.
        (s(&["render", &g, &o]), "--view"),
        (s(&["render", "--view=0,0,1", &o]), "INPUT"),
        (
            s(&["render", &g, "--phantom=blobs", "--view=0,0,1", &o]),
            "cannot be used with",
        ),
        (
            s(&["render", "--phantom=cubes", "--view=0,0,1", &o]),
            "phantom",
        ),
        (
            s(&["render", &g, "--view=0,0,1", "--frobnicate", &o]),
            "--frobnicate",
        ),
        (
            s(&["render", &g, "--type=int16", "--view=0,0,1", &o]),
            "--dims",
        ),
        (s(&["frobnicate"]), "frobnicate"),
        (s(&[]), "subcommand"),
        (s(&["info", "missing.mrc"]), "cannot read"),
        (
            s(&["render", &g, "--view=0,0,1", "--pdb-resolution=0", &o]),
            "--pdb-resolution",
        ),
        // Turntable.
        (
            s(&[
                "turntable",
                &g,
                "--frames=0",
                &format!("--out-dir={}/f", dir.display()),
            ]),
            "--frames 0",
        ),
        (
            s(&[
                "turntable",
                &g,
                "--frames=3",
                "--elevation=90",
                &format!("--gif={}/t.gif", dir.display()),
            ]),
            "--elevation",
        ),
        (
            s(&[
                "turntable",
                &g,
                "--frames=3",
                "--axis=0,0,0",
                &format!("--apng={}/t.png", dir.display()),
            ]),
            "--axis",
        ),
        (s(&["turntable", &g, "--frames=3"]), "--out-dir"),
        (
            s(&[
                "turntable",
                &g,
                "--frames=3",
                "--bits=16",
                &format!("--gif={}/t.gif", dir.display()),
            ]),
            "GIF is 8-bit",
        ),
        (
            s(&[
                "turntable",
                nan.to_str().unwrap(),
                "--frames=3",
                &format!("--out-dir={}/f", dir.display()),
            ]),
            "NaN",
        ),
        (
            s(&[
                "turntable",
                &g,
                "--frames=3",
                "--up=0,1,0",
                "--axis=0,0,1",
                "--view=0,1,0",
                &format!("--out-dir={}/f", dir.display()),
            ]),
            "parallel",
        ),
        (
            s(&[
                "turntable",
                &g,
                "--frames=2",
                &format!("--out-dir={}", good.display()),
            ]),
            "not a folder",
        ),
    ];
    for (args, expect) in &cases {
        refused(&dir, args, &out, expect);
    }
    assert!(!Path::new("x.tif").exists() && !Path::new("x.png").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn pdb_renders() {
    let dir = scratch("pdb");
    let out = dir.join("p.npy");
    let j = fvr([
        "render",
        shared("1hpv.pdb").to_str().unwrap(),
        "--view=1,1,0",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ])
    .json();
    assert_eq!(j["input"]["format"], "PDB");
    assert_eq!(j["input"]["dims"], serde_json::json!([58, 50, 67]));
    let (_, _, img) = read_image(&out);
    // The projection keeps the electrons: the sum of the image is the sum of the density
    // (one pixel per voxel), up to what falls outside the image.
    let total: f64 = img.iter().map(|&v| v as f64).sum();
    assert!((total / 10851.0 - 1.0).abs() < 2e-3, "{total}");
    std::fs::remove_dir_all(&dir).unwrap();
}
