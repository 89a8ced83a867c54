//! Searches small scenes for the largest `excess` (moves − 2S − d) of each makepath
//! variant and of both candidate rules, on runs that finish (`reached` or `no_path`).
//!
//! - Exhaustive: every obstacle set of the 2-D boxes up to `--exhaustive WxH` cells
//!   (default 4x5), with start and goal at opposite corners, open and walled.
//! - Beyond: `--random N` random scenes per dimension (2-D 6..12 per side, 3-D 3..5, 4-D
//!   3..4; densities 0.1..0.6, both boundaries), each then climbed for `--climb K` steps:
//!   flip one random cube, keep the flip when the largest excess over the variants does
//!   not drop.
//!
//! Prints, per variant and dimension, the scenes tried, the share within the bound and the
//! largest excess, then the smallest scene over the bound of each variant (fewest cells,
//! then fewest blocked cubes) as a `tactbench-scene` JSON line, ready to keep as a fixture.
//!
//! `--dims 3,4` climbs only in those dimensions (default 2,3,4). Each variant's share
//! within the bound is also given under the area reading of S (section 2: the obstacles'
//! exposed faces, `stats::exposed_faces`), and its largest excess over 2S + 2d.
//!
//! `--variant SPEC` (repeatable) searches with those planner specs instead of the twelve
//! below. `--every` tallies every scene a climb tries, not only the flips it keeps (the
//! climb itself is the same). `--check` makes the search a property test of the two
//! variants whose bounds are theorems (docs/findings.md; both need `candidates=known`):
//! it exits non-zero when a `backtrack=stack` run goes over 2S + d, a `backtrack=walk` run
//! over 2S + 2d or, where it reached the goal, over 2S + d, or a run of any other variant
//! is wrong (a reached goal BFS cannot reach, or `no_path` where it can);
//! `backtrack=stack` is not complete, so its wrong runs are only counted.
//!
//! `cargo run -p tactbench-worker --example bound_search -- --exhaustive 4x5 --random 2000 --climb 200`
//!
//! `cargo run --release -p tactbench-worker --example bound_search -- --exhaustive 3x3 --dims 2 --random 5000 --climb 199 --every --check --variant makepath:backtrack=stack --variant makepath:backtrack=walk`

use rayon::prelude::*;
use std::collections::BTreeMap;
use tactbench_schemas::{Boundary, Status};
use tactbench_worker::generate::climb::hill_climb;
use tactbench_worker::planners::{planner_from_spec, Planner};
use tactbench_worker::rng::{self, derive};
use tactbench_worker::robot::Limits;
use tactbench_worker::run::run_planner;
use tactbench_worker::scene::Scene;
use tactbench_worker::scene_file::SceneFile;
use tactbench_worker::stats::{exposed_faces, scene_stats_and_surface};

const VARIANTS: &[&str] = &[
    "makepath",
    "makepath:choice=ordered",
    "makepath:backtrack=tree",
    "makepath:candidates=maybe",
    "makepath:choice=ordered,candidates=maybe",
    "makepath:backtrack=tree,candidates=maybe",
    "makepath:tie=first",
    "makepath:tie=last",
    "makepath:tie=goal",
    "makepath:tie=random",
    "makepath:backtrack=tree,tie=first",
    "makepath:backtrack=tree,tie=goal",
];

/// The tally of one (variant, dim).
#[derive(Clone, Default)]
struct Tally {
    runs: u64,
    /// Finished runs whose outcome BFS contradicts.
    wrong: u64,
    within: u64,
    max_excess: Option<i64>,
    /// The largest `moves − (2S + 2d)`.
    max_two_d_excess: Option<i64>,
    /// The largest excess over 2S + d of the runs that reached the goal.
    max_reached_excess: Option<i64>,
    /// Runs within 2·S_area + d, S_area the obstacles' exposed faces (section 2's reading).
    within_area: u64,
    max_area_excess: Option<i64>,
    /// The smallest scene over the bound: (cells, blocked, excess, scene JSON).
    smallest_over: Option<(u64, u64, i64, String)>,
    /// The smallest scene over the area reading's bound, likewise.
    smallest_over_area: Option<(u64, u64, i64, String)>,
}

