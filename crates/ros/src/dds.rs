//! The DDS side of a node: participant (domain from `ROS_DOMAIN_ID`, loopback only under
//! `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` or `ROS_LOCALHOST_ONLY=1`), the ros2-client node with
//! its parameters declared and its spinner on a thread, topic names resolved against the
//! namespace and remappings, the QoS profiles of the graph, and shutdown on SIGINT/SIGTERM. The
//! participant's UDP sockets get the ingress filter ([`ingress`], docs/design.md §G8).

use crate::guard::{GraphId, Guard};
use crate::ingress::{self, IngressPolicy};
use crate::logline::Throttle;
use crate::rosargs::RosArgs;
use crate::security;
use crate::settings::Shared;
use crate::sync::Counted;
use anyhow::{Context as _, Result, anyhow, bail};
use ros2_client::dds::rustdds;
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue, Publisher,
    Subscription,
};
use sarcoach_msgs::Message;
use serde_yaml_ng::{Mapping, Value};
use std::net::{IpAddr, Ipv4Addr};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

pub use ros2_client::QosProfile;

/// The QoS of sensor topics: best effort, deep KeepLast.
pub fn sensor_qos(depth: usize) -> QosProfile {
    QosProfile::subscription_default().history(ros2_client::qos::History::KeepLast { depth })
}

/// The QoS of commands, advice and mission state: reliable, deep KeepLast.
pub fn reliable_qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth })
}

/// The QoS of the map: reliable, transient local, the latest one.
pub fn latched_qos() -> QosProfile {
    QosProfile::publisher_default()
        .durability(ros2_client::qos::Durability::TransientLocal)
        .history(ros2_client::qos::History::KeepLast { depth: 1 })
}

/// The QoS of a `tf_static` reader: reliable, transient local, deep — every static broadcaster's
/// latest transforms, as tf2's static listener keeps them.
pub fn latched_reader_qos(depth: usize) -> QosProfile {
    latched_qos().history(ros2_client::qos::History::KeepLast { depth })
}

/// `Err` unless `M` is the message type the topic table gives `spec`.
fn typed<M: Message>(spec: &crate::topics::TopicSpec) -> Result<()> {
    if spec.carries::<M>() {
        Ok(())
    } else {
        Err(anyhow!(
            "topic {} carries {}, not {}",
            spec.name,
            spec.type_name(),
            M::type_name()
        ))
    }
}

/// The graph this node belongs to: `SARCOACH_GRAPH` (`<start ns since the Unix epoch>_<id>`,
/// which `mission.sh` gives every node it starts), else a graph of its own that starts now.
pub fn graph_id() -> Result<GraphId> {
    match std::env::var("SARCOACH_GRAPH") {
        Ok(s) => GraphId::parse(s.trim()).with_context(|| {
            format!(
                "SARCOACH_GRAPH={s}: expected <start ns since the Unix epoch>_<id>, both digits"
            )
        }),
        Err(_) => Ok(GraphId {
            started_ns: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos()),
            id: u64::from(std::process::id()),
        }),
    }
}

/// The DDS domain: `ROS_DOMAIN_ID` (0–232), else 0.
pub fn domain_id() -> Result<u16> {
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(s) if s.trim().is_empty() => Ok(0),
        Ok(s) => match s.trim().parse::<u16>() {
            Ok(d) if d <= 232 => Ok(d),
            _ => bail!("ROS_DOMAIN_ID={s}: expected an integer in 0..=232"),
        },
    }
}

/// Whether discovery and data must stay on this host.
pub fn localhost_only() -> Result<bool> {
    if let Ok(r) = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE") {
        return match r.trim() {
            "LOCALHOST" | "OFF" => Ok(true),
            "SUBNET" | "SYSTEM_DEFAULT" | "" => Ok(false),
            other => bail!(
                "ROS_AUTOMATIC_DISCOVERY_RANGE={other}: expected LOCALHOST, SUBNET, OFF or SYSTEM_DEFAULT"
            ),
        };
    }
    Ok(std::env::var("ROS_LOCALHOST_ONLY").is_ok_and(|v| v.trim() == "1"))
}

/// The IPv4 addresses a participant would announce now (rustdds' transport is IPv4 only; with
/// `localhost_only`, 127.0.0.1 only).
fn usable_ipv4(localhost_only: bool) -> Vec<Ipv4Addr> {
    netdev::get_interfaces()
        .iter()
        .flat_map(|i| i.ipv4.iter().map(|n| n.addr()))
        .filter(|a| !localhost_only || *a == Ipv4Addr::LOCALHOST)
        .collect()
}

