/work/main/fvr-nostd-check/target/release/deps/fvr_core-33112ddc610d4e11.d: /work/main/fvr-core/src/lib.rs /work/main/fvr-core/src/camera.rs /work/main/fvr-core/src/cue.rs /work/main/fvr-core/src/error.rs /work/main/fvr-core/src/fft.rs /work/main/fvr-core/src/fixed/mod.rs /work/main/fvr-core/src/fixed/fft.rs /work/main/fvr-core/src/fixed/q.rs /work/main/fvr-core/src/fixed/tables.rs /work/main/fvr-core/src/image.rs /work/main/fvr-core/src/kernel/mod.rs /work/main/fvr-core/src/kernel/deapod.rs /work/main/fvr-core/src/kernel/jet.rs /work/main/fvr-core/src/kernel/least_squares.rs /work/main/fvr-core/src/kernel/pswf.rs /work/main/fvr-core/src/kernel/quadrature.rs /work/main/fvr-core/src/kernel/table.rs /work/main/fvr-core/src/kernel/view.rs /work/main/fvr-core/src/phantom.rs /work/main/fvr-core/src/plan.rs /work/main/fvr-core/src/prepare.rs /work/main/fvr-core/src/render.rs /work/main/fvr-core/src/slice.rs /work/main/fvr-core/src/spectrum.rs

/work/main/fvr-nostd-check/target/release/deps/libfvr_core-33112ddc610d4e11.rlib: /work/main/fvr-core/src/lib.rs /work/main/fvr-core/src/camera.rs /work/main/fvr-core/src/cue.rs /work/main/fvr-core/src/error.rs /work/main/fvr-core/src/fft.rs /work/main/fvr-core/src/fixed/mod.rs /work/main/fvr-core/src/fixed/fft.rs /work/main/fvr-core/src/fixed/q.rs /work/main/fvr-core/src/fixed/tables.rs /work/main/fvr-core/src/image.rs /work/main/fvr-core/src/kernel/mod.rs /work/main/fvr-core/src/kernel/deapod.rs /work/main/fvr-core/src/kernel/jet.rs /work/main/fvr-core/src/kernel/least_squares.rs /work/main/fvr-core/src/kernel/pswf.rs /work/main/fvr-core/src/kernel/quadrature.rs /work/main/fvr-core/src/kernel/table.rs /work/main/fvr-core/src/kernel/view.rs /work/main/fvr-core/src/phantom.rs /work/main/fvr-core/src/plan.rs /work/main/fvr-core/src/prepare.rs /work/main/fvr-core/src/render.rs /work/main/fvr-core/src/slice.rs /work/main/fvr-core/src/spectrum.rs

/work/main/fvr-nostd-check/target/release/deps/libfvr_core-33112ddc610d4e11.rmeta: /work/main/fvr-core/src/lib.rs /work/main/fvr-core/src/camera.rs /work/main/fvr-core/src/cue.rs /work/main/fvr-core/src/error.rs /work/main/fvr-core/src/fft.rs /work/main/fvr-core/src/fixed/mod.rs /work/main/fvr-core/src/fixed/fft.rs /work/main/fvr-core/src/fixed/q.rs /work/main/fvr-core/src/fixed/tables.rs /work/main/fvr-core/src/image.rs /work/main/fvr-core/src/kernel/mod.rs /work/main/fvr-core/src/kernel/deapod.rs /work/main/fvr-core/src/kernel/jet.rs /work/main/fvr-core/src/kernel/least_squares.rs /work/main/fvr-core/src/kernel/pswf.rs /work/main/fvr-core/src/kernel/quadrature.rs /work/main/fvr-core/src/kernel/table.rs /work/main/fvr-core/src/kernel/view.rs /work/main/fvr-core/src/phantom.rs /work/main/fvr-core/src/plan.rs /work/main/fvr-core/src/prepare.rs /work/main/fvr-core/src/render.rs /work/main/fvr-core/src/slice.rs /work/main/fvr-core/src/spectrum.rs

/work/main/fvr-core/src/lib.rs:
/work/main/fvr-core/src/camera.rs:
/work/main/fvr-core/src/cue.rs:
/work/main/fvr-core/src/error.rs:
/work/main/fvr-core/src/fft.rs:
/work/main/fvr-core/src/fixed/mod.rs:
/work/main/fvr-core/src/fixed/fft.rs:
/work/main/fvr-core/src/fixed/q.rs:
/work/main/fvr-core/src/fixed/tables.rs:
/work/main/fvr-core/src/image.rs:
/work/main/fvr-core/src/kernel/mod.rs:
/work/main/fvr-core/src/kernel/deapod.rs:
/work/main/fvr-core/src/kernel/jet.rs:
/work/main/fvr-core/src/kernel/least_squares.rs:
/work/main/fvr-core/src/kernel/pswf.rs:
/work/main/fvr-core/src/kernel/quadrature.rs:
/work/main/fvr-core/src/kernel/table.rs:
/work/main/fvr-core/src/kernel/view.rs:
/work/main/fvr-core/src/phantom.rs:
/work/main/fvr-core/src/plan.rs:
/work/main/fvr-core/src/prepare.rs:
/work/main/fvr-core/src/render.rs:
/work/main/fvr-core/src/slice.rs:
/work/main/fvr-core/src/spectrum.rs:
