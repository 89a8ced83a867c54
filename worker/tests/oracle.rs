//! Property test: on thousands of generated scenes (n = 2..6, every generator, both
//! boundaries, densities up to mostly-unreachable), every makepath variant and bug2 in
//! 2-D report `reached` exactly when BFS finds a path and `no_path` exactly when it does
//! not, within the default limits, and every path is valid cube by cube. Every run's
//! `probe_moves` and `excess` are recounted from its path against the cube-by-cube
//! boundary set, and `makepath` with the default `candidates=known` never enters a cube
//! that is neither a boundary cube nor on the line.
//!
//! Run with `--nocapture` to see the share of makepath runs within `moves <= 2S + d`, per
//! variant and dimension (a finding, not an assertion).

use crate::common;

use common::{accounting_problems, generator_for, problems, run_all};
use rayon::prelude::*;
use std::collections::{BTreeMap, HashSet};
use tactbench_schemas::{Boundary, Placement, SceneSpec};
use tactbench_worker::generate::generate;
use tactbench_worker::line::line_cubes;
use tactbench_worker::stats::reference;

/// Side ranges per dimension: small enough for thousands of runs, large enough for
/// non-trivial obstacles.
fn sides_for(dim: u32, pick: u64) -> Vec<u32> {
    let (low, high) = match dim {
        2 => (6, 22),
        3 => (5, 11),
        4 => (4, 7),
        5 => (3, 5),
        _ => (3, 4),
    };
    let span = high - low + 1;
    (0..dim)
        .map(|axis| low + ((pick >> (4 * axis)) % span as u64) as u32)
        .collect()
}

const DENSITIES: &[f64] = &[0.05, 0.15, 0.25, 0.35, 0.45, 0.55, 0.65, 0.8];

/// The case list: a deterministic spread over dimension, generator, density, boundary
/// and placement.
fn cases() -> Vec<SceneSpec> {
    let mut out = Vec::new();
    let mut seed = 0u64;
    for dim in 2..=6u32 {
        let per_dim = if dim == 2 { 560 } else { 400 };
        for i in 0..per_dim {
            seed += 1;
            let pick = tactbench_worker::rng::derive(seed, 77);
            let sides = sides_for(dim, pick);
            let kind = i % 7;
            let density = DENSITIES[(i / 7) % DENSITIES.len()];
            let boundary = if (i / 56) % 2 == 0 {
                Boundary::Open
            } else {
                Boundary::Walled
            };
            let placement = if (i / 112) % 2 == 0 || kind >= 4 {
                Placement::Corners
            } else {
                Placement::Random { min_distance: 2 }
            };
            out.push(SceneSpec {
                dim,
                generator: generator_for(kind, density, &sides),
                sides,
                boundary,
                placement,
                seed,
            });
        }
    }
    out
}

/// The cases whose scene can be built (some placements do not fit).
fn usable_cases() -> Vec<SceneSpec> {
    cases()
        .into_iter()
        .filter(|spec| generate(spec).is_ok())
        .collect()
}

