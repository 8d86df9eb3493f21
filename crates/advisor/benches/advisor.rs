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

fn bench(c: &mut Criterion) {
    // The shipped parameters (params/*.yaml), multi-goal at ρ = 0.2.
    let dir = sarcoach_config::source_dir();
    let mut p = sarcoach_config::load(&sarcoach_config::default_files(&dir)).unwrap();
    p.simulator.scenario.task = Task::MultiGoal;
    p.simulator.world.obstacle_density = 0.2;
    let (common, params, sim) = (p.common, p.advisor, p.simulator);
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