impl Tally {
    fn add(&mut self, scene: &Scene, run: Finished) {
        let Finished {
            excess,
            area_excess,
            two_d_excess,
            correct,
            reached,
        } = run;
        self.runs += 1;
        self.wrong += u64::from(!correct);
        self.within += u64::from(excess <= 0);
        self.max_excess = Some(self.max_excess.map_or(excess, |m| m.max(excess)));
        self.max_two_d_excess = Some(
            self.max_two_d_excess
                .map_or(two_d_excess, |m| m.max(two_d_excess)),
        );
        if reached {
            self.max_reached_excess = larger(self.max_reached_excess, Some(excess));
        }
        self.within_area += u64::from(area_excess <= 0);
        self.max_area_excess = Some(
            self.max_area_excess
                .map_or(area_excess, |m| m.max(area_excess)),
        );
        keep_if_smaller(&mut self.smallest_over, scene, excess);
        keep_if_smaller(&mut self.smallest_over_area, scene, area_excess);
    }

    fn merge(mut self, other: Tally) -> Tally {
        self.runs += other.runs;
        self.wrong += other.wrong;
        self.within += other.within;
        self.max_excess = larger(self.max_excess, other.max_excess);
        self.max_two_d_excess = larger(self.max_two_d_excess, other.max_two_d_excess);
        self.max_reached_excess = larger(self.max_reached_excess, other.max_reached_excess);
        self.within_area += other.within_area;
        self.max_area_excess = larger(self.max_area_excess, other.max_area_excess);
        self.smallest_over = smaller_of(self.smallest_over, other.smallest_over);
        self.smallest_over_area = smaller_of(self.smallest_over_area, other.smallest_over_area);
        self
    }
}

fn larger(a: Option<i64>, b: Option<i64>) -> Option<i64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    }
}

/// What a finished run (`reached` or `no_path`) says about the bounds.
#[derive(Clone, Copy)]
struct Finished {
    /// `moves − (2S + d)`.
    excess: i64,
    /// `moves − (2·S_area + d)`.
    area_excess: i64,
    /// `moves − (2S + 2d)`.
    two_d_excess: i64,
    /// Whether BFS agrees with the outcome.
    correct: bool,
    /// Whether the run reached the goal.
    reached: bool,
}

type Smallest = Option<(u64, u64, i64, String)>;

/// Keeps `scene` in `smallest` when it is over (`excess > 0`) and smaller (fewer cells,
/// then fewer blocked cubes).
fn keep_if_smaller(smallest: &mut Smallest, scene: &Scene, excess: i64) {
    if excess <= 0 {
        return;
    }
    let key = (scene.frame().box_cells(), scene.blocked_cubes());
    if smallest.as_ref().is_none_or(|(c, b, _, _)| key < (*c, *b)) {
        let json = serde_json::to_string(&SceneFile::from_scene(scene)).expect("json");
        *smallest = Some((key.0, key.1, excess, json));
    }
}

fn smaller_of(mine: Smallest, theirs: Smallest) -> Smallest {
    match (mine, theirs) {
        (Some(m), Some(t)) => Some(if (t.0, t.1) < (m.0, m.1) { t } else { m }),
        (m, t) => m.or(t),
    }
}

type Tallies = BTreeMap<(usize, u32), Tally>;

fn merge(mut a: Tallies, b: Tallies) -> Tallies {
    for (key, tally) in b {
        let mine = a.remove(&key).unwrap_or_default();
        a.insert(key, mine.merge(tally));
    }
    a
}

/// The excesses of every variant that finishes on `scene` (`None` where it does not).
fn excesses(scene: &Scene, planners: &[Box<dyn Planner>]) -> Vec<Option<Finished>> {
    let (stats, surface) = scene_stats_and_surface(scene);
    let area = exposed_faces(scene) as i64;
    let limits = Limits {
        max_moves: 1_000_000,
        max_seconds: 10.0,
        ..Limits::default()
    };
    planners
        .iter()
        .map(|p| {
            let run = run_planner(
                scene,
                (&stats, &surface.edge_or_face),
                p.as_ref(),
                limits,
                false,
                1,
            );
            let r = run.record;
            matches!(r.status, Status::Reached | Status::NoPath).then_some(Finished {
                excess: r.excess,
                area_excess: r.excess - 2 * (area - r.surface as i64),
                two_d_excess: r.excess - r.manhattan as i64,
                correct: r.correct == Some(true),
                reached: r.status == Status::Reached,
            })
        })
        .collect()
}

