//! The Parquet sink: runs and scenes tables, hive-partitioned by sweep and dim
//! (DESIGN §9).
//!
//! ```text
//! <results>/runs/sweep=<name>/dim=<n>/part-<k>.parquet
//! <results>/scenes/sweep=<name>/dim=<n>/part-<k>.parquet
//! ```
//! `sweep` and `dim` live only in the path. Every file is written under a `.`-prefixed
//! temporary name, fsynced, renamed, and its folder fsynced; files are zstd-compressed
//! and carry `tactbench.schema_version`, `tactbench.version` and `tactbench.sweep` in the
//! footer. `k` is the flush sequence number of the sweep: a flush writes one file per
//! (table, dim) it has rows for, and only counts once the manifest records it
//! (see [`crate::store`]).

use anyhow::{Context, Result};
use arrow_array::types::UInt32Type;
use arrow_array::{
    ArrayRef, BooleanArray, Float64Array, ListArray, RecordBatch, StringArray, UInt32Array,
    UInt64Array,
};
use arrow_schema::{Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tactbench_schemas::record::SceneColumns;
use tactbench_schemas::{RunRecord, SceneRecord, TACTBENCH_VERSION};

/// Version of the table schemas; bumped when a (nullable) column is added.
pub const SCHEMA_VERSION: u32 = 1;

fn strings<'a>(values: impl Iterator<Item = &'a str>) -> ArrayRef {
    Arc::new(StringArray::from_iter_values(values))
}

fn lists(values: impl Iterator<Item = Vec<u32>>) -> ArrayRef {
    Arc::new(ListArray::from_iter_primitive::<UInt32Type, _, _>(
        values.map(|v| Some(v.into_iter().map(Some).collect::<Vec<_>>())),
    ))
}

/// The scene columns (`job_id` … `placement`) of a table.
fn scene_columns(rows: &[&SceneColumns]) -> Vec<(&'static str, ArrayRef)> {
    vec![
        ("job_id", strings(rows.iter().map(|r| r.job_id.as_str()))),
        (
            "point",
            Arc::new(UInt32Array::from_iter_values(rows.iter().map(|r| r.point))),
        ),
        (
            "trial",
            Arc::new(UInt32Array::from_iter_values(rows.iter().map(|r| r.trial))),
        ),
        (
            "scene_seed",
            Arc::new(UInt64Array::from_iter_values(
                rows.iter().map(|r| r.scene_seed),
            )),
        ),
        (
            "fingerprint",
            strings(rows.iter().map(|r| r.fingerprint.as_str())),
        ),
        ("sides", lists(rows.iter().map(|r| r.sides.clone()))),
        (
            "cells",
            Arc::new(UInt64Array::from_iter_values(rows.iter().map(|r| r.cells))),
        ),
        (
            "generator",
            strings(rows.iter().map(|r| r.generator.as_str())),
        ),
        (
            "density",
            Arc::new(Float64Array::from_iter(rows.iter().map(|r| r.density))),
        ),
        (
            "generator_params",
            strings(rows.iter().map(|r| r.generator_params.as_str())),
        ),
        (
            "boundary",
            strings(rows.iter().map(|r| r.boundary.as_str())),
        ),
        (
            "placement",
            strings(rows.iter().map(|r| r.placement.as_str())),
        ),
    ]
}

fn u64s(values: impl Iterator<Item = u64>) -> ArrayRef {
    Arc::new(UInt64Array::from_iter_values(values))
}

fn opt_u64s(values: impl Iterator<Item = Option<u64>>) -> ArrayRef {
    Arc::new(UInt64Array::from_iter(values))
}

/// The runs table's columns for some rows (without `sweep` and `dim`).
pub fn run_batch(rows: &[&RunRecord]) -> Result<RecordBatch> {
    let scenes: Vec<&SceneColumns> = rows.iter().map(|r| &r.scene).collect();
    let mut columns = scene_columns(&scenes);
    columns.extend([
        ("planner", strings(rows.iter().map(|r| r.planner.as_str()))),
        (
            "planner_spec",
            strings(rows.iter().map(|r| r.planner_spec.as_str())),
        ),
        ("status", strings(rows.iter().map(|r| r.status.as_str()))),
        (
            "correct",
            Arc::new(BooleanArray::from_iter(rows.iter().map(|r| r.correct))) as ArrayRef,
        ),
        (
            "error",
            Arc::new(StringArray::from_iter(
                rows.iter().map(|r| r.error.as_deref()),
            )) as ArrayRef,
        ),
        ("moves", u64s(rows.iter().map(|r| r.moves))),
        ("line_moves", opt_u64s(rows.iter().map(|r| r.line_moves))),
        (
            "search_moves",
            opt_u64s(rows.iter().map(|r| r.search_moves)),
        ),
        (
            "backtrack_moves",
            opt_u64s(rows.iter().map(|r| r.backtrack_moves)),
        ),
        (
            "surface_searches",
            opt_u64s(rows.iter().map(|r| r.surface_searches)),
        ),
        ("sensed_cubes", u64s(rows.iter().map(|r| r.sensed_cubes))),
        ("memory_cubes", u64s(rows.iter().map(|r| r.memory_cubes))),
        ("expanded", opt_u64s(rows.iter().map(|r| r.expanded))),
        ("manhattan", u64s(rows.iter().map(|r| r.manhattan))),
        ("shortest", opt_u64s(rows.iter().map(|r| r.shortest))),
        ("surface", u64s(rows.iter().map(|r| r.surface))),
        ("surface_face", u64s(rows.iter().map(|r| r.surface_face))),
        ("surface_start", u64s(rows.iter().map(|r| r.surface_start))),
        ("bound", u64s(rows.iter().map(|r| r.bound))),
        (
            "within_bound",
            Arc::new(BooleanArray::from_iter(rows.iter().map(|r| r.within_bound))) as ArrayRef,
        ),
        ("wall_ns", u64s(rows.iter().map(|r| r.wall_ns))),
        ("worker", strings(rows.iter().map(|r| r.worker.as_str()))),
        ("host", strings(rows.iter().map(|r| r.host.as_str()))),
        (
            "tactbench_version",
            strings(rows.iter().map(|r| r.tactbench_version.as_str())),
        ),
    ]);
    batch(columns)
}

