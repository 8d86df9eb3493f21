//! The learner-controller node's work, apart from its process wiring (`src/main.rs`):
//! [`Stepper`] turns one complete step's messages into the command that answers it — the
//! observation rebuilt with the core's own functions, the reward and `terminated` taken from
//! `mission` (the mission decides them, in the simulator or in `sarcoach-mission`), the episode
//! controller ([`sarcoach_episode::controller`]) deciding and learning — and [`control_loop`]
//! feeds it from the node's subscriptions. The stepper needs no DDS: its tests drive it with the
//! messages an in-process simulator and advisor would publish.

use anyhow::{Context, Result};
use sarcoach_config::LearnerSide;
use sarcoach_core::{Action, ContinuousAction};
use sarcoach_episode::checkpoint::EpisodeLine;
use sarcoach_episode::controller::{Controller, Place, Policy};
use sarcoach_learn::Agent;
use sarcoach_msgs as msg;
use sarcoach_ros::assemble::{StepInputs, StepMsgs, Topic};
use sarcoach_ros::convert;
use sarcoach_ros::dds::{RosNode, Writer};
use sarcoach_ros::logline::Throttle;
use sarcoach_ros::settings::{Mode, Shared};
use sarcoach_ros::steps::{StepEvent, StepLoop};
use sarcoach_ros::sync::Key;
use std::time::{Duration, Instant};

/// The topics a learner's step is made of.
pub const INPUTS: [Topic; 5] = [
    Topic::Scan,
    Topic::Odom,
    Topic::Battery,
    Topic::Mission,
    Topic::Advice,
];

/// Timing of the control loop, for the graph benchmark.
#[derive(Default)]
pub struct Timing {
    /// When the last command was published.
    sent: Option<Instant>,
    /// Command → next complete step, µs.
    latencies_us: Vec<f64>,
    first: Option<Instant>,
    last: Option<Instant>,
    steps: u64,
    /// Consecutive steps seen (transitions), learned from or not.
    transitions: u64,
    /// Transitions not learned from: the vehicle executed another command than ours.
    not_ours: u64,
}

impl Timing {
    fn percentile(sorted: &[f64], q: f64) -> f64 {
        if sorted.is_empty() {
            return f64::NAN;
        }
        sorted[((sorted.len() - 1) as f64 * q).round() as usize]
    }

    /// A complete step arrived now.
    fn arrived(&mut self) {
        if let Some(t) = self.sent.take() {
            self.latencies_us.push(t.elapsed().as_secs_f64() * 1e6);
        }
        let now = Instant::now();
        self.first.get_or_insert(now);
        self.last = Some(now);
        self.steps += 1;
    }

    /// The figures (JSON): steps per second and the latency from publishing a command to holding
    /// every message of the next step.
    pub fn report(&mut self) -> serde_json::Value {
        self.latencies_us.sort_by(f64::total_cmp);
        // From the first complete step to the last: steps per second of the loop itself.
        let secs = match (self.first, self.last) {
            (Some(f), Some(l)) => (l - f).as_secs_f64(),
            _ => 0.0,
        };
        serde_json::json!({
            "steps": self.steps,
            "seconds": secs,
            "steps_per_second": if secs > 0.0 { self.steps.saturating_sub(1) as f64 / secs } else { 0.0 },
            "latency_us_p50": Self::percentile(&self.latencies_us, 0.5),
            "latency_us_p99": Self::percentile(&self.latencies_us, 0.99),
            "latency_samples": self.latencies_us.len(),
            "transitions": self.transitions,
            "steps_not_ours": self.not_ours,
        })
    }
}

/// Saves the learner after a number of episodes (the node's `--save`, or nothing).
pub type Save<'a> = &'a dyn Fn(&Agent, u64) -> Result<()>;

/// What answers one step.
#[derive(Debug)]
pub struct Answer {
    /// The command, stamped like the step's scan.
    pub cmd: msg::TwistStamped,
    /// The episode's line when the step ended it (the command then acknowledges the end).
    pub line: Option<EpisodeLine>,
}

