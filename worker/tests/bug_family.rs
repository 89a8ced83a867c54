//! The Bug family beyond `bug1` and `bug2`: move counts worked out by hand on hand-built
//! scenes, and on thousands of generated 2-D scenes every run checked against the BFS
//! oracle and cube by cube. The complete members (`alg1`, `alg2`, `rev1`, `rev2`,
//! `distbug`, both hands) reach exactly the reachable goals and say `no_path` for the
//! others; for the incomplete ones (`wall-follower`, `com`, `pledge`) and the
//! `random-walk` floor, a
//! `reached` run reaches a reachable goal along a valid path, a `loop` run ends within its
//! stated number of moves, and no run ends otherwise.

use crate::common;

use common::{generator_for, path_problems, walls_scene};
use rayon::prelude::*;
use std::collections::BTreeMap;
use tactbench_schemas::{Boundary, Generator, Placement, RunRecord, SceneSpec, Status};
use tactbench_worker::planners::planner_from_spec;
use tactbench_worker::robot::Limits;
use tactbench_worker::run::{run_scene, run_spec, scene_columns, JobKey, RunOutput};
use tactbench_worker::scene::Scene;

fn run_one(scene: &Scene, spec: &str, limits: Limits) -> RunOutput {
    let planner = planner_from_spec(spec).unwrap();
    let scene_spec = SceneSpec {
        dim: scene.frame().dim() as u32,
        sides: scene.frame().sides().to_vec(),
        boundary: scene.boundary(),
        placement: Placement::Corners,
        generator: Generator::Empty,
        seed: 0,
    };
    let columns = scene_columns(&scene_spec, scene, &JobKey::default());
    let mut run = run_scene(
        scene,
        columns,
        0,
        &[planner],
        limits,
        true,
        &JobKey::default(),
    );
    run.runs.remove(0)
}

/// Free cubes of the frame (the box, and the ring around it when it is open).
fn free_cubes(scene: &Scene) -> u64 {
    (0..scene.frame().len())
        .filter(|&c| !scene.is_blocked(c))
        .count() as u64
}

/// The moves a `loop` run of `planner` may take: the states it can be in (`com`: 4
/// following headings and heading for the goal, per free cube; `wall-follower`: 4
/// headings per free cube, after a straight walk of at most a side of the frame).
/// `pledge`: 8 per free cube, a limit this test checks rather than one proven (its
/// counter can take it round a lap again when a lap brings the count nearer zero).
fn loop_moves_limit(planner: &str, scene: &Scene) -> u64 {
    let free = free_cubes(scene);
    match planner {
        "com" => 5 * free,
        "pledge" => 8 * free,
        "wall-follower" => 4 * free + *scene.frame().sides().iter().max().unwrap() as u64 + 2,
        other => panic!("{other} does not loop"),
    }
}

/// Fails with the problems `problems` finds in `run`, if any.
fn assert_no_problems(scene: &Scene, run: &RunOutput) {
    let found = problems(scene, run);
    assert!(found.is_empty(), "{found:?} {:?}", run.path);
}

/// What must hold for a run of an incomplete planner (or the random walk).
fn problems(scene: &Scene, run: &RunOutput) -> Vec<String> {
    let r = &run.record;
    let reachable = r.shortest.is_some();
    let mut out = Vec::new();
    match r.status {
        Status::Reached if reachable => {
            if r.moves < r.shortest.unwrap() {
                out.push(format!("reached in {} moves, fewer than bfs", r.moves));
            }
        }
        Status::Loop if r.planner != "random-walk" => {
            let limit = loop_moves_limit(&r.planner, scene);
            if r.moves > limit {
                out.push(format!("a loop of {} moves, over {limit}", r.moves));
            }
        }
        Status::StepLimit if r.planner == "random-walk" => {}
        Status::NoPath if r.planner == "random-walk" && !reachable => {}
        other => out.push(format!(
            "status {other:?} with reachable = {reachable} ({:?})",
            r.error
        )),
    }
    if r.correct != (r.status.finished()).then_some(true) {
        out.push(format!(
            "correct = {:?} for status {:?}",
            r.correct, r.status
        ));
    }
    let path = run.path.as_ref().expect("paths recorded");
    out.extend(path_problems(scene, path, r.status == Status::Reached));
    if path.len() as u64 != r.moves + 1 {
        out.push(format!("{} path cubes for {} moves", path.len(), r.moves));
    }
    out
}

