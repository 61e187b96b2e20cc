//! Criterion benchmarks of pm_core live in `benches/`; this crate has no library code.
