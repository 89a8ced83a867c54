//! tactbench-service: the coordinator and the Parquet sink.
//!
//! - [`audit`]: a secret sample of handed-in scenes built again and compared;
//! - [`coordinator`]: sweeps, range leases sized to the job time, deduplication,
//!   buffering, flushes, compaction (no bus code);
//! - [`flush`]: buffered batches written and committed sweep by sweep, each rolled back
//!   alone on failure;
//! - [`jobset`]: the done bitset of a sweep;
//! - [`metrics`]: counters in the Prometheus text format, served on `--metrics`;
//! - [`sink`]: the runs and scenes tables as hive-partitioned, atomically written Parquet,
//!   and their compaction;
//! - [`store`]: `sweep.toml` and `manifest.json` per sweep, and resuming after a restart;
//! - [`secret`]: the coordinator's secret: lease MACs and the choice of verified jobs;
//! - [`server`]: the coordinator as the state of the bus's serve loop;
//! - [`users`]: the `--users` file (names, roles, passwords);
//! - `validate`: what a hand-in must be before anything of it is kept.
//!
//! The service never runs a planner (it reads their descriptions, and rebuilds sampled
//! scenes for audits): jobs go out as ranges of a sweep that workers expand
//! themselves, and come back as Arrow record batches.

pub mod audit;
pub mod coordinator;
pub mod error;
pub mod flush;
pub mod jobset;
pub mod maps;
pub mod metrics;
pub mod secret;
pub mod server;
pub mod sink;
pub mod store;
pub mod users;
mod validate;
mod verify;
