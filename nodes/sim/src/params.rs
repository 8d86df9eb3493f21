//! Parameters of the `simulator` block (`params/simulator.yaml`). Units and sources are documented
//! in the YAML file; here they are typed and checked.

use sarcoach_core::params::{ParamError, ensure, ensure_positive};
use serde::{Deserialize, Serialize};

/// The mission to fly.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    /// Battery-aware multi-goal delivery (§II-C.1).
    MultiGoal,
    /// Moving-target delivery (§II-C.2).
    MovingTarget,
}

impl Task {
    /// Kebab-case name used on the command line and in result files.
    pub fn name(self) -> &'static str {
        match self {
            Task::MultiGoal => "multi-goal",
            Task::MovingTarget => "moving-target",
        }
    }
}

/// World generation (§IV-A).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldParams {
    /// Obstacle occupancy ratio ρ (fraction of cells occupied), in [0, 0.5].
    pub obstacle_density: f64,
    /// Spacing of the obstacle sites in cells: 1 = every cell may be occupied (unit grid).
    pub obstacle_spacing_cells: u32,
    /// Minimum distance between any two of start, goals, terminal and target start, m.
    pub min_separation_m: f64,
    /// Obstacle maps drawn before world generation gives up.
    pub max_generation_attempts: u32,
    /// Draws of one point before the current obstacle map is abandoned.
    pub max_point_draws: u32,
}

/// What the mission asks for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioParams {
    /// Which mission.
    pub task: Task,
    /// Number of delivery goals K (multi-goal).
    pub num_goals: usize,
    /// Target speed v_tar, m/s (moving target; §IV-A uses 1, 2, 3).
    pub target_speed_mps: f64,
}

/// Energy model C(s, a) of eq. (2): `C = hover + speed_coeff · v² + turn · |Δψ| / Δt`, per second,
/// in units of the state of charge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryParams {
    /// b_max, the full state of charge.
    pub capacity: f64,
    /// b_0, the charge at reset.
    pub initial: f64,
    /// Consumption while hovering, 1/s.
    pub hover_rate_per_s: f64,
    /// Coefficient of v², 1/s per (m/s)².
    pub speed_coeff_per_s_per_mps2: f64,
    /// Charge spent per radian of heading change.
    pub turn_cost_per_rad: f64,
}

/// Reward of eqs. (11)–(13), Table I values (λ_p is not in Table I; see docs/design.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardParams {
    /// λ_t, constant step penalty.
    pub step_penalty: f64,
    /// λ_o, near-obstacle penalty per metre inside r_safe.
    pub obstacle_penalty_per_m: f64,
    /// r_safe, m.
    pub safe_distance_m: f64,
    /// λ_p, progress reward per metre closer to the active goal.
    pub progress_reward_per_m: f64,
    /// R_goal, reward for entering a goal's capture region.
    pub goal_reward: f64,
    /// R_all, reward for completing the mission.
    pub mission_reward: f64,
    /// R_col, penalty for a collision.
    pub collision_penalty: f64,
    /// R_bat, penalty for battery depletion.
    pub battery_depletion_penalty: f64,
    /// Δb_thr, per-step battery drop above which λ_b applies.
    pub battery_drop_threshold: f64,
    /// λ_b, penalty per unit of battery drop above Δb_thr.
    pub battery_drop_penalty: f64,
    /// λ_n, moving-target penalty per m/s above v_near within d_near (eq. 13).
    pub near_speed_penalty_per_mps: f64,
}

/// Everything in the `simulator` block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimParams {
    /// World generation.
    pub world: WorldParams,
    /// Mission choice.
    pub scenario: ScenarioParams,
    /// Battery model.
    pub battery: BatteryParams,
    /// Reward.
    pub reward: RewardParams,
}

fn ensure_non_negative(value: f64, constraint: &'static str) -> Result<(), ParamError> {
    ensure(value.is_finite() && value >= 0.0, constraint, || format!("got {value}"))
}

impl SimParams {
    /// Checks every constraint.
    pub fn validate(&self) -> Result<(), ParamError> {
        let w = &self.world;
        ensure(w.obstacle_density.is_finite() && (0.0..=0.5).contains(&w.obstacle_density), "0 <= world.obstacle_density <= 0.5", || format!("got {:?}", w.obstacle_density))?;
        ensure(w.obstacle_spacing_cells >= 1, "world.obstacle_spacing_cells >= 1", || format!("got {:?}", w.obstacle_spacing_cells))?;
        ensure_non_negative(w.min_separation_m, "world.min_separation_m >= 0")?;
        ensure(w.max_generation_attempts >= 1, "world.max_generation_attempts >= 1", || format!("got {:?}", w.max_generation_attempts))?;
        ensure(w.max_point_draws >= 1, "world.max_point_draws >= 1", || format!("got {:?}", w.max_point_draws))?;
        let s = &self.scenario;
        ensure(s.num_goals >= 1, "scenario.num_goals >= 1 (K >= 1)", || format!("got {:?}", s.num_goals))?;
        ensure(s.num_goals <= 64, "scenario.num_goals <= 64", || format!("got {:?}", s.num_goals))?;
        ensure_non_negative(s.target_speed_mps, "scenario.target_speed_mps >= 0")?;
        ensure(s.target_speed_mps <= 100.0, "scenario.target_speed_mps <= 100", || format!("got {:?}", s.target_speed_mps))?;
        let b = &self.battery;
        ensure_positive(b.capacity, "battery.capacity > 0")?;
        // b is the state of charge the graph publishes as BatteryState.percentage, in [0, 1].
        ensure(b.capacity <= 1.0, "battery.capacity <= 1 (b is published as BatteryState.percentage, in [0, 1])", || format!("got {:?}", b.capacity))?;
        ensure(b.initial.is_finite() && b.initial > 0.0 && b.initial <= b.capacity, "0 < battery.initial <= battery.capacity", || format!("initial {}, capacity {}", b.initial, b.capacity))?;
        ensure_non_negative(b.hover_rate_per_s, "battery.hover_rate_per_s >= 0")?;
        ensure_non_negative(b.speed_coeff_per_s_per_mps2, "battery.speed_coeff_per_s_per_mps2 >= 0")?;
        ensure_non_negative(b.turn_cost_per_rad, "battery.turn_cost_per_rad >= 0")?;
        self.reward.validate()
    }
}

impl RewardParams {
    /// Checks every constraint (the mission node validates its `reward` group alone).
    pub fn validate(&self) -> Result<(), ParamError> {
        let r = self;
        for (v, c) in [
            (r.step_penalty, "reward.step_penalty >= 0"),
            (r.obstacle_penalty_per_m, "reward.obstacle_penalty_per_m >= 0"),
            (r.safe_distance_m, "reward.safe_distance_m >= 0"),
            (r.progress_reward_per_m, "reward.progress_reward_per_m >= 0"),
            (r.goal_reward, "reward.goal_reward >= 0"),
            (r.mission_reward, "reward.mission_reward >= 0"),
            (r.collision_penalty, "reward.collision_penalty >= 0"),
            (r.battery_depletion_penalty, "reward.battery_depletion_penalty >= 0"),
            (r.battery_drop_threshold, "reward.battery_drop_threshold >= 0"),
            (r.battery_drop_penalty, "reward.battery_drop_penalty >= 0"),
            (r.near_speed_penalty_per_mps, "reward.near_speed_penalty_per_mps >= 0"),
        ] {
            ensure_non_negative(v, c)?;
        }
        Ok(())
    }
}
