//! What the job itself fixes, checked on every hand-in after the consistency checks of
//! [`super::check`]: facts that follow from the sweep alone, so a worker cannot make them
//! up however consistent its rows are.
//!
//! - scenes: under `corners` placement (generated scenes) start and goal are the inset
//!   corners of the box, under `fixed` placement the given points; an `empty` scene, or a
//!   `uniform` one of density 0, has no blocked cube and its shortest path is the L1
//!   distance; the fingerprint is 16 lowercase hex digits;
//! - runs: `not_applicable` exactly where the planner's own description says it does not
//!   apply to the dimension; a `step_limit` run stopped at the sweep's move limit, and no
//!   run went past it; `bfs` (the oracle) reaches a reachable goal in exactly `shortest`
//!   moves and says `no_path` only where there is none; `tactbench_version` is a version
//!   (`1.2.3`, optionally `-suffix`) and the fingerprint is well-formed.

use super::{column, Checked, Invalid};
use arrow_array::{Array, ListArray, RecordBatch, StringArray, UInt32Array, UInt64Array};
use std::collections::BTreeMap;
use tactbench_schemas::scene::{Generator, Placement, SceneSpec};
use tactbench_schemas::sweep::Sweep;
use tactbench_schemas::Status;
use tactbench_worker::generate::corners;
use tactbench_worker::planners::{planner_from_spec, Planner};

/// Checks every row of a checked hand-in against what its job fixes (see the module docs).
pub(crate) fn check_fixed(sweep: &Sweep, checked: &Checked) -> Result<(), Invalid> {
    for (_, batch) in &checked.scenes {
        check_scenes(sweep, batch)?;
    }
    let mut planners = Planners::default();
    for (dim, batch) in &checked.runs {
        check_runs(sweep, *dim, batch, &mut planners)?;
    }
    Ok(())
}

/// A fingerprint as the worker writes it: FNV-1a 64 in 16 lowercase hex digits.
fn well_formed_fingerprint(text: &str) -> bool {
    text.len() == 16 && text.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f'))
}

/// A version as `tactbench --version` prints it: `MAJOR.MINOR.PATCH`, optionally `-` and
/// a suffix of letters, digits, `.` and `-`; at most 64 bytes.
fn well_formed_version(text: &str) -> bool {
    let (core, suffix) = text.split_once('-').unwrap_or((text, ""));
    let numbers: Vec<&str> = core.split('.').collect();
    text.len() <= 64
        && numbers.len() == 3
        && numbers
            .iter()
            .all(|n| !n.is_empty() && n.len() <= 9 && n.bytes().all(|b| b.is_ascii_digit()))
        && (!text.contains('-') || !suffix.is_empty())
        && suffix
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'.' || b == b'-')
}

/// The scene a row's job id names (the consistency checks made sure there is one).
fn scene_of(sweep: &Sweep, id: &str) -> Result<SceneSpec, Invalid> {
    sweep
        .job_index(id)
        .and_then(|index| sweep.job(index))
        .map(|job| job.scene)
        .ok_or_else(|| Invalid(format!("job {id:?} is not a job of the sweep")))
}

/// The start and goal a generated scene's placement fixes, if it fixes them.
fn fixed_endpoints(scene: &SceneSpec) -> Option<(Vec<u32>, Vec<u32>)> {
    if matches!(scene.generator, Generator::Map { .. }) {
        return None;
    }
    match &scene.placement {
        Placement::Corners => Some(corners(&scene.sides)),
        Placement::Fixed { start, goal } => Some((start.clone(), goal.clone())),
        Placement::Random { .. } => None,
    }
}

/// Whether the generator draws no obstacle at all.
fn draws_nothing(generator: &Generator) -> bool {
    match generator {
        Generator::Empty => true,
        Generator::Uniform { density } => *density == 0.0,
        _ => false,
    }
}

fn point(list: &ListArray, row: usize) -> Vec<u32> {
    let values = list.value(row);
    values
        .as_any()
        .downcast_ref::<UInt32Array>()
        .map(|v| v.values().to_vec())
        .unwrap_or_default()
}

