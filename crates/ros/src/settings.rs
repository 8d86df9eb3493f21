//! Parameters of a node: the shipped files (`params/*.yaml`, ROS 2 layout) merged with
//! `--params-file` files and `-p name:=value` overrides, the way ROS 2 merges them, by the
//! parameter engine of `sarcoach-config` (`sarcoach_config::tree`), then typed and checked by the
//! same loader as the in-process harness (`sarcoach_config::blocks_from_tree`). The `graph` keys of
//! `params/graph.yaml` say how the graph runs and are split off into [`Graph`].
//!
//! Files given with `--params-file` may only set keys that exist in the shipped files (an unknown
//! key is an error naming the file and the key); `-p` names a key of the node's own block or,
//! failing that, of `/**`. A node then keeps `/**` and its own block only ([`NodeParams`];
//! docs/design.md §G22): the learner loads no advisor or simulator parameter, so no copy of
//! another node's parameters can silently differ from that node's.

use crate::rosargs::RosArgs;
use anyhow::{Context, Result, anyhow, bail};
use sarcoach_config::tree::{self, Merge, SetError};
use sarcoach_config::{AdvisorSide, Blocks, LearnerSide, SimulatorSide};
use sarcoach_core::CommonParams;
use sarcoach_core::params::{Bound, Range, check_bounds, int, real};
use sarcoach_sim::RewardParams;
use serde::Deserialize;
use serde_yaml_ng::{Mapping, Value};
use std::path::{Path, PathBuf};

/// How the simulator advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// One step per command stamped with the current step (reproducible).
    Lockstep,
    /// Fixed rate with the latest command and a watchdog.
    Realtime,
}

/// Settings every node shares (`/**`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shared {
    /// Run seed.
    pub seed: u64,
    /// Episodes to run (0: until stopped).
    pub episodes: u64,
    /// Index of the first episode (its world is `world_seed(seed, first_episode)`).
    pub first_episode: u64,
    /// KeepLast depth of every subscription.
    pub history_depth: usize,
    /// Lockstep or realtime.
    pub mode: Mode,
    /// Seconds a node waits at start for a network interface with an IPv4 address.
    pub network_wait_s: f64,
    /// Attach the in-kernel ingress filter to the node's UDP sockets (docs/design.md §G8).
    pub ingress_filter: bool,
    /// Largest sample, bytes, a DATA_FRAG may claim to get past the ingress filter.
    pub max_sample_bytes: u64,
    /// At most one log line per this many seconds per kind of rejected input.
    pub log_every_s: f64,
    /// Seconds a node listens at start for another node of its name before it joins (§G11).
    pub unique_check_s: f64,
    /// Lockstep: seconds without a complete step after which a node takes the next complete step
    /// whatever its stamp (§G11).
    pub resync_after_s: f64,
    /// Range, m, of a LiDAR sector no valid ray of a vehicle's scan falls in (§G17).
    pub unobserved_range_m: f64,
    /// Realtime: how long a step waits for the vehicle's inputs of its own stamp before taking
    /// the newest ones, ms (§G20).
    pub sample_wait_ms: u64,
    /// Realtime: a vehicle input that arrived longer ago than this is stale, ms (§G20).
    pub stale_after_ms: u64,
    /// A step the transforms of `tf_static` cannot place waits this long for `tf_static` before
    /// the node reads the dynamic `tf` too, s (§G18).
    pub tf_wait_s: f64,
    /// A node that completed no step for this long says so, then after twice as long, and so on.
    pub quiet_warn_s: f64,
    /// A node whose simulator or vehicle writer (`mission` for the learner, `scan` for the mission
    /// node) has been gone for this long takes it as left and stops (§G13).
    pub left_after_s: f64,
}

impl Shared {
    /// [`Self::sample_wait_ms`] as a duration.
    pub fn sample_wait(&self) -> std::time::Duration {
        std::time::Duration::from_millis(self.sample_wait_ms)
    }

    /// [`Self::left_after_s`] as a duration.
    pub fn left_after(&self) -> std::time::Duration {
        std::time::Duration::from_secs_f64(self.left_after_s)
    }

    /// [`Self::stale_after_ms`] as a duration.
    pub fn stale_after(&self) -> std::time::Duration {
        std::time::Duration::from_millis(self.stale_after_ms)
    }
}

/// `T` from the mapping under `key`, an error naming the offending key. The graph structs flatten
/// the shared settings, and serde's flatten drops the key path from type errors; the key is then
/// the one whose value the error quotes (serde's "invalid type: string \"abc\"" form). Line
/// numbers would belong to an internal document, not to a file the user wrote, so none are given.
fn typed<T: for<'de> Deserialize<'de>>(key: &str, m: &Mapping) -> Result<T> {
    serde_yaml_ng::from_value(Value::Mapping(m.clone())).map_err(|e| {
        let msg = e.to_string();
        let msg = msg
            .rfind(" at line ")
            .map_or(msg.as_str(), |i| &msg[..i])
            .to_string();
        let quoted = |v: &Value| match v {
            Value::String(s) => Some(format!("string {s:?}")),
            Value::Bool(b) => Some(format!("boolean `{b}`")),
            Value::Number(n) if n.is_i64() || n.is_u64() => Some(format!("integer `{n}`")),
            Value::Number(n) => n.as_f64().map(|f| format!("floating point `{f}`")),
            _ => None,
        };
        let culprits: Vec<String> = m
            .iter()
            .filter(|(_, v)| quoted(v).is_some_and(|q| msg.contains(&format!("invalid type: {q}"))))
            .filter_map(|(k, _)| k.as_str().map(str::to_string))
            .collect();
        match culprits.as_slice() {
            [one] => anyhow!("{key}.{one}: {msg}"),
            _ => anyhow!("{key}: {msg}"),
        }
    })
}

