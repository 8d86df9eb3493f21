//! `sarcoach train`: trains one learner for a number of episodes on one scenario, saving a
//! checkpoint (safetensors + JSON) that `--load` resumes from and the learner node deploys.

use crate::ScenarioArgs;
use crate::episode::{self, Method};
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `sarcoach train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Learner to train (not advisor-only).
    #[arg(long, value_enum, default_value = "hsac")]
    method: Method,
    /// Training episodes to run (in addition to those of a loaded checkpoint).
    #[arg(long, default_value_t = 100)]
    episodes: u64,
    /// Run seed (worlds and learner generator).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Resume from this checkpoint directory.
    #[arg(long)]
    load: Option<PathBuf>,
    /// Checkpoint directory to write (model.safetensors + checkpoint.json).
    #[arg(long, default_value = "checkpoints/latest")]
    save: PathBuf,
    /// Also save every this many episodes (0: only at the end).
    #[arg(long, default_value_t = 0)]
    save_every: u64,
    /// Also write one JSON line per episode here (as the learner node's `--episodes-out`).
    #[arg(long)]
    episodes_out: Option<PathBuf>,
    /// Parameters of the methods beyond the paper (`coaching:` block) [default: coaching.yaml
    /// beside the first parameter file]; read only by the jump-start methods.
    #[arg(long)]
    coaching_file: Option<PathBuf>,
}

/// File of the jump-start schedule's state beside a checkpoint.
pub const JUMP_START_FILE: &str = "jump_start.json";

/// The `coaching` block of a parameter file (ROS 2 layout): the methods beyond the paper.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct CoachingFile {
    coaching: CoachingBlock,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct CoachingBlock {
    #[serde(rename = "ros__parameters")]
    parameters: CoachingParams,
}

/// Everything in the `coaching` block.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct CoachingParams {
    jump_start: episode_jump::JumpStartParams,
}

use sarcoach_episode::jump_start as episode_jump;

/// The jump-start schedule of a training run: from the checkpoint being resumed, else fresh from
/// the coaching parameters.
fn jump_start(a: &TrainArgs) -> Result<episode_jump::JumpStart> {
    if let Some(dir) = &a.load {
        let f = dir.join(JUMP_START_FILE);
        let text = std::fs::read_to_string(&f).with_context(|| {
            format!(
                "--load {}: a jump-start run keeps its schedule in {JUMP_START_FILE}",
                dir.display()
            )
        })?;
        return serde_json::from_str(&text)
            .with_context(|| format!("{}: not a jump-start schedule", f.display()));
    }
    let path = match &a.coaching_file {
        Some(p) => p.clone(),
        None => a
            .scenario
            .files()
            .first()
            .and_then(|f| f.parent())
            .map(|d| d.join("coaching.yaml"))
            .context("no parameter directory for coaching.yaml; give --coaching-file")?,
    };
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let f: CoachingFile =
        serde_yaml_ng::from_str(&text).with_context(|| format!("{}", path.display()))?;
    episode_jump::JumpStart::new(f.coaching.parameters.jump_start)
        .with_context(|| format!("{}", path.display()))
}

pub use sarcoach_episode::checkpoint::{
    CheckpointMeta, EpisodeLine, MODEL_FILE, REPLAY_FILE, append_line, load, path_hash, save,
    save_policy,
};

/// `sarcoach train`.
pub fn train(a: &TrainArgs) -> Result<()> {
    let params = a.scenario.params()?;
    let mut agent = episode::new_agent(
        &params.common,
        &params.learner,
        a.method,
        episode::training_agent_seed(a.seed),
    )?
    .with_context(|| format!("--method {}: nothing to train", a.method.name()))?;
    let mut done = 0;
    if let Some(dir) = &a.load {
        let meta = load(dir, &mut agent, a.method)?;
        done = meta.episodes;
        eprintln!(
            "resumed {} after {done} episodes ({} updates) from {}",
            meta.method.name(),
            agent.updates(),
            dir.display()
        );
    }
    let mut schedule = if a.method.jump_starts() {
        Some(jump_start(a)?)
    } else {
        None
    };
    let save_all = |at: u64,
                    schedule: &Option<episode_jump::JumpStart>,
                    agent: &sarcoach_learn::Agent|
     -> Result<()> {
        save(&a.save, agent, a.method, a.seed, at, &params)?;
        if let Some(j) = schedule {
            crate::sweep::write_json(&a.save.join(JUMP_START_FILE), &serde_json::to_value(j)?)?;
        }
        Ok(())
    };
    // SIGINT/SIGTERM: finish the episode, save, stop.
    let stop = crate::stop_on_signal()?;
    let bar = crate::sweep::progress("train ", a.method.name().to_string(), a.episodes, 0)?;
    for i in done..done + a.episodes {
        let h = schedule
            .as_ref()
            .map_or(0, episode_jump::JumpStart::guide_steps);
        let e = episode::guided_training_episode(&params, &mut agent, a.seed, i, h)?;
        if let Some(j) = schedule.as_mut() {
            j.record(e.episode.outcome == sarcoach_sim::Outcome::Success);
        }
        let line = EpisodeLine::of(i, &e.episode);
        bar.suspend(|| println!("{line}"));
        if let Some(out) = &a.episodes_out {
            append_line(out, &line)?;
        }
        bar.inc(1);
        if a.save_every > 0 && (i + 1 - done) % a.save_every == 0 {
            save_all(i + 1, &schedule, &agent)?;
        }
        if stop.load(std::sync::atomic::Ordering::SeqCst) && i + 1 < done + a.episodes {
            bar.finish_and_clear();
            save_all(i + 1, &schedule, &agent)?;
            let left = done + a.episodes - (i + 1);
            bail!(
                "interrupted after {} episodes: checkpoint in {}; go on with --load {} --episodes {left}",
                i + 1,
                a.save.display(),
                a.save.display()
            );
        }
    }
    bar.finish_and_clear();
    save_all(done + a.episodes, &schedule, &agent)?;
    println!(
        "checkpoint: {} ({} episodes, {} updates)",
        a.save.display(),
        done + a.episodes,
        agent.updates()
    );
    Ok(())
}
