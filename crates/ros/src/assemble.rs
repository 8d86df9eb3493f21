//! One step's messages from several topics, assembled once for every node: the
//! stream of every input topic merged into one ([`StepInputs::stream`]), the pending messages by
//! stamp, the stamp gate of §G11, repeat detection and completeness ([`Assembler`]). A node
//! feeds each message to [`Assembler::push`] and acts on what comes back: a new complete step, or
//! a repeat of the step it last completed (answer it again), or nothing yet.
//!
//! A step is complete when its messages have come *and* the transforms that place them in the map
//! are known ([`crate::tf`], §G18); the step then carries its [`Placement`]. `tf_static` comes on
//! the same stream; the dynamic `tf` is read only once a step needs a transform `tf_static` does
//! not hold ([`Assembler::wants_tf`], [`StepInputs::read_tf`]): in the simulator's graph every
//! transform a node uses is static, and `tf`, a message per step to every node, is left unread.

use crate::dds::{RosNode, sensor_qos};
use crate::logline::Throttle;
use crate::sync::{Admit, Counted, Key, StampGate, key};
use crate::tf::{Frames, Pick, Placement};
use crate::topics::{self, TopicSpec};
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
    /// `tf` (tf2_msgs/TFMessage): not a step's message; read into the node's frames.
    Tf,
    /// `tf_static` (tf2_msgs/TFMessage, latched).
    TfStatic,
}

impl Topic {
    /// The topic's row of the graph's topic table.
    pub fn spec(self) -> &'static TopicSpec {
        match self {
            Topic::Scan => &topics::SCAN,
            Topic::Odom => &topics::ODOM,
            Topic::Battery => &topics::BATTERY,
            Topic::Target => &topics::TARGET,
            Topic::Mission => &topics::MISSION,
            Topic::Advice => &topics::ADVICE,
            Topic::Tf => &topics::TF,
            Topic::TfStatic => &topics::TF_STATIC,
        }
    }

    /// The topic's name (before namespacing and remapping).
    pub fn name(self) -> &'static str {
        self.spec().name
    }
}

/// Most stamps an [`Assembler`] keeps waiting: in lockstep at most two wait (the gate), in
/// realtime incomplete steps would pile up while a transform is missing.
const MAX_PENDING: usize = 64;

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
    /// Transforms from `tf`.
    Tf(msg::TFMessage),
    /// Transforms from `tf_static`.
    TfStatic(msg::TFMessage),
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
            Part::Tf(_) => Topic::Tf,
            Part::TfStatic(_) => Topic::TfStatic,
        }
    }

    /// Its header stamp, the step key (`None` for transforms, which belong to no step).
    pub fn key(&self) -> Option<Key> {
        Some(key(match self {
            Part::Scan(m) => &m.header.stamp,
            Part::Odom(m) => &m.header.stamp,
            Part::Battery(m) => &m.header.stamp,
            Part::Target(m) => &m.header.stamp,
            Part::Mission(m) => &m.header.stamp,
            Part::Advice(m) => &m.header.stamp,
            Part::Tf(_) | Part::TfStatic(_) => return None,
        }))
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
    /// Where the step's messages are in the map (identities until the step is complete).
    pub place: Placement,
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
            Part::Tf(_) | Part::TfStatic(_) => {}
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
            Topic::Tf | Topic::TfStatic => true,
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
    /// Realtime sampling: the step's own messages came, but a vehicle input it needs has not
    /// come within `graph.stale_after_ms` — do not act on it (hold).
    Stale(Key, Topic),
}

/// Realtime with a vehicle's drivers (§G20): the step is defined by the messages our nodes stamp
/// from it (`mission`, `advice`; the scan for the mission node) and filled with the vehicle's
/// inputs (scan, odometry, battery, target) of the same stamp if they come within `wait`, else
/// the newest of each received within `stale`.
#[derive(Debug)]
struct Sampler {
    sampled: Vec<Topic>,
    recent: BTreeMap<Topic, std::collections::VecDeque<(Key, std::time::Instant, Part)>>,
    armed: Option<(Key, std::time::Instant)>,
    wait: std::time::Duration,
    stale: std::time::Duration,
}

/// Messages of each sampled topic kept for a stamp match (a few steps of a fast driver).
const RECENT: usize = 16;

