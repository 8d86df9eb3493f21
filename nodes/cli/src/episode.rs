//! One evaluation episode: a world from the seed, a policy, the loop to the end.

use anyhow::{Context, Result};
use sarcoach_core::Point2;
use sarcoach_advisor::Advisor;
use sarcoach_config::Params;
use sarcoach_core::ActionSpace;
use sarcoach_sim::{Env, Outcome, RewardTerms, World};

/// Policies `run` can evaluate (the learners join with the learning crate).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The deterministic advisor executed without learning (§IV-B).
    AdvisorOnly,
}

impl Method {
    /// Name as in the tables.
    pub fn label(self) -> &'static str {
        match self {
            Method::AdvisorOnly => "Advisor-only",
        }
    }
}

/// Action-space names on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SpaceArg {
    /// 4 directions × 5 speed levels.
    Discrete,
    /// (v, Δψ).
    Continuous,
}

impl From<SpaceArg> for ActionSpace {
    fn from(s: SpaceArg) -> ActionSpace {
        match s {
            SpaceArg::Discrete => ActionSpace::Discrete,
            SpaceArg::Continuous => ActionSpace::Continuous,
        }
    }
}

/// splitmix64 finaliser: decorrelates nearby integers into independent-looking seeds.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The world seed of map `map` under run seed `seed`. Independent of the method, so every method
/// meets the same worlds (matched seeds, §IV-C).
pub fn world_seed(seed: u64, map: u64) -> u64 {
    mix(mix(seed) ^ map)
}

/// What one episode produced.
#[derive(Debug, Clone)]
pub struct EpisodeResult {
    /// Outcome.
    pub outcome: Outcome,
    /// Steps.
    pub steps: u32,
    /// Undiscounted return.
    pub ret: f64,
    /// Return by term.
    pub terms: RewardTerms,
    /// The world flown in.
    pub world: World,
    /// Vehicle positions, start included.
    pub path: Vec<Point2<f64>>,
    /// Target positions (moving target), start included.
    pub target_path: Vec<Point2<f64>>,
}

/// Runs one episode of `method` in the world of `world_seed`.
pub fn run_episode(params: &Params, method: Method, space: ActionSpace, world_seed: u64) -> Result<EpisodeResult> {
    let mut env = Env::new(params.common.clone(), params.simulator.clone())?;
    let mut advisor = Advisor::new(params.advisor.clone(), params.common.clone())?;
    let mut obs = env.reset(world_seed).with_context(|| format!("generating world {world_seed}"))?;
    advisor.reset();
    let mut path = vec![obs.measurement.position];
    let mut target_path: Vec<_> = obs.target.into_iter().collect();
    let mut terms = RewardTerms::default();
    loop {
        let action = match method {
            Method::AdvisorOnly => {
                let advice = advisor.advise(&obs.measurement, &obs.task_view());
                advisor.act(&advice, &obs.measurement, space)
            }
        };
        let step = env.step(&action)?;
        terms.accumulate(&step.info.terms);
        obs = step.observation;
        path.push(obs.measurement.position);
        target_path.extend(obs.target);
        if let Some(outcome) = step.info.outcome {
            let world = env.world().cloned().context("world vanished after reset")?;
            return Ok(EpisodeResult { outcome, steps: obs.step, ret: terms.total(), terms, world, path, target_path });
        }
    }
}