/// Waits until an interface has an IPv4 address to announce (docs/design.md §G7). rustdds reads
/// the interfaces once, when the participant is made; made while none has an address (right
/// after `ip link set lo up` in a fresh namespace, or before a vehicle's network is up), the
/// participant announces no locator and is never matched by anyone, silently.
fn wait_for_ipv4(localhost_only: bool, timeout: Duration) -> Result<()> {
    let start = Instant::now();
    loop {
        let found = usable_ipv4(localhost_only);
        if !found.is_empty() {
            if start.elapsed() > NETWORK_POLL {
                tracing::info!(
                    "network up after {:.0} ms: {found:?}",
                    start.elapsed().as_secs_f64() * 1e3
                );
            }
            return Ok(());
        }
        if start.elapsed() >= timeout {
            let want = if localhost_only {
                "127.0.0.1 (localhost only)"
            } else {
                "any IPv4 address"
            };
            bail!(
                "no network interface has {want} after {:.1} s (graph.network_wait_s): a DDS participant made now would be unreachable; is the interface up (`ip link set lo up`)?",
                timeout.as_secs_f64()
            );
        }
        std::thread::sleep(NETWORK_POLL);
    }
}

/// How often [`wait_for_ipv4`] looks again.
const NETWORK_POLL: Duration = Duration::from_millis(10);

/// The RTPS default unicast user-traffic port of participant `id` in `domain` (DDSI-RTPS 2.5
/// §9.6.2.3: PB + DG·domain + d3 + PG·id with PB 7400, DG 250, PG 2, d3 11).
pub fn user_traffic_port(domain: u16, id: u16) -> u32 {
    7400 + 250 * u32::from(domain) + 11 + 2 * u32::from(id)
}

/// How many participants [`on_its_own_user_port`] makes at most.
const USER_PORT_TRIES: usize = 4;

/// A participant made by `make` that holds its own default user-traffic port.
///
/// rustdds picks the participant id by the first free discovery port, then binds the id's
/// user-traffic port, and when another process holds that one it binds an ephemeral port and
/// announces it in SPDP — yet every writer's SEDP record still announces the default port
/// (`DiscoveredWriterData::new`, rustdds 0.15.1). A remote reader then sends its ACKNACKs to
/// whoever holds the default port, so no writer of this node can repair a lost sample or hand a
/// latched one (`tf_static`, `map`) to a reader that matches after it was written: the graph
/// waits for it forever. A Fast DDS participant starting at the same instant takes that port
/// (it numbers its user port from its own participant id while its discovery port moves on),
/// and so can any process. So a participant without its default port is kept while another is
/// made (which then takes the next id), up to [`USER_PORT_TRIES`]; the extra ones are dropped.
pub fn on_its_own_user_port(
    domain: u16,
    make: impl Fn() -> Result<rustdds::DomainParticipant>,
) -> Result<rustdds::DomainParticipant> {
    let mut held = Vec::new();
    loop {
        let participant = make()?;
        let id = participant.participant_id();
        let port = user_traffic_port(domain, id);
        match holds_udp_port(port) {
            Ok(true) => return Ok(participant),
            Ok(false) if held.len() + 1 < USER_PORT_TRIES => {
                tracing::info!(
                    "another process holds UDP port {port}, the DDS user-traffic port of participant {id} in domain {domain}: rustdds would announce its writers there and no reader could ask them for a sample; making the participant again"
                );
                held.push(participant);
            }
            Ok(false) => {
                tracing::warn!(
                    "another process holds UDP port {port}, the DDS user-traffic port of participant {id} in domain {domain}, after {USER_PORT_TRIES} participants: readers on other participants cannot ask this node's writers for a lost or latched sample"
                );
                return Ok(participant);
            }
            Err(e) => {
                tracing::debug!("cannot tell which process holds UDP port {port}: {e:#}");
                return Ok(participant);
            }
        }
    }
}