/// Figure 2's wall (as in `known_answers`): the line y = 2 from (0,2) to (8,2) meets the
/// wall x = 4, y = 1..=4. The wall follower walks 3 moves east to (3,2); with the left
/// hand it turns south and goes round the wall: (3,1) (3,0) (4,0) (5,0) (5,1) ... (5,5)
/// (4,5) (3,5) (3,4) (3,3) (3,2) (3,1), the 14 cubes around the wall and the first again:
/// 15 following moves, and the state after the first of them, (3,1) heading south, is
/// back: `loop` after 18 moves (3 line moves, 13 into new cubes, 2 into cubes entered
/// before). It never passes the goal.
#[test]
fn the_wall_follower_goes_round_the_first_wall_for_ever() {
    let scene = walls_scene([9, 6], &[(4, 1..=4)], 2);
    let run = run_one(&scene, "wall-follower", Limits::default());
    let r = &run.record;
    assert_eq!((r.status, r.moves), (Status::Loop, 18), "{:?}", run.path);
    // Into new cubes: the 13 round the wall; (3,2) and (3,1) again are backtrack moves.
    assert_eq!(
        (r.line_moves, r.search_moves, r.backtrack_moves),
        (Some(3), Some(13), Some(2))
    );
    assert_eq!(r.correct, None);
    assert_no_problems(&scene, &run);
}

/// The same wall for Com: 3 moves east to (3,2), where east is blocked: it follows the
/// wall south with the left hand, (3,1) (where east, the goal's way, is blocked) and
/// (3,0), where east is free: it leaves. From (3,0) the goal (8,2) is 5 east and 2 north:
/// east to (4,0) (5,0) (6,0) (7,0) (at (6,0) the two distances tie at 2: the lower axis,
/// east), north to (7,1), east to (8,1), north to (8,2): 7 moves. 12 in all, the shortest
/// path's length, with 1 hit.
#[test]
fn com_leaves_the_wall_as_soon_as_the_goals_way_is_free() {
    let scene = walls_scene([9, 6], &[(4, 1..=4)], 2);
    let run = run_one(&scene, "com", Limits::default());
    let r = &run.record;
    assert_eq!((r.status, r.moves), (Status::Reached, 12), "{:?}", run.path);
    assert_eq!(r.shortest, Some(12));
    assert_eq!((r.line_moves, r.search_moves), (Some(10), Some(2)));
    assert_eq!(r.surface_searches, Some(1));
    assert_no_problems(&scene, &run);
}

/// The cup: the goal (4,2) behind the cup's bottom x = 3, y = 1..=3, whose arms y = 1
/// and y = 3 reach back to x = 1; the start (0,2) in front of the opening; open box 6 × 5.
fn cup_scene() -> Scene {
    let mut scene = Scene::empty(&[6, 5], Boundary::Open, &[0, 2], &[4, 2]).unwrap();
    for point in [[3, 1], [3, 2], [3, 3], [2, 1], [1, 1], [2, 3], [1, 3]] {
        let cube = scene.frame().index_of_box_point(&point);
        scene.set_blocked(cube, true);
    }
    scene
}

