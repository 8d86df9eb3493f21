//! Parameters shared by every node (the `/**` block of `params/common.yaml`): the vehicle, the
//! LiDAR and the mission geometry. Values, units and sources are documented in the YAML file;
//! here they are typed and checked.

use serde::{Deserialize, Serialize};

/// A parameter set that breaks one of its constraints.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("constraint `{constraint}` violated: {detail}")]
pub struct ParamError {
    /// The constraint, written as it is checked (e.g. `r_stop_m < r_avoid_m < r_clear_m`).
    pub constraint: &'static str,
    /// The offending values.
    pub detail: String,
}

/// Returns `Err` naming `constraint` unless `ok`.
pub fn ensure(ok: bool, constraint: &'static str, detail: impl FnOnce() -> String) -> Result<(), ParamError> {
    if ok { Ok(()) } else { Err(ParamError { constraint, detail: detail() }) }
}

/// Checks that `value` is finite and strictly positive.
pub fn ensure_positive(value: f64, constraint: &'static str) -> Result<(), ParamError> {
    ensure(value.is_finite() && value > 0.0, constraint, || format!("got {value}"))
}

/// Vehicle: kinematic limits, body size, control period.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavParams {
    /// Maximum speed v_max, m/s (Table I: 4.0).
    pub v_max_mps: f64,
    /// Maximum heading change per step |Δψ|max, degrees (Table I: π/6 = 30°).
    pub yaw_change_max_deg: f64,
    /// Control/simulation period Δt, s.
    pub time_step_s: f64,
    /// Radius of the disk that stands for the airframe, m.
    pub body_radius_m: f64,
    /// Number of discrete speed levels L (§II-A: {0,…,4} → 5).
    pub discrete_speed_levels: u8,
}

impl UavParams {
    /// |Δψ|max in radians.
    #[inline]
    pub fn yaw_change_max_rad(&self) -> f64 {
        self.yaw_change_max_deg.to_radians()
    }

    /// Speed difference between neighbouring discrete levels, m/s.
    #[inline]
    pub fn speed_level_step_mps(&self) -> f64 {
        self.v_max_mps / f64::from(self.discrete_speed_levels.saturating_sub(1).max(1))
    }

    /// Checks the constraints on these values.
    pub fn validate(&self) -> Result<(), ParamError> {
        // Bounds a multirotor can mean (and that keep every per-step quantity finite).
        ensure_positive(self.v_max_mps, "uav.v_max_mps > 0")?;
        ensure(self.v_max_mps <= 100.0, "uav.v_max_mps <= 100", || format!("got {:?}", self.v_max_mps))?;
        ensure_positive(self.time_step_s, "uav.time_step_s > 0")?;
        ensure(self.time_step_s <= 10.0, "uav.time_step_s <= 10", || format!("got {:?}", self.time_step_s))?;
        ensure(self.yaw_change_max_deg.is_finite() && self.yaw_change_max_deg > 0.0 && self.yaw_change_max_deg <= 180.0, "0 < uav.yaw_change_max_deg <= 180", || {
            format!("got {:?}", self.yaw_change_max_deg)
        })?;
        // A free cell's centre must be a collision-free pose, and the disk must fit through a
        // one-cell corridor (the world's 4-connectivity rule relies on both).
        ensure(self.body_radius_m.is_finite() && self.body_radius_m > 0.0 && self.body_radius_m < 0.5, "0 < uav.body_radius_m < 0.5 (half a grid cell)", || format!("got {:?}", self.body_radius_m))?;
        ensure(self.discrete_speed_levels >= 2, "uav.discrete_speed_levels >= 2", || format!("got {:?}", self.discrete_speed_levels))?;
        // 4 directions × the levels are the discrete action ids, kept in a 64-bit set.
        ensure(self.discrete_speed_levels <= 16, "uav.discrete_speed_levels <= 16 (4 × 16 = 64 action ids)", || format!("got {:?}", self.discrete_speed_levels))
    }
}

/// Planar LiDAR.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LidarParams {
    /// Number of rays N_θ over 360° (§II-A: 36).
    pub num_rays: usize,
    /// Maximum range R_max, m (§II-A: 10).
    pub max_range_m: f64,
}

impl LidarParams {
    /// Checks the constraints on these values.
    pub fn validate(&self) -> Result<(), ParamError> {
        ensure(self.num_rays >= 4, "lidar.num_rays >= 4", || format!("got {:?}", self.num_rays))?;
        ensure(self.num_rays <= 4096, "lidar.num_rays <= 4096", || format!("got {:?}", self.num_rays))?;
        ensure_positive(self.max_range_m, "lidar.max_range_m > 0")?;
        ensure(self.max_range_m <= 1000.0, "lidar.max_range_m <= 1000", || format!("got {:?}", self.max_range_m))
    }
}

/// Mission geometry and horizon shared by the simulator, the reward and the advisor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionParams {
    /// Side of the square workspace, m, a whole number of 1 m cells (§IV-A: 100).
    pub workspace_size_m: f64,
    /// Capture radius d_cap, m: a goal is reached when ‖p − g‖ ≤ d_cap.
    pub capture_radius_m: f64,
    /// Near-goal distance d_near, m (Table I: 3.0; advisor cap and eq. 13).
    pub near_goal_distance_m: f64,
    /// Near-goal speed v_near, m/s (Table I: 1.0; advisor cap and eq. 13).
    pub near_goal_speed_mps: f64,
    /// Episode horizon T_max, steps (§IV-A: 800).
    pub max_steps: u32,
}

impl MissionParams {
    /// Number of grid cells along a side.
    #[inline]
    pub fn grid_cells(&self) -> usize {
        self.workspace_size_m as usize
    }

    /// Checks the constraints on these values.
    pub fn validate(&self) -> Result<(), ParamError> {
        ensure(
            self.workspace_size_m.is_finite() && self.workspace_size_m >= 4.0 && self.workspace_size_m <= 4096.0 && self.workspace_size_m.fract() == 0.0,
            "mission.workspace_size_m is a whole number of cells in [4, 4096]",
            || format!("got {:?}", self.workspace_size_m),
        )?;
        ensure_positive(self.capture_radius_m, "mission.capture_radius_m > 0")?;
        ensure_positive(self.near_goal_distance_m, "mission.near_goal_distance_m > 0")?;
        ensure(self.near_goal_speed_mps.is_finite() && self.near_goal_speed_mps >= 0.0, "mission.near_goal_speed_mps >= 0", || format!("got {:?}", self.near_goal_speed_mps))?;
        ensure(self.max_steps >= 1, "mission.max_steps >= 1", || format!("got {:?}", self.max_steps))?;
        ensure(self.max_steps <= 10_000_000, "mission.max_steps <= 10000000", || format!("got {:?}", self.max_steps))
    }
}

/// Everything in the `/**` block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommonParams {
    /// Vehicle.
    pub uav: UavParams,
    /// LiDAR.
    pub lidar: LidarParams,
    /// Mission geometry.
    pub mission: MissionParams,
}

impl CommonParams {
    /// Checks every group and the constraints across groups.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.uav.validate()?;
        self.lidar.validate()?;
        self.mission.validate()?;
        ensure(self.mission.near_goal_speed_mps <= self.uav.v_max_mps, "mission.near_goal_speed_mps <= uav.v_max_mps (eq. 4)", || {
            format!("{} > {}", self.mission.near_goal_speed_mps, self.uav.v_max_mps)
        })
    }
}
