//! Helpers for end-to-end tests: the real binaries as child processes (killed when
//! dropped), free loopback ports, bounded waits, and reading the Parquet tables back.

#![allow(dead_code)]

use arrow_array::{
    Array, BooleanArray, Float64Array, Int64Array, ListArray, RecordBatch, StringArray,
    UInt32Array, UInt64Array,
};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};
use tactbench_schemas::messages::ErrorCode;

/// A binary of this workspace, built next to `tactbench`.
pub fn binary(name: &str) -> PathBuf {
    let path = Path::new(env!("CARGO_BIN_EXE_tactbench")).with_file_name(name);
    assert!(
        path.exists(),
        "{} is missing: run `cargo test --workspace` so every binary is built",
        path.display()
    );
    path
}

pub fn tactbench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tactbench"))
        .args(args)
        .output()
        .expect("tactbench starts")
}

pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A fresh folder, removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("tactbench-e2e-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A child process killed (SIGKILL) when dropped.
pub struct Process {
    pub child: Child,
    pub name: String,
}

impl Process {
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Sends SIGTERM and waits (bounded) for the exit status.
    pub fn terminate(&mut self, within: Duration) -> Option<std::process::ExitStatus> {
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        let started = Instant::now();
        while started.elapsed() < within {
            if let Ok(Some(status)) = self.child.try_wait() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        None
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        self.kill();
    }
}

/// Where a test deployment lives: endpoint, prefix and results folder.
pub struct Deployment {
    pub port: u16,
    pub prefix: String,
    pub results: PathBuf,
    /// `tcp` or `tls`.
    pub scheme: &'static str,
    /// More flags for the service (`--users`, `--tls-cert`, ...).
    pub service_flags: Vec<String>,
    /// Login flags for `tactbench` commands (`--user`, `--password-file`, `--tls-ca`).
    pub client_login: Vec<String>,
}

/// Worker names the end-to-end suites use. With `TACTBENCH_TEST_AUTH=1` a deployment's
/// service takes each as a `worker` user, its clients log in as the `client` user
/// `tester`, and its workers as themselves (`.ci/run` runs the sweeps suite both ways).
pub const TEST_WORKERS: &[&str] = &[
    "w1", "w2", "w3", "doomed", "steady", "late", "polite", "next", "left", "right", "honest",
    "forger", "a", "b", "heir", "m", "logged", "t1", "t2", "x", "w",
];

/// Whether this run of the suites logs in (see [`TEST_WORKERS`]).
pub fn with_auth() -> bool {
    std::env::var_os("TACTBENCH_TEST_AUTH").is_some()
}

impl Deployment {
    pub fn new(tag: &str, results: PathBuf) -> Self {
        let mut deployment = Deployment {
            port: free_port(),
            prefix: format!("test-{tag}-{}", std::process::id()),
            results,
            scheme: "tcp",
            service_flags: Vec::new(),
            client_login: Vec::new(),
        };
        if with_auth() {
            let mut users = String::new();
            for (name, role) in TEST_WORKERS
                .iter()
                .map(|w| (*w, "worker"))
                .chain([("tester", "client")])
            {
                users.push_str(&format!(
                    "[[users]]\nname = \"{name}\"\nrole = \"{role}\"\npassword = \"{name}-pw\"\n"
                ));
                std::fs::write(deployment.password_file(name), format!("{name}-pw\n")).unwrap();
            }
            let file = deployment.auth_folder().join("users.toml");
            std::fs::write(&file, users).unwrap();
            deployment.service_flags = vec!["--users".into(), file.to_string_lossy().into_owned()];
            deployment.client_login = deployment.login_flags("tester");
        }
        deployment
    }

    /// Where the users and password files of an authenticated run live.
    fn auth_folder(&self) -> PathBuf {
        let folder = self
            .results
            .parent()
            .expect("results inside a test folder")
            .join("auth");
        std::fs::create_dir_all(&folder).unwrap();
        folder
    }

    fn password_file(&self, user: &str) -> PathBuf {
        self.auth_folder().join(format!("{user}.pw"))
    }

    /// `--user USER --password-file FILE` when the run logs in, else nothing.
    pub fn login_flags(&self, user: &str) -> Vec<String> {
        if !with_auth() {
            return Vec::new();
        }
        let file = self.password_file(user).to_string_lossy().into_owned();
        vec!["--user".into(), user.into(), "--password-file".into(), file]
    }

    /// The credentials of `user` when the run logs in, else none.
    pub fn credentials(&self, user: &str) -> tactbench_bus::session::Credentials {
        tactbench_bus::session::Credentials {
            user: with_auth().then(|| (user.to_string(), format!("{user}-pw"))),
            ..Default::default()
        }
    }

    pub fn endpoint(&self) -> String {
        format!("{}/127.0.0.1:{}", self.scheme, self.port)
    }

    pub fn service(&self) -> Process {
        let mut command = Command::new(binary("tactbench-service"));
        command.args(["--flush-ms", "200"]).stderr(Stdio::null());
        self.start_service(command)
    }

    /// The service with its log written to `log` as JSON lines, `RUST_LOG` as given, and
    /// more flags.
    pub fn service_logging(&self, log: &Path, rust_log: &str, flags: &[&str]) -> Process {
        let mut command = Command::new(binary("tactbench-service"));
        command
            .args(flags)
            .args(["--log-format", "json"])
            .env("RUST_LOG", rust_log)
            .stderr(std::fs::File::create(log).unwrap());
        self.start_service(command)
    }

    /// Adds this deployment's endpoint, prefix, results and flags to `command`, starts it
    /// and waits (bounded) until it answers.
    fn start_service(&self, mut command: Command) -> Process {
        let child = command
            .args(["--listen", &self.endpoint(), "--prefix", &self.prefix])
            .arg("--results")
            .arg(&self.results)
            .args(&self.service_flags)
            .stdout(Stdio::null())
            .spawn()
            .expect("the service starts");
        let process = Process {
            child,
            name: "service".into(),
        };
        wait_for(Duration::from_secs(20), "the service answers", || {
            self.status(None).is_some()
        });
        process
    }

    pub fn worker(&self, name: &str) -> Process {
        self.worker_with_stderr(name, Stdio::null())
    }

    pub fn worker_with_stderr(&self, name: &str, stderr: Stdio) -> Process {
        self.worker_with(name, &[], stderr)
    }

    /// A worker with more flags (a login; without one, it logs in as itself when the run
    /// logs in).
    pub fn worker_with(&self, name: &str, flags: &[String], stderr: Stdio) -> Process {
        let mut flags = flags.to_vec();
        if with_auth() && !flags.iter().any(|f| f == "--user") {
            assert!(
                TEST_WORKERS.contains(&name),
                "add worker {name:?} to TEST_WORKERS"
            );
            flags.extend(self.login_flags(name));
        }
        let child = Command::new(binary("tactbench-worker"))
            .args(["--connect", &self.endpoint(), "--prefix", &self.prefix])
            .args(["--threads", "1", "--name", name])
            .args(flags)
            .stdout(Stdio::null())
            .stderr(stderr)
            .spawn()
            .expect("the worker starts");
        Process {
            child,
            name: name.into(),
        }
    }

    /// `tactbench <command> ... --connect ... --prefix ...`.
    pub fn client(&self, args: &[&str]) -> Output {
        let mut all: Vec<&str> = args.to_vec();
        let endpoint = self.endpoint();
        all.extend(["--connect", &endpoint, "--prefix", &self.prefix]);
        all.extend(self.client_login.iter().map(String::as_str));
        tactbench(&all)
    }

    /// The status of one sweep (or all) as JSON values, or `None` if nothing answers.
    pub fn status(&self, sweep: Option<&str>) -> Option<Vec<serde_json::Value>> {
        let mut args = vec!["status", "--json"];
        args.extend(sweep);
        let out = self.client(&args);
        out.status.success().then(|| {
            String::from_utf8_lossy(&out.stdout)
                .lines()
                .map(|l| serde_json::from_str(l).unwrap())
                .collect()
        })
    }

    pub fn done_jobs(&self, sweep: &str) -> u64 {
        self.status(Some(sweep))
            .and_then(|s| s[0]["done_jobs"].as_u64())
            .unwrap_or(0)
    }

    pub fn state(&self, sweep: &str) -> String {
        self.status(Some(sweep))
            .and_then(|s| s[0]["state"].as_str().map(String::from))
            .unwrap_or_default()
    }
}

/// Polls `condition` every 100 ms; panics with `what` after `limit`.
pub fn wait_for(limit: Duration, what: &str, mut condition: impl FnMut() -> bool) {
    let started = Instant::now();
    while !condition() {
        assert!(
            started.elapsed() < limit,
            "timed out after {limit:?} waiting until {what}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The record batches of a table's files for a sweep, each with its `dim` (from the
/// path); hidden (temporary) files are skipped.
pub fn table_batches(results: &Path, table: &str, sweep: &str) -> Vec<(String, RecordBatch)> {
    let root = results.join(table).join(format!("sweep={sweep}"));
    let mut out = Vec::new();
    for dim in std::fs::read_dir(&root).into_iter().flatten() {
        let dim = dim.unwrap().path();
        let dim_value = dim.file_name().unwrap().to_string_lossy();
        let dim_value = dim_value.trim_start_matches("dim=").to_string();
        for file in std::fs::read_dir(&dim).unwrap() {
            let path = file.unwrap().path();
            if path.file_name().unwrap().to_string_lossy().starts_with('.') {
                continue;
            }
            let reader =
                ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&path).unwrap())
                    .unwrap()
                    .build()
                    .unwrap();
            out.extend(reader.map(|batch| (dim_value.clone(), batch.unwrap())));
        }
    }
    out
}

/// All rows of a table for a sweep, as maps from column name to a printed value.
pub fn read_table(
    results: &Path,
    table: &str,
    sweep: &str,
) -> Vec<std::collections::BTreeMap<String, String>> {
    let mut rows = Vec::new();
    for (dim, batch) in table_batches(results, table, sweep) {
        for i in 0..batch.num_rows() {
            let mut row = row_of(&batch, i);
            row.insert("dim".into(), dim.clone());
            rows.push(row);
        }
    }
    rows
}

fn row_of(batch: &RecordBatch, i: usize) -> std::collections::BTreeMap<String, String> {
    let schema = batch.schema();
    schema
        .fields()
        .iter()
        .zip(batch.columns())
        .map(|(field, column)| (field.name().clone(), cell(column.as_ref(), i)))
        .collect()
}

fn cell(column: &dyn Array, i: usize) -> String {
    if column.is_null(i) {
        return "null".into();
    }
    let any = column.as_any();
    if let Some(a) = any.downcast_ref::<StringArray>() {
        a.value(i).to_string()
    } else if let Some(a) = any.downcast_ref::<UInt64Array>() {
        a.value(i).to_string()
    } else if let Some(a) = any.downcast_ref::<UInt32Array>() {
        a.value(i).to_string()
    } else if let Some(a) = any.downcast_ref::<Int64Array>() {
        a.value(i).to_string()
    } else if let Some(a) = any.downcast_ref::<Float64Array>() {
        a.value(i).to_string()
    } else if let Some(a) = any.downcast_ref::<BooleanArray>() {
        a.value(i).to_string()
    } else if let Some(a) = any.downcast_ref::<ListArray>() {
        let values = a.value(i);
        let values = values
            .as_any()
            .downcast_ref::<UInt32Array>()
            .expect("list<u32>");
        format!("{:?}", values.values().to_vec())
    } else {
        panic!("unexpected column type {:?}", column.data_type())
    }
}

/// Rows without the columns that may differ between runs (timing, worker, host).
pub fn comparable(mut rows: Vec<std::collections::BTreeMap<String, String>>) -> Vec<String> {
    let mut out: Vec<String> = rows
        .iter_mut()
        .map(|row| {
            for column in ["wall_ns", "gen_ns", "worker", "host"] {
                row.remove(column);
            }
            format!("{row:?}")
        })
        .collect();
    out.sort();
    out
}

/// The values of some string columns of a table, one tuple per row (fast enough for
/// hundreds of thousands of rows).
pub fn read_columns(
    results: &Path,
    table: &str,
    sweep: &str,
    columns: &[&str],
) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for (_, batch) in table_batches(results, table, sweep) {
        let arrays: Vec<&StringArray> = columns
            .iter()
            .map(|c| {
                batch
                    .column_by_name(c)
                    .and_then(|a| a.as_any().downcast_ref::<StringArray>())
                    .unwrap_or_else(|| panic!("{table} has no string column {c}"))
            })
            .collect();
        for i in 0..batch.num_rows() {
            rows.push(arrays.iter().map(|a| a.value(i).to_string()).collect());
        }
    }
    rows
}

/// The `WorkRequest` of a one-thread test worker on host `h`.
fn work_request(worker: &str) -> Vec<u8> {
    use tactbench_schemas::messages::{encode, WorkRequest, PROTOCOL_VERSION};
    encode(&WorkRequest {
        v: PROTOCOL_VERSION,
        worker: worker.into(),
        host: "h".into(),
        threads: 1,
    })
}

/// The text of sweep `e2e` as the coordinator serves it, and the sweep parsed.
async fn e2e_sweep(
    peer: &tactbench_bus::Peer,
    keys: &tactbench_bus::Keys,
) -> (
    tactbench_schemas::messages::SweepText,
    tactbench_schemas::sweep::Sweep,
) {
    use tactbench_schemas::messages::{
        decode, encode, SweepText, SweepTextRequest, PROTOCOL_VERSION,
    };
    let ask = encode(&SweepTextRequest {
        v: PROTOCOL_VERSION,
        sweep: "e2e".into(),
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
                run.excess = 1 - run.bound as i64;
                run.within_bound = run.within_bound.map(|_| run.moves <= run.bound);
            }
            hand_in(lease, outputs).await;
        }
        // Honest rows, but for jobs nobody leased to this worker.
        let never = Lease {
            sweep: text.sweep.clone(),
            sweep_hash: text.sweep_hash.clone(),
            start: sweep.jobs() - 2,
            end: sweep.jobs(),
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

/// Jobs and planners of the end-to-end sweeps (`tests/data/e2e.toml`, `e2e-long.toml`).
pub const JOBS: usize = 520;
pub const PLANNERS: usize = 4;

/// Exactly jobs × planners runs rows and jobs scenes rows, no (job, planner) twice, every
/// applicable run correct, partition columns only in the path.
pub fn assert_exact(results: &Path, sweep: &str) {
    let runs = read_table(results, "runs", sweep);
    let scenes = read_table(results, "scenes", sweep);
    assert_eq!(runs.len(), JOBS * PLANNERS, "runs rows");
    assert_eq!(scenes.len(), JOBS, "scenes rows");
    let pairs: BTreeSet<(String, String)> = runs
        .iter()
        .map(|r| (r["job_id"].clone(), r["planner_spec"].clone()))
        .collect();
    assert_eq!(pairs.len(), runs.len(), "a (job, planner) appears twice");
    let jobs: BTreeSet<&String> = scenes.iter().map(|s| &s["job_id"]).collect();
    assert_eq!(jobs.len(), JOBS, "a scene appears twice");
    for row in &runs {
        if row["status"] == "not_applicable" {
            assert!(row["planner"] == "bug2" && row["dim"] != "2", "{row:?}");
        } else {
            assert_eq!(row["correct"], "true", "{row:?}");
        }
    }
}

/// A multi-thread tokio runtime for a test's own bus sessions (Zenoh needs one).
pub fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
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
    use tactbench_bus::{session, Keys};
    use tactbench_schemas::messages::{decode, ResultAck, WorkReply};
    use tactbench_worker::job::{execute, pack, sweep_planners, Compression, JobOutput};
    let started = Instant::now();
    runtime().block_on(async {
        let config = session::client(&[deployment.endpoint()], true, 2000, credentials).unwrap();
        let peer = session::open(config).await.unwrap();
        let keys = Keys::new(&deployment.prefix);
        let _token = peer.announce(&keys.worker_token(worker)).await.unwrap();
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
