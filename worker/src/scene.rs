//! A scene: a box of free and blocked unit cubes, its boundary rule, a start and a goal.
//!
//! Only generators, the statistics, the BFS baseline and the [`crate::robot::Robot`] read a
//! scene directly; sensor-based planners see it only through the robot.

use crate::bitset::BitSet;
use crate::frame::Frame;
use tactbench_schemas::scene::{check_point, check_sides};
use tactbench_schemas::{Boundary, SpecError};

/// The world of one run: occupancy over the frame plus start and goal.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Scene {
    frame: Frame,
    boundary: Boundary,
    blocked: BitSet,
    rim: BitSet,
    start: usize,
    goal: usize,
}

impl Scene {
    /// An empty scene (no obstacles) with start and goal at the given box points.
    pub fn empty(
        sides: &[u32],
        boundary: Boundary,
        start: &[u32],
        goal: &[u32],
    ) -> Result<Self, SpecError> {
        check_sides(sides.len() as u32, sides)?;
        check_point("start", start, sides)?;
        check_point("goal", goal, sides)?;
        let frame = Frame::new(sides);
        let rim = frame.rim();
        let blocked = if boundary == Boundary::Walled {
            rim.clone()
        } else {
            BitSet::new(frame.len())
        };
        let start = frame.index_of_box_point(start);
        let goal = frame.index_of_box_point(goal);
        Ok(Scene {
            frame,
            boundary,
            blocked,
            rim,
            start,
            goal,
        })
    }

    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    pub fn dim(&self) -> usize {
        self.frame.dim()
    }

    pub fn boundary(&self) -> Boundary {
        self.boundary
    }

    pub fn start(&self) -> usize {
        self.start
    }

    pub fn goal(&self) -> usize {
        self.goal
    }

    /// Whether a frame cube is blocked.
    #[inline]
    pub fn is_blocked(&self, index: usize) -> bool {
        self.blocked.get(index)
    }

    /// Whether a frame cube is on the frame's outer layer (its neighbours may leave it).
    #[inline]
    pub fn on_rim(&self, index: usize) -> bool {
        self.rim.get(index)
    }

    /// What lies beyond the frame: free in open mode, blocked in walled mode.
    pub fn outside_is_blocked(&self) -> bool {
        self.boundary == Boundary::Walled
    }

    /// Blocks or frees a cube inside the box. Cubes outside the box follow the boundary
    /// rule and cannot be changed.
    pub fn set_blocked(&mut self, index: usize, blocked: bool) {
        debug_assert!(self.frame.in_box(index));
        self.blocked.set(index, blocked);
    }

    /// Moves start and goal (box points; the caller frees or checks them).
    pub fn set_endpoints(&mut self, start: usize, goal: usize) {
        self.start = start;
        self.goal = goal;
    }

    /// Number of blocked cubes inside the box.
    pub fn blocked_cubes(&self) -> u64 {
        let rim_blocked = match self.boundary {
            Boundary::Walled => self.rim.count_ones(),
            Boundary::Open => 0,
        };
        self.blocked.count_ones() - rim_blocked
    }

    /// Occupancy of the whole frame (in walled mode the outer layer is blocked).
    pub fn blocked(&self) -> &BitSet {
        &self.blocked
    }

    /// The frame's outer layer.
    pub fn rim(&self) -> &BitSet {
        &self.rim
    }

    /// Box coordinates of a frame cube as unsigned values (for cubes inside the box).
    pub fn box_point(&self, index: usize) -> Vec<u32> {
        self.frame.coords(index).iter().map(|&c| c as u32).collect()
    }

    /// L1 distance between start and goal.
    pub fn manhattan(&self) -> u64 {
        let a = self.frame.coords(self.start);
        let b = self.frame.coords(self.goal);
        a.iter().zip(&b).map(|(x, y)| x.abs_diff(*y)).sum()
    }

    /// Face neighbours of a frame cube that stay inside the frame.
    pub fn face_neighbours(&self, index: usize) -> impl Iterator<Item = usize> + '_ {
        let frame = &self.frame;
        (0..frame.dim()).flat_map(move |axis| {
            [false, true]
                .into_iter()
                .filter_map(move |forward| frame.step(index, axis, forward))
        })
    }
}
