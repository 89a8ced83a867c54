//! Scene statistics (BFS oracle + S counts) per dimension on the scenes of
//! `examples/dimensions-2m.toml` (2M cells, uniform 0.2, open boundary, corners): the
//! level-synchronous implementation against the reference kept in `stats::reference`,
//! measured in the same run, and checked equal.
//!
//! `cargo run -p tactbench-worker --example stats_per_dim`

use std::time::Instant;
use tactbench_schemas::{Boundary, Generator, Placement, SceneSpec};
use tactbench_worker::generate::generate;
use tactbench_worker::stats::{self, scene_stats};

fn main() {
    println!(
        "{:>3} {:>6} {:>12} {:>14} {:>8}",
        "n", "side", "new ms", "reference ms", "ratio"
    );
    for dim in 2..=8u32 {
        let side = 2e6f64.powf(1.0 / f64::from(dim)).round() as u32;
        let scene = generate(&SceneSpec {
            dim,
            sides: vec![side; dim as usize],
            boundary: Boundary::Open,
            placement: Placement::Corners,
            generator: Generator::Uniform { density: 0.2 },
            seed: 3,
        })
        .expect("a valid scene");
        let started = Instant::now();
        let new = scene_stats(&scene);
        let new_ms = started.elapsed().as_secs_f64() * 1e3;
        let started = Instant::now();
        let old = stats::reference::scene_stats(&scene);
        let old_ms = started.elapsed().as_secs_f64() * 1e3;
        assert_eq!(new, old, "dim {dim}: the statistics differ");
        println!(
            "{dim:>3} {side:>6} {new_ms:>12.1} {old_ms:>14.1} {:>7.1}×",
            old_ms / new_ms
        );
    }
}
