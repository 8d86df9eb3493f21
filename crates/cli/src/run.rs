//! `sarcoach run`: seeds × maps episodes in parallel, resumable, with a progress bar.

use crate::ScenarioArgs;
use crate::episode::{self, Method, SpaceArg, space_name};
use crate::summary::{self, EpisodeRecord};
use crate::sweep::{self, Sink};
use anyhow::{Context, Result, bail};
use clap::Args;
use sarcoach_core::ActionSpace;
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// Arguments of `sarcoach run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Policy to evaluate.
    #[arg(long, value_enum, default_value = "advisor-only")]
    method: Method,
    /// Action space of the advisor-only policy (the learners' is fixed: DQN discrete, SAC
    /// continuous).
    #[arg(long, value_enum, default_value = "continuous")]
    action_space: SpaceArg,
    /// Number of seeds.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
    seeds: u64,
    /// Maps per seed (N_maps).
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..))]
    maps: u64,
    /// First seed (seeds are first_seed .. first_seed + seeds).
    #[arg(long, default_value_t = 0)]
    first_seed: u64,
    /// Output directory [default: results/runs/<task>-<method>-<space>-rho<ρ>[-v<v_tar>]].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    jobs: Option<usize>,
}

use crate::sweep::{params_hash, read_lines};

/// Reads the episode records already in `path` (empty if it does not exist).
pub fn read_records(path: &Path) -> Result<Vec<EpisodeRecord>> {
    read_lines(path, "an episode record")
}

/// `sarcoach run`.
pub fn run(a: &RunArgs) -> Result<()> {
    let Some(end) = a.first_seed.checked_add(a.seeds) else {
        bail!(
            "--first-seed {} --seeds {}: the last seed would be beyond {}",
            a.first_seed,
            a.seeds,
            u64::MAX
        );
    };
    let Some(total) = a.seeds.checked_mul(a.maps) else {
        bail!(
            "--seeds {} --maps {}: more episodes than can be counted",
            a.seeds,
            a.maps
        );
    };
    let params = a.scenario.params()?;
    let space: ActionSpace = a.method.space(a.action_space.into());
    let task = params.simulator.scenario.task;
    let sc = &params.simulator.scenario;
    let density = params.simulator.world.obstacle_density;
    let out = a.out.clone().unwrap_or_else(|| {
        let mut name = format!(
            "{}-{}-{}-rho{density}",
            task.name(),
            a.method.name(),
            space_name(space)
        );
        if task == sarcoach_sim::Task::MovingTarget {
            name += &format!("-v{}", sc.target_speed_mps);
        }
        PathBuf::from("results/runs").join(name)
    });
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let hash = params_hash(&params)?;
    let jsonl = out.join("episodes.jsonl");
    let existing: Vec<EpisodeRecord> = sweep::resume(&jsonl, "an episode record")?;
    if let Some(r) = existing.iter().find(|r| {
        r.params_hash != hash || r.method != a.method || r.action_space != space || r.task != task
    }) {
        bail!(
            "{} holds episodes of another configuration (seed {}, map {}: {} {} {}, params {}); use another --out",
            jsonl.display(),
            r.seed,
            r.map,
            r.task.name(),
            r.method.name(),
            space_name(r.action_space),
            r.params_hash
        );
    }
    let done: HashSet<(u64, u64)> = existing.iter().map(|r| (r.seed, r.map)).collect();
    let seeds = a.first_seed..end;
    let todo: Vec<(u64, u64)> = seeds
        .clone()
        .flat_map(|s| (0..a.maps).map(move |m| (s, m)))
        .filter(|k| !done.contains(k))
        .collect();

    sweep::write_json(
        &out.join("run.json"),
        &sweep::provenance(&a.scenario.files(), &hash, &params, serde_json::json!({}))?,
    )?;

    let bar = sweep::progress(
        "",
        format!("{} {} ρ={density}", task.name(), a.method.name()),
        total,
        total - todo.len() as u64,
    )?;
    let sink = Sink::open(&jsonl)?;
    sweep::run_all(a.jobs, &todo, |&(seed, map)| {
        let e = episode::deploy(&params, a.method, space, seed, map)
            .with_context(|| format!("seed {seed}, map {map}"))?;
        sink.append(&EpisodeRecord::new(
            &params,
            a.method,
            space,
            seed,
            map,
            episode::world_seed(seed, map),
            &e,
            &hash,
        ))?;
        bar.inc(1);
        Ok(())
    })?;
    bar.finish_and_clear();

    let wanted: HashSet<(u64, u64)> = seeds
        .flat_map(|s| (0..a.maps).map(move |m| (s, m)))
        .collect();
    let mut records: Vec<EpisodeRecord> = read_records(&jsonl)?
        .into_iter()
        .filter(|r| wanted.contains(&(r.seed, r.map)))
        .collect();
    records.sort_by_key(|r| (r.seed, r.map));
    let row = summary::summarize(&records);
    let lead = ["Method"];
    let rows = vec![(vec![a.method.label().to_string()], row)];
    let title = format!(
        "{}, ρ = {density}{}, {} seeds × {} maps, {} actions",
        task.name(),
        if task == sarcoach_sim::Task::MovingTarget {
            format!(", v_tar = {}", sc.target_speed_mps)
        } else {
            format!(", K = {}", sc.num_goals)
        },
        a.seeds,
        a.maps,
        space_name(space)
    );
    let md = format!(
        "### {title}\n\n{}\n\n{}",
        summary::CELL_LEGEND,
        summary::markdown(&lead, &rows)
    );
    std::fs::write(out.join("summary.md"), &md)?;
    std::fs::write(out.join("summary.csv"), summary::csv(&lead, &rows))?;
    println!("{md}\nepisodes: {}", jsonl.display());
    Ok(())
}
