//! Running one job of a sweep: the scene of an [`Assignment`] with all its planners,
//! into a [`JobResult`] (plain data; the bus is the caller's business).

use crate::planners::{planner_from_spec, Planner};
use crate::robot::Limits;
use crate::run::{run_spec, JobKey};
use tactbench_schemas::messages::{Assignment, JobResult};

/// Runs a job; a scene that cannot be built or an unknown planner fails the job as a
/// whole with its message.
pub fn execute(job: &Assignment, worker: &str, host: &str) -> JobResult {
    let failed = |error: String| JobResult {
        sweep: job.sweep.clone(),
        job_id: job.job_id.clone(),
        scene: None,
        runs: Vec::new(),
        error: Some(error),
    };
    let planners: Result<Vec<Box<dyn Planner>>, String> = job
        .planners
        .iter()
        .map(|s| planner_from_spec(s).map_err(|e| e.to_string()))
        .collect();
    let planners = match planners {
        Ok(p) => p,
        Err(e) => return failed(e),
    };
    let limits = Limits {
        max_moves: job.limits.moves,
        max_seconds: job.limits.seconds,
    };
    let key = JobKey {
        sweep: job.sweep.clone(),
        job_id: job.job_id.clone(),
        point: job.point,
        trial: job.trial,
    };
    match run_spec(&job.scene, &planners, limits, false, &key) {
        Err(e) => failed(e.to_string()),
        Ok(run) => JobResult {
            sweep: job.sweep.clone(),
            job_id: job.job_id.clone(),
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

/// The executor a bus worker runs: jobs in parallel on a rayon pool of `threads`, each
/// row stamped with `worker` and `host`.
pub fn pool_executor(
    threads: usize,
    worker: String,
    host: String,
) -> Result<tactbench_bus::worker::Executor, rayon::ThreadPoolBuildError> {
    use rayon::prelude::*;
    let pool = std::sync::Arc::new(
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .build()?,
    );
    Ok(std::sync::Arc::new(move |jobs: Vec<Assignment>| {
        pool.install(|| {
            jobs.par_iter()
                .map(|job| execute(job, &worker, &host))
                .collect()
        })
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