fn check_scenes(sweep: &Sweep, batch: &RecordBatch) -> Result<(), Invalid> {
    let table = "scenes";
    let ids: &StringArray = column(table, batch, "job_id")?;
    let fingerprints: &StringArray = column(table, batch, "fingerprint")?;
    let start: &ListArray = column(table, batch, "start")?;
    let goal: &ListArray = column(table, batch, "goal")?;
    let blocked: &UInt64Array = column(table, batch, "blocked_cubes")?;
    let shortest: &UInt64Array = column(table, batch, "shortest")?;
    let manhattan: &UInt64Array = column(table, batch, "manhattan")?;
    for row in 0..batch.num_rows() {
        let id = ids.value(row);
        let problem = |what: &str| Invalid(format!("scenes row {row} (job {id}): {what}"));
        if !well_formed_fingerprint(fingerprints.value(row)) {
            return Err(problem("fingerprint is not 16 lowercase hex digits"));
        }
        let scene = scene_of(sweep, id)?;
        if let Some((want_start, want_goal)) = fixed_endpoints(&scene) {
            if point(start, row) != want_start || point(goal, row) != want_goal {
                return Err(problem(&format!(
                    "start and goal are not the ones {} placement fixes ({want_start:?} and {want_goal:?})",
                    scene.placement.name()
                )));
            }
        }
        if draws_nothing(&scene.generator) {
            let shortest = (!shortest.is_null(row)).then(|| shortest.value(row));
            if blocked.value(row) != 0 || shortest != Some(manhattan.value(row)) {
                return Err(problem(
                    "a scene without obstacles has no blocked cube and a shortest path of manhattan moves",
                ));
            }
        }
    }
    Ok(())
}

/// Planners built from the specs rows name, once each.
#[derive(Default)]
struct Planners(BTreeMap<String, Option<Box<dyn Planner>>>);

impl Planners {
    /// Whether the planner of `spec` applies in `dim` (`None`: no such planner here).
    fn applies(&mut self, spec: &str, dim: u32) -> Option<bool> {
        let planner = self
            .0
            .entry(spec.to_string())
            .or_insert_with(|| planner_from_spec(spec).ok());
        planner.as_ref().map(|p| p.applicable(dim as usize).is_ok())
    }
}

fn check_runs(
    sweep: &Sweep,
    dim: u32,
    batch: &RecordBatch,
    planners: &mut Planners,
) -> Result<(), Invalid> {
    let table = "runs";
    let ids: &StringArray = column(table, batch, "job_id")?;
    let names: &StringArray = column(table, batch, "planner")?;
    let specs: &StringArray = column(table, batch, "planner_spec")?;
    let statuses: &StringArray = column(table, batch, "status")?;
    let moves: &UInt64Array = column(table, batch, "moves")?;
    let shortest: &UInt64Array = column(table, batch, "shortest")?;
    let fingerprints: &StringArray = column(table, batch, "fingerprint")?;
    let versions: &StringArray = column(table, batch, "tactbench_version")?;
    let limit = sweep.limits.moves;
    for row in 0..batch.num_rows() {
        let (id, spec, status) = (ids.value(row), specs.value(row), statuses.value(row));
        let problem =
            |what: String| Invalid(format!("runs row {row} (job {id}, planner {spec}): {what}"));
        let applies = planners.applies(spec, dim).ok_or_else(|| {
            problem("no such planner here, so no run of it can be checked".into())
        })?;
        let not_applicable = status == Status::NotApplicable.as_str();
        if not_applicable == applies {
            return Err(problem(format!(
                "status {status} in {dim} dimensions, but the planner {} apply there",
                if applies { "does" } else { "does not" }
            )));
        }
        let moved = moves.value(row);
        if moved > limit || (status == Status::StepLimit.as_str() && moved != limit) {
            return Err(problem(format!(
                "{moved} moves with status {status} under a move limit of {limit} (a run stops exactly at the limit)"
            )));
        }
        if names.value(row) == "bfs" {
            let shortest = (!shortest.is_null(row)).then(|| shortest.value(row));
            let oracle_holds = match status {
                "reached" => shortest == Some(moved),
                "no_path" => shortest.is_none(),
                _ => true,
            };
            if !oracle_holds {
                return Err(problem(format!(
                    "bfs {status} in {moved} moves where the shortest path is {shortest:?}"
                )));
            }
        }
        if !well_formed_fingerprint(fingerprints.value(row)) {
            return Err(problem("fingerprint is not 16 lowercase hex digits".into()));
        }
        if !well_formed_version(versions.value(row)) {
            return Err(problem(format!(
                "tactbench_version {:?} is not a version",
                versions.value(row)
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn versions_and_fingerprints_are_recognised() {
        for good in [
            "0.1.0",
            "12.3.45-rc.1",
            tactbench_schemas::TACTBENCH_VERSION,
        ] {
            assert!(well_formed_version(good), "{good}");
        }
        for bad in ["", "1.2", "1.2.3-", "a.b.c", "1.2.3\n", "1.2.3-\u{1b}[31m"] {
            assert!(!well_formed_version(bad), "{bad:?}");
        }
        assert!(well_formed_fingerprint("0123456789abcdef"));
        for bad in ["0123456789ABCDEF", "0123", "0123456789abcdeg"] {
            assert!(!well_formed_fingerprint(bad), "{bad}");
        }
    }
}
