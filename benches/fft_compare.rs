//! The FFT choice, measured: microfft (fvr-core's), rustfft (run-time AVX dispatch) and the
//! vertical f32x8 FFT of fvr-simd, on the two transforms fvr needs (one thread each unless
//! named `_t2`):
//!
//! - `c2r_2d_256`: the image stage's inverse 2D FFT, complex-to-real of a (L/2+1) x L half
//!   plane, L = 256: column inverse FFTs (strided) then one complex-to-real row FFT per row.
//! - `columns_256`: the strided column pass alone (129 columns of length 256).
//! - `rows_256`: 256 contiguous complex lines of length 128 (the c2r rows' inner FFT).
//! - `prepare_256`: the 3D prepare, r2c of the zero-padded 256^3 grid of a 128^3 volume,
//!   pruned; fvr-core (microfft, gather blocks of 8 lines) vs fvr-simd with the z pass on
//!   rustfft (gather blocks of 8 lines) or on the vertical FFT.
//! - `threads`: fork/join of a parallel region, std::thread::scope vs a persistent rayon pool:
//!   empty, and with two ~0.5 ms halves (do they overlap on a shared machine?).
//!
//! `cargo bench --bench fft_compare`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use fvr_core::{Background, Plan, PlanRequest};
use fvr_simd::prepare::StridedEngine;
use fvr_simd::rfft::RealLine;
use fvr_simd::vfft::{put_row, row_vectors, Direction, VPlan};
use num_complex::Complex32;
use rustfft::FftPlanner;
use std::hint::black_box;
use std::time::Duration;
use wide::f32x8;

const L: usize = 256;

fn half_plane() -> Vec<Complex32> {
    let cols = L / 2 + 1;
    (0..L * cols)
        .map(|i| {
            let t = i as f32;
            Complex32::new((t * 0.37).sin(), (t * 0.11).cos())
        })
        .collect()
}

/// Columns by gather / transform / scatter in blocks of 8, with `f` transforming one
/// contiguous block of lines.
fn columns_gathered(
    data: &mut [Complex32],
    cols: usize,
    lines: &mut [Complex32],
    f: &mut dyn FnMut(&mut [Complex32]),
) {
    let mut c = 0;
    while c < cols {
        let b = 8.min(cols - c);
        for r in 0..L {
            for i in 0..b {
                lines[i * L + r] = data[r * cols + c + i];
            }
        }
        f(&mut lines[..b * L]);
        for r in 0..L {
            for i in 0..b {
                data[r * cols + c + i] = lines[i * L + r];
            }
        }
        c += b;
    }
}

fn ffts(c: &mut Criterion) {
    let cols = L / 2 + 1;
    let input = half_plane();
    let mut planner = FftPlanner::<f32>::new();
    let inv_col = planner.plan_fft_inverse(L);
    let inv_row = RealLine::new(L, true, &mut planner);
    let mut scratch = vec![
        Complex32::new(0.0, 0.0);
        inv_col.get_inplace_scratch_len().max(inv_row.scratch_len())
    ];
    let mut lines = vec![Complex32::new(0.0, 0.0); 8 * L];
    let mut core_tw = vec![Complex32::new(0.0, 0.0); L / 2];
    fvr_core::fft::twiddles(L, &mut core_tw);
    let vplan = VPlan::new(L, Direction::Inverse).unwrap();
    let v = row_vectors(cols);
    let mut va = vec![f32x8::ZERO; L * v];
    let mut vb = vec![f32x8::ZERO; L * v];
    let mut out = vec![0.0f32; L * L];
    let mut packed = vec![Complex32::new(0.0, 0.0); L / 2];
    let mut data = input.clone();

    let mut g = c.benchmark_group("columns_256");
    g.bench_function("microfft", |b| {
        b.iter(|| {
            columns_gathered(&mut data, cols, &mut lines, &mut |blk| {
                for l in blk.chunks_mut(L) {
                    fvr_core::fft::inverse(l).unwrap();
                }
            })
        })
    });
    g.bench_function("rustfft", |b| {
        b.iter(|| {
            columns_gathered(&mut data, cols, &mut lines, &mut |blk| {
                inv_col.process_with_scratch(blk, &mut scratch)
            })
        })
    });
    for r in 0..L {
        put_row(&mut va[r * v..][..v], &input[r * cols..][..cols]);
    }
    g.bench_function("vertical_f32x8", |b| {
        b.iter(|| vplan.run(black_box(&mut va), &mut vb, v, L))
    });
    g.finish();

    let mut g = c.benchmark_group("rows_256");
    let mut rows: Vec<Complex32> = input[..L * (L / 2)].to_vec();
    let fwd_row = planner.plan_fft_forward(L / 2);
    g.bench_function("microfft", |b| {
        b.iter(|| {
            for l in rows.chunks_mut(L / 2) {
                fvr_core::fft::forward(l).unwrap();
            }
        })
    });
    g.bench_function("rustfft", |b| {
        b.iter(|| fwd_row.process_with_scratch(black_box(&mut rows), &mut scratch))
    });
    g.finish();

    let mut g = c.benchmark_group("c2r_2d_256");
    g.bench_function("microfft", |b| {
        b.iter(|| {
            data.copy_from_slice(&input);
            columns_gathered(&mut data, cols, &mut lines, &mut |blk| {
                for l in blk.chunks_mut(L) {
                    fvr_core::fft::inverse(l).unwrap();
                }
            });
            for (r, o) in out.chunks_mut(L).enumerate() {
                fvr_core::fft::real_inverse(&data[r * cols..][..cols], &core_tw, &mut packed)
                    .unwrap();
                o.copy_from_slice(bytemuck::cast_slice(&packed));
            }
        })
    });
    g.bench_function("rustfft", |b| {
        b.iter(|| {
            data.copy_from_slice(&input);
            columns_gathered(&mut data, cols, &mut lines, &mut |blk| {
                inv_col.process_with_scratch(blk, &mut scratch)
            });
            for (r, o) in out.chunks_mut(L).enumerate() {
                inv_row.tangle_inverse(&data[r * cols..][..cols], &mut packed);
                inv_row.transform(&mut packed, &mut scratch);
                o.copy_from_slice(bytemuck::cast_slice(&packed));
            }
        })
    });
    g.bench_function("vertical_f32x8+rustfft_rows", |b| {
        b.iter(|| {
            for r in 0..L {
                put_row(&mut va[r * v..][..v], &input[r * cols..][..cols]);
            }
            vplan.run(&mut va, &mut vb, v, L);
            for (r, o) in out.chunks_mut(L).enumerate() {
                let row: &[Complex32] = bytemuck::cast_slice(&va[r * v..][..v]);
                inv_row.tangle_inverse(&row[..cols], &mut packed);
                inv_row.transform(&mut packed, &mut scratch);
                o.copy_from_slice(bytemuck::cast_slice(&packed));
            }
        })
    });
    g.finish();
}

