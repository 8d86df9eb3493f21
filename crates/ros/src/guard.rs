//! Graph integrity on a shared domain (docs/design.md §G11): one node of each of
//! our names, one publisher of each topic the graph owns.
//!
//! * **Duplicate nodes.** Every ROS 2 participant announces its nodes on `ros_discovery_info`
//!   (rmw_dds_common's ParticipantEntitiesInfo, which ros2-client publishes and reads). A node
//!   listens for `graph.unique_check_s` after it starts, before it makes any publisher or
//!   subscription; another participant carrying a node of the same fully qualified name (a second
//!   graph started without `--ns`, or the same node started twice) makes it refuse to start —
//!   unless that node belongs to a graph that started later. Every participant of ours announces,
//!   beside its node, a hidden one (`_sarcoach_graph_<start ns>_<id>_<node>`) that names its
//!   graph: when it started and an id (`mission.sh` gives all its nodes one, `SARCOACH_GRAPH`; a
//!   node started alone is a graph of its own). The graph that started first keeps every node
//!   and the later one refuses every node, whatever order their nodes came up in; a namesake that
//!   announces no graph (another program's node) is taken as there first. Once running, a node
//!   that sees a duplicate appear warns (once per participant) and goes on.
//! * **Extra publishers.** A topic the graph owns has exactly one publisher (the simulator's
//!   sensors and mission, the advisor's advice, the learner's commands). More than one means a
//!   foreign participant writes it — an intruder, a replayed bag, a second graph — and is logged,
//!   rate-limited, with the count. Without DDS Security nothing stops that writer; this makes it
//!   visible.

use crate::logline::{Throttle, quoted};
use anyhow::{Result, bail};
use ros2_client::dds::{Node, NodeEvent};
use ros2_client::gid::Gid;
use std::collections::{BTreeMap, BTreeSet};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Participants that carry a node named like ours, by participant id, with the graph they
/// announce (`None`: none).
type Seen = Arc<Mutex<BTreeMap<Gid, Option<GraphId>>>>;

/// The prefix of the hidden node that names a participant's graph.
pub const GRAPH_MARK: &str = "_sarcoach_graph_";

/// Which graph a node belongs to: when the graph started (ns since the Unix epoch) and an id
/// that breaks ties. Ordered: the earlier graph first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct GraphId {
    /// Start, ns since the Unix epoch.
    pub started_ns: u128,
    /// Tie-break (the launcher's process id).
    pub id: u64,
}

impl GraphId {
    /// `SARCOACH_GRAPH`'s form: `<start ns>_<id>`.
    pub fn parse(s: &str) -> Option<Self> {
        let (t, id) = s.split_once('_')?;
        let digits = |x: &str| !x.is_empty() && x.bytes().all(|b| b.is_ascii_digit());
        if !digits(t) || !digits(id) {
            return None;
        }
        Some(Self {
            started_ns: t.parse().ok()?,
            id: id.parse().ok()?,
        })
    }

    /// The hidden node's name for node `node` of this graph.
    pub fn mark(&self, node: &str) -> String {
        format!("{GRAPH_MARK}{}_{}_{node}", self.started_ns, self.id)
    }

    /// The graph a hidden node's name announces.
    pub fn from_mark(name: &str) -> Option<Self> {
        let rest = name.strip_prefix(GRAPH_MARK)?;
        let mut parts = rest.splitn(3, '_');
        let (t, id) = (parts.next()?, parts.next()?);
        Self::parse(&format!("{t}_{id}"))
    }
}

/// Watches the domain for a second node of our name and for extra publishers on our inputs.
pub struct Guard {
    name: String,
    graph: GraphId,
    seen: Seen,
    warned: BTreeSet<Gid>,
    every: Duration,
    next: Instant,
    extra: Throttle,
    quiet: QuietSpell,
}

/// Whether a peer has left: it was seen, and its writer has been gone for `after` (`graph.left_after_s`).
/// A writer made again (a dead reader held the old one back, [`crate::dds::Writer`]) is gone for a
/// moment, and the matched count can reach zero before the new writer is matched.
#[derive(Debug)]
pub struct Departure {
    after: Duration,
    seen: bool,
    gone_since: Option<Instant>,
}

impl Departure {
    /// A peer not seen yet.
    pub fn new(after: Duration) -> Self {
        Self {
            after,
            seen: false,
            gone_since: None,
        }
    }

    /// Says that the peer was seen (a message of it came).
    pub fn seen(&mut self) {
        self.seen = true;
    }

    /// With `writers` matched at `now`: whether the peer, once seen, has been without a writer
    /// for `after`.
    pub fn left(&mut self, writers: usize, now: Instant) -> bool {
        if writers > 0 {
            self.seen = true;
            self.gone_since = None;
            return false;
        }
        if !self.seen {
            return false;
        }
        let since = *self.gone_since.get_or_insert(now);
        now.saturating_duration_since(since) >= self.after
    }
}

/// A spell without a complete step: reported first after `after`, then after twice as long,
/// and so on (a node left waiting for good says so, and its log stays short).
#[derive(Debug)]
pub struct QuietSpell {
    after: Duration,
    since: Instant,
    next: Duration,
}

