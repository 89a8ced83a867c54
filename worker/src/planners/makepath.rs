//! `makepath` (Hicks & Pettey 1998): walk the line `l`; on hitting an obstacle, search the
//! surface of boundary cubes depth-first until an exit (a free cube of `l` beyond the entry)
//! is found; repeat. The record of sensed and visited cubes persists across searches.
//!
//! # Which neighbours count as boundary cubes (`candidates=known|maybe`)
//! From a cube `p` the robot senses only the cubes within one step of `p`, so for a free
//! face neighbour `q = p ± e_i` it cannot always tell whether `q` is a boundary cube: the
//! blocked cube that would make it one may lie at `q ± e_i (± e_j)`, two steps from `p`.
//! `known` (the default) moves only to neighbours the record proves to be boundary cubes:
//! a blocked cube it has sensed shares an edge or a face with them. The search then enters
//! only boundary cubes (and line cubes), as the paper's does. `maybe` prefers those too,
//! but when none is left it also takes neighbours the record cannot rule out (some of their
//! edge-or-face neighbours are still unknown). Entering such a *probe* senses all its
//! witnesses; if it turns out not to be a boundary cube it is a dead end, and the search
//! backtracks from it without expanding it. The probe moves are counted in
//! `search_moves`, and by the harness in `probe_moves`; S does not cover them.
//!
//! Why `known` loses nothing in 2-D: follow `O`'s boundary with a hand on it (wall
//! following). Each step of that ring of boundary cubes keeps the hand on a cube of `O` or
//! turns around it, so the next cube touches a blocked cube that also touches the current
//! one. The robot sensed that cube from the current one, so the next cube is a known
//! candidate. The search over known candidates therefore reaches at least the ring, which
//! passes every free cube sharing a face with `O` on the entry's side, the exit `l[k+1]`
//! among them (below). This is an argument, not a checked proof. For n ≥ 3 there is no such ring, and the claim rests on the
//! oracle test: `known` agrees with BFS on all of its scenes (n = 2..6, every variant).
//!
//! # Completeness
//! Let `O` be the obstacle (vertex-connected) holding the blocked line cube after the
//! entry, and `k` the last index of `l` inside `O`. If the goal is reachable, `l[k+1]` lies
//! in the same component of the complement of `O` as the entry, and the free cubes sharing
//! an edge or face with `O` on that side form one face-connected set (paper, section 7),
//! so the search meets `l[k+1]` or an earlier exit (with `maybe`, every boundary cube of
//! that set is entered eventually; with `known`, see above). Exits only move forward
//! along `l`, so the run ends. When no candidate is left next to any visited boundary cube, the goal is
//! unreachable (`no_path`).

use super::memory::{IndexMap, Known, Record};
use super::registry::canonical;
use super::{Bound, BoundTerms, Description, Dims, Finish, Knowledge, Param, Planner, RunContext};
use crate::cubeset::CubeSet;
use crate::frame::{Frame, Offset};
use crate::line::line_cubes;
use crate::rng::{self, Rng};
use crate::robot::{Halt, Phase, Robot};
use std::collections::HashMap;
use tactbench_schemas::PlannerSpec;

choices! {
    /// How the robot reaches the next unvisited boundary cube when none is adjacent.
    pub enum Backtrack {
        /// Internal BFS over visited cubes to the nearest one with a candidate (the paper).
        Nearest => "nearest",
        /// Back along the DFS stack; when it is empty, as `Nearest`.
        Tree => "tree",
        /// Back along the DFS stack only: when it is empty the surface search is over (no
        /// jumps). Every backtrack move retraces a search move of the same surface search,
        /// so backtracks ≤ search moves ≤ S, and a finished run has at most 2S + d moves
        /// (docs/findings.md). Not complete: a later surface search cannot cross cubes an
        /// earlier one entered, so it can report `no_path` where the goal is reachable (on
        /// 33 of the oracle's 2,032 scenes). It exists for the bound argument, not for use.
        Stack => "stack",
        /// Back along the whole first-entry tree of the run (the referee's second tree
        /// reading): the robot keeps one trail from the start through every cube it entered
        /// for the first time, line cubes included, and a backtrack steps back to the cube the
        /// current one was first entered from. When no cube left on the trail has a
        /// candidate (the record tells, without a move), the goal is unreachable and the
        /// robot stops where it is. Each trail edge is walked forward once (a line or search move) and
        /// back at most once, so a finished run has at most 2·(line + search) ≤ 2S + 2d moves
        /// (docs/findings.md), and one that reaches the goal at most 2S + d, because the
        /// trail to the goal (at least d edges) is never walked back: 2S + d by construction
        /// on every generated path, 2S + 2d on a `no_path` run.
        Walk => "walk",
    }
}