/// Pending messages by stamp until every needed topic has delivered a stamp and the step's
/// transforms are known, behind the stamp gate of §G11 (lockstep: after step `k` only `k` and
/// `k + 1`; resynchronising after a stall).
#[derive(Debug)]
pub struct Assembler {
    need: Vec<Topic>,
    pending: BTreeMap<Key, StepMsgs>,
    gate: StampGate,
    last: Option<Key>,
    frames: Frames,
    tf_log: Throttle,
    sampler: Option<Sampler>,
    /// Since when the oldest step that could not be placed has waited, if one waits.
    unplaced_since: Option<std::time::Instant>,
    /// Whether a `tf_static` message has come.
    statics_seen: bool,
    /// How long a step waits for `tf_static` before the node reads `tf` too.
    tf_wait: std::time::Duration,
}

impl Assembler {
    /// Assembles steps of the topics `need` behind `gate`; dynamic transforms are read at the
    /// step's stamp in lockstep and newest in realtime (§G18).
    pub fn new(need: &[Topic], gate: StampGate) -> Self {
        let pick = if gate.lockstep() {
            Pick::AtStamp
        } else {
            Pick::Newest
        };
        let tf_log = gate.throttle();
        Self {
            need: need.to_vec(),
            pending: BTreeMap::new(),
            gate,
            last: None,
            frames: Frames::new(pick),
            tf_log,
            sampler: None,
            unplaced_since: None,
            statics_seen: false,
            tf_wait: std::time::Duration::ZERO,
        }
    }

    /// A step that cannot be placed waits `wait` for `tf_static` before [`Self::wants_tf`] says
    /// so (at once once `tf_static` has come).
    pub fn tf_wait(mut self, wait: std::time::Duration) -> Self {
        self.tf_wait = wait;
        self
    }

    /// Whether the node should read the dynamic `tf`: a step waits for a transform and either
    /// `tf_static` has come without it or the step has waited the `tf_wait` for `tf_static`.
    pub fn wants_tf(&self) -> bool {
        self.unplaced_since
            .is_some_and(|t| self.statics_seen || t.elapsed() >= self.tf_wait)
    }

    /// Realtime only (lockstep ignores it): steps defined by `mission`/`advice` (or, with neither
    /// needed, the scan) and filled with the vehicle's inputs of the same stamp within `wait`,
    /// else the newest within `stale` (§G20).
    pub fn sampling(mut self, wait: std::time::Duration, stale: std::time::Duration) -> Self {
        if self.gate.lockstep() {
            return self;
        }
        let own = |t: &Topic| matches!(t, Topic::Mission | Topic::Advice);
        let keyed_scan = !self.need.iter().any(own);
        let sampled = self
            .need
            .iter()
            .copied()
            .filter(|t| !(own(t) || keyed_scan && *t == Topic::Scan))
            .collect();
        self.sampler = Some(Sampler {
            sampled,
            recent: BTreeMap::new(),
            armed: None,
            wait,
            stale,
        });
        self
    }

    fn has_all(&self, k: &Key) -> bool {
        let sampled = self.sampler.as_ref().map_or(&[][..], |s| &s.sampled[..]);
        self.pending.get(k).is_some_and(|s| {
            self.need
                .iter()
                .filter(|t| !sampled.contains(t))
                .all(|&t| s.has(t))
        })
    }

    /// How long the node may wait for its next message before calling [`Self::poll`] (a step
    /// waiting for same-stamp vehicle inputs).
    pub fn wait_hint(&self, longest: std::time::Duration) -> std::time::Duration {
        match self
            .sampler
            .as_ref()
            .and_then(|s| s.armed.map(|(_, at)| s.wait.saturating_sub(at.elapsed())))
        {
            Some(left) => left.min(longest),
            None => longest,
        }
    }

    /// A waiting step whose same-stamp inputs did not all come in time, filled with the newest.
    pub fn poll(&mut self) -> Assembled {
        match self.sampler.as_ref().and_then(|s| s.armed) {
            Some((k, _)) => self.complete(k),
            None => Assembled::Nothing,
        }
    }

