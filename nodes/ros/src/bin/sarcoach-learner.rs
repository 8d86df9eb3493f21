//! The learner-controller node: subscribes to `scan`, `odom`, `battery`, `mission` and `advice`,
//! rebuilds the observation and the reward from them with the core's own functions, acts with
//! the eq. (10) arbitration (or the advisor-only policy) and publishes `cmd_vel` stamped like the
//! step it answers; learns online with candle (`sarcoach-learn`). One line per episode on stdout.
//! `--load` a checkpoint (of `sarcoach train` too); one is saved at shutdown (`--save`) and every
//! `graph.save_every_episodes` episodes.
//!
//! Learner seeding and episode numbering are those of `sarcoach train`, so a lockstep run gives
//! the same episodes as `sarcoach train --seed S` in-process (tests/ros_graph.rs checks it).

use anyhow::{bail, Context, Result};
use clap::{Parser, ValueEnum};
use futures::StreamExt;
use sarcoach_advisor::Advisor;
use sarcoach_cli::episode::{agent_seed, new_agent, observe, Method};
use sarcoach_cli::train::{self, path_hash, EpisodeLine};
use sarcoach_core::{Action, ActionSpace, ContinuousAction, Point2};
use sarcoach_learn::{Decision, Guide};
use sarcoach_msgs as msg;
use sarcoach_ros::app::{self, Boot};
use sarcoach_ros::convert;
use sarcoach_ros::dds::{self, reliable_qos, sensor_qos, RosNode};
use sarcoach_ros::settings::LearnerGraph;
use sarcoach_ros::sync::{key, Key, Pending};
use sarcoach_sim::{reward, reward_input, Observation, Outcome, RewardTerms};
use std::path::PathBuf;
use std::time::Duration;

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
}

struct Prev {
    obs: Observation,
    o: Vec<f32>,
    decision: Option<Decision>,
    meta: sarcoach_advisor::ReplayMeta,
}

