//! `sarcoach-ros`: the sarcoach node graph over DDS (ros2-client + rustdds, no ROS installation):
//! the simulator, advisor, learner-controller and mission nodes and the bag recorder, each its own binary
//! (`src/bin/`). A node parses its arguments, loads its parameters, translates messages to and
//! from core types ([`convert`]) and keeps time; the world, the advisor's rules and the learning
//! are the same library calls the in-process harness makes.

pub mod advising;
pub mod app;
pub mod assemble;
pub mod bag;
pub mod convert;
pub mod dds;
pub mod frames;
pub mod guard;
pub mod ingress;
pub mod judge;
pub mod learner;
pub mod logline;
pub mod markers;
pub mod recording;
pub mod rosargs;
pub mod security;
pub mod settings;
pub mod simulator;
pub mod sync;
pub mod tf;
pub mod topics;
