//! Determinism: pinned fingerprints for a few (generator, parameters, seed), and identical
//! scenes and run records (timing aside) with 1 and with 2 rayon threads.

use crate::common;

use common::all_planners;
use rayon::prelude::*;
use tactbench_schemas::{Boundary, Generator, Placement, RunRecord, SceneSpec};
use tactbench_worker::generate::generate;
use tactbench_worker::robot::Limits;
use tactbench_worker::run::{run_spec, JobKey};
use tactbench_worker::scene_file::fingerprint;

fn spec(dim: u32, side: u32, generator: Generator, placement: Placement, seed: u64) -> SceneSpec {
    SceneSpec {
        dim,
        sides: vec![side; dim as usize],
        boundary: Boundary::Open,
        placement,
        generator,
        seed,
    }
}

fn pinned() -> Vec<(SceneSpec, &'static str)> {
    let random = Placement::Random { min_distance: 4 };
    vec![
        (
            spec(
                2,
                16,
                Generator::Uniform { density: 0.3 },
                Placement::Corners,
                1,
            ),
            "e5712f9e7e9109dc",
        ),
        (
            spec(
                3,
                10,
                Generator::Boxes {
                    density: 0.2,
                    max_side: 3,
                },
                random.clone(),
                2,
            ),
            "778b65b28aea9966",
        ),
        (
            spec(
                4,
                6,
                Generator::Balls {
                    density: 0.25,
                    max_radius: 2,
                },
                Placement::Corners,
                3,
            ),
            "72c59c1aa14f7a1b",
        ),
        (
            spec(2, 15, Generator::Maze, Placement::Corners, 4),
            "d8c199de3113d6f8",
        ),
        (
            spec(3, 9, Generator::Trap { radius: 2 }, random, 5),
            "80e610d511b6cd5b",
        ),
    ]
}

/// A failure here means a generator changed the scenes it makes: that is a visible,
/// versioned change; update the pins in the same commit and say why in its message.
#[test]
fn fingerprints_are_pinned() {
    for (spec, expected) in pinned() {
        let scene = generate(&spec).unwrap();
        assert_eq!(fingerprint(&scene), expected, "{spec:?}");
        assert_eq!(
            fingerprint(&generate(&spec).unwrap()),
            expected,
            "same spec, same scene"
        );
    }
}

fn records_with_threads(threads: usize, specs: &[SceneSpec]) -> Vec<RunRecord> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let planners = all_planners();
    pool.install(|| {
        specs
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
                run.runs.into_iter().map(|r| RunRecord {
                    wall_ns: 0,
                    ..r.record
                })
            })
            .collect()
    })
}

#[test]
fn runs_are_identical_with_one_and_two_threads() {
    let specs: Vec<SceneSpec> = (0..60)
        .map(|seed| {
            let generator = match seed % 4 {
                0 => Generator::Uniform { density: 0.3 },
                1 => Generator::Boxes {
                    density: 0.3,
                    max_side: 3,
                },
                2 => Generator::Balls {
                    density: 0.3,
                    max_radius: 2,
                },
                _ => Generator::Maze,
            };
            spec(
                2 + (seed % 3) as u32,
                8,
                generator,
                Placement::Random { min_distance: 3 },
                seed,
            )
        })
        .collect();
    let one = records_with_threads(1, &specs);
    let two = records_with_threads(2, &specs);
    assert_eq!(one.len(), 60 * common::ALL_SPECS.len());
    assert_eq!(one, two);
    // the random choice really depends on the seed, so equality is not trivial
    assert!(one
        .iter()
        .any(|r| r.planner_spec == "makepath:choice=random" && r.surface_searches > Some(0)));
}
