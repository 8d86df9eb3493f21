//! One step's messages from several topics, assembled once for every node (issue 13 §4): the
//! stream of every input topic merged into one ([`StepInputs::stream`]), the pending messages by
//! stamp, the stamp gate of §G11, repeat detection and completeness ([`Assembler`]). A node
//! feeds each message to [`Assembler::push`] and acts on what comes back: a new complete step, or
//! a repeat of the step it last completed (answer it again), or nothing yet.

use crate::dds::{RosNode, reliable_qos, sensor_qos};
use crate::logline::Throttle;
use crate::sync::{Admit, Counted, Key, StampGate, key};
use futures::{Stream, StreamExt};
use ros2_client::Subscription;
use sarcoach_msgs as msg;
use std::collections::BTreeMap;
use std::pin::Pin;

/// An input topic of a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Topic {
    /// `scan` (sensor_msgs/LaserScan).
    Scan,
    /// `odom` (nav_msgs/Odometry).
    Odom,
    /// `battery` (sensor_msgs/BatteryState).
    Battery,
    /// `target` (geometry_msgs/PointStamped).
    Target,
    /// `mission` (sarcoach_msgs/MissionState).
    Mission,
    /// `advice` (sarcoach_msgs/Advice).
    Advice,
}

impl Topic {
    /// The topic's name (before namespacing and remapping).
    pub fn name(self) -> &'static str {
        match self {
            Topic::Scan => "scan",
            Topic::Odom => "odom",
            Topic::Battery => "battery",
            Topic::Target => "target",
            Topic::Mission => "mission",
            Topic::Advice => "advice",
        }
    }
}

/// One message of a step.
// A scan is larger than a point, but each message is moved once on its way into its step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Part {
    /// A scan.
    Scan(msg::LaserScan),
    /// Odometry.
    Odom(msg::Odometry),
    /// Battery state.
    Battery(msg::BatteryState),
    /// The observed target.
    Target(msg::PointStamped),
    /// Mission state.
    Mission(msg::MissionState),
    /// Advice.
    Advice(msg::Advice),
}

impl Part {
    /// Its topic.
    pub fn topic(&self) -> Topic {
        match self {
            Part::Scan(_) => Topic::Scan,
            Part::Odom(_) => Topic::Odom,
            Part::Battery(_) => Topic::Battery,
            Part::Target(_) => Topic::Target,
            Part::Mission(_) => Topic::Mission,
            Part::Advice(_) => Topic::Advice,
        }
    }

    /// Its header stamp, the step key.
    pub fn key(&self) -> Key {
        key(match self {
            Part::Scan(m) => &m.header.stamp,
            Part::Odom(m) => &m.header.stamp,
            Part::Battery(m) => &m.header.stamp,
            Part::Target(m) => &m.header.stamp,
            Part::Mission(m) => &m.header.stamp,
            Part::Advice(m) => &m.header.stamp,
        })
    }
}

/// The messages of one step, one slot per topic.
#[derive(Debug, Clone, Default)]
pub struct StepMsgs {
    /// `scan`.
    pub scan: Option<msg::LaserScan>,
    /// `odom`.
    pub odom: Option<msg::Odometry>,
    /// `battery`.
    pub battery: Option<msg::BatteryState>,
    /// `target`.
    pub target: Option<msg::PointStamped>,
    /// `mission`.
    pub mission: Option<msg::MissionState>,
    /// `advice`.
    pub advice: Option<msg::Advice>,
}

impl StepMsgs {
    fn put(&mut self, p: Part) {
        match p {
            Part::Scan(m) => self.scan = Some(m),
            Part::Odom(m) => self.odom = Some(m),
            Part::Battery(m) => self.battery = Some(m),
            Part::Target(m) => self.target = Some(m),
            Part::Mission(m) => self.mission = Some(m),
            Part::Advice(m) => self.advice = Some(m),
        }
    }

    fn has(&self, t: Topic) -> bool {
        match t {
            Topic::Scan => self.scan.is_some(),
            Topic::Odom => self.odom.is_some(),
            Topic::Battery => self.battery.is_some(),
            Topic::Target => self.target.is_some(),
            Topic::Mission => self.mission.is_some(),
            Topic::Advice => self.advice.is_some(),
        }
    }
}

