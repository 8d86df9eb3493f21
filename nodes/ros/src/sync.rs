//! Gathering one step's messages from several topics. Every message of step `k` carries the same
//! header stamp (`convert::stamp(k, Δt)`), which is the key; a node acts once per key, in stamp
//! order, when every topic it needs has delivered that key.

use crate::dds::{reliable_qos, sensor_qos, RosNode};
use ros2_client::Subscription;
use sarcoach_msgs as msg;
use std::collections::BTreeMap;

/// The subscriptions to one step's measurements and mission state, which the advisor and the
/// learner both need.
pub struct StepSubs {
    /// `scan`.
    pub scan: Subscription<msg::LaserScan>,
    /// `odom`.
    pub odom: Subscription<msg::Odometry>,
    /// `battery`.
    pub battery: Subscription<msg::BatteryState>,
    /// `mission`.
    pub mission: Subscription<msg::MissionState>,
}

impl StepSubs {
    /// Subscribes with the graph's QoS (sensors best effort, mission reliable), KeepLast `depth`.
    pub fn new(node: &mut RosNode, depth: usize) -> anyhow::Result<Self> {
        Ok(Self {
            scan: node.subscription("scan", sensor_qos(depth))?,
            odom: node.subscription("odom", sensor_qos(depth))?,
            battery: node.subscription("battery", sensor_qos(depth))?,
            mission: node.subscription("mission", reliable_qos(depth))?,
        })
    }
}

/// Ordering key of a stamp.
pub type Key = (i32, u32);

/// The key of a stamp.
pub fn key(t: &msg::Time) -> Key {
    (t.sec, t.nanosec)
}

/// Messages of one topic by stamp, waiting for the other topics of their step.
#[derive(Debug)]
pub struct Pending<M> {
    by_key: BTreeMap<Key, M>,
}

impl<M> Default for Pending<M> {
    fn default() -> Self {
        Self { by_key: BTreeMap::new() }
    }
}

impl<M> Pending<M> {
    /// Keeps `m` under `k` (a repeat replaces the earlier one).
    pub fn insert(&mut self, k: Key, m: M) {
        self.by_key.insert(k, m);
    }

    /// Whether a message for `k` is waiting.
    pub fn has(&self, k: &Key) -> bool {
        self.by_key.contains_key(k)
    }

    /// Removes and returns the message of `k`, dropping every older one.
    pub fn take(&mut self, k: &Key) -> Option<M> {
        let m = self.by_key.remove(k);
        self.by_key = self.by_key.split_off(k);
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn take_drops_older_and_keeps_newer() {
        let mut p = Pending::default();
        for k in [(0, 1), (0, 2), (0, 3), (1, 0)] {
            p.insert(k, k.1);
        }
        assert_eq!(p.take(&(0, 2)), Some(2));
        assert!(!p.has(&(0, 1)) && p.has(&(0, 3)) && p.has(&(1, 0)));
        assert_eq!(p.take(&(0, 9)), None);
        assert!(!p.has(&(0, 3)) && p.has(&(1, 0)));
    }
}
