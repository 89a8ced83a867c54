//! `rev1` (Horiuchi & Noborio 2001): `alg1` with alternating following: the hand changes
//! at every hit point (the first with `hand`, the second with the other, ...), so over
//! many obstacles the robot does not always go round the same way. It stores hit and
//! leave points and turns round at one as `alg1` does.
//!
//! Source: the rule as the comparison by McGuire, de Croon & Tuyls (2019) states it (Rev1
//! and Rev2 are Alg1 and Alg2 with the following direction reversed at each hit point);
//! the 2001 paper's text, and the comparison's code (which has no Rev controller), were
//! not readable from this machine. Choices left open: the first hand (`hand`). Its own
//! bound: the paper states none readable here, so none is claimed.

use super::leave_rules::{member, Hands, Leave, Memory, RulePlanner, Rules, HAND_ALTERNATING};
use super::Description;
use tactbench_schemas::PlannerSpec;

pub const DESCRIPTION: Description = member(
    "rev1",
    "Horiuchi & Noborio 2001: alg1 whose following hand alternates at every hit point",
    &[HAND_ALTERNATING],
);

/// The planner `spec` names.
pub fn planner(spec: &PlannerSpec) -> RulePlanner {
    RulePlanner::from_spec(&DESCRIPTION, spec, |hand| Rules {
        leave: Leave::OnStartLineBeyondHit,
        memory: Memory::HitAndLeavePoints,
        hands: Hands::Alternating(hand),
    })
}
