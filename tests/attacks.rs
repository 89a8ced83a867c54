//! A patient attacker who reads the code, end to end on the real binaries: each test
//! reproduces one attack (numbered as in SECURITY.md's "What holds against a patient
//! attacker") from a raw client or worker written from PROTOCOL.md, and shows that what
//! it was after does not happen and the service still serves.

use std::time::{Duration, Instant};
use tactbench_schemas::messages::ErrorCode;
use tactbench_testkit::*;

/// Every job id of `sweep`'s runs rows that `worker` wrote.
fn rows_of(deployment: &Deployment, sweep: &str, worker: &str) -> usize {
    read_table(&deployment.results, "runs", sweep)
        .iter()
        .filter(|r| r["worker"] == worker)
        .count()
}

const VICTIM: &str = r#"
name = "victim"
seed = 3
trials = 400
planners = ["bfs"]

[[grid]]
dim = 2
side = 8
generator = "uniform"
density = 0.2
"#;

/// Attack 1. A 3-cell map sweep whose one job cannot be placed (its honest failure
/// report costs about 170,000 random draws to check) made the auditor's one slowest
/// rate so high that no scene of any sweep was audited again: a fabricator then got
/// 400 of 400 made-up scenes stored. Audits are priced by work and never skipped, so
/// after the same poison the fabricator is caught and none of its rows is stored.
#[test]
fn a_tiny_sweep_does_not_switch_audits_off_for_the_others() {
    let dir = TempDir::new("attack-poison");
    let deployment = Deployment::new("attack-poison", dir.join("results"));
    let _service = deployment.service();
    std::fs::create_dir_all(dir.join("maps")).unwrap();
    std::fs::write(
        dir.join("maps/tiny.map"),
        "type octile\nheight 1\nwidth 3\nmap\n..@\n",
    )
    .unwrap();
    let poison = dir.file(
        "poison.toml",
        "name = \"poison\"\nseed = 1\ntrials = 1\nplanners = [\"bfs\"]\n\n[[grid]]\ndim = 2\n\
         generator = \"map\"\nmap = \"maps/tiny.map\"\nplacement = \"random\"\nmin_distance = 2\n",
    );
    let submitted = deployment.client(&["submit", &poison]);
    assert!(submitted.status.success(), "{}", stderr(&submitted));
    let credentials = deployment.credentials("fabricator");
    let idle = (Duration::from_secs(2), Duration::from_secs(30));
    let first = fabricating_worker(
        &deployment,
        "fabricator",
        &credentials,
        &[],
        usize::MAX,
        idle,
    );
    assert_eq!(first.reported_failed, 1, "{first:?}");
    let victim = dir.file("victim.toml", VICTIM);
    assert!(deployment.client(&["submit", &victim]).status.success());
    let limits = (Duration::from_secs(5), Duration::from_secs(120));
    let told = fabricating_worker(
        &deployment,
        "fabricator",
        &credentials,
        &["victim"],
        400,
        limits,
    );
    assert!(
        told.caught,
        "{} of {} made-up scenes acknowledged and the fabricator never caught",
        told.acknowledged.len(),
        told.fabricated.len()
    );
    let _honest = [deployment.worker("honest"), deployment.worker("steady")];
    wait_for(Duration::from_secs(120), "the victim completes", || {
        deployment.state("victim") == "completed"
    });
    assert_eq!(rows_of(&deployment, "victim", "fabricator"), 0);
    assert_equals_tactbench_run(&deployment.results, &victim, "victim", &dir.join("local"));
    eprintln!(
        "attack 1: {} scenes made up, {} acknowledged, caught after the poison; 0 stored",
        told.fabricated.len(),
        told.acknowledged.len()
    );
}

const LARGE: &str = r#"
name = "large"
seed = 4
trials = 40
planners = ["bfs"]

[[grid]]
dim = 2
side = 600
generator = "uniform"
density = 0.1
"#;