fn run() -> Result<()> {
    let Boot { own, ros, loaded } = app::boot::<LearnerGraph>("learner")?;
    let args = Args::try_parse_from(&own)?;
    let stop = dds::shutdown_flag()?;
    let (params, graph) = (loaded.params, loaded.graph);
    let method = Method::from_str(&graph.method, true).map_err(|_| {
        let names: Vec<_> = Method::value_variants().iter().map(|m| m.name()).collect();
        anyhow::anyhow!("graph.method = {}: expected one of {}", graph.method, names.join(", "))
    })?;
    let seed = graph.shared.seed;
    let mut agent = new_agent(&params, method, agent_seed(seed, u64::MAX))?;
    let mut done: u64 = 0;
    if let (Some(dir), Some(a)) = (&args.load, agent.as_mut()) {
        let meta = train::load(dir, a, method)?;
        done = meta.episodes;
        tracing::info!("loaded {} after {} episodes ({} updates) from {}", method.name(), meta.episodes, a.updates(), dir.display());
    }
    if let Some(a) = agent.as_mut() {
        a.learning = graph.learning;
    }
    let space = method.space(ActionSpace::Continuous);
    let advisor = Advisor::new(params.advisor.clone(), params.common.clone())?;
    let uav = params.common.uav.clone();
    let depth = graph.shared.history_depth;

    let mut node = RosNode::start("learner", &ros, &loaded.node_tree)?;
    let scan_sub = node.subscription::<msg::LaserScan>("scan", sensor_qos(depth))?;
    let odom_sub = node.subscription::<msg::Odometry>("odom", sensor_qos(depth))?;
    let battery_sub = node.subscription::<msg::BatteryState>("battery", sensor_qos(depth))?;
    let mission_sub = node.subscription::<msg::MissionState>("mission", reliable_qos(depth))?;
    let advice_sub = node.subscription::<msg::Advice>("advice", reliable_qos(depth))?;
    let cmd_pub = node.publisher::<msg::TwistStamped>("cmd_vel", reliable_qos(depth))?;
    tracing::info!("learner {} on {} (explore {}, learning {})", method.name(), node.topic_name("cmd_vel"), graph.explore, graph.learning);

    let save = |agent: &Option<sarcoach_learn::Agent>, episodes: u64| -> Result<()> {
        match agent {
            Some(a) if !args.no_save => train::save(&args.save, a, method, seed, episodes, &params),
            _ => Ok(()),
        }
    };
    let rt = app::runtime()?;
    let result: Result<u64> = rt.block_on(async {
        let streams = (scan_sub.async_stream(), odom_sub.async_stream(), battery_sub.async_stream(), mission_sub.async_stream(), advice_sub.async_stream());
        let (scans, odoms, batteries, missions, advices) = streams;
        futures::pin_mut!(scans, odoms, batteries, missions, advices);
        let (mut scan, mut odom, mut battery, mut mission, mut advice) = (Pending::default(), Pending::default(), Pending::default(), Pending::default(), Pending::default());
        let mut last: Option<(Key, msg::TwistStamped)> = None;
        let mut prev: Option<Prev> = None;
        let (mut terms, mut path, mut updates0) = (RewardTerms::default(), Vec::<Point2<f64>>::new(), 0u64);
        let (mut o, mut o2) = (Vec::new(), Vec::new());
        let episodes = graph.shared.episodes;
        let mut finished = 0u64;
        while !dds::stopping(&stop) {
            let k: Key = tokio::select! {
                Some(Ok((m, _))) = scans.next() => { let k = key(&m.header.stamp); scan.insert(k, m); k }
                Some(Ok((m, _))) = odoms.next() => { let k = key(&m.header.stamp); odom.insert(k, m); k }
                Some(Ok((m, _))) = batteries.next() => { let k = key(&m.header.stamp); battery.insert(k, m); k }
                Some(Ok((m, _))) = missions.next() => { let k = key(&m.header.stamp); mission.insert(k, m); k }
                Some(Ok((m, _))) = advices.next() => { let k = key(&m.header.stamp); advice.insert(k, m); k }
                _ = tokio::time::sleep(Duration::from_millis(100)) => continue,
            };
            let complete = |k: &Key| scan.has(k) && odom.has(k) && battery.has(k) && mission.has(k) && advice.has(k);
            if let Some((lk, c)) = &last {
                if k <= *lk {
                    if k == *lk && complete(&k) {
                        scan.take(&k);
                        odom.take(&k);
                        battery.take(&k);
                        mission.take(&k);
                        advice.take(&k);
                        if let Err(e) = cmd_pub.publish(c.clone()) {
                            tracing::warn!("publishing cmd_vel: {e:?}");
                        }
                    }
                    continue;
                }
            }
            if !complete(&k) {
                continue;
            }
            let (Some(s), Some(od), Some(b), Some(m), Some(a)) = (scan.take(&k), odom.take(&k), battery.take(&k), mission.take(&k), advice.take(&k)) else { continue };
            let obs = convert::observation_from(&s, &od, &b, &m, &params.common).with_context(|| format!("episode {}, step {}", m.episode, m.step))?;
            let adv = convert::advice_from_msg(&a, &uav).with_context(|| format!("advice of episode {}, step {}", m.episode, m.step))?;
            let outcome = convert::outcome_from_code(m.outcome)?;
            observe(&obs, &params, &mut o2);
            match prev.take() {
                Some(p) if p.obs.step + 1 == obs.step => {
                    let t = reward::reward(&params.simulator.reward, &params.common.mission, params.simulator.scenario.task, &reward_input(&p.obs, &obs, outcome));
                    terms.accumulate(&t);
                    path.push(obs.measurement.position);
                    if let (Some(ag), Some(d)) = (agent.as_mut(), p.decision.as_ref()) {
                        let terminated = matches!(outcome, Some(x) if x != Outcome::Timeout);
                        ag.observe(&p.o, d, t.total(), &o2, terminated, p.meta).with_context(|| format!("learning in episode {}, step {}", m.episode, m.step))?;
                    }
                }
                Some(p) => bail!("episode {}: step {} followed step {} (a message was lost or a node restarted)", m.episode, obs.step, p.obs.step),
                None => {
                    if obs.step != 0 {
                        tracing::warn!("joined episode {} at step {}", m.episode, obs.step);
                    }
                    terms = RewardTerms::default();
                    path = vec![obs.measurement.position];
                    updates0 = agent.as_ref().map_or(0, |a| a.updates());
                }
            }
            std::mem::swap(&mut o, &mut o2);
            let action = if let Some(outcome) = outcome {
                let ret = terms.total();
                let line = EpisodeLine { episode: u64::from(m.episode), outcome, steps: obs.step, ret, updates: agent.as_ref().map_or(0, |a| a.updates()) - updates0, path_hash: path_hash(&path) };
                println!("{line}");
                if let Some(out) = &args.episodes_out {
                    train::append_line(out, &line)?;
                }
                if (ret - m.episode_return).abs() > 1e-6 * ret.abs().max(1.0) {
                    tracing::warn!("episode {}: return {ret} here, {} by the simulator", m.episode, m.episode_return);
                }
                finished += 1;
                if graph.save_every_episodes > 0 && finished % graph.save_every_episodes == 0 {
                    save(&agent, done + finished)?;
                }
                // Acknowledge the terminal step: the simulator starts the next episode.
                Action::Continuous(ContinuousAction { speed_mps: 0.0, yaw_change_rad: 0.0 })
            } else {
                let (decision, action) = match agent.as_mut() {
                    Some(ag) => {
                        let guide = Guide { advice: &adv, advisor: &advisor, measurement: &obs.measurement };
                        let d = ag.act(&o, Some(guide), graph.explore)?;
                        let act = d.action;
                        (Some(d), act)
                    }
                    None => (None, advisor.act(&adv, &obs.measurement, space)),
                };
                let meta = advisor.metadata(&adv, &obs.measurement, &action);
                prev = Some(Prev { obs: obs.clone(), o: o.clone(), decision, meta });
                action
            };
            let cmd = convert::cmd_msg(s.header.stamp, &action, obs.measurement.heading, &uav);
            if let Err(e) = cmd_pub.publish(cmd.clone()) {
                tracing::warn!("publishing cmd_vel: {e:?}");
            }
            last = Some((k, cmd));
            if outcome.is_some() && episodes > 0 && finished >= episodes {
                // Give the acknowledgement time to leave before the writer goes away.
                tokio::time::sleep(Duration::from_millis(200)).await;
                break;
            }
        }
        Ok(finished)
    });
    let saved = match &result {
        Ok(finished) => save(&agent, done + finished),
        Err(_) => Ok(()),
    };
    drop((scan_sub, odom_sub, battery_sub, mission_sub, advice_sub, cmd_pub));
    node.shutdown();
    result.and(saved)?;
    Ok(())
}

fn main() -> std::process::ExitCode {
    if let Some(code) = sarcoach_cli::reexec_single_threaded() {
        return code;
    }
    app::exit(run())
}
