//! Level-synchronous BFS with a queue of cube indices. One bitset marks blocked and
//! reached cubes together, so each neighbour costs one test-and-set; only cubes on the
//! frame's outer layer (open boundary) pay for coordinate checks.

use super::{LevelRecord, Reach, Until};
use crate::bitset::BitSet;
use crate::scene::Scene;

/// See [`super::reach_with`].
pub fn search<E>(
    scene: &Scene,
    until: Until,
    keep_levels: bool,
    mut interrupt: impl FnMut() -> Result<(), E>,
) -> Result<Reach, E> {
    let frame = scene.frame();
    let (start, goal) = (scene.start(), scene.goal());
    let mut closed = scene.blocked().clone();
    closed.set(start, true);
    let steps: Vec<usize> = (0..frame.dim()).map(|a| frame.stride(a)).collect();
    let free = (frame.len() as u64 - scene.blocked().count_ones()) as usize;
    // Every free cube is queued at most once; the slack lets `Queue::offer` write one
    // slot past the last queued cube without a branch.
    let mut queue = Queue {
        cubes: vec![0u32; free + 2 * frame.dim() + 1],
        len: 1,
    };
    queue.cubes[0] = start as u32;
    let mut starts = vec![0usize];
    let mut shortest = (start == goal).then_some(0u64);
    // In walled mode the outer layer is blocked, so no queued cube is on it.
    let check_rim = !scene.outside_is_blocked();
    let mut since_poll = 0usize;
    while shortest.is_none() || until == Until::Exhausted {
        let (begin, end) = (starts[starts.len() - 1], queue.len);
        if begin == end {
            break;
        }
        starts.push(end);
        for i in begin..end {
            let here = queue.cubes[i] as usize;
            if check_rim && scene.on_rim(here) {
                for next in scene.face_neighbours(here) {
                    queue.offer(next, &mut closed);
                }
            } else {
                match steps.len() {
                    1 => queue.expand::<1>(here, &steps, &mut closed),
                    2 => queue.expand::<2>(here, &steps, &mut closed),
                    3 => queue.expand::<3>(here, &steps, &mut closed),
                    _ => queue.expand_any(here, &steps, &mut closed),
                }
            }
            since_poll += 1;
            if since_poll == 4096 {
                since_poll = 0;
                interrupt()?;
            }
        }
        if shortest.is_none() && closed.get(goal) && !scene.is_blocked(goal) {
            shortest = Some(starts.len() as u64 - 1);
        }
    }
    let mut cubes = queue.cubes;
    cubes.truncate(queue.len);
    if starts[starts.len() - 1] != cubes.len() {
        starts.push(cubes.len());
    }
    let level_sizes = starts.windows(2).map(|w| (w[1] - w[0]) as u64).collect();
    let mut reached = closed;
    let free = scene.blocked().words();
    for (word, blocked) in reached.words_mut().iter_mut().zip(free) {
        *word &= !blocked;
    }
    Ok(Reach {
        reached,
        level_sizes,
        shortest,
        goal,
        levels: keep_levels.then_some(LevelRecord::Cubes { cubes, starts }),
    })
}

/// The queue of discovered cubes, in discovery order.
struct Queue {
    cubes: Vec<u32>,
    len: usize,
}

impl Queue {
    /// Queues `cube` unless it is closed, and closes it. Branch-free: the slot is
    /// written either way and kept only when the cube was open.
    #[inline]
    fn offer(&mut self, cube: usize, closed: &mut BitSet) {
        let word = &mut closed.words_mut()[cube >> 6];
        let mask = 1u64 << (cube & 63);
        let open = (*word & mask == 0) as usize;
        *word |= mask;
        self.cubes[self.len] = cube as u32;
        self.len += open;
    }

    /// Queues the open face neighbours of a cube off the outer layer (dimension `N`
    /// known at compile time, so the loop unrolls).
    #[inline]
    fn expand<const N: usize>(&mut self, here: usize, steps: &[usize], closed: &mut BitSet) {
        let steps: &[usize; N] = steps.try_into().expect("one stride per axis");
        for &s in steps {
            self.offer(here - s, closed);
            self.offer(here + s, closed);
        }
    }

    fn expand_any(&mut self, here: usize, steps: &[usize], closed: &mut BitSet) {
        for &s in steps {
            self.offer(here - s, closed);
            self.offer(here + s, closed);
        }
    }
}
