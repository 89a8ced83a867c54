//! Row-level work on batches that the coordinator needs only in rare cases: which job
//! each row belongs to (from `job_id`), keeping the rows of some jobs (a hand-in that
//! overlaps jobs already stored), and putting rows in job order (compaction).

use crate::TableError;
use arrow_array::{Array, BooleanArray, RecordBatch, StringArray, UInt32Array};
use arrow_select::filter::filter_record_batch;
use arrow_select::take::take_record_batch;

/// The `job_id` column of a batch.
pub fn job_ids<'b>(
    table: &'static str,
    batch: &'b RecordBatch,
) -> Result<&'b StringArray, TableError> {
    string_column(table, batch, "job_id")
}

/// The string column `name` of a batch.
pub fn string_column<'b>(
    table: &'static str,
    batch: &'b RecordBatch,
    name: &str,
) -> Result<&'b StringArray, TableError> {
    batch
        .column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<StringArray>())
        .ok_or_else(|| TableError::Shape {
            table,
            reason: format!("no {name} column of strings"),
        })
}

/// The job index of every row, by `index_of(job_id)`; an id that is not a job of the
/// sweep is an error naming it.
pub fn job_indices(
    table: &'static str,
    batch: &RecordBatch,
    index_of: &dyn Fn(&str) -> Option<u64>,
) -> Result<Vec<u64>, TableError> {
    let ids = job_ids(table, batch)?;
    (0..ids.len())
        .map(|row| {
            let id = ids.value(row);
            index_of(id).ok_or_else(|| TableError::Shape {
                table,
                reason: format!("row {row}: job_id {id:?} is not a job of this sweep"),
            })
        })
        .collect()
}

/// The rows of `batch` whose entry in `keep` is true.
pub fn keep_rows(batch: &RecordBatch, keep: &[bool]) -> Result<RecordBatch, TableError> {
    let mask = BooleanArray::from(keep.to_vec());
    Ok(filter_record_batch(batch, &mask)?)
}

/// `batch` with its rows in the order of `keys` (stable: equal keys keep their order).
pub fn sorted_by<K: Ord>(batch: &RecordBatch, keys: &[K]) -> Result<RecordBatch, TableError> {
    let mut order: Vec<u32> = (0..keys.len() as u32).collect();
    order.sort_by(|&a, &b| keys[a as usize].cmp(&keys[b as usize]));
    if order.windows(2).all(|w| w[0] < w[1]) {
        return Ok(batch.clone());
    }
    Ok(take_record_batch(batch, &UInt32Array::from(order))?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run_batch;
    use tactbench_schemas::RunRecord;

    fn batch(ids: &[&str]) -> RecordBatch {
        let records: Vec<RunRecord> = ids
            .iter()
            .map(|id| crate::columns::sample_run(id))
            .collect();
        run_batch(&records.iter().collect::<Vec<_>>()).unwrap()
    }

    fn index(id: &str) -> Option<u64> {
        id.strip_prefix('j')?.parse().ok()
    }

    #[test]
    fn rows_are_kept_and_sorted_by_job() {
        let b = batch(&["j3", "j1", "j2", "j1"]);
        let jobs = job_indices("runs", &b, &index).unwrap();
        assert_eq!(jobs, vec![3, 1, 2, 1]);
        let kept = keep_rows(&b, &[true, false, true, false]).unwrap();
        assert_eq!(job_indices("runs", &kept, &index).unwrap(), vec![3, 2]);
        let sorted = sorted_by(&b, &jobs).unwrap();
        assert_eq!(
            job_indices("runs", &sorted, &index).unwrap(),
            vec![1, 1, 2, 3]
        );
        let err = job_indices("runs", &batch(&["x"]), &index).unwrap_err();
        assert!(err.to_string().contains("\"x\""), "{err}");
    }
}
