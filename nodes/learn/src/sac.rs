//! Soft actor-critic (§III-F): tanh-squashed Gaussian actor, two critics with target copies
//! (clipped double-Q), automatic entropy tuning. Actions live in [−1, 1]² inside the networks and
//! are scaled to v ∈ [0, v_max], Δψ ∈ [−|Δψ|max, |Δψ|max] by [`crate::to_continuous`].

use candle_core::{Device, Tensor, Var};
use rand::Rng;
use rand_distr::StandardNormal;

use crate::dqn::{layer_dims, UpdateStats};
use crate::error::LearnError;
use crate::nn::{first_non_finite, leaf_grad, Adam, Mlp, Param};
use crate::params::LearnerParams;
use crate::replay::Batch;

/// Action dimension: (speed, yaw change).
pub const ACTION_DIM: usize = 2;
const LOG_SQRT_2PI: f32 = 0.918_938_5;
const SQUASH_EPS: f32 = 1e-6;

/// Actor, critics, targets, optimisers and the temperature.
#[derive(Debug)]
pub struct Sac {
    /// Actor: obs → (mean, log σ) per action dimension.
    pub actor: Mlp,
    /// Critic 1: (obs, action) → Q.
    pub q1: Mlp,
    /// Critic 2.
    pub q2: Mlp,
    /// Target of critic 1.
    pub q1_target: Mlp,
    /// Target of critic 2.
    pub q2_target: Mlp,
    /// Adam of the actor.
    pub opt_actor: Adam,
    /// Adam of critic 1.
    pub opt_q1: Adam,
    /// Adam of critic 2.
    pub opt_q2: Adam,
    /// log α as a 1×1 parameter.
    pub log_alpha: Mlp,
    /// Adam of log α.
    pub opt_alpha: Adam,
    p: LearnerParams,
    obs_dim: usize,
    /// Gradient steps taken.
    pub updates: u64,
}

/// Squashed sample and its log-probability.
struct Sampled {
    action: Tensor,
    log_prob: Tensor,
}

impl Sac {
    /// Fresh networks drawn from `rng`.
    pub fn new(obs_dim: usize, p: &LearnerParams, rng: &mut impl Rng) -> Result<Self, LearnError> {
        let actor = Mlp::new("actor", &layer_dims(p, obs_dim, 2 * ACTION_DIM), rng)?;
        let q1 = Mlp::new("q1", &layer_dims(p, obs_dim + ACTION_DIM, 1), rng)?;
        let q2 = Mlp::new("q2", &layer_dims(p, obs_dim + ACTION_DIM, 1), rng)?;
        let q1_target = q1.duplicate("q1_target")?;
        let q2_target = q2.duplicate("q2_target")?;
        // log α is kept as a bias-only "network" so it shares the parameter machinery.
        let log_alpha = Mlp::scalar("log_alpha", p.sac.initial_alpha.ln() as f32)?;
        let s = &p.sac;
        Ok(Sac {
            opt_actor: Adam::new(s.actor_learning_rate, &p.adam, actor.params()),
            opt_q1: Adam::new(s.critic_learning_rate, &p.adam, q1.params()),
            opt_q2: Adam::new(s.critic_learning_rate, &p.adam, q2.params()),
            opt_alpha: Adam::new(s.alpha_learning_rate, &p.adam, log_alpha.params()),
            actor,
            q1,
            q2,
            q1_target,
            q2_target,
            log_alpha,
            p: p.clone(),
            obs_dim,
            updates: 0,
        })
    }

    /// The temperature α.
    pub fn alpha(&self) -> f64 {
        f64::from(self.log_alpha.params()[0].data[0]).exp()
    }

    /// A squashed action in [−1, 1]² for one observation: a sample from the policy, or its mean
    /// when `deterministic`.
    pub fn act(&self, obs: &[f32], deterministic: bool, rng: &mut impl Rng, scratch: &mut [Vec<f32>; 2]) -> Result<[f32; ACTION_DIM], LearnError> {
        if obs.len() != self.obs_dim {
            return Err(LearnError::ObservationLength { got: obs.len(), expected: self.obs_dim });
        }
        let out = self.actor.forward_host(obs, scratch);
        let mut a = [0f32; ACTION_DIM];
        for (k, slot) in a.iter_mut().enumerate() {
            let mean = out[k];
            let log_std = out[ACTION_DIM + k].clamp(self.p.sac.log_std_min as f32, self.p.sac.log_std_max as f32);
            let noise: f32 = if deterministic { 0.0 } else { rng.sample(StandardNormal) };
            *slot = (mean + log_std.exp() * noise).tanh();
        }
        Ok(a)
    }

    fn sample(&self, s: &Tensor, noise: &Tensor) -> Result<Sampled, LearnError> {
        let out = self.actor.forward(s)?;
        let mean = out.narrow(1, 0, ACTION_DIM)?;
        let log_std = out.narrow(1, ACTION_DIM, ACTION_DIM)?.clamp(self.p.sac.log_std_min as f32, self.p.sac.log_std_max as f32)?;
        let u = (mean + (log_std.exp()? * noise)?)?;
        let action = u.tanh()?;
        // log N(u; μ, σ) with (u − μ)/σ = noise, minus the tanh Jacobian.
        let gauss = ((noise.sqr()? * -0.5)? - log_std)?.affine(1.0, -f64::from(LOG_SQRT_2PI))?;
        let jac = (action.sqr()?.affine(-1.0, 1.0 + f64::from(SQUASH_EPS))?).log()?;
        let log_prob = (gauss - jac)?.sum(1)?;
        Ok(Sampled { action, log_prob })
    }

