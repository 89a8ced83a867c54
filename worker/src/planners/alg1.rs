//! `alg1` (Sankaranarayanan & Vidyasagar 1990): `bug2` that remembers. Walk the line `l`
//! from the start; at a hit point follow the obstacle; leave at a cube of `l` beyond the
//! hit point, as `bug2` does. Every hit and leave point is stored: meeting a stored point
//! while following turns the robot round (once per obstacle met), so it does not walk
//! again the part of a boundary it has walked, and a hit point met before is followed
//! with the other hand from the start.
//!
//! Source: the rule as the comparison by McGuire, de Croon & Tuyls (2019) states and
//! implements it (`alg_1_controller.py` in `tudelft/bug_algorithms`: reverse at a stored
//! hit point, start reversed at a stored hit point); the 1990 paper's text was not
//! readable from this machine. The paper retraces to the hit point and follows the other
//! way; on the grid, turning round and following with the other hand walks the same
//! cubes back.
//!
//! Choices the sources leave open: the hand (`hand`). Its own bound: the paper's is not
//! readable here, so none is claimed.

use super::leave_rules::{member, Hands, Leave, Memory, RulePlanner, Rules, HAND_TURNING_ROUND};
use super::Description;
use tactbench_schemas::PlannerSpec;

pub const DESCRIPTION: Description = member(
    "alg1",
    "Sankaranarayanan & Vidyasagar 1990: bug2 that stores hit and leave points and turns round at one",
    &[HAND_TURNING_ROUND],
);

/// The planner `spec` names.
pub fn planner(spec: &PlannerSpec) -> RulePlanner {
    RulePlanner::from_spec(&DESCRIPTION, spec, |hand| Rules {
        leave: Leave::OnStartLineBeyondHit,
        memory: Memory::HitAndLeavePoints,
        hands: Hands::Fixed(hand),
    })
}
