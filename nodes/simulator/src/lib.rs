//! The simulator node's work, apart from its process wiring (`src/main.rs`):
//! the world stepped by the commands it receives ([`Sim`]), what one step sends ([`Out`]), and
//! the two loops, [`lockstep`] and [`realtime`] (see the binary's docs for what each does). The
//! loops read any stream of commands and send through any [`Outlet`]: the node's publishers
//! ([`NodeOutlet`]), or a test's fake (tests below: lockstep without DDS flies the harness's
//! episodes, republishes an unanswered step, ignores stale commands).

use anyhow::{Context, Result};
use futures::{Stream, StreamExt};
use ros2_client::Subscription;
use sarcoach_config::SimulatorSide;
use sarcoach_core::{Action, ContinuousAction};
use sarcoach_episode::episode::world_seed;
use sarcoach_msgs as msg;
use sarcoach_ros::convert::{self};
use sarcoach_ros::dds::{self, RosNode, Writer};
use sarcoach_ros::frames::stamp;
use sarcoach_ros::logline::{Throttle, quoted};
use sarcoach_ros::settings::{Mode, SimulatorGraph};
use sarcoach_ros::sync::Counted;
use sarcoach_ros::sync::key;
use sarcoach_ros::tf::Pose2;
use sarcoach_sim::{Env, MissionStep, Observation, Outcome};
use std::time::{Duration, Instant};

/// Holding position: what a missing or rejected command becomes.
const HOLD: Action = Action::Continuous(ContinuousAction {
    speed_mps: 0.0,
    yaw_change_rad: 0.0,
});

/// The simulator's publishers and how it stamps and frames what they send.
pub struct Pubs {
    /// `scan`.
    pub scan: Writer<msg::LaserScan>,
    /// `odom`.
    pub odom: Writer<msg::Odometry>,
    /// `battery`.
    pub battery: Writer<msg::BatteryState>,
    /// `target`.
    pub target: Writer<msg::PointStamped>,
    /// `mission`.
    pub mission: Writer<msg::MissionState>,
    /// `map`.
    pub map: Writer<msg::OccupancyGrid>,
    /// `tf`.
    pub tf: Writer<msg::TFMessage>,
}

/// One message the simulator sends.
// An `Out` is made and sent at once, never stored in bulk: the odometry's covariances stay inline
// rather than cost an allocation per step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Out {
    /// On `scan`.
    Scan(msg::LaserScan),
    /// On `odom`.
    Odom(msg::Odometry),
    /// On `tf`.
    Tf(msg::TFMessage),
    /// On `battery`.
    Battery(msg::BatteryState),
    /// On `target`.
    Target(msg::PointStamped),
    /// On `mission` (the last message of a step).
    Mission(msg::MissionState),
    /// On `map` (at every episode's start).
    Map(msg::OccupancyGrid),
}

/// Where the simulator's messages go and what it knows of its peers.
pub trait Outlet {
    /// Sends `m` (an error is logged, not returned: a lost message is republished or superseded).
    fn send(&mut self, m: Out);
    /// Writers matched on `cmd_vel`.
    fn commanders(&self) -> usize;
    /// Readers matched on `mission`.
    fn mission_readers(&self) -> usize;
    /// The node's periodic graph checks (duplicates of it, extra commanders).
    fn watch(&mut self) {}
    /// Topic `name` as resolved in the node's namespace (for messages).
    fn topic(&self, name: &str) -> String {
        name.to_string()
    }
}

/// The node's outlet: its publishers, its node's graph and its `cmd_vel` subscription.
pub struct NodeOutlet<'a> {
    /// The publishers.
    pub pubs: Pubs,
    /// The node.
    pub node: &'a mut RosNode,
    /// `cmd_vel`.
    pub cmds: &'a Subscription<msg::TwistStamped>,
}

