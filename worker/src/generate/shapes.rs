//! The shapes generators draw: boxes, balls, mazes, traps and shells.

use crate::bitset::BitSet;
use crate::rng::{self, Rng};
use crate::scene::Scene;
use tactbench_schemas::{Boundary, SpecError};

/// Calls `visit` with the point and frame index of every box cube in the axis-aligned
/// region `low..=high` (clipped to the box).
fn for_each_in_region(
    scene: &Scene,
    low: &[i64],
    high: &[i64],
    mut visit: impl FnMut(&[i64], usize),
) {
    let sides = scene.frame().sides();
    let lo: Vec<i64> = low.iter().map(|&l| l.max(0)).collect();
    let hi: Vec<i64> = high
        .iter()
        .zip(sides)
        .map(|(&h, &s)| h.min(i64::from(s) - 1))
        .collect();
    if lo.iter().zip(&hi).any(|(l, h)| l > h) {
        return;
    }
    let mut point = lo.clone();
    loop {
        let index = scene.frame().index(&point).expect("clipped into the box");
        visit(&point, index);
        let mut axis = 0;
        loop {
            if axis == point.len() {
                return;
            }
            if point[axis] < hi[axis] {
                point[axis] += 1;
                break;
            }
            point[axis] = lo[axis];
            axis += 1;
        }
    }
}

/// Blocks the region `low..=high`; returns how many cubes were newly blocked.
pub fn block_box(scene: &mut Scene, low: &[i64], high: &[i64]) -> u64 {
    let mut cubes = Vec::new();
    for_each_in_region(scene, low, high, |_, index| cubes.push(index));
    block_new(scene, cubes)
}

/// Blocks the ball of the given radius (Euclidean); returns the newly blocked count.
pub fn block_ball(scene: &mut Scene, centre: &[i64], radius: i64) -> u64 {
    let low: Vec<i64> = centre.iter().map(|c| c - radius).collect();
    let high: Vec<i64> = centre.iter().map(|c| c + radius).collect();
    let mut cubes = Vec::new();
    for_each_in_region(scene, &low, &high, |point, index| {
        let d2: i64 = point
            .iter()
            .zip(centre)
            .map(|(p, c)| (p - c) * (p - c))
            .sum();
        if d2 <= radius * radius {
            cubes.push(index);
        }
    });
    block_new(scene, cubes)
}

fn block_new(scene: &mut Scene, cubes: Vec<usize>) -> u64 {
    let mut added = 0;
    for cube in cubes {
        if !scene.is_blocked(cube) {
            scene.set_blocked(cube, true);
            added += 1;
        }
    }
    added
}

/// A perfect maze: rooms at cubes whose coordinates are all odd, everything else blocked,
/// then a seeded depth-first search from the first room frees one wall cube between each
/// room and the room it was reached from. Start and goal are then joined to the nearest
/// room (freeing at most n cubes each) so the placement does not decide reachability.
pub fn carve_maze(scene: &mut Scene, rng: &mut Rng) {
    let frame = scene.frame().clone();
    let cubes: Vec<usize> = frame.box_indices().collect();
    for &cube in &cubes {
        scene.set_blocked(cube, true);
    }
    let dim = frame.dim();
    let is_room = |point: &[i64]| point.iter().all(|c| c % 2 == 1);
    let first: Vec<i64> = vec![1; dim];
    let Some(first_index) = in_box(&frame, &first) else {
        return;
    };
    let mut seen = BitSet::new(frame.len());
    seen.set(first_index, true);
    scene.set_blocked(first_index, false);
    let mut stack = vec![first];
    while let Some(room) = stack.last().cloned() {
        let mut options = Vec::new();
        for axis in 0..dim {
            for dir in [-2i64, 2] {
                let mut next = room.clone();
                next[axis] += dir;
                if let Some(index) = in_box(&frame, &next) {
                    if !seen.get(index) {
                        options.push((axis, dir, next, index));
                    }
                }
            }
        }
        if options.is_empty() {
            stack.pop();
            continue;
        }
        let (axis, dir, next, index) =
            options.swap_remove(rng::below(rng, options.len() as u64) as usize);
        let mut wall = room.clone();
        wall[axis] += dir / 2;
        let wall_index = frame.index(&wall).expect("between two rooms");
        scene.set_blocked(wall_index, false);
        scene.set_blocked(index, false);
        seen.set(index, true);
        stack.push(next);
    }
    for endpoint in [scene.start(), scene.goal()] {
        let mut point = frame.coords(endpoint);
        scene.set_blocked(endpoint, false);
        for axis in 0..dim {
            if is_room(&point) {
                break;
            }
            if point[axis] % 2 == 0 {
                let side = i64::from(frame.sides()[axis]);
                point[axis] += if point[axis] > 0 {
                    -1
                } else if side > 1 {
                    1
                } else {
                    0
                };
                let index = frame.index(&point).expect("inside the box");
                scene.set_blocked(index, false);
            }
        }
    }
}

