//! The mission, apart from any vehicle: goals and the terminal (or the target), capture (design
//! §D5), visited flags, the outcome with its precedence, the reward of eqs. (11)–(13) and the
//! Gymnasium `terminated` / `truncated` split. The simulator ([`crate::Env`]) drives it with its
//! true state; the `sarcoach-mission` node drives the same code with a vehicle's measurements,
//! so whichever flies, one implementation decides captures, outcomes and rewards.
//!
//! One step, given what was sensed after the vehicle moved ([`Sensed`]) and whether it collided:
//! captures (none on a collision step: the vehicle has crashed); the outcome by the precedence
//! collision > battery depletion (`b ≤ 0`) > mission complete > timeout (`T_max` steps); then the
//! reward from the views before and after the step ([`reward_input`]). Collision, depletion and
//! completion are `terminated`; the timeout is `truncated`.

use crate::params::{RewardParams, Task};
use crate::reward::{self, RewardInput, RewardTerms, TerminalEvent};
use nalgebra::Point2;
use sarcoach_core::{MissionParams, TaskView};

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Every goal and the terminal (or the target) reached.
    Success,
    /// The vehicle touched an obstacle or the workspace edge.
    Collision,
    /// b ≤ 0.
    BatteryDepleted,
    /// T_max steps without another outcome.
    Timeout,
}

impl Outcome {
    /// All outcomes in table order.
    pub const ALL: [Outcome; 4] = [
        Outcome::Success,
        Outcome::Collision,
        Outcome::BatteryDepleted,
        Outcome::Timeout,
    ];

    /// A true terminal state (everything but the timeout, which is a truncation).
    pub fn terminates(self) -> bool {
        self != Outcome::Timeout
    }
}

/// What the reward (eqs. 11–13) reads of one step: measured quantities only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardView {
    /// Mission.
    pub task: Task,
    /// p, m.
    pub position: Point2<f64>,
    /// b (as measured).
    pub battery: f64,
    /// v, m/s.
    pub speed: f64,
    /// d_min of the scan, m.
    pub d_min: f64,
    /// The active goal (eq. 5 without the advisor's stuck switch, or the target).
    pub active_goal: Point2<f64>,
    /// Delivery goals visited so far.
    pub visited: usize,
    /// Observed target position.
    pub target: Option<Point2<f64>>,
}

/// The reward's inputs for the step from `before` (s_t) to `after` (s_{t+1}) that ended with
/// `outcome`. Goals captured = delivery goals newly visited, plus the terminal or the target when
/// the mission is complete (so a terminal reached on the step the battery dies is not paid: the
/// outcome is battery depletion, by the precedence of the module docs).
pub fn reward_input(
    before: &RewardView,
    after: &RewardView,
    outcome: Option<Outcome>,
) -> RewardInput {
    // The goal active at t, where it is at t+1 (the target moves; goals do not).
    let goal_after = match (before.task, after.target) {
        (Task::MovingTarget, Some(t)) => t,
        _ => before.active_goal,
    };
    let terminal = match outcome {
        Some(Outcome::Collision) => Some(TerminalEvent::Collision),
        Some(Outcome::BatteryDepleted) => Some(TerminalEvent::BatteryDepleted),
        Some(Outcome::Success) => Some(TerminalEvent::MissionComplete),
        Some(Outcome::Timeout) | None => None,
    };
    RewardInput {
        d_min_before: before.d_min,
        goal_distance_before: (before.active_goal - before.position).norm(),
        goal_distance_after: (goal_after - after.position).norm(),
        goals_captured: after.visited.saturating_sub(before.visited) as u32
            + u32::from(outcome == Some(Outcome::Success)),
        battery_before: before.battery,
        battery_after: after.battery,
        speed: after.speed,
        terminal,
    }
}

/// What the mission reads of the vehicle at one step (after it moved).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensed {
    /// p in the map frame, m.
    pub position: Point2<f64>,
    /// b as measured, in [0, 1].
    pub battery: f64,
    /// v executed, m/s.
    pub speed: f64,
    /// d_min of the scan, m.
    pub d_min: f64,
    /// The observed target (moving-target delivery).
    pub target: Option<Point2<f64>>,
}

