//! Planners behind one trait, and the registry that turns a spec string into one.
//!
//! Sensor-based planners (`makepath`, `bug1`, `bug2`, `dfs`, `dstar-lite`) get only the
//! [`Robot`]; the `bfs` baseline
//! declares [`Knowledge::Global`] and is the only one handed the scene. Every planner moves
//! the robot along its path, so moves are counted and checked the same way for all.

pub mod bfs;
pub mod bug1;
pub mod bug2;
pub mod dfs;
pub mod dstar_lite;
pub mod makepath;
mod memory;
pub mod registry;

use crate::rng::Rng;
use crate::robot::{Halt, Robot};
use crate::scene::Scene;

pub use registry::{planner_from_spec, CATALOGUE};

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

/// A planner: a stable name, parameters, and a run on one scene.
pub trait Planner: Send + Sync {
    /// Base name (`planner` column).
    fn name(&self) -> &'static str;
    /// Canonical spec with non-default parameters (`planner_spec` column).
    fn spec(&self) -> String;
    fn knowledge(&self) -> Knowledge;
    /// Whether `line_moves`, `search_moves` and `backtrack_moves` mean something for it.
    fn splits_moves(&self) -> bool;
    /// `Err(reason)` when the planner is not defined for this dimension.
    fn applicable(&self, dim: usize) -> Result<(), String>;
    /// Runs from the robot's start until the goal is reached or proved unreachable.
    fn plan(&self, run: &mut RunContext<'_, '_>) -> Result<Finish, Halt>;
}