impl Outlet for NodeOutlet<'_> {
    fn send(&mut self, m: Out) {
        let (p, node) = (&mut self.pubs, &mut *self.node);
        match m {
            Out::Scan(m) => node.publish(&mut p.scan, m),
            Out::Odom(m) => node.publish(&mut p.odom, m),
            Out::Tf(m) => node.publish(&mut p.tf, m),
            Out::Battery(m) => node.publish(&mut p.battery, m),
            Out::Target(m) => node.publish(&mut p.target, m),
            Out::Mission(m) => node.publish(&mut p.mission, m),
            Out::Map(m) => node.publish(&mut p.map, m),
        }
    }
    fn commanders(&self) -> usize {
        self.cmds.publishers(&self.node.node)
    }
    fn mission_readers(&self) -> usize {
        self.pubs.mission.readers(self.node)
    }
    fn watch(&mut self) {
        self.node.watch(&[("cmd_vel", self.cmds)], None);
    }
    fn topic(&self, name: &str) -> String {
        self.node.topic_name(name)
    }
}

/// The commands of a `cmd_vel` subscription as the loops read them.
pub fn commands(
    cmds: &Subscription<msg::TwistStamped>,
) -> impl Stream<Item = Result<msg::TwistStamped, String>> + '_ {
    cmds.async_stream()
        .map(|r| r.map(|(c, _)| c).map_err(|e| format!("{e:?}")))
}

