//! The result tables read back from Parquet (through the results layout of
//! `tactbench_tables::layout`), and the exactness check of the end-to-end sweeps.

use arrow_array::{
    Array, BooleanArray, Float64Array, Int64Array, ListArray, RecordBatch, StringArray,
    UInt32Array, UInt64Array,
};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::{Arc, Mutex, OnceLock};
use tactbench_tables::layout;

/// The record batches of a table's files for a sweep, each with its `dim` (from the
/// path); hidden (temporary) files are skipped.
pub fn table_batches(results: &Path, table: &str, sweep: &str) -> Vec<(String, RecordBatch)> {
    let mut out = Vec::new();
    for part in layout::list_parts(results, table, Some(sweep))
        .unwrap()
        .parts
    {
        let file = std::fs::File::open(&part.path).unwrap();
        let reader = ParquetRecordBatchReaderBuilder::try_new(file)
            .unwrap()
            .build()
            .unwrap();
        out.extend(reader.map(|batch| (part.dim.to_string(), batch.unwrap())));
    }
    out
}

/// All rows of a table for a sweep, as maps from column name to a printed value.
pub fn read_table(results: &Path, table: &str, sweep: &str) -> Vec<BTreeMap<String, String>> {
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

fn row_of(batch: &RecordBatch, i: usize) -> BTreeMap<String, String> {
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
pub fn comparable(mut rows: Vec<BTreeMap<String, String>>) -> Vec<String> {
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

/// Jobs and planners of the end-to-end sweeps (`tests/data/e2e.toml`, `e2e-long.toml`).
pub const JOBS: usize = 520;
pub const PLANNERS: usize = 4;

/// Exactly jobs × planners runs rows and jobs scenes rows of an end-to-end sweep (see
/// [`assert_exact_of`]).
pub fn assert_exact(results: &Path, sweep: &str) {
    assert_exact_of(results, sweep, JOBS, PLANNERS);
}

/// Exactly `jobs` × `planners` runs rows and `jobs` scenes rows, no (job, planner) twice,
/// every applicable run correct, partition columns only in the path.
pub fn assert_exact_of(results: &Path, sweep: &str, jobs_wanted: usize, planners: usize) {
    let runs = read_table(results, "runs", sweep);
    let scenes = read_table(results, "scenes", sweep);
    assert_eq!(runs.len(), jobs_wanted * planners, "runs rows");
    assert_eq!(scenes.len(), jobs_wanted, "scenes rows");
    let pairs: BTreeSet<(String, String)> = runs
        .iter()
        .map(|r| (r["job_id"].clone(), r["planner_spec"].clone()))
        .collect();
    assert_eq!(pairs.len(), runs.len(), "a (job, planner) appears twice");
    let jobs: BTreeSet<&String> = scenes.iter().map(|s| &s["job_id"]).collect();
    assert_eq!(jobs.len(), jobs_wanted, "a scene appears twice");
    for row in &runs {
        if row["status"] == "not_applicable" {
            assert!(row["planner"] == "bug2" && row["dim"] != "2", "{row:?}");
        } else {
            assert_eq!(row["correct"], "true", "{row:?}");
        }
    }
}

/// Runs `tactbench run SWEEP_FILE` into `local` and checks that both tables of sweep
/// `name` under `results` hold exactly its rows (timing, worker and host aside); returns
/// the run's output. The run is made once per sweep file (its path and contents) and
/// test binary, and its comparable rows kept: a sweep's rows are the same on every run
/// (the determinism DESIGN fixes; `worker/tests/determinism.rs` checks it), and several
/// suites compare their sweeps with the same file. A later call finds `local` empty.
pub fn assert_equals_tactbench_run(
    results: &Path,
    sweep_file: &str,
    name: &str,
    local: &Path,
) -> Output {
    let reference = local_run(sweep_file, name, local);
    for (table, local_rows) in [("runs", &reference.runs), ("scenes", &reference.scenes)] {
        let stored = comparable(read_table(results, table, name));
        assert_eq!(stored.len(), local_rows.len(), "{table}");
        assert!(
            &stored == local_rows,
            "{table}: the stored rows are not those of tactbench run"
        );
    }
    reference.output.clone()
}

/// The comparable rows of one `tactbench run`, and what it printed.
struct LocalRun {
    output: Output,
    runs: Vec<String>,
    scenes: Vec<String>,
}

/// `tactbench run SWEEP_FILE --results LOCAL` and its rows of sweep `name`, made once per
/// sweep file, contents and name; a test that asks while another makes it waits for it.
fn local_run(sweep_file: &str, name: &str, local: &Path) -> Arc<LocalRun> {
    type Made = Mutex<BTreeMap<(PathBuf, String, String), Arc<OnceLock<Arc<LocalRun>>>>>;
    static MADE: Made = Mutex::new(BTreeMap::new());
    let path = std::fs::canonicalize(sweep_file).expect("the sweep file exists");
    let contents = std::fs::read_to_string(&path).expect("the sweep file reads");
    let cell = MADE
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .entry((path, contents, name.to_string()))
        .or_default()
        .clone();
    cell.get_or_init(|| {
        let output = crate::process::tactbench(&[
            "run",
            sweep_file,
            "--results",
            local.to_str().expect("a UTF-8 path"),
        ]);
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        Arc::new(LocalRun {
            runs: comparable(read_table(local, "runs", name)),
            scenes: comparable(read_table(local, "scenes", name)),
            output,
        })
    })
    .clone()
}
