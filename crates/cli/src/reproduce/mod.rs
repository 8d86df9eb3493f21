//! `sarcoach reproduce`: the paper's three evaluation regimes (§IV-C) as one sweep of independent
//! units — a no-pretraining deployment episode, or a training run with its frozen evaluations —
//! run in parallel, appended to `runs.jsonl` as they finish (a rerun skips what is there),
//! shardable across machines, and rendered into Tables II–VI and Figs. 1–2.

use crate::episode::{self, Method, Policy};
use crate::summary::{self, EpisodeRecord, Row};
use crate::sweep::{self, Sink, git_commit, params_hash, read_numbered_lines, repair_tail};
use crate::{ParamsArgs, plots};
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::ProgressBar;
use sarcoach_config::Params;
use sarcoach_core::ActionSpace;
use sarcoach_sim::{Outcome, Task};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

mod preset;
mod records;
mod render;
mod units;

use preset::*;
pub use preset::{Group, Preset, PresetName, Scenario};
use records::*;
pub use records::{Evaluation, Record, TrainEpisode};
use render::*;
use units::*;
pub use units::{frozen_evaluation, test_world};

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

/// Refuses a `--methods` or `--scenarios` entry that no unit of the chosen outputs has (before
/// anything is written): it would run nothing.
fn check_filters(a: &ReproduceArgs, all: &[Unit]) -> Result<()> {
    let methods: std::collections::BTreeSet<&str> = all.iter().map(|u| u.method.name()).collect();
    if let Some(bad) = a.methods.iter().find(|m| !methods.contains(m.name())) {
        bail!(
            "--methods: no unit of these outputs has method `{}` (known: {}); `sarcoach run --method {}` flies it in the no-pretraining regime",
            bad.name(),
            methods.into_iter().collect::<Vec<_>>().join(", "),
            bad.name()
        );
    }
    let scenarios: std::collections::BTreeSet<String> =
        all.iter().map(|u| u.scenario().label()).collect();
    if let Some(bad) = a.scenarios.iter().find(|s| !scenarios.contains(s.as_str())) {
        bail!(
            "--scenarios: no unit of these outputs has scenario `{bad}` (known: {})",
            scenarios.into_iter().collect::<Vec<_>>().join(", ")
        );
    }
    Ok(())
}

