//! Parameters of the `learner` block (`params/learner.yaml`): observation scaling, network size,
//! DQN, SAC, Adam and the mode-aware replay (§III-E, §III-F). Values, units and sources are
//! documented in the YAML file; here they are typed and checked.

use sarcoach_core::params::{Bound, ParamError, Range, check_bounds, ensure, int, real};
use serde::{Deserialize, Serialize};

/// How measurements become the network input (see [`crate::obs`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationParams {
    /// The body-frame goal displacement is divided by this, m.
    pub displacement_scale_m: f64,
}

/// The MLPs of every learner (§III-F: two layers of 256, ReLU).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkParams {
    /// Units per hidden layer.
    pub hidden_units: usize,
    /// Number of hidden layers.
    pub hidden_layers: usize,
}

/// Adam (no weight decay).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdamParams {
    /// β1.
    pub beta1: f64,
    /// β2.
    pub beta2: f64,
    /// ε.
    pub epsilon: f64,
}

/// What DQN and SAC share (§III-F).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingParams {
    /// Discount γ.
    pub gamma: f64,
    /// Minibatch size.
    pub batch_size: usize,
    /// Replay capacity, transitions.
    pub replay_capacity: usize,
    /// Global gradient-norm bound, per network.
    pub grad_clip_norm: f64,
    /// Soft target update rate τ, applied after every gradient step.
    pub tau: f64,
}

/// When updates happen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScheduleParams {
    /// Environment steps before the first update (minibatches are drawn with replacement).
    pub learning_starts: u64,
    /// Update every this many environment steps.
    pub train_frequency: u64,
    /// Gradient steps per update.
    pub gradient_steps: u32,
}

/// Double DQN (§III-F).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DqnParams {
    /// Adam learning rate.
    pub learning_rate: f64,
    /// ε at step 0.
    pub epsilon_start: f64,
    /// ε after the decay.
    pub epsilon_end: f64,
    /// Linear decay length, environment steps.
    pub epsilon_decay_steps: u64,
    /// Update schedule.
    pub schedule: ScheduleParams,
}

/// SAC (§III-F).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SacParams {
    /// Actor learning rate.
    pub actor_learning_rate: f64,
    /// Critic learning rate.
    pub critic_learning_rate: f64,
    /// Entropy-temperature learning rate.
    pub alpha_learning_rate: f64,
    /// Target entropy of the automatic tuning.
    pub target_entropy: f64,
    /// α at step 0.
    pub initial_alpha: f64,
    /// Lower clamp of the actor's log σ.
    pub log_std_min: f64,
    /// Upper clamp of the actor's log σ.
    pub log_std_max: f64,
    /// Update schedule.
    pub schedule: ScheduleParams,
}

/// Regime multipliers w_mode of eq. (14).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeWeights {
    /// w_mode(emg).
    pub emergency: f64,
    /// w_mode(obs).
    pub avoidance: f64,
    /// w_mode(nom).
    pub nominal: f64,
}

/// Mode-aware prioritized replay (eq. 14).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayParams {
    /// α_per.
    pub alpha: f64,
    /// ε_per.
    pub epsilon: f64,
    /// β_per at step 0.
    pub beta_start: f64,
    /// β_per after the annealing.
    pub beta_end: f64,
    /// Linear annealing length, environment steps.
    pub beta_anneal_steps: u64,
    /// w_mode.
    pub mode_weights: ModeWeights,
    /// Upper end of w_risk ∈ [1, w_risk_max].
    pub risk_weight_max: f64,
    /// Whether a transition whose action was in A_avoid(s_t) (the §III-E flag) gets the full
    /// w_risk_max, whatever its d_min (design L4).
    pub avoided_action_full_risk: bool,
}

/// Eq. (10) arbitration details.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArbitrationParams {
    /// Yaw-change step of π_safe's search for a heading that is not avoided, degrees.
    pub safe_turn_step_deg: f64,
    /// Whether π_exp is kept out of A_avoid (design L2): the discrete ε-greedy choice is made
    /// outside A_avoid, an avoided continuous sample goes through π_safe.
    pub explore_outside_avoided: bool,
    /// Whether π_rec's projected action hands over to π_safe when it is still avoided (design L2).
    pub recommend_falls_back_to_safe: bool,
}