/// Whether one of this process's sockets is bound to UDP port `port` (IPv4): its sockets'
/// inodes against `/proc/net/udp`.
fn holds_udp_port(port: u32) -> Result<bool> {
    if port > u32::from(u16::MAX) {
        bail!("{port} is beyond the UDP port range");
    }
    let text = std::fs::read_to_string("/proc/net/udp").context("reading /proc/net/udp")?;
    let bound: Vec<u64> = ingress::parse_proc_udp(&text)
        .into_iter()
        .filter(|(_, p, _)| u32::from(*p) == port)
        .map(|(inode, _, _)| inode)
        .collect();
    if bound.is_empty() {
        return Ok(false);
    }
    Ok(ingress::own_sockets()?
        .iter()
        .any(|(_, inode)| bound.contains(inode)))
}

/// Set by SIGINT/SIGTERM.
///
/// A node started with [`STOP_WITH_ENV`] set to its launcher's process id also stops when that
/// process dies, even by SIGKILL: the kernel sends it SIGTERM then (`PR_SET_PDEATHSIG`); a node
/// whose launcher is already gone stops at once.
pub fn shutdown_flag() -> Result<Arc<AtomicBool>> {
    let flag = sarcoach_episode::stop_on_signal()?;
    if let Some(v) = std::env::var_os(STOP_WITH_ENV) {
        let launcher: i32 = v
            .to_str()
            .and_then(|s| s.parse().ok())
            .filter(|p| *p > 0)
            .ok_or_else(|| anyhow!("{STOP_WITH_ENV}={v:?}: not a process id"))?;
        rustix::process::set_parent_process_death_signal(Some(rustix::process::Signal::TERM))
            .context("asking to stop with the launcher (prctl PR_SET_PDEATHSIG)")?;
        // The launcher may have died before the request: then the signal never comes.
        if rustix::process::getppid().map(|p| p.as_raw_nonzero().get()) != Some(launcher) {
            tracing::warn!("the launcher (process {launcher}) is gone: stopping");
            flag.store(true, Ordering::SeqCst);
        }
    }
    Ok(flag)
}

/// The environment variable by which a launcher (`launch_scripts/mission.sh`) asks the nodes it
/// starts to stop when it dies: its process id.
pub const STOP_WITH_ENV: &str = "SARCOACH_STOP_WITH";

fn flatten(prefix: &str, m: &Mapping, out: &mut Vec<(String, ParameterValue)>) {
    for (k, v) in m {
        let Some(k) = k.as_str() else { continue };
        let name = if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        };
        let value = match v {
            Value::Mapping(m) => {
                flatten(&name, m, out);
                continue;
            }
            Value::Bool(b) => ParameterValue::Boolean(*b),
            Value::Number(n) if n.is_i64() || n.is_u64() => {
                ParameterValue::Integer(n.as_i64().unwrap_or(i64::MAX))
            }
            Value::Number(n) => ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)),
            Value::String(s) => ParameterValue::String(s.clone()),
            other => ParameterValue::String(
                serde_yaml_ng::to_string(other)
                    .unwrap_or_default()
                    .trim()
                    .to_string(),
            ),
        };
        out.push((name, value));
    }
}

/// A parameter validator that accepts every value until `started`, then refuses every change
/// with the reason `ros2 param set` prints.
/// A parameter validator, as ros2-client takes it.
type Validator = Box<
    dyn Fn(&str, &ParameterValue) -> ros2_client::parameters::SetParametersResult + Send + Sync,
>;

fn read_only(started: Arc<AtomicBool>) -> Validator {
    Box::new(move |name: &str, _value: &ParameterValue| {
        if started.load(Ordering::SeqCst) {
            Err(format!(
                "sarcoach nodes read their parameters once, at start: `{name}` stays as it is; restart the node with --ros-args -p {name}:=VALUE"
            ))
        } else {
            Ok(())
        }
    })
}

/// A running ROS 2 node.
pub struct RosNode {
    /// The ros2-client node (drop before the context).
    pub node: Node,
    /// The hidden node that names the graph (`guard::GraphId`).
    mark: Node,
    context: Context,
    ros: RosArgs,
    spinner: Option<std::thread::JoinHandle<()>>,
    guard: Guard,
    enclave: Option<security::Enclave>,
    log_every: Duration,
}

