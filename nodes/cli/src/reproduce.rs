//! `sarcoach reproduce`: the paper's three evaluation regimes (§IV-C) as one sweep of independent
//! units — a no-pretraining deployment episode, or a training run with its frozen evaluations —
//! run in parallel, appended to `runs.jsonl` as they finish (a rerun skips what is there),
//! shardable across machines, and rendered into Tables II–VI and Figs. 1–2.

use crate::episode::{self, Method, Policy};
use crate::run::{git_commit, params_hash, read_numbered_lines, repair_tail};
use crate::summary::{self, EpisodeRecord, Row};
use crate::{ParamsArgs, plots};
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use sarcoach_config::Params;
use sarcoach_core::ActionSpace;
use sarcoach_sim::{Outcome, Task};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Count presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PresetName {
    /// The paper's counts (§IV-C): hundreds of core-hours; shard it.
    Paper,
    /// Scaled counts for one 2-core machine in under an hour.
    Quick,
    /// A few seconds: every method in every regime, for CI.
    Smoke,
}

/// The counts of one preset.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Preset {
    /// Name.
    pub name: PresetName,
    /// Seeds of the no-pretraining regime.
    pub deploy_seeds: u64,
    /// Maps per seed and configuration (N_maps).
    pub deploy_maps: u64,
    /// Seeds of the training regimes.
    pub train_seeds: u64,
    /// Limited-pretraining budgets, episodes (evaluated after each).
    pub limited_budgets: Vec<u64>,
    /// Held-out test maps (N_test).
    pub test_maps: u64,
    /// Training episodes of the generalization regime.
    pub generalization_episodes: u64,
    /// A training unit saves its learner and progress every this many episodes (0: never), so
    /// that a killed sweep resumes inside the unit.
    pub checkpoint_every: u64,
    /// What else the preset changes, in words (recorded with the results).
    pub notes: &'static str,
}

impl Preset {
    /// The counts of `name`.
    pub fn of(name: PresetName) -> Preset {
        match name {
            PresetName::Paper => Preset {
                name,
                deploy_seeds: 5,
                deploy_maps: 50,
                train_seeds: 5,
                limited_budgets: vec![1000, 2000],
                test_maps: 200,
                generalization_episodes: 5000,
                checkpoint_every: 100,
                notes: "the paper's counts (§IV-C)",
            },
            PresetName::Quick => Preset {
                name,
                deploy_seeds: 5,
                deploy_maps: 10,
                train_seeds: 3,
                limited_budgets: vec![20, 40],
                test_maps: 20,
                generalization_episodes: 60,
                checkpoint_every: 0,
                notes: "no-pretraining 5 seeds × 10 maps (paper 5 × 50); training budgets 20/40 \
                        (paper 1000/2000) and 60 (paper 5000) episodes, 3 seeds (paper 5), 20 test maps (paper 200); \
                        networks, batch and every other parameter as shipped",
            },
            PresetName::Smoke => Preset {
                name,
                deploy_seeds: 1,
                deploy_maps: 1,
                train_seeds: 1,
                limited_budgets: vec![1, 2],
                test_maps: 1,
                generalization_episodes: 2,
                checkpoint_every: 0,
                notes: "CI smoke run: 16-unit networks, batch 8, learning from step 4, T_max = 60",
            },
        }
    }

    /// Parameter changes of the preset (only the smoke preset has any).
    fn adjust(&self, p: &mut Params) {
        if self.name == PresetName::Smoke {
            p.learner.network.hidden_units = 16;
            p.learner.training.batch_size = 8;
            p.learner.dqn.schedule.learning_starts = 4;
            p.learner.sac.schedule.learning_starts = 4;
            p.common.mission.max_steps = 60;
        }
    }
}

/// The scenario of an episode: mission, ρ, K, v_tar.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scenario {
    /// Mission.
    pub task: Task,
    /// ρ.
    pub density: f64,
    /// K.
    pub num_goals: usize,
    /// v_tar.
    pub target_speed_mps: f64,
}

impl Scenario {
    fn label(&self) -> String {
        match self.task {
            Task::MultiGoal => format!("multi-goal-rho{}-K{}", self.density, self.num_goals),
            Task::MovingTarget => format!("moving-target-rho{}-v{}", self.density, self.target_speed_mps),
        }
    }

    fn params(&self, base: &Params) -> Result<Params> {
        let mut p = base.clone();
        p.simulator.scenario.task = self.task;
        p.simulator.world.obstacle_density = self.density;
        p.simulator.scenario.num_goals = self.num_goals;
        p.simulator.scenario.target_speed_mps = self.target_speed_mps;
        p.validate().with_context(|| format!("scenario {}", self.label()))?;
        Ok(p)
    }
}

/// Groups of units and the tables and figures they feed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Group {
    /// No-pretraining, multi-goal, by density: Fig. 1.
    DeployMultiGoal,
    /// No-pretraining, moving target, by target speed: Tables II and III.
    DeployMovingTarget,
    /// Limited pretraining, multi-goal: Table IV.
    LimitedMultiGoal,
    /// Limited pretraining, moving target: Table V.
    LimitedMovingTarget,
    /// Train 5000, test shifted: Table VI and Fig. 2.
    Generalization,
}

/// Every group.
const ALL_GROUPS: [Group; 5] = [Group::DeployMultiGoal, Group::DeployMovingTarget, Group::LimitedMultiGoal, Group::LimitedMovingTarget, Group::Generalization];

/// Output names `--only` accepts (besides `all`).
const OUTPUTS: [(&str, Group); 7] = [
    ("fig1", Group::DeployMultiGoal),
    ("table2", Group::DeployMovingTarget),
    ("table3", Group::DeployMovingTarget),
    ("table4", Group::LimitedMultiGoal),
    ("table5", Group::LimitedMovingTarget),
    ("table6", Group::Generalization),
    ("fig2", Group::Generalization),
];

#[derive(Debug, Clone, PartialEq)]
enum Work {
    Deploy {
        scenario: Scenario,
        map: u64,
    },
    /// `space`: the action space of an advisor-only row (the learners' is fixed by the method).
    Train {
        train: Scenario,
        eval: Scenario,
        episodes: u64,
        eval_after: Vec<u64>,
        test_maps: u64,
        space: ActionSpace,
    },
}

#[derive(Debug, Clone)]
struct Unit {
    group: Group,
    method: Method,
    seed: u64,
    work: Work,
}

impl Unit {
    fn key(&self) -> String {
        let g = serde_json::to_value(self.group).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default();
        match &self.work {
            Work::Deploy { scenario, map } => format!("{g}/{}/{}/seed{}/map{map}", scenario.label(), self.method.name(), self.seed),
            Work::Train { train, eval, episodes, .. } => {
                format!("{g}/{}-to-{}/{}/seed{}/train{episodes}", train.label(), eval.label(), self.method.name(), self.seed)
            }
        }
    }

    /// The scenario it is judged in (a training unit's test scenario).
    fn scenario(&self) -> Scenario {
        match &self.work {
            Work::Deploy { scenario, .. } => *scenario,
            Work::Train { eval, .. } => *eval,
        }
    }

