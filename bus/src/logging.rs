//! Logging for the three binaries: `tracing` events on standard error, filtered by
//! `RUST_LOG` (e.g. `RUST_LOG=debug`, `RUST_LOG=tactbench_service=debug,zenoh=info`), as
//! text lines or JSON lines (`--log-format json`, one object per event, for collectors).
//! It lives in this crate because Zenoh logs through `tracing` too: one subscriber
//! decides what of both is shown (by default Zenoh's warnings and errors only).
//!
//! Zenoh's `zenoh::api::session` target never logs below `info`: at `debug` it prints the
//! session's configuration, passwords included.
//!
//! Levels: `info` for what an operator follows (sweeps submitted, completed, cancelled;
//! workers joined and lost, with the jobs handed to others; refused messages), `debug`
//! for leases and flushes.

use tracing_subscriber::EnvFilter;

/// How log events are written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    /// One human-readable line per event.
    #[default]
    Text,
    /// One JSON object per line.
    Json,
}

/// What is shown when `RUST_LOG` is not set: tactbench's crates at `level`, everything
/// else (Zenoh) at `warn`.
fn default_filter(level: &str) -> String {
    let ours = [
        "tactbench",
        "tactbench_bus",
        "tactbench_service",
        "tactbench_worker",
    ];
    let mut filter = String::from("warn");
    for target in ours {
        filter.push_str(&format!(",{target}={level}"));
    }
    filter
}

/// Zenoh's session prints its whole configuration at `debug`, the user's password
/// included: events of this target below `info` are never written, whatever `RUST_LOG`
/// says (it may still lower the target further).
const CONFIG_PRINTING_TARGET: &str = "zenoh::api::session";

/// Whether an event may be written at all (see [`CONFIG_PRINTING_TARGET`]).
fn never_secret(metadata: &tracing::Metadata<'_>) -> bool {
    !(metadata.target().starts_with(CONFIG_PRINTING_TARGET)
        && *metadata.level() > tracing::Level::INFO)
}

/// Installs the subscriber (once per process; later calls do nothing).
pub fn init(format: LogFormat, level: &str) {
    use std::io::IsTerminal;
    use tracing_subscriber::filter::filter_fn;
    use tracing_subscriber::prelude::*;
    let filter =
        EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default_filter(level)));
    let layer = tracing_subscriber::fmt::layer()
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(std::io::stderr);
    let registry = tracing_subscriber::registry();
    let _ = match format {
        LogFormat::Text => registry
            .with(
                layer
                    .with_filter(filter)
                    .with_filter(filter_fn(never_secret)),
            )
            .try_init(),
        LogFormat::Json => registry
            .with(
                layer
                    .json()
                    .flatten_event(true)
                    .with_filter(filter)
                    .with_filter(filter_fn(never_secret)),
            )
            .try_init(),
    };
}
