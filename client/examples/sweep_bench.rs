//! Benchmark (not a test): a sweep file (default `examples/quick.toml`) three ways, side
//! by side, interleaved, `--rounds N` rounds each (default 3), on this machine:
//! - `distributed`: `tactbench-service` + 2 `tactbench-worker` processes (1 thread each)
//!   over TCP loopback, timed from `tactbench submit --wait` to its exit;
//! - `unaudited`: `distributed` with the scene audits off (`--audit-share 0`), so the
//!   audits' share of the distributed wall time is the ratio of the two;
//! - `embedded`: `tactbench run` (coordinator and worker in one process, loopback Zenoh,
//!   Parquet written), 2 threads;
//! - `direct`: the same jobs run in this process with rayon on 2 threads, no bus, no files;
//! - `stored`: `direct`, plus what storing the rows costs at least: record batches built
//!   on the threads that ran the jobs, then one Parquet file per table and dim written
//!   with the service's writer (no bus, no leases, no manifest). The floor under
//!   `embedded` and `distributed`.
//!
//! Build the binaries first (`cargo build`), then
//! `cargo run -p tactbench --example sweep_bench -- [FILE] [--rounds N] [--json]`.
//! `--json` prints one object `{"jobs","rows","direct_s","stored_s","embedded_s",
//! "distributed_s","cpu_s"}` (medians; `cpu_s` has the CPU-seconds of each mode);
//! otherwise a table with wall and CPU seconds, plus the bytes per runs row and files per
//! `dim=` folder that the embedded run stored. On a machine whose cores are all busy
//! running jobs, every CPU-second a mode spends besides the jobs costs wall time.

use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tactbench_schemas::sweep::Sweep;
use tactbench_service::sink::write_file;
use tactbench_tables::layout::{part_name, partition};
use tactbench_tables::{run_batch, scene_batch};
use tactbench_worker::job::{execute, sweep_planners, JobOutput};
use tactbench_worker::planners::check_spec;