impl QuietSpell {
    /// A spell that starts at `now` (before the first step, waiting counts too).
    pub fn new(after: Duration, now: Instant) -> Self {
        Self {
            after,
            since: now,
            next: after,
        }
    }

    /// The last step completed at `last` (`None`: none yet); `Some(length of the spell)` when
    /// the spell is due to be reported at `now`.
    pub fn due(&mut self, last: Option<Instant>, now: Instant) -> Option<Duration> {
        if let Some(t) = last
            && t > self.since
        {
            (self.since, self.next) = (t, self.after);
        }
        let quiet = now.saturating_duration_since(self.since);
        if quiet < self.next {
            return None;
        }
        self.next = self.next.saturating_mul(2);
        Some(quiet)
    }
}

/// A standing extra publisher is logged once per this many log periods.
const CROWDED_EVERY: u32 = 10;

/// How often [`Guard::settle`] looks.
const POLL: Duration = Duration::from_millis(10);

impl Guard {
    /// Watches `node`'s status events (its spinner must run) for participants other than `own`
    /// that carry a node named like it. Checks run at most once per `every`.
    pub fn new(
        node: &Node,
        own: Gid,
        graph: GraphId,
        every: Duration,
        quiet_warn: Duration,
    ) -> Result<Self> {
        let name = node.fully_qualified_name();
        let Some(events) = node.status_receiver() else {
            bail!("node {name}: no spinner, so no discovery events to watch")
        };
        let seen: Seen = Arc::default();
        let (s, wanted) = (Arc::clone(&seen), name.clone());
        // The channel is bounded and its sender drops events when it is full: drain it on a
        // thread of its own. The thread ends when the node (the sender's owner) is dropped.
        std::thread::Builder::new()
            .name("graph-guard".into())
            .spawn(move || {
                while let Ok(ev) = futures::executor::block_on(events.recv()) {
                    if let NodeEvent::ParticipantEntities(p) = ev {
                        if p.gid() == own {
                            continue;
                        }
                        let mut seen = match s.lock() {
                            Ok(g) => g,
                            Err(e) => e.into_inner(),
                        };
                        // An update replaces the participant's node list: a node that left is gone.
                        if p.nodes().iter().any(|n| n.fully_qualified_name() == wanted) {
                            let graph = p.nodes().iter().find_map(|n| GraphId::from_mark(n.name()));
                            seen.insert(p.gid(), graph);
                        } else {
                            seen.remove(&p.gid());
                        }
                    }
                }
            })?;
        Ok(Self {
            name,
            graph,
            seen,
            warned: BTreeSet::new(),
            every,
            next: Instant::now(),
            extra: Throttle::new(every * CROWDED_EVERY),
            quiet: QuietSpell::new(quiet_warn, Instant::now()),
        })
    }

    fn duplicates(&self) -> Vec<(Gid, Option<GraphId>)> {
        let seen = match self.seen.lock() {
            Ok(g) => g,
            Err(e) => e.into_inner(),
        };
        seen.iter().map(|(k, v)| (*k, *v)).collect()
    }

    /// Listens for `within`; an error if another participant carries a node of our name, unless
    /// its graph started after ours (that graph refuses, this one goes on).
    pub fn settle(&mut self, within: Duration) -> Result<()> {
        let start = Instant::now();
        loop {
            for (other, graph) in self.duplicates() {
                match graph {
                    Some(g) if g > self.graph => {
                        // Said here, not again by `watch`.
                        if self.warned.insert(other) {
                            tracing::warn!(
                                "another node named {} is on the domain (participant {other:?}), of a graph started {:.1} s after this one: that graph refuses, this one goes on",
                                self.name,
                                (g.started_ns.saturating_sub(self.graph.started_ns)) as f64 / 1e9
                            );
                        }
                    }
                    _ => {
                        let domain = std::env::var("ROS_DOMAIN_ID").unwrap_or_else(|_| "0".into());
                        let first = match graph {
                            Some(g) => format!(
                                ", of a graph started {:.1} s before this one",
                                (self.graph.started_ns.saturating_sub(g.started_ns)) as f64 / 1e9
                            ),
                            None => String::new(),
                        };
                        bail!(
                            "another node named {} is already on ROS_DOMAIN_ID {} (participant {other:?}{first}): two graphs in one namespace mix their messages and corrupt each other's episodes. Give this graph its own namespace (launch_scripts/mission.sh --ns /uav2, or --ros-args -r __ns:=/uav2) or its own ROS_DOMAIN_ID",
                            self.name,
                            quoted(&domain)
                        );
                    }
                }
            }
            if start.elapsed() >= within {
                return Ok(());
            }
            std::thread::sleep(POLL.min(within.saturating_sub(start.elapsed())));
        }
    }

    /// Whether [`Self::watch`] would look now.
    pub fn due(&self) -> bool {
        Instant::now() >= self.next
    }

