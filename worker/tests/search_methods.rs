//! Property test: the queue BFS and the bit-parallel wavefront BFS agree with the
//! reference BFS (the original queue with parent pointers) on 2,000+ generated scenes over
//! n = 2..8, both boundaries and every generator: the same reached set, level sizes,
//! shortest length, expanded count and canonical path; and the boundary-cube counts by
//! dilation equal the cube-by-cube reference.

use crate::common;

use common::generator_for;
use rayon::prelude::*;
use std::convert::Infallible;
use tactbench_schemas::{Boundary, Placement, SceneSpec};
use tactbench_worker::generate::generate;
use tactbench_worker::scene::Scene;
use tactbench_worker::search::{reach_with, reference, trace_back, Method, Reach, Until};
use tactbench_worker::stats;

/// Distance of every cube from the start in the reference BFS tree (`u32::MAX`: not
/// reached).
fn reference_distances(scene: &Scene) -> Vec<u32> {
    let tree = reference::breadth_first::<Infallible>(scene, false, || Ok(())).unwrap();
    let mut dist = vec![u32::MAX; scene.frame().len()];
    dist[scene.start()] = 0;
    for cube in 0..dist.len() {
        if !tree.reached(cube) || dist[cube] != u32::MAX {
            continue;
        }
        let mut chain = vec![cube];
        let mut at = cube;
        while dist[at] == u32::MAX {
            at = tree.parent[at] as usize;
            chain.push(at);
        }
        let mut d = dist[at];
        for &c in chain.iter().rev().skip(1) {
            d += 1;
            dist[c] = d;
        }
    }
    dist
}

fn sides_for(dim: u32, pick: u64, i: usize) -> Vec<u32> {
    // Rows of 64 and 128 cubes make strides that are whole words.
    match (dim, i % 50) {
        (2, 0) => return vec![62, 3 + (pick % 5) as u32],
        (2, 1) => return vec![126, 2],
        (3, 0) => return vec![62, 2, 3],
        _ => {}
    }
    let (low, high) = match dim {
        2 => (3, 40),
        3 => (2, 12),
        4 => (2, 7),
        5 => (2, 5),
        6 => (2, 4),
        7 => (2, 3),
        _ => (2, 3),
    };
    let span = high - low + 1;
    (0..dim)
        .map(|axis| low + ((pick >> (4 * axis)) % span as u64) as u32)
        .collect()
}

/// The generator kind of case `i`. Traps and shells do not fit the small 7- and 8-D boxes,
/// so `build` makes their boxes side 5 (78k and 390k cubes, most of this test's time: at
/// n = 8 each takes 3–8 CPU seconds, and ten of them took 57 of the test's 100): there only
/// every third (n = 7) or the first (n = 8: one trap, one shell; the next pair, case 214
/// and 215, drew the same boundary, placement and density and took 16 CPU seconds) of
/// them is kept, the others use the four generators that fit as drawn.
fn kind_for(dim: u32, i: usize) -> usize {
    let kind = i % 7;
    let keep_every = match dim {
        7 => 3,
        8 => usize::MAX, // only i / 7 == 0
        _ => 1,
    };
    let enlarged = kind == 4 || kind == 5;
    if enlarged && !(i / 7).is_multiple_of(keep_every) {
        i % 4
    } else {
        kind
    }
}

fn cases() -> Vec<SceneSpec> {
    let densities = [0.05, 0.2, 0.35, 0.5, 0.65];
    let mut out = Vec::new();
    let mut seed = 10_000u64;
    for dim in 2..=8u32 {
        for i in 0..300usize {
            seed += 1;
            let pick = tactbench_worker::rng::derive(seed, 91);
            let sides = sides_for(dim, pick, i);
            let kind = kind_for(dim, i);
            out.push(SceneSpec {
                dim,
                generator: generator_for(kind, densities[(i / 7) % densities.len()], &sides),
                sides,
                boundary: if (i / 35) % 2 == 0 {
                    Boundary::Open
                } else {
                    Boundary::Walled
                },
                placement: if (i / 70) % 2 == 0 || kind >= 4 {
                    Placement::Corners
                } else {
                    Placement::Random { min_distance: 1 }
                },
                seed,
            });
        }
    }
    out
}

