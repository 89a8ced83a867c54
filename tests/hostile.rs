//! Hostile input and limits, end to end on the real binaries: a sweep is data, never a
//! key to a machine. Each test reproduces an attack from a raw client or worker, shows
//! the refusal, and shows the service still serving.

use std::time::{Duration, Instant};
use tactbench_schemas::map_content::map_sha256;
use tactbench_schemas::messages::{ErrorCode, MapText, PROTOCOL_VERSION};
use tactbench_testkit::*;

/// A 24×18 map with walls and a few rooms (MovingAI `.map`).
fn arena() -> String {
    let mut rows = Vec::new();
    for y in 0..18 {
        let row: String = (0..24)
            .map(|x| {
                let wall = (x == 8 && y != 3 && y != 14) || (y == 9 && x > 12 && x != 20);
                if wall || (x + 3 * y) % 17 == 0 {
                    '@'
                } else {
                    '.'
                }
            })
            .collect();
        rows.push(row);
    }
    format!(
        "type octile\nheight 18\nwidth 24\nmap\n{}\n",
        rows.join("\n")
    )
}

const MAP_SWEEP: &str = r#"
name = "arena"
seed = 11
trials = 12
planners = ["bfs", "makepath", "bug2"]

[[grid]]
dim = 2
generator = "map"
map = "maps/arena.map"
boundary = ["walled", "open"]
placement = "random"
min_distance = 10
"#;

#[test]
fn a_map_sweep_runs_on_workers_without_the_file_is_audited_and_equals_a_local_run() {
    let dir = TempDir::new("map-sweep");
    std::fs::create_dir_all(dir.join("maps")).unwrap();
    dir.file("maps/arena.map", &arena());
    let sweep = dir.file("arena.toml", MAP_SWEEP);
    let mut deployment = Deployment::new("map-sweep", dir.join("results"));
    // Every map scene is audited (the coordinator holds the map by content).
    let address = format!("127.0.0.1:{}", free_port());
    let flags = ["--metrics", &address, "--audit-share", "1"];
    (deployment.service_flags).extend(flags.iter().map(|s| s.to_string()));
    let _service = deployment.service();
    let caches = [dir.join("cache-w1"), dir.join("cache-w2")];
    // The workers run in this crate's folder, where there is no maps/arena.map.
    assert!(!std::path::Path::new("maps/arena.map").exists());
    let _workers: Vec<Process> = ["w1", "w2"]
        .iter()
        .zip(&caches)
        .map(|(name, cache)| {
            let flags = vec!["--map-cache".to_string(), cache.to_string_lossy().into()];
            deployment.worker_with(name, &flags, std::process::Stdio::null())
        })
        .collect();
    let submitted = deployment.client(&["submit", &sweep, "--wait"]);
    assert!(submitted.status.success(), "{}", stderr(&submitted));
    let status = &deployment.status(Some("arena")).unwrap()[0];
    assert_eq!(status["state"], "completed", "{status}");
    assert_eq!(status["failed_jobs"], 0, "{status}");
    assert_exact_of(&deployment.results, "arena", 24, 3);
    assert_equals_tactbench_run(&deployment.results, &sweep, "arena", &dir.join("local"));
    let metrics = scrape(&address);
    let metric = |name: &str| metrics.get(name).copied().unwrap_or(-1.0);
    // Each of the 24 scenes is drawn (share 1) and rebuilt, at once or later as the
    // budget allows (a held job is not stored before): the sweep completed, so all were.
    let audited = metric("tactbench_scenes_audited_total");
    assert!(audited >= 24.0, "map scenes are audited: {metrics:?}");
    assert_eq!(
        metric("tactbench_fabrications_caught_total"),
        0.0,
        "honest map scenes pass their audits"
    );
    let hash = map_sha256(&arena());
    let kept = deployment.results.join("maps").join(format!("{hash}.map"));
    assert_eq!(std::fs::read_to_string(kept).unwrap(), arena());
    let cached = caches
        .iter()
        .filter(|c| c.join(format!("{hash}.map")).is_file())
        .count();
    assert!(cached >= 1, "no worker cached the map by its hash");
    let scenes = read_table(&deployment.results, "scenes", "arena");
    assert!(
        scenes.iter().all(|r| r["generator_params"].contains(&hash)
            && r["generator_params"].contains("maps/arena.map")),
        "{:?}",
        scenes[0]
    );
}

