//! The coordinator on the bus: a Zenoh router session serving the queryables of
//! `schemas/PROTOCOL.md`, watching worker liveliness, flushing results and publishing
//! progress. A malformed or unknown-version message is logged and answered with an error;
//! it never stops the coordinator.

use crate::coordinator::Coordinator;
use anyhow::{anyhow, Result};
use std::collections::BTreeSet;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tactbench_bus::zenoh::query::Query;
use tactbench_bus::zenoh::sample::SampleKind;
use tactbench_bus::zenoh::Session;
use tactbench_bus::Keys;
use tactbench_schemas::messages::{
    decode, encode, CancelRequest, ErrorReply, ResultAck, ResultBatch, StatusReply, SubmitRequest,
    SweepState, SweepStatus, WorkReply, WorkRequest, WorkersReply, PROTOCOL_VERSION,
};
use tokio::sync::watch;

struct Shared {
    coordinator: Coordinator,
    live_workers: BTreeSet<String>,
    parked: Vec<(Query, ResultAck)>,
}

type State = Arc<Mutex<Shared>>;

fn error(code: &str, message: impl Into<String>) -> ErrorReply {
    ErrorReply {
        v: PROTOCOL_VERSION,
        code: code.to_string(),
        message: message.into(),
    }
}

fn decode_or_error<T: for<'de> serde::Deserialize<'de>>(query: &Query) -> Result<T, ErrorReply> {
    let bytes = query
        .payload()
        .map(|p| p.to_bytes().into_owned())
        .unwrap_or_default();
    decode(&bytes).map_err(|e| {
        let code = if e.contains("version") {
            "version"
        } else {
            "malformed"
        };
        eprintln!(
            "tactbench-service: dropping a message on {}: {e}",
            query.key_expr()
        );
        error(code, e)
    })
}

async fn answer(query: Query, reply: Result<Vec<u8>, ErrorReply>) {
    let key = query.key_expr().clone();
    let sent = match reply {
        Ok(bytes) => query.reply(key, bytes).await,
        Err(e) => query.reply_err(encode(&e)).await,
    };
    if let Err(e) = sent {
        eprintln!("tactbench-service: could not reply: {e}");
    }
}

