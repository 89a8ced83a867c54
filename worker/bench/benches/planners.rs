//! Benchmarks, run with `cargo bench -p tactbench-worker-bench` (a group alone: add its name,
//! e.g. `-- stats_and_bfs`):
//! - `planners`: bfs, makepath (two variants), bug1, bug2, dfs and dstar-lite on fixed
//!   ~20,000-cube scenes for n = 2..8 (each where its description says it applies);
//! - `makepath_2m`: makepath on the 2M-cell scenes of `examples/dimensions-2m.toml`
//!   (uniform 0.2), n = 2..8; the moves of each run are printed, for ns/move;
//! - `stats_and_bfs`: scene statistics plus the bfs planner at n = 8, side 6, against the
//!   reference implementation (`search::reference`, `stats::reference`) in the same run;
//! - `bfs_per_frame_cube`: the start's whole component on two frames of 16.8 M cubes
//!   (n = 2, side 4094 and n = 8, side 6);
//! - `bfs_methods`: the queue and the wavefront search on the same scenes, the data
//!   behind `search::Method::for_frame`;
//! - `bfs_vs_pathfinding`: our BFS against the `pathfinding` crate's on 2-D 1024² and
//!   3-D 128³;
//! - `bug_family_per_move`: wall-follower, com, random-walk, alg1, alg2, rev1, rev2,
//!   distbug and pledge against bug2, ns per move on the same 2-D scenes, the ratios
//!   printed.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::convert::Infallible;
use std::hint::black_box;
use std::time::Duration;
use tactbench_schemas::record::SceneStats;
use tactbench_schemas::{Boundary, Generator, Placement, SceneSpec};
use tactbench_worker::generate::generate;
use tactbench_worker::planners::{planner_from_spec, Planner};
use tactbench_worker::robot::{Limits, Phase, Robot};
use tactbench_worker::run::{run_planner, RunOutput};
use tactbench_worker::scene::Scene;
use tactbench_worker::search::{self, reach, reach_with, reference, Method, Until};
use tactbench_worker::stats::{self, scene_stats, scene_stats_and_surface, Surface};

fn scene_with(dim: u32, side: u32, density: f64, boundary: Boundary, seed: u64) -> Scene {
    generate(&SceneSpec {
        dim,
        sides: vec![side; dim as usize],
        boundary,
        placement: Placement::Corners,
        generator: Generator::Uniform { density },
        seed,
    })
    .expect("benchmark scene")
}

fn scene(dim: u32, side: u32, density: f64) -> Scene {
    scene_with(dim, side, density, Boundary::Walled, 2026)
}

fn side_for(cells: f64, dim: u32) -> u32 {
    cells.powf(1.0 / f64::from(dim)).round() as u32
}

/// The planners of the `planners` group (each where its description says it applies).
const PLANNER_SPECS: [&str; 7] = [
    "bfs",
    "makepath",
    "makepath:backtrack=tree",
    "bug1",
    "bug2",
    "dfs",
    "dstar-lite",
];

/// One run of `planner` on `scene`, whose statistics and boundary cubes are `facts`.
fn run_once(
    scene: &Scene,
    (stats, surface): &(SceneStats, Surface),
    planner: &dyn Planner,
    seed: u64,
) -> RunOutput {
    run_planner(
        scene,
        (stats, &surface.edge_or_face),
        planner,
        Limits::default(),
        false,
        seed,
    )
}

fn planners_by_dimension(c: &mut Criterion) {
    let mut group = c.benchmark_group("planners");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(2));
    for dim in 2..=8u32 {
        let scene = scene(dim, side_for(20_000.0, dim), 0.2);
        let facts = scene_stats_and_surface(&scene);
        for spec in PLANNER_SPECS {
            let planner = planner_from_spec(spec).unwrap();
            if planner.applicable(dim as usize).is_err() {
                continue;
            }
            group.bench_with_input(BenchmarkId::new(spec, dim), &scene, |b, scene| {
                b.iter(|| run_once(scene, &facts, planner.as_ref(), 1))
            });
        }
    }
    group.finish();
}