    /// Relative cost for the progress bar (episodes run).
    fn weight(&self) -> u64 {
        match &self.work {
            Work::Deploy { .. } => 1,
            // The advisor-only policy trains nothing: only its evaluations run.
            Work::Train { episodes, eval_after, test_maps, .. } => (if self.method == Method::AdvisorOnly { 0 } else { *episodes }) + eval_after.len() as u64 * test_maps,
        }
    }
}

/// One training episode, for the learning curves.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainEpisode {
    /// Outcome.
    pub outcome: Outcome,
    /// Steps.
    pub steps: u32,
    /// Return.
    #[serde(rename = "return")]
    pub ret: f64,
}

/// The frozen evaluation after a training budget.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Evaluation {
    /// Training episodes before this evaluation.
    pub after_episodes: u64,
    /// One record per test map.
    pub episodes: Vec<EpisodeRecord>,
}

/// One line of `runs.jsonl`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Record {
    /// A no-pretraining deployment episode.
    Deploy {
        /// Unit key.
        key: String,
        /// Group.
        group: Group,
        /// The episode.
        episode: EpisodeRecord,
    },
    /// A training run and its evaluations.
    Train {
        /// Unit key.
        key: String,
        /// Group.
        group: Group,
        /// Method.
        method: Method,
        /// Seed.
        seed: u64,
        /// Training scenario.
        train: Scenario,
        /// Test scenario.
        eval: Scenario,
        /// Every training episode in order.
        curve: Vec<TrainEpisode>,
        /// Gradient steps over the training.
        updates: u64,
        /// Frozen evaluations.
        evaluations: Vec<Evaluation>,
        /// Fingerprint of the resolved parameters.
        params_hash: String,
    },
}

impl Record {
    fn key(&self) -> &str {
        match self {
            Record::Deploy { key, .. } | Record::Train { key, .. } => key,
        }
    }

    fn params_hash(&self) -> &str {
        match self {
            Record::Deploy { episode, .. } => &episode.params_hash,
            Record::Train { params_hash, .. } => params_hash,
        }
    }
}

/// Arguments of `sarcoach reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Count preset.
    #[arg(long, value_enum, default_value = "quick")]
    preset: PresetName,
    /// Only these outputs (comma-separated: fig1, table2, …, table6, fig2, all).
    #[arg(long, value_delimiter = ',', default_value = "all")]
    only: Vec<String>,
    /// Run shard i of n (`i/n`, 0-based): a deterministic subset of the units by key hash.
    #[arg(long)]
    shard: Option<String>,
    /// Output directory [default: results/<preset>].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads, one unit each [default: all cores].
    #[arg(long)]
    jobs: Option<usize>,
    /// Save each training unit's learner and progress every N episodes under `<out>/partial/`
    /// (0: never) [default: the preset's: paper 100, quick and smoke 0]. A killed or interrupted
    /// sweep then goes on inside the unit, exactly as if it had not stopped.
    #[arg(long)]
    checkpoint_every: Option<u64>,
    /// Render the tables and figures from what is in runs.jsonl without running anything.
    #[arg(long)]
    render_only: bool,
    /// Only these methods (comma-separated, as `--method`) [default: every method of each output].
    #[arg(long, value_enum, value_delimiter = ',')]
    methods: Vec<Method>,
    /// Only units whose scenario is one of these (comma-separated labels as in the unit keys, e.g.
    /// `moving-target-rho0.2-v2,multi-goal-rho0.2-K3`; a training unit matches by its test scenario).
    #[arg(long, value_delimiter = ',')]
    scenarios: Vec<String>,
    /// Seeds per row in every regime, instead of the preset's (recorded in run.json).
    #[arg(long)]
    seeds: Option<u64>,
    /// No-pretraining maps per seed and row (N_maps), instead of the preset's.
    #[arg(long)]
    maps: Option<u64>,
    /// Held-out test maps (N_test), instead of the preset's.
    #[arg(long)]
    test_maps: Option<u64>,
    #[command(flatten)]
    source: ParamsArgs,
}

/// Arguments of `sarcoach merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Preset the shards ran (for the titles and counts).
    #[arg(long, value_enum, default_value = "paper")]
    preset: PresetName,
    /// Output directory (its runs.jsonl receives the union).
    #[arg(long)]
    out: PathBuf,
    /// Shard directories or runs.jsonl files.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
}

fn groups(only: &[String]) -> Result<HashSet<Group>> {
    let mut g = HashSet::new();
    for o in only {
        let o = o.trim();
        if o == "all" {
            g.extend(ALL_GROUPS);
            continue;
        }
        match OUTPUTS.iter().find(|(n, _)| *n == o) {
            Some((_, x)) => {
                g.insert(*x);
            }
            None => bail!("--only: unknown output `{o}` (expected all, {})", OUTPUTS.map(|(n, _)| n).join(", ")),
        }
    }
    Ok(g)
}

fn parse_shard(s: &str) -> Result<(u64, u64)> {
    let err = || anyhow::anyhow!("--shard {s}: expected i/n with 0 <= i < n, e.g. 0/8");
    let (i, n) = s.split_once('/').ok_or_else(err)?;
    let (i, n): (u64, u64) = (i.trim().parse().map_err(|_| err())?, n.trim().parse().map_err(|_| err())?);
    if n == 0 || i >= n {
        return Err(err());
    }
    Ok((i, n))
}

fn fnv(s: &str) -> u64 {
    crate::fnv1a(s.bytes())
}

fn multi(density: f64, num_goals: usize) -> Scenario {
    Scenario { task: Task::MultiGoal, density, num_goals, target_speed_mps: 0.0 }
}

fn moving(density: f64, v: f64) -> Scenario {
    Scenario { task: Task::MovingTarget, density, num_goals: 0, target_speed_mps: v }
}

/// The scenarios of §IV (the unused K or v_tar is taken from the shipped params).
fn complete(s: Scenario, base: &Params) -> Scenario {
    match s.task {
        Task::MultiGoal => Scenario { target_speed_mps: base.simulator.scenario.target_speed_mps, ..s },
        Task::MovingTarget => Scenario { num_goals: base.simulator.scenario.num_goals, ..s },
    }
}

