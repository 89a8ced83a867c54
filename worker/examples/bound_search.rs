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
//! exposed faces, `stats::exposed_faces`).
//!
//! `cargo run -p tactbench-worker --example bound_search -- --exhaustive 4x5 --random 2000 --climb 200`

use rayon::prelude::*;
use std::collections::BTreeMap;
use tactbench_schemas::{Boundary, Status};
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
    within: u64,
    max_excess: Option<i64>,
    /// Runs within 2·S_area + d, S_area the obstacles' exposed faces (section 2's reading).
    within_area: u64,
    max_area_excess: Option<i64>,
    /// The smallest scene over the bound: (cells, blocked, excess, scene JSON).
    smallest_over: Option<(u64, u64, i64, String)>,
    /// The smallest scene over the area reading's bound, likewise.
    smallest_over_area: Option<(u64, u64, i64, String)>,
}

impl Tally {
    fn add(&mut self, scene: &Scene, (excess, area_excess): (i64, i64)) {
        self.runs += 1;
        self.within += u64::from(excess <= 0);
        self.max_excess = Some(self.max_excess.map_or(excess, |m| m.max(excess)));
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
        self.within += other.within;
        self.max_excess = match (self.max_excess, other.max_excess) {
            (Some(a), Some(b)) => Some(a.max(b)),
            (a, b) => a.or(b),
        };
        self.within_area += other.within_area;
        self.max_area_excess = match (self.max_area_excess, other.max_area_excess) {
            (Some(a), Some(b)) => Some(a.max(b)),
            (a, b) => a.or(b),
        };
        self.smallest_over = smaller_of(self.smallest_over, other.smallest_over);
        self.smallest_over_area = smaller_of(self.smallest_over_area, other.smallest_over_area);
        self
    }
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

/// The excess of every variant that finishes on `scene` (`None` where it does not), over
/// 2S + d and over 2·S_area + d.
fn excesses(scene: &Scene, planners: &[Box<dyn Planner>]) -> Vec<Option<(i64, i64)>> {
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
            assert_eq!(
                r.correct,
                Some(true),
                "{}: {:?}",
                r.planner_spec,
                SceneFile::from_scene(scene)
            );
            let area_excess = r.excess - 2 * (area - r.surface as i64);
            matches!(r.status, Status::Reached | Status::NoPath).then_some((r.excess, area_excess))
        })
        .collect()
}

fn tally(scene: &Scene, planners: &[Box<dyn Planner>]) -> Tallies {
    let dim = scene.dim() as u32;
    let mut out = Tallies::new();
    for (variant, excess) in excesses(scene, planners).into_iter().enumerate() {
        if let Some(excess) = excess {
            out.entry((variant, dim)).or_default().add(scene, excess);
        }
    }
    out
}

fn planners() -> Vec<Box<dyn Planner>> {
    VARIANTS
        .iter()
        .map(|s| planner_from_spec(s).unwrap())
        .collect()
}

/// Every obstacle set of every box up to `w`×`h`, start (0,0), goal at the far corner.
fn exhaustive(w: u32, h: u32) -> (Tallies, u64) {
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
                        || (planners(), Tallies::new()),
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

/// The largest excess over the variants (finished runs only).
fn worst(scene: &Scene, planners: &[Box<dyn Planner>]) -> i64 {
    excesses(scene, planners)
        .into_iter()
        .flatten()
        .map(|(excess, _)| excess)
        .max()
        .unwrap_or(i64::MIN)
}

/// One random scene, climbed for `steps` flips.
fn climbed(dim: u32, seed: u64, steps: u32, planners: &[Box<dyn Planner>]) -> Tallies {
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
    let mut out = tally(&scene, planners);
    let mut best = worst(&scene, planners);
    for _ in 0..steps {
        let cube = cubes[rng::below(&mut rng, cubes.len() as u64) as usize];
        let blocked = scene.is_blocked(cube);
        scene.set_blocked(cube, !blocked);
        let now = worst(&scene, planners);
        if now >= best {
            best = now;
            out = merge(out, tally(&scene, planners));
        } else {
            scene.set_blocked(cube, blocked);
        }
    }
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
    let (mut all, exhaustive_scenes) = exhaustive(w, h);
    for &dim in &dims {
        let found = (0..random)
            .into_par_iter()
            .map(|i| climbed(dim, derive(u64::from(dim), i), climb, &planners()))
            .reduce(Tallies::new, merge);
        all = merge(all, found);
    }
    println!(
        "exhaustive: all {exhaustive_scenes} obstacle sets of 2-D boxes up to {w}x{h} (both boundaries); \
         then {random} random scenes per dim (2-D to 4-D), each climbed {climb} flips"
    );
    println!(
        "{:<42} {:>3} {:>9} {:>9} {:>11} {:>14} {:>16}",
        "variant", "dim", "runs", "within %", "max excess", "within area %", "max area excess"
    );
    for ((variant, dim), t) in &all {
        println!(
            "{:<42} {dim:>3} {:>9} {:>9.2} {:>11} {:>14.2} {:>16}",
            VARIANTS[*variant],
            t.runs,
            100.0 * t.within as f64 / t.runs.max(1) as f64,
            t.max_excess.map_or("-".into(), |e| e.to_string()),
            100.0 * t.within_area as f64 / t.runs.max(1) as f64,
            t.max_area_excess.map_or("-".into(), |e| e.to_string())
        );
    }
    for ((variant, dim), t) in &all {
        if let Some((cells, blocked, excess, json)) = &t.smallest_over {
            println!(
                "smallest over the bound, {} dim {dim}: {cells} cells, {blocked} blocked, excess {excess}\n  {json}",
                VARIANTS[*variant]
            );
        }
        if let Some((cells, blocked, excess, json)) = &t.smallest_over_area {
            println!(
                "smallest over the area bound, {} dim {dim}: {cells} cells, {blocked} blocked, area excess {excess}\n  {json}",
                VARIANTS[*variant]
            );
        }
    }
}