fn passwd_sweep(extra: &str) -> String {
    format!(
        "name = \"peek\"\nseed = 1\nplanners = [\"bfs\"]\n\n[[grid]]\ndim = 2\ngenerator = \"map\"\nmap = \"/etc/passwd\"\n{extra}"
    )
}

#[test]
fn a_sweep_never_makes_anyone_open_a_path_and_no_error_quotes_a_file() {
    let dir = TempDir::new("map-path");
    let deployment = Deployment::new("map-path", dir.join("results"));
    let _service = deployment.service();
    let client = deployment.credentials("tester");
    let refused = |toml: &str, maps: Vec<MapText>| {
        raw_submit(&deployment, &client, toml, maps).expect("refused")
    };
    // A path with no content: refused, nothing opened.
    let (code, message) = refused(&passwd_sweep(""), Vec::new());
    assert_eq!(code, ErrorCode::Invalid);
    assert!(message.contains("does not carry its content"), "{message}");
    // A hash whose text is not sent: refused.
    let fake = map_sha256("type octile\nheight 1\nwidth 1\nmap\n.\n");
    let table = format!("\n[map_sha256]\n\"/etc/passwd\" = \"{fake}\"\n");
    let (_, message) = refused(&passwd_sweep(&table), Vec::new());
    assert!(message.contains("was not sent"), "{message}");
    // The file's own content, sent with its right hash: not a map, and not quoted back.
    let passwd = std::fs::read_to_string("/etc/passwd").unwrap();
    let table = format!(
        "\n[map_sha256]\n\"/etc/passwd\" = \"{}\"\n",
        map_sha256(&passwd)
    );
    let sent = vec![MapText {
        v: PROTOCOL_VERSION,
        sha256: map_sha256(&passwd),
        text: passwd.clone(),
    }];
    let (_, message) = refused(&passwd_sweep(&table), sent);
    assert!(message.contains("line 1: expected"), "{message}");
    let first_line = passwd.lines().next().unwrap();
    assert!(!message.contains(first_line), "quotes the file: {message}");
    // A text that does not hash to what it claims.
    let lie = vec![MapText {
        v: PROTOCOL_VERSION,
        sha256: fake.clone(),
        text: "type octile\nheight 1\nwidth 1\nmap\n@\n".into(),
    }];
    let table = format!("\n[map_sha256]\n\"/etc/passwd\" = \"{fake}\"\n");
    let (_, message) = refused(&passwd_sweep(&table), lie);
    assert!(message.contains("hashes to"), "{message}");
    // The honest client refuses a FIFO at once instead of blocking on it.
    let fifo = dir.join("pipe.map");
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let sweep = dir.file(
        "fifo.toml",
        "name = \"fifo\"\nseed = 1\nplanners = [\"bfs\"]\n\n[[grid]]\ndim = 2\ngenerator = \"map\"\nmap = \"pipe.map\"\n",
    );
    let started = Instant::now();
    let out = deployment.client(&["submit", &sweep]);
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("is not a regular file"),
        "{}",
        stderr(&out)
    );
    assert!(started.elapsed() < Duration::from_secs(20));
    assert!(
        deployment.status(None).is_some(),
        "the service stopped answering"
    );
    assert!(
        !deployment.results.join("sweeps").join("peek").exists(),
        "a refused sweep was stored"
    );
}

/// 520 jobs of 4 planners: the sweep the bomb is handed in for, which a real worker then
/// completes (tiny.toml's 160,000 rows took most of the test's time to read back).
const SMALL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/e2e.toml");

