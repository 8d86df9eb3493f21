//! One advisor call (features, goal selection, regime, caps, both action sets) on states of a
//! real episode. Run: `cargo bench -p sarcoach-advisor --bench advisor`.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    missing_docs,
    clippy::needless_range_loop
)]

use criterion::{Criterion, criterion_group, criterion_main};
use sarcoach_advisor::Advisor;
use sarcoach_core::*;
use sarcoach_sim::*;
use std::hint::black_box;

/// Block `block` of the shipped parameter file `yaml` (params/*.yaml), typed as it stands: a
/// fixture read without the parameter loader, which sits above this crate.
fn shipped<T: serde::de::DeserializeOwned>(yaml: &str, block: &str) -> T {
    let v: serde_yaml_ng::Value = serde_yaml_ng::from_str(yaml).unwrap();
    serde_yaml_ng::from_value(v[block]["ros__parameters"].clone()).unwrap()
}

fn bench(c: &mut Criterion) {
    // The shipped parameters (params/*.yaml), multi-goal at ρ = 0.2.
    let mut sim: SimParams = shipped(include_str!("../../../params/simulator.yaml"), "simulator");
    sim.scenario.task = Task::MultiGoal;
    sim.world.obstacle_density = 0.2;
    let common: CommonParams = shipped(include_str!("../../../params/common.yaml"), "/**");
    let params: sarcoach_advisor::AdvisorParams =
        shipped(include_str!("../../../params/advisor.yaml"), "advisor");
    // Record the states of one advisor-only episode, then time the advisor over them.
    let mut env = Env::new(common.clone(), sim).unwrap();
    let mut advisor = Advisor::new(params, common).unwrap();
    let mut obs = env.reset(5).unwrap();
    let mut states = vec![obs.clone()];
    loop {
        let adv = advisor.advise(&obs.measurement, &obs.task_view());
        let s = env
            .step(
                &advisor
                    .reader()
                    .act(&adv, &obs.measurement, ActionSpace::Continuous),
            )
            .unwrap();
        obs = s.observation;
        states.push(obs.clone());
        if s.terminated || s.truncated {
            break;
        }
    }
    let mut k = 0;
    c.bench_function("advisor/advise", |b| {
        b.iter(|| {
            k = (k + 1) % states.len();
            let o = &states[k];
            black_box(advisor.advise(black_box(&o.measurement), &o.task_view()))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
