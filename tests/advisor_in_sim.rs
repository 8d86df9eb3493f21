//! The shipped parameter files drive the simulator and the advisor together: every episode ends
//! in one of the four outcomes within T_max, the advisor's metadata is consistent with its own
//! sets, and the same seed replays the same advisor-only trajectory. The loop here steps the
//! simulator itself and lets the episode controller decide, as the learner node does; the
//! harness's `run_episode` must give the same episode.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    missing_docs,
    clippy::needless_range_loop
)]

use sarcoach_advisor::Advisor;
use sarcoach_core::{Action, ActionSpace, Point2};
use sarcoach_episode::controller::{Controller, Policy};
use sarcoach_episode::episode::run_episode;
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
    let mut ctl = Controller::new(&p.common, &p.learner, Policy::Advisor(space));
    let mut obs = env.reset(seed).unwrap();
    ctl.begin(seed, &obs);
    let (mut ret, mut path, mut avoided_picks) = (0.0, vec![obs.measurement.position], 0);
    loop {
        let advice = adv.advise(&obs.measurement, &obs.task_view());
        let action = ctl.decide(&obs, &advice).unwrap();
        assert_eq!(
            action,
            adv.reader().act(&advice, &obs.measurement, space),
            "the controller's advisor-only policy is the advisor's"
        );
        let meta = adv.reader().metadata(&advice, &obs.measurement, &action);
        avoided_picks += u32::from(meta.in_avoided);
        // The advisor-only policy never picks an avoided action when it has a choice.
        if let Action::Discrete(_) = action {
            assert!(!meta.in_avoided || advice.avoided.len() == 20);
        }
        let s = env.step(&action).unwrap();
        ret += s.reward;
        path.push(s.observation.measurement.position);
        ctl.follow(&s.observation, s.reward, s.terminated, true)
            .unwrap();
        if let Some(o) = s.info.outcome {
            assert!(s.observation.step <= p.common.mission.max_steps);
            assert_eq!(s.truncated, o == Outcome::Timeout);
            let e = ctl.end(o, ret);
            assert_eq!(
                (e.outcome, e.steps, &e.path),
                (o, s.observation.step, &path),
                "the controller's record is the episode stepped here"
            );
            assert_eq!(e.actions.in_avoided, avoided_picks);
            assert!(e.actions.emergency + e.actions.avoidance <= e.steps);
            let h = run_episode(&p, Policy::Advisor(space), seed).unwrap();
            assert_eq!(
                (
                    h.episode.outcome,
                    h.episode.steps,
                    &h.episode.path,
                    h.episode.actions
                ),
                (o, e.steps, &path, e.actions),
                "the harness flies the same episode"
            );
            assert!(
                (h.episode.ret - ret).abs() < 1e-9 * ret.abs().max(1.0),
                "return by terms {} vs summed per step {ret}",
                h.episode.ret
            );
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