/// Everything in the `learner` block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnerParams {
    /// Observation scaling.
    pub observation: ObservationParams,
    /// Network size.
    pub network: NetworkParams,
    /// Adam.
    pub adam: AdamParams,
    /// Shared training constants.
    pub training: TrainingParams,
    /// DQN.
    pub dqn: DqnParams,
    /// SAC.
    pub sac: SacParams,
    /// MA-ER.
    pub replay: ReplayParams,
    /// Arbitration.
    pub arbitration: ArbitrationParams,
}

impl ScheduleParams {
    fn bounds(
        &self,
        [learning_starts, train_frequency, gradient_steps]: [&'static str; 3],
    ) -> [Bound; 3] {
        [
            int(
                learning_starts,
                self.learning_starts,
                Range::closed(0.0, 1e9),
                "steps",
            ),
            int(
                train_frequency,
                self.train_frequency,
                Range::closed(1.0, 1e6),
                "steps",
            ),
            int(
                gradient_steps,
                self.gradient_steps,
                Range::closed(1.0, 10_000.0),
                "",
            ),
        ]
    }
}

impl LearnerParams {
    /// The interval of every numeric key of the block.
    pub fn bounds(&self) -> Vec<Bound> {
        let (n, a, t, d, s, r) = (
            &self.network,
            &self.adam,
            &self.training,
            &self.dqn,
            &self.sac,
            &self.replay,
        );
        const RATE: Range = Range::left_open(0.0, 1.0);
        const UNIT: Range = Range::closed(0.0, 1.0);
        const STEPS: Range = Range::closed(0.0, 1e9);
        const MODE_WEIGHT: Range = Range::left_open(0.0, 10.0);
        let mut out = vec![
            real(
                "observation.displacement_scale_m",
                self.observation.displacement_scale_m,
                Range::left_open(0.0, 10_000.0),
                "m",
            ),
            int(
                "network.hidden_units",
                n.hidden_units,
                Range::closed(1.0, 65_536.0),
                "units",
            ),
            int(
                "network.hidden_layers",
                n.hidden_layers,
                Range::closed(1.0, 64.0),
                "layers",
            ),
            real("adam.beta1", a.beta1, Range::open(0.0, 1.0), ""),
            real("adam.beta2", a.beta2, Range::open(0.0, 1.0), ""),
            real("adam.epsilon", a.epsilon, RATE, ""),
            real("training.gamma", t.gamma, Range::right_open(0.0, 1.0), ""),
            int(
                "training.batch_size",
                t.batch_size,
                Range::closed(1.0, 1_000_000.0),
                "transitions",
            ),
            int(
                "training.replay_capacity",
                t.replay_capacity,
                Range::closed(1.0, 1e8),
                "transitions",
            ),
            real(
                "training.grad_clip_norm",
                t.grad_clip_norm,
                Range::left_open(0.0, 1e6),
                "",
            ),
            real("training.tau", t.tau, RATE, ""),
            real("dqn.learning_rate", d.learning_rate, RATE, ""),
            real("dqn.epsilon_start", d.epsilon_start, UNIT, ""),
            real("dqn.epsilon_end", d.epsilon_end, UNIT, ""),
            int(
                "dqn.epsilon_decay_steps",
                d.epsilon_decay_steps,
                STEPS,
                "steps",
            ),
            real("sac.actor_learning_rate", s.actor_learning_rate, RATE, ""),
            real("sac.critic_learning_rate", s.critic_learning_rate, RATE, ""),
            real("sac.alpha_learning_rate", s.alpha_learning_rate, RATE, ""),
            real(
                "sac.target_entropy",
                s.target_entropy,
                Range::closed(-1000.0, 1000.0),
                "nats",
            ),
            real(
                "sac.initial_alpha",
                s.initial_alpha,
                Range::left_open(0.0, 1000.0),
                "",
            ),
            // log σ: e^-100 to e^10 spans every σ an f32 network can use.
            real(
                "sac.log_std_min",
                s.log_std_min,
                Range::closed(-100.0, 10.0),
                "",
            ),
            real(
                "sac.log_std_max",
                s.log_std_max,
                Range::closed(-100.0, 10.0),
                "",
            ),
            real("replay.alpha", r.alpha, UNIT, ""),
            real("replay.epsilon", r.epsilon, RATE, ""),
            real("replay.beta_start", r.beta_start, UNIT, ""),
            real("replay.beta_end", r.beta_end, UNIT, ""),
            int(
                "replay.beta_anneal_steps",
                r.beta_anneal_steps,
                STEPS,
                "steps",
            ),
            real(
                "replay.mode_weights.emergency",
                r.mode_weights.emergency,
                MODE_WEIGHT,
                "",
            ),
            real(
                "replay.mode_weights.avoidance",
                r.mode_weights.avoidance,
                MODE_WEIGHT,
                "",
            ),
            real(
                "replay.mode_weights.nominal",
                r.mode_weights.nominal,
                MODE_WEIGHT,
                "",
            ),
            real(
                "replay.risk_weight_max",
                r.risk_weight_max,
                Range::closed(1.0, 10.0),
                "",
            ),
            real(
                "arbitration.safe_turn_step_deg",
                self.arbitration.safe_turn_step_deg,
                Range::left_open(0.0, 180.0),
                "deg",
            ),
        ];
        out.extend(d.schedule.bounds([
            "dqn.schedule.learning_starts",
            "dqn.schedule.train_frequency",
            "dqn.schedule.gradient_steps",
        ]));
        out.extend(s.schedule.bounds([
            "sac.schedule.learning_starts",
            "sac.schedule.train_frequency",
            "sac.schedule.gradient_steps",
        ]));
        out
    }

