//! Parameters of the `advisor` block (`params/advisor.yaml`, Table I). Units and sources are
//! documented in the YAML file; here they are typed and checked.

use sarcoach_core::CommonParams;
use sarcoach_core::params::{Bound, ParamError, Range, check_bounds, ensure, int, real};
use serde::{Deserialize, Serialize};

/// Clearance thresholds r_stop < r_avoid < r_clear, m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClearanceParams {
    /// Emergency threshold r_stop.
    pub r_stop_m: f64,
    /// Avoidance threshold r_avoid.
    pub r_avoid_m: f64,
    /// Nominal clearance r_clear.
    pub r_clear_m: f64,
    /// Margin added to the body radius when testing whether a step's swept disk would touch a
    /// scanned obstacle point (A_avoid, §A4).
    pub contact_margin_m: f64,
}

/// Speed caps of eq. (7), m/s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedParams {
    /// v_stop.
    pub v_stop_mps: f64,
    /// v_avoid.
    pub v_avoid_mps: f64,
    /// v_clear.
    pub v_clear_mps: f64,
}

/// Tolerated sector half-widths around ψ_adv, degrees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SectorParams {
    /// Δψ_emg.
    pub emergency_half_width_deg: f64,
    /// Δψ_avoid.
    pub avoidance_half_width_deg: f64,
    /// Δψ_nom.
    pub nominal_half_width_deg: f64,
}

/// Free-space heading ψ_free.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FreeSpaceParams {
    /// Top-K clearance directions.
    pub top_k: usize,
    /// δ: weight of goal alignment against normalised clearance.
    pub goal_alignment_weight: f64,
    /// Half-width of the window of rays judged together for one direction, degrees.
    pub window_half_width_deg: f64,
}

/// Battery thresholds of eq. (8), in state-of-charge units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryThresholds {
    /// b_warn.
    pub warn: f64,
    /// b_crit.
    pub critical: f64,
}

/// Stuck detector and goal switch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StuckParams {
    /// W_stuck, steps.
    pub window_steps: u32,
    /// ε_prog, m.
    pub min_progress_m: f64,
    /// T_cool, steps.
    pub cooldown_steps: u32,
}

/// One regime's (ω_avoid, ω_rec, ω_exp).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Weights {
    /// ω_avoid (weight of π_safe).
    pub avoid: f64,
    /// ω_rec (weight of π_rec).
    pub recommend: f64,
    /// ω_exp (weight of π_exp).
    pub explore: f64,
}

/// Eq. (9) table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightTable {
    /// m_t = emg.
    pub emergency: Weights,
    /// m_t = obs.
    pub avoidance: Weights,
    /// m_t = nom.
    pub nominal: Weights,
}

/// Everything in the `advisor` block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdvisorParams {
    /// Clearance thresholds.
    pub clearance: ClearanceParams,
    /// Speed caps.
    pub speed: SpeedParams,
    /// Sector half-widths.
    pub sector: SectorParams,
    /// Free-space heading.
    pub free_space: FreeSpaceParams,
    /// Battery thresholds.
    pub battery: BatteryThresholds,
    /// Stuck detector.
    pub stuck: StuckParams,
    /// Arbitration weights.
    pub weights: WeightTable,
}

impl AdvisorParams {
    /// The interval of every numeric key of the block.
    pub fn bounds(&self) -> Vec<Bound> {
        let (c, s, sec, f, b, st) = (
            &self.clearance,
            &self.speed,
            &self.sector,
            &self.free_space,
            &self.battery,
            &self.stuck,
        );
        const DISTANCE: Range = Range::left_open(0.0, 1000.0);
        const SPEED: Range = Range::closed(0.0, 100.0);
        const HALF_WIDTH: Range = Range::left_open(0.0, 180.0);
        const WEIGHT: Range = Range::closed(0.0, 1.0);
        let mut out = vec![
            real("clearance.r_stop_m", c.r_stop_m, DISTANCE, "m"),
            real("clearance.r_avoid_m", c.r_avoid_m, DISTANCE, "m"),
            real("clearance.r_clear_m", c.r_clear_m, DISTANCE, "m"),
            real(
                "clearance.contact_margin_m",
                c.contact_margin_m,
                Range::closed(0.0, 10.0),
                "m",
            ),
            real("speed.v_stop_mps", s.v_stop_mps, SPEED, "m/s"),
            real("speed.v_avoid_mps", s.v_avoid_mps, SPEED, "m/s"),
            real("speed.v_clear_mps", s.v_clear_mps, SPEED, "m/s"),
            real(
                "sector.emergency_half_width_deg",
                sec.emergency_half_width_deg,
                HALF_WIDTH,
                "deg",
            ),
            real(
                "sector.avoidance_half_width_deg",
                sec.avoidance_half_width_deg,
                HALF_WIDTH,
                "deg",
            ),
            real(
                "sector.nominal_half_width_deg",
                sec.nominal_half_width_deg,
                HALF_WIDTH,
                "deg",
            ),
            int(
                "free_space.top_k",
                f.top_k,
                Range::closed(1.0, 4096.0),
                "directions",
            ),
            // Normalised clearance lies in [0, 1]; δ beyond 10 would let the goal outweigh any
            // clearance ten times over.
            real(
                "free_space.goal_alignment_weight",
                f.goal_alignment_weight,
                Range::closed(0.0, 10.0),
                "",
            ),
            real(
                "free_space.window_half_width_deg",
                f.window_half_width_deg,
                Range::closed(0.0, 180.0),
                "deg",
            ),
            // State of charge, as BatteryState.percentage.
            real("battery.warn", b.warn, Range::closed(0.0, 1.0), ""),
            real("battery.critical", b.critical, Range::closed(0.0, 1.0), ""),
            int(
                "stuck.window_steps",
                st.window_steps,
                Range::closed(1.0, 100_000.0),
                "steps",
            ),
            real(
                "stuck.min_progress_m",
                st.min_progress_m,
                Range::closed(0.0, 1000.0),
                "m",
            ),
            int(
                "stuck.cooldown_steps",
                st.cooldown_steps,
                Range::closed(0.0, 1_000_000.0),
                "steps",
            ),
        ];
        for (w, [avoid, recommend, explore]) in [
            (
                &self.weights.emergency,
                [
                    "weights.emergency.avoid",
                    "weights.emergency.recommend",
                    "weights.emergency.explore",
                ],
            ),
            (
                &self.weights.avoidance,
                [
                    "weights.avoidance.avoid",
                    "weights.avoidance.recommend",
                    "weights.avoidance.explore",
                ],
            ),
            (
                &self.weights.nominal,
                [
                    "weights.nominal.avoid",
                    "weights.nominal.recommend",
                    "weights.nominal.explore",
                ],
            ),
        ] {
            out.extend([
                real(avoid, w.avoid, WEIGHT, ""),
                real(recommend, w.recommend, WEIGHT, ""),
                real(explore, w.explore, WEIGHT, ""),
            ]);
        }
        out
    }

    /// Checks every key's interval, then the constraints between keys, including those against
    /// the common parameters (eq. 4).
    pub fn validate(&self, common: &CommonParams) -> Result<(), ParamError> {
        check_bounds(&self.bounds())?;
        let c = &self.clearance;
        ensure(
            c.r_stop_m < c.r_avoid_m && c.r_avoid_m < c.r_clear_m,
            "r_stop_m < r_avoid_m < r_clear_m (§III-C)",
            || format!("{} < {} < {}", c.r_stop_m, c.r_avoid_m, c.r_clear_m),
        )?;
        // The free-space score caps clearance at r_clear: beyond the LiDAR's range no ray can reach it.
        ensure(
            c.r_clear_m <= common.lidar.max_range_m,
            "clearance.r_clear_m <= lidar.max_range_m",
            || format!("{} > {}", c.r_clear_m, common.lidar.max_range_m),
        )?;
        let s = &self.speed;
        let (v_max, v_near) = (common.uav.v_max_mps, common.mission.near_goal_speed_mps);
        ensure(
            s.v_stop_mps >= 0.0
                && s.v_stop_mps <= s.v_avoid_mps
                && s.v_avoid_mps <= s.v_clear_mps
                && s.v_clear_mps <= v_max,
            "0 <= v_stop <= v_avoid <= v_clear <= v_max (eq. 4)",
            || {
                format!(
                    "0 <= {} <= {} <= {} <= {v_max}",
                    s.v_stop_mps, s.v_avoid_mps, s.v_clear_mps
                )
            },
        )?;
        ensure(v_near <= s.v_clear_mps, "v_near <= v_clear (eq. 4)", || {
            format!("{v_near} > {}", s.v_clear_mps)
        })?;
        let f = &self.free_space;
        ensure(
            f.top_k <= common.lidar.num_rays,
            "free_space.top_k <= lidar.num_rays",
            || format!("{} > {}", f.top_k, common.lidar.num_rays),
        )?;
        let b = &self.battery;
        ensure(
            b.warn > b.critical,
            "battery.warn > battery.critical (§III-C)",
            || format!("warn {}, critical {}", b.warn, b.critical),
        )?;
        for (w, name) in [
            (
                &self.weights.emergency,
                "weights.emergency sum to 1 (eq. 9)",
            ),
            (
                &self.weights.avoidance,
                "weights.avoidance sum to 1 (eq. 9)",
            ),
            (&self.weights.nominal, "weights.nominal sum to 1 (eq. 9)"),
        ] {
            let parts = [w.avoid, w.recommend, w.explore];
            ensure(
                (parts.iter().sum::<f64>() - 1.0).abs() <= 1e-9,
                name,
                || format!("({}, {}, {})", w.avoid, w.recommend, w.explore),
            )?;
        }
        Ok(())
    }
}
