//! Core types ↔ ROS 2 messages. Pure functions, no DDS: the nodes call these and nothing else to
//! translate, so the simulator's messages decode into exactly the observation the in-process
//! harness sees (`sarcoach_core::measure::wire` makes the in-process values wire-exact).
//!
//! Conventions (REP 103/105): frames `map` (world, ENU, origin at the workspace corner), `odom`
//! (≡ `map` here: the simulator's odometry does not drift), `base_link` (x forward, z up). Stamps
//! carry simulation time: step `k` of the run (counted across episodes) is `k·Δt`.
//!
//! Commands (`cmd_vel`, geometry_msgs/TwistStamped):
//! * frame `base_link` — the continuous action: `linear.x` = speed v, `angular.z` = Δψ/Δt (the
//!   yaw change spread over the step; chosen so that `angular.z·Δt` is exactly Δψ when such a
//!   float exists — always for a power-of-two Δt such as the shipped 0.5 s; otherwise within one
//!   ulp, and lockstep runs are then no longer bit-identical to in-process ones).
//! * frame `map` — the discrete action: `linear.{x,y}` = the world-frame velocity, along one axis;
//!   when it is zero (speed level 0) the direction is the cardinal nearest to the heading
//!   `ψ + angular.z·Δt`.
//!
//! Anything else — NaN, speed above v_max, a turn above |Δψ|max, a velocity off the axes or
//! between speed levels, another frame — is a [`WireError`].

use crate::frames::{BASE_FRAME, LASER_FRAME, MAP_FRAME, ODOM_FRAME};
use crate::tf::{Placement, Pose2};
use sarcoach_advisor::{ActionMask, Advice, Envelope, Features, Regime, Weights};
use sarcoach_core::goal::GoalRef;
use sarcoach_core::{
    Action, Cardinal, CommonParams, ContinuousAction, DiscreteAction, Measurement, Point2,
    UavParams, angle,
};
use sarcoach_msgs as msg;
use sarcoach_sim::{Mission, MissionStep, Observation, Outcome, Task, World};
use std::f64::consts::TAU;

/// Slack on the bounds of a command (m/s, rad): values this close to a bound are accepted.
const BOUND_EPS: f64 = 1e-9;

/// A message that does not translate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    /// A value that is not finite where a number is needed.
    #[error("{field} is {value} (not finite)")]
    NonFinite {
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
    },
    /// A value outside its bounds.
    #[error("{field} = {value} is outside [{min}, {max}]")]
    OutOfBounds {
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// A quaternion that is not a rotation.
    #[error("{field} is not a unit quaternion (‖q‖² = {norm_squared}; taken within {tol} of 1, normalised)", tol = msg::UNIT_QUATERNION_TOLERANCE)]
    NotUnit {
        /// Field.
        field: &'static str,
        /// Its ‖q‖².
        norm_squared: f64,
    },
    /// An unknown frame.
    #[error(
        "frame_id `{0}` is neither `map` (discrete: world velocity) nor `base_link` (continuous: speed, yaw rate)"
    )]
    Frame(String),
    /// A discrete command off the axes or between speed levels.
    #[error(
        "world velocity ({vx}, {vy}) is not one of the discrete actions (one axis, a speed level)"
    )]
    NotDiscrete {
        /// x velocity.
        vx: f64,
        /// y velocity.
        vy: f64,
    },
    /// A scan that cannot be read.
    #[error(transparent)]
    Scan(#[from] sarcoach_core::scan::ScanError),
    /// Goals and visited flags of different lengths, or an unknown code.
    #[error("{0}")]
    Inconsistent(String),
}

fn header(stamp: msg::Time, frame: &str) -> msg::Header {
    msg::Header {
        stamp,
        frame_id: frame.to_string(),
    }
}

fn point(p: &Point2<f64>) -> msg::Point {
    msg::Point {
        x: p.x,
        y: p.y,
        z: 0.0,
    }
}

fn finite(field: &'static str, value: f64) -> Result<f64, WireError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(WireError::NonFinite { field, value })
    }
}

fn point2(field: &'static str, p: &msg::Point) -> Result<Point2<f64>, WireError> {
    Ok(Point2::new(finite(field, p.x)?, finite(field, p.y)?))
}

/// LaserScan of the ranges of `m` (ray `i` at bearing `i·2π/N`; no return within R_max → +∞, as
/// REP 117 asks).
pub fn scan_msg(stamp: msg::Time, m: &Measurement, common: &CommonParams) -> msg::LaserScan {
    let n = m.ranges.len().max(1);
    let inc = TAU / n as f64;
    let max = common.lidar.max_range_m;
    msg::LaserScan {
        header: header(stamp, BASE_FRAME),
        angle_min: 0.0,
        angle_max: (inc * (n - 1) as f64) as f32,
        angle_increment: inc as f32,
        time_increment: 0.0,
        scan_time: common.uav.time_step_s as f32,
        range_min: 0.0,
        range_max: max as f32,
        ranges: m
            .ranges
            .iter()
            .map(|&r| if r >= max { f32::INFINITY } else { r as f32 })
            .collect(),
        intensities: Vec::new(),
    }
}

/// The ranges of any LaserScan at the paper's N_θ bearings (`sarcoach_core::scan`, §G17):
/// REP 117 readings, any number of rays and field of view, from a laser whose frame is at
/// `base_laser` on the body (tf, §G18); a sector no valid ray falls in reads `unobserved` m. Our
/// own scans pass through unchanged.
pub fn ranges_from_scan(
    s: &msg::LaserScan,
    common: &CommonParams,
    unobserved: f64,
    base_laser: &Pose2,
) -> Result<Vec<f64>, WireError> {
    Ok(sectors_from_scan(s, common, unobserved, base_laser)?.ranges)
}

/// [`ranges_from_scan`] with which sectors a valid reading fell in (the advisor's regime is that
/// of the observed ones, §G19).
pub fn sectors_from_scan(
    s: &msg::LaserScan,
    common: &CommonParams,
    unobserved: f64,
    base_laser: &Pose2,
) -> Result<sarcoach_core::scan::Sectors, WireError> {
    let g = sarcoach_core::scan::ScanGeometry {
        angle_min: f64::from(s.angle_min),
        angle_increment: f64::from(s.angle_increment),
        range_min: f64::from(s.range_min),
        range_max: f64::from(s.range_max),
        mount_yaw: base_laser.yaw,
        mount_x: base_laser.x,
        mount_y: base_laser.y,
    };
    Ok(sarcoach_core::scan::to_sectors(
        &g,
        &s.ranges,
        common.lidar.num_rays,
        common.lidar.max_range_m,
        unobserved,
    )?)
}

