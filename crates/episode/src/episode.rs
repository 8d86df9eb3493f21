//! One episode: a world from the seed, a policy (advisor-only or a learner, learning or frozen),
//! the loop to the end. The loop is the only place where the simulator, the advisor and the
//! learner meet in-process; the DDS nodes run the same core calls across processes, and the same
//! [`Controller`] decides and learns in both.

pub use crate::controller::{Controller, Episode, Policy};
use anyhow::{Context, Result};
use sarcoach_advisor::{Advisor, Regime, ReplayMeta};
use sarcoach_config::Params;
use sarcoach_core::{ActionSpace, CommonParams};
use sarcoach_learn::obs::{build_observation, observation_len};
use sarcoach_learn::{
    Agent, AgentSpec, Algorithm, Component, Execution, Guidance, LearnerParams, ReplayKind,
};
use sarcoach_sim::{Env, Observation, RewardTerms, World};

/// The compared methods (§IV-B).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Double DQN, no advice, uniform replay.
    Dqn,
    /// DQN with eq. (10) arbitration and MA-ER.
    Hdqn,
    /// HDQN with uniform replay (ablation).
    HdqnNoMaer,
    /// SAC, no advice, uniform replay.
    Sac,
    /// SAC with eq. (10) arbitration and MA-ER.
    Hsac,
    /// HSAC with uniform replay (ablation).
    HsacNoMaer,
    /// The deterministic advisor executed without learning.
    AdvisorOnly,
    /// Not a method of the paper: the full-map planner, the task's ceiling (docs/design.md §D12).
    Planner,
    /// Beyond the paper: Double DQN under the collision-only shield (docs/design.md §L8), uniform
    /// replay; it learns from the executed actions.
    DqnShield,
    /// Beyond the paper: SAC under the collision-only shield, uniform replay.
    SacShield,
    /// Beyond the paper's default reading: HDQN with the speed cap binding only π_rec and π_safe
    /// (the cap as a soft bias), MA-ER.
    HdqnSoftCap,
    /// Beyond the paper's default reading: HSAC with the cap as a soft bias, MA-ER.
    HsacSoftCap,
    /// Beyond the paper: SAC trained with the jump-start hand-over (the advisor flies the first h
    /// steps of each training episode, docs/design.md §L9), uniform replay; alone when frozen.
    SacJsrl,
    /// Beyond the paper: Double DQN with the jump-start hand-over, uniform replay.
    DqnJsrl,
    /// Beyond the paper: SAC regularised toward the advisor-only policy's action by behaviour
    /// cloning with a Q-filter (docs/design.md §L11), uniform replay; its own actions executed.
    SacBc,
    /// Beyond the paper: a residual SAC on top of the advisor-only policy (docs/design.md §L12),
    /// uniform replay.
    SacResidual,
}