/// Runs the simulator in its mode on the node's outlet until the episodes are flown or `stop`.
pub async fn fly(
    sim: &mut Sim,
    out: &mut NodeOutlet<'_>,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<()> {
    let cmds = commands(out.cmds);
    match sim.graph.shared.mode {
        Mode::Lockstep => lockstep(sim, out, cmds, stop).await,
        Mode::Realtime => realtime(sim, out, cmds, stop).await,
    }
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

impl Sim {
    /// Sends the messages of step `s`.
    fn send_step(&self, s: &StepOut, out: &mut impl Outlet) {
        let common = &self.params.common;
        let t = stamp(s.k, common.uav.time_step_s);
        // Like independent drivers: every message its own stamp; the mission goes with the scan.
        let wall = self.graph.wall_stamps;
        let at = || {
            if wall {
                sarcoach_ros::frames::wall_stamp()
            } else {
                t
            }
        };
        let m = &s.obs.measurement;
        let t_scan = at();
        out.send(Out::Scan(self.frames.scan_msg(t_scan, m, common)));
        let (p, yaw) = self.frames.in_odom(&m.position, s.yaw);
        let t_odom = at();
        out.send(Out::Odom(convert::odom_msg(t_odom, &p, yaw, m.speed)));
        out.send(Out::Tf(convert::tf_msg(t_odom, &p, yaw)));
        out.send(Out::Battery(convert::battery_msg(at(), m.battery)));
        if let Some(p) = &s.obs.target {
            out.send(Out::Target(convert::target_msg(at(), p)));
        }
        out.send(Out::Mission(convert::mission_msg(
            t_scan,
            s.episode,
            &s.obs,
            s.judged.as_ref(),
            s.ret,
            s.executed.as_ref(),
        )));
    }
}

/// The simulated vehicle and its mission, stepped by the commands received.
pub struct Sim {
    params: SimulatorSide,
    graph: SimulatorGraph,
    env: Env,
    frames: convert::SimFrames,
    k: u64,
    episode: u64,
    /// Rejected commands and undecodable messages: rate-limited log lines.
    rejected: Throttle,
    undecodable: Throttle,
}

impl Sim {
    /// The simulator of `env` under `params`/`graph`, its vehicle's frames `frames`, from episode
    /// `graph.first_episode`.
    pub fn new(
        params: SimulatorSide,
        graph: SimulatorGraph,
        env: Env,
        frames: convert::SimFrames,
    ) -> Self {
        let every = Duration::from_secs_f64(graph.shared.log_every_s);
        let episode = graph.shared.first_episode;
        Sim {
            params,
            graph,
            env,
            frames,
            k: 0,
            episode,
            rejected: Throttle::new(every),
            undecodable: Throttle::new(every),
        }
    }

    /// Its settings.
    pub fn graph(&self) -> &SimulatorGraph {
        &self.graph
    }

    fn reset(&mut self, out: &mut impl Outlet) -> Result<StepOut> {
        let ws = world_seed(self.graph.shared.seed, self.episode);
        let obs = self
            .env
            .reset(ws)
            .with_context(|| format!("generating the world of episode {}", self.episode))?;
        let world = self.env.world().context("no world after reset")?;
        out.send(Out::Map(convert::map_msg(
            stamp(self.k, self.params.common.uav.time_step_s),
            world,
        )));
        let yaw = self.env.yaw().context("no state after reset")?;
        tracing::info!("episode {}: world {ws:#018x}", self.episode);
        Ok(StepOut {
            k: self.k,
            episode: self.episode as u32,
            obs,
            yaw,
            judged: None,
            ret: 0.0,
            executed: None,
        })
    }

    fn advance(&mut self, cur: &StepOut, cmd: Option<&msg::TwistStamped>) -> Result<StepOut> {
        let (action, executed) = match cmd {
            None => (HOLD, None),
            Some(c) => match convert::action_from_cmd(c, cur.yaw, &self.params.common.uav) {
                Ok(a) => (a, Some(c.clone())),
                Err(e) => {
                    if let Some(more) = self.rejected.line() {
                        tracing::warn!(
                            "step {}: rejected cmd_vel ({}); holding position{more}",
                            cur.obs.step,
                            quoted(&e.to_string())
                        );
                    }
                    (HOLD, None)
                }
            },
        };
        let step = self
            .env
            .step(&action)
            .with_context(|| format!("episode {}, step {}", self.episode, cur.obs.step))?;
        self.k += 1;
        Ok(StepOut {
            k: self.k,
            episode: cur.episode,
            yaw: self.env.yaw().context("state vanished")?,
            judged: Some(step.mission_step()),
            ret: self
                .env
                .mission()
                .context("state vanished")?
                .episode_return(),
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
pub async fn lockstep<E: std::fmt::Debug>(
    sim: &mut Sim,
    out: &mut impl Outlet,
    cmds: impl Stream<Item = Result<msg::TwistStamped, E>>,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<()> {
    let stream = cmds;
    futures::pin_mut!(stream);
    let resend = Duration::from_millis(sim.graph.resend_ms.max(1));
    let dt = sim.params.common.uav.time_step_s;
    let started = Instant::now();
    // Step 0 waits for a commander (the learner's cmd_vel writer, made after its subscriptions),
    // so that it is not republished before anyone could answer it.
    // Also for the readers `graph.min_mission_readers` names (a recorder's: its bag must hold
    // step 0, and discovery on a loaded machine can take longer than the launcher waits).
    let want = sim.graph.min_mission_readers;
    while out.commanders() == 0 || (out.mission_readers() as u64) < want {
        if dds::stopping(stop) {
            return Ok(());
        }
        if started.elapsed().as_secs_f64() > sim.graph.startup_timeout_s {
            if out.commanders() == 0 {
                anyhow::bail!(
                    "no publisher on {} within graph.startup_timeout_s = {} s",
                    out.topic("cmd_vel"),
                    sim.graph.startup_timeout_s
                );
            }
            anyhow::bail!(
                "{} of graph.min_mission_readers = {want} readers matched {} within graph.startup_timeout_s = {} s",
                out.mission_readers(),
                out.topic("mission"),
                sim.graph.startup_timeout_s
            );
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let mut commanded = false;
    while sim.episodes_left() {
        let mut cur = sim.reset(out)?;
        loop {
            sim.send_step(&cur, out);
            let want = key(&stamp(cur.k, dt));
            // Wait for the command of this step, republishing every `resend` without one: the
            // deadline is kept across other commands (stamped for another step, undecodable), so
            // a foreign stream of them cannot hold the republishing off.
            let mut deadline = tokio::time::Instant::now() + resend;
            let cmd = loop {
                if dds::stopping(stop) {
                    return Ok(());
                }
                out.watch();
                match tokio::time::timeout_at(deadline, stream.next()).await {
                    Err(_) => {
                        if !commanded
                            && started.elapsed().as_secs_f64() > sim.graph.startup_timeout_s
                        {
                            anyhow::bail!(
                                "no command on {} within graph.startup_timeout_s = {} s",
                                "cmd_vel",
                                sim.graph.startup_timeout_s
                            );
                        }
                        tracing::debug!("step {}: no command yet, republishing", cur.obs.step);
                        sim.send_step(&cur, out);
                        deadline = tokio::time::Instant::now() + resend;
                    }
                    Ok(None) => anyhow::bail!("cmd_vel stream ended"),
                    Ok(Some(Err(e))) => sim.undecodable(&e),
                    Ok(Some(Ok(c))) if key(&c.header.stamp) == want => break c,
                    Ok(Some(Ok(_))) => {} // a stale or repeated command
                }
            };
            commanded = true;
            if cur.outcome().is_some() {
                tracing::info!(
                    "episode {}: {:?} after {} steps, return {:.3}",
                    sim.episode,
                    cur.outcome(),
                    cur.obs.step,
                    cur.ret
                );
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
pub async fn realtime<E: std::fmt::Debug>(
    sim: &mut Sim,
    out: &mut impl Outlet,
    cmds: impl Stream<Item = Result<msg::TwistStamped, E>>,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<()> {
    let stream = cmds;
    futures::pin_mut!(stream);
    let period = Duration::from_secs_f64(1.0 / sim.graph.rate_hz);
    let watchdog = Duration::from_millis(sim.graph.watchdog_ms);
    let mut latest: Option<(msg::TwistStamped, Instant)> = None;
    // Until the first command the vehicle holds position (no watchdog message for that).
    let mut holding = true;
    let mut tick = tokio::time::interval(period);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    while sim.episodes_left() {
        let mut cur = sim.reset(out)?;
        sim.send_step(&cur, out);
        while cur.outcome().is_none() {
            if dds::stopping(stop) {
                return Ok(());
            }
            out.watch();
            tokio::select! {
                m = stream.next() => match m {
                    // Only a valid command replaces the last one: a rejected one must not displace
                    // it before the watchdog says so.
                    Some(Ok(c)) => match convert::action_from_cmd(&c, cur.yaw, &sim.params.common.uav) {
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
                    sim.send_step(&cur, out);
                }
            }
        }
        tracing::info!(
            "episode {}: {:?} after {} steps, return {:.3}",
            sim.episode,
            cur.outcome(),
            cur.obs.step,
            cur.ret
        );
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
        anyhow::bail!(
            "graph.wall_stamps = true needs graph.mode = realtime: lockstep steps are matched by their stamps k·Δt"
        );
    }
    let n_rays = params.common.lidar.num_rays;
    let rays = graph.laser_yaw_deg * n_rays as f64 / 360.0;
    if (rays - rays.round()).abs() > 1e-9 {
        anyhow::bail!(
            "graph.laser_yaw_deg = {}: must be a multiple of 360 / lidar.num_rays = {} degrees, so that the rays stay on the paper's bearings",
            graph.laser_yaw_deg,
            360.0 / n_rays as f64
        );
    }
    let o = &graph.odom_in_map;
    Ok(convert::SimFrames {
        odom_in_map: Pose2 {
            x: o[0],
            y: o[1],
            yaw: o[2].to_radians(),
        },
        laser_rays: rays.round() as usize,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use futures::channel::mpsc;
    use sarcoach_core::ActionSpace;
    use sarcoach_episode::checkpoint::EpisodeLine;
    use sarcoach_episode::episode::{Policy, run_episode};
    use sarcoach_learn::Agent;
    use sarcoach_node_advisor::AdviceStepper;
    use sarcoach_node_learner::Stepper;
    use sarcoach_ros::rosargs::split;
    use sarcoach_ros::settings::{Loaded, load};
    use sarcoach_ros::tf::Placement;
    use std::sync::atomic::AtomicBool;

    /// The rest of the graph, in process: what the simulator sends goes through the advisor
    /// node's and the learner node's own steppers (advisor-only), whose command comes back on
    /// the simulator's command stream. `ignore` mission messages go unanswered; with `stale`,
    /// each answer is preceded by a hold stamped for another step.
    struct FakeGraph<'a> {
        adviser: AdviceStepper<'a>,
        learner: Stepper<'a>,
        scan: Option<msg::LaserScan>,
        odom: Option<msg::Odometry>,
        battery: Option<msg::BatteryState>,
        tx: mpsc::UnboundedSender<Result<msg::TwistStamped, String>>,
        lines: Vec<EpisodeLine>,
        /// (episode, step) of every mission message sent.
        sent: Vec<(u32, u32)>,
        maps: usize,
        ignore: usize,
        stale: bool,
    }

    impl Outlet for FakeGraph<'_> {
        fn send(&mut self, m: Out) {
            match m {
                Out::Scan(s) => self.scan = Some(s),
                Out::Odom(o) => self.odom = Some(o),
                Out::Battery(b) => self.battery = Some(b),
                Out::Map(_) => self.maps += 1,
                Out::Tf(_) | Out::Target(_) => {}
                Out::Mission(ms) => {
                    self.sent.push((ms.episode, ms.step));
                    if self.ignore > 0 {
                        self.ignore -= 1;
                        return;
                    }
                    let (s, o, b) = (
                        self.scan.as_ref().unwrap(),
                        self.odom.as_ref().unwrap(),
                        self.battery.as_ref().unwrap(),
                    );
                    let place = Placement::default();
                    let (advice, _) = self.adviser.step(s, o, b, &ms, &place).unwrap();
                    let answer = self.learner.step(s, o, b, &ms, &advice, &place).unwrap();
                    if self.stale {
                        let mut old = answer.cmd.clone();
                        old.header.stamp.sec += 7;
                        old.twist = msg::Twist::default();
                        self.tx.unbounded_send(Ok(old)).unwrap();
                    }
                    self.lines.extend(answer.line);
                    self.tx.unbounded_send(Ok(answer.cmd)).unwrap();
                }
            }
        }
        fn commanders(&self) -> usize {
            1
        }
        fn mission_readers(&self) -> usize {
            0
        }
    }

    /// Lockstep without DDS: the simulator's own loop, answered by the advisor's and learner's
    /// steppers, flies exactly the harness's advisor-only episodes (outcome, steps, return, the
    /// bits of every position), a map per episode, every step sent once; an unanswered step is
    /// republished after `graph.resend_ms` and a command stamped for another step is ignored,
    /// with the same episodes.
    #[test]
    fn lockstep_flies_the_harness_episodes_republishes_and_ignores_stale_commands() {
        let dir = sarcoach_config::source_dir();
        let ros = split(
            "--ros-args -p graph.episodes:=2 -p graph.seed:=4 -p graph.resend_ms:=20"
                .split_whitespace()
                .map(String::from),
        )
        .unwrap()
        .1;
        let sim_l: Loaded<SimulatorGraph> = load("simulator", &dir, &ros).unwrap();
        let full = sarcoach_config::load(&sarcoach_config::default_files(&dir)).unwrap();
        assert_eq!(sim_l.params.simulator, full.simulator);
        let harness: Vec<EpisodeLine> = (0..2)
            .map(|i| {
                EpisodeLine::of(
                    i,
                    &run_episode(
                        &full,
                        Policy::Advisor(ActionSpace::Continuous),
                        world_seed(4, i),
                    )
                    .unwrap()
                    .episode,
                )
            })
            .collect();
        let (adv_p, lrn_p) = (full.advisor_side(), full.learner_side());
        let shared = sim_l.graph.shared.clone();
        for (ignore, stale) in [(0, false), (1, true)] {
            let save = |_: &Agent, _: u64| Ok(());
            let (tx, rx) = mpsc::unbounded();
            let mut graph = FakeGraph {
                adviser: AdviceStepper::new(&adv_p, &shared).unwrap(),
                learner: Stepper::new(
                    &lrn_p,
                    Policy::Advisor(ActionSpace::Continuous),
                    &shared,
                    0,
                    0,
                    &save,
                )
                .unwrap(),
                scan: None,
                odom: None,
                battery: None,
                tx,
                lines: Vec::new(),
                sent: Vec::new(),
                maps: 0,
                ignore,
                stale,
            };
            let env =
                Env::new(sim_l.params.common.clone(), sim_l.params.simulator.clone()).unwrap();
            let mut sim = Sim::new(
                sim_l.params.clone(),
                sim_l.graph.clone(),
                env,
                frames(&sim_l.params, &sim_l.graph).unwrap(),
            );
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_time()
                .build()
                .unwrap();
            rt.block_on(lockstep(&mut sim, &mut graph, rx, &AtomicBool::new(false)))
                .unwrap();
            assert_eq!(graph.lines, harness, "ignore {ignore}, stale {stale}");
            assert_eq!(graph.maps, 2);
            // Every step of both episodes, terminal steps included, sent once — step 0 of the
            // first episode once more for each message left unanswered.
            let steps: usize = harness.iter().map(|l| l.steps as usize + 1).sum();
            assert_eq!(graph.sent.len(), steps + ignore, "ignore {ignore}");
            assert_eq!(
                graph.sent.iter().filter(|&&s| s == (0, 0)).count(),
                1 + ignore
            );
        }
    }

    /// Counts the mission messages sent; answers nothing.
    struct Silent {
        sent: Vec<(u32, u32)>,
    }

    impl Outlet for Silent {
        fn send(&mut self, m: Out) {
            if let Out::Mission(ms) = m {
                self.sent.push((ms.episode, ms.step));
            }
        }
        fn commanders(&self) -> usize {
            1
        }
        fn mission_readers(&self) -> usize {
            0
        }
    }

    /// A foreign stream of commands stamped for another step, every 5 ms, does not hold off the
    /// republishing of an unanswered step (every `graph.resend_ms` = 20 ms): only the command of
    /// the current step counts (a stream at ≥ 10 Hz used to restart the resend timer each time
    /// and freeze the graph).
    #[test]
    fn commands_for_other_steps_do_not_hold_off_the_republishing() {
        let dir = sarcoach_config::source_dir();
        let ros = split(
            "--ros-args -p graph.resend_ms:=20"
                .split_whitespace()
                .map(String::from),
        )
        .unwrap()
        .1;
        let sim_l: Loaded<SimulatorGraph> = load("simulator", &dir, &ros).unwrap();
        let env = Env::new(sim_l.params.common.clone(), sim_l.params.simulator.clone()).unwrap();
        let mut sim = Sim::new(
            sim_l.params.clone(),
            sim_l.graph.clone(),
            env,
            frames(&sim_l.params, &sim_l.graph).unwrap(),
        );
        let mut out = Silent { sent: Vec::new() };
        let foreign = futures::stream::unfold(0u32, |i| async move {
            tokio::time::sleep(Duration::from_millis(5)).await;
            let mut c = msg::TwistStamped::default();
            c.header.stamp = stamp(1000 + u64::from(i), 0.5);
            Some((Ok::<_, String>(c), i + 1))
        });
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_time()
            .build()
            .unwrap();
        let never = AtomicBool::new(false);
        rt.block_on(async {
            tokio::select! {
                r = lockstep(&mut sim, &mut out, foreign, &never) => panic!("lockstep ended: {r:?}"),
                () = tokio::time::sleep(Duration::from_millis(400)) => {}
            }
        });
        let republished = out.sent.iter().filter(|&&s| s == (0, 0)).count();
        // 400 ms / 20 ms = 20 sends; a loaded machine may delay some.
        assert!(
            republished >= 8,
            "step 0 sent {republished} times in 400 ms"
        );
    }
}