/// Odometry at `position` with true yaw `yaw` and forward speed `speed`.
pub fn odom_msg(stamp: msg::Time, position: &Point2<f64>, yaw: f64, speed: f64) -> msg::Odometry {
    let mut o = msg::Odometry {
        header: header(stamp, ODOM_FRAME),
        child_frame_id: BASE_FRAME.to_string(),
        ..Default::default()
    };
    o.pose.pose.position = point(position);
    o.pose.pose.orientation = msg::Quaternion::from_yaw(yaw);
    o.twist.twist.linear.x = speed;
    o
}

/// BatteryState with state of charge `b` (the paper's b, as `percentage` ∈ [0, 1]).
pub fn battery_msg(stamp: msg::Time, b: f64) -> msg::BatteryState {
    msg::BatteryState {
        header: header(stamp, BASE_FRAME),
        voltage: f32::NAN,
        temperature: f32::NAN,
        current: f32::NAN,
        charge: f32::NAN,
        capacity: f32::NAN,
        design_capacity: f32::NAN,
        percentage: b as f32,
        power_supply_status: 2, // DISCHARGING
        power_supply_health: 0,
        power_supply_technology: 0,
        present: true,
        ..Default::default()
    }
}

/// `tf`: the vehicle's pose as the transform `odom` → `base_link` (true yaw).
pub fn tf_msg(stamp: msg::Time, position: &Point2<f64>, yaw: f64) -> msg::TFMessage {
    msg::TFMessage {
        transforms: vec![msg::TransformStamped {
            header: header(stamp, ODOM_FRAME),
            child_frame_id: BASE_FRAME.to_string(),
            transform: msg::Transform {
                translation: msg::Vector3 {
                    x: position.x,
                    y: position.y,
                    z: 0.0,
                },
                rotation: msg::Quaternion::from_yaw(yaw),
            },
        }],
    }
}

fn transform(parent: &str, child: &str, stamp: msg::Time, p: &Pose2) -> msg::TransformStamped {
    msg::TransformStamped {
        header: header(stamp, parent),
        child_frame_id: child.to_string(),
        transform: msg::Transform {
            translation: msg::Vector3 {
                x: p.x,
                y: p.y,
                z: 0.0,
            },
            rotation: msg::Quaternion::from_yaw(p.yaw),
        },
    }
}

/// Where a simulated vehicle's frames are (simulator `graph.odom_in_map`, `graph.laser_yaw_deg`,
/// §G18): its odometry frame in the map and its laser's yaw on the body, in whole rays.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SimFrames {
    /// `map` → `odom`.
    pub odom_in_map: Pose2,
    /// The laser's yaw on the body, in rays of 2π/N_θ (0: scans in `base_link`).
    pub laser_rays: usize,
}

impl SimFrames {
    /// The pose `(position, yaw)` given in the map, in the odometry frame (exact for the identity).
    pub fn in_odom(&self, position: &Point2<f64>, yaw: f64) -> (Point2<f64>, f64) {
        let p = self.odom_in_map.inverse().then(&Pose2 {
            x: position.x,
            y: position.y,
            yaw,
        });
        (
            Point2::new(p.x, p.y),
            if self.odom_in_map.yaw == 0.0 {
                yaw
            } else {
                angle::wrap(p.yaw)
            },
        )
    }

    /// The scan of `m` as its laser reads it: in `base_link`, or — turned by `laser_rays` — in
    /// `laser`, ray `i` reading body bearing `i + laser_rays`.
    pub fn scan_msg(
        &self,
        stamp: msg::Time,
        m: &Measurement,
        common: &CommonParams,
    ) -> msg::LaserScan {
        let mut s = scan_msg(stamp, m, common);
        if self.laser_rays != 0 {
            s.header.frame_id = LASER_FRAME.to_string();
            let n = s.ranges.len().max(1);
            s.ranges.rotate_left(self.laser_rays % n);
        }
        s
    }

    /// `tf_static`: `map` → `odom`, and `base_link` → `laser` when the laser is turned.
    pub fn tf_static_msg(&self, stamp: msg::Time, num_rays: usize) -> msg::TFMessage {
        let mut transforms = vec![transform(MAP_FRAME, ODOM_FRAME, stamp, &self.odom_in_map)];
        if self.laser_rays != 0 {
            let yaw = self.laser_rays as f64 * TAU / num_rays.max(1) as f64;
            transforms.push(transform(
                BASE_FRAME,
                LASER_FRAME,
                stamp,
                &Pose2 {
                    yaw,
                    ..Pose2::IDENTITY
                },
            ));
        }
        msg::TFMessage { transforms }
    }
}

/// PointStamped of the target.
pub fn target_msg(stamp: msg::Time, p: &Point2<f64>) -> msg::PointStamped {
    msg::PointStamped {
        header: header(stamp, MAP_FRAME),
        point: point(p),
    }
}

/// MissionState code of an outcome (`None`: running).
pub fn outcome_code(o: Option<Outcome>) -> u8 {
    match o {
        None => msg::MissionState::RUNNING,
        Some(Outcome::Success) => msg::MissionState::SUCCESS,
        Some(Outcome::Collision) => msg::MissionState::COLLISION,
        Some(Outcome::BatteryDepleted) => msg::MissionState::BATTERY_DEPLETED,
        Some(Outcome::Timeout) => msg::MissionState::TIMEOUT,
    }
}

/// The outcome of a MissionState code.
pub fn outcome_from_code(c: u8) -> Result<Option<Outcome>, WireError> {
    Ok(match c {
        msg::MissionState::RUNNING => None,
        msg::MissionState::SUCCESS => Some(Outcome::Success),
        msg::MissionState::COLLISION => Some(Outcome::Collision),
        msg::MissionState::BATTERY_DEPLETED => Some(Outcome::BatteryDepleted),
        msg::MissionState::TIMEOUT => Some(Outcome::Timeout),
        other => {
            return Err(WireError::Inconsistent(format!(
                "mission outcome code {other} is unknown"
            )));
        }
    })
}

/// What a MissionState says of the step that led to it (the Gymnasium step contract).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepResult {
    /// The episode's outcome, when the step ended it.
    pub outcome: Option<Outcome>,
    /// r_t.
    pub reward: f64,
    /// A true terminal state.
    pub terminated: bool,
    /// Cut by the horizon.
    pub truncated: bool,
    /// The return so far.
    pub episode_return: f64,
}

