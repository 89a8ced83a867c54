//! The robot: the only door a sensor-based planner has to the world (DESIGN §3).
//!
//! A planner holds a [`Robot`], never the [`Scene`]. The robot can `sense()` the 3^n − 1
//! cubes around it and `step_to()` a face neighbour; it counts every move and the distinct
//! cubes it has sensed, enforces the run's limits, and refuses (as a planner bug) any step
//! that is not a face move into a free cube. What it knows beyond that is public problem
//! data: the goal's coordinates, the box extent (the [`Frame`]) and the boundary rule.

use crate::bitset::BitSet;
use crate::frame::Frame;
use crate::scene::Scene;
use std::time::{Duration, Instant};

/// Per-run limits (DESIGN §5: `step_limit`, `time_limit`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    pub max_moves: u64,
    pub max_seconds: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_moves: 50_000_000,
            max_seconds: 60.0,
        }
    }
}

/// Why a run stopped before its planner finished.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Halt {
    StepLimit,
    TimeLimit,
    /// The planner asked for something impossible: a bug, reported as `error`.
    Bug(String),
}

/// What a move is for; the robot uses it to split `moves` into its parts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Walking along the line `l` (Step II), or a global planner executing its path.
    Line,
    /// Anything else: a move into a never-entered cube counts as search, into an entered
    /// cube as backtrack.
    Surface,
}

/// One sensed cube: its frame index and whether it is blocked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sensed {
    pub index: usize,
    pub blocked: bool,
}

/// Counters of one run, read by the job runner when the planner returns.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Odometer {
    pub moves: u64,
    pub line_moves: u64,
    pub search_moves: u64,
    pub backtrack_moves: u64,
    pub sensed_cubes: u64,
}

/// The sensing gate of one run.
pub struct Robot<'s> {
    scene: &'s Scene,
    position: usize,
    odometer: Odometer,
    entered: BitSet,
    sensed: BitSet,
    buffer: Vec<Sensed>,
    path: Option<Vec<usize>>,
    limits: Limits,
    started: Instant,
}

/// How often (in moves) the robot looks at the clock.
const CLOCK_EVERY: u64 = 1024;

impl<'s> Robot<'s> {
    /// A robot standing on the scene's start. With `record_path` it keeps every cube it
    /// occupies, start first.
    pub fn new(scene: &'s Scene, limits: Limits, record_path: bool) -> Self {
        let mut entered = BitSet::new(scene.frame().len());
        entered.set(scene.start(), true);
        Robot {
            scene,
            position: scene.start(),
            odometer: Odometer::default(),
            entered,
            sensed: BitSet::new(scene.frame().len()),
            buffer: Vec::new(),
            path: record_path.then(|| vec![scene.start()]),
            limits,
            started: Instant::now(),
        }
    }

    pub fn position(&self) -> usize {
        self.position
    }

    pub fn goal(&self) -> usize {
        self.scene.goal()
    }

    pub fn start(&self) -> usize {
        self.scene.start()
    }