fn search(scene: &Scene, method: Method, until: Until) -> Reach {
    reach_with::<Infallible>(scene, method, until, true, || Ok(())).unwrap()
}

/// The scene of a case; a trap or shell that does not fit its box (small high-dimensional
/// boxes) is made larger along its first axes until it does.
fn build(spec: &SceneSpec) -> Scene {
    let mut spec = spec.clone();
    for axis in 0..spec.sides.len() {
        match generate(&spec) {
            Ok(scene) => return scene,
            Err(_) => spec.sides[axis] = spec.sides[axis].max(5),
        }
    }
    generate(&spec).unwrap_or_else(|e| panic!("{spec:?}: {e}"))
}

/// Everything that differs between the methods and the reference on one scene.
fn disagreements(spec: &SceneSpec) -> Vec<String> {
    let scene = build(spec);
    let frame = scene.frame();
    let dist = reference_distances(&scene);
    let depth = dist
        .iter()
        .filter(|&&d| d != u32::MAX)
        .max()
        .copied()
        .unwrap() as usize;
    let mut sizes = vec![0u64; depth + 1];
    for &d in dist.iter().filter(|&&d| d != u32::MAX) {
        sizes[d as usize] += 1;
    }
    let shortest = (dist[scene.goal()] != u32::MAX).then(|| u64::from(dist[scene.goal()]));
    let expanded: u64 = match shortest {
        Some(length) => sizes[..length as usize].iter().sum(),
        None => sizes.iter().sum(),
    };
    let path = shortest.map(|length| {
        trace_back(frame, scene.goal(), length as usize, |k, cube| {
            dist[cube] == k as u32
        })
    });
    let mut out = Vec::new();
    for method in [Method::Queue, Method::Wavefront] {
        let full = search(&scene, method, Until::Exhausted);
        if full.level_sizes != sizes {
            out.push(format!(
                "{method:?}: level sizes {:?} != {sizes:?}",
                full.level_sizes
            ));
        }
        let wrong = (0..frame.len())
            .filter(|&c| full.reached.get(c) != (dist[c] != u32::MAX))
            .count();
        if wrong > 0 {
            out.push(format!("{method:?}: {wrong} cubes reached differently"));
        }
        let to_goal = search(&scene, method, Until::Goal);
        if (full.shortest, to_goal.shortest) != (shortest, shortest) {
            out.push(format!(
                "{method:?}: shortest {:?} / {:?} != {shortest:?}",
                full.shortest, to_goal.shortest
            ));
        }
        if to_goal.expanded() != expanded || full.expanded() != expanded {
            out.push(format!(
                "{method:?}: expanded {} != {expanded}",
                to_goal.expanded()
            ));
        }
        if to_goal.path_to_goal(frame) != path {
            out.push(format!("{method:?}: path differs from the reference trace"));
        }
    }
    let (new, old) = (
        stats::boundary_cubes(&scene),
        stats::reference::boundary_cubes(&scene),
    );
    if new.edge_or_face != old.edge_or_face || new.face != old.face {
        out.push("boundary cubes differ".into());
    }
    if stats::scene_stats(&scene) != stats::reference::scene_stats(&scene) {
        out.push("scene statistics differ".into());
    }
    out
}

#[test]
fn queue_wavefront_and_reference_bfs_and_surface_counts_agree() {
    let cases = cases();
    assert!(cases.len() >= 2_000);
    let failures: Vec<String> = cases
        .par_iter()
        .flat_map_iter(|spec| {
            disagreements(spec)
                .into_iter()
                .map(move |p| format!("{spec:?}: {p}"))
        })
        .collect();
    assert!(
        failures.is_empty(),
        "{} disagreements, first: {:#?}",
        failures.len(),
        &failures[..failures.len().min(10)]
    );
}
