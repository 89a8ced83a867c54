//! End-to-end tests of sweeps over Zenoh with the real binaries on loopback: a service and
//! three workers complete a sweep exactly and match `tactbench run`; a worker killed with
//! SIGKILL halfway and a coordinator killed and restarted halfway still give exactly one
//! row per (job, planner); two sweeps progress together; malformed messages are dropped;
//! bad sweeps are refused before anything is sent.

use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};
use tactbench_tables::layout;
use tactbench_testkit::*;

const E2E: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/e2e.toml");
const E2E_LONG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/e2e-long.toml");
fn wait_until_completed(deployment: &Deployment, sweep: &str, limit: Duration) {
    wait_for(limit, &format!("{sweep} completes"), || {
        deployment.state(sweep) == "completed"
    });
}

#[test]
fn three_workers_complete_a_sweep_exactly_and_match_tactbench_run() {
    let dir = TempDir::new("three");
    let deployment = Deployment::new("three", dir.join("results"));
    let _service = deployment.service();
    let _workers: Vec<Process> = (1..=3)
        .map(|i| deployment.worker(&format!("w{i}")))
        .collect();
    let submit = deployment.client(&["submit", E2E, "--wait"]);
    assert!(
        submit.status.success(),
        "{}",
        String::from_utf8_lossy(&submit.stderr)
    );
    assert_exact(&deployment.results, "e2e");
    let manifest: serde_json::Value = serde_json::from_slice(
        &std::fs::read(layout::manifest_path(&deployment.results, "e2e")).unwrap(),
    )
    .unwrap();
    assert_eq!(manifest["state"], "completed");
    assert_eq!(manifest["done_jobs"], JOBS as u64);
    assert_eq!(manifest["runs_rows"], (JOBS * PLANNERS) as u64);

    let run = assert_equals_tactbench_run(&deployment.results, E2E, "e2e", &dir.join("local"));
    let summary = String::from_utf8_lossy(&run.stdout).into_owned();
    assert!(
        summary.contains("makepath:backtrack=tree") && summary.contains("within bound%"),
        "{summary}"
    );
}

#[test]
fn a_worker_killed_halfway_is_replaced_and_the_sweep_completes_exactly() {
    let dir = TempDir::new("killworker");
    let deployment = Deployment::new("killworker", dir.join("results"));
    let _service = deployment.service();
    let mut doomed = deployment.worker("doomed");
    let _steady = deployment.worker("steady");
    assert!(deployment.client(&["submit", E2E_LONG]).status.success());
    wait_for(Duration::from_secs(120), "half the jobs are done", || {
        deployment.done_jobs("e2e-long") >= (JOBS / 2) as u64
    });
    assert!(
        deployment.done_jobs("e2e-long") < JOBS as u64,
        "the sweep ended before the kill; make it longer"
    );
    doomed.kill();
    let _late = deployment.worker("late");
    wait_until_completed(&deployment, "e2e-long", Duration::from_secs(180));
    let rows = read_table(&deployment.results, "runs", "e2e-long");
    assert!(
        rows.iter().any(|r| r["worker"] == "late"),
        "the worker started halfway got no work"
    );
    assert_exact(&deployment.results, "e2e-long");
}