/// Tallies the runs of `scene`; returns the largest excess over 2S + d among them.
fn tally_runs(scene: &Scene, runs: &[Option<Finished>], into: &mut Tallies) -> i64 {
    let dim = scene.dim() as u32;
    let mut worst = i64::MIN;
    for (variant, run) in runs.iter().enumerate() {
        if let Some(run) = *run {
            into.entry((variant, dim)).or_default().add(scene, run);
            worst = worst.max(run.excess);
        }
    }
    worst
}

fn tally(scene: &Scene, planners: &[Box<dyn Planner>]) -> Tallies {
    let mut out = Tallies::new();
    tally_runs(scene, &excesses(scene, planners), &mut out);
    out
}

fn planners(variants: &[String]) -> Vec<Box<dyn Planner>> {
    variants
        .iter()
        .map(|s| planner_from_spec(s).unwrap_or_else(|e| panic!("--variant {s}: {e}")))
        .collect()
}

/// Every obstacle set of every box up to `w`×`h`, start (0,0), goal at the far corner.
fn exhaustive(w: u32, h: u32, variants: &[String]) -> (Tallies, u64) {
    let mut all = Tallies::new();
    let mut scenes = 0;
    for width in 2..=w {
        for height in width..=h {
            for boundary in [Boundary::Open, Boundary::Walled] {
                let goal = [width - 1, height - 1];
                let base = Scene::empty(&[width, height], boundary, &[0, 0], &goal).unwrap();
                let free: Vec<usize> = base
                    .frame()
                    .box_indices()
                    .filter(|&c| c != base.start() && c != base.goal())
                    .collect();
                let count = 1u64 << free.len();
                scenes += count;
                let found = (0..count)
                    .into_par_iter()
                    .fold(
                        || (planners(variants), Tallies::new()),
                        |(planners, acc), mask| {
                            let mut scene = base.clone();
                            for (bit, &cube) in free.iter().enumerate() {
                                if mask >> bit & 1 == 1 {
                                    scene.set_blocked(cube, true);
                                }
                            }
                            let found = tally(&scene, &planners);
                            (planners, merge(acc, found))
                        },
                    )
                    .map(|(_, t)| t)
                    .reduce(Tallies::new, merge);
                all = merge(all, found);
            }
        }
    }
    (all, scenes)
}

