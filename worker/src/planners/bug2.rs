//! `bug2` (Lumelsky & Stepanov 1986) on a 2-D grid with face moves.
//!
//! Walk along `l` until its next cube is blocked (the hit point, index `h`). Turn so the
//! blocked cube is on the chosen hand and follow the obstacle: at each cube take the first
//! free direction among hand side, ahead, other side, back. Leave at the first cube of `l`
//! with index > `h`: if the next cube of `l` is free, walk on; if it is blocked, that cube
//! is a new hit point (with a larger index, so the run always progresses). If the robot
//! returns to the first state of the lap (cube and heading after the first move) without
//! leaving, the goal is unreachable.
//!
//! Why leave even when the next line cube is blocked: when another obstacle sits one cube
//! beyond the last cube of `l` inside the followed one, the only line cube past `h` on the
//! followed contour has a blocked successor; staying on the contour would loop and report
//! `no_path` for a reachable goal.
//!
//! Why the first state must recur: states after a move satisfy "the cube behind is free",
//! and on such states the hand rule is injective, so the lap is a pure cycle.
//!
//! Cubes beyond the frame (the box grown by one) are never entered; no path needs them.

use super::registry::canonical;
use super::{Bound, BoundTerms, Description, Dims, Finish, Knowledge, Param, Planner, RunContext};
use crate::frame::Frame;
use crate::line::line_cubes;
use crate::robot::{Halt, Phase, Robot};
use std::collections::HashMap;
use tactbench_schemas::PlannerSpec;

choices! {
    /// The hand kept on the obstacle while following it.
    pub enum Hand {
        Left => "left",
        Right => "right",
    }
}

pub const DESCRIPTION: Description = Description {
    name: "bug2",
    summary: "Lumelsky & Stepanov 1986: line walking plus wall following",
    params: &[Param {
        key: "hand",
        values: Hand::NAMES,
        meaning: "the hand kept on the obstacle while following it",
    }],
    knowledge: Knowledge::Tactile,
    dims: Dims::Only(2, "no clockwise in higher dimensions, paper section 4"),
    splits_moves: true,
    may_loop: false,
    bound: Some(Bound {
        formula: "d + ½·Σnᵢpᵢ (nᵢ: crossings of the line with obstacle i)",
        source: "Lumelsky & Stepanov 1987 (Algorithmica 2), as McGuire et al. 2019 quote it",
        terms: BoundTerms::DPlusHalfLinePerimeters,
    }),
};

pub struct Bug2 {
    hand: Hand,
}

impl Bug2 {
    pub fn from_spec(spec: &PlannerSpec) -> Self {
        Bug2 {
            hand: Hand::of(&DESCRIPTION, spec, "hand"),
        }
    }
}

/// Headings counter-clockwise from +x: 0 = +x, 1 = +y, 2 = −x, 3 = −y.
pub(super) type Heading = usize;

/// A turn of the heading (to the left, to the right).
pub(super) type Turn = fn(Heading) -> Heading;

pub(super) fn turn_left(h: Heading) -> Heading {
    (h + 1) % 4
}

pub(super) fn turn_right(h: Heading) -> Heading {
    (h + 3) % 4
}

pub(super) fn reverse(h: Heading) -> Heading {
    (h + 2) % 4
}

/// The face neighbour in a heading, or `None` beyond the frame.
pub(super) fn neighbour(frame: &Frame, cube: usize, h: Heading) -> Option<usize> {
    let axis = h % 2;
    frame.step(cube, axis, h < 2)
}

/// The heading that leads from `from` to its face neighbour `to`.
pub(super) fn heading_between(frame: &Frame, from: usize, to: usize) -> Option<Heading> {
    (0..4).find(|&h| neighbour(frame, from, h) == Some(to))
}

impl Planner for Bug2 {
    fn describe(&self) -> &'static Description {
        &DESCRIPTION
    }

    fn spec(&self) -> String {
        canonical(&DESCRIPTION, &[("hand", self.hand.name())])
    }

    fn plan(&self, run: &mut RunContext<'_, '_>) -> Result<Finish, Halt> {
        let mut hits = 0;
        let result = self.follow_line_and_walls(run.robot, &mut hits);
        run.report.surface_searches = Some(hits);
        run.report.memory_cubes = if hits > 0 { 2 } else { 0 };
        result
    }
}

impl Bug2 {
    fn follow_line_and_walls(&self, robot: &mut Robot<'_>, hits: &mut u64) -> Result<Finish, Halt> {
        let frame = robot.frame();
        let (line, index_of) = line_cubes(frame, robot.start(), robot.goal());
        let last = line.len() - 1;
        let mut at = 0;
        loop {
            while at < last {
                let next = line[at + 1];
                if is_blocked(robot, next) {
                    break;
                }
                robot.step_to(next, Phase::Line)?;
                at += 1;
            }
            if at == last {
                return Ok(Finish::Reached);
            }
            *hits += 1;
            let towards = heading_between(frame, line[at], line[at + 1]).ok_or_else(|| {
                Halt::Bug("consecutive line cubes are not face neighbours".into())
            })?;
            match self.follow_wall(robot, towards, at, &index_of)? {
                Some(leave) => at = leave,
                None => return Ok(Finish::NoPath),
            }
            if robot.position() == robot.goal() {
                return Ok(Finish::Reached);
            }
        }
    }

    /// Follows the obstacle hit in heading `towards` from line index `hit`. Returns the
    /// line index where the robot leaves, or `None` after a full lap.
    fn follow_wall(
        &self,
        robot: &mut Robot<'_>,
        towards: Heading,
        hit: usize,
        index_of: &HashMap<usize, usize>,
    ) -> Result<Option<usize>, Halt> {
        let (hand_side, other_side): (Turn, Turn) = match self.hand {
            Hand::Left => (turn_left, turn_right),
            Hand::Right => (turn_right, turn_left),
        };
        // Turn so that the blocked cube is on the hand side.
        let mut heading = other_side(towards);
        let mut first_state: Option<(usize, Heading)> = None;
        loop {
            let here = robot.position();
            let Some((next, dir)) = wall_step(robot, here, heading, (hand_side, other_side)) else {
                return Ok(None); // walled in on all four sides
            };
            robot.step_to(next, Phase::Surface)?;
            heading = dir;
            let state = (next, heading);
            match first_state {
                None => first_state = Some(state),
                Some(first) if first == state => return Ok(None),
                Some(_) => {}
            }
            if next == robot.goal() {
                return Ok(Some(index_of[&next]));
            }
            if let Some(&index) = index_of.get(&next) {
                if index > hit {
                    return Ok(Some(index));
                }
            }
        }
    }
}

/// The hand rule: the first free direction among hand side, ahead, other side, back, and
/// the cube it leads to (`None`: walled in).
pub(super) fn wall_step(
    robot: &mut Robot<'_>,
    here: usize,
    heading: Heading,
    (hand_side, other_side): (Turn, Turn),
) -> Option<(usize, Heading)> {
    let frame = robot.frame();
    let order = [
        hand_side(heading),
        heading,
        other_side(heading),
        reverse(heading),
    ];
    order.iter().find_map(|&h| {
        let cube = neighbour(frame, here, h)?;
        (!is_blocked(robot, cube)).then_some((cube, h))
    })
}

/// Senses around the robot and tells whether a neighbouring cube is blocked.
pub(super) fn is_blocked(robot: &mut Robot<'_>, cube: usize) -> bool {
    robot
        .sense()
        .iter()
        .find(|s| s.index == cube)
        .map(|s| s.blocked)
        .unwrap_or(robot.outside_is_blocked())
}