choices! {
    /// Where the internal BFS of `backtrack=nearest` (and of `tree` once its stack is empty)
    /// takes the robot when several places are equally near. The paper does not say, and on
    /// single scenes it decides the outcome (docs/findings.md).
    pub enum Tie {
        /// To the first visited cube the BFS finds with a candidate next to it; the search
        /// then picks among its candidates by `choice` (tactbench's first reading).
        Frontier => "frontier",
        /// Among the nearest boundary cubes not yet entered (the paper's Step III: "looking
        /// for a boundary cube that it has not visited ... backtracks to it"), the first the
        /// BFS finds (neighbours in axis order: axis 0 down, axis 0 up, ...), entered directly.
        First => "first",
        /// As `First`, the last of them the BFS finds.
        Last => "last",
        /// As `First`, the one nearest the goal (Euclidean), the first found among equals.
        Goal => "goal",
        /// As `First`, one of them by the run's seeded RNG.
        Random => "random",
    }
}

choices! {
    /// Which neighbours the surface search may enter.
    pub enum Candidates {
        /// Only neighbours the record proves to be boundary cubes: no probes.
        Known => "known",
        /// Known boundary cubes first, else neighbours that may be ones (probes).
        Maybe => "maybe",
    }
}

choices! {
    /// How the robot picks among several candidates.
    pub enum Choice {
        /// The one closest to the goal (Euclidean), ties by the run's seeded RNG (paper §8).
        Gradient => "gradient",
        /// The first in axis order: axis 0 down, axis 0 up, axis 1 down, ...
        Ordered => "ordered",
        /// Uniformly at random.
        Random => "random",
    }
}

pub const DESCRIPTION: Description = Description {
    name: "makepath",
    summary: "Hicks & Pettey 1998: line walking plus online DFS over boundary cubes",
    params: &[
        Param {
            key: "backtrack",
            values: Backtrack::NAMES,
            meaning: "how to reach the next unvisited boundary cube: internal BFS to the nearest one (the paper), back along the DFS stack (BFS once it is empty), back along the DFS stack only (the search ends when it is empty: at most 2S + d moves, but it can miss a reachable goal; for the bound argument only), or back along the run's whole first-entry tree, line cubes included (at most 2S + 2d moves by construction)",
        },
        Param {
            key: "choice",
            values: Choice::NAMES,
            meaning: "which candidate to enter: closest to the goal, first in axis order, or at random",
        },
        Param {
            key: "candidates",
            values: Candidates::NAMES,
            meaning: "enter only neighbours proven to be boundary cubes, or also those that may be (probes)",
        },
        Param {
            key: "tie",
            values: Tie::NAMES,
            meaning: "where the internal BFS of backtrack=nearest (and of tree once its stack is empty) goes when several places are equally near: the first visited cube found next to a candidate, then `choice` among its candidates; or, among the nearest boundary cubes not yet entered (the paper's Step III), the first found (neighbours in axis order), the last found, the one nearest the goal, or one by the run's seeded RNG",
        },
    ],
    knowledge: Knowledge::Tactile,
    dims: Dims::Any,
    splits_moves: true,
    may_loop: false,
    bound: Some(Bound {
        formula: "2S + d (the `bound` column)",
        source: "Hicks & Pettey 1998, section 2: \"less than 2S + d\"; reached runs over it: docs/findings.md",
        terms: BoundTerms::TwiceSurfacePlusD,
    }),
};

pub struct Makepath {
    backtrack: Backtrack,
    choice: Choice,
    candidates: Candidates,
    tie: Tie,
}

impl Makepath {
    /// Builds from a spec already checked by the registry.
    pub fn from_spec(spec: &PlannerSpec) -> Self {
        Makepath {
            backtrack: Backtrack::of(&DESCRIPTION, spec, "backtrack"),
            choice: Choice::of(&DESCRIPTION, spec, "choice"),
            candidates: Candidates::of(&DESCRIPTION, spec, "candidates"),
            tie: Tie::of(&DESCRIPTION, spec, "tie"),
        }
    }
}