/// A publisher that no reader can hold back for long (docs/design.md §G13).
///
/// rustdds 0.15.1 lets a reliable writer hold at most 8,192 samples that some matched reliable
/// reader has not acknowledged, then blocks every write (`WouldBlock` after the QoS's
/// `max_blocking_time`) — also for KEEP_LAST, where DDS replaces the oldest sample instead — until
/// that reader acknowledges or its participant's lease expires. A reader killed without leaving
/// would hold a lockstep graph still for its whole announced lease. So when a write finds the
/// window full, [`RosNode::publish`] makes a new writer on the same topic with the same QoS, drops
/// the old one and sends the sample on the new one: the live readers match it and the lockstep resend
/// recovers what they missed meanwhile; the dead one costs a remake per 8,192 samples until its
/// lease expires.
pub struct Writer<M: Message> {
    publisher: Option<Publisher<M>>,
    topic: String,
    qos: QosProfile,
    remade: u64,
    stalled: Throttle,
    failed: Throttle,
}

impl<M: Message> Writer<M> {
    /// Readers matched on the topic (0 while the writer is being made again).
    pub fn readers(&self, node: &RosNode) -> usize {
        self.publisher
            .as_ref()
            .map_or(0, |p| p.get_subscription_count(&node.node))
    }

    /// How many times a full send window made the writer again.
    pub fn remade(&self) -> u64 {
        self.remade
    }
}

impl RosNode {
    /// Creates the participant and the node `default_name` (or `-r __node:=`), declares the
    /// parameters of `tree` (dotted names, as `ros2 param list` would show them) and starts its
    /// spinner.
    pub fn start(
        default_name: &str,
        ros: &RosArgs,
        tree: &Mapping,
        shared: &Shared,
    ) -> Result<Self> {
        let domain = domain_id()?;
        let local = localhost_only()?;
        wait_for_ipv4(local, Duration::from_secs_f64(shared.network_wait_s))?;
        let enclave = security::enclave(ros, |k| std::env::var(k).ok())?;
        let make = || {
            let mut builder = rustdds::DomainParticipantBuilder::new(domain);
            if local {
                builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
            }
            if let Some(e) = &enclave {
                builder = builder.builtin_security(security::config(e));
            }
            builder.build().map_err(|e| match &enclave {
                Some(en) => anyhow!("creating the DDS participant on domain {domain} with DDS Security, enclave {} ({}): {e:?}", en.name, en.dir.display()),
                None => anyhow!("creating the DDS participant on domain {domain}: {e:?}"),
            })
        };
        let participant = on_its_own_user_port(domain, make)?;
        if let Some(e) = &enclave {
            tracing::info!("DDS Security on: enclave {} ({})", e.name, e.dir.display());
        }
        if shared.ingress_filter {
            // The participant has made all its sockets; filter them before any node traffic.
            let policy = IngressPolicy {
                loopback_only: local,
                max_sample_bytes: u32::try_from(shared.max_sample_bytes).unwrap_or(u32::MAX),
            };
            // The kernel charges the program to each socket's option memory (net.core.optmem_max:
            // 128 KiB on recent kernels, 20 KiB on older ones, too little): without it the node
            // runs, unprotected, and says so.
            let attached = ingress::attach_to_process(&policy);
            match &attached {
                Ok(a) if a.walk == ingress::MAX_SUBMESSAGES => {
                    tracing::debug!("ingress filter on {} UDP sockets: {policy:?}", a.sockets)
                }
                Ok(a) if a.fails_closed => tracing::info!(
                    "ingress filter on {} UDP sockets, walking {} submessages (net.core.optmem_max too small for {}): longer messages are dropped",
                    a.sockets,
                    a.walk,
                    ingress::MAX_SUBMESSAGES
                ),
                Ok(a) => tracing::warn!(
                    "ingress filter on {} UDP sockets reduced to a walk of {} submessages by net.core.optmem_max: a message with more is let through unchecked beyond them, so a forged DATA_FRAG placed after them reaches rustdds; raise net.core.optmem_max (131072) for the full filter (docs/design.md §G8)",
                    a.sockets,
                    a.walk
                ),
                Err(e) => tracing::warn!(
                    "graph.ingress_filter: not attached ({e:#}); this node is open to forged DDS fragments (docs/design.md §G8; raise net.core.optmem_max)"
                ),
            }
            if let Ok(a) = &attached {
                watch_drops(
                    a.inodes.clone(),
                    Duration::from_secs_f64(shared.log_every_s),
                    shared.max_sample_bytes,
                );
            }
        }
        let context = Context::from_domain_participant(participant)
            .map_err(|e| anyhow!("creating the ROS 2 context: {e:?}"))?;
        let ns = ros.namespace.clone().unwrap_or_else(|| "/".into());
        let name = ros
            .node_name
            .clone()
            .unwrap_or_else(|| default_name.to_string());
        let node_name =
            NodeName::new(&ns, &name).map_err(|e| anyhow!("node name {ns} {name}: {e:?}"))?;
        let mut params = Vec::new();
        flatten("", tree, &mut params);
        // Parameters are read once, at start: `ros2 param set` gets a refusal that
        // says so, not "successful" and no effect. ros2-client validates the declared values
        // when it makes the node, so the refusal starts once the node exists.
        let started = Arc::new(AtomicBool::new(false));
        let mut options = NodeOptions::new()
            .enable_rosout(false)
            .start_parameter_services(true)
            .parameter_validator(read_only(Arc::clone(&started)));
        for (k, v) in params {
            options = options.declare_parameter(&k, v);
        }
        // The hidden node naming this node's graph comes first, so that every announcement of the
        // node carries its graph (docs/design.md §G11).
        let graph = graph_id()?;
        let mark_name = NodeName::new(&ns, &graph.mark(&name))
            .map_err(|e| anyhow!("graph mark of node {name}: {e:?}"))?;
        let mark = context
            .new_node(
                mark_name,
                NodeOptions::new()
                    .enable_rosout(false)
                    .start_parameter_services(false),
            )
            .map_err(|e| anyhow!("creating the graph mark of node {name}: {e:?}"))?;
        let mut node = context
            .new_node(node_name, options)
            .map_err(|e| anyhow!("creating node {name}: {e:?}"))?;
        started.store(true, Ordering::SeqCst);
        let spinner = node
            .spinner()
            .map_err(|e| anyhow!("starting the spinner of {name}: {e:?}"))?;
        let handle = std::thread::Builder::new()
            .name("ros-spinner".into())
            .spawn(move || {
                if let Err(e) = futures::executor::block_on(spinner.spin()) {
                    tracing::warn!("spinner stopped: {e:?}");
                }
            })
            .context("spawning the spinner thread")?;
        // Before any publisher or subscription: refuse to join a graph that has our name already.
        let own = context.participant_entities_info().gid();
        let mut guard = Guard::new(
            &node,
            own,
            graph,
            Duration::from_secs_f64(shared.log_every_s),
            Duration::from_secs_f64(shared.quiet_warn_s),
        )?;
        guard.settle(Duration::from_secs_f64(shared.unique_check_s))?;
        Ok(Self {
            node,
            mark,
            context,
            ros: ros.clone(),
            spinner: Some(handle),
            guard,
            enclave,
            log_every: Duration::from_secs_f64(shared.log_every_s),
        })
    }