fn units(preset: &Preset, wanted: &HashSet<Group>, base: &Params) -> Vec<Unit> {
    let mut out = Vec::new();
    let deploy = |out: &mut Vec<Unit>, group, scenario: Scenario, methods: &[Method]| {
        for &method in methods {
            for seed in 0..preset.deploy_seeds {
                for map in 0..preset.deploy_maps {
                    out.push(Unit { group, method, seed, work: Work::Deploy { scenario: complete(scenario, base), map } });
                }
            }
        }
    };
    // Every learner of a table, then the advisor-only policy beside them (the frozen H-policies
    // keep its arbitration, design L2): deterministic and flown on the same test maps whatever
    // the seed, so one seed of it, and nothing to train.
    let train = |out: &mut Vec<Unit>, group, tr: Scenario, ev: Scenario, episodes: u64, eval_after: Vec<u64>, methods: &[Method], advisor: ActionSpace| {
        for &method in methods.iter().chain([&AdvisorOnly]) {
            let seeds = if method == AdvisorOnly { 1 } else { preset.train_seeds };
            for seed in 0..seeds {
                let space = method.space(advisor);
                let work = Work::Train { train: complete(tr, base), eval: complete(ev, base), episodes, eval_after: eval_after.clone(), test_maps: preset.test_maps, space };
                out.push(Unit { group, method, seed, work });
            }
        }
    };
    use Method::*;
    if wanted.contains(&Group::Generalization) {
        let n = preset.generalization_episodes;
        train(&mut out, Group::Generalization, multi(0.2, 2), multi(0.3, 3), n, vec![n], &[Dqn, Hdqn, Sac, Hsac], ActionSpace::Continuous);
        train(&mut out, Group::Generalization, moving(0.2, 2.0), moving(0.3, 3.0), n, vec![n], &[Sac, Hsac, HsacNoMaer], ActionSpace::Continuous);
    }
    let last = preset.limited_budgets.iter().copied().max().unwrap_or(0);
    if wanted.contains(&Group::LimitedMultiGoal) {
        train(&mut out, Group::LimitedMultiGoal, multi(0.2, 3), multi(0.2, 3), last, preset.limited_budgets.clone(), &[Dqn, Hdqn], ActionSpace::Discrete);
    }
    if wanted.contains(&Group::LimitedMovingTarget) {
        train(&mut out, Group::LimitedMovingTarget, moving(0.2, 2.0), moving(0.2, 2.0), last, preset.limited_budgets.clone(), &[Sac, Hsac], ActionSpace::Continuous);
    }
    if wanted.contains(&Group::DeployMultiGoal) {
        for rho in [0.1, 0.2, 0.3] {
            deploy(&mut out, Group::DeployMultiGoal, multi(rho, 3), &[Dqn, Hdqn, Sac, Hsac, AdvisorOnly]);
        }
    }
    if wanted.contains(&Group::DeployMovingTarget) {
        deploy(&mut out, Group::DeployMovingTarget, moving(0.2, 2.0), &[Sac, Hsac, AdvisorOnly, HsacNoMaer]);
        for v in [1.0, 3.0] {
            deploy(&mut out, Group::DeployMovingTarget, moving(0.2, v), &[Sac, Hsac]);
        }
    }
    out
}

/// Tag of the held-out test maps: test map j is world `world_seed(TEST_STREAM, j)` for every
/// seed and method, and never a training world (checked).
const TEST_STREAM: u64 = 0x7E5_75E7;

fn test_world(j: u64) -> u64 {
    episode::world_seed(TEST_STREAM, j)
}

/// The frozen evaluation of Tables IV–VI: `agent` (None: the advisor-only policy) of a unit of
/// `method` and run seed `seed` flown, without learning, on the first `test_maps` held-out test
/// maps (their worlds disjoint from every training world), one record per map; `tick` after each.
#[allow(clippy::too_many_arguments)]
pub fn frozen_evaluation(
    params: &Params,
    method: Method,
    space: ActionSpace,
    seed: u64,
    mut agent: Option<&mut sarcoach_learn::Agent>,
    test_maps: u64,
    hash: &str,
    mut tick: impl FnMut(),
) -> Result<Vec<EpisodeRecord>> {
    let mut out = Vec::new();
    for j in 0..test_maps {
        let ws = test_world(j);
        let e = match agent.as_deref_mut() {
            None => episode::run_episode(params, Policy::Advisor(space), ws)?,
            Some(a) => episode::run_episode(params, Policy::Frozen { agent: a, seed: episode::eval_seed(seed, j) }, ws)?,
        };
        out.push(EpisodeRecord::new(params, method, space, seed, j, ws, &e, hash));
        tick();
    }
    Ok(out)
}

/// Where and how often training units checkpoint, and the flag that stops them.
struct Partial<'a> {
    /// `<out>/partial`.
    dir: PathBuf,
    /// Episodes between checkpoints (0: never).
    every: u64,
    /// Set by SIGINT/SIGTERM: a training unit checkpoints at the next episode and stops.
    stop: &'a AtomicBool,
    /// `<out>/policies`: each learner's weights at each of its evaluations.
    policies: PathBuf,
}

/// The progress of a training unit at a checkpoint (its learner is saved beside it).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct Progress {
    key: String,
    params_hash: String,
    episodes_done: u64,
    curve: Vec<TrainEpisode>,
    updates: u64,
    evaluations: Vec<Evaluation>,
}

/// The unit stopped at a checkpoint because a stop was asked for.
#[derive(Debug)]
struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("interrupted; its progress is saved")
    }
}

impl std::error::Error for Interrupted {}

impl Partial<'_> {
    fn unit_dir(&self, key: &str) -> PathBuf {
        self.dir.join(format!("{:016x}", fnv(key)))
    }

    /// Progress and learner of `key` saved by an earlier run with these parameters.
    fn load(&self, key: &str, hash: &str, agent: &mut Option<sarcoach_learn::Agent>, method: Method) -> Result<Option<Progress>> {
        let dir = self.unit_dir(key);
        let file = dir.join("progress.json");
        if !file.exists() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
        let p: Progress = serde_json::from_str(&text).with_context(|| format!("{}: not a training checkpoint", file.display()))?;
        if p.key != key || p.params_hash != hash {
            bail!("{} belongs to `{}` with params {}, not `{key}` with {hash}; remove it", file.display(), p.key, p.params_hash);
        }
        if let Some(a) = agent.as_mut() {
            crate::train::load(&dir.join("learner"), a, method)?;
        }
        Ok(Some(p))
    }

    /// Saves `progress` and the learner; a new checkpoint replaces the old one only once whole.
    fn save(&self, p: &Progress, agent: &Option<sarcoach_learn::Agent>, method: Method, seed: u64, params: &Params) -> Result<()> {
        let dir = self.unit_dir(&p.key);
        let tmp = dir.with_extension("tmp");
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).with_context(|| format!("removing {}", tmp.display()))?;
        }
        std::fs::create_dir_all(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        if let Some(a) = agent {
            crate::train::save(&tmp.join("learner"), a, method, seed, p.episodes_done, params)?;
        }
        std::fs::write(tmp.join("progress.json"), serde_json::to_string(p)? + "\n").with_context(|| format!("writing {}", tmp.display()))?;
        self.remove(&p.key)?;
        std::fs::rename(&tmp, &dir).with_context(|| format!("renaming {} to {}", tmp.display(), dir.display()))?;
        Ok(())
    }

    /// Writes the learner of unit `key` as evaluated by `e` to `<policies>/<key>/after<N>/`:
    /// weights and optimiser state without the replay buffer ([`crate::train::save_policy`]) and
    /// `evaluation.json`, what the frozen evaluation measured. Reading the agent changes nothing.
    fn export(&self, key: &str, agent: &sarcoach_learn::Agent, method: Method, seed: u64, params: &Params, e: &Evaluation) -> Result<()> {
        let dir = self.policies.join(key).join(format!("after{}", e.after_episodes));
        crate::train::save_policy(&dir, agent, method, seed, e.after_episodes, params)?;
        let n = e.episodes.len().max(1) as f64;
        let rate = |o: Outcome| e.episodes.iter().filter(|r| r.outcome == o).count() as f64 / n;
        let summary = serde_json::json!({
            "unit": key,
            "after_episodes": e.after_episodes,
            "test_maps": e.episodes.len(),
            "success": rate(Outcome::Success),
            "collision": rate(Outcome::Collision),
            "battery": rate(Outcome::BatteryDepleted),
            "timeout": rate(Outcome::Timeout),
            "mean_return": e.episodes.iter().map(|r| r.ret).sum::<f64>() / n,
        });
        let file = dir.join("evaluation.json");
        std::fs::write(&file, serde_json::to_string_pretty(&summary)? + "\n").with_context(|| format!("writing {}", file.display()))?;
        Ok(())
    }

    /// Drops the checkpoint of `key` (its record is written).
    fn remove(&self, key: &str) -> Result<()> {
        let dir = self.unit_dir(key);
        if dir.exists() {
            std::fs::remove_dir_all(&dir).with_context(|| format!("removing {}", dir.display()))?;
        }
        Ok(())
    }
}

