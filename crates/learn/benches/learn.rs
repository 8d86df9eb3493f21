//! One DQN update and one SAC update at batch 256 on the paper's networks (2×256 ReLU), and
//! single-observation inference, on one thread. Compare with Stable-Baselines3 on the same
//! workload (docs/performance.md).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sarcoach_learn::LearnerParams;
use sarcoach_learn::dqn::Dqn;
use sarcoach_learn::replay::Batch;
use sarcoach_learn::sac::Sac;

/// The Stable-Baselines3 anchor's observation size (docs/performance.md); ours is 42.
const OBS: usize = 44;

/// Block `block` of the shipped parameter file `yaml` (params/*.yaml), typed as it stands: a
/// fixture read without the parameter loader, which sits above this crate.
fn shipped<T: serde::de::DeserializeOwned>(yaml: &str, block: &str) -> T {
    let v: serde_yaml_ng::Value = serde_yaml_ng::from_str(yaml).unwrap();
    serde_yaml_ng::from_value(v[block]["ros__parameters"].clone()).unwrap()
}

fn params() -> LearnerParams {
    shipped(include_str!("../../../params/learner.yaml"), "learner")
}

fn batch(n: usize, act_dim: usize, discrete: bool, rng: &mut ChaCha8Rng) -> Batch {
    let mut b = Batch::default();
    for i in 0..n {
        b.indices.push(i);
        b.obs.extend((0..OBS).map(|_| rng.random::<f32>()));
        b.next_obs.extend((0..OBS).map(|_| rng.random::<f32>()));
        if discrete {
            b.actions.push(rng.random_range(0..20) as f32);
        } else {
            b.actions
                .extend((0..act_dim).map(|_| rng.random_range(-1.0..1.0f32)));
        }
        b.rewards.push(rng.random_range(-1.0..1.0));
        b.dones.push(0.0);
        b.weights.push(1.0);
    }
    b
}

fn bench(c: &mut Criterion) {
    // The machine's ceiling for these updates: one 256×256 by 256×256 f32 product as the
    // networks compute it (`x.matmul(w^T)`), 2·256³ = 33.6 MFLOP (docs/performance.md).
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let m = |rng: &mut ChaCha8Rng| {
        let v: Vec<f32> = (0..256 * 256).map(|_| rng.random::<f32>() - 0.5).collect();
        candle_core::Tensor::from_vec(v, (256, 256), &candle_core::Device::Cpu).unwrap()
    };
    let (x, w) = (m(&mut rng), m(&mut rng));
    c.bench_function("gemm_256x256x256", |bch| {
        bch.iter(|| x.matmul(&w.t().unwrap()).unwrap())
    });
    let p = params();
    let n = p.training.batch_size;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut dqn = Dqn::new(OBS, 20, &p, &mut rng).unwrap();
    let b = batch(n, 1, true, &mut rng);
    c.bench_function("dqn_update_b256", |bch| {
        bch.iter(|| dqn.update(&b, 0).unwrap())
    });
    let mut sac = Sac::new(OBS, &p, &mut rng).unwrap();
    let b = batch(n, 2, false, &mut rng);
    c.bench_function("sac_update_b256", |bch| {
        bch.iter(|| sac.update(&b, 0, None, &mut rng).unwrap())
    });
    let obs: Vec<f32> = (0..OBS).map(|_| rng.random()).collect();
    let mut sc = [Vec::new(), Vec::new()];
    c.bench_function("dqn_predict_1", |bch| {
        bch.iter(|| dqn.q_values(&obs, &mut sc).unwrap())
    });
    c.bench_function("sac_predict_1", |bch| {
        bch.iter(|| sac.act(&obs, true, &mut rng, &mut sc).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
