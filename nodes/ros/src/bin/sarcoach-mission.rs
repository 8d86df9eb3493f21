//! The mission node, for a vehicle that is not our simulator: subscribes to the vehicle's `scan`,
//! `odom`, `battery` (and `target`, moving-target delivery) and `cmd_vel`, judges the mission of
//! its `graph.*` parameters with the simulator's own code (`sarcoach_sim::Mission`: captures,
//! outcome, reward, terminated / truncated) and publishes `mission` once per step, stamped like
//! the step's measurements, for the advisor and the learner. One mission per run; once it has
//! ended, later steps are not judged. It exits when the vehicle leaves.
//!
//! What the vehicle executed: lockstep — the command stamped with the previous step (the vehicle
//! steps only on it), so the step waits for it; realtime — the newest command, if younger than
//! `graph.watchdog_ms`, else the vehicle held position.

use anyhow::Result;
use futures::StreamExt;
use sarcoach_msgs as msg;
use sarcoach_ros::app::{self, Boot};
use sarcoach_ros::assemble::{Assembled, Assembler, StepInputs, StepMsgs, Topic};
use sarcoach_ros::dds::{self, RosNode, reliable_qos};
use sarcoach_ros::judge::Judge;
use sarcoach_ros::logline::{Throttle, quoted};
use sarcoach_ros::settings::{MissionGraph, Mode};
use sarcoach_ros::sync::{Key, StampGate, key};
use sarcoach_sim::{MissionRules, Task};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

