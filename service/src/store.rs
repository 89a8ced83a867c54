//! The results folder's bookkeeping: `sweeps/<name>/sweep.toml` (as submitted) and
//! `sweeps/<name>/manifest.json` (state, counts, versions, hosts, timings).
//!
//! The manifest is the commit point of a flush: Parquet files of flush `k` count only once
//! a manifest with `committed_flush >= k` has been renamed into place, and results are
//! acknowledged only after that. On restart, files of later flushes (a crash between the
//! file renames and the manifest) are deleted, and the finished jobs are read back from
//! the scenes files that remain.

use crate::sink::SCHEMA_VERSION;
use anyhow::{Context, Result};
use arrow_array::{Array, StringArray};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ProjectionMask;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use tactbench_schemas::messages::{SweepState, PROTOCOL_VERSION};
use tactbench_schemas::TACTBENCH_VERSION;

/// `manifest.json` of a sweep.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    pub name: String,
    pub state: SweepState,
    pub total_jobs: u64,
    pub done_jobs: u64,
    pub runs_rows: u64,
    pub scenes_rows: u64,
    pub failed_runs: u64,
    /// Highest flush sequence whose files are part of the tables (0: none yet).
    pub committed_flush: u64,
    pub tactbench_version: String,
    pub schema_version: u32,
    pub protocol_version: u32,
    /// Hosts that produced results, with their job counts.
    pub hosts: BTreeMap<String, u64>,
    /// Workers that produced results, with their job counts.
    pub workers: BTreeMap<String, u64>,
    pub submitted_unix: u64,
    pub finished_unix: Option<u64>,
    /// Seconds the sweep has been running under a coordinator (summed across restarts).
    pub running_seconds: f64,
    /// Jobs that failed as a whole (their scene could not be built), with the reason.
    /// They have no rows; they count as done.
    #[serde(default)]
    pub failed_jobs: BTreeMap<String, String>,
    /// Part files of flushes below this number were replaced by a compaction (committed
    /// with this manifest) and are deleted (0: none).
    #[serde(default)]
    pub superseded_below: u64,
    /// Verified jobs (`verify` in the sweep) whose results two workers agreed on.
    #[serde(default)]
    pub verified_jobs: u64,
    /// Disagreements between two workers' results of a verified job.
    #[serde(default)]
    pub mismatches: Vec<tactbench_schemas::messages::Mismatch>,
}

impl Manifest {
    pub fn new(name: &str, total_jobs: u64) -> Self {
        Manifest {
            name: name.to_string(),
            state: SweepState::Running,
            total_jobs,
            done_jobs: 0,
            runs_rows: 0,
            scenes_rows: 0,
            failed_runs: 0,
            committed_flush: 0,
            tactbench_version: TACTBENCH_VERSION.to_string(),
            schema_version: SCHEMA_VERSION,
            protocol_version: PROTOCOL_VERSION,
            hosts: BTreeMap::new(),
            workers: BTreeMap::new(),
            submitted_unix: unix_now(),
            finished_unix: None,
            running_seconds: 0.0,
            failed_jobs: BTreeMap::new(),
            superseded_below: 0,
            verified_jobs: 0,
            mismatches: Vec::new(),
        }
    }
}

pub fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

pub fn sweep_folder(results: &Path, name: &str) -> PathBuf {
    results.join("sweeps").join(name)
}

/// Writes a file atomically (temporary name, fsync, rename, fsync the folder).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let folder = path.parent().context("file has a folder")?;
    std::fs::create_dir_all(folder)?;
    let name = path
        .file_name()
        .context("file has a name")?
        .to_string_lossy();
    let temporary = folder.join(format!(".{name}.tmp"));
    let mut file = File::create(&temporary)
        .with_context(|| format!("cannot create {}", temporary.display()))?;
    file.write_all(contents)?;
    file.sync_all()?;
    std::fs::rename(&temporary, path)?;
    File::open(folder)?.sync_all()?;
    Ok(())
}

pub fn save_manifest(results: &Path, manifest: &Manifest) -> Result<()> {
    let path = sweep_folder(results, &manifest.name).join("manifest.json");
    let text = serde_json::to_vec_pretty(manifest)?;
    write_atomic(&path, &text)
}

pub fn save_sweep_text(results: &Path, name: &str, toml: &str) -> Result<()> {
    write_atomic(
        &sweep_folder(results, name).join("sweep.toml"),
        toml.as_bytes(),
    )
}

/// A sweep found in the results folder.
pub struct Stored {
    pub manifest: Manifest,
    pub toml: String,
}

