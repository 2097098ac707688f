//! Physical proportions: a ball sampled on anisotropic voxels must render round.

mod common;

use common::*;

/// A soft ball of radius `r` (physical units) at the centre of a volume of `dims` voxels of
/// `spacing`, written as NRRD.
fn ball_nrrd(dims: [usize; 3], spacing: [f64; 3], r: f64) -> Vec<u8> {
    let mut data = Vec::new();
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let p = [x, y, z].map(|i| i as f64);
                let d2: f64 = (0..3)
                    .map(|a| ((p[a] - (dims[a] as f64 - 1.0) / 2.0) * spacing[a]).powi(2))
                    .sum();
                let v = profile(d2.sqrt(), r);
                data.extend((v as f32).to_le_bytes());
            }
        }
    }
    nrrd("float", dims, spacing, "raw", &data)
}

/// The ball's density at distance `d` from its centre: 100 inside, a soft edge 1.5 wide.
fn profile(d: f64, r: f64) -> f64 {
    100.0 / (1.0 + ((d - r) / 1.5).exp())
}

/// The second moment of the ball's projection along any in-plane axis: `<d^2> / 3` over the
/// ball's density (R^2/5 for a hard ball).
fn projected_moment(r: f64) -> f64 {
    let (mut m4, mut m2) = (0.0, 0.0);
    let step = 1e-3;
    for i in 0..(3.0 * r / step) as usize {
        let d = (i as f64 + 0.5) * step;
        m4 += profile(d, r) * d.powi(4);
        m2 += profile(d, r) * d * d;
    }
    m4 / m2 / 3.0
}

/// The image's second moments about its centroid, as the eigenvalues of the 2x2 covariance
/// (in pixels squared), larger first.
fn moments(w: usize, h: usize, img: &[f32]) -> (f64, f64) {
    let (mut s, mut su, mut sv) = (0.0, 0.0, 0.0);
    for r in 0..h {
        for c in 0..w {
            let m = img[r * w + c].max(0.0) as f64;
            s += m;
            su += m * c as f64;
            sv += m * r as f64;
        }
    }
    let (cu, cv) = (su / s, sv / s);
    let (mut uu, mut vv, mut uv) = (0.0, 0.0, 0.0);
    for r in 0..h {
        for c in 0..w {
            let m = img[r * w + c].max(0.0) as f64;
            let (du, dv) = (c as f64 - cu, r as f64 - cv);
            uu += m * du * du;
            vv += m * dv * dv;
            uv += m * du * dv;
        }
    }
    let (uu, vv, uv) = (uu / s, vv / s, uv / s);
    let mean = 0.5 * (uu + vv);
    let dev = (0.25 * (uu - vv).powi(2) + uv * uv).sqrt();
    (mean + dev, mean - dev)
}

#[test]
fn a_ball_on_anisotropic_voxels_renders_round() {
    let dir = scratch("ball");
    let input = dir.join("ball.nrrd");
    let r = 12.0;
    std::fs::write(&input, ball_nrrd([48, 48, 24], [1.0, 1.0, 2.0], r)).unwrap();
    // The projection of a ball has the same second moments along every axis.
    let expected = projected_moment(r);
    for view in ["1,0,0", "0,1,0", "1,0.5,0.7", "0.2,-1,0.9"] {
        let out = dir.join("b.npy");
        let j = fvr([
            "render",
            input.to_str().unwrap(),
            &format!("--view={view}"),
            "--json",
            &format!("--out={}", out.display()),
        ])
        .json();
        assert_eq!(j["input"]["rendered_dims"], serde_json::json!([48, 48, 48]));
        assert_eq!(j["input"]["pixel"], 1.0);
        let (w, h, img) = read_image(&out);
        let (a, b) = moments(w, h, &img);
        println!("view {view}: moments {a:.3}, {b:.3} (ball: {expected:.3})");
        assert!(a / b < 1.002, "view {view}: not round, {a} vs {b}");
        // And one pixel is one physical unit.
        assert!((a / expected - 1.0).abs() < 0.01 && (b / expected - 1.0).abs() < 0.01);
    }
    // The check can fail: in voxel units the ball is squashed to half along z.
    let out = dir.join("flat.npy");
    fvr([
        "render",
        input.to_str().unwrap(),
        "--view=1,0,0",
        "--spacing=ignore",
        "-q",
        &format!("--out={}", out.display()),
    ])
    .ok();
    let (w, h, img) = read_image(&out);
    let (a, b) = moments(w, h, &img);
    println!("--spacing ignore: moments {a:.3}, {b:.3}");
    assert!(a / b > 3.5, "{a} {b}");
    // A spacing given on the command line wins over the file's.
    let j = fvr([
        "render",
        input.to_str().unwrap(),
        "--view=1,0,0",
        "--spacing=1,1,3",
        "--json",
        &format!("--out={}", out.display()),
    ])
    .json();
    assert_eq!(j["input"]["rendered_dims"], serde_json::json!([48, 48, 72]));
    assert_eq!(j["input"]["spacing_from"], "command line");
    std::fs::remove_dir_all(&dir).unwrap();
}
