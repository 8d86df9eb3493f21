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
            TaskView::MultiGoal { goals, visited, terminal } => {
                match crate::goal::nearest_unvisited(position, goals, visited) {
                    crate::goal::GoalRef::Delivery(k) => goals[k],
                    crate::goal::GoalRef::Terminal => terminal,
                }
            }
            TaskView::MovingTarget { target } => target,
        }
    }
}
