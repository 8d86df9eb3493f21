//! The two action spaces of §II-A and exactly how an action commands the vehicle.
//!
//! * Discrete (DQN family): `a = (d, level)` with `d ∈ {up, down, left, right}` and
//!   `level ∈ {0, …, L−1}` (L = 5 in the paper). The action sets the heading to the world-frame
//!   direction of `d` (up = +y/north, down = −y, left = −x, right = +x) and the speed to
//!   `level · v_max / (L−1)`, i.e. {0, 1, 2, 3, 4} m/s for v_max = 4. Id `= dir_index · L + level`
//!   in the order up, down, left, right (20 ids).
//! * Continuous (SAC family): `a = (v, Δψ)`; the heading becomes `ψ + Δψ` and the speed `v`.
//!   Finite values outside `[0, v_max] × [−|Δψ|max, |Δψ|max]` are clipped to the bounds; a
//!   non-finite value is an error.
//!
//! The simulator then moves the vehicle in a straight line along the new heading at the new speed
//! for one time step (see `sarcoach-sim`).

use crate::angle;
use crate::params::UavParams;
use std::f64::consts::{FRAC_PI_2, PI};

/// One of the four world-frame motion directions of the discrete action set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cardinal {
    /// +y (north).
    Up,
    /// −y (south).
    Down,
    /// −x (west).
    Left,
    /// +x (east).
    Right,
}

impl Cardinal {
    /// All directions in id order.
    pub const ALL: [Cardinal; 4] = [
        Cardinal::Up,
        Cardinal::Down,
        Cardinal::Left,
        Cardinal::Right,
    ];

    /// World-frame heading of the direction, radians.
    #[inline]
    pub fn heading(self) -> f64 {
        match self {
            Cardinal::Up => FRAC_PI_2,
            Cardinal::Down => -FRAC_PI_2,
            Cardinal::Left => PI,
            Cardinal::Right => 0.0,
        }
    }

    /// Position of the direction in [`Cardinal::ALL`].
    #[inline]
    pub fn index(self) -> usize {
        match self {
            Cardinal::Up => 0,
            Cardinal::Down => 1,
            Cardinal::Left => 2,
            Cardinal::Right => 3,
        }
    }
}

/// A discrete action: direction and speed level.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct DiscreteAction {
    /// Motion direction.
    pub direction: Cardinal,
    /// Speed level, `0..levels`.
    pub level: u8,
}

impl DiscreteAction {
    /// The action with id `id` (see the module docs), if `id < 4 · levels`.
    pub fn from_id(id: usize, levels: u8) -> Option<Self> {
        let l = levels as usize;
        if l == 0 || id >= 4 * l {
            return None;
        }
        Some(Self {
            direction: Cardinal::ALL[id / l],
            level: (id % l) as u8,
        })
    }

    /// The id of this action for `levels` speed levels.
    #[inline]
    pub fn id(self, levels: u8) -> usize {
        self.direction.index() * levels as usize + self.level as usize
    }

    /// Commanded speed of this action, m/s.
    #[inline]
    pub fn speed(self, uav: &UavParams) -> f64 {
        f64::from(self.level) * uav.speed_level_step_mps()
    }

    /// Every discrete action in id order.
    pub fn all(levels: u8) -> impl Iterator<Item = DiscreteAction> {
        (0..4 * levels as usize).filter_map(move |id| Self::from_id(id, levels))
    }
}

/// A continuous action: commanded speed and heading change over one step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContinuousAction {
    /// Commanded speed `v`, m/s.
    pub speed_mps: f64,
    /// Commanded yaw change `Δψ` over one step, rad.
    pub yaw_change_rad: f64,
}

/// Either kind of action.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// Discrete action.
    Discrete(DiscreteAction),
    /// Continuous action.
    Continuous(ContinuousAction),
}

/// Which action space a policy uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionSpace {
    /// 4 directions × speed levels.
    Discrete,
    /// (v, Δψ) in a box.
    Continuous,
}

/// What an action commands: the heading and speed held during the next step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// New heading ψ_{t+1}, rad in (−π, π].
    pub heading: f64,
    /// New speed v_{t+1}, m/s.
    pub speed: f64,
    /// Signed heading change ψ_{t+1} − ψ_t, wrapped, rad (enters the turning energy).
    pub yaw_change: f64,
}

