//! The local commands: `plan`, `scene export`, `planners`.

use crate::scene_args::SceneArgs;
use anyhow::{bail, Context, Result};
use clap::Args;
use serde::Serialize;
use std::io::Write;
use tactbench_schemas::RunRecord;
use tactbench_worker::maps::to_map_text;
use tactbench_worker::planners::external_args::ExternalPlanners;
use tactbench_worker::planners::{
    is_built_in, planner_from_spec, Dims, Knowledge, Planner, CATALOGUE,
};
use tactbench_worker::robot::Limits;
use tactbench_worker::run::{run_scene, JobKey, RunOutput, SceneRun};
use tactbench_worker::scene_file::SceneFile;

#[derive(Args, Debug)]
pub struct PlanArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Planner to run, e.g. makepath:backtrack=tree (repeatable; see `tactbench planners`)
    /// [default: bfs, makepath, and bug2 when dim is 2].
    #[arg(long = "planner", value_name = "SPEC")]
    pub planners: Vec<String>,
    /// Print one JSON object per run (keys: the runs-table columns) instead of a table.
    #[arg(long)]
    pub json: bool,
    /// With --json, add "path": every cube the robot occupied, start first.
    #[arg(long, requires = "json")]
    pub with_path: bool,
    /// Moves after which a run ends with status step_limit.
    #[arg(long, default_value_t = Limits::default().max_moves)]
    pub max_moves: u64,
    /// Seconds after which a run ends with status time_limit.
    #[arg(long, default_value_t = Limits::default().max_seconds)]
    pub max_seconds: f64,
    #[command(flatten)]
    pub external: ExternalPlanners,
}

/// `tactbench planners [--planner-cmd ...]`.
#[derive(Args, Debug)]
pub struct PlannersArgs {
    #[command(flatten)]
    pub external: ExternalPlanners,
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Output file: .json (tactbench-scene v1) or .map (MovingAI, 2-D only).
    #[arg(long)]
    pub out: String,
}

/// `tactbench plan`: one scene, every requested planner.
pub fn plan(args: &PlanArgs) -> Result<()> {
    if args.max_seconds.is_nan() || args.max_seconds < 0.0 {
        bail!(
            "max_seconds = {}: must be a number of seconds ≥ 0",
            args.max_seconds
        );
    }
    args.external.register()?;
    let built = args.scene.build()?;
    let dim = built.scene.dim();
    let planners = choose_planners(&args.planners, dim)?;
    let limits = Limits {
        max_moves: args.max_moves,
        max_seconds: args.max_seconds,
        ..Limits::default()
    };
    let run = run_scene(
        &built.scene,
        built.columns,
        built.gen_ns,
        &planners,
        limits,
        args.with_path,
        &JobKey::default(),
    );
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if args.json {
        for output in &run.runs {
            write_json_line(&mut out, output)?;
        }
    } else {
        write_table(&mut out, &run)?;
    }
    Ok(())
}

fn choose_planners(specs: &[String], dim: usize) -> Result<Vec<Box<dyn Planner>>> {
    let defaults: Vec<String> = if dim == 2 {
        vec!["bfs".into(), "makepath".into(), "bug2".into()]
    } else {
        vec!["bfs".into(), "makepath".into()]
    };
    let specs = if specs.is_empty() { &defaults } else { specs };
    specs
        .iter()
        .map(|s| planner_from_spec(s).map_err(anyhow::Error::msg))
        .collect()
}

#[derive(Serialize)]
struct JsonLine<'a> {
    #[serde(flatten)]
    record: &'a RunRecord,
    #[serde(skip_serializing_if = "Option::is_none")]
    path: Option<&'a Vec<Vec<i64>>>,
}

fn write_json_line(out: &mut impl Write, output: &RunOutput) -> Result<()> {
    let line = JsonLine {
        record: &output.record,
        path: output.path.as_ref(),
    };
    serde_json::to_writer(&mut *out, &line)?;
    writeln!(out)?;
    Ok(())
}