fn prepare_256(c: &mut Criterion) {
    let n = 128;
    let dims = [n, n, n];
    let mut volume = vec![0.0f32; n * n * n];
    fvr_core::phantom::sample(dims, &fvr_core::phantom::demo_blobs(dims), &mut volume).unwrap();
    let plan = Plan::new(dims, &PlanRequest::tolerance(1e-3)).unwrap();
    let mut g = c.benchmark_group("prepare_256");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(8));
    let mut spec = vec![Complex32::new(0.0, 0.0); plan.spectrum_len()];
    let mut scratch = vec![Complex32::new(0.0, 0.0); plan.prepare_scratch_len()];
    g.bench_function("core_microfft_t1", |b| {
        b.iter(|| {
            fvr_core::prepare(
                &plan,
                black_box(&volume),
                Background::Value(0.0),
                &mut spec,
                &mut scratch,
            )
            .map(|_| ())
            .unwrap()
        })
    });
    let mut out = fvr_simd::SpectrumBuf::new(&plan);
    for t in [1, 2] {
        for (name, engine) in [
            ("z_rustfft_gather", StridedEngine::RustFftGather),
            ("z_vertical", StridedEngine::Vertical),
        ] {
            g.bench_function(
                BenchmarkId::new(format!("simd_{name}"), format!("t{t}")),
                |b| {
                    b.iter(|| {
                        fvr_simd::prepare::prepare_with_engine(
                            &plan,
                            black_box(&volume),
                            Background::Value(0.0),
                            t,
                            &mut out,
                            engine,
                        )
                        .unwrap()
                    })
                },
            );
        }
    }
    g.finish();
}

fn busy(n: u64) -> u64 {
    let mut x = 1u64;
    for i in 0..n {
        x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(i);
    }
    x
}

fn threads(c: &mut Criterion) {
    let mut g = c.benchmark_group("threads");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    // Empty fork/join: the fixed cost per parallel region.
    g.bench_function("empty/std_thread_scope", |b| {
        b.iter(|| {
            std::thread::scope(|s| {
                let h = s.spawn(|| black_box(1));
                black_box(2);
                h.join().unwrap_or(0)
            })
        })
    });
    g.bench_function("empty/rayon_in_place_scope", |b| {
        b.iter(|| {
            pool.in_place_scope(|s| {
                s.spawn(|_| {
                    black_box(1);
                });
                black_box(2);
            })
        })
    });
    // Two halves of ~0.5 ms each: do they overlap (a view's two shares)?
    let half = 6_000_000;
    g.bench_function("two_halves/one_thread", |b| {
        b.iter(|| black_box(busy(half)) ^ black_box(busy(half)))
    });
    g.bench_function("two_halves/std_thread_scope", |b| {
        b.iter(|| {
            std::thread::scope(|s| {
                let h = s.spawn(|| busy(half));
                busy(half) ^ h.join().unwrap_or(0)
            })
        })
    });
    g.bench_function("two_halves/rayon_in_place_scope", |b| {
        b.iter(|| {
            pool.in_place_scope(|s| {
                s.spawn(|_| {
                    black_box(busy(half));
                });
                black_box(busy(half));
            })
        })
    });
    g.finish();
}

criterion_group!(benches, ffts, prepare_256, threads);
criterion_main!(benches);