/// The step result of a MissionState, checked: a finite reward and return, and `terminated` /
/// `truncated` as the outcome implies (terminated: success, collision, depletion; truncated:
/// timeout; neither while running).
pub fn step_result_from(m: &msg::MissionState) -> Result<StepResult, WireError> {
    let outcome = outcome_from_code(m.outcome)?;
    let (terminated, truncated) = (
        outcome.is_some_and(Outcome::terminates),
        outcome == Some(Outcome::Timeout),
    );
    if (m.terminated, m.truncated) != (terminated, truncated) {
        return Err(WireError::Inconsistent(format!(
            "mission outcome code {} with terminated = {}, truncated = {} (expected {terminated}, {truncated})",
            m.outcome, m.terminated, m.truncated
        )));
    }
    Ok(StepResult {
        outcome,
        reward: finite("mission.reward", m.reward)?,
        terminated,
        truncated,
        episode_return: finite("mission.episode_return", m.episode_return)?,
    })
}

/// What a MissionState says of the mission's progress, from an observation (the simulator) or a
/// [`Mission`] (the mission node).
#[derive(Debug, Clone, Copy)]
pub struct MissionView<'a> {
    /// Steps so far.
    pub step: u32,
    /// Delivery goals.
    pub goals: &'a [Point2<f64>],
    /// Visited flags.
    pub visited: &'a [bool],
    /// Terminal destination.
    pub terminal: Point2<f64>,
    /// Observed target.
    pub target: Option<Point2<f64>>,
}

impl<'a> From<&'a Observation> for MissionView<'a> {
    fn from(o: &'a Observation) -> Self {
        MissionView {
            step: o.step,
            goals: &o.goals,
            visited: &o.visited,
            terminal: o.terminal,
            target: o.target,
        }
    }
}

impl<'a> MissionView<'a> {
    /// The view of `m` with the target as last observed.
    pub fn of(m: &'a Mission) -> Self {
        MissionView {
            step: m.steps(),
            goals: m.goals(),
            visited: m.visited(),
            terminal: m.terminal(),
            target: m.view().target,
        }
    }
}

/// MissionState of mission `o` in episode `episode`: `judged` is what the mission decided of the
/// step that led here (`None` at step 0), `ret` the return so far.
pub fn mission_msg<'a>(
    stamp: msg::Time,
    episode: u32,
    o: impl Into<MissionView<'a>>,
    judged: Option<&MissionStep>,
    ret: f64,
    executed: Option<&msg::TwistStamped>,
) -> msg::MissionState {
    let o = o.into();
    msg::MissionState {
        held: executed.is_none(),
        executed_stamp: executed.map(|c| c.header.stamp).unwrap_or_default(),
        executed: executed.map(|c| c.twist).unwrap_or_default(),
        header: header(stamp, MAP_FRAME),
        episode,
        step: o.step,
        goals: o.goals.iter().map(point).collect(),
        visited: o.visited.to_vec(),
        terminal: point(&o.terminal),
        has_target: o.target.is_some(),
        target: o.target.as_ref().map(point).unwrap_or_default(),
        outcome: outcome_code(judged.and_then(|j| j.outcome)),
        episode_return: ret,
        reward: judged.map_or(0.0, |j| j.reward),
        terminated: judged.is_some_and(|j| j.terminated),
        truncated: judged.is_some_and(|j| j.truncated),
    }
}

/// OccupancyGrid of a world: 1 m cells, row-major from the corner at the origin, 0 free / 100
/// occupied.
pub fn map_msg(stamp: msg::Time, world: &World) -> msg::OccupancyGrid {
    let n = world.grid.side();
    let mut data = Vec::with_capacity(n * n);
    for j in 0..n as i64 {
        for i in 0..n as i64 {
            data.push(if world.grid.is_occupied(i, j) { 100 } else { 0 });
        }
    }
    msg::OccupancyGrid {
        header: header(stamp, MAP_FRAME),
        info: msg::MapMetaData {
            map_load_time: stamp,
            resolution: 1.0,
            width: n as u32,
            height: n as u32,
            origin: msg::Pose::default(),
        },
        data,
    }
}

/// The measured state of one step's scan, odometry and battery, in the map (`place`: the step's
/// transforms, §G18).
pub fn measurement_from(
    scan: &msg::LaserScan,
    odom: &msg::Odometry,
    battery: &msg::BatteryState,
    common: &CommonParams,
    unobserved: f64,
    place: &Placement,
) -> Result<Measurement, WireError> {
    Ok(measured(scan, odom, battery, common, unobserved, place)?.0)
}

/// [`measurement_from`] with the scan's observed mask (which sectors a valid reading fell in).
fn measured(
    scan: &msg::LaserScan,
    odom: &msg::Odometry,
    battery: &msg::BatteryState,
    common: &CommonParams,
    unobserved: f64,
    place: &Placement,
) -> Result<(Measurement, Vec<bool>), WireError> {
    let q = &odom.pose.pose.orientation;
    for (field, v) in [
        ("odom.orientation", q.x),
        ("odom.orientation", q.y),
        ("odom.orientation", q.z),
        ("odom.orientation", q.w),
    ] {
        finite(field, v)?;
    }
    // A zero or scaled quaternion is no rotation (its yaw formula would change the flight).
    let yaw = q.unit_yaw().ok_or(WireError::NotUnit {
        field: "odom.pose.pose.orientation",
        norm_squared: q.norm_squared(),
    })?;
    let in_odom = point2("odom.position", &odom.pose.pose.position)?;
    let (x, y) = place.map_odom.apply(in_odom.x, in_odom.y);
    // The yaw is wrapped only when turned: wrapping an angle already in (−π, π] could round it.
    let heading = if place.map_odom.yaw == 0.0 {
        yaw
    } else {
        angle::wrap(place.map_odom.yaw + yaw)
    };
    let speed = finite("odom.twist.linear.x", odom.twist.twist.linear.x)?;
    // BatteryState: NaN is "unknown" (no state of charge to act on: refused like any unusable
    // input); a percentage outside [0, 1] no battery reports (2.0 would read as full, −1 as
    // depleted).
    let battery = finite("battery.percentage", f64::from(battery.percentage))?;
    if !(0.0..=1.0).contains(&battery) {
        return Err(WireError::OutOfBounds {
            field: "battery.percentage",
            value: battery,
            min: 0.0,
            max: 1.0,
        });
    }
    let sectors = sectors_from_scan(scan, common, unobserved, &place.base_laser)?;
    Ok((
        Measurement {
            position: Point2::new(x, y),
            heading,
            speed,
            battery,
            ranges: sectors.ranges,
        },
        sectors.observed,
    ))
}

/// The position of an observed target in the map.
pub fn target_from(t: &msg::PointStamped, place: &Placement) -> Result<Point2<f64>, WireError> {
    let p = point2("target.point", &t.point)?;
    let (x, y) = place.map_target.apply(p.x, p.y);
    Ok(Point2::new(x, y))
}

