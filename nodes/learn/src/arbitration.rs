//! Risk-adaptive arbitration, eq. (10): each step one component of the behaviour policy is drawn
//! with the advisor's regime weights ω(s) = (ω_avoid, ω_rec, ω_exp), and that component picks the
//! executed action (design §L2).
//!
//! - Discrete: π_rec = the highest learned Q among A_rec (π_safe when A_rec is empty);
//!   π_safe = the highest learned Q outside A_avoid (all actions when nothing is left);
//!   π_exp = the learner's own ε-greedy choice.
//! - Continuous: π_rec clips the speed to the advisor's cap and projects the post-action heading
//!   into the tolerated sector around ψ_adv (the turn limited to |Δψ|max), handing over to π_safe
//!   from there when the projected action is in the avoided region (unless
//!   `arbitration.recommend_falls_back_to_safe` is off); π_safe applies the same
//!   cap and, when the action would still steer into an obstacle, turns to the nearest yaw change
//!   (in `safe_turn_step_deg` steps within |Δψ|max) that does not, hovering when none does;
//!   π_exp = the raw SAC sample.
//! - With `arbitration.explore_outside_avoided` (design L2), π_exp stays out of A_avoid: the
//!   discrete ε-greedy choice is made among the actions outside A_avoid, and an avoided
//!   continuous sample goes through π_safe.

use crate::params::ArbitrationParams;
use rand::Rng;
use sarcoach_advisor::{ActionMask, Advice, AdviceReader, Weights};
use sarcoach_core::{Action, ContinuousAction, Measurement, UavParams, angle};

/// The component of eq. (10) that chose an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Component {
    /// π_rec.
    Recommend,
    /// π_safe.
    Safe,
    /// π_exp.
    Explore,
}

/// Draws the component from ω(s) (weights need not be normalised).
pub fn draw_component(w: &Weights, rng: &mut impl Rng) -> Component {
    let total = w.avoid + w.recommend + w.explore;
    let u = rng.random::<f64>() * total;
    if u < w.avoid {
        Component::Safe
    } else if u < w.avoid + w.recommend {
        Component::Recommend
    } else {
        Component::Explore
    }
}

fn argmax_where(q: &[f32], allowed: impl Fn(usize) -> bool) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, &v) in q.iter().enumerate() {
        if allowed(i) && best.is_none_or(|b| v > q[b]) {
            best = Some(i);
        }
    }
    best
}

/// Highest Q over all actions.
pub fn greedy(q: &[f32]) -> usize {
    argmax_where(q, |_| true).unwrap_or(0)
}

/// Highest Q outside `excluded` (over all actions when that leaves none).
pub fn greedy_outside(q: &[f32], excluded: ActionMask) -> usize {
    argmax_where(q, |i| !excluded.contains(i)).unwrap_or_else(|| greedy(q))
}

/// The discrete action of `component`; `explore` is the learner's own ε-greedy choice.
pub fn discrete(q: &[f32], advice: &Advice, component: Component, explore: usize) -> usize {
    let safe = || argmax_where(q, |i| !advice.avoided.contains(i)).unwrap_or_else(|| greedy(q));
    match component {
        Component::Recommend => argmax_where(q, |i| advice.recommended.contains(i)).unwrap_or_else(safe),
        Component::Safe => safe(),
        Component::Explore => explore,
    }
}

/// The continuous action of `component` for the raw learner action `raw` in state `m`, with the
/// arbitration settings `ap` (design L2).
pub fn continuous(raw: ContinuousAction, advice: &Advice, reader: &AdviceReader, m: &Measurement, component: Component, uav: &UavParams, ap: &ArbitrationParams) -> ContinuousAction {
    let max_turn = uav.yaw_change_max_rad();
    let capped = raw.speed_mps.min(advice.speed_cap).max(0.0);
    match component {
        // π_exp kept out of the avoided region: an avoided sample goes through π_safe.
        Component::Explore if ap.explore_outside_avoided && reader.is_avoided(advice, m, &Action::Continuous(raw)) => continuous(raw, advice, reader, m, Component::Safe, uav, ap),
        Component::Explore => raw,
        Component::Recommend => {
            let heading = m.heading + raw.yaw_change_rad;
            let off = angle::diff(heading, advice.advised_heading).clamp(-advice.sector_half_width, advice.sector_half_width);
            let turn = angle::diff(advice.advised_heading + off, m.heading).clamp(-max_turn, max_turn);
            let projected = ContinuousAction { speed_mps: capped, yaw_change_rad: turn };
            if ap.recommend_falls_back_to_safe && reader.is_avoided(advice, m, &Action::Continuous(projected)) { continuous(projected, advice, reader, m, Component::Safe, uav, ap) } else { projected }
        }
        Component::Safe => {
            let ok = |turn: f64| !reader.is_avoided(advice, m, &Action::Continuous(ContinuousAction { speed_mps: capped, yaw_change_rad: turn }));
            let base = raw.yaw_change_rad.clamp(-max_turn, max_turn);
            if ok(base) {
                return ContinuousAction { speed_mps: capped, yaw_change_rad: base };
            }
            let step = ap.safe_turn_step_deg.to_radians();
            let steps = if step > 0.0 { (2.0 * max_turn / step).ceil() as i64 } else { 0 };
            for k in 1..=steps {
                for sign in [1.0, -1.0] {
                    let turn = base + sign * k as f64 * step;
                    if turn.abs() <= max_turn + 1e-12 && ok(turn) {
                        return ContinuousAction { speed_mps: capped, yaw_change_rad: turn };
                    }
                }
            }
            ContinuousAction { speed_mps: 0.0, yaw_change_rad: base }
        }
    }
}

/// Network action in [−1, 1]² → (v, Δψ).
pub fn to_continuous(a: [f32; 2], uav: &UavParams) -> ContinuousAction {
    let v = (f64::from(a[0].clamp(-1.0, 1.0)) + 1.0) * 0.5 * uav.v_max_mps;
    let turn = f64::from(a[1].clamp(-1.0, 1.0)) * uav.yaw_change_max_rad();
    ContinuousAction { speed_mps: v, yaw_change_rad: turn }
}

/// (v, Δψ) → network action in [−1, 1]² (the inverse of [`to_continuous`] inside the bounds).
pub fn from_continuous(c: &ContinuousAction, uav: &UavParams) -> [f32; 2] {
    let a0 = (2.0 * c.speed_mps / uav.v_max_mps - 1.0).clamp(-1.0, 1.0);
    let a1 = (c.yaw_change_rad / uav.yaw_change_max_rad()).clamp(-1.0, 1.0);
    [a0 as f32, a1 as f32]
}
