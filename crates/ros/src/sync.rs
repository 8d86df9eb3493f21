//! Step keys and the stamp gate. Every message of step `k` carries the same header stamp
//! (`frames::stamp(k, Δt)`), which is the key; a node acts once per key, in stamp order, when
//! every topic it needs has delivered that key (`crate::assemble`).

use crate::frames::stamp;
use crate::logline::Throttle;
use crate::settings::Mode;
use ros2_client::Subscription;
use ros2_client::dds::Node;
use sarcoach_msgs as msg;
use std::time::{Duration, Instant};

/// A subscription whose matched publishers can be counted.
pub trait Counted {
    /// Matched writers of this subscription of `node`.
    fn publishers(&self, node: &Node) -> usize;
}

impl<M: 'static> Counted for Subscription<M> {
    fn publishers(&self, node: &Node) -> usize {
        self.get_publisher_count(node)
    }
}

/// Ordering key of a stamp.
pub type Key = (i32, u32);

/// The key of a stamp.
pub fn key(t: &msg::Time) -> Key {
    (t.sec, t.nanosec)
}

/// Nanoseconds of a stamp.
fn ns(k: &Key) -> i128 {
    i128::from(k.0) * 1_000_000_000 + i128::from(k.1)
}

/// Which stamps a node lets into its pending steps (docs/design.md §G11).
///
/// In lockstep the simulator publishes step `k + 1` only once the command of step `k` has come,
/// and its stamps advance by exactly one Δt from step to step, across episodes too. So after a
/// node has completed step `k`, only `k` (a republished step) and `k + 1` are real; any other
/// stamp is a foreign publisher's and is dropped (rate-limited log line), so that one forged
/// message stamped far ahead can no longer freeze the graph. The first complete step anchors the
/// sequence (a node may join a running graph), and so does the first complete step after none has
/// completed for `graph.resync_after_s`: a node that went out of step (a forged step taken for
/// the newest, an intruder driving the simulator faster than the graph) is back in step within
/// that time once the simulator republishes its current step. In realtime, where steps may be
/// skipped, a stamp must not be older than the last completed step nor further ahead of it than
/// the stamps can have advanced: twice the stamp rate seen since the anchor (stamp seconds per
/// wall second, at least 1) times the wall time since the last step plus `graph.resync_after_s`
/// (admitted by order alone until the anchor is `resync_after_s` old). Realtime resynchronises
/// too: after `resync_after_s` without a complete step, the next one anchors again (a forged
/// step far ahead, a vehicle clock that jumped) (with `graph.stale_after_ms` for inputs, §G20).
#[derive(Debug)]
pub struct StampGate {
    step_ns: i128,
    lockstep: bool,
    last: Option<Key>,
    done_at: Option<Instant>,
    /// Wall time and stamp of the step that anchored the sequence (realtime's stamp rate).
    anchor: Option<(Instant, i128)>,
    resync_after: Duration,
    dropped: Throttle,
}

/// Whether [`StampGate::admit`] let a stamp in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admit {
    /// The step just completed again, or the next one (lockstep); not older (realtime).
    Yes,
    /// Not a step of this graph: drop the message.
    No,
}

impl StampGate {
    /// A gate for steps of `dt_s` seconds in `mode` that resynchronises after `resync_after`
    /// without a complete step, logging dropped stamps once per `every`.
    pub fn new(dt_s: f64, mode: Mode, resync_after: Duration, every: Duration) -> Self {
        Self {
            step_ns: ns(&key(&stamp(1, dt_s))),
            lockstep: mode == Mode::Lockstep,
            last: None,
            done_at: None,
            anchor: None,
            resync_after,
            dropped: Throttle::new(every),
        }
    }

    /// Whether the graph runs in lockstep.
    pub fn lockstep(&self) -> bool {
        self.lockstep
    }

    /// A throttle like the gate's own for other log lines of the same node.
    pub fn throttle(&self) -> Throttle {
        Throttle::new(self.dropped.period())
    }