/// One random scene, climbed for `steps` flips; with `every`, every scene tried is
/// tallied, else the first and the kept ones.
fn climbed(dim: u32, seed: u64, steps: u32, every: bool, planners: &[Box<dyn Planner>]) -> Tallies {
    let mut rng = rng::seeded(seed);
    let (low, high) = match dim {
        2 => (6, 12),
        3 => (3, 5),
        _ => (3, 4),
    };
    let sides: Vec<u32> = (0..dim)
        .map(|_| low + rng::below(&mut rng, u64::from(high - low + 1)) as u32)
        .collect();
    let boundary = if rng::below(&mut rng, 2) == 0 {
        Boundary::Open
    } else {
        Boundary::Walled
    };
    let goal: Vec<u32> = sides.iter().map(|s| s - 1).collect();
    let mut scene = Scene::empty(&sides, boundary, &vec![0; dim as usize], &goal).unwrap();
    let cubes: Vec<usize> = scene
        .frame()
        .box_indices()
        .filter(|&c| c != scene.start() && c != scene.goal())
        .collect();
    let density = 0.1 + 0.5 * rng::below(&mut rng, 1000) as f64 / 1000.0;
    for &cube in &cubes {
        if (rng::below(&mut rng, 1_000_000) as f64) < density * 1e6 {
            scene.set_blocked(cube, true);
        }
    }
    let mut out = Tallies::new();
    let score = |scene: &Scene| {
        let runs = excesses(scene, planners);
        let worst = runs.iter().flatten().map(|r| r.excess).max();
        (worst.unwrap_or(i64::MIN), runs)
    };
    let tally_seen = |scene: &Scene, runs: Vec<Option<Finished>>, kept: bool| {
        if kept || every {
            tally_runs(scene, &runs, &mut out);
        }
    };
    hill_climb(&mut scene, steps, &mut rng, score, tally_seen);
    out
}

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (w, h) = arg(&args, "--exhaustive")
        .map(|t| {
            let (w, h) = t.split_once('x').expect("--exhaustive WxH");
            (w.parse().expect("W"), h.parse().expect("H"))
        })
        .unwrap_or((4, 5));
    let random: u64 = arg(&args, "--random").map_or(500, |n| n.parse().expect("--random N"));
    let climb: u32 = arg(&args, "--climb").map_or(100, |n| n.parse().expect("--climb K"));
    let dims: Vec<u32> = arg(&args, "--dims").map_or(vec![2, 3, 4], |d| {
        d.split(',')
            .map(|n| n.parse().expect("--dims 2,3,4"))
            .collect()
    });
    let mut variants: Vec<String> = args
        .windows(2)
        .filter(|pair| pair[0] == "--variant")
        .map(|pair| pair[1].clone())
        .collect();
    if variants.is_empty() {
        variants = VARIANTS.iter().map(|v| v.to_string()).collect();
    }
    let every = args.iter().any(|a| a == "--every");
    let (mut all, exhaustive_scenes) = exhaustive(w, h, &variants);
    for &dim in &dims {
        let found = (0..random)
            .into_par_iter()
            .map(|i| {
                let seed = derive(u64::from(dim), i);
                climbed(dim, seed, climb, every, &planners(&variants))
            })
            .reduce(Tallies::new, merge);
        all = merge(all, found);
    }
    let tried = if every {
        "every scene tried tallied"
    } else {
        "the kept flips tallied"
    };
    println!(
        "exhaustive: all {exhaustive_scenes} obstacle sets of 2-D boxes up to {w}x{h} (both boundaries); \
         then {random} random scenes per dim ({dims:?}), each climbed {climb} flips ({tried})"
    );
    println!(
        "{:<42} {:>3} {:>9} {:>6} {:>9} {:>11} {:>13} {:>14} {:>16} {:>13}",
        "variant",
        "dim",
        "runs",
        "wrong",
        "within %",
        "max excess",
        "(of reached)",
        "within area %",
        "max area excess",
        "max over 2d"
    );
    let shown = |e: Option<i64>| e.map_or("-".into(), |e| e.to_string());
    for ((variant, dim), t) in &all {
        println!(
            "{:<42} {dim:>3} {:>9} {:>6} {:>9.2} {:>11} {:>13} {:>14.2} {:>16} {:>13}",
            variants[*variant],
            t.runs,
            t.wrong,
            100.0 * t.within as f64 / t.runs.max(1) as f64,
            shown(t.max_excess),
            shown(t.max_reached_excess),
            100.0 * t.within_area as f64 / t.runs.max(1) as f64,
            shown(t.max_area_excess),
            shown(t.max_two_d_excess)
        );
    }
    for ((variant, dim), t) in &all {
        if let Some((cells, blocked, excess, json)) = &t.smallest_over {
            println!(
                "smallest over the bound, {} dim {dim}: {cells} cells, {blocked} blocked, excess {excess}\n  {json}",
                variants[*variant]
            );
        }
        if let Some((cells, blocked, excess, json)) = &t.smallest_over_area {
            println!(
                "smallest over the area bound, {} dim {dim}: {cells} cells, {blocked} blocked, area excess {excess}\n  {json}",
                variants[*variant]
            );
        }
    }
    if args.iter().any(|a| a == "--check") {
        let broken = broken_theorems(&all, &variants);
        if !broken.is_empty() {
            eprintln!("check failed:\n  {}", broken.join("\n  "));
            std::process::exit(1);
        }
        println!("check passed: backtrack=stack within 2S + d; backtrack=walk within 2S + 2d, and within 2S + d where it reached the goal; no wrong run of a complete variant");
    }
}

/// What `--check` refuses (see the module doc).
fn broken_theorems(all: &Tallies, variants: &[String]) -> Vec<String> {
    let mut broken = Vec::new();
    for ((variant, dim), t) in all {
        let spec = &variants[*variant];
        let stack = spec.contains("backtrack=stack");
        if stack && t.max_excess.is_some_and(|e| e > 0) {
            broken.push(format!("{spec} dim {dim}: {:?} over 2S + d", t.max_excess));
        }
        let walk = spec.contains("backtrack=walk") && !spec.contains("candidates=maybe");
        if walk && t.max_two_d_excess.is_some_and(|e| e > 0) {
            broken.push(format!(
                "{spec} dim {dim}: {:?} over 2S + 2d",
                t.max_two_d_excess
            ));
        }
        if walk && t.max_reached_excess.is_some_and(|e| e > 0) {
            broken.push(format!(
                "{spec} dim {dim}: a reached run {:?} over 2S + d",
                t.max_reached_excess
            ));
        }
        if !stack && t.wrong > 0 {
            broken.push(format!("{spec} dim {dim}: {} wrong runs", t.wrong));
        }
    }
    broken
}
