//! Soft actor-critic (§III-F): tanh-squashed Gaussian actor, two critics with target copies
//! (clipped double-Q), automatic entropy tuning. Actions live in [−1, 1]² inside the networks and
//! are scaled to v ∈ [0, v_max], Δψ ∈ [−|Δψ|max, |Δψ|max] by [`crate::to_continuous`].

use candle_core::{Device, Tensor, Var};
use rand::Rng;
use rand_distr::StandardNormal;

use crate::dqn::{UpdateStats, layer_dims};
use crate::error::LearnError;
use crate::nn::{Adam, Mlp, Param, first_non_finite, leaf_grad};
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

/// Behaviour cloning toward the advisor in the actor loss (docs/design.md §L11): for a batch,
/// the advisor's actions (`[n, ACTION_DIM]`, network encoding), the smaller critic's value of
/// each, and the normaliser `coaching.behaviour_cloning.q_scale`.
pub(crate) struct Cloning<'a> {
    /// The advisor-only policy's action at each state.
    pub action: &'a [f32],
    /// min_k Q_k(s_i, a_adv,i).
    pub q: &'a [f32],
    /// λ = mean_i |min_k Q_k(s_i, a_i)| / this.
    pub scale: f32,
}

/// Squashed Gaussian samples of a batch, on the host, row-major `[n, ACTION_DIM]` (`log_prob`: `[n]`).
struct Squashed {
    /// a = tanh(μ + σ·ε).
    action: Vec<f32>,
    /// log π(a|s) = Σ_k log N(u_k; μ_k, σ_k) − ln(1 − a_k² + ε_sq).
    log_prob: Vec<f32>,
    /// σ = exp(clamp(log σ)).
    std: Vec<f32>,
    /// d clamp(x)/dx: 1 inside the bounds, 0 outside, ½ on a bound (candle's min/max rule).
    clamp_slope: Vec<f32>,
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
    pub fn act(
        &self,
        obs: &[f32],
        deterministic: bool,
        rng: &mut impl Rng,
        scratch: &mut [Vec<f32>; 2],
    ) -> Result<[f32; ACTION_DIM], LearnError> {
        if obs.len() != self.obs_dim {
            return Err(LearnError::ObservationLength {
                got: obs.len(),
                expected: self.obs_dim,
            });
        }
        let out = self.actor.forward_host(obs, scratch);
        let mut a = [0f32; ACTION_DIM];
        for (k, slot) in a.iter_mut().enumerate() {
            let noise: f32 = if deterministic {
                0.0
            } else {
                rng.sample(StandardNormal)
            };
            *slot = self.squash_one(out[k], out[ACTION_DIM + k], noise).0;
        }
        Ok(a)
    }

    /// One action dimension from the actor's mean and raw log σ and a standard-normal draw:
    /// (a = tanh(μ + σ·ε), clamped log σ, σ).
    fn squash_one(&self, mean: f32, raw_log_std: f32, noise: f32) -> (f32, f32, f32) {
        let log_std =
            raw_log_std.clamp(self.p.sac.log_std_min as f32, self.p.sac.log_std_max as f32);
        let std = log_std.exp();
        ((mean + std * noise).tanh(), log_std, std)
    }