    /// Checks every key's interval, then the constraints between keys.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_bounds(&self.bounds())?;
        let (t, d, s, r) = (&self.training, &self.dqn, &self.sac, &self.replay);
        ensure(
            t.replay_capacity >= t.batch_size,
            "training.replay_capacity >= training.batch_size",
            || format!("{} < {}", t.replay_capacity, t.batch_size),
        )?;
        ensure(
            d.epsilon_end <= d.epsilon_start,
            "dqn.epsilon_end <= dqn.epsilon_start",
            || format!("{} → {}", d.epsilon_start, d.epsilon_end),
        )?;
        ensure(
            s.log_std_min < s.log_std_max,
            "sac.log_std_min < sac.log_std_max",
            || format!("{} >= {}", s.log_std_min, s.log_std_max),
        )?;
        ensure(
            r.beta_start <= r.beta_end,
            "replay.beta_start <= replay.beta_end",
            || format!("{} → {}", r.beta_start, r.beta_end),
        )
    }
}

/// The parameters of the SAC methods beyond the paper that use the advisor besides the execution
/// (`params/coaching.yaml`, block `coaching`, groups `behaviour_cloning` and `residual`; no
/// method of the paper reads them, docs/design.md §L11, §L12).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuidanceParams {
    /// Advisor-regularised SAC.
    pub behaviour_cloning: BehaviourCloningParams,
    /// Residual SAC.
    pub residual: ResidualParams,
}

/// Behaviour cloning toward the advisor with a Q-filter (docs/design.md §L11).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BehaviourCloningParams {
    /// The cloning weight is the batch's mean |Q| of the actor's actions divided by this.
    pub q_scale: f64,
}

/// The residual learner on top of the advisor (docs/design.md §L12).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResidualParams {
    /// The actor's output times this is added to the advisor's action in the network encoding.
    pub scale: f64,
}

impl GuidanceParams {
    /// Every key with its interval.
    pub fn bounds(&self) -> Vec<Bound> {
        vec![
            real(
                "behaviour_cloning.q_scale",
                self.behaviour_cloning.q_scale,
                Range::left_open(0.0, 1e6),
                "",
            ),
            real(
                "residual.scale",
                self.residual.scale,
                Range::left_open(0.0, 2.0),
                "",
            ),
        ]
    }

    /// Checks every key's interval.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_bounds(&self.bounds())
    }
}
