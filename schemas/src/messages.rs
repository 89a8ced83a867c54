//! Messages on the bus (see `schemas/PROTOCOL.md`). Every message is JSON with a `v`
//! field, the protocol version; a peer answers a version it does not know with an error
//! and drops the message.

use crate::record::{RunRecord, SceneRecord};
use crate::sweep::SweepLimits;
use crate::SceneSpec;
use serde::{Deserialize, Serialize};

/// The protocol version this build speaks.
pub const PROTOCOL_VERSION: u32 = 1;

/// Checks the `v` field of a raw message before it is decoded as a whole.
pub fn check_version(payload: &[u8]) -> Result<(), String> {
    #[derive(Deserialize)]
    struct Versioned {
        v: u32,
    }
    match serde_json::from_slice::<Versioned>(payload) {
        Ok(Versioned { v }) if v == PROTOCOL_VERSION => Ok(()),
        Ok(Versioned { v }) => Err(format!(
            "protocol version {v} is not known here (this peer speaks {PROTOCOL_VERSION})"
        )),
        Err(e) => Err(format!("malformed message: {e}")),
    }
}

/// Decodes a message after checking its version.
pub fn decode<T: for<'de> Deserialize<'de>>(payload: &[u8]) -> Result<T, String> {
    check_version(payload)?;
    serde_json::from_slice(payload).map_err(|e| format!("malformed message: {e}"))
}

/// Encodes a message (the `v` field is part of every message struct).
pub fn encode<T: Serialize>(message: &T) -> Vec<u8> {
    serde_json::to_vec(message).expect("messages always serialise")
}

/// Worker → coordinator (`<prefix>/jobs/next`): give me up to `capacity` jobs.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct WorkRequest {
    pub v: u32,
    pub worker: String,
    pub host: String,
    pub capacity: u32,
}

/// One job as handed to a worker.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Assignment {
    pub sweep: String,
    pub job_id: String,
    pub point: u32,
    pub trial: u32,
    pub scene: SceneSpec,
    pub planners: Vec<String>,
    pub limits: SweepLimits,
}

/// Coordinator → worker: the jobs leased to it, and for how long.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct WorkReply {
    pub v: u32,
    pub jobs: Vec<Assignment>,
    pub lease_ms: u64,
}

/// The outcome of one job.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct JobResult {
    pub sweep: String,
    pub job_id: String,
    /// The scene row; absent when the scene could not be built.
    pub scene: Option<SceneRecord>,
    pub runs: Vec<RunRecord>,
    /// Why the job failed as a whole (scene generation), if it did.
    pub error: Option<String>,
}

/// Worker → coordinator (`<prefix>/results/submit`): finished jobs.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ResultBatch {
    pub v: u32,
    pub worker: String,
    pub results: Vec<JobResult>,
}

/// Coordinator → worker: these jobs are durable (or were already, and were dropped).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ResultAck {
    pub v: u32,
    pub stored: Vec<String>,
    pub duplicates: Vec<String>,
}

/// Client → coordinator (`<prefix>/sweeps/submit`): a sweep file as text.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SubmitRequest {
    pub v: u32,
    pub toml: String,
}

/// Client → coordinator (`<prefix>/sweeps/cancel`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CancelRequest {
    pub v: u32,
    pub sweep: String,
}

/// State of a sweep.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SweepState {
    Running,
    Completed,
    Cancelled,
}

/// Progress of one sweep: replies to status queries and the `<prefix>/progress/<name>`
/// publications.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SweepStatus {
    pub v: u32,
    pub sweep: String,
    pub state: SweepState,
    pub total_jobs: u64,
    pub done_jobs: u64,
    pub leased_jobs: u64,
    pub failed_runs: u64,
    pub runs_per_second: f64,
    pub elapsed_seconds: f64,
    pub workers: Vec<String>,
}

/// Reply of `<prefix>/sweeps/status` and `<prefix>/sweeps/submit`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct StatusReply {
    pub v: u32,
    pub sweeps: Vec<SweepStatus>,
}

/// Reply of `<prefix>/workers/list`: live workers and what they did.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct WorkerInfo {
    pub worker: String,
    pub host: String,
    pub leased_jobs: u64,
    pub done_jobs: u64,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct WorkersReply {
    pub v: u32,
    pub workers: Vec<WorkerInfo>,
}

/// An error reply, on any key.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ErrorReply {
    pub v: u32,
    /// `empty` (no job now), `version`, `malformed`, `invalid`, `unknown_sweep`.
    pub code: String,
    pub message: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_versions_and_garbage_are_refused() {
        assert!(check_version(br#"{"v":1}"#).is_ok());
        assert!(check_version(br#"{"v":2,"x":1}"#)
            .unwrap_err()
            .contains("version 2"));
        assert!(check_version(b"\xff\x00")
            .unwrap_err()
            .contains("malformed"));
        assert!(decode::<WorkRequest>(br#"{"v":1,"worker":"w"}"#)
            .unwrap_err()
            .contains("malformed"));
    }
}
