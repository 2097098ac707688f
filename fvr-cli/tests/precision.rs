//! `--precision f32|q31|q15` through the real binary: fixed-point renders against the shared
//! closed-form vectors (bounds of docs/firmware.md: Q31 <= 1e-5, Q15 <= 3e-3 relative L2),
//! colour and turntables in fixed point, the backend and thread rules, the refusals (exit 2,
//! one line, no output file), memory in `fvr info`, and `fvr bench` per precision.

mod common;

use common::*;
use std::path::{Path, PathBuf};

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

/// `../shared/vectors/<file>` (or `$FVR_SHARED/vectors/<file>`).
fn vectors(file: &str) -> PathBuf {
    let base = std::env::var_os("FVR_SHARED").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared"),
        PathBuf::from,
    );
    let p = base.join("vectors").join(file);
    assert!(p.exists(), "{} is missing; set FVR_SHARED", p.display());
    p
}

/// A 2-D float image of any float type (the vectors are float64): (width, height, pixels).
fn read_any_image(path: &Path) -> (usize, usize, Vec<f32>) {
    let v = fvr_cli::io::load(path, &fvr_cli::io::LoadOptions::default()).unwrap();
    assert_eq!(v.dims[2], 1, "an image is 2-D");
    (v.dims[0], v.dims[1], v.data)
}

/// Renders `volume` along `view` (up `up`) at 48x44 into `out`; returns the JSON report and
/// the image.
fn render(
    volume: &Path,
    view: &str,
    up: &str,
    extra: &[&str],
    out: &Path,
) -> (serde_json::Value, Vec<f32>) {
    let mut a = s(&[
        "render",
        &volume.display().to_string(),
        &format!("--view={view}"),
        &format!("--up={up}"),
        "--size=48x44",
        "--json",
        &format!("--out={}", out.display()),
    ]);
    a.extend(extra.iter().map(|x| x.to_string()));
    let j = fvr_s(&a).json();
    let (w, h, img) = read_image(out);
    assert_eq!((w, h), (48, 44));
    (j, img)
}

