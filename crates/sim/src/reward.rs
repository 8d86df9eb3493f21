//! The reward of eqs. (11)–(13), from measurable quantities only, with its per-term breakdown.
//!
//! `r_t = −λ_t − λ_o·max(0, r_safe − d_min(s_t)) + λ_p·(d_g(s_t) − d_g(s_{t+1}))
//!        + I_goal·R_goal − λ_b·max(0, Δb_t − Δb_thr) + r_term(t) [+ r_near(t)]`
//!
//! Decisions (docs/design.md): the progress term measures both distances to the goal that was
//! active at `t` (its position at `t+1` for the moving target), so capturing a goal is not
//! penalised by the jump to the next one; `R_goal` is paid once per newly captured goal (the
//! terminal and the target count as goals); eq. (13) uses the speed executed by `a_t`.

use crate::params::{RewardParams, Task};
use sarcoach_core::MissionParams;

/// Terminal events of eq. (12).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TerminalEvent {
    /// The mission was completed at t.
    MissionComplete,
    /// A collision occurred at t.
    Collision,
    /// b_{t+1} ≤ 0.
    BatteryDepleted,
}

/// What the reward reads, all measurable from scans, odometry, battery and mission state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardInput {
    /// d_min(s_t), m.
    pub d_min_before: f64,
    /// d_g(s_t, g_t), m.
    pub goal_distance_before: f64,
    /// Distance at t+1 to the goal active at t (its position at t+1), m.
    pub goal_distance_after: f64,
    /// Goals whose capture region was entered at this step.
    pub goals_captured: u32,
    /// b_t.
    pub battery_before: f64,
    /// b_{t+1}.
    pub battery_after: f64,
    /// Speed executed by a_t, m/s.
    pub speed: f64,
    /// Terminal event at t, if any.
    pub terminal: Option<TerminalEvent>,
}

/// Each term of eq. (11) (+ eq. 13), already signed.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct RewardTerms {
    /// −λ_t.
    pub step: f64,
    /// −λ_o·max(0, r_safe − d_min).
    pub obstacle: f64,
    /// λ_p·(d_g(s_t) − d_g(s_{t+1})).
    pub progress: f64,
    /// I_goal·R_goal.
    pub goal: f64,
    /// −λ_b·max(0, Δb − Δb_thr).
    pub battery: f64,
    /// r_term, eq. (12).
    pub terminal: f64,
    /// r_near, eq. (13) (moving target only).
    pub near: f64,
}

impl RewardTerms {
    /// r_t.
    pub fn total(&self) -> f64 {
        self.step
            + self.obstacle
            + self.progress
            + self.goal
            + self.battery
            + self.terminal
            + self.near
    }

    /// Term-by-term sum (for episode returns).
    pub fn accumulate(&mut self, other: &RewardTerms) {
        self.step += other.step;
        self.obstacle += other.obstacle;
        self.progress += other.progress;
        self.goal += other.goal;
        self.battery += other.battery;
        self.terminal += other.terminal;
        self.near += other.near;
    }
}

