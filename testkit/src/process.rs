//! The real binaries as child processes (killed when dropped), built when missing or
//! older than their sources; free loopback ports, temporary folders, bounded waits.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

/// The workspace's binaries: (binary, the crate folders its code comes from).
const BINARIES: &[(&str, &[&str])] = &[
    (
        "tactbench",
        &["schemas", "tables", "bus", "worker", "service", "client"],
    ),
    (
        "tactbench-service",
        &["schemas", "tables", "bus", "worker", "service"],
    ),
    (
        "tactbench-worker",
        &["schemas", "tables", "bus", "worker", "worker/bin"],
    ),
    ("tactile-dfs", &["sdk/rust"]),
];

/// The folder cargo puts this profile's binaries in: the test executable runs from its
/// `deps/` sub-folder.
fn binaries_folder() -> PathBuf {
    let exe = std::env::current_exe().expect("the test knows its executable");
    let deps = exe.parent().expect("deps/");
    deps.parent().expect("the profile folder").to_path_buf()
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The newest modification time of the crates' `Cargo.toml` and of the `.rs` files in
/// their `src` folders (what a binary is built from: an edited test, bench or example
/// does not make it stale).
fn newest_source(folders: &[&str]) -> std::time::SystemTime {
    let mut newest = std::time::UNIX_EPOCH;
    let mut stack: Vec<PathBuf> = folders
        .iter()
        .flat_map(|f| {
            [
                workspace().join(f).join("src"),
                workspace().join(f).join("Cargo.toml"),
            ]
        })
        .collect();
    while let Some(path) = stack.pop() {
        if path.is_dir() {
            if let Ok(entries) = std::fs::read_dir(&path) {
                stack.extend(entries.flatten().map(|e| e.path()));
            }
        } else if path.extension().is_some_and(|e| e == "rs")
            || path.file_name().is_some_and(|n| n == "Cargo.toml")
        {
            if let Ok(modified) = path.metadata().and_then(|m| m.modified()) {
                newest = newest.max(modified);
            }
        }
    }
    newest
}

/// A binary of this workspace, next to the test's own profile folder. It is built (with
/// the cargo that builds the tests) when it is missing or older than any of its sources,
/// so `cargo test -p tactbench` works on its own; `cargo test --workspace` has built it
/// already and nothing is rebuilt.
pub fn binary(name: &str) -> PathBuf {
    static CHECKED: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    let path = binaries_folder().join(name);
    let mut checked = CHECKED.lock().unwrap_or_else(|e| e.into_inner());
    if !checked.iter().any(|c| c == name) {
        let (_, sources) = BINARIES
            .iter()
            .find(|(binary, _)| *binary == name)
            .unwrap_or_else(|| panic!("{name} is not a binary of this workspace"));
        let built = path.metadata().and_then(|m| m.modified()).ok();
        let stale = match built {
            None => true,
            Some(built) => built < newest_source(sources),
        };
        if stale {
            build(name);
        }
        checked.push(name.to_string());
    }
    assert!(path.exists(), "{} is missing", path.display());
    path
}

/// `cargo build --workspace --bin NAME` into the test's own target folder and profile
/// (`--workspace`, not `-p`: the features of the workspace's build, so its dependencies
/// are not built again with others).
fn build(name: &str) {
    let profile_folder = binaries_folder();
    let target = profile_folder.parent().expect("the target folder");
    let profile = profile_folder
        .file_name()
        .expect("a profile")
        .to_string_lossy();
    let profile = if profile == "debug" {
        "dev".to_string()
    } else {
        profile.into_owned()
    };
    eprintln!("building {name} (missing or older than its sources)");
    let status = Command::new(option_env!("CARGO").unwrap_or("cargo"))
        .current_dir(workspace())
        .env("CARGO_TARGET_DIR", target)
        .args([
            "build",
            "--quiet",
            "--profile",
            &profile,
            "--workspace",
            "--bin",
            name,
        ])
        .status()
        .expect("cargo runs");
    assert!(status.success(), "cargo could not build {name}");
}

/// Runs `tactbench` with `args` and waits for it.
pub fn tactbench(args: &[&str]) -> Output {
    Command::new(binary("tactbench"))
        .args(args)
        .output()
        .expect("tactbench starts")
}

/// A loopback port nothing listens on now, never the same twice in one test process.
/// The port is free when this returns and is bound by the program it is given to: Zenoh
/// opens its listeners itself from an endpoint text, and 1.10.2 can neither take a bound
/// socket nor report the port it chose for `:0`, so a listener cannot be passed bound.
/// Another process may take the port in between; [`crate::Deployment`] then stops at once
/// with the service's own words rather than waiting.
pub fn free_port() -> u16 {
    static GIVEN: std::sync::Mutex<Vec<u16>> = std::sync::Mutex::new(Vec::new());
    let mut given = GIVEN.lock().unwrap_or_else(|e| e.into_inner());
    loop {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        if !given.contains(&port) {
            given.push(port);
            return port;
        }
    }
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

    /// Writes `contents` to file `name` in the folder; returns its path as text.
    pub fn file(&self, name: &str, contents: &str) -> String {
        let path = self.0.join(name);
        std::fs::write(&path, contents).unwrap();
        path.to_string_lossy().into_owned()
    }

    /// The path of `name` in the folder, as text (for command arguments).
    pub fn path(&self, name: &str) -> String {
        self.0.join(name).to_string_lossy().into_owned()
    }
}

/// A memory field of process `pid`'s `/proc/<pid>/status` (`VmRSS`, `VmHWM`, ...), in KiB.
pub fn status_kib(pid: u32, field: &str) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    (status.lines())
        .find_map(|l| l.strip_prefix(field)?.strip_prefix(':'))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or_else(|| panic!("{field} in /proc/{pid}/status"))
}

/// A command's standard output, as text.
pub fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// A command's standard error, as text.
pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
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

/// The jobs a worker ran and had acknowledged, from its last log line in `log`
/// (`... stopped after N jobs (M acknowledged) ...`); panics showing `log` without one.
pub fn jobs_ran_and_acked(log: &str) -> (u64, u64) {
    let parsed = (log.lines().rev()).find_map(|line| {
        let rest = line.split("stopped after ").nth(1)?;
        let (ran, rest) = rest.split_once(" jobs (")?;
        let (acked, _) = rest.split_once(" acknowledged)")?;
        Some((ran.parse().ok()?, acked.parse().ok()?))
    });
    parsed.unwrap_or_else(|| panic!("no \"stopped after N jobs (M acknowledged)\" in:\n{log}"))
}

/// How often [`wait_for`] looks. Most conditions ask the service through a `tactbench
/// status` process, about 16 ms of CPU with the service's share: at 100 ms the
/// end-to-end suite started 3,300 of them, about 55 of its 440 CPU-seconds. No test
/// times anything by when a wait returns.
pub const POLL: Duration = Duration::from_millis(250);

/// Polls `condition` every [`POLL`]; panics with `what` after `limit`.
pub fn wait_for(limit: Duration, what: &str, mut condition: impl FnMut() -> bool) {
    let started = Instant::now();
    while !condition() {
        assert!(
            started.elapsed() < limit,
            "timed out after {limit:?} waiting until {what}"
        );
        std::thread::sleep(POLL);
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
