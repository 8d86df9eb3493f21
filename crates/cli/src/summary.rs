//! Per-episode records and the paper-style summary: rates, steps-to-success and return as
//! mean ± std across seeds (each seed's value is taken over its maps first, as in §IV), and a
//! 95 % confidence interval of the rates and the return from a bootstrap at the level at which
//! the worlds are shared: two-stage (seeds with replacement, then the maps within each drawn
//! seed) where each seed has worlds of its own, crossed (seeds and maps drawn separately) where
//! every seed flies the same maps; percentile interval of [`BOOTSTRAP_RESAMPLES`] resamples, from
//! a fixed seed so the tables are reproducible.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use sarcoach_sim::{Outcome, RewardTerms, Task};

/// A record's task by its name on the command line (`multi-goal`), as the result files have
/// always written it (the parameter files spell it `multi_goal`).
mod task_name {
    use sarcoach_sim::Task;

    pub fn serialize<S: serde::Serializer>(t: &Task, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(t.name())
    }

    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Task, D::Error> {
        let name = <std::borrow::Cow<'de, str> as serde::Deserialize>::deserialize(d)?;
        [Task::MultiGoal, Task::MovingTarget]
            .into_iter()
            .find(|t| t.name() == name)
            .ok_or_else(|| {
                serde::de::Error::custom(format!(
                    "unknown task {name:?}: expected multi-goal or moving-target"
                ))
            })
    }
}
use std::collections::BTreeMap;

/// One JSON line of `episodes.jsonl`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeRecord {
    /// Mission (`multi-goal` / `moving-target` in the file).
    #[serde(with = "task_name")]
    pub task: Task,
    /// Method (`advisor-only`, … in the file).
    pub method: crate::episode::Method,
    /// `discrete` / `continuous`.
    pub action_space: sarcoach_core::ActionSpace,
    /// ρ.
    pub density: f64,
    /// K.
    pub num_goals: usize,
    /// v_tar, m/s.
    pub target_speed_mps: f64,
    /// Run seed.
    pub seed: u64,
    /// Map index under the seed.
    pub map: u64,
    /// Seed of the world actually generated.
    pub world_seed: u64,
    /// Outcome.
    pub outcome: Outcome,
    /// Steps.
    pub steps: u32,
    /// Undiscounted return.
    #[serde(rename = "return")]
    pub ret: f64,
    /// Return by reward term.
    pub terms: RewardTerms,
    /// Fingerprint of the resolved parameters.
    pub params_hash: String,
    /// Gradient steps taken during the episode (0 for frozen or advisor-only episodes).
    #[serde(default)]
    pub updates: u64,
    /// Steps by eq. (10) component, by relation to the advice and by regime (absent in records
    /// written before it was kept).
    #[serde(default)]
    pub actions: crate::episode::ActionCounts,
}

impl EpisodeRecord {
    /// The record of episode `e` of `method` in map `map` of `seed`, simulated with `params`.
    // Flat by design until the records are typed with the Method/Task enums.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        params: &sarcoach_config::Params,
        method: crate::episode::Method,
        space: sarcoach_core::ActionSpace,
        seed: u64,
        map: u64,
        world_seed: u64,
        e: &crate::episode::EpisodeResult,
        params_hash: &str,
    ) -> Self {
        let sc = &params.simulator.scenario;
        EpisodeRecord {
            task: sc.task,
            method,
            action_space: space,
            density: params.simulator.world.obstacle_density,
            num_goals: sc.num_goals,
            target_speed_mps: sc.target_speed_mps,
            seed,
            map,
            world_seed,
            outcome: e.episode.outcome,
            steps: e.episode.steps,
            ret: e.episode.ret,
            terms: e.terms,
            params_hash: params_hash.into(),
            updates: e.episode.updates,
            actions: e.episode.actions,
        }
    }
}

/// mean ± sample standard deviation (0 for a single value; NaN when empty).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeanStd {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation.
    pub std: f64,
}

