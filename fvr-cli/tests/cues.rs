//! Depth cues, shading and colour through the real `fvr` binary: the exponential cue against
//! the phantom's closed form, the other cues against what they must equal, transfer functions,
//! the sphere-plane scene, `--normalise`, bad values, and `fvr demo`.

mod common;

use common::*;
use fvr_core::phantom::{closed_form_image, demo_blobs};
use fvr_core::scene::SpherePlane;
use fvr_core::{Camera, ImageSize, View};
use std::path::Path;

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

/// Renders the phantom to `.npy` with `extra` options: the JSON report and the image.
fn phantom(n: usize, view: [f64; 3], out: &Path, extra: &[&str]) -> (serde_json::Value, Vec<f32>) {
    let mut args = vec![
        "render".to_string(),
        format!("--phantom=blobs:{n}"),
        format!("--view={}", arg_vec(view)),
        "--json".into(),
        format!("--out={}", out.display()),
    ];
    args.extend(extra.iter().map(|x| x.to_string()));
    let j = fvr(&args).json();
    let (_, _, img) = read_image(out);
    (j, img)
}

/// The camera of a default-sized render of an n^3 phantom (no view along y here).
fn camera(n: usize, view: [f64; 3], w: usize, h: usize) -> Camera {
    let size = ImageSize {
        width: w,
        height: h,
    };
    Camera::new(&View::along(view), size, [n; 3]).unwrap()
}

fn side(j: &serde_json::Value) -> (usize, usize) {
    (
        j["output"]["width"].as_u64().unwrap() as usize,
        j["output"]["height"].as_u64().unwrap() as usize,
    )
}

