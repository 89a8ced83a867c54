//! Per-run sets and byte maps of frame cubes for the robot, the planner's record and
//! makepath, in buffers pooled per thread. A run touches a few thousand cubes of a frame
//! that may hold millions: a fresh frame-sized bitset or byte map per structure and run
//! costs a memset (or page faults) of the whole frame every time, which dominated
//! makepath's time per move in high dimensions. A pooled buffer comes back with only the
//! entries it wrote zeroed again, so repeated runs on frames of one size (a sweep) pay
//! neither. A thread with no buffer of the size yet starts a run on a frame of over 4M
//! cubes (n ≤ 7) with hash sets instead, which turn dense if they grow and, when dropped,
//! leave a fresh (untouched, so free) buffer in the pool for the next run.

use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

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

/// Zeroed buffers kept per thread for the next runs: at most this many of each kind...
const POOLED: usize = 8;
/// ...and at most this many bytes of each kind (the newest are kept).
const POOLED_BYTES: usize = 64 << 20;

thread_local! {
    static WORDS: RefCell<Vec<Vec<u64>>> = const { RefCell::new(Vec::new()) };
    static BYTES: RefCell<Vec<Vec<u8>>> = const { RefCell::new(Vec::new()) };
}

/// Element types with a per-thread pool of zeroed buffers.
pub trait Poolable: Copy + Default + PartialEq + 'static {
    fn with_pool<R>(f: impl FnOnce(&mut Vec<Vec<Self>>) -> R) -> R;
}

impl Poolable for u64 {
    fn with_pool<R>(f: impl FnOnce(&mut Vec<Vec<u64>>) -> R) -> R {
        WORDS.with(|pool| f(&mut pool.borrow_mut()))
    }
}

impl Poolable for u8 {
    fn with_pool<R>(f: impl FnOnce(&mut Vec<Vec<u8>>) -> R) -> R {
        BYTES.with(|pool| f(&mut pool.borrow_mut()))
    }
}

/// A zeroed buffer taken from this thread's pool (or allocated), given back when dropped
/// with only the entries it wrote zeroed again: repeated runs on frames of one size pay
/// neither an allocation nor a memset of the whole frame (measured: the memset was a
/// third of makepath's time at n = 8, side 6).
pub struct Pooled<T: Poolable> {
    data: Vec<T>,
    written: Vec<usize>,
}

impl<T: Poolable> Pooled<T> {
    pub fn new(len: usize) -> Self {
        Self::reused(len).unwrap_or_else(|| Pooled {
            data: vec![T::default(); len],
            written: Vec::new(),
        })
    }

    /// A buffer of `len` from this thread's pool, if it has one.
    pub fn reused(len: usize) -> Option<Self> {
        let data = T::with_pool(|pool| {
            let at = pool.iter().position(|b| b.len() == len)?;
            Some(pool.swap_remove(at))
        })?;
        Some(Pooled {
            data,
            written: Vec::new(),
        })
    }

    /// Puts a fresh zeroed buffer of `len` in this thread's pool (untouched memory: its
    /// pages cost nothing until a later run writes them).
    pub fn donate(len: usize) {
        drop(Pooled {
            data: vec![T::default(); len],
            written: Vec::new(),
        });
    }

    #[inline]
    pub fn get(&self, index: usize) -> T {
        self.data[index]
    }

    /// Sets an entry; returns the previous value.
    #[inline]
    pub fn replace(&mut self, index: usize, value: T) -> T {
        let old = std::mem::replace(&mut self.data[index], value);
        if old == T::default() && value != T::default() {
            self.written.push(index);
        }
        old
    }
}

impl<T: Poolable> Drop for Pooled<T> {
    fn drop(&mut self) {
        for &index in &self.written {
            self.data[index] = T::default();
        }
        let data = std::mem::take(&mut self.data);
        T::with_pool(|pool| {
            pool.push(data);
            let size = |b: &Vec<T>| b.len() * std::mem::size_of::<T>();
            while pool.len() > POOLED || pool.iter().map(size).sum::<usize>() > POOLED_BYTES {
                pool.remove(0);
            }
        });
    }
}

/// Frames with more cubes than this, below [`DENSE_FROM_DIM`] dimensions, start a run
/// with hash sets when this thread has no pooled buffer for them yet: a fresh frame-sized
/// buffer costs its page faults (cold single runs at n = 6 and 7 took 29 and 108 µs per
/// makepath move dense, 10 and 25 µs sparse).
pub const DENSE_LIMIT: usize = 1 << 22;
/// From this dimension on, dense wins even cold (each sense covers much of the frame).
pub const DENSE_FROM_DIM: usize = 8;
/// A sparse structure with more entries than this turns dense (long runs).
pub const PROMOTE_AT: usize = 1 << 15;

fn start_sparse(len: usize, dim: usize) -> bool {
    len > DENSE_LIMIT && dim < DENSE_FROM_DIM
}

/// A set of cubes of a frame: a bitset in a pooled buffer, or (cold, on large frames) a
/// hash set that gives the pool a buffer for the next run when dropped.
pub enum CubeSet {
    Dense(Pooled<u64>),
    Sparse(IndexSet, usize),
}

impl CubeSet {
    /// An empty set for a frame of `len` cubes in `dim` dimensions.
    pub fn new(len: usize, dim: usize) -> Self {
        let words = len.div_ceil(64);
        match Pooled::reused(words) {
            Some(buffer) => CubeSet::Dense(buffer),
            None if start_sparse(len, dim) => CubeSet::Sparse(IndexSet::default(), len),
            None => CubeSet::Dense(Pooled::new(words)),
        }
    }