/// An action that cannot be executed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ActionError {
    /// Speed level outside `0..levels`.
    #[error("discrete speed level {level} is out of range 0..{levels}")]
    LevelOutOfRange {
        /// The level given.
        level: u8,
        /// The number of levels.
        levels: u8,
    },
    /// NaN or infinite component.
    #[error(
        "continuous action has a non-finite component (speed {speed}, yaw change {yaw_change})"
    )]
    NonFinite {
        /// Speed given.
        speed: f64,
        /// Yaw change given.
        yaw_change: f64,
    },
}

impl Action {
    /// Resolves the action against the current heading (module docs give the rules).
    pub fn motion(&self, heading: f64, uav: &UavParams) -> Result<Motion, ActionError> {
        match *self {
            Action::Discrete(a) => {
                if a.level >= uav.discrete_speed_levels {
                    return Err(ActionError::LevelOutOfRange {
                        level: a.level,
                        levels: uav.discrete_speed_levels,
                    });
                }
                let h = a.direction.heading();
                Ok(Motion {
                    heading: h,
                    speed: a.speed(uav),
                    yaw_change: angle::diff(h, heading),
                })
            }
            Action::Continuous(a) => {
                if !a.speed_mps.is_finite() || !a.yaw_change_rad.is_finite() {
                    return Err(ActionError::NonFinite {
                        speed: a.speed_mps,
                        yaw_change: a.yaw_change_rad,
                    });
                }
                let max_turn = uav.yaw_change_max_rad();
                let turn = a.yaw_change_rad.clamp(-max_turn, max_turn);
                Ok(Motion {
                    heading: angle::wrap(heading + turn),
                    speed: a.speed_mps.clamp(0.0, uav.v_max_mps),
                    yaw_change: turn,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uav() -> UavParams {
        UavParams {
            v_max_mps: 4.0,
            yaw_change_max_deg: 30.0,
            time_step_s: 0.5,
            body_radius_m: 0.25,
            discrete_speed_levels: 5,
        }
    }

    #[test]
    fn discrete_ids_round_trip_and_speeds() {
        let all: Vec<_> = DiscreteAction::all(5).collect();
        assert_eq!(all.len(), 20);
        for (id, a) in all.iter().enumerate() {
            assert_eq!(a.id(5), id);
            assert_eq!(DiscreteAction::from_id(id, 5), Some(*a));
        }
        assert_eq!(DiscreteAction::from_id(20, 5), None);
        // id 13 = left (index 2), level 3 → 3 m/s west.
        let a = DiscreteAction::from_id(13, 5).unwrap();
        assert_eq!((a.direction, a.level), (Cardinal::Left, 3));
        let m = Action::Discrete(a).motion(0.0, &uav()).unwrap();
        assert_eq!(m.speed, 3.0);
        assert!((m.heading - PI).abs() < 1e-12);
        assert!((m.yaw_change.abs() - PI).abs() < 1e-12);
    }

    #[test]
    fn continuous_is_clipped_and_rejects_nan() {
        let u = uav();
        let m = Action::Continuous(ContinuousAction {
            speed_mps: 9.0,
            yaw_change_rad: -2.0,
        })
        .motion(0.1, &u)
        .unwrap();
        assert_eq!(m.speed, 4.0);
        assert!((m.yaw_change + PI / 6.0).abs() < 1e-12);
        assert!((m.heading - (0.1 - PI / 6.0)).abs() < 1e-12);
        let m = Action::Continuous(ContinuousAction {
            speed_mps: -1.0,
            yaw_change_rad: 0.0,
        })
        .motion(0.0, &u)
        .unwrap();
        assert_eq!(m.speed, 0.0);
        assert!(
            Action::Continuous(ContinuousAction {
                speed_mps: f64::NAN,
                yaw_change_rad: 0.0
            })
            .motion(0.0, &u)
            .is_err()
        );
        let bad = Action::Discrete(DiscreteAction {
            direction: Cardinal::Up,
            level: 5,
        });
        assert!(matches!(
            bad.motion(0.0, &u),
            Err(ActionError::LevelOutOfRange { .. })
        ));
    }
}
