//! Reading an [`Advice`] against an action: is it recommended, is it avoided (§III-C, §A3–§A4),
//! the replay metadata of §III-E, and the advisor-only policy (§A7).
//!
//! An advice is self-sufficient: it carries the clearance geometry its A_avoid was computed
//! under ([`Envelope`]) and the risk MA-ER weighs its transition by, so an [`AdviceReader`] needs
//! nothing but the `/**` parameters (the vehicle and the LiDAR). The learner — in process or in
//! another node, reading `advice` off the wire — applies the advisor's own test to its
//! continuous actions and can never disagree with the advisor's parameters (docs/design.md §A8).
//! The advisor builds its discrete sets with the same functions.

use crate::rules::{Advice, ReplayMeta};
use sarcoach_core::{
    Action, ActionSpace, Cardinal, CommonParams, ContinuousAction, DiscreteAction, Measurement,
    UavParams, angle, lidar,
};

/// Tolerance for comparing speeds against caps (m/s).
pub(crate) const SPEED_EPS: f64 = 1e-9;
/// Tolerance for comparing headings against sector bounds (rad).
pub(crate) const ANGLE_EPS: f64 = 1e-9;

/// The clearance geometry of A_avoid (§A4) an advice was computed under: an action is avoided
/// when one step of it ends within `r_stop` of the obstacles seen in its direction, or when the
/// swept disk touches a scanned point before the step's travel.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Envelope {
    /// r_stop, m (Table I).
    pub r_stop: f64,
    /// Half-width of the rays judged together for one direction, rad (§A2, §A4).
    pub window_half_width: f64,
    /// Radius of the swept disk: the airframe's radius plus the contact margin, m (§A4).
    pub swept_radius: f64,
}

/// Applies advice to actions with the `/**` parameters alone.
#[derive(Debug, Clone)]
pub struct AdviceReader {
    uav: UavParams,
    max_range: f64,
    /// (cos, sin) of each ray's body bearing, for the swept-disk test.
    pub(crate) ray_dirs: Vec<(f64, f64)>,
}

impl AdviceReader {
    /// A reader for the vehicle and LiDAR of `common` (validated by the caller's loader).
    pub fn new(common: &CommonParams) -> Self {
        AdviceReader {
            uav: common.uav.clone(),
            max_range: common.lidar.max_range_m,
            ray_dirs: lidar::ray_directions(common.lidar.num_rays),
        }
    }

    /// Clearance along a world direction from the scan of `m`, rays within the envelope's window.
    pub(crate) fn clearance(&self, e: &Envelope, m: &Measurement, world_heading: f64) -> f64 {
        lidar::clearance_along(&m.ranges, world_heading - m.heading, e.window_half_width)
    }

    /// How far the swept disk can go along a world direction before it touches a scanned obstacle
    /// point (§A4).
    pub(crate) fn free_travel(&self, e: &Envelope, m: &Measurement, world_heading: f64) -> f64 {
        if m.ranges.len() == self.ray_dirs.len() {
            lidar::free_travel(
                &m.ranges,
                &self.ray_dirs,
                world_heading - m.heading,
                e.swept_radius,
                self.max_range,
            )
        } else {
            lidar::free_travel(
                &m.ranges,
                &lidar::ray_directions(m.ranges.len()),
                world_heading - m.heading,
                e.swept_radius,
                self.max_range,
            )
        }
    }

    /// Whether moving at `speed` along `world_heading` for one step ends within r_stop of the
    /// obstacles seen in that direction, or sweeps into one (§A4: "steers into nearby obstacles").
    fn steers_into_obstacle(
        &self,
        e: &Envelope,
        m: &Measurement,
        world_heading: f64,
        speed: f64,
    ) -> bool {
        let travel = speed * self.uav.time_step_s;
        speed > SPEED_EPS
            && (self.clearance(e, m, world_heading) - travel < e.r_stop
                || travel > self.free_travel(e, m, world_heading))
    }