/// Com in a cup: the goal (4,2) sits behind the cup's bottom x = 3, y = 1..=3, whose arms
/// y = 1 and y = 3 reach back to x = 1; the robot starts at (0,2), in front of the
/// opening. East to (1,2), (2,2); (3,2) is blocked: a hit. With the left hand it turns
/// south: (2,1) is blocked, so it goes back west to (1,2)... the hand rule at (2,2)
/// heading south: east (3,2) blocked, south (2,1) blocked, west (1,2) free: to (1,2),
/// heading west. There the goal's way (east, (2,2)) is free: it leaves, to (2,2), and is
/// back where it hit, heading for the goal: the state (2,2) heading for the goal comes
/// back after 4 moves: `loop`. Bug2 gets out of the cup (its leave rule needs the line
/// and a larger index); `wall-follower` too, by never leaving.
#[test]
fn com_loops_in_a_cup_that_bug2_leaves() {
    let scene = cup_scene();
    let com = run_one(&scene, "com", Limits::default());
    assert_eq!(
        (com.record.status, com.record.moves),
        (Status::Loop, 4),
        "{:?}",
        com.path
    );
    assert!(
        problems(&scene, &com).is_empty(),
        "{:?}",
        problems(&scene, &com)
    );
    let bug2 = run_one(&scene, "bug2", Limits::default());
    assert_eq!(bug2.record.status, Status::Reached);
    let follower = run_one(&scene, "wall-follower", Limits::default());
    assert_eq!(
        follower.record.status,
        Status::Reached,
        "{:?}",
        follower.path
    );
}

/// The random walk reaches a reachable goal, the same way under the same seed, and a
/// goal it cannot reach ends it at the move limit; walled in, it says `no_path`.
#[test]
fn the_random_walk_is_seeded_and_never_gives_up() {
    let scene = walls_scene([9, 6], &[(4, 1..=4)], 2);
    let first = run_one(&scene, "random-walk", Limits::default());
    let again = run_one(&scene, "random-walk", Limits::default());
    assert_eq!(first.record.status, Status::Reached);
    assert_eq!(first.path, again.path);
    assert!(problems(&scene, &first).is_empty());
    let sealed = walls_scene([9, 6], &[(4, 0..=5)], 2);
    let mut walled = Scene::empty(&[9, 6], Boundary::Walled, &[0, 2], &[8, 2]).unwrap();
    for y in 0..6 {
        let cube = walled.frame().index_of_box_point(&[4, y]);
        walled.set_blocked(cube, true);
    }
    let limits = Limits {
        max_moves: 5_000,
        ..Limits::default()
    };
    // Open: round the wall's ends through the ring outside the box; walled: never.
    assert_eq!(
        run_one(&sealed, "random-walk", limits).record.status,
        Status::Reached
    );
    let stuck = run_one(&walled, "random-walk", limits);
    assert_eq!(
        (stuck.record.status, stuck.record.moves),
        (Status::StepLimit, 5_000)
    );
    assert!(
        problems(&walled, &stuck).is_empty(),
        "{:?}",
        problems(&walled, &stuck)
    );
    let mut boxed = Scene::empty(&[3, 3], Boundary::Walled, &[1, 1], &[2, 2]).unwrap();
    for point in [[0, 1], [2, 1], [1, 0], [1, 2]] {
        let cube = boxed.frame().index_of_box_point(&point);
        boxed.set_blocked(cube, true);
    }
    let none = run_one(&boxed, "random-walk", limits);
    assert_eq!((none.record.status, none.record.moves), (Status::NoPath, 0));
}

/// A walled 7 × 5 box with the start (0,2), the goal (6,2) and `blocked` cubes: the line
/// is y = 2 and a cube's index on it is its x.
fn seven_by_five(blocked: &[[u32; 2]]) -> Scene {
    let mut scene = Scene::empty(&[7, 5], Boundary::Walled, &[0, 2], &[6, 2]).unwrap();
    for point in blocked {
        let cube = scene.frame().index_of_box_point(point);
        scene.set_blocked(cube, true);
    }
    scene
}

