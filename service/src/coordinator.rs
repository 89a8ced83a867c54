//! The coordinator's state: sweeps, leases, deduplication, buffering and flushes. No bus
//! code here; `server` drives it from Zenoh queries.
//!
//! Jobs are expanded lazily: each sweep keeps a cursor over job indices plus a requeue of
//! jobs whose lease ended. Workers get jobs round-robin across running sweeps, so several
//! sweeps progress together. Results are buffered and flushed to Parquet every
//! `flush_rows` rows or `flush_interval`; a result counts as stored (and may be
//! acknowledged) only after the flush that wrote it has committed its manifest.

use crate::sink::write_flush;
use crate::store::{self, save_manifest, save_sweep_text, unix_now, Manifest};
use anyhow::Result;
use std::collections::{BTreeMap, HashMap, HashSet, VecDeque};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tactbench_schemas::messages::{
    Assignment, JobResult, SweepState, SweepStatus, WorkerInfo, PROTOCOL_VERSION,
};
use tactbench_schemas::sweep::Sweep;
use tactbench_schemas::{RunRecord, SceneRecord, Status};

/// How the coordinator runs.
#[derive(Clone, Debug)]
pub struct Settings {
    pub results: PathBuf,
    pub flush_rows: usize,
    pub flush_interval: Duration,
    pub lease: Duration,
}

impl Settings {
    pub fn new(results: PathBuf) -> Self {
        Settings {
            results,
            flush_rows: 50_000,
            flush_interval: Duration::from_millis(250),
            lease: Duration::from_secs(300),
        }
    }
}

struct Lease {
    worker: String,
    deadline: Instant,
}

/// One sweep under this coordinator.
struct Active {
    sweep: Sweep,
    manifest: Manifest,
    done: Vec<u64>,
    pending: HashSet<u64>,
    leased: HashMap<u64, Lease>,
    requeue: VecDeque<u64>,
    cursor: u64,
    runs: Vec<RunRecord>,
    scenes: Vec<SceneRecord>,
    buffered_jobs: Vec<u64>,
    buffered_since: Option<Instant>,
    buffered_failed: u64,
    buffered_failed_jobs: Vec<(String, String)>,
    started: Instant,
    runs_this_session: u64,
    seconds_before: f64,
}

impl Active {
    fn new(sweep: Sweep, manifest: Manifest) -> Self {
        let words = sweep.jobs().div_ceil(64) as usize;
        let seconds_before = manifest.running_seconds;
        Active {
            sweep,
            manifest,
            done: vec![0; words],
            pending: HashSet::new(),
            leased: HashMap::new(),
            requeue: VecDeque::new(),
            cursor: 0,
            runs: Vec::new(),
            scenes: Vec::new(),
            buffered_jobs: Vec::new(),
            buffered_since: None,
            buffered_failed: 0,
            buffered_failed_jobs: Vec::new(),
            started: Instant::now(),
            runs_this_session: 0,
            seconds_before,
        }
    }

    fn is_done(&self, job: u64) -> bool {
        self.done[(job / 64) as usize] >> (job % 64) & 1 == 1
    }

    fn mark_done(&mut self, job: u64) {
        self.done[(job / 64) as usize] |= 1 << (job % 64);
    }

    fn running(&self) -> bool {
        self.manifest.state == SweepState::Running
    }

    /// The next job to hand out: a requeued one, else the next fresh one.
    fn next_job(&mut self) -> Option<u64> {
        while let Some(job) = self.requeue.pop_front() {
            if !self.is_done(job) && !self.pending.contains(&job) && !self.leased.contains_key(&job)
            {
                return Some(job);
            }
        }
        while self.cursor < self.sweep.jobs() {
            let job = self.cursor;
            self.cursor += 1;
            if !self.is_done(job) && !self.pending.contains(&job) && !self.leased.contains_key(&job)
            {
                return Some(job);
            }
        }
        None
    }

