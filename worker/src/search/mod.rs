//! Breadth-first search over the whole scene with face moves: the global oracle.
//!
//! Used by the `bfs` planner (with full knowledge) and by the scene statistics, which
//! every sensor-based run is checked against. The search is level-synchronous: level `k`
//! holds the cubes at distance `k` from the start. Two implementations compute the same
//! levels:
//! - [`queue`]: a queue of cube indices, best when a level is a thin set of cubes spread
//!   over many words (low dimensions, long rows);
//! - [`wavefront`]: bit-parallel, a level is a bitset and the next one is the union of its
//!   2n axis shifts, masked by the free cubes not yet reached; best when a word of the
//!   frame holds many short rows (high dimensions).
//!
//! [`reach`] picks one by [`Method::for_frame`]. [`reference`](mod@reference) is the original queue BFS
//! with parent pointers, kept to check and measure the others.
//!
//! Everything a search reports is independent of the method and of queue order:
//! reachability, the shortest length, the reached set, the level sizes, and the path,
//! which is traced back from the goal by a fixed rule (see [`Reach::path_to_goal`]).

pub mod queue;
pub mod reference;
pub mod wavefront;

use crate::bitset::BitSet;
use crate::frame::Frame;
use crate::scene::Scene;
use std::convert::Infallible;

/// Which implementation computes the levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    Queue,
    Wavefront,
}

impl Method {
    /// The faster method for a frame, by a rule measured with the `bfs_methods` benchmark:
    /// the wavefront pays when a 64-bit word spans several rows of axis 0, i.e. when
    /// the frame's rows (side + 2 cubes) are short, and in any dimension from 4 up.
    pub fn for_frame(frame: &Frame) -> Method {
        let row = frame.sides()[0] as usize + 2;
        if frame.dim() >= 4 || (frame.dim() == 3 && row <= 32) {
            Method::Wavefront
        } else {
            Method::Queue
        }
    }
}

/// Where a search ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Until {
    /// At the end of the level in which the goal appears (or when the component is
    /// exhausted).
    Goal,
    /// When the start's component is exhausted.
    Exhausted,
}

/// The levels of one search, kept for tracing a path.
pub(crate) enum LevelRecord {
    /// Cubes in discovery order; level `k` is `cubes[starts[k]..starts[k + 1]]`.
    Cubes { cubes: Vec<u32>, starts: Vec<usize> },
    /// Per level, the non-zero words of its bitset as (word index, bits).
    Words(Vec<Vec<(u32, u64)>>),
}

impl LevelRecord {
    /// Clears the cubes of level `k` from `marks`.
    fn clear(&self, k: usize, marks: &mut BitSet) {
        match self {
            LevelRecord::Cubes { cubes, starts } => {
                for &cube in &cubes[starts[k]..starts[k + 1]] {
                    marks.set(cube as usize, false);
                }
            }
            LevelRecord::Words(levels) => {
                let words = marks.words_mut();
                for &(w, bits) in &levels[k] {
                    words[w as usize] &= !bits;
                }
            }
        }
    }
}

/// What a search found.
pub struct Reach {
    /// Every cube of the levels computed (the start's component after
    /// [`Until::Exhausted`], or when the goal is unreachable).
    pub reached: BitSet,
    /// Number of cubes at distance 0, 1, ... (the last computed level included).
    pub level_sizes: Vec<u64>,
    /// Length of a shortest path to the goal, if it was reached.
    pub shortest: Option<u64>,
    goal: usize,
    levels: Option<LevelRecord>,
}

impl Reach {
    /// Cubes the search expanded before it could stop: those at distance less than the
    /// shortest length, or the whole component when the goal is unreachable.
    pub fn expanded(&self) -> u64 {
        let levels = match self.shortest {
            Some(length) => length as usize,
            None => self.level_sizes.len(),
        };
        self.level_sizes[..levels].iter().sum()
    }

    /// A shortest path, start first, goal last, when the search kept its levels and the
    /// goal was reached. Traced back from the goal: from a cube at distance `k + 1` the
    /// path steps to its first face neighbour at distance `k`, in the order axis 0 down,
    /// axis 0 up, axis 1 down, ...
    pub fn path_to_goal(&self, frame: &Frame) -> Option<Vec<usize>> {
        let length = self.shortest? as usize;
        let levels = self.levels.as_ref()?;
        // `within` holds the cubes at distance <= k: a face neighbour of a cube at
        // distance k + 1 is at distance k, k + 1 or k + 2, so it is at k when in `within`.
        let mut within = self.reached.clone();
        let mut removed = self.level_sizes.len();
        Some(trace_back(frame, self.goal, length, |k, cube| {
            while removed > k + 1 {
                removed -= 1;
                levels.clear(removed, &mut within);
            }
            within.get(cube)
        }))
    }
}

/// The canonical trace-back: `at_level(k, cube)` tells whether `cube` is at distance `k`.
/// Returns the path from the start (distance 0) to `goal` (distance `length`).
pub fn trace_back(
    frame: &Frame,
    goal: usize,
    length: usize,
    mut at_level: impl FnMut(usize, usize) -> bool,
) -> Vec<usize> {
    let mut path = vec![goal];
    let mut here = goal;
    for k in (0..length).rev() {
        here = (0..frame.dim())
            .flat_map(|axis| [false, true].map(|forward| (axis, forward)))
            .filter_map(|(axis, forward)| frame.step(here, axis, forward))
            .find(|&next| at_level(k, next))
            .expect("a cube at distance k + 1 has a face neighbour at distance k");
        path.push(here);
    }
    path.reverse();
    path
}

/// Breadth-first search from the start by `method`. With `keep_levels` the levels are
/// kept for [`Reach::path_to_goal`]. `interrupt` is polled every few thousand cubes (queue)
/// or once per level (wavefront) and aborts the search with `Err`.
pub fn reach_with<E>(
    scene: &Scene,
    method: Method,
    until: Until,
    keep_levels: bool,
    interrupt: impl FnMut() -> Result<(), E>,
) -> Result<Reach, E> {
    match method {
        Method::Queue => queue::search(scene, until, keep_levels, interrupt),
        Method::Wavefront => wavefront::search(scene, until, keep_levels, interrupt),
    }
}

/// [`reach_with`] by the method [`Method::for_frame`] picks.
pub fn reach<E>(
    scene: &Scene,
    until: Until,
    keep_levels: bool,
    interrupt: impl FnMut() -> Result<(), E>,
) -> Result<Reach, E> {
    let method = Method::for_frame(scene.frame());
    reach_with(scene, method, until, keep_levels, interrupt)
}

/// The start's whole component, without interruption.
pub fn start_component(scene: &Scene) -> Reach {
    match reach::<Infallible>(scene, Until::Exhausted, false, || Ok(())) {
        Ok(reach) => reach,
        Err(never) => match never {},
    }
}