fn write_table(out: &mut impl Write, run: &SceneRun) -> Result<()> {
    let s = &run.scene;
    writeln!(
        out,
        "scene {} dim {} sides {:?} {} {} boundary, {} blocked of {} cubes",
        s.scene.fingerprint,
        s.dim,
        s.scene.sides,
        s.scene.generator,
        s.scene.boundary,
        s.blocked_cubes,
        s.scene.cells
    )?;
    let shortest = s
        .shortest
        .map_or("unreachable".to_string(), |v| v.to_string());
    writeln!(
        out,
        "start {:?} goal {:?}: manhattan d = {}, shortest = {shortest}, surface S = {} (faces only {}, start's component {}), bound 2S+d = {}; exposed faces {} (2·faces+d = {})",
        s.start,
        s.goal,
        s.manhattan,
        s.surface,
        s.surface_face,
        s.surface_start,
        2 * s.surface + s.manhattan,
        s.surface_faces,
        2 * s.surface_faces + s.manhattan
    )?;
    if let (Some(count), Some(perimeters), Some(line)) =
        (s.obstacles, s.perimeters, s.line_perimeters)
    {
        writeln!(
            out,
            "obstacles {count}: perimeters Σp = {perimeters}, crossed by the line Σnp = {line}"
        )?;
    }
    writeln!(out)?;
    writeln!(
        out,
        "{:<40} {:<14} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9}",
        "planner",
        "status",
        "correct",
        "moves",
        "line",
        "search",
        "backtrk",
        "searches",
        "sensed",
        "memory",
        "in bound",
        "own bound",
        "ms"
    )?;
    let dash = |v: Option<u64>| v.map_or("-".to_string(), |v| v.to_string());
    let flag = |v: Option<bool>| v.map_or("-", |b| if b { "yes" } else { "no" });
    for output in &run.runs {
        let r = &output.record;
        writeln!(
            out,
            "{:<40} {:<14} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9.2}",
            r.planner_spec,
            r.status.as_str(),
            flag(r.correct),
            r.moves,
            dash(r.line_moves),
            dash(r.search_moves),
            dash(r.backtrack_moves),
            dash(r.surface_searches),
            r.sensed_cubes,
            r.memory_cubes,
            flag(r.within_bound),
            flag(r.within_own_bound),
            r.wall_ns as f64 / 1e6
        )?;
        if let Some(error) = &r.error {
            writeln!(out, "    {error}")?;
        }
    }
    Ok(())
}

/// `tactbench scene export`.
pub fn export(args: &ExportArgs) -> Result<()> {
    let built = args.scene.build()?;
    let text = if args.out.ends_with(".map") {
        to_map_text(&built.scene).map_err(anyhow::Error::msg)?
    } else if args.out.ends_with(".json") {
        let mut text = serde_json::to_string(&SceneFile::from_scene(&built.scene))?;
        text.push('\n');
        text
    } else {
        bail!(
            "out = {}: the file name must end in .json or .map",
            args.out
        );
    };
    std::fs::write(&args.out, text).with_context(|| format!("cannot write {}", args.out))?;
    eprintln!(
        "wrote {} (fingerprint {})",
        args.out, built.columns.fingerprint
    );
    Ok(())
}

/// `tactbench planners`: every planner's description.
pub fn list_planners(args: &PlannersArgs) -> Result<()> {
    let external = args.external.register()?;
    let descriptions = CATALOGUE.iter().map(|e| e.description).chain(
        external
            .iter()
            .filter_map(|name| tactbench_worker::planners::external::registered(name))
            .map(|r| r.description),
    );
    let descriptions: Vec<_> = descriptions.collect();
    let width = descriptions.iter().map(|d| d.name.len()).max().unwrap_or(0);
    for d in descriptions {
        let knows = match d.knowledge {
            Knowledge::Tactile => "senses only the cubes around the robot",
            Knowledge::Global => "knows the whole scene",
        };
        let dims = match d.dims {
            Dims::Any => "any dimension".to_string(),
            Dims::Only(dim, _) => format!("dim {dim} only"),
        };
        let split = if d.splits_moves {
            ", moves split into line/search/backtrack"
        } else {
            ""
        };
        let from = if is_built_in(d.name) {
            ""
        } else {
            " (external program)"
        };
        let ends = if d.may_loop {
            "; incomplete: may end `loop`"
        } else {
            ""
        };
        println!("{:<width$} {}{from}", d.name, d.summary);
        println!("{:<width$}   {knows}; {dims}{split}{ends}", "");
        match d.bound {
            Some(bound) => println!(
                "{:<width$}   published bound: {} ({})",
                "", bound.formula, bound.source
            ),
            None => println!("{:<width$}   published bound: none recorded", ""),
        }
        for param in d.params {
            println!(
                "{:<width$}   {}={} (default {}): {}",
                "",
                param.key,
                param.values.join("|"),
                param.values[0],
                param.meaning
            );
        }
    }
    println!("\nA spec is a name with optional parameters: makepath:backtrack=tree,choice=random");
    Ok(())
}