    fn status(&self) -> SweepStatus {
        let elapsed = self.started.elapsed().as_secs_f64();
        let mut workers: Vec<String> = self.leased.values().map(|l| l.worker.clone()).collect();
        workers.sort();
        workers.dedup();
        SweepStatus {
            v: PROTOCOL_VERSION,
            sweep: self.sweep.name.clone(),
            state: self.manifest.state,
            total_jobs: self.manifest.total_jobs,
            done_jobs: self.manifest.done_jobs,
            leased_jobs: self.leased.len() as u64,
            failed_runs: self.manifest.failed_runs,
            runs_per_second: if elapsed > 0.0 {
                self.runs_this_session as f64 / elapsed
            } else {
                0.0
            },
            elapsed_seconds: self.seconds_before + elapsed,
            workers,
        }
    }
}

/// What happened to the results of a batch.
#[derive(Debug, Default, PartialEq)]
pub struct Accepted {
    /// Buffered now; durable after the next flush.
    pub stored: Vec<String>,
    /// Already durable or buffered, or not part of any known sweep: dropped.
    pub duplicates: Vec<String>,
    /// Whether some of these jobs are buffered but not yet durable (the ack must wait
    /// for the next flush).
    pub wait_for_flush: bool,
}

#[derive(Default)]
struct WorkerStats {
    host: String,
    done: u64,
}

/// The coordinator.
pub struct Coordinator {
    settings: Settings,
    sweeps: BTreeMap<String, Active>,
    turn: usize,
    workers: BTreeMap<String, WorkerStats>,
}

/// Planner specs are checked by the client against the worker's registry; the coordinator
/// never sees a planner, so it accepts every spec that parses.
fn any_planner(_: &str) -> Result<(), String> {
    Ok(())
}