/// Eqs. (11)–(13).
pub fn reward(
    p: &RewardParams,
    mission: &MissionParams,
    task: Task,
    x: &RewardInput,
) -> RewardTerms {
    let terminal = match x.terminal {
        Some(TerminalEvent::MissionComplete) => p.mission_reward,
        Some(TerminalEvent::Collision) => -p.collision_penalty,
        Some(TerminalEvent::BatteryDepleted) => -p.battery_depletion_penalty,
        None => 0.0,
    };
    let near = match task {
        Task::MovingTarget if x.goal_distance_before <= mission.near_goal_distance_m => {
            -p.near_speed_penalty_per_mps * (x.speed - mission.near_goal_speed_mps).max(0.0)
        }
        _ => 0.0,
    };
    RewardTerms {
        step: -p.step_penalty,
        obstacle: -p.obstacle_penalty_per_m * (p.safe_distance_m - x.d_min_before).max(0.0),
        progress: p.progress_reward_per_m * (x.goal_distance_before - x.goal_distance_after),
        goal: f64::from(x.goals_captured) * p.goal_reward,
        battery: -p.battery_drop_penalty
            * ((x.battery_before - x.battery_after) - p.battery_drop_threshold).max(0.0),
        terminal,
        near,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> RewardParams {
        crate::world::tests::params(Task::MultiGoal, 0.2).reward
    }
    fn m() -> MissionParams {
        MissionParams {
            workspace_size_m: 100.0,
            capture_radius_m: 1.5,
            near_goal_distance_m: 3.0,
            near_goal_speed_mps: 1.0,
            max_steps: 800,
        }
    }
    fn quiet() -> RewardInput {
        RewardInput {
            d_min_before: 10.0,
            goal_distance_before: 20.0,
            goal_distance_after: 20.0,
            goals_captured: 0,
            battery_before: 0.5,
            battery_after: 0.499,
            speed: 2.0,
            terminal: None,
        }
    }

    #[test]
    fn quiet_step_is_only_the_step_penalty() {
        let t = reward(&p(), &m(), Task::MultiGoal, &quiet());
        assert_eq!(
            t,
            RewardTerms {
                step: -0.01,
                ..Default::default()
            }
        );
        assert_eq!(t.total(), -0.01);
    }

    #[test]
    fn each_term_by_hand() {
        let t = reward(
            &p(),
            &m(),
            Task::MultiGoal,
            &RewardInput {
                d_min_before: 1.2,
                ..quiet()
            },
        );
        assert!((t.obstacle - (-0.5 * 0.8)).abs() < 1e-12);
        let t = reward(
            &p(),
            &m(),
            Task::MultiGoal,
            &RewardInput {
                d_min_before: 2.5,
                ..quiet()
            },
        );
        assert_eq!(t.obstacle, 0.0);
        let t = reward(
            &p(),
            &m(),
            Task::MultiGoal,
            &RewardInput {
                goal_distance_after: 18.5,
                ..quiet()
            },
        );
        assert!((t.progress - 1.5).abs() < 1e-12);
        let t = reward(
            &p(),
            &m(),
            Task::MultiGoal,
            &RewardInput {
                goal_distance_after: 21.0,
                ..quiet()
            },
        );
        assert!((t.progress + 1.0).abs() < 1e-12);
        let t = reward(
            &p(),
            &m(),
            Task::MultiGoal,
            &RewardInput {
                goals_captured: 1,
                ..quiet()
            },
        );
        assert_eq!(t.goal, 50.0);
        // Battery drop 0.007 > 0.004: −10 · 0.003.
        let t = reward(
            &p(),
            &m(),
            Task::MultiGoal,
            &RewardInput {
                battery_after: 0.493,
                ..quiet()
            },
        );
        assert!((t.battery + 0.03).abs() < 1e-12);
        // Drop 0.004 exactly: no penalty.
        let t = reward(
            &p(),
            &m(),
            Task::MultiGoal,
            &RewardInput {
                battery_after: 0.496,
                ..quiet()
            },
        );
        assert!(t.battery.abs() < 1e-12);
    }

    #[test]
    fn terminal_terms_eq12() {
        for (ev, v) in [
            (TerminalEvent::MissionComplete, 200.0),
            (TerminalEvent::Collision, -200.0),
            (TerminalEvent::BatteryDepleted, -200.0),
        ] {
            let t = reward(
                &p(),
                &m(),
                Task::MultiGoal,
                &RewardInput {
                    terminal: Some(ev),
                    ..quiet()
                },
            );
            assert_eq!(t.terminal, v);
        }
    }

    #[test]
    fn near_target_speed_penalty_eq13_only_for_moving_target() {
        let close = RewardInput {
            goal_distance_before: 2.5,
            goal_distance_after: 2.5,
            speed: 3.0,
            ..quiet()
        };
        let t = reward(&p(), &m(), Task::MovingTarget, &close);
        assert!((t.near + 2.0 * 2.0).abs() < 1e-12);
        assert_eq!(reward(&p(), &m(), Task::MultiGoal, &close).near, 0.0);
        let slow = RewardInput {
            speed: 0.8,
            ..close
        };
        assert_eq!(reward(&p(), &m(), Task::MovingTarget, &slow).near, 0.0);
        let far = RewardInput {
            goal_distance_before: 3.5,
            ..close
        };
        assert_eq!(reward(&p(), &m(), Task::MovingTarget, &far).near, 0.0);
    }
}