/// Without the cap on declared decompressed bytes the leased bomb took this service from
/// 17 MiB to 1,050 MiB (checked by disabling the cap); with it, nothing is decompressed.
#[test]
fn a_decompression_bomb_is_refused_before_it_is_decompressed() {
    let dir = TempDir::new("bomb");
    let deployment = Deployment::new("bomb", dir.join("results"));
    let service = deployment.service();
    assert!(deployment.client(&["submit", SMALL]).status.success());
    let name = sweep_name(SMALL);
    let before = peak_rss_mib(service.child.id());
    let credentials = deployment.credentials("x");
    let (unleased, size) = hand_in_bomb(&deployment, &name, "x", &credentials, false);
    let (code, message) = unleased.expect("refused");
    assert_eq!(code, ErrorCode::Invalid);
    assert!(message.contains("not leased"), "{message}");
    let (leased, _) = hand_in_bomb(&deployment, &name, "x", &credentials, true);
    let (_, message) = leased.expect("refused");
    assert!(message.contains("bytes decompressed"), "{message}");
    let peak = peak_rss_mib(service.child.id());
    eprintln!(
        "two hand-ins of {size} bytes whose ZSTD stream expands to 1 GiB: refused ({message}); \
         service peak RSS {before:.0} MiB before, {peak:.0} MiB after"
    );
    assert!(peak < 300.0, "the service's peak RSS reached {peak:.0} MiB");
    // Still serving: a real worker completes the sweep.
    let _worker = deployment.worker("w1");
    wait_for(Duration::from_secs(120), "the sweep completes", || {
        deployment.state(&name) == "completed"
    });
    assert_exact_of(&deployment.results, &name, 520, 4);
}

fn sweep_name(file: &str) -> String {
    let text = std::fs::read_to_string(file).unwrap();
    let line = text.lines().find(|l| l.starts_with("name")).unwrap();
    line.split('"').nth(1).unwrap().to_string()
}