    /// Samples for a batch from the actor's outputs `out` (`[n, 2·ACTION_DIM]`: means, then raw
    /// log σ) and the draws `noise` (`[n, ACTION_DIM]`).
    fn squash(&self, out: &[f32], noise: &[f32]) -> Squashed {
        let n = noise.len() / ACTION_DIM;
        let (lo, hi) = (self.p.sac.log_std_min as f32, self.p.sac.log_std_max as f32);
        let mut q = Squashed {
            action: Vec::with_capacity(n * ACTION_DIM),
            log_prob: Vec::with_capacity(n),
            std: Vec::with_capacity(n * ACTION_DIM),
            clamp_slope: Vec::with_capacity(n * ACTION_DIM),
        };
        for i in 0..n {
            let mut lp = 0f32;
            for k in 0..ACTION_DIM {
                let raw = out[i * 2 * ACTION_DIM + ACTION_DIM + k];
                let eps = noise[i * ACTION_DIM + k];
                let (a, log_std, std) = self.squash_one(out[i * 2 * ACTION_DIM + k], raw, eps);
                // log N(u; μ, σ) with (u − μ)/σ = ε, minus the tanh Jacobian.
                lp += (-0.5 * eps * eps - log_std - LOG_SQRT_2PI) - (1.0 + SQUASH_EPS - a * a).ln();
                q.action.push(a);
                q.std.push(std);
                q.clamp_slope.push(if raw > lo && raw < hi {
                    1.0
                } else if raw == lo || raw == hi {
                    0.5
                } else {
                    0.0
                });
            }
            q.log_prob.push(lp);
        }
        q
    }

    fn noise(n: usize, rng: &mut impl Rng) -> Vec<f32> {
        (0..n * ACTION_DIM)
            .map(|_| rng.sample(StandardNormal))
            .collect()
    }

    fn q(net: &Mlp, s: &Tensor, a: &Tensor) -> Result<Tensor, LearnError> {
        Ok(net
            .forward_detached(&Tensor::cat(&[s, a], 1)?)?
            .flatten_all()?)
    }

