//! One learner as the harness and the learner node use it: act on an observation (with or
//! without the advisor's arbitration), store the executed transition, update on schedule.

use std::collections::HashMap;

use candle_core::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sarcoach_advisor::{ActionMask, Advice, AdviceReader, ReplayMeta};
use sarcoach_core::{Action, CommonParams, DiscreteAction, Measurement};

use crate::arbitration::{self, Component, Execution};
use crate::dqn::{Dqn, UpdateStats};
use crate::error::LearnError;
use crate::nn::{Adam, Mlp};
use crate::params::{GuidanceParams, LearnerParams, ScheduleParams};
use crate::replay::{Batch, Replay, ReplayKind, ReplayState, Transition};
use crate::sac::{ACTION_DIM, Sac};

/// Which learning algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Algorithm {
    /// Double DQN over the discrete action set.
    Dqn,
    /// SAC over the continuous action space.
    Sac,
}

/// A learner configuration: the methods of §IV-B are combinations of these (and the methods
/// beyond the paper, docs/design.md §L8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct AgentSpec {
    /// DQN or SAC.
    pub algorithm: Algorithm,
    /// How the executed action comes from the learner's: eq. (10) arbitration with the advisor
    /// for the H-methods, the learner's own action for the unadvised ones.
    pub execution: Execution,
    /// Uniform replay or MA-ER.
    pub replay: ReplayKind,
    /// What the advisor adds to the learning beyond eq. (10) (methods beyond the paper,
    /// docs/design.md §L11, §L12; SAC only).
    #[serde(default)]
    pub guidance: Guidance,
}

/// How an SAC learner uses the advisor besides the execution (methods beyond the paper).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Guidance {
    /// Nothing besides the execution.
    #[default]
    None,
    /// Advisor-regularised learning (docs/design.md §L11): every transition stores the advisor-only
    /// policy's action at its state, and the actor loss adds behaviour cloning toward it wherever
    /// the critics value it above the actor's own action (the Q-filter).
    BehaviourCloning,
    /// A residual learner (docs/design.md §L12): the executed action is the advisor-only policy's
    /// plus the actor's output scaled by `coaching.residual.scale`; the actor and critics work on
    /// the residual.
    Residual,
}

impl AgentSpec {
    /// The execution of the method.
    pub fn execution(self) -> Execution {
        self.execution
    }
}

/// The advisor's view of the current step, for arbitration.
#[derive(Debug, Clone, Copy)]
pub struct Guide<'a> {
    /// The advice for this state.
    pub advice: &'a Advice,
    /// Applies the advice to continuous actions (its avoided-set test, §A4).
    pub reader: &'a AdviceReader,
    /// The measured state.
    pub measurement: &'a Measurement,
}

/// The chosen action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// What to execute.
    pub action: Action,
    /// Its network encoding (the discrete id, or the squashed pair), stored in replay.
    pub encoded: [f32; ACTION_DIM],
    /// The eq. (10) component that chose it (`None` without arbitration).
    pub component: Option<Component>,
    /// The advisor-only policy's action at this state in the network encoding, stored beside the
    /// executed one by a learner with [`Guidance::BehaviourCloning`] (`None` otherwise).
    pub teacher: Option<[f32; ACTION_DIM]>,
}

// One per agent, never moved on the hot path: boxing the larger variant would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
enum Net {
    Dqn(Dqn),
    Sac(Sac),
}

/// Counters a checkpoint carries besides the tensors.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Counters {
    /// Environment steps observed.
    pub env_steps: u64,
    /// Gradient steps taken.
    pub updates: u64,
    /// Adam step counts, by optimiser.
    pub adam_steps: Vec<(String, u64)>,
    /// Generator state: seed, stream, word position (as decimal text: 128 bits).
    pub rng: ([u8; 32], u64, String),
}

/// What an acting copy of a learner needs from it: the acting network's weights (the online
/// Q-network, or the actor) and the position in the exploration schedule. A realtime controller
/// acts with a copy while the learner updates on its own thread.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicySnapshot {
    /// Algorithm the weights are for.
    pub algorithm: Algorithm,
    /// Environment steps the learner has observed (ε schedule).
    pub env_steps: u64,
    /// Weights of each layer, row-major.
    pub weights: Vec<Vec<f32>>,
}

