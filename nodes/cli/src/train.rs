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
}

pub use sarcoach_episode::checkpoint::{CheckpointMeta, EpisodeLine, MODEL_FILE, REPLAY_FILE, append_line, load, path_hash, save, save_policy};

/// `sarcoach train`.
pub fn train(a: &TrainArgs) -> Result<()> {
    let params = a.scenario.params()?;
    let mut agent = episode::new_agent(&params.common, &params.learner, a.method, episode::training_agent_seed(a.seed))?.with_context(|| format!("--method {}: nothing to train", a.method.name()))?;
    let mut done = 0;
    if let Some(dir) = &a.load {
        let meta = load(dir, &mut agent, a.method)?;
        done = meta.episodes;
        eprintln!("resumed {} after {done} episodes ({} updates) from {}", meta.method.name(), agent.updates(), dir.display());
    }
    // SIGINT/SIGTERM: finish the episode, save, stop.
    let stop = crate::stop_on_signal()?;
    let bar = crate::sweep::progress("train ", a.method.name().to_string(), a.episodes, 0)?;
    for i in done..done + a.episodes {
        let e = episode::train_episode(&params, &mut agent, a.seed, i)?;
        let line = EpisodeLine::of(i, &e.episode);
        bar.suspend(|| println!("{line}"));
        if let Some(out) = &a.episodes_out {
            append_line(out, &line)?;
        }
        bar.inc(1);
        if a.save_every > 0 && (i + 1 - done) % a.save_every == 0 {
            save(&a.save, &agent, a.method, a.seed, i + 1, &params)?;
        }
        if stop.load(std::sync::atomic::Ordering::SeqCst) && i + 1 < done + a.episodes {
            bar.finish_and_clear();
            save(&a.save, &agent, a.method, a.seed, i + 1, &params)?;
            let left = done + a.episodes - (i + 1);
            bail!("interrupted after {} episodes: checkpoint in {}; go on with --load {} --episodes {left}", i + 1, a.save.display(), a.save.display());
        }
    }
    bar.finish_and_clear();
    save(&a.save, &agent, a.method, a.seed, done + a.episodes, &params)?;
    println!("checkpoint: {} ({} episodes, {} updates)", a.save.display(), done + a.episodes, agent.updates());
    Ok(())
}
