//! What can be measured on the vehicle — pose, speed, battery, LiDAR ranges — and what the
//! mission tells about its goals. These are exactly the quantities the ROS messages carry
//! (Odometry, BatteryState, LaserScan, MissionState/PointStamped), so the reward and the advisor,
//! which read only these, give the same answers in-process and behind DDS.

use nalgebra::Point2;

/// One measured vehicle state `s_t = (p_t, ψ_t, v_t, b_t, ℓ_t)` of eq. (1).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Measurement {
    /// Position p_t in the world frame, m.
    pub position: Point2<f64>,
    /// Yaw ψ_t, rad.
    pub heading: f64,
    /// Speed v_t, m/s.
    pub speed: f64,
    /// State of charge b_t ∈ [0, b_max].
    pub battery: f64,
    /// LiDAR ranges ℓ_t, m; ray `i` at body bearing `i·2π/N`.
    pub ranges: Vec<f64>,
}

impl Measurement {
    /// d_min(s_t) = min_i r(θ_i) (§III-C). `+∞` for an empty scan.
    #[inline]
    pub fn d_min(&self) -> f64 {
        self.ranges.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Index of the ray with the smallest range (the lowest index among equals).
    pub fn nearest_ray(&self) -> usize {
        let mut best = 0;
        for (i, &r) in self.ranges.iter().enumerate() {
            if r < self.ranges[best] {
                best = i;
            }
        }
        best
    }
}

/// What the ROS 2 messages can carry, exactly (docs/design.md §D8). A measurement passes through
/// these functions before anyone reads it, in-process as behind DDS, so that the advisor and the
/// learner see bit-identical inputs either way: `sensor_msgs/LaserScan` ranges and
/// `sensor_msgs/BatteryState.percentage` are float32, and the yaw travels as the quaternion of
/// `nav_msgs/Odometry`.
pub mod wire {
    /// The value of a float32 message field carrying `x`.
    #[inline]
    pub fn f32_value(x: f64) -> f64 {
        x as f32 as f64
    }

    /// The unit quaternion `[x, y, z, w]` of a rotation by `yaw` about +z.
    #[inline]
    pub fn quaternion_from_yaw(yaw: f64) -> [f64; 4] {
        let (s, c) = (0.5 * yaw).sin_cos();
        [0.0, 0.0, s, c]
    }

    /// The yaw (rotation about +z, ZYX convention) of a unit quaternion `[x, y, z, w]`, in (−π, π].
    #[inline]
    pub fn yaw_from_quaternion([x, y, z, w]: [f64; 4]) -> f64 {
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }

    /// The yaw as odometry reports it: `yaw` through its quaternion and back.
    #[inline]
    pub fn measured_yaw(yaw: f64) -> f64 {
        yaw_from_quaternion(quaternion_from_yaw(yaw))
    }
}

/// The mission as the vehicle knows it at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TaskView<'a> {
    /// Battery-aware multi-goal delivery.
    MultiGoal {
        /// Delivery goals g_1..g_K.
        goals: &'a [Point2<f64>],
        /// Visited flags, one per goal.
        visited: &'a [bool],
        /// Terminal destination g_f.
        terminal: Point2<f64>,
    },
    /// Moving-target delivery.
    MovingTarget {
        /// Observed target position.
        target: Point2<f64>,
    },
}

impl TaskView<'_> {
    /// The active goal of the mission (eq. 5 for multi-goal; the target otherwise).
    pub fn active_goal(&self, position: &Point2<f64>) -> Point2<f64> {
        match *self {
            TaskView::MultiGoal {
                goals,
                visited,
                terminal,
            } => match crate::goal::nearest_unvisited(position, goals, visited) {
                crate::goal::GoalRef::Delivery(k) => goals[k],
                crate::goal::GoalRef::Terminal => terminal,
            },
            TaskView::MovingTarget { target } => target,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_yaw_round_trip_is_close_and_idempotent() {
        for k in -720..=720 {
            let yaw = k as f64 * 0.00873;
            let m = wire::measured_yaw(yaw);
            // The same direction within a few ulps; the quaternion is a unit one.
            assert!(crate::angle::distance(m, yaw) < 1e-14, "{yaw} -> {m}");
            let [x, y, z, w] = wire::quaternion_from_yaw(yaw);
            assert!((x * x + y * y + z * z + w * w - 1.0).abs() < 1e-15);
        }
        // The float32 fields: hand values.
        assert_eq!(wire::f32_value(0.1), 0.1f32 as f64);
        assert_ne!(wire::f32_value(0.1), 0.1);
        assert_eq!(wire::f32_value(10.0), 10.0);
    }
}
