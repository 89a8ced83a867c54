//! The hand-in checks as they were before [`super`] read list columns in place and
//! stopped parsing a repeated `planner_spec` again: kept verbatim as the reference that
//! the tests hold the faster checks to (the same verdict, the same words, for honest and
//! damaged hand-ins alike). Not compiled outside tests.
#![allow(dead_code)]

use arrow_array::{
    Array, BooleanArray, Float64Array, Int64Array, ListArray, RecordBatch, StringArray,
    UInt32Array, UInt64Array,
};
use std::sync::Arc;
use tactbench_schemas::messages::{HandIn, Lease};
use tactbench_schemas::planner_spec::PlannerSpec;
use tactbench_schemas::scene::Generator;
use tactbench_schemas::sweep::Sweep;
use tactbench_schemas::Status;
use tactbench_tables::{ipc, run_schema, scene_schema};

/// The first problem found in a hand-in, in words (the `invalid` reply's message).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub(crate) struct Invalid(pub String);

impl From<String> for Invalid {
    fn from(reason: String) -> Self {
        Invalid(reason)
    }
}

impl From<&str> for Invalid {
    fn from(reason: &str) -> Self {
        Invalid(reason.to_string())
    }
}

impl From<tactbench_tables::TableError> for Invalid {
    fn from(error: tactbench_tables::TableError) -> Self {
        Invalid(error.to_string())
    }
}

/// A hand-in's record batches, checked.
#[derive(Default)]
pub(crate) struct Checked {
    pub runs: Vec<(u32, RecordBatch)>,
    pub scenes: Vec<(u32, RecordBatch)>,
    pub failed_runs: u64,
}

/// Checks a hand-in against its sweep (whose text hashes to `hash`); see the module docs.
pub(crate) fn check(sweep: &Sweep, hash: &str, hand_in: &HandIn) -> Result<Checked, Invalid> {
    let header = &hand_in.header;
    let lease = &header.lease;
    check_lease(sweep, hash, lease)?;
    let failed = failed_offsets(lease, hand_in)?;
    let runs = with_dims(
        "runs",
        ipc::decode("runs", &hand_in.runs, &run_schema()),
        &header.runs_dims,
    )?;
    let scenes = with_dims(
        "scenes",
        ipc::decode("scenes", &hand_in.scenes, &scene_schema()),
        &header.scenes_dims,
    )?;
    let jobs = lease.jobs() - failed.iter().filter(|&&f| f).count() as u64;
    let planners = sweep.planners.len() as u64;
    let (run_rows, scene_rows) = (total_rows(&runs), total_rows(&scenes));
    if scene_rows != jobs || run_rows != jobs * planners {
        return Err(format!(
            "{scene_rows} scenes rows and {run_rows} runs rows for {jobs} jobs of {planners} planners"
        ).into());
    }
    let expected = Expected::of_lease(sweep, lease, &failed);
    let mut facts: Vec<Option<SceneFacts>> = vec![None; lease.jobs() as usize];
    for (dim, batch) in &scenes {
        check_scenes(&expected, *dim, batch, &mut facts)?;
    }
    let context = RunContext {
        sweep,
        expected: &expected,
        facts: &facts,
        worker: &header.worker,
        host: &header.host,
    };
    let mut seen = vec![false; lease.jobs() as usize];
    for (dim, batch) in &runs {
        check_runs(&context, *dim, batch, &mut seen)?;
    }
    let failed_runs = runs.iter().map(|(_, b)| error_runs(b)).sum();
    Ok(Checked {
        runs,
        scenes,
        failed_runs,
    })
}

fn check_lease(sweep: &Sweep, hash: &str, lease: &Lease) -> Result<(), Invalid> {
    if lease.sweep_hash != hash {
        return Err(format!(
            "results for sweep text {} of {:?}, whose text here is {hash}",
            lease.sweep_hash, lease.sweep
        )
        .into());
    }
    if lease.start >= lease.end || lease.end > sweep.jobs() {
        return Err(format!(
            "lease {}..{} is not a range of the sweep's {} jobs",
            lease.start,
            lease.end,
            sweep.jobs()
        )
        .into());
    }
    Ok(())
}