/// What [`Assembler::push`] made of a message.
#[derive(Debug, Clone)]
pub enum Assembled {
    /// Nothing to do yet (the step is incomplete, or the message was dropped).
    Nothing,
    /// Every topic repeated the step completed last: answer it again, as before.
    Repeat(Key),
    /// A new complete step, in stamp order.
    Step(Key, Box<StepMsgs>),
}

/// Pending messages by stamp until every needed topic has delivered a stamp, behind the stamp
/// gate of §G11 (lockstep: after step `k` only `k` and `k + 1`; resynchronising after a stall).
#[derive(Debug)]
pub struct Assembler {
    need: Vec<Topic>,
    pending: BTreeMap<Key, StepMsgs>,
    gate: StampGate,
    last: Option<Key>,
}

impl Assembler {
    /// Assembles steps of the topics `need` behind `gate`.
    pub fn new(need: &[Topic], gate: StampGate) -> Self {
        Self { need: need.to_vec(), pending: BTreeMap::new(), gate, last: None }
    }

    fn complete(&self, k: &Key) -> bool {
        self.pending.get(k).is_some_and(|s| self.need.iter().all(|&t| s.has(t)))
    }

    /// Removes step `k` and everything older.
    fn take(&mut self, k: &Key) -> Option<StepMsgs> {
        let s = self.pending.remove(k);
        self.pending = self.pending.split_off(k);
        s
    }

    /// Takes one message (a topic the step does not need is ignored).
    pub fn push(&mut self, p: Part) -> Assembled {
        let topic = p.topic();
        if !self.need.contains(&topic) {
            return Assembled::Nothing;
        }
        let k = p.key();
        if self.gate.admit(k, topic.name()) == Admit::No {
            return Assembled::Nothing;
        }
        self.pending.entry(k).or_default().put(p);
        if let Some(lk) = self.last {
            // Older than the last step: ignored, unless the gate is resynchronising.
            if k == lk || (k < lk && !self.gate.stalled()) {
                if k == lk && self.complete(&k) {
                    self.take(&k);
                    return Assembled::Repeat(k);
                }
                return Assembled::Nothing;
            }
        }
        if !self.complete(&k) {
            return Assembled::Nothing;
        }
        let Some(step) = self.take(&k) else { return Assembled::Nothing };
        self.gate.done(k);
        self.last = Some(k);
        if let Some(h) = self.gate.horizon() {
            // Whatever waits beyond the next step can never complete: a foreign publisher's.
            let mut later = self.pending.split_off(&h);
            if let Some(s) = later.remove(&h) {
                self.pending.insert(h, s);
            }
        }
        Assembled::Step(k, Box::new(step))
    }

    /// Stamps with messages waiting (for tests and diagnostics).
    pub fn waiting(&self) -> usize {
        self.pending.len()
    }
}

/// The subscriptions of a node's step inputs, with the graph's QoS: sensors and the target best
/// effort, mission and advice reliable; KeepLast `depth` (§G3).
pub struct StepInputs {
    scan: Option<Subscription<msg::LaserScan>>,
    odom: Option<Subscription<msg::Odometry>>,
    battery: Option<Subscription<msg::BatteryState>>,
    target: Option<Subscription<msg::PointStamped>>,
    mission: Option<Subscription<msg::MissionState>>,
    advice: Option<Subscription<msg::Advice>>,
}

/// A message that did not decode, with its topic.
pub type Undecodable = (Topic, String);

/// The next message of `parts` within `wait`; `None` when none came (or the streams ended), or
/// when one did not decode (logged at most once per `undecodable` period, then skipped).
pub async fn next_part<S: Stream<Item = Result<Part, Undecodable>> + Unpin>(parts: &mut S, undecodable: &mut Throttle, wait: std::time::Duration) -> Option<Part> {
    match tokio::time::timeout(wait, parts.next()).await {
        Ok(Some(Ok(p))) => Some(p),
        Ok(Some(Err((topic, e)))) => {
            if let Some(more) = undecodable.line() {
                tracing::warn!("{}: {}{more}", topic.name(), crate::logline::quoted(&e));
            }
            None
        }
        Ok(None) | Err(_) => None,
    }
}

type PartStream<'a> = Pin<Box<dyn Stream<Item = Result<Part, Undecodable>> + 'a>>;

