//! Where a training step's time goes: one learner stepping through real moving-target episodes,
//! each part of every step timed apart — the advisor, the decision (observation vector, the
//! learner's action and, for the coached methods, the arbitration of eq. 10 and the replay
//! metadata), the environment step, and the learning step's parts as the learner reports them
//! (store the transition, draw a minibatch, the network update, set the minibatch's priorities)
//! — with the replay buffer already holding 10 k and 1 M transitions, for the unadvised and the
//! coached learner of each algorithm in the same run. Then one checkpoint of the whole learner
//! (networks, optimisers, replay buffer) to a temporary directory.
//!
//! Run: `RAYON_NUM_THREADS=1 cargo bench -p sarcoach-episode --bench step_profile`
//! (`-- --steps N` for N timed steps per cell, `-- --fills 10000` for other buffer sizes).
//! Prints a markdown table: means per step in µs (means, not medians: DQN updates every fourth
//! step, so a part's cost is its mean), `reset` the episode resets spread over the steps.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use sarcoach_advisor::{AdviceReader, Advisor};
use sarcoach_episode::episode::{Method, new_agent, observe};
use sarcoach_learn::{Agent, Guide, StepPart};
use sarcoach_sim::{Env, Observation, Task};
use std::time::{Duration, Instant};

const PARTS: [&str; 9] = [
    "advisor",
    "decide",
    "env",
    "reset",
    "push",
    "sample",
    "update",
    "priorities",
    "total",
];
/// Where `update` and `total` are in [`PARTS`].
const UPDATE: usize = 6;
const TOTAL: usize = 8;

/// One transition of a real episode, kept to fill the buffer.
struct Stored {
    o: Vec<f32>,
    decision: sarcoach_learn::Decision,
    reward: f64,
    o2: Vec<f32>,
    terminated: bool,
    meta: sarcoach_advisor::ReplayMeta,
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let steps: usize = value("--steps").map_or(200, |s| s.parse().expect("--steps N"));
    let fills: Vec<usize> = value("--fills").map_or(vec![10_000, 1_000_000], |s| {
        s.split(',')
            .map(|x| x.parse().expect("--fills N,M"))
            .collect()
    });
    let dir = sarcoach_config::source_dir();
    let mut params = sarcoach_config::load(&sarcoach_config::default_files(&dir)).unwrap();
    params.simulator.scenario.task = Task::MovingTarget;
    println!(
        "| method | stored | {} | non-update share | checkpoint (s) |",
        PARTS.join(" | ")
    );
    println!("|---|---:|{}---:|---:|", "---:|".repeat(PARTS.len()));
    let mut totals = std::collections::HashMap::new();
    for &fill in &fills {
        for method in [Method::Sac, Method::Hsac, Method::Dqn, Method::Hdqn] {
            let row = profile(&params, method, fill, steps);
            totals.insert((method.name(), fill), row[TOTAL]);
            let share = (row[TOTAL] - row[UPDATE]) / row[TOTAL];
            let ck = checkpoint_seconds(&params, method, fill);
            println!(
                "| {} | {fill} | {} | {:.1} % | {ck:.2} |",
                method.name(),
                row.iter()
                    .map(|x| format!("{x:.1}"))
                    .collect::<Vec<_>>()
                    .join(" | "),
                100.0 * share
            );
        }
    }
    for &fill in &fills {
        for (coached, plain) in [("hsac", "sac"), ("hdqn", "dqn")] {
            println!(
                "{coached} / {plain} step at {fill} stored: {:.2}",
                totals[&(coached, fill)] / totals[&(plain, fill)]
            );
        }
    }
}

/// A learner of `method` whose updates start once `fill` transitions are stored.
fn learner(params: &sarcoach_config::Params, method: Method, fill: usize) -> Agent {
    let mut learner = params.learner.clone();
    learner.dqn.schedule.learning_starts = fill as u64;
    learner.sac.schedule.learning_starts = fill as u64;
    new_agent(&params.common, &learner, method, 1)
        .unwrap()
        .expect("a learning method")
}

/// The agent's buffer filled to `fill` with the transitions of real episodes (a few thousand,
/// repeated).
fn fill_buffer(params: &sarcoach_config::Params, agent: &mut Agent, fill: usize) {
    let mut pool: Vec<Stored> = Vec::new();
    run(params, agent, 4096.min(fill), |s, agent| {
        agent
            .observe(&s.o, &s.decision, s.reward, &s.o2, s.terminated, s.meta)
            .unwrap();
        pool.push(s);
    });
    for k in pool.len()..fill {
        let s = &pool[k % pool.len()];
        agent
            .observe(&s.o, &s.decision, s.reward, &s.o2, s.terminated, s.meta)
            .unwrap();
    }
}