/// Which jobs of the lease failed as a whole, by offset in the lease.
fn failed_offsets(lease: &Lease, hand_in: &HandIn) -> Result<Vec<bool>, Invalid> {
    let mut failed = vec![false; lease.jobs() as usize];
    for f in &hand_in.header.failed {
        if !(lease.start..lease.end).contains(&f.job) {
            return Err(format!("failed job {} lies outside the lease", f.job).into());
        }
        let slot = &mut failed[(f.job - lease.start) as usize];
        if *slot {
            return Err(format!("failed job {} is listed twice", f.job).into());
        }
        *slot = true;
    }
    Ok(failed)
}

fn with_dims(
    table: &str,
    batches: Result<Vec<RecordBatch>, tactbench_tables::TableError>,
    dims: &[u32],
) -> Result<Vec<(u32, RecordBatch)>, Invalid> {
    let batches = batches?;
    if batches.len() != dims.len() {
        return Err(format!(
            "{table}: {} record batches but {} dims",
            batches.len(),
            dims.len()
        )
        .into());
    }
    if let Some(dim) = dims.iter().find(|&&d| !(1..=64).contains(&d)) {
        return Err(format!("{table}: dim {dim} is out of range").into());
    }
    Ok(dims.iter().copied().zip(batches).collect())
}

fn total_rows(batches: &[(u32, RecordBatch)]) -> u64 {
    batches.iter().map(|(_, b)| b.num_rows() as u64).sum()
}

/// Runs rows whose status is `error`.
pub(crate) fn error_runs(batch: &RecordBatch) -> u64 {
    let Some(status) = batch
        .column_by_name("status")
        .and_then(|c| c.as_any().downcast_ref::<StringArray>())
    else {
        return 0;
    };
    (0..status.len())
        .filter(|&i| status.value(i) == "error")
        .count() as u64
}

/// The scene columns a job must have, from the sweep.
struct JobColumns {
    job_id: String,
    point: u32,
    trial: u32,
    scene_seed: u64,
    dim: u32,
    /// `None` for maps (their sides come from the file).
    sides: Option<Vec<u32>>,
    generator: &'static str,
    density: Option<f64>,
    generator_params: Arc<str>,
    boundary: &'static str,
    placement: &'static str,
}

/// The expected columns of every job of a lease (`None`: the job failed, or the sweep
/// cannot build it), by offset.
struct Expected<'s> {
    sweep: &'s Sweep,
    start: u64,
    jobs: Vec<Option<JobColumns>>,
}

impl<'s> Expected<'s> {
    fn of_lease(sweep: &'s Sweep, lease: &Lease, failed: &[bool]) -> Self {
        // Jobs of one point share their generator's parameters: format them once.
        let mut params: Option<(u32, Arc<str>)> = None;
        let jobs = (lease.start..lease.end)
            .zip(failed)
            .map(|(index, &failed)| {
                let job = sweep.job(index).filter(|_| !failed)?;
                let shared = match &params {
                    Some((point, text)) if *point == job.point => text.clone(),
                    _ => {
                        let text: Arc<str> = job.scene.generator.params_json().into();
                        params = Some((job.point, text.clone()));
                        text
                    }
                };
                let map = matches!(job.scene.generator, Generator::Map { .. });
                Some(JobColumns {
                    point: job.point,
                    trial: job.trial,
                    scene_seed: job.scene.seed,
                    dim: job.scene.dim,
                    sides: (!map).then(|| job.scene.sides.clone()),
                    generator: job.scene.generator.name(),
                    density: job.scene.generator.density(),
                    generator_params: shared,
                    boundary: job.scene.boundary.as_str(),
                    placement: job.scene.placement.name(),
                    job_id: job.job_id,
                })
            })
            .collect();
        Expected {
            sweep,
            start: lease.start,
            jobs,
        }
    }