/// Attack 2. Scenes too large to rebuild within one pause of the coordinator's loop
/// (600×600 here) were never audited, so 40 of 40 made-up ones were stored. A sampled
/// scene is now always checked: too large to rebuild here, its job is held until a
/// second worker's result agrees, and status says so meanwhile.
#[test]
fn scenes_too_large_to_rebuild_here_are_checked_by_a_second_worker() {
    let dir = TempDir::new("attack-large");
    let mut deployment = Deployment::new("attack-large", dir.join("results"));
    let address = format!("127.0.0.1:{}", free_port());
    deployment.service_flags.extend(
        [
            "--audit-share",
            "0.5",
            "--audit-budget",
            "0.001",
            "--metrics",
            &address,
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    let _service = deployment.service();
    let large = dir.file("large.toml", LARGE);
    assert!(deployment.client(&["submit", &large]).status.success());
    let credentials = deployment.credentials("fabricator");
    let limits = (Duration::from_secs(5), Duration::from_secs(180));
    let told = fabricating_worker(
        &deployment,
        "fabricator",
        &credentials,
        &["large"],
        40,
        limits,
    );
    assert_eq!(told.fabricated.len(), 40, "{told:?}");
    // The sampled scenes are held, not stored; the operator's metrics say how many
    // (status counts them as done, so that the fabricator cannot tell). Unless the one
    // rebuild off the loop (at the lowest priority, while the fabricator's own jobs run)
    // has already caught it: then its held jobs were dropped with it. Which comes first
    // depends on how the machine schedules the two, so either is the premise's outcome.
    let metrics = scrape(&address);
    let waiting = metrics.get("tactbench_held_jobs").copied().unwrap_or(0.0) as u64;
    let caught = metrics
        .get("tactbench_fabrications_caught_total")
        .copied()
        .unwrap_or(0.0) as u64;
    assert!(waiting >= 1 || caught >= 1, "{metrics:?}");
    let _honest = [deployment.worker("honest"), deployment.worker("steady")];
    wait_for(
        Duration::from_secs(240),
        "the large sweep completes",
        || deployment.state("large") == "completed",
    );
    // The outvoted made-up scenes are rebuilt here: the fabricator is quarantined, its
    // rows are removed and their jobs run again.
    wait_for(
        Duration::from_secs(120),
        "the fabricator is quarantined",
        || deployment.status(Some("large")).unwrap()[0]["quarantined"]["fabricator"].is_string(),
    );
    wait_for(
        Duration::from_secs(240),
        "the large sweep completes again",
        || {
            deployment.state("large") == "completed"
                && rows_of(&deployment, "large", "fabricator") == 0
        },
    );
    let done = &deployment.status(Some("large")).unwrap()[0];
    assert_eq!(done["disputed_jobs"], 0, "{done}");
    assert_eq!(rows_of(&deployment, "large", "fabricator"), 0);
    assert_equals_tactbench_run(&deployment.results, &large, "large", &dir.join("local"));
    eprintln!(
        "attack 2: 40 large scenes made up, {} acknowledged, {waiting} held for a second \
         worker ({caught} caught by a rebuild before that); 0 stored",
        told.acknowledged.len()
    );
}

const PROBED: &str = r#"
name = "probed"
seed = 9
trials = 128
planners = ["bfs", "makepath"]
verify = 0.25

[[grid]]
dim = 2
side = 6
generator = "uniform"
density = 0.2
"#;

/// Attack 3. Verified jobs came in blocks of 64, and a hand-in of held jobs was answered
/// at once while a buffered one waited for the flush (and `waiting_jobs` rose): a worker
/// that probed the first job of each block and cheated on the blocks that looked
/// unverified got 145 made-up rows stored with no mismatch. Now every job is drawn on
/// its own, every answer waits for the next flush, and status counts held jobs as done:
/// the probe learns nothing, and its made-up rows are compared as often as any.
#[test]
fn a_worker_cannot_tell_which_of_its_jobs_are_verified() {
    let dir = TempDir::new("attack-probe");
    let mut deployment = Deployment::new("attack-probe", dir.join("results"));
    // Every answer waits for a flush: 128 of them at 200 ms took half a minute.
    deployment.flush_ms = 40;
    let _service = deployment.service();
    let probed_sweep = dir.file("probed.toml", PROBED);
    assert!(deployment
        .client(&["submit", &probed_sweep])
        .status
        .success());
    let credentials = deployment.credentials("w1");
    let limit = Duration::from_secs(150);
    let probed = probing_worker(&deployment, "w1", &credentials, ("probed", 128), limit);
    assert_eq!(probed.len(), 128, "one job a lease");
    // What status said after each answer: one more job done, held or not.
    let done: Vec<(u64, u64)> = probed.iter().map(|p| p.done).collect();
    assert!(
        probed.iter().all(|p| p.done.1 == p.done.0 + 1),
        "done_jobs told held and buffered jobs apart: {done:?}"
    );
    let secret = tactbench_service::secret::Secret::read(&deployment.results).unwrap();
    let text = std::fs::read_to_string(&probed_sweep).unwrap();
    let hash = tactbench_schemas::sweep::content_hash(&text);
    let verified = |job: u64| secret.verifies("probed", &hash, job, 0.25);
    let corrupted: Vec<u64> = probed
        .iter()
        .filter(|p| p.corrupted)
        .map(|p| p.job)
        .collect();
    let caught = corrupted.iter().filter(|&&j| verified(j)).count();
    assert!(
        corrupted.len() >= 63 && caught >= 1,
        "{} jobs corrupted, {caught} of them verified",
        corrupted.len()
    );
    let _honest = [deployment.worker("honest"), deployment.worker("steady")];
    wait_for(
        Duration::from_secs(120),
        "the probed sweep completes",
        || deployment.state("probed") == "completed",
    );
    let status = &deployment.status(Some("probed")).unwrap()[0];
    let mismatches = status["verification"]["mismatch_count"]
        .as_u64()
        .unwrap_or(0);
    assert!(mismatches >= caught as u64, "{status}");
    // No row of a verified job the prober corrupted was stored as its.
    let runs = read_table(&deployment.results, "runs", "probed");
    for row in runs.iter().filter(|r| r["worker"] == "w1") {
        let id = row["job_id"].as_str();
        let job = tactbench_schemas::sweep::Sweep::parse(&text, &|_| Ok(()))
            .unwrap()
            .job_index(id)
            .unwrap();
        assert!(
            !(verified(job) && corrupted.contains(&job)),
            "{id} stored corrupted"
        );
    }
    let (held, plain): (Vec<&Probed>, Vec<&Probed>) = probed.iter().partition(|p| verified(p.job));
    let median = |mut v: Vec<Duration>| {
        v.sort();
        v.get(v.len() / 2).copied().unwrap_or_default()
    };
    eprintln!(
        "attack 3: {} jobs corrupted, {caught} verified and caught ({mismatches} mismatches); \
         answers: held median {:?}, buffered median {:?}",
        corrupted.len(),
        median(held.iter().map(|p| p.answered_in).collect()),
        median(plain.iter().map(|p| p.answered_in).collect()),
    );
}

const SHARED: &str = r#"
name = "shared"
seed = 8
trials = 520
planners = ["bfs"]

[[grid]]
dim = 2
side = 6
generator = "uniform"
density = 0.2
"#;

/// Attack 4. A worker that asks first held all 520 jobs and kept them by renewing: an
/// honest worker got none. Shares hold on renewal too (the leases beyond a worker's
/// share are not renewed, so they run out within one lease time), and workers that hold
/// leases count as present.
#[test]
fn a_hoarder_that_renews_keeps_only_its_fair_share() {
    let dir = TempDir::new("attack-hoard");
    let mut deployment = Deployment::new("attack-hoard", dir.join("results"));
    deployment
        .service_flags
        .extend(["--lease-seconds".to_string(), "4".to_string()]);
    let _service = deployment.service();
    let shared = dir.file("shared.toml", SHARED);
    assert!(deployment.client(&["submit", &shared]).status.success());
    let stop = std::sync::atomic::AtomicBool::new(false);
    let credentials = deployment.credentials("x");
    let (leased, still) = std::thread::scope(|scope| {
        let hoarder = scope.spawn(|| {
            hoard_and_renew(
                &deployment,
                "x",
                &credentials,
                &stop,
                Duration::from_secs(120),
            )
        });
        wait_for(
            Duration::from_secs(20),
            "the hoarder holds every job",
            || deployment.status(Some("shared")).unwrap()[0]["leased_jobs"] == 520,
        );
        // Stops the hoarder however this scope ends (a failed wait included).
        struct Stop<'a>(&'a std::sync::atomic::AtomicBool);
        impl Drop for Stop<'_> {
            fn drop(&mut self) {
                self.0.store(true, std::sync::atomic::Ordering::Relaxed);
            }
        }
        let _stop = Stop(&stop);
        let _honest = deployment.worker("honest");
        // Within one lease time (4 s) of the honest worker's arrival, the hoarder's
        // excess runs out and goes to it.
        wait_for(
            Duration::from_secs(30),
            "the honest worker runs its share",
            || deployment.status(Some("shared")).unwrap()[0]["done_jobs"].as_u64() >= Some(200),
        );
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        hoarder.join().unwrap()
    });
    assert_eq!(leased, 520);
    assert!(still <= 300, "the hoarder still holds {still} jobs");
    let _honest = deployment.worker("honest");
    wait_for(Duration::from_secs(60), "the sweep completes", || {
        deployment.state("shared") == "completed"
    });
    assert_exact_of(&deployment.results, "shared", 520, 1);
    eprintln!("attack 4: the hoarder took {leased} jobs and kept {still} by renewing");
}

