//! Parameters of the `advisor` block (`params/advisor.yaml`, Table I). Units and sources are
//! documented in the YAML file; here they are typed and checked.

use sarcoach_core::CommonParams;
use sarcoach_core::params::{ParamError, ensure, ensure_positive};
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
    /// Checks every constraint, including those against the common parameters (eq. 4).
    pub fn validate(&self, common: &CommonParams) -> Result<(), ParamError> {
        let c = &self.clearance;
        ensure_positive(c.r_stop_m, "clearance.r_stop_m > 0")?;
        ensure(c.r_stop_m < c.r_avoid_m && c.r_avoid_m < c.r_clear_m, "r_stop_m < r_avoid_m < r_clear_m (§III-C)", || format!("{} < {} < {}", c.r_stop_m, c.r_avoid_m, c.r_clear_m))?;
        ensure(c.contact_margin_m.is_finite() && c.contact_margin_m >= 0.0, "clearance.contact_margin_m >= 0", || format!("got {:?}", c.contact_margin_m))?;
        let s = &self.speed;
        let (v_max, v_near) = (common.uav.v_max_mps, common.mission.near_goal_speed_mps);
        ensure(s.v_stop_mps >= 0.0 && s.v_stop_mps <= s.v_avoid_mps && s.v_avoid_mps <= s.v_clear_mps && s.v_clear_mps <= v_max, "0 <= v_stop <= v_avoid <= v_clear <= v_max (eq. 4)", || {
            format!("0 <= {} <= {} <= {} <= {v_max}", s.v_stop_mps, s.v_avoid_mps, s.v_clear_mps)
        })?;
        ensure(v_near <= s.v_clear_mps, "v_near <= v_clear (eq. 4)", || format!("{v_near} > {}", s.v_clear_mps))?;
        for (w, name) in [
            (self.sector.emergency_half_width_deg, "0 < sector.emergency_half_width_deg <= 180"),
            (self.sector.avoidance_half_width_deg, "0 < sector.avoidance_half_width_deg <= 180"),
            (self.sector.nominal_half_width_deg, "0 < sector.nominal_half_width_deg <= 180"),
        ] {
            ensure(w.is_finite() && w > 0.0 && w <= 180.0, name, || format!("got {w}"))?;
        }
        let f = &self.free_space;
        ensure(f.top_k >= 1 && f.top_k <= common.lidar.num_rays, "1 <= free_space.top_k <= lidar.num_rays", || format!("got {:?}", f.top_k))?;
        ensure(f.goal_alignment_weight.is_finite() && f.goal_alignment_weight >= 0.0, "free_space.goal_alignment_weight >= 0", || format!("got {:?}", f.goal_alignment_weight))?;
        ensure(f.window_half_width_deg.is_finite() && (0.0..=180.0).contains(&f.window_half_width_deg), "0 <= free_space.window_half_width_deg <= 180", || {
            format!("got {:?}", f.window_half_width_deg)
        })?;
        let b = &self.battery;
        ensure(b.critical >= 0.0 && b.warn > b.critical, "b_warn > b_crit >= 0 (§III-C)", || format!("warn {}, critical {}", b.warn, b.critical))?;
        ensure(self.stuck.window_steps >= 1, "stuck.window_steps >= 1", || format!("got {:?}", self.stuck.window_steps))?;
        ensure(self.stuck.min_progress_m.is_finite() && self.stuck.min_progress_m >= 0.0, "stuck.min_progress_m >= 0", || format!("got {:?}", self.stuck.min_progress_m))?;
        for (w, name) in [
            (&self.weights.emergency, "weights.emergency in [0,1] summing to 1 (eq. 9)"),
            (&self.weights.avoidance, "weights.avoidance in [0,1] summing to 1 (eq. 9)"),
            (&self.weights.nominal, "weights.nominal in [0,1] summing to 1 (eq. 9)"),
        ] {
            let parts = [w.avoid, w.recommend, w.explore];
            ensure(parts.iter().all(|x| (0.0..=1.0).contains(x)) && (parts.iter().sum::<f64>() - 1.0).abs() <= 1e-9, name, || format!("({}, {}, {})", w.avoid, w.recommend, w.explore))?;
        }
        Ok(())
    }
}