/// The status, moves and obstacles hit of `spec` on `scene`, every rule of `problems`
/// (the complete planners' ones) checked.
fn counted(scene: &Scene, spec: &str) -> (Status, u64, Option<u64>) {
    let run = run_one(scene, spec, Limits::default());
    let found = common::problems(scene, &run);
    assert!(found.is_empty(), "{spec}: {found:?} {:?}", run.path);
    (
        run.record.status,
        run.record.moves,
        run.record.surface_searches,
    )
}

/// Blocked (2,0) (2,2) (4,2) (4,4) (5,1). Bug2 (left hand): east to (1,2), hit; south
/// (1,1), east (2,1) (3,1), north (3,2): on the line past the hit, it leaves (5 moves).
/// (4,2) is blocked: a hit at (3,2); south (3,1), east (4,1), south (4,0) ((5,1) is
/// blocked), east (5,0) (6,0), north (6,1) (6,2): 12. Alg1 stored (3,2) as its leave
/// point, so it follows that hit with the right hand: north (3,3), east (4,3) (5,3),
/// south (5,2), on the line past the hit: it leaves, east (6,2): 10, two hits.
#[test]
fn alg1_follows_a_hit_point_it_has_met_before_with_the_other_hand() {
    let scene = seven_by_five(&[[2, 0], [2, 2], [4, 2], [4, 4], [5, 1]]);
    assert_eq!(counted(&scene, "bug2"), (Status::Reached, 12, Some(2)));
    assert_eq!(counted(&scene, "alg1"), (Status::Reached, 10, Some(2)));
}

/// Blocked (1,2) (2,3) (4,2) (5,1). Both start as bug2 with the left hand: (1,2) is
/// blocked, a hit at the start; south (0,1), east (1,1) (2,1), north (2,2): leave (4
/// moves); east (3,2), and (4,2) is blocked: the second hit, not met before. Alg1 keeps
/// the left hand: south (3,1), east (4,1), south (4,0), east (5,0) (6,0), north (6,1)
/// (6,2): 12. Rev1 takes the right hand at its second hit: north (3,3), east (4,3) (5,3),
/// south (5,2), on the line past the hit: leave, east (6,2): 10.
#[test]
fn rev1_changes_hands_at_every_hit_point() {
    let scene = seven_by_five(&[[1, 2], [2, 3], [4, 2], [5, 1]]);
    assert_eq!(counted(&scene, "alg1"), (Status::Reached, 12, Some(2)));
    assert_eq!(counted(&scene, "rev1"), (Status::Reached, 10, Some(2)));
}

/// Alg1's scene for Alg2 and Rev2 (squared distances to the goal in brackets). East to
/// (1,2) [25]; east is blocked and the goal straight east: a hit. Left hand: south (1,1)
/// [26], east (2,1) [17], closer than ever with (3,1) free: leave; east (3,1) [10] (4,1)
/// [5], where east (5,1) and north (4,2) are blocked: the second hit (5 moves). Alg2 keeps
/// the left hand: south (4,0) [8], east (5,0) [5, as close as ever, and east is free]:
/// leave, east (6,0) [4], north (6,1) (6,2): 10. Rev2 takes the right hand: (5,1) and
/// (4,2) blocked, so west (3,1) [10], north (3,2) [9] (3,3) [10], east (4,3) [5, east
/// free]: leave, east (5,3) [2] (6,3), south (6,2): 12.
#[test]
fn rev2_changes_hands_at_every_hit_point_and_alg2_does_not() {
    let scene = seven_by_five(&[[2, 0], [2, 2], [4, 2], [4, 4], [5, 1]]);
    assert_eq!(counted(&scene, "alg2"), (Status::Reached, 10, Some(2)));
    assert_eq!(counted(&scene, "rev2"), (Status::Reached, 12, Some(2)));
}