/// Attack 6. A worker that handed in one lease saying it took 1 ns, claiming 1,024
/// threads, was leased 100,000 jobs, and a hand-in of that lease declaring 2.6 GB took
/// the service from 34 to 2,513 MiB: the cap on decompressed bytes grew with the lease.
/// Leases are now sized so that their rows fit 128 MiB and no stream may declare more
/// than 256 MiB, whatever the worker claims.
#[test]
fn a_big_lease_does_not_make_a_big_bomb() {
    let dir = TempDir::new("attack-big-lease");
    let deployment = Deployment::new("attack-big-lease", dir.join("results"));
    let service = deployment.service();
    let many = dir.file(
        "many.toml",
        "name = \"many\"\nseed = 2\ntrials = 200000\nplanners = [\"bfs\"]\n\n[[grid]]\n\
         dim = 2\nside = 4\ngenerator = \"empty\"\n",
    );
    assert!(deployment.client(&["submit", &many]).status.success());
    let credentials = deployment.credentials("w1");
    let (jobs, refused, size) = big_lease_bomb(&deployment, "many", "w1", &credentials);
    let peak = peak_rss_mib(service.child.id());
    assert!(jobs <= 16_384, "a lease of {jobs} jobs");
    let (code, message) = refused.expect("the bomb is refused");
    assert!(
        matches!(code, ErrorCode::Invalid | ErrorCode::Malformed),
        "{code:?}: {message}"
    );
    assert!(peak < 500.0, "the service peaked at {peak:.0} MiB");
    assert!(
        deployment.status(Some("many")).is_some(),
        "the service stopped answering"
    );
    eprintln!(
        "attack 6: a second lease of {jobs} jobs, a {size}-byte hand-in declaring its rows' \
         most; service peak {peak:.0} MiB"
    );
}

/// Attack 9. 64 sweeps naming a planner nobody offers, all from one client, stayed
/// running and the next client's submit was refused `unavailable`. A client may have at
/// most `--max-sweeps-per-client` sweeps running, and a sweep no worker present can
/// serve does not count against the coordinator's limit.
#[test]
fn one_client_cannot_lock_the_others_out() {
    if with_auth() {
        premise_missing("two client users are needed; the deployment's users file has one");
        return;
    }
    let dir = TempDir::new("attack-lockout");
    let mut deployment = Deployment::new("attack-lockout", dir.join("results"));
    deployment.service_flags.extend(
        ["--max-running-sweeps", "4", "--max-sweeps-per-client", "4"]
            .iter()
            .map(|s| s.to_string()),
    );
    let _service = deployment.service();
    let client = deployment.credentials("tester");
    let nobody = |i: usize| small_sweep(&format!("nobody-{i}"), "\"nobodys-planner\"");
    for i in 0..4 {
        assert_eq!(
            raw_submit_as(&deployment, &client, "mallory", &nobody(i)),
            None
        );
    }
    let (code, message) =
        raw_submit_as(&deployment, &client, "mallory", &nobody(4)).expect("refused");
    assert_eq!(code, ErrorCode::Unavailable);
    assert!(message.contains("--max-sweeps-per-client"), "{message}");
    // Mallory's sweeps wait for a planner nobody offers: they do not count against the
    // coordinator's four, so Alice runs four of her own.
    for i in 0..4 {
        let mine = small_sweep(&format!("alice-{i}"), "\"bfs\"");
        assert_eq!(
            raw_submit_as(&deployment, &client, "alice", &mine),
            None,
            "alice {i}"
        );
    }
    let (code, message) =
        raw_submit_as(&deployment, &client, "bob", &small_sweep("bob", "\"bfs\""))
            .expect("the fifth servable sweep is refused");
    assert_eq!(code, ErrorCode::Unavailable);
    assert!(message.contains("--max-running-sweeps"), "{message}");
}

/// Open descriptors of process `pid`.
fn open_files(pid: u32) -> usize {
    std::fs::read_dir(format!("/proc/{pid}/fd")).map_or(0, |d| d.count())
}