    /// No step completed for `resync_after`: the next complete step, whatever its stamp, is
    /// taken (and a node must take it even if it is older than its last one).
    pub fn stalled(&self) -> bool {
        self.done_at
            .is_some_and(|t| t.elapsed() >= self.resync_after)
    }

    /// Realtime: how far ahead of the last step, ns, a stamp may be (`None`: not known yet).
    fn realtime_reach(&self) -> Option<i128> {
        let ((t0, s0), t1, last) = (self.anchor?, self.done_at?, self.last?);
        let wall = t1.duration_since(t0).as_secs_f64();
        if wall < self.resync_after.as_secs_f64() {
            return None;
        }
        let rate = ((ns(&last) - s0) as f64 / 1e9 / wall).max(1.0);
        let since = t1.elapsed().as_secs_f64() + self.resync_after.as_secs_f64();
        Some((2.0 * rate * since * 1e9) as i128 + self.step_ns)
    }

    /// Whether a message on `topic` stamped `k` may wait for its step; a line in the log (rate
    /// limited) when not.
    pub fn admit(&mut self, k: Key, topic: &str) -> Admit {
        let Some(last) = self.last else {
            return Admit::Yes;
        };
        if self.stalled() {
            return Admit::Yes;
        }
        let d = ns(&k) - ns(&last);
        let ok = if self.lockstep {
            d == 0 || d == self.step_ns
        } else {
            d >= 0 && self.realtime_reach().is_none_or(|reach| d <= reach)
        };
        if ok {
            return Admit::Yes;
        }
        if let Some(more) = self.dropped.line() {
            let want = if self.lockstep {
                "this step or the next"
            } else {
                "not older than the last step, nor further ahead than the stamps can have gone"
            };
            tracing::warn!(
                "{topic}: dropped a message stamped {}.{:09} s, the graph is at {}.{:09} s ({want}): a foreign publisher?{more}",
                k.0,
                k.1,
                last.0,
                last.1
            );
        }
        Admit::No
    }

    /// When the last step completed.
    pub fn done_at(&self) -> Option<Instant> {
        self.done_at
    }

    /// Step `k` is complete.
    pub fn done(&mut self, k: Key) {
        let now = Instant::now();
        if self.last.is_none() || self.stalled() {
            if self.last.is_some() {
                tracing::info!(
                    "back in step at {}.{:09} s after {:.1} s without a complete step",
                    k.0,
                    k.1,
                    self.done_at.map_or(0.0, |t| t.elapsed().as_secs_f64())
                );
            }
            self.anchor = Some((now, ns(&k)));
        }
        self.last = Some(k);
        self.done_at = Some(now);
    }