    /// The offset and expected columns of the job a row names (its `job_id` exactly).
    fn of_row(&self, table: &str, row: usize, id: &str) -> Result<(usize, &JobColumns), Invalid> {
        self.sweep
            .job_index(id)
            .and_then(|index| index.checked_sub(self.start))
            .and_then(|offset| {
                let job = self.jobs.get(usize::try_from(offset).ok()?)?.as_ref()?;
                (job.job_id == id).then_some((offset as usize, job))
            })
            .ok_or_else(|| {
                Invalid(format!(
                    "{table} row {row}: job {id:?} is not a job of the lease that did not fail"
                ))
            })
    }
}

/// The typed columns a check reads. The schema was checked exactly, so a missing column
/// or a wrong type cannot happen; it is still an error, never a panic.
fn column<'b, T: Array + 'static>(
    table: &str,
    batch: &'b RecordBatch,
    name: &str,
) -> Result<&'b T, Invalid> {
    batch
        .column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<T>())
        .ok_or_else(|| {
            Invalid(format!(
                "{table}: column {name} is missing or of the wrong type"
            ))
        })
}

fn opt_u64(column: &UInt64Array, row: usize) -> Option<u64> {
    column.is_valid(row).then(|| column.value(row))
}

fn opt_bool(column: &BooleanArray, row: usize) -> Option<bool> {
    column.is_valid(row).then(|| column.value(row))
}

fn list(column: &ListArray, row: usize) -> Result<Vec<u32>, Invalid> {
    let values = column.value(row);
    let values = values
        .as_any()
        .downcast_ref::<UInt32Array>()
        .ok_or("a list column is not of u32")?;
    if values.null_count() > 0 {
        return Err("a list has a null entry".into());
    }
    Ok(values.values().to_vec())
}

/// The scene columns of a batch of either table.
struct SceneColumnsOf<'b> {
    job_id: &'b StringArray,
    point: &'b UInt32Array,
    trial: &'b UInt32Array,
    scene_seed: &'b UInt64Array,
    sides: &'b ListArray,
    cells: &'b UInt64Array,
    generator: &'b StringArray,
    density: &'b Float64Array,
    generator_params: &'b StringArray,
    boundary: &'b StringArray,
    placement: &'b StringArray,
}

impl<'b> SceneColumnsOf<'b> {
    fn new(table: &str, batch: &'b RecordBatch) -> Result<Self, Invalid> {
        Ok(SceneColumnsOf {
            job_id: column(table, batch, "job_id")?,
            point: column(table, batch, "point")?,
            trial: column(table, batch, "trial")?,
            scene_seed: column(table, batch, "scene_seed")?,
            sides: column(table, batch, "sides")?,
            cells: column(table, batch, "cells")?,
            generator: column(table, batch, "generator")?,
            density: column(table, batch, "density")?,
            generator_params: column(table, batch, "generator_params")?,
            boundary: column(table, batch, "boundary")?,
            placement: column(table, batch, "placement")?,
        })
    }

    /// The first scene column of `row` that is not the job's, by name.
    fn mismatch(
        &self,
        row: usize,
        dim: u32,
        job: &JobColumns,
    ) -> Result<Option<&'static str>, Invalid> {
        let density = self.density.is_valid(row).then(|| self.density.value(row));
        let sides = list(self.sides, row)?;
        let cells: u64 = sides.iter().map(|&s| u64::from(s)).product();
        let checks = [
            ("dim", dim == job.dim),
            ("point", self.point.value(row) == job.point),
            ("trial", self.trial.value(row) == job.trial),
            ("scene_seed", self.scene_seed.value(row) == job.scene_seed),
            (
                "sides",
                job.sides
                    .as_ref()
                    .map_or(sides.len() == job.dim as usize, |s| *s == sides),
            ),
            ("cells", self.cells.value(row) == cells),
            ("generator", self.generator.value(row) == job.generator),
            (
                "density",
                density.map(f64::to_bits) == job.density.map(f64::to_bits),
            ),
            (
                "generator_params",
                self.generator_params.value(row) == &*job.generator_params,
            ),
            ("boundary", self.boundary.value(row) == job.boundary),
            ("placement", self.placement.value(row) == job.placement),
        ];
        Ok(checks.iter().find(|(_, ok)| !ok).map(|(name, _)| *name))
    }
}