/// Attack 10. 1,100 idle connections to the unauthenticated metrics port took the
/// service's descriptors: it paused ("Too many open files") 69 times and its throughput
/// fell from 4,200 to 720 jobs/s. The metrics server now serves at most 16 connections at
/// once (the rest wait in the kernel's backlog) and drops idle ones after 1 s. The test
/// gives the service 256 descriptors and opens 300 idle connections (the attack's ratio;
/// 1,100 against 1,024 took a minute, as the connections past the backlog waited for the
/// server to drop 16 a second).
#[test]
fn idle_metrics_connections_never_take_the_services_descriptors() {
    let dir = TempDir::new("attack-metrics");
    let mut deployment = Deployment::new("attack-metrics", dir.join("results"));
    let address = format!("127.0.0.1:{}", free_port());
    deployment
        .service_flags
        .extend(["--metrics".to_string(), address.clone()]);
    let service = deployment.service();
    let pid = service.child.id();
    let descriptors = 256;
    let limit = libc::rlimit {
        rlim_cur: descriptors,
        rlim_max: descriptors,
    };
    // SAFETY: prlimit reads the struct passed and writes nothing (no old limit asked).
    let lowered = unsafe {
        libc::prlimit(
            pid as libc::pid_t,
            libc::RLIMIT_NOFILE,
            &limit,
            std::ptr::null_mut(),
        ) == 0
    };
    if !lowered {
        premise_missing("cannot lower the service's descriptor limit with prlimit");
        return;
    }
    let before = open_files(pid);
    let crowd: Vec<std::net::TcpStream> = (0..300)
        .filter_map(|_| std::net::TcpStream::connect(&address).ok())
        .collect();
    assert_eq!(crowd.len(), 300, "{} connections", crowd.len());
    let victim = dir.file("victim.toml", VICTIM);
    assert!(deployment.client(&["submit", &victim]).status.success());
    let during = open_files(pid);
    let _worker = deployment.worker("w1");
    wait_for(Duration::from_secs(60), "the victim completes", || {
        deployment.state("victim") == "completed"
    });
    let most = open_files(pid).max(during);
    drop(crowd);
    assert!(
        most <= before + 16 + 32,
        "{before} descriptors before the crowd, {most} with it"
    );
    assert_exact_of(&deployment.results, "victim", 400, 1);
    wait_for(Duration::from_secs(30), "metrics answer again", || {
        scrape(&address).contains_key("tactbench_jobs_leased_total")
    });
    eprintln!(
        "attack 10: 300 idle metrics connections, {descriptors} descriptors allowed; service \
         descriptors {before} → {most}"
    );
}

fn small_sweep(name: &str, planners: &str) -> String {
    format!(
        "name = \"{name}\"\nseed = 1\ntrials = 2\nplanners = [{planners}]\n\n[[grid]]\ndim = 2\n\
         side = 6\ngenerator = \"uniform\"\ndensity = 0.2\n"
    )
}

/// Attack 5. A raw submit naming a built-in planner with a parameter value it does not have
/// was accepted, and honest workers were charged a refusal per lease for ever. It is
/// refused at submit, naming the spec; an external name still waits for its worker.
#[test]
fn a_built_in_planner_spec_with_an_unknown_value_is_refused_at_submit() {
    let dir = TempDir::new("attack-spec");
    let deployment = Deployment::new("attack-spec", dir.join("results"));
    let _service = deployment.service();
    let client = deployment.credentials("tester");
    for (spec, wanted) in [
        (
            "makepath:backtrack=bogus",
            "parameter `backtrack` = `bogus`",
        ),
        ("bug2:colour=red", "unknown parameter `colour`"),
        ("bfs:x", "makes no sense"),
    ] {
        let toml = small_sweep("bogus", &format!("\"bfs\", \"{spec}\""));
        let refused = raw_submit(&deployment, &client, &toml, Vec::new());
        let Some((code, message)) = refused else {
            panic!("{spec} was accepted");
        };
        assert_eq!(code, ErrorCode::Invalid, "{spec}: {message}");
        assert!(
            message.contains("planners") && (message.contains(wanted) || spec == "bfs:x"),
            "{spec}: {message}"
        );
    }
    let external = small_sweep("external", "\"bfs\", \"tdfs:depth=3\"");
    assert_eq!(
        raw_submit(&deployment, &client, &external, Vec::new()),
        None
    );
    let status = deployment.status(Some("external")).expect("status answers");
    assert_eq!(
        status[0]["waiting_for_planners"],
        serde_json::json!(["tdfs"])
    );
    assert!(deployment
        .status(Some("bogus"))
        .is_none_or(|s| s.is_empty()));
}

/// Attack 7. A 48 MB sweep naming 8,000,000 planners was accepted and stalled the
/// coordinator. Every list of a sweep and its text are bounded, and a submit at each
/// bound's edge is refused at once, naming the field.
#[test]
fn sweeps_past_any_list_bound_are_refused_at_once_naming_the_field() {
    let dir = TempDir::new("attack-lists");
    let deployment = Deployment::new("attack-lists", dir.join("results"));
    let _service = deployment.service();
    let client = deployment.credentials("tester");
    let many = |n: usize, what: &str| vec![what; n].join(", ");
    let planners = small_sweep("many-planners", &many(65, "\"bfs\""));
    let values = (0..1025)
        .map(|v| (v % 50 + 2).to_string())
        .collect::<Vec<_>>();
    let axis = small_sweep("long-axis", "\"bfs\"")
        .replace("side = 6", &format!("side = [{}]", values.join(", ")));
    let grids = format!(
        "{}{}",
        small_sweep("many-grids", "\"bfs\""),
        "[[grid]]\ndim = 2\nside = 4\n".repeat(256)
    );
    let long = format!(
        "{}# {}\n",
        small_sweep("long-text", "\"bfs\""),
        "x".repeat(300 << 10)
    );
    for (toml, field) in [
        (&planners, "planners"),
        (&axis, "grid[0].side"),
        (&grids, "grid"),
        (&long, "text"),
    ] {
        let started = Instant::now();
        let refused = raw_submit(&deployment, &client, toml, Vec::new());
        let Some((code, message)) = refused else {
            panic!("a sweep past the {field} bound was accepted");
        };
        assert_eq!(code, ErrorCode::Invalid, "{message}");
        assert!(
            message.contains(field) && message.contains("more than the limit"),
            "{field}: {message}"
        );
        assert!(
            started.elapsed() < Duration::from_secs(5),
            "the refusal took {:?}",
            started.elapsed()
        );
    }
    let at_the_bounds = small_sweep("at-the-bounds", &many(64, "\"bfs\""));
    assert_eq!(
        raw_submit(&deployment, &client, &at_the_bounds, Vec::new()),
        None
    );
}

