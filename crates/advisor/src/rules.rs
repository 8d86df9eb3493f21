//! The advisory rules. Decisions where the paper is silent are in docs/design.md (§A1–§A7).

use crate::params::{AdvisorParams, Weights};
use crate::reading::{ANGLE_EPS, AdviceReader, Envelope, SPEED_EPS};
use nalgebra::Point2;
use sarcoach_core::goal::{GoalRef, nearest_unvisited};
use sarcoach_core::{
    Cardinal, CommonParams, DiscreteAction, Measurement, ParamError, TaskView, angle, lidar,
};
use std::collections::VecDeque;

/// Scans up to this many rays keep the free-space scratch on the stack.
const STACK_RAYS: usize = 64;
/// Free-space scores (§A2) are compared in buckets of this size: two rays whose scores fall in
/// one bucket tie, and ties go to the lower ray index. Mirror-image rays about ψ_g have scores that
/// differ only by rounding (~1e-16); without buckets, rounding picked between them.
const SCORE_BUCKET: f64 = 1e-9;

/// The bucket of a free-space score (a total order: equal buckets are ties).
#[inline]
fn score_bucket(score: f64) -> i64 {
    (score / SCORE_BUCKET).round() as i64
}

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
    /// Adds action `id` to the set (ids from 64 on cannot be held and are ignored; the params
    /// allow at most 4 × 16 = 64 discrete actions).
    #[inline]
    pub fn insert(&mut self, id: usize) {
        if id < 64 {
            self.0 |= 1 << id;
        }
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
    /// The clearance geometry A_avoid was computed under, for the continuous test (§A4, §A8).
    pub envelope: Envelope,
    /// w_risk's argument (§III-E, §L4): clamp((r_avoid − d_min)/(r_avoid − r_stop), 0, 1).
    pub risk: f64,
}

/// Replay metadata of §III-E.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReplayMeta {
    /// m_t.
    pub regime: Regime,
    /// d_min(s_t).
    pub d_min: f64,
    /// w_risk's argument, decided by the advisor ([`Advice::risk`]).
    pub risk: f64,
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
    envelope: Envelope,
    reader: AdviceReader,
}

impl Advisor {
    /// An advisor with validated parameters.
    pub fn new(params: AdvisorParams, common: CommonParams) -> Result<Self, ParamError> {
        common.validate()?;
        params.validate(&common)?;
        let envelope = Envelope {
            r_stop: params.clearance.r_stop_m,
            window_half_width: params.free_space.window_half_width_deg.to_radians(),
            swept_radius: common.uav.body_radius_m + params.clearance.contact_margin_m,
        };
        let reader = AdviceReader::new(&common);
        Ok(Self {
            p: params,
            common,
            stuck: StuckState::default(),
            envelope,
            reader,
        })
    }

    /// Applies this advisor's advice to actions (the same reader a learner builds from `/**`).
    pub fn reader(&self) -> &AdviceReader {
        &self.reader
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
        self.advise_seen(m, task, None)
    }