/// The smallest `graph.max_sample_bytes`: the 100 × 100 map is ~10 kB; a larger world needs more.
pub const MIN_SAMPLE_BYTES: u64 = 65_536;
/// The largest: 1 MiB, a map of about 1000 × 1000 cells. One datagram may carry dozens of
/// DATA_FRAG claims, each admitted up to this size, so the bound is what keeps the filter a guard.
pub const MAX_SAMPLE_BYTES: u64 = 1 << 20;

const SECONDS: Range = Range::closed(0.0, 3600.0);
const MILLIS: Range = Range::closed(1.0, 60_000.0);

impl Shared {
    /// The interval of every numeric key of `/**`'s `graph`.
    pub fn bounds(&self) -> Vec<Bound> {
        vec![
            int(
                "graph.seed",
                self.seed,
                Range::closed(0.0, u64::MAX as f64),
                "",
            ),
            int(
                "graph.episodes",
                self.episodes,
                Range::closed(0.0, 1e9),
                "episodes",
            ),
            int(
                "graph.first_episode",
                self.first_episode,
                Range::closed(0.0, 1e12),
                "",
            ),
            int(
                "graph.history_depth",
                self.history_depth,
                Range::closed(1.0, 100_000.0),
                "samples",
            ),
            real("graph.network_wait_s", self.network_wait_s, SECONDS, "s"),
            real(
                "graph.log_every_s",
                self.log_every_s,
                Range::left_open(0.0, 3600.0),
                "s",
            ),
            real(
                "graph.unique_check_s",
                self.unique_check_s,
                Range::closed(0.0, 60.0),
                "s",
            ),
            real(
                "graph.resync_after_s",
                self.resync_after_s,
                Range::closed(0.01, 3600.0),
                "s",
            ),
            // At least half a cell, more than any airframe radius (a reading inside the airframe
            // would be a collision); beyond 1 km no LiDAR sees.
            real(
                "graph.unobserved_range_m",
                self.unobserved_range_m,
                Range::closed(0.5, 1000.0),
                "m",
            ),
            int(
                "graph.sample_wait_ms",
                self.sample_wait_ms,
                Range::closed(0.0, 10_000.0),
                "ms",
            ),
            int("graph.stale_after_ms", self.stale_after_ms, MILLIS, "ms"),
            real(
                "graph.tf_wait_s",
                self.tf_wait_s,
                Range::closed(0.0, 60.0),
                "s",
            ),
            real(
                "graph.quiet_warn_s",
                self.quiet_warn_s,
                Range::closed(0.1, 3600.0),
                "s",
            ),
            real(
                "graph.left_after_s",
                self.left_after_s,
                Range::closed(0.0, 3600.0),
                "s",
            ),
            int(
                "graph.max_sample_bytes",
                self.max_sample_bytes,
                Range::closed(MIN_SAMPLE_BYTES as f64, MAX_SAMPLE_BYTES as f64),
                "bytes",
            ),
        ]
    }
}

/// The graph settings of one node: the shared ones, checked together with its own.
pub trait GraphSettings: for<'de> Deserialize<'de> {
    /// The experiment parameters this node loads.
    type Params: NodeParams;
    /// The shared settings.
    fn shared(&self) -> &Shared;
    /// The interval of every numeric key of the node's own `graph` settings.
    fn own_bounds(&self) -> Vec<Bound> {
        Vec::new()
    }
    /// Rejects combinations of the node's own settings it cannot run with.
    fn check_own(&self) -> Result<()> {
        Ok(())
    }
    /// Rejects values the node cannot run with (an error names the key).
    fn check(&self) -> Result<()> {
        let s = self.shared();
        check_bounds(&s.bounds())?;
        check_bounds(&self.own_bounds())?;
        if s.sample_wait_ms >= s.stale_after_ms {
            bail!(
                "graph.sample_wait_ms = {} must be below graph.stale_after_ms = {}: a step would wait for inputs that are stale by then",
                s.sample_wait_ms,
                s.stale_after_ms
            );
        }
        self.check_own()
    }
}

/// The simulator's graph settings.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulatorGraph {
    /// Shared settings.
    #[serde(flatten)]
    pub shared: Shared,
    /// Realtime step rate, Hz.
    pub rate_hz: f64,
    /// Realtime watchdog, ms.
    pub watchdog_ms: u64,
    /// Lockstep republish period, ms.
    pub resend_ms: u64,
    /// Lockstep: seconds to wait for a first command.
    pub startup_timeout_s: f64,
    /// Lockstep: before step 0, also wait (up to `startup_timeout_s`) until this many readers
    /// matched `mission` — a recorder's among them, so that its bag holds step 0.
    pub min_mission_readers: u64,
    /// Where the simulated odometry frame sits in the map: x m, y m, yaw degrees (§G18).
    pub odom_in_map: Vec<f64>,
    /// Yaw of the simulated laser on the body, degrees; non-zero: scans in frame `laser` (§G18).
    pub laser_yaw_deg: f64,
    /// Realtime: stamp every message with the wall clock as it goes out (§G20).
    pub wall_stamps: bool,
}

