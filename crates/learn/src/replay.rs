//! Experience replay: uniform (the base learners and the "no MA-ER" ablation) and mode-aware
//! prioritized (MA-ER, eq. 14) on a sum tree.
//!
//! Priority of transition i (eq. 14): `p_i = (|δ_i| + ε)^α · w_mode(m_i) · w_risk(d_min,i)`, with
//! `w_risk(d) = 1 + (w_max − 1)·clamp((r_avoid − d)/(r_avoid − r_stop), 0, 1)`: `w_max` at or
//! inside the emergency radius, falling linearly to 1 at the avoidance radius (design §L4). The
//! clamp is the advisor's (`ReplayMeta::risk`, from its r_stop and r_avoid, §A8); the learner
//! applies only `w_max`. With
//! `avoided_action_full_risk`, a transition whose action was in A_avoid(s_t) gets `w_max`.
//! Sampling is proportional, `P(i) = p_i / Σ p_j`, stratified over the batch (one draw per equal
//! slice of the total); importance weights `w_i = (N·P(i))^(−β)` are divided by the largest in
//! the batch. A new transition enters at the largest priority set so far; priorities are
//! refreshed from the |δ| of every update.

use std::collections::HashMap;

use candle_core::{DType, Device, Tensor};
use rand::Rng;
use sarcoach_advisor::{Regime, ReplayMeta};

use crate::error::LearnError;
use crate::params::ReplayParams;

/// A binary tree of partial sums over `leaves` priorities (a power of two).
#[derive(Debug, Clone)]
pub struct SumTree {
    leaves: usize,
    nodes: Vec<f64>,
}

impl SumTree {
    /// A tree of at least `n` zero leaves.
    pub fn new(n: usize) -> Self {
        let leaves = n.max(1).next_power_of_two();
        SumTree {
            leaves,
            nodes: vec![0.0; 2 * leaves],
        }
    }

    /// Sets leaf `i` to `p`.
    pub fn set(&mut self, i: usize, p: f64) {
        let mut k = i + self.leaves;
        self.nodes[k] = p;
        while k > 1 {
            k /= 2;
            self.nodes[k] = self.nodes[2 * k] + self.nodes[2 * k + 1];
        }
    }

    /// Leaf `i`.
    pub fn get(&self, i: usize) -> f64 {
        self.nodes[i + self.leaves]
    }

    /// Σ leaves.
    pub fn total(&self) -> f64 {
        self.nodes[1]
    }

    /// The leaf whose cumulative interval contains `u` ∈ [0, total); never a zero leaf when
    /// the total is positive.
    pub fn find(&self, mut u: f64) -> usize {
        let mut k = 1;
        while k < self.leaves {
            let left = self.nodes[2 * k];
            if u < left || self.nodes[2 * k + 1] <= 0.0 {
                k *= 2;
            } else {
                u -= left;
                k = 2 * k + 1;
            }
        }
        k - self.leaves
    }
}

/// Which replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ReplayKind {
    /// Uniform sampling, unit weights.
    Uniform,
    /// Mode-aware prioritized replay (eq. 14).
    ModeAware,
}

/// One transition as stored.
#[derive(Debug, Clone, Copy)]
pub struct Transition<'a> {
    /// Observation at t.
    pub obs: &'a [f32],
    /// Executed action (discrete: the id as one value; continuous: the squashed network output).
    pub action: &'a [f32],
    /// r_t.
    pub reward: f32,
    /// Observation at t+1 (conditioned on g_{t+1}).
    pub next_obs: &'a [f32],
    /// Terminated (not truncated) at t+1.
    pub done: bool,
    /// Advisor metadata of (s_t, a_t).
    pub meta: ReplayMeta,
}

/// A sampled minibatch, flat row-major.
#[derive(Debug, Clone, Default)]
pub struct Batch {
    /// Buffer slots.
    pub indices: Vec<usize>,
    /// `[B, obs_dim]`.
    pub obs: Vec<f32>,
    /// `[B, act_dim]`.
    pub actions: Vec<f32>,
    /// `[B]`.
    pub rewards: Vec<f32>,
    /// `[B, obs_dim]`.
    pub next_obs: Vec<f32>,
    /// `[B]`, 1 where terminated.
    pub dones: Vec<f32>,
    /// `[B]` importance weights (1 for uniform replay).
    pub weights: Vec<f32>,
}