    fn noise(&self, n: usize, rng: &mut impl Rng) -> Result<Tensor, LearnError> {
        let v: Vec<f32> = (0..n * ACTION_DIM).map(|_| rng.sample(StandardNormal)).collect();
        Ok(Tensor::from_vec(v, (n, ACTION_DIM), &Device::Cpu)?)
    }

    fn q(net: &Mlp, s: &Tensor, a: &Tensor) -> Result<Tensor, LearnError> {
        Ok(net.forward(&Tensor::cat(&[s, a], 1)?)?.flatten_all()?)
    }

    fn check(&self, term: &str, value: f64, env_step: u64) -> Result<(), LearnError> {
        if value.is_finite() { Ok(()) } else { Err(LearnError::NonFinite { term: term.into(), update: self.updates, env_step }) }
    }

    fn check_params(&self, params: &[Param], env_step: u64) -> Result<(), LearnError> {
        match first_non_finite(params) {
            Some(name) => Err(LearnError::NonFinite { term: format!("parameter {name}"), update: self.updates, env_step }),
            None => Ok(()),
        }
    }

    /// One SAC gradient step (critics, then actor, then α; targets soft-updated) on `b`.
    pub fn update(&mut self, b: &Batch, env_step: u64, rng: &mut impl Rng) -> Result<UpdateStats, LearnError> {
        let n = b.indices.len();
        let dev = Device::Cpu;
        self.updates += 1;
        let s = Tensor::from_slice(&b.obs, (n, self.obs_dim), &dev)?;
        let s2 = Tensor::from_slice(&b.next_obs, (n, self.obs_dim), &dev)?;
        let a = Tensor::from_slice(&b.actions, (n, ACTION_DIM), &dev)?;
        let w = Tensor::from_slice(&b.weights, n, &dev)?;
        let alpha = self.alpha() as f32;
        let gamma = self.p.training.gamma as f32;
        let clip = self.p.training.grad_clip_norm;
        let tau = self.p.training.tau as f32;

        // Critic targets: y = r + γ(1−d)(min_k Q'_k(s', a') − α log π(a'|s')).
        let next = self.sample(&s2, &self.noise(n, rng)?)?;
        let a2 = next.action.detach();
        let t1 = Self::q(&self.q1_target, &s2, &a2)?.to_vec1::<f32>()?;
        let t2 = Self::q(&self.q2_target, &s2, &a2)?.to_vec1::<f32>()?;
        let lp2 = next.log_prob.to_vec1::<f32>()?;
        let y: Vec<f32> = (0..n).map(|i| b.rewards[i] + gamma * (1.0 - b.dones[i]) * (t1[i].min(t2[i]) - alpha * lp2[i])).collect();
        let y = Tensor::from_vec(y, n, &dev)?;
        // The critics' outputs are leaves: candle differentiates the loss, the critics' own
        // backward is the hand-written one (nn::Mlp::backward, equal to candle's).
        let sa = Tensor::cat(&[&s, &a], 1)?;
        let (out1, cache1) = self.q1.forward_cached(&sa)?;
        let (out2, cache2) = self.q2.forward_cached(&sa)?;
        let (out1, out2) = (Var::from_tensor(&out1)?, Var::from_tensor(&out2)?);
        let d1 = (out1.as_tensor().flatten_all()? - &y)?;
        let d2 = (out2.as_tensor().flatten_all()? - &y)?;
        let critic_loss = (((d1.sqr()? + d2.sqr()?)? * &w)?.mean_all()? * 0.5)?;
        let critic_value = f64::from(critic_loss.to_scalar::<f32>()?);
        self.check("SAC critic loss", critic_value, env_step)?;
        let grads = critic_loss.backward()?;
        let g1 = self.q1.backward(&cache1, &leaf_grad(&grads, &out1, "critic 1")?)?;
        let g2 = self.q2.backward(&cache2, &leaf_grad(&grads, &out2, "critic 2")?)?;
        self.opt_q1.step_host(self.q1.params_mut(), &g1, clip)?;
        self.opt_q2.step_host(self.q2.params_mut(), &g2, clip)?;
        self.check_params(self.q1.params(), env_step)?;
        self.check_params(self.q2.params(), env_step)?;
        let td: Vec<f32> = d1.to_vec1::<f32>()?.iter().zip(d2.to_vec1::<f32>()?).map(|(x, y)| 0.5 * (x.abs() + y.abs())).collect();

        // Actor: minimise E[α log π(a|s) − min_k Q_k(s, a)], a reparameterised (critics just updated).
        let cur = self.sample(&s, &self.noise(n, rng)?)?;
        let qpi = Self::q(&self.q1, &s, &cur.action)?.minimum(&Self::q(&self.q2, &s, &cur.action)?)?;
        let actor_loss = ((&cur.log_prob * f64::from(alpha))? - qpi)?.mean_all()?;
        self.check("SAC actor loss", f64::from(actor_loss.to_scalar::<f32>()?), env_step)?;
        let grads = actor_loss.backward()?;
        self.opt_actor.step(self.actor.params_mut(), &grads, clip)?;
        self.check_params(self.actor.params(), env_step)?;

        // Temperature: loss −log α · mean(log π + H̄) has gradient −mean(log π + H̄).
        let lp = cur.log_prob.to_vec1::<f32>()?;
        let mean_lp = lp.iter().map(|&x| f64::from(x)).sum::<f64>() / n as f64;
        let g = -(mean_lp + self.p.sac.target_entropy);
        self.check("SAC temperature gradient", g, env_step)?;
        self.opt_alpha.step_host(self.log_alpha.params_mut(), &[vec![g as f32]], clip)?;
        self.check_params(self.log_alpha.params(), env_step)?;

        self.q1_target.soft_update(&self.q1, tau)?;
        self.q2_target.soft_update(&self.q2, tau)?;
        Ok(UpdateStats { loss: critic_value, td })
    }
}
