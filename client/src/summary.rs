//! `tactbench results DIR`: a summary read back from the runs table's Parquet files.
//! Per planner spec and dimension: runs, reached %, correct %, median moves, median
//! moves/shortest (reached runs), within-bound % (sensor-based runs).

use anyhow::{bail, Context, Result};
use arrow_array::{Array, BooleanArray, RecordBatch, StringArray, UInt64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ProjectionMask;
use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

#[derive(Default)]
struct Group {
    runs: u64,
    reached: u64,
    correct: u64,
    moves: Vec<u64>,
    ratios: Vec<f64>,
    bound_known: u64,
    within: u64,
}

/// Every `part-*.parquet` below `runs/` (hidden temporary files skipped), with its dim.
fn run_files(results: &Path, sweep: Option<&str>) -> Result<Vec<(u32, PathBuf)>> {
    let root = results.join("runs");
    if !root.is_dir() {
        bail!(
            "{} has no runs table (expected {}/runs/sweep=*/dim=*/part-*.parquet)",
            results.display(),
            results.display()
        );
    }
    let mut out = Vec::new();
    for sweep_dir in std::fs::read_dir(&root)? {
        let sweep_dir = sweep_dir?.path();
        let name = sweep_dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if sweep.is_some_and(|s| name != format!("sweep={s}")) {
            continue;
        }
        for dim_dir in std::fs::read_dir(&sweep_dir)? {
            let dim_dir = dim_dir?.path();
            let dim_name = dim_dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let Some(dim) = dim_name.strip_prefix("dim=").and_then(|d| d.parse().ok()) else {
                continue;
            };
            for file in std::fs::read_dir(&dim_dir)? {
                let path = file?.path();
                let file_name = path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                if file_name.starts_with("part-") && file_name.ends_with(".parquet") {
                    out.push((dim, path));
                }
            }
        }
    }
    Ok(out)
}

fn column<'a, T: 'static>(batch: &'a RecordBatch, name: &str) -> Result<&'a T> {
    batch
        .column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<T>())
        .with_context(|| format!("column {name} is missing or has another type"))
}

fn median_u64(values: &mut [u64]) -> Option<f64> {
    values.sort_unstable();
    let n = values.len();
    (n > 0).then(|| {
        if n % 2 == 1 {
            values[n / 2] as f64
        } else {
            (values[n / 2 - 1] + values[n / 2]) as f64 / 2.0
        }
    })
}

fn median_f64(values: &mut [f64]) -> Option<f64> {
    values.sort_by(|a, b| a.total_cmp(b));
    let n = values.len();
    (n > 0).then(|| {
        if n % 2 == 1 {
            values[n / 2]
        } else {
            (values[n / 2 - 1] + values[n / 2]) / 2.0
        }
    })
}

/// The columns the summary reads.
const COLUMNS: [&str; 6] = [
    "planner_spec",
    "status",
    "correct",
    "moves",
    "shortest",
    "within_bound",
];

/// Reads the runs table below `results` and prints the summary.
pub fn print(results: &Path, sweep: Option<&str>) -> Result<()> {
    let mut by_dim: BTreeMap<u32, BTreeMap<String, Group>> = BTreeMap::new();
    let files = run_files(results, sweep)?;
    for (dim, path) in &files {
        let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(path)?)
            .with_context(|| format!("{} is not a readable Parquet file", path.display()))?;
        let only = ProjectionMask::columns(builder.parquet_schema(), COLUMNS);
        let reader = builder.with_projection(only).build()?;
        let groups = by_dim.entry(*dim).or_default();
        for batch in reader {
            let batch = batch?;
            let spec = column::<StringArray>(&batch, "planner_spec")?;
            let status = column::<StringArray>(&batch, "status")?;
            let correct = column::<BooleanArray>(&batch, "correct")?;
            let moves = column::<UInt64Array>(&batch, "moves")?;
            let shortest = column::<UInt64Array>(&batch, "shortest")?;
            let within = column::<BooleanArray>(&batch, "within_bound")?;
            for i in 0..batch.num_rows() {
                if status.value(i) == "not_applicable" {
                    continue;
                }
                let spec = spec.value(i);
                if !groups.contains_key(spec) {
                    groups.insert(spec.to_string(), Group::default());
                }
                let g = groups.get_mut(spec).expect("inserted");
                g.runs += 1;
                g.correct += u64::from(correct.is_valid(i) && correct.value(i));
                if status.value(i) == "reached" {
                    g.reached += 1;
                    g.moves.push(moves.value(i));
                    if shortest.is_valid(i) && shortest.value(i) > 0 {
                        g.ratios
                            .push(moves.value(i) as f64 / shortest.value(i) as f64);
                    }
                }
                if within.is_valid(i) {
                    g.bound_known += 1;
                    g.within += u64::from(within.value(i));
                }
            }
        }
    }
    let groups: BTreeMap<(String, u32), Group> = by_dim
        .into_iter()
        .flat_map(|(dim, specs)| specs.into_iter().map(move |(spec, g)| ((spec, dim), g)))
        .collect();
    if groups.is_empty() {
        bail!("no runs found below {}", results.display());
    }
    println!(
        "{:<40} {:>3} {:>7} {:>9} {:>9} {:>12} {:>14} {:>12}",
        "planner",
        "dim",
        "runs",
        "reached%",
        "correct%",
        "median moves",
        "moves/shortest",
        "within bound%"
    );
    let pct = |a: u64, b: u64| {
        if b == 0 {
            "-".to_string()
        } else {
            format!("{:.1}", 100.0 * a as f64 / b as f64)
        }
    };
    let opt =
        |v: Option<f64>, digits: usize| v.map_or("-".to_string(), |x| format!("{x:.digits$}"));
    for ((spec, dim), mut g) in groups {
        println!(
            "{:<40} {:>3} {:>7} {:>9} {:>9} {:>12} {:>14} {:>12}",
            spec,
            dim,
            g.runs,
            pct(g.reached, g.runs),
            pct(g.correct, g.runs),
            opt(median_u64(&mut g.moves), 1),
            opt(median_f64(&mut g.ratios), 3),
            pct(g.within, g.bound_known)
        );
    }
    println!("({} files)", files.len());
    Ok(())
}
