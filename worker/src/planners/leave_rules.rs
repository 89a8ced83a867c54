//! The engine of the Bug family members that differ from `bug2` only in how they head for
//! the goal, when they leave an obstacle, what they remember and which hand they follow
//! with: `alg1`, `alg2`, `rev1`, `rev2` and `distbug` (each planner's file says its rule
//! and source; this one only runs the rules).
//!
//! In 2-D with face moves: head for the goal (along the line `l` from the start, or by
//! face steps that each bring the robot closer to the goal) until it cannot: where it
//! stands is the hit point. Turn so the blocked cube is on the hand and follow
//! with `bug2`'s hand rule; after every following move, leave when the planner's rule
//! says so. A planner that remembers keeps every hit and leave point: meeting one again
//! while following (other than the episode's own hit point) sends the robot back to the
//! hit point along the cubes it came by and round the other way with the other hand, once
//! per episode; a hit point met before is followed with the other hand from the start. A following state (cube, heading, hand) that comes back within one episode
//! means a whole lap in that direction found no cube to leave at: the goal is
//! unreachable (`no_path`), as in `bug2`.

use super::bug2::{heading_between, is_blocked, wall_step, Hand, Heading};
use super::registry::canonical;
use super::wall_follower::{sides, towards_goal};
use super::{Description, Dims, Finish, Knowledge, Param, Planner, RunContext};
use crate::line::line_cubes;
use crate::robot::{Halt, Phase, Robot};
use std::collections::HashSet;
use tactbench_schemas::PlannerSpec;

/// When a following robot leaves the obstacle, checked after every following move; the
/// rule also fixes how the robot heads for the goal between obstacles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Leave {
    /// At a cube of `l` beyond the hit point (closer along `l` than any cube of `l`
    /// visited before: the robot only ever walks `l` forwards). Between obstacles it
    /// walks `l`, the line from the start (Bug2's M-line).
    OnStartLineBeyondHit,
    /// At a cube at least as close to the goal (Euclidean) as every cube visited before,
    /// from which a face step closer to the goal is free (`closer_step`). Between
    /// obstacles it takes such steps until none is free. (Ties count: the cube the
    /// robot leaves at is never farther than its hit point, and the step it leaves by
    /// is closer than both, so every hit point is closer than the one before.)
    AsCloseAsEver,
}

/// What the robot remembers across obstacles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Memory {
    /// Nothing but the current episode.
    None,
    /// Every hit and leave point.
    HitAndLeavePoints,
}

/// The hand for each hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Hands {
    /// The same hand at every hit point.
    Fixed(Hand),
    /// The given hand at the first hit point, the other at the second, and so on.
    Alternating(Hand),
}

/// One planner's choices.
#[derive(Clone, Copy, Debug)]
pub(super) struct Rules {
    pub leave: Leave,
    pub memory: Memory,
    pub hands: Hands,
}

/// The `hand` parameter of `alg1` and `alg2`.
pub(super) const HAND_TURNING_ROUND: Param = Param {
    key: "hand",
    values: Hand::NAMES,
    meaning: "the hand kept on the obstacle while following it (the other after turning round)",
};

/// The `hand` parameter of `rev1` and `rev2`.
pub(super) const HAND_ALTERNATING: Param = Param {
    key: "hand",
    values: Hand::NAMES,
    meaning: "the hand at the first hit point; the other at the second, and so on",
};

/// The description of a member: what all of them share (tactile, 2-D only because
/// following needs a plane's turn order, moves split, complete, no bound readable here)
/// and its own name, summary and `hand` parameter.
pub(super) const fn member(
    name: &'static str,
    summary: &'static str,
    params: &'static [Param],
) -> Description {
    Description {
        name,
        summary,
        params,
        knowledge: Knowledge::Tactile,
        dims: Dims::Only(2, "following needs a plane's turn order, as bug2's"),
        splits_moves: true,
        may_loop: false,
        bound: None,
    }
}

/// A planner of this engine: its description, the hand its spec chose, and its rules
/// for that hand (each planner's file gives the description and the rules).
pub struct RulePlanner {
    description: &'static Description,
    hand: Hand,
    rules: fn(Hand) -> Rules,
}

impl RulePlanner {
    pub(super) fn from_spec(
        description: &'static Description,
        spec: &PlannerSpec,
        rules: fn(Hand) -> Rules,
    ) -> Self {
        RulePlanner {
            description,
            hand: Hand::of(description, spec, "hand"),
            rules,
        }
    }
}

impl Planner for RulePlanner {
    fn describe(&self) -> &'static Description {
        self.description
    }

    fn spec(&self) -> String {
        canonical(self.description, &[("hand", self.hand.name())])
    }

    fn plan(&self, run: &mut RunContext<'_, '_>) -> Result<Finish, Halt> {
        plan(run, (self.rules)(self.hand))
    }
}

/// Runs `rules` for a planner and fills the run's report: the obstacles hit
/// (`surface_searches`) and the cubes remembered at most (`memory_cubes`: the hit and
/// leave points, or none).
fn plan(run: &mut RunContext<'_, '_>, rules: Rules) -> Result<Finish, Halt> {
    let mut counts = Counts::default();
    let result = follow(run.robot, rules, &mut counts);
    run.report.surface_searches = Some(counts.hits);
    run.report.memory_cubes = counts.remembered;
    result
}