impl Planner for Makepath {
    fn describe(&self) -> &'static Description {
        &DESCRIPTION
    }

    fn spec(&self) -> String {
        canonical(
            &DESCRIPTION,
            &[
                ("backtrack", self.backtrack.name()),
                ("choice", self.choice.name()),
                ("candidates", self.candidates.name()),
                ("tie", self.tie.name()),
            ],
        )
    }

    fn plan(&self, run: &mut RunContext<'_, '_>) -> Result<Finish, Halt> {
        let mut search = Search::new(self, run.robot, &mut run.rng);
        let result = search.run();
        run.report.memory_cubes = search.record.size();
        run.report.surface_searches = Some(search.surface_searches);
        run.report.seeded_choices = search.seeded_choices;
        result
    }
}

/// The most backtrack moves a run of `backtrack=nearest` (any `tie`, any `choice`,
/// `candidates=known`) can make with `line` line and `search` search moves:
/// `search·line + search(search − 1)/2`. Every backtrack leg is a shortest path through
/// entered cubes, so it is shorter than their number, and it is followed by a search move
/// (the internal BFS ends next to a candidate, or enters it): the leg before the k-th
/// search move is at most `line + k − 1` long. Summed over k = 1..search, that is this
/// bound (docs/findings.md, "A bound that holds").
pub fn nearest_backtrack_limit(line: u64, search: u64) -> u64 {
    search
        .saturating_mul(line)
        .saturating_add(search.saturating_mul(search.saturating_sub(1)) / 2)
}

/// The most moves such a run can make on a scene of `surface` boundary cubes (S) and
/// Manhattan distance `manhattan` (d): line ≤ d, search ≤ S (each search move enters a
/// proven boundary cube for the first time), so moves ≤ d + S + S·d + S(S − 1)/2. A
/// theorem, quadratic in S where the paper claims 2S + d.
pub fn nearest_moves_limit(surface: u64, manhattan: u64) -> u64 {
    manhattan
        .saturating_add(surface)
        .saturating_add(nearest_backtrack_limit(manhattan, surface))
}

/// Whether a cube is a boundary cube, as far as the record tells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Boundaryness {
    Yes,
    Maybe,
    No,
}

/// The state of one makepath run.
struct Search<'p, 'r, 's> {
    planner: &'p Makepath,
    robot: &'r mut Robot<'s>,
    rng: &'p mut Rng,
    frame: &'s Frame,
    record: Record,
    visited: CubeSet,
    line: Vec<usize>,
    line_index: HashMap<usize, usize>,
    /// `backtrack=walk`: the path in the first-entry tree from the start to the robot.
    trail: Vec<usize>,
    near: Vec<Witness>,
    /// Cubes whose boundaryness the record has settled (`Yes` or `No` never change: the
    /// record only grows).
    settled_yes: CubeSet,
    settled_no: CubeSet,
    sides: Vec<i64>,
    goal: Vec<i64>,
    coords: Vec<i64>,
    surface_searches: u64,
    /// Draws from the run's RNG (see [`super::Report::seeded_choices`]).
    seeded_choices: u64,
}

impl<'p, 'r, 's> Search<'p, 'r, 's> {
    fn new(planner: &'p Makepath, robot: &'r mut Robot<'s>, rng: &'p mut Rng) -> Self {
        let frame = robot.frame();
        let goal = frame.coords(robot.goal());
        let (line, line_index) = line_cubes(frame, robot.start(), robot.goal());
        Search {
            planner,
            record: Record::new(frame, robot.outside_is_blocked()),
            visited: CubeSet::new(frame.len()),
            near: frame
                .around()
                .iter()
                .filter(|o| o.nonzero <= 2)
                .map(Witness::new)
                .collect(),
            settled_yes: CubeSet::new(frame.len()),
            settled_no: CubeSet::new(frame.len()),
            sides: frame.sides().iter().map(|&s| i64::from(s)).collect(),
            coords: vec![0; frame.dim()],
            robot,
            rng,
            frame,
            line,
            line_index,
            trail: Vec::new(),
            goal,
            surface_searches: 0,
            seeded_choices: 0,
        }
    }

