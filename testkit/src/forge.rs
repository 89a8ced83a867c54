//! Test workers that cheat: one that hands in forged rows and results of jobs it was never
//! leased, and one that corrupts a field no consistency check can see (for verification).
//! They speak the protocol through the real bus crate and run jobs with the real worker.

use crate::deployment::Deployment;
use crate::process::runtime;
use std::collections::BTreeSet;
use std::time::{Duration, Instant};
use tactbench_schemas::messages::ErrorCode;

/// The `WorkRequest` of a one-thread test worker on host `h`.
pub(crate) fn work_request(worker: &str) -> Vec<u8> {
    work_request_claiming(worker, 1)
}

/// The `WorkRequest` of a test worker on host `h` that claims `threads` threads.
pub(crate) fn work_request_claiming(worker: &str, threads: u32) -> Vec<u8> {
    use tactbench_schemas::messages::{encode, WorkRequest, PROTOCOL_VERSION};
    encode(&WorkRequest {
        v: PROTOCOL_VERSION,
        worker: worker.into(),
        host: "h".into(),
        threads,
        planners: Vec::new(),
        memory_mib: None,
    })
}

/// A session of test worker `worker` (logged in with `credentials`, waiting for the
/// router), its keys, and its liveliness token.
pub(crate) async fn worker_session(
    deployment: &Deployment,
    worker: &str,
    credentials: &tactbench_bus::session::Credentials,
) -> (
    tactbench_bus::Peer,
    tactbench_bus::Keys,
    tactbench_bus::session::Presence,
) {
    use tactbench_bus::{session, Keys};
    let config = session::client(&[deployment.endpoint()], true, 2000, credentials).unwrap();
    let peer = session::open(config).await.unwrap();
    let keys = Keys::new(&deployment.prefix);
    let token = peer.announce(&keys.worker_token(worker)).await.unwrap();
    (peer, keys, token)
}

/// The text of sweep `e2e` as the coordinator serves it, and the sweep parsed.
pub(crate) async fn e2e_sweep(
    peer: &tactbench_bus::Peer,
    keys: &tactbench_bus::Keys,
) -> (
    tactbench_schemas::messages::SweepText,
    tactbench_schemas::sweep::Sweep,
) {
    sweep_named(peer, keys, "e2e").await
}

/// The text of sweep `name` as the coordinator serves it, and the sweep parsed.
pub(crate) async fn sweep_named(
    peer: &tactbench_bus::Peer,
    keys: &tactbench_bus::Keys,
    name: &str,
) -> (
    tactbench_schemas::messages::SweepText,
    tactbench_schemas::sweep::Sweep,
) {
    use tactbench_schemas::messages::{
        decode, encode, SweepText, SweepTextRequest, PROTOCOL_VERSION,
    };
    let ask = encode(&SweepTextRequest {
        v: PROTOCOL_VERSION,
        sweep: name.into(),
    });
    let reply = peer
        .request(&keys.sweeps_text(), ask, Duration::from_secs(10))
        .await;
    let text: SweepText = decode(&reply.unwrap()).unwrap();
    let sweep = tactbench_schemas::sweep::Sweep::parse(&text.toml, &|_| Ok(())).unwrap();
    (text, sweep)
}

