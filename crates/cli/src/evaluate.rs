//! `sarcoach evaluate`: trained policies flown frozen (greedy, no learning) on a map set under
//! each of several executions (docs/design.md §L8) — the screen of how a learner's action should
//! reach the vehicle, without training anything. One JSON line per (policy, execution, map), a
//! resumable sweep; `summary.md`/`.csv` with one row per (policy, execution).
//!
//! Map sets: `test` is the held-out test maps of Tables IV–VI (map j flown with the same
//! arbitration generator as the campaign's frozen evaluation, so the method's own execution
//! reproduces the campaign's records); `validation` is a disjoint set for choosing methods
//! without looking at the test maps.

use crate::episode::{self, Method, Policy};
use crate::summary::{self, EpisodeRecord};
use crate::sweep::{self, Sink, params_hash};
use crate::{ScenarioArgs, train};
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use sarcoach_core::ActionSpace;
use sarcoach_learn::{Agent, Execution};
use std::collections::{BTreeMap, HashSet};
use std::path::PathBuf;

/// Which maps an evaluation flies.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum MapSet {
    /// The held-out test maps of Tables IV–VI.
    Test,
    /// Validation maps, disjoint from the test maps and from every training world checked.
    Validation,
}

impl MapSet {
    /// World seed of map `j` of the set.
    pub fn world(self, j: u64) -> u64 {
        match self {
            MapSet::Test => crate::reproduce::test_world(j),
            MapSet::Validation => episode::world_seed(VALIDATION_STREAM, j),
        }
    }

    /// Seed of the arbitration generator of the frozen episode of a learner of run seed `seed`
    /// on map `j` (the test maps: the campaign's, [`episode::eval_seed`]).
    pub fn eval_seed(self, seed: u64, j: u64) -> u64 {
        match self {
            MapSet::Test => episode::eval_seed(seed, j),
            MapSet::Validation => episode::mix(episode::eval_seed(seed, j) ^ VALIDATION_STREAM),
        }
    }

    fn name(self) -> &'static str {
        match self {
            MapSet::Test => "test",
            MapSet::Validation => "validation",
        }
    }
}

/// Tag of the validation maps: map j is world `world_seed(VALIDATION_STREAM, j)`.
const VALIDATION_STREAM: u64 = 0x7A11_DA7E;

/// Arguments of `sarcoach evaluate`.
#[derive(Debug, Args)]
pub struct EvaluateArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// A trained policy: a checkpoint or policy directory (checkpoint.json + model.safetensors);
    /// repeat for several.
    #[arg(long = "policy")]
    policies: Vec<PathBuf>,
    /// Also fly the advisor-only policy (continuous actions) on the same maps, as a reference.
    #[arg(long)]
    advisor: bool,
    /// Also fly the full-map planner on the same maps (the task's ceiling).
    #[arg(long)]
    planner: bool,
    /// Executions to fly each policy under (comma-separated): arbitrated, learner,
    /// collision-shield, caps-in-shield; `own` = the method's own.
    #[arg(long, value_delimiter = ',', default_value = "own")]
    execution: Vec<String>,
    /// Map set.
    #[arg(long, value_enum, default_value = "validation")]
    map_set: MapSet,
    /// Maps of the set (0 .. N).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    maps: u64,
    /// Output directory (resumable: a rerun skips what is there).
    #[arg(long)]
    out: PathBuf,
    /// Worker threads [default: all cores].
    #[arg(long)]
    jobs: Option<usize>,
}

/// One JSON line of `episodes.jsonl`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct EvaluationLine {
    /// The policy directory as given (`advisor-only`, `planner` for those rows).
    pub policy: String,
    /// The execution it flew under (`None` for the advisor).
    pub execution: Option<Execution>,
    /// The map set.
    pub map_set: MapSet,
    /// Fingerprint of the parameters the policy was trained under (empty for the advisor).
    pub trained_params_hash: String,
    /// The episode (its `params_hash`: the parameters it was flown under).
    pub episode: EpisodeRecord,
}