fn makepath_on_2m_cells(c: &mut Criterion) {
    let mut group = c.benchmark_group("makepath_2m");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(2));
    let planner = planner_from_spec("makepath").unwrap();
    for dim in 2..=8u32 {
        let scene = scene_with(dim, side_for(2e6, dim), 0.2, Boundary::Open, 3);
        let facts = scene_stats_and_surface(&scene);
        let run = run_once(&scene, &facts, planner.as_ref(), 3);
        eprintln!("makepath_2m/{dim}: {} moves", run.record.moves);
        group.bench_with_input(BenchmarkId::from_parameter(dim), &scene, |b, scene| {
            b.iter(|| run_once(scene, &facts, planner.as_ref(), 3))
        });
    }
    group.finish();
}

/// The bfs planner as it was: the reference BFS with parents, then the walk.
fn reference_bfs_planner(scene: &Scene) -> u64 {
    let tree = reference::breadth_first::<Infallible>(scene, true, || Ok(())).unwrap();
    let mut robot = Robot::new(scene, Limits::default(), false);
    if let Some(path) = tree.path_to(scene.goal()) {
        for &cube in &path[1..] {
            robot.step_to(cube, Phase::Line).unwrap();
        }
    }
    robot.odometer().moves
}

fn stats_and_bfs(c: &mut Criterion) {
    let mut group = c.benchmark_group("stats_and_bfs");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    let scene = scene_with(8, 6, 0.2, Boundary::Open, 3);
    let bfs = planner_from_spec("bfs").unwrap();
    assert_eq!(scene_stats(&scene), stats::reference::scene_stats(&scene));
    group.bench_function("tactbench/n8_side6", |b| {
        b.iter(|| {
            let facts = scene_stats_and_surface(&scene);
            black_box(run_once(&scene, &facts, bfs.as_ref(), 3))
        })
    });
    group.bench_function("reference/n8_side6", |b| {
        b.iter(|| {
            black_box(stats::reference::scene_stats(&scene));
            black_box(reference_bfs_planner(&scene))
        })
    });
    group.finish();
}

fn bfs_per_frame_cube(c: &mut Criterion) {
    let mut group = c.benchmark_group("bfs_per_frame_cube");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    for (dim, side) in [(2u32, 4094u32), (8, 6)] {
        let scene = scene_with(dim, side, 0.2, Boundary::Open, 3);
        eprintln!(
            "bfs_per_frame_cube/n{dim}: {} frame cubes",
            scene.frame().len()
        );
        group.bench_function(
            BenchmarkId::new("component", format!("n{dim}_side{side}")),
            |b| b.iter(|| black_box(search::start_component(&scene).level_sizes.len())),
        );
    }
    group.finish();
}

fn bfs_methods(c: &mut Criterion) {
    let mut group = c.benchmark_group("bfs_methods");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(2));
    for (dim, side) in [
        (2u32, 1024u32),
        (3, 128),
        (3, 30),
        (3, 14),
        (4, 30),
        (5, 12),
        (8, 6),
    ] {
        for boundary in [Boundary::Open, Boundary::Walled] {
            let scene = scene_with(dim, side, 0.2, boundary, 3);
            for method in [Method::Queue, Method::Wavefront] {
                let id = format!("{method:?}/n{dim}_side{side}_{}", boundary.as_str());
                group.bench_function(id, |b| {
                    b.iter(|| {
                        reach_with::<Infallible>(&scene, method, Until::Exhausted, false, || Ok(()))
                            .unwrap()
                            .level_sizes
                            .len()
                    })
                });
            }
        }
    }
    group.finish();
}

/// The same search through `pathfinding::directed::bfs::bfs`, over the same occupancy.
fn pathfinding_bfs(scene: &Scene) -> Option<usize> {
    let goal = scene.goal();
    pathfinding::directed::bfs::bfs(
        &scene.start(),
        |&cube| {
            scene
                .face_neighbours(cube)
                .filter(|&n| !scene.is_blocked(n))
                .collect::<Vec<_>>()
        },
        |&cube| cube == goal,
    )
    .map(|path| path.len() - 1)
}