    /// Sampling: puts the vehicle inputs of step `k` into it — the same stamp's, or after the
    /// wait the newest fresh ones. `Err(None)`: wait longer; `Err(Some(t))`: `t` is stale.
    fn fill(&mut self, k: Key) -> Result<(), Option<Topic>> {
        let Some(sm) = self.sampler.as_mut() else {
            return Ok(());
        };
        let now = std::time::Instant::now();
        let armed_at = match sm.armed {
            Some((ak, at)) if ak == k => at,
            _ => {
                sm.armed = Some((k, now));
                now
            }
        };
        let waited = now.saturating_duration_since(armed_at) >= sm.wait;
        let mut parts = Vec::new();
        for &t in &sm.sampled {
            let q = sm.recent.get(&t);
            let exact = q.and_then(|q| q.iter().rev().find(|(key, _, _)| *key == k));
            let chosen = match exact {
                Some(e) => e,
                None if !waited => return Err(None),
                None => match q
                    .and_then(|q| q.back())
                    .filter(|(_, at, _)| now.saturating_duration_since(*at) <= sm.stale)
                {
                    Some(e) => e,
                    None => return Err(Some(t)),
                },
            };
            parts.push(chosen.2.clone());
        }
        sm.armed = None;
        let step = self.pending.entry(k).or_default();
        for p in parts {
            step.put(p);
        }
        Ok(())
    }

    /// The placement of the complete step `k`, or `None` (with a rate-limited line) while a
    /// transform it needs has not come.
    fn place(&mut self, k: &Key) -> Option<Placement> {
        let s = self.pending.get(k)?;
        match Placement::of(
            &self.frames,
            s.scan.as_ref(),
            s.odom.as_ref(),
            s.target.as_ref(),
        ) {
            Ok(p) => {
                self.unplaced_since = None;
                Some(p)
            }
            Err(e) => {
                self.unplaced_since
                    .get_or_insert_with(std::time::Instant::now);
                if let Some(more) = self.tf_log.line() {
                    tracing::warn!(
                        "step at {}.{:09} s waits for its transforms: {}{more}",
                        k.0,
                        k.1,
                        crate::logline::quoted(&e.to_string())
                    );
                }
                None
            }
        }
    }

    /// Removes step `k` and everything older.
    fn take(&mut self, k: &Key) -> Option<StepMsgs> {
        let s = self.pending.remove(k);
        self.pending = self.pending.split_off(k);
        s
    }

    fn take_tf(&mut self, m: &msg::TFMessage, fixed: bool) {
        self.statics_seen |= fixed;
        for e in self.frames.insert(m, fixed) {
            if let Some(more) = self.tf_log.line() {
                tracing::warn!(
                    "{}: {}{more}",
                    if fixed { "tf_static" } else { "tf" },
                    crate::logline::quoted(&e.to_string())
                );
            }
        }
    }

    /// Takes one message (a topic the step does not need is ignored).
    pub fn push(&mut self, p: Part) -> Assembled {
        let topic = p.topic();
        match p {
            Part::Tf(m) => {
                self.take_tf(&m, false);
                return self.retry();
            }
            Part::TfStatic(m) => {
                self.take_tf(&m, true);
                return self.retry();
            }
            _ => {}
        }
        if !self.need.contains(&topic) {
            return Assembled::Nothing;
        }
        let Some(k) = p.key() else {
            return Assembled::Nothing;
        };
        if let Some(sm) = self.sampler.as_mut()
            && sm.sampled.contains(&topic)
        {
            // A vehicle input: kept by arrival, outside the stamp gate (its drivers stamp it).
            let q = sm.recent.entry(topic).or_default();
            q.push_back((k, std::time::Instant::now(), p));
            while q.len() > RECENT {
                q.pop_front();
            }
            return match sm.armed {
                Some((ak, _)) if ak == k => self.complete(ak),
                _ => Assembled::Nothing,
            };
        }
        if self.gate.admit(k, topic.name()) == Admit::No {
            return Assembled::Nothing;
        }
        self.pending.entry(k).or_default().put(p);
        while self.pending.len() > MAX_PENDING {
            // Realtime steps that never completed (a transform that never came): the oldest go.
            self.pending.pop_first();
        }
        if let Some(lk) = self.last {
            // Older than the last step: ignored, unless the gate is resynchronising.
            if k == lk || (k < lk && !self.gate.stalled()) {
                if k == lk && self.has_all(&k) {
                    self.take(&k);
                    return Assembled::Repeat(k);
                }
                return Assembled::Nothing;
            }
        }
        self.complete(k)
    }