/// A worker that runs its leases of sweep `e2e` and hands in forged rows: every run of
/// the lease's first job `reached` in one move, `leases` times; then results for jobs it
/// was never leased. Logs in with `credentials`; returns the refusals (code, message).
pub fn forge_hand_ins(
    deployment: &Deployment,
    worker: &str,
    credentials: &tactbench_bus::session::Credentials,
    leases: usize,
) -> Vec<(ErrorCode, String)> {
    use tactbench_bus::call::CallError;
    use tactbench_bus::{session, Keys};
    use tactbench_schemas::messages::{decode, Lease, WorkReply};
    use tactbench_schemas::Status;
    use tactbench_worker::job::{execute, pack, sweep_planners, Compression, JobOutput};
    let runtime = runtime();
    runtime.block_on(async {
        let config = session::client(&[deployment.endpoint()], false, 2000, credentials).unwrap();
        let peer = session::open(config).await.unwrap();
        let keys = Keys::new(&deployment.prefix);
        let timeout = Duration::from_secs(10);
        let ask = work_request(worker);
        let (text, sweep) = e2e_sweep(&peer, &keys).await;
        let planners = sweep_planners(&sweep);
        let run = |lease: &Lease| -> Vec<JobOutput> {
            (lease.start..lease.end)
                .map(|j| execute(&sweep, j, &planners, worker, "h"))
                .collect()
        };
        let mut refusals = Vec::new();
        let mut hand_in = async |lease: Lease, outputs: Vec<JobOutput>| {
            let packed = pack(lease.start, &outputs, 1, Compression::None).unwrap();
            let message = packed.into_hand_in(worker, "h", lease).encode();
            match peer
                .request(&keys.results_submit(worker), message, timeout)
                .await
            {
                Err(CallError::Remote(e)) => refusals.push((e.code, e.message)),
                other => panic!("a forged hand-in was not refused: {other:?}"),
            }
        };
        for _ in 0..leases {
            let reply = peer
                .request(&keys.jobs_next(worker), ask.clone(), timeout)
                .await;
            let lease = decode::<WorkReply>(&reply.unwrap()).unwrap().leases[0].clone();
            let mut outputs = run(&lease);
            for run in &mut outputs[0].runs {
                (run.status, run.moves, run.correct) = (Status::Reached, 1, Some(true));
                (run.line_moves, run.search_moves, run.backtrack_moves) = run
                    .line_moves
                    .map_or((None, None, None), |_| (Some(1), Some(0), Some(0)));
                run.probe_moves = run.probe_moves.map(|_| 0);
                run.backtracks = run.backtracks.map(|_| 0);
                run.longest_backtrack = run.longest_backtrack.map(|_| 0);
                run.excess = 1 - run.bound as i64;
                run.within_bound = run.within_bound.map(|_| run.moves <= run.bound);
                run.within_own_bound = (run.within_own_bound)
                    .map(|_| run.own_bound.is_some_and(|own| run.moves <= own));
                run.final_distance = Some(0);
            }
            hand_in(lease, outputs).await;
        }
        // Honest rows, but for jobs nobody leased to this worker.
        let never = Lease {
            sweep: text.sweep.clone(),
            sweep_hash: text.sweep_hash.clone(),
            start: sweep.jobs() - 2,
            end: sweep.jobs(),
            ..Lease::default()
        };
        let outputs = run(&never);
        hand_in(never, outputs).await;
        peer.close(Duration::from_secs(2)).await;
        refusals
    })
}

/// Checks what [`forge_hand_ins`] got back: three refusals of forged rows, one of jobs
/// not leased to `worker`.
pub fn assert_forgeries_refused(refusals: &[(ErrorCode, String)], worker: &str) {
    assert_eq!(refusals.len(), 4, "{refusals:?}");
    for (code, message) in &refusals[..3] {
        assert_eq!(*code, ErrorCode::Invalid);
        assert!(
            message.contains("reached in fewer moves than the shortest path")
                || message.contains("correct does not follow")
                || message.contains("moves is not line + search + backtrack"),
            "{message}"
        );
    }
    let not_leased = format!("not leased to worker \"{worker}\"");
    assert!(refusals[3].1.contains(&not_leased), "{refusals:?}");
}

/// A worker (a test client, logged in with `credentials`) that runs the leases it gets of
/// sweep `e2e` like a real worker but adds one sensed cube to every `every`-th runs row it
/// produces (a corruption no consistency check can see). It holds a liveliness token, and
/// stops when the sweep completes or after `limit`. Returns the ids of the jobs whose
/// results it corrupted.
pub fn corrupting_worker(
    deployment: &Deployment,
    worker: &str,
    credentials: &tactbench_bus::session::Credentials,
    every: u64,
    limit: Duration,
) -> BTreeSet<String> {
    use tactbench_schemas::messages::{decode, ResultAck, WorkReply};
    use tactbench_worker::job::{execute, pack, sweep_planners, Compression, JobOutput};
    let started = Instant::now();
    runtime().block_on(async {
        let (peer, keys, _token) = worker_session(deployment, worker, credentials).await;
        let timeout = Duration::from_secs(30);
        let (_, sweep) = e2e_sweep(&peer, &keys).await;
        let planners = sweep_planners(&sweep);
        let ask = work_request(worker);
        let (mut rows, mut corrupted) = (0u64, BTreeSet::new());
        while started.elapsed() < limit && deployment.state("e2e") != "completed" {
            let reply = peer
                .request(&keys.jobs_next(worker), ask.clone(), timeout)
                .await;
            let Some(lease) = decode::<WorkReply>(&reply.unwrap()).unwrap().leases.pop() else {
                tokio::time::sleep(Duration::from_millis(50)).await;
                continue;
            };
            let mut outputs: Vec<JobOutput> = (lease.start..lease.end)
                .map(|j| execute(&sweep, j, &planners, worker, "h"))
                .collect();
            for run in outputs.iter_mut().flat_map(|o| o.runs.iter_mut()) {
                rows += 1;
                if rows % every == 0 {
                    run.sensed_cubes += 1;
                    corrupted.insert(run.scene.job_id.clone());
                }
            }
            let packed = pack(lease.start, &outputs, 1, Compression::None).unwrap();
            let message = packed.into_hand_in(worker, "h", lease).encode();
            let reply = peer
                .request(&keys.results_submit(worker), message, timeout)
                .await;
            decode::<ResultAck>(&reply.expect("the corrupted hand-in is taken")).unwrap();
        }
        peer.close(Duration::from_secs(2)).await;
        corrupted
    })
}