impl GraphSettings for SimulatorGraph {
    type Params = SimulatorSide;
    fn shared(&self) -> &Shared {
        &self.shared
    }
    fn own_bounds(&self) -> Vec<Bound> {
        vec![
            real(
                "graph.rate_hz",
                self.rate_hz,
                Range::closed(0.1, 10_000.0),
                "Hz",
            ),
            // A watchdog longer than a minute is no watchdog.
            int("graph.watchdog_ms", self.watchdog_ms, MILLIS, "ms"),
            int("graph.resend_ms", self.resend_ms, MILLIS, "ms"),
            real(
                "graph.startup_timeout_s",
                self.startup_timeout_s,
                Range::left_open(0.0, 86_400.0),
                "s",
            ),
            int(
                "graph.min_mission_readers",
                self.min_mission_readers,
                Range::closed(0.0, 100.0),
                "readers",
            ),
            real(
                "graph.laser_yaw_deg",
                self.laser_yaw_deg,
                Range::right_open(0.0, 360.0),
                "deg",
            ),
        ]
    }
    fn check_own(&self) -> Result<()> {
        if self.odom_in_map.len() != 3 || !self.odom_in_map.iter().all(|v| v.is_finite()) {
            bail!(
                "graph.odom_in_map = {:?}: expected [x_m, y_m, yaw_deg], three finite numbers",
                self.odom_in_map
            );
        }
        Ok(())
    }
}

/// How the learner node executes its learner's actions (`graph.execution`, docs/design.md §L8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExecutionSetting {
    /// The method's own (eq. 10 for the H-methods, the learner's action for the others).
    Own,
    /// Eq. (10) arbitration.
    Arbitrated,
    /// The learner's own action.
    Learner,
    /// The collision-only shield.
    CollisionShield,
    /// Eq. (10) with the cap binding only π_rec and π_safe.
    CapsInShield,
}

impl ExecutionSetting {
    /// The execution, `None` for the method's own.
    pub fn execution(self) -> Option<sarcoach_learn::Execution> {
        use sarcoach_learn::Execution as E;
        match self {
            ExecutionSetting::Own => None,
            ExecutionSetting::Arbitrated => Some(E::Arbitrated),
            ExecutionSetting::Learner => Some(E::Learner),
            ExecutionSetting::CollisionShield => Some(E::CollisionShield),
            ExecutionSetting::CapsInShield => Some(E::CapsInShield),
        }
    }
}

/// The learner-controller's graph settings.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnerGraph {
    /// Shared settings.
    #[serde(flatten)]
    pub shared: Shared,
    /// Method (as `sarcoach --method`).
    pub method: sarcoach_episode::episode::Method,
    /// How its actions are executed (`own`: the method's).
    pub execution: ExecutionSetting,
    /// Exploration on.
    pub explore: bool,
    /// Online updates on.
    pub learning: bool,
    /// Checkpoint period in episodes (0: at shutdown only).
    pub save_every_episodes: u64,
}

impl GraphSettings for LearnerGraph {
    type Params = LearnerSide;
    fn shared(&self) -> &Shared {
        &self.shared
    }
    fn own_bounds(&self) -> Vec<Bound> {
        vec![int(
            "graph.save_every_episodes",
            self.save_every_episodes,
            Range::closed(0.0, 1e9),
            "episodes",
        )]
    }
}

/// The bag recorder's graph settings.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecorderGraph {
    /// Shared settings.
    #[serde(flatten)]
    pub shared: Shared,
    /// MCAP chunk size, bytes (uncompressed).
    pub chunk_bytes: u64,
    /// End the chunk and flush at least this often, s.
    pub flush_every_s: f64,
}

impl GraphSettings for RecorderGraph {
    type Params = CommonParams;
    fn shared(&self) -> &Shared {
        &self.shared
    }
    fn own_bounds(&self) -> Vec<Bound> {
        vec![
            int(
                "graph.chunk_bytes",
                self.chunk_bytes,
                Range::closed(4096.0, (1u64 << 30) as f64),
                "bytes",
            ),
            real(
                "graph.flush_every_s",
                self.flush_every_s,
                Range::closed(0.01, 3600.0),
                "s",
            ),
        ]
    }
}

/// The mission node's graph settings: the mission it judges when the vehicle is not our
/// simulator (which generates its missions itself).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionGraph {
    /// Shared settings.
    #[serde(flatten)]
    pub shared: Shared,
    /// Multi-goal or moving-target delivery.
    pub task: sarcoach_sim::Task,
    /// Delivery goals g_1..g_K in the map frame: x, y pairs, m.
    pub goals_m: Vec<f64>,
    /// Terminal destination g_f in the map frame: x, y, m.
    pub terminal_m: Vec<f64>,
    /// A scan return this close, m, counts as a collision.
    pub collision_range_m: f64,
    /// Realtime: a command older than this, ms, was not executed (the vehicle held position).
    pub watchdog_ms: u64,
}

impl GraphSettings for MissionGraph {
    type Params = MissionSide;
    fn shared(&self) -> &Shared {
        &self.shared
    }
    fn check_own(&self) -> Result<()> {
        if !self.goals_m.len().is_multiple_of(2) {
            bail!(
                "graph.goals_m has {} numbers: goals are x, y pairs",
                self.goals_m.len()
            );
        }
        if self.terminal_m.len() != 2 {
            bail!(
                "graph.terminal_m has {} numbers: the terminal is one x, y pair",
                self.terminal_m.len()
            );
        }
        for (i, v) in self.goals_m.iter().enumerate() {
            if !v.is_finite() {
                bail!("graph.goals_m[{i}] = {v}: must be finite");
            }
        }
        for (i, v) in self.terminal_m.iter().enumerate() {
            if !v.is_finite() {
                bail!("graph.terminal_m[{i}] = {v}: must be finite");
            }
        }
        if self.collision_range_m >= self.shared.unobserved_range_m {
            bail!(
                "graph.collision_range_m = {} must be below graph.unobserved_range_m = {}: a sector the vehicle does not see would count as a collision",
                self.collision_range_m,
                self.shared.unobserved_range_m
            );
        }
        Ok(())
    }
    fn own_bounds(&self) -> Vec<Bound> {
        vec![
            // A return this close counts as contact: more than nothing, less than any clearance
            // the advisor keeps.
            real(
                "graph.collision_range_m",
                self.collision_range_m,
                Range::closed(0.05, 10.0),
                "m",
            ),
            int("graph.watchdog_ms", self.watchdog_ms, MILLIS, "ms"),
        ]
    }
}