#[test]
fn a_worker_stopped_by_sigterm_hands_in_what_it_ran_and_exits_cleanly() {
    let dir = TempDir::new("sigterm");
    let deployment = Deployment::new("sigterm", dir.join("results"));
    let _service = deployment.service();
    let mut polite = deployment.worker_with_stderr("polite", std::process::Stdio::piped());
    assert!(deployment.client(&["submit", E2E_LONG]).status.success());
    wait_for(Duration::from_secs(120), "some jobs are done", || {
        deployment.done_jobs("e2e-long") >= 40
    });
    let status = polite
        .terminate(Duration::from_secs(60))
        .expect("the worker exits after SIGTERM");
    assert!(status.success(), "{status:?}");
    let mut stderr = String::new();
    std::io::Read::read_to_string(polite.child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    let (ran, acked) = jobs_ran_and_acked(&stderr);
    assert!(
        ran > 0 && ran == acked,
        "every job it ran was handed in: {ran} ran, {acked} acknowledged"
    );
    assert!(
        deployment.done_jobs("e2e-long") < JOBS as u64,
        "the sweep ended before SIGTERM; make it longer"
    );
    let _next = deployment.worker("next");
    wait_until_completed(&deployment, "e2e-long", Duration::from_secs(180));
    assert_exact(&deployment.results, "e2e-long");
}

#[test]
fn a_coordinator_killed_halfway_resumes_and_loses_nothing_acknowledged() {
    let dir = TempDir::new("killservice");
    let deployment = Deployment::new("killservice", dir.join("results"));
    let mut service = deployment.service();
    let _workers: Vec<Process> = (1..=2)
        .map(|i| deployment.worker(&format!("w{i}")))
        .collect();
    assert!(deployment.client(&["submit", E2E_LONG]).status.success());
    wait_for(Duration::from_secs(120), "half the jobs are done", || {
        deployment.done_jobs("e2e-long") >= (JOBS / 2) as u64
    });
    service.kill();
    // What was committed (and so acknowledged) at the kill must survive unchanged.
    let committed: BTreeSet<String> =
        comparable(read_table(&deployment.results, "runs", "e2e-long"))
            .into_iter()
            .collect();
    assert!(
        !committed.is_empty() && committed.len() < JOBS * PLANNERS,
        "{} rows at the kill",
        committed.len()
    );
    let _service = deployment.service();
    // No grace window after the restart: a range no coordinator leased is refused (the
    // workers' in-flight leases carry MACs and are taken; none of theirs is refused).
    let credentials = deployment.credentials("forger");
    let total = (JOBS as u64) - 1;
    let refusal = hand_in_unleased(
        &deployment,
        "e2e-long",
        "forger",
        &credentials,
        total - 1,
        total,
    )
    .expect("an unleased range after a restart is refused");
    assert!(
        refusal.0 == tactbench_schemas::messages::ErrorCode::Invalid
            && refusal.1.contains("not leased to worker \"forger\""),
        "{refusal:?}"
    );
    wait_until_completed(&deployment, "e2e-long", Duration::from_secs(180));
    assert_exact(&deployment.results, "e2e-long");
    let status = deployment.status(Some("e2e-long")).unwrap();
    let rejected = status[0]["rejected_hand_ins"].as_object().unwrap();
    assert!(
        rejected.keys().all(|w| w == "forger"),
        "an honest worker's in-flight lease was refused after the restart: {rejected:?}"
    );
    let after: BTreeSet<String> = comparable(read_table(&deployment.results, "runs", "e2e-long"))
        .into_iter()
        .collect();
    assert!(
        committed.is_subset(&after),
        "rows committed before the kill are gone"
    );
}

#[test]
fn two_sweeps_submitted_together_both_progress_and_complete() {
    let dir = TempDir::new("two");
    let deployment = Deployment::new("two", dir.join("results"));
    let _service = deployment.service();
    let second = dir.join("second.toml");
    std::fs::write(
        &second,
        std::fs::read_to_string(E2E_LONG)
            .unwrap()
            .replace("name = \"e2e-long\"", "name = \"second\""),
    )
    .unwrap();
    assert!(deployment.client(&["submit", E2E_LONG]).status.success());
    assert!(deployment
        .client(&["submit", second.to_str().unwrap()])
        .status
        .success());
    let _workers: Vec<Process> = (1..=2)
        .map(|i| deployment.worker(&format!("w{i}")))
        .collect();
    let mut both_moving = false;
    let started = Instant::now();
    loop {
        // Both sweeps from one `tactbench status` a look.
        let sweeps = deployment.status(None).unwrap_or_default();
        let of = |name: &str| sweeps.iter().find(|s| s["sweep"] == name).cloned();
        if let (Some(a), Some(b)) = (of("e2e-long"), of("second")) {
            if a["state"] == "completed" && b["state"] == "completed" {
                break;
            }
            let done = |s: &serde_json::Value| s["done_jobs"].as_u64().unwrap_or(0);
            let (a, b) = (done(&a), done(&b));
            both_moving |= a > 0 && b > 0 && a < JOBS as u64 && b < JOBS as u64;
        }
        assert!(
            started.elapsed() < Duration::from_secs(240),
            "the sweeps did not complete"
        );
        std::thread::sleep(POLL);
    }
    assert!(both_moving, "the two sweeps did not progress together");
    assert_exact(&deployment.results, "e2e-long");
    assert_exact(&deployment.results, "second");
}

#[test]
fn malformed_messages_are_dropped_and_the_coordinator_keeps_serving() {
    let dir = TempDir::new("malformed");
    let deployment = Deployment::new("malformed", dir.join("results"));
    let _service = deployment.service();
    let runtime = runtime();
    runtime.block_on(async {
        // As worker x for the worker keys and as the client for the others (when the run
        // logs in, each may use only its own).
        let open = |user: &str| {
            let config = tactbench_bus::session::client(
                &[deployment.endpoint()],
                false,
                3000,
                &deployment.credentials(user),
            )
            .unwrap();
            tactbench_bus::session::open(config)
        };
        let (worker, client) = (open("x").await.unwrap(), open("tester").await.unwrap());
        let keys = tactbench_bus::Keys::new(&deployment.prefix);
        let targets = [
            (&worker, keys.jobs_next("x")),
            (&worker, keys.results_submit("x")),
            (&worker, keys.sweeps_text()),
            (&client, keys.sweeps_submit("tester")),
            (&client, keys.sweeps_cancel("tester")),
        ];
        let garbage: [&[u8]; 5] = [
            b"\xff\xfe not json",
            br#"{"v":99,"worker":"x"}"#,
            br#"{"v":1,"worker":"x","host":"h","capacity":4}"#,
            br#"{"v":2}"#,
            b"",
        ];
        for (session, key) in &targets {
            for payload in garbage {
                let reply = session
                    .request(key, payload.to_vec(), Duration::from_secs(5))
                    .await;
                match reply {
                    Err(tactbench_bus::call::CallError::Remote(e)) => {
                        assert!(
                            ["malformed", "version"].contains(&e.code.as_str()),
                            "{key}: {e:?}"
                        )
                    }
                    other => panic!("{key} answered {payload:?} with {other:?}"),
                }
            }
        }
        // A bogus liveliness token coming and going must not disturb anything either.
        let token = worker.announce(&keys.worker_token("ghost")).await.unwrap();
        drop(token);
        worker.close(Duration::from_secs(5)).await;
        client.close(Duration::from_secs(5)).await;
    });
    assert!(
        deployment.status(None).is_some(),
        "the coordinator stopped answering"
    );
    assert!(
        deployment.client(&["submit", E2E]).status.success(),
        "the coordinator no longer accepts sweeps"
    );
}

/// Every kind of bad sweep is refused by `submit` and `run` before anything is sent:
/// nothing listens on the endpoint used, so only local validation can produce the error.
#[test]
fn bad_sweeps_are_refused_before_anything_is_sent() {
    let dir = TempDir::new("bad");
    let good = std::fs::read_to_string(E2E).unwrap();
    let cases: BTreeMap<&str, (String, &str)> = BTreeMap::from([
        (
            "syntax",
            (good.replace("seed = 7", "seed = "), "line 3: syntax"),
        ),
        (
            "unknown_key",
            (
                good.replace("density =", "densty ="),
                "line 15: syntax: unknown field `densty`",
            ),
        ),
        (
            "wrong_type",
            (
                good.replace("trials = 26", "trials = \"many\""),
                "line 4: syntax",
            ),
        ),
        (
            "empty_list",
            (
                good.replace("dim = [2, 3]", "dim = []"),
                "line 12: grid[0].dim: the list is empty",
            ),
        ),
        (
            "dim_range",
            (
                good.replace("dim = [2, 3]", "dim = [2, 9]"),
                "line 12: grid[0].dim: 9",
            ),
        ),
        (
            "too_many_jobs",
            (
                good.replace("trials = 26", "trials = 1000000"),
                "more than the limit",
            ),
        ),
        (
            "unknown_planner",
            (
                good.replace("\"bug2\"", "\"astar\""),
                "line 5: planners: unknown planner `astar`",
            ),
        ),
    ]);
    let nowhere = format!("tcp/127.0.0.1:{}", free_port());
    for (name, (text, expected)) in &cases {
        let file = dir.join(&format!("{name}.toml"));
        std::fs::write(&file, text).unwrap();
        let path = file.to_str().unwrap();
        // A planner that is not built in may be offered by a worker (--planner-cmd):
        // submit takes it (with a note), tactbench run, which has no such worker, refuses it.
        let submit = vec!["submit", path, "--connect", &nowhere];
        let results = dir.join("r");
        let run = vec!["run", path, "--results", results.to_str().unwrap()];
        let commands = if *name == "unknown_planner" {
            let out = tactbench(&submit);
            assert!(String::from_utf8_lossy(&out.stderr).contains("not built in"));
            vec![run]
        } else {
            vec![submit, run]
        };
        for args in commands {
            let out = tactbench(&args);
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(1), "{name} {args:?}: {err}");
            assert!(
                err.contains(expected),
                "{name} {args:?}: {err:?} lacks {expected:?}"
            );
            assert!(
                err.contains(path),
                "{name}: the error names the file: {err}"
            );
        }
    }
    assert!(!dir.join("r").exists(), "run wrote results for a bad sweep");
}

