//! `fvr bench` and the engine options (`--backend`, `--threads`) through the real binary.

mod common;

use common::*;

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

#[test]
fn bench_json_has_the_figures() {
    let dir = scratch("bench");
    let svg = dir.join("curve.svg");
    let j = fvr_s(&s(&[
        "bench",
        "--phantom=blobs:24",
        "--views=3",
        "--tolerance=1e-3",
        "--sweep-tolerance=1e-2,1e-3",
        "--sweep-backend=core,simd",
        "--sweep-threads=1,2",
        "--reference-points=300",
        "--prepare-reps=1",
        &format!("--svg={}", svg.display()),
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
        "machine",
        "results",
    ] {
        assert!(j.get(key).is_some(), "{key} missing: {j}");
    }
    assert!(j["machine"]["cores"].as_u64().unwrap() >= 1);
    let results = j["results"].as_array().unwrap();
    // Two tolerances x (core x1, simd x1, simd x2).
    assert_eq!(results.len(), 6);
    for r in results {
        let eps = r["tolerance"].as_f64().unwrap();
        let err = r["error"].as_f64().unwrap();
        let closed = r["error_closed_form"].as_f64().unwrap();
        assert!(err > 0.0 && err <= eps, "{r}");
        assert!(closed <= eps, "{r}");
        // The slice-point estimate tracks the image's closed-form error.
        assert!(
            err < 3.0 * closed + 1e-6 && closed < 3.0 * err + 1e-6,
            "{r}"
        );
        assert!(r["ms_per_view"].as_f64().unwrap() > 0.0);
        assert!(r["batch_ms_per_view"].as_f64().unwrap() > 0.0, "{r}");
        assert!(r["prepare_ms"].as_f64().unwrap() > 0.0);
        assert_eq!(r["reference_points"].as_u64().unwrap(), 300);
    }
    // Both backends measure the same error (same kernels, f32 roundoff apart).
    let e0 = results[0]["error"].as_f64().unwrap();
    let e1 = results[1]["error"].as_f64().unwrap();
    assert_eq!(results[0]["backend"], "core");
    assert_eq!(results[1]["backend"], "simd");
    assert!((e0 - e1).abs() < 0.05 * e0 + 1e-7, "{e0} vs {e1}");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.contains("polyline"));
    assert_eq!(j["svg"].as_str().unwrap(), svg.display().to_string());
}

#[test]
fn bench_sweeps_n_and_cues_and_prints_a_table() {
    // A sweep over N fits the growth exponent; the exponential cue has both errors.
    let j = fvr_s(&s(&[
        "bench",
        "--phantom=blobs",
        "--views=2",
        "--sweep-n=16,24",
        "--tolerance=1e-4",
        "--cue=exp",
        "--extinction=0.05",
        "--reference-points=200",
        "--prepare-reps=1",
        "--json",
    ]))
    .json();
    assert_eq!(j["cue"], "exp");
    let g = &j["growth"].as_array().unwrap()[0];
    assert!(g["exponent"].as_f64().unwrap().is_finite());
    for r in j["results"].as_array().unwrap() {
        assert!(r["error"].as_f64().unwrap() <= 1e-4, "{r}");
        assert!(r["error_closed_form"].as_f64().unwrap() <= 1e-4, "{r}");
    }
    // The jet cues: the simd backend measures them; without --json a table on stdout.
    let r = fvr_s(&s(&[
        "bench",
        "--phantom=blobs:16",
        "--views=2",
        "--cue=taylor:3",
        "--extinction=0.05",
        "--reference-points=100",
        "--prepare-reps=1",
    ]));
    let out = r.ok();
    assert!(out.contains("ms/view") && out.contains("simd"), "{out}");
    // Bad sweeps are one-line usage errors.
    for (bad, why) in [
        (vec!["--sweep-n=16"], "--phantom"),
        (vec!["--views=0"], "--views"),
        (vec!["--sweep-tolerance=2"], "tolerance"),
    ] {
        let mut a = s(&["bench", "--prepare-reps=1"]);
        if why != "--phantom" {
            a.push("--phantom=blobs:8".into());
        } else {
            a.push("--phantom=blobs:8".into());
            a.retain(|x| !x.starts_with("--phantom"));
            let dir = scratch("bench-bad");
            let f = dir.join("v.npy");
            std::fs::write(&f, npy("<f4", &[2, 2, 2], &[0u8; 32])).unwrap();
            a.push(f.display().to_string());
        }
        a.extend(bad.iter().map(|x| x.to_string()));
        let r = fvr_s(&a);
        assert_eq!(r.code, 2, "{a:?}: {}", r.stderr);
        assert!(r.stderr.contains(why), "{a:?}: {}", r.stderr);
        assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
    }
}

#[test]
fn both_backends_render_the_same_image() {
    let dir = scratch("backends");
    for (extra, eps) in [
        (vec![], 1e-3),
        (
            vec!["--cue=exp", "--extinction=0.08", "--light=0.3,0.5,-1"],
            1e-4,
        ),
        (vec!["--cue=linear", "--extinction=0.02"], 1e-4),
        (vec!["--tf=examples/blobs.tf"], 1e-3),
    ] {
        let mut images = Vec::new();
        for (backend, threads) in [("core", "1"), ("simd", "1"), ("simd", "2")] {
            let out = dir.join(format!("{backend}{threads}.npy"));
            let mut a = s(&[
                "render",
                "--phantom=blobs:20",
                "--view=0.3,0.5,0.8",
                &format!("--tolerance={eps}"),
                &format!("--backend={backend}"),
                &format!("--threads={threads}"),
                "--json",
                &format!("--out={}", out.display()),
            ]);
            a.extend(extra.iter().map(|x| {
                x.replace(
                    "examples/",
                    &format!("{}/examples/", env!("CARGO_MANIFEST_DIR")),
                )
            }));
            let j = fvr_s(&a).json();
            assert_eq!(j["engine"]["backend"], backend);
            assert_eq!(
                j["engine"]["threads"].as_u64().unwrap().to_string(),
                threads
            );
            let colour = extra.iter().any(|x| x.starts_with("--tf"));
            images.push(if colour {
                read_rgb(&out).2
            } else {
                read_image(&out).2
            });
        }
        let d = rel_l2(&images[1], &images[0]);
        assert!(d < 0.1 * eps, "{extra:?}: simd vs core {d:.2e}");
        assert_eq!(images[1], images[2], "{extra:?}: 1 vs 2 threads");
    }
    // A turntable with both backends: the same frames.
    let mut frames = Vec::new();
    for backend in ["core", "simd"] {
        let d = dir.join(format!("tt-{backend}"));
        fvr_s(&s(&[
            "turntable",
            "--phantom=blobs:16",
            "--frames=3",
            "--window=0,30",
            &format!("--backend={backend}"),
            &format!("--out-dir={}", d.display()),
            "-q",
        ]))
        .ok();
        frames.push(read_png(&d.join("frame_000.png")).3);
    }
    let differ = frames[0]
        .iter()
        .zip(&frames[1])
        .filter(|(a, b)| (**a as i32 - **b as i32).abs() > 1)
        .count();
    assert_eq!(differ, 0, "turntable frames differ between backends");
}

/// `fvr bench --json` at tolerance 1e-6 with 300 reference points and one prepare, plus `extra`.
fn bench_json(extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "bench",
        "--tolerance=1e-6",
        "--reference-points=300",
        "--prepare-reps=1",
        "--json",
    ];
    args.extend_from_slice(extra);
    fvr_s(&s(&args)).json()
}