/// The observation the advisor and learner act on, from one step's messages.
pub fn observation_from(
    scan: &msg::LaserScan,
    odom: &msg::Odometry,
    battery: &msg::BatteryState,
    mission: &msg::MissionState,
    common: &CommonParams,
    unobserved: f64,
    place: &Placement,
) -> Result<Observation, WireError> {
    Ok(observation_seen_from(scan, odom, battery, mission, common, unobserved, place)?.0)
}

/// [`observation_from`] with the scan's observed mask, for the advisor (§G19).
pub fn observation_seen_from(
    scan: &msg::LaserScan,
    odom: &msg::Odometry,
    battery: &msg::BatteryState,
    mission: &msg::MissionState,
    common: &CommonParams,
    unobserved: f64,
    place: &Placement,
) -> Result<(Observation, Vec<bool>), WireError> {
    if mission.goals.len() != mission.visited.len() {
        return Err(WireError::Inconsistent(format!(
            "mission has {} goals but {} visited flags",
            mission.goals.len(),
            mission.visited.len()
        )));
    }
    let (measurement, observed) = measured(scan, odom, battery, common, unobserved, place)?;
    let goals = mission
        .goals
        .iter()
        .map(|g| point2("mission.goals", g))
        .collect::<Result<Vec<_>, _>>()?;
    let target = if mission.has_target {
        Some(point2("mission.target", &mission.target)?)
    } else {
        None
    };
    let obs = Observation {
        step: mission.step,
        measurement,
        task: if mission.has_target {
            Task::MovingTarget
        } else {
            Task::MultiGoal
        },
        goals,
        visited: mission.visited.clone(),
        terminal: point2("mission.terminal", &mission.terminal)?,
        target,
    };
    Ok((obs, observed))
}

fn regime_code(r: Regime) -> u8 {
    match r {
        Regime::Emergency => msg::Advice::EMERGENCY,
        Regime::Avoidance => msg::Advice::AVOIDANCE,
        Regime::Nominal => msg::Advice::NOMINAL,
    }
}

fn ids(m: ActionMask) -> Vec<u8> {
    m.ids().map(|i| i as u8).collect()
}

fn mask(field: &str, ids: &[u8], n_actions: usize) -> Result<ActionMask, WireError> {
    let mut m = ActionMask::default();
    for &i in ids {
        if usize::from(i) >= n_actions {
            return Err(WireError::Inconsistent(format!(
                "advice.{field}: action id {i} is not below {n_actions}"
            )));
        }
        m.insert(usize::from(i));
    }
    Ok(m)
}

/// The Advice message of `a` for step `step`.
pub fn advice_msg(stamp: msg::Time, step: u32, a: &Advice) -> msg::Advice {
    let f = &a.features;
    msg::Advice {
        header: header(stamp, MAP_FRAME),
        step,
        regime: regime_code(a.regime),
        d_min: f.d_min,
        advised_heading: a.advised_heading,
        speed_cap: a.speed_cap,
        sector_half_width: a.sector_half_width,
        active_goal: point(&a.active_goal),
        recommended: ids(a.recommended),
        avoided: ids(a.avoided),
        w_avoid: a.weights.avoid,
        w_rec: a.weights.recommend,
        w_exp: a.weights.explore,
        nearest_bearing: f.nearest_bearing,
        goal_bearing: f.goal_bearing,
        goal_distance: f.goal_distance,
        free_heading: f.free_heading,
        repulsive_heading: f.repulsive_heading,
        discrete_speed_cap: a.discrete_speed_cap,
        active_goal_index: match a.active_goal_ref {
            Some(GoalRef::Delivery(k)) => i32::try_from(k).unwrap_or(i32::MAX),
            Some(GoalRef::Terminal) => -1,
            None => -2,
        },
        goal_switched: a.goal_switched,
        r_stop: a.envelope.r_stop,
        clearance_window_half_width: a.envelope.window_half_width,
        swept_radius: a.envelope.swept_radius,
        risk: a.risk,
    }
}

/// The core advice of an Advice message (the inverse of [`advice_msg`]).
pub fn advice_from_msg(m: &msg::Advice, uav: &UavParams) -> Result<Advice, WireError> {
    let n = 4 * usize::from(uav.discrete_speed_levels);
    let regime = match m.regime {
        msg::Advice::EMERGENCY => Regime::Emergency,
        msg::Advice::AVOIDANCE => Regime::Avoidance,
        msg::Advice::NOMINAL => Regime::Nominal,
        other => {
            return Err(WireError::Inconsistent(format!(
                "advice regime code {other} is unknown"
            )));
        }
    };
    for (field, v) in [
        ("advice.d_min", m.d_min),
        ("advice.advised_heading", m.advised_heading),
        ("advice.speed_cap", m.speed_cap),
        ("advice.sector_half_width", m.sector_half_width),
        ("advice.w_avoid", m.w_avoid),
        ("advice.w_rec", m.w_rec),
        ("advice.w_exp", m.w_exp),
    ] {
        finite(field, v)?;
    }
    // The envelope and the risk steer the learner's avoided-set test and replay: a value that
    // no advisor can have is refused, not flown.
    for (field, v, ok) in [
        (
            "advice.r_stop",
            m.r_stop,
            m.r_stop > 0.0 && m.r_stop.is_finite(),
        ),
        (
            "advice.clearance_window_half_width",
            m.clearance_window_half_width,
            (0.0..=std::f64::consts::PI).contains(&m.clearance_window_half_width),
        ),
        (
            "advice.swept_radius",
            m.swept_radius,
            m.swept_radius > 0.0 && m.swept_radius.is_finite(),
        ),
        ("advice.risk", m.risk, (0.0..=1.0).contains(&m.risk)),
    ] {
        if !ok {
            return Err(WireError::Inconsistent(format!(
                "{field} = {v} is out of range"
            )));
        }
    }
    Ok(Advice {
        features: Features {
            d_min: m.d_min,
            nearest_bearing: m.nearest_bearing,
            goal_bearing: m.goal_bearing,
            goal_distance: m.goal_distance,
            free_heading: m.free_heading,
            repulsive_heading: m.repulsive_heading,
        },
        regime,
        active_goal: point2("advice.active_goal", &m.active_goal)?,
        active_goal_ref: match m.active_goal_index {
            -2 => None,
            -1 => Some(GoalRef::Terminal),
            k => Some(GoalRef::Delivery(usize::try_from(k).map_err(|_| {
                WireError::Inconsistent(format!("advice.active_goal_index {k}"))
            })?)),
        },
        goal_switched: m.goal_switched,
        advised_heading: m.advised_heading,
        speed_cap: m.speed_cap,
        discrete_speed_cap: m.discrete_speed_cap,
        sector_half_width: m.sector_half_width,
        weights: Weights {
            avoid: m.w_avoid,
            recommend: m.w_rec,
            explore: m.w_exp,
        },
        recommended: mask("recommended", &m.recommended, n)?,
        avoided: mask("avoided", &m.avoided, n)?,
        envelope: Envelope {
            r_stop: m.r_stop,
            window_half_width: m.clearance_window_half_width,
            swept_radius: m.swept_radius,
        },
        risk: m.risk,
    })
}

