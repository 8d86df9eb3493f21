//! Gathering one step's messages from several topics. Every message of step `k` carries the same
//! header stamp (`convert::stamp(k, Δt)`), which is the key; a node acts once per key, in stamp
//! order, when every topic it needs has delivered that key.

use sarcoach_msgs as msg;
use std::collections::BTreeMap;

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

    /// Drops everything at or before `k`.
    pub fn drop_through(&mut self, k: &Key) {
        self.by_key = self.by_key.split_off(&(k.0, k.1.saturating_add(1)));
        if k.1 == u32::MAX {
            self.by_key.retain(|kk, _| kk > k);
        }
    }

    /// Waiting messages.
    pub fn len(&self) -> usize {
        self.by_key.len()
    }

    /// Nothing waiting.
    pub fn is_empty(&self) -> bool {
        self.by_key.is_empty()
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
        p.drop_through(&(0, 3));
        assert_eq!(p.len(), 1);
        assert_eq!(p.take(&(0, 9)), None);
        assert!(p.has(&(1, 0)));
    }
}
