//! `sarcoach train`: trains one learner for a number of episodes on one scenario, saving a
//! checkpoint (safetensors + JSON) that `--load` resumes from and the learner node deploys.

use crate::episode::{self, Method};
use crate::{ScenarioArgs, coaching};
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
    /// beside the first parameter file]; read only by the jump-start and guided methods.
    #[arg(long)]
    coaching_file: Option<PathBuf>,
}

/// File of the jump-start schedule's state beside a checkpoint.
pub const JUMP_START_FILE: &str = "jump_start.json";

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
    let p = coaching::load(&a.scenario, a.coaching_file.as_deref())?;
    episode_jump::JumpStart::new(p.jump_start).context("coaching.jump_start")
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
    // A guided learner goes on with the values it started with.
    let guidance = if !a.method.guided() {
        None
    } else if let Some(dir) = &a.load {
        coaching::equip(
            &mut agent,
            a.method,
            sarcoach_episode::checkpoint::read_guidance(dir)?,
        )?
    } else {
        let p = coaching::load(&a.scenario, a.coaching_file.as_deref())?;
        coaching::equip(&mut agent, a.method, p.guidance())?
    };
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
        if let Some(g) = &guidance {
            sarcoach_episode::checkpoint::write_guidance(&a.save, g)?;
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
