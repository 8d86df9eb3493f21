//! The graph's topics in one table: name, message type, the QoS its publishers offer, which
//! nodes publish it and which read it. The node binaries make their publishers and readers from
//! it ([`crate::dds::RosNode::publisher_for`], which refuses a message type other than the
//! table's), the recorder records what it lists with the QoS it names, and tests hold the
//! README's topic tables, `launch_scripts/keystore.sh`'s permissions and the viz configs to it.

use crate::dds::{QosProfile, latched_qos, latched_reader_qos, reliable_qos, sensor_qos};
use sarcoach_msgs::{self as msg, Message};

/// What a topic's publishers offer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Offer {
    /// Best effort, a deep KeepLast: sensor data (a late sample is worth less than the next).
    BestEffort,
    /// Reliable, a deep KeepLast: per-step state and commands.
    Reliable,
    /// Reliable, transient local, the latest sample: what a late joiner needs (map, markers,
    /// static transforms).
    Latched,
}

impl Offer {
    /// The words the README's topic table uses for it.
    pub fn words(self) -> &'static str {
        match self {
            Offer::BestEffort => "best effort",
            Offer::Reliable => "reliable",
            Offer::Latched => "reliable, transient local",
        }
    }
}

/// The graph's nodes that publish or read its topics (the recorder reads any of them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `sarcoach-simulator`.
    Simulator,
    /// `sarcoach-advisor`.
    Advisor,
    /// `sarcoach-learner`.
    Learner,
    /// `sarcoach-mission` (the episode judge beside a vehicle that is not our simulator).
    Mission,
}

impl Role {
    /// Every role, in the README's order.
    pub const ALL: [Role; 4] = [Role::Simulator, Role::Advisor, Role::Learner, Role::Mission];

    /// Its name (the binary is `sarcoach-<name>`, the security enclave `/sarcoach/<name>`).
    pub fn name(self) -> &'static str {
        match self {
            Role::Simulator => "simulator",
            Role::Advisor => "advisor",
            Role::Learner => "learner",
            Role::Mission => "mission",
        }
    }
}

/// One topic of the graph.
#[derive(Debug, Clone, Copy)]
pub struct TopicSpec {
    /// Its name, relative (namespacing and remapping apply).
    pub name: &'static str,
    /// Its message type: package and name (`sensor_msgs`, `LaserScan`).
    pub package: &'static str,
    /// See `package`.
    pub message: &'static str,
    /// The message definition (field lines).
    pub definition: &'static str,
    /// What its publishers offer.
    pub offer: Offer,
    /// Who publishes it.
    pub publishers: &'static [Role],
    /// Who reads it.
    pub readers: &'static [Role],
}

impl TopicSpec {
    const fn of<M: Message>(
        name: &'static str,
        offer: Offer,
        publishers: &'static [Role],
        readers: &'static [Role],
    ) -> Self {
        TopicSpec {
            name,
            package: M::PACKAGE,
            message: M::NAME,
            definition: M::DEFINITION,
            offer,
            publishers,
            readers,
        }
    }

    /// `package/msg/Name`, as ROS 2 names the type.
    pub fn type_name(&self) -> String {
        format!("{}/msg/{}", self.package, self.message)
    }

    /// Whether `M` is this topic's message type.
    pub fn carries<M: Message>(&self) -> bool {
        M::PACKAGE == self.package && M::NAME == self.message
    }

    /// The QoS its publishers offer, with `depth` for the KeepLast history of the per-step ones.
    pub fn offered_qos(&self, depth: usize) -> QosProfile {
        match self.offer {
            Offer::BestEffort => sensor_qos(depth),
            Offer::Reliable => reliable_qos(depth),
            Offer::Latched => latched_qos(),
        }
    }

    /// The QoS a reader asks for: what is offered, a latched topic's history `depth` deep (every
    /// publisher's latest sample, as tf2's static listener keeps them).
    pub fn reader_qos(&self, depth: usize) -> QosProfile {
        match self.offer {
            Offer::Latched => latched_reader_qos(depth),
            _ => self.offered_qos(depth),
        }
    }
}

