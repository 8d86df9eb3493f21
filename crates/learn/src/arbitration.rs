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

/// How a learner's action becomes the executed one (docs/design.md §L8). A method has its own
/// (advised: [`Execution::Arbitrated`], else [`Execution::Learner`]); an evaluation may fly a
/// trained learner under another.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Execution {
    /// Eq. (10) as the H-methods train with it: π_rec, π_safe or π_exp drawn with ω(s); the speed
    /// cap is part of A_avoid.
    Arbitrated,
    /// The learner's own action, no advice.
    Learner,
    /// The learner's own action unless it steers into an obstacle (A_avoid's clearance and
    /// swept-disk tests without the speed cap); then the nearest yaw change that does not at the
    /// same speed (discrete: the best action that does not), hovering when none does.
    CollisionShield,
    /// Eq. (10), but the speed cap binds only π_rec and π_safe: π_exp's action is replaced only
    /// when it steers into an obstacle (the cap as a soft bias).
    CapsInShield,
}

impl Execution {
    /// Every execution, in the order of the tables.
    pub const ALL: [Execution; 4] = [
        Execution::Arbitrated,
        Execution::Learner,
        Execution::CollisionShield,
        Execution::CapsInShield,
    ];

    /// Name on the command line and in the records.
    pub fn name(self) -> &'static str {
        match self {
            Execution::Arbitrated => "arbitrated",
            Execution::Learner => "learner",
            Execution::CollisionShield => "collision-shield",
            Execution::CapsInShield => "caps-in-shield",
        }
    }

    /// Whether eq. (10)'s components are drawn.
    pub fn draws_components(self) -> bool {
        matches!(self, Execution::Arbitrated | Execution::CapsInShield)
    }
}

impl std::str::FromStr for Execution {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Execution::ALL
            .into_iter()
            .find(|e| e.name() == s)
            .ok_or_else(|| {
                let known: Vec<&str> = Execution::ALL.iter().map(|e| e.name()).collect();
                format!("unknown execution `{s}` (known: {})", known.join(", "))
            })
    }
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
        Component::Recommend => {
            argmax_where(q, |i| advice.recommended.contains(i)).unwrap_or_else(safe)
        }
        Component::Safe => safe(),
        Component::Explore => explore,
    }
}

/// The continuous action of `component` for the raw learner action `raw` in state `m`, with the
/// arbitration settings `ap` (design L2).
pub fn continuous(
    raw: ContinuousAction,
    advice: &Advice,
    reader: &AdviceReader,
    m: &Measurement,
    component: Component,
    uav: &UavParams,
    ap: &ArbitrationParams,
) -> ContinuousAction {
    continuous_as(
        raw,
        advice,
        reader,
        m,
        component,
        uav,
        ap,
        Execution::Arbitrated,
    )
}

/// [`continuous`] under `execution` ([`Execution::Arbitrated`] or [`Execution::CapsInShield`]):
/// under the latter π_exp's sample is replaced only when it steers into an obstacle.
#[allow(clippy::too_many_arguments)]
pub fn continuous_as(
    raw: ContinuousAction,
    advice: &Advice,
    reader: &AdviceReader,
    m: &Measurement,
    component: Component,
    uav: &UavParams,
    ap: &ArbitrationParams,
    execution: Execution,
) -> ContinuousAction {
    let max_turn = uav.yaw_change_max_rad();
    let capped = raw.speed_mps.min(advice.speed_cap).max(0.0);
    let explore_replaced = |a: &Action| {
        if execution == Execution::CapsInShield {
            reader.collides(advice, m, a)
        } else {
            reader.is_avoided(advice, m, a)
        }
    };
    match component {
        // π_exp kept out of the avoided region: an avoided sample goes through π_safe.
        Component::Explore
            if ap.explore_outside_avoided && explore_replaced(&Action::Continuous(raw)) =>
        {
            continuous(raw, advice, reader, m, Component::Safe, uav, ap)
        }
        Component::Explore => raw,
        Component::Recommend => {
            let heading = m.heading + raw.yaw_change_rad;
            let off = angle::diff(heading, advice.advised_heading)
                .clamp(-advice.sector_half_width, advice.sector_half_width);
            let turn =
                angle::diff(advice.advised_heading + off, m.heading).clamp(-max_turn, max_turn);
            let projected = ContinuousAction {
                speed_mps: capped,
                yaw_change_rad: turn,
            };
            if ap.recommend_falls_back_to_safe
                && reader.is_avoided(advice, m, &Action::Continuous(projected))
            {
                continuous(projected, advice, reader, m, Component::Safe, uav, ap)
            } else {
                projected
            }
        }
        Component::Safe => nearest_turn(raw.yaw_change_rad, capped, uav, ap, |a| {
            !reader.is_avoided(advice, m, a)
        }),
    }
}

