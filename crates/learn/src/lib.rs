//! `sarcoach-learn`: the online goal-conditioned learners of the paper (§III-D, §III-E) — Double
//! DQN for the discrete action set, SAC for the continuous one, the eq. (10) arbitration with the
//! advisor, and mode-aware prioritized replay (eq. 14) — on candle, CPU only.
//!
//! Deterministic: every random draw (weights, exploration, minibatches, SAC noise) comes from a
//! seeded ChaCha generator owned by the agent. No DDS, no async runtime, no clock and no file I/O
//! of its own; checkpoints are exchanged as tensor maps that the caller writes.

pub mod agent;
pub mod arbitration;
pub mod dqn;
pub mod error;
pub mod nn;
pub mod obs;
pub mod params;
pub mod replay;
pub mod sac;

pub use agent::{
    Agent, AgentSpec, Algorithm, Counters, Decision, Guidance, Guide, PolicySnapshot, StepPart,
};
pub use arbitration::{Component, Execution, from_continuous, to_continuous};
pub use error::LearnError;
pub use params::{GuidanceParams, LearnerParams};
pub use replay::{ReplayKind, ReplayState};