    /// The box extent and index arithmetic (public problem data, not the obstacles).
    pub fn frame(&self) -> &'s Frame {
        self.scene.frame()
    }

    /// The boundary rule: whether everything beyond the frame is blocked.
    pub fn outside_is_blocked(&self) -> bool {
        self.scene.outside_is_blocked()
    }

    pub fn odometer(&self) -> &Odometer {
        &self.odometer
    }

    pub fn take_path(&mut self) -> Option<Vec<usize>> {
        self.path.take()
    }

    /// Senses every cube within one step in every coordinate (the 3^n − 1 cubes that
    /// intersect the current one) that lies in the frame. Cubes beyond the frame follow
    /// the boundary rule and are not reported.
    pub fn sense(&mut self) -> &[Sensed] {
        self.buffer.clear();
        let frame = self.scene.frame();
        let here = self.position;
        let rim = self.scene.on_rim(here);
        for offset in frame.around() {
            let target = if rim {
                match frame.offset(here, offset) {
                    Some(t) => t,
                    None => continue,
                }
            } else {
                here.wrapping_add_signed(offset.step)
            };
            if self.sensed.insert(target) {
                self.odometer.sensed_cubes += 1;
            }
            self.buffer.push(Sensed {
                index: target,
                blocked: self.scene.is_blocked(target),
            });
        }
        &self.buffer
    }

    /// Moves to a face neighbour. Refuses (as a planner bug) a target that is not a face
    /// neighbour, leaves the frame or is blocked; stops the run at its limits.
    pub fn step_to(&mut self, target: usize, phase: Phase) -> Result<(), Halt> {
        if !self.is_face_neighbour(target) {
            return Err(Halt::Bug(format!(
                "step from {:?} to {:?} is not a face move",
                self.frame().coords(self.position),
                self.frame().coords(target.min(self.frame().len() - 1)),
            )));
        }
        if self.scene.is_blocked(target) {
            return Err(Halt::Bug(format!(
                "step into blocked cube {:?}",
                self.frame().coords(target)
            )));
        }
        if self.odometer.moves >= self.limits.max_moves {
            return Err(Halt::StepLimit);
        }
        if self.odometer.moves % CLOCK_EVERY == CLOCK_EVERY - 1 {
            self.check_clock()?;
        }
        self.odometer.moves += 1;
        match phase {
            Phase::Line => self.odometer.line_moves += 1,
            Phase::Surface if self.entered.get(target) => self.odometer.backtrack_moves += 1,
            Phase::Surface => self.odometer.search_moves += 1,
        }
        self.entered.set(target, true);
        self.position = target;
        if let Some(path) = &mut self.path {
            path.push(target);
        }
        Ok(())
    }

    /// Fails with `TimeLimit` once the run's seconds are used up. Planners call it from
    /// long internal computations that make no move.
    pub fn check_clock(&self) -> Result<(), Halt> {
        let limit = Duration::from_secs_f64(self.limits.max_seconds.max(0.0));
        if self.started.elapsed() > limit {
            Err(Halt::TimeLimit)
        } else {
            Ok(())
        }
    }

    fn is_face_neighbour(&self, target: usize) -> bool {
        let frame = self.frame();
        if target >= frame.len() {
            return false;
        }
        (0..frame.dim()).any(|axis| {
            [false, true]
                .into_iter()
                .any(|forward| frame.step(self.position, axis, forward) == Some(target))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tactbench_schemas::Boundary;

    #[test]
    fn counts_moves_and_distinct_sensed_cubes_and_refuses_bad_steps() {
        let mut scene = Scene::empty(&[3, 3], Boundary::Open, &[0, 0], &[2, 2]).unwrap();
        let wall = scene.frame().index(&[1, 0]).unwrap();
        scene.set_blocked(wall, true);
        let mut robot = Robot::new(&scene, Limits::default(), true);
        assert_eq!(robot.sense().len(), 8);
        assert!(robot.sense().iter().any(|s| s.index == wall && s.blocked));
        assert_eq!(robot.odometer().sensed_cubes, 8);
        assert!(matches!(
            robot.step_to(wall, Phase::Line),
            Err(Halt::Bug(_))
        ));
        let far = scene.frame().index(&[2, 2]).unwrap();
        assert!(matches!(robot.step_to(far, Phase::Line), Err(Halt::Bug(_))));
        let up = scene.frame().index(&[0, 1]).unwrap();
        robot.step_to(up, Phase::Surface).unwrap();
        robot.step_to(scene.start(), Phase::Surface).unwrap();
        let odo = robot.odometer().clone();
        assert_eq!(
            (odo.moves, odo.search_moves, odo.backtrack_moves),
            (2, 1, 1)
        );
        robot.sense();
        assert_eq!(robot.odometer().sensed_cubes, 8, "no cube is counted twice");
        assert_eq!(
            robot.take_path().unwrap(),
            vec![scene.start(), up, scene.start()]
        );
    }

    #[test]
    fn stops_at_the_move_limit() {
        let scene = Scene::empty(&[4], Boundary::Open, &[0], &[3]).unwrap();
        let limits = Limits {
            max_moves: 1,
            max_seconds: 60.0,
        };
        let mut robot = Robot::new(&scene, limits, false);
        let next = scene.frame().index(&[1]).unwrap();
        robot.step_to(next, Phase::Line).unwrap();
        let after = scene.frame().index(&[2]).unwrap();
        assert_eq!(robot.step_to(after, Phase::Line), Err(Halt::StepLimit));
    }
}
