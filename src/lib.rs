//! Workspace root: owns the integration tests in `tests/` and the criterion benchmarks in `benches/`.
