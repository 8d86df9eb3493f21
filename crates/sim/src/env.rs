//! The environment in the Gymnasium style: [`Env::reset`] with a seed, [`Env::step`] with an
//! action, returning the next observation, the reward (with its terms), `terminated` and
//! `truncated` kept apart, and an info record.
//!
//! One step, in order: resolve the action into a heading and speed (`sarcoach_core::action`);
//! move in a straight line along the new heading for Δt, stopping at the first contact if the
//! swept disk hits an obstacle or the edge; update the battery (eqs. 2–3); move the target; scan;
//! then the [`Mission`] judges the step from what the vehicle measures: it marks the goals whose
//! capture region now contains the vehicle, decides the outcome with the precedence collision >
//! battery depletion > mission complete > timeout, and computes the reward (eqs. 11–13). Episode
//! ends: collision, battery depletion (`b ≤ 0`) and mission completion are `terminated`; reaching
//! T_max steps without one of them is `truncated` (timeout).

use crate::battery;
use crate::collision;
use crate::lidar::Lidar;
use crate::mission::{Mission, MissionError, MissionRules, MissionStep, Sensed};
pub use crate::mission::{Outcome, RewardView, reward_input};
use crate::params::{SimParams, Task};
use crate::reward::RewardTerms;
use crate::target::Target;
use crate::world::{World, WorldError};
use nalgebra::{Point2, Vector2};
use sarcoach_core::action::ActionError;
use sarcoach_core::measure::wire;
use sarcoach_core::{Action, CommonParams, Measurement, Motion, ParamError, TaskView};

/// Summary of a finished episode.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeEnd {
    /// Outcome.
    pub outcome: Outcome,
    /// Steps taken.
    pub steps: u32,
}

/// What the vehicle observes: the measured state plus the mission's goals.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Steps taken so far in the episode.
    pub step: u32,
    /// Pose, speed, battery and scan.
    pub measurement: Measurement,
    /// The mission.
    pub task: Task,
    /// Delivery goals (multi-goal).
    pub goals: Vec<Point2<f64>>,
    /// Visited flags of the delivery goals.
    pub visited: Vec<bool>,
    /// Terminal destination (multi-goal).
    pub terminal: Point2<f64>,
    /// Observed target position (moving target).
    pub target: Option<Point2<f64>>,
}

impl Observation {
    /// The mission as the advisor and the reward see it.
    pub fn task_view(&self) -> TaskView<'_> {
        match (self.task, self.target) {
            (Task::MovingTarget, Some(target)) => TaskView::MovingTarget { target },
            _ => TaskView::MultiGoal {
                goals: &self.goals,
                visited: &self.visited,
                terminal: self.terminal,
            },
        }
    }

    /// The mission's active goal g_t (eq. 5, or the target).
    pub fn active_goal(&self) -> Point2<f64> {
        self.task_view().active_goal(&self.measurement.position)
    }
}

impl RewardView {
    /// The view of an observation (what the learner node rebuilds from messages).
    pub fn of(o: &Observation) -> Self {
        RewardView {
            task: o.task,
            position: o.measurement.position,
            battery: o.measurement.battery,
            speed: o.measurement.speed,
            d_min: o.measurement.d_min(),
            active_goal: o.active_goal(),
            visited: o.visited.iter().filter(|&&v| v).count(),
            target: o.target,
        }
    }
}

/// Extra information about one step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepInfo {
    /// Per-term reward.
    pub terms: RewardTerms,
    /// The episode's outcome, when this step ended it.
    pub outcome: Option<Outcome>,
    /// Goals captured at this step (the terminal or target included).
    pub captured: u32,
    /// Fraction of the commanded motion flown before contact, on a collision.
    pub contact_fraction: Option<f64>,
    /// What the action commanded.
    pub motion: Motion,
}

/// Result of [`Env::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// s_{t+1}.
    pub observation: Observation,
    /// r_t.
    pub reward: f64,
    /// A true terminal state (success, collision, battery depletion).
    pub terminated: bool,
    /// Cut by the horizon (timeout).
    pub truncated: bool,
    /// Details.
    pub info: StepInfo,
}