/// The advisor's graph settings: the shared ones and its markers.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdvisorGraph {
    /// Shared settings.
    #[serde(flatten)]
    pub shared: Shared,
    /// Publish `markers` (visualization_msgs/MarkerArray) beside each advice.
    pub markers: bool,
    /// Length of the advised-heading arrow and radius of the tolerated-sector fan, m.
    pub marker_arrow_m: f64,
    /// Marker line width, m.
    pub marker_line_m: f64,
    /// Height of the regime text, m.
    pub marker_text_m: f64,
}

impl AdvisorGraph {
    /// The marker sizes.
    pub fn marker_style(&self) -> crate::markers::MarkerStyle {
        crate::markers::MarkerStyle {
            arrow_m: self.marker_arrow_m,
            line_m: self.marker_line_m,
            text_m: self.marker_text_m,
        }
    }
}

impl GraphSettings for AdvisorGraph {
    type Params = AdvisorSide;
    fn shared(&self) -> &Shared {
        &self.shared
    }
    fn own_bounds(&self) -> Vec<Bound> {
        const SIZE: Range = Range::closed(0.001, 1000.0);
        vec![
            real("graph.marker_arrow_m", self.marker_arrow_m, SIZE, "m"),
            real("graph.marker_line_m", self.marker_line_m, SIZE, "m"),
            real("graph.marker_text_m", self.marker_text_m, SIZE, "m"),
        ]
    }
}

/// The experiment parameters of one node, from its merged `/**` and own blocks (the typed
/// blocks of `sarcoach-config`, and `own`: the node's own tree without `graph`).
pub trait NodeParams: Sized {
    /// This node's parameters; an error names what is missing or wrong.
    fn from_blocks(blocks: Blocks, own: &Mapping) -> Result<Self>;
}

macro_rules! side {
    ($($t:ty),*) => {$(
        impl NodeParams for $t {
            fn from_blocks(blocks: Blocks, _: &Mapping) -> Result<Self> {
                Ok(<$t>::try_from(blocks)?)
            }
        }
    )*};
}
side!(SimulatorSide, AdvisorSide, LearnerSide, CommonParams);

/// What the mission node loads: `/**` and the reward of eqs. 11–13 (its `reward` group, which
/// defaults to the simulator's: the mission node stands in for the simulator's mission half, and
/// the numbers live once; docs/design.md §G22).
#[derive(Debug, Clone, PartialEq)]
pub struct MissionSide {
    /// `/**` block.
    pub common: CommonParams,
    /// `reward` group of the node's block.
    pub reward: RewardParams,
}

impl NodeParams for MissionSide {
    fn from_blocks(blocks: Blocks, own: &Mapping) -> Result<Self> {
        let tree = match own.get("reward") {
            Some(Value::Mapping(m)) => m,
            _ => bail!(
                "the mission node has no `reward` group (it defaults to `simulator.reward` of params/simulator.yaml)"
            ),
        };
        let reward: RewardParams = typed("reward", tree)?;
        reward.validate().map_err(|e| anyhow!("reward: {e}"))?;
        Ok(MissionSide {
            common: blocks.common,
            reward,
        })
    }
}

/// Everything a node was configured with.
#[derive(Debug, Clone)]
pub struct Loaded<G: GraphSettings> {
    /// The experiment parameters this node loads (`/**` and its own block).
    pub params: G::Params,
    /// The graph settings of this node.
    pub graph: G,
    /// The merged tree of this node's block (for `ros2 param`-style declaration and the logs).
    pub node_tree: Mapping,
}

const SHIPPED: [&str; 5] = [
    "common.yaml",
    "simulator.yaml",
    "advisor.yaml",
    "learner.yaml",
    "graph.yaml",
];
const WILDCARD: &str = "/**";
const SIMULATOR: &str = "simulator";
const MISSION: &str = "mission";
/// The blocks `sarcoach-config` types (the others hold only `graph`, or the mission's `reward`).
const CONFIG_BLOCKS: [&str; 3] = [SIMULATOR, "advisor", "learner"];

