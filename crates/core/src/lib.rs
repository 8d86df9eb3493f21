//! `sarcoach-core`: the small set of pure types that every other sarcoach crate shares — the
//! parameters common to all nodes (vehicle, LiDAR, mission geometry), the two action spaces and
//! exactly how an action commands heading and speed, angle arithmetic, the LiDAR bearing layout
//! and how any planar scan maps onto it (`scan`), planar rigid transforms (`pose`),
//! the measured quantities a node can rebuild from messages, and the active-goal rule of eq. (5).
//!
//! It must stay pure: no DDS (ros2-client, rustdds), no async runtime, no clock and no file I/O
//! may enter its dependency tree. Everything here is deterministic arithmetic on plain data.

pub mod action;
pub mod angle;
pub mod goal;
pub mod lidar;
pub mod measure;
pub mod params;
pub mod pose;
pub mod scan;

pub use action::{Action, ActionSpace, Cardinal, ContinuousAction, DiscreteAction, Motion};
pub use measure::{Measurement, TaskView};
pub use nalgebra::{Point2, Vector2};
pub use params::{CommonParams, LidarParams, MissionParams, ParamError, UavParams};
