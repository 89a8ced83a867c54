//! Per-run sets and byte maps of frame cubes for the robot, the planner's record and
//! makepath, in buffers pooled per thread. A run touches a few thousand cubes of a frame
//! that may hold millions: a fresh frame-sized bitset or byte map per structure and run
//! costs a memset (or page faults) of the whole frame every time, which dominated
//! makepath's time per move in high dimensions. A pooled buffer comes back with only the
//! entries it wrote zeroed again, so repeated runs on frames of one size (a sweep) pay
//! neither. (Hash sets instead were slower at n = 8 and on long runs; measured in the
//! `makepath_2m` benchmark.)

use std::cell::RefCell;
use std::collections::HashMap;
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
        let reused = T::with_pool(|pool| {
            let at = pool.iter().position(|b| b.len() == len)?;
            Some(pool.swap_remove(at))
        });
        Pooled {
            data: reused.unwrap_or_else(|| vec![T::default(); len]),
            written: Vec::new(),
        }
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

/// A set of cubes of a frame (a bitset in a pooled buffer).
pub struct CubeSet(Pooled<u64>);

impl CubeSet {
    /// An empty set for a frame of `len` cubes.
    pub fn new(len: usize) -> Self {
        CubeSet(Pooled::new(len.div_ceil(64)))
    }

    #[inline]
    pub fn contains(&self, cube: usize) -> bool {
        self.0.get(cube / 64) >> (cube % 64) & 1 == 1
    }

    /// Adds a cube; returns whether it was new.
    #[inline]
    pub fn insert(&mut self, cube: usize) -> bool {
        let (at, bit) = (cube / 64, 1u64 << (cube % 64));
        let word = self.0.get(at);
        self.0.replace(at, word | bit);
        word & bit == 0
    }
}

/// A byte per frame cube, 0 until set (in a pooled buffer).
pub struct CubeBytes(Pooled<u8>);

impl CubeBytes {
    pub fn new(len: usize) -> Self {
        CubeBytes(Pooled::new(len))
    }

    #[inline]
    pub fn get(&self, cube: usize) -> u8 {
        self.0.get(cube)
    }

    /// Sets a cube's byte; returns the previous one.
    #[inline]
    pub fn replace(&mut self, cube: usize, value: u8) -> u8 {
        self.0.replace(cube, value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_and_bytes_answer_like_a_plain_set_and_array() {
        let mut set = CubeSet::new(1000);
        let mut bytes = CubeBytes::new(1000);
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
        let mut set = CubeSet::new(640);
        assert!(set.insert(5) && !set.insert(5) && set.contains(5));
        drop(set);
        assert!(!CubeSet::new(640).contains(5), "a reused set starts empty");
    }
}