impl Method {
    /// Name as in the tables.
    pub fn label(self) -> &'static str {
        match self {
            Method::Dqn => "DQN",
            Method::Hdqn => "HDQN",
            Method::HdqnNoMaer => "HDQN (No MA-ER)",
            Method::Sac => "SAC",
            Method::Hsac => "HSAC",
            Method::HsacNoMaer => "HSAC (No MA-ER)",
            Method::AdvisorOnly => "Advisor-only",
            Method::Planner => "Planner (full map)",
            Method::DqnShield => "DQN + collision shield",
            Method::SacShield => "SAC + collision shield",
            Method::HdqnSoftCap => "HDQN (soft cap)",
            Method::HsacSoftCap => "HSAC (soft cap)",
            Method::SacJsrl => "SAC + jump start",
            Method::DqnJsrl => "DQN + jump start",
            Method::SacBc => "SAC + advisor BC (Q-filter)",
            Method::SacResidual => "SAC residual on the advisor",
        }
    }

    /// Name on the command line and in the records.
    pub fn name(self) -> &'static str {
        match self {
            Method::Dqn => "dqn",
            Method::Hdqn => "hdqn",
            Method::HdqnNoMaer => "hdqn-no-maer",
            Method::Sac => "sac",
            Method::Hsac => "hsac",
            Method::HsacNoMaer => "hsac-no-maer",
            Method::AdvisorOnly => "advisor-only",
            Method::Planner => "planner",
            Method::DqnShield => "dqn-shield",
            Method::SacShield => "sac-shield",
            Method::HdqnSoftCap => "hdqn-soft-cap",
            Method::HsacSoftCap => "hsac-soft-cap",
            Method::SacJsrl => "sac-jsrl",
            Method::DqnJsrl => "dqn-jsrl",
            Method::SacBc => "sac-bc",
            Method::SacResidual => "sac-residual",
        }
    }

    /// The learner configuration (`None` for advisor-only).
    pub fn spec(self) -> Option<AgentSpec> {
        let guided = |guidance| {
            Some(AgentSpec {
                algorithm: Algorithm::Sac,
                execution: Execution::Learner,
                replay: ReplayKind::Uniform,
                guidance,
            })
        };
        let s = |algorithm, execution, replay| {
            Some(AgentSpec {
                algorithm,
                execution,
                replay,
                guidance: Guidance::None,
            })
        };
        let (own, arb, shield, soft) = (
            Execution::Learner,
            Execution::Arbitrated,
            Execution::CollisionShield,
            Execution::CapsInShield,
        );
        match self {
            Method::Dqn => s(Algorithm::Dqn, own, ReplayKind::Uniform),
            Method::Hdqn => s(Algorithm::Dqn, arb, ReplayKind::ModeAware),
            Method::HdqnNoMaer => s(Algorithm::Dqn, arb, ReplayKind::Uniform),
            Method::Sac => s(Algorithm::Sac, own, ReplayKind::Uniform),
            Method::Hsac => s(Algorithm::Sac, arb, ReplayKind::ModeAware),
            Method::HsacNoMaer => s(Algorithm::Sac, arb, ReplayKind::Uniform),
            Method::AdvisorOnly | Method::Planner => None,
            Method::DqnShield => s(Algorithm::Dqn, shield, ReplayKind::Uniform),
            Method::SacShield => s(Algorithm::Sac, shield, ReplayKind::Uniform),
            Method::HdqnSoftCap => s(Algorithm::Dqn, soft, ReplayKind::ModeAware),
            Method::HsacSoftCap => s(Algorithm::Sac, soft, ReplayKind::ModeAware),
            Method::SacJsrl => s(Algorithm::Sac, own, ReplayKind::Uniform),
            Method::DqnJsrl => s(Algorithm::Dqn, own, ReplayKind::Uniform),
            Method::SacBc => guided(Guidance::BehaviourCloning),
            Method::SacResidual => guided(Guidance::Residual),
        }
    }

    /// The action space: fixed by the learner (and continuous for the planner), `fallback` for
    /// advisor-only.
    pub fn space(self, fallback: ActionSpace) -> ActionSpace {
        match self.spec().map(|s| s.algorithm) {
            Some(Algorithm::Dqn) => ActionSpace::Discrete,
            Some(Algorithm::Sac) => ActionSpace::Continuous,
            None if self == Method::Planner => ActionSpace::Continuous,
            None => fallback,
        }
    }

    /// Whether its training episodes start with the jump-start hand-over (docs/design.md §L9).
    pub fn jump_starts(self) -> bool {
        matches!(self, Method::SacJsrl | Method::DqnJsrl)
    }

    /// Whether its learner uses the advisor besides the execution (docs/design.md §L11, §L12) and
    /// so needs the coaching parameters.
    pub fn guided(self) -> bool {
        self.spec().is_some_and(|s| s.guidance != Guidance::None)
    }

    /// The policy of a method that does not learn (advisor-only, the planner) in `space`;
    /// `None` for a learner.
    pub fn fixed_policy(self, space: ActionSpace) -> Option<Policy<'static>> {
        match self {
            Method::AdvisorOnly => Some(Policy::Advisor(self.space(space))),
            Method::Planner => Some(Policy::Planner),
            _ => None,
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

/// Name of an action space in the records.
pub fn space_name(s: ActionSpace) -> &'static str {
    match s {
        ActionSpace::Discrete => "discrete",
        ActionSpace::Continuous => "continuous",
    }
}