/// One complete step's messages in, one command out (see the module docs).
pub struct Stepper<'a> {
    params: &'a LearnerSide,
    ctl: Controller<'a>,
    unobserved_range_m: f64,
    save_every: u64,
    save: Save<'a>,
    /// Episodes before this run (of a loaded checkpoint).
    done: u64,
    /// Episodes finished in this run.
    finished: u64,
    /// The last command published.
    last: Option<msg::TwistStamped>,
    timing: Timing,
    not_ours: Throttle,
    gap_warned: bool,
}

impl<'a> Stepper<'a> {
    /// A stepper of `policy` (it needs none of the advisor's parameters: the advice carries what
    /// the advisor-only policy, the avoided-set test and the replay metadata need, §A8). `save`
    /// runs every `save_every` finished episodes (0: never here), told `done` + the episodes
    /// finished.
    pub fn new(
        params: &'a LearnerSide,
        policy: Policy<'a>,
        shared: &Shared,
        save_every: u64,
        done: u64,
        save: Save<'a>,
    ) -> Result<Self> {
        Ok(Stepper {
            params,
            ctl: Controller::new(&params.common, &params.learner, policy),
            unobserved_range_m: shared.unobserved_range_m,
            save_every,
            save,
            done,
            finished: 0,
            last: None,
            timing: Timing::default(),
            not_ours: Throttle::new(Duration::from_secs_f64(shared.log_every_s)),
            gap_warned: false,
        })
    }

    /// Episodes finished in this run.
    pub fn finished(&self) -> u64 {
        self.finished
    }

    /// The control loop's timing.
    pub fn timing(&mut self) -> &mut Timing {
        &mut self.timing
    }

    /// The command answering the complete step `m` (with its scan `s`, odometry `od`, battery `b`,
    /// advice `a`, placed by `place`).
    pub fn step(
        &mut self,
        s: &msg::LaserScan,
        od: &msg::Odometry,
        b: &msg::BatteryState,
        m: &msg::MissionState,
        a: &msg::Advice,
        place: &sarcoach_ros::tf::Placement,
    ) -> Result<Answer> {
        self.timing.arrived();
        let (params, uav) = (self.params, &self.params.common.uav);
        let obs =
            convert::observation_from(s, od, b, m, &params.common, self.unobserved_range_m, place)
                .with_context(|| format!("episode {}, step {}", m.episode, m.step))?;
        let adv = convert::advice_from_msg(a, uav)
            .with_context(|| format!("advice of episode {}, step {}", m.episode, m.step))?;
        let judged = convert::step_result_from(m)
            .with_context(|| format!("mission of episode {}, step {}", m.episode, m.step))?;
        let episode = u64::from(m.episode);
        match self.ctl.place(episode, obs.step) {
            Place::Next => {
                // The transition is ours only if the vehicle executed our command for the
                // previous step: not a hold, not an older command (realtime), not
                // another publisher's.
                self.timing.transitions += 1;
                let ours = self.last.as_ref().is_some_and(|c| {
                    !m.held && m.executed_stamp == c.header.stamp && m.executed == c.twist
                });
                if !ours {
                    self.timing.not_ours += 1;
                    if let Some(more) = self.not_ours.line() {
                        let what = if m.held {
                            "held position".to_string()
                        } else {
                            format!(
                                "executed the command stamped {}.{:09} s",
                                m.executed_stamp.sec, m.executed_stamp.nanosec
                            )
                        };
                        tracing::warn!(
                            "episode {}, step {}: the vehicle {what}, not our command for step {}; not learned from{more}",
                            m.episode,
                            obs.step,
                            obs.step - 1
                        );
                    }
                }
                self.ctl
                    .follow(&obs, judged.reward, judged.terminated, ours)
                    .with_context(|| format!("episode {}", m.episode))?;
            }
            Place::Later => {
                // Realtime: the simulator stepped without waiting for us. The actions between were
                // not all ours, so there is no transition to learn from; go on from here.
                if !self.gap_warned {
                    let before = self.ctl.held().map_or(0, |(_, s)| s);
                    tracing::warn!(
                        "episode {}: step {} followed step {before}; steps taken without a command of ours are not learned from (logged once)",
                        m.episode,
                        obs.step
                    );
                    self.gap_warned = true;
                }
                self.ctl.skip(&obs);
            }
            Place::Other => {
                if obs.step != 0 {
                    tracing::warn!("joined episode {} at step {}", m.episode, obs.step);
                }
                self.ctl.begin(episode, &obs);
            }
        }
        let (action, line) = match judged.outcome {
            Some(outcome) => {
                let line = EpisodeLine::of(episode, &self.ctl.end(outcome, judged.episode_return));
                self.finished += 1;
                // Acknowledge the terminal step: the simulator starts the next episode.
                (
                    Action::Continuous(ContinuousAction {
                        speed_mps: 0.0,
                        yaw_change_rad: 0.0,
                    }),
                    Some(line),
                )
            }
            None => (self.ctl.decide(&obs, &adv)?, None),
        };
        let cmd = convert::cmd_msg(s.header.stamp, &action, obs.measurement.heading, uav);
        self.last = Some(cmd.clone());
        Ok(Answer { cmd, line })
    }