/// Blocked (1,2) (2,0) (3,0) (4,1) (4,2). A hit at the start ((1,2) blocked). Left hand:
/// south (0,1) [37], east (1,1) [26 ≤ 36, east free]: leave; east (2,1) [17] (3,1) [10],
/// north (3,2) [9] ((4,1) blocked), and (4,2) is blocked: the second hit (5 moves). Left
/// hand: south (3,1), west (2,1) ((3,0) blocked), west (1,1): Alg2's stored leave point.
/// It walks back to the hit point, (2,1) (3,1) (3,2), and takes the right hand: north
/// (3,3) [10], east (4,3) [5 ≤ 9]: leave, (5,3) (6,3) (6,2): 16. DistBug remembers
/// nothing: from (1,1) on with the left hand, south (1,0), west (0,0), north (0,1) to
/// (0,4), east (1,4) to (4,4) [8 ≤ 9, east free]: leave, (5,4), south (5,3), east (6,3),
/// south (6,2): 22.
#[test]
fn alg2_walks_back_from_a_point_it_stored_and_distbug_goes_on() {
    let scene = seven_by_five(&[[1, 2], [2, 0], [3, 0], [4, 1], [4, 2]]);
    assert_eq!(counted(&scene, "alg2"), (Status::Reached, 16, Some(2)));
    assert_eq!(counted(&scene, "distbug"), (Status::Reached, 22, Some(2)));
}

/// Figure 2's wall for Pledge: east to (3,2), (4,2) is blocked: with the left hand it
/// turns right (count −1), south (3,1) (3,0), and east round the wall's foot to (4,0),
/// a left turn: the count is 0, so it leaves heading east, (5,0) to (8,0), where east no
/// longer brings it closer: north, (8,1) (8,2). 12 moves, the shortest path, where the
/// wall follower goes round the wall for ever.
#[test]
fn pledge_leaves_the_wall_when_its_turns_add_up_to_zero() {
    let scene = walls_scene([9, 6], &[(4, 1..=4)], 2);
    let run = run_one(&scene, "pledge", Limits::default());
    let r = &run.record;
    assert_eq!(
        (r.status, r.moves, r.shortest),
        (Status::Reached, 12, Some(12))
    );
    assert_eq!(r.surface_searches, Some(1));
    assert_no_problems(&scene, &run);
}

/// Com's cup for Pledge: east to (2,2), (3,2) blocked: left hand, a right turn (−1);
/// south is blocked, so west to (1,2) (−2) and (0,2); a left turn south to (0,1) (−1),
/// (0,0); a left turn east to (1,0): 0, it leaves, east to (4,0), where east no longer
/// brings it closer: north (4,1) (4,2). 12 moves where Com loops after 4.
#[test]
fn pledge_gets_out_of_the_cup_that_com_loops_in() {
    let scene = cup_scene();
    let pledge = run_one(&scene, "pledge", Limits::default());
    assert_eq!(
        (pledge.record.status, pledge.record.moves),
        (Status::Reached, 12),
        "{:?}",
        pledge.path
    );
    assert!(
        problems(&scene, &pledge).is_empty(),
        "{:?}",
        problems(&scene, &pledge)
    );
    let com = run_one(&scene, "com", Limits::default());
    assert_eq!(com.record.status, Status::Loop);
}

/// 2-D cases: every generator, both boundaries, densities up to mostly unreachable; then
/// 300 `indoor` scenes (rooms of side 2 to 6, doors 1 to 3 wide, one or two a wall, none
/// to half of them closed).
fn cases() -> Vec<SceneSpec> {
    let densities = [0.05, 0.15, 0.25, 0.35, 0.45];
    (0..2_400u64)
        .map(|seed| {
            let pick = tactbench_worker::rng::derive(seed, 37);
            let sides = vec![6 + (pick % 17) as u32, 6 + ((pick >> 8) % 17) as u32];
            let kind = (seed % 7) as usize;
            let generator = if seed < 2_100 {
                generator_for(kind, densities[(seed / 7) as usize % 5], &sides)
            } else {
                Generator::Indoor {
                    room_side: 2 + (seed % 5) as u32,
                    door_width: 1 + (seed % 3) as u32,
                    doors_per_wall: 1 + (seed / 3 % 2) as u32,
                    closed_doors: [0.0, 0.25, 0.5][(seed / 6 % 3) as usize],
                }
            };
            SceneSpec {
                dim: 2,
                generator,
                sides,
                boundary: if (seed / 35) % 2 == 0 {
                    Boundary::Open
                } else {
                    Boundary::Walled
                },
                placement: Placement::Corners,
                seed,
            }
        })
        .collect()
}