/// Serves until `shutdown` turns true; then flushes what is buffered and returns.
pub async fn serve(
    session: Session,
    keys: Keys,
    coordinator: Coordinator,
    mut shutdown: watch::Receiver<bool>,
) -> Result<()> {
    let state: State = Arc::new(Mutex::new(Shared {
        coordinator,
        live_workers: BTreeSet::new(),
        parked: Vec::new(),
    }));
    let zerr = |e: tactbench_bus::zenoh::Error| anyhow!("{e}");
    let _token = session
        .liveliness()
        .declare_token(keys.coordinator_token())
        .await
        .map_err(zerr)?;
    let jobs = session
        .declare_queryable(keys.jobs_next())
        .complete(true)
        .await
        .map_err(zerr)?;
    let results = session
        .declare_queryable(keys.results_submit())
        .complete(true)
        .await
        .map_err(zerr)?;
    let submit = session
        .declare_queryable(keys.sweeps_submit())
        .complete(true)
        .await
        .map_err(zerr)?;
    let status = session
        .declare_queryable(keys.sweeps_status())
        .complete(true)
        .await
        .map_err(zerr)?;
    let cancel = session
        .declare_queryable(keys.sweeps_cancel())
        .complete(true)
        .await
        .map_err(zerr)?;
    let workers = session
        .declare_queryable(keys.workers_list())
        .complete(true)
        .await
        .map_err(zerr)?;
    let liveliness = session
        .liveliness()
        .declare_subscriber(keys.worker_tokens())
        .history(true)
        .await
        .map_err(zerr)?;

    let mut tick = tokio::time::interval(Duration::from_millis(50));
    let mut last_progress = Instant::now();
    let mut last_expiry = Instant::now();
    loop {
        tokio::select! {
            _ = shutdown.changed() => if *shutdown.borrow() { break },
            Ok(query) = jobs.recv_async() => {
                let reply = decode_or_error::<WorkRequest>(&query).map(|ask| {
                    let mut shared = state.lock().expect("state lock");
                    let jobs = shared.coordinator.lease(&ask.worker, &ask.host, ask.capacity.min(1024));
                    let lease_ms = shared.coordinator.settings().lease.as_millis() as u64;
                    encode(&WorkReply { v: PROTOCOL_VERSION, jobs, lease_ms })
                });
                answer(query, reply).await;
            }
            Ok(query) = results.recv_async() => handle_results(&state, query).await,
            Ok(query) = submit.recv_async() => {
                let reply = decode_or_error::<SubmitRequest>(&query).and_then(|req| {
                    let mut shared = state.lock().expect("state lock");
                    shared.coordinator.submit(&req.toml)
                        .map(|s| encode(&StatusReply { v: PROTOCOL_VERSION, sweeps: vec![s] }))
                        .map_err(|e| error("invalid", e))
                });
                answer(query, reply).await;
            }
            Ok(query) = status.recv_async() => {
                let wanted = query.parameters().get("sweep").map(str::to_string);
                let reply = statuses(&state, wanted.as_deref())
                    .map(|sweeps| encode(&StatusReply { v: PROTOCOL_VERSION, sweeps }))
                    .map_err(|e| error("unknown_sweep", e));
                answer(query, reply).await;
            }
            Ok(query) = cancel.recv_async() => {
                let reply = decode_or_error::<CancelRequest>(&query).and_then(|req| {
                    let mut shared = state.lock().expect("state lock");
                    shared.coordinator.cancel(&req.sweep)
                        .map(|s| encode(&StatusReply { v: PROTOCOL_VERSION, sweeps: vec![s] }))
                        .map_err(|e| error("unknown_sweep", e))
                });
                answer(query, reply).await;
            }
            Ok(query) = workers.recv_async() => {
                let reply = {
                    let shared = state.lock().expect("state lock");
                    let live: Vec<String> = shared.live_workers.iter().cloned().collect();
                    Ok(encode(&WorkersReply { v: PROTOCOL_VERSION, workers: shared.coordinator.workers(&live) }))
                };
                answer(query, reply).await;
            }
            Ok(sample) = liveliness.recv_async() => {
                let key = sample.key_expr().as_str().to_string();
                if let Some(worker) = keys.worker_of_token(&key) {
                    let mut shared = state.lock().expect("state lock");
                    let shared = &mut *shared;
                    match sample.kind() {
                        SampleKind::Put => { shared.live_workers.insert(worker.to_string()); }
                        SampleKind::Delete => {
                            shared.live_workers.remove(worker);
                            let moved = shared.coordinator.worker_gone(worker);
                            if moved > 0 {
                                eprintln!("tactbench-service: worker {worker} is gone; {moved} jobs handed to others");
                            }
                        }
                    }
                }
            }
            _ = tick.tick() => {
                flush_if_due(&state, false).await?;
                if last_expiry.elapsed() >= Duration::from_secs(1) {
                    last_expiry = Instant::now();
                    let moved = state.lock().expect("state lock").coordinator.expire_leases();
                    if moved > 0 {
                        eprintln!("tactbench-service: {moved} leases expired; jobs handed out again");
                    }
                }
                if last_progress.elapsed() >= Duration::from_millis(500) {
                    last_progress = Instant::now();
                    publish_progress(&session, &keys, &state).await;
                }
            }
        }
    }
    flush_if_due(&state, true).await?;
    publish_progress(&session, &keys, &state).await;
    Ok(())
}

async fn handle_results(state: &State, query: Query) {
    let batch = match decode_or_error::<ResultBatch>(&query) {
        Ok(batch) => batch,
        Err(e) => return answer(query, Err(e)).await,
    };
    let immediate = {
        let mut shared = state.lock().expect("state lock");
        let accepted = shared.coordinator.accept(&batch.worker, batch.results);
        let ack = ResultAck {
            v: PROTOCOL_VERSION,
            stored: accepted.stored,
            duplicates: accepted.duplicates,
        };
        if accepted.wait_for_flush {
            shared.parked.push((query, ack));
            None
        } else {
            Some((query, ack))
        }
    };
    if let Some((query, ack)) = immediate {
        answer(query, Ok(encode(&ack))).await;
    }
}

/// Flushes when due (or when `force`d and anything is buffered), then acknowledges every
/// parked result batch.
async fn flush_if_due(state: &State, force: bool) -> Result<()> {
    let parked = {
        let mut shared = state.lock().expect("state lock");
        let due = shared.coordinator.flush_due() || (force && shared.coordinator.has_buffered());
        if !due {
            return Ok(());
        }
        if let Err(e) = shared.coordinator.flush() {
            eprintln!("tactbench-service: writing results failed: {e:#}; not acknowledging");
            return Err(e);
        }
        std::mem::take(&mut shared.parked)
    };
    for (query, ack) in parked {
        answer(query, Ok(encode(&ack))).await;
    }
    Ok(())
}

/// Sweep statuses with the live workers filled in.
fn statuses(state: &State, sweep: Option<&str>) -> Result<Vec<SweepStatus>, String> {
    let shared = state.lock().expect("state lock");
    let mut list = shared.coordinator.status(sweep)?;
    for status in &mut list {
        status.workers = shared.live_workers.iter().cloned().collect();
    }
    Ok(list)
}

async fn publish_progress(session: &Session, keys: &Keys, state: &State) {
    for status in statuses(state, None).unwrap_or_default() {
        if status.state == SweepState::Running || status.done_jobs == status.total_jobs {
            let _ = session
                .put(keys.progress(&status.sweep), encode(&status))
                .await;
        }
    }
}
