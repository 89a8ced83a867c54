//! Real MovingAI maps (a Dragon Age arena, a 512×512 maze, a crop of the Warframe A1 voxel
//! level; see `data/maps/README.md`): BFS lengths checked against an independent BFS (the
//! `pathfinding` crate over a grid parsed here from the file text), and every planner
//! checked against BFS, cube by cube.

use crate::common;

use common::problems;
use pathfinding::directed::bfs::bfs;
use std::collections::HashSet;
use tactbench_schemas::{Boundary, Generator, Placement, SceneSpec, Status};
use tactbench_worker::generate::generate;
use tactbench_worker::run::SceneRun;

fn map_path(name: &str) -> String {
    format!("{}/tests/data/maps/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn map_spec(name: &str, start: &[u32], goal: &[u32]) -> SceneSpec {
    SceneSpec {
        dim: start.len() as u32,
        sides: Vec::new(),
        boundary: Boundary::Walled,
        placement: Placement::Fixed {
            start: start.to_vec(),
            goal: goal.to_vec(),
        },
        generator: Generator::Map {
            path: map_path(name),
            sha256: None,
            scenario: None,
            content: Some(
                tactbench_worker::maps::read_file(&map_path(name))
                    .unwrap()
                    .into(),
            ),
        },
        seed: 1,
    }
}

/// Free cells of a `.map`, parsed independently of tactbench: (width, height, free set).
fn free_cells_2d(name: &str) -> (i64, i64, HashSet<(i64, i64)>) {
    let text = std::fs::read_to_string(map_path(name)).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let height: i64 = lines[1].split(' ').nth(1).unwrap().parse().unwrap();
    let width: i64 = lines[2].split(' ').nth(1).unwrap().parse().unwrap();
    let mut free = HashSet::new();
    for (y, row) in lines[4..4 + height as usize].iter().enumerate() {
        for (x, c) in row.chars().enumerate() {
            if ".GSW".contains(c) {
                free.insert((x as i64, y as i64));
            }
        }
    }
    (width, height, free)
}

fn independent_bfs_2d(
    free: &HashSet<(i64, i64)>,
    start: (i64, i64),
    goal: (i64, i64),
) -> Option<u64> {
    let path = bfs(
        &start,
        |&(x, y)| {
            [(x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)]
                .into_iter()
                .filter(|p| free.contains(p))
                .collect::<Vec<_>>()
        },
        |&p| p == goal,
    )?;
    Some(path.len() as u64 - 1)
}

/// Pairs from the map's `.scen` file (columns sx sy gx gy), every `step`-th line.
fn scenario_pairs(scen: &str, count: usize, step: usize) -> Vec<([u32; 2], [u32; 2])> {
    let text = std::fs::read_to_string(map_path(scen)).unwrap();
    text.lines()
        .skip(1)
        .step_by(step)
        .take(count)
        .map(|line| {
            let f: Vec<u32> = line
                .split('\t')
                .skip(4)
                .take(4)
                .map(|v| v.parse().unwrap())
                .collect();
            ([f[0], f[1]], [f[2], f[3]])
        })
        .collect()
}

fn check_all_runs(spec: &SceneSpec, run: &SceneRun) {
    let scene = generate(spec).unwrap();
    for r in &run.runs {
        let found = problems(&scene, r);
        assert!(
            found.is_empty(),
            "{spec:?} {}: {found:?}",
            r.record.planner_spec
        );
    }
}

/// On each pair: BFS length equals the independent BFS (and, if asked, the goal is
/// reachable), and every planner agrees with BFS cube by cube.
fn check_2d_pairs(
    map: &str,
    free: &HashSet<(i64, i64)>,
    pairs: &[([u32; 2], [u32; 2])],
    must_reach: bool,
) {
    for (start, goal) in pairs {
        let spec = map_spec(map, start, goal);
        let run = common::run_all(&spec);
        let expected = independent_bfs_2d(
            free,
            (start[0].into(), start[1].into()),
            (goal[0].into(), goal[1].into()),
        );
        assert_eq!(run.scene.shortest, expected, "{map} {start:?} -> {goal:?}");
        assert!(
            !must_reach || expected.is_some(),
            "{map} {start:?} -> {goal:?} is unreachable"
        );
        check_all_runs(&spec, &run);
    }
}

/// Start/goal pairs of the arena: a few fixed ones plus every 13th line of its scenarios.
#[test]
fn arena_bfs_lengths_match_an_independent_bfs_and_every_planner_agrees() {
    let (width, height, free) = free_cells_2d("arena.map");
    assert_eq!((width, height), (49, 49));
    let mut pairs = vec![
        ([1, 11], [1, 12]),
        ([1, 3], [45, 45]),
        ([3, 3], [46, 24]),
        ([24, 2], [24, 46]),
    ];
    pairs.extend(scenario_pairs("arena.map.scen", 12, 13));
    check_2d_pairs("arena.map", &free, &pairs, false);
}

#[test]
fn maze512_bfs_lengths_match_an_independent_bfs_and_every_planner_agrees() {
    let (_, _, free) = free_cells_2d("maze512-32-9.map");
    let cells: Vec<(i64, i64)> = {
        let mut v: Vec<_> = free.iter().copied().collect();
        v.sort_unstable();
        v
    };
    // Pairs spread over the free cells in a fixed way (independent of any .scen file).
    let pairs: Vec<([u32; 2], [u32; 2])> = (0..4)
        .map(|i| {
            let a = cells[(i * 7919) % cells.len()];
            let b = cells[(i * 104_729 + cells.len() / 2) % cells.len()];
            ([a.0 as u32, a.1 as u32], [b.0 as u32, b.1 as u32])
        })
        .collect();
    check_2d_pairs("maze512-32-9.map", &free, &pairs, true);
}

#[test]
fn warframe_crop_bfs_lengths_match_an_independent_bfs_and_every_planner_agrees() {
    let name = "A1-crop-640-224-64.3dmap";
    let text = std::fs::read_to_string(map_path(name)).unwrap();
    let mut lines = text.lines();
    let dims: Vec<i64> = lines
        .next()
        .unwrap()
        .split(' ')
        .skip(1)
        .map(|v| v.parse().unwrap())
        .collect();
    let blocked: HashSet<(i64, i64, i64)> = lines
        .map(|l| {
            let v: Vec<i64> = l.split(' ').map(|x| x.parse().unwrap()).collect();
            (v[0], v[1], v[2])
        })
        .collect();
    let inside = |&(x, y, z): &(i64, i64, i64)| {
        x >= 0
            && y >= 0
            && z >= 0
            && x < dims[0]
            && y < dims[1]
            && z < dims[2]
            && !blocked.contains(&(x, y, z))
    };
    // Scenario pairs of A1.3dscen whose ends both fall inside the crop (shifted).
    let pairs = [
        ([112, 36, 26], [108, 28, 60]),
        ([80, 49, 88], [67, 71, 81]),
        ([101, 57, 48], [114, 47, 47]),
    ];
    for (start, goal) in pairs {
        let spec = map_spec(name, &start, &goal);
        let run = common::run_all(&spec);
        let s = (
            i64::from(start[0]),
            i64::from(start[1]),
            i64::from(start[2]),
        );
        let g = (i64::from(goal[0]), i64::from(goal[1]), i64::from(goal[2]));
        let expected = bfs(
            &s,
            |&(x, y, z)| {
                [
                    (x + 1, y, z),
                    (x - 1, y, z),
                    (x, y + 1, z),
                    (x, y - 1, z),
                    (x, y, z + 1),
                    (x, y, z - 1),
                ]
                .into_iter()
                .filter(inside)
                .collect::<Vec<_>>()
            },
            |&p| p == g,
        )
        .map(|p| p.len() as u64 - 1);
        assert_eq!(run.scene.shortest, expected, "{start:?} -> {goal:?}");
        assert!(expected.is_some());
        check_all_runs(&spec, &run);
        assert!(run
            .runs
            .iter()
            .filter(|r| r.record.planner == "makepath")
            .all(|r| r.record.status == Status::Reached));
    }
}

#[test]
fn a_blocked_start_on_a_map_is_refused_with_its_field() {
    let (_, _, free) = free_cells_2d("arena.map");
    assert!(!free.contains(&(0, 0)));
    let err = generate(&map_spec("arena.map", &[0, 0], &[1, 11])).unwrap_err();
    assert_eq!(err.field, "start");
    assert!(err.reason.contains("blocked"), "{err}");
}
