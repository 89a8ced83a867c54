//! The hand-in checks as they were before [`super`] read list columns in place and
//! stopped parsing a repeated `planner_spec` again: the functions that changed, kept as
//! they were (the rest they call is [`super`]'s, unchanged; [`super::check_run`] is
//! given no known spec, so it parses every row's as before), as the reference that the
//! tests hold the faster checks to (the same verdict, the same words, for honest and
//! damaged hand-ins alike). Not compiled outside tests.

use super::{
    check_lease, check_run, column, error_runs, failed_offsets, opt_u64, total_rows, with_dims,
    Checked, Expected, Invalid, JobColumns, RunColumnsOf, RunContext, SceneFacts,
};
use arrow_array::{Array, BooleanArray, Float64Array, ListArray, RecordBatch, StringArray};
use arrow_array::{UInt32Array, UInt64Array};
use tactbench_schemas::messages::HandIn;
use tactbench_schemas::sweep::Sweep;
use tactbench_tables::{ipc, run_schema, scene_schema};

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
    let surface_faces: &UInt64Array = column(table, batch, "surface_faces")?;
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
            surface_faces: surface_faces.value(row),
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
            (
                "surface_face is more than surface_faces",
                fact.surface_face <= fact.surface_faces,
            ),
            (
                "surface_faces is zero but surface_face is not, or the other way round",
                (fact.surface_faces == 0) == (fact.surface_face == 0),
            ),
        ];
        if let Some((what, _)) = possible.iter().find(|(_, ok)| !ok) {
            return Err(problem((*what).into()));
        }
        facts[offset] = Some(fact);
    }
    Ok(())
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
            check_run(context, &run, at, (wanted, &mut None), &fact).map_err(|e| problem(e.0))?;
        }
        row += planners.len();
    }
    Ok(())
}