struct Loaded {
    label: String,
    method: Method,
    seed: u64,
    trained_hash: String,
    execution: Option<Execution>,
    agent: Option<Agent>,
}

/// `sarcoach evaluate`.
pub fn evaluate(a: &EvaluateArgs) -> Result<()> {
    if a.policies.is_empty() && !a.advisor && !a.planner {
        bail!("nothing to evaluate: give --policy DIR (repeatable), --advisor or --planner");
    }
    let params = a.scenario.params()?;
    let hash = params_hash(&params)?;
    // `own` (None) resolves per policy to its method's execution.
    let mut asked = Vec::new();
    for e in &a.execution {
        let e = e.trim();
        asked.push(if e == "own" {
            None
        } else {
            Some(
                e.parse::<Execution>()
                    .map_err(|m| anyhow::anyhow!("--execution: {m}, or own"))?,
            )
        });
    }
    // One frozen learner per (policy, execution).
    let mut loaded = Vec::new();
    for dir in &a.policies {
        let text = std::fs::read_to_string(dir.join("checkpoint.json"))
            .with_context(|| format!("--policy {}: reading its checkpoint.json", dir.display()))?;
        let meta: train::CheckpointMeta = serde_json::from_str(&text)
            .with_context(|| format!("--policy {}: not a sarcoach checkpoint", dir.display()))?;
        let train_worlds: HashSet<u64> = (0..meta.episodes)
            .map(|i| episode::world_seed(meta.seed, i))
            .collect();
        if let Some(j) = (0..a.maps).find(|&j| train_worlds.contains(&a.map_set.world(j))) {
            bail!(
                "--policy {}: {} map {j} is one of its training worlds",
                dir.display(),
                a.map_set.name()
            );
        }
        if meta.params_hash != hash {
            eprintln!(
                "note: --policy {} was trained under parameters {}, flown under {hash}",
                dir.display(),
                meta.params_hash
            );
        }
        let mut execs: Vec<Execution> = Vec::new();
        for e in &asked {
            let own = meta
                .method
                .spec()
                .map(|s| s.execution())
                .context("a checkpoint of a method without a learner")?;
            let x = e.unwrap_or(own);
            if !execs.contains(&x) {
                execs.push(x);
            }
        }
        for x in execs {
            let mut agent = episode::new_agent(&params.common, &params.learner, meta.method, 0)?
                .with_context(|| {
                    format!(
                        "--policy {}: method {} has no learner",
                        dir.display(),
                        meta.method.name()
                    )
                })?;
            train::load(dir, &mut agent, meta.method)
                .with_context(|| format!("--policy {}", dir.display()))?;
            if meta.method.guided() {
                let g = sarcoach_episode::checkpoint::read_guidance(dir)
                    .with_context(|| format!("--policy {}", dir.display()))?;
                crate::coaching::equip(&mut agent, meta.method, g)?;
            }
            agent.learning = false;
            agent.execution = x;
            loaded.push(Loaded {
                label: dir.display().to_string(),
                method: meta.method,
                seed: meta.seed,
                trained_hash: meta.params_hash.clone(),
                execution: Some(x),
                agent: Some(agent),
            });
        }
    }
    if a.advisor {
        loaded.push(Loaded {
            label: "advisor-only".into(),
            method: Method::AdvisorOnly,
            seed: 0,
            trained_hash: String::new(),
            execution: None,
            agent: None,
        });
    }
    if a.planner {
        loaded.push(Loaded {
            label: "planner".into(),
            method: Method::Planner,
            seed: 0,
            trained_hash: String::new(),
            execution: None,
            agent: None,
        });
    }
    let mut todo: Vec<(usize, u64)> = (0..loaded.len())
        .flat_map(|k| (0..a.maps).map(move |j| (k, j)))
        .collect();

    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let jsonl = a.out.join("episodes.jsonl");
    let existing: Vec<EvaluationLine> = sweep::resume(&jsonl, "an evaluation line")?;
    if let Some(l) = existing
        .iter()
        .find(|l| l.episode.params_hash != hash || l.map_set != a.map_set)
    {
        bail!(
            "{} holds episodes of another configuration (params {}, {} maps); use another --out",
            jsonl.display(),
            l.episode.params_hash,
            l.map_set.name()
        );
    }
    let done: HashSet<(String, Option<Execution>, u64)> = existing
        .iter()
        .map(|l| (l.policy.clone(), l.execution, l.episode.map))
        .collect();
    let total = todo.len() as u64;
    todo.retain(|&(k, j)| !done.contains(&(loaded[k].label.clone(), loaded[k].execution, j)));
    let asked_json = serde_json::json!({ "policies": a.policies, "advisor": a.advisor, "planner": a.planner, "execution": a.execution, "map_set": a.map_set, "maps": a.maps });
    sweep::write_json(
        &a.out.join("run.json"),
        &sweep::provenance(&a.scenario.files(), &hash, &params, asked_json)?,
    )?;
    let bar = sweep::progress("", "evaluate".into(), total, total - todo.len() as u64)?;
    let sink = Sink::open(&jsonl)?;
    sweep::run_all(a.jobs, &todo, |&(k, j)| {
        let p = &loaded[k];
        let ws = a.map_set.world(j);
        let space = p.method.space(ActionSpace::Continuous);
        let e = match &p.agent {
            Some(agent) => episode::run_episode(
                &params,
                Policy::Frozen {
                    agent,
                    seed: a.map_set.eval_seed(p.seed, j),
                },
                ws,
            ),
            None => episode::run_episode(
                &params,
                p.method
                    .fixed_policy(space)
                    .context("a method with neither a learner nor a fixed policy")?,
                ws,
            ),
        }
        .with_context(|| format!("{} on {} map {j}", p.label, a.map_set.name()))?;
        let episode = EpisodeRecord::new(&params, p.method, space, p.seed, j, ws, &e, &hash);
        sink.append(&EvaluationLine {
            policy: p.label.clone(),
            execution: p.execution,
            map_set: a.map_set,
            trained_params_hash: p.trained_hash.clone(),
            episode,
        })?;
        bar.inc(1);
        Ok(())
    })?;
    bar.finish_and_clear();

    // The rows of this run's (policy, execution) pairs, in the order asked.
    let mut rows: BTreeMap<usize, Vec<EpisodeRecord>> = BTreeMap::new();
    for l in sweep::read_lines::<EvaluationLine>(&jsonl, "an evaluation line")? {
        if let Some(k) = loaded
            .iter()
            .position(|p| p.label == l.policy && p.execution == l.execution)
            && l.episode.map < a.maps
        {
            rows.entry(k).or_default().push(l.episode);
        }
    }
    let table: Vec<(Vec<String>, summary::Row)> = rows
        .into_iter()
        .map(|(k, recs)| {
            let p = &loaded[k];
            (
                vec![
                    p.label.clone(),
                    p.method.label().to_string(),
                    p.execution.map_or("–", Execution::name).to_string(),
                ],
                summary::summarize(&recs),
            )
        })
        .collect();
    let lead = ["Policy", "Method", "Execution"];
    let md = format!(
        "### Frozen evaluation on {} {} maps\n\nEach row: one trained policy (one seed), greedy, no learning, on the same maps; the interval resamples the maps.\n\n{}",
        a.maps,
        a.map_set.name(),
        summary::markdown(&lead, &table)
    );
    std::fs::write(a.out.join("summary.md"), &md)
        .with_context(|| format!("writing {}", a.out.display()))?;
    std::fs::write(a.out.join("summary.csv"), summary::csv(&lead, &table))
        .with_context(|| format!("writing {}", a.out.display()))?;
    println!("{md}\nepisodes: {}", jsonl.display());
    Ok(())
}