impl Coordinator {
    /// Opens the results folder and resumes every sweep found there.
    pub fn open(settings: Settings) -> Result<Self> {
        let mut sweeps = BTreeMap::new();
        for stored in store::load_all(&settings.results)? {
            let sweep = Sweep::parse(&stored.toml, &any_planner)
                .map_err(|e| anyhow::anyhow!("stored sweep {}: {e}", stored.manifest.name))?;
            let mut active = Active::new(sweep, stored.manifest);
            let failed: Vec<String> = active.manifest.failed_jobs.keys().cloned().collect();
            let mut done = 0;
            for id in stored.done.iter().chain(&failed) {
                if let Some(job) = active.sweep.job_index(id) {
                    if !active.is_done(job) {
                        active.mark_done(job);
                        done += 1;
                    }
                }
            }
            active.manifest.done_jobs = done;
            sweeps.insert(active.sweep.name.clone(), active);
        }
        Ok(Coordinator {
            settings,
            sweeps,
            turn: 0,
            workers: BTreeMap::new(),
        })
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Accepts a sweep file. Submitting the same text again is a no-op that returns its
    /// status; a different sweep under an existing name is refused.
    pub fn submit(&mut self, toml: &str) -> Result<SweepStatus, String> {
        let sweep = Sweep::parse(toml, &any_planner).map_err(|e| e.to_string())?;
        if let Some(existing) = self.sweeps.get(&sweep.name) {
            return if existing.sweep == sweep {
                Ok(existing.status())
            } else {
                Err(format!(
                    "a different sweep named {:?} already exists in {}; choose another name",
                    sweep.name,
                    self.settings.results.display()
                ))
            };
        }
        let manifest = Manifest::new(&sweep.name, sweep.jobs());
        save_sweep_text(&self.settings.results, &sweep.name, toml).map_err(|e| format!("{e:#}"))?;
        save_manifest(&self.settings.results, &manifest).map_err(|e| format!("{e:#}"))?;
        let active = Active::new(sweep, manifest);
        let status = active.status();
        self.sweeps.insert(status.sweep.clone(), active);
        Ok(status)
    }

    /// Leases up to `capacity` jobs to a worker, taking turns across running sweeps.
    pub fn lease(&mut self, worker: &str, host: &str, capacity: u32) -> Vec<Assignment> {
        self.workers.entry(worker.to_string()).or_default().host = host.to_string();
        let names: Vec<String> = self
            .sweeps
            .iter()
            .filter(|(_, a)| a.running())
            .map(|(n, _)| n.clone())
            .collect();
        let mut out = Vec::new();
        let mut idle = 0;
        while out.len() < capacity as usize && idle < names.len() {
            let name = &names[self.turn % names.len()];
            self.turn = self.turn.wrapping_add(1);
            let active = self.sweeps.get_mut(name).expect("listed");
            match active.next_job() {
                Some(job) => {
                    idle = 0;
                    let spec = active.sweep.job(job).expect("index below jobs()");
                    active.leased.insert(
                        job,
                        Lease {
                            worker: worker.to_string(),
                            deadline: Instant::now() + self.settings.lease,
                        },
                    );
                    out.push(Assignment {
                        sweep: name.clone(),
                        job_id: spec.job_id,
                        point: spec.point,
                        trial: spec.trial,
                        scene: spec.scene,
                        planners: active.sweep.planners.clone(),
                        limits: active.sweep.limits,
                    });
                }
                None => idle += 1,
            }
        }
        out
    }

    /// Takes a batch of results into the buffer, dropping duplicates.
    pub fn accept(&mut self, worker: &str, results: Vec<JobResult>) -> Accepted {
        let mut accepted = Accepted::default();
        for result in results {
            let Some(active) = self.sweeps.get_mut(&result.sweep) else {
                accepted.duplicates.push(result.job_id);
                continue;
            };
            let Some(job) = active.sweep.job_index(&result.job_id) else {
                accepted.duplicates.push(result.job_id);
                continue;
            };
            if active.is_done(job) || active.pending.contains(&job) {
                accepted.wait_for_flush |= active.pending.contains(&job);
                accepted.duplicates.push(result.job_id);
                continue;
            }
            accepted.wait_for_flush = true;
            active.leased.remove(&job);
            active.pending.insert(job);
            active.buffered_jobs.push(job);
            active.buffered_since.get_or_insert_with(Instant::now);
            active.buffered_failed += result
                .runs
                .iter()
                .filter(|r| r.status == Status::Error)
                .count() as u64;
            let stats = self.workers.entry(worker.to_string()).or_default();
            stats.done += 1;
            let host = result
                .runs
                .first()
                .map(|r| r.host.clone())
                .unwrap_or_else(|| stats.host.clone());
            *active.manifest.hosts.entry(host).or_default() += 1;
            *active
                .manifest
                .workers
                .entry(worker.to_string())
                .or_default() += 1;
            if let (None, Some(error)) = (&result.scene, &result.error) {
                active
                    .buffered_failed_jobs
                    .push((result.job_id.clone(), error.clone()));
            }
            active.runs.extend(result.runs);
            active.scenes.extend(result.scene);
            accepted.stored.push(result.job_id);
        }
        accepted
    }

    /// Whether buffered results should be flushed now.
    pub fn flush_due(&self) -> bool {
        self.sweeps.values().any(|a| {
            a.runs.len() >= self.settings.flush_rows
                || a.buffered_since
                    .is_some_and(|t| t.elapsed() >= self.settings.flush_interval)
        })
    }

    /// Whether anything is buffered.
    pub fn has_buffered(&self) -> bool {
        self.sweeps.values().any(|a| !a.buffered_jobs.is_empty())
    }

    /// Writes every buffered result to Parquet and commits the manifests. After `Ok`,
    /// everything accepted so far is durable.
    pub fn flush(&mut self) -> Result<()> {
        for active in self.sweeps.values_mut() {
            if active.buffered_jobs.is_empty() {
                continue;
            }
            let sequence = active.manifest.committed_flush + 1;
            write_flush(
                &self.settings.results,
                &active.sweep.name,
                sequence,
                &active.runs,
                &active.scenes,
            )?;
            let mut manifest = active.manifest.clone();
            manifest.committed_flush = sequence;
            manifest.done_jobs += active.buffered_jobs.len() as u64;
            manifest.runs_rows += active.runs.len() as u64;
            manifest.scenes_rows += active.scenes.len() as u64;
            manifest.failed_runs += active.buffered_failed;
            manifest
                .failed_jobs
                .extend(active.buffered_failed_jobs.drain(..));
            manifest.running_seconds =
                active.seconds_before + active.started.elapsed().as_secs_f64();
            if manifest.done_jobs >= manifest.total_jobs {
                manifest.state = SweepState::Completed;
                manifest.finished_unix = Some(unix_now());
            }
            save_manifest(&self.settings.results, &manifest)?;
            active.manifest = manifest;
            active.runs_this_session += active.runs.len() as u64;
            for job in std::mem::take(&mut active.buffered_jobs) {
                active.pending.remove(&job);
                active.mark_done(job);
            }
            active.runs.clear();
            active.scenes.clear();
            active.buffered_since = None;
            active.buffered_failed = 0;
            if !active.running() {
                active.leased.clear();
            }
        }
        Ok(())
    }

    /// Hands the jobs of a worker that went away to others.
    pub fn worker_gone(&mut self, worker: &str) -> usize {
        self.requeue_leases(|lease| lease.worker == worker)
    }

    /// Hands out again the jobs whose lease has run out.
    pub fn expire_leases(&mut self) -> usize {
        let now = Instant::now();
        self.requeue_leases(|lease| lease.deadline <= now)
    }

    /// Ends the leases matching `ends` and queues their jobs first, in job order.
    fn requeue_leases(&mut self, ends: impl Fn(&Lease) -> bool) -> usize {
        let mut moved = 0;
        for active in self.sweeps.values_mut() {
            let mut jobs: Vec<u64> = active
                .leased
                .iter()
                .filter(|(_, l)| ends(l))
                .map(|(&j, _)| j)
                .collect();
            jobs.sort_unstable();
            for job in jobs {
                active.leased.remove(&job);
                active.requeue.push_back(job);
                moved += 1;
            }
        }
        moved
    }

    /// Stops handing out a sweep's jobs; what is already stored stays.
    pub fn cancel(&mut self, name: &str) -> Result<SweepStatus, String> {
        let active = self
            .sweeps
            .get_mut(name)
            .ok_or_else(|| format!("no sweep named {name:?}"))?;
        if active.running() {
            active.manifest.state = SweepState::Cancelled;
            active.manifest.finished_unix = Some(unix_now());
            active.leased.clear();
            active.requeue.clear();
            save_manifest(&self.settings.results, &active.manifest)
                .map_err(|e| format!("{e:#}"))?;
        }
        Ok(active.status())
    }

    /// Status of one sweep, or of all.
    pub fn status(&self, name: Option<&str>) -> Result<Vec<SweepStatus>, String> {
        match name {
            Some(n) => self
                .sweeps
                .get(n)
                .map(|a| vec![a.status()])
                .ok_or_else(|| format!("no sweep named {n:?}")),
            None => Ok(self.sweeps.values().map(Active::status).collect()),
        }
    }

    /// Workers seen, with leased and finished jobs.
    pub fn workers(&self, live: &[String]) -> Vec<WorkerInfo> {
        live.iter()
            .map(|w| {
                let stats = self.workers.get(w);
                WorkerInfo {
                    worker: w.clone(),
                    host: stats.map(|s| s.host.clone()).unwrap_or_default(),
                    leased_jobs: self
                        .sweeps
                        .values()
                        .map(|a| a.leased.values().filter(|l| &l.worker == w).count() as u64)
                        .sum(),
                    done_jobs: stats.map_or(0, |s| s.done),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tactbench_schemas::messages::JobResult;

    const SWEEP: &str = r#"
name = "unit"
seed = 1
trials = 3
planners = ["bfs"]
[[grid]]
dim = 2
side = 4
generator = ["empty", "uniform"]
"#;

    fn coordinator(tag: &str, lease: Duration) -> (Coordinator, PathBuf) {
        let dir = std::env::temp_dir().join(format!(
            "tactbench-coordinator-{tag}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        let mut settings = Settings::new(dir.clone());
        settings.lease = lease;
        (Coordinator::open(settings).unwrap(), dir)
    }

    fn result(job: &Assignment) -> JobResult {
        JobResult {
            sweep: job.sweep.clone(),
            job_id: job.job_id.clone(),
            scene: None,
            runs: Vec::new(),
            error: None,
        }
    }

    #[test]
    fn leases_each_job_once_and_drops_duplicate_results() {
        let (mut c, dir) = coordinator("dedupe", Duration::from_secs(60));
        c.submit(SWEEP).unwrap();
        let first = c.lease("a", "h", 4);
        let second = c.lease("b", "h", 10);
        assert_eq!((first.len(), second.len()), (4, 2));
        let mut ids: Vec<&str> = first
            .iter()
            .chain(&second)
            .map(|j| j.job_id.as_str())
            .collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), 6, "every job leased once");
        assert!(c.lease("c", "h", 5).is_empty());
        let accepted = c.accept("a", first.iter().map(result).collect());
        assert_eq!((accepted.stored.len(), accepted.duplicates.len()), (4, 0));
        let again = c.accept("b", first.iter().map(result).collect());
        assert_eq!((again.stored.len(), again.duplicates.len()), (0, 4));
        assert!(
            again.wait_for_flush,
            "buffered copies are acknowledged only after the flush"
        );
        c.flush().unwrap();
        let after = c.accept("b", first.iter().map(result).collect());
        assert!(!after.wait_for_flush && after.duplicates.len() == 4);
        assert_eq!(c.status(Some("unit")).unwrap()[0].done_jobs, 4);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn jobs_of_a_lost_worker_or_an_expired_lease_go_to_others() {
        let (mut c, dir) = coordinator("requeue", Duration::from_millis(1));
        c.submit(SWEEP).unwrap();
        let held = c.lease("lost", "h", 2);
        assert_eq!(c.worker_gone("lost"), 2);
        let retaken = c.lease("other", "h", 2);
        assert_eq!(
            held.iter().map(|j| &j.job_id).collect::<Vec<_>>(),
            retaken.iter().map(|j| &j.job_id).collect::<Vec<_>>()
        );
        std::thread::sleep(Duration::from_millis(5));
        assert_eq!(c.expire_leases(), 2);
        assert_eq!(c.lease("third", "h", 2).len(), 2);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn two_sweeps_take_turns() {
        let (mut c, dir) = coordinator("fair", Duration::from_secs(60));
        c.submit(SWEEP).unwrap();
        c.submit(&SWEEP.replace("name = \"unit\"", "name = \"other\""))
            .unwrap();
        let jobs = c.lease("w", "h", 4);
        let from_unit = jobs.iter().filter(|j| j.sweep == "unit").count();
        assert_eq!(from_unit, 2, "{jobs:?}");
        let _ = std::fs::remove_dir_all(dir);
    }

    /// A result with a (minimal) scene row, as a worker would send.
    fn result_with_scene(job: &Assignment) -> JobResult {
        let scene = SceneRecord {
            sweep: job.sweep.clone(),
            dim: 2,
            scene: tactbench_schemas::record::SceneColumns {
                job_id: job.job_id.clone(),
                ..Default::default()
            },
            start: vec![1, 1],
            goal: vec![2, 2],
            blocked_cubes: 0,
            reachable: true,
            shortest: Some(2),
            manhattan: 2,
            surface: 0,
            surface_face: 0,
            surface_start: 0,
            gen_ns: 1,
        };
        JobResult {
            scene: Some(scene),
            ..result(job)
        }
    }

    #[test]
    fn a_restart_resumes_without_handing_out_finished_jobs() {
        let (mut c, dir) = coordinator("resume", Duration::from_secs(60));
        c.submit(SWEEP).unwrap();
        let jobs = c.lease("w", "h", 6);
        // Three results are flushed (durable), one job failed as a whole, two were never
        // handed in before the "crash".
        c.accept("w", jobs[..3].iter().map(result_with_scene).collect());
        let failed = JobResult {
            error: Some("scene could not be built".into()),
            ..result(&jobs[3])
        };
        c.accept("w", vec![failed]);
        c.flush().unwrap();
        drop(c);
        let mut resumed = Coordinator::open(Settings::new(dir.clone())).unwrap();
        assert_eq!(resumed.status(Some("unit")).unwrap()[0].done_jobs, 4);
        let again: Vec<String> = resumed
            .lease("w", "h", 10)
            .into_iter()
            .map(|j| j.job_id)
            .collect();
        let expected: Vec<String> = jobs[4..].iter().map(|j| j.job_id.clone()).collect();
        assert_eq!(
            again, expected,
            "only the jobs never stored are handed out again"
        );
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn a_different_sweep_under_a_taken_name_is_refused() {
        let (mut c, dir) = coordinator("names", Duration::from_secs(60));
        c.submit(SWEEP).unwrap();
        assert!(c.submit(SWEEP).is_ok(), "the same text again is a no-op");
        let err = c
            .submit(&SWEEP.replace("seed = 1", "seed = 2"))
            .unwrap_err();
        assert!(err.contains("already exists"), "{err}");
        let _ = std::fs::remove_dir_all(dir);
    }
}
