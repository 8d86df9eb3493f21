//! The advisory rules. Decisions where the paper is silent are in docs/design.md (§A1–§A7).

use crate::params::{AdvisorParams, Weights};
use nalgebra::Point2;
use sarcoach_core::goal::{nearest_unvisited, GoalRef};
use sarcoach_core::{angle, lidar, Action, ActionSpace, Cardinal, CommonParams, ContinuousAction, DiscreteAction, Measurement, ParamError, TaskView};
use std::collections::VecDeque;

/// Tolerance for comparing speeds against caps (m/s).
const SPEED_EPS: f64 = 1e-9;
/// Tolerance for comparing headings against sector bounds (rad).
const ANGLE_EPS: f64 = 1e-9;

/// The advisor regime m_t.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Regime {
    /// d_min ≤ r_stop.
    Emergency,
    /// r_stop < d_min ≤ r_avoid.
    Avoidance,
    /// d_min > r_avoid.
    Nominal,
}

/// A set of discrete action ids (bit `id` set ⇔ action `id` is in the set).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct ActionMask(pub u64);

impl ActionMask {
    /// Whether action `id` is in the set.
    #[inline]
    pub fn contains(self, id: usize) -> bool {
        id < 64 && self.0 >> id & 1 == 1
    }
    #[inline]
    fn insert(&mut self, id: usize) {
        self.0 |= 1 << id;
    }
    /// Ids in the set, ascending.
    pub fn ids(self) -> impl Iterator<Item = usize> {
        (0..64).filter(move |&i| self.contains(i))
    }
    /// Size of the set.
    pub fn len(self) -> usize {
        self.0.count_ones() as usize
    }
    /// Whether the set is empty.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
}

/// State-derived features of §III-C.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Features {
    /// d_min(s_t), m.
    pub d_min: f64,
    /// World bearing of the closest obstacle (the shortest ray), rad.
    pub nearest_bearing: f64,
    /// ψ_g, rad.
    pub goal_bearing: f64,
    /// ‖p_t − g_t‖, m.
    pub goal_distance: f64,
    /// ψ_free, rad.
    pub free_heading: f64,
    /// ψ_rep = nearest bearing + π, rad.
    pub repulsive_heading: f64,
}

/// Everything the advisor says about one state.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Advice {
    /// Features.
    pub features: Features,
    /// m_t.
    pub regime: Regime,
    /// g_t presented to the learner.
    pub active_goal: Point2<f64>,
    /// Which goal g_t is (multi-goal only).
    pub active_goal_ref: Option<GoalRef>,
    /// Whether g_t is the stuck detector's temporary choice rather than eq. (5)'s.
    pub goal_switched: bool,
    /// ψ_adv, eq. (6), rad.
    pub advised_heading: f64,
    /// v_max^adv after eqs. (7)–(8) and the near-goal cap, m/s.
    pub speed_cap: f64,
    /// The cap as the discrete action set applies it (§A5), m/s.
    pub discrete_speed_cap: f64,
    /// Tolerated sector half-width for the regime, rad.
    pub sector_half_width: f64,
    /// ω(s_t), eq. (9).
    pub weights: Weights,
    /// A_rec for the discrete action set.
    pub recommended: ActionMask,
    /// A_avoid for the discrete action set.
    pub avoided: ActionMask,
}

/// Replay metadata of §III-E.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReplayMeta {
    /// m_t.
    pub regime: Regime,
    /// d_min(s_t).
    pub d_min: f64,
    /// a_t ∈ A_rec(s_t).
    pub in_recommended: bool,
    /// a_t ∈ A_avoid(s_t).
    pub in_avoided: bool,
}

#[derive(Debug, Clone, Default)]
struct StuckState {
    pursued: Option<GoalRef>,
    distances: VecDeque<f64>,
    switched_to: Option<GoalRef>,
    cooldown_left: u32,
}

/// The advisor. Stateful only through the stuck detector; call [`Advisor::reset`] per episode.
#[derive(Debug, Clone)]
pub struct Advisor {
    p: AdvisorParams,
    common: CommonParams,
    stuck: StuckState,
}

impl Advisor {
    /// An advisor with validated parameters.
    pub fn new(params: AdvisorParams, common: CommonParams) -> Result<Self, ParamError> {
        common.validate()?;
        params.validate(&common)?;
        Ok(Self { p: params, common, stuck: StuckState::default() })
    }