impl MeanStd {
    /// Of a list of values.
    pub fn of(xs: &[f64]) -> Self {
        if xs.is_empty() {
            return Self {
                mean: f64::NAN,
                std: f64::NAN,
            };
        }
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = if xs.len() > 1 {
            xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        Self {
            mean,
            std: var.sqrt(),
        }
    }

    fn fmt(&self, decimals: usize) -> String {
        if self.mean.is_nan() {
            "–".into()
        } else {
            format!("{:.*} ± {:.*}", decimals, self.mean, decimals, self.std)
        }
    }
}

/// Resamples of the bootstrap confidence intervals.
pub const BOOTSTRAP_RESAMPLES: usize = 2000;

/// 95 % percentile interval of the mean of `per_seed` values (one list per seed) by the two-stage
/// bootstrap: draw seeds with replacement, then each drawn seed's values with replacement.
/// `(NaN, NaN)` when there is nothing.
pub fn bootstrap_ci(per_seed: &[Vec<f64>], rng: &mut impl Rng) -> (f64, f64) {
    let per_seed: Vec<&Vec<f64>> = per_seed.iter().filter(|v| !v.is_empty()).collect();
    if per_seed.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut stats = Vec::with_capacity(BOOTSTRAP_RESAMPLES);
    for _ in 0..BOOTSTRAP_RESAMPLES {
        let (mut sum, mut n) = (0.0, 0usize);
        for _ in 0..per_seed.len() {
            let v = per_seed[rng.random_range(0..per_seed.len())];
            for _ in 0..v.len() {
                sum += v[rng.random_range(0..v.len())];
            }
            n += v.len();
        }
        stats.push(sum / n as f64);
    }
    stats.sort_by(f64::total_cmp);
    (
        stats[BOOTSTRAP_RESAMPLES * 25 / 1000],
        stats[BOOTSTRAP_RESAMPLES * 975 / 1000 - 1],
    )
}

/// 95 % percentile interval of the mean of `cells` — one value per (seed, map), maps shared by
/// every seed (the test maps of Tables IV–VI) — by the crossed bootstrap: each resample draws the
/// seeds and the maps with replacement, separately, and averages over the drawn seed × map grid
/// (the cells it holds, if the grid has holes). Neither seeds nor maps are independent draws on
/// their own there: a map is flown by every seed, a seed's network flies every map.
/// `(NaN, NaN)` when there is nothing.
pub fn crossed_ci(cells: &BTreeMap<(u64, u64), f64>, rng: &mut impl Rng) -> (f64, f64) {
    let seeds: Vec<u64> = cells
        .keys()
        .map(|k| k.0)
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let maps: Vec<u64> = cells
        .keys()
        .map(|k| k.1)
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    if cells.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let grid: Vec<Vec<Option<f64>>> = seeds
        .iter()
        .map(|&s| maps.iter().map(|&m| cells.get(&(s, m)).copied()).collect())
        .collect();
    let mut weight = vec![0u32; maps.len()];
    let mut stats = Vec::with_capacity(BOOTSTRAP_RESAMPLES);
    for _ in 0..BOOTSTRAP_RESAMPLES {
        weight.iter_mut().for_each(|w| *w = 0);
        for _ in 0..maps.len() {
            weight[rng.random_range(0..maps.len())] += 1;
        }
        let (mut sum, mut n) = (0.0, 0.0);
        for _ in 0..seeds.len() {
            for (w, x) in weight.iter().zip(&grid[rng.random_range(0..seeds.len())]) {
                if let (true, Some(x)) = (*w > 0, x) {
                    sum += f64::from(*w) * x;
                    n += f64::from(*w);
                }
            }
        }
        if n > 0.0 {
            stats.push(sum / n);
        }
    }
    if stats.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    stats.sort_by(f64::total_cmp);
    let k = stats.len();
    (stats[k * 25 / 1000], stats[k * 975 / 1000 - 1])
}

/// One row of a results table.
#[derive(Debug, Clone)]
pub struct Row {
    /// Rate of each outcome, in [`Outcome::ALL`] order.
    pub rates: [MeanStd; 4],
    /// 95 % bootstrap interval of each rate (over all episodes: seeds then maps within each, or
    /// seeds and maps separately where the maps are shared, [`crossed_ci`]).
    pub rate_ci: [(f64, f64); 4],
    /// Steps to success (seeds without a success are left out).
    pub steps_to_success: MeanStd,
    /// Return.
    pub ret: MeanStd,
    /// 95 % bootstrap interval of the return.
    pub ret_ci: (f64, f64),
    /// Episode length in steps, whatever the outcome.
    pub episode_steps: MeanStd,
    /// Episodes summarised.
    pub episodes: usize,
    /// Seeds summarised.
    pub seeds: usize,
}

/// Summarises `records` (one configuration) into a row.
pub fn summarize(records: &[EpisodeRecord]) -> Row {
    let mut by_seed: BTreeMap<u64, Vec<&EpisodeRecord>> = BTreeMap::new();
    for r in records {
        by_seed.entry(r.seed).or_default().push(r);
    }
    let mut rates: [Vec<f64>; 4] = Default::default();
    let (mut steps, mut rets, mut lengths) = (Vec::new(), Vec::new(), Vec::new());
    for eps in by_seed.values() {
        let n = eps.len() as f64;
        for (k, o) in Outcome::ALL.iter().enumerate() {
            rates[k].push(eps.iter().filter(|e| e.outcome == *o).count() as f64 / n);
        }
        let ok: Vec<f64> = eps
            .iter()
            .filter(|e| e.outcome == Outcome::Success)
            .map(|e| f64::from(e.steps))
            .collect();
        if !ok.is_empty() {
            steps.push(ok.iter().sum::<f64>() / ok.len() as f64);
        }
        rets.push(eps.iter().map(|e| e.ret).sum::<f64>() / n);
        lengths.push(eps.iter().map(|e| f64::from(e.steps)).sum::<f64>() / n);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(0xB007_57A9);
    // Worlds flown under more than one seed (the shared test maps): the crossed bootstrap;
    // otherwise every seed has worlds of its own and the maps nest in the seeds.
    let mut seeds_of_world: BTreeMap<u64, std::collections::BTreeSet<u64>> = BTreeMap::new();
    for r in records {
        seeds_of_world
            .entry(r.world_seed)
            .or_default()
            .insert(r.seed);
    }
    let shared = seeds_of_world.values().any(|s| s.len() > 1);
    let mut ci = |f: &dyn Fn(&EpisodeRecord) -> f64| {
        if shared {
            crossed_ci(
                &records
                    .iter()
                    .map(|e| ((e.seed, e.world_seed), f(e)))
                    .collect(),
                &mut rng,
            )
        } else {
            bootstrap_ci(
                &by_seed
                    .values()
                    .map(|eps| eps.iter().map(|e| f(e)).collect())
                    .collect::<Vec<Vec<f64>>>(),
                &mut rng,
            )
        }
    };
    let rate_ci = Outcome::ALL.map(|o| ci(&|e| f64::from(u8::from(e.outcome == o))));
    let ret_ci = ci(&|e| e.ret);
    Row {
        rates: [
            MeanStd::of(&rates[0]),
            MeanStd::of(&rates[1]),
            MeanStd::of(&rates[2]),
            MeanStd::of(&rates[3]),
        ],
        rate_ci,
        steps_to_success: MeanStd::of(&steps),
        ret: MeanStd::of(&rets),
        ret_ci,
        episode_steps: MeanStd::of(&lengths),
        episodes: records.len(),
        seeds: by_seed.len(),
    }
}

/// Header of the paper's tables; `lead` names the leading columns.
const COLUMNS: [&str; 7] = [
    "Success",
    "Collision",
    "Battery depletion",
    "Timeout",
    "Steps to success",
    "Return",
    "Episodes (seeds)",
];

fn interval((lo, hi): (f64, f64), decimals: usize) -> String {
    if lo.is_nan() {
        String::new()
    } else {
        format!(" [{lo:.decimals$}, {hi:.decimals$}]")
    }
}

fn cells(r: &Row) -> Vec<String> {
    let mut c: Vec<String> = r
        .rates
        .iter()
        .zip(r.rate_ci)
        .map(|(m, ci)| m.fmt(2) + &interval(ci, 2))
        .collect();
    c.push(r.steps_to_success.fmt(0));
    c.push(r.ret.fmt(0) + &interval(r.ret_ci, 0));
    c.push(format!("{} ({})", r.episodes, r.seeds));
    c
}

/// What the cells of [`markdown`] mean (for the text above a table).
pub const CELL_LEGEND: &str = "Cells: mean ± std over seeds (each seed's rate over its maps first; the paper's ± is over its evaluation runs), then the 95 % bootstrap interval [lo, hi] (seeds resampled, then maps within each; where every seed flew the same maps, as on the test maps, seeds and maps resampled separately).";

/// Markdown table with leading columns `lead` (e.g. `["Method"]` or `["ρ", "V_tar", "Method"]`).
pub fn markdown(lead: &[&str], rows: &[(Vec<String>, Row)]) -> String {
    let mut s = String::new();
    let header: Vec<&str> = lead.iter().copied().chain(COLUMNS).collect();
    s += &format!("| {} |\n", header.join(" | "));
    s += &format!("|{}\n", "---|".repeat(header.len()));
    for (keys, row) in rows {
        let all: Vec<String> = keys.iter().cloned().chain(cells(row)).collect();
        s += &format!("| {} |\n", all.join(" | "));
    }
    s
}

/// A CSV field, quoted (RFC 4180) when it holds a comma, a quote or a line break.
fn quote(field: &str) -> String {
    if field.contains([',', '"', '\n']) {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_string()
    }
}

/// CSV with means and stds in separate columns.
pub fn csv(lead: &[&str], rows: &[(Vec<String>, Row)]) -> String {
    let mut s = lead.join(",");
    for c in [
        "success",
        "collision",
        "battery_depletion",
        "timeout",
        "steps_to_success",
        "return",
    ] {
        s += &format!(",{c}_mean,{c}_std");
    }
    for c in [
        "success",
        "collision",
        "battery_depletion",
        "timeout",
        "return",
    ] {
        s += &format!(",{c}_ci_lo,{c}_ci_hi");
    }
    s += ",episodes,seeds\n";
    for (keys, r) in rows {
        s += &keys.iter().map(|k| quote(k)).collect::<Vec<_>>().join(",");
        for m in r.rates.iter().chain([&r.steps_to_success, &r.ret]) {
            s += &format!(",{},{}", m.mean, m.std);
        }
        for (lo, hi) in r.rate_ci.iter().chain([&r.ret_ci]) {
            s += &format!(",{lo},{hi}");
        }
        s += &format!(",{},{}\n", r.episodes, r.seeds);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(seed: u64, outcome: Outcome, steps: u32, ret: f64) -> EpisodeRecord {
        EpisodeRecord {
            task: Task::MultiGoal,
            method: crate::episode::Method::AdvisorOnly,
            action_space: sarcoach_core::ActionSpace::Continuous,
            density: 0.2,
            num_goals: 3,
            target_speed_mps: 2.0,
            seed,
            map: 0,
            world_seed: 0,
            outcome,
            steps,
            ret,
            terms: RewardTerms::default(),
            params_hash: String::new(),
            updates: 0,
            actions: Default::default(),
        }
    }

    /// Typed records keep the files' names: kebab-case task and method, snake-case action space
    /// (what the committed results and the Python scripts read); a task spelled otherwise is
    /// refused by name.
    #[test]
    fn records_write_and_read_the_names_of_the_result_files() {
        let mut r = rec(3, Outcome::Success, 10, 1.5);
        r.task = Task::MovingTarget;
        r.method = crate::episode::Method::HsacNoMaer;
        let json = serde_json::to_value(&r).unwrap();
        assert_eq!(
            (
                json["task"].as_str(),
                json["method"].as_str(),
                json["action_space"].as_str()
            ),
            (
                Some("moving-target"),
                Some("hsac-no-maer"),
                Some("continuous")
            )
        );
        assert_eq!(
            serde_json::from_value::<EpisodeRecord>(json.clone()).unwrap(),
            r
        );
        let mut bad = json;
        bad["task"] = serde_json::json!("moving_target");
        let e = serde_json::from_value::<EpisodeRecord>(bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown task \"moving_target\""), "{e}");
    }

    #[test]
    fn mean_and_std_across_seeds_by_hand() {
        // Seed 0: 1 success of 2 (rate 0.5, 100 steps); seed 1: 2 of 2 (rate 1.0, mean 200 steps).
        let r = summarize(&[
            rec(0, Outcome::Success, 100, 10.0),
            rec(0, Outcome::Collision, 5, -10.0),
            rec(1, Outcome::Success, 150, 20.0),
            rec(1, Outcome::Success, 250, 40.0),
        ]);
        assert!((r.rates[0].mean - 0.75).abs() < 1e-12);
        assert!((r.rates[0].std - (0.125f64).sqrt()).abs() < 1e-12); // ((0.25² + 0.25²)/1)^½
        assert!((r.rates[1].mean - 0.25).abs() < 1e-12);
        assert!((r.steps_to_success.mean - 150.0).abs() < 1e-12);
        assert!((r.ret.mean - 15.0).abs() < 1e-12); // seed means 0 and 30
        assert!((r.episode_steps.mean - 126.25).abs() < 1e-12); // seed means 52.5 and 200
        let md = markdown(&["Method"], &[(vec!["x".into()], r.clone())]);
        let c = csv(
            &["Task", "Method"],
            &[(vec!["a, b \"c\"".into(), "x".into()], r)],
        );
        assert!(
            c.lines()
                .nth(1)
                .unwrap()
                .starts_with("\"a, b \"\"c\"\"\",x,0.75,"),
            "{c}"
        );
        assert!(md.contains("| x | 0.75 ± 0.35 ["), "{md}");
        assert!(md.contains("| 150 ± 71 | 15 ± 21 ["), "{md}");
        assert!(md.ends_with("| 4 (2) |\n"), "{md}");
    }

    #[test]
    fn shared_maps_give_the_crossed_interval_of_their_number() {
        // 5 seeds × the same 50 maps, the outcome a property of the map alone (rate 0.3): the
        // seeds add no information, so the 95 % interval is the binomial one of 50 maps,
        // 0.3 ± 1.96·√(0.21/50) = ±0.127, not of 250 episodes (±0.057, what nesting the maps in
        // the seeds would claim).
        let cells: BTreeMap<(u64, u64), f64> = (0..5)
            .flat_map(|s| (0..50u64).map(move |m| ((s, m), f64::from(u8::from(m % 10 < 3)))))
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (lo, hi) = crossed_ci(&cells, &mut rng);
        let half = 1.96 * (0.3f64 * 0.7 / 50.0).sqrt();
        assert!(lo < 0.3 && hi > 0.3, "{lo} {hi}");
        assert!(
            (hi - lo - 2.0 * half).abs() < 0.03,
            "width {} vs {}",
            hi - lo,
            2.0 * half
        );
        // summarize picks it when worlds repeat across seeds, and nests otherwise.
        let rows = |shared: bool| -> Vec<EpisodeRecord> {
            cells
                .iter()
                .map(|(&(s, m), &x)| {
                    let mut r = rec(
                        s,
                        if x > 0.5 {
                            Outcome::Success
                        } else {
                            Outcome::Timeout
                        },
                        10,
                        0.0,
                    );
                    r.world_seed = if shared { m } else { s * 1000 + m };
                    r
                })
                .collect()
        };
        let (wide, narrow) = (
            summarize(&rows(true)).rate_ci[0],
            summarize(&rows(false)).rate_ci[0],
        );
        assert!(
            wide.1 - wide.0 > 0.2 && narrow.1 - narrow.0 < 0.14,
            "shared {wide:?}, own worlds {narrow:?}"
        );
        assert!(crossed_ci(&BTreeMap::new(), &mut rng).0.is_nan());
    }

    #[test]
    fn bootstrap_interval_against_the_normal_approximation() {
        // Second method: 5 seeds × 50 episodes of a rate p = 0.3 with no seed effect; the two-stage
        // bootstrap's 95 % interval then matches the binomial normal interval for 250 episodes,
        // p ± 1.96·√(p(1−p)/250) = 0.3 ± 0.057, to within a few thousandths, and holds the mean.
        let per_seed: Vec<Vec<f64>> = (0..5)
            .map(|s| {
                (0..50)
                    .map(|i| f64::from(u8::from((i + 7 * s) % 10 < 3)))
                    .collect()
            })
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (lo, hi) = bootstrap_ci(&per_seed, &mut rng);
        let half = 1.96 * (0.3f64 * 0.7 / 250.0).sqrt();
        assert!(lo < 0.3 && hi > 0.3, "{lo} {hi}");
        assert!(
            (hi - lo - 2.0 * half).abs() < 0.012,
            "width {} vs {}",
            hi - lo,
            2.0 * half
        );
        // No spread at all: a point interval; nothing: NaN.
        assert_eq!(
            bootstrap_ci(&[vec![1.0; 4], vec![1.0; 4]], &mut rng),
            (1.0, 1.0)
        );
        assert!(bootstrap_ci(&[], &mut rng).0.is_nan());
    }
}