use Role::{Advisor, Learner, Mission, Simulator};

/// `scan`: the LiDAR.
pub const SCAN: TopicSpec = TopicSpec::of::<msg::LaserScan>(
    "scan",
    Offer::BestEffort,
    &[Simulator],
    &[Advisor, Learner, Mission],
);
/// `odom`: pose and forward speed.
pub const ODOM: TopicSpec = TopicSpec::of::<msg::Odometry>(
    "odom",
    Offer::BestEffort,
    &[Simulator],
    &[Advisor, Learner, Mission],
);
/// `battery`: the paper's b as `percentage`.
pub const BATTERY: TopicSpec = TopicSpec::of::<msg::BatteryState>(
    "battery",
    Offer::BestEffort,
    &[Simulator],
    &[Advisor, Learner, Mission],
);
/// `target`: the moving target.
pub const TARGET: TopicSpec =
    TopicSpec::of::<msg::PointStamped>("target", Offer::BestEffort, &[Simulator], &[Mission]);
/// `mission`: the episode's state and the step's reward and end.
pub const MISSION: TopicSpec = TopicSpec::of::<msg::MissionState>(
    "mission",
    Offer::Reliable,
    &[Simulator, Mission],
    &[Advisor, Learner],
);
/// `map`: the occupancy grid, once per world.
pub const MAP: TopicSpec =
    TopicSpec::of::<msg::OccupancyGrid>("map", Offer::Latched, &[Simulator], &[]);
/// `tf`: `odom` → `base_link` every step.
pub const TF: TopicSpec = TopicSpec::of::<msg::TFMessage>(
    "tf",
    Offer::Reliable,
    &[Simulator],
    &[Advisor, Learner, Mission],
);
/// `tf_static`: `map` → `odom` and `base_link` → `laser`, once.
pub const TF_STATIC: TopicSpec = TopicSpec::of::<msg::TFMessage>(
    "tf_static",
    Offer::Latched,
    &[Simulator],
    &[Advisor, Learner, Mission],
);
/// `advice`: the advisor's output.
pub const ADVICE: TopicSpec =
    TopicSpec::of::<msg::Advice>("advice", Offer::Reliable, &[Advisor], &[Learner]);
/// `markers`: the step drawn for RViz / Foxglove.
pub const MARKERS: TopicSpec =
    TopicSpec::of::<msg::MarkerArray>("markers", Offer::Latched, &[Advisor], &[]);
/// `cmd_vel`: the learner's command.
pub const CMD_VEL: TopicSpec = TopicSpec::of::<msg::TwistStamped>(
    "cmd_vel",
    Offer::Reliable,
    &[Learner],
    &[Simulator, Mission],
);

/// Every topic of the graph, in the README's order.
pub const TOPICS: [TopicSpec; 11] = [
    SCAN, ODOM, BATTERY, TARGET, MISSION, MAP, TF, TF_STATIC, ADVICE, MARKERS, CMD_VEL,
];

/// The topic named `name`, if the graph has one.
pub fn topic(name: &str) -> Option<&'static TopicSpec> {
    TOPICS.iter().find(|t| t.name == name)
}

/// What `role` publishes, in table order.
pub fn published_by(role: Role) -> Vec<&'static str> {
    TOPICS
        .iter()
        .filter(|t| t.publishers.contains(&role))
        .map(|t| t.name)
        .collect()
}