#[test]
fn bench_fits_cue_widths_on_request() {
    // Worst-case and fitted widths of the same exponential views, on both backends: both
    // within the tolerance of the exact model (slice points) and of the closed form, the
    // fitted ones never wider on average; an unknown choice is a usage error.
    let run = |widths: &str, backend: &str| {
        bench_json(&[
            "--phantom=blobs:32",
            "--views=6",
            "--cue=exp",
            "--extinction=0.0625",
            &format!("--cue-widths={widths}"),
            &format!("--backend={backend}"),
        ])
    };
    for backend in ["core", "simd"] {
        let worst = run("worst-case", backend);
        let fitted = run("fitted", backend);
        assert_eq!(worst["cue_widths"], "worst-case");
        assert_eq!(fitted["cue_widths"], "fitted");
        let mean =
            |j: &serde_json::Value| j["results"][0]["view_kernel_width_mean"].as_f64().unwrap();
        for j in [&worst, &fitted] {
            let r = &j["results"][0];
            assert!(r["error"].as_f64().unwrap() <= 1e-6, "{backend}: {r}");
            assert!(
                r["error_closed_form"].as_f64().unwrap() <= 1e-6,
                "{backend}: {r}"
            );
        }
        assert!(
            mean(&fitted) < mean(&worst),
            "{backend}: fitted {} against worst case {}",
            mean(&fitted),
            mean(&worst)
        );
    }
    let r = fvr_s(&s(&["bench", "--phantom=blobs:8", "--cue-widths=narrow"]));
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("--cue-widths"), "{}", r.stderr);
}

#[test]
fn bench_fits_the_kernel_width_to_the_volume_on_request() {
    // `--widths fitted` plans the kernel for the phantom's energy profile: fewer taps than the
    // worst case, and still within the tolerance of the exact model (slice points) and of the
    // closed form, on both backends; `fvr render` takes the option too.
    let run = |widths: &str, backend: &str| {
        bench_json(&[
            "--phantom=blobs:48",
            "--views=4",
            &format!("--widths={widths}"),
            &format!("--backend={backend}"),
        ])
    };
    for backend in ["core", "simd"] {
        let worst = run("worst-case", backend);
        let fitted = run("fitted", backend);
        assert_eq!(worst["widths"], "worst-case");
        assert_eq!(fitted["widths"], "fitted");
        let width = |j: &serde_json::Value| j["results"][0]["kernel_width"].as_u64().unwrap();
        assert!(width(&fitted) < width(&worst), "{backend}: {fitted}");
        for j in [&worst, &fitted] {
            let r = &j["results"][0];
            assert!(r["estimate"].as_f64().unwrap() <= 1e-6, "{backend}: {r}");
            assert!(r["error"].as_f64().unwrap() <= 1e-6, "{backend}: {r}");
            assert!(
                r["error_closed_form"].as_f64().unwrap() <= 1e-6,
                "{backend}: {r}"
            );
        }
    }
    let dir = std::env::temp_dir().join(format!("fvr-widths-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("b.npy");
    let j = fvr_s(&s(&[
        "render",
        "--phantom=blobs:48",
        "--view=0.3,0.5,0.8",
        "--tolerance=1e-6",
        "--widths=fitted",
        "--json",
        &format!("--out={}", out.display()),
    ]))
    .json();
    assert_eq!(j["plan"]["width"].as_u64().unwrap(), 6, "{j}");
    assert_eq!(j["plan"]["widths"], "fitted");
    assert!(out.exists());
    // In fixed point the spectrum has no profile: a fitted kernel that misses the tolerance
    // in the worst case is refused with one line, and nothing is written.
    let refused = dir.join("q.npy");
    let r = fvr_s(&s(&[
        "render",
        "--phantom=blobs:48",
        "--view=0.3,0.5,0.8",
        "--tolerance=1e-5",
        "--widths=fitted",
        "--precision=q31",
        &format!("--out={}", refused.display()),
    ]));
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
    assert!(r.stderr.contains("--widths"), "{}", r.stderr);
    assert!(!refused.exists());
    std::fs::remove_dir_all(&dir).unwrap();
    let r = fvr_s(&s(&["bench", "--phantom=blobs:8", "--widths=narrow"]));
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("--widths"), "{}", r.stderr);
}

#[test]
fn bench_sweeps_the_kernel_width() {
    // `--sweep-width`: one configuration per width, that width exactly, its error measured
    // against the exact model and the closed form whatever it reaches, falling with the width
    // down to the f32 floor; bad widths and a classic --kernel are usage errors.
    let svg = std::env::temp_dir().join(format!("fvr-width-sweep-{}.svg", std::process::id()));
    let j = fvr_s(&s(&[
        "bench",
        "--phantom=blobs:32",
        "--views=3",
        "--sweep-width=3,4,5,6",
        "--reference-points=400",
        "--prepare-reps=1",
        &format!("--svg={}", svg.display()),
        "--json",
    ]))
    .json();
    // The curve runs along the error axis, each point labelled with its width.
    let text = std::fs::read_to_string(&svg).unwrap();
    let labels: Vec<usize> = ["w3<", "w4<", "w5<", "w6<"]
        .iter()
        .map(|w| text.find(w).unwrap_or_else(|| panic!("{w} missing")))
        .collect();
    assert!(labels.windows(2).all(|p| p[0] < p[1]), "{labels:?}");
    std::fs::remove_file(&svg).unwrap();
    let results = j["results"].as_array().unwrap();
    assert_eq!(results.len(), 4, "{j}");
    let mut last = f64::INFINITY;
    for (r, w) in results.iter().zip(3u64..) {
        assert_eq!(r["kernel_width"].as_u64().unwrap(), w, "{r}");
        let err = r["error"].as_f64().unwrap();
        let closed = r["error_closed_form"].as_f64().unwrap();
        let est = r["estimate"].as_f64().unwrap();
        assert!(err < 0.3 * last, "width {w}: {err:.2e} after {last:.2e}");
        assert!(err <= 2.0 * est && closed <= 2.0 * est, "width {w}: {r}");
        last = err;
    }
    assert!(last < 1e-5, "width 6 reached only {last:.2e}");
    for bad in [
        &["--sweep-width=1"][..],
        &["--sweep-width=17"],
        &["--sweep-width=4", "--kernel=trilinear"],
    ] {
        let mut args = vec!["bench", "--phantom=blobs:8"];
        args.extend_from_slice(bad);
        let r = fvr_s(&s(&args));
        assert_eq!(r.code, 2, "{bad:?}: {}", r.stderr);
        assert!(r.stderr.contains("--sweep-width"), "{}", r.stderr);
    }
}

/// `--band`: `fvr bench` (64 views: auto is fitted) records the envelope, leaves out slice
/// points and stays within the tolerance on both backends, its error (slice points with the
/// left-out ones at 0) and closed-form error included, no view missing its check on the smooth
/// blobs; `--band full` reports no envelope pass; `render` (one view: auto is full) reports no
/// band unless asked, and with `--band fitted` the radius and an estimate within the tolerance;
/// a bad value is one line, exit 2.
#[test]
fn band_leaves_out_points_within_the_tolerance() {
    for backend in ["simd", "core"] {
        let bench = |band: &str| {
            fvr_s(&s(&[
                "bench",
                "--phantom=blobs:32",
                "--views=8",
                "--tolerance=1e-3",
                &format!("--backend={backend}"),
                &format!("--band={band}"),
                "--json",
            ]))
            .json()
        };
        let fitted = bench("auto");
        let r = &fitted["results"][0];
        assert!(r["envelope_ms"].as_f64().is_some(), "{backend}: {r}");
        assert!(r["estimate"].as_f64().unwrap() <= 1e-3, "{backend}: {r}");
        assert!(r["error"].as_f64().unwrap() <= 1e-3, "{backend}: {r}");
        assert!(
            r["error_closed_form"].as_f64().unwrap() <= 1e-3,
            "{backend}: {r}"
        );
        if backend == "simd" {
            assert_eq!(r["band_misses"], 0, "{r}");
        }
        let full = bench("full");
        let f = &full["results"][0];
        assert!(f["envelope_ms"].is_null(), "{backend}: {f}");
        // The band's estimate carries the bound of what it left out.
        assert!(
            r["estimate"].as_f64().unwrap() > f["estimate"].as_f64().unwrap(),
            "{backend}: {r} against {f}"
        );
    }
    let dir = std::env::temp_dir().join(format!("fvr-band-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("b.npy");
    let render = |extra: &[&str]| {
        let mut args = s(&[
            "render",
            "--phantom=blobs:48",
            "--view=0.3,0.5,0.8",
            "--json",
            &format!("--out={}", out.display()),
        ]);
        args.extend(s(extra));
        fvr_s(&args).json()
    };
    let one = render(&[]);
    assert_eq!(one["engine"]["band"], "full", "{one}");
    assert!(one["cue"]["band_radius"].is_null(), "{one}");
    let banded = render(&["--band=fitted"]);
    assert_eq!(banded["engine"]["band"], "fitted");
    let radius = banded["cue"]["band_radius"].as_f64().unwrap();
    assert!(radius > 0.0 && radius < 0.87, "{banded}");
    assert!(
        banded["cue"]["estimate"].as_f64().unwrap() <= 1e-3,
        "{banded}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
    let r = fvr_s(&s(&["bench", "--phantom=blobs:8", "--band=some"]));
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
    assert!(r.stderr.contains("--band"), "{}", r.stderr);
}

#[test]
fn bench_repeats_the_view_timings_in_rounds() {
    let j = bench_json(&["--phantom=blobs:24", "--views=4", "--rounds=3"]);
    let r = &j["results"][0];
    let rounds = |key: &str| -> Vec<f64> {
        r[key]
            .as_array()
            .unwrap_or_else(|| panic!("{key} missing: {r}"))
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    for (figure, key) in [
        ("ms_per_view", "ms_per_view_rounds"),
        ("batch_ms_per_view", "batch_ms_per_view_rounds"),
    ] {
        let mut each = rounds(key);
        assert_eq!(each.len(), 3, "{key}: {r}");
        assert!(each.iter().all(|&m| m.is_finite() && m > 0.0), "{key}: {r}");
        // The reported figure is the middle round.
        each.sort_by(f64::total_cmp);
        assert_eq!(r[figure].as_f64().unwrap(), each[1], "{figure}: {r}");
    }
    // The fastest view is over every round.
    let fastest = r["ms_per_view_min"].as_f64().unwrap();
    assert!(
        rounds("ms_per_view_rounds").iter().all(|&m| fastest <= m),
        "{r}"
    );
    // The readable report lists the rounds.
    let text = fvr([
        "bench",
        "--phantom=blobs:24",
        "--views=2",
        "--rounds=2",
        "--prepare-reps=1",
    ]);
    assert_eq!(text.code, 0, "{}", text.stderr);
    let line = text
        .stderr
        .lines()
        .chain(text.stdout.lines())
        .find(|l| l.starts_with("rounds ("))
        .unwrap_or_else(|| panic!("no rounds line: {}{}", text.stdout, text.stderr));
    assert_eq!(line.split("; batch ms ").count(), 2, "{line}");
    // One round is the plain run: one entry each.
    let one = bench_json(&["--phantom=blobs:24", "--views=2"]);
    assert_eq!(
        one["results"][0]["ms_per_view_rounds"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
    for bad in ["0", "101", "x"] {
        let r = fvr([
            "bench",
            "--phantom=blobs:24",
            "--views=2",
            &format!("--rounds={bad}"),
        ]);
        assert_eq!(r.code, 2, "--rounds={bad}: {}", r.stderr);
        assert_eq!(r.stderr.trim().lines().count(), 1, "{}", r.stderr);
        assert!(r.stderr.contains("rounds"), "{}", r.stderr);
    }
}
