//! The simulator node's work, apart from its process wiring (`src/bin/sarcoach-simulator.rs`):
//! the world stepped by the commands it receives ([`Sim`]), what one step publishes ([`Pubs`]),
//! and the two loops, [`lockstep`] and [`realtime`] (see the binary's docs for what each does).

use crate::convert::{self, stamp};
use crate::dds::{self, RosNode};
use crate::logline::{Throttle, quoted};
use crate::settings::{Mode, SimulatorGraph};
use crate::sync::key;
use crate::tf::Pose2;
use anyhow::{Context, Result};
use futures::StreamExt;
use ros2_client::Publisher;
use sarcoach_config::SimulatorSide;
use sarcoach_core::{Action, ContinuousAction};
use sarcoach_episode::episode::world_seed;
use sarcoach_msgs as msg;
use sarcoach_sim::{Env, MissionStep, Observation, Outcome};
use std::time::{Duration, Instant};

/// Holding position: what a missing or rejected command becomes.
const HOLD: Action = Action::Continuous(ContinuousAction { speed_mps: 0.0, yaw_change_rad: 0.0 });

/// The simulator's publishers and how it stamps and frames what they send.
pub struct Pubs {
    /// `scan`.
    pub scan: Publisher<msg::LaserScan>,
    /// `odom`.
    pub odom: Publisher<msg::Odometry>,
    /// `battery`.
    pub battery: Publisher<msg::BatteryState>,
    /// `target`.
    pub target: Publisher<msg::PointStamped>,
    /// `mission`.
    pub mission: Publisher<msg::MissionState>,
    /// `map`.
    pub map: Publisher<msg::OccupancyGrid>,
    /// `tf`.
    pub tf: Publisher<msg::TFMessage>,
    /// Where the vehicle's frames are.
    pub frames: convert::SimFrames,
    /// Realtime `graph.wall_stamps`: each message stamped with the wall clock as it goes out.
    pub wall: bool,
}

/// What is published for one step.
struct StepOut {
    k: u64,
    episode: u32,
    obs: Observation,
    yaw: f64,
    /// What the mission decided of the step that led here (`None` at step 0).
    judged: Option<MissionStep>,
    ret: f64,
    /// The command executed to get here (`None`: held position).
    executed: Option<msg::TwistStamped>,
}

impl StepOut {
    fn outcome(&self) -> Option<Outcome> {
        self.judged.and_then(|j| j.outcome)
    }
}

/// Publishes `m` on `p`, logging (not failing on) an error; `what` names the topic.
pub fn publish<M: serde::Serialize + std::fmt::Debug>(p: &Publisher<M>, m: M, what: &str) {
    if let Err(e) = p.publish(m) {
        tracing::warn!("publishing {what}: {e:?}");
    }
}

impl Pubs {
    fn step(&self, s: &StepOut, params: &SimulatorSide) {
        let t = stamp(s.k, params.common.uav.time_step_s);
        // Like independent drivers: every message its own stamp; the mission goes with the scan.
        let at = || if self.wall { convert::wall_stamp() } else { t };
        let m = &s.obs.measurement;
        let t_scan = at();
        publish(&self.scan, self.frames.scan_msg(t_scan, m, &params.common), "scan");
        let (p, yaw) = self.frames.in_odom(&m.position, s.yaw);
        let t_odom = at();
        publish(&self.odom, convert::odom_msg(t_odom, &p, yaw, m.speed), "odom");
        publish(&self.tf, convert::tf_msg(t_odom, &p, yaw), "tf");
        publish(&self.battery, convert::battery_msg(at(), m.battery), "battery");
        if let Some(p) = &s.obs.target {
            publish(&self.target, convert::target_msg(at(), p), "target");
        }
        publish(&self.mission, convert::mission_msg(t_scan, s.episode, &s.obs, s.judged.as_ref(), s.ret, s.executed.as_ref()), "mission");
    }
}

/// The simulated vehicle and its mission, stepped by the commands received.
pub struct Sim {
    params: SimulatorSide,
    graph: SimulatorGraph,
    env: Env,
    pubs: Pubs,
    k: u64,
    episode: u64,
    /// Rejected commands and undecodable messages: rate-limited log lines.
    rejected: Throttle,
    undecodable: Throttle,
}

impl Sim {
    /// The simulator of `env` under `params`/`graph`, publishing with `pubs`, from episode
    /// `graph.first_episode`.
    pub fn new(params: SimulatorSide, graph: SimulatorGraph, env: Env, pubs: Pubs) -> Self {
        let every = Duration::from_secs_f64(graph.shared.log_every_s);
        let episode = graph.shared.first_episode;
        Sim { params, graph, env, pubs, k: 0, episode, rejected: Throttle::new(every), undecodable: Throttle::new(every) }
    }

    /// Its settings.
    pub fn graph(&self) -> &SimulatorGraph {
        &self.graph
    }

