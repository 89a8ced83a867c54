//! Checks shared by the worker's integration tests: every run against the BFS oracle and
//! every path cube by cube.

use tactbench_schemas::{Boundary, Generator, SceneSpec, Status};
use tactbench_worker::planners::{makepath, planner_from_spec, Planner};
use tactbench_worker::robot::Limits;
use tactbench_worker::run::{run_spec, JobKey, RunOutput, SceneRun};
use tactbench_worker::scene::Scene;

/// Every planner variant the oracle tests run.
pub const ALL_SPECS: &[&str] = &[
    "bfs",
    "makepath",
    "makepath:choice=ordered",
    "makepath:choice=random",
    "makepath:backtrack=tree",
    "makepath:backtrack=tree,choice=ordered",
    "makepath:backtrack=tree,choice=random",
    "makepath:candidates=maybe",
    "makepath:candidates=maybe,choice=ordered",
    "makepath:backtrack=tree,candidates=maybe",
    "makepath:backtrack=walk",
    "makepath:backtrack=walk,choice=random,candidates=maybe",
    "makepath:tie=first",
    "makepath:tie=last",
    "makepath:tie=goal",
    "makepath:tie=random",
    "bug2",
    "bug2:hand=right",
    "bug1",
    "dfs",
    "dstar-lite",
];

pub fn all_planners() -> Vec<Box<dyn Planner>> {
    ALL_SPECS
        .iter()
        .map(|s| planner_from_spec(s).unwrap())
        .collect()
}

/// Runs every planner on the spec's scene with paths recorded and default limits.
pub fn run_all(spec: &SceneSpec) -> SceneRun {
    run_spec(
        spec,
        &all_planners(),
        Limits::default(),
        true,
        &JobKey::default(),
    )
    .unwrap_or_else(|e| panic!("{spec:?}: {e}"))
}

/// Everything that must hold for one run; returns the problems found.
pub fn problems(scene: &Scene, run: &RunOutput) -> Vec<String> {
    let r = &run.record;
    let mut out = Vec::new();
    let planner = planner_from_spec(&r.planner_spec).expect("a registered spec");
    let description = planner.describe();
    let reachable = r.shortest.is_some();
    match r.status {
        Status::Reached if reachable => {}
        Status::NoPath if !reachable => {}
        Status::NotApplicable if description.applicable(r.dim as usize).is_err() => return out,
        other => out.push(format!(
            "status {other:?} but bfs says reachable = {reachable} (error: {:?})",
            r.error
        )),
    }
    if r.correct != Some(true) {
        out.push(format!("correct = {:?}", r.correct));
    }
    if let (Some(l), Some(s), Some(b)) = (r.line_moves, r.search_moves, r.backtrack_moves) {
        if l + s + b != r.moves {
            out.push(format!(
                "line {l} + search {s} + backtrack {b} != moves {}",
                r.moves
            ));
        }
    } else if description.splits_moves {
        out.push("move split missing".into());
    }
    let Some(path) = &run.path else {
        out.push("no path recorded".into());
        return out;
    };
    out.extend(path_problems(scene, path, r.status == Status::Reached));
    if path.len() as u64 != r.moves + 1 {
        out.push(format!(
            "path has {} cubes but moves = {}",
            path.len(),
            r.moves
        ));
    }
    if let (Status::Reached, Some(shortest)) = (r.status, r.shortest) {
        if r.moves < shortest {
            out.push(format!(
                "moves {} shorter than bfs shortest {shortest}",
                r.moves
            ));
        }
        if r.planner == "bfs" && r.moves != shortest {
            out.push(format!("bfs moves {} != shortest {shortest}", r.moves));
        }
    }
    out
}

/// Checks a path cube by cube: starts at start, face steps, free cubes, ends at goal.
pub fn path_problems(scene: &Scene, path: &[Vec<i64>], reached: bool) -> Vec<String> {
    let frame = scene.frame();
    let mut out = Vec::new();
    let start = frame.coords(scene.start());
    let goal = frame.coords(scene.goal());
    if path.first() != Some(&start) {
        out.push(format!(
            "path starts at {:?}, not the start {start:?}",
            path.first()
        ));
    }
    if reached && path.last() != Some(&goal) {
        out.push(format!(
            "path ends at {:?}, not the goal {goal:?}",
            path.last()
        ));
    }
    for (i, cube) in path.iter().enumerate() {
        match frame.index(cube) {
            Some(index) if !scene.is_blocked(index) => {}
            _ => out.push(format!(
                "path cube {i} {cube:?} is blocked or outside the frame"
            )),
        }
    }
    for (i, pair) in path.windows(2).enumerate() {
        let l1: i64 = pair[0]
            .iter()
            .zip(&pair[1])
            .map(|(a, b)| (a - b).abs())
            .sum();
        if l1 != 1 {
            out.push(format!(
                "step {i} from {:?} to {:?} is not a face move",
                pair[0], pair[1]
            ));
        }
    }
    out
}

