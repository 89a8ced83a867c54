//! The `--planner-cmd` flags that `tactbench-worker`, `tactbench run`, `plan` and
//! `planners` share (see `PLANNERS.md`).

use super::external::{register, ExternalError};

/// External planners to register on this machine.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct ExternalPlanners {
    /// A planner program, as NAME=COMMAND (repeatable; see PLANNERS.md), e.g.
    /// 'tdfs=python3 sdk/python/examples/tactile_dfs.py'. Sweeps then name it NAME.
    #[arg(long = "planner-cmd", value_name = "NAME=COMMAND")]
    pub planner_cmd: Vec<String>,
    /// Address space each planner program may take, in MiB.
    #[arg(long, default_value_t = 4096, value_name = "MIB")]
    pub planner_memory_mib: u64,
}

impl ExternalPlanners {
    /// Starts each program once, asks it to describe itself and registers it; returns
    /// the names registered.
    pub fn register(&self) -> Result<Vec<String>, ExternalError> {
        (self.planner_cmd.iter())
            .map(|flag| register(flag, self.planner_memory_mib).map(|d| d.name.to_string()))
            .collect()
    }
}