#[test]
fn cancel_stops_handing_out_jobs_and_workers_lists_live_workers() {
    let dir = TempDir::new("cancel");
    let deployment = Deployment::new("cancel", dir.join("results"));
    let _service = deployment.service();
    let _workers: Vec<Process> = ["left", "right"]
        .iter()
        .map(|name| deployment.worker(name))
        .collect();
    wait_for(Duration::from_secs(20), "both workers are listed", || {
        let out = deployment.client(&["workers"]);
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        text.contains("left") && text.contains("right")
    });
    assert!(deployment.client(&["submit", E2E_LONG]).status.success());
    wait_for(Duration::from_secs(60), "some jobs are done", || {
        deployment.done_jobs("e2e-long") > 0
    });
    let cancel = deployment.client(&["cancel", "e2e-long"]);
    assert!(
        cancel.status.success(),
        "{}",
        String::from_utf8_lossy(&cancel.stderr)
    );
    assert_eq!(deployment.state("e2e-long"), "cancelled");
    // Results in flight may still land, but no new job is handed out: the count settles.
    std::thread::sleep(Duration::from_secs(2));
    let settled = deployment.done_jobs("e2e-long");
    std::thread::sleep(Duration::from_secs(2));
    assert_eq!(deployment.done_jobs("e2e-long"), settled);
    assert!(settled < JOBS as u64);
    let manifest: serde_json::Value = serde_json::from_slice(
        &std::fs::read(layout::manifest_path(&deployment.results, "e2e-long")).unwrap(),
    )
    .unwrap();
    assert_eq!(manifest["state"], "cancelled");
    let unknown = deployment.client(&["cancel", "no-such-sweep"]);
    assert_eq!(
        unknown.status.code(),
        Some(3),
        "no such sweep has its own exit status"
    );
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("no sweep named \"no-such-sweep\""));
}

