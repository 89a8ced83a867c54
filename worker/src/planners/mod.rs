//! Planners behind one trait, and the registry that turns a spec string into one.
//!
//! Sensor-based planners (`makepath`, `bug1`, `bug2`, `dfs`, `dstar-lite`, the incomplete
//! `wall-follower` and `com`, and `random-walk`) get only the
//! [`Robot`]; the `bfs` baseline
//! declares [`Knowledge::Global`] and is the only one handed the scene. Every planner moves
//! the robot along its path, so moves are counted and checked the same way for all.

/// A planner parameter's choices as an enum whose values are written once: each variant
/// with its name in specs. Gives `NAMES` (for the [`Param`]'s `values`; the first is the
/// default), `from_name` and `name`, and `of(description, spec, key)`, the choice a
/// checked spec makes.
macro_rules! choices {
    ($(#[$meta:meta])* $vis:vis enum $name:ident {
        $($(#[$vmeta:meta])* $variant:ident => $text:literal),+ $(,)?
    }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        $vis enum $name {
            $($(#[$vmeta])* $variant),+
        }

        impl $name {
            /// The names in specs, in order; the first is the default.
            pub const NAMES: &'static [&'static str] = &[$($text),+];

            /// The choice called `text`.
            pub fn from_name(text: &str) -> Option<Self> {
                match text {
                    $($text => Some($name::$variant),)+
                    _ => None,
                }
            }

            /// This choice's name in specs.
            pub fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text),+
                }
            }

            /// The choice `spec` (already checked by the registry) makes for `key`.
            pub fn of(
                description: &$crate::planners::Description,
                spec: &tactbench_schemas::PlannerSpec,
                key: &str,
            ) -> Self {
                Self::from_name(description.param_or_default(spec, key))
                    .expect("the registry checked the spec's values")
            }
        }
    };
}

pub mod alg1;
pub mod alg2;
pub mod bfs;
pub mod bug1;
pub mod bug2;
pub mod com;
pub mod dfs;
pub mod distbug;
pub mod dstar_lite;
pub mod external;
pub mod external_args;
mod external_process;
mod leave_rules;
pub mod makepath;
mod memory;
pub mod pledge;
pub mod random_walk;
pub mod registry;
pub mod rev1;
pub mod rev2;
pub mod sandbox;
pub mod wall_follower;

use crate::rng::Rng;
use crate::robot::{Halt, Robot};
use crate::scene::Scene;
use tactbench_schemas::record::SceneStats;
use tactbench_schemas::PlannerSpec;

pub use registry::{
    built_in_from_spec, check_built_in_spec, check_spec, is_built_in, planner_from_spec,
    published_bound, CATALOGUE,
};

/// What a planner may know of the world.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Knowledge {
    /// Only what the robot senses.
    Tactile,
    /// The whole scene (the BFS baseline).
    Global,
}

/// How a planner that finished ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Finish {
    Reached,
    NoPath,
    /// Back in a state it had been in, with nothing new learned: only for planners whose
    /// description says they may loop (status `loop`).
    Loop,
}

/// Figures a planner reports about itself (the robot counts the rest).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Report {
    /// Size of the planner's own record of the world, in cubes.
    pub memory_cubes: u64,
    /// Number of surface searches (makepath) or hit points (bug2).
    pub surface_searches: Option<u64>,
    /// Cubes expanded by a global search (bfs).
    pub expanded: Option<u64>,
    /// How often the planner drew from the run's seeded RNG to choose (a tie among
    /// equally good moves, or a random choice): a run with none is the same under every
    /// seed. Counted by makepath (0 for the others); not a column: the bound search keeps
    /// scenes without ties by it.
    pub seeded_choices: u64,
}

/// What a planner works with during one run.
pub struct RunContext<'r, 's> {
    pub robot: &'r mut Robot<'s>,
    pub rng: Rng,
    pub report: Report,
    scene: Option<&'s Scene>,
}

impl<'r, 's> RunContext<'r, 's> {
    /// A context for a planner with the given knowledge: only a global planner receives
    /// the scene.
    pub fn new(robot: &'r mut Robot<'s>, rng: Rng, knowledge: Knowledge, scene: &'s Scene) -> Self {
        RunContext {
            robot,
            rng,
            report: Report::default(),
            scene: (knowledge == Knowledge::Global).then_some(scene),
        }
    }

    /// The full scene, for global planners only.
    pub fn full_scene(&self) -> Option<&'s Scene> {
        self.scene
    }
}

/// One parameter of a planner.
#[derive(Debug)]
pub struct Param {
    pub key: &'static str,
    /// The values it takes, the default first.
    pub values: &'static [&'static str],
    /// What it chooses (shown by `tactbench planners`).
    pub meaning: &'static str,
}