    fn reset(&mut self) -> Result<StepOut> {
        let ws = world_seed(self.graph.shared.seed, self.episode);
        let obs = self.env.reset(ws).with_context(|| format!("generating the world of episode {}", self.episode))?;
        let world = self.env.world().context("no world after reset")?;
        publish(&self.pubs.map, convert::map_msg(stamp(self.k, self.params.common.uav.time_step_s), world), "map");
        let yaw = self.env.yaw().context("no state after reset")?;
        tracing::info!("episode {}: world {ws:#018x}", self.episode);
        Ok(StepOut { k: self.k, episode: self.episode as u32, obs, yaw, judged: None, ret: 0.0, executed: None })
    }

    fn advance(&mut self, cur: &StepOut, cmd: Option<&msg::TwistStamped>) -> Result<StepOut> {
        let (action, executed) = match cmd {
            None => (HOLD, None),
            Some(c) => match convert::action_from_cmd(c, cur.yaw, &self.params.common.uav) {
                Ok(a) => (a, Some(c.clone())),
                Err(e) => {
                    if let Some(more) = self.rejected.line() {
                        tracing::warn!("step {}: rejected cmd_vel ({}); holding position{more}", cur.obs.step, quoted(&e.to_string()));
                    }
                    (HOLD, None)
                }
            },
        };
        let step = self.env.step(&action).with_context(|| format!("episode {}, step {}", self.episode, cur.obs.step))?;
        self.k += 1;
        Ok(StepOut {
            k: self.k,
            episode: cur.episode,
            yaw: self.env.yaw().context("state vanished")?,
            judged: Some(step.mission_step()),
            ret: self.env.mission().context("state vanished")?.episode_return(),
            obs: step.observation,
            executed,
        })
    }

    fn undecodable(&mut self, e: &impl std::fmt::Debug) {
        if let Some(more) = self.undecodable.line() {
            tracing::warn!("cmd_vel: {}{more}", quoted(&format!("{e:?}")));
        }
    }

    fn episodes_left(&self) -> bool {
        let g = &self.graph.shared;
        g.episodes == 0 || self.episode < g.first_episode.saturating_add(g.episodes)
    }
}