#[test]
fn every_planner_agrees_with_bfs_on_thousands_of_scenes() {
    let specs = usable_cases();
    assert!(specs.len() >= 2000, "only {} usable scenes", specs.len());
    let results: Vec<_> = specs
        .par_iter()
        .map(|spec| {
            let scene = generate(spec).unwrap();
            let run = run_all(spec);
            let boundary = reference::boundary_cubes(&scene).edge_or_face;
            let line: HashSet<usize> = line_cubes(scene.frame(), scene.start(), scene.goal())
                .0
                .into_iter()
                .collect();
            let found: Vec<String> = run
                .runs
                .iter()
                .flat_map(|r| {
                    let mut found = problems(&scene, r);
                    found.extend(accounting_problems(&scene, &boundary, &line, r));
                    found
                        .into_iter()
                        .map(move |p| format!("{}: {p}", r.record.planner_spec))
                })
                .collect();
            (spec.clone(), run, found)
        })
        .collect();

    let mut failures = Vec::new();
    let mut reachable = [0usize; 2];
    let mut within: BTreeMap<(String, u32), (u64, u64, u64, i64)> = BTreeMap::new();
    let mut by_generator: BTreeMap<(&'static str, bool), usize> = BTreeMap::new();
    let mut by_density: BTreeMap<(String, &'static str), (usize, usize)> = BTreeMap::new();
    let mut misses_without_obstacles = 0u64;
    for (spec, run, found) in &results {
        reachable[usize::from(run.scene.reachable)] += 1;
        *by_generator
            .entry((spec.generator.name(), run.scene.reachable))
            .or_default() += 1;
        if let Some(density) = spec.generator.density() {
            let key = (format!("{density:.2}"), spec.boundary.as_str());
            let entry = by_density.entry(key).or_default();
            entry.0 += usize::from(run.scene.reachable);
            entry.1 += 1;
        }
        for p in found {
            failures.push(format!("{spec:?}\n    {p}"));
        }
        for r in &run.runs {
            if let Some(ok) = r.record.within_bound {
                let entry = within
                    .entry((r.record.planner_spec.clone(), r.record.dim))
                    .or_default();
                entry.0 += u64::from(ok);
                entry.1 += 1;
                entry.3 = if entry.1 == 1 {
                    r.record.excess
                } else {
                    entry.3.max(r.record.excess)
                };
                if !ok && r.record.surface == 0 {
                    misses_without_obstacles += 1;
                } else if !ok {
                    entry.2 += 1;
                }
            }
        }
    }
    eprintln!(
        "scenes: {} ({} reachable, {} unreachable)",
        results.len(),
        reachable[1],
        reachable[0]
    );
    eprintln!("by generator (name, reachable) -> scenes: {by_generator:?}");
    eprintln!("reachable share of uniform/boxes/balls scenes by (density, boundary):");
    for ((density, boundary), (yes, total)) in &by_density {
        eprintln!("  {density} {boundary:<6}: {yes:>3}/{total:<3} reachable");
    }
    eprintln!("share of runs with moves <= 2S + d ({misses_without_obstacles} misses on scenes with S = 0):");
    eprintln!("  (then misses on scenes with S > 0, and the largest excess = moves - 2S - d)");
    for ((spec, dim), (ok, total, real_misses, max_excess)) in &within {
        eprintln!(
            "  {spec:<40} dim {dim}: {ok:>4}/{total:<4} = {:5.1}%   misses with S > 0: {real_misses:>3}   max excess {max_excess:>5}",
            100.0 * *ok as f64 / *total as f64
        );
    }
    assert!(
        reachable[0] >= 200 && reachable[1] >= 200,
        "both outcomes must be well represented: {reachable:?}"
    );
    assert!(
        failures.is_empty(),
        "{} problems, first ones:\n{}",
        failures.len(),
        failures
            .iter()
            .take(15)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
}

/// Every run of `specs` on every usable oracle scene, with its scene; each one must have
/// finished (`reached` or `no_path`) within the default limits.
fn finished_runs(specs: &[&str]) -> Vec<(SceneSpec, tactbench_schemas::RunRecord)> {
    use tactbench_schemas::Status;
    use tactbench_worker::planners::planner_from_spec;
    use tactbench_worker::robot::Limits;
    use tactbench_worker::run::{run_spec, JobKey};
    let planners: Vec<_> = specs
        .iter()
        .map(|s| planner_from_spec(s).unwrap())
        .collect();
    usable_cases()
        .par_iter()
        .flat_map_iter(|spec| {
            let run = run_spec(
                spec,
                &planners,
                Limits::default(),
                false,
                &JobKey::default(),
            )
            .unwrap();
            run.runs.into_iter().map(move |r| {
                let r = r.record;
                assert!(
                    matches!(r.status, Status::Reached | Status::NoPath),
                    "{spec:?}: {:?}",
                    r.status
                );
                (spec.clone(), r)
            })
        })
        .collect()
}

/// `backtrack=stack` never jumps: every backtrack move retraces a search move of the same
/// surface search, so a finished run has at most 2S + d moves, and it does on every oracle
/// scene. It is not complete: a later surface search cannot cross cubes an earlier one
/// entered, and on 33 of the 2,032 scenes (61 with `choice=ordered`), in 2-D to 5-D, it
/// reports `no_path` where BFS reaches the goal (docs/findings.md). So it is no planner to use, only the bound argument made concrete.
#[test]
fn stack_backtracking_keeps_the_bound_on_every_scene_but_loses_some_reachable_goals() {
    const STACK: [&str; 2] = [
        "makepath:backtrack=stack",
        "makepath:backtrack=stack,choice=ordered",
    ];
    let runs = finished_runs(&STACK);
    for (spec, r) in &runs {
        assert!(r.excess <= 0, "{spec:?}: {} over 2S + d", r.excess);
    }
    let wrong: Vec<(&str, &SceneSpec)> = runs
        .iter()
        .filter(|(_, r)| r.correct != Some(true))
        .map(|(spec, r)| (r.planner_spec.as_str(), spec))
        .collect();
    eprintln!(
        "backtrack=stack: within 2S + d on all {} runs; wrong no_path on {}: {wrong:?}",
        runs.len(),
        wrong.len()
    );
    let of = |spec: &str| wrong.iter().filter(|(s, _)| *s == spec).count();
    assert_eq!((of(STACK[0]), of(STACK[1])), (33, 61), "{wrong:?}");
}

/// `backtrack=walk` walks back along the run's whole first-entry tree: each tree edge is
/// walked forward once (a line or search move) and back at most once, and the edges of
/// the tree path to where the run ends never, so moves = 2·|tree| − |that path|. The tree
/// has at most S boundary cubes and d line cubes that are not boundary cubes, so every
/// run is within 2S + 2d, and one that reaches the goal (its path at least d long) within
/// 2S + d (docs/findings.md); both are asserted on every oracle scene.
/// It misses no reachable goal here, and no run goes over 2S + d either (before the walk
/// stopped as soon as the record showed no candidate left on the trail, 56 `no_path` runs
/// did, by up to 21 moves: the walk back to the start); printed and pinned
/// (docs/findings.md).
#[test]
fn walk_backtracking_keeps_two_s_plus_two_d_on_every_scene() {
    use tactbench_schemas::Status;
    const WALK: [&str; 2] = [
        "makepath:backtrack=walk",
        "makepath:backtrack=walk,choice=ordered",
    ];
    let runs = finished_runs(&WALK);
    for (spec, r) in &runs {
        assert!(
            r.moves <= r.bound + r.manhattan,
            "{spec:?}: {} moves over 2S + 2d = {}",
            r.moves,
            r.bound + r.manhattan
        );
        assert!(
            r.status != Status::Reached || r.excess <= 0,
            "{spec:?}: reached {} over 2S + d",
            r.excess
        );
    }
    // Per spec: (wrong runs, runs over 2S + d, of those no_path, largest excess, moves).
    let figures: Vec<(usize, usize, usize, i64, u64)> = WALK
        .iter()
        .map(|&wanted| {
            let of_spec: Vec<_> = runs
                .iter()
                .map(|(_, r)| r)
                .filter(|r| r.planner_spec == wanted)
                .collect();
            let over: Vec<_> = of_spec.iter().filter(|r| r.excess > 0).collect();
            (
                of_spec.iter().filter(|r| r.correct != Some(true)).count(),
                over.len(),
                over.iter().filter(|r| r.status == Status::NoPath).count(),
                of_spec.iter().map(|r| r.excess).max().unwrap_or(i64::MIN),
                of_spec.iter().map(|r| r.moves).sum(),
            )
        })
        .collect();
    eprintln!(
        "backtrack=walk on {} runs: (wrong, over 2S + d, of those no_path, largest excess, total moves) = {figures:?} (default choice, choice=ordered)",
        runs.len()
    );
    let pinned: Vec<(usize, usize, i64)> = figures.iter().map(|f| (f.0, f.1, f.3)).collect();
    assert_eq!(pinned, [(0, 0, 0), (0, 0, 0)], "{figures:?}");
}
