//! The mission node's logic: one step's measurements in, its `MissionState` out ([`Judge`], no DDS),
//! judged by the same [`Mission`] the simulator runs (docs/design.md §G15). A vehicle that is not
//! our simulator has no collision flag, so a scan return within `graph.collision_range_m` counts
//! as touching (§G16). [`mission_loop`] feeds it from the node's subscriptions.

use sarcoach_core::{CommonParams, Point2};
use sarcoach_msgs as msg;
use sarcoach_ros::assemble::{StepInputs, StepMsgs, Topic};
use sarcoach_ros::convert::{self, MissionView, WireError};
use sarcoach_ros::dds::{RosNode, Writer};
use sarcoach_ros::logline::{Throttle, quoted};
use sarcoach_ros::settings::{MissionGraph, MissionSide, Mode};
use sarcoach_ros::steps::{StepEvent, StepLoop};
use sarcoach_ros::sync::{Key, key};
use sarcoach_ros::tf::Placement;
use sarcoach_sim::{Mission, MissionError, MissionRules, Sensed, Task};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Why a step could not be judged.
#[derive(Debug, thiserror::Error)]
pub enum JudgeError {
    /// A message that does not translate.
    #[error(transparent)]
    Wire(#[from] WireError),
    /// The mission refused the step.
    #[error(transparent)]
    Mission(#[from] MissionError),
}

/// The mission of one vehicle, judged step by step.
#[derive(Debug)]
pub struct Judge {
    rules: MissionRules,
    common: CommonParams,
    goals: Vec<Point2<f64>>,
    terminal: Point2<f64>,
    collision_range_m: f64,
    unobserved_range_m: f64,
    episode: u32,
    mission: Option<Mission>,
}

impl Judge {
    /// A judge for the mission of `graph` (goals, terminal, task) by the rules of `params` (the
    /// capture and near-goal radii of `/**`, its `reward`).
    pub fn new(graph: &MissionGraph, params: &MissionSide) -> Self {
        let rules = MissionRules {
            task: graph.task,
            mission: params.common.mission.clone(),
            reward: params.reward.clone(),
        };
        let common = params.common.clone();
        let goals = graph
            .goals_m
            .chunks_exact(2)
            .map(|p| Point2::new(p[0], p[1]))
            .collect();
        let terminal = Point2::new(graph.terminal_m[0], graph.terminal_m[1]);
        let episode = u32::try_from(graph.shared.first_episode).unwrap_or(u32::MAX);
        // Ranges arrive as float32: a return reading the threshold itself is within it.
        let collision_range_m = f64::from(graph.collision_range_m as f32);
        Judge {
            rules,
            common,
            goals,
            terminal,
            collision_range_m,
            unobserved_range_m: graph.shared.unobserved_range_m,
            episode,
            mission: None,
        }
    }

    /// Whether the mission has ended.
    pub fn over(&self) -> bool {
        self.mission.as_ref().is_some_and(|m| m.outcome().is_some())
    }

    /// The MissionState of one step's messages, stamped like the scan; `executed` is the command
    /// the vehicle flew to get here (`None`: it held position, or this is the first step);
    /// `place`: the step's transforms (§G18).
    pub fn judge(
        &mut self,
        scan: &msg::LaserScan,
        odom: &msg::Odometry,
        battery: &msg::BatteryState,
        target: Option<&msg::PointStamped>,
        executed: Option<&msg::TwistStamped>,
        place: &Placement,
    ) -> Result<msg::MissionState, JudgeError> {
        let m = convert::measurement_from(
            scan,
            odom,
            battery,
            &self.common,
            self.unobserved_range_m,
            place,
        )?;
        let target = match (self.rules.task, target) {
            (Task::MovingTarget, Some(t)) => Some(convert::target_from(t, place)?),
            _ => None,
        };
        let sensed = Sensed {
            position: m.position,
            battery: m.battery,
            speed: m.speed,
            d_min: m.d_min(),
            target,
        };
        let collided = sensed.d_min <= self.collision_range_m;
        let (mission, judged, executed) = match self.mission.take() {
            None => (
                Mission::new(
                    self.rules.clone(),
                    self.goals.clone(),
                    self.terminal,
                    &sensed,
                )?,
                None,
                None,
            ),
            Some(mut mission) => match mission.step(&sensed, collided) {
                Ok(j) => (mission, Some(j), executed),
                Err(e) => {
                    self.mission = Some(mission);
                    return Err(e.into());
                }
            },
        };
        let out = convert::mission_msg(
            scan.header.stamp,
            self.episode,
            MissionView::of(&mission),
            judged.as_ref(),
            mission.episode_return(),
            executed,
        );
        self.mission = Some(mission);
        Ok(out)
    }
}

/// The vehicle topics a mission step of `task` is made of (the target's only for moving-target
/// delivery).
pub fn mission_inputs(task: Task) -> &'static [Topic] {
    match task {
        Task::MultiGoal => &[Topic::Scan, Topic::Odom, Topic::Battery],
        Task::MovingTarget => &[Topic::Scan, Topic::Odom, Topic::Battery, Topic::Target],
    }
}

/// The mission node's loop: judges each complete step of the vehicle's `inputs` (with the command
/// that led to it, from `cmds`) and publishes its MissionState on `mission_pub` (again when the
/// vehicle repeats a step) until a stop is asked or the vehicle (its `scan` writer) leaves.
#[allow(clippy::too_many_arguments)]
pub async fn mission_loop(
    judge: &mut Judge,
    node: &mut RosNode,
    inputs: &StepInputs,
    cmds: &ros2_client::Subscription<msg::TwistStamped>,
    mission_pub: &mut Writer<msg::MissionState>,
    graph: &MissionGraph,
    common: &CommonParams,
    stop: &std::sync::atomic::AtomicBool,
) {
    let shared = &graph.shared;
    let every = Duration::from_secs_f64(shared.log_every_s);
    let mut steps = StepLoop::new(
        inputs,
        mission_inputs(graph.task),
        shared,
        common.uav.time_step_s,
    )
    .watching(Topic::Scan, shared);
    let (mut rejected, mut over) = (Throttle::new(every), Throttle::new(every));
    let watchdog = Duration::from_millis(graph.watchdog_ms);
    let commands = cmds.async_stream();
    futures::pin_mut!(commands);
    // Commands by stamp (lockstep) and the newest with its arrival (realtime).
    let mut by_stamp: BTreeMap<Key, msg::TwistStamped> = BTreeMap::new();
    let mut newest: Option<(msg::TwistStamped, Instant)> = None;
    // The last step published (for repeats) and a step waiting for its command (lockstep).
    let mut last: Option<(Key, msg::MissionState)> = None;
    let mut waiting: Option<(Key, Box<StepMsgs>)> = None;
    while let Some(event) = steps.next_with(node, stop, Some(&mut commands)).await {
        match event {
            StepEvent::Repeat(k) => {
                // The vehicle repeated the step answered last: the same state again.
                if let Some((_, m)) = last.as_ref().filter(|(lk, _)| *lk == k) {
                    node.publish(mission_pub, m.clone());
                }
            }
            StepEvent::Step(k, s) => waiting = Some((k, s)),
            StepEvent::Stale(k, t) => stale(k, t, &mut rejected),
            StepEvent::Extra(c) => {
                if let Ok((c, _)) = c {
                    by_stamp.insert(key(&c.header.stamp), c.clone());
                    newest = Some((c, Instant::now()));
                }
            }
            StepEvent::Left => {
                tracing::info!("the vehicle left; stopping");
                break;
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
            (Mode::Realtime, Some(_)) => newest
                .as_ref()
                .filter(|(_, at)| at.elapsed() <= watchdog)
                .map(|(c, _)| c.clone()),
        };
        let k = *k;
        let Some((_, s)) = waiting.take() else {
            continue;
        };
        by_stamp = by_stamp.split_off(&k);
        if judge.over() {
            if let Some(more) = over.line() {
                tracing::info!(
                    "the mission is over; a step after it is not judged (start the node again for another mission){more}"
                );
            }
            continue;
        }
        let (Some(scan), Some(odom), Some(battery)) = (&s.scan, &s.odom, &s.battery) else {
            continue;
        };
        match judge.judge(
            scan,
            odom,
            battery,
            s.target.as_ref(),
            executed.as_ref(),
            &s.place,
        ) {
            Ok(m) => {
                if m.outcome != msg::MissionState::RUNNING {
                    tracing::info!(
                        "mission over after {} steps: outcome code {}, return {:.3}",
                        m.step,
                        m.outcome,
                        m.episode_return
                    );
                }
                node.publish(mission_pub, m.clone());
                last = Some((k, m));
            }
            Err(e) => {
                if let Some(more) = rejected.line() {
                    tracing::warn!(
                        "step stamped {}.{:09} s: not judged ({}){more}",
                        k.0,
                        k.1,
                        quoted(&e.to_string())
                    );
                }
            }
        }
    }
}

/// A step whose vehicle input `t` went stale: not judged (one line per log period).
fn stale(k: Key, t: Topic, log: &mut Throttle) {
    if let Some(more) = log.line() {
        tracing::warn!(
            "step stamped {}.{:09} s: no {} within graph.stale_after_ms; not judged{more}",
            k.0,
            k.1,
            t.name()
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sarcoach_core::Measurement;
    use sarcoach_ros::convert::{battery_msg, odom_msg, scan_msg, step_result_from};
    use sarcoach_ros::frames::stamp;
    use sarcoach_ros::rosargs::split;
    use sarcoach_ros::settings::{Loaded, load};

    fn setup(args: &str) -> (Judge, CommonParams) {
        let dir = sarcoach_config::source_dir();
        let ros = split(
            format!("--ros-args {args}")
                .split_whitespace()
                .map(String::from),
        )
        .unwrap()
        .1;
        let l: Loaded<MissionGraph> = load("mission", &dir, &ros).unwrap();
        (Judge::new(&l.graph, &l.params), l.params.common)
    }

    /// One step's MissionState: the vehicle at (x, y) with every ray at `range`.
    fn step(
        j: &mut Judge,
        c: &CommonParams,
        k: u64,
        x: f64,
        y: f64,
        range: f64,
    ) -> msg::MissionState {
        let m = Measurement {
            position: Point2::new(x, y),
            heading: 0.0,
            speed: 1.0,
            battery: 0.8,
            ranges: vec![range; c.lidar.num_rays],
        };
        let t = stamp(k, c.uav.time_step_s);
        j.judge(
            &scan_msg(t, &m, c),
            &odom_msg(t, &m.position, 0.0, 1.0),
            &battery_msg(t, 0.8),
            None,
            None,
            &Placement::default(),
        )
        .unwrap()
    }

    #[test]
    fn goals_from_parameters_are_captured_and_a_near_return_is_a_collision() {
        let (mut j, c) = setup("-p graph.goals_m:=[10.0,0.0] -p graph.terminal_m:=[20.0,0.0]");
        let first = step(&mut j, &c, 0, 0.0, 0.0, 5.0);
        assert_eq!(
            (
                first.step,
                first.goals.len(),
                first.visited.clone(),
                first.reward
            ),
            (0, 1, vec![false], 0.0)
        );
        // d_cap = 1.5 m: (9, 0) captures the goal at (10, 0), paid R_goal.
        let s = step(&mut j, &c, 1, 9.0, 0.0, 5.0);
        assert_eq!(s.visited, vec![true]);
        assert!(s.reward > 49.0, "{}", s.reward);
        // A return at 0.3 m (graph.collision_range_m): a collision, terminated, R_col.
        let s = step(&mut j, &c, 2, 12.0, 0.0, 0.3);
        let r = step_result_from(&s).unwrap();
        assert_eq!(
            (r.outcome, r.terminated, r.truncated),
            (Some(sarcoach_sim::Outcome::Collision), true, false)
        );
        assert!(j.over());
        let m = Measurement {
            position: Point2::new(12.0, 0.0),
            heading: 0.0,
            speed: 0.0,
            battery: 0.8,
            ranges: vec![5.0; c.lidar.num_rays],
        };
        let t = stamp(3, c.uav.time_step_s);
        let e = j
            .judge(
                &scan_msg(t, &m, &c),
                &odom_msg(t, &m.position, 0.0, 0.0),
                &battery_msg(t, 0.8),
                None,
                None,
                &Placement::default(),
            )
            .unwrap_err()
            .to_string();
        assert!(e.contains("after the episode ended (Collision)"), "{e}");
    }

    #[test]
    fn a_moving_target_mission_needs_the_target() {
        let (mut j, c) = setup("-p graph.task:=moving_target");
        let m = Measurement {
            position: Point2::new(0.0, 0.0),
            heading: 0.0,
            speed: 0.0,
            battery: 1.0,
            ranges: vec![5.0; c.lidar.num_rays],
        };
        let t = stamp(0, c.uav.time_step_s);
        let (scan, odom, bat) = (
            scan_msg(t, &m, &c),
            odom_msg(t, &m.position, 0.0, 0.0),
            battery_msg(t, 1.0),
        );
        let e = j
            .judge(&scan, &odom, &bat, None, None, &Placement::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("without a target"), "{e}");
        let target = msg::PointStamped {
            point: msg::Point {
                x: 1.0,
                y: 0.0,
                z: 0.0,
            },
            ..Default::default()
        };
        let s = j
            .judge(
                &scan,
                &odom,
                &bat,
                Some(&target),
                None,
                &Placement::default(),
            )
            .unwrap();
        assert!(s.has_target && s.target.x == 1.0);
    }
}
