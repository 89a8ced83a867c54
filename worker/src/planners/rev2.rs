//! `rev2` (Horiuchi & Noborio 2001): `alg2` with alternating following: the hand changes
//! at every hit point (the first with `hand`, the second with the other, ...). It leaves
//! when as close as ever with a step closer free, and stores hit and leave points, as
//! `alg2` does.
//!
//! Source: as `rev1` (the comparison's statement of the rule; the paper's text was not
//! readable from this machine). Choices left open: the first hand (`hand`). Its own
//! bound: none claimed (none readable here).

use super::leave_rules::{member, Hands, Leave, Memory, RulePlanner, Rules, HAND_ALTERNATING};
use super::Description;
use tactbench_schemas::PlannerSpec;

pub const DESCRIPTION: Description = member(
    "rev2",
    "Horiuchi & Noborio 2001: alg2 whose following hand alternates at every hit point",
    &[HAND_ALTERNATING],
);

/// The planner `spec` names.
pub fn planner(spec: &PlannerSpec) -> RulePlanner {
    RulePlanner::from_spec(&DESCRIPTION, spec, |hand| Rules {
        leave: Leave::AsCloseAsEver,
        memory: Memory::HitAndLeavePoints,
        hands: Hands::Alternating(hand),
    })
}