    fn run(&mut self) -> Result<Finish, Halt> {
        let start = self.robot.position();
        self.visited.insert(start);
        self.trail.push(start);
        let sensed = self.robot.sense_new();
        self.record.absorb(sensed);
        let last = self.line.len() - 1;
        let mut at = 0;
        loop {
            at = self.walk_line(at)?;
            if at == last {
                return Ok(Finish::Reached);
            }
            self.surface_searches += 1;
            match self.surface_search(at)? {
                Some(exit) => at = exit,
                None => return Ok(Finish::NoPath),
            }
        }
    }

    /// Step II: follows `l` from index `at` until its next cube is blocked or the goal is
    /// reached; returns the index reached.
    fn walk_line(&mut self, mut at: usize) -> Result<usize, Halt> {
        while at + 1 < self.line.len() {
            let next = self.line[at + 1];
            match self.record.get(next) {
                Known::Blocked => break,
                Known::Free => self.enter(next, Phase::Line)?,
                Known::Unknown => {
                    return Err(Halt::Bug("the next cube of the line was not sensed".into()))
                }
            }
            at += 1;
        }
        Ok(at)
    }

    /// Step III: the online DFS over boundary cubes from the entry (line index
    /// `entry_at`). Returns the line index of the exit, or `None` when every boundary cube
    /// reachable through the record has been visited.
    fn surface_search(&mut self, entry_at: usize) -> Result<Option<usize>, Halt> {
        if self.planner.backtrack == Backtrack::Walk {
            return self.walk_search(entry_at);
        }
        let mut stack = vec![self.robot.position()];
        loop {
            let here = self.robot.position();
            if let Some(exit) = self.exit_at(here, entry_at) {
                return Ok(Some(exit));
            }
            if let Some(next) = self.enter_a_candidate(here)? {
                if self.planner.backtrack != Backtrack::Nearest
                    && self.boundaryness(next) == Boundaryness::Yes
                {
                    stack.push(next);
                }
                continue;
            }
            if self.planner.backtrack != Backtrack::Nearest && !stack.is_empty() {
                if stack.last() == Some(&here) {
                    stack.pop();
                }
                if let Some(&back) = stack.last() {
                    self.enter(back, Phase::Surface)?;
                }
                continue;
            }
            if self.planner.backtrack == Backtrack::Stack {
                return Ok(None);
            }
            let Some(path) = self.path_to_nearest_frontier()? else {
                return Ok(None);
            };
            for &cube in &path {
                self.enter(cube, Phase::Surface)?;
            }
            stack = vec![self.robot.position()];
        }
    }

    /// Step III under `backtrack=walk`: the DFS goes on over the run's first-entry tree.
    /// A cube with no candidate left is stepped back from to the cube it was first
    /// entered from, whether that is a boundary cube of this search, a line cube, or a
    /// cube of an earlier search; when no cube on the trail has one, `None`.
    fn walk_search(&mut self, entry_at: usize) -> Result<Option<usize>, Halt> {
        loop {
            let here = self.robot.position();
            if let Some(exit) = self.exit_at(here, entry_at) {
                return Ok(Some(exit));
            }
            if self.enter_a_candidate(here)?.is_some() {
                continue;
            }
            if self.trail.last() == Some(&here) {
                self.trail.pop();
            }
            // Stepping back enters only entered cubes, so the record stays as it is and
            // tells now where the walk back will stop: at the nearest trail cube with a
            // candidate. Without one the goal is unreachable, and the robot says so here
            // instead of walking back to the start.
            let Some(depth) = self.nearest_trail_cube_with_candidates() else {
                return Ok(None);
            };
            loop {
                let back = *self.trail.last().expect("the trail holds `depth`");
                self.enter(back, Phase::Surface)?;
                if self.trail.len() == depth + 1 {
                    break;
                }
                self.trail.pop();
            }
        }
    }

    /// The index of the trail's last cube that has a candidate, if any.
    fn nearest_trail_cube_with_candidates(&mut self) -> Option<usize> {
        (0..self.trail.len())
            .rev()
            .find(|&i| !self.candidates(self.trail[i]).is_empty())
    }

    /// A search move from `here` into the candidate `choice` picks; the cube entered, or
    /// `None` when `here` has no candidate.
    fn enter_a_candidate(&mut self, here: usize) -> Result<Option<usize>, Halt> {
        let candidates = self.candidates(here);
        if candidates.is_empty() {
            return Ok(None);
        }
        let next = self.choose(&candidates);
        self.enter(next, Phase::Surface)?;
        Ok(Some(next))
    }

