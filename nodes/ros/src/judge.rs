//! The mission node's logic, without DDS: one step's measurements in, its `MissionState` out,
//! judged by the same [`Mission`] the simulator runs (docs/design.md §G15). A vehicle that is not
//! our simulator has no collision flag, so a scan return within `graph.collision_range_m` counts
//! as touching (§G16).

use crate::convert::{self, MissionView, WireError};
use crate::settings::MissionGraph;
use sarcoach_core::{CommonParams, Point2};
use sarcoach_msgs as msg;
use sarcoach_sim::{Mission, MissionError, MissionRules, Sensed, Task};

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
    episode: u32,
    mission: Option<Mission>,
}

impl Judge {
    /// A judge for the mission of `graph` (goals, terminal, task) by the rules of `params`.
    pub fn new(graph: &MissionGraph, rules: MissionRules, common: CommonParams) -> Self {
        let goals = graph.goals_m.chunks_exact(2).map(|p| Point2::new(p[0], p[1])).collect();
        let terminal = Point2::new(graph.terminal_m[0], graph.terminal_m[1]);
        let episode = u32::try_from(graph.shared.first_episode).unwrap_or(u32::MAX);
        Judge { rules, common, goals, terminal, collision_range_m: graph.collision_range_m, episode, mission: None }
    }

    /// The mission so far (after the first step).
    pub fn mission(&self) -> Option<&Mission> {
        self.mission.as_ref()
    }

    /// Whether the mission has ended.
    pub fn over(&self) -> bool {
        self.mission.as_ref().is_some_and(|m| m.outcome().is_some())
    }

    /// The MissionState of one step's messages, stamped like the scan; `executed` is the command
    /// the vehicle flew to get here (`None`: it held position, or this is the first step).
    pub fn judge(
        &mut self,
        scan: &msg::LaserScan,
        odom: &msg::Odometry,
        battery: &msg::BatteryState,
        target: Option<&msg::PointStamped>,
        executed: Option<&msg::TwistStamped>,
    ) -> Result<msg::MissionState, JudgeError> {
        let m = convert::measurement_from(scan, odom, battery, &self.common)?;
        let target = match (self.rules.task, target) {
            (Task::MovingTarget, Some(t)) => Some(convert::target_from(t)?),
            _ => None,
        };
        let sensed = Sensed { position: m.position, battery: m.battery, speed: m.speed, d_min: m.d_min(), target };
        let collided = sensed.d_min <= self.collision_range_m;
        let (mission, judged, executed) = match self.mission.take() {
            None => (Mission::new(self.rules.clone(), self.goals.clone(), self.terminal, &sensed)?, None, None),
            Some(mut mission) => match mission.step(&sensed, collided) {
                Ok(j) => (mission, Some(j), executed),
                Err(e) => {
                    self.mission = Some(mission);
                    return Err(e.into());
                }
            },
        };
        let out = convert::mission_msg(scan.header.stamp, self.episode, MissionView::of(&mission), judged.as_ref(), mission.episode_return(), executed);
        self.mission = Some(mission);
        Ok(out)
    }
}
