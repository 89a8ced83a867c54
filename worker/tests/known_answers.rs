//! Hand-built scenes with answers worked out by hand: Bug2 move counts on a figure-2-like
//! wall and on two walls one cube apart, traps (paper, figure 1) and shells in every
//! dimension 2..6.

use crate::common;

use common::{all_planners, problems, run_all, walls_scene};
use tactbench_schemas::{Boundary, Generator, Placement, SceneSpec, Status};
use tactbench_worker::planners::planner_from_spec;
use tactbench_worker::robot::Limits;
use tactbench_worker::run::{run_scene, scene_columns, JobKey, SceneRun};
use tactbench_worker::scene::Scene;

fn run_specs(scene: &Scene, specs: &[&str]) -> SceneRun {
    let planners: Vec<_> = specs
        .iter()
        .map(|s| planner_from_spec(s).unwrap())
        .collect();
    let spec = SceneSpec {
        dim: 2,
        sides: scene.frame().sides().to_vec(),
        boundary: scene.boundary(),
        placement: Placement::Corners,
        generator: Generator::Empty,
        seed: 0,
    };
    let columns = scene_columns(&spec, scene, &JobKey::default());
    let run = run_scene(
        scene,
        columns,
        0,
        &planners,
        Limits::default(),
        true,
        &JobKey::default(),
    );
    for r in &run.runs {
        assert!(
            problems(scene, r).is_empty(),
            "{}: {:?}",
            r.record.planner_spec,
            problems(scene, r)
        );
    }
    run
}

/// Figure 2 of the seed on a grid: the line y = 2 from (0,2) to (8,2) hits a wall
/// x = 4, y = 1..=4. By hand: 3 line moves to the hit point (3,2); the left hand goes
/// south round the short end: (3,1) (3,0) (4,0) (5,0) (5,1) (5,2) = 6 moves, leaving at
/// line index 5; then 3 line moves to the goal: 12. The right hand goes north round the
/// long end: (3,3) (3,4) (3,5) (4,5) (5,5) (5,4) (5,3) (5,2) = 8 moves: 14 in all.
#[test]
fn bug2_move_counts_match_the_hand_count_on_a_single_wall() {
    let scene = walls_scene([9, 6], &[(4, 1..=4)], 2);
    let run = run_specs(&scene, &["bfs", "bug2", "bug2:hand=right"]);
    let [bfs, left, right] = &run.runs[..] else {
        panic!()
    };
    assert_eq!(bfs.record.moves, 12);
    assert_eq!(left.record.status, Status::Reached);
    assert_eq!(left.record.moves, 12);
    assert_eq!(
        (
            left.record.line_moves,
            left.record.search_moves,
            left.record.backtrack_moves
        ),
        (Some(6), Some(6), Some(0))
    );
    assert_eq!(left.record.surface_searches, Some(1));
    assert_eq!(right.record.moves, 14);
    let path = right.path.as_ref().unwrap();
    assert_eq!(path[5], vec![3, 4]);
    assert_eq!(path[7], vec![4, 5]);
}

/// Two walls one cube apart, both crossing the line: x = 3 and x = 5, y = 1..=5, in an
/// 11×7 box, line y = 3. Leaving the first wall at (4,3) the next line cube (5,3) is
/// blocked. A "leave only where the next line cube is free" rule would circle the first
/// wall and report no_path; tactbench's Bug2 makes (4,3) a new hit point. By hand (left
/// hand): 2 line moves to (2,3); round the first wall (2,2) (2,1) (2,0) (3,0) (4,0) (4,1)
/// (4,2) (4,3) = 8; round the second (4,2) (4,1) (4,0) back down the corridor (3 moves into
/// entered cubes), then (5,0) (6,0) (6,1) (6,2) (6,3) = 8; 4 line moves to (10,3): 22.
#[test]
fn bug2_leaves_onto_a_blocked_line_cube_as_a_new_hit_point() {
    let scene = walls_scene([11, 7], &[(3, 1..=5), (5, 1..=5)], 3);
    let run = run_specs(&scene, &["bfs", "bug2"]);
    let [bfs, left] = &run.runs[..] else { panic!() };
    assert_eq!(bfs.record.moves, 16);
    assert_eq!(left.record.status, Status::Reached);
    assert_eq!(left.record.moves, 22);
    assert_eq!(
        (
            left.record.line_moves,
            left.record.search_moves,
            left.record.backtrack_moves
        ),
        (Some(6), Some(13), Some(3))
    );
    assert_eq!(left.record.surface_searches, Some(2));
}

/// A wall across a room leaves the goal unreachable: Bug2 completes one lap and says so.
#[test]
fn bug2_reports_no_path_after_a_full_lap() {
    let mut scene = Scene::empty(&[7, 5], Boundary::Walled, &[1, 2], &[5, 2]).unwrap();
    for y in 0..5 {
        let cube = scene.frame().index_of_box_point(&[3, y]);
        scene.set_blocked(cube, true);
    }
    let run = run_specs(&scene, &["bfs", "bug2", "bug2:hand=right", "makepath"]);
    assert!(run.runs.iter().all(|r| r.record.status == Status::NoPath));
}

fn generated(dim: u32, side: u32, generator: Generator) -> SceneSpec {
    SceneSpec {
        dim,
        sides: vec![side; dim as usize],
        boundary: Boundary::Walled,
        placement: Placement::Corners,
        generator,
        seed: 7,
    }
}