    /// Saves the learner if the episodes finished make a multiple of the checkpoint period (call
    /// it once the episode's line is written).
    pub fn save_if_due(&mut self) -> Result<()> {
        if self.save_every > 0 && self.finished.is_multiple_of(self.save_every) {
            self.ctl.checkpoint(self.done + self.finished, self.save)?;
        }
        Ok(())
    }

    /// The command for step `k`, whose vehicle input `t` went quiet: hold rather than act on old
    /// data.
    pub fn stale(&mut self, k: Key, t: Topic) -> msg::TwistStamped {
        if let Some(more) = self.not_ours.line() {
            tracing::warn!(
                "step at {}.{:09} s: no {} within graph.stale_after_ms; holding position{more}",
                k.0,
                k.1,
                t.name()
            );
        }
        let hold = convert::hold_msg(msg::Time {
            sec: k.0,
            nanosec: k.1,
        });
        self.last = Some(hold.clone());
        hold
    }

    /// The command for a repeated step: the last one again.
    pub fn repeat(&self) -> Option<&msg::TwistStamped> {
        self.last.as_ref()
    }

    /// The command just answering a step went out now (for the latency figures).
    pub fn sent(&mut self) {
        self.timing.sent = Some(Instant::now());
    }
}

/// Feeds `stepper` from `inputs` and publishes its commands on `cmd_pub` until a stop is asked,
/// the simulator (the `mission` writer) leaves, or `shared.episodes` episodes are done; the
/// episodes finished. Each episode's line goes to stdout and to `episodes_out`.
pub async fn control_loop(
    stepper: &mut Stepper<'_>,
    node: &mut RosNode,
    inputs: &StepInputs,
    cmd_pub: &mut Writer<msg::TwistStamped>,
    shared: &Shared,
    stop: &std::sync::atomic::AtomicBool,
    episodes_out: Option<&std::path::Path>,
) -> Result<u64> {
    let episodes = shared.episodes;
    let time_step = stepper.params.common.uav.time_step_s;
    let mut steps =
        StepLoop::new(inputs, &INPUTS, shared, time_step).watching(Topic::Mission, shared);
    while let Some(event) = steps.next(node, stop).await {
        let step: Box<StepMsgs> = match event {
            StepEvent::Left => {
                // The simulator left (its mission writer is gone): the run is over.
                let finished = stepper.finished();
                if shared.mode == Mode::Lockstep && episodes > 0 && finished < episodes {
                    anyhow::bail!("the simulator left after {finished} of {episodes} episodes");
                }
                tracing::info!("the simulator left; stopping after {finished} episodes");
                break;
            }
            StepEvent::Stale(k, t) => {
                node.publish(cmd_pub, stepper.stale(k, t));
                continue;
            }
            StepEvent::Repeat(_) => {
                if let Some(c) = stepper.repeat() {
                    node.publish(cmd_pub, c.clone());
                }
                continue;
            }
            StepEvent::Extra(never) => match never {},
            StepEvent::Step(_, step) => step,
        };
        let (Some(s), Some(od), Some(b), Some(m), Some(a)) = (
            &step.scan,
            &step.odom,
            &step.battery,
            &step.mission,
            &step.advice,
        ) else {
            continue;
        };
        let answer = stepper.step(s, od, b, m, a, &step.place)?;
        node.publish(cmd_pub, answer.cmd.clone());
        let Some(line) = answer.line else {
            stepper.sent();
            continue;
        };
        println!("{line}");
        if let Some(out) = episodes_out {
            sarcoach_episode::checkpoint::append_line(out, &line)?;
        }
        stepper.save_if_due()?;
        if episodes > 0 && stepper.finished() >= episodes {
            // Give the acknowledgement time to leave before the writer goes away.
            tokio::time::sleep(Duration::from_millis(200)).await;
            break;
        }
    }
    Ok(stepper.finished())
}