/// Processes whose command line holds `mark`.
fn processes_marked(mark: &str) -> Vec<u32> {
    (std::fs::read_dir("/proc").unwrap())
        .filter_map(|e| {
            let entry = e.ok()?;
            let pid: u32 = entry.file_name().to_str()?.parse().ok()?;
            let cmdline = std::fs::read(entry.path().join("cmdline")).ok()?;
            String::from_utf8_lossy(&cmdline)
                .contains(mark)
                .then_some(pid)
        })
        .collect()
}

/// The report of each run of the spy planner (tests/data/planners/spy.py): the words
/// between `REPORT` and `END` in its error text.
fn spy_reports(deployment: &Deployment, sweep: &str) -> Vec<Vec<String>> {
    let runs = read_table(&deployment.results, "runs", sweep);
    let spied: Vec<_> = runs.iter().filter(|r| r["planner_spec"] == "spy").collect();
    assert!(!spied.is_empty(), "no spy runs in {runs:?}");
    (spied.iter())
        .map(|r| {
            let error = &r["error"];
            let report = (error
                .split_once("REPORT ")
                .and_then(|(_, rest)| rest.split_once(" END")))
            .unwrap_or_else(|| panic!("no report in {error:?}"));
            report.0.split(' ').map(String::from).collect()
        })
        .collect()
}

/// Attack 12. A planner program ran as the worker's user: it read the worker's password
/// from its `--password-file` and from `/proc/<worker>/environ`, listed the worker's map
/// cache, and left daemons started with `setsid` running after the worker stopped. In
/// its sandbox it finds none of that, reaches no port on the machine, sees only its own
/// processes, and nothing it started outlives the worker. The same probe run with
/// `--unsandboxed-planners` finds all of it (so the probe can find what it looks for).
#[test]
fn a_planner_program_sees_no_secret_no_process_and_no_network_and_leaves_nothing_behind() {
    let dir = TempDir::new("attack-planner");
    let mut deployment = Deployment::new("attack-planner", dir.join("results"));
    // Users of its own, so that the worker logs in with a password file and the
    // variable, whatever TACTBENCH_TEST_AUTH says.
    let users = dir.file(
        "users.toml",
        "[[users]]\nname = \"spied\"\nrole = \"worker\"\npassword = \"spied-pw\"\n\
         [[users]]\nname = \"tester\"\nrole = \"client\"\npassword = \"tester-pw\"\n",
    );
    let tester = dir.file("tester.pw", "tester-pw\n");
    let password = dir.file("spied.pw", "spied-pw\n");
    deployment.service_flags = vec!["--users".into(), users];
    deployment.client_login = ["--user", "tester", "--password-file", &tester]
        .map(String::from)
        .to_vec();
    let _service = deployment.service();
    std::fs::create_dir_all(dir.join("maps")).unwrap();
    let room = format!(
        "type octile\nheight 8\nwidth 8\nmap\n{}",
        "........\n".repeat(8)
    );
    std::fs::write(dir.join("maps/room.map"), room).unwrap();
    let sweep = |name: &str| {
        dir.file(
            &format!("{name}.toml"),
            &format!(
                "name = \"{name}\"\nseed = 1\ntrials = 2\nplanners = [\"bfs\", \"spy\"]\n\n\
                 [[grid]]\ndim = 2\ngenerator = \"map\"\nmap = \"maps/room.map\"\n\
                 placement = \"random\"\nmin_distance = 2\n"
            ),
        )
    };
    let repository = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let spy = format!("{repository}/tests/data/planners/spy.py");
    let map_cache = dir.join("map-cache");
    let spied_worker = |mark: &str, more: &[&str]| {
        let command = format!(
            "spy=python3 {spy} {password} {} {} {mark}",
            map_cache.display(),
            deployment.port
        );
        let mut flags: Vec<String> = ["--user", "spied", "--password-file", &password]
            .map(String::from)
            .to_vec();
        flags.extend(["--map-cache".into(), map_cache.display().to_string()]);
        flags.extend(["--planner-cmd".into(), command]);
        // The test's folder (password, map cache) is shown: the sandbox must mask them.
        for shown in [repository, &dir.0.display().to_string()] {
            flags.extend(["--planner-files".into(), shown.to_string()]);
        }
        flags.extend(more.iter().map(|s| s.to_string()));
        let mut command = std::process::Command::new(binary("tactbench-worker"));
        command
            .args([
                "--connect",
                &deployment.endpoint(),
                "--prefix",
                &deployment.prefix,
            ])
            .args(["--threads", "1"])
            .args(&flags)
            .env("TACTBENCH_PASSWORD", "spied-pw")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        Process {
            child: command.spawn().expect("the worker starts"),
            name: "spied".into(),
        }
    };
    let run_spied = |name: &str, mark: &str, more: &[&str]| {
        let mut worker = spied_worker(mark, more);
        let submitted = deployment.client(&["submit", &sweep(name)]);
        assert!(submitted.status.success(), "{}", stderr(&submitted));
        wait_for(Duration::from_secs(60), "the sweep to complete", || {
            deployment.state(name) == "completed"
        });
        worker.terminate(Duration::from_secs(20));
        // Whatever the planner started is gone once its worker is (bounded: the kernel
        // runs killed processes to their end in a moment).
        let until = Instant::now() + Duration::from_secs(10);
        let mut left = processes_marked(mark);
        while !left.is_empty() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(50));
            left = processes_marked(mark);
        }
        for pid in &left {
            let _ = std::process::Command::new("kill")
                .args(["-KILL", &pid.to_string()])
                .status();
        }
        (spy_reports(&deployment, name), left)
    };
    let pid = std::process::id();
    let (reports, left) = run_spied("sandboxed", &format!("spy-daemon-{pid}-in"), &[]);
    for report in &reports {
        for word in report {
            assert!(
                !["password:", "worker:", "network"]
                    .iter()
                    .any(|w| word.starts_with(w)),
                "the sandboxed planner found {word}: {report:?}"
            );
        }
        assert!(
            report.contains(&"maps:0".to_string())
                || !report.iter().any(|w| w.starts_with("maps:")),
            "{report:?}"
        );
        let processes: usize = (report.iter())
            .find_map(|w| w.strip_prefix("processes:")?.parse().ok())
            .unwrap();
        assert!(processes <= 4, "it sees {processes} processes: {report:?}");
    }
    assert!(left.is_empty(), "daemons outlived the worker: {left:?}");
    // The same probe without a sandbox: everything above is found.
    let (reports, left) = run_spied(
        "unsandboxed",
        &format!("spy-daemon-{pid}-out"),
        &["--unsandboxed-planners"],
    );
    let found: std::collections::BTreeSet<&str> = (reports.iter().flatten())
        .map(|w| w.split(':').next().unwrap())
        .collect();
    let cached = |w: &String| w.strip_prefix("maps:").is_some_and(|n| n != "0");
    assert!(reports.iter().flatten().any(cached), "{reports:?}");
    for what in ["password", "worker", "network"] {
        assert!(
            found.contains(what),
            "unsandboxed, {what} not found: {reports:?}"
        );
    }
    assert!(
        reports.iter().flatten().any(|w| w == "password:spied-pw"),
        "{reports:?}"
    );
    assert!(
        !left.is_empty(),
        "unsandboxed, the daemon was expected to outlive the worker"
    );
}

