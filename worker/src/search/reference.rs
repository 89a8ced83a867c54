//! The first BFS of tactbench, kept as the reference that the faster searches of
//! [`super`] are checked against (property tests) and measured against (benchmarks): a
//! queue of cube indices with a parent per frame cube.

use crate::scene::Scene;

/// Marks a cube the search has not reached.
pub const UNSEEN: u32 = u32::MAX;

/// The BFS tree from the start: parent of every reached cube (`UNSEEN` elsewhere; the
/// start is its own parent).
pub struct BfsTree {
    pub parent: Vec<u32>,
    /// Cubes taken off the queue.
    pub expanded: u64,
    /// Whether the goal was reached.
    pub found: bool,
}

impl BfsTree {
    /// Whether a cube is in the start's free component (complete when searched without
    /// stopping at the goal).
    pub fn reached(&self, index: usize) -> bool {
        self.parent[index] != UNSEEN
    }

    /// The path from start to `target`, both included, if `target` was reached.
    pub fn path_to(&self, target: usize) -> Option<Vec<usize>> {
        if !self.reached(target) {
            return None;
        }
        let mut path = vec![target];
        let mut at = target;
        while self.parent[at] as usize != at {
            at = self.parent[at] as usize;
            path.push(at);
        }
        path.reverse();
        Some(path)
    }
}

/// Breadth-first search from the start over free cubes of the frame. With `stop_at_goal`
/// it ends as soon as the goal is discovered; otherwise it covers the start's component.
/// `interrupt` is polled every few thousand expansions and aborts the search with `Err`.
pub fn breadth_first<E>(
    scene: &Scene,
    stop_at_goal: bool,
    mut interrupt: impl FnMut() -> Result<(), E>,
) -> Result<BfsTree, E> {
    let frame = scene.frame();
    let mut parent = vec![UNSEEN; frame.len()];
    let start = scene.start();
    let goal = scene.goal();
    parent[start] = start as u32;
    let mut queue: Vec<u32> = vec![start as u32];
    let mut head = 0;
    let mut found = start == goal;
    let strides: Vec<usize> = (0..frame.dim()).map(|a| frame.stride(a)).collect();
    let mut neighbours = Vec::with_capacity(2 * strides.len());
    while head < queue.len() && !(found && stop_at_goal) {
        let here = queue[head] as usize;
        head += 1;
        if head % 4096 == 0 {
            interrupt()?;
        }
        neighbours.clear();
        if scene.on_rim(here) {
            neighbours.extend(scene.face_neighbours(here));
        } else {
            for &s in &strides {
                neighbours.push(here - s);
                neighbours.push(here + s);
            }
        }
        for &next in &neighbours {
            if parent[next] == UNSEEN && !scene.is_blocked(next) {
                parent[next] = here as u32;
                queue.push(next as u32);
                if next == goal {
                    found = true;
                }
            }
        }
    }
    Ok(BfsTree {
        parent,
        expanded: head as u64,
        found,
    })
}