/// What the runs rows of a job are checked against, from its scenes row.
#[derive(Clone, Copy)]
struct SceneFacts {
    reachable: bool,
    shortest: Option<u64>,
    manhattan: u64,
    surface: u64,
    surface_face: u64,
    surface_start: u64,
}

fn check_scenes(
    expected: &Expected,
    dim: u32,
    batch: &RecordBatch,
    facts: &mut [Option<SceneFacts>],
) -> Result<(), Invalid> {
    let table = "scenes";
    let scene = SceneColumnsOf::new(table, batch)?;
    let start: &ListArray = column(table, batch, "start")?;
    let goal: &ListArray = column(table, batch, "goal")?;
    let blocked: &UInt64Array = column(table, batch, "blocked_cubes")?;
    let reachable: &BooleanArray = column(table, batch, "reachable")?;
    let shortest: &UInt64Array = column(table, batch, "shortest")?;
    let manhattan: &UInt64Array = column(table, batch, "manhattan")?;
    let surface: &UInt64Array = column(table, batch, "surface")?;
    let surface_face: &UInt64Array = column(table, batch, "surface_face")?;
    let surface_start: &UInt64Array = column(table, batch, "surface_start")?;
    for row in 0..batch.num_rows() {
        let id = scene.job_id.value(row);
        let (offset, job) = expected.of_row(table, row, id)?;
        let problem = |what: String| Invalid(format!("scenes row {row} (job {id}): {what}"));
        if let Some(name) = scene.mismatch(row, dim, job)? {
            return Err(problem(format!("{name} is not the job's")));
        }
        if facts[offset].is_some() {
            return Err(problem("a second scenes row".into()));
        }
        let sides = list(scene.sides, row)?;
        let (from, to) = (list(start, row)?, list(goal, row)?);
        let inside = |p: &[u32]| p.len() == sides.len() && p.iter().zip(&sides).all(|(c, s)| c < s);
        if !inside(&from) || !inside(&to) {
            return Err(problem("start or goal lies outside the box".into()));
        }
        let l1: u64 = from
            .iter()
            .zip(&to)
            .map(|(a, b)| u64::from(a.abs_diff(*b)))
            .sum();
        let fact = SceneFacts {
            reachable: reachable.value(row),
            shortest: opt_u64(shortest, row),
            manhattan: manhattan.value(row),
            surface: surface.value(row),
            surface_face: surface_face.value(row),
            surface_start: surface_start.value(row),
        };
        let cells = scene.cells.value(row);
        let possible = [
            (
                "manhattan is not the L1 distance from start to goal",
                fact.manhattan == l1,
            ),
            (
                "shortest is set exactly when the goal is reachable",
                fact.shortest.is_some() == fact.reachable,
            ),
            (
                "shortest is less than manhattan",
                fact.shortest.is_none_or(|s| s >= fact.manhattan),
            ),
            (
                "more cubes blocked than the box has",
                blocked.value(row) <= cells,
            ),
            (
                "surface_face is more than surface",
                fact.surface_face <= fact.surface,
            ),
            (
                "surface_start is more than surface",
                fact.surface_start <= fact.surface,
            ),
        ];
        if let Some((what, _)) = possible.iter().find(|(_, ok)| !ok) {
            return Err(problem((*what).into()));
        }
        facts[offset] = Some(fact);
    }
    Ok(())
}

/// What every runs row is checked against.
struct RunContext<'a> {
    sweep: &'a Sweep,
    expected: &'a Expected<'a>,
    facts: &'a [Option<SceneFacts>],
    worker: &'a str,
    host: &'a str,
}

