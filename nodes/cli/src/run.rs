//! `sarcoach run`: seeds × maps episodes in parallel, resumable, with a progress bar.

use crate::ScenarioArgs;
use crate::episode::{self, Method, SpaceArg, space_name};
use crate::summary::{self, EpisodeRecord};
use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use sarcoach_core::ActionSpace;
use std::collections::HashSet;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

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

pub use sarcoach_episode::{git_commit, params_hash};

/// Reads the JSON lines already in `path` (empty if it does not exist); `what` names a line in
/// errors.
pub fn read_lines<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<Vec<T>> {
    Ok(read_numbered_lines(path, what)?.into_iter().map(|(_, r)| r).collect())
}

/// [`read_lines`] with each record's line number (from 1).
pub fn read_numbered_lines<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<Vec<(usize, T)>> {
    let f = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("opening {}", path.display())),
    };
    let mut out = Vec::new();
    for (n, line) in std::io::BufReader::new(f).lines().enumerate() {
        let line = line.with_context(|| format!("reading {}", path.display()))?;
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str(&line) {
            Ok(r) => out.push((n + 1, r)),
            Err(e) => bail!("{}:{}: not {what}: {e}", path.display(), n + 1),
        }
    }
    Ok(out)
}

/// Reads the episode records already in `path` (empty if it does not exist).
pub fn read_records(path: &Path) -> Result<Vec<EpisodeRecord>> {
    read_lines(path, "an episode record")
}

/// Drops a last line cut short by a kill mid-write (no trailing newline), so that appending
/// resumes on a clean line boundary. Complete lines are never touched.
pub fn repair_tail(path: &Path) -> Result<()> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    if bytes.last().is_some_and(|&b| b != b'\n') {
        let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        eprintln!("warning: {}: dropping a truncated last line ({} bytes)", path.display(), bytes.len() - keep);
        let f = std::fs::OpenOptions::new().write(true).open(path).with_context(|| format!("opening {}", path.display()))?;
        f.set_len(keep as u64).with_context(|| format!("truncating {}", path.display()))?;
    }
    Ok(())
}

/// `sarcoach run`.
pub fn run(a: &RunArgs) -> Result<()> {
    let Some(end) = a.first_seed.checked_add(a.seeds) else {
        bail!("--first-seed {} --seeds {}: the last seed would be beyond {}", a.first_seed, a.seeds, u64::MAX);
    };
    let Some(total) = a.seeds.checked_mul(a.maps) else {
        bail!("--seeds {} --maps {}: more episodes than can be counted", a.seeds, a.maps);
    };
    let params = a.scenario.params()?;
    let space: ActionSpace = a.method.space(a.action_space.into());
    let task = params.simulator.scenario.task;
    let sc = &params.simulator.scenario;
    let density = params.simulator.world.obstacle_density;
    let out = a.out.clone().unwrap_or_else(|| {
        let mut name = format!("{}-{}-{}-rho{density}", task.name(), a.method.name(), space_name(space));
        if task == sarcoach_sim::Task::MovingTarget {
            name += &format!("-v{}", sc.target_speed_mps);
        }
        PathBuf::from("results/runs").join(name)
    });
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let hash = params_hash(&params)?;
    let jsonl = out.join("episodes.jsonl");
    repair_tail(&jsonl)?;
    let existing = read_records(&jsonl)?;
    if let Some(r) = existing.iter().find(|r| r.params_hash != hash || r.method != a.method || r.action_space != space || r.task != task) {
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
    let todo: Vec<(u64, u64)> = seeds.clone().flat_map(|s| (0..a.maps).map(move |m| (s, m))).filter(|k| !done.contains(k)).collect();

    let provenance = serde_json::json!({
        "command": std::env::args().collect::<Vec<_>>(),
        "git_commit": git_commit(),
        "sarcoach_version": env!("CARGO_PKG_VERSION"),
        "params_files": a.scenario.files(),
        "params_hash": hash,
        "params": params,
    });
    std::fs::write(out.join("run.json"), serde_json::to_string_pretty(&provenance)? + "\n").with_context(|| format!("writing {}", out.join("run.json").display()))?;

    let bar = ProgressBar::new(total).with_position(total - todo.len() as u64);
    bar.set_style(ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} episodes  {elapsed_precise} elapsed, ETA {eta_precise}")?.progress_chars("=> "));
    bar.set_message(format!("{} {} ρ={density}", task.name(), a.method.name()));
    let file = std::fs::OpenOptions::new().create(true).append(true).open(&jsonl).with_context(|| format!("opening {}", jsonl.display()))?;
    let writer = Mutex::new(file);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(a.jobs.unwrap_or_else(crate::cores)).build()?;
    pool.install(|| {
        todo.par_iter().try_for_each(|&(seed, map)| -> Result<()> {
            let e = episode::deploy(&params, a.method, space, seed, map).with_context(|| format!("seed {seed}, map {map}"))?;
            let rec = EpisodeRecord::new(&params, a.method, space, seed, map, episode::world_seed(seed, map), &e, &hash);
            let line = serde_json::to_string(&rec)? + "\n";
            {
                let mut f = writer.lock().map_err(|_| anyhow::anyhow!("episode writer poisoned"))?;
                f.write_all(line.as_bytes()).with_context(|| format!("writing {}", jsonl.display()))?;
                f.flush()?;
            }
            bar.inc(1);
            Ok(())
        })
    })?;
    bar.finish_and_clear();

    let wanted: HashSet<(u64, u64)> = seeds.flat_map(|s| (0..a.maps).map(move |m| (s, m))).collect();
    let mut records: Vec<EpisodeRecord> = read_records(&jsonl)?.into_iter().filter(|r| wanted.contains(&(r.seed, r.map))).collect();
    records.sort_by_key(|r| (r.seed, r.map));
    let row = summary::summarize(&records);
    let lead = ["Method"];
    let rows = vec![(vec![a.method.label().to_string()], row)];
    let title = format!(
        "{}, ρ = {density}{}, {} seeds × {} maps, {} actions",
        task.name(),
        if task == sarcoach_sim::Task::MovingTarget { format!(", v_tar = {}", sc.target_speed_mps) } else { format!(", K = {}", sc.num_goals) },
        a.seeds,
        a.maps,
        space_name(space)
    );
    let md = format!("### {title}\n\n{}\n\n{}", summary::CELL_LEGEND, summary::markdown(&lead, &rows));
    std::fs::write(out.join("summary.md"), &md)?;
    std::fs::write(out.join("summary.csv"), summary::csv(&lead, &rows))?;
    println!("{md}\nepisodes: {}", jsonl.display());
    Ok(())
}