/// The parameters a guided `method` (docs/design.md §L11, §L12) flies with: those saved beside
/// the policy in `load` (`guidance.json`); `None` for every other method. A guided method without
/// a policy to load is refused: its parameters come with its training (`sarcoach train`).
pub fn guidance_of(
    method: sarcoach_episode::episode::Method,
    load: Option<&std::path::Path>,
) -> Result<Option<sarcoach_learn::GuidanceParams>> {
    if !method.guided() {
        return Ok(None);
    }
    let dir = load.with_context(|| {
        format!(
            "graph.method {}: a guided learner flies a policy trained by sarcoach train (--load DIR, its parameters in guidance.json beside it), not a fresh one",
            method.name()
        )
    })?;
    Ok(Some(sarcoach_episode::checkpoint::read_guidance(dir)?))
}

/// The node's learner: none (advisor-only), one that acts and learns in place (lockstep, or not
/// learning), or an acting copy and the learner on its own thread (realtime learning, §G6).
pub struct Learning {
    method: sarcoach_episode::episode::Method,
    agent: Option<Agent>,
    threaded: Option<sarcoach_episode::threaded::Threaded>,
    /// Episodes of the checkpoint loaded (0: fresh).
    pub done: u64,
}

impl Learning {
    /// The learner of `method` for run seed `seed` (seeded as `sarcoach train` seeds it), from the
    /// checkpoint in `load` if given, executing its actions under `execution` (`None`: the
    /// method's own); `learning`: online updates on; `threaded`: learn on a thread of its own,
    /// where `save` runs for each checkpoint. A guided method (docs/design.md §L11, §L12) flies
    /// only a trained policy, with the parameters saved beside it ([`guidance_of`]).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        params: &LearnerSide,
        method: sarcoach_episode::episode::Method,
        execution: Option<sarcoach_learn::Execution>,
        seed: u64,
        load: Option<&std::path::Path>,
        learning: bool,
        threaded: bool,
        save: impl FnMut(&Agent, u64) -> Result<()> + Send + 'static,
    ) -> Result<Self> {
        use sarcoach_episode::episode::{acting_copy_seed, new_agent, training_agent_seed};
        if method == sarcoach_episode::episode::Method::Planner {
            anyhow::bail!(
                "graph.method planner: the full-map planner flies only in-process (sarcoach run / reproduce), where the world is known; the learner node sees only the vehicle's topics"
            );
        }
        let guidance = guidance_of(method, load)?;
        let mut agent = new_agent(
            &params.common,
            &params.learner,
            method,
            training_agent_seed(seed),
        )?;
        if let (Some(g), Some(a)) = (&guidance, agent.as_mut()) {
            a.set_guidance(g.clone())?;
        }
        let mut done = 0;
        if let (Some(dir), Some(a)) = (load, agent.as_mut()) {
            let meta = sarcoach_episode::checkpoint::load(dir, a, method)?;
            done = meta.episodes;
            tracing::info!(
                "loaded {} after {} episodes ({} updates) from {}",
                method.name(),
                meta.episodes,
                a.updates(),
                dir.display()
            );
        }
        if let Some(a) = agent.as_mut() {
            a.learning = learning;
            if let Some(x) = execution {
                a.execution = x;
            }
        }
        let mut on_thread = None;
        if let Some(learner) = agent.take_if(|_| threaded && learning) {
            let mut actor = new_agent(
                &params.common,
                &params.learner,
                method,
                acting_copy_seed(seed),
            )?
            .context("no acting copy")?;
            if let Some(g) = &guidance {
                actor.set_guidance(g.clone())?;
            }
            actor.apply_snapshot(&learner.snapshot())?;
            actor.learning = false;
            actor.execution = learner.execution;
            on_thread = Some(sarcoach_episode::threaded::Threaded::spawn(learner, save)?);
            agent = Some(actor);
            tracing::info!("realtime: learning on its own thread, acting with a policy snapshot");
        }
        Ok(Learning {
            method,
            agent,
            threaded: on_thread,
            done,
        })
    }

    /// The policy acting with it (`explore`: exploration on).
    pub fn policy(&mut self, explore: bool) -> Policy<'_> {
        match (self.agent.as_mut(), self.threaded.as_mut()) {
            (Some(actor), Some(learner)) => Policy::Threaded {
                actor,
                learner,
                explore,
            },
            (Some(agent), None) => Policy::Learner { agent, explore },
            (None, _) => Policy::Advisor(self.method.space(sarcoach_core::ActionSpace::Continuous)),
        }
    }

    /// The learner, once the learning thread (if any) has learned what it was sent.
    pub fn finish(self) -> Result<Option<Agent>> {
        match self.threaded {
            Some(th) => Ok(Some(th.finish()?)),
            None => Ok(self.agent),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sarcoach_config::Params;
    use sarcoach_episode::episode::{
        Method, Policy, new_agent, run_episode, training_agent_seed, world_seed,
    };
    use sarcoach_ros::rosargs::RosArgs;
    use sarcoach_ros::settings::{LearnerGraph, Loaded, load};
    use sarcoach_ros::tf::Placement;
    use sarcoach_sim::{Env, Task};

    /// The learner node's configuration and the harness's whole set (`task` set): the node loads
    /// the harness's `/**` and `learner` and nothing else.
    fn shipped(task: Task) -> (Loaded<LearnerGraph>, Params) {
        let dir = sarcoach_config::source_dir();
        let l: Loaded<LearnerGraph> = load("learner", &dir, &RosArgs::default()).unwrap();
        let mut full = sarcoach_config::load(&sarcoach_config::default_files(&dir)).unwrap();
        full.simulator.scenario.task = task;
        assert_eq!(l.params, full.learner_side());
        (l, full)
    }

    /// The stepper fed the messages the simulator and advisor nodes would publish (the
    /// simulator's `convert` functions, a full scan in `base_link`, identity frames; the advisor
    /// node's own `sarcoach_node_advisor::AdviceStepper`), its commands decoded as the simulator
    /// decodes them.
    fn fly_stepper(
        l: &Loaded<LearnerGraph>,
        full: &Params,
        method: Method,
        seed: u64,
        episodes: u64,
    ) -> Vec<EpisodeLine> {
        let p = &l.params;
        let mut agent =
            new_agent(&p.common, &p.learner, method, training_agent_seed(seed)).unwrap();
        guide(method, agent.as_mut());
        let policy = match agent.as_mut() {
            Some(agent) => Policy::Learner {
                agent,
                explore: true,
            },
            None => Policy::Advisor(method.space(sarcoach_core::ActionSpace::Continuous)),
        };
        let saves = std::cell::Cell::new(0);
        let save = |_: &Agent, _: u64| {
            saves.set(saves.get() + 1);
            Ok(())
        };
        let mut st = Stepper::new(p, policy, &l.graph.shared, 1, 0, &save).unwrap();
        let mut env = Env::new(p.common.clone(), full.simulator.clone()).unwrap();
        let sides = full.advisor_side();
        let mut adviser =
            sarcoach_node_advisor::AdviceStepper::new(&sides, &l.graph.shared).unwrap();
        let (dt, uav) = (p.common.uav.time_step_s, &p.common.uav);
        let (mut lines, mut k) = (Vec::new(), 0u64);
        for i in 0..episodes {
            let mut obs = env.reset(world_seed(seed, i)).unwrap();
            let (mut judged, mut ret, mut executed) = (None, 0.0, None::<msg::TwistStamped>);
            loop {
                let t = sarcoach_ros::frames::stamp(k, dt);
                let m = &obs.measurement;
                let yaw = env.yaw().unwrap();
                let s = convert::scan_msg(t, m, &p.common);
                let od = convert::odom_msg(t, &m.position, yaw, m.speed);
                let b = convert::battery_msg(t, m.battery);
                let ms = convert::mission_msg(
                    t,
                    i as u32,
                    &obs,
                    judged.as_ref(),
                    ret,
                    executed.as_ref(),
                );
                let place = Placement::default();
                let (a, _) = adviser.step(&s, &od, &b, &ms, &place).unwrap();
                let answer = st.step(&s, &od, &b, &ms, &a, &place).unwrap();
                assert_eq!(
                    answer.cmd.header.stamp, t,
                    "the command is stamped like the step it answers"
                );
                if let Some(line) = answer.line {
                    st.save_if_due().unwrap();
                    lines.push(line);
                    k += 1;
                    break;
                }
                let action = convert::action_from_cmd(&answer.cmd, yaw, uav).unwrap();
                let step = env.step(&action).unwrap();
                (judged, ret, executed) = (
                    Some(step.mission_step()),
                    env.mission().unwrap().episode_return(),
                    Some(answer.cmd),
                );
                obs = step.observation;
                k += 1;
            }
        }
        assert_eq!(
            saves.get(),
            if method.spec().is_some() { episodes } else { 0 },
            "one checkpoint per episode at save_every 1, none without a learner"
        );
        lines
    }

    /// Guidance parameters for a guided method's learner (values of no consequence here: both
    /// sides of a comparison get the same).
    fn guide(method: Method, agent: Option<&mut Agent>) {
        if let (true, Some(a)) = (method.guided(), agent) {
            let g = serde_json::from_str(
                r#"{"behaviour_cloning": {"q_scale": 2.5}, "residual": {"scale": 0.5}}"#,
            )
            .unwrap();
            a.set_guidance(g).unwrap();
        }
    }

    /// What the stepper does with the node's messages is what the in-process harness does: the
    /// same episodes (outcome, steps, return, updates and the bits of every position) for a
    /// learning DQN, a learning residual SAC on top of the advisor and the advisor alone, and it
    /// learns exactly as much.
    #[test]
    fn the_stepper_fed_the_nodes_messages_flies_the_harness_episodes() {
        let (mut l, mut full) = shipped(Task::MultiGoal);
        // Updates from the first steps on, so that the short episodes compared include learning.
        full.learner.dqn.schedule.learning_starts = 8;
        full.learner.sac.schedule.learning_starts = 8;
        // Small minibatches keep SAC's updates cheap: both sides learn with the same.
        full.learner.training.batch_size = 32;
        l.params = full.learner_side();
        for (method, episodes) in [
            (Method::Dqn, 3),
            (Method::SacResidual, 1),
            (Method::AdvisorOnly, 2),
        ] {
            let seed = 5;
            let mut agent = new_agent(
                &l.params.common,
                &l.params.learner,
                method,
                training_agent_seed(seed),
            )
            .unwrap();
            guide(method, agent.as_mut());
            let harness: Vec<EpisodeLine> = (0..episodes)
                .map(|i| {
                    let policy = match agent.as_mut() {
                        Some(agent) => Policy::Learner {
                            agent,
                            explore: true,
                        },
                        None => {
                            Policy::Advisor(method.space(sarcoach_core::ActionSpace::Continuous))
                        }
                    };
                    EpisodeLine::of(
                        i,
                        &run_episode(&full, policy, world_seed(seed, i))
                            .unwrap()
                            .episode,
                    )
                })
                .collect();
            let stepped = fly_stepper(&l, &full, method, seed, episodes);
            assert_eq!(stepped, harness, "{method:?}");
            if method != Method::AdvisorOnly {
                assert!(
                    harness.iter().map(|e| e.updates).sum::<u64>() > 0,
                    "the {method:?} learner learned during the episodes compared"
                );
            }
        }
    }

    /// A guided method flies only a policy trained with its parameters beside it.
    #[test]
    fn a_guided_method_needs_a_policy_with_its_parameters() {
        let e = guidance_of(Method::SacResidual, None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("guidance.json") && e.contains("sac-residual"),
            "{e}"
        );
        let d = std::env::temp_dir().join(format!("sarcoach-guided-{}", std::process::id()));
        let e = format!("{:#}", guidance_of(Method::SacBc, Some(&d)).unwrap_err());
        assert!(e.contains("guidance.json"), "{e}");
        assert_eq!(guidance_of(Method::Sac, None).unwrap(), None);
    }

    /// A step whose previous command the vehicle did not execute (it held position) is not
    /// learned from: the stepper's learner takes no transition for it.
    #[test]
    fn a_held_step_is_not_learned_from() {
        let (l, full) = shipped(Task::MultiGoal);
        let p = &l.params;
        let mut agent = new_agent(&p.common, &p.learner, Method::Dqn, 1)
            .unwrap()
            .unwrap();
        let save = |_: &Agent, _: u64| Ok(());
        let before = agent.env_steps();
        {
            let mut st = Stepper::new(
                p,
                Policy::Learner {
                    agent: &mut agent,
                    explore: true,
                },
                &l.graph.shared,
                0,
                0,
                &save,
            )
            .unwrap();
            let mut env = Env::new(p.common.clone(), full.simulator.clone()).unwrap();
            let mut advisor =
                sarcoach_advisor::Advisor::new(full.advisor.clone(), p.common.clone()).unwrap();
            let obs0 = env.reset(world_seed(1, 0)).unwrap();
            let dt = p.common.uav.time_step_s;
            let msgs = |k: u64,
                        obs: &sarcoach_sim::Observation,
                        executed: Option<&msg::TwistStamped>,
                        advisor: &mut sarcoach_advisor::Advisor| {
                let t = sarcoach_ros::frames::stamp(k, dt);
                let m = &obs.measurement;
                let yaw = m.heading;
                let s = convert::scan_msg(t, m, &p.common);
                let od = convert::odom_msg(t, &m.position, yaw, m.speed);
                let b = convert::battery_msg(t, m.battery);
                let ms = convert::mission_msg(t, 0, obs, None, 0.0, executed);
                let a = convert::advice_msg(t, ms.step, &advisor.advise(m, &obs.task_view()));
                (s, od, b, ms, a)
            };
            let (s, od, b, ms, a) = msgs(0, &obs0, None, &mut advisor);
            let first = st
                .step(&s, &od, &b, &ms, &a, &Placement::default())
                .unwrap();
            // The vehicle holds instead of executing `first`.
            let held = env
                .step(&sarcoach_core::Action::Continuous(ContinuousAction {
                    speed_mps: 0.0,
                    yaw_change_rad: 0.0,
                }))
                .unwrap();
            let (s, od, b, ms, a) = msgs(1, &held.observation, None, &mut advisor);
            assert!(ms.held);
            st.step(&s, &od, &b, &ms, &a, &Placement::default())
                .unwrap();
            // Now it executes the command answering step 1 (the last one sent).
            let cmd = st.repeat().unwrap().clone();
            assert_ne!(cmd.header.stamp, first.cmd.header.stamp);
            let action =
                convert::action_from_cmd(&cmd, held.observation.measurement.heading, &p.common.uav)
                    .unwrap();
            let moved = env.step(&action).unwrap();
            let (s, od, b, ms, a) = msgs(2, &moved.observation, Some(&cmd), &mut advisor);
            st.step(&s, &od, &b, &ms, &a, &Placement::default())
                .unwrap();
        }
        assert_eq!(
            agent.env_steps() - before,
            1,
            "of the two transitions only the executed one is learned from"
        );
    }
}
