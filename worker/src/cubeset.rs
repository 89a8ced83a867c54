//! Sets of frame cubes for per-run planner and robot state, dense or sparse by frame
//! size and dimension. A run touches a few thousand cubes; on frames of millions of
//! cubes a bitset (or byte map) per structure costs its page faults on every run
//! (measured: makepath at n = 6 and 7 on 2M-cell boxes took 27 and 108 µs per move dense,
//! 8.5 and 24 µs sparse), so large frames use hash sets keyed by cube index instead,
//! except at n ≥ 8 where each sense covers so much of the frame that dense wins, and a
//! sparse structure turns dense once it holds [`PROMOTE_AT`] cubes (long runs). Both
//! kinds answer exactly alike.

use crate::bitset::BitSet;
use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

/// Frames with at most this many cubes use dense structures.
pub const DENSE_LIMIT: usize = 1 << 22;

/// From this dimension on, dense structures win whatever the frame size: a sense reports
/// up to 3^n − 1 cubes, so a run touches a large part of any frame of the sizes allowed
/// (measured at n = 8, side 6: 100 against 255 µs per makepath move).
pub const DENSE_FROM_DIM: usize = 8;

/// Whether per-run structures for a frame of `len` cubes in `dim` dimensions are dense.
pub fn dense(len: usize, dim: usize) -> bool {
    len <= DENSE_LIMIT || dim >= DENSE_FROM_DIM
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

/// A hash set of cube indices.
pub type IndexSet = HashSet<usize, BuildHasherDefault<IndexHasher>>;

/// A sparse structure with more entries than this turns dense: a long run touches so
/// many cubes that hashing costs more than the pages (a 1,000,000-move makepath run at
/// n = 7 took 26.5 s sparse throughout, 5.8 s dense).
pub const PROMOTE_AT: usize = 1 << 15;

/// A set of cubes of a frame.
pub enum CubeSet {
    Dense(BitSet),
    Sparse(IndexSet, usize),
}

impl CubeSet {
    /// An empty set for a frame of `len` cubes in `dim` dimensions.
    pub fn new(len: usize, dim: usize) -> Self {
        if dense(len, dim) {
            CubeSet::Dense(BitSet::new(len))
        } else {
            CubeSet::Sparse(IndexSet::default(), len)
        }
    }

    #[inline]
    pub fn contains(&self, cube: usize) -> bool {
        match self {
            CubeSet::Dense(bits) => bits.get(cube),
            CubeSet::Sparse(set, _) => set.contains(&cube),
        }
    }

    /// Adds a cube; returns whether it was new.
    #[inline]
    pub fn insert(&mut self, cube: usize) -> bool {
        match self {
            CubeSet::Dense(bits) => bits.insert(cube),
            CubeSet::Sparse(set, len) => {
                let new = set.insert(cube);
                if set.len() > PROMOTE_AT {
                    let mut bits = BitSet::new(*len);
                    set.iter().for_each(|&c| bits.set(c, true));
                    *self = CubeSet::Dense(bits);
                }
                new
            }
        }
    }
}

/// A byte per frame cube (0 until set), dense or sparse like [`CubeSet`].
pub enum CubeBytes {
    Dense(Vec<u8>),
    Sparse(IndexMap<u8>, usize),
}

impl CubeBytes {
    pub fn new(len: usize, dim: usize) -> Self {
        if dense(len, dim) {
            CubeBytes::Dense(vec![0; len])
        } else {
            CubeBytes::Sparse(IndexMap::default(), len)
        }
    }

    #[inline]
    pub fn get(&self, cube: usize) -> u8 {
        match self {
            CubeBytes::Dense(bytes) => bytes[cube],
            CubeBytes::Sparse(map, _) => map.get(&cube).copied().unwrap_or(0),
        }
    }

    /// Sets a cube's byte; returns the previous one.
    #[inline]
    pub fn replace(&mut self, cube: usize, value: u8) -> u8 {
        match self {
            CubeBytes::Dense(bytes) => std::mem::replace(&mut bytes[cube], value),
            CubeBytes::Sparse(map, len) => {
                let old = map.insert(cube, value).unwrap_or(0);
                if map.len() > PROMOTE_AT {
                    let mut bytes = vec![0; *len];
                    map.iter().for_each(|(&c, &v)| bytes[c] = v);
                    *self = CubeBytes::Dense(bytes);
                }
                old
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_and_sparse_answer_alike() {
        let mut dense = (
            CubeSet::Dense(BitSet::new(1000)),
            CubeBytes::Dense(vec![0; 1000]),
        );
        let mut sparse = (
            CubeSet::Sparse(IndexSet::default(), 1000),
            CubeBytes::Sparse(IndexMap::default(), 1000),
        );
        for (i, cube) in [3usize, 999, 3, 0, 512, 999].into_iter().enumerate() {
            assert_eq!(dense.0.insert(cube), sparse.0.insert(cube), "{cube}");
            let value = (i % 3) as u8;
            assert_eq!(dense.1.replace(cube, value), sparse.1.replace(cube, value));
        }
        for cube in 0..1000 {
            assert_eq!(dense.0.contains(cube), sparse.0.contains(cube), "{cube}");
            assert_eq!(dense.1.get(cube), sparse.1.get(cube), "{cube}");
        }
        assert!(matches!(
            CubeSet::new(DENSE_LIMIT + 1, 6),
            CubeSet::Sparse(..)
        ));
        assert!(matches!(
            CubeSet::new(DENSE_LIMIT + 1, 8),
            CubeSet::Dense(_)
        ));
        assert!(matches!(
            CubeBytes::new(DENSE_LIMIT, 6),
            CubeBytes::Dense(_)
        ));
    }

    #[test]
    fn a_sparse_set_turns_dense_when_it_grows_and_keeps_its_contents() {
        let len = 4 * PROMOTE_AT;
        let mut set = CubeSet::Sparse(IndexSet::default(), len);
        let mut bytes = CubeBytes::Sparse(IndexMap::default(), len);
        for cube in (0..len).step_by(3) {
            assert!(set.insert(cube));
            assert_eq!(bytes.replace(cube, 2), 0);
        }
        assert!(matches!(set, CubeSet::Dense(_)) && matches!(bytes, CubeBytes::Dense(_)));
        for cube in 0..len {
            assert_eq!(set.contains(cube), cube % 3 == 0, "{cube}");
            assert_eq!(bytes.get(cube), if cube % 3 == 0 { 2 } else { 0 }, "{cube}");
        }
    }
}
