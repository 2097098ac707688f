/work/main/fvr-nostd-check/target/release/deps/fvr_nostd_check-c929cd6ce160c975.d: src/main.rs Cargo.toml

/work/main/fvr-nostd-check/target/release/deps/libfvr_nostd_check-c929cd6ce160c975.rmeta: src/main.rs Cargo.toml

src/main.rs:
Cargo.toml:

# env-dep:CLIPPY_ARGS=-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__
# env-dep:CLIPPY_CONF_DIR
