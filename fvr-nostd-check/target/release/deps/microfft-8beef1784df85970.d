/work/main/fvr-nostd-check/target/release/deps/microfft-8beef1784df85970.d: /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/lib.rs /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/complex.rs /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/inverse.rs /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/real.rs /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/impls/cfft.rs /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/impls/ifft.rs /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/impls/rfft.rs /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/tables.rs

/work/main/fvr-nostd-check/target/release/deps/libmicrofft-8beef1784df85970.rmeta: /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/lib.rs /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/complex.rs /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/inverse.rs /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/real.rs /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/impls/cfft.rs /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/impls/ifft.rs /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/impls/rfft.rs /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/tables.rs

/root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/lib.rs:
/root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/complex.rs:
/root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/inverse.rs:
/root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/real.rs:
/root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/impls/cfft.rs:
/root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/impls/ifft.rs:
/root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/impls/rfft.rs:
/root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/microfft-0.6.0/src/tables.rs:
