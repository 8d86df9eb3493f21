//! Parameters shared by every node (the `/**` block of `params/common.yaml`): the vehicle, the
//! LiDAR and the mission geometry. Values, units and sources are documented in the YAML file;
//! here they are typed and checked.
//!
//! Every numeric parameter of every block is declared beside its key with the interval a vehicle
//! or an experiment can mean ([`Bound`], as a ROS 2 parameter descriptor declares a range); a
//! block's `validate` checks those intervals first and then the constraints between keys.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A parameter set that breaks one of its constraints.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// A value outside the interval declared for its key.
    #[error("{key} = {value}: must be in {range}{}", with_space(.unit))]
    OutOfRange {
        /// The key, `group.key` within its block.
        key: &'static str,
        /// The value as given (shortest form; exponent form for very large or small values).
        value: String,
        /// The interval.
        range: Range,
        /// The unit (empty for a pure number).
        unit: &'static str,
    },
    /// A constraint between keys.
    #[error("constraint `{constraint}` violated: {detail}")]
    Constraint {
        /// The constraint, written as it is checked (e.g. `r_stop_m < r_avoid_m < r_clear_m`).
        constraint: &'static str,
        /// The offending values.
        detail: String,
    },
}

/// Returns `Err` naming `constraint` unless `ok`.
pub fn ensure(
    ok: bool,
    constraint: &'static str,
    detail: impl FnOnce() -> String,
) -> Result<(), ParamError> {
    if ok {
        Ok(())
    } else {
        Err(ParamError::Constraint {
            constraint,
            detail: detail(),
        })
    }
}

/// A closed or half-open interval of the real line; NaN lies in none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Lower end.
    pub lo: f64,
    /// Whether `lo` itself is excluded.
    pub lo_open: bool,
    /// Upper end.
    pub hi: f64,
    /// Whether `hi` itself is excluded.
    pub hi_open: bool,
}

impl Range {
    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Range {
            lo,
            lo_open: false,
            hi,
            hi_open: false,
        }
    }

    /// `(lo, hi]`.
    pub const fn left_open(lo: f64, hi: f64) -> Self {
        Range {
            lo,
            lo_open: true,
            hi,
            hi_open: false,
        }
    }

    /// `[lo, hi)`.
    pub const fn right_open(lo: f64, hi: f64) -> Self {
        Range {
            lo,
            lo_open: false,
            hi,
            hi_open: true,
        }
    }

    /// `(lo, hi)`.
    pub const fn open(lo: f64, hi: f64) -> Self {
        Range {
            lo,
            lo_open: true,
            hi,
            hi_open: true,
        }
    }

    /// Whether `x` lies in the interval (false for NaN).
    pub fn contains(&self, x: f64) -> bool {
        let above = if self.lo_open {
            x > self.lo
        } else {
            x >= self.lo
        };
        let below = if self.hi_open {
            x < self.hi
        } else {
            x <= self.hi
        };
        above && below
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (l, r) = (
            if self.lo_open { '(' } else { '[' },
            if self.hi_open { ')' } else { ']' },
        );
        write!(f, "{l}{}, {}{r}", show(self.lo), show(self.hi))
    }
}

fn with_space(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// `v` in its shortest form, exponent form outside [1e-4, 1e9).
fn show(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

/// One numeric parameter with the interval declared for it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// The key, `group.key` within its block.
    pub key: &'static str,
    /// Its value.
    pub value: f64,
    /// The interval it must lie in.
    pub range: Range,
    /// Its unit (empty for a pure number).
    pub unit: &'static str,
    /// Whether the parameter is an integer (its YAML value is written without a fraction).
    pub integer: bool,
}

/// A real-valued parameter `key` in `range` (`unit` empty for a pure number).
pub fn real(key: &'static str, value: f64, range: Range, unit: &'static str) -> Bound {
    Bound {
        key,
        value,
        range,
        unit,
        integer: false,
    }
}

/// An integer parameter `key` in `range`.
pub fn int(key: &'static str, value: impl TryInto<u64>, range: Range, unit: &'static str) -> Bound {
    // Every integer parameter is unsigned and far below 2^53 once in range; one that does not
    // fit u64 is out of every range.
    let value = value.try_into().map_or(f64::INFINITY, |v| v as f64);
    Bound {
        key,
        value,
        range,
        unit,
        integer: true,
    }
}

impl Bound {
    /// `Err` naming the key unless the value lies in the interval.
    pub fn check(&self) -> Result<(), ParamError> {
        if self.range.contains(self.value) {
            return Ok(());
        }
        let value = if self.integer && self.value < 1e15 {
            format!("{}", self.value as u64)
        } else {
            show(self.value)
        };
        Err(ParamError::OutOfRange {
            key: self.key,
            value,
            range: self.range,
            unit: self.unit,
        })
    }
}

impl Bound {
    /// Values just outside the interval, for tests of what a loader refuses: past each end (the
    /// end itself where it is open; one beyond for an integer, a millionth of the end's
    /// magnitude, at least 1e-6, for a real where it is closed) and, for a real, NaN. An integer
    /// has no value below 0 (every integer parameter is unsigned) or past an upper end of 1e18
    /// and more (none a u64 would hold).
    pub fn just_outside(&self) -> Vec<f64> {
        let r = self.range;
        let mut out = Vec::new();
        if self.integer {
            if r.hi < 1e18 {
                out.push(if r.hi_open { r.hi } else { r.hi + 1.0 });
            }
            if r.lo_open && r.lo >= 0.0 {
                out.push(r.lo);
            } else if r.lo >= 1.0 {
                out.push(r.lo - 1.0);
            }
        } else {
            let step = |x: f64| x.abs().max(1.0) * 1e-6;
            out.push(if r.hi_open { r.hi } else { r.hi + step(r.hi) });
            out.push(if r.lo_open { r.lo } else { r.lo - step(r.lo) });
            out.push(f64::NAN);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_just_outside_lie_outside_and_next_to_the_ends() {
        let closed = real("a.x", 1.0, Range::closed(-2.0, 5e6), "m");
        let v = closed.just_outside();
        assert_eq!(v.len(), 3);
        assert_eq!(v[0], 5e6 + 5.0);
        assert_eq!(v[1], -2.0 - 2e-6);
        assert!(v[2].is_nan());
        let open = real("a.y", 1.0, Range::open(0.0, 1.0), "");
        assert_eq!(&open.just_outside()[..2], &[1.0, 0.0]);
        for b in [closed, open] {
            assert!(b.just_outside().iter().all(|&x| !b.range.contains(x)));
        }
        // Integers: one past each end, nothing below zero or beyond what a u64 holds.
        assert_eq!(
            int("a.n", 3u64, Range::closed(1.0, 10.0), "").just_outside(),
            [11.0, 0.0]
        );
        assert_eq!(
            int("a.n", 3u64, Range::closed(0.0, 10.0), "").just_outside(),
            [11.0]
        );
        assert_eq!(
            int("a.n", 3u64, Range::left_open(0.0, 10.0), "").just_outside(),
            [11.0, 0.0]
        );
        assert!(
            int("a.s", 3u64, Range::closed(0.0, u64::MAX as f64), "")
                .just_outside()
                .is_empty()
        );
    }
}

/// Checks every bound, the first violation an error naming its key.
pub fn check_bounds(bounds: &[Bound]) -> Result<(), ParamError> {
    bounds.iter().try_for_each(Bound::check)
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

    /// The interval of every key: what a multirotor can mean, and what keeps every per-step
    /// quantity finite.
    pub fn bounds(&self) -> [Bound; 5] {
        [
            real(
                "uav.v_max_mps",
                self.v_max_mps,
                Range::left_open(0.0, 100.0),
                "m/s",
            ),
            real(
                "uav.yaw_change_max_deg",
                self.yaw_change_max_deg,
                Range::left_open(0.0, 180.0),
                "deg",
            ),
            real(
                "uav.time_step_s",
                self.time_step_s,
                Range::left_open(0.0, 10.0),
                "s",
            ),
            // A free cell's centre must be a collision-free pose, and the disk must fit through a
            // one-cell corridor (the world's 4-connectivity rule relies on both): under half a cell.
            real(
                "uav.body_radius_m",
                self.body_radius_m,
                Range::open(0.0, 0.5),
                "m",
            ),
            // 4 directions × the levels are the discrete action ids, kept in a 64-bit set.
            int(
                "uav.discrete_speed_levels",
                self.discrete_speed_levels,
                Range::closed(2.0, 16.0),
                "",
            ),
        ]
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
    /// The interval of every key.
    pub fn bounds(&self) -> [Bound; 2] {
        [
            int(
                "lidar.num_rays",
                self.num_rays,
                Range::closed(4.0, 4096.0),
                "",
            ),
            real(
                "lidar.max_range_m",
                self.max_range_m,
                Range::left_open(0.0, 1000.0),
                "m",
            ),
        ]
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

    /// The interval of every key.
    pub fn bounds(&self) -> [Bound; 5] {
        [
            real(
                "mission.workspace_size_m",
                self.workspace_size_m,
                Range::closed(4.0, 4096.0),
                "m",
            ),
            // Goals lie at least world.min_separation_m apart; a capture region is a few metres.
            real(
                "mission.capture_radius_m",
                self.capture_radius_m,
                Range::left_open(0.0, 10.0),
                "m",
            ),
            real(
                "mission.near_goal_distance_m",
                self.near_goal_distance_m,
                Range::left_open(0.0, 100.0),
                "m",
            ),
            real(
                "mission.near_goal_speed_mps",
                self.near_goal_speed_mps,
                Range::closed(0.0, 100.0),
                "m/s",
            ),
            int(
                "mission.max_steps",
                self.max_steps,
                Range::closed(1.0, 10_000_000.0),
                "steps",
            ),
        ]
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
    /// The interval of every key of the block.
    pub fn bounds(&self) -> Vec<Bound> {
        [
            &self.uav.bounds()[..],
            &self.lidar.bounds(),
            &self.mission.bounds(),
        ]
        .concat()
    }

    /// Checks every key's interval, then the constraints between keys.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_bounds(&self.bounds())?;
        let w = self.mission.workspace_size_m;
        ensure(
            w.fract() == 0.0,
            "mission.workspace_size_m is a whole number of 1 m cells",
            || format!("got {w}"),
        )?;
        ensure(
            self.mission.near_goal_speed_mps <= self.uav.v_max_mps,
            "mission.near_goal_speed_mps <= uav.v_max_mps (eq. 4)",
            || {
                format!(
                    "{} > {}",
                    self.mission.near_goal_speed_mps, self.uav.v_max_mps
                )
            },
        )
    }
}
