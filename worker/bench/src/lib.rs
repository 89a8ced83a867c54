//! The benchmarks of the planning core live in `benches/planners.rs` (`cargo bench -p
//! tactbench-worker-bench`); this library is empty. The package exists so that the test
//! build (`cargo test --workspace`) does not compile criterion.
