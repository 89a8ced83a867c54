//! The runs rows of a hand-in checked one by one: each consistent in itself (statuses,
//! the split of the moves, the backtrack legs, bound and excess, `within_bound`) and with
//! its scene and the sweep's planner, in the sweep's order.

use super::*;
use tactbench_schemas::record::{SceneStats, UnknownStatus};
use tactbench_worker::planners::published_bound;

/// Whether `legs` backtrack legs, the longest of `longest` moves, can make up `moves`
/// backtrack moves: none without moves, else each leg at least one move and at most the
/// longest (`legs + longest − 1 ≤ moves ≤ legs · longest`).
pub(super) fn backtrack_legs_fit(
    moves: Option<u64>,
    (legs, longest): (Option<u64>, Option<u64>),
) -> bool {
    let (Some(moves), Some(legs), Some(longest)) = (moves, legs, longest) else {
        return true;
    };
    if moves == 0 || legs == 0 || longest == 0 {
        return moves == 0 && legs == 0 && longest == 0;
    }
    u128::from(legs) + u128::from(longest) - 1 <= u128::from(moves)
        && u128::from(moves) <= u128::from(legs) * u128::from(longest)
}

/// What every runs row is checked against.
pub(super) struct RunContext<'a> {
    pub(super) sweep: &'a Sweep,
    pub(super) expected: &'a Expected<'a>,
    pub(super) facts: &'a [Option<SceneFacts>],
    pub(super) worker: &'a str,
    pub(super) host: &'a str,
}

/// The run columns of a runs batch.
pub(super) struct RunColumnsOf<'b> {
    pub(super) planner: &'b StringArray,
    pub(super) spec: &'b StringArray,
    pub(super) status: &'b StringArray,
    pub(super) correct: &'b BooleanArray,
    pub(super) moves: &'b UInt64Array,
    pub(super) line: &'b UInt64Array,
    pub(super) search: &'b UInt64Array,
    pub(super) backtrack: &'b UInt64Array,
    pub(super) legs: &'b UInt64Array,
    pub(super) longest_leg: &'b UInt64Array,
    pub(super) probe: &'b UInt64Array,
    pub(super) manhattan: &'b UInt64Array,
    pub(super) shortest: &'b UInt64Array,
    pub(super) surface: &'b UInt64Array,
    pub(super) surface_face: &'b UInt64Array,
    pub(super) surface_start: &'b UInt64Array,
    pub(super) surface_faces: &'b UInt64Array,
    pub(super) bound: &'b UInt64Array,
    pub(super) excess: &'b Int64Array,
    pub(super) within: &'b BooleanArray,
    pub(super) obstacles: &'b UInt64Array,
    pub(super) perimeters: &'b UInt64Array,
    pub(super) line_perimeters: &'b UInt64Array,
    pub(super) own_bound: &'b UInt64Array,
    pub(super) within_own: &'b BooleanArray,
    pub(super) final_distance: &'b UInt64Array,
    pub(super) worker: &'b StringArray,
    pub(super) host: &'b StringArray,
}

impl<'b> RunColumnsOf<'b> {
    pub(super) fn new(batch: &'b RecordBatch) -> Result<Self, Invalid> {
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
            legs: column(t, batch, "backtracks")?,
            longest_leg: column(t, batch, "longest_backtrack")?,
            probe: column(t, batch, "probe_moves")?,
            manhattan: column(t, batch, "manhattan")?,
            shortest: column(t, batch, "shortest")?,
            surface: column(t, batch, "surface")?,
            surface_face: column(t, batch, "surface_face")?,
            surface_start: column(t, batch, "surface_start")?,
            surface_faces: column(t, batch, "surface_faces")?,
            bound: column(t, batch, "bound")?,
            excess: column(t, batch, "excess")?,
            within: column(t, batch, "within_bound")?,
            obstacles: column(t, batch, "obstacles")?,
            perimeters: column(t, batch, "perimeters")?,
            line_perimeters: column(t, batch, "line_perimeters")?,
            own_bound: column(t, batch, "own_bound")?,
            within_own: column(t, batch, "within_own_bound")?,
            final_distance: column(t, batch, "final_distance")?,
            worker: column(t, batch, "worker")?,
            host: column(t, batch, "host")?,
        })
    }
}

/// Whether `spec` (as a worker wrote it: canonical, defaults dropped) is the sweep's
/// planner `wanted`: the same name, and every parameter it names set as `wanted` sets it.
pub(super) fn same_planner(wanted: &str, spec: &str) -> bool {
    let (Ok(wanted), Ok(spec)) = (PlannerSpec::parse(wanted), PlannerSpec::parse(spec)) else {
        return false;
    };
    wanted.name == spec.name && spec.params.iter().all(|p| wanted.params.contains(p))
}