/// splitmix64 finaliser: a bijection that decorrelates nearby integers.
pub fn mix(mut z: u64) -> u64 {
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

/// Tag that separates the learners' generator seeds from the world seeds.
const AGENT_STREAM: u64 = 0x5E_ED0F_A6E4;

/// The learner's generator seed for run seed `seed` and unit `unit` (a map, or a training run).
pub fn agent_seed(seed: u64, unit: u64) -> u64 {
    mix(world_seed(seed, unit) ^ AGENT_STREAM)
}

/// The generator seed of the one learner a training run of run seed `seed` trains (`sarcoach
/// train`, a limited-pretraining unit, the learner node): the unit past every map index.
pub fn training_agent_seed(seed: u64) -> u64 {
    agent_seed(seed, u64::MAX)
}

/// The generator seed of the learner node's acting copy in realtime (its weights follow the
/// learning copy's; only its own generator comes from here).
pub fn acting_copy_seed(seed: u64) -> u64 {
    agent_seed(seed, u64::MAX - 1)
}

/// Tag of the frozen evaluations' arbitration generators.
const EVAL_STREAM: u64 = 0x000E_7A1F_02E4;

/// The generator seed of a frozen evaluation episode on test map `map` of the learner trained
/// with run seed `seed` (design E1): its own stream, the same after every budget.
pub fn eval_seed(seed: u64, map: u64) -> u64 {
    mix(world_seed(seed, map) ^ EVAL_STREAM)
}

/// What one in-process episode produced: the controller's record and what only the simulator
/// knows.
#[derive(Debug, Clone)]
pub struct EpisodeResult {
    /// The episode as the controller saw it.
    pub episode: Episode,
    /// Return by term (`episode.ret` is their sum).
    pub terms: RewardTerms,
    /// The world flown in.
    pub world: World,
}

/// Steps of an episode by the eq. (10) component that chose the action, by how the executed
/// action relates to the advice of that step (§III-E metadata), and by regime.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ActionCounts {
    /// Chosen by π_rec (arbitrated methods only).
    pub recommend: u32,
    /// Chosen by π_safe.
    pub safe: u32,
    /// Chosen by π_exp (the learner's own choice).
    pub explore: u32,
    /// Executed action in A_rec(s) (discrete) or the recommended region (continuous).
    pub in_recommended: u32,
    /// Executed action in A_avoid(s).
    pub in_avoided: u32,
    /// Steps in the emergency regime.
    pub emergency: u32,
    /// Steps in the avoidance regime.
    pub avoidance: u32,
}

impl ActionCounts {
    pub(crate) fn count(&mut self, component: Option<Component>, meta: &ReplayMeta) {
        match component {
            Some(Component::Recommend) => self.recommend += 1,
            Some(Component::Safe) => self.safe += 1,
            Some(Component::Explore) => self.explore += 1,
            None => {}
        }
        self.in_recommended += u32::from(meta.in_recommended);
        self.in_avoided += u32::from(meta.in_avoided);
        self.emergency += u32::from(meta.regime == Regime::Emergency);
        self.avoidance += u32::from(meta.regime == Regime::Avoidance);
    }
}

/// The learner's input vector of an observation (one builder for the harness and the learner node).
pub fn observe(
    o: &Observation,
    common: &CommonParams,
    learner: &LearnerParams,
    out: &mut Vec<f32>,
) {
    build_observation(
        &o.measurement,
        &o.active_goal(),
        common,
        &learner.observation,
        out,
    );
}

/// A fresh learner of `method` (if it learns), seeded with `seed`.
pub fn new_agent(
    common: &CommonParams,
    learner: &LearnerParams,
    method: Method,
    seed: u64,
) -> Result<Option<Agent>> {
    match method.spec() {
        None => Ok(None),
        Some(spec) => Ok(Some(Agent::new(
            spec,
            observation_len(common),
            learner,
            common,
            seed,
        )?)),
    }
}