    /// The line index of `cube` when it is an exit: a cube of `l` beyond the entry.
    fn exit_at(&self, cube: usize, entry_at: usize) -> Option<usize> {
        self.line_index
            .get(&cube)
            .copied()
            .filter(|&index| index > entry_at)
    }

    /// Moves into a neighbour; a never-entered cube is sensed and added to the record
    /// (and, under `backtrack=walk`, to the trail).
    fn enter(&mut self, cube: usize, phase: Phase) -> Result<(), Halt> {
        self.robot.step_to(cube, phase)?;
        if self.visited.insert(cube) {
            let sensed = self.robot.sense_new();
            self.record.absorb(sensed);
            if self.planner.backtrack == Backtrack::Walk {
                self.trail.push(cube);
            }
        }
        Ok(())
    }

    /// Whether the record shows `cube` sharing an edge or face with a blocked cube.
    fn boundaryness(&mut self, cube: usize) -> Boundaryness {
        if self.settled_yes.contains(cube) {
            return Boundaryness::Yes;
        }
        if self.settled_no.contains(cube) {
            return Boundaryness::No;
        }
        self.frame.write_coords(cube, &mut self.coords);
        let mut unknown = false;
        for witness in &self.near {
            let index = witness.at(cube, &self.coords, &self.sides);
            match self.record.get_or_outside(index) {
                Known::Blocked => {
                    self.settled_yes.insert(cube);
                    return Boundaryness::Yes;
                }
                Known::Unknown => unknown = true,
                Known::Free => {}
            }
        }
        if unknown {
            Boundaryness::Maybe
        } else {
            self.settled_no.insert(cube);
            Boundaryness::No
        }
    }

    /// Unvisited free face neighbours of a visited boundary cube that are, or may be,
    /// boundary cubes: the known ones if there are any, else the possible ones.
    fn candidates(&mut self, here: usize) -> Vec<usize> {
        if self.boundaryness(here) != Boundaryness::Yes {
            return Vec::new();
        }
        let mut known = Vec::new();
        let mut possible = Vec::new();
        self.frame.write_coords(here, &mut self.coords);
        let neighbours: Vec<usize> = (0..self.frame.dim())
            .flat_map(|axis| [false, true].map(|forward| (axis, forward)))
            .filter_map(|(axis, forward)| {
                let c = self.coords[axis];
                let stride = self.frame.stride(axis);
                match forward {
                    false if c > -1 => Some(here - stride),
                    true if c < self.sides[axis] => Some(here + stride),
                    _ => None,
                }
            })
            .collect();
        for next in neighbours {
            if self.visited.contains(next) || self.record.get(next) != Known::Free {
                continue;
            }
            match self.boundaryness(next) {
                Boundaryness::Yes => known.push(next),
                Boundaryness::Maybe => possible.push(next),
                Boundaryness::No => {}
            }
        }
        if known.is_empty() && self.planner.candidates == Candidates::Maybe {
            possible
        } else {
            known
        }
    }

    fn choose(&mut self, candidates: &[usize]) -> usize {
        match self.planner.choice {
            Choice::Ordered => candidates[0],
            Choice::Random => {
                self.seeded_choices += 1;
                candidates[rng::below(self.rng, candidates.len() as u64) as usize]
            }
            Choice::Gradient => {
                let distances: Vec<i64> = candidates
                    .iter()
                    .map(|&c| self.squared_distance_to_goal(c))
                    .collect();
                let best = *distances.iter().min().expect("candidates are not empty");
                let tied: Vec<usize> = candidates
                    .iter()
                    .zip(&distances)
                    .filter(|(_, &d)| d == best)
                    .map(|(&c, _)| c)
                    .collect();
                if tied.len() == 1 {
                    tied[0]
                } else {
                    self.seeded_choices += 1;
                    tied[rng::below(self.rng, tied.len() as u64) as usize]
                }
            }
        }
    }

    fn squared_distance_to_goal(&mut self, cube: usize) -> i64 {
        self.frame.write_coords(cube, &mut self.coords);
        self.coords
            .iter()
            .zip(&self.goal)
            .map(|(a, b)| (a - b) * (a - b))
            .sum()
    }

