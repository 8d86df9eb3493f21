//! `sarcoach-sim`: the deterministic UAV world of the paper (§II, §IV-A) — a 100×100 workspace of
//! axis-aligned 1×1 obstacle cells, an exact grid-traversal LiDAR, planar kinematics for both
//! action spaces, a swept-disk collision test, the battery model of eqs. (2)–(3), the multi-goal and
//! moving-target missions ([`Mission`], which a vehicle's mission node runs too), and the reward of eqs. (11)–(13), behind a Gymnasium-style
//! `reset(seed)` / `step(action)` interface ([`Env`]).
//!
//! It must stay pure: no DDS (ros2-client, rustdds), no async runtime, no clock and no file I/O in
//! its dependency tree. The same `(seed, params)` gives the same world and trajectory on any
//! machine: randomness comes only from ChaCha8 streams seeded by the caller, and all arithmetic is
//! IEEE-754 `f64` without platform-dependent intrinsics.

pub mod battery;
pub mod collision;
pub mod env;
pub mod lidar;
pub mod mission;
pub mod params;
pub mod planner;
pub mod reward;
pub mod target;
pub mod world;

pub use env::{Env, EpisodeEnd, Observation, Step, StepError, StepInfo};
pub use mission::{
    Mission, MissionError, MissionRules, MissionStep, Outcome, RewardView, Sensed, reward_input,
};
pub use params::{BatteryParams, RewardParams, ScenarioParams, SimParams, Task, WorldParams};
pub use reward::{RewardInput, RewardTerms};
pub use world::{Grid, World, WorldError};