    /// Whether `action` lies in the recommended set/region of `advice` for the state `m`.
    pub fn is_recommended(&self, advice: &Advice, m: &Measurement, action: &Action) -> bool {
        match action {
            Action::Discrete(d) => advice
                .recommended
                .contains(d.id(self.uav.discrete_speed_levels)),
            Action::Continuous(_) => match action.motion(m.heading, &self.uav) {
                Ok(mo) => {
                    mo.speed <= advice.speed_cap + SPEED_EPS
                        && angle::distance(mo.heading, advice.advised_heading)
                            <= advice.sector_half_width + ANGLE_EPS
                }
                Err(_) => false,
            },
        }
    }

    /// Whether `action` lies in the avoided set of `advice` for the state `m`.
    pub fn is_avoided(&self, advice: &Advice, m: &Measurement, action: &Action) -> bool {
        match action {
            Action::Discrete(d) => advice
                .avoided
                .contains(d.id(self.uav.discrete_speed_levels)),
            Action::Continuous(_) => match action.motion(m.heading, &self.uav) {
                Ok(mo) => {
                    mo.speed > advice.speed_cap + SPEED_EPS
                        || self.steers_into_obstacle(&advice.envelope, m, mo.heading, mo.speed)
                }
                Err(_) => true,
            },
        }
    }

    /// Whether `action` steers into an obstacle under the clearance envelope of `advice` (§A4's
    /// r_stop and swept-disk tests) whatever its speed: A_avoid without the speed cap, the test of
    /// the collision-only shield (docs/design.md §L8). Hovering never collides.
    pub fn collides(&self, advice: &Advice, m: &Measurement, action: &Action) -> bool {
        match action.motion(m.heading, &self.uav) {
            Ok(mo) => self.steers_into_obstacle(&advice.envelope, m, mo.heading, mo.speed),
            Err(_) => true,
        }
    }

    /// Replay metadata (§III-E) of taking `action` in state `m` under `advice`.
    pub fn metadata(&self, advice: &Advice, m: &Measurement, action: &Action) -> ReplayMeta {
        ReplayMeta {
            regime: advice.regime,
            d_min: advice.features.d_min,
            risk: advice.risk,
            in_recommended: self.is_recommended(advice, m, action),
            in_avoided: self.is_avoided(advice, m, action),
        }
    }

    /// The advisor-only policy (§IV-B): executes the advice deterministically (§A7).
    pub fn act(&self, advice: &Advice, m: &Measurement, space: ActionSpace) -> Action {
        let uav = &self.uav;
        match space {
            ActionSpace::Discrete => {
                let levels = uav.discrete_speed_levels;
                let rank = |d: &DiscreteAction| {
                    (
                        angle::distance(d.direction.heading(), advice.advised_heading),
                        -i32::from(d.level),
                    )
                };
                let pick = |allowed: &dyn Fn(usize) -> bool| {
                    DiscreteAction::all(levels)
                        .filter(|d| d.level >= 1 && allowed(d.id(levels)))
                        .min_by(|a, b| {
                            rank(a)
                                .partial_cmp(&rank(b))
                                .unwrap_or(std::cmp::Ordering::Equal)
                        })
                };
                let chosen =
                    pick(&|id| advice.recommended.contains(id) && !advice.avoided.contains(id))
                        .or_else(|| pick(&|id| !advice.avoided.contains(id)))
                        .unwrap_or_else(|| {
                            let toward = DiscreteAction::all(levels)
                                .filter(|d| d.level == 0)
                                .min_by(|a, b| {
                                    rank(a)
                                        .partial_cmp(&rank(b))
                                        .unwrap_or(std::cmp::Ordering::Equal)
                                });
                            toward.unwrap_or(DiscreteAction {
                                direction: Cardinal::Up,
                                level: 0,
                            })
                        });
                Action::Discrete(chosen)
            }
            ActionSpace::Continuous => {
                let max_turn = uav.yaw_change_max_rad();
                let turn =
                    angle::diff(advice.advised_heading, m.heading).clamp(-max_turn, max_turn);
                let heading = angle::wrap(m.heading + turn);
                let e = &advice.envelope;
                let room =
                    (self.clearance(e, m, heading) - e.r_stop).min(self.free_travel(e, m, heading));
                let speed = advice.speed_cap.min((room / uav.time_step_s).max(0.0));
                Action::Continuous(ContinuousAction {
                    speed_mps: speed,
                    yaw_change_rad: turn,
                })
            }
        }
    }
}