/// Lockstep: publish step k, wait for the command stamped like it (republishing every
/// `graph.resend_ms`), step; a terminal step is acknowledged too, then the next episode starts.
pub async fn lockstep(sim: &mut Sim, node: &mut RosNode, cmds: &ros2_client::Subscription<msg::TwistStamped>, stop: &std::sync::atomic::AtomicBool) -> Result<()> {
    let stream = cmds.async_stream();
    futures::pin_mut!(stream);
    let resend = Duration::from_millis(sim.graph.resend_ms.max(1));
    let dt = sim.params.common.uav.time_step_s;
    let started = Instant::now();
    // Step 0 waits for a commander (the learner's cmd_vel writer, made after its subscriptions),
    // so that it is not republished before anyone could answer it.
    // Also for the readers `graph.min_mission_readers` names (a recorder's: its bag must hold
    // step 0, and discovery on a loaded machine can take longer than the launcher waits).
    let want = sim.graph.min_mission_readers;
    while cmds.get_publisher_count(&node.node) == 0 || (sim.pubs.mission.get_subscription_count(&node.node) as u64) < want {
        if dds::stopping(stop) {
            return Ok(());
        }
        if started.elapsed().as_secs_f64() > sim.graph.startup_timeout_s {
            if cmds.get_publisher_count(&node.node) == 0 {
                anyhow::bail!("no publisher on {} within graph.startup_timeout_s = {} s", node.topic_name("cmd_vel"), sim.graph.startup_timeout_s);
            }
            anyhow::bail!(
                "{} of graph.min_mission_readers = {want} readers matched {} within graph.startup_timeout_s = {} s",
                sim.pubs.mission.get_subscription_count(&node.node),
                node.topic_name("mission"),
                sim.graph.startup_timeout_s
            );
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let mut commanded = false;
    while sim.episodes_left() {
        let mut cur = sim.reset()?;
        loop {
            sim.pubs.step(&cur, &sim.params);
            let want = key(&stamp(cur.k, dt));
            // Wait for the command of this step, republishing now and then.
            let cmd = loop {
                if dds::stopping(stop) {
                    return Ok(());
                }
                node.watch(&[("cmd_vel", cmds)]);
                match tokio::time::timeout(resend, stream.next()).await {
                    Err(_) => {
                        if !commanded && started.elapsed().as_secs_f64() > sim.graph.startup_timeout_s {
                            anyhow::bail!("no command on {} within graph.startup_timeout_s = {} s", "cmd_vel", sim.graph.startup_timeout_s);
                        }
                        tracing::debug!("step {}: no command yet, republishing", cur.obs.step);
                        sim.pubs.step(&cur, &sim.params);
                    }
                    Ok(None) => anyhow::bail!("cmd_vel stream ended"),
                    Ok(Some(Err(e))) => sim.undecodable(&e),
                    Ok(Some(Ok((c, _)))) if key(&c.header.stamp) == want => break c,
                    Ok(Some(Ok(_))) => {} // a stale or repeated command
                }
            };
            commanded = true;
            if cur.outcome().is_some() {
                tracing::info!("episode {}: {:?} after {} steps, return {:.3}", sim.episode, cur.outcome(), cur.obs.step, cur.ret);
                break;
            }
            cur = sim.advance(&cur, Some(&cmd))?;
        }
        sim.episode += 1;
        sim.k += 1;
    }
    Ok(())
}

/// Realtime: step at `graph.rate_hz` with the latest valid command, holding position when none
/// came within `graph.watchdog_ms`.
pub async fn realtime(sim: &mut Sim, node: &mut RosNode, cmds: &ros2_client::Subscription<msg::TwistStamped>, stop: &std::sync::atomic::AtomicBool) -> Result<()> {
    let stream = cmds.async_stream();
    futures::pin_mut!(stream);
    let period = Duration::from_secs_f64(1.0 / sim.graph.rate_hz);
    let watchdog = Duration::from_millis(sim.graph.watchdog_ms);
    let mut latest: Option<(msg::TwistStamped, Instant)> = None;
    // Until the first command the vehicle holds position (no watchdog message for that).
    let mut holding = true;
    let mut tick = tokio::time::interval(period);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    while sim.episodes_left() {
        let mut cur = sim.reset()?;
        sim.pubs.step(&cur, &sim.params);
        while cur.outcome().is_none() {
            if dds::stopping(stop) {
                return Ok(());
            }
            node.watch(&[("cmd_vel", cmds)]);
            tokio::select! {
                m = stream.next() => match m {
                    // Only a valid command replaces the last one: a rejected one must not displace
                    // it before the watchdog says so (issue 15 §4).
                    Some(Ok((c, _))) => match convert::action_from_cmd(&c, cur.yaw, &sim.params.common.uav) {
                        Ok(_) => latest = Some((c, Instant::now())),
                        Err(e) => {
                            if let Some(more) = sim.rejected.line() {
                                tracing::warn!("step {}: rejected cmd_vel ({}); keeping the last valid command{more}", cur.obs.step, quoted(&e.to_string()));
                            }
                        }
                    },
                    Some(Err(e)) => sim.undecodable(&e),
                    None => anyhow::bail!("cmd_vel stream ended"),
                },
                _ = tick.tick() => {
                    let fresh = latest.as_ref().filter(|(_, at)| at.elapsed() <= watchdog).map(|(c, _)| c);
                    match (fresh.is_some(), holding, latest.is_some()) {
                        (false, false, true) => tracing::warn!("watchdog: no command for {} ms; holding position", sim.graph.watchdog_ms),
                        (true, true, _) => tracing::info!("commands are back; leaving the hold"),
                        _ => {}
                    }
                    holding = fresh.is_none();
                    let cmd = fresh.cloned();
                    cur = sim.advance(&cur, cmd.as_ref())?;
                    sim.pubs.step(&cur, &sim.params);
                }
            }
        }
        tracing::info!("episode {}: {:?} after {} steps, return {:.3}", sim.episode, cur.outcome(), cur.obs.step, cur.ret);
        sim.episode += 1;
        sim.k += 1;
    }
    // Nobody acknowledges the last step in realtime: keep the writers one watchdog period so that
    // it reaches the subscribers before they see the simulator leave.
    tokio::time::sleep(watchdog).await;
    Ok(())
}

/// Bytes of an OccupancyGrid besides its cells (header, frame id, metadata, CDR), generously.
const MAP_HEADER_BYTES: usize = 1024;

/// The simulated vehicle's frames from the simulator's settings, checked against the parameters:
/// the map fits the ingress filter, wall stamps only in realtime, the laser turned by whole rays.
pub fn frames(params: &SimulatorSide, graph: &SimulatorGraph) -> Result<convert::SimFrames> {
    // The map is the largest sample of the graph; the subscribers' ingress filter must let it in.
    let cells = params.common.mission.grid_cells();
    let map_bytes = (cells * cells + MAP_HEADER_BYTES) as u64;
    if graph.shared.ingress_filter && map_bytes > graph.shared.max_sample_bytes {
        anyhow::bail!(
            "graph.max_sample_bytes = {} is smaller than the map of mission.workspace_size_m = {} (~{map_bytes} bytes): the nodes' ingress filter would drop it; raise graph.max_sample_bytes (§G8)",
            graph.shared.max_sample_bytes,
            params.common.mission.workspace_size_m
        );
    }
    if graph.wall_stamps && graph.shared.mode == Mode::Lockstep {
        anyhow::bail!("graph.wall_stamps = true needs graph.mode = realtime: lockstep steps are matched by their stamps k·Δt");
    }
    let n_rays = params.common.lidar.num_rays;
    let rays = graph.laser_yaw_deg * n_rays as f64 / 360.0;
    if (rays - rays.round()).abs() > 1e-9 {
        anyhow::bail!("graph.laser_yaw_deg = {}: must be a multiple of 360 / lidar.num_rays = {} degrees, so that the rays stay on the paper's bearings", graph.laser_yaw_deg, 360.0 / n_rays as f64);
    }
    let o = &graph.odom_in_map;
    Ok(convert::SimFrames { odom_in_map: Pose2 { x: o[0], y: o[1], yaw: o[2].to_radians() }, laser_rays: rays.round() as usize })
}
