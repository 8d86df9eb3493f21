//! What replay costs per training step beside the update, at a small and at the full buffer
//! (`replay_capacity` 1 M transitions, Table I): one push, one batch of 256 drawn, its priorities
//! refreshed — uniform (DQN, SAC) and mode-aware prioritised (eq. 14: a sum tree over the whole
//! buffer). The observation is the project's (42 values), the action SAC's (2).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sarcoach_advisor::{Regime, ReplayMeta};
use sarcoach_learn::replay::{Batch, Replay, ReplayKind, Transition};

const OBS: usize = 42;
const ACT: usize = 2;

/// Block `block` of the shipped parameter file `yaml` (params/*.yaml), typed as it stands: a
/// fixture read without the parameter loader, which sits above this crate.
fn shipped<T: serde::de::DeserializeOwned>(yaml: &str, block: &str) -> T {
    let v: serde_yaml_ng::Value = serde_yaml_ng::from_str(yaml).unwrap();
    serde_yaml_ng::from_value(v[block]["ros__parameters"].clone()).unwrap()
}

fn filled(kind: ReplayKind, n: usize, rng: &mut ChaCha8Rng) -> Replay {
    let p: sarcoach_learn::LearnerParams =
        shipped(include_str!("../../../params/learner.yaml"), "learner");
    let mut r = Replay::new(kind, &p.replay, p.training.replay_capacity, OBS, ACT);
    let obs: Vec<f32> = (0..OBS).map(|_| rng.random()).collect();
    let next: Vec<f32> = (0..OBS).map(|_| rng.random()).collect();
    let mut td = vec![0.0f32; 1];
    for i in 0..n {
        r.push(&transition(&obs, &next, rng));
        // Priorities spread as training spreads them.
        td[0] = rng.random::<f32>() * 10.0;
        r.update_priorities(&[i], &td);
    }
    r
}

fn transition<'a>(obs: &'a [f32], next: &'a [f32], rng: &mut ChaCha8Rng) -> Transition<'a> {
    Transition {
        obs,
        action: &[0.5, -0.25],
        reward: rng.random(),
        next_obs: next,
        done: false,
        meta: ReplayMeta {
            regime: [Regime::Emergency, Regime::Avoidance, Regime::Nominal][rng.random_range(0..3)],
            d_min: rng.random_range(0.0..10.0),
            risk: rng.random(),
            in_recommended: rng.random(),
            in_avoided: rng.random(),
        },
    }
}

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let obs: Vec<f32> = (0..OBS).map(|_| rng.random()).collect();
    let next: Vec<f32> = (0..OBS).map(|_| rng.random()).collect();
    for (kind, name) in [
        (ReplayKind::Uniform, "uniform"),
        (ReplayKind::ModeAware, "mode_aware"),
    ] {
        for (n, size) in [(10_000, "10k"), (1_000_000, "1M")] {
            let mut r = filled(kind, n, &mut rng);
            let mut b = Batch::default();
            let td: Vec<f32> = (0..256).map(|_| rng.random::<f32>() * 10.0).collect();
            c.bench_function(&format!("replay_step_{name}_{size}"), |bch| {
                bch.iter_batched_ref(
                    || ChaCha8Rng::seed_from_u64(7),
                    |g| {
                        r.push(&transition(&obs, &next, g));
                        r.sample(256, 0.6, g, &mut b);
                        r.update_priorities(&b.indices.clone(), &td);
                    },
                    BatchSize::SmallInput,
                )
            });
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