/// What a run of the rules counted.
#[derive(Default)]
struct Counts {
    hits: u64,
    remembered: u64,
}

fn other(hand: Hand) -> Hand {
    match hand {
        Hand::Left => Hand::Right,
        Hand::Right => Hand::Left,
    }
}

/// Squared Euclidean distance between two cubes' coordinates.
fn distance2(robot: &Robot<'_>, a: usize, b: usize) -> u64 {
    let frame = robot.frame();
    (0..frame.dim())
        .map(|axis| frame.coord(a, axis).abs_diff(frame.coord(b, axis)).pow(2))
        .sum()
}

/// Runs `rules` from the robot's start, counting into `counts`.
fn follow(robot: &mut Robot<'_>, rules: Rules, counts: &mut Counts) -> Result<Finish, Halt> {
    let frame = robot.frame();
    let goal = robot.goal();
    let on_line = rules.leave == Leave::OnStartLineBeyondHit;
    // The line `l` and its cubes' indices, for the rule that walks it.
    let (line, start_index) = if on_line {
        line_cubes(frame, robot.start(), goal)
    } else {
        (Vec::new(), Default::default())
    };
    let mut at = 0;
    let mut remembered: HashSet<usize> = HashSet::new();
    let mut closest = distance2(robot, robot.position(), goal);
    loop {
        // Heading for the goal until the next cube is blocked.
        let towards = loop {
            let here = robot.position();
            if here == goal {
                return Ok(Finish::Reached);
            }
            let next = if on_line {
                Some(line[at + 1]).filter(|&next| !is_blocked(robot, next))
            } else {
                closer_step(robot, here)
            };
            let Some(next) = next else {
                let ahead = if on_line {
                    heading_between(frame, here, line[at + 1])
                } else {
                    towards_goal(robot, here)
                };
                break ahead.ok_or_else(|| Halt::Bug("no way towards the goal".into()))?;
            };
            robot.step_to(next, Phase::Line)?;
            closest = closest.min(distance2(robot, next, goal));
            if on_line {
                at += 1;
            }
        };
        let hit = robot.position();
        counts.hits += 1;
        let mut hand = match rules.hands {
            Hands::Fixed(hand) => hand,
            Hands::Alternating(hand) if counts.hits % 2 == 1 => hand,
            Hands::Alternating(hand) => other(hand),
        };
        let memory = rules.memory == Memory::HitAndLeavePoints;
        let mut turned = memory && remembered.contains(&hit);
        if turned {
            hand = other(hand);
        }
        if memory {
            remembered.insert(hit);
        }
        let mut heading: Heading = sides(hand).1(towards);
        let hit_index = at;
        let mut seen: HashSet<(usize, Heading, Hand)> = HashSet::new();
        // The cubes since the hit point, to walk back along when turning round.
        let mut trail = vec![hit];
        let left_at = loop {
            let Some((next, dir)) = wall_step(robot, robot.position(), heading, sides(hand)) else {
                return Ok(Finish::NoPath); // walled in on all four sides
            };
            robot.step_to(next, Phase::Surface)?;
            heading = dir;
            if next == goal {
                return Ok(Finish::Reached);
            }
            let distance = distance2(robot, next, goal);
            let leave = match rules.leave {
                Leave::OnStartLineBeyondHit => {
                    start_index.get(&next).is_some_and(|&i| i > hit_index)
                }
                Leave::AsCloseAsEver => distance <= closest && closer_step(robot, next).is_some(),
            };
            closest = closest.min(distance);
            if leave {
                break next;
            }
            if memory && !turned && next != hit && remembered.contains(&next) {
                // Back to the hit point the way it came (no cube of the trail is one to
                // leave at), then round the other way with the other hand.
                for &cube in trail.iter().rev() {
                    robot.step_to(cube, Phase::Surface)?;
                }
                turned = true;
                hand = other(hand);
                heading = sides(hand).1(towards);
                continue;
            }
            if !turned {
                trail.push(next);
            }
            if !seen.insert((next, heading, hand)) {
                return Ok(Finish::NoPath);
            }
        };
        if memory {
            remembered.insert(left_at);
        }
        counts.remembered = remembered.len() as u64;
        if on_line {
            at = start_index[&left_at];
        }
    }
}

/// The first free face step from `cube` that brings the robot closer to the goal: along
/// the axis of the larger offset to the goal, else the other (the lower axis first on a
/// tie); `None` when every such step is blocked. 2-D, where these planners run.
fn closer_step(robot: &mut Robot<'_>, cube: usize) -> Option<usize> {
    let frame = robot.frame();
    let goal = robot.goal();
    let mut axes = [(0u64, 0usize, false); 2];
    for (axis, slot) in axes.iter_mut().enumerate().take(frame.dim()) {
        let (here, there) = (frame.coord(cube, axis), frame.coord(goal, axis));
        *slot = (here.abs_diff(there), axis, there > here);
    }
    // The larger offset first; on a tie the lower axis (a stable sort).
    axes.sort_by_key(|&(offset, _, _)| std::cmp::Reverse(offset));
    axes.into_iter()
        .filter(|&(offset, _, _)| offset > 0)
        .find_map(|(_, axis, forward)| {
            let next = frame.step(cube, axis, forward)?;
            (!is_blocked(robot, next)).then_some(next)
        })
}
