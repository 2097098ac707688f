//! fvr-simd: the stages of fvr-core with SIMD and threads.