#[test]
fn exponential_cue_is_the_closed_form_image() {
    let dir = scratch("exp");
    let out = dir.join("e.npy");
    let n = 40;
    let blobs = demo_blobs([n; 3]);
    for (view, r, tol) in [
        ([0.3, 1.0, 0.55], 0.1, 1e-4),
        ([0.3, 1.0, 0.55], 0.1, 1e-3),
        ([0.0, 0.0, 1.0], 0.15, 1e-4),
        ([-1.0, 0.2, 0.1], 0.05, 1e-5),
    ] {
        let (j, img) = phantom(
            n,
            view,
            &out,
            &[
                "--cue=exp",
                &format!("--extinction={r}"),
                &format!("--tolerance={tol}"),
            ],
        );
        let (w, h) = side(&j);
        let cam = camera(n, view, w, h);
        let mut exact = vec![0.0f32; w * h];
        closed_form_image(&blobs, &cam, r, &mut exact).unwrap();
        let e = rel_l2(&img, &exact);
        println!("view {view:?}, R {r}, tolerance {tol:e}: relative L2 {e:.2e}");
        assert!(e <= tol, "relative L2 {e:e} above the tolerance {tol:e}");
        // The report: the cue, the plan made for R, the view's widths and estimate.
        let c = &j["cue"];
        assert_eq!(c["cue"], "exp");
        assert_eq!(c["extinction"].as_f64(), Some(r));
        assert_eq!(j["plan"]["max_extinction"].as_f64(), Some(r));
        let est = c["estimate"].as_f64().unwrap();
        assert!(est > 0.0 && est <= tol, "{est}");
        let widths: Vec<u64> = (0..3).map(|d| c["widths"][d].as_u64().unwrap()).collect();
        let base = j["plan"]["width"].as_u64().unwrap();
        assert!(
            widths.iter().all(|&w| (base..=16).contains(&w)),
            "{widths:?}"
        );
        // A cued view widens the axis along which V has its largest component.
        let along = (0..3)
            .max_by(|&a, &b| view[a].abs().total_cmp(&view[b].abs()))
            .unwrap();
        assert!(widths[along] > base, "{widths:?} vs base {base}");
        assert_eq!(j["colour"]["spectra_prepared"], 1);
        assert_eq!(j["colour"]["mode"], "grey");
        let depth: f64 = (0..3).map(|d| cam.dir[d].abs() * n as f64).sum();
        assert!((c["optical_depth"].as_f64().unwrap() - r * depth).abs() < 1e-9);
    }
    // --extinction alone means --cue exp, and gives the same image.
    let view = [0.3, 1.0, 0.55];
    let (_, a) = phantom(n, view, &out, &["--cue=exp", "--extinction=0.1"]);
    let (j, b) = phantom(n, view, &out, &["--extinction=0.1"]);
    assert_eq!(j["cue"]["cue"], "exp");
    assert_eq!(a, b);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn other_cues_equal_what_they_must() {
    let dir = scratch("cues");
    let out = dir.join("c.npy");
    let n = 36;
    let view = [0.4, -0.3, 0.87];
    let blobs = demo_blobs([n; 3]);
    // Every point of the plain views: the identities below are the cues' own, and the band
    // (which leaves out what the tolerance allows) only serves plain views.
    let (j, plain) = phantom(n, view, &out, &["--band=full"]);
    assert_eq!(j["cue"]["cue"], "none");
    let (w, h) = side(&j);
    let cam = camera(n, view, w, h);

    // Taylor order 0 is the plain projection.
    let (j, t0) = phantom(n, view, &out, &["--cue=taylor:0", "--extinction=0.2"]);
    assert_eq!(j["cue"]["taylor_order"], 0);
    let e = rel_l2(&t0, &plain);
    println!("taylor:0 vs plain: {e:.2e}");
    assert!(e <= 1e-6, "{e:e}");
    // R = 0 is plain too, for the exponential and Taylor cues (not for the paper's route: its
    // truncated B is not a delta even at R = 0, see below).
    for cue in ["exp", "taylor:4"] {
        let cued = format!("--cue={cue}");
        let (_, z) = phantom(n, view, &out, &[&cued, "--extinction=0", "--band=full"]);
        let e = rel_l2(&z, &plain);
        assert!(e <= 1e-6, "{cue} at R = 0: {e:e}");
    }

    // Each blob's linear-cue image is its plain image times the weight at its centre's depth.
    let linear_exact = |a: f64, b: f64| {
        let mut total = vec![0.0f32; w * h];
        let mut one = vec![0.0f32; w * h];
        for blob in &blobs {
            closed_form_image(std::slice::from_ref(blob), &cam, 0.0, &mut one).unwrap();
            let t: f64 = (0..3).map(|d| blob.centre[d] * cam.dir[d]).sum();
            for (o, v) in total.iter_mut().zip(&one) {
                *o += (*v as f64 * (a + b * t)) as f32;
            }
        }
        total
    };
    let (j, lin) = phantom(n, view, &out, &["--cue=linear", "--extinction=0.02"]);
    assert_eq!(j["cue"]["linear"], serde_json::json!([1.0, -0.02]));
    let e = rel_l2(&lin, &linear_exact(1.0, -0.02));
    println!("linear 1 - R t: {e:.2e}");
    assert!(e <= 1e-3, "{e:e}");
    let (_, lin) = phantom(n, view, &out, &["--cue=linear", "--linear=0.5,0.03"]);
    let e = rel_l2(&lin, &linear_exact(0.5, 0.03));
    println!("linear 0.5 + 0.03 t: {e:.2e}");
    assert!(e <= 1e-3, "{e:e}");

    // The paper's route approximates the same exp(-R t) image; Taylor order 8 nearly so.
    let r = 0.08;
    let mut exact = vec![0.0f32; w * h];
    closed_form_image(&blobs, &cam, r, &mut exact).unwrap();
    let (j, paper) = phantom(
        n,
        view,
        &out,
        &["--cue=exp-paper", &format!("--extinction={r}")],
    );
    assert_eq!(j["cue"]["widths"], serde_json::json!([16, 16, 16]));
    assert!(j["cue"]["estimate_note"].is_string());
    let paper_err = rel_l2(&paper, &exact);
    let (_, ours) = phantom(n, view, &out, &[&format!("--extinction={r}")]);
    let ours_err = rel_l2(&ours, &exact);
    println!(
        "R N = {:.2}: exp-paper (16 taps) {paper_err:.2e}, exp {ours_err:.2e}",
        r * n as f64
    );
    // The paper's route is the baseline: it sees the cue, but far less accurately.
    assert!(paper_err < 0.5, "{paper_err:e}");
    assert!(ours_err < paper_err / 10.0, "{ours_err:e} vs {paper_err:e}");
    let (_, taylor) = phantom(
        n,
        view,
        &out,
        &["--cue=taylor:8", &format!("--extinction={r}")],
    );
    let e = rel_l2(&taylor, &exact);
    println!("taylor:8, R N = {:.2}: {e:.2e}", r * n as f64);
    assert!(e <= 1e-2, "{e:e}");

    // Shading with no diffuse term is the unshaded image times the ambient weight.
    let (j, lit) = phantom(
        n,
        view,
        &out,
        &["--light=1,1,0", "--ambient=0.7", "--diffuse=0"],
    );
    assert_eq!(j["cue"]["light"]["ambient"], 0.7);
    let scaled: Vec<f32> = plain.iter().map(|v| v * 0.7).collect();
    assert!(rel_l2(&lit, &scaled) <= 1e-6);
    let (_, lit) = phantom(n, view, &out, &["--light=1,1,0"]);
    assert!(
        rel_l2(&lit, &scaled) > 1e-2,
        "the diffuse term changes the image"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn normalise_divides_by_the_opacity() {
    let dir = scratch("normalise");
    let out = dir.join("n.npy");
    let n = 32;
    let view = [0.2, 0.5, 1.0];
    let r = 0.1;
    let (j, cued) = phantom(n, view, &out, &[&format!("--extinction={r}")]);
    let (jn, norm) = phantom(
        n,
        view,
        &out,
        &[&format!("--extinction={r}"), "--normalise"],
    );
    assert_eq!(jn["cue"]["normalised"], true);
    let (w, h) = side(&j);
    let cam = camera(n, view, w, h);
    let mut want = cued.clone();
    fvr_core::cue::paper_normalise(&cam, [n; 3], r, &mut want).unwrap();
    assert!(rel_l2(&norm, &want) <= 1e-6);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn equal_channels_give_one_spectrum_and_grey_rgb() {
    let dir = scratch("tf-grey");
    let tf = dir.join("grey.tf");
    // Colour 0.5 everywhere, opacity = the value on [0, 10]: emission 0.5 v.
    std::fs::write(&tf, "# grey\n0 0.5 0.5 0.5 0\n10, 0.5, 0.5, 0.5, 10\n").unwrap();
    let grey = dir.join("g.npy");
    let rgb = dir.join("c.npy");
    let view = [0.3, 1.0, 0.55];
    for extra in [vec![], vec!["--extinction=0.05"]] {
        let (_, plain) = phantom(24, view, &grey, &extra);
        let mut args = vec![
            "render".to_string(),
            "--phantom=blobs:24".into(),
            format!("--view={}", arg_vec(view)),
            format!("--tf={}", tf.display()),
            "--json".into(),
            format!("--out={}", rgb.display()),
        ];
        args.extend(extra.iter().map(|x| x.to_string()));
        let j = fvr(&args).json();
        assert_eq!(j["colour"]["mode"], "rgb");
        assert_eq!(j["colour"]["spectra_prepared"], 1);
        assert_eq!(
            j["colour"]["channel_spectrum"],
            serde_json::json!([0, 0, 0])
        );
        assert_eq!(j["memory"]["spectra"], 1);
        assert_eq!(j["output"]["channels"], 3);
        let (w, h, img) = read_rgb(&rgb);
        assert_eq!(w * h, plain.len());
        let want: Vec<f32> = plain.iter().map(|v| 0.5 * v).collect();
        for c in 0..3 {
            let e = rel_l2(&channel(&img, c), &want);
            assert!(e <= 1e-6, "channel {c}: {e:e}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn colour_transfer_functions_and_rgb_outputs() {
    let dir = scratch("tf-rgb");
    let tf = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/blobs.tf");
    let npy = dir.join("c.npy");
    let png = dir.join("c.png");
    let base = [
        "render".to_string(),
        "--phantom=blobs:24".into(),
        "--view=0,0,1".into(),
        format!("--tf={}", tf.display()),
        "--json".into(),
    ];
    let run = |out: &Path, extra: &[&str]| {
        let mut a = base.to_vec();
        a.push(format!("--out={}", out.display()));
        a.extend(extra.iter().map(|x| x.to_string()));
        fvr(&a).json()
    };
    let j = run(&npy, &["--size=30x20"]);
    assert_eq!(j["colour"]["spectra_prepared"], 3);
    assert_eq!(j["memory"]["spectra"], 3);
    let (w, h, img) = read_rgb(&npy);
    assert_eq!((w, h, img.len()), (30, 20, 30 * 20 * 3));
    // Emission is colour x opacity: the phantom's blobs are mostly blue at their rims.
    let sums: Vec<f64> = (0..3)
        .map(|c| channel(&img, c).iter().map(|&v| v as f64).sum())
        .collect();
    assert!(sums.iter().all(|&s| s > 0.0), "{sums:?}");
    // PNG: 8 and 16 bit RGB, one tone map across the channels.
    for bits in ["8", "16"] {
        let j = run(&png, &["--size=30x20", &format!("--bits={bits}")]);
        let (pw, ph, b, px) = read_png_rgb(&png);
        assert_eq!((pw, ph, b.to_string().as_str()), (30, 20, bits));
        let win = &j["output"]["window"];
        let (lo, hi) = (win[0].as_f64().unwrap(), win[1].as_f64().unwrap());
        let max = if bits == "8" { 255.0 } else { 65535.0 };
        for (&v, &p) in img.iter().zip(&px) {
            let want = (((v as f64 - lo) / (hi - lo)).clamp(0.0, 1.0) * max + 0.5) as u16;
            assert!(p.abs_diff(want) <= 1, "{v} -> {p}, want {want}");
        }
        assert_eq!(px.iter().max().copied(), Some(max as u16));
    }
    // Text report names the spectra.
    let r = fvr([
        "render",
        "--phantom=blobs:16",
        "--view=0,0,1",
        &format!("--tf={}", tf.display()),
        &format!("--out={}", png.display()),
    ]);
    r.ok();
    assert!(r.stderr.contains("3 spectra prepared"), "{}", r.stderr);
    assert!(r.stderr.contains("RGB PNG"), "{}", r.stderr);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Pixels well inside both the sphere's disc and the plane's rectangle.
fn overlap(scene: &SpherePlane, cam: &Camera) -> Vec<usize> {
    let w = cam.size.width;
    (0..w * cam.size.height)
        .filter(|&i| {
            let b = cam.pixel(i / w, i % w);
            let (dx, dy) = (b[0] - scene.sphere_centre[0], b[1] - scene.sphere_centre[1]);
            (dx * dx + dy * dy).sqrt() < scene.sphere_radius - 2.0
                && (b[0] - scene.plane_centre[0]).abs() < scene.plane_half[0] - 2.0
                && (b[1] - scene.plane_centre[1]).abs() < scene.plane_half[1] - 2.0
        })
        .collect()
}

#[test]
fn sphere_plane_occlusion_flips_with_the_view() {
    let dir = scratch("sphere-plane");
    let out = dir.join("sp.npy");
    let n = 48;
    let r = 6.0 / n as f64;
    let geometry = SpherePlane::new(n);
    let mut ratio = Vec::new();
    for z in ["1", "-1"] {
        let j = fvr(s(&[
            "render",
            &format!("--scene=sphere-plane:{n}"),
            &format!("--view=0,0,{z}"),
            &format!("--extinction={r}"),
            "--json",
            &format!("--out={}", out.display()),
        ]))
        .json();
        assert_eq!(j["colour"]["spectra_prepared"], 2);
        assert_eq!(
            j["colour"]["channel_spectrum"],
            serde_json::json!([0, null, 1])
        );
        assert_eq!(j["input"]["format"], "scene");
        let (w, h, img) = read_rgb(&out);
        assert_eq!((w, h), (n, n));
        let dir_z: f64 = z.parse().unwrap();
        let cam = Camera::new(
            &View::along([0.0, 0.0, dir_z]),
            ImageSize {
                width: w,
                height: h,
            },
            [n; 3],
        )
        .unwrap();
        let region = overlap(&geometry, &cam);
        assert!(region.len() > 50, "{}", region.len());
        let red: f64 = region.iter().map(|&i| img[3 * i] as f64).sum();
        let green: f64 = region.iter().map(|&i| img[3 * i + 1] as f64).sum();
        let blue: f64 = region.iter().map(|&i| img[3 * i + 2] as f64).sum();
        assert_eq!(green, 0.0);
        ratio.push(blue / red);
    }
    println!(
        "blue/red in the overlap: +z {:.3}, -z {:.3}",
        ratio[0], ratio[1]
    );
    // Along +z the plane is in front: blue dominates; along -z the sphere is: red does.
    assert!(ratio[0] > 1.5, "{}", ratio[0]);
    assert!(ratio[1] < 1.0 / 1.5, "{}", ratio[1]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn molecule_scene_in_cpk_colours() {
    let dir = scratch("molecule");
    let out = dir.join("m.npy");
    let pdb = shared("1hpv.pdb");
    let j = fvr(s(&[
        "render",
        &format!("--scene=molecule:{}", pdb.display()),
        "--view=1,1,0",
        "--extinction=0.05",
        "--json",
        &format!("--out={}", out.display()),
    ]))
    .json();
    assert_eq!(j["input"]["dims"], serde_json::json!([58, 50, 67]));
    assert_eq!(j["colour"]["spectra_prepared"], 3);
    let (_, _, img) = read_rgb(&out);
    // Carbon (grey) dominates a protein: every channel carries most of the light, red most
    // (oxygen), then blue (nitrogen), then green.
    let sums: Vec<f64> = (0..3)
        .map(|c| channel(&img, c).iter().map(|&v| v as f64).sum())
        .collect();
    println!("R G B sums: {sums:?}");
    assert!(sums[0] > sums[2] && sums[2] > sums[1] && sums[1] > 0.3 * sums[0]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn turntable_renders_cued_colour_frames() {
    let dir = scratch("turn-colour");
    let frames = dir.join("f");
    let apng = dir.join("t.png");
    let j = fvr(s(&[
        "turntable",
        "--scene=sphere-plane:24",
        "--frames=3",
        "--extinction=0.2",
        "--json",
        &format!("--out-dir={}", frames.display()),
        &format!("--apng={}", apng.display()),
    ]))
    .json();
    assert_eq!(j["cue"]["cue"], "exp");
    assert_eq!(j["colour"]["spectra_prepared"], 2);
    assert_eq!(listing(&frames).len(), 3);
    let (_, _, _, px) = read_png_rgb(&frames.join("frame_000.png"));
    assert!(px.iter().any(|&p| p > 0));
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&apng).unwrap()));
    let r = dec.read_info().unwrap();
    assert_eq!(r.info().color_type, png::ColorType::Rgb);
    assert_eq!(r.info().animation_control.unwrap().num_frames, 3);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Turntable frames are rendered in batches (fvr-simd's `render_batch`, each view whole on one
/// thread): every frame, colour and cued, is the PNG `fvr render` writes for its view with the
/// same tone map, sample for sample, on one and two threads and on the core backend.
#[test]
fn turntable_frames_are_the_renders_of_their_views() {
    let dir = scratch("turn-batch");
    for (k, engine) in [["--threads=2"], ["--threads=1"], ["--backend=core"]]
        .iter()
        .enumerate()
    {
        let frames = dir.join(format!("f{k}"));
        let common = [
            "--scene=sphere-plane:24",
            "--extinction=0.2",
            "--size=30x26",
            "--window=0,20",
            "--bits=16",
            engine[0],
        ];
        let mut args = vec![
            "turntable".to_string(),
            "--frames=11".into(),
            "--json".into(),
            format!("--out-dir={}", frames.display()),
        ];
        args.extend(common.iter().map(|a| a.to_string()));
        let j = fvr(&args).json();
        let views = j["views"].as_array().unwrap();
        assert_eq!(views.len(), 11);
        let up = arg_vec(vec3(&j["up_hint"]));
        let names = listing(&frames);
        assert_eq!(names.len(), 11);
        for (i, v) in views.iter().enumerate() {
            let out = dir.join(format!("r{k}-{i}.png"));
            let mut args = vec![
                "render".to_string(),
                format!("--view={}", arg_vec(vec3(v))),
                format!("--up={up}"),
                format!("--out={}", out.display()),
            ];
            args.extend(common.iter().map(|a| a.to_string()));
            fvr(&args).ok();
            let want = read_png_rgb(&out);
            let got = read_png_rgb(&frames.join(&names[i]));
            assert_eq!((got.0, got.1, got.2), (30, 26, 16));
            assert!(
                want.3.iter().any(|&p| p > 0),
                "{engine:?} frame {i} is black"
            );
            assert!(got == want, "{engine:?} frame {i} differs from its render");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// One bad invocation: exit 2, one line on stderr, no output file, nothing left behind.
fn refused(dir: &Path, args: &[String], out: &Path, expect: &str) {
    let before = listing(dir);
    let r = fvr(args);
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
fn bad_cue_and_colour_options_exit_2_with_one_line() {
    let dir = scratch("bad-cues");
    let out = dir.join("o.npy");
    let o = format!("--out={}", out.display());
    let bad_tf = dir.join("bad.tf");
    std::fs::write(&bad_tf, "0 0 0 0 0\n1 1 1 1\n").unwrap();
    let black_tf = dir.join("black.tf");
    std::fs::write(&black_tf, "0 1 1 1 0\n1 0 0 0 5\n").unwrap();
    let p = "--phantom=blobs:16";
    let v = "--view=0,0,1";
    let cases: Vec<(Vec<String>, &str)> = vec![
        (s(&["render", p, v, "--extinction=-1", &o]), "negative"),
        (s(&["render", p, v, "--extinction", "-1", &o]), "negative"),
        (s(&["render", p, v, "--extinction=nan", &o]), "not finite"),
        (s(&["render", p, v, "--extinction=inf", &o]), "not finite"),
        (s(&["render", p, v, "--extinction=-inf", &o]), "not finite"),
        (
            s(&["render", p, v, "--extinction=lots", &o]),
            "not a number",
        ),
        (
            s(&["render", p, v, "--cue=exp", &o]),
            "--cue exp needs --extinction",
        ),
        (
            s(&["render", p, v, "--cue=exp-paper", &o]),
            "needs --extinction",
        ),
        (
            s(&["render", p, v, "--cue=taylor:3", &o]),
            "needs --extinction",
        ),
        (
            s(&["render", p, v, "--cue=taylor:9", "--extinction=0.1", &o]),
            "0 to 8",
        ),
        (s(&["render", p, v, "--cue=quadratic", &o]), "exp-paper"),
        (
            s(&["render", p, v, "--cue=none", "--extinction=0.1", &o]),
            "no effect",
        ),
        (s(&["render", p, v, "--cue=linear", &o]), "--linear"),
        (
            s(&[
                "render",
                p,
                v,
                "--cue=linear",
                "--linear=1,2",
                "--extinction=0.1",
                &o,
            ]),
            "not both",
        ),
        (
            s(&["render", p, v, "--linear=1,0.1", &o]),
            "--linear applies",
        ),
        (
            s(&["render", p, v, "--linear=1", "--cue=linear", &o]),
            "two numbers",
        ),
        (
            s(&["render", p, v, "--paper-width=8", "--extinction=0.1", &o]),
            "--paper-width applies",
        ),
        (
            s(&[
                "render",
                p,
                v,
                "--cue=exp-paper",
                "--paper-width=17",
                "--extinction=0.1",
                &o,
            ]),
            "1 to 16",
        ),
        (s(&["render", p, v, "--normalise", &o]), "R > 0"),
        (
            s(&["render", p, v, "--normalise", "--extinction=0", &o]),
            "R > 0",
        ),
        (
            s(&[
                "render",
                p,
                v,
                "--normalise",
                "--cue=linear",
                "--extinction=0.1",
                &o,
            ]),
            "R > 0",
        ),
        (
            s(&["render", p, v, "--light=0,0,0", &o]),
            "light direction is zero",
        ),
        (s(&["render", p, v, "--ambient=0.5", &o]), "--light"),
        (
            s(&["render", p, v, "--light=1,0,0", "--diffuse=nan", &o]),
            "finite",
        ),
        (
            s(&["render", p, v, "--extinction=3", &o]),
            "too strong an exponential cue",
        ),
        (s(&["render", p, v, "--tf=missing.tf", &o]), "cannot read"),
        (
            s(&["render", p, v, &format!("--tf={}", bad_tf.display()), &o]),
            "line 2",
        ),
        (
            s(&["render", p, v, &format!("--tf={}", black_tf.display()), &o]),
            "black",
        ),
        (
            s(&[
                "render",
                "--scene=sphere-plane:16",
                v,
                &format!("--tf={}", bad_tf.display()),
                &o,
            ]),
            "own colours",
        ),
        (s(&["render", "--scene=sphere-plane:4", v, &o]), "8 to 512"),
        (s(&["render", "--scene=cube", v, &o]), "sphere-plane"),
        (
            s(&["render", "--scene=sphere-plane", "--spacing=1,1,2", v, &o]),
            "cubic voxels",
        ),
        (
            s(&["render", "--scene=molecule:missing.pdb", v, &o]),
            "cannot read",
        ),
        (
            s(&[
                "turntable",
                "--scene=sphere-plane:16",
                "--frames=2",
                &format!("--gif={}/t.gif", dir.display()),
            ]),
            "a GIF is grey",
        ),
        (
            s(&[
                "turntable",
                p,
                "--frames=2",
                "--cue=exp",
                &format!("--out-dir={}/f", dir.display()),
            ]),
            "needs --extinction",
        ),
        (
            s(&["demo", &format!("{}/d", dir.display()), "--n=4"]),
            "8 to 256",
        ),
        (
            s(&["demo", &format!("{}/d", dir.display()), "--pdb=missing.pdb"]),
            "cannot read",
        ),
        (
            s(&["demo", &format!("{}/no/d", dir.display())]),
            "does not exist",
        ),
    ];
    for (args, expect) in &cases {
        refused(&dir, args, &out, expect);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn demo_writes_every_file_it_lists() {
    let dir = scratch("demo");
    let demo = dir.join("out");
    let r = fvr(s(&[
        "demo",
        demo.to_str().unwrap(),
        "--n=24",
        "--pdb-resolution=2",
        "--json",
    ]));
    let j = r.json();
    let files: Vec<String> = j["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap().to_string())
        .collect();
    // 6 cases x (PNG + 2 npy) + index.md, and nothing else.
    assert_eq!(files.len(), 19);
    let mut names: Vec<String> = files
        .iter()
        .map(|f| {
            Path::new(f)
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    names.sort();
    assert_eq!(listing(&demo), names);
    // Every file the index links to exists.
    let index = std::fs::read_to_string(demo.join("index.md")).unwrap();
    let mut links = 0;
    for part in index.split("](").skip(1) {
        let target = &part[..part.find(')').unwrap()];
        assert!(demo.join(target).is_file(), "index.md links to {target}");
        links += 1;
    }
    assert!(links >= 18, "{links} links");
    for c in j["cases"].as_array().unwrap() {
        let name = c["name"].as_str().unwrap();
        let png = demo.join(c["png"].as_str().unwrap());
        let (pw, ph, _, _) = read_png_rgb(&png);
        let side = c["image_size"][0].as_u64().unwrap() as usize;
        let zoom = c["zoom"].as_u64().unwrap() as usize;
        assert_eq!((pw, ph), ((2 * side + 2) * zoom, side * zoom), "{name}");
        // The Fourier image and the ray caster's agree (the file and the report).
        let (_, _, f) = read_rgb(&demo.join(c["fourier_npy"].as_str().unwrap()));
        let (_, _, sp) = read_rgb(&demo.join(c["raycast_npy"].as_str().unwrap()));
        let d = rel_l2(&f, &sp);
        let reported = c["relative_l2"].as_f64().unwrap();
        println!("{name}: Fourier vs ray caster {d:.2e}");
        assert!(
            (d - reported).abs() <= 1e-6 + 1e-3 * reported,
            "{d} vs {reported}"
        );
        assert!(d < 5e-3, "{name}: {d:e}");
        assert!(index.contains(name));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