    /// Parameters.
    pub fn params(&self) -> &AdvisorParams {
        &self.p
    }

    /// Forgets the stuck detector's history (start of an episode).
    pub fn reset(&mut self) {
        self.stuck = StuckState::default();
    }

    /// Evaluates the rules on one state. Advances the stuck detector by one step.
    pub fn advise(&mut self, m: &Measurement, task: &TaskView<'_>) -> Advice {
        let (goal, goal_ref, switched) = self.select_goal(m, task);
        let features = self.features(m, &goal);
        let c = &self.p.clearance;
        let regime = if features.d_min <= c.r_stop_m {
            Regime::Emergency
        } else if features.d_min <= c.r_avoid_m {
            Regime::Avoidance
        } else {
            Regime::Nominal
        };
        let s = &self.p.speed;
        // Eqs. (6) and (7), the tolerated sector and eq. (9), all by regime.
        let (advised_heading, mut cap, sector_deg, weights) = match regime {
            Regime::Emergency => (features.repulsive_heading, s.v_stop_mps, self.p.sector.emergency_half_width_deg, self.p.weights.emergency),
            Regime::Avoidance => (features.free_heading, s.v_avoid_mps, self.p.sector.avoidance_half_width_deg, self.p.weights.avoidance),
            Regime::Nominal => (features.goal_bearing, s.v_clear_mps, self.p.sector.nominal_half_width_deg, self.p.weights.nominal),
        };
        // Conservative approach near the goal.
        if features.goal_distance <= self.common.mission.near_goal_distance_m {
            cap = cap.min(self.common.mission.near_goal_speed_mps);
        }
        // Eq. (8).
        if m.battery <= self.p.battery.warn {
            cap = cap.min(s.v_avoid_mps);
        }
        if m.battery <= self.p.battery.critical {
            cap = cap.min(s.v_stop_mps);
        }
        let sector_half_width = sector_deg.to_radians();
        let step = self.common.uav.speed_level_step_mps();
        // §A5: a cap below the slowest moving level still lets the discrete vehicle creep.
        let discrete_speed_cap = cap.max(step);
        let mut advice = Advice {
            features,
            regime,
            active_goal: goal,
            active_goal_ref: goal_ref,
            goal_switched: switched,
            advised_heading,
            speed_cap: cap,
            discrete_speed_cap,
            sector_half_width,
            weights,
            recommended: ActionMask::default(),
            avoided: ActionMask::default(),
        };
        self.discrete_sets(m, &mut advice);
        advice
    }

    /// Active goal: eq. (5), or the target; the stuck detector's temporary switch on top.
    fn select_goal(&mut self, m: &Measurement, task: &TaskView<'_>) -> (Point2<f64>, Option<GoalRef>, bool) {
        let (goals, visited, terminal) = match *task {
            TaskView::MultiGoal { goals, visited, terminal } => (goals, visited, terminal),
            TaskView::MovingTarget { target } => return (target, None, false),
        };
        let position_of = |g: GoalRef| match g {
            GoalRef::Delivery(k) => goals[k],
            GoalRef::Terminal => terminal,
        };
        let unvisited = |g: GoalRef| matches!(g, GoalRef::Delivery(k) if !visited[k]);
        let st = &mut self.stuck;
        // An expired cooldown, or a switched-to goal that got visited, reverts to eq. (5).
        if st.cooldown_left == 0 || !st.switched_to.is_some_and(unvisited) {
            st.switched_to = None;
            st.cooldown_left = 0;
        }
        let mut goal = st.switched_to.unwrap_or_else(|| nearest_unvisited(&m.position, goals, visited));
        if st.pursued != Some(goal) {
            st.pursued = Some(goal);
            st.distances.clear();
        }
        let d = (position_of(goal) - m.position).norm();
        st.distances.push_back(d);
        let w = self.p.stuck.window_steps as usize;
        if st.distances.len() > w + 1 {
            st.distances.pop_front();
        }
        let stuck = st.distances.len() == w + 1
            && st.distances.front().is_some_and(|&old| old - d < self.p.stuck.min_progress_m);
        if stuck && st.switched_to.is_none() {
            // Next-best unvisited delivery goal by current distance (ties: lower index).
            let alternative = goals
                .iter()
                .enumerate()
                .filter(|&(k, _)| !visited[k] && GoalRef::Delivery(k) != goal)
                .min_by(|a, b| (a.1 - m.position).norm_squared().total_cmp(&(b.1 - m.position).norm_squared()))
                .map(|(k, _)| GoalRef::Delivery(k));
            if let Some(alt) = alternative {
                st.switched_to = Some(alt);
                st.cooldown_left = self.p.stuck.cooldown_steps;
                st.pursued = Some(alt);
                st.distances.clear();
                st.distances.push_back((position_of(alt) - m.position).norm());
                goal = alt;
            }
        }
        let switched = st.switched_to.is_some();
        if st.cooldown_left > 0 {
            st.cooldown_left -= 1;
        }
        (position_of(goal), Some(goal), switched)
    }

