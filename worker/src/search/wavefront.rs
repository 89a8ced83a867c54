//! Bit-parallel BFS: a level is a bitset, and the next level is the union of its shifts
//! by ±stride along each axis, masked by the free cubes not reached yet. Axis 0 moves bits
//! within words, the other axes move them by word offsets plus a bit remainder.
//!
//! Only words between the lowest and the highest non-zero word of a level (widened by the
//! largest stride) are touched. In walled mode the frontier never holds a cube of the
//! frame's outer layer, so no shift leaves the frame or wraps into another row; in open
//! mode a shift from the outer layer would wrap, and each direction masks its targets by
//! the layer a wrapped cube lands on ([`Frame::layer`]).

use super::{LevelRecord, Reach, Until};
use crate::bitset::BitSet;
use crate::frame::Frame;
use crate::scene::Scene;
use tactbench_schemas::Boundary;

/// One direction of the 2n: a shift in bits, and the layer its targets may not be in.
struct Direction {
    shift: isize,
    forbidden: Option<BitSet>,
}

fn directions(frame: &Frame, boundary: Boundary) -> Vec<Direction> {
    let mut out = Vec::with_capacity(2 * frame.dim());
    for axis in 0..frame.dim() {
        let stride = frame.stride(axis) as isize;
        for forward in [false, true] {
            // Moving up from the upper layer wraps onto the lower layer, and vice versa.
            let forbidden = (boundary == Boundary::Open).then(|| frame.layer(axis, !forward));
            let shift = if forward { stride } else { -stride };
            out.push(Direction { shift, forbidden });
        }
    }
    out
}

/// Word range `[lo, hi]` of the non-zero words of a level.
#[derive(Clone, Copy)]
struct Span {
    lo: usize,
    hi: usize,
}

/// See [`super::reach_with`].
pub fn search<E>(
    scene: &Scene,
    until: Until,
    keep_levels: bool,
    mut interrupt: impl FnMut() -> Result<(), E>,
) -> Result<Reach, E> {
    let frame = scene.frame();
    let (start, goal) = (scene.start(), scene.goal());
    let words = scene.blocked().words().len();
    let dirs = directions(frame, scene.boundary());
    let mut open = BitSet::new(frame.len());
    let tail = open.tail_mask();
    for (o, b) in open.words_mut().iter_mut().zip(scene.blocked().words()) {
        *o = !b;
    }
    open.words_mut()[words - 1] &= tail;
    open.set(start, false);
    let mut reached = BitSet::new(frame.len());
    reached.set(start, true);
    // The frontier has one zero guard word at each end: word `i` is `frontier[i + 1]`.
    let mut frontier = vec![0u64; words + 2];
    frontier[start / 64 + 1] = 1 << (start % 64);
    let mut next = vec![0u64; words];
    let mut span = Span {
        lo: start / 64,
        hi: start / 64,
    };
    let mut level_sizes = vec![1u64];
    let mut levels = keep_levels.then(|| vec![vec![(span.lo as u32, 1u64 << (start % 64))]]);
    let mut shortest = (start == goal).then_some(0u64);
    while shortest.is_none() || until == Until::Exhausted {
        interrupt()?;
        let mut targets = Span {
            lo: usize::MAX,
            hi: 0,
        };
        for dir in &dirs {
            let reach = spread(&frontier, span, words, &mut next, dir);
            targets.lo = targets.lo.min(reach.lo);
            targets.hi = targets.hi.max(reach.hi);
        }
        // The new targets cover the old span, so `settle` also clears the old frontier.
        targets.lo = targets.lo.min(span.lo);
        targets.hi = targets.hi.max(span.hi);
        let level = settle(
            &mut frontier,
            &mut next,
            &mut open,
            &mut reached,
            targets,
            keep_levels,
        );
        if level.size == 0 {
            break;
        }
        level_sizes.push(level.size);
        if let Some(levels) = levels.as_mut() {
            levels.push(level.words);
        }
        span = level.span;
        if shortest.is_none() && frontier[goal / 64 + 1] >> (goal % 64) & 1 == 1 {
            shortest = Some(level_sizes.len() as u64 - 1);
        }
    }
    Ok(Reach {
        reached,
        level_sizes,
        shortest,
        goal,
        levels: levels.map(LevelRecord::Words),
    })
}