/// Every run of `specs` on every case that builds, under `limits`, with what `check`
/// finds wrong in each (prefixed by the scene and the spec); fails when under 2,000
/// scenes build or any run has a problem. The runs' records, for the test's counts.
fn checked_runs(
    specs: &[&str],
    limits: Limits,
    check: fn(&Scene, &RunOutput) -> Vec<String>,
) -> Vec<RunRecord> {
    let planners: Vec<_> = specs
        .iter()
        .map(|s| planner_from_spec(s).unwrap())
        .collect();
    let results: Vec<(Vec<String>, Vec<RunRecord>)> = cases()
        .par_iter()
        .filter_map(|spec| {
            let run = run_spec(spec, &planners, limits, true, &JobKey::default()).ok()?;
            let scene = tactbench_worker::generate::generate(spec).ok()?;
            let found = run
                .runs
                .iter()
                .flat_map(|r| {
                    check(&scene, r)
                        .into_iter()
                        .map(move |p| format!("{spec:?} {}: {p}", r.record.planner_spec))
                })
                .collect();
            Some((found, run.runs.into_iter().map(|r| r.record).collect()))
        })
        .collect();
    assert!(results.len() >= 2_000, "{} scenes built", results.len());
    let failures: Vec<&String> = results.iter().flat_map(|(f, _)| f).collect();
    assert!(
        failures.is_empty(),
        "{} problems, first: {:#?}",
        failures.len(),
        &failures[..failures.len().min(10)]
    );
    results
        .into_iter()
        .flat_map(|(_, records)| records)
        .collect()
}

#[test]
fn incomplete_planners_reach_only_reachable_goals_and_every_loop_ends() {
    let specs = [
        "wall-follower",
        "wall-follower:hand=right",
        "com",
        "com:hand=right",
        "pledge",
        "pledge:hand=right",
        "random-walk",
    ];
    let limits = Limits {
        max_moves: 20_000,
        ..Limits::default()
    };
    let records = checked_runs(&specs, limits, problems);
    // Both outcomes happen for the looping planners: the test sees loops and reaches.
    for spec in &specs[..6] {
        let count = |status| {
            records
                .iter()
                .filter(|r| r.planner_spec == *spec && r.status == status && r.shortest.is_some())
                .count()
        };
        let (reached, looped) = (count(Status::Reached), count(Status::Loop));
        eprintln!("{spec}: {reached} reached and {looped} loops on reachable scenes");
        assert!(
            reached > 100 && looped > 100,
            "{spec}: {reached} reached, {looped} loops"
        );
    }
}

/// The complete members of the family, both hands.
const COMPLETE: &[&str] = &[
    "alg1",
    "alg1:hand=right",
    "alg2",
    "alg2:hand=right",
    "rev1",
    "rev1:hand=right",
    "rev2",
    "rev2:hand=right",
    "distbug",
    "distbug:hand=right",
];

#[test]
fn complete_members_agree_with_bfs_on_every_scene() {
    let records = checked_runs(COMPLETE, Limits::default(), common::problems);
    // What each one's reached runs cost, against the shortest path (a finding, printed).
    let mut cost: BTreeMap<&str, (u64, u64, usize)> = BTreeMap::new();
    for r in records.iter().filter(|r| r.status == Status::Reached) {
        let entry = cost.entry(r.planner_spec.as_str()).or_default();
        entry.0 += r.moves;
        entry.1 += r.shortest.unwrap();
        entry.2 += 1;
    }
    for (spec, (moves, shortest, runs)) in cost {
        eprintln!(
            "{spec}: {runs} reached, {:.3} moves per shortest move",
            moves as f64 / shortest as f64
        );
    }
}

