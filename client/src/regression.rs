//! `tactbench compare OLD NEW --sweep S`: the same sweep run twice (two results folders,
//! or two sweeps of one folder), row by row. Per planner: the rows identical in every
//! column that is not timing or host, the rows that differ (the first ten job ids and
//! the columns that differ), the jobs only one side has, and the paired ratio of
//! `wall_ns` (new over old) with its bootstrap interval. Exit status 0 when every
//! deterministic column agrees and both sides have the same jobs, 1 otherwise.

use crate::intervals::{bootstrap, Statistic, Uncertainty};
use crate::summary::{cell, run_files};
use anyhow::{Context, Result};
use arrow_array::{Array, StringArray, UInt64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::path::Path;

/// Columns that may differ between two honest runs of one sweep: timing, where it ran,
/// and which tactbench wrote it.
pub const NOT_COMPARED: &[&str] = &["wall_ns", "worker", "host", "tactbench_version"];

/// One row: its deterministic columns (name, value as text) and its `wall_ns`.
struct Row {
    values: Vec<(String, String)>,
    wall_ns: u64,
}

/// The runs of `sweep` below `results`, by (planner spec, job id).
fn read_rows(results: &Path, sweep: &str) -> Result<BTreeMap<(String, String), Row>> {
    let files = run_files(results, Some(sweep))?;
    if files.is_empty() {
        anyhow::bail!("no runs of sweep {sweep:?} below {}", results.display());
    }
    let mut rows = BTreeMap::new();
    for part in files {
        let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(&part.path)?)
            .with_context(|| format!("{} is not a readable Parquet file", part.path.display()))?;
        for batch in builder.build()? {
            let batch = batch?;
            let schema = batch.schema();
            let text = |name: &str| -> Result<StringArray> {
                Ok((batch
                    .column_by_name(name)
                    .and_then(|c| c.as_any().downcast_ref::<StringArray>()))
                .with_context(|| format!("{}: no {name} column of text", part.path.display()))?
                .clone())
            };
            let (jobs, specs) = (text("job_id")?, text("planner_spec")?);
            let wall = (batch
                .column_by_name("wall_ns")
                .and_then(|c| c.as_any().downcast_ref::<UInt64Array>()))
            .with_context(|| format!("{}: no wall_ns column", part.path.display()))?
            .clone();
            for row in 0..batch.num_rows() {
                let mut values = vec![("dim".to_string(), part.dim.to_string())];
                for (field, column) in schema.fields().iter().zip(batch.columns()) {
                    if !NOT_COMPARED.contains(&field.name().as_str()) {
                        values.push((field.name().clone(), cell(column.as_ref(), row)?));
                    }
                }
                let key = (specs.value(row).to_string(), jobs.value(row).to_string());
                rows.insert(
                    key,
                    Row {
                        values,
                        wall_ns: wall.value(row),
                    },
                );
            }
        }
    }
    Ok(rows)
}

/// What one planner's rows say on both sides.
#[derive(Default)]
struct Report {
    identical: u64,
    differing: Vec<(String, Vec<String>)>,
    only_old: Vec<String>,
    only_new: Vec<String>,
    wall_ratios: Vec<f64>,
}

/// Compares the sweep in both folders and prints the report; `Ok(true)` when every
/// deterministic column agrees and both have the same runs.
pub fn print(
    (old, old_sweep): (&Path, &str),
    (new, new_sweep): (&Path, &str),
    ci: &Uncertainty,
) -> Result<bool> {
    let (before, after) = (read_rows(old, old_sweep)?, read_rows(new, new_sweep)?);
    let mut reports: BTreeMap<String, Report> = BTreeMap::new();
    let keys: BTreeSet<&(String, String)> = before.keys().chain(after.keys()).collect();
    for key @ (spec, job) in keys {
        let report = reports.entry(spec.clone()).or_default();
        match (before.get(key), after.get(key)) {
            (Some(a), Some(b)) => {
                // `sweep` names the sweep each side was run as; it may differ by design.
                let differ: Vec<String> = (a.values.iter())
                    .filter(|(name, value)| {
                        name != "sweep"
                            && b.values.iter().find(|(n, _)| n == name).map(|(_, v)| v)
                                != Some(value)
                    })
                    .map(|(name, _)| name.clone())
                    .collect();
                if differ.is_empty() {
                    report.identical += 1;
                } else {
                    report.differing.push((job.clone(), differ));
                }
                if a.wall_ns > 0 {
                    report.wall_ratios.push(b.wall_ns as f64 / a.wall_ns as f64);
                }
            }
            (Some(_), None) => report.only_old.push(job.clone()),
            (None, Some(_)) => report.only_new.push(job.clone()),
            (None, None) => {}
        }
    }
    let mut agree = true;
    println!(
        "{} ({old_sweep}) against {} ({new_sweep}); compared: every runs column but {}",
        old.display(),
        new.display(),
        NOT_COMPARED.join(", ")
    );
    for (spec, r) in &reports {
        let ratio = Statistic::Median.of(&mut r.wall_ratios.clone());
        let interval = bootstrap(&r.wall_ratios, Statistic::Median, ci);
        let timing = match (ratio, interval) {
            (Some(m), Some((lo, hi))) => format!("median wall_ns new/old {m:.3} ({lo:.3}–{hi:.3})"),
            _ => "no timing to compare".into(),
        };
        println!(
            "{spec}: {} identical, {} differ, {} only in old, {} only in new; {timing}",
            r.identical,
            r.differing.len(),
            r.only_old.len(),
            r.only_new.len()
        );
        for (job, columns) in r.differing.iter().take(10) {
            println!("  {job}: {}", columns.join(", "));
        }
        for (side, jobs) in [("old", &r.only_old), ("new", &r.only_new)] {
            if !jobs.is_empty() {
                let first: Vec<&str> = jobs.iter().take(10).map(String::as_str).collect();
                println!("  only in {side}: {}", first.join(", "));
            }
        }
        agree &= r.differing.is_empty() && r.only_old.is_empty() && r.only_new.is_empty();
    }
    println!(
        "{}",
        if agree {
            "every deterministic column agrees"
        } else {
            "the runs differ"
        }
    );
    Ok(agree)
}
