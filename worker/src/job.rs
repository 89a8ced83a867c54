//! Running the jobs of a sweep: one job is a scene with all its planners
//! ([`execute`]); a lease is a range of job indices run in parallel on a rayon pool and
//! packed as Arrow IPC streams for the hand-in ([`run_lease`], [`pool_executor`]). The
//! bus is the caller's business: this module sees only plain data.

use crate::planners::{planner_from_spec, Planner};
use crate::robot::Limits;
use crate::run::{run_spec, JobKey};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;
use tactbench_bus::worker::{Executor, LeaseOutput};
use tactbench_schemas::messages::FailedJob;
use tactbench_schemas::sweep::Sweep;
use tactbench_schemas::{RunRecord, SceneRecord};
use tactbench_tables::{ipc, run_batch, run_schema, scene_batch, scene_schema, TableError};

/// The outcome of one job.
#[derive(Clone, Debug, PartialEq)]
pub struct JobOutput {
    /// The scene row; absent when the scene could not be built.
    pub scene: Option<SceneRecord>,
    pub runs: Vec<RunRecord>,
    /// Why the job failed as a whole (scene generation, unknown planner), if it did.
    pub error: Option<String>,
}

/// The planners of a sweep, built once per lease.
pub fn sweep_planners(sweep: &Sweep) -> Result<Vec<Box<dyn Planner>>, String> {
    sweep
        .planners
        .iter()
        .map(|s| planner_from_spec(s).map_err(|e| e.to_string()))
        .collect()
}

/// Runs job `index` of `sweep`; a scene that cannot be built or an unknown planner fails
/// the job as a whole with its message.
pub fn execute(
    sweep: &Sweep,
    index: u64,
    planners: &Result<Vec<Box<dyn Planner>>, String>,
    worker: &str,
    host: &str,
) -> JobOutput {
    let failed = |error: String| JobOutput {
        scene: None,
        runs: Vec::new(),
        error: Some(error),
    };
    let Some(job) = sweep.job(index) else {
        return failed(format!("job {index} is not part of sweep {}", sweep.name));
    };
    let planners = match planners {
        Ok(p) => p,
        Err(e) => return failed(e.clone()),
    };
    let limits = Limits {
        max_moves: sweep.limits.moves,
        max_seconds: sweep.limits.seconds,
    };
    let key = JobKey {
        sweep: sweep.name.clone(),
        job_id: job.job_id,
        point: job.point,
        trial: job.trial,
    };
    match run_spec(&job.scene, planners, limits, false, &key) {
        Err(e) => failed(e.to_string()),
        Ok(run) => JobOutput {
            scene: Some(run.scene),
            runs: run
                .runs
                .into_iter()
                .map(|r| {
                    let mut record = r.record;
                    record.worker = worker.to_string();
                    record.host = host.to_string();
                    record
                })
                .collect(),
            error: None,
        },
    }
}

/// Runs jobs `start..end` of a sweep in parallel (on the current rayon pool), in job
/// order, and packs them for a hand-in.
pub fn run_lease(sweep: &Sweep, start: u64, end: u64, worker: &str, host: &str) -> LeaseOutput {
    let planners = sweep_planners(sweep);
    let timed: Vec<(JobOutput, u64)> = (start..end)
        .into_par_iter()
        .map(|index| {
            let started = Instant::now();
            let output = execute(sweep, index, &planners, worker, host);
            (output, started.elapsed().as_nanos() as u64)
        })
        .collect();
    let busy_ns = timed.iter().map(|(_, ns)| ns).sum();
    let outputs: Vec<JobOutput> = timed.into_iter().map(|(o, _)| o).collect();
    pack(start, &outputs, busy_ns).expect("batches of valid rows always encode")
}

/// Packs the outputs of jobs `start..` into the two IPC streams of a hand-in, one record
/// batch per dim.
pub fn pack(start: u64, outputs: &[JobOutput], busy_ns: u64) -> Result<LeaseOutput, TableError> {
    let mut failed = Vec::new();
    let mut runs: BTreeMap<u32, Vec<&RunRecord>> = BTreeMap::new();
    let mut scenes: BTreeMap<u32, Vec<&SceneRecord>> = BTreeMap::new();
    for (offset, output) in outputs.iter().enumerate() {
        if let (None, Some(error)) = (&output.scene, &output.error) {
            failed.push(FailedJob {
                job: start + offset as u64,
                error: error.clone(),
            });
        }
        for run in &output.runs {
            runs.entry(run.dim).or_default().push(run);
        }
        if let Some(scene) = &output.scene {
            scenes.entry(scene.dim).or_default().push(scene);
        }
    }
    let run_batches = runs
        .values()
        .map(|rows| run_batch(rows))
        .collect::<Result<Vec<_>, _>>()?;
    let scene_batches = scenes
        .values()
        .map(|rows| scene_batch(rows))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(LeaseOutput {
        busy_ns,
        failed,
        runs: ipc::encode(&run_schema(), &run_batches)?,
        runs_dims: runs.keys().copied().collect(),
        scenes: ipc::encode(&scene_schema(), &scene_batches)?,
        scenes_dims: scenes.keys().copied().collect(),
    })
}

/// The executor a bus worker runs: the jobs of a lease in parallel on a rayon pool of
/// `threads`, each row stamped with `worker` and `host`.
pub fn pool_executor(
    threads: usize,
    worker: String,
    host: String,
) -> Result<Executor, rayon::ThreadPoolBuildError> {
    let pool = Arc::new(
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .build()?,
    );
    Ok(Arc::new(move |sweep: &Sweep, start: u64, end: u64| {
        pool.install(|| run_lease(sweep, start, end, &worker, &host))
    }))
}

/// This machine's host name (the `host` column).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .ok()
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "unknown-host".into())
}