    /// New transforms: the waiting step they complete — in lockstep the oldest (steps go in
    /// order), in realtime the newest (the older ones are stale).
    fn retry(&mut self) -> Assembled {
        let ready = |k: &&Key| {
            self.last.is_none_or(|lk| **k > lk || self.gate.stalled()) && self.has_all(k)
        };
        let first = if self.gate.lockstep() {
            self.pending.keys().find(ready)
        } else {
            self.pending.keys().rev().find(ready)
        };
        match first.copied() {
            Some(k) => self.complete(k),
            None => Assembled::Nothing,
        }
    }

    fn complete(&mut self, k: Key) -> Assembled {
        if !self.has_all(&k) {
            return Assembled::Nothing;
        }
        match self.fill(k) {
            Ok(()) => {}
            Err(None) => return Assembled::Nothing,
            Err(Some(t)) => {
                self.take(&k);
                if let Some(sm) = self.sampler.as_mut() {
                    sm.armed = None;
                }
                self.gate.done(k);
                self.last = Some(k);
                return Assembled::Stale(k, t);
            }
        }
        let Some(place) = self.place(&k) else {
            return Assembled::Nothing;
        };
        let Some(mut step) = self.take(&k) else {
            return Assembled::Nothing;
        };
        step.place = place;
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

    /// When the last step completed (`None`: none yet).
    pub fn last_step_at(&self) -> Option<std::time::Instant> {
        self.gate.done_at()
    }

    /// Stamps with messages waiting (for tests and diagnostics).
    pub fn waiting(&self) -> usize {
        self.pending.len()
    }
}

/// The subscriptions of a node's step inputs, with the graph's QoS: sensors and the target best
/// effort, mission and advice reliable; KeepLast `depth` (§G3). A node that reads the scan,
/// odometry or target also reads `tf` (best effort, like the sensors: no acknowledgements to
/// send per step; a lost transform holds a lockstep step until the simulator republishes it) and
/// `tf_static` (reliable, transient local).
pub struct StepInputs {
    /// Whether the steps are placed through tf (they have a scan, odometry or target).
    placed: bool,
    depth: usize,
    /// `tf`, subscribed once a step needs it ([`StepInputs::read_tf`]).
    tf: std::cell::OnceCell<Subscription<msg::TFMessage>>,
    tf_static: Option<Subscription<msg::TFMessage>>,
    scan: Option<Subscription<msg::LaserScan>>,
    odom: Option<Subscription<msg::Odometry>>,
    battery: Option<Subscription<msg::BatteryState>>,
    target: Option<Subscription<msg::PointStamped>>,
    mission: Option<Subscription<msg::MissionState>>,
    advice: Option<Subscription<msg::Advice>>,
}

/// A message that did not decode, with its topic.
pub type Undecodable = (Topic, String);

type PartStream<'a> = Pin<Box<dyn Stream<Item = Result<Part, Undecodable>> + 'a>>;

fn parts<'a, M: 'static + serde::de::DeserializeOwned>(
    topic: Topic,
    s: &'a Subscription<M>,
    wrap: fn(M) -> Part,
) -> PartStream<'a> {
    Box::pin(s.async_stream().map(move |r| {
        r.map(|(m, _)| wrap(m))
            .map_err(|e| (topic, format!("{e:?}")))
    }))
}

impl StepInputs {
    /// Subscribes to `topics` on `node`.
    pub fn new(node: &mut RosNode, topics: &[Topic], depth: usize) -> anyhow::Result<Self> {
        let has = |t| topics.contains(&t);
        let placed = has(Topic::Scan) || has(Topic::Odom) || has(Topic::Target);
        Ok(Self {
            placed,
            depth,
            tf: std::cell::OnceCell::new(),
            tf_static: if placed {
                Some(node.subscription_for(&topics::TF_STATIC, depth)?)
            } else {
                None
            },
            scan: if has(Topic::Scan) {
                Some(node.subscription_for(&topics::SCAN, depth)?)
            } else {
                None
            },
            odom: if has(Topic::Odom) {
                Some(node.subscription_for(&topics::ODOM, depth)?)
            } else {
                None
            },
            battery: if has(Topic::Battery) {
                Some(node.subscription_for(&topics::BATTERY, depth)?)
            } else {
                None
            },
            target: if has(Topic::Target) {
                Some(node.subscription_for(&topics::TARGET, depth)?)
            } else {
                None
            },
            mission: if has(Topic::Mission) {
                Some(node.subscription_for(&topics::MISSION, depth)?)
            } else {
                None
            },
            advice: if has(Topic::Advice) {
                Some(node.subscription_for(&topics::ADVICE, depth)?)
            } else {
                None
            },
        })
    }

