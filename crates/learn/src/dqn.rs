//! Double DQN (§III-F): Huber loss, Adam, global-norm clipping, soft target updates, ε-greedy
//! with linear decay.

use candle_core::{DType, Device, Tensor};
use rand::Rng;

use crate::error::LearnError;
use crate::nn::{Adam, Mlp, first_non_finite, leaf_grad};
use crate::params::LearnerParams;
use crate::replay::Batch;

/// What one gradient step measured.
#[derive(Debug, Clone, Default)]
pub struct UpdateStats {
    /// Loss of the (main) network before the step.
    pub loss: f64,
    /// TD errors δ_i of the batch, for the priorities.
    pub td: Vec<f32>,
}

/// Online and target Q-networks with their optimiser.
#[derive(Debug)]
pub struct Dqn {
    /// Online network `Q(s, ·)`.
    pub online: Mlp,
    /// Target network.
    pub target: Mlp,
    /// Adam state of the online network.
    pub opt: Adam,
    p: LearnerParams,
    obs_dim: usize,
    /// Gradient steps taken.
    pub updates: u64,
}

/// `[in, h, …, h, out]` from the network parameters.
pub(crate) fn layer_dims(p: &LearnerParams, input: usize, output: usize) -> Vec<usize> {
    let mut d = vec![input];
    d.extend(std::iter::repeat_n(
        p.network.hidden_units,
        p.network.hidden_layers,
    ));
    d.push(output);
    d
}

/// Huber loss (δ = 1) per element: `0.5·min(|x|,1)² + (|x| − min(|x|,1))`.
pub(crate) fn huber(x: &Tensor) -> Result<Tensor, LearnError> {
    let a = x.abs()?;
    let q = a.clamp(0f32, 1f32)?;
    Ok(((q.sqr()? * 0.5)? + (a - q)?)?)
}

impl Dqn {
    /// Fresh networks drawn from `rng`.
    pub fn new(
        obs_dim: usize,
        n_actions: usize,
        p: &LearnerParams,
        rng: &mut impl Rng,
    ) -> Result<Self, LearnError> {
        let online = Mlp::new("q", &layer_dims(p, obs_dim, n_actions), rng)?;
        let target = online.duplicate("q_target")?;
        let opt = Adam::new(p.dqn.learning_rate, &p.adam, online.params());
        Ok(Dqn {
            online,
            target,
            opt,
            p: p.clone(),
            obs_dim,
            updates: 0,
        })
    }

    /// `Q(s, ·)` of one observation.
    pub fn q_values(
        &self,
        obs: &[f32],
        scratch: &mut [Vec<f32>; 2],
    ) -> Result<Vec<f32>, LearnError> {
        if obs.len() != self.obs_dim {
            return Err(LearnError::ObservationLength {
                got: obs.len(),
                expected: self.obs_dim,
            });
        }
        Ok(self.online.forward_host(obs, scratch))
    }

    /// ε at environment step `step` (linear decay, then constant).
    pub fn epsilon(&self, step: u64) -> f64 {
        let d = &self.p.dqn;
        let f = if d.epsilon_decay_steps == 0 {
            1.0
        } else {
            (step as f64 / d.epsilon_decay_steps as f64).min(1.0)
        };
        d.epsilon_start + f * (d.epsilon_end - d.epsilon_start)
    }

    /// One Double-DQN gradient step on `b` (importance weights applied to the loss).
    pub fn update(&mut self, b: &Batch, env_step: u64) -> Result<UpdateStats, LearnError> {
        let n = b.indices.len();
        let dev = Device::Cpu;
        let s = Tensor::from_slice(&b.obs, (n, self.obs_dim), &dev)?;
        let s2 = Tensor::from_slice(&b.next_obs, (n, self.obs_dim), &dev)?;
        let a: Vec<u32> = b.actions.iter().map(|&x| x as u32).collect();
        let a = Tensor::from_vec(a, (n, 1), &dev)?;
        // Double DQN target: the online network picks a*, the target network rates it.
        let best = self.online.forward_detached(&s2)?.argmax_keepdim(1)?;
        let next_q = self
            .target
            .forward_detached(&s2)?
            .gather(&best, 1)?
            .flatten_all()?
            .to_vec1::<f32>()?;
        let gamma = self.p.training.gamma as f32;
        let y: Vec<f32> = (0..n)
            .map(|i| b.rewards[i] + gamma * (1.0 - b.dones[i]) * next_q[i])
            .collect();
        let y = Tensor::from_vec(y, n, &dev)?;
        let (out, cache) = self.online.forward_cached(&s)?;
        let out = candle_core::Var::from_tensor(&out)?;
        let q = out.as_tensor().gather(&a, 1)?.flatten_all()?;
        let delta = (q - y)?;
        let w = Tensor::from_slice(&b.weights, n, &dev)?;
        let loss = (huber(&delta)? * w)?.mean_all()?;
        let loss_value = f64::from(loss.to_dtype(DType::F32)?.to_scalar::<f32>()?);
        self.updates += 1;
        if !loss_value.is_finite() {
            return Err(LearnError::NonFinite {
                term: "DQN Huber loss".into(),
                update: self.updates,
                env_step,
            });
        }
        // The network output is a leaf: candle differentiates the loss, the network's own
        // backward is the hand-written one (nn::Mlp::backward, equal to candle's).
        let grads = self.online.backward(
            &cache,
            &leaf_grad(&loss.backward()?, &out, "the Q-network")?,
        )?;
        self.opt.step_host(
            self.online.params_mut(),
            &grads,
            self.p.training.grad_clip_norm,
        )?;
        if let Some(name) = first_non_finite(self.online.params()) {
            return Err(LearnError::NonFinite {
                term: format!("parameter {name}"),
                update: self.updates,
                env_step,
            });
        }
        self.target
            .soft_update(&self.online, self.p.training.tau as f32)?;
        Ok(UpdateStats {
            loss: loss_value,
            td: delta.to_vec1::<f32>()?,
        })
    }
}