/// The shipped example sweeps validate against the real planner registry.
#[test]
fn shipped_examples_are_valid_sweeps() {
    use tactbench_schemas::sweep::Sweep;
    // examples/own-planner.toml and planner-cost.toml name the SDK's example planners:
    // registered as their README commands register them, so that their specs are
    // checked too.
    let sdk = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../sdk/python/examples/tactile_dfs.py"
    );
    let compiled = binary("tactile-dfs");
    let external = tactbench_worker::planners::external_args::ExternalPlanners {
        planner_cmd: vec![
            format!("tdfs=python3 {sdk}"),
            format!("tdfs-rs={} tdfs-rs", compiled.display()),
        ],
        planner_memory_mib: 4096,
        planner_spin_us: None,
        // The repository (the SDK's module beside its example) and the compiled planner.
        planner_files: vec![
            concat!(env!("CARGO_MANIFEST_DIR"), "/..").into(),
            compiled.parent().unwrap().to_path_buf(),
        ],
        unsandboxed_planners: false,
    };
    assert_eq!(external.register().unwrap(), ["tdfs", "tdfs-rs"]);
    let check = tactbench_worker::planners::check_spec;
    let examples = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples");
    let mut jobs = BTreeMap::new();
    for entry in std::fs::read_dir(examples).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let sweep = Sweep::parse(&std::fs::read_to_string(&path).unwrap(), &check)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            for index in [0, sweep.jobs() - 1] {
                assert!(sweep.job(index).is_some());
            }
            jobs.insert(sweep.name.clone(), sweep.jobs());
        }
    }
    assert_eq!(jobs.get("quick"), Some(&600));
    assert_eq!(jobs.get("dimensions"), Some(&3000));
}

/// `examples/tiny.toml` under another name with `trials` trials (4 points per trial).
fn tiny_variant(dir: &TempDir, name: &str, trials: &str) -> std::path::PathBuf {
    let tiny = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/tiny.toml"
    ))
    .unwrap();
    let path = dir.join(&format!("{name}.toml"));
    let text = tiny
        .replace("name = \"tiny\"", &format!("name = {name:?}"))
        .replace("trials = 20_000", &format!("trials = {trials}"));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_200000_job_tiny_sweep_through_two_workers_stores_each_run_once() {
    let dir = TempDir::new("big");
    let deployment = Deployment::new("big", dir.join("results"));
    let _service = deployment.service();
    let sweep = tiny_variant(&dir, "big", "50_000");
    let _workers: Vec<Process> = (1..=2)
        .map(|i| deployment.worker(&format!("w{i}")))
        .collect();
    let submit = deployment.client(&["submit", sweep.to_str().unwrap(), "--wait"]);
    assert!(
        submit.status.success(),
        "{}",
        String::from_utf8_lossy(&submit.stderr)
    );
    let (jobs, planners) = (200_000, 2);
    let runs = read_columns(
        &deployment.results,
        "runs",
        "big",
        &["job_id", "planner_spec"],
    );
    assert_eq!(runs.len(), jobs * planners, "runs rows");
    let pairs: BTreeSet<&Vec<String>> = runs.iter().collect();
    assert_eq!(pairs.len(), runs.len(), "a (job, planner) appears twice");
    let scenes = read_columns(&deployment.results, "scenes", "big", &["job_id"]);
    let ids: BTreeSet<&Vec<String>> = scenes.iter().collect();
    assert_eq!((scenes.len(), ids.len()), (jobs, jobs), "scenes rows");
    for dim in [2, 3] {
        let files = std::fs::read_dir(layout::partition(&deployment.results, "runs", "big", dim))
            .unwrap()
            .count();
        assert!(files <= 4, "dim {dim}: {files} files after compaction");
    }
}

#[test]
fn a_10_million_job_sweep_is_cheap_to_hold_and_what_runs_is_exact() {
    let dir = TempDir::new("ten-million");
    let deployment = Deployment::new("ten-million", dir.join("results"));
    let service = deployment.service();
    let sweep = tiny_variant(&dir, "huge", "2_500_000");
    let mut workers: Vec<Process> = (1..=2)
        .map(|i| deployment.worker(&format!("w{i}")))
        .collect();
    let submitted = Instant::now();
    assert!(deployment
        .client(&["submit", sweep.to_str().unwrap()])
        .status
        .success());
    let status = deployment.status(Some("huge")).expect("status answers");
    // Expanding nothing up front is what makes this cheap; the memory check below holds
    // it to that. The time is a figure, not an assertion (it includes two processes).
    eprintln!("submit and status: {:?}", submitted.elapsed());
    assert_eq!(status[0]["total_jobs"], 10_000_000u64);
    wait_for(Duration::from_secs(60), "100,000 jobs are done", || {
        deployment.done_jobs("huge") >= 100_000
    });
    let rss = status_kib(service.child.id(), "VmHWM");
    eprintln!("service peak resident memory: {} MiB", rss / 1024);
    assert!(rss <= 200 * 1024, "service peak RSS {} MiB", rss / 1024);
    for worker in &mut workers {
        assert!(worker.terminate(Duration::from_secs(30)).is_some());
    }
    let done = deployment.done_jobs("huge") as usize;
    let scenes = read_columns(&deployment.results, "scenes", "huge", &["job_id"]);
    let ids: BTreeSet<&Vec<String>> = scenes.iter().collect();
    assert_eq!(
        (scenes.len(), ids.len()),
        (done, done),
        "scenes of the done jobs, once each"
    );
    let runs = read_columns(
        &deployment.results,
        "runs",
        "huge",
        &["job_id", "planner_spec"],
    );
    let pairs: BTreeSet<&Vec<String>> = runs.iter().collect();
    assert_eq!(
        (runs.len(), pairs.len()),
        (2 * done, 2 * done),
        "runs of the done jobs, once each"
    );
    let scene_jobs: BTreeSet<&String> = scenes.iter().map(|s| &s[0]).collect();
    assert!(
        runs.iter().all(|r| scene_jobs.contains(&r[0])),
        "a run without its scene"
    );
}