    /// Subscribes to `tf` (once; nothing when the steps are not placed or it is read already).
    pub fn read_tf(&self, node: &mut RosNode) -> anyhow::Result<()> {
        if !self.placed || self.tf.get().is_some() {
            return Ok(());
        }
        // Read best effort: the next step's transform supersedes a lost one.
        let s = node.subscription(topics::TF.name, sensor_qos(self.depth))?;
        tracing::info!(
            "reading {}: a step needs a transform that tf_static does not hold",
            node.topic_name(topics::TF.name)
        );
        let _ = self.tf.set(s);
        Ok(())
    }

    /// `tf`, once [`Self::read_tf`] has subscribed to it.
    pub fn tf(&self) -> Option<&Subscription<msg::TFMessage>> {
        self.tf.get()
    }

    /// Every input's messages but `tf`'s, merged into one stream.
    pub fn stream(&self) -> impl Stream<Item = Result<Part, Undecodable>> + '_ {
        let mut all: Vec<PartStream<'_>> = Vec::new();
        if let Some(s) = &self.tf_static {
            all.push(parts(Topic::TfStatic, s, Part::TfStatic));
        }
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
        // Not tf and tf_static: on a vehicle several nodes broadcast transforms.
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
            Topic::Tf => self.tf.get().map_or(0, |s| s.publishers(n)),
            Topic::TfStatic => self.tf_static.as_ref().map_or(0, |s| s.publishers(n)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::stamp;
    use crate::settings::Mode;
    use std::time::Duration;

    const DT: f64 = 0.5;

    fn gate(mode: Mode, resync_ms: u64) -> StampGate {
        StampGate::new(
            DT,
            mode,
            Duration::from_millis(resync_ms),
            Duration::from_secs(60),
        )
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
        let mut m = msg::MissionState {
            step,
            ..Default::default()
        };
        m.header.stamp = stamp(k, DT);
        Part::Mission(m)
    }

    fn kind(a: &Assembled) -> String {
        match a {
            Assembled::Nothing => "-".into(),
            Assembled::Repeat(k) => format!("repeat {}.{}", k.0, k.1),
            Assembled::Step(k, _) => format!("step {}.{}", k.0, k.1),
            Assembled::Stale(k, t) => format!("stale {}.{} {}", k.0, k.1, t.name()),
        }
    }

    #[test]
    fn steps_complete_once_in_any_arrival_order_and_repeats_are_repeats() {
        let mut a = Assembler::new(
            &[Topic::Scan, Topic::Odom, Topic::Mission],
            gate(Mode::Lockstep, 60_000),
        );
        // Step 0 in the order mission, scan, odom; an advice (not needed) changes nothing.
        assert_eq!(kind(&a.push(mission(0, 0))), "-");
        assert_eq!(kind(&a.push(Part::Advice(msg::Advice::default()))), "-");
        assert_eq!(kind(&a.push(scan(0))), "-");
        let Assembled::Step(k, s) = a.push(odom(0)) else {
            panic!("step 0 is complete")
        };
        assert_eq!(
            (k, s.mission.map(|m| m.step), s.advice.is_none()),
            ((0, 0), Some(0), true)
        );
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
        assert_eq!(
            kind(&a.push(odom(1000))),
            "step 500.0",
            "a forged step taken as the first"
        );
        a.push(scan(8));
        assert_eq!(kind(&a.push(odom(8))), "-");
        std::thread::sleep(Duration::from_millis(30));
        // The simulator republishes its real step 8.
        a.push(scan(8));
        assert_eq!(kind(&a.push(odom(8))), "step 4.0");
        a.push(scan(9));
        assert_eq!(kind(&a.push(odom(9))), "step 4.500000000", "back in step");
    }

    fn odom_in(k: u64, frame: &str) -> Part {
        let mut m = msg::Odometry::default();
        m.header.stamp = stamp(k, DT);
        m.header.frame_id = frame.into();
        Part::Odom(m)
    }

    fn map_odom(k: u64, x: f64) -> msg::TFMessage {
        msg::TFMessage {
            transforms: vec![msg::TransformStamped {
                header: msg::Header {
                    stamp: stamp(k, DT),
                    frame_id: "map".into(),
                },
                child_frame_id: "odom".into(),
                transform: msg::Transform {
                    translation: msg::Vector3 { x, y: 0.0, z: 0.0 },
                    ..Default::default()
                },
            }],
        }
    }

    /// A step whose odometry is in `odom` completes only once `map → odom` is known, whichever
    /// comes first; in lockstep a moving `map → odom` is read at the step's own stamp.
    #[test]
    fn a_step_waits_for_its_transforms_and_carries_them() {
        let mut a = Assembler::new(&[Topic::Scan, Topic::Odom], gate(Mode::Lockstep, 60_000));
        a.push(scan(0));
        assert_eq!(kind(&a.push(odom_in(0, "odom"))), "-", "no map → odom yet");
        let Assembled::Step(_, s) = a.push(Part::TfStatic(map_odom(0, 3.0))) else {
            panic!("the transform completes step 0")
        };
        assert_eq!(s.place.map_odom.x, 3.0);
        // Now moving, on tf: step 1 takes the transform stamped 1, not the newer one of step 2.
        a.push(Part::Tf(map_odom(1, 4.0)));
        a.push(Part::Tf(map_odom(2, 5.0)));
        a.push(scan(1));
        let Assembled::Step(_, s) = a.push(odom_in(1, "odom")) else {
            panic!("step 1")
        };
        assert_eq!(s.place.map_odom.x, 4.0);
        // Step 3 comes before its transform: it waits, and the transform completes it.
        a.push(scan(2));
        assert!(matches!(a.push(odom_in(2, "odom")), Assembled::Step(..)));
        a.push(scan(3));
        assert_eq!(kind(&a.push(odom_in(3, "odom"))), "-");
        let Assembled::Step(k, s) = a.push(Part::Tf(map_odom(3, 6.0))) else {
            panic!("step 3")
        };
        assert_eq!((k, s.place.map_odom.x), ((1, 500_000_000), 6.0));
    }

    fn base_laser() -> msg::TFMessage {
        msg::TFMessage {
            transforms: vec![msg::TransformStamped {
                header: msg::Header {
                    frame_id: "base_link".into(),
                    ..Default::default()
                },
                child_frame_id: "laser".into(),
                ..Default::default()
            }],
        }
    }

    /// `tf` is wanted only by a step that waits for a transform: at once when `tf_static` came
    /// without it, after the wait for `tf_static` when none came; never while every step is
    /// placed by `tf_static`, and no longer once the step is placed.
    #[test]
    fn tf_is_wanted_only_for_a_transform_tf_static_does_not_hold() {
        // Placed by tf_static: never wanted.
        let mut a = Assembler::new(&[Topic::Scan, Topic::Odom], gate(Mode::Lockstep, 60_000))
            .tf_wait(Duration::from_secs(60));
        a.push(Part::TfStatic(map_odom(0, 3.0)));
        for k in 0..3 {
            a.push(scan(k));
            assert!(matches!(a.push(odom_in(k, "odom")), Assembled::Step(..)));
            assert!(!a.wants_tf());
        }
        // tf_static came without map → odom: wanted at once; placed by tf, no longer.
        let mut a = Assembler::new(&[Topic::Scan, Topic::Odom], gate(Mode::Lockstep, 60_000))
            .tf_wait(Duration::from_secs(60));
        a.push(Part::TfStatic(base_laser()));
        a.push(scan(0));
        assert!(!a.wants_tf(), "no step waits yet");
        assert_eq!(kind(&a.push(odom_in(0, "odom"))), "-");
        assert!(a.wants_tf());
        assert!(matches!(
            a.push(Part::Tf(map_odom(0, 1.0))),
            Assembled::Step(..)
        ));
        assert!(!a.wants_tf());
        // No tf_static at all: wanted once the step has waited for it.
        let mut a = Assembler::new(&[Topic::Scan, Topic::Odom], gate(Mode::Lockstep, 60_000))
            .tf_wait(Duration::from_millis(30));
        a.push(scan(0));
        assert_eq!(kind(&a.push(odom_in(0, "odom"))), "-");
        assert!(!a.wants_tf(), "tf_static may still come");
        std::thread::sleep(Duration::from_millis(40));
        assert!(a.wants_tf());
    }

    #[test]
    fn realtime_steps_held_by_a_missing_transform_do_not_pile_up() {
        let mut a = Assembler::new(&[Topic::Scan, Topic::Odom], gate(Mode::Realtime, 60_000));
        for k in 0..500 {
            a.push(scan(k));
            assert_eq!(kind(&a.push(odom_in(k, "odom"))), "-");
        }
        assert_eq!(a.waiting(), MAX_PENDING);
        // The transform comes (realtime: the newest, whatever its stamp): the newest step is taken
        // and the stale ones dropped.
        let Assembled::Step(k, s) = a.push(Part::Tf(map_odom(0, 1.0))) else {
            panic!("a step")
        };
        assert_eq!(
            (k, s.place.map_odom.x, a.waiting()),
            ((249, 500_000_000), 1.0, 0)
        );
    }

    fn battery(k: u64) -> Part {
        let mut m = msg::BatteryState::default();
        m.header.stamp = stamp(k, DT);
        Part::Battery(m)
    }

    fn sampling(need: &[Topic]) -> Assembler {
        Assembler::new(need, gate(Mode::Realtime, 60_000))
            .sampling(Duration::from_millis(30), Duration::from_millis(150))
    }

    /// Realtime sampling with our simulator's stamps: the step (defined by `mission`) takes the
    /// sensors of its own stamp, whether they come before or after it.
    #[test]
    fn sampling_takes_same_stamp_inputs_when_they_come() {
        let mut a = sampling(&[Topic::Scan, Topic::Odom, Topic::Battery, Topic::Mission]);
        a.push(scan(4));
        a.push(odom(4));
        assert_eq!(
            kind(&a.push(mission(4, 4))),
            "-",
            "the battery of step 4 may still come"
        );
        let Assembled::Step(k, s) = a.push(battery(4)) else {
            panic!("step 4 is complete")
        };
        assert_eq!(
            (k, s.scan.unwrap().header.stamp, s.battery.is_some()),
            ((2, 0), stamp(4, DT), true)
        );
        // Mission 6 before its sensors; an older scan is there but not taken while 6's may come.
        a.push(scan(5));
        assert_eq!(kind(&a.push(mission(6, 6))), "-");
        a.push(scan(6));
        a.push(odom(6));
        let Assembled::Step(_, s) = a.push(battery(6)) else {
            panic!("step 6")
        };
        assert_eq!(s.scan.unwrap().header.stamp, stamp(6, DT));
    }

    /// A vehicle's drivers stamp on their own: after `sample_wait` the step takes the newest
    /// of each input; an input received longer ago than `stale_after` makes the step stale.
    #[test]
    fn sampling_takes_the_newest_fresh_inputs_and_flags_stale_ones() {
        let mut a = sampling(&[Topic::Scan, Topic::Odom, Topic::Battery]);
        // The mission node's step is the scan's; odometry at its own rate and stamps.
        a.push(battery(1));
        a.push(odom(7));
        a.push(odom(9));
        assert_eq!(
            kind(&a.push(scan(10))),
            "-",
            "waits for same-stamp odometry first"
        );
        assert!(a.wait_hint(Duration::from_secs(1)) <= Duration::from_millis(30));
        assert_eq!(kind(&a.poll()), "-", "not yet: the wait has not passed");
        std::thread::sleep(Duration::from_millis(40));
        let Assembled::Step(k, s) = a.poll() else {
            panic!("the newest inputs after the wait")
        };
        assert_eq!(
            (
                k,
                s.odom.unwrap().header.stamp,
                s.battery.unwrap().header.stamp
            ),
            ((5, 0), stamp(9, DT), stamp(1, DT))
        );
        // The battery goes quiet: 160 ms later a step is stale on it.
        std::thread::sleep(Duration::from_millis(160));
        a.push(odom(11));
        a.push(scan(12));
        std::thread::sleep(Duration::from_millis(40));
        assert_eq!(kind(&a.poll()), "stale 6.0 battery");
        // Lockstep ignores sampling: steps still need one stamp on every topic.
        let mut l = Assembler::new(&[Topic::Scan, Topic::Odom], gate(Mode::Lockstep, 60_000))
            .sampling(Duration::ZERO, Duration::from_millis(1));
        l.push(scan(3));
        assert_eq!(kind(&l.push(odom(2))), "-");
        assert_eq!(kind(&l.push(odom(3))), "step 1.500000000");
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