    /// [`Self::advise`] for a vehicle whose scan did not observe every sector (`observed[i]`:
    /// a valid reading fell in sector `i`, `sarcoach_core::scan`; docs/design.md §G19). The
    /// regime, d_min and the nearest-obstacle bearing (eqs. 6–7) are those of the observed
    /// sectors: an unobserved one reads `graph.unobserved_range_m`, which must keep the vehicle
    /// out of it (free-space heading, A_avoid) but must not hold it in the avoidance regime for
    /// ever. With every sector observed, or none, it is [`Self::advise`].
    pub fn advise_seen(
        &mut self,
        m: &Measurement,
        task: &TaskView<'_>,
        observed: Option<&[bool]>,
    ) -> Advice {
        let (goal, goal_ref, switched) = self.select_goal(m, task);
        let features = self.features(m, &goal, observed);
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
            Regime::Emergency => (
                features.repulsive_heading,
                s.v_stop_mps,
                self.p.sector.emergency_half_width_deg,
                self.p.weights.emergency,
            ),
            Regime::Avoidance => (
                features.free_heading,
                s.v_avoid_mps,
                self.p.sector.avoidance_half_width_deg,
                self.p.weights.avoidance,
            ),
            Regime::Nominal => (
                features.goal_bearing,
                s.v_clear_mps,
                self.p.sector.nominal_half_width_deg,
                self.p.weights.nominal,
            ),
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
        let risk = ((c.r_avoid_m - features.d_min) / (c.r_avoid_m - c.r_stop_m)).clamp(0.0, 1.0);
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
            envelope: self.envelope,
            risk,
        };
        self.discrete_sets(m, &mut advice);
        advice
    }

    /// Active goal: eq. (5), or the target; the stuck detector's temporary switch on top.
    fn select_goal(
        &mut self,
        m: &Measurement,
        task: &TaskView<'_>,
    ) -> (Point2<f64>, Option<GoalRef>, bool) {
        let (goals, visited, terminal) = match *task {
            TaskView::MultiGoal {
                goals,
                visited,
                terminal,
            } => (goals, visited, terminal),
            TaskView::MovingTarget { target } => return (target, None, false),
        };
        let position_of = |g: GoalRef| match g {
            GoalRef::Delivery(k) => goals[k],
            GoalRef::Terminal => terminal,
        };
        // `get`: a switched-to goal from an earlier state that this task no longer has (a
        // malformed mission message with fewer goals) counts as gone, not as a panic.
        let unvisited = |g: GoalRef| matches!(g, GoalRef::Delivery(k) if visited.get(k) == Some(&false) && k < goals.len());
        let st = &mut self.stuck;
        // An expired cooldown, or a switched-to goal that got visited, reverts to eq. (5) with a
        // fresh history (§A1): the distances collected during the switch say nothing about
        // progress under eq. (5), even when eq. (5) now picks the same goal.
        if st.cooldown_left == 0 || !st.switched_to.is_some_and(unvisited) {
            if st.switched_to.take().is_some() {
                st.pursued = None;
                st.distances.clear();
            }
            st.cooldown_left = 0;
        }
        let mut goal = st
            .switched_to
            .unwrap_or_else(|| nearest_unvisited(&m.position, goals, visited));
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
            && st
                .distances
                .front()
                .is_some_and(|&old| old - d < self.p.stuck.min_progress_m);
        if stuck && st.switched_to.is_none() {
            // Next-best unvisited delivery goal by current distance (ties: lower index).
            let alternative = goals
                .iter()
                .enumerate()
                .filter(|&(k, _)| !visited[k] && GoalRef::Delivery(k) != goal)
                .min_by(|a, b| {
                    (a.1 - m.position)
                        .norm_squared()
                        .total_cmp(&(b.1 - m.position).norm_squared())
                })
                .map(|(k, _)| GoalRef::Delivery(k));
            if let Some(alt) = alternative {
                st.switched_to = Some(alt);
                st.cooldown_left = self.p.stuck.cooldown_steps;
                st.pursued = Some(alt);
                st.distances.clear();
                st.distances
                    .push_back((position_of(alt) - m.position).norm());
                goal = alt;
            }
        }
        let switched = st.switched_to.is_some();
        if st.cooldown_left > 0 {
            st.cooldown_left -= 1;
        }
        (position_of(goal), Some(goal), switched)
    }

    fn features(&self, m: &Measurement, goal: &Point2<f64>, observed: Option<&[bool]>) -> Features {
        let n = m.ranges.len();
        let partial = observed.filter(|o| o.len() == n && o.contains(&true) && o.contains(&false));
        let (nearest, d_min) = match partial {
            None => (m.nearest_ray(), m.d_min()),
            // The lowest index among equal minima, as `nearest_ray`.
            Some(o) => {
                let mut best = o.iter().position(|&seen| seen).unwrap_or(0);
                for i in (best + 1..n).filter(|&i| o[i]) {
                    if m.ranges[i] < m.ranges[best] {
                        best = i;
                    }
                }
                (best, m.ranges[best])
            }
        };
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
    /// circular mean — or the best ray alone when the mean is degenerate or points at something
    /// closer than the least clear of the top K (it would split around an obstacle).
    fn free_heading(&self, m: &Measurement, goal_bearing: f64) -> f64 {
        let best = self.free_space_top_k(m, goal_bearing);
        let r_clear = self.p.clearance.r_clear_m;
        let (sx, sy) = best.iter().fold((0.0, 0.0), |(x, y), e| {
            (x + e.2 * e.3.cos(), y + e.2 * e.3.sin())
        });
        let best_bearing = best.first().map_or(m.heading, |e| e.3);
        if sx.hypot(sy) <= 1e-9 {
            return best_bearing;
        }
        // Two free directions on either side of an obstacle average into the obstacle: the mean
        // is used only when it is itself at least as clear as the least clear of the top K.
        let mean = sy.atan2(sx);
        let floor = best.iter().map(|e| e.2).fold(f64::INFINITY, f64::min);
        if self.clearance(m, mean) + 1e-9 >= floor.min(r_clear) {
            mean
        } else {
            best_bearing
        }
    }

    /// The top K rays of the free-space score (§A2) as (score, index, windowed clearance, world
    /// bearing), best first (ties — scores in one [`SCORE_BUCKET`] — lower index first).
    fn free_space_top_k(&self, m: &Measurement, goal_bearing: f64) -> Vec<(f64, usize, f64, f64)> {
        let n = m.ranges.len();
        let r_clear = self.p.clearance.r_clear_m;
        let window = self.p.free_space.window_half_width_deg.to_radians();
        let delta = self.p.free_space.goal_alignment_weight;
        let k = self.p.free_space.top_k.min(n);
        let inc = lidar::increment(n);
        // Rays within ±window of ray i, the edge included (as lidar::clearance_along).
        let half = (window / inc + 1e-9).floor() as usize;
        // Windowed clearance of ray i: the rays within ±window of it (§A2).
        let windowed = |i: usize| {
            let mut c = m.ranges[i];
            for k in 1..=half.min(n / 2) {
                // Both sums stay under 2n.
                c = c
                    .min(m.ranges[lidar::ring_index(i + k, n)])
                    .min(m.ranges[lidar::ring_index(i + n - k, n)]);
            }
            c
        };
        // The top K by score (ties: lower index first) depend only on the scores' buckets, so the exact
        // score — one libm cos per ray — is needed only for rays that can reach the top K. A
        // bound: cos(ψ − ψ_g + bearing_i) by the angle-addition formula with the ray direction
        // table is within 1e-13 of the exact cosine, so `margin` brackets every exact score.
        let table;
        let dirs: &[(f64, f64)] = if n == self.reader.ray_dirs.len() {
            &self.reader.ray_dirs
        } else {
            table = lidar::ray_directions(n);
            &table
        };
        let (s0, c0) = (m.heading - goal_bearing).sin_cos();
        let margin = 1e-9 * (1.0 + delta);
        // Per ray: windowed clearance and approximate score (on the stack for the usual scans).
        let mut stack = [(0.0, 0.0); STACK_RAYS];
        let mut heap = Vec::new();
        let rays: &mut [(f64, f64)] = if n <= STACK_RAYS {
            &mut stack[..n]
        } else {
            heap.resize(n, (0.0, 0.0));
            &mut heap
        };
        for (i, ray) in rays.iter_mut().enumerate() {
            let c = windowed(i);
            *ray = (
                c,
                c.min(r_clear) / r_clear + delta * (c0 * dirs[i].0 - s0 * dirs[i].1),
            );
        }
        // The K-th largest approximate score, less the margin: no ray below it can be in the top K.
        let mut top = [f64::NEG_INFINITY; STACK_RAYS];
        let kth_lower = if k <= STACK_RAYS {
            let top = &mut top[..k];
            for &(_, a) in rays.iter() {
                if a > top[k - 1] {
                    let pos = top.iter().position(|&e| a > e).unwrap_or(k - 1);
                    top.copy_within(pos..k - 1, pos + 1);
                    top[pos] = a;
                }
            }
            top[k - 1] - margin
        } else {
            f64::NEG_INFINITY
        };
        // (score, index, clearance, world bearing) of the best K, kept sorted (K is tiny).
        let mut best: Vec<(f64, usize, f64, f64)> = Vec::with_capacity(k + 1);
        for (i, &(c, a)) in rays.iter().enumerate() {
            // Buckets are monotone in the score: below the K-th's bucket, never in the top K.
            if score_bucket(a + margin) < score_bucket(kth_lower) {
                continue;
            }
            let b = angle::wrap(m.heading + lidar::bearing(i, n));
            let score = c.min(r_clear) / r_clear + delta * (b - goal_bearing).cos();
            let key = score_bucket(score);
            let pos = best
                .iter()
                .position(|e| key > score_bucket(e.0))
                .unwrap_or(best.len());
            if pos < k {
                best.insert(pos, (score, i, c, b));
                best.truncate(k);
            }
        }
        best
    }

    /// Clearance along a world direction from the current scan.
    fn clearance(&self, m: &Measurement, world_heading: f64) -> f64 {
        self.reader.clearance(&self.envelope, m, world_heading)
    }

    /// A_rec and A_avoid for the discrete action set (§A3, §A4).
    fn discrete_sets(&self, m: &Measurement, a: &mut Advice) {
        let uav = &self.common.uav;
        let levels = uav.discrete_speed_levels;
        let dev = |d: Cardinal| angle::distance(d.heading(), a.advised_heading);
        let in_sector: Vec<Cardinal> = Cardinal::ALL
            .into_iter()
            .filter(|&d| dev(d) <= a.sector_half_width + ANGLE_EPS)
            .collect();
        // Clearance once per direction; each speed level then only compares its travel.
        let clearance = Cardinal::ALL.map(|d| self.clearance(m, d.heading()));
        let free = Cardinal::ALL.map(|d| self.reader.free_travel(&self.envelope, m, d.heading()));
        // No cardinal inside a narrow sector: of the cardinals within 90° of ψ_adv, the clearer
        // (clearance counted up to r_clear), then the closer, then the lower index (§A3).
        let rec_dirs = if in_sector.is_empty() {
            let r_clear = self.p.clearance.r_clear_m;
            let mut best: Option<Cardinal> = None;
            for d in Cardinal::ALL
                .into_iter()
                .filter(|&d| dev(d) <= std::f64::consts::FRAC_PI_2 + ANGLE_EPS)
            {
                let better = best.is_none_or(|b| {
                    let (cd, cb) = (
                        clearance[d.index()].min(r_clear),
                        clearance[b.index()].min(r_clear),
                    );
                    cd > cb + ANGLE_EPS
                        || ((cd - cb).abs() <= ANGLE_EPS && dev(d) < dev(b) - ANGLE_EPS)
                });
                if better {
                    best = Some(d);
                }
            }
            best.into_iter().collect()
        } else {
            in_sector
        };
        let r_stop = self.envelope.r_stop;
        for act in DiscreteAction::all(levels) {
            let v = act.speed(uav);
            let id = act.id(levels);
            let over_cap = v > a.discrete_speed_cap + SPEED_EPS;
            let travel = v * uav.time_step_s;
            let k = act.direction.index();
            let into_obstacle =
                v > SPEED_EPS && (clearance[k] - travel < r_stop || travel > free[k]);
            if over_cap || into_obstacle {
                a.avoided.insert(id);
            }
            if act.level >= 1 && !over_cap && !into_obstacle && rec_dirs.contains(&act.direction) {
                a.recommended.insert(id);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::*;
    use sarcoach_core::{
        Action, ActionSpace, CommonParams, ContinuousAction, LidarParams, MissionParams, UavParams,
    };
    use std::f64::consts::{FRAC_PI_2, PI};

    fn common() -> CommonParams {
        CommonParams {
            uav: UavParams {
                v_max_mps: 4.0,
                yaw_change_max_deg: 30.0,
                time_step_s: 0.5,
                body_radius_m: 0.25,
                discrete_speed_levels: 5,
            },
            lidar: LidarParams {
                num_rays: 36,
                max_range_m: 10.0,
            },
            mission: MissionParams {
                workspace_size_m: 100.0,
                capture_radius_m: 1.5,
                near_goal_distance_m: 3.0,
                near_goal_speed_mps: 1.0,
                max_steps: 800,
            },
        }
    }

    /// Table I.
    fn table1() -> AdvisorParams {
        let w = |avoid, recommend, explore| Weights {
            avoid,
            recommend,
            explore,
        };
        AdvisorParams {
            clearance: ClearanceParams {
                r_stop_m: 1.0,
                r_avoid_m: 2.0,
                r_clear_m: 5.0,
                contact_margin_m: 0.1,
            },
            speed: SpeedParams {
                v_stop_mps: 0.5,
                v_avoid_mps: 2.0,
                v_clear_mps: 4.0,
            },
            sector: SectorParams {
                emergency_half_width_deg: 30.0,
                avoidance_half_width_deg: 18.0,
                nominal_half_width_deg: 10.0,
            },
            free_space: FreeSpaceParams {
                top_k: 2,
                goal_alignment_weight: 0.2,
                window_half_width_deg: 10.0,
            },
            battery: BatteryThresholds {
                warn: 0.25,
                critical: 0.05,
            },
            stuck: StuckParams {
                window_steps: 10,
                min_progress_m: 1.0,
                cooldown_steps: 40,
            },
            weights: WeightTable {
                emergency: w(0.55, 0.35, 0.10),
                avoidance: w(0.35, 0.40, 0.25),
                nominal: w(0.15, 0.30, 0.55),
            },
        }
    }

    fn advisor() -> Advisor {
        Advisor::new(table1(), common()).unwrap()
    }

    /// At (50, 50) heading east, full battery, all rays at 10 m except those given.
    fn state(overrides: &[(usize, f64)]) -> Measurement {
        let mut ranges = vec![10.0; 36];
        for &(i, r) in overrides {
            ranges[i] = r;
        }
        Measurement {
            position: Point2::new(50.0, 50.0),
            heading: 0.0,
            speed: 0.0,
            battery: 1.0,
            ranges,
        }
    }

    fn target(x: f64, y: f64) -> TaskView<'static> {
        TaskView::MovingTarget {
            target: Point2::new(x, y),
        }
    }

    fn id(d: Cardinal, level: u8) -> usize {
        DiscreteAction {
            direction: d,
            level,
        }
        .id(5)
    }

    /// A 270° vehicle: the rear quarter (sectors 14–22, body 140°–220°) unobserved at r_avoid =
    /// 2 m. Told which sectors it saw, the advisor is in the regime of what it saw (nominal with
    /// 10 m all round; emergency for a 0.9 m return ahead) and still heads away from the unseen;
    /// not told, the unseen 2 m holds it in avoidance. Every sector observed: as `advise`.
    #[test]
    fn unobserved_sectors_do_not_set_the_regime() {
        let rear = 14..=22;
        let unseen: Vec<(usize, f64)> = rear.clone().map(|i| (i, 2.0)).collect();
        let observed: Vec<bool> = (0..36).map(|i| !rear.contains(&i)).collect();
        let goal = target(50.0, 70.0);
        let blind = advisor().advise(&state(&unseen), &goal);
        assert_eq!(
            (blind.regime, blind.features.d_min),
            (Regime::Avoidance, 2.0)
        );
        let seen = advisor().advise_seen(&state(&unseen), &goal, Some(&observed));
        assert_eq!((seen.regime, seen.features.d_min), (Regime::Nominal, 10.0));
        // The goal north of it: advised straight there (nominal: ψ_g), not into the unseen rear.
        assert!(
            (seen.advised_heading - FRAC_PI_2).abs() < 1e-12,
            "{}",
            seen.advised_heading
        );
        let mut close = unseen.clone();
        close.push((3, 0.9));
        let seen = advisor().advise_seen(&state(&close), &goal, Some(&observed));
        assert_eq!((seen.regime, seen.features.d_min), (Regime::Emergency, 0.9));
        assert!((seen.features.nearest_bearing - 30f64.to_radians()).abs() < 1e-12);
        // All observed (and none): bit for bit `advise`.
        for mask in [vec![true; 36], vec![false; 36]] {
            let m = state(&close);
            assert_eq!(
                advisor().advise_seen(&m, &goal, Some(&mask)),
                advisor().advise(&m, &goal)
            );
        }
    }

    #[test]
    fn regimes_headings_caps_and_weights_eqs_6_7_9() {
        let mut a = advisor();
        // Goal due north, 20 m away.
        let goal = target(50.0, 70.0);
        // Nearest obstacle on ray 9 (body 90° = world north) at 0.9 m: emergency, flee south.
        let adv = a.advise(&state(&[(9, 0.9)]), &goal);
        assert_eq!(adv.regime, Regime::Emergency);
        assert!((adv.advised_heading + FRAC_PI_2).abs() < 1e-12);
        assert_eq!(adv.speed_cap, 0.5);
        assert_eq!(adv.sector_half_width, 30f64.to_radians());
        assert_eq!(
            adv.weights,
            Weights {
                avoid: 0.55,
                recommend: 0.35,
                explore: 0.10
            }
        );
        // d_min exactly r_stop is still emergency (≤).
        assert_eq!(
            a.advise(&state(&[(9, 1.0)]), &goal).regime,
            Regime::Emergency
        );
        // 1.5 m: avoidance, ψ_free, v_avoid.
        let adv = a.advise(&state(&[(9, 1.5)]), &goal);
        assert_eq!(adv.regime, Regime::Avoidance);
        assert_eq!(adv.advised_heading, adv.features.free_heading);
        assert_eq!(adv.speed_cap, 2.0);
        assert_eq!(adv.weights.recommend, 0.40);
        // 2.0 m is still avoidance; 2.5 m is nominal: toward the goal at v_clear.
        assert_eq!(
            a.advise(&state(&[(9, 2.0)]), &goal).regime,
            Regime::Avoidance
        );
        let adv = a.advise(&state(&[(27, 2.5)]), &goal);
        assert_eq!(adv.regime, Regime::Nominal);
        assert!((adv.advised_heading - FRAC_PI_2).abs() < 1e-12);
        assert_eq!(adv.speed_cap, 4.0);
        assert_eq!(adv.weights.explore, 0.55);
        assert_eq!(adv.sector_half_width, 10f64.to_radians());
        // Features: d_min, nearest bearing (ray 27 = −90°), repulsive heading opposite to it.
        assert_eq!(adv.features.d_min, 2.5);
        assert!((adv.features.nearest_bearing + FRAC_PI_2).abs() < 1e-12);
        assert!((adv.features.repulsive_heading - FRAC_PI_2).abs() < 1e-12);
        assert!((adv.features.goal_distance - 20.0).abs() < 1e-12);
    }

    #[test]
    fn near_goal_and_battery_caps_eq_8() {
        let mut a = advisor();
        let open = state(&[]);
        assert_eq!(a.advise(&open, &target(52.0, 50.0)).speed_cap, 1.0); // within d_near = 3
        assert_eq!(a.advise(&open, &target(53.0, 50.0)).speed_cap, 1.0); // exactly d_near
        assert_eq!(a.advise(&open, &target(53.5, 50.0)).speed_cap, 4.0);
        let far = target(90.0, 50.0);
        let with_battery = |b| Measurement {
            battery: b,
            ..state(&[])
        };
        assert_eq!(a.advise(&with_battery(0.25), &far).speed_cap, 2.0); // b ≤ b_warn → v_avoid
        assert_eq!(a.advise(&with_battery(0.26), &far).speed_cap, 4.0);
        assert_eq!(a.advise(&with_battery(0.05), &far).speed_cap, 0.5); // b ≤ b_crit → v_stop
        // The minimum of all caps applies: near goal (1.0) and warn (2.0) → 1.0.
        assert_eq!(
            a.advise(&with_battery(0.2), &target(51.0, 50.0)).speed_cap,
            1.0
        );
    }

    #[test]
    fn discrete_sets_follow_sector_cap_and_obstacles() {
        let mut a = advisor();
        // Nominal, goal due east: A_rec = right at levels 1..4.
        let adv = a.advise(&state(&[(18, 3.0)]), &target(80.0, 50.0));
        let rec: Vec<usize> = adv.recommended.ids().collect();
        assert_eq!(
            rec,
            (1..=4).map(|l| id(Cardinal::Right, l)).collect::<Vec<_>>()
        );
        // Obstacle 3 m behind (west, ray 18): left at level ≥ 2 would end within r_stop
        // (3 − 2·0.5 = 2 > 1 is fine at level 2; 3 − 4·0.5 = 1 is not < 1; so none avoided...)
        assert!(
            adv.avoided.is_empty(),
            "{:?}",
            adv.avoided.ids().collect::<Vec<_>>()
        );
        // ... at 2.5 m, level 4 (2 m travel) ends 0.5 m away: avoided; level 3 (1.5 m) is 1.0: not.
        let adv = a.advise(&state(&[(18, 2.5)]), &target(80.0, 50.0));
        assert_eq!(
            adv.avoided.ids().collect::<Vec<_>>(),
            vec![id(Cardinal::Left, 4)]
        );
        // Emergency (v_stop = 0.5 < the 1 m/s level): creep at level 1 (§A5), faster is avoided.
        let adv = a.advise(&state(&[(0, 0.8)]), &target(80.0, 50.0));
        assert_eq!(adv.discrete_speed_cap, 1.0);
        assert!(adv.recommended.ids().all(|i| i % 5 == 1));
        // Fleeing west (ψ_rep = π): left is recommended, right at any speed steers into it.
        assert!(adv.recommended.contains(id(Cardinal::Left, 1)));
        for l in 1..5 {
            assert!(adv.avoided.contains(id(Cardinal::Right, l)));
        }
        for d in Cardinal::ALL {
            assert!(!adv.avoided.contains(id(d, 0)), "hovering is never avoided");
        }
        // A heading between two cardinals and outside the narrow nominal sector: the nearest one.
        let adv = a.advise(&state(&[]), &target(70.0, 58.0)); // ψ_g ≈ 21.8°
        let dirs: std::collections::HashSet<usize> = adv.recommended.ids().map(|i| i / 5).collect();
        assert_eq!(dirs, [Cardinal::Right.index()].into_iter().collect());
    }

    #[test]
    fn free_heading_points_into_the_open_gap() {
        let mut a = advisor();
        // Surrounded at 1.5 m except a gap of three rays around body 90° (north).
        let ranges: Vec<(usize, f64)> = (0..36)
            .filter(|i| !(8..=10).contains(i))
            .map(|i| (i, 1.5))
            .collect();
        let adv = a.advise(&state(&ranges), &target(50.0, 20.0)); // goal due south, behind a wall
        assert_eq!(adv.regime, Regime::Avoidance);
        assert!(
            angle::distance(adv.advised_heading, FRAC_PI_2) < 10f64.to_radians(),
            "{}",
            adv.advised_heading
        );
        // Avoidance sector contains north only: A_rec = up at levels ≤ v_avoid (1, 2).
        assert_eq!(
            adv.recommended.ids().collect::<Vec<_>>(),
            vec![id(Cardinal::Up, 1), id(Cardinal::Up, 2)]
        );
    }

    #[test]
    fn stuck_detector_switches_goal_for_the_cooldown_then_reverts() {
        let mut a = advisor();
        let goals = [Point2::new(60.0, 50.0), Point2::new(50.0, 75.0)];
        let visited = [false, false];
        let task = TaskView::MultiGoal {
            goals: &goals,
            visited: &visited,
            terminal: Point2::new(10.0, 10.0),
        };
        let m = state(&[]);
        // No progress: W_stuck + 1 identical distances trigger the switch on the 11th call.
        for k in 0..10 {
            let adv = a.advise(&m, &task);
            assert_eq!(adv.active_goal_ref, Some(GoalRef::Delivery(0)), "call {k}");
            assert!(!adv.goal_switched);
        }
        let adv = a.advise(&m, &task);
        assert_eq!(adv.active_goal_ref, Some(GoalRef::Delivery(1)));
        assert!(adv.goal_switched);
        assert!((adv.features.goal_bearing - FRAC_PI_2).abs() < 1e-12);
        // T_cool = 40 steps in all (the switch step included), then eq. (5) again.
        for _ in 0..39 {
            assert_eq!(
                a.advise(&m, &task).active_goal_ref,
                Some(GoalRef::Delivery(1))
            );
        }
        assert_eq!(
            a.advise(&m, &task).active_goal_ref,
            Some(GoalRef::Delivery(0))
        );
        // Progress of ≥ ε_prog over the window never triggers it.
        a.reset();
        for k in 0..30 {
            let moving = Measurement {
                position: Point2::new(50.0 + 0.2 * f64::from(k), 50.0),
                ..state(&[])
            };
            assert!(!a.advise(&moving, &task).goal_switched);
        }
        // With one unvisited goal there is nothing to switch to.
        a.reset();
        let one = [true, false];
        let task = TaskView::MultiGoal {
            goals: &goals,
            visited: &one,
            terminal: Point2::new(10.0, 10.0),
        };
        for _ in 0..30 {
            assert_eq!(
                a.advise(&m, &task).active_goal_ref,
                Some(GoalRef::Delivery(1))
            );
        }
        // All visited: the terminal (eq. 5).
        let all = [true, true];
        let task = TaskView::MultiGoal {
            goals: &goals,
            visited: &all,
            terminal: Point2::new(10.0, 10.0),
        };
        assert_eq!(a.advise(&m, &task).active_goal_ref, Some(GoalRef::Terminal));
    }

    #[test]
    fn a_switch_ends_with_a_fresh_history_even_for_the_same_goal() {
        // Regression (issue: a new 40-step switch one step after the previous ended). Stuck at A
        // with goal 0 nearest, the switch goes to goal 1; during the switch the vehicle reaches B,
        // where goal 1 is the nearest and where it then stays without progress. When the switch
        // ends, eq. (5) picks goal 1: its stuck window starts afresh, so the next switch comes
        // W_stuck + 1 calls later, not at once from the distances of the switch.
        let mut a = advisor();
        let goals = [Point2::new(60.0, 50.0), Point2::new(50.0, 75.0)];
        let visited = [false, false];
        let task = TaskView::MultiGoal {
            goals: &goals,
            visited: &visited,
            terminal: Point2::new(10.0, 10.0),
        };
        let at_a = state(&[]);
        let at_b = Measurement {
            position: Point2::new(50.0, 70.0),
            ..state(&[])
        };
        for _ in 0..10 {
            assert!(!a.advise(&at_a, &task).goal_switched);
        }
        let adv = a.advise(&at_a, &task);
        assert!(adv.goal_switched);
        assert_eq!(adv.active_goal_ref, Some(GoalRef::Delivery(1)));
        for _ in 0..39 {
            assert_eq!(
                a.advise(&at_b, &task).active_goal_ref,
                Some(GoalRef::Delivery(1))
            );
        }
        // The switch is over: eq. (5) picks goal 1 (5 m away against 22.4 m), unswitched, for
        // W_stuck + 1 = 11 calls; the 11th finds no progress over its window and switches to goal 0.
        for k in 0..10 {
            let adv = a.advise(&at_b, &task);
            assert_eq!(
                adv.active_goal_ref,
                Some(GoalRef::Delivery(1)),
                "call {k} after the switch"
            );
            assert!(!adv.goal_switched, "call {k} after the switch");
        }
        let adv = a.advise(&at_b, &task);
        assert!(adv.goal_switched);
        assert_eq!(adv.active_goal_ref, Some(GoalRef::Delivery(0)));
        // A task that suddenly has fewer goals (a malformed mission message) while the switch is
        // on: the switched-to goal is gone, eq. (5) again, no panic.
        let mut a = advisor();
        for _ in 0..11 {
            a.advise(&at_a, &task);
        }
        let one = [Point2::new(60.0, 50.0)];
        let shrunk = TaskView::MultiGoal {
            goals: &one,
            visited: &[false],
            terminal: Point2::new(10.0, 10.0),
        };
        let adv = a.advise(&at_a, &shrunk);
        assert_eq!(adv.active_goal_ref, Some(GoalRef::Delivery(0)));
        assert!(!adv.goal_switched);
    }

    /// The advice carries Table I's clearance geometry (r_stop 1 m, the 10° window, the 0.25 m
    /// airframe plus 0.1 m margin) and MA-ER's risk, by hand: clamp((2 − d_min)/(2 − 1), 0, 1).
    #[test]
    fn advice_carries_its_envelope_and_risk() {
        let goal = target(50.0, 80.0);
        for (d_min, risk) in [
            (0.8, 1.0),
            (1.0, 1.0),
            (1.5, 0.5),
            (1.75, 0.25),
            (2.0, 0.0),
            (4.0, 0.0),
        ] {
            let adv = advisor().advise(&state(&[(18, d_min)]), &goal);
            assert_eq!(adv.features.d_min, d_min);
            assert!(
                (adv.risk - risk).abs() < 1e-12,
                "d_min {d_min}: risk {}",
                adv.risk
            );
        }
        let e = advisor().advise(&state(&[]), &goal).envelope;
        assert_eq!((e.r_stop, e.swept_radius), (1.0, 0.35));
        assert!((e.window_half_width - 10f64.to_radians()).abs() < 1e-15);
    }

    #[test]
    fn continuous_region_metadata_and_advisor_only_policy() {
        let mut a = advisor();
        let m = state(&[(18, 4.0)]); // nominal; obstacle west
        let adv = a.advise(&m, &target(50.0, 80.0)); // goal north, ψ_adv = 90°
        let cont = |v, dpsi| {
            Action::Continuous(ContinuousAction {
                speed_mps: v,
                yaw_change_rad: dpsi,
            })
        };
        // Turning the full 30° toward 90° leaves the heading 60° off the sector: not recommended.
        assert!(!a.reader().is_recommended(&adv, &m, &cont(2.0, PI / 6.0)));
        // From a heading of 85°, a 5° turn lands on ψ_adv.
        let m85 = Measurement {
            heading: 85f64.to_radians(),
            ..m.clone()
        };
        let adv85 = a.advise(&m85, &target(50.0, 80.0));
        assert!(
            a.reader()
                .is_recommended(&adv85, &m85, &cont(3.0, 5f64.to_radians()))
        );
        assert!(
            !a.reader()
                .is_recommended(&adv85, &m85, &cont(4.5, 5f64.to_radians()))
                || adv85.speed_cap >= 4.0
        );
        let meta = a
            .reader()
            .metadata(&adv85, &m85, &cont(3.0, 5f64.to_radians()));
        assert_eq!(
            meta,
            ReplayMeta {
                regime: Regime::Nominal,
                d_min: 4.0,
                risk: 0.0,
                in_recommended: true,
                in_avoided: false
            }
        );
        // Discrete metadata reads the masks.
        let up4 = Action::Discrete(DiscreteAction {
            direction: Cardinal::Up,
            level: 4,
        });
        assert!(a.reader().metadata(&adv, &m, &up4).in_recommended);
        // Advisor-only, discrete: fastest recommended, not avoided action toward ψ_adv.
        assert_eq!(a.reader().act(&adv, &m, ActionSpace::Discrete), up4);
        // Advisor-only, continuous: turn clamped to |Δψ|max, speed at the cap.
        match a.reader().act(&adv, &m, ActionSpace::Continuous) {
            Action::Continuous(c) => {
                assert!((c.yaw_change_rad - PI / 6.0).abs() < 1e-12);
                assert_eq!(c.speed_mps, 4.0);
            }
            other => panic!("{other:?}"),
        }
        // Something 2.2 m ahead along the post-turn heading: the speed drops so that the step
        // ends r_stop away: (2.2 − 1.0) / 0.5 = 2.4 m/s.
        let blocked = state(&[(3, 2.2)]); // ray 3 = 30°
        let adv = a.advise(&blocked, &target(50.0, 80.0));
        match a.reader().act(&adv, &blocked, ActionSpace::Continuous) {
            Action::Continuous(c) => assert!((c.speed_mps - 2.4).abs() < 1e-9, "{c:?}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn free_heading_does_not_average_into_an_obstacle_between_two_gaps() {
        // A post 1.5 m dead ahead (rays −10°..10°), open elsewhere, goal far ahead: the two best
        // rays sit at ±30° and their mean (0°) would aim at the post.
        let mut a = advisor();
        let m = state(&[(35, 1.5), (0, 1.5), (1, 1.5)]);
        let adv = a.advise(
            &m,
            &TaskView::MovingTarget {
                target: Point2::new(90.0, 50.0),
            },
        );
        assert_eq!(adv.regime, Regime::Avoidance);
        let deg = adv.features.free_heading.to_degrees();
        assert!((deg.abs() - 30.0).abs() < 1e-6, "ψ_free = {deg}°");
        assert!(a.clearance(&m, adv.features.free_heading) >= 10.0 - 1e-9);
    }

    #[test]
    fn discrete_fallback_direction_is_the_clearer_neighbouring_cardinal() {
        // ψ_adv = 30° with a ±18° sector holds no cardinal; east (the nearer) is blocked 1.5 m
        // out, north is open: A_rec must go north, or the vehicle would creep into the post and
        // be pushed back by the emergency regime forever.
        let a = advisor();
        let m = state(&[(35, 1.5), (0, 1.5), (1, 1.5)]);
        let mut adv = advisor().advise(
            &m,
            &TaskView::MovingTarget {
                target: Point2::new(90.0, 50.0),
            },
        );
        adv.advised_heading = 30f64.to_radians();
        adv.sector_half_width = 18f64.to_radians();
        adv.discrete_speed_cap = 2.0;
        adv.recommended = ActionMask::default();
        adv.avoided = ActionMask::default();
        a.discrete_sets(&m, &mut adv);
        let up = |level: u8| {
            DiscreteAction {
                direction: Cardinal::Up,
                level,
            }
            .id(5)
        };
        assert_eq!(
            adv.recommended.ids().collect::<Vec<_>>(),
            vec![up(1), up(2)]
        );
        // With both neighbours equally open, the nearer one (east) wins.
        let open = state(&[]);
        adv.recommended = ActionMask::default();
        a.discrete_sets(&open, &mut adv);
        let right = |level: u8| {
            DiscreteAction {
                direction: Cardinal::Right,
                level,
            }
            .id(5)
        };
        assert_eq!(
            adv.recommended.ids().collect::<Vec<_>>(),
            vec![right(1), right(2)]
        );
    }

    /// The top K by the plain rule, computed another way: every ray's window found by angular
    /// distance in degrees, every exact score, then all rays sorted by (score bucket descending,
    /// index ascending) — what `free_heading` must select while skipping most cosines.
    fn top_k_exhaustive(a: &Advisor, m: &Measurement, goal_bearing: f64) -> Vec<(u64, usize)> {
        let n = m.ranges.len();
        let fs = &a.p.free_space;
        let r_clear = a.p.clearance.r_clear_m;
        let spacing = 360.0 / n as f64;
        let mut all: Vec<(i64, usize, f64)> = (0..n)
            .map(|i| {
                let c = (0..n)
                    .filter(|&j| {
                        let d = ((j as f64 - i as f64) * spacing).rem_euclid(360.0);
                        d.min(360.0 - d) <= fs.window_half_width_deg + 1e-7
                    })
                    .map(|j| m.ranges[j])
                    .fold(f64::INFINITY, f64::min);
                let b = angle::wrap(m.heading + lidar::bearing(i, n));
                let score =
                    c.min(r_clear) / r_clear + fs.goal_alignment_weight * (b - goal_bearing).cos();
                ((score * 1e9).round() as i64, i, score)
            })
            .collect();
        all.sort_by(|x, y| y.0.cmp(&x.0).then(x.1.cmp(&y.1)));
        all.into_iter()
            .take(fs.top_k.min(n))
            .map(|(_, i, s)| (s.to_bits(), i))
            .collect()
    }

    #[test]
    fn mirror_image_rays_tie_and_the_lower_index_wins() {
        // The goal on ray a and an obstacle on it: rays a ± k mirror each other about the goal
        // bearing and their scores differ only by rounding. Rays a ± 2 are the best (a ± 1 see
        // the obstacle in their ±10° window); with K = 1 the choice must be the lower index of
        // the two for every axis and heading, not whichever rounding favours.
        let mut p = table1();
        p.free_space.top_k = 1;
        let a = Advisor::new(p, common()).unwrap();
        for axis in 0..36usize {
            for k in 0..40 {
                let heading = angle::wrap(f64::from(k) * 9.1f64.to_radians() + 0.001);
                let mut ranges = vec![10.0; 36];
                ranges[axis] = 1.5;
                let m = Measurement {
                    position: Point2::new(50.0, 50.0),
                    heading,
                    speed: 0.0,
                    battery: 1.0,
                    ranges,
                };
                let goal_bearing = lidar::world_bearing(axis, 36, heading);
                let want = ((axis + 2) % 36).min((axis + 34) % 36);
                let top = a.free_space_top_k(&m, goal_bearing);
                assert_eq!(
                    top.iter().map(|e| e.1).collect::<Vec<_>>(),
                    vec![want],
                    "axis {axis}, heading {heading}"
                );
            }
        }
    }

    proptest::proptest! {
        #[test]
        fn pruned_free_space_search_selects_the_exhaustive_top_k(
            ranges in proptest::collection::vec(proptest::prop_oneof![0.2f64..10.0, proptest::sample::select(vec![1.0, 5.0, 10.0])], 36..=37),
            heading in -4.0f64..4.0,
            goal_bearing in -3.2f64..3.2,
            top_k in 1usize..6,
            delta in proptest::sample::select(vec![0.0, 0.2, 1.0, 3.0]),
            window in proptest::sample::select(vec![0.0, 10.0, 25.0]),
        ) {
            let mut p = table1();
            p.free_space = FreeSpaceParams { top_k, goal_alignment_weight: delta, window_half_width_deg: window };
            let a = Advisor::new(p, common()).unwrap();
            let m = Measurement { position: Point2::new(50.0, 50.0), heading, speed: 0.0, battery: 1.0, ranges };
            let got: Vec<(u64, usize)> = a.free_space_top_k(&m, goal_bearing).iter().map(|e| (e.0.to_bits(), e.1)).collect();
            proptest::prop_assert_eq!(got, top_k_exhaustive(&a, &m, goal_bearing));
        }
    }
}