/// A yaw rate `w` with `w·Δt == turn` exactly when such a float is within a few ulps of
/// `turn/Δt` (always for a power-of-two Δt), else the nearest one.
fn yaw_rate_for(turn: f64, dt: f64) -> f64 {
    let w = turn / dt;
    if w * dt == turn || !w.is_finite() || w == 0.0 {
        return w;
    }
    let mut up = w;
    let mut down = w;
    for _ in 0..8 {
        up = up.next_up();
        down = down.next_down();
        for c in [up, down] {
            if c * dt == turn {
                return c;
            }
        }
    }
    w
}

/// The `cmd_vel` of an action taken at true yaw `yaw` (the stamp is the observation's).
pub fn cmd_msg(stamp: msg::Time, action: &Action, yaw: f64, uav: &UavParams) -> msg::TwistStamped {
    let dt = uav.time_step_s;
    let mut t = msg::TwistStamped::default();
    t.header.stamp = stamp;
    match action {
        Action::Continuous(c) => {
            t.header.frame_id = BASE_FRAME.to_string();
            t.twist.linear.x = c.speed_mps;
            t.twist.angular.z = yaw_rate_for(c.yaw_change_rad, dt);
        }
        Action::Discrete(d) => {
            t.header.frame_id = MAP_FRAME.to_string();
            let v = d.speed(uav);
            let (vx, vy) = match d.direction {
                Cardinal::Up => (0.0, v),
                Cardinal::Down => (0.0, -v),
                Cardinal::Left => (-v, 0.0),
                Cardinal::Right => (v, 0.0),
            };
            t.twist.linear.x = vx;
            t.twist.linear.y = vy;
            t.twist.angular.z = angle::diff(d.direction.heading(), yaw) / dt;
        }
    }
    t
}

/// A hold: zero forward speed and yaw rate in `base_link`, which any vehicle — and our simulator,
/// whatever its action space — reads as "stay where you are".
pub fn hold_msg(stamp: msg::Time) -> msg::TwistStamped {
    msg::TwistStamped {
        header: header(stamp, BASE_FRAME),
        ..Default::default()
    }
}

fn nearest_cardinal(heading: f64) -> Cardinal {
    let mut best = Cardinal::ALL[0];
    for c in Cardinal::ALL {
        if angle::distance(c.heading(), heading) < angle::distance(best.heading(), heading) {
            best = c;
        }
    }
    best
}