    fn check(&self, term: &str, value: f64, env_step: u64) -> Result<(), LearnError> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(LearnError::NonFinite {
                term: term.into(),
                update: self.updates,
                env_step,
            })
        }
    }

    fn check_params(&self, params: &[Param], env_step: u64) -> Result<(), LearnError> {
        match first_non_finite(params) {
            Some(name) => Err(LearnError::NonFinite {
                term: format!("parameter {name}"),
                update: self.updates,
                env_step,
            }),
            None => Ok(()),
        }
    }

    /// The actor loss L = mean_i(α·log π(a_i|s_i) − min_k Q_k(s_i, a_i)) with a_i = tanh(μ + σ·ε_i),
    /// its value and its gradient for every actor parameter, differentiated by hand: through the
    /// critics to their action inputs ([`Mlp::input_grad`], no critic weight gradients), through
    /// the tanh-Gaussian log-probability, then the actor's own backward. The rules at the kinks
    /// are candle's (ties of the min and the log σ bounds share the gradient half and half); a
    /// test checks the result against candle's autograd of the same loss.
    ///
    /// With `cloning` the loss adds behaviour cloning toward the advisor with a Q-filter
    /// (docs/design.md §L11): λ/n · Σ_i 1[Q(s_i, a_adv,i) > Q(s_i, a_i)] · ‖tanh(μ_i) − a_adv,i‖²,
    /// where Q is the smaller critic, a_i the reparameterised sample and λ = mean_i |Q(s_i, a_i)| /
    /// `cloning.scale` (the normalisation of TD3+BC); the filter and λ are constants of the step.
    fn actor_gradient(
        &self,
        s: &Tensor,
        noise: &[f32],
        alpha: f32,
        cloning: Option<&Cloning<'_>>,
    ) -> Result<(Squashed, f64, Vec<Vec<f32>>), LearnError> {
        let dev = Device::Cpu;
        let n = noise.len() / ACTION_DIM;
        let (out, cache) = self.actor.forward_cached(s)?;
        let out = out.flatten_all()?.to_vec1::<f32>()?;
        let cur = self.squash(&out, noise);
        let sa = Tensor::cat(
            &[s, &Tensor::from_slice(&cur.action, (n, ACTION_DIM), &dev)?],
            1,
        )?;
        let (o1, c1) = self.q1.forward_cached(&sa)?;
        let (o2, c2) = self.q2.forward_cached(&sa)?;
        let (o1, o2) = (
            o1.flatten_all()?.to_vec1::<f32>()?,
            o2.flatten_all()?.to_vec1::<f32>()?,
        );
        let inv_n = 1.0 / n as f32;
        let mut value = (0..n)
            .map(|i| f64::from(alpha * cur.log_prob[i] - o1[i].min(o2[i])))
            .sum::<f64>()
            / n as f64;
        // dL/dQ_k: −1/n to the smaller critic, split half and half on a tie.
        let share = |x: f32, y: f32| {
            if x < y {
                1.0
            } else if x == y {
                0.5
            } else {
                0.0
            }
        };
        let d1: Vec<f32> = (0..n).map(|i| -inv_n * share(o1[i], o2[i])).collect();
        let d2: Vec<f32> = (0..n).map(|i| -inv_n * share(o2[i], o1[i])).collect();
        let actions = self.obs_dim..self.obs_dim + ACTION_DIM;
        let g1 = self
            .q1
            .input_grad(&c1, &Tensor::from_vec(d1, (n, 1), &dev)?, actions.clone())?
            .flatten_all()?
            .to_vec1::<f32>()?;
        let g2 = self
            .q2
            .input_grad(&c2, &Tensor::from_vec(d2, (n, 1), &dev)?, actions)?
            .flatten_all()?
            .to_vec1::<f32>()?;
        let d_lp = alpha * inv_n;
        let mut d_out = vec![0f32; n * 2 * ACTION_DIM];
        for i in 0..n {
            for k in 0..ACTION_DIM {
                let j = i * ACTION_DIM + k;
                let a = cur.action[j];
                // dL/da: the critics' part plus α/n · d(−ln(1 − a² + ε_sq))/da.
                let d_a = g1[j] + g2[j] + d_lp * (2.0 * a / (1.0 + SQUASH_EPS - a * a));
                let d_u = d_a * (1.0 - a * a);
                d_out[i * 2 * ACTION_DIM + k] = d_u;
                // u = μ + exp(log σ)·ε, and log π has −log σ.
                d_out[i * 2 * ACTION_DIM + ACTION_DIM + k] =
                    (d_u * cur.std[j] * noise[j] - d_lp) * cur.clamp_slope[j];
            }
        }
        if let Some(c) = cloning {
            let q_own: Vec<f32> = (0..n).map(|i| o1[i].min(o2[i])).collect();
            let lambda = q_own.iter().map(|q| q.abs()).sum::<f32>() * inv_n / c.scale;
            for i in (0..n).filter(|&i| c.q[i] > q_own[i]) {
                for k in 0..ACTION_DIM {
                    let m = out[i * 2 * ACTION_DIM + k].tanh();
                    let diff = m - c.action[i * ACTION_DIM + k];
                    value += f64::from(lambda * inv_n * diff * diff);
                    d_out[i * 2 * ACTION_DIM + k] += lambda * inv_n * 2.0 * diff * (1.0 - m * m);
                }
            }
        }
        let grads = self
            .actor
            .backward(&cache, &Tensor::from_vec(d_out, (n, 2 * ACTION_DIM), &dev)?)?;
        Ok((cur, value, grads))
    }

    /// One SAC gradient step (critics, then actor, then α; targets soft-updated) on `b`. With
    /// `cloning` (its `q_scale`), each row of `b.actions` is the executed action followed by the
    /// advisor's, and the actor loss adds behaviour cloning toward the advisor's (docs/design.md
    /// §L11).
    pub fn update(
        &mut self,
        b: &Batch,
        env_step: u64,
        cloning: Option<f64>,
        rng: &mut impl Rng,
    ) -> Result<UpdateStats, LearnError> {
        let n = b.indices.len();
        let dev = Device::Cpu;
        self.updates += 1;
        let s = Tensor::from_slice(&b.obs, (n, self.obs_dim), &dev)?;
        let s2 = Tensor::from_slice(&b.next_obs, (n, self.obs_dim), &dev)?;
        let (executed, advised): (Vec<f32>, Vec<f32>) = if cloning.is_some() {
            let rows = b.actions.chunks_exact(2 * ACTION_DIM);
            (
                rows.clone()
                    .flat_map(|r| r[..ACTION_DIM].to_vec())
                    .collect(),
                rows.flat_map(|r| r[ACTION_DIM..].to_vec()).collect(),
            )
        } else {
            (b.actions.clone(), Vec::new())
        };
        let a = Tensor::from_slice(&executed, (n, ACTION_DIM), &dev)?;
        let w = Tensor::from_slice(&b.weights, n, &dev)?;
        let alpha = self.alpha() as f32;
        let gamma = self.p.training.gamma as f32;
        let clip = self.p.training.grad_clip_norm;
        let tau = self.p.training.tau as f32;

        // Critic targets: y = r + γ(1−d)(min_k Q'_k(s', a') − α log π(a'|s')).
        let noise = Self::noise(n, rng);
        let next = self.squash(
            &self
                .actor
                .forward_detached(&s2)?
                .flatten_all()?
                .to_vec1::<f32>()?,
            &noise,
        );
        let a2 = Tensor::from_slice(&next.action, (n, ACTION_DIM), &dev)?;
        let t1 = Self::q(&self.q1_target, &s2, &a2)?.to_vec1::<f32>()?;
        let t2 = Self::q(&self.q2_target, &s2, &a2)?.to_vec1::<f32>()?;
        let lp2 = next.log_prob;
        let y: Vec<f32> = (0..n)
            .map(|i| {
                b.rewards[i] + gamma * (1.0 - b.dones[i]) * (t1[i].min(t2[i]) - alpha * lp2[i])
            })
            .collect();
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
        let g1 = self
            .q1
            .backward(&cache1, &leaf_grad(&grads, &out1, "critic 1")?)?;
        let g2 = self
            .q2
            .backward(&cache2, &leaf_grad(&grads, &out2, "critic 2")?)?;
        self.opt_q1.step_host(self.q1.params_mut(), &g1, clip)?;
        self.opt_q2.step_host(self.q2.params_mut(), &g2, clip)?;
        self.check_params(self.q1.params(), env_step)?;
        self.check_params(self.q2.params(), env_step)?;
        let td: Vec<f32> = d1
            .to_vec1::<f32>()?
            .iter()
            .zip(d2.to_vec1::<f32>()?)
            .map(|(x, y)| 0.5 * (x.abs() + y.abs()))
            .collect();

        // Actor: minimise E[α log π(a|s) − min_k Q_k(s, a)], a reparameterised (critics just updated).
        let noise = Self::noise(n, rng);
        let cloned = if cloning.is_some() {
            let t = Tensor::from_slice(&advised, (n, ACTION_DIM), &dev)?;
            let q1 = Self::q(&self.q1, &s, &t)?.to_vec1::<f32>()?;
            let q2 = Self::q(&self.q2, &s, &t)?.to_vec1::<f32>()?;
            Some(
                q1.iter()
                    .zip(&q2)
                    .map(|(x, y)| x.min(*y))
                    .collect::<Vec<f32>>(),
            )
        } else {
            None
        };
        let cloning = cloned.as_ref().zip(cloning).map(|(q, scale)| Cloning {
            action: &advised,
            q,
            scale: scale as f32,
        });
        let (cur, actor_value, grads) = self.actor_gradient(&s, &noise, alpha, cloning.as_ref())?;
        self.check("SAC actor loss", actor_value, env_step)?;
        self.opt_actor
            .step_host(self.actor.params_mut(), &grads, clip)?;
        self.check_params(self.actor.params(), env_step)?;

        // Temperature: loss −log α · mean(log π + H̄) has gradient −mean(log π + H̄).
        let mean_lp = cur.log_prob.iter().map(|&x| f64::from(x)).sum::<f64>() / n as f64;
        let g = -(mean_lp + self.p.sac.target_entropy);
        self.check("SAC temperature gradient", g, env_step)?;
        self.opt_alpha
            .step_host(self.log_alpha.params_mut(), &[vec![g as f32]], clip)?;
        self.check_params(self.log_alpha.params(), env_step)?;

        self.q1_target.soft_update(&self.q1, tau)?;
        self.q2_target.soft_update(&self.q2, tau)?;
        Ok(UpdateStats {
            loss: critic_value,
            td,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The actor loss as a candle graph, differentiated by candle's autograd (the reference).
    fn autograd_actor_gradient(
        sac: &Sac,
        s: &Tensor,
        noise: &[f32],
        alpha: f32,
        cloning: Option<&Cloning<'_>>,
    ) -> (Vec<f32>, Vec<f32>, f64, Vec<Vec<f32>>) {
        let n = noise.len() / ACTION_DIM;
        let noise = Tensor::from_slice(noise, (n, ACTION_DIM), &Device::Cpu).unwrap();
        let out = sac.actor.forward(s).unwrap();
        let mean = out.narrow(1, 0, ACTION_DIM).unwrap();
        let log_std = out
            .narrow(1, ACTION_DIM, ACTION_DIM)
            .unwrap()
            .clamp(sac.p.sac.log_std_min as f32, sac.p.sac.log_std_max as f32)
            .unwrap();
        let action = (&mean + (log_std.exp().unwrap() * &noise).unwrap())
            .unwrap()
            .tanh()
            .unwrap();
        let gauss = ((noise.sqr().unwrap() * -0.5).unwrap() - log_std)
            .unwrap()
            .affine(1.0, -f64::from(LOG_SQRT_2PI))
            .unwrap();
        let jac = action
            .sqr()
            .unwrap()
            .affine(-1.0, 1.0 + f64::from(SQUASH_EPS))
            .unwrap()
            .log()
            .unwrap();
        let log_prob = (gauss - jac).unwrap().sum(1).unwrap();
        let q = |net: &Mlp| {
            net.forward(&Tensor::cat(&[s, &action], 1).unwrap())
                .unwrap()
                .flatten_all()
                .unwrap()
        };
        let qpi = q(&sac.q1).minimum(&q(&sac.q2)).unwrap();
        let mut loss = ((&log_prob * f64::from(alpha)).unwrap() - &qpi)
            .unwrap()
            .mean_all()
            .unwrap();
        if let Some(c) = cloning {
            // λ and the filter are constants: read off the critics' values.
            let qv = qpi.to_vec1::<f32>().unwrap();
            let lambda =
                qv.iter().map(|x| f64::from(x.abs())).sum::<f64>() / n as f64 / f64::from(c.scale);
            let keep: Vec<f32> = (0..n)
                .map(|i| if c.q[i] > qv[i] { 1.0 } else { 0.0 })
                .collect();
            let keep = Tensor::from_vec(keep, n, &Device::Cpu).unwrap();
            let teacher = Tensor::from_slice(c.action, (n, ACTION_DIM), &Device::Cpu).unwrap();
            let sq = (mean.tanh().unwrap() - teacher)
                .unwrap()
                .sqr()
                .unwrap()
                .sum(1)
                .unwrap();
            let bc = (sq * keep)
                .unwrap()
                .mean_all()
                .unwrap()
                .affine(lambda, 0.0)
                .unwrap();
            loss = (loss + bc).unwrap();
        }
        let grads = crate::nn::host_grads(sac.actor.params(), &loss.backward().unwrap()).unwrap();
        let flat = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        (
            flat(&action),
            flat(&log_prob),
            f64::from(loss.to_scalar::<f32>().unwrap()),
            grads,
        )
    }

    #[test]
    fn hand_written_actor_gradient_equals_candle_autograd() {
        compare_with_autograd(false);
    }

    /// The behaviour-cloning term with its Q-filter (docs/design.md §L11): the advisor's
    /// actions drawn at random, valued above the actor's sample in every other row.
    #[test]
    fn behaviour_cloning_gradient_equals_candle_autograd() {
        compare_with_autograd(true);
    }

    fn compare_with_autograd(with_cloning: bool) {
        let v: serde_yaml_ng::Value =
            serde_yaml_ng::from_str(include_str!("../../../params/learner.yaml")).unwrap();
        let mut p: LearnerParams =
            serde_yaml_ng::from_value(v["learner"]["ros__parameters"].clone()).unwrap();
        p.network.hidden_units = 24;
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (obs_dim, n) = (6, 33);
        let mut sac = Sac::new(obs_dim, &p, &mut rng).unwrap();
        let s: Vec<f32> = (0..n * obs_dim)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let s = Tensor::from_vec(s, (n, obs_dim), &Device::Cpu).unwrap();
        let mut noise = Sac::noise(n, &mut rng);
        // The log σ bounds moved onto two of the actor's outputs, so that the batch has values
        // on a bound (slope ½), outside (0) and inside (1).
        let out = sac
            .actor
            .forward_detached(&s)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let mut raw: Vec<f32> = out
            .chunks(2 * ACTION_DIM)
            .flat_map(|r| r[ACTION_DIM..].to_vec())
            .collect();
        raw.sort_by(f32::total_cmp);
        sac.p.sac.log_std_min = f64::from(raw[raw.len() / 4]);
        sac.p.sac.log_std_max = f64::from(raw[3 * raw.len() / 4]);
        noise[3] = 2.5;
        let alpha = 0.37;
        let teacher: Vec<f32> = (0..n * ACTION_DIM)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let plain = sac.actor_gradient(&s, &noise, alpha, None).unwrap().0;
        let sampled = Tensor::from_slice(&plain.action, (n, ACTION_DIM), &Device::Cpu).unwrap();
        let q_own: Vec<f32> = Sac::q(&sac.q1, &s, &sampled)
            .unwrap()
            .minimum(&Sac::q(&sac.q2, &s, &sampled).unwrap())
            .unwrap()
            .to_vec1()
            .unwrap();
        let q_teacher: Vec<f32> = q_own
            .iter()
            .enumerate()
            .map(|(i, q)| if i % 2 == 0 { q + 0.5 } else { q - 0.5 })
            .collect();
        let cloning = Cloning {
            action: &teacher,
            q: &q_teacher,
            scale: 0.05,
        };
        let cloning = with_cloning.then_some(&cloning);
        let (action, log_prob, loss, reference) =
            autograd_actor_gradient(&sac, &s, &noise, alpha, cloning);
        let (cur, value, mine) = sac.actor_gradient(&s, &noise, alpha, cloning).unwrap();
        assert_eq!(cur.action, action, "same samples");
        for (a, b) in cur.log_prob.iter().zip(&log_prob) {
            assert!((a - b).abs() <= 1e-5 * (1.0 + b.abs()), "log π {a} vs {b}");
        }
        assert!(
            (value - loss).abs() <= 1e-5 * (1.0 + loss.abs()),
            "loss {value} vs {loss}"
        );
        assert!(
            cur.clamp_slope.contains(&0.5) && cur.clamp_slope.contains(&0.0),
            "the bound rules are exercised"
        );
        for (k, (a, b)) in mine.iter().zip(&reference).enumerate() {
            let scale = b.iter().fold(0f32, |m, x| m.max(x.abs()));
            assert!(scale > 0.0, "layer {k} got no gradient");
            let worst = a.iter().zip(b).fold(0f32, |m, (x, y)| m.max((x - y).abs()));
            assert!(
                worst <= 1e-5 * scale,
                "layer {k}: worst difference {worst} against a largest gradient {scale}"
            );
        }
    }
}