fn in_box(frame: &crate::frame::Frame, point: &[i64]) -> Option<usize> {
    let inside = point
        .iter()
        .zip(frame.sides())
        .all(|(&c, &s)| c >= 0 && c < i64::from(s));
    inside.then(|| frame.index(point)).flatten()
}

/// The axis along which start and goal are farthest apart (lowest on ties), and the
/// direction from start to goal on it (+1 when they agree).
fn main_axis(start: &[u32], goal: &[u32]) -> (usize, i64) {
    let mut best = 0;
    for axis in 1..start.len() {
        if start[axis].abs_diff(goal[axis]) > start[best].abs_diff(goal[best]) {
            best = axis;
        }
    }
    let sign = if goal[best] < start[best] { -1 } else { 1 };
    (best, sign)
}

fn chebyshev(a: &[u32], b: &[u32]) -> u32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.abs_diff(*y))
        .max()
        .unwrap_or(0)
}

/// Largest `r` ≤ `wanted` for which every axis has room for `goal ± (r + 1)` inside the
/// box (axes listed in `axes`), or `None` when even `r = 0` does not fit.
fn fitting_radius(sides: &[u32], goal: &[u32], axes: &[usize], wanted: u32) -> Option<u32> {
    let room = axes
        .iter()
        .map(|&a| goal[a].min(sides[a] - 1 - goal[a]))
        .min()
        .unwrap_or(u32::MAX);
    (room >= 1).then(|| wanted.min(room - 1))
}

/// Shrinks `r` until `start_inside(r)` is false; fails for the generator `name` when even
/// `r = 0` leaves the start inside.
fn shrink_until_outside(
    mut r: u32,
    name: &str,
    start_inside: impl Fn(u32) -> bool,
) -> Result<u32, SpecError> {
    while start_inside(r) {
        if r == 0 {
            return Err(SpecError::new(
                "generator",
                name,
                "the start is too close to the goal to fit one around the goal",
            ));
        }
        r -= 1;
    }
    Ok(r)
}

/// The box cubes within Chebyshev distance `reach` of `goal` for which `keep(point)` holds.
fn cubes_near_goal(
    scene: &Scene,
    goal: &[i64],
    reach: i64,
    keep: impl Fn(&[i64]) -> bool,
) -> Vec<usize> {
    let low: Vec<i64> = goal.iter().map(|c| c - reach).collect();
    let high: Vec<i64> = goal.iter().map(|c| c + reach).collect();
    let mut cubes = Vec::new();
    for_each_in_region(scene, &low, &high, |point, index| {
        if keep(point) {
            cubes.push(index);
        }
    });
    cubes
}

