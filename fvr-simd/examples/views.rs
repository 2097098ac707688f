//! Per-view cost over the bench's Fibonacci views, split into slice and image stage, with the
//! view's direction, the fraction of points taking the general (non-fast) path and the number
//! of distinct 64-byte spectrum lines the view's loads touch:
//! `cargo run --release -p fvr-simd --example views -- N EPS THREADS [PASSES] [VIEWS] [ONLY]`.
//! Every render is cold as in `fvr bench` (the other views ran in between); per view the
//! minimum over `PASSES` passes. With `ONLY`, that one view's slice alone is repeated `PASSES`
//! times (warm: its footprint stays in cache when it fits L2); `DIR=x,y,z` replaces the views by
//! `View::along` that direction; `BAND=full` renders every slice point (default: the band of
//! `fvr_core::band`, from the envelope recorded after prepare).
use fvr_core::phantom::{demo_blobs, sample};
use fvr_core::{Background, Camera, ImageSize, Plan, PlanRequest, View};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(128);
    let eps: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3e-4);
    let threads: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let reps: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(5);
    let k: usize = args.get(5).and_then(|s| s.parse().ok()).unwrap_or(64);
    let only: Option<usize> = args.get(6).and_then(|s| s.parse().ok());
    let dims = [n, n, n];
    let mut volume = vec![0.0f32; n * n * n];
    sample(dims, &demo_blobs(dims), &mut volume).unwrap();
    let plan = Plan::new(dims, &PlanRequest::tolerance(eps)).unwrap();
    let t = Instant::now();
    let mut spec = fvr_simd::SpectrumBuf::new(&plan);
    let alloc = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    fvr_simd::prepare_into(&plan, &volume, Background::Value(0.0), threads, &mut spec).unwrap();
    println!(
        "spectrum storage {alloc:.1} ms, first prepare {:.1} ms",
        t.elapsed().as_secs_f64() * 1e3
    );
    let t = Instant::now();
    if std::env::var("BAND").map_or(true, |b| b != "full") {
        spec.record_envelope(threads);
    }
    println!("envelope {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
    let size = ImageSize {
        width: n,
        height: n,
    };
    let mut r = fvr_simd::Renderer::new(&spec, threads).unwrap();
    let mut img = vec![0.0f32; n * n];
    // The bench's views (fvr-cli's `fibonacci_views`).
    let mut views: Vec<View> = (0..k).map(|i| View::fibonacci(i, k)).collect();
    if let Ok(d) = std::env::var("DIR") {
        let d: Vec<f64> = d.split(',').map(|x| x.parse().unwrap()).collect();
        views = vec![View::along([d[0], d[1], d[2]])];
    }
    if let Some(i) = only {
        let cam = Camera::new(&views[i], size, dims).unwrap();
        let t = Instant::now();
        for _ in 0..reps {
            r.bench_slice(&cam).unwrap();
        }
        println!(
            "view {i}: slice {:.3} ms per run",
            t.elapsed().as_secs_f64() * 1e3 / reps as f64
        );
        return;
    }
    let s = spec.spectrum().unwrap();
    let setup = fvr_simd::slice::Setup::new(&s);
    let data: &[f32] = bytemuck::cast_slice(s.data());
    let cams: Vec<Camera> = views
        .iter()
        .map(|v| Camera::new(v, size, dims).unwrap())
        .collect();
    // Warm-up (plans the FFTs), then `reps` passes over all views in bench order: every render
    // is cold (the other views ran since this one's last render), as in `fvr bench`. Per view,
    // the minimum over the passes (robust to a busy moment); the slice stage alone is timed in
    // separate passes the same way, with each thread's share.
    r.render(&views[0], size, &mut img).unwrap();
    let k = views.len();
    let mut view_ms = vec![f64::INFINITY; k];
    let mut slice_ms = vec![f64::INFINITY; k];
    let mut image_ms = vec![f64::INFINITY; k];
    let mut shares = vec![Vec::new(); k];
    for _ in 0..reps {
        for (i, v) in views.iter().enumerate() {
            let t = Instant::now();
            r.render(v, size, &mut img).unwrap();
            view_ms[i] = view_ms[i].min(t.elapsed().as_secs_f64() * 1e3);
        }
        for (i, cam) in cams.iter().enumerate() {
            let t = Instant::now();
            r.bench_slice(cam).unwrap();
            let ms = t.elapsed().as_secs_f64() * 1e3;
            if ms < slice_ms[i] {
                slice_ms[i] = ms;
                shares[i] = r
                    .bench_busy()
                    .iter()
                    .map(|b| b[0] * 1e3)
                    .collect::<Vec<_>>();
            }
            r.bench_save();
            r.bench_restore();
            let t = Instant::now();
            r.bench_image(cam, &mut img).unwrap();
            image_ms[i] = image_ms[i].min(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    println!(
        "view  dir(x y z)              right(x y z)            up(x y z)             general%  lines(k) view_ms slice_ms image_ms slice_share_ms/thread"
    );
    for (i, cam) in cams.iter().enumerate() {
        // General-path fraction over the half slice (columns 0..=Lu/2, rows 0..=Lv).
        let (lu, lv) = (cam.lu, cam.lv);
        let mut general = 0usize;
        let mut total = 0usize;
        let mut pair = [fvr_simd::slice::FastTaps::default(); 2];
        // Distinct 64-byte lines the view's loads touch (each tap row read as the fast path
        // reads it: the 2w floats of its taps, `slice::x_window`).
        let mut seen = vec![0u64; (data.len() * 4 / 64) / 64 + 2];
        let mut lines = 0usize;
        let mut taps = fvr_simd::slice::PointTaps {
            direct: fvr_simd::slice::Part::<f32>::empty(),
            mirrored: fvr_simd::slice::Part::<f32>::empty(),
        };
        let addr0 = data.as_ptr() as usize;
        for ib in 0..=lv {
            let sv = fvr_core::slice::row_frequency(ib, lv) as f64 / lv as f64;
            for a in 0..=lu / 2 {
                let su = a as f64 / lu as f64;
                let kf = [0, 1, 2].map(|d| su * cam.right[d] + sv * cam.up[d]);
                setup.point(kf, &mut taps);
                for part in [&taps.direct, &taps.mirrored] {
                    if part.x_len == 0 {
                        continue;
                    }
                    let x0 = part.x_index[..part.x_len].iter().min().unwrap();
                    for iz in 0..part.z_len {
                        for iy in 0..part.y_len {
                            let f0 = 2 * x0 + part.y_offset[iy] + part.z_offset[iz];
                            let b0 = addr0 + 4 * f0;
                            for l in (b0 / 64)..(b0 + 8 * setup.widths()[0]).div_ceil(64) {
                                let l = l - addr0 / 64;
                                if l / 64 < seen.len() && seen[l / 64] & (1 << (l % 64)) == 0 {
                                    seen[l / 64] |= 1 << (l % 64);
                                    lines += 1;
                                }
                            }
                        }
                    }
                }
            }
        }
        for ib in 0..=lv {
            let sv = fvr_core::slice::row_frequency(ib, lv) as f64 / lv as f64;
            for a in 0..=lu / 2 {
                let su = a as f64 / lu as f64;
                let kf = [0, 1, 2].map(|d| su * cam.right[d] + sv * cam.up[d]);
                total += 1;
                macro_rules! entries {
                    ($v:ty, $n:tt, $ny:tt, $nz:tt, $nv:tt) => {
                        setup.fast_entries::<$v, $n, $ny, $nz>(data, kf, &mut pair)
                    };
                }
                let entries = fvr_simd::plain_fast_path!(setup.widths(), entries, 0);
                if entries == 0 {
                    general += 1;
                }
            }
        }
        let f = |a: [f64; 3]| format!("{:6.3} {:6.3} {:6.3}", a[0], a[1], a[2]);
        let sh: Vec<String> = shares[i].iter().map(|x| format!("{x:.3}")).collect();
        println!(
            "{i:4}  {}   {}   {}   {:6.2}   {:7.1}  {:7.3} {:7.3} {:7.3}  {}",
            f(cam.dir),
            f(cam.right),
            f(cam.up),
            100.0 * general as f64 / total as f64,
            lines as f64 / 1e3,
            view_ms[i],
            slice_ms[i],
            image_ms[i],
            sh.join("/")
        );
    }
    // The same views as one batch (each view whole on one thread): wall time per view, the
    // minimum over the passes.
    let frames: Vec<fvr_core::Frame> = views
        .iter()
        .map(|v| fvr_core::Frame::plain(*v, size))
        .collect();
    let mut batch_images = vec![vec![0.0f32; n * n]; k];
    let mut batch_ms = f64::INFINITY;
    for _ in 0..reps {
        let mut refs: Vec<&mut [f32]> = batch_images.iter_mut().map(|i| &mut i[..]).collect();
        let t = Instant::now();
        r.render_batch(&frames, &mut refs).unwrap();
        batch_ms = batch_ms.min(t.elapsed().as_secs_f64() * 1e3 / k as f64);
    }
    println!("batch of {k} views on {threads} threads: {batch_ms:.3} ms per view");
    for (name, v) in [
        ("view", &view_ms),
        ("slice", &slice_ms),
        ("image", &image_ms),
    ] {
        let mut v = v.clone();
        v.sort_by(f64::total_cmp);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        println!(
            "{name} (cold, min over {reps} passes): min {:.3} median {:.3} mean {:.3} max {:.3}",
            v[0],
            v[v.len() / 2],
            mean,
            v[v.len() - 1]
        );
    }
}