fn our_bfs(scene: &Scene) -> Option<usize> {
    let found = reach::<Infallible>(scene, Until::Goal, true, || Ok(())).ok()?;
    found.path_to_goal(scene.frame()).map(|path| path.len() - 1)
}

fn bfs_against_pathfinding(c: &mut Criterion) {
    let mut group = c.benchmark_group("bfs_vs_pathfinding");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    for (name, dim, side) in [("2d_1024", 2, 1024), ("3d_128", 3, 128)] {
        let scene = scene(dim, side, 0.2);
        assert_eq!(
            our_bfs(&scene),
            pathfinding_bfs(&scene),
            "both find the same length"
        );
        group.bench_function(BenchmarkId::new("tactbench", name), |b| {
            b.iter(|| black_box(our_bfs(&scene)))
        });
        group.bench_function(BenchmarkId::new("pathfinding", name), |b| {
            b.iter(|| black_box(pathfinding_bfs(&scene)))
        });
    }
    group.finish();
}

/// The Bug family's new planners against `bug2`, per move: on the same 2-D scenes
/// (uniform 0.1–0.3 and traps, ~20,000 cubes, open and walled, goal reachable), each planner's total
/// wall time over its total moves, in rounds that interleave the planners; prints each
/// one's ns per move and its ratio to bug2's (the issue asks for at most 2).
fn bug_family_per_move(c: &mut Criterion) {
    let side = side_for(20_000.0, 2);
    let mut scenes = Vec::new();
    for seed in 0..24u64 {
        let generator = match seed % 4 {
            0 => Generator::Trap { radius: side / 3 },
            n => Generator::Uniform {
                density: 0.1 * n as f64,
            },
        };
        let boundary = if seed % 2 == 0 {
            Boundary::Open
        } else {
            Boundary::Walled
        };
        let spec = SceneSpec {
            dim: 2,
            sides: vec![side; 2],
            boundary,
            placement: Placement::Corners,
            generator,
            seed,
        };
        let scene = generate(&spec).expect("benchmark scene");
        let facts = scene_stats_and_surface(&scene);
        // Reachable goals only: the random walk would spend the move limit on the others.
        if facts.0.reachable {
            scenes.push((scene, facts));
        }
    }
    let specs = [
        "bug2",
        "wall-follower",
        "com",
        "random-walk",
        "alg1",
        "alg2",
        "rev1",
        "rev2",
        "distbug",
        "pledge",
    ];
    let planners: Vec<_> = specs
        .iter()
        .map(|s| planner_from_spec(s).unwrap())
        .collect();
    // (ns, moves) per planner, over 5 interleaved rounds.
    let mut totals = vec![(0u128, 0u64); specs.len()];
    for _ in 0..5 {
        for (i, planner) in planners.iter().enumerate() {
            for (scene, facts) in &scenes {
                let started = std::time::Instant::now();
                let run = black_box(run_once(scene, facts, planner.as_ref(), 1));
                totals[i].0 += started.elapsed().as_nanos();
                totals[i].1 += run.record.moves;
            }
        }
    }
    let per_move = |(ns, moves): (u128, u64)| ns as f64 / moves.max(1) as f64;
    let bug2 = per_move(totals[0]);
    for (spec, total) in specs.iter().zip(&totals) {
        eprintln!(
            "bug_family_per_move/{spec}: {:.1} ns a move over {} moves, {:.2}x bug2's",
            per_move(*total),
            total.1,
            per_move(*total) / bug2
        );
    }
    // A criterion entry as well, so the group shows in criterion's report.
    let mut group = c.benchmark_group("bug_family_per_move");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(2));
    for (spec, planner) in specs.iter().zip(&planners) {
        group.bench_function(*spec, |b| {
            b.iter(|| {
                for (scene, facts) in &scenes {
                    black_box(run_once(scene, facts, planner.as_ref(), 1));
                }
            })
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    bug_family_per_move,
    planners_by_dimension,
    makepath_on_2m_cells,
    stats_and_bfs,
    bfs_per_frame_cube,
    bfs_methods,
    bfs_against_pathfinding
);
criterion_main!(benches);
