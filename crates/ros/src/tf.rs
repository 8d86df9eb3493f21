//! The planar transforms a node reads from `tf` and `tf_static` (docs/design.md
//! §G18): a tree of frames, each with one parent, and the pose of any frame in any other.
//!
//! A vehicle's pose in the map is `map → odom` (a localization node's, or our simulator's
//! identity) composed with the odometry pose in `odom`; a scan in a `laser` frame is placed on
//! the body by `base_link → laser`. Only the planar part of a transform is used (x, y and the yaw
//! of its rotation): the missions are flown at one altitude.
//!
//! Which transform of a dynamic edge applies to a step stamped `t`:
//! - lockstep: the newest one stamped at or before `t`, and only once the edge has a transform
//!   stamped `t` or later — tf2's rule against extrapolation, without interpolation. A step whose
//!   transforms have not all come yet waits for them, so every node places a step the same way
//!   whatever order the topics arrive in.
//! - realtime: the newest one (a localization correction at a few Hz is applied as it comes).
//!
//! A static edge (`tf_static`) applies at every stamp. A frame equal to the one asked for is the
//! identity. Composition with an identity transform is exact, so a graph whose transforms are
//! identities (our simulator's) places everything bit for bit as without tf.

use crate::frames::{BASE_FRAME, MAP_FRAME};
use crate::sync::{Key, key};
use sarcoach_msgs as msg;
use std::collections::{BTreeMap, HashMap};

/// Most transforms kept per dynamic edge: at 20 Hz, 6 s of a localization's corrections.
const HISTORY: usize = 128;
/// Longest chain of frames followed up to a root (a tf tree is shallow; a longer one is a cycle).
const MAX_DEPTH: usize = 32;

pub use sarcoach_core::pose::Pose2;

/// The planar part of a ROS transform.
pub fn pose_of(t: &msg::Transform) -> Pose2 {
    Pose2 {
        x: t.translation.x,
        y: t.translation.y,
        yaw: t.rotation.unit_yaw().unwrap_or_else(|| t.rotation.yaw()),
    }
}

/// A transform that cannot be found (yet).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TfError {
    /// The two frames are not connected by the transforms received so far.
    #[error("no transform from `{frame}` to `{in_frame}` on tf/tf_static (frames known: {known})")]
    Unconnected {
        /// The frame whose pose is asked for.
        frame: String,
        /// The frame it is asked in.
        in_frame: String,
        /// The frames received so far.
        known: String,
    },
    /// An edge on the way has no transform for the stamp yet (lockstep).
    #[error("the transform `{parent}` → `{child}` has not reached stamp {sec}.{nanosec:09} yet")]
    NotYet {
        /// The edge's parent frame.
        parent: String,
        /// The edge's child frame.
        child: String,
        /// The stamp's seconds.
        sec: i32,
        /// The stamp's nanoseconds.
        nanosec: u32,
    },
    /// Following parents did not end: the tree has a cycle.
    #[error("the frames above `{0}` form a cycle")]
    Cycle(String),
}

/// A transform that was refused when received.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TfRejected {
    /// A field that is not finite, or a rotation that is not a unit quaternion.
    #[error("tf `{parent}` → `{child}`: {why}")]
    Invalid {
        /// The parent frame.
        parent: String,
        /// The child frame.
        child: String,
        /// What is wrong.
        why: &'static str,
    },
}

#[derive(Debug, Default)]
struct Edge {
    parent: String,
    fixed: Option<Pose2>,
    by_stamp: BTreeMap<Key, Pose2>,
}

/// The frames received on `tf` and `tf_static`.
#[derive(Debug)]
pub struct Frames {
    edges: HashMap<String, Edge>,
    newest: bool,
}

/// How the transform of a dynamic edge is chosen for a stamp (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pick {
    /// The newest at or before the stamp, once the edge has reached it (lockstep).
    AtStamp,
    /// The newest (realtime).
    Newest,
}

fn strip(frame: &str) -> &str {
    frame.strip_prefix('/').unwrap_or(frame)
}

impl Frames {
    /// An empty tree; dynamic edges answer as `pick` says.
    pub fn new(pick: Pick) -> Self {
        Self {
            edges: HashMap::new(),
            newest: pick == Pick::Newest,
        }
    }