fn parts<'a, M: 'static + serde::de::DeserializeOwned>(topic: Topic, s: &'a Subscription<M>, wrap: fn(M) -> Part) -> PartStream<'a> {
    Box::pin(s.async_stream().map(move |r| r.map(|(m, _)| wrap(m)).map_err(|e| (topic, format!("{e:?}")))))
}

impl StepInputs {
    /// Subscribes to `topics` on `node`.
    pub fn new(node: &mut RosNode, topics: &[Topic], depth: usize) -> anyhow::Result<Self> {
        let has = |t| topics.contains(&t);
        Ok(Self {
            scan: if has(Topic::Scan) { Some(node.subscription("scan", sensor_qos(depth))?) } else { None },
            odom: if has(Topic::Odom) { Some(node.subscription("odom", sensor_qos(depth))?) } else { None },
            battery: if has(Topic::Battery) { Some(node.subscription("battery", sensor_qos(depth))?) } else { None },
            target: if has(Topic::Target) { Some(node.subscription("target", sensor_qos(depth))?) } else { None },
            mission: if has(Topic::Mission) { Some(node.subscription("mission", reliable_qos(depth))?) } else { None },
            advice: if has(Topic::Advice) { Some(node.subscription("advice", reliable_qos(depth))?) } else { None },
        })
    }

    /// Every input's messages, merged into one stream.
    pub fn stream(&self) -> impl Stream<Item = Result<Part, Undecodable>> + '_ {
        let mut all: Vec<PartStream<'_>> = Vec::new();
        if let Some(s) = &self.scan {
            all.push(parts(Topic::Scan, s, Part::Scan));
        }
        if let Some(s) = &self.odom {
            all.push(parts(Topic::Odom, s, Part::Odom));
        }
        if let Some(s) = &self.battery {
            all.push(parts(Topic::Battery, s, Part::Battery));
        }
        if let Some(s) = &self.target {
            all.push(parts(Topic::Target, s, Part::Target));
        }
        if let Some(s) = &self.mission {
            all.push(parts(Topic::Mission, s, Part::Mission));
        }
        if let Some(s) = &self.advice {
            all.push(parts(Topic::Advice, s, Part::Advice));
        }
        futures::stream::select_all(all)
    }

    /// The subscriptions by topic name, for [`RosNode::watch`].
    pub fn counted(&self) -> Vec<(&'static str, &dyn Counted)> {
        let mut v: Vec<(&'static str, &dyn Counted)> = Vec::new();
        if let Some(s) = &self.scan {
            v.push(("scan", s));
        }
        if let Some(s) = &self.odom {
            v.push(("odom", s));
        }
        if let Some(s) = &self.battery {
            v.push(("battery", s));
        }
        if let Some(s) = &self.target {
            v.push(("target", s));
        }
        if let Some(s) = &self.mission {
            v.push(("mission", s));
        }
        if let Some(s) = &self.advice {
            v.push(("advice", s));
        }
        v
    }

    /// Matched publishers of `topic` (0 when not subscribed).
    pub fn publishers(&self, node: &RosNode, topic: Topic) -> usize {
        let n = &node.node;
        match topic {
            Topic::Scan => self.scan.as_ref().map_or(0, |s| s.publishers(n)),
            Topic::Odom => self.odom.as_ref().map_or(0, |s| s.publishers(n)),
            Topic::Battery => self.battery.as_ref().map_or(0, |s| s.publishers(n)),
            Topic::Target => self.target.as_ref().map_or(0, |s| s.publishers(n)),
            Topic::Mission => self.mission.as_ref().map_or(0, |s| s.publishers(n)),
            Topic::Advice => self.advice.as_ref().map_or(0, |s| s.publishers(n)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::convert::stamp;
    use crate::settings::Mode;
    use std::time::Duration;

    const DT: f64 = 0.5;

    fn gate(mode: Mode, resync_ms: u64) -> StampGate {
        StampGate::new(DT, mode, Duration::from_millis(resync_ms), Duration::from_secs(60))
    }

    fn scan(k: u64) -> Part {
        let mut m = msg::LaserScan::default();
        m.header.stamp = stamp(k, DT);
        Part::Scan(m)
    }

    fn odom(k: u64) -> Part {
        let mut m = msg::Odometry::default();
        m.header.stamp = stamp(k, DT);
        Part::Odom(m)
    }

    fn mission(k: u64, step: u32) -> Part {
        let mut m = msg::MissionState { step, ..Default::default() };
        m.header.stamp = stamp(k, DT);
        Part::Mission(m)
    }

    fn kind(a: &Assembled) -> String {
        match a {
            Assembled::Nothing => "-".into(),
            Assembled::Repeat(k) => format!("repeat {}.{}", k.0, k.1),
            Assembled::Step(k, _) => format!("step {}.{}", k.0, k.1),
        }
    }

    #[test]
    fn steps_complete_once_in_any_arrival_order_and_repeats_are_repeats() {
        let mut a = Assembler::new(&[Topic::Scan, Topic::Odom, Topic::Mission], gate(Mode::Lockstep, 60_000));
        // Step 0 in the order mission, scan, odom; an advice (not needed) changes nothing.
        assert_eq!(kind(&a.push(mission(0, 0))), "-");
        assert_eq!(kind(&a.push(Part::Advice(msg::Advice::default()))), "-");
        assert_eq!(kind(&a.push(scan(0))), "-");
        let Assembled::Step(k, s) = a.push(odom(0)) else { panic!("step 0 is complete") };
        assert_eq!((k, s.mission.map(|m| m.step), s.advice.is_none()), ((0, 0), Some(0), true));
        // The simulator republishes step 0: a repeat once all three came again, not before.
        assert_eq!(kind(&a.push(scan(0))), "-");
        assert_eq!(kind(&a.push(odom(0))), "-");
        assert_eq!(kind(&a.push(mission(0, 0))), "repeat 0.0");
        // Step 1 (0.5 s) in another order.
        assert_eq!(kind(&a.push(odom(1))), "-");
        assert_eq!(kind(&a.push(mission(1, 1))), "-");
        assert_eq!(kind(&a.push(scan(1))), "step 0.500000000");
        assert_eq!(a.waiting(), 0);
    }

    #[test]
    fn lockstep_drops_foreign_stamps_and_a_late_old_step_is_not_acted_on() {
        let mut a = Assembler::new(&[Topic::Scan, Topic::Odom], gate(Mode::Lockstep, 60_000));
        a.push(scan(4));
        assert_eq!(kind(&a.push(odom(4))), "step 2.0");
        // A forger's step far ahead, and one behind: dropped at the gate, never pending.
        for k in [1000, 7, 3] {
            assert_eq!(kind(&a.push(scan(k))), "-");
            assert_eq!(kind(&a.push(odom(k))), "-");
        }
        assert_eq!(a.waiting(), 0);
        a.push(scan(5));
        assert_eq!(kind(&a.push(odom(5))), "step 2.500000000");
    }

    #[test]
    fn after_a_stall_the_next_complete_step_is_taken_whatever_its_stamp() {
        let mut a = Assembler::new(&[Topic::Scan, Topic::Odom], gate(Mode::Lockstep, 20));
        a.push(scan(1000));
        assert_eq!(kind(&a.push(odom(1000))), "step 500.0", "a forged step taken as the first");
        a.push(scan(8));
        assert_eq!(kind(&a.push(odom(8))), "-");
        std::thread::sleep(Duration::from_millis(30));
        // The simulator republishes its real step 8.
        a.push(scan(8));
        assert_eq!(kind(&a.push(odom(8))), "step 4.0");
        a.push(scan(9));
        assert_eq!(kind(&a.push(odom(9))), "step 4.500000000", "back in step");
    }

    #[test]
    fn realtime_takes_skipped_steps_but_not_older_ones() {
        let mut a = Assembler::new(&[Topic::Scan, Topic::Odom], gate(Mode::Realtime, 60_000));
        a.push(scan(2));
        assert_eq!(kind(&a.push(odom(2))), "step 1.0");
        a.push(scan(6));
        // Step 3 completes after 6 began: taken (realtime), and 6 still waits.
        a.push(scan(3));
        assert_eq!(kind(&a.push(odom(3))), "step 1.500000000");
        assert_eq!(kind(&a.push(odom(6))), "step 3.0");
        a.push(scan(5));
        assert_eq!(kind(&a.push(odom(5))), "-", "older than the last step");
    }
}