#[test]
fn forged_results_are_refused_counted_and_redone_by_honest_workers() {
    let dir = TempDir::new("forged");
    let deployment = Deployment::new("forged", dir.join("results"));
    let _service = deployment.service();
    assert!(deployment.client(&["submit", E2E]).status.success());
    let refusals = forge_hand_ins(&deployment, "forger", &deployment.credentials("forger"), 3);
    assert_forgeries_refused(&refusals, "forger");
    let status = deployment.status(Some("e2e")).unwrap();
    assert_eq!(status[0]["rejected_hand_ins"]["forger"], 4);
    let _honest = deployment.worker("honest");
    wait_until_completed(&deployment, "e2e", Duration::from_secs(120));
    assert_exact(&deployment.results, "e2e");
    let runs = read_table(&deployment.results, "runs", "e2e");
    assert!(
        runs.iter().all(|r| r["worker"] == "honest"),
        "a forged row was stored"
    );
}

/// The jobs a worker says it ran, from its last line (`... stopped after N jobs ...`).
fn jobs_run_by(mut worker: Process) -> u64 {
    let status = worker.terminate(Duration::from_secs(30));
    assert!(
        status.is_some_and(|s| s.success()),
        "{} did not stop cleanly",
        worker.name
    );
    let mut text = String::new();
    use std::io::Read;
    worker
        .child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut text)
        .unwrap();
    jobs_ran_and_acked(&text).0
}

#[test]
fn leases_of_jobs_longer_than_the_lease_time_are_renewed_and_never_run_twice() {
    const SLOW: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/renew.toml");
    let dir = TempDir::new("renew");
    let mut deployment = Deployment::new("renew", dir.join("results"));
    // No audits: a sampled 16 M-cell scene is rebuilt by the coordinator on this 2-core
    // machine beside the two workers, and a 1 s lease leaves no room for a renewal
    // that a busy core delays. This test is about renewal.
    deployment.service_flags.extend(
        ["--lease-seconds", "1", "--audit-share", "0"]
            .iter()
            .map(|s| s.to_string()),
    );
    let _service = deployment.service();
    let workers: Vec<Process> = ["a", "b"]
        .iter()
        .map(|w| deployment.worker_with_stderr(w, std::process::Stdio::piped()))
        .collect();
    let started = Instant::now();
    assert!(deployment.client(&["submit", SLOW]).status.success());
    wait_for(Duration::from_secs(180), "slow completes", || {
        deployment.state("slow") == "completed"
    });
    let took = started.elapsed();
    let ran: u64 = workers.into_iter().map(jobs_run_by).sum();
    assert_eq!(
        ran, 3,
        "a job whose worker renewed its lease was leased again"
    );
    let runs = read_table(&deployment.results, "runs", "slow");
    assert_eq!(runs.len(), 6);
    eprintln!("3 slow jobs in {took:?} with a 1 s lease, each run once");
}

#[test]
fn the_service_logs_json_lines_that_rust_log_filters() {
    let dir = TempDir::new("logs");
    let deployment = Deployment::new("logs", dir.join("results"));
    const RUST_LOG: &str = "tactbench_service=debug,tactbench_bus=info,zenoh=error";
    let mut service = deployment.service_logging(&dir.join("service.log"), RUST_LOG, &[]);
    let worker = deployment.worker("logged");
    assert!(deployment
        .client(&["submit", E2E, "--wait"])
        .status
        .success());
    drop(worker);
    std::thread::sleep(Duration::from_millis(500));
    assert!(service
        .terminate(Duration::from_secs(20))
        .is_some_and(|s| s.success()));
    let text = std::fs::read_to_string(dir.join("service.log")).unwrap();
    let events: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON ({e}): {l}")))
        .collect();
    let has = |level: &str, message: &str| {
        events.iter().any(|e| {
            e["level"] == level
                && e["message"]
                    .as_str()
                    .is_some_and(|m| m.starts_with(message))
        })
    };
    for (level, message) in [
        ("INFO", "listening on"),
        ("INFO", "sweep submitted"),
        ("INFO", "worker joined"),
        ("DEBUG", "lease"),
        ("DEBUG", "flush committed"),
        ("INFO", "sweep completed"),
        ("INFO", "worker lost"),
    ] {
        assert!(has(level, message), "no {level} {message:?} in:\n{text}");
    }
    let completed = events
        .iter()
        .find(|e| e["message"] == "sweep completed")
        .unwrap();
    assert_eq!(
        (completed["sweep"].as_str(), completed["jobs"].as_u64()),
        (Some("e2e"), Some(JOBS as u64))
    );
    assert!(
        events.iter().all(|e| e["target"]
            .as_str()
            .is_some_and(|t| t.starts_with("tactbench"))),
        "RUST_LOG let other targets through"
    );
}

/// Seconds since the epoch of a JSON log event's `timestamp` (RFC 3339, UTC).
fn event_seconds(event: &serde_json::Value) -> f64 {
    let stamp = event["timestamp"].as_str().unwrap();
    let (date, time) = stamp.trim_end_matches('Z').split_once('T').unwrap();
    let day: Vec<i64> = date.split('-').map(|p| p.parse().unwrap()).collect();
    let (y, m, d) = (day[0] - i64::from(day[1] <= 2), day[1], day[2]);
    // Days from the civil date (Howard Hinnant's algorithm).
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + d - 1;
    let days = era * 146_097 + yoe * 365 + yoe / 4 - yoe / 100 + doy - 719_468;
    let clock: Vec<f64> = time.split(':').map(|p| p.parse().unwrap()).collect();
    days as f64 * 86_400.0 + clock[0] * 3600.0 + clock[1] * 60.0 + clock[2]
}