fn run_unit(base: &Params, u: &Unit, hash: &str, bar: &ProgressBar, partial: &Partial<'_>) -> Result<Record> {
    let key = u.key();
    match &u.work {
        Work::Deploy { scenario, map } => {
            let p = scenario.params(base)?;
            let space = u.method.space(ActionSpace::Continuous);
            let e = episode::deploy(&p, u.method, space, u.seed, *map)?;
            let episode = EpisodeRecord::new(&p, u.method, space, u.seed, *map, episode::world_seed(u.seed, *map), &e, hash);
            bar.inc(1);
            Ok(Record::Deploy { key, group: u.group, episode })
        }
        Work::Train { train, eval, episodes, eval_after, test_maps, space } => {
            let (pt, pe) = (train.params(base)?, eval.params(base)?);
            let space = u.method.space(*space);
            let train_worlds: HashSet<u64> = (0..*episodes).map(|i| episode::world_seed(u.seed, i)).collect();
            if let Some(j) = (0..*test_maps).find(|&j| train_worlds.contains(&test_world(j))) {
                bail!("test map {j} coincides with a training world of seed {}", u.seed);
            }
            let mut agent = episode::new_agent(&pt, u.method, episode::agent_seed(u.seed, u64::MAX))?;
            let mut curve = Vec::with_capacity(*episodes as usize);
            let mut evaluations = Vec::new();
            let evaluate = |agent: &mut Option<sarcoach_learn::Agent>, after: u64| -> Result<Evaluation> {
                let episodes = frozen_evaluation(&pe, u.method, space, u.seed, agent.as_mut(), *test_maps, hash, || bar.inc(1))?;
                Ok(Evaluation { after_episodes: after, episodes })
            };
            let mut updates = 0;
            let mut first = 0;
            if let Some(p) = partial.load(&key, hash, &mut agent, u.method)? {
                bar.inc(p.episodes_done + p.evaluations.len() as u64 * test_maps);
                (first, curve, updates, evaluations) = (p.episodes_done, p.curve, p.updates, p.evaluations);
            }
            // The advisor-only row: nothing learns, so no training episodes; the evaluations only.
            let first = if agent.is_none() {
                for &after in eval_after {
                    evaluations.push(evaluate(&mut agent, after)?);
                }
                *episodes
            } else {
                first
            };
            for i in first..*episodes {
                let ws = episode::world_seed(u.seed, i);
                let e = match agent.as_mut() {
                    None => episode::run_episode(&pt, Policy::Advisor(space), ws)?,
                    Some(a) => episode::run_episode(&pt, Policy::Learner { agent: a, explore: true }, ws)?,
                };
                updates += e.updates;
                curve.push(TrainEpisode { outcome: e.outcome, steps: e.steps, ret: e.ret });
                bar.inc(1);
                if eval_after.contains(&(i + 1)) {
                    let e = evaluate(&mut agent, i + 1)?;
                    if let Some(a) = &agent {
                        partial.export(&key, a, u.method, u.seed, &pt, &e)?;
                    }
                    evaluations.push(e);
                }
                let done = i + 1;
                let stopping = partial.stop.load(Ordering::SeqCst);
                if done < *episodes && (stopping || (partial.every > 0 && done % partial.every == 0)) {
                    let p = Progress { key: key.clone(), params_hash: hash.into(), episodes_done: done, curve: curve.clone(), updates, evaluations: evaluations.clone() };
                    partial.save(&p, &agent, u.method, u.seed, &pt)?;
                    if stopping {
                        return Err(Interrupted.into());
                    }
                }
            }
            Ok(Record::Train { key, group: u.group, method: u.method, seed: u.seed, train: *train, eval: *eval, curve, updates, evaluations, params_hash: hash.into() })
        }
    }
}

/// The records of `path`, one per unit: a line repeating an earlier record of its unit exactly
/// (shards concatenated twice, say) is dropped with a note; a second, different record of a unit,
/// or records made with different parameters, are errors that name both lines.
fn read_records(path: &Path) -> Result<Vec<Record>> {
    let mut first: HashMap<String, (usize, usize)> = HashMap::new();
    let mut out: Vec<Record> = Vec::new();
    let mut hash: Option<(usize, String)> = None;
    let mut repeated = 0;
    for (n, r) in read_numbered_lines::<Record>(path, "a run record")? {
        match &hash {
            Some((m, h)) if h != r.params_hash() => {
                bail!("{}: line {n} (`{}`) was made with params {}, line {m} with {h}: one runs.jsonl holds one parameter set; split them", path.display(), r.key(), r.params_hash())
            }
            Some(_) => {}
            None => hash = Some((n, r.params_hash().to_string())),
        }
        match first.get(r.key()) {
            Some(&(_, i)) if out[i] == r => repeated += 1,
            Some(&(m, _)) => bail!("{}: lines {m} and {n} hold different records of unit `{}`; keep one", path.display(), r.key()),
            None => {
                first.insert(r.key().to_string(), (n, out.len()));
                out.push(r);
            }
        }
    }
    if repeated > 0 {
        eprintln!("note: {}: {repeated} line(s) repeat an earlier record exactly and are counted once", path.display());
    }
    Ok(out)
}

fn base_params(source: &ParamsArgs, preset: &Preset) -> Result<Params> {
    let p = adjusted(source.load()?, preset);
    p.validate().context("preset adjustments")?;
    Ok(p)
}

/// `p` with the preset's parameter changes.
fn adjusted(mut p: Params, preset: &Preset) -> Params {
    preset.adjust(&mut p);
    p
}

