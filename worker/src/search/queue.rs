//! Level-synchronous BFS with a queue of cube indices. One bitset marks blocked and
//! reached cubes together, so each neighbour costs one test-and-set; only cubes on the
//! frame's outer layer (open boundary) pay for coordinate checks.

use super::{LevelRecord, Reach, Until};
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
    let mut cubes: Vec<u32> = vec![start as u32];
    let mut starts = vec![0usize];
    let mut shortest = (start == goal).then_some(0u64);
    let mut since_poll = 0usize;
    while shortest.is_none() || until == Until::Exhausted {
        let (begin, end) = (starts[starts.len() - 1], cubes.len());
        if begin == end {
            break;
        }
        starts.push(end);
        for i in begin..end {
            let here = cubes[i] as usize;
            let before = cubes.len();
            if scene.on_rim(here) {
                for next in scene.face_neighbours(here) {
                    if closed.insert(next) {
                        cubes.push(next as u32);
                    }
                }
            } else {
                for &s in &steps {
                    if closed.insert(here - s) {
                        cubes.push((here - s) as u32);
                    }
                    if closed.insert(here + s) {
                        cubes.push((here + s) as u32);
                    }
                }
            }
            if shortest.is_none() && cubes[before..].contains(&(goal as u32)) {
                shortest = Some(starts.len() as u64 - 1);
            }
            since_poll += 1;
            if since_poll == 4096 {
                since_poll = 0;
                interrupt()?;
            }
        }
    }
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