/// The run columns of a runs batch.
struct RunColumnsOf<'b> {
    planner: &'b StringArray,
    spec: &'b StringArray,
    status: &'b StringArray,
    correct: &'b BooleanArray,
    moves: &'b UInt64Array,
    line: &'b UInt64Array,
    search: &'b UInt64Array,
    backtrack: &'b UInt64Array,
    probe: &'b UInt64Array,
    manhattan: &'b UInt64Array,
    shortest: &'b UInt64Array,
    surface: &'b UInt64Array,
    surface_face: &'b UInt64Array,
    surface_start: &'b UInt64Array,
    bound: &'b UInt64Array,
    excess: &'b Int64Array,
    within: &'b BooleanArray,
    worker: &'b StringArray,
    host: &'b StringArray,
}

impl<'b> RunColumnsOf<'b> {
    fn new(batch: &'b RecordBatch) -> Result<Self, Invalid> {
        let t = "runs";
        Ok(RunColumnsOf {
            planner: column(t, batch, "planner")?,
            spec: column(t, batch, "planner_spec")?,
            status: column(t, batch, "status")?,
            correct: column(t, batch, "correct")?,
            moves: column(t, batch, "moves")?,
            line: column(t, batch, "line_moves")?,
            search: column(t, batch, "search_moves")?,
            backtrack: column(t, batch, "backtrack_moves")?,
            probe: column(t, batch, "probe_moves")?,
            manhattan: column(t, batch, "manhattan")?,
            shortest: column(t, batch, "shortest")?,
            surface: column(t, batch, "surface")?,
            surface_face: column(t, batch, "surface_face")?,
            surface_start: column(t, batch, "surface_start")?,
            bound: column(t, batch, "bound")?,
            excess: column(t, batch, "excess")?,
            within: column(t, batch, "within_bound")?,
            worker: column(t, batch, "worker")?,
            host: column(t, batch, "host")?,
        })
    }
}

const STATUSES: [Status; 6] = [
    Status::Reached,
    Status::NoPath,
    Status::StepLimit,
    Status::TimeLimit,
    Status::Error,
    Status::NotApplicable,
];

fn status_of(text: &str) -> Option<Status> {
    STATUSES.iter().copied().find(|s| s.as_str() == text)
}

/// Whether `spec` (as a worker wrote it: canonical, defaults dropped) is the sweep's
/// planner `wanted`: the same name, and every parameter it names set as `wanted` sets it.
fn same_planner(wanted: &str, spec: &str) -> bool {
    let (Ok(wanted), Ok(spec)) = (PlannerSpec::parse(wanted), PlannerSpec::parse(spec)) else {
        return false;
    };
    wanted.name == spec.name && spec.params.iter().all(|p| wanted.params.contains(p))
}

fn check_runs(
    context: &RunContext,
    dim: u32,
    batch: &RecordBatch,
    seen: &mut [bool],
) -> Result<(), Invalid> {
    let scene = SceneColumnsOf::new("runs", batch)?;
    let run = RunColumnsOf::new(batch)?;
    let planners = &context.sweep.planners;
    let mut row = 0;
    while row < batch.num_rows() {
        let id = scene.job_id.value(row);
        let (offset, job) = context.expected.of_row("runs", row, id)?;
        if seen[offset] {
            return Err(format!(
                "runs row {row} (job {id}): the job's runs are not next to each other"
            )
            .into());
        }
        seen[offset] = true;
        let fact = context.facts[offset].ok_or_else(|| {
            Invalid(format!(
                "runs row {row} (job {id}): the job has no scenes row"
            ))
        })?;
        for (k, wanted) in planners.iter().enumerate() {
            let at = row + k;
            let problem = |what: String| {
                Invalid(format!(
                    "runs row {at} (job {id}, planner {wanted}): {what}"
                ))
            };
            if at >= batch.num_rows() || scene.job_id.value(at) != id {
                return Err(problem(
                    "missing: a job has one run per planner of the sweep, in order".into(),
                ));
            }
            if let Some(name) = scene.mismatch(at, dim, job)? {
                return Err(problem(format!("{name} is not the job's")));
            }
            check_run(context, &run, at, wanted, &fact).map_err(|e| problem(e.0))?;
        }
        row += planners.len();
    }
    Ok(())
}