/// The parts of a learning step ([`Agent::observe_marked`]), each reported as it ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepPart {
    /// The transition is stored.
    Push,
    /// A minibatch is drawn (with its importance weights under prioritised replay).
    Sample,
    /// The network update on it.
    Update,
    /// The minibatch's priorities are set from its TD errors.
    Priorities,
}

/// A learner with its replay and its own seeded generator.
#[derive(Debug)]
pub struct Agent {
    spec: AgentSpec,
    p: LearnerParams,
    common: CommonParams,
    net: Net,
    replay: Replay,
    rng: ChaCha8Rng,
    env_steps: u64,
    obs_dim: usize,
    batch: Batch,
    scratch: [Vec<f32>; 2],
    /// When false, `observe` stores nothing and never updates (frozen evaluation).
    pub learning: bool,
    /// How its actions are executed: the method's own ([`AgentSpec::execution`]) unless an
    /// evaluation sets another (docs/design.md §L8).
    pub execution: Execution,
    /// The parameters of its [`Guidance`] ([`Agent::set_guidance`]); `None` until given.
    guidance: Option<GuidanceParams>,
}

impl Agent {
    /// A fresh learner; every weight is drawn from the generator seeded with `seed`.
    pub fn new(
        spec: AgentSpec,
        obs_dim: usize,
        p: &LearnerParams,
        common: &CommonParams,
        seed: u64,
    ) -> Result<Self, LearnError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (net, act_dim) = match spec.algorithm {
            Algorithm::Dqn => {
                let n = usize::from(common.uav.discrete_speed_levels)
                    * sarcoach_core::Cardinal::ALL.len();
                (Net::Dqn(Dqn::new(obs_dim, n, p, &mut rng)?), 1)
            }
            Algorithm::Sac if spec.guidance == Guidance::BehaviourCloning => {
                // The executed action, then the advisor's.
                (Net::Sac(Sac::new(obs_dim, p, &mut rng)?), 2 * ACTION_DIM)
            }
            Algorithm::Sac => (Net::Sac(Sac::new(obs_dim, p, &mut rng)?), ACTION_DIM),
        };
        if spec.guidance != Guidance::None && spec.algorithm != Algorithm::Sac {
            return Err(LearnError::Unsupported(format!(
                "{:?} guidance is defined for SAC only",
                spec.guidance
            )));
        }
        let replay = Replay::new(
            spec.replay,
            &p.replay,
            p.training.replay_capacity,
            obs_dim,
            act_dim,
        );
        let execution = spec.execution();
        Ok(Agent {
            spec,
            p: p.clone(),
            common: common.clone(),
            net,
            replay,
            rng,
            env_steps: 0,
            obs_dim,
            batch: Batch::default(),
            scratch: [Vec::new(), Vec::new()],
            learning: true,
            execution,
            guidance: None,
        })
    }

    /// Gives a learner with [`Guidance`] its parameters (checked); a guided learner acts and
    /// learns only once it has them.
    pub fn set_guidance(&mut self, params: GuidanceParams) -> Result<(), LearnError> {
        params
            .validate()
            .map_err(|e| LearnError::Unsupported(format!("coaching parameters: {e}")))?;
        self.guidance = Some(params);
        Ok(())
    }

    fn guidance_params(&self) -> Result<Option<&GuidanceParams>, LearnError> {
        guidance_params(self.spec.guidance, &self.guidance)
    }

    /// The configuration.
    pub fn spec(&self) -> AgentSpec {
        self.spec
    }

    /// Environment steps observed so far.
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    /// Gradient steps taken so far.
    pub fn updates(&self) -> u64 {
        match &self.net {
            Net::Dqn(d) => d.updates,
            Net::Sac(s) => s.updates,
        }
    }

    /// The replay buffer.
    pub fn replay(&self) -> &Replay {
        &self.replay
    }

    fn schedule(&self) -> &ScheduleParams {
        match self.spec.algorithm {
            Algorithm::Dqn => &self.p.dqn.schedule,
            Algorithm::Sac => &self.p.sac.schedule,
        }
    }

    /// Chooses the action for observation `obs` with the learner's own generator. `explore`:
    /// ε-greedy / stochastic sampling (off: greedy Q / the policy mean). `guide`: the advisor for
    /// arbitration; ignored unless the spec is advised, required when it is.
    pub fn act(
        &mut self,
        obs: &[f32],
        guide: Option<Guide<'_>>,
        explore: bool,
    ) -> Result<Decision, LearnError> {
        let mut d = decide(
            self.execution,
            self.spec.guidance,
            guidance_params(self.spec.guidance, &self.guidance)?,
            &self.net,
            &self.p,
            &self.common,
            self.env_steps,
            obs,
            guide,
            explore,
            &mut self.rng,
            &mut self.scratch,
        )?;
        if self.spec.guidance == Guidance::BehaviourCloning {
            d.teacher = guide
                .map(|g| advisor_encoded(g, &self.common))
                .transpose()?;
        }
        Ok(d)
    }

    /// The frozen policy's action (design E1): greedy Q / the policy mean, with the eq. (10)
    /// component drawn from `rng`, never from the learner's own generator — so evaluating a
    /// learner leaves its training exactly as it would have been without the evaluation.
    pub fn act_frozen(
        &self,
        obs: &[f32],
        guide: Option<Guide<'_>>,
        rng: &mut impl Rng,
    ) -> Result<Decision, LearnError> {
        let mut scratch = [Vec::new(), Vec::new()];
        decide(
            self.execution,
            self.spec.guidance,
            self.guidance_params()?,
            &self.net,
            &self.p,
            &self.common,
            self.env_steps,
            obs,
            guide,
            false,
            rng,
            &mut scratch,
        )
    }

    /// The decision that executes `action` chosen by someone else (the advisor of a jump-start
    /// hand-over): its network encoding, as stored in replay, and `component` (none of eq. 10's:
    /// `None`).
    pub fn adopt(&self, action: Action) -> Result<Decision, LearnError> {
        let encoded = match (self.spec.algorithm, action) {
            (Algorithm::Dqn, Action::Discrete(d)) => {
                [d.id(self.common.uav.discrete_speed_levels) as f32, 0.0]
            }
            (Algorithm::Sac, Action::Continuous(c)) => {
                arbitration::from_continuous(&c, &self.common.uav)
            }
            (algorithm, _) => {
                return Err(LearnError::Checkpoint(format!(
                    "a {algorithm:?} learner cannot adopt an action of the other space"
                )));
            }
        };
        Ok(Decision {
            action,
            encoded,
            component: None,
            teacher: None,
        })
    }

    /// Stores the executed transition and runs the updates that are due. Returns the last
    /// update's statistics, if any ran.
    #[allow(clippy::too_many_arguments)]
    pub fn observe(
        &mut self,
        obs: &[f32],
        decision: &Decision,
        reward: f64,
        next_obs: &[f32],
        terminated: bool,
        meta: ReplayMeta,
    ) -> Result<Option<UpdateStats>, LearnError> {
        self.observe_marked(obs, decision, reward, next_obs, terminated, meta, |_| {})
    }

    /// [`Agent::observe`], calling `mark` as each part of the step ends (a caller that times the
    /// parts reads its clock there; the learner keeps none).
    #[allow(clippy::too_many_arguments)]
    pub fn observe_marked(
        &mut self,
        obs: &[f32],
        decision: &Decision,
        reward: f64,
        next_obs: &[f32],
        terminated: bool,
        meta: ReplayMeta,
        mut mark: impl FnMut(StepPart),
    ) -> Result<Option<UpdateStats>, LearnError> {
        if !self.learning {
            return Ok(None);
        }
        if obs.len() != self.obs_dim || next_obs.len() != self.obs_dim {
            return Err(LearnError::ObservationLength {
                got: obs.len().max(next_obs.len()),
                expected: self.obs_dim,
            });
        }
        let with_teacher;
        let action: &[f32] = match (self.spec.algorithm, self.spec.guidance) {
            (Algorithm::Dqn, _) => &decision.encoded[..1],
            (Algorithm::Sac, Guidance::BehaviourCloning) => {
                let t = decision.teacher.ok_or_else(|| {
                    LearnError::Unsupported(
                        "a behaviour-cloning learner stores the advisor's action with every \
                         transition, and this one came without it (no advice at its step)"
                            .into(),
                    )
                })?;
                with_teacher = [decision.encoded[0], decision.encoded[1], t[0], t[1]];
                &with_teacher[..]
            }
            (Algorithm::Sac, _) => &decision.encoded[..],
        };
        self.replay.push(&Transition {
            obs,
            action,
            reward: reward as f32,
            next_obs,
            done: terminated,
            meta,
        });
        self.env_steps += 1;
        mark(StepPart::Push);
        let s = self.schedule().clone();
        // Updates start once the replay buffer holds `learning_starts` transitions (minibatches
        // are drawn with replacement, so at least one). From scratch and after a checkpoint with
        // its buffer that is the step count; a policy loaded without its buffer (weights only)
        // first collects them instead of updating on one transition (design L3).
        let due = self.replay.len() as u64 >= s.learning_starts.max(1)
            && self.env_steps.is_multiple_of(s.train_frequency);
        if !due {
            return Ok(None);
        }
        let cloning = match self.guidance_params()? {
            Some(g) if self.spec.guidance == Guidance::BehaviourCloning => {
                Some(g.behaviour_cloning.q_scale)
            }
            _ => None,
        };
        let mut last = None;
        for _ in 0..s.gradient_steps {
            let beta = self.replay.beta(self.env_steps);
            self.replay.sample(
                self.p.training.batch_size,
                beta,
                &mut self.rng,
                &mut self.batch,
            );
            mark(StepPart::Sample);
            let stats = match &mut self.net {
                Net::Dqn(d) => d.update(&self.batch, self.env_steps)?,
                Net::Sac(sac) => sac.update(&self.batch, self.env_steps, cloning, &mut self.rng)?,
            };
            mark(StepPart::Update);
            self.replay
                .update_priorities(&self.batch.indices, &stats.td);
            mark(StepPart::Priorities);
            last = Some(stats);
        }
        Ok(last)
    }

    fn acting(&self) -> &Mlp {
        match &self.net {
            Net::Dqn(d) => &d.online,
            Net::Sac(s) => &s.actor,
        }
    }

    /// The acting network and schedule position, for an acting copy ([`Agent::apply_snapshot`]).
    pub fn snapshot(&self) -> PolicySnapshot {
        PolicySnapshot {
            algorithm: self.spec.algorithm,
            env_steps: self.env_steps,
            weights: self
                .acting()
                .params()
                .iter()
                .map(|p| p.data.clone())
                .collect(),
        }
    }

    /// Makes this agent act as the one `s` was taken from (its replay, optimisers and generator
    /// are untouched).
    pub fn apply_snapshot(&mut self, s: &PolicySnapshot) -> Result<(), LearnError> {
        let net = match (&mut self.net, s.algorithm) {
            (Net::Dqn(d), Algorithm::Dqn) => &mut d.online,
            (Net::Sac(x), Algorithm::Sac) => &mut x.actor,
            _ => {
                return Err(LearnError::Checkpoint(format!(
                    "a {:?} snapshot for a {:?} agent",
                    s.algorithm, self.spec.algorithm
                )));
            }
        };
        let params = net.params_mut();
        if params.len() != s.weights.len() {
            return Err(LearnError::Checkpoint(format!(
                "snapshot has {} layers, the network {}",
                s.weights.len(),
                params.len()
            )));
        }
        for (p, w) in params.iter_mut().zip(&s.weights) {
            p.assign(w)?;
        }
        self.env_steps = s.env_steps;
        Ok(())
    }

    fn parts(&self) -> Vec<(&Mlp, Option<(&str, &Adam)>)> {
        match &self.net {
            Net::Dqn(d) => vec![(&d.online, Some(("q", &d.opt))), (&d.target, None)],
            Net::Sac(s) => vec![
                (&s.actor, Some(("actor", &s.opt_actor))),
                (&s.q1, Some(("q1", &s.opt_q1))),
                (&s.q2, Some(("q2", &s.opt_q2))),
                (&s.q1_target, None),
                (&s.q2_target, None),
                (&s.log_alpha, Some(("log_alpha", &s.opt_alpha))),
            ],
        }
    }

    /// Networks and optimiser moments as named tensors (for a safetensors file), and the counters.
    pub fn checkpoint(&self) -> Result<(HashMap<String, Tensor>, Counters), LearnError> {
        let mut map = HashMap::new();
        let mut adam_steps = Vec::new();
        for (net, opt) in self.parts() {
            for (k, p) in net.params().iter().enumerate() {
                map.insert(
                    p.name.clone(),
                    Tensor::from_slice(&p.data, p.shape, &Device::Cpu)?,
                );
                if let Some((_, adam)) = opt {
                    map.insert(
                        format!("{}.adam_m", p.name),
                        Tensor::from_slice(&adam.m[k], p.shape, &Device::Cpu)?,
                    );
                    map.insert(
                        format!("{}.adam_v", p.name),
                        Tensor::from_slice(&adam.v[k], p.shape, &Device::Cpu)?,
                    );
                }
            }
            if let Some((name, adam)) = opt {
                adam_steps.push((name.to_string(), adam.t));
            }
        }
        let rng = (
            self.rng.get_seed(),
            self.rng.get_stream(),
            self.rng.get_word_pos().to_string(),
        );
        Ok((
            map,
            Counters {
                env_steps: self.env_steps,
                updates: self.updates(),
                adam_steps,
                rng,
            },
        ))
    }

    /// The replay buffer as named tensors and its ring state ([`Replay::save`]): with
    /// [`Agent::checkpoint`], everything a resumed run needs to go on exactly as an uninterrupted
    /// one.
    pub fn replay_checkpoint(&self) -> Result<(HashMap<String, Tensor>, ReplayState), LearnError> {
        self.replay.save()
    }

    /// Refills the replay buffer from [`Agent::replay_checkpoint`].
    pub fn restore_replay(
        &mut self,
        map: &HashMap<String, Tensor>,
        state: &ReplayState,
    ) -> Result<(), LearnError> {
        self.replay.restore(map, state)
    }

    /// Restores what [`Agent::checkpoint`] saved (the replay buffer is left as it is: see
    /// [`Agent::restore_replay`]).
    pub fn restore(
        &mut self,
        map: &HashMap<String, Tensor>,
        counters: &Counters,
    ) -> Result<(), LearnError> {
        let get = |name: &str, len: usize| -> Result<Vec<f32>, LearnError> {
            let t = map
                .get(name)
                .ok_or_else(|| LearnError::Checkpoint(format!("tensor `{name}` is missing")))?;
            let v = t.flatten_all()?.to_vec1::<f32>()?;
            if v.len() == len {
                Ok(v)
            } else {
                Err(LearnError::Checkpoint(format!(
                    "`{name}` has {} values, expected {len}",
                    v.len()
                )))
            }
        };
        let steps: HashMap<&str, u64> = counters
            .adam_steps
            .iter()
            .map(|(n, t)| (n.as_str(), *t))
            .collect();
        let restore_net =
            |net: &mut Mlp, opt: Option<(&str, &mut Adam)>| -> Result<(), LearnError> {
                let mut opt = opt;
                for (k, p) in net.params_mut().iter_mut().enumerate() {
                    let v = get(&p.name, p.data.len())?;
                    p.assign(&v)?;
                    if let Some((_, adam)) = opt.as_mut() {
                        adam.m[k] = get(&format!("{}.adam_m", p.name), p.data.len())?;
                        adam.v[k] = get(&format!("{}.adam_v", p.name), p.data.len())?;
                    }
                }
                if let Some((name, adam)) = opt {
                    adam.t = *steps.get(name).ok_or_else(|| {
                        LearnError::Checkpoint(format!("no step count for optimiser `{name}`"))
                    })?;
                }
                Ok(())
            };
        match &mut self.net {
            Net::Dqn(d) => {
                restore_net(&mut d.online, Some(("q", &mut d.opt)))?;
                restore_net(&mut d.target, None)?;
                d.updates = counters.updates;
            }
            Net::Sac(s) => {
                restore_net(&mut s.actor, Some(("actor", &mut s.opt_actor)))?;
                restore_net(&mut s.q1, Some(("q1", &mut s.opt_q1)))?;
                restore_net(&mut s.q2, Some(("q2", &mut s.opt_q2)))?;
                restore_net(&mut s.q1_target, None)?;
                restore_net(&mut s.q2_target, None)?;
                restore_net(&mut s.log_alpha, Some(("log_alpha", &mut s.opt_alpha)))?;
                s.updates = counters.updates;
            }
        }
        self.env_steps = counters.env_steps;
        let (seed, stream, pos) = &counters.rng;
        let pos: u128 = pos
            .parse()
            .map_err(|_| LearnError::Checkpoint(format!("bad generator position `{pos}`")))?;
        let mut rng = ChaCha8Rng::from_seed(*seed);
        rng.set_stream(*stream);
        rng.set_word_pos(pos);
        self.rng = rng;
        Ok(())
    }
}