/// The trap of figure 1 in every dimension: the goal sits in a cup open away from the
/// start, so every planner reaches it and makepath must search a surface first.
#[test]
fn traps_are_reachable_and_force_a_surface_search_in_every_dimension() {
    for dim in 2..=6 {
        let side = if dim <= 4 { 9 } else { 6 };
        let run = run_all(&generated(dim, side, Generator::Trap { radius: 2 }));
        assert!(run.scene.reachable, "dim {dim}");
        assert!(run.scene.blocked_cubes > 0, "dim {dim}");
        for r in &run.runs {
            let rec = &r.record;
            if rec.status == Status::NotApplicable {
                continue;
            }
            assert_eq!(
                rec.status,
                Status::Reached,
                "dim {dim} {}",
                rec.planner_spec
            );
            if rec.planner == "makepath" {
                assert!(
                    rec.surface_searches >= Some(1),
                    "dim {dim} {}",
                    rec.planner_spec
                );
                assert!(
                    rec.moves > rec.manhattan,
                    "dim {dim}: the trap forces a detour"
                );
            }
        }
    }
}

/// A shell seals the goal in every dimension: every planner proves it unreachable.
#[test]
fn shells_are_unreachable_for_every_planner_in_every_dimension() {
    for dim in 2..=6 {
        for boundary in [Boundary::Open, Boundary::Walled] {
            let side = if dim <= 4 { 9 } else { 6 };
            let mut spec = generated(dim, side, Generator::Shell { radius: 2 });
            spec.boundary = boundary;
            let run = run_all(&spec);
            assert!(!run.scene.reachable, "dim {dim} {boundary:?}");
            for r in &run.runs {
                if r.record.status != Status::NotApplicable {
                    assert_eq!(
                        r.record.status,
                        Status::NoPath,
                        "dim {dim} {}",
                        r.record.planner_spec
                    );
                    assert_eq!(r.record.correct, Some(true));
                }
            }
        }
    }
}

/// A planner that panics ends in `error` with its message, and the next one still runs.
#[test]
fn a_panicking_planner_is_reported_and_the_next_one_runs() {
    use tactbench_worker::planners::{Description, Dims, Finish, Knowledge, Planner, RunContext};
    use tactbench_worker::robot::Halt;
    struct Faulty;
    const FAULTY: Description = Description {
        name: "faulty",
        summary: "panics",
        params: &[],
        knowledge: Knowledge::Tactile,
        dims: Dims::Any,
        splits_moves: true,
        may_loop: false,
        bound: None,
    };
    impl Planner for Faulty {
        fn describe(&self) -> &'static Description {
            &FAULTY
        }
        fn spec(&self) -> String {
            "faulty".into()
        }
        fn plan(&self, _: &mut RunContext<'_, '_>) -> Result<Finish, Halt> {
            panic!("deliberate failure")
        }
    }
    let scene = walls_scene([9, 6], &[(4, 1..=4)], 2);
    let spec = SceneSpec {
        dim: 2,
        sides: vec![9, 6],
        boundary: Boundary::Open,
        placement: Placement::Corners,
        generator: Generator::Empty,
        seed: 0,
    };
    let mut planners = vec![Box::new(Faulty) as Box<dyn Planner>];
    planners.extend(all_planners());
    let columns = scene_columns(&spec, &scene, &JobKey::default());
    let run = run_scene(
        &scene,
        columns,
        0,
        &planners,
        Limits::default(),
        false,
        &JobKey::default(),
    );
    assert_eq!(run.runs[0].record.status, Status::Error);
    assert!(run.runs[0]
        .record
        .error
        .as_deref()
        .unwrap()
        .contains("deliberate failure"));
    assert_eq!(run.runs[0].record.correct, Some(false));
    assert!(run.runs[1..]
        .iter()
        .all(|r| r.record.status == Status::Reached));
}

/// Tight limits end runs in `step_limit` and `time_limit`, not in a wrong answer.
#[test]
fn limits_end_runs_with_their_own_status() {
    let scene = walls_scene([9, 6], &[(4, 1..=4)], 2);
    let spec = generated(2, 9, Generator::Empty);
    let columns = scene_columns(&spec, &scene, &JobKey::default());
    let planners = all_planners();
    let tight = Limits {
        max_moves: 5,
        max_seconds: 60.0,
        ..Limits::default()
    };
    let run = run_scene(
        &scene,
        columns.clone(),
        0,
        &planners,
        tight,
        false,
        &JobKey::default(),
    );
    assert!(run
        .runs
        .iter()
        .all(|r| r.record.status == Status::StepLimit && r.record.correct.is_none()));
    assert!(run.runs.iter().all(|r| r.record.moves == 5));
    let no_time = Limits {
        max_moves: 1_000,
        max_seconds: 0.0,
        ..Limits::default()
    };
    let big = Scene::empty(&[300, 300], Boundary::Open, &[0, 0], &[299, 299]).unwrap();
    let run = run_scene(
        &big,
        columns,
        0,
        &planners[..1],
        no_time,
        false,
        &JobKey::default(),
    );
    assert_eq!(run.runs[0].record.status, Status::TimeLimit);
}

/// Frames of millions of cubes at n = 6 and 7, run after one another on one thread so
/// the per-run state comes from pooled buffers (`cubeset`): makepath still passes every
/// oracle check, path cube by cube.
#[test]
fn pooled_run_state_on_large_frames_passes_the_oracle() {
    use tactbench_worker::run::run_spec;
    let planners: Vec<_> = ["bfs", "makepath"]
        .iter()
        .map(|s| planner_from_spec(s).unwrap())
        .collect();
    for (dim, side) in [(6u32, 11u32), (7, 8)] {
        for seed in [3, 4, 3] {
            let spec = SceneSpec {
                seed,
                ..generated(dim, side, Generator::Uniform { density: 0.2 })
            };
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
                let found = problems(&scene, r);
                assert!(
                    found.is_empty(),
                    "dim {dim} {}: {found:?}",
                    r.record.planner_spec
                );
            }
        }
    }
}