    /// Takes the transforms of one TFMessage (`fixed`: from `tf_static`). A transform whose child
    /// frame already has another parent re-parents it (tf's last-writer rule). Returns the
    /// transforms refused, with why; the others are taken.
    pub fn insert(&mut self, m: &msg::TFMessage, fixed: bool) -> Vec<TfRejected> {
        let mut refused = Vec::new();
        for t in &m.transforms {
            let (parent, child) = (
                strip(&t.header.frame_id).to_string(),
                strip(&t.child_frame_id).to_string(),
            );
            let (tr, q) = (&t.transform.translation, &t.transform.rotation);
            let why = if ![tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w]
                .iter()
                .all(|v| v.is_finite())
            {
                Some("a field is not finite")
            } else if q.unit_yaw().is_none() {
                Some("the rotation is not a unit quaternion")
            } else if parent.is_empty() || child.is_empty() || parent == child {
                Some("the parent and child frames must be named and differ")
            } else {
                None
            };
            if let Some(why) = why {
                refused.push(TfRejected::Invalid { parent, child, why });
                continue;
            }
            let pose = pose_of(&t.transform);
            let e = self.edges.entry(child).or_default();
            if e.parent != parent {
                *e = Edge {
                    parent,
                    ..Edge::default()
                };
            }
            if fixed {
                e.fixed = Some(pose);
                e.by_stamp.clear();
            } else {
                e.fixed = None;
                e.by_stamp.insert(key(&t.header.stamp), pose);
                while e.by_stamp.len() > HISTORY {
                    e.by_stamp.pop_first();
                }
            }
        }
        refused
    }

    fn edge_at(&self, child: &str, e: &Edge, at: Key) -> Result<Pose2, TfError> {
        if let Some(p) = e.fixed {
            return Ok(p);
        }
        let not_yet = || TfError::NotYet {
            parent: e.parent.clone(),
            child: child.to_string(),
            sec: at.0,
            nanosec: at.1,
        };
        if self.newest {
            return e.by_stamp.values().next_back().copied().ok_or_else(not_yet);
        }
        match e.by_stamp.keys().next_back() {
            Some(&last) if last >= at => e
                .by_stamp
                .range(..=at)
                .next_back()
                .map(|(_, p)| *p)
                .ok_or_else(not_yet),
            _ => Err(not_yet()),
        }
    }

    /// The frames from `frame` up to its root, each with the pose of `frame` in it at `at`.
    fn to_root(&self, frame: &str, at: Key) -> Result<Vec<(String, Pose2)>, TfError> {
        let mut chain = vec![(frame.to_string(), Pose2::IDENTITY)];
        let (mut cur, mut acc) = (frame.to_string(), Pose2::IDENTITY);
        while let Some(e) = self.edges.get(&cur) {
            if chain.len() > MAX_DEPTH {
                return Err(TfError::Cycle(frame.to_string()));
            }
            acc = self.edge_at(&cur, e, at)?.then(&acc);
            cur = e.parent.clone();
            chain.push((cur.clone(), acc));
        }
        Ok(chain)
    }

    /// The pose of frame `source` in frame `target` for a step stamped `at` (module docs).
    pub fn lookup(&self, target: &str, source: &str, at: &msg::Time) -> Result<Pose2, TfError> {
        let (target, source) = (strip(target), strip(source));
        if target == source {
            return Ok(Pose2::IDENTITY);
        }
        let at = key(at);
        let up_s = self.to_root(source, at)?;
        let up_t = self.to_root(target, at)?;
        for (f, s_in_anc) in &up_s {
            if let Some((_, t_in_anc)) = up_t.iter().find(|(g, _)| g == f) {
                // Through the lowest common ancestor: exact when `target` is that ancestor.
                return Ok(if *t_in_anc == Pose2::IDENTITY {
                    *s_in_anc
                } else {
                    t_in_anc.inverse().then(s_in_anc)
                });
            }
        }
        let mut known: Vec<&str> = self
            .edges
            .iter()
            .flat_map(|(c, e)| [c.as_str(), e.parent.as_str()])
            .collect();
        known.sort_unstable();
        known.dedup();
        Err(TfError::Unconnected {
            frame: source.to_string(),
            in_frame: target.to_string(),
            known: if known.is_empty() {
                "none".into()
            } else {
                known.join(", ")
            },
        })
    }
}

/// Where one step's messages are (from [`Frames`] at the step's stamp).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Placement {
    /// The odometry's frame in the map (`map → odom`).
    pub map_odom: Pose2,
    /// The scan's frame on the body (`base_link → laser`).
    pub base_laser: Pose2,
    /// The target's frame in the map.
    pub map_target: Pose2,
}