impl Step {
    /// What the mission decided of this step.
    pub fn mission_step(&self) -> MissionStep {
        let i = &self.info;
        MissionStep {
            terms: i.terms,
            reward: self.reward,
            outcome: i.outcome,
            captured: i.captured,
            terminated: self.terminated,
            truncated: self.truncated,
        }
    }
}

/// A step that could not be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// `step` before `reset`.
    #[error("step called before reset")]
    NotReset,
    /// `step` after the episode ended.
    #[error("step called after the episode ended; call reset")]
    EpisodeOver,
    /// The action is invalid.
    #[error("invalid action: {0}")]
    Action(#[from] ActionError),
    /// The mission could not judge the step.
    #[error("{0}")]
    Mission(#[from] MissionError),
}

#[derive(Debug, Clone)]
struct State {
    position: Point2<f64>,
    heading: f64,
    speed: f64,
    battery: f64,
    target: Option<Target>,
    ranges: Vec<f64>,
    mission: Mission,
}

impl State {
    /// What the mission reads: the measured state.
    fn sensed(&self) -> Sensed {
        Sensed {
            position: self.position,
            battery: wire::f32_value(self.battery),
            speed: self.speed,
            d_min: self.ranges.iter().copied().fold(f64::INFINITY, f64::min),
            target: self.target.as_ref().map(Target::position),
        }
    }
}

/// The simulator.
#[derive(Debug, Clone)]
pub struct Env {
    common: CommonParams,
    params: SimParams,
    lidar: Lidar,
    world: Option<World>,
    state: Option<State>,
}

impl Env {
    /// An environment with validated parameters; call [`Env::reset`] before stepping.
    pub fn new(common: CommonParams, params: SimParams) -> Result<Self, ParamError> {
        common.validate()?;
        params.validate()?;
        let lidar = Lidar::new(common.lidar.num_rays, common.lidar.max_range_m);
        Ok(Self {
            common,
            params,
            lidar,
            world: None,
            state: None,
        })
    }

    /// Common parameters.
    pub fn common(&self) -> &CommonParams {
        &self.common
    }

    /// Simulator parameters.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// The current world, after a reset.
    pub fn world(&self) -> Option<&World> {
        self.world.as_ref()
    }

    /// The vehicle's true yaw (the observation carries it as odometry reports it), after a reset.
    pub fn yaw(&self) -> Option<f64> {
        self.state.as_ref().map(|s| s.heading)
    }

    /// The LiDAR model.
    pub fn lidar(&self) -> &Lidar {
        &self.lidar
    }

    /// Generates the world for `seed` and starts an episode in it.
    pub fn reset(&mut self, seed: u64) -> Result<Observation, WorldError> {
        let world = World::generate(&self.params, self.common.mission.grid_cells(), seed)?;
        Ok(self.reset_in(world, seed))
    }

    /// Starts an episode in a given world (`seed` drives the target's waypoints).
    pub fn reset_in(&mut self, world: World, seed: u64) -> Observation {
        // The last episode's target hands on its search buffers (nothing of its path).
        let scratch = self
            .state
            .take()
            .and_then(|s| s.target)
            .map(Target::into_scratch)
            .unwrap_or_default();
        let target = match self.params.scenario.task {
            Task::MovingTarget => Some(Target::with_scratch(
                &world,
                seed,
                self.params.scenario.target_speed_mps * self.common.uav.time_step_s,
                scratch,
            )),
            Task::MultiGoal => None,
        };
        let mut ranges = self
            .lidar
            .scan(&world.grid, &world.start, world.start_heading);
        ranges.iter_mut().for_each(|r| *r = wire::f32_value(*r));
        let first = Sensed {
            position: world.start,
            battery: wire::f32_value(self.params.battery.initial),
            speed: 0.0,
            d_min: ranges.iter().copied().fold(f64::INFINITY, f64::min),
            target: target.as_ref().map(Target::position),
        };
        let rules = MissionRules {
            task: self.params.scenario.task,
            mission: self.common.mission.clone(),
            reward: self.params.reward.clone(),
        };
        let mission = Mission::new(rules, world.goals.clone(), world.terminal, &first)
            .unwrap_or_else(|_| unreachable!("a moving-target world has a target"));
        self.state = Some(State {
            position: world.start,
            heading: world.start_heading,
            speed: 0.0,
            battery: self.params.battery.initial,
            target,
            ranges,
            mission,
        });
        self.world = Some(world);
        self.observation()
            .unwrap_or_else(|| unreachable!("state was just set"))
    }

    /// [`RewardView::of`] the current observation, without building it (no allocation).
    pub fn reward_view(&self) -> Option<RewardView> {
        self.state.as_ref().map(|s| *s.mission.view())
    }

    /// The mission of the current episode, after a reset.
    pub fn mission(&self) -> Option<&Mission> {
        self.state.as_ref().map(|s| &s.mission)
    }

    /// The current observation, after a reset.
    pub fn observation(&self) -> Option<Observation> {
        let s = self.state.as_ref()?;
        Some(Observation {
            step: s.mission.steps(),
            measurement: Measurement {
                position: s.position,
                heading: wire::measured_yaw(s.heading),
                speed: s.speed,
                battery: wire::f32_value(s.battery),
                ranges: s.ranges.clone(),
            },
            task: self.params.scenario.task,
            goals: s.mission.goals().to_vec(),
            visited: s.mission.visited().to_vec(),
            terminal: s.mission.terminal(),
            target: s.target.as_ref().map(Target::position),
        })
    }

    /// Advances one step (module docs give the order of events).
    pub fn step(&mut self, action: &Action) -> Result<Step, StepError> {
        let Some(s) = self.state.as_ref() else {
            return Err(StepError::NotReset);
        };
        if s.mission.outcome().is_some() {
            return Err(StepError::EpisodeOver);
        }
        let uav = &self.common.uav;
        let dt = uav.time_step_s;
        let motion = action.motion(s.heading, uav)?;
        let (Some(s), Some(w)) = (self.state.as_mut(), self.world.as_ref()) else {
            return Err(StepError::NotReset);
        };

        // Motion with swept collision.
        let (sin_h, cos_h) = motion.heading.sin_cos();
        let commanded_end = s.position + Vector2::new(cos_h, sin_h) * (motion.speed * dt);
        let contact =
            collision::first_contact(&w.grid, &s.position, &commanded_end, uav.body_radius_m);
        let end = match contact {
            Some(frac) => s.position + (commanded_end - s.position) * frac,
            None => commanded_end,
        };
        s.position = end;
        s.heading = motion.heading;
        s.speed = motion.speed;
        s.battery = battery::next_charge(&self.params.battery, s.battery, &motion, dt);
        if let Some(t) = s.target.as_mut() {
            t.advance(w);
        }
        self.lidar
            .scan_into(&w.grid, &s.position, s.heading, &mut s.ranges);
        s.ranges.iter_mut().for_each(|r| *r = wire::f32_value(*r));

        let sensed = s.sensed();
        let judged = s.mission.step(&sensed, contact.is_some())?;
        let observation = self.observation().ok_or(StepError::NotReset)?;
        Ok(Step {
            observation,
            reward: judged.reward,
            terminated: judged.terminated,
            truncated: judged.truncated,
            info: StepInfo {
                terms: judged.terms,
                outcome: judged.outcome,
                captured: judged.captured,
                contact_fraction: contact,
                motion,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Grid;
    use crate::world::tests::{common, params};
    use sarcoach_core::{Cardinal, ContinuousAction, DiscreteAction};

    fn go(direction: Cardinal, level: u8) -> Action {
        Action::Discrete(DiscreteAction { direction, level })
    }

    /// 20×20 world, start (5.5, 5.5) heading east, goal at (9.5, 5.5), terminal (5.5, 9.5).
    fn small_world(task: Task) -> (Env, World) {
        let mut c = common();
        c.mission.workspace_size_m = 20.0;
        let env = Env::new(c, params(task, 0.0)).unwrap();
        let mut grid = Grid::empty(20);
        grid.set(12, 5, true);
        let reachable = grid.component((5, 5));
        let world = World {
            grid,
            start: Point2::new(5.5, 5.5),
            start_heading: 0.0,
            goals: vec![Point2::new(9.5, 5.5)],
            terminal: Point2::new(5.5, 9.5),
            target_start: Point2::new(15.5, 15.5),
            reachable,
        };
        (env, world)
    }

    #[test]
    fn collision_terminates_at_the_contact_point_with_the_penalty() {
        let (mut env, w) = small_world(Task::MultiGoal);
        env.reset_in(w, 0);
        // East at 4 m/s (2 m/step): 5.5 → 7.5 → 9.5 (goal captured) → 11.5 (disk front at
        // 11.75, clear of the obstacle at x = 12) → 13.5 would pass through it: contact at 11.75.
        let s1 = env.step(&go(Cardinal::Right, 4)).unwrap();
        assert!(!s1.terminated && !s1.truncated);
        let s2 = env.step(&go(Cardinal::Right, 4)).unwrap();
        assert_eq!(s2.info.captured, 1);
        assert_eq!(s2.info.terms.goal, 50.0);
        assert_eq!(s2.observation.visited, vec![true]);
        assert_eq!(
            env.step(&go(Cardinal::Right, 4)).unwrap().info.outcome,
            None
        );
        let s3 = env.step(&go(Cardinal::Right, 4)).unwrap();
        assert_eq!(s3.info.outcome, Some(Outcome::Collision));
        assert!(s3.terminated && !s3.truncated);
        assert_eq!(s3.info.terms.terminal, -200.0);
        assert!((s3.observation.measurement.position.x - 11.75).abs() < 1e-9);
        assert!(matches!(
            env.step(&go(Cardinal::Left, 1)),
            Err(StepError::EpisodeOver)
        ));
    }

    #[test]
    fn terminal_counts_only_after_every_goal_then_success() {
        let (mut env, w) = small_world(Task::MultiGoal);
        env.reset_in(w, 0);
        // Straight up to the terminal first: not a success while the goal is unvisited.
        for _ in 0..4 {
            let s = env.step(&go(Cardinal::Up, 2)).unwrap();
            assert_eq!(s.info.outcome, None);
        }
        assert!((env.observation().unwrap().measurement.position.y - 9.5).abs() < 1e-9);
        // Progress term at the last step: the goal at (9.5, 5.5) is the active one.
        // Back down, to the goal, then to the terminal.
        for _ in 0..4 {
            env.step(&go(Cardinal::Down, 2)).unwrap();
        }
        for _ in 0..4 {
            env.step(&go(Cardinal::Right, 2)).unwrap();
        }
        assert_eq!(env.observation().unwrap().visited, vec![true]);
        for _ in 0..4 {
            env.step(&go(Cardinal::Up, 2)).unwrap();
        }
        let mut last = None;
        for _ in 0..4 {
            let s = env.step(&go(Cardinal::Left, 2)).unwrap();
            if s.terminated {
                last = Some(s);
                break;
            }
        }
        let s = last.expect("mission completes at the terminal");
        assert_eq!(s.info.outcome, Some(Outcome::Success));
        assert_eq!(s.info.terms.terminal, 200.0);
        assert_eq!(s.info.terms.goal, 50.0);
    }

    #[test]
    fn progress_term_uses_distance_to_the_active_goal() {
        let (mut env, w) = small_world(Task::MultiGoal);
        env.reset_in(w, 0);
        // East 1 m toward the goal 4 m away: progress +1 m · λ_p.
        let s = env.step(&go(Cardinal::Right, 2)).unwrap();
        assert!((s.info.terms.progress - 1.0).abs() < 1e-12);
        // Battery: v = 2 m/s, no turn: Δb = 0.5·(0.002 + 0.00075·4) = 0.0025 < Δb_thr; measured
        // as float32 (BatteryState.percentage).
        assert_eq!(
            s.observation.measurement.battery,
            (1.0f64 - 0.0025) as f32 as f64
        );
        assert_eq!(s.info.terms.battery, 0.0);
    }

    /// The env's allocation-free view is the view of its observation, along whole episodes of
    /// both missions (so the learner node, which has only the observation, computes the same reward).
    #[test]
    fn reward_view_of_the_state_is_that_of_the_observation() {
        for task in [Task::MultiGoal, Task::MovingTarget] {
            let mut env = Env::new(common(), params(task, 0.2)).unwrap();
            for seed in 0..3 {
                env.reset(seed).unwrap();
                for k in 0..300 {
                    assert_eq!(
                        env.reward_view().unwrap(),
                        RewardView::of(&env.observation().unwrap()),
                        "{task:?} seed {seed} step {k}"
                    );
                    let a = Action::Continuous(ContinuousAction {
                        speed_mps: 2.0,
                        yaw_change_rad: if k % 5 == 0 { 0.4 } else { -0.1 },
                    });
                    match env.step(&a) {
                        Ok(s) if s.info.outcome.is_none() => {}
                        _ => break,
                    }
                }
            }
        }
    }

    #[test]
    fn measurements_are_what_the_messages_carry() {
        let (mut env, w) = small_world(Task::MultiGoal);
        env.reset_in(w, 0);
        let turn = Action::Continuous(ContinuousAction {
            speed_mps: 1.3,
            yaw_change_rad: 0.37,
        });
        for _ in 0..3 {
            let m = env.step(&turn).unwrap().observation.measurement;
            for r in &m.ranges {
                assert_eq!(*r, *r as f32 as f64, "range {r} is not a float32 value");
            }
            assert_eq!(m.battery, m.battery as f32 as f64);
            // Yaw of the odometry quaternion, computed here by hand.
            let (h, q) = (
                env.state.as_ref().unwrap().heading,
                0.5 * env.state.as_ref().unwrap().heading,
            );
            assert_eq!(
                m.heading,
                (2.0 * q.cos() * q.sin()).atan2(1.0 - 2.0 * q.sin() * q.sin())
            );
            assert!((m.heading - sarcoach_core::angle::wrap(h)).abs() < 1e-14);
        }
    }

    #[test]
    fn battery_depletion_terminates() {
        let (mut env, w) = small_world(Task::MultiGoal);
        let mut p = env.params().clone();
        p.battery.initial = 0.003;
        env = Env::new(env.common().clone(), p).unwrap();
        env.reset_in(w, 0);
        let s = env.step(&go(Cardinal::Up, 4)).unwrap();
        assert_eq!(s.observation.measurement.battery, 0.0);
        assert_eq!(s.info.outcome, Some(Outcome::BatteryDepleted));
        assert!(s.terminated);
        assert_eq!(s.info.terms.terminal, -200.0);
    }

    #[test]
    fn timeout_is_truncation_not_termination() {
        let (env, w) = small_world(Task::MultiGoal);
        let mut c = env.common().clone();
        c.mission.max_steps = 3;
        let mut env = Env::new(c, env.params().clone()).unwrap();
        env.reset_in(w, 0);
        let hover = Action::Continuous(ContinuousAction {
            speed_mps: 0.0,
            yaw_change_rad: 0.0,
        });
        assert!(!env.step(&hover).unwrap().truncated);
        assert!(!env.step(&hover).unwrap().truncated);
        let s = env.step(&hover).unwrap();
        assert!(s.truncated && !s.terminated);
        assert_eq!(s.info.outcome, Some(Outcome::Timeout));
        assert_eq!(s.info.terms.terminal, 0.0);
    }

    #[test]
    fn moving_target_capture_is_success() {
        let (mut env, mut w) = small_world(Task::MovingTarget);
        w.target_start = Point2::new(7.5, 5.5);
        env.reset_in(w, 3);
        let s = env.step(&go(Cardinal::Right, 4)).unwrap();
        // The target moved 1 m (2 m/s · 0.5 s) along its patrol; the UAV is at (7.5, 5.5).
        let t = s.observation.target.unwrap();
        assert!(((t - Point2::new(7.5, 5.5)).norm() - 1.0).abs() < 1e-9);
        assert_eq!(s.info.outcome, Some(Outcome::Success));
        assert_eq!(s.info.terms.terminal, 200.0);
        // Eq. 13: the target was 2 m away (≤ d_near) and the speed 4 > v_near: −2·3.
        assert!((s.info.terms.near + 6.0).abs() < 1e-12);
    }

    #[test]
    fn invalid_actions_are_errors_not_panics() {
        let (mut env, w) = small_world(Task::MultiGoal);
        assert!(matches!(
            env.step(&go(Cardinal::Up, 1)),
            Err(StepError::NotReset)
        ));
        env.reset_in(w, 0);
        let nan = Action::Continuous(ContinuousAction {
            speed_mps: f64::NAN,
            yaw_change_rad: 0.0,
        });
        assert!(matches!(env.step(&nan), Err(StepError::Action(_))));
        assert!(matches!(
            env.step(&go(Cardinal::Up, 9)),
            Err(StepError::Action(_))
        ));
    }

    #[test]
    fn same_seed_same_trajectory() {
        for task in [Task::MultiGoal, Task::MovingTarget] {
            let run = |seed| {
                let mut env = Env::new(common(), params(task, 0.2)).unwrap();
                let mut obs = vec![env.reset(seed).unwrap()];
                let mut rewards = Vec::new();
                for k in 0..200u32 {
                    let a = Action::Continuous(ContinuousAction {
                        speed_mps: 1.5,
                        yaw_change_rad: 0.3 * f64::from(k % 5) - 0.6,
                    });
                    let s = env.step(&a).unwrap();
                    rewards.push(s.reward);
                    let done = s.terminated || s.truncated;
                    obs.push(s.observation);
                    if done {
                        break;
                    }
                }
                (obs, rewards)
            };
            assert_eq!(run(11), run(11));
            assert_ne!(run(11).0[0], run(12).0[0]);
        }
    }

    #[test]
    fn an_env_reused_across_episodes_flies_them_as_fresh_ones_do() {
        // The next episode's target takes over the last one's search buffers: nothing of them
        // may reach its path. Long episodes (the UAV hovers, turning), so the target replans
        // many times.
        let steps = |env: &mut Env, seed: u64| {
            let mut out = vec![env.reset(seed).unwrap()];
            for k in 0..300u32 {
                let a = Action::Continuous(ContinuousAction {
                    speed_mps: 0.0,
                    yaw_change_rad: if k % 9 == 0 { 0.5 } else { -0.05 },
                });
                let s = env.step(&a).unwrap();
                let done = s.terminated || s.truncated;
                out.push(s.observation);
                if done {
                    break;
                }
            }
            out
        };
        let mut reused = Env::new(common(), params(Task::MovingTarget, 0.3)).unwrap();
        for seed in [3, 8, 3, 21, 5] {
            let mut fresh = Env::new(common(), params(Task::MovingTarget, 0.3)).unwrap();
            let (a, b) = (steps(&mut reused, seed), steps(&mut fresh, seed));
            assert!(a.len() > 200, "seed {seed}: only {} steps", a.len());
            assert_eq!(a, b, "seed {seed}");
        }
    }

    #[test]
    fn scans_of_generated_worlds_match_a_fine_ray_march() {
        // An independent check on the generated worlds the experiments fly in: march each ray in
        // 1 mm steps over `is_occupied` (the primary cells, not the LiDAR's bordered copy).
        let c = common();
        for (task, rho) in [(Task::MultiGoal, 0.3), (Task::MovingTarget, 0.2)] {
            let mut env = Env::new(c.clone(), params(task, rho)).unwrap();
            for seed in 0..3 {
                let o = env.reset(seed).unwrap();
                let m = &o.measurement;
                let grid = &env.world().unwrap().grid;
                let n = m.ranges.len();
                let mut hits = 0;
                for (k, &r) in m.ranges.iter().enumerate() {
                    let b = m.heading + k as f64 * std::f64::consts::TAU / n as f64;
                    let (dx, dy) = (b.cos(), b.sin());
                    let mut t = 0.0;
                    while t < c.lidar.max_range_m {
                        let (i, j) = Grid::cell_of(&Point2::new(
                            m.position.x + t * dx,
                            m.position.y + t * dy,
                        ));
                        if grid.is_occupied(i, j) {
                            break;
                        }
                        t += 1e-3;
                    }
                    let t = t.min(c.lidar.max_range_m);
                    assert!(
                        (r - t).abs() < 2e-3,
                        "seed {seed}, ray {k}: scan {r}, march {t}"
                    );
                    hits += usize::from(r < c.lidar.max_range_m);
                }
                assert!(
                    hits > 0 || rho < 0.25,
                    "a dense world shows some obstacle within range"
                );
            }
        }
    }
}
