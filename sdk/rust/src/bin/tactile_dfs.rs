//! Tactile depth-first search, compiled: the same algorithm as the built-in
//! `dfs:ties=first` and the Python example `sdk/python/examples/tactile_dfs.py`. From
//! each cube move to the unvisited free face neighbour nearest the goal (ties: the first
//! in axis order), else step back the way it came; no path once back at the start with
//! nothing left.
//!
//! Usage: `tactile-dfs [NAME]`: NAME is the name it is registered under (default
//! `tdfs-rs`), e.g. `--planner-cmd "tdfs-rs=target/debug/tactile-dfs"`.

use std::collections::HashSet;
use tactbench_planner::{serve, Description, Ended, Outcome, Robot};

fn squared_distance(a: &[i64], b: &[i64]) -> i64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// The unvisited free face move nearest the goal, the first in `order` on ties.
fn nearest_fresh(
    robot: &Robot<'_>,
    order: &[(usize, i8)],
    visited: &HashSet<Vec<i64>>,
) -> Option<(usize, i8)> {
    let mut best: Option<((usize, i8), i64)> = None;
    for &face in order {
        if !robot.is_free(face) {
            continue;
        }
        let cube = robot.neighbour(face);
        if visited.contains(&cube) {
            continue;
        }
        let far = squared_distance(&cube, robot.goal());
        match best {
            Some((_, best_far)) if best_far <= far => {}
            _ => best = Some((face, far)),
        }
    }
    best.map(|(face, _)| face)
}

fn plan(robot: &mut Robot<'_>) -> Result<Outcome, Ended> {
    let mut order: Vec<(usize, i8)> = robot.face_moves().collect();
    if robot.param("order") == Some("reverse") {
        order.reverse();
    }
    let mut visited = HashSet::from([robot.position().to_vec()]);
    let mut back: Vec<(usize, i8)> = Vec::new();
    while robot.position() != robot.goal() {
        if let Some((axis, step)) = nearest_fresh(robot, &order, &visited) {
            back.push((axis, -step));
            robot.step(axis, step, Some("search"))?;
            visited.insert(robot.position().to_vec());
        } else if let Some((axis, step)) = back.pop() {
            robot.step(axis, step, Some("backtrack"))?;
        } else {
            return Ok(Outcome::NoPath);
        }
    }
    Ok(Outcome::Reached)
}

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "tdfs-rs".into());
    let description = Description::new(
        &name,
        "Tactile depth-first search (Rust, the SDK's compiled example)",
    )
    .param(
        "order",
        &["forward", "reverse"],
        "the order face moves are tried in",
    )
    .splitting_moves();
    if let Err(error) = serve(&description, plan) {
        eprintln!("tactile-dfs: {error}");
        std::process::exit(2);
    }
}