/// The dimensions where a planner is defined.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dims {
    Any,
    /// Only this one, with the reason (runs elsewhere end `not_applicable`).
    Only(usize, &'static str),
}

/// What a planner says about itself. The registry, `tactbench planners`, sweep
/// validation, the oracle tests and the run harness read this instead of matching names.
#[derive(Debug)]
pub struct Description {
    /// Base name (`planner` column).
    pub name: &'static str,
    pub summary: &'static str,
    pub params: &'static [Param],
    pub knowledge: Knowledge,
    pub dims: Dims,
    /// Whether `line_moves`, `search_moves` and `backtrack_moves` (and `probe_moves`) mean
    /// something for it.
    pub splits_moves: bool,
    /// Whether it is incomplete and can end in a loop (status `loop`) where the goal is
    /// reachable; a complete planner's `loop` is an error.
    pub may_loop: bool,
    /// The worst case its source publishes for it, if any (printed by `tactbench
    /// planners`).
    pub bound: Option<Bound>,
}

/// A planner's published worst case: the formula, in the source's terms (d the
/// start–goal distance, pᵢ the obstacles' perimeters, S the boundary cubes), and where
/// it is stated.
#[derive(Clone, Copy, Debug)]
pub struct Bound {
    pub formula: &'static str,
    pub source: &'static str,
    /// How the formula reads the scene's statistics (the `own_bound` column).
    pub terms: BoundTerms,
}

/// The published bounds, in the scene statistics' terms: d is `manhattan` (a face move
/// changes it by one, as a step of the continuous d), S `surface`, Σpᵢ `perimeters` and
/// Σnᵢpᵢ `line_perimeters` ([`crate::obstacles`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoundTerms {
    /// `2S + d` (Makepath; the `bound` column).
    TwiceSurfacePlusD,
    /// `d + 1.5·Σpᵢ`, rounded down (moves are whole).
    DPlusOneAndAHalfPerimeters,
    /// `d + ½·Σnᵢpᵢ` (each nᵢ is even, so whole).
    DPlusHalfLinePerimeters,
}

impl Bound {
    /// The bound in moves on a scene with these statistics; `None` where the scene lacks
    /// a term (perimeters outside 2-D) or the sum does not fit.
    pub fn moves(&self, stats: &SceneStats) -> Option<u64> {
        let d = stats.manhattan;
        match self.terms {
            BoundTerms::TwiceSurfacePlusD => stats.surface.checked_mul(2)?.checked_add(d),
            BoundTerms::DPlusOneAndAHalfPerimeters => {
                d.checked_add(stats.perimeters?.checked_mul(3)? / 2)
            }
            BoundTerms::DPlusHalfLinePerimeters => d.checked_add(stats.line_perimeters? / 2),
        }
    }
}

impl Description {
    /// An error when the planner is not defined for this dimension.
    pub fn applicable(&self, dim: usize) -> Result<(), NotApplicable> {
        match self.dims {
            Dims::Only(only, why) if only != dim => Err(NotApplicable {
                planner: self.name,
                only,
                why,
            }),
            _ => Ok(()),
        }
    }

    /// A parameter's value in `spec`, or its default.
    pub fn param_or_default<'s>(&self, spec: &'s PlannerSpec, key: &str) -> &'s str
    where
        'static: 's,
    {
        let default = self
            .params
            .iter()
            .find(|p| p.key == key)
            .map(|p| p.values[0])
            .expect("a parameter of this planner");
        spec.param(key).unwrap_or(default)
    }
}

/// A planner asked to run in a dimension it is not defined for.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{planner} is defined for dim {only} only ({why})")]
pub struct NotApplicable {
    pub planner: &'static str,
    pub only: usize,
    pub why: &'static str,
}

/// A planner: its description, its canonical spec, and a run on one scene.
pub trait Planner: Send + Sync {
    fn describe(&self) -> &'static Description;
    /// Canonical spec with non-default parameters (`planner_spec` column).
    fn spec(&self) -> String;
    /// Runs from the robot's start until the goal is reached or proved unreachable.
    fn plan(&self, run: &mut RunContext<'_, '_>) -> Result<Finish, Halt>;

    /// Gets ready for a run before its clocks start (an external planner's program is
    /// started and describes itself here); an error ends the run as `error`.
    fn prepare(&self) -> Result<(), Halt> {
        Ok(())
    }

    /// Base name (`planner` column).
    fn name(&self) -> &'static str {
        self.describe().name
    }

    fn knowledge(&self) -> Knowledge {
        self.describe().knowledge
    }

    fn splits_moves(&self) -> bool {
        self.describe().splits_moves
    }

    fn applicable(&self, dim: usize) -> Result<(), NotApplicable> {
        self.describe().applicable(dim)
    }
}
