//! Integrity end to end: a dishonest worker written from the protocol (it drops whole
//! leases as failed, makes up consistent scenes, and is honest exactly where the old,
//! public verification would have looked) against the real service and two honest
//! workers. Nothing it made up may remain in the study, which must equal a `tactbench run`
//! of the same sweep row for row.

use std::time::Duration;
use tactbench_schemas::messages::ErrorCode;
use tactbench_testkit::*;

const E2E_VERIFY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/e2e-verify.toml");

/// The share of scenes the coordinator audits here: the dishonest worker fabricates
/// hundreds, so it escapes every audit with probability 0.8^k for k fabricated scenes
/// handed in (below 1e-9 from k = 93 on; its second lease alone holds more).
const AUDIT_SHARE: &str = "0.2";

#[test]
fn a_dishonest_worker_is_caught_and_the_study_equals_tactbench_run_row_for_row() {
    let dir = TempDir::new("dishonest");
    let mut deployment = Deployment::new("dishonest", dir.join("results"));
    let address = format!("127.0.0.1:{}", free_port());
    deployment.service_flags.extend(
        ["--metrics", &address, "--audit-share", AUDIT_SHARE]
            .iter()
            .map(|s| s.to_string()),
    );
    let _service = deployment.service();
    assert!(deployment.client(&["submit", E2E_VERIFY]).status.success());
    // The dishonest worker starts alone, so it gets the first leases.
    let credentials = deployment.credentials("forger");
    let told = dishonest_worker(
        &deployment,
        "forger",
        &credentials,
        Duration::from_secs(120),
    );
    assert!(told.caught, "never caught: {told:?}");
    assert!(told.failed_leases >= 1, "{told:?}");
    let impossible_failures = told
        .refusals
        .iter()
        .filter(|(code, m)| *code == ErrorCode::Invalid && m.contains("is always built"))
        .count() as u64;
    assert_eq!(
        impossible_failures, told.failed_leases,
        "every lease handed in as failed is refused: {:?}",
        told.refusals
    );
    let status = &deployment.status(Some("e2e")).unwrap()[0];
    let why = status["quarantined"]["forger"].as_str().unwrap_or_default();
    assert!(why.contains("scene audit"), "{status}");
    let audited = scrape(&address);

    let _honest = [deployment.worker("honest"), deployment.worker("steady")];
    wait_for(Duration::from_secs(240), "e2e completes", || {
        deployment.state("e2e") == "completed"
    });
    let status = &deployment.status(Some("e2e")).unwrap()[0];
    assert_eq!(status["state"], "completed", "{status}");
    assert_eq!(status["failed_jobs"], 0, "{status}");
    assert_eq!(status["disputed_jobs"], 0, "{status}");
    assert_exact(&deployment.results, "e2e");

    assert_equals_tactbench_run(&deployment.results, E2E_VERIFY, "e2e", &dir.join("local"));
    let runs = read_table(&deployment.results, "runs", "e2e");
    assert!(
        runs.iter().all(|r| r["worker"] != "forger"),
        "a row of the forger"
    );
    let shown = deployment.client(&["status", "e2e"]);
    let shown = String::from_utf8_lossy(&shown.stdout);
    assert!(
        shown.contains("worker forger quarantined (scene audit"),
        "{shown}"
    );

    let after = scrape(&address);
    let metric = |m: &std::collections::BTreeMap<String, f64>, name: &str| {
        m.get(name).copied().unwrap_or(-1.0)
    };
    assert_eq!(metric(&after, "tactbench_fabrications_caught_total"), 1.0);
    assert_eq!(metric(&after, "tactbench_quarantined_workers"), 1.0);
    eprintln!(
        "dishonest worker: {} leases handed in as failed (all refused), {} scenes made up \
         ({} acknowledged before it was caught, then removed), {} jobs honest; caught by \
         the audit of 1 of {} scenes audited before then ({} over the whole sweep, {} units \
         of audit work, {} held for a later audit); sweep {:.1} s",
        told.failed_leases,
        told.fabricated.len(),
        told.fabricated_acknowledged.len(),
        told.honest.len(),
        metric(&audited, "tactbench_scenes_audited_total"),
        metric(&after, "tactbench_scenes_audited_total"),
        metric(&after, "tactbench_audit_work_units_total"),
        metric(&after, "tactbench_audits_deferred_total"),
        status["elapsed_seconds"].as_f64().unwrap_or(0.0)
    );
}

/// A sweep whose scenes can fail (random endpoints at least 3 apart) but build.
const SPREAD: &str = r#"
name = "spread"
seed = 5
trials = 20
planners = ["bfs", "makepath"]

[[grid]]
dim = 2
side = 8
generator = "uniform"
density = 0.1
placement = "random"
min_distance = 3
"#;

/// A worker that reports every job of its lease failed, on scenes that may fail in
/// general but build: the coordinator generates them again and refuses the report, and
/// the study, completed by an honest worker, equals `tactbench run` row for row.
#[test]
fn failure_reports_of_scenes_that_build_are_refused_and_the_study_is_whole() {
    let dir = TempDir::new("false-failures");
    let sweep = dir.file("spread.toml", SPREAD);
    let deployment = Deployment::new("false-failures", dir.join("results"));
    let _service = deployment.service();
    assert!(deployment.client(&["submit", &sweep]).status.success());
    let credentials = deployment.credentials("dropper");
    let refusal = hand_in_all_failed(&deployment, "spread", "dropper", &credentials);
    let (code, message) = refusal.expect("the coordinator took made-up failures");
    assert_eq!(code, ErrorCode::Invalid, "{message}");
    assert!(message.contains("its scene builds"), "{message}");
    let _honest = deployment.worker("honest");
    wait_for(Duration::from_secs(120), "spread completes", || {
        deployment.state("spread") == "completed"
    });
    assert_exact_of(&deployment.results, "spread", 20, 2);
    assert_equals_tactbench_run(&deployment.results, &sweep, "spread", &dir.join("local"));
}