/// What `role` reads, in table order.
pub fn read_by(role: Role) -> Vec<&'static str> {
    TOPICS
        .iter()
        .filter(|t| t.readers.contains(&role))
        .map(|t| t.name)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    fn repo(file: &str) -> String {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(file);
        std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
    }

    /// The backquoted words of a markdown cell.
    fn quoted(cell: &str) -> BTreeSet<String> {
        cell.split('`')
            .skip(1)
            .step_by(2)
            .map(str::to_string)
            .collect()
    }

    fn set(v: &[&str]) -> BTreeSet<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn names_are_unique_and_every_node_has_its_topics() {
        let names: BTreeSet<_> = TOPICS.iter().map(|t| t.name).collect();
        assert_eq!(names.len(), TOPICS.len());
        for t in &TOPICS {
            assert!(!t.publishers.is_empty(), "{}: nobody publishes it", t.name);
        }
        // Only the learner commands the vehicle.
        assert_eq!(CMD_VEL.publishers, &[Role::Learner]);
        assert!(SCAN.carries::<msg::LaserScan>() && !SCAN.carries::<msg::Odometry>());
        assert_eq!(TF.type_name(), "tf2_msgs/msg/TFMessage");
    }

    #[test]
    fn the_readme_topic_tables_are_the_table() {
        let readme = repo("README.md");
        // | `scan` | sensor_msgs/LaserScan | best effort | … (the tf row names two topics).
        let mut seen = BTreeSet::new();
        let rows = readme
            .lines()
            .skip_while(|l| !l.starts_with("| topic | type | QoS |"))
            .skip(2)
            .take_while(|l| l.starts_with("| `"));
        for line in rows {
            let cells: Vec<&str> = line.split(" | ").collect();
            let names = quoted(cells[0]);
            for name in &names {
                let t = topic(name).unwrap_or_else(|| panic!("README row {line}: no topic {name}"));
                assert_eq!(cells[1], format!("{}/{}", t.package, t.message), "{line}");
                let qos = cells[2];
                let words = if names.len() == 1 {
                    qos.to_string()
                } else {
                    // "reliable; `tf_static` transient local"
                    match qos.split_once(';') {
                        Some((first, rest)) if rest.contains(&format!("`{name}`")) => {
                            format!("{first}, transient local")
                        }
                        Some((first, _)) => first.to_string(),
                        None => qos.to_string(),
                    }
                };
                assert_eq!(
                    words.trim(),
                    t.offer.words(),
                    "README row for {name}: {line}"
                );
                seen.insert(name.clone());
            }
        }
        assert_eq!(seen, TOPICS.iter().map(|t| t.name.to_string()).collect());
        // | `sarcoach-simulator` | reads | publishes |
        for role in Role::ALL {
            let row = readme
                .lines()
                .find(|l| l.starts_with(&format!("| `sarcoach-{}` |", role.name())))
                .unwrap_or_else(|| panic!("no README row for sarcoach-{}", role.name()));
            let cells: Vec<&str> = row.split(" | ").collect();
            assert_eq!(quoted(cells[1]), set(&read_by(role)), "reads: {row}");
            assert_eq!(
                quoted(cells[2]),
                set(&published_by(role)),
                "publishes: {row}"
            );
        }
    }

    #[test]
    fn the_keystore_permissions_are_the_table() {
        let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../launch_scripts/keystore.sh");
        let out = std::process::Command::new("bash")
            .arg(&script)
            .arg("--print-topics")
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8(out.stdout).unwrap();
        // "<role> publishes: a b c; reads: d e"
        let mut roles = BTreeSet::new();
        for line in text.lines() {
            let (role, rest) = line.split_once(" publishes: ").unwrap();
            let (pubs, reads) = rest.split_once("; reads: ").unwrap();
            let words = |s: &str| {
                s.split_whitespace()
                    .map(str::to_string)
                    .collect::<BTreeSet<_>>()
            };
            let all: BTreeSet<String> = TOPICS.iter().map(|t| t.name.to_string()).collect();
            match Role::ALL.iter().find(|r| r.name() == role) {
                Some(&r) => {
                    assert_eq!(words(pubs), set(&published_by(r)), "{line}");
                    assert_eq!(words(reads), set(&read_by(r)), "{line}");
                }
                None => {
                    // recorder and observer: read everything, publish nothing.
                    assert!(words(pubs).is_empty(), "{line}");
                    assert_eq!(words(reads), all, "{line}");
                }
            }
            roles.insert(role.to_string());
        }
        let want: BTreeSet<String> = Role::ALL
            .iter()
            .map(|r| r.name())
            .chain(["recorder", "observer"])
            .map(str::to_string)
            .collect();
        assert_eq!(roles, want);
    }
}
