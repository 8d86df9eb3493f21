//! Parameters of the `learner` block (`params/learner.yaml`): observation scaling, network size,
//! DQN, SAC, Adam and the mode-aware replay (§III-E, §III-F). Values, units and sources are
//! documented in the YAML file; here they are typed and checked.

use sarcoach_core::params::{ParamError, ensure, ensure_positive};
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

fn unit_open(x: f64) -> bool {
    x.is_finite() && x > 0.0 && x < 1.0
}

impl ScheduleParams {
    fn validate(&self, name: &'static str) -> Result<(), ParamError> {
        ensure(self.train_frequency >= 1, name, || format!("train_frequency = {}", self.train_frequency))?;
        ensure(self.gradient_steps >= 1, name, || format!("gradient_steps = {}", self.gradient_steps))
    }
}

impl LearnerParams {
    /// Checks the constraints on these values.
    pub fn validate(&self) -> Result<(), ParamError> {
        ensure_positive(self.observation.displacement_scale_m, "observation.displacement_scale_m > 0")?;
        let n = &self.network;
        ensure(n.hidden_units >= 1 && n.hidden_layers >= 1, "network.hidden_units >= 1 and network.hidden_layers >= 1", || format!("{} units × {} layers", n.hidden_units, n.hidden_layers))?;
        let a = &self.adam;
        ensure(unit_open(a.beta1) && unit_open(a.beta2), "0 < adam.beta1, adam.beta2 < 1", || format!("{} {}", a.beta1, a.beta2))?;
        ensure_positive(a.epsilon, "adam.epsilon > 0")?;
        let t = &self.training;
        ensure(t.gamma.is_finite() && (0.0..1.0).contains(&t.gamma), "0 <= training.gamma < 1", || format!("got {:?}", t.gamma))?;
        ensure(t.batch_size >= 1, "training.batch_size >= 1", || format!("got {:?}", t.batch_size))?;
        ensure(t.replay_capacity >= t.batch_size, "training.replay_capacity >= training.batch_size", || format!("{} < {}", t.replay_capacity, t.batch_size))?;
        ensure_positive(t.grad_clip_norm, "training.grad_clip_norm > 0")?;
        ensure(t.tau.is_finite() && t.tau > 0.0 && t.tau <= 1.0, "0 < training.tau <= 1", || format!("got {:?}", t.tau))?;
        let d = &self.dqn;
        ensure_positive(d.learning_rate, "dqn.learning_rate > 0")?;
        ensure((0.0..=1.0).contains(&d.epsilon_end) && (0.0..=1.0).contains(&d.epsilon_start) && d.epsilon_end <= d.epsilon_start, "0 <= dqn.epsilon_end <= dqn.epsilon_start <= 1", || {
            format!("{} → {}", d.epsilon_start, d.epsilon_end)
        })?;
        d.schedule.validate("dqn.schedule: train_frequency >= 1 and gradient_steps >= 1")?;
        let s = &self.sac;
        ensure_positive(s.actor_learning_rate, "sac.actor_learning_rate > 0")?;
        ensure_positive(s.critic_learning_rate, "sac.critic_learning_rate > 0")?;
        ensure_positive(s.alpha_learning_rate, "sac.alpha_learning_rate > 0")?;
        ensure_positive(s.initial_alpha, "sac.initial_alpha > 0")?;
        ensure(s.target_entropy.is_finite(), "sac.target_entropy finite", || format!("got {:?}", s.target_entropy))?;
        ensure(s.log_std_min.is_finite() && s.log_std_min < s.log_std_max && s.log_std_max.is_finite(), "sac.log_std_min < sac.log_std_max", || format!("{} >= {}", s.log_std_min, s.log_std_max))?;
        s.schedule.validate("sac.schedule: train_frequency >= 1 and gradient_steps >= 1")?;
        let r = &self.replay;
        ensure(r.alpha.is_finite() && r.alpha >= 0.0, "replay.alpha >= 0", || format!("got {:?}", r.alpha))?;
        ensure_positive(r.epsilon, "replay.epsilon > 0")?;
        ensure(r.beta_start.is_finite() && r.beta_start >= 0.0 && r.beta_start <= r.beta_end && r.beta_end <= 1.0, "0 <= replay.beta_start <= replay.beta_end <= 1", || {
            format!("{} → {}", r.beta_start, r.beta_end)
        })?;
        let m = &r.mode_weights;
        for (w, name) in [(m.emergency, "replay.mode_weights.emergency > 0"), (m.avoidance, "replay.mode_weights.avoidance > 0"), (m.nominal, "replay.mode_weights.nominal > 0")] {
            ensure_positive(w, name)?;
        }
        ensure(r.risk_weight_max.is_finite() && r.risk_weight_max >= 1.0, "replay.risk_weight_max >= 1", || format!("got {:?}", r.risk_weight_max))?;
        ensure_positive(self.arbitration.safe_turn_step_deg, "arbitration.safe_turn_step_deg > 0")
    }
}
