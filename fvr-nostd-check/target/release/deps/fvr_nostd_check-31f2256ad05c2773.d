/work/main/fvr-nostd-check/target/release/deps/fvr_nostd_check-31f2256ad05c2773.d: src/main.rs

/work/main/fvr-nostd-check/target/release/deps/fvr_nostd_check-31f2256ad05c2773: src/main.rs

src/main.rs:
