//! `distbug` (Kamon & Rivlin 1997): head for the goal; at a hit point follow the
//! obstacle, keeping d_min, the distance to the goal of the closest cube visited; leave
//! where d(x, T) − F ≤ d_min − Step, F being the free range the sensor sees towards the
//! goal and Step a fixed length; give up after a whole lap.
//!
//! With a contact sensor the range is one cube: F is 1 when a step towards the goal is
//! free and 0 when none is, and the smallest Step that still moves the robot on is one
//! cube. So the rule becomes: leave at a cube at least as close as every cube visited
//! before, when a step towards the goal is free (with F = 0 the robot could not move
//! towards the goal after leaving, so it does not leave). A Step above one cube can make
//! it miss the only cubes it could leave at, so it is not a parameter. The source's other
//! leave condition, the goal within range, is the goal being the next cube, which the
//! rule above covers. Nothing is remembered across obstacles; d_min is kept over the
//! whole run (the source's "observed so far").
//!
//! On the grid, as `alg2`: Euclidean distances between cube centres; moves towards the
//! goal are face steps that bring the robot closer, F = 1 when one of them is free. Choices left open: the hand (`hand`; the source picks a direction by range
//! data a contact sensor does not have). Its own bound: the paper's is not readable
//! here, so none is claimed.

use super::bug2::Hand;
use super::leave_rules::{member, Hands, Leave, Memory, RulePlanner, Rules};
use super::{Description, Param};
use tactbench_schemas::PlannerSpec;

pub const DESCRIPTION: Description = member(
    "distbug",
    "Kamon & Rivlin 1997 with a one-cube range: leave when as close as ever and the goal's way is free",
    &[Param {
        key: "hand",
        values: Hand::NAMES,
        meaning: "the hand kept on the obstacle while following it",
    }],
);

/// The planner `spec` names.
pub fn planner(spec: &PlannerSpec) -> RulePlanner {
    RulePlanner::from_spec(&DESCRIPTION, spec, |hand| Rules {
        leave: Leave::AsCloseAsEver,
        memory: Memory::None,
        hands: Hands::Fixed(hand),
    })
}