/// `sarcoach reproduce`.
pub fn reproduce(a: &ReproduceArgs) -> Result<()> {
    let mut preset = Preset::of(a.preset);
    for (flag, v) in [
        ("--seeds", a.seeds),
        ("--maps", a.maps),
        ("--test-maps", a.test_maps),
    ] {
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
    let name = serde_json::to_value(a.preset)?
        .as_str()
        .unwrap_or("preset")
        .to_string();
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&name));
    let wanted = groups(&a.only)?;
    check_filters(a, &units(&preset, &wanted, &base))?;
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let jsonl = out.join("runs.jsonl");
    if !a.render_only {
        repair_tail(&jsonl)?;
        let existing = read_records(&jsonl)?;
        if let Some(r) = existing.iter().find(|r| r.params_hash() != hash) {
            bail!(
                "{} holds `{}` run with other parameters (params {} vs {hash}); use another --out",
                jsonl.display(),
                r.key(),
                r.params_hash()
            );
        }
        let done: HashSet<String> = existing.iter().map(|r| r.key().to_string()).collect();
        let mut all = units(&preset, &wanted, &base);
        if !a.methods.is_empty() {
            all.retain(|u| a.methods.contains(&u.method));
        }
        if !a.scenarios.is_empty() {
            all.retain(|u| a.scenarios.contains(&u.scenario().label()));
        }
        if let Some(s) = &a.shard {
            let (i, n) = parse_shard(s)?;
            all.retain(|u| fnv(&u.key()) % n == i);
        }
        let total: u64 = all.iter().map(Unit::weight).sum();
        let todo: Vec<Unit> = all
            .into_iter()
            .filter(|u| !done.contains(&u.key()))
            .collect();
        let left: u64 = todo.iter().map(Unit::weight).sum();
        let asked = serde_json::json!({ "preset": preset, "only": a.only, "methods": a.methods, "scenarios": a.scenarios, "shard": a.shard });
        // A rerun with nothing left to do keeps the provenance and timing of the run that did it;
        // one that adds units (other methods, scenarios or counts) keeps the earlier runs'
        // provenance under `earlier`.
        let mut provenance = sweep::provenance(&a.source.files(), &hash, &base, asked)?;
        if let Ok(text) = std::fs::read_to_string(out.join("run.json"))
            && let Ok(mut old) = serde_json::from_str::<serde_json::Value>(&text)
        {
            let mut earlier = old
                .get_mut("earlier")
                .map(serde_json::Value::take)
                .and_then(|e| e.as_array().cloned())
                .unwrap_or_default();
            if let Some(o) = old.as_object_mut() {
                o.remove("earlier");
                o.remove("params");
            }
            earlier.push(old);
            provenance["earlier"] = serde_json::Value::Array(earlier);
        }
        if !todo.is_empty() || !out.join("run.json").exists() {
            sweep::write_json(&out.join("run.json"), &provenance)?;
        }
        let bar = sweep::progress("reproduce ", name.clone(), total, total - left)?;
        let sink = Sink::open(&jsonl)?;
        let started = Instant::now();
        let stop = crate::stop_on_signal()?;
        let partial = Partial {
            dir: out.join("partial"),
            every: a.checkpoint_every.unwrap_or(preset.checkpoint_every),
            stop: &stop,
            policies: out.join("policies"),
        };
        // SIGINT/SIGTERM: no new unit starts, running training units checkpoint at their next
        // episode, and the sweep exits; rerun to go on.
        let result = sweep::run_all(a.jobs, &todo, |u| {
            if partial.stop.load(Ordering::SeqCst) {
                return Err(Interrupted.into());
            }
            sink.append(
                &run_unit(&base, u, &hash, &bar, &partial)
                    .with_context(|| format!("unit {}", u.key()))?,
            )?;
            partial.remove(&u.key())
        });
        let interrupted = matches!(&result, Err(e) if e.root_cause().is::<Interrupted>());
        let jobs = if interrupted { 0 } else { result? };
        bar.finish_and_clear();
        if interrupted {
            bail!(
                "interrupted: finished units are in {}, unfinished training saved under {}; run the same command again to go on",
                jsonl.display(),
                partial.dir.display()
            );
        }
        let wall = started.elapsed().as_secs_f64();
        if !todo.is_empty() {
            let timing = serde_json::json!({ "units_run": todo.len(), "episodes_run": left, "wall_s": wall, "jobs": jobs });
            sweep::write_json(&out.join("timing.json"), &timing)?;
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
    let mut hash: Option<(String, String)> = existing
        .first()
        .map(|r| (r.params_hash().to_string(), target.display().to_string()));
    // Every input is checked before anything is written.
    let mut lines: Vec<String> = Vec::new();
    for input in &a.inputs {
        let path = if input.is_dir() {
            input.join("runs.jsonl")
        } else {
            input.clone()
        };
        if path == target {
            continue;
        }
        // Lines are copied byte for byte (after checking that each parses).
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        for (n, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let r: Record = serde_json::from_str(line)
                .with_context(|| format!("{}:{}: not a run record", path.display(), n + 1))?;
            match &hash {
                Some((h, from)) if h != r.params_hash() => {
                    bail!(
                        "{}:{}: made with params {}, but {from} holds params {h}: shards of one sweep share their parameters; nothing was merged",
                        path.display(),
                        n + 1,
                        r.params_hash()
                    )
                }
                Some(_) => {}
                None => {
                    hash = Some((
                        r.params_hash().to_string(),
                        format!("{}:{}", path.display(), n + 1),
                    ))
                }
            }
            if seen.insert(r.key().to_string()) {
                lines.push(line.to_string());
            }
        }
    }
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&target)
        .with_context(|| format!("opening {}", target.display()))?;
    for line in &lines {
        f.write_all(line.as_bytes())?;
        f.write_all(b"\n")?;
    }
    eprintln!(
        "merged {} new records into {}",
        lines.len(),
        target.display()
    );
    let provenance = serde_json::json!({
        "command": std::env::args().collect::<Vec<_>>(),
        "git_commit": git_commit(),
        "sarcoach_version": env!("CARGO_PKG_VERSION"),
        "preset": preset,
        "merged_from": a.inputs,
    });
    sweep::write_json(&a.out.join("merge.json"), &provenance)?;
    render(&a.out, &preset, &groups(&["all".to_string()])?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_units() {
        let p = sarcoach_config::load(&sarcoach_config::default_files(
            &sarcoach_config::source_dir(),
        ))
        .unwrap();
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
        assert!(
            parse_shard("3/3").is_err() && parse_shard("x").is_err() && parse_shard("1/0").is_err()
        );
        assert_eq!(parse_shard("2/5").unwrap(), (2, 5));
        assert!(groups(&["table9".into()]).is_err());
    }

    /// A training unit stopped at a checkpoint and resumed gives the record of an uninterrupted
    /// run (MA-ER DQN and SAC, uniform-replay DQN), evaluations included.
    #[test]
    fn an_interrupted_training_unit_resumes_exactly() {
        let p = sarcoach_config::load(&sarcoach_config::default_files(
            &sarcoach_config::source_dir(),
        ))
        .unwrap();
        let mut preset = Preset::of(PresetName::Smoke);
        preset.limited_budgets = vec![3, 5];
        let base = adjusted(p, &preset);
        let hash = params_hash(&base).unwrap();
        let all = units(
            &preset,
            &groups(&["table4".into(), "table5".into(), "table6".into()]).unwrap(),
            &base,
        );
        let bar = ProgressBar::hidden();
        for method in [Method::Hdqn, Method::Hsac, Method::Dqn] {
            let u = all
                .iter()
                .find(|u| u.method == method && matches!(u.work, Work::Train { episodes: 5, .. }))
                .unwrap();
            let dir = tempfile::tempdir().unwrap();
            let (go, halt) = (AtomicBool::new(false), AtomicBool::new(true));
            let whole = run_unit(
                &base,
                u,
                &hash,
                &bar,
                &Partial {
                    dir: dir.path().join("a"),
                    every: 0,
                    stop: &go,
                    policies: dir.path().join("pa"),
                },
            )
            .unwrap();
            // Stop after the first episode (it checkpoints), then twice more from the checkpoint
            // (every 2 episodes it also checkpoints on its own), then finish.
            let part = Partial {
                dir: dir.path().join("b"),
                every: 2,
                stop: &halt,
                policies: dir.path().join("pb"),
            };
            for _ in 0..3 {
                let e = run_unit(&base, u, &hash, &bar, &part).unwrap_err();
                assert!(e.root_cause().is::<Interrupted>(), "{e:#}");
            }
            let progress: Progress = serde_json::from_str(
                &std::fs::read_to_string(part.unit_dir(&u.key()).join("progress.json")).unwrap(),
            )
            .unwrap();
            assert_eq!(progress.episodes_done, 3, "{method:?}");
            let resumed = run_unit(&base, u, &hash, &bar, &Partial { stop: &go, ..part }).unwrap();
            assert_eq!(
                resumed, whole,
                "{method:?}: resumed training differs from the uninterrupted run"
            );
        }
    }

    /// The policy a training unit exports at an evaluation is the learner that evaluation
    /// measured: loaded into a fresh agent, it flies every test map to the same record.
    #[test]
    fn an_exported_policy_flies_its_evaluation_again() {
        let p = sarcoach_config::load(&sarcoach_config::default_files(
            &sarcoach_config::source_dir(),
        ))
        .unwrap();
        let mut preset = Preset::of(PresetName::Smoke);
        preset.limited_budgets = vec![2, 4];
        preset.test_maps = 2;
        let base = adjusted(p, &preset);
        let hash = params_hash(&base).unwrap();
        let all = units(&preset, &groups(&["table5".into()]).unwrap(), &base);
        let u = all.iter().find(|u| u.method == Method::Hsac).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let go = AtomicBool::new(false);
        let part = Partial {
            dir: dir.path().join("partial"),
            every: 0,
            stop: &go,
            policies: dir.path().join("policies"),
        };
        let Record::Train { evaluations, .. } =
            run_unit(&base, u, &hash, &ProgressBar::hidden(), &part).unwrap()
        else {
            panic!("a training record")
        };
        let Work::Train { eval, .. } = &u.work else {
            panic!("a training unit")
        };
        let pe = eval.params(&base).unwrap();
        assert_eq!(evaluations.len(), 2);
        for e in &evaluations {
            let at = part
                .policies
                .join(u.key())
                .join(format!("after{}", e.after_episodes));
            assert!(
                !at.join(crate::train::REPLAY_FILE).exists(),
                "a policy ships without its replay buffer"
            );
            let mut agent = episode::new_agent(&pe.common, &pe.learner, Method::Hsac, 12345)
                .unwrap()
                .unwrap();
            let meta = crate::train::load(&at, &mut agent, Method::Hsac).unwrap();
            assert_eq!(
                (
                    meta.episodes,
                    meta.seed,
                    meta.replay.is_none(),
                    meta.params_hash.as_str()
                ),
                (e.after_episodes, u.seed, true, hash.as_str())
            );
            for (j, rec) in e.episodes.iter().enumerate() {
                let ws = test_world(j as u64);
                let again = episode::run_episode(
                    &pe,
                    Policy::Frozen {
                        agent: &mut agent,
                        seed: episode::eval_seed(u.seed, j as u64),
                    },
                    ws,
                )
                .unwrap();
                assert_eq!(
                    EpisodeRecord::new(
                        &pe,
                        u.method,
                        ActionSpace::Continuous,
                        u.seed,
                        j as u64,
                        ws,
                        &again,
                        &hash
                    ),
                    *rec,
                    "after {} map {j}",
                    e.after_episodes
                );
            }
            let summary: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(at.join("evaluation.json")).unwrap())
                    .unwrap();
            let success = e
                .episodes
                .iter()
                .filter(|r| r.outcome == Outcome::Success)
                .count() as f64
                / e.episodes.len() as f64;
            assert_eq!(
                (summary["test_maps"].as_u64(), summary["success"].as_f64()),
                (Some(2), Some(success))
            );
        }
    }

    /// The policy shipped for the main job (`results/policy/hsac-moving-target/`) was trained with
    /// the shipped parameters, and flown frozen on the paper's 200 test maps it gives exactly the
    /// evaluation recorded beside it (so the weights are those the campaign evaluated).
    #[test]
    fn the_shipped_policy_is_the_one_its_evaluation_measured() {
        let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
        let dir = root.join("results/policy/hsac-moving-target");
        let p =
            sarcoach_config::load(&sarcoach_config::default_files(&root.join("params"))).unwrap();
        assert_eq!(p.simulator.scenario.task, Task::MovingTarget);
        let hash = params_hash(&p).unwrap();
        let mut agent = episode::new_agent(&p.common, &p.learner, Method::Hsac, 0)
            .unwrap()
            .unwrap();
        let meta = crate::train::load(&dir, &mut agent, Method::Hsac).unwrap();
        assert_eq!(
            meta.params_hash, hash,
            "the shipped policy was trained with other parameters than params/"
        );
        assert!(
            meta.replay.is_none() && !dir.join(crate::train::REPLAY_FILE).exists(),
            "weights only"
        );
        let want: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("evaluation.json")).unwrap())
                .unwrap();
        let maps = want["test_maps"].as_u64().unwrap();
        assert_eq!(
            (maps, want["after_episodes"].as_u64()),
            (200, Some(meta.episodes))
        );
        let recs = frozen_evaluation(
            &p,
            Method::Hsac,
            ActionSpace::Continuous,
            meta.seed,
            Some(&mut agent),
            maps,
            &hash,
            || {},
        )
        .unwrap();
        let rate = |o: Outcome| recs.iter().filter(|r| r.outcome == o).count() as f64 / maps as f64;
        for (key, o) in [
            ("success", Outcome::Success),
            ("collision", Outcome::Collision),
            ("battery", Outcome::BatteryDepleted),
            ("timeout", Outcome::Timeout),
        ] {
            assert_eq!(Some(rate(o)), want[key].as_f64(), "{key}");
        }
        let mean = recs.iter().map(|r| r.ret).sum::<f64>() / maps as f64;
        assert!(
            (mean - want["mean_return"].as_f64().unwrap()).abs() < 1e-9,
            "mean return {mean}"
        );
    }

    #[test]
    fn frozen_evaluations_leave_training_untouched() {
        // Design E1: a training unit evaluated after 1, 3 and 5 episodes trains exactly as one
        // evaluated only after 5 (same curve, same updates, same last evaluation), for the
        // arbitrated learners, whose evaluations draw eq. (10) components.
        let p = sarcoach_config::load(&sarcoach_config::default_files(
            &sarcoach_config::source_dir(),
        ))
        .unwrap();
        let mut preset = Preset::of(PresetName::Smoke);
        preset.limited_budgets = vec![1, 3, 5];
        preset.test_maps = 2;
        let base = adjusted(p, &preset);
        let hash = params_hash(&base).unwrap();
        let all = units(
            &preset,
            &groups(&["table4".into(), "table5".into()]).unwrap(),
            &base,
        );
        let bar = ProgressBar::hidden();
        let go = AtomicBool::new(false);
        for method in [Method::Hdqn, Method::Hsac] {
            let u = all.iter().find(|u| u.method == method).unwrap();
            let mut once = u.clone();
            if let Work::Train { eval_after, .. } = &mut once.work {
                *eval_after = vec![5];
            }
            let dir = tempfile::tempdir().unwrap();
            let part = |name: &str| Partial {
                dir: dir.path().join(name),
                every: 0,
                stop: &go,
                policies: dir.path().join(name).join("policies"),
            };
            let (
                Record::Train {
                    curve: c3,
                    updates: u3,
                    evaluations: e3,
                    ..
                },
                Record::Train {
                    curve: c1,
                    updates: u1,
                    evaluations: e1,
                    ..
                },
            ) = (
                run_unit(&base, u, &hash, &bar, &part("a")).unwrap(),
                run_unit(&base, &once, &hash, &bar, &part("b")).unwrap(),
            )
            else {
                panic!("training units give training records")
            };
            assert_eq!(e3.len(), 3);
            assert!(
                e3[0]
                    .episodes
                    .iter()
                    .any(|e| e.actions.recommend + e.actions.safe > 0),
                "{method:?}: the evaluation arbitrates"
            );
            assert_eq!(
                c3, c1,
                "{method:?}: evaluations changed the training episodes"
            );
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
                task: sarcoach_sim::Task::MovingTarget,
                method: Method::Sac,
                action_space: ActionSpace::Continuous,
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
        let line = |key: &str, steps: u32, hash: &str| {
            serde_json::to_string(&Record::Deploy {
                key: key.into(),
                group: Group::DeployMovingTarget,
                episode: ep(steps, hash),
            })
            .unwrap()
                + "\n"
        };
        // The same record three times and another unit: two records.
        std::fs::write(
            &path,
            line("a", 5, "h") + &line("b", 7, "h") + &line("a", 5, "h") + &line("a", 5, "h"),
        )
        .unwrap();
        assert_eq!(read_records(&path).unwrap().len(), 2);
        // Two different records of one unit: refused, both lines named.
        std::fs::write(
            &path,
            line("a", 5, "h") + &line("b", 7, "h") + &line("a", 6, "h"),
        )
        .unwrap();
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
        let e = merge(&MergeArgs {
            preset: PresetName::Smoke,
            out: out.clone(),
            inputs: vec![s1.clone(), s2.clone()],
        })
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("s2.jsonl:1") && e.contains("goal-reward-5000"),
            "{e}"
        );
        assert!(
            !out.join("runs.jsonl").exists()
                || std::fs::read_to_string(out.join("runs.jsonl"))
                    .unwrap()
                    .is_empty(),
            "nothing merged"
        );
    }
}