/// `sarcoach reproduce`.
pub fn reproduce(a: &ReproduceArgs) -> Result<()> {
    let mut preset = Preset::of(a.preset);
    for (flag, v) in [("--seeds", a.seeds), ("--maps", a.maps), ("--test-maps", a.test_maps)] {
        if v == Some(0) {
            bail!("{flag} 0: at least 1 is needed");
        }
    }
    if let Some(n) = a.seeds {
        (preset.deploy_seeds, preset.train_seeds) = (n, n);
    }
    preset.deploy_maps = a.maps.unwrap_or(preset.deploy_maps);
    preset.test_maps = a.test_maps.unwrap_or(preset.test_maps);
    let base = base_params(&a.source, &preset)?;
    let hash = params_hash(&base)?;
    let name = serde_json::to_value(a.preset)?.as_str().unwrap_or("preset").to_string();
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("results").join(&name));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let jsonl = out.join("runs.jsonl");
    let wanted = groups(&a.only)?;
    if !a.render_only {
        repair_tail(&jsonl)?;
        let existing = read_records(&jsonl)?;
        if let Some(r) = existing.iter().find(|r| r.params_hash() != hash) {
            bail!("{} holds `{}` run with other parameters (params {} vs {hash}); use another --out", jsonl.display(), r.key(), r.params_hash());
        }
        let done: HashSet<String> = existing.iter().map(|r| r.key().to_string()).collect();
        let mut all = units(&preset, &wanted, &base);
        if !a.methods.is_empty() {
            all.retain(|u| a.methods.contains(&u.method));
        }
        if !a.scenarios.is_empty() {
            let known: std::collections::BTreeSet<String> = all.iter().map(|u| u.scenario().label()).collect();
            if let Some(bad) = a.scenarios.iter().find(|s| !known.contains(s.as_str())) {
                bail!("--scenarios: no unit of these outputs has scenario `{bad}` (known: {})", known.into_iter().collect::<Vec<_>>().join(", "));
            }
            all.retain(|u| a.scenarios.contains(&u.scenario().label()));
        }
        if let Some(s) = &a.shard {
            let (i, n) = parse_shard(s)?;
            all.retain(|u| fnv(&u.key()) % n == i);
        }
        let total: u64 = all.iter().map(Unit::weight).sum();
        let todo: Vec<Unit> = all.into_iter().filter(|u| !done.contains(&u.key())).collect();
        let left: u64 = todo.iter().map(Unit::weight).sum();
        let provenance = serde_json::json!({
            "command": std::env::args().collect::<Vec<_>>(),
            "git_commit": git_commit(),
            "sarcoach_version": env!("CARGO_PKG_VERSION"),
            "preset": preset,
            "only": a.only,
            "methods": a.methods,
            "scenarios": a.scenarios,
            "shard": a.shard,
            "params_files": a.source.files(),
            "params_hash": hash,
            "params": base,
        });
        // A rerun with nothing left to do keeps the provenance and timing of the run that did it;
        // one that adds units (other methods, scenarios or counts) keeps the earlier runs'
        // provenance under `earlier`.
        let mut provenance = provenance;
        if let Ok(text) = std::fs::read_to_string(out.join("run.json"))
            && let Ok(mut old) = serde_json::from_str::<serde_json::Value>(&text)
        {
            let mut earlier = old.get_mut("earlier").map(serde_json::Value::take).and_then(|e| e.as_array().cloned()).unwrap_or_default();
            if let Some(o) = old.as_object_mut() {
                o.remove("earlier");
                o.remove("params");
            }
            earlier.push(old);
            provenance["earlier"] = serde_json::Value::Array(earlier);
        }
        if !todo.is_empty() || !out.join("run.json").exists() {
            std::fs::write(out.join("run.json"), serde_json::to_string_pretty(&provenance)? + "\n").with_context(|| format!("writing {}", out.join("run.json").display()))?;
        }
        let bar = ProgressBar::new(total).with_position(total - left);
        bar.set_style(ProgressStyle::with_template("reproduce {msg} [{bar:30}] {pos}/{len} episodes  {elapsed_precise} elapsed, ETA {eta_precise}")?.progress_chars("=> "));
        bar.set_message(name.clone());
        let file = std::fs::OpenOptions::new().create(true).append(true).open(&jsonl).with_context(|| format!("opening {}", jsonl.display()))?;
        let writer = Mutex::new(file);
        let started = Instant::now();
        let stop = crate::stop_on_signal()?;
        let partial = Partial { dir: out.join("partial"), every: a.checkpoint_every.unwrap_or(preset.checkpoint_every), stop: &stop, policies: out.join("policies") };
        // SIGINT/SIGTERM: no new unit starts, running training units checkpoint at their next
        // episode, and the sweep exits; rerun to go on.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(a.jobs.unwrap_or_else(crate::cores)).build()?;
        let result = pool.install(|| {
            todo.par_iter().with_max_len(1).try_for_each(|u| -> Result<()> {
                if partial.stop.load(Ordering::SeqCst) {
                    return Err(Interrupted.into());
                }
                let rec = run_unit(&base, u, &hash, &bar, &partial).with_context(|| format!("unit {}", u.key()))?;
                let line = serde_json::to_string(&rec)? + "\n";
                let mut f = writer.lock().map_err(|_| anyhow::anyhow!("record writer poisoned"))?;
                f.write_all(line.as_bytes()).with_context(|| format!("writing {}", jsonl.display()))?;
                f.flush()?;
                drop(f);
                partial.remove(&u.key())
            })
        });
        let interrupted = matches!(&result, Err(e) if e.root_cause().is::<Interrupted>());
        if !interrupted {
            result?;
        }
        bar.finish_and_clear();
        if interrupted {
            bail!("interrupted: finished units are in {}, unfinished training saved under {}; run the same command again to go on", jsonl.display(), partial.dir.display());
        }
        let wall = started.elapsed().as_secs_f64();
        if !todo.is_empty() {
            let timing = serde_json::json!({ "units_run": todo.len(), "episodes_run": left, "wall_s": wall, "jobs": pool.current_num_threads() });
            std::fs::write(out.join("timing.json"), serde_json::to_string_pretty(&timing)? + "\n")?;
        }
        eprintln!("ran {} units ({left} episodes) in {wall:.0} s", todo.len());
    }
    render(&out, &preset, &wanted)
}