/// The replay buffer (a ring of `capacity` transitions).
#[derive(Debug, Clone)]
pub struct Replay {
    kind: ReplayKind,
    p: ReplayParams,
    capacity: usize,
    obs_dim: usize,
    act_dim: usize,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    dones: Vec<f32>,
    meta: Vec<ReplayMeta>,
    len: usize,
    next: usize,
    tree: Option<SumTree>,
    max_priority: f64,
}

impl Replay {
    /// An empty buffer. Storage grows as transitions arrive, up to `capacity`.
    pub fn new(
        kind: ReplayKind,
        p: &ReplayParams,
        capacity: usize,
        obs_dim: usize,
        act_dim: usize,
    ) -> Self {
        Replay {
            kind,
            p: p.clone(),
            capacity,
            obs_dim,
            act_dim,
            obs: Vec::new(),
            next_obs: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            dones: Vec::new(),
            meta: Vec::new(),
            len: 0,
            next: 0,
            tree: (kind == ReplayKind::ModeAware).then(|| SumTree::new(capacity)),
            max_priority: 1.0,
        }
    }

    /// Transitions stored.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Which replay this is.
    pub fn kind(&self) -> ReplayKind {
        self.kind
    }

    /// w_mode(m).
    pub fn mode_weight(&self, regime: Regime) -> f64 {
        let w = &self.p.mode_weights;
        match regime {
            Regime::Emergency => w.emergency,
            Regime::Avoidance => w.avoidance,
            Regime::Nominal => w.nominal,
        }
    }

    /// w_risk ∈ [1, w_max] of the advisor's `risk` ∈ [0, 1] (its clamp of d_min between r_avoid
    /// and r_stop).
    pub fn risk_weight(&self, risk: f64) -> f64 {
        1.0 + (self.p.risk_weight_max - 1.0) * risk
    }

    /// Eq. (14) for TD error `td` and metadata `meta`.
    pub fn priority(&self, td: f64, meta: &ReplayMeta) -> f64 {
        let risk = if self.p.avoided_action_full_risk && meta.in_avoided {
            self.p.risk_weight_max
        } else {
            self.risk_weight(meta.risk)
        };
        (td.abs() + self.p.epsilon).powf(self.p.alpha) * self.mode_weight(meta.regime) * risk
    }

    /// β at environment step `step` (linear from β_start to β_end over `beta_anneal_steps`).
    pub fn beta(&self, step: u64) -> f64 {
        let f = if self.p.beta_anneal_steps == 0 {
            1.0
        } else {
            (step as f64 / self.p.beta_anneal_steps as f64).min(1.0)
        };
        self.p.beta_start + f * (self.p.beta_end - self.p.beta_start)
    }

    /// Current priority of slot `i` (`None` for uniform replay).
    pub fn priority_of(&self, i: usize) -> Option<f64> {
        self.tree.as_ref().map(|t| t.get(i))
    }