    /// [`Guard::watch`]: duplicates of this node, and extra publishers on `inputs` (topics as the
    /// node named them, with their subscriptions). Cheap: it counts at most once per
    /// `graph.log_every_s`.
    ///
    /// `last_step`: for a node that waits for steps, when its last one completed (`Some(None)`:
    /// none yet), so that a long wait is logged.
    pub fn watch(&mut self, inputs: &[(&str, &dyn Counted)], last_step: Option<Option<Instant>>) {
        if !self.guard.due() {
            return;
        }
        let mut counts: Vec<(String, usize)> = inputs
            .iter()
            .map(|(t, s)| (self.topic_name(t), s.publishers(&self.node)))
            .collect();
        // Several writers of one participant are one publisher (a writer made again, while the
        // old one is still counted); the graph has one participant per topic.
        if counts.iter().any(|(_, n)| *n > 1) {
            let writers = self.context.domain_participant().discovered_writers();
            for (t, n) in counts.iter_mut().filter(|(_, n)| *n > 1) {
                let dds = format!("rt{t}");
                let participants: std::collections::BTreeSet<_> = writers
                    .iter()
                    .filter(|w| w.publication_topic_data.topic_name == dds)
                    .map(|w| w.writer_proxy.remote_writer_guid.prefix)
                    .collect();
                *n = (*n).min(participants.len().max(1));
            }
        }
        let named: Vec<(&str, usize)> = counts.iter().map(|(t, n)| (t.as_str(), *n)).collect();
        self.guard.watch(&named, last_step);
    }

    /// Under DDS Security, which enclave's permissions refused an entity.
    fn enclave_hint(&self) -> String {
        match &self.enclave {
            Some(e) => format!(
                " (DDS Security: the permissions of enclave {} in {})",
                e.name,
                e.dir.join("permissions.xml").display()
            ),
            None => String::new(),
        }
    }