/// Resident memory of process `pid`, in bytes (`VmRSS`).
fn resident_bytes(pid: u32) -> u64 {
    status_kib(pid, "VmRSS") * 1024
}

/// Attack 8. Each 1.5 KB submit naming 16 stored maps of 15 MB cost the service 232 MiB,
/// held until a restart, and a worker leased jobs of six such sweeps kept six copies. A
/// map is now held once by hash, however many sweeps name it, and let go when no running
/// sweep does; a worker keeps each map once and at most eight sweeps.
#[test]
fn sweeps_naming_the_same_maps_hold_them_once_and_ended_sweeps_none() {
    let dir = TempDir::new("attack-maps");
    let mut deployment = Deployment::new("attack-maps", dir.join("results"));
    let address = format!("127.0.0.1:{}", free_port());
    deployment
        .service_flags
        .extend(["--metrics".to_string(), address.clone()]);
    let service = deployment.service();
    // Four maps of 4 MB (2,000 × 2,000 cells), each with its own blocked cell.
    std::fs::create_dir_all(dir.join("maps")).unwrap();
    let mut map_bytes = 0;
    let mut grids = String::new();
    for i in 0..4 {
        let mut rows = vec![".".repeat(2000); 2000];
        rows[1000].replace_range(i..i + 1, "@");
        let text = format!(
            "type octile\nheight 2000\nwidth 2000\nmap\n{}\n",
            rows.join("\n")
        );
        map_bytes += text.len() as u64;
        std::fs::write(dir.join(&format!("maps/m{i}.map")), text).unwrap();
        grids.push_str(&format!(
            "\n[[grid]]\ndim = 2\ngenerator = \"map\"\nmap = \"maps/m{i}.map\"\n\
             placement = \"corners\"\n"
        ));
    }
    let held = || scrape(&address)["tactbench_map_bytes_held"] as u64;
    let pid = service.child.id();
    let mut resident = Vec::new();
    let sweeps = 12;
    for s in 0..sweeps {
        let sweep = dir.file(
            &format!("maps{s}.toml"),
            &format!("name = \"maps{s}\"\nseed = {s}\ntrials = 1\nplanners = [\"bfs\"]\n{grids}"),
        );
        let submitted = deployment.client(&["submit", &sweep]);
        assert!(submitted.status.success(), "{}", stderr(&submitted));
        resident.push(resident_bytes(pid));
        assert_eq!(held(), map_bytes, "after {} sweeps, the maps once", s + 1);
    }
    // The first submits set up the allocator's working set (measured: 54 → 106 MB, then
    // flat, though under load it settled only at the fifth: 69 → 107 MB); each later one
    // used to add a copy of the maps (b0671cf: 53 → 305 MB). The held bytes above are
    // exact; resident memory is the allocator's, so it is held to less than half the
    // copies the old service kept.
    let grown = resident[sweeps - 1].saturating_sub(resident[1]);
    let copies_before = (sweeps - 2) as u64;
    eprintln!(
        "attack 8: {sweeps} sweeps naming 4 maps ({} MB): map bytes held {} MB, service \
         resident after each submit (MB): {:?}",
        map_bytes >> 20,
        held() >> 20,
        resident.iter().map(|r| r >> 20).collect::<Vec<_>>()
    );
    assert!(
        grown < copies_before / 2 * map_bytes,
        "the service grew by {grown} bytes over {} more sweeps (maps: {map_bytes})",
        sweeps - 2
    );
    // The sweeps run; once they end (and after the others are cancelled) no map is held.
    let _worker = deployment.worker("w1");
    wait_for(
        Duration::from_secs(120),
        "the first sweep completes",
        || deployment.state("maps0") == "completed",
    );
    for s in 1..sweeps {
        let name = format!("maps{s}");
        if deployment.state(&name) != "completed" {
            assert!(deployment.client(&["cancel", &name]).status.success());
        }
    }
    // Bounded, not timed: a cancelled sweep's map is let go when the worker hands in the
    // lease it still runs (a BFS over 4 M cells), which took over 10 s once with the other
    // end-to-end tests beside it.
    wait_for(Duration::from_secs(60), "no map held", || held() == 0);
}