/// The rules a mission is judged by: the task, the common mission parameters (d_cap, T_max,
/// d_near, v_near) and the reward weights.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionRules {
    /// Multi-goal or moving-target delivery.
    pub task: Task,
    /// d_cap, T_max, d_near, v_near.
    pub mission: MissionParams,
    /// Eqs. (11)–(13).
    pub reward: RewardParams,
}

/// What one [`Mission::step`] decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionStep {
    /// Per-term reward r_t.
    pub terms: RewardTerms,
    /// r_t.
    pub reward: f64,
    /// The episode's outcome, when this step ended it.
    pub outcome: Option<Outcome>,
    /// Goals captured at this step (the terminal or target included).
    pub captured: u32,
    /// A true terminal state (success, collision, battery depletion).
    pub terminated: bool,
    /// Cut by the horizon (timeout).
    pub truncated: bool,
}

/// A step that could not be judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum MissionError {
    /// A step after the episode ended.
    #[error("mission step after the episode ended ({0:?})")]
    Over(Outcome),
    /// A moving-target mission without a target observation.
    #[error("moving-target mission step without a target observation")]
    NoTarget,
}

/// One episode's mission state.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    rules: MissionRules,
    goals: Vec<Point2<f64>>,
    terminal: Point2<f64>,
    visited: Vec<bool>,
    step: u32,
    outcome: Option<Outcome>,
    terms: RewardTerms,
    last: RewardView,
}

impl Mission {
    /// A mission at step 0 with the vehicle as `first` senses it. `goals` and `terminal` are those
    /// of multi-goal delivery (a moving-target mission keeps them but captures only the target).
    pub fn new(
        rules: MissionRules,
        goals: Vec<Point2<f64>>,
        terminal: Point2<f64>,
        first: &Sensed,
    ) -> Result<Self, MissionError> {
        let visited = vec![false; goals.len()];
        let last = view_of(rules.task, &goals, &visited, terminal, first)?;
        Ok(Mission {
            rules,
            goals,
            terminal,
            visited,
            step: 0,
            outcome: None,
            terms: RewardTerms::default(),
            last,
        })
    }

    /// Judges one step: the vehicle moved, then sensed `s`; `collided` says whether it touched an
    /// obstacle on the way (module docs give the order of events).
    pub fn step(&mut self, s: &Sensed, collided: bool) -> Result<MissionStep, MissionError> {
        if let Some(o) = self.outcome {
            return Err(MissionError::Over(o));
        }
        if self.rules.task == Task::MovingTarget && s.target.is_none() {
            return Err(MissionError::NoTarget);
        }
        self.step += 1;
        let d_cap = self.rules.mission.capture_radius_m;
        let mut captured = 0;
        let mut complete = false;
        if !collided {
            match (self.rules.task, s.target) {
                (Task::MovingTarget, Some(t)) => {
                    if (t - s.position).norm() <= d_cap {
                        captured += 1;
                        complete = true;
                    }
                }
                _ => {
                    for (g, v) in self.goals.iter().zip(self.visited.iter_mut()) {
                        if !*v && (g - s.position).norm() <= d_cap {
                            *v = true;
                            captured += 1;
                        }
                    }
                    if self.visited.iter().all(|&v| v)
                        && (self.terminal - s.position).norm() <= d_cap
                    {
                        captured += 1;
                        complete = true;
                    }
                }
            }
        }
        let outcome = if collided {
            Some(Outcome::Collision)
        } else if s.battery <= 0.0 {
            Some(Outcome::BatteryDepleted)
        } else if complete {
            Some(Outcome::Success)
        } else if self.step >= self.rules.mission.max_steps {
            Some(Outcome::Timeout)
        } else {
            None
        };
        self.outcome = outcome;
        let after = view_of(
            self.rules.task,
            &self.goals,
            &self.visited,
            self.terminal,
            s,
        )?;
        let terms = reward::reward(
            &self.rules.reward,
            &self.rules.mission,
            self.rules.task,
            &reward_input(&self.last, &after, outcome),
        );
        self.last = after;
        self.terms.accumulate(&terms);
        Ok(MissionStep {
            terms,
            reward: terms.total(),
            outcome,
            captured,
            terminated: outcome.is_some_and(Outcome::terminates),
            truncated: outcome == Some(Outcome::Timeout),
        })
    }

