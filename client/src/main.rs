//! `tactbench`: the user's command-line client.
//!
//! Local commands build scenes and run planners in this process: `plan` (one scene, every
//! requested planner, a table or JSON lines), `scene export` (a scene to JSON or a MovingAI
//! map) and `planners` (the catalogue). Bad input ends with one line naming the value and
//! exit status 1; command-line syntax errors exit with status 2.

mod commands;
mod scene_args;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "tactbench",
    version,
    about = "Benchmark sensor-based (tactile) motion planners on n-dimensional grids",
    long_about = "Benchmark sensor-based (tactile) motion planners on n-dimensional grids.\n\n\
        A robot that only feels the cubes touching it must reach a goal. tactbench builds \
        scenes (generated or from MovingAI maps), runs Makepath (Hicks & Pettey 1998), \
        Bug2 (Lumelsky & Stepanov 1986) and a global BFS baseline on them, and checks \
        every run against BFS."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Build one scene and run planners on it (default: bfs, makepath, and bug2 in 2-D).
    Plan(commands::PlanArgs),
    /// Scene files.
    #[command(subcommand)]
    Scene(SceneCommand),
    /// List the planners, their parameters and defaults.
    Planners,
}

#[derive(Subcommand)]
enum SceneCommand {
    /// Write a scene to FILE.json (tactbench-scene v1) or FILE.map (MovingAI, 2-D only).
    Export(commands::ExportArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan(args) => commands::plan(&args),
        Command::Scene(SceneCommand::Export(args)) => commands::export(&args),
        Command::Planners => commands::list_planners(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::from(1)
        }
    }
}