/// ORs the (guarded) frontier, non-zero within `span`, shifted by `dir` into `next`.
/// Returns the words it wrote.
fn spread(frontier: &[u64], span: Span, words: usize, next: &mut [u64], dir: &Direction) -> Span {
    let q = dir.shift.unsigned_abs() / 64;
    let r = (dir.shift.unsigned_abs() % 64) as u32;
    let carry = usize::from(r != 0);
    let (lo, hi) = if dir.shift > 0 {
        (span.lo + q, (span.hi + q + carry).min(words - 1))
    } else {
        (span.lo.saturating_sub(q + carry), span.hi.saturating_sub(q))
    };
    if lo > hi || (dir.shift < 0 && span.hi < q) || lo >= words {
        return Span {
            lo: span.lo,
            hi: span.hi,
        };
    }
    let out = &mut next[lo..=hi];
    let n = out.len();
    // Guarded index of word `t - q` (shift up) or `t + q` (shift down).
    let (high, low) = if dir.shift > 0 {
        // word t gets (w[t-q] << r) | (w[t-q-1] >> (64-r))
        (
            &frontier[lo - q + 1..lo - q + 1 + n],
            &frontier[lo - q..lo - q + n],
        )
    } else {
        // word t gets (w[t+q] >> r) | (w[t+q+1] << (64-r))
        (
            &frontier[lo + q + 1..lo + q + 1 + n],
            &frontier[lo + q + 2..lo + q + 2 + n],
        )
    };
    let forbidden = dir.forbidden.as_ref().map(|f| &f.words()[lo..=hi]);
    match (dir.shift > 0, r, forbidden) {
        (_, 0, None) => out.iter_mut().zip(high).for_each(|(o, a)| *o |= a),
        (_, 0, Some(f)) => out
            .iter_mut()
            .zip(high)
            .zip(f)
            .for_each(|((o, a), f)| *o |= a & !f),
        (true, r, None) => out
            .iter_mut()
            .zip(high.iter().zip(low))
            .for_each(|(o, (a, b))| *o |= (a << r) | (b >> (64 - r))),
        (true, r, Some(f)) => out
            .iter_mut()
            .zip(high.iter().zip(low))
            .zip(f)
            .for_each(|((o, (a, b)), f)| *o |= ((a << r) | (b >> (64 - r))) & !f),
        (false, r, None) => out
            .iter_mut()
            .zip(high.iter().zip(low))
            .for_each(|(o, (a, b))| *o |= (a >> r) | (b << (64 - r))),
        (false, r, Some(f)) => out
            .iter_mut()
            .zip(high.iter().zip(low))
            .zip(f)
            .for_each(|((o, (a, b)), f)| *o |= ((a >> r) | (b << (64 - r))) & !f),
    }
    Span { lo, hi }
}

/// One settled level.
struct Level {
    size: u64,
    span: Span,
    words: Vec<(u32, u64)>,
}

/// Turns the spread `next` into the new (guarded) frontier: keeps the free unreached
/// cubes, marks them reached and clears `next` over `targets`. The level's non-zero words
/// are returned when `keep` is set.
fn settle(
    frontier: &mut [u64],
    next: &mut [u64],
    open: &mut BitSet,
    reached: &mut BitSet,
    targets: Span,
    keep: bool,
) -> Level {
    let open = &mut open.words_mut()[targets.lo..=targets.hi];
    let reached = &mut reached.words_mut()[targets.lo..=targets.hi];
    let next = &mut next[targets.lo..=targets.hi];
    let frontier = &mut frontier[targets.lo + 1..=targets.hi + 1];
    let mut level = Level {
        size: 0,
        span: Span {
            lo: usize::MAX,
            hi: 0,
        },
        words: Vec::new(),
    };
    for (i, (((n, o), r), f)) in next
        .iter_mut()
        .zip(open.iter_mut())
        .zip(reached.iter_mut())
        .zip(frontier.iter_mut())
        .enumerate()
    {
        let fresh = *n & *o;
        *n = 0;
        *f = fresh;
        if fresh != 0 {
            *o &= !fresh;
            *r |= fresh;
            level.size += u64::from(fresh.count_ones());
            let t = targets.lo + i;
            level.span.lo = level.span.lo.min(t);
            level.span.hi = t;
            if keep {
                level.words.push((t as u32, fresh));
            }
        }
    }
    level
}
