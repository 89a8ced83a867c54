//! tactbench-service: the coordinator (sweep expansion, leasing, failure handling,
//! progress) and the Parquet sink.
//!
//! EMPTY ON PURPOSE: this crate is a placeholder until the sweeps-over-Zenoh issue
//! (issue 3) lands. Nothing depends on it yet.