    /// The absolute name of `topic` after namespacing and remapping.
    pub fn topic_name(&self, topic: &str) -> String {
        self.ros.resolve_topic(topic)
    }

    fn topic<M: Message>(&mut self, topic: &str, qos: &QosProfile) -> Result<rustdds::Topic> {
        let full = self.topic_name(topic);
        let name = Name::parse(&full).map_err(|e| anyhow!("topic {full}: {e:?}"))?;
        self.node
            .create_topic(&name, MessageTypeName::new(M::PACKAGE, M::NAME), qos)
            .map_err(|e| anyhow!("creating topic {full}: {e:?}"))
    }

    /// A publisher of the graph's topic `spec` with the QoS the table offers (`depth` deep where
    /// it keeps a history); an error if `M` is not the table's type for it.
    pub fn publisher_for<M: Message>(
        &mut self,
        spec: &crate::topics::TopicSpec,
        depth: usize,
    ) -> Result<Writer<M>> {
        typed::<M>(spec)?;
        self.publisher(spec.name, spec.offered_qos(depth))
    }

    /// A reader of the graph's topic `spec` with the table's reader QoS; an error if `M` is not
    /// the table's type for it.
    pub fn subscription_for<M: Message + 'static>(
        &mut self,
        spec: &crate::topics::TopicSpec,
        depth: usize,
    ) -> Result<Subscription<M>> {
        typed::<M>(spec)?;
        self.subscription(spec.name, spec.reader_qos(depth))
    }

    /// A publisher of `M` on `topic`, sent through [`RosNode::publish`].
    pub fn publisher<M: Message>(&mut self, topic: &str, qos: QosProfile) -> Result<Writer<M>> {
        let publisher = Some(self.make_publisher(topic, qos.clone())?);
        Ok(Writer {
            publisher,
            topic: topic.to_string(),
            qos,
            remade: 0,
            stalled: Throttle::new(self.log_every),
            failed: Throttle::new(self.log_every),
        })
    }

    /// Publishes `m` on `w`, logging (not failing on) an error: a lost message is republished
    /// or superseded. A full reliable send window makes the writer again ([`Writer`]).
    pub fn publish<M: Message>(&mut self, w: &mut Writer<M>, m: M) {
        let m = match &w.publisher {
            Some(p) => match p.publish(m) {
                Ok(()) => return,
                Err(ros2_client::WriteError::WouldBlock { data }) => {
                    if let Some(n) = w.stalled.pass(Instant::now()) {
                        tracing::warn!(
                            "publishing {}: a matched reliable reader has acknowledged none of the writer's last 8192 samples (a reader that died without leaving, or one that cannot keep up); making the writer again, which drops them (made again {} times so far{})",
                            self.topic_name(&w.topic),
                            w.remade + 1,
                            if n > 0 {
                                format!(", {n} since the last line")
                            } else {
                                String::new()
                            }
                        );
                    }
                    data
                }
                Err(e) => {
                    if let Some(n) = w.failed.pass(Instant::now()) {
                        tracing::warn!(
                            "publishing {}: {e}{}",
                            self.topic_name(&w.topic),
                            if n > 0 {
                                format!(" ({n} more since the last line)")
                            } else {
                                String::new()
                            }
                        );
                    }
                    return;
                }
            },
            None => m,
        };
        // The new writer comes before the old one goes: the SEDP announcements of one participant
        // arrive in order, so a reader never counts no publisher on the topic (the learner takes
        // that for a simulator that left).
        match self.make_publisher::<M>(&w.topic, w.qos.clone()) {
            Ok(p) => {
                w.remade += 1;
                drop(w.publisher.replace(p));
                if let Some(p) = &w.publisher
                    && let Err(e) = p.publish(m)
                {
                    tracing::warn!(
                        "publishing {} on its new writer: {e}",
                        self.topic_name(&w.topic)
                    );
                }
            }
            Err(e) => {
                // The sample is lost; the next publish tries again.
                if w.failed.pass(Instant::now()).is_some() {
                    tracing::warn!("{e:#}");
                }
            }
        }
    }

    fn make_publisher<M: Message>(&mut self, topic: &str, qos: QosProfile) -> Result<Publisher<M>> {
        let t = self.topic::<M>(topic, &qos)?;
        self.node.create_publisher(&t, Some(qos)).map_err(|e| {
            anyhow!(
                "publisher on {}: {e:?}{}",
                self.topic_name(topic),
                self.enclave_hint()
            )
        })
    }

    /// A subscription to `M` on `topic`.
    pub fn subscription<M: Message + 'static>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<Subscription<M>> {
        let t = self.topic::<M>(topic, &qos)?;
        self.node.create_subscription(&t, Some(qos)).map_err(|e| {
            anyhow!(
                "subscription to {}: {e:?}{}",
                self.topic_name(topic),
                self.enclave_hint()
            )
        })
    }

    /// Stops the spinner, then drops the node, then the context (the order ROS 2 peers need to
    /// see the node leave at once). Publishers and subscriptions must be dropped before.
    pub fn shutdown(mut self) {
        self.node.stop_spinner();
        if let Some(h) = self.spinner.take() {
            let _ = h.join();
        }
        let RosNode {
            node,
            mark,
            context,
            ..
        } = self;
        drop(node);
        drop(mark);
        drop(context);
    }
}