/// A generator of each kind (0..=6) scaled to the box: uniform, boxes, balls, maze,
/// trap, shell, empty.
pub fn generator_for(kind: usize, density: f64, sides: &[u32]) -> Generator {
    let small = *sides.iter().min().unwrap();
    match kind {
        0 => Generator::Uniform { density },
        1 => Generator::Boxes {
            density,
            max_side: (small / 3).max(1),
        },
        2 => Generator::Balls {
            density,
            max_radius: (small / 4).max(1),
        },
        3 => Generator::Maze,
        4 => Generator::Trap { radius: small / 3 },
        5 => Generator::Shell { radius: small / 3 },
        _ => Generator::Empty,
    }
}

/// The accounting of one run recounted from its recorded path, independently of the
/// robot: `probe_moves` (search moves into never-entered cubes that the cube-by-cube
/// reference does not count as boundary cubes), `excess` (path length − 1 − 2S − d with
/// S from the reference), the backtrack legs (`backtracks`, `longest_backtrack`), and for
/// the default candidate rule (`known`) that `backtrack=nearest` keeps the quadratic
/// bound (`makepath::nearest_moves_limit`) and that every cube
/// entered is a boundary cube or a cube of the digitised line.
pub fn accounting_problems(
    scene: &Scene,
    boundary: &tactbench_worker::bitset::BitSet,
    line: &std::collections::HashSet<usize>,
    run: &RunOutput,
) -> Vec<String> {
    let r = &run.record;
    let mut out = Vec::new();
    let (Some(path), Some(line_steps)) = (&run.path, &run.line_steps) else {
        return vec!["no path or line steps recorded".into()];
    };
    let frame = scene.frame();
    let cubes: Vec<usize> = path
        .iter()
        .map(|c| frame.index(c).expect("in the frame"))
        .collect();
    let surface = boundary.count_ones();
    let bound = 2 * surface + scene.manhattan();
    let excess = path.len() as i64 - 1 - bound as i64;
    if r.excess != excess || r.bound != bound {
        out.push(format!(
            "excess {} (bound {}), recounted {excess} (bound {bound})",
            r.excess, r.bound
        ));
    }
    if r.line_moves.is_none() {
        return out;
    }
    let mut entered = std::collections::HashSet::from([cubes[0]]);
    let mut probes = 0u64;
    // Backtrack legs: maximal runs of moves that are neither line moves nor first entries.
    let (mut legs, mut longest, mut current) = (0u64, 0u64, 0u64);
    for (step, &cube) in cubes[1..].iter().enumerate() {
        let first = entered.insert(cube);
        if first && !line_steps[step] && !boundary.get(cube) {
            probes += 1;
        }
        current = if first || line_steps[step] {
            0
        } else {
            current + 1
        };
        legs += u64::from(current == 1);
        longest = longest.max(current);
    }
    if r.probe_moves != Some(probes) {
        out.push(format!(
            "probe_moves {:?}, recounted {probes}",
            r.probe_moves
        ));
    }
    if (r.backtracks, r.longest_backtrack) != (Some(legs), Some(longest)) {
        out.push(format!(
            "backtracks {:?} longest {:?}, recounted {legs} and {longest}",
            r.backtracks, r.longest_backtrack
        ));
    }
    let spec = tactbench_schemas::PlannerSpec::parse(&r.planner_spec).expect("a spec");
    let known = r.planner == makepath::DESCRIPTION.name
        && makepath::DESCRIPTION.param_or_default(&spec, "candidates") == "known";
    if known {
        if let Some(&stray) = cubes
            .iter()
            .find(|&&c| !boundary.get(c) && !line.contains(&c))
        {
            out.push(format!(
                "candidates=known entered {:?}, neither a boundary cube nor on the line",
                frame.coords(stray)
            ));
        }
        if probes != 0 {
            out.push(format!("candidates=known made {probes} probe moves"));
        }
        let nearest = makepath::DESCRIPTION.param_or_default(&spec, "backtrack") == "nearest";
        let (line, search) = (r.line_moves.unwrap_or(0), r.search_moves.unwrap_or(0));
        let finished = matches!(
            r.status,
            tactbench_schemas::Status::Reached | tactbench_schemas::Status::NoPath
        );
        let limit = makepath::nearest_moves_limit(surface, scene.manhattan());
        if nearest
            && finished
            && (r.backtrack_moves > Some(makepath::nearest_backtrack_limit(line, search))
                || r.moves > limit)
        {
            out.push(format!(
                "backtrack=nearest over the quadratic bound: {} moves ({line} line, {search} search, {:?} backtrack), limit {limit}",
                r.moves, r.backtrack_moves
            ));
        }
    }
    out
}

/// An open 2-D scene with vertical walls `x = wall_x` over `ys`, start and goal on row `y`.
pub fn walls_scene(
    sides: [u32; 2],
    walls: &[(u32, std::ops::RangeInclusive<u32>)],
    y: u32,
) -> Scene {
    let mut scene = Scene::empty(&sides, Boundary::Open, &[0, y], &[sides[0] - 1, y]).unwrap();
    for (x, ys) in walls {
        for wy in ys.clone() {
            let cube = scene.frame().index_of_box_point(&[*x, wy]);
            scene.set_blocked(cube, true);
        }
    }
    scene
}