    fn features(&self, m: &Measurement, goal: &Point2<f64>) -> Features {
        let n = m.ranges.len();
        let nearest = m.nearest_ray();
        let d_min = m.d_min();
        let nearest_bearing = lidar::world_bearing(nearest, n, m.heading);
        let to_goal = goal - m.position;
        let goal_bearing = to_goal.y.atan2(to_goal.x);
        Features {
            d_min,
            nearest_bearing,
            goal_bearing,
            goal_distance: to_goal.norm(),
            free_heading: self.free_heading(m, goal_bearing),
            repulsive_heading: angle::wrap(nearest_bearing + std::f64::consts::PI),
        }
    }

    /// ψ_free (§A2): score each ray by its windowed clearance, capped at r_clear and normalised,
    /// plus δ·cos(bearing − ψ_g); take the top-K rays and return their clearance-weighted
    /// circular mean (the best ray alone if the mean is degenerate).
    fn free_heading(&self, m: &Measurement, goal_bearing: f64) -> f64 {
        let n = m.ranges.len();
        let r_clear = self.p.clearance.r_clear_m;
        let window = self.p.free_space.window_half_width_deg.to_radians();
        let delta = self.p.free_space.goal_alignment_weight;
        let k = self.p.free_space.top_k.min(n);
        // (score, index, clearance, world bearing) of the best K, kept sorted (K is tiny).
        let mut best: Vec<(f64, usize, f64, f64)> = Vec::with_capacity(k + 1);
        for i in 0..n {
            let rel = lidar::bearing(i, n);
            let c = lidar::clearance_along(&m.ranges, rel, window);
            let b = angle::wrap(m.heading + rel);
            let score = c.min(r_clear) / r_clear + delta * (b - goal_bearing).cos();
            let pos = best.iter().position(|e| score > e.0).unwrap_or(best.len());
            if pos < k {
                best.insert(pos, (score, i, c, b));
                best.truncate(k);
            }
        }
        let (sx, sy) = best.iter().fold((0.0, 0.0), |(x, y), e| (x + e.2 * e.3.cos(), y + e.2 * e.3.sin()));
        if sx.hypot(sy) > 1e-9 { sy.atan2(sx) } else { best.first().map_or(m.heading, |e| e.3) }
    }

    /// Clearance along a world direction from the current scan.
    fn clearance(&self, m: &Measurement, world_heading: f64) -> f64 {
        lidar::clearance_along(&m.ranges, world_heading - m.heading, self.p.free_space.window_half_width_deg.to_radians())
    }

    /// Whether moving at `speed` along `world_heading` for one step ends within r_stop of the
    /// obstacles seen in that direction (§A4: "steers into nearby obstacles").
    fn steers_into_obstacle(&self, m: &Measurement, world_heading: f64, speed: f64) -> bool {
        speed > SPEED_EPS
            && self.clearance(m, world_heading) - speed * self.common.uav.time_step_s < self.p.clearance.r_stop_m
    }