/// `sarcoach merge`: the union of shard outputs, then the tables.
pub fn merge(a: &MergeArgs) -> Result<()> {
    let preset = Preset::of(a.preset);
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let target = a.out.join("runs.jsonl");
    let existing = read_records(&target)?;
    let mut seen: HashSet<String> = existing.iter().map(|r| r.key().to_string()).collect();
    let mut hash: Option<(String, String)> = existing.first().map(|r| (r.params_hash().to_string(), target.display().to_string()));
    // Every input is checked before anything is written.
    let mut lines: Vec<String> = Vec::new();
    for input in &a.inputs {
        let path = if input.is_dir() { input.join("runs.jsonl") } else { input.clone() };
        if path == target {
            continue;
        }
        // Lines are copied byte for byte (after checking that each parses).
        let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
        for (n, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let r: Record = serde_json::from_str(line).with_context(|| format!("{}:{}: not a run record", path.display(), n + 1))?;
            match &hash {
                Some((h, from)) if h != r.params_hash() => {
                    bail!("{}:{}: made with params {}, but {from} holds params {h}: shards of one sweep share their parameters; nothing was merged", path.display(), n + 1, r.params_hash())
                }
                Some(_) => {}
                None => hash = Some((r.params_hash().to_string(), format!("{}:{}", path.display(), n + 1))),
            }
            if seen.insert(r.key().to_string()) {
                lines.push(line.to_string());
            }
        }
    }
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(&target).with_context(|| format!("opening {}", target.display()))?;
    for line in &lines {
        f.write_all(line.as_bytes())?;
        f.write_all(b"\n")?;
    }
    eprintln!("merged {} new records into {}", lines.len(), target.display());
    let provenance = serde_json::json!({
        "command": std::env::args().collect::<Vec<_>>(),
        "git_commit": git_commit(),
        "sarcoach_version": env!("CARGO_PKG_VERSION"),
        "preset": preset,
        "merged_from": a.inputs,
    });
    std::fs::write(a.out.join("merge.json"), serde_json::to_string_pretty(&provenance)? + "\n").with_context(|| format!("writing {}", a.out.join("merge.json").display()))?;
    render(&a.out, &preset, &groups(&["all".to_string()])?)
}

fn deploy_rows(recs: &[&EpisodeRecord], scenario: impl Fn(&EpisodeRecord) -> bool, methods: &[Method]) -> Vec<(Method, Row)> {
    methods
        .iter()
        .filter_map(|m| {
            let r: Vec<EpisodeRecord> = recs.iter().filter(|e| e.method == m.name() && scenario(e)).map(|e| (*e).clone()).collect();
            (!r.is_empty()).then(|| (*m, summary::summarize(&r)))
        })
        .collect()
}

#[derive(Clone, Copy)]
struct Train<'a> {
    method: Method,
    train: &'a Scenario,
    curve: &'a [TrainEpisode],
    evaluations: &'a [Evaluation],
}