impl Placement {
    /// The transforms that place `scan`, `odom` and `target` (those given): the odometry frame
    /// and the target's frame in [`MAP_FRAME`], the scan's frame on the odometry's child frame
    /// (`base_link` without odometry). An empty `frame_id` is the frame asked in (no transform).
    pub fn of(
        frames: &Frames,
        scan: Option<&msg::LaserScan>,
        odom: Option<&msg::Odometry>,
        target: Option<&msg::PointStamped>,
    ) -> Result<Placement, TfError> {
        let mut p = Placement::default();
        let in_frame = |target: &str, h: &msg::Header| {
            if h.frame_id.is_empty() {
                Ok(Pose2::IDENTITY)
            } else {
                frames.lookup(target, &h.frame_id, &h.stamp)
            }
        };
        let mut base = BASE_FRAME;
        if let Some(o) = odom {
            p.map_odom = in_frame(MAP_FRAME, &o.header)?;
            if !o.child_frame_id.is_empty() {
                base = &o.child_frame_id;
            }
        }
        if let Some(s) = scan {
            p.base_laser = in_frame(base, &s.header)?;
        }
        if let Some(t) = target {
            p.map_target = in_frame(MAP_FRAME, &t.header)?;
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::stamp;
    use std::f64::consts::FRAC_PI_2;

    fn tf(parent: &str, child: &str, t: msg::Time, p: Pose2) -> msg::TFMessage {
        msg::TFMessage {
            transforms: vec![msg::TransformStamped {
                header: msg::Header {
                    stamp: t,
                    frame_id: parent.into(),
                },
                child_frame_id: child.into(),
                transform: msg::Transform {
                    translation: msg::Vector3 {
                        x: p.x,
                        y: p.y,
                        z: 0.0,
                    },
                    rotation: msg::Quaternion::from_yaw(p.yaw),
                },
            }],
        }
    }

    fn close(a: Pose2, b: Pose2) -> bool {
        (a.x - b.x).abs() < 1e-12
            && (a.y - b.y).abs() < 1e-12
            && sarcoach_core::angle::distance(a.yaw, b.yaw) < 1e-12
    }

    /// Hand calculation: a frame 90° to the left and 2 m ahead of its parent; a point 1 m ahead of
    /// the child is at (2, 1) in the parent, and the parent's origin is at (0, 2) in the child.
    #[test]
    fn compose_apply_and_invert_as_by_hand() {
        let p = Pose2 {
            x: 2.0,
            y: 0.0,
            yaw: FRAC_PI_2,
        };
        let (x, y) = p.apply(1.0, 0.0);
        assert!(
            (x - 2.0).abs() < 1e-15 && (y - 1.0).abs() < 1e-15,
            "{x} {y}"
        );
        let inv = p.inverse();
        assert!(
            close(
                inv,
                Pose2 {
                    x: 0.0,
                    y: 2.0,
                    yaw: -FRAC_PI_2
                }
            ),
            "{inv:?}"
        );
        assert!(close(p.then(&inv), Pose2::IDENTITY));
    }

    #[test]
    fn composing_with_the_identity_is_exact() {
        let b = Pose2 {
            x: 0.1 + 0.2,
            y: -7.3e-9,
            yaw: 2.9,
        };
        assert_eq!(Pose2::IDENTITY.then(&b), b);
        assert_eq!(Pose2::IDENTITY.inverse().then(&b), b);
        let mut f = Frames::new(Pick::AtStamp);
        f.insert(&tf("map", "odom", stamp(0, 0.1), Pose2::IDENTITY), true);
        f.insert(
            &tf("base_link", "laser", stamp(0, 0.1), Pose2::IDENTITY),
            true,
        );
        assert_eq!(f.lookup("map", "odom", &stamp(5, 0.1)).unwrap().then(&b), b);
        assert_eq!(
            f.lookup("base_link", "laser", &stamp(5, 0.1)).unwrap(),
            Pose2::IDENTITY
        );
    }

    /// map → odom → base_link → laser, asked across the tree both ways.
    #[test]
    fn chains_and_inverse_lookups_agree_with_composition() {
        let t = stamp(3, 0.1);
        let (mo, ob, bl) = (
            Pose2 {
                x: 5.0,
                y: -1.0,
                yaw: 0.3,
            },
            Pose2 {
                x: 2.0,
                y: 4.0,
                yaw: -1.1,
            },
            Pose2 {
                x: 0.1,
                y: 0.0,
                yaw: FRAC_PI_2,
            },
        );
        let mut f = Frames::new(Pick::AtStamp);
        f.insert(&tf("/map", "odom", t, mo), true);
        f.insert(&tf("odom", "base_link", t, ob), false);
        f.insert(&tf("base_link", "laser", t, bl), true);
        let map_laser = mo.then(&ob).then(&bl);
        assert!(close(f.lookup("map", "laser", &t).unwrap(), map_laser));
        assert!(close(
            f.lookup("laser", "map", &t).unwrap(),
            map_laser.inverse()
        ));
        assert!(close(f.lookup("odom", "laser", &t).unwrap(), ob.then(&bl)));
        assert!(close(
            f.lookup("laser", "odom", &t).unwrap().then(&ob.then(&bl)),
            Pose2::IDENTITY
        ));
        assert_eq!(f.lookup("map", "map", &t).unwrap(), Pose2::IDENTITY);
        let e = f.lookup("map", "gps", &t).unwrap_err().to_string();
        assert!(
            e.contains("`gps` to `map`") && e.contains("base_link, laser, map, odom"),
            "{e}"
        );
    }

    /// Lockstep: a moving edge answers for a stamp with its transform of that stamp (or the newest
    /// before it), and not before one of that stamp or later has come; realtime takes the newest.
    #[test]
    fn a_moving_edge_is_read_at_the_step_stamp_in_lockstep_and_newest_in_realtime() {
        let dt = 0.1;
        let mut lock = Frames::new(Pick::AtStamp);
        let mut rt = Frames::new(Pick::Newest);
        for k in [2u64, 4, 6] {
            let m = tf(
                "map",
                "odom",
                stamp(k, dt),
                Pose2 {
                    x: k as f64,
                    y: 0.0,
                    yaw: 0.0,
                },
            );
            lock.insert(&m, false);
            rt.insert(&m, false);
        }
        assert_eq!(lock.lookup("map", "odom", &stamp(4, dt)).unwrap().x, 4.0);
        assert_eq!(lock.lookup("map", "odom", &stamp(5, dt)).unwrap().x, 4.0);
        assert!(matches!(
            lock.lookup("map", "odom", &stamp(7, dt)),
            Err(TfError::NotYet { .. })
        ));
        assert!(matches!(
            lock.lookup("map", "odom", &stamp(1, dt)),
            Err(TfError::NotYet { .. })
        ));
        assert_eq!(rt.lookup("map", "odom", &stamp(3, dt)).unwrap().x, 6.0);
        assert_eq!(rt.lookup("map", "odom", &stamp(99, dt)).unwrap().x, 6.0);
        // A static transform replaces the moving one and holds at every stamp.
        lock.insert(
            &tf(
                "map",
                "odom",
                stamp(0, dt),
                Pose2 {
                    x: -1.0,
                    y: 0.0,
                    yaw: 0.0,
                },
            ),
            true,
        );
        assert_eq!(lock.lookup("map", "odom", &stamp(99, dt)).unwrap().x, -1.0);
    }

    #[test]
    fn bad_transforms_are_refused_and_reparenting_follows_the_last_writer() {
        let t = stamp(0, 0.1);
        let mut f = Frames::new(Pick::Newest);
        let mut bad = tf("map", "odom", t, Pose2::IDENTITY);
        bad.transforms[0].transform.rotation.w = 2.0;
        let r = f.insert(&bad, true);
        assert_eq!(r.len(), 1);
        assert!(r[0].to_string().contains("unit quaternion"), "{}", r[0]);
        bad.transforms[0].transform.rotation = msg::Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        assert!(
            f.insert(&bad, true)[0]
                .to_string()
                .contains("unit quaternion"),
            "a zero quaternion is no rotation"
        );
        // Scaled by 1.003 (‖q‖² ≈ 1.006, within tf2's tolerance): taken, normalised, the yaw kept.
        let mut scaled = tf(
            "map",
            "base_link",
            t,
            Pose2 {
                x: 0.0,
                y: 0.0,
                yaw: 1.0,
            },
        );
        let q = &mut scaled.transforms[0].transform.rotation;
        (q.z, q.w) = (q.z * 1.003, q.w * 1.003);
        assert!(f.insert(&scaled, true).is_empty());
        let yaw = f.lookup("map", "base_link", &t).unwrap().yaw;
        assert!((yaw - 1.0).abs() < 1e-12, "{yaw}");
        bad.transforms[0].transform.rotation.w = 1.0;
        bad.transforms[0].transform.translation.x = f64::NAN;
        assert!(f.insert(&bad, true)[0].to_string().contains("not finite"));
        assert!(
            f.insert(&tf("odom", "odom", t, Pose2::IDENTITY), true)[0]
                .to_string()
                .contains("differ")
        );
        assert!(
            f.lookup("map", "odom", &t).is_err(),
            "nothing refused was taken"
        );
        f.insert(
            &tf(
                "map",
                "odom",
                t,
                Pose2 {
                    x: 1.0,
                    ..Pose2::IDENTITY
                },
            ),
            true,
        );
        f.insert(
            &tf(
                "world",
                "odom",
                t,
                Pose2 {
                    x: 2.0,
                    ..Pose2::IDENTITY
                },
            ),
            true,
        );
        assert!(f.lookup("map", "odom", &t).is_err());
        assert_eq!(f.lookup("world", "odom", &t).unwrap().x, 2.0);
    }

    #[test]
    fn a_cycle_is_an_error_not_a_hang() {
        let t = stamp(0, 0.1);
        let mut f = Frames::new(Pick::Newest);
        f.insert(&tf("a", "b", t, Pose2::IDENTITY), true);
        f.insert(&tf("b", "a", t, Pose2::IDENTITY), true);
        assert!(matches!(f.lookup("c", "a", &t), Err(TfError::Cycle(_))));
    }
}