/// A regression kept from examples/bug-family.toml (job p14-t92, a 64 × 64 uniform scene
/// of density 0.3): with a strict "closer than ever", rev2's lap round one obstacle met
/// its two closest cubes at the same distance, the second the only one with a free step
/// closer, and it reported `no_path` for a reachable goal. Every complete member reaches
/// it.
#[test]
fn a_lap_whose_closest_cubes_tie_still_finds_its_leave_point() {
    let spec = SceneSpec {
        dim: 2,
        sides: vec![64, 64],
        boundary: Boundary::Open,
        placement: Placement::Corners,
        generator: Generator::Uniform { density: 0.3 },
        seed: 11_521_264_155_409_290_513,
    };
    let planners: Vec<_> = COMPLETE
        .iter()
        .map(|s| planner_from_spec(s).unwrap())
        .collect();
    let run = run_spec(
        &spec,
        &planners,
        Limits::default(),
        true,
        &JobKey::default(),
    )
    .unwrap();
    let scene = tactbench_worker::generate::generate(&spec).unwrap();
    for r in &run.runs {
        let found = common::problems(&scene, r);
        assert!(found.is_empty(), "{}: {found:?}", r.record.planner_spec);
    }
}

/// Bug1 and Bug2 against their own published bounds (`own_bound`: `d + 1.5·Σpᵢ` and
/// `d + ½·Σnᵢpᵢ`, in `worker/src/obstacles.rs`'s terms) on every case: no run over them.
/// Printed, not asserted: Makepath's own bound is 2S + d, which reached runs are known to
/// exceed (docs/findings.md), and `bug1:give_up=repeated` circles again where the
/// source's test gives up, so its `no_path` runs go over (see the next test).
#[test]
fn bug1_and_bug2_stay_within_their_own_bounds() {
    let specs = [
        "bug1",
        "bug2",
        "bug2:hand=right",
        "makepath",
        "bug1:give_up=repeated",
    ];
    let held_to_it = &specs[..3];
    let records = checked_runs(&specs, Limits::default(), common::problems);
    let mut over_own = Vec::new();
    for spec in specs {
        let of_spec: Vec<&RunRecord> = records.iter().filter(|r| r.planner_spec == spec).collect();
        let held = of_spec
            .iter()
            .filter(|r| r.within_own_bound.is_some())
            .count();
        assert_eq!(
            held,
            of_spec.len(),
            "{spec}: every 2-D run has an own bound"
        );
        for status in [Status::Reached, Status::NoPath] {
            let runs: Vec<&&RunRecord> = of_spec.iter().filter(|r| r.status == status).collect();
            let over: Vec<&&&RunRecord> = runs
                .iter()
                .filter(|r| r.within_own_bound == Some(false))
                .collect();
            let worst = runs
                .iter()
                .filter_map(|r| Some(r.moves as f64 / r.own_bound? as f64))
                .fold(0.0f64, f64::max);
            eprintln!(
                "{spec} {}: {} runs, {} over their own bound, the largest moves/own_bound {worst:.3}",
                status.as_str(),
                runs.len(),
                over.len()
            );
            if held_to_it.contains(&spec) {
                over_own.extend(over.iter().map(|r| {
                    format!(
                        "{spec} {:?} seed {}: {} moves, own bound {:?}",
                        r.scene.generator, r.scene.scene_seed, r.moves, r.own_bound
                    )
                }));
            }
        }
    }
    assert!(
        over_own.is_empty(),
        "{} runs over their own bound, first: {:#?}",
        over_own.len(),
        &over_own[..over_own.len().min(10)]
    );
}