/// Every sweep in the results folder, after removing uncommitted and superseded files.
pub fn load_all(results: &Path) -> Result<Vec<Stored>> {
    let folder = results.join("sweeps");
    let Ok(entries) = std::fs::read_dir(&folder) else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for entry in entries {
        let dir = entry?.path();
        let manifest_path = dir.join("manifest.json");
        if !manifest_path.exists() {
            continue;
        }
        let manifest: Manifest = serde_json::from_slice(&std::fs::read(&manifest_path)?)
            .with_context(|| format!("{} is not a tactbench manifest", manifest_path.display()))?;
        let toml = std::fs::read_to_string(dir.join("sweep.toml"))?;
        remove_uncommitted(results, &manifest)?;
        remove_superseded(results, &manifest)?;
        out.push(Stored { manifest, toml });
    }
    Ok(out)
}

/// A part file of a table partition.
pub struct PartFile {
    /// The flush (or compaction) that wrote it.
    pub sequence: u64,
    pub dim: u32,
    pub path: PathBuf,
}

/// The flush number in a part file name: `part-<k>.parquet` or `part-<k>-<i>.parquet`.
fn sequence_of(name: &str) -> Option<u64> {
    let rest = name.strip_prefix("part-")?.strip_suffix(".parquet")?;
    rest.split('-').next()?.parse().ok()
}

/// Part files of a sweep's table (`<table>/sweep=<name>/dim=*/part-*.parquet`), in flush
/// order; stray temporary files are deleted on the way.
pub fn part_files(results: &Path, table: &str, sweep: &str) -> Result<Vec<PartFile>> {
    let root = results.join(table).join(format!("sweep={sweep}"));
    let mut out = Vec::new();
    let Ok(dims) = std::fs::read_dir(&root) else {
        return Ok(out);
    };
    for dim in dims {
        let dim_path = dim?.path();
        let Some(dim) = dim_path
            .file_name()
            .and_then(|n| n.to_str()?.strip_prefix("dim=")?.parse().ok())
        else {
            continue;
        };
        for file in std::fs::read_dir(&dim_path)? {
            let path = file?.path();
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            if let Some(sequence) = sequence_of(&name) {
                out.push(PartFile {
                    sequence,
                    dim,
                    path,
                });
            } else if name.starts_with('.') && name.ends_with(".tmp") {
                std::fs::remove_file(&path)?;
            }
        }
    }
    out.sort_by(|a, b| (a.sequence, &a.path).cmp(&(b.sequence, &b.path)));
    Ok(out)
}

fn remove_parts(results: &Path, name: &str, doomed: impl Fn(u64) -> bool) -> Result<()> {
    for table in ["runs", "scenes"] {
        for part in part_files(results, table, name)? {
            if doomed(part.sequence) {
                std::fs::remove_file(&part.path)?;
            }
        }
    }
    Ok(())
}

/// Deletes files of flushes the manifest has not committed.
pub fn remove_uncommitted(results: &Path, manifest: &Manifest) -> Result<()> {
    remove_parts(results, &manifest.name, |seq| {
        seq > manifest.committed_flush
    })
}

/// Deletes files that a committed compaction replaced.
/// Writes, syncs and removes a small file in the results folder: whether results can be
/// written there again (after a disk filled up, say).
pub fn probe_write(results: &Path) -> Result<()> {
    use std::io::Write;
    let path = results.join(".tactbench-probe");
    let outcome = (|| -> Result<()> {
        let mut file = std::fs::File::create(&path)
            .with_context(|| format!("cannot write in {}", results.display()))?;
        file.write_all(&[0u8; 64 * 1024])
            .and_then(|()| file.sync_all())
            .with_context(|| format!("cannot write in {}", results.display()))
    })();
    let _ = std::fs::remove_file(&path);
    outcome
}

pub fn remove_superseded(results: &Path, manifest: &Manifest) -> Result<()> {
    remove_parts(results, &manifest.name, |seq| {
        seq < manifest.superseded_below
    })
}

/// Calls `found` with every job id in the committed scenes files of a sweep.
pub fn committed_job_ids(results: &Path, sweep: &str, found: &mut dyn FnMut(&str)) -> Result<()> {
    for part in part_files(results, "scenes", sweep)? {
        let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(&part.path)?)?;
        let mask = ProjectionMask::columns(builder.parquet_schema(), ["job_id"]);
        let reader = builder.with_projection(mask).build()?;
        for batch in reader {
            let batch = batch?;
            let ids = batch
                .column_by_name("job_id")
                .and_then(|c| c.as_any().downcast_ref::<StringArray>())
                .with_context(|| format!("{} has no job_id column", part.path.display()))?;
            for i in 0..ids.len() {
                found(ids.value(i));
            }
        }
    }
    Ok(())
}
