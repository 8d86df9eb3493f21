//! The graph's frame names and its stamps: what every message's header carries, in one small
//! module the translations (`convert`), the transforms (`tf`), the step keys (`sync`) and the
//! markers share.

use sarcoach_msgs as msg;

/// `map` frame.
pub const MAP_FRAME: &str = "map";
/// `odom` frame.
pub const ODOM_FRAME: &str = "odom";
/// `base_link` frame.
pub const BASE_FRAME: &str = "base_link";
/// The frame of a laser turned on the body (a simulator with `graph.laser_yaw_deg`).
pub const LASER_FRAME: &str = "laser";

/// The wall clock now, as a stamp (a vehicle's drivers stamp their messages so).
pub fn wall_stamp() -> msg::Time {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    msg::Time {
        sec: i32::try_from(d.as_secs()).unwrap_or(i32::MAX),
        nanosec: d.subsec_nanos(),
    }
}

/// The stamp of run step `k` (simulation time `k·Δt`, in whole nanoseconds).
pub fn stamp(k: u64, dt: f64) -> msg::Time {
    let dt_ns = (dt * 1e9).round() as u64;
    let ns = k.saturating_mul(dt_ns);
    msg::Time {
        sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
        nanosec: (ns % 1_000_000_000) as u32,
    }
}