/// One runs row against itself, its scene and the hand-in.
fn check_run(
    context: &RunContext,
    run: &RunColumnsOf,
    row: usize,
    wanted: &str,
    scene: &SceneFacts,
) -> Result<(), Invalid> {
    let spec = run.spec.value(row);
    if !same_planner(wanted, spec) {
        return Err(format!("planner_spec {spec:?} is not the sweep's {wanted:?}").into());
    }
    if spec.split(':').next() != Some(run.planner.value(row)) {
        return Err(format!(
            "planner {:?} is not the name of {spec:?}",
            run.planner.value(row)
        )
        .into());
    }
    let status = status_of(run.status.value(row)).ok_or_else(|| {
        Invalid(format!(
            "status {:?} is not a status",
            run.status.value(row)
        ))
    })?;
    let moves = run.moves.value(row);
    let split = [run.line, run.search, run.backtrack].map(|c| opt_u64(c, row));
    let finished = matches!(status, Status::Reached | Status::NoPath);
    let limit = matches!(status, Status::StepLimit | Status::TimeLimit);
    let probe = opt_u64(run.probe, row);
    let correct = match status {
        Status::Reached | Status::NoPath => Some((status == Status::Reached) == scene.reachable),
        Status::Error => Some(false),
        _ => None,
    };
    let bound = run.bound.value(row);
    let within = opt_bool(run.within, row);
    let facts = [
        (
            "line, search and backtrack moves are split only partly",
            split.iter().all(Option::is_some) || split.iter().all(Option::is_none),
        ),
        (
            "moves is not line + search + backtrack moves",
            split.iter().any(Option::is_none)
                || split
                    .iter()
                    .flatten()
                    .try_fold(0u64, |a, &b| a.checked_add(b))
                    == Some(moves),
        ),
        (
            "bound is not 2 surface + manhattan",
            scene
                .surface
                .checked_mul(2)
                .and_then(|s| s.checked_add(scene.manhattan))
                == Some(bound),
        ),
        (
            "probe_moves is set exactly where the moves are split",
            probe.is_some() == split[1].is_some(),
        ),
        (
            "probe_moves is more than search_moves",
            probe.is_none_or(|p| split[1].is_some_and(|s| p <= s)),
        ),
        (
            "excess is not moves - bound",
            i128::from(run.excess.value(row)) == i128::from(moves) - i128::from(bound),
        ),
        (
            "within_bound is set on a run that neither finished nor stopped at a limit",
            finished || limit || within.is_none(),
        ),
        (
            "within_bound does not say moves <= bound",
            within.is_none_or(|w| w == (moves <= bound)),
        ),
        (
            "within_bound is missing on a limit run over the bound",
            !limit || moves <= bound || within.is_some() || split[1].is_none(),
        ),
        (
            "manhattan is not the scene's",
            run.manhattan.value(row) == scene.manhattan,
        ),
        (
            "shortest is not the scene's",
            opt_u64(run.shortest, row) == scene.shortest,
        ),
        (
            "surface is not the scene's",
            run.surface.value(row) == scene.surface,
        ),
        (
            "surface_face is not the scene's",
            run.surface_face.value(row) == scene.surface_face,
        ),
        (
            "surface_start is not the scene's",
            run.surface_start.value(row) == scene.surface_start,
        ),
        (
            "correct does not follow from the status and the scene",
            opt_bool(run.correct, row) == correct,
        ),
        (
            "reached a goal the scene cannot reach",
            status != Status::Reached || scene.reachable,
        ),
        (
            "reached in fewer moves than the shortest path",
            status != Status::Reached || scene.shortest.is_some_and(|s| moves >= s),
        ),
        (
            "worker is not the hand-in's",
            run.worker.value(row) == context.worker,
        ),
        (
            "host is not the hand-in's",
            run.host.value(row) == context.host,
        ),
    ];
    match facts.iter().find(|(_, ok)| !ok) {
        Some((what, _)) => Err(Invalid((*what).to_string())),
        None => Ok(()),
    }
}