#[test]
fn a_sweep_whose_job_count_overflows_is_refused_and_the_service_keeps_serving() {
    let dir = TempDir::new("overflow");
    let deployment = Deployment::new("overflow", dir.join("results"));
    let _service = deployment.service();
    let values = |n: u32| {
        (2..=n + 1)
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let densities = (1..=128)
        .map(|v| format!("0.{v:03}"))
        .collect::<Vec<_>>()
        .join(", ");
    let toml = format!(
        "name = \"huge\"\nseed = 1\nplanners = [\"bfs\"]\n\n[[grid]]\ndim = 2\nside = [{}]\n\
         generator = \"boxes\"\ndensity = [{densities}]\nmax_side = [{}]\nmax_radius = [{}]\n\
         radius = [{}]\nmin_distance = [{}]\nplacement = \"random\"\n",
        values(128),
        values(128),
        values(128),
        values(128),
        values(128)
    );
    assert!(toml.len() < 8 << 10, "{} bytes", toml.len());
    let client = deployment.credentials("tester");
    let (code, message) = raw_submit(&deployment, &client, &toml, Vec::new()).expect("refused");
    assert_eq!(code, ErrorCode::Invalid);
    assert!(message.contains("more than the limit"), "{message}");
    assert!(
        deployment.status(None).is_some(),
        "the service stopped answering"
    );
}

/// The inodes of the sockets process `pid` holds.
fn socket_inodes(pid: u32) -> Vec<String> {
    let Ok(fds) = std::fs::read_dir(format!("/proc/{pid}/fd")) else {
        return Vec::new();
    };
    fds.filter_map(|fd| std::fs::read_link(fd.ok()?.path()).ok())
        .filter_map(|target| {
            let target = target.to_string_lossy().into_owned();
            Some(
                target
                    .strip_prefix("socket:[")?
                    .strip_suffix(']')?
                    .to_string(),
            )
        })
        .collect()
}

/// The IP sockets (TCP or UDP, v4 or v6) among `inodes`, as their /proc/net lines.
fn ip_sockets(pid: u32, inodes: &[String]) -> Vec<String> {
    let mut found = Vec::new();
    for table in ["tcp", "tcp6", "udp", "udp6"] {
        let text = std::fs::read_to_string(format!("/proc/{pid}/net/{table}")).unwrap_or_default();
        for line in text.lines().skip(1) {
            let inode = line.split_whitespace().nth(9).unwrap_or_default();
            if inodes.iter().any(|i| i == inode) {
                found.push(format!("{table}: {line}"));
            }
        }
    }
    found
}

#[test]
fn tactbench_run_listens_nowhere_so_no_other_process_can_reach_it() {
    let dir = TempDir::new("run-closed");
    // The long sweep (7 s on one thread): the short one can end, 0.3 s after its start,
    // before its sockets were ever looked at.
    let sweep = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/e2e-long.toml");
    let mut run = std::process::Command::new(binary("tactbench"))
        .args(["run", sweep, "--threads", "1", "--results"])
        .arg(dir.join("results"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = run.id();
    let mut checked = 0;
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(60) && checked < 20 {
        if run.try_wait().unwrap().is_some() {
            break;
        }
        let inodes = socket_inodes(pid);
        let open = ip_sockets(pid, &inodes);
        assert!(open.is_empty(), "tactbench run holds IP sockets: {open:?}");
        checked += u32::from(!inodes.is_empty() || checked > 0);
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = run.kill();
    let _ = run.wait();
    assert!(
        checked > 0,
        "tactbench run ended before it could be looked at"
    );
}

#[test]
fn a_worker_claiming_four_billion_threads_gets_a_fair_share_only() {
    let dir = TempDir::new("hoard");
    let deployment = Deployment::new("hoard", dir.join("results"));
    let _service = deployment.service();
    let slow = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/e2e-long.toml");
    assert!(deployment.client(&["submit", slow]).status.success());
    let status = &deployment.status(None).unwrap()[0];
    let (name, total) = (
        status["sweep"].as_str().unwrap().to_string(),
        status["total_jobs"].as_u64().unwrap(),
    );
    let _honest = deployment.worker("w1");
    wait_for(
        Duration::from_secs(30),
        "the honest worker holds a lease",
        || deployment.status(Some(&name)).unwrap()[0]["leased_jobs"].as_u64() > Some(0),
    );
    let leased = hoard(&deployment, "x", &deployment.credentials("x"), 20);
    eprintln!("20 requests for u32::MAX threads leased {leased} of {total} jobs");
    assert!(leased > 0, "the hoarder got nothing at all");
    assert!(
        leased <= total.div_ceil(2),
        "the hoarder holds {leased} of {total} jobs with one other worker present"
    );
    assert!(deployment.status(None).is_some());
}

const HUGE_JOBS: &str = r#"
name = "huge-jobs"
seed = 5
trials = 2
planners = ["dstar-lite"]

[limits]
seconds = 3

[[grid]]
dim = 3
side = 490
generator = "empty"
"#;

/// The peak resident memory of a process that is still running, or 0 once it is gone.
fn peak_or_zero(pid: u32) -> f64 {
    if std::path::Path::new(&format!("/proc/{pid}/status")).exists() {
        peak_rss_mib(pid)
    } else {
        0.0
    }
}

/// With a budget of 30,000 MiB (both jobs at once) the same worker peaked at 4,386 MiB;
/// with 3,000 MiB it runs them one after the other (2,444 MiB).
#[test]
fn jobs_of_490_cubed_run_one_at_a_time_within_the_memory_budget_and_the_time_limit() {
    let dir = TempDir::new("huge-jobs");
    let mut deployment = Deployment::new("huge-jobs", dir.join("results"));
    // One worker and scenes too large for the coordinator to rebuild: a sampled one
    // would wait for a second worker (see SECURITY.md), which this test is not about.
    deployment
        .service_flags
        .extend(["--audit-share".to_string(), "0".to_string()]);
    let _service = deployment.service();
    let sweep = dir.file("huge.toml", HUGE_JOBS);
    assert!(deployment.client(&["submit", &sweep]).status.success());
    // Two threads, and a budget that holds one such job (492³ × 24 bytes = 2.7 GiB), not two.
    let budget_mib = 3_000u64;
    let mut worker = std::process::Command::new(binary("tactbench-worker"))
        .args([
            "--connect",
            &deployment.endpoint(),
            "--prefix",
            &deployment.prefix,
        ])
        .args(["--threads", "2", "--name", "w1"])
        .args(["--max-job-memory-mib", &budget_mib.to_string()])
        .args(deployment.login_flags("w1"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let pid = worker.id();
    let started = Instant::now();
    let mut peak = 0.0f64;
    while started.elapsed() < Duration::from_secs(240)
        && deployment.state("huge-jobs") != "completed"
    {
        // VmHWM is the high-water mark, so looking once a second misses no peak.
        peak = peak.max(peak_or_zero(pid));
        std::thread::sleep(Duration::from_secs(1));
    }
    peak = peak.max(peak_or_zero(pid));
    let took = started.elapsed();
    let _ = worker.kill();
    let _ = worker.wait();
    assert_eq!(deployment.state("huge-jobs"), "completed");
    eprintln!(
        "two 490³ dstar-lite jobs on a 2-thread worker with a {budget_mib} MiB budget: \
         worker peak RSS {peak:.0} MiB, {:.1} s",
        took.as_secs_f64()
    );
    assert!(
        peak < budget_mib as f64,
        "peak {peak:.0} MiB: the jobs ran together"
    );
    let runs = read_table(&deployment.results, "runs", "huge-jobs");
    assert_eq!(runs.len(), 2);
    assert!(
        runs.iter().all(|r| r["status"] == "time_limit"),
        "3 s covers building the scene too: {runs:?}"
    );
}

#[test]
fn tls_files_without_a_tls_endpoint_are_refused_and_plain_tcp_logins_off_loopback_warned() {
    let dir = TempDir::new("tls-checks");
    let ca = dir.file("ca.pem", "not read");
    let out = tactbench(&["status", "--connect", "tcp/127.0.0.1:9", "--tls-ca", &ca]);
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("apply to tls/ endpoints only"),
        "{}",
        stderr(&out)
    );
    let password = dir.file("pw", "secret\n");
    let out = tactbench(&[
        "status",
        "--connect",
        "tcp/192.0.2.1:7447",
        "--user",
        "alice",
        "--password-file",
        &password,
    ]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("unencrypted"), "{}", stderr(&out));
    let service = std::process::Command::new(binary("tactbench-service"))
        .args(["--listen", "tcp/127.0.0.1:9", "--tls-ca", &ca])
        .args(["--tls-cert", &ca, "--tls-key", &ca, "--results"])
        .arg(dir.join("results"))
        .output()
        .unwrap();
    assert!(!service.status.success());
    assert!(
        String::from_utf8_lossy(&service.stderr).contains("apply to tls/ endpoints only"),
        "{}",
        String::from_utf8_lossy(&service.stderr)
    );
}

#[test]
fn the_password_dictionary_has_no_name_and_nothing_is_left_after_kill_9() {
    let dir = TempDir::new("dictionary");
    let users = dir.file(
        "users.toml",
        "[[users]]\nname = \"alice\"\nrole = \"client\"\npassword = \"alice-pw-1\"\n",
    );
    let mut deployment = Deployment::new("dictionary", dir.join("results"));
    deployment.service_flags = vec!["--users".into(), users];
    deployment.client_login = vec![
        "--user".into(),
        "alice".into(),
        "--password-file".into(),
        dir.file("alice.pw", "alice-pw-1\n"),
    ];
    let mut service = deployment.service();
    let pid = service.child.id();
    let named = || {
        std::fs::read_dir(std::env::temp_dir())
            .unwrap()
            .filter_map(Result::ok)
            .any(|e| e.file_name().to_string_lossy().contains("usrpwd"))
    };
    assert!(deployment.status(None).is_some(), "alice logs in");
    assert!(
        !named(),
        "a password file with a name in the temporary folder"
    );
    let held = std::fs::read_dir(format!("/proc/{pid}/fd"))
        .unwrap()
        .filter_map(|fd| std::fs::read_link(fd.ok()?.path()).ok())
        .any(|target| target.to_string_lossy().ends_with("(deleted)"));
    assert!(held, "the service holds its nameless dictionary");
    service.kill();
    assert!(!named(), "kill -9 left a password file behind");
}

#[test]
fn a_sweep_whose_traps_never_fit_ends_with_failed_jobs_instead_of_running_forever() {
    // Trap and shell scenes that do not fit (a 5-D box of side 4) fail as jobs; such a
    // failure is a fact the coordinator takes, not a forgery to refuse and re-run forever.
    let dir = TempDir::new("no-fit");
    let sweep = dir.file(
        "nofit.toml",
        "name = \"nofit\"\nseed = 2\ntrials = 3\nplanners = [\"bfs\"]\n\n[[grid]]\ndim = 5\nside = 4\ngenerator = [\"trap\", \"shell\", \"uniform\"]\ndensity = 0.1\n",
    );
    let started = Instant::now();
    let results = dir.join("results");
    let out = tactbench(&["run", &sweep, "--results", results.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let said = format!("{}{}", stdout(&out), stderr(&out));
    assert!(said.contains("6 failed jobs"), "{said}");
    assert!(started.elapsed() < Duration::from_secs(60));
    assert_eq!(read_table(&results, "scenes", "nofit").len(), 3);
}
