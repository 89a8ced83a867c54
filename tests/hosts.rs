//! A sweep across "machines": the coordinator and two workers in their own network
//! namespaces on a bridge (needs root and `ip netns`, as on the CI machines; elsewhere the
//! test says why it is skipped). Mid-sweep one worker's link is cut for 10 s and the
//! coordinator is killed with -9 and restarted; the sweep still completes with exactly
//! the rows of `tactbench run`.

use std::path::Path;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};
use tactbench_testkit::*;

/// The Slurm and router tests' sweep (1,000 jobs, about 17 s on one core): it outlasts a
/// 10 s link cut and a coordinator restart even on an idle machine, where the worker
/// left connected needs about 15 s alone for what remains. `tactbench run` of it is made
/// once for all three.
const SWEEP: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/batch.toml");
const JOBS: u64 = 1_000;

#[test]
fn a_sweep_across_namespaces_survives_a_cut_link_and_a_killed_coordinator() {
    let network = match Network::new(&["c", "w1", "w2"], false) {
        Ok(network) => network,
        Err(why) => {
            premise_missing(&format!(
                "network namespaces are not available here ({why})"
            ));
            return;
        }
    };
    let dir = TempDir::new("hosts");
    let results = dir.join("results");
    let endpoint = format!("tcp/{}:7447", network.address(0));
    let prefix = format!("hosts-{}", std::process::id());
    let results_arg = results.to_string_lossy().into_owned();
    let service = || {
        let child = network
            .command(
                0,
                &binary("tactbench-service"),
                &["--listen", &endpoint, "--prefix", &prefix, "--insecure"],
            )
            .args(["--results", &results_arg])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        Process {
            child,
            name: "service".into(),
        }
    };
    let client = |args: &[&str]| -> Output {
        network
            .command(0, &binary("tactbench"), args)
            .args(["--connect", &endpoint, "--prefix", &prefix])
            .output()
            .unwrap()
    };
    let done = || -> Option<(u64, String)> {
        let out = client(&["status", "--json", "batch"]);
        let line = String::from_utf8_lossy(&out.stdout)
            .lines()
            .next()?
            .to_string();
        let status: serde_json::Value = serde_json::from_str(&line).ok()?;
        Some((
            status["done_jobs"].as_u64()?,
            status["state"].as_str()?.to_string(),
        ))
    };
    let mut coordinator = service();
    wait_for(Duration::from_secs(20), "the coordinator answers", || {
        client(&["status"]).status.success()
    });
    let _workers: Vec<Process> = [1, 2]
        .iter()
        .map(|&i| {
            let name = format!("w{i}");
            let child = network
                .command(
                    i,
                    &binary("tactbench-worker"),
                    &[
                        "--connect",
                        &endpoint,
                        "--prefix",
                        &prefix,
                        "--threads",
                        "1",
                        "--name",
                        &name,
                    ],
                )
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            Process { child, name }
        })
        .collect();
    assert!(client(&["submit", SWEEP]).status.success());
    wait_for(
        Duration::from_secs(120),
        "a tenth of the jobs are done",
        || done().is_some_and(|(n, _)| n >= JOBS / 10),
    );
    // Cut worker 1 off for 10 s; meanwhile kill the coordinator and start it again.
    let link = network.link(1);
    let cut = Instant::now();
    let down = network
        .command(1, Path::new("ip"), &["link", "set", &link, "down"])
        .status();
    assert!(down.unwrap().success());
    std::thread::sleep(Duration::from_secs(1));
    coordinator.kill();
    let before = done();
    coordinator = service();
    wait_for(
        Duration::from_secs(20),
        "the restarted coordinator answers",
        || client(&["status"]).status.success(),
    );
    let (so_far, _) = done().expect("the restarted coordinator knows the sweep");
    assert!(
        so_far < JOBS,
        "the sweep ended before the faults; make it longer ({before:?})"
    );
    std::thread::sleep(Duration::from_secs(10).saturating_sub(cut.elapsed()));
    let up = network
        .command(1, Path::new("ip"), &["link", "set", &link, "up"])
        .status();
    assert!(up.unwrap().success());
    wait_for(Duration::from_secs(240), "the sweep completes", || {
        done().is_some_and(|(_, state)| state == "completed")
    });
    drop(coordinator);

    assert_equals_tactbench_run(&results, SWEEP, "batch", &dir.join("local"));
}