/// The action of eq. (10) (or the learner's own without arbitration) for `obs`; every random draw
/// comes from `rng`.
#[allow(clippy::too_many_arguments)]
fn decide(
    execution: Execution,
    guidance: Guidance,
    guidance_params: Option<&GuidanceParams>,
    net: &Net,
    p: &LearnerParams,
    common: &CommonParams,
    env_steps: u64,
    obs: &[f32],
    guide: Option<Guide<'_>>,
    explore: bool,
    rng: &mut impl Rng,
    scratch: &mut [Vec<f32>; 2],
) -> Result<Decision, LearnError> {
    // The residual learner's base: the advisor-only policy's action, whatever the execution.
    let base = match (guidance, guide) {
        (Guidance::Residual, Some(g)) => {
            let scale = guidance_params
                .map(|q| q.residual.scale as f32)
                .ok_or_else(|| {
                    LearnError::Unsupported("a residual learner without its residual.scale".into())
                })?;
            Some((advisor_encoded(g, common)?, scale))
        }
        (Guidance::Residual, None) => {
            return Err(LearnError::Unsupported(
                "a residual learner acts on top of the advisor, and this step came without advice"
                    .into(),
            ));
        }
        _ => None,
    };
    let guide = if execution == Execution::Learner {
        None
    } else {
        guide
    };
    let component = guide
        .filter(|_| execution.draws_components())
        .map(|g| arbitration::draw_component(&g.advice.weights, rng));
    let levels = common.uav.discrete_speed_levels;
    let shield = p.arbitration.explore_outside_avoided;
    // The actions π_exp stays out of: A_avoid, or under the soft cap only the colliding ones.
    let outside = |g: Guide<'_>| {
        if execution == Execution::CapsInShield {
            arbitration::colliding(g.advice, g.reader, g.measurement, levels)
        } else {
            g.advice.avoided
        }
    };
    match net {
        Net::Dqn(dqn) => {
            let q = dqn.q_values(obs, scratch)?;
            let eps = if explore { dqn.epsilon(env_steps) } else { 0.0 };
            // The ε-greedy choice; when π_exp is kept out of A_avoid (design L2) and drawn, it
            // explores among the actions outside A_avoid (all of them if none is left).
            let avoided = match (guide, component) {
                (Some(g), Some(Component::Explore)) if shield && outside(g).len() < q.len() => {
                    outside(g)
                }
                (Some(g), None) if execution == Execution::CollisionShield => {
                    arbitration::colliding(g.advice, g.reader, g.measurement, levels)
                }
                _ => ActionMask::default(),
            };
            let own = if rng.random::<f64>() < eps {
                // Uniform over the allowed ids, without collecting them (this runs every step).
                let allowed = || (0..q.len()).filter(|&i| !avoided.contains(i));
                let k = rng.random_range(0..allowed().count());
                allowed().nth(k).unwrap_or(0)
            } else {
                arbitration::greedy_outside(&q, avoided)
            };
            let (id, component) = match (guide, component) {
                (Some(g), Some(c)) => (arbitration::discrete(&q, g.advice, c, own), component),
                // The shield's choice: the learner's own when it was allowed, else π_safe's.
                (Some(_), None) => (
                    own,
                    Some(if avoided.contains(arbitration::greedy(&q)) {
                        Component::Safe
                    } else {
                        Component::Explore
                    }),
                ),
                _ => (own, component),
            };
            let d = DiscreteAction::from_id(id, levels)
                .ok_or(LearnError::ActionId { id, count: q.len() })?;
            Ok(Decision {
                action: Action::Discrete(d),
                encoded: [id as f32, 0.0],
                component,
                teacher: None,
            })
        }
        Net::Sac(sac) => {
            // The actor's output: the action, or for the residual learner the residual.
            let a = sac.act(obs, !explore, rng, scratch)?;
            let executes = |a: [f32; ACTION_DIM]| match base {
                Some((b, beta)) => [(b[0] + beta * a[0]), (b[1] + beta * a[1])],
                None => a,
            };
            // The actor's output an executed action stands for (the inverse, clamped to [−1, 1]).
            let output_of = |c: &sarcoach_core::ContinuousAction| {
                let e = arbitration::from_continuous(c, &common.uav);
                match base {
                    Some((b, beta)) => [
                        ((e[0] - b[0]) / beta).clamp(-1.0, 1.0),
                        ((e[1] - b[1]) / beta).clamp(-1.0, 1.0),
                    ],
                    None => e,
                }
            };
            let raw = arbitration::to_continuous(executes(a), &common.uav);
            match (guide, component) {
                (Some(g), None) => {
                    let (chosen, replaced) = arbitration::collision_shield(
                        raw,
                        g.advice,
                        g.reader,
                        g.measurement,
                        &common.uav,
                        &p.arbitration,
                    );
                    let (encoded, c) = if replaced {
                        (output_of(&chosen), Component::Safe)
                    } else {
                        (a, Component::Explore)
                    };
                    Ok(Decision {
                        action: Action::Continuous(chosen),
                        encoded,
                        component: Some(c),
                        teacher: None,
                    })
                }
                (Some(g), Some(c)) => {
                    let chosen = arbitration::continuous_as(
                        raw,
                        g.advice,
                        g.reader,
                        g.measurement,
                        c,
                        &common.uav,
                        &p.arbitration,
                        execution,
                    );
                    let encoded = if c == Component::Explore && chosen == raw {
                        a
                    } else {
                        output_of(&chosen)
                    };
                    Ok(Decision {
                        action: Action::Continuous(chosen),
                        encoded,
                        component,
                        teacher: None,
                    })
                }
                _ => Ok(Decision {
                    action: Action::Continuous(raw),
                    encoded: a,
                    component,
                    teacher: None,
                }),
            }
        }
    }
}

/// The parameters of `guidance` (`None` for none), or the error that they were not given.
fn guidance_params(
    guidance: Guidance,
    given: &Option<GuidanceParams>,
) -> Result<Option<&GuidanceParams>, LearnError> {
    match (guidance, given) {
        (Guidance::None, _) => Ok(None),
        (_, Some(g)) => Ok(Some(g)),
        (g, None) => Err(LearnError::Unsupported(format!(
            "a learner with {g:?} guidance needs the coaching parameters (params/coaching.yaml), \
             and none were given"
        ))),
    }
}

/// The advisor-only policy's continuous action under `g` (§A7) in the network encoding.
fn advisor_encoded(g: Guide<'_>, common: &CommonParams) -> Result<[f32; ACTION_DIM], LearnError> {
    match g.reader.act(
        g.advice,
        g.measurement,
        sarcoach_core::ActionSpace::Continuous,
    ) {
        Action::Continuous(c) => Ok(arbitration::from_continuous(&c, &common.uav)),
        Action::Discrete(_) => Err(LearnError::Unsupported(
            "the advisor gave a discrete action where a continuous one was asked for".into(),
        )),
    }
}