fn eval_rows(trains: &[Train<'_>], task: Task, after: u64, methods: &[Method]) -> Vec<(Method, Row)> {
    methods
        .iter()
        .filter_map(|m| {
            let r: Vec<EpisodeRecord> = trains
                .iter()
                .filter(|t| t.method == *m && t.train.task == task)
                .flat_map(|t| t.evaluations.iter().filter(|e| e.after_episodes == after).flat_map(|e| e.episodes.iter().cloned()))
                .collect();
            (!r.is_empty()).then(|| (*m, summary::summarize(&r)))
        })
        .collect()
}

fn write_table(out: &Path, name: &str, title: &str, lead: &[&str], rows: &[(Vec<String>, Row)], doc: &mut String) -> Result<()> {
    if rows.is_empty() {
        return Ok(());
    }
    let md = format!("### {title}\n\n{}\n\n{}\n", summary::CELL_LEGEND, summary::markdown(lead, rows));
    std::fs::write(out.join(format!("{name}.md")), &md).with_context(|| format!("writing {name}.md"))?;
    std::fs::write(out.join(format!("{name}.csv")), summary::csv(lead, rows)).with_context(|| format!("writing {name}.csv"))?;
    *doc += &md;
    *doc += "\n";
    Ok(())
}

fn render(out: &Path, preset: &Preset, wanted: &HashSet<Group>) -> Result<()> {
    let records = read_records(&out.join("runs.jsonl"))?;
    let deploys: Vec<&EpisodeRecord> = records.iter().filter_map(|r| if let Record::Deploy { episode, .. } = r { Some(episode) } else { None }).collect();
    let mut trains: BTreeMap<(Group, Method, u64, String), Train<'_>> = BTreeMap::new();
    for r in &records {
        if let Record::Train { group, method, seed, train, curve, evaluations, key, .. } = r {
            trains.insert((*group, *method, *seed, key.clone()), Train { method: *method, train, curve, evaluations });
        }
    }
    let of_group = |g: Group| trains.iter().filter(|(k, _)| k.0 == g).map(|(_, t)| *t).collect::<Vec<_>>();
    let mut doc = format!(
        "# sarcoach reproduction — preset `{}`\n\nCounts: {} (`run.json` records any --seeds/--maps/--test-maps override). Frozen H-policies keep the advisor's eq. (10) arbitration at test time (docs/design.md L2), so the advisor-only row is set beside them.\n\n",
        serde_json::to_value(preset.name)?.as_str().unwrap_or(""),
        preset.notes
    );
    let label = |rows: Vec<(Method, Row)>| rows.into_iter().map(|(m, r)| (vec![m.label().to_string()], r)).collect::<Vec<_>>();
    use Method::*;
    if wanted.contains(&Group::DeployMultiGoal) {
        let methods = [Dqn, Hdqn, Sac, Hsac, AdvisorOnly];
        let mut rows = Vec::new();
        let mut series = Vec::new();
        for rho in [0.1, 0.2, 0.3] {
            let r = deploy_rows(&deploys, |e| e.task == "multi-goal" && e.density == rho, &methods);
            for (m, row) in &r {
                series.push((*m, rho, row.clone()));
            }
            rows.extend(r.into_iter().map(|(m, row)| (vec![rho.to_string(), m.label().to_string()], row)));
        }
        write_table(out, "fig1", "Fig. 1 data — multi-goal delivery (K = 3 plus terminal), no pretraining, by density", &["ρ", "Method"], &rows, &mut doc)?;
        if !series.is_empty() {
            plots::fig1(out, &series)?;
            doc += "![Fig. 1](fig1.svg)\n\n";
        }
    }
    if wanted.contains(&Group::DeployMovingTarget) {
        let r = deploy_rows(&deploys, |e| e.task == "moving-target" && e.density == 0.2 && e.target_speed_mps == 2.0, &[Sac, Hsac, AdvisorOnly, HsacNoMaer]);
        write_table(out, "table2", "Table II — moving-target delivery, no pretraining, ρ = 0.20, v_tar = 2", &["Method"], &label(r), &mut doc)?;
        let mut rows = Vec::new();
        for v in [1.0, 2.0, 3.0] {
            let r = deploy_rows(&deploys, |e| e.task == "moving-target" && e.density == 0.2 && e.target_speed_mps == v, &[Sac, Hsac]);
            rows.extend(r.into_iter().map(|(m, row)| (vec![v.to_string(), m.label().to_string()], row)));
        }
        write_table(out, "table3", "Table III — moving-target delivery, no pretraining, ρ = 0.20, by target speed", &["V_tar", "Method"], &rows, &mut doc)?;
    }
    for (group, name, title, task, methods) in [
        (
            Group::LimitedMultiGoal,
            "table4",
            "Table IV — multi-goal delivery, test performance after limited pretraining, ρ = 0.20 (advisor-only: discrete actions)",
            Task::MultiGoal,
            vec![Dqn, Hdqn, AdvisorOnly],
        ),
        (Group::LimitedMovingTarget, "table5", "Table V — moving-target delivery, test performance after limited pretraining, ρ = 0.20, v_tar = 2", Task::MovingTarget, vec![Sac, Hsac, AdvisorOnly]),
    ] {
        if !wanted.contains(&group) {
            continue;
        }
        let t = of_group(group);
        let mut rows = Vec::new();
        for &b in &preset.limited_budgets {
            rows.extend(eval_rows(&t, task, b, &methods).into_iter().map(|(m, row)| (vec![b.to_string(), m.label().to_string()], row)));
        }
        write_table(out, name, title, &["Training episodes", "Method"], &rows, &mut doc)?;
    }
    if wanted.contains(&Group::Generalization) {
        let t = of_group(Group::Generalization);
        let n = preset.generalization_episodes;
        let mut rows = Vec::new();
        for (task, section, methods) in [
            (Task::MultiGoal, "multi-goal (train ρ 0.2, K 2 → test ρ 0.3, K 3 + terminal)", vec![Dqn, Hdqn, Sac, Hsac, AdvisorOnly]),
            (Task::MovingTarget, "moving target (train ρ 0.2, v 2 → test ρ 0.3, v 3)", vec![Sac, Hsac, HsacNoMaer, AdvisorOnly]),
        ] {
            rows.extend(eval_rows(&t, task, n, &methods).into_iter().map(|(m, row)| (vec![section.to_string(), m.label().to_string()], row)));
        }
        write_table(out, "table6", &format!("Table VI — test performance after {n} training episodes, shifted test environment"), &["Task", "Method"], &rows, &mut doc)?;
        let curves: Vec<plots::Curve> =
            t.iter().filter(|x| !x.curve.is_empty()).map(|x| plots::Curve { task: x.train.task, method: x.method, success: x.curve.iter().map(|e| e.outcome == Outcome::Success).collect() }).collect();
        if !curves.is_empty() {
            plots::fig2(out, &curves)?;
            doc += "![Fig. 2](fig2.svg)\n\n";
        }
    }
    std::fs::write(out.join("tables.md"), &doc).context("writing tables.md")?;
    println!("{doc}");
    eprintln!("results in {}", out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_units() {
        let p = sarcoach_config::load(&sarcoach_config::default_files(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../params")))).unwrap();
        let preset = Preset::of(PresetName::Quick);
        let all = units(&preset, &groups(&["all".into()]).unwrap(), &p);
        let keys: HashSet<String> = all.iter().map(Unit::key).collect();
        assert_eq!(keys.len(), all.len(), "unit keys are unique");
        let mut union = HashSet::new();
        for i in 0..3 {
            for u in all.iter().filter(|u| fnv(&u.key()) % 3 == i) {
                assert!(union.insert(u.key()), "a unit in two shards");
            }
        }
        assert_eq!(union, keys);
        assert!(parse_shard("3/3").is_err() && parse_shard("x").is_err() && parse_shard("1/0").is_err());
        assert_eq!(parse_shard("2/5").unwrap(), (2, 5));
        assert!(groups(&["table9".into()]).is_err());
    }

    /// A training unit stopped at a checkpoint and resumed gives the record of an uninterrupted
    /// run (MA-ER DQN and SAC, uniform-replay DQN), evaluations included.
    #[test]
    fn an_interrupted_training_unit_resumes_exactly() {
        let p = sarcoach_config::load(&sarcoach_config::default_files(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../params")))).unwrap();
        let mut preset = Preset::of(PresetName::Smoke);
        preset.limited_budgets = vec![3, 5];
        let base = adjusted(p, &preset);
        let hash = params_hash(&base).unwrap();
        let all = units(&preset, &groups(&["table4".into(), "table5".into(), "table6".into()]).unwrap(), &base);
        let bar = ProgressBar::hidden();
        for method in [Method::Hdqn, Method::Hsac, Method::Dqn] {
            let u = all.iter().find(|u| u.method == method && matches!(u.work, Work::Train { episodes: 5, .. })).unwrap();
            let dir = tempfile::tempdir().unwrap();
            let (go, halt) = (AtomicBool::new(false), AtomicBool::new(true));
            let whole = run_unit(&base, u, &hash, &bar, &Partial { dir: dir.path().join("a"), every: 0, stop: &go, policies: dir.path().join("pa") }).unwrap();
            // Stop after the first episode (it checkpoints), then twice more from the checkpoint
            // (every 2 episodes it also checkpoints on its own), then finish.
            let part = Partial { dir: dir.path().join("b"), every: 2, stop: &halt, policies: dir.path().join("pb") };
            for _ in 0..3 {
                let e = run_unit(&base, u, &hash, &bar, &part).unwrap_err();
                assert!(e.root_cause().is::<Interrupted>(), "{e:#}");
            }
            let progress: Progress = serde_json::from_str(&std::fs::read_to_string(part.unit_dir(&u.key()).join("progress.json")).unwrap()).unwrap();
            assert_eq!(progress.episodes_done, 3, "{method:?}");
            let resumed = run_unit(&base, u, &hash, &bar, &Partial { stop: &go, ..part }).unwrap();
            assert_eq!(resumed, whole, "{method:?}: resumed training differs from the uninterrupted run");
        }
    }

    /// The policy a training unit exports at an evaluation is the learner that evaluation
    /// measured: loaded into a fresh agent, it flies every test map to the same record.
    #[test]
    fn an_exported_policy_flies_its_evaluation_again() {
        let p = sarcoach_config::load(&sarcoach_config::default_files(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../params")))).unwrap();
        let mut preset = Preset::of(PresetName::Smoke);
        preset.limited_budgets = vec![2, 4];
        preset.test_maps = 2;
        let base = adjusted(p, &preset);
        let hash = params_hash(&base).unwrap();
        let all = units(&preset, &groups(&["table5".into()]).unwrap(), &base);
        let u = all.iter().find(|u| u.method == Method::Hsac).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let go = AtomicBool::new(false);
        let part = Partial { dir: dir.path().join("partial"), every: 0, stop: &go, policies: dir.path().join("policies") };
        let Record::Train { evaluations, .. } = run_unit(&base, u, &hash, &ProgressBar::hidden(), &part).unwrap() else { panic!("a training record") };
        let Work::Train { eval, .. } = &u.work else { panic!("a training unit") };
        let pe = eval.params(&base).unwrap();
        assert_eq!(evaluations.len(), 2);
        for e in &evaluations {
            let at = part.policies.join(u.key()).join(format!("after{}", e.after_episodes));
            assert!(!at.join(crate::train::REPLAY_FILE).exists(), "a policy ships without its replay buffer");
            let mut agent = episode::new_agent(&pe, Method::Hsac, 12345).unwrap().unwrap();
            let meta = crate::train::load(&at, &mut agent, Method::Hsac).unwrap();
            assert_eq!((meta.episodes, meta.seed, meta.replay.is_none(), meta.params_hash.as_str()), (e.after_episodes, u.seed, true, hash.as_str()));
            for (j, rec) in e.episodes.iter().enumerate() {
                let ws = test_world(j as u64);
                let again = episode::run_episode(&pe, Policy::Frozen { agent: &mut agent, seed: episode::eval_seed(u.seed, j as u64) }, ws).unwrap();
                assert_eq!(EpisodeRecord::new(&pe, u.method, ActionSpace::Continuous, u.seed, j as u64, ws, &again, &hash), *rec, "after {} map {j}", e.after_episodes);
            }
            let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(at.join("evaluation.json")).unwrap()).unwrap();
            let success = e.episodes.iter().filter(|r| r.outcome == Outcome::Success).count() as f64 / e.episodes.len() as f64;
            assert_eq!((summary["test_maps"].as_u64(), summary["success"].as_f64()), (Some(2), Some(success)));
        }
    }

    /// The policy shipped for the main job (`results/policy/hsac-moving-target/`) was trained with
    /// the shipped parameters, and flown frozen on the paper's 200 test maps it gives exactly the
    /// evaluation recorded beside it (so the weights are those the campaign evaluated).
    #[test]
    fn the_shipped_policy_is_the_one_its_evaluation_measured() {
        let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
        let dir = root.join("results/policy/hsac-moving-target");
        let p = sarcoach_config::load(&sarcoach_config::default_files(&root.join("params"))).unwrap();
        assert_eq!(p.simulator.scenario.task, Task::MovingTarget);
        let hash = params_hash(&p).unwrap();
        let mut agent = episode::new_agent(&p, Method::Hsac, 0).unwrap().unwrap();
        let meta = crate::train::load(&dir, &mut agent, Method::Hsac).unwrap();
        assert_eq!(meta.params_hash, hash, "the shipped policy was trained with other parameters than params/");
        assert!(meta.replay.is_none() && !dir.join(crate::train::REPLAY_FILE).exists(), "weights only");
        let want: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("evaluation.json")).unwrap()).unwrap();
        let maps = want["test_maps"].as_u64().unwrap();
        assert_eq!((maps, want["after_episodes"].as_u64()), (200, Some(meta.episodes)));
        let recs = frozen_evaluation(&p, Method::Hsac, ActionSpace::Continuous, meta.seed, Some(&mut agent), maps, &hash, || {}).unwrap();
        let rate = |o: Outcome| recs.iter().filter(|r| r.outcome == o).count() as f64 / maps as f64;
        for (key, o) in [("success", Outcome::Success), ("collision", Outcome::Collision), ("battery", Outcome::BatteryDepleted), ("timeout", Outcome::Timeout)] {
            assert_eq!(Some(rate(o)), want[key].as_f64(), "{key}");
        }
        let mean = recs.iter().map(|r| r.ret).sum::<f64>() / maps as f64;
        assert!((mean - want["mean_return"].as_f64().unwrap()).abs() < 1e-9, "mean return {mean}");
    }

    #[test]
    fn frozen_evaluations_leave_training_untouched() {
        // Design E1: a training unit evaluated after 1, 3 and 5 episodes trains exactly as one
        // evaluated only after 5 (same curve, same updates, same last evaluation), for the
        // arbitrated learners, whose evaluations draw eq. (10) components.
        let p = sarcoach_config::load(&sarcoach_config::default_files(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../params")))).unwrap();
        let mut preset = Preset::of(PresetName::Smoke);
        preset.limited_budgets = vec![1, 3, 5];
        preset.test_maps = 2;
        let base = adjusted(p, &preset);
        let hash = params_hash(&base).unwrap();
        let all = units(&preset, &groups(&["table4".into(), "table5".into()]).unwrap(), &base);
        let bar = ProgressBar::hidden();
        let go = AtomicBool::new(false);
        for method in [Method::Hdqn, Method::Hsac] {
            let u = all.iter().find(|u| u.method == method).unwrap();
            let mut once = u.clone();
            if let Work::Train { eval_after, .. } = &mut once.work {
                *eval_after = vec![5];
            }
            let dir = tempfile::tempdir().unwrap();
            let part = |name: &str| Partial { dir: dir.path().join(name), every: 0, stop: &go, policies: dir.path().join(name).join("policies") };
            let (Record::Train { curve: c3, updates: u3, evaluations: e3, .. }, Record::Train { curve: c1, updates: u1, evaluations: e1, .. }) =
                (run_unit(&base, u, &hash, &bar, &part("a")).unwrap(), run_unit(&base, &once, &hash, &bar, &part("b")).unwrap())
            else {
                panic!("training units give training records")
            };
            assert_eq!(e3.len(), 3);
            assert!(e3[0].episodes.iter().any(|e| e.actions.recommend + e.actions.safe > 0), "{method:?}: the evaluation arbitrates");
            assert_eq!(c3, c1, "{method:?}: evaluations changed the training episodes");
            assert_eq!(u3, u1);
            assert_eq!(e3.last(), e1.last(), "{method:?}");
        }
    }
    #[test]
    fn duplicate_records_count_once_and_conflicts_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("runs.jsonl");
        let ep = |steps: u32, hash: &str| {
            let mut e = EpisodeRecord {
                task: "moving-target".into(),
                method: "sac".into(),
                action_space: "continuous".into(),
                density: 0.2,
                num_goals: 3,
                target_speed_mps: 2.0,
                seed: 0,
                map: 0,
                world_seed: 1,
                outcome: Outcome::Collision,
                steps,
                ret: -200.0,
                terms: Default::default(),
                params_hash: hash.into(),
                updates: 0,
                actions: Default::default(),
            };
            e.steps = steps;
            e
        };
        let line = |key: &str, steps: u32, hash: &str| serde_json::to_string(&Record::Deploy { key: key.into(), group: Group::DeployMovingTarget, episode: ep(steps, hash) }).unwrap() + "\n";
        // The same record three times and another unit: two records.
        std::fs::write(&path, line("a", 5, "h") + &line("b", 7, "h") + &line("a", 5, "h") + &line("a", 5, "h")).unwrap();
        assert_eq!(read_records(&path).unwrap().len(), 2);
        // Two different records of one unit: refused, both lines named.
        std::fs::write(&path, line("a", 5, "h") + &line("b", 7, "h") + &line("a", 6, "h")).unwrap();
        let e = read_records(&path).unwrap_err().to_string();
        assert!(e.contains("lines 1 and 3") && e.contains("`a`"), "{e}");
        // Two parameter sets in one file: refused.
        std::fs::write(&path, line("a", 5, "h") + &line("b", 7, "other")).unwrap();
        let e = read_records(&path).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("other"), "{e}");
        // merge refuses shards with different parameters, naming the file and line.
        let (s1, s2) = (dir.path().join("s1.jsonl"), dir.path().join("s2.jsonl"));
        std::fs::write(&s1, line("a", 5, "h")).unwrap();
        std::fs::write(&s2, line("b", 5, "goal-reward-5000")).unwrap();
        let out = dir.path().join("merged");
        let e = merge(&MergeArgs { preset: PresetName::Smoke, out: out.clone(), inputs: vec![s1.clone(), s2.clone()] }).unwrap_err().to_string();
        assert!(e.contains("s2.jsonl:1") && e.contains("goal-reward-5000"), "{e}");
        assert!(!out.join("runs.jsonl").exists() || std::fs::read_to_string(out.join("runs.jsonl")).unwrap().is_empty(), "nothing merged");
    }
}
