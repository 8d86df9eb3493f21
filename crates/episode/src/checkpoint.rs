//! Checkpoints and episode lines, shared by `sarcoach train`, `sarcoach reproduce` and the learner
//! node: a learner saved as safetensors (networks, optimisers; the replay buffer beside them) plus
//! `checkpoint.json` (counters, generator state, resolved parameters, commit), and the one JSON
//! line per finished episode both report.

use crate::episode::Method;
use crate::{git_commit, params_hash};
use anyhow::{Context, Result, bail};
use sarcoach_learn::{Agent, Counters, ReplayState};
use std::path::Path;

/// One finished episode as `sarcoach train` and the learner node report it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeLine {
    /// Episode index (its world is `world_seed(seed, episode)`).
    pub episode: u64,
    /// Outcome.
    pub outcome: sarcoach_sim::Outcome,
    /// Steps.
    pub steps: u32,
    /// Undiscounted return.
    #[serde(rename = "return")]
    pub ret: f64,
    /// Gradient steps during the episode.
    pub updates: u64,
    /// FNV-1a of the bits of every vehicle position, start included: equal hashes, equal paths.
    pub path_hash: String,
}

impl EpisodeLine {
    /// The line of episode `index`, `e`.
    pub fn of(index: u64, e: &crate::controller::Episode) -> Self {
        EpisodeLine {
            episode: index,
            outcome: e.outcome,
            steps: e.steps,
            ret: e.ret,
            updates: e.updates,
            path_hash: path_hash(&e.path),
        }
    }
}

impl std::fmt::Display for EpisodeLine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "episode {}: {:?} after {} steps, return {:.1}, {} updates",
            self.episode, self.outcome, self.steps, self.ret, self.updates
        )
    }
}

/// FNV-1a over the little-endian bits of x then y of every point.
pub fn path_hash<'a>(points: impl IntoIterator<Item = &'a sarcoach_core::Point2<f64>>) -> String {
    let bytes = points.into_iter().flat_map(|p| {
        p.x.to_bits()
            .to_le_bytes()
            .into_iter()
            .chain(p.y.to_bits().to_le_bytes())
    });
    format!("{:016x}", crate::fnv1a(bytes))
}

/// Appends one JSON line to `out` (created if missing).
pub fn append_line(out: &Path, line: &EpisodeLine) -> Result<()> {
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(out)
        .with_context(|| format!("opening {}", out.display()))?;
    writeln!(f, "{}", serde_json::to_string(line)?)
        .with_context(|| format!("writing {}", out.display()))
}

/// What `checkpoint.json` holds besides the tensors.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub struct CheckpointMeta {
    /// Method trained.
    pub method: Method,
    /// Run seed.
    pub seed: u64,
    /// Training episodes so far.
    pub episodes: u64,
    /// Learner counters and generator state.
    pub counters: Counters,
    /// Ring state of the replay buffer saved in `replay.safetensors` (absent in checkpoints
    /// written before replay was saved: those resume with an empty buffer).
    #[serde(default)]
    pub replay: Option<ReplayState>,
    /// Fingerprint of the resolved parameters.
    pub params_hash: String,
    /// The resolved parameters of the process that wrote it: a run's whole set
    /// (`sarcoach_config::Params`: `sarcoach train`, `reproduce`), or the learner node's `/**` and
    /// `learner` blocks (`sarcoach_config::LearnerSide`: it loads no other node's).
    pub params: serde_json::Value,
    /// Commit of the code that wrote it.
    pub git_commit: String,
}

/// Writes `agent` to `dir/model.safetensors` (networks, optimisers), `dir/replay.safetensors`
/// (the replay buffer, when not empty) and `dir/checkpoint.json`. Loaded with [`load`], training
/// goes on exactly as if it had not stopped.
pub fn save(
    dir: &Path,
    agent: &Agent,
    method: Method,
    seed: u64,
    episodes: u64,
    params: &impl serde::Serialize,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let (tensors, counters) = agent.checkpoint()?;
    let model = dir.join(MODEL_FILE);
    candle_core::safetensors::save(&tensors, &model)
        .with_context(|| format!("writing {}", model.display()))?;
    let (replay, state) = agent.replay_checkpoint()?;
    let replay_file = dir.join(REPLAY_FILE);
    if state.len > 0 {
        candle_core::safetensors::save(&replay, &replay_file)
            .with_context(|| format!("writing {}", replay_file.display()))?;
    } else if replay_file.exists() {
        std::fs::remove_file(&replay_file)
            .with_context(|| format!("removing the stale {}", replay_file.display()))?;
    }
    let meta = CheckpointMeta {
        method,
        seed,
        episodes,
        counters,
        replay: Some(state),
        params_hash: params_hash(params)?,
        params: serde_json::to_value(params)?,
        git_commit: git_commit(),
    };
    let json = dir.join("checkpoint.json");
    std::fs::write(&json, serde_json::to_string_pretty(&meta)? + "\n")
        .with_context(|| format!("writing {}", json.display()))?;
    Ok(())
}