    /// Internal BFS over visited cubes from the robot's cube to the nearest place to go
    /// on from (see [`Tie`]). Returns the path (without the current cube), or `None` when
    /// there is none.
    fn path_to_nearest_frontier(&mut self) -> Result<Option<Vec<usize>>, Halt> {
        let here = self.robot.position();
        let mut parent: IndexMap<usize> = IndexMap::default();
        parent.insert(here, here);
        let mut layer = vec![here];
        let mut popped = 0u64;
        while !layer.is_empty() {
            // The nearest boundary cubes not yet entered, each with the visited cube it
            // was found from, in the order the BFS finds them.
            let mut targets: Vec<(usize, usize)> = Vec::new();
            for &cube in &layer {
                popped += 1;
                if popped.is_multiple_of(1024) {
                    self.robot.check_clock()?;
                }
                let candidates = self.candidates(cube);
                if candidates.is_empty() {
                    continue;
                }
                if self.planner.tie == Tie::Frontier {
                    return Ok(Some(unwind(&parent, here, cube)));
                }
                for candidate in candidates {
                    if !targets.iter().any(|&(t, _)| t == candidate) {
                        targets.push((candidate, cube));
                    }
                }
            }
            if !targets.is_empty() {
                let (target, from) = self.break_tie(&targets);
                let mut path = unwind(&parent, here, from);
                path.push(target);
                return Ok(Some(path));
            }
            layer = self.next_layer(&layer, &mut parent);
        }
        Ok(None)
    }

    /// The visited cubes one step beyond `layer` not seen yet, in the order the BFS
    /// finds them (each cube's neighbours in axis order).
    fn next_layer(&self, layer: &[usize], parent: &mut IndexMap<usize>) -> Vec<usize> {
        let mut next_layer = Vec::new();
        for &cube in layer {
            for axis in 0..self.frame.dim() {
                for forward in [false, true] {
                    let Some(next) = self.frame.step(cube, axis, forward) else {
                        continue;
                    };
                    if self.visited.contains(next) && !parent.contains_key(&next) {
                        parent.insert(next, cube);
                        next_layer.push(next);
                    }
                }
            }
        }
        next_layer
    }

    /// One of several equally near targets (in the order the BFS found them).
    fn break_tie(&mut self, targets: &[(usize, usize)]) -> (usize, usize) {
        match self.planner.tie {
            Tie::Frontier | Tie::First => targets[0],
            Tie::Last => targets[targets.len() - 1],
            Tie::Goal => {
                let mut best = targets[0];
                let mut best_distance = self.squared_distance_to_goal(best.0);
                for &target in &targets[1..] {
                    let distance = self.squared_distance_to_goal(target.0);
                    if distance < best_distance {
                        (best, best_distance) = (target, distance);
                    }
                }
                best
            }
            Tie::Random => {
                self.seeded_choices += 1;
                targets[rng::below(self.rng, targets.len() as u64) as usize]
            }
        }
    }
}

/// A cube within one edge or face of another: the index step and the (at most two) axes
/// it moves along, for a bounds check without division.
struct Witness {
    step: isize,
    moves: [(usize, i64); 2],
    count: usize,
}

impl Witness {
    fn new(offset: &Offset) -> Self {
        let mut moves = [(0usize, 0i64); 2];
        let mut count = 0;
        for (axis, &d) in offset.delta.iter().enumerate() {
            if d != 0 {
                moves[count] = (axis, i64::from(d));
                count += 1;
            }
        }
        Witness {
            step: offset.step,
            moves,
            count,
        }
    }

    /// The witness of the cube at `index` (box coordinates `coords`), or `None` beyond
    /// the frame.
    #[inline]
    fn at(&self, index: usize, coords: &[i64], sides: &[i64]) -> Option<usize> {
        self.moves[..self.count]
            .iter()
            .all(|&(axis, d)| {
                let c = coords[axis] + d;
                c >= -1 && c <= sides[axis]
            })
            .then(|| index.wrapping_add_signed(self.step))
    }
}

/// The path from `from` (excluded) to `to` (included) in a BFS parent map.
fn unwind(parent: &IndexMap<usize>, from: usize, to: usize) -> Vec<usize> {
    let mut path = vec![to];
    let mut at = to;
    while parent[&at] != from {
        at = parent[&at];
        path.push(at);
    }
    if to == from {
        path.clear();
    }
    path.reverse();
    path
}
