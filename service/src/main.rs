//! `tactbench-service`: the coordinator process. Listens for workers and clients, leases
//! jobs, writes results under `--results`, and resumes unfinished sweeps found there.

use anyhow::Result;
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;
use tactbench_bus::{session, Keys};
use tactbench_service::coordinator::{Coordinator, Settings};
use tactbench_service::server;

#[derive(Parser)]
#[command(
    name = "tactbench-service",
    version,
    about = "tactbench coordinator: leases sweep jobs to workers over Zenoh and writes Parquet results"
)]
struct Args {
    /// Endpoint to listen on (repeatable), e.g. tcp/0.0.0.0:7447 for other machines.
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    listen: Vec<String>,
    /// Results folder (tables, sweep files, manifests).
    #[arg(long, default_value = "results")]
    results: PathBuf,
    /// Key prefix on the bus (deployments with different prefixes never cross).
    #[arg(long, default_value = "tactbench")]
    prefix: String,
    /// Write a results file after this many buffered run rows...
    #[arg(long, default_value_t = 200_000)]
    flush_rows: usize,
    /// ...or after this many milliseconds, whichever comes first.
    #[arg(long, default_value_t = 200)]
    flush_ms: u64,
    /// Seconds a worker may hold a lease before its jobs are handed to another.
    #[arg(long, default_value_t = 300)]
    lease_seconds: u64,
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(args: Args) -> Result<()> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    runtime.block_on(async {
        let mut settings = Settings::new(args.results.clone());
        settings.flush_rows = args.flush_rows.max(1);
        settings.flush_interval = Duration::from_millis(args.flush_ms);
        settings.lease = Duration::from_secs(args.lease_seconds.max(1));
        let coordinator = Coordinator::open(settings)?;
        let resumed = coordinator.status(None).unwrap_or_default();
        let session = session::open(session::router(&args.listen)?).await?;
        eprintln!(
            "tactbench-service: listening on {} (prefix {}), results in {}, {} sweeps on record",
            args.listen.join(", "),
            args.prefix,
            args.results.display(),
            resumed.len()
        );
        let (stop, shutdown) = tokio::sync::watch::channel(false);
        tokio::spawn(async move {
            wait_for_signal().await;
            let _ = stop.send(true);
        });
        server::serve(session, Keys::new(&args.prefix), coordinator, shutdown).await
    })
}

async fn wait_for_signal() {
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .expect("signal handler");
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        _ = term.recv() => {}
    }
}
