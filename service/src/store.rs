//! The results folder's bookkeeping: `sweeps/<name>/sweep.toml` (as submitted) and
//! `sweeps/<name>/manifest.json` (state, counts, versions, hosts, timings).
//!
//! The manifest is the commit point of a flush: Parquet files of flush `k` count only once
//! a manifest with `committed_flush >= k` has been renamed into place, and results are
//! acknowledged only after that. On restart, files of later flushes (a crash between the
//! file renames and the manifest) are deleted, and the finished jobs are read back from
//! the scenes files that remain.

use crate::error::StoreError;
use crate::sink::SCHEMA_VERSION;
use arrow_array::{Array, StringArray};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ProjectionMask;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::Write;
use std::path::Path;
use tactbench_schemas::messages::{SweepState, PROTOCOL_VERSION};
use tactbench_schemas::TACTBENCH_VERSION;
pub use tactbench_tables::layout::PartFile;
use tactbench_tables::layout::{self, write_atomic, FileError};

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
    /// The client that submitted the sweep (the user of its submit key; empty in
    /// manifests written before it was recorded).
    #[serde(default)]
    pub submitter: String,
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
    /// Verified jobs no two workers agreed on in the time allowed, with each worker's
    /// result in short (`worker: summary`): no rows; they count as done.
    #[serde(default)]
    pub disputed_jobs: BTreeMap<String, Vec<String>>,
    /// Workers caught fabricating results of this sweep (a scene audit), with what was
    /// caught: their hand-ins are refused and their rows removed and run again.
    #[serde(default)]
    pub quarantined: BTreeMap<String, String>,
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
            submitter: String::new(),
            failed_jobs: BTreeMap::new(),
            superseded_below: 0,
            verified_jobs: 0,
            mismatches: Vec::new(),
            disputed_jobs: BTreeMap::new(),
            quarantined: BTreeMap::new(),
        }
    }
}

pub fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

pub fn save_manifest(results: &Path, manifest: &Manifest) -> Result<(), StoreError> {
    let text = serde_json::to_vec_pretty(manifest).expect("a manifest always serialises");
    Ok(write_atomic(
        &layout::manifest_path(results, &manifest.name),
        &text,
    )?)
}

pub fn save_sweep_text(results: &Path, name: &str, toml: &str) -> Result<(), StoreError> {
    Ok(write_atomic(
        &layout::sweep_text_path(results, name),
        toml.as_bytes(),
    )?)
}

/// A sweep found in the results folder.
pub struct Stored {
    pub manifest: Manifest,
    pub toml: String,
}

/// The manifest of sweep `name` as it is on disk (the committed state).
pub fn load_manifest(results: &Path, name: &str) -> Result<Manifest, StoreError> {
    let path = layout::manifest_path(results, name);
    let bytes = std::fs::read(&path).map_err(FileError::at(&path))?;
    serde_json::from_slice(&bytes)
        .map_err(|e| StoreError::damaged(&path, format!("not a tactbench manifest: {e}")))
}

/// A sweep still running when its folder was closed is resumed only by a service that
/// writes the same table schema: its new part files must have the columns of its old ones.
/// A finished sweep of an older schema stays readable (readers see the newer columns as
/// missing in its files).
pub fn check_schema_version(results: &Path, manifest: &Manifest) -> Result<(), StoreError> {
    if manifest.finished_unix.is_some() || manifest.schema_version == SCHEMA_VERSION {
        return Ok(());
    }
    Err(StoreError::damaged(
        &layout::manifest_path(results, &manifest.name),
        format!(
            "sweep {:?} is unfinished and its tables have schema version {}, this service writes {SCHEMA_VERSION}: finish it with tactbench {} or move it out of the results folder",
            manifest.name, manifest.schema_version, manifest.tactbench_version
        ),
    ))
}

