//! `sarcoach-ros`: the ROS 2 edge the nodes stand on (ros2-client + rustdds, no ROS installation):
//! the participant and its topics ([`dds`], [`topics`]), the ingress filter and DDS Security,
//! `--ros-args` and the parameter files ([`rosargs`], [`settings`]), the conversions between wire
//! and core types ([`convert`]), frames and transforms, the assembly of one step's messages, the
//! bag writer, and what every node binary does first and last ([`app`]). The nodes themselves —
//! simulator, advisor, learner-controller, mission, recorder — are the packages under `nodes/`,
//! each its binary and its loop; the world, the advisor's rules and the learning are the same
//! library calls the in-process harness makes.

pub mod app;
pub mod assemble;
pub mod bag;
pub mod convert;
pub mod dds;
pub mod frames;
pub mod guard;
pub mod ingress;
pub mod logline;
pub mod markers;
pub mod rosargs;
pub mod security;
pub mod settings;
pub mod steps;
pub mod sync;
pub mod tf;
pub mod topics;
