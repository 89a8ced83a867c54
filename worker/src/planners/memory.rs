//! Building blocks of sensor-based planners' memory: the record of sensed cubes (in a
//! pooled buffer, see [`crate::cubeset`]) and the hash map for sparse per-run searches.

use crate::cubeset::CubeBytes;
use crate::frame::Frame;
use crate::robot::Sensed;

/// What the planner knows about one cube.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Known {
    Unknown,
    Free,
    Blocked,
}

/// The paper's record *Cubes*: every cube the robot has sensed and whether it is free.
/// Cubes beyond the frame follow the boundary rule, which the planner knows.
pub struct Record {
    state: CubeBytes,
    known: u64,
    outside_blocked: bool,
}

const UNKNOWN: u8 = 0;
const FREE: u8 = 1;
const BLOCKED: u8 = 2;

impl Record {
    pub fn new(frame: &Frame, outside_blocked: bool) -> Self {
        Record {
            state: CubeBytes::new(frame.len()),
            known: 0,
            outside_blocked,
        }
    }

    /// Adds what the robot just sensed.
    pub fn absorb(&mut self, sensed: &[Sensed]) {
        for s in sensed {
            let value = if s.blocked { BLOCKED } else { FREE };
            if self.state.replace(s.index, value) == UNKNOWN {
                self.known += 1;
            }
        }
    }

    /// What is known of a frame cube.
    #[inline]
    pub fn get(&self, index: usize) -> Known {
        match self.state.get(index) {
            FREE => Known::Free,
            BLOCKED => Known::Blocked,
            _ => Known::Unknown,
        }
    }

    /// What is known of a cube that may lie beyond the frame (`None`).
    #[inline]
    pub fn get_or_outside(&self, index: Option<usize>) -> Known {
        match index {
            Some(i) => self.get(i),
            None if self.outside_blocked => Known::Blocked,
            None => Known::Free,
        }
    }

    /// Number of cubes in the record.
    pub fn size(&self) -> u64 {
        self.known
    }
}

pub use crate::cubeset::IndexMap;