/// Every sweep in the results folder, after removing uncommitted and superseded files.
pub fn load_all(results: &Path) -> Result<Vec<Stored>, StoreError> {
    let folder = layout::sweeps_folder(results);
    let Ok(entries) = std::fs::read_dir(&folder) else {
        return Ok(Vec::new());
    };
    let mut names = Vec::new();
    for entry in entries {
        let entry = entry.map_err(FileError::at(&folder))?;
        names.push(entry.file_name().to_string_lossy().into_owned());
    }
    names.sort();
    let mut out = Vec::new();
    for name in names {
        if !layout::manifest_path(results, &name).exists() {
            continue;
        }
        let manifest = load_manifest(results, &name)?;
        let text_path = layout::sweep_text_path(results, &name);
        let toml = std::fs::read_to_string(&text_path).map_err(FileError::at(&text_path))?;
        remove_uncommitted(results, &manifest)?;
        remove_superseded(results, &manifest)?;
        out.push(Stored { manifest, toml });
    }
    Ok(out)
}

/// Part files of a sweep's table (`<table>/sweep=<name>/dim=*/part-*.parquet`), in flush
/// order; stray temporary files are deleted on the way.
pub fn part_files(results: &Path, table: &str, sweep: &str) -> Result<Vec<PartFile>, StoreError> {
    let listing = layout::list_parts(results, table, Some(sweep))?;
    for temporary in &listing.temporaries {
        std::fs::remove_file(temporary).map_err(FileError::at(temporary))?;
    }
    Ok(listing.parts)
}

fn remove_parts(
    results: &Path,
    name: &str,
    doomed: impl Fn(u64) -> bool,
) -> Result<(), StoreError> {
    for table in layout::TABLES {
        for part in part_files(results, table, name)? {
            if doomed(part.sequence) {
                std::fs::remove_file(&part.path).map_err(FileError::at(&part.path))?;
            }
        }
    }
    Ok(())
}

/// Deletes files of flushes the manifest has not committed.
pub fn remove_uncommitted(results: &Path, manifest: &Manifest) -> Result<(), StoreError> {
    remove_parts(results, &manifest.name, |seq| {
        seq > manifest.committed_flush
    })
}

/// Writes, syncs and removes a small file in the results folder: whether results can be
/// written there again (after a disk filled up, say).
pub fn probe_write(results: &Path) -> Result<(), StoreError> {
    let path = results.join(".tactbench-probe");
    let outcome = std::fs::File::create(&path)
        .and_then(|mut file| {
            file.write_all(&[0u8; 64 * 1024])?;
            file.sync_all()
        })
        .map_err(FileError::at(results));
    let _ = std::fs::remove_file(&path);
    Ok(outcome?)
}

/// Deletes files that a committed compaction replaced.
pub fn remove_superseded(results: &Path, manifest: &Manifest) -> Result<(), StoreError> {
    remove_parts(results, &manifest.name, |seq| {
        seq < manifest.superseded_below
    })
}

/// Calls `found` with every job id in the committed scenes files of a sweep.
pub fn committed_job_ids(
    results: &Path,
    sweep: &str,
    found: &mut dyn FnMut(&str),
) -> Result<(), StoreError> {
    for part in part_files(results, "scenes", sweep)? {
        let path = &part.path;
        let file = File::open(path).map_err(FileError::at(path))?;
        let builder =
            ParquetRecordBatchReaderBuilder::try_new(file).map_err(StoreError::parquet(path))?;
        let mask = ProjectionMask::columns(builder.parquet_schema(), ["job_id"]);
        let reader = builder
            .with_projection(mask)
            .build()
            .map_err(StoreError::parquet(path))?;
        for batch in reader {
            let batch = batch?;
            let ids = batch
                .column_by_name("job_id")
                .and_then(|c| c.as_any().downcast_ref::<StringArray>())
                .ok_or_else(|| StoreError::damaged(path, "no job_id column"))?;
            for i in 0..ids.len() {
                found(ids.value(i));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unfinished_sweep_of_another_table_schema_is_not_resumed() {
        let results = Path::new("/results");
        let mut manifest = Manifest::new("old", 10);
        assert!(check_schema_version(results, &manifest).is_ok());
        manifest.schema_version = SCHEMA_VERSION - 1;
        let refused = check_schema_version(results, &manifest)
            .unwrap_err()
            .to_string();
        assert!(
            refused.contains("sweep \"old\" is unfinished")
                && refused.contains(&format!("schema version {}", SCHEMA_VERSION - 1)),
            "{refused}"
        );
        manifest.finished_unix = Some(1);
        assert!(check_schema_version(results, &manifest).is_ok());
    }
}
