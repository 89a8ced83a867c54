//! `bug1` (Lumelsky & Stepanov 1986) on a 2-D grid with face moves.
//!
//! Walk the digitised line from where the robot is to the goal until its next cube is
//! blocked (the hit point). Follow the obstacle with the left hand (the hand rule of
//! [`super::bug2`]) for one whole lap, until the first state of the lap (cube and heading
//! after the first move) recurs, remembering the lap's cube closest to the goal (Manhattan,
//! the first one in lap order on ties). Go back to that cube the shorter way round the lap
//! and leave: walk the line from there to the goal, or, when its first cube is blocked,
//! step to any free face neighbour closer to the goal. With neither, `give_up` decides:
//! - `circled` (default), the source's test ("the way to the target leads into the
//!   obstacle just circled: unreachable"), read on the grid as: the blocked face is one
//!   the hand touched from this cube during the lap. Then `no_path`. Otherwise the blocked
//!   line cube is a new hit: another boundary, circled the same way. Reading it as any
//!   blocked way is unsound on the grid (it gave up on 44 reachable scenes of
//!   `tests/bug_family.rs`); see docs/findings.md.
//! - `repeated`: every blocked way is a new hit, and only a hit (cube and heading) seen
//!   before ends the run (`no_path`). It may circle one boundary several times, so it is
//!   not held to d + 1.5·Σpᵢ.
//!
//! There are finitely many hits, so the run ends.
//!
//! Lap moves into new cubes count as search moves, the way back as backtrack moves.

use super::bug2::{
    heading_between, is_blocked, reverse, turn_left, turn_right, wall_step, Heading,
};
use super::registry::canonical;
use super::{Bound, BoundTerms, Description, Dims, Finish, Knowledge, Param, Planner, RunContext};
use crate::line::line_cubes;
use crate::robot::{Halt, Phase, Robot};
use std::collections::HashSet;
use tactbench_schemas::PlannerSpec;

choices! {
    /// When the robot concludes that the goal cannot be reached.
    pub enum GiveUp {
        /// Lumelsky & Stepanov's test: at the lap's closest cube the way to the goal is
        /// blocked by the boundary just circled (a cube the hand touched from there).
        Circled => "circled",
        /// Only when a hit (cube and heading) recurs: a blocked way at the closest cube is
        /// a new hit, circled again.
        Repeated => "repeated",
    }
}

pub const DESCRIPTION: Description = Description {
    name: "bug1",
    summary: "Lumelsky & Stepanov 1986: circle the whole obstacle, return to its point closest to the goal, leave",
    params: &[Param {
        key: "give_up",
        values: GiveUp::NAMES,
        meaning: "when the goal is taken to be unreachable: at the closest cube, when the way on is blocked by the boundary just circled (the source's test; the bound d + 1.5·Σpᵢ rests on it), or only when a hit recurs (every blocked way a new lap)",
    }],
    knowledge: Knowledge::Tactile,
    dims: Dims::Only(2, "it circles obstacles; no clockwise in higher dimensions"),
    splits_moves: true,
    may_loop: false,
    bound: Some(Bound {
        formula: "d + 1.5·Σpᵢ",
        source: "Lumelsky & Stepanov 1987 (Algorithmica 2), as McGuire et al. 2019 quote it",
        terms: BoundTerms::DPlusOneAndAHalfPerimeters,
    }),
};

pub struct Bug1 {
    give_up: GiveUp,
}

impl Bug1 {
    pub fn from_spec(spec: &PlannerSpec) -> Self {
        Bug1 {
            give_up: GiveUp::of(&DESCRIPTION, spec, "give_up"),
        }
    }
}

impl Planner for Bug1 {
    fn describe(&self) -> &'static Description {
        &DESCRIPTION
    }

    fn spec(&self) -> String {
        canonical(&DESCRIPTION, &[("give_up", self.give_up.name())])
    }

    fn plan(&self, run: &mut RunContext<'_, '_>) -> Result<Finish, Halt> {
        let mut hits = 0;
        let result = walk(run.robot, self.give_up, &mut hits);
        run.report.surface_searches = Some(hits);
        run.report.memory_cubes = 0;
        result
    }
}

fn distance_to_goal(robot: &Robot<'_>, cube: usize) -> i64 {
    let frame = robot.frame();
    let (here, goal) = (frame.coords(cube), frame.coords(robot.goal()));
    here.iter().zip(&goal).map(|(a, b)| (a - b).abs()).sum()
}

