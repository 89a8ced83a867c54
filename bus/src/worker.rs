//! The worker loop: pull jobs, run them, hand results in until acknowledged.
//!
//! Work follows each worker's pace: a worker asks for `capacity` jobs only when it is
//! idle. Results stay in memory until the coordinator acknowledges them as durable; when
//! the coordinator is away the hand-in retries with backoff (the session reconnects and
//! re-declares the worker's liveliness token by itself). When `stop` is set the loop takes
//! no new work, hands in what it holds, and returns.

use crate::call::{request, CallError};
use crate::keys::Keys;
use anyhow::{anyhow, Result};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tactbench_schemas::messages::{
    decode, encode, Assignment, JobResult, ResultAck, ResultBatch, WorkReply, WorkRequest,
    PROTOCOL_VERSION,
};
use zenoh::Session;

/// Runs a batch of jobs (the worker crate supplies it; this crate never sees a planner).
pub type Executor = Arc<dyn Fn(Vec<Assignment>) -> Vec<JobResult> + Send + Sync>;

#[derive(Clone, Debug)]
pub struct WorkerOptions {
    pub name: String,
    pub host: String,
    /// Jobs asked for at a time.
    pub capacity: u32,
    /// How long to keep trying to hand in results after `stop` before giving up.
    pub drain_timeout: Duration,
    /// Print a line when the coordinator comes and goes.
    pub verbose: bool,
}

/// What a worker did.
#[derive(Clone, Debug, Default)]
pub struct WorkerSummary {
    pub jobs_run: u64,
    pub jobs_acked: u64,
}

const IDLE: Duration = Duration::from_millis(150);
const REQUEST_TIMEOUT: Duration = Duration::from_secs(10);
const SUBMIT_TIMEOUT: Duration = Duration::from_secs(30);

/// Runs until `stop` is set and everything held is handed in (or `drain_timeout` passes).
///
/// Jobs are pulled and run here; result batches go to a hand-in task that submits them in
/// order and retries each until it is acknowledged, so running never waits for a flush.
/// At most `MAX_UNACKED` batches wait for their ack before pulling pauses.
pub async fn serve(
    session: &Session,
    keys: &Keys,
    options: &WorkerOptions,
    execute: Executor,
    stop: Arc<AtomicBool>,
) -> Result<WorkerSummary> {
    let _token = session
        .liveliness()
        .declare_token(keys.worker_token(&options.name))
        .await
        .map_err(|e| anyhow!("cannot declare the worker's liveliness token: {e}"))?;
    let (to_hand_in, handed) = tokio::sync::mpsc::channel::<ResultBatch>(MAX_UNACKED);
    let hand_in = tokio::spawn(hand_in_loop(
        session.clone(),
        keys.clone(),
        options.verbose,
        handed,
    ));
    let mut summary = WorkerSummary::default();
    let mut backoff = Backoff::new(options.verbose);
    while !stop.load(Ordering::SeqCst) {
        let ask = WorkRequest {
            v: PROTOCOL_VERSION,
            worker: options.name.clone(),
            host: options.host.clone(),
            capacity: options.capacity,
        };
        match request(session, &keys.jobs_next(), encode(&ask), REQUEST_TIMEOUT).await {
            Ok(bytes) => {
                backoff.reset();
                let reply: WorkReply = match decode(&bytes) {
                    Ok(reply) => reply,
                    Err(e) => {
                        eprintln!(
                            "worker {}: dropping a malformed work reply: {e}",
                            options.name
                        );
                        continue;
                    }
                };
                if reply.jobs.is_empty() {
                    tokio::time::sleep(IDLE).await;
                    continue;
                }
                summary.jobs_run += reply.jobs.len() as u64;
                let run = execute.clone();
                let results = tokio::task::spawn_blocking(move || run(reply.jobs)).await?;
                let batch = ResultBatch {
                    v: PROTOCOL_VERSION,
                    worker: options.name.clone(),
                    results,
                };
                to_hand_in
                    .send(batch)
                    .await
                    .map_err(|_| anyhow!("the hand-in task ended early"))?;
            }
            Err(CallError::Remote(e)) if e.code == "empty" => tokio::time::sleep(IDLE).await,
            Err(error) => backoff.wait(&error).await,
        }
    }
    drop(to_hand_in);
    match tokio::time::timeout(options.drain_timeout, hand_in).await {
        Ok(acked) => summary.jobs_acked = acked?,
        Err(_) => {
            return Err(anyhow!(
                "gave up handing in results after {:?}",
                options.drain_timeout
            ))
        }
    }
    Ok(summary)
}

/// Batches waiting for their ack before the worker stops pulling.
const MAX_UNACKED: usize = 64;

/// Submits batches concurrently (each waits for the flush that makes it durable), each
/// retried until acknowledged; returns the jobs acknowledged.
async fn hand_in_loop(
    session: Session,
    keys: Keys,
    verbose: bool,
    mut batches: tokio::sync::mpsc::Receiver<ResultBatch>,
) -> u64 {
    let slots = Arc::new(tokio::sync::Semaphore::new(MAX_UNACKED));
    let mut in_flight = tokio::task::JoinSet::new();
    let mut acked = 0;
    while let Some(batch) = batches.recv().await {
        let slot = slots
            .clone()
            .acquire_owned()
            .await
            .expect("the semaphore is never closed");
        let (session, key) = (session.clone(), keys.results_submit());
        in_flight.spawn(async move {
            let count = hand_in(&session, &key, &batch, verbose).await;
            drop(slot);
            count
        });
        while let Some(Ok(count)) = in_flight.try_join_next() {
            acked += count;
        }
    }
    while let Some(done) = in_flight.join_next().await {
        acked += done.unwrap_or(0);
    }
    acked
}

/// Submits one batch until it is acknowledged; returns the jobs acknowledged.
async fn hand_in(session: &Session, key: &str, batch: &ResultBatch, verbose: bool) -> u64 {
    let payload = encode(batch);
    let mut backoff = Backoff::new(verbose);
    loop {
        match request(session, key, payload.clone(), SUBMIT_TIMEOUT).await {
            Ok(bytes) => match decode::<ResultAck>(&bytes) {
                Ok(ack) => {
                    backoff.reset();
                    return (ack.stored.len() + ack.duplicates.len()) as u64;
                }
                Err(e) => {
                    backoff
                        .wait(&CallError::Other(format!("bad ack: {e}")))
                        .await
                }
            },
            Err(error) => backoff.wait(&error).await,
        }
    }
}

/// Exponential backoff between failed calls, 100 ms to 2 s.
struct Backoff {
    delay: Duration,
    verbose: bool,
    reported: bool,
}

impl Backoff {
    fn new(verbose: bool) -> Self {
        Backoff {
            delay: Duration::from_millis(100),
            verbose,
            reported: false,
        }
    }

    fn reset(&mut self) {
        if self.reported && self.verbose {
            eprintln!("coordinator reachable again");
        }
        self.delay = Duration::from_millis(100);
        self.reported = false;
    }

    async fn wait(&mut self, error: &CallError) {
        if !self.reported && self.verbose {
            eprintln!("waiting for the coordinator: {error}");
            self.reported = true;
        }
        tokio::time::sleep(self.delay).await;
        self.delay = (self.delay * 2).min(Duration::from_secs(2));
    }
}