    /// While running: warns once per participant that brings a node of our name, and (rate
    /// limited) about every topic in `publishers` (name, matched writers) with more than one.
    /// Cheap to call every step: it looks at most once per period.
    ///
    /// With `last_step` (`Some(when the node's last step completed, if it has)`), a node that has
    /// completed no step for `graph.quiet_warn_s` says so, with its inputs' matched publishers.
    pub fn watch(&mut self, publishers: &[(&str, usize)], last_step: Option<Option<Instant>>) {
        let now = Instant::now();
        if now < self.next {
            return;
        }
        self.next = now + self.every;
        if let Some(last) = last_step
            && let Some(quiet) = self.quiet.due(last, now)
        {
            let counts: Vec<String> = publishers.iter().map(|(t, n)| format!("{t} {n}")).collect();
            let what = if last.is_some() {
                "the simulator or vehicle stopped"
            } else {
                "the simulator or vehicle has not started"
            };
            tracing::warn!(
                "no complete step for {:.0} s (matched publishers: {}): {what}, or an input is missing",
                quiet.as_secs_f64(),
                counts.join(", ")
            );
        }
        for (gid, _) in self.duplicates() {
            if self.warned.insert(gid) {
                tracing::warn!(
                    "another node named {} appeared on the domain (participant {gid:?}): a second graph without its own namespace? Its messages can mix with this graph's",
                    self.name
                );
            }
        }
        let crowded: Vec<String> = publishers
            .iter()
            .filter(|(_, n)| *n > 1)
            .map(|(t, n)| format!("{t} ({n})"))
            .collect();
        if crowded.is_empty() {
            return;
        }
        if let Some(more) = self.extra.line() {
            tracing::warn!(
                "more than one publisher on {}; the graph has one each: a foreign participant writes them (intruder, bag replay, a second graph without --ns), and without DDS Security nothing stops it{more}",
                crowded.join(", ")
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_graph_id_reads_back_from_its_mark_and_the_earlier_graph_orders_first() {
        let g = GraphId::parse("1798051731552140433_4242").unwrap();
        assert_eq!((g.started_ns, g.id), (1_798_051_731_552_140_433, 4242));
        let mark = g.mark("learner");
        assert_eq!(mark, "_sarcoach_graph_1798051731552140433_4242_learner");
        assert_eq!(GraphId::from_mark(&mark), Some(g));
        // A node name with underscores of its own.
        assert_eq!(GraphId::from_mark(&g.mark("my_node_2")), Some(g));
        for bad in ["", "12", "_12", "12_", "1a_2", "12_-3", "12 _3"] {
            assert_eq!(GraphId::parse(bad), None, "{bad:?}");
        }
        for other in [
            "learner",
            "_sarcoach_graph_",
            "_sarcoach_graph_12",
            "_sarcoach_graph_x_1_n",
        ] {
            assert_eq!(GraphId::from_mark(other), None, "{other:?}");
        }
        let later = GraphId {
            started_ns: g.started_ns + 1,
            id: 0,
        };
        let tie = GraphId {
            started_ns: g.started_ns,
            id: 4243,
        };
        assert!(g < later && g < tie && tie < later);
    }

    #[test]
    fn a_peer_has_left_only_once_seen_and_gone_for_the_whole_spell() {
        let t0 = Instant::now();
        let s = Duration::from_millis(100);
        let mut d = Departure::new(Duration::from_secs(1));
        // Never seen: no writer is not a departure.
        assert!(!d.left(0, t0));
        assert!(!d.left(0, t0 + 30 * s));
        assert!(!d.left(1, t0 + 31 * s));
        // Gone for 0.9 s, back (a writer made again), gone again: the spell restarts.
        assert!(!d.left(0, t0 + 32 * s));
        assert!(!d.left(0, t0 + 41 * s));
        assert!(!d.left(1, t0 + 42 * s));
        assert!(!d.left(0, t0 + 43 * s));
        assert!(!d.left(0, t0 + 52 * s));
        assert!(d.left(0, t0 + 53 * s));
        // Seen through a message, no writer counted yet.
        let mut e = Departure::new(Duration::ZERO);
        assert!(!e.left(0, t0));
        e.seen();
        assert!(e.left(0, t0));
    }

    #[test]
    fn a_quiet_spell_is_reported_after_1_2_4_periods_and_ends_with_a_step() {
        let t0 = Instant::now();
        let at = |s: u64| t0 + Duration::from_secs(s);
        let mut q = QuietSpell::new(Duration::from_secs(5), t0);
        assert_eq!(q.due(None, at(4)), None);
        assert_eq!(q.due(None, at(5)), Some(Duration::from_secs(5)));
        assert_eq!(q.due(None, at(9)), None);
        assert_eq!(q.due(None, at(10)), Some(Duration::from_secs(10)));
        assert_eq!(q.due(None, at(19)), None);
        assert_eq!(q.due(None, at(20)), Some(Duration::from_secs(20)));
        // A step at 21 s ends the spell; the next is reported 5 s after it.
        assert_eq!(q.due(Some(at(21)), at(25)), None);
        assert_eq!(q.due(Some(at(21)), at(26)), Some(Duration::from_secs(5)));
    }
}
