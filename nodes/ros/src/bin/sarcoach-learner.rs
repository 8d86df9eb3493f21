//! The learner-controller node: subscribes to `scan`, `odom`, `battery`, `mission` and `advice`,
//! rebuilds the observation from them with the core's own functions, takes the reward and
//! `terminated` from `mission` (the mission decides them, in the simulator or in
//! `sarcoach-mission`), acts with
//! the eq. (10) arbitration (or the advisor-only policy) and publishes `cmd_vel` stamped like the
//! step it answers; learns online with candle (`sarcoach-learn`). One line per episode on stdout.
//! `--load` a checkpoint (of `sarcoach train` too); one is saved at shutdown (`--save`) and every
//! `graph.save_every_episodes` episodes.
//!
//! Learner seeding and episode numbering are those of `sarcoach train`, so a lockstep run gives
//! the same episodes as `sarcoach train --seed S` in-process (tests/ros_graph.rs checks it).

use anyhow::{Context, Result};
use clap::{Parser, ValueEnum};
use sarcoach_advisor::Advisor;
use sarcoach_core::{Action, ActionSpace, ContinuousAction};
use sarcoach_episode::checkpoint::{self as train, EpisodeLine};
use sarcoach_episode::controller::{Controller, Place, Policy};
use sarcoach_episode::episode::{Method, acting_copy_seed, new_agent, training_agent_seed};
use sarcoach_episode::threaded::Threaded;
use sarcoach_learn::Agent;
use sarcoach_msgs as msg;
use sarcoach_ros::app::{self, Boot};
use sarcoach_ros::assemble::{Assembled, Assembler, StepInputs, Topic, next_part};
use sarcoach_ros::convert;
use sarcoach_ros::dds::{self, RosNode, reliable_qos};
use sarcoach_ros::logline::Throttle;
use sarcoach_ros::settings::{LearnerGraph, Mode};
use sarcoach_ros::sync::StampGate;
use std::path::PathBuf;
use std::time::Duration;

const INPUTS: [Topic; 5] = [Topic::Scan, Topic::Odom, Topic::Battery, Topic::Mission, Topic::Advice];

/// Arguments besides `--ros-args`.
#[derive(Parser)]
#[command(name = "sarcoach-learner", about = "The sarcoach learner-controller node")]
struct Args {
    /// Start from this checkpoint directory (model.safetensors + checkpoint.json).
    #[arg(long)]
    load: Option<PathBuf>,
    /// Checkpoint directory written at shutdown and every graph.save_every_episodes episodes.
    #[arg(long, default_value = "checkpoints/learner")]
    save: PathBuf,
    /// Write no checkpoint.
    #[arg(long)]
    no_save: bool,
    /// Also append one JSON line per episode here.
    #[arg(long)]
    episodes_out: Option<PathBuf>,
    /// Write timing figures here at exit (JSON): steps per second and the latency from publishing
    /// a command to holding every message of the next step.
    #[arg(long)]
    stats_out: Option<PathBuf>,
}

/// Timing of the control loop, for the graph benchmark.
#[derive(Default)]
struct Timing {
    /// When the last command was published.
    sent: Option<std::time::Instant>,
    /// Command → next complete step, µs.
    latencies_us: Vec<f64>,
    first: Option<std::time::Instant>,
    last: Option<std::time::Instant>,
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