/// The action a `cmd_vel` commands at true yaw `yaw` (module docs give the rules).
pub fn action_from_cmd(
    t: &msg::TwistStamped,
    yaw: f64,
    uav: &UavParams,
) -> Result<Action, WireError> {
    let dt = uav.time_step_s;
    let tw = &t.twist;
    for (field, v) in [
        ("linear.x", tw.linear.x),
        ("linear.y", tw.linear.y),
        ("linear.z", tw.linear.z),
        ("angular.x", tw.angular.x),
        ("angular.y", tw.angular.y),
        ("angular.z", tw.angular.z),
    ] {
        finite(field, v)?;
    }
    let vmax = uav.v_max_mps;
    match t.header.frame_id.as_str() {
        BASE_FRAME => {
            let (v, turn) = (tw.linear.x, tw.angular.z * dt);
            let max_turn = uav.yaw_change_max_rad();
            if !(-BOUND_EPS..=vmax + BOUND_EPS).contains(&v) {
                return Err(WireError::OutOfBounds {
                    field: "linear.x",
                    value: v,
                    min: 0.0,
                    max: vmax,
                });
            }
            if turn.abs() > max_turn + BOUND_EPS {
                return Err(WireError::OutOfBounds {
                    field: "angular.z",
                    value: tw.angular.z,
                    min: -max_turn / dt,
                    max: max_turn / dt,
                });
            }
            if tw.linear.y != 0.0 || tw.linear.z != 0.0 {
                return Err(WireError::OutOfBounds {
                    field: "linear.y/z",
                    value: tw.linear.y.abs().max(tw.linear.z.abs()),
                    min: 0.0,
                    max: 0.0,
                });
            }
            Ok(Action::Continuous(ContinuousAction {
                speed_mps: v.clamp(0.0, vmax),
                yaw_change_rad: turn.clamp(-max_turn, max_turn),
            }))
        }
        MAP_FRAME => {
            let (vx, vy) = (tw.linear.x, tw.linear.y);
            let not = || WireError::NotDiscrete { vx, vy };
            let (direction, speed) = match (vx == 0.0, vy == 0.0) {
                (true, true) => (nearest_cardinal(yaw + tw.angular.z * dt), 0.0),
                (false, true) => (
                    if vx > 0.0 {
                        Cardinal::Right
                    } else {
                        Cardinal::Left
                    },
                    vx.abs(),
                ),
                (true, false) => (
                    if vy > 0.0 {
                        Cardinal::Up
                    } else {
                        Cardinal::Down
                    },
                    vy.abs(),
                ),
                (false, false) => return Err(not()),
            };
            let step = uav.speed_level_step_mps();
            let level = (speed / step).round();
            if (speed - level * step).abs() > BOUND_EPS
                || level >= f64::from(uav.discrete_speed_levels)
            {
                return Err(not());
            }
            Ok(Action::Discrete(DiscreteAction {
                direction,
                level: level as u8,
            }))
        }
        other => Err(WireError::Frame(other.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::stamp;

    fn uav() -> UavParams {
        UavParams {
            v_max_mps: 4.0,
            yaw_change_max_deg: 30.0,
            time_step_s: 0.5,
            body_radius_m: 0.25,
            discrete_speed_levels: 5,
        }
    }

    /// Env observations and advisor advice survive the messages bit for bit, for both missions.
    #[test]
    fn observations_and_advice_round_trip_exactly() {
        let dir = sarcoach_config::source_dir();
        let mut p = sarcoach_config::load(&sarcoach_config::default_files(&dir)).unwrap();
        for task in [Task::MultiGoal, Task::MovingTarget] {
            p.simulator.scenario.task = task;
            let mut env = sarcoach_sim::Env::new(p.common.clone(), p.simulator.clone()).unwrap();
            let mut advisor =
                sarcoach_advisor::Advisor::new(p.advisor.clone(), p.common.clone()).unwrap();
            let mut obs = env.reset(11).unwrap();
            for k in 0..60u64 {
                let t = stamp(k, p.common.uav.time_step_s);
                let m = &obs.measurement;
                let back = observation_from(
                    &scan_msg(t, m, &p.common),
                    &odom_msg(t, &m.position, env.yaw().unwrap(), m.speed),
                    &battery_msg(t, m.battery),
                    &mission_msg(t, 0, &obs, None, 0.0, None),
                    &p.common,
                    0.0,
                    &Placement::default(),
                )
                .unwrap();
                assert_eq!(back, obs, "{task:?} step {k}");
                let advice = advisor.advise(&obs.measurement, &obs.task_view());
                assert_eq!(
                    advice_from_msg(&advice_msg(t, obs.step, &advice), &p.common.uav).unwrap(),
                    advice
                );
                let action = advisor.reader().act(
                    &advice,
                    &obs.measurement,
                    sarcoach_core::ActionSpace::Continuous,
                );
                let step = env.step(&action).unwrap();
                if step.info.outcome.is_some() {
                    break;
                }
                obs = step.observation;
            }
        }
    }

    /// The advice's envelope and risk reach the learner: an advisor with r_stop 1.5 m (a `-p` on
    /// the advisor node alone) gives a learner-side reader that avoids what that advisor avoids,
    /// not what Table I's 1.0 m would; values no advisor can have are refused, named.
    #[test]
    fn the_envelope_travels_and_impossible_ones_are_refused() {
        let dir = sarcoach_config::source_dir();
        let p = sarcoach_config::load(&sarcoach_config::default_files(&dir)).unwrap();
        let mut ap = p.advisor.clone();
        ap.clearance.r_stop_m = 1.5;
        let mut advisor = sarcoach_advisor::Advisor::new(ap, p.common.clone()).unwrap();
        // Heading east, something 3.2 m ahead: 3 m/s straight on ends 1.7 m from it — clear of
        // r_stop = 1.5 at the advisor, so allowed; at 3.6 m/s it ends 1.4 m away: avoided under
        // 1.5, allowed under 1.0 (Table I).
        let mut ranges = vec![10.0; 36];
        ranges[0] = 3.2;
        let m = sarcoach_core::Measurement {
            position: sarcoach_core::Point2::new(50.0, 50.0),
            heading: 0.0,
            speed: 0.0,
            battery: 1.0,
            ranges,
        };
        let advice = advisor.advise(
            &m,
            &sarcoach_core::TaskView::MovingTarget {
                target: sarcoach_core::Point2::new(90.0, 50.0),
            },
        );
        let wire = advice_msg(stamp(3, 0.5), 3, &advice);
        assert_eq!((wire.r_stop, wire.risk), (1.5, 0.0));
        let back = advice_from_msg(&wire, &p.common.uav).unwrap();
        let reader = sarcoach_advisor::AdviceReader::new(&p.common);
        let straight = |v: f64| {
            Action::Continuous(ContinuousAction {
                speed_mps: v,
                yaw_change_rad: 0.0,
            })
        };
        assert!(!reader.is_avoided(&back, &m, &straight(3.0)));
        assert!(reader.is_avoided(&back, &m, &straight(3.6)));
        let mut table1 = back;
        table1.envelope.r_stop = 1.0;
        assert!(
            !reader.is_avoided(&table1, &m, &straight(3.6)),
            "the test reads the advice's r_stop"
        );
        for (field, set) in [
            (
                "advice.r_stop",
                (|w: &mut msg::Advice| w.r_stop = 0.0) as fn(&mut msg::Advice),
            ),
            ("advice.r_stop", |w| w.r_stop = f64::NAN),
            ("advice.clearance_window_half_width", |w| {
                w.clearance_window_half_width = -0.1
            }),
            ("advice.swept_radius", |w| w.swept_radius = f64::INFINITY),
            ("advice.risk", |w| w.risk = 1.5),
            ("advice.risk", |w| w.risk = f64::NAN),
        ] {
            let mut bad = wire.clone();
            set(&mut bad);
            let e = advice_from_msg(&bad, &p.common.uav)
                .unwrap_err()
                .to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
    }

    /// Reward, return, outcome and the terminated/truncated split survive MissionState exactly,
    /// along whole episodes that end in each way the advisor reaches; inconsistent flags are refused.
    #[test]
    fn step_results_round_trip_and_inconsistent_flags_are_refused() {
        let dir = sarcoach_config::source_dir();
        let mut p = sarcoach_config::load(&sarcoach_config::default_files(&dir)).unwrap();
        p.common.mission.max_steps = 150;
        let mut ends = std::collections::BTreeSet::new();
        for (task, seed) in [
            (Task::MultiGoal, 1),
            (Task::MovingTarget, 2),
            (Task::MovingTarget, 5),
            (Task::MultiGoal, 7),
        ] {
            p.simulator.scenario.task = task;
            let mut env = sarcoach_sim::Env::new(p.common.clone(), p.simulator.clone()).unwrap();
            let mut advisor =
                sarcoach_advisor::Advisor::new(p.advisor.clone(), p.common.clone()).unwrap();
            let mut obs = env.reset(seed).unwrap();
            let mut sum = 0.0;
            loop {
                let advice = advisor.advise(&obs.measurement, &obs.task_view());
                let step = env
                    .step(&advisor.reader().act(
                        &advice,
                        &obs.measurement,
                        sarcoach_core::ActionSpace::Continuous,
                    ))
                    .unwrap();
                let judged = step.mission_step();
                let ret = env.mission().unwrap().episode_return();
                sum += step.reward;
                let back = step_result_from(&mission_msg(
                    stamp(1, 0.5),
                    0,
                    &step.observation,
                    Some(&judged),
                    ret,
                    None,
                ))
                .unwrap();
                assert_eq!(
                    back,
                    StepResult {
                        outcome: judged.outcome,
                        reward: step.reward,
                        terminated: step.terminated,
                        truncated: step.truncated,
                        episode_return: ret
                    }
                );
                if let Some(o) = judged.outcome {
                    // The return on the wire is the term-by-term sum: the step sum up to rounding.
                    assert!(
                        (ret - sum).abs() < 1e-9 * sum.abs().max(1.0),
                        "{ret} vs {sum}"
                    );
                    ends.insert(format!("{o:?}"));
                    break;
                }
                obs = step.observation;
            }
        }
        assert!(
            ends.len() >= 2,
            "the episodes end in one way only: {ends:?}"
        );
        let first = mission_msg(
            stamp(0, 0.5),
            0,
            &sarcoach_sim::Env::new(p.common.clone(), p.simulator.clone())
                .unwrap()
                .reset(3)
                .unwrap(),
            None,
            0.0,
            None,
        );
        assert_eq!(
            step_result_from(&first).unwrap(),
            StepResult {
                outcome: None,
                reward: 0.0,
                terminated: false,
                truncated: false,
                episode_return: 0.0
            }
        );
        for (outcome, terminated, truncated) in [
            (msg::MissionState::RUNNING, true, false),
            (msg::MissionState::TIMEOUT, true, false),
            (msg::MissionState::COLLISION, false, false),
            (msg::MissionState::SUCCESS, true, true),
        ] {
            let bad = msg::MissionState {
                outcome,
                terminated,
                truncated,
                ..first.clone()
            };
            let e = step_result_from(&bad).unwrap_err().to_string();
            assert!(
                e.contains(&format!(
                    "outcome code {outcome} with terminated = {terminated}, truncated = {truncated}"
                )),
                "{e}"
            );
        }
        let e = step_result_from(&msg::MissionState {
            reward: f64::NAN,
            ..first
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("mission.reward"), "{e}");
    }

    /// A vehicle's 720-ray scan with NaNs reaches the core at the paper's 36 bearings; the same
    /// scan from a laser frame yawed 90° on the body (tf `base_link` → `laser`) lands 9 sectors on.
    #[test]
    fn a_dense_scan_is_read_at_the_papers_bearings_and_a_laser_frame_is_placed_by_tf() {
        let dir = sarcoach_config::source_dir();
        let p = sarcoach_config::load(&sarcoach_config::default_files(&dir)).unwrap();
        let mut s = msg::LaserScan {
            angle_min: 0.0,
            angle_increment: (TAU / 720.0) as f32,
            range_min: 0.1,
            range_max: 20.0,
            ranges: vec![15.0; 720],
            ..Default::default()
        };
        s.header.frame_id = BASE_FRAME.into();
        s.ranges[180] = 3.5; // 90°: sector 9
        for r in &mut s.ranges[400..420] {
            *r = f32::NAN; // 200°..210°: sector 20 loses half its rays, still seen
        }
        let r = ranges_from_scan(&s, &p.common, 2.0, &Pose2::IDENTITY).unwrap();
        assert_eq!(r.len(), 36);
        assert_eq!(
            (r[9], r[20], r[0]),
            (3.5, 10.0, 10.0),
            "sector minimum, capped at R_max = 10"
        );
        s.header.frame_id = "laser".into();
        let mut frames = crate::tf::Frames::new(crate::tf::Pick::AtStamp);
        let odom = odom_msg(s.header.stamp, &Point2::new(0.0, 0.0), 0.0, 0.0);
        let e = Placement::of(&frames, Some(&s), Some(&odom), None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("no transform from `odom` to `map`") && e.contains("frames known: none"),
            "{e}"
        );
        let mount = msg::TransformStamped {
            header: header(s.header.stamp, BASE_FRAME),
            child_frame_id: "laser".into(),
            transform: msg::Transform {
                rotation: msg::Quaternion::from_yaw(std::f64::consts::FRAC_PI_2),
                ..Default::default()
            },
        };
        let map_odom = msg::TransformStamped {
            header: header(s.header.stamp, MAP_FRAME),
            child_frame_id: ODOM_FRAME.into(),
            transform: msg::Transform::default(),
        };
        frames.insert(
            &msg::TFMessage {
                transforms: vec![map_odom],
            },
            true,
        );
        let e = Placement::of(&frames, Some(&s), Some(&odom), None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("no transform from `laser` to `base_link`"),
            "{e}"
        );
        frames.insert(
            &msg::TFMessage {
                transforms: vec![mount],
            },
            true,
        );
        let place = Placement::of(&frames, Some(&s), Some(&odom), None).unwrap();
        let r = ranges_from_scan(&s, &p.common, 2.0, &place.base_laser).unwrap();
        assert_eq!((r[18], r[29], r[9]), (3.5, 10.0, 10.0));
    }

    /// A vehicle whose odometry frame sits at (7, −3), turned 30°, in the map (tf `map` → `odom`):
    /// its odometry pose, computed by hand from the map pose, is placed back where it is.
    #[test]
    fn odometry_is_placed_in_the_map_by_map_to_odom() {
        let dir = sarcoach_config::source_dir();
        let p = sarcoach_config::load(&sarcoach_config::default_files(&dir)).unwrap();
        let (th, ox, oy) = (30f64.to_radians(), 7.0, -3.0);
        // The vehicle at (10, 2) in the map, heading 100°: in odom, R(−30°)·((10, 2) − (7, −3)).
        let (dx, dy) = (10.0 - ox, 2.0 - oy);
        let in_odom = Point2::new(
            th.cos() * dx + th.sin() * dy,
            -th.sin() * dx + th.cos() * dy,
        );
        let t = stamp(4, p.common.uav.time_step_s);
        let m = Measurement {
            position: Point2::new(10.0, 2.0),
            heading: 100f64.to_radians(),
            speed: 1.0,
            battery: 0.5,
            ranges: vec![5.0; 36],
        };
        let odom = odom_msg(t, &in_odom, 70f64.to_radians(), 1.0);
        let mut frames = crate::tf::Frames::new(crate::tf::Pick::AtStamp);
        let tf = msg::TransformStamped {
            header: header(t, MAP_FRAME),
            child_frame_id: ODOM_FRAME.into(),
            transform: msg::Transform {
                translation: msg::Vector3 {
                    x: ox,
                    y: oy,
                    z: 0.0,
                },
                rotation: msg::Quaternion::from_yaw(th),
            },
        };
        frames.insert(
            &msg::TFMessage {
                transforms: vec![tf],
            },
            false,
        );
        let place = Placement::of(&frames, None, Some(&odom), None).unwrap();
        let back = measurement_from(
            &scan_msg(t, &m, &p.common),
            &odom,
            &battery_msg(t, 0.5),
            &p.common,
            2.0,
            &place,
        )
        .unwrap();
        assert!(
            (back.position - m.position).norm() < 1e-12,
            "{:?}",
            back.position
        );
        assert!((back.heading - m.heading).abs() < 1e-12, "{}", back.heading);
        // A quaternion scaled within tf2's tolerance is normalised (the heading is kept); a zero
        // or doubled one is refused, naming the field.
        let mut scaled = odom.clone();
        let q = &mut scaled.pose.pose.orientation;
        (q.z, q.w) = (q.z * 0.996, q.w * 0.996);
        let near = measurement_from(
            &scan_msg(t, &m, &p.common),
            &scaled,
            &battery_msg(t, 0.5),
            &p.common,
            2.0,
            &place,
        )
        .unwrap();
        assert!((near.heading - m.heading).abs() < 1e-12, "{}", near.heading);
        for (z, w) in [
            (0.0, 0.0),
            (
                2.0 * odom.pose.pose.orientation.z,
                2.0 * odom.pose.pose.orientation.w,
            ),
        ] {
            let mut bad = odom.clone();
            (bad.pose.pose.orientation.z, bad.pose.pose.orientation.w) = (z, w);
            let e = measurement_from(
                &scan_msg(t, &m, &p.common),
                &bad,
                &battery_msg(t, 0.5),
                &p.common,
                2.0,
                &place,
            )
            .unwrap_err()
            .to_string();
            assert!(
                e.starts_with("odom.pose.pose.orientation is not a unit quaternion"),
                "{e}"
            );
        }
        // A state of charge outside [0, 1] or unknown (NaN) is refused, naming the field; 0 and 1 are not.
        for b in [0.0, 1.0] {
            assert_eq!(
                measurement_from(
                    &scan_msg(t, &m, &p.common),
                    &odom,
                    &battery_msg(t, b),
                    &p.common,
                    2.0,
                    &place
                )
                .unwrap()
                .battery,
                b
            );
        }
        for b in [2.0, -1.0, 1.0001, f64::NAN] {
            let e = measurement_from(
                &scan_msg(t, &m, &p.common),
                &odom,
                &battery_msg(t, b),
                &p.common,
                2.0,
                &place,
            )
            .unwrap_err()
            .to_string();
            assert!(e.starts_with("battery.percentage"), "{b}: {e}");
        }
        // The target in the odometry frame, placed likewise.
        let target = msg::PointStamped {
            header: header(t, ODOM_FRAME),
            point: msg::Point {
                x: in_odom.x,
                y: in_odom.y,
                z: 0.0,
            },
        };
        let place = Placement::of(&frames, None, None, Some(&target)).unwrap();
        assert!((target_from(&target, &place).unwrap() - m.position).norm() < 1e-12);
    }

    #[test]
    fn stamps_are_exact_multiples_of_the_step() {
        assert_eq!(
            stamp(3, 0.5),
            msg::Time {
                sec: 1,
                nanosec: 500_000_000
            }
        );
        assert_eq!(
            stamp(7, 0.1),
            msg::Time {
                sec: 0,
                nanosec: 700_000_000
            }
        );
        assert_ne!(stamp(8, 0.5), stamp(9, 0.5));
    }

    #[test]
    fn every_discrete_action_round_trips_from_any_yaw() {
        let u = uav();
        for yaw in [-3.0, -1.0, 0.0, 0.7, 3.1] {
            for d in DiscreteAction::all(5) {
                let a = Action::Discrete(d);
                let t = cmd_msg(stamp(1, 0.5), &a, yaw, &u);
                assert_eq!(t.header.frame_id, "map");
                assert_eq!(
                    action_from_cmd(&t, yaw, &u).unwrap(),
                    a,
                    "{d:?} at yaw {yaw}"
                );
            }
        }
    }

    #[test]
    fn continuous_actions_round_trip_bit_for_bit_for_power_of_two_steps() {
        let mut u = uav();
        for dt in [0.5, 0.25, 1.0] {
            u.time_step_s = dt;
            for k in -100..=100 {
                let c = ContinuousAction {
                    speed_mps: (k + 100) as f64 * 0.0199,
                    yaw_change_rad: k as f64 * 0.005_235_987,
                };
                let a = Action::Continuous(c);
                let t = cmd_msg(stamp(1, dt), &a, 0.3, &u);
                assert_eq!(t.header.frame_id, "base_link");
                assert_eq!(action_from_cmd(&t, 0.3, &u).unwrap(), a, "dt {dt}, {c:?}");
            }
        }
        // Other steps: within one ulp of the yaw change.
        for dt in [0.1, 0.3] {
            u.time_step_s = dt;
            for k in -100..=100 {
                let c = ContinuousAction {
                    speed_mps: 1.0,
                    yaw_change_rad: k as f64 * 0.005_235_987,
                };
                let Action::Continuous(back) = action_from_cmd(
                    &cmd_msg(stamp(1, dt), &Action::Continuous(c), 0.0, &u),
                    0.0,
                    &u,
                )
                .unwrap() else {
                    panic!()
                };
                assert!(
                    (back.yaw_change_rad - c.yaw_change_rad).abs()
                        <= f64::EPSILON * c.yaw_change_rad.abs(),
                    "dt {dt}, {c:?}"
                );
            }
        }
    }

    #[test]
    fn bad_commands_are_errors() {
        let u = uav();
        let cmd = |frame: &str, vx: f64, vy: f64, wz: f64| {
            let mut t = msg::TwistStamped::default();
            t.header.frame_id = frame.into();
            t.twist.linear.x = vx;
            t.twist.linear.y = vy;
            t.twist.angular.z = wz;
            action_from_cmd(&t, 0.0, &u)
        };
        assert!(matches!(
            cmd("base_link", f64::NAN, 0.0, 0.0),
            Err(WireError::NonFinite { .. })
        ));
        assert!(matches!(
            cmd("base_link", 4.5, 0.0, 0.0),
            Err(WireError::OutOfBounds {
                field: "linear.x",
                ..
            })
        ));
        assert!(matches!(
            cmd("base_link", 1.0, 0.0, 2.0),
            Err(WireError::OutOfBounds {
                field: "angular.z",
                ..
            })
        ));
        assert!(matches!(
            cmd("map", 1.0, 1.0, 0.0),
            Err(WireError::NotDiscrete { .. })
        ));
        assert!(matches!(
            cmd("map", 1.5, 0.0, 0.0),
            Err(WireError::NotDiscrete { .. })
        ));
        assert!(matches!(
            cmd("map", 5.0, 0.0, 0.0),
            Err(WireError::NotDiscrete { .. })
        ));
        assert!(matches!(
            cmd("odom", 1.0, 0.0, 0.0),
            Err(WireError::Frame(_))
        ));
        // Level 0 keeps the direction given by the yaw rate: a quarter turn left from east is up.
        assert_eq!(
            cmd("map", 0.0, 0.0, std::f64::consts::FRAC_PI_2 / 0.5).unwrap(),
            Action::Discrete(DiscreteAction {
                direction: Cardinal::Up,
                level: 0
            })
        );
    }
}