/// Steps `agent` through episodes for `n` steps, handing each step's transition to `learn`.
fn run(
    params: &sarcoach_config::Params,
    agent: &mut Agent,
    n: usize,
    mut learn: impl FnMut(Stored, &mut Agent),
) {
    let reader = AdviceReader::new(&params.common);
    let mut env = Env::new(params.common.clone(), params.simulator.clone()).unwrap();
    let mut advisor = Advisor::new(params.advisor.clone(), params.common.clone()).unwrap();
    let mut episode = 0u64;
    let mut obs: Observation = env.reset(episode).unwrap();
    let (mut o, mut o2) = (Vec::new(), Vec::new());
    observe(&obs, &params.common, &params.learner, &mut o);
    for _ in 0..n {
        let advice = advisor.advise(&obs.measurement, &obs.task_view());
        let guide = Guide {
            advice: &advice,
            reader: &reader,
            measurement: &obs.measurement,
        };
        let decision = agent.act(&o, Some(guide), true).unwrap();
        let meta = reader.metadata(&advice, &obs.measurement, &decision.action);
        let step = env.step(&decision.action).unwrap();
        observe(&step.observation, &params.common, &params.learner, &mut o2);
        let end = step.info.outcome.is_some();
        learn(
            Stored {
                o: o.clone(),
                decision,
                reward: step.reward,
                o2: o2.clone(),
                terminated: step.terminated,
                meta,
            },
            agent,
        );
        obs = step.observation;
        std::mem::swap(&mut o, &mut o2);
        if end {
            episode += 1;
            obs = env.reset(episode).unwrap();
            advisor.reset();
            observe(&obs, &params.common, &params.learner, &mut o);
        }
    }
}

/// Means over `steps` timed steps of each part of [`PARTS`], µs.
fn profile(
    params: &sarcoach_config::Params,
    method: Method,
    fill: usize,
    steps: usize,
) -> [f64; PARTS.len()] {
    let mut agent = learner(params, method, fill);
    fill_buffer(params, &mut agent, fill);
    let reader = AdviceReader::new(&params.common);
    let mut env = Env::new(params.common.clone(), params.simulator.clone()).unwrap();
    let mut advisor = Advisor::new(params.advisor.clone(), params.common.clone()).unwrap();
    let mut sums = [Duration::ZERO; PARTS.len()];
    let mut episode = 1_000u64;
    let mut obs = env.reset(episode).unwrap();
    let (mut o, mut o2) = (Vec::new(), Vec::new());
    observe(&obs, &params.common, &params.learner, &mut o);
    for _ in 0..steps {
        let t0 = Instant::now();
        let advice = advisor.advise(&obs.measurement, &obs.task_view());
        let t1 = Instant::now();
        let guide = Guide {
            advice: &advice,
            reader: &reader,
            measurement: &obs.measurement,
        };
        let decision = agent.act(&o, Some(guide), true).unwrap();
        let meta = reader.metadata(&advice, &obs.measurement, &decision.action);
        let t2 = Instant::now();
        let step = env.step(&decision.action).unwrap();
        observe(&step.observation, &params.common, &params.learner, &mut o2);
        let t3 = Instant::now();
        let mut marks = [t3; 4];
        agent
            .observe_marked(
                &o,
                &decision,
                step.reward,
                &o2,
                step.terminated,
                meta,
                |part| {
                    let k = match part {
                        StepPart::Push => 0,
                        StepPart::Sample => 1,
                        StepPart::Update => 2,
                        StepPart::Priorities => 3,
                    };
                    marks[k] = Instant::now();
                },
            )
            .unwrap();
        let t4 = Instant::now();
        obs = step.observation;
        std::mem::swap(&mut o, &mut o2);
        if step.info.outcome.is_some() {
            episode += 1;
            obs = env.reset(episode).unwrap();
            advisor.reset();
            observe(&obs, &params.common, &params.learner, &mut o);
        }
        let t5 = Instant::now();
        // A part that did not run this step (no update due) ends where it began.
        let ends = [t1, t2, t3, t5, marks[0], marks[1], marks[2], marks[3]];
        let starts = [t0, t1, t2, t4, t3, marks[0], marks[1], marks[2]];
        for k in 0..ends.len() {
            sums[k] += ends[k].saturating_duration_since(starts[k]);
        }
        sums[TOTAL] += t5 - t0;
    }
    sums.map(|d| d.as_secs_f64() * 1e6 / steps as f64)
}

/// Seconds to write a checkpoint of a learner of `method` holding `fill` transitions.
fn checkpoint_seconds(params: &sarcoach_config::Params, method: Method, fill: usize) -> f64 {
    let mut agent = learner(params, method, fill + 1);
    fill_buffer(params, &mut agent, fill);
    let dir = tempfile::tempdir().unwrap();
    let t = Instant::now();
    sarcoach_episode::checkpoint::save(dir.path(), &agent, method, 1, 0, params).unwrap();
    t.elapsed().as_secs_f64()
}