#[test]
fn fixed_point_matches_the_closed_form_vectors() {
    let dir = scratch("precision-vectors");
    let volume = vectors("blobs_30x28x32.npy");
    let cases = [
        ("img_view0_R0", "0.31,0.52,0.79", "0,1,0", None),
        ("img_view1_R0", "0,0,1", "0,1,0", None),
        ("img_view2_R0", "-1,0,0", "0,0,1", None),
        ("img_view3_R0", "0.2,-0.9,0.3", "0,0,1", None),
        ("img_view0_R0.1", "0.31,0.52,0.79", "0,1,0", Some("0.1")),
        ("img_view3_R0.1", "0.2,-0.9,0.3", "0,0,1", Some("0.1")),
    ];
    for (name, view, up, r) in cases {
        let (_, _, want) = read_any_image(&vectors(&format!("{name}.npy")));
        let cue: Vec<String> = r.map_or(Vec::new(), |r| vec![format!("--extinction={r}")]);
        let cue: Vec<&str> = cue.iter().map(String::as_str).collect();
        let mut errors = Vec::new();
        let mut images = Vec::new();
        // (precision, tolerance, bound against the closed form)
        for (p, eps, bound) in [
            ("f32", "1e-5", 1e-5),
            ("q31", "1e-5", 1e-5),
            ("q15", "1e-3", 3e-3),
        ] {
            let out = dir.join(format!("{name}-{p}.npy"));
            let mut extra = vec![
                format!("--precision={p}"),
                format!("--tolerance={eps}"),
                "--background=0".to_string(),
            ];
            extra.extend(cue.iter().map(|x| x.to_string()));
            let extra: Vec<&str> = extra.iter().map(String::as_str).collect();
            let (j, img) = render(&volume, view, up, &extra, &out);
            // The report states the precision everywhere it matters.
            assert_eq!(j["engine"]["precision"], p, "{j}");
            assert_eq!(j["plan"]["precision"], p, "{j}");
            assert_eq!(j["cue"]["precision"], p, "{j}");
            let backend = if p == "f32" { "simd" } else { "core" };
            assert_eq!(j["engine"]["backend"], backend, "{j}");
            if p != "f32" {
                assert_eq!(j["engine"]["threads"], 1, "{j}");
            }
            let err = rel_l2(&img, &want);
            println!(
                "{name} {p}: {err:.2e} (estimate {:.2e})",
                j["cue"]["estimate"].as_f64().unwrap()
            );
            assert!(err <= bound, "{name} {p}: error {err:.3e} > {bound:e}");
            errors.push(err);
            images.push(img);
        }
        // Q31 adds nothing measurable to f32; Q15 is really 16-bit (not a copy of f32).
        assert!(
            errors[1] <= 1.5 * errors[0] + 1e-6,
            "{name}: q31 {:.2e} vs f32 {:.2e}",
            errors[1],
            errors[0]
        );
        let q15_vs_f32 = rel_l2(&images[2], &images[0]);
        assert!(
            q15_vs_f32 > 1e-6 && q15_vs_f32 < 3e-3,
            "{name}: {q15_vs_f32:.2e}"
        );
    }
    // A background split off (blobs + 2.5, border median): the fixed-point box term.
    let volume = vectors("blobs_plus_2.5_30x28x32.npy");
    let (_, _, want) = read_any_image(&vectors("img_background2.5_view0_R0.npy"));
    for (p, eps, bound) in [("q31", "1e-5", 1e-5), ("q15", "1e-3", 3e-3)] {
        let out = dir.join(format!("bg-{p}.npy"));
        let (j, img) = render(
            &volume,
            "0.31,0.52,0.79",
            "0,1,0",
            &[&format!("--precision={p}"), &format!("--tolerance={eps}")],
            &out,
        );
        let c = j["plan"]["background"].as_f64().unwrap();
        assert!((c - 2.5).abs() < 1e-3, "{c}");
        let err = rel_l2(&img, &want);
        println!("background 2.5 {p}: {err:.2e}");
        assert!(err <= bound, "background {p}: {err:.3e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn fixed_point_colour_turntable_and_png() {
    let dir = scratch("precision-colour");
    // An RGB scene (two spectra, render_channels_as) with the exponential cue.
    let mut rgb = Vec::new();
    for p in ["f32", "q31", "q15"] {
        let out = dir.join(format!("sp-{p}.npy"));
        let j = fvr_s(&s(&[
            "render",
            "--scene=sphere-plane:24",
            "--view=0,0,1",
            "--extinction=0.1",
            &format!("--precision={p}"),
            "--json",
            &format!("--out={}", out.display()),
        ]))
        .json();
        assert_eq!(j["colour"]["spectra_prepared"], 2);
        assert_eq!(j["engine"]["precision"], p);
        rgb.push(read_rgb(&out).2);
    }
    for c in 0..3 {
        let f = channel(&rgb[0], c);
        if f.iter().all(|&v| v == 0.0) {
            continue;
        }
        let q31 = rel_l2(&channel(&rgb[1], c), &f);
        let q15 = rel_l2(&channel(&rgb[2], c), &f);
        println!("sphere-plane channel {c}: q31 {q31:.2e}, q15 {q15:.2e}");
        assert!(q31 < 1e-5, "channel {c}: q31 {q31:.2e}");
        assert!(q15 < 3e-3, "channel {c}: q15 {q15:.2e}");
    }
    // A PNG in Q15, and a turntable in Q31 and Q15 whose frames match f32's tone by tone.
    let png = dir.join("q15.png");
    fvr_s(&s(&[
        "render",
        "--phantom=blobs:24",
        "--view=1,1,1",
        "--precision=q15",
        "-q",
        &format!("--out={}", png.display()),
    ]))
    .ok();
    assert_eq!(read_png(&png).0, read_png(&png).1);
    let mut frames = Vec::new();
    for p in ["f32", "q31", "q15"] {
        let d = dir.join(format!("tt-{p}"));
        let j = fvr_s(&s(&[
            "turntable",
            "--phantom=blobs:16",
            "--frames=3",
            "--window=0,30",
            "--cue=exp",
            "--extinction=0.05",
            &format!("--precision={p}"),
            "--json",
            &format!("--out-dir={}", d.display()),
        ]))
        .json();
        assert_eq!(j["engine"]["precision"], p);
        assert_eq!(j["plan"]["precision"], p);
        frames.push(
            (0..3)
                .map(|k| read_png(&d.join(format!("frame_00{k}.png"))).3)
                .collect::<Vec<_>>(),
        );
    }
    for (i, p) in [(1, "q31"), (2, "q15")] {
        for (k, (want, got)) in frames[0].iter().zip(&frames[i]).enumerate() {
            let worst = want
                .iter()
                .zip(got)
                .map(|(a, b)| (*a as i32 - *b as i32).abs())
                .max()
                .unwrap();
            assert!(worst <= 1, "{p} frame {k}: {worst} grey levels from f32");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// One bad invocation: exit 2, one line on stderr naming `expect`, nothing on stdout, no
/// output file, nothing left in `dir`.
fn refused(dir: &Path, args: &[String], out: &Path, expect: &str) {
    let before = listing(dir);
    let r = fvr_s(args);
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
fn fixed_point_refusals_are_one_line_and_leave_nothing() {
    let dir = scratch("precision-refused");
    let out = dir.join("x.npy");
    let base = |extra: &str| {
        let mut a = s(&[
            "render",
            "--phantom=blobs:16",
            "--view=0.3,0.5,0.8",
            &format!("--out={}", out.display()),
        ]);
        a.extend(extra.split(' ').map(str::to_string));
        a
    };
    for (extra, expect) in [
        (
            "--precision=q15 --backend=simd",
            "fvr-simd renders in f32 only",
        ),
        (
            "--precision=q31 --backend=simd",
            "--precision q31 runs on the core",
        ),
        ("--precision=q15 --threads=2", "--threads 2"),
        ("--precision=q31 --threads=4", "one thread"),
        ("--precision=q15 --threads=0", "at least 1"),
        (
            "--precision=q15 --cue=linear --extinction=0.01",
            "--cue linear",
        ),
        (
            "--precision=q31 --cue=taylor:2 --extinction=0.01",
            "--cue taylor",
        ),
        (
            "--precision=q15 --cue=exp-paper --extinction=0.01",
            "--cue exp-paper",
        ),
        ("--precision=q15 --light=0,0,1", "--light"),
        (
            "--precision=q31 --cue=exp --extinction=0.05 --light=1,0,0",
            "shading",
        ),
        (
            "--precision=q15 --tolerance=1e-5",
            "cannot be reached in q15",
        ),
        (
            "--precision=q31 --tolerance=1e-7",
            "cannot be reached in q31",
        ),
        ("--precision=q7", "expected f32, q31 or q15"),
    ] {
        refused(&dir, &base(extra), &out, expect);
    }
    // The same rules in turntable and bench.
    let apng = dir.join("t.png");
    let mut a = s(&[
        "turntable",
        "--phantom=blobs:16",
        "--frames=2",
        "--precision=q15",
        "--backend=simd",
        &format!("--apng={}", apng.display()),
    ]);
    refused(&dir, &a, &apng, "f32 only");
    a.pop();
    a.pop();
    a.push("--cue=linear".into());
    a.push("--extinction=0.01".into());
    a.push(format!("--apng={}", apng.display()));
    refused(&dir, &a, &apng, "--cue linear");
    for (extra, expect) in [
        ("--precision=q15 --backend=simd", "f32 only"),
        ("--precision=q15 --threads=2", "--threads 2"),
        (
            "--sweep-precision=q15 --sweep-backend=simd",
            "add core to --sweep-backend",
        ),
        (
            "--precision=q15 --tolerance=1e-5",
            "cannot be reached in q15",
        ),
        (
            "--sweep-precision=f32,q15 --cue=taylor:1 --extinction=0.01",
            "--cue taylor",
        ),
    ] {
        let mut a = s(&[
            "bench",
            "--phantom=blobs:8",
            "--views=1",
            "--prepare-reps=1",
        ]);
        a.extend(extra.split(' ').map(str::to_string));
        refused(&dir, &a, &out, expect);
    }
    // Best effort accepts the unreachable tolerance and says so.
    let j = fvr_s(&base(
        "--precision=q15 --tolerance=1e-5 --best-effort --json",
    ))
    .json();
    assert!(j["plan"]["estimated_error"].as_f64().unwrap() > 1e-5, "{j}");
    assert!(
        j["notes"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n.as_str().unwrap().contains("misses")),
        "{j}"
    );
    assert!(out.exists());
    // --backend core and --threads 1 are fine with fixed point.
    let j = fvr_s(&base("--precision=q31 --backend=core --threads=1 --json")).json();
    assert_eq!(j["engine"]["backend_from"], "--backend");
    let j = fvr_s(&base("--precision=q31 --json")).json();
    assert_eq!(j["engine"]["backend"], "core");
    assert!(j["engine"]["backend_from"]
        .as_str()
        .unwrap()
        .contains("automatic"));
    // The help text describes the precisions.
    let help = fvr(["render", "--help"]);
    let text = help.ok();
    assert!(
        text.contains("--precision") && text.contains("q15"),
        "{text}"
    );
    assert!(!text.contains("only f32 so far"));
    assert!(fvr(["bench", "--help"]).ok().contains("--sweep-precision"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn info_reports_memory_per_precision() {
    let run = |p: &str| {
        fvr_s(&s(&[
            "info",
            "--phantom=blobs:32",
            &format!("--precision={p}"),
            "--json",
        ]))
        .json()
    };
    let f = run("f32");
    let q = run("q15");
    let q31 = run("q31");
    assert_eq!(f["render"]["precision"], "f32");
    assert_eq!(q["render"]["precision"], "q15");
    assert_eq!(q["render"]["plan"]["precision"], "q15");
    let bytes = |j: &serde_json::Value, k: &str| j["render"]["memory"][k].as_u64().unwrap();
    // Q15 halves the spectrum's codes (CQ15 = 4 bytes against 8) and adds a byte per (jy, jx)
    // line for the line's exponent: the 32^3 phantom pads to 64^3 (sigma 2), 33 x 64 lines. The
    // workspace is CQ31 (8 bytes), the same element size as f32's Complex32 but laid out for
    // the fixed-point passes.
    let lines = (64 / 2 + 1) * 64;
    assert_eq!(
        bytes(&q, "spectrum_bytes"),
        bytes(&f, "spectrum_bytes") / 2 + lines
    );
    assert_eq!(bytes(&q31, "spectrum_bytes"), bytes(&f, "spectrum_bytes"));
    assert_ne!(bytes(&q, "workspace_bytes"), bytes(&f, "workspace_bytes"));
    assert_ne!(bytes(&q, "total_bytes"), bytes(&f, "total_bytes"));
    assert_eq!(2 * bytes(&q, "image_bytes"), bytes(&f, "image_bytes"));
    // Every precision is listed, the chosen one as reported.
    let by = q["render"]["by_precision"].as_array().unwrap();
    assert_eq!(by.len(), 3);
    assert_eq!(by[2]["precision"], "q15");
    assert_eq!(by[2]["memory"], q["render"]["memory"]);
    assert_eq!(by[0]["memory"], f["render"]["memory"]);
    // Text: the plan line names the precision.
    let r = fvr(["info", "--phantom=blobs:16", "--precision=q15"]);
    let text = r.ok();
    assert!(
        text.contains("q15: kernel") && text.contains("q15 roundoff"),
        "{text}"
    );
}

#[test]
fn bench_measures_each_precision() {
    // The form: one precision, JSON.
    let j = fvr_s(&s(&[
        "bench",
        "--phantom=blobs:24",
        "--views=3",
        "--tolerance=1e-3",
        "--precision=q15",
        "--reference-points=300",
        "--prepare-reps=1",
        "--json",
    ]))
    .json();
    for key in [
        "prepare_ms",
        "ms_per_view",
        "error",
        "error_closed_form",
        "kernel_width",
        "sigma",
        "threads",
        "backend",
        "precision",
        "machine",
        "results",
    ] {
        assert!(j.get(key).is_some(), "{key} missing: {j}");
    }
    assert_eq!(j["precision"], "q15");
    assert_eq!(j["backend"], "core");
    assert_eq!(j["threads"], 1);
    let e = j["error"].as_f64().unwrap();
    let c = j["error_closed_form"].as_f64().unwrap();
    assert!(e.is_finite() && e > 0.0 && e < 3e-3, "{j}");
    assert!(c.is_finite() && c > 0.0 && c < 3e-3, "{j}");
    assert!(j["ms_per_view"].as_f64().unwrap() > 0.0);

    // A sweep over the precisions and two tolerances: Q15 cannot reach 1e-6 and is skipped
    // with a note; the f32 rows run on simd, the fixed-point rows on core.
    let j = fvr_s(&s(&[
        "bench",
        "--phantom=blobs:24",
        "--views=2",
        "--sweep-tolerance=1e-3,1e-6",
        "--sweep-precision=f32,q31,q15",
        "--cue=exp",
        "--extinction=0.05",
        "--reference-points=300",
        "--prepare-reps=1",
        "--json",
    ]))
    .json();
    let results = j["results"].as_array().unwrap();
    let row = |eps: f64, p: &str| {
        results
            .iter()
            .find(|r| r["tolerance"].as_f64() == Some(eps) && r["precision"] == p)
            .cloned()
    };
    assert_eq!(results.len(), 5, "{j}");
    assert!(row(1e-6, "q15").is_none());
    assert!(
        j["notes"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n.as_str().unwrap().contains("skipped q15")),
        "{j}"
    );
    for r in results {
        let backend = if r["precision"] == "f32" {
            "simd"
        } else {
            "core"
        };
        assert_eq!(r["backend"], backend, "{r}");
        let eps = r["tolerance"].as_f64().unwrap();
        let err = r["error"].as_f64().unwrap();
        let closed = r["error_closed_form"].as_f64().unwrap();
        let bound = if r["precision"] == "q15" { 3e-3 } else { eps };
        assert!(err > 0.0 && err <= bound, "{r}");
        assert!(closed <= bound, "{r}");
    }
    // Q31 measures what f32 measures; Q15 its own 16-bit error.
    for eps in [1e-3, 1e-6] {
        let f = row(eps, "f32").unwrap()["error"].as_f64().unwrap();
        let q = row(eps, "q31").unwrap()["error"].as_f64().unwrap();
        assert!(q <= 1.5 * f + 1e-6, "eps {eps}: q31 {q:.2e} vs f32 {f:.2e}");
    }
    let f = row(1e-3, "f32").unwrap()["error"].as_f64().unwrap();
    let q15 = row(1e-3, "q15").unwrap()["error"].as_f64().unwrap();
    assert!(q15 > f, "q15 {q15:.2e} vs f32 {f:.2e}");

    // The table on stdout has a precision column; simd is skipped for fixed point in a
    // backend sweep, with a note.
    let r = fvr_s(&s(&[
        "bench",
        "--phantom=blobs:12",
        "--views=2",
        "--sweep-precision=f32,q31",
        "--sweep-backend=core,simd",
        "--reference-points=100",
        "--prepare-reps=1",
    ]));
    let out = r.ok();
    assert!(out.contains("prec") && out.contains("q31"), "{out}");
    assert!(out.contains("q31 x simd skipped"), "{out}");
    let rows = out
        .lines()
        .filter(|l| l.trim_start().starts_with("12 "))
        .count();
    assert_eq!(rows, 3, "{out}");
}
