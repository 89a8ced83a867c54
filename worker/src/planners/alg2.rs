//! `alg2` (Sankaranarayanan & Vidyasagar 1991): no line. Head for the goal; at a hit
//! point follow the obstacle, keeping Q, the distance to the goal of the closest cube
//! visited so far; leave at a cube closer than Q from which the step towards the goal is
//! free (on the grid: at least as close, below), and head for the goal from there. Hit and leave points are stored and met
//! again as in `alg1` (turn round once per obstacle met; start reversed at a stored hit
//! point).
//!
//! Source: the rule as the comparison by McGuire, de Croon & Tuyls (2019) states it, and
//! its `alg_2_controller.py` (`tudelft/bug_algorithms`), which compares with the hit
//! point's distance where the survey's Q is the closest point ever visited; Q is taken
//! here. The 1991 paper's text was not readable from this machine.
//!
//! On the grid: distances are Euclidean between cube centres (the sources'). The
//! sources' straight move to the goal becomes face steps that each bring the robot
//! closer, along the axis of the larger offset, else the other; "the robot can move
//! towards the goal" means one of those steps is free. (Only the first step of the
//! digitised line was tried first: it left the robot going round a small obstacle for
//! ever beside a wall it could have passed, 1 of 3,000 small scenes, where the other
//! axis's step was free and closer.) A cube as close as Q counts as closer: cubes
//! symmetric about the goal's diagonal are equally far, and with a strict "closer" a lap
//! whose two closest cubes tie, the second of them the only one with a free step, finds
//! no cube to leave at: `rev2` reported `no_path` for a reachable goal so (job p14-t92 of
//! examples/bug-family.toml, a 64 × 64 uniform scene). Ties keep the progress: the step
//! it leaves by is closer than Q, so each hit point is closer than the one before.
//! Choices left open: the hand (`hand`). Its own bound: the
//! paper's is not readable here, so none is claimed.

use super::leave_rules::{member, Hands, Leave, Memory, RulePlanner, Rules, HAND_TURNING_ROUND};
use super::Description;
use tactbench_schemas::PlannerSpec;

pub const DESCRIPTION: Description = member(
    "alg2",
    "Sankaranarayanan & Vidyasagar 1991: leave when as close as ever and a step closer is free; stores hit and leave points",
    &[HAND_TURNING_ROUND],
);

/// The planner `spec` names.
pub fn planner(spec: &PlannerSpec) -> RulePlanner {
    RulePlanner::from_spec(&DESCRIPTION, spec, |hand| Rules {
        leave: Leave::AsCloseAsEver,
        memory: Memory::HitAndLeavePoints,
        hands: Hands::Fixed(hand),
    })
}