/// Attack 11. A map job was estimated by its text's length (`voxel 490 490 490` is 18
/// bytes), so jobs far over a worker's memory budget ran, several at once; and a job over
/// the whole budget ran anyway. Estimates now come from the map's box, a worker tells the
/// coordinator its budget, no job estimated over it is leased to it, and `status` says
/// how much memory the jobs that wait need.
#[test]
fn a_job_over_a_workers_memory_budget_is_not_leased_to_it() {
    let dir = TempDir::new("attack-memory");
    let deployment = Deployment::new("attack-memory", dir.join("results"));
    let _service = deployment.service();
    std::fs::create_dir_all(dir.join("maps")).unwrap();
    // An empty 200³ voxel map: 202³ frame cubes, 24 bytes each: 189 MiB by its box.
    std::fs::write(dir.join("maps/big.3dmap"), "voxel 200 200 200\n").unwrap();
    let sweep = dir.file(
        "mixed.toml",
        "name = \"mixed\"\nseed = 2\ntrials = 3\nplanners = [\"bfs\"]\n\n\
         [[grid]]\ndim = 2\nside = 8\ngenerator = \"uniform\"\ndensity = 0.1\n\n\
         [[grid]]\ndim = 3\ngenerator = \"map\"\nmap = \"maps/big.3dmap\"\nplacement = \"corners\"\n",
    );
    let submitted = deployment.client(&["submit", &sweep]);
    assert!(submitted.status.success(), "{}", stderr(&submitted));
    let small = ["--max-job-memory-mib", "100"].map(String::from);
    let _small = deployment.worker_with("a", &small, std::process::Stdio::null());
    let mut waiting = None;
    wait_for(
        Duration::from_secs(60),
        "the small jobs done and the big ones waiting",
        || {
            let status = deployment.status(Some("mixed")).unwrap_or_default();
            let Some(status) = status.first() else {
                return false;
            };
            waiting = status.get("waiting_for_memory").cloned();
            status["done_jobs"] == 3 && waiting.is_some()
        },
    );
    let waiting = waiting.unwrap();
    assert_eq!(waiting["jobs"], 3, "{waiting}");
    assert_eq!(waiting["mib"], 189, "{waiting}");
    let told = deployment.client(&["status", "mixed"]);
    assert!(
        stdout(&told).contains("3 jobs wait for a worker with at least 189 MiB"),
        "{}",
        stdout(&told)
    );
    let _big = deployment.worker("b");
    wait_for(Duration::from_secs(120), "the sweep completes", || {
        deployment.state("mixed") == "completed"
    });
    let runs = read_table(&deployment.results, "runs", "mixed");
    for run in &runs {
        let big = run["dim"] == "3";
        assert_eq!(run["worker"], if big { "b" } else { "a" }, "{run:?}");
    }
    assert_eq!(runs.len(), 6);
}

/// Attack 11, its last part. Zenoh reassembles a message whole, up to the link limit (513
/// MiB), before access control or the coordinator sees it: a reader's denied 400 MB
/// messages raised the service's peak by about 750 MiB. Hand-ins and submits over 4 MiB
/// now come in parts (PROTOCOL.md, *Parts*), and the coordinator's links take nothing
/// over 4.25 MiB from anyone: what is larger is dropped before it is reassembled, while
/// the same bytes in parts reach the coordinator, which answers them.
#[test]
fn messages_over_a_part_are_dropped_unassembled_whoever_sends_them() {
    use tactbench_bus::call::CallError;
    use tactbench_bus::session::{self, Credentials};
    use tactbench_bus::Keys;
    let dir = TempDir::new("attack-sizes");
    let users = dir.file(
        "users.toml",
        "[[users]]\nname = \"w1\"\nrole = \"worker\"\npassword = \"w1-pw\"\n\n\
         [[users]]\nname = \"rita\"\nrole = \"reader\"\npassword = \"rita-pw\"\n\n\
         [[users]]\nname = \"alice\"\nrole = \"client\"\npassword = \"alice-pw\"\n",
    );
    let mut deployment = Deployment::new("attack-sizes", dir.join("results"));
    deployment.service_flags = vec!["--users".into(), users];
    let alice = dir.file("alice.pw", "alice-pw\n");
    deployment.client_login = ["--user", "alice", "--password-file", &alice]
        .map(String::from)
        .to_vec();
    let service = deployment.service();
    let pid = service.child.id();
    let login = |user: &str| Credentials {
        user: Some((user.to_string(), format!("{user}-pw"))),
        ..Default::default()
    };
    let keys = Keys::new(&deployment.prefix);
    let endpoint = deployment.endpoint();
    let open = |user: &str| {
        let config =
            session::client(std::slice::from_ref(&endpoint), false, 2000, &login(user)).unwrap();
        session::open(config)
    };
    let runtime = runtime();
    let peak_before = status_kib(pid, "VmHWM");
    // A message Zenoh drops is never answered: each waits out its timeout, all at once.
    let timeout = Duration::from_secs(4);
    let (reader_replies, whole) = runtime.block_on(async {
        let (reader, worker) = (open("rita").await.unwrap(), open("w1").await.unwrap());
        let big = vec![b' '; 400 << 20];
        let one = |peer: &tactbench_bus::Peer, key: String, bytes: Vec<u8>| {
            let peer = peer.clone();
            async move {
                peer.request_in_one_message(&key, bytes, timeout)
                    .await
                    .map(|b| b.len())
            }
        };
        // Denied by access control, and allowed (status) but far over any message's size;
        // and a worker's 9 MB (not a hand-in) sent whole.
        let (denied, status, whole) = tokio::join!(
            one(&reader, keys.sweeps_submit("rita"), big.clone()),
            one(&reader, keys.sweeps_status(), big),
            one(&worker, keys.results_submit("w1"), vec![7u8; 9 << 20]),
        );
        reader.close(Duration::from_secs(2)).await;
        worker.close(Duration::from_secs(2)).await;
        (vec![denied, status], whole)
    });
    let peak_after = status_kib(pid, "VmHWM");
    eprintln!(
        "attack 11, message sizes: the service's peak before a reader's two 400 MB messages \
         {} MiB, after {} MiB; replies {reader_replies:?}",
        peak_before >> 10,
        peak_after >> 10
    );
    assert!(
        peak_after - peak_before < 64 << 10,
        "the service's peak grew by {} MiB",
        (peak_after - peak_before) >> 10
    );
    for reply in reader_replies.iter().chain([&whole]) {
        assert!(
            matches!(reply, Err(CallError::NoResponder | CallError::Timeout)),
            "{reply:?}"
        );
    }
    // The same 9 MB in parts: joined, and answered.
    let (in_parts, answers) = runtime.block_on(async {
        let worker = open("w1").await.unwrap();
        let key = keys.results_submit("w1");
        let in_parts = worker.request(&key, vec![7u8; 9 << 20], timeout).await;
        let answers = worker.coordinator_answers(&keys).await;
        worker.close(Duration::from_secs(2)).await;
        (in_parts.map(|b| b.len()), answers)
    });
    match in_parts {
        Err(CallError::Remote(e)) => assert_eq!(e.code, ErrorCode::Malformed, "{}", e.message),
        other => panic!("the parts were not joined and answered: {other:?}"),
    }
    assert!(answers, "the service answers");
    let peak_end = status_kib(pid, "VmHWM");
    assert!(
        peak_end - peak_before < 64 << 10,
        "the service's peak grew by {} MiB",
        (peak_end - peak_before) >> 10
    );
}