#[test]
fn the_slow_jobs_of_a_killed_worker_are_leased_again_within_three_seconds() {
    const SLOW: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/slow.toml");
    let dir = TempDir::new("release");
    let deployment = Deployment::new("release", dir.join("results"));
    const RUST_LOG: &str = "tactbench_service=debug,tactbench_bus=info,zenoh=error";
    let log = dir.join("service.log");
    let _service = deployment.service_logging(&log, RUST_LOG, &["--lease-seconds", "2"]);
    let mut doomed = deployment.worker("doomed");
    assert!(deployment.client(&["submit", SLOW]).status.success());
    wait_for(Duration::from_secs(30), "doomed holds every job", || {
        deployment
            .status(Some("slow"))
            .is_some_and(|s| s[0]["leased_jobs"] == 3)
    });
    let _heir = deployment.worker("heir");
    std::thread::sleep(Duration::from_secs(3)); // longer than a lease: renewals keep it
    let killed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    doomed.kill();
    // Until the heir holds a lease again; running the slow jobs to the end proves
    // nothing here (other tests complete sweeps after a kill) and took most of this
    // test's 25 s.
    let read_events = || -> (String, Vec<serde_json::Value>) {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        let events = text
            .lines()
            .filter_map(|l| serde_json::from_str(l).ok())
            .collect();
        (text, events)
    };
    let lost_and_leased_again = |events: &[serde_json::Value]| {
        let lost = events.iter().any(|e| {
            e["message"]
                .as_str()
                .is_some_and(|m| m.starts_with("worker lost"))
                && e["worker"] == "doomed"
        });
        lost && (events.iter()).any(|e| e["message"] == "lease" && e["worker"] == "heir")
    };
    wait_for(
        Duration::from_secs(30),
        "doomed is reported lost and the heir holds a lease",
        || lost_and_leased_again(&read_events().1),
    );
    let (text, events) = read_events();
    let leases_to = |worker: &str| -> Vec<f64> {
        events
            .iter()
            .filter(|e| e["message"] == "lease" && e["worker"] == worker)
            .map(event_seconds)
            .collect()
    };
    let heir = leases_to("heir");
    assert!(
        leases_to("doomed").len() == 3 && heir.iter().all(|&t| t >= killed - 0.5),
        "a job of the living doomed worker went to another: {text}"
    );
    let first = heir.iter().copied().fold(f64::INFINITY, f64::min);
    let delay = first - killed;
    eprintln!("the killed worker's jobs were leased again {delay:.3} s after kill -9");
    assert!(delay < 3.0, "{delay:.3} s");
    assert!(
        events.iter().any(|e| e["message"]
            .as_str()
            .is_some_and(|m| m.starts_with("worker lost"))
            && e["worker"] == "doomed"
            && e["requeued_jobs"].as_u64() > Some(0)),
        "no info line for the lost worker"
    );
}

#[test]
fn a_metrics_scrape_shows_the_counters_moving_during_a_sweep() {
    let dir = TempDir::new("metrics");
    let mut deployment = Deployment::new("metrics", dir.join("results"));
    let address = format!("127.0.0.1:{}", free_port());
    deployment
        .service_flags
        .extend(["--metrics".into(), address.clone()]);
    let _service = deployment.service();
    let before = scrape(&address);
    assert_eq!(before["tactbench_jobs_committed_total"], 0.0);
    assert!(deployment.client(&["submit", E2E]).status.success());
    let _worker = deployment.worker("m");
    wait_for(Duration::from_secs(120), "some jobs are done", || {
        deployment.done_jobs("e2e") >= 50
    });
    let during = scrape(&address);
    wait_until_completed(&deployment, "e2e", Duration::from_secs(240));
    let after = scrape(&address);
    let series = |m: &BTreeMap<String, f64>, name: &str| m.get(name).copied().unwrap_or(-1.0);
    for name in [
        "tactbench_jobs_leased_total",
        "tactbench_jobs_committed_total",
        "tactbench_runs_committed_total",
    ] {
        assert!(
            series(&before, name) < series(&during, name)
                && series(&during, name) <= series(&after, name),
            "{name}: {} {} {}",
            series(&before, name),
            series(&during, name),
            series(&after, name)
        );
    }
    assert_eq!(after["tactbench_jobs_committed_total"], JOBS as f64);
    assert_eq!(
        after["tactbench_runs_committed_total"],
        (JOBS * PLANNERS) as f64
    );
    assert_eq!(
        after["tactbench_sweep_done_jobs{sweep=\"e2e\"}"],
        JOBS as f64
    );
    assert_eq!(
        after["tactbench_sweep_total_jobs{sweep=\"e2e\"}"],
        JOBS as f64
    );
    assert!(after["tactbench_flush_seconds_count"] >= 1.0);
    assert_eq!(
        after["tactbench_flush_seconds_bucket{le=\"+Inf\"}"],
        after["tactbench_flush_seconds_count"]
    );
    assert_eq!(during["tactbench_active_workers"], 1.0);
    assert_eq!(after["tactbench_paused"], 0.0);
}