    /// The latest stamp that can still be admitted (lockstep: the next step's), for
    /// [`Pending::drop_after`]; `None` before the first step or in realtime.
    pub fn horizon(&self) -> Option<Key> {
        let last = self.last.filter(|_| self.lockstep && !self.stalled())?;
        let next = ns(&last) + self.step_ns;
        Some((
            i32::try_from(next / 1_000_000_000).ok()?,
            u32::try_from(next % 1_000_000_000).ok()?,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lockstep_admits_the_step_and_the_next_only() {
        // Δt = 0.1 s: step 41 is 4.1 s, step 42 is 4.2 s (hand-computed, not via `stamp`).
        let mut g = StampGate::new(
            0.1,
            Mode::Lockstep,
            Duration::from_secs(3600),
            Duration::from_secs(1),
        );
        assert_eq!(
            g.admit((1_000_000, 0), "scan"),
            Admit::Yes,
            "before the first step anything anchors"
        );
        g.done((4, 100_000_000));
        assert_eq!(g.admit((4, 100_000_000), "scan"), Admit::Yes);
        assert_eq!(g.admit((4, 200_000_000), "scan"), Admit::Yes);
        for bad in [
            (1_000_000, 0),
            (4, 300_000_000),
            (4, 0),
            (4, 200_000_001),
            (-5, 0),
        ] {
            assert_eq!(g.admit(bad, "scan"), Admit::No, "{bad:?}");
        }
        assert_eq!(g.horizon(), Some((4, 200_000_000)));
        // Across a second boundary.
        g.done((4, 900_000_000));
        assert_eq!(g.admit((5, 0), "odom"), Admit::Yes);
        assert_eq!(g.horizon(), Some((5, 0)));
    }

    #[test]
    fn lockstep_resynchronises_after_a_stall() {
        let mut g = StampGate::new(
            0.1,
            Mode::Lockstep,
            Duration::from_millis(30),
            Duration::from_secs(1),
        );
        g.done((1_000_000, 0)); // a forged step taken as the first
        assert_eq!(g.admit((4, 100_000_000), "scan"), Admit::No);
        assert!(!g.stalled());
        std::thread::sleep(Duration::from_millis(40));
        assert!(g.stalled());
        assert_eq!(
            g.admit((4, 100_000_000), "scan"),
            Admit::Yes,
            "after the stall any stamp is taken"
        );
        assert_eq!(
            g.horizon(),
            None,
            "nothing is trimmed while resynchronising"
        );
        g.done((4, 100_000_000));
        assert!(!g.stalled());
        assert_eq!(g.admit((1_000_001, 0), "scan"), Admit::No, "back in step");
    }

    #[test]
    fn realtime_admits_anything_not_older_at_first() {
        let mut g = StampGate::new(
            0.1,
            Mode::Realtime,
            Duration::from_secs(3600),
            Duration::from_secs(1),
        );
        g.done((2, 0));
        assert_eq!(g.admit((2, 0), "scan"), Admit::Yes);
        assert_eq!(g.admit((3, 500_000_000), "scan"), Admit::Yes);
        assert_eq!(g.admit((1, 900_000_000), "scan"), Admit::No);
        assert_eq!(g.horizon(), None);
    }

    /// Realtime: once the stamp rate is known, a stamp far ahead (three forged steps at 1e6 s
    /// used to stop every later real step) is dropped; a stamp the steps can have reached is
    /// not; after `resync_after` without a step the next one anchors again, whatever its stamp.
    #[test]
    fn realtime_drops_stamps_beyond_reach_and_resynchronises() {
        let mut g = StampGate::new(
            0.5,
            Mode::Realtime,
            Duration::from_millis(100),
            Duration::from_secs(1),
        );
        // Steps of 0.5 s of stamp every 20 ms of wall time (a stamp rate of ~25), for 120 ms.
        for t in 0..7i32 {
            g.done((t / 2, (t % 2) as u32 * 500_000_000));
            std::thread::sleep(Duration::from_millis(20));
        }
        let last = (3, 0);
        g.done(last);
        assert_eq!(
            g.admit((1_000_000, 0), "scan"),
            Admit::No,
            "a stamp 1e6 s ahead"
        );
        // Reach ≥ 2 × 25 × 0.1 s = 5 s of stamp: 2 s ahead is admitted, 1000 s is not.
        assert_eq!(g.admit((5, 0), "scan"), Admit::Yes);
        assert_eq!(g.admit((1003, 0), "scan"), Admit::No);
        std::thread::sleep(Duration::from_millis(110));
        assert!(g.stalled());
        // A vehicle whose clock jumped back (or forward): taken after the quiet period.
        assert_eq!(g.admit((2, 0), "scan"), Admit::Yes);
        g.done((7200, 0));
        assert!(!g.stalled());
        assert_eq!(
            g.admit((7200, 500_000_000), "scan"),
            Admit::Yes,
            "in step from the new anchor"
        );
        assert_eq!(
            g.admit((3, 0), "scan"),
            Admit::No,
            "older than the new anchor"
        );
    }
}