    fn report(&mut self) -> serde_json::Value {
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

fn run() -> Result<()> {
    let Boot { own, ros, loaded } = app::boot::<LearnerGraph>("learner")?;
    // clap prints its own usage errors (exit 2) and --help (exit 0).
    let args = Args::parse_from(&own);
    let stop = dds::shutdown_flag()?;
    let (params, graph) = (loaded.params, loaded.graph);
    let method = Method::from_str(&graph.method, true).map_err(|_| {
        let names: Vec<_> = Method::value_variants().iter().map(|m| m.name()).collect();
        anyhow::anyhow!("graph.method = {}: expected one of {}", graph.method, names.join(", "))
    })?;
    let seed = graph.shared.seed;
    let mut agent = new_agent(&params, method, training_agent_seed(seed))?;
    let mut done: u64 = 0;
    if let (Some(dir), Some(a)) = (&args.load, agent.as_mut()) {
        let meta = train::load(dir, a, method)?;
        done = meta.episodes;
        tracing::info!("loaded {} after {} episodes ({} updates) from {}", method.name(), meta.episodes, a.updates(), dir.display());
    }
    if let Some(a) = agent.as_mut() {
        a.learning = graph.learning;
    }
    let save_to = |a: &Agent, episodes: u64| -> Result<()> { if args.no_save { Ok(()) } else { train::save(&args.save, a, method, seed, episodes, &params) } };
    let mut threaded = None;
    let threaded_learning = graph.shared.mode == Mode::Realtime && graph.learning;
    if let Some(learner) = agent.take_if(|_| threaded_learning) {
        let mut actor = new_agent(&params, method, acting_copy_seed(seed))?.context("no acting copy")?;
        actor.apply_snapshot(&learner.snapshot())?;
        actor.learning = false;
        let (save_dir, no_save, p) = (args.save.clone(), args.no_save, params.clone());
        threaded = Some(Threaded::spawn(learner, move |a, n| if no_save { Ok(()) } else { train::save(&save_dir, a, method, seed, n, &p) })?);
        agent = Some(actor);
        tracing::info!("realtime: learning on its own thread, acting with a policy snapshot");
    }
    let advisor = Advisor::new(params.advisor.clone(), params.common.clone())?;
    let uav = params.common.uav.clone();
    let depth = graph.shared.history_depth;

    let mut node = RosNode::start("learner", &ros, &loaded.node_tree, &graph.shared)?;
    let inputs = StepInputs::new(&mut node, &INPUTS, depth)?;
    let cmd_pub = node.publisher::<msg::TwistStamped>("cmd_vel", reliable_qos(depth))?;
    tracing::info!("learner {} on {} (explore {}, learning {})", method.name(), node.topic_name("cmd_vel"), graph.explore, graph.learning);

    let rt = app::runtime()?;
    let mut timing = Timing::default();
    let policy = match (agent.as_mut(), threaded.as_mut()) {
        (Some(actor), Some(learner)) => Policy::Threaded { actor, learner, explore: graph.explore },
        (Some(agent), None) => Policy::Learner { agent, explore: graph.explore },
        (None, _) => Policy::Advisor(method.space(ActionSpace::Continuous)),
    };
    let mut ctl = Controller::new(&params, policy);
    let result: Result<u64> = rt.block_on(async {
        let parts = inputs.stream();
        futures::pin_mut!(parts);
        let mut last: Option<msg::TwistStamped> = None;
        let episodes = graph.shared.episodes;
        let mut finished = 0u64;
        let mut gap_warned = false;
        let mut sim_seen = false;
        let timing = &mut timing;
        let every = Duration::from_secs_f64(graph.shared.log_every_s);
        let (mut not_ours, mut undecodable) = (Throttle::new(every), Throttle::new(every));
        let gate = StampGate::new(params.common.uav.time_step_s, graph.shared.mode, Duration::from_secs_f64(graph.shared.resync_after_s), every);
        let mut steps = Assembler::new(&INPUTS, gate).sampling(graph.shared.sample_wait(), graph.shared.stale_after());
        while !dds::stopping(&stop) {
            node.watch(&inputs.counted());
            let got = match next_part(&mut parts, &mut undecodable, steps.wait_hint(Duration::from_millis(100))).await {
                Some(p) => {
                    sim_seen |= p.topic() == Topic::Mission;
                    steps.push(p)
                }
                None => match steps.poll() {
                    Assembled::Nothing => {
                        // The simulator left (its mission writer is gone): the run is over.
                        let publishers = inputs.publishers(&node, Topic::Mission);
                        sim_seen |= publishers > 0;
                        if sim_seen && publishers == 0 {
                            if graph.shared.mode == Mode::Lockstep && episodes > 0 && finished < episodes {
                                anyhow::bail!("the simulator left after {finished} of {episodes} episodes");
                            }
                            tracing::info!("the simulator left; stopping after {finished} episodes");
                            break;
                        }
                        continue;
                    }
                    other => other,
                },
            };
            let (s, od, b, m, a, place) = match got {
                Assembled::Nothing => continue,
                Assembled::Stale(k, t) => {
                    // A vehicle input went quiet: command a hold rather than act on old data.
                    if let Some(more) = not_ours.line() {
                        tracing::warn!("step at {}.{:09} s: no {} within graph.stale_after_ms; holding position{more}", k.0, k.1, t.name());
                    }
                    let hold = convert::hold_msg(msg::Time { sec: k.0, nanosec: k.1 });
                    if let Err(e) = cmd_pub.publish(hold.clone()) {
                        tracing::warn!("publishing cmd_vel: {e:?}");
                    }
                    last = Some(hold);
                    continue;
                }
                Assembled::Repeat(_) => {
                    // A repeated step: the same command again.
                    if let Some(c) = &last
                        && let Err(e) = cmd_pub.publish(c.clone())
                    {
                        tracing::warn!("publishing cmd_vel: {e:?}");
                    }
                    continue;
                }
                Assembled::Step(_, step) => match (step.scan, step.odom, step.battery, step.mission, step.advice) {
                    (Some(s), Some(od), Some(b), Some(m), Some(a)) => (s, od, b, m, a, step.place),
                    _ => continue,
                },
            };
            if let Some(t) = timing.sent.take() {
                timing.latencies_us.push(t.elapsed().as_secs_f64() * 1e6);
            }
            let now = std::time::Instant::now();
            timing.first.get_or_insert(now);
            timing.last = Some(now);
            timing.steps += 1;
            let obs = convert::observation_from(&s, &od, &b, &m, &params.common, graph.shared.unobserved_range_m, &place).with_context(|| format!("episode {}, step {}", m.episode, m.step))?;
            let adv = convert::advice_from_msg(&a, &uav).with_context(|| format!("advice of episode {}, step {}", m.episode, m.step))?;
            let judged = convert::step_result_from(&m).with_context(|| format!("mission of episode {}, step {}", m.episode, m.step))?;
            let episode = u64::from(m.episode);
            match ctl.place(episode, obs.step) {
                Place::Next => {
                    // The transition is ours only if the vehicle executed our command for the
                    // previous step (issue 15 §4): not a hold, not an older command (realtime),
                    // not another publisher's.
                    timing.transitions += 1;
                    let ours = last.as_ref().is_some_and(|c| !m.held && m.executed_stamp == c.header.stamp && m.executed == c.twist);
                    if !ours {
                        timing.not_ours += 1;
                        if let Some(more) = not_ours.line() {
                            let what = if m.held { "held position".to_string() } else { format!("executed the command stamped {}.{:09} s", m.executed_stamp.sec, m.executed_stamp.nanosec) };
                            tracing::warn!("episode {}, step {}: the vehicle {what}, not our command for step {}; not learned from{more}", m.episode, obs.step, obs.step - 1);
                        }
                    }
                    ctl.follow(&obs, judged.reward, judged.terminated, ours).with_context(|| format!("episode {}", m.episode))?;
                }
                Place::Later => {
                    // Realtime: the simulator stepped without waiting for us. The actions between
                    // were not all ours, so there is no transition to learn from; go on from here.
                    if !gap_warned {
                        let before = ctl.held().map_or(0, |(_, s)| s);
                        tracing::warn!("episode {}: step {} followed step {before}; steps taken without a command of ours are not learned from (logged once)", m.episode, obs.step);
                        gap_warned = true;
                    }
                    ctl.skip(&obs);
                }
                Place::Other => {
                    if obs.step != 0 {
                        tracing::warn!("joined episode {} at step {}", m.episode, obs.step);
                    }
                    ctl.begin(episode, &obs);
                }
            }
            let action = if let Some(outcome) = judged.outcome {
                let line = EpisodeLine::of(episode, &ctl.end(outcome, judged.episode_return));
                println!("{line}");
                if let Some(out) = &args.episodes_out {
                    train::append_line(out, &line)?;
                }
                finished += 1;
                if graph.save_every_episodes > 0 && finished.is_multiple_of(graph.save_every_episodes) {
                    ctl.checkpoint(done + finished, save_to)?;
                }
                // Acknowledge the terminal step: the simulator starts the next episode.
                Action::Continuous(ContinuousAction { speed_mps: 0.0, yaw_change_rad: 0.0 })
            } else {
                ctl.decide(&obs, &adv, &advisor)?
            };
            let cmd = convert::cmd_msg(s.header.stamp, &action, obs.measurement.heading, &uav);
            if let Err(e) = cmd_pub.publish(cmd.clone()) {
                tracing::warn!("publishing cmd_vel: {e:?}");
            }
            if judged.outcome.is_none() {
                timing.sent = Some(std::time::Instant::now());
            }
            last = Some(cmd);
            if judged.outcome.is_some() && episodes > 0 && finished >= episodes {
                // Give the acknowledgement time to leave before the writer goes away.
                tokio::time::sleep(Duration::from_millis(200)).await;
                break;
            }
        }
        Ok(finished)
    });
    drop(ctl);
    let stats = timing.report();
    tracing::info!("control loop: {stats}");
    if let Some(p) = &args.stats_out {
        std::fs::write(p, stats.to_string() + "\n").with_context(|| format!("writing {}", p.display()))?;
    }
    let learner = match threaded {
        Some(th) => Some(th.finish()?),
        None => agent,
    };
    let saved = match (&result, &learner) {
        (Ok(finished), Some(a)) => save_to(a, done + finished),
        _ => Ok(()),
    };
    drop((inputs, cmd_pub));
    node.shutdown();
    result.and(saved)?;
    Ok(())
}

fn main() -> std::process::ExitCode {
    if let Some(code) = sarcoach_episode::reexec_single_threaded() {
        return code;
    }
    app::exit(run())
}