#[test]
fn a_coordinator_stopped_by_sigterm_commits_what_it_holds_exits_0_and_resumes() {
    let dir = TempDir::new("termservice");
    let deployment = Deployment::new("termservice", dir.join("results"));
    let mut service = deployment.service();
    let _workers: Vec<Process> = (1..=2)
        .map(|i| deployment.worker(&format!("t{i}")))
        .collect();
    assert!(deployment.client(&["submit", E2E_LONG]).status.success());
    wait_for(
        Duration::from_secs(120),
        "a third of the jobs are done",
        || deployment.done_jobs("e2e-long") >= (JOBS / 3) as u64,
    );
    let status = service.terminate(Duration::from_secs(30));
    assert!(status.is_some_and(|s| s.success()), "SIGTERM: {status:?}");
    // Everything it took in is committed: the manifest and the files agree.
    let manifest: serde_json::Value = serde_json::from_slice(
        &std::fs::read(layout::manifest_path(&deployment.results, "e2e-long")).unwrap(),
    )
    .unwrap();
    let rows = read_table(&deployment.results, "runs", "e2e-long").len() as u64;
    assert_eq!(manifest["runs_rows"].as_u64(), Some(rows));
    assert!(
        rows < (JOBS * PLANNERS) as u64,
        "the sweep ended before SIGTERM"
    );
    let _service = deployment.service();
    wait_until_completed(&deployment, "e2e-long", Duration::from_secs(180));
    assert_exact(&deployment.results, "e2e-long");
}

#[test]
fn an_idle_worker_is_told_when_there_is_work_again() {
    use tactbench_bus::{session, Keys};
    use tactbench_schemas::messages::{decode, encode, WorkReply, WorkRequest, PROTOCOL_VERSION};
    let dir = TempDir::new("wake");
    let deployment = Deployment::new("wake", dir.join("results"));
    let _service = deployment.service();
    runtime().block_on(async {
        let credentials = deployment.credentials("w");
        let config = session::client(&[deployment.endpoint()], false, 2000, &credentials).unwrap();
        let peer = session::open(config).await.unwrap();
        let keys = Keys::new(&deployment.prefix);
        let hints = peer
            .subscribe_latest(&keys.jobs_available(), 4)
            .await
            .unwrap();
        let ask = encode(&WorkRequest {
            v: PROTOCOL_VERSION,
            worker: "w".into(),
            host: "h".into(),
            threads: 1,
            planners: Vec::new(),
            memory_mib: None,
        });
        let timeout = Duration::from_secs(10);
        let pull = async || {
            let reply = peer
                .request(&keys.jobs_next("w"), ask.clone(), timeout)
                .await;
            decode::<WorkReply>(&reply.unwrap()).unwrap().leases
        };
        assert!(pull().await.is_empty(), "nothing submitted, nothing leased");
        assert!(
            tokio::time::timeout(Duration::from_millis(500), hints.next())
                .await
                .is_err(),
            "no hint while there is no work"
        );
        // Blocking here is fine: Zenoh runs the session on its own threads.
        assert!(deployment.client(&["submit", E2E]).status.success());
        let hint = tokio::time::timeout(timeout, hints.next()).await;
        assert!(matches!(hint, Ok(Some(_))), "no hint after the submit");
        assert_eq!(pull().await.len(), 1, "the hint came with work to lease");
        peer.close(Duration::from_secs(2)).await;
    });
}

const E2E_VERIFY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/e2e-verify.toml");