    /// A_rec and A_avoid for the discrete action set (§A3, §A4).
    fn discrete_sets(&self, m: &Measurement, a: &mut Advice) {
        let uav = &self.common.uav;
        let levels = uav.discrete_speed_levels;
        let dev = |d: Cardinal| angle::distance(d.heading(), a.advised_heading);
        let in_sector: Vec<Cardinal> =
            Cardinal::ALL.into_iter().filter(|&d| dev(d) <= a.sector_half_width + ANGLE_EPS).collect();
        // No cardinal inside a narrow sector: the closest one (lowest index among equals).
        let rec_dirs = if in_sector.is_empty() {
            let mut best = Cardinal::ALL[0];
            for d in Cardinal::ALL {
                if dev(d) < dev(best) - ANGLE_EPS {
                    best = d;
                }
            }
            vec![best]
        } else {
            in_sector
        };
        for act in DiscreteAction::all(levels) {
            let v = act.speed(uav);
            let id = act.id(levels);
            let over_cap = v > a.discrete_speed_cap + SPEED_EPS;
            if over_cap || self.steers_into_obstacle(m, act.direction.heading(), v) {
                a.avoided.insert(id);
            }
            if act.level >= 1 && !over_cap && rec_dirs.contains(&act.direction) {
                a.recommended.insert(id);
            }
        }
    }

    /// Whether `action` lies in the recommended set/region of `advice` for the state `m`.
    pub fn is_recommended(&self, advice: &Advice, m: &Measurement, action: &Action) -> bool {
        match action {
            Action::Discrete(d) => advice.recommended.contains(d.id(self.common.uav.discrete_speed_levels)),
            Action::Continuous(_) => match action.motion(m.heading, &self.common.uav) {
                Ok(mo) => {
                    mo.speed <= advice.speed_cap + SPEED_EPS
                        && angle::distance(mo.heading, advice.advised_heading) <= advice.sector_half_width + ANGLE_EPS
                }
                Err(_) => false,
            },
        }
    }

    /// Whether `action` lies in the avoided set of `advice` for the state `m`.
    pub fn is_avoided(&self, advice: &Advice, m: &Measurement, action: &Action) -> bool {
        match action {
            Action::Discrete(d) => advice.avoided.contains(d.id(self.common.uav.discrete_speed_levels)),
            Action::Continuous(_) => match action.motion(m.heading, &self.common.uav) {
                Ok(mo) => mo.speed > advice.speed_cap + SPEED_EPS || self.steers_into_obstacle(m, mo.heading, mo.speed),
                Err(_) => true,
            },
        }
    }

    /// Replay metadata (§III-E) of taking `action` in state `m` under `advice`.
    pub fn metadata(&self, advice: &Advice, m: &Measurement, action: &Action) -> ReplayMeta {
        ReplayMeta {
            regime: advice.regime,
            d_min: advice.features.d_min,
            in_recommended: self.is_recommended(advice, m, action),
            in_avoided: self.is_avoided(advice, m, action),
        }
    }

    /// The advisor-only policy (§IV-B): executes the advice deterministically (§A7).
    pub fn act(&self, advice: &Advice, m: &Measurement, space: ActionSpace) -> Action {
        let uav = &self.common.uav;
        match space {
            ActionSpace::Discrete => {
                let levels = uav.discrete_speed_levels;
                let rank = |d: &DiscreteAction| (angle::distance(d.direction.heading(), advice.advised_heading), -i32::from(d.level));
                let pick = |allowed: &dyn Fn(usize) -> bool| {
                    DiscreteAction::all(levels)
                        .filter(|d| d.level >= 1 && allowed(d.id(levels)))
                        .min_by(|a, b| rank(a).partial_cmp(&rank(b)).unwrap_or(std::cmp::Ordering::Equal))
                };
                let chosen = pick(&|id| advice.recommended.contains(id) && !advice.avoided.contains(id))
                    .or_else(|| pick(&|id| !advice.avoided.contains(id)))
                    .unwrap_or_else(|| {
                        let toward = DiscreteAction::all(levels)
                            .filter(|d| d.level == 0)
                            .min_by(|a, b| rank(a).partial_cmp(&rank(b)).unwrap_or(std::cmp::Ordering::Equal));
                        toward.unwrap_or(DiscreteAction { direction: Cardinal::Up, level: 0 })
                    });
                Action::Discrete(chosen)
            }
            ActionSpace::Continuous => {
                let max_turn = uav.yaw_change_max_rad();
                let turn = angle::diff(advice.advised_heading, m.heading).clamp(-max_turn, max_turn);
                let heading = angle::wrap(m.heading + turn);
                let room = self.clearance(m, heading) - self.p.clearance.r_stop_m;
                let speed = advice.speed_cap.min((room / uav.time_step_s).max(0.0));
                Action::Continuous(ContinuousAction { speed_mps: speed, yaw_change_rad: turn })
            }
        }
    }
}