/// At `speed`, the yaw change nearest `turn` (searched outward in `safe_turn_step_deg` steps
/// within |Δψ|max) whose action is `ok`; hovering with the clamped `turn` when none is.
fn nearest_turn(
    turn: f64,
    speed: f64,
    uav: &UavParams,
    ap: &ArbitrationParams,
    ok: impl Fn(&Action) -> bool,
) -> ContinuousAction {
    let max_turn = uav.yaw_change_max_rad();
    let at = |turn: f64| ContinuousAction {
        speed_mps: speed,
        yaw_change_rad: turn,
    };
    let base = turn.clamp(-max_turn, max_turn);
    if ok(&Action::Continuous(at(base))) {
        return at(base);
    }
    let step = ap.safe_turn_step_deg.to_radians();
    let steps = if step > 0.0 {
        (2.0 * max_turn / step).ceil() as i64
    } else {
        0
    };
    for k in 1..=steps {
        for sign in [1.0, -1.0] {
            let turn = base + sign * k as f64 * step;
            if turn.abs() <= max_turn + 1e-12 && ok(&Action::Continuous(at(turn))) {
                return at(turn);
            }
        }
    }
    ContinuousAction {
        speed_mps: 0.0,
        yaw_change_rad: base,
    }
}

/// The collision-only shield ([`Execution::CollisionShield`]) on a continuous action: `raw`
/// itself unless it steers into an obstacle, else the nearest yaw change at the same speed that
/// does not, else a hover. The flag says whether the shield replaced `raw`.
pub fn collision_shield(
    raw: ContinuousAction,
    advice: &Advice,
    reader: &AdviceReader,
    m: &Measurement,
    uav: &UavParams,
    ap: &ArbitrationParams,
) -> (ContinuousAction, bool) {
    let ok = |a: &Action| !reader.collides(advice, m, a);
    if ok(&Action::Continuous(raw)) {
        return (raw, false);
    }
    (
        nearest_turn(raw.yaw_change_rad, raw.speed_mps.max(0.0), uav, ap, ok),
        true,
    )
}

/// The discrete actions (ids) that steer into an obstacle under `advice` (A_avoid without the
/// speed cap); hovering is never among them.
pub fn colliding(
    advice: &Advice,
    reader: &AdviceReader,
    m: &Measurement,
    levels: u8,
) -> ActionMask {
    let mut mask = ActionMask::default();
    for d in sarcoach_core::DiscreteAction::all(levels) {
        if reader.collides(advice, m, &Action::Discrete(d)) {
            mask.insert(d.id(levels));
        }
    }
    mask
}

/// Network action in [−1, 1]² → (v, Δψ).
pub fn to_continuous(a: [f32; 2], uav: &UavParams) -> ContinuousAction {
    let v = (f64::from(a[0].clamp(-1.0, 1.0)) + 1.0) * 0.5 * uav.v_max_mps;
    let turn = f64::from(a[1].clamp(-1.0, 1.0)) * uav.yaw_change_max_rad();
    ContinuousAction {
        speed_mps: v,
        yaw_change_rad: turn,
    }
}

/// (v, Δψ) → network action in [−1, 1]² (the inverse of [`to_continuous`] inside the bounds).
pub fn from_continuous(c: &ContinuousAction, uav: &UavParams) -> [f32; 2] {
    let a0 = (2.0 * c.speed_mps / uav.v_max_mps - 1.0).clamp(-1.0, 1.0);
    let a1 = (c.yaw_change_rad / uav.yaw_change_max_rad()).clamp(-1.0, 1.0);
    [a0 as f32, a1 as f32]
}
