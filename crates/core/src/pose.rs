//! Planar rigid transforms (the planar part of a tf transform, docs/design.md §G18): one type
//! for the nodes' tf tree and for placing a bag's odometry in the map.

/// A planar rigid transform: the pose of a child frame in its parent (x, y in m, yaw in rad).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    /// x of the child's origin in the parent, m.
    pub x: f64,
    /// y of the child's origin in the parent, m.
    pub y: f64,
    /// Yaw of the child's axes in the parent, rad.
    pub yaw: f64,
}

impl Pose2 {
    /// The identity.
    pub const IDENTITY: Pose2 = Pose2 {
        x: 0.0,
        y: 0.0,
        yaw: 0.0,
    };

    /// `self ∘ b`: the pose in `self`'s parent of a frame whose pose in `self`'s child is `b`.
    pub fn then(&self, b: &Pose2) -> Pose2 {
        let (s, c) = self.yaw.sin_cos();
        Pose2 {
            x: self.x + (c * b.x - s * b.y),
            y: self.y + (s * b.x + c * b.y),
            yaw: self.yaw + b.yaw,
        }
    }

    /// The parent's pose in the child.
    pub fn inverse(&self) -> Pose2 {
        let (s, c) = self.yaw.sin_cos();
        Pose2 {
            x: -(c * self.x + s * self.y),
            y: -(c * self.y - s * self.x),
            yaw: -self.yaw,
        }
    }

    /// A point given in the child frame, in the parent frame.
    pub fn apply(&self, x: f64, y: f64) -> (f64, f64) {
        let p = self.then(&Pose2 { x, y, yaw: 0.0 });
        (p.x, p.y)
    }
}