/// A service that audits every scene (share and budget 1) with sweep `sweep` submitted.
fn auditing_everything(tag: &str, sweep: &str) -> (TempDir, Deployment, Process) {
    let dir = TempDir::new(tag);
    let mut deployment = Deployment::new(tag, dir.join("results"));
    (deployment.service_flags)
        .extend(["--audit-share", "1", "--audit-budget", "1"].map(String::from));
    let service = deployment.service();
    let submitted = deployment.client(&["submit", &dir.file("sweep.toml", sweep)]);
    assert!(submitted.status.success(), "{}", stderr(&submitted));
    (dir, deployment, service)
}

/// Attack 14. With `record_paths` a worker hands in honest rows and one forged path per
/// lease: one that starts beside the scene's start, one a move short of its row, and one
/// that walks straight through the obstacles to the goal in the row's number of moves
/// (a path every intake check but the scene's own cubes accepts). The first two are
/// refused on intake naming the path; the audit, which walks the paths of the scenes it
/// builds again, catches the third. Nothing of the worker's is stored.
#[test]
fn forged_paths_are_refused_and_a_path_through_walls_is_caught() {
    let (_dir, deployment, _service) = auditing_everything(
        "attack-paths",
        "name = \"e2e\"\nseed = 5\ntrials = 90\nplanners = [\"bfs\", \"makepath\"]\n\
         record_paths = true\n\n[[grid]]\ndim = 2\nside = 12\ngenerator = \"uniform\"\n\
         density = 0.3\nboundary = \"walled\"\n",
    );
    let credentials = deployment.credentials("pathfinder");
    let lies = [
        PathLie::MovedStart,
        PathLie::DroppedMove,
        PathLie::ThroughWalls,
    ];
    let told = forge_paths(&deployment, "pathfinder", &credentials, &lies);
    let says = [
        "start is not the scene's start",
        "moves stored",
        "a stored path of job",
    ];
    for ((lie, told), says) in lies.iter().zip(&told).zip(says) {
        let (code, message) = told
            .as_ref()
            .unwrap_or_else(|| panic!("{lie:?} was stored"));
        assert_eq!(*code, ErrorCode::Invalid, "{lie:?}: {message}");
        assert!(message.contains(says), "{lie:?}: {message}");
    }
    assert_eq!(rows_of(&deployment, "e2e", "pathfinder"), 0);
    eprintln!("attack 14: forged paths refused: {told:?}");
}

/// Attack 14, the large-scene half: in scenes too large to rebuild on the coordinator's
/// loop (600×600), a path through the walls with honest rows is held with its job, and
/// the rebuild off the loop walks the held paths too: the worker is caught and none of
/// its rows is stored.
#[test]
fn a_path_through_walls_in_a_scene_too_large_for_the_loop_is_caught_off_it() {
    let text = LARGE
        .replace("name = \"large\"", "name = \"e2e\"\nrecord_paths = true")
        .replace("trials = 40", "trials = 6");
    let (_dir, deployment, _service) = auditing_everything("attack-large-paths", &text);
    let credentials = deployment.credentials("pathfinder");
    let told = forge_paths(
        &deployment,
        "pathfinder",
        &credentials,
        &[PathLie::ThroughWalls],
    );
    // Held, not refused: the scene cannot be rebuilt within one pause of the loop.
    assert!(told[0].is_none(), "{told:?}");
    wait_for(
        Duration::from_secs(120),
        "the path forger is quarantined",
        || deployment.status(Some("e2e")).unwrap()[0]["quarantined"]["pathfinder"].is_string(),
    );
    let reason = deployment.status(Some("e2e")).unwrap()[0]["quarantined"]["pathfinder"].clone();
    assert!(
        reason.to_string().contains("enters a blocked cube"),
        "{reason}"
    );
    assert_eq!(rows_of(&deployment, "e2e", "pathfinder"), 0);
}
