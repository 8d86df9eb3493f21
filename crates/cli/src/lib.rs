//! `sarcoach`: the command line (this library holds it; `src/main.rs` only calls [`main`]). The
//! episode loop, seeds, methods and checkpoints are `sarcoach-episode`'s, which the nodes share. `run` evaluates a method over seeds ×
//! maps in parallel and writes one JSON line per episode plus the summary table; `train` trains
//! one learner and checkpoints it; `reproduce` runs the paper's three regimes and renders Tables
//! II–VI and Figs. 1–2 (`merge` joins its shards); `map` draws one world and one episode in it.
//! The episodes run in `sarcoach-sim`, `sarcoach-advisor` and `sarcoach-learn`.

pub mod bagmap;
pub mod coaching;
pub mod evaluate;
pub mod map;
pub mod plots;
pub mod reproduce;
pub mod run;
pub mod summary;
pub mod sweep;
pub mod train;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use sarcoach_config::Params;
pub use sarcoach_episode::{cores, episode, fnv1a, reexec_single_threaded, stop_on_signal};
use sarcoach_sim::Task;
use std::path::PathBuf;

/// The command line.
#[derive(Parser)]
#[command(
    name = "sarcoach",
    version,
    about = "Rule-based coaching for goal-conditioned RL in SAR UAV missions"
)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand)]
pub enum Command {
    /// Run episodes of a method over seeds × maps and print the paper-style summary table.
    Run(run::RunArgs),
    /// Draw a world (obstacles, start, goals or target path) and one trajectory in it.
    Map(map::MapArgs),
    /// Run the paper's evaluation regimes and write Tables II–VI and Figs. 1–2.
    Reproduce(reproduce::ReproduceArgs),
    /// Merge shard outputs of `reproduce` and render the tables.
    Merge(reproduce::MergeArgs),
    /// Train one learner on one scenario and save a checkpoint (resumable with --load).
    Train(train::TrainArgs),
    /// Fly trained policies frozen on a map set under each of several executions.
    Evaluate(evaluate::EvaluateArgs),
}

/// Mission names on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TaskArg {
    /// Battery-aware multi-goal delivery.
    MultiGoal,
    /// Moving-target delivery.
    MovingTarget,
}

impl From<TaskArg> for Task {
    fn from(t: TaskArg) -> Task {
        match t {
            TaskArg::MultiGoal => Task::MultiGoal,
            TaskArg::MovingTarget => Task::MovingTarget,
        }
    }
}

/// Where the parameters come from.
#[derive(Debug, Clone, Args)]
pub struct ParamsArgs {
    /// Parameter file (ROS 2 layout); repeat for several. Default: common.yaml, simulator.yaml,
    /// advisor.yaml and learner.yaml in --params-dir.
    #[arg(long = "params-file")]
    params_files: Vec<PathBuf>,
    /// Directory of the default parameter files [default: $SARCOACH_PARAMS_DIR, ./params, or the
    /// params/ of the source tree this binary was built from].
    #[arg(long)]
    params_dir: Option<PathBuf>,
    /// Replace one parameter after loading the files: `block.key=value` with block common,
    /// simulator, advisor or learner and a YAML value, e.g.
    /// `--set learner.arbitration.explore_outside_avoided=true`; repeat for several (in order).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

impl ParamsArgs {
    /// The parameter files that will be read.
    pub fn files(&self) -> Vec<PathBuf> {
        if !self.params_files.is_empty() {
            return self.params_files.clone();
        }
        let dir = self
            .params_dir
            .clone()
            .unwrap_or_else(sarcoach_config::default_dir);
        sarcoach_config::default_files(&dir)
    }

    /// Loads and validates the parameter files.
    pub fn load(&self) -> Result<Params> {
        let mut p = sarcoach_config::load(&self.files())?;
        for kv in &self.sets {
            let (k, v) = kv.split_once('=').ok_or_else(|| anyhow::anyhow!("--set {kv}: expected KEY=VALUE, e.g. learner.arbitration.explore_outside_avoided=true"))?;
            p = sarcoach_config::set(&p, k.trim(), v.trim())?;
        }
        Ok(p)
    }
}

/// The parameter source and the scenario overrides shared by `run` and `map`.
#[derive(Debug, Clone, Args)]
pub struct ScenarioArgs {
    /// Mission.
    #[arg(long, value_enum, default_value = "moving-target")]
    task: TaskArg,
    /// Obstacle density ρ (overrides simulator.world.obstacle_density).
    #[arg(long, allow_negative_numbers = true)]
    density: Option<f64>,
    /// Target speed v_tar, m/s (overrides simulator.scenario.target_speed_mps).
    #[arg(long, allow_negative_numbers = true)]
    target_speed: Option<f64>,
    /// Number of delivery goals K (overrides simulator.scenario.num_goals).
    #[arg(long)]
    num_goals: Option<usize>,
    #[command(flatten)]
    source: ParamsArgs,
}

impl ScenarioArgs {
    /// The parameter files that will be read.
    pub fn files(&self) -> Vec<PathBuf> {
        self.source.files()
    }

    /// Loads the parameter files and applies the command-line overrides, then re-validates.
    pub fn params(&self) -> Result<Params> {
        let mut p = self.source.load()?;
        p.simulator.scenario.task = self.task.into();
        if let Some(d) = self.density {
            p.simulator.world.obstacle_density = d;
        }
        if let Some(v) = self.target_speed {
            p.simulator.scenario.target_speed_mps = v;
        }
        if let Some(k) = self.num_goals {
            p.simulator.scenario.num_goals = k;
        }
        p.validate()
            .context("command-line overrides (--density, --target-speed, --num-goals)")?;
        Ok(p)
    }
}

/// Runs the command line; the process exit code.
pub fn main() -> std::process::ExitCode {
    if let Some(code) = reexec_single_threaded() {
        return code;
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => run::run(&a),
        Command::Map(a) => map::map(&a),
        Command::Reproduce(a) => reproduce::reproduce(&a),
        Command::Merge(a) => reproduce::merge(&a),
        Command::Train(a) => train::train(&a),
        Command::Evaluate(a) => evaluate::evaluate(&a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    /// The FNV-1a 64-bit test vectors of the algorithm's authors (Fowler, Noll, Vo), so that every
    /// recorded fingerprint keeps its value.
    #[test]
    fn fnv1a_matches_the_reference_vectors() {
        assert_eq!(super::fnv1a(*b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(super::fnv1a(*b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(super::fnv1a(*b"foobar"), 0x8594_4171_f739_67e8);
    }
}
