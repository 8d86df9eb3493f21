//! The shipped parameter files drive the simulator and the advisor together: every episode ends
//! in one of the four outcomes within T_max, the advisor's metadata is consistent with its own
//! sets, and the same seed replays the same advisor-only trajectory.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs, clippy::needless_range_loop)]

use sarcoach_advisor::Advisor;
use sarcoach_core::{Action, ActionSpace, Point2};
use sarcoach_sim::{Env, Outcome, Task};
use std::path::Path;

fn params(task: Task) -> sarcoach_config::Params {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../params");
    let mut p = sarcoach_config::load(&sarcoach_config::default_files(&dir)).unwrap();
    p.simulator.scenario.task = task;
    p
}

fn episode(task: Task, space: ActionSpace, seed: u64) -> (Outcome, u32, f64, Vec<Point2<f64>>) {
    let p = params(task);
    let mut env = Env::new(p.common.clone(), p.simulator.clone()).unwrap();
    let mut adv = Advisor::new(p.advisor.clone(), p.common.clone()).unwrap();
    let mut obs = env.reset(seed).unwrap();
    let (mut ret, mut path) = (0.0, vec![obs.measurement.position]);
    loop {
        let advice = adv.advise(&obs.measurement, &obs.task_view());
        let action = adv.act(&advice, &obs.measurement, space);
        let meta = adv.metadata(&advice, &obs.measurement, &action);
        // The advisor-only policy never picks an avoided action when it has a choice.
        if let Action::Discrete(_) = action {
            assert!(!meta.in_avoided || advice.avoided.len() == 20);
        }
        let s = env.step(&action).unwrap();
        ret += s.reward;
        path.push(s.observation.measurement.position);
        if let Some(o) = s.info.outcome {
            assert!(s.observation.step <= p.common.mission.max_steps);
            assert_eq!(s.truncated, o == Outcome::Timeout);
            return (o, s.observation.step, ret, path);
        }
        obs = s.observation;
    }
}

#[test]
fn advisor_only_episodes_end_and_replay_exactly() {
    for task in [Task::MultiGoal, Task::MovingTarget] {
        for space in [ActionSpace::Discrete, ActionSpace::Continuous] {
            for seed in 0..3 {
                let a = episode(task, space, seed);
                let b = episode(task, space, seed);
                assert_eq!(a, b, "{task:?} {space:?} seed {seed}");
            }
        }
    }
}