/// The scenes table's columns for some rows (without `sweep` and `dim`).
pub fn scene_batch(rows: &[&SceneRecord]) -> Result<RecordBatch> {
    let scenes: Vec<&SceneColumns> = rows.iter().map(|r| &r.scene).collect();
    let mut columns = scene_columns(&scenes);
    columns.extend([
        ("start", lists(rows.iter().map(|r| r.start.clone()))),
        ("goal", lists(rows.iter().map(|r| r.goal.clone()))),
        ("blocked_cubes", u64s(rows.iter().map(|r| r.blocked_cubes))),
        (
            "reachable",
            Arc::new(BooleanArray::from(
                rows.iter().map(|r| r.reachable).collect::<Vec<bool>>(),
            )) as ArrayRef,
        ),
        ("shortest", opt_u64s(rows.iter().map(|r| r.shortest))),
        ("manhattan", u64s(rows.iter().map(|r| r.manhattan))),
        ("surface", u64s(rows.iter().map(|r| r.surface))),
        ("surface_face", u64s(rows.iter().map(|r| r.surface_face))),
        ("surface_start", u64s(rows.iter().map(|r| r.surface_start))),
        ("gen_ns", u64s(rows.iter().map(|r| r.gen_ns))),
    ]);
    batch(columns)
}

/// Nullable exactly where DESIGN §9 allows nulls (`?` columns).
const NULLABLE: &[&str] = &[
    "density",
    "correct",
    "error",
    "line_moves",
    "search_moves",
    "backtrack_moves",
    "surface_searches",
    "expanded",
    "shortest",
    "within_bound",
];

fn batch(columns: Vec<(&'static str, ArrayRef)>) -> Result<RecordBatch> {
    let fields: Vec<Field> = columns
        .iter()
        .map(|(name, array)| Field::new(*name, array.data_type().clone(), NULLABLE.contains(name)))
        .collect();
    let arrays = columns.into_iter().map(|(_, a)| a).collect();
    Ok(RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)?)
}

/// Writes one Parquet file atomically: temporary name, fsync, rename, fsync the folder.
pub fn write_file(path: &Path, batch: &RecordBatch, sweep: &str) -> Result<()> {
    let folder = path.parent().context("a results file has a folder")?;
    std::fs::create_dir_all(folder)
        .with_context(|| format!("cannot create {}", folder.display()))?;
    let name = path
        .file_name()
        .context("a results file has a name")?
        .to_string_lossy();
    let temporary = folder.join(format!(".{name}.tmp"));
    let metadata = vec![
        KeyValue::new(
            "tactbench.schema_version".into(),
            SCHEMA_VERSION.to_string(),
        ),
        KeyValue::new("tactbench.version".into(), TACTBENCH_VERSION.to_string()),
        KeyValue::new("tactbench.sweep".into(), sweep.to_string()),
    ];
    let properties = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(3)?))
        .set_key_value_metadata(Some(metadata))
        .build();
    let file = File::create(&temporary)
        .with_context(|| format!("cannot create {}", temporary.display()))?;
    let mut writer = ArrowWriter::try_new(file, batch.schema(), Some(properties))?;
    writer.write(batch)?;
    let file = writer.into_inner()?;
    file.sync_all()?;
    std::fs::rename(&temporary, path)?;
    File::open(folder)?.sync_all()?;
    Ok(())
}

/// The folder of a table partition.
pub fn partition(results: &Path, table: &str, sweep: &str, dim: u32) -> PathBuf {
    results
        .join(table)
        .join(format!("sweep={sweep}"))
        .join(format!("dim={dim}"))
}

/// The file name of flush `k`.
pub fn part_name(sequence: u64) -> String {
    format!("part-{sequence:06}.parquet")
}

/// Writes one flush of a sweep: runs files first, then scenes files, one per dim.
/// Returns the files written.
pub fn write_flush(
    results: &Path,
    sweep: &str,
    sequence: u64,
    runs: &[RunRecord],
    scenes: &[SceneRecord],
) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let mut runs_by_dim: BTreeMap<u32, Vec<&RunRecord>> = BTreeMap::new();
    for r in runs {
        runs_by_dim.entry(r.dim).or_default().push(r);
    }
    for (dim, rows) in runs_by_dim {
        let path = partition(results, "runs", sweep, dim).join(part_name(sequence));
        write_file(&path, &run_batch(&rows)?, sweep)?;
        written.push(path);
    }
    let mut scenes_by_dim: BTreeMap<u32, Vec<&SceneRecord>> = BTreeMap::new();
    for s in scenes {
        scenes_by_dim.entry(s.dim).or_default().push(s);
    }
    for (dim, rows) in scenes_by_dim {
        let path = partition(results, "scenes", sweep, dim).join(part_name(sequence));
        write_file(&path, &scene_batch(&rows)?, sweep)?;
        written.push(path);
    }
    Ok(written)
}