#[test]
fn verification_catches_every_corruption_among_verified_jobs_and_stores_none() {
    use tactbench_schemas::sweep::Sweep;
    let dir = TempDir::new("verify");
    let deployment = Deployment::new("verify", dir.join("results"));
    let _service = deployment.service();
    assert!(deployment.client(&["submit", E2E_VERIFY]).status.success());
    // The forger starts alone (so it runs many first results), the honest workers join
    // once it has results stored; from then on all three run first results and checks.
    let credentials = deployment.credentials("forger");
    let (corrupted, _honest) = std::thread::scope(|scope| {
        let forger = scope.spawn(|| {
            corrupting_worker(
                &deployment,
                "forger",
                &credentials,
                10,
                Duration::from_secs(240),
            )
        });
        wait_for(
            Duration::from_secs(120),
            "the forger stores 150 jobs",
            || deployment.done_jobs("e2e") >= 150,
        );
        let honest = [deployment.worker("honest"), deployment.worker("steady")];
        (forger.join().unwrap(), honest)
    });
    wait_until_completed(&deployment, "e2e", Duration::from_secs(120));
    assert_exact(&deployment.results, "e2e");

    let text = std::fs::read_to_string(E2E_VERIFY).unwrap();
    let sweep = Sweep::parse(&text, &|_| Ok(())).unwrap();
    // Which jobs were verified is the coordinator's secret: read from its folder here.
    let secret = tactbench_service::secret::Secret::read(&deployment.results).unwrap();
    let hash = tactbench_schemas::sweep::content_hash(&text);
    let verified = |id: &String| {
        sweep
            .job_index(id)
            .is_some_and(|j| secret.verifies(&sweep.name, &hash, j, sweep.verify))
    };
    let should_be_caught: BTreeSet<String> = corrupted
        .iter()
        .filter(|id| verified(id))
        .cloned()
        .collect();
    assert!(
        !should_be_caught.is_empty(),
        "the forger corrupted no verified job: {corrupted:?}"
    );

    let status = deployment.status(Some("e2e")).unwrap();
    let mismatches = status[0]["verification"]["mismatches"]
        .as_array()
        .unwrap()
        .clone();
    let caught: BTreeSet<String> = mismatches
        .iter()
        .map(|m| m["job_id"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        caught, should_be_caught,
        "each corrupted verified job is caught, no other"
    );
    eprintln!(
        "the forger corrupted {} jobs, {} of them verified; {} mismatches, all decided",
        corrupted.len(),
        should_be_caught.len(),
        mismatches.len()
    );
    for m in &mismatches {
        assert!(
            m["workers"]
                .as_array()
                .unwrap()
                .iter()
                .any(|w| w == "forger"),
            "{m}"
        );
        assert_eq!(m["field"], "runs.sensed_cubes", "{m}");
        assert!(
            m["kept"].is_string() && m["kept"] != "forger",
            "decided for an honest worker: {m}"
        );
    }
    for row in read_table(&deployment.results, "runs", "e2e") {
        if should_be_caught.contains(&row["job_id"]) {
            assert_ne!(
                row["worker"], "forger",
                "a mismatched row was stored: {row:?}"
            );
        }
    }
    let manifest =
        std::fs::read_to_string(layout::manifest_path(&deployment.results, "e2e")).unwrap();
    let manifest: serde_json::Value = serde_json::from_str(&manifest).unwrap();
    assert_eq!(manifest["mismatches"].as_array().unwrap(), &mismatches);

    let shown = deployment.client(&["status", "e2e"]);
    let shown = String::from_utf8_lossy(&shown.stdout);
    for id in &caught {
        assert!(
            shown.contains(&format!("mismatch in job {id}: workers")),
            "{shown}"
        );
    }
    let listed = deployment.client(&["workers"]);
    let listed = String::from_utf8_lossy(&listed.stdout);
    let mismatches_of = |worker: &str| -> u64 {
        let line = listed
            .lines()
            .find(|l| l.starts_with(worker))
            .unwrap_or_else(|| panic!("{listed}"));
        let columns: Vec<&str> = line.split_whitespace().collect();
        columns[columns.len() - 2].parse().unwrap()
    };
    assert_eq!(
        mismatches_of("honest") + mismatches_of("steady"),
        caught.len() as u64,
        "each mismatch is between the forger and one honest worker: {listed}"
    );
}

/// The bound search as a service sweep (`generator = "climb"`): two workers share the
/// climbs, the coordinator audits every climbed scene it can afford by climbing again, and
/// the study equals `tactbench run` row for row. The walk variant's theorem (2S + d on
/// every reached goal, docs/findings.md) holds on every climbed scene.
#[test]
fn a_climb_sweep_spreads_over_two_workers_is_audited_and_equals_tactbench_run() {
    const CLIMB: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/climb.toml");
    let dir = TempDir::new("climb");
    let mut deployment = Deployment::new("climb", dir.join("results"));
    let address = format!("127.0.0.1:{}", free_port());
    let flags = ["--metrics", &address, "--audit-share", "1"];
    (deployment.service_flags).extend(flags.iter().map(|s| s.to_string()));
    let _service = deployment.service();
    let _workers = [deployment.worker("w1"), deployment.worker("w2")];
    let submit = deployment.client(&["submit", CLIMB, "--wait"]);
    let stderr = String::from_utf8_lossy(&submit.stderr);
    assert!(submit.status.success(), "{stderr}");
    assert_exact_of(&deployment.results, "climb", 72, 3);
    assert_equals_tactbench_run(&deployment.results, CLIMB, "climb", &dir.join("local"));

    let metrics = scrape(&address);
    let audited = metrics.get("tactbench_scenes_audited_total").copied();
    assert!(audited.unwrap_or(0.0) >= 1.0, "{metrics:?}");
    let caught = metrics.get("tactbench_fabrications_caught_total").copied();
    assert_eq!(caught.unwrap_or(0.0), 0.0, "{metrics:?}");
    let scenes = read_table(&deployment.results, "scenes", "climb");
    assert!(
        scenes.iter().all(|s| s["generator"] == "climb"),
        "{scenes:?}"
    );
    let params: BTreeSet<&str> = scenes
        .iter()
        .map(|s| s["generator_params"].as_str())
        .collect();
    assert_eq!(
        params.len(),
        5,
        "2 densities x 2 climb planners, and the corridor construction: {params:?}"
    );
    assert!(params.iter().any(|p| p.contains("\"score\":\"corridor\"")));
    assert!(
        params.iter().all(|p| p.contains("\"steps\":30")),
        "{params:?}"
    );
    let runs = read_table(&deployment.results, "runs", "climb");
    let walks: Vec<_> = runs
        .iter()
        .filter(|r| r["planner_spec"] == "makepath:backtrack=walk" && r["status"] == "reached")
        .collect();
    assert!(walks.len() >= 32, "{} reached walk runs", walks.len());
    let reached = walks.len();
    for run in walks {
        let excess: i64 = run["excess"].parse().unwrap();
        assert!(excess <= 0, "walk over 2S + d on a climbed scene: {run:?}");
    }
    eprintln!(
        "climb sweep: {} scenes audited by climbing again, {reached} reached walk runs \
         within 2S + d",
        audited.unwrap_or(0.0)
    );
}