/// Writes `agent`'s networks and optimiser state (`dir/model.safetensors`) and its
/// `checkpoint.json`, without the replay buffer: a trained policy to ship and deploy. Loaded
/// with [`load`], the learner starts from these weights with an empty replay buffer.
pub fn save_policy(
    dir: &Path,
    agent: &Agent,
    method: Method,
    seed: u64,
    episodes: u64,
    params: &impl serde::Serialize,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let (tensors, counters) = agent.checkpoint()?;
    let model = dir.join(MODEL_FILE);
    candle_core::safetensors::save(&tensors, &model)
        .with_context(|| format!("writing {}", model.display()))?;
    let meta = CheckpointMeta {
        method,
        seed,
        episodes,
        counters,
        replay: None,
        params_hash: params_hash(params)?,
        params: serde_json::to_value(params)?,
        git_commit: git_commit(),
    };
    let json = dir.join("checkpoint.json");
    std::fs::write(&json, serde_json::to_string_pretty(&meta)? + "\n")
        .with_context(|| format!("writing {}", json.display()))?;
    Ok(())
}

/// Reads a checkpoint directory of a `method` learner into `agent`; returns its metadata.
pub fn load(dir: &Path, agent: &mut Agent, method: Method) -> Result<CheckpointMeta> {
    let json = dir.join("checkpoint.json");
    let text =
        std::fs::read_to_string(&json).with_context(|| format!("reading {}", json.display()))?;
    let meta: CheckpointMeta = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a sarcoach checkpoint", json.display()))?;
    if meta.method != method {
        bail!(
            "{}: a {} checkpoint, not {}",
            json.display(),
            meta.method.name(),
            method.name()
        );
    }
    let model = dir.join(MODEL_FILE);
    let tensors = candle_core::safetensors::load(&model, &candle_core::Device::Cpu)
        .with_context(|| format!("reading {}", model.display()))?;
    agent
        .restore(&tensors, &meta.counters)
        .with_context(|| format!("loading {}", model.display()))?;
    if let Some(state) = &meta.replay {
        let file = dir.join(REPLAY_FILE);
        let tensors = if state.len > 0 {
            candle_core::safetensors::load(&file, &candle_core::Device::Cpu).with_context(|| {
                format!("reading {} ({} transitions)", file.display(), state.len)
            })?
        } else {
            Default::default()
        };
        agent
            .restore_replay(&tensors, state)
            .with_context(|| format!("loading {}", file.display()))?;
    }
    Ok(meta)
}

/// Networks and optimiser state in a checkpoint directory.
pub const MODEL_FILE: &str = "model.safetensors";
/// The replay buffer in a checkpoint directory.
pub const REPLAY_FILE: &str = "replay.safetensors";

/// A guided learner's parameters beside its checkpoint (docs/design.md §L11, §L12).
pub const GUIDANCE_FILE: &str = "guidance.json";

/// Writes a guided learner's parameters beside its checkpoint in `dir`.
pub fn write_guidance(dir: &Path, g: &sarcoach_learn::GuidanceParams) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let f = dir.join(GUIDANCE_FILE);
    std::fs::write(&f, serde_json::to_string_pretty(g)? + "\n")
        .with_context(|| format!("writing {}", f.display()))
}

/// The guidance parameters saved beside the checkpoint in `dir`, checked.
pub fn read_guidance(dir: &Path) -> Result<sarcoach_learn::GuidanceParams> {
    let f = dir.join(GUIDANCE_FILE);
    let text = std::fs::read_to_string(&f).with_context(|| {
        format!(
            "{}: a guided learner keeps its parameters in {GUIDANCE_FILE}",
            dir.display()
        )
    })?;
    let g: sarcoach_learn::GuidanceParams = serde_json::from_str(&text)
        .with_context(|| format!("{}: not guidance parameters", f.display()))?;
    g.validate().with_context(|| format!("{}", f.display()))?;
    Ok(g)
}