/// Line, lap, return, leave; until the goal, or a hit (cube and heading) seen before.
fn walk(robot: &mut Robot<'_>, give_up: GiveUp, hits: &mut u64) -> Result<Finish, Halt> {
    let mut seen: HashSet<(usize, Heading)> = HashSet::new();
    loop {
        let (line, _) = line_cubes(robot.frame(), robot.position(), robot.goal());
        let mut at = 0;
        while at + 1 < line.len() && !is_blocked(robot, line[at + 1]) {
            robot.step_to(line[at + 1], Phase::Line)?;
            at += 1;
        }
        if robot.position() == robot.goal() {
            return Ok(Finish::Reached);
        }
        let mut towards = heading_between(robot.frame(), line[at], line[at + 1])
            .ok_or_else(|| Halt::Bug("consecutive line cubes are not face neighbours".into()))?;
        loop {
            if !seen.insert((robot.position(), towards)) {
                return Ok(Finish::NoPath);
            }
            *hits += 1;
            let Some(lap) = circle(robot, towards)? else {
                return Ok(Finish::NoPath);
            };
            if robot.position() == robot.goal() {
                return Ok(Finish::Reached);
            }
            go_to_closest(robot, &lap.cubes, &lap.ways_on)?;
            match leave(robot)? {
                None => break,
                Some(blocked)
                    if give_up == GiveUp::Circled
                        && lap.touched.contains(&(robot.position(), blocked)) =>
                {
                    return Ok(Finish::NoPath)
                }
                Some(blocked) => towards = blocked,
            }
        }
    }
}

/// The cubes of a lap, whether each has a free face neighbour closer to the goal, and
/// the blocked cubes the hand touched (as the cube it stood on and the heading to them).
#[derive(Default)]
struct Lap {
    cubes: Vec<usize>,
    ways_on: Vec<bool>,
    touched: HashSet<(usize, Heading)>,
}

/// One lap round the obstacle ahead in `towards`, left hand on it. Returns the lap's
/// cubes from the first one after the hit (where the robot stands again at the end), or
/// `None` when walled in; stops early at the goal.
fn circle(robot: &mut Robot<'_>, towards: Heading) -> Result<Option<Lap>, Halt> {
    let mut heading = turn_right(towards);
    let mut lap = Lap::default();
    let mut first: Option<(usize, Heading)> = None;
    loop {
        let here = robot.position();
        let Some((next, dir)) = wall_step(robot, here, heading, (turn_left, turn_right)) else {
            return Ok(None);
        };
        // The hand rule tried the headings before `dir` and found them blocked.
        let tried = [
            turn_left(heading),
            heading,
            turn_right(heading),
            reverse(heading),
        ];
        for &blocked in tried.iter().take_while(|&&h| h != dir) {
            lap.touched.insert((here, blocked));
        }
        robot.step_to(next, Phase::Surface)?;
        heading = dir;
        if next == robot.goal() {
            return Ok(Some(lap));
        }
        match first {
            None => first = Some((next, heading)),
            Some(state) if state == (next, heading) => return Ok(Some(lap)),
            Some(_) => {}
        }
        lap.cubes.push(next);
        lap.ways_on.push(has_way_on(robot, next));
    }
}

/// Whether a free face neighbour of `cube` is closer to the goal (the robot senses it
/// while it stands on `cube`).
fn has_way_on(robot: &mut Robot<'_>, cube: usize) -> bool {
    let frame = robot.frame();
    let distance = distance_to_goal(robot, cube);
    let closer: Vec<usize> = (0..2)
        .flat_map(|axis| [false, true].map(|forward| frame.step(cube, axis, forward)))
        .flatten()
        .filter(|&next| distance_to_goal(robot, next) < distance)
        .collect();
    closer.into_iter().any(|next| !is_blocked(robot, next))
}

/// From the lap's first cube (where the robot is), the shorter way round to the lap's
/// cube closest to the goal; among equally close ones, one the robot can leave from
/// (`ways_on`, sensed during the lap) first.
fn go_to_closest(robot: &mut Robot<'_>, lap: &[usize], ways_on: &[bool]) -> Result<(), Halt> {
    let closest = (0..lap.len())
        .min_by_key(|&i| (distance_to_goal(robot, lap[i]), !ways_on[i], i))
        .expect("a lap has cubes");
    if closest <= lap.len() - closest {
        for &cube in &lap[1..=closest] {
            robot.step_to(cube, Phase::Surface)?;
        }
    } else {
        for &cube in lap[closest..].iter().rev() {
            robot.step_to(cube, Phase::Surface)?;
        }
    }
    Ok(())
}

/// Leaves the obstacle towards the goal: `None` when the line from here is free or a
/// free face neighbour is closer to the goal (the robot steps there); else the heading of
/// the blocked first line cube, a new hit (another obstacle, or this one again).
fn leave(robot: &mut Robot<'_>) -> Result<Option<Heading>, Halt> {
    let here = robot.position();
    let (line, _) = line_cubes(robot.frame(), here, robot.goal());
    if line.len() > 1 && !is_blocked(robot, line[1]) {
        return Ok(None);
    }
    let frame = robot.frame();
    let closer: Vec<usize> = (0..2)
        .flat_map(|axis| [false, true].map(|forward| frame.step(here, axis, forward)))
        .flatten()
        .filter(|&cube| distance_to_goal(robot, cube) < distance_to_goal(robot, here))
        .collect();
    for cube in closer {
        if !is_blocked(robot, cube) {
            robot.step_to(cube, Phase::Line)?;
            return Ok(None);
        }
    }
    heading_between(frame, here, line[1])
        .map(Some)
        .ok_or_else(|| Halt::Bug("consecutive line cubes are not face neighbours".into()))
}