/// The scene behind `give_up`: the goal walled in by a ring of 8 cubes (shell of radius
/// 5, seed 5, 22 × 15). d = 31 and the ring's outer round is 16 moves (its hole, the
/// goal's cube alone, 0), so Bug1's own bound is 31 + 1.5 · 16 = 55. With the source's
/// test the robot gives up at the closest cube after one lap; circling again from every
/// blocked closest cube (`repeated`) takes 127 moves.
#[test]
fn bug1_gives_up_after_one_lap_as_its_source_says() {
    let spec = SceneSpec {
        dim: 2,
        sides: vec![22, 15],
        boundary: Boundary::Open,
        placement: Placement::Corners,
        generator: Generator::Shell { radius: 5 },
        seed: 5,
    };
    let scene = tactbench_worker::generate::generate(&spec).unwrap();
    let stats = tactbench_worker::stats::scene_stats(&scene);
    assert_eq!(
        (
            stats.manhattan,
            stats.obstacles,
            stats.perimeters,
            stats.reachable
        ),
        (31, Some(1), Some(16), false)
    );
    let ends = |planner: &str| {
        let run = run_one(&scene, planner, Limits::default());
        let problems = common::problems(&scene, &run);
        assert!(problems.is_empty(), "{planner}: {problems:?}");
        let r = run.record;
        (r.status, r.moves, r.own_bound, r.within_own_bound)
    };
    let (status, moves, own, within) = ends("bug1");
    assert_eq!(
        (status, own, within),
        (Status::NoPath, Some(55), Some(true))
    );
    assert!(moves <= 55, "{moves}");
    assert_eq!(
        ends("bug1:give_up=repeated"),
        (Status::NoPath, 127, Some(55), Some(false))
    );
}

/// The BFS distance between two frame cubes over free face neighbours, written here
/// apart from the library's searches.
fn distance_between(scene: &Scene, from: usize, to: usize) -> Option<u64> {
    let frame = scene.frame();
    let mut seen = vec![false; frame.len()];
    let mut queue = std::collections::VecDeque::from([(from, 0u64)]);
    seen[from] = true;
    while let Some((at, d)) = queue.pop_front() {
        if at == to {
            return Some(d);
        }
        for axis in 0..frame.dim() {
            for forward in [false, true] {
                if let Some(next) = frame.step(at, axis, forward) {
                    if !seen[next] && !scene.is_blocked(next) {
                        seen[next] = true;
                        queue.push_back((next, d + 1));
                    }
                }
            }
        }
    }
    None
}

/// `final_distance` against a BFS of the test's own from the last cube of each run's
/// path: 0 on reached runs, the distance on loops and limits, null on unreachable goals.
#[test]
fn final_distance_is_how_far_from_the_goal_a_run_ended() {
    let specs = ["com", "wall-follower", "bug2", "random-walk"];
    let planners: Vec<_> = specs
        .iter()
        .map(|s| planner_from_spec(s).unwrap())
        .collect();
    let limits = Limits {
        max_moves: 2_000,
        ..Limits::default()
    };
    let (mut checked, mut away) = (0, 0);
    for spec in cases().iter().step_by(8) {
        let Ok(run) = run_spec(spec, &planners, limits, true, &JobKey::default()) else {
            continue;
        };
        let scene = tactbench_worker::generate::generate(spec).unwrap();
        for output in &run.runs {
            let last = output.path.as_ref().unwrap().last().unwrap();
            let end = scene.frame().index(last).unwrap();
            let want = distance_between(&scene, end, scene.goal());
            assert_eq!(
                output.record.final_distance, want,
                "{spec:?} {}",
                output.record.planner_spec
            );
            checked += 1;
            away += usize::from(want.is_some_and(|d| d > 0));
        }
    }
    eprintln!("{checked} runs checked, {away} ended away from a reachable goal");
    assert!(
        checked > 1_000 && away > 100,
        "{checked} runs, {away} away from the goal"
    );
}
