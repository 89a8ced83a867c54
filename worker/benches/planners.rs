//! Benchmarks: bfs, makepath and bug2 on fixed scenes for n = 2..6 (about 20,000 cubes
//! each), and our BFS against the `pathfinding` crate's `bfs` on the same 2-D 1024×1024
//! and 3-D 128³ scenes. Run with `cargo bench -p tactbench-worker`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::convert::Infallible;
use std::hint::black_box;
use std::time::Duration;
use tactbench_schemas::{Boundary, Generator, Placement, SceneSpec};
use tactbench_worker::generate::generate;
use tactbench_worker::planners::planner_from_spec;
use tactbench_worker::robot::Limits;
use tactbench_worker::run::run_planner;
use tactbench_worker::scene::Scene;
use tactbench_worker::search::breadth_first;
use tactbench_worker::stats::scene_stats;

fn scene(dim: u32, side: u32, density: f64) -> Scene {
    generate(&SceneSpec {
        dim,
        sides: vec![side; dim as usize],
        boundary: Boundary::Walled,
        placement: Placement::Corners,
        generator: Generator::Uniform { density },
        seed: 2026,
    })
    .expect("benchmark scene")
}

fn planners_by_dimension(c: &mut Criterion) {
    let mut group = c.benchmark_group("planners");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(3));
    for dim in 2..=6u32 {
        let side = (20_000f64).powf(1.0 / f64::from(dim)).round() as u32;
        let scene = scene(dim, side, 0.2);
        let stats = scene_stats(&scene);
        for spec in ["bfs", "makepath", "makepath:backtrack=tree", "bug2"] {
            if spec == "bug2" && dim != 2 {
                continue;
            }
            let planner = planner_from_spec(spec).unwrap();
            group.bench_with_input(BenchmarkId::new(spec, dim), &scene, |b, scene| {
                b.iter(|| run_planner(scene, &stats, planner.as_ref(), Limits::default(), false, 1))
            });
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
    let tree = breadth_first::<Infallible>(scene, true, || Ok(())).ok()?;
    tree.path_to(scene.goal()).map(|path| path.len() - 1)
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

criterion_group!(benches, planners_by_dimension, bfs_against_pathfinding);
criterion_main!(benches);