fn run() -> Result<()> {
    let Boot { ros, loaded, .. } = app::boot::<MissionGraph>("mission")?;
    let stop = dds::shutdown_flag()?;
    let (params, graph) = (loaded.params, loaded.graph);
    let shared = graph.shared.clone();
    let inputs_of: &[Topic] = match graph.task {
        Task::MultiGoal => &[Topic::Scan, Topic::Odom, Topic::Battery],
        Task::MovingTarget => &[Topic::Scan, Topic::Odom, Topic::Battery, Topic::Target],
    };
    let rules = MissionRules { task: graph.task, mission: params.common.mission.clone(), reward: params.simulator.reward.clone() };
    let mut judge = Judge::new(&graph, rules, params.common.clone());
    let mut node = RosNode::start("mission", &ros, &loaded.node_tree, &shared)?;
    let inputs = StepInputs::new(&mut node, inputs_of, shared.history_depth)?;
    let cmds = node.subscription::<msg::TwistStamped>("cmd_vel", reliable_qos(shared.history_depth))?;
    let mission_pub = node.publisher::<msg::MissionState>("mission", reliable_qos(shared.history_depth))?;
    tracing::info!("mission node on {} ({:?}, {} goals)", node.topic_name("mission"), graph.task, graph.goals_m.len() / 2);

    let every = Duration::from_secs_f64(shared.log_every_s);
    let dt = params.common.uav.time_step_s;
    let gate = StampGate::new(dt, shared.mode, Duration::from_secs_f64(shared.resync_after_s), every);
    let mut steps = Assembler::new(inputs_of, gate).sampling(shared.sample_wait(), shared.stale_after());
    let (mut rejected, mut undecodable, mut over) = (Throttle::new(every), Throttle::new(every), Throttle::new(every));
    let watchdog = Duration::from_millis(graph.watchdog_ms);
    let rt = app::runtime()?;
    rt.block_on(async {
        let (parts, commands) = (inputs.stream(), cmds.async_stream());
        futures::pin_mut!(parts, commands);
        // Commands by stamp (lockstep) and the newest with its arrival (realtime).
        let mut by_stamp: BTreeMap<Key, msg::TwistStamped> = BTreeMap::new();
        let mut newest: Option<(msg::TwistStamped, Instant)> = None;
        // The last step published (for repeats) and a step waiting for its command (lockstep).
        let mut last: Option<(Key, msg::MissionState)> = None;
        let mut waiting: Option<(Key, Box<StepMsgs>)> = None;
        let mut vehicle_seen = false;
        while !dds::stopping(&stop) {
            node.watch(&inputs.counted());
            tokio::select! {
                p = parts.next() => match p {
                    Some(Ok(p)) => match steps.push(p) {
                        Assembled::Nothing => {}
                        Assembled::Repeat(k) => {
                            // The vehicle repeated the step answered last: the same state again.
                            if let Some((_, m)) = last.as_ref().filter(|(lk, _)| *lk == k) {
                                publish(&mission_pub, m.clone());
                            }
                        }
                        Assembled::Step(k, s) => waiting = Some((k, s)),
                        Assembled::Stale(k, t) => stale(k, t, &mut rejected),
                    },
                    Some(Err((topic, e))) => {
                        if let Some(more) = undecodable.line() {
                            tracing::warn!("{}: {}{more}", topic.name(), quoted(&e));
                        }
                    }
                    None => {}
                },
                c = commands.next() => if let Some(Ok((c, _))) = c {
                    by_stamp.insert(key(&c.header.stamp), c.clone());
                    newest = Some((c, Instant::now()));
                },
                _ = tokio::time::sleep(steps.wait_hint(Duration::from_millis(100))) => {
                    match steps.poll() {
                        Assembled::Step(k, s) => waiting = Some((k, s)),
                        Assembled::Stale(k, t) => stale(k, t, &mut rejected),
                        _ => {}
                    }
                    let publishers = inputs.publishers(&node, Topic::Scan);
                    vehicle_seen |= publishers > 0;
                    if vehicle_seen && publishers == 0 {
                        tracing::info!("the vehicle left; stopping");
                        break;
                    }
                }
            }
            let Some((k, _)) = &waiting else { continue };
            // The command that led to step k.
            let executed = match (shared.mode, &last) {
                (_, None) => None,
                (Mode::Lockstep, Some((lk, _))) => match by_stamp.get(lk) {
                    Some(c) => Some(c.clone()),
                    None => continue, // not here yet: the vehicle moved on it, so it comes
                },
                (Mode::Realtime, Some(_)) => newest.as_ref().filter(|(_, at)| at.elapsed() <= watchdog).map(|(c, _)| c.clone()),
            };
            let k = *k;
            let Some((_, s)) = waiting.take() else { continue };
            by_stamp = by_stamp.split_off(&k);
            if judge.over() {
                if let Some(more) = over.line() {
                    tracing::info!("the mission is over; a step after it is not judged (start the node again for another mission){more}");
                }
                continue;
            }
            let (Some(scan), Some(odom), Some(battery)) = (&s.scan, &s.odom, &s.battery) else { continue };
            match judge.judge(scan, odom, battery, s.target.as_ref(), executed.as_ref(), &s.place) {
                Ok(m) => {
                    if m.outcome != msg::MissionState::RUNNING {
                        tracing::info!("mission over after {} steps: outcome code {}, return {:.3}", m.step, m.outcome, m.episode_return);
                    }
                    publish(&mission_pub, m.clone());
                    last = Some((k, m));
                }
                Err(e) => {
                    if let Some(more) = rejected.line() {
                        tracing::warn!("step stamped {}.{:09} s: not judged ({}){more}", k.0, k.1, quoted(&e.to_string()));
                    }
                }
            }
        }
    });
    drop((inputs, cmds, mission_pub));
    node.shutdown();
    Ok(())
}

fn publish(p: &ros2_client::Publisher<msg::MissionState>, m: msg::MissionState) {
    if let Err(e) = p.publish(m) {
        tracing::warn!("publishing mission: {e:?}");
    }
}

/// A step whose vehicle input `t` went stale: not judged (one line per log period).
fn stale(k: Key, t: Topic, log: &mut Throttle) {
    if let Some(more) = log.line() {
        tracing::warn!("step stamped {}.{:09} s: no {} within graph.stale_after_ms; not judged{more}", k.0, k.1, t.name());
    }
}

fn main() -> std::process::ExitCode {
    app::exit(run())
}