/// Loads the parameters of node `node` (its block name: `simulator`, `advisor`, `learner`,
/// `mission` or `recorder`) from `dir` (the shipped files) and the ROS arguments: `/**` and the
/// node's own block, nothing of another node's.
pub fn load<G: GraphSettings>(node: &str, dir: &Path, ros: &RosArgs) -> Result<Loaded<G>> {
    let mut tree: Vec<(String, Mapping)> = Vec::new();
    let block = |tree: &mut Vec<(String, Mapping)>, name: &str| -> usize {
        match tree.iter().position(|(n, _)| n == name) {
            Some(i) => i,
            None => {
                tree.push((name.to_string(), Mapping::new()));
                tree.len() - 1
            }
        }
    };
    for f in SHIPPED {
        let path = dir.join(f);
        for (n, m) in tree::read_file(&path)? {
            let i = block(&mut tree, &n);
            tree::merge(&mut tree[i].1, m, Merge::Shipped, &path, "")?;
        }
    }
    // The mission node's reward defaults to the simulator's (§G22): its own `reward` group, which
    // `--params-file` (`mission: reward: …`) and `-p reward.KEY:=…` then set.
    if node == MISSION
        && let Some(reward) = tree
            .iter()
            .find(|(n, _)| n == SIMULATOR)
            .and_then(|(_, m)| m.get("reward"))
            .cloned()
    {
        let i = block(&mut tree, MISSION);
        tree[i].1.insert("reward".into(), reward);
    }
    for path in &ros.params_files {
        for (n, m) in tree::read_file(path)? {
            let Some(i) = tree.iter().position(|(b, _)| *b == n) else {
                bail!(
                    "{}: unknown node block `{n}` (known: {})",
                    path.display(),
                    tree.iter()
                        .map(|(b, _)| b.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            };
            tree::merge(&mut tree[i].1, m, Merge::Overlay, path, "")?;
        }
    }
    for (name, text) in &ros.params {
        let mut set = false;
        for b in [node, WILDCARD] {
            let Some(i) = tree.iter().position(|(n, _)| n == b) else {
                continue;
            };
            match tree::set(&mut tree[i].1, name, text) {
                Ok(()) => {
                    set = true;
                    break;
                }
                Err(SetError::NoKey { .. } | SetError::NotGroup(_)) => continue,
                Err(SetError::Group(_)) => {
                    bail!("-p {name}:=…: `{name}` is a group of parameters, not one")
                }
                Err(SetError::NotYaml(_)) => bail!("-p {name}:={text}: not a YAML value"),
            }
        }
        if !set {
            bail!("-p {name}:={text}: node `{node}` has no parameter `{name}`");
        }
    }
    // Split off the graph settings: `/**` first, then the node's own.
    let mut graph = Mapping::new();
    for (n, m) in tree.iter_mut() {
        // Every block loses its `graph` group; only `/**` and the node's own are kept.
        if let Some(g) = m.remove("graph")
            && (n == WILDCARD || n == node)
        {
            let Value::Mapping(g) = g else {
                bail!("`{n}.graph` is not a mapping")
            };
            tree::merge(
                &mut graph,
                g,
                Merge::Shipped,
                Path::new("params/graph.yaml"),
                "graph",
            )?;
        }
    }
    let label = std::iter::once(format!("{}/*.yaml", dir.display()))
        .chain(
            ros.params_files
                .iter()
                .map(|p| format!("--params-file {}", p.display())),
        )
        .chain(ros.params.iter().map(|(k, v)| format!("-p {k}:={v}")))
        .collect::<Vec<_>>()
        .join(", ");
    let graph: G =
        typed("graph", &graph).with_context(|| format!("graph settings of `{node}` ({label})"))?;
    graph
        .check()
        .with_context(|| format!("graph settings of `{node}` ({label})"))?;
    let node_tree = tree
        .iter()
        .find(|(n, _)| n == node)
        .map(|(_, m)| m.clone())
        .unwrap_or_default();
    // `/**` and the node's own block, if it is one `sarcoach-config` types, typed as they are.
    let typed_blocks: Vec<(String, Mapping)> = tree
        .into_iter()
        .filter(|(n, m)| {
            !m.is_empty() && (n == WILDCARD || (n == node && CONFIG_BLOCKS.contains(&node)))
        })
        .collect();
    let blocks = sarcoach_config::blocks_from_tree(
        PathBuf::from(format!("`{node}` ({label})")),
        typed_blocks,
    )?;
    let params = G::Params::from_blocks(blocks, &node_tree)
        .with_context(|| format!("parameters of `{node}` ({label})"))?;
    Ok(Loaded {
        params,
        graph,
        node_tree,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rosargs::split;

    fn shipped() -> PathBuf {
        sarcoach_config::source_dir()
    }

    fn ros(s: &str) -> RosArgs {
        split(s.split_whitespace().map(String::from)).unwrap().1
    }

    #[test]
    fn shipped_files_load_for_every_node() {
        let s: Loaded<SimulatorGraph> = load("simulator", &shipped(), &RosArgs::default()).unwrap();
        assert_eq!(s.graph.shared.mode, Mode::Lockstep);
        assert_eq!(s.params.common.lidar.num_rays, 36);
        let l: Loaded<LearnerGraph> = load("learner", &shipped(), &RosArgs::default()).unwrap();
        assert_eq!(l.graph.method, sarcoach_episode::episode::Method::Hsac);
        let e = format!(
            "{:#}",
            load::<LearnerGraph>(
                "learner",
                &shipped(),
                &ros("--ros-args -p graph.method:=hsacc")
            )
            .unwrap_err()
        );
        assert!(
            e.contains("unknown variant `hsacc`") && e.contains("advisor-only"),
            "{e}"
        );
        assert_eq!(
            (l.graph.execution, l.graph.execution.execution()),
            (ExecutionSetting::Own, None)
        );
        let x: Loaded<LearnerGraph> = load(
            "learner",
            &shipped(),
            &ros("--ros-args -p graph.execution:=collision-shield"),
        )
        .unwrap();
        assert_eq!(
            x.graph.execution.execution(),
            Some(sarcoach_learn::Execution::CollisionShield)
        );
        let e = format!(
            "{:#}",
            load::<LearnerGraph>(
                "learner",
                &shipped(),
                &ros("--ros-args -p graph.execution:=shield")
            )
            .unwrap_err()
        );
        assert!(
            e.contains("unknown variant `shield`") && e.contains("collision-shield"),
            "{e}"
        );
        assert_eq!(l.graph.shared.seed, s.graph.shared.seed);
        let _: Loaded<AdvisorGraph> = load("advisor", &shipped(), &RosArgs::default()).unwrap();
        let m: Loaded<MissionGraph> = load(
            "mission",
            &shipped(),
            &ros("--ros-args -p graph.goals_m:=[1.0,2.0,3.0,4.0] -p graph.task:=moving_target"),
        )
        .unwrap();
        assert_eq!(
            (m.graph.goals_m.len(), m.graph.task),
            (4, sarcoach_sim::Task::MovingTarget)
        );
    }

    #[test]
    fn a_mission_that_is_not_pairs_of_finite_numbers_is_refused() {
        for (arg, says) in [
            (
                "-p graph.goals_m:=[1.0,2.0,3.0]",
                "graph.goals_m has 3 numbers",
            ),
            (
                "-p graph.terminal_m:=[1.0]",
                "graph.terminal_m has 1 numbers",
            ),
            ("-p graph.goals_m:=[1.0,.nan]", "graph.goals_m[1] = NaN"),
            (
                "-p graph.collision_range_m:=-1.0",
                "graph.collision_range_m = -1",
            ),
            (
                "-p graph.collision_range_m:=0.0",
                "graph.collision_range_m = 0: must be in [0.05, 10] m",
            ),
            (
                "-p graph.collision_range_m:=3.0",
                "graph.collision_range_m = 3 must be below graph.unobserved_range_m = 2",
            ),
            ("-p graph.task:=fetch", "unknown variant `fetch`"),
        ] {
            let e = load::<MissionGraph>("mission", &shipped(), &ros(&format!("--ros-args {arg}")))
                .unwrap_err();
            assert!(format!("{e:#}").contains(says), "{arg}: {e:#}");
        }
    }

    #[test]
    fn overrides_reach_own_block_then_wildcard() {
        let s: Loaded<SimulatorGraph> = load("simulator", &shipped(), &ros("--ros-args -p world.obstacle_density:=0.3 -p uav.v_max_mps:=5.0 -p graph.mode:=realtime -p graph.seed:=7")).unwrap();
        assert_eq!(s.params.simulator.world.obstacle_density, 0.3);
        assert_eq!(s.params.common.uav.v_max_mps, 5.0);
        assert_eq!(s.graph.shared.mode, Mode::Realtime);
        assert_eq!(s.graph.shared.seed, 7);
    }

    #[test]
    fn bad_overrides_are_named() {
        let e = |a: &str| {
            load::<SimulatorGraph>("simulator", &shipped(), &ros(a))
                .unwrap_err()
                .to_string()
        };
        assert!(
            e("--ros-args -p world.obstacle_densty:=0.3")
                .contains("no parameter `world.obstacle_densty`")
        );
        assert!(e("--ros-args -p world:=0.3").contains("group of parameters"));
        let msg = format!(
            "{:#}",
            load::<SimulatorGraph>(
                "simulator",
                &shipped(),
                &ros("--ros-args -p world.obstacle_density:=0.9")
            )
            .unwrap_err()
        );
        assert!(msg.contains("obstacle_density"), "{msg}");
        let msg = format!(
            "{:#}",
            load::<SimulatorGraph>(
                "simulator",
                &shipped(),
                &ros("--ros-args -p graph.mode:=fast")
            )
            .unwrap_err()
        );
        assert!(msg.contains("mode") || msg.contains("fast"), "{msg}");
        // Values the graph cannot run with are named, whichever node reads them.
        for (arg, key) in [
            ("graph.rate_hz:=0.0", "graph.rate_hz = 0"),
            ("graph.rate_hz:=-5.0", "graph.rate_hz = -5"),
            ("graph.watchdog_ms:=0", "graph.watchdog_ms = 0"),
            ("graph.resend_ms:=0", "graph.resend_ms = 0"),
            (
                "graph.startup_timeout_s:=.nan",
                "graph.startup_timeout_s = NaN",
            ),
            ("graph.history_depth:=0", "graph.history_depth = 0"),
            ("graph.network_wait_s:=-1.0", "graph.network_wait_s = -1"),
            // Values that used to panic (Duration conversion, a zero period) or silently disable
            // the watchdog are refused with their key.
            (
                "graph.network_wait_s:=1e308",
                "graph.network_wait_s = 1e308",
            ),
            ("graph.rate_hz:=1e308", "graph.rate_hz = 1e308"),
            ("graph.rate_hz:=1e-300", "graph.rate_hz = 1e-300"),
            (
                "graph.watchdog_ms:=18446744073709551615",
                "graph.watchdog_ms = 1.8446744073709552e19",
            ),
            (
                "lidar.num_rays:=100000000",
                "lidar.num_rays = 100000000: must be in [4, 4096]",
            ),
            (
                "uav.discrete_speed_levels:=17",
                "uav.discrete_speed_levels = 17: must be in [2, 16]",
            ),
            (
                "scenario.target_speed_mps:=1e308",
                "scenario.target_speed_mps = 1e308: must be in [0, 100] m/s",
            ),
            (
                "graph.max_sample_bytes:=1000",
                "graph.max_sample_bytes = 1000",
            ),
            // A limit so large that dozens of claims in one datagram pass the filter is no limit.
            (
                "graph.max_sample_bytes:=1000000000",
                "graph.max_sample_bytes = 1000000000: must be in [65536, 1048576] bytes",
            ),
            (
                "graph.unobserved_range_m:=0.0",
                "graph.unobserved_range_m = 0: must be in [0.5, 1000] m",
            ),
            ("graph.log_every_s:=0.0", "graph.log_every_s = 0"),
        ] {
            let msg = format!(
                "{:#}",
                load::<SimulatorGraph>(
                    "simulator",
                    &shipped(),
                    &ros(&format!("--ros-args -p {arg}"))
                )
                .unwrap_err()
            );
            assert!(msg.contains(key), "{arg}: {msg}");
        }
        // A value of the wrong type names its key (serde's flatten drops the path), and no line
        // numbers of the internal merged document are given.
        for (node, arg, key) in [
            (
                "advisor",
                "graph.history_depth:=abc",
                "graph.history_depth: invalid type",
            ),
            (
                "advisor",
                "graph.ingress_filter:=1.5",
                "graph.ingress_filter: invalid type",
            ),
        ] {
            let msg = format!(
                "{:#}",
                load::<AdvisorGraph>(node, &shipped(), &ros(&format!("--ros-args -p {arg}")))
                    .unwrap_err()
            );
            assert!(
                msg.contains(key) && !msg.contains(" at line "),
                "{arg}: {msg}"
            );
        }
        let msg = format!(
            "{:#}",
            load::<SimulatorGraph>(
                "simulator",
                &shipped(),
                &ros("--ros-args -p world.obstacle_density:=abc")
            )
            .unwrap_err()
        );
        assert!(
            msg.contains("world.obstacle_density: invalid type") && !msg.contains(" at line "),
            "{msg}"
        );
        let msg = format!(
            "{:#}",
            load::<AdvisorGraph>(
                "advisor",
                &shipped(),
                &ros("--ros-args -p graph.history_depth:=0")
            )
            .unwrap_err()
        );
        assert!(
            msg.contains("graph.history_depth = 0") && msg.contains("`advisor`"),
            "{msg}"
        );
        let msg = format!(
            "{:#}",
            load::<AdvisorGraph>(
                "advisor",
                &shipped(),
                &ros("--ros-args -p graph.marker_line_m:=0.0")
            )
            .unwrap_err()
        );
        assert!(msg.contains("graph.marker_line_m = 0"), "{msg}");
        let ok: Loaded<AdvisorGraph> = load(
            "advisor",
            &shipped(),
            &ros("--ros-args -p graph.network_wait_s:=0.0"),
        )
        .unwrap();
        assert_eq!(ok.graph.shared.network_wait_s, 0.0);
    }

    #[test]
    fn params_files_merge_and_reject_unknown_keys() {
        let dir = tempfile::tempdir().unwrap();
        let good = dir.path().join("good.yaml");
        std::fs::write(
            &good,
            "simulator:\n  ros__parameters:\n    world:\n      obstacle_density: 0.1\n",
        )
        .unwrap();
        let bad = dir.path().join("bad.yaml");
        std::fs::write(
            &bad,
            "simulator:\n  ros__parameters:\n    world:\n      obstacle_densit: 0.1\n",
        )
        .unwrap();
        let s: Loaded<SimulatorGraph> = load(
            "simulator",
            &shipped(),
            &ros(&format!("--ros-args --params-file {}", good.display())),
        )
        .unwrap();
        assert_eq!(s.params.simulator.world.obstacle_density, 0.1);
        let e = load::<SimulatorGraph>(
            "simulator",
            &shipped(),
            &ros(&format!("--ros-args --params-file {}", bad.display())),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("bad.yaml") && e.contains("world.obstacle_densit"),
            "{e}"
        );
    }

    /// Each node keeps `/**` and its own block (§G22): one graph-wide file that sets every
    /// node's block reaches each node with its own values only — a simulator value no simulator
    /// can run with stops the simulator, not the advisor — and the learner has no advisor
    /// parameter to be told.
    #[test]
    fn a_node_loads_its_own_block_and_no_other() {
        let dir = tempfile::tempdir().unwrap();
        let graph = dir.path().join("graph-wide.yaml");
        std::fs::write(
            &graph,
            "simulator:\n  ros__parameters:\n    world:\n      obstacle_density: 0.9\nadvisor:\n  ros__parameters:\n    clearance:\n      r_stop_m: 1.5\nlearner:\n  ros__parameters:\n    training:\n      gamma: 0.95\n",
        )
        .unwrap();
        let args = ros(&format!("--ros-args --params-file {}", graph.display()));
        let a: Loaded<AdvisorGraph> = load("advisor", &shipped(), &args).unwrap();
        assert_eq!(a.params.advisor.clearance.r_stop_m, 1.5);
        let l: Loaded<LearnerGraph> = load("learner", &shipped(), &args).unwrap();
        assert_eq!(l.params.learner.training.gamma, 0.95);
        let e = format!(
            "{:#}",
            load::<SimulatorGraph>("simulator", &shipped(), &args).unwrap_err()
        );
        assert!(
            e.contains("world.obstacle_density = 0.9: must be in [0, 0.5]"),
            "{e}"
        );
        let e = format!(
            "{:#}",
            load::<LearnerGraph>(
                "learner",
                &shipped(),
                &ros("--ros-args -p clearance.r_stop_m:=1.5")
            )
            .unwrap_err()
        );
        assert!(
            e.contains("node `learner` has no parameter `clearance.r_stop_m`"),
            "{e}"
        );
    }

    /// The mission node's reward is its own `reward` group, defaulting to the simulator's
    /// (params/simulator.yaml), set by `-p reward.KEY:=…` or a `mission:` block; a value the
    /// reward cannot have is refused with its key.
    #[test]
    fn the_mission_node_has_its_own_reward_defaulting_to_the_simulators() {
        let s: Loaded<SimulatorGraph> = load("simulator", &shipped(), &RosArgs::default()).unwrap();
        let m: Loaded<MissionGraph> = load("mission", &shipped(), &RosArgs::default()).unwrap();
        assert_eq!(m.params.reward, s.params.simulator.reward);
        assert_eq!(m.params.common, s.params.common);
        assert!(
            m.node_tree.get("reward").is_some(),
            "`ros2 param` shows the mission's reward"
        );
        let m: Loaded<MissionGraph> = load(
            "mission",
            &shipped(),
            &ros("--ros-args -p reward.goal_reward:=60.0"),
        )
        .unwrap();
        assert_eq!(
            (m.params.reward.goal_reward, m.params.reward.mission_reward),
            (60.0, s.params.simulator.reward.mission_reward)
        );
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("vehicle.yaml");
        std::fs::write(
            &file,
            "mission:\n  ros__parameters:\n    reward:\n      collision_penalty: 150.0\n",
        )
        .unwrap();
        let m: Loaded<MissionGraph> = load(
            "mission",
            &shipped(),
            &ros(&format!("--ros-args --params-file {}", file.display())),
        )
        .unwrap();
        assert_eq!(m.params.reward.collision_penalty, 150.0);
        let e = format!(
            "{:#}",
            load::<MissionGraph>(
                "mission",
                &shipped(),
                &ros("--ros-args -p reward.goal_reward:=-1.0")
            )
            .unwrap_err()
        );
        assert!(
            e.contains("reward.goal_reward = -1: must be in [0, 1000000]"),
            "{e}"
        );
        let e = format!(
            "{:#}",
            load::<MissionGraph>(
                "mission",
                &shipped(),
                &ros("--ros-args -p world.obstacle_density:=0.3")
            )
            .unwrap_err()
        );
        assert!(
            e.contains("node `mission` has no parameter `world.obstacle_density`"),
            "{e}"
        );
    }

    /// The numeric keys of the `graph` group of block `block` in params/graph.yaml.
    fn graph_keys(block: &str) -> Vec<String> {
        let text = std::fs::read_to_string(shipped().join("graph.yaml")).unwrap();
        let doc: Mapping = serde_yaml_ng::from_str(&text).unwrap();
        let graph = &doc[block]["ros__parameters"]["graph"];
        let mut keys: Vec<String> = graph
            .as_mapping()
            .unwrap()
            .iter()
            .filter(|(_, v)| v.is_number())
            .map(|(k, _)| format!("graph.{}", k.as_str().unwrap()))
            .collect();
        keys.sort();
        keys
    }

    fn declared(bounds: &[Bound]) -> Vec<String> {
        let mut keys: Vec<String> = bounds.iter().map(|b| b.key.to_string()).collect();
        keys.sort();
        keys
    }

    /// Values just outside an interval (and, for reals, NaN) for `-p`.
    fn outside(b: &Bound) -> Vec<String> {
        b.just_outside()
            .into_iter()
            .map(|v| match v {
                v if v.is_nan() => ".nan".to_string(),
                v if b.integer => format!("{v}"),
                v => format!("{v:?}"),
            })
            .collect()
    }

    fn refuses_outside<G: GraphSettings>(node: &str, bounds: &[Bound]) -> usize {
        let mut tried = 0;
        for b in bounds {
            for v in outside(b) {
                let Err(e) = load::<G>(
                    node,
                    &shipped(),
                    &ros(&format!("--ros-args -p {}:={v}", b.key)),
                ) else {
                    panic!("{node}: {} = {v} accepted", b.key)
                };
                let e = format!("{e:#}");
                assert!(
                    e.contains(&format!("{} = ", b.key)) && e.contains("must be in"),
                    "{node}: {} = {v}: {e}",
                    b.key
                );
                tried += 1;
            }
        }
        tried
    }

    /// Every numeric key of params/graph.yaml has an interval declared beside it (and no
    /// interval is declared for a key the file lacks); a value just outside each, or NaN, is
    /// refused by the node that reads it with an error naming the key.
    #[test]
    fn every_graph_setting_has_a_declared_interval_that_is_enforced() {
        let s: Loaded<SimulatorGraph> = load("simulator", &shipped(), &RosArgs::default()).unwrap();
        assert_eq!(declared(&s.graph.shared.bounds()), graph_keys("/**"));
        assert_eq!(declared(&s.graph.own_bounds()), graph_keys("simulator"));
        let a: Loaded<AdvisorGraph> = load("advisor", &shipped(), &RosArgs::default()).unwrap();
        assert_eq!(declared(&a.graph.own_bounds()), graph_keys("advisor"));
        let l: Loaded<LearnerGraph> = load("learner", &shipped(), &RosArgs::default()).unwrap();
        assert_eq!(declared(&l.graph.own_bounds()), graph_keys("learner"));
        let m: Loaded<MissionGraph> = load("mission", &shipped(), &RosArgs::default()).unwrap();
        assert_eq!(declared(&m.graph.own_bounds()), graph_keys("mission"));
        let r: Loaded<RecorderGraph> = load("recorder", &shipped(), &RosArgs::default()).unwrap();
        assert_eq!(declared(&r.graph.own_bounds()), graph_keys("recorder"));
        let mut tried = refuses_outside::<SimulatorGraph>("simulator", &s.graph.shared.bounds());
        tried += refuses_outside::<SimulatorGraph>("simulator", &s.graph.own_bounds());
        tried += refuses_outside::<AdvisorGraph>("advisor", &a.graph.own_bounds());
        tried += refuses_outside::<LearnerGraph>("learner", &l.graph.own_bounds());
        tried += refuses_outside::<MissionGraph>("mission", &m.graph.own_bounds());
        tried += refuses_outside::<RecorderGraph>("recorder", &r.graph.own_bounds());
        assert!(tried > 50, "{tried}");
    }
}