    /// Steps judged so far.
    pub fn steps(&self) -> u32 {
        self.step
    }

    /// Delivery goals.
    pub fn goals(&self) -> &[Point2<f64>] {
        &self.goals
    }

    /// Visited flags, one per delivery goal.
    pub fn visited(&self) -> &[bool] {
        &self.visited
    }

    /// Terminal destination.
    pub fn terminal(&self) -> Point2<f64> {
        self.terminal
    }

    /// The outcome, once the episode ended.
    pub fn outcome(&self) -> Option<Outcome> {
        self.outcome
    }

    /// The reward so far, term by term.
    pub fn terms(&self) -> &RewardTerms {
        &self.terms
    }

    /// The undiscounted return so far (the sum of [`Mission::terms`]).
    pub fn episode_return(&self) -> f64 {
        self.terms.total()
    }

    /// The reward's view of the last step.
    pub fn view(&self) -> &RewardView {
        &self.last
    }
}

/// The reward's view of what was sensed, with the goals visited so far.
fn view_of(
    task: Task,
    goals: &[Point2<f64>],
    visited: &[bool],
    terminal: Point2<f64>,
    s: &Sensed,
) -> Result<RewardView, MissionError> {
    let active_goal = match (task, s.target) {
        (Task::MovingTarget, Some(t)) => t,
        (Task::MovingTarget, None) => return Err(MissionError::NoTarget),
        (Task::MultiGoal, _) => TaskView::MultiGoal {
            goals,
            visited,
            terminal,
        }
        .active_goal(&s.position),
    };
    Ok(RewardView {
        task,
        position: s.position,
        battery: s.battery,
        speed: s.speed,
        d_min: s.d_min,
        active_goal,
        visited: visited.iter().filter(|&&v| v).count(),
        target: s.target,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::tests::{common, params};

    fn rules(task: Task) -> MissionRules {
        let mut mission = common().mission;
        mission.max_steps = 5;
        MissionRules {
            task,
            mission,
            reward: params(task, 0.2).reward,
        }
    }

    fn at(x: f64, y: f64) -> Sensed {
        Sensed {
            position: Point2::new(x, y),
            battery: 0.9,
            speed: 1.0,
            d_min: 10.0,
            target: None,
        }
    }

    /// Goals at (10, 0) and (0, 10), terminal at (20, 20); d_cap = 1.5 m.
    fn two_goals() -> Mission {
        Mission::new(
            rules(Task::MultiGoal),
            vec![Point2::new(10.0, 0.0), Point2::new(0.0, 10.0)],
            Point2::new(20.0, 20.0),
            &at(0.0, 0.0),
        )
        .unwrap()
    }

    #[test]
    fn captures_pay_each_goal_once_and_the_terminal_only_after_all() {
        let mut m = two_goals();
        // The terminal first: not a capture while goals are unvisited.
        let s = m.step(&at(20.0, 20.5), false).unwrap();
        assert_eq!((s.captured, s.outcome), (0, None));
        // Goal 1 within d_cap (1.4 m away), paid R_goal = 50; again: not paid twice.
        let s = m.step(&at(10.0, 1.4), false).unwrap();
        assert_eq!((s.captured, s.terms.goal), (1, 50.0));
        assert_eq!(m.visited(), &[true, false]);
        assert_eq!(m.step(&at(10.0, 1.0), false).unwrap().captured, 0);
        // 1.6 m from goal 2: outside d_cap.
        assert_eq!(m.step(&at(0.0, 8.4), false).unwrap().captured, 0);
        let s = m.step(&at(0.0, 10.0), false).unwrap();
        // Step 5 = T_max, but nothing else ended it: a timeout, truncated, not terminated.
        assert_eq!(
            (s.captured, s.outcome, s.terminated, s.truncated),
            (1, Some(Outcome::Timeout), false, true)
        );
        assert_eq!(
            m.step(&at(0.0, 10.0), false),
            Err(MissionError::Over(Outcome::Timeout))
        );
    }

    #[test]
    fn outcome_precedence_collision_battery_success_timeout() {
        let mut m = two_goals();
        m.step(&at(10.0, 0.0), false).unwrap();
        m.step(&at(0.0, 10.0), false).unwrap();
        let finish = Sensed {
            battery: 0.0,
            ..at(20.0, 20.0)
        };
        // At the terminal with every goal visited, collided and empty: collision, no capture.
        let s = m.clone().step(&finish, true).unwrap();
        assert_eq!(
            (s.outcome, s.captured, s.terms.terminal),
            (Some(Outcome::Collision), 0, -200.0)
        );
        assert!(s.terminated && !s.truncated);
        // Empty, not collided: depletion beats success, and the terminal is not paid.
        let s = m.clone().step(&finish, false).unwrap();
        assert_eq!(
            (s.outcome, s.captured, s.terms.goal, s.terms.terminal),
            (Some(Outcome::BatteryDepleted), 1, 0.0, -200.0)
        );
        // Charged: success, R_goal for the terminal and R_all.
        let s = m
            .clone()
            .step(
                &Sensed {
                    battery: 0.5,
                    ..finish
                },
                false,
            )
            .unwrap();
        assert_eq!(
            (s.outcome, s.terms.goal, s.terms.terminal),
            (Some(Outcome::Success), 50.0, 200.0)
        );
        assert!(s.terminated);
    }

    #[test]
    fn the_return_is_the_sum_of_the_step_rewards_and_progress_is_toward_the_goal_active_before() {
        let mut m = two_goals();
        let mut sum = 0.0;
        // 2 m toward goal 1 at (10, 0) from (0, 0): progress λ_p·2 = 2, step penalty −0.01.
        let s = m.step(&at(2.0, 0.0), false).unwrap();
        assert!((s.terms.progress - 2.0).abs() < 1e-12 && (s.reward - 1.99).abs() < 1e-12);
        sum += s.reward;
        // Capturing goal 1 (8 m closer), then measured against goal 1 still, not the next one.
        let s = m.step(&at(10.0, 0.0), false).unwrap();
        assert!((s.terms.progress - 8.0).abs() < 1e-12);
        sum += s.reward;
        assert!((m.episode_return() - sum).abs() < 1e-12);
    }

    #[test]
    fn a_moving_target_is_captured_where_it_is_after_the_step() {
        let mut first = at(0.0, 0.0);
        first.target = Some(Point2::new(5.0, 0.0));
        let mut m = Mission::new(
            rules(Task::MovingTarget),
            vec![Point2::new(1.0, 0.0)],
            Point2::new(1.0, 0.0),
            &first,
        )
        .unwrap();
        // Passing over a delivery goal does nothing in this task; the target moved away to 6 m.
        let s = m
            .step(
                &Sensed {
                    target: Some(Point2::new(6.0, 0.0)),
                    ..at(1.0, 0.0)
                },
                false,
            )
            .unwrap();
        assert_eq!((s.captured, s.outcome), (0, None));
        assert!(
            (s.terms.progress - 0.0).abs() < 1e-12,
            "5 m before, 5 m after"
        );
        assert_eq!(m.step(&at(5.0, 0.0), false), Err(MissionError::NoTarget));
        let s = m
            .step(
                &Sensed {
                    target: Some(Point2::new(6.0, 1.0)),
                    ..at(5.0, 0.0)
                },
                false,
            )
            .unwrap();
        assert_eq!((s.captured, s.outcome), (1, Some(Outcome::Success)));
    }
}