pub(super) fn check_runs(
    context: &RunContext,
    dim: u32,
    batch: &RecordBatch,
    seen: &mut [bool],
) -> Result<(), Invalid> {
    let scene = SceneColumnsOf::new("runs", batch)?;
    let run = RunColumnsOf::new(batch)?;
    let planners = &context.sweep.planners;
    // The last `planner_spec` found to be each planner's: rows repeat it, and
    // `same_planner` parses both specs.
    let mut known: Vec<Option<&str>> = vec![None; planners.len()];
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
            check_run(context, &run, at, (wanted, &mut known[k]), &fact)
                .map_err(|e| problem(e.0))?;
        }
        row += planners.len();
    }
    Ok(())
}

/// One runs row against itself, its scene and the hand-in.
/// `planner` is the sweep's spec of the row's planner and the last spec of a row found
/// to be it (which is then not parsed again).
fn check_run<'b>(
    context: &RunContext,
    run: &RunColumnsOf<'b>,
    row: usize,
    (wanted, known): (&str, &mut Option<&'b str>),
    scene: &SceneFacts,
) -> Result<(), Invalid> {
    let spec = run.spec.value(row);
    if *known != Some(spec) {
        if !same_planner(wanted, spec) {
            return Err(format!("planner_spec {spec:?} is not the sweep's {wanted:?}").into());
        }
        *known = Some(spec);
    }
    if spec.split(':').next() != Some(run.planner.value(row)) {
        return Err(format!(
            "planner {:?} is not the name of {spec:?}",
            run.planner.value(row)
        )
        .into());
    }
    let status: Status =
        (run.status.value(row).parse()).map_err(|e: UnknownStatus| Invalid(e.to_string()))?;
    let moves = run.moves.value(row);
    let split = [run.line, run.search, run.backtrack].map(|c| opt_u64(c, row));
    let finished = status.finished();
    let limit = status.stopped_short();
    let probe = opt_u64(run.probe, row);
    let legs = (opt_u64(run.legs, row), opt_u64(run.longest_leg, row));
    let correct = match status {
        Status::Reached | Status::NoPath => Some((status == Status::Reached) == scene.reachable),
        Status::Error => Some(false),
        _ => None,
    };
    let bound = run.bound.value(row);
    let within = opt_bool(run.within, row);
    let own_bound = opt_u64(run.own_bound, row);
    let within_own = opt_bool(run.within_own, row);
    let terms = SceneStats {
        manhattan: scene.manhattan,
        surface: scene.surface,
        perimeters: scene.perimeters,
        line_perimeters: scene.line_perimeters,
        ..SceneStats::default()
    };
    let published = published_bound(run.planner.value(row)).and_then(|b| b.moves(&terms));
    let final_distance = opt_u64(run.final_distance, row);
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
            "backtracks and longest_backtrack are set exactly where the moves are split",
            legs.0.is_some() == split[2].is_some() && legs.1.is_some() == split[2].is_some(),
        ),
        (
            "backtracks and longest_backtrack do not fit backtrack_moves",
            backtrack_legs_fit(split[2], legs),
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
            "own_bound is not the planner's published bound on this scene",
            own_bound == published,
        ),
        (
            "within_own_bound is set without own_bound",
            own_bound.is_some() || within_own.is_none(),
        ),
        (
            "within_own_bound is set on a run that neither finished nor stopped at a limit",
            finished || limit || within_own.is_none(),
        ),
        (
            "within_own_bound does not say moves <= own_bound",
            within_own.is_none_or(|w| own_bound.is_some_and(|own| w == (moves <= own))),
        ),
        (
            "within_own_bound is missing on a limit run over its own bound",
            !limit
                || own_bound.is_none_or(|own| moves <= own)
                || within_own.is_some()
                || split[1].is_none(),
        ),
        (
            "obstacles is not the scene's",
            opt_u64(run.obstacles, row) == scene.obstacles,
        ),
        (
            "perimeters is not the scene's",
            opt_u64(run.perimeters, row) == scene.perimeters,
        ),
        (
            "line_perimeters is not the scene's",
            opt_u64(run.line_perimeters, row) == scene.line_perimeters,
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
            "surface_faces is not the scene's",
            run.surface_faces.value(row) == scene.surface_faces,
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
            "final_distance is not set exactly where the goal is reachable and the planner ran",
            final_distance.is_some() == (scene.reachable && status != Status::NotApplicable),
        ),
        (
            "final_distance is not 0 exactly on reached runs",
            (final_distance == Some(0)) == (status == Status::Reached),
        ),
        // The run's path joins start and end, so by the triangle inequality the end's
        // distance differs from the start's by at most the moves.
        (
            "final_distance and moves do not fit the shortest path",
            final_distance.is_none_or(|f| {
                scene.shortest.is_some_and(|s| {
                    u128::from(s) <= u128::from(f) + u128::from(moves)
                        && u128::from(f) <= u128::from(s) + u128::from(moves)
                })
            }),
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