/// Logs, at most once per `every`, the datagrams the kernel dropped on the filtered sockets
/// `inodes` (the ingress filter cannot log; the kernel counts its drops per socket).
fn watch_drops(inodes: Vec<u64>, every: Duration, max_sample_bytes: u64) {
    let mut watch = ingress::DropWatch::new(inodes);
    let spawned = std::thread::Builder::new().name("ingress-drops".into()).spawn(move || {
        loop {
            std::thread::sleep(every);
            for d in watch.poll() {
                tracing::warn!(
                    "UDP port {}: the kernel dropped {} datagrams in the last {:.1} s: refused by the ingress filter (not RTPS, a foreign source under LOCALHOST, or a DATA_FRAG claiming more than graph.max_sample_bytes = {max_sample_bytes} bytes, e.g. a LaserScan of more than ~{} rays with intensities, ~{} without) or arriving at a full receive buffer (docs/design.md §G8)",
                    d.port,
                    d.datagrams,
                    every.as_secs_f64(),
                    max_sample_bytes / 8,
                    max_sample_bytes / 4
                );
            }
        }
    });
    if let Err(e) = spawned {
        tracing::warn!("not watching the ingress filter's drops: {e}");
    }
}

/// Logs to stderr; `RUST_LOG` overrides the default filter (which hides rustdds's loopback-only
/// warnings, docs/platform-facts.md).
pub fn init_logging(level: Option<&str>) {
    let default = format!(
        "{},rustdds=error,ros2_client=error",
        level.unwrap_or("info")
    );
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    // Colours only on a terminal (and not under NO_COLOR): a log file gets no escape sequences.
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr())
        && std::env::var_os("NO_COLOR").is_none();
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_ansi(ansi)
        .try_init();
}

/// Whether shutdown was requested.
pub fn stopping(flag: &AtomicBool) -> bool {
    flag.load(Ordering::SeqCst)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// The default ports as the RTPS specification's table lists them for domain 0 (7411, 7413)
    /// and as rustdds and Fast DDS bound them in domain 54 (participants 0 and 1).
    #[test]
    fn user_traffic_ports_follow_the_rtps_mapping() {
        assert_eq!(user_traffic_port(0, 0), 7411);
        assert_eq!(user_traffic_port(0, 1), 7413);
        assert_eq!(user_traffic_port(54, 0), 20911);
        assert_eq!(user_traffic_port(54, 1), 20913);
    }

    #[test]
    fn a_bound_socket_is_found_among_the_process_s_own_and_a_closed_one_is_not() {
        let s = std::net::UdpSocket::bind("0.0.0.0:0").unwrap();
        let port = u32::from(s.local_addr().unwrap().port());
        assert!(holds_udp_port(port).unwrap());
        drop(s);
        assert!(!holds_udp_port(port).unwrap());
        assert!(holds_udp_port(70000).is_err());
    }

    #[test]
    fn parameters_are_accepted_while_the_node_is_made_and_refused_after() {
        let started = Arc::new(AtomicBool::new(false));
        let v = read_only(Arc::clone(&started));
        assert!(
            v("graph.seed", &ParameterValue::Integer(3)).is_ok(),
            "the declared values pass at creation"
        );
        started.store(true, Ordering::SeqCst);
        let e = v("clearance.r_stop_m", &ParameterValue::Double(1.5)).unwrap_err();
        assert!(
            e.contains("`clearance.r_stop_m`") && e.contains("-p clearance.r_stop_m:=VALUE"),
            "{e}"
        );
    }
}
