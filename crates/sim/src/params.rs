//! Parameters of the `simulator` block (`params/simulator.yaml`). Units and sources are documented
//! in the YAML file; here they are typed and checked.

use sarcoach_core::params::{Bound, ParamError, Range, check_bounds, ensure, int, real};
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

impl SimParams {
    /// The interval of every numeric key of the block.
    pub fn bounds(&self) -> Vec<Bound> {
        let (w, s, b) = (&self.world, &self.scenario, &self.battery);
        let mut out = vec![
            real(
                "world.obstacle_density",
                w.obstacle_density,
                Range::closed(0.0, 0.5),
                "",
            ),
            int(
                "world.obstacle_spacing_cells",
                w.obstacle_spacing_cells,
                Range::closed(1.0, 100.0),
                "cells",
            ),
            real(
                "world.min_separation_m",
                w.min_separation_m,
                Range::closed(0.0, 1000.0),
                "m",
            ),
            int(
                "world.max_generation_attempts",
                w.max_generation_attempts,
                Range::closed(1.0, 1_000_000.0),
                "",
            ),
            int(
                "world.max_point_draws",
                w.max_point_draws,
                Range::closed(1.0, 10_000_000.0),
                "",
            ),
            int(
                "scenario.num_goals",
                s.num_goals,
                Range::closed(1.0, 64.0),
                "goals",
            ),
            real(
                "scenario.target_speed_mps",
                s.target_speed_mps,
                Range::closed(0.0, 100.0),
                "m/s",
            ),
            // b is the state of charge the graph publishes as BatteryState.percentage, in [0, 1].
            real(
                "battery.capacity",
                b.capacity,
                Range::left_open(0.0, 1.0),
                "",
            ),
            real("battery.initial", b.initial, Range::left_open(0.0, 1.0), ""),
            // At most the whole charge per second (a full battery lasting one second).
            real(
                "battery.hover_rate_per_s",
                b.hover_rate_per_s,
                Range::closed(0.0, 1.0),
                "1/s",
            ),
            real(
                "battery.speed_coeff_per_s_per_mps2",
                b.speed_coeff_per_s_per_mps2,
                Range::closed(0.0, 1.0),
                "1/s per (m/s)^2",
            ),
            real(
                "battery.turn_cost_per_rad",
                b.turn_cost_per_rad,
                Range::closed(0.0, 1.0),
                "1/rad",
            ),
        ];
        out.extend(self.reward.bounds());
        out
    }

    /// Checks every key's interval, then the constraints between keys.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_bounds(&self.bounds())?;
        let b = &self.battery;
        ensure(
            b.initial <= b.capacity,
            "battery.initial <= battery.capacity",
            || format!("initial {}, capacity {}", b.initial, b.capacity),
        )
    }
}

impl RewardParams {
    /// The interval of every key. Rewards and penalties are at most 1e6, so that an episode's
    /// return stays finite and within what an f32 network target can hold.
    pub fn bounds(&self) -> [Bound; 11] {
        let r = self;
        const REWARD: Range = Range::closed(0.0, 1e6);
        [
            real("reward.step_penalty", r.step_penalty, REWARD, ""),
            real(
                "reward.obstacle_penalty_per_m",
                r.obstacle_penalty_per_m,
                REWARD,
                "1/m",
            ),
            real(
                "reward.safe_distance_m",
                r.safe_distance_m,
                Range::closed(0.0, 1000.0),
                "m",
            ),
            real(
                "reward.progress_reward_per_m",
                r.progress_reward_per_m,
                REWARD,
                "1/m",
            ),
            real("reward.goal_reward", r.goal_reward, REWARD, ""),
            real("reward.mission_reward", r.mission_reward, REWARD, ""),
            real("reward.collision_penalty", r.collision_penalty, REWARD, ""),
            real(
                "reward.battery_depletion_penalty",
                r.battery_depletion_penalty,
                REWARD,
                "",
            ),
            real(
                "reward.battery_drop_threshold",
                r.battery_drop_threshold,
                Range::closed(0.0, 1.0),
                "",
            ),
            real(
                "reward.battery_drop_penalty",
                r.battery_drop_penalty,
                REWARD,
                "",
            ),
            real(
                "reward.near_speed_penalty_per_mps",
                r.near_speed_penalty_per_mps,
                REWARD,
                "1/(m/s)",
            ),
        ]
    }

    /// Checks every key's interval (the mission node validates its `reward` group alone).
    pub fn validate(&self) -> Result<(), ParamError> {
        check_bounds(&self.bounds())
    }
}
