//! Building blocks of sensor-based planners' memory: the record of sensed cubes and a
//! fast hash map for sparse per-run searches.

use crate::frame::Frame;
use crate::robot::Sensed;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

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
    state: Vec<u8>,
    known: u64,
    outside_blocked: bool,
}

const UNKNOWN: u8 = 0;
const FREE: u8 = 1;
const BLOCKED: u8 = 2;

impl Record {
    pub fn new(frame: &Frame, outside_blocked: bool) -> Self {
        Record {
            state: vec![UNKNOWN; frame.len()],
            known: 0,
            outside_blocked,
        }
    }

    /// Adds what the robot just sensed.
    pub fn absorb(&mut self, sensed: &[Sensed]) {
        for s in sensed {
            let cell = &mut self.state[s.index];
            if *cell == UNKNOWN {
                self.known += 1;
            }
            *cell = if s.blocked { BLOCKED } else { FREE };
        }
    }

    /// What is known of a frame cube.
    #[inline]
    pub fn get(&self, index: usize) -> Known {
        match self.state[index] {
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

/// Multiply-shift hasher for `usize` keys (cube indices): deterministic and fast.
#[derive(Default)]
pub struct IndexHasher(u64);

impl Hasher for IndexHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x100_0000_01B3);
        }
    }

    fn write_usize(&mut self, value: usize) {
        self.0 = (value as u64 ^ self.0).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

/// A hash map keyed by cube index.
pub type IndexMap<V> = HashMap<usize, V, BuildHasherDefault<IndexHasher>>;