fn binaries() -> PathBuf {
    let exe = std::env::current_exe().expect("own path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>/examples")
        .to_path_buf();
    for name in ["tactbench", "tactbench-service", "tactbench-worker"] {
        assert!(
            dir.join(name).exists(),
            "{} is missing: run `cargo build` first",
            dir.join(name).display()
        );
    }
    dir
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn distributed(bin: &Path, sweep: &Path, scratch: &Path, service_flags: &[&str]) -> Duration {
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let prefix = format!("bench-{}-{port}", std::process::id());
    let quiet = || Stdio::null();
    let _service = Killed(
        Command::new(bin.join("tactbench-service"))
            .args(["--listen", &endpoint, "--prefix", &prefix, "--results"])
            .arg(scratch.join(format!("distributed{}", service_flags.len())))
            .args(service_flags)
            .stderr(quiet())
            .spawn()
            .unwrap(),
    );
    let _workers: Vec<Killed> = (0..2)
        .map(|i| {
            Killed(
                Command::new(bin.join("tactbench-worker"))
                    .args([
                        "--connect",
                        &endpoint,
                        "--prefix",
                        &prefix,
                        "--threads",
                        "1",
                        "--name",
                        &format!("bench{i}"),
                    ])
                    .stderr(quiet())
                    .spawn()
                    .unwrap(),
            )
        })
        .collect();
    let ready = Instant::now();
    while !Command::new(bin.join("tactbench"))
        .args(["status", "--connect", &endpoint, "--prefix", &prefix])
        .stdout(quiet())
        .stderr(quiet())
        .status()
        .unwrap()
        .success()
    {
        assert!(
            ready.elapsed() < Duration::from_secs(20),
            "the service did not start"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(300)); // let both workers connect
    let started = Instant::now();
    let status = Command::new(bin.join("tactbench"))
        .args(["submit"])
        .arg(sweep)
        .args(["--wait", "--connect", &endpoint, "--prefix", &prefix])
        .stderr(quiet())
        .status()
        .unwrap();
    assert!(status.success(), "the distributed sweep failed");
    started.elapsed()
}

fn embedded(bin: &Path, sweep: &Path, scratch: &Path) -> Duration {
    let started = Instant::now();
    let status = Command::new(bin.join("tactbench"))
        .arg("run")
        .arg(sweep)
        .args(["--threads", "2", "--results"])
        .arg(scratch.join("embedded"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "tactbench run failed");
    started.elapsed()
}

fn direct(sweep: &Sweep, pool: &rayon::ThreadPool) -> (Duration, usize) {
    let started = Instant::now();
    let planners = sweep_planners(sweep);
    let rows: usize = pool.install(|| {
        (0..sweep.jobs())
            .into_par_iter()
            .map(|index| {
                execute(sweep, index, &planners, "direct", "localhost")
                    .runs
                    .len()
            })
            .sum()
    });
    (started.elapsed(), rows)
}

/// Record batches of one chunk of jobs, by (table, dim).
type Batches = BTreeMap<(&'static str, u32), Vec<arrow_array::RecordBatch>>;

fn chunk_batches(outputs: &[JobOutput]) -> Batches {
    let mut runs: BTreeMap<u32, Vec<_>> = BTreeMap::new();
    let mut scenes: BTreeMap<u32, Vec<_>> = BTreeMap::new();
    for output in outputs {
        for run in &output.runs {
            runs.entry(run.dim).or_default().push(run);
        }
        if let Some(scene) = &output.scene {
            scenes.entry(scene.dim).or_default().push(scene);
        }
    }
    let mut batches = Batches::new();
    for (dim, rows) in runs {
        batches.insert(("runs", dim), vec![run_batch(&rows).unwrap()]);
    }
    for (dim, rows) in scenes {
        batches.insert(("scenes", dim), vec![scene_batch(&rows).unwrap()]);
    }
    batches
}

fn run_and_store(sweep: &Sweep, pool: &rayon::ThreadPool, scratch: &Path) -> Duration {
    // Chunks as a worker's lease has them: at least 8 per thread, at most 512 jobs.
    let chunk = (sweep.jobs() / (8 * pool.current_num_threads() as u64)).clamp(1, 512);
    let started = Instant::now();
    let planners = sweep_planners(sweep);
    let starts: Vec<u64> = (0..sweep.jobs()).step_by(chunk as usize).collect();
    pool.install(|| {
        let chunks: Vec<Batches> = starts
            .into_par_iter()
            .map(|from| {
                let to = (from + chunk).min(sweep.jobs());
                let outputs: Vec<JobOutput> = (from..to)
                    .map(|index| execute(sweep, index, &planners, "stored", "localhost"))
                    .collect();
                chunk_batches(&outputs)
            })
            .collect();
        let mut files = Batches::new();
        for chunk in chunks {
            for (key, mut batches) in chunk {
                files.entry(key).or_default().append(&mut batches);
            }
        }
        let results = scratch.join("stored");
        files.into_par_iter().for_each(|((table, dim), batches)| {
            let path = partition(&results, table, &sweep.name, dim).join(part_name(1));
            write_file(&path, &batches, &sweep.name).unwrap();
        });
    });
    started.elapsed()
}

/// CPU-seconds (user + system) from `/proc/self/stat`: this process's own (all its
/// threads), or its waited-for children's. Clock ticks of 10 ms: read over a whole run.
fn cpu_seconds(children: bool) -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").expect("/proc/self/stat");
    let fields: Vec<f64> = stat
        .rsplit_once(')')
        .expect("stat has a comm")
        .1
        .split_whitespace()
        .skip(11) // utime is field 14; the split starts at field 3
        .take(4)
        .map(|f| f.parse().expect("a number of ticks"))
        .collect();
    let ticks = if children {
        fields[2] + fields[3]
    } else {
        fields[0] + fields[1]
    };
    ticks / 100.0
}

/// Wall and CPU seconds of `run` (CPU of this process, or of the children it waits for).
fn timed<T>(children: bool, run: impl FnOnce() -> T) -> (T, f64) {
    let before = cpu_seconds(children);
    let out = run();
    (out, cpu_seconds(children) - before)
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(|a, b| a.total_cmp(b));
    values[values.len() / 2]
}

/// Parquet bytes per runs row, and the most files in one `dim=` folder of the runs table.
fn storage(results: &Path, rows: usize) -> (f64, usize) {
    let runs = results.join("runs");
    let (mut bytes, mut most) = (0u64, 0usize);
    for sweep in std::fs::read_dir(&runs).into_iter().flatten().flatten() {
        for dim in std::fs::read_dir(sweep.path())
            .into_iter()
            .flatten()
            .flatten()
        {
            let files: Vec<_> = std::fs::read_dir(dim.path())
                .into_iter()
                .flatten()
                .flatten()
                .filter(|f| f.file_name().to_string_lossy().ends_with(".parquet"))
                .collect();
            most = most.max(files.len());
            bytes += files
                .iter()
                .map(|f| f.metadata().map_or(0, |m| m.len()))
                .sum::<u64>();
        }
    }
    (bytes as f64 / rows.max(1) as f64, most)
}

struct Options {
    sweep: PathBuf,
    rounds: usize,
    json: bool,
}

fn options() -> Options {
    let mut args = std::env::args().skip(1);
    let mut options = Options {
        sweep: Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/quick.toml"),
        rounds: 3,
        json: false,
    };
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--json" => options.json = true,
            "--rounds" => {
                let value = args.next().unwrap_or_default();
                options.rounds = value.parse().ok().filter(|&n| n > 0).unwrap_or_else(|| {
                    eprintln!("error: --rounds needs a positive number, not {value:?}");
                    std::process::exit(2)
                });
            }
            "-h" | "--help" => {
                println!("usage: sweep_bench [FILE] [--rounds N] [--json]\n\nRuns the sweep FILE (default examples/quick.toml) direct, embedded and distributed, N rounds (default 3), interleaved; prints medians.");
                std::process::exit(0)
            }
            flag if flag.starts_with('-') => {
                eprintln!("error: unknown option {flag:?} (see --help)");
                std::process::exit(2)
            }
            file => options.sweep = PathBuf::from(file),
        }
    }
    options
}

fn main() {
    let options = options();
    let bin = binaries();
    let sweep_path = &options.sweep;
    let text = std::fs::read_to_string(sweep_path).unwrap_or_else(|e| {
        eprintln!("error: cannot read {}: {e}", sweep_path.display());
        std::process::exit(1)
    });
    let sweep = Sweep::parse(&text, &check_spec).unwrap_or_else(|e| {
        eprintln!("error: {}: {e}", sweep_path.display());
        std::process::exit(1)
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let (mut d, mut e, mut x, mut s) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut u = Vec::new();
    let mut cpu: [Vec<f64>; 5] = Default::default();
    let (mut rows, mut stored) = (0, (0.0, 0));
    for round in 0..options.rounds {
        let scratch =
            std::env::temp_dir().join(format!("tactbench-bench-{}-{round}", std::process::id()));
        let _ = std::fs::remove_dir_all(&scratch);
        std::fs::create_dir_all(&scratch).unwrap();
        let (t, c) = timed(true, || distributed(&bin, sweep_path, &scratch, &[]));
        d.push(t.as_secs_f64());
        cpu[0].push(c);
        let unaudited = ["--audit-share", "0"];
        let (t, c) = timed(true, || distributed(&bin, sweep_path, &scratch, &unaudited));
        u.push(t.as_secs_f64());
        cpu[4].push(c);
        let (t, c) = timed(true, || embedded(&bin, sweep_path, &scratch));
        e.push(t.as_secs_f64());
        cpu[1].push(c);
        let ((t, r), c) = timed(false, || direct(&sweep, &pool));
        x.push(t.as_secs_f64());
        cpu[3].push(c);
        let (t, c) = timed(false, || run_and_store(&sweep, &pool, &scratch));
        s.push(t.as_secs_f64());
        cpu[2].push(c);
        rows = r;
        stored = storage(&scratch.join("embedded"), rows);
        let _ = std::fs::remove_dir_all(&scratch);
        eprintln!(
            "round {round}: distributed {:.2} s, unaudited {:.2} s, embedded {:.2} s, direct {:.2} s, stored {:.2} s",
            d[round], u[round], e[round], x[round], s[round]
        );
    }
    let (d, e, x, s, u) = (median(d), median(e), median(x), median(s), median(u));
    let cpu = cpu.map(median);
    if options.json {
        println!(
            "{}",
            serde_json::json!({
                "jobs": sweep.jobs(),
                "rows": rows,
                "direct_s": x,
                "stored_s": s,
                "embedded_s": e,
                "distributed_s": d,
                "unaudited_s": u,
                "cpu_s": {
                    "distributed": cpu[0],
                    "unaudited": cpu[4],
                    "embedded": cpu[1],
                    "stored": cpu[2],
                    "direct": cpu[3],
                },
            })
        );
        return;
    }
    println!(
        "{}: {} jobs, {rows} result rows, median of {} interleaved rounds",
        sweep_path.display(),
        sweep.jobs(),
        options.rounds
    );
    println!(
        "{:<12} {:>8} {:>10} {:>12} {:>12} {:>8} {:>12}",
        "mode", "wall s", "rows/s", "÷ direct", "÷ embedded", "CPU s", "CPU ÷ direct"
    );
    for (name, t, c) in [
        ("distributed", d, cpu[0]),
        ("unaudited", u, cpu[4]),
        ("embedded", e, cpu[1]),
        ("stored", s, cpu[2]),
        ("direct", x, cpu[3]),
    ] {
        println!(
            "{name:<12} {t:>8.2} {:>10.0} {:>12.2} {:>12.2} {c:>8.2} {:>12.2}",
            rows as f64 / t,
            t / x,
            t / e,
            c / cpu[3]
        );
    }
    println!(
        "CPU s: user + system of the processes of a mode (distributed: the service and both \
         workers from their start, and the client)"
    );
    println!(
        "audits: distributed ÷ unaudited = {:.3} wall, {:.3} CPU",
        d / u,
        cpu[0] / cpu[4]
    );
    println!(
        "stored: {:.1} bytes per runs row, at most {} files per dim= folder of runs",
        stored.0, stored.1
    );
}