/// The radius a trap around `goal` takes: `radius`, shrunk until it fits (open boxes)
/// and leaves the start outside; an error when no radius does. Needs no scene, so it
/// also tells whether a trap scene can be built at all.
pub fn trap_radius(
    sides: &[u32],
    boundary: Boundary,
    start: &[u32],
    goal: &[u32],
    radius: u32,
) -> Result<u32, SpecError> {
    let (axis, sign) = main_axis(start, goal);
    let mut r = radius;
    if boundary == Boundary::Open {
        let lateral: Vec<usize> = (0..sides.len()).filter(|&a| a != axis).collect();
        let side_room = fitting_radius(sides, goal, &lateral, r);
        let bottom_room = if sign > 0 {
            goal[axis]
        } else {
            sides[axis] - 1 - goal[axis]
        };
        r = match side_room {
            Some(fit) if bottom_room >= 1 => fit.min(bottom_room - 1),
            _ => {
                return Err(SpecError::new(
                    "generator",
                    "trap",
                    "the goal is too close to the box's faces for a trap",
                ))
            }
        };
    }
    let inside = |r: u32| {
        let t = (i64::from(start[axis]) - i64::from(goal[axis])) * sign;
        let lateral_ok = (0..sides.len())
            .filter(|&a| a != axis)
            .all(|a| start[a].abs_diff(goal[a]) <= r + 1);
        (-(i64::from(r) + 1)..=0).contains(&t) && lateral_ok
    };
    shrink_until_outside(r, "trap", inside)
}

/// The radius a shell around `goal` takes (see [`trap_radius`]).
pub fn shell_radius(
    sides: &[u32],
    boundary: Boundary,
    start: &[u32],
    goal: &[u32],
    radius: u32,
) -> Result<u32, SpecError> {
    let mut r = radius;
    if boundary == Boundary::Open {
        let axes: Vec<usize> = (0..sides.len()).collect();
        r = fitting_radius(sides, goal, &axes, r).ok_or_else(|| {
            SpecError::new(
                "generator",
                "shell",
                "the goal is too close to the box's faces to seal it in",
            )
        })?;
    }
    shrink_until_outside(r, "shell", |r| chebyshev(start, goal) <= r + 1)
}

/// The cubes of a trap (paper, figure 1): a hollow box of inner radius `r` around the
/// goal, closed towards the start and open on the far side of the main axis. In open mode
/// `r` shrinks until the walls fit inside the box; in both modes it shrinks until the start
/// lies outside the trap.
pub fn trap_cubes(
    scene: &Scene,
    start: &[u32],
    goal: &[u32],
    radius: u32,
) -> Result<Vec<usize>, SpecError> {
    let sides = scene.frame().sides().to_vec();
    let (axis, sign) = main_axis(start, goal);
    let r = trap_radius(&sides, scene.boundary(), start, goal, radius)?;
    let g: Vec<i64> = goal.iter().map(|&c| i64::from(c)).collect();
    let opening = g[axis] + sign;
    let top = if opening >= 0 && opening < i64::from(sides[axis]) {
        0
    } else {
        -1
    };
    let reach = i64::from(r) + 1;
    Ok(cubes_near_goal(scene, &g, reach, |point| {
        let t = (point[axis] - g[axis]) * sign;
        let lateral = (0..point.len())
            .filter(|&a| a != axis)
            .map(|a| (point[a] - g[a]).abs())
            .max()
            .unwrap_or(0);
        let bottom = t == -reach;
        let wall = (-reach..=top).contains(&t) && lateral == reach;
        bottom || wall
    }))
}

/// The cubes of a shell: every cube at Chebyshev distance `r + 1` from the goal, which
/// seals it in (face moves cannot pass a layer closed at its corners). `r` shrinks until
/// the shell fits in the box (open mode; in a room the walls close a clipped shell) and
/// the start lies outside it.
pub fn shell_cubes(
    scene: &Scene,
    start: &[u32],
    goal: &[u32],
    radius: u32,
) -> Result<Vec<usize>, SpecError> {
    let sides = scene.frame().sides().to_vec();
    let r = shell_radius(&sides, scene.boundary(), start, goal, radius)?;
    let g: Vec<i64> = goal.iter().map(|&c| i64::from(c)).collect();
    let reach = i64::from(r) + 1;
    Ok(cubes_near_goal(scene, &g, reach, |point| {
        let distance = point.iter().zip(&g).map(|(p, c)| (p - c).abs()).max();
        distance == Some(reach)
    }))
}
