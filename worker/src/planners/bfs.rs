//! `bfs`: breadth-first search with full knowledge of the scene (Donald's "Bumble
//! strategy" run globally). It computes the shortest path, then walks it with the robot,
//! so its `moves` is the shortest path length.

use super::{Finish, Knowledge, Planner, RunContext};
use crate::robot::{Halt, Phase};
use crate::search::breadth_first;

pub struct Bfs;

impl Planner for Bfs {
    fn name(&self) -> &'static str {
        "bfs"
    }

    fn spec(&self) -> String {
        "bfs".into()
    }

    fn knowledge(&self) -> Knowledge {
        Knowledge::Global
    }

    fn splits_moves(&self) -> bool {
        false
    }

    fn applicable(&self, _dim: usize) -> Result<(), String> {
        Ok(())
    }

    fn plan(&self, run: &mut RunContext<'_, '_>) -> Result<Finish, Halt> {
        let scene = run
            .full_scene()
            .ok_or_else(|| Halt::Bug("bfs was not given the scene".into()))?;
        let robot = &*run.robot;
        let tree = breadth_first(scene, true, || robot.check_clock())?;
        run.report.expanded = Some(tree.expanded);
        run.report.memory_cubes = tree.expanded;
        let Some(path) = tree.path_to(scene.goal()) else {
            return Ok(Finish::NoPath);
        };
        for &cube in &path[1..] {
            run.robot.step_to(cube, Phase::Line)?;
        }
        Ok(Finish::Reached)
    }
}
