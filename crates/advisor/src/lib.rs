//! `sarcoach-advisor`: the fixed, interpretable rule-based advisor of the paper (§III-B..D).
//! From one measured state and the mission it computes the features (d_min, nearest-obstacle
//! bearing, goal bearing ψ_g, free-space heading ψ_free, repulsive heading ψ_rep), the active goal
//! (eq. 5 with the stuck detector's temporary switch), the regime, the advised heading (eq. 6),
//! the speed cap (eq. 7, near-goal cap, eq. 8), the recommended and avoided action sets for both
//! action spaces, the arbitration weights (eq. 9), the replay metadata of §III-E, and the
//! deterministic advisor-only policy.
//!
//! It must stay pure: no DDS (ros2-client, rustdds), no async runtime, no clock and no file I/O in
//! its dependency tree. It reads only measurable quantities (`sarcoach_core::Measurement`,
//! `TaskView`), never the simulator's internals, so it runs unchanged behind DDS or on a vehicle.

pub mod params;
mod reading;
mod rules;

pub use params::{AdvisorParams, Weights};
pub use reading::{AdviceReader, Envelope};
pub use rules::{ActionMask, Advice, Advisor, Features, Regime, ReplayMeta};