    /// Stores `t`, overwriting the oldest transition when full.
    pub fn push(&mut self, t: &Transition<'_>) {
        debug_assert_eq!(t.obs.len(), self.obs_dim);
        debug_assert_eq!(t.action.len(), self.act_dim);
        let i = self.next;
        if i == self.obs.len() / self.obs_dim.max(1) && self.len < self.capacity {
            self.obs.extend_from_slice(t.obs);
            self.next_obs.extend_from_slice(t.next_obs);
            self.actions.extend_from_slice(t.action);
            self.rewards.push(t.reward);
            self.dones.push(f32::from(u8::from(t.done)));
            self.meta.push(t.meta);
        } else {
            self.obs[i * self.obs_dim..(i + 1) * self.obs_dim].copy_from_slice(t.obs);
            self.next_obs[i * self.obs_dim..(i + 1) * self.obs_dim].copy_from_slice(t.next_obs);
            self.actions[i * self.act_dim..(i + 1) * self.act_dim].copy_from_slice(t.action);
            self.rewards[i] = t.reward;
            self.dones[i] = f32::from(u8::from(t.done));
            self.meta[i] = t.meta;
        }
        let max_p = self.max_priority;
        if let Some(tree) = self.tree.as_mut() {
            tree.set(i, max_p);
        }
        self.next = (i + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Draws `n` transitions (with replacement) into `out`. Empty buffer → empty batch.
    pub fn sample(&self, n: usize, beta: f64, rng: &mut impl Rng, out: &mut Batch) {
        out.indices.clear();
        if self.len == 0 {
            return;
        }
        match &self.tree {
            None => out
                .indices
                .extend((0..n).map(|_| rng.random_range(0..self.len))),
            Some(tree) => {
                let total = tree.total();
                let slice = total / n as f64;
                for k in 0..n {
                    let u = ((k as f64 + rng.random::<f64>()) * slice).min(total * (1.0 - 1e-12));
                    out.indices.push(tree.find(u).min(self.len - 1));
                }
            }
        }
        out.obs.clear();
        out.next_obs.clear();
        out.actions.clear();
        out.rewards.clear();
        out.dones.clear();
        out.weights.clear();
        for &i in &out.indices {
            out.obs
                .extend_from_slice(&self.obs[i * self.obs_dim..(i + 1) * self.obs_dim]);
            out.next_obs
                .extend_from_slice(&self.next_obs[i * self.obs_dim..(i + 1) * self.obs_dim]);
            out.actions
                .extend_from_slice(&self.actions[i * self.act_dim..(i + 1) * self.act_dim]);
            out.rewards.push(self.rewards[i]);
            out.dones.push(self.dones[i]);
        }
        match &self.tree {
            None => out.weights.resize(n, 1.0),
            Some(tree) => {
                let total = tree.total();
                let raw: Vec<f64> = out
                    .indices
                    .iter()
                    .map(|&i| (self.len as f64 * tree.get(i) / total).powf(-beta))
                    .collect();
                let max = raw.iter().copied().fold(0.0, f64::max);
                out.weights.extend(raw.iter().map(|w| (w / max) as f32));
            }
        }
    }

    /// Refreshes the priorities of `indices` from their TD errors (eq. 14). No-op for uniform.
    pub fn update_priorities(&mut self, indices: &[usize], td: &[f32]) {
        if self.tree.is_none() {
            return;
        }
        for (&i, &d) in indices.iter().zip(td) {
            let p = self.priority(f64::from(d), &self.meta[i]);
            self.max_priority = self.max_priority.max(p);
            if let Some(tree) = self.tree.as_mut() {
                tree.set(i, p);
            }
        }
    }

    /// Reward stored in slot `i`.
    pub fn reward(&self, i: usize) -> f32 {
        self.rewards[i]
    }

    /// The stored transitions as named tensors (slot order; priorities as f64, exactly) and the
    /// ring state, for a checkpoint that resumes training exactly (design §L6).
    pub fn save(&self) -> Result<(HashMap<String, Tensor>, ReplayState), LearnError> {
        let mut map = HashMap::new();
        let n = self.len;
        let state = ReplayState {
            kind: self.kind,
            len: n,
            next: self.next,
            max_priority: self.max_priority,
        };
        if n == 0 {
            return Ok((map, state));
        }
        let cpu = &Device::Cpu;
        map.insert(
            "replay.obs".into(),
            Tensor::from_slice(&self.obs, (n, self.obs_dim), cpu)?,
        );
        map.insert(
            "replay.next_obs".into(),
            Tensor::from_slice(&self.next_obs, (n, self.obs_dim), cpu)?,
        );
        map.insert(
            "replay.actions".into(),
            Tensor::from_slice(&self.actions, (n, self.act_dim), cpu)?,
        );
        map.insert(
            "replay.rewards".into(),
            Tensor::from_slice(&self.rewards, n, cpu)?,
        );
        map.insert(
            "replay.dones".into(),
            Tensor::from_slice(&self.dones, n, cpu)?,
        );
        let regime: Vec<u8> = self.meta.iter().map(|m| regime_code(m.regime)).collect();
        let flags: Vec<u8> = self
            .meta
            .iter()
            .map(|m| u8::from(m.in_recommended) | (u8::from(m.in_avoided) << 1))
            .collect();
        let d_min: Vec<f64> = self.meta.iter().map(|m| m.d_min).collect();
        let risk: Vec<f64> = self.meta.iter().map(|m| m.risk).collect();
        map.insert("replay.regime".into(), Tensor::from_slice(&regime, n, cpu)?);
        map.insert("replay.flags".into(), Tensor::from_slice(&flags, n, cpu)?);
        map.insert("replay.d_min".into(), Tensor::from_slice(&d_min, n, cpu)?);
        map.insert("replay.risk".into(), Tensor::from_slice(&risk, n, cpu)?);
        if let Some(tree) = &self.tree {
            let p: Vec<f64> = (0..n).map(|i| tree.get(i)).collect();
            map.insert("replay.priorities".into(), Tensor::from_slice(&p, n, cpu)?);
        }
        Ok((map, state))
    }

    /// Refills this (empty or not) buffer with what [`Replay::save`] wrote; the kind, dimensions
    /// and capacity must match.
    pub fn restore(
        &mut self,
        map: &HashMap<String, Tensor>,
        state: &ReplayState,
    ) -> Result<(), LearnError> {
        let bad = |m: String| LearnError::Checkpoint(format!("replay: {m}"));
        if state.kind != self.kind {
            return Err(bad(format!(
                "a {:?} buffer, this learner has {:?}",
                state.kind, self.kind
            )));
        }
        let n = state.len;
        if n > self.capacity
            || state.next >= self.capacity.max(1)
            || (n < self.capacity && state.next != n)
        {
            return Err(bad(format!(
                "len {n}, next {} do not fit a ring of {}",
                state.next, self.capacity
            )));
        }
        if !(state.max_priority.is_finite() && state.max_priority > 0.0) {
            return Err(bad(format!("max priority {}", state.max_priority)));
        }
        fn get<T: candle_core::WithDType>(
            map: &HashMap<String, Tensor>,
            name: &str,
            dtype: DType,
            len: usize,
        ) -> Result<Vec<T>, LearnError> {
            let t = map.get(name).ok_or_else(|| {
                LearnError::Checkpoint(format!("replay: tensor `{name}` is missing"))
            })?;
            if t.dtype() != dtype || t.elem_count() != len {
                return Err(LearnError::Checkpoint(format!(
                    "replay: `{name}` is {:?} × {}, expected {dtype:?} × {len}",
                    t.dtype(),
                    t.elem_count()
                )));
            }
            Ok(t.flatten_all()?.to_vec1::<T>()?)
        }
        let (obs, next_obs, actions, rewards, dones, meta, priorities) = if n == 0 {
            Default::default()
        } else {
            let regime: Vec<u8> = get(map, "replay.regime", DType::U8, n)?;
            let flags: Vec<u8> = get(map, "replay.flags", DType::U8, n)?;
            let d_min: Vec<f64> = get(map, "replay.d_min", DType::F64, n)?;
            if !map.contains_key("replay.risk") {
                return Err(bad("tensor `replay.risk` is missing: a buffer saved before the advice carried its risk (§A8) cannot be resumed; start a fresh buffer".into()));
            }
            let risk: Vec<f64> = get(map, "replay.risk", DType::F64, n)?;
            if risk.iter().any(|r| !(0.0..=1.0).contains(r)) {
                return Err(bad("a risk outside [0, 1]".into()));
            }
            let mut meta = Vec::with_capacity(n);
            for (((r, f), d), risk) in regime.iter().zip(&flags).zip(&d_min).zip(&risk) {
                let regime = regime_of(*r).ok_or_else(|| bad(format!("regime code {r}")))?;
                meta.push(ReplayMeta {
                    regime,
                    d_min: *d,
                    risk: *risk,
                    in_recommended: f & 1 != 0,
                    in_avoided: f & 2 != 0,
                });
            }
            let priorities: Vec<f64> = if self.tree.is_some() {
                get(map, "replay.priorities", DType::F64, n)?
            } else {
                Vec::new()
            };
            if priorities.iter().any(|p| !(p.is_finite() && *p > 0.0)) {
                return Err(bad("a priority is not a positive number".into()));
            }
            (
                get(map, "replay.obs", DType::F32, n * self.obs_dim)?,
                get(map, "replay.next_obs", DType::F32, n * self.obs_dim)?,
                get(map, "replay.actions", DType::F32, n * self.act_dim)?,
                get(map, "replay.rewards", DType::F32, n)?,
                get(map, "replay.dones", DType::F32, n)?,
                meta,
                priorities,
            )
        };
        (
            self.obs,
            self.next_obs,
            self.actions,
            self.rewards,
            self.dones,
            self.meta,
        ) = (obs, next_obs, actions, rewards, dones, meta);
        (self.len, self.next, self.max_priority) = (n, state.next, state.max_priority);
        if let Some(tree) = self.tree.as_mut() {
            // An inner node is the sum of its two children whatever order the leaves were set
            // in, so the tree equals the one that was saved.
            *tree = SumTree::new(self.capacity);
            for (i, p) in priorities.into_iter().enumerate() {
                tree.set(i, p);
            }
        }
        Ok(())
    }
}

/// The ring state of a saved replay buffer (the transitions are tensors beside it).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReplayState {
    /// Uniform or MA-ER.
    pub kind: ReplayKind,
    /// Transitions stored.
    pub len: usize,
    /// Slot written next.
    pub next: usize,
    /// Priority given to new transitions.
    pub max_priority: f64,
}

fn regime_code(r: Regime) -> u8 {
    match r {
        Regime::Emergency => 0,
        Regime::Avoidance => 1,
        Regime::Nominal => 2,
    }
}

fn regime_of(c: u8) -> Option<Regime> {
    [Regime::Emergency, Regime::Avoidance, Regime::Nominal]
        .get(usize::from(c))
        .copied()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ModeWeights;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn params() -> ReplayParams {
        ReplayParams {
            alpha: 0.6,
            epsilon: 1e-6,
            beta_start: 0.4,
            beta_end: 1.0,
            beta_anneal_steps: 1000,
            mode_weights: ModeWeights {
                emergency: 1.5,
                avoidance: 1.2,
                nominal: 1.0,
            },
            risk_weight_max: 1.5,
            avoided_action_full_risk: false,
        }
    }

    /// Metadata at `d_min` from an advisor with r_stop = 1 m, r_avoid = 2 m (its risk by hand).
    fn meta(regime: Regime, d_min: f64) -> ReplayMeta {
        ReplayMeta {
            regime,
            d_min,
            risk: (2.0 - d_min).clamp(0.0, 1.0),
            in_recommended: false,
            in_avoided: false,
        }
    }

    fn push(r: &mut Replay, reward: f32, m: ReplayMeta) {
        let o = [reward, 0.0];
        r.push(&Transition {
            obs: &o,
            action: &[0.0],
            reward,
            next_obs: &o,
            done: false,
            meta: m,
        });
    }

    #[test]
    fn priority_is_eq14_by_hand() {
        let r = Replay::new(ReplayKind::ModeAware, &params(), 8, 2, 1);
        // |δ| = 2: (2 + 1e-6)^0.6 · 1.5 (emergency) · 1.5 (d_min 0.8 ≤ r_stop).
        let want = (2.0f64 + 1e-6).powf(0.6) * 1.5 * 1.5;
        assert!((r.priority(-2.0, &meta(Regime::Emergency, 0.8)) - want).abs() < 1e-12);
        // Halfway between r_stop and r_avoid (risk 0.5) → w_risk 1.25; nominal w_mode 1.
        assert!((r.risk_weight(0.5) - 1.25).abs() < 1e-12);
        assert_eq!(r.risk_weight(0.0), 1.0);
        assert!(
            (r.priority(0.0, &meta(Regime::Nominal, 1.5)) - 1e-6f64.powf(0.6) * 1.25).abs() < 1e-15
        );
        assert!(
            (r.priority(0.0, &meta(Regime::Avoidance, 3.0)) - 1e-6f64.powf(0.6) * 1.2).abs()
                < 1e-15
        );
        // The A_avoid flag counts only with `avoided_action_full_risk`: then w_risk = 1.5 at any d_min.
        let flagged = ReplayMeta {
            in_avoided: true,
            ..meta(Regime::Nominal, 9.0)
        };
        assert!((r.priority(1.0, &flagged) - (1.0f64 + 1e-6).powf(0.6)).abs() < 1e-12);
        let r = Replay::new(
            ReplayKind::ModeAware,
            &ReplayParams {
                avoided_action_full_risk: true,
                ..params()
            },
            8,
            2,
            1,
        );
        assert!((r.priority(1.0, &flagged) - (1.0f64 + 1e-6).powf(0.6) * 1.5).abs() < 1e-12);
        assert!(
            (r.priority(1.0, &meta(Regime::Nominal, 9.0)) - (1.0f64 + 1e-6).powf(0.6)).abs()
                < 1e-12
        );
    }

    #[test]
    fn beta_anneals_linearly_and_saturates() {
        let r = Replay::new(ReplayKind::ModeAware, &params(), 8, 2, 1);
        assert!((r.beta(0) - 0.4).abs() < 1e-12);
        assert!((r.beta(500) - 0.7).abs() < 1e-12);
        assert!((r.beta(1000) - 1.0).abs() < 1e-12);
        assert!((r.beta(5000) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn sampling_frequencies_follow_priorities() {
        let mut r = Replay::new(ReplayKind::ModeAware, &params(), 16, 2, 1);
        for k in 0..5 {
            push(&mut r, k as f32, meta(Regime::Nominal, 9.0));
        }
        let td = [0.0f32, 1.0, 2.0, 4.0, 8.0];
        r.update_priorities(&[0, 1, 2, 3, 4], &td);
        let p: Vec<f64> = td
            .iter()
            .map(|&d| (f64::from(d) + 1e-6).powf(0.6))
            .collect();
        let total: f64 = p.iter().sum();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut counts = [0usize; 5];
        let mut b = Batch::default();
        let draws = 4000;
        for _ in 0..draws {
            r.sample(32, 0.4, &mut rng, &mut b);
            for &i in &b.indices {
                counts[i] += 1;
            }
        }
        let n = (draws * 32) as f64;
        // Pearson χ² with 4 degrees of freedom; 18.47 is the 0.999 quantile.
        let chi2: f64 = (0..5)
            .filter(|&i| p[i] / total > 1e-9)
            .map(|i| {
                let e = n * p[i] / total;
                (counts[i] as f64 - e).powi(2) / e
            })
            .sum();
        assert!(
            chi2 < 18.47,
            "χ² = {chi2}, counts {counts:?}, expected ∝ {p:?}"
        );
        assert!(
            counts[0] < 10,
            "a near-zero priority is (almost) never drawn: {}",
            counts[0]
        );
    }

    #[test]
    fn updates_change_priorities_and_new_entries_take_the_maximum() {
        let mut r = Replay::new(ReplayKind::ModeAware, &params(), 16, 2, 1);
        push(&mut r, 0.0, meta(Regime::Emergency, 0.5));
        push(&mut r, 1.0, meta(Regime::Nominal, 9.0));
        assert_eq!(r.priority_of(0), Some(1.0));
        r.update_priorities(&[0, 1], &[10.0, 0.1]);
        let p0 = (10.0f64 + 1e-6).powf(0.6) * 1.5 * 1.5;
        assert!((r.priority_of(0).unwrap() - p0).abs() < 1e-9);
        assert!((r.priority_of(1).unwrap() - (0.1f64 + 1e-6).powf(0.6)).abs() < 1e-6);
        push(&mut r, 2.0, meta(Regime::Nominal, 9.0));
        assert!(
            (r.priority_of(2).unwrap() - p0).abs() < 1e-9,
            "new transition at the max priority"
        );
    }

    #[test]
    fn importance_weights_are_normalised_by_the_batch_maximum() {
        let mut r = Replay::new(ReplayKind::ModeAware, &params(), 4, 2, 1);
        push(&mut r, 0.0, meta(Regime::Nominal, 9.0));
        push(&mut r, 1.0, meta(Regime::Nominal, 9.0));
        r.update_priorities(&[0, 1], &[1.0, 15.0]);
        let (p0, p1) = (r.priority_of(0).unwrap(), r.priority_of(1).unwrap());
        let total = p0 + p1;
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut b = Batch::default();
        // Sample until both slots appear in one batch.
        loop {
            r.sample(8, 0.5, &mut rng, &mut b);
            if b.indices.contains(&0) && b.indices.contains(&1) {
                break;
            }
        }
        let w = |p: f64| (2.0 * p / total).powf(-0.5);
        let (w0, w1) = (w(p0), w(p1));
        for (k, &i) in b.indices.iter().enumerate() {
            let want = if i == 0 {
                w0 / w0.max(w1)
            } else {
                w1 / w0.max(w1)
            };
            assert!((f64::from(b.weights[k]) - want).abs() < 1e-6);
        }
        assert!(b.weights.contains(&1.0));
    }

    #[test]
    fn capacity_wraps_around_overwriting_the_oldest() {
        for kind in [ReplayKind::Uniform, ReplayKind::ModeAware] {
            let mut r = Replay::new(kind, &params(), 3, 2, 1);
            for k in 0..5 {
                push(&mut r, k as f32, meta(Regime::Nominal, 9.0));
            }
            assert_eq!(r.len(), 3);
            let mut stored: Vec<f32> = (0..3).map(|i| r.reward(i)).collect();
            stored.sort_by(f32::total_cmp);
            assert_eq!(stored, vec![2.0, 3.0, 4.0]);
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            let mut b = Batch::default();
            r.sample(64, 1.0, &mut rng, &mut b);
            assert!(b.rewards.iter().all(|&x| x >= 2.0));
            assert_eq!(b.obs.len(), 64 * 2);
            assert!(b.indices.iter().all(|&i| i < 3));
        }
    }

    #[test]
    fn uniform_replay_has_unit_weights_and_covers_every_slot() {
        let mut r = Replay::new(ReplayKind::Uniform, &params(), 10, 2, 1);
        for k in 0..10 {
            push(&mut r, k as f32, meta(Regime::Emergency, 0.1));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut b = Batch::default();
        r.sample(1000, 0.4, &mut rng, &mut b);
        assert!(b.weights.iter().all(|&w| w == 1.0));
        let mut seen = [0; 10];
        b.indices.iter().for_each(|&i| seen[i] += 1);
        assert!(seen.iter().all(|&c| c > 60 && c < 140), "{seen:?}");
    }

    /// Sampled batches and then the next pushes and priority updates of a buffer and of its
    /// save → restore copy, compared field by field.
    fn assert_same_future(a: &mut Replay, b: &mut Replay) {
        let (mut ra, mut rb) = (ChaCha8Rng::seed_from_u64(11), ChaCha8Rng::seed_from_u64(11));
        for round in 0..5 {
            let (mut x, mut y) = (Batch::default(), Batch::default());
            a.sample(16, 0.5, &mut ra, &mut x);
            b.sample(16, 0.5, &mut rb, &mut y);
            assert_eq!(
                (&x.indices, &x.obs, &x.actions, &x.rewards, &x.dones),
                (&y.indices, &y.obs, &y.actions, &y.rewards, &y.dones),
                "round {round}"
            );
            assert_eq!(x.weights, y.weights, "round {round}");
            let td: Vec<f32> = x.indices.iter().map(|&i| i as f32 * 0.37 - 1.0).collect();
            a.update_priorities(&x.indices, &td);
            b.update_priorities(&y.indices, &td);
            push(a, 100.0 + round as f32, meta(Regime::Nominal, 4.0));
            push(b, 100.0 + round as f32, meta(Regime::Nominal, 4.0));
        }
        for i in 0..a.len() {
            assert_eq!(a.priority_of(i), b.priority_of(i), "slot {i}");
            assert_eq!(a.meta[i], b.meta[i], "slot {i}");
        }
    }

    #[test]
    fn save_and_restore_give_the_same_buffer_wrapped_or_not() {
        for (kind, pushes) in [
            (ReplayKind::ModeAware, 5),
            (ReplayKind::ModeAware, 13),
            (ReplayKind::Uniform, 13),
            (ReplayKind::ModeAware, 0),
        ] {
            let mut a = Replay::new(kind, &params(), 8, 2, 1);
            let regimes = [Regime::Emergency, Regime::Avoidance, Regime::Nominal];
            for k in 0..pushes {
                let m = ReplayMeta {
                    in_recommended: k % 2 == 0,
                    in_avoided: k % 5 == 0,
                    ..meta(regimes[k % 3], 0.5 + 0.3 * k as f64)
                };
                push(&mut a, k as f32, m);
            }
            if pushes > 0 {
                let mut rng = ChaCha8Rng::seed_from_u64(2);
                let mut x = Batch::default();
                a.sample(4, 0.4, &mut rng, &mut x);
                a.update_priorities(&x.indices, &[3.0, -0.5, 0.25, 7.0]);
            }
            let (tensors, state) = a.save().unwrap();
            assert_eq!((state.len, state.next), (pushes.min(8), pushes % 8));
            // Through a real safetensors file.
            let dir = tempfile::tempdir().unwrap();
            let f = dir.path().join("replay.safetensors");
            let mut b = Replay::new(kind, &params(), 8, 2, 1);
            if !tensors.is_empty() {
                candle_core::safetensors::save(&tensors, &f).unwrap();
                b.restore(
                    &candle_core::safetensors::load(&f, &Device::Cpu).unwrap(),
                    &state,
                )
                .unwrap();
            } else {
                b.restore(&tensors, &state).unwrap();
            }
            assert_eq!(
                (b.len(), b.next, b.max_priority),
                (a.len(), a.next, a.max_priority)
            );
            assert_eq!(
                (&b.obs, &b.next_obs, &b.actions, &b.rewards, &b.dones),
                (&a.obs, &a.next_obs, &a.actions, &a.rewards, &a.dones)
            );
            assert_same_future(&mut a, &mut b);
        }
    }

    #[test]
    fn restore_rejects_a_buffer_that_does_not_fit() {
        let mut a = Replay::new(ReplayKind::ModeAware, &params(), 8, 2, 1);
        for k in 0..3 {
            push(&mut a, k as f32, meta(Regime::Nominal, 3.0));
        }
        let (tensors, state) = a.save().unwrap();
        let err = |r: Result<(), LearnError>| r.unwrap_err().to_string();
        let mut uniform = Replay::new(ReplayKind::Uniform, &params(), 8, 2, 1);
        assert!(err(uniform.restore(&tensors, &state)).contains("ModeAware buffer"));
        let mut wide = Replay::new(ReplayKind::ModeAware, &params(), 8, 3, 1);
        assert!(err(wide.restore(&tensors, &state)).contains("replay.obs"));
        let mut small = Replay::new(ReplayKind::ModeAware, &params(), 2, 2, 1);
        assert!(err(small.restore(&tensors, &state)).contains("ring of 2"));
        let mut missing = tensors.clone();
        missing.remove("replay.priorities");
        let mut b = Replay::new(ReplayKind::ModeAware, &params(), 8, 2, 1);
        assert!(err(b.restore(&missing, &state)).contains("`replay.priorities` is missing"));
        let mut bad = tensors.clone();
        bad.insert(
            "replay.regime".into(),
            Tensor::from_slice(&[0u8, 7, 1], 3, &Device::Cpu).unwrap(),
        );
        assert!(err(b.restore(&bad, &state)).contains("regime code 7"));
        // A buffer of an older checkpoint (no risk tensor) is refused, naming why; a risk
        // outside [0, 1] is refused too.
        let mut old = tensors.clone();
        old.remove("replay.risk");
        assert!(err(b.restore(&old, &state)).contains("`replay.risk` is missing"));
        let mut bad = tensors.clone();
        bad.insert(
            "replay.risk".into(),
            Tensor::from_slice(&[0.0f64, 1.5, 0.0], 3, &Device::Cpu).unwrap(),
        );
        assert!(err(b.restore(&bad, &state)).contains("risk outside [0, 1]"));
    }
}