    #[inline]
    pub fn contains(&self, cube: usize) -> bool {
        match self {
            CubeSet::Dense(words) => words.get(cube / 64) >> (cube % 64) & 1 == 1,
            CubeSet::Sparse(set, _) => set.contains(&cube),
        }
    }

    /// Adds a cube; returns whether it was new.
    #[inline]
    pub fn insert(&mut self, cube: usize) -> bool {
        match self {
            CubeSet::Dense(words) => {
                let (at, bit) = (cube / 64, 1u64 << (cube % 64));
                let word = words.get(at);
                words.replace(at, word | bit);
                word & bit == 0
            }
            CubeSet::Sparse(set, len) => {
                let new = set.insert(cube);
                if set.len() > PROMOTE_AT {
                    let cubes: Vec<usize> = set.drain().collect();
                    let mut dense = CubeSet::Dense(Pooled::new(len.div_ceil(64)));
                    cubes.into_iter().for_each(|c| {
                        dense.insert(c);
                    });
                    *self = dense;
                }
                new
            }
        }
    }
}

impl Drop for CubeSet {
    fn drop(&mut self) {
        if let CubeSet::Sparse(_, len) = self {
            Pooled::<u64>::donate(len.div_ceil(64));
        }
    }
}

/// A byte per frame cube, 0 until set: pooled, or sparse like [`CubeSet`].
pub enum CubeBytes {
    Dense(Pooled<u8>),
    Sparse(IndexMap<u8>, usize),
}

impl CubeBytes {
    pub fn new(len: usize, dim: usize) -> Self {
        match Pooled::reused(len) {
            Some(buffer) => CubeBytes::Dense(buffer),
            None if start_sparse(len, dim) => CubeBytes::Sparse(IndexMap::default(), len),
            None => CubeBytes::Dense(Pooled::new(len)),
        }
    }

    #[inline]
    pub fn get(&self, cube: usize) -> u8 {
        match self {
            CubeBytes::Dense(bytes) => bytes.get(cube),
            CubeBytes::Sparse(map, _) => map.get(&cube).copied().unwrap_or(0),
        }
    }

    /// Sets a cube's byte; returns the previous one.
    #[inline]
    pub fn replace(&mut self, cube: usize, value: u8) -> u8 {
        match self {
            CubeBytes::Dense(bytes) => bytes.replace(cube, value),
            CubeBytes::Sparse(map, len) => {
                let old = map.insert(cube, value).unwrap_or(0);
                if map.len() > PROMOTE_AT {
                    let mut bytes = Pooled::new(*len);
                    map.drain().for_each(|(c, v)| {
                        bytes.replace(c, v);
                    });
                    *self = CubeBytes::Dense(bytes);
                }
                old
            }
        }
    }
}

impl Drop for CubeBytes {
    fn drop(&mut self) {
        if let CubeBytes::Sparse(_, len) = self {
            Pooled::<u8>::donate(*len);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_and_bytes_answer_like_a_plain_set_and_array() {
        let mut set = CubeSet::new(1000, 2);
        let mut bytes = CubeBytes::new(1000, 2);
        let mut plain = vec![0u8; 1000];
        for (i, cube) in [3usize, 999, 3, 0, 512, 999, 64, 63]
            .into_iter()
            .enumerate()
        {
            assert_eq!(set.insert(cube), plain[cube] == 0, "{cube}");
            let value = (i % 3) as u8 + 1;
            assert_eq!(bytes.replace(cube, value), plain[cube]);
            plain[cube] = value;
        }
        for (cube, &value) in plain.iter().enumerate() {
            assert_eq!(set.contains(cube), value != 0, "{cube}");
            assert_eq!(bytes.get(cube), value, "{cube}");
        }
    }

    #[test]
    fn pooled_buffers_come_back_zeroed() {
        let len = 12_345;
        {
            let mut first = Pooled::<u8>::new(len);
            for i in (0..len).step_by(7) {
                first.replace(i, 3);
            }
        }
        let again = Pooled::<u8>::new(len);
        assert!(
            (0..len).all(|i| again.get(i) == 0),
            "a reused buffer is all zero"
        );
        let mut set = CubeSet::new(640, 2);
        assert!(set.insert(5) && !set.insert(5) && set.contains(5));
        drop(set);
        assert!(
            !CubeSet::new(640, 2).contains(5),
            "a reused set starts empty"
        );
    }

    #[test]
    fn a_cold_large_frame_starts_sparse_turns_dense_and_leaves_a_buffer() {
        let len = DENSE_LIMIT + 64;
        let mut set = CubeSet::new(len, 6);
        assert!(matches!(set, CubeSet::Sparse(..)), "no pooled buffer yet");
        for cube in (0..len).step_by(len / (2 * PROMOTE_AT)) {
            assert!(set.insert(cube));
        }
        assert!(matches!(set, CubeSet::Dense(_)), "promoted when it grew");
        assert!(set.contains(0) && !set.contains(1));
        drop(set);
        let again = CubeSet::new(len, 6);
        assert!(
            matches!(again, CubeSet::Dense(_)),
            "the next run reuses the buffer"
        );
        assert!(!again.contains(0), "and starts empty");
        drop(again);
        let bytes = CubeBytes::new(len + 1, 7);
        assert!(matches!(bytes, CubeBytes::Sparse(..)));
        drop(bytes);
        assert!(
            matches!(CubeBytes::new(len + 1, 7), CubeBytes::Dense(_)),
            "donated"
        );
    }
}
