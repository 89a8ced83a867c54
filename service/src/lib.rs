//! tactbench-service: the coordinator and the Parquet sink.
//!
//! - [`coordinator`]: sweeps, leases, deduplication, buffering, flushes (no bus code);
//! - [`sink`]: the runs and scenes tables as hive-partitioned, atomically written Parquet;
//! - [`store`]: `sweep.toml` and `manifest.json` per sweep, and resuming after a restart;
//! - [`server`]: the coordinator on a Zenoh router session.
//!
//! The service never sees a planner: jobs go out as scene specs and planner spec strings,
//! and come back as rows.

pub mod coordinator;
pub mod server;
pub mod sink;
pub mod store;