/// Runs one episode of `policy` in the world of `world_seed` (simulator params from `params`).
pub fn run_episode(params: &Params, policy: Policy<'_>, world_seed: u64) -> Result<EpisodeResult> {
    run_with(
        &mut Controller::new(&params.common, &params.learner, policy),
        params,
        world_seed,
        world_seed,
    )
}

/// Training episode `i` of run seed `seed`: `agent` explores and learns online in world
/// `world_seed(seed, i)` — the one training loop body of `sarcoach train` and the
/// limited-pretraining units, numbered as the learner node numbers its episodes.
pub fn train_episode(
    params: &Params,
    agent: &mut Agent,
    seed: u64,
    i: u64,
) -> Result<EpisodeResult> {
    guided_training_episode(params, agent, seed, i, 0)
}

/// [`train_episode`] with the jump-start hand-over: the advisor flies its first `guide_steps`
/// steps (docs/design.md §L9).
pub fn guided_training_episode(
    params: &Params,
    agent: &mut Agent,
    seed: u64,
    i: u64,
    guide_steps: u32,
) -> Result<EpisodeResult> {
    let ws = world_seed(seed, i);
    let mut controller = Controller::new(
        &params.common,
        &params.learner,
        Policy::Learner {
            agent,
            explore: true,
        },
    );
    controller.set_guide_steps(guide_steps);
    run_with(&mut controller, params, ws, ws)
        .with_context(|| format!("training episode {i} of seed {seed}"))
}

/// Runs episode `episode` (its world from `world_seed`) with `controller`, which may go on to
/// further episodes (`sarcoach train`, the training units).
pub fn run_with(
    controller: &mut Controller<'_>,
    params: &Params,
    episode: u64,
    world_seed: u64,
) -> Result<EpisodeResult> {
    let mut env = Env::new(params.common.clone(), params.simulator.clone())?;
    let mut advisor = Advisor::new(params.advisor.clone(), params.common.clone())?;
    let mut obs = env
        .reset(world_seed)
        .with_context(|| format!("generating world {world_seed}"))?;
    advisor.reset();
    controller.set_world(&env.world().context("no world after reset")?.grid);
    let mut terms = RewardTerms::default();
    controller.begin(episode, &obs);
    loop {
        let advice = advisor.advise(&obs.measurement, &obs.task_view());
        let action = controller.decide(&obs, &advice)?;
        let step = env.step(&action)?;
        controller
            .follow(&step.observation, step.reward, step.terminated, true)
            .with_context(|| format!("in world {world_seed}"))?;
        terms.accumulate(&step.info.terms);
        obs = step.observation;
        if let Some(outcome) = step.info.outcome {
            let world = env.world().cloned().context("world vanished after reset")?;
            return Ok(EpisodeResult {
                episode: controller.end(outcome, terms.total()),
                terms,
                world,
            });
        }
    }
}

/// The no-pretraining deployment of §IV-C: a fresh learner (or the advisor) for one episode in
/// map `map` of seed `seed`, updating online during it.
pub fn deploy(
    params: &Params,
    method: Method,
    space: ActionSpace,
    seed: u64,
    map: u64,
) -> Result<EpisodeResult> {
    let ws = world_seed(seed, map);
    if method.jump_starts() {
        anyhow::bail!(
            "{}: the jump-start hand-over needs training episodes (sarcoach train), not one deployment",
            method.name()
        );
    }
    if method.guided() {
        anyhow::bail!(
            "{}: a guided learner (docs/design.md §L11, §L12) runs in sarcoach train / evaluate only, where its coaching parameters are read",
            method.name()
        );
    }
    match new_agent(
        &params.common,
        &params.learner,
        method,
        agent_seed(seed, map),
    )? {
        None => run_episode(
            params,
            method
                .fixed_policy(space)
                .context("a method with neither a learner nor a fixed policy")?,
            ws,
        ),
        Some(mut agent) => run_episode(
            params,
            Policy::Learner {
                agent: &mut agent,
                explore: true,
            },
            ws,
        ),
    }
}
